//! The continuous algebraic Riccati equation and the LQR gain.

use crate::dense::{
    cholesky_in_place, cholesky_solve_in_place, dot, dot_fixed, gemm, invert_in_place,
    invert_work_len, lower_solve_in_place, lstsq_in_place, mul, sign_update, split_exponent, Dense,
};
use crate::eigen_update::perturbed_eigenvalues;
use crate::lyapunov::lyapunov_with_schur;
use crate::pbh::{hamiltonian_nearest_axis, uncontrollable_modes};
use crate::schur::{real_schur, RealSchur};
use crate::{check_finite, check_square, expect_shape, RiccatiError};
use faer::{c64, Mat, MatRef, Side};
use ftc_core::matrix::expect_symmetric;

/// Tuning of [`solve_care_with`]; the defaults suit every problem in this project.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CareOptions {
    /// Symplectic diagonal balancing of the Hamiltonian (powers of two, exact).
    pub balance: bool,
    /// Cap on sign-function iterations before giving up.
    pub max_sign_iterations: usize,
    /// Cap on Newton-Kleinman refinement steps.
    pub max_newton_steps: usize,
    /// Relative asymmetry tolerated in `Q` and `R` (they are symmetrised afterwards).
    pub symmetry_tolerance: f64,
    /// Relative tolerance of the PBH rank tests used to diagnose a failure.
    pub rank_tolerance: f64,
}

impl Default for CareOptions {
    fn default() -> Self {
        Self {
            balance: true,
            max_sign_iterations: 100,
            max_newton_steps: 6,
            symmetry_tolerance: 1e-10,
            rank_tolerance: 1e-8,
        }
    }
}

/// How a CARE solution was obtained and how good it is.
#[derive(Debug, Clone, PartialEq)]
pub struct CareReport {
    /// `‖A'X + XA - XGX + Q‖_F / (‖A'X‖_F + ‖XA‖_F + ‖XGX‖_F + ‖Q‖_F)`, `G = BR⁻¹B'`,
    /// evaluated on the original (unbalanced) data.
    pub relative_residual: f64,
    /// Largest real part of the closed-loop eigenvalues (negative: stabilizing).
    pub max_closed_loop_real_part: f64,
    /// Matrix-sign-function iterations on the Hamiltonian before the refinement took over.
    pub sign_iterations: usize,
    /// Newton-Kleinman refinement steps (one Lyapunov solve each) taken after the sign function.
    pub newton_steps: usize,
    /// Whether balancing changed the problem (some scaling factor differed from 1).
    pub balanced: bool,
    /// The algorithm used, as a human-readable name (today always the sign function followed by
    /// Newton-Kleinman refinement).
    pub method: &'static str,
}

/// The stabilizing solution of a CARE.
#[derive(Debug, Clone, PartialEq)]
pub struct CareSolution {
    /// Symmetric stabilizing solution `X`.
    pub x: Mat<f64>,
    /// Eigenvalues of `A - BR⁻¹B'X`, sorted by real then imaginary part.
    pub closed_loop_poles: Vec<c64>,
    /// How it was computed and how good it is (residual checked on the original data).
    pub report: CareReport,
}

/// An LQR design: `u = Kx`, `K = -R⁻¹B'X` (thesis (4.4)).
#[derive(Debug, Clone, PartialEq)]
pub struct LqrSolution {
    /// Gain `K = -R⁻¹B'X`, `m x n` (inputs by states).
    pub k: Mat<f64>,
    /// Symmetric stabilizing CARE solution `X`, `n x n`.
    pub x: Mat<f64>,
    /// Eigenvalues of `A + BK`, sorted by real then imaginary part.
    pub closed_loop_poles: Vec<c64>,
    /// How `X` was computed and how good it is.
    pub report: CareReport,
}

const METHOD: &str = "matrix sign function (determinant scaling) + Newton-Kleinman refinement";

/// Stabilizing solution of `A'X + XA - XBR⁻¹B'X + Q = 0` with default options.
pub fn solve_care(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
) -> Result<CareSolution, RiccatiError> {
    solve_care_with(a, b, q, r, &CareOptions::default())
}

/// The LQR gain `K = -R⁻¹B'X` from the stabilizing CARE solution.
pub fn lqr(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
) -> Result<LqrSolution, RiccatiError> {
    let sol = solve_care(a, b, q, r)?;
    let k = lqr_gain(b, r, sol.x.as_ref())?;
    Ok(LqrSolution {
        k,
        x: sol.x,
        closed_loop_poles: sol.closed_loop_poles,
        report: sol.report,
    })
}

/// `K = -R⁻¹B'X` through a Cholesky factor of `R`.
pub(crate) fn lqr_gain(
    b: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
    x: MatRef<'_, f64>,
) -> Result<Mat<f64>, RiccatiError> {
    let llt = cholesky(r)?;
    let btx = b.transpose() * x;
    let mut k = faer::linalg::solvers::Solve::solve(&llt, &btx);
    for v in k.as_mut().col_iter_mut().flat_map(|c| c.iter_mut()) {
        *v = -*v;
    }
    Ok(k)
}

fn cholesky(r: MatRef<'_, f64>) -> Result<faer::linalg::solvers::Llt<f64>, RiccatiError> {
    let r_sym = ftc_core::matrix::symmetrize(r);
    r_sym.llt(Side::Lower).map_err(|_| {
        let min_eigenvalue = r_sym
            .self_adjoint_eigenvalues(Side::Lower)
            .ok()
            .and_then(|v| v.first().copied())
            .unwrap_or(f64::NAN);
        RiccatiError::RNotPositiveDefinite { min_eigenvalue }
    })
}

