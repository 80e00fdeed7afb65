//! Corollary 1 (LMI (4.20)): one gain for a polytope of `A` matrices and the worst-case
//! actuator faults, via `Y = X_min⁻¹`.

use crate::linalg::{eigenvalues, inverse, max_real_part, sym_sqrt};
use crate::reliable::{DesignVerification, Formulation, MarginObjective, SolveReport};
use crate::scaling::{Congruence, StateScaling};
use crate::sdp::{BlockMatrix, LinExpr, MatExpr, SdpProblem, SdpStatus, SolverOptions};
use crate::verify::{fault_grid, losses, summarize, LmiBlockCheck, SpectrumCheck};
use crate::LmiError;
use faer::{c64, Mat, MatRef};
use ftc_core::fault::{faulty_input_matrix, validate_fault_set, worst_case_input_matrix};
use ftc_core::matrix::{expect_finite, expect_shape, expect_symmetric};
use ftc_core::ActuatorFault;

/// Settings of [`polytopic_design`].
#[derive(Debug, Clone, PartialEq)]
pub struct PolytopicOptions {
    /// `WorstCaseAre` uses the ARE of the mean vertex with `B_min`.
    pub scaling: StateScaling,
    /// What the solver optimizes (default: the largest common margin `t`).
    pub objective: MarginObjective,
    /// Gap and feasibility tolerances default to 1e-7: on the B747 Clarabel stalls with a
    /// dual residual near 8e-9 ('almost solved') at 1e-8, at a point that the verification
    /// accepts with margin 1.4e-2; the verification, not the tolerance, is the proof.
    pub solver: SolverOptions,
    /// Points per faulty actuator on `[0, ε_max]` in the spectrum check (ends included).
    pub fault_grid_points: usize,
}

impl Default for PolytopicOptions {
    fn default() -> Self {
        Self {
            scaling: StateScaling::WorstCaseAre,
            objective: MarginObjective::MaxMargin,
            solver: SolverOptions {
                tol_gap_abs: 1e-7,
                tol_gap_rel: 1e-7,
                tol_feas: 1e-7,
                ..SolverOptions::default()
            },
            fault_grid_points: 11,
        }
    }
}

/// A Corollary 1 design.
#[derive(Debug, Clone, PartialEq)]
pub struct PolytopicDesign {
    /// The faulty actuators with their largest loss `ε_i,max`.
    pub faults: Vec<ActuatorFault>,
    /// `B_min = B(I - Σ e_i e_i' ε_i,max)`.
    pub b_min: Mat<f64>,
    /// `K_r = -R⁻¹ B_min' X_min`, `X_min = Y⁻¹`.
    pub k: Mat<f64>,
    /// Certificate `Y_m` (model coordinates).
    pub y: Mat<f64>,
    /// Eigenvalues of `A_1 + B_min K` (first vertex, worst fault).
    pub closed_loop_poles: Vec<c64>,
    /// Clarabel's status, iterations, times and the margin found.
    pub solve: SolveReport,
    /// The LMI (4.20) rebuilt at the returned `Y` on every vertex, and the closed-loop spectrum
    /// over the fault grid.
    pub verification: DesignVerification,
}

