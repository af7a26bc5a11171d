//! Typed results: `GraspQuality`, `Validation` and `Grasp` as frozen pyclasses with getters,
//! each built `From` its core type. Each pickles (and copies) through its constructor, whose
//! arguments are its own getters, so a rebuilt result passes the same checks as a new one.

use std::sync::{Arc, OnceLock};

use nalgebra::{Matrix4, Point3, Vector3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use super::convert::{field, finite_points_from, flag, optional_field, real_array};
use super::convert::{matrix4_to_py, points_to_py, py_bool, py_option, vectors_to_py};
use super::errors::{guarded, to_py_err};
use crate::error::{input_err, Result};
use crate::geometry::{isometry_from_matrix, ROTATION_TOLERANCE};
use crate::grasp::{ContactScoring, GraspOutcome, GraspStatus};
use crate::hand::HandModel;
use crate::plan::PlannedGrasp;
use crate::quality::{Closure, GraspQuality, STABLE_EPSILON};
use crate::validate::{NoLoadControl, Phase, ShakeResult};

/// ε, volume and outcome of a grasp wrench space.
///
/// `status` is "force_closed" (ε > 0), "not_force_closed" (ε = 0: the origin is not strictly
/// inside the GWS) or "degenerate" (no 6-D hull: too few wrenches, a rank-deficient set, NaN;
/// `reason` says which).
#[pyclass(
    name = "GraspQuality",
    module = "sqgrasp_rs._core",
    frozen,
    eq,
    skip_from_py_object
)]
#[derive(Clone)]
pub struct PyGraspQuality {
    pub(crate) inner: GraspQuality,
    /// The volume when it is computed on first use (`inner.volume` is then `None`).
    deferred: Option<Arc<DeferredVolume>>,
}

impl From<GraspQuality> for PyGraspQuality {
    fn from(inner: GraspQuality) -> Self {
        PyGraspQuality {
            inner,
            deferred: None,
        }
    }
}

impl PartialEq for PyGraspQuality {
    fn eq(&self, other: &Self) -> bool {
        let volume = |q: &Self| q.resolved_volume().ok().flatten();
        GraspQuality {
            volume: volume(self),
            ..self.inner.clone()
        } == GraspQuality {
            volume: volume(other),
            ..other.inner.clone()
        }
    }
}

impl PyGraspQuality {
    /// The volume: as scored, or the deferred one (computed on first use); `None` when not
    /// asked for.
    fn resolved_volume(&self) -> Result<Option<f64>> {
        match (&self.inner.volume, &self.deferred) {
            (Some(v), _) => Ok(Some(*v)),
            (None, Some(d)) => d.value().map(Some),
            (None, None) => Ok(None),
        }
    }

    /// Whether a deferred volume is still to be computed.
    fn volume_pending(&self) -> bool {
        self.inner.volume.is_none() && self.deferred.as_ref().is_some_and(|d| d.pending())
    }
}

/// A GWS volume computed when it is first read: the scoring the grasp was made with and its
/// contacts. Shared by a grasp and its quality, so whichever is read first computes it.
pub(crate) struct DeferredVolume {
    scoring: Arc<ContactScoring>,
    points: Vec<Point3<f64>>,
    normals: Vec<Vector3<f64>>,
    value: OnceLock<f64>,
}

impl DeferredVolume {
    fn value(&self) -> Result<f64> {
        if let Some(&v) = self.value.get() {
            return Ok(v);
        }
        let v = self.scoring.volume(&self.points, &self.normals)?;
        Ok(*self.value.get_or_init(|| v))
    }

    fn pending(&self) -> bool {
        self.value.get().is_none()
    }
}

