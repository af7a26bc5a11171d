//! `_core.Scene` and `_core.simulate_grasp`.

use nalgebra::{Isometry3, Matrix4, Point3, Vector3};
use numpy::ndarray::Array3;
use numpy::ndarray::{Array2, ArrayView2, Axis};
use numpy::{
    IntoPyArray, PyArray1, PyArray3, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::convert::points_from;
use super::errors::guarded;
use super::hand::PyHandModel;
use super::quality::quality_dict;
use super::superquadric::PySuperquadric;
use crate::error::{input_err, Error};
use crate::grasp::{self, ConvexPiece, Obstacle, Scene, SimulateOptions};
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

fn faces_from(arr: &PyReadonlyArray2<'_, i64>, vertices: usize) -> crate::Result<Vec<[u32; 3]>> {
    let a = arr.as_array();
    if a.ncols() != 3 {
        return Err(input_err!(
            "faces must have shape (F, 3), got {:?}",
            a.shape()
        ));
    }
    a.rows()
        .into_iter()
        .map(|r| {
            let f = [r[0], r[1], r[2]];
            if f.iter().any(|&i| i < 0 || i as usize >= vertices) {
                Err(Error::Mesh(format!("face {f:?} indexes a missing vertex")))
            } else {
                Ok(f.map(|i| i as u32))
            }
        })
        .collect()
}

#[pymethods]
impl PyScene {
    #[new]
    #[pyo3(signature = (vertices, faces, closed, planes=Vec::new(), meshes=Vec::new()))]
    fn new(
        vertices: PyReadonlyArray2<'_, f64>,
        faces: PyReadonlyArray2<'_, i64>,
        closed: bool,
        planes: Vec<([f64; 3], [f64; 3])>,
        meshes: Vec<(PyReadonlyArray2<'_, f64>, PyReadonlyArray2<'_, i64>)>,
    ) -> PyResult<Self> {
        guarded(|| {
            let v = points_from(&vertices, "vertices")?;
            let f = faces_from(&faces, v.len())?;
            let object = grasp::trimesh(&v, &f, closed)?;
            let mut obstacles = Vec::new();
            for (point, normal) in planes {
                let n = Vector3::from(normal);
                if !(n.norm() > 0.0 && n.iter().chain(point.iter()).all(|x| x.is_finite())) {
                    return Err(input_err!(
                        "a plane needs a finite point and a non-zero normal"
                    ));
                }
                obstacles.push(Obstacle::Plane {
                    point: Point3::from(point),
                    normal: n,
                });
            }
            for (mv, mf) in &meshes {
                let v = points_from(mv, "obstacle vertices")?;
                let f = faces_from(mf, v.len())?;
                obstacles.push(Obstacle::Mesh(Box::new(grasp::trimesh(&v, &f, false)?)));
            }
            Ok(PyScene {
                inner: Scene::new(object, obstacles, closed),
            })
        })
    }
}

/// A collision piece as Python passes it: (link, kind, 4x4 origin, params, vertices).
pub(crate) type PieceSpec<'py> = (
    usize,
    String,
    PyReadonlyArray2<'py, f64>,
    Vec<f64>,
    Option<PyReadonlyArray2<'py, f64>>,
);

/// Converts the collision pieces of a hand.
pub(crate) fn pieces_from(
    links: usize,
    pieces: Vec<PieceSpec<'_>>,
) -> crate::Result<grasp::HandGeometry> {
    let mut geometry = grasp::HandGeometry {
        pieces: vec![Vec::new(); links],
    };
    for (link, kind, origin, params, vertices) in pieces {
        if link >= links {
            return Err(Error::Hand(format!(
                "collision piece of unknown link {link}"
            )));
        }
        let o = origin.as_array();
        let m = Matrix4::from_fn(|r, c| o[[r, c]]);
        let iso: Isometry3<f64> = super::convert::isometry_from_matrix(&m)
            .ok_or_else(|| Error::Hand(format!("collision origin of link {link} is not rigid")))?;
        let positive = |k: usize| params.get(k).copied().filter(|x| x.is_finite() && *x > 0.0);
        let (frame, piece) =
            match kind.as_str() {
                "box" => match (positive(0), positive(1), positive(2)) {
                    (Some(x), Some(y), Some(z)) => {
                        (Isometry3::identity(), ConvexPiece::cuboid([x, y, z])?)
                    }
                    _ => {
                        return Err(Error::Hand(format!(
                            "link {link}: box needs 3 positive sizes"
                        )))
                    }
                },
                "cylinder" => match (positive(0), positive(1)) {
                    (Some(r), Some(l)) => ConvexPiece::cylinder(r, l)?,
                    _ => {
                        return Err(Error::Hand(format!(
                            "link {link}: cylinder needs radius and length"
                        )))
                    }
                },
                "sphere" => (
                    Isometry3::identity(),
                    ConvexPiece::ball(positive(0).ok_or_else(|| {
                        Error::Hand(format!("link {link}: sphere needs a radius"))
                    })?),
                ),
                "mesh" => {
                    let v = vertices.ok_or_else(|| {
                        Error::Hand(format!("link {link}: mesh piece without vertices"))
                    })?;
                    (
                        Isometry3::identity(),
                        ConvexPiece::hull(&points_from(&v, "mesh vertices")?)?,
                    )
                }
                other => {
                    return Err(Error::Hand(format!(
                        "link {link}: unknown collision kind {other:?}"
                    )))
                }
            };
        geometry.pieces[link].push((iso * frame, piece));
    }
    Ok(geometry)
}

