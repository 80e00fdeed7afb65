//! Theorem 5 (reliable control, LMIs (4.23)-(4.24)) and Theorem 6 (guaranteed cost,
//! (4.35)-(4.38)) for norm-bounded uncertainty plus actuator loss of effectiveness.

use crate::linalg::{diag_mat, eigenvalues, inverse, sym_eigenvalues, sym_sqrt};
use crate::scaling::{Congruence, ScalingReport, StateScaling};
use crate::sdp::{
    BlockMatrix, LinExpr, MatExpr, ProblemSize, Scalar, SdpProblem, SdpSolution, SdpStatus,
    SolverOptions,
};
use crate::verify::{
    check_samples, closed_loop_spectrum, delta_samples, fault_grid, fault_vertices, losses,
    perturbed, summarize, DeltaSample, DeltaSampling, LmiBlockCheck, SpectrumCheck,
};
use crate::LmiError;
use faer::{c64, Mat, MatRef};
use ftc_core::fault::{faulty_input_matrix, validate_fault_set};
use ftc_core::matrix::{expect_finite, expect_shape, expect_symmetric};
use ftc_core::{ActuatorFault, LinearModel};

/// How the LMIs are handed to the solver. Both describe the same set of `(Y, F, S1, S2)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Formulation {
    /// (4.23)-(4.24) exactly as printed: one `(n + k1 + k2 + n + m)`-square LMI per fault
    /// vertex (62 x 62 on the B747).
    AsWritten,
    /// The same LMIs with the rows of the Schur blocks that are parallel merged: rows of
    /// `[F1; Q^{1/2}]` that pick the same state direction (and rows of
    /// `[F2(I - E_ε); R^{1/2}]` that pick the same input) become one row each, with a scalar
    /// `v ≤ 1 / Σ c_k²/d_k` that a few 3-dimensional second-order cones enforce. On the
    /// B747 the LMIs shrink from 62 x 62 to 28 x 28. Equivalence: see `docs/lmi.md`.
    Condensed,
    /// Split the model into the connected components of its coupling graph (entries of `A`
    /// and `B` below `decouple_tolerance` times their matrix's largest entry count as no
    /// coupling; `E_k`/`F_k` channels, `Q` and `R` couple exactly), solve each component in
    /// the `Condensed` form, and assemble block-diagonal `Y`, `F`, `S`. The assembled point
    /// is then checked against the LMIs of the *full* model; if it fails there, the full
    /// `Condensed` problem is solved instead (the report says so). Inputs that end up with
    /// no states (the B747's engines, whose columns are ~1e-8) get a zero gain.
    #[default]
    Decoupled,
}

impl Formulation {
    /// The name in files and reports: `as-written`, `condensed` or `decoupled`.
    pub fn as_str(self) -> &'static str {
        match self {
            Formulation::AsWritten => "as-written",
            Formulation::Condensed => "condensed",
            Formulation::Decoupled => "decoupled",
        }
    }
}

/// What the solver optimizes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum MarginObjective {
    /// Maximize `t` with every LMI `⪯ -tI`, `Y ⪰ tI`, `S ⪰ tI` (well posed: `t` is
    /// bounded by the `-I` blocks and `Y` cannot shrink to 0).
    #[default]
    MaxMargin,
    /// Maximize `t` with the margin on the state block only: every LMI
    /// `⪯ -t·diag(I_n, 0)` and `Y ⪰ tI`. By the Schur complement this is the margin of the
    /// robust Lyapunov inequality itself; the scaling blocks `-S`, `-I` stay strict because
    /// `Y ≻ 0` forces them (a zero `s_k` would need `F1_k Y = 0`).
    MaxStateMargin,
    /// Feasibility with a fixed margin `m`: every LMI `⪯ -mI`, `Y ⪰ mI`, `S ⪰ mI`.
    FixedMargin(f64),
}

/// Settings of [`reliable_design`] and [`guaranteed_cost_design`].
#[derive(Debug, Clone, PartialEq)]
pub struct ReliableOptions {
    /// How the LMIs are handed to Clarabel (default [`Formulation::Decoupled`]).
    pub formulation: Formulation,
    /// The state congruence `T` applied before the solve (default `T = X_w^{-1/2}`).
    pub scaling: StateScaling,
    /// Balance each uncertainty channel `k` (`E_k → d_k E_k`, `F_k → F_k / d_k`, which
    /// leaves `E Δ F` unchanged because diagonal `D` commutes with Δ, the scaling set (2.8))
    /// so that `‖E_k‖ = ‖F_k‖` in the scaled coordinates.
    pub balance_channels: bool,
    /// What the solver optimizes (default [`MarginObjective::MaxMargin`]).
    pub objective: MarginObjective,
    /// Clarabel settings.
    pub solver: SolverOptions,
    /// Points per faulty actuator on `[0, ε_max]` in the spectrum check (ends included).
    pub fault_grid_points: usize,
    /// Δ samples drawn from the model's uncertainty for the spectrum check
    /// ([`delta_samples`]); `Δ = 0` is always checked as well.
    pub delta_sampling: DeltaSampling,
    /// More Δ samples from the caller, checked too.
    pub delta_samples: Vec<DeltaSample>,
    /// Refuse fault sets with more box vertices (one LMI each) than this.
    pub max_fault_vertices: usize,
    /// Relative size below which an entry of `A` or `B` does not couple two components
    /// ([`Formulation::Decoupled`] only; the full model is always verified).
    pub decouple_tolerance: f64,
}

impl Default for ReliableOptions {
    fn default() -> Self {
        Self {
            formulation: Formulation::default(),
            scaling: StateScaling::default(),
            balance_channels: false,
            objective: MarginObjective::default(),
            solver: SolverOptions::default(),
            fault_grid_points: 11,
            delta_sampling: DeltaSampling::default(),
            delta_samples: Vec::new(),
            max_fault_vertices: 64,
            decouple_tolerance: 1e-6,
        }
    }
}

/// How the SDP was solved.
#[derive(Debug, Clone, PartialEq)]
pub struct SolveReport {
    /// Clarabel's final status (`Solved` for every design returned).
    pub status: SdpStatus,
    /// Interior-point iterations (summed over the components).
    pub iterations: u32,
    /// Clarabel's solve time.
    pub solve_seconds: f64,
    /// Building the SDP, Clarabel's setup and solve.
    pub total_seconds: f64,
    /// Size of the problem handed to Clarabel.
    pub size: ProblemSize,
    /// The formulation actually solved (after a fallback, `condensed`).
    pub formulation: Formulation,
    /// The state congruence used and its conditioning.
    pub scaling: ScalingReport,
    /// `"max-margin"`, `"fixed-margin"` or `"min-lambda"`.
    pub objective: &'static str,
    /// The solver's margin `t` (max-margin) or the fixed margin used (the smallest over the
    /// components for a decoupled solve).
    pub margin: f64,
    /// Independent SDPs solved (components of a decoupled solve; 1 otherwise). `iterations`
    /// and the times are sums over them.
    pub components: usize,
    /// Anything the reader of the report should know (e.g. a fallback).
    pub note: Option<String>,
}

