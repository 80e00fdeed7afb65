//! The design front end on its own: one request type for every method, reports that name
//! the signals, and errors that say what to change.

use crate::common;

use common::b747;
use lmi_synthesis::designs::{design, DesignError, DesignMethod, DesignReport, DesignRequest};

fn request(method: DesignMethod, actuators: &[&str], faults: &[f64]) -> DesignRequest {
    DesignRequest {
        method,
        actuators: actuators.iter().map(|s| s.to_string()).collect(),
        faults: faults.to_vec(),
        q_diag: vec![],
        r_diag: vec![],
        x0: None,
        grid_points: 5,
        formulation: None,
        robust_margin: false,
    }
}

#[test]
fn the_nominal_design_is_riccatis_lqr_and_names_the_signals() {
    let model = b747();
    let report = design(&model, &request(DesignMethod::Nominal, &[], &[]), None).unwrap();
    let DesignReport::Riccati(r) = &report else {
        panic!("a Riccati report");
    };
    let n = model.n_states();
    let lqr = riccati::lqr(
        model.a.as_ref(),
        model.b.as_ref(),
        faer::Mat::<f64>::identity(n, n).as_ref(),
        faer::Mat::<f64>::identity(model.n_inputs(), model.n_inputs()).as_ref(),
    )
    .unwrap();
    assert_eq!(r.k[2][0], lqr.k[(2, 0)]);
    assert_eq!(r.inputs[2], "rudder");
    assert!(report.passed());
    // λ_max(X) is the cost bound without x0.
    assert_eq!(r.verification.cost_bound_kind, "lambda_max(X)");
    let json = serde_json::to_value(&report).unwrap();
    assert_eq!(json["method"], "nominal");
    assert_eq!(json["K"].as_array().unwrap().len(), model.n_inputs());
}

#[test]
fn theorem5_passes_its_verification_and_reports_the_certificate_bound() {
    let model = b747();
    let report = design(
        &model,
        &request(DesignMethod::Reliable, &["rudder"], &[0.8]),
        None,
    )
    .unwrap();
    let DesignReport::Lmi(r) = &report else {
        panic!("an LMI report");
    };
    assert!(r.verification.passed && r.verification.lmi_holds);
    assert_eq!(r.faults[0].actuator, "rudder");
    // λ_max(Y⁻¹) = 1 / λ_min(Y), recomputed from the returned Y.
    let y = ftc_core::matrix::from_rows("Y", &r.y).unwrap();
    let bound = lmi_synthesis::certificate_bound(y.as_ref(), None).unwrap();
    assert_eq!(r.verification.cost_bound, bound.value);
    assert!(bound.value > 0.0 && bound.value.is_finite());
}

#[test]
fn requests_that_do_not_fit_are_refused_with_the_remedy() {
    let model = b747();
    let e = design(
        &model,
        &request(DesignMethod::Reliable, &["rudr"], &[0.8]),
        None,
    )
    .unwrap_err();
    assert!(
        matches!(&e, DesignError::Request(m) if m.contains("`rudr` is not an input") && m.contains("rudder")),
        "{e}"
    );
    let mut bad_r = request(DesignMethod::Nominal, &[], &[]);
    bad_r.r_diag = vec![0.0];
    assert!(matches!(
        design(&model, &bad_r, None),
        Err(DesignError::Weight(_))
    ));
    let mut lqr_with_formulation = request(DesignMethod::Nominal, &[], &[]);
    lqr_with_formulation.formulation = Some("condensed".into());
    let e = design(&model, &lqr_with_formulation, None).unwrap_err();
    assert!(e.to_string().contains("belong to the LMI methods"), "{e}");
}
