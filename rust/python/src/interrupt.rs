//! Ctrl-C inside long calls: the batch kernels run in chunks with a signal check between
//! them; the searches run on a helper thread while the calling thread polls for signals
//! and, on one, raises the core's stop flag.

use std::sync::mpsc;
use std::time::Duration;

use dirinv_core::{interrupt, Error};
use pyo3::prelude::*;

use crate::{in_pool, CoreError};

/// Values (input plus output) per chunk of a batch kernel: about 40 ms of f64 work here,
/// and large enough that the chunks of a huge call, f32 as well as f64, still take the
/// core's streaming-store path (outputs of 64 MB and more): with 2^24, f32 chunks of
/// `canonicalize_with_vectors` held 32 MB of vectors and ran about 30% slower.
const CHUNK_VALUES: usize = 1 << 26;

/// Values (input plus output) of a call small enough to run on the calling thread with the
/// GIL held: a few microseconds of work at most, less than releasing and taking back the GIL
/// costs, and far less than a hop to dirinv's pool (about 5 µs when `set_num_threads` has
/// made one; `to_invariant` of one frame is about 0.1 µs of work in a 0.6 µs call). The core
/// runs such a batch serially anyway (below its `par::SERIAL_ELEMS`, 2^16), so the pool
/// would not be used.
const SMALL_VALUES: usize = 1 << 12;

/// How often the calling thread looks for signals while a search runs.
const POLL: Duration = Duration::from_millis(10);

/// Runs `f(first, end)` over the frames `0..frames` in chunks of whole frames (each chunk
/// with the GIL released, inside dirinv's pool; a small call in one go on this thread with
/// the GIL held), checking for signals between chunks: a
/// Ctrl-C raises `KeyboardInterrupt` after the chunk running at the time, so `out` then
/// holds the results of the frames before the interrupt and unspecified values after.
/// `values_per_frame` sizes the chunks. `f` shifts the rows of its errors itself.
pub(crate) fn chunked<F>(
    py: Python<'_>,
    frames: usize,
    values_per_frame: usize,
    mut f: F,
) -> PyResult<()>
where
    F: FnMut(usize, usize) -> dirinv_core::Result<()> + Send,
{
    if frames.saturating_mul(values_per_frame) <= SMALL_VALUES {
        return Ok(f(0, frames).map_err(CoreError)?);
    }
    // Equal chunks: a short last chunk would fall under the core's streaming threshold
    // (a 10^6-frame f32 call ended in a 34 MB chunk written through the cache).
    let values = frames.saturating_mul(values_per_frame.max(1));
    let chunks = values.div_ceil(CHUNK_VALUES).max(1);
    let step = frames.div_ceil(chunks).max(1);
    let mut first: usize = 0;
    loop {
        let end = frames.min(first.saturating_add(step));
        py.detach(|| in_pool(|| f(first, end))).map_err(CoreError)?;
        if end >= frames {
            return Ok(());
        }
        py.check_signals()?;
        first = end;
    }
}

/// Adds `frames` (times `per_vector` for errors about `vectors`) to the row of a
/// [`Error::BadRow`] found in a chunk starting at frame `frames`.
pub(crate) fn shift_rows(e: Error, frames: usize, k: usize) -> Error {
    match e {
        Error::BadRow { arg, row, problem } => {
            let base = if arg == "vectors" { frames * k } else { frames };
            Error::BadRow {
                arg,
                row: row + base,
                problem,
            }
        }
        other => other,
    }
}

/// Runs `f` (a search) on a helper thread inside dirinv's pool while this thread, the GIL
/// released, looks for signals every [`POLL`]: on one (a Ctrl-C), the core's stop flag
/// is raised, the search returns at its next check and the signal's exception
/// (`KeyboardInterrupt`) is raised here.
pub(crate) fn watched<R: Send>(py: Python<'_>, f: impl FnOnce() -> R + Send) -> PyResult<R> {
    let (out, signal) = py.detach(|| {
        std::thread::scope(|s| {
            let (tx, rx) = mpsc::channel::<()>();
            let worker = s.spawn(move || {
                let r = in_pool(f);
                let _ = tx.send(());
                r
            });
            let mut signal: Option<PyErr> = None;
            while signal.is_none() {
                match rx.recv_timeout(POLL) {
                    Err(mpsc::RecvTimeoutError::Timeout) => {
                        signal = Python::attach(|py| py.check_signals().err());
                    }
                    _ => break,
                }
            }
            if signal.is_some() {
                interrupt::request();
            }
            let out = worker.join();
            if signal.is_some() {
                interrupt::clear();
            }
            (out, signal)
        })
    });
    if let Some(e) = signal {
        return Err(e);
    }
    out.map_err(|_| {
        pyo3::exceptions::PyRuntimeError::new_err("internal: the search thread panicked")
    })
}
