//! The HIERARCHY section and the MOTION header (`Frames:`, `Frame Time:`): one handler per
//! keyword, over a [`HeaderParser`] that keeps the open joints.

use std::collections::HashSet;

use super::lexer::{Lexer, Tok};
use super::{Channel, ParseError};
use crate::number::parse_number;

pub(super) struct Header {
    pub(super) names: Vec<String>,
    pub(super) parents: Vec<i64>,
    pub(super) offsets: Vec<f64>,
    pub(super) end_site: Vec<bool>,
    pub(super) channels: Vec<Vec<Channel>>,
    pub(super) num_frames: usize,
    pub(super) frames_line: usize,
    pub(super) frame_time_line: usize,
    pub(super) frame_time: f64,
}

/// Reads the rest of a ROOT/JOINT line as the joint's name (tokens joined by one space).
fn joint_name<'a>(lx: &mut Lexer<'a>, kw: Tok<'a>) -> Result<String, ParseError> {
    let mut parts: Vec<String> = Vec::new();
    while let Some(t) = lx.peek() {
        if t.line != kw.line || t.text == b"{" || t.text == b"}" {
            break;
        }
        lx.next_tok();
        parts.push(String::from_utf8_lossy(t.text).into_owned());
    }
    if parts.is_empty() {
        return Err(ParseError::new(
            kw.line,
            format!("{} without a name", String::from_utf8_lossy(kw.text)),
        ));
    }
    Ok(parts.join(" "))
}

fn expect_open(lx: &mut Lexer<'_>, after: &str) -> Result<(), ParseError> {
    let t = lx.need("'{'")?;
    if t.text != b"{" {
        return Err(ParseError::new(
            t.line,
            format!("expected '{{' after {after}, got {}", t.show()),
        ));
    }
    Ok(())
}

/// `Frames: 12`, `Frames:12`, `Frames : 12` (with `word` = "Frames"); returns the number token.
fn keyword_value<'a>(
    lx: &mut Lexer<'a>,
    first: Tok<'a>,
    word: &str,
) -> Result<Tok<'a>, ParseError> {
    let w = word.len();
    let t = first.text;
    if t.len() > w + 1 && t[..w].eq_ignore_ascii_case(word.as_bytes()) && t[w] == b':' {
        return Ok(Tok {
            text: &t[w + 1..],
            line: first.line,
        });
    }
    if t.len() == w + 1 && t[..w].eq_ignore_ascii_case(word.as_bytes()) && t[w] == b':' {
        return lx.need(&format!("a number after '{word}:'"));
    }
    if t.eq_ignore_ascii_case(word.as_bytes()) {
        let c = lx.need(&format!("':' after '{word}'"))?;
        if c.text == b":" {
            return lx.need(&format!("a number after '{word}:'"));
        }
        if c.text.first() == Some(&b':') && c.text.len() > 1 {
            return Ok(Tok {
                text: &c.text[1..],
                line: c.line,
            });
        }
        return Err(ParseError::new(
            c.line,
            format!("expected ':' after '{word}', got {}", c.show()),
        ));
    }
    Err(ParseError::new(
        first.line,
        format!("expected '{word}:', got {}", first.show()),
    ))
}

/// The state of the HIERARCHY section while it is read.
struct HeaderParser<'l, 'a> {
    lx: &'l mut Lexer<'a>,
    h: Header,
    has_offset: Vec<bool>,
    /// The open joints, innermost last.
    stack: Vec<usize>,
    /// The line of each open `{`.
    open_line: Vec<usize>,
    /// Every joint name so far (End Site names avoid them).
    taken: HashSet<String>,
}

