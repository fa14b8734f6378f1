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

mod frames;
mod header;
mod lexer;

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

/// Parses a whole BVH file held in memory.
///
/// # Errors
/// A [`ParseError`] with the 1-based line number of the first problem: unknown keywords,
/// unbalanced braces, bad numbers, frame lines with the wrong count of numbers, fewer or
/// more frame lines than `Frames:` declares. When several frame lines are bad, the first one
/// is reported whatever the number of threads.
pub fn parse(data: &[u8]) -> Result<Bvh, ParseError> {
    let mut lx = lexer::Lexer::new(data);
    let h = header::parse_header(&mut lx)?;
    frames::parse_frames(data, &lx, h)
}

#[cfg(test)]
mod tests;
