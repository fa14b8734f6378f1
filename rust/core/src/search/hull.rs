//! An incremental 3-D convex hull (beneath-beyond) with exact orientation tests.
//!
//! Vertices are unit vectors quantised to integers of at most 2^40 in magnitude; the
//! orientation determinant of four such points is computed exactly in `i128` (differences
//! below 2^41, the triple product below 2^126), so visibility decisions are never wrong and
//! the facet graph stays a consistent triangulated sphere whatever the degeneracies
//! (duplicate frames, four co-circular points, ...). A point exactly on a facet's plane does
//! not see it; a point inside the hull (or equal to a vertex) is not inserted. Quantisation
//! moves a point by at most 8e-13, far below the 1e-9 rad the search promises.
//!
//! Each facet keeps its outward unit normal and its plane's distance from the origin in
//! `f64`, computed from the unquantised vertices; a min-heap on that distance finds the facet
//! nearest the origin.

use core::cmp::{Ordering, Reverse};
use std::collections::BinaryHeap;

use crate::vec3::cube_face;

/// Quantisation scale: coordinates in [-1, 1] become integers in [-2^40, 2^40].
const SCALE: f64 = (1u64 << 40) as f64;

#[derive(Clone, Copy)]
pub(crate) struct Facet {
    pub(crate) v: [u32; 3],
    /// `nb[i]`: the facet across the edge `v[i] -> v[(i + 1) % 3]`.
    nb: [u32; 3],
    pub(crate) alive: bool,
    /// Outward unit normal.
    pub(crate) n: [f64; 3],
    /// Distance of the facet's plane from the origin.
    pub(crate) h: f64,
}

#[derive(Clone, Copy, PartialEq)]
struct Key(f64, u32);
impl Eq for Key {}
impl PartialOrd for Key {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Key {
    fn cmp(&self, o: &Self) -> Ordering {
        self.0.total_cmp(&o.0).then(self.1.cmp(&o.1))
    }
}

pub(crate) struct Hull {
    vq: Vec<[i64; 3]>,
    vf: Vec<[f64; 3]>,
    /// Caller's label of each vertex (frame index and sign).
    pub(crate) label: Vec<(u32, bool)>,
    pub(crate) facets: Vec<Facet>,
    heap: BinaryHeap<Reverse<Key>>,
    mark: Vec<u32>,
    stamp: u32,
    vmark: Vec<u32>,
    vstart: Vec<u32>,
    vend: Vec<u32>,
    last: u32,
    visible: Vec<u32>,
    /// A recently created facet per direction cell (cube map), to start point location.
    bucket: Vec<u32>,
}

/// Cells per cube-map face side of the point-location buckets.
const BUCKET_SIDE: usize = 48;

/// The cube-map cell of a direction.
#[inline]
fn cell(p: [f64; 3]) -> usize {
    let (face, u, v, m) = cube_face(p);
    if m.is_nan() || m <= 0.0 {
        return 0;
    }
    let side = BUCKET_SIDE as f64;
    let iu = (((u / m + 1.0) * 0.5 * side) as usize).min(BUCKET_SIDE - 1);
    let iv = (((v / m + 1.0) * 0.5 * side) as usize).min(BUCKET_SIDE - 1);
    (face * BUCKET_SIDE + iu) * BUCKET_SIDE + iv
}

#[inline]
fn quantise(p: [f64; 3]) -> [i64; 3] {
    [
        (p[0] * SCALE).round() as i64,
        (p[1] * SCALE).round() as i64,
        (p[2] * SCALE).round() as i64,
    ]
}

/// Sign of the orientation of `q` relative to the plane `(a, b, c)`:
/// `((b - a) x (c - a)) . (q - a)`, exactly.
#[inline]
fn orient(a: [i64; 3], b: [i64; 3], c: [i64; 3], q: [i64; 3]) -> Ordering {
    let d = [
        (b[0] - a[0]) as i128,
        (b[1] - a[1]) as i128,
        (b[2] - a[2]) as i128,
    ];
    let e = [
        (c[0] - a[0]) as i128,
        (c[1] - a[1]) as i128,
        (c[2] - a[2]) as i128,
    ];
    let f = [
        (q[0] - a[0]) as i128,
        (q[1] - a[1]) as i128,
        (q[2] - a[2]) as i128,
    ];
    let x = d[1] * e[2] - d[2] * e[1];
    let y = d[2] * e[0] - d[0] * e[2];
    let z = d[0] * e[1] - d[1] * e[0];
    (x * f[0] + y * f[1] + z * f[2]).cmp(&0)
}

impl Hull {
    /// Starts a hull on the tetrahedron of four labelled unit vectors; `None` if they are
    /// coplanar after quantisation.
    pub(crate) fn tetrahedron(pts: [([f64; 3], (u32, bool)); 4]) -> Option<Hull> {
        let mut h = Hull {
            vq: Vec::new(),
            vf: Vec::new(),
            label: Vec::new(),
            facets: Vec::new(),
            heap: BinaryHeap::new(),
            mark: Vec::new(),
            stamp: 0,
            vmark: Vec::new(),
            vstart: Vec::new(),
            vend: Vec::new(),
            last: 0,
            visible: Vec::new(),
            bucket: vec![u32::MAX; 6 * BUCKET_SIDE * BUCKET_SIDE],
        };
        for (p, l) in pts {
            h.push_vertex(p, l);
        }
        let q = [h.vq[0], h.vq[1], h.vq[2], h.vq[3]];
        if orient(q[0], q[1], q[2], q[3]) == Ordering::Equal {
            return None;
        }
        // The facet opposite vertex k, oriented so that k is below it.
        for k in 0..4u32 {
            let mut v: Vec<u32> = (0..4u32).filter(|&i| i != k).collect();
            let [a, b, c] = [v[0], v[1], v[2]].map(|i| h.vq[i as usize]);
            if orient(a, b, c, h.vq[k as usize]) == Ordering::Greater {
                v.swap(1, 2);
            }
            h.new_facet([v[0], v[1], v[2]], [u32::MAX; 3]);
        }
        for f in 0..4 {
            for e in 0..3 {
                let (a, b) = (h.facets[f].v[e], h.facets[f].v[(e + 1) % 3]);
                for g in 0..4 {
                    if g == f {
                        continue;
                    }
                    let w = h.facets[g].v;
                    if (0..3).any(|i| w[i] == b && w[(i + 1) % 3] == a) {
                        h.facets[f].nb[e] = g as u32;
                    }
                }
            }
        }
        Some(h)
    }

