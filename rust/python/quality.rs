//! `_core.grasp_quality`, `_core.epsilon_at_least`, `_core.grasp_wrenches`,
//! `_core.wrench_space_quality`.

use nalgebra::{Point3, Vector3};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

use super::convert::{cone_edges_arg, points_from};
use super::errors::{guarded, interruptible_if};
use super::results::PyGraspQuality;
use crate::error::input_err;
use crate::quality::{self, QualityOptions, WrenchSpace};

fn vec3(v: &Option<PyReadonlyArray1<'_, f64>>, name: &str) -> crate::Result<Option<Vector3<f64>>> {
    match v {
        None => Ok(None),
        Some(a) => {
            let a = a.as_array();
            if a.len() != 3 || a.iter().any(|x| !x.is_finite()) {
                return Err(input_err!("{name} must be 3 finite numbers"));
            }
            Ok(Some(Vector3::new(a[0], a[1], a[2])))
        }
    }
}

/// Wrenches from which a hull may take long enough to want Ctrl-C (12 contacts × 8 edges, 96
/// wrenches, take about 13 ms; ε of a few thousand, seconds).
const LONG_HULL_WRENCHES: usize = 1024;

/// Whether a quality call should run interruptibly: many L1 wrenches, or any L∞ space.
fn is_long(contacts: usize, cone_edges: usize, gws: &str) -> bool {
    gws != "L1" || contacts.saturating_mul(cone_edges) >= LONG_HULL_WRENCHES
}

/// The task wrench argument: 6 finite numbers, or none.
fn task_from(task_wrench: &Option<PyReadonlyArray1<'_, f64>>) -> crate::Result<Option<[f64; 6]>> {
    let Some(a) = task_wrench else {
        return Ok(None);
    };
    let a = a.as_array();
    if a.len() != 6 || a.iter().any(|x| !x.is_finite()) {
        return Err(input_err!("task_wrench must be 6 finite numbers"));
    }
    Ok(Some([a[0], a[1], a[2], a[3], a[4], a[5]]))
}

#[allow(clippy::too_many_arguments)]
fn options(
    friction: f64,
    cone_edges: usize,
    gws: &str,
    torsion: f64,
    gravity: &Option<PyReadonlyArray1<'_, f64>>,
    task_wrench: &Option<PyReadonlyArray1<'_, f64>>,
) -> crate::Result<QualityOptions> {
    let space = match gws {
        "L1" | "l1" => WrenchSpace::L1,
        "Linf" | "LInf" | "linf" => WrenchSpace::LInf,
        other => return Err(input_err!("gws must be \"L1\" or \"Linf\", got {other:?}")),
    };
    let task = task_from(task_wrench)?;
    Ok(QualityOptions {
        friction,
        cone_edges,
        space,
        torsion,
        gravity: vec3(gravity, "gravity")?,
        task_wrench: task,
        volume: true,
    })
}

fn contacts(
    points: &PyReadonlyArray2<'_, f64>,
    normals: &PyReadonlyArray2<'_, f64>,
    centre: &PyReadonlyArray1<'_, f64>,
) -> crate::Result<(Vec<Point3<f64>>, Vec<Vector3<f64>>, Point3<f64>)> {
    let p = points_from(points, "points")?;
    let n: Vec<Vector3<f64>> = points_from(normals, "normals")?
        .into_iter()
        .map(|q| q.coords)
        .collect();
    let c = vec3(&Some(centre.clone()), "centre")?.unwrap_or_default();
    if p.iter().any(|q| !q.coords.iter().all(|x| x.is_finite())) {
        return Err(input_err!("contact points contain NaN or infinite values"));
    }
    // A simulated contact without a normal gives a degenerate grasp in the core; one given
    // here is a malformed argument.
    if let Some(i) = n
        .iter()
        .position(|v| !(v.iter().all(|x| x.is_finite()) && v.amax() > 0.0))
    {
        return Err(input_err!(
            "normals must be finite and non-zero, got {:?} in row {i}",
            n[i].as_slice()
        ));
    }
    Ok((p, n, Point3::from(c)))
}

/// ε and volume of the grasp wrench space of point contacts.
#[pyfunction]
#[pyo3(signature = (points, normals, centre, max_radius, friction=quality::DEFAULT_FRICTION, cone_edges=quality::DEFAULT_CONE_EDGES, gws="L1",
                    torsion=0.0, gravity=None, task_wrench=None, volume=true))]
