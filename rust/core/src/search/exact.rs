//! The optimum over the whole sphere: the inradius of `conv{+-p_t}`, through an exact
//! incremental hull certified against every frame, after the covering filter
//! ([`super::cover`]) on clips that spread over the sphere.

use super::cover::{expected_clearance, spread};
use super::hull::Hull;
use super::tree::Tree;
use super::{argmax, evaluate, finish, Found, UpPoints};
use crate::error::{Error, Result};
use crate::vec3::{cross, dot, norm, scale, unit};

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
pub(super) const VIOLATION: f64 = 4e-12;
/// Frames (with their antipodes) seeding the exact hull, spread along the tree's curve.
const SEEDS: usize = 64;
/// From this many frames on, a clip whose seed hull's nearest facet normal has a clearance
/// below [`SPREAD_RATIO`] times [`expected_clearance`] tries the covering filter first.
pub(super) const SPREAD_MIN: usize = 8_000;
const SPREAD_RATIO: f64 = 4.0;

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
    /// Vertices of the hull the answer was certified on: the refinement's, or the covering
    /// filter's (built on the frames near the open cells only); 0 for the degenerate cases.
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
    exact_with(p, prefer, SPREAD_MIN)
}

/// [`exact`], trying the covering filter from `spread_min` frames on.
pub(super) fn exact_with(p: &UpPoints, prefer: [[f64; 3]; 2], spread_min: usize) -> Result<Exact> {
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
    crate::interrupt::check()?;
    let c = p.get(ic);
    let pole = unit(cross(a, c)).unwrap_or([0.0, 1.0, 0.0]);
    let (dd, id) = argmax(n, |t| dot(pole, p.get(t)).abs());
    if dd <= COPLANAR {
        return degenerate(orient_sign(pole, &prefer), Case::GreatCircle);
    }
    crate::interrupt::check()?;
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
    let tree = Tree::build(p)?;
    let seeds = SEEDS.min(n);
    for k in 0..seeds {
        let t = tree.frame[k * n / seeds];
        let v = p.get(t as usize);
        hull.insert(v, (t, false), None);
        hull.insert(neg(v), (t, true), None);
    }
    let needle = (s2.sqrt() < NEEDLE).then(|| perpendicular(a, &prefer));
    // The seed hull's nearest facet normal, scored on every frame, is a clearance the clip
    // reaches: far above that of uniform frames (a wide empty cap, as in mocap), the
    // refinement is quick and the filter's grid would be too fine; near it, the filter runs.
    if n >= spread_min {
        if let Some(top) = hull.nearest_facet() {
            let first = tree
                .max_abs_dot(hull.facets[top as usize].n, f64::INFINITY)
                .map_or(1.0, |x| x.0);
            if first.min(1.0).acos() < SPREAD_RATIO * expected_clearance(n) {
                if let Some((h, f)) = spread(&tree, p)? {
                    return polish(p, &tree, &h, f, needle, &prefer);
                }
            }
        }
    }
    let mut f;
    let mut guard = 0usize;
    // The refuted facet whose normal scored best: the answer if none can be certified.
    let mut fallback: Option<(f64, u32)> = None;
    loop {
        crate::interrupt::check()?;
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
    polish(p, &tree, &hull, f, needle, &prefer)
}

/// The answer from certified facet `f` of `hull`: the best of the plane through its original
/// (unquantised) vertices, its stored normal and (for a needle-thin clip) `needle`.
fn polish(
    p: &UpPoints,
    tree: &Tree,
    hull: &Hull,
    f: u32,
    needle: Option<[f64; 3]>,
    prefer: &[[f64; 3]; 2],
) -> Result<Exact> {
    let neg = |v: [f64; 3]| scale(v, -1.0);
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
    let cands = [unit(cross(sub(vb, va), sub(vc, va))), Some(fa.n), needle];
    for r in cands.into_iter().flatten() {
        let r = orient_sign(r, prefer);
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
