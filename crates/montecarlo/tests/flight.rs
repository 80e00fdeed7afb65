//! The Section 5.5.1 flights on the nonlinear B747: trim is an equilibrium of the closed
//! loop, the draws follow the spec, a trial is a function of its stream, and the raw
//! Appendix B weights Q = R = I do diverge on the nonlinear aircraft (docs/montecarlo.md).

use crate::common;

use common::{thesis_spec, Flights};
use montecarlo::campaign::{trial_rng, Cell};
use montecarlo::flight::{load_factor, FdiMode, PlantKind, SwitchingCampaignSpec, SwitchingFlight};
use montecarlo::judge::Indicator;

fn spec() -> SwitchingCampaignSpec {
    SwitchingCampaignSpec {
        switching_delay: 5.0,
        ..thesis_spec(
            "elevator",
            &[0.0, 0.9],
            &[0.9],
            3,
            11,
            Flights {
                duration: 30.0,
                dt: 0.02,
                fault_time: 2.0,
            },
        )
    }
}

fn cell(fault: f64, controller: &str) -> Cell {
    Cell::new(fault, controller)
}

#[test]
fn trim_is_an_equilibrium_of_the_closed_loop() {
    let mut s = spec();
    s.initial_deviation = [0.0; 10];
    let flight = SwitchingFlight::new(s).unwrap();
    let mut worst = 0.0f64;
    let mut nz = (f64::INFINITY, f64::NEG_INFINITY);
    let out = flight
        .fly(
            &cell(0.0, "nominal"),
            &mut trial_rng(11, 0),
            &mut |sample| {
                for (x, x0) in sample.x.iter().zip(&flight.x_trim) {
                    worst = worst.max((x - x0).abs());
                }
                nz = (nz.0.min(sample.load_factor), nz.1.max(sample.load_factor));
            },
        )
        .unwrap();
    assert_eq!(out.verdict.indicator, Indicator::StableSafe);
    // The trim residual is below 1e-8; thirty seconds of flight stay within a millimetre.
    assert!(worst < 1e-3, "drifted {worst} from trim");
    assert!(
        (nz.0 - 1.0).abs() < 1e-6 && (nz.1 - 1.0).abs() < 1e-6,
        "load factor {nz:?}"
    );
}

#[test]
fn load_factor_is_one_in_level_flight_and_grows_in_a_pull_up() {
    let x = [0.0, 0.0, 0.0, 237.5, 0.03, 0.0, 0.0, 0.03, 0.0, 8000.0];
    assert!((load_factor(&x, &[0.0; 10]) - 1.0).abs() < 1e-15);
    // gamma_dot = 0.0413 rad/s at 237.5 m/s is one extra g.
    let mut xdot = [0.0; 10];
    xdot[7] = 9.80665 / 237.5;
    assert!((load_factor(&x, &xdot) - 2.0).abs() < 1e-12);
}

#[test]
fn draws_follow_the_spec_and_a_trial_is_a_function_of_its_stream() {
    let flight = SwitchingFlight::new(spec()).unwrap();
    assert_eq!(flight.bank.len(), 2);
    assert_eq!(flight.plan("t").cells.len(), 4);
    let c = cell(0.9, "elevator_90");
    let a = flight.trial(&c, &mut trial_rng(11, 5)).unwrap();
    let b = flight.trial(&c, &mut trial_rng(11, 5)).unwrap();
    assert_eq!(a, b);
    let other = flight.trial(&c, &mut trial_rng(11, 6)).unwrap();
    assert_ne!(a.drawn["x0_V_TAS"], other.drawn["x0_V_TAS"]);
    let td = a.drawn["detection_delay"];
    assert!((0.2..=1.0).contains(&td));
    assert!((a.drawn["switch_time"] - (2.0 + td + 5.0)).abs() < 1e-12);
    assert_eq!(a.drawn["switched_to"], 1.0);
    assert!(a.drawn["x0_V_TAS"].abs() <= 2.0 && a.drawn["x0_psi"] == 0.0);

    let mut always_improper = spec();
    always_improper.improper_switching_probability = 1.0;
    let flight = SwitchingFlight::new(always_improper).unwrap();
    let out = flight.trial(&c, &mut trial_rng(11, 5)).unwrap();
    assert_eq!(out.drawn["improper"], 1.0);
    assert_eq!(
        out.drawn["switched_to"], 0.0,
        "the only other controller is the nominal one"
    );
}

