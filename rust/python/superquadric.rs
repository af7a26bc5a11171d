//! `_core.Superquadric` and `_core.fit_superquadric`.

use nalgebra::{Isometry3, Matrix4, Point3, Vector3};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::convert::{
    count_arg, faces_from, field, finite_points_from, first_arg, in_place, matrix4_to_py,
    points_from, points_to_py, pose_from, saturating_int, segments_arg, values_to_py,
    vectors_to_py,
};
use super::errors::{guarded, interruptible, to_py_err};
use super::results::{reduce_through_new, Reduced};
use crate::error::input_err;
use crate::geometry::{farthest_point_sampling, StopRule, SurfaceDraws};
use crate::superquadric::{self as sq, CutPlane, FitOptions, FitReport, StartKind, Superquadric};

/// A superquadric: sizes (a1, a2, a3) in metres, shape exponents (ε1, ε2), and a 4x4 pose
/// mapping local coordinates into the object frame.
#[pyclass(
    name = "Superquadric",
    module = "sqgrasp_rs._core",
    subclass,
    frozen,
    from_py_object
)]
#[derive(Clone)]
pub struct PySuperquadric {
    pub(crate) inner: Superquadric,
    /// The pose exactly as given (or as computed once from the fit), so that reading `pose` and
    /// building a new superquadric from it round-trips bit for bit.
    pose_matrix: Matrix4<f64>,
}

impl PySuperquadric {
    pub(crate) fn from_core(inner: Superquadric) -> Self {
        let pose_matrix = inner.pose().to_homogeneous();
        PySuperquadric { inner, pose_matrix }
    }
}

fn entries(v: &PyReadonlyArray1<'_, f64>, len: usize, name: &str) -> crate::Result<Vec<f64>> {
    let v = v.as_array().to_vec();
    if v.len() == len {
        Ok(v)
    } else {
        Err(input_err!("{name} needs {len} entries, got {}", v.len()))
    }
}

#[pymethods]
impl PySuperquadric {
    #[new]
    #[pyo3(signature = (scale, shape, pose=None))]
    fn new(
        scale: PyReadonlyArray1<'_, f64>,
        shape: PyReadonlyArray1<'_, f64>,
        pose: Option<PyReadonlyArray2<'_, f64>>,
    ) -> PyResult<Self> {
        guarded(|| {
            let s = entries(&scale, 3, "scale (a1, a2, a3)")?;
            let e = entries(&shape, 2, "shape (e1, e2)")?;
            let (iso, matrix) = match &pose {
                Some(p) => {
                    let a = p.as_array();
                    (pose_from(p, "pose")?, Matrix4::from_fn(|r, c| a[[r, c]]))
                }
                None => (Isometry3::identity(), Matrix4::identity()),
            };
            Ok(PySuperquadric {
                inner: Superquadric::new([s[0], s[1], s[2]], [e[0], e[1]], iso)?,
                pose_matrix: matrix,
            })
        })
    }

