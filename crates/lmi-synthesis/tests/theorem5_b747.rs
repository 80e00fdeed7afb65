//! Thesis Example 4: Theorem 5 for a 90 % rudder loss on the Appendix B B747, and the
//! errors of bad input. Reference margins from `benches/peers/make_lmi_reference.py`
//! (cvxpy + Clarabel on the LMIs as printed).

use crate::common;

use common::{b747, identity, reference};
use ftc_core::{ActuatorFault, FaultError};
use lmi_synthesis::{
    reliable_design, DeltaSampling, Formulation, LmiError, MarginObjective, ReliableOptions,
    SdpStatus,
};

const RUDDER: usize = 2;

/// Theorem 5 with the listing's weights `Q = I`, `R = I`.
fn with_unit_weights(
    model: &ftc_core::LinearModel,
    faults: &[ActuatorFault],
    options: &ReliableOptions,
) -> Result<lmi_synthesis::ReliableDesign, LmiError> {
    reliable_design(
        model,
        identity(10).as_ref(),
        identity(8).as_ref(),
        faults,
        options,
    )
}

fn rudder90() -> [ActuatorFault; 1] {
    [ActuatorFault::new(RUDDER, 0.9).unwrap()]
}

#[test]
fn example4_gain_is_verified_for_every_fault_and_sampled_delta() {
    let model = b747();
    let options = ReliableOptions {
        // 0.01 steps on [0, 0.9]; 64 random vertices and 64 uniform draws of the 34-parameter Δ box.
        fault_grid_points: 91,
        delta_sampling: DeltaSampling {
            vertices: 64,
            random: 64,
            seed: 7,
        },
        ..ReliableOptions::default()
    };
    let d = with_unit_weights(&model, &rudder90(), &options).unwrap();
    assert_eq!(d.solve.status, SdpStatus::Solved);
    assert_eq!(d.solve.formulation, Formulation::Decoupled);
    assert_eq!(d.solve.components, 2, "lateral and longitudinal");
    assert_eq!(d.fault_vertices, vec![vec![0.0], vec![0.9]]);
    let v = &d.verification;
    assert!(v.lmi_holds, "{}", v.proved);
    // (4.23), (4.24), Y > 0, S1 > 0, S2 > 0, each with a positive margin beyond roundoff.
    assert_eq!(v.lmi_blocks.len(), 5);
    assert!(v
        .lmi_blocks
        .iter()
        .all(|b| b.holds && b.margin > 1e3 * b.tolerance));
    assert!(v.lmi_min_margin > 1e-9, "{}", v.lmi_min_margin);
    assert_eq!(v.spectrum.cases, 91 * 129);
    assert!(
        v.spectrum.stable && v.spectrum.max_real_part < -1e-4,
        "{}",
        v.spectrum.max_real_part
    );
    assert!(v.passed);
    // The engines (B columns ~1e-8) are their own components: zero gain.
    for i in 4..8 {
        assert!((0..10).all(|j| d.k[(i, j)] == 0.0));
    }
    // The 62 x 62 (4.24) block of the full model has size n + k1 + k2 + n + m.
    assert_eq!(v.lmi_blocks[1].size, 10 + 25 + 9 + 10 + 8);
}

#[test]
fn as_written_lmis_reach_the_cvxpy_peer_margin() {
    let model = b747();
    let options = ReliableOptions {
        formulation: Formulation::AsWritten,
        ..ReliableOptions::default()
    };
    let d = with_unit_weights(&model, &rudder90(), &options).unwrap();
    let t_ref = reference()["theorem5_as_written"]["with_uncertainty"]["t_star"]
        .as_f64()
        .unwrap();
    assert!(
        (d.solve.margin - t_ref).abs() < 0.05 * t_ref,
        "t* = {:e} vs {t_ref:e}",
        d.solve.margin
    );
    assert_eq!(d.solve.size.psd_cones, vec![62, 62, 10]);
    assert!(d.verification.passed);
}

#[test]
fn without_uncertainty_the_margin_matches_the_peer() {
    let mut model = b747();
    model.uncertainty = None;
    let options = ReliableOptions {
        formulation: Formulation::AsWritten,
        ..ReliableOptions::default()
    };
    let d = with_unit_weights(&model, &rudder90(), &options).unwrap();
    let t_ref = reference()["theorem5_as_written"]["without_uncertainty"]["t_star"]
        .as_f64()
        .unwrap();
    assert!(
        (d.solve.margin - t_ref).abs() < 1e-4 * t_ref,
        "t* = {:e} vs {t_ref:e}",
        d.solve.margin
    );
    assert!(d.verification.passed);
}

