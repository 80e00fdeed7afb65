//! Polytopic models (2.11)-(2.12): `[A(θ) B(θ)] = Σ θ_v [A_v B_v]`, `θ_v >= 0`, `Σ θ_v = 1`.
//!
//! The thesis writes `Ω(θ) = Ω0 + Σ Ω_i θ_i`; with `Σ θ_i = 1` that is the convex hull of
//! the vertices `Ω0 + Ω_i`, which is how this module stores it.

use crate::error::{shape_mismatch, LftError};
use faer::{Mat, MatRef};
use ftc_core::matrix::expect_finite;

/// Tolerance on `Σ θ = 1` and `θ >= 0` in [`PolytopicModel::evaluate`].
pub const CONVEX_TOLERANCE: f64 = 1e-12;

/// The convex hull of vertex models `(A_v, B_v)`, all of the same shape.
#[derive(Debug, Clone, PartialEq)]
pub struct PolytopicModel {
    vertices: Vec<(Mat<f64>, Mat<f64>)>,
}

/// The answer of a membership test, with its certificate.
///
/// `theta` are convex coordinates (nonnegative, summing to 1) of the point of the hull the
/// test found; `distance_upper` is the Frobenius distance from the queried `[A B]` to that
/// point, so `distance_upper <= tolerance` proves membership to that tolerance.
/// `distance_lower` is a lower bound on the distance from `[A B]` to the hull (the residual
/// of a relaxed problem at its optimum; 0 if the solver stopped at its iteration limit), so
/// `distance_lower > tolerance` proves that the point is outside.
#[derive(Debug, Clone, PartialEq)]
pub struct Membership {
    /// `distance_upper <= tolerance`: the point is in the hull to the tolerance.
    pub inside: bool,
    /// Convex coordinates (one per vertex, `>= 0`, sum 1) of the nearest hull point found.
    pub theta: Vec<f64>,
    /// Frobenius distance from `[A B]` to `Σ θ_v [A_v B_v]`: an upper bound on the distance to
    /// the hull, recomputed from the vertices.
    pub distance_upper: f64,
    /// A lower bound on the distance to the hull (0 when the solver stopped at its limit).
    pub distance_lower: f64,
    /// The absolute tolerance used: the caller's relative tolerance times the largest
    /// entry of the vertices (at least 1).
    pub tolerance: f64,
}

impl PolytopicModel {
    /// A polytope from its vertices; at least one, all of one shape (`A_v` square, `B_v`
    /// with as many rows), all finite.
    pub fn new(vertices: Vec<(Mat<f64>, Mat<f64>)>) -> Result<Self, LftError> {
        let Some((a0, b0)) = vertices.first() else {
            return Err(LftError::Empty {
                what: "polytope vertices",
            });
        };
        let n = a0.nrows();
        let m = b0.ncols();
        for (v, (a, b)) in vertices.iter().enumerate() {
            if a.nrows() != n || a.ncols() != n {
                return Err(shape_mismatch(
                    &format!("A of vertex {}", v + 1),
                    (a.nrows(), a.ncols()),
                    "A of vertex 1",
                    (n, a0.ncols()),
                    "every vertex has a square A of one size",
                ));
            }
            if b.nrows() != n || b.ncols() != m {
                return Err(shape_mismatch(
                    &format!("B of vertex {}", v + 1),
                    (b.nrows(), b.ncols()),
                    "B of vertex 1",
                    (n, m),
                    "every vertex has a B of one shape",
                ));
            }
            expect_finite(&format!("A of vertex {}", v + 1), a.as_ref())?;
            expect_finite(&format!("B of vertex {}", v + 1), b.as_ref())?;
        }
        Ok(Self { vertices })
    }

    /// The vertices `(A_v, B_v)` of (2.12), `A_v` `n x n` and `B_v` `n x m`, in input order.
    pub fn vertices(&self) -> &[(Mat<f64>, Mat<f64>)] {
        &self.vertices
    }

    /// Number of states `n`.
    pub fn n_states(&self) -> usize {
        self.vertices[0].0.nrows()
    }

    /// Number of inputs `m`.
    pub fn n_inputs(&self) -> usize {
        self.vertices[0].1.ncols()
    }

