//! Dense matrices at the boundary: TOML arrays of rows in, checked faer matrices out.

use faer::Mat;
use thiserror::Error;

/// Why a matrix given by the user cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum MatrixError {
    /// The rows of a matrix do not all have the same length.
    #[error("matrix `{name}`: row {row} has {found} entries but row 1 has {expected}")]
    RaggedRows {
        /// Name of the matrix (its key or symbol).
        name: String,
        /// 1-based row that differs.
        row: usize,
        /// Length of row 1.
        expected: usize,
        /// Length of row `row`.
        found: usize,
    },
    /// A matrix has the wrong shape for its role.
    #[error("matrix `{name}` is {rows}x{cols} but must be {expected_rows}x{expected_cols}{why}")]
    Shape {
        /// Name of the matrix.
        name: String,
        /// Its rows.
        rows: usize,
        /// Its columns.
        cols: usize,
        /// The rows its role needs.
        expected_rows: usize,
        /// The columns its role needs.
        expected_cols: usize,
        /// A short reason, starting with ": " when present (for example ": A is 10x10").
        why: String,
    },
    /// An entry is NaN or infinite.
    #[error("matrix `{name}` has a non-finite entry {value} at row {row}, column {col}")]
    NonFinite {
        /// Name of the matrix.
        name: String,
        /// 1-based row of the entry.
        row: usize,
        /// 1-based column of the entry.
        col: usize,
        /// The entry (NaN or ±inf).
        value: f64,
    },
    /// A matrix that must be symmetric is not.
    #[error("matrix `{name}` must be symmetric: entry ({row},{col}) = {upper:e} but ({col},{row}) = {lower:e}")]
    NotSymmetric {
        /// Name of the matrix.
        name: String,
        /// 1-based row of the upper-triangle entry.
        row: usize,
        /// 1-based column of the upper-triangle entry.
        col: usize,
        /// The entry `(row, col)`.
        upper: f64,
        /// The mirrored entry `(col, row)`.
        lower: f64,
    },
    /// A matrix has no entries where some are required.
    #[error("matrix `{name}` is empty")]
    Empty {
        /// Name of the matrix.
        name: String,
    },
}

/// Builds a matrix from an array of rows, rejecting ragged rows and NaN/inf entries.
///
/// Rows and columns in errors are 1-based, as a user reads a TOML file.
pub fn from_rows(name: &str, rows: &[Vec<f64>]) -> Result<Mat<f64>, MatrixError> {
    let nrows = rows.len();
    let ncols = rows.first().map_or(0, Vec::len);
    for (i, row) in rows.iter().enumerate() {
        if row.len() != ncols {
            return Err(MatrixError::RaggedRows {
                name: name.to_owned(),
                row: i + 1,
                expected: ncols,
                found: row.len(),
            });
        }
        if let Some((j, &value)) = row.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(MatrixError::NonFinite {
                name: name.to_owned(),
                row: i + 1,
                col: j + 1,
                value,
            });
        }
    }
    Ok(Mat::from_fn(nrows, ncols, |i, j| rows[i][j]))
}

/// The rows of a matrix, for serialisation (JSON, TOML).
pub fn to_rows(m: faer::MatRef<'_, f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

/// Checks that `m` is `rows x cols`; `why` says where the expectation comes from.
pub fn expect_shape(
    name: &str,
    m: faer::MatRef<'_, f64>,
    rows: usize,
    cols: usize,
    why: &str,
) -> Result<(), MatrixError> {
    if m.nrows() == rows && m.ncols() == cols {
        Ok(())
    } else {
        Err(MatrixError::Shape {
            name: name.to_owned(),
            rows: m.nrows(),
            cols: m.ncols(),
            expected_rows: rows,
            expected_cols: cols,
            why: if why.is_empty() {
                String::new()
            } else {
                format!(": {why}")
            },
        })
    }
}

/// Checks that no entry is NaN or infinite (for matrices built in code rather than parsed).
pub fn expect_finite(name: &str, m: faer::MatRef<'_, f64>) -> Result<(), MatrixError> {
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            let value = m[(i, j)];
            if !value.is_finite() {
                return Err(MatrixError::NonFinite {
                    name: name.to_owned(),
                    row: i + 1,
                    col: j + 1,
                    value,
                });
            }
        }
    }
    Ok(())
}

/// Checks symmetry up to `rel_tol` relative to the largest entry in magnitude.
///
/// User data typed with a few digits is symmetric only to those digits, so the check is
/// relative; callers symmetrise afterwards.
pub fn expect_symmetric(
    name: &str,
    m: faer::MatRef<'_, f64>,
    rel_tol: f64,
) -> Result<(), MatrixError> {
    let n = m.nrows();
    expect_shape(name, m, n, n, "it must be square")?;
    let scale = max_abs(m).max(f64::MIN_POSITIVE);
    for j in 0..n {
        for i in 0..j {
            let (upper, lower) = (m[(i, j)], m[(j, i)]);
            if (upper - lower).abs() > rel_tol * scale {
                return Err(MatrixError::NotSymmetric {
                    name: name.to_owned(),
                    row: i + 1,
                    col: j + 1,
                    upper,
                    lower,
                });
            }
        }
    }
    Ok(())
}

/// Largest entry in magnitude (0 for an empty matrix).
pub fn max_abs(m: faer::MatRef<'_, f64>) -> f64 {
    let mut best = 0.0_f64;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            best = best.max(m[(i, j)].abs());
        }
    }
    best
}

/// `(M + M') / 2`.
pub fn symmetrize(m: faer::MatRef<'_, f64>) -> Mat<f64> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| 0.5 * (m[(i, j)] + m[(j, i)]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ragged_rows_name_the_row_and_both_lengths() {
        let err = from_rows("A", &[vec![1.0, 2.0], vec![3.0]]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "matrix `A`: row 2 has 1 entries but row 1 has 2"
        );
    }

    #[test]
    fn nan_is_rejected_with_its_position() {
        let err = from_rows("Q", &[vec![1.0, 0.0], vec![0.0, f64::NAN]]).unwrap_err();
        assert!(matches!(err, MatrixError::NonFinite { row: 2, col: 2, .. }));
    }

    #[test]
    fn rows_round_trip() {
        let rows = vec![vec![1.0, 2.0, 3.0], vec![4.0, 5.0, 6.0]];
        let m = from_rows("M", &rows).unwrap();
        assert_eq!((m.nrows(), m.ncols()), (2, 3));
        assert_eq!(m[(1, 0)], 4.0);
        assert_eq!(to_rows(m.as_ref()), rows);
    }

    #[test]
    fn symmetry_is_relative_to_the_largest_entry() {
        let m = from_rows("Q", &[vec![1e6, 1.0], vec![1.0 + 1e-4, 1.0]]).unwrap();
        assert!(expect_symmetric("Q", m.as_ref(), 1e-9).is_ok());
        let m = from_rows("Q", &[vec![1.0, 1.0], vec![1.1, 1.0]]).unwrap();
        assert!(matches!(
            expect_symmetric("Q", m.as_ref(), 1e-9),
            Err(MatrixError::NotSymmetric { row: 1, col: 2, .. })
        ));
    }
}
