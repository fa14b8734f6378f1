//! Row-parallel loops over flat buffers, deterministic whatever the thread count.

use rayon::prelude::*;

/// Rows per parallel task.
const CHUNK_ROWS: usize = 2048;
/// Below this many elements (input plus output) of work a batch runs serially on the caller.
const SERIAL_ELEMS: usize = 1 << 16;

/// Runs `f(first_row, out_chunk)` over `out` split into chunks of whole rows of `ostride`
/// elements. `f` returns the index (global row) of the first bad row in its chunk, if any;
/// the smallest such index over all chunks is returned, so the answer never depends on
/// scheduling. `work_per_row` (elements touched per row) decides whether to go parallel.
pub(crate) fn for_row_chunks<T, F>(
    out: &mut [T],
    ostride: usize,
    work_per_row: usize,
    f: F,
) -> Option<usize>
where
    T: Send,
    F: Fn(usize, &mut [T]) -> Option<usize> + Sync + Send,
{
    let ostride = ostride.max(1);
    let rows = out.len() / ostride;
    if rows.saturating_mul(work_per_row) <= SERIAL_ELEMS || rayon::current_num_threads() == 1 {
        return f(0, out);
    }
    // Enough chunks to balance the threads, each large enough to amortise scheduling.
    let per_thread = rows.div_ceil(rayon::current_num_threads() * 4);
    let chunk_rows = per_thread.clamp(CHUNK_ROWS / 8, CHUNK_ROWS * 8);
    out.par_chunks_mut(chunk_rows * ostride)
        .enumerate()
        .map(|(i, chunk)| f(i * chunk_rows, chunk))
        .reduce(|| None, min_opt)
}

/// Like [`for_row_chunks`] with two outputs split at the same rows.
pub(crate) fn for_row_chunks2<T, F>(
    out_a: &mut [T],
    astride: usize,
    out_b: &mut [T],
    bstride: usize,
    work_per_row: usize,
    f: F,
) -> Option<usize>
where
    T: Send,
    F: Fn(usize, &mut [T], &mut [T]) -> Option<usize> + Sync + Send,
{
    let rows = out_a.len() / astride.max(1);
    if rows.saturating_mul(work_per_row) <= SERIAL_ELEMS || rayon::current_num_threads() == 1 {
        return f(0, out_a, out_b);
    }
    let per_thread = rows.div_ceil(rayon::current_num_threads() * 4);
    let chunk_rows = per_thread.clamp(CHUNK_ROWS / 8, CHUNK_ROWS * 8);
    out_a
        .par_chunks_mut(chunk_rows * astride)
        .zip(out_b.par_chunks_mut(chunk_rows * bstride))
        .enumerate()
        .map(|(i, (a, b))| f(i * chunk_rows, a, b))
        .reduce(|| None, min_opt)
}

#[inline]
fn min_opt(a: Option<usize>, b: Option<usize>) -> Option<usize> {
    match (a, b) {
        (Some(x), Some(y)) => Some(x.min(y)),
        (x, None) => x,
        (None, y) => y,
    }
}
