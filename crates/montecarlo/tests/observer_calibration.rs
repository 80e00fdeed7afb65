//! `[campaign.observer] calibrate` and `group_gains` on the nonlinear B747: the calibration
//! is a function of the seed, sets each factor to `(1 + margin)` times the quantile of the
//! fault-free peak ratios, and with the largest of them (quantile 1) none of its own flights
//! alarms when flown again; a group isolation switches to the group's Theorem 3 gain; the
//! sensor bank's `hold` is part of the plan and checked.

use crate::common;

use common::{thesis_spec, Flights};
use montecarlo::campaign::{trial_rng, Cell};
use montecarlo::flight::{FdiMode, SwitchingCampaignSpec, SwitchingFlight, CALIBRATION_STREAM};

fn spec(observer: serde_json::Value) -> SwitchingCampaignSpec {
    SwitchingCampaignSpec {
        fdi: FdiMode::Observer,
        observer: Some(serde_json::from_value(observer).unwrap()),
        ..thesis_spec(
            "elevator",
            &[0.0, 1.0],
            &[0.9],
            2,
            11,
            Flights {
                duration: 10.0,
                dt: 0.02,
                fault_time: 0.0,
            },
        )
    }
}

fn observer(extra: serde_json::Value) -> serde_json::Value {
    let mut o = serde_json::json!({
        "alpha": 10.0,
        "channels": ["elevator", "rudder"],
        "thresholds": [1e-3],
        "persistence": 0.1,
        "filter_time_constant": 0.5,
        "window": 2.0,
        "adaptive": { "state_gain": 0.0, "input_gain": 1.0, "time_constant": 0.2,
                      "input_weights": [1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0] },
    });
    for (k, v) in extra.as_object().unwrap() {
        if v.is_null() {
            o.as_object_mut().unwrap().remove(k);
        } else {
            o[k] = v.clone();
        }
    }
    o
}

#[test]
fn calibration_sets_the_factor_from_the_quantile_and_its_flights_do_not_alarm() {
    let s = spec(observer(serde_json::json!({
        "calibrate": { "flights": 4, "quantile": 1.0, "margin": 0.05 }
    })));
    let flight = SwitchingFlight::new(s.clone()).unwrap();
    let cal = flight.calibration.clone().expect("calibrated");
    assert_eq!(cal.first_stream, CALIBRATION_STREAM);
    assert_eq!(cal.channels.len(), 2);
    for c in &cal.channels {
        // Quantile 1 is the largest peak ratio.
        assert_eq!(c.peak_ratio_quantile, c.peak_ratio_max);
        assert!((c.factor - 1.05 * c.peak_ratio_quantile).abs() <= 1e-15 * c.factor);
        assert!((c.levels[0] - 1e-3 * c.factor).abs() <= 1e-15);
        assert!((c.input_gain.unwrap() - c.factor).abs() <= 1e-15 * c.factor);
        assert!(c.peak_ratio_max > 0.0);
    }
    // Every calibration flight peaked below 1 / 1.05 of its calibrated level: none alarms.
    let cell = Cell::new(0.0, "nominal");
    for i in 0..4 {
        let out = flight
            .fly(
                &cell,
                &mut trial_rng(11, CALIBRATION_STREAM + i),
                &mut |_| {},
            )
            .unwrap();
        let fdi = out.fdi.unwrap();
        assert!(!fdi.false_alarm && fdi.detect_time.is_none(), "flight {i}");
    }
    // A function of the seed; part of the plan.
    let again = SwitchingFlight::new(s).unwrap();
    assert_eq!(again.calibration, flight.calibration);
    let plain = SwitchingFlight::new(spec(observer(serde_json::json!({})))).unwrap();
    assert!(plain.calibration.is_none());
    assert_ne!(
        plain.plan("t").fingerprint(),
        flight.plan("t").fingerprint()
    );
    // Out-of-range keys are refused with the key.
    let e = SwitchingFlight::new(spec(observer(serde_json::json!({
        "calibrate": { "flights": 4, "quantile": 0.0, "margin": 0.05 }
    }))))
    .err()
    .unwrap();
    assert!(e.to_string().contains("calibrate: quantile = 0"), "{e}");
}

/// 30 s: a verdict without an informative window waits up to `max_isolation_wait` (10 s).
fn long(mut s: SwitchingCampaignSpec) -> SwitchingCampaignSpec {
    s.flight.duration = 30.0;
    s
}