/// What was checked outside the solver.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignVerification {
    /// Every LMI of the theorem rebuilt densely from the returned variables (in the scaled
    /// coordinates, which by congruence have the same inertia as the original ones), plus
    /// `Y ≻ 0` and `S ≻ 0`.
    pub lmi_blocks: Vec<LmiBlockCheck>,
    /// Smallest margin over `lmi_blocks`.
    pub lmi_min_margin: f64,
    /// Every block of `lmi_blocks` holds strictly (margin beyond roundoff).
    pub lmi_holds: bool,
    /// The closed-loop spectrum over the fault grid and the Δ samples (sampled, not proved).
    pub spectrum: SpectrumCheck,
    /// What the LMI check proves.
    pub proved: String,
    /// What was only sampled.
    pub sampled: String,
    /// `lmi_holds` and every sampled closed loop stable (and, for Theorem 6, the costs within
    /// the bound).
    pub passed: bool,
}

/// A Theorem 5 design.
#[derive(Debug, Clone, PartialEq)]
pub struct ReliableDesign {
    /// The faulty actuators with their largest loss `ε_i,max`.
    pub faults: Vec<ActuatorFault>,
    /// The corners of the fault box, one LMI each (`ε = 0` gives (4.23)).
    pub fault_vertices: Vec<Vec<f64>>,
    /// `K = -F Y⁻¹`, `u = K x` (model coordinates).
    pub k: Mat<f64>,
    /// Certificate `Y ≻ 0` (model coordinates), `X = Y⁻¹` the Lyapunov matrix.
    pub y: Mat<f64>,
    /// The variable `F` of (4.23)-(4.24), `m x n` (model coordinates), with `K = -F Y⁻¹`.
    pub f: Mat<f64>,
    /// Diagonals of the scalings `S1 ∈ 𝒮`, `S2 ∈ 𝒮` (2.8).
    pub s1: Vec<f64>,
    /// Diagonal of the scaling `S2` of the `B` uncertainty channels.
    pub s2: Vec<f64>,
    /// Eigenvalues of `A0 + B0(I - E_εmax)K` (nominal model, worst fault).
    pub closed_loop_poles: Vec<c64>,
    /// Clarabel's status, iterations, times and the margin found.
    pub solve: SolveReport,
    /// The LMIs rebuilt at the returned variables, and the closed-loop spectrum.
    pub verification: DesignVerification,
}

/// A Theorem 6 design.
#[derive(Debug, Clone, PartialEq)]
pub struct GuaranteedCostDesign {
    /// The Theorem 5 part: gain, certificate `Y`, scalings and their checks.
    pub design: ReliableDesign,
    /// The initial state `x(0)` the cost is guaranteed for (`n` values).
    pub x0: Vec<f64>,
    /// The optimal `λ` of (4.35): the guaranteed bound on `J = ∫ x'Qx + u'Ru`.
    pub lambda: f64,
    /// `x0' Y⁻¹ x0`, recomputed (≤ λ by (4.36)).
    pub x0_y_inv_x0: f64,
    /// Largest true cost `x0' P x0` over the fault grid and Δ samples (`P` from the
    /// closed-loop Lyapunov equation `A_cl'P + P A_cl + Q + K'RK = 0`).
    pub max_true_cost: f64,
    /// The fault vector `ε` (one per faulty actuator) where `max_true_cost` occurs.
    pub worst_cost_eps: Vec<f64>,
    /// Every sampled closed loop stable, `max_true_cost <= λ (1 + 1e-9)` and
    /// `x0_y_inv_x0 <= λ (1 + 1e-7) + 1e-12`.
    pub cost_ok: bool,
    /// The max-margin solve that fixes the strict margin used by the λ solve.
    pub margin_solve: SolveReport,
}

#[derive(Debug, Clone, Copy)]
enum Denominator {
    One,
    S1(usize),
    S2(usize),
}

/// Parallel rows merged: `Σ_k (1/d_k) Z' r_k r_k' Z = Σ_g (Σ c_k²/d_k) Z' ℓ_g ℓ_g' Z`.
struct RowGroup {
    direction: Vec<f64>,
    members: Vec<(f64, Denominator)>,
}

fn group_rows(rows: impl IntoIterator<Item = (Vec<f64>, Denominator)>) -> Vec<RowGroup> {
    let mut groups: Vec<RowGroup> = Vec::new();
    for (row, d) in rows {
        let norm = row.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm == 0.0 {
            continue;
        }
        let lead = row
            .iter()
            .copied()
            .find(|v| v.abs() > 1e-12 * norm)
            .unwrap_or(1.0);
        let c = norm * lead.signum();
        let dir: Vec<f64> = row.iter().map(|v| v / c).collect();
        match groups.iter_mut().find(|g| {
            g.direction
                .iter()
                .zip(&dir)
                .all(|(a, b)| (a - b).abs() <= 1e-12)
        }) {
            Some(g) => g.members.push((c, d)),
            None => groups.push(RowGroup {
                direction: dir,
                members: vec![(c, d)],
            }),
        }
    }
    groups
}

/// The data in scaled coordinates.
struct Prepared {
    n: usize,
    m: usize,
    k1: usize,
    k2: usize,
    faults: Vec<ActuatorFault>,
    vertices: Vec<Vec<f64>>,
    a: Mat<f64>,
    b: Mat<f64>,
    e1: Mat<f64>,
    f1: Mat<f64>,
    e2: Mat<f64>,
    f2: Mat<f64>,
    /// `Q^{1/2} T`.
    qh: Mat<f64>,
    /// `R^{1/2}`.
    rh: Mat<f64>,
    congruence: Congruence,
    /// Channel balancing factors `d_k` (1 when not balanced): the model's `S = d² s`.
    d1: Vec<f64>,
    d2: Vec<f64>,
}

/// `d_k = √(‖F_k‖ / ‖E_k‖)` (clamped to [1e-6, 1e6]; 1 for an empty channel), applied as
/// `E_k → d_k E_k`, `F_k → F_k / d_k`.
fn balance(e: &mut Mat<f64>, f: &mut Mat<f64>, enabled: bool) -> Vec<f64> {
    (0..e.ncols())
        .map(|k| {
            let en = (0..e.nrows())
                .map(|i| e[(i, k)] * e[(i, k)])
                .sum::<f64>()
                .sqrt();
            let fnorm = (0..f.ncols())
                .map(|j| f[(k, j)] * f[(k, j)])
                .sum::<f64>()
                .sqrt();
            let d = if enabled && en > 0.0 && fnorm > 0.0 {
                (fnorm / en).sqrt().clamp(1e-6, 1e6)
            } else {
                1.0
            };
            for i in 0..e.nrows() {
                e[(i, k)] *= d;
            }
            for j in 0..f.ncols() {
                f[(k, j)] /= d;
            }
            d
        })
        .collect()
}

