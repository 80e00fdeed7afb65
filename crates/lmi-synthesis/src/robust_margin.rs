//! The robust stability margin of `ẋ = (A + E Δ F) x`, `Δ = diag(δ_i I_ri)` real,
//! `|δ_i| <= k`: a certified lower bound (an LMI solved with Clarabel, rechecked in f64),
//! the upper bound of a destabilizing Δ and the complex-block bound from
//! `lft_uncertainty::robust`, combined by [`analyze`].
//!
//! Certificates ([`CertificateKind`]):
//! - `ParameterDependentLyapunov`: `P(δ) = P0 + Σ δ_i P_i` with, at every vertex `v` of the
//!   k-box, `A(v)'P(v) + P(v)A(v) ≺ 0` and `P(v) ≻ 0`, and the multi-convexity conditions
//!   `A_i'P_i + P_iA_i ⪰ 0` (Gahinet, Apkarian and Chilali, IEEE TAC 41(3), 1996): the
//!   Lyapunov matrix of `A(δ)'P(δ) + P(δ)A(δ)` is then multi-convex in δ, so its largest
//!   eigenvalue over the box is at a vertex. `2^q` vertex LMIs: used for few parameters.
//! - `QuadraticDScaled`: one `P ≻ 0` and `D = diag(d_j) ≻ 0` with
//!   `[A'P + PA + k² F'DF, PE; E'P, -D] ≺ 0` (the S-procedure on `w = Δz`, `z = Fx`); any
//!   number of parameters, more conservative.
//! - `ComplexSmallGain`: `k < 1/‖F(sI - A)^{-1}E‖∞`, certified by a Hamiltonian without
//!   imaginary eigenvalues; the fallback when no LMI improves on it.
//!
//! The dense recheck: every LMI block rebuilt in f64 at the returned variables and its
//! extreme eigenvalue moved against the claim by a bound on the rounding of forming the block
//! (`γ_k = kε/(1-kε)` times the products of the entries' magnitudes) and of the eigenvalue
//! solver (`4Nε‖M‖_F`); a strict block holds when what is left exceeds `safety · ‖M‖_F`
//! (`safety = 0` by default: the allowance is the margin). The data are first scaled by
//! exact powers of two (`ExactScaling`), so the recheck in those coordinates proves the
//! original problem. A multi-convexity
//! block that misses `⪰ 0` by `η_i` (solver roundoff) is not ignored: it adds `k² η_i` to
//! every vertex block's largest eigenvalue (the bound `f(δ) ⪯ max_v f(v) + Σ k² η_i I` of a
//! function whose curvature in `δ_i` is at least `-η_i`).

use crate::linalg::sym_eigenvalues;
use crate::sdp::{BlockMatrix, LinExpr, MatExpr, SdpProblem, SdpStatus, SolverOptions};
use crate::LmiError;
use faer::Mat;
use lft_uncertainty::mu::{mu_bound, MuOptions};
use lft_uncertainty::robust::{hinf_norm, upper_bound, HinfNorm, UpperBound, UpperBoundOptions};
use lft_uncertainty::{DestabilizingDelta, RobustProblem};

/// What proves the lower bound (serialized as [`CertificateKind::as_str`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum CertificateKind {
    /// `P(δ) = P0 + Σ δ_i P_i` with vertex and multi-convexity LMIs (module docs).
    ParameterDependentLyapunov,
    /// One `P ≻ 0` and `D = diag(d_j) ≻ 0` (the S-procedure on `w = Δz`).
    QuadraticDScaled,
    /// `σ̄(D_ω G(jω) D_ω⁻¹) < 1/k` on crossing-free frequency intervals covering `[0, ∞)`
    /// ([`lft_uncertainty::mu`]).
    FrequencyDScaledMu,
    /// `k < 1/‖F(sI - A)^{-1}E‖∞`, certified by a Hamiltonian without imaginary eigenvalues.
    ComplexSmallGain,
}

impl std::fmt::Display for CertificateKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl CertificateKind {
    /// The name in reports: `parameter_dependent_lyapunov`, `quadratic_d_scaled`,
    /// `frequency_d_scaled_mu` or `complex_small_gain`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::ParameterDependentLyapunov => "parameter_dependent_lyapunov",
            Self::QuadraticDScaled => "quadratic_d_scaled",
            Self::FrequencyDScaledMu => "frequency_d_scaled_mu",
            Self::ComplexSmallGain => "complex_small_gain",
        }
    }
}

