//! Whether the effectors that still work can stabilize a trim: the Popov-Belevitch-Hautus
//! test of every unstable mode of the linearized aircraft.
//!
//! A trim that exists is only a yardstick for a controller if it can be held. At the trim,
//! `ẋ = A x + B u` on the eight rigid-body states (`p, q, r, V, α, β, φ, θ`; heading and
//! altitude are integrators the other states do not feed back from, except through the
//! small density gradient, and are left out), with `B`'s columns those of the effectors that
//! follow their commands, each scaled by its half range left (its authority). A mode `λ`
//! with `Re λ > 0` is stabilizable exactly when `[λI - A, B]` has full row rank (PBH); its
//! smallest singular value, relative to the largest of the matrix `[A, B]`, is the margin
//! of that mode: zero when no effector reaches it, and how far from zero otherwise. Why PBH
//! and not a controllability Gramian: only the unstable modes matter (a stable mode no
//! effector reaches, e.g. an untouched phugoid, needs nothing), and the test is one SVD per
//! mode.

use faer::{c64, Mat, MatRef};
use serde::Serialize;

/// A mode grows when its real part is above this, 1/s (it doubles in 8 days): slower than
/// any time the campaigns fly, far above the rounding of the Jacobian's eigenvalues.
pub const UNSTABLE_RATE: f64 = 1e-6;
/// A mode is reached when its PBH margin is above this: the Jacobians of the trim carry a
/// relative error near 1e-10 (`linearize::jacobian`), so a margin below 1e-7 cannot be told
/// from zero.
pub const PBH_TOLERANCE: f64 = 1e-7;

/// One unstable mode of the trim.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct UnstableMode {
    /// `Re λ`, 1/s.
    pub re: f64,
    /// `Im λ` (the upper half plane for a pair), rad/s.
    pub im: f64,
    /// `σ_min([λI - A, B]) / σ_max([A, B])`: zero when the effectors left cannot move it.
    pub pbh_margin: f64,
    /// `pbh_margin > PBH_TOLERANCE`.
    pub reached: bool,
}

/// The PBH test of a trim.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stabilizability {
    /// Every mode with `Re λ > UNSTABLE_RATE`, one per conjugate pair, fastest first.
    pub unstable_modes: Vec<UnstableMode>,
    /// Every unstable mode is reached.
    pub stabilizable: bool,
}

/// Why the test could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StabilizabilityError {
    /// `A` is not square or `B` has another number of rows.
    #[error("A is {a_rows}x{a_cols} and B has {b_rows} rows: A must be square and B as tall")]
    Shape {
        /// Rows of `A`.
        a_rows: usize,
        /// Columns of `A`.
        a_cols: usize,
        /// Rows of `B`.
        b_rows: usize,
    },
    /// A matrix holds a NaN or an infinity.
    #[error("the linearization holds a value that is not finite")]
    NotFinite,
    /// The eigenvalue or singular value solver failed.
    #[error("the {0} solver failed")]
    Solver(&'static str),
}

/// The PBH test of `(A, B)`: every mode of `A` faster than [`UNSTABLE_RATE`] and whether
/// the columns of `B` reach it.
pub fn stabilizability(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
) -> Result<Stabilizability, StabilizabilityError> {
    let n = a.nrows();
    if a.ncols() != n || b.nrows() != n {
        return Err(StabilizabilityError::Shape {
            a_rows: n,
            a_cols: a.ncols(),
            b_rows: b.nrows(),
        });
    }
    let m = b.ncols();
    let finite =
        |x: MatRef<'_, f64>| (0..x.nrows()).all(|i| (0..x.ncols()).all(|j| x[(i, j)].is_finite()));
    if !finite(a) || !finite(b) {
        return Err(StabilizabilityError::NotFinite);
    }
    let ab = Mat::<f64>::from_fn(
        n,
        n + m,
        |i, j| if j < n { a[(i, j)] } else { b[(i, j - n)] },
    );
    let scale = singular_values(ab.as_ref())?
        .first()
        .copied()
        .unwrap_or(0.0)
        .max(f64::MIN_POSITIVE);
    let eig: Vec<c64> = a
        .to_owned()
        .eigenvalues()
        .map_err(|_| StabilizabilityError::Solver("eigenvalue"))?;
    let mut unstable_modes = Vec::new();
    for l in eig.iter().filter(|l| l.re > UNSTABLE_RATE && l.im >= 0.0) {
        // [λI - A, B] as the real matrix [[Re, -Im], [Im, Re]]: its singular values are
        // those of the complex one, each twice.
        let re = |i: usize, j: usize| {
            if j < n {
                if i == j {
                    l.re - a[(i, j)]
                } else {
                    -a[(i, j)]
                }
            } else {
                b[(i, j - n)]
            }
        };
        let im = |i: usize, j: usize| if i == j && j < n { l.im } else { 0.0 };
        let w = n + m;
        let real = Mat::<f64>::from_fn(2 * n, 2 * w, |i, j| {
            let (bi, ii) = (i / n, i % n);
            let (bj, jj) = (j / w, j % w);
            match (bi, bj) {
                (0, 0) | (1, 1) => re(ii, jj),
                (0, _) => -im(ii, jj),
                _ => im(ii, jj),
            }
        });
        let s = singular_values(real.as_ref())?;
        let smallest = s.iter().copied().fold(f64::INFINITY, f64::min);
        let pbh_margin = smallest / scale;
        unstable_modes.push(UnstableMode {
            re: l.re,
            im: l.im,
            pbh_margin,
            reached: pbh_margin > PBH_TOLERANCE,
        });
    }
    unstable_modes.sort_by(|x, y| y.re.total_cmp(&x.re));
    let stabilizable = unstable_modes.iter().all(|u| u.reached);
    Ok(Stabilizability {
        unstable_modes,
        stabilizable,
    })
}