#[test]
fn the_raw_appendix_b_weights_diverge_on_the_nonlinear_aircraft() {
    let mut s = spec();
    s.q_diag = vec![1.0; 10];
    s.r_diag = vec![1.0; 8];
    let flight = SwitchingFlight::new(s).unwrap();
    let out = flight
        .trial(&cell(0.0, "nominal"), &mut trial_rng(11, 0))
        .unwrap();
    assert_eq!(out.verdict.indicator, Indicator::Unstable);
    let (t, why) = out.verdict.diverged.expect("diverges");
    assert!(t < 10.0, "diverged only at {t} s ({why})");
}

#[test]
fn bad_specs_name_the_key_and_the_value() {
    let mut s = spec();
    s.fault_levels[1] = 1.2;
    let e = SwitchingFlight::new(s).err().unwrap().to_string();
    assert_eq!(
        e,
        "fault_levels[1] = 1.2: a loss of effectiveness must be in [0, 1]"
    );
    let mut s = spec();
    s.actuator = "flaps".into();
    assert!(SwitchingFlight::new(s)
        .err()
        .unwrap()
        .to_string()
        .starts_with("`flaps` is not an input"));
    let mut s = spec();
    s.r_diag.pop();
    assert_eq!(
        SwitchingFlight::new(s).err().unwrap().to_string(),
        "q_diag has 10 values and r_diag 7: they need 10 (one per state) and 8 (one per input)"
    );
    let mut s = spec();
    s.flight.fault_time = 40.0;
    assert!(SwitchingFlight::new(s)
        .err()
        .unwrap()
        .to_string()
        .contains("flight.fault_time = 40"));
}

#[test]
fn linear_uncertain_flights_draw_a_model_from_the_appendix_b_set() {
    let mut s = spec();
    s.plant = PlantKind::LinearUncertain;
    let flight = SwitchingFlight::new(s).unwrap();
    let c = cell(0.9, "elevator_90");
    let a = flight.trial(&c, &mut trial_rng(11, 1)).unwrap();
    let b = flight.trial(&c, &mut trial_rng(11, 2)).unwrap();
    for out in [&a, &b] {
        // Scalar blocks uniform in [-1, 1]: the largest |δ| of 25 (9) draws is inside the set.
        let (d1, d2) = (out.drawn["delta1_max_abs"], out.drawn["delta2_max_abs"]);
        assert!(d1 > 0.0 && d1 <= 1.0 && d2 > 0.0 && d2 <= 1.0, "{d1} {d2}");
    }
    assert_ne!(a.drawn["delta1_max_abs"], b.drawn["delta1_max_abs"]);
    assert_eq!(a, flight.trial(&c, &mut trial_rng(11, 1)).unwrap());
    // The linear loop about trim with the Theorem 2 gain is stable for the drawn model.
    assert_ne!(a.verdict.indicator, Indicator::Unstable, "{:?}", a.verdict);
    assert!(a.verdict.diverged.is_none());
}

/// The largest heading deviation from trim in `[from, to)` s of a 600 s fault-free flight of
/// the nominal gain designed on `design` (psi is state 8).
fn heading_deviation(design: montecarlo::flight::DesignModel, windows: &[(f64, f64)]) -> Vec<f64> {
    let mut s = spec();
    s.flight.duration = 600.0;
    s.fault_levels = vec![0.0];
    s.design_model = Some(design);
    let flight = SwitchingFlight::new(s).unwrap();
    let mut worst = vec![0.0f64; windows.len()];
    flight
        .fly(
            &cell(0.0, "nominal"),
            &mut trial_rng(11, 0),
            &mut |sample| {
                for (w, &(from, to)) in worst.iter_mut().zip(windows) {
                    if (from..to).contains(&sample.t) {
                        *w = w.max((sample.x[8] - flight.x_trim[8]).abs());
                    }
                }
            },
        )
        .unwrap();
    worst
}

