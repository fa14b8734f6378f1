use super::conventions::DirT;
use super::tests_paths::{each_path, fused_outcome, on_every_path};
use super::*;
use core::f64::consts::PI;

fn yaw_about_up(phi: f64, up: Up) -> [f64; 4] {
    let (s, c) = (phi / 2.0).sin_cos();
    match up {
        Up::Y => [0.0, s, 0.0, c],
        Up::Z => [0.0, 0.0, s, c],
    }
}

const Y: Conventions = Conventions {
    up: Up::Y,
    scalar_first: false,
    on_invalid: OnInvalid::Raise,
};

#[test]
fn pure_yaw_is_removed_exactly() {
    each_path(|| {
        let d = Direction::new([1.0, 0.0, 0.0], Up::Y).unwrap();
        for phi in [-3.0, -1.0, 0.0, 0.5, 2.9] {
            let q = yaw_about_up(phi, Up::Y);
            let mut t = [0.0];
            yaw_angle(&q, &d, Y, &mut t).unwrap();
            assert!((t[0] + phi).abs() < 1e-12, "phi {phi} theta {}", t[0]);
            let mut c = [0.0; 4];
            canonicalize(&q, &d, Y, &mut c).unwrap();
            assert!((c[3].abs() - 1.0).abs() < 1e-12, "{c:?}");
        }
    });
}

#[test]
fn singular_frame_gives_zero_not_nan() {
    // Rotation of +90 deg about Z takes root +X to world +Y (vertical).
    let s = (PI / 4.0).sin();
    let q = [0.0, 0.0, s, s];
    let d = Direction::new([1.0, 0.0, 0.0], Up::Y).unwrap();
    let (mut t, mut cl) = ([1.0], [1.0]);
    yaw_angle(&q, &d, Y, &mut t).unwrap();
    clearance(&q, &d, Y, &mut cl).unwrap();
    assert!(t[0].abs() < 1e-7 && cl[0].abs() < 1e-7, "{t:?} {cl:?}");
}

#[test]
fn bad_rows_are_reported_by_first_index() {
    let mut q = vec![0.0f32; 4 * 100_000];
    for r in q.chunks_exact_mut(4) {
        r[3] = 1.0;
    }
    q[4 * 70_000..4 * 70_001].fill(0.0);
    q[4 * 99_999] = f32::NAN;
    let d = Direction::new([0.0, 0.0, 1.0], Up::Y).unwrap();
    let mut out = vec![0.0f32; 100_000];
    let e = yaw_angle(&q, &d, Y, &mut out).unwrap_err();
    assert_eq!(e.to_string(), "quat[70000] has zero norm");
}

#[test]
fn tiny_and_huge_quaternions_are_normalised_not_rejected() {
    each_path(|| {
        let d = Direction::new([1.0, 0.0, 0.0], Up::Y).unwrap();
        let g = [0.1, 0.7, -0.2, 0.6];
        let mut want = [0.0; 4];
        canonicalize(&g, &d, Y, &mut want).unwrap();
        for scale in [1e-200, 1e-310, 1e200, 1e300] {
            let q = g.map(|c| c * scale);
            let mut got = [0.0; 4];
            canonicalize(&q, &d, Y, &mut got).unwrap();
            // Subnormal inputs carry fewer digits.
            let tol = if scale < 1e-300 { 1e-12 } else { 1e-14 };
            for i in 0..4 {
                assert!((got[i] - want[i]).abs() < tol, "scale {scale}: {got:?}");
            }
        }
        let q32 = [1e-30f32, 0.0, 0.0, 1e-30];
        let mut t = [0.0f32];
        yaw_angle(&q32, &d, Y, &mut t).unwrap();
        let mut t32 = [0.0f32; 4];
        yaw_quat(&[3e38f32, 0.0, 0.0, 3e38], &d, Y, &mut t32).unwrap();
        assert!(t32.iter().all(|v| v.is_finite()));
        let e = yaw_angle(&[0.0f32, -0.0, 0.0, 0.0], &d, Y, &mut t).unwrap_err();
        assert_eq!(e.to_string(), "quat[0] has zero norm");
        let e = yaw_angle(&[f32::INFINITY, 0.0, 0.0, 1.0], &d, Y, &mut t).unwrap_err();
        assert_eq!(e.to_string(), "quat[0] is not finite (NaN or infinity)");
    });
}

