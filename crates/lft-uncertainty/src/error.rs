//! The one error type of the crate; every variant carries the numbers that explain it.

use ftc_core::MatrixError;
use thiserror::Error;

/// Everything that can go wrong, with the numbers that explain it.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum LftError {
    /// Shape or finiteness of an input matrix (the message names both shapes).
    #[error(transparent)]
    Matrix(#[from] MatrixError),
    /// Two matrices that must fit together do not.
    #[error("shape mismatch: {first} is {first_rows}x{first_cols}, {second} is {second_rows}x{second_cols} ({why})")]
    ShapeMismatch {
        first: String,
        first_rows: usize,
        first_cols: usize,
        second: String,
        second_rows: usize,
        second_cols: usize,
        why: String,
    },
    /// `I - M22 Δ` (or `I - M11 Δ`, `I - P22 K11`) is singular to working precision.
    #[error("the LFT is not well posed: the smallest singular value of {what} ({size}x{size}) is {sigma_min:e}, below {threshold:e}")]
    IllPosed {
        what: &'static str,
        size: usize,
        sigma_min: f64,
        threshold: f64,
    },
    /// A Δ does not have the block-diagonal structure it must have.
    #[error("Δ entry ({row},{col}) = {value:e} breaks the structure {structure}: {why}")]
    NotInStructure {
        row: usize,
        col: usize,
        value: f64,
        structure: String,
        why: &'static str,
    },
    /// A block of Δ has norm above 1.
    #[error("block {block} of Δ ({kind}) has norm {norm} > 1")]
    OutsideUnitBall {
        block: usize,
        kind: String,
        norm: f64,
    },
    /// An empty block (size 0) in a Δ structure.
    #[error("block {block} of the Δ structure has size 0")]
    EmptyBlock { block: usize },
    /// The vertex enumeration would produce more than the caller allows.
    #[error("{parameters} scalar parameters give 2^{parameters} vertices, above the limit of {limit} vertices")]
    TooManyVertices { parameters: usize, limit: usize },
    /// Vertices of the Δ set exist as a finite list only for scalar blocks.
    #[error("vertices need scalar blocks only, but block {block} of {which} is a full {size}x{size} block")]
    FullBlockHasNoVertices {
        which: &'static str,
        block: usize,
        size: usize,
    },
    /// Δ was asked for from one value per block, but a block is full.
    #[error("one δ value per block needs scalar blocks only, but block {block} of {structure} is a full {size}x{size} block")]
    NotAllScalar {
        structure: String,
        block: usize,
        size: usize,
    },
    /// A scalar parameter outside `[-1, 1]`.
    #[error("parameter {which}[{index}] = {value} is outside [-1, 1]")]
    ParameterOutOfRange {
        which: &'static str,
        index: usize,
        value: f64,
    },
    /// Exact uniform sampling of a full block is done by rejection; large blocks are refused.
    #[error("uniform sampling of a full {size}x{size} block is limited to size {max} (rejection sampling; acceptance falls like exp(-c size^2))")]
    FullBlockTooLargeToSample { size: usize, max: usize },
    /// A list that must not be empty is.
    #[error("{matrix} has the entry {value:e} at row {row}, column {col}: identification squares deviations, which overflow beyond {limit:e}; rescale the models")]
    EntryTooLarge {
        matrix: String,
        row: usize,
        col: usize,
        value: f64,
        limit: f64,
    },
    #[error("{what}: none given")]
    Empty { what: &'static str },
    /// A vector of values has the wrong length.
    #[error("{what} has {found} values but {expected} are needed ({why})")]
    Length {
        what: &'static str,
        found: usize,
        expected: usize,
        why: String,
    },
    /// Convex coordinates must be nonnegative and sum to one.
    #[error("convex coordinates must be >= 0 and sum to 1 (within {tolerance:e}): {why}")]
    NotConvex { why: String, tolerance: f64 },
    /// An option is out of its range.
    #[error("option {name} = {value} is invalid: {why}")]
    InvalidOption {
        name: &'static str,
        value: f64,
        why: &'static str,
    },
    /// A point where a transfer matrix cannot be evaluated.
    #[error("cannot evaluate at s = {re} {im:+}i: {why}")]
    BadFrequency { re: f64, im: f64, why: &'static str },
}

pub(crate) fn shape_mismatch(
    first: &str,
    a: (usize, usize),
    second: &str,
    b: (usize, usize),
    why: impl Into<String>,
) -> LftError {
    LftError::ShapeMismatch {
        first: first.to_owned(),
        first_rows: a.0,
        first_cols: a.1,
        second: second.to_owned(),
        second_rows: b.0,
        second_cols: b.1,
        why: why.into(),
    }
}
