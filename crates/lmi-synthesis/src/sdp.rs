//! The modelling layer: scalar and matrix variables, affine matrix expressions, block
//! matrices, LMI / linear / second-order-cone constraints and a linear objective, mapped onto
//! Clarabel's cones.
//!
//! Clarabel solves `min q'x` subject to `s = b - A x ∈ K`. Every constraint here is written as
//! "this affine slack lies in that cone": an LMI `M(x) ⪯ -m I` becomes the slack
//! `-M(x) - m I ⪰ 0`, stored in Clarabel's `PSDTriangleConeT(d)` as the upper triangle of the
//! slack matrix, column by column, with off-diagonal entries scaled by `√2` (so that the
//! vector inner product equals the trace inner product).
//!
//! Structure is kept, not discarded: before a matrix constraint is emitted, its sparsity graph
//! is split into connected components, and each component becomes its own cone (a 1x1
//! component becomes a row of the nonnegative cone). A diagonal constraint such as
//! `S ⪰ t I` with `S` diagonal therefore costs a few scalar rows, not a PSD cone.

use crate::LmiError;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use faer::{Mat, MatRef};
use std::time::Instant;

/// One scalar decision variable (an index into the solver's `x`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Scalar(pub(crate) usize);

impl Scalar {
    /// The index of this variable in [`SdpSolution::x`].
    pub fn index(self) -> usize {
        self.0
    }
}

/// An affine scalar expression `c + Σ a_k x_k` (terms sorted by variable, no duplicates).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LinExpr {
    /// The constant term `c`.
    pub constant: f64,
    terms: Vec<(usize, f64)>,
}

impl LinExpr {
    /// The constant `c`, no variables.
    pub fn constant(c: f64) -> Self {
        Self {
            constant: c,
            terms: Vec::new(),
        }
    }

    /// The variable `v` with coefficient 1.
    pub fn var(v: Scalar) -> Self {
        Self {
            constant: 0.0,
            terms: vec![(v.0, 1.0)],
        }
    }

    /// `coef · v`.
    pub fn scaled_var(v: Scalar, coef: f64) -> Self {
        Self {
            constant: 0.0,
            terms: if coef == 0.0 {
                vec![]
            } else {
                vec![(v.0, coef)]
            },
        }
    }

    /// The `(variable index, coefficient)` pairs.
    pub fn terms(&self) -> &[(usize, f64)] {
        &self.terms
    }

    /// True when the expression is the constant 0.
    pub fn is_zero(&self) -> bool {
        self.constant == 0.0 && self.terms.is_empty()
    }

    /// `self + alpha · other`.
    pub fn plus_scaled(&self, other: &LinExpr, alpha: f64) -> LinExpr {
        let mut out = LinExpr {
            constant: self.constant + alpha * other.constant,
            terms: Vec::with_capacity(self.terms.len() + other.terms.len()),
        };
        let (a, b) = (&self.terms, &other.terms);
        let (mut i, mut j) = (0, 0);
        while i < a.len() || j < b.len() {
            let take_a = j >= b.len() || (i < a.len() && a[i].0 < b[j].0);
            let take_b = i >= a.len() || (j < b.len() && b[j].0 < a[i].0);
            if take_a {
                out.terms.push(a[i]);
                i += 1;
            } else if take_b {
                if alpha * b[j].1 != 0.0 {
                    out.terms.push((b[j].0, alpha * b[j].1));
                }
                j += 1;
            } else {
                let c = a[i].1 + alpha * b[j].1;
                if c != 0.0 {
                    out.terms.push((a[i].0, c));
                }
                i += 1;
                j += 1;
            }
        }
        out
    }

    /// `self + other`.
    pub fn add(&self, other: &LinExpr) -> LinExpr {
        self.plus_scaled(other, 1.0)
    }

    /// `self - other`.
    pub fn sub(&self, other: &LinExpr) -> LinExpr {
        self.plus_scaled(other, -1.0)
    }

    /// `alpha · self` (the exact zero expression when `alpha == 0`).
    pub fn scale(&self, alpha: f64) -> LinExpr {
        if alpha == 0.0 {
            return LinExpr::default();
        }
        LinExpr {
            constant: alpha * self.constant,
            terms: self.terms.iter().map(|&(k, c)| (k, alpha * c)).collect(),
        }
    }

    /// The value at `x`.
    pub fn eval(&self, x: &[f64]) -> f64 {
        self.constant
            + self
                .terms
                .iter()
                .map(|&(k, c)| c * x.get(k).copied().unwrap_or(f64::NAN))
                .sum::<f64>()
    }

    /// Builds from unsorted pairs, summing duplicates and dropping zeros.
    fn from_pairs(constant: f64, mut pairs: Vec<(usize, f64)>) -> LinExpr {
        pairs.sort_unstable_by_key(|p| p.0);
        let mut terms: Vec<(usize, f64)> = Vec::with_capacity(pairs.len());
        for (k, c) in pairs {
            match terms.last_mut() {
                Some(last) if last.0 == k => last.1 += c,
                _ => terms.push((k, c)),
            }
        }
        terms.retain(|t| t.1 != 0.0);
        LinExpr { constant, terms }
    }