#[test]
fn a_group_isolation_switches_to_the_groups_gain() {
    // Fixed levels of 1e-3 on the elevator alone (the adaptive allowance uncalibrated would
    // hide the loss).
    let flight = SwitchingFlight::new(long(spec(observer(
        serde_json::json!({ "group_gains": true, "adaptive": null, "channels": ["elevator"] }),
    ))))
    .unwrap();
    let out = flight
        .trial(&Cell::new(1.0, "elevator_90"), &mut trial_rng(11, 0))
        .unwrap();
    let fdi = out.fdi.unwrap();
    assert_eq!(fdi.isolated.as_deref(), Some("elevator+stabilizer"));
    assert_eq!(
        fdi.switched_to.as_deref(),
        Some("elevator_90+stabilizer_90")
    );
    assert!(fdi.group_switch);
    // Without the key the record is as before: no switched_to, the cell's gain.
    let plain = SwitchingFlight::new(long(spec(observer(
        serde_json::json!({ "adaptive": null, "channels": ["elevator"] }),
    ))))
    .unwrap();
    let out = plain
        .trial(&Cell::new(1.0, "elevator_90"), &mut trial_rng(11, 0))
        .unwrap();
    let fdi = out.fdi.unwrap();
    assert_eq!(fdi.isolated.as_deref(), Some("elevator+stabilizer"));
    assert!(fdi.switch_time.is_some());
    assert_eq!(fdi.switched_to, None);
    assert!(!fdi.group_switch);
}

/// The calibration flies fault-free flights whatever the fault templates say: with a rudder
/// hard-over to full travel in every flight (its residual would peak far above the
/// fault-free one), the calibration equals the one of the same campaign without templates.
#[test]
fn the_calibration_flies_no_fault_whatever_the_templates_say() {
    let calibrate = serde_json::json!({
        "calibrate": { "flights": 3, "quantile": 1.0, "margin": 0.05 }
    });
    let plain = spec(observer(calibrate.clone()));
    let mut templated = spec(observer(calibrate));
    templated.fault_levels = vec![1.0];
    templated.faults = vec![serde_json::from_value(serde_json::json!({
        "input": "rudder",
        "kind": "hard_over",
        "position": 0.4363323129985824,
        "start_time": 1.0,
    }))
    .unwrap()];
    let a = SwitchingFlight::new(plain).unwrap().calibration.unwrap();
    let b = SwitchingFlight::new(templated.clone())
        .unwrap()
        .calibration
        .unwrap();
    assert_eq!(a, b);
    // And the hard-over itself is seen: flown, its rudder residual peaks far above the
    // calibrated fault-free peaks.
    let flight = SwitchingFlight::new(templated).unwrap();
    let out = flight
        .fly(
            &Cell::new(1.0, "nominal"),
            &mut trial_rng(11, 0),
            &mut |_| {},
        )
        .unwrap();
    let fdi = out.fdi.unwrap();
    assert_eq!(fdi.fault_kind.as_deref(), Some("hard_over"));
    assert_eq!(fdi.failed, vec!["rudder".to_string()]);
    assert!(fdi.detect_time.is_some(), "{fdi:?}");
}

#[test]
fn the_actuator_hold_is_part_of_the_plan_and_a_bad_one_is_refused_with_its_key() {
    let bank = |hold: serde_json::Value| {
        let mut si = serde_json::json!({ "sensors": ["p", "q"], "threshold": 3e-3 });
        if !hold.is_null() {
            si["hold"] = hold;
        }
        spec(observer(serde_json::json!({ "sensor_isolation": si })))
    };
    let none = SwitchingFlight::new(bank(serde_json::Value::Null)).unwrap();
    let held = SwitchingFlight::new(bank(serde_json::json!(1.75))).unwrap();
    let plan = held.plan("t");
    assert_eq!(
        plan.experiment["spec"]["observer"]["sensor_isolation"]["hold"],
        serde_json::json!(1.75)
    );
    // Records flown with another hold are another campaign's.
    assert_ne!(none.plan("t").fingerprint(), plan.fingerprint());
    let e = SwitchingFlight::new(bank(serde_json::json!(-0.5)))
        .err()
        .expect("a negative hold is refused")
        .to_string();
    assert!(
        e.contains("fdi.sensor_isolation.hold") && e.contains("-0.5"),
        "{e}"
    );
}

