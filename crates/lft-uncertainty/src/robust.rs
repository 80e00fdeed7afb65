//! Robust stability of `ẋ = (A + E Δ F) x`, `Δ = diag(δ_1 I_r1, ..., δ_q I_rq)` real,
//! `|δ_i| <= k`: the parts that need no solver.
//!
//! - [`RobustProblem`]: the data, with [`RobustProblem::closed_loop`] building it from a
//!   norm-bounded model, a gain and actuator-loss boxes.
//! - [`ray_crossing`]: the exact first `t > 0` where `A + t B` has an eigenvalue on the
//!   imaginary axis. An eigenvalue crosses either at 0 (`det(A + tB) = 0`) or as a pair
//!   `±jω` (`det` of the bialternate sum `2A(t)⊙I = 0`, whose eigenvalues are
//!   `λ_i + λ_j`, `i < j`). Both determinants are affine in `t`, so the candidates are the
//!   reciprocals of the real eigenvalues of `-A^{-1}B` and `-(2A⊙I)^{-1}(2B⊙I)`; the first
//!   candidate at which an eigenvalue of `A + tB` really lies on the axis is the answer.
//! - [`upper_bound`]: a destabilizing Δ, the smallest over search directions (every vertex
//!   direction of the box when there are few parameters, a deterministic sample otherwise),
//!   each ray solved exactly, then coordinate refinement of the best directions; verified
//!   by the eigenvalues of `A + E Δ F` ([`DestabilizingDelta`]).
//! - [`hinf_norm`]: `‖F (sI - A)^{-1} E‖∞` by the Boyd–Balakrishnan two-step
//!   (Hamiltonian) iteration. `1/‖G‖∞` is the exact margin for a full complex `Δ`, and a
//!   lower bound for the real structured one since `‖Δ‖ = max |δ_i|`.
//!
//! The certificate of a lower bound (an LMI) lives in `lmi-synthesis`.

use faer::linalg::solvers::DenseSolveCore;
use faer::{c64, Mat, MatRef};
use ftc_core::LinearModel;
use thiserror::Error;

/// Why a robust-stability analysis cannot be done, with the numbers that explain it.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum RobustError {
    /// A matrix has the wrong shape.
    #[error("{what} is {rows}x{cols} but must be {expected_rows}x{expected_cols} ({why})")]
    Shape {
        /// Which matrix (`A`, `E`, `F`, `K`, ...).
        what: &'static str,
        /// Its rows.
        rows: usize,
        /// Its columns.
        cols: usize,
        /// The rows it must have.
        expected_rows: usize,
        /// The columns it must have.
        expected_cols: usize,
        /// Where the expected shape comes from.
        why: &'static str,
    },
    /// A matrix entry is NaN or infinite.
    #[error("{what}({row},{col}) = {value} is not finite")]
    NonFinite {
        /// Which matrix.
        what: &'static str,
        /// 0-based row.
        row: usize,
        /// 0-based column.
        col: usize,
        /// The entry.
        value: f64,
    },
    /// The repetitions `r_i` do not add up to the columns of `E` (the order of Δ).
    #[error("the parameter blocks have sizes summing to {sum}, but E has {columns} columns")]
    Blocks {
        /// `Σ r_i`.
        sum: usize,
        /// Columns of `E`.
        columns: usize,
    },
    /// A parameter block of repetition 0.
    #[error("parameter block {block} has size 0")]
    EmptyBlock {
        /// 0-based index of the block.
        block: usize,
    },
    /// `E` has no columns: there is no `δ` to analyze.
    #[error("there are no uncertain parameters (E has no columns)")]
    NoParameters,
    /// The labels do not name the parameters one to one.
    #[error("{labels} labels given for {parameters} parameters")]
    Labels {
        /// Labels given.
        labels: usize,
        /// Parameters `δ_i` of the problem.
        parameters: usize,
    },
    /// The nominal `A` is not stable, so the stability margin is 0.
    #[error("the nominal matrix A is not Hurwitz: its largest eigenvalue real part is {max_real_part:e}, so the margin is 0")]
    NotHurwitz {
        /// Largest real part of the eigenvalues of `A` (`>= 0`), 1/s.
        max_real_part: f64,
    },
    /// An eigenvalue or singular value computation did not converge.
    #[error("the eigenvalue computation of {what} did not converge")]
    Eigen {
        /// The matrix whose spectrum was asked for.
        what: &'static str,
    },
    /// An option is out of its range.
    #[error("option {name} = {value} is invalid: {why}")]
    InvalidOption {
        /// Name of the option.
        name: &'static str,
        /// The value given.
        value: f64,
        /// Its valid range.
        why: &'static str,
    },
    /// A [`FaultParameter`]'s loss box is not `0 <= eps_min <= eps_max <= 1`.
    #[error("fault on input {input}: the loss box [{eps_min}, {eps_max}] must satisfy 0 <= eps_min <= eps_max <= 1")]
    FaultBox {
        /// 0-based input of the fault.
        input: usize,
        /// Smallest loss given.
        eps_min: f64,
        /// Largest loss given.
        eps_max: f64,
    },
    /// A [`FaultParameter`] names an input the model does not have.
    #[error("fault on input {input}, but the model has {inputs} inputs")]
    FaultInput {
        /// 0-based input given.
        input: usize,
        /// Inputs of the model.
        inputs: usize,
    },
    /// No norm-bounded factor and no fault with `eps_min < eps_max`.
    #[error("the model has no norm-bounded factors and no fault is uncertain: nothing to analyze")]
    NothingUncertain,
}

