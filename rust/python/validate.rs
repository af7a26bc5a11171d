//! `_core.DynamicObject` and `_core.validate_grasps`: the rapier shake test.

use nalgebra::Vector3;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;

use super::convert::Keyword;
use pyo3::types::PyDict;

use super::convert::poses_from;
use super::errors::{guarded, interruptible, to_py_err};
use super::grasp::PyScene;
use super::hand::PyHandModel;
use super::results::PyValidation;
use crate::error::input_err;
use crate::validate::{self, DynamicObject, ShakeOptions, SolverSettings};

/// The object of a shake test: a convex decomposition of the scene's mesh and its mass
/// properties. Build it once per object.
#[pyclass(
    name = "DynamicObject",
    module = "sqgrasp_rs._core",
    frozen,
    skip_from_py_object
)]
pub struct PyDynamicObject {
    inner: DynamicObject,
}

#[pymethods]
impl PyDynamicObject {
    #[new]
    fn new(py: Python<'_>, scene: &PyScene) -> PyResult<Self> {
        let inner = interruptible(py, || {
            DynamicObject::from_trimesh(&scene.inner.object, scene.inner.closed)
        })?;
        Ok(PyDynamicObject { inner })
    }

    /// Number of convex pieces.
    #[getter]
    fn pieces(&self) -> usize {
        self.inner.pieces().len()
    }

    /// The vertices of each convex piece (object frame), one (n, 3) array per piece.
    #[getter]
    fn hulls<'py>(&self, py: Python<'py>) -> Vec<Bound<'py, PyArray2<f64>>> {
        self.inner
            .pieces()
            .iter()
            .filter_map(|p| p.as_convex_polyhedron())
            .map(|c| {
                let points = c.points();
                Array2::from_shape_fn((points.len(), 3), |(i, k)| points[i][k]).into_pyarray(py)
            })
            .collect()
    }

    /// Volume of the object (m³).
    #[getter]
    fn volume(&self) -> f64 {
        self.inner.volume()
    }

    /// Centre of mass (uniform density), object frame.
    #[getter]
    fn centre_of_mass(&self) -> [f64; 3] {
        self.inner.centre_of_mass().coords.into()
    }
}

/// The shake test's protocol and solver (see `sqgrasp_rs.validate`); the defaults are the
/// documented test: mass (kg), friction (`None`: the hand's), timestep (s), squeeze and
/// gravity phase lengths (s), gravity (m/s², object frame), squeeze overshoot (rad), shake
/// amplitude (m), frequency (Hz) and rotation (rad), slip (m) and rotation (rad) tolerances,
/// the seed of the rotational shake's axis, and `solver`, a dict of rapier setting overrides.
#[pyclass(
    name = "ShakeOptions",
    module = "sqgrasp_rs._core",
    frozen,
    eq,
    from_py_object
)]
#[derive(Clone, PartialEq)]
pub struct PyShakeOptions {
    pub(crate) inner: ShakeOptions,
    /// `None`: the hand's friction.
    pub(crate) friction: Option<f64>,
}

impl PyShakeOptions {
    /// The core options for `hand` (its friction unless these name one).
    pub(crate) fn for_hand(&self, hand: &PyHandModel) -> ShakeOptions {
        ShakeOptions {
            friction: self.friction.unwrap_or(hand.inner.grasp_frame().friction),
            ..self.inner.clone()
        }
    }
}

