//! The nonlinear 747 IS the thesis's linear aircraft: its linearization at the envelope centre
//! against Appendix B's A0 and B0 (the reference values are the thesis's printed matrices).

use b747_dynamics::calibration::{calibrate, published_start, APPENDIX_B_TOML};
use b747_dynamics::{
    input, linearize, modes, state, trim, Aircraft, AircraftFile, Linearization, TrimRequest,
};
use ftc_core::model::LinearModel;

fn thesis() -> LinearModel {
    LinearModel::from_toml_str(APPENDIX_B_TOML).unwrap()
}

fn centre() -> Linearization {
    let ac = Aircraft::b747();
    let point = trim(&ac, &TrimRequest::new(&ac, 237.5, 8000.0, 0.0)).unwrap();
    linearize(&ac, &point)
}

#[test]
fn every_significant_entry_of_a0_within_10_percent() {
    let (lin, a0) = (centre(), thesis().a);
    for i in 0..10 {
        for j in 0..10 {
            let (m, t) = (lin.a[(i, j)], a0[(i, j)]);
            let what = format!(
                "A[{}, {}]: model {m:.6e}, A0 {t:.6e}",
                state::NAMES[i],
                state::NAMES[j]
            );
            if t.abs() > 1e-3 {
                assert!((m / t - 1.0).abs() < 0.10, "{what}");
            } else {
                // Entries A0 calls negligible (or zero) must be negligible in the model too.
                assert!(m.abs() < 1e-3, "{what}");
            }
        }
    }
    assert!(
        lin.max_relative_error_estimate < 1e-5,
        "{}",
        lin.max_relative_error_estimate
    );
}

#[test]
fn surface_columns_of_b0_within_10_percent() {
    let (lin, b0) = (centre(), thesis().b);
    for i in 0..10 {
        for j in 0..4 {
            let (m, t) = (lin.b[(i, j)], b0[(i, j)]);
            let what = format!(
                "B[{}, {}]: model {m:.6e}, B0 {t:.6e}",
                state::NAMES[i],
                input::NAMES[j]
            );
            if t.abs() > 1e-3 {
                assert!((m / t - 1.0).abs() < 0.10, "{what}");
            } else {
                assert!(m.abs() < 1e-3, "{what}");
            }
        }
    }
}

#[test]
fn engine_columns_reproduce_the_thrust_row_and_the_moment_signs() {
    let (lin, b0) = (centre(), thesis().b);
    for j in input::ENGINE1..input::ENGINE1 + 4 {
        // Vdot per engine unit: the unit (1 cN) is chosen from this row.
        let (m, t) = (lin.b[(state::V, j)], b0[(state::V, j)]);
        assert!(
            (m / t - 1.0).abs() < 0.10,
            "B[V, engine {j}]: {m:e} vs {t:e}"
        );
        // Yaw, pitch and roll from thrust have B0's signs but only 1-10 % of its size with the
        // 747's engine positions (docs/b747-model.md explains why no unit can match them all).
        for row in [state::P, state::Q, state::R] {
            let (m, t) = (lin.b[(row, j)], b0[(row, j)]);
            assert!(m * t > 0.0, "B[{row}, {j}]: {m:e} vs {t:e}");
        }
    }
}

#[test]
fn five_modes_within_10_percent_in_frequency_and_damping() {
    let model = modes(centre().a.as_ref()).unwrap();
    let reference = modes(thesis().a.as_ref()).unwrap();
    // Appendix B's eigenvalues (docs/appendix-b-data.md) pin the classification.
    assert!((reference[0].eigenvalue.re + 0.599).abs() < 1e-3);
    assert!((reference[2].eigenvalue.im - 1.145).abs() < 1e-3);
    for (m, r) in model.iter().zip(reference.iter()) {
        assert_eq!(m.name, r.name);
        let dw = m.natural_frequency / r.natural_frequency - 1.0;
        let dz = m.damping / r.damping - 1.0;
        assert!(
            dw.abs() < 0.10 && dz.abs() < 0.10,
            "{}: model {:?} vs A0 {:?}",
            m.name,
            m.eigenvalue,
            r.eigenvalue
        );
    }
}

#[test]
fn trim_at_the_centre_matches_the_kinematics_of_a0() {
    let ac = Aircraft::b747();
    let t = trim(&ac, &TrimRequest::new(&ac, 237.5, 8000.0, 0.0)).unwrap();
    // A0[phi, r] = tan(theta) = 0.027603 and theta = alpha in level flight.
    assert!(
        (t.x[state::ALPHA].tan() - 0.027603).abs() < 1e-6,
        "{}",
        t.alpha_deg()
    );
    assert!((t.x[state::THETA] - t.x[state::ALPHA]).abs() < 1e-12);
    assert!(
        t.u[input::ELEVATOR].abs() < 1e-8,
        "Cm0 is calibrated to a zero trim elevator"
    );
    assert!(t.residual < 1e-10);
    // Thrust = drag: CD = CD0 + CD_K CL^2 at the trim CL.
    let air = b747_dynamics::atmosphere::isa(8000.0);
    let qs = 0.5 * air.density * 237.5f64.powi(2) * ac.wing_area;
    let cl = ac.aero.lift_0 + ac.aero.lift_alpha * t.x[state::ALPHA];
    let drag = qs * (ac.aero.drag_0 + ac.aero.drag_k * cl * cl);
    let thrust: f64 = t.u[4..].iter().sum::<f64>() * ac.engines.thrust_unit;
    let (sa, ca) = t.x[state::ALPHA].sin_cos();
    // Along the flight path: T cos(alpha) = D (gamma = 0); normal: L + T sin(alpha) = W.
    assert!(
        (thrust * ca - drag).abs() < 1e-6 * drag,
        "{thrust} vs {drag}"
    );
    assert!(((qs * cl + thrust * sa) - ac.mass * ac.gravity).abs() < 1e-6 * ac.mass * ac.gravity);
}

#[test]
fn calibration_from_the_published_values_reproduces_the_data_file() {
    let file = AircraftFile::b747();
    let start = published_start(&file).unwrap();
    let model = thesis();
    let cal = calibrate(&start, model.a.as_ref(), model.b.as_ref()).unwrap();
    assert!(cal.max_relative_mismatch < 1e-6);
    let shipped = Aircraft::b747();
    for (key, v) in &cal.values {
        let stored = shipped.aero.get(key).unwrap();
        assert!(
            (stored - v).abs() <= 1e-5 * v.abs().max(1e-3),
            "{key}: file {stored}, calibration {v}"
        );
    }
}

#[test]
fn the_linear_model_has_appendix_b_signals_in_this_crates_order() {
    let lin = centre();
    let model = lin
        .to_linear_model("centre".into(), "envelope centre".into())
        .unwrap();
    let names = |s: &[ftc_core::Signal]| s.iter().map(|s| s.name.clone()).collect::<Vec<_>>();
    assert_eq!(names(&model.states), state::NAMES);
    assert_eq!(names(&model.inputs), input::NAMES);
    assert_eq!(model.states, thesis().states);
    assert_eq!(model.a, lin.a);
    assert_eq!(model.b, lin.b);
    assert!(model.uncertainty.is_none());
    assert_eq!(model.name, "centre");
}