    fn max_abs(&self) -> f64 {
        self.terms
            .iter()
            .fold(self.constant.abs(), |m, t| m.max(t.1.abs()))
    }
}

/// A matrix whose entries are affine in the decision variables (column-major).
#[derive(Debug, Clone, PartialEq)]
pub struct MatExpr {
    rows: usize,
    cols: usize,
    data: Vec<LinExpr>,
}

impl MatExpr {
    /// The `rows x cols` constant zero matrix.
    pub fn zeros(rows: usize, cols: usize) -> Self {
        Self {
            rows,
            cols,
            data: vec![LinExpr::default(); rows * cols],
        }
    }

    /// A constant matrix (no variables).
    pub fn constant(m: MatRef<'_, f64>) -> Self {
        let mut out = Self::zeros(m.nrows(), m.ncols());
        for j in 0..m.ncols() {
            for i in 0..m.nrows() {
                out.data[i + j * m.nrows()].constant = m[(i, j)];
            }
        }
        out
    }

    /// The constant `n x n` identity.
    pub fn identity(n: usize) -> Self {
        Self::scalar_identity(&LinExpr::constant(1.0), n)
    }

    /// `e · I_n`.
    pub fn scalar_identity(e: &LinExpr, n: usize) -> Self {
        let mut out = Self::zeros(n, n);
        for i in 0..n {
            out.data[i + i * n] = e.clone();
        }
        out
    }

    /// `diag(e_1, ..., e_n)`.
    pub fn from_diagonal(entries: &[LinExpr]) -> Self {
        let n = entries.len();
        let mut out = Self::zeros(n, n);
        for (i, e) in entries.iter().enumerate() {
            out.data[i + i * n] = e.clone();
        }
        out
    }

    /// Rows.
    pub fn nrows(&self) -> usize {
        self.rows
    }

    /// Columns.
    pub fn ncols(&self) -> usize {
        self.cols
    }

    /// `(rows, cols)`.
    pub fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }

    /// Entry `(i, j)`, 0-based, for `i < nrows()` and `j < ncols()`.
    pub fn entry(&self, i: usize, j: usize) -> &LinExpr {
        &self.data[i + j * self.rows]
    }

    fn entry_mut(&mut self, i: usize, j: usize) -> &mut LinExpr {
        &mut self.data[i + j * self.rows]
    }

    fn check_same_shape(&self, other: &MatExpr, op: &'static str) -> Result<(), LmiError> {
        if self.shape() != other.shape() {
            return Err(LmiError::ExpressionShape {
                op,
                left: self.shape(),
                right: other.shape(),
            });
        }
        Ok(())
    }

    /// Entrywise sum; the shapes must agree.
    pub fn add(&self, other: &MatExpr) -> Result<MatExpr, LmiError> {
        self.check_same_shape(other, "add")?;
        Ok(MatExpr {
            rows: self.rows,
            cols: self.cols,
            data: self
                .data
                .iter()
                .zip(&other.data)
                .map(|(a, b)| a.add(b))
                .collect(),
        })
    }

    /// Entrywise difference `self - other`; the shapes must agree.
    pub fn sub(&self, other: &MatExpr) -> Result<MatExpr, LmiError> {
        self.check_same_shape(other, "sub")?;
        Ok(MatExpr {
            rows: self.rows,
            cols: self.cols,
            data: self
                .data
                .iter()
                .zip(&other.data)
                .map(|(a, b)| a.sub(b))
                .collect(),
        })
    }

    /// `alpha · self`.
    pub fn scale(&self, alpha: f64) -> MatExpr {
        MatExpr {
            rows: self.rows,
            cols: self.cols,
            data: self.data.iter().map(|a| a.scale(alpha)).collect(),
        }
    }

    /// `-self`.
    pub fn neg(&self) -> MatExpr {
        self.scale(-1.0)
    }

    /// The transpose.
    pub fn transpose(&self) -> MatExpr {
        let mut out = MatExpr::zeros(self.cols, self.rows);
        for j in 0..self.cols {
            for i in 0..self.rows {
                *out.entry_mut(j, i) = self.entry(i, j).clone();
            }
        }
        out
    }

    /// `C · self` for a constant `C`.
    pub fn left_mul(c: MatRef<'_, f64>, x: &MatExpr) -> Result<MatExpr, LmiError> {
        if c.ncols() != x.rows {
            return Err(LmiError::ExpressionShape {
                op: "multiply",
                left: (c.nrows(), c.ncols()),
                right: x.shape(),
            });
        }
        let mut out = MatExpr::zeros(c.nrows(), x.cols);
        let mut pairs = Vec::new();
        for j in 0..x.cols {
            for i in 0..c.nrows() {
                pairs.clear();
                let mut constant = 0.0;
                for l in 0..x.rows {
                    let a = c[(i, l)];
                    if a == 0.0 {
                        continue;
                    }
                    let e = x.entry(l, j);
                    constant += a * e.constant;
                    pairs.extend(e.terms.iter().map(|&(k, v)| (k, a * v)));
                }
                *out.entry_mut(i, j) = LinExpr::from_pairs(constant, pairs.clone());
            }
        }
        Ok(out)
    }

    /// `self · C` for a constant `C`.
    pub fn right_mul(&self, c: MatRef<'_, f64>) -> Result<MatExpr, LmiError> {
        if self.cols != c.nrows() {
            return Err(LmiError::ExpressionShape {
                op: "multiply",
                left: self.shape(),
                right: (c.nrows(), c.ncols()),
            });
        }
        let ct = c.transpose();
        Ok(MatExpr::left_mul(ct, &self.transpose())?.transpose())
    }

    /// `C · self · C'`.
    pub fn congruence(&self, c: MatRef<'_, f64>) -> Result<MatExpr, LmiError> {
        MatExpr::left_mul(c, self)?.right_mul(c.transpose())
    }

    /// `self + self'` (for square expressions).
    pub fn plus_transpose(&self) -> Result<MatExpr, LmiError> {
        self.add(&self.transpose())
    }

    /// The value at `x`.
    pub fn eval(&self, x: &[f64]) -> Mat<f64> {
        Mat::from_fn(self.rows, self.cols, |i, j| self.entry(i, j).eval(x))
    }

    /// The scalar expression of a 1x1 matrix, or of entry `(i, j)`.
    pub fn at(&self, i: usize, j: usize) -> LinExpr {
        self.entry(i, j).clone()
    }
}