#[pymethods]
impl PyGraspQuality {
    #[new]
    #[pyo3(signature = (epsilon, volume, status, reason=None, wrenches=0))]
    fn new(
        epsilon: Bound<'_, PyAny>,
        volume: Bound<'_, PyAny>,
        status: Bound<'_, PyAny>,
        reason: Option<Bound<'_, PyAny>>,
        #[pyo3(from_py_with = wrench_count)] wrenches: usize,
    ) -> PyResult<Self> {
        let epsilon: f64 = field(&epsilon, "epsilon", "a real number")?;
        let volume: Option<f64> = field(&volume, "volume", "a real number or None")?;
        let status: String = field(&status, "status", "text")?;
        let reason: Option<String> = optional_field(&reason, "reason", "text or None")?;
        guarded(|| {
            let closure = Closure::from_name(&status, reason)?;
            GraspQuality::recorded(epsilon, volume, closure, wrenches)
        })
        .map(Self::from)
    }

    /// Radius of the largest ball about the origin inside the GWS (0 unless force-closed).
    #[getter]
    fn epsilon(&self) -> f64 {
        self.inner.epsilon
    }
    /// 6-D volume of the GWS (`None` when not computed; a planned or simulated grasp's is
    /// computed when first read).
    #[getter]
    fn volume(&self, py: Python<'_>) -> PyResult<Option<f64>> {
        py.detach(|| guarded(|| self.resolved_volume()))
    }
    /// Whether the grasp is force-closed (ε > 0).
    #[getter]
    fn force_closure(&self) -> bool {
        self.inner.force_closure()
    }
    /// "force_closed", "not_force_closed" or "degenerate".
    #[getter]
    fn status(&self) -> &'static str {
        self.inner.closure.as_str()
    }
    /// Why the GWS is degenerate (`None` otherwise).
    #[getter]
    fn reason(&self) -> Option<String> {
        match &self.inner.closure {
            Closure::Degenerate(r) => Some(r.clone()),
            _ => None,
        }
    }
    /// Number of wrenches the GWS was built from.
    #[getter]
    fn wrenches(&self) -> usize {
        self.inner.wrenches
    }
    /// ε at or above the paper's 0.1.
    #[getter]
    fn stable(&self) -> bool {
        self.inner.epsilon >= STABLE_EPSILON
    }
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Reduced<'py>> {
        reduce_through_new(
            slf.as_any(),
            &["epsilon", "volume", "status", "reason", "wrenches"],
        )
    }
    fn __repr__(&self) -> String {
        format!(
            "GraspQuality(epsilon={:.4}, volume={}, status={:?})",
            self.inner.epsilon,
            py_option(self.resolved_volume().ok().flatten()),
            self.inner.closure.as_str()
        )
    }
}

/// What `__reduce__` returns: the callable that rebuilds and its arguments.
pub(crate) type Reduced<'py> = (Bound<'py, PyAny>, Bound<'py, PyTuple>);

/// `__reduce__` of a result: its class and the values of `fields`, the constructor's arguments
/// in order, each read through the getter of the same name (a deferred volume is computed).
pub(crate) fn reduce_through_new<'py>(
    result: &Bound<'py, PyAny>,
    fields: &[&str],
) -> PyResult<Reduced<'py>> {
    let values = fields
        .iter()
        .map(|f| result.getattr(*f))
        .collect::<PyResult<Vec<_>>>()?;
    Ok((
        result.get_type().into_any(),
        PyTuple::new(result.py(), values)?,
    ))
}

/// Result of a shake test.
#[pyclass(
    name = "Validation",
    module = "sqgrasp_rs._core",
    frozen,
    eq,
    skip_from_py_object
)]
#[derive(Clone, PartialEq)]
pub struct PyValidation {
    pub(crate) inner: ShakeResult,
    /// The no-load control of the same grasp, when it was run.
    pub(crate) control: Option<NoLoadControl>,
}

impl From<ShakeResult> for PyValidation {
    fn from(inner: ShakeResult) -> Self {
        PyValidation {
            inner,
            control: None,
        }
    }
}

