//! Options owned by the core, as frozen pyclasses: each keyword given overrides the core's
//! default (`Default` of the Rust struct), and `replace(...)` overrides those of a copy.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use super::convert::{keyword_pyclass, py_bool, py_option, shown_py, Count};
use super::errors::to_py_err;
use super::validate::PyShakeOptions;
use crate::error::{input_err, Result};
use crate::grasp::SimulateOptions;
use crate::plan::{PlanOptions, Strategy};

/// A non-negative Python int as a seed (an `InputError` otherwise, not an `OverflowError`).
pub(crate) fn seed_from(value: &Bound<'_, PyAny>) -> Result<u64> {
    let bad = || {
        input_err!(
            "seed must be an integer in 0..2**64, got {}",
            shown_py(value)
        )
    };
    if super::convert::is_bool(value) {
        return Err(bad()); // True would be seed 1
    }
    value.extract::<u64>().map_err(|_| bad())
}

/// A seed as the package takes it everywhere: an integer in 0..2**64 (`InputError` otherwise).
#[pyfunction]
pub fn check_seed(seed: &Bound<'_, PyAny>) -> PyResult<u64> {
    seed_from(seed).map_err(to_py_err)
}

/// A count given as a Python int, by the one rule of [`Count`] (an `InputError` naming `name`
/// for negative or huge values, text, and a bool, which Python would take as 0 or 1).
pub(crate) fn count_from(value: &Bound<'_, PyAny>, name: &str) -> Result<usize> {
    value.extract::<Count>().map(usize::from).map_err(|_| {
        input_err!(
            "{name} must be a non-negative integer, got {}",
            shown_py(value)
        )
    })
}

/// An `InputError` naming the first of `unknown` (keywords an options constructor does not
/// take) with the nearest of `known` when one is close, or `Ok` when there are none: a typo in
/// an option's name is bad input, not Python's `TypeError`.
pub(crate) fn reject_unknown(
    class: &str,
    known: &[&str],
    unknown: Option<&Bound<'_, PyDict>>,
) -> PyResult<()> {
    let Some((key, _)) = unknown.and_then(|d| d.iter().next()) else {
        return Ok(());
    };
    let key = key.to_string();
    let nearest = known
        .iter()
        .map(|k| (edit_distance(k, &key), *k))
        .min()
        .filter(|(d, _)| *d <= 2)
        .map_or(String::new(), |(_, k)| format!("; did you mean {k}?"));
    Err(to_py_err(input_err!(
        "{class} has no option {key:?}{nearest} (options: {})",
        known.join(", ")
    )))
}

/// Levenshtein distance between two names (for the suggestion of [`reject_unknown`]).
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let substitution = diagonal + usize::from(ca != cb);
            diagonal = row[j + 1];
            row[j + 1] = substitution.min(row[j] + 1).min(diagonal + 1);
        }
    }
    row[b.len()]
}

/// What `__getnewargs_ex__` returns: positional arguments and keywords of the constructor.
pub(crate) type NewArgs<'py> = (Bound<'py, PyTuple>, Bound<'py, PyDict>);

/// `__getnewargs_ex__` of an options class: no positional arguments and, as keywords, each of
/// `fields` (the constructor's keywords) read through the getter of the same name, so that a
/// pickle or copy rebuilds through the constructor and its checks.
pub(crate) fn keywords_from_getters<'py>(
    options: &Bound<'py, PyAny>,
    fields: &[&str],
) -> PyResult<NewArgs<'py>> {
    let keywords = PyDict::new(options.py());
    for field in fields {
        keywords.set_item(*field, options.getattr(*field)?)?;
    }
    Ok((PyTuple::empty(options.py()), keywords))
}