    /// Sizes (a1, a2, a3) along the local axes, metres.
    #[getter]
    fn scale<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.scale().as_slice().to_vec().into_pyarray(py)
    }

    /// Shape exponents (e1, e2): e1 shapes the z profile, e2 the xy section.
    #[getter]
    fn shape<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.shape().to_vec().into_pyarray(py)
    }

    /// 4x4 local-to-object transform.
    #[getter]
    fn pose<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix4_to_py(py, &self.pose_matrix)
    }

    /// Inside-outside function F per point: < 1 inside, 1 on the surface, > 1 outside.
    fn inside_outside<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let pts = guarded(|| finite_points_from(&points, "points"))?;
        let v = py.detach(|| pts.iter().map(|p| self.inner.inside_outside(p)).collect());
        Ok(values_to_py(py, v))
    }

    /// Radial Euclidean distance per point (signed: positive outside).
    #[pyo3(signature = (points, signed=false))]
    fn radial_distance<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
        signed: bool,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let pts = guarded(|| finite_points_from(&points, "points"))?;
        let v = py.detach(|| {
            pts.iter()
                .map(|p| self.inner.radial_distance(p, signed))
                .collect()
        });
        Ok(values_to_py(py, v))
    }

    /// Outward unit normals of the level sets of F through the points.
    fn normals<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let pts = guarded(|| finite_points_from(&points, "points"))?;
        let v: Vec<Vector3<f64>> =
            py.detach(|| pts.iter().map(|p| self.inner.outward_normal(p)).collect());
        Ok(vectors_to_py(py, &v))
    }

    /// Surface points along the rays from the centre through the points.
    fn project<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let pts = guarded(|| finite_points_from(&points, "points"))?;
        let v: Vec<Point3<f64>> = py.detach(|| {
            pts.iter()
                .map(|p| self.inner.radial_projection(p))
                .collect()
        });
        Ok(points_to_py(py, &v))
    }

    /// Closed-form volume, cubic metres.
    fn volume(&self) -> f64 {
        self.inner.volume()
    }

    /// Even surface samples about `spacing` apart and their outward normals.
    #[pyo3(signature = (spacing=crate::plan::DEFAULT_SPACING))]
    fn sample_surface<'py>(
        &self,
        py: Python<'py>,
        spacing: f64,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
        let (p, n) = interruptible(py, || self.inner.sample_surface(spacing))?;
        Ok((points_to_py(py, &p), vectors_to_py(py, &n)))
    }

    /// A closed outward triangle mesh: (vertices (V, 3), faces (F, 3) int64).
    #[pyo3(signature = (segments=64))]
    fn tessellate<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = segments_arg)] segments: usize,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<i64>>)> {
        let mesh = guarded(|| self.inner.tessellate(segments))?;
        let faces = Array2::from_shape_fn((mesh.faces.len(), 3), |(i, k)| mesh.faces[i][k] as i64);
        Ok((points_to_py(py, &mesh.vertices), faces.into_pyarray(py)))
    }

    fn __getnewargs__<'py>(
        &self,
        py: Python<'py>,
    ) -> (
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray2<f64>>,
    ) {
        (self.scale(py), self.shape(py), self.pose(py))
    }
}

/// Options of the superquadric fit, with the core's defaults: the volume factor, the most
/// points fitted (an even subsample of larger clouds), the points and iterations each start is
/// screened with, the refinement's iteration cap, the seed, and the two-sided term (off: the
/// paper's fit) with its weight λ.
#[pyclass(
    name = "FitOptions",
    module = "sqgrasp_rs._core",
    frozen,
    eq,
    from_py_object
)]
#[derive(Clone)]
pub struct PyFitOptions {
    pub(crate) inner: FitOptions,
}

impl PartialEq for PyFitOptions {
    fn eq(&self, other: &Self) -> bool {
        format!("{:?}", self.inner) == format!("{:?}", other.inner)
    }
}

macro_rules! fit_options_methods {
    ($($field:ident: $ty:ty),* $(,)?) => {
        /// The keywords of the constructor and of `replace(...)`.
        const FIT_KEYWORDS: &[&str] = &["seed", $(stringify!($field)),*];

        impl PyFitOptions {
            #[allow(clippy::too_many_arguments)]
            fn overlay<'py>(
                mut self,
                seed: Option<Bound<'py, PyAny>>,
                $($field: Option<Bound<'py, PyAny>>),*
            ) -> PyResult<Self> {
                $(
                    let value = <Option<$ty> as super::convert::Keyword<'py>>::keyword(
                        $field,
                        stringify!($field),
                    )?;
                    if let Some(v) = value {
                        self.inner.$field = v;
                    }
                )*
                if let Some(s) = &seed {
                    self.inner.seed = super::options::seed_from(s).map_err(to_py_err)?;
                }
                self.inner.check().map_err(to_py_err)?;
                Ok(self)
            }
        }

        #[pymethods]
        impl PyFitOptions {
            #[new]
            #[pyo3(signature = (*, seed=None, $($field=None,)* **unknown))]
            #[allow(clippy::too_many_arguments)]
            fn new(
                seed: Option<Bound<'_, PyAny>>,
                $($field: Option<Bound<'_, PyAny>>,)*
                unknown: Option<&Bound<'_, PyDict>>,
            ) -> PyResult<Self> {
                super::options::reject_unknown("FitOptions", FIT_KEYWORDS, unknown)?;
                PyFitOptions { inner: FitOptions { parallel: true, ..FitOptions::default() } }
                    .overlay(seed, $($field),*)
            }

            /// A copy with the given fields replaced.
            #[pyo3(signature = (*, seed=None, $($field=None,)* **unknown))]
            #[allow(clippy::too_many_arguments)]
            fn replace(
                &self,
                seed: Option<Bound<'_, PyAny>>,
                $($field: Option<Bound<'_, PyAny>>,)*
                unknown: Option<&Bound<'_, PyDict>>,
            ) -> PyResult<Self> {
                super::options::reject_unknown("FitOptions", FIT_KEYWORDS, unknown)?;
                self.clone().overlay(seed, $($field),*)
            }

            /// The constructor's keywords that rebuild these options (pickle and copy use them).
            fn __getnewargs_ex__<'py>(
                slf: &Bound<'py, Self>,
            ) -> PyResult<super::options::NewArgs<'py>> {
                super::options::keywords_from_getters(
                    slf.as_any(),
                    FIT_KEYWORDS,
                )
            }

            /// Seed of the subsampling.
            #[getter]
            fn seed(&self) -> u64 {
                self.inner.seed
            }
            $(
                #[getter]
                fn $field(&self) -> $ty {
                    self.inner.$field
                }
            )*
            fn __repr__(&self) -> String {
                let mut out = format!("FitOptions(seed={}", self.inner.seed);
                $(out.push_str(&format!(", {}={:?}", stringify!($field), self.inner.$field));)*
                out.replace("true", "True").replace("false", "False") + ")"
            }
        }
    };
}

