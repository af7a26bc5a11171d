//! PyO3 bindings: convert numpy arrays, call the pure-Rust core, map errors. No algorithm here.

mod convert;
mod decompose;
mod errors;
mod grasp;
mod hand;
mod options;
mod plan;
mod quality;
mod results;
mod superquadric;
mod validate;

use pyo3::prelude::*;

#[pymodule]
mod _core {
    use super::*;

    #[pymodule_export]
    use super::decompose::{decompose, PyDecomposeOptions, PyDecompositionTree, PyTreeNode};
    #[pymodule_export]
    use super::grasp::{screen_candidates, simulate_grasps, superquadric_candidates, PyScene};
    #[pymodule_export]
    use super::hand::PyHandModel;
    #[pymodule_export]
    use super::options::{check_seed, PyPlanOptions, PySimulateOptions};
    #[pymodule_export]
    use super::plan::{distinct, plan, PyPlanStats};
    #[pymodule_export]
    use super::quality::{epsilon_at_least, grasp_quality, grasp_wrenches, wrench_space_quality};
    #[pymodule_export]
    use super::results::{grasp_volumes, PyGrasp, PyGraspQuality, PyValidation};
    #[pymodule_export]
    use super::superquadric::{
        check_sample_budget, cloud_diagonal, even_surface_samples, farthest_point_sample,
        fit_superquadric, is_flat, span_problem, PyFitOptions, PyFitReport, PySuperquadric,
    };
    #[pymodule_export]
    use super::validate::{shake_axis, validate_grasps, PyDynamicObject, PyShakeOptions};

    #[pymodule_init]
    fn init(m: &Bound<'_, PyModule>) -> PyResult<()> {
        m.add("__version__", env!("CARGO_PKG_VERSION"))?;
        m.add("CONTACT_THRESHOLD", crate::grasp::CONTACT_THRESHOLD)?;
        m.add("STABLE_EPSILON", crate::quality::STABLE_EPSILON)?;
        m.add("PRISMATIC_LEVER", crate::validate::PRISMATIC_LEVER)?;
        m.add("DEFAULT_FRICTION", crate::quality::DEFAULT_FRICTION)?;
        m.add("DEFAULT_CONE_EDGES", crate::quality::DEFAULT_CONE_EDGES)?;
        m.add("MAX_GWS_POINTS", crate::quality::MAX_GWS_POINTS)?;
        m.add("MAX_FRICTION", crate::quality::MAX_FRICTION)?;
        m.add("MAX_TORSION", crate::quality::MAX_TORSION)?;
        m.add("DEFAULT_FINGER_FORCE", crate::hand::DEFAULT_FINGER_FORCE)?;
        m.add("DEGENERATE_RATIO", crate::geometry::DEGENERATE_RATIO)?;
        let span = crate::geometry::DIAGONAL_RANGE;
        m.add("CLOUD_SPAN", (*span.start(), *span.end()))?;
        m.add(
            "DEFAULT_SURFACE_SAMPLES",
            crate::geometry::DEFAULT_SURFACE_SAMPLES,
        )?;
        m.add("DRAWS_PER_SAMPLE", crate::geometry::DRAWS_PER_SAMPLE)?;
        m.add(
            "DEFAULT_TREE_SAMPLES",
            crate::decompose::DEFAULT_TREE_SAMPLES,
        )?;
        m.add("GRASPABLE_EXTENT", crate::grasp::GRASPABLE_EXTENT)?;
        m.add("DISTINCT_POSITION", crate::plan::DISTINCT_POSITION)?;
        m.add("DISTINCT_ANGLE", crate::plan::DISTINCT_ANGLE)?;
        m.add("MAX_SURFACE_SAMPLES", crate::geometry::MAX_SURFACE_SAMPLES)?;
        m.add("DEFAULT_SPACING", crate::plan::DEFAULT_SPACING)?;
        m.add(
            "STRATEGIES",
            pyo3::types::PyTuple::new(m.py(), crate::plan::Strategy::NAMES)?,
        )?;
        errors::register(m)
    }
}