/// The keyword arguments of an options class's constructor and of its `replace(...)`, written
/// once: the macro defines the struct `$args` of them and gives both methods the same
/// signature (each keyword `None` by default), `__getnewargs_ex__` (pickle and copy rebuild
/// through the constructor), then the rest of the `#[pymethods]` block. `$overlay(core, args)`
/// returns the core options with the given keywords overlaid and checked.
macro_rules! keyword_options_methods {
    ($class:ident($core:ty), $args:ident, $overlay:path;
     $($field:ident: $ty:ty),* $(,)?; $($methods:tt)*) => {
        struct $args<'py> {
            $($field: $ty,)*
            _borrows: std::marker::PhantomData<&'py ()>,
        }

        impl<'py> $args<'py> {
            /// The keywords converted, each with its name in the error.
            #[allow(clippy::too_many_arguments)]
            fn from_keywords($($field: Option<Bound<'py, PyAny>>),*) -> PyResult<Self> {
                Ok($args {
                    $($field: <$ty as $crate::python::convert::Keyword<'py>>::keyword(
                        $field,
                        stringify!($field),
                    )?,)*
                    _borrows: std::marker::PhantomData,
                })
            }
        }

        impl $class {
            /// The options the keywords make from `base`: none unknown, each overlaid, checked.
            fn overlaid(
                base: $core,
                args: $args<'_>,
                unknown: Option<&Bound<'_, pyo3::types::PyDict>>,
            ) -> PyResult<Self> {
                $crate::python::options::reject_unknown(
                    stringify!($class).trim_start_matches("Py"),
                    &[$(stringify!($field)),*],
                    unknown,
                )?;
                $overlay(base, args).map(|inner| $class { inner }).map_err(to_py_err)
            }
        }

        #[pymethods]
        impl $class {
            #[new]
            #[pyo3(signature = (*, $($field=None,)* **unknown))]
            #[allow(clippy::too_many_arguments, clippy::extra_unused_lifetimes)]
            fn new<'py>(
                $($field: Option<Bound<'py, PyAny>>,)*
                unknown: Option<&Bound<'_, pyo3::types::PyDict>>,
            ) -> PyResult<Self> {
                let args = $args::from_keywords($($field),*)?;
                Self::overlaid(<$core>::default(), args, unknown)
            }

            /// A copy with the given fields replaced.
            #[pyo3(signature = (*, $($field=None,)* **unknown))]
            #[allow(clippy::too_many_arguments, clippy::extra_unused_lifetimes)]
            fn replace<'py>(
                &self,
                $($field: Option<Bound<'py, PyAny>>,)*
                unknown: Option<&Bound<'_, pyo3::types::PyDict>>,
            ) -> PyResult<Self> {
                let args = $args::from_keywords($($field),*)?;
                Self::overlaid(self.inner.clone(), args, unknown)
            }

            /// The constructor's keywords that rebuild these options (pickle and copy use them).
            fn __getnewargs_ex__<'py>(
                slf: &Bound<'py, Self>,
            ) -> PyResult<$crate::python::options::NewArgs<'py>> {
                $crate::python::options::keywords_from_getters(
                    slf.as_any(),
                    &[$(stringify!($field)),*],
                )
            }

            $($methods)*
        }
    };
}
pub(crate) use keyword_options_methods;

/// How one grasp is simulated (GraspIt!'s autoGrasp): contact threshold (m), longest approach
/// (m), friction for ε (`None`: the hand's), whether to compute the GWS volume, and whether
/// closing fingers stop on the rest of the hand.
#[pyclass(
    name = "SimulateOptions",
    module = "sqgrasp_rs._core",
    frozen,
    eq,
    from_py_object
)]
#[derive(Clone, PartialEq)]
pub struct PySimulateOptions {
    pub(crate) inner: SimulateOptions,
}

/// `o` with the given keywords overlaid, checked.
fn overlay_simulate(mut o: SimulateOptions, a: SimulateArgs<'_>) -> Result<SimulateOptions> {
    if let Some(v) = a.contact_threshold {
        o.contact_threshold = v;
    }
    if let Some(v) = a.max_approach {
        o.max_approach = v;
    }
    if a.friction.is_some() {
        o.friction = a.friction;
    }
    if let Some(v) = a.volume {
        o.volume = v;
    }
    if let Some(v) = a.self_collision {
        o.self_collision = v;
    }
    o.check()?;
    Ok(o)
}

keyword_pyclass!(PySimulateOptions, "SimulateOptions");
keyword_pyclass!(PyShakeOptions, "ShakeOptions");

keyword_options_methods!(
    PySimulateOptions(SimulateOptions), SimulateArgs, overlay_simulate;
    contact_threshold: Option<f64>,
    max_approach: Option<f64>,
    friction: Option<f64>,
    volume: Option<bool>,
    self_collision: Option<bool>;

    /// Bodies closer than this touch (m).
    #[getter]
    fn contact_threshold(&self) -> f64 {
        self.inner.contact_threshold
    }
    /// Longest approach along the palm's approach axis (m).
    #[getter]
    fn max_approach(&self) -> f64 {
        self.inner.max_approach
    }
    /// Friction for ε (`None`: the hand's).
    #[getter]
    fn friction(&self) -> Option<f64> {
        self.inner.friction
    }
    /// Whether the GWS volume is computed as well as ε.
    #[getter]
    fn volume(&self) -> bool {
        self.inner.volume
    }
    /// Whether closing fingers stop on the rest of the hand too.
    #[getter]
    fn self_collision(&self) -> bool {
        self.inner.self_collision
    }
    fn __repr__(&self) -> String {
        let o = &self.inner;
        format!(
            "SimulateOptions(contact_threshold={}, max_approach={}, friction={}, volume={}, \
             self_collision={})",
            o.contact_threshold,
            o.max_approach,
            py_option(o.friction),
            py_bool(o.volume),
            py_bool(o.self_collision)
        )
    }
);

