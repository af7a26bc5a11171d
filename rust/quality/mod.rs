//! Grasp quality: the Ferrari–Canny ε and the volume of the grasp wrench space (GWS), with
//! GraspIt!-compatible conventions (reference/graspit-conventions.md).
//!
//! Three outcomes are kept apart: force-closed (ε > 0), not force-closed (ε = 0: the origin is
//! not strictly inside the GWS), and degenerate input (too few wrenches, a rank-deficient set,
//! NaN), which GraspIt! reports with the same −1 as "not force-closed".

mod hull;
mod polytope;
mod simplex;
mod wrench;

use nalgebra::{Point3, Vector3};

pub use hull::{
    hull_depth, hull_depth_at_least, hull_depth_reference, ConvexHull, Facet, HullError,
    DECISION_MARGIN,
};
use wrench::{contact_wrenches, Wrench};

use crate::error::{input_err, non_negative, Error, Result};

/// ε at or below this fraction of the wrenches' size (their largest entry; 1 or so for a
/// grasp's, which are per unit normal force) counts as "on the boundary", not force-closed:
/// rounding level, and the same verdict at any scale of raw wrenches.
pub const CLOSURE_TOLERANCE: f64 = 1e-12;

/// The depth at or below which the hull of `points` does not hold its target strictly: the
/// [`CLOSURE_TOLERANCE`] of their size.
fn closure_tolerance(points: &[Wrench]) -> f64 {
    CLOSURE_TOLERANCE * points.iter().map(|w| w.amax()).fold(0.0, f64::max)
}
/// GraspIt!'s friction-cone discretisation.
pub const DEFAULT_CONE_EDGES: usize = 8;
/// Rubber fingertips on plastic, the paper's setting.
pub const DEFAULT_FRICTION: f64 = 1.0;
/// The paper's threshold for a "stable" grasp.
pub const STABLE_EPSILON: f64 = 0.1;
/// Most points a GWS may have before it is refused: its 6-D hull grows fast with the points.
/// For L∞ (a Minkowski sum of the contact cones; 64 000 points took two minutes on a 2-core
/// machine) 10 000 admits 4 contacts of 8 cone edges or 5 of 6; for L1 (one point per cone
/// edge) 1 250 contacts of 8 edges, whose ε took 3 s (3 000 contacts took over a minute).
pub const MAX_GWS_POINTS: usize = 10_000;

/// How the contact cones make the grasp wrench space.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WrenchSpace {
    /// Hull of the union of all edge wrenches (unit total normal force; GraspIt!'s default).
    L1,
    /// Hull of the Minkowski sum of the per-contact sets (unit normal force on every contact).
    LInf,
}

/// Options of [`grasp_quality`].
#[derive(Debug, Clone)]
pub struct QualityOptions {
    /// Coulomb friction coefficient of the contacts.
    pub friction: f64,
    /// Edges of each friction cone's polyhedral approximation.
    pub cone_edges: usize,
    /// How the contact cones make the grasp wrench space.
    pub space: WrenchSpace,
    /// Soft-finger torsional friction radius γ in metres (0: point contacts).
    pub torsion: f64,
    /// GraspIt!'s gravity option: this force is added to the force of every edge wrench.
    pub gravity: Option<Vector3<f64>>,
    /// An external wrench (force, torque / max_radius) the grasp must resist: ε is measured from
    /// the point −w instead of the origin.
    pub task_wrench: Option<[f64; 6]>,
    /// Also compute the GWS volume. That needs the whole 6-D hull; ε alone only needs the facets
    /// nearest the origin and is several times faster.
    pub volume: bool,
}

impl Default for QualityOptions {
    fn default() -> Self {
        QualityOptions {
            friction: DEFAULT_FRICTION,
            cone_edges: DEFAULT_CONE_EDGES,
            space: WrenchSpace::L1,
            torsion: 0.0,
            gravity: None,
            task_wrench: None,
            volume: true,
        }
    }
}

