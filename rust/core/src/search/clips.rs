//! One search job over many clips: each clip's `p_t`, then the asked-for search, clips in
//! parallel (each search is parallel inside too). A clip that fails does not fail the others.

use rayon::prelude::*;

use super::{auto, evaluate, exact, grid, report, Auto, Exact, Found, GridAccel, GridFound};
use super::{Report, UpPoints};
use crate::error::Result;
use crate::yaw::Conventions;

/// The quaternion rows of one clip, flat, in either precision.
#[derive(Clone, Copy, Debug)]
pub enum Clip<'a> {
    F64(&'a [f64]),
    F32(&'a [f32]),
}

/// Which search a [`Job`] runs on every clip.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// [`grid()`] over a lattice of `samples` directions.
    Grid { samples: usize, accel: GridAccel },
    /// [`exact()`].
    Exact,
    /// [`auto`].
    Auto,
    /// [`report`].
    Report,
    /// [`evaluate`] of the job's `facing` axis.
    Score,
}

/// What to do with every clip.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Job {
    pub conv: Conventions,
    pub method: Method,
    /// The facing axis: the preferred sign of [`exact()`], the first rule of [`auto`], the
    /// direction [`Method::Score`] scores.
    pub facing: [f64; 3],
    /// The lateral axis: the second rule of [`auto`].
    pub lateral: [f64; 3],
    /// The threshold of [`auto`] (radians).
    pub min_clearance: f64,
}

/// The answer for one clip, one variant per [`Method`].
#[derive(Clone, Debug, PartialEq)]
pub enum ClipResult {
    Grid(GridFound),
    Exact(Exact),
    Auto(Auto),
    Report(Box<Report>),
    Score(Found),
}

/// Runs `job` on one clip.
///
/// # Errors
/// As [`UpPoints::from_quat`] and the search the job asks for.
pub fn search_clip(clip: &Clip<'_>, job: &Job) -> Result<ClipResult> {
    let p = match *clip {
        Clip::F64(s) => UpPoints::from_quat(s, job.conv)?,
        Clip::F32(s) => UpPoints::from_quat(s, job.conv)?,
    };
    Ok(match job.method {
        Method::Grid { samples, accel } => ClipResult::Grid(grid(&p, samples, accel)?),
        Method::Exact => ClipResult::Exact(exact(&p, [job.facing, job.lateral])?),
        Method::Auto => ClipResult::Auto(auto(&p, job.facing, job.lateral, job.min_clearance)?),
        Method::Report => ClipResult::Report(Box::new(report(
            &p,
            job.facing,
            job.lateral,
            job.min_clearance,
        )?)),
        Method::Score => ClipResult::Score(evaluate(&p, job.facing)?),
    })
}

/// Runs `job` on every clip, clips in parallel (one clip per task); the answers are in the
/// order of `clips`, each clip's own error in its place.
#[must_use]
pub fn search_clips(clips: &[Clip<'_>], job: &Job) -> Vec<Result<ClipResult>> {
    if clips.len() == 1 {
        return vec![search_clip(&clips[0], job)];
    }
    clips
        .par_iter()
        .with_max_len(1)
        .map(|c| search_clip(c, job))
        .collect()
}