fn check_weights(
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
    n: usize,
    m: usize,
) -> Result<(), LmiError> {
    expect_shape("Q", q, n, n, &format!("Q weights the {n} states"))?;
    expect_shape("R", r, m, m, &format!("R weights the {m} inputs"))?;
    expect_finite("Q", q)?;
    expect_finite("R", r)?;
    expect_symmetric("Q", q, 1e-10)?;
    expect_symmetric("R", r, 1e-10)?;
    let lq = sym_eigenvalues(q, "Q")?;
    let qmin = lq.first().copied().unwrap_or(0.0);
    let qmax = lq.last().copied().unwrap_or(0.0).abs();
    if qmin < -1e-12 * qmax.max(1.0) {
        return Err(LmiError::QNotPositiveSemidefinite {
            min_eigenvalue: qmin,
        });
    }
    let lr = sym_eigenvalues(r, "R")?;
    let rmin = lr.first().copied().unwrap_or(0.0);
    if rmin <= 0.0 {
        return Err(LmiError::RNotPositiveDefinite {
            min_eigenvalue: rmin,
        });
    }
    Ok(())
}

/// Uncertainty factors as matrices (zero columns when absent), shape-checked.
/// `(E1, F1, E2, F2)`.
pub(crate) type Factors = (Mat<f64>, Mat<f64>, Mat<f64>, Mat<f64>);

pub(crate) fn factors(model: &LinearModel) -> Result<Factors, LmiError> {
    let (n, m) = (model.n_states(), model.n_inputs());
    expect_shape("A", model.a.as_ref(), n, n, "A must be square")?;
    expect_shape("B", model.b.as_ref(), n, m, "B needs one row per state")?;
    expect_finite("A", model.a.as_ref())?;
    expect_finite("B", model.b.as_ref())?;
    let pair = |e: Option<&Mat<f64>>,
                f: Option<&Mat<f64>>,
                en: &str,
                fname: &str,
                fcols: usize|
     -> Result<(Mat<f64>, Mat<f64>), LmiError> {
        match (e, f) {
            (Some(e), Some(f)) => {
                let k = e.ncols();
                expect_shape(en, e.as_ref(), n, k, "one row per state")?;
                expect_shape(
                    fname,
                    f.as_ref(),
                    k,
                    fcols,
                    &format!("{en} has {k} columns"),
                )?;
                expect_finite(en, e.as_ref())?;
                expect_finite(fname, f.as_ref())?;
                Ok((e.clone(), f.clone()))
            }
            (None, None) => Ok((Mat::zeros(n, 0), Mat::zeros(0, fcols))),
            _ => Err(LmiError::UnpairedFactor {
                factors: format!("{en}/{fname}"),
            }),
        }
    };
    let u = model.uncertainty.as_ref();
    let (e1, f1) = pair(
        u.and_then(|u| u.e1.as_ref()),
        u.and_then(|u| u.f1.as_ref()),
        "E1",
        "F1",
        n,
    )?;
    let (e2, f2) = pair(
        u.and_then(|u| u.e2.as_ref()),
        u.and_then(|u| u.f2.as_ref()),
        "E2",
        "F2",
        m,
    )?;
    Ok((e1, f1, e2, f2))
}

fn prepare(
    model: &LinearModel,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
    faults: &[ActuatorFault],
    options: &ReliableOptions,
) -> Result<Prepared, LmiError> {
    validate_fault_set(faults, model.n_inputs())?;
    let samples = options.delta_sampling.vertices + options.delta_sampling.random;
    crate::verify::check_sweep_size(
        faults.len(),
        options.fault_grid_points,
        samples + options.delta_samples.len() + 1,
    )?;
    prepare_inner(model, q, r, faults, options)
}

/// As [`prepare`], but an empty fault set (a decoupled component without faulty
/// actuators) is allowed.
fn prepare_inner(
    model: &LinearModel,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
    faults: &[ActuatorFault],
    options: &ReliableOptions,
) -> Result<Prepared, LmiError> {
    let (n, m) = (model.n_states(), model.n_inputs());
    if n == 0 {
        return Err(ftc_core::MatrixError::Empty { name: "A".into() }.into());
    }
    let (e1, f1, e2, f2) = factors(model)?;
    check_weights(q, r, n, m)?;
    if !faults.is_empty() {
        validate_fault_set(faults, m)?;
    }
    check_samples(model, &options.delta_samples)?;
    let vertices_count = 1u128 << faults.len().min(127);
    if vertices_count > options.max_fault_vertices as u128 {
        return Err(LmiError::TooManyFaultVertices {
            actuators: faults.len(),
            max: options.max_fault_vertices,
        });
    }
    let vertices = fault_vertices(faults);
    let c = Congruence::build(
        &options.scaling,
        model.a.as_ref(),
        model.b.as_ref(),
        q,
        r,
        faults,
    )?;
    let q_half = sym_sqrt(q, "Q")?;
    let r_half = sym_sqrt(r, "R")?;
    let mut e1s = &c.t_inv * &e1;
    let mut f1s = &f1 * &c.t;
    let mut e2s = &c.t_inv * &e2;
    let mut f2s = f2;
    let d1 = balance(&mut e1s, &mut f1s, options.balance_channels);
    let d2 = balance(&mut e2s, &mut f2s, options.balance_channels);
    Ok(Prepared {
        n,
        m,
        k1: e1.ncols(),
        k2: e2.ncols(),
        faults: faults.to_vec(),
        vertices,
        a: &c.t_inv * &model.a * &c.t,
        b: &c.t_inv * &model.b,
        e1: e1s,
        f1: f1s,
        e2: e2s,
        f2: f2s,
        qh: &q_half * &c.t,
        rh: r_half,
        congruence: c,
        d1,
        d2,
    })
}

struct Vars {
    y: MatExpr,
    f: MatExpr,
    s1: MatExpr,
    s2: MatExpr,
}

fn diag_entries(s: &MatExpr) -> Vec<LinExpr> {
    (0..s.nrows()).map(|i| s.at(i, i)).collect()
}

fn vertex_label(eps: &[f64]) -> String {
    let parts: Vec<String> = eps.iter().map(|e| format!("{e}")).collect();
    format!("eps = [{}]", parts.join(", "))
}

