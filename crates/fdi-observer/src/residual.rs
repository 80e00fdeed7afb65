//! The observer-based residual generator of thesis Theorem 1.
//!
//! Luenberger observer (3.4) `x̂' = A x̂ + B u + L (y - C x̂)` with `L = (A + αI) C⁺` (3.6), and
//! residual (3.7) `r = α B⁺ C⁺ e`, `e = y - C x̂`. Because `C` has full column rank
//! (Assumption 3.1), `C⁺C = I` and the observer's state matrix is exactly `A - LC = -αI`, so
//! the estimation error obeys `ė_x = -α e_x + B f_a` and, with `x̂(0) = x(0)`,
//! `r(t) = α ∫₀ᵗ e^{-α(t-τ)} f_a(τ) dτ`: each residual channel is its actuator's fault,
//! low-pass filtered at `α` rad/s.
//!
//! ## Discretization
//! Measurements arrive every `h` seconds. Between samples the observer is integrated exactly
//! (its state matrix is the scalar `-α`), with the commanded input held (it is held: the
//! plant receives it through a zero-order hold) and the measurement interpolated linearly
//! between the two samples (first-order hold). The only approximation is that interpolation:
//! its error is `O(h²‖ÿ‖)`, and it vanishes when `y` is affine over the step.
//!
//! ## `B⁺` and which channels to monitor
//! Appendix B's `B0` is not usable as a whole: its engine columns are of size `1e-8` and two
//! of its singular values are zero to working precision (measured: σ = 4.88, 0.252, 0.205,
//! 1.89e-3, 6.6e-8, 1.07e-8, ~0, ~0), so `B⁺` does not exist as a left inverse. Even the four
//! surfaces have `cond(B_S) = 2.6e3`, because the elevator and stabilizer columns are nearly
//! parallel (both act on `q` and `alpha` in the ratio ~50:1); their residuals amplify
//! measurement noise by `‖B_S⁺‖ = 530`. The aileron and rudder pair has `cond = 1.23` and
//! `‖B_S⁺‖ = 4.9`. So the generator computes residuals for **user-selected channels** `S`
//! (`r_S = α B_S⁺ C⁺ e`, exact left inverse, `B_S⁺ B_S = I`: perfect isolation among the
//! selected channels); faults on unselected inputs leak in as `B_S⁺ B_j f_j` (negligible for
//! the engines). An optional truncated SVD pseudo-inverse ([`InputInverse::Truncated`]) trades
//! isolation (`B_S⁺ B_S` becomes a projector) for noise gain. The condition numbers are in the
//! [`ResidualReport`]; `cargo test -p fdi-observer --test integration appendix_b::` prints and checks them.

use crate::linalg::{pseudo_inverse, Columns, Dense, PseudoInverse, SparseRows};
use crate::FdiError;
use faer::MatRef;
use serde::Serialize;

/// How `B_S⁺` is formed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum InputInverse {
    /// The exact left inverse; refused when `cond(B_S) > max_condition`.
    Exact {
        /// Largest `σ_max / σ_min` of `B_S` accepted (default 1e6).
        max_condition: f64,
    },
    /// SVD pseudo-inverse dropping singular values below `relative_tolerance * σ_max`.
    Truncated {
        /// Relative cut-off in `[0, 1)`.
        relative_tolerance: f64,
    },
}

impl Default for InputInverse {
    fn default() -> Self {
        InputInverse::Exact { max_condition: 1e6 }
    }
}

/// What to build: `α` and the monitored input channels.
#[derive(Debug, Clone, PartialEq)]
pub struct ResidualDesign {
    /// `α > 0` of (3.6)-(3.7), rad/s: the residual is the fault low-passed at `α`.
    pub alpha: f64,
    /// Input indices (0-based) that get a residual, e.g. `[1, 2]` for aileron and rudder.
    pub channels: Vec<usize>,
    /// How `B_S⁺` of (3.7) is formed.
    pub inverse: InputInverse,
}

