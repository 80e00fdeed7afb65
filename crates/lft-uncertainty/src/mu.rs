//! A certified lower bound on the robust stability margin from a frequency-domain
//! structured singular value bound: `μ(G(jω)) <= σ̄(D_ω G(jω) D_ω⁻¹)` with `G = F(sI - A)⁻¹E`
//! and `D_ω` positive diagonal (one entry per column of `E`), which is valid for the real
//! scalars of `Δ = diag(δ_i I_ri)` (a diagonal `D` commutes with every such Δ, repeated or
//! not). If `σ̄(D G(jω) D⁻¹) < γ` for every `ω >= 0` (each frequency with its own `D`), then
//! `det(I - G(jω)Δ) ≠ 0` for every Δ of the box `|δ_i| <= 1/γ` and every `ω`, so no
//! eigenvalue of `A + EΔF` reaches the imaginary axis and the loop, stable at Δ = 0, stays
//! stable: `k* >= 1/γ`.
//!
//! The covering argument between frequencies: for one `D`, the frequencies where some
//! singular value of `D G(jω) D⁻¹` equals `γ` are the imaginary eigenvalues `jω` of the
//! Hamiltonian `[A, BB'/γ; -C'C/γ, -A']` of the scaled system (`B = ED⁻¹`, `C = DF`). Between
//! two consecutive such frequencies no singular value crosses `γ`, so if `σ̄ < γ` at a
//! grid point `ω_j`, it is below `γ` on the whole open interval between the crossings that
//! surround `ω_j`. [`mu_bound`] computes those intervals for a grid of frequencies, each
//! with its optimized `D`, and adds frequencies where the intervals leave a gap until they
//! cover `[0, ∞)`. Eigenvalues within `1e-8 ‖H‖_max` of the axis count as crossings (the
//! side that makes intervals smaller).
//!
//! `D` at one frequency: Osborne's balancing of `G(jω)` (which minimizes the Frobenius norm
//! of `DGD⁻¹`), then descent on `σ̄` along its gradient in `log d`,
//! `∂σ̄/∂log d_i = σ̄ (|u_i|² - |v_i|²)` (`u`, `v` the top singular vectors). A poor `D`
//! only loosens the bound; it cannot make it wrong.

use crate::robust::{eigenvalues, RobustError, RobustProblem};
use faer::linalg::solvers::Solve;
use faer::{c64, Mat, MatRef};

/// Options of [`mu_bound`].
#[derive(Debug, Clone, PartialEq)]
pub struct MuOptions {
    /// Log-spaced grid points between `0.1 min|λ(A)|` and `10 max|λ(A)|` (plus `ω = 0` and
    /// the poles' frequencies).
    pub grid_points: usize,
    /// At most this many frequencies in all (grid and added ones).
    pub max_frequencies: usize,
    /// `γ` is set this fraction above the largest `σ̄` found.
    pub relative_gap: f64,
    /// Descent steps of the `D` optimization per frequency.
    pub descent_steps: usize,
}

impl Default for MuOptions {
    fn default() -> Self {
        Self {
            grid_points: 48,
            max_frequencies: 600,
            relative_gap: 5e-4,
            descent_steps: 40,
        }
    }
}

/// The result of [`mu_bound`].
#[derive(Debug, Clone, PartialEq)]
pub struct MuBound {
    /// `1/γ` when `covered`: a certified lower bound on `k*` (0 otherwise).
    pub lower: f64,
    /// The `γ` the intervals were certified at.
    pub gamma: f64,
    /// The largest `σ̄(D G D⁻¹)` over the frequencies evaluated, and where.
    pub peak: f64,
    /// The frequency `ω` (rad/s) of `peak`.
    pub peak_frequency: f64,
    /// Frequencies evaluated (each with its own `D` and Hamiltonian).
    pub frequencies: usize,
    /// The crossing-free intervals cover `[0, ∞)`.
    pub covered: bool,
}