#[allow(clippy::too_many_arguments)]
pub fn grasp_quality<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f64>,
    normals: PyReadonlyArray2<'py, f64>,
    centre: PyReadonlyArray1<'py, f64>,
    max_radius: f64,
    friction: f64,
    #[pyo3(from_py_with = cone_edges_arg)] cone_edges: usize,
    gws: &str,
    torsion: f64,
    gravity: Option<PyReadonlyArray1<'py, f64>>,
    task_wrench: Option<PyReadonlyArray1<'py, f64>>,
    volume: bool,
) -> PyResult<PyGraspQuality> {
    let (p, n, c) = guarded(|| contacts(&points, &normals, &centre))?;
    let mut opts = guarded(|| options(friction, cone_edges, gws, torsion, &gravity, &task_wrench))?;
    opts.volume = volume;
    let long = is_long(p.len(), cone_edges, gws);
    let q = interruptible_if(py, long, || {
        quality::grasp_quality(&p, &n, &c, max_radius, &opts)
    })?;
    Ok(q.into())
}

/// Whether ε ≥ `threshold`: the same answer as `grasp_quality(..).epsilon >= threshold`, sooner.
#[pyfunction]
#[pyo3(signature = (points, normals, centre, max_radius, threshold, friction=quality::DEFAULT_FRICTION, cone_edges=quality::DEFAULT_CONE_EDGES,
                    gws="L1", torsion=0.0, gravity=None, task_wrench=None))]
#[allow(clippy::too_many_arguments)]
pub fn epsilon_at_least<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f64>,
    normals: PyReadonlyArray2<'py, f64>,
    centre: PyReadonlyArray1<'py, f64>,
    max_radius: f64,
    threshold: f64,
    friction: f64,
    #[pyo3(from_py_with = cone_edges_arg)] cone_edges: usize,
    gws: &str,
    torsion: f64,
    gravity: Option<PyReadonlyArray1<'py, f64>>,
    task_wrench: Option<PyReadonlyArray1<'py, f64>>,
) -> PyResult<bool> {
    let (p, n, c) = guarded(|| contacts(&points, &normals, &centre))?;
    let opts = guarded(|| options(friction, cone_edges, gws, torsion, &gravity, &task_wrench))?;
    interruptible_if(py, is_long(p.len(), cone_edges, gws), || {
        quality::epsilon_at_least(&p, &n, &c, max_radius, &opts, threshold)
    })
}

/// The (W, 6) wrenches whose hull is the grasp wrench space.
#[pyfunction]
#[pyo3(signature = (points, normals, centre, max_radius, friction=quality::DEFAULT_FRICTION, cone_edges=quality::DEFAULT_CONE_EDGES, gws="L1",
                    torsion=0.0, gravity=None))]
#[allow(clippy::too_many_arguments)]
pub fn grasp_wrenches<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f64>,
    normals: PyReadonlyArray2<'py, f64>,
    centre: PyReadonlyArray1<'py, f64>,
    max_radius: f64,
    friction: f64,
    #[pyo3(from_py_with = cone_edges_arg)] cone_edges: usize,
    gws: &str,
    torsion: f64,
    gravity: Option<PyReadonlyArray1<'py, f64>>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (p, n, c) = guarded(|| contacts(&points, &normals, &centre))?;
    let opts = guarded(|| options(friction, cone_edges, gws, torsion, &gravity, &None))?;
    let w = guarded(|| quality::grasp_wrenches(&p, &n, &c, max_radius, &opts))?;
    Ok(Array2::from_shape_fn((w.len(), 6), |(i, k)| w[i][k]).into_pyarray(py))
}

/// ε and volume of the hull of arbitrary (W, 6) wrenches.
#[pyfunction]
#[pyo3(signature = (wrenches, task_wrench=None, volume=true))]
pub fn wrench_space_quality<'py>(
    py: Python<'py>,
    wrenches: PyReadonlyArray2<'py, f64>,
    task_wrench: Option<PyReadonlyArray1<'py, f64>>,
    volume: bool,
) -> PyResult<PyGraspQuality> {
    let a = wrenches.as_array();
    if a.ncols() != 6 {
        return Err(super::errors::to_py_err(input_err!(
            "wrenches must have shape (W, 6), got {:?}",
            a.shape()
        )));
    }
    if let Some(i) = a
        .rows()
        .into_iter()
        .position(|r| !r.iter().all(|x| x.is_finite()))
    {
        return Err(super::errors::to_py_err(input_err!(
            "wrenches contain NaN or infinite values (row {i})"
        )));
    }
    let w: Vec<[f64; 6]> = a
        .rows()
        .into_iter()
        .map(|r| [r[0], r[1], r[2], r[3], r[4], r[5]])
        .collect();
    let task = guarded(|| task_from(&task_wrench))?;
    let q = interruptible_if(py, w.len() >= LONG_HULL_WRENCHES, || {
        Ok(quality::wrench_space_quality(&w, task, volume))
    })?;
    Ok(q.into())
}
