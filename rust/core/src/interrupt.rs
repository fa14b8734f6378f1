//! Cooperative cancellation of long searches: a process-wide flag the binding raises when
//! the user presses Ctrl-C, checked by the search loops between chunks of work.
//!
//! The flag is process-wide because a signal is: while it is raised, every search running
//! in the process stops with [`Error::Interrupted`] at its next check. The caller that
//! raised it lowers it again once its own call has returned.

use core::sync::atomic::{AtomicBool, Ordering};

use crate::error::{Error, Result};

static STOP: AtomicBool = AtomicBool::new(false);

/// Asks every running search to stop at its next check.
pub fn request() {
    STOP.store(true, Ordering::Relaxed);
}

/// Lowers the flag raised by [`request`].
pub fn clear() {
    STOP.store(false, Ordering::Relaxed);
}

/// Whether a stop was requested (one relaxed load: cheap enough for every chunk).
#[inline]
#[must_use]
pub fn requested() -> bool {
    STOP.load(Ordering::Relaxed)
}

/// `Err(Error::Interrupted)` if a stop was requested.
///
/// # Errors
/// [`Error::Interrupted`] after [`request`].
#[inline]
pub fn check() -> Result<()> {
    if requested() {
        Err(Error::Interrupted)
    } else {
        Ok(())
    }
}