/// What the GWS says.
#[derive(Debug, Clone, PartialEq)]
pub enum Closure {
    /// The origin (or −task wrench) is strictly inside the GWS.
    ForceClosed,
    /// It is outside or on the boundary.
    NotForceClosed,
    /// No 6-D hull exists: the reason says why.
    Degenerate(String),
}

impl Closure {
    /// The outcome's name, as Python sees it.
    pub fn as_str(&self) -> &'static str {
        match self {
            Closure::ForceClosed => "force_closed",
            Closure::NotForceClosed => "not_force_closed",
            Closure::Degenerate(_) => "degenerate",
        }
    }

    /// The outcome a [`Closure::as_str`] names, with the reason of a degenerate one (none given:
    /// an empty reason; ignored by the others).
    pub fn from_name(name: &str, reason: Option<String>) -> Result<Self> {
        match name {
            "force_closed" => Ok(Closure::ForceClosed),
            "not_force_closed" => Ok(Closure::NotForceClosed),
            "degenerate" => Ok(Closure::Degenerate(reason.unwrap_or_default())),
            other => Err(input_err!(
                "status must be force_closed, not_force_closed or degenerate, got {other:?}"
            )),
        }
    }
}

/// ε, volume and the outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspQuality {
    /// Radius of the largest ball about the origin (or −task wrench) inside the GWS; 0 unless
    /// force-closed.
    pub epsilon: f64,
    /// 6-D volume of the GWS (0 when degenerate; `None` when not asked for).
    pub volume: Option<f64>,
    /// Force-closed, not force-closed, or degenerate.
    pub closure: Closure,
    /// Number of wrenches the GWS was built from.
    pub wrenches: usize,
}

impl GraspQuality {
    /// A quality rebuilt from its recorded fields (a pickle, a saved plan), checked as a GWS
    /// could have given it: ε finite and ≥ 0, and 0 unless force-closed; the volume, if any,
    /// finite and ≥ 0.
    pub fn recorded(
        epsilon: f64,
        volume: Option<f64>,
        closure: Closure,
        wrenches: usize,
    ) -> Result<Self> {
        non_negative("epsilon", epsilon)?;
        if epsilon > 0.0 && closure != Closure::ForceClosed {
            return Err(input_err!(
                "epsilon is 0 unless the grasp is force-closed, got {epsilon} with status {}",
                closure.as_str()
            ));
        }
        if let Some(v) = volume.filter(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(input_err!(
                "volume must be non-negative and finite (or None), got {v}"
            ));
        }
        Ok(GraspQuality {
            epsilon,
            volume,
            closure,
            wrenches,
        })
    }

    /// Whether the grasp is force-closed (ε > 0).
    pub fn force_closure(&self) -> bool {
        self.closure == Closure::ForceClosed
    }
    fn degenerate(reason: String, wrenches: usize, with_volume: bool) -> Self {
        GraspQuality {
            epsilon: 0.0,
            volume: with_volume.then_some(0.0),
            closure: Closure::Degenerate(reason),
            wrenches,
        }
    }
}

