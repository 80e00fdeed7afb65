//! Criterion benchmarks of the Monte Carlo campaigns (docs/performance.md):
//! `montecarlo/flight60s` is one Section 5.5.1 flight (60 s of the nonlinear B747 at 100 Hz,
//! RK4, elevator 90 % lost, switch after t_d), `montecarlo/flight60s_observer` the same
//! flight with the observer of `fdi-observer` (Theorem 1 residuals on the elevator, aileron
//! and rudder, threshold logic, supervisor) deciding the switch instead of the drawn delay,
//! as `configs/studies/fig5_7_observer.toml` flies it, `montecarlo/campaign_2x2x10` a reduced
//! Figure 5.7 campaign (2 fault levels x 2 controllers x 10 flights) through the whole
//! engine: rayon, the judge, records streamed to disk, summary. `montecarlo/search_40` is a
//! worst-case search of 40 flights (two generations of 20, cross-entropy method) on a cell of
//! the same campaign, `montecarlo/rare_event_40` an importance-sampling estimate of 40
//! flights (three levels and a final sample of 10): flights per second side by side with the
//! 40 flights of `campaign_2x2x10`. `montecarlo/flight60s_allocated` is the flight of
//! `flight60s` flown by the allocated servo loop (`lqi_oracle`: the LQI and one
//! `control_allocation` WLS solve per sample, the allocator told the elevator's loss at its
//! isolation), to set beside `flight60s`. `montecarlo/flight60s_observer_isolated` is the
//! observer flight with the sensor bank of `fdi_observer::isolation` beside the residuals
//! (the eight sensors of `configs/studies/fdi_sensor_faults_isolated.toml`).

use criterion::measurement::WallTime;
use criterion::{criterion_group, criterion_main, BenchmarkGroup, Criterion};
use montecarlo::campaign::{run_campaign, trial_rng, Cell, Shard};
use montecarlo::flight::{FdiMode, FlightSpec, SwitchingCampaignSpec, SwitchingFlight};
use montecarlo::rare_event::{importance_sampling, RareEventSettings};
use montecarlo::search::{cross_entropy, search_space, CemSettings, FlightObjective};
use std::hint::black_box;

fn spec(fault_levels: Vec<f64>, controller_levels: Vec<f64>, trials: u64) -> SwitchingCampaignSpec {
    SwitchingCampaignSpec {
        actuator: "elevator".into(),
        fault_levels,
        controller_levels,
        trials_per_cell: trials,
        seed: 5007,
        flight: FlightSpec {
            speed: 237.5,
            altitude: 8000.0,
            gamma_deg: 0.0,
            duration: 60.0,
            dt: 0.01,
            fault_time: 0.0,
        },
        initial_deviation: [0.01, 0.01, 0.01, 2.0, 0.01, 0.01, 0.05, 0.01, 0.0, 10.0],
        detection_delay: [0.2, 1.0],
        switching_delay: 0.0,
        improper_switching_probability: 0.0,
        q_diag: vec![1.0, 1.0, 1.0, 0.01, 1.0, 1.0, 1.0, 1.0, 1.0, 1e-4],
        r_diag: vec![1.0, 1.0, 1.0, 1.0, 1e-14, 1e-14, 1e-14, 1e-14],
        judge: Default::default(),
        plant: Default::default(),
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
    }
}

/// One 60 s flight of `cell`, the same trial stream for every flight benchmark (ratios
/// between them compare the loops, not the draws).
fn bench_flight(
    group: &mut BenchmarkGroup<'_, WallTime>,
    name: &str,
    flight: &SwitchingFlight,
    cell: &Cell,
) {
    group.bench_function(name, |b| {
        b.iter(|| black_box(flight.trial(cell, &mut trial_rng(5007, 3)).expect("flight")))
    });
}

fn campaigns(c: &mut Criterion) {
    let mut group = c.benchmark_group("montecarlo");
    let flight = SwitchingFlight::new(spec(vec![0.9], vec![0.9], 1)).expect("spec");
    let cell = Cell::new(0.9, "elevator_90");
    bench_flight(&mut group, "flight60s", &flight, &cell);
    let mut allocated = spec(vec![0.9], vec![0.9], 1);
    allocated.allocated = Some(Default::default());
    let allocated = SwitchingFlight::new(allocated).expect("spec");
    let servo = Cell::new(0.9, "lqi_oracle");
    bench_flight(&mut group, "flight60s_allocated", &allocated, &servo);
    let mut with_observer = spec(vec![0.9], vec![0.9], 1);
    with_observer.fdi = FdiMode::Observer;
    with_observer.observer = Some(
        serde_json::from_value(serde_json::json!({
            "alpha": 10.0,
            "channels": ["elevator", "aileron", "rudder"],
            "thresholds": [0.01],
            "persistence": 0.1,
            "filter_time_constant": 0.5,
            "window": 2.0,
        }))
        .expect("observer section"),
    );
    let mut with_sensor_bank = with_observer.clone();
    let observed = SwitchingFlight::new(with_observer).expect("spec");
    bench_flight(&mut group, "flight60s_observer", &observed, &cell);
    // The sensor bank of `configs/studies/fdi_sensor_faults_isolated.toml` beside it.
    if let Some(section) = with_sensor_bank.observer.as_mut() {
        section.sensor_isolation = Some(
            serde_json::from_value(serde_json::json!({
                "sensors": ["p", "q", "r", "alpha", "phi", "theta", "psi", "h"],
                "threshold": 3e-3,
            }))
            .expect("sensor_isolation section"),
        );
    }
    let isolated = SwitchingFlight::new(with_sensor_bank).expect("spec");
    bench_flight(&mut group, "flight60s_observer_isolated", &isolated, &cell);
    let small = SwitchingFlight::new(spec(vec![0.0, 0.9], vec![0.9], 10)).expect("spec");
    let plan = small.plan("bench");
    let root = std::env::temp_dir().join(format!("ftc-bench-campaign-{}", std::process::id()));
    let mut run = 0u64;
    group.sample_size(10);
    group.bench_function("campaign_2x2x10", |b| {
        b.iter(|| {
            // A fresh directory each time: an existing one would be resumed, not rerun.
            run += 1;
            let dir = root.join(run.to_string());
            let summary = run_campaign(
                &plan,
                Shard::ALL,
                &dir,
                0.95,
                |_, cell, rng| small.trial(cell, rng),
                &|_, _| {},
            )
            .expect("campaign");
            black_box(summary)
        })
    });
    let objective = FlightObjective {
        flight: &small,
        cell: cell.clone(),
        seed: plan.seed,
        stream: 0,
        space: search_space(&plan),
        fresh_streams: None,
        recoverable_only: false,
    };
    group.bench_function("search_40", |b| {
        let settings = CemSettings {
            population: 20,
            ..CemSettings::new(40, 1)
        };
        b.iter(|| black_box(cross_entropy(&objective, &[], &settings).expect("search")))
    });
    group.bench_function("rare_event_40", |b| {
        let settings = RareEventSettings {
            per_level: 10,
            final_flights: 10,
            max_levels: 3,
            ..RareEventSettings::default()
        };
        b.iter(|| {
            let est = importance_sampling(&objective, &settings).expect("estimate");
            assert_eq!(est.flights, 40);
            black_box(est)
        })
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&root);
}

criterion_group!(benches, campaigns);
criterion_main!(benches);
