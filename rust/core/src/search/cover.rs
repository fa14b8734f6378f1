//! The exact optimum of a clip whose frames spread over the sphere, through a certified
//! covering filter, so that the exact hull is built on a few hundred frames instead of a net
//! of the whole sphere.
//!
//! With `d(r) = min_t angle(r, +-p_t)` (the clearance) and any direction's clearance
//! `rho_l <= rho* = max d`: a cell `T` of [`Cells`] with centre `t` and radius `s` (every
//! direction of `T` within `s` of `t`) holds no direction better than `rho_l` as soon as some
//! frame is within `rho_l - s` of `t` (then `d < rho_l` all over `T`). Cells not covered so
//! are *open*; for an open cell, every direction `r` of it has all its nearest frames within
//! `d(t) + 2 s` of `t` (as `d(r) <= d(t) + s`), and they are gathered exactly through the
//! tree. On the union `Q` of these frames, `max_Q |r . q| = max_t |r . p_t|` for every `r` in
//! an open cell, and the optimum `r*` (in an open cell, as `d(r*) >= rho_l`) is the normal of
//! a facet of `conv{+-Q}` whose vertices are its nearest frames. So the facet of `conv{+-Q}`
//! nearest the origin among those whose normal lies in an open cell is the optimum; it is
//! still checked against every frame, and any doubt (a refuted facet, a degenerate `Q`, more
//! open cells than the budget) returns `None`, leaving the answer to the certified
//! refinement of [`super::exact`].
//!
//! Finding covering frames is the cheap part: with cells of radius below `rho_l / 2`, a cell
//! holding a frame is covered by it; an empty cell looks at the frames binned in its 8
//! neighbours on the same face; only the cells this leaves open (those near large empty
//! caps, and a few at face edges) cost a tree query, and those still open are cut into
//! sub-cells ([`open_subcells`]) so that only frames near the few largest empty caps reach
//! the hull. `rho_l` comes from the empty cells farthest from the binned frames, refined by
//! a small local hull around each.

use std::collections::HashMap;

use rayon::prelude::*;

use super::cells::{Cells, SLACK};
use super::exact::VIOLATION;
use super::hull::Hull;
use super::local::{hull_of, local_best, open_subcells, score, SUB};
use super::tree::Tree;
use super::UpPoints;
use crate::error::Result;
use crate::vec3::dot;

/// Rings of neighbours searched for a candidate cell's nearest binned frame.
const RINGS: usize = 3;
/// Cells whose centres seed the lower bound `rho_l`.
const CANDIDATES: usize = 24;
/// Cells per face side per radian of the expected clearance: a cell radius near a quarter of it.
const SIDE_SCALE: f64 = 4.7;
/// The cell radius aimed at, as a fraction of `rho_l`; a grid off by more than
/// [`COARSE`] / [`FINE`] is rebuilt at this fraction (once).
const AIM: f64 = 0.25;
const COARSE: f64 = 0.4;
const FINE: f64 = 0.1;
/// Open cells allowed per frame before the filter gives up (plus a fixed allowance).
const OPEN_PER_FRAME: f64 = 1.0 / 64.0;
const OPEN_MIN: f64 = 4096.0;
/// Cells per frame at most (memory bound of a grid far too fine).
const MAX_CELLS_PER_FRAME: usize = 4;

/// The clearance of the optimum of `n` uniformly random frames, roughly: the grid is sized
/// for it, and [`super::exact`] tries this filter only on clips near it.
pub(crate) fn expected_clearance(n: usize) -> f64 {
    let n = n.max(2) as f64;
    (2.4 * n.ln() / n).sqrt()
}

/// `(axis, i, j)` of cell `c`.
#[inline]
fn split(cells: &Cells, c: usize) -> (usize, usize, usize) {
    let side = cells.side;
    (c / (side * side), (c / side) % side, c % side)
}

/// The largest `t . q` over the frames binned in the cells within `r` of `(axis, i, j)` on
/// its face, starting from `m`.
fn block(cells: &Cells, t: [f64; 3], (axis, i, j): (usize, usize, usize), r: usize, m: f64) -> f64 {
    let side = cells.side;
    let mut m = m;
    for a in i.saturating_sub(r)..(i + r + 1).min(side) {
        for b in j.saturating_sub(r)..(j + r + 1).min(side) {
            for q in cells.points((axis * side + a) * side + b) {
                m = m.max(dot(t, *q));
            }
        }
    }
    m
}

/// Per row of cells, calls `f(c, axis, i, j)` on every empty cell, in parallel, and collects
/// what it returns.
fn empty_cells<T: Send, F: Fn(usize, (usize, usize, usize)) -> Option<T> + Sync>(
    cells: &Cells,
    f: F,
) -> Vec<T> {
    let side = cells.side;
    (0..cells.len() / side)
        .into_par_iter()
        .with_min_len(8)
        .flat_map_iter(|row| {
            let f = &f;
            (0..side).filter_map(move |j| {
                let c = row * side + j;
                if cells.count(c) > 0 {
                    return None;
                }
                f(c, (row / side, row % side, j))
            })
        })
        .collect()
}

