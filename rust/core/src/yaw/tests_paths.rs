//! Every path of the fused kernel ([`Kernel`]) available on this host gives bitwise the
//! same results: the helpers that run a call on each path and compare the bits, the switch
//! itself, and the cases where the block kernels leave their fast loop (signed zeros,
//! tiny and huge quaternions, streamed outputs).

use super::kernel::on_kernel;
use super::tests::noise;
use super::*;
use crate::real::Lanes;

/// The bits of every value of `xs` (f32 bits widened, so NaN payloads are kept).
pub(super) fn bits<T: Real>(xs: &[T]) -> Vec<u64> {
    match T::lanes(xs) {
        Lanes::F32(v) => v.iter().map(|x| u64::from(x.to_bits())).collect(),
        Lanes::F64(v) => v.iter().map(|x| x.to_bits()).collect(),
    }
}

/// What one fused call gave: its output buffers, or its error message (outputs are then
/// unspecified, so they are not compared).
pub(super) type Outcome<T> = core::result::Result<Vec<Vec<T>>, String>;

/// Runs `f` once on every path of the fused kernel this host has, each forced for this
/// thread's calls (a failure's output names the path it ran on).
pub(super) fn each_path(f: impl Fn()) {
    for path in available_kernels() {
        eprintln!("on the {path:?} path");
        on_kernel(path, &f);
    }
}

/// Runs `f` on every path of the fused kernel this host has ([`available_kernels`]: the
/// AVX2 one where the CPU has it, the portable one and the per-frame formulas), asserts
/// that each gives bitwise the outcome of the first, and returns that outcome. `what` names
/// the case in a failure.
pub(super) fn on_every_path<T: Real>(what: &str, f: impl Fn() -> Outcome<T>) -> Outcome<T> {
    let paths = available_kernels();
    let first = on_kernel(paths[0], &f);
    for &path in &paths[1..] {
        let got = on_kernel(path, &f);
        match (&first, &got) {
            (Ok(a), Ok(b)) => {
                assert_eq!(a.len(), b.len(), "{what}");
                for (i, (a, b)) in a.iter().zip(b).enumerate() {
                    let (a, b) = (bits(a), bits(b));
                    let at = a.iter().zip(&b).position(|(x, y)| x != y);
                    assert!(
                        a == b && at.is_none(),
                        "{what}: output {i} differs between {:?} and {path:?} at value {at:?}",
                        paths[0]
                    );
                }
            }
            (a, b) => assert_eq!(
                a.as_ref().err(),
                b.as_ref().err(),
                "{what}: {:?} vs {path:?}",
                paths[0]
            ),
        }
    }
    first
}

/// The three fused operations on one input, as one outcome: `canonicalize`,
/// `to_invariant` and both outputs of `canonicalize_with_vectors`, each output `off`
/// elements into its buffer (the first error, if any of them fails; they must then fail
/// alike). With no vectors, `to_invariant` checks nothing and is left out.
pub(super) fn fused_outcome<T: Real>(
    quat: &[T],
    vecs: &[T],
    k: usize,
    d: &Direction,
    conv: Conventions,
    off: usize,
) -> Outcome<T> {
    let frames = quat.len() / 4;
    let buf = |n: usize| vec![T::from_f64(-7.25); n + off];
    let (mut cq, mut tv, mut oq, mut ov) = (
        buf(4 * frames),
        buf(3 * k * frames),
        buf(4 * frames),
        buf(3 * k * frames),
    );
    let e1 = canonicalize(quat, d, conv, &mut cq[off..]).err();
    let e2 = (k > 0)
        .then(|| to_invariant(quat, vecs, k, d, conv, &mut tv[off..]).err())
        .flatten();
    let e3 =
        canonicalize_with_vectors(quat, vecs, k, d, conv, &mut oq[off..], &mut ov[off..]).err();
    match (e1, e2, e3) {
        (None, None, None) => Ok([cq, tv, oq, ov].map(|mut b| b.split_off(off)).to_vec()),
        (e1, e2, e3) => {
            let e3 = e3.map(|e| e.to_string()).unwrap_or_default();
            if k > 0 {
                assert_eq!(
                    e2.map(|e| e.to_string()),
                    Some(e3.clone()),
                    "to_invariant vs fused"
                );
            }
            // `canonicalize` reads no vectors: its error can name an earlier frame.
            Err(match e1 {
                Some(e1) => format!("canonicalize: {e1}; fused: {e3}"),
                None => e3,
            })
        }
    }
}

