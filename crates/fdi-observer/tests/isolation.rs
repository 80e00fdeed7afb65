//! The sensor-isolation bank of `fdi_observer::isolation` on the campaigns' design model
//! (Appendix B with the physical engine columns, every state measured): its structure
//! matrix, steady gains, H∞ gains, noise and J1/J2 against `tests/data/isolation_reference.json`
//! (numpy/scipy: `scipy.linalg.null_space`, a frequency search, `scipy.integrate.quad`;
//! `tests/data/isolation_reference.py`), and the bank in the linear loop.

use fdi_observer::*;
use ftc_core::{ActuatorFaultKind, LinearModel, ScheduledFault};
use rand::SeedableRng;
use serde_json::Value;

fn model() -> LinearModel {
    LinearModel::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/models/b747_appendix_b_physical_engines.toml"
    ))
    .unwrap()
}

fn reference() -> Value {
    serde_json::from_str(include_str!("data/isolation_reference.json")).unwrap()
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn names(m: &LinearModel) -> (Vec<String>, Vec<String>) {
    (
        m.inputs.iter().map(|i| i.name.clone()).collect(),
        m.states.iter().map(|s| s.name.clone()).collect(),
    )
}

/// The bank of the reference: sensors p q r alpha phi theta psi h, every input decoupled,
/// α = 10, τ = 0.5 s, the documented noise; Theorem 1 on aileron and rudder.
fn bank(m: &LinearModel, r: &Value, threshold: f64) -> SensorIsolator {
    bank_deciding(m, r, threshold, StructureRule::Weak, None)
}

/// [`bank`] with the decision's structure rule and frozen-reading test given.
fn bank_deciding(
    m: &LinearModel,
    r: &Value,
    threshold: f64,
    structure: StructureRule,
    frozen: Option<FrozenTest>,
) -> SensorIsolator {
    let alpha = r["alpha"].as_f64().unwrap();
    let c = faer::Mat::<f64>::identity(10, 10);
    let design = ResidualDesign {
        alpha,
        channels: vec![1, 2],
        inverse: InputInverse::default(),
    };
    let gen = ResidualGenerator::new(m.a.as_ref(), m.b.as_ref(), c.as_ref(), &design).unwrap();
    let rows: Vec<(usize, Vec<f64>, f64)> = gen
        .residual_rows()
        .into_iter()
        .zip([1, 2])
        .map(|(row, ch)| (ch, row.iter().map(|v| v / alpha).collect(), 3e-3))
        .collect();
    let sensors: Vec<usize> = r["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap() as usize)
        .collect();
    let (inputs, states) = names(m);
    SensorIsolator::new(
        m.a.as_ref(),
        m.b.as_ref(),
        alpha,
        r["h"].as_f64().unwrap(),
        &SensorIsolationDesign {
            thresholds: vec![threshold; sensors.len()],
            sensors,
            decoupled_inputs: (0..8).collect(),
            persistence: 0.1,
            filter_time_constant: r["tau"].as_f64().unwrap(),
            decision_time: 0.5,
            noise_std: numbers(&r["sigma"]),
            structure,
            frozen,
        },
        &rows,
        &inputs,
        &states,
    )
    .unwrap()
}

fn close(what: &str, ours: f64, theirs: f64, rel: f64, abs: f64) {
    assert!(
        (ours - theirs).abs() <= rel * theirs.abs() + abs,
        "{what}: {ours:e} against scipy's {theirs:e}"
    );
}

#[test]
fn structure_gains_and_j2_match_scipy() {
    let m = model();
    let r = reference();
    let iso = bank(&m, &r, 1e-3);
    let rep = iso.report();
    let theirs = r["residuals"].as_array().unwrap();
    assert_eq!(rep.residuals.len(), theirs.len());
    for (ours, t) in rep.residuals.iter().zip(theirs) {
        let name = &ours.name;
        assert_eq!(
            ours.dimension as u64,
            t["dimension"].as_u64().unwrap(),
            "{name}"
        );
        let st: Vec<u8> = t["structure"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap() as u8)
            .collect();
        assert_eq!(ours.structure, st, "{name}: structure");
        for (f, (a, b)) in ours.dc_gain.iter().zip(numbers(&t["dc"])).enumerate() {
            close(&format!("{name} dc[{f}]"), *a, b, 1e-9, 1e-15);
        }
        for (f, (a, b)) in ours.sensitivity.iter().zip(numbers(&t["hinf"])).enumerate() {
            close(&format!("{name} hinf[{f}]"), *a, b, 1e-7, 1e-15);
        }
        close(
            &format!("{name} noise"),
            ours.noise_rms.unwrap(),
            t["noise_rms"].as_f64().unwrap(),
            1e-7,
            0.0,
        );
        close(
            &format!("{name} J1"),
            ours.j1.unwrap(),
            t["j1"].as_f64().unwrap(),
            1e-7,
            0.0,
        );
        close(
            &format!("{name} J2"),
            ours.j2.unwrap(),
            t["j2"].as_f64().unwrap(),
            1e-6,
            0.0,
        );
    }
    // What the structure says: every actuator and the V_TAS and beta sensors are hidden
    // from the sensor residuals (only the dynamic rows read V and beta, and the actuators
    // span those); p and phi share their column there (both enter only the phi equation).
    let (v, beta, p, phi) = (8 + 3, 8 + 5, 8, 8 + 6);
    for res in &rep.residuals[2..] {
        assert!(res.structure[..8].iter().all(|&s| s == 0), "{}", res.name);
        assert_eq!(
            (res.structure[v], res.structure[beta]),
            (0, 0),
            "{}",
            res.name
        );
        assert_eq!(res.structure[p], res.structure[phi], "{}", res.name);
    }
}

#[test]
fn the_per_sample_product_reads_only_the_kinematic_equations() {
    // Every input decoupled: the four surfaces and the engines span the six dynamic rows
    // (p, q, r, V, alpha, beta), so each residual is a combination of the phi, theta, psi
    // and h equations. The SVD's basis carries rounding on the others; the per-sample
    // product must not read it.
    let m = model();
    let iso = bank(&m, &reference(), 1e-3);
    let (_, states) = names(&m);
    let read: Vec<&str> = iso
        .outputs_read()
        .iter()
        .map(|&i| states[i].as_str())
        .collect();
    assert_eq!(read, ["phi", "theta", "psi", "h"]);
}

#[test]
fn hinf_of_a_sensor_fault_has_its_closed_form_limits() {
    // No filter: sup of α² (ω² a² + b²) / (ω² + α²) is max(α a, b).
    assert_eq!(isolation::sensor_hinf(0.0, 2.0, 10.0, 0.0), 2.0);
    assert_eq!(isolation::sensor_hinf(1.0, 2.0, 10.0, 0.0), 10.0);
    // Only a steady part: the gain is largest at ω = 0.
    assert!((isolation::sensor_hinf(0.0, 3.0, 10.0, 0.5) - 3.0).abs() < 1e-15);
    // Only the derivative part, α = 1/τ = 2: |R|² = 4 x / ((x + 4)(1 + x/4)) = 16 x / (x + 4)²,
    // largest at x = 4 (ω = 2) where it is 1.
    assert!((isolation::sensor_hinf(1.0, 0.0, 2.0, 0.5) - 1.0).abs() < 1e-15);
}

/// The linear B747 flown with the nominal LQR, noise-free, with the bank; a sensor or an
/// actuator fault at 5 s.
fn fly(sensor_faults: Vec<SensorFault>, actuator: Vec<ScheduledFault>) -> SimulationOutcome {
    fly_with(sensor_faults, actuator, 1e-4, 0.0)
}

/// [`fly`] with the bank's threshold and the actuator hold given. The bank holds, besides
/// the nominal gain, a copy of it labelled as designed for a total aileron and one for a
/// total rudder loss: the flight is the same whichever flies, and a verdict that reaches
/// the supervisor shows as a switch.
fn fly_with(
    sensor_faults: Vec<SensorFault>,
    actuator: Vec<ScheduledFault>,
    bank_threshold: f64,
    hold: f64,
) -> SimulationOutcome {
    let mut cl = loop_with(sensor_faults, actuator, Some(bank_threshold))
        .with_actuator_hold(hold)
        .unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    cl.run(&mut rng, &mut ()).unwrap()
}

/// The loop of [`fly_with`] before the hold, without the bank when `bank_threshold` is
/// `None`.
fn loop_with(
    sensor_faults: Vec<SensorFault>,
    actuator: Vec<ScheduledFault>,
    bank_threshold: Option<f64>,
) -> ClosedLoop<'static> {
    let m = model();
    let r = reference();
    let q = faer::Mat::<f64>::identity(10, 10);
    let rr = faer::Mat::<f64>::from_fn(8, 8, |i, j| {
        if i != j {
            0.0
        } else if i < 4 {
            1.0
        } else {
            1e-14
        }
    });
    let k = design::nominal_gain(
        "nominal",
        m.a.as_ref(),
        m.b.as_ref(),
        q.as_ref(),
        rr.as_ref(),
    )
    .unwrap();
    let relabelled = |name: &str, input: usize| {
        BankedGain::new(
            name,
            k.k.as_ref(),
            vec![DesignedFor {
                input,
                eps_max: 1.0,
            }],
            "the nominal gain, relabelled",
        )
    };
    let gains = vec![
        k.clone(),
        relabelled("aileron_100", 1),
        relabelled("rudder_100", 2),
    ];
    let bank_gains = ControllerBank::new(gains, 10, 8).unwrap();
    let c = faer::Mat::<f64>::identity(10, 10);
    let design = ResidualDesign {
        alpha: 10.0,
        channels: vec![1, 2],
        inverse: InputInverse::default(),
    };
    let gen = ResidualGenerator::new(m.a.as_ref(), m.b.as_ref(), c.as_ref(), &design).unwrap();
    let levels = ThresholdLevels {
        levels: vec![3e-3],
        release_ratio: 0.5,
        persistence: 0.1,
    };
    let detector = FaultDetector::new(
        &[1, 2],
        vec![levels.clone(), levels],
        DetectorSettings {
            filter_time_constant: 0.5,
            ..DetectorSettings::default()
        },
        10.0,
        0.01,
    )
    .unwrap();
    let mut x0 = vec![0.0; 10];
    x0[0] = 0.01;
    x0[6] = 0.05;
    let cl = ClosedLoop::new(
        Box::new(ZohStepper::new(m.a.as_ref(), m.b.as_ref(), 0.01).unwrap()),
        SensorModel::new(c.as_ref(), vec![], sensor_faults).unwrap(),
        gen,
        detector,
        bank_gains,
        SupervisorConfig {
            fixed_target: None,
            ..SupervisorConfig::default()
        },
        FaultSequence::new(actuator, 8).unwrap(),
        LoopSettings {
            dt: 0.01,
            duration: 12.0,
            x0,
            ..LoopSettings::default()
        },
    )
    .unwrap();
    match bank_threshold {
        Some(t) => cl.with_sensor_isolation(bank(&m, &r, t)).unwrap(),
        None => cl,
    }
}

/// The loop of [`loop_with`] with the bank at threshold 3e-3 (the campaigns') deciding by
/// `structure` and `frozen`, and the actuator hold; flown once.
fn fly_deciding(
    sensor_faults: Vec<SensorFault>,
    structure: StructureRule,
    frozen: Option<FrozenTest>,
    hold: f64,
) -> SimulationOutcome {
    let (m, r) = (model(), reference());
    let mut cl = loop_with(sensor_faults, vec![], None)
        .with_sensor_isolation(bank_deciding(&m, &r, 3e-3, structure, frozen))
        .unwrap()
        .with_actuator_hold(hold)
        .unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    cl.run(&mut rng, &mut ()).unwrap()
}

#[test]
fn a_slow_theta_drift_is_named_theta_by_the_steady_structure() {
    // 0.1 deg/s on theta from 5 s: in theta's own equation it is the constant rate, 0.58 of
    // the threshold; in the altitude equation it grows. The weak structure counts the two
    // residuals that read theta's equation (not_alpha, not_h) as misses and names h; the
    // steady one sees them at 0.58 of the threshold (a changing fault's share) and names
    // theta, whose own residual stayed quiet.
    let drift = vec![SensorFault {
        output: 7,
        start_time: 5.0,
        kind: SensorFaultKind::Drift {
            rate: 0.0017453292519943295,
        },
    }];
    for (rule, named) in [(StructureRule::Weak, 9), (StructureRule::Steady, 7)] {
        let out = fly_deciding(drift.clone(), rule, None, 0.0);
        let v = out.sensor_verdicts.first().expect("a sensor verdict");
        assert_eq!(v.output, named, "{rule:?}: {v:?}");
        assert!(v.time > 5.0 && v.time < 9.0, "{rule:?}: {v:?}");
    }
}

#[test]
fn a_frozen_yaw_rate_is_named_by_its_missing_variation_and_switches_no_gain() {
    // r frozen at 5 s: the controller flies on the frozen reading, Theorem 1's rudder
    // residual (its r equation sees the missing yaw acceleration) gives a verdict at 6.99 s,
    // and the kinematic residuals, which see r only through |r - r(5 s)|, stay quiet. The
    // steady structure alone lets the verdict through after the 1.75 s hold (the rudder's
    // gain at 8.74 s); with the frozen-reading test the verdict asks the bank, whose r
    // reading has not moved for more than 0.5 s, so r is named as the verdict comes and the
    // verdict is held.
    let frozen = vec![SensorFault {
        output: 2,
        start_time: 5.0,
        kind: SensorFaultKind::Freezing,
    }];
    let without = fly_deciding(frozen.clone(), StructureRule::Steady, None, 1.75);
    assert!(
        without.sensor_verdicts.is_empty(),
        "{:?}",
        without.sensor_verdicts
    );
    assert_eq!(without.switches.len(), 1, "{:?}", without.switches);
    assert_eq!(without.switches[0].to, 2);
    let test = FrozenTest {
        window: 0.5,
        tolerance: 0.0,
    };
    let with = fly_deciding(frozen, StructureRule::Steady, Some(test), 1.75);
    let v = with.sensor_verdicts.first().expect("r named");
    assert_eq!(v.output, 2, "{v:?}");
    assert!(v.time > 5.5 && v.time < 7.5, "{v:?}");
    assert!(with.switches.is_empty(), "{:?}", with.switches);
    assert!(with.verdicts.is_empty(), "{:?}", with.verdicts);
    assert!(
        with.held_verdicts.iter().any(|h| h.input == 2),
        "{:?}",
        with.held_verdicts
    );
}

#[test]
fn several_still_readings_name_none_and_the_structure_decides() {
    // A tolerance of 1 (rad/s, rad, m/s, m) makes every reading of this flight count as
    // still: no single reading stands out, so the frozen-reading test names none and the
    // residuals decide; a q bias of 0.005 rad/s is named q (output 1), not the first still
    // reading (p, output 0).
    let test = FrozenTest {
        window: 0.5,
        tolerance: 1.0,
    };
    let bias = vec![SensorFault {
        output: 1,
        start_time: 5.0,
        kind: SensorFaultKind::Bias { value: 0.005 },
    }];
    let out = fly_deciding(bias, StructureRule::Steady, Some(test), 0.0);
    let v = out.sensor_verdicts.first().expect("q named");
    assert_eq!(v.output, 1, "{v:?}");
}

#[test]
fn a_biased_sensor_is_excluded_and_an_actuator_fault_is_not_taken_for_one() {
    // On the linear model the sensor residuals are exactly blind to the actuators: a clean
    // flight and a 50 % rudder loss raise none of them.
    let clean = fly(vec![], vec![]);
    assert!(
        clean.sensor_verdicts.is_empty(),
        "{:?}",
        clean.sensor_verdicts
    );
    let rudder = fly(
        vec![],
        vec![ScheduledFault {
            input: 2,
            start_time: 5.0,
            kind: ActuatorFaultKind::LossOfEffectiveness { eps: 0.5 },
        }],
    );
    assert!(rudder.sensor_verdicts.is_empty());
    // A 0.01 rad bias on theta (its column is unique): named within a second, no
    // actuator verdict reaches the supervisor.
    for (output, value) in [(7usize, 0.01), (1, 0.005), (2, 0.005)] {
        let out = fly(
            vec![SensorFault {
                output,
                start_time: 5.0,
                kind: SensorFaultKind::Bias { value },
            }],
            vec![],
        );
        let v = out
            .sensor_verdicts
            .first()
            .unwrap_or_else(|| panic!("sensor {output}: none"));
        assert_eq!(v.output, output);
        assert!(v.time > 5.0 && v.time < 6.5, "sensor {output}: {}", v.time);
        assert!(out.switches.is_empty());
    }
}

#[test]
fn bad_sensor_isolation_keys_are_named() {
    let m = model();
    let section = |si: &str| -> simulation::spec::FdiSection {
        serde_json::from_str(&format!(
            r#"{{"alpha": 10.0, "channels": ["aileron"], "thresholds": [0.01], "sensor_isolation": {si}}}"#
        ))
        .unwrap()
    };
    let err = |si: &str| {
        simulation::sensor_isolation_from(&section(si), &m, &[])
            .unwrap_err()
            .to_string()
    };
    let e = err(r#"{"sensors": ["p", "gamma"], "threshold": 1e-3}"#);
    assert!(
        e.contains("fdi.sensor_isolation.sensors[1]") && e.contains("gamma"),
        "{e}"
    );
    let e = err(r#"{"sensors": ["p"], "threshold": -1.0}"#);
    assert!(e.contains("fdi.sensor_isolation.threshold"), "{e}");
    let e = err(r#"{"sensors": ["p", "P"], "threshold": 1e-3}"#);
    assert!(e.contains("named twice"), "{e}");
    let e = err(r#"{"sensors": ["p"], "threshold": 1e-3, "sensor_thresholds": {"q": 1e-3}}"#);
    assert!(e.contains("sensor_thresholds.q"), "{e}");
    for (si, key, value) in [
        (
            r#"{"sensors": ["p"], "threshold": 1e-3, "structure": "strong"}"#,
            "fdi.sensor_isolation.structure",
            "strong",
        ),
        (
            r#"{"sensors": ["p"], "threshold": 1e-3, "frozen_tolerance": 0.01}"#,
            "fdi.sensor_isolation.frozen_tolerance",
            "frozen_window",
        ),
        (
            r#"{"sensors": ["p"], "threshold": 1e-3, "frozen_window": 0.0}"#,
            "fdi.sensor_isolation.frozen_window",
            "0",
        ),
        (
            r#"{"sensors": ["p"], "threshold": 1e-3, "frozen_window": 0.5, "frozen_tolerance": -1.0}"#,
            "fdi.sensor_isolation.frozen_tolerance",
            "-1",
        ),
    ] {
        let e = err(si);
        assert!(e.contains(key) && e.contains(value), "{e}");
    }
    let hold = |si: &str| simulation::actuator_hold_from(&section(si));
    for bad in ["-0.5", "-1e-9"] {
        let e = hold(&format!(
            r#"{{"sensors": ["p"], "threshold": 1e-3, "hold": {bad}}}"#
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("fdi.sensor_isolation.hold"), "{e}");
    }
    assert_eq!(
        hold(r#"{"sensors": ["p"], "threshold": 1e-3, "hold": 1.5}"#).unwrap(),
        1.5
    );
    assert_eq!(
        hold(r#"{"sensors": ["p"], "threshold": 1e-3}"#).unwrap(),
        0.0
    );
    let ok = simulation::sensor_isolation_from(
        &section(r#"{"sensors": ["p", "theta"], "threshold": 1e-3, "sensor_thresholds": {"theta": 2e-3}}"#),
        &m,
        &[],
    )
    .unwrap()
    .unwrap();
    assert_eq!(ok.sensors, vec![0, 7]);
    assert_eq!(ok.thresholds, vec![1e-3, 2e-3]);
    assert_eq!(ok.decoupled_inputs, (0..8).collect::<Vec<_>>());
}

#[test]
fn an_actuator_verdict_waits_for_the_bank_and_is_dropped_when_it_names_a_sensor() {
    let frozen_r = || {
        vec![SensorFault {
            output: 2,
            start_time: 5.0,
            kind: SensorFaultKind::Freezing,
        }]
    };
    let near = |a: f64, b: f64| (a - b).abs() < 1e-9;
    // The bank at 1e-3 names a frozen r 1.31 s after the rudder residual's verdict: without
    // a hold the supervisor switches to the rudder gain for a healthy rudder.
    let now = fly_with(frozen_r(), vec![], 1e-3, 0.0);
    let v = now.verdicts.first().expect("the rudder residual's verdict");
    assert_eq!(v.input, 2);
    assert!(near(v.time, 6.99), "{v:?}");
    assert_eq!(now.switches.len(), 1);
    assert_eq!(now.switches[0].to, 2);
    let s = now.sensor_verdicts.first().expect("r is named");
    assert_eq!(s.output, 2);
    assert!(near(s.time, 8.3), "{s:?}");
    // A 1.5 s hold outlasts that gap: the verdict is dropped, no gain switches, r is named
    // at the same time (the relabelled gains fly alike, so the flight is the same).
    let held = fly_with(frozen_r(), vec![], 1e-3, 1.5);
    assert!(held.switches.is_empty(), "{:?}", held.switches);
    assert!(held.verdicts.is_empty(), "{:?}", held.verdicts);
    assert_eq!(held.held_verdicts.len(), 1);
    assert_eq!(held.held_verdicts[0].input, 2);
    assert!(near(held.held_verdicts[0].time, 6.99));
    assert_eq!(held.sensor_verdicts.first().map(|s| s.output), Some(2));
    assert!(near(held.sensor_verdicts[0].time, 8.3));
    // A 1 s hold does not: the verdict reaches the supervisor 1 s late, before the bank.
    let short = fly_with(frozen_r(), vec![], 1e-3, 1.0);
    assert_eq!(short.switches.len(), 1);
    assert!(near(short.switches[0].time, 7.99), "{:?}", short.switches);
    assert!(short.held_verdicts.is_empty());

    // An actuator fault raises no sensor residual on the linear model: its verdict goes on,
    // `hold` s later, with the same estimate and crossing time. (A rudder stuck 1 deg off
    // trim: the loop barely moves the rudder after 5 s, so a loss of effectiveness there
    // would show in no residual.)
    let rudder = || {
        vec![ScheduledFault {
            input: 2,
            start_time: 5.0,
            kind: ActuatorFaultKind::StuckAt {
                position: 1f64.to_radians(),
            },
        }]
    };
    let at_once = fly_with(vec![], rudder(), 1e-3, 0.0);
    let later = fly_with(vec![], rudder(), 1e-3, 1.5);
    let (a, b) = (
        at_once
            .verdicts
            .first()
            .expect("the stuck rudder is isolated"),
        later.verdicts.first().expect("and still is with the hold"),
    );
    assert_eq!((a.input, b.input), (2, 2));
    assert!(near(b.time, a.time + 1.5), "{a:?} {b:?}");
    assert_eq!(a.detect_time, b.detect_time);
    assert_eq!(a.eps, b.eps);
    assert_eq!(later.switches.len(), 1);
    assert!(near(later.switches[0].time, at_once.switches[0].time + 1.5));
    assert_eq!(later.switches[0].to, 2);
    assert!(later.sensor_verdicts.is_empty() && later.held_verdicts.is_empty());

    // Refused: a negative or non-finite hold, and a hold with no bank to wait for.
    for bad in [-0.1, f64::NAN, f64::INFINITY] {
        let e = loop_with(vec![], vec![], Some(1e-3))
            .with_actuator_hold(bad)
            .err()
            .expect("refused")
            .to_string();
        assert!(e.contains("sensor_isolation.hold"), "{e}");
    }
    let e = loop_with(vec![], vec![], None)
        .with_actuator_hold(1.0)
        .err()
        .expect("refused")
        .to_string();
    assert!(e.contains("does not have"), "{e}");
}