/// Stabilizing solution of `A'X + XA - XBR⁻¹B'X + Q = 0`.
///
/// Checks: shapes, finiteness, symmetry of `Q` and `R`, `R > 0`. A failure to find a
/// stabilizing solution is diagnosed: an uncontrollable unstable mode gives
/// [`RiccatiError::NotStabilizable`], a Hamiltonian eigenvalue on the imaginary axis
/// [`RiccatiError::HamiltonianImaginaryAxis`].
pub fn solve_care_with(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
    options: &CareOptions,
) -> Result<CareSolution, RiccatiError> {
    check_lq_shapes(a, b, q, r)?;
    // The checks run on dense copies; the faer-based ones only explain a failure.
    let (ad, bd, mut qd, rd) = (
        Dense::from_faer(a),
        Dense::from_faer(b),
        Dense::from_faer(q),
        Dense::from_faer(r),
    );
    if ![&ad, &bd, &qd, &rd].iter().all(|m| m.is_finite()) {
        for (name, mat) in [("A", a), ("B", b), ("Q", q), ("R", r)] {
            check_finite(name, mat)?;
        }
    }
    for (name, dense, mat) in [("Q", &qd, q), ("R", &rd, r)] {
        if !dense.is_symmetric(options.symmetry_tolerance) {
            expect_symmetric(name, mat, options.symmetry_tolerance)?;
        }
    }
    let g = input_weight(&bd, &rd).map_or_else(|| Err(cholesky(r).err()), Ok);
    let g = match g {
        Ok(g) => g,
        Err(Some(e)) => return Err(e),
        // Our factorization refused what faer's accepts (R barely definite): faer's factor.
        Err(None) => input_weight_faer(b, r)?,
    };
    qd.symmetrize();
    let outcome = care_core(&ad, &g, &qd, options);
    if outcome
        .as_ref()
        .map_or(true, |sol| sol.report.max_closed_loop_real_part >= 0.0)
    {
        // Entries near the overflow threshold break the Hamiltonian's products before any
        // structural reason can be seen: say that, not what the wreckage looks like.
        if let Some(e) = overflow(&[
            ("A", &ad),
            ("B", &bd),
            ("Q", &qd),
            ("R", &rd),
            ("B R^-1 B'", &g),
        ]) {
            return Err(e);
        }
    }
    match outcome {
        Ok(sol) if sol.report.max_closed_loop_real_part < 0.0 => Ok(sol),
        Ok(sol) => Err(diagnose(a, b, &ad, &g, &qd, options).unwrap_or(
            RiccatiError::NotStabilizing {
                max_real_part: sol.report.max_closed_loop_real_part,
            },
        )),
        Err(e) => Err(diagnose(a, b, &ad, &g, &qd, options).unwrap_or_else(|| {
            // Name the Hamiltonian eigenvalue nearest the axis, which the iteration cannot know.
            match e {
                RiccatiError::NotConverged {
                    iterations,
                    last_change,
                    ..
                } => RiccatiError::NotConverged {
                    iterations,
                    last_change,
                    nearest: hamiltonian_nearest_axis(&ad, &g, &qd)
                        .map_or(c64::new(f64::NAN, f64::NAN), |(z, _)| z),
                },
                other => other,
            }
        })),
    }
}

/// The magnitude beyond which a CARE's data is refused once its solve has failed: products of
/// two entries of this size (`B R^-1 B'`, `X G X`) overflow `f64` (`sqrt(f64::MAX)` is
/// about 1.3e154).
pub const OVERFLOW_MAGNITUDE: f64 = 1e150;

/// The first matrix with an entry beyond [`OVERFLOW_MAGNITUDE`] or not finite, as an error.
fn overflow(mats: &[(&str, &Dense)]) -> Option<RiccatiError> {
    mats.iter().find_map(|(name, m)| {
        let largest = m.data.iter().fold(0.0_f64, |a, v| {
            if v.is_nan() {
                f64::INFINITY
            } else {
                a.max(v.abs())
            }
        });
        (largest > OVERFLOW_MAGNITUDE).then(|| RiccatiError::Overflow {
            name: (*name).to_string(),
            largest,
            limit: OVERFLOW_MAGNITUDE,
        })
    })
}

/// Shapes and finiteness of the data of a linear-quadratic problem; returns `(n, m)`.
pub(crate) fn check_lq_data(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
) -> Result<(usize, usize), RiccatiError> {
    let nm = check_lq_shapes(a, b, q, r)?;
    for (name, mat) in [("A", a), ("B", b), ("Q", q), ("R", r)] {
        check_finite(name, mat)?;
    }
    Ok(nm)
}

/// Shapes of the data of a linear-quadratic problem; returns `(n, m)`.
fn check_lq_shapes(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
) -> Result<(usize, usize), RiccatiError> {
    let n = check_square("A", a)?;
    let m = b.ncols();
    // The explanations are formatted only on a mismatch (they were an allocation per solve).
    if b.nrows() != n {
        expect_shape(
            "B",
            b,
            n,
            m,
            &format!("B needs one row per state, A is {n}x{n}"),
        )?;
    }
    if (q.nrows(), q.ncols()) != (n, n) {
        expect_shape("Q", q, n, n, &format!("Q must match A ({n}x{n})"))?;
    }
    if (r.nrows(), r.ncols()) != (m, m) {
        expect_shape(
            "R",
            r,
            m,
            m,
            &format!("R must be square with one row per input, B is {n}x{m}"),
        )?;
    }
    Ok((n, m))
}

crate::simd::compiled_for_paths! {
    /// `G = B R⁻¹ B'` as `M M'` with `M = B L⁻ᵀ`, `R = L L'` (symmetric by construction),
    /// or `None` when `R` (symmetrized) is not positive definite to working precision.
    /// Compiled for each path like the solve.
    fn input_weight(b: &Dense, r: &Dense) -> Option<Dense> = input_weight_impl;
}

#[inline(always)]
fn input_weight_impl(b: &Dense, r: &Dense) -> Option<Dense> {
    let (n, m) = (b.rows, b.cols);
    let diagonal = (0..m).all(|j| (0..m).all(|i| i == j || r.at(i, j) == 0.0));
    let bl = if diagonal {
        // R = diag(r): L⁻¹ = diag(1/√r), as the general path below computes it, so the
        // thesis's R = I costs no factorization.
        let mut bl = b.clone();
        for (j, col) in bl.data.chunks_exact_mut(n).enumerate() {
            let r_jj = r.at(j, j);
            if !(r_jj > 0.0 && r_jj.is_finite()) {
                return None;
            }
            let s = 1.0 / r_jj.sqrt();
            col.iter_mut().for_each(|v| *v *= s);
        }
        bl
    } else {
        let mut l = r.clone();
        l.symmetrize();
        cholesky_in_place(&mut l)?;
        // L⁻¹, then the product as an n-row product with a transposed right factor (the
        // small-matrix kernel's fast path).
        let mut l_inv = Dense::identity(m);
        lower_solve_in_place(&l, &mut l_inv);
        let mut bl = Dense::zeros(n, m);
        gemm(1.0, b, false, &l_inv, true, 0.0, &mut bl);
        bl
    };
    let mut g = Dense::zeros(n, n);
    gemm(1.0, &bl, false, &bl, true, 0.0, &mut g);
    g.symmetrize();
    g.is_finite().then_some(g)
}