#[pymethods]
impl PyValidation {
    #[new]
    #[pyo3(signature = (held, slip, rotation, time_held, lost_in, duration, control_held=None,
                        control_slip=None, control_rotation=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        held: Bound<'_, PyAny>,
        slip: Bound<'_, PyAny>,
        rotation: Bound<'_, PyAny>,
        time_held: Bound<'_, PyAny>,
        lost_in: Bound<'_, PyAny>,
        duration: Bound<'_, PyAny>,
        control_held: Option<Bound<'_, PyAny>>,
        control_slip: Option<Bound<'_, PyAny>>,
        control_rotation: Option<Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let real = "a real number";
        let held = flag(&held, "held")?;
        let slip: f64 = field(&slip, "slip", real)?;
        let rotation: f64 = field(&rotation, "rotation", real)?;
        let time_held: f64 = field(&time_held, "time_held", real)?;
        let lost_in: Option<String> = field(&lost_in, "lost_in", "a phase's name or None")?;
        let lost_in = lost_in.as_deref();
        let duration: f64 = field(&duration, "duration", real)?;
        let control_held = control_held
            .as_ref()
            .map(|v| flag(v, "control_held"))
            .transpose()?;
        let control_slip: Option<f64> = optional_field(&control_slip, "control_slip", real)?;
        let control_rotation: Option<f64> =
            optional_field(&control_rotation, "control_rotation", real)?;
        guarded(|| {
            // The measures first, then the control's, then the phase (the order of before).
            let mut inner = ShakeResult::recorded(held, slip, rotation, time_held, None, duration)?;
            let control = match (control_held, control_slip, control_rotation) {
                (Some(held), Some(slip), Some(rotation)) => {
                    Some(NoLoadControl::recorded(held, slip, rotation)?)
                }
                (None, None, None) => None,
                _ => {
                    return Err(input_err!(
                        "give control_held, control_slip and control_rotation together"
                    ))
                }
            };
            inner.lost_in = Phase::from_name(lost_in)?;
            Ok(PyValidation { inner, control })
        })
    }
    /// Whether the object stayed within the slip and rotation tolerances throughout.
    #[getter]
    fn held(&self) -> bool {
        self.inner.held
    }
    /// Largest displacement of the object's centre of mass in the palm frame (m).
    #[getter]
    fn slip(&self) -> f64 {
        self.inner.slip
    }
    /// Largest rotation of the object relative to the palm (rad).
    #[getter]
    fn rotation(&self) -> f64 {
        self.inner.rotation
    }
    /// Simulated seconds until the object left the tolerance (the whole test when held).
    #[getter]
    fn time_held(&self) -> f64 {
        self.inner.time_held
    }
    /// Phase in which the object was lost: "squeeze", "gravity" or "shake" (None when held).
    #[getter]
    fn lost_in(&self) -> Option<&'static str> {
        self.inner.lost_in.map(|p| p.as_str())
    }
    /// Length of the whole test (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration
    }
    /// The no-load control (`control=True`): held when squeezed as long without gravity or
    /// shake (`None` when not run). A grasp lost there is lost to the simulation.
    #[getter]
    fn control_held(&self) -> Option<bool> {
        self.control.as_ref().map(|c| c.held)
    }
    /// Largest slip in the no-load control (m).
    #[getter]
    fn control_slip(&self) -> Option<f64> {
        self.control.as_ref().map(|c| c.slip)
    }
    /// Largest rotation in the no-load control (rad).
    #[getter]
    fn control_rotation(&self) -> Option<f64> {
        self.control.as_ref().map(|c| c.rotation)
    }
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Reduced<'py>> {
        reduce_through_new(
            slf.as_any(),
            &[
                "held",
                "slip",
                "rotation",
                "time_held",
                "lost_in",
                "duration",
                "control_held",
                "control_slip",
                "control_rotation",
            ],
        )
    }
    /// The fields as a dict (for JSON files).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("held", self.inner.held)?;
        d.set_item("slip", self.inner.slip)?;
        d.set_item("rotation", self.inner.rotation)?;
        d.set_item("time_held", self.inner.time_held)?;
        d.set_item("lost_in", self.lost_in())?;
        d.set_item("duration", self.inner.duration)?;
        d.set_item("control_held", self.control_held())?;
        d.set_item("control_slip", self.control_slip())?;
        d.set_item("control_rotation", self.control_rotation())?;
        Ok(d)
    }
    fn __repr__(&self) -> String {
        format!(
            "Validation(held={}, slip={:.4}, rotation={:.4}, lost_in={})",
            py_bool(self.inner.held),
            self.inner.slip,
            self.inner.rotation,
            py_option(self.lost_in().map(|p| format!("{p:?}")))
        )
    }
}