/// `G(jω) = F (jωI - A)⁻¹ E`.
pub(crate) fn frequency_response(
    a: MatRef<'_, f64>,
    e: MatRef<'_, f64>,
    f: MatRef<'_, f64>,
    omega: f64,
) -> Mat<c64> {
    let n = a.nrows();
    let m = Mat::<c64>::from_fn(n, n, |i, j| {
        c64::new(-a[(i, j)], if i == j { omega } else { 0.0 })
    });
    let ec = Mat::<c64>::from_fn(n, e.ncols(), |i, j| c64::new(e[(i, j)], 0.0));
    let x = m.partial_piv_lu().solve(&ec);
    let fc = Mat::<c64>::from_fn(f.nrows(), n, |i, j| c64::new(f[(i, j)], 0.0));
    fc * x
}

/// `σ̄(D G D⁻¹)` with its top singular vectors' squared moduli `(|u_i|², |v_i|²)`.
fn scaled_top(g: &Mat<c64>, d: &[f64]) -> Result<(f64, Vec<f64>, Vec<f64>), RobustError> {
    let m = g.nrows();
    let s = Mat::<c64>::from_fn(m, m, |i, j| g[(i, j)] * (d[i] / d[j]));
    let svd = s.svd().map_err(|_| RobustError::Eigen {
        what: "σ(DGD⁻¹)"
    })?;
    let sigma = svd.S().column_vector()[0].re;
    let u = (0..m).map(|i| svd.U()[(i, 0)].norm_sqr()).collect();
    let v = (0..m).map(|i| svd.V()[(i, 0)].norm_sqr()).collect();
    Ok((sigma, u, v))
}

/// The diagonal scaling of one frequency and the `σ̄` it gives.
fn optimize_scaling(g: &Mat<c64>, steps: usize) -> Result<(Vec<f64>, f64), RobustError> {
    let m = g.nrows();
    let mut d = vec![1.0; m];
    // Osborne: equal off-diagonal row and column norms of D G D⁻¹.
    for _ in 0..12 {
        for i in 0..m {
            let (mut r, mut c) = (0.0, 0.0);
            for j in (0..m).filter(|&j| j != i) {
                r += (g[(i, j)] * (d[i] / d[j])).norm_sqr();
                c += (g[(j, i)] * (d[j] / d[i])).norm_sqr();
            }
            if r > 0.0 && c > 0.0 && (c / r).is_finite() {
                d[i] *= (c / r).sqrt().sqrt();
            }
        }
    }
    let (mut sigma, mut u, mut v) = scaled_top(g, &d)?;
    let mut step = 0.5;
    for _ in 0..steps {
        let grad: Vec<f64> = (0..m).map(|i| u[i] - v[i]).collect();
        let norm = grad.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm.is_nan() || norm <= 1e-12 {
            break;
        }
        let mut improved = false;
        while step > 1e-6 {
            let trial: Vec<f64> = (0..m)
                .map(|i| d[i] * (-step * grad[i] / norm).exp())
                .collect();
            let (s, tu, tv) = scaled_top(g, &trial)?;
            if s < sigma {
                (d, sigma, u, v) = (trial, s, tu, tv);
                improved = true;
                step *= 1.5;
                break;
            }
            step *= 0.5;
        }
        if !improved {
            break;
        }
    }
    Ok((d, sigma))
}

