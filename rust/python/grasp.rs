//! `_core.Scene`, `_core.simulate_grasps` and the candidate generators.

use std::sync::Arc;

use nalgebra::{Matrix4, Point3, Vector3};
use numpy::ndarray::Axis;
use numpy::{
    IntoPyArray, PyArray1, PyArray3, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
};
use pyo3::prelude::*;

use super::convert::optional_real;

use super::convert::{faces_from, points_from, poses_from, poses_to_py};
use super::errors::{guarded, interruptible, interruptible_owned};
use super::hand::PyHandModel;
use super::options::PySimulateOptions;
use super::results::PyGrasp;
use super::superquadric::PySuperquadric;
use crate::error::input_err;
use crate::geometry::unit_direction;
use crate::grasp::{self, ObjectFrame, Obstacle, Scene};
use crate::plan;

/// The object (a triangle mesh) and its obstacles, built once and reused for many grasps.
#[pyclass(
    name = "Scene",
    module = "sqgrasp_rs._core",
    frozen,
    skip_from_py_object
)]
pub struct PyScene {
    pub(crate) inner: Scene,
}

#[pymethods]
impl PyScene {
    /// The object mesh (closed: a watertight, consistently wound mesh), obstacle planes
    /// (point, normal: the normal side is free) and meshes (vertices, faces, closed: a solid
    /// on the side its faces point away from), and the object's torque reference
    /// (`centre` of mass and `max_radius`; default: the vertex centroid and its farthest
    /// vertex).
    #[new]
    #[pyo3(signature = (vertices, faces, closed, planes=Vec::new(), meshes=Vec::new(),
                        centre=None, max_radius=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        vertices: PyReadonlyArray2<'_, f64>,
        faces: PyReadonlyArray2<'_, i64>,
        closed: bool,
        planes: Vec<([f64; 3], [f64; 3])>,
        meshes: Vec<(PyReadonlyArray2<'_, f64>, PyReadonlyArray2<'_, i64>, bool)>,
        centre: Option<[f64; 3]>,
        #[pyo3(from_py_with = optional_real)] max_radius: Option<f64>,
    ) -> PyResult<Self> {
        let parts = guarded(|| {
            let v = points_from(&vertices, "vertices")?;
            let f = faces_from(&faces, v.len())?;
            let mut planes_checked = Vec::new();
            for (point, normal) in planes {
                let n = unit_direction(&Vector3::from(normal));
                let (Some(n), true) = (n, point.iter().all(|x| x.is_finite())) else {
                    return Err(input_err!(
                        "a plane needs a finite point and a finite, non-zero normal"
                    ));
                };
                planes_checked.push(Obstacle::Plane {
                    point: Point3::from(point),
                    normal: n,
                });
            }
            let mut obstacle_meshes = Vec::new();
            for (mv, mf, mesh_closed) in &meshes {
                let ov = points_from(mv, "obstacle vertices")?;
                let of = faces_from(mf, ov.len())?;
                obstacle_meshes.push((ov, of, *mesh_closed));
            }
            let frame = match (centre, max_radius) {
                (None, None) => None,
                (Some(c), Some(r)) => Some(ObjectFrame::new(Point3::from(c), r)?),
                _ => return Err(input_err!("give both centre and max_radius, or neither")),
            };
            Ok((v, f, planes_checked, obstacle_meshes, frame))
        })?;
        let (v, f, mut obstacles, obstacle_meshes, frame) = parts;
        // The bounding structures of a large mesh take a while: without the GIL, interruptible.
        let scene = interruptible_owned(py, move || {
            let object = grasp::trimesh(&v, &f, closed)?;
            for (ov, of, mesh_closed) in &obstacle_meshes {
                obstacles.push(Obstacle::Mesh {
                    mesh: Box::new(grasp::trimesh(ov, of, *mesh_closed)?),
                    closed: *mesh_closed,
                });
            }
            let scene = Scene::new(object, obstacles, closed);
            scene.check_obstacles()?;
            Ok(match frame {
                Some(f) => scene.with_frame(f),
                None => scene,
            })
        })?;
        Ok(PyScene { inner: scene })
    }

    /// A `MeshError` unless the object is of graspable size (`GRASPABLE_EXTENT`, m): the
    /// planner's check, asked before anything is computed on the mesh.
    fn check_graspable(&self) -> PyResult<()> {
        guarded(|| crate::plan::check_graspable(&self.inner))
    }

    /// The object's centre of mass (object frame, m).
    #[getter]
    fn centre(&self) -> [f64; 3] {
        self.inner.frame.centre.coords.into()
    }

    /// The largest distance from the centre to a vertex (m).
    #[getter]
    fn max_radius(&self) -> f64 {
        self.inner.frame.max_radius
    }
}

