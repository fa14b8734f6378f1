//! Motion-direction search (Ma et al. 2019, Section 5): the direction `r` in the root frame
//! that stays farthest from vertical over a whole clip.
//!
//! With `p_t = g_t^{-1}(up)` (the world vertical seen from the root at frame `t`), a
//! candidate `r` has clearance `c(r) = min_t arccos |r . p_t|`, the angle between `g_t(r)`
//! and the vertical line at the clip's worst frame. Three searches maximise it:
//!
//! - [`grid`]: the paper's Algorithm 1. The `N` directions of the antipodally symmetric
//!   spherical Fibonacci lattice ([`fibonacci_sphere`]) are each scored by their worst frame,
//!   `max_t |r . p_t|` (no `arccos` in the loop; `c(r) = c(-r)`, so only the first
//!   `ceil(N / 2)` lattice points are scored), candidates in parallel, and the best (lowest
//!   score, ties to the lowest index) is returned. A candidate is abandoned as soon as one of
//!   its frames is worse than the best complete score so far, which can never change the
//!   answer. [`GridAccel::Tree`] visits the frames through a tree of bounding cones
//!   (nearest frames first, cones that cannot matter skipped) and returns bit-for-bit the
//!   answer of the plain structure-of-arrays scan [`GridAccel::Scan`].
//! - [`exact`]: the optimum over the whole sphere. `max_t |r . p_t|` is the support function
//!   of `K = conv{+-p_t}`; its minimum over unit `r` is `K`'s inradius, attained at the
//!   normal of the facet of `K` nearest the origin. An exact-predicate incremental hull of a
//!   small subset of `{+-p_t}` is grown until its nearest facet has no frame beyond it
//!   (checked against every frame through the tree), so the answer is certified on the full
//!   set while the hull stays small. Degenerate clips are handled apart (see [`Case`]).
//! - [`auto`]: the paper's policy: the facing axis if its clearance reaches the threshold,
//!   else the lateral axis, else the exact optimum.

mod hull;
mod lattice;
mod tree;

use rayon::prelude::*;

use crate::error::{Error, Result, RowProblem};
use crate::real::Real;
use crate::yaw::{load, Conventions, Up};

pub use lattice::{fibonacci_sphere, lattice_point, sincos_turns};

use hull::Hull;
use tree::Tree;

/// Frames per parallel task in the linear scans.
const CHUNK: usize = 1 << 14;
/// Below this `|a x p|` every frame counts as parallel to the first (the answer, orthogonal
/// to it, is then within this many radians of the optimum).
const COLLINEAR: f64 = 1e-9;
/// Below this `|n . p|` every frame counts as on the great circle of pole `n`.
const COPLANAR: f64 = 1e-12;
/// Below this `|a x p|` spread the hull's facet normals lose accuracy to quantisation, so the
/// orthogonal direction of the collinear case is scored as a candidate too.
const NEEDLE: f64 = 1e-3;
/// A frame beyond a hull facet by less than this (in `|r . p|`) does not refute it; covers
/// the 8e-13 quantisation of the hull's predicates.
const VIOLATION: f64 = 4e-12;
/// Frames (with their antipodes) seeding the exact hull, spread along the tree's curve.
const SEEDS: usize = 64;

/// The unit vectors `p_t = g_t^{-1}(up)`, structure-of-arrays, in `f64`.
#[derive(Clone, Debug, Default)]
pub struct UpPoints {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<f64>,
}

