//! # lmi-synthesis
//!
//! LMI designs for model uncertainty plus actuator faults (thesis Chapter 4), over Clarabel's
//! PSD cones, each answer verified outside the solver. Clarabel's SDP support needs BLAS and
//! LAPACK: `build.rs` links the system OpenBLAS (Debian: `libopenblas-dev`) instead of
//! `clarabel/sdp-openblas`, which would download and build it; `tests/sdp_link.rs` proves the
//! link with a 2x2 SDP.
//!
//! ## Brief overview
//! - [`sdp`]: the modelling layer. An [`SdpProblem`] hands out scalar, symmetric, full and
//!   diagonal matrix variables as [`MatExpr`]s (matrices of affine [`LinExpr`]s); constant
//!   products, sums, transposes and [`BlockMatrix`] assemble LMIs; `lmi_le` / `lmi_ge` add
//!   `M ⪯ -m I` / `M ⪰ m I` with an explicit margin `m` (a constant or a variable);
//!   `solve` maps them to `PSDTriangleConeT` (upper triangle, column order, off-diagonals
//!   times √2), splitting each LMI into the connected components of its sparsity so that
//!   diagonal parts cost scalar rows. The answer is an [`SdpSolution`] with Clarabel's
//!   status, iterations and times.
//! - [`lyapunov_inequality`]: Example 3, `A_i'P + PA_i ≺ b·I` on the vertices of a polytope
//!   ((2.16)), with [`check_lyapunov_inequality`] for a printed `P`.
//! - [`polytopic_design`]: Corollary 1, LMI (4.20), for a polytope of `A` matrices and the
//!   worst-case input matrix `B_min` of a fault set.
//! - [`reliable_design`]: Theorem 5, LMIs (4.23)-(4.24), for the norm-bounded model of a
//!   [`LinearModel`](ftc_core::LinearModel) and one actuator or a set failing together (one
//!   LMI per corner of the fault box).
//! - [`guaranteed_cost_design`]: Theorem 6, `min λ` subject to (4.36)-(4.38) for a given
//!   `x(0)`.
//! - Every design returns the solver's status, iterations and time ([`SolveReport`]), the
//!   gain and the certificate variables, and a [`DesignVerification`]: the eigenvalues of
//!   every LMI block rebuilt with dense arithmetic from the returned variables (what is
//!   *proved*), and the closed-loop spectrum over a fault grid and Δ samples (what is only
//!   *sampled*): [`delta_samples`] draws box vertices and uniform Δs with the
//!   `lft-uncertainty` sampler ([`DeltaSampling`], seeded), and callers may add their own
//!   [`DeltaSample`]s.
//!   A solve that does not end `Solved` is an [`LmiError::SolverFailed`] with Clarabel's status
//!   and what to change, never a gain.
//! - [`analyze`]: the robust stability margin of `A + E Δ F` (real parametric Δ, actuator
//!   loss boxes): a lower bound certified by an LMI rechecked in f64, the upper bound of a
//!   destabilizing Δ verified by eigenvalues, the complex-block bound ([`robust_margin`]).
//!   [`analysis`] reads what to analyze: the file of `ftc analyze` and a scenario's
//!   `[[analyses]]` ([`analysis::AnalysisSpec`]).
//!
//! - [`designs`]: one front end for every controller design of a scenario's `[[designs]]`
//!   and of `ftc design` (nominal LQR and Theorems 2/3 through `riccati`, Corollary 1 and
//!   Theorems 5/6 here): a [`designs::DesignRequest`] with actuators by name gives a
//!   [`designs::DesignReport`] that names every signal and serializes to the documented JSON.
//! - [`study`]: a scenario's `[uncertainty]` and `[[designs]]`, checked against the model
//!   before anything is computed, then designed entry by entry ([`study::DesignStudy`]).
//!
//! ## Examples
//! - `cargo run -p lmi-synthesis --example theorem5_rudder`: a Theorem 5 gain for the
//!   Appendix B model and an 80 % rudder loss, checked outside the crate on 201 models
//!   (Δ = 0 and seeded draws of Δ) at 21 fault levels, and its certificate bound recomputed
//!   (run by `cargo test`).
//!
//! ## Well-posed forms
//! A strict LMI solved as a feasibility problem with a tiny margin is ill posed on the B747
//! data. The designs therefore default to: the state congruence `T = X_w^{-1/2}`
//! ([`StateScaling::WorstCaseAre`]) and the objective "maximize `t` with every LMI `⪯ -tI`,
//! `Y ⪰ tI`, `S ⪰ tI`" ([`MarginObjective::MaxMargin`]). Theorem 5/6 LMIs are handed to
//! Clarabel in a smaller form: [`Formulation::Condensed`] merges parallel rows of the
//! diagonal Schur blocks (the same feasible set, 28 x 28 instead of 62 x 62 on the B747), and
//! [`Formulation::Decoupled`] (the default) solves each connected component of the model's
//! coupling graph on its own (lateral and longitudinal on the B747, 12 x 12) and checks the
//! assembled point against the full model's LMIs, falling back to the full condensed problem
//! if that check fails. The report says which form was used; the verification always
//! rebuilds the LMIs as printed. Details and measurements: `docs/lmi.md`.
//!
//! ## Theorem versus the thesis's listing
//! The Matlab listing of Appendix B scales the faulty column by the *remaining*
//! effectiveness (`Bft(:,Acc) = B(:,Acc)*fp`) and uses `(Bft - B)F` in its fault LMI. This
//! crate implements Theorem 5 as printed: `Γ` contains `B0(e_i e_i' ε_i,max - I)F` and
//! `F_2f = F2(e_i e_i' ε_i,max - I)F`, with `ε` the *loss* (thesis (3.2)). With the listing's
//! term the fault LMI keeps almost no control and, since `A0` has two zero eigenvalues, its
//! best strict margin is exactly 0. See `docs/lmi.md`.
//!
//! ## Example: thesis Example 3, `A_i'P + PA_i ≺ I` on the three vertices of Example 2
//! ```
//! use faer::mat;
//! use lmi_synthesis::{LinExpr, SdpProblem, SdpStatus, SolverOptions};
//! let vertices = [
//!     mat![[1.0, 2.0], [0.1, -0.2]],
//!     mat![[-0.1, 2.0], [0.9, 3.0]],
//!     mat![[1.1, 2.0], [0.5, 2.0]],
//! ];
//! let mut problem = SdpProblem::new();
//! let p = problem.symmetric(2);
//! let t = problem.scalar();
//! let margin = LinExpr::var(t);
//! for a in &vertices {
//!     // A'P + PA - I ⪯ -t I
//!     let lhs = lmi_synthesis::MatExpr::left_mul(a.transpose(), &p)
//!         .unwrap()
//!         .plus_transpose()
//!         .unwrap()
//!         .sub(&lmi_synthesis::MatExpr::identity(2))
//!         .unwrap();
//!     problem.lmi_le("(2.16)", &lhs, &margin).unwrap();
//! }
//! problem.lmi_ge("P", &p, &margin).unwrap(); // P ⪰ t I keeps P away from 0
//! problem.maximize(margin.clone()).unwrap();
//! let solution = problem.solve(&SolverOptions::default()).unwrap();
//! assert_eq!(solution.status, SdpStatus::Solved);
//! assert!(solution.scalar(t) > 0.0);
//! ```

