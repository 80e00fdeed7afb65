//! The polytopic Lyapunov inequality of thesis Example 3, (2.16): find `P = P'` with
//! `A_i'P + PA_i ≺ b·I` at every vertex `A_i` (the thesis has `b = 1`). It is the vertex
//! argument Corollary 1 builds on, with no controller: one LMI per vertex.
//!
//! Solved in the well-posed max-margin form (every vertex LMI `⪯ -tI` and `P ⪰ tI`,
//! maximize `t ≤ 1`), then checked outside the solver by dense eigenvalues of every block.
//! [`check_lyapunov_inequality`] evaluates the same blocks at any given `P` (e.g. the
//! solution a paper prints).

use crate::reliable::{Formulation, SolveReport};
use crate::scaling::ScalingReport;
use crate::sdp::{LinExpr, MatExpr, SdpProblem, SdpStatus, SolverOptions};
use crate::verify::{summarize, LmiBlockCheck};
use crate::LmiError;
use faer::Mat;
use ftc_core::matrix::{expect_finite, expect_shape, expect_symmetric};

/// The dense check of `A_i'P + PA_i - b·I ≺ 0` at every vertex and of `P ≻ 0`.
#[derive(Debug, Clone)]
pub struct LyapunovInequalityCheck {
    /// One block per vertex, then `P`.
    pub blocks: Vec<LmiBlockCheck>,
    /// The smallest margin over the blocks.
    pub min_margin: f64,
    /// Every block holds strictly (margin beyond roundoff).
    pub holds: bool,
}

/// A solved Example 3 problem.
#[derive(Debug, Clone)]
pub struct LyapunovInequality {
    /// The common Lyapunov matrix `P` (`n x n`, symmetric) of (2.16).
    pub p: Mat<f64>,
    /// Clarabel's status, iterations and time.
    pub solve: SolveReport,
    /// The inequality rebuilt at `P` with dense arithmetic on every vertex.
    pub verification: LyapunovInequalityCheck,
}

fn check_vertices(vertices: &[Mat<f64>], bound: f64) -> Result<usize, LmiError> {
    let Some(first) = vertices.first() else {
        return Err(LmiError::Uncertainty(
            "the polytope has no vertices; give at least one A_i".into(),
        ));
    };
    let n = first.nrows();
    for (i, a) in vertices.iter().enumerate() {
        let name = format!("A_{}", i + 1);
        expect_shape(&name, a.as_ref(), n, n, "every vertex has the size of A_1")?;
        expect_finite(&name, a.as_ref())?;
    }
    if !bound.is_finite() {
        return Err(LmiError::Uncertainty(format!(
            "the bound b of A'P + PA < b I must be finite, got {bound}"
        )));
    }
    Ok(n)
}

/// Checks `A_i'P + PA_i - b·I ≺ 0` for every vertex and `P ≻ 0` with dense eigenvalues.
pub fn check_lyapunov_inequality(
    vertices: &[Mat<f64>],
    bound: f64,
    p: &Mat<f64>,
) -> Result<LyapunovInequalityCheck, LmiError> {
    let n = check_vertices(vertices, bound)?;
    expect_shape("P", p.as_ref(), n, n, "P has the size of the vertices")?;
    expect_finite("P", p.as_ref())?;
    expect_symmetric("P", p.as_ref(), 1e-12)?;
    let mut blocks = Vec::with_capacity(vertices.len() + 1);
    let shift = Mat::<f64>::identity(n, n) * faer::Scale(bound);
    for (i, a) in vertices.iter().enumerate() {
        let m = a.transpose() * p + p * a - &shift;
        blocks.push(LmiBlockCheck::of(
            format!("(2.16) at vertex A_{}", i + 1),
            m.as_ref(),
            true,
            true,
        )?);
    }
    blocks.push(LmiBlockCheck::of("P", p.as_ref(), false, true)?);
    let (min_margin, holds) = summarize(&blocks);
    Ok(LyapunovInequalityCheck {
        blocks,
        min_margin,
        holds,
    })
}

/// Solves `A_i'P + PA_i ≺ b·I` (every vertex), `P ≻ 0` for the largest common margin and
/// checks the answer outside the solver. A status other than solved, or a margin that does
/// not survive the dense check, is an error.
pub fn lyapunov_inequality(
    vertices: &[Mat<f64>],
    bound: f64,
    options: &SolverOptions,
) -> Result<LyapunovInequality, LmiError> {
    let n = check_vertices(vertices, bound)?;
    let started = std::time::Instant::now();
    let mut problem = SdpProblem::new();
    let p = problem.symmetric(n);
    let t = problem.scalar();
    let margin = LinExpr::var(t);
    let shift = MatExpr::identity(n).scale(bound);
    for a in vertices {
        let lhs = MatExpr::left_mul(a.transpose(), &p)?
            .plus_transpose()?
            .sub(&shift)?;
        problem.lmi_le("(2.16)", &lhs, &margin)?;
    }
    problem.lmi_ge("P", &p, &margin)?;
    // When the vertices share a Lyapunov function, scaling P up raises the margin without
    // bound; capping it at 1 keeps the problem bounded and changes nothing otherwise.
    problem.nonneg(LinExpr::constant(1.0).sub(&margin))?;
    problem.maximize(margin)?;
    let sol = problem.solve_resilient(options)?;
    if sol.status != SdpStatus::Solved {
        return Err(LmiError::SolverFailed {
            design: "Example 3 (2.16)",
            status: sol.status,
            iterations: sol.iterations,
            hint: "the vertices may have no common P; check the data".into(),
        });
    }
    let t_star = sol.scalar(t);
    if t_star <= 0.0 {
        return Err(LmiError::NoStrictMargin {
            design: "Example 3 (2.16)",
            margin: t_star,
        });
    }
    let p_value = sol.value(&p);
    let p_sym = Mat::from_fn(n, n, |i, j| 0.5 * (p_value[(i, j)] + p_value[(j, i)]));
    let verification = check_lyapunov_inequality(vertices, bound, &p_sym)?;
    Ok(LyapunovInequality {
        p: p_sym,
        solve: SolveReport {
            status: sol.status,
            iterations: sol.iterations,
            solve_seconds: sol.solve_seconds,
            total_seconds: started.elapsed().as_secs_f64(),
            size: sol.size.clone(),
            formulation: Formulation::AsWritten,
            scaling: ScalingReport {
                kind: "none",
                condition: 1.0,
            },
            objective: "max-margin",
            margin: t_star,
            components: 1,
            note: sol.note.clone(),
        },
        verification,
    })
}