macro_rules! shake_options_methods {
    ($($field:ident: $ty:ty),* $(,)?) => {
        /// The keywords of the constructor and of `replace(...)`.
        const SHAKE_KEYWORDS: &[&str] =
            &["friction", "seed", "gravity", "solver", $(stringify!($field)),*];

        impl PyShakeOptions {
            #[allow(clippy::too_many_arguments)]
            fn overlay<'py>(
                mut self,
                friction: Option<Bound<'py, PyAny>>,
                seed: Option<Bound<'py, PyAny>>,
                gravity: Option<Bound<'py, PyAny>>,
                solver: Option<Bound<'py, PyAny>>,
                $($field: Option<Bound<'py, PyAny>>),*
            ) -> PyResult<Self> {
                $(
                    let value = <Option<$ty> as Keyword<'py>>::keyword($field, stringify!($field))?;
                    if let Some(v) = value {
                        self.inner.$field = v;
                    }
                )*
                let friction = <Option<f64> as Keyword<'py>>::keyword(friction, "friction")?;
                let gravity = <Option<[f64; 3]> as Keyword<'py>>::keyword(gravity, "gravity")?;
                let solver = <Option<Bound<'py, PyDict>> as Keyword<'py>>::keyword(solver, "solver")?;
                if friction.is_some() {
                    self.friction = friction;
                }
                if let Some(s) = &seed {
                    self.inner.seed = super::options::seed_from(s).map_err(to_py_err)?;
                }
                if let Some(g) = gravity {
                    self.inner.gravity = Vector3::from(g);
                }
                if let Some(d) = &solver {
                    self.inner.solver = solver_settings(self.inner.solver.clone(), d)?;
                }
                if let Some(mu) = self.friction {
                    self.inner.friction = mu;
                }
                self.inner.check().map_err(to_py_err)?;
                Ok(self)
            }
        }

        #[pymethods]
        impl PyShakeOptions {
            #[new]
            #[pyo3(signature = (*, friction=None, seed=None, gravity=None, solver=None,
                                $($field=None,)* **unknown))]
            #[allow(clippy::too_many_arguments)]
            fn new(
                friction: Option<Bound<'_, PyAny>>,
                seed: Option<Bound<'_, PyAny>>,
                gravity: Option<Bound<'_, PyAny>>,
                solver: Option<Bound<'_, PyAny>>,
                $($field: Option<Bound<'_, PyAny>>,)*
                unknown: Option<&Bound<'_, PyDict>>,
            ) -> PyResult<Self> {
                super::options::reject_unknown("ShakeOptions", SHAKE_KEYWORDS, unknown)?;
                PyShakeOptions { inner: ShakeOptions::default(), friction: None }
                    .overlay(friction, seed, gravity, solver, $($field),*)
            }

            /// A copy with the given fields replaced.
            #[pyo3(signature = (*, friction=None, seed=None, gravity=None, solver=None,
                                $($field=None,)* **unknown))]
            #[allow(clippy::too_many_arguments)]
            fn replace(
                &self,
                friction: Option<Bound<'_, PyAny>>,
                seed: Option<Bound<'_, PyAny>>,
                gravity: Option<Bound<'_, PyAny>>,
                solver: Option<Bound<'_, PyAny>>,
                $($field: Option<Bound<'_, PyAny>>,)*
                unknown: Option<&Bound<'_, PyDict>>,
            ) -> PyResult<Self> {
                super::options::reject_unknown("ShakeOptions", SHAKE_KEYWORDS, unknown)?;
                self.clone().overlay(friction, seed, gravity, solver, $($field),*)
            }

            /// The no-load control of these options: gravity off and no shake, the squeeze
            /// alone for the whole test (`control=True` runs it beside each test).
            fn no_load(&self) -> Self {
                PyShakeOptions { inner: self.inner.no_load(), friction: self.friction }
            }

            $(
                #[getter]
                fn $field(&self) -> $ty {
                    self.inner.$field
                }
            )*

            /// The constructor's keywords that rebuild these options (pickle and copy use them).
            fn __getnewargs_ex__<'py>(
                slf: &Bound<'py, Self>,
            ) -> PyResult<super::options::NewArgs<'py>> {
                super::options::keywords_from_getters(
                    slf.as_any(),
                    SHAKE_KEYWORDS,
                )
            }

            /// Finger friction (`None`: the hand's).
            #[getter]
            fn friction(&self) -> Option<f64> {
                self.friction
            }
            /// Every rapier setting, as a dict that `solver=` takes.
            #[getter]
            fn solver<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
                solver_dict(py, &self.inner.solver)
            }
            /// Seed of the rotational shake's axis.
            #[getter]
            fn seed(&self) -> u64 {
                self.inner.seed
            }
            /// Gravity in the object frame (m/s²).
            #[getter]
            fn gravity(&self) -> [f64; 3] {
                self.inner.gravity.into()
            }
            fn __repr__(&self) -> String {
                let o = &self.inner;
                let mut out = format!(
                    "ShakeOptions(friction={}, seed={}, gravity={:?}",
                    super::convert::py_option(self.friction),
                    o.seed,
                    <[f64; 3]>::from(o.gravity)
                );
                $(out.push_str(&format!(", {}={}", stringify!($field), o.$field));)*
                out + ")"
            }
        }
    };
}