#[test]
fn every_host_has_the_portable_and_scalar_paths() {
    let paths = available_kernels();
    assert!(paths.contains(&Kernel::Portable) && paths.contains(&Kernel::Scalar));
    assert!(!paths.contains(&Kernel::Auto));
    let avx2 = cfg!(target_arch = "x86_64") && {
        #[cfg(target_arch = "x86_64")]
        let has = std::arch::is_x86_feature_detected!("avx2");
        #[cfg(not(target_arch = "x86_64"))]
        let has = false;
        has
    };
    assert_eq!(paths.contains(&Kernel::Avx2), avx2);
    assert_eq!(Kernel::Auto.resolve() == Kernel::Avx2, avx2);
    assert_eq!(Kernel::Scalar.resolve(), Kernel::Scalar);
}

#[test]
fn kernels_are_named_and_parsed() {
    for k in [Kernel::Auto, Kernel::Avx2, Kernel::Portable, Kernel::Scalar] {
        assert_eq!(Kernel::from_name(k.name()), Ok(k));
    }
    let e = Kernel::from_name("AVX2").unwrap_err().to_string();
    assert!(
        e.contains("unknown kernel \"AVX2\"") && e.contains("\"portable\""),
        "{e}"
    );
    assert!(Kernel::from_name("").is_err());
}

/// The one test that sets the global choice (the others force a path on their own thread
/// only): it is read by the dispatch, returns the previous choice, and refuses a path the
/// CPU lacks, leaving the choice as it was.
#[test]
fn the_global_choice_is_set_read_and_checked() {
    let before = kernel();
    assert_eq!(set_kernel(Kernel::Scalar), Ok(before));
    assert_eq!(
        (kernel(), active_kernel()),
        (Kernel::Scalar, Kernel::Scalar)
    );
    assert_eq!(set_kernel(Kernel::Portable), Ok(Kernel::Scalar));
    assert_eq!(active_kernel(), Kernel::Portable);
    if Kernel::Avx2.is_available() {
        assert_eq!(set_kernel(Kernel::Avx2), Ok(Kernel::Portable));
        assert_eq!(active_kernel(), Kernel::Avx2);
        set_kernel(Kernel::Portable).unwrap();
    } else {
        let e = set_kernel(Kernel::Avx2).unwrap_err().to_string();
        assert!(e.contains("\"avx2\" kernel cannot run on this CPU"), "{e}");
        assert_eq!(
            kernel(),
            Kernel::Portable,
            "a refused choice changes nothing"
        );
    }
    assert_eq!(set_kernel(Kernel::Auto), Ok(Kernel::Portable));
    assert_eq!(active_kernel(), Kernel::Auto.resolve());
    // A thread's forced path wins over the global choice, and is undone after.
    on_kernel(Kernel::Scalar, || {
        assert_eq!(active_kernel(), Kernel::Scalar)
    });
    assert_eq!(active_kernel(), Kernel::Auto.resolve());
    set_kernel(before).unwrap();
}

