//! The MOTION section: one line of numbers per frame, parsed in parallel blocks and turned
//! into local quaternions and positions.

use glam::DQuat;
use rayon::prelude::*;

use super::header::Header;
use super::lexer::{is_space, Lexer, Tok};
use super::{Bvh, Channel, ParseError};
use crate::number::scan_token;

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

/// The sine and cosine of a channel's half angle, from `libm` (musl's algorithms in Rust)
/// rather than the platform's C library: the same bits on every target and CPU. With the
/// platform's, an optimised Windows build fused `sin` and `cos` into mingw's `sincos` and
/// its quaternions differed from Linux's (and from an unoptimised build) in the last bit.
#[inline]
fn half_angle_sin_cos(degrees: f64) -> (f64, f64) {
    libm::sincos(degrees * HALF_DEG)
}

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
                        let (s, c) = half_angle_sin_cos(v);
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

/// Lines between two looks at the Ctrl-C flag while the frame lines are located (a scan of
/// about a millisecond; the parse proper looks once per task).
const INTERRUPT_LINES: usize = 1 << 16;

/// Reads the frame lines after the header (the lexer stands just after `Frame Time:`) and
/// assembles the parsed file.
pub(super) fn parse_frames(data: &[u8], lx: &Lexer<'_>, h: Header) -> Result<Bvh, ParseError> {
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
        if number % INTERRUPT_LINES == 0 && crate::interrupt::requested() {
            // Ctrl-C (the binding raised the stop flag): the caller raises KeyboardInterrupt.
            return Err(ParseError::new(0, "interrupted"));
        }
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
    // could ask for gigabytes of identity rotations, so the bound is far lower: 2^20 values
    // (8 MiB, 262 144 frames of one joint). It was 2^24 (128 MiB from a 90-byte file) until
    // the fuzzer's allocation limit caught it.
    const MAX_VALUES: usize = 1 << 34;
    const MAX_VALUES_NO_CHANNELS: usize = 1 << 20;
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
    let stop = || {
        if crate::interrupt::requested() {
            return Err(ParseError::new(0, "interrupted"));
        }
        Ok(())
    };
    stop()?;
    let mut local_quat = zeros(quat_len)?;
    stop()?;
    let mut root_pos = zeros(t_count * 3)?;
    let mut local_pos = if with_local_pos {
        zeros(t_count * j_count * 3)?
    } else {
        Vec::new()
    };
    stop()?;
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
        if crate::interrupt::requested() {
            // Ctrl-C (the binding raised the stop flag): the caller raises KeyboardInterrupt.
            return Err(ParseError::new(0, "interrupted"));
        }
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
