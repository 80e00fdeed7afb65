//! Flies `N` flights of the `montecarlo/flight60s` benchmark (60 s, elevator 90 % lost, the
//! gain designed for it), with the oracle FDI or the observer in the loop, for instruction
//! counts that a shared machine's timings cannot give (docs/performance.md):
//!
//! ```sh
//! cargo build --release -p montecarlo --example flight_cost
//! valgrind --tool=callgrind target/release/examples/flight_cost observer 11
//! ```
//!
//! The cost of one flight is the difference between runs of 11 and 1 flights, over 10.

use montecarlo::campaign::{trial_rng, Cell};
use montecarlo::flight::{SwitchingCampaignSpec, SwitchingFlight};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let fdi = args.next().unwrap_or_else(|| "oracle".into());
    let flights: u64 = args.next().map_or(Ok(1), |n| n.parse())?;
    let mut spec = serde_json::json!({
        "actuator": "elevator", "fault_levels": [0.9], "controller_levels": [0.9],
        "trials_per_cell": 1, "seed": 5007,
        "flight": { "speed": 237.5, "altitude": 8000.0, "gamma_deg": 0.0, "duration": 60.0,
                    "dt": 0.01, "fault_time": 0.0 },
        "initial_deviation": [0.01, 0.01, 0.01, 2.0, 0.01, 0.01, 0.05, 0.01, 0.0, 10.0],
        "detection_delay": [0.2, 1.0], "switching_delay": 0.0,
        "q_diag": [1.0, 1.0, 1.0, 0.01, 1.0, 1.0, 1.0, 1.0, 1.0, 1e-4],
        "r_diag": [1.0, 1.0, 1.0, 1.0, 1e-14, 1e-14, 1e-14, 1e-14],
    });
    if fdi == "observer" || fdi == "isolated" {
        // configs/studies/fig5_7_observer.toml's observer.
        spec["fdi"] = "observer".into();
        spec["observer"] = serde_json::json!({
            "alpha": 10.0, "channels": ["elevator", "aileron", "rudder"], "thresholds": [0.01],
            "persistence": 0.1, "filter_time_constant": 0.5, "window": 2.0,
        });
    }
    if fdi == "isolated" {
        // The sensor bank of configs/studies/fdi_sensor_faults_isolated.toml beside it, as
        // the `montecarlo/flight60s_observer_isolated` benchmark flies it.
        spec["observer"]["sensor_isolation"] = serde_json::json!({
            "sensors": ["p", "q", "r", "alpha", "phi", "theta", "psi", "h"],
            "threshold": 3e-3,
        });
        spec["fdi"] = "observer".into();
    }
    let spec: SwitchingCampaignSpec = serde_json::from_value(spec)?;
    let flight = SwitchingFlight::new(spec)?;
    let cell = Cell::new(0.9, "elevator_90");
    let mut stable_and_safe = 0;
    for trial in 0..flights {
        let outcome = flight.trial(&cell, &mut trial_rng(5007, trial))?;
        stable_and_safe += u64::from(outcome.verdict.indicator.value() == 1);
    }
    println!("{flights} flights ({fdi} FDI), {stable_and_safe} stable and safe");
    Ok(())
}
