//! Actuator loss-of-effectiveness faults, thesis (3.2) and (4.16).
//!
//! A fault on input `i` with loss `ε_i ∈ [0, 1]` replaces `B` by `B (I - e_i e_i' ε_i)`:
//! `ε = 0` is a healthy actuator, `ε = 1` a dead one. (The thesis's Matlab listing scales the
//! column by the *remaining* effectiveness instead; this crate follows the text.)

use faer::{Mat, MatRef};
use thiserror::Error;

/// One actuator that may lose up to `eps_max` of its effectiveness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorFault {
    /// Index of the input (column of `B`), 0-based.
    pub input: usize,
    /// Worst loss of effectiveness, in `[0, 1]`.
    pub eps_max: f64,
}

/// Why a fault description cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum FaultError {
    /// A loss of effectiveness `ε` (thesis (3.2)) outside `[0, 1]` or NaN.
    #[error("fault on input {input}: loss of effectiveness {eps} is outside [0, 1]")]
    EpsOutOfRange {
        /// 0-based input (actuator) of the fault.
        input: usize,
        /// The loss given.
        eps: f64,
    },
    /// The fault names an input the model does not have.
    #[error("fault on input {input}: the model has only {inputs} inputs (0-based index)")]
    NoSuchInput {
        /// 0-based input given.
        input: usize,
        /// Inputs of the model.
        inputs: usize,
    },
    /// Two faults on one actuator (Theorem 3 takes each `e_i` once).
    #[error("input {input} appears twice in the fault set")]
    Duplicate {
        /// 0-based input named twice.
        input: usize,
    },
    /// A fault set with no actuator.
    #[error("the fault set is empty; name at least one actuator")]
    Empty,
}

impl ActuatorFault {
    /// A checked fault description.
    pub fn new(input: usize, eps_max: f64) -> Result<Self, FaultError> {
        if !(0.0..=1.0).contains(&eps_max) {
            return Err(FaultError::EpsOutOfRange {
                input,
                eps: eps_max,
            });
        }
        Ok(Self { input, eps_max })
    }
}

/// Checks a fault set against a model with `inputs` inputs: indices in range, no duplicates,
/// every `ε` in `[0, 1]`, and at least one fault.
pub fn validate_fault_set(faults: &[ActuatorFault], inputs: usize) -> Result<(), FaultError> {
    if faults.is_empty() {
        return Err(FaultError::Empty);
    }
    for (k, f) in faults.iter().enumerate() {
        if f.input >= inputs {
            return Err(FaultError::NoSuchInput {
                input: f.input,
                inputs,
            });
        }
        if !(0.0..=1.0).contains(&f.eps_max) || f.eps_max.is_nan() {
            return Err(FaultError::EpsOutOfRange {
                input: f.input,
                eps: f.eps_max,
            });
        }
        if faults[..k].iter().any(|g| g.input == f.input) {
            return Err(FaultError::Duplicate { input: f.input });
        }
    }
    Ok(())
}

/// `B (I - Σ_i e_i e_i' ε_i)` for the given `(input, ε)` pairs: the faulty input matrix.
///
/// Indices are trusted (validate with [`validate_fault_set`] first); an index out of range
/// is ignored rather than panicking.
pub fn faulty_input_matrix(b: MatRef<'_, f64>, losses: &[(usize, f64)]) -> Mat<f64> {
    let mut out = b.to_owned();
    for &(input, eps) in losses {
        if input < out.ncols() {
            for i in 0..out.nrows() {
                out[(i, input)] *= 1.0 - eps;
            }
        }
    }
    out
}

/// The worst-case input matrix `B_min = B (I - Σ e_i e_i' ε_i,max)` of (4.16).
pub fn worst_case_input_matrix(b: MatRef<'_, f64>, faults: &[ActuatorFault]) -> Mat<f64> {
    let losses: Vec<(usize, f64)> = faults.iter().map(|f| (f.input, f.eps_max)).collect();
    faulty_input_matrix(b, &losses)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loss_scales_only_the_faulty_column() {
        let b = Mat::from_fn(2, 3, |i, j| (1 + i + 2 * j) as f64);
        let bf = faulty_input_matrix(b.as_ref(), &[(1, 0.8)]);
        for i in 0..2 {
            assert_eq!(bf[(i, 0)], b[(i, 0)]);
            assert!((bf[(i, 1)] - 0.2 * b[(i, 1)]).abs() < 1e-15);
            assert_eq!(bf[(i, 2)], b[(i, 2)]);
        }
    }

    #[test]
    fn fault_sets_are_checked() {
        assert_eq!(
            validate_fault_set(
                &[ActuatorFault {
                    input: 8,
                    eps_max: 0.5
                }],
                8
            ),
            Err(FaultError::NoSuchInput {
                input: 8,
                inputs: 8
            })
        );
        assert_eq!(
            validate_fault_set(
                &[ActuatorFault {
                    input: 2,
                    eps_max: 1.5
                }],
                8
            ),
            Err(FaultError::EpsOutOfRange { input: 2, eps: 1.5 })
        );
        let f = ActuatorFault {
            input: 2,
            eps_max: 0.5,
        };
        assert_eq!(
            validate_fault_set(&[f, f], 8),
            Err(FaultError::Duplicate { input: 2 })
        );
        assert!(ActuatorFault::new(0, -0.1).is_err());
    }
}