/// A block matrix with declared block sizes; unset blocks are zero.
#[derive(Debug, Clone)]
pub struct BlockMatrix {
    row_sizes: Vec<usize>,
    col_sizes: Vec<usize>,
    blocks: Vec<Option<MatExpr>>,
}

impl BlockMatrix {
    /// An empty (all zero) block matrix with block row heights `row_sizes` and block column
    /// widths `col_sizes`.
    pub fn new(row_sizes: &[usize], col_sizes: &[usize]) -> Self {
        Self {
            row_sizes: row_sizes.to_vec(),
            col_sizes: col_sizes.to_vec(),
            blocks: vec![None; row_sizes.len() * col_sizes.len()],
        }
    }

    /// A symmetric block structure with the same sizes for rows and columns.
    pub fn square(sizes: &[usize]) -> Self {
        Self::new(sizes, sizes)
    }

    /// Sets block `(bi, bj)` (0-based) to `e`, which must have that block's shape.
    pub fn set(&mut self, bi: usize, bj: usize, e: MatExpr) -> Result<&mut Self, LmiError> {
        let (Some(&r), Some(&c)) = (self.row_sizes.get(bi), self.col_sizes.get(bj)) else {
            return Err(LmiError::BlockIndex {
                block: (bi, bj),
                grid: (self.row_sizes.len(), self.col_sizes.len()),
            });
        };
        if e.shape() != (r, c) {
            return Err(LmiError::BlockShape {
                block: (bi, bj),
                expected: (r, c),
                found: e.shape(),
            });
        }
        let ncb = self.col_sizes.len();
        self.blocks[bi * ncb + bj] = Some(e);
        Ok(self)
    }

    /// Sets block `(bi, bj)` to `e` and block `(bj, bi)` to `e'`.
    pub fn set_sym(&mut self, bi: usize, bj: usize, e: MatExpr) -> Result<&mut Self, LmiError> {
        let t = e.transpose();
        self.set(bi, bj, e)?;
        if bi != bj {
            self.set(bj, bi, t)?;
        }
        Ok(self)
    }

    /// The assembled `Σ row_sizes x Σ col_sizes` matrix, unset blocks zero.
    pub fn build(&self) -> MatExpr {
        let rows: usize = self.row_sizes.iter().sum();
        let cols: usize = self.col_sizes.iter().sum();
        let mut out = MatExpr::zeros(rows, cols);
        let ncb = self.col_sizes.len();
        let mut r0 = 0;
        for (bi, &r) in self.row_sizes.iter().enumerate() {
            let mut c0 = 0;
            for (bj, &c) in self.col_sizes.iter().enumerate() {
                if let Some(e) = &self.blocks[bi * ncb + bj] {
                    for j in 0..c {
                        for i in 0..r {
                            *out.entry_mut(r0 + i, c0 + j) = e.entry(i, j).clone();
                        }
                    }
                }
                c0 += c;
            }
            r0 += r;
        }
        out
    }
}

/// Which chordal-decomposition merge strategy Clarabel uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MergeMethod {
    /// No merging of the cliques.
    None,
    /// Merge a clique with its parent in the clique tree when they overlap enough.
    ParentChild,
    /// Merge along the clique graph (Clarabel's default).
    CliqueGraph,
}

impl MergeMethod {
    fn as_clarabel(self) -> &'static str {
        match self {
            MergeMethod::None => "none",
            MergeMethod::ParentChild => "parent_child",
            MergeMethod::CliqueGraph => "clique_graph",
        }
    }
}