/// An LMI certificate, solved with Clarabel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LmiCertificate {
    /// [`CertificateKind::ParameterDependentLyapunov`]: `2^q` vertex LMIs.
    ParameterDependentLyapunov,
    /// [`CertificateKind::QuadraticDScaled`]: one LMI for any number of parameters.
    QuadraticDScaled,
}

/// Which certificates [`analyze`] tries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CertificateChoice {
    /// The frequency-domain μ bound first; then, if it leaves a gap to the upper bound above
    /// `relative_gap` and `q <= max_vertex_parameters`, the parameter-dependent LMI bisection
    /// from it (which, unlike the μ bound, uses that the δ are real). The D-scaled quadratic
    /// LMI is not tried: it is the μ bound with one D for all frequencies (KYP lemma).
    Auto,
    /// The frequency-domain μ bound alone (no solver).
    FrequencyMu,
    /// One LMI alone.
    Lmi(LmiCertificate),
}

/// Options of [`analyze`].
#[derive(Debug, Clone, PartialEq)]
pub struct AnalyzeOptions {
    /// Which certificates to try (default [`CertificateChoice::Auto`]).
    pub certificate: CertificateChoice,
    /// The parameter-dependent certificate has `2^q` vertex LMIs: at most this many `q`.
    pub max_vertex_parameters: usize,
    /// Stop the bisection when `upper / lower <= 1 + relative_gap`.
    pub relative_gap: f64,
    /// Largest number of bisection steps on `k` for an LMI certificate (default 30).
    pub max_bisection_steps: usize,
    /// A strict block must have margin above its rounding allowance plus `safety · ‖M‖_F`.
    pub safety: f64,
    /// Options of the destabilizing-Δ search (the upper bound).
    pub search: UpperBoundOptions,
    /// Options of the frequency-domain μ bound.
    pub mu: MuOptions,
    /// Clarabel settings of the LMI certificates.
    pub solver: SolverOptions,
}

impl Default for AnalyzeOptions {
    fn default() -> Self {
        Self {
            certificate: CertificateChoice::Auto,
            max_vertex_parameters: 8,
            relative_gap: 2e-3,
            max_bisection_steps: 30,
            safety: 0.0,
            search: UpperBoundOptions::default(),
            mu: MuOptions::default(),
            solver: SolverOptions::default(),
        }
    }
}

/// The certificate of the lower bound, as rechecked outside the solver (the `certificate` of
/// `ftc analyze --json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Certificate {
    /// Which certificate proves the bound.
    pub kind: CertificateKind,
    /// The box size it proves (= `margin.lower`).
    pub k: f64,
    /// LMI certificates: the smallest margin over the rechecked blocks, net of the rounding
    /// allowance, relative to each block's `‖M‖_F` (vertex blocks include the
    /// multi-convexity allowance); `> safety` when it holds. The frequency certificate:
    /// `(γ - peak)/γ`.
    pub checked_margin: f64,
    /// The required relative margin ([`AnalyzeOptions::safety`]).
    pub safety: f64,
    /// LMI blocks rechecked (the frequency certificate: frequencies evaluated).
    pub blocks_checked: usize,
    /// The block with the smallest margin.
    pub tightest_block: String,
    /// Clarabel solves (bisection steps that reached the solver).
    pub solves: usize,
    /// Clarabel iterations summed over `solves`.
    pub solver_iterations: u32,
}

/// Lower and upper bound on the margin `k*`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarginBounds {
    /// Certified lower bound on `k*` (0 when nothing is certified).
    pub lower: f64,
    /// `None`: no destabilizing Δ found on any ray tried.
    pub upper: Option<f64>,
}