impl<'a> HeaderParser<'_, 'a> {
    /// The next token, or the error for a file that ends inside the hierarchy.
    fn next_or_eof(&mut self) -> Result<Tok<'a>, ParseError> {
        if let Some(t) = self.lx.next_tok() {
            return Ok(t);
        }
        let line = self.lx.line;
        Err(match self.open_line.last() {
            Some(&l) => ParseError::new(
                line,
                format!("unexpected end of file: the '{{' of line {l} is never closed"),
            ),
            None => ParseError::new(line, "unexpected end of file: expected 'MOTION'"),
        })
    }

    /// `ROOT name {` or `JOINT name {`.
    fn joint(&mut self, t: Tok<'a>) -> Result<(), ParseError> {
        let h = &mut self.h;
        let is_root = t.is("ROOT");
        if is_root && !self.stack.is_empty() {
            return Err(ParseError::new(t.line, "ROOT inside another joint"));
        }
        if is_root && !h.names.is_empty() {
            return Err(ParseError::new(
                t.line,
                "a second ROOT: only single-root hierarchies are supported",
            ));
        }
        if !is_root && self.stack.is_empty() {
            return Err(ParseError::new(
                t.line,
                if h.names.is_empty() {
                    "JOINT before any ROOT"
                } else {
                    "JOINT outside the ROOT's block"
                },
            ));
        }
        let name = joint_name(self.lx, t)?;
        expect_open(
            self.lx,
            &format!("{} {name}", String::from_utf8_lossy(t.text)),
        )?;
        self.taken.insert(name.clone());
        let parent = self.stack.last().map_or(-1, |&p| p as i64);
        h.names.push(name);
        h.parents.push(parent);
        h.offsets.extend_from_slice(&[0.0; 3]);
        h.end_site.push(false);
        h.channels.push(Vec::new());
        self.has_offset.push(false);
        self.stack.push(h.names.len() - 1);
        self.open_line.push(t.line);
        Ok(())
    }

    /// `End Site { OFFSET x y z }`: a joint of its own, named after its parent.
    fn end_site(&mut self, t: Tok<'a>) -> Result<(), ParseError> {
        let Some(&parent) = self.stack.last() else {
            return Err(ParseError::new(t.line, "End Site outside any joint"));
        };
        let lx = &mut *self.lx;
        let s = lx.need("'Site'")?;
        if !s.is("Site") {
            return Err(ParseError::new(
                s.line,
                format!("expected 'Site' after 'End', got {}", s.show()),
            ));
        }
        expect_open(lx, "End Site")?;
        let h = &mut self.h;
        let base = format!("{}_end", h.names[parent]);
        let mut name = base.clone();
        let mut k = 2;
        while self.taken.contains(&name) {
            name = format!("{base}{k}");
            k += 1;
        }
        let mut offset = [0.0; 3];
        let mut got_offset = false;
        loop {
            let b = lx.need("'}' closing the End Site")?;
            if b.text == b"}" {
                break;
            }
            if b.is("OFFSET") {
                for o in &mut offset {
                    *o = lx.need_number("3 numbers after OFFSET")?;
                }
                got_offset = true;
            } else {
                return Err(ParseError::new(
                    b.line,
                    format!("expected OFFSET or '}}' in an End Site, got {}", b.show()),
                ));
            }
        }
        if !got_offset {
            return Err(ParseError::new(t.line, "End Site without an OFFSET"));
        }
        self.taken.insert(name.clone());
        h.names.push(name);
        h.parents.push(parent as i64);
        h.offsets.extend_from_slice(&offset);
        h.end_site.push(true);
        h.channels.push(Vec::new());
        self.has_offset.push(true);
        Ok(())
    }

    /// `OFFSET x y z` of the innermost open joint.
    fn offset(&mut self, t: Tok<'a>) -> Result<(), ParseError> {
        let Some(&j) = self.stack.last() else {
            return Err(ParseError::new(t.line, "OFFSET outside any joint"));
        };
        if self.has_offset[j] {
            return Err(ParseError::new(
                t.line,
                format!("a second OFFSET for joint {:?}", self.h.names[j]),
            ));
        }
        for k in 0..3 {
            self.h.offsets[3 * j + k] = self.lx.need_number("3 numbers after OFFSET")?;
        }
        self.has_offset[j] = true;
        Ok(())
    }

    /// `CHANNELS n name...` of the innermost open joint.
    fn channels(&mut self, t: Tok<'a>) -> Result<(), ParseError> {
        let Some(&j) = self.stack.last() else {
            return Err(ParseError::new(t.line, "CHANNELS outside any joint"));
        };
        let h = &mut self.h;
        let lx = &mut *self.lx;
        if !h.channels[j].is_empty() {
            return Err(ParseError::new(
                t.line,
                format!("a second CHANNELS line for joint {:?}", h.names[j]),
            ));
        }
        let nt = lx.need("the number of channels")?;
        let n: usize = core::str::from_utf8(nt.text)
            .ok()
            .and_then(|s| s.parse().ok())
            .filter(|&n| n <= 64)
            .ok_or_else(|| {
                ParseError::new(
                    nt.line,
                    format!(
                        "expected the number of channels (0 to 64) after CHANNELS, got {}",
                        nt.show()
                    ),
                )
            })?;
        let mut chans = Vec::with_capacity(n);
        for i in 0..n {
            let c = lx.peek();
            match c.and_then(|c| Channel::parse(c.text).map(|ch| (c, ch))) {
                Some((_, ch)) => {
                    lx.next_tok();
                    chans.push(ch);
                }
                None => {
                    let (line, got) = match c {
                        Some(c) => (c.line, c.show()),
                        None => (lx.line, "the end of the file".to_string()),
                    };
                    return Err(ParseError::new(
                        line,
                        format!(
                            "CHANNELS {n} of joint {:?} lists {i} channel names, then {got} \
                             (expected Xposition ... Zrotation)",
                            h.names[j]
                        ),
                    ));
                }
            }
        }
        // One more channel name on the same line means the count is wrong.
        if let Some(c) = lx.peek() {
            if c.line == t.line && Channel::parse(c.text).is_some() {
                return Err(ParseError::new(
                    c.line,
                    format!("CHANNELS {n} is followed by more than {n} channel names"),
                ));
            }
        }
        h.channels[j] = chans;
        Ok(())
    }

    /// `}` closing the innermost open joint.
    fn close(&mut self, t: Tok<'a>) -> Result<(), ParseError> {
        if self.stack.pop().is_none() {
            return Err(ParseError::new(t.line, "'}' without a matching '{'"));
        }
        self.open_line.pop();
        Ok(())
    }

    /// `MOTION`: the hierarchy must be complete.
    fn motion(&self, t: Tok<'a>) -> Result<(), ParseError> {
        if let Some(&l) = self.open_line.last() {
            return Err(ParseError::new(
                t.line,
                format!("MOTION before the '{{' of line {l} is closed"),
            ));
        }
        if self.h.names.is_empty() {
            return Err(ParseError::new(t.line, "MOTION before any ROOT"));
        }
        Ok(())
    }

    /// `Frames: N` and `Frame Time: t`, ending their line; leaves the lexer at the first
    /// frame line.
    fn frames_and_time(&mut self) -> Result<(), ParseError> {
        let (lx, h) = (&mut *self.lx, &mut self.h);
        let ft = lx.need("'Frames:'")?;
        let nt = keyword_value(lx, ft, "Frames")?;
        h.frames_line = nt.line;
        h.num_frames = core::str::from_utf8(nt.text)
            .ok()
            .and_then(|s| s.parse::<usize>().ok())
            .ok_or_else(|| {
                ParseError::new(
                    nt.line,
                    format!("expected a whole number of frames, got {}", nt.show()),
                )
            })?;
        let f1 = lx.need("'Frame Time:'")?;
        if !f1.is("Frame") {
            return Err(ParseError::new(
                f1.line,
                format!("expected 'Frame Time:', got {}", f1.show()),
            ));
        }
        let f2 = lx.need("'Time:'")?;
        let vt = keyword_value(lx, f2, "Time")?;
        h.frame_time_line = vt.line;
        h.frame_time = parse_number(vt.text).filter(|&v| v > 0.0).ok_or_else(|| {
            ParseError::new(
                vt.line,
                format!("expected a positive frame time, got {}", vt.show()),
            )
        })?;
        // The frame time must end its line; frames start on the next one.
        if let Some(t) = lx.peek() {
            if t.line == vt.line {
                return Err(ParseError::new(
                    t.line,
                    format!("unexpected {} after the frame time", t.show()),
                ));
            }
        }
        lx.skip_line();
        Ok(())
    }
}

