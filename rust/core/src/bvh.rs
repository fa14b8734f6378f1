//! A BVH (Biovision Hierarchy) parser that goes straight to quaternions.
//!
//! [`parse`] reads the whole file (as bytes) and returns the joint table, the frame time and,
//! per frame, every joint's local rotation as a unit quaternion (x, y, z, w) plus the root's
//! position. Supported: any hierarchy (one ROOT), any rotation channel order per joint
//! (applied intrinsically in the order listed, angles in degrees), any number of rotation
//! and position channels per joint (3- and 6-channel joints, position channels on non-root
//! joints too), `End Site` blocks, CRLF/LF line ends and tabs.
//!
//! Conventions:
//! - channels `Zrotation Xrotation Yrotation` with angles (a, b, c) give
//!   `q = Rz(a) * Rx(b) * Ry(c)`: the rotation of the joint frame relative to its parent,
//!   applied to a vector as `v' = q v`.
//! - a joint's position channels *replace* the matching components of its OFFSET (as
//!   bvhio, pybvh and Blender read them); components without a channel keep the OFFSET
//!   value. The root's position is therefore the channel values, or its OFFSET when it has
//!   no position channels.
//! - End Sites become joints of their own (no channels, so the identity rotation), named
//!   `<parent>_end` (`<parent>_end2`, ... when a joint has several), flagged in
//!   [`Bvh::end_site`].
//!
//! Frames are parsed in parallel (rayon) once their lines are located; the result does not
//! depend on the number of threads. Every problem with the file's content is a
//! [`ParseError`] carrying the 1-based line number; nothing panics on file content.

use core::fmt;
use std::collections::HashSet;

use glam::{DQuat, DVec3};
use rayon::prelude::*;

use crate::number::{parse_number, scan_token};

/// A problem with the content of a BVH file, at a 1-based line (0: the file as a whole).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParseError {
    /// 1-based line number of the problem; 0 when it concerns no particular line.
    pub line: usize,
    /// What is wrong, without the line number.
    pub message: String,
}

impl ParseError {
    fn new(line: usize, message: impl Into<String>) -> Self {
        ParseError {
            line,
            message: message.into(),
        }
    }
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            f.write_str(&self.message)
        } else {
            write!(f, "line {}: {}", self.line, self.message)
        }
    }
}

impl std::error::Error for ParseError {}

/// One channel of a joint: a position or rotation about/along axis 0 (X), 1 (Y) or 2 (Z).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// `Xposition`, `Yposition`, `Zposition`.
    Position(u8),
    /// `Xrotation`, `Yrotation`, `Zrotation` (degrees).
    Rotation(u8),
}

impl Channel {
    /// The channel's name as written in BVH files (`"Zrotation"`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Channel::Position(0) => "Xposition",
            Channel::Position(1) => "Yposition",
            Channel::Position(_) => "Zposition",
            Channel::Rotation(0) => "Xrotation",
            Channel::Rotation(1) => "Yrotation",
            Channel::Rotation(_) => "Zrotation",
        }
    }

    fn parse(tok: &[u8]) -> Option<Channel> {
        if tok.len() != 9 {
            return None;
        }
        let axis = match tok[0].to_ascii_lowercase() {
            b'x' => 0,
            b'y' => 1,
            b'z' => 2,
            _ => return None,
        };
        let rest = &tok[1..];
        if rest.eq_ignore_ascii_case(b"position") {
            Some(Channel::Position(axis))
        } else if rest.eq_ignore_ascii_case(b"rotation") {
            Some(Channel::Rotation(axis))
        } else {
            None
        }
    }
}

/// A parsed BVH file. Joints are in file order (parents before children); joint 0 is the root.
#[derive(Clone, Debug, PartialEq)]
pub struct Bvh {
    /// Joint names (End Sites: `<parent>_end`).
    pub names: Vec<String>,
    /// Parent index per joint; -1 for the root.
    pub parents: Vec<i64>,
    /// OFFSET per joint, rows of 3, in the file's units.
    pub offsets: Vec<f64>,
    /// `true` for joints that come from an `End Site` block.
    pub end_site: Vec<bool>,
    /// The channels of each joint in file order.
    pub channels: Vec<Vec<Channel>>,
    /// Seconds per frame (`Frame Time:`).
    pub frame_time: f64,
    /// Number of frames T.
    pub num_frames: usize,
    /// Root position per frame, rows of 3 (T x 3).
    pub root_pos: Vec<f64>,
    /// Local rotation per frame and joint, (x, y, z, w), T x J x 4; joint 0 is the root's
    /// rotation in the world.
    pub local_quat: Vec<f64>,
    /// Per-frame translation of every joint in its parent's frame (T x J x 3), present only
    /// when a joint other than the root has position channels; empty otherwise.
    pub local_pos: Vec<f64>,
}