/// The result of [`analyze`].
#[derive(Debug, Clone, PartialEq)]
pub struct RobustAnalysis {
    /// Bounds on the margin `k*`.
    pub margin: MarginBounds,
    /// The destabilizing Δ of the upper bound (verified by eigenvalues).
    pub destabilizing: Option<DestabilizingDelta>,
    /// What proves `margin.lower`, rechecked outside the solver.
    pub certificate: Certificate,
    /// `‖F(sI - A)^{-1}E‖∞` and its margin `1/upper` (exact for a full complex Δ).
    pub complex: HinfNorm,
    /// `1 / complex.upper`: the margin for a full complex Δ (a lower bound for real Δ).
    pub complex_margin: f64,
    /// Distinct parameters `δ_i` (`q`).
    pub parameters: usize,
    /// States `n`.
    pub states: usize,
}

impl RobustAnalysis {
    /// `upper / lower` (infinite when no upper bound or a zero lower bound).
    pub fn gap(&self) -> f64 {
        match self.margin.upper {
            Some(u) if self.margin.lower > 0.0 => u / self.margin.lower,
            _ => f64::INFINITY,
        }
    }
    /// `|Im λ|` (rad/s) of the eigenvalue on the axis at the destabilizing Δ, when one was found.
    pub fn critical_frequency(&self) -> Option<f64> {
        self.destabilizing.as_ref().map(|d| d.critical_frequency)
    }
}

struct Checked {
    margin: f64,
    blocks: usize,
    tightest: String,
    iterations: u32,
}

/// `γ_k = kε/(1 - kε)`: the relative error bound of a `k`-term floating-point sum of products.
fn gamma(k: usize) -> f64 {
    let ke = k as f64 * f64::EPSILON;
    ke / (1.0 - ke)
}

fn abs(m: &Mat<f64>) -> Mat<f64> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)].abs())
}

/// The extreme eigenvalue of a symmetric block computed in f64 (largest when `negative`, the
/// block should be `≺ 0`; smallest otherwise), moved against the claim by everything f64 may
/// have got wrong: `forming`, a bound on `‖M̂ - M‖_F` between the computed block and the
/// exact one of the same certificate variables, and `4Nε‖M̂‖_F` for the eigenvalue solver
/// (backward stable). Returns `(the worst-case extreme, ‖M̂‖_F)`: the block provably has the
/// claimed sign when the first is `< 0` (`negative`) or `> 0`.
fn proved_extreme(
    m: &Mat<f64>,
    negative: bool,
    forming: f64,
    what: &str,
) -> Result<(f64, f64), LmiError> {
    let ev = sym_eigenvalues(m.as_ref(), what)?;
    let norm = m.norm_l2().max(f64::MIN_POSITIVE);
    let allowance = forming + 4.0 * m.nrows() as f64 * f64::EPSILON * norm;
    let e = if negative {
        ev.last().copied().unwrap_or(f64::NAN) + allowance
    } else {
        ev.first().copied().unwrap_or(f64::NAN) - allowance
    };
    Ok((e, norm))
}

fn vertices(q: usize) -> impl Iterator<Item = Vec<f64>> {
    (0..(1u64 << q)).map(move |bits| {
        (0..q)
            .map(|i| if (bits >> i) & 1 == 1 { 1.0 } else { -1.0 })
            .collect()
    })
}