/// `ẋ = (A + E Δ F) x` with `Δ = diag(δ_i I_{r_i})`, the `δ_i` real.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustProblem {
    a: Mat<f64>,
    e: Mat<f64>,
    f: Mat<f64>,
    blocks: Vec<usize>,
    labels: Vec<String>,
    /// `A_i = E_i F_i`, the matrix that `δ_i` multiplies.
    parameters: Vec<Mat<f64>>,
}

fn check_finite(what: &'static str, m: MatRef<'_, f64>) -> Result<(), RobustError> {
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            let value = m[(i, j)];
            if !value.is_finite() {
                return Err(RobustError::NonFinite {
                    what,
                    row: i,
                    col: j,
                    value,
                });
            }
        }
    }
    Ok(())
}

fn check_shape(
    what: &'static str,
    m: MatRef<'_, f64>,
    rows: usize,
    cols: usize,
    why: &'static str,
) -> Result<(), RobustError> {
    if m.nrows() != rows || m.ncols() != cols {
        return Err(RobustError::Shape {
            what,
            rows: m.nrows(),
            cols: m.ncols(),
            expected_rows: rows,
            expected_cols: cols,
            why,
        });
    }
    Ok(())
}

/// One actuator whose loss of effectiveness `ε` is uncertain in `[eps_min, eps_max]`
/// (thesis (3.2): `B(I - Σ e_i e_i' ε_i)`, `ε = 0` healthy).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultParameter {
    /// 0-based input (column of `B`) of the actuator.
    pub input: usize,
    /// Smallest loss, in `[0, 1]`.
    pub eps_min: f64,
    /// Largest loss, in `[eps_min, 1]` (`1`: the actuator can fail completely).
    pub eps_max: f64,
}

impl RobustProblem {
    /// Checks shapes and finiteness; `blocks[i]` is the repetition `r_i` of `δ_i`.
    pub fn new(
        a: Mat<f64>,
        e: Mat<f64>,
        f: Mat<f64>,
        blocks: Vec<usize>,
    ) -> Result<Self, RobustError> {
        let n = a.nrows();
        check_shape("A", a.as_ref(), n, n, "A is square")?;
        check_finite("A", a.as_ref())?;
        let m = e.ncols();
        check_shape("E", e.as_ref(), n, m, "E has the rows of A")?;
        check_shape(
            "F",
            f.as_ref(),
            m,
            n,
            "F has E's columns as rows, A's columns",
        )?;
        check_finite("E", e.as_ref())?;
        check_finite("F", f.as_ref())?;
        if m == 0 {
            return Err(RobustError::NoParameters);
        }
        if let Some(block) = blocks.iter().position(|&r| r == 0) {
            return Err(RobustError::EmptyBlock { block });
        }
        let sum: usize = blocks.iter().sum();
        if sum != m {
            return Err(RobustError::Blocks { sum, columns: m });
        }
        let mut parameters = Vec::with_capacity(blocks.len());
        let mut start = 0;
        for &r in &blocks {
            parameters.push(e.subcols(start, r) * f.subrows(start, r));
            start += r;
        }
        let labels = (1..=blocks.len()).map(|i| format!("delta_{i}")).collect();
        Ok(Self {
            a,
            e,
            f,
            blocks,
            labels,
            parameters,
        })
    }

    /// One scalar `δ` per column of `E` (the Appendix B form).
    pub fn scalars(a: Mat<f64>, e: Mat<f64>, f: Mat<f64>) -> Result<Self, RobustError> {
        let m = e.ncols();
        Self::new(a, e, f, vec![1; m])
    }

