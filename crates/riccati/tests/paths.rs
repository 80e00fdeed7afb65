//! `solve_care` on every code path this CPU has ([`riccati::SimdPath`]) gives the same X:
//! the AVX2+FMA copy bit for bit, the AVX-512 kernels within the bound the CARE's own
//! numerics allow (the residuals of both solutions over the separation of the closed loop,
//! `first_order_bound`), on the reference problems (the B747 of
//! `configs/problems/care_b747_nominal.toml` is the case `b747_nominal` of
//! `tests/data/care_reference.json`, written by the same script) and on random CAREs (the
//! AVX2+FMA copy bit for bit); and `RICCATI_PORTABLE=1` forces the portable path.

use faer::linalg::solvers::DenseSolveCore;
use faer::Mat;
use riccati::{simd_path, solve_care, with_simd_path, CareSolution, SimdPath};
use serde::Deserialize;

#[derive(Deserialize)]
struct Reference {
    cases: Vec<Case>,
}

#[derive(Deserialize)]
#[allow(non_snake_case)]
struct Case {
    name: String,
    A: Vec<Vec<f64>>,
    B: Vec<Vec<f64>>,
    Q: Vec<Vec<f64>>,
    R: Vec<Vec<f64>>,
}

fn mat(rows: &[Vec<f64>]) -> Mat<f64> {
    ftc_core::matrix::from_rows("M", rows).unwrap()
}

/// The paths to compare; each one this CPU lacks is named on stderr (once per test).
fn paths(test: &str) -> Vec<SimdPath> {
    for p in SimdPath::ALL.into_iter().filter(|p| !p.supported()) {
        eprintln!("SKIPPED in {test}: the {p} path, this CPU lacks its features");
    }
    SimdPath::ALL
        .into_iter()
        .filter(|p| p.supported())
        .collect()
}

type Problem = (Mat<f64>, Mat<f64>, Mat<f64>, Mat<f64>);

fn solve_on(path: SimdPath, (a, b, q, r): &Problem) -> CareSolution {
    with_simd_path(path, || {
        assert_eq!(simd_path(), path);
        solve_care(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref())
    })
    .expect("the path is supported")
    .unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The residual `A'X + XA - XGX + Q` (`G = B R^-1 B'`) evaluated in f64, and the sum of the
/// Frobenius norms of its four terms (the scale of its rounding error).
fn residual((a, b, q, r): &Problem, x: &Mat<f64>) -> (Mat<f64>, f64) {
    let rinv = r.as_ref().full_piv_lu().inverse();
    let g = b * &rinv * b.transpose();
    let (ax, xa, xgx) = (a.transpose() * x, x * a, x * &g * x);
    let scale = ax.norm_l2() + xa.norm_l2() + xgx.norm_l2() + q.norm_l2();
    (&ax + &xa - &xgx + q, scale)
}

/// A first-order bound on `‖X_1 - X_2‖_F` for two computed solutions of one CARE: their
/// difference `D` solves `A_cl' D + D A_cl = R_2 - R_1` to first order (`A_cl = A - G X`,
/// `R_i` the residuals), so `‖D‖_F <= ‖R_1 - R_2‖_F / sep` with `sep` the smallest singular
/// value of `I ⊗ A_cl' + A_cl' ⊗ I`. Each computed residual carries up to `4 n u` times the
/// scale of its terms of rounding error, added to both; a factor of 10 covers the
/// second-order term and the bound's own rounding.
fn first_order_bound(problem: &Problem, x1: &Mat<f64>, x2: &Mat<f64>) -> f64 {
    let (a, b, _, r) = problem;
    let n = a.nrows();
    let (r1, s1) = residual(problem, x1);
    let (r2, s2) = residual(problem, x2);
    let rinv = r.as_ref().full_piv_lu().inverse();
    let acl = a - b * &rinv * b.transpose() * x1;
    let kron = Mat::from_fn(n * n, n * n, |row, col| {
        // vec(A' D + D A) = (I ⊗ A' + A' ⊗ I) vec(D), column-major vec.
        let (i, j) = (row % n, row / n);
        let (k, l) = (col % n, col / n);
        let mut v = 0.0;
        if j == l {
            v += acl[(k, i)];
        }
        if i == k {
            v += acl[(l, j)];
        }
        v
    });
    let sep = kron
        .singular_values()
        .expect("the SVD of a finite matrix converges")
        .into_iter()
        .fold(f64::INFINITY, f64::min);
    let rounding = 4.0 * n as f64 * f64::EPSILON * (s1 + s2);
    10.0 * ((&r1 - &r2).norm_l2() + rounding) / sep
}

/// Solves `problem` on every path and checks X against the portable one's; returns the
/// largest ratio of the difference to its `first_order_bound`.
fn compare_paths(name: &str, paths: &[SimdPath], problem: &Problem) -> f64 {
    let base = solve_on(SimdPath::Portable, problem);
    let scale = base.x.norm_max();
    let mut worst = 0.0f64;
    for &path in &paths[1..] {
        let other = solve_on(path, problem);
        if path == SimdPath::Avx2Fma {
            // The same source with wider vectors: Rust contracts nothing into FMAs and
            // reassociates no sums, so every bit of X is the portable one's.
            assert!(
                (0..base.x.nrows()).all(|i| (0..base.x.ncols())
                    .all(|j| other.x[(i, j)].to_bits() == base.x[(i, j)].to_bits())),
                "{name}: X on {path} is not bit-identical to the portable X"
            );
            continue;
        }
        let diff = (&other.x - &base.x).norm_l2();
        let bound = first_order_bound(problem, &base.x, &other.x);
        assert!(
            diff <= bound,
            "{name}: X on {path} differs from the portable X by {diff:e} (Frobenius, {:e} \
             relative), more than the {bound:e} its residuals and separation allow",
            diff / scale
        );
        let d = diff / bound.max(f64::MIN_POSITIVE);
        assert_eq!(
            other.closed_loop_poles.len(),
            base.closed_loop_poles.len(),
            "{name}"
        );
        let (res, base_res) = (
            other.report.relative_residual,
            base.report.relative_residual,
        );
        assert!(
            res <= 10.0 * base_res.max(1e-15),
            "{name}: relative residual {res:e} on {path}, {base_res:e} portable"
        );
        worst = worst.max(d);
    }
    worst
}

#[test]
fn every_reference_problem_gives_the_same_x_on_every_path() {
    let text = include_str!("data/care_reference.json");
    let cases = serde_json::from_str::<Reference>(text).unwrap().cases;
    assert!(cases.iter().any(|c| c.name == "b747_nominal"));
    let paths = paths("every_reference_problem_gives_the_same_x_on_every_path");
    for case in cases {
        let problem = (mat(&case.A), mat(&case.B), mat(&case.Q), mat(&case.R));
        let d = compare_paths(&case.name, &paths, &problem);
        println!(
            "{:24} ‖X_path - X_portable‖_F / first-order bound = {d:.1e}",
            case.name
        );
    }
}

/// A small xorshift generator: the problems are fixed by the seed, no dependency needed.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }

    fn matrix(&mut self, rows: usize, cols: usize) -> Mat<f64> {
        Mat::from_fn(rows, cols, |_, _| self.uniform())
    }
}