/// One simulated grasp: poses are 4×4 in the object frame, contact normals point into the
/// object.
#[pyclass(
    name = "Grasp",
    module = "sqgrasp_rs._core",
    frozen,
    eq,
    skip_from_py_object
)]
#[derive(Clone, PartialEq)]
pub struct PyGrasp {
    start: Matrix4<f64>,
    pose: Matrix4<f64>,
    /// The DOF values the hand closed from (`None` when unknown: a plan file that predates it).
    preshape: Option<Vec<f64>>,
    /// Whether the planner's refinement found it.
    refined: bool,
    dofs: Vec<f64>,
    joints: Vec<f64>,
    joint_names: Arc<Vec<String>>,
    contact_points: Vec<Point3<f64>>,
    contact_normals: Vec<Vector3<f64>>,
    contact_links: Vec<String>,
    status: String,
    quality: Option<PyGraspQuality>,
    node: Option<usize>,
    level: Option<usize>,
    validation: Option<PyValidation>,
}

impl PyGrasp {
    /// A grasp from a core outcome; `start` is the start pose as the caller gave it, the
    /// joint and link indices are named by `hand`, and `deferred_volume` computes the volume
    /// when it is first read (the outcome was scored without it).
    pub(crate) fn from_outcome(
        out: GraspOutcome,
        start: Matrix4<f64>,
        preshape: Vec<f64>,
        hand: &HandModel,
        joint_names: &Arc<Vec<String>>,
        deferred_volume: Option<&Arc<ContactScoring>>,
    ) -> Self {
        let links = hand.links();
        let quality = out.quality.map(|q| {
            let deferred = match (q.volume, deferred_volume) {
                (None, Some(scoring)) => Some(Arc::new(DeferredVolume {
                    scoring: Arc::clone(scoring),
                    points: out.contacts.iter().map(|c| c.point).collect(),
                    normals: out.contacts.iter().map(|c| c.normal).collect(),
                    value: OnceLock::new(),
                })),
                _ => None,
            };
            PyGraspQuality { inner: q, deferred }
        });
        PyGrasp {
            start,
            preshape: Some(preshape),
            refined: false,
            pose: out.pose.to_homogeneous(),
            dofs: out.dofs,
            joints: out.joints,
            joint_names: Arc::clone(joint_names),
            contact_points: out.contacts.iter().map(|c| c.point).collect(),
            contact_normals: out.contacts.iter().map(|c| c.normal).collect(),
            contact_links: out
                .contacts
                .iter()
                .map(|c| links[c.link].name.clone())
                .collect(),
            status: out.status.as_str().to_string(),
            quality,
            node: None,
            level: None,
            validation: None,
        }
    }

    /// A planned grasp, with its node, level and shake test.
    pub(crate) fn from_planned(
        g: PlannedGrasp,
        hand: &HandModel,
        joint_names: &Arc<Vec<String>>,
        deferred_volume: Option<&Arc<ContactScoring>>,
    ) -> Self {
        let PlannedGrasp {
            outcome,
            start,
            node,
            level,
            preshape,
            refined,
            validation,
            ..
        } = g;
        PyGrasp {
            node,
            level,
            refined,
            validation: validation.map(Into::into),
            ..PyGrasp::from_outcome(outcome, start, preshape, hand, joint_names, deferred_volume)
        }
    }

    /// The GWS volume (see [`PyGraspQuality::resolved_volume`]); `None` when not scored.
    fn resolved_volume(&self) -> Result<Option<f64>> {
        self.quality
            .as_ref()
            .map_or(Ok(None), PyGraspQuality::resolved_volume)
    }
}

