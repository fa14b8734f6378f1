//! A bounding-box tree over the unit vectors `p_t`, for exact `max_t |r . p_t|` queries.
//!
//! Points are sorted by cube-map face and along a Hilbert curve on each face (a stable radix
//! sort, so the order is deterministic), stored in that order as structure-of-arrays `x, y, z` plus their frame
//! index, and cut into leaves of [`LEAF`] consecutive points. A complete binary tree over the
//! leaves (heap layout: node 1 is the root, node `k` has children `2k`, `2k + 1`) keeps a
//! bounding cone per node: a unit axis `a` and a half-angle `alpha` (as its cosine and sine)
//! with every point of the node within `alpha` of `a`. For a direction `r` at angle `theta`
//! from the line of `a` (`cos theta = |r . a|`), `|r . p| <= cos(max(0, theta - alpha))`,
//! which is tight for points on the sphere (boxes are not: their corners stick out of it).
//! A branch-and-bound descent visits only cones that could beat the running maximum. The maximum it returns is
//! bit-for-bit the maximum a full scan computes with the same dot-product formula, and the
//! frame is the lowest one attaining it.

use rayon::prelude::*;

use super::UpPoints;
use crate::vec3::{cube_face, unit};

/// Above this many points the build runs its maps in parallel.
const PAR: usize = 1 << 16;

/// Points per leaf.
pub(crate) const LEAF: usize = 32;
/// Slack added to every cone bound: covers the rounding of dot products and bounds.
const MARGIN: f64 = 1e-10;

pub(crate) struct Tree {
    pub(crate) x: Vec<f64>,
    pub(crate) y: Vec<f64>,
    pub(crate) z: Vec<f64>,
    pub(crate) frame: Vec<u32>,
    /// Cone axis per node.
    axis: Vec<[f64; 3]>,
    /// `(cos alpha, sin alpha)` per node; `cos alpha > 1` marks an empty node.
    cs: Vec<[f64; 2]>,
    /// Leaf slots (a power of two); node `base + j` is leaf `j`.
    base: usize,
}

/// Bits per face coordinate of the sort key.
const ORDER: u32 = 8;

/// The Hilbert curve's states: its orientation (identity, transpose, anti-transpose, half
/// turn). Per state and quadrant `x_bit << 1 | y_bit`: the digit and the next state.
const DIGIT: [[u32; 4]; 4] = [[0, 1, 3, 2], [0, 3, 1, 2], [2, 1, 3, 0], [2, 3, 1, 0]];
const NEXT: [[u8; 4]; 4] = [[1, 0, 2, 0], [0, 3, 1, 1], [2, 2, 0, 3], [3, 1, 3, 2]];

/// The same automaton two levels at a time: per state and `x2 << 2 | y2` (two bits of each
/// coordinate), `digits << 2 | next state`.
const PAIR: [[u8; 16]; 4] = {
    let mut t = [[0u8; 16]; 4];
    let mut s = 0;
    while s < 4 {
        let mut c = 0;
        while c < 16 {
            let (x2, y2) = (c >> 2, c & 3);
            let q1 = ((x2 >> 1) << 1) | (y2 >> 1);
            let d1 = DIGIT[s][q1];
            let s1 = NEXT[s][q1] as usize;
            let q0 = ((x2 & 1) << 1) | (y2 & 1);
            let d0 = DIGIT[s1][q0];
            let s0 = NEXT[s1][q0] as u32;
            t[s][c] = (((d1 << 2 | d0) << 2) | s0) as u8;
            c += 1;
        }
        s += 1;
    }
    t
};

/// Index of `(x, y)` (each below `2^ORDER`) along the Hilbert curve of the square, by a
/// table-driven automaton (no data-dependent branches).
#[inline]
fn hilbert(x: u32, y: u32) -> u32 {
    let mut state = 0usize;
    let mut d = 0u32;
    let mut k = ORDER;
    while k > 0 {
        k -= 2;
        let c = ((((x >> k) & 3) << 2) | ((y >> k) & 3)) as usize;
        let e = u32::from(PAIR[state & 3][c & 15]);
        d = (d << 4) | (e >> 2);
        state = (e & 3) as usize;
    }
    d
}

/// Sort key of a unit vector: its cube-map face (dominant axis and sign) and its Hilbert
/// index on that face (19 bits).
#[inline]
fn sort_key(v: [f64; 3]) -> u32 {
    let (face, u, w, m) = cube_face(v);
    let half = 0.5 * (1u32 << ORDER) as f64;
    let scale = half / m;
    let face = face as u32;
    let q = |c: f64| ((c * scale + half) as u32).min((1 << ORDER) - 1);
    (face << (2 * ORDER)) | hilbert(q(u), q(w))
}