/// A result dict; `start` is the start pose exactly as the caller gave it, so re-simulating a
/// recorded grasp repeats it bit for bit (a round trip through a quaternion is not exact).
fn outcome_dict<'py>(
    py: Python<'py>,
    out: &grasp::GraspOutcome,
    start: ArrayView2<'_, f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("status", out.status.as_str())?;
    d.set_item("start_pose", start.to_owned().into_pyarray(py))?;
    d.set_item(
        "pose",
        super::convert::matrix4_to_py(py, &out.pose.to_homogeneous()),
    )?;
    d.set_item("dofs", out.dofs.clone().into_pyarray(py))?;
    d.set_item("joints", out.joints.clone().into_pyarray(py))?;
    let c = &out.contacts;
    d.set_item(
        "contact_points",
        Array2::from_shape_fn((c.len(), 3), |(i, k)| c[i].point[k]).into_pyarray(py),
    )?;
    d.set_item(
        "contact_normals",
        Array2::from_shape_fn((c.len(), 3), |(i, k)| c[i].normal[k]).into_pyarray(py),
    )?;
    d.set_item(
        "contact_links",
        c.iter().map(|x| x.link).collect::<Vec<_>>(),
    )?;
    match &out.quality {
        Some(q) => d.set_item("quality", quality_dict(py, q)?)?,
        None => d.set_item("quality", py.None())?,
    }
    Ok(d)
}

pub(crate) fn poses_from(arr: &PyReadonlyArray3<'_, f64>) -> crate::Result<Vec<Isometry3<f64>>> {
    let a = arr.as_array();
    if a.ndim() != 3 || a.shape()[1..] != [4, 4] {
        return Err(input_err!(
            "poses must have shape (N, 4, 4), got {:?}",
            a.shape()
        ));
    }
    (0..a.shape()[0])
        .map(|i| {
            let m = Matrix4::from_fn(|r, c| a[[i, r, c]]);
            super::convert::isometry_from_matrix(&m)
                .ok_or_else(|| input_err!("pose {i} is not a rigid transform"))
        })
        .collect()
}

/// (N, 4, 4) homogeneous matrices of rigid transforms.
pub(crate) fn poses_to_py<'py>(
    py: Python<'py>,
    poses: &[Isometry3<f64>],
) -> Bound<'py, PyArray3<f64>> {
    let mats: Vec<Matrix4<f64>> = poses.iter().map(|p| p.to_homogeneous()).collect();
    Array3::from_shape_fn((mats.len(), 4, 4), |(i, r, c)| mats[i][(r, c)]).into_pyarray(py)
}

/// Candidate palm poses on each superquadric: a list of (N_i, 4, 4) arrays.
#[pyfunction]
#[pyo3(signature = (superquadrics, spacing, standoff, approach, thumb))]
pub fn superquadric_candidates<'py>(
    py: Python<'py>,
    superquadrics: Vec<PySuperquadric>,
    spacing: f64,
    standoff: f64,
    approach: [f64; 3],
    thumb: [f64; 3],
) -> PyResult<Vec<Bound<'py, PyArray3<f64>>>> {
    let (a, t) = (Vector3::from(approach), Vector3::from(thumb));
    let sets = py.detach(|| {
        guarded(|| {
            superquadrics
                .iter()
                .map(|sq| plan::superquadric_candidates(&sq.inner, spacing, standoff, &a, &t))
                .collect::<crate::Result<Vec<_>>>()
        })
    })?;
    Ok(sets.iter().map(|s| poses_to_py(py, s)).collect())
}