/// `v (α + Σ c_k²/s_k) ≤ 1` for one merged row group (see [`Formulation::Condensed`]).
fn add_group_bound(
    p: &mut SdpProblem,
    v: Scalar,
    members: &[(f64, Denominator)],
    s1: &[LinExpr],
    s2: &[LinExpr],
) -> Result<(), LmiError> {
    let alpha: f64 = members
        .iter()
        .filter(|m| matches!(m.1, Denominator::One))
        .map(|m| m.0 * m.0)
        .sum();
    let variable: Vec<(f64, LinExpr)> = members
        .iter()
        .filter_map(|&(c, d)| match d {
            Denominator::One => None,
            Denominator::S1(k) => Some((c, s1[k].clone())),
            Denominator::S2(k) => Some((c, s2[k].clone())),
        })
        .collect();
    let vv = LinExpr::var(v);
    if variable.is_empty() {
        // α v ≤ 1.
        return p.nonneg(LinExpr::constant(1.0).sub(&vv.scale(alpha)));
    }
    // v(α + Σ c²/s) ≤ 1  ⇔  α v² + Σ c² v²/s ≤ v  (v > 0), with τ_k s_k ≥ (c_k v)².
    let mut slack = vv.clone();
    for (c, s) in variable {
        let tau = LinExpr::var(p.scalar());
        p.second_order_cone(vec![tau.add(&s), tau.sub(&s), vv.scale(2.0 * c)])?;
        slack = slack.sub(&tau);
    }
    if alpha > 0.0 {
        let tau = LinExpr::var(p.scalar());
        let one = LinExpr::constant(1.0);
        p.second_order_cone(vec![
            tau.add(&one),
            tau.sub(&one),
            vv.scale(2.0 * alpha.sqrt()),
        ])?;
        slack = slack.sub(&tau);
    }
    p.nonneg(slack)
}

/// Adds (4.23)-(4.24) (one per fault vertex) `⪯ -margin I`, `Y ⪰ margin I`, `S ⪰ margin I`.
fn add_theorem5(
    p: &mut SdpProblem,
    d: &Prepared,
    formulation: Formulation,
    margin: &LinExpr,
    state_block_only: bool,
) -> Result<Vars, LmiError> {
    let (n, m, k1, k2) = (d.n, d.m, d.k1, d.k2);
    let y = p.symmetric(n);
    let f = p.full(m, n);
    let s1 = p.diagonal(k1);
    let s2 = p.diagonal(k2);
    let s1e = diag_entries(&s1);
    let s2e = diag_entries(&s2);
    // Shared by every vertex: A Y + Y A' + E1 S1 E1' + E2 S2 E2'.
    let mut common = MatExpr::left_mul(d.a.as_ref(), &y)?.plus_transpose()?;
    if k1 > 0 {
        common = common.add(&s1.congruence(d.e1.as_ref())?)?;
    }
    if k2 > 0 {
        common = common.add(&s2.congruence(d.e2.as_ref())?)?;
    }
    let y_groups = if formulation != Formulation::AsWritten {
        let rows = (0..k1)
            .map(|k| ((0..n).map(|j| d.f1[(k, j)]).collect(), Denominator::S1(k)))
            .chain((0..n).map(|i| ((0..n).map(|j| d.qh[(i, j)]).collect(), Denominator::One)));
        let groups = group_rows(rows);
        let v: Vec<Scalar> = groups.iter().map(|_| p.scalar()).collect();
        for (g, &vg) in groups.iter().zip(&v) {
            add_group_bound(p, vg, &g.members, &s1e, &s2e)?;
        }
        Some((groups, v))
    } else {
        None
    };
    for eps in &d.vertices {
        let l = losses(&d.faults, eps);
        let bf = faulty_input_matrix(d.b.as_ref(), &l);
        let bff = MatExpr::left_mul(bf.as_ref(), &f)?;
        let theta = common.sub(&bff.plus_transpose()?)?;
        // F2 (I - E_ε): F_2f = -F2(I - E_ε) F.
        let f2f_data = faulty_input_matrix(d.f2.as_ref(), &l);
        let name = if eps.iter().all(|&e| e == 0.0) {
            format!("(4.23) {}", vertex_label(eps))
        } else {
            format!("(4.24) {}", vertex_label(eps))
        };
        let parts = match &y_groups {
            None => {
                let mut b = BlockMatrix::square(&[n, k1, k2, n, m]);
                b.set(0, 0, theta)?;
                b.set_sym(1, 0, MatExpr::left_mul(d.f1.as_ref(), &y)?)?;
                b.set_sym(2, 0, MatExpr::left_mul(f2f_data.as_ref(), &f)?.neg())?;
                b.set_sym(3, 0, MatExpr::left_mul(d.qh.as_ref(), &y)?)?;
                b.set_sym(4, 0, MatExpr::left_mul(d.rh.as_ref(), &f)?)?;
                b.set(1, 1, s1.neg())?;
                b.set(2, 2, s2.neg())?;
                b.set(3, 3, MatExpr::identity(n).neg())?;
                b.set(4, 4, MatExpr::identity(m).neg())?;
                vec![b.build()]
            }
            Some((groups, v)) => {
                let f_rows = (0..k2)
                    .map(|k| {
                        (
                            (0..m).map(|j| f2f_data[(k, j)]).collect(),
                            Denominator::S2(k),
                        )
                    })
                    .chain(
                        (0..m).map(|i| ((0..m).map(|j| d.rh[(i, j)]).collect(), Denominator::One)),
                    );
                let f_groups = group_rows(f_rows);
                let u: Vec<Scalar> = f_groups.iter().map(|_| p.scalar()).collect();
                for (g, &ug) in f_groups.iter().zip(&u) {
                    add_group_bound(p, ug, &g.members, &s1e, &s2e)?;
                }
                let lmat = Mat::from_fn(groups.len(), n, |g, j| groups[g].direction[j]);
                let nmat = Mat::from_fn(f_groups.len(), m, |g, j| f_groups[g].direction[j]);
                let diag = |vars: &[Scalar]| {
                    let e: Vec<LinExpr> = vars.iter().map(|&v| LinExpr::var(v)).collect();
                    MatExpr::from_diagonal(&e)
                };
                let mut b = BlockMatrix::square(&[n, groups.len(), f_groups.len()]);
                b.set(0, 0, theta)?;
                b.set_sym(1, 0, MatExpr::left_mul(lmat.as_ref(), &y)?)?;
                b.set_sym(2, 0, MatExpr::left_mul(nmat.as_ref(), &f)?)?;
                b.set(1, 1, diag(v).neg())?;
                b.set(2, 2, diag(&u).neg())?;
                vec![b.build()]
            }
        };
        for lmi in parts {
            if state_block_only {
                let mut w = BlockMatrix::square(&[n, lmi.nrows() - n]);
                w.set(0, 0, MatExpr::scalar_identity(margin, n))?;
                p.lmi_le(&name, &lmi.add(&w.build())?, &LinExpr::default())?;
            } else {
                p.lmi_le(&name, &lmi, margin)?;
            }
        }
    }
    p.lmi_ge("Y", &y, margin)?;
    if !state_block_only {
        if k1 > 0 {
            p.lmi_ge("S1", &s1, margin)?;
        }
        if k2 > 0 {
            p.lmi_ge("S2", &s2, margin)?;
        }
    }
    Ok(Vars { y, f, s1, s2 })
}

/// The point in scaled coordinates.
pub(crate) struct Point {
    ys: Mat<f64>,
    fs: Mat<f64>,
    s1: Vec<f64>,
    s2: Vec<f64>,
}