shake_options_methods!(
    mass: f64,
    timestep: f64,
    squeeze_time: f64,
    gravity_time: f64,
    squeeze_overshoot: f64,
    shake_amplitude: f64,
    shake_frequency: f64,
    shake_rotation: f64,
    slip_tolerance: f64,
    rotation_tolerance: f64,
);

/// Shake tests of many grasps (palm poses (N, 4, 4), joint values (N, J)) in parallel with the
/// GIL released; with `control` each also gets its no-load control. A list of `Validation`.
#[pyfunction]
#[pyo3(signature = (hand, object, poses, joints, options=None, control=false))]
pub fn validate_grasps<'py>(
    py: Python<'py>,
    hand: &PyHandModel,
    object: &PyDynamicObject,
    poses: PyReadonlyArray3<'py, f64>,
    joints: PyReadonlyArray2<'py, f64>,
    options: Option<PyShakeOptions>,
    control: bool,
) -> PyResult<Vec<PyValidation>> {
    let palms = guarded(|| poses_from(&poses))?;
    let q = joints.as_array();
    if q.nrows() != palms.len() {
        return Err(super::errors::to_py_err(input_err!(
            "{} poses but {} rows of joint values",
            palms.len(),
            q.nrows()
        )));
    }
    let grasps: Vec<_> = palms
        .into_iter()
        .zip(q.rows())
        .map(|(p, row)| (p, row.to_vec()))
        .collect();
    let opts = options
        .unwrap_or(PyShakeOptions {
            inner: ShakeOptions::default(),
            friction: None,
        })
        .for_hand(hand);
    let tested = interruptible(py, || {
        validate::validate_grasps_with_control(
            &hand.inner,
            &hand.geometry,
            &object.inner,
            &grasps,
            &opts,
            control,
        )
    })?;
    Ok(tested
        .into_iter()
        .map(|(inner, control)| PyValidation { inner, control })
        .collect())
}

/// The axis (object frame) of the rotational shake for a seed (an integer in 0..2**64).
#[pyfunction]
pub fn shake_axis(seed: &Bound<'_, PyAny>) -> PyResult<[f64; 3]> {
    let seed = super::options::check_seed(seed)?;
    Ok(validate::shake_axis(seed).into_inner().into())
}

/// The rapier settings a `solver=` dict may name (the fields of `SolverSettings`), each written
/// once with the type its value takes: the macro defines the overlay of such a dict and the
/// dict of all of them.
macro_rules! solver_setting_fields {
    ($($key:ident: $ty:ty),* $(,)?) => {
        /// `base` with a dict of overrides (keys: the fields of `SolverSettings`).
        fn solver_settings(base: SolverSettings, d: &Bound<'_, PyDict>) -> PyResult<SolverSettings> {
            let mut s = base;
            for (k, v) in d.iter() {
                let key: String = k.extract().map_err(|_| {
                    super::errors::to_py_err(input_err!(
                        "solver setting names are text (the fields of the solver dict), got {}",
                        super::convert::shown_py(&k)
                    ))
                })?;
                let bad = || {
                    super::errors::to_py_err(input_err!("solver setting {key:?} has the wrong type"))
                };
                match key.as_str() {
                    $(stringify!($key) => s.$key = v.extract::<$ty>().map_err(|_| bad())?,)*
                    _ => {
                        return Err(super::errors::to_py_err(input_err!(
                            "unknown solver setting {key:?}"
                        )))
                    }
                }
            }
            Ok(s)
        }

        /// Every solver setting as a dict (what `solver=` takes).
        fn solver_dict<'py>(py: Python<'py>, s: &SolverSettings) -> PyResult<Bound<'py, PyDict>> {
            let d = PyDict::new(py);
            $(d.set_item(stringify!($key), s.$key)?;)*
            Ok(d)
        }
    };
}

solver_setting_fields!(
    iterations: usize,
    pgs_iterations: usize,
    stabilization_iterations: usize,
    contact_frequency: f64,
    contact_damping_ratio: f64,
    warmstart: f64,
    prediction_distance: f64,
    contact_recycle_distance: f64,
    contact_clustering: bool,
    friction_in_bias_pass: bool,
    motor_damping_time: f64,
    link_density: f64,
    motor_saturation: f64,
);