#[test]
fn large_finite_vectors_are_not_called_non_finite() {
    each_path(|| {
        let d = Direction::new([1.0, 0.0, 0.0], Up::Y).unwrap();
        let q = [0.0, 0.0, 0.0, 1.0];
        let v = [1e308, 1e308, 1e308];
        let mut o = [0.0; 3];
        to_invariant(&q, &v, 1, &d, Y, &mut o).unwrap();
        assert_eq!(o, v);
        let v = [1.0, f64::INFINITY, 0.0, 1.0, 2.0, 3.0];
        let mut o = [0.0; 6];
        let e = rotate(&q, &v, 2, false, OnInvalid::Raise, &mut o).unwrap_err();
        assert_eq!(e.to_string(), "vectors[0] is not finite (NaN or infinity)");
    });
}

#[test]
fn bad_lengths_are_errors_not_panics() {
    each_path(|| {
        let d = Direction::new([1.0, 0.0, 0.0], Up::Y).unwrap();
        let mut o = [0.0; 5];
        assert!(multiply(&[1.0; 5], &[1.0; 5], false, OnInvalid::Raise, &mut o).is_err());
        let mut o = [0.0; 3];
        assert!(rotate(
            &[0.0, 0.0, 0.0, 1.0],
            &[1.0; 3],
            usize::MAX / 2,
            false,
            OnInvalid::Raise,
            &mut o
        )
        .is_err());
        // No vectors at all, on a batch large enough to go parallel.
        let q: Vec<f64> = (0..4 * 40_000).map(|i| (i % 4) as f64 + 1.0).collect();
        let mut oq = vec![0.0; q.len()];
        canonicalize_with_vectors(&q, &[], 0, &d, Y, &mut oq, &mut []).unwrap();
        let mut want = vec![0.0; q.len()];
        canonicalize(&q, &d, Y, &mut want).unwrap();
        assert_eq!(oq, want);
    });
}

#[test]
fn zero_direction_is_an_error() {
    assert!(Direction::new([0.0; 3], Up::Y).is_err());
    assert!(Direction::new([f64::NAN, 0.0, 0.0], Up::Z).is_err());
}

#[test]
fn invariance_under_world_yaw() {
    each_path(|| {
        let d = Direction::new([0.3, -0.2, 0.9], Up::Z).unwrap();
        let conv = Conventions {
            up: Up::Z,
            scalar_first: true,
            on_invalid: OnInvalid::Raise,
        };
        let g = [0.8f64, 0.1, -0.4, 0.3]; // (w, x, y, z), not unit
        let v = [0.2, 0.5, -1.0];
        let mut c0 = [0.0; 4];
        let mut v0 = [0.0; 3];
        canonicalize_with_vectors(&g, &v, 1, &d, conv, &mut c0, &mut v0).unwrap();
        for phi in [0.7, -2.5, 3.1] {
            let ry = yaw_about_up(phi, Up::Z);
            let ryq = glam::DQuat::from_xyzw(ry[0], ry[1], ry[2], ry[3]);
            let gq = glam::DQuat::from_xyzw(g[1], g[2], g[3], g[0]).normalize();
            let p = ryq * gq;
            let g2 = [p.w, p.x, p.y, p.z];
            let v2 = ryq.mul_vec3(glam::DVec3::from_array(v)).to_array();
            let mut c1 = [0.0; 4];
            let mut v1 = [0.0; 3];
            canonicalize_with_vectors(&g2, &v2, 1, &d, conv, &mut c1, &mut v1).unwrap();
            let dot: f64 = c0.iter().zip(&c1).map(|(a, b)| a * b).sum();
            assert!((dot.abs() - 1.0).abs() < 1e-12);
            for i in 0..3 {
                assert!((v0[i] - v1[i]).abs() < 1e-12);
            }
        }
    });
}