fn extract(sol: &SdpSolution, v: &Vars) -> Point {
    let ys = ftc_core::matrix::symmetrize(sol.value(&v.y).as_ref());
    let s1m = sol.value(&v.s1);
    let s2m = sol.value(&v.s2);
    Point {
        ys,
        fs: sol.value(&v.f),
        s1: (0..s1m.nrows()).map(|i| s1m[(i, i)]).collect(),
        s2: (0..s2m.nrows()).map(|i| s2m[(i, i)]).collect(),
    }
}

/// (4.23)/(4.24) at one vertex, rebuilt densely (independent of the modelling layer).
fn dense_theorem5_block(d: &Prepared, p: &Point, eps: &[f64]) -> Mat<f64> {
    let (n, m, k1, k2) = (d.n, d.m, d.k1, d.k2);
    let l = losses(&d.faults, eps);
    let bf = faulty_input_matrix(d.b.as_ref(), &l);
    let s1 = diag_mat(&p.s1);
    let s2 = diag_mat(&p.s2);
    let ay = &d.a * &p.ys;
    let bff = &bf * &p.fs;
    let theta = &ay + ay.transpose() - &bff - bff.transpose()
        + &d.e1 * &s1 * d.e1.transpose()
        + &d.e2 * &s2 * d.e2.transpose();
    let f2f = -(faulty_input_matrix(d.f2.as_ref(), &l) * &p.fs);
    let g = [&d.f1 * &p.ys, f2f, &d.qh * &p.ys, &d.rh * &p.fs];
    let size = n + k1 + k2 + n + m;
    let mut out = Mat::<f64>::zeros(size, size);
    out.as_mut().submatrix_mut(0, 0, n, n).copy_from(&theta);
    let mut r0 = n;
    for (bi, gb) in g.iter().enumerate() {
        let h = gb.nrows();
        out.as_mut().submatrix_mut(r0, 0, h, n).copy_from(gb);
        out.as_mut()
            .submatrix_mut(0, r0, n, h)
            .copy_from(gb.transpose());
        for i in 0..h {
            out[(r0 + i, r0 + i)] = match bi {
                0 => -p.s1[i],
                1 => -p.s2[i],
                _ => -1.0,
            };
        }
        r0 += h;
    }
    out
}

fn theorem5_checks(d: &Prepared, p: &Point) -> Result<Vec<LmiBlockCheck>, LmiError> {
    let mut blocks = Vec::new();
    for eps in &d.vertices {
        let label = if eps.iter().all(|&e| e == 0.0) {
            "(4.23)"
        } else {
            "(4.24)"
        };
        let m = dense_theorem5_block(d, p, eps);
        blocks.push(LmiBlockCheck::of(
            format!("{label} {}", vertex_label(eps)),
            m.as_ref(),
            true,
            true,
        )?);
    }
    blocks.push(LmiBlockCheck::of("Y > 0", p.ys.as_ref(), false, true)?);
    if d.k1 > 0 {
        blocks.push(LmiBlockCheck::of(
            "S1 > 0",
            diag_mat(&p.s1).as_ref(),
            false,
            true,
        )?);
    }
    if d.k2 > 0 {
        blocks.push(LmiBlockCheck::of(
            "S2 > 0",
            diag_mat(&p.s2).as_ref(),
            false,
            true,
        )?);
    }
    Ok(blocks)
}

fn solver_failure(design: &'static str, sol: &SdpSolution, formulation: Formulation) -> LmiError {
    let hint = match sol.status {
        SdpStatus::PrimalInfeasible | SdpStatus::AlmostPrimalInfeasible => {
            "the LMIs have no solution with this margin: lower eps_max, the uncertainty (E1, E2) or the fixed margin, or use the max-margin objective".to_owned()
        }
        SdpStatus::DualInfeasible | SdpStatus::AlmostDualInfeasible => {
            "the objective is unbounded: bound Y or use the max-margin objective".to_owned()
        }
        SdpStatus::MaxIterations | SdpStatus::MaxTime => {
            "raise max_iter / the time limit, or use worst-case-are scaling".to_owned()
        }
        _ => format!(
            "the problem is numerically hard in this form ({}); use worst-case-are scaling and the max-margin objective, or the other formulation",
            formulation.as_str()
        ),
    };
    LmiError::SolverFailed {
        design,
        status: sol.status,
        iterations: sol.iterations,
        hint,
    }
}

impl SolveReport {
    /// Adds `text` to the note (after what is there, `; `-separated).
    pub(crate) fn add_note(&mut self, text: impl Into<String>) {
        let text = text.into();
        self.note = Some(match self.note.take() {
            Some(old) if !old.is_empty() => format!("{old}; {text}"),
            _ => text,
        });
    }
}

fn report(
    sol: &SdpSolution,
    d: &Prepared,
    formulation: Formulation,
    objective: &'static str,
    margin: f64,
) -> SolveReport {
    SolveReport {
        status: sol.status,
        iterations: sol.iterations,
        solve_seconds: sol.solve_seconds,
        total_seconds: sol.total_seconds,
        size: sol.size.clone(),
        formulation,
        scaling: d.congruence.report.clone(),
        objective,
        margin,
        components: 1,
        note: sol.note.clone(),
    }
}

fn finish_design(
    model: &LinearModel,
    d: &Prepared,
    p: &Point,
    solve: SolveReport,
    options: &ReliableOptions,
    extra_blocks: Vec<LmiBlockCheck>,
) -> Result<ReliableDesign, LmiError> {
    let c = &d.congruence;
    // K = -F Y⁻¹ = -F_s Y_s⁻¹ T⁻¹.
    let ks = -(&p.fs * inverse(p.ys.as_ref()));
    let k = &ks * &c.t_inv;
    let y = &c.t * &p.ys * c.t.transpose();
    let f = &p.fs * c.t.transpose();
    let mut blocks = theorem5_checks(d, p)?;
    blocks.extend(extra_blocks);
    let (lmi_min_margin, lmi_holds) = summarize(&blocks);
    let samples = all_samples(model, options)?;
    let spectrum = closed_loop_spectrum(
        model,
        k.as_ref(),
        &d.faults,
        options.fault_grid_points,
        &samples,
    )?;
    let worst: Vec<(usize, f64)> = d.faults.iter().map(|f| (f.input, f.eps_max)).collect();
    let acl = &model.a + faulty_input_matrix(model.b.as_ref(), &worst) * &k;
    let closed_loop_poles = eigenvalues(acl.as_ref(), "closed loop")?;
    let proved = if lmi_holds {
        format!(
            "the LMIs of Theorem 5 hold at the returned point with margin {lmi_min_margin:.3e} ({} blocks rebuilt from the data in the scaled coordinates, every eigenvalue beyond its roundoff allowance; the congruence keeps the sign), so K stabilizes A(Δ) + B(Δ)(I - E_ε)K for every admissible Δ (‖Δ‖ ≤ 1, structure (2.7)) and every ε in the fault box",
            blocks.len()
        )
    } else {
        let worst = blocks
            .iter()
            .filter(|b| !b.holds)
            .map(|b| {
                format!(
                    "{} (margin {:.3e}, allowance {:.1e})",
                    b.name, b.margin, b.tolerance
                )
            })
            .collect::<Vec<_>>()
            .join("; ");
        format!("nothing: these LMI blocks do not hold at the returned point: {worst}")
    };
    let sampled = format!(
        "closed-loop spectrum on {} cases ({} fault grid points per actuator x {} Δ cases: Δ = 0 and {} Δ samples): max real part {:.4e}",
        spectrum.cases,
        spectrum.fault_grid_points,
        spectrum.model_cases,
        spectrum.model_cases_from_sampler,
        spectrum.max_real_part
    );
    let passed = lmi_holds && spectrum.stable;
    Ok(ReliableDesign {
        faults: d.faults.clone(),
        fault_vertices: d.vertices.clone(),
        k,
        y,
        f,
        s1: p.s1.iter().zip(&d.d1).map(|(s, d)| s * d * d).collect(),
        s2: p.s2.iter().zip(&d.d2).map(|(s, d)| s * d * d).collect(),
        closed_loop_poles,
        solve,
        verification: DesignVerification {
            lmi_blocks: blocks,
            lmi_min_margin,
            lmi_holds,
            spectrum,
            proved,
            sampled,
            passed,
        },
    })
}

