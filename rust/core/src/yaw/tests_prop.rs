//! Property test: the fused kernels on every path this host has (AVX2, portable blocks)
//! give bitwise what the per-frame formulas ([`Kernel::Scalar`]) give, over random shapes
//! (0 and 1 frame, sizes around the block of 32, the parallel chunks and the AVX2 runs;
//! 0 to 60 vectors a frame), buffers sub-sliced at offsets 0..7, both `up` conventions and
//! layouts, f32 and f64, signed zeros, and invalid rows (zero-norm, NaN and infinite
//! quaternions, tiny and huge ones that are valid, non-finite vectors) under both
//! invalid-row policies. The error (raise) names the first bad frame, checked against a
//! plain scan; NaN outputs (nan) sit exactly where the input was bad.
//!
//! `PROPTEST_CASES` sets the number of cases (default [`DEFAULT_CASES`], about 10 s in a
//! debug build here: the suite also runs under qemu-aarch64 in CI).

use proptest::prelude::*;

use super::tests::noise;
use super::tests_paths::{bits, fused_outcome, on_every_path};
use super::*;

/// Cases per run unless `PROPTEST_CASES` says otherwise.
const DEFAULT_CASES: u32 = 64;

/// One random input of the fused kernels.
#[derive(Clone, Debug)]
struct Case {
    frames: usize,
    k: usize,
    seed: u64,
    /// One value in `zeros` is a signed zero (0: none).
    zeros: usize,
    /// Rows made invalid (or tiny/huge): (frame, kind, component or vector).
    bad: Vec<(usize, u8, usize)>,
    z_up: bool,
    sf: bool,
    nan: bool,
    r: [f64; 3],
    /// Where the quaternions, vectors and outputs start in their buffers (elements).
    offsets: [usize; 3],
}

fn frames() -> impl Strategy<Value = usize> {
    prop_oneof![
        1 => Just(0usize),
        2 => Just(1usize),
        6 => 2usize..=70,
        2 => 120usize..=140,
        2 => 250usize..=290,
        1 => 480usize..=1100,
    ]
}

fn direction() -> impl Strategy<Value = [f64; 3]> {
    prop_oneof![
        // Axes (vertical ones included) and arbitrary directions.
        prop::sample::select(vec![
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, -1.0],
            [-1.0, 0.0, 0.0],
        ]),
        [-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64]
            .prop_filter("non-zero", |r| r.iter().any(|x| x.abs() > 1e-3)),
    ]
}

fn case() -> impl Strategy<Value = Case> {
    (frames(), 0usize..=60).prop_flat_map(|(frames, k)| {
        let bad = prop::collection::vec((0..frames.max(1), 0u8..8, 0..(3 * k).max(4)), 0..6);
        (
            any::<u64>(),
            prop_oneof![Just(0usize), 2usize..9],
            bad,
            any::<(bool, bool, bool)>(),
            direction(),
            [0usize..8, 0usize..8, 0usize..8],
        )
            .prop_map(
                move |(seed, zeros, bad, (z_up, sf, nan), r, offsets)| Case {
                    frames,
                    k,
                    seed,
                    zeros,
                    bad: if frames == 0 { Vec::new() } else { bad },
                    z_up,
                    sf,
                    nan,
                    r,
                    offsets,
                },
            )
    })
}

/// The case's quaternions and vectors (f64), bad rows applied.
fn inputs(c: &Case) -> (Vec<f64>, Vec<f64>) {
    let zero = |(i, x): (usize, f64)| match c.zeros {
        0 => x,
        n if i % n == 0 => 0.0,
        n if i % n == 1 => -0.0,
        _ => x,
    };
    let mut quat: Vec<f64> = noise(4 * c.frames, c.seed)
        .into_iter()
        .enumerate()
        .map(zero)
        .collect();
    let mut vecs: Vec<f64> = noise(3 * c.k * c.frames, c.seed ^ 0x5555)
        .into_iter()
        .enumerate()
        .map(zero)
        .collect();
    for &(f, kind, at) in &c.bad {
        let q = &mut quat[4 * f..4 * f + 4];
        match kind {
            0 => q.fill(0.0),
            1 => q[at % 4] = f64::NAN,
            2 => q[at % 4] = f64::INFINITY,
            3 => q[at % 4] = f64::NEG_INFINITY,
            // Valid: outside the block kernels' squared-norm range (in f64; in f32 the tiny
            // one is zero and the huge one infinite: invalid there).
            4 => q.iter_mut().for_each(|x| *x *= 1e-170),
            5 => q.iter_mut().for_each(|x| *x *= 1e170),
            _ if c.k > 0 => {
                let v = 3 * c.k * f + at % (3 * c.k);
                vecs[v] = if kind == 6 { f64::NAN } else { f64::INFINITY };
            }
            _ => {}
        }
    }
    (quat, vecs)
}

