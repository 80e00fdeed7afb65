//! The campaign the montecarlo tests start from: the experiment of Figure 5.7 as
//! `configs/thesis/fig5_7.toml` gives it (the trim at 237.5 m/s and 8000 m, the thesis weights,
//! the initial-deviation box, the detection delays, no switching delay), with the actuator,
//! the cells and the flight each test asks for; a test changes the rest with struct update
//! syntax. Every key left out takes its default, so a new optional key of the spec needs no
//! edit here.

// Each test crate uses part of this module.
#![allow(dead_code)]

use montecarlo::flight::SwitchingCampaignSpec;

/// The `[campaign]` of a study under `configs/studies/`, without its search and rare-event
/// estimate (the tests fly its Monte Carlo cells).
pub fn study(name: &str) -> SwitchingCampaignSpec {
    let path = format!(
        "{}/../../configs/studies/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap();
    let mut doc: toml::Table = toml::from_str(&text).unwrap();
    let campaign = doc.remove("campaign").unwrap();
    let mut spec: SwitchingCampaignSpec = campaign.try_into().unwrap();
    spec.search = None;
    spec.rare_event = None;
    spec
}

/// Figure 5.7's half-widths of the initial deviations from trim (p q r in rad/s, V in m/s,
/// alpha beta phi theta psi in rad, h in m).
pub const FIG5_7_BOX: [f64; 10] = [0.01, 0.01, 0.01, 2.0, 0.01, 0.01, 0.05, 0.01, 0.0, 10.0];

/// The flights of a test campaign: `duration` s at `dt` s a step, the fault at `fault_time`.
pub struct Flights {
    pub duration: f64,
    pub dt: f64,
    pub fault_time: f64,
}

/// Figure 5.7's campaign for `actuator`: the cells `fault_levels` x (the nominal LQR and one
/// Theorem 2 gain per `controller_levels`), `trials` flights a cell from `seed`.
pub fn thesis_spec(
    actuator: &str,
    fault_levels: &[f64],
    controller_levels: &[f64],
    trials: u64,
    seed: u64,
    flights: Flights,
) -> SwitchingCampaignSpec {
    serde_json::from_value(serde_json::json!({
        "actuator": actuator,
        "fault_levels": fault_levels,
        "controller_levels": controller_levels,
        "trials_per_cell": trials,
        "seed": seed,
        "flight": {
            "speed": 237.5, "altitude": 8000.0, "gamma_deg": 0.0,
            "duration": flights.duration, "dt": flights.dt, "fault_time": flights.fault_time,
        },
        "initial_deviation": FIG5_7_BOX,
        "detection_delay": [0.2, 1.0],
        "switching_delay": 0.0,
        "q_diag": [1.0, 1.0, 1.0, 0.01, 1.0, 1.0, 1.0, 1.0, 1.0, 1e-4],
        "r_diag": [1.0, 1.0, 1.0, 1.0, 1e-14, 1e-14, 1e-14, 1e-14],
    }))
    .expect("the Figure 5.7 campaign parses")
}
