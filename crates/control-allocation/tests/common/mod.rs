//! What the reference tests share: random problems, the same QP (and LP) solved by Clarabel
//! from the raw data (not through this crate's reductions), and the KKT conditions.

#![allow(dead_code, clippy::needless_range_loop)]

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One problem as raw data: `B` row-major `k x m`, bounds of the sample, weights.
#[derive(Debug, Clone)]
pub struct Raw {
    pub k: usize,
    pub m: usize,
    pub b: Vec<Vec<f64>>,
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    pub w_u: Vec<f64>,
    pub w_v: Vec<f64>,
    pub u_d: Vec<f64>,
    pub gamma: f64,
    pub v: Vec<f64>,
    /// Effectors held at a position (stuck): `u_j = x` as an equality.
    pub fixed: Vec<Option<f64>>,
}

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// A random problem: `B` entries in [-1, 1], bounds `[-a, b]` with `a, b` in [0.2, 1],
/// weights in [0.5, 2], `u_d` inside the bounds at a tenth of their size, and
/// `v = B u_true` with `u_true` up to `reach` times the bounds (beyond 1: some bounds bind).
pub fn random(r: &mut ChaCha8Rng, k: usize, m: usize, gamma: f64, reach: f64) -> Raw {
    let b: Vec<Vec<f64>> = (0..k)
        .map(|_| (0..m).map(|_| r.random_range(-1.0..1.0)).collect())
        .collect();
    let lo: Vec<f64> = (0..m).map(|_| -r.random_range(0.2..1.0)).collect();
    let hi: Vec<f64> = (0..m).map(|_| r.random_range(0.2..1.0)).collect();
    let u_true: Vec<f64> = (0..m)
        .map(|j| reach * r.random_range(lo[j]..hi[j]))
        .collect();
    let v = (0..k)
        .map(|i| (0..m).map(|j| b[i][j] * u_true[j]).sum())
        .collect();
    Raw {
        k,
        m,
        w_u: (0..m).map(|_| r.random_range(0.5..2.0)).collect(),
        w_v: (0..k).map(|_| r.random_range(0.5..2.0)).collect(),
        u_d: (0..m).map(|j| 0.1 * r.random_range(lo[j]..hi[j])).collect(),
        b,
        lo,
        hi,
        gamma,
        v,
        fixed: vec![None; m],
    }
}

impl Raw {
    pub fn b_mat(&self) -> faer::Mat<f64> {
        faer::Mat::from_fn(self.k, self.m, |i, j| self.b[i][j])
    }

    /// The crate's problem with these bounds as position limits.
    pub fn problem(&self) -> control_allocation::Problem {
        control_allocation::Problem::new(self.b_mat().as_ref(), &self.lo, &self.hi)
            .unwrap()
            .with_weights(&self.w_u, &self.w_v)
            .unwrap()
            .with_gamma(self.gamma)
            .unwrap()
            .with_preferred(&self.u_d)
            .unwrap()
    }

    /// `‖W_u (u - u_d)‖² + γ ‖W_v (B u - v)‖²`.
    pub fn objective(&self, u: &[f64]) -> f64 {
        let e = self.error(u);
        (0..self.m)
            .map(|j| (self.w_u[j] * (u[j] - self.u_d[j])).powi(2))
            .sum::<f64>()
            + self.gamma
                * (0..self.k)
                    .map(|i| (self.w_v[i] * e[i]).powi(2))
                    .sum::<f64>()
    }

    /// `B u - v`.
    pub fn error(&self, u: &[f64]) -> Vec<f64> {
        (0..self.k)
            .map(|i| (0..self.m).map(|j| self.b[i][j] * u[j]).sum::<f64>() - self.v[i])
            .collect()
    }

    /// The gradient `2 (W_u² (u - u_d) + γ B' W_v² (B u - v))`.
    pub fn gradient(&self, u: &[f64]) -> Vec<f64> {
        let e = self.error(u);
        (0..self.m)
            .map(|j| {
                2.0 * (self.w_u[j].powi(2) * (u[j] - self.u_d[j])
                    + self.gamma
                        * (0..self.k)
                            .map(|i| self.b[i][j] * self.w_v[i].powi(2) * e[i])
                            .sum::<f64>())
            })
            .collect()
    }