/// Pseudo-random test data without extra dependencies.
pub(super) fn noise(n: usize, seed: u64) -> Vec<f64> {
    let mut state = seed | 1;
    (0..n)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        })
        .collect()
}

#[test]
fn block_kernels_match_the_per_frame_formulas() {
    // Odd sizes around the block (32) and group (8 vectors) boundaries, every convention.
    for (frames, k) in [(1, 1), (31, 8), (33, 7), (100, 24), (65, 9)] {
        let quat = noise(4 * frames, 7 + frames as u64);
        let vecs = noise(3 * k * frames, 11 + k as u64);
        for (up, sf, r) in [
            (Up::Y, false, [1.0, 0.0, 0.0]),
            (Up::Y, true, [0.2, 0.3, -0.9]),
            (Up::Z, false, [1.0, 0.0, 0.0]),
            (Up::Z, true, [0.0, -1.0, 0.1]),
        ] {
            let conv = Conventions {
                up,
                scalar_first: sf,
                on_invalid: OnInvalid::Raise,
            };
            let d = Direction::new(r, up).unwrap();
            let mut gy = vec![0.0; 4 * frames];
            yaw_quat(&quat, &d, conv, &mut gy).unwrap();
            let mut want_q = vec![0.0; 4 * frames];
            multiply(&gy, &quat, sf, OnInvalid::Raise, &mut want_q).unwrap();
            let mut want_v = vec![0.0; 3 * k * frames];
            rotate(&gy, &vecs, k, sf, OnInvalid::Raise, &mut want_v).unwrap();
            // Bitwise the same on every path; within 1e-14 of `g_y` applied by `multiply`
            // and `rotate` (another formula: g_y as a quaternion, normalised again).
            let what = format!("{frames} x {k}, {up:?}, sf {sf}");
            let got = on_every_path(&what, || fused_outcome(&quat, &vecs, k, &d, conv, 0));
            let [cq, tv, oq, ov] = <[Vec<f64>; 4]>::try_from(got.unwrap()).unwrap();
            assert_eq!(oq, cq);
            assert_eq!(ov, tv);
            for (a, b) in oq.iter().zip(&want_q).chain(ov.iter().zip(&want_v)) {
                assert!((a - b).abs() < 1e-14, "{a} vs {b} ({up:?}, sf {sf})");
            }
        }
    }
}

#[test]
fn fused_kernels_report_the_first_bad_frame() {
    let (frames, k) = (100, 5);
    let d = Direction::new([1.0, 0.0, 0.0], Up::Y).unwrap();
    let cases: [(Option<usize>, Option<usize>, &str); 4] = [
        (Some(40), None, "quat[40] has zero norm"),
        (
            None,
            Some(33),
            "vectors[167] is not finite (NaN or infinity)",
        ),
        (
            Some(35),
            Some(34),
            "vectors[172] is not finite (NaN or infinity)",
        ),
        (Some(34), Some(35), "quat[34] has zero norm"),
    ];
    for (bad_q, bad_v, msg) in cases {
        let mut quat = noise(4 * frames, 3);
        let mut vecs = noise(3 * k * frames, 5);
        if let Some(f) = bad_q {
            quat[4 * f..4 * f + 4].fill(0.0);
        }
        if let Some(f) = bad_v {
            vecs[3 * (k * f + 2) + 1] = f64::INFINITY;
        }
        // The same error on every path (to_invariant's too: `fused_outcome` checks it).
        let e = on_every_path(msg, || fused_outcome(&quat, &vecs, k, &d, Y, 0)).unwrap_err();
        assert!(e == msg || e.ends_with(&format!("; fused: {msg}")), "{e}");
    }
}