/// `g^{-1}(up)` of a unit quaternion (x, y, z, w): row `up` of its rotation matrix.
#[inline(always)]
fn up_in_root(q: glam::DQuat, up: Up) -> [f64; 3] {
    let (x, y, z, w) = (q.x, q.y, q.z, q.w);
    let v = match up {
        Up::Y => [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        Up::Z => [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    };
    let inv = 1.0 / (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] * inv, v[1] * inv, v[2] * inv]
}

fn row_of(e: &Error) -> usize {
    match e {
        Error::BadRow { row, .. } => *row,
        _ => usize::MAX,
    }
}

impl UpPoints {
    /// `p_t` of every quaternion row of a clip (rows normalised, computed in `f64`).
    ///
    /// # Errors
    /// [`Error::Invalid`] for an empty clip, [`Error::Shape`] if `quat.len()` is not a
    /// multiple of 4, [`Error::BadRow`] naming the first zero-norm or non-finite row.
    pub fn from_quat<T: Real>(quat: &[T], conv: Conventions) -> Result<UpPoints> {
        if quat.len() % 4 != 0 {
            return Err(Error::Shape(format!(
                "`quat` holds {} values, not a whole number of quaternions",
                quat.len()
            )));
        }
        let n = quat.len() / 4;
        if n == 0 {
            return Err(Error::Invalid(
                "`quat` has no frames: a clip needs at least one".into(),
            ));
        }
        if n > u32::MAX as usize {
            return Err(Error::Invalid(format!(
                "`quat` has {n} frames; a clip can have at most {}",
                u32::MAX
            )));
        }
        let mut p = UpPoints {
            x: vec![0.0; n],
            y: vec![0.0; n],
            z: vec![0.0; n],
        };
        let fill = |r0: usize, xs: &mut [f64], ys: &mut [f64], zs: &mut [f64]| {
            for i in 0..xs.len() {
                let t = r0 + i;
                let r = &quat[4 * t..4 * t + 4];
                let row = [r[0].to_f64(), r[1].to_f64(), r[2].to_f64(), r[3].to_f64()];
                let q = match load::<f64>(&row, conv.scalar_first) {
                    Ok(q) => q,
                    Err(problem) => {
                        return Some(Error::BadRow {
                            arg: "quat",
                            row: t,
                            problem,
                        })
                    }
                };
                let v = up_in_root(q, conv.up);
                xs[i] = v[0];
                ys[i] = v[1];
                zs[i] = v[2];
            }
            None
        };
        let bad = if n <= CHUNK {
            fill(0, &mut p.x, &mut p.y, &mut p.z)
        } else {
            p.x.par_chunks_mut(CHUNK)
                .zip(p.y.par_chunks_mut(CHUNK))
                .zip(p.z.par_chunks_mut(CHUNK))
                .enumerate()
                .map(|(c, ((xs, ys), zs))| fill(c * CHUNK, xs, ys, zs))
                .reduce(
                    || None,
                    |a, b| match (a, b) {
                        (Some(x), Some(y)) => Some(if row_of(&y) < row_of(&x) { y } else { x }),
                        (x, None) => x,
                        (None, y) => y,
                    },
                )
        };
        match bad {
            Some(e) => Err(e),
            None => Ok(p),
        }
    }

    /// Builds from unit vectors (normalised here).
    ///
    /// # Errors
    /// [`Error::Invalid`] if empty, [`Error::BadRow`] for a zero or non-finite vector.
    pub fn from_vectors(v: &[[f64; 3]]) -> Result<UpPoints> {
        if v.is_empty() || v.len() > u32::MAX as usize {
            return Err(Error::Invalid(format!(
                "{} points: between 1 and 2^32 - 1 are needed",
                v.len()
            )));
        }
        let mut p = UpPoints::default();
        for (t, a) in v.iter().enumerate() {
            let n2 = a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
            let problem = if !n2.is_finite() {
                Some(RowProblem::NonFinite)
            } else if n2 == 0.0 {
                Some(RowProblem::ZeroNorm)
            } else {
                None
            };
            if let Some(problem) = problem {
                return Err(Error::BadRow {
                    arg: "points",
                    row: t,
                    problem,
                });
            }
            let inv = 1.0 / n2.sqrt();
            p.x.push(a[0] * inv);
            p.y.push(a[1] * inv);
            p.z.push(a[2] * inv);
        }
        Ok(p)
    }

    /// Number of frames.
    #[inline]
    #[must_use]
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// `true` if there are no frames.
    #[inline]
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// `p_t`.
    #[inline]
    #[must_use]
    pub fn get(&self, t: usize) -> [f64; 3] {
        [self.x[t], self.y[t], self.z[t]]
    }
}

/// A scored direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Found {
    /// Unit vector in the root frame.
    pub direction: [f64; 3],
    /// `c(direction) = min_t arccos |direction . p_t|`, radians in [0, pi/2].
    pub clearance: f64,
    /// The lowest frame attaining it.
    pub worst_frame: usize,
    /// `max_t |direction . p_t|` (the score the searches minimise).
    pub max_dot: f64,
}