#[test]
fn condensed_form_certifies_the_printed_lmis() {
    let model = b747();
    let options = ReliableOptions {
        formulation: Formulation::Condensed,
        ..ReliableOptions::default()
    };
    let d = with_unit_weights(&model, &rudder90(), &options).unwrap();
    assert_eq!(d.solve.size.psd_cones, vec![28, 28, 10]);
    // The verification rebuilds the 62 x 62 LMIs as printed.
    assert!(
        d.verification.lmi_holds && d.verification.passed,
        "{}",
        d.verification.proved
    );
}

#[test]
fn aileron_and_rudder_failing_together_give_four_vertex_lmis() {
    let model = b747();
    let faults = [
        ActuatorFault::new(1, 0.5).unwrap(),
        ActuatorFault::new(RUDDER, 0.8).unwrap(),
    ];
    let d = with_unit_weights(
        &model,
        &faults,
        &ReliableOptions {
            fault_grid_points: 6,
            ..ReliableOptions::default()
        },
    )
    .unwrap();
    assert_eq!(d.fault_vertices.len(), 4);
    assert_eq!(d.verification.lmi_blocks.len(), 4 + 3);
    assert_eq!(d.verification.spectrum.cases, 36 * 33);
    assert!(d.verification.passed, "{}", d.verification.proved);
}

#[test]
fn a_margin_that_cannot_be_met_is_an_error_with_clarabels_status() {
    let model = b747();
    let options = ReliableOptions {
        objective: MarginObjective::FixedMargin(0.5),
        formulation: Formulation::Condensed,
        ..ReliableOptions::default()
    };
    let err = with_unit_weights(&model, &rudder90(), &options).unwrap_err();
    match &err {
        LmiError::SolverFailed { status, .. } => assert!(
            matches!(
                status,
                SdpStatus::PrimalInfeasible | SdpStatus::AlmostPrimalInfeasible
            ),
            "{err}"
        ),
        other => panic!("expected SolverFailed, got {other}"),
    }
    assert!(err.to_string().contains("lower eps_max"), "{err}");
}

#[test]
fn bad_input_is_refused_with_the_numbers() {
    let model = b747();
    let (q, r) = (identity(10), identity(8));
    let o = ReliableOptions::default();
    let err = reliable_design(
        &model,
        q.as_ref(),
        r.as_ref(),
        &[ActuatorFault {
            input: 2,
            eps_max: 1.5,
        }],
        &o,
    )
    .unwrap_err();
    assert_eq!(
        err,
        LmiError::Fault(FaultError::EpsOutOfRange { input: 2, eps: 1.5 })
    );
    let err = reliable_design(
        &model,
        q.as_ref(),
        r.as_ref(),
        &[ActuatorFault {
            input: 8,
            eps_max: 0.5,
        }],
        &o,
    )
    .unwrap_err();
    assert_eq!(
        err,
        LmiError::Fault(FaultError::NoSuchInput {
            input: 8,
            inputs: 8
        })
    );
    let err =
        reliable_design(&model, identity(9).as_ref(), r.as_ref(), &rudder90(), &o).unwrap_err();
    assert!(
        err.to_string().contains("9x9") && err.to_string().contains("10x10"),
        "{err}"
    );
    let mut r_bad = identity(8);
    r_bad[(3, 3)] = -1.0;
    let err = reliable_design(&model, q.as_ref(), r_bad.as_ref(), &rudder90(), &o).unwrap_err();
    assert!(
        matches!(err, LmiError::RNotPositiveDefinite { .. }),
        "{err}"
    );
    // Six actuators at 11 grid points and 33 Δ cases would be 58 million closed loops.
    let six: Vec<ActuatorFault> = (0..6)
        .map(|i| ActuatorFault::new(i, 0.5).unwrap())
        .collect();
    let err = reliable_design(&model, q.as_ref(), r.as_ref(), &six, &o).unwrap_err();
    assert!(matches!(err, LmiError::SweepTooLarge { .. }), "{err}");
    let mut q_bad = identity(10);
    q_bad[(0, 1)] = 0.5;
    let err = reliable_design(&model, q_bad.as_ref(), r.as_ref(), &rudder90(), &o).unwrap_err();
    assert!(err.to_string().contains("symmetric"), "{err}");
}
