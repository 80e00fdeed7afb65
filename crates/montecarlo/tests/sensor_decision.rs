//! The weighed decision of the sensor-isolation bank on the nonlinear B747 (the campaigns of
//! `configs/studies/fdi_sensor_faults.toml` and `fdi_offset_faults.toml`: the
//! bank with `structure = "steady"`, `frozen_window = 0.5`, `hold = 1.75`, and the effector
//! position sensors), one fault per 12 s flight at 5 s, thresholds calibrated on 20
//! fault-free flights: a slow pitch-attitude drift is named `theta` (the weak structure names
//! `h`: docs/fdi.md), an elevator jam is named `elevator` by its position at once and the
//! bank names no sensor after it.

use montecarlo::campaign::{trial_rng, Cell};
use montecarlo::flight::{SwitchingCampaignSpec, SwitchingFlight};

/// `file`'s campaign without its grid axis, with `table` (a fault template) as its one `key`
/// entry, 12 s long, calibrated on 20 flights.
fn spec(file: &str, key: &str, table: &str) -> SwitchingCampaignSpec {
    let mut file: toml::Table = toml::from_str(file).unwrap();
    let campaign = file["campaign"].as_table_mut().unwrap();
    campaign.remove("axes");
    campaign.insert(
        key.into(),
        toml::Value::Array(vec![toml::Value::Table(toml::from_str(table).unwrap())]),
    );
    let observer = campaign["observer"].as_table_mut().unwrap();
    observer["calibrate"]
        .as_table_mut()
        .unwrap()
        .insert("flights".into(), toml::Value::Integer(20));
    let flight = campaign["flight"].as_table_mut().unwrap();
    flight.insert("duration".into(), toml::Value::Float(12.0));
    campaign.clone().try_into().unwrap()
}

fn fly(s: SwitchingCampaignSpec, cell: &str) -> montecarlo::campaign::FdiRecord {
    let flight = SwitchingFlight::new(s).unwrap();
    let out = flight
        .trial(&Cell::new(1.0, cell), &mut trial_rng(3003, 0))
        .unwrap();
    out.fdi.expect("an observer flight has an FDI record")
}

#[test]
fn a_slow_pitch_attitude_drift_is_named_theta() {
    let study = include_str!("../../../configs/studies/fdi_sensor_faults.toml");
    let theta_drift = r#"sensor = "theta"
kind = "drift"
rate = 0.0017453292519943295
start_time = 5.0"#;
    let fdi = fly(spec(study, "sensor_faults", theta_drift), "aileron_100");
    assert_eq!(fdi.isolated_sensor.as_deref(), Some("theta"), "{fdi:?}");
    // The altitude equation's residuals cross about 2 s after the onset, the decision
    // 0.5 s later.
    let t = fdi.sensor_isolate_time.unwrap();
    assert!(t > 6.5 && t < 8.5, "{fdi:?}");
    // No actuator verdict after the onset (20 calibration flights leave the thresholds
    // low enough for an alarm in the first seconds: that switch, if any, is before it).
    assert!(fdi.isolated.is_none(), "{fdi:?}");
    assert!(fdi.switch_time.is_none_or(|s| s < 5.0), "{fdi:?}");
    // The same flight with the weak structure names h.
    let weak = study.replace("structure = \"steady\", ", "");
    let fdi = fly(spec(&weak, "sensor_faults", theta_drift), "aileron_100");
    assert_eq!(fdi.isolated_sensor.as_deref(), Some("h"), "{fdi:?}");
}

#[test]
fn an_elevator_jam_is_named_by_its_position_at_once_and_no_sensor_after_it() {
    let study = include_str!("../../../configs/studies/fdi_offset_faults.toml");
    let fdi = fly(
        spec(
            study,
            "faults",
            r#"input = "elevator"
kind = "stuck_at"
position = 0.05
start_time = 5.0"#,
        ),
        "rudder_100",
    );
    assert_eq!(fdi.isolated.as_deref(), Some("elevator"), "{fdi:?}");
    // The position verdict passes at once (no hold): 0.1 s persistence after the
    // residual's crossing.
    let delay = fdi.isolate_time.unwrap() - 5.0;
    assert!(delay > 0.0 && delay < 0.2, "{fdi:?}");
    assert!(fdi.isolated_sensor.is_none(), "{fdi:?}");
    assert!(!fdi.sensor_false_alarm, "{fdi:?}");
}