/// Every knob of the planner (see `sqgrasp_rs.plan_grasps`); the defaults are the paper's.
#[pyclass(
    name = "PlanOptions",
    module = "sqgrasp_rs._core",
    frozen,
    eq,
    from_py_object
)]
#[derive(Clone, PartialEq)]
pub struct PyPlanOptions {
    pub(crate) inner: PlanOptions,
}

impl PyPlanOptions {
    fn overlay(mut o: PlanOptions, a: PlanArgs<'_>) -> Result<PlanOptions> {
        if let Some(n) = &a.n {
            o.leaves = count_from(n, "n")?;
        }
        let level = a
            .level
            .as_ref()
            .map(|m| count_from(m, "level"))
            .transpose()?;
        let kept = match o.strategy {
            Strategy::Level(m) => Some(m),
            _ => None,
        };
        match (a.strategy.as_deref(), level) {
            (Some(name), m) => o.strategy = Strategy::from_name(name, m.or(kept))?,
            (None, Some(m)) => {
                if let Strategy::Level(_) = o.strategy {
                    o.strategy = Strategy::Level(m);
                }
            }
            (None, None) => {}
        }
        if level.is_some() && !matches!(o.strategy, Strategy::Level(_)) {
            return Err(input_err!(
                "level=m is for strategy \"level\" (this is {:?}); give strategy=\"level\" \
                 too",
                o.strategy.name()
            ));
        }
        if let Some(s) = a.simulate {
            o.simulate = s.inner;
        }
        if let Some(s) = a.shake {
            if s.friction.is_some() {
                return Err(input_err!(
                    "a plan's shake test uses the plan's friction: give PlanOptions(friction=...), \
                     not ShakeOptions(friction=...)"
                ));
            }
            o.shake = s.inner;
        }
        macro_rules! set {
            ($($field:ident => $target:expr),*) => {$(
                if let Some(v) = a.$field { $target = v; }
            )*};
        }
        set!(spacing => o.spacing, standoff => o.standoff, threshold => o.threshold,
             screen => o.screen, screen_threshold => o.screen_threshold,
             validate => o.validate, preshapes => o.preshapes,
             two_sided_tree => o.two_sided_tree,
             refine_translation => o.refine.translation, refine_rotation => o.refine.rotation,
             self_collision => o.simulate.self_collision, mass => o.shake.mass);
        if a.spread.is_some() {
            o.spread = a.spread;
        }
        if a.friction.is_some() {
            o.simulate.friction = a.friction;
        }
        if let Some(s) = &a.seed {
            o.seed = seed_from(s)?;
        }
        if let Some(t) = &a.thumbs {
            o.thumbs = count_from(t, "thumbs")?;
        }
        if let Some(k) = &a.refine {
            o.refine.seeds = count_from(k, "refine")?;
        }
        if let Some(r) = &a.refine_rounds {
            o.refine.rounds = count_from(r, "refine_rounds")?;
        }
        if let Some(k) = &a.validate_best {
            o.validate_best = Some(count_from(k, "validate_best")?);
        }
        o.check()?;
        Ok(o)
    }
}

