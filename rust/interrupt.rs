//! Cooperative cancellation of long core calls (Ctrl-C).
//!
//! The core never sees signals. A caller that wants its calls interruptible marks them with a
//! [`CallGuard`] and, on a signal, calls [`cancel_running`]; every loop that can run long polls
//! [`check`], which then fails with [`Error::Interrupted`], so the call unwinds through its
//! ordinary error path (parallel workers included) and returns. The flag clears when the last
//! guarded call has returned, so a later call starts afresh. A cancellation reaches every call
//! running at that moment, as a Ctrl-C stops the whole program.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use crate::error::{Error, Result};

static RUNNING: AtomicUsize = AtomicUsize::new(0);
static CANCELLED: AtomicBool = AtomicBool::new(false);

/// Fails with [`Error::Interrupted`] once [`cancel_running`] has been called during a guarded
/// call. Costs one relaxed atomic load: poll it every few milliseconds of work.
#[inline]
pub fn check() -> Result<()> {
    if CANCELLED.load(Ordering::Relaxed) {
        Err(Error::Interrupted)
    } else {
        Ok(())
    }
}

/// Asks every guarded call now running to stop at its next [`check`].
pub fn cancel_running() {
    if RUNNING.load(Ordering::SeqCst) > 0 {
        CANCELLED.store(true, Ordering::SeqCst);
    }
}

/// Marks a call as running for as long as it lives; the last one to end clears a cancellation.
pub struct CallGuard(());

impl CallGuard {
    /// Registers a running call.
    #[allow(clippy::new_without_default)]
    pub fn new() -> Self {
        RUNNING.fetch_add(1, Ordering::SeqCst);
        CallGuard(())
    }
}

impl Drop for CallGuard {
    fn drop(&mut self) {
        if RUNNING.fetch_sub(1, Ordering::SeqCst) == 1 {
            CANCELLED.store(false, Ordering::SeqCst);
        }
    }
}