/// The [`CANDIDATES`] empty cells farthest from the binned frames: among those whose 8
/// neighbours are empty too (or among all empty cells when there are too few), ranked by the
/// nearest frame of the first ring of neighbours that holds one and the ring after it.
fn candidates(cells: &Cells, all: bool) -> Vec<usize> {
    let mut found = empty_cells(cells, |c, at| {
        let t = cells.centre(at.0, at.1, at.2);
        let mut m = block(cells, t, at, 1, f64::NEG_INFINITY);
        if m > f64::NEG_INFINITY && !all {
            return None;
        }
        let mut r = 2;
        while m == f64::NEG_INFINITY && r <= RINGS {
            m = block(cells, t, at, r, m);
            if m > f64::NEG_INFINITY {
                m = block(cells, t, at, r + 1, m);
            }
            r += 1;
        }
        Some((m, c))
    });
    let k = CANDIDATES.min(found.len());
    if k == 0 {
        return Vec::new();
    }
    found.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    found.truncate(k);
    found.into_iter().map(|x| x.1).collect()
}

/// The grid and the lower bound `rho_l` it was sized for; `None` if no grid fits.
fn sized_grid(tree: &Tree, p: &UpPoints) -> Result<Option<(Cells, f64)>> {
    let n = p.len();
    let max_side = (((MAX_CELLS_PER_FRAME * n / 3) as f64).sqrt() as usize).max(2);
    let mut side = ((SIDE_SCALE / expected_clearance(n)).ceil() as usize).clamp(2, max_side);
    let mut rho_l = 0.0f64;
    for attempt in 0..2 {
        let cells = Cells::build(p, side);
        crate::interrupt::check()?;
        let mut cand = candidates(&cells, false);
        if cand.len() < CANDIDATES {
            cand = candidates(&cells, true);
        }
        let best = cand
            .par_iter()
            .map(|&c| {
                let (axis, i, j) = split(&cells, c);
                local_best(tree, cells.centre(axis, i, j), cells.radius)
            })
            .reduce(|| 0.0, f64::max);
        rho_l = rho_l.max(best);
        crate::interrupt::check()?;
        let r = cells.radius / rho_l;
        if (FINE..=COARSE).contains(&r) {
            return Ok(Some((cells, rho_l)));
        }
        if attempt == 1 || !r.is_finite() {
            break;
        }
        side = ((side as f64 * r / AIM).ceil() as usize).clamp(2, max_side);
    }
    Ok(None)
}

/// The hull of the open cells' frames and its facet that is the optimum, see the module
/// docs; `None` when the filter cannot certify it (the caller refines instead).
///
/// # Errors
/// [`crate::Error::Interrupted`] between the phases.
pub(crate) fn spread(tree: &Tree, p: &UpPoints) -> Result<Option<(Hull, u32)>> {
    let Some((cells, rho_l)) = sized_grid(tree, p)? else {
        return Ok(None);
    };
    // Below `rho_l / 2` (COARSE), a cell's own frames cover it: only empty cells are tested.
    let c_cov = (rho_l - cells.radius - SLACK).cos();
    let open = empty_cells(&cells, |c, at| {
        let t = cells.centre(at.0, at.1, at.2);
        let covered = (1..=RINGS).any(|r| block(&cells, t, at, r, f64::NEG_INFINITY) > c_cov);
        (!covered).then_some(c)
    });
    if open.len() as f64 > OPEN_MIN + OPEN_PER_FRAME * p.len() as f64 {
        return Ok(None);
    }
    // Cells still open after an exact query, with their open sub-cells and frames.
    let found: Vec<(usize, u64, Vec<u32>)> = open
        .par_iter()
        .filter_map(|&c| {
            let (axis, i, j) = split(&cells, c);
            let m = score(tree, cells.centre(axis, i, j));
            if m > c_cov {
                return None;
            }
            let d_t = m.clamp(0.0, 1.0).acos();
            open_subcells(tree, &cells, c, d_t, rho_l).map(|(mask, pos)| (c, mask, pos))
        })
        .collect();
    crate::interrupt::check()?;
    let mut is_open = HashMap::new();
    let mut pos = Vec::new();
    for (c, mask, q) in found {
        is_open.insert(c, mask);
        pos.extend(q);
    }
    pos.sort_unstable();
    pos.dedup();
    let Some(mut hull) = hull_of(tree, &pos) else {
        return Ok(None);
    };
    crate::interrupt::check()?;
    while let Some(f) = hull.nearest_facet() {
        let fa = hull.facets[f as usize];
        let (c, sub) = cells.sub(fa.n, SUB);
        if is_open.get(&c).is_none_or(|m| m & (1 << sub) == 0) {
            hull.skip_nearest();
            continue;
        }
        return Ok((score(tree, fa.n) <= fa.h + VIOLATION).then_some((hull, f)));
    }
    Ok(None)
}