#[test]
fn streamed_outputs_equal_cached_ones() {
    each_path(|| {
        // 69 MB of f64 output takes the non-temporal path; the output slice is offset by one
        // element so the unaligned head and tail are exercised too.
        let (frames, k) = (120_000, 24);
        let quat = noise(4 * frames, 1);
        let vecs = noise(3 * k * frames, 2);
        let conv = Conventions {
            up: Up::Z,
            scalar_first: false,
            on_invalid: OnInvalid::Raise,
        };
        let d = Direction::new([1.0, 0.0, 0.0], Up::Z).unwrap();
        let mut big = vec![0.0; 3 * k * frames + 1];
        to_invariant(&quat, &vecs, k, &d, conv, &mut big[1..]).unwrap();
        let stride = 3 * k;
        for r0 in (0..frames).step_by(9_973) {
            let n = 40.min(frames - r0);
            let mut small = vec![0.0; stride * n];
            let (q, v) = (
                &quat[4 * r0..4 * (r0 + n)],
                &vecs[stride * r0..stride * (r0 + n)],
            );
            to_invariant(q, v, k, &d, conv, &mut small).unwrap();
            assert_eq!(&big[1 + stride * r0..1 + stride * (r0 + n)], &small[..]);
        }
        // The fused call streams its canonical quaternions too; `canonicalize` alone (small
        // output) does not: the same values.
        let mut oq = vec![0.0; 4 * frames + 1];
        canonicalize_with_vectors(&quat, &vecs, k, &d, conv, &mut oq[1..], &mut big[1..]).unwrap();
        let mut cq = vec![0.0; 4 * frames];
        canonicalize(&quat, &d, conv, &mut cq).unwrap();
        assert_eq!(&oq[1..], &cq[..]);
    });
}

#[test]
fn direction_a_hair_from_vertical_has_a_unit_heading() {
    // hx^2 + hy^2 is subnormal here: the heading must still be a unit vector to the last bit.
    for tiny in [6e-158, 1e-160, 1e-200, 5e-324] {
        let d = Direction::new([0.0, 1.0, tiny], Up::Y).expect("valid direction");
        let DirT { ax, ay, .. } = d.cast::<f64>();
        assert!(
            (ax * ax + ay * ay - 1.0).abs() <= 2.0 * f64::EPSILON,
            "{tiny}: {ax} {ay}"
        );
    }
}

#[test]
fn interleaved_runs_report_the_first_bad_frame_and_nan_only_bad_rows() {
    each_path(|| {
        // 1000 frames in one chunk: four runs of 8 blocks, visited block i of every run
        // together, so a later run's bad frame is met before an earlier run's later one.
        let (frames, k) = (1000, 5);
        let d = Direction::new([1.0, 0.0, 0.0], Up::Y).unwrap();
        let clean_q = noise(4 * frames, 13);
        let clean_v = noise(3 * k * frames, 17);
        let (mut want_q, mut want_v) = (vec![0.0; 4 * frames], vec![0.0; 3 * k * frames]);
        canonicalize_with_vectors(&clean_q, &clean_v, k, &d, Y, &mut want_q, &mut want_v).unwrap();
        // (bad quaternion frame, bad vector frame, message)
        let cases: [(Option<usize>, Option<usize>, &str); 4] = [
            (Some(240), Some(300), "quat[240] has zero norm"),
            (
                Some(700),
                Some(255),
                "vectors[1277] is not finite (NaN or infinity)",
            ),
            (
                Some(999),
                Some(998),
                "vectors[4992] is not finite (NaN or infinity)",
            ),
            (Some(5), Some(260), "quat[5] has zero norm"),
        ];
        for (bad_q, bad_v, msg) in cases {
            let (mut quat, mut vecs) = (clean_q.clone(), clean_v.clone());
            if let Some(f) = bad_q {
                quat[4 * f..4 * f + 4].fill(0.0);
            }
            if let Some(f) = bad_v {
                vecs[3 * (k * f + 2) + 1] = f64::NAN;
            }
            let (mut oq, mut ov) = (vec![0.0; 4 * frames], vec![0.0; 3 * k * frames]);
            let e = canonicalize_with_vectors(&quat, &vecs, k, &d, Y, &mut oq, &mut ov);
            assert_eq!(e.unwrap_err().to_string(), msg);
            let e = to_invariant(&quat, &vecs, k, &d, Y, &mut ov);
            assert_eq!(e.unwrap_err().to_string(), msg);
            // Under OnInvalid::Nan: NaN exactly where the input was bad, the clean values
            // elsewhere, bit for bit.
            let nan = Conventions {
                on_invalid: OnInvalid::Nan,
                ..Y
            };
            canonicalize_with_vectors(&quat, &vecs, k, &d, nan, &mut oq, &mut ov).unwrap();
            for f in 0..frames {
                let (q, wq) = (&oq[4 * f..4 * f + 4], &want_q[4 * f..4 * f + 4]);
                let (v, wv) = (
                    &ov[3 * k * f..3 * k * (f + 1)],
                    &want_v[3 * k * f..3 * k * (f + 1)],
                );
                if Some(f) == bad_q {
                    assert!(q.iter().chain(v).all(|x| x.is_nan()), "frame {f}");
                } else if Some(f) == bad_v {
                    assert_eq!(q, wq, "frame {f}");
                    assert!(v[6..9].iter().all(|x| x.is_nan()), "frame {f}");
                    assert_eq!(&v[..6], &wv[..6], "frame {f}");
                    assert_eq!(&v[9..], &wv[9..], "frame {f}");
                } else {
                    assert_eq!((q, v), (wq, wv), "frame {f}");
                }
            }
        }
    });
}