/// The parameter-dependent certificate at box size `k` (data already scaled).
fn pdlf_at(
    a: &Mat<f64>,
    ai: &[Mat<f64>],
    k: f64,
    options: &AnalyzeOptions,
) -> Result<Option<Checked>, LmiError> {
    let n = a.nrows();
    let q = ai.len();
    let mut problem = SdpProblem::new();
    let p: Vec<MatExpr> = (0..=q).map(|_| problem.symmetric(n)).collect();
    let t = problem.scalar();
    let margin = LinExpr::var(t);
    let mut trace = LinExpr::constant(n as f64);
    for i in 0..n {
        trace = trace.sub(&p[0].at(i, i));
    }
    problem.nonneg(trace)?;
    // X_ij = A_i' P_j (A_0 = A, P_0): the vertex LMI is Σ v_i v_j (X_ij + X_ij').
    let mats: Vec<&Mat<f64>> = std::iter::once(a).chain(ai.iter()).collect();
    let mut x = Vec::with_capacity((q + 1) * (q + 1));
    for m in &mats {
        for pj in &p {
            x.push(MatExpr::left_mul(m.transpose(), pj)?);
        }
    }
    for v in vertices(q) {
        let w: Vec<f64> = std::iter::once(1.0)
            .chain(v.iter().map(|s| s * k))
            .collect();
        let mut lhs = MatExpr::zeros(n, n);
        let mut pv = MatExpr::zeros(n, n);
        for (i, wi) in w.iter().enumerate() {
            pv = pv.add(&p[i].scale(*wi))?;
            for (j, wj) in w.iter().enumerate() {
                lhs = lhs.add(&x[i * (q + 1) + j].scale(wi * wj))?;
            }
        }
        problem.lmi_le("vertex", &lhs.plus_transpose()?, &margin)?;
        problem.lmi_ge("P(v)", &pv, &margin)?;
    }
    for i in 1..=q {
        let conv = x[i * (q + 1) + i].plus_transpose()?;
        problem.lmi_ge("multi-convexity", &conv, &LinExpr::constant(0.0))?;
    }
    problem.maximize(margin)?;
    let sol = problem.solve_resilient(&options.solver)?;
    if !usable(sol.status) || sol.scalar(t).is_nan() || sol.scalar(t) <= 0.0 {
        return Ok(None);
    }
    let pv: Vec<Mat<f64>> = p
        .iter()
        .map(|e| ftc_core::matrix::symmetrize(sol.value(e).as_ref()))
        .collect();
    // Dense recheck. `Ā = |A| + kΣ|A_i|` and `P̄ = |P0| + kΣ|P_i|` bound every vertex's
    // `|A(v)|` and `|P(v)|`, and so the rounding of forming `A(v)`, `P(v)` and the products.
    let mut a_bar = abs(a);
    let mut p_bar = abs(&pv[0]);
    for i in 0..q {
        a_bar += abs(&ai[i]) * faer::Scale(k);
        p_bar += abs(&pv[i + 1]) * faer::Scale(k);
    }
    let vertex_forming =
        (a_bar.transpose() * &p_bar + &p_bar * &a_bar).norm_l2() * gamma(n + q + 3);
    let p_forming = p_bar.norm_l2() * gamma(q + 1);
    let mut eta = 0.0;
    let mut blocks = 0;
    for i in 1..=q {
        let c = mats[i].transpose() * &pv[i] + &pv[i] * mats[i];
        let forming = (abs(mats[i]).transpose() * abs(&pv[i]) + abs(&pv[i]) * abs(mats[i]))
            .norm_l2()
            * gamma(n + 1);
        let (lmin, _) = proved_extreme(&c, false, forming, "multi-convexity")?;
        eta += (-lmin).max(0.0);
        blocks += 1;
    }
    let mut worst = (f64::INFINITY, String::new());
    for v in vertices(q) {
        let mut av = a.clone();
        let mut pm = pv[0].clone();
        for i in 0..q {
            av += &ai[i] * faer::Scale(v[i] * k);
            pm += &pv[i + 1] * faer::Scale(v[i] * k);
        }
        let m = av.transpose() * &pm + &pm * &av;
        let (lmax, norm) = proved_extreme(&m, true, vertex_forming, "vertex LMI")?;
        let rel = -(lmax + k * k * eta) / norm;
        if rel < worst.0 {
            worst = (rel, format!("vertex LMI at δ = {:?}·k", v));
        }
        let (pmin, pnorm) = proved_extreme(&pm, false, p_forming, "P(v)")?;
        let rel = pmin / pnorm;
        if rel < worst.0 {
            worst = (rel, format!("P(v) at δ = {:?}·k", v));
        }
        blocks += 2;
    }
    if worst.0.is_nan() || worst.0 <= options.safety {
        return Ok(None);
    }
    Ok(Some(Checked {
        margin: worst.0,
        blocks,
        tightest: worst.1,
        iterations: sol.iterations,
    }))
}

