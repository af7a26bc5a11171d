//! `_core.plan`: the whole planner in one call, and its `PlanStats`.

use std::sync::{Arc, Mutex};

use nalgebra::{Point3, Vector3};
use numpy::{PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::convert::{optional_real, points_from, poses_from};
use super::decompose::PyDecompositionTree;
use super::errors::{guarded, interruptible, to_py_err};
use super::grasp::PyScene;
use super::hand::PyHandModel;
use super::options::count_from;
use super::options::PyPlanOptions;
use super::results::PyGrasp;
use crate::error::{input_err, Error};
use crate::plan::{PlanSource, PlanStats, Stage, DISTINCT_ANGLE, DISTINCT_POSITION};

/// What a plan did: counts of candidates and outcomes, seconds per stage of the core, and why
/// the plan holds no stable grasp when it holds none.
#[pyclass(
    name = "PlanStats",
    module = "sqgrasp_rs._core",
    frozen,
    skip_from_py_object
)]
pub struct PyPlanStats {
    inner: PlanStats,
}

#[pymethods]
impl PyPlanStats {
    /// Candidates generated.
    #[getter]
    fn candidates(&self) -> usize {
        self.inner.candidates
    }
    /// Candidates simulated on the mesh.
    #[getter]
    fn simulated(&self) -> usize {
        self.inner.simulated
    }
    /// Simulated grasps that touched the object.
    #[getter]
    fn touched(&self) -> usize {
        self.inner.touched
    }
    /// Touched grasps that are force-closed.
    #[getter]
    fn force_closed(&self) -> usize {
        self.inner.force_closed
    }
    /// Touched grasps with ε at or above the threshold.
    #[getter]
    fn stable(&self) -> usize {
        self.inner.stable
    }
    /// Why the plan holds no stable grasp (`None` when it holds one).
    #[getter]
    fn reason(&self) -> Option<String> {
        self.inner.reason.clone()
    }
    /// The statistics as the plan files store them (a dict of plain values).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &self.inner;
        let d = PyDict::new(py);
        d.set_item("candidates", s.candidates)?;
        d.set_item("simulated", s.simulated)?;
        d.set_item("touched", s.touched)?;
        let rejected = PyDict::new(py);
        rejected.set_item("start_collision", s.start_collision)?;
        rejected.set_item("no_contact", s.no_contact)?;
        d.set_item("rejected", rejected)?;
        d.set_item("force_closed", s.force_closed)?;
        d.set_item("stable", s.stable)?;
        d.set_item("threshold", s.threshold)?;
        d.set_item("strategy", s.strategy)?;
        let stages = PyDict::new(py);
        for (name, t) in &s.stage_seconds {
            stages.set_item(name, t)?;
        }
        d.set_item("stage_seconds", stages)?;
        let optional = [
            ("screened_out", s.screened_out),
            ("validated", s.validated),
            ("held", s.held),
            ("stable_held", s.stable_held),
            ("levels_planned", s.levels_planned),
            ("refine_simulated", s.refine_simulated),
            ("refined", s.refined),
        ];
        for (name, v) in optional {
            if let Some(v) = v {
                d.set_item(name, v)?;
            }
        }
        if let Some(r) = &s.reason {
            d.set_item("reason", r)?;
        }
        Ok(d)
    }
}

/// Plans grasps of `hand` on the scene's object: on the nodes of `tree`, or (strategy
/// "uniform") on the surface samples `points` with outward `normals`. Runs candidates,
/// screening, simulation and the shake test in the core, in parallel, without the GIL;
/// `progress(stage, done, total)` is called between batches (and Ctrl-C is honoured there).
/// Returns the touched grasps in candidate order and the statistics.
#[pyfunction]
#[pyo3(signature = (hand, scene, options=None, tree=None, points=None, normals=None,
                    progress=None))]