/// Quaternions and vectors in which a quarter of the values are signed zeros (so products
/// and sums of zeros, whose sign glam's quaternion product would get otherwise, are
/// everywhere) and some rows are exact rotations about an axis.
fn zeros_inputs(frames: usize, k: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let zero = |(i, x): (usize, f64)| match (i * 7 + seed as usize) % 8 {
        0 => 0.0,
        1 => -0.0,
        _ => x,
    };
    let mut quat: Vec<f64> = noise(4 * frames, seed)
        .into_iter()
        .enumerate()
        .map(zero)
        .collect();
    for (f, q) in quat.chunks_exact_mut(4).enumerate() {
        if f % 5 == 0 {
            q.copy_from_slice(&[0.0, -0.0, 0.0, 1.0]);
        }
        if q.iter().all(|&x| x == 0.0) {
            q[3] = -1.0;
        }
    }
    let vecs = noise(3 * k * frames, seed + 1)
        .into_iter()
        .enumerate()
        .map(zero)
        .collect();
    (quat, vecs)
}

#[test]
fn signed_zeros_are_the_same_on_every_path() {
    let (frames, k) = (97, 9);
    let (quat, vecs) = zeros_inputs(frames, k, 3);
    let mut negative_zeros = 0;
    for up in [Up::Y, Up::Z] {
        for sf in [false, true] {
            for r in [
                [1.0, 0.0, 0.0],
                [0.0, 0.0, -1.0],
                [0.0, 1.0, 0.0],
                [0.3, -0.2, 0.9],
            ] {
                let conv = Conventions::new(up, sf);
                let d = Direction::new(r, up).unwrap();
                let what = format!("{up:?} sf {sf} r {r:?}");
                let got = on_every_path(&what, || fused_outcome(&quat, &vecs, k, &d, conv, 0));
                let f32q: Vec<f32> = quat.iter().map(|&x| x as f32).collect();
                let f32v: Vec<f32> = vecs.iter().map(|&x| x as f32).collect();
                on_every_path(&what, || fused_outcome(&f32q, &f32v, k, &d, conv, 0)).unwrap();
                let outs = got.unwrap();
                negative_zeros += outs
                    .iter()
                    .flatten()
                    .filter(|x| **x == 0.0 && x.is_sign_negative())
                    .count();
            }
        }
    }
    // Negative zeros do come out (the case is not vacuous).
    assert!(negative_zeros > 100, "{negative_zeros}");
}

#[test]
fn tiny_huge_and_nan_rows_are_the_same_on_every_path() {
    // Blocks that leave the fast loop (squared norms out of range, bad rows under
    // OnInvalid::Nan) next to blocks that do not, over several parallel chunks.
    let (frames, k) = (20_000, 3);
    let mut quat = noise(4 * frames, 21);
    let mut vecs = noise(3 * k * frames, 22);
    for f in (7..frames).step_by(613) {
        let scale = [1e-160, 1e160, 1e-310, 0.0, f64::NAN, f64::INFINITY][f % 6];
        for x in &mut quat[4 * f..4 * f + 4] {
            *x *= scale;
        }
    }
    for j in (11..k * frames).step_by(1733) {
        vecs[3 * j + j % 3] = [f64::NAN, f64::NEG_INFINITY][j % 2];
    }
    for up in [Up::Y, Up::Z] {
        for on_invalid in [OnInvalid::Raise, OnInvalid::Nan] {
            let conv = Conventions {
                on_invalid,
                ..Conventions::new(up, true)
            };
            let d = Direction::new([0.2, 0.9, -0.3], up).unwrap();
            let what = format!("{up:?} {on_invalid:?}");
            let got = on_every_path(&what, || fused_outcome(&quat, &vecs, k, &d, conv, 0));
            assert_eq!(got.is_ok(), on_invalid == OnInvalid::Nan, "{what}");
        }
    }
}

