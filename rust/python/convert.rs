//! numpy ⇄ nalgebra conversions with shape checks (dtype is normalised by the Python layer).

use nalgebra::{Isometry3, Matrix4, Point3, Vector3};
use numpy::ndarray::Array2;
use numpy::ndarray::Array3;
use numpy::ndarray::Dimension;
use numpy::{
    IntoPyArray, PyArray, PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray,
    PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
};
use pyo3::prelude::*;

use super::errors::to_py_err;
use crate::error::{input_err, Error, Result};

pub(crate) use crate::geometry::isometry_from_matrix;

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

/// [`points_from`] that also rejects NaN and infinite coordinates.
pub(crate) fn finite_points_from(
    arr: &PyReadonlyArray2<'_, f64>,
    name: &str,
) -> Result<Vec<Point3<f64>>> {
    let pts = points_from(arr, name)?;
    match pts
        .iter()
        .position(|p| !p.coords.iter().all(|c| c.is_finite()))
    {
        Some(i) => Err(input_err!(
            "{name} contain NaN or infinite values (row {i})"
        )),
        None => Ok(pts),
    }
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
            isometry_from_matrix(&m).ok_or_else(|| input_err!("pose {i} is not a rigid transform"))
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

/// `value` as Python writes it: `None` or the value.
pub(crate) fn py_option<T: std::fmt::Display>(value: Option<T>) -> String {
    value.map_or_else(|| "None".to_string(), |v| v.to_string())
}

/// A bool as Python writes it.
pub(crate) fn py_bool(value: bool) -> &'static str {
    if value {
        "True"
    } else {
        "False"
    }
}

/// Whether `value` is a truth value: Python's `True`/`False`, or anything of a numpy boolean
/// dtype (`np.True_`, `np.array(True)`). Python takes them for 1 or 0 in arithmetic, but none
/// is ever a number, a count or an id here.
pub(crate) fn is_bool(value: &Bound<'_, PyAny>) -> bool {
    value.is_instance_of::<pyo3::types::PyBool>()
        || value
            .getattr("dtype")
            .and_then(|dtype| dtype.getattr("kind"))
            .and_then(|kind| kind.extract::<String>())
            .is_ok_and(|kind| kind == "b")
}

/// A Python integer as i128, saturating: an integer beyond i128 becomes its sign's extreme (so
/// a range check can reject it with its own message), a non-integer an `InputError`.
pub(crate) fn saturating_int(value: &Bound<'_, PyAny>, name: &str) -> PyResult<i128> {
    let is_bool = is_bool(value); // True would be 1
    if !is_bool {
        if let Ok(v) = value.extract::<i128>() {
            return Ok(v);
        }
    }
    let is_int = value.is_instance_of::<pyo3::types::PyInt>();
    if !is_int || is_bool {
        return Err(to_py_err(input_err!(
            "{name} must be an integer, got {}",
            value
                .get_type()
                .name()
                .map_or_else(|_| "?".into(), |n| n.to_string())
        )));
    }
    Ok(if value.gt(0)? { i128::MAX } else { i128::MIN })
}

/// A count argument converted with the package's errors: a negative, huge or non-integer value
/// is an `InputError` (pyo3's own conversion raises OverflowError or TypeError).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Count(pub usize);

impl<'a, 'py> FromPyObject<'a, 'py> for Count {
    type Error = PyErr;

    fn extract(obj: pyo3::Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let shown = || shown_py(&obj.to_owned());
        if is_bool(&obj) {
            return Err(to_py_err(input_err!("expected a count, got {}", shown())));
        }
        obj.extract::<usize>().map(Count).map_err(|_| {
            to_py_err(input_err!(
                "expected a non-negative integer, got {}",
                shown()
            ))
        })
    }
}

impl From<Count> for usize {
    fn from(c: Count) -> usize {
        c.0
    }
}

/// An optional real-number argument (`None` or anything `float()` takes) converted with the
/// package's errors: a string, a list or any other object is an `InputError`. For
/// `#[pyo3(from_py_with = optional_real)]`.
pub(crate) fn optional_real(obj: &Bound<'_, PyAny>) -> PyResult<Option<f64>> {
    if obj.is_none() {
        return Ok(None);
    }
    if obj.is_instance_of::<pyo3::types::PyString>() || is_bool(obj) {
        return Err(to_py_err(input_err!(
            "expected a real number, got {}",
            shown_py(obj)
        )));
    }
    obj.extract::<f64>()
        .map(Some)
        .map_err(|_| to_py_err(input_err!("expected a real number, got {}", shown_py(obj))))
}

