//! Popov-Belevitch-Hautus rank tests, and the Hamiltonian's distance to the imaginary axis.

use crate::dense::Dense;
use crate::{check_finite, check_square, expect_shape, RiccatiError};
use faer::{c64, Mat, MatRef};

/// A mode that fails a PBH test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PbhMode {
    /// The uncontrollable (or unobservable) eigenvalue `λ` of `A`, in rad/s when time is in
    /// seconds.
    pub eigenvalue: c64,
    /// 1-based index of the state with the largest weight in the mode's direction (the left
    /// null vector for controllability, the eigenvector for observability).
    pub dominant_state: usize,
    /// `σ_min` of the PBH matrix (with `B` or `C` scaled to the norm of `A`) divided by
    /// `√2 ‖A‖_F`; below the tolerance.
    pub relative_sigma_min: f64,
}

/// Eigenvalues of `A` whose PBH matrix `[A - λI, B]` loses rank (relative `σ_min` below
/// `tolerance`). With `only_unstable`, only modes with `Re λ >= 0` (to a relative 1e-9
/// margin) are tested: those are the ones that decide stabilizability.
///
/// Repeated eigenvalues are computed only to about `sqrt(eps)` in general, which is why the
/// default tolerance elsewhere is the lenient 1e-8.
pub fn uncontrollable_modes(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    tolerance: f64,
    only_unstable: bool,
) -> Result<Vec<PbhMode>, RiccatiError> {
    let n = check_square("A", a)?;
    expect_shape(
        "B",
        b,
        n,
        b.ncols(),
        &format!("B needs one row per state, A is {n}x{n}"),
    )?;
    check_finite("A", a)?;
    check_finite("B", b)?;
    let m = b.ncols();
    // Rank tests are not invariant under a change of state units, but controllability is:
    // balancing A by a diagonal similarity D (A -> D⁻¹AD, B -> D⁻¹B) first makes the
    // verdict the same whatever units the states were given in.
    let d = balance_diagonal(a);
    let a = &Mat::from_fn(n, n, |i, j| a[(i, j)] * d[j] / d[i]);
    let b = &Mat::from_fn(n, m, |i, j| b[(i, j)] / d[i]);
    let (a, b) = (a.as_ref(), b.as_ref());
    // Stabilizability does not change when B is scaled, so B is brought to the size of A
    // first; otherwise a large B would make every σ_min look small relative to the data.
    let a_norm = nonzero_norm(a);
    let b_factor = a_norm / nonzero_norm(b);
    let scale = a_norm * std::f64::consts::SQRT_2;
    pbh_modes(
        a,
        only_unstable,
        |lambda| {
            let pbh = Mat::<c64>::from_fn(n, n + m, |i, j| {
                if j < n {
                    let v = c64::new(a[(i, j)], 0.0);
                    if i == j {
                        v - lambda
                    } else {
                        v
                    }
                } else {
                    c64::new(b[(i, j - n)] * b_factor, 0.0)
                }
            });
            let svd = pbh.svd().ok()?;
            let s = svd.S().column_vector();
            let sigma_min = if m == 0 { 0.0 } else { s[n - 1].re };
            // Left null direction: the last left singular vector, back in the original
            // coordinates (a left vector u of D⁻¹AD is D⁻¹u for A).
            let u = svd.U();
            let weight = |x: usize| u[(x, n - 1)].norm() / d[x];
            let dominant = (0..n)
                .max_by(|&x, &y| weight(x).total_cmp(&weight(y)))
                .unwrap_or(0);
            Some((sigma_min / scale, dominant))
        },
        tolerance,
    )
}

/// Stabilizability of `(A, B)`: every mode with `Re λ >= 0` is reached by `B`.
pub fn check_stabilizable(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    tolerance: f64,
) -> Result<(), RiccatiError> {
    match uncontrollable_modes(a, b, tolerance, true)?.first() {
        None => Ok(()),
        Some(mode) => Err(RiccatiError::NotStabilizable {
            eigenvalue: mode.eigenvalue,
            dominant_state: mode.dominant_state,
            relative_sigma_min: mode.relative_sigma_min,
        }),
    }
}

