//! The covering filter of the exact search (`cover`, `cells`, `local`) against the certified
//! refinement, on spread-out and awkward clips.

use super::cells::Cells;
use super::cover::spread;
use super::exact::{exact_with, SPREAD_MIN};
use super::tests::{random_points, Rng};
use super::tree::Tree;
use super::*;
use crate::vec3::scale;

const PREFER: [[f64; 3]; 2] = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];

/// The refinement alone, and the filter tried first whatever the clip.
fn both(p: &UpPoints) -> (Exact, Exact) {
    let want = exact_with(p, PREFER, usize::MAX).unwrap();
    let got = exact_with(p, PREFER, 0).unwrap();
    (want, got)
}

fn assert_agree(p: &UpPoints, what: &str) {
    let (want, got) = both(p);
    assert_eq!(want.case, got.case, "{what}");
    assert!(
        (want.found.clearance - got.found.clearance).abs() < 1e-12,
        "{what}: filter {} vs refinement {}",
        got.found.clearance,
        want.found.clearance
    );
    assert_eq!(got.found.max_dot, {
        let r = got.found.direction;
        (0..p.len())
            .map(|t| dot(r, p.get(t)).abs())
            .fold(0.0, f64::max)
    });
}

#[test]
fn filter_certifies_uniform_clips_and_agrees_with_refinement() {
    for seed in 0..12u64 {
        let n = [2_000, 5_000, 20_000][seed as usize % 3];
        let p = random_points(500 + seed, n, 1.0);
        let tree = Tree::build(&p).unwrap();
        let (hull, f) = spread(&tree, &p).unwrap().expect("the filter certifies");
        let (want, got) = both(&p);
        assert!((hull.facets[f as usize].h - want.found.max_dot).abs() < 1e-12);
        assert!((got.found.clearance - want.found.clearance).abs() < 1e-12);
        // The point of the filter: a hull on a handful of frames.
        assert!(
            got.hull_vertices * 10 < want.hull_vertices,
            "seed {seed}: {} vs {}",
            got.hull_vertices,
            want.hull_vertices
        );
    }
}

#[test]
fn filter_agrees_on_awkward_clips() {
    let mut rng = Rng(77);
    let uniform =
        |rng: &mut Rng, n: usize| -> Vec<[f64; 3]> { (0..n).map(|_| rng.normal3()).collect() };
    let jitter = |rng: &mut Rng, v: [f64; 3], s: f64| {
        let e = rng.normal3();
        [v[0] + s * e[0], v[1] + s * e[1], v[2] + s * e[2]]
    };
    let mut clips: Vec<(&str, Vec<[f64; 3]>)> = Vec::new();
    // Every frame three times, exactly and with 1e-12 jitter.
    let base = uniform(&mut rng, 3000);
    clips.push(("duplicates", base.iter().flat_map(|v| [*v; 3]).collect()));
    let jittered = base
        .iter()
        .flat_map(|v| [*v, jitter(&mut rng, *v, 1e-12)])
        .collect();
    clips.push(("near duplicates", jittered));
    // Antipodal copies (the same lines).
    clips.push((
        "antipodes",
        base.iter().flat_map(|v| [*v, scale(*v, -1.0)]).collect(),
    ));
    // A quasi-uniform lattice: regular, with many co-circular frames.
    clips.push(("lattice", fibonacci_sphere(6000)));
    // Tight clusters alone, and over a uniform background.
    let centres = uniform(&mut rng, 6);
    let clusters: Vec<[f64; 3]> = (0..6000)
        .map(|i| jitter(&mut rng, centres[i % 6], 1e-3))
        .collect();
    clips.push(("clusters", clusters.clone()));
    let mut mixed = clusters;
    mixed.extend(uniform(&mut rng, 4000));
    clips.push(("clusters and background", mixed));
    // One hemisphere of directions densely, the rest sparsely.
    let lopsided = (0..8000)
        .map(|i| {
            let v = rng.normal3();
            if i % 10 == 0 || v[0] > 0.0 {
                v
            } else {
                [-v[0], v[1], v[2]]
            }
        })
        .map(|v| {
            if v[1] < 0.0 && v[0] < 0.0 {
                scale(v, -1.0)
            } else {
                v
            }
        })
        .collect();
    clips.push(("lopsided", lopsided));
    // Near a great circle, with a little spread off it.
    let ring = (0..5000)
        .map(|i| {
            let a = i as f64 * 0.001_3;
            [a.cos(), 1e-4 * rng.next(), a.sin()]
        })
        .collect();
    clips.push(("ring", ring));
    for k in 1..=3 {
        clips.push(("few frames", uniform(&mut rng, k)));
    }
    for (what, v) in clips {
        assert_agree(&UpPoints::from_vectors(&v).unwrap(), what);
    }
}