fit_options_methods!(
    volume_factor: bool,
    max_points: usize,
    screen_points: usize,
    screen_iterations: usize,
    max_iterations: usize,
    two_sided: bool,
    surface_weight: f64,
);

/// How a fit went: the mean |radial distance| (m) over all the input points, the final cost,
/// the winning start's iterations, the winning start (`principal_axis_k`: the k-th principal
/// axis as local z, `cut_plane_k`: the same centred on the cut plane, `warm_i`: the i-th warm
/// start), every start with its screening cost, and the points fitted after subsampling.
#[pyclass(
    name = "FitReport",
    module = "sqgrasp_rs._core",
    frozen,
    eq,
    skip_from_py_object
)]
#[derive(PartialEq)]
pub struct PyFitReport {
    mean_radial_error: f64,
    cost: f64,
    iterations: usize,
    start: StartKind,
    start_costs: Vec<(StartKind, f64)>,
    points_used: usize,
}

impl From<&FitReport> for PyFitReport {
    fn from(r: &FitReport) -> Self {
        PyFitReport {
            mean_radial_error: r.mean_radial_error,
            cost: r.cost,
            iterations: r.iterations,
            start: r.start,
            start_costs: r.start_costs.clone(),
            points_used: r.points_used,
        }
    }
}

#[pymethods]
impl PyFitReport {
    /// A report from its recorded fields (as `pickle` and `copy` rebuild one).
    #[new]
    #[pyo3(signature = (mean_radial_error, cost, iterations, start, start_costs, points_used))]
    fn new(
        mean_radial_error: Bound<'_, PyAny>,
        cost: Bound<'_, PyAny>,
        iterations: Bound<'_, PyAny>,
        start: Bound<'_, PyAny>,
        start_costs: Bound<'_, PyAny>,
        points_used: Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        let whole = "a whole number >= 0";
        let mean_radial_error = field(&mean_radial_error, "mean_radial_error", "a real number")?;
        let cost = field(&cost, "cost", "a real number")?;
        let iterations = field(&iterations, "iterations", whole)?;
        let start: String = field(&start, "start", "a start's name")?;
        let start_costs: Vec<(String, f64)> = field(
            &start_costs,
            "start_costs",
            "a list of (start's name, cost) pairs",
        )?;
        let points_used = field(&points_used, "points_used", whole)?;
        let (start, start_costs) =
            guarded(|| FitReport::recorded_starts(mean_radial_error, cost, &start, &start_costs))?;
        Ok(PyFitReport {
            mean_radial_error,
            cost,
            iterations,
            start,
            start_costs,
            points_used,
        })
    }
    /// A hash consistent with `==`.
    fn __hash__(&self) -> u64 {
        use std::hash::{Hash, Hasher};
        let mut hasher = std::collections::hash_map::DefaultHasher::new();
        (self.mean_radial_error + 0.0).to_bits().hash(&mut hasher);
        (self.cost + 0.0).to_bits().hash(&mut hasher);
        (self.iterations, &self.start, self.points_used).hash(&mut hasher);
        hasher.finish()
    }
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Reduced<'py>> {
        reduce_through_new(
            slf.as_any(),
            &[
                "mean_radial_error",
                "cost",
                "iterations",
                "start",
                "start_costs",
                "points_used",
            ],
        )
    }
    /// Mean |radial distance| over all the input points (m).
    #[getter]
    fn mean_radial_error(&self) -> f64 {
        self.mean_radial_error
    }
    /// Final LM cost (sum of squared residuals over the fitting set).
    #[getter]
    fn cost(&self) -> f64 {
        self.cost
    }
    /// LM iterations of the winning start (screening plus refinement).
    #[getter]
    fn iterations(&self) -> usize {
        self.iterations
    }
    /// The start that won.
    #[getter]
    fn start(&self) -> String {
        self.start.to_string()
    }
    /// Every start with its screening cost, in the order tried.
    #[getter]
    fn start_costs(&self) -> Vec<(String, f64)> {
        self.start_costs
            .iter()
            .map(|(k, c)| (k.to_string(), *c))
            .collect()
    }
    /// Points the fit ran on after subsampling.
    #[getter]
    fn points_used(&self) -> usize {
        self.points_used
    }
    fn __repr__(&self) -> String {
        format!(
            "FitReport(mean_radial_error={:.3e}, iterations={}, start={:?}, points_used={})",
            self.mean_radial_error,
            self.iterations,
            self.start.to_string(),
            self.points_used
        )
    }
}