/// `key << 32 | frame` words sorted by key, stably: a two-pass LSD radix sort (10 + 9 bits).
fn radix_sort(keys: Vec<u64>) -> crate::Result<Vec<u64>> {
    let n = keys.len();
    let mut a = keys;
    let mut b = vec![0u64; n];
    for (shift, bits) in [(32, 10), (42, 9)] {
        let mask = (1u64 << bits) - 1;
        let mut count = vec![0usize; (1 << bits) + 1];
        for &w in &a {
            count[((w >> shift) & mask) as usize + 1] += 1;
        }
        for k in 0..(1 << bits) {
            count[k + 1] += count[k];
        }
        crate::interrupt::check()?;
        for &w in &a {
            let d = ((w >> shift) & mask) as usize;
            b[count[d]] = w;
            count[d] += 1;
        }
        core::mem::swap(&mut a, &mut b);
        crate::interrupt::check()?;
    }
    Ok(a)
}

impl Tree {
    /// Builds the tree over every point of `p` (at least one).
    ///
    /// # Errors
    /// [`crate::Error::Interrupted`] when [`crate::interrupt::request`] is seen between the
    /// phases (keys, sort, gather, leaves).
    pub(crate) fn build(p: &UpPoints) -> crate::Result<Tree> {
        let n = p.len();
        let key = |t: usize| -> u64 { (u64::from(sort_key(p.get(t))) << 32) | t as u64 };
        let keys: Vec<u64> = if n > PAR {
            (0..n).into_par_iter().with_min_len(PAR).map(key).collect()
        } else {
            (0..n).map(key).collect()
        };
        crate::interrupt::check()?;
        let order: Vec<u32> = radix_sort(keys)?.into_iter().map(|w| w as u32).collect();
        let gather = |src: &[f64]| -> Vec<f64> {
            if n > PAR {
                order
                    .par_iter()
                    .with_min_len(PAR)
                    .map(|&t| src[t as usize])
                    .collect()
            } else {
                order.iter().map(|&t| src[t as usize]).collect()
            }
        };
        let (x, y, z) = (gather(&p.x), gather(&p.y), gather(&p.z));
        crate::interrupt::check()?;
        let leaves = n.div_ceil(LEAF).max(1);
        let base = leaves.next_power_of_two();
        let mut axis = vec![[0.0; 3]; 2 * base];
        let mut cs = vec![[2.0, 0.0]; 2 * base];
        for j in 0..leaves {
            let (s, e) = (j * LEAF, ((j + 1) * LEAF).min(n));
            let mut m = [0.0; 3];
            for k in s..e {
                m = [m[0] + x[k], m[1] + y[k], m[2] + z[k]];
            }
            let a = unit(m).unwrap_or([x[s], y[s], z[s]]);
            let mut c = 1.0f64;
            for k in s..e {
                c = c.min(a[0] * x[k] + a[1] * y[k] + a[2] * z[k]);
            }
            axis[base + j] = a;
            cs[base + j] = [c, (1.0 - c * c).max(0.0).sqrt()];
        }
        for k in (1..base).rev() {
            let (l, r) = (2 * k, 2 * k + 1);
            let (el, er) = (cs[l][0] > 1.0, cs[r][0] > 1.0);
            if el && er {
                continue;
            }
            if er || el {
                let c = if er { l } else { r };
                axis[k] = axis[c];
                cs[k] = cs[c];
                continue;
            }
            let (al, ar) = (axis[l], axis[r]);
            let a = unit([al[0] + ar[0], al[1] + ar[1], al[2] + ar[2]]).unwrap_or(al);
            let mut c = 1.0f64;
            for ch in [l, r] {
                // cos(beta + alpha_child), beta the angle between the axes; -1 past pi.
                let b = axis[ch];
                let cb = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
                let x = [
                    a[1] * b[2] - a[2] * b[1],
                    a[2] * b[0] - a[0] * b[2],
                    a[0] * b[1] - a[1] * b[0],
                ];
                let sb = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
                let [ca, sa] = cs[ch];
                let mut cc = cb * ca - sb * sa;
                // beta + alpha > pi exactly when the sine of the sum is negative.
                if sb * ca + cb * sa < 0.0 {
                    cc = -1.0;
                }
                c = c.min(cc);
            }
            let c = c.max(-1.0);
            axis[k] = a;
            cs[k] = [c, (1.0 - c * c).max(0.0).sqrt()];
        }
        Ok(Tree {
            x,
            y,
            z,
            frame: order,
            axis,
            cs,
            base,
        })
    }