/// The singular values of a wide or square `x` (as many as it has rows), largest first.
fn singular_values(x: MatRef<'_, f64>) -> Result<Vec<f64>, StabilizabilityError> {
    let mut s = x
        .singular_values()
        .map_err(|_| StabilizabilityError::Solver("singular value"))?;
    s.sort_by(|p, q| q.total_cmp(p));
    s.truncate(x.nrows().min(x.ncols()));
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mat(rows: &[&[f64]]) -> Mat<f64> {
        Mat::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
    }

    #[test]
    fn an_unstable_mode_no_input_reaches_is_not_stabilizable() {
        // diag(0.5, -1): the unstable state is reached only through the first row of B.
        let a = mat(&[&[0.5, 0.0], &[0.0, -1.0]]);
        let blind = stabilizability(a.as_ref(), mat(&[&[0.0], &[1.0]]).as_ref()).unwrap();
        assert_eq!(blind.unstable_modes.len(), 1);
        assert!((blind.unstable_modes[0].re - 0.5).abs() < 1e-12);
        assert!(blind.unstable_modes[0].pbh_margin < 1e-15);
        assert!(!blind.stabilizable);
        // With B = [1; 0]: [λI - A, B] at λ = 0.5 is [[0, 0, 1], [0, 1.5, 0]], σ_min = 1;
        // σ_max([A, B]) = σ_max([[0.5, 0, 1], [0, -1, 0]]) = sqrt(1.25).
        let seen = stabilizability(a.as_ref(), mat(&[&[1.0], &[0.0]]).as_ref()).unwrap();
        assert!((seen.unstable_modes[0].pbh_margin - 1.0 / 1.25f64.sqrt()).abs() < 1e-12);
        assert!(seen.stabilizable);
    }

    #[test]
    fn an_unstable_pair_is_tested_at_its_complex_eigenvalue() {
        // Eigenvalues 0.2 ± 1j on the first two states, a stable third state; B drives only
        // the third. [λI - A, B] loses rank at λ = 0.2 + 1j, so the pair is not reached; a
        // column into the second state reaches it.
        let a = mat(&[&[0.2, 1.0, 0.0], &[-1.0, 0.2, 0.0], &[0.0, 0.0, -3.0]]);
        let blind = stabilizability(a.as_ref(), mat(&[&[0.0], &[0.0], &[1.0]]).as_ref()).unwrap();
        assert_eq!(blind.unstable_modes.len(), 1, "one entry per pair");
        let mode = blind.unstable_modes[0];
        assert!((mode.re - 0.2).abs() < 1e-12 && (mode.im - 1.0).abs() < 1e-12);
        assert!(mode.pbh_margin < 1e-14 && !blind.stabilizable);
        let b = mat(&[&[0.0], &[1.0], &[0.0]]);
        let seen = stabilizability(a.as_ref(), b.as_ref()).unwrap();
        assert!(seen.stabilizable && seen.unstable_modes[0].pbh_margin > 0.1);
    }

    #[test]
    fn a_stable_matrix_has_nothing_to_test_and_bad_shapes_are_refused() {
        let a = mat(&[&[-1.0, 2.0], &[0.0, -0.1]]);
        let none = stabilizability(a.as_ref(), Mat::<f64>::zeros(2, 0).as_ref()).unwrap();
        assert!(none.unstable_modes.is_empty() && none.stabilizable);
        let e = stabilizability(a.as_ref(), Mat::<f64>::zeros(3, 1).as_ref()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "A is 2x2 and B has 3 rows: A must be square and B as tall"
        );
        let nan = mat(&[&[f64::NAN, 0.0], &[0.0, 1.0]]);
        assert!(stabilizability(nan.as_ref(), Mat::<f64>::zeros(2, 1).as_ref()).is_err());
    }
}
