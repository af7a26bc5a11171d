//! The package's exception hierarchy, defined here so Rust can raise it directly:
//! `SqgraspError` → `InputError` (also a `ValueError`), `MeshError`, `FitError`, `HandError`,
//! `PlanError`.

use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;

use crate::error::Error;

create_exception!(
    sqgrasp_rs,
    SqgraspError,
    PyException,
    "Base class of every error raised by sqgrasp_rs."
);
create_exception!(
    sqgrasp_rs,
    MeshError,
    SqgraspError,
    "A mesh or point cloud cannot be used: missing, empty, corrupt, degenerate or mis-scaled."
);
create_exception!(
    sqgrasp_rs,
    FitError,
    SqgraspError,
    "Superquadric fitting or decomposition was given points it cannot fit, or failed."
);
create_exception!(
    sqgrasp_rs,
    HandError,
    SqgraspError,
    "A hand description (URDF or grasp spec) is invalid."
);
create_exception!(
    sqgrasp_rs,
    PlanError,
    SqgraspError,
    "Grasp planning or simulation was given impossible parameters, or failed."
);

/// `InputError` derives from both `SqgraspError` and `ValueError`, so callers that catch the
/// standard exception for a bad argument keep working.
fn input_error_type(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    static TYPE: pyo3::sync::PyOnceLock<Py<PyAny>> = pyo3::sync::PyOnceLock::new();
    TYPE.get_or_try_init(py, || -> PyResult<Py<PyAny>> {
        let builtins = py.import("builtins")?;
        let bases = (py.get_type::<SqgraspError>(), py.get_type::<PyValueError>());
        let dict = pyo3::types::PyDict::new(py);
        dict.set_item("__module__", "sqgrasp_rs")?;
        dict.set_item(
            "__doc__",
            "An argument is malformed: wrong shape or dtype, NaN, or outside its documented range.",
        )?;
        let ty = builtins
            .getattr("type")?
            .call1(("InputError", bases, dict))?;
        Ok(ty.unbind())
    })
    .map(|t| t.bind(py).clone())
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("SqgraspError", py.get_type::<SqgraspError>())?;
    m.add("InputError", input_error_type(py)?)?;
    m.add("MeshError", py.get_type::<MeshError>())?;
    m.add("FitError", py.get_type::<FitError>())?;
    m.add("HandError", py.get_type::<HandError>())?;
    m.add("PlanError", py.get_type::<PlanError>())?;
    Ok(())
}

/// Maps a core error onto its exception class.
pub(crate) fn to_py_err(err: Error) -> PyErr {
    match err {
        Error::Input(msg) => Python::attach(|py| match input_error_type(py) {
            Ok(ty) => PyErr::from_type(ty.cast_into().expect("InputError is a type"), msg),
            Err(e) => e,
        }),
        Error::Mesh(msg) => MeshError::new_err(msg),
        Error::Fit(msg) => FitError::new_err(msg),
        Error::Hand(msg) => HandError::new_err(msg),
        Error::Plan(msg) => PlanError::new_err(msg),
        Error::Interrupted => pyo3::exceptions::PyKeyboardInterrupt::new_err("interrupted"),
    }
}

/// How often a waiting caller looks for a pending Ctrl-C while the core works.
const SIGNAL_POLL: std::time::Duration = std::time::Duration::from_millis(50);

/// Runs long core work on a worker thread without the GIL while this (the calling) thread
/// polls Python's signal handlers every [`SIGNAL_POLL`]. A raised signal (KeyboardInterrupt)
/// cancels the work at its next [`crate::interrupt::check`] and is raised once it has stopped;
/// otherwise the work's own result comes back, a panic as `SqgraspError`.
pub(crate) fn interruptible<T: Send>(
    py: Python<'_>,
    work: impl FnOnce() -> crate::Result<T> + Send,
) -> PyResult<T> {
    let _running = crate::interrupt::CallGuard::new();
    py.detach(|| {
        std::thread::scope(|scope| {
            let (done, wait) = std::sync::mpsc::channel();
            scope.spawn(move || {
                let _ = done.send(guarded(work));
            });
            wait_for(&wait, false)
        })
    })
}

/// [`interruptible`] when `long`, else the work on this thread without the GIL (a worker thread
/// costs tens of microseconds, more than a small call itself).
pub(crate) fn interruptible_if<T: Send>(
    py: Python<'_>,
    long: bool,
    work: impl FnOnce() -> crate::Result<T> + Send,
) -> PyResult<T> {
    if long {
        interruptible(py, work)
    } else {
        py.detach(|| guarded(work))
    }
}

/// [`interruptible`] for work that owns its data and may be abandoned: on a signal the
/// KeyboardInterrupt is raised at once and the worker's result, when it comes, is dropped (for
/// library calls that cannot poll, such as building parry's collision structures).
pub(crate) fn interruptible_owned<T: Send + 'static>(
    py: Python<'_>,
    work: impl FnOnce() -> crate::Result<T> + Send + 'static,
) -> PyResult<T> {
    let _running = crate::interrupt::CallGuard::new();
    py.detach(|| {
        let (done, wait) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let _ = done.send(guarded(work));
        });
        wait_for(&wait, true)
    })
}

/// Waits for the worker's result, polling for signals; on one, cancels the running calls and
/// either keeps waiting for the worker to stop (`abandon` false) or returns at once.
fn wait_for<T>(wait: &std::sync::mpsc::Receiver<PyResult<T>>, abandon: bool) -> PyResult<T> {
    use std::sync::mpsc::RecvTimeoutError;
    let mut signal: Option<PyErr> = None;
    loop {
        match wait.recv_timeout(SIGNAL_POLL) {
            Ok(result) => return signal.map_or(result, Err),
            Err(RecvTimeoutError::Timeout) if signal.is_none() => {
                if let Err(e) = Python::attach(|py| py.check_signals()) {
                    crate::interrupt::cancel_running();
                    if abandon {
                        return Err(e);
                    }
                    signal = Some(e);
                }
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => {
                let lost = SqgraspError::new_err("internal error: the core worker stopped");
                return Err(signal.unwrap_or(lost));
            }
        }
    }
}
/// Runs core work so that a bug surfaces as `SqgraspError`, never as a panic through Python.
pub(crate) fn guarded<T>(work: impl FnOnce() -> crate::Result<T>) -> PyResult<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(work)) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(to_py_err(e)),
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown".into());
            Err(SqgraspError::new_err(format!(
                "internal error in the sqgrasp_rs core ({what}); please report it with the input"
            )))
        }
    }
}
