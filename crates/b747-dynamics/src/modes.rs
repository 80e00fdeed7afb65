//! The five rigid-body modes of a linear 747 model: short period and phugoid (longitudinal
//! block `[q, V, alpha, theta]`), dutch roll, roll and spiral (lateral block `[p, r, beta, phi]`).

use crate::aircraft::state;
use faer::{c64, Mat, MatRef};
use thiserror::Error;

/// One mode: its eigenvalue, natural frequency `|λ|` (rad/s) and damping ratio `-Re λ / |λ|`
/// (1 for a stable real mode, negative when unstable).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mode {
    /// `short period`, `phugoid`, `dutch roll`, `roll` or `spiral`.
    pub name: &'static str,
    /// The eigenvalue `λ` (of the upper half plane for an oscillatory mode), rad/s.
    pub eigenvalue: c64,
    /// `|λ|`, rad/s.
    pub natural_frequency: f64,
    /// `-Re λ / |λ|` (0 when `λ = 0`).
    pub damping: f64,
}

impl Mode {
    fn new(name: &'static str, eigenvalue: c64) -> Self {
        let w = eigenvalue.norm();
        Self {
            name,
            eigenvalue,
            natural_frequency: w,
            damping: if w > 0.0 { -eigenvalue.re / w } else { 0.0 },
        }
    }
}

/// Why the modes cannot be told apart.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ModeError {
    /// A block does not have the number of oscillatory modes the classification needs
    /// (two longitudinal pairs, one lateral pair).
    #[error("the {block} block has {complex} complex pairs, expected {expected}: eigenvalues {eigenvalues:?}")]
    Shape {
        /// `longitudinal` or `lateral`.
        block: &'static str,
        /// Complex pairs found.
        complex: usize,
        /// Complex pairs needed.
        expected: usize,
        /// The block's eigenvalues as `(re, im)`, rad/s.
        eigenvalues: Vec<(f64, f64)>,
    },
    /// `A` is not the 10 x 10 matrix of the thesis's states.
    #[error("A must be 10x10, it is {rows}x{cols}")]
    Dimension {
        /// Rows of `A`.
        rows: usize,
        /// Columns of `A`.
        cols: usize,
    },
    /// The eigenvalue solver failed on a block; which one.
    #[error("eigenvalue computation failed for the {0} block")]
    Eigen(&'static str),
}

fn block_eigenvalues(
    a: MatRef<'_, f64>,
    idx: &[usize; 4],
    name: &'static str,
) -> Result<Vec<c64>, ModeError> {
    let sub = Mat::<f64>::from_fn(4, 4, |i, j| a[(idx[i], idx[j])]);
    sub.eigenvalues().map_err(|_| ModeError::Eigen(name))
}

/// Short period, phugoid, dutch roll, roll, spiral (in this order) of a 10-state model in the
/// thesis's state order. Each block is analysed on its own: at symmetric straight flight the
/// longitudinal and lateral motions decouple.
pub fn modes(a: MatRef<'_, f64>) -> Result<[Mode; 5], ModeError> {
    if a.nrows() != 10 || a.ncols() != 10 {
        return Err(ModeError::Dimension {
            rows: a.nrows(),
            cols: a.ncols(),
        });
    }
    let long = block_eigenvalues(
        a,
        &[state::Q, state::V, state::ALPHA, state::THETA],
        "longitudinal",
    )?;
    let lat = block_eigenvalues(a, &[state::P, state::R, state::BETA, state::PHI], "lateral")?;
    let pairs = |ev: &[c64]| -> Vec<c64> {
        let mut v: Vec<c64> = ev.iter().copied().filter(|e| e.im > 1e-12).collect();
        v.sort_by(|x, y| y.norm().total_cmp(&x.norm()));
        v
    };
    let listed = |ev: &[c64]| ev.iter().map(|e| (e.re, e.im)).collect::<Vec<_>>();
    let lp = pairs(&long);
    if lp.len() != 2 {
        return Err(ModeError::Shape {
            block: "longitudinal",
            complex: lp.len(),
            expected: 2,
            eigenvalues: listed(&long),
        });
    }
    let dp = pairs(&lat);
    let mut reals: Vec<c64> = lat
        .iter()
        .copied()
        .filter(|e| e.im.abs() <= 1e-12)
        .collect();
    if dp.len() != 1 || reals.len() != 2 {
        return Err(ModeError::Shape {
            block: "lateral",
            complex: dp.len(),
            expected: 1,
            eigenvalues: listed(&lat),
        });
    }
    reals.sort_by(|x, y| y.norm().total_cmp(&x.norm()));
    Ok([
        Mode::new("short period", lp[0]),
        Mode::new("phugoid", lp[1]),
        Mode::new("dutch roll", dp[0]),
        Mode::new("roll", reals[0]),
        Mode::new("spiral", reals[1]),
    ])
}
