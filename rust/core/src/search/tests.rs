use super::points::up_in_root;
use super::tree::Tree;
use super::*;
use crate::vec3::scale;
use crate::yaw::{Conventions, OnInvalid, Up};

/// SplitMix64: a tiny deterministic generator for test data.
pub(super) struct Rng(pub(super) u64);
impl Rng {
    pub(super) fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub(super) fn normal3(&mut self) -> [f64; 3] {
        loop {
            let v = [
                2.0 * self.next() - 1.0,
                2.0 * self.next() - 1.0,
                2.0 * self.next() - 1.0,
            ];
            let n = norm(v);
            if n > 0.1 && n < 1.0 {
                return scale(v, 1.0 / n);
            }
        }
    }
}

pub(super) fn random_points(seed: u64, n: usize, squash: f64) -> UpPoints {
    let mut rng = Rng(seed);
    let v: Vec<[f64; 3]> = (0..n)
        .map(|_| {
            let mut v = rng.normal3();
            v[1] = v[1].abs() * squash + (1.0 - squash);
            v
        })
        .collect();
    UpPoints::from_vectors(&v).unwrap()
}

/// max_t |r . p_t| by brute force.
fn score(p: &UpPoints, r: [f64; 3]) -> f64 {
    (0..p.len())
        .map(|t| dot(r, p.get(t)).abs())
        .fold(0.0, f64::max)
}

/// The exact optimum by enumerating every triple of {+-p_t} (tiny sets only).
fn brute_exact(p: &UpPoints) -> f64 {
    let mut s = Vec::new();
    for t in 0..p.len() {
        s.push(p.get(t));
        s.push(scale(p.get(t), -1.0));
    }
    let mut best = f64::INFINITY;
    for i in 0..s.len() {
        for j in i + 1..s.len() {
            for k in j + 1..s.len() {
                let d1 = [s[j][0] - s[i][0], s[j][1] - s[i][1], s[j][2] - s[i][2]];
                let d2 = [s[k][0] - s[i][0], s[k][1] - s[i][1], s[k][2] - s[i][2]];
                if let Some(nrm) = unit(cross(d1, d2)) {
                    best = best.min(score(p, nrm));
                }
            }
        }
    }
    best
}

#[test]
fn up_in_root_is_the_inverse_rotation_of_up() {
    let mut rng = Rng(1);
    for _ in 0..100 {
        let v = rng.normal3();
        let q = glam::DQuat::from_xyzw(v[0], v[1], v[2], rng.next() - 0.5).normalize();
        for (up, u) in [(Up::Y, glam::DVec3::Y), (Up::Z, glam::DVec3::Z)] {
            let want = q.conjugate().mul_vec3(u);
            let got = up_in_root(q, up);
            assert!((glam::DVec3::from_array(got) - want).length() < 1e-14);
        }
    }
}

#[test]
fn lattice_grid_tree_equals_scan() {
    for (seed, n, squash) in [(2, 1, 1.0), (3, 7, 1.0), (4, 1000, 1.0), (5, 5000, 0.3)] {
        let p = random_points(seed, n, squash);
        for samples in [1, 2, 3, 64, 257, 4096] {
            let a = grid(&p, samples, GridAccel::Tree).unwrap();
            let b = grid(&p, samples, GridAccel::Scan).unwrap();
            assert_eq!(a, b, "seed {seed} samples {samples}");
            // The plain definition: argmin over the whole lattice, ties to the lowest index.
            let pts = fibonacci_sphere(samples);
            let (mut bm, mut bi) = (f64::INFINITY, 0);
            for (i, r) in pts.iter().enumerate() {
                let m = score(&p, *r);
                if m < bm {
                    bm = m;
                    bi = i;
                }
            }
            assert_eq!(a.index, bi);
            assert_eq!(a.found.max_dot, bm);
        }
    }
}

#[test]
fn exact_matches_triples_and_beats_grid() {
    for seed in 0..40 {
        let n = 3 + (seed as usize % 9);
        let p = random_points(100 + seed, n, if seed % 2 == 0 { 1.0 } else { 0.2 });
        let e = exact(&p, [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]).unwrap();
        let want = brute_exact(&p);
        assert!(
            (e.found.max_dot - want).abs() < 1e-12,
            "seed {seed}: {} vs {want}",
            e.found.max_dot
        );
        let g = grid(&p, 2048, GridAccel::Tree).unwrap();
        assert!(e.found.clearance >= g.found.clearance - 1e-12);
    }
}