    fn push_vertex(&mut self, p: [f64; 3], label: (u32, bool)) -> u32 {
        // Predicates use the quantised point, facet planes the original one: planes then pass
        // through their own frames exactly, and thin facets keep accurate normals.
        self.vq.push(quantise(p));
        self.vf.push(p);
        self.label.push(label);
        self.vmark.push(0);
        self.vstart.push(0);
        self.vend.push(0);
        (self.vq.len() - 1) as u32
    }

    fn new_facet(&mut self, v: [u32; 3], nb: [u32; 3]) -> u32 {
        let [a, b, c] = v.map(|i| self.vf[i as usize]);
        let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let e = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            d[1] * e[2] - d[2] * e[1],
            d[2] * e[0] - d[0] * e[2],
            d[0] * e[1] - d[1] * e[0],
        ];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let n = [n[0] / len, n[1] / len, n[2] / len];
        let h = n[0] * a[0] + n[1] * a[1] + n[2] * a[2];
        let id = self.facets.len() as u32;
        self.facets.push(Facet {
            v,
            nb,
            alive: true,
            n,
            h,
        });
        self.mark.push(0);
        if h.is_finite() {
            self.heap.push(Reverse(Key(h, id)));
            self.bucket[cell(n)] = id;
        }
        self.last = id;
        id
    }

    #[inline]
    fn sees(&self, f: u32, q: [i64; 3]) -> bool {
        let v = self.facets[f as usize].v;
        orient(
            self.vq[v[0] as usize],
            self.vq[v[1] as usize],
            self.vq[v[2] as usize],
            q,
        ) == Ordering::Greater
    }

    #[inline]
    fn signed_dist(&self, f: u32, p: [f64; 3]) -> f64 {
        let fa = &self.facets[f as usize];
        fa.n[0] * p[0] + fa.n[1] * p[1] + fa.n[2] * p[2] - fa.h
    }

    /// A live facet that `q` sees: the hint, else a greedy walk from the facet last created
    /// near `p`'s direction, else a full scan.
    fn find_visible(&self, q: [i64; 3], p: [f64; 3], hint: Option<u32>) -> Option<u32> {
        if let Some(h) = hint {
            if self.facets[h as usize].alive && self.sees(h, q) {
                return Some(h);
            }
        }
        let b = self.bucket[cell(p)];
        let mut f = if b != u32::MAX && self.facets[b as usize].alive {
            b
        } else {
            self.last
        };
        if !self.facets[f as usize].alive {
            f = self.facets.iter().rposition(|x| x.alive)? as u32;
        }
        let mut d = self.signed_dist(f, p);
        for _ in 0..(64 + self.facets.len().min(1 << 12)) {
            if self.sees(f, q) {
                return Some(f);
            }
            let (mut bf, mut bd) = (f, d);
            for &g in &self.facets[f as usize].nb {
                let dg = self.signed_dist(g, p);
                if dg > bd {
                    bf = g;
                    bd = dg;
                }
            }
            if bf == f {
                break;
            }
            f = bf;
            d = bd;
        }
        (0..self.facets.len() as u32).find(|&g| self.facets[g as usize].alive && self.sees(g, q))
    }