/// Candidate palm poses from surface points, outward normals and reference axes.
#[pyfunction]
pub fn surface_candidates<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f64>,
    normals: PyReadonlyArray2<'py, f64>,
    axes: PyReadonlyArray2<'py, f64>,
    standoff: f64,
    approach: [f64; 3],
    thumb: [f64; 3],
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let p = guarded(|| points_from(&points, "points"))?;
    let n: Vec<Vector3<f64>> = guarded(|| points_from(&normals, "normals"))?
        .iter()
        .map(|q| q.coords)
        .collect();
    let e: Vec<Vector3<f64>> = guarded(|| points_from(&axes, "axes"))?
        .iter()
        .map(|q| q.coords)
        .collect();
    if p.len() != n.len() {
        return Err(super::errors::to_py_err(input_err!(
            "{} points but {} normals",
            p.len(),
            n.len()
        )));
    }
    let poses = plan::surface_candidates(
        &p,
        &n,
        &e,
        standoff,
        &Vector3::from(approach),
        &Vector3::from(thumb),
    );
    Ok(poses_to_py(py, &poses))
}

/// Simulates many candidates in parallel (GIL released); a list of result dicts in order.
#[pyfunction]
#[pyo3(signature = (hand, scene, poses, dofs, approach, centre, max_radius, friction=1.0,
                    threshold=grasp::CONTACT_THRESHOLD, max_approach=grasp::MAX_APPROACH, volume=true,
                    self_collision=false))]
#[allow(clippy::too_many_arguments)]
pub fn simulate_grasps<'py>(
    py: Python<'py>,
    hand: &PyHandModel,
    scene: &PyScene,
    poses: PyReadonlyArray3<'py, f64>,
    dofs: PyReadonlyArray1<'py, f64>,
    approach: [f64; 3],
    centre: [f64; 3],
    max_radius: f64,
    friction: f64,
    threshold: f64,
    max_approach: f64,
    volume: bool,
    self_collision: bool,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let starts = guarded(|| poses_from(&poses))?;
    let preshape = dofs.as_array().to_vec();
    let opts = SimulateOptions {
        threshold,
        max_approach,
        friction,
        centre: Point3::from(centre),
        max_radius,
        volume,
        score: true,
        self_collision,
    };
    let approach = Vector3::from(approach);
    let outs = py.detach(|| {
        guarded(|| {
            plan::evaluate_candidates(
                &hand.inner,
                &hand.geometry,
                &scene.inner,
                &starts,
                &preshape,
                &approach,
                &opts,
            )
            .into_iter()
            .collect::<crate::Result<Vec<_>>>()
        })
    })?;
    let given = poses.as_array();
    outs.iter()
        .enumerate()
        .map(|(i, o)| outcome_dict(py, o, given.index_axis(Axis(0), i)))
        .collect()
}

/// Screens one superquadric's candidates: simulated on the superquadric with the scene's
/// obstacles, kept where ε there (torques about the object's `centre`) reaches `stable`. A
/// boolean mask in candidate order.
#[pyfunction]
#[pyo3(signature = (hand, scene, superquadric, poses, dofs, approach, centre, max_radius,
                    stable, friction=1.0, threshold=grasp::CONTACT_THRESHOLD,
                    self_collision=false))]
#[allow(clippy::too_many_arguments)]
pub fn screen_candidates<'py>(
    py: Python<'py>,
    hand: &PyHandModel,
    scene: &PyScene,
    superquadric: &PySuperquadric,
    poses: PyReadonlyArray3<'py, f64>,
    dofs: PyReadonlyArray1<'py, f64>,
    approach: [f64; 3],
    centre: [f64; 3],
    max_radius: f64,
    stable: f64,
    friction: f64,
    threshold: f64,
    self_collision: bool,
) -> PyResult<Bound<'py, PyArray1<bool>>> {
    let starts = guarded(|| poses_from(&poses))?;
    let preshape = dofs.as_array().to_vec();
    let opts = SimulateOptions {
        threshold,
        friction,
        centre: Point3::from(centre),
        max_radius,
        self_collision,
        ..SimulateOptions::default()
    };
    let approach = Vector3::from(approach);
    let keep = py.detach(|| {
        guarded(|| {
            plan::screen_candidates(
                &hand.inner,
                &hand.geometry,
                &superquadric.inner,
                &scene.inner.obstacles,
                &starts,
                &preshape,
                &approach,
                &opts,
                stable,
            )
        })
    })?;
    Ok(keep.into_pyarray(py))
}