    /// The largest violation of the KKT conditions at `u`, relative to the gradient's
    /// scale: for a free `u_j` the gradient is 0, at a lower bound `>= 0`, at an upper `<= 0`;
    /// and the bounds hold (a violation of those is returned as is).
    pub fn kkt_violation(&self, u: &[f64]) -> f64 {
        let g = self.gradient(u);
        let scale = 2.0
            * (self.w_u.iter().fold(0.0_f64, |s, w| s.max(w * w))
                + self.gamma
                    * self
                        .b
                        .iter()
                        .flatten()
                        .fold(0.0_f64, |s, x| s.max(x.abs()))
                        .powi(2)
                    * self.w_v.iter().fold(0.0_f64, |s, w| s.max(w * w))
                    * self.k as f64)
            * (1.0 + u.iter().chain(&self.v).fold(0.0_f64, |s, x| s.max(x.abs())));
        let mut worst = 0.0_f64;
        for j in 0..self.m {
            if self.fixed[j].is_some() {
                continue;
            }
            let bound = self.lo[j] - u[j];
            worst = worst.max(bound.max(u[j] - self.hi[j]));
            let at_lo = u[j] <= self.lo[j];
            let at_hi = u[j] >= self.hi[j];
            let v = if at_lo && at_hi {
                0.0
            } else if at_lo {
                (-g[j]).max(0.0)
            } else if at_hi {
                g[j].max(0.0)
            } else {
                g[j].abs()
            };
            worst = worst.max(v / scale);
        }
        worst
    }
}

/// Tight Clarabel settings (the defaults stop at 1e-8 relative gaps).
fn settings() -> clarabel::solver::DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(200)
        .tol_gap_abs(1e-13)
        .tol_gap_rel(1e-13)
        .tol_feas(1e-13)
        .tol_ktratio(1e-10)
        .build()
        .unwrap()
}