/// Clarabel's chordal decomposition of PSD constraints (its defaults: on, clique graph,
/// compact, complete dual).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChordalOptions {
    /// Use the chordal decomposition at all.
    pub enable: bool,
    /// How cliques are merged.
    pub merge: MergeMethod,
    /// Compact the decomposed problem (Clarabel's `chordal_decomposition_compact`).
    pub compact: bool,
    /// Complete the dual variable of the decomposed cones after the solve.
    pub complete_dual: bool,
}

impl Default for ChordalOptions {
    fn default() -> Self {
        Self {
            enable: true,
            merge: MergeMethod::CliqueGraph,
            compact: true,
            complete_dual: true,
        }
    }
}

/// The solver settings this crate exposes (everything else is Clarabel's default).
#[derive(Debug, Clone, PartialEq)]
pub struct SolverOptions {
    /// Largest number of interior-point iterations (default 200).
    pub max_iter: u32,
    /// Wall-time limit of the solve, seconds (default unlimited).
    pub time_limit_seconds: f64,
    /// Absolute duality-gap tolerance (default `1e-8`).
    pub tol_gap_abs: f64,
    /// Relative duality-gap tolerance (default `1e-8`).
    pub tol_gap_rel: f64,
    /// Feasibility tolerance (default `1e-8`).
    pub tol_feas: f64,
    /// Chordal decomposition settings.
    pub chordal: ChordalOptions,
    /// Let Clarabel equilibrate (rescale) the data (default on).
    pub equilibrate: bool,
}

impl Default for SolverOptions {
    fn default() -> Self {
        Self {
            max_iter: 200,
            time_limit_seconds: f64::INFINITY,
            tol_gap_abs: 1e-8,
            tol_gap_rel: 1e-8,
            tol_feas: 1e-8,
            chordal: ChordalOptions::default(),
            equilibrate: true,
        }
    }
}

/// Clarabel's termination status, in this crate's vocabulary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum SdpStatus {
    /// Converged to the requested tolerances.
    Solved,
    /// Converged to Clarabel's reduced ("almost") tolerances.
    AlmostSolved,
    /// Certified primal infeasible: the constraints have no solution.
    PrimalInfeasible,
    /// Primal infeasible to the reduced tolerances.
    AlmostPrimalInfeasible,
    /// Certified dual infeasible: the objective is unbounded.
    DualInfeasible,
    /// Dual infeasible to the reduced tolerances.
    AlmostDualInfeasible,
    /// Stopped at [`SolverOptions::max_iter`].
    MaxIterations,
    /// Stopped at [`SolverOptions::time_limit_seconds`].
    MaxTime,
    /// Stopped by a numerical error (e.g. a failed factorization).
    NumericalError,
    /// Stopped because the iterates stopped improving.
    InsufficientProgress,
    /// Not solved (Clarabel's initial status).
    Unsolved,
}

impl SdpStatus {
    fn from_clarabel(s: SolverStatus) -> Self {
        match s {
            SolverStatus::Solved => Self::Solved,
            SolverStatus::AlmostSolved => Self::AlmostSolved,
            SolverStatus::PrimalInfeasible => Self::PrimalInfeasible,
            SolverStatus::AlmostPrimalInfeasible => Self::AlmostPrimalInfeasible,
            SolverStatus::DualInfeasible => Self::DualInfeasible,
            SolverStatus::AlmostDualInfeasible => Self::AlmostDualInfeasible,
            SolverStatus::MaxIterations => Self::MaxIterations,
            SolverStatus::MaxTime => Self::MaxTime,
            SolverStatus::NumericalError => Self::NumericalError,
            SolverStatus::InsufficientProgress => Self::InsufficientProgress,
            _ => Self::Unsolved,
        }
    }

    /// Lower-case name as used in reports (`"solved"`, `"almost_solved"`, ...).
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Solved => "solved",
            Self::AlmostSolved => "almost_solved",
            Self::PrimalInfeasible => "primal_infeasible",
            Self::AlmostPrimalInfeasible => "almost_primal_infeasible",
            Self::DualInfeasible => "dual_infeasible",
            Self::AlmostDualInfeasible => "almost_dual_infeasible",
            Self::MaxIterations => "max_iterations",
            Self::MaxTime => "max_time",
            Self::NumericalError => "numerical_error",
            Self::InsufficientProgress => "insufficient_progress",
            Self::Unsolved => "unsolved",
        }
    }
}

impl std::fmt::Display for SdpStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ConeKind {
    Zero,
    Nonneg,
    Soc,
    Psd(usize),
}

/// A block of slack rows that must lie in one cone.
#[derive(Debug, Clone)]
struct ConeRows {
    kind: ConeKind,
    rows: Vec<LinExpr>,
}

/// What the assembled problem looks like to Clarabel.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ProblemSize {
    /// Scalar decision variables.
    pub variables: usize,
    /// Rows of the constraint matrix `A` of Clarabel's `Ax + s = b`.
    pub constraint_rows: usize,
    /// Nonzeros of that matrix.
    pub nonzeros: usize,
    /// Side lengths of the PSD cones, in order.
    pub psd_cones: Vec<usize>,
    /// Second-order cones.
    pub soc_cones: usize,
    /// Rows in the nonnegative cone.
    pub nonneg_rows: usize,
    /// Rows in the zero cone (equalities).
    pub zero_rows: usize,
}

