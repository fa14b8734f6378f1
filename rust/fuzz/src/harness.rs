// What each fuzz target checks. No panic (a panic is the crash libFuzzer reports), no
// out-of-bounds access, and the documented shape of every `Ok` answer.
//
// This file is also `include!`d by `rust/core/tests/fuzz_regressions.rs`, so it may only
// use `dirinv_core` and `std`.

use dirinv_core::bvh;
use dirinv_core::deepmimic;
use dirinv_core::search::{search_clip, Clip, GridAccel, Job, Method};
use dirinv_core::{yaw, Conventions, Direction, OnInvalid, Up};

/// Target `bvh`: the whole file through [`bvh::parse`].
pub fn bvh(data: &[u8]) {
    match bvh::parse(data) {
        Ok(b) => {
            let (t, j) = (b.num_frames, b.num_joints());
            assert_eq!(b.parents.len(), j);
            assert_eq!(b.offsets.len(), 3 * j);
            assert_eq!(b.end_site.len(), j);
            assert_eq!(b.channels.len(), j);
            assert_eq!(b.root_pos.len(), 3 * t);
            assert_eq!(b.local_quat.len(), 4 * t * j);
            assert!(b.local_pos.is_empty() || b.local_pos.len() == 3 * t * j);
            assert!(b.frame_time > 0.0);
            // Every parent comes before its child.
            for (k, &p) in b.parents.iter().enumerate() {
                assert!(p < k as i64 && (p >= 0 || k == 0));
            }
            // An absurd `Frames:` is backed by the file: T x J x 4 values cost at most a
            // bounded multiple of the file (channel-less files are capped separately).
            if b.num_channels() > 0 {
                assert!(t <= data.len());
            } else {
                assert!(b.local_quat.len() <= 1 << 20, "{t} frames from no data");
            }
        }
        Err(e) => {
            // The line named exists in the file (0: the file as a whole).
            let lines = data.iter().filter(|&&c| c == b'\n').count() + 1;
            assert!(e.line <= lines, "line {} of {lines}: {e}", e.line);
        }
    }
}

/// Target `deepmimic`: [`deepmimic::frames_table`] (the fast path; `None` is a fallback).
pub fn deepmimic(data: &[u8]) {
    if let Some(t) = deepmimic::frames_table(data) {
        assert_eq!(t.values.len(), t.rows * t.cols);
        assert!(t.values.iter().all(|v| v.is_finite()));
        assert!(t.values.len() <= data.len() / 2 + 1);
    }
}

/// Special values the batch target mixes in: zeros, signed infinities, NaN, denormals,
/// huge and tiny magnitudes.
const SPECIAL: [f64; 16] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    5e-324,
    -2.2250738585072014e-308,
    1e-300,
    1.0e-30,
    1.0e30,
    1e300,
    f64::MAX,
    1.401298464324817e-45, // the smallest f32 denormal
    3.4028234663852886e38, // f32::MAX
];

/// Reads fuzzer bytes as numbers: a selector byte, then either a special value or the next
/// 8 bytes as an f64 (or a small integer: the common case of a sane quaternion).
struct Numbers<'a> {
    d: &'a [u8],
}

impl Numbers<'_> {
    fn byte(&mut self) -> u8 {
        match self.d.split_first() {
            Some((&b, rest)) => {
                self.d = rest;
                b
            }
            None => 0,
        }
    }

    fn value(&mut self) -> f64 {
        let s = self.byte();
        match s >> 4 {
            0 => SPECIAL[usize::from(s & 15)],
            1 if self.d.len() >= 8 => {
                let (a, rest) = self.d.split_at(8);
                self.d = rest;
                let mut b = [0u8; 8];
                b.copy_from_slice(a);
                f64::from_le_bytes(b)
            }
            // Small values in [-1, 1): ordinary rotations and near-singular frames.
            _ => (f64::from(s) - 128.0) / 128.0 + f64::from(self.byte()) * 1e-9,
        }
    }
}

fn check_finite<T: Copy + Into<f64>>(ok: bool, out: &[T]) {
    if ok {
        // A successful call on finite input rows writes finite numbers.
        assert!(out.iter().all(|&v| !Into::<f64>::into(v).is_nan()));
    }
}

