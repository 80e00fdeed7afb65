//! One flight of each verdict kind on the nonlinear B747, each flown on past its nominal
//! end until the judge settles it (`judge::Extension`), and the same verdict when the flight
//! is given three times its duration (docs/montecarlo.md, "Judging").

use crate::common;
use common::study;
use montecarlo::campaign::{trial_rng, Cell};
use montecarlo::flight::{SwitchingCampaignSpec, SwitchingFlight};
use montecarlo::judge::{DecidingTest, Indicator, TrialVerdict};
use std::collections::BTreeMap;

/// Flies trial `trial` of `cell`, with `pins`, and at three times the duration.
fn fly_both(
    spec: &SwitchingCampaignSpec,
    cell: &Cell,
    trial: u64,
    pins: &BTreeMap<String, f64>,
) -> (TrialVerdict, TrialVerdict) {
    let fly = |spec: &SwitchingCampaignSpec| {
        SwitchingFlight::new(spec.clone())
            .unwrap()
            .fly_pinned(cell, &mut trial_rng(spec.seed, trial), pins, &mut |_| {})
            .unwrap()
            .verdict
    };
    let mut long = spec.clone();
    long.flight.duration *= 3.0;
    (fly(spec), fly(&long))
}

/// Two engines out on the left wing: the nominal LQR feeds back psi, so the yawing moment
/// leaves a heading offset reached with the slow modes, not a turn. The thesis's reading
/// at 90 s fails it; flown on, it converges.
#[test]
fn a_heading_offset_after_an_engine_out_converges_and_is_stable() {
    let spec = study("engines_out_left");
    let (v, long) = fly_both(&spec, &Cell::new(1.0, "nominal"), 0, &BTreeMap::new());
    assert_eq!(v.indicator, Indicator::StableSafe, "{v:?}");
    assert!(matches!(v.decision.test, DecidingTest::Converged), "{v:?}");
    assert_eq!(long.indicator, v.indicator, "{long:?}");
    // Converging: the heading rate at the deciding check is inside Table 5.1's bound.
    let psidot = v.mean_derivative.unwrap()[8];
    assert!(psidot.abs() < 0.05f64.to_radians(), "{psidot}");
}

/// The rudder hard over at its stop: the LQR cannot cancel the yawing moment and the
/// aircraft turns steadily; the derivative norm is flat and Table 5.1 fails at every check.
#[test]
fn a_steady_turn_after_a_full_rudder_hard_over_is_unstable() {
    let spec = study("rudder_hard_over");
    let (v, long) = fly_both(&spec, &Cell::new(1.0, "nominal"), 0, &BTreeMap::new());
    assert_eq!(v.indicator, Indicator::Unstable, "{v:?}");
    assert_eq!(long.indicator, Indicator::Unstable, "{long:?}");
    if v.diverged.is_none() {
        assert_eq!(v.decision.test, DecidingTest::Table51, "{v:?}");
        // A turn: the heading rate is what is beyond its bound, and it is not decaying.
        let psidot = v.mean_derivative.unwrap()[8];
        assert!(psidot.abs() > 0.05f64.to_radians(), "{v:?}");
        assert!(v.growth_rate.unwrap() > -0.01, "{v:?}");
    }
}

/// A gain designed on Appendix B's printed engine columns has a heading mode growing at
/// +0.0017 1/s on the nonlinear aircraft: Table 5.1 passes it at 120 s (the thesis's
/// reading), the closed loop at trim says it grows, and flown on to 480 s the derivative
/// norm grows.
#[test]
fn the_printed_engine_designs_slow_divergence_is_unstable() {
    let mut spec = study("engines_out_left");
    spec.design_model = Some(montecarlo::flight::DesignModel::AppendixB);
    spec.faults.clear();
    spec.actuator = "elevator".into();
    spec.fault_levels = vec![0.0];
    spec.flight.duration = 120.0;
    spec.flight.dt = 0.02;
    let flight = SwitchingFlight::new(spec.clone()).unwrap();
    assert!(
        flight.spectra[0].max_real_part > 0.001,
        "{:?}",
        flight.spectra[0]
    );
    let v = flight
        .trial(&Cell::new(0.0, "nominal"), &mut trial_rng(spec.seed, 0))
        .unwrap()
        .verdict;
    assert_eq!(v.indicator, Indicator::Unstable, "{v:?}");
    assert_eq!(v.decision.thesis_indicator, Indicator::StableSafe, "{v:?}");
    assert_eq!(v.decision.test, DecidingTest::GrowthAtBound, "{v:?}");
    assert!(v.growth_rate.unwrap() > 5e-4, "{v:?}");
}