/// Every value of a streamed output (through the line stages, at every 8-byte alignment of
/// the output and both dtypes, with both outputs of the fused call) equals the value of the
/// same frames computed in pieces too small to stream.
#[test]
fn streamed_outputs_equal_cached_ones_everywhere() {
    each_path(|| {
        fn check<T: Real>(frames: usize, shifts: &[usize]) {
            let k = 24;
            let stride = 3 * k;
            let quat: Vec<T> = noise(4 * frames, 7).into_iter().map(T::from_f64).collect();
            let vecs: Vec<T> = noise(stride * frames, 8)
                .into_iter()
                .map(T::from_f64)
                .collect();
            let conv = Conventions {
                up: Up::Y,
                scalar_first: true,
                on_invalid: OnInvalid::Raise,
            };
            let d = Direction::new([0.3, 0.1, 0.9], Up::Y).unwrap();
            let (mut wq, mut wv) = (vec![T::ZERO; 4 * frames], vec![T::ZERO; stride * frames]);
            for r0 in (0..frames).step_by(5_000) {
                let r1 = frames.min(r0 + 5_000);
                canonicalize_with_vectors(
                    &quat[4 * r0..4 * r1],
                    &vecs[stride * r0..stride * r1],
                    k,
                    &d,
                    conv,
                    &mut wq[4 * r0..4 * r1],
                    &mut wv[stride * r0..stride * r1],
                )
                .unwrap();
            }
            for &shift in shifts {
                let mut oq = vec![T::ZERO; 4 * frames + shift];
                let mut ov = vec![T::ZERO; stride * frames + shift];
                let (oq, ov) = (&mut oq[shift..], &mut ov[shift..]);
                canonicalize_with_vectors(&quat, &vecs, k, &d, conv, oq, ov).unwrap();
                assert!(oq == &wq[..], "quaternions, shift {shift}");
                assert!(ov == &wv[..], "vectors, shift {shift}");
                ov.fill(T::ZERO);
                to_invariant(&quat, &vecs, k, &d, conv, ov).unwrap();
                assert!(ov == &wv[..], "to_invariant, shift {shift}");
            }
        }
        // Outputs of 69 MB: over the streaming threshold.
        check::<f64>(120_000, &[0, 1, 2, 3, 7]);
        check::<f32>(240_000, &[0, 1, 2, 3, 5, 15]);
    });
}
