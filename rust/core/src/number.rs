//! Decimal number scanning for the text readers: correctly rounded, the same bits as
//! `str::parse::<f64>`, in one pass for the numbers motion files are made of.

/// Exact powers of ten as `f64` (all of them up to 1e22 are representable).
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// What [`scan_decimal`] found.
pub(crate) struct Decimal {
    /// One past the last byte of the number's syntax.
    pub end: usize,
    /// The value, when Clinger's fast path applies.
    pub fast: Option<f64>,
    /// `true` when `t[start..end]` is a well-formed decimal (`[+-]digits[.digits][e[+-]digits]`
    /// with at least one digit), so the standard parser can take it.
    pub valid: bool,
}

/// Scans `[+-]digits[.digits][(e|E)[+-]digits]` from `t[s]` as far as it goes.
///
/// Clinger's fast path: when the digits form an integer `m <= 2^53` and the decimal exponent
/// `e` has `|e| <= 22`, `m` and `10^|e|` are exact doubles and one correctly rounded
/// multiplication or division gives the correctly rounded value. Other numbers (long
/// mantissas, large exponents) come back with `fast: None` for the standard parser.
#[inline(always)]
pub(crate) fn scan_decimal(t: &[u8], s: usize) -> Decimal {
    let n = t.len();
    let mut i = s;
    let neg = i < n && t[i] == b'-';
    if i < n && (t[i] == b'-' || t[i] == b'+') {
        i += 1;
    }
    let mut m: u64 = 0;
    let mut digits = 0u32;
    let mut any = false;
    let mut frac = 0i32;
    while i < n {
        let d = t[i].wrapping_sub(b'0');
        if d >= 10 {
            break;
        }
        if m != 0 || d != 0 {
            digits += 1;
        }
        m = m.wrapping_mul(10).wrapping_add(u64::from(d));
        any = true;
        i += 1;
    }
    if i < n && t[i] == b'.' {
        i += 1;
        while i < n {
            let d = t[i].wrapping_sub(b'0');
            if d >= 10 {
                break;
            }
            if m != 0 || d != 0 {
                digits += 1;
            }
            m = m.wrapping_mul(10).wrapping_add(u64::from(d));
            frac += 1;
            any = true;
            i += 1;
        }
    }
    let mut valid = any;
    let mut small_exp = true;
    let mut e = 0i32;
    if any && i < n && (t[i] | 0x20) == b'e' {
        i += 1;
        let eneg = i < n && t[i] == b'-';
        if i < n && (t[i] == b'-' || t[i] == b'+') {
            i += 1;
        }
        let start = i;
        while i < n {
            let d = t[i].wrapping_sub(b'0');
            if d >= 10 {
                break;
            }
            if i - start < 4 {
                e = e * 10 + i32::from(d);
            } else {
                small_exp = false;
            }
            i += 1;
        }
        if i == start {
            valid = false;
        }
        if eneg {
            e = -e;
        }
    }
    let exp = e - frac;
    let fast =
        if valid && small_exp && digits <= 19 && m <= (1u64 << 53) && (-22..=22).contains(&exp) {
            let v = m as f64;
            let v = if exp >= 0 {
                v * POW10[exp as usize]
            } else {
                v / POW10[(-exp) as usize]
            };
            Some(if neg { -v } else { v })
        } else {
            None
        };
    Decimal {
        end: i,
        fast,
        valid,
    }
}

/// The standard parser on `t`, finite values only.
#[inline]
pub(crate) fn parse_std(t: &[u8]) -> Option<f64> {
    core::str::from_utf8(t)
        .ok()
        .and_then(|x| x.parse::<f64>().ok())
        .filter(|v| v.is_finite())
}

/// Scans the whitespace-delimited token starting at `t[s]` (not whitespace) as a number;
/// returns the token's end and its value (`None` if it is not a finite number).
#[inline(always)]
pub(crate) fn scan_token(t: &[u8], s: usize) -> (usize, Option<f64>) {
    let d = scan_decimal(t, s);
    let mut i = d.end;
    if let Some(v) = d.fast {
        if i == t.len() || t[i] <= b' ' {
            return (i, Some(v));
        }
    }
    while i < t.len() && t[i] > b' ' {
        i += 1;
    }
    (i, parse_std(&t[s..i]))
}

/// A finite decimal number (`1`, `-2.5e-03`, `.25`); `None` otherwise (NaN and inf included).
#[inline]
pub(crate) fn parse_number(tok: &[u8]) -> Option<f64> {
    if tok.is_empty() || tok.iter().any(|&b| b <= b' ') {
        return None;
    }
    match scan_token(tok, 0) {
        (end, v) if end == tok.len() => v,
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_numbers_match_std() {
        let cases = [
            "0",
            "-0",
            "1",
            "-1",
            "+2.5",
            ".25",
            "-.5",
            "5.",
            "0.0476298",
            "-0.00324558",
            "1.9097e-14",
            "-1.59028e-15",
            "-2.20695e-032",
            "3.43058",
            "104.521",
            "-237.413",
            "123456789012345678",
            "1234567890123456789012",
            "9007199254740993",
            "0.1",
            "1e22",
            "1e23",
            "1E5",
            "2e+3",
            "7e-22",
            "0.000000000000000000000000001",
            "00012.50",
        ];
        for c in cases {
            let want: f64 = c.parse().unwrap();
            let got = parse_number(c.as_bytes()).unwrap();
            assert_eq!(got.to_bits(), want.to_bits(), "{c}");
        }
        for bad in [
            "", "-", ".", "e5", "1e", "1e+", "1.2.3", "--1", "nan", "inf", "1x", "0x10",
        ] {
            assert!(parse_number(bad.as_bytes()).is_none(), "{bad}");
        }
        // Pseudo-random decimals with up to 17 significant digits.
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        for _ in 0..20000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let digits = x % 100_000_000_000_000_000;
            let point = (x >> 57) as usize % 18;
            let mut s = digits.to_string();
            if point < s.len() {
                s.insert(s.len() - point, '.');
            }
            let want: f64 = s.parse().unwrap();
            assert_eq!(
                parse_number(s.as_bytes()).unwrap().to_bits(),
                want.to_bits(),
                "{s}"
            );
        }
    }
}