/// [`input_weight`] through faer's Cholesky, for an `R` at the edge of definiteness.
fn input_weight_faer(b: MatRef<'_, f64>, r: MatRef<'_, f64>) -> Result<Dense, RiccatiError> {
    let llt = cholesky(r)?;
    let mut lb = b.transpose().to_owned();
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(
        llt.L(),
        lb.as_mut(),
        faer::Par::Seq,
    );
    let lb = Dense::from_faer(lb.as_ref());
    let mut g = mul(&lb, true, &lb, false);
    g.symmetrize();
    Ok(g)
}

crate::simd::compiled_for_paths! {
    /// Solves the CARE written as `A'X + XA - XGX + Q = 0` and reports on it.
    ///
    /// The kernels are small-matrix loops that the compiler vectorises; the whole solve is
    /// compiled once per path of [`crate::simd`] and the path in force picked at run time.
    pub(crate) fn care_core(
        a: &Dense,
        g: &Dense,
        q: &Dense,
        options: &CareOptions,
    ) -> Result<CareSolution, RiccatiError> = care_core_impl;
}

#[inline(always)]
fn care_core_impl(
    a: &Dense,
    g: &Dense,
    q: &Dense,
    options: &CareOptions,
) -> Result<CareSolution, RiccatiError> {
    let n = a.rows;
    let d = if options.balance {
        symplectic_balance(a, g, q)
    } else {
        vec![1.0; n]
    };
    let balanced = d.iter().any(|&v| v != 1.0);
    let d_inv: Vec<f64> = d.iter().map(|v| 1.0 / v).collect();
    let (ab, gb, qb) = if balanced {
        (
            // Multiplying by the exact inverse powers of two rounds as dividing would.
            scaled(a, &d_inv, &d),
            scaled(g, &d_inv, &d_inv),
            scaled(q, &d, &d),
        )
    } else {
        (a.clone(), g.clone(), q.clone())
    };
    let (mut xb, sign_iterations) = sign_function_solution(&ab, &gb, &qb, options)?;
    let newton = newton_refine(&ab, &gb, &qb, &mut xb, options.max_newton_steps)?;
    let (newton_steps, res) = (newton.steps, newton.residual);
    // The closed loop's eigenvalues from the Newton step's Schur form, moved to first order
    // by the correction applied since: E = -Z'GΔZ in that basis (balancing is a similarity,
    // so these are the original closed loop's eigenvalues too).
    let updated = newton.last_schur.and_then(|(schur, applied)| {
        let e = match applied {
            None => Dense::zeros(n, n),
            Some(delta) => {
                let gd = mul(&gb, false, &delta, false);
                let zgd = mul(&schur.z, true, &gd, false);
                let mut e = Dense::zeros(n, n);
                gemm(-1.0, &zgd, false, &schur.z, false, 0.0, &mut e);
                e
            }
        };
        perturbed_eigenvalues(&schur, &e)
    });
    let x = if balanced {
        scaled(&xb, &d_inv, &d_inv)
    } else {
        xb
    };
    // The residual on the original data. The balanced data, X and every product in the
    // residual differ from the original ones by the powers of two d_i d_j, which floating
    // point carries exactly (same operations in the same order, each scaled), so entry (i, j)
    // of the balanced residual and of its terms is exactly d_i d_j times the original one:
    // scaling back gives the residual of the returned X on the original data without
    // evaluating it again. Scalings far from 1 could underflow or overflow in between, so
    // those are evaluated directly.
    let moderate = d
        .iter()
        .all(|&v| (2f64.powi(-64)..=2f64.powi(64)).contains(&v));
    let relative_residual = if !balanced {
        res.relative(&qb, None)
    } else if moderate {
        res.relative(&qb, Some(&d_inv))
    } else {
        residual(a, g, q, &x).1
    };
    let (eig_re, eig_im) = match updated {
        Some(eigenvalues) => eigenvalues,
        None => {
            // Closed loop A - G X on the original data, afresh.
            let mut acl = a.clone();
            gemm(-1.0, g, false, &x, false, 1.0, &mut acl);
            let schur = real_schur(&acl, false).map_err(|_| RiccatiError::SchurFailed { n })?;
            (schur.eig_re, schur.eig_im)
        }
    };
    let mut poles: Vec<c64> = eig_re
        .iter()
        .zip(&eig_im)
        .map(|(&re, &im)| c64::new(re, im))
        .collect();
    sort_poles(&mut poles);
    let max_closed_loop_real_part = poles.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max);
    Ok(CareSolution {
        x: x.to_faer(),
        closed_loop_poles: poles,
        report: CareReport {
            relative_residual,
            max_closed_loop_real_part,
            sign_iterations,
            newton_steps,
            balanced,
            method: METHOD,
        },
    })
}

/// `diag(row) M diag(col)`, column by column (the balancing's exact power-of-two scalings).
#[inline(always)]
fn scaled(m: &Dense, row: &[f64], col: &[f64]) -> Dense {
    let mut out = m.clone();
    for (c, &cj) in out.data.chunks_exact_mut(m.rows).zip(col) {
        for (v, &ri) in c.iter_mut().zip(row) {
            *v *= ri * cj;
        }
    }
    out
}

pub(crate) fn sort_poles(poles: &mut [c64]) {
    poles.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
}