/// `value` as a `T` (a number, a count, text, a class: never a truth value, which Python
/// would take for 1), or an `InputError` "`name` must be `what`, got …" in place of PyO3's
/// unnamed `TypeError` or `OverflowError`: for the fields of the classes users build
/// themselves (`Grasp(...)`, `GraspQuality(...)`, `Validation(...)`); [`flag`] for a flag.
pub(crate) fn field<'a, 'py, T>(value: &'a Bound<'py, PyAny>, name: &str, what: &str) -> PyResult<T>
where
    T: FromPyObject<'a, 'py>,
{
    let wrong = || to_py_err(input_err!("{name} must be {what}, got {}", shown_py(value)));
    if is_bool(value) {
        return Err(wrong());
    }
    value.extract::<T>().map_err(|_| wrong())
}

/// A flag field: `True` or `False` (numpy's too), or an `InputError` naming `name`.
pub(crate) fn flag(value: &Bound<'_, PyAny>, name: &str) -> PyResult<bool> {
    value.extract::<bool>().map_err(|_| {
        to_py_err(input_err!(
            "{name} must be True or False, got {}",
            shown_py(value)
        ))
    })
}

/// [`field`] for an argument that defaults to `None`: `None` when not given or `None`.
pub(crate) fn optional_field<'a, 'py, T>(
    value: &'a Option<Bound<'py, PyAny>>,
    name: &str,
    what: &str,
) -> PyResult<Option<T>>
where
    T: FromPyObject<'a, 'py>,
{
    value.as_ref().map(|v| field(v, name, what)).transpose()
}

/// Count arguments with the package's errors, each naming its argument, for
/// `#[pyo3(from_py_with = ...)]` (keeps a literal default visible in the signature, unlike a
/// [`Count`] parameter; PyO3 names the argument of a `TypeError` only).
macro_rules! count_args {
    ($($function:ident => $name:literal),* $(,)?) => {$(
        #[doc = concat!("The count argument `", $name, "`.")]
        pub(crate) fn $function(obj: &Bound<'_, PyAny>) -> PyResult<usize> {
            super::options::count_from(obj, $name).map_err(to_py_err)
        }
    )*};
}
count_args!(
    cone_edges_arg => "cone_edges",
    segments_arg => "segments",
    count_arg => "count",
    first_arg => "first",
);

/// An array argument of a class the user builds directly (`Grasp(...)`): anything numpy reads
/// as real numbers (a list, an int array), converted by the package's one rule
/// (`sqgrasp_rs._arrays.as_float_array`: an `InputError` for text, complex numbers or None),
/// then held to `D`'s number of dimensions; the caller checks the shape.
pub(crate) fn real_array<'py, D: Dimension>(
    value: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<PyReadonlyArray<'py, f64, D>> {
    if let Ok(a) = value.cast::<PyArray<f64, D>>() {
        return Ok(a.readonly()); // float64 already: what plan files and pickles pass
    }
    let array = value
        .py()
        .import("sqgrasp_rs._arrays")?
        .call_method1("as_float_array", (value, name))?;
    let shape = shown_py(&array.getattr("shape")?);
    match array.cast_into::<PyArray<f64, D>>() {
        Ok(a) => Ok(a.readonly()),
        Err(_) => Err(to_py_err(input_err!(
            "{name} must be a {}-D array, got shape {shape}",
            D::NDIM.unwrap_or(0)
        ))),
    }
}

/// Triangles `(F, 3)` as vertex indices, each naming one of `vertices` vertices.
pub(crate) fn faces_from(
    arr: &PyReadonlyArray2<'_, i64>,
    vertices: usize,
) -> Result<Vec<[u32; 3]>> {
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

/// The array's values, borrowed where they lie contiguously in memory, else copied.
pub(crate) fn in_place<'a>(array: &'a PyReadonlyArray1<'_, f64>) -> std::borrow::Cow<'a, [f64]> {
    match array.as_slice() {
        Ok(values) => std::borrow::Cow::Borrowed(values),
        Err(_) => std::borrow::Cow::Owned(array.as_array().to_vec()),
    }
}

/// How a Python value shows in an error message: its `repr`, so a string reads as one.
pub(crate) fn shown_py(value: &Bound<'_, PyAny>) -> String {
    value
        .repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "an object without a repr".into())
}

/// A keyword argument of an options constructor or of its `replace(...)`, converted with its
/// name in the error: an `InputError` that names the keyword and shows the value, where PyO3
/// would raise an unnamed `TypeError` (a string for a flag, say). `None` means "not given".
pub(crate) trait Keyword<'py>: Sized {
    /// The value of keyword `name` (`None` if not given).
    fn keyword(value: Option<Bound<'py, PyAny>>, name: &str) -> PyResult<Self>;
}

