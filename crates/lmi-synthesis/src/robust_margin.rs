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
//! The dense recheck: every LMI block's eigenvalues at the returned variables, with the
//! explicit safety margin `safety · ‖M‖_F` a strict block must clear. A multi-convexity
//! block that misses `⪰ 0` by `η_i` (solver roundoff) is not ignored: it adds `k² η_i` to
//! every vertex block's largest eigenvalue (the bound `f(δ) ⪯ max_v f(v) + Σ k² η_i I` of a
//! function whose curvature in `δ_i` is at least `-η_i`).

use crate::linalg::sym_eigenvalues;
use crate::sdp::{BlockMatrix, LinExpr, MatExpr, SdpProblem, SdpStatus, SolverOptions};
use crate::LmiError;
use faer::Mat;
use lft_uncertainty::robust::{hinf_norm, upper_bound, HinfNorm, UpperBound, UpperBoundOptions};
use lft_uncertainty::{DestabilizingDelta, RobustProblem};

/// What proves the lower bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CertificateKind {
    ParameterDependentLyapunov,
    QuadraticDScaled,
    ComplexSmallGain,
}

impl CertificateKind {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::ParameterDependentLyapunov => "parameter_dependent_lyapunov",
            Self::QuadraticDScaled => "quadratic_d_scaled",
            Self::ComplexSmallGain => "complex_small_gain",
        }
    }
}

/// Which LMI [`analyze`] tries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CertificateChoice {
    /// Parameter-dependent when `q <= max_vertex_parameters`, D-scaled otherwise.
    Auto,
    ParameterDependentLyapunov,
    QuadraticDScaled,
}

/// Options of [`analyze`].
#[derive(Debug, Clone, PartialEq)]
pub struct AnalyzeOptions {
    pub certificate: CertificateChoice,
    /// The parameter-dependent certificate has `2^q` vertex LMIs: at most this many `q`.
    pub max_vertex_parameters: usize,
    /// Stop the bisection when `upper / lower <= 1 + relative_gap`.
    pub relative_gap: f64,
    pub max_bisection_steps: usize,
    /// A strict block must have margin above `safety · ‖M‖_F`.
    pub safety: f64,
    pub search: UpperBoundOptions,
    pub solver: SolverOptions,
}

impl Default for AnalyzeOptions {
    fn default() -> Self {
        Self {
            certificate: CertificateChoice::Auto,
            max_vertex_parameters: 8,
            relative_gap: 2e-3,
            max_bisection_steps: 30,
            safety: 1e-9,
            search: UpperBoundOptions::default(),
            solver: SolverOptions::default(),
        }
    }
}

/// The certificate of the lower bound, as rechecked outside the solver.
#[derive(Debug, Clone, PartialEq)]
pub struct Certificate {
    pub kind: CertificateKind,
    /// The box size it proves.
    pub k: f64,
    /// Smallest margin over the rechecked blocks, relative to each block's `‖M‖_F`
    /// (vertex blocks include the multi-convexity allowance); `> safety` when it holds.
    pub checked_margin: f64,
    pub safety: f64,
    /// LMI blocks rechecked.
    pub blocks_checked: usize,
    /// The block with the smallest margin.
    pub tightest_block: String,
    /// Clarabel solves (bisection steps that reached the solver).
    pub solves: usize,
    pub solver_iterations: u32,
}

/// Lower and upper bound on the margin `k*`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarginBounds {
    pub lower: f64,
    /// `None`: no destabilizing Δ found on any ray tried.
    pub upper: Option<f64>,
}