/// An SDP `min c'x` over LMIs, linear and second-order-cone constraints.
#[derive(Debug, Clone, Default)]
pub struct SdpProblem {
    n_vars: usize,
    objective: LinExpr,
    cones: Vec<ConeRows>,
}

/// The solver's answer: status, point, and effort.
#[derive(Debug, Clone, PartialEq)]
pub struct SdpSolution {
    /// Clarabel's termination status; only `Solved` is used as an answer by the designs.
    pub status: SdpStatus,
    /// The point found, one value per scalar variable ([`Scalar::index`]).
    pub x: Vec<f64>,
    /// Objective value at `x` as minimized: `c'x + c0` (the negative of a maximized expression).
    pub objective: f64,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Clarabel's own solve time.
    pub solve_seconds: f64,
    /// Wall time of building Clarabel's data, its setup and solve.
    pub total_seconds: f64,
    /// Clarabel's primal residual at `x`.
    pub primal_residual: f64,
    /// Clarabel's dual residual.
    pub dual_residual: f64,
    /// Size of the problem handed to Clarabel.
    pub size: ProblemSize,
    /// Set by [`SdpProblem::solve_resilient`] when this answer comes from its second attempt:
    /// what the first attempt ended with and what changed.
    pub note: Option<String>,
}

impl SdpSolution {
    /// The value of `e` at the solution (NaN entries for variables beyond `x`).
    pub fn value(&self, e: &MatExpr) -> Mat<f64> {
        e.eval(&self.x)
    }

    /// The value of `v` at the solution (NaN if `v` is not a variable of this problem).
    pub fn scalar(&self, v: Scalar) -> f64 {
        self.x.get(v.0).copied().unwrap_or(f64::NAN)
    }
}

impl SdpProblem {
    /// An empty problem: no variables, objective 0.
    pub fn new() -> Self {
        Self::default()
    }

    /// Scalar variables created so far.
    pub fn n_variables(&self) -> usize {
        self.n_vars
    }

    /// A new scalar variable.
    pub fn scalar(&mut self) -> Scalar {
        self.n_vars += 1;
        Scalar(self.n_vars - 1)
    }

    /// A symmetric `n x n` matrix variable (`n(n+1)/2` scalars).
    pub fn symmetric(&mut self, n: usize) -> MatExpr {
        let mut out = MatExpr::zeros(n, n);
        for j in 0..n {
            for i in 0..=j {
                let v = LinExpr::var(self.scalar());
                *out.entry_mut(i, j) = v.clone();
                *out.entry_mut(j, i) = v;
            }
        }
        out
    }

    /// A full `rows x cols` matrix variable.
    pub fn full(&mut self, rows: usize, cols: usize) -> MatExpr {
        let mut out = MatExpr::zeros(rows, cols);
        for j in 0..cols {
            for i in 0..rows {
                *out.entry_mut(i, j) = LinExpr::var(self.scalar());
            }
        }
        out
    }

    /// A diagonal `n x n` matrix variable (`n` scalars).
    pub fn diagonal(&mut self, n: usize) -> MatExpr {
        let mut out = MatExpr::zeros(n, n);
        for i in 0..n {
            *out.entry_mut(i, i) = LinExpr::var(self.scalar());
        }
        out
    }

    fn check_vars(&self, e: &LinExpr) -> Result<(), LmiError> {
        if let Some(&(k, _)) = e.terms.last() {
            if k >= self.n_vars {
                return Err(LmiError::UnknownVariable {
                    index: k,
                    variables: self.n_vars,
                });
            }
        }
        Ok(())
    }

    /// Minimizes `objective` (the default objective is 0: a feasibility problem).
    pub fn minimize(&mut self, objective: LinExpr) -> Result<(), LmiError> {
        self.check_vars(&objective)?;
        self.objective = objective;
        Ok(())
    }

    /// Maximizes `objective` (minimizes `-objective`).
    pub fn maximize(&mut self, objective: LinExpr) -> Result<(), LmiError> {
        self.minimize(objective.scale(-1.0))
    }

    /// `e >= 0`.
    pub fn nonneg(&mut self, e: LinExpr) -> Result<(), LmiError> {
        self.check_vars(&e)?;
        self.cones.push(ConeRows {
            kind: ConeKind::Nonneg,
            rows: vec![e],
        });
        Ok(())
    }

    /// `e = 0`.
    pub fn equal_zero(&mut self, e: LinExpr) -> Result<(), LmiError> {
        self.check_vars(&e)?;
        self.cones.push(ConeRows {
            kind: ConeKind::Zero,
            rows: vec![e],
        });
        Ok(())
    }

    /// `e[0] >= ‖(e[1], ..., e[k])‖₂`.
    pub fn second_order_cone(&mut self, e: Vec<LinExpr>) -> Result<(), LmiError> {
        if e.len() < 2 {
            return Err(LmiError::ConeTooSmall { found: e.len() });
        }
        for r in &e {
            self.check_vars(r)?;
        }
        self.cones.push(ConeRows {
            kind: ConeKind::Soc,
            rows: e,
        });
        Ok(())
    }

