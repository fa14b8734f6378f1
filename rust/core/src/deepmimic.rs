//! The numbers of a DeepMimic motion file (`{"Loop": ..., "Frames": [[...], ...]}`) read in
//! one pass.
//!
//! [`frames_table`] finds the `"Frames"` key and reads its array of equally long number rows
//! into one row-major buffer. It is a fast path, not a JSON validator: anything it does not
//! expect (rows of different lengths, a non-number, no `"Frames"` key) gives `None`, and the
//! caller falls back to a full JSON parser, which also produces the detailed error messages.

use crate::number::{parse_std, scan_decimal};

/// A table of numbers: `rows` rows of `cols` values, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// Number of rows (frames).
    pub rows: usize,
    /// Numbers per row.
    pub cols: usize,
    /// `rows * cols` values.
    pub values: Vec<f64>,
}

#[inline]
fn skip_ws(t: &[u8], mut i: usize) -> usize {
    while i < t.len() && matches!(t[i], b' ' | b'\t' | b'\r' | b'\n') {
        i += 1;
    }
    i
}

/// `true` if `t` is a JSON number: `-?(0|[1-9][0-9]*)(.[0-9]+)?([eE][+-]?[0-9]+)?`.
/// (`scan_decimal` also takes `+1`, `.5`, `5.` and `007`, which `json` rejects.)
fn is_json_number(t: &[u8]) -> bool {
    let mut i = usize::from(t.first() == Some(&b'-'));
    let digits = |i: &mut usize| {
        let s = *i;
        while *i < t.len() && t[*i].is_ascii_digit() {
            *i += 1;
        }
        *i - s
    };
    let s = i;
    if digits(&mut i) == 0 || (t[s] == b'0' && i - s > 1) {
        return false;
    }
    if i < t.len() && t[i] == b'.' {
        i += 1;
        if digits(&mut i) == 0 {
            return false;
        }
    }
    if i < t.len() && (t[i] | 0x20) == b'e' {
        i += 1;
        if i < t.len() && (t[i] == b'+' || t[i] == b'-') {
            i += 1;
        }
        if digits(&mut i) == 0 {
            return false;
        }
    }
    i == t.len()
}

/// The position just after the `:` of the one `"Frames"` key of the top-level object, or
/// `None` if there is no such key, more than one, or the brackets do not balance (strings
/// and escapes are skipped, so `"Frames"` inside a value or a nested object never counts).
fn top_level_frames(data: &[u8]) -> Option<usize> {
    const KEY: &[u8] = b"\"Frames\"";
    let (mut depth, mut i, mut found) = (0usize, 0usize, None);
    while i < data.len() {
        match data[i] {
            b'"' => {
                let s = i;
                i += 1;
                while i < data.len() && data[i] != b'"' {
                    i += if data[i] == b'\\' { 2 } else { 1 };
                }
                if i >= data.len() {
                    return None;
                }
                if depth == 1 && &data[s..=i] == KEY {
                    let j = skip_ws(data, i + 1);
                    if data.get(j) == Some(&b':') {
                        if found.is_some() {
                            return None;
                        }
                        found = Some(j + 1);
                    }
                }
            }
            b'{' | b'[' => depth += 1,
            b'}' | b']' => depth = depth.checked_sub(1)?,
            _ => {}
        }
        i += 1;
    }
    if depth != 0 {
        return None;
    }
    found.map(|j| skip_ws(data, j))
}

/// The `"Frames"` table of a DeepMimic motion file, or `None` when the fast path does not
/// apply (see the module documentation).
#[must_use]
pub fn frames_table(data: &[u8]) -> Option<Table> {
    let mut i = top_level_frames(data)?;
    if data.get(i) != Some(&b'[') {
        return None;
    }
    i = skip_ws(data, i + 1);
    let mut values = Vec::with_capacity(data.len() / 8);
    let mut rows = 0usize;
    let mut cols = None;
    if data.get(i) == Some(&b']') {
        return Some(Table {
            rows: 0,
            cols: 0,
            values,
        });
    }
    loop {
        if data.get(i) != Some(&b'[') {
            return None;
        }
        i = skip_ws(data, i + 1);
        let mut n = 0usize;
        if data.get(i) != Some(&b']') {
            loop {
                let d = scan_decimal(data, i);
                if !is_json_number(&data[i..d.end]) {
                    return None;
                }
                let v = match d.fast {
                    Some(v) => v,
                    None if d.valid => parse_std(&data[i..d.end])?,
                    None => return None,
                };
                values.push(v);
                n += 1;
                i = skip_ws(data, d.end);
                match data.get(i) {
                    Some(b',') => i = skip_ws(data, i + 1),
                    Some(b']') => break,
                    _ => return None,
                }
            }
        }
        match cols {
            None => cols = Some(n),
            Some(c) if c != n => return None,
            Some(_) => {}
        }
        rows += 1;
        i = skip_ws(data, i + 1);
        match data.get(i) {
            Some(b',') => i = skip_ws(data, i + 1),
            Some(b']') => break,
            _ => return None,
        }
    }
    Some(Table {
        rows,
        cols: cols.unwrap_or(0),
        values,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_rows() {
        let t = frames_table(
            b"{\"Loop\": \"wrap\",\n\"Frames\":\n[\n[0.5, 1, -2e-3],\n[ 0.5 ,2,3 ]\n]\n}",
        )
        .unwrap();
        assert_eq!((t.rows, t.cols), (2, 3));
        assert_eq!(t.values, [0.5, 1.0, -0.002, 0.5, 2.0, 3.0]);
        assert_eq!(frames_table(b"{\"Frames\": []}").unwrap().rows, 0);
        // Keys and escaped quotes inside strings do not count; -0, 0.5e+3 are JSON.
        let t = frames_table(
            b"{\"Name\": \"a \\\"Frames\\\": [[9]]\", \"Frames\": [[-0, 0.5e+3, 10]]}",
        )
        .unwrap();
        assert_eq!(t.values, [-0.0, 500.0, 10.0]);
        // A nested "Frames" key is not the table (it used to be taken: the first match).
        let t = frames_table(b"{\"Info\": {\"Frames\": [[9]]}, \"Frames\": [[1]]}").unwrap();
        assert_eq!(t.values, [1.0]);
    }

    #[test]
    fn falls_back_on_anything_unexpected() {
        for bad in [
            &b"{\"Frames\": [[1, 2], [3]]}"[..],
            b"{\"Frames\": [[1, x]]}",
            b"{\"Frames\": [[1, 2]",
            b"{\"Frames\": [[1, 2,]]}",
            b"{\"Frames\": [[1, NaN]]}",
            b"{\"Frames\": [[1, 1e999]]}",
            b"{\"Name\": \"Frames\"}",
            b"{\"Skeleton\": {}}",
            b"",
            // Not JSON numbers (json.loads rejects them).
            b"{\"Frames\": [[.5, 1]]}",
            b"{\"Frames\": [[+1, 1]]}",
            b"{\"Frames\": [[5., 1]]}",
            b"{\"Frames\": [[007, 1]]}",
            b"{\"Frames\": [[1e, 1]]}",
            // A nested or repeated key, a truncated document.
            b"{\"Frames\": [[9]], \"Frames\": [[1]]}",
            b"{\"Frames\": [[1, 2]]",
            b"{\"Frames\": [[1, 2]]}]",
        ] {
            assert!(
                frames_table(bad).is_none(),
                "{}",
                String::from_utf8_lossy(bad)
            );
        }
    }
}