/// Multi-start bounded Levenberg–Marquardt fit on the radial Euclidean distance (two-sided
/// when the options say so), with extra starts on a cut plane and from warm starts. Returns
/// the core superquadric and its `FitReport`.
#[pyfunction]
#[pyo3(signature = (points, options=None, cut_point=None, cut_normal=None, warm_starts=Vec::new()))]
pub fn fit_superquadric<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f64>,
    options: Option<PyFitOptions>,
    cut_point: Option<PyReadonlyArray1<'py, f64>>,
    cut_normal: Option<PyReadonlyArray1<'py, f64>>,
    warm_starts: Vec<PySuperquadric>,
) -> PyResult<(PySuperquadric, PyFitReport)> {
    let pts = guarded(|| points_from(&points, "points"))?;
    let cut_plane = match (&cut_point, &cut_normal) {
        (Some(p), Some(n)) => {
            let (p, n) = (p.as_array(), n.as_array());
            if p.len() != 3 || n.len() != 3 {
                return Err(to_py_err(input_err!(
                    "cut_point and cut_normal need 3 entries each"
                )));
            }
            Some(CutPlane {
                point: Point3::new(p[0], p[1], p[2]),
                normal: Vector3::new(n[0], n[1], n[2]),
            })
        }
        (None, None) => None,
        _ => {
            return Err(to_py_err(input_err!(
                "give both cut_point and cut_normal, or neither"
            )))
        }
    };
    let base = options.map_or_else(
        || FitOptions {
            parallel: true,
            ..FitOptions::default()
        },
        |o| o.inner,
    );
    let opts = FitOptions {
        cut_plane,
        warm_starts: warm_starts.into_iter().map(|w| w.inner).collect(),
        allow_flat: false,
        ..base
    };
    let report = interruptible(py, || sq::fit_superquadric(&pts, &opts))?;
    let info = PyFitReport::from(&report);
    Ok((PySuperquadric::from_core(report.superquadric), info))
}

/// Checks a surface-sampling request (`count` samples from `count × oversample` draws) against
/// `max_samples` (default `MAX_SURFACE_SAMPLES`); raises `InputError` naming the limit.
#[pyfunction]
#[pyo3(signature = (count, oversample, max_samples=None))]
pub fn check_sample_budget(
    count: &Bound<'_, PyAny>,
    oversample: &Bound<'_, PyAny>,
    max_samples: Option<&Bound<'_, PyAny>>,
) -> PyResult<()> {
    let count = saturating_int(count, "count")?;
    let oversample = saturating_int(oversample, "oversample")?;
    let max = max_samples
        .map(|m| saturating_int(m, "max_samples"))
        .transpose()?;
    guarded(|| crate::geometry::check_sample_budget(count, oversample, max))
}