/// The numbers behind the design, for the report and the docs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResidualReport {
    /// `α` of (3.6)-(3.7), rad/s.
    pub alpha: f64,
    /// Monitored input indices `S` (0-based), in residual order.
    pub channels: Vec<usize>,
    /// Singular values of `C`, largest first.
    pub c_singular_values: Vec<f64>,
    /// `cond(C) = σ_max / σ_min`.
    pub c_condition: f64,
    /// Singular values of the whole `B` (all inputs), largest first.
    pub b_singular_values: Vec<f64>,
    /// `cond(B)` over all inputs (infinite if `B` is column-rank deficient).
    pub b_condition: f64,
    /// Singular values of `B_S` (selected columns).
    pub selected_singular_values: Vec<f64>,
    /// `cond(B_S)` over all its singular values.
    pub selected_condition: f64,
    /// Singular values actually inverted, and the condition number of that inverse.
    pub rank_used: usize,
    /// `σ_max / σ_rank_used` of `B_S`: the condition of the inverse in use (equal to
    /// `selected_condition` for [`InputInverse::Exact`]).
    pub condition_used: f64,
    /// `‖α B_S⁺ C⁺‖₂`-like noise gain: the largest row 2-norm of the map `e -> r`.
    pub noise_gain: f64,
}

/// Theorem 1's observer and residual, stepped at a fixed sample time.
#[derive(Debug, Clone)]
pub struct ResidualGenerator {
    alpha: f64,
    channels: Vec<usize>,
    n: usize,
    p: usize,
    m: usize,
    c: SparseRows,
    c_pinv: SparseRows,
    b: Columns,
    /// `L = (A + αI) C⁺`, `n x p`.
    l: Columns,
    /// `α B_S⁺ C⁺`, `k x p`: maps `e` to `r`.
    residual_map: Columns,
    /// The sample time of the last step and the step's coefficients `e^{-αh}`, `φ1`, `ψ`
    /// for it: the loop steps with one `h`, so they are computed once.
    step: Option<(f64, [f64; 3])>,
    report: ResidualReport,
    xhat: Vec<f64>,
    y_prev: Vec<f64>,
    initialized: bool,
    scratch_n: Vec<f64>,
    scratch_n2: Vec<f64>,
    scratch_p: Vec<f64>,
}

fn shape(what: &'static str, m: MatRef<'_, f64>, rows: usize, cols: usize) -> Result<(), FdiError> {
    if m.nrows() != rows || m.ncols() != cols {
        return Err(FdiError::Shape {
            what,
            rows: m.nrows(),
            cols: m.ncols(),
            expected_rows: rows,
            expected_cols: cols,
        });
    }
    Ok(())
}

fn finite(what: &'static str, m: MatRef<'_, f64>) -> Result<(), FdiError> {
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            if !m[(i, j)].is_finite() {
                return Err(FdiError::NonFinite {
                    what,
                    row: i + 1,
                    col: j + 1,
                });
            }
        }
    }
    Ok(())
}

