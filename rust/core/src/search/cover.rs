//! The exact optimum of a clip whose frames spread over the sphere, through a certified
//! covering filter, so that the exact hull is built on a few dozen frames instead of a net
//! of the whole sphere.
//!
//! With `d(r) = min_t angle(r, +-p_t)` (the clearance) and any direction's clearance
//! `rho_l <= rho* = max d`: a cell `T` of [`Cells`] with centre `t` and radius `s` (every
//! direction of `T` within `s` of `t`) holds no direction better than `rho_l` as soon as some
//! frame is within `rho_l - s` of `t` (then `d < rho_l` all over `T`). Cells not covered so
//! are *open*; each is cut into sub-cells tested the same way with the exact `d` of their
//! centres ([`open_subcells`]). For a sub-cell left open, with centre `u` and radius `r`,
//! every direction of it has all its nearest frames within `d(u) + 2 r` of `u` (as
//! `d <= d(u) + r` there), and they are gathered exactly through the tree. On the union `Q`
//! of these frames, `max_Q |r . q| = max_t |r . p_t|` for every `r` in an open sub-cell, and
//! the optimum `r*` (in an open sub-cell, as `d(r*) >= rho_l`) is the normal of a facet of
//! `conv{+-Q}` whose vertices are its nearest frames. So the facet of `conv{+-Q}` nearest
//! the origin among those whose normal lies in an open sub-cell is the optimum; it is still
//! checked against every frame, and any doubt (a refuted facet, a degenerate `Q`, more open
//! cells than the budget, a grid that does not fit `rho_l`) returns `None`, leaving the
//! answer to the certified refinement of [`super::exact()`].
//!
//! Finding covering frames is the cheap part: each cell looks for a frame within
//! `rho_l - s` of its centre among those binned in it, then ring by ring among those binned
//! around it on the same face (with cells of radius below `rho_l / 2`, a cell's own frame
//! does); only the cells this leaves open (near large empty caps, and a few at face edges)
//! cost tree queries. `rho_l` comes from the empty cells farthest from the binned frames,
//! refined by a small local hull around each.

use std::collections::HashMap;

use rayon::prelude::*;

use super::cells::{Cells, BIN_SLACK, SLACK};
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
/// Cells per face side per radian of the expected clearance: a cell radius near a third of it.
const SIDE_SCALE: f64 = 3.6;
/// The cell radius aimed at, as a fraction of `rho_l`; a grid off by more than
/// [`COARSE`] / [`FINE`] is rebuilt at this fraction (once).
const AIM: f64 = 0.33;
const COARSE: f64 = 0.45;
const FINE: f64 = 0.1;
/// Open cells allowed per frame before the filter gives up (plus a fixed allowance).
const OPEN_PER_FRAME: f64 = 1.0 / 64.0;
const OPEN_MIN: f64 = 4096.0;
/// Cells per frame at most (memory bound of a grid far too fine).
const MAX_CELLS_PER_FRAME: usize = 4;

/// The clearance of the optimum of `n` uniformly random frames, roughly: the grid is sized
/// for it, and [`super::exact()`] tries this filter only on clips near it.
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

/// The 8 neighbours of a cell, those sharing an edge first.
const RING1: [(isize, isize); 8] = [
    (0, 1),
    (1, 0),
    (0, -1),
    (-1, 0),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];

/// Whether a frame binned within `RINGS` cells of `(axis, i, j)` on its face has
/// `t . q > c`, looking ring by ring from the cell itself outwards.
fn covered(cells: &Cells, t: [f64; 3], (axis, i, j): (usize, usize, usize), c: f64) -> bool {
    let side = cells.side;
    let hit = |a: usize, b: usize| {
        cells
            .points((axis * side + a) * side + b)
            .iter()
            .any(|q| dot(t, *q) > c)
    };
    if hit(i, j) {
        return true;
    }
    for (da, db) in RING1 {
        let (a, b) = (i.wrapping_add_signed(da), j.wrapping_add_signed(db));
        if a < side && b < side && hit(a, b) {
            return true;
        }
    }
    for r in 2..=RINGS {
        for a in i.saturating_sub(r)..(i + r + 1).min(side) {
            for b in j.saturating_sub(r)..(j + r + 1).min(side) {
                if a.abs_diff(i).max(b.abs_diff(j)) == r && hit(a, b) {
                    return true;
                }
            }
        }
    }
    false
}

/// Calls `f(c, (axis, i, j))` on every cell, row by row in parallel, and collects what it
/// returns.
fn each_cell<T: Send, F: Fn(usize, (usize, usize, usize)) -> Option<T> + Sync>(
    cells: &Cells,
    f: F,
) -> Vec<T> {
    let side = cells.side;
    (0..cells.len() / side)
        .into_par_iter()
        .with_min_len(8)
        .flat_map_iter(|row| {
            let f = &f;
            (0..side).filter_map(move |j| f(row * side + j, (row / side, row % side, j)))
        })
        .collect()
}

/// The [`CANDIDATES`] empty cells farthest from the binned frames: among those whose 8
/// neighbours are empty too (or among all empty cells when there are too few), ranked by the
/// nearest frame of the first ring of neighbours that holds one (and the ring after it).
fn candidates(cells: &Cells, all: bool) -> Vec<usize> {
    let side = cells.side;
    let mut found: Vec<(f64, usize)> = (0..cells.len() / side)
        .into_par_iter()
        .with_min_len(8)
        .flat_map_iter(|row| {
            let (axis, i) = (row / side, row % side);
            let rows = i.saturating_sub(1)..(i + 2).min(side);
            // Whether column `j` of the three rows around this one is empty.
            let empty: Vec<bool> = (0..side)
                .map(|j| {
                    rows.clone()
                        .all(|a| cells.count((axis * side + a) * side + j) == 0)
                })
                .collect();
            (0..side).filter_map(move |j| {
                let c = row * side + j;
                let lonely = || (j.saturating_sub(1)..(j + 2).min(side)).all(|b| empty[b]);
                if cells.count(c) > 0 || !(all || lonely()) {
                    return None;
                }
                let at = (axis, i, j);
                let t = cells.centre(axis, i, j);
                let mut m = f64::NEG_INFINITY;
                let mut r = 1;
                while m == f64::NEG_INFINITY && r <= RINGS {
                    m = block(cells, t, at, r, m);
                    if m > f64::NEG_INFINITY && r > 1 {
                        m = block(cells, t, at, r + 1, m);
                    }
                    r += 1;
                }
                Some((m, c))
            })
        })
        .collect();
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
        let cells = Cells::build(&tree.x, &tree.y, &tree.z, side);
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
    let c_cov = (rho_l - cells.radius - SLACK).cos();
    // A cell's own frame is within `radius + BIN_SLACK` of its centre: it covers the cell.
    let own_covers = 2.0 * cells.radius + BIN_SLACK + SLACK < rho_l;
    let open = each_cell(&cells, |c, at| {
        if own_covers && cells.count(c) > 0 {
            return None;
        }
        let t = cells.centre(at.0, at.1, at.2);
        (!covered(&cells, t, at, c_cov)).then_some(c)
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