/// An even sampling of a mesh surface from random draws: draw `i` on the face where
/// `face_cdf` first exceeds `w[i]`, at the uniform pair (`u[i]`, `v[i]`) on it, thinned by
/// farthest-point sampling to `count`. Returns the kept samples' faces and points. The draws
/// are read in place with the GIL released: no other thread may write to them meanwhile.
#[pyfunction]
#[pyo3(signature = (vertices, triangles, face_cdf, w, u, v, count))]
#[allow(clippy::too_many_arguments)]
pub fn even_surface_samples<'py>(
    py: Python<'py>,
    vertices: PyReadonlyArray2<'py, f64>,
    triangles: PyReadonlyArray2<'py, i64>,
    face_cdf: PyReadonlyArray1<'py, f64>,
    w: PyReadonlyArray1<'py, f64>,
    u: PyReadonlyArray1<'py, f64>,
    v: PyReadonlyArray1<'py, f64>,
    #[pyo3(from_py_with = count_arg)] count: usize,
) -> PyResult<(Bound<'py, PyArray1<i64>>, Bound<'py, PyArray2<f64>>)> {
    let vertices = guarded(|| finite_points_from(&vertices, "vertices"))?;
    let triangles = guarded(|| faces_from(&triangles, vertices.len()))?;
    // Read in place (a copy of four million draws costs more than making their points).
    let [face_cdf, w, u, v] = [&face_cdf, &w, &u, &v].map(in_place);
    let (faces, points) = interruptible(py, || {
        let draws = SurfaceDraws {
            vertices: &vertices,
            triangles: &triangles,
            face_cdf: &face_cdf,
            w: &w,
            u: &u,
            v: &v,
        };
        crate::geometry::even_surface_samples(&draws, count)
    })?;
    let faces: Vec<i64> = faces.into_iter().map(|f| f as i64).collect();
    Ok((faces.into_pyarray(py), points_to_py(py, &points)))
}

/// Whether the (N, 3) `points` lie in a plane or on a line: the core's coplanarity test, with
/// its tolerance `DEGENERATE_RATIO` (the thinnest principal spread over the widest).
#[pyfunction]
pub fn is_flat(points: PyReadonlyArray2<'_, f64>) -> PyResult<bool> {
    let pts = guarded(|| finite_points_from(&points, "points"))?;
    Ok(crate::geometry::is_flat(&pts))
}

/// The bounding-box diagonal of (N, 3) `points` (m; 0 for none), measured without overflow.
#[pyfunction]
pub fn cloud_diagonal(points: PyReadonlyArray2<'_, f64>) -> PyResult<f64> {
    let pts = guarded(|| finite_points_from(&points, "points"))?;
    if pts.is_empty() {
        return Ok(0.0);
    }
    let (min, max) = crate::geometry::bounding_box(&pts);
    Ok(crate::geometry::box_diagonal(&min, &max))
}

/// Why a cloud or mesh `diagonal` metres across is a unit mistake (outside `CLOUD_SPAN`), or
/// `None`: the core's one rule.
#[pyfunction]
pub fn span_problem(diagonal: f64) -> Option<String> {
    crate::geometry::span_problem(diagonal)
}

/// Indices of an even farthest-point subsample of `count` points, starting at index `first`.
#[pyfunction]
#[pyo3(signature = (points, count, first=0))]
pub fn farthest_point_sample<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f64>,
    #[pyo3(from_py_with = count_arg)] count: usize,
    #[pyo3(from_py_with = first_arg)] first: usize,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let pts = guarded(|| finite_points_from(&points, "points"))?;
    let first = first.min(pts.len().saturating_sub(1));
    let idx: Vec<i64> = interruptible(py, || {
        farthest_point_sampling(&pts, StopRule::Count(count), first)
    })?
    .into_iter()
    .map(|i| i as i64)
    .collect();
    Ok(idx.into_pyarray(py))
}