/// A gain designed on Appendix B as printed leans on differential thrust the aircraft does
/// not have: its heading mode grows on the nonlinear B747 (+0.0017 1/s, doubling in ~400 s),
/// which a 30-60 s flight does not show. Designed on the physical engine columns (the
/// default for the nonlinear plant), the heading settles.
#[test]
fn the_heading_mode_grows_with_the_printed_engine_columns_and_settles_with_the_physical_ones() {
    use montecarlo::flight::DesignModel;
    let windows = [(200.0, 300.0), (500.0, 600.0)];
    let printed = heading_deviation(DesignModel::AppendixB, &windows);
    let physical = heading_deviation(DesignModel::AppendixBPhysicalEngines, &windows);
    // exp(0.0017 * 300) = 1.67: the late window is well above the early one.
    assert!(printed[1] > 1.4 * printed[0], "printed: {printed:?}");
    assert!(
        physical[1] < 0.1 * physical[0].max(1e-9) || physical[1] < 1e-6,
        "physical: {physical:?}"
    );
    assert_eq!(
        DesignModel::for_plant(PlantKind::NonlinearB747),
        DesignModel::AppendixBPhysicalEngines
    );
}

/// The judge calls the printed-engine design's slowly growing heading mode unstable (Table
/// 5.1 alone passes it at 120 s: the thesis's reading), flown on to 480 s since the closed
/// loop at trim grows, and the physical-engine design's flights stable at their nominal end:
/// the same two trials of the nominal gain, no fault.
#[test]
fn the_growth_test_catches_the_slow_heading_mode_that_table_5_1_passes() {
    use montecarlo::flight::DesignModel;
    use montecarlo::judge::DecidingTest;
    for (design, growing) in [
        (DesignModel::AppendixB, true),
        (DesignModel::AppendixBPhysicalEngines, false),
    ] {
        let mut s = spec();
        s.flight.duration = 120.0;
        s.fault_levels = vec![0.0];
        s.design_model = Some(design);
        let flight = SwitchingFlight::new(s).unwrap();
        for trial in 0..2 {
            let out = flight
                .trial(&cell(0.0, "nominal"), &mut trial_rng(11, trial))
                .unwrap();
            let v = &out.verdict;
            let rate = v.growth_rate.expect("fitted");
            assert!(
                v.worst_derivative_state.is_none(),
                "Table 5.1 passes: {v:?}"
            );
            assert_eq!(v.decision.thesis_indicator, Indicator::StableSafe);
            if growing {
                assert_eq!(
                    (v.indicator, v.decision.test),
                    (Indicator::Unstable, DecidingTest::GrowthAtBound),
                    "{design:?} {trial}: {v:?}"
                );
                assert!(
                    rate > 0.0 && (v.decision.length - 480.0).abs() < 1e-6,
                    "{v:?}"
                );
            } else {
                assert_eq!(
                    (v.indicator, v.decision.test),
                    (Indicator::StableSafe, DecidingTest::Converged),
                    "{design:?} {trial}: {v:?}"
                );
                assert!(rate < -0.01 && v.decision.extended_by == 0.0, "{v:?}");
            }
        }
    }
}

/// The oracle FDI of the loop: the cell's controller enters at the first sample at or after
/// `t_F + t_d + S_d`, and an improper switch misroutes even the nominal cell's decision.
#[test]
fn the_oracle_switches_at_the_drawn_time_and_improperly_from_the_nominal_cell() {
    for (cell, improper, expected) in [
        (cell(0.9, "elevator_90"), 0.0, 1usize),
        (cell(0.0, "nominal"), 1.0, 1),
        (cell(0.9, "nominal"), 0.0, 0),
    ] {
        let mut s = spec();
        s.improper_switching_probability = improper;
        let flight = SwitchingFlight::new(s).unwrap();
        let mut first: Option<(f64, usize)> = None;
        let out = flight
            .fly(&cell, &mut trial_rng(11, 3), &mut |sample| {
                if sample.controller != 0 && first.is_none() {
                    first = Some((sample.t, sample.controller));
                }
            })
            .unwrap();
        assert!(out.fdi.is_none(), "the oracle keeps no FDI record");
        let switch_time = out.drawn["switch_time"];
        assert_eq!(out.drawn["switched_to"], expected as f64);
        match first {
            Some((t, to)) => {
                assert_eq!(to, expected);
                assert!(
                    t >= switch_time - 1e-9 && t - 0.02 < switch_time,
                    "switched at {t} s for {switch_time} s"
                );
            }
            None => assert_eq!(expected, 0, "{} never switched", cell.controller),
        }
    }
}