/// The GWS volume of each grasp (0 where not computed), computing deferred volumes in
/// parallel without the GIL; each grasp keeps its volume, so reading it later is free. The
/// threads are plain scoped threads, as many as the core's pool has, not the pool itself: a
/// process forked after a plan (whose pool threads did not survive the fork) can still save it.
#[pyfunction]
pub fn grasp_volumes<'py>(
    py: Python<'py>,
    grasps: Vec<PyRef<'py, PyGrasp>>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let refs: Vec<&PyGrasp> = grasps.iter().map(|g| &**g).collect();
    let pending: Vec<&PyGrasp> = refs
        .iter()
        .copied()
        .filter(|g| g.quality.as_ref().is_some_and(|q| q.volume_pending()))
        .collect();
    py.detach(|| guarded(|| compute_in_threads(&pending)))?;
    let volumes = guarded(|| {
        refs.iter()
            .map(|g| Ok(g.resolved_volume()?.unwrap_or(0.0)))
            .collect::<Result<Vec<f64>>>()
    })?;
    Ok(volumes.into_pyarray(py))
}

/// Computes the deferred volumes of `grasps` on scoped threads taking the next grasp in turn
/// (a panic in one is raised again here, for [`guarded`]).
fn compute_in_threads(grasps: &[&PyGrasp]) -> Result<()> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let next = AtomicUsize::new(0);
    let threads = rayon::current_num_threads().clamp(1, grasps.len().max(1));
    std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(|| -> Result<()> {
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(g) = grasps.get(i) else {
                            return Ok(());
                        };
                        g.resolved_volume()?;
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .try_for_each(|w| w.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
    })
}

/// A grasp's pose: a rigid 4×4 transform ([`isometry_from_matrix`]'s test), kept as given.
fn matrix_from(a: &PyReadonlyArray2<'_, f64>, name: &str) -> Result<Matrix4<f64>> {
    let a = a.as_array();
    if a.shape() != [4, 4] {
        return Err(input_err!("{name} must be 4x4, got shape {:?}", a.shape()));
    }
    let m = Matrix4::from_fn(|r, c| a[[r, c]]);
    if isometry_from_matrix(&m).is_none() {
        return Err(input_err!(
            "{name} must be a rigid transform (finite, a rotation block orthonormal to \
             {ROTATION_TOLERANCE}, last row 0 0 0 1)"
        ));
    }
    Ok(m)
}

/// An object mass argument (kg) with the package's error for anything but a real number
/// (its range is the export's check). For `#[pyo3(from_py_with = mass_arg)]`.
fn mass_arg(obj: &Bound<'_, PyAny>) -> PyResult<f64> {
    <Option<f64> as super::convert::Keyword>::keyword(Some(obj.clone()), "mass")?
        .ok_or_else(|| to_py_err(input_err!("mass must be a real number, got None")))
}

/// Joint name -> value, as a dict or as (name, value) pairs: the names and the values, or an
/// `InputError` saying what the entries must be (PyO3's unnamed `TypeError` before).
fn joint_pairs(joints: &Bound<'_, PyAny>) -> PyResult<(Vec<String>, Vec<f64>)> {
    let pairs = match joints.cast::<PyDict>() {
        Ok(d) => d.items().extract::<Vec<(String, f64)>>(),
        Err(_) => joints.extract::<Vec<(String, f64)>>(),
    };
    let pairs = pairs.map_err(|_| {
        to_py_err(input_err!(
            "joints must map joint names to angles (a dict of str to float, or (name, angle) \
             pairs), got {}",
            super::convert::shown_py(joints)
        ))
    })?;
    if pairs.is_empty() {
        return Err(to_py_err(input_err!("joints must name at least one joint")));
    }
    Ok(pairs.into_iter().unzip())
}

/// DOF or joint values: every one finite.
fn finite_values(values: Vec<f64>, name: &str) -> Result<Vec<f64>> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(input_err!(
            "{name} must be finite, got {} at {i}",
            values[i]
        )),
        None => Ok(values),
    }
}

/// `Grasp(level=...)`: `None` or a level, 1 or more (a cut of m superquadrics is level m).
fn level_field(level: &Option<Bound<'_, PyAny>>) -> PyResult<Option<usize>> {
    let wanted = "a whole number >= 1 or None (a cut of m superquadrics is level m)";
    match optional_field::<usize>(level, "level", wanted)? {
        Some(0) => Err(to_py_err(input_err!("level must be {wanted}, got 0"))),
        level => Ok(level),
    }
}

