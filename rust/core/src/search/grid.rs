//! The paper's Algorithm 1: the best direction of a spherical Fibonacci lattice.

use rayon::prelude::*;

use super::lattice::lattice_point;
use super::tree::Tree;
use super::{argmax, finish, Found, UpPoints};
use crate::error::{Error, Result};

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
    let tree = match accel {
        GridAccel::Tree => Some(Tree::build(p)?),
        GridAccel::Scan => None,
    };
    let best = core::sync::atomic::AtomicU64::new(f64::INFINITY.to_bits());
    let score = |i: usize| -> Option<(f64, usize)> {
        if crate::interrupt::requested() {
            return None;
        }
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
    crate::interrupt::check()?;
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