keyword_options_methods!(
    PyPlanOptions(PlanOptions), PlanArgs, PyPlanOptions::overlay;
    n: Option<Bound<'py, PyAny>>,
    strategy: Option<String>,
    level: Option<Bound<'py, PyAny>>,
    two_sided_tree: Option<bool>,
    spacing: Option<f64>,
    standoff: Option<f64>,
    threshold: Option<f64>,
    spread: Option<f64>,
    screen: Option<bool>,
    screen_threshold: Option<f64>,
    validate: Option<bool>,
    validate_best: Option<Bound<'py, PyAny>>,
    seed: Option<Bound<'py, PyAny>>,
    preshapes: Option<bool>,
    thumbs: Option<Bound<'py, PyAny>>,
    refine: Option<Bound<'py, PyAny>>,
    refine_rounds: Option<Bound<'py, PyAny>>,
    refine_translation: Option<f64>,
    refine_rotation: Option<f64>,
    friction: Option<f64>,
    self_collision: Option<bool>,
    mass: Option<f64>,
    simulate: Option<PySimulateOptions>,
    shake: Option<PyShakeOptions>;

    /// The paper's planner exactly (the hand's default preshape, three thumb orientations, no
    /// refinement, no screening).
    #[staticmethod]
    fn paper() -> Self {
        PyPlanOptions {
            inner: PlanOptions::paper(),
        }
    }
    /// Whether the plan's tree is fitted two-sided (off: the paper's one-sided fits).
    #[getter]
    fn two_sided_tree(&self) -> bool {
        self.inner.two_sided_tree
    }
    /// Whether every preshape of the hand's spec is tried on every candidate.
    #[getter]
    fn preshapes(&self) -> bool {
        self.inner.preshapes
    }
    /// Thumb orientations per approach point (3: the paper's; 6: each and its opposite).
    #[getter]
    fn thumbs(&self) -> usize {
        self.inner.thumbs
    }
    /// Distinct best grasps refined by the local search (0: none).
    #[getter]
    fn refine(&self) -> usize {
        self.inner.refine.seeds
    }
    /// Rounds of the local search.
    #[getter]
    fn refine_rounds(&self) -> usize {
        self.inner.refine.rounds
    }
    /// First palm step of the local search, across the approach (m).
    #[getter]
    fn refine_translation(&self) -> f64 {
        self.inner.refine.translation
    }
    /// First roll, tilt and spread step of the local search (rad).
    #[getter]
    fn refine_rotation(&self) -> f64 {
        self.inner.refine.rotation
    }
    /// n: leaves of the decomposition tree.
    #[getter]
    fn n(&self) -> usize {
        self.inner.leaves
    }
    /// "tree", "greedy", "level" or "uniform".
    #[getter]
    fn strategy(&self) -> &'static str {
        self.inner.strategy.name()
    }
    /// The cut size m of the "level" strategy.
    #[getter]
    fn level(&self) -> Option<usize> {
        match self.inner.strategy {
            Strategy::Level(m) => Some(m),
            _ => None,
        }
    }
    /// Distance between approach points (m).
    #[getter]
    fn spacing(&self) -> f64 {
        self.inner.spacing
    }
    /// How far off the surface candidates start (m).
    #[getter]
    fn standoff(&self) -> f64 {
        self.inner.standoff
    }
    /// ε at or above which a grasp is stable.
    #[getter]
    fn threshold(&self) -> f64 {
        self.inner.threshold
    }
    /// Preshape of the DOF named "spread" (rad; `None`: the hand's default).
    #[getter]
    fn spread(&self) -> Option<f64> {
        self.inner.spread
    }
    /// Whether candidates are screened on their superquadric first.
    #[getter]
    fn screen(&self) -> bool {
        self.inner.screen
    }
    /// ε on the superquadric a screened candidate must reach.
    #[getter]
    fn screen_threshold(&self) -> f64 {
        self.inner.screen_threshold
    }
    /// Whether the returned grasps are shake-tested.
    #[getter]
    fn validate(&self) -> bool {
        self.inner.validate
    }
    /// How many of the best distinct grasps are shake-tested (`None`: as `validate` says).
    #[getter]
    fn validate_best(&self) -> Option<usize> {
        self.inner.validate_best
    }
    /// Seed of the sampling and the decomposition.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed
    }
    /// Friction for ε and the shake test (`None`: the hand's).
    #[getter]
    fn friction(&self) -> Option<f64> {
        self.inner.simulate.friction
    }
    /// Whether closing fingers stop on the rest of the hand.
    #[getter]
    fn self_collision(&self) -> bool {
        self.inner.simulate.self_collision
    }
    /// Object mass of the shake test (kg).
    #[getter]
    fn mass(&self) -> f64 {
        self.inner.shake.mass
    }
    /// How each candidate is simulated.
    #[getter]
    fn simulate(&self) -> PySimulateOptions {
        PySimulateOptions {
            inner: self.inner.simulate.clone(),
        }
    }
    /// How the grasps are shake-tested with `validate=True` (its friction and seed are the plan's).
    #[getter]
    fn shake(&self) -> PyShakeOptions {
        PyShakeOptions {
            inner: self.inner.shake.clone(),
            friction: None,
        }
    }
    fn __repr__(&self) -> String {
        let o = &self.inner;
        format!(
            "PlanOptions(n={}, strategy={:?}, level={}, two_sided_tree={}, spacing={}, standoff={}, threshold={}, \
             spread={}, preshapes={}, thumbs={}, refine={}, refine_rounds={}, \
             refine_translation={}, refine_rotation={}, screen={}, screen_threshold={}, \
             validate={}, validate_best={}, seed={}, \
             friction={}, self_collision={}, mass={})",
            o.leaves,
            o.strategy.name(),
            py_option(self.level()),
            py_bool(o.two_sided_tree),
            o.spacing,
            o.standoff,
            o.threshold,
            py_option(o.spread),
            py_bool(o.preshapes),
            o.thumbs,
            o.refine.seeds,
            o.refine.rounds,
            o.refine.translation,
            o.refine.rotation,
            py_bool(o.screen),
            o.screen_threshold,
            py_bool(o.validate),
            py_option(o.validate_best),
            o.seed,
            py_option(o.simulate.friction),
            py_bool(o.simulate.self_collision),
            o.shake.mass
        )
    }
);