/// Candidate palm poses of `hand` on each superquadric: a list of (N_i, 4, 4) arrays (for a
/// parallel-jaw gripper at its default preshape, only those that fit its opening, and its
/// antipodal candidates).
#[pyfunction]
#[pyo3(signature = (hand, superquadrics, spacing=plan::DEFAULT_SPACING, standoff=plan::DEFAULT_STANDOFF))]
pub fn superquadric_candidates<'py>(
    py: Python<'py>,
    hand: &PyHandModel,
    superquadrics: Vec<PySuperquadric>,
    spacing: f64,
    standoff: f64,
) -> PyResult<Vec<Bound<'py, PyArray3<f64>>>> {
    let frame = hand.inner.grasp_frame().clone();
    let sets = py.detach(|| {
        guarded(|| {
            let jaw = plan::JawStroke::of(&hand.inner, &hand.geometry, &hand.inner.default_dofs())?;
            superquadrics
                .iter()
                .map(|sq| {
                    plan::superquadric_candidates(
                        &sq.inner,
                        spacing,
                        standoff,
                        &frame.approach,
                        &frame.thumb,
                        jaw.as_ref(),
                        plan::PAPER_THUMBS,
                    )
                })
                .collect::<crate::Result<Vec<_>>>()
        })
    })?;
    Ok(sets.iter().map(|s| poses_to_py(py, s)).collect())
}

/// Simulates many candidates in parallel (GIL released): a list of `Grasp`, in order.
#[pyfunction]
#[pyo3(signature = (hand, scene, poses, dofs=None, options=None))]
pub fn simulate_grasps(
    py: Python<'_>,
    hand: &PyHandModel,
    scene: &PyScene,
    poses: PyReadonlyArray3<'_, f64>,
    dofs: Option<PyReadonlyArray1<'_, f64>>,
    options: Option<PySimulateOptions>,
) -> PyResult<Vec<PyGrasp>> {
    let starts = guarded(|| poses_from(&poses))?;
    let preshape = dofs.map_or_else(|| hand.inner.default_dofs(), |d| d.as_array().to_vec());
    let opts = options.map(|o| o.inner).unwrap_or_default();
    let (opts, deferred_volume) = opts.defer_volume(&hand.inner, &scene.inner);
    let deferred_volume = deferred_volume.map(Arc::new);
    let outs = interruptible(py, || {
        plan::evaluate_candidates(
            &hand.inner,
            &hand.geometry,
            &scene.inner,
            &starts,
            &preshape,
            &opts,
        )
        .into_iter()
        .collect::<crate::Result<Vec<_>>>()
    })?;
    let given = poses.as_array();
    Ok(outs
        .into_iter()
        .enumerate()
        .map(|(i, o)| {
            let m = given.index_axis(Axis(0), i);
            let start = Matrix4::from_fn(|r, c| m[[r, c]]);
            PyGrasp::from_outcome(
                o,
                start,
                preshape.clone(),
                &hand.inner,
                &hand.joint_names,
                deferred_volume.as_ref(),
            )
        })
        .collect())
}

/// Screens candidates on one superquadric: each simulated on the superquadric with the scene's
/// obstacles, kept where ε there (torques about the scene's object frame) reaches `stable`. A
/// boolean mask in candidate order.
#[pyfunction]
#[pyo3(signature = (hand, scene, superquadric, poses, stable, dofs=None, options=None))]
#[allow(clippy::too_many_arguments)]
pub fn screen_candidates<'py>(
    py: Python<'py>,
    hand: &PyHandModel,
    scene: &PyScene,
    superquadric: &PySuperquadric,
    poses: PyReadonlyArray3<'py, f64>,
    stable: f64,
    dofs: Option<PyReadonlyArray1<'py, f64>>,
    options: Option<PySimulateOptions>,
) -> PyResult<Bound<'py, PyArray1<bool>>> {
    let starts = guarded(|| poses_from(&poses))?;
    let preshape = dofs.map_or_else(|| hand.inner.default_dofs(), |d| d.as_array().to_vec());
    let opts = options.map(|o| o.inner).unwrap_or_default();
    let keep = interruptible(py, || {
        plan::screen_candidates(
            &hand.inner,
            &hand.geometry,
            &superquadric.inner,
            &scene.inner,
            &starts,
            &preshape,
            &opts,
            stable,
        )
    })?;
    Ok(keep.into_pyarray(py))
}