impl ResidualGenerator {
    /// Builds the observer and residual of Theorem 1 for `xdot = Ax + Bu`, `y = Cx`.
    ///
    /// Errors: shapes, NaN, `α <= 0`, `C` without full column rank (Assumption 3.1), a bad
    /// channel list, or `B_S` too badly conditioned for [`InputInverse::Exact`].
    pub fn new(
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        c: MatRef<'_, f64>,
        design: &ResidualDesign,
    ) -> Result<Self, FdiError> {
        let n = a.nrows();
        shape("A", a, n, n)?;
        shape("B", b, n, b.ncols())?;
        shape("C", c, c.nrows(), n)?;
        finite("A", a)?;
        finite("B", b)?;
        finite("C", c)?;
        let m = b.ncols();
        let p = c.nrows();
        if !(design.alpha.is_finite() && design.alpha > 0.0) {
            return Err(FdiError::InvalidParameter {
                name: "alpha".into(),
                value: design.alpha,
                reason: "must be a positive number (rad/s)".into(),
            });
        }
        if design.channels.is_empty() {
            return Err(FdiError::NoChannels);
        }
        for (k, &ch) in design.channels.iter().enumerate() {
            if ch >= m {
                return Err(FdiError::NoSuchInput {
                    input: ch,
                    inputs: m,
                });
            }
            if design.channels[..k].contains(&ch) {
                return Err(FdiError::DuplicateChannel { input: ch });
            }
        }
        let c_d = Dense::from_faer(c);
        let c_p = pseudo_inverse(&c_d, 0.0).ok_or(FdiError::NumericalFailure {
            what: "the SVD of C",
        })?;
        let c_rank_tol = 1e-12 * (p.max(n) as f64);
        let c_smax = c_p.singular_values.first().copied().unwrap_or(0.0);
        let c_smin = if p >= n {
            c_p.singular_values.get(n - 1).copied().unwrap_or(0.0)
        } else {
            0.0
        };
        if p < n || c_smin <= c_rank_tol * c_smax {
            let rank = c_p
                .singular_values
                .iter()
                .filter(|&&s| s > c_rank_tol * c_smax)
                .count();
            return Err(FdiError::CNotFullColumnRank {
                rows: p,
                cols: n,
                rank,
                sigma_min: c_smin,
                sigma_max: c_smax,
            });
        }
        let b_d = Dense::from_faer(b);
        let b_all = pseudo_inverse(&b_d, 0.0).ok_or(FdiError::NumericalFailure {
            what: "the SVD of B",
        })?;
        let b_s = b_d.select_columns(&design.channels);
        let (bs_inv, sel): (PseudoInverse, PseudoInverse) = {
            let full = pseudo_inverse(&b_s, 0.0).ok_or(FdiError::NumericalFailure {
                what: "the SVD of B_S",
            })?;
            match design.inverse {
                InputInverse::Exact { max_condition } => {
                    if full.condition.is_nan()
                        || full.condition > max_condition
                        || full.rank < design.channels.len()
                    {
                        return Err(FdiError::InputsIllConditioned {
                            channels: design.channels.clone(),
                            condition: full.condition,
                            limit: max_condition,
                            singular_values: full.singular_values.clone(),
                        });
                    }
                    (full.clone(), full)
                }
                InputInverse::Truncated { relative_tolerance } => {
                    if !(relative_tolerance.is_finite() && (0.0..1.0).contains(&relative_tolerance))
                    {
                        return Err(FdiError::InvalidParameter {
                            name: "relative_tolerance".into(),
                            value: relative_tolerance,
                            reason: "must be in [0, 1)".into(),
                        });
                    }
                    let t = pseudo_inverse(&b_s, relative_tolerance).ok_or(
                        FdiError::NumericalFailure {
                            what: "the SVD of B_S",
                        },
                    )?;
                    (t, full)
                }
            }
        };
        let a_d = Dense::from_faer(a);
        let mut a_alpha = a_d.clone();
        for i in 0..n {
            a_alpha.set(i, i, a_alpha.at(i, i) + design.alpha);
        }
        let l = a_alpha.matmul(&c_p.matrix);
        let residual_map = bs_inv.matrix.matmul(&c_p.matrix).scaled(design.alpha);
        let noise_gain = (0..residual_map.rows)
            .map(|i| {
                (0..residual_map.cols)
                    .map(|j| residual_map.at(i, j).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .fold(0.0, f64::max);
        let report = ResidualReport {
            alpha: design.alpha,
            channels: design.channels.clone(),
            c_condition: c_p.condition,
            c_singular_values: c_p.singular_values.clone(),
            b_singular_values: b_all.singular_values.clone(),
            b_condition: if b_all.singular_values.len() < m {
                f64::INFINITY
            } else {
                b_all.condition
            },
            selected_singular_values: sel.singular_values.clone(),
            selected_condition: sel.condition,
            rank_used: bs_inv.rank,
            condition_used: bs_inv.condition_used,
            noise_gain,
        };
        Ok(Self {
            alpha: design.alpha,
            channels: design.channels.clone(),
            n,
            p,
            m,
            c: c_d.sparse_rows(),
            c_pinv: c_p.matrix.sparse_rows(),
            b: b_d.columns(),
            l: l.columns(),
            residual_map: residual_map.columns(),
            step: None,
            report,
            xhat: vec![0.0; n],
            y_prev: vec![0.0; p],
            initialized: false,
            scratch_n: vec![0.0; n],
            scratch_n2: vec![0.0; n],
            scratch_p: vec![0.0; p],
        })
    }

    /// The singular values, condition numbers and noise gain of this design.
    pub fn report(&self) -> &ResidualReport {
        &self.report
    }

    /// `α` of (3.6)-(3.7), rad/s.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// Monitored input indices, in residual order.
    pub fn channels(&self) -> &[usize] {
        &self.channels
    }

    /// Measured outputs `p` (rows of `C`).
    pub fn output_dim(&self) -> usize {
        self.p
    }

    /// Plant inputs `m` (columns of `B`).
    pub fn input_dim(&self) -> usize {
        self.m
    }

    /// States `n`.
    pub fn state_dim(&self) -> usize {
        self.n
    }

    /// The observer's state estimate `x̂`.
    pub fn estimate(&self) -> &[f64] {
        &self.xhat
    }

    /// `x = C⁺ y` (Assumption 3.1): the measured state.
    pub fn measured_state(&self, y: &[f64], x: &mut [f64]) {
        self.c_pinv.mul_vec(y, x);
    }

    /// Starts the observer at `x̂(0) = C⁺ y(0)` (Theorem 1's `x̂(0) = x(0)`) and writes
    /// `r(0)` (zero up to the projection of `y(0)` off the range of `C`).
    pub fn start(&mut self, y0: &[f64], r: &mut [f64]) {
        self.c_pinv.mul_vec(y0, &mut self.xhat);
        self.y_prev.copy_from_slice(y0);
        self.initialized = true;
        self.residual(y0, r);
    }

    /// Advances the observer by `h` seconds (input `u` held over the step, `y` interpolated
    /// linearly from the previous sample to `y`) and writes the residual at the new sample.
    /// The first call after construction (or [`Self::reset`]) acts as [`Self::start`].
    pub fn update(&mut self, h: f64, u: &[f64], y: &[f64], r: &mut [f64]) {
        if !self.initialized {
            self.start(y, r);
            return;
        }
        let [decay, phi1, psi] = match self.step {
            Some((last, coefficients)) if last == h => coefficients,
            _ => {
                let coefficients = step_coefficients(self.alpha, h);
                self.step = Some((h, coefficients));
                coefficients
            }
        };
        // The forcing B u + L y(s) with y linear over the step: φ1 (B u + L y_k) +
        // ψ L (y_{k+1} - y_k) / h = φ1 B u + L (φ1 y_k + ψ (y_{k+1} - y_k) / h), one product
        // by L.
        let slope = psi / h;
        for (d, (a, b)) in self.scratch_p.iter_mut().zip(y.iter().zip(&self.y_prev)) {
            *d = phi1 * b + slope * (a - b);
        }
        self.b.mul_vec(u, &mut self.scratch_n);
        self.l.mul_vec(&self.scratch_p, &mut self.scratch_n2);
        for i in 0..self.n {
            self.xhat[i] = decay * self.xhat[i] + phi1 * self.scratch_n[i] + self.scratch_n2[i];
        }
        self.y_prev.copy_from_slice(y);
        self.residual(y, r);
    }

    /// `r = α B_S⁺ C⁺ (y - C x̂)` at the current estimate.
    pub fn residual(&mut self, y: &[f64], r: &mut [f64]) {
        self.c.mul_vec(&self.xhat, &mut self.scratch_p);
        for (e, yi) in self.scratch_p.iter_mut().zip(y) {
            *e = yi - *e;
        }
        self.residual_map.mul_vec(&self.scratch_p, r);
    }

    /// `e = y - C x̂` at the last [`Self::residual`] (or update): what the sensor-isolation
    /// bank reads ([`crate::isolation::SensorIsolator::update`]).
    pub fn output_error(&self) -> &[f64] {
        &self.scratch_p
    }

    /// Whether `C` is the identity (every state measured by its own output), what the
    /// sensor-isolation bank needs.
    pub fn measures_states_directly(&self) -> bool {
        self.p == self.n
            && (0..self.p).all(|i| {
                let mut e = vec![0.0; self.n];
                e[i] = 1.0;
                let mut y = vec![0.0; self.p];
                self.c.mul_vec(&e, &mut y);
                y.iter()
                    .enumerate()
                    .all(|(j, v)| *v == if i == j { 1.0 } else { 0.0 })
            })
    }

    /// The map `α B_S⁺ C⁺` from `e` to the residual, row `k` for channel `k` (the design
    /// figures read it).
    pub fn residual_rows(&self) -> Vec<Vec<f64>> {
        (0..self.channels.len())
            .map(|k| {
                let mut row = vec![0.0; self.p];
                for (j, r) in row.iter_mut().enumerate() {
                    let mut e = vec![0.0; self.p];
                    e[j] = 1.0;
                    let mut out = vec![0.0; self.channels.len()];
                    self.residual_map.mul_vec(&e, &mut out);
                    *r = out[k];
                }
                row
            })
            .collect()
    }

    /// Forgets the estimate; the next [`Self::update`] restarts from `C⁺ y`.
    pub fn reset(&mut self) {
        self.initialized = false;
    }
}

/// `e^{-αh}`, `φ1 = ∫₀ʰ e^{-α(h-s)} ds` and `ψ = ∫₀ʰ e^{-α(h-s)} s ds` of one step of the
/// observer with its forcing linear over the step.
fn step_coefficients(alpha: f64, h: f64) -> [f64; 3] {
    let ah = alpha * h;
    let decay = (-ah).exp();
    let one_minus = -(-ah).exp_m1();
    let phi1 = one_minus / alpha;
    // ψ = h φ1 - (1 - e^{-αh}(1 + αh)) / α²
    let psi = h * phi1 - (one_minus - ah * decay) / (alpha * alpha);
    [decay, phi1, psi]
}
