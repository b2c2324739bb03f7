//! The crate's one error type.
//!
//! Written out by hand rather than with `thiserror` (the workspace's rule for
//! library errors) because the crate builds as `no_std` (without its `std`
//! feature) and has no other dependency but `heapless`: `Display` and `core::error::Error` are a few
//! lines each here.

use core::fmt;

/// Why a scheduler input was rejected.
///
/// Every variant is a problem with what the host supplied (configuration
/// set, error table, parameters) or with the order of calls; the scheduler
/// has no runtime failure of its own.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum SchedError {
    /// Image width or height is zero.
    EmptyImage,
    /// No levels of detail were given.
    NoLevels,
    /// More than [`MAX_LEVELS`](crate::MAX_LEVELS) levels.
    TooManyLevels,
    /// A level has zero cells.
    ZeroCells {
        /// The level.
        level: u8,
    },
    /// A level has more cells than the level before it (levels must
    /// coarsen as the index grows).
    LevelsNotCoarsening {
        /// The level.
        level: u8,
    },
    /// No configurations were given.
    EmptyConfigSet,
    /// More than [`MAX_CONFIGS`](crate::MAX_CONFIGS) configurations.
    TooManyConfigs,
    /// A configuration names a level that does not exist.
    UnknownLevel {
        /// The level.
        level: u8,
    },
    /// A configuration has block size 0.
    InvalidBlock {
        /// The level.
        level: u8,
        /// The block.
        block: u8,
    },
    /// The same (level, block) appears twice.
    DuplicateConfig {
        /// The level.
        level: u8,
        /// The block.
        block: u8,
    },
    /// A configuration in the set carries a deadline; deadlines are attached
    /// by the controller, not chosen from the set.
    DeadlineInSet {
        /// The level.
        level: u8,
        /// The block.
        block: u8,
    },
    /// An error table has no entry for a configuration of the set.
    MissingError {
        /// The level.
        level: u8,
        /// The block.
        block: u8,
    },
    /// An error table has an entry for a configuration not in the set, or
    /// two entries for one configuration.
    UnexpectedError {
        /// The level.
        level: u8,
        /// The block.
        block: u8,
    },
    /// An error value is negative or not finite.
    InvalidErrorValue {
        /// The level.
        level: u8,
        /// The block.
        block: u8,
    },
    /// A line of an error table's text form could not be read.
    Parse {
        /// 1-based line number.
        line: u32,
    },
    /// A controller or cost-model parameter is out of range.
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
    },
    /// `end_frame` was called with no frame begun.
    NoFrameInProgress,
}

impl fmt::Display for SchedError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use SchedError::*;
        match *self {
            EmptyImage => write!(f, "image width and height must be non-zero"),
            NoLevels => write!(f, "no levels of detail given"),
            TooManyLevels => write!(f, "more than {} levels", crate::MAX_LEVELS),
            ZeroCells { level } => write!(f, "level {level} has zero cells"),
            LevelsNotCoarsening { level } => {
                write!(f, "level {level} has more cells than the level before it")
            }
            EmptyConfigSet => write!(f, "no configurations given"),
            TooManyConfigs => write!(f, "more than {} configurations", crate::MAX_CONFIGS),
            UnknownLevel { level } => write!(f, "configuration names unknown level {level}"),
            InvalidBlock { level, block } => {
                write!(f, "configuration (level {level}, block {block}): block must be >= 1")
            }
            DuplicateConfig { level, block } => {
                write!(f, "configuration (level {level}, block {block}) given twice")
            }
            DeadlineInSet { level, block } => write!(
                f,
                "configuration (level {level}, block {block}) has a deadline; the controller sets deadlines"
            ),
            MissingError { level, block } => {
                write!(f, "error table lacks (level {level}, block {block})")
            }
            UnexpectedError { level, block } => write!(
                f,
                "error table entry (level {level}, block {block}) is unknown or repeated"
            ),
            InvalidErrorValue { level, block } => write!(
                f,
                "error table entry (level {level}, block {block}) is negative or not finite"
            ),
            Parse { line } => write!(f, "error table line {line}: expected `level block error`"),
            InvalidParameter { name } => write!(f, "parameter `{name}` is out of range"),
            NoFrameInProgress => write!(f, "end_frame called without begin_frame"),
        }
    }
}

impl core::error::Error for SchedError {}