#![warn(missing_docs)]

pub mod analysis;
mod decouple;
pub mod designs;
mod linalg;
pub mod lyapunov;
pub mod margin_report;
pub mod polytopic;
pub mod reliable;
pub mod robust_margin;
pub mod scaling;
pub mod sdp;
pub mod study;
pub mod verify;

pub use clarabel;
pub use lyapunov::{
    check_lyapunov_inequality, lyapunov_inequality, LyapunovInequality, LyapunovInequalityCheck,
};
pub use margin_report::{MarginReport, MarginSummary};
pub use polytopic::{polytopic_design, PolytopicDesign, PolytopicOptions};
pub use reliable::{
    guaranteed_cost_design, reliable_design, DesignVerification, Formulation, GuaranteedCostDesign,
    GuaranteedCostOptions, MarginObjective, ReliableDesign, ReliableOptions, SolveReport,
};
pub use robust_margin::{
    analyze, gain_margin, AnalyzeOptions, Certificate, CertificateChoice, CertificateKind,
    LmiCertificate, MarginBounds, RobustAnalysis,
};
pub use scaling::{ScalingReport, StateScaling};
pub use sdp::{
    BlockMatrix, ChordalOptions, LinExpr, MatExpr, MergeMethod, ProblemSize, Scalar, SdpProblem,
    SdpSolution, SdpStatus, SolverOptions,
};
pub use verify::{
    certificate_bound, delta_samples, CertificateBound, DeltaSample, DeltaSampling, LmiBlockCheck,
    SpectrumCheck,
};