/// A dense matrix (rows) as CSC, upper triangle only when `upper`.
fn csc(rows: &[Vec<f64>], ncols: usize, upper: bool) -> CscMatrix<f64> {
    let mut colptr = vec![0];
    let (mut rowval, mut nzval) = (vec![], vec![]);
    for j in 0..ncols {
        for (i, row) in rows.iter().enumerate() {
            if (!upper || i <= j) && row[j] != 0.0 {
                rowval.push(i);
                nzval.push(row[j]);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(rows.len(), ncols, colptr, rowval, nzval)
}

/// Clarabel on the QP `min ½u'Pu + q'u`, `lo <= u <= hi`, stuck effectors as equalities,
/// with `P = 2 (W_u² + γ B'W_v²B)` and `q = -2 (W_u² u_d + γ B'W_v² v)` built here from the
/// raw data. The objective is scaled by `1/(1 + γ)` so that Clarabel's absolute gap
/// tolerance means the same for every γ.
pub fn clarabel_qp(raw: &Raw) -> Vec<f64> {
    let (k, m) = (raw.k, raw.m);
    let s = 1.0 / (1.0 + raw.gamma);
    let mut p = vec![vec![0.0; m]; m];
    let mut q = vec![0.0; m];
    for a in 0..m {
        for c in 0..m {
            let bb: f64 = (0..k)
                .map(|i| raw.b[i][a] * raw.w_v[i].powi(2) * raw.b[i][c])
                .sum();
            p[a][c] = 2.0 * s * (raw.gamma * bb + if a == c { raw.w_u[a].powi(2) } else { 0.0 });
        }
        let bv: f64 = (0..k)
            .map(|i| raw.b[i][a] * raw.w_v[i].powi(2) * raw.v[i])
            .sum();
        q[a] = -2.0 * s * (raw.w_u[a].powi(2) * raw.u_d[a] + raw.gamma * bv);
    }
    let mut rows = vec![];
    let mut rhs = vec![];
    let stuck: Vec<(usize, f64)> = (0..m)
        .filter_map(|j| raw.fixed[j].map(|x| (j, x)))
        .collect();
    for &(j, x) in &stuck {
        let mut r = vec![0.0; m];
        r[j] = 1.0;
        rows.push(r);
        rhs.push(x);
    }
    let free: Vec<usize> = (0..m).filter(|&j| raw.fixed[j].is_none()).collect();
    for &j in &free {
        let mut r = vec![0.0; m];
        r[j] = 1.0;
        rows.push(r);
        rhs.push(raw.hi[j]);
    }
    for &j in &free {
        let mut r = vec![0.0; m];
        r[j] = -1.0;
        rows.push(r);
        rhs.push(-raw.lo[j]);
    }
    let mut cones = vec![];
    if !stuck.is_empty() {
        cones.push(SupportedConeT::ZeroConeT(stuck.len()));
    }
    cones.push(SupportedConeT::NonnegativeConeT(2 * free.len()));
    let pm = csc(&p, m, true);
    let am = csc(&rows, m, false);
    let mut solver = DefaultSolver::new(&pm, &q, &am, &rhs, &cones, settings()).unwrap();
    solver.solve();
    // The reference is the polished point, whose KKT conditions are checked; Clarabel's
    // reduced-accuracy answer still identifies the active set.
    assert!(
        matches!(
            solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ),
        "Clarabel QP: {:?}",
        solver.solution.status
    );
    solver.solution.x.clone()
}

/// Clarabel on the bounded least squares `min ‖W_v (B u - v)‖²`, `lo <= u <= hi` (no `W_u`
/// term): the error the WLS answer tends to as γ grows. Returns the minimal error norm.
pub fn clarabel_least_squares_error(raw: &Raw) -> f64 {
    let mut pure = raw.clone();
    pure.w_u = vec![1e-9; raw.m];
    pure.gamma = 1.0;
    let u = clarabel_qp(&pure);
    pure.error(&u)
        .iter()
        .zip(&raw.w_v)
        .map(|(e, w)| (w * e).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Clarabel on direct allocation's LP: `max ρ`, `B u = ρ v`, `lo <= u <= hi`, `ρ >= 0`.
pub fn clarabel_direct_scale(raw: &Raw) -> f64 {
    let (k, m) = (raw.k, raw.m);
    let n = m + 1;
    let mut rows = vec![];
    let mut rhs = vec![];
    for i in 0..k {
        let mut r: Vec<f64> = raw.b[i].clone();
        r.push(-raw.v[i]);
        rows.push(r);
        rhs.push(0.0);
    }
    for j in 0..m {
        let mut r = vec![0.0; n];
        r[j] = 1.0;
        rows.push(r);
        rhs.push(raw.hi[j]);
        let mut r = vec![0.0; n];
        r[j] = -1.0;
        rows.push(r);
        rhs.push(-raw.lo[j]);
    }
    let mut r = vec![0.0; n];
    r[m] = -1.0;
    rows.push(r);
    rhs.push(0.0);
    let mut q = vec![0.0; n];
    q[m] = -1.0;
    let cones = [
        SupportedConeT::ZeroConeT(k),
        SupportedConeT::NonnegativeConeT(2 * m + 1),
    ];
    let pm = CscMatrix::zeros((n, n));
    let am = csc(&rows, n, false);
    let mut solver = DefaultSolver::new(&pm, &q, &am, &rhs, &cones, settings()).unwrap();
    solver.solve();
    assert_eq!(solver.solution.status, SolverStatus::Solved, "Clarabel LP");
    solver.solution.x[m]
}

pub fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0_f64, |d, (x, y)| d.max((x - y).abs()))
}

/// The optimum for the active set Clarabel's answer identifies: effectors within `t` times
/// their bound's width of a bound held there (`t` from 1e-9 up to 1e-4, the first that
/// works), stuck ones at their position, and the stationarity equations of the others solved
/// exactly (faer's LU of the normal-equation block, not this crate's QR). Returned only if it
/// satisfies the KKT conditions to 1e-11 (so it is the unique optimum, however Clarabel
/// rounded), else `None`.
pub fn polished(raw: &Raw, approx: &[f64]) -> Option<Vec<f64>> {
    [1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4]
        .iter()
        .find_map(|&t| polished_at(raw, approx, t))
}

fn polished_at(raw: &Raw, approx: &[f64], t: f64) -> Option<Vec<f64>> {
    let (k, m) = (raw.k, raw.m);
    let mut u = approx.to_vec();
    let mut free = vec![];
    for j in 0..m {
        if let Some(x) = raw.fixed[j] {
            u[j] = x;
            continue;
        }
        let tol = t * (raw.hi[j] - raw.lo[j]);
        if u[j] - raw.lo[j] < tol {
            u[j] = raw.lo[j];
        } else if raw.hi[j] - u[j] < tol {
            u[j] = raw.hi[j];
        } else {
            free.push(j);
        }
    }
    // (W_u² + γ B'W_v²B)_FF u_F = W_u² u_d + γ B'W_v² (v - B_A u_A), over the free set F.
    let nf = free.len();
    let h = |a: usize, c: usize| {
        raw.gamma
            * (0..k)
                .map(|i| raw.b[i][a] * raw.w_v[i].powi(2) * raw.b[i][c])
                .sum::<f64>()
            + if a == c { raw.w_u[a].powi(2) } else { 0.0 }
    };
    let mut r = raw.v.clone();
    for j in (0..m).filter(|j| !free.contains(j)) {
        for (i, ri) in r.iter_mut().enumerate() {
            *ri -= raw.b[i][j] * u[j];
        }
    }
    let lhs = faer::Mat::from_fn(nf, nf, |a, c| h(free[a], free[c]));
    let rhs = faer::Mat::from_fn(nf, 1, |a, _| {
        let j = free[a];
        raw.w_u[j].powi(2) * raw.u_d[j]
            + raw.gamma
                * (0..k)
                    .map(|i| raw.b[i][j] * raw.w_v[i].powi(2) * r[i])
                    .sum::<f64>()
    });
    if nf > 0 {
        use faer::linalg::solvers::Solve;
        let x = lhs.full_piv_lu().solve(&rhs);
        for (a, &j) in free.iter().enumerate() {
            u[j] = x[(a, 0)];
        }
    }
    (raw.kkt_violation(&u) < 1e-11).then_some(u)
}