impl Bvh {
    /// Number of joints J (End Sites included).
    #[must_use]
    pub fn num_joints(&self) -> usize {
        self.names.len()
    }

    /// Number of numbers per frame line.
    #[must_use]
    pub fn num_channels(&self) -> usize {
        self.channels.iter().map(Vec::len).sum()
    }
}

// --------------------------------------------------------------------------- lexer

/// Whitespace: space, tab, CR, LF and every other ASCII control character.
#[inline(always)]
fn is_space(b: u8) -> bool {
    b <= b' '
}

/// Whitespace-separated tokens with their line numbers; `{` and `}` are tokens of their own.
#[derive(Clone, Copy)]
struct Lexer<'a> {
    data: &'a [u8],
    pos: usize,
    line: usize,
}

#[derive(Clone, Copy)]
struct Tok<'a> {
    text: &'a [u8],
    line: usize,
}

impl<'a> Tok<'a> {
    fn is(&self, word: &str) -> bool {
        self.text.eq_ignore_ascii_case(word.as_bytes())
    }

    fn show(&self) -> String {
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
    fn new(data: &'a [u8]) -> Self {
        // A UTF-8 byte-order mark is not part of the first token.
        let pos = if data.starts_with(&[0xEF, 0xBB, 0xBF]) {
            3
        } else {
            0
        };
        Lexer { data, pos, line: 1 }
    }

    fn next_tok(&mut self) -> Option<Tok<'a>> {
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

    fn peek(&self) -> Option<Tok<'a>> {
        let mut c = *self;
        c.next_tok()
    }