/// Reads everything up to the first frame line.
pub(super) fn parse_header(lx: &mut Lexer<'_>) -> Result<Header, ParseError> {
    let first = lx
        .next_tok()
        .ok_or_else(|| ParseError::new(0, "empty file: expected 'HIERARCHY'"))?;
    let mut pending = if first.is("HIERARCHY") {
        None
    } else if first.is("ROOT") {
        Some(first)
    } else {
        return Err(ParseError::new(
            first.line,
            format!("not a BVH file: expected 'HIERARCHY', got {}", first.show()),
        ));
    };
    let mut p = HeaderParser {
        lx,
        h: Header {
            names: Vec::new(),
            parents: Vec::new(),
            offsets: Vec::new(),
            end_site: Vec::new(),
            channels: Vec::new(),
            num_frames: 0,
            frames_line: 0,
            frame_time_line: 0,
            frame_time: 0.0,
        },
        has_offset: Vec::new(),
        stack: Vec::new(),
        open_line: Vec::new(),
        taken: HashSet::new(),
    };
    loop {
        let t = match pending.take() {
            Some(t) => t,
            None => p.next_or_eof()?,
        };
        if t.is("ROOT") || t.is("JOINT") {
            p.joint(t)?;
        } else if t.is("End") {
            p.end_site(t)?;
        } else if t.is("OFFSET") {
            p.offset(t)?;
        } else if t.is("CHANNELS") {
            p.channels(t)?;
        } else if t.text == b"}" {
            p.close(t)?;
        } else if t.is("MOTION") {
            p.motion(t)?;
            break;
        } else {
            return Err(ParseError::new(
                t.line,
                format!(
                    "unexpected {} (expected ROOT, JOINT, End Site, OFFSET, CHANNELS, '}}' or MOTION)",
                    t.show()
                ),
            ));
        }
    }
    p.frames_and_time()?;
    Ok(p.h)
}
