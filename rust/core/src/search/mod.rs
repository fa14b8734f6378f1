//! Motion-direction search (Ma et al. 2019, Section 5): the direction `r` in the root frame
//! that stays farthest from vertical over a whole clip.
//!
//! With `p_t = g_t^{-1}(up)` (the world vertical seen from the root at frame `t`), a
//! candidate `r` has clearance `c(r) = min_t arccos |r . p_t|`, the angle between `g_t(r)`
//! and the vertical line at the clip's worst frame. Three searches maximise it:
//!
//! - [`grid()`]: the paper's Algorithm 1. The `N` directions of the antipodally symmetric
//!   spherical Fibonacci lattice ([`fibonacci_sphere`]) are each scored by their worst frame,
//!   `max_t |r . p_t|` (no `arccos` in the loop; `c(r) = c(-r)`, so only the first
//!   `ceil(N / 2)` lattice points are scored), candidates in parallel, and the best (lowest
//!   score, ties to the lowest index) is returned. A candidate is abandoned as soon as one of
//!   its frames is worse than the best complete score so far, which can never change the
//!   answer. [`GridAccel::Tree`] visits the frames through a tree of bounding cones
//!   (nearest frames first, cones that cannot matter skipped) and returns bit-for-bit the
//!   answer of the plain structure-of-arrays scan [`GridAccel::Scan`].
//! - [`exact()`]: the optimum over the whole sphere. `max_t |r . p_t|` is the support function
//!   of `K = conv{+-p_t}`; its minimum over unit `r` is `K`'s inradius, attained at the
//!   normal of the facet of `K` nearest the origin. An exact-predicate incremental hull of a
//!   small subset of `{+-p_t}` is grown until its nearest facet has no frame beyond it
//!   (checked against every frame through the tree), so the answer is certified on the full
//!   set while the hull stays small. On clips whose frames spread over the sphere that
//!   subset would have to be a net of the whole sphere; there a covering filter (`cover`)
//!   first certifies, cell by cell of a cube-map grid, that most directions cannot beat a
//!   clearance already found, and the hull is built only on the frames near the few cells
//!   left open. Degenerate clips are handled apart (see [`Case`]).
//! - [`auto`]: the paper's policy: the facing axis if its clearance reaches the threshold,
//!   else the lateral axis, else the exact optimum.

mod cells;
mod clips;
mod cover;
mod exact;
mod grid;
mod hull;
mod lattice;
mod local;
mod points;
mod tree;

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::vec3::{cross, dot, norm, unit};

pub use clips::{search_clip, search_clips, Clip, ClipResult, Job, Method};
pub use exact::{exact, Case, Exact};
pub use grid::{grid, GridAccel, GridFound, MAX_SAMPLES};
pub use lattice::{fibonacci_sphere, lattice_point, sincos_turns};
pub use points::UpPoints;

/// Frames per parallel task in the linear scans.
const CHUNK: usize = 1 << 14;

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

/// The angle between `r` and the line of `p`: `atan2(|r x p|, |r . p|)`.
#[inline]
fn line_angle(r: [f64; 3], p: [f64; 3]) -> f64 {
    norm(cross(r, p)).atan2(dot(r, p).abs())
}

/// `(max, lowest index attaining it)` of `f(t)` over `0..n`, in parallel chunks. After an
/// interrupt request the remaining chunks are skipped (the caller checks and returns
/// [`Error::Interrupted`]).
fn argmax<F: Fn(usize) -> f64 + Sync>(n: usize, f: F) -> (f64, usize) {
    let run = |s: usize, e: usize| {
        let (mut m, mut at) = (f64::NEG_INFINITY, s);
        if crate::interrupt::requested() {
            return (m, at);
        }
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
    crate::interrupt::check()?;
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

/// Scores the root axes, runs [`auto`] and [`exact()`] on one clip, sharing the work.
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
#[cfg(test)]
mod tests_spread;
