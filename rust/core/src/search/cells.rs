//! An equal-angle cube-map grid over the three positive cube faces, with one representative
//! of every line `+-p_t` binned into it: the accelerator of the covering filter
//! ([`super::cover`]).
//!
//! A direction on a negative face is represented by its antipode, so the positive faces see
//! every line exactly once. On each face the cell boundaries are the great circles at equal
//! angles `atan(u / m)` (cells of nearly equal size); [`Cells::radius`] bounds the angle from
//! any cell's centre to any direction in it. Neighbour lookups stay within a face: they only
//! speed up the search for covering points, they never decide anything alone.

use rayon::prelude::*;

use crate::vec3::{cube_face, dot, scale, unit};

/// Above this many frames the binning runs in parallel.
const PAR: usize = 1 << 16;
/// Added to [`Cells::radius`]: covers the rounding of the cell of a direction, of centres
/// and of corner angles (all near 1e-15).
pub(crate) const SLACK: f64 = 1e-9;
/// How far outside its cell a frame may be binned (the rounding of `u / m`, with room).
pub(crate) const BIN_SLACK: f64 = 1e-7;

pub(crate) struct Cells {
    /// Cells per face side.
    pub(crate) side: usize,
    /// `start[c]..start[c + 1]` index [`Cells::pts`] for cell `c = (face * side + i) * side + j`.
    start: Vec<u32>,
    /// The representatives, cell by cell.
    pub(crate) pts: Vec<[f64; 3]>,
    /// `tan` of each cell's centre angle, per index along a side.
    mid: Vec<f64>,
    /// `tan` of the cell edges' angles: `side + 1` values from -1 to 1.
    edge: Vec<f64>,
    /// Per `2 side` equal steps of `x` in [-1, 1], the index of the cell holding the step's
    /// start (a cell spans at least 0.8 steps, so the answer is at most one cell further).
    guess: Vec<u32>,
    /// Largest angle from a cell's centre to a direction of the cell, plus [`SLACK`].
    pub(crate) radius: f64,
}

/// `p` or `-p`, whichever lies on a positive cube face, with that face's axis.
#[inline]
fn positive(p: [f64; 3]) -> (usize, [f64; 3]) {
    let (face, ..) = cube_face(p);
    if face % 2 == 1 {
        (face / 2, scale(p, -1.0))
    } else {
        (face / 2, p)
    }
}

/// The two axes other than `axis`, in order.
#[inline]
fn others(axis: usize) -> (usize, usize) {
    match axis {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    }
}

