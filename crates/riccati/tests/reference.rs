//! The solver against reference values from an independent tool (scipy's
//! `solve_continuous_are`, cross-checked with SLICOT through python-control), committed in
//! `tests/data/care_reference.json` by `benches/peers/make_reference_values.py`.

use faer::Mat;
use ftc_core::ActuatorFault;
use riccati::{lqr, reconfigurable_design, SweepOptions};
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
    faults: Vec<Fault>,
    X: Vec<Vec<f64>>,
    K: Vec<Vec<f64>>,
    closed_loop_poles: Vec<[f64; 2]>,
}

#[derive(Deserialize)]
struct Fault {
    input: usize,
    eps_max: f64,
}

fn mat(rows: &[Vec<f64>]) -> Mat<f64> {
    ftc_core::matrix::from_rows("M", rows).unwrap()
}

fn max_rel_diff(ours: &Mat<f64>, theirs: &Mat<f64>) -> f64 {
    assert_eq!(
        (ours.nrows(), ours.ncols()),
        (theirs.nrows(), theirs.ncols())
    );
    let scale = theirs.norm_max();
    (ours - theirs).norm_max() / scale
}

fn cases() -> Vec<Case> {
    let text = include_str!("data/care_reference.json");
    serde_json::from_str::<Reference>(text).unwrap().cases
}

/// Tolerance on X and K relative to their largest entry. The reference itself is only as
/// good as scipy's residual; SLICOT and scipy agree to 2e-10 on the B747 cases.
fn tolerance(name: &str) -> f64 {
    match name {
        // Q = 1e-8 I on three nearly undamped modes: X is tiny and ill conditioned.
        "light_damping_tiny_q" => 1e-6,
        _ => 1e-8,
    }
}

#[test]
fn every_reference_case_is_reproduced() {
    for case in cases() {
        let (a, b, q, r) = (mat(&case.A), mat(&case.B), mat(&case.Q), mat(&case.R));
        let (x, k, poles, residual) = if case.faults.is_empty() {
            let s = lqr(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref())
                .unwrap_or_else(|e| panic!("{}: {e}", case.name));
            (s.x, s.k, s.closed_loop_poles, s.report.relative_residual)
        } else {
            let faults: Vec<ActuatorFault> = case
                .faults
                .iter()
                .map(|f| ActuatorFault::new(f.input, f.eps_max).unwrap())
                .collect();
            let d = reconfigurable_design(
                a.as_ref(),
                b.as_ref(),
                q.as_ref(),
                r.as_ref(),
                &faults,
                &SweepOptions::default(),
            )
            .unwrap_or_else(|e| panic!("{}: {e}", case.name));
            assert!(d.verification.passed, "{}: {:?}", case.name, d.verification);
            (d.x, d.k, d.closed_loop_poles, d.care.relative_residual)
        };
        let tol = tolerance(&case.name);
        let dx = max_rel_diff(&x, &mat(&case.X));
        let dk = max_rel_diff(&k, &mat(&case.K));
        assert!(dx < tol, "{}: X differs by {dx:e}", case.name);
        assert!(dk < tol, "{}: K differs by {dk:e}", case.name);
        // On the B747 the solver reaches roundoff level (target 1e-12). The badly scaled case
        // (entries spanning 1e12) lands between 1e-12 and 5e-12 depending on the build
        // (scipy: 1.1e-12), so the other cases get 1e-11.
        let residual_bound = if case.name.starts_with("b747") {
            1e-14
        } else {
            1e-11
        };
        assert!(
            residual < residual_bound,
            "{}: residual {residual:e}",
            case.name
        );
        assert_eq!(poles.len(), case.closed_loop_poles.len());
        let pole_scale = case
            .closed_loop_poles
            .iter()
            .map(|p| p[0].hypot(p[1]))
            .fold(1.0, f64::max);
        for p in &case.closed_loop_poles {
            let nearest = poles
                .iter()
                .map(|o| (o.re - p[0]).hypot(o.im - p[1]))
                .fold(f64::INFINITY, f64::min);
            assert!(
                nearest < 1e-7 * pole_scale,
                "{}: pole {p:?} not found (nearest {nearest:e})",
                case.name
            );
        }
        println!(
            "{:24} |dX|/|X| = {dx:.1e}  |dK|/|K| = {dk:.1e}  residual = {residual:.1e}",
            case.name
        );
    }
}
