//! The one error type of the core. Every fallible public function returns [`Result`]; the Python
//! bindings map each variant onto one exception class of the package (`InputError`, `MeshError`,
//! `FitError`, `HandError`, `PlanError`, all subclasses of `SqgraspError`).

/// What went wrong, with a message that says what to do about it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    /// An argument is malformed: wrong shape, NaN, out of its documented range.
    #[error("{0}")]
    Input(String),
    /// A point cloud or mesh cannot be used (too few points, degenerate, zero area).
    #[error("{0}")]
    Mesh(String),
    /// Superquadric fitting or decomposition failed or was given points it cannot fit.
    #[error("{0}")]
    Fit(String),
    /// A hand description is invalid.
    #[error("{0}")]
    Hand(String),
    /// Grasp planning or simulation failed.
    #[error("{0}")]
    Plan(String),
    /// The call was cancelled by [`crate::interrupt::cancel_running`] (Ctrl-C).
    #[error("interrupted")]
    Interrupted,
}

/// Shorthand used across the crate.
pub type Result<T> = std::result::Result<T, Error>;

/// Builds an [`Error::Input`] from a format string.
macro_rules! input_err {
    ($($arg:tt)*) => { $crate::error::Error::Input(format!($($arg)*)) };
}
pub(crate) use input_err;

/// `value` if it is finite and ≥ 0, else an input error naming it: the one check of every
/// length, angle, ε and measure that may be zero.
pub(crate) fn non_negative(name: &str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(input_err!(
            "{name} must be non-negative and finite, got {value}"
        ))
    }
}

/// A number as a message shows it: plainly at everyday magnitudes, in scientific notation
/// beyond them (Rust's `{}` writes 1e200 with 200 zeros).
pub(crate) fn shown(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-4..1e9).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}