#[inline(always)]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline(always)]
fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

#[inline(always)]
fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// Unit vector of `a`, or `None` if it is zero or not finite.
fn unit(a: [f64; 3]) -> Option<[f64; 3]> {
    let n = norm(a);
    (n > 0.0 && n.is_finite()).then(|| scale(a, 1.0 / n))
}

/// The angle between `r` and the line of `p`: `atan2(|r x p|, |r . p|)`.
#[inline]
fn line_angle(r: [f64; 3], p: [f64; 3]) -> f64 {
    norm(cross(r, p)).atan2(dot(r, p).abs())
}

/// `(max, lowest index attaining it)` of `f(t)` over `0..n`, in parallel chunks.
fn argmax<F: Fn(usize) -> f64 + Sync>(n: usize, f: F) -> (f64, usize) {
    let run = |s: usize, e: usize| {
        let (mut m, mut at) = (f64::NEG_INFINITY, s);
        for t in s..e {
            let v = f(t);
            if v > m {
                m = v;
                at = t;
            }
        }
        (m, at)
    };
    if n <= CHUNK {
        return run(0, n);
    }
    (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| run(c * CHUNK, ((c + 1) * CHUNK).min(n)))
        .reduce(
            || (f64::NEG_INFINITY, usize::MAX),
            |a, b| {
                if b.0 > a.0 || (b.0 == a.0 && b.1 < a.1) {
                    b
                } else {
                    a
                }
            },
        )
}

/// Scores one direction over the clip: its clearance and worst frame (full scan).
///
/// # Errors
/// [`Error::BadDirection`] for a zero or non-finite `r`.
pub fn evaluate(p: &UpPoints, r: [f64; 3]) -> Result<Found> {
    let r = unit(r).ok_or_else(|| {
        Error::BadDirection(format!(
            "`direction` must be a finite non-zero 3-vector, got {r:?}"
        ))
    })?;
    let (m, t) = argmax(p.len(), |t| {
        (r[0] * p.x[t] + r[1] * p.y[t] + r[2] * p.z[t]).abs()
    });
    Ok(finish(p, r, m, t))
}

fn finish(p: &UpPoints, r: [f64; 3], m: f64, t: usize) -> Found {
    Found {
        // `+ 0.0` turns negative zeros (from sign flips) into zeros.
        direction: [r[0] + 0.0, r[1] + 0.0, r[2] + 0.0],
        clearance: line_angle(r, p.get(t)),
        worst_frame: t,
        max_dot: m,
    }
}

/// How [`grid`] visits the frames of each candidate. Both give identical answers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GridAccel {
    /// Branch and bound through the bounding-box tree (default; fast).
    Tree,
    /// The plain structure-of-arrays scan in frame order, with early abandonment.
    Scan,
}

/// The answer of [`grid`]: the best lattice direction and its index in the lattice.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridFound {
    pub found: Found,
    pub index: usize,
}

/// The largest lattice [`grid`] accepts (finer than 1e-4 rad; `exact` is the tool beyond).
pub const MAX_SAMPLES: usize = u32::MAX as usize;

/// Frames per block between two abandonment checks of the scan.
const BLOCK: usize = 512;

fn scan_candidate(p: &UpPoints, r: [f64; 3], stop_above: f64) -> Option<f64> {
    let n = p.len();
    let mut m = 0.0f64;
    let mut s = 0;
    while s < n {
        let e = (s + BLOCK).min(n);
        let (xs, ys, zs) = (&p.x[s..e], &p.y[s..e], &p.z[s..e]);
        for i in 0..xs.len() {
            let d = (r[0] * xs[i] + r[1] * ys[i] + r[2] * zs[i]).abs();
            m = if d > m { d } else { m };
        }
        if m > stop_above {
            return None;
        }
        s = e;
    }
    Some(m)
}