/// The wrenches of the GWS for contacts `points` with inward `normals` (the direction each
/// finger pushes), torques about `centre` scaled by 1 / `max_radius`.
pub fn grasp_wrenches(
    points: &[Point3<f64>],
    normals: &[Vector3<f64>],
    centre: &Point3<f64>,
    max_radius: f64,
    opts: &QualityOptions,
) -> Result<Vec<[f64; 6]>> {
    if points.len() != normals.len() {
        return Err(input_err!(
            "{} contact points but {} normals",
            points.len(),
            normals.len()
        ));
    }
    if !(max_radius.is_finite() && max_radius > 0.0) {
        return Err(input_err!(
            "max_radius must be positive and finite, got {max_radius}"
        ));
    }
    opts.check()?;
    let gravity = opts.gravity.unwrap_or_else(Vector3::zeros);
    // Frictionless contacts have a single wrench each (all edges coincide).
    let edges = if opts.friction == 0.0 {
        1
    } else {
        opts.cone_edges
    };
    let c = centre.coords;
    // The farthest other contact phases the cone of a contact whose normal meets the centre.
    let farthest = |i: usize| {
        (0..points.len())
            .filter(|&j| j != i)
            .max_by(|&a, &b| {
                let da = (points[a] - points[i]).norm_squared();
                let db = (points[b] - points[i]).norm_squared();
                da.total_cmp(&db).then(b.cmp(&a))
            })
            .map(|j| points[j].coords)
    };
    let per_contact: Vec<Vec<Wrench>> = points
        .iter()
        .zip(normals)
        .enumerate()
        .map(|(i, (p, n))| {
            let mut w = Vec::with_capacity(2 * edges);
            if let Some(n) = unit_normal(n) {
                let other = farthest(i);
                contact_wrenches(
                    &p.coords,
                    &n,
                    &c,
                    other.as_ref(),
                    max_radius,
                    opts.friction,
                    edges,
                    opts.torsion,
                    &gravity,
                    &mut w,
                );
            } else {
                w.push(Wrench::repeat(f64::NAN));
            }
            w
        })
        .collect();
    let wrenches: Vec<Wrench> = match opts.space {
        WrenchSpace::L1 => l1_points(per_contact)?,
        WrenchSpace::LInf => minkowski_sum(&per_contact)?,
    };
    Ok(wrenches
        .iter()
        .map(|w| [w[0], w[1], w[2], w[3], w[4], w[5]])
        .collect())
}

/// `n` at unit length, scaled by its largest entry first so that no size overflows or
/// underflows the norm (1e300 and 1e-300 normals are directions too); `None` for a zero or
/// non-finite one.
fn unit_normal(n: &Vector3<f64>) -> Option<Vector3<f64>> {
    if !n.iter().all(|x| x.is_finite()) {
        return None; // amax passes over a NaN entry beside numbers
    }
    let largest = n.amax();
    if !(largest > 0.0 && largest.is_finite()) {
        return None;
    }
    let scaled = n / largest;
    Some(scaled / scaled.norm())
}

/// The L1 wrench space's points: every contact's wrenches.
fn l1_points(per_contact: Vec<Vec<Wrench>>) -> Result<Vec<Wrench>> {
    let total: usize = per_contact.iter().map(Vec::len).sum();
    if total > MAX_GWS_POINTS {
        return Err(input_err!(
            "the wrench space of {} contacts has {total} points, more than {MAX_GWS_POINTS}; \
             use fewer contacts or cone edges",
            per_contact.len()
        ));
    }
    Ok(per_contact.into_iter().flatten().collect())
}

/// The L∞ wrench space's points: every sum of one wrench per contact.
fn minkowski_sum(per_contact: &[Vec<Wrench>]) -> Result<Vec<Wrench>> {
    let total = per_contact
        .iter()
        .try_fold(1usize, |acc, w| acc.checked_mul(w.len()));
    match total {
        Some(t) if t <= MAX_GWS_POINTS => {
            let mut sums = vec![Wrench::zeros()];
            for set in per_contact {
                sums = sums
                    .iter()
                    .flat_map(|s| set.iter().map(move |w| s + w))
                    .collect();
            }
            Ok(sums)
        }
        _ => Err(input_err!(
            "the L-infinity wrench space of {} contacts with {} wrenches each has \
             more than {MAX_GWS_POINTS} points; use gws=\"L1\" or fewer cone edges",
            per_contact.len(),
            per_contact.first().map_or(0, |w| w.len())
        )),
    }
}

/// The largest friction coefficient taken: far past any real pair of materials (rubber on a
/// dry surface reaches about 1–4), so a larger one is a mistake; up to it the wrenches stay
/// far from overflow (at 1e100 the volume was infinite, at 1e200 the wrench space flat).
pub const MAX_FRICTION: f64 = 1e3;

/// The largest soft-finger torsional friction radius taken (metres): the largest object's
/// size, [`crate::geometry::cloud::DIAGONAL_RANGE`]'s end.
pub const MAX_TORSION: f64 = 1e6;

