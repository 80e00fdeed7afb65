//! Linear fractional transformations (2.1)-(2.3), the Redheffer star product, and
//! state-space systems as upper LFTs (Example 1).
//!
//! Dimensions follow Zhou, Doyle and Glover: for `M = [M11 M12; M21 M22]` of size
//! `(p1 + p2) x (q1 + q2)`, the lower LFT closes the lower loop with `Δ_l` of size
//! `q2 x p2` and the upper LFT the upper loop with `Δ_u` of size `q1 x p1`. (The thesis
//! prints `Δ_l ∈ C^(p1 x q1)`, which does not multiply; the formulas (2.2), (2.3) are the
//! same.) The partition is read off Δ's shape, so no split has to be passed.

use crate::error::{shape_mismatch, LftError};
use crate::linalg::{identity_minus_product, singular_values, solve, Scalar};
use faer::{c64, Mat, MatRef};
use ftc_core::matrix::expect_finite;

/// `I - M22 Δ` counts as singular when its smallest singular value is at most this times
/// `1 + ‖M22 Δ‖₂`, the scale of the rounding error made in forming it (about 4500 units
/// in the last place of that scale).
pub const WELL_POSEDNESS_TOLERANCE: f64 = 1e-12;

/// The smallest singular value of `I - m22 Δ`, or [`LftError::IllPosed`] naming it when
/// the interconnection is not well posed (see [`WELL_POSEDNESS_TOLERANCE`]).
///
/// `what` names the matrix in the error (for example `"I - M22 Δ"`).
pub fn well_posedness<T: Scalar>(
    m22: MatRef<'_, T>,
    delta: MatRef<'_, T>,
    what: &'static str,
) -> Result<f64, LftError> {
    if m22.ncols() != delta.nrows() || m22.nrows() != delta.ncols() {
        return Err(shape_mismatch(
            "M22",
            (m22.nrows(), m22.ncols()),
            "Δ",
            (delta.nrows(), delta.ncols()),
            "Δ must be the shape of M22 transposed",
        ));
    }
    let size = m22.nrows();
    if size == 0 {
        return Ok(1.0);
    }
    let product = m22 * delta;
    let product_norm = singular_values(product.as_ref())[0];
    let i_minus = identity_minus_product(m22, delta);
    let s = singular_values(i_minus.as_ref());
    let smallest = s[s.len() - 1];
    let threshold = WELL_POSEDNESS_TOLERANCE * (1.0 + product_norm);
    if smallest.is_nan() || threshold.is_nan() || smallest <= threshold {
        return Err(LftError::IllPosed {
            what,
            size,
            sigma_min: smallest,
            threshold,
        });
    }
    Ok(smallest)
}

fn check_finite_generic<T: Scalar>(name: &str, m: MatRef<'_, T>) -> Result<(), LftError> {
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            let v = m[(i, j)];
            if !T::is_finite_impl(&v) {
                // Report the offending real part, or NaN when only the imaginary part is bad.
                let value = T::real_part_impl(&v);
                return Err(LftError::Matrix(ftc_core::MatrixError::NonFinite {
                    name: name.to_owned(),
                    row: i + 1,
                    col: j + 1,
                    value: if value.is_finite() { f64::NAN } else { value },
                }));
            }
        }
    }
    Ok(())
}