/// The D-scaled quadratic certificate at box size `k` (data already scaled).
fn quadratic_at(
    a: &Mat<f64>,
    e: &Mat<f64>,
    f: &Mat<f64>,
    k: f64,
    options: &AnalyzeOptions,
) -> Result<Option<Checked>, LmiError> {
    let n = a.nrows();
    let m = e.ncols();
    let mut problem = SdpProblem::new();
    let p = problem.symmetric(n);
    let d = problem.diagonal(m);
    let t = problem.scalar();
    let margin = LinExpr::var(t);
    let mut trace = LinExpr::constant(n as f64);
    for i in 0..n {
        trace = trace.sub(&p.at(i, i));
    }
    problem.nonneg(trace)?;
    let top = MatExpr::left_mul(a.transpose(), &p)?
        .plus_transpose()?
        .add(&MatExpr::left_mul(f.transpose(), &d.right_mul(f.as_ref())?)?.scale(k * k))?;
    let pe = p.right_mul(e.as_ref())?;
    let mut block = BlockMatrix::square(&[n, m]);
    block.set(0, 0, top)?;
    block.set_sym(0, 1, pe)?;
    block.set(1, 1, d.neg())?;
    problem.lmi_le("D-scaled", &block.build(), &margin)?;
    problem.lmi_ge("P", &p, &margin)?;
    problem.lmi_ge("D", &d, &margin)?;
    problem.maximize(margin)?;
    let sol = problem.solve_resilient(&options.solver)?;
    if !usable(sol.status) || sol.scalar(t).is_nan() || sol.scalar(t) <= 0.0 {
        return Ok(None);
    }
    let pm = ftc_core::matrix::symmetrize(sol.value(&p).as_ref());
    let dm = sol.value(&d);
    let tl = a.transpose() * &pm + &pm * a + f.transpose() * &dm * f * faer::Scale(k * k);
    let pe = &pm * e;
    let full = Mat::from_fn(n + m, n + m, |i, j| match (i < n, j < n) {
        (true, true) => tl[(i, j)],
        (true, false) => pe[(i, j - n)],
        (false, true) => pe[(j, i - n)],
        (false, false) => -dm[(i - n, j - n)],
    });
    let full = ftc_core::matrix::symmetrize(full.as_ref());
    // `|M̂ - M|` of the products (and the symmetrization), entry by entry.
    let (pa, fa, ea, da) = (abs(&pm), abs(f), abs(e), abs(&dm));
    let tl_bound = (abs(a).transpose() * &pa + &pa * abs(a)) * faer::Scale(gamma(n + 4))
        + fa.transpose() * &da * &fa * faer::Scale(k * k * gamma(2 * m + 6));
    let pe_bound = (&pa * &ea).norm_l2() * gamma(n + 1);
    let forming = (tl_bound.norm_l2().powi(2) + 2.0 * pe_bound.powi(2)).sqrt();
    let mut worst = (f64::INFINITY, String::new());
    let (lmax, norm) = proved_extreme(&full, true, forming, "D-scaled LMI")?;
    worst = worst.min_by_margin(-lmax / norm, "D-scaled LMI");
    let (pmin, pnorm) = proved_extreme(&pm, false, 0.0, "P")?;
    worst = worst.min_by_margin(pmin / pnorm, "P");
    let dmin = (0..m).map(|i| dm[(i, i)]).fold(f64::INFINITY, f64::min);
    let dmax = (0..m).map(|i| dm[(i, i)].abs()).fold(0.0, f64::max);
    worst = worst.min_by_margin(dmin / dmax.max(f64::MIN_POSITIVE), "D");
    if worst.0.is_nan() || worst.0 <= options.safety {
        return Ok(None);
    }
    Ok(Some(Checked {
        margin: worst.0,
        blocks: 3,
        tightest: worst.1,
        iterations: sol.iterations,
    }))
}

/// The certificate is the dense recheck, not the solver's word: an answer the solver calls
/// almost solved is rechecked like a solved one (and usually passes).
fn usable(status: SdpStatus) -> bool {
    matches!(status, SdpStatus::Solved | SdpStatus::AlmostSolved)
}

trait MinByMargin {
    fn min_by_margin(self, m: f64, name: &str) -> Self;
}
impl MinByMargin for (f64, String) {
    fn min_by_margin(self, m: f64, name: &str) -> Self {
        if m < self.0 || m.is_nan() {
            (m, name.to_owned())
        } else {
            self
        }
    }
}