    /// `(A(θ), B(θ))` (2.12) at convex coordinates θ (one per vertex, `>= 0`, sum 1, both
    /// to [`CONVEX_TOLERANCE`]).
    pub fn evaluate(&self, theta: &[f64]) -> Result<(Mat<f64>, Mat<f64>), LftError> {
        if theta.len() != self.vertices.len() {
            return Err(LftError::Length {
                what: "θ",
                found: theta.len(),
                expected: self.vertices.len(),
                why: "one convex coordinate per vertex".into(),
            });
        }
        if let Some((i, &t)) = theta
            .iter()
            .enumerate()
            .find(|(_, t)| t.is_nan() || **t < -CONVEX_TOLERANCE)
        {
            return Err(LftError::NotConvex {
                why: format!("θ_{} = {t:e}", i + 1),
                tolerance: CONVEX_TOLERANCE,
            });
        }
        let sum: f64 = theta.iter().sum();
        if (sum - 1.0).abs() > CONVEX_TOLERANCE * theta.len() as f64 {
            return Err(LftError::NotConvex {
                why: format!("Σθ = {sum:.17}"),
                tolerance: CONVEX_TOLERANCE,
            });
        }
        let (n, m) = (self.n_states(), self.n_inputs());
        let mut a = Mat::zeros(n, n);
        let mut b = Mat::zeros(n, m);
        for (t, (av, bv)) in theta.iter().zip(&self.vertices) {
            a += *t * av;
            b += *t * bv;
        }
        Ok((a, b))
    }

    /// Is `(A, B)` in the convex hull of the vertices, to `relative_tolerance` times the
    /// largest vertex entry (Frobenius distance of `[A B]`)?
    ///
    /// Solved as a nonnegative least-squares problem (Lawson-Hanson active set) for
    /// `min ‖Σ θ_v ([A_v B_v] - [A B])‖² + w² (Σ θ_v - 1)²`, `θ >= 0`, whose answer gives
    /// both bounds of [`Membership`].
    pub fn membership(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        relative_tolerance: f64,
    ) -> Result<Membership, LftError> {
        let (n, m) = (self.n_states(), self.n_inputs());
        if a.nrows() != n || a.ncols() != n || b.nrows() != n || b.ncols() != m {
            return Err(shape_mismatch(
                "[A B] queried",
                (a.nrows(), a.ncols() + b.ncols()),
                "[A B] of the vertices",
                (n, n + m),
                "membership compares models of one shape",
            ));
        }
        expect_finite("A", a)?;
        expect_finite("B", b)?;
        let scale = self
            .vertices
            .iter()
            .map(|(av, bv)| {
                ftc_core::matrix::max_abs(av.as_ref()).max(ftc_core::matrix::max_abs(bv.as_ref()))
            })
            .fold(1.0_f64, f64::max);
        let tolerance = relative_tolerance * scale;
        let nv = self.vertices.len();
        let dim = n * n + n * m;
        // Columns p_v = vec([A_v B_v] - [A B]); the sum row has the weight w of the
        // largest column: any w > 0 gives a valid lower bound, and a w far above the
        // columns would drown the fit in the stopping test of the NNLS.
        let mut c = Mat::zeros(dim + 1, nv);
        let mut max_col = 0.0_f64;
        for (v, (av, bv)) in self.vertices.iter().enumerate() {
            let mut r = 0;
            let mut norm2 = 0.0;
            for j in 0..n {
                for i in 0..n {
                    let x = av[(i, j)] - a[(i, j)];
                    c[(r, v)] = x;
                    norm2 += x * x;
                    r += 1;
                }
            }
            for j in 0..m {
                for i in 0..n {
                    let x = bv[(i, j)] - b[(i, j)];
                    c[(r, v)] = x;
                    norm2 += x * x;
                    r += 1;
                }
            }
            max_col = max_col.max(norm2.sqrt());
        }
        let w = if max_col > 0.0 { max_col } else { 1.0 };
        let mut d = vec![0.0; dim + 1];
        for v in 0..nv {
            c[(dim, v)] = w;
        }
        d[dim] = w;
        let (theta_raw, optimal) = nnls(c.as_ref(), &d);
        let residual = |theta: &[f64], rows: usize| -> f64 {
            (0..rows)
                .map(|r| {
                    let x: f64 = (0..nv).map(|v| c[(r, v)] * theta[v]).sum::<f64>() - d[r];
                    x * x
                })
                .sum::<f64>()
                .sqrt()
        };
        // Only the optimum of the relaxation bounds the distance from below.
        let distance_lower = if optimal {
            residual(&theta_raw, dim + 1)
        } else {
            0.0
        };
        let sum: f64 = theta_raw.iter().sum();
        let theta: Vec<f64> = if sum > 0.0 {
            theta_raw.iter().map(|t| t / sum).collect()
        } else {
            vec![1.0 / nv as f64; nv]
        };
        let distance_upper = residual(&theta, dim);
        Ok(Membership {
            inside: distance_upper <= tolerance,
            theta,
            distance_upper,
            distance_lower,
            tolerance,
        })
    }

