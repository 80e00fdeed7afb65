//! Theorem 6: the guaranteed cost λ is never exceeded by the closed loop from x(0), checked
//! by integrating `xdot = A_cl x`, `Jdot = x'(Q + K'RK)x` (classical RK4) for several faults
//! and Δ samples, independently of the solver and of the Lyapunov check in the design.

use crate::common;

use common::{b747, identity};
use faer::Mat;
use ftc_core::fault::faulty_input_matrix;
use ftc_core::ActuatorFault;
use lmi_synthesis::{
    delta_samples, guaranteed_cost_design, DeltaSampling, GuaranteedCostOptions, LmiError,
};

/// ∫_0^T x'Wx dt along xdot = A x from x0, by RK4 on the augmented state (x, J).
fn simulated_cost(a: &Mat<f64>, w: &Mat<f64>, x0: &[f64], horizon: f64) -> f64 {
    let n = x0.len();
    let speed = a
        .eigenvalues()
        .unwrap()
        .iter()
        .map(|z| z.norm())
        .fold(0.0f64, f64::max);
    // RK4 at |λ| dt = 0.2 for the fastest mode: error per step ~ 1e-5 of the step.
    let dt = 0.2 / speed.max(1e-3);
    let steps = (horizon / dt).ceil() as usize;
    let f = |x: &[f64]| -> (Vec<f64>, f64) {
        let dx: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| a[(i, j)] * x[j]).sum())
            .collect();
        let dj: f64 = (0..n)
            .map(|i| (0..n).map(|j| x[i] * w[(i, j)] * x[j]).sum::<f64>())
            .sum();
        (dx, dj)
    };
    let mut x = x0.to_vec();
    let mut cost = 0.0;
    for _ in 0..steps {
        let (k1, j1) = f(&x);
        let x2: Vec<f64> = (0..n).map(|i| x[i] + 0.5 * dt * k1[i]).collect();
        let (k2, j2) = f(&x2);
        let x3: Vec<f64> = (0..n).map(|i| x[i] + 0.5 * dt * k2[i]).collect();
        let (k3, j3) = f(&x3);
        let x4: Vec<f64> = (0..n).map(|i| x[i] + dt * k3[i]).collect();
        let (k4, j4) = f(&x4);
        for i in 0..n {
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        cost += dt / 6.0 * (j1 + 2.0 * j2 + 2.0 * j3 + j4);
    }
    cost
}

#[test]
fn the_cost_bound_holds_along_simulated_trajectories() {
    let model = b747();
    let (q, r) = (identity(10), identity(8));
    let faults = [ActuatorFault::new(2, 0.9).unwrap()];
    // A sideslip and roll disturbance, a 1 m/s airspeed error and 5 m of altitude.
    let x0 = [0.0, 0.0, 0.0, 1.0, 0.0, 0.02, 0.05, 0.0, 0.0, 5.0];
    let g = guaranteed_cost_design(
        &model,
        q.as_ref(),
        r.as_ref(),
        &faults,
        &x0,
        &GuaranteedCostOptions::default(),
    )
    .unwrap();
    assert!(g.lambda > 0.0 && g.lambda.is_finite());
    assert!(
        g.x0_y_inv_x0 <= g.lambda * (1.0 + 1e-7),
        "{} > {}",
        g.x0_y_inv_x0,
        g.lambda
    );
    assert!(
        g.cost_ok && g.design.verification.passed,
        "{}",
        g.design.verification.sampled
    );
    assert!(g.max_true_cost <= g.lambda);
    // Independent simulation: faults 0, 0.45, 0.9 and Δ = 0, a random vertex and a random Δ.
    let w = &q + g.design.k.transpose() * &r * &g.design.k;
    let samples = delta_samples(
        &model,
        &DeltaSampling {
            vertices: 1,
            random: 1,
            seed: 99,
        },
    )
    .unwrap();
    let u = model.uncertainty.as_ref().unwrap();
    let (e1, f1, e2, f2) = (
        u.e1.as_ref().unwrap(),
        u.f1.as_ref().unwrap(),
        u.e2.as_ref().unwrap(),
        u.f2.as_ref().unwrap(),
    );
    let mut models = vec![(model.a.clone(), model.b.clone())];
    for s in &samples {
        models.push((
            &model.a + e1 * &s.delta1 * f1,
            &model.b + e2 * &s.delta2 * f2,
        ));
    }
    let mut largest: f64 = 0.0;
    for (a, b) in &models {
        for eps in [0.0, 0.45, 0.9] {
            let acl = a + faulty_input_matrix(b.as_ref(), &[(2, eps)]) * &g.design.k;
            let cost = simulated_cost(&acl, &w, &x0, 3000.0);
            assert!(
                cost <= g.lambda,
                "simulated cost {cost} exceeds λ = {}",
                g.lambda
            );
            largest = largest.max(cost);
        }
    }
    // The bound is not vacuous: the worst simulated cost is a sizeable part of it.
    assert!(largest > 1e-3 * g.lambda, "{largest} vs {}", g.lambda);
}

#[test]
fn x0_must_match_the_model() {
    let model = b747();
    let err = guaranteed_cost_design(
        &model,
        identity(10).as_ref(),
        identity(8).as_ref(),
        &[ActuatorFault::new(2, 0.9).unwrap()],
        &[1.0, 2.0],
        &GuaranteedCostOptions::default(),
    )
    .unwrap_err();
    assert_eq!(
        err,
        LmiError::InitialStateLength {
            expected: 10,
            found: 2
        }
    );
}

/// The decoupled Theorem 6 (default, λ = Σ of the lateral and longitudinal λ) against the
/// full condensed problem: both verified, λ within a few per cent (each keeps half of its
/// own Theorem 5 margin, so they are not the same problem to the last digit).
#[test]
#[ignore = "heavy: the full condensed Theorem 6 is about 14 SDP solves of 28 x 28 LMIs (~7 s); run with --ignored"]
fn decoupled_and_full_theorem6_agree() {
    let model = b747();
    let (q, r) = (identity(10), identity(8));
    let faults = [ActuatorFault::new(2, 0.9).unwrap()];
    let x0 = [0.0, 0.0, 0.0, 1.0, 0.0, 0.02, 0.05, 0.0, 0.0, 5.0];
    let dec = guaranteed_cost_design(
        &model,
        q.as_ref(),
        r.as_ref(),
        &faults,
        &x0,
        &GuaranteedCostOptions::default(),
    )
    .unwrap();
    let mut o = GuaranteedCostOptions::default();
    o.reliable.formulation = lmi_synthesis::Formulation::Condensed;
    let full = guaranteed_cost_design(&model, q.as_ref(), r.as_ref(), &faults, &x0, &o).unwrap();
    assert!(dec.design.verification.passed && full.design.verification.passed);
    assert!(
        (dec.lambda - full.lambda).abs() < 0.05 * full.lambda,
        "{} vs {}",
        dec.lambda,
        full.lambda
    );
}