fn run_all<T>(q: &[T], v: &[T], k: usize, dir: &Direction, conv: Conventions, extra: usize)
where
    T: dirinv_core::Real + Into<f64>,
{
    let n = q.len() / 4;
    // Output lengths: right, or off by `extra` (wrong lengths must be errors, not panics).
    let fit = |want: usize| match extra % 3 {
        0 => want,
        r => want + r - 1,
    };
    let zero = T::from_f64(0.0);
    // Rows the core must accept: finite, and (for quaternions) not all zero. With
    // `OnInvalid::Nan` a call succeeds on the others too, writing NaN rows for them.
    let finite = q.iter().chain(v).all(|&x| Into::<f64>::into(x).is_finite())
        && q.chunks(4)
            .all(|r| r.iter().any(|&x| Into::<f64>::into(x) != 0.0));
    let mut o = vec![zero; fit(n)];
    let r = yaw::yaw_angle(q, dir, conv, &mut o);
    check_finite(r.is_ok() && finite, &o);
    let mut o = vec![zero; fit(4 * n)];
    let r = yaw::yaw_quat(q, dir, conv, &mut o);
    check_finite(r.is_ok() && finite, &o);
    let r = yaw::canonicalize(q, dir, conv, &mut o);
    check_finite(r.is_ok() && finite, &o);
    let mut o = vec![zero; fit(n)];
    let r = yaw::clearance(q, dir, conv, &mut o);
    check_finite(r.is_ok() && finite, &o);
    let mut o = vec![zero; fit(4 * n)];
    let _ = yaw::multiply(
        q,
        &q[..fit(4 * n).min(q.len())],
        conv.scalar_first,
        conv.on_invalid,
        &mut o,
    );
    let mut o = vec![zero; fit(v.len())];
    let _ = yaw::rotate(q, v, k, conv.scalar_first, conv.on_invalid, &mut o);
    let _ = yaw::to_invariant(q, v, k, dir, conv, &mut o);
    let mut oq = vec![zero; 4 * n];
    let _ = yaw::canonicalize_with_vectors(q, v, k, dir, conv, &mut oq, &mut o);
}

/// Target `batch`: every yaw entry point of the core and one clip search, on fuzzer-chosen
/// conventions, direction, vectors per frame, buffer lengths (right or wrong) and numbers.
pub fn batch(data: &[u8]) {
    let mut nb = Numbers { d: data };
    let flags = nb.byte();
    let up = if flags & 1 == 0 { Up::Y } else { Up::Z };
    let conv = Conventions {
        up,
        scalar_first: flags & 2 != 0,
        // NaN rows instead of an error: finite inputs must still give finite outputs.
        on_invalid: if flags & 8 == 0 {
            OnInvalid::Raise
        } else {
            OnInvalid::Nan
        },
    };
    let use_f32 = flags & 4 != 0;
    let k = usize::from(nb.byte() % 5);
    let extra = usize::from(nb.byte());
    let method = nb.byte();
    let r = [nb.value(), nb.value(), nb.value()];
    let facing = [nb.value(), nb.value(), nb.value()];
    let lateral = [nb.value(), nb.value(), nb.value()];
    let min_clearance = nb.value();
    let mut vals = Vec::new();
    while !nb.d.is_empty() && vals.len() < 4096 {
        vals.push(nb.value());
    }
    // Quaternion rows first, then `k` vectors per row (the tail may be short: a bad shape).
    let rows = vals.len() / (4 + 3 * k);
    let split = (4 * rows + extra % 4).min(vals.len());
    let (q64, v64) = vals.split_at(split);
    let v64 = &v64[..(3 * k * rows).min(v64.len())];
    let Ok(dir) = Direction::new(r, up) else {
        return;
    };
    let job = Job {
        conv,
        method: match method % 6 {
            0 => Method::Grid {
                samples: usize::from(method / 6) * 16,
                accel: GridAccel::Tree,
            },
            1 => Method::Grid {
                samples: usize::from(method / 6) * 16,
                accel: GridAccel::Scan,
            },
            2 => Method::Exact,
            3 => Method::Auto,
            4 => Method::Report,
            _ => Method::Score,
        },
        facing,
        lateral,
        min_clearance,
    };
    if use_f32 {
        let q: Vec<f32> = q64.iter().map(|&x| x as f32).collect();
        let v: Vec<f32> = v64.iter().map(|&x| x as f32).collect();
        run_all(&q, &v, k, &dir, conv, extra);
        let _ = search_clip(&Clip::F32(&q), &job);
    } else {
        run_all(q64, v64, k, &dir, conv, extra);
        let _ = search_clip(&Clip::F64(q64), &job);
    }
}