#[test]
fn tree_within_reports_every_frame_in_range() {
    let p = random_points(3, 5000, 0.7);
    let tree = Tree::build(&p).unwrap();
    let mut rng = Rng(4);
    for _ in 0..50 {
        let r = rng.normal3();
        let c = rng.next();
        let mut got = Vec::new();
        tree.within(r, c, |i| got.push(tree.frame[i]));
        got.sort_unstable();
        for t in 0..p.len() {
            let d = dot(r, p.get(t)).abs();
            let hit = got.binary_search(&(t as u32)).is_ok();
            assert!(hit || d < c, "frame {t} at {d} >= {c} missed");
            assert!(!hit || d >= c - 1e-9);
        }
    }
}

#[test]
fn every_direction_is_within_its_cells_radius() {
    let p = random_points(5, 100, 1.0);
    let mut rng = Rng(6);
    for side in [1, 2, 7, 64, 301] {
        let cells = Cells::build(&p.x, &p.y, &p.z, side);
        assert_eq!(cells.pts.len(), 100);
        for _ in 0..2000 {
            let v = rng.normal3();
            let c = cells.cell(v);
            assert_eq!(c, cells.cell(scale(v, -1.0)));
            let s2 = side * side;
            let t = cells.centre(c / s2, (c / side) % side, c % side);
            assert!(dot(t, v).abs() >= cells.radius.cos(), "side {side}");
            let (c4, sub) = cells.sub(v, 4);
            assert_eq!(c4, c);
            assert!(sub < 16);
        }
    }
}

#[test]
#[ignore]
fn timing_spread() {
    let n = std::env::var("SPREAD_N")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1_000_000);
    let p = random_points(11, n, 1.0);
    for (what, min) in [
        ("filter", 0),
        ("refinement", usize::MAX),
        ("default", SPREAD_MIN),
    ] {
        for _ in 0..3 {
            let t0 = std::time::Instant::now();
            let e = exact_with(&p, PREFER, min).unwrap();
            let c = e.found.clearance;
            eprintln!(
                "n {n} {what}: {:?} clearance {c} hull {}",
                t0.elapsed(),
                e.hull_vertices
            );
        }
    }
}

/// Many more clips than the unit tests, in release: `cargo test --release -p dirinv-core
/// --lib stress_filter -- --ignored --nocapture`.
#[test]
#[ignore]
fn stress_filter() {
    let mut used = 0;
    for seed in 0..60u64 {
        let n = [8_000, 30_000, 100_000, 250_000][seed as usize % 4];
        let squash = [1.0, 1.0, 0.7, 0.4][(seed as usize / 4) % 4];
        let p = random_points(9000 + seed, n, squash);
        let (want, got) = both(&p);
        assert!(
            (want.found.clearance - got.found.clearance).abs() < 1e-12,
            "seed {seed} n {n} squash {squash}: {} vs {}",
            got.found.clearance,
            want.found.clearance
        );
        used += usize::from(got.hull_vertices < want.hull_vertices);
    }
    eprintln!("the filter answered {used} of 60 clips");
}