/// A recorded grasp's contacts: finite points, finite non-zero normals, one each per link.
fn recorded_contacts(
    points: &PyReadonlyArray2<'_, f64>,
    normals: &PyReadonlyArray2<'_, f64>,
    links: usize,
) -> Result<(Vec<Point3<f64>>, Vec<Vector3<f64>>)> {
    let points = finite_points_from(points, "contact_points")?;
    let normals = finite_points_from(normals, "contact_normals")?;
    if let Some(i) = normals.iter().position(|n| n.coords == Vector3::zeros()) {
        return Err(input_err!(
            "contact_normals must be directions, got a zero one in row {i}"
        ));
    }
    if points.len() != normals.len() || points.len() != links {
        return Err(input_err!(
            "{} contact points, {} normals and {links} links disagree",
            points.len(),
            normals.len()
        ));
    }
    Ok((points, normals.into_iter().map(|p| p.coords).collect()))
}

/// A recorded grasp's preshape: one finite value per DOF (`dofs` of them), or none.
fn recorded_preshape(preshape: Option<Vec<f64>>, dofs: usize) -> Result<Option<Vec<f64>>> {
    if let Some(p) = &preshape {
        if p.len() != dofs {
            return Err(input_err!(
                "preshape has {} values and dofs {dofs}: each holds one value per DOF",
                p.len()
            ));
        }
        if p.iter().any(|v| !v.is_finite()) {
            return Err(input_err!("preshape must be finite, got {p:?}"));
        }
    }
    Ok(preshape)
}

/// `GraspQuality(wrenches=...)`: a count, named in its error (keeps the default 0 visible).
fn wrench_count(value: &Bound<'_, PyAny>) -> PyResult<usize> {
    field(value, "wrenches", "a whole number >= 0")
}

/// `Grasp(refined=...)`: a flag, named in its error (keeps the default False visible).
fn refined_flag(value: &Bound<'_, PyAny>) -> PyResult<bool> {
    flag(value, "refined")
}