/// A stabilizer runaway at 0.02 deg/s from 20 s toward half its stop is still moving at
/// the nominal end (90 s), and stable: the aircraft follows the slowly moving trim with its
/// derivatives inside Table 5.1 and their norm still decaying, so the judge settles it
/// converged at 90 s, and the flight given three times its duration (the runaway stopped)
/// is stable too.
#[test]
fn a_runaway_still_moving_at_the_nominal_end_is_stable_once_it_stops() {
    let mut spec = study("stabilizer_runaway");
    spec.fault_levels = vec![0.5];
    let mut pins = BTreeMap::new();
    pins.insert("faults[0].rate".to_string(), 0.02f64.to_radians());
    pins.insert("faults[0].start_time".to_string(), 20.0);
    let cell = Cell::new(0.5, "stabilizer_100");
    let flight = SwitchingFlight::new(spec.clone()).unwrap();
    // The stabilizer (input 3) as the plant receives it, at 85 s, 90 s and the end.
    let mut at = [f64::NAN; 3];
    let mut last = f64::NAN;
    // The last sample at which the runaway still moved the stabilizer command.
    let mut moving_until = 0.0;
    let v = flight
        .fly_pinned(&cell, &mut trial_rng(spec.seed, 0), &pins, &mut |s| {
            if (s.t - 85.0).abs() < 1e-6 {
                at[0] = s.u_applied[3];
            }
            if (s.t - 90.0).abs() < 1e-6 {
                at[1] = s.u_applied[3];
            }
            if s.u_applied[3] != last {
                moving_until = s.t;
            }
            last = s.u_applied[3];
        })
        .unwrap()
        .verdict;
    at[2] = last;
    assert!((at[1] - at[0]).abs() > 1e-3, "still moving at 90 s: {at:?}");
    assert_eq!(v.indicator, Indicator::StableSafe, "{v:?}");
    assert_eq!(v.decision.test, DecidingTest::Converged, "{v:?}");
    // Not converged while it was still being pushed: the verdict came after the stop.
    assert!(
        v.decision.length > moving_until && moving_until > 90.0,
        "settled at {} s, the runaway moved until {moving_until} s",
        v.decision.length
    );
    let (_, long) = fly_both(&spec, &cell, 0, &pins);
    assert_eq!(long.indicator, v.indicator, "{long:?}");
}

/// The `[campaign]` of a scenario file, by its path from the repository root (`None` for a
/// study without one, such as a recoverability sweep).
fn campaign_of(path: &str) -> Option<SwitchingCampaignSpec> {
    let text =
        std::fs::read_to_string(format!("{}/../../{path}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let mut doc: toml::Table = toml::from_str(&text).unwrap();
    let mut spec: SwitchingCampaignSpec = doc.remove("campaign")?.try_into().unwrap();
    spec.search = None;
    spec.rare_event = None;
    // The judge is under test, not the thresholds: at most 100 calibration flights (the
    // observer studies calibrate on 1000).
    if let Some(c) = spec.observer.as_mut().and_then(|o| o.calibrate.as_mut()) {
        c.flights = c.flights.min(100);
    }
    Some(spec)
}

/// For every study under `configs/studies/` and Figures 5.7 and 5.8: `per_file` trials spread
/// over the plan, each flown as planned and with three times its duration, give the same
/// class. Run in release:
/// `cargo test --release -p montecarlo --test integration verdicts:: -- --ignored`
/// (`VERDICT_SAMPLE=n` sets the trials per file, default 6).
#[test]
#[ignore = "heavy: about 200 flights of up to 1440 s, minutes in release"]
fn verdicts_hold_when_every_study_is_flown_three_times_as_long() {
    let per_file: u64 = std::env::var("VERDICT_SAMPLE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(6);
    let root = format!("{}/../..", env!("CARGO_MANIFEST_DIR"));
    let mut files: Vec<String> = std::fs::read_dir(format!("{root}/configs/studies"))
        .unwrap()
        .map(|e| {
            format!(
                "configs/studies/{}",
                e.unwrap().file_name().to_string_lossy()
            )
        })
        .filter(|p| p.ends_with(".toml"))
        .collect();
    files.sort();
    files.push("configs/thesis/fig5_7.toml".into());
    files.push("configs/thesis/fig5_8.toml".into());
    // The second build of a file's flight reads the first one's calibration back from a
    // store of this test's own (the same bits), instead of flying it again.
    let store = std::env::temp_dir().join(format!("verdicts-calibration-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&store);
    montecarlo::calibration_store::use_store(Some(
        montecarlo::calibration_store::CalibrationStore::new(&store, "the verdicts test"),
    ));
    // One file a task: the two flights of a file share its setup (designs, calibration),
    // and the files are independent, so both cores fly (each flight is sequential).
    use rayon::prelude::*;
    let per_path: Vec<(u64, u64, Vec<String>)> = files
        .par_iter()
        .map(|path| {
            let (mut flown, mut same, mut differ) = (0u64, 0u64, vec![]);
            let Some(spec) = campaign_of(path) else {
                return (flown, same, differ);
            };
            // The long flights keep the short ones' bank and calibrated thresholds: only the
            // length differs.
            let a = SwitchingFlight::new(spec.clone()).unwrap();
            let plan = a.plan("sample");
            let b = SwitchingFlight::new(spec.clone())
                .unwrap()
                .flown_longer(3.0)
                .unwrap();
            let total = plan.total_trials();
            for k in 0..per_file.min(total) {
                let index = k * total / per_file.min(total);
                let cell = &plan.cells[plan.trial(index).cell];
                let fly = |f: &SwitchingFlight| {
                    f.trial(cell, &mut trial_rng(spec.seed, index))
                        .unwrap()
                        .verdict
                };
                let (v, w) = (fly(&a), fly(&b));
                flown += 1;
                if v.indicator == w.indicator {
                    same += 1;
                } else {
                    differ.push(format!(
                        "{path} trial {index} ({}): {:?} by {:?} at {} s, {:?} by {:?} at {} s with 3x",
                        cell.label(),
                        v.indicator,
                        v.decision.test,
                        v.decision.length,
                        w.indicator,
                        w.decision.test,
                        w.decision.length
                    ));
                }
            }
            (flown, same, differ)
        })
        .collect();
    montecarlo::calibration_store::use_store(None);
    let _ = std::fs::remove_dir_all(&store);
    let flown: u64 = per_path.iter().map(|p| p.0).sum();
    let same: u64 = per_path.iter().map(|p| p.1).sum();
    let differ: Vec<String> = per_path.into_iter().flat_map(|p| p.2).collect();
    eprintln!("{same} of {flown} flights keep their class at 3x the duration");
    for d in &differ {
        eprintln!("{d}");
    }
    assert!(same as f64 >= 0.99 * flown as f64, "{differ:#?}");
}
