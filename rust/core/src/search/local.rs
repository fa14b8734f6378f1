//! The local pieces of the covering filter ([`super::cover`]): exact hulls of a few frames,
//! the frames near a direction, the best clearance near a cell, and the sub-cells of an open
//! cell that stay open.

use super::cells::{Cells, SLACK};
use super::hull::Hull;
use super::tree::Tree;
use crate::vec3::{cross, dot, norm, scale, unit};

/// An open cell cut into `SUB x SUB` sub-cells.
pub(crate) const SUB: usize = 4;

/// The tree's point at position `i`.
#[inline]
fn at(tree: &Tree, i: usize) -> [f64; 3] {
    [tree.x[i], tree.y[i], tree.z[i]]
}

/// `max_t |r . p_t|` through the tree.
pub(crate) fn score(tree: &Tree, r: [f64; 3]) -> f64 {
    tree.max_abs_dot(r, f64::INFINITY).map_or(1.0, |x| x.0)
}

/// The angle of a `|cos|` in [0, 1].
#[inline]
fn angle(c: f64) -> f64 {
    c.clamp(0.0, 1.0).acos()
}

/// `cos` of an angle, 0 from pi/2 on (every line is within pi/2 of every other).
#[inline]
fn cos_within(a: f64) -> f64 {
    if a >= core::f64::consts::FRAC_PI_2 {
        0.0
    } else {
        a.cos()
    }
}

/// The exact hull of `+-q` for the tree positions `pos` (in curve order), labelled with their
/// frames; `None` if they lie on one great circle (or one line).
pub(crate) fn hull_of(tree: &Tree, pos: &[u32]) -> Option<Hull> {
    let first = *pos.first()? as usize;
    let a = at(tree, first);
    let far = |f: &dyn Fn([f64; 3]) -> f64| {
        pos.iter()
            .map(|&i| (f(at(tree, i as usize)), i as usize))
            .fold(
                (f64::NEG_INFINITY, first),
                |b, x| if x.0 > b.0 { x } else { b },
            )
    };
    let (s, ic) = far(&|v| norm(cross(a, v)));
    if s <= 1e-9 {
        return None;
    }
    let pole = unit(cross(a, at(tree, ic)))?;
    let (h, id) = far(&|v| dot(pole, v).abs());
    if h <= 1e-12 {
        return None;
    }
    let label = |i: usize, s: bool| (tree.frame[i], s);
    let (c, d) = (at(tree, ic), at(tree, id));
    let mut hull = Hull::tetrahedron([
        (a, label(first, false)),
        (scale(a, -1.0), label(first, true)),
        (c, label(ic, false)),
        (d, label(id, false)),
    ])?;
    hull.insert(scale(c, -1.0), label(ic, true), None);
    hull.insert(scale(d, -1.0), label(id, true), None);
    for &i in pos {
        let v = at(tree, i as usize);
        hull.insert(v, label(i as usize, false), None);
        hull.insert(scale(v, -1.0), label(i as usize, true), None);
    }
    Some(hull)
}

/// Tree positions within angle `radius` of the line of `t` (all of them; a few just beyond).
pub(crate) fn gather(tree: &Tree, t: [f64; 3], radius: f64, out: &mut Vec<u32>) {
    tree.within(t, cos_within(radius), |i| out.push(i as u32));
}

/// The best clearance found near centre `t` of a cell of radius `radius`: its own, and that
/// of the facet normal of the local hull nearest the origin among those within `radius`.
pub(crate) fn local_best(tree: &Tree, t: [f64; 3], radius: f64) -> f64 {
    let d = angle(score(tree, t));
    let mut pos = Vec::new();
    gather(tree, t, d + 2.0 * radius, &mut pos);
    let Some(mut hull) = hull_of(tree, &pos) else {
        return d;
    };
    let near = radius.cos();
    for _ in 0..4 * pos.len() + 8 {
        let Some(f) = hull.nearest_facet() else { break };
        let n = hull.facets[f as usize].n;
        if dot(n, t).abs() >= near {
            return d.max(angle(score(tree, n)));
        }
        hull.skip_nearest();
    }
    d
}

/// The sub-cells of open cell `c` (centre clearance `d_t`) that can hold a direction of
/// clearance `rho_l` or more, as a bit mask (bit `a * SUB + b`), and the tree positions of
/// every frame that can be nearest to a direction of one of them. Sub-cell `S` with centre
/// `u` and radius `r` is covered when `d(u) + r < rho_l`; `d(u)` is exact from the frames
/// within `d_t + 2 s + 2 r_max` of the cell's centre (`s` the cell radius), which hold every
/// frame within `d(u) + 2 r` of `u` (`d(u) <= d_t + s`, `u` within `s` of the centre).
pub(crate) fn open_subcells(
    tree: &Tree,
    cells: &Cells,
    c: usize,
    d_t: f64,
    rho_l: f64,
) -> Option<(u64, Vec<u32>)> {
    let side = cells.side;
    let (axis, i, j) = (c / (side * side), (c / side) % side, c % side);
    let fine = (side * SUB) as f64;
    let mut subs = [([0.0; 3], 0.0f64); SUB * SUB];
    for a in 0..SUB {
        for b in 0..SUB {
            let (x0, y0) = ((i * SUB + a) as f64 / fine, (j * SUB + b) as f64 / fine);
            let (x1, y1) = (x0 + 1.0 / fine, y0 + 1.0 / fine);
            let u = Cells::at(axis, 0.5 * (x0 + x1), 0.5 * (y0 + y1));
            let lowest = [(x0, y0), (x1, y0), (x0, y1), (x1, y1)]
                .iter()
                .map(|&(x, y)| dot(u, Cells::at(axis, x, y)))
                .fold(1.0f64, f64::min);
            subs[a * SUB + b] = (u, angle(lowest) + SLACK);
        }
    }
    let r_max = subs.iter().fold(0.0f64, |m, s| m.max(s.1));
    let mut near = Vec::new();
    let t = cells.centre(axis, i, j);
    gather(
        tree,
        t,
        d_t + 2.0 * cells.radius + 2.0 * r_max + SLACK,
        &mut near,
    );
    let mut mask = 0u64;
    let mut keep = vec![false; near.len()];
    for (k, &(u, r)) in subs.iter().enumerate() {
        let m = near
            .iter()
            .map(|&q| dot(u, at(tree, q as usize)).abs())
            .fold(0.0f64, f64::max);
        let reach = rho_l - r;
        if reach > 0.0 && m > reach.cos() {
            continue;
        }
        mask |= 1 << k;
        let c = cos_within(angle(m) + 2.0 * r + SLACK);
        for (q, kept) in near.iter().zip(keep.iter_mut()) {
            *kept |= dot(u, at(tree, *q as usize)).abs() >= c;
        }
    }
    if mask == 0 {
        return None;
    }
    let pos = near
        .into_iter()
        .zip(keep)
        .filter_map(|(q, k)| k.then_some(q))
        .collect();
    Some((mask, pos))
}