/// Lower LFT (2.2): `F_l(M, Δ) = M11 + M12 Δ (I - M22 Δ)^-1 M21`.
///
/// Δ (`q2 x p2`) closes the last `p2` rows and `q2` columns of `M`.
pub fn lower_lft<T: Scalar>(m: MatRef<'_, T>, delta: MatRef<'_, T>) -> Result<Mat<T>, LftError> {
    let (q2, p2) = (delta.nrows(), delta.ncols());
    if p2 > m.nrows() || q2 > m.ncols() {
        return Err(shape_mismatch(
            "Δ",
            (q2, p2),
            "M",
            (m.nrows(), m.ncols()),
            "a lower LFT needs Δ with at most as many rows as M has columns and at most as many columns as M has rows",
        ));
    }
    check_finite_generic("M", m)?;
    check_finite_generic("Δ", delta)?;
    let (p1, q1) = (m.nrows() - p2, m.ncols() - q2);
    let m11 = m.submatrix(0, 0, p1, q1);
    let m12 = m.submatrix(0, q1, p1, q2);
    let m21 = m.submatrix(p1, 0, p2, q1);
    let m22 = m.submatrix(p1, q1, p2, q2);
    well_posedness(m22, delta, "I - M22 Δ")?;
    let i_minus = identity_minus_product(m22, delta);
    let x = solve(i_minus.as_ref(), m21); // (I - M22 Δ)^-1 M21
    Ok(m11 + m12 * delta * &x)
}

/// Upper LFT (2.3): `F_u(M, Δ) = M22 + M21 Δ (I - M11 Δ)^-1 M12`.
///
/// Δ (`q1 x p1`) closes the first `p1` rows and `q1` columns of `M`.
pub fn upper_lft<T: Scalar>(m: MatRef<'_, T>, delta: MatRef<'_, T>) -> Result<Mat<T>, LftError> {
    let (q1, p1) = (delta.nrows(), delta.ncols());
    if p1 > m.nrows() || q1 > m.ncols() {
        return Err(shape_mismatch(
            "Δ",
            (q1, p1),
            "M",
            (m.nrows(), m.ncols()),
            "an upper LFT needs Δ with at most as many rows as M has columns and at most as many columns as M has rows",
        ));
    }
    check_finite_generic("M", m)?;
    check_finite_generic("Δ", delta)?;
    let (p2, q2) = (m.nrows() - p1, m.ncols() - q1);
    let m11 = m.submatrix(0, 0, p1, q1);
    let m12 = m.submatrix(0, q1, p1, q2);
    let m21 = m.submatrix(p1, 0, p2, q1);
    let m22 = m.submatrix(p1, q1, p2, q2);
    well_posedness(m11, delta, "I - M11 Δ")?;
    let i_minus = identity_minus_product(m11, delta);
    let x = solve(i_minus.as_ref(), m12); // (I - M11 Δ)^-1 M12
    Ok(m22 + m21 * delta * &x)
}

/// A matrix with its 2x2 partition: `M11` is `rows1 x cols1` (checked to fit).
#[derive(Debug, Clone, PartialEq)]
pub struct Partitioned<T: Scalar> {
    m: Mat<T>,
    rows1: usize,
    cols1: usize,
}

impl<T: Scalar> Partitioned<T> {
    /// Checks that the split lies inside `m`.
    pub fn new(m: Mat<T>, rows1: usize, cols1: usize) -> Result<Self, LftError> {
        if rows1 > m.nrows() || cols1 > m.ncols() {
            return Err(shape_mismatch(
                "M11",
                (rows1, cols1),
                "M",
                (m.nrows(), m.ncols()),
                "the top-left block must fit inside M",
            ));
        }
        Ok(Self { m, rows1, cols1 })
    }

