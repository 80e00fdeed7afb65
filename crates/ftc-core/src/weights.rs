//! Diagonal LQR weights given as a list of values, checked for the definiteness LQR theory
//! asks of them (`Q >= 0`, `R > 0`).

use faer::Mat;
use thiserror::Error;

/// Which LQR weight a diagonal is: LQR theory asks for `Q >= 0` and `R > 0`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Weight {
    /// `Q`, on the states: positive semidefinite.
    State,
    /// `R`, on the inputs: positive definite.
    Input,
}

/// A diagonal weight that cannot be built; `key` is the flag or key path it was given under.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum WeightError {
    /// Neither one value for all nor one per state (input).
    #[error("{key} has {given} values but {needed} are needed (or one for all)")]
    Length {
        /// The flag or key path.
        key: String,
        /// Values given.
        given: usize,
        /// States (for `Q`) or inputs (for `R`) of the model.
        needed: usize,
    },
    /// NaN or an infinity.
    #[error("{key} has a non-finite value {value}")]
    NonFinite {
        /// The flag or key path.
        key: String,
        /// The value given.
        value: f64,
    },
    /// A negative entry of `Q` or a non-positive entry of `R`.
    #[error("{key}[{index}] = {value}: {}", match weight {
        Weight::Input => "R must be positive definite, every diagonal entry > 0",
        Weight::State => "Q must be positive semidefinite, every diagonal entry >= 0",
    })]
    Indefinite {
        /// The flag or key path.
        key: String,
        /// 0-based position of the entry on the diagonal.
        index: usize,
        /// The entry.
        value: f64,
        /// Whether it is the state weight `Q` or the input weight `R`.
        weight: Weight,
    },
}

/// The `n x n` diagonal weight of `values` (one per row, or one for all), or the identity
/// (the thesis's choice) when `values` is empty.
pub fn diagonal_weight(
    key: &str,
    values: &[f64],
    n: usize,
    weight: Weight,
) -> Result<Mat<f64>, WeightError> {
    if values.is_empty() {
        return Ok(Mat::identity(n, n));
    }
    let values: Vec<f64> = if values.len() == 1 {
        vec![values[0]; n]
    } else {
        values.to_vec()
    };
    if values.len() != n {
        return Err(WeightError::Length {
            key: key.into(),
            given: values.len(),
            needed: n,
        });
    }
    if let Some(&value) = values.iter().find(|v| !v.is_finite()) {
        return Err(WeightError::NonFinite {
            key: key.into(),
            value,
        });
    }
    // A diagonal weight is semidefinite (definite) when its entries are >= 0 (> 0).
    if let Some((index, &value)) = values.iter().enumerate().find(|(_, &v)| match weight {
        Weight::State => v < 0.0,
        Weight::Input => v <= 0.0,
    }) {
        return Err(WeightError::Indefinite {
            key: key.into(),
            index,
            value,
            weight,
        });
    }
    Ok(Mat::from_fn(
        n,
        n,
        |i, j| if i == j { values[i] } else { 0.0 },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_value_fills_the_diagonal_and_bad_values_are_named() {
        let q = diagonal_weight("q", &[2.0], 3, Weight::State).unwrap();
        assert_eq!((q[(0, 0)], q[(2, 2)], q[(0, 1)]), (2.0, 2.0, 0.0));
        assert!(diagonal_weight("q", &[0.0, 1.0], 2, Weight::State).is_ok());
        let e = diagonal_weight("r", &[1.0, 0.0], 2, Weight::Input).unwrap_err();
        assert_eq!(
            e.to_string(),
            "r[1] = 0: R must be positive definite, every diagonal entry > 0"
        );
        let e = diagonal_weight("q", &[1.0, 2.0], 3, Weight::State).unwrap_err();
        assert_eq!(
            e.to_string(),
            "q has 2 values but 3 are needed (or one for all)"
        );
        let e = diagonal_weight("q", &[f64::NAN], 3, Weight::State).unwrap_err();
        assert!(matches!(e, WeightError::NonFinite { .. }));
    }
}