/// Lowest-score direction of the `samples`-point lattice (Algorithm 1), see the module docs.
///
/// # Errors
/// [`Error::Invalid`] if `samples` is 0 or the clip is empty.
pub fn grid(p: &UpPoints, samples: usize, accel: GridAccel) -> Result<GridFound> {
    if samples == 0 {
        return Err(Error::Invalid("`samples` must be at least 1".into()));
    }
    if samples > MAX_SAMPLES {
        return Err(Error::Invalid(format!(
            "`samples` must be at most {MAX_SAMPLES}, got {samples} (method=\"exact\" finds \
             the optimum without a lattice)"
        )));
    }
    if p.is_empty() {
        return Err(Error::Invalid("the clip has no frames".into()));
    }
    let h = samples.div_ceil(2);
    // Small lattices are precomputed; huge ones (user-chosen `samples`) are computed per
    // candidate rather than allocated, so no `samples` can exhaust memory or overflow.
    let lattice: Vec<[f64; 3]> = if h <= 1 << 20 {
        (0..h).map(|i| lattice_point(i, samples)).collect()
    } else {
        Vec::new()
    };
    let point = |i: usize| {
        lattice
            .get(i)
            .copied()
            .unwrap_or_else(|| lattice_point(i, samples))
    };
    let tree = (accel == GridAccel::Tree).then(|| Tree::build(p));
    let best = core::sync::atomic::AtomicU64::new(f64::INFINITY.to_bits());
    let score = |i: usize| -> Option<(f64, usize)> {
        let stop = f64::from_bits(best.load(core::sync::atomic::Ordering::Relaxed));
        let m = match &tree {
            Some(t) => t.max_abs_dot(point(i), stop)?.0,
            None => scan_candidate(p, point(i), stop)?,
        };
        // Scores are >= 0, whose IEEE bit patterns order like the numbers.
        best.fetch_min(m.to_bits(), core::sync::atomic::Ordering::Relaxed);
        Some((m, i))
    };
    let pick = |a: Option<(f64, usize)>, b: Option<(f64, usize)>| match (a, b) {
        (Some(x), Some(y)) => Some(if y.0 < x.0 || (y.0 == x.0 && y.1 < x.1) {
            y
        } else {
            x
        }),
        (x, None) => x,
        (None, y) => y,
    };
    let work = h.saturating_mul(p.len());
    let winner = if work < (1 << 16) || rayon::current_num_threads() == 1 {
        (0..h).map(score).fold(None, pick)
    } else {
        (0..h)
            .into_par_iter()
            .with_min_len(4)
            .map(score)
            .reduce(|| None, pick)
    };
    let (m, i) = winner.ok_or_else(|| Error::Invalid("no candidate was scored".into()))?;
    let r = point(i);
    let (m2, t) = match &tree {
        Some(tr) => {
            let (m2, t) = tr
                .max_abs_dot(r, f64::INFINITY)
                .ok_or_else(|| Error::Invalid("internal: winner abandoned".into()))?;
            (m2, t as usize)
        }
        None => argmax(p.len(), |t| {
            (r[0] * p.x[t] + r[1] * p.y[t] + r[2] * p.z[t]).abs()
        }),
    };
    debug_assert_eq!(m.to_bits(), m2.to_bits());
    Ok(GridFound {
        found: finish(p, r, m2, t),
        index: i,
    })
}

/// What kind of clip [`exact`] met.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Case {
    /// The optimum is the normal of the facet of `conv{+-p_t}` nearest the origin.
    General,
    /// Every `p_t` lies on one great circle: its pole has clearance pi/2.
    GreatCircle,
    /// Every `p_t` is the same or antipodal (or there is one frame): any `r` orthogonal to
    /// it has clearance pi/2; the one nearest the preferred axes is returned.
    Collinear,
}

impl Case {
    /// Lower-case name ("general", "great_circle", "collinear").
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Case::General => "general",
            Case::GreatCircle => "great_circle",
            Case::Collinear => "collinear",
        }
    }
}

/// The answer of [`exact`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Exact {
    pub found: Found,
    pub case: Case,
    /// Vertices of the certified hull (0 for the degenerate cases).
    pub hull_vertices: usize,
}

/// `r` or `-r`, whichever points along `prefer[0]`, else along `prefer[1]`, else has its
/// first non-zero component positive.
fn orient_sign(r: [f64; 3], prefer: &[[f64; 3]; 2]) -> [f64; 3] {
    for a in prefer {
        let d = dot(r, *a);
        if d.abs() > 1e-12 {
            return if d > 0.0 { r } else { scale(r, -1.0) };
        }
    }
    for c in r {
        if c != 0.0 {
            return if c > 0.0 { r } else { scale(r, -1.0) };
        }
    }
    r
}