/// Corollary 1: maximize the margin of (4.20) over `Y`, then `K = -R⁻¹B_min'Y⁻¹`.
///
/// By Theorem 4 the gain stabilizes `A + B(I - Σ e_i e_i' ε_i)K` for every `A` in the convex
/// hull of `vertices` and every `ε_i ∈ [0, ε_i,max]`. `R` must be diagonal (Theorem 4 rests
/// on Theorem 3, whose proof needs it).
pub fn polytopic_design(
    vertices: &[Mat<f64>],
    b: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
    faults: &[ActuatorFault],
    options: &PolytopicOptions,
) -> Result<PolytopicDesign, LmiError> {
    let Some(first) = vertices.first() else {
        return Err(LmiError::NoVertices);
    };
    let n = first.nrows();
    if n == 0 {
        return Err(ftc_core::MatrixError::Empty { name: "A_1".into() }.into());
    }
    for (i, a) in vertices.iter().enumerate() {
        let name = format!("A_{}", i + 1);
        expect_shape(&name, a.as_ref(), n, n, "every vertex is n x n like A_1")?;
        expect_finite(&name, a.as_ref())?;
    }
    let m = b.ncols();
    expect_shape("B", b, n, m, "B needs one row per state")?;
    expect_finite("B", b)?;
    expect_shape("Q", q, n, n, "Q weights the states")?;
    expect_shape("R", r, m, m, "R weights the inputs")?;
    expect_finite("Q", q)?;
    expect_finite("R", r)?;
    expect_symmetric("Q", q, 1e-10)?;
    for j in 0..m {
        for i in 0..m {
            if i != j && r[(i, j)] != 0.0 {
                return Err(LmiError::RNotDiagonal {
                    theorem: "Corollary 1 (via Theorems 3 and 4)",
                    row: i + 1,
                    col: j + 1,
                    value: r[(i, j)],
                });
            }
        }
        if r[(j, j)] <= 0.0 {
            return Err(LmiError::RNotPositiveDefinite {
                min_eigenvalue: r[(j, j)],
            });
        }
    }
    let lq = crate::linalg::sym_eigenvalues(q, "Q")?;
    if lq[0] < -1e-12 * lq[n - 1].abs().max(1.0) {
        return Err(LmiError::QNotPositiveSemidefinite {
            min_eigenvalue: lq[0],
        });
    }
    validate_fault_set(faults, m)?;
    crate::verify::check_sweep_size(faults.len(), options.fault_grid_points, vertices.len())?;
    let b_min = worst_case_input_matrix(b, faults);
    let mut mean = Mat::<f64>::zeros(n, n);
    for a in vertices {
        mean += a;
    }
    mean *= faer::Scale(1.0 / vertices.len() as f64);
    let c = Congruence::build(&options.scaling, mean.as_ref(), b, q, r, faults)?;
    let r_inv = Mat::from_fn(m, m, |i, j| if i == j { 1.0 / r[(i, i)] } else { 0.0 });
    let bs = &c.t_inv * &b_min;
    let g = &bs * &r_inv * bs.transpose();
    let qh = sym_sqrt(q, "Q")? * &c.t;
    let scaled: Vec<Mat<f64>> = vertices.iter().map(|a| &c.t_inv * a * &c.t).collect();

    let mut p = SdpProblem::new();
    let (margin, t) = match options.objective {
        MarginObjective::MaxMargin | MarginObjective::MaxStateMargin => {
            let t = p.scalar();
            (LinExpr::var(t), Some(t))
        }
        MarginObjective::FixedMargin(mg) => {
            if !(mg.is_finite() && mg >= 0.0) {
                return Err(LmiError::BadMargin { margin: mg });
            }
            (LinExpr::constant(mg), None)
        }
    };
    let y = p.symmetric(n);
    let qy = MatExpr::left_mul(qh.as_ref(), &y)?;
    for (i, a) in scaled.iter().enumerate() {
        let mut blk = BlockMatrix::square(&[n, n]);
        let top = MatExpr::left_mul(a.as_ref(), &y)?
            .plus_transpose()?
            .sub(&MatExpr::constant(g.as_ref()))?;
        blk.set(0, 0, top)?;
        blk.set_sym(1, 0, qy.clone())?;
        blk.set(1, 1, MatExpr::identity(n).neg())?;
        p.lmi_le(&format!("(4.20) vertex {}", i + 1), &blk.build(), &margin)?;
    }
    p.lmi_ge("Y", &y, &margin)?;
    if let Some(t) = t {
        p.maximize(LinExpr::var(t))?;
    }
    let sol = p.solve_resilient(&options.solver)?;
    if sol.status != SdpStatus::Solved {
        let hint = match sol.status {
            SdpStatus::PrimalInfeasible | SdpStatus::AlmostPrimalInfeasible => {
                "no common Y: shrink the polytope or eps_max, or lower the fixed margin"
            }
            _ => "numerically hard: use worst-case-are scaling and the max-margin objective",
        };
        return Err(LmiError::SolverFailed {
            design: "Corollary 1",
            status: sol.status,
            iterations: sol.iterations,
            hint: hint.to_owned(),
        });
    }
    let margin_value = t.map_or(margin.constant, |t| sol.scalar(t));
    if t.is_some() && margin_value <= 0.0 {
        return Err(LmiError::NoStrictMargin {
            design: "Corollary 1",
            margin: margin_value,
        });
    }
    let ys = ftc_core::matrix::symmetrize(sol.value(&y).as_ref());

    // Verification: (4.20) rebuilt densely at every vertex, Y > 0, spectrum on vertices x grid.
    let mut blocks = Vec::new();
    for (i, a) in scaled.iter().enumerate() {
        let ay = a * &ys;
        let top = &ay + ay.transpose() - &g;
        let qys = &qh * &ys;
        let mut mm = Mat::<f64>::zeros(2 * n, 2 * n);
        mm.as_mut().submatrix_mut(0, 0, n, n).copy_from(&top);
        mm.as_mut().submatrix_mut(n, 0, n, n).copy_from(&qys);
        mm.as_mut()
            .submatrix_mut(0, n, n, n)
            .copy_from(qys.transpose());
        for k in 0..n {
            mm[(n + k, n + k)] = -1.0;
        }
        blocks.push(LmiBlockCheck::of(
            format!("(4.20) vertex {}", i + 1),
            mm.as_ref(),
            true,
            false,
        )?);
    }
    blocks.push(LmiBlockCheck::of("Y > 0", ys.as_ref(), false, true)?);
    let (lmi_min_margin, lmi_holds) = summarize(&blocks);
    // K = -R⁻¹B_min'Y⁻¹ = -R⁻¹ B_s' Y_s⁻¹ T⁻¹.
    let k = -(&r_inv * bs.transpose() * inverse(ys.as_ref()) * &c.t_inv);
    let y_model = &c.t * &ys * c.t.transpose();
    let grid = fault_grid(faults, options.fault_grid_points);
    let mut spectrum = SpectrumCheck {
        fault_grid_points: options.fault_grid_points.max(2),
        model_cases: vertices.len(),
        model_cases_from_sampler: 0,
        cases: 0,
        max_real_part: f64::NEG_INFINITY,
        worst_eps: vec![],
        worst_model_case: 0,
        stable: false,
        first_model_spectra: vec![],
    };
    for (vi, a) in vertices.iter().enumerate() {
        for eps in &grid {
            let bf = faulty_input_matrix(b, &losses(faults, eps));
            let ev = eigenvalues((a + &bf * &k).as_ref(), "closed loop")?;
            let re = max_real_part(&ev);
            spectrum.cases += 1;
            if re > spectrum.max_real_part {
                spectrum.max_real_part = re;
                spectrum.worst_eps = eps.clone();
                spectrum.worst_model_case = vi;
            }
            if vi == 0 {
                spectrum.first_model_spectra.push((eps.clone(), ev));
            }
        }
    }
    spectrum.stable = spectrum.max_real_part < 0.0;
    let closed_loop_poles = eigenvalues((first + &b_min * &k).as_ref(), "closed loop")?;
    let proved = if lmi_holds {
        format!(
            "(4.20) holds at every one of the {} vertices and Y > 0 (margin {lmi_min_margin:.3e}), so by Theorem 4 K stabilizes every A in the convex hull for every ε in the fault box",
            vertices.len()
        )
    } else {
        "nothing: (4.20) or Y > 0 fails at the returned point".to_owned()
    };
    let sampled = format!(
        "closed-loop spectrum on {} vertices x {} fault points: max real part {:.4e}",
        vertices.len(),
        grid.len(),
        spectrum.max_real_part
    );
    let passed = lmi_holds && spectrum.stable;
    Ok(PolytopicDesign {
        faults: faults.to_vec(),
        b_min,
        k,
        y: y_model,
        closed_loop_poles,
        solve: SolveReport {
            status: sol.status,
            iterations: sol.iterations,
            solve_seconds: sol.solve_seconds,
            total_seconds: sol.total_seconds,
            size: sol.size.clone(),
            formulation: Formulation::AsWritten,
            scaling: c.report.clone(),
            objective: if t.is_some() {
                "max-margin"
            } else {
                "fixed-margin"
            },
            margin: margin_value,
            components: 1,
            note: sol.note.clone(),
        },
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