/// The value given, or `None`; `None` given is "not given".
fn given<'py>(value: Option<Bound<'py, PyAny>>) -> Option<Bound<'py, PyAny>> {
    value.filter(|v| !v.is_none())
}

impl<'py> Keyword<'py> for Option<Bound<'py, PyAny>> {
    fn keyword(value: Option<Bound<'py, PyAny>>, _name: &str) -> PyResult<Self> {
        Ok(given(value))
    }
}

impl<'py> Keyword<'py> for Option<f64> {
    fn keyword(value: Option<Bound<'py, PyAny>>, name: &str) -> PyResult<Self> {
        let Some(v) = given(value) else {
            return Ok(None);
        };
        let text_or_flag = v.is_instance_of::<pyo3::types::PyString>() || is_bool(&v);
        match v.extract::<f64>() {
            Ok(x) if !text_or_flag => Ok(Some(x)),
            _ => Err(to_py_err(input_err!(
                "{name} must be a real number, got {}",
                shown_py(&v)
            ))),
        }
    }
}

impl<'py> Keyword<'py> for Option<bool> {
    fn keyword(value: Option<Bound<'py, PyAny>>, name: &str) -> PyResult<Self> {
        let Some(v) = given(value) else {
            return Ok(None);
        };
        // PyO3 takes a Python bool or numpy's bool_, and nothing else (not 0 or 1).
        v.extract::<bool>().map(Some).map_err(|_| {
            to_py_err(input_err!(
                "{name} must be True or False, got {}",
                shown_py(&v)
            ))
        })
    }
}

impl<'py> Keyword<'py> for Option<String> {
    fn keyword(value: Option<Bound<'py, PyAny>>, name: &str) -> PyResult<Self> {
        let Some(v) = given(value) else {
            return Ok(None);
        };
        v.extract::<String>()
            .map(Some)
            .map_err(|_| to_py_err(input_err!("{name} must be a str, got {}", shown_py(&v))))
    }
}

impl<'py> Keyword<'py> for Option<usize> {
    fn keyword(value: Option<Bound<'py, PyAny>>, name: &str) -> PyResult<Self> {
        let Some(v) = given(value) else {
            return Ok(None);
        };
        super::options::count_from(&v, name)
            .map(Some)
            .map_err(to_py_err)
    }
}

impl<'py> Keyword<'py> for Option<[f64; 3]> {
    fn keyword(value: Option<Bound<'py, PyAny>>, name: &str) -> PyResult<Self> {
        let Some(v) = given(value) else {
            return Ok(None);
        };
        let parts: Option<Vec<f64>> = v.try_iter().ok().and_then(|items| {
            items
                .map(|item| {
                    let item = item.ok()?;
                    let real = !(item.is_instance_of::<pyo3::types::PyString>() || is_bool(&item));
                    item.extract::<f64>().ok().filter(|_| real)
                })
                .collect()
        });
        match parts.as_deref() {
            Some(&[x, y, z]) => Ok(Some([x, y, z])),
            _ => Err(to_py_err(input_err!(
                "{name} must be 3 real numbers, got {}",
                shown_py(&v)
            ))),
        }
    }
}

impl<'py> Keyword<'py> for Option<Bound<'py, pyo3::types::PyDict>> {
    fn keyword(value: Option<Bound<'py, PyAny>>, name: &str) -> PyResult<Self> {
        let Some(v) = given(value) else {
            return Ok(None);
        };
        v.cast::<pyo3::types::PyDict>()
            .map(|d| Some(d.clone()))
            .map_err(|_| to_py_err(input_err!("{name} must be a dict, got {}", shown_py(&v))))
    }
}

/// [`Keyword`] for an options pyclass taken as a keyword (a plan's `simulate` and `shake`).
macro_rules! keyword_pyclass {
    ($class:ty, $shown:literal) => {
        impl<'py> $crate::python::convert::Keyword<'py> for Option<$class> {
            fn keyword(value: Option<Bound<'py, PyAny>>, name: &str) -> PyResult<Self> {
                let Some(v) = value.filter(|v| !v.is_none()) else {
                    return Ok(None);
                };
                v.extract::<$class>().map(Some).map_err(|_| {
                    $crate::python::errors::to_py_err($crate::error::input_err!(
                        "{name} must be a {}, got {}",
                        $shown,
                        v.get_type()
                            .name()
                            .map(|n| n.to_string())
                            .unwrap_or_default()
                    ))
                })
            }
        }
    };
}
pub(crate) use keyword_pyclass;