/// Why `friction` is not a Coulomb friction coefficient (finite, 0 to [`MAX_FRICTION`]), or
/// `None`: the one rule for every friction the package takes (quality options, hand specs,
/// simulation), each caller raising it as its own kind of error.
pub fn friction_problem(friction: f64) -> Option<String> {
    (!(0.0..=MAX_FRICTION).contains(&friction)).then(|| {
        format!(
            "friction must be a coefficient from 0 to {MAX_FRICTION}, got {}",
            crate::error::shown(friction)
        )
    })
}

/// Why `torsion` is not a soft-finger torsional friction radius (metres, 0 to
/// [`MAX_TORSION`]), or `None` (the rule for quality options and hand specs alike).
pub fn torsion_problem(torsion: f64) -> Option<String> {
    (!(0.0..=MAX_TORSION).contains(&torsion)).then(|| {
        format!(
            "torsion must be a radius from 0 to {MAX_TORSION:e} m, got {}",
            crate::error::shown(torsion)
        )
    })
}

impl QualityOptions {
    /// Checks friction ([`friction_problem`]), the cone's edge count (3 to 64) and the torsion
    /// radius ([`torsion_problem`]).
    pub fn check(&self) -> Result<()> {
        if let Some(problem) = friction_problem(self.friction) {
            return Err(Error::Input(problem));
        }
        if !(3..=64).contains(&self.cone_edges) {
            return Err(input_err!(
                "cone_edges must be between 3 and 64, got {}",
                self.cone_edges
            ));
        }
        if let Some(problem) = torsion_problem(self.torsion) {
            return Err(Error::Input(problem));
        }
        Ok(())
    }
}

/// The wrenches as points of the hull, and the point whose depth in it is ε: the origin, or
/// minus the task wrench (the grasp must resist it).
fn hull_input(wrenches: &[[f64; 6]], task_wrench: Option<[f64; 6]>) -> (Vec<Wrench>, Wrench) {
    let points = wrenches
        .iter()
        .map(|w| Wrench::from_column_slice(w))
        .collect();
    let target = task_wrench
        .map(|w| -Wrench::from_column_slice(&w))
        .unwrap_or_else(Wrench::zeros);
    (points, target)
}

/// ε (and, with `with_volume`, the volume) of the hull of a set of 6-D wrenches.
pub fn wrench_space_quality(
    wrenches: &[[f64; 6]],
    task_wrench: Option<[f64; 6]>,
    with_volume: bool,
) -> GraspQuality {
    let (pts, target) = hull_input(wrenches, task_wrench);
    let outcome = if with_volume {
        ConvexHull::new(&pts).map(|h| (h.depth(&target), Some(h.volume)))
    } else {
        hull_depth(&pts, &target).map(|d| (d, None))
    };
    let (depth, volume) = match outcome {
        Ok(v) => v,
        Err(HullError::TooFewPoints(k)) => {
            return GraspQuality::degenerate(
                format!("{k} wrenches cannot span 6-D wrench space (need 7)"),
                k,
                with_volume,
            )
        }
        Err(HullError::TooManyPoints(k)) => {
            return GraspQuality::degenerate(
                format!("{k} wrenches are too many for the hull"),
                k,
                with_volume,
            )
        }
        Err(HullError::Interrupted) => {
            return GraspQuality::degenerate("interrupted".into(), pts.len(), with_volume)
        }
        Err(HullError::NotFinite) => {
            return GraspQuality::degenerate(
                "a contact point or normal is NaN, infinite or zero".into(),
                pts.len(),
                with_volume,
            )
        }
        Err(HullError::Flat(rank)) => {
            return GraspQuality::degenerate(
                format!(
                    "the wrenches span only {rank} of 6 dimensions \
                     (e.g. coplanar, frictionless or too few contacts)"
                ),
                pts.len(),
                with_volume,
            )
        }
    };
    let (epsilon, closure) = if depth > closure_tolerance(&pts) {
        (depth, Closure::ForceClosed)
    } else {
        (0.0, Closure::NotForceClosed)
    };
    GraspQuality {
        epsilon,
        volume,
        closure,
        wrenches: pts.len(),
    }
}