    /// Names the parameters (for reports).
    pub fn with_labels(mut self, labels: Vec<String>) -> Result<Self, RobustError> {
        if labels.len() != self.blocks.len() {
            return Err(RobustError::Labels {
                labels: labels.len(),
                parameters: self.blocks.len(),
            });
        }
        self.labels = labels;
        Ok(self)
    }

    /// The closed loop `A0 + B0 K` of a norm-bounded model (`A0 + E1 Δ1 F1`,
    /// `B0 + E2 Δ2 F2`, one scalar per column) with actuator losses in boxes.
    ///
    /// Every parameter is normalized so that the model's box is `|δ| <= 1`: `Δ1`, `Δ2` as
    /// they are, and a loss `ε ∈ [eps_min, eps_max]` as `ε = c + h δ` (`c` the centre, `h`
    /// the half width; the centre is part of `A`). The fault scales the uncertain input
    /// matrix too, `(B0 + E2 Δ2 F2)(I - ε e e')`: the products `δ2_j ε` are not affine, so
    /// each nonzero one enters as one more parameter `η = δ2_j (ε - c)/h` with its own
    /// `|η| <= k` (an over-bound of the true set, which contains every `(δ2_j, ε)` pair of
    /// the k-box for `k <= 1`: a certified margin `>= 1` therefore proves stability for
    /// every Δ and every loss in the boxes), and `ε = c` in the product with `Δ2` is exact.
    pub fn closed_loop(
        model: &LinearModel,
        gain: MatRef<'_, f64>,
        faults: &[FaultParameter],
    ) -> Result<Self, RobustError> {
        let n = model.a.nrows();
        let inputs = model.b.ncols();
        check_shape("K", gain, inputs, n, "K maps states to the model's inputs")?;
        check_finite("K", gain)?;
        for fp in faults {
            if fp.input >= inputs {
                return Err(RobustError::FaultInput {
                    input: fp.input,
                    inputs,
                });
            }
            let ok = fp.eps_min.is_finite()
                && fp.eps_max.is_finite()
                && 0.0 <= fp.eps_min
                && fp.eps_min <= fp.eps_max
                && fp.eps_max <= 1.0;
            if !ok {
                return Err(RobustError::FaultBox {
                    input: fp.input,
                    eps_min: fp.eps_min,
                    eps_max: fp.eps_max,
                });
            }
        }
        let empty_e = Mat::<f64>::zeros(n, 0);
        let (e1, f1, e2, f2) = match &model.uncertainty {
            Some(u) => (
                u.e1.clone().unwrap_or_else(|| empty_e.clone()),
                u.f1.clone().unwrap_or_else(|| Mat::zeros(0, n)),
                u.e2.clone().unwrap_or_else(|| empty_e.clone()),
                u.f2.clone().unwrap_or_else(|| Mat::zeros(0, inputs)),
            ),
            None => (
                empty_e.clone(),
                Mat::zeros(0, n),
                empty_e,
                Mat::zeros(0, inputs),
            ),
        };
        // The centre of the fault box: L_c = I - Σ c_i e_i e_i'.
        let mut centre = Mat::<f64>::identity(inputs, inputs);
        for fp in faults {
            centre[(fp.input, fp.input)] -= 0.5 * (fp.eps_min + fp.eps_max);
        }
        let a = &model.a + &model.b * &centre * gain;
        let mut columns: Vec<Mat<f64>> = Vec::new();
        let mut rows: Vec<Mat<f64>> = Vec::new();
        let mut labels = Vec::new();
        for j in 0..e1.ncols() {
            columns.push(e1.subcols(j, 1).to_owned());
            rows.push(f1.subrows(j, 1).to_owned());
            labels.push(format!("delta1_{}", j + 1));
        }
        let f2_centre = &f2 * &centre * gain;
        for j in 0..e2.ncols() {
            columns.push(e2.subcols(j, 1).to_owned());
            rows.push(f2_centre.subrows(j, 1).to_owned());
            labels.push(format!("delta2_{}", j + 1));
        }
        for fp in faults {
            let h = 0.5 * (fp.eps_max - fp.eps_min);
            if h == 0.0 {
                continue;
            }
            let name = model
                .inputs
                .get(fp.input)
                .map(|s| s.name.clone())
                .unwrap_or_else(|| format!("u{}", fp.input + 1));
            // -B0 e_i (h δ) e_i' K
            columns.push(model.b.subcols(fp.input, 1) * faer::Scale(-h));
            rows.push(gain.subrows(fp.input, 1).to_owned());
            labels.push(format!("eps_{name}"));
            for j in 0..e2.ncols() {
                let coupling = f2[(j, fp.input)];
                if coupling != 0.0 {
                    columns.push(e2.subcols(j, 1) * faer::Scale(-h * coupling));
                    rows.push(gain.subrows(fp.input, 1).to_owned());
                    labels.push(format!("eta_delta2_{}_eps_{name}", j + 1));
                }
            }
        }
        if columns.is_empty() {
            return Err(RobustError::NothingUncertain);
        }
        let q = columns.len();
        let e = Mat::from_fn(n, q, |i, j| columns[j][(i, 0)]);
        let f = Mat::from_fn(q, n, |i, j| rows[i][(0, j)]);
        Self::scalars(a, e, f)?.with_labels(labels)
    }