impl Cells {
    /// Bins every point `(x[k], y[k], z[k])` (unit vectors; a spatially coherent order, such
    /// as the tree's, keeps the binning cache-friendly) into `3 * side^2` cells (`side >= 1`).
    pub(crate) fn build(x: &[f64], y: &[f64], z: &[f64], side: usize) -> Cells {
        let side = side.max(1);
        let cells = 3 * side * side;
        let edge = |k: usize| core::f64::consts::FRAC_PI_4 * (2.0 * k as f64 / side as f64 - 1.0);
        let mid: Vec<f64> = (0..side)
            .map(|k| ((edge(k) + edge(k + 1)) * 0.5).tan())
            .collect();
        let mut tan_edge: Vec<f64> = (0..=side).map(|k| edge(k).tan()).collect();
        (tan_edge[0], tan_edge[side]) = (-1.0, 1.0);
        let steps = 2 * side;
        let mut guess = Vec::with_capacity(steps);
        let mut i = 0;
        for b in 0..steps {
            let x = -1.0 + 2.0 * b as f64 / steps as f64;
            while i + 1 < side && x >= tan_edge[i + 1] {
                i += 1;
            }
            guess.push(i as u32);
        }
        let mut grid = Cells {
            side,
            start: Vec::new(),
            pts: Vec::new(),
            mid,
            edge: tan_edge.clone(),
            guess,
            radius: 0.0,
        };
        // Every face has the same cells; by symmetry one quadrant is enough.
        let mut lowest = 1.0f64;
        for i in 0..side.div_ceil(2) {
            for j in i..side.div_ceil(2) {
                let t = grid.centre(0, i, j);
                for (a, b) in [(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)] {
                    if let Some(c) = unit([1.0, tan_edge[a], tan_edge[b]]) {
                        lowest = lowest.min(dot(t, c));
                    }
                }
            }
        }
        grid.radius = lowest.clamp(-1.0, 1.0).acos() + SLACK;
        let n = x.len();
        let get = |t: usize| [x[t], y[t], z[t]];
        let cell_of = |t: usize| grid.bin(get(t)) as u32;
        let cell: Vec<u32> = if n > PAR {
            (0..n)
                .into_par_iter()
                .with_min_len(PAR)
                .map(cell_of)
                .collect()
        } else {
            (0..n).map(cell_of).collect()
        };
        let mut start = vec![0u32; cells + 1];
        for &c in &cell {
            start[c as usize + 1] += 1;
        }
        for c in 0..cells {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut pts = vec![[0.0; 3]; n];
        for (t, &c) in cell.iter().enumerate() {
            let k = &mut fill[c as usize];
            pts[*k as usize] = positive(get(t)).1;
            *k += 1;
        }
        grid.start = start;
        grid.pts = pts;
        grid
    }

    /// Number of cells.
    pub(crate) fn len(&self) -> usize {
        3 * self.side * self.side
    }

    /// The positive face of the line of `p` and `p`'s angle coordinates on it, in [0, 1].
    #[inline]
    fn frac(p: [f64; 3]) -> (usize, f64, f64) {
        let (axis, q) = positive(p);
        let (o1, o2) = others(axis);
        let m = q[axis];
        let k =
            |c: f64| ((c / m).atan() + core::f64::consts::FRAC_PI_4) / core::f64::consts::FRAC_PI_2;
        (axis, k(q[o1]), k(q[o2]))
    }

    /// The index along a side of face coordinate `x = u / m` in [-1, 1]: the `i` with
    /// `tan(edge i) <= x < tan(edge i + 1)`, from a table of guesses and the edges themselves
    /// (no `atan`).
    #[inline(always)]
    fn index(&self, x: f64) -> usize {
        let k = self.guess.len();
        let b = (((x + 1.0) * 0.5 * k as f64).max(0.0) as usize).min(k - 1);
        let mut i = self.guess[b] as usize;
        while i > 0 && x < self.edge[i] {
            i -= 1;
        }
        while i + 1 < self.side && x >= self.edge[i + 1] {
            i += 1;
        }
        i
    }

    /// The cell a frame is binned in (as `Cells::cell`, a test helper, through [`Cells::index`]).
    #[inline]
    fn bin(&self, p: [f64; 3]) -> usize {
        let a = [p[0].abs(), p[1].abs(), p[2].abs()];
        let (axis, u, v, m) = if a[0] >= a[1] && a[0] >= a[2] {
            (0, p[1], p[2], p[0])
        } else if a[1] >= a[2] {
            (1, p[0], p[2], p[1])
        } else {
            (2, p[0], p[1], p[2])
        };
        let inv = 1.0 / m;
        (axis * self.side + self.index(u * inv)) * self.side + self.index(v * inv)
    }

    /// The cell of the line of a unit direction `p` (of `p` or `-p`).
    #[cfg(test)]
    pub(crate) fn cell(&self, p: [f64; 3]) -> usize {
        self.sub(p, 1).0
    }

    /// The cell of the line of `p` and its sub-cell `a * k + b` when the cell is cut into
    /// `k x k` sub-cells of equal angles.
    #[inline]
    pub(crate) fn sub(&self, p: [f64; 3], k: usize) -> (usize, usize) {
        let (axis, x, y) = Cells::frac(p);
        let index = |f: f64| {
            let i = ((f * self.side as f64).max(0.0) as usize).min(self.side - 1);
            let fine = (f * (self.side * k) as f64).max(0.0) as usize;
            (i, fine.clamp(i * k, i * k + k - 1) - i * k)
        };
        let ((i, a), (j, b)) = (index(x), index(y));
        ((axis * self.side + i) * self.side + j, a * k + b)
    }

    /// The unit direction at angle coordinates `(x, y)` (in [0, 1]) of a positive face.
    #[inline]
    pub(crate) fn at(axis: usize, x: f64, y: f64) -> [f64; 3] {
        let (o1, o2) = others(axis);
        let t = |f: f64| (core::f64::consts::FRAC_PI_4 * (2.0 * f - 1.0)).tan();
        let mut v = [0.0; 3];
        v[axis] = 1.0;
        v[o1] = t(x);
        v[o2] = t(y);
        scale(v, 1.0 / dot(v, v).sqrt())
    }

    /// Frames binned in cell `c`.
    #[inline]
    pub(crate) fn count(&self, c: usize) -> usize {
        (self.start[c + 1] - self.start[c]) as usize
    }

    /// The unit centre of cell `(axis, i, j)`.
    #[inline]
    pub(crate) fn centre(&self, axis: usize, i: usize, j: usize) -> [f64; 3] {
        let (o1, o2) = others(axis);
        let mut v = [0.0; 3];
        v[axis] = 1.0;
        v[o1] = self.mid[i];
        v[o2] = self.mid[j];
        let inv = 1.0 / dot(v, v).sqrt();
        scale(v, inv)
    }

    /// The representatives binned in cell `c`.
    #[inline]
    pub(crate) fn points(&self, c: usize) -> &[[f64; 3]] {
        &self.pts[self.start[c] as usize..self.start[c + 1] as usize]
    }
}