/// The problem in the coordinates the LMI certificates are solved and rechecked in:
/// `x = T x_s`, time in units of `1/s`, each parameter's column of `E` and row of `F`
/// balanced by `σ_j`: `A_s = T⁻¹AT/s`, `E_s = T⁻¹EΣ/s`, `F_s = Σ⁻¹FT`, `A_i,s = T⁻¹A_iT/s`.
///
/// `T`, `s` and `Σ` are diagonal powers of two, so every scaled entry is the original one
/// times a power of two, exactly: `A_s + E_s Δ F_s` is similar to `(A + EΔF)/s`, and a
/// certificate rechecked in these coordinates proves the original problem. `T` gives the
/// nominal Lyapunov matrix (`A_s'P + PA_s = -I`) a diagonal near one. On the Appendix B
/// closed loop (states in m, m/s and rad) this raises the D-scaled certificate from 0.58 to
/// 0.76 of the box and halves Clarabel's iterations; the Lyapunov matrices of that loop stay
/// ill-conditioned (condition 3e7) in any coordinates, which is what the frequency-domain
/// certificate ([`lft_uncertainty::mu`]) avoids.
#[derive(Debug, Clone)]
struct ExactScaling {
    a: Mat<f64>,
    e: Mat<f64>,
    f: Mat<f64>,
    ai: Vec<Mat<f64>>,
}

/// The power of two nearest to `x > 0` (1 for zero, non-finite or extreme `x`).
fn power_of_two_near(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let e = x.log2().round().clamp(-300.0, 300.0);
    2f64.powi(e as i32)
}

impl ExactScaling {
    /// `t_i ≈ P_ii^{-1/2}` from the nominal Lyapunov matrix in the current coordinates,
    /// repeated because the `I` of `A'P + PA = -I` depends on them; then the time and the
    /// parameter balance. A nominal `A` without a Lyapunov solution keeps `T = I`.
    fn of(problem: &RobustProblem) -> Self {
        let n = problem.n_states();
        let mut t = vec![1.0; n];
        for _ in 0..3 {
            let a = Mat::from_fn(n, n, |i, j| problem.a()[(i, j)] * t[j] / t[i]);
            let Ok(p) = riccati::solve_lyapunov(a.as_ref(), Mat::<f64>::identity(n, n).as_ref())
            else {
                break;
            };
            if (0..n).any(|i| !(p[(i, i)].is_finite() && p[(i, i)] > 0.0)) {
                break;
            }
            for (i, ti) in t.iter_mut().enumerate() {
                *ti *= power_of_two_near(1.0 / p[(i, i)].sqrt());
            }
        }
        let a = Mat::from_fn(n, n, |i, j| problem.a()[(i, j)] * t[j] / t[i]);
        let s = power_of_two_near(a.norm_max());
        let m = problem.e().ncols();
        let mut e = Mat::from_fn(n, m, |i, j| problem.e()[(i, j)] / (t[i] * s));
        let mut f = Mat::from_fn(m, n, |i, j| problem.f()[(i, j)] * t[j]);
        for j in 0..m {
            let ej = e.col(j).norm_l2();
            let fj = f.row(j).norm_l2();
            if ej > 0.0 && fj > 0.0 {
                let sigma = power_of_two_near((fj / ej).sqrt());
                for i in 0..n {
                    e[(i, j)] *= sigma;
                    f[(j, i)] /= sigma;
                }
            }
        }
        let ai = problem
            .parameter_matrices()
            .iter()
            .map(|p| Mat::from_fn(n, n, |i, j| p[(i, j)] * t[j] / (t[i] * s)))
            .collect();
        Self {
            a: a * faer::Scale(1.0 / s),
            e,
            f,
            ai,
        }
    }
}

