//! Line staging for streamed outputs: results are first written (plainly) into a small
//! aligned buffer that stays in L1, and only whole, aligned 64-byte lines leave it, each
//! with back-to-back non-temporal stores. A non-temporal store that leaves a line partly
//! written lets the write-combining buffer go out as a partial write; in the interleaved
//! kernel ([`super::lanes`]) every row of an output that is not line-aligned (NumPy's
//! large arrays start 16 bytes into a page) ended in such a line, and the kernel moved
//! about 14% fewer bytes per second than on an aligned output.
//!
//! A stage follows one run of consecutive output rows. The partial line at its end waits
//! in the buffer for the next row of the run; the first line of a run (shared with
//! whatever precedes it) and the last are written with plain stores of this run's values
//! only, so neighbouring runs, chunks and threads never write each other's bytes.

use super::stream::stream_lines;
use crate::real::Real;

/// Bytes in a cache line.
const LINE: usize = 64;

/// A staging buffer for one run of streamed output rows (see the module docs).
pub(super) struct Stage {
    buf: Vec<u8>,
    /// Where the 64-byte aligned part of `buf` starts.
    off: usize,
    /// Usable bytes from `off` (whole lines).
    cap: usize,
    /// Bytes at the start of the staged data that are not this run's (the start of the
    /// run's first line).
    head: usize,
    /// Bytes staged, `head` included; 0 when the stage is empty.
    fill: usize,
    /// Output index (elements) of the staged byte at `head`.
    first: usize,
}

impl Stage {
    /// A stage for rows of up to `row_bytes` bytes.
    pub(super) fn new(row_bytes: usize) -> Self {
        let cap = (row_bytes.div_ceil(LINE) + 2) * LINE;
        let buf = vec![0u8; cap + 2 * LINE];
        let off = buf.as_ptr().align_offset(LINE).min(LINE);
        Self {
            buf,
            off,
            cap,
            head: 0,
            fill: 0,
            first: 0,
        }
    }

    /// The output index one past the staged values.
    fn end<U>(&self) -> usize {
        self.first + (self.fill - self.head) / core::mem::size_of::<U>()
    }

    /// The place in the stage for `out[at..at + len]`, which the caller fills and then
    /// [`Self::commit`]s. Staged values that `at` does not continue (or that leave no room)
    /// are written out first.
    /// `None` if the row is larger than the stage was made for.
    #[inline]
    pub(super) fn slot<U: Real>(
        &mut self,
        out: &mut [U],
        at: usize,
        len: usize,
    ) -> Option<&mut [U]> {
        let size = core::mem::size_of::<U>();
        let bytes = len.checked_mul(size)?;
        // (A committed stage holds under a line, so a row it was made for always fits.)
        if self.fill > 0 && (self.end::<U>() != at || self.fill + bytes > self.cap) {
            self.finish(out);
        }
        if self.fill == 0 {
            // Slices of `U` are `U`-aligned, so `head` is a multiple of `size`.
            let addr = (out.as_ptr() as usize).wrapping_add(at.wrapping_mul(size));
            self.head = addr % LINE;
            self.fill = self.head;
            self.first = at;
        }
        if self.fill + bytes > self.cap {
            return None;
        }
        let start = self.off + self.fill;
        self.fill += bytes;
        let staged = self.buf.get_mut(start..start + bytes)?;
        // SAFETY: `staged` is `bytes = len * size` bytes long; it starts at a multiple of
        // `size` past a 64-byte boundary (`off` aligns, `fill` is `head` plus whole values,
        // `head` a multiple of `size`), so it is aligned for `U`; `U` is `f32` or `f64`
        // (`Real` is implemented for nothing else), for which every bit pattern is a value.
        Some(unsafe { core::slice::from_raw_parts_mut(staged.as_mut_ptr().cast::<U>(), len) })
    }

    /// Writes every whole staged line to `out` (non-temporally, but plainly for the first
    /// line of a run that does not start on a line) and keeps the partial line that is
    /// left, which the run's next row completes.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) unsafe fn commit<U: Real>(&mut self, out: &mut [U]) {
        let size = core::mem::size_of::<U>();
        let whole = self.fill / LINE;
        if whole == 0 {
            return;
        }
        let mut from = 0;
        if self.head > 0 {
            self.plain(out, self.head, LINE);
            from = 1;
        }
        // Staged lines `from..whole` are out[at..at + n], line-aligned by construction.
        let at = self.first + (from * LINE - self.head) / size;
        let n = (whole - from) * LINE / size;
        let src = self
            .buf
            .get(self.off + from * LINE..self.off + whole * LINE);
        if let (Some(dst), Some(src)) = (out.get_mut(at..at + n), src) {
            // SAFETY: the caller guarantees AVX2.
            unsafe { stream_lines(src, dst) };
        }
        // The partial line left (under 64 bytes) moves to the front: a fixed 64-byte copy
        // (the buffer has a line to spare past `cap`).
        let kept = whole * LINE;
        let (front, back) = self.buf.split_at_mut(self.off + kept);
        if let (Some(f), Some(b)) = (front.get_mut(self.off..self.off + LINE), back.get(..LINE)) {
            f.copy_from_slice(b);
        }
        self.first = at + n;
        self.fill -= kept;
        self.head = 0;
    }

    /// Writes everything staged to `out` with plain stores and empties the stage: at the
    /// end of a run, or before other code writes the run's rows.
    #[inline]
    pub(super) fn finish<U: Real>(&mut self, out: &mut [U]) {
        if self.fill > 0 {
            self.plain(out, self.head, self.fill);
        }
        self.fill = 0;
        self.head = 0;
    }

    /// Plain copy of the staged bytes `from..to` (whole values of this run) to `out`.
    fn plain<U: Real>(&self, out: &mut [U], from: usize, to: usize) {
        let size = core::mem::size_of::<U>();
        let at = self.first + (from - self.head) / size;
        let n = (to - from) / size;
        let (Some(dst), Some(src)) = (
            out.get_mut(at..at + n),
            self.buf.get(self.off + from..self.off + from + n * size),
        ) else {
            return; // cannot happen: staged values belong to `out`
        };
        // SAFETY: `src` and `dst` are both `n * size` bytes long, and do not overlap (the
        // stage's own buffer and `out`); `U` (`f32` or `f64`) may be copied bytewise.
        unsafe {
            core::ptr::copy_nonoverlapping(src.as_ptr(), dst.as_mut_ptr().cast::<u8>(), n * size)
        };
    }
}