#[test]
fn exact_on_larger_sets_beats_fine_grid() {
    for (seed, n, squash) in [(7, 20_000, 1.0), (8, 50_000, 0.1), (9, 3000, 0.5)] {
        let p = random_points(seed, n, squash);
        let e = exact(&p, [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]).unwrap();
        assert_eq!(e.case, Case::General);
        let g = grid(&p, 65_536, GridAccel::Tree).unwrap();
        assert!(e.found.clearance >= g.found.clearance - 1e-12);
        assert!(e.found.clearance - g.found.clearance < 0.02);
        assert!((score(&p, e.found.direction) - e.found.max_dot).abs() < 1e-15);
    }
}

#[test]
fn degenerate_clips() {
    let prefer = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
    // One frame, and frames all equal or antipodal to the vertical.
    let one = UpPoints::from_vectors(&[[0.0, 1.0, 0.0]]).unwrap();
    let e = exact(&one, prefer).unwrap();
    assert_eq!(e.case, Case::Collinear);
    assert_eq!(e.found.direction, [1.0, 0.0, 0.0]);
    assert!((e.found.clearance - core::f64::consts::FRAC_PI_2).abs() < 1e-15);
    let anti = UpPoints::from_vectors(&[[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]).unwrap();
    let e = exact(&anti, prefer).unwrap();
    assert_eq!(e.case, Case::Collinear);
    assert_eq!(e.found.direction, [0.0, 0.0, 1.0]);
    // All on the great circle y = 0 (a clip that only rolls about root Y).
    let ring: Vec<[f64; 3]> = (0..50)
        .map(|i| {
            let a = i as f64 * 0.3;
            [a.cos(), 0.0, a.sin()]
        })
        .collect();
    let e = exact(&UpPoints::from_vectors(&ring).unwrap(), prefer).unwrap();
    assert_eq!(e.case, Case::GreatCircle);
    assert!((e.found.direction[1].abs() - 1.0).abs() < 1e-12);
    assert!((e.found.clearance - core::f64::consts::FRAC_PI_2).abs() < 1e-12);
    // Duplicated frames and exact symmetry (the octahedron): inradius 1/sqrt(3).
    let mut oct = Vec::new();
    for _ in 0..3 {
        oct.extend_from_slice(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
    }
    let e = exact(&UpPoints::from_vectors(&oct).unwrap(), prefer).unwrap();
    assert!((e.found.max_dot - 1.0 / 3f64.sqrt()).abs() < 1e-15);
}

#[test]
fn bad_input_is_an_error() {
    let conv = Conventions {
        up: Up::Y,
        scalar_first: false,
        on_invalid: OnInvalid::Raise,
    };
    let e = UpPoints::from_quat::<f64>(&[], conv).unwrap_err();
    assert!(e.to_string().contains("no frames"));
    let mut q = [0.0f32, 0.0, 0.0, 1.0].repeat(40_000);
    q[4 * 30_001 + 2] = f32::NAN;
    q[4 * 39_000..4 * 39_001].fill(0.0);
    let e = UpPoints::from_quat(&q, conv).unwrap_err();
    assert_eq!(e.to_string(), "quat[30001] is not finite (NaN or infinity)");
    assert!(grid(&random_points(1, 5, 1.0), 0, GridAccel::Tree).is_err());
}

#[test]
fn auto_policy() {
    // Frames that tip root X up to 60 degrees from horizontal around root Z.
    let v: Vec<[f64; 3]> = (0..100)
        .map(|i| {
            let a = (i as f64 / 99.0) * 1.0;
            [a.sin(), a.cos(), 0.0]
        })
        .collect();
    let p = UpPoints::from_vectors(&v).unwrap();
    let r = auto(&p, [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], 0.5).unwrap();
    assert_eq!(r.rule, Rule::Facing);
    let r = auto(&p, [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], 1.0).unwrap();
    assert_eq!(r.rule, Rule::Lateral);
    let r = auto(&p, [0.0, 1.0, 0.0], [1.0, 1.0, 0.0], 1.0).unwrap();
    assert_eq!(r.rule, Rule::Exact);
}

#[test]
#[ignore]
fn timing_exact() {
    for (n, squash) in [(100_000, 1.0), (1_000_000, 1.0), (1_000_000, 0.2)] {
        let p = random_points(11, n, squash);
        let t0 = std::time::Instant::now();
        let e = exact(&p, [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]).unwrap();
        eprintln!(
            "n {n} squash {squash}: {:?} clearance {} hull {}",
            t0.elapsed(),
            e.found.clearance,
            e.hull_vertices
        );
    }
}

#[test]
#[ignore]
fn timing_tree() {
    for n in [100_000usize, 1_000_000] {
        let p = random_points(12, n, 1.0);
        let t0 = std::time::Instant::now();
        let tree = Tree::build(&p).unwrap();
        let tb = t0.elapsed();
        let mut rng = Rng(5);
        let t0 = std::time::Instant::now();
        let mut leaves = 0;
        for _ in 0..1000 {
            tree.max_abs_dot(rng.normal3(), f64::INFINITY).unwrap();
            leaves += tree::LEAVES.with(|c| c.get());
        }
        eprintln!(
            "n {n}: build {tb:?}, 1000 queries {:?}, {} leaves/query",
            t0.elapsed(),
            leaves / 1000
        );
    }
}

#[test]
fn near_degenerate_clips_stay_near_optimal() {
    let prefer = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
    for spread in [1e-11, 1e-8, 1e-5, 1e-2] {
        let mut rng = Rng(42);
        let v: Vec<[f64; 3]> = (0..500)
            .map(|_| {
                let e = rng.normal3();
                [e[0] * spread, 1.0, e[2] * spread]
            })
            .collect();
        let p = UpPoints::from_vectors(&v).unwrap();
        let e = exact(&p, prefer).unwrap();
        let g = grid(&p, 4096, GridAccel::Tree).unwrap();
        // Within the documented 1e-9 of the optimum, so never below a grid answer by more.
        assert!(
            e.found.clearance >= g.found.clearance - 1e-9,
            "spread {spread}"
        );
        // No direction beats pi/2; the answer is within ~spread of it.
        assert!(e.found.clearance > core::f64::consts::FRAC_PI_2 - 2.0 * spread - 1e-9);
    }
}

/// A few distinct frames, each repeated with 1e-12 jitter: the hull grows sliver facets
/// between near-duplicate vertices whose planes are rounding noise. `exact` used to accept
/// such a facet when no frame could be inserted beyond it, returning clearance ~1e-12 where
/// the grid finds ~1 rad. Its answer must never lose to the grid's.
#[test]
fn near_duplicate_frames_do_not_fool_exact() {
    let mut rng = Rng(42);
    for case in 0..60 {
        let k = 2 + case % 4;
        let base: Vec<[f64; 3]> = (0..k).map(|_| rng.normal3()).collect();
        let v: Vec<[f64; 3]> = (0..300)
            .map(|i| {
                let b = base[i % k];
                let j = rng.normal3();
                [
                    b[0] + 1e-12 * j[0],
                    b[1] + 1e-12 * j[1],
                    b[2] + 1e-12 * j[2],
                ]
            })
            .collect();
        let p = UpPoints::from_vectors(&v).unwrap();
        let e = exact(&p, [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]).unwrap();
        let g = grid(&p, 2048, GridAccel::Tree).unwrap();
        assert!(
            e.found.clearance >= g.found.clearance - 1e-9,
            "case {case}: exact {} ({:?}) < grid {}",
            e.found.clearance,
            e.case,
            g.found.clearance
        );
    }
}

#[test]
fn grid_rejects_absurd_sample_counts() {
    let p = UpPoints::from_vectors(&[[0.0, 1.0, 0.0]]).unwrap();
    let e = grid(&p, MAX_SAMPLES + 1, GridAccel::Scan).unwrap_err();
    assert!(e.to_string().contains("at most"), "{e}");
    // Beyond the precomputed table the lattice points are computed on the fly: same answer.
    let n = (1 << 21) + 5;
    let g = grid(&p, n, GridAccel::Tree).unwrap();
    assert_eq!(g.found.direction, {
        let [x, y, z] = lattice_point(g.index, n);
        [x + 0.0, y + 0.0, z + 0.0]
    });
}

#[test]
fn search_clips_answers_each_clip_in_order_with_its_own_error() {
    let conv = Conventions {
        up: Up::Y,
        scalar_first: false,
        on_invalid: OnInvalid::Raise,
    };
    let good = [0.0f64, 0.0, 0.0, 1.0, 0.1, 0.2, 0.0, 0.9];
    let bad = [0.0f64; 4];
    let good32 = [0.0f32, 0.0, 0.0, 1.0];
    let clips = [Clip::F64(&good), Clip::F64(&bad), Clip::F32(&good32)];
    for method in [
        Method::Grid {
            samples: 64,
            accel: GridAccel::Scan,
        },
        Method::Exact,
        Method::Auto,
        Method::Report,
        Method::Score,
    ] {
        let job = Job {
            conv,
            method,
            facing: [1.0, 0.0, 0.0],
            lateral: [0.0, 0.0, 1.0],
            min_clearance: 0.5,
        };
        let res = search_clips(&clips, &job);
        assert_eq!(res.len(), 3);
        assert_eq!(res[0], search_clip(&clips[0], &job));
        assert_eq!(
            res[1]
                .as_ref()
                .map_err(ToString::to_string)
                .err()
                .as_deref(),
            Some("quat[0] has zero norm")
        );
        assert!(res[2].is_ok());
    }
}