    /// `M + margin · I ⪯ 0`, i.e. `M` negative semidefinite with at least `margin` to spare.
    pub fn lmi_le(&mut self, name: &str, m: &MatExpr, margin: &LinExpr) -> Result<(), LmiError> {
        let slack = m.neg().sub(&MatExpr::scalar_identity(margin, m.nrows()))?;
        self.psd_slack(name, slack)
    }

    /// `M - margin · I ⪰ 0`.
    pub fn lmi_ge(&mut self, name: &str, m: &MatExpr, margin: &LinExpr) -> Result<(), LmiError> {
        let slack = m.sub(&MatExpr::scalar_identity(margin, m.nrows()))?;
        self.psd_slack(name, slack)
    }

    fn psd_slack(&mut self, name: &str, s: MatExpr) -> Result<(), LmiError> {
        let n = s.nrows();
        if s.ncols() != n || n == 0 {
            return Err(LmiError::NotSquare {
                constraint: name.to_owned(),
                rows: s.nrows(),
                cols: s.ncols(),
            });
        }
        // Symmetry: entry (i, j) and (j, i) must be the same affine function.
        for j in 0..n {
            for i in 0..j {
                let (a, b) = (s.entry(i, j), s.entry(j, i));
                let diff = a.sub(b).max_abs();
                let scale = a.max_abs().max(b.max_abs()).max(1.0);
                if diff > 1e-12 * scale {
                    return Err(LmiError::NotSymmetric {
                        constraint: name.to_owned(),
                        row: i + 1,
                        col: j + 1,
                        difference: diff,
                    });
                }
            }
        }
        for e in &s.data {
            self.check_vars(e)?;
        }
        // Connected components of the sparsity graph: each becomes its own cone.
        let mut component = vec![usize::MAX; n];
        let mut count = 0;
        for start in 0..n {
            if component[start] != usize::MAX {
                continue;
            }
            let mut stack = vec![start];
            component[start] = count;
            while let Some(i) = stack.pop() {
                for (j, c) in component.iter_mut().enumerate() {
                    if *c == usize::MAX && !s.entry(i, j).is_zero() {
                        *c = count;
                        stack.push(j);
                    }
                }
            }
            count += 1;
        }
        let mut members: Vec<Vec<usize>> = vec![Vec::new(); count];
        for (i, &c) in component.iter().enumerate() {
            members[c].push(i);
        }
        let mut scalar_rows = Vec::new();
        for idx in members {
            if idx.len() == 1 {
                scalar_rows.push(s.entry(idx[0], idx[0]).clone());
                continue;
            }
            let d = idx.len();
            let mut rows = Vec::with_capacity(d * (d + 1) / 2);
            for (cj, &j) in idx.iter().enumerate() {
                for &i in &idx[..=cj] {
                    let e = s.entry(i, j);
                    rows.push(if i == j {
                        e.clone()
                    } else {
                        e.scale(std::f64::consts::SQRT_2)
                    });
                }
            }
            self.cones.push(ConeRows {
                kind: ConeKind::Psd(d),
                rows,
            });
        }
        if !scalar_rows.is_empty() {
            self.cones.push(ConeRows {
                kind: ConeKind::Nonneg,
                rows: scalar_rows,
            });
        }
        Ok(())
    }

    /// The problem as Clarabel sees it (after merging consecutive scalar cones).
    fn assemble(&self) -> (Vec<SupportedConeT<f64>>, Vec<&LinExpr>, ProblemSize) {
        let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
        let mut rows: Vec<&LinExpr> = Vec::new();
        let mut size = ProblemSize {
            variables: self.n_vars,
            ..ProblemSize::default()
        };
        // Clarabel takes cones in order; zero and nonnegative rows are gathered first
        // (fewer, larger cones), then second-order and PSD cones.
        for kind in [ConeKind::Zero, ConeKind::Nonneg] {
            let block: Vec<&LinExpr> = self
                .cones
                .iter()
                .filter(|c| c.kind == kind)
                .flat_map(|c| c.rows.iter())
                .collect();
            if block.is_empty() {
                continue;
            }
            match kind {
                ConeKind::Zero => {
                    size.zero_rows = block.len();
                    cones.push(SupportedConeT::ZeroConeT(block.len()));
                }
                _ => {
                    size.nonneg_rows = block.len();
                    cones.push(SupportedConeT::NonnegativeConeT(block.len()));
                }
            }
            rows.extend(block);
        }
        for c in &self.cones {
            match c.kind {
                ConeKind::Soc => {
                    size.soc_cones += 1;
                    cones.push(SupportedConeT::SecondOrderConeT(c.rows.len()));
                }
                ConeKind::Psd(d) => {
                    size.psd_cones.push(d);
                    cones.push(SupportedConeT::PSDTriangleConeT(d));
                }
                _ => continue,
            }
            rows.extend(c.rows.iter());
        }
        size.constraint_rows = rows.len();
        size.nonzeros = rows.iter().map(|r| r.terms.len()).sum();
        (cones, rows, size)
    }