#[test]
fn random_cares_give_the_same_x_on_every_path() {
    let paths = paths("random_cares_give_the_same_x_on_every_path");
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut worst = 0.0f64;
    // n from 2 to 16 covers the AVX-512 kernels' Hamiltonian sizes 9..=32 and those below.
    for n in 2..=16 {
        for trial in 0..3 {
            let m = 1 + (n + trial) % 4;
            let a = rng.matrix(n, n);
            let b = rng.matrix(n, m);
            let c = rng.matrix(n, n);
            // Q = C'C + I/10: positive definite, so (Q, A) is detectable; a random B makes
            // (A, B) stabilizable with probability one.
            let q = Mat::from_fn(n, n, |i, j| {
                (0..n).map(|k| c[(k, i)] * c[(k, j)]).sum::<f64>() + if i == j { 0.1 } else { 0.0 }
            });
            let r = Mat::from_fn(m, m, |i, j| if i == j { 1.0 + i as f64 } else { 0.0 });
            let name = format!("n = {n}, m = {m}, trial {trial}");
            worst = worst.max(compare_paths(&name, &paths, &(a, b, q, r)));
        }
    }
    println!("45 random CAREs: max ‖X_path - X_portable‖_F / first-order bound = {worst:.1e}");
}

#[test]
fn riccati_portable_forces_the_portable_path() {
    const CHILD: &str = "RICCATI_PATHS_TEST_CHILD";
    if std::env::var_os(CHILD).is_some() {
        // In the child process started below.
        assert_eq!(simd_path(), SimdPath::Portable);
        return;
    }
    let exe = std::env::current_exe().unwrap();
    let out = std::process::Command::new(exe)
        .args([
            "--exact",
            "paths::riccati_portable_forces_the_portable_path",
        ])
        .env(CHILD, "1")
        .env("RICCATI_PORTABLE", "1")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    // "1 passed": the child ran this test, not an empty selection.
    assert!(
        out.status.success() && stdout.contains("1 passed"),
        "the child test failed: {}\n{stdout}",
        out.status
    );
}