/// The unit vector orthogonal to `a` nearest `prefer[0]`, else `prefer[1]`, else an axis.
fn perpendicular(a: [f64; 3], prefer: &[[f64; 3]; 2]) -> [f64; 3] {
    let e = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]];
    for f in prefer.iter().chain(e.iter()) {
        let w = [
            f[0] - dot(*f, a) * a[0],
            f[1] - dot(*f, a) * a[1],
            f[2] - dot(*f, a) * a[2],
        ];
        if norm(w) > 1e-6 {
            if let Some(u) = unit(w) {
                return u;
            }
        }
    }
    [1.0, 0.0, 0.0]
}

/// The direction of largest clearance over the whole sphere, see the module docs.
/// `prefer` (normally the facing then the lateral axis) picks the sign of the answer and,
/// for a collinear clip, which of the orthogonal directions is returned.
///
/// # Errors
/// [`Error::Invalid`] for an empty clip.
pub fn exact(p: &UpPoints, prefer: [[f64; 3]; 2]) -> Result<Exact> {
    let n = p.len();
    if n == 0 {
        return Err(Error::Invalid("the clip has no frames".into()));
    }
    let prefer = [
        unit(prefer[0]).unwrap_or([1.0, 0.0, 0.0]),
        unit(prefer[1]).unwrap_or([0.0, 0.0, 1.0]),
    ];
    let degenerate = |r: [f64; 3], case: Case| -> Result<Exact> {
        Ok(Exact {
            found: evaluate(p, r)?,
            case,
            hull_vertices: 0,
        })
    };
    let a = p.get(0);
    let (s2, ic) = argmax(n, |t| {
        let c = cross(a, p.get(t));
        dot(c, c)
    });
    if s2.sqrt() <= COLLINEAR {
        return degenerate(perpendicular(a, &prefer), Case::Collinear);
    }
    let c = p.get(ic);
    let pole = unit(cross(a, c)).unwrap_or([0.0, 1.0, 0.0]);
    let (dd, id) = argmax(n, |t| dot(pole, p.get(t)).abs());
    if dd <= COPLANAR {
        return degenerate(orient_sign(pole, &prefer), Case::GreatCircle);
    }
    let d = p.get(id);
    let neg = |v: [f64; 3]| scale(v, -1.0);
    let Some(mut hull) = Hull::tetrahedron([
        (a, (0, false)),
        (neg(a), (0, true)),
        (c, (ic as u32, false)),
        (d, (id as u32, false)),
    ]) else {
        return degenerate(orient_sign(pole, &prefer), Case::GreatCircle);
    };
    hull.insert(neg(c), (ic as u32, true), None);
    hull.insert(neg(d), (id as u32, true), None);
    let tree = Tree::build(p);
    let seeds = SEEDS.min(n);
    for k in 0..seeds {
        let t = tree.frame[k * n / seeds];
        let v = p.get(t as usize);
        hull.insert(v, (t, false), None);
        hull.insert(neg(v), (t, true), None);
    }
    let mut f;
    let mut guard = 0usize;
    // The refuted facet whose normal scored best: the answer if none can be certified.
    let mut fallback: Option<(f64, u32)> = None;
    loop {
        let Some(top) = hull.nearest_facet() else {
            f = fallback
                .ok_or_else(|| Error::Invalid("internal: empty hull".into()))?
                .1;
            break;
        };
        f = top;
        let fa = hull.facets[f as usize];
        let (m, t) = tree
            .max_abs_dot(fa.n, f64::INFINITY)
            .ok_or_else(|| Error::Invalid("internal: exact query abandoned".into()))?;
        if m <= fa.h + VIOLATION {
            break;
        }
        if fallback.is_none_or(|b| m < b.0) {
            fallback = Some((m, f));
        }
        let v = p.get(t as usize);
        let (v, s) = if dot(fa.n, v) > 0.0 {
            (v, false)
        } else {
            (neg(v), true)
        };
        let ok1 = hull.insert(v, (t, s), Some(f));
        let ok2 = hull.insert(neg(v), (t, !s), None);
        guard += 1;
        if !ok1 && !ok2 {
            // Refuted, yet the frame beyond it is on the hull already: a sliver facet
            // between near-duplicate vertices (1e-13 apart), whose plane is rounding noise.
            // It was wrongly accepted before (clearance ~0 where pi/3 was possible); now it
            // leaves the queue and the next nearest facet is tried.
            hull.skip_nearest();
        }
        if guard > 4 * n + 64 {
            f = fallback.map_or(f, |b| b.1);
            break;
        }
    }
    // Polish: the plane through the facet's original (unquantised) vertices.
    let fa = hull.facets[f as usize];
    let vert = |k: usize| {
        let (t, s) = hull.label[fa.v[k] as usize];
        let v = p.get(t as usize);
        if s {
            neg(v)
        } else {
            v
        }
    };
    let (va, vb, vc) = (vert(0), vert(1), vert(2));
    let sub = |x: [f64; 3], y: [f64; 3]| [x[0] - y[0], x[1] - y[1], x[2] - y[2]];
    let mut best: Option<(f64, [f64; 3], usize)> = None;
    let needle = (s2.sqrt() < NEEDLE).then(|| perpendicular(a, &prefer));
    let cands = [unit(cross(sub(vb, va), sub(vc, va))), Some(fa.n), needle];
    for r in cands.into_iter().flatten() {
        let r = orient_sign(r, &prefer);
        if let Some((m, t)) = tree.max_abs_dot(r, f64::INFINITY) {
            if best.is_none_or(|b| m < b.0) {
                best = Some((m, r, t as usize));
            }
        }
    }
    let (m, r, t) = best.ok_or_else(|| Error::Invalid("internal: no facet normal".into()))?;
    Ok(Exact {
        found: finish(p, r, m, t),
        case: Case::General,
        hull_vertices: hull.num_vertices(),
    })
}