/// Powers of two `d` such that `diag(D, D⁻¹)` balances the Hamiltonian
/// `[A, -G; -Q, -A']`: for each state `i`, column `i` of `[A; Q]` against row `i` of `[A, G]`
/// (the symplectic pair `i`, `n + i` is scaled together, so the structure is kept).
#[inline(always)]
fn symplectic_balance(a: &Dense, g: &Dense, q: &Dense) -> Vec<f64> {
    let n = a.rows;
    let mut d = vec![1.0f64; n];
    // Column sums of |A| (off the diagonal) and |Q| against row sums of |A| and |G|, all with
    // the current scaling: c_i = d_i (sum_j |a_ji| / d_j + sum_j |q_ji| d_j),
    // r_i = (sum_j |a_ij| d_j + sum_j |g_ij| / d_j) / d_i. Each is one dot product of length
    // 2n: column i of [|A|; |Q|] against [1/d; d], and column i of [|A|'; |G|] against
    // [d; 1/d] (|A| transposed there, so that both run down contiguous columns).
    let nn = 2 * n;
    let mut col_weights = vec![0.0f64; nn * n];
    let mut row_weights = vec![0.0f64; nn * n];
    for i in 0..n {
        let (cw, rw) = (
            &mut col_weights[i * nn..(i + 1) * nn],
            &mut row_weights[i * nn..(i + 1) * nn],
        );
        let span = i * n..(i + 1) * n;
        for (w, v) in cw[..n].iter_mut().zip(&a.data[span.clone()]) {
            *w = v.abs();
        }
        for (w, v) in cw[n..].iter_mut().zip(&q.data[span.clone()]) {
            *w = v.abs();
        }
        for (w, v) in rw[n..].iter_mut().zip(&g.data[span]) {
            *w = v.abs();
        }
        for (j, w) in rw[..n].iter_mut().enumerate() {
            *w = a.at(i, j).abs();
        }
        // Off the diagonal of A only.
        cw[i] = 0.0;
        rw[i] = 0.0;
    }
    // [1/d; d] and [d; 1/d], kept in step with d.
    let mut inv_then_d = vec![1.0f64; nn];
    let mut d_then_inv = vec![1.0f64; nn];
    for _sweep in 0..30 {
        let mut changed = false;
        for i in 0..n {
            let c = d[i] * weighted_sum(&col_weights[i * nn..(i + 1) * nn], &inv_then_d);
            let r = inv_then_d[i] * weighted_sum(&row_weights[i * nn..(i + 1) * nn], &d_then_inv);
            if c == 0.0 || r == 0.0 || !c.is_finite() || !r.is_finite() {
                continue;
            }
            // The power of two nearest sqrt(r / c) in the logarithm equalises the two after
            // scaling: with r / c = m 2^e (m in [1, 2)), half of e + log2(m), rounded with
            // ties down, without the square root. And without the division, which would sit
            // on the chain from one state to the next: with r = m_r 2^e_r and c = m_c 2^e_c,
            // e = e_r - e_c, one less when m_r < m_c, and m > 1 exactly when m_r != m_c
            // (for m_r < m_c, m = 2 m_r / m_c > 1 always).
            let ((m_r, e_r), (m_c, e_c)) = (split_exponent(r), split_exponent(c));
            let e = e_r - e_c - i64::from(m_r < m_c);
            let power = if e % 2 == 0 {
                e / 2
            } else if m_r != m_c {
                (e + 1) / 2
            } else {
                (e - 1) / 2
            };
            if power == 0 || !(-1000..=1000).contains(&power) {
                continue;
            }
            let f = f64::from_bits(((1023 + power) as u64) << 52);
            let f_inv = f64::from_bits(((1023 - power) as u64) << 52);
            if c * f + r * f_inv < 0.95 * (c + r) {
                let new = d[i] * f;
                if (1e-150..1e150).contains(&new) {
                    d[i] = new;
                    let new_inv = inv_then_d[i] * f_inv;
                    inv_then_d[i] = new_inv;
                    inv_then_d[n + i] = new;
                    d_then_inv[i] = new;
                    d_then_inv[n + i] = new_inv;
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

/// `x'y` for the balancing's 2n-long sums: unrolled at the common lengths (a 10-state model
/// gives 20), the general dot product otherwise.
#[inline(always)]
fn weighted_sum(x: &[f64], y: &[f64]) -> f64 {
    #[inline(always)]
    fn fixed<const L: usize>(x: &[f64], y: &[f64]) -> f64 {
        match (x.try_into(), y.try_into()) {
            (Ok(x), Ok(y)) => dot_fixed::<L>(x, y),
            _ => dot(x, y),
        }
    }
    match x.len() {
        16 => fixed::<16>(x, y),
        20 => fixed::<20>(x, y),
        24 => fixed::<24>(x, y),
        _ => dot(x, y),
    }
}

/// `X` from the stable invariant subspace of the Hamiltonian, via `W = sign(H)`:
/// `[W12; W22 + I] X = -[W11 + I; W21]` (least squares, 2n x n).
#[inline(always)]
fn sign_function_solution(
    a: &Dense,
    g: &Dense,
    q: &Dense,
    options: &CareOptions,
) -> Result<(Dense, usize), RiccatiError> {
    let n = a.rows;
    let nn = 2 * n;
    // H = [A, -G; -Q, -A'], column by column.
    let mut z = Dense::zeros(nn, nn);
    for j in 0..n {
        let (left, right) = z.data.split_at_mut((j + n) * nn);
        let (col_a, col_q) = left[j * nn..(j + 1) * nn].split_at_mut(n);
        col_a.copy_from_slice(&a.data[j * n..(j + 1) * n]);
        for (v, w) in col_q.iter_mut().zip(&q.data[j * n..(j + 1) * n]) {
            *v = -w;
        }
        let (col_g, col_at) = right[..nn].split_at_mut(n);
        for (v, w) in col_g.iter_mut().zip(&g.data[j * n..(j + 1) * n]) {
            *v = -w;
        }
        for (i, v) in col_at.iter_mut().enumerate() {
            *v = -a.data[i * n + j];
        }
    }
    // The portable step's inverse and scratch space, made when it first runs.
    let mut portable: Option<(Dense, Vec<usize>, Vec<f64>)> = None;
    let mut scaling = true;
    let mut carry = SignCarry {
        norm_1: None,
        pivots: [0; 32],
        predict: false,
    };
    let mut last_change = f64::INFINITY;
    let mut iterations = 0;
    let mut converged = false;
    while iterations < options.max_sign_iterations {
        iterations += 1;
        // The step fused into the AVX-512 inverse's write-back where it applies, else the
        // inverse, the scaling and the update one after the other. `None`: Z is singular,
        // H has an eigenvalue at (or numerically at) zero.
        let step = fused_sign_step(&mut z, scaling, &mut carry).unwrap_or_else(|| {
            let (inv, perm, work) = portable
                .get_or_insert_with(|| (z.clone(), vec![0; nn], vec![0.0; invert_work_len(nn)]));
            inv.data.copy_from_slice(&z.data);
            let log_det = invert_in_place(inv, perm, work)?;
            let mu = if scaling {
                (-log_det / nn as f64).exp()
            } else {
                1.0
            };
            Some(sign_update(&mut z, inv, 0.5 * mu, 0.5 / mu))
        });
        let Some((diff_norm, new_norm)) = step else {
            return Err(RiccatiError::NotConverged {
                iterations,
                last_change,
                nearest: c64::new(0.0, 0.0),
            });
        };
        carry.norm_1 = Some(new_norm);
        let change = diff_norm / new_norm;
        if !change.is_finite() {
            break;
        }
        if change < 1e-2 {
            // Near convergence scaling slows the quadratic phase down.
            scaling = false;
        }
        // Quadratic convergence: the error of the new iterate is about change², so a change
        // below 1e-7 leaves an error of order 1e-14, small enough for one Newton-Kleinman
        // step on the accurate residual to land within a rounding of the solution. (Stopping
        // at 1e-3 saves one iteration, about 1.7 us on the B747, but then a second Newton
        // step is needed, which costs more.)
        if change <= 1e-10 || (!scaling && change < 1e-7) {
            converged = true;
            last_change = change;
            break;
        }
        last_change = change;
    }
    if !converged {
        return Err(RiccatiError::NotConverged {
            iterations,
            last_change,
            nearest: c64::new(f64::NAN, f64::NAN),
        });
    }
    // At convergence -W12 = 2 (X - Y)⁻¹ with Y the anti-stabilizing solution, symmetric
    // positive definite, so the top half of the system alone, -W12 X = W11 + I, is a
    // Cholesky solve (about 0.6 us against 2 us for the least squares on the B747). It loses
    // accuracy with cond(-W12), which the Newton step then recovers; when -W12 is not
    // definite or its Cholesky diagonal spans more than three decades (cond beyond about
    // 1e6), the least squares over both halves.
    let mut top = Dense::zeros(n, n);
    let mut x = Dense::zeros(n, n);
    for j in 0..n {
        let w11 = &z.data[j * nn..j * nn + n];
        let w12 = &z.data[(j + n) * nn..(j + n) * nn + n];
        let top_j = &mut top.data[j * n..(j + 1) * n];
        for (i, (t, v)) in top_j.iter_mut().zip(w12).enumerate() {
            *t = -0.5 * (v + z.data[(i + n) * nn + j]);
        }
        x.data[j * n..(j + 1) * n].copy_from_slice(w11);
        x.data[j * n + j] += 1.0;
    }
    if cholesky_solve_in_place(&mut top, &mut x).is_some_and(|ratio| ratio >= 1e-3) && x.is_finite()
    {
        x.symmetrize();
        return Ok((x, iterations));
    }
    // Least squares [W12; W22 + I] X = -[W11 + I; W21].
    let mut lhs = Dense::from_fn(nn, n, |i, j| {
        let v = z.at(i, j + n);
        if i == j + n {
            v + 1.0
        } else {
            v
        }
    });
    let mut rhs = Dense::from_fn(nn, n, |i, j| {
        let v = z.at(i, j);
        -(if i == j { v + 1.0 } else { v })
    });
    let x = lstsq_in_place(&mut lhs, &mut rhs).filter(Dense::is_finite);
    let Some(mut x) = x else {
        return Err(RiccatiError::NotConverged {
            iterations,
            last_change,
            nearest: c64::new(f64::NAN, f64::NAN),
        });
    };
    x.symmetrize();
    Ok((x, iterations))
}

/// What the sign iteration carries from one AVX-512 step to the next: `‖Z‖₁` (the last
/// step's, for the singularity threshold) and the last pivot order with whether to try it.
struct SignCarry {
    norm_1: Option<f64>,
    pivots: [u8; 32],
    predict: bool,
}

/// One scaled sign step `Z ← (μZ + Z⁻¹/μ)/2` by the AVX-512 kernel: `Some(Some(1-norms of
/// the change and of the new iterate))`, `Some(None)` for a singular `Z`, `None` when the
/// kernel does not apply (CPU or size).
#[inline(always)]
fn fused_sign_step(
    z: &mut Dense,
    scaling: bool,
    carry: &mut SignCarry,
) -> Option<Option<(f64, f64)>> {
    let mut step = crate::simd::FusedStep {
        scaling,
        norm_1: carry.norm_1,
        mu: 1.0,
        diff_norm: 0.0,
        new_norm: 0.0,
        pivots: carry.pivots,
        predict: carry.predict,
        predicted: false,
    };
    let n = z.rows;
    let outcome = crate::simd::sign_step(&mut z.data, n, &mut step)
        .map(|log_det| log_det.map(|_| (step.diff_norm, step.new_norm)));
    (carry.pivots, carry.predict) = (step.pivots, step.predict);
    outcome
}

/// `R(X) = A'X + XA - XGX + Q` with the terms its relative size is measured against.
struct Residual {
    res: Dense,
    atx: Dense,
    xgx: Dense,
}

/// The residual of `X` and its terms.
#[inline(always)]
fn residual_terms(a: &Dense, g: &Dense, q: &Dense, x: &Dense) -> Residual {
    let atx = mul(a, true, x, false);
    let gx = mul(g, false, x, false);
    let xgx = mul(x, false, &gx, false);
    let n = a.rows;
    let res = Dense::from_fn(n, n, |i, j| {
        atx.at(i, j) + atx.at(j, i) - xgx.at(i, j) + q.at(i, j)
    });
    Residual { res, atx, xgx }
}

impl Residual {
    /// `2‖A'X‖_F + ‖XGX‖_F + ‖Q‖_F`, what [`Residual::relative`] divides by.
    #[inline(always)]
    fn terms(&self, q: &Dense) -> f64 {
        2.0 * self.atx.norm_fro() + self.xgx.norm_fro() + q.norm_fro()
    }

    /// `‖R‖_F / (2‖A'X‖_F + ‖XGX‖_F + ‖Q‖_F)`, with every entry `(i, j)` first multiplied by
    /// `w_i w_j` when `weights` is given.
    #[inline(always)]
    fn relative(&self, q: &Dense, weights: Option<&[f64]>) -> f64 {
        let n = q.rows;
        let norm = |m: &Dense| match weights {
            None => m.norm_fro(),
            Some(w) => {
                // Eight running sums (by row): one would be a chain of n² additions.
                let mut acc = [0.0f64; 8];
                for (j, column) in m.data.chunks_exact(n.max(1)).enumerate() {
                    for (i, (&v, &wi)) in column.iter().zip(w).enumerate() {
                        let v = v * (wi * w[j]);
                        acc[i % 8] += v * v;
                    }
                }
                (((acc[0] + acc[4]) + (acc[2] + acc[6])) + ((acc[1] + acc[5]) + (acc[3] + acc[7])))
                    .sqrt()
            }
        };
        let terms = 2.0 * norm(&self.atx) + norm(&self.xgx) + norm(q);
        let res = norm(&self.res);
        if terms > 0.0 {
            res / terms
        } else {
            res
        }
    }
}

/// `(R(X), ‖R(X)‖_F / terms)`.
#[inline(always)]
fn residual(a: &Dense, g: &Dense, q: &Dense, x: &Dense) -> (Residual, f64) {
    let r = residual_terms(a, g, q, x);
    let rel = r.relative(q, None);
    (r, rel)
}

/// `s + e = a + b` exactly (Knuth's TwoSum).
#[inline(always)]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// `p + e = a b` exactly (the rounding error of a product is an FMA away).
#[inline(always)]
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

/// `C = M X` in double-double (`(hi, lo)` with `hi + lo` the product to about twice the
/// working precision): Ogita, Rump and Oishi's compensated dot products (Dot2, SIAM J.
/// Sci. Comput. 26, 2005), in the column-update order. `m_lo`, when given, is the low half
/// of `M`, added as a plain product (its contribution is already a rounding error).
#[inline(always)]
fn gemm_compensated(m: &Dense, m_lo: Option<&Dense>, x: &Dense, hi: &mut Dense, lo: &mut Dense) {
    // Fixed heights keep a column of both halves in registers across the k updates.
    match m.rows {
        4 => return gemm_compensated_fixed::<4>(m, m_lo, x, hi, lo),
        6 => return gemm_compensated_fixed::<6>(m, m_lo, x, hi, lo),
        8 => return gemm_compensated_fixed::<8>(m, m_lo, x, hi, lo),
        10 => return gemm_compensated_fixed::<10>(m, m_lo, x, hi, lo),
        12 => return gemm_compensated_fixed::<12>(m, m_lo, x, hi, lo),
        _ => {}
    }
    let n = m.rows;
    hi.data.fill(0.0);
    lo.data.fill(0.0);
    for j in 0..x.cols {
        let (hj, lj) = (
            &mut hi.data[j * n..(j + 1) * n],
            &mut lo.data[j * n..(j + 1) * n],
        );
        for k in 0..m.cols {
            let s = x.data[j * x.rows + k];
            let mk = &m.data[k * n..(k + 1) * n];
            for (i, (h, l)) in hj.iter_mut().zip(lj.iter_mut()).enumerate() {
                let (p, e) = two_prod(mk[i], s);
                let (sum, t) = two_sum(*h, p);
                *h = sum;
                *l += match m_lo {
                    None => t + e,
                    Some(ml) => (t + e) + ml.data[k * n + i] * s,
                };
            }
        }
    }
}

/// [`gemm_compensated`] for `m` with `M` rows (the same operations in the same order).
#[inline(always)]
fn gemm_compensated_fixed<const M: usize>(
    m: &Dense,
    m_lo: Option<&Dense>,
    x: &Dense,
    hi: &mut Dense,
    lo: &mut Dense,
) {
    let column = |d: &'_ Dense, k: usize| -> [f64; M] {
        d.data[k * M..(k + 1) * M]
            .try_into()
            .expect("column of M rows")
    };
    for j in 0..x.cols {
        let (mut h, mut l) = ([0.0f64; M], [0.0f64; M]);
        for k in 0..m.cols {
            let s = x.data[j * x.rows + k];
            let mk = column(m, k);
            match m_lo {
                None => {
                    for i in 0..M {
                        let (p, e) = two_prod(mk[i], s);
                        let (sum, t) = two_sum(h[i], p);
                        h[i] = sum;
                        l[i] += t + e;
                    }
                }
                Some(ml) => {
                    let mlk = column(ml, k);
                    for i in 0..M {
                        let (p, e) = two_prod(mk[i], s);
                        let (sum, t) = two_sum(h[i], p);
                        h[i] = sum;
                        l[i] += (t + e) + mlk[i] * s;
                    }
                }
            }
        }
        hi.data[j * M..(j + 1) * M].copy_from_slice(&h);
        lo.data[j * M..(j + 1) * M].copy_from_slice(&l);
    }
}

/// `R(X) = A'X + XA - XGX + Q` accurate to a few units in its own last place (every product
/// and sum in double-double, rounded once at the end).
///
/// A residual evaluated in plain floating point carries errors of `2n eps` times the size of
/// its terms, which is where a double-precision Newton-Kleinman refinement stops: the
/// solution's forward error is then the CARE's condition number times that (1.2e-14 on the
/// B747 worst case against the exact solution of the same equation, and the last bits of `X`
/// depended on how the sign iteration arrived at it). With this residual one Newton step
/// lands within a rounding of the exact solution.
#[inline(always)]
fn accurate_residual(a: &Dense, g: &Dense, q: &Dense, x: &Dense) -> Dense {
    // R = S + S' + Q with S = M'X, M = A - GX/2 (X and G symmetric): two products.
    let n = a.rows;
    let (mut y_hi, mut y_lo) = (Dense::zeros(n, n), Dense::zeros(n, n));
    gemm_compensated(g, None, x, &mut y_hi, &mut y_lo);
    // M' in double-double, transposed so that the product runs down its columns.
    let (mut mt_hi, mut mt_lo) = (Dense::zeros(n, n), Dense::zeros(n, n));
    for j in 0..n {
        for i in 0..n {
            let (m, e) = two_sum(a.at(i, j), -0.5 * y_hi.at(i, j));
            *mt_hi.at_mut(j, i) = m;
            *mt_lo.at_mut(j, i) = e - 0.5 * y_lo.at(i, j);
        }
    }
    let (mut s_hi, mut s_lo) = (y_hi, y_lo);
    gemm_compensated(&mt_hi, Some(&mt_lo), x, &mut s_hi, &mut s_lo);
    // Every operation below is symmetric in (i, j) (TwoSum's sum and exact error do not
    // depend on the order of its terms, Q is symmetric), so R is exactly symmetric: one
    // triangle, mirrored.
    let mut r = Dense::zeros(n, n);
    for j in 0..n {
        for i in 0..=j {
            let (s, e1) = two_sum(s_hi.at(i, j), s_hi.at(j, i));
            let (s, e2) = two_sum(s, q.at(i, j));
            let v = s + ((e1 + e2) + (s_lo.at(i, j) + s_lo.at(j, i)));
            *r.at_mut(i, j) = v;
            *r.at_mut(j, i) = v;
        }
    }
    r
}

/// Newton-Kleinman steps `(A - GX)'Δ + Δ(A - GX) = -R(X)`, `X += Δ`, with `R(X)` evaluated
/// accurately ([`accurate_residual`]). A step is kept if it does not increase the residual
/// (or reaches the plain residual's rounding floor); the refinement stops when the exact
/// residual of `X + Δ`, which is `-ΔGΔ`, is far below a rounding of `X`: then `X + Δ`
/// rounded is the solution rounded, and another step cannot change it. Returns the number
/// of steps taken and the plain residual of the final `X` (the one reported).
#[inline(always)]
fn newton_refine(
    a: &Dense,
    g: &Dense,
    q: &Dense,
    x: &mut Dense,
    max_steps: usize,
) -> Result<NewtonOutcome, RiccatiError> {
    let mut r_acc = accurate_residual(a, g, q, x);
    let mut plain: Option<Residual> = None;
    let mut steps = 0;
    let mut last_schur: Option<(RealSchur, Option<Dense>)> = None;
    // Each entry of a plain residual is a sum of about 2n products: its own rounding floor.
    let roundoff_floor = 2.0 * a.rows as f64 * f64::EPSILON;
    let g_norm = g.norm_fro();
    while steps < max_steps {
        let mut ak = a.clone();
        gemm(-1.0, g, false, x, false, 1.0, &mut ak);
        let Ok(schur) = real_schur(&ak, true) else {
            break;
        };
        let Ok(delta) = lyapunov_with_schur(&schur, &r_acc) else {
            break;
        };
        // Until the step is accepted, the Schur form is that of the current closed loop.
        last_schur = Some((schur, None));
        let mut trial = x.clone();
        for (t, d) in trial.data.iter_mut().zip(&delta.data) {
            *t += d;
        }
        trial.symmetrize();
        let (trial_res, trial_rel) = residual(a, g, q, &trial);
        // The residual the step started from, on the scale of the new one's terms (they
        // differ by O(Δ)).
        let r_norm = r_acc.norm_fro();
        let start_rel = r_norm / trial_res.terms(q).max(f64::MIN_POSITIVE);
        if trial_rel.is_nan() || (trial_rel > roundoff_floor && trial_rel >= start_rel) {
            break;
        }
        steps += 1;
        *x = trial;
        plain = Some(trial_res);
        // Converged when X + Δ is within a small fraction of a rounding of X of the exact
        // Newton iterate and of the solution: the Lyapunov solve's error is a small multiple
        // of eps ‖Δ‖, and the solution differs from X + Δ by L⁻¹(ΔGΔ), with ‖L⁻¹‖
        // estimated by ‖Δ‖ / ‖R‖ (a hundredfold margin for both).
        let (d_norm, x_norm) = (delta.norm_fro(), x.norm_fro());
        let quadratic = if r_norm > 0.0 {
            (d_norm / r_norm) * d_norm * d_norm * g_norm
        } else {
            0.0
        };
        if let Some((_, applied)) = &mut last_schur {
            *applied = Some(delta);
        }
        if d_norm <= 1e-4 * x_norm && quadratic <= 1e-2 * f64::EPSILON * x_norm {
            break;
        }
        r_acc = accurate_residual(a, g, q, x);
    }
    let residual = match plain {
        Some(res) => res,
        None => residual(a, g, q, x).0,
    };
    Ok(NewtonOutcome {
        steps,
        residual,
        last_schur,
    })
}

/// What [`newton_refine`] leaves behind.
struct NewtonOutcome {
    steps: usize,
    /// The plain residual of the final `X` (the one reported).
    residual: Residual,
    /// The real Schur form of the last closed loop the refinement factored, with the
    /// correction applied to `X` since (`None`: it is the final `X`'s closed loop).
    last_schur: Option<(RealSchur, Option<Dense>)>,
}

/// Explains a failed solve: an uncontrollable unstable mode, or a Hamiltonian eigenvalue
/// on the imaginary axis. `None` if neither is found.
fn diagnose(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    ad: &Dense,
    g: &Dense,
    q: &Dense,
    options: &CareOptions,
) -> Option<RiccatiError> {
    if let Ok(modes) = uncontrollable_modes(a, b, options.rank_tolerance, true) {
        if let Some(mode) = modes.first() {
            return Some(RiccatiError::NotStabilizable {
                eigenvalue: mode.eigenvalue,
                dominant_state: mode.dominant_state,
                relative_sigma_min: mode.relative_sigma_min,
            });
        }
    }
    let (eigenvalue, relative_distance) = hamiltonian_nearest_axis(ad, g, q)?;
    if relative_distance <= 1e-6 {
        Some(RiccatiError::HamiltonianImaginaryAxis {
            eigenvalue,
            relative_distance,
        })
    } else {
        None
    }
}

impl LqrSolution {
    /// The optimal cost `J = x0'Xx0` (4.6), or `λ_max(X)` (the worst unit-norm `x0`) when
    /// `x0` is `None`.
    pub fn cost_bound(&self, x0: Option<&[f64]>) -> Result<f64, RiccatiError> {
        cost_bound(&self.x, x0)
    }
}

pub(crate) fn cost_bound(x: &Mat<f64>, x0: Option<&[f64]>) -> Result<f64, RiccatiError> {
    let n = x.nrows();
    match x0 {
        Some(x0) if x0.len() != n => Err(RiccatiError::InitialStateLength {
            expected: n,
            found: x0.len(),
        }),
        Some(x0) => {
            if let Some((index, &value)) = x0.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(RiccatiError::InitialStateNotFinite { index, value });
            }
            let mut s = 0.0;
            for j in 0..n {
                for i in 0..n {
                    s += x0[i] * x[(i, j)] * x0[j];
                }
            }
            if !s.is_finite() {
                let max_abs_x = (0..n)
                    .flat_map(|j| (0..n).map(move |i| (i, j)))
                    .fold(0.0_f64, |m, (i, j)| m.max(x[(i, j)].abs()));
                return Err(RiccatiError::CostNotFinite { cost: s, max_abs_x });
            }
            Ok(s)
        }
        None => Ok(x
            .self_adjoint_eigenvalues(Side::Lower)
            .map_err(|_| RiccatiError::SchurFailed { n })?
            .last()
            .copied()
            .unwrap_or(0.0)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `G = B R⁻¹ B'` on both paths (diagonal `R` without a factorization, general `R` by
    /// Cholesky) against faer's dense inverse, and a non-definite `R` refused.
    #[test]
    fn input_weight_matches_a_dense_inverse_on_both_paths() {
        let b = Mat::from_fn(5, 3, |i, j| {
            ((i * 3 + j * 7) % 5) as f64 - 1.5 + 0.25 * j as f64
        });
        let diagonal = Mat::from_fn(3, 3, |i, j| if i == j { 0.5 + i as f64 } else { 0.0 });
        let general = Mat::from_fn(3, 3, |i, j| if i == j { 2.0 + i as f64 } else { 0.3 });
        for r in [diagonal, general] {
            let r_inv_bt =
                faer::linalg::solvers::Solve::solve(&r.partial_piv_lu(), b.transpose().to_owned());
            let expected = &b * r_inv_bt;
            let g =
                input_weight(&Dense::from_faer(b.as_ref()), &Dense::from_faer(r.as_ref())).unwrap();
            for i in 0..5 {
                for j in 0..5 {
                    assert!((g.at(i, j) - expected[(i, j)]).abs() < 1e-13, "{i},{j}");
                    assert_eq!(g.at(i, j), g.at(j, i));
                }
            }
        }
        let not_definite =
            Mat::from_fn(2, 2, |i, j| if i == j { 1.0 - 2.0 * i as f64 } else { 0.0 });
        let b2 = Mat::from_fn(3, 2, |i, j| (i + j) as f64);
        assert!(input_weight(
            &Dense::from_faer(b2.as_ref()),
            &Dense::from_faer(not_definite.as_ref())
        )
        .is_none());
    }

    /// The poles come from the Newton step's Schur form moved to first order; they must be
    /// the eigenvalues of the returned closed loop, here computed afresh by faer (dense
    /// `B B'X`, no balancing, a different QR).
    #[test]
    fn closed_loop_poles_are_the_eigenvalues_of_the_returned_closed_loop() {
        let mut seed = 7u64;
        let mut next = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        for (n, m) in [(4, 1), (6, 2), (10, 3), (10, 8), (13, 4)] {
            let a = Mat::from_fn(n, n, |_, _| 3.0 * next());
            let b = Mat::from_fn(n, m, |_, _| next());
            let q = Mat::<f64>::identity(n, n);
            let r = Mat::<f64>::identity(m, m);
            let sol = solve_care(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).unwrap();
            let acl = &a - &b * (b.transpose() * &sol.x);
            let mut fresh: Vec<c64> = acl.eigenvalues().unwrap();
            sort_poles(&mut fresh);
            let scale = acl.norm_l2();
            for (p, f) in sol.closed_loop_poles.iter().zip(&fresh) {
                // Both within roundoff (1.3e-14 seen); without the first-order move, up to
                // 1.8e-13 on these problems.
                assert!((p - f).norm() < 5e-14 * scale, "n={n}: {p} vs {f}");
            }
        }
    }

    #[test]
    fn reported_residual_is_the_direct_residual_on_the_original_data() {
        // Badly scaled states, so that balancing changes the problem.
        let a = Mat::from_fn(4, 4, |i, j| {
            let base = [
                [-1.0, 2.0, 0.5, 0.0],
                [0.3, -2.0, 1.0, 4.0],
                [0.0, 1.5, -0.7, 2.0],
                [1.0, 0.0, 0.2, -3.0],
            ][i][j];
            base * 10f64.powi(3 * (i as i32 - j as i32))
        });
        let b = Mat::from_fn(
            4,
            2,
            |i, j| if i == j { 1.0 } else { 0.1 * (i + j) as f64 } * 10f64.powi(3 * i as i32),
        );
        let q = Mat::from_fn(4, 4, |i, j| {
            if i == j {
                10f64.powi(-2 * i as i32)
            } else {
                0.0
            }
        });
        let r = Mat::from_fn(2, 2, |i, j| if i == j { 1.0 + i as f64 } else { 0.2 });
        let sol = solve_care(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).unwrap();
        assert!(sol.report.balanced);
        let g = input_weight(&Dense::from_faer(b.as_ref()), &Dense::from_faer(r.as_ref())).unwrap();
        let mut qd = Dense::from_faer(q.as_ref());
        qd.symmetrize();
        let direct = residual(
            &Dense::from_faer(a.as_ref()),
            &g,
            &qd,
            &Dense::from_faer(sol.x.as_ref()),
        )
        .1;
        assert_eq!(sol.report.relative_residual, direct);
    }
}