    /// The nominal (Hurwitz) matrix `A`, `n x n`.
    pub fn a(&self) -> MatRef<'_, f64> {
        self.a.as_ref()
    }
    /// The left factor `E`, `n x Σ r_i`.
    pub fn e(&self) -> MatRef<'_, f64> {
        self.e.as_ref()
    }
    /// The right factor `F`, `Σ r_i x n`.
    pub fn f(&self) -> MatRef<'_, f64> {
        self.f.as_ref()
    }
    /// The repetition `r_i` of each `δ_i`.
    pub fn blocks(&self) -> &[usize] {
        &self.blocks
    }
    /// One name per parameter `δ_i`, used in reports.
    pub fn labels(&self) -> &[String] {
        &self.labels
    }
    /// Number of states `n`.
    pub fn n_states(&self) -> usize {
        self.a.nrows()
    }
    /// The number `q` of distinct parameters `δ_i`.
    pub fn n_parameters(&self) -> usize {
        self.blocks.len()
    }
    /// `A_i = E_i F_i`: `A + E Δ F = A + Σ δ_i A_i`.
    pub fn parameter_matrices(&self) -> &[Mat<f64>] {
        &self.parameters
    }

    /// `A + Σ δ_i A_i` (`delta` has one value per parameter).
    pub fn evaluate(&self, delta: &[f64]) -> Mat<f64> {
        let mut out = self.a.clone();
        for (d, ai) in delta.iter().zip(&self.parameters) {
            if *d != 0.0 {
                out += ai * faer::Scale(*d);
            }
        }
        out
    }

    /// The per-column values of `Δ` (each `δ_i` repeated `r_i` times), for
    /// `A + E diag(·) F`.
    pub fn expand(&self, delta: &[f64]) -> Vec<f64> {
        self.blocks
            .iter()
            .zip(delta)
            .flat_map(|(&r, &d)| std::iter::repeat_n(d, r))
            .collect()
    }

    fn direction_matrix(&self, d: &[f64]) -> Mat<f64> {
        let n = self.n_states();
        let mut b = Mat::zeros(n, n);
        for (di, ai) in d.iter().zip(&self.parameters) {
            if *di != 0.0 {
                b += ai * faer::Scale(*di);
            }
        }
        b
    }
}

pub(crate) fn eigenvalues(m: MatRef<'_, f64>, what: &'static str) -> Result<Vec<c64>, RobustError> {
    if m.nrows() == 0 {
        return Ok(Vec::new());
    }
    m.eigenvalues().map_err(|_| RobustError::Eigen { what })
}

/// Largest real part of the eigenvalues.
pub fn spectral_abscissa(m: MatRef<'_, f64>) -> Result<f64, RobustError> {
    Ok(eigenvalues(m, "the spectral abscissa")?
        .iter()
        .map(|z| z.re)
        .fold(f64::NEG_INFINITY, f64::max))
}

/// The bialternate sum `2A⊙I` (order `n(n-1)/2`, pairs `(p, q)`, `p > q`), whose
/// eigenvalues are `λ_i + λ_j`, `i < j` (Fuller; Govaerts, *Numerical Methods for
/// Bifurcations*, Section 4.4.4). Linear in `A`.
pub fn bialternate_sum(a: MatRef<'_, f64>) -> Mat<f64> {
    let n = a.nrows();
    let pairs: Vec<(usize, usize)> = (1..n).flat_map(|p| (0..p).map(move |q| (p, q))).collect();
    let m = pairs.len();
    Mat::from_fn(m, m, |row, col| {
        let (p, q) = pairs[row];
        let (r, s) = pairs[col];
        let mut v = 0.0;
        if r == q {
            v -= a[(p, s)];
        }
        if r != p && s == q {
            v += a[(p, r)];
        }
        if r == p && s == q {
            v += a[(p, p)] + a[(q, q)];
        }
        if r == p && s != q {
            v += a[(q, s)];
        }
        if s == p {
            v -= a[(q, r)];
        }
        v
    })
}

/// The first loss of stability along a ray: `A + t B` with an eigenvalue `λ` on the axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    /// `t > 0`.
    pub t: f64,
    /// `|Im λ|` (rad/s), 0 for a real crossing.
    pub omega: f64,
    /// `|Re λ|` at `t` (roundoff).
    pub residual: f64,
}