    /// The whole matrix.
    pub fn matrix(&self) -> MatRef<'_, T> {
        self.m.as_ref()
    }
    /// The whole matrix, by value.
    pub fn into_matrix(self) -> Mat<T> {
        self.m
    }
    /// Rows of `M11`.
    pub fn rows1(&self) -> usize {
        self.rows1
    }
    /// Columns of `M11`.
    pub fn cols1(&self) -> usize {
        self.cols1
    }
    /// The top-left block `M11` (`rows1 x cols1`), closed by `Δ` in the upper LFT (2.3).
    pub fn m11(&self) -> MatRef<'_, T> {
        self.m.as_ref().submatrix(0, 0, self.rows1, self.cols1)
    }
    /// The top-right block `M12` (`rows1 x (cols - cols1)`).
    pub fn m12(&self) -> MatRef<'_, T> {
        self.m
            .as_ref()
            .submatrix(0, self.cols1, self.rows1, self.m.ncols() - self.cols1)
    }
    /// The bottom-left block `M21` (`(rows - rows1) x cols1`).
    pub fn m21(&self) -> MatRef<'_, T> {
        self.m
            .as_ref()
            .submatrix(self.rows1, 0, self.m.nrows() - self.rows1, self.cols1)
    }
    /// The bottom-right block `M22` (`(rows - rows1) x (cols - cols1)`), closed by `Δ` in the
    /// lower LFT (2.2).
    pub fn m22(&self) -> MatRef<'_, T> {
        self.m.as_ref().submatrix(
            self.rows1,
            self.cols1,
            self.m.nrows() - self.rows1,
            self.m.ncols() - self.cols1,
        )
    }
}

/// Redheffer star product `P ⋆ K`: the lower loop of `P` closed with the upper loop of
/// `K` (`K11` is the shape of `P22` transposed):
///
/// ```text
/// P ⋆ K = [ P11 + P12 K11 (I - P22 K11)^-1 P21    P12 (I - K11 P22)^-1 K12
///           K21 (I - P22 K11)^-1 P21              K22 + K21 P22 (I - K11 P22)^-1 K12 ]
/// ```
///
/// partitioned with `P11`'s rows and columns. It satisfies
/// `F_l(P ⋆ K, Δ) = F_l(P, F_l(K, Δ))` and is associative.
pub fn star_product<T: Scalar>(
    p: &Partitioned<T>,
    k: &Partitioned<T>,
) -> Result<Partitioned<T>, LftError> {
    let (p22, k11) = (p.m22(), k.m11());
    if k11.nrows() != p22.ncols() || k11.ncols() != p22.nrows() {
        return Err(shape_mismatch(
            "K11",
            (k11.nrows(), k11.ncols()),
            "P22",
            (p22.nrows(), p22.ncols()),
            "the star product needs K11 shaped like P22 transposed",
        ));
    }
    check_finite_generic("P", p.m.as_ref())?;
    check_finite_generic("K", k.m.as_ref())?;
    well_posedness(p22, k11, "I - P22 K11")?;
    let (p11, p12, p21) = (p.m11(), p.m12(), p.m21());
    let (k12, k21, k22) = (k.m12(), k.m21(), k.m22());
    let i_pk = identity_minus_product(p22, k11); // I - P22 K11
    let i_kp = identity_minus_product(k11, p22); // I - K11 P22
    let x = solve(i_pk.as_ref(), p21); // (I - P22 K11)^-1 P21
    let y = solve(i_kp.as_ref(), k12); // (I - K11 P22)^-1 K12
    let top_left = p11 + p12 * k11 * &x;
    let top_right = p12 * &y;
    let bottom_left = k21 * &x;
    let bottom_right = k22 + k21 * p22 * &y;
    let (r1, c1) = (p.rows1, p.cols1);
    let (r2, c2) = (k22.nrows(), k22.ncols());
    let mut m = Mat::<T>::zeros(r1 + r2, c1 + c2);
    m.as_mut().submatrix_mut(0, 0, r1, c1).copy_from(&top_left);
    m.as_mut()
        .submatrix_mut(0, c1, r1, c2)
        .copy_from(&top_right);
    m.as_mut()
        .submatrix_mut(r1, 0, r2, c1)
        .copy_from(&bottom_left);
    m.as_mut()
        .submatrix_mut(r1, c1, r2, c2)
        .copy_from(&bottom_right);
    Partitioned::new(m, r1, c1)
}

/// `xdot = A x + B u`, `y = C x + D u` (shapes checked by [`StateSpace::new`]).
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    a: Mat<f64>,
    b: Mat<f64>,
    c: Mat<f64>,
    d: Mat<f64>,
}