#[pymethods]
impl PyGrasp {
    /// A grasp from its recorded fields (as a plan file holds them).
    #[new]
    #[pyo3(signature = (start_pose, pose, dofs, joints, contact_points, contact_normals,
                        contact_links, status, quality=None, node=None, level=None,
                        validation=None, preshape=None, refined=false))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        start_pose: Bound<'_, PyAny>,
        pose: Bound<'_, PyAny>,
        dofs: Bound<'_, PyAny>,
        joints: Bound<'_, PyAny>,
        contact_points: Bound<'_, PyAny>,
        contact_normals: Bound<'_, PyAny>,
        contact_links: Bound<'_, PyAny>,
        status: Bound<'_, PyAny>,
        quality: Option<Bound<'_, PyAny>>,
        node: Option<Bound<'_, PyAny>>,
        level: Option<Bound<'_, PyAny>>,
        validation: Option<Bound<'_, PyAny>>,
        preshape: Option<Bound<'_, PyAny>>,
        #[pyo3(from_py_with = refined_flag)] refined: bool,
    ) -> PyResult<Self> {
        let contact_links: Vec<String> =
            field(&contact_links, "contact_links", "a list of link names")?;
        let status: String = field(&status, "status", "text")?;
        let quality: Option<PyRef<'_, PyGraspQuality>> =
            optional_field(&quality, "quality", "a sg.GraspQuality or None")?;
        let node: Option<usize> = optional_field(&node, "node", "a whole number >= 0 or None")?;
        let level = level_field(&level)?;
        let validation: Option<PyRef<'_, PyValidation>> =
            optional_field(&validation, "validation", "a sg.Validation or None")?;
        let start_pose: PyReadonlyArray2<f64> = real_array(&start_pose, "start_pose")?;
        let pose: PyReadonlyArray2<f64> = real_array(&pose, "pose")?;
        let dofs: PyReadonlyArray1<f64> = real_array(&dofs, "dofs")?;
        let contact_points: PyReadonlyArray2<f64> = real_array(&contact_points, "contact_points")?;
        let contact_normals: PyReadonlyArray2<f64> =
            real_array(&contact_normals, "contact_normals")?;
        let preshape: Option<PyReadonlyArray1<f64>> = preshape
            .filter(|p| !p.is_none())
            .map(|p| real_array(&p, "preshape"))
            .transpose()?;
        let (joint_names, joint_values) = joint_pairs(&joints)?;
        guarded(|| {
            let (points, normals) =
                recorded_contacts(&contact_points, &contact_normals, contact_links.len())?;
            GraspStatus::from_name(&status)?;
            let (names, values) = (joint_names, finite_values(joint_values, "joints")?);
            let dofs = finite_values(dofs.as_array().to_vec(), "dofs")?;
            let preshape = recorded_preshape(preshape.map(|p| p.as_array().to_vec()), dofs.len())?;
            Ok(PyGrasp {
                start: matrix_from(&start_pose, "start_pose")?,
                preshape,
                refined,
                pose: matrix_from(&pose, "pose")?,
                dofs,
                joints: values,
                joint_names: Arc::new(names),
                contact_points: points,
                contact_normals: normals,
                contact_links,
                status,
                quality: quality.map(|q| q.clone()),
                node,
                level,
                validation: validation.map(|v| v.clone()),
            })
        })
    }

    /// A hash of the pose, DOFs and status, consistent with `==` (grasps stay usable in sets
    /// and as dict keys).
    fn __hash__(&self) -> u64 {
        use std::hash::{Hash, Hasher};
        let mut hasher = std::collections::hash_map::DefaultHasher::new();
        for v in self.pose.iter().chain(&self.dofs) {
            (v + 0.0).to_bits().hash(&mut hasher); // + 0.0: -0 and 0 are equal, so hash alike
        }
        self.status.hash(&mut hasher);
        hasher.finish()
    }
    /// The candidate's start pose (4×4), exactly as simulated.
    #[getter]
    fn start_pose<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix4_to_py(py, &self.start)
    }
    /// The palm pose after the approach (4×4).
    #[getter]
    fn pose<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix4_to_py(py, &self.pose)
    }
    /// The DOF values the hand closed from (its preshape; `None` for a grasp read from a plan
    /// file that predates the field): `simulate_grasp(hand, mesh, g.start_pose,
    /// dofs=g.preshape)` repeats the grasp.
    #[getter]
    fn preshape<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.preshape.clone().map(|p| p.into_pyarray(py))
    }
    /// Whether the planner's refinement found this grasp (a local search around one of the
    /// best grasps, whose node and level it keeps); `False` for a first-pass grasp, one built
    /// by hand or read from a plan file that predates the field.
    #[getter]
    fn refined(&self) -> bool {
        self.refined
    }
    /// DOF values after closing, in the hand's DOF order.
    #[getter]
    fn dofs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.dofs.clone().into_pyarray(py)
    }
    /// Joint name → angle after closing.
    #[getter]
    fn joints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (n, v) in self.joint_names.iter().zip(&self.joints) {
            d.set_item(n, v)?;
        }
        Ok(d)
    }
    /// (K, 3) contact points on the object.
    #[getter]
    fn contact_points<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        points_to_py(py, &self.contact_points)
    }
    /// (K, 3) contact normals, into the object.
    #[getter]
    fn contact_normals<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        vectors_to_py(py, &self.contact_normals)
    }
    /// The link of each contact.
    #[getter]
    fn contact_links(&self) -> Vec<String> {
        self.contact_links.clone()
    }
    /// "ok", "start_collision" or "no_contact".
    #[getter]
    fn status(&self) -> &str {
        &self.status
    }
    /// ε, volume and closure (`None` when the grasp was not scored).
    #[getter]
    fn quality(&self) -> Option<PyGraspQuality> {
        self.quality.clone()
    }
    /// ε (0 when not scored).
    #[getter]
    fn epsilon(&self) -> f64 {
        self.quality.as_ref().map_or(0.0, |q| q.inner.epsilon)
    }
    /// GWS volume (0 when not computed). Grasps from the planner and `simulate_grasp` compute
    /// it on first use (it is the costliest part of scoring), so ranking by ε never pays for
    /// it; `grasp_volumes` computes many at once in parallel.
    #[getter]
    fn volume(&self, py: Python<'_>) -> PyResult<f64> {
        Ok(py
            .detach(|| guarded(|| self.resolved_volume()))?
            .unwrap_or(0.0))
    }
    /// The tree node the candidate came from (`None`: not planned on a tree).
    #[getter]
    fn node(&self) -> Option<usize> {
        self.node
    }
    /// That node's level (the size of the smallest cut holding it).
    #[getter]
    fn level(&self) -> Option<usize> {
        self.level
    }
    /// The shake test, when the grasp was validated by its plan.
    #[getter]
    fn validation(&self) -> Option<PyValidation> {
        self.validation.clone()
    }
    /// A copy with the given fields replaced (the others as they are).
    #[pyo3(signature = (*, pose=None, dofs=None, joints=None, validation=None))]
    fn replace(
        &self,
        pose: Option<Bound<'_, PyAny>>,
        dofs: Option<Bound<'_, PyAny>>,
        joints: Option<Bound<'_, PyAny>>,
        validation: Option<Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let mut g = self.clone();
        if let Some(p) = pose.filter(|p| !p.is_none()) {
            let p: PyReadonlyArray2<f64> = real_array(&p, "pose")?;
            g.pose = guarded(|| matrix_from(&p, "pose"))?;
        }
        if let Some(d) = dofs.filter(|d| !d.is_none()) {
            let d: PyReadonlyArray1<f64> = real_array(&d, "dofs")?;
            let values = d.as_array().to_vec();
            if values.len() != g.dofs.len() {
                return Err(to_py_err(input_err!(
                    "dofs needs {} values (one per DOF), got {}",
                    g.dofs.len(),
                    values.len()
                )));
            }
            g.dofs = guarded(|| finite_values(values, "dofs"))?;
        }
        if let Some(j) = joints.filter(|j| !j.is_none()) {
            let (names, values) = joint_pairs(&j)?;
            g.joint_names = Arc::new(names);
            g.joints = guarded(|| finite_values(values, "joints"))?;
        }
        if let Some(v) = validation.filter(|v| !v.is_none()) {
            let v = v.cast::<PyValidation>().map_err(|_| {
                to_py_err(input_err!(
                    "validation must be a sg.Validation, got {}",
                    super::convert::shown_py(&v)
                ))
            })?;
            g.validation = Some(v.get().clone());
        }
        Ok(g)
    }
    /// A MuJoCo scene (MJCF) of `hand` at this grasp and the object `mesh`, written to `path`
    /// with an object of `mass` kg (built by the package's `sqgrasp_rs.export`, which owns the
    /// file format).
    #[pyo3(signature = (hand, mesh, path, mass=0.2))]
    fn to_mjcf<'py>(
        slf: Bound<'py, Self>,
        hand: Bound<'py, PyAny>,
        mesh: Bound<'py, PyAny>,
        path: Bound<'py, PyAny>,
        #[pyo3(from_py_with = mass_arg)] mass: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let export = slf.py().import("sqgrasp_rs.export")?;
        export.call_method1("grasp_to_mjcf", (slf, hand, mesh, path, mass))
    }
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Reduced<'py>> {
        reduce_through_new(
            slf.as_any(),
            &[
                "start_pose",
                "pose",
                "dofs",
                "joints",
                "contact_points",
                "contact_normals",
                "contact_links",
                "status",
                "quality",
                "node",
                "level",
                "validation",
                "preshape",
                "refined",
            ],
        )
    }
    fn __repr__(&self) -> String {
        format!(
            "Grasp(status={:?}, epsilon={:.4}, contacts={}, node={}, level={})",
            self.status,
            self.epsilon(),
            self.contact_links.len(),
            py_option(self.node),
            py_option(self.level)
        )
    }
}