/// Factorizations of `A` and `2A⊙I` reused for every ray of one problem.
pub struct RayContext {
    a: Mat<f64>,
    a_inv: Mat<f64>,
    bi_inv: Mat<f64>,
    scale: f64,
}

impl RayContext {
    /// Needs `A` Hurwitz (then `A` and `2A⊙I` are invertible).
    pub fn new(a: MatRef<'_, f64>) -> Result<Self, RobustError> {
        let alpha = spectral_abscissa(a)?;
        if alpha.is_nan() || alpha >= 0.0 {
            return Err(RobustError::NotHurwitz {
                max_real_part: alpha,
            });
        }
        let a_inv = a.partial_piv_lu().inverse();
        let bi = bialternate_sum(a);
        let bi_inv = if bi.nrows() > 0 {
            bi.partial_piv_lu().inverse()
        } else {
            bi.clone()
        };
        Ok(Self {
            a: a.to_owned(),
            a_inv,
            bi_inv,
            scale: a.norm_max().max(f64::MIN_POSITIVE),
        })
    }

    /// The first crossings along `+B` and along `-B` (`None`: no crossing on that side).
    pub fn crossings(
        &self,
        b: MatRef<'_, f64>,
    ) -> Result<(Option<Crossing>, Option<Crossing>), RobustError> {
        self.crossings_of(b, false)
    }

    /// As [`RayContext::crossings`]; with `real_only` only the crossings through 0 (the
    /// `n x n` eigenproblem, not the `n(n-1)/2` one of the bialternate sum): the first of
    /// those is a point where the ray is not Hurwitz, not necessarily the first such point.
    pub fn crossings_of(
        &self,
        b: MatRef<'_, f64>,
        real_only: bool,
    ) -> Result<(Option<Crossing>, Option<Crossing>), RobustError> {
        let mut mu = eigenvalues((&self.a_inv * b * faer::Scale(-1.0)).as_ref(), "-A⁻¹B")?;
        if self.bi_inv.nrows() > 0 && !real_only {
            let bb = bialternate_sum(b);
            mu.extend(eigenvalues(
                (&self.bi_inv * &bb * faer::Scale(-1.0)).as_ref(),
                "-(2A⊙I)⁻¹(2B⊙I)",
            )?);
        }
        // A double μ (a pair ±jω gives λ+λ̄ twice) may split into a complex pair of
        // relative size sqrt(ε): accept it and let the eigenvalue check decide.
        let mut plus = Vec::new();
        let mut minus = Vec::new();
        for z in mu {
            if !(z.re.is_finite() && z.im.is_finite()) || z.re == 0.0 {
                continue;
            }
            if z.im.abs() > 1e-3 * z.re.abs() {
                continue;
            }
            if z.re > 0.0 {
                plus.push(1.0 / z.re);
            } else {
                minus.push(-1.0 / z.re);
            }
        }
        let up = self.first_real(b, plus, 1.0)?;
        let down = self.first_real(b, minus, -1.0)?;
        Ok((up, down))
    }

    fn first_real(
        &self,
        b: MatRef<'_, f64>,
        mut candidates: Vec<f64>,
        sign: f64,
    ) -> Result<Option<Crossing>, RobustError> {
        candidates.sort_by(f64::total_cmp);
        let b_scale = b.norm_max();
        for t in candidates {
            let m = &self.a + b * faer::Scale(sign * t);
            let ev = eigenvalues(m.as_ref(), "A + tB")?;
            let scale = self.scale + t * b_scale;
            if let Some(z) = ev.iter().min_by(|x, y| x.re.abs().total_cmp(&y.re.abs())) {
                if z.re.abs() <= 1e-6 * scale {
                    return Ok(Some(Crossing {
                        t,
                        omega: z.im.abs(),
                        residual: z.re.abs(),
                    }));
                }
            }
        }
        Ok(None)
    }
}

/// The first crossing of `A + t B`, `t > 0` (exact up to eigenvalue accuracy).
pub fn ray_crossing(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
) -> Result<Option<Crossing>, RobustError> {
    Ok(RayContext::new(a)?.crossings(b)?.0)
}

/// How the upper bound searches.
#[derive(Debug, Clone, PartialEq)]
pub struct UpperBoundOptions {
    /// Every vertex direction (`2^(q-1)` rays) when `q` is at most this.
    pub max_vertex_parameters: usize,
    /// Sign directions drawn when `q` is larger.
    pub samples: usize,
    /// Seed of the deterministic direction sample.
    pub seed: u64,
    /// Coordinate-refinement passes over every parameter.
    pub refinement_passes: usize,
    /// How many of the best directions are refined.
    pub refine_best: usize,
    /// Only crossings through 0 (much cheaper; what a search asks for when it expects the
    /// worst Δ to put a real eigenvalue at 0). The Δ found is still verified: if the ray was
    /// already unstable before it, `verification.holds` is false.
    pub real_crossings_only: bool,
}

