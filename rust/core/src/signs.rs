//! Sign continuity of quaternion sequences: `q` and `-q` are one rotation, and a learner
//! fed raw quaternions sees a jump wherever a sequence switches hemispheres.

use crate::error::{check_len, Result};
use crate::real::Real;

/// Writes `out[t, k] = s_tk * quat[t, k]` for `frames` frames of `per_frame` quaternions
/// (flat, frame-major, (x, y, z, w) or, with `scalar_first`, (w, x, y, z)), with each
/// sequence `k` put in the `w >= 0` hemisphere at `t = 0` and then flipped wherever the
/// dot product with its predecessor is negative: `dot(out[t, k], out[t + 1, k]) >= 0`.
/// Values are not normalised; only signs change (a flip of `0.0` gives `-0.0`). One pass
/// over the frames, in memory order. `quat` and `out` hold `4 * frames * per_frame` values.
///
/// ```
/// use dirinv_core::signs::sign_continuous;
/// let q = [0.0, 0.0, 0.1, 0.995, 0.0, 0.0, -0.2, -0.98, 0.0, 0.0, 0.3, 0.954];
/// let mut out = [0.0; 12];
/// sign_continuous(&q, 3, 1, false, &mut out).unwrap();
/// assert_eq!([out[3], out[7], out[11]], [0.995, 0.98, 0.954]);
/// ```
pub fn sign_continuous<T: Real>(
    quat: &[T],
    frames: usize,
    per_frame: usize,
    scalar_first: bool,
    out: &mut [T],
) -> Result<()> {
    let n = frames.saturating_mul(per_frame).saturating_mul(4);
    check_len("quat", quat.len(), n)?;
    check_len("out", out.len(), n)?;
    let w = if scalar_first { 0 } else { 3 };
    let row = 4 * per_frame;
    let mut flip = vec![false; per_frame];
    for t in 0..frames {
        let cur = &quat[t * row..(t + 1) * row];
        let dst = &mut out[t * row..(t + 1) * row];
        for k in 0..per_frame {
            let q = &cur[4 * k..4 * k + 4];
            if t == 0 {
                flip[k] = q[w] < T::ZERO;
            } else {
                let p = &quat[(t - 1) * row + 4 * k..(t - 1) * row + 4 * k + 4];
                let dot = q[0] * p[0] + q[1] * p[1] + q[2] * p[2] + q[3] * p[3];
                if dot < T::ZERO {
                    flip[k] = !flip[k];
                }
            }
            let o = &mut dst[4 * k..4 * k + 4];
            for c in 0..4 {
                o[c] = if flip[k] { -q[c] } else { q[c] };
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The definition, one sequence at a time.
    fn naive(q: &[f64], frames: usize, per_frame: usize, w: usize) -> Vec<f64> {
        let mut out = q.to_vec();
        for k in 0..per_frame {
            for t in 0..frames {
                let at = |t: usize| 4 * (t * per_frame + k);
                let i = at(t);
                let flip = if t == 0 {
                    out[i + w] < 0.0
                } else {
                    let j = at(t - 1);
                    (0..4).map(|c| out[i + c] * out[j + c]).sum::<f64>() < 0.0
                };
                if flip {
                    for c in 0..4 {
                        out[i + c] = -out[i + c];
                    }
                }
            }
        }
        out
    }

    #[test]
    fn every_sequence_is_continuous_and_only_signs_change() {
        let mut x: u64 = 7;
        let mut rnd = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for (frames, per_frame) in [(0, 3), (1, 1), (1, 5), (50, 1), (200, 7)] {
            for sf in [false, true] {
                let q: Vec<f64> = (0..4 * frames * per_frame).map(|_| rnd()).collect();
                let mut out = vec![9.0; q.len()];
                sign_continuous(&q, frames, per_frame, sf, &mut out).unwrap();
                let w = if sf { 0 } else { 3 };
                assert_eq!(
                    out,
                    naive(&q, frames, per_frame, w),
                    "{frames} {per_frame} {sf}"
                );
                let f: Vec<f32> = q.iter().map(|&v| v as f32).collect();
                let mut o32 = vec![0.0f32; f.len()];
                sign_continuous(&f, frames, per_frame, sf, &mut o32).unwrap();
                for (a, b) in o32.iter().zip(&f) {
                    assert_eq!(a.abs(), b.abs());
                }
            }
        }
    }

    #[test]
    fn zeros_flip_to_negative_zeros_and_lengths_are_checked() {
        let q: [f64; 8] = [0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0];
        let mut out = [0.0f64; 8];
        sign_continuous(&q, 2, 1, false, &mut out).unwrap();
        assert_eq!(out[3], 1.0);
        assert!(out[0] == 0.0 && out[0].is_sign_negative());
        // The second frame already agrees with the flipped first: kept, +0.0 stays.
        assert_eq!(out[7], 1.0);
        assert!(out[4] == 0.0 && out[4].is_sign_positive());
        assert!(sign_continuous(&q, 3, 1, false, &mut out).is_err());
        assert!(sign_continuous(&q, 2, 1, false, &mut [0.0; 7]).is_err());
    }
}
