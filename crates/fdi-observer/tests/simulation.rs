//! The simulation study on its own, as a user of `fdi-observer` alone would fly it: sections
//! deserialized (here from JSON), checked against a model built from matrices, flown, and
//! reported by name.

use faer::mat;
use fdi_observer::simulation::{check_simulation, GainDesigner, SimulationError, SimulationSpec};
use fdi_observer::BankedGain;
use ftc_core::{ActuatorFault, LinearModel};
use serde_json::json;

/// Two integrators, each driven by its own actuator, every state measured.
fn model() -> LinearModel {
    LinearModel::new(
        [("x", "m"), ("v", "m/s")],
        ["push", "pull"],
        mat![[0.0, 1.0], [0.0, 0.0]],
        mat![[1.0, 0.0], [0.0, 1.0]],
    )
    .unwrap()
}

fn section<T: serde::de::DeserializeOwned>(v: serde_json::Value) -> T {
    serde_json::from_value(v).unwrap()
}

fn spec(faults: serde_json::Value) -> SimulationSpec {
    SimulationSpec {
        sensors: section(json!({})),
        controllers: section(json!({ "bank": [
            { "name": "nominal", "method": "lqr" },
            { "name": "pull_50", "method": "reconfigurable", "actuators": ["pull"], "eps_max": [0.5] },
        ]})),
        fdi: section(json!({ "alpha": 10.0, "channels": ["push", "pull"], "thresholds": [0.02] })),
        supervisor: section(json!({})),
        faults: section(faults),
        simulation: section(json!({ "dt": 0.01, "duration": 6.0, "x0": [1.0, 2.0] })),
        runs: vec![],
    }
}

/// No Theorem 5 here: a bank that asked for it would be refused before this is called.
struct NoLmi;
impl GainDesigner for NoLmi {
    fn reliable(
        &self,
        _: &str,
        _: &LinearModel,
        _: faer::MatRef<'_, f64>,
        _: faer::MatRef<'_, f64>,
        _: &[ActuatorFault],
        _: usize,
    ) -> Result<BankedGain, Box<dyn std::error::Error + Send + Sync>> {
        Err("not in this test".into())
    }
}

#[test]
fn a_half_loss_is_found_estimated_and_switched_for() {
    let faults = json!([{ "actuator": "pull", "start_time": 0.5, "kind": "loss_of_effectiveness", "eps": 0.5 }]);
    let checked = check_simulation(spec(faults), model()).unwrap();
    assert_eq!(checked.run_labels(), ["run"]);
    assert_eq!(checked.channels(), [0, 1]);
    let result = checked.fly(&NoLmi, None).unwrap();
    let report = result.report(&["run.csv".into()]);
    // Only `pull` fails; it is found within a few residual time constants (1/alpha = 0.1 s)
    // and its loss estimated near the true 0.5.
    assert_eq!(report.detections.len(), 1, "{report:?}");
    let d = &report.detections[0];
    assert_eq!((d.actuator.as_str(), d.fault_time), ("pull", Some(0.5)));
    assert!(d.detect_time > 0.5 && d.detect_time < 0.9, "{d:?}");
    assert!((d.estimated_eps.unwrap() - 0.5).abs() < 0.05, "{d:?}");
    assert_eq!(report.switches.len(), 1);
    assert_eq!(report.switches[0].controller, "pull_50");
    assert_eq!(report.runs[0].final_controller, "pull_50");
    // Both gains regulate the integrators: the largest excursion is the initial speed.
    assert!((report.max_abs_state["v"] - 2.0).abs() < 1e-12);
    let csv = result.csv(&result.runs[0]);
    let header = csv.lines().next().unwrap();
    assert_eq!(
        header,
        "t,x,v,u_push,u_pull,u_applied_push,u_applied_pull,r_push,r_pull,r_filtered_push,r_filtered_pull,eps_hat_push,eps_hat_pull,controller,reference"
    );
    assert_eq!(csv.lines().count(), 1 + 601);
}

#[test]
fn errors_name_the_key_they_are_about() {
    let unknown = json!([{ "actuator": "rudder", "start_time": 1.0, "kind": "stuck" }]);
    let e = check_simulation(spec(unknown), model()).err().unwrap();
    assert_eq!(e.key(), "faults[0].actuator");
    assert!(e.to_string().contains("its inputs are push, pull"), "{e}");

    let late = json!([{ "actuator": "pull", "start_time": 7.0, "kind": "stuck" }]);
    let e = check_simulation(spec(late), model()).err().unwrap();
    assert_eq!(e.key(), "faults[0].start_time");
    assert!(matches!(e, SimulationError::Invalid { .. }));

    let mut s = spec(json!([]));
    s.controllers.q_diag = vec![1.0, 1.0, 1.0];
    let e = check_simulation(s, model()).err().unwrap();
    assert!(matches!(e, SimulationError::Weight(_)), "{e:?}");
    assert_eq!(e.key(), "controllers.q_diag");

    let mut s = spec(json!([]));
    s.simulation.dt = -0.01;
    let e = check_simulation(s, model()).err().unwrap();
    assert_eq!(
        e.to_string(),
        "simulation.dt = -0.01: must be finite and > 0 s"
    );
}