/// The sampler's Δs followed by the caller's.
fn all_samples(
    model: &LinearModel,
    options: &ReliableOptions,
) -> Result<Vec<DeltaSample>, LmiError> {
    let mut samples = delta_samples(model, &options.delta_sampling)?;
    samples.extend(options.delta_samples.iter().cloned());
    Ok(samples)
}

/// Solves the max-margin or fixed-margin problem of Theorem 5 in scaled coordinates.
fn solve_theorem5(
    d: &Prepared,
    options: &ReliableOptions,
    design: &'static str,
) -> Result<(Point, SolveReport), LmiError> {
    let mut p = SdpProblem::new();
    let (margin, t) = match options.objective {
        MarginObjective::MaxMargin | MarginObjective::MaxStateMargin => {
            let t = p.scalar();
            (LinExpr::var(t), Some(t))
        }
        MarginObjective::FixedMargin(m) => {
            if !(m.is_finite() && m >= 0.0) {
                return Err(LmiError::BadMargin { margin: m });
            }
            (LinExpr::constant(m), None)
        }
    };
    let state_only = options.objective == MarginObjective::MaxStateMargin;
    let vars = add_theorem5(&mut p, d, options.formulation, &margin, state_only)?;
    if let Some(t) = t {
        p.maximize(LinExpr::var(t))?;
    }
    let sol = p.solve_resilient(&options.solver)?;
    if sol.status != SdpStatus::Solved {
        return Err(solver_failure(design, &sol, options.formulation));
    }
    let (objective, margin_value) = match (t, state_only) {
        (Some(t), false) => ("max-margin", sol.scalar(t)),
        (Some(t), true) => ("max-state-margin", sol.scalar(t)),
        (None, _) => ("fixed-margin", margin.constant),
    };
    if t.is_some() && margin_value <= 0.0 {
        return Err(LmiError::NoStrictMargin {
            design,
            margin: margin_value,
        });
    }
    let point = extract(&sol, &vars);
    Ok((
        point,
        report(&sol, d, options.formulation, objective, margin_value),
    ))
}

/// Theorem 5: a gain `K = -F Y⁻¹` that stabilizes `A(Δ) + B(Δ)(I - Σ e_i e_i' ε_i) K` for every
/// admissible `Δ` and every `ε_i ∈ [0, ε_i,max]` of the given actuators (one actuator, or
/// several failing together: one LMI per corner of the fault box).
///
/// `model.uncertainty` supplies `E1, F1, E2, F2` (absent factors mean no uncertainty there).
pub fn reliable_design(
    model: &LinearModel,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
    faults: &[ActuatorFault],
    options: &ReliableOptions,
) -> Result<ReliableDesign, LmiError> {
    let d = prepare(model, q, r, faults, options)?;
    if options.formulation == Formulation::Decoupled {
        let mut part = |sub: &LinearModel,
                        qs: MatRef<'_, f64>,
                        rs: MatRef<'_, f64>,
                        f: &[ActuatorFault],
                        o: &ReliableOptions,
                        _: &[usize]| component_solve(sub, qs, rs, f, o);
        match crate::decouple::solve_decoupled(model, q, r, faults, options, &mut part)? {
            crate::decouple::Outcome::Solved {
                scaling,
                point,
                solve,
                ..
            } => {
                let mut o = options.clone();
                o.scaling = StateScaling::Given(scaling);
                let full = prepare(model, q, r, faults, &o)?;
                let design = finish_design(model, &full, &point, *solve, options, Vec::new())?;
                if design.verification.lmi_holds {
                    return Ok(design);
                }
                let mut o = options.clone();
                o.formulation = Formulation::Condensed;
                let (point, mut solve) = solve_theorem5(&d, &o, "Theorem 5")?;
                solve.add_note(format!(
                    "the decoupled point failed the full-model LMIs (margin {:.3e}); solved the full condensed problem instead",
                    design.verification.lmi_min_margin
                ));
                return finish_design(model, &d, &point, solve, &o, Vec::new());
            }
            crate::decouple::Outcome::NotDecoupled(why) => {
                let mut o = options.clone();
                o.formulation = Formulation::Condensed;
                let (point, mut solve) = solve_theorem5(&d, &o, "Theorem 5")?;
                solve.add_note(format!(
                    "not decoupled ({why}); solved the full condensed problem"
                ));
                return finish_design(model, &d, &point, solve, &o, Vec::new());
            }
        }
    }
    let (point, solve) = solve_theorem5(&d, options, "Theorem 5")?;
    finish_design(model, &d, &point, solve, options, Vec::new())
}

/// The pieces of a Theorem 5 solve that [`crate::decouple`] needs.
pub(crate) fn component_solve(
    model: &LinearModel,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
    faults: &[ActuatorFault],
    options: &ReliableOptions,
) -> Result<ComponentSolution, LmiError> {
    let d = prepare_inner(model, q, r, faults, options)?;
    let (p, solve) = solve_theorem5(&d, options, "Theorem 5")?;
    Ok(ComponentSolution {
        t: d.congruence.t,
        ys: p.ys,
        fs: p.fs,
        s1: p.s1,
        s2: p.s2,
        lambda: 0.0,
        margin_star: solve.margin,
        solve,
    })
}

/// One component's answer in its own scaled coordinates.
pub(crate) struct ComponentSolution {
    pub t: Mat<f64>,
    pub ys: Mat<f64>,
    pub fs: Mat<f64>,
    pub s1: Vec<f64>,
    pub s2: Vec<f64>,
    pub solve: SolveReport,
    /// Theorem 6: this component's λ (original units); 0 for Theorem 5.
    pub lambda: f64,
    /// Theorem 5's best margin on this component.
    pub margin_star: f64,
}

impl Point {
    pub(crate) fn new(ys: Mat<f64>, fs: Mat<f64>, s1: Vec<f64>, s2: Vec<f64>) -> Self {
        Self { ys, fs, s1, s2 }
    }
}