    /// Size of the problem that [`solve`](Self::solve) would hand to Clarabel.
    pub fn size(&self) -> ProblemSize {
        self.assemble().2
    }

    /// Solves with Clarabel. Any termination status is returned as a solution; only a
    /// problem Clarabel refuses to set up is an error.
    pub fn solve(&self, options: &SolverOptions) -> Result<SdpSolution, LmiError> {
        let start = Instant::now();
        let (cones, rows, size) = self.assemble();
        let n = self.n_vars;
        let m = rows.len();
        // s = b - A x: a slack row c + a'x gives b = c, A = -a.
        let mut colcount = vec![0usize; n + 1];
        for r in &rows {
            for &(k, _) in &r.terms {
                colcount[k + 1] += 1;
            }
        }
        for k in 0..n {
            colcount[k + 1] += colcount[k];
        }
        let nnz = colcount[n];
        let mut next = colcount.clone();
        let mut rowval = vec![0usize; nnz];
        let mut nzval = vec![0.0; nnz];
        let mut b = Vec::with_capacity(m);
        for (i, r) in rows.iter().enumerate() {
            b.push(r.constant);
            for &(k, c) in &r.terms {
                let p = next[k];
                rowval[p] = i;
                nzval[p] = -c;
                next[k] += 1;
            }
        }
        let a = CscMatrix::new(m, n, colcount, rowval, nzval);
        let p = CscMatrix::<f64>::zeros((n, n));
        let mut q = vec![0.0; n];
        for &(k, c) in &self.objective.terms {
            q[k] = c;
        }
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(options.max_iter)
            .time_limit(options.time_limit_seconds)
            .tol_gap_abs(options.tol_gap_abs)
            .tol_gap_rel(options.tol_gap_rel)
            .tol_feas(options.tol_feas)
            .equilibrate_enable(options.equilibrate)
            .chordal_decomposition_enable(options.chordal.enable)
            .chordal_decomposition_merge_method(options.chordal.merge.as_clarabel().to_owned())
            .chordal_decomposition_compact(options.chordal.compact)
            .chordal_decomposition_complete_dual(options.chordal.complete_dual)
            .build()
            .map_err(|e| LmiError::SolverSetup(e.to_string()))?;
        let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
            .map_err(|e| LmiError::SolverSetup(e.to_string()))?;
        solver.solve();
        let sol = &solver.solution;
        Ok(SdpSolution {
            status: SdpStatus::from_clarabel(sol.status),
            x: sol.x.clone(),
            objective: sol.obj_val + self.objective.constant,
            iterations: sol.iterations,
            solve_seconds: sol.solve_time,
            total_seconds: start.elapsed().as_secs_f64(),
            primal_residual: sol.r_prim,
            dual_residual: sol.r_dual,
            size,
            note: None,
        })
    }

    /// [`solve`](Self::solve), and when Clarabel stops short of `Solved` for numerical
    /// reasons (almost solved, insufficient progress, numerical error) one more attempt with
    /// the other equilibration setting.
    ///
    /// Why: on the B747 designs Clarabel's stall depends on rounding-level changes of the data
    /// (the last bits of a Riccati solution that scales the problem moved a Corollary 1 solve
    /// from 'solved' to 'almost solved' after 9 iterations, at a margin of 1.4e-2, and the
    /// same problem solves in 8 iterations without equilibration). The second answer is
    /// returned only if it is `Solved`, with a `note` saying so; its iterations and times
    /// include the first attempt's. Callers still verify the point outside the solver.
    pub fn solve_resilient(&self, options: &SolverOptions) -> Result<SdpSolution, LmiError> {
        solve_with_retry(options, |o| self.solve(o))
    }
}

