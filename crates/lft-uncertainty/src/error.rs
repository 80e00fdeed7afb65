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
        /// Name of the first matrix (e.g. `M22`).
        first: String,
        /// Rows of the first matrix.
        first_rows: usize,
        /// Columns of the first matrix.
        first_cols: usize,
        /// Name of the second matrix (e.g. `Δ`).
        second: String,
        /// Rows of the second matrix.
        second_rows: usize,
        /// Columns of the second matrix.
        second_cols: usize,
        /// The rule the shapes break.
        why: String,
    },
    /// `I - M22 Δ` (or `I - M11 Δ`, `I - P22 K11`) is singular to working precision.
    #[error("the LFT is not well posed: the smallest singular value of {what} ({size}x{size}) is {sigma_min:e}, below {threshold:e}")]
    IllPosed {
        /// The matrix that must be invertible, e.g. `I - M22 Δ`.
        what: &'static str,
        /// Its order.
        size: usize,
        /// Its smallest singular value.
        sigma_min: f64,
        /// The bound it must exceed: `1e-12 (1 + ‖M Δ‖₂)`, `M` the block that `Δ` closes.
        threshold: f64,
    },
    /// A Δ does not have the block-diagonal structure it must have.
    #[error("Δ entry ({row},{col}) = {value:e} breaks the structure {structure}: {why}")]
    NotInStructure {
        /// 1-based row of the entry.
        row: usize,
        /// 1-based column of the entry.
        col: usize,
        /// The entry.
        value: f64,
        /// The structure, displayed (e.g. `diag(δ1 I2, Δ3x3)`).
        structure: String,
        /// The rule broken: off the block diagonal, or off the diagonal of a scalar block, or
        /// unequal entries of a repeated scalar block.
        why: &'static str,
    },
    /// A block of Δ has norm above 1.
    #[error("block {block} of Δ ({kind}) has norm {norm} > 1")]
    OutsideUnitBall {
        /// 0-based index of the block.
        block: usize,
        /// The block's kind, displayed (scalar `δI_r` or full `r x c`).
        kind: String,
        /// `|δ|` for a scalar block, `σ_max` for a full one.
        norm: f64,
    },
    /// An empty block (size 0) in a Δ structure.
    #[error("block {block} of the Δ structure has size 0")]
    EmptyBlock {
        /// 0-based index of the block.
        block: usize,
    },
    /// The vertex enumeration would produce more than the caller allows.
    #[error("{parameters} scalar parameters give 2^{parameters} vertices, above the limit of {limit} vertices")]
    TooManyVertices {
        /// Scalar parameters (each gives a factor 2 in the vertex count).
        parameters: usize,
        /// The largest vertex count the caller allows.
        limit: usize,
    },
    /// Vertices of the Δ set exist as a finite list only for scalar blocks.
    #[error("vertices need scalar blocks only, but block {block} of {which} is a full {size}x{size} block")]
    FullBlockHasNoVertices {
        /// Which structure (e.g. the model's `ΔA` or `ΔB` structure).
        which: &'static str,
        /// 0-based index of the full block.
        block: usize,
        /// Its order.
        size: usize,
    },
    /// Δ was asked for from one value per block, but a block is full.
    #[error("one δ value per block needs scalar blocks only, but block {block} of {structure} is a full {size}x{size} block")]
    NotAllScalar {
        /// The structure, displayed.
        structure: String,
        /// 0-based index of the full block.
        block: usize,
        /// Its order.
        size: usize,
    },
    /// A scalar parameter outside `[-1, 1]`.
    #[error("parameter {which}[{index}] = {value} is outside [-1, 1]")]
    ParameterOutOfRange {
        /// Which parameter vector.
        which: &'static str,
        /// 0-based index in it.
        index: usize,
        /// The value given.
        value: f64,
    },
    /// Exact uniform sampling of a full block is done by rejection; large blocks are refused.
    #[error("uniform sampling of a full {size}x{size} block is limited to size {max} (rejection sampling; acceptance falls like exp(-c size^2))")]
    FullBlockTooLargeToSample {
        /// Order of the block.
        size: usize,
        /// The largest order sampled.
        max: usize,
    },
    /// An entry of an identified model is so large that squaring deviations would overflow.
    #[error("{matrix} has the entry {value:e} at row {row}, column {col}: identification squares deviations, which overflow beyond {limit:e}; rescale the models")]
    EntryTooLarge {
        /// Which matrix, e.g. `A of model 3` (models 1-based).
        matrix: String,
        /// 1-based row of the entry.
        row: usize,
        /// 1-based column of the entry.
        col: usize,
        /// The entry.
        value: f64,
        /// The largest magnitude accepted.
        limit: f64,
    },
    /// A list that must not be empty is.
    #[error("{what}: none given")]
    Empty {
        /// What list.
        what: &'static str,
    },
    /// A vector of values has the wrong length.
    #[error("{what} has {found} values but {expected} are needed ({why})")]
    Length {
        /// What vector.
        what: &'static str,
        /// Values given.
        found: usize,
        /// Values needed.
        expected: usize,
        /// Where the expected length comes from.
        why: String,
    },
    /// Convex coordinates must be nonnegative and sum to one.
    #[error("convex coordinates must be >= 0 and sum to 1 (within {tolerance:e}): {why}")]
    NotConvex {
        /// Which coordinate is negative, or what the sum is.
        why: String,
        /// The allowance on `>= 0` and on the sum.
        tolerance: f64,
    },
    /// An option is out of its range.
    #[error("option {name} = {value} is invalid: {why}")]
    InvalidOption {
        /// Name of the option.
        name: &'static str,
        /// The value given.
        value: f64,
        /// Its valid range.
        why: &'static str,
    },
    /// A point where a transfer matrix cannot be evaluated.
    #[error("cannot evaluate at s = {re} {im:+}i: {why}")]
    BadFrequency {
        /// `Re s`, rad/s.
        re: f64,
        /// `Im s` (the frequency `ω`), rad/s.
        im: f64,
        /// Why not (e.g. `s` not finite, or `s = 0` where `1/s` is needed).
        why: &'static str,
    },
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