    /// The next token, or an error saying what was expected at the end of the file.
    fn need(&mut self, what: &str) -> Result<Tok<'a>, ParseError> {
        self.next_tok().ok_or_else(|| {
            ParseError::new(
                self.line,
                format!("unexpected end of file: expected {what}"),
            )
        })
    }

    fn need_number(&mut self, what: &str) -> Result<f64, ParseError> {
        let t = self.need(what)?;
        parse_number(t.text)
            .ok_or_else(|| ParseError::new(t.line, format!("expected {what}, got {}", t.show())))
    }

    /// Skips to just after the end of the current line.
    fn skip_line(&mut self) {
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

// --------------------------------------------------------------------------- hierarchy

struct Header {
    names: Vec<String>,
    parents: Vec<i64>,
    offsets: Vec<f64>,
    end_site: Vec<bool>,
    channels: Vec<Vec<Channel>>,
    num_frames: usize,
    frames_line: usize,
    frame_time_line: usize,
    frame_time: f64,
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

fn parse_header(lx: &mut Lexer<'_>) -> Result<Header, ParseError> {
    let mut h = Header {
        names: Vec::new(),
        parents: Vec::new(),
        offsets: Vec::new(),
        end_site: Vec::new(),
        channels: Vec::new(),
        num_frames: 0,
        frames_line: 0,
        frame_time_line: 0,
        frame_time: 0.0,
    };
    let mut has_offset: Vec<bool> = Vec::new();
    let mut stack: Vec<usize> = Vec::new();
    let mut open_line: Vec<usize> = Vec::new();
    let mut taken: HashSet<String> = HashSet::new();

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

    loop {
        let t = match pending.take() {
            Some(t) => t,
            None => match lx.next_tok() {
                Some(t) => t,
                None => {
                    let line = lx.line;
                    return Err(match open_line.last() {
                        Some(&l) => ParseError::new(
                            line,
                            format!("unexpected end of file: the '{{' of line {l} is never closed"),
                        ),
                        None => ParseError::new(line, "unexpected end of file: expected 'MOTION'"),
                    });
                }
            },
        };
        if t.is("ROOT") || t.is("JOINT") {
            let is_root = t.is("ROOT");
            if is_root && !stack.is_empty() {
                return Err(ParseError::new(t.line, "ROOT inside another joint"));
            }
            if is_root && !h.names.is_empty() {
                return Err(ParseError::new(
                    t.line,
                    "a second ROOT: only single-root hierarchies are supported",
                ));
            }
            if !is_root && stack.is_empty() {
                return Err(ParseError::new(
                    t.line,
                    if h.names.is_empty() {
                        "JOINT before any ROOT"
                    } else {
                        "JOINT outside the ROOT's block"
                    },
                ));
            }
            let name = joint_name(lx, t)?;
            expect_open(lx, &format!("{} {name}", String::from_utf8_lossy(t.text)))?;
            taken.insert(name.clone());
            let parent = stack.last().map_or(-1, |&p| p as i64);
            h.names.push(name);
            h.parents.push(parent);
            h.offsets.extend_from_slice(&[0.0; 3]);
            h.end_site.push(false);
            h.channels.push(Vec::new());
            has_offset.push(false);
            stack.push(h.names.len() - 1);
            open_line.push(t.line);
        } else if t.is("End") {
            let Some(&parent) = stack.last() else {
                return Err(ParseError::new(t.line, "End Site outside any joint"));
            };
            let s = lx.need("'Site'")?;
            if !s.is("Site") {
                return Err(ParseError::new(
                    s.line,
                    format!("expected 'Site' after 'End', got {}", s.show()),
                ));
            }
            expect_open(lx, "End Site")?;
            let base = format!("{}_end", h.names[parent]);
            let mut name = base.clone();
            let mut k = 2;
            while taken.contains(&name) {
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
            taken.insert(name.clone());
            h.names.push(name);
            h.parents.push(parent as i64);
            h.offsets.extend_from_slice(&offset);
            h.end_site.push(true);
            h.channels.push(Vec::new());
            has_offset.push(true);
        } else if t.is("OFFSET") {
            let Some(&j) = stack.last() else {
                return Err(ParseError::new(t.line, "OFFSET outside any joint"));
            };
            if has_offset[j] {
                return Err(ParseError::new(
                    t.line,
                    format!("a second OFFSET for joint {:?}", h.names[j]),
                ));
            }
            for k in 0..3 {
                h.offsets[3 * j + k] = lx.need_number("3 numbers after OFFSET")?;
            }
            has_offset[j] = true;
        } else if t.is("CHANNELS") {
            let Some(&j) = stack.last() else {
                return Err(ParseError::new(t.line, "CHANNELS outside any joint"));
            };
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
        } else if t.text == b"}" {
            if stack.pop().is_none() {
                return Err(ParseError::new(t.line, "'}' without a matching '{'"));
            }
            open_line.pop();
        } else if t.is("MOTION") {
            if let Some(&l) = open_line.last() {
                return Err(ParseError::new(
                    t.line,
                    format!("MOTION before the '{{' of line {l} is closed"),
                ));
            }
            if h.names.is_empty() {
                return Err(ParseError::new(t.line, "MOTION before any ROOT"));
            }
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

    // MOTION / Frames: N / Frame Time: t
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
    Ok(h)
}

// --------------------------------------------------------------------------- frames

/// What each joint reads from a frame line, precomputed once.
struct Plan {
    /// Per joint: (first column, channels).
    cols: Vec<(usize, Vec<Channel>)>,
    offsets: Vec<[f64; 3]>,
    ncols: usize,
    with_local_pos: bool,
}

/// Degrees to half-angle radians.
const HALF_DEG: f64 = core::f64::consts::PI / 360.0;

impl Plan {
    /// Writes one frame: `vals` (the numbers of the line) into the output rows.
    #[inline]
    fn frame(&self, vals: &[f64], quat: &mut [f64], root: &mut [f64], lpos: &mut [f64]) {
        for (j, (c0, chans)) in self.cols.iter().enumerate() {
            let mut q = DQuat::IDENTITY;
            let mut p = self.offsets[j];
            for (k, ch) in chans.iter().enumerate() {
                let v = vals[c0 + k];
                match *ch {
                    Channel::Rotation(a) => {
                        let (s, c) = (v * HALF_DEG).sin_cos();
                        let r = match a {
                            0 => DQuat::from_xyzw(s, 0.0, 0.0, c),
                            1 => DQuat::from_xyzw(0.0, s, 0.0, c),
                            _ => DQuat::from_xyzw(0.0, 0.0, s, c),
                        };
                        q *= r;
                    }
                    Channel::Position(a) => p[a as usize] = v,
                }
            }
            // Products of unit quaternions drift by ~1e-16; renormalise for a clean unit row.
            if chans.len() > 1 {
                q = q.normalize();
            }
            quat[4 * j..4 * j + 4].copy_from_slice(&[q.x, q.y, q.z, q.w]);
            if j == 0 {
                root.copy_from_slice(&p);
            }
            if self.with_local_pos {
                lpos[3 * j..3 * j + 3].copy_from_slice(&p);
            }
        }
    }
}

/// The position of one frame's line in the data.
#[derive(Clone, Copy)]
struct Line {
    start: usize,
    end: usize,
    number: usize,
}

/// Parses one frame line into `vals`: an error for a bad token or a count of numbers other
/// than `vals.len()`.
#[inline]
fn parse_line(text: &[u8], line: usize, vals: &mut [f64]) -> Result<(), ParseError> {
    let n = vals.len();
    let mut count = 0usize;
    let mut i = 0usize;
    let len = text.len();
    while i < len {
        if text[i] <= b' ' {
            i += 1;
            continue;
        }
        let s = i;
        let (end, v) = scan_token(text, s);
        i = end;
        if count < n {
            match v {
                Some(v) => vals[count] = v,
                None => {
                    let t = Tok {
                        text: &text[s..end],
                        line,
                    };
                    return Err(ParseError::new(
                        line,
                        format!("bad number {} (value {} of {n})", t.show(), count + 1),
                    ));
                }
            }
        }
        count += 1;
    }
    if count != n {
        return Err(ParseError::new(
            line,
            format!("expected {n} numbers, got {count}"),
        ));
    }
    Ok(())
}

fn is_blank(text: &[u8]) -> bool {
    text.iter().all(|&b| is_space(b))
}

/// Frames per parallel task.
const FRAMES_PER_TASK: usize = 64;

/// Parses a whole BVH file held in memory.
///
/// # Errors
/// A [`ParseError`] with the 1-based line number of the first problem: unknown keywords,
/// unbalanced braces, bad numbers, frame lines with the wrong count of numbers, fewer or
/// more frame lines than `Frames:` declares. When several frame lines are bad, the first one
/// is reported whatever the number of threads.
pub fn parse(data: &[u8]) -> Result<Bvh, ParseError> {
    let mut lx = Lexer::new(data);
    let h = parse_header(&mut lx)?;
    let j_count = h.names.len();

    // Plan the columns.
    let mut cols = Vec::with_capacity(j_count);
    let mut c0 = 0usize;
    for ch in &h.channels {
        cols.push((c0, ch.clone()));
        c0 += ch.len();
    }
    let with_local_pos = h
        .channels
        .iter()
        .skip(1)
        .any(|c| c.iter().any(|x| matches!(x, Channel::Position(_))));
    let offsets: Vec<[f64; 3]> = h
        .offsets
        .chunks_exact(3)
        .map(|o| [o[0], o[1], o[2]])
        .collect();
    let plan = Plan {
        cols,
        offsets,
        ncols: c0,
        with_local_pos,
    };

    // Locate the frame lines (non-blank lines after `Frame Time:`).
    let t_count = h.num_frames;
    let mut lines: Vec<Line> = Vec::with_capacity(t_count.min(data.len() / 2 + 1));
    let mut pos = lx.pos;
    let mut number = lx.line;
    let mut last_line = h.frame_time_line;
    // A frame count that does not match is reported only if the frame lines before it are
    // fine, so the error is always the first bad line of the file.
    let mut count_error: Option<ParseError> = None;
    while pos < data.len() {
        let end = data[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(data.len(), |k| pos + k);
        let text = &data[pos..end];
        if !is_blank(text) {
            if lines.len() == t_count {
                count_error = Some(ParseError::new(
                    number,
                    format!(
                        "more frame lines than the {t_count} declared by 'Frames:' on line {}",
                        h.frames_line
                    ),
                ));
                break;
            }
            lines.push(Line {
                start: pos,
                end,
                number,
            });
        }
        last_line = number;
        pos = end + 1;
        number += 1;
    }
    if lines.len() < t_count && plan.ncols > 0 {
        count_error = Some(ParseError::new(
            last_line,
            format!(
                "the file ends after {} of the {t_count} frames declared by 'Frames:' on line {} \
                 (truncated?)",
                lines.len(),
                h.frames_line
            ),
        ));
    }
    // With a count error, only the lines present are parsed (for an earlier bad line).
    let t_count = if count_error.is_some() {
        lines.len()
    } else {
        t_count
    };

    // Without channels no line has to exist per frame: bound what `Frames:` may ask for.
    // With channels the frame lines bound it (the file holds them); without, a tiny file
    // could ask for gigabytes of identity rotations, so the bound is far lower.
    const MAX_VALUES: usize = 1 << 34;
    const MAX_VALUES_NO_CHANNELS: usize = 1 << 24;
    let max_values = if plan.ncols == 0 {
        MAX_VALUES_NO_CHANNELS
    } else {
        MAX_VALUES
    };
    let quat_len = t_count
        .checked_mul(j_count)
        .and_then(|n| n.checked_mul(4))
        .filter(|&n| n <= max_values)
        .ok_or_else(|| {
            ParseError::new(
                h.frames_line,
                format!("{t_count} frames of {j_count} joints is too large to hold in memory"),
            )
        })?;

    // Parse and convert, in parallel over blocks of frames.
    // Fallible allocations: a `Frames:` count too large for this machine is an error, not an
    // abort of the process.
    let zeros = |n: usize| -> Result<Vec<f64>, ParseError> {
        let mut v = Vec::new();
        v.try_reserve_exact(n).map_err(|_| {
            ParseError::new(
                h.frames_line,
                format!("{t_count} frames of {j_count} joints is too large to hold in memory"),
            )
        })?;
        v.resize(n, 0.0);
        Ok(v)
    };
    let mut local_quat = zeros(quat_len)?;
    let mut root_pos = zeros(t_count * 3)?;
    let mut local_pos = if with_local_pos {
        zeros(t_count * j_count * 3)?
    } else {
        Vec::new()
    };
    let lpos_stride = if with_local_pos { j_count * 3 } else { 0 };
    let no_channels = plan.ncols == 0;

    let mut tasks = Vec::with_capacity(t_count.div_ceil(FRAMES_PER_TASK));
    {
        let (mut q, mut r, mut l) = (
            local_quat.as_mut_slice(),
            root_pos.as_mut_slice(),
            local_pos.as_mut_slice(),
        );
        let mut f0 = 0;
        while f0 < t_count {
            let n = FRAMES_PER_TASK.min(t_count - f0);
            let (qa, qb) = q.split_at_mut(n * j_count * 4);
            let (ra, rb) = r.split_at_mut(n * 3);
            let (la, lb) = l.split_at_mut(n * lpos_stride);
            tasks.push((f0, n, qa, ra, la));
            (q, r, l) = (qb, rb, lb);
            f0 += n;
        }
    }
    let run = |(f0, n, q, r, l): (usize, usize, &mut [f64], &mut [f64], &mut [f64])| {
        let mut vals = vec![0.0f64; plan.ncols];
        for i in 0..n {
            if !no_channels {
                let ln = lines[f0 + i];
                parse_line(&data[ln.start..ln.end], ln.number, &mut vals)?;
            }
            plan.frame(
                &vals,
                &mut q[i * j_count * 4..(i + 1) * j_count * 4],
                &mut r[i * 3..i * 3 + 3],
                &mut l[i * lpos_stride..(i + 1) * lpos_stride],
            );
        }
        Ok(())
    };
    let first_error = if tasks.len() <= 1 {
        tasks.into_iter().map(run).find_map(Result::err)
    } else {
        tasks
            .into_par_iter()
            .map(run)
            .filter_map(Result::err)
            .min_by_key(|e: &ParseError| e.line)
    };
    if let Some(e) = first_error.or(count_error) {
        return Err(e);
    }

    Ok(Bvh {
        names: h.names,
        parents: h.parents,
        offsets: h.offsets,
        end_site: h.end_site,
        channels: h.channels,
        frame_time: h.frame_time,
        num_frames: t_count,
        root_pos,
        local_quat,
        local_pos,
    })
}

/// The local rotation given by rotation channels `(axis, degrees)` applied in order
/// (intrinsic): `R(c1) * R(c2) * ...`. Exposed for tests and for writers.
#[must_use]
pub fn euler_to_quat(rotations: &[(u8, f64)]) -> [f64; 4] {
    let mut q = DQuat::IDENTITY;
    for &(a, deg) in rotations {
        let axis = match a {
            0 => DVec3::X,
            1 => DVec3::Y,
            _ => DVec3::Z,
        };
        q *= DQuat::from_axis_angle(axis, deg.to_radians());
    }
    [q.x, q.y, q.z, q.w]
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = "HIERARCHY\nROOT Hips\n{\n  OFFSET 1 2 3\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n  JOINT Chest\n  {\n    OFFSET 0 10 0\n    CHANNELS 3 Xrotation Yrotation Zrotation\n    End Site\n    {\n      OFFSET 0 5 0\n    }\n  }\n}\nMOTION\nFrames: 2\nFrame Time: 0.5\n1 2 3 90 0 0 0 0 0\n4 5 6 0 90 0 0 0 45\n";

    fn close(a: &[f64], b: &[f64]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn small_file() {
        let b = parse(SMALL.as_bytes()).unwrap();
        assert_eq!(b.names, ["Hips", "Chest", "Chest_end"]);
        assert_eq!(b.parents, [-1, 0, 1]);
        assert_eq!(b.end_site, [false, false, true]);
        assert_eq!(b.num_frames, 2);
        assert_eq!(b.frame_time, 0.5);
        assert_eq!(b.root_pos, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let s = (0.5f64).sqrt();
        assert!(close(&b.local_quat[0..4], &[0.0, 0.0, s, s]));
        assert!(close(&b.local_quat[12..16], &[s, 0.0, 0.0, s]));
        let (s8, c8) = (core::f64::consts::PI / 8.0).sin_cos();
        assert!(close(&b.local_quat[16..20], &[0.0, 0.0, s8, c8]));
        assert!(close(&b.local_quat[20..24], &[0.0, 0.0, 0.0, 1.0]));
        assert!(b.local_pos.is_empty());
    }

    #[test]
    fn intrinsic_order() {
        // Z then X: Rz(90) * Rx(90).
        let q = euler_to_quat(&[(2, 90.0), (0, 90.0)]);
        let e = DQuat::from_rotation_z(core::f64::consts::FRAC_PI_2)
            * DQuat::from_rotation_x(core::f64::consts::FRAC_PI_2);
        assert!(close(&q, &[e.x, e.y, e.z, e.w]));
    }

    #[test]
    fn crlf_tabs_and_glued_braces() {
        let s = SMALL.replace('\n', "\r\n").replace("  ", "\t");
        let a = parse(s.as_bytes()).unwrap();
        let b = parse(SMALL.as_bytes()).unwrap();
        assert_eq!(a, b);
        let g = SMALL
            .replace("Hips\n{", "Hips{")
            .replace("Frames: 2", "Frames:2");
        assert_eq!(parse(g.as_bytes()).unwrap(), b);
    }

    #[test]
    fn position_channels_on_joints() {
        let s = SMALL.replace(
            "CHANNELS 3 Xrotation Yrotation Zrotation",
            "CHANNELS 4 Yposition Xrotation Yrotation Zrotation",
        );
        let s = s.replace(
            "1 2 3 90 0 0 0 0 0\n4 5 6 0 90 0 0 0 45\n",
            "1 2 3 90 0 0 7 0 0 0\n4 5 6 0 90 0 8 0 0 45\n",
        );
        let b = parse(s.as_bytes()).unwrap();
        assert_eq!(b.local_pos.len(), 2 * 3 * 3);
        assert_eq!(&b.local_pos[3..6], &[0.0, 7.0, 0.0]);
        assert_eq!(&b.local_pos[12..15], &[0.0, 8.0, 0.0]);
        assert_eq!(&b.local_pos[6..9], &[0.0, 5.0, 0.0]);
    }

    fn err(s: &str) -> ParseError {
        parse(s.as_bytes()).unwrap_err()
    }

    #[test]
    fn errors_carry_lines() {
        let e = err(&SMALL.replace("4 5 6 0 90 0 0 0 45\n", "4 5 6 0 90 0 0 0\n"));
        assert_eq!(e.line, 20);
        assert_eq!(e.message, "expected 9 numbers, got 8");
        let e = err(&SMALL.replace("4 5 6 0 90", "4 5 x6 0 90"));
        assert_eq!(e.line, 20);
        assert!(e.message.contains("bad number \"x6\""), "{}", e.message);
        let e = err(&SMALL.replace("4 5 6 0 90 0 0 0 45\n", ""));
        assert_eq!(e.line, 19);
        assert!(e.message.contains("truncated"), "{}", e.message);
        let e = err(&SMALL.replace("CHANNELS 3", "CHANNELS 2"));
        assert_eq!(e.line, 9);
        let e = err(&SMALL.replace("CHANNELS 3", "CHANNELS 4"));
        assert_eq!(e.line, 10);
        let e = err(&SMALL.replace("OFFSET 0 10 0", "OFFSET 0 1O 0"));
        assert_eq!(e.line, 8);
        let e = err(&SMALL.replace("Frame Time: 0.5", "Frame Time: 0"));
        assert_eq!(e.line, 18);
        let e = err(&SMALL.replace("  }\n}\nMOTION", "  }\nMOTION"));
        assert_eq!(e.line, 15);
        let e = err(&format!("{SMALL}1 2 3 4 5 6 7 8 9\n"));
        assert_eq!(e.line, 21);
        let e = err(&SMALL.replace("\n4 5 6 0 90 0 0 0 45\n", ""));
        assert_eq!(e.line, 19);
        let e = err(&SMALL.replace("1 2 3 90 0 0 0 0 0\n4 5 6 0 90 0 0 0 45\n", ""));
        assert_eq!(e.line, 18);
        let e = err(&SMALL[..SMALL.len() - 8]);
        assert_eq!(e.line, 20);
        assert_eq!(err("").line, 0);
        assert_eq!(err("hello").line, 1);
        let e = err(&SMALL.replace("1 2 3 90", "1 2 nan 90"));
        assert_eq!(e.line, 19);
    }

    #[test]
    fn absurd_frame_counts_are_errors() {
        let s = "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\nFrames: 99999999999999999\nFrame Time: 0.1\n";
        let e = err(s);
        assert_eq!(e.line, 8);
        assert!(e.message.contains("too large"), "{}", e.message);
        let e = err("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\nFrames: -3\nFrame Time: 0.1\n");
        assert_eq!(e.line, 8);
        let ok = parse(s.replace("99999999999999999", "3").as_bytes()).unwrap();
        assert_eq!(ok.local_quat, [0.0, 0.0, 0.0, 1.0].repeat(3));
        // A 90-byte file must not allocate (and fill) gigabytes of identity rotations.
        let e = err(&s.replace("99999999999999999", "1000000000"));
        assert_eq!(e.line, 8);
        assert!(e.message.contains("too large"), "{}", e.message);
    }

    #[test]
    fn bad_line_before_a_count_error_comes_first() {
        // Truncated file whose first frame line is bad: the bad line is the first problem.
        let e = err(&SMALL.replace("1 2 3 90 0 0 0 0 0\n4 5 6 0 90 0 0 0 45\n", "1 2 x\n"));
        assert_eq!(e.line, 19);
        assert!(e.message.contains("bad number"), "{}", e.message);
        // One line too many, after a line with too few numbers.
        let e = err(&SMALL.replace("4 5 6 0 90 0 0 0 45\n", "4 5 6\n7 8 9 1 2 3 4 5 6\n"));
        assert_eq!(e.line, 20);
        assert_eq!(e.message, "expected 9 numbers, got 3");
    }

    #[test]
    fn first_bad_line_whatever_the_threads() {
        let mut s = String::from(SMALL.split("Frames").next().unwrap());
        let t = 5000;
        s.push_str(&format!("Frames: {t}\nFrame Time: 0.01\n"));
        for i in 0..t {
            if i == 3001 || i == 4500 {
                s.push_str("1 2 3\n");
            } else {
                s.push_str("1 2 3 4 5 6 7 8 9\n");
            }
        }
        let e = err(&s);
        assert_eq!(e.line, 18 + 3001 + 1);
    }
}
