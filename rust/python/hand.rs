//! `_core.HandModel`: the kinematic hand (built from parsed URDF + spec data by the package).

use std::sync::Arc;

use nalgebra::{Isometry3, Matrix4, Unit, Vector3};
use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
};
use pyo3::prelude::*;

use super::convert::optional_real;

use super::convert::pose_from;
use super::convert::{points_from, poses_to_py};
use super::errors::guarded;
use crate::error::{Error, Result};
use crate::grasp::{self, ConvexPiece};
use crate::hand::{Dof, GraspFrame, HandModel, Joint, JointKind};

/// A hand's kinematics: links, joints with limits, DOFs with coupling ratios.
#[pyclass(
    name = "HandModel",
    module = "sqgrasp_rs._core",
    frozen,
    skip_from_py_object
)]
pub struct PyHandModel {
    pub(crate) inner: HandModel,
    pub(crate) geometry: crate::grasp::HandGeometry,
    /// Joint names in URDF order, shared by the grasps of this hand.
    pub(crate) joint_names: Arc<Vec<String>>,
}

/// The DOF arguments of `HandModel(...)`, one list each, a row per DOF.
struct DofColumns {
    names: Vec<String>,
    joints: Vec<Vec<(usize, f64)>>,
    closes: Vec<bool>,
    breakaway: Vec<bool>,
    defaults: Vec<Option<f64>>,
    forces: Vec<f64>,
    offsets: Option<Vec<Vec<f64>>>,
    preshapes: Option<Vec<Vec<f64>>>,
}

/// The DOFs of the columns (the core checks their values when the hand is built).
fn dofs_from(c: DofColumns) -> Result<Vec<Dof>> {
    let nd = c.names.len();
    if c.joints.len() != nd
        || c.closes.len() != nd
        || c.breakaway.len() != nd
        || c.defaults.len() != nd
        || c.forces.len() != nd
        || c.offsets.as_ref().is_some_and(|o| o.len() != nd)
        || c.preshapes.as_ref().is_some_and(|o| o.len() != nd)
    {
        return Err(Error::Hand("dof arrays disagree in length".into()));
    }
    Ok((0..nd)
        .map(|d| {
            let plain = Dof::new(c.names[d].clone(), c.joints[d].clone());
            Dof {
                closes: c.closes[d],
                breakaway: c.breakaway[d],
                default: c.defaults[d],
                force: c.forces[d],
                offsets: c
                    .offsets
                    .as_ref()
                    .map_or(plain.offsets.clone(), |o| o[d].clone()),
                preshapes: c.preshapes.as_ref().map_or_else(Vec::new, |p| p[d].clone()),
                ..plain
            }
        })
        .collect())
}

/// The grasp frame of a spec: each value not given is the core's default, all checked.
fn grasp_frame_from(
    approach: Option<[f64; 3]>,
    thumb: Option<[f64; 3]>,
    friction: Option<f64>,
    torsion: Option<f64>,
) -> Result<GraspFrame> {
    let defaults = GraspFrame::default();
    GraspFrame::new(
        approach.map_or(defaults.approach, Vector3::from),
        thumb.map_or(defaults.thumb, Vector3::from),
        friction.unwrap_or(defaults.friction),
        torsion.unwrap_or(defaults.torsion),
    )
}

