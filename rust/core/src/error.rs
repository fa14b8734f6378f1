//! The one error type of the core. The binding maps it to Python exceptions in one place.

use core::fmt;

/// What was wrong with one row of an input batch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RowProblem {
    /// The quaternion has zero norm.
    ZeroNorm,
    /// The row holds NaN or infinity.
    NonFinite,
}

/// Errors returned by the core. Every user-controlled failure is one of these; nothing panics.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Error {
    /// Row `row` (flat index into the batch) of input `arg` is unusable.
    BadRow {
        arg: &'static str,
        row: usize,
        problem: RowProblem,
    },
    /// A direction vector of zero length, or with NaN/infinite components.
    BadDirection(String),
    /// Buffer lengths that do not fit together.
    Shape(String),
    /// An input that cannot be processed (for example an empty clip).
    Invalid(String),
    /// The call was stopped by [`crate::interrupt::request`] (Ctrl-C in the binding).
    Interrupted,
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::BadRow { arg, row, problem } => match problem {
                RowProblem::ZeroNorm => write!(f, "{arg}[{row}] has zero norm"),
                RowProblem::NonFinite => write!(f, "{arg}[{row}] is not finite (NaN or infinity)"),
            },
            Error::BadDirection(m) | Error::Shape(m) | Error::Invalid(m) => f.write_str(m),
            Error::Interrupted => f.write_str("interrupted"),
        }
    }
}

impl std::error::Error for Error {}

/// Result alias of the core.
pub type Result<T> = core::result::Result<T, Error>;

/// A [`Error::Shape`] unless the buffer `what` holds the `expected` number of values.
pub(crate) fn check_len(what: &str, got: usize, expected: usize) -> Result<()> {
    if got == expected {
        Ok(())
    } else {
        Err(Error::Shape(format!(
            "`{what}` holds {got} values where {expected} were expected"
        )))
    }
}