/// The frequencies `ω >= 0` where a singular value of `C(jωI - A)⁻¹B` equals `γ`: the
/// imaginary eigenvalues of the Hamiltonian `[A, R; -Q, -A']` (`R = BB'/γ`, `Q = C'C/γ`),
/// within `1e-8 ‖H‖_max` of the axis. `H` is first balanced by the symplectic similarity
/// `diag(τI, I/τ)`, `τ⁴ = ‖R‖/‖Q‖`, which keeps its eigenvalues and makes `‖H‖` (and so the
/// tolerance) `max(‖A‖, (‖R‖‖Q‖)^{1/2})` instead of `max(‖A‖, ‖R‖, ‖Q‖)`.
pub(crate) fn crossing_frequencies(
    a: MatRef<'_, f64>,
    bb: MatRef<'_, f64>,
    cc: MatRef<'_, f64>,
    gamma: f64,
) -> Result<Vec<f64>, RobustError> {
    let n = a.nrows();
    let (r, q) = (bb.norm_max() / gamma, cc.norm_max() / gamma);
    let tau2 = if r > 0.0 && q > 0.0 && (r / q).is_finite() {
        (r / q).sqrt()
    } else {
        1.0
    };
    let h = Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, true) => a[(i, j)],
        (true, false) => bb[(i, j - n)] / (gamma * tau2),
        (false, true) => -cc[(i - n, j)] * tau2 / gamma,
        (false, false) => -a[(j - n, i - n)],
    });
    let scale = h.norm_max();
    let mut omegas: Vec<f64> = eigenvalues(h.as_ref(), "the Hamiltonian")?
        .iter()
        .filter(|z| z.re.abs() <= 1e-8 * scale)
        .map(|z| z.im.abs())
        .collect();
    omegas.sort_by(f64::total_cmp);
    Ok(omegas)
}

/// One evaluated frequency: its `σ̄`, its `D`, and the crossing-free interval around it at
/// the `γ` it was checked at.
struct Point {
    omega: f64,
    sigma: f64,
    d: Vec<f64>,
    interval: Option<(f64, f64)>,
    /// The `γ` of the last [`Point::certify`] (a point is checked once per `γ`).
    checked_at: Option<f64>,
}

impl Point {
    fn new(problem: &RobustProblem, omega: f64, steps: usize) -> Result<Self, RobustError> {
        let g = frequency_response(problem.a(), problem.e(), problem.f(), omega);
        let (d, sigma) = optimize_scaling(&g, steps)?;
        Ok(Self {
            omega,
            sigma,
            d,
            interval: None,
            checked_at: None,
        })
    }

    /// The open interval around `ω` free of crossings at `γ > σ̄` (`lo < 0` when it reaches
    /// down to 0 inclusive).
    fn certify(&mut self, problem: &RobustProblem, gamma: f64) -> Result<(), RobustError> {
        let (n, m) = (problem.n_states(), problem.e().ncols());
        let b = Mat::from_fn(n, m, |i, j| problem.e()[(i, j)] / self.d[j]);
        let c = Mat::from_fn(m, n, |i, j| problem.f()[(i, j)] * self.d[i]);
        let crossings = crossing_frequencies(
            problem.a(),
            (&b * b.transpose()).as_ref(),
            (c.transpose() * &c).as_ref(),
            gamma,
        )?;
        let below = crossings
            .iter()
            .copied()
            .filter(|&w| w <= self.omega)
            .fold(-1.0, f64::max);
        let above = crossings
            .iter()
            .copied()
            .filter(|&w| w > self.omega)
            .fold(f64::INFINITY, f64::min);
        // A crossing at ω itself (σ̄ within roundoff of γ) leaves no interval; `below < 0`
        // (no crossing under ω) makes the interval include ω = 0.
        self.interval = (below < self.omega).then_some((below, above));
        self.checked_at = Some(gamma);
        Ok(())
    }
}

/// The grid: 0, the poles' frequencies, and log-spaced points around them.
fn initial_grid(problem: &RobustProblem, points: usize) -> Result<Vec<f64>, RobustError> {
    let poles = eigenvalues(problem.a(), "A")?;
    let mags: Vec<f64> = poles
        .iter()
        .map(|z| z.norm())
        .filter(|&r| r > 0.0)
        .collect();
    let lo = mags.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = mags.iter().copied().fold(0.0, f64::max);
    let mut grid = vec![0.0];
    if lo.is_finite() && hi > 0.0 {
        let (l0, l1) = ((0.1 * lo).log10(), (10.0 * hi).log10());
        for i in 0..points {
            grid.push(10f64.powf(l0 + (l1 - l0) * i as f64 / (points.max(2) - 1) as f64));
        }
    }
    grid.extend(poles.iter().map(|z| z.im.abs()).filter(|&w| w > 0.0));
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    Ok(grid)
}