#[pymethods]
impl PyHandModel {
    #[new]
    #[pyo3(signature = (name, link_names, palm, joint_names, joint_kinds, joint_links,
                        joint_origins, joint_axes, joint_limits, dof_names, dof_joints,
                        dof_closes, dof_breakaway, dof_defaults, dof_forces, pieces,
                        approach=None, thumb=None, friction=None, dof_offsets=None,
                        torsion=None, dof_preshapes=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        name: String,
        link_names: Vec<String>,
        palm: usize,
        joint_names: Vec<String>,
        joint_kinds: Vec<String>,
        joint_links: Vec<(usize, usize)>,
        joint_origins: PyReadonlyArray3<'_, f64>,
        joint_axes: PyReadonlyArray2<'_, f64>,
        joint_limits: PyReadonlyArray2<'_, f64>,
        dof_names: Vec<String>,
        dof_joints: Vec<Vec<(usize, f64)>>,
        dof_closes: Vec<bool>,
        dof_breakaway: Vec<bool>,
        dof_defaults: Vec<Option<f64>>,
        dof_forces: Vec<f64>,
        pieces: Vec<PieceSpec<'_>>,
        approach: Option<[f64; 3]>,
        thumb: Option<[f64; 3]>,
        #[pyo3(from_py_with = optional_real)] friction: Option<f64>,
        dof_offsets: Option<Vec<Vec<f64>>>,
        #[pyo3(from_py_with = optional_real)] torsion: Option<f64>,
        dof_preshapes: Option<Vec<Vec<f64>>>,
    ) -> PyResult<Self> {
        guarded(|| {
            let joints = joints_from(
                &joint_names,
                &joint_kinds,
                &joint_links,
                &joint_origins,
                &joint_axes,
                &joint_limits,
            )?;
            let dofs = dofs_from(DofColumns {
                names: dof_names,
                joints: dof_joints,
                closes: dof_closes,
                breakaway: dof_breakaway,
                defaults: dof_defaults,
                forces: dof_forces,
                offsets: dof_offsets,
                preshapes: dof_preshapes,
            })?;
            let links = link_names.len();
            let frame = grasp_frame_from(approach, thumb, friction, torsion)?;
            let names = Arc::new(joint_names.clone());
            let inner =
                HandModel::new(name, link_names, joints, dofs, palm)?.with_grasp_frame(frame);
            let geometry = pieces_from(links, pieces)?;
            Ok(PyHandModel {
                inner,
                geometry,
                joint_names: names,
            })
        })
    }

    /// Palm-frame approach direction.
    #[getter]
    fn approach(&self) -> [f64; 3] {
        self.inner.grasp_frame().approach.into()
    }

    /// Palm-frame thumb direction.
    #[getter]
    fn thumb(&self) -> [f64; 3] {
        self.inner.grasp_frame().thumb.into()
    }

    /// Finger friction of the grasp spec.
    #[getter]
    fn friction(&self) -> f64 {
        self.inner.grasp_frame().friction
    }

    /// Soft-finger torsional friction radius of the grasp spec (m; 0: point contacts).
    #[getter]
    fn torsion(&self) -> f64 {
        self.inner.grasp_frame().torsion
    }

    /// (D,) DOF defaults.
    #[getter]
    fn default_dofs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.default_dofs().into_pyarray(py)
    }

    /// (D, 2) DOF ranges implied by the joint limits.
    #[getter]
    fn dof_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let d = self.inner.dofs();
        Array2::from_shape_fn(
            (d.len(), 2),
            |(i, k)| if k == 0 { d[i].lower } else { d[i].upper },
        )
        .into_pyarray(py)
    }

    /// (J,) joint angles for DOF values.
    fn joint_values<'py>(
        &self,
        py: Python<'py>,
        dofs: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let v = dofs.as_array().to_vec();
        guarded(|| self.inner.check_dof_values(&v))?;
        Ok(guarded(|| self.inner.joint_values(&v))?.into_pyarray(py))
    }

    /// (J,) the joints' rest values (0, or the nearer limit when 0 lies outside them).
    fn rest_joints<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.rest_joint_values().into_pyarray(py)
    }

    /// (L, 4, 4) link poses for the palm at `pose` and joint angles (J,) in URDF joint order.
    fn link_poses_from_joints<'py>(
        &self,
        py: Python<'py>,
        pose: PyReadonlyArray2<'py, f64>,
        joints: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let palm = guarded(|| pose_from(&pose, "pose"))?;
        let q = joints.as_array().to_vec();
        guarded(|| self.inner.check_joint_values(&q))?;
        let poses = self.inner.link_poses_from_joints(&palm, &q);
        Ok(poses_to_py(py, &poses))
    }

    /// (L, 4, 4) link poses in the object frame for the palm at `pose` and DOF values.
    fn link_poses<'py>(
        &self,
        py: Python<'py>,
        pose: PyReadonlyArray2<'py, f64>,
        dofs: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let palm = guarded(|| pose_from(&pose, "pose"))?;
        let v = dofs.as_array().to_vec();
        guarded(|| self.inner.check_dof_values(&v))?;
        let poses = guarded(|| self.inner.link_poses(&palm, &v))?;
        Ok(poses_to_py(py, &poses))
    }
}

/// A collision piece as Python passes it: (link, kind, 4x4 origin, params, vertices).
type PieceSpec<'py> = (
    usize,
    String,
    PyReadonlyArray2<'py, f64>,
    Vec<f64>,
    Option<PyReadonlyArray2<'py, f64>>,
);

/// Converts the collision pieces of a hand.
fn pieces_from(links: usize, pieces: Vec<PieceSpec<'_>>) -> crate::Result<grasp::HandGeometry> {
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

/// The joints of a hand from the constructor's per-joint arrays (URDF order).
fn joints_from(
    names: &[String],
    kinds: &[String],
    links: &[(usize, usize)],
    origins: &PyReadonlyArray3<'_, f64>,
    axes: &PyReadonlyArray2<'_, f64>,
    limits: &PyReadonlyArray2<'_, f64>,
) -> crate::Result<Vec<Joint>> {
    let nj = names.len();
    let (origins, axes, limits) = (origins.as_array(), axes.as_array(), limits.as_array());
    if kinds.len() != nj
        || links.len() != nj
        || origins.shape() != [nj, 4, 4]
        || axes.shape() != [nj, 3]
        || limits.shape() != [nj, 2]
    {
        return Err(Error::Hand("joint arrays disagree in length".into()));
    }
    (0..nj)
        .map(|j| {
            let name = names[j].clone();
            let kind = match kinds[j].as_str() {
                "revolute" => JointKind::Revolute,
                "prismatic" => JointKind::Prismatic,
                "fixed" => JointKind::Fixed,
                other => {
                    return Err(Error::Hand(format!(
                        "joint {name}: unsupported type {other:?}"
                    )))
                }
            };
            let m = Matrix4::from_fn(|r, c| origins[[j, r, c]]);
            let axis = Vector3::new(axes[[j, 0]], axes[[j, 1]], axes[[j, 2]]);
            let axis = Unit::try_new(axis, 1e-12)
                .ok_or_else(|| Error::Hand(format!("joint {name}: zero axis")))?;
            Ok(Joint {
                origin: super::convert::isometry_from_matrix(&m).ok_or_else(|| {
                    Error::Hand(format!("joint {name}: origin is not a rigid transform"))
                })?,
                kind,
                parent: links[j].0,
                child: links[j].1,
                axis,
                lower: limits[[j, 0]],
                upper: limits[[j, 1]],
                name,
            })
        })
        .collect()
}