#[allow(clippy::too_many_arguments)]
pub fn plan(
    py: Python<'_>,
    hand: &PyHandModel,
    scene: &PyScene,
    options: Option<PyPlanOptions>,
    tree: Option<PyRef<'_, PyDecompositionTree>>,
    points: Option<PyReadonlyArray2<'_, f64>>,
    normals: Option<PyReadonlyArray2<'_, f64>>,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<(Vec<PyGrasp>, PyPlanStats)> {
    let mut opts = options.map(|o| o.inner).unwrap_or_default();
    // Ranking needs ε only: each grasp computes its volume when it is first read.
    let (simulate, deferred_volume) = opts.simulate.defer_volume(&hand.inner, &scene.inner);
    opts.simulate = simulate;
    let deferred_volume = deferred_volume.map(Arc::new);
    let surface = surface_from(points.as_ref(), normals.as_ref())?;
    let source = match (&tree, &surface) {
        (Some(t), None) => PlanSource::Tree(&t.inner),
        (None, Some((p, n))) => PlanSource::Surface {
            points: p,
            normals: n,
        },
        _ => {
            return Err(to_py_err(input_err!(
                "plan needs a tree, or surface points and normals (not both)"
            )))
        }
    };
    let callback = progress.map(Bound::unbind);
    // A Python error raised in the callback is kept here and raised once the core has stopped
    // (Ctrl-C is caught by `interruptible`, on the calling thread).
    let raised: Mutex<Option<PyErr>> = Mutex::new(None);
    let mut report = |stage: Stage, done: usize, total: usize| -> crate::Result<()> {
        Python::attach(|py| {
            let result = match &callback {
                Some(cb) => cb.call1(py, (stage.as_str(), done, total)).map(|_| ()),
                None => Ok(()),
            };
            result.map_err(|e| {
                if let Ok(mut slot) = raised.lock() {
                    *slot = Some(e);
                }
                Error::Plan("interrupted".into())
            })
        })
    };
    let result = interruptible(py, || {
        crate::plan::plan(
            &hand.inner,
            &hand.geometry,
            &scene.inner,
            source,
            &opts,
            &mut report,
        )
    });
    if let Some(e) = raised.into_inner().ok().flatten() {
        return Err(e);
    }
    let planned = result?;
    let grasps = planned
        .grasps
        .into_iter()
        .map(|g| PyGrasp::from_planned(g, &hand.inner, &hand.joint_names, deferred_volume.as_ref()))
        .collect();
    Ok((
        grasps,
        PyPlanStats {
            inner: planned.stats,
        },
    ))
}

/// The uniform strategy's surface samples and outward normals, when given (both or neither).
fn surface_from(
    points: Option<&PyReadonlyArray2<'_, f64>>,
    normals: Option<&PyReadonlyArray2<'_, f64>>,
) -> PyResult<Option<(Vec<Point3<f64>>, Vec<Vector3<f64>>)>> {
    match (points, normals) {
        (Some(p), Some(n)) => {
            let p = guarded(|| points_from(p, "points"))?;
            let n: Vec<Vector3<f64>> = guarded(|| points_from(n, "normals"))?
                .into_iter()
                .map(|q| q.coords)
                .collect();
            Ok(Some((p, n)))
        }
        (None, None) => Ok(None),
        _ => Err(to_py_err(input_err!(
            "give both points and normals, or neither"
        ))),
    }
}

/// Indices of the first `k` of `poses` ((N, 4, 4), best first) that are distinct: a pose is
/// skipped when an earlier chosen one has its palm within `position` (m) and its posed
/// `approach` axis (palm frame) within `angle` (rad).
#[pyfunction]
#[pyo3(signature = (poses, approach, k, position=None, angle=None))]
pub fn distinct(
    poses: PyReadonlyArray3<'_, f64>,
    approach: [f64; 3],
    k: Bound<'_, PyAny>,
    #[pyo3(from_py_with = optional_real)] position: Option<f64>,
    #[pyo3(from_py_with = optional_real)] angle: Option<f64>,
) -> PyResult<Vec<usize>> {
    guarded(|| {
        let k = count_from(&k, "k")?;
        let poses = poses_from(&poses)?;
        crate::plan::distinct(
            &poses,
            &Vector3::from(approach),
            k,
            position.unwrap_or(DISTINCT_POSITION),
            angle.unwrap_or(DISTINCT_ANGLE),
        )
    })
}
