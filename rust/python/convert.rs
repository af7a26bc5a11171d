//! numpy ⇄ nalgebra conversions with shape checks (dtype is normalised by the Python layer).

use nalgebra::{
    Isometry3, Matrix3, Matrix4, Point3, Rotation3, Translation3, UnitQuaternion, Vector3,
};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;

use crate::error::{input_err, Result};

/// Largest deviation from orthonormality accepted in a pose's rotation block.
const ROTATION_TOLERANCE: f64 = 1e-6;

pub(crate) fn points_from(arr: &PyReadonlyArray2<'_, f64>, name: &str) -> Result<Vec<Point3<f64>>> {
    let a = arr.as_array();
    if a.ncols() != 3 {
        return Err(input_err!(
            "{name} must have shape (N, 3), got {:?}",
            a.shape()
        ));
    }
    Ok(a.rows()
        .into_iter()
        .map(|r| Point3::new(r[0], r[1], r[2]))
        .collect())
}

/// A rigid transform from a 4x4 matrix, or `None` if it is not one.
pub(crate) fn isometry_from_matrix(m: &Matrix4<f64>) -> Option<Isometry3<f64>> {
    let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
    let ok = m.iter().all(|v| v.is_finite())
        && (r.transpose() * r - Matrix3::identity()).abs().max() <= ROTATION_TOLERANCE
        && r.determinant() > 0.0
        && (m[(3, 0)].abs() + m[(3, 1)].abs() + m[(3, 2)].abs()) < ROTATION_TOLERANCE
        && (m[(3, 3)] - 1.0).abs() < ROTATION_TOLERANCE;
    ok.then(|| {
        let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
        Isometry3::from_parts(Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]), rotation)
    })
}

pub(crate) fn pose_from(arr: &PyReadonlyArray2<'_, f64>, name: &str) -> Result<Isometry3<f64>> {
    let a = arr.as_array();
    if a.shape() != [4, 4] {
        return Err(input_err!(
            "{name} must be a 4x4 matrix, got shape {:?}",
            a.shape()
        ));
    }
    if a.iter().any(|v| !v.is_finite()) {
        return Err(input_err!("{name} has NaN or infinite entries"));
    }
    let m = Matrix4::from_fn(|r, c| a[[r, c]]);
    isometry_from_matrix(&m).ok_or_else(|| {
        input_err!(
            "{name} must be a rigid transform: rotation block orthonormal with determinant +1, \
             last row [0, 0, 0, 1]"
        )
    })
}

pub(crate) fn matrix4_to_py<'py>(py: Python<'py>, m: &Matrix4<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((4, 4), |(r, c)| m[(r, c)]).into_pyarray(py)
}

pub(crate) fn points_to_py<'py>(py: Python<'py>, pts: &[Point3<f64>]) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((pts.len(), 3), |(i, k)| pts[i][k]).into_pyarray(py)
}

pub(crate) fn vectors_to_py<'py>(py: Python<'py>, v: &[Vector3<f64>]) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((v.len(), 3), |(i, k)| v[i][k]).into_pyarray(py)
}

pub(crate) fn values_to_py<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    v.into_pyarray(py)
}