impl Default for UpperBoundOptions {
    fn default() -> Self {
        Self {
            max_vertex_parameters: 12,
            samples: 512,
            seed: 18,
            refinement_passes: 2,
            refine_best: 3,
            real_crossings_only: false,
        }
    }
}

/// How the destabilizing Δ was checked, outside the search.
#[derive(Debug, Clone, PartialEq)]
pub struct DeltaVerification {
    /// `|Re λ|` of the eigenvalue of `A + E Δ F` closest to the axis (roundoff).
    pub axis_residual: f64,
    /// Largest real part at `(1 - 1e-6) Δ` (negative: the ray was stable just before).
    pub abscissa_inside: f64,
    /// Largest real part at `(1 + 1e-6) Δ` (>= about 0: unstable or on the axis).
    pub abscissa_outside: f64,
    /// The eigenvalue on the axis is within `1e-6 ‖A + EΔF‖_max` of it and `Δ` was stable
    /// just inside.
    pub holds: bool,
}

/// A Δ that puts an eigenvalue of `A + E Δ F` on the imaginary axis.
#[derive(Debug, Clone, PartialEq)]
pub struct DestabilizingDelta {
    /// `δ_i`, one per parameter; `max |δ_i|` is [`DestabilizingDelta::size`].
    pub delta: Vec<f64>,
    /// `max |δ_i|`: an upper bound on the stability margin `k*`.
    pub size: f64,
    /// `|Im λ|` of the eigenvalue on the axis (rad/s).
    pub critical_frequency: f64,
    /// The eigenvalue on the axis.
    pub eigenvalue: c64,
    /// Rays solved exactly (vertex or sampled directions plus refinement).
    pub rays: usize,
    /// `"vertices"` (every vertex direction) or `"sampled"`.
    pub search: &'static str,
    /// The eigenvalues of `A + E Δ F` recomputed at this Δ, independently of the search.
    pub verification: DeltaVerification,
}

/// The result of the search: a destabilizing Δ, or none along any ray tried (the two
/// outcomes a search can have, so not `#[non_exhaustive]`).
#[derive(Debug, Clone, PartialEq)]
pub enum UpperBound {
    /// A destabilizing Δ: its size bounds the margin from above.
    Found(DestabilizingDelta),
    /// No ray tried ever loses stability (the margin may be infinite).
    NoneFound {
        /// Rays searched.
        rays: usize,
    },
}

struct SplitMix(u64);
impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
}

/// Size `‖δ‖∞` of the first crossing along direction `d` (both signs), with the sign.
fn ray_size(
    ctx: &RayContext,
    problem: &RobustProblem,
    d: &[f64],
    rays: &mut usize,
    real_only: bool,
) -> Result<Option<(f64, f64, Crossing)>, RobustError> {
    let norm = d.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    if norm == 0.0 {
        return Ok(None);
    }
    *rays += 1;
    let b = problem.direction_matrix(d);
    let (up, down) = ctx.crossings_of(b.as_ref(), real_only)?;
    let best = match (up, down) {
        (Some(u), Some(w)) => {
            if u.t <= w.t {
                Some((1.0, u))
            } else {
                Some((-1.0, w))
            }
        }
        (Some(u), None) => Some((1.0, u)),
        (None, Some(w)) => Some((-1.0, w)),
        (None, None) => None,
    };
    Ok(best.map(|(s, c)| (c.t * norm, s, c)))
}