fn observer_spec(threshold: f64) -> SwitchingCampaignSpec {
    let mut s = spec();
    // The fault from the start, as in the thesis campaigns: every crossing is a detection.
    s.flight.fault_time = 0.0;
    s.fdi = FdiMode::Observer;
    s.observer = Some(
        serde_json::from_value(serde_json::json!({
            "alpha": 10.0,
            "channels": ["elevator"],
            "thresholds": [threshold],
            "persistence": 0.1,
            "filter_time_constant": 0.5,
            "window": 2.0,
        }))
        .unwrap(),
    );
    s
}

/// The observer in the loop: no alarm from trim without a fault; with the thesis's initial
/// deviations a total elevator loss is found, named as the elevator and
/// stabilizer group (their B0 columns are nearly parallel), and the cell's controller
/// enters at the isolation (S_d = 5 s later).
#[test]
fn the_observer_finds_the_elevator_group_and_the_switch_follows_its_isolation() {
    let mut quiet = observer_spec(1e-3);
    quiet.initial_deviation = [0.0; 10];
    let flight = SwitchingFlight::new(quiet).unwrap();
    let out = flight
        .trial(&cell(0.0, "elevator_90"), &mut trial_rng(11, 0))
        .unwrap();
    let fdi = out.fdi.expect("observer flights keep an FDI record");
    assert!(!fdi.false_alarm && fdi.detect_time.is_none() && fdi.switch_time.is_none());
    assert!(!out.drawn.contains_key("detection_delay"));

    let flight = SwitchingFlight::new(observer_spec(1e-3)).unwrap();
    let out = flight
        .trial(&cell(1.0, "elevator_90"), &mut trial_rng(11, 0))
        .unwrap();
    let fdi = out.fdi.unwrap();
    let detect = fdi.detect_time.expect("detected");
    assert_eq!(fdi.detection_delay, Some(detect));
    assert!(
        !fdi.false_alarm,
        "a crossing after the onset is a detection"
    );
    assert_eq!(fdi.isolated.as_deref(), Some("elevator+stabilizer"));
    let isolate = fdi.isolate_time.unwrap();
    let switch = fdi.switch_time.expect("switched");
    assert!(
        isolate >= detect && (switch - (isolate + 5.0)).abs() < 0.02 + 1e-9,
        "detected {detect}, isolated {isolate}, switched {switch}"
    );
}

/// The slow divergence of a gain designed on the printed engine columns is gone for good:
/// with Figure 5.7's weights, initial-deviation box and step, the nominal gain designed on
/// the physical engine columns flies 4000 s fault-free (the printed-engine design's heading
/// mode would have grown by exp(0.0017 * 4000) = 900 by then) and ends at trim, in two
/// trials of the box.
#[test]
fn a_4000_second_fault_free_flight_ends_at_trim() {
    let mut s = spec();
    s.flight.duration = 4000.0;
    s.flight.dt = 0.01;
    s.fault_levels = vec![0.0];
    let flight = SwitchingFlight::new(s).unwrap();
    for trial in 0..2 {
        let mut first = [0.0f64; 10];
        let mut last = [0.0f64; 10];
        let mut end = 0.0f64;
        let outcome = flight
            .fly(
                &cell(0.0, "nominal"),
                &mut trial_rng(11, trial),
                &mut |sample| {
                    let d = |i: usize| (sample.x[i] - flight.x_trim[i]).abs();
                    end = end.max(sample.t);
                    for (i, f) in first.iter_mut().enumerate() {
                        if sample.t < 10.0 {
                            *f = f.max(d(i));
                        }
                    }
                    if sample.t >= 3900.0 {
                        for (i, l) in last.iter_mut().enumerate() {
                            *l = l.max(d(i));
                        }
                    }
                },
            )
            .unwrap();
        assert_eq!(
            outcome.verdict.indicator,
            Indicator::StableSafe,
            "trial {trial}: {:?}",
            outcome.verdict
        );
        assert!(end > 3999.0, "trial {trial}: the flight ended at {end} s");
        // The initial deviation is there, and over the last 100 s every state is within
        // 1e-9 of trim (SI units and radians) and a millionth of where it started.
        assert!(
            first[9] > 1.0,
            "trial {trial}: altitude deviation {first:?}"
        );
        for i in 0..10 {
            assert!(
                last[i] < 1e-9 && last[i] <= 1e-6 * first[i].max(1e-3),
                "trial {trial}, state {i}: {:e} over the last 100 s (start {:e})",
                last[i],
                first[i]
            );
        }
    }
}
