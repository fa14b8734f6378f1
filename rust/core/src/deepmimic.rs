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

/// The `"Frames"` table of a DeepMimic motion file, or `None` when the fast path does not
/// apply (see the module documentation).
#[must_use]
pub fn frames_table(data: &[u8]) -> Option<Table> {
    const KEY: &[u8] = b"\"Frames\"";
    let mut from = 0;
    let mut i = loop {
        let k = from + data[from..].windows(KEY.len()).position(|w| w == KEY)?;
        let j = skip_ws(data, k + KEY.len());
        if data.get(j) == Some(&b':') {
            break skip_ws(data, j + 1);
        }
        from = k + 1;
    };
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
        ] {
            assert!(
                frames_table(bad).is_none(),
                "{}",
                String::from_utf8_lossy(bad)
            );
        }
    }
}