/// The LMI certificate's bisection on `k` from `lo` (certified already, or 0) to the upper
/// bound (or growing the box by 4 while it holds when there is none), each accepted `k`
/// rechecked in f64. `None` when no `k` above `lo` was certified.
fn lmi_bisection(
    problem: &RobustProblem,
    lmi: LmiCertificate,
    mut lo: f64,
    upper: Option<f64>,
    options: &AnalyzeOptions,
) -> Result<Option<Certificate>, LmiError> {
    let scaled = ExactScaling::of(problem);
    let try_k = |k: f64| -> Result<Option<Checked>, LmiError> {
        match lmi {
            LmiCertificate::ParameterDependentLyapunov => {
                pdlf_at(&scaled.a, &scaled.ai, k, options)
            }
            LmiCertificate::QuadraticDScaled => {
                quadratic_at(&scaled.a, &scaled.e, &scaled.f, k, options)
            }
        }
    };
    let mut hi = match upper {
        Some(u) => u,
        None => (4.0 * lo).max(1.0),
    };
    let mut best: Option<(f64, Checked)> = None;
    let (mut solves, mut iterations, mut steps) = (0, 0, 0);
    if upper.is_none() {
        while steps < options.max_bisection_steps {
            steps += 1;
            solves += 1;
            match try_k(hi)? {
                Some(c) => {
                    iterations += c.iterations;
                    lo = hi;
                    best = Some((hi, c));
                    hi *= 4.0;
                }
                None => break,
            }
        }
    }
    while steps < options.max_bisection_steps && hi > lo * (1.0 + options.relative_gap) {
        steps += 1;
        let k = if lo > 0.0 { (lo * hi).sqrt() } else { 0.5 * hi };
        solves += 1;
        match try_k(k)? {
            Some(c) => {
                iterations += c.iterations;
                lo = k;
                best = Some((k, c));
            }
            None => hi = k,
        }
    }
    Ok(best.map(|(k, c)| Certificate {
        kind: match lmi {
            LmiCertificate::ParameterDependentLyapunov => {
                CertificateKind::ParameterDependentLyapunov
            }
            LmiCertificate::QuadraticDScaled => CertificateKind::QuadraticDScaled,
        },
        k,
        checked_margin: c.margin,
        safety: options.safety,
        blocks_checked: c.blocks,
        tightest_block: c.tightest,
        solves,
        solver_iterations: iterations,
    }))
}