impl StateSpace {
    /// Checks the shapes: `A` `n x n`, `B` `n x m`, `C` `p x n`, `D` `p x m`.
    pub fn new(a: Mat<f64>, b: Mat<f64>, c: Mat<f64>, d: Mat<f64>) -> Result<Self, LftError> {
        let n = a.nrows();
        ftc_core::matrix::expect_shape("A", a.as_ref(), n, n, "A must be square")?;
        if b.nrows() != n {
            return Err(shape_mismatch(
                "A",
                (n, n),
                "B",
                (b.nrows(), b.ncols()),
                "B needs one row per state",
            ));
        }
        if c.ncols() != n {
            return Err(shape_mismatch(
                "A",
                (n, n),
                "C",
                (c.nrows(), c.ncols()),
                "C needs one column per state",
            ));
        }
        ftc_core::matrix::expect_shape(
            "D",
            d.as_ref(),
            c.nrows(),
            b.ncols(),
            &format!("C is {}x{n} and B is {n}x{}", c.nrows(), b.ncols()),
        )?;
        for (name, x) in [("A", &a), ("B", &b), ("C", &c), ("D", &d)] {
            expect_finite(name, x.as_ref())?;
        }
        Ok(Self { a, b, c, d })
    }

    /// State matrix `A`, `n x n`.
    pub fn a(&self) -> MatRef<'_, f64> {
        self.a.as_ref()
    }
    /// Input matrix `B`, `n x m`.
    pub fn b(&self) -> MatRef<'_, f64> {
        self.b.as_ref()
    }
    /// Output matrix `C`, `p x n`.
    pub fn c(&self) -> MatRef<'_, f64> {
        self.c.as_ref()
    }
    /// Feedthrough matrix `D`, `p x m`.
    pub fn d(&self) -> MatRef<'_, f64> {
        self.d.as_ref()
    }

    /// `[A B; C D]`, partitioned with `A` as its top-left block.
    pub fn system_matrix(&self) -> Partitioned<f64> {
        let n = self.a.nrows();
        let (m, p) = (self.b.ncols(), self.c.nrows());
        let mut s = Mat::zeros(n + p, n + m);
        s.as_mut().submatrix_mut(0, 0, n, n).copy_from(&self.a);
        s.as_mut().submatrix_mut(0, n, n, m).copy_from(&self.b);
        s.as_mut().submatrix_mut(n, 0, p, n).copy_from(&self.c);
        s.as_mut().submatrix_mut(n, n, p, m).copy_from(&self.d);
        Partitioned {
            m: s,
            rows1: n,
            cols1: n,
        }
    }

    /// The transfer matrix at `s` as the upper LFT of Example 1:
    /// `F_u([A B; C D], I/s) = D + C (sI - A)^-1 B`.
    ///
    /// `s = 0` is refused (`I/s` does not exist; use a small nonzero `s`), and so is an
    /// `s` at (or numerically at) an eigenvalue of `A` (ill posed: `I - A/s` singular).
    pub fn transfer_at(&self, s: c64) -> Result<Mat<c64>, LftError> {
        if !(s.re.is_finite() && s.im.is_finite()) || (s.re == 0.0 && s.im == 0.0) {
            return Err(LftError::BadFrequency {
                re: s.re,
                im: s.im,
                why: "Example 1 closes the loop with I/s, which needs a finite s != 0",
            });
        }
        let n = self.a.nrows();
        let sys = self.system_matrix().m;
        let m = Mat::<c64>::from_fn(sys.nrows(), sys.ncols(), |i, j| c64::new(sys[(i, j)], 0.0));
        let inv_s = c64::new(1.0, 0.0) / s;
        let delta =
            Mat::<c64>::from_fn(n, n, |i, j| if i == j { inv_s } else { c64::new(0.0, 0.0) });
        upper_lft(m.as_ref(), delta.as_ref())
    }
}
