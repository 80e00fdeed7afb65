//! Corollary 1 (LMI (4.20)) on a polytope of B747 state matrices, and its input checks.

use crate::common;

use common::{b747, identity};
use faer::linalg::solvers::DenseSolveCore;
use faer::Mat;
use ftc_core::ActuatorFault;
use lmi_synthesis::{polytopic_design, LmiError, PolytopicOptions, SdpStatus};

/// A0 and A0 ± E1 Δ F1 with Δ = ±½ I: three vertices of the A-polytope.
fn vertices() -> Vec<Mat<f64>> {
    let model = b747();
    let u = model.uncertainty.as_ref().unwrap();
    let e1f1 = u.e1.as_ref().unwrap() * u.f1.as_ref().unwrap();
    vec![
        model.a.clone(),
        &model.a + &e1f1 * faer::Scale(0.5),
        &model.a - &e1f1 * faer::Scale(0.5),
    ]
}

#[test]
fn polytopic_design_is_solved_and_verified_on_every_vertex() {
    let model = b747();
    let faults = [ActuatorFault::new(2, 0.8).unwrap()];
    let d = polytopic_design(
        &vertices(),
        model.b.as_ref(),
        identity(10).as_ref(),
        identity(8).as_ref(),
        &faults,
        &PolytopicOptions::default(),
    )
    .unwrap();
    assert_eq!(d.solve.status, SdpStatus::Solved);
    let v = &d.verification;
    assert_eq!(v.lmi_blocks.len(), 4, "(4.20) at three vertices and Y > 0");
    assert!(v.lmi_holds, "{}", v.proved);
    assert_eq!(v.spectrum.cases, 3 * 11);
    assert!(v.spectrum.stable, "{}", v.sampled);
    // K = -R⁻¹B_min'Y⁻¹: the rudder column of B_min is 0.2 of B's.
    assert!((d.b_min[(2, 2)] - 0.2 * model.b[(2, 2)]).abs() < 1e-15);
    // X_min = Y⁻¹ satisfies the Riccati inequality (4.19) at each vertex (Schur complement
    // of (4.20)), checked directly.
    let x = d.y.partial_piv_lu().inverse();
    for a in vertices() {
        let m =
            &x * &a + a.transpose() * &x + identity(10) - &x * &d.b_min * d.b_min.transpose() * &x;
        let top = ftc_core::matrix::symmetrize(m.as_ref())
            .self_adjoint_eigenvalues(faer::Side::Lower)
            .unwrap();
        let scale = x.norm_l2() * a.norm_l2();
        assert!(*top.last().unwrap() <= 1e-9 * scale, "{:?}", top.last());
    }
}

#[test]
fn corollary1_needs_a_diagonal_r_and_vertices() {
    let model = b747();
    let mut r = identity(8);
    r[(0, 1)] = 0.1;
    r[(1, 0)] = 0.1;
    let faults = [ActuatorFault::new(2, 0.8).unwrap()];
    let err = polytopic_design(
        &vertices(),
        model.b.as_ref(),
        identity(10).as_ref(),
        r.as_ref(),
        &faults,
        &PolytopicOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(err, LmiError::RNotDiagonal { row: 2, col: 1, .. }),
        "{err}"
    );
    let err = polytopic_design(
        &[],
        model.b.as_ref(),
        identity(10).as_ref(),
        identity(8).as_ref(),
        &faults,
        &PolytopicOptions::default(),
    )
    .unwrap_err();
    assert_eq!(err, LmiError::NoVertices);
    let bad = vec![model.a.clone(), identity(3)];
    let err = polytopic_design(
        &bad,
        model.b.as_ref(),
        identity(10).as_ref(),
        identity(8).as_ref(),
        &faults,
        &PolytopicOptions::default(),
    )
    .unwrap_err();
    assert!(
        err.to_string().contains("A_2") && err.to_string().contains("3x3"),
        "{err}"
    );
}
