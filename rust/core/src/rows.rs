//! Validation of row batches: the first row that holds NaN or infinity, or (for
//! quaternions) is all zeros, in one pass at memory speed. `Motion` checks its arrays
//! with it when it is built.

use crate::error::RowProblem;
use crate::real::Real;

/// Rows checked together by the fast test before a failing group is searched row by row.
const GROUP_ROWS: usize = 256;

/// The first unusable row of `values`, read as rows of `width` values, and what is wrong
/// with it: a non-finite value, or (when `quat`) a row of zeros (zero norm). A partial last
/// row is checked as a row. `None` when every row is usable (and for `width` 0).
///
/// ```
/// use dirinv_core::error::RowProblem;
/// use dirinv_core::rows::first_bad_row;
/// let q = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0];
/// assert_eq!(first_bad_row(&q, 4, true), Some((1, RowProblem::ZeroNorm)));
/// assert_eq!(first_bad_row(&[1.0, f64::NAN, 3.0], 3, false), Some((0, RowProblem::NonFinite)));
/// assert_eq!(first_bad_row(&q[..4], 4, true), None);
/// ```
#[must_use]
pub fn first_bad_row<T: Real>(
    values: &[T],
    width: usize,
    quat: bool,
) -> Option<(usize, RowProblem)> {
    if width == 0 {
        return None;
    }
    let group = GROUP_ROWS * width;
    for (g, chunk) in values.chunks(group).enumerate() {
        let finite = T::none_special(chunk);
        let zero_row = quat && chunk.chunks(width).any(|r| r.iter().all(|&x| x == T::ZERO));
        if finite && !zero_row {
            continue;
        }
        for (i, r) in chunk.chunks(width).enumerate() {
            let row = g * GROUP_ROWS + i;
            if !T::none_special(r) {
                return Some((row, RowProblem::NonFinite));
            }
            if quat && r.iter().all(|&x| x == T::ZERO) {
                return Some((row, RowProblem::ZeroNorm));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_position_and_kind_is_found_first() {
        for n in [1usize, 2, 255, 256, 257, 1000] {
            for bad in [0, n / 2, n - 1] {
                for (v, problem) in [
                    (f64::NAN, RowProblem::NonFinite),
                    (f64::INFINITY, RowProblem::NonFinite),
                    (f64::NEG_INFINITY, RowProblem::NonFinite),
                ] {
                    let mut q = vec![0.5f64; 4 * n];
                    q[4 * bad + 2] = v;
                    assert_eq!(
                        first_bad_row(&q, 4, true),
                        Some((bad, problem)),
                        "{n} {bad}"
                    );
                    let f: Vec<f32> = q.iter().map(|&x| x as f32).collect();
                    assert_eq!(first_bad_row(&f, 4, false), Some((bad, problem)));
                }
                let mut q = vec![0.5f64; 4 * n];
                q[4 * bad..4 * bad + 4].copy_from_slice(&[0.0, -0.0, 0.0, 0.0]);
                assert_eq!(
                    first_bad_row(&q, 4, true),
                    Some((bad, RowProblem::ZeroNorm))
                );
                assert_eq!(
                    first_bad_row(&q, 4, false),
                    None,
                    "zeros are fine for vectors"
                );
                // The first of two problems, whichever its kind.
                if bad + 1 < n {
                    q[4 * (bad + 1)] = f64::NAN;
                    assert_eq!(
                        first_bad_row(&q, 4, true),
                        Some((bad, RowProblem::ZeroNorm))
                    );
                }
            }
        }
    }

    #[test]
    fn usable_rows_tiny_values_and_empty_inputs_pass() {
        let v = [f64::MIN_POSITIVE / 4.0, -0.0, f64::MAX, 1.0, 2.0, 3.0];
        assert_eq!(first_bad_row(&v, 3, false), None);
        assert_eq!(first_bad_row(&v, 3, true), None, "a subnormal is not zero");
        assert_eq!(first_bad_row::<f64>(&[], 4, true), None);
        assert_eq!(first_bad_row(&[1.0f64], 0, true), None);
        assert_eq!(
            first_bad_row(&[0.0f64, 0.0, 0.0, 1.0, 0.0, 0.0], 4, true),
            Some((1, RowProblem::ZeroNorm))
        );
    }
}
