//! A small campaign of Section 5.5.1 on the nonlinear Boeing 747: rudder losses of 0 and 90 %
//! flown by the nominal LQR and by the Theorem 2 gain designed for 90 %, eight flights per
//! cell from random initial deviations, the switch after a drawn detection delay. Each flight
//! is judged by Table 5.2's indicator; the profile gives each cell's stable-and-safe rate with
//! its 95 % Clopper-Pearson interval. The records are in a temporary directory
//! (`trials.jsonl`, `plan.json`, `campaign.json`), which a second run resumes from.
//!
//! With these settings all 32 flights come out stable and safe: a 30 s window from small
//! deviations does not separate the controllers; longer flights and harder faults do.
//!
//! ```sh
//! cargo run --release -p montecarlo --example rudder_campaign
//! ```

use montecarlo::campaign::{run_campaign, Shard};
use montecarlo::flight::{FlightSpec, PlantKind, SwitchingCampaignSpec, SwitchingFlight};
use std::error::Error;

fn main() -> Result<(), Box<dyn Error>> {
    let spec = SwitchingCampaignSpec {
        actuator: "rudder".into(),
        fault_levels: vec![0.0, 0.9],
        controller_levels: vec![0.9],
        trials_per_cell: 8,
        seed: 2026,
        flight: FlightSpec {
            speed: 237.5,
            altitude: 8000.0,
            gamma_deg: 0.0,
            duration: 30.0,
            dt: 0.01,
            fault_time: 0.0,
        },
        // p q r (rad/s), V (m/s), alpha beta phi theta psi (rad), h (m): +- around trim.
        initial_deviation: [0.01, 0.01, 0.01, 2.0, 0.01, 0.01, 0.05, 0.01, 0.0, 10.0],
        detection_delay: [0.2, 1.0],
        switching_delay: 0.0,
        improper_switching_probability: 0.0,
        // The weights of configs/thesis/fig5_7.toml: a 1 m/s speed error weighs like 0.1 rad,
        // 1 m of altitude like 0.01 rad; engine thrust in units of 100 kN.
        q_diag: vec![1.0, 1.0, 1.0, 0.01, 1.0, 1.0, 1.0, 1.0, 1.0, 1e-4],
        r_diag: vec![1.0, 1.0, 1.0, 1.0, 1e-14, 1e-14, 1e-14, 1e-14],
        judge: Default::default(),
        plant: PlantKind::NonlinearB747,
        design_model: None,
        search: None,
        rare_event: None,
        replay: None,
        fdi: Default::default(),
        observer: None,
        faults: Vec::new(),
        sensor_faults: Vec::new(),
        level_parameter: None,
        axes: Vec::new(),
        random: Vec::new(),
        allocated: None,
        damage: None,
        sensors: None,
    };
    // Trims the aircraft, designs the bank (nominal LQR + Theorem 2 for 90 %) and checks it.
    let flight = SwitchingFlight::new(spec)?;
    let plan = flight.plan("rudder_campaign");
    let dir = std::env::temp_dir().join(format!("rudder-campaign-{}", std::process::id()));
    let summary = run_campaign(
        &plan,
        Shard::ALL,
        &dir,
        0.95,
        |_, cell, rng| flight.trial(cell, rng),
        &|_, _| {},
    )?;
    println!(
        "{} flights, plan fingerprint {}",
        summary.trials, summary.fingerprint
    );
    println!("fault  controller     n  stable+safe  rate   95 % interval");
    for c in &summary.profile {
        println!(
            "{:>5.2}  {:<12} {:>3}  {:>11}  {:>4.2}   [{:.3}, {:.3}]",
            c.fault,
            c.controller,
            c.n,
            c.stable_safe,
            c.stable_safe_rate,
            c.interval.lower,
            c.interval.upper
        );
    }
    // Every planned flight was flown and judged into exactly one of the three outcomes.
    assert_eq!(summary.trials, 2 * 2 * 8);
    for c in &summary.profile {
        assert_eq!(c.stable_safe + c.stable_unsafe + c.unstable, c.n);
        assert!(c.interval.lower <= c.stable_safe_rate && c.stable_safe_rate <= c.interval.upper);
    }
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}