/// Outputs of 64 MiB and more take the streamed stores (AVX2: line stages; portable f64:
/// `stream_copy`); the per-frame path writes plainly: bitwise the same, at several
/// alignments of the outputs, under both invalid-row policies (bad rows included).
#[test]
fn streamed_outputs_are_the_same_on_every_path() {
    fn check<T: Real>(frames: usize, shifts: &[usize]) {
        let k = 24;
        let stride = 3 * k;
        assert!(stride * frames * core::mem::size_of::<T>() >= super::stream::STREAM_BYTES);
        let quat: Vec<T> = noise(4 * frames, 31).into_iter().map(T::from_f64).collect();
        let mut vecs: Vec<T> = noise(stride * frames, 32)
            .into_iter()
            .map(T::from_f64)
            .collect();
        // Under OnInvalid::Nan, some bad vectors (their blocks redone frame by frame).
        for f in (100..frames).step_by(50_111) {
            vecs[stride * f + 4] = T::from_f64(f64::NAN);
        }
        let d = Direction::new([0.3, 0.1, 0.9], Up::Z).unwrap();
        let conv = Conventions {
            on_invalid: OnInvalid::Nan,
            ..Conventions::new(Up::Z, false)
        };
        for &shift in shifts {
            let what = format!("{} bytes, shift {shift}", core::mem::size_of::<T>());
            on_every_path(&what, || {
                let mut oq = vec![T::ZERO; 4 * frames + shift];
                let mut ov = vec![T::ZERO; stride * frames + shift];
                let (q, v) = (&mut oq[shift..], &mut ov[shift..]);
                canonicalize_with_vectors(&quat, &vecs, k, &d, conv, q, v).unwrap();
                let mut tv = vec![T::ZERO; stride * frames + shift];
                to_invariant(&quat, &vecs, k, &d, conv, &mut tv[shift..]).unwrap();
                Ok(vec![
                    oq.split_off(shift),
                    ov.split_off(shift),
                    tv.split_off(shift),
                ])
            })
            .unwrap();
        }
    }
    check::<f64>(120_000, &[0, 1, 3]);
    check::<f32>(240_000, &[0, 2, 5]);
}

/// Under `auto`, a call with fewer than `SMALL_WORK` frames x (vectors + 1) takes the
/// per-frame formulas; it must give the bits every forced path gives, at every size around
/// the cut and with signed zeros, in both types (a forced path never takes the shortcut).
#[test]
fn small_calls_under_auto_match_every_forced_path() {
    let conv = Conventions::new(Up::Z, false);
    let d = Direction::new([0.3, -0.2, 0.9], Up::Z).unwrap();
    let mut shortcuts = 0;
    for k in [0, 1, 2, 5, 24, 70] {
        for frames in 0..=70 {
            let (quat, vecs) = zeros_inputs(frames, k, frames as u64);
            shortcuts += usize::from(frames * (k + 1) < super::fused::SMALL_WORK);
            let auto = fused_outcome(&quat, &vecs, k, &d, conv, 0);
            let forced = on_every_path("small", || fused_outcome(&quat, &vecs, k, &d, conv, 0));
            let what = format!("frames {frames} k {k}");
            match (auto, forced) {
                (Ok(a), Ok(b)) => {
                    let (a, b): (Vec<_>, Vec<_>) = (
                        a.iter().map(|x| bits(x)).collect(),
                        b.iter().map(|x| bits(x)).collect(),
                    );
                    assert_eq!(a, b, "{what}");
                }
                (a, b) => assert_eq!(a.err(), b.err(), "{what}"),
            }
            let f32q: Vec<f32> = quat.iter().map(|&x| x as f32).collect();
            let f32v: Vec<f32> = vecs.iter().map(|&x| x as f32).collect();
            let auto = fused_outcome(&f32q, &f32v, k, &d, conv, 0).unwrap();
            let forced = on_every_path("small", || fused_outcome(&f32q, &f32v, k, &d, conv, 0));
            let b = forced.unwrap();
            assert!(
                auto.iter().zip(&b).all(|(x, y)| bits(x) == bits(y)),
                "{what} f32"
            );
        }
    }
    assert!(shortcuts > 100, "{shortcuts}");
}
