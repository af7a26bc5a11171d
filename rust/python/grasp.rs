//! `_core.Scene` and `_core.simulate_grasp`.

use nalgebra::{Isometry3, Matrix4, Point3, Vector3};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::convert::{points_from, pose_from};
use super::errors::guarded;
use super::hand::PyHandModel;
use super::quality::quality_dict;
use crate::error::{input_err, Error};
use crate::grasp::{self, ConvexPiece, Obstacle, Scene, SimulateOptions};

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

/// Converts the collision pieces of a hand: (link, kind, 4x4 origin, params, vertices).
pub(crate) fn pieces_from(
    links: usize,
    pieces: Vec<(
        usize,
        String,
        PyReadonlyArray2<'_, f64>,
        Vec<f64>,
        Option<PyReadonlyArray2<'_, f64>>,
    )>,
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
        let piece = match kind.as_str() {
            "box" => match (positive(0), positive(1), positive(2)) {
                (Some(x), Some(y), Some(z)) => ConvexPiece::cuboid([x, y, z])?,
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
            "sphere" => ConvexPiece::ball(
                positive(0)
                    .ok_or_else(|| Error::Hand(format!("link {link}: sphere needs a radius")))?,
            ),
            "mesh" => {
                let v = vertices.ok_or_else(|| {
                    Error::Hand(format!("link {link}: mesh piece without vertices"))
                })?;
                ConvexPiece::hull(&points_from(&v, "mesh vertices")?)?
            }
            other => {
                return Err(Error::Hand(format!(
                    "link {link}: unknown collision kind {other:?}"
                )))
            }
        };
        geometry.pieces[link].push((iso, piece));
    }
    Ok(geometry)
}

/// Simulates one grasp; returns a dict (status, poses, dofs, joints, contacts, quality).
#[pyfunction]
#[pyo3(signature = (hand, scene, pose, dofs, approach, centre, max_radius, friction=1.0,
                    threshold=grasp::CONTACT_THRESHOLD, max_approach=grasp::MAX_APPROACH, volume=true))]
#[allow(clippy::too_many_arguments)]
pub fn simulate_grasp<'py>(
    py: Python<'py>,
    hand: &PyHandModel,
    scene: &PyScene,
    pose: PyReadonlyArray2<'py, f64>,
    dofs: PyReadonlyArray1<'py, f64>,
    approach: [f64; 3],
    centre: [f64; 3],
    max_radius: f64,
    friction: f64,
    threshold: f64,
    max_approach: f64,
    volume: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let start = guarded(|| pose_from(&pose, "pose"))?;
    let preshape = dofs.as_array().to_vec();
    let opts = SimulateOptions {
        threshold,
        max_approach,
        friction,
        centre: Point3::from(centre),
        max_radius,
        volume,
    };
    let approach = Vector3::from(approach);
    let out = py.detach(|| {
        guarded(|| {
            grasp::simulate_grasp(
                &hand.inner,
                &hand.geometry,
                &scene.inner,
                &start,
                &preshape,
                &approach,
                &opts,
            )
        })
    })?;
    let d = PyDict::new(py);
    d.set_item("status", out.status.as_str())?;
    d.set_item(
        "start_pose",
        super::convert::matrix4_to_py(py, &out.start_pose.to_homogeneous()),
    )?;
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