/// The robust stability margin: upper bound (destabilizing Δ), complex bound, then a
/// bisection on `k` between them with the chosen LMI certificate, each accepted `k`
/// rechecked in f64. A nominal `A` that is not Hurwitz is an error (margin 0).
pub fn analyze(
    problem: &RobustProblem,
    options: &AnalyzeOptions,
) -> Result<RobustAnalysis, LmiError> {
    if options.max_vertex_parameters > 16 {
        return Err(LmiError::TooManyParameterVertices {
            parameters: options.max_vertex_parameters,
            max_parameters: 16,
        });
    }
    if options.relative_gap.is_nan()
        || options.relative_gap <= 0.0
        || options.safety.is_nan()
        || options.safety < 0.0
    {
        return Err(LmiError::Uncertainty(format!(
            "analyze: relative_gap = {} must be > 0 and safety = {} >= 0",
            options.relative_gap, options.safety
        )));
    }
    let robust = |e: lft_uncertainty::RobustError| LmiError::Robust(e);
    let complex = hinf_norm(problem.a(), problem.e(), problem.f(), 1e-9).map_err(robust)?;
    let complex_margin = if complex.certified && complex.upper > 0.0 {
        1.0 / complex.upper
    } else if complex.upper == 0.0 {
        f64::INFINITY
    } else {
        0.0
    };
    let q = problem.n_parameters();
    let mu = if matches!(options.certificate, CertificateChoice::Lmi(_)) {
        None
    } else {
        Some(mu_bound(problem, &options.mu).map_err(robust)?).filter(|m| m.covered)
    };
    let closes = |lower: f64, upper: f64| upper <= lower * (1.0 + options.relative_gap);
    // When the certified bound puts the worst Δ at a real crossing (a peak at ω = 0), a
    // search over crossings through 0 only is much cheaper and, if it closes the gap, as good
    // as the full one: no Δ can be below the certified bound.
    let real_first = mu
        .as_ref()
        .filter(|m| m.peak_frequency == 0.0)
        .map(|m| {
            let real_only = UpperBoundOptions {
                real_crossings_only: true,
                ..options.search.clone()
            };
            upper_bound(problem, &real_only).map(|found| match found {
                UpperBound::Found(d) if d.verification.holds && closes(m.lower, d.size) => Some(d),
                _ => None,
            })
        })
        .transpose()
        .map_err(robust)?
        .flatten();
    let destabilizing = match real_first {
        Some(d) => Some(d),
        None => match upper_bound(problem, &options.search).map_err(robust)? {
            UpperBound::Found(d) => Some(d),
            UpperBound::NoneFound { .. } => None,
        },
    };
    let upper = destabilizing.as_ref().map(|d| d.size);
    let closes_gap = |lower: f64| upper.is_some_and(|u| closes(lower, u));
    let mut lo = if complex_margin.is_finite() {
        complex_margin
    } else {
        0.0
    };
    let mut best: Option<Certificate> = None;
    if let Some(mu) = mu.as_ref().filter(|m| m.lower > lo) {
        lo = mu.lower;
        best = Some(Certificate {
            kind: CertificateKind::FrequencyDScaledMu,
            k: mu.lower,
            checked_margin: (mu.gamma - mu.peak) / mu.gamma,
            safety: options.safety,
            blocks_checked: mu.frequencies,
            tightest_block: format!(
                "σ̄(D G(jω) D⁻¹) = {:.6} at ω = {:.4} rad/s; crossing-free intervals at γ = {:.6} cover [0, ∞)",
                mu.peak, mu.peak_frequency, mu.gamma
            ),
            solves: 0,
            solver_iterations: 0,
        });
    }
    let lmi = match options.certificate {
        CertificateChoice::FrequencyMu => None,
        _ if closes_gap(lo) => None,
        CertificateChoice::Lmi(c) => Some(c),
        CertificateChoice::Auto if q <= options.max_vertex_parameters => {
            Some(LmiCertificate::ParameterDependentLyapunov)
        }
        // The D-scaled quadratic LMI is, by the KYP lemma, the frequency bound with one D for
        // every ω: it cannot improve on the bound with a D per frequency.
        CertificateChoice::Auto => None,
    };
    if lmi == Some(LmiCertificate::ParameterDependentLyapunov) && q > options.max_vertex_parameters
    {
        return Err(LmiError::TooManyParameterVertices {
            parameters: q,
            max_parameters: options.max_vertex_parameters,
        });
    }
    if let Some(lmi) = lmi {
        if let Some(c) = lmi_bisection(problem, lmi, lo, upper, options)? {
            lo = c.k;
            best = Some(c);
        }
    }
    let certificate = match best {
        Some(c) => c,
        None => Certificate {
            kind: CertificateKind::ComplexSmallGain,
            k: if complex_margin.is_finite() {
                complex_margin
            } else {
                0.0
            },
            checked_margin: if complex.certified {
                complex.upper
            } else {
                0.0
            },
            safety: options.safety,
            blocks_checked: 1,
            tightest_block: "Hamiltonian at γ = 1/k has no imaginary eigenvalue".into(),
            solves: 0,
            solver_iterations: 0,
        },
    };
    debug_assert!(certificate.k <= lo);
    Ok(RobustAnalysis {
        margin: MarginBounds {
            lower: certificate.k,
            upper,
        },
        destabilizing,
        certificate,
        complex,
        complex_margin,
        parameters: q,
        states: problem.n_states(),
    })
}

/// The robust margin of the closed loop `A0 + B0 K` of `model` (its norm-bounded Δ box)
/// with actuator losses `ε_i ∈ [0, eps_max_i]` (`faults`: input index and `eps_max`), as the
/// report named `name`: what every design reports for its gain and a scenario's
/// `[[analyses]]` asks for a gain of a bank.
pub fn gain_margin(
    name: &str,
    model: &ftc_core::LinearModel,
    gain: faer::MatRef<'_, f64>,
    faults: &[(usize, f64)],
    options: &AnalyzeOptions,
) -> Result<crate::MarginReport, LmiError> {
    let started = std::time::Instant::now();
    let params: Vec<lft_uncertainty::FaultParameter> = faults
        .iter()
        .map(|&(input, eps_max)| lft_uncertainty::FaultParameter {
            input,
            eps_min: 0.0,
            eps_max,
        })
        .collect();
    let problem = RobustProblem::closed_loop(model, gain, &params)?;
    let analysis = analyze(&problem, options)?;
    Ok(crate::MarginReport::new(
        name,
        &problem,
        &analysis,
        started.elapsed().as_secs_f64(),
    ))
}