/// Ferrari–Canny quality of a grasp: contacts at `points` pushing along `normals` (into the
/// object) on an object with centre of mass `centre` and largest centre-to-vertex distance
/// `max_radius`.
pub fn grasp_quality(
    points: &[Point3<f64>],
    normals: &[Vector3<f64>],
    centre: &Point3<f64>,
    max_radius: f64,
    opts: &QualityOptions,
) -> Result<GraspQuality> {
    let wrenches = grasp_wrenches(points, normals, centre, max_radius, opts)?;
    Ok(wrench_space_quality(
        &wrenches,
        opts.task_wrench,
        opts.volume,
    ))
}

/// Whether ε ≥ `threshold` for the hull of these wrenches — the same answer as
/// `wrench_space_quality(wrenches, task_wrench, false).epsilon >= threshold` on every input
/// (degenerate sets have ε = 0), usually much sooner: the nearest-facet search stops once its
/// bounds clear the threshold (see [`hull_depth_at_least`]).
pub fn wrench_space_epsilon_at_least(
    wrenches: &[[f64; 6]],
    task_wrench: Option<[f64; 6]>,
    threshold: f64,
) -> bool {
    if threshold.is_nan() {
        return false;
    }
    if threshold <= 0.0 {
        return true;
    }
    let (pts, target) = hull_input(wrenches, task_wrench);
    // ε is the depth when that exceeds the closure tolerance and 0 otherwise, so ε ≥ t (t > 0)
    // exactly when the depth is at least t and above the tolerance.
    let just_above_tolerance = f64::from_bits(closure_tolerance(&pts).to_bits() + 1);
    hull_depth_at_least(&pts, &target, threshold.max(just_above_tolerance)).unwrap_or(false)
}

/// Whether the grasp's ε is at least `threshold`: the same answer as
/// `grasp_quality(..)?.epsilon >= threshold` (with `opts.volume` false), for screening. A NaN
/// threshold is an input error.
pub fn epsilon_at_least(
    points: &[Point3<f64>],
    normals: &[Vector3<f64>],
    centre: &Point3<f64>,
    max_radius: f64,
    opts: &QualityOptions,
    threshold: f64,
) -> Result<bool> {
    if threshold.is_nan() {
        return Err(input_err!("threshold must be a number, got NaN"));
    }
    let wrenches = grasp_wrenches(points, normals, centre, max_radius, opts)?;
    Ok(wrench_space_epsilon_at_least(
        &wrenches,
        opts.task_wrench,
        threshold,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closure_names_round_trip_and_recorded_qualities_are_checked() {
        let degenerate = Closure::Degenerate("rank 5".into());
        for c in [
            Closure::ForceClosed,
            Closure::NotForceClosed,
            degenerate.clone(),
        ] {
            assert_eq!(
                Closure::from_name(c.as_str(), Some("rank 5".into())).unwrap(),
                c
            );
        }
        assert!(Closure::from_name("closed", None).is_err());
        let q = GraspQuality::recorded(0.2, Some(1e-3), Closure::ForceClosed, 48).unwrap();
        assert_eq!((q.epsilon, q.volume, q.wrenches), (0.2, Some(1e-3), 48));
        let refusal = |eps: f64, vol: Option<f64>, c: Closure| {
            GraspQuality::recorded(eps, vol, c, 0)
                .unwrap_err()
                .to_string()
        };
        assert!(refusal(-0.1, None, Closure::ForceClosed).contains("epsilon must be"));
        let e = refusal(0.2, None, degenerate);
        assert!(e.contains("0 unless the grasp is force-closed") && e.contains("degenerate"));
        assert!(refusal(0.0, Some(f64::NAN), Closure::NotForceClosed).contains("volume must"));
    }
}