/// Searches for the smallest destabilizing Δ (see the module doc) and verifies it.
pub fn upper_bound(
    problem: &RobustProblem,
    options: &UpperBoundOptions,
) -> Result<UpperBound, RobustError> {
    let ctx = RayContext::new(problem.a())?;
    let q = problem.n_parameters();
    let mut rays = 0usize;
    let mut directions: Vec<Vec<f64>> = Vec::new();
    // 2^(q-1) rays; beyond 20 parameters that is never meant, so sample instead.
    let search = if q <= options.max_vertex_parameters.min(20) {
        for bits in 0..(1u64 << (q - 1)) {
            directions.push(
                (0..q)
                    .map(|i| {
                        if i > 0 && (bits >> (i - 1)) & 1 == 1 {
                            -1.0
                        } else {
                            1.0
                        }
                    })
                    .collect(),
            );
        }
        "vertices"
    } else {
        let mut rng = SplitMix(options.seed);
        for i in 0..q {
            let mut d = vec![0.0; q];
            d[i] = 1.0;
            directions.push(d);
        }
        for _ in 0..options.samples {
            let mut d = Vec::with_capacity(q);
            let mut word = rng.next();
            for i in 0..q {
                if i % 64 == 63 {
                    word = rng.next();
                }
                d.push(if word & 1 == 1 { 1.0 } else { -1.0 });
                word >>= 1;
            }
            directions.push(d);
        }
        "sampled"
    };
    let mut scored: Vec<(f64, Vec<f64>)> = Vec::new();
    for d in directions {
        if let Some((size, sign, _)) =
            ray_size(&ctx, problem, &d, &mut rays, options.real_crossings_only)?
        {
            scored.push((size, d.iter().map(|x| x * sign).collect()));
        }
    }
    scored.sort_by(|x, y| x.0.total_cmp(&y.0));
    scored.truncate(options.refine_best.max(1));
    let mut best: Option<(f64, Vec<f64>)> = None;
    for (mut size, mut d) in scored {
        for _ in 0..options.refinement_passes {
            for i in 0..q {
                // A coarse scan of the coordinate, then halving steps around the best.
                let mut values: Vec<f64> = (0..=8).map(|k| -1.0 + 0.25 * k as f64).collect();
                let mut step = 0.125;
                let mut level = 0;
                loop {
                    for v in values {
                        if v == d[i] {
                            continue;
                        }
                        let mut trial = d.clone();
                        trial[i] = v;
                        if let Some((s, sign, _)) = ray_size(
                            &ctx,
                            problem,
                            &trial,
                            &mut rays,
                            options.real_crossings_only,
                        )? {
                            if s < size {
                                size = s;
                                d = trial.iter().map(|x| x * sign).collect();
                            }
                        }
                    }
                    level += 1;
                    if level > 4 {
                        break;
                    }
                    values = vec![(d[i] - step).max(-1.0), (d[i] + step).min(1.0)];
                    step *= 0.5;
                }
            }
        }
        if best.as_ref().is_none_or(|b| size < b.0) {
            best = Some((size, d));
        }
    }
    let Some((_, d)) = best else {
        return Ok(UpperBound::NoneFound { rays });
    };
    // The final ray again, then polished by bisection on the spectral abscissa so the
    // eigenvalue sits on the axis to roundoff.
    let norm = d.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let unit: Vec<f64> = d.iter().map(|x| x / norm).collect();
    let b = problem.direction_matrix(&unit);
    let Some(crossing) = ctx.crossings_of(b.as_ref(), options.real_crossings_only)?.0 else {
        return Ok(UpperBound::NoneFound { rays });
    };
    let t = polish(problem, &unit, crossing.t)?;
    let delta: Vec<f64> = unit.iter().map(|x| x * t).collect();
    let m = problem.evaluate(&delta);
    let ev = eigenvalues(m.as_ref(), "A + EΔF")?;
    let eig = ev
        .iter()
        .copied()
        .min_by(|x, y| x.re.abs().total_cmp(&y.re.abs()))
        .unwrap_or(c64::new(f64::NAN, f64::NAN));
    let inside = spectral_abscissa(
        problem
            .evaluate(&delta.iter().map(|x| x * (1.0 - 1e-6)).collect::<Vec<_>>())
            .as_ref(),
    )?;
    let outside = spectral_abscissa(
        problem
            .evaluate(&delta.iter().map(|x| x * (1.0 + 1e-6)).collect::<Vec<_>>())
            .as_ref(),
    )?;
    let scale = m.norm_max();
    let holds = eig.re.abs() <= 1e-6 * scale && inside < 0.0;
    Ok(UpperBound::Found(DestabilizingDelta {
        size: t,
        critical_frequency: eig.im.abs(),
        eigenvalue: eig,
        delta,
        rays,
        search,
        verification: DeltaVerification {
            axis_residual: eig.re.abs(),
            abscissa_inside: inside,
            abscissa_outside: outside,
            holds,
        },
    }))
}

