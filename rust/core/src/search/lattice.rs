//! The deterministic, antipodally symmetric spherical Fibonacci lattice of the grid search.
//!
//! For `n` points and `h = ceil(n / 2)`, point `i < h` is
//!
//! ```text
//! z_i   = 1 - (2 i + 1) / n
//! rho_i = sqrt(max(0, 1 - z_i^2))
//! phi_i = 2 pi * frac(i * psi),          psi = (sqrt(5) - 1) / 2
//! v_i   = (rho_i cos phi_i, rho_i sin phi_i, z_i)
//! ```
//!
//! and point `i >= h` is `-v_{n-1-i}`. The `z_i` are the classic Fibonacci levels on both
//! halves (`z_{n-1-i} = -z_i`); only the azimuth of the lower half is mirrored, so the set is
//! centrally symmetric and the search, whose score satisfies `c(r) = c(-r)`, only has to
//! score the first `h` points. `sin`/`cos` of `2 pi f` are evaluated by a fixed polynomial
//! in IEEE double precision (`+`, `*`, `floor`, `sqrt` only), so the same `n` gives the same
//! bits on every machine, whatever its libm.

use core::f64::consts::FRAC_PI_2;

/// The golden ratio conjugate `(sqrt(5) - 1) / 2` (nearest double).
pub const PSI: f64 = 0.618_033_988_749_894_9;

/// `(-1)^k / (2k + 1)!`, k = 0..=8.
const SIN: [f64; 9] = [
    1.0,
    -1.0 / 6.0,
    1.0 / 120.0,
    -1.0 / 5040.0,
    1.0 / 362_880.0,
    -1.0 / 39_916_800.0,
    1.0 / 6_227_020_800.0,
    -1.0 / 1_307_674_368_000.0,
    1.0 / 355_687_428_096_000.0,
];
/// `(-1)^k / (2k)!`, k = 0..=8.
const COS: [f64; 9] = [
    1.0,
    -1.0 / 2.0,
    1.0 / 24.0,
    -1.0 / 720.0,
    1.0 / 40_320.0,
    -1.0 / 3_628_800.0,
    1.0 / 479_001_600.0,
    -1.0 / 87_178_291_200.0,
    1.0 / 20_922_789_888_000.0,
];

/// `(sin 2 pi f, cos 2 pi f)` for `f` in `[0, 1)`, accurate to about one ulp, from `+` and
/// `*` only (bit-identical on every IEEE-754 machine).
#[inline]
#[must_use]
pub fn sincos_turns(f: f64) -> (f64, f64) {
    let x = 4.0 * f; // quarter turns
    let k = (x + 0.5).floor();
    let r = (x - k) * FRAC_PI_2; // in [-pi/4, pi/4]
    let r2 = r * r;
    let mut s = SIN[8];
    let mut c = COS[8];
    for i in (0..8).rev() {
        s = s * r2 + SIN[i];
        c = c * r2 + COS[i];
    }
    let s = s * r;
    match (k as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// Point `i` of the `n`-point lattice (`i < n`), see the module documentation.
#[inline]
#[must_use]
pub fn lattice_point(i: usize, n: usize) -> [f64; 3] {
    let h = n.div_ceil(2);
    if i >= h {
        let [x, y, z] = lattice_point(n - 1 - i, n);
        return [-x, -y, -z];
    }
    let z = 1.0 - (2 * i + 1) as f64 / n as f64;
    let rho = (1.0 - z * z).max(0.0).sqrt();
    let (s, c) = sincos_turns((i as f64 * PSI).fract());
    [rho * c, rho * s, z]
}

/// The `n` points of the lattice, in index order.
#[must_use]
pub fn fibonacci_sphere(n: usize) -> Vec<[f64; 3]> {
    (0..n).map(|i| lattice_point(i, n)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sincos_matches_libm() {
        for i in 0..10_000 {
            let f = i as f64 / 10_000.0 + 1e-5;
            let (s, c) = sincos_turns(f);
            let a = 2.0 * core::f64::consts::PI * f;
            assert!((s - a.sin()).abs() < 1e-15, "{f}");
            assert!((c - a.cos()).abs() < 1e-15, "{f}");
        }
    }

    #[test]
    fn lattice_is_unit_and_symmetric() {
        for n in [1, 2, 3, 7, 256, 4097] {
            let pts = fibonacci_sphere(n);
            assert_eq!(pts.len(), n);
            for (i, p) in pts.iter().enumerate() {
                let n2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
                assert!((n2 - 1.0).abs() < 1e-15);
                let q = pts[n - 1 - i];
                if 2 * i + 1 != n {
                    assert_eq!([-q[0], -q[1], -q[2]], *p);
                }
            }
        }
    }
}