/// Settings of [`guaranteed_cost_design`].
#[derive(Debug, Clone, PartialEq)]
pub struct GuaranteedCostOptions {
    /// Formulation, scaling, solver and verification settings (the objective is ignored:
    /// a max-margin solve fixes the strict margin, then λ is minimized). With
    /// [`Formulation::Decoupled`] (the default) `min λ = Σ_c min λ_c` over the components,
    /// each with its part of `x0`; the assembled point is checked on the full model.
    pub reliable: ReliableOptions,
    /// The strict LMIs (4.37)-(4.38) are imposed `⪯ -m I` with `m = margin_fraction · t*`,
    /// `t*` the best margin of Theorem 5 on the same data.
    pub margin_fraction: f64,
}

impl Default for GuaranteedCostOptions {
    fn default() -> Self {
        Self {
            reliable: ReliableOptions::default(),
            margin_fraction: 0.5,
        }
    }
}

/// Theorem 6 on prepared data: the point, the report of the bisection, λ (original
/// units) and Theorem 5's margin `t*` on the same data.
struct Theorem6Core {
    point: Point,
    solve: SolveReport,
    lambda: f64,
    margin_star: f64,
}

fn theorem6_core(
    d: &Prepared,
    x0: &[f64],
    opts: &ReliableOptions,
    fraction: f64,
) -> Result<Theorem6Core, LmiError> {
    let n = d.n;
    let (p1, margin_solve) = solve_theorem5(d, opts, "Theorem 6 (margin)")?;
    let target = fraction * margin_solve.margin;
    // x0 in scaled coordinates, and λ in units of ‖x0s‖² (= x0'X_w x0 with the worst-case
    // ARE scaling) so that it is O(1) like the margins.
    let ScaledInitialState { x0n, unit } = ScaledInitialState::new(&d.congruence, x0)?;
    let quad = |ys: &Mat<f64>| x0n_quadratic(&x0n, ys);
    // min λ subject to the LMIs with margin ≥ target is solved as a bisection on λ of
    // max-margin problems (each well posed, like Theorem 5's); minimizing λ directly with a
    // fixed tiny margin ends in Clarabel 'numerical error' on the B747 (the feasible set is
    // a sliver of width ~t*).
    let mut solves = 0usize;
    let mut iterations = 0u32;
    let mut seconds = (0.0, 0.0);
    let (point, sol, hi) = {
        let mut at = |lambda: f64| -> Result<Option<(Point, SdpSolution)>, LmiError> {
            let mut p = SdpProblem::new();
            let t = p.scalar();
            let margin = LinExpr::var(t);
            let state_only = opts.objective == MarginObjective::MaxStateMargin;
            let vars = add_theorem5(&mut p, d, opts.formulation, &margin, state_only)?;
            let x0m = Mat::from_fn(n, 1, |i, _| x0n[i]);
            let mut b = BlockMatrix::square(&[1, n]);
            b.set(0, 0, MatExpr::identity(1).scale(-lambda))?;
            b.set_sym(1, 0, MatExpr::constant(x0m.as_ref()))?;
            b.set(1, 1, vars.y.neg())?;
            p.lmi_le("(4.36)", &b.build(), &margin)?;
            p.maximize(LinExpr::var(t))?;
            let sol = p.solve_resilient(&opts.solver)?;
            solves += 1;
            iterations += sol.iterations;
            seconds.0 += sol.solve_seconds;
            seconds.1 += sol.total_seconds;
            if sol.status != SdpStatus::Solved {
                return Err(solver_failure("Theorem 6", &sol, opts.formulation));
            }
            if sol.scalar(t) >= target {
                Ok(Some((extract(&sol, &vars), sol)))
            } else {
                Ok(None)
            }
        };
        let mut hi = 2.0 * quad(&p1.ys) + 1.0;
        let mut best = None;
        for _ in 0..20 {
            if let Some(found) = at(hi)? {
                best = Some(found);
                break;
            }
            hi *= 4.0;
        }
        let Some(mut best) = best else {
            return Err(LmiError::NoStrictMargin {
                design: "Theorem 6",
                margin: 0.0,
            });
        };
        let mut lo = 0.0f64;
        // Relative accuracy 1e-3 on λ (at most 40 halvings of the bracket).
        for _ in 0..40 {
            if hi - lo <= 1e-3 * hi {
                break;
            }
            let mid = if lo > 0.0 { (lo * hi).sqrt() } else { 0.5 * hi };
            match at(mid)? {
                Some(found) => {
                    hi = mid;
                    best = found;
                }
                None => lo = mid,
            }
        }
        (best.0, best.1, hi)
    };
    let mut solve = report(&sol, d, opts.formulation, "min-lambda", target);
    solve.iterations = iterations + margin_solve.iterations;
    solve.solve_seconds = seconds.0 + margin_solve.solve_seconds;
    solve.total_seconds = seconds.1 + margin_solve.total_seconds;
    solve.add_note(format!(
        "min λ by bisection: {solves} max-margin solves (λ to 1e-3) after one for Theorem 5's t* = {:.3e}; margin kept at {fraction:.2} t*",
        margin_solve.margin
    ));
    Ok(Theorem6Core {
        point,
        solve,
        lambda: hi * unit,
        margin_star: margin_solve.margin,
    })
}