/// Bisection of `t ↦ α(A + t E diag(d) F)` near `t0` to put the crossing at roundoff.
fn polish(problem: &RobustProblem, d: &[f64], t0: f64) -> Result<f64, RobustError> {
    let alpha = |t: f64| -> Result<f64, RobustError> {
        let delta: Vec<f64> = d.iter().map(|x| x * t).collect();
        spectral_abscissa(problem.evaluate(&delta).as_ref())
    };
    let mut lo = t0 * (1.0 - 1e-6);
    let mut hi = t0 * (1.0 + 1e-6);
    if !(alpha(lo)? < 0.0 && alpha(hi)? >= 0.0) {
        return Ok(t0);
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if alpha(mid)? < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(hi)
}

/// `‖G‖∞` of `G(s) = C (sI - A)^{-1} B` (Hurwitz `A`), bracketed.
#[derive(Debug, Clone, PartialEq)]
pub struct HinfNorm {
    /// `max σ(G(jω))` at the best frequency found: a value attained.
    pub lower: f64,
    /// A `γ` whose Hamiltonian has no imaginary eigenvalue: `‖G‖∞ < upper`.
    pub upper: f64,
    /// The frequency of `lower` (rad/s).
    pub peak_frequency: f64,
    /// Rounds of the `γ` search (Hamiltonian crossing checks), at most 60.
    pub iterations: usize,
    /// `H(upper)` was checked to have no imaginary eigenvalue (else `upper` is only the
    /// iteration's estimate).
    pub certified: bool,
}

fn sigma_max_at(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    omega: f64,
) -> Result<f64, RobustError> {
    let g = crate::mu::frequency_response(a, b, c, omega);
    let s = g
        .singular_values()
        .map_err(|_| RobustError::Eigen { what: "σ(G(jω))" })?;
    Ok(s.first().copied().unwrap_or(0.0))
}

/// Boyd–Balakrishnan: from the best `γ` found, the imaginary eigenvalues `jω` of
/// `H(γ) = [A, BB'/γ; -C'C/γ, -A']` bound the intervals where `σ_max(G(jω)) > γ`; their
/// midpoints give the next `γ`. Stops when `H((1 + 2 tol) γ)` has no imaginary eigenvalue.
pub fn hinf_norm(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    tolerance: f64,
) -> Result<HinfNorm, RobustError> {
    if tolerance.is_nan() || tolerance <= 0.0 || tolerance >= 1.0 {
        return Err(RobustError::InvalidOption {
            name: "tolerance",
            value: tolerance,
            why: "the relative tolerance must lie in (0, 1)",
        });
    }
    let alpha = spectral_abscissa(a)?;
    if alpha.is_nan() || alpha >= 0.0 {
        return Err(RobustError::NotHurwitz {
            max_real_part: alpha,
        });
    }
    // Start: ω = 0 and the poles' frequencies |λ| (the usual initial test points).
    let mut best = (sigma_max_at(a, b, c, 0.0)?, 0.0);
    for z in eigenvalues(a, "A")? {
        let w = if z.im.abs() > 0.0 {
            z.re.hypot(z.im)
        } else {
            z.re.abs()
        };
        let s = sigma_max_at(a, b, c, w)?;
        if s > best.0 {
            best = (s, w);
        }
    }
    if best.0 == 0.0 {
        return Ok(HinfNorm {
            lower: 0.0,
            upper: 0.0,
            peak_frequency: 0.0,
            iterations: 0,
            certified: true,
        });
    }
    let bb = b * b.transpose();
    let cc = c.transpose() * c;
    // At a peak the Hamiltonian just above it has eigenvalues within roundoff of the axis
    // (a tangency, typical at ω = 0); the slack then grows tenfold, up to 1e-3, before the
    // norm is reported uncertified.
    let mut slack = 2.0 * tolerance;
    for iteration in 1..=60 {
        let gamma = (1.0 + slack) * best.0;
        let mut omegas = crate::mu::crossing_frequencies(a, bb.as_ref(), cc.as_ref(), gamma)?;
        let scale = omegas.last().copied().unwrap_or(0.0).max(1.0);
        omegas.dedup_by(|x, y| (*x - *y).abs() <= 1e-10 * scale);
        if omegas.is_empty() {
            return Ok(HinfNorm {
                lower: best.0,
                upper: gamma,
                peak_frequency: best.1,
                iterations: iteration,
                certified: true,
            });
        }
        let mut improved = false;
        let mut candidates: Vec<f64> = omegas.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
        if omegas.len() == 1 {
            candidates.push(omegas[0]);
        }
        for w in candidates {
            let s = sigma_max_at(a, b, c, w)?;
            if s > best.0 {
                best = (s, w);
                improved = true;
            }
        }
        if !improved && slack < 1e-3 {
            slack *= 10.0;
            continue;
        }
        if !improved {
            return Ok(HinfNorm {
                lower: best.0,
                upper: gamma,
                peak_frequency: best.1,
                iterations: iteration,
                certified: false,
            });
        }
    }
    Ok(HinfNorm {
        lower: best.0,
        upper: (1.0 + slack) * best.0,
        peak_frequency: best.1,
        iterations: 60,
        certified: false,
    })
}
