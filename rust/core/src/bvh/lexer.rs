//! The BVH lexer: whitespace-separated tokens with their line numbers.

use super::ParseError;
use crate::number::parse_number;

/// Whitespace: space, tab, CR, LF and every other ASCII control character.
#[inline(always)]
pub(super) fn is_space(b: u8) -> bool {
    b <= b' '
}

/// Whitespace-separated tokens with their line numbers; `{` and `}` are tokens of their own.
#[derive(Clone, Copy)]
pub(super) struct Lexer<'a> {
    data: &'a [u8],
    pub(super) pos: usize,
    pub(super) line: usize,
}

#[derive(Clone, Copy)]
pub(super) struct Tok<'a> {
    pub(super) text: &'a [u8],
    pub(super) line: usize,
}

impl<'a> Tok<'a> {
    pub(super) fn is(&self, word: &str) -> bool {
        self.text.eq_ignore_ascii_case(word.as_bytes())
    }

    pub(super) fn show(&self) -> String {
        let s = String::from_utf8_lossy(self.text);
        if s.chars().count() > 40 {
            let cut: String = s.chars().take(40).collect();
            format!("{cut:?}...")
        } else {
            format!("{s:?}")
        }
    }
}

impl<'a> Lexer<'a> {
    pub(super) fn new(data: &'a [u8]) -> Self {
        // A UTF-8 byte-order mark is not part of the first token.
        let pos = if data.starts_with(&[0xEF, 0xBB, 0xBF]) {
            3
        } else {
            0
        };
        Lexer { data, pos, line: 1 }
    }

    pub(super) fn next_tok(&mut self) -> Option<Tok<'a>> {
        let d = self.data;
        while self.pos < d.len() && is_space(d[self.pos]) {
            if d[self.pos] == b'\n' {
                self.line += 1;
            }
            self.pos += 1;
        }
        if self.pos >= d.len() {
            return None;
        }
        let start = self.pos;
        if d[start] == b'{' || d[start] == b'}' {
            self.pos += 1;
        } else {
            while self.pos < d.len()
                && !is_space(d[self.pos])
                && d[self.pos] != b'{'
                && d[self.pos] != b'}'
            {
                self.pos += 1;
            }
        }
        Some(Tok {
            text: &d[start..self.pos],
            line: self.line,
        })
    }

    pub(super) fn peek(&self) -> Option<Tok<'a>> {
        let mut c = *self;
        c.next_tok()
    }

    /// The next token, or an error saying what was expected at the end of the file.
    pub(super) fn need(&mut self, what: &str) -> Result<Tok<'a>, ParseError> {
        self.next_tok().ok_or_else(|| {
            ParseError::new(
                self.line,
                format!("unexpected end of file: expected {what}"),
            )
        })
    }

    pub(super) fn need_number(&mut self, what: &str) -> Result<f64, ParseError> {
        let t = self.need(what)?;
        parse_number(t.text)
            .ok_or_else(|| ParseError::new(t.line, format!("expected {what}, got {}", t.show())))
    }

    /// Skips to just after the end of the current line.
    pub(super) fn skip_line(&mut self) {
        let d = self.data;
        while self.pos < d.len() {
            let b = d[self.pos];
            self.pos += 1;
            if b == b'\n' {
                self.line += 1;
                return;
            }
        }
    }
}