/// The servo loop's cells fly thresholds of their own, calibrated on fault-free flights of
/// the servo loop (its engagement and integrators move the effectors otherwise than the
/// bank's gain): the bank's calibration is the campaign's without the servo, the servo's is
/// flown by `lqi_passive` and sets other factors, and with quantile 1 none of its own flights
/// alarms when flown again as a servo cell.
#[test]
fn the_servo_cells_fly_thresholds_calibrated_on_the_servo_loop() {
    use montecarlo::allocated::{AllocatedSpec, AllocationMode};
    let calibrate = serde_json::json!({
        "calibrate": { "flights": 4, "quantile": 1.0, "margin": 0.05 }
    });
    let plain = SwitchingFlight::new(spec(observer(calibrate.clone()))).unwrap();
    let mut s = spec(observer(calibrate));
    s.allocated = Some(AllocatedSpec {
        allocation: vec![AllocationMode::Passive, AllocationMode::Estimated],
        ..AllocatedSpec::default()
    });
    let flight = SwitchingFlight::new(s).unwrap();
    assert_eq!(flight.calibration, plain.calibration);
    assert!(plain.servo_calibration.is_none());
    let bank = flight.calibration.clone().unwrap();
    let servo = flight
        .servo_calibration
        .clone()
        .expect("the servo's calibration");
    assert_eq!(bank.controller, None);
    assert_eq!(servo.controller.as_deref(), Some("lqi_passive"));
    assert_eq!(servo.channels.len(), bank.channels.len());
    for (b, v) in bank.channels.iter().zip(&servo.channels) {
        assert_eq!(b.channel, v.channel);
        assert!(
            v.factor > 0.0 && v.factor != b.factor,
            "{}: {} {}",
            v.channel,
            v.factor,
            b.factor
        );
        assert!((v.factor - 1.05 * v.peak_ratio_max).abs() <= 1e-15 * v.factor);
    }
    for name in ["lqi_passive", "lqi_estimated"] {
        for i in 0..4 {
            let out = flight
                .fly(
                    &Cell::new(0.0, name),
                    &mut trial_rng(11, CALIBRATION_STREAM + i),
                    &mut |_| {},
                )
                .unwrap();
            let fdi = out.fdi.unwrap();
            assert!(
                !fdi.false_alarm && fdi.detect_time.is_none(),
                "{name}, flight {i}"
            );
        }
    }
    // The servo's thresholds decide its cells' trials: part of the plan.
    let plan = flight.plan("t");
    assert!(plan.experiment.get("servo_observer_calibration").is_some());
    assert!(plain
        .plan("t")
        .experiment
        .get("servo_observer_calibration")
        .is_none());
}

/// `flown_longer`: the same bank and calibrated thresholds, flights of the longer length
/// (what the verdicts test compares against); a factor below 1 is refused with its value.
#[test]
fn a_flight_flown_longer_keeps_its_thresholds_and_flies_the_longer_length() {
    let s = spec(observer(serde_json::json!({
        "calibrate": { "flights": 3, "quantile": 1.0, "margin": 0.05 }
    })));
    let short = SwitchingFlight::new(s.clone()).unwrap();
    let long = SwitchingFlight::new(s.clone())
        .unwrap()
        .flown_longer(2.0)
        .unwrap();
    assert_eq!(long.spec.flight.duration, 2.0 * short.spec.flight.duration);
    assert!(short.calibration.is_some());
    assert_eq!(long.calibration, short.calibration);
    let cell = Cell::new(0.0, "nominal");
    let fly = |f: &SwitchingFlight| {
        f.fly(&cell, &mut trial_rng(11, 0), &mut |_| {})
            .unwrap()
            .verdict
    };
    let (v, w) = (fly(&short), fly(&long));
    assert!(v.decision.length >= s.flight.duration, "{:?}", v.decision);
    assert!(
        w.decision.length >= 2.0 * s.flight.duration,
        "{:?}",
        w.decision
    );
    let e = SwitchingFlight::new(s)
        .unwrap()
        .flown_longer(0.5)
        .err()
        .unwrap();
    assert_eq!(
        e.to_string(),
        "flown_longer factor = 0.5: must be finite and >= 1"
    );
}