/// The result of [`analyze`].
#[derive(Debug, Clone, PartialEq)]
pub struct RobustAnalysis {
    pub margin: MarginBounds,
    /// The destabilizing Δ of the upper bound (verified by eigenvalues).
    pub destabilizing: Option<DestabilizingDelta>,
    pub certificate: Certificate,
    /// `‖F(sI - A)^{-1}E‖∞` and its margin `1/upper` (exact for a full complex Δ).
    pub complex: HinfNorm,
    pub complex_margin: f64,
    pub parameters: usize,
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

fn relative_extreme(m: &Mat<f64>, negative: bool, what: &str) -> Result<(f64, f64), LmiError> {
    let ev = sym_eigenvalues(m.as_ref(), what)?;
    let norm = m.norm_l2().max(f64::MIN_POSITIVE);
    let e = if negative {
        ev.last().copied().unwrap_or(f64::NAN)
    } else {
        ev.first().copied().unwrap_or(f64::NAN)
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
    // Dense recheck.
    let mut eta = 0.0;
    let mut blocks = 0;
    for i in 1..=q {
        let c = mats[i].transpose() * &pv[i] + &pv[i] * mats[i];
        let (lmin, _) = relative_extreme(&c, false, "multi-convexity")?;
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
        let (lmax, norm) = relative_extreme(&m, true, "vertex LMI")?;
        let rel = -(lmax + k * k * eta) / norm;
        if rel < worst.0 {
            worst = (rel, format!("vertex LMI at δ = {:?}·k", v));
        }
        let (pmin, pnorm) = relative_extreme(&pm, false, "P(v)")?;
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
    let mut worst = (f64::INFINITY, String::new());
    let (lmax, norm) = relative_extreme(&full, true, "D-scaled LMI")?;
    worst = worst.min_by_margin(-lmax / norm, "D-scaled LMI");
    let (pmin, pnorm) = relative_extreme(&pm, false, "P")?;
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
    let found = upper_bound(problem, &options.search).map_err(robust)?;
    let destabilizing = match found {
        UpperBound::Found(d) => Some(d),
        UpperBound::NoneFound { .. } => None,
    };
    let complex = hinf_norm(problem.a(), problem.e(), problem.f(), 1e-9).map_err(robust)?;
    let complex_margin = if complex.certified && complex.upper > 0.0 {
        1.0 / complex.upper
    } else if complex.upper == 0.0 {
        f64::INFINITY
    } else {
        0.0
    };
    // Time scaling: A + EΔF and (A + EΔF)/s are stable together.
    let s = problem.a().norm_max().max(f64::MIN_POSITIVE);
    let a = problem.a() * faer::Scale(1.0 / s);
    let e = problem.e() * faer::Scale(1.0 / s);
    let f = problem.f().to_owned();
    let q = problem.n_parameters();
    let ai: Vec<Mat<f64>> = problem
        .parameter_matrices()
        .iter()
        .map(|m| m * faer::Scale(1.0 / s))
        .collect();
    let kind = match options.certificate {
        CertificateChoice::Auto if q <= options.max_vertex_parameters => {
            CertificateKind::ParameterDependentLyapunov
        }
        CertificateChoice::Auto => CertificateKind::QuadraticDScaled,
        CertificateChoice::ParameterDependentLyapunov => {
            if q > options.max_vertex_parameters {
                return Err(LmiError::TooManyParameterVertices {
                    parameters: q,
                    max_parameters: options.max_vertex_parameters,
                });
            }
            CertificateKind::ParameterDependentLyapunov
        }
        CertificateChoice::QuadraticDScaled => CertificateKind::QuadraticDScaled,
    };
    let try_k = |k: f64| -> Result<Option<Checked>, LmiError> {
        match kind {
            CertificateKind::ParameterDependentLyapunov => pdlf_at(&a, &ai, k, options),
            _ => quadratic_at(&a, &e, &f, k, options),
        }
    };
    let upper = destabilizing.as_ref().map(|d| d.size);
    let mut lo = if complex_margin.is_finite() {
        complex_margin
    } else {
        0.0
    };
    let mut hi = match upper {
        Some(u) => u,
        None => (4.0 * lo).max(1.0),
    };
    let mut best: Option<(f64, Checked)> = None;
    let mut solves = 0;
    let mut iterations = 0;
    let mut steps = 0;
    // With no destabilizing Δ, grow the box until the certificate fails (bounded steps).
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
    let certificate = match best {
        Some((k, c)) => Certificate {
            kind,
            k,
            checked_margin: c.margin,
            safety: options.safety,
            blocks_checked: c.blocks,
            tightest_block: c.tightest,
            solves,
            solver_iterations: iterations,
        },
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
            solves,
            solver_iterations: iterations,
        },
    };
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