/// Theorem 6: minimize `λ` subject to (4.36) `[[-λ, x0'], [x0, -Y]] ⪯ 0` and the strict LMIs
/// (4.37)-(4.38); `λ` bounds the cost `∫ x'Qx + u'Ru dt` from `x(0) = x0` for every fault in
/// the box and every admissible Δ.
pub fn guaranteed_cost_design(
    model: &LinearModel,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
    faults: &[ActuatorFault],
    x0: &[f64],
    options: &GuaranteedCostOptions,
) -> Result<GuaranteedCostDesign, LmiError> {
    let n = model.n_states();
    if x0.len() != n {
        return Err(LmiError::InitialStateLength {
            expected: n,
            found: x0.len(),
        });
    }
    if let Some(v) = x0.iter().find(|v| !v.is_finite()) {
        return Err(LmiError::NonFiniteInitialState { value: *v });
    }
    if !(options.margin_fraction > 0.0 && options.margin_fraction < 1.0) {
        return Err(LmiError::BadMarginFraction {
            fraction: options.margin_fraction,
        });
    }
    let mut opts = options.reliable.clone();
    if !matches!(opts.objective, MarginObjective::MaxStateMargin) {
        opts.objective = MarginObjective::MaxMargin;
    }
    let fraction = options.margin_fraction;
    let full = |note: Option<String>| -> Result<(Prepared, Theorem6Core), LmiError> {
        let mut o = opts.clone();
        if o.formulation == Formulation::Decoupled {
            o.formulation = Formulation::Condensed;
        }
        let d = prepare(model, q, r, faults, &o)?;
        let mut core = theorem6_core(&d, x0, &o, fraction)?;
        if let Some(note) = note {
            core.solve.note = Some(format!(
                "{note}; {}",
                core.solve.note.clone().unwrap_or_default()
            ));
        }
        Ok((d, core))
    };
    let (d, core) = if opts.formulation == Formulation::Decoupled {
        // min Σ λ_c separates: each component's λ_c with its part of x0.
        let mut part = |sub: &LinearModel,
                        qs: MatRef<'_, f64>,
                        rs: MatRef<'_, f64>,
                        f: &[ActuatorFault],
                        o: &ReliableOptions,
                        states: &[usize]| {
            let dc = prepare_inner(sub, qs, rs, f, o)?;
            let x0c: Vec<f64> = states.iter().map(|&i| x0[i]).collect();
            let core = if x0c.iter().all(|&v| v == 0.0) {
                // Nothing to bound here: keep Theorem 5's max-margin point, λ_c = 0.
                let (p, solve) = solve_theorem5(&dc, o, "Theorem 6 (margin)")?;
                Theorem6Core {
                    margin_star: solve.margin,
                    point: p,
                    solve,
                    lambda: 0.0,
                }
            } else {
                theorem6_core(&dc, &x0c, o, fraction)?
            };
            Ok(ComponentSolution {
                t: dc.congruence.t,
                ys: core.point.ys,
                fs: core.point.fs,
                s1: core.point.s1,
                s2: core.point.s2,
                solve: core.solve,
                lambda: core.lambda,
                margin_star: core.margin_star,
            })
        };
        match crate::decouple::solve_decoupled(model, q, r, faults, &opts, &mut part)? {
            crate::decouple::Outcome::Solved {
                scaling,
                point,
                solve,
                lambda,
                margin_star,
            } => {
                let mut o = opts.clone();
                o.scaling = StateScaling::Given(scaling);
                let d = prepare(model, q, r, faults, &o)?;
                let mut solve = *solve;
                solve.objective = "min-lambda";
                let components = solve.components;
                solve.add_note(format!(
                    "λ = Σ of {} components' λ, each min λ by bisection on max-margin solves (λ to 1e-3), margin kept at {fraction:.2} of each component's Theorem 5 t*",
                    components
                ));
                let core = Theorem6Core {
                    point: *point,
                    solve,
                    lambda,
                    margin_star,
                };
                // The assembled point must hold on the full model's LMIs.
                let check = theorem5_checks(&d, &core.point)?;
                if summarize(&check).1 {
                    (d, core)
                } else {
                    full(Some(format!(
                        "the decoupled point failed the full-model LMIs (margin {:.3e})",
                        summarize(&check).0
                    )))?
                }
            }
            crate::decouple::Outcome::NotDecoupled(why) => {
                full(Some(format!("not decoupled ({why})")))?
            }
        }
    } else {
        full(None)?
    };
    let Theorem6Core {
        point,
        solve,
        lambda: lam,
        margin_star,
    } = core;
    let margin_solve = SolveReport {
        objective: "max-margin",
        margin: margin_star,
        note: None,
        ..solve.clone()
    };
    // (4.36) at the returned point in the full model's scaled coordinates.
    let ScaledInitialState { x0n, unit } = ScaledInitialState::new(&d.congruence, x0)?;
    let quad = |ys: &Mat<f64>| x0n_quadratic(&x0n, ys);
    let block436 = {
        let mut m = Mat::<f64>::zeros(n + 1, n + 1);
        m[(0, 0)] = -lam / unit;
        for i in 0..n {
            m[(0, i + 1)] = x0n[i];
            m[(i + 1, 0)] = x0n[i];
        }
        m.as_mut().submatrix_mut(1, 1, n, n).copy_from(-&point.ys);
        LmiBlockCheck::of("(4.36)", m.as_ref(), true, false)?
    };
    let design = finish_design(model, &d, &point, solve, &opts, vec![block436])?;
    // x0'Y⁻¹x0 recomputed (in the original units), and the true costs over the grid and
    // samples.
    let x0_y_inv_x0 = quad(&point.ys) * unit;
    let w = q + design.k.transpose() * r * &design.k;
    let w = ftc_core::matrix::symmetrize(w.as_ref());
    let mut max_true_cost = f64::NEG_INFINITY;
    let mut worst_cost_eps = vec![];
    let mut all_stable = true;
    let samples = all_samples(model, &opts)?;
    for sample in std::iter::once(None).chain(samples.iter().map(Some)) {
        let (a, bm) = perturbed(model, sample);
        for eps in fault_grid(&d.faults, opts.fault_grid_points) {
            let bf = faulty_input_matrix(bm.as_ref(), &losses(&d.faults, &eps));
            let acl = &a + &bf * &design.k;
            match riccati::solve_lyapunov(acl.as_ref(), w.as_ref()) {
                Ok(pm) => {
                    let cost: f64 = (0..n)
                        .map(|i| (0..n).map(|j| x0[i] * pm[(i, j)] * x0[j]).sum::<f64>())
                        .sum();
                    if cost > max_true_cost {
                        max_true_cost = cost;
                        worst_cost_eps = eps.clone();
                    }
                }
                Err(_) => all_stable = false,
            }
        }
    }
    let cost_ok = all_stable
        && max_true_cost <= lam * (1.0 + 1e-9)
        && x0_y_inv_x0 <= lam * (1.0 + 1e-7) + 1e-12;
    let mut design = design;
    design.verification.passed &= cost_ok;
    design.verification.sampled.push_str(&format!(
        "; true cost x0'P x0 on the same cases at most {max_true_cost:.6e} against the bound λ = {lam:.6e}"
    ));
    Ok(GuaranteedCostDesign {
        design,
        x0: x0.to_vec(),
        lambda: lam,
        x0_y_inv_x0,
        max_true_cost,
        worst_cost_eps,
        cost_ok,
        margin_solve,
    })
}

/// `x0` in the scaled coordinates of a congruence, as a unit vector `x0n` and its squared
/// length `unit` (= `x0' X_w x0` for the worst-case ARE scaling): Theorem 6's λ is carried in
/// units of `unit` so that it is O(1) like the margins.
struct ScaledInitialState {
    x0n: Vec<f64>,
    unit: f64,
}

impl ScaledInitialState {
    fn new(congruence: &Congruence, x0: &[f64]) -> Result<Self, LmiError> {
        let n = x0.len();
        let x0s: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| congruence.t_inv[(i, j)] * x0[j]).sum())
            .collect();
        let unit = x0s.iter().map(|v| v * v).sum::<f64>();
        if unit == 0.0 {
            return Err(LmiError::ZeroInitialState);
        }
        let x0n = x0s.iter().map(|v| v / unit.sqrt()).collect();
        Ok(Self { x0n, unit })
    }
}

/// `x0n' Ys⁻¹ x0n`.
fn x0n_quadratic(x0n: &[f64], ys: &Mat<f64>) -> f64 {
    let n = x0n.len();
    let yinv = inverse(ys.as_ref());
    (0..n)
        .map(|i| (0..n).map(|j| x0n[i] * yinv[(i, j)] * x0n[j]).sum::<f64>())
        .sum()
}
