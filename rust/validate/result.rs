//! What a shake test reports: its phases, its outcome and the no-load control's, and the checks
//! an outcome rebuilt from its recorded fields (a pickle, a saved plan) must pass.

use crate::error::{input_err, non_negative, Result};

/// Phase of the shake test.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// The squeeze, without gravity.
    Squeeze,
    /// Gravity on, palm still.
    Gravity,
    /// The palm shakes.
    Shake,
}

impl Phase {
    /// The phase's name, as Python sees it.
    pub fn as_str(&self) -> &'static str {
        match self {
            Phase::Squeeze => "squeeze",
            Phase::Gravity => "gravity",
            Phase::Shake => "shake",
        }
    }

    /// The phase a recorded `lost_in` names: `None` (or empty) for a grasp that held.
    pub fn from_name(name: Option<&str>) -> Result<Option<Self>> {
        match name {
            None | Some("") => Ok(None),
            Some("squeeze") => Ok(Some(Phase::Squeeze)),
            Some("gravity") => Ok(Some(Phase::Gravity)),
            Some("shake") => Ok(Some(Phase::Shake)),
            Some(other) => Err(input_err!(
                "lost_in must be squeeze, gravity, shake or None, got {other:?}"
            )),
        }
    }
}

/// Outcome of a shake test.
#[derive(Debug, Clone, PartialEq)]
pub struct ShakeResult {
    /// Whether the object stayed within the tolerances throughout.
    pub held: bool,
    /// Largest displacement of the object's centre of mass in the palm frame (m).
    pub slip: f64,
    /// Largest rotation of the object relative to the palm (rad).
    pub rotation: f64,
    /// Simulated time until the object left the tolerance (the whole test when held), s.
    pub time_held: f64,
    /// Phase in which the object was lost, if it was.
    pub lost_in: Option<Phase>,
    /// Length of the whole test (s).
    pub duration: f64,
}

impl ShakeResult {
    /// An outcome rebuilt from its recorded fields, each measure checked.
    pub fn recorded(
        held: bool,
        slip: f64,
        rotation: f64,
        time_held: f64,
        lost_in: Option<Phase>,
        duration: f64,
    ) -> Result<Self> {
        Ok(ShakeResult {
            held,
            slip: non_negative("slip", slip)?,
            rotation: non_negative("rotation", rotation)?,
            time_held: non_negative("time_held", time_held)?,
            lost_in,
            duration: non_negative("duration", duration)?,
        })
    }
}

/// What a test keeps of its no-load control (the same grasp squeezed for as long without
/// gravity or shake): the verdict, slip and rotation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoLoadControl {
    /// Whether the object stayed within the tolerances under the squeeze alone.
    pub held: bool,
    /// Largest displacement of the centre of mass in the palm frame (m).
    pub slip: f64,
    /// Largest rotation relative to the palm (rad).
    pub rotation: f64,
}

impl NoLoadControl {
    /// A control rebuilt from its recorded fields (`control_slip`, `control_rotation`), each
    /// measure checked.
    pub fn recorded(held: bool, slip: f64, rotation: f64) -> Result<Self> {
        Ok(NoLoadControl {
            held,
            slip: non_negative("control_slip", slip)?,
            rotation: non_negative("control_rotation", rotation)?,
        })
    }
}

impl From<&ShakeResult> for NoLoadControl {
    fn from(r: &ShakeResult) -> Self {
        NoLoadControl {
            held: r.held,
            slip: r.slip,
            rotation: r.rotation,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phase_names_round_trip_and_others_are_refused() {
        for p in [Phase::Squeeze, Phase::Gravity, Phase::Shake] {
            assert_eq!(Phase::from_name(Some(p.as_str())).unwrap(), Some(p));
        }
        assert_eq!(Phase::from_name(None).unwrap(), None);
        assert_eq!(Phase::from_name(Some("")).unwrap(), None);
        let e = Phase::from_name(Some("Shake")).unwrap_err().to_string();
        assert!(
            e.contains("lost_in must be squeeze, gravity, shake or None"),
            "{e}"
        );
    }

    #[test]
    fn recorded_outcomes_refuse_what_no_test_reports() {
        let ok = ShakeResult::recorded(true, 0.001, 0.01, 2.0, None, 2.0).unwrap();
        assert_eq!((ok.slip, ok.rotation, ok.time_held), (0.001, 0.01, 2.0));
        for (at, bad) in [(0, f64::NAN), (1, -0.1), (2, f64::INFINITY), (3, -1.0)] {
            let mut v = [0.001, 0.01, 2.0, 2.0];
            v[at] = bad;
            let e = ShakeResult::recorded(false, v[0], v[1], v[2], Some(Phase::Shake), v[3])
                .unwrap_err()
                .to_string();
            let name = ["slip", "rotation", "time_held", "duration"][at];
            assert!(e.contains(&format!("{name} must be non-negative")), "{e}");
        }
        let e = NoLoadControl::recorded(true, 0.0, f64::NAN)
            .unwrap_err()
            .to_string();
        assert!(e.contains("control_rotation must be"), "{e}");
        let c = NoLoadControl::from(&ok);
        assert_eq!(
            NoLoadControl::recorded(c.held, c.slip, c.rotation).unwrap(),
            c
        );
    }
}