    /// Number of points.
    pub(crate) fn len(&self) -> usize {
        self.x.len()
    }

    /// Upper bound of `|r . p|` over node `k`'s cone; `-inf` for an empty node.
    #[inline(always)]
    fn bound(&self, k: usize, r: [f64; 3]) -> f64 {
        let [ca, sa] = self.cs[k];
        if ca > 1.0 {
            return f64::NEG_INFINITY;
        }
        let a = self.axis[k];
        let x = (r[0] * a[0] + r[1] * a[1] + r[2] * a[2]).abs();
        if x >= ca {
            return 1.0 + MARGIN;
        }
        let s = (1.0 - x * x).max(0.0).sqrt();
        if s < 1e-5 {
            return 1.0 + MARGIN; // too close to the axis for the formula's rounding
        }
        x * ca + s * sa + MARGIN
    }

    /// `max_t |r . p_t|` and the lowest frame attaining it; `None` as soon as some frame
    /// gives a value above `stop_above` (the candidate is abandoned: it cannot be the best).
    pub(crate) fn max_abs_dot(&self, r: [f64; 3], stop_above: f64) -> Option<(f64, u32)> {
        let n = self.len();
        let (mut m, mut best) = (-1.0f64, u32::MAX);
        #[cfg(test)]
        LEAVES.with(|c| c.set(0));
        let mut stack: [(usize, f64); 128] = [(0, 0.0); 128];
        let mut sp = 1;
        stack[0] = (1, f64::INFINITY);
        while sp > 0 {
            sp -= 1;
            let (k, b) = stack[sp];
            if b < m {
                continue;
            }
            if k >= self.base {
                let j = k - self.base;
                let (s, e) = (j * LEAF, ((j + 1) * LEAF).min(n));
                #[cfg(test)]
                LEAVES.with(|c| c.set(c.get() + 1));
                for i in s..e {
                    let d = (r[0] * self.x[i] + r[1] * self.y[i] + r[2] * self.z[i]).abs();
                    if d > m || (d == m && self.frame[i] < best) {
                        m = d;
                        best = self.frame[i];
                    }
                }
                if m > stop_above {
                    return None;
                }
                continue;
            }
            let (a, c) = (2 * k, 2 * k + 1);
            let (ba, bc) = (self.bound(a, r), self.bound(c, r));
            // Push the less promising child first so the better one is visited first.
            if ba >= bc {
                stack[sp] = (c, bc);
                stack[sp + 1] = (a, ba);
            } else {
                stack[sp] = (a, ba);
                stack[sp + 1] = (c, bc);
            }
            sp += 2;
        }
        Some((m, best))
    }
}

impl Tree {
    /// Calls `f(i)` for every position `i` (an index of [`Tree::x`], in curve order) whose
    /// point has `|r . p| >= c`. Cones are pruned with [`MARGIN`] to spare, so no such point
    /// is missed; a few points just below `c` may be reported too.
    pub(crate) fn within<F: FnMut(usize)>(&self, r: [f64; 3], c: f64, mut f: F) {
        let n = self.len();
        let mut stack: [usize; 128] = [0; 128];
        let mut sp = 1;
        stack[0] = 1;
        while sp > 0 {
            sp -= 1;
            let k = stack[sp];
            if self.bound(k, r) < c {
                continue;
            }
            if k >= self.base {
                let j = k - self.base;
                for i in j * LEAF..((j + 1) * LEAF).min(n) {
                    let d = (r[0] * self.x[i] + r[1] * self.y[i] + r[2] * self.z[i]).abs();
                    if d >= c - MARGIN {
                        f(i);
                    }
                }
                continue;
            }
            stack[sp] = 2 * k;
            stack[sp + 1] = 2 * k + 1;
            sp += 2;
        }
    }
}

#[cfg(test)]
thread_local! {
    /// Leaves visited by the last query on this thread (tests only).
    pub(crate) static LEAVES: core::cell::Cell<usize> = const { core::cell::Cell::new(0) };
}

#[cfg(test)]
mod hilbert_tests {
    use super::*;

    #[test]
    fn hilbert_is_a_continuous_bijection() {
        let n = 1u32 << ORDER;
        let mut at = vec![(u32::MAX, u32::MAX); (n * n) as usize];
        for x in 0..n {
            for y in 0..n {
                at[hilbert(x, y) as usize] = (x, y);
            }
        }
        for w in at.windows(2) {
            let (a, b) = (w[0], w[1]);
            assert_eq!(a.0.abs_diff(b.0) + a.1.abs_diff(b.1), 1);
        }
    }
}