    /// Inserts a labelled unit vector; `false` if it is inside the hull or on it.
    pub(crate) fn insert(&mut self, p: [f64; 3], label: (u32, bool), hint: Option<u32>) -> bool {
        let q = quantise(p);
        let Some(f0) = self.find_visible(q, p, hint) else {
            return false;
        };
        self.stamp = self.stamp.wrapping_add(1);
        let stamp = self.stamp;
        self.visible.clear();
        self.visible.push(f0);
        self.mark[f0 as usize] = stamp;
        let mut i = 0;
        while i < self.visible.len() {
            let f = self.visible[i];
            for e in 0..3 {
                let g = self.facets[f as usize].nb[e];
                if self.mark[g as usize] != stamp && self.sees(g, q) {
                    self.mark[g as usize] = stamp;
                    self.visible.push(g);
                }
            }
            i += 1;
        }
        let qi = self.push_vertex(p, label);
        let mut created = Vec::new();
        let visible = core::mem::take(&mut self.visible);
        for &f in &visible {
            let fa = self.facets[f as usize];
            for e in 0..3 {
                let g = fa.nb[e];
                if self.mark[g as usize] == stamp {
                    continue;
                }
                let (a, b) = (fa.v[e], fa.v[(e + 1) % 3]);
                let nf = self.new_facet([a, b, qi], [g, u32::MAX, u32::MAX]);
                let gv = self.facets[g as usize].v;
                for k in 0..3 {
                    if gv[k] == b && gv[(k + 1) % 3] == a {
                        self.facets[g as usize].nb[k] = nf;
                    }
                }
                self.vmark[a as usize] = stamp;
                self.vstart[a as usize] = nf;
                self.vmark[b as usize] = stamp;
                self.vend[b as usize] = nf;
                created.push(nf);
            }
        }
        for &nf in &created {
            let [a, b, _] = self.facets[nf as usize].v;
            self.facets[nf as usize].nb[1] = self.vstart[b as usize];
            self.facets[nf as usize].nb[2] = self.vend[a as usize];
        }
        for &f in &visible {
            self.facets[f as usize].alive = false;
            // Keep the bucket of a dying facet pointing into the cone that replaces it.
            let c = cell(self.facets[f as usize].n);
            if self.bucket[c] == f {
                self.bucket[c] = created[0];
            }
        }
        self.visible = visible;
        true
    }

    /// The live facet nearest the origin (smallest plane distance, then lowest id).
    pub(crate) fn nearest_facet(&mut self) -> Option<u32> {
        while let Some(&Reverse(Key(_, f))) = self.heap.peek() {
            if self.facets[f as usize].alive {
                return Some(f);
            }
            self.heap.pop();
        }
        None
    }

    /// Removes the facet [`Hull::nearest_facet`] returned from the queue (it stays in the
    /// hull), so that the next call returns the next nearest one.
    pub(crate) fn skip_nearest(&mut self) {
        self.heap.pop();
    }

    /// Number of vertices.
    pub(crate) fn num_vertices(&self) -> usize {
        self.vq.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn octahedron_inradius() {
        let e = |i: usize, s: f64| {
            let mut v = [0.0; 3];
            v[i] = s;
            v
        };
        let mut h = Hull::tetrahedron([
            (e(0, 1.0), (0, false)),
            (e(0, -1.0), (0, true)),
            (e(1, 1.0), (1, false)),
            (e(2, 1.0), (2, false)),
        ])
        .unwrap();
        assert!(h.insert(e(1, -1.0), (1, true), None));
        assert!(h.insert(e(2, -1.0), (2, true), None));
        // A duplicate and an interior point are rejected.
        assert!(!h.insert(e(2, -1.0), (2, true), None));
        assert!(!h.insert([0.1, 0.1, 0.1], (3, false), None));
        let live = h.facets.iter().filter(|f| f.alive).count();
        assert_eq!(live, 8);
        let f = h.nearest_facet().unwrap();
        assert!((h.facets[f as usize].h - 1.0 / 3f64.sqrt()).abs() < 1e-12);
        // Every live facet's neighbours are live and point back.
        for (i, f) in h.facets.iter().enumerate().filter(|(_, f)| f.alive) {
            for &g in &f.nb {
                let g = &h.facets[g as usize];
                assert!(g.alive && g.nb.contains(&(i as u32)));
            }
        }
    }
}