/// The retry policy of [`SdpProblem::solve_resilient`] around any `attempt`.
fn solve_with_retry(
    options: &SolverOptions,
    attempt: impl Fn(&SolverOptions) -> Result<SdpSolution, LmiError>,
) -> Result<SdpSolution, LmiError> {
    let first = attempt(options)?;
    if !matches!(
        first.status,
        SdpStatus::AlmostSolved | SdpStatus::InsufficientProgress | SdpStatus::NumericalError
    ) {
        return Ok(first);
    }
    let other = SolverOptions {
        equilibrate: !options.equilibrate,
        ..options.clone()
    };
    let mut second = attempt(&other)?;
    if second.status != SdpStatus::Solved {
        return Ok(first);
    }
    let on_off = |b: bool| if b { "on" } else { "off" };
    second.note = Some(format!(
        "Clarabel stopped with status `{}` after {} iterations with equilibration {}; solved again with equilibration {}: `solved` after {} more",
        first.status.as_str(),
        first.iterations,
        on_off(options.equilibrate),
        on_off(other.equilibrate),
        second.iterations
    ));
    second.iterations += first.iterations;
    second.solve_seconds += first.solve_seconds;
    second.total_seconds += first.total_seconds;
    Ok(second)
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::mat;

    fn answer(status: SdpStatus, iterations: u32) -> SdpSolution {
        SdpSolution {
            status,
            x: vec![iterations as f64],
            objective: 0.0,
            iterations,
            solve_seconds: 1.0,
            total_seconds: 2.0,
            primal_residual: 0.0,
            dual_residual: 0.0,
            size: ProblemSize::default(),
            note: None,
        }
    }

    #[test]
    fn a_numerical_stall_is_solved_again_with_the_other_equilibration() {
        let options = SolverOptions::default();
        let calls = std::cell::RefCell::new(vec![]);
        let stall_then_solve = |o: &SolverOptions| {
            calls.borrow_mut().push(o.equilibrate);
            Ok(if o.equilibrate {
                answer(SdpStatus::AlmostSolved, 9)
            } else {
                answer(SdpStatus::Solved, 8)
            })
        };
        let s = solve_with_retry(&options, stall_then_solve).unwrap();
        assert_eq!(*calls.borrow(), [true, false]);
        assert_eq!(s.status, SdpStatus::Solved);
        assert_eq!(s.x, [8.0], "the second attempt's point");
        assert_eq!(
            (s.iterations, s.solve_seconds, s.total_seconds),
            (17, 2.0, 4.0)
        );
        assert_eq!(
            s.note.as_deref(),
            Some("Clarabel stopped with status `almost_solved` after 9 iterations with equilibration on; solved again with equilibration off: `solved` after 8 more")
        );
        // Solved at once: one attempt, no note. Infeasible or out of iterations: no retry.
        for status in [
            SdpStatus::Solved,
            SdpStatus::PrimalInfeasible,
            SdpStatus::MaxIterations,
        ] {
            calls.borrow_mut().clear();
            let s = solve_with_retry(&options, |o: &SolverOptions| {
                calls.borrow_mut().push(o.equilibrate);
                Ok(answer(status, 5))
            })
            .unwrap();
            assert_eq!(calls.borrow().len(), 1, "{status:?}");
            assert_eq!((s.status, s.note.is_none()), (status, true));
        }
        // A retry that fails too returns the first answer unchanged.
        let s = solve_with_retry(&options, |o: &SolverOptions| {
            Ok(answer(
                if o.equilibrate {
                    SdpStatus::AlmostSolved
                } else {
                    SdpStatus::NumericalError
                },
                3,
            ))
        })
        .unwrap();
        assert_eq!(
            (s.status, s.iterations, s.note.is_none()),
            (SdpStatus::AlmostSolved, 3, true)
        );
    }

    #[test]
    fn linexpr_merges_and_cancels() {
        let mut p = SdpProblem::new();
        let (x, y) = (p.scalar(), p.scalar());
        let e = LinExpr::var(x).add(&LinExpr::scaled_var(y, 2.0));
        let f = e.sub(&LinExpr::var(x));
        assert_eq!(f.terms(), &[(1, 2.0)]);
        assert_eq!(e.eval(&[3.0, 4.0]), 11.0);
    }

    #[test]
    fn products_match_dense_evaluation() {
        let mut p = SdpProblem::new();
        let y = p.symmetric(3);
        let c = mat![[1.0, 2.0, 0.0], [0.5, -1.0, 3.0]];
        let cy = MatExpr::left_mul(c.as_ref(), &y).unwrap();
        let cyc = y.congruence(c.as_ref()).unwrap();
        let x: Vec<f64> = (0..p.n_variables()).map(|k| 1.0 + k as f64).collect();
        let yv = y.eval(&x);
        let diff = &c * &yv - cy.eval(&x);
        assert!(diff.norm_max() < 1e-14);
        let diff = &c * &yv * c.transpose() - cyc.eval(&x);
        assert!(diff.norm_max() < 1e-13);
        assert!(MatExpr::left_mul(c.as_ref(), &cy).is_err());
    }

    #[test]
    fn block_sizes_are_checked() {
        let mut b = BlockMatrix::square(&[2, 1]);
        assert!(b.set(0, 1, MatExpr::zeros(2, 2)).is_err());
        assert!(b.set(2, 0, MatExpr::zeros(1, 2)).is_err());
        b.set_sym(1, 0, MatExpr::constant(mat![[1.0, 2.0]].as_ref()))
            .unwrap();
        let m = b.build().eval(&[]);
        assert_eq!(m[(0, 2)], 1.0);
        assert_eq!(m[(2, 1)], 2.0);
    }

    #[test]
    fn asymmetric_lmi_is_refused() {
        let mut p = SdpProblem::new();
        let x = p.full(2, 2);
        let err = p.lmi_le("x", &x, &LinExpr::default()).unwrap_err();
        assert!(matches!(err, LmiError::NotSymmetric { .. }), "{err}");
    }

    #[test]
    fn diagonal_constraint_becomes_scalar_rows() {
        let mut p = SdpProblem::new();
        let s = p.diagonal(4);
        let t = p.scalar();
        p.lmi_ge("S", &s, &LinExpr::var(t)).unwrap();
        let size = p.size();
        assert!(size.psd_cones.is_empty());
        assert_eq!(size.nonneg_rows, 4);
    }
}