    /// Does this polytope contain `other`? True when every vertex of `other` is a member
    /// (to `relative_tolerance`); returns the first vertex that is not, with its answer.
    pub fn contains(
        &self,
        other: &PolytopicModel,
        relative_tolerance: f64,
    ) -> Result<Option<(usize, Membership)>, LftError> {
        for (v, (a, b)) in other.vertices.iter().enumerate() {
            let answer = self.membership(a.as_ref(), b.as_ref(), relative_tolerance)?;
            if !answer.inside {
                return Ok(Some((v, answer)));
            }
        }
        Ok(None)
    }
}

/// Lawson-Hanson nonnegative least squares `min ‖C x - d‖`, `x >= 0`; the flag says
/// whether it stopped at a point satisfying the optimality conditions (rather than at its
/// iteration limit).
fn nnls(c: MatRef<'_, f64>, d: &[f64]) -> (Vec<f64>, bool) {
    let (rows, cols) = (c.nrows(), c.ncols());
    let mut x = vec![0.0; cols];
    let mut passive = vec![false; cols];
    let col_norm = (0..cols)
        .map(|j| (0..rows).map(|i| c[(i, j)].powi(2)).sum::<f64>().sqrt())
        .fold(0.0_f64, f64::max);
    let d_norm = d.iter().map(|v| v * v).sum::<f64>().sqrt();
    // The rounding error of the gradient C'(d - Cx): about eps rows ‖C‖ ‖d‖.
    let tol = 10.0 * f64::EPSILON * (rows as f64) * col_norm * d_norm;
    let gradient = |x: &[f64]| -> Vec<f64> {
        let r: Vec<f64> = (0..rows)
            .map(|i| d[i] - (0..cols).map(|j| c[(i, j)] * x[j]).sum::<f64>())
            .collect();
        (0..cols)
            .map(|j| (0..rows).map(|i| c[(i, j)] * r[i]).sum())
            .collect()
    };
    for _outer in 0..3 * cols + 10 {
        let w = gradient(&x);
        let candidate = (0..cols)
            .filter(|&j| !passive[j])
            .max_by(|&p, &q| w[p].total_cmp(&w[q]));
        let Some(t) = candidate else {
            return (x, true);
        };
        if w[t] <= tol {
            return (x, true);
        }
        passive[t] = true;
        for _inner in 0..3 * cols + 10 {
            let set: Vec<usize> = (0..cols).filter(|&j| passive[j]).collect();
            let z_set = least_squares_columns(c, d, &set);
            let mut z = vec![0.0; cols];
            for (&j, &v) in set.iter().zip(&z_set) {
                z[j] = v;
            }
            if set.iter().all(|&j| z[j] > 0.0) {
                x = z;
                break;
            }
            let alpha = set
                .iter()
                .filter(|&&j| z[j] <= 0.0)
                .map(|&j| x[j] / (x[j] - z[j]))
                .fold(f64::INFINITY, f64::min);
            for j in 0..cols {
                x[j] += alpha * (z[j] - x[j]);
            }
            for &j in &set {
                if x[j] <= 1e-15 {
                    x[j] = 0.0;
                    passive[j] = false;
                }
            }
        }
    }
    (x, false)
}

/// Least squares on a subset of columns by SVD (robust to nearly dependent columns).
fn least_squares_columns(c: MatRef<'_, f64>, d: &[f64], set: &[usize]) -> Vec<f64> {
    let rows = c.nrows();
    let k = set.len();
    let sub = Mat::from_fn(rows, k, |i, j| c[(i, set[j])]);
    let Ok(svd) = sub.thin_svd() else {
        return vec![0.0; k];
    };
    let (u, s, v) = (svd.U(), svd.S().column_vector(), svd.V());
    let smax = if k > 0 { s[0] } else { 0.0 };
    let cutoff = smax * 1e-13 * rows.max(k) as f64;
    let mut x = vec![0.0; k];
    for p in 0..k {
        if s[p] <= cutoff {
            continue;
        }
        let coef: f64 = (0..rows).map(|i| u[(i, p)] * d[i]).sum::<f64>() / s[p];
        for (j, xj) in x.iter_mut().enumerate() {
            *xj += coef * v[(j, p)];
        }
    }
    x
}