/// Which rule of the automatic policy chose the direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rule {
    /// The facing axis had enough clearance.
    Facing,
    /// The facing axis did not, the lateral axis did.
    Lateral,
    /// Neither did: the exact optimum.
    Exact,
}

impl Rule {
    /// Lower-case name ("facing", "lateral", "exact").
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Rule::Facing => "facing",
            Rule::Lateral => "lateral",
            Rule::Exact => "exact",
        }
    }
}

/// The answer of [`auto`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Auto {
    pub found: Found,
    pub rule: Rule,
    /// Set when the rule is [`Rule::Exact`].
    pub exact: Option<Exact>,
}

/// The facing axis if `c(facing) >= min_clearance`, else the lateral axis if
/// `c(lateral) >= min_clearance`, else the exact optimum.
///
/// # Errors
/// [`Error::BadDirection`] for a zero axis, [`Error::Invalid`] for an empty clip.
pub fn auto(p: &UpPoints, facing: [f64; 3], lateral: [f64; 3], min_clearance: f64) -> Result<Auto> {
    let f = evaluate(p, facing)?;
    if f.clearance >= min_clearance {
        return Ok(Auto {
            found: f,
            rule: Rule::Facing,
            exact: None,
        });
    }
    let l = evaluate(p, lateral)?;
    if l.clearance >= min_clearance {
        return Ok(Auto {
            found: l,
            rule: Rule::Lateral,
            exact: None,
        });
    }
    let e = exact(p, [facing, lateral])?;
    Ok(Auto {
        found: e.found,
        rule: Rule::Exact,
        exact: Some(e),
    })
}

/// The table users look at first: the root axes, the automatic choice and the optimum.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Report {
    /// Root +X, +Y, +Z.
    pub axes: [Found; 3],
    pub auto: Auto,
    pub exact: Exact,
}

/// Scores the root axes, runs [`auto`] and [`exact`] on one clip, sharing the work.
///
/// # Errors
/// As [`auto`].
pub fn report(
    p: &UpPoints,
    facing: [f64; 3],
    lateral: [f64; 3],
    min_clearance: f64,
) -> Result<Report> {
    let axes = [
        evaluate(p, [1.0, 0.0, 0.0])?,
        evaluate(p, [0.0, 1.0, 0.0])?,
        evaluate(p, [0.0, 0.0, 1.0])?,
    ];
    let auto = auto(p, facing, lateral, min_clearance)?;
    let exact = match auto.exact {
        Some(e) => e,
        None => exact(p, [facing, lateral])?,
    };
    Ok(Report { axes, auto, exact })
}

#[cfg(test)]
mod tests;
