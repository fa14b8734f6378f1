//! The AVX2 row pass against the scalar formula, bit for bit: every lane phase, row tails,
//! the buffer's first and last rows, signed zeros, huge and tiny values, streamed and
//! plain stores at every alignment, and the non-finite check.

#![cfg(target_arch = "x86_64")]

use super::conventions::Up;
use super::scalar::yaw_rotate;
use super::simd::{rotate_rows, rows_per_turn, Run};
use super::stage::Stage;
use crate::real::Real;

/// Values in (-1, 1), with signed zeros and `big` and `tiny` magnitudes mixed in.
fn noise(n: usize, seed: u64, big: f64, tiny: f64) -> Vec<f64> {
    super::tests::noise(n, seed)
        .into_iter()
        .enumerate()
        .map(|(i, x)| match i % 23 {
            0 => -0.0,
            1 => 0.0,
            2 => x * big,
            3 => x * tiny,
            _ => x,
        })
        .collect()
}

/// Runs the AVX2 pass over rows `first..first + n` of `vecs` into an output that starts
/// `shift` elements past a 32-byte boundary (every store mode: aligned, 16-byte aligned,
/// unaligned), and checks it bit for bit against
/// `yaw_rotate` row by row.
#[allow(clippy::too_many_arguments)]
fn check<T: Real>(
    vecs: &[T],
    k: usize,
    first: usize,
    n: usize,
    z: bool,
    stream: bool,
    shift: usize,
    expect_finite: bool,
) {
    let stride = 3 * k;
    let cs: Vec<(T, T)> = (0..n)
        .map(|i| {
            let a = 0.37 + 1.3 * i as f64;
            (T::from_f64(a.cos()), T::from_f64(a.sin()))
        })
        .collect();
    let c: Vec<T> = cs.iter().map(|p| p.0).collect();
    let s: Vec<T> = cs.iter().map(|p| p.1).collect();
    // The output starts `shift` elements past a 32-byte boundary.
    let mut buf = vec![T::ZERO; stride * n + shift + 32];
    let at = buf.as_ptr().align_offset(32) + shift;
    let out = &mut buf[at..at + stride * n];
    let run = Run {
        v0: stride * first,
        o0: 0,
        cs0: 0,
        rows: n,
    };
    let mut ok = [true];
    let row_bytes = stride * core::mem::size_of::<T>();
    let mut stages = [Stage::new(rows_per_turn(row_bytes) * row_bytes)];
    let st = stream.then_some(&mut stages[..]);
    // SAFETY: only called when the CPU has AVX2.
    let done = unsafe {
        if z {
            rotate_rows::<T, true>(vecs, k, &[run], &c, &s, out, st, &mut ok)
        } else {
            rotate_rows::<T, false>(vecs, k, &[run], &c, &s, out, st, &mut ok)
        }
    };
    stages[0].finish(out);
    assert!(done);
    let ok = Some(ok[0]);
    super::stream::stream_fence();
    let finite = T::none_special(&vecs[stride * first..stride * (first + n)]);
    assert_eq!(ok, Some(finite), "k {k} first {first} n {n}");
    assert!(
        finite || !expect_finite,
        "the test data must be finite here"
    );
    if !finite {
        return;
    }
    let up = if z { Up::Z } else { Up::Y };
    let mut want = vec![T::ZERO; 3];
    for r in 0..n {
        for j in 0..k {
            let at = stride * (first + r) + 3 * j;
            yaw_rotate(c[r], s[r], &vecs[at..at + 3], &mut want, up);
            let got = &out[stride * r + 3 * j..stride * r + 3 * j + 3];
            for (g, w) in got.iter().zip(&want) {
                assert_eq!(
                    g.to_f64().to_bits(),
                    w.to_f64().to_bits(),
                    "k {k} row {r} vector {j} up {up:?} stream {stream} shift {shift}: {g:?} vs {w:?}"
                );
            }
        }
    }
}

