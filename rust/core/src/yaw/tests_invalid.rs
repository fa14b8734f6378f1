//! `OnInvalid::Nan`: bad rows become NaN rows, every other row is bitwise what a batch of
//! only the good rows gives, on batches large enough to run in parallel.

use super::tests_paths::each_path;
use super::*;

const FRAMES: usize = 40_000;
const K: usize = 3;

fn conv(up: Up, sf: bool, on_invalid: OnInvalid) -> Conventions {
    Conventions {
        up,
        scalar_first: sf,
        on_invalid,
    }
}

/// Quaternions and vectors with bad rows spread over many blocks; the bad frames, and the
/// bad vectors (flat vector index), of each kind.
fn inputs() -> (Vec<f64>, Vec<f64>, Vec<usize>, Vec<usize>) {
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut quat: Vec<f64> = (0..4 * FRAMES).map(|_| next()).collect();
    let mut vecs: Vec<f64> = (0..3 * K * FRAMES).map(|_| next()).collect();
    let bad_q: Vec<usize> = (0..FRAMES).step_by(997).collect();
    for (i, &f) in bad_q.iter().enumerate() {
        let row = &mut quat[4 * f..4 * f + 4];
        match i % 3 {
            0 => row.fill(0.0),
            1 => row[2] = f64::NAN,
            _ => row[0] = f64::NEG_INFINITY,
        }
    }
    // Tiny (but usable) quaternions in some blocks: the careful path must still be exact.
    for f in (13..FRAMES).step_by(4001) {
        for x in &mut quat[4 * f..4 * f + 4] {
            *x *= 1e-200;
        }
    }
    let bad_v: Vec<usize> = (5..K * FRAMES).step_by(1511).collect();
    for &j in &bad_v {
        vecs[3 * j + j % 3] = if j % 2 == 0 { f64::NAN } else { f64::INFINITY };
    }
    (quat, vecs, bad_q, bad_v)
}

/// Replaces bad quaternion rows and bad vectors by good ones (so `raise` accepts them).
fn repaired(quat: &[f64], vecs: &[f64], bad_q: &[usize], bad_v: &[usize]) -> (Vec<f64>, Vec<f64>) {
    let (mut q, mut v) = (quat.to_vec(), vecs.to_vec());
    for &f in bad_q {
        q[4 * f..4 * f + 4].copy_from_slice(&[0.0, 0.0, 0.0, 1.0]);
    }
    for &j in bad_v {
        v[3 * j..3 * j + 3].copy_from_slice(&[1.0, 2.0, 3.0]);
    }
    (q, v)
}

fn same_or_nan(got: &[f64], want: &[f64], stride: usize, nan_rows: &[usize]) {
    for (r, (g, w)) in got
        .chunks_exact(stride)
        .zip(want.chunks_exact(stride))
        .enumerate()
    {
        if nan_rows.contains(&r) {
            assert!(g.iter().all(|x| x.is_nan()), "row {r} should be NaN: {g:?}");
        } else {
            assert_eq!(g, w, "row {r}");
        }
    }
}

#[test]
fn nan_policy_on_quaternion_row_kernels() {
    each_path(|| {
        let (quat, _, bad_q, _) = inputs();
        let (good, _) = repaired(&quat, &[], &bad_q, &[]);
        for (up, sf) in [(Up::Y, false), (Up::Z, true)] {
            let d = Direction::new([0.3, 0.2, 0.9], up).unwrap();
            let (nan, raise) = (conv(up, sf, OnInvalid::Nan), conv(up, sf, OnInvalid::Raise));
            type Kernel = fn(&[f64], &Direction, Conventions, &mut [f64]) -> Result<()>;
            let kernels: [(Kernel, usize); 4] = [
                (yaw_angle, 1),
                (yaw_quat, 4),
                (clearance, 1),
                (canonicalize, 4),
            ];
            for (f, stride) in kernels {
                let mut got = vec![0.0; stride * FRAMES];
                let mut want = got.clone();
                assert!(f(&quat, &d, raise, &mut got).is_err());
                f(&quat, &d, nan, &mut got).unwrap();
                f(&good, &d, raise, &mut want).unwrap();
                same_or_nan(&got, &want, stride, &bad_q);
            }
            let mut got = vec![0.0; 4 * FRAMES];
            let mut want = got.clone();
            multiply(&good, &quat, sf, OnInvalid::Nan, &mut got).unwrap();
            multiply(&good, &good, sf, OnInvalid::Raise, &mut want).unwrap();
            same_or_nan(&got, &want, 4, &bad_q);
        }
    });
}

#[test]
fn nan_policy_on_vector_kernels() {
    each_path(|| {
        let (quat, vecs, bad_q, bad_v) = inputs();
        let (gq, gv) = repaired(&quat, &vecs, &bad_q, &bad_v);
        // Output vectors that must be NaN: all of a bad frame's, and each bad vector.
        let mut nan_vecs: Vec<usize> = bad_q.iter().flat_map(|&f| K * f..K * f + K).collect();
        nan_vecs.extend(&bad_v);
        let n = 3 * K * FRAMES;
        for (up, sf) in [(Up::Y, true), (Up::Z, false)] {
            let d = Direction::new([0.9, -0.1, 0.2], up).unwrap();
            let (nan, raise) = (conv(up, sf, OnInvalid::Nan), conv(up, sf, OnInvalid::Raise));
            let (mut got, mut want) = (vec![0.0; n], vec![0.0; n]);
            to_invariant(&quat, &vecs, K, &d, nan, &mut got).unwrap();
            to_invariant(&gq, &gv, K, &d, raise, &mut want).unwrap();
            same_or_nan(&got, &want, 3, &nan_vecs);
            rotate(&quat, &vecs, K, sf, OnInvalid::Nan, &mut got).unwrap();
            rotate(&gq, &gv, K, sf, OnInvalid::Raise, &mut want).unwrap();
            same_or_nan(&got, &want, 3, &nan_vecs);
            let (mut gotq, mut wantq) = (vec![0.0; 4 * FRAMES], vec![0.0; 4 * FRAMES]);
            canonicalize_with_vectors(&quat, &vecs, K, &d, nan, &mut gotq, &mut got).unwrap();
            canonicalize_with_vectors(&gq, &gv, K, &d, raise, &mut wantq, &mut want).unwrap();
            same_or_nan(&got, &want, 3, &nan_vecs);
            // A bad vector leaves its frame's quaternion alone.
            same_or_nan(&gotq, &wantq, 4, &bad_q);
            let e = canonicalize_with_vectors(&quat, &vecs, K, &d, raise, &mut gotq, &mut got);
            assert!(e.is_err());
        }
    });
}
