//! A bounding-box tree over the unit vectors `p_t`, for exact `max_t |r . p_t|` queries.
//!
//! Points are sorted along a 3-D Morton curve (a stable radix sort, so the order is
//! deterministic), stored in that order as structure-of-arrays `x, y, z` plus their frame
//! index, and cut into leaves of [`LEAF`] consecutive points. A complete binary tree over the
//! leaves (heap layout: node 1 is the root, node `k` has children `2k`, `2k + 1`) keeps an
//! axis-aligned box per node. For a direction `r`, `|r . p|` over a box is bounded by
//! `max(sum_i max(r_i lo_i, r_i hi_i), -sum_i min(r_i lo_i, r_i hi_i))`; a branch-and-bound
//! descent visits only boxes that could beat the running maximum. The maximum it returns is
//! bit-for-bit the maximum a full scan computes with the same dot-product formula, and the
//! frame is the lowest one attaining it.

use super::UpPoints;

/// Points per leaf.
pub(crate) const LEAF: usize = 32;
/// Slack added to every box bound: covers the rounding of dot products and bounds.
const MARGIN: f64 = 1e-14;

pub(crate) struct Tree {
    pub(crate) x: Vec<f64>,
    pub(crate) y: Vec<f64>,
    pub(crate) z: Vec<f64>,
    pub(crate) frame: Vec<u32>,
    lo: Vec<[f64; 3]>,
    hi: Vec<[f64; 3]>,
    /// Leaf slots (a power of two); node `base + j` is leaf `j`.
    base: usize,
}

#[inline]
fn spread10(v: u32) -> u32 {
    // Spreads the low 10 bits of v to every third bit.
    let mut x = v & 0x3ff;
    x = (x | (x << 16)) & 0x030000ff;
    x = (x | (x << 8)) & 0x0300f00f;
    x = (x | (x << 4)) & 0x030c30c3;
    x = (x | (x << 2)) & 0x09249249;
    x
}

#[inline]
fn quant10(c: f64) -> u32 {
    ((c + 1.0) * 512.0).clamp(0.0, 1023.0) as u32
}

/// Stable LSD radix sort of `idx` by `key[idx]` (30-bit keys), three passes of 10 bits.
fn radix_sort(key: &[u32], n: usize) -> Vec<u32> {
    let mut a: Vec<u32> = (0..n as u32).collect();
    let mut b = vec![0u32; n];
    for pass in 0..3 {
        let shift = 10 * pass;
        let mut count = vec![0usize; 1025];
        for &i in &a {
            count[((key[i as usize] >> shift) & 0x3ff) as usize + 1] += 1;
        }
        for k in 0..1024 {
            count[k + 1] += count[k];
        }
        for &i in &a {
            let d = ((key[i as usize] >> shift) & 0x3ff) as usize;
            b[count[d]] = i;
            count[d] += 1;
        }
        core::mem::swap(&mut a, &mut b);
    }
    a
}

impl Tree {
    /// Builds the tree over every point of `p` (at least one).
    pub(crate) fn build(p: &UpPoints) -> Tree {
        let n = p.len();
        let key: Vec<u32> = (0..n)
            .map(|t| {
                spread10(quant10(p.x[t]))
                    | (spread10(quant10(p.y[t])) << 1)
                    | (spread10(quant10(p.z[t])) << 2)
            })
            .collect();
        let order = radix_sort(&key, n);
        let x: Vec<f64> = order.iter().map(|&t| p.x[t as usize]).collect();
        let y: Vec<f64> = order.iter().map(|&t| p.y[t as usize]).collect();
        let z: Vec<f64> = order.iter().map(|&t| p.z[t as usize]).collect();
        let leaves = n.div_ceil(LEAF).max(1);
        let base = leaves.next_power_of_two();
        let mut lo = vec![[f64::INFINITY; 3]; 2 * base];
        let mut hi = vec![[f64::NEG_INFINITY; 3]; 2 * base];
        for j in 0..leaves {
            let (s, e) = (j * LEAF, ((j + 1) * LEAF).min(n));
            let (mut l, mut h) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
            for k in s..e {
                let v = [x[k], y[k], z[k]];
                for a in 0..3 {
                    l[a] = l[a].min(v[a]);
                    h[a] = h[a].max(v[a]);
                }
            }
            lo[base + j] = l;
            hi[base + j] = h;
        }
        for k in (1..base).rev() {
            let (a, b) = (2 * k, 2 * k + 1);
            for c in 0..3 {
                lo[k][c] = lo[a][c].min(lo[b][c]);
                hi[k][c] = hi[a][c].max(hi[b][c]);
            }
        }
        Tree {
            x,
            y,
            z,
            frame: order,
            lo,
            hi,
            base,
        }
    }

    /// Number of points.
    pub(crate) fn len(&self) -> usize {
        self.x.len()
    }

    /// Upper bound of `|r . p|` over node `k`'s box; `-inf` for an empty node.
    #[inline(always)]
    fn bound(&self, k: usize, r: [f64; 3]) -> f64 {
        let (l, h) = (self.lo[k], self.hi[k]);
        if l[0] > h[0] {
            return f64::NEG_INFINITY;
        }
        let (mut up, mut dn) = (0.0, 0.0);
        for a in 0..3 {
            let (u, v) = (r[a] * l[a], r[a] * h[a]);
            up += u.max(v);
            dn += u.min(v);
        }
        up.max(-dn) + MARGIN
    }

    /// `max_t |r . p_t|` and the lowest frame attaining it; `None` as soon as some frame
    /// gives a value above `stop_above` (the candidate is abandoned: it cannot be the best).
    pub(crate) fn max_abs_dot(&self, r: [f64; 3], stop_above: f64) -> Option<(f64, u32)> {
        let n = self.len();
        let (mut m, mut best) = (-1.0f64, u32::MAX);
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