/// Detectability of `(C, A)` (with `C = Q` for Assumption 4.3; `Q >= 0` has the same kernel
/// as `Q^{1/2}`): every mode with `Re λ >= 0` is seen by `C`.
pub fn check_detectable(
    c: MatRef<'_, f64>,
    a: MatRef<'_, f64>,
    tolerance: f64,
) -> Result<(), RiccatiError> {
    let n = check_square("A", a)?;
    expect_shape(
        "Q",
        c,
        c.nrows(),
        n,
        &format!("it needs one column per state, A is {n}x{n}"),
    )?;
    check_finite("A", a)?;
    check_finite("Q", c)?;
    let p = c.nrows();
    // As for stabilizability: balance A (C -> CD), then bring C to the size of A.
    let d = balance_diagonal(a);
    let a = &Mat::from_fn(n, n, |i, j| a[(i, j)] * d[j] / d[i]);
    let c = &Mat::from_fn(p, n, |i, j| c[(i, j)] * d[j]);
    let (a, c) = (a.as_ref(), c.as_ref());
    let a_norm = nonzero_norm(a);
    let c_factor = a_norm / nonzero_norm(c);
    let scale = a_norm * std::f64::consts::SQRT_2;
    let modes = pbh_modes(
        a,
        true,
        |lambda| {
            let pbh = Mat::<c64>::from_fn(n + p, n, |i, j| {
                if i < n {
                    let v = c64::new(a[(i, j)], 0.0);
                    if i == j {
                        v - lambda
                    } else {
                        v
                    }
                } else {
                    c64::new(c[(i - n, j)] * c_factor, 0.0)
                }
            });
            let svd = pbh.svd().ok()?;
            let s = svd.S().column_vector();
            let sigma_min = s[n - 1].re;
            // The mode's direction D v in the original coordinates.
            let v = svd.V();
            let weight = |x: usize| v[(x, n - 1)].norm() * d[x];
            let dominant = (0..n)
                .max_by(|&x, &y| weight(x).total_cmp(&weight(y)))
                .unwrap_or(0);
            Some((sigma_min / scale, dominant))
        },
        tolerance,
    )?;
    match modes.first() {
        None => Ok(()),
        Some(mode) => Err(RiccatiError::NotDetectable {
            eigenvalue: mode.eigenvalue,
            dominant_state: mode.dominant_state,
            relative_sigma_min: mode.relative_sigma_min,
        }),
    }
}

fn pbh_modes(
    a: MatRef<'_, f64>,
    only_unstable: bool,
    test: impl Fn(c64) -> Option<(f64, usize)>,
    tolerance: f64,
) -> Result<Vec<PbhMode>, RiccatiError> {
    let n = a.nrows();
    let eigenvalues = a
        .eigenvalues()
        .map_err(|_| RiccatiError::SchurFailed { n })?;
    // Eigenvalue comparisons are on the scale of A alone: B or Q being large says nothing
    // about how close two eigenvalues of A are or how stable a mode is.
    let a_scale = nonzero_norm(a);
    let margin = 1e-9 * a_scale;
    let mut modes = Vec::new();
    for (k, &lambda) in eigenvalues.iter().enumerate() {
        if only_unstable && lambda.re < -margin {
            continue;
        }
        // Conjugate pairs are tested once, from the member with Im >= 0.
        if lambda.im < 0.0 {
            continue;
        }
        // Repeated eigenvalues are tested once.
        if eigenvalues[..k]
            .iter()
            .any(|mu| (mu - lambda).norm() <= 1e-7 * a_scale)
        {
            continue;
        }
        if let Some((relative_sigma_min, dominant)) = test(lambda) {
            if relative_sigma_min <= tolerance {
                modes.push(PbhMode {
                    eigenvalue: lambda,
                    dominant_state: dominant + 1,
                    relative_sigma_min,
                });
            }
        }
    }
    Ok(modes)
}

/// Powers of two `d` such that `D⁻¹AD` has rows and columns of comparable size
/// (Parlett-Reinsch, as LAPACK's `gebal` without permutations); `d = 1` where a row or column
/// is zero off the diagonal. Exact in floating point: only exponents change.
fn balance_diagonal(a: MatRef<'_, f64>) -> Vec<f64> {
    let n = a.nrows();
    let mut d = vec![1.0f64; n];
    for _sweep in 0..100 {
        let mut changed = false;
        for i in 0..n {
            let (mut c, mut r) = (0.0, 0.0);
            for j in 0..n {
                if j != i {
                    c += (a[(j, i)] * d[i] / d[j]).abs();
                    r += (a[(i, j)] * d[j] / d[i]).abs();
                }
            }
            if c == 0.0 || r == 0.0 || !c.is_finite() || !r.is_finite() {
                continue;
            }
            let f = 2f64.powi(((r / c).log2() / 2.0).round() as i32);
            if f != 1.0 && (c * f + r / f) < 0.95 * (c + r) {
                let new = d[i] * f;
                if (1e-150..1e150).contains(&new) {
                    d[i] = new;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    d
}

/// Frobenius norm, or 1 for a zero matrix (so that ratios stay finite).
fn nonzero_norm(m: MatRef<'_, f64>) -> f64 {
    let v = frobenius(m);
    if v > 0.0 && v.is_finite() {
        v
    } else {
        1.0
    }
}

fn frobenius(m: MatRef<'_, f64>) -> f64 {
    m.norm_l2()
}

/// The eigenvalue of the Hamiltonian `[A, -G; -Q, -A']` nearest the imaginary axis and its
/// distance `|Re λ| / ‖H‖_F`. `None` if the eigenvalue solver fails.
pub(crate) fn hamiltonian_nearest_axis(a: &Dense, g: &Dense, q: &Dense) -> Option<(c64, f64)> {
    let n = a.rows;
    let h = Mat::<f64>::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, true) => a.at(i, j),
        (true, false) => -g.at(i, j - n),
        (false, true) => -q.at(i - n, j),
        (false, false) => -a.at(j - n, i - n),
    });
    let norm = h.norm_l2().max(f64::MIN_POSITIVE);
    let eigenvalues = h.eigenvalues().ok()?;
    let nearest = eigenvalues
        .into_iter()
        .min_by(|x, y| x.re.abs().total_cmp(&y.re.abs()))?;
    Some((nearest, nearest.re.abs() / norm))
}