/// `r` such that the union of the points' intervals covers `[0, r)` (0 when `ω = 0` is not
/// covered). The intervals are open; `lo < 0` means one reaches down to 0 inclusive.
fn covered_reach(points: &[Point]) -> f64 {
    let intervals: Vec<(f64, f64)> = points.iter().filter_map(|p| p.interval).collect();
    let mut reach = intervals
        .iter()
        .filter(|iv| iv.0 < 0.0)
        .fold(0.0, |r: f64, iv| r.max(iv.1));
    loop {
        let next = intervals
            .iter()
            .filter(|iv| iv.0 < reach)
            .fold(reach, |r: f64, iv| r.max(iv.1));
        if next <= reach {
            return reach;
        }
        reach = next;
    }
}

/// The certified lower bound `k* >= 1/γ` (see the module documentation). A nominal `A`
/// that is not Hurwitz is an error.
pub fn mu_bound(problem: &RobustProblem, options: &MuOptions) -> Result<MuBound, RobustError> {
    let alpha = crate::robust::spectral_abscissa(problem.a())?;
    if alpha.is_nan() || alpha >= 0.0 {
        return Err(RobustError::NotHurwitz {
            max_real_part: alpha,
        });
    }
    let mut points = Vec::new();
    for w in initial_grid(problem, options.grid_points)? {
        points.push(Point::new(problem, w, options.descent_steps)?);
    }
    let peak_of = |points: &[Point]| {
        points.iter().fold((0.0f64, 0.0), |best, p| {
            if p.sigma > best.0 {
                (p.sigma, p.omega)
            } else {
                best
            }
        })
    };
    let (mut peak, mut peak_frequency) = peak_of(&points);
    if peak == 0.0 {
        return Ok(MuBound {
            lower: f64::INFINITY,
            gamma: 0.0,
            peak,
            peak_frequency,
            frequencies: points.len(),
            covered: true,
        });
    }
    let mut gamma = peak * (1.0 + options.relative_gap);
    loop {
        for p in points.iter_mut().filter(|p| p.interval.is_none()) {
            if p.sigma < gamma && p.checked_at != Some(gamma) {
                p.certify(problem, gamma)?;
            }
        }
        let reach = covered_reach(&points);
        if reach == f64::INFINITY {
            return Ok(MuBound {
                lower: 1.0 / gamma,
                gamma,
                peak,
                peak_frequency,
                frequencies: points.len(),
                covered: true,
            });
        }
        let uncovered = |gamma: f64, points: &[Point]| MuBound {
            lower: 0.0,
            gamma,
            peak,
            peak_frequency,
            frequencies: points.len(),
            covered: false,
        };
        if points.len() >= options.max_frequencies {
            return Ok(uncovered(gamma, &points));
        }
        // Fill the gap at `reach`: a point there and one just above, each with its own D.
        let next = points
            .iter()
            .map(|p| p.omega)
            .filter(|&w| w > reach)
            .fold(f64::INFINITY, f64::min);
        let mut fresh = vec![reach];
        if next.is_finite() {
            fresh.push(if reach > 0.0 {
                (reach * next).sqrt()
            } else {
                0.5 * next
            });
        } else {
            fresh.push(2.0 * reach.max(1e-6));
        }
        let before = points.len();
        for w in fresh {
            if points.iter().any(|p| p.omega == w) {
                continue;
            }
            let p = Point::new(problem, w, options.descent_steps)?;
            if p.sigma >= gamma {
                gamma = p.sigma * (1.0 + options.relative_gap);
            }
            points.push(p);
        }
        if points.len() == before {
            // The gap closed down to adjacent floating-point frequencies.
            return Ok(uncovered(gamma, &points));
        }
        (peak, peak_frequency) = peak_of(&points);
    }
}