use ftc_core::{FaultError, MatrixError};
use thiserror::Error;

/// Everything that can go wrong, with the numbers that explain it.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum LmiError {
    /// Shapes, NaN/inf or symmetry of an input matrix.
    #[error(transparent)]
    Matrix(#[from] MatrixError),
    /// A fault set that cannot be used (index, range, duplicates).
    #[error(transparent)]
    Fault(#[from] FaultError),
    /// Two expressions of incompatible shapes were combined.
    #[error("cannot {op} a {}x{} and a {}x{} expression", left.0, left.1, right.0, right.1)]
    ExpressionShape {
        /// The operation (`add`, `multiply`, ...).
        op: &'static str,
        /// `(rows, cols)` of the left operand.
        left: (usize, usize),
        /// `(rows, cols)` of the right operand.
        right: (usize, usize),
    },
    /// A block position outside a [`BlockMatrix`]'s grid.
    #[error("block ({}, {}) is outside the {}x{} block grid", block.0, block.1, grid.0, grid.1)]
    BlockIndex {
        /// `(block row, block column)` asked for, 0-based.
        block: (usize, usize),
        /// `(block rows, block columns)` of the grid.
        grid: (usize, usize),
    },
    /// An expression does not fit the block it is put in.
    #[error("block ({}, {}) must be {}x{} but the expression is {}x{}", block.0, block.1, expected.0, expected.1, found.0, found.1)]
    BlockShape {
        /// `(block row, block column)`, 0-based.
        block: (usize, usize),
        /// `(rows, cols)` the grid fixes for that block.
        expected: (usize, usize),
        /// `(rows, cols)` of the expression.
        found: (usize, usize),
    },
    /// An LMI whose matrix is empty or not square.
    #[error("LMI `{constraint}` is {rows}x{cols}; an LMI needs a non-empty square matrix")]
    NotSquare {
        /// The name the LMI was added under.
        constraint: String,
        /// Rows of its matrix.
        rows: usize,
        /// Columns of its matrix.
        cols: usize,
    },
    /// An LMI whose affine matrix is not symmetric in some coefficient.
    #[error("LMI `{constraint}` is not symmetric: entries ({row},{col}) and ({col},{row}) differ by {difference:e}")]
    NotSymmetric {
        /// The name the LMI was added under.
        constraint: String,
        /// 1-based row of the entry.
        row: usize,
        /// 1-based column of the entry.
        col: usize,
        /// Largest difference between the coefficients of `(row, col)` and `(col, row)`.
        difference: f64,
    },
    /// An expression refers to a variable of another (larger) problem.
    #[error("expression uses variable {index} but the problem has only {variables}")]
    UnknownVariable {
        /// 0-based index of the scalar variable.
        index: usize,
        /// Scalar variables of this problem.
        variables: usize,
    },
    /// A second-order cone with fewer than 2 entries.
    #[error("a second-order cone needs at least 2 entries, got {found}")]
    ConeTooSmall {
        /// Entries given.
        found: usize,
    },
    /// Clarabel refused to set the problem up; its message.
    #[error("Clarabel refused the problem: {0}")]
    SolverSetup(String),
    /// `R` is not symmetric positive definite.
    #[error(
        "R must be symmetric positive definite, but its smallest eigenvalue is {min_eigenvalue:e}"
    )]
    RNotPositiveDefinite {
        /// Smallest eigenvalue of the symmetric part of `R`.
        min_eigenvalue: f64,
    },
    /// `Q` is not symmetric positive semidefinite.
    #[error("Q must be symmetric positive semidefinite, but its smallest eigenvalue is {min_eigenvalue:e}")]
    QNotPositiveSemidefinite {
        /// Smallest eigenvalue of the symmetric part of `Q`.
        min_eigenvalue: f64,
    },
    /// A design built on Theorems 2-4 needs a diagonal `R` (Assumption 4.2).
    #[error("{theorem} needs a diagonal R (Assumption 4.2), but R({row},{col}) = {value:e}")]
    RNotDiagonal {
        /// The design that needs it.
        theorem: &'static str,
        /// 1-based row of the off-diagonal entry.
        row: usize,
        /// 1-based column of the off-diagonal entry.
        col: usize,
        /// The entry.
        value: f64,
    },
    /// Only one of the uncertainty factors `E_i`, `F_i` was given.
    #[error("uncertainty factors {factors} come as a pair; one of them is missing")]
    UnpairedFactor {
        /// The pair, e.g. `E1/F1`.
        factors: String,
    },
    /// A polytopic design with an empty vertex list.
    #[error("the polytope has no vertices; give at least one A matrix")]
    NoVertices,
    /// The fault box of a set of actuators failing together has too many corners.
    #[error("{actuators} actuators failing together give 2^{actuators} fault-box vertices (one LMI each), more than the limit of {max}")]
    TooManyFaultVertices {
        /// Actuators in the fault set.
        actuators: usize,
        /// The limit on `2^actuators` ([`ReliableOptions`]).
        max: usize,
    },
    /// A user-given [`DeltaSample`] does not have the shape of the model's `Δ1` or `Δ2`.
    #[error(
        "Δ sample {index}: Δ{which} is {rows}x{cols} but the model needs {expected}x{expected}"
    )]
    SampleShape {
        /// 0-based position of the sample.
        index: usize,
        /// `1` for `Δ1`, `2` for `Δ2`.
        which: usize,
        /// Rows of the sample's matrix.
        rows: usize,
        /// Columns of the sample's matrix.
        cols: usize,
        /// The order it must have (columns of `E1` or `E2`).
        expected: usize,
    },
    /// `x0` does not have one entry per state.
    #[error("x0 has {found} entries but the model has {expected} states")]
    InitialStateLength {
        /// States of the model.
        expected: usize,
        /// Entries of `x0`.
        found: usize,
    },
    /// Theorem 6 with `x0 = 0`: every gain has cost 0.
    #[error("x0 is zero: the guaranteed cost is 0 for every gain; give a nonzero initial state")]
    ZeroInitialState,
    /// `x0` has a NaN or infinite entry.
    #[error("x0 has a non-finite entry {value}")]
    NonFiniteInitialState {
        /// The first such entry.
        value: f64,
    },
    /// A fixed LMI margin that is negative or not finite.
    #[error("the fixed margin must be finite and >= 0, got {margin}")]
    BadMargin {
        /// The margin given.
        margin: f64,
    },
    /// A margin fraction outside `(0, 1)`.
    #[error("the margin fraction must lie in (0, 1), got {fraction}")]
    BadMarginFraction {
        /// The fraction given.
        fraction: f64,
    },
    /// The state congruence `T` could not be built (or a given `T` is singular); the cause.
    #[error("state scaling T = X_w^(-1/2) failed: {0}; use no scaling or give T")]
    Scaling(String),
    /// Clarabel did not end with `Solved`: no gain is returned.
    #[error(
        "{design}: Clarabel stopped with status `{status}` after {iterations} iterations; {hint}"
    )]
    SolverFailed {
        /// The design (e.g. `Theorem 5`).
        design: &'static str,
        /// Clarabel's final status.
        status: SdpStatus,
        /// Interior-point iterations run.
        iterations: u32,
        /// What to change in the data or options.
        hint: String,
    },
    /// The largest margin `t*` of "every LMI `⪯ -tI`" is not positive: the strict LMIs are
    /// infeasible.
    #[error("{design}: the best margin is t* = {margin:e} <= 0, so the strict LMIs have no solution for this data; lower eps_max or the uncertainty (E1, E2), or change Q and R")]
    NoStrictMargin {
        /// The design.
        design: &'static str,
        /// The optimal `t*`.
        margin: f64,
    },
    /// The closed-loop spectrum check would test too many cases.
    #[error("the spectrum check would test {cases} cases (fault grid x Δ cases), more than the limit of {max}; lower fault_grid_points or the Δ samples")]
    SweepTooLarge {
        /// Fault grid points times Δ cases.
        cases: u128,
        /// The limit.
        max: usize,
    },
    /// The uncertainty data or an analysis option cannot be used; what is wrong, in words.
    #[error("uncertainty model: {0}")]
    Uncertainty(String),
    /// An eigenvalue decomposition did not converge; the matrix it was for.
    #[error("eigenvalue computation failed: {0}")]
    Eigen(String),
    /// The parameter-dependent certificate was asked for more than 16 parameters.
    #[error("the parameter-dependent certificate has 2^{parameters} vertex LMIs; it is limited to {max_parameters} parameters (use the quadratic certificate)")]
    TooManyParameterVertices {
        /// The `max_vertex_parameters` option given.
        parameters: usize,
        /// The largest allowed (16).
        max_parameters: usize,
    },
    /// The robust-stability problem itself was refused by `lft-uncertainty`.
    #[error("robust stability analysis: {0}")]
    Robust(#[from] lft_uncertainty::RobustError),
}