fn all_cases<T: Real>() {
    if !std::arch::is_x86_feature_detected!("avx2") {
        return;
    }
    for k in [1usize, 2, 3, 4, 5, 7, 8, 9, 13, 24, 25] {
        let rows = 9;
        let (big, tiny) = if core::mem::size_of::<T>() == 4 {
            (1e30, 1e-30)
        } else {
            (1e300, 1e-300)
        };
        let vecs: Vec<T> = noise(3 * k * rows, 5 + k as u64, big, tiny)
            .into_iter()
            .map(T::from_f64)
            .collect();
        for z in [false, true] {
            for stream in [false, true] {
                for shift in 0..8 {
                    // The whole buffer (its first and last rows take the scalar path),
                    // and inner rows only.
                    check(&vecs, k, 0, rows, z, stream, shift, true);
                    check(&vecs, k, 1, rows - 2, z, stream, shift, true);
                    check(&vecs, k, rows - 1, 1, z, stream, shift, true);
                }
            }
        }
    }
}

#[test]
fn avx2_rows_match_the_scalar_formula_bitwise_f64() {
    all_cases::<f64>();
}

#[test]
fn avx2_rows_match_the_scalar_formula_bitwise_f32() {
    all_cases::<f32>();
}

#[test]
fn avx2_rows_report_non_finite_inputs() {
    if !std::arch::is_x86_feature_detected!("avx2") {
        return;
    }
    let k = 24;
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for at in [0usize, 1, 71, 72, 100, 3 * k * 5 - 1] {
            let mut vecs = noise(3 * k * 5, 9, 1e10, 1e-10);
            vecs[at] = bad;
            check::<f64>(&vecs, k, 0, 5, true, false, 0, false);
            check::<f64>(&vecs, k, 1, 3, false, true, 1, false);
            let v32: Vec<f32> = vecs.iter().map(|&x| x as f32).collect();
            check::<f32>(&v32, k, 0, 5, true, true, 0, false);
        }
    }
    // f64 values beyond the f32 range become infinity in f32: found as well.
    let mut vecs = noise(3 * k * 3, 4, 1e10, 1e-10);
    vecs[80] = 1e300;
    let v32: Vec<f32> = vecs.iter().map(|&x| x as f32).collect();
    check::<f32>(&v32, k, 0, 3, false, false, 2, false);
}

/// A stage writes exactly the values of its rows, at every alignment and row length, across
/// gaps between rows (a new run) and with rows larger than a line; nothing around them.
#[test]
fn stages_write_their_rows_and_nothing_else() {
    if !std::arch::is_x86_feature_detected!("avx2") {
        return;
    }
    const SENTINEL: f32 = -7.5;
    for row in [1usize, 3, 5, 16, 17, 24, 72] {
        for shift in 0..16 {
            let mut buf = vec![SENTINEL; 40 * row + 64];
            let at = buf.as_ptr().align_offset(64) + shift;
            let out = &mut buf[at..at + 38 * row];
            let mut stage = Stage::new(row * 4);
            // Rows 1..=20, then a gap (rows 21, 22 untouched), then rows 23..=36.
            let rows: Vec<usize> = (1..=20).chain(23..=36).collect();
            for &r in &rows {
                let dst = stage.slot(out, r * row, row).expect("a row fits its stage");
                for (j, x) in dst.iter_mut().enumerate() {
                    *x = (r * 1000 + j) as f32;
                }
                // SAFETY: AVX2 is checked above.
                unsafe { stage.commit(out) };
            }
            stage.finish(out);
            super::stream::stream_fence();
            for (i, &x) in out.iter().enumerate() {
                let (r, j) = (i / row, i % row);
                let want = if rows.contains(&r) {
                    (r * 1000 + j) as f32
                } else {
                    SENTINEL
                };
                assert_eq!(x, want, "row {row} shift {shift}: value {i}");
            }
            assert!(buf[..at]
                .iter()
                .chain(&buf[at + 38 * row..])
                .all(|&x| x == SENTINEL));
        }
    }
}