/// Whether a quaternion row is unusable (zero or not finite), by a plain test.
fn bad_quat(q: &[f64]) -> Option<&'static str> {
    if q.iter().any(|x| !x.is_finite()) {
        Some("is not finite (NaN or infinity)")
    } else if q.iter().all(|&x| x == 0.0) {
        Some("has zero norm")
    } else {
        None
    }
}

/// The error a raising call must give: the first frame whose quaternion or vectors are
/// bad, by a plain scan (and `canonicalize`'s own, which reads only quaternions).
fn expected_error(quat: &[f64], vecs: &[f64], k: usize) -> Option<String> {
    let frames = quat.len() / 4;
    let first_q = (0..frames).find_map(|f| Some((f, bad_quat(&quat[4 * f..4 * f + 4])?)));
    let fused = (0..frames).find_map(|f| {
        if let Some(p) = bad_quat(&quat[4 * f..4 * f + 4]) {
            return Some(format!("quat[{f}] {p}"));
        }
        let j = (0..k).find(|&j| {
            let v = &vecs[3 * (k * f + j)..3 * (k * f + j) + 3];
            v.iter().any(|x| !x.is_finite())
        })?;
        Some(format!(
            "vectors[{}] is not finite (NaN or infinity)",
            k * f + j
        ))
    })?;
    Some(match first_q {
        Some((f, p)) => format!("canonicalize: quat[{f}] {p}; fused: {fused}"),
        None => fused,
    })
}

/// A copy of `xs` that starts `off` elements into its buffer (the rest is junk).
fn shifted<T: Real>(xs: &[T], off: usize) -> Vec<T> {
    let mut buf = vec![T::from_f64(-7.25); off];
    buf.extend_from_slice(xs);
    buf
}

fn check<T: Real>(c: &Case) -> core::result::Result<(), TestCaseError> {
    let (q64, v64) = inputs(c);
    let quat: Vec<T> = q64.iter().map(|&x| T::from_f64(x)).collect();
    let vecs: Vec<T> = v64.iter().map(|&x| T::from_f64(x)).collect();
    // The values the kernels see (f32 rounds; tiny and huge rows become zero and infinity).
    let (q, v): (Vec<f64>, Vec<f64>) = (
        quat.iter().map(|x| x.to_f64()).collect(),
        vecs.iter().map(|x| x.to_f64()).collect(),
    );
    let up = if c.z_up { Up::Z } else { Up::Y };
    let conv = Conventions {
        on_invalid: if c.nan {
            OnInvalid::Nan
        } else {
            OnInvalid::Raise
        },
        ..Conventions::new(up, c.sf)
    };
    let d = Direction::new(c.r, up).map_err(|e| TestCaseError::reject(e.to_string()))?;
    let [qo, vo, oo] = c.offsets;
    let (qbuf, vbuf) = (shifted(&quat, qo), shifted(&vecs, vo));
    let (quat, vecs) = (&qbuf[qo..], &vbuf[vo..]);
    let got = on_every_path(&format!("{c:?}"), || {
        fused_outcome(quat, vecs, c.k, &d, conv, oo)
    });
    let (k, frames) = (c.k, c.frames);
    let want = if c.nan {
        None
    } else {
        expected_error(&q, &v, k)
    };
    match (got, want) {
        (Err(e), Some(w)) => prop_assert_eq!(e, w),
        (Ok(outs), None) => {
            // NaN exactly where the input was bad (with `raise`, nothing was).
            let [cq, tv, oq, ov] =
                <[Vec<T>; 4]>::try_from(outs).map_err(|_| TestCaseError::fail("four outputs"))?;
            prop_assert_eq!(bits(&cq), bits(&oq));
            prop_assert!(k == 0 || bits(&tv) == bits(&ov));
            for f in 0..frames {
                let qbad = bad_quat(&q[4 * f..4 * f + 4]).is_some();
                let row = &oq[4 * f..4 * f + 4];
                prop_assert!(
                    row.iter().all(|x| x.to_f64().is_nan() == qbad),
                    "frame {}",
                    f
                );
                for j in 0..k {
                    let at = 3 * (k * f + j);
                    let vbad = qbad || v[at..at + 3].iter().any(|x| !x.is_finite());
                    let out = &ov[at..at + 3];
                    prop_assert!(
                        out.iter().all(|x| x.to_f64().is_nan() == vbad),
                        "vector {}",
                        at / 3
                    );
                }
            }
        }
        (got, want) => prop_assert!(false, "got {:?}, expected error {:?}", got.err(), want),
    }
    Ok(())
}

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(DEFAULT_CASES)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), ..ProptestConfig::default() })]

    #[test]
    fn fused_kernels_equal_the_per_frame_formulas_on_every_path(c in case()) {
        check::<f64>(&c)?;
        check::<f32>(&c)?;
    }
}
