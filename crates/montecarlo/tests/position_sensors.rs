//! `[campaign.sensors] surface_positions` on the nonlinear B747 (the campaign of
//! `configs/studies/fdi_offset_faults_surface.toml`, one fault per flight): each offset fault is
//! named as its own effector, the stabilizer's runaway as the stabilizer and not the elevator
//! (their `B0` columns are nearly parallel: Theorem 1 gives only `elevator+stabilizer`), an
//! engine out as that engine (Theorem 1 does not monitor the engines); a loss of effectiveness
//! leaves every position residual quiet; and a key that does not fit is refused with its
//! numbers.

use montecarlo::campaign::{trial_rng, Cell};
use montecarlo::flight::{SwitchingCampaignSpec, SwitchingFlight};

/// The study's campaign with `fault` (a `[[campaign.faults]]` table, onset 5 s) alone, 12 s
/// long, without the grid axis or the calibration (its thresholds as written: the position
/// residuals do not depend on them).
fn spec(fault: toml::Value) -> SwitchingCampaignSpec {
    let text = include_str!("../../../configs/studies/fdi_offset_faults_surface.toml");
    let mut file: toml::Table = toml::from_str(text).unwrap();
    let campaign = file["campaign"].as_table_mut().unwrap();
    campaign.remove("axes");
    campaign.insert("faults".into(), toml::Value::Array(vec![fault]));
    let observer = campaign["observer"].as_table_mut().unwrap();
    observer.remove("calibrate");
    let flight = campaign["flight"].as_table_mut().unwrap();
    flight.insert("duration".into(), toml::Value::Float(12.0));
    campaign.clone().try_into().unwrap()
}

fn fault(text: &str) -> toml::Value {
    toml::Value::Table(toml::from_str(text).unwrap())
}

/// The FDI record of one trial: what was isolated, when, and whether it was a false alarm.
fn fly(s: SwitchingCampaignSpec) -> montecarlo::campaign::FdiRecord {
    let flight = SwitchingFlight::new(s).unwrap();
    let out = flight
        .trial(&Cell::new(1.0, "nominal"), &mut trial_rng(3002, 0))
        .unwrap();
    out.fdi.expect("an observer flight has an FDI record")
}

#[test]
fn each_offset_fault_is_named_as_its_own_effector() {
    for (template, named, within) in [
        // A 0.5 deg/s runaway crosses the 0.5 deg threshold about 1 s after onset, less the
        // lag the model follows the command with.
        (
            r#"input = "stabilizer"
kind = "hard_over"
position = -0.20943951023931956
rate = 0.008726646259971648
start_time = 5.0"#,
            "stabilizer",
            1.0,
        ),
        (
            r#"input = "engine1"
kind = "engine_failure"
remaining = 0.0
start_time = 5.0"#,
            "engine1",
            0.5,
        ),
        (
            r#"input = "elevator"
kind = "stuck_at"
position = 0.05
start_time = 5.0"#,
            "elevator",
            0.2,
        ),
        (
            r#"input = "rudder"
kind = "hard_over"
position = 0.4363323129985824
start_time = 5.0"#,
            "rudder",
            0.2,
        ),
    ] {
        let fdi = fly(spec(fault(template)));
        assert!(!fdi.false_alarm, "{named}: {fdi:?}");
        assert_eq!(fdi.isolated.as_deref(), Some(named), "{fdi:?}");
        let delay = fdi.isolate_time.unwrap() - 5.0;
        assert!(
            delay > 0.0 && delay < within,
            "{named}: isolated {delay} s after onset"
        );
    }
}

#[test]
fn a_loss_of_effectiveness_raises_no_position_residual() {
    // The elevator at 30 % effectiveness (`u_F = 0.3 u`) from 5 s still sits where it is
    // commanded: no effector is named by its position.
    let fdi = fly(spec(fault(
        r#"input = "elevator"
kind = "loss_of_effectiveness"
eps = 0.7
start_time = 5.0"#,
    )));
    let position_only = ["stabilizer", "engine1", "engine2", "engine3", "engine4"];
    assert!(
        !position_only.contains(&fdi.isolated.as_deref().unwrap_or("")),
        "{fdi:?}"
    );
    // A position verdict on the elevator would name `elevator` alone; Theorem 1, if it sees
    // the lost effectiveness, names the elevator's group.
    if let Some(name) = fdi.isolated.as_deref() {
        assert_eq!(name, "elevator+stabilizer", "{fdi:?}");
    }
}

#[test]
fn a_threshold_under_five_sigma_of_the_filtered_noise_is_refused_with_the_numbers() {
    let mut s = spec(fault(
        r#"input = "rudder"
kind = "hard_over"
position = 0.4363323129985824
start_time = 5.0"#,
    ));
    let sensors = s.sensors.as_mut().unwrap();
    // 0.1 deg of noise through the 0.1 s filter at 100 Hz: 0.2235 of it, 3.9e-4 rad; five
    // of those is 1.95e-3 rad.
    sensors.surface_threshold = 1e-3;
    let e = SwitchingFlight::new(s).err().unwrap().to_string();
    assert!(
        e.contains("campaign.sensors.surface_threshold = 0.001") && e.contains("1.95"),
        "{e}"
    );
}
