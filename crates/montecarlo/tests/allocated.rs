//! The allocated servo loop (`montecarlo::allocated`) on the nonlinear B747: its design
//! verified, a 4000 s fault-free flight that settles, an engine-out flight whose heading
//! the integrators hold, and a stuck rudder the oracle allocator holds. `explore` (ignored)
//! prints the flights of both variants and the nominal gain for seven faults.

use crate::common;

use common::{study, thesis_spec, Flights};
use montecarlo::campaign::{trial_rng, Cell};
use montecarlo::flight::{SwitchingCampaignSpec, SwitchingFlight};
use montecarlo::judge::{DecidingTest, Indicator};

const DEG: f64 = std::f64::consts::PI / 180.0;

fn spec(actuator: &str, duration: f64, faults: serde_json::Value) -> SwitchingCampaignSpec {
    let mut s = thesis_spec(
        actuator,
        &[1.0],
        &[],
        1,
        7,
        Flights {
            duration,
            dt: 0.01,
            fault_time: 10.0,
        },
    );
    s.faults = serde_json::from_value(faults).expect("templates parse");
    let mut a = montecarlo::allocated::AllocatedSpec::default();
    {
        use montecarlo::allocated::AllocationMode::*;
        a.allocation = vec![Passive, Oracle, Estimated];
    }
    if let Ok(w) = std::env::var("VW") {
        let v: Vec<f64> = w.split(',').map(|x| x.parse().unwrap()).collect();
        a.virtual_weights = [v[0], v[1], v[2], v[3]];
    }
    if let Ok(w) = std::env::var("TT") {
        a.transfer_time = w.parse().unwrap();
    }
    if let Ok(w) = std::env::var("EW") {
        let v: Vec<f64> = w.split(',').map(|x| x.parse().unwrap()).collect();
        a.effector_weights.copy_from_slice(&v);
    }
    if let Ok(w) = std::env::var("IW") {
        let v: Vec<f64> = w.split(',').map(|x| x.parse().unwrap()).collect();
        a.integral_weights = [v[0], v[1], v[2]];
    }
    s.allocated = Some(a);
    s
}

fn report(f: &SwitchingFlight, label: &str) {
    for name in ["nominal", "lqi_passive", "lqi_oracle"] {
        let cell = Cell::new(1.0, name);
        let mut last = Vec::new();
        let mut max_phi = 0.0f64;
        let out = f
            .fly(&cell, &mut trial_rng(7, 0), &mut |s| {
                max_phi = max_phi.max(s.x[6].abs());
                last.push((s.t, s.x.to_vec()));
            })
            .unwrap();
        let n = last.len();
        let (t1, x1) = &last[n - 1];
        let (t0, x0) = &last[n.saturating_sub(3001)];
        println!(
            "{label} {name}: {:?} margin {:.3} term {} end {} psi rate last 30 s {:.3e} deg/s phi {:.3} max phi {:.2} h {:.3} V {:.3}",
            out.verdict.indicator, out.verdict.margin, out.verdict.margin_term, t1,
            (x1[8] - x0[8]) / (t1 - t0) * 57.3, x1[6] * 57.3, max_phi * 57.3, x1[9], x1[3]
        );
    }
}

#[test]
#[ignore]
fn explore() {
    let cases = [
        (
            "engines12",
            "engine1",
            serde_json::json!([
            {"input": "engine1", "kind": "engine_failure", "remaining": 0.0, "start_time": 10.0},
            {"input": "engine2", "kind": "engine_failure", "remaining": 0.0, "start_time": 12.0}]),
        ),
        (
            "rudder_at_10deg",
            "rudder",
            serde_json::json!([
            {"input": "rudder", "kind": "stuck_at", "position": 0.17453292519943295, "start_time": 10.0}]),
        ),
        (
            "rudder_ho_25pc",
            "rudder",
            serde_json::json!([
            {"input": "rudder", "kind": "hard_over", "position": 0.109, "start_time": 10.0}]),
        ),
        (
            "rudder_ho_50pc",
            "rudder",
            serde_json::json!([
            {"input": "rudder", "kind": "hard_over", "position": 0.218, "start_time": 10.0}]),
        ),
        (
            "rudder_ho_100pc",
            "rudder",
            serde_json::json!([
            {"input": "rudder", "kind": "hard_over", "position": 0.436, "start_time": 10.0}]),
        ),
        (
            "elevator_at_-5deg",
            "elevator",
            serde_json::json!([
            {"input": "elevator", "kind": "stuck_at", "position": -0.0873, "start_time": 10.0}]),
        ),
        (
            "elevator_at_-10deg",
            "elevator",
            serde_json::json!([
            {"input": "elevator", "kind": "stuck_at", "position": -0.1745, "start_time": 10.0}]),
        ),
    ];
    for (label, act, faults) in cases {
        let f = SwitchingFlight::new(spec(act, 200.0, faults)).expect("builds");
        report(&f, label);
    }
}

/// What a test reads of a flight: the verdict, the heading rate over its last 30 s (deg/s),
/// the largest bank after `after` s (deg), and the last altitude and speed deviations.
struct Flown {
    indicator: Indicator,
    heading_rate: f64,
    max_bank_after: f64,
    end: f64,
    dh: f64,
    dv: f64,
}

fn fly(f: &SwitchingFlight, controller: &str, after: f64) -> Flown {
    let mut samples: Vec<(f64, f64)> = Vec::new();
    let mut max_bank = 0.0f64;
    let mut last = [0.0; 10];
    let out = f
        .fly(
            &Cell::new(1.0, controller),
            &mut trial_rng(7, 0),
            &mut |s| {
                if s.t >= after {
                    max_bank = max_bank.max(s.x[6].abs() / DEG);
                }
                samples.push((s.t, s.x[8]));
                last.copy_from_slice(&s.x[..10]);
            },
        )
        .unwrap();
    let (t1, psi1) = *samples.last().unwrap();
    let (t0, psi0) = *samples
        .iter()
        .find(|(t, _)| *t >= t1 - 30.0 - 1e-9)
        .unwrap();
    Flown {
        indicator: out.verdict.indicator,
        heading_rate: ((psi1 - psi0) / (t1 - t0) / DEG).abs(),
        max_bank_after: max_bank,
        end: t1,
        dh: last[9] - f.x_trim[9],
        dv: last[3] - f.x_trim[3],
    }
}

/// The LQI is the CARE's, its spectrum rechecked by a dense eigenvalue solve; the
/// unsaturated allocator attains `v` (the `p q r V` rows of `B P` are the identity up to
/// the `1/γ` of the WLS trade-off); with any one effector lost the linear loop stays
/// stable, passive or oracle.
#[test]
fn the_servo_design_is_verified() {
    let f = SwitchingFlight::new(spec("rudder", 60.0, serde_json::json!([]))).unwrap();
    let d = f.servo.as_ref().unwrap();
    println!("largest real part {}", d.checked_max_real_part);
    assert!(d.care_residual < 1e-12, "{}", d.care_residual);
    assert!(
        d.checked_max_real_part < -0.01,
        "{}",
        d.checked_max_real_part
    );
    assert!((d.checked_max_real_part - d.max_real_part).abs() < 1e-9);
    let model = ftc_core::model::LinearModel::from_toml_str(
        b747_dynamics::calibration::APPENDIX_B_PHYSICAL_ENGINES_TOML,
    )
    .unwrap();
    for (i, &row) in montecarlo::allocated::VIRTUAL_ROWS.iter().enumerate() {
        for j in 0..4 {
            let bp: f64 = (0..8).map(|k| model.b[(row, k)] * d.p[(k, j)]).sum();
            let want = if i == j { 1.0 } else { 0.0 };
            assert!((bp - want).abs() < 1e-3, "B P [{row}, {j}] = {bp}");
        }
    }
    for p in d.sweep(&[0.5, 1.0]).unwrap() {
        assert!(
            p.passive_max_real_part < 0.0 && p.oracle_max_real_part < 0.0,
            "{p:?}"
        );
    }
}

/// The judge's growth test on the longest flight: fault-free for 4000 s, the servo loop
/// converges (the trend of the derivative norm decays) or comes to rest, and ends at trim,
/// integrators and all, to 1e-6 m and m/s.
#[test]
fn a_4000_second_fault_free_flight_settles() {
    let mut s = spec("rudder", 4000.0, serde_json::json!([]));
    s.fault_levels = vec![0.0];
    let f = SwitchingFlight::new(s).unwrap();
    let mut last = [0.0f64; 10];
    let out = f
        .fly(
            &Cell::new(0.0, "lqi_oracle"),
            &mut trial_rng(11, 0),
            &mut |s| {
                if s.t >= 3900.0 {
                    for (l, (x, t)) in last.iter_mut().zip(s.x.iter().zip(&f.x_trim)) {
                        *l = l.max((x - t).abs());
                    }
                }
            },
        )
        .unwrap();
    let v = &out.verdict;
    assert_eq!(v.indicator, Indicator::StableSafe, "{v:?}");
    assert!(
        matches!(
            v.decision.test,
            DecidingTest::Converged | DecidingTest::AtRest
        ),
        "{v:?}"
    );
    assert!(v.end_time > 3999.0, "{}", v.end_time);
    // At rest (the derivative norm below the judge's floor, 1e-9) the fitted rate is
    // the trend of roundoff; a converging flight's must be negative.
    if v.decision.test == DecidingTest::Converged {
        assert!(v.growth_rate.is_some_and(|g| g < 0.0), "{v:?}");
    }
    for (i, l) in last.iter().enumerate() {
        assert!(*l < 1e-6, "state {i}: {l:e} over the last 100 s");
    }
}

/// Engines 1 and 2 flame out (the left wing): the integrators hold heading, altitude and
/// speed, so over the last 30 s of a 200 s flight the heading turns at less than 1e-4
/// deg/s (the issue asks below 0.01) in both variants; the nominal LQR, proportional only,
/// still turns at more than 1e-3 deg/s and has lost over 10 m of altitude and 2 m/s.
#[test]
fn after_an_engine_out_on_one_wing_the_heading_holds() {
    let f = SwitchingFlight::new(spec(
        "engine1",
        200.0,
        serde_json::json!([
            {"input": "engine1", "kind": "engine_failure", "remaining": 0.0, "start_time": 10.0},
            {"input": "engine2", "kind": "engine_failure", "remaining": 0.0, "start_time": 12.0},
        ]),
    ))
    .unwrap();
    for name in ["lqi_passive", "lqi_oracle"] {
        let r = fly(&f, name, 0.0);
        assert_eq!(r.indicator, Indicator::StableSafe, "{name}");
        assert!(r.heading_rate < 1e-4, "{name}: {} deg/s", r.heading_rate);
        assert!(
            r.dh.abs() < 0.05 && r.dv.abs() < 0.01,
            "{name}: dh {} dV {}",
            r.dh,
            r.dv
        );
    }
    let nominal = fly(&f, "nominal", 0.0);
    assert!(nominal.heading_rate > 1e-3, "{}", nominal.heading_rate);
    assert!(
        nominal.dh < -10.0 && nominal.dv < -2.0,
        "dh {} dV {}",
        nominal.dh,
        nominal.dv
    );
}

/// A rudder stuck at 10 deg (recoverable: `recover_rudder_runaway` finds trims up to
/// ±22.53 deg, docs/recoverability.md): the oracle allocator, told the rudder is stuck there
/// at its isolation, balances it with the ailerons and differential thrust; the bank stays
/// within 3 deg after the fault and the heading rate over the last 30 s is below 1e-4 deg/s.
/// The passive allocator keeps asking the stuck rudder and is driven into a growing
/// oscillation (its heading still turns at more than 0.01 deg/s at the end).
#[test]
fn the_oracle_holds_a_stuck_rudder() {
    let f = SwitchingFlight::new(spec(
        "rudder",
        200.0,
        serde_json::json!([
            {"input": "rudder", "kind": "stuck_at", "position": 10.0 * DEG, "start_time": 10.0},
        ]),
    ))
    .unwrap();
    let oracle = fly(&f, "lqi_oracle", 10.0);
    assert_eq!(oracle.indicator, Indicator::StableSafe);
    assert!(oracle.max_bank_after < 3.0, "{} deg", oracle.max_bank_after);
    assert!(oracle.heading_rate < 1e-4, "{} deg/s", oracle.heading_rate);
    let passive = fly(&f, "lqi_passive", 10.0);
    assert_ne!(passive.indicator, Indicator::StableSafe);
    assert!(
        passive.heading_rate > 1e-2,
        "{} deg/s at {} s",
        passive.heading_rate,
        passive.end
    );
}

/// The estimated variant is told only which effector failed: the observer's offset
/// estimate takes the place of the oracle's true position. A rudder stuck at 10 deg is held
/// (bank within 3.6 deg, heading rate below 1e-4 deg/s), and an elevator jammed at 16 deg
/// (nose up) isolated 3 s late stays inside the safe set's load factors (0..2.5 g) with a
/// margin: 0.45..1.81 g. The estimate starts at the last command and takes about 1.5 s to
/// reach the jam; each of its moves is transferred as the isolation is, so the demand does
/// not step with it (before that, and with the stabilizer's allocator weight at 0.3, the same
/// flight was 0.22..1.66 g); with the weights of the first design the servo loop left the
/// safe set (`jam_sweep`).
#[test]
fn the_estimated_offset_holds_a_stuck_rudder_and_a_jammed_elevator() {
    let f = SwitchingFlight::new(spec(
        "rudder",
        200.0,
        serde_json::json!([
            {"input": "rudder", "kind": "stuck_at", "position": 10.0 * DEG, "start_time": 10.0},
        ]),
    ))
    .unwrap();
    let est = fly(&f, "lqi_estimated", 10.0);
    assert_eq!(est.indicator, Indicator::StableSafe);
    println!("rudder at 10 deg: max bank {} deg", est.max_bank_after);
    assert!(est.max_bank_after < 3.6, "{} deg", est.max_bank_after);
    assert!(est.heading_rate < 1e-4, "{} deg/s", est.heading_rate);
    let mut s = spec(
        "elevator",
        90.0,
        serde_json::json!([
            {"input": "elevator", "kind": "stuck_at", "position": 16.0 * DEG, "start_time": 10.0},
        ]),
    );
    s.detection_delay = [3.0, 3.0];
    let f = SwitchingFlight::new(s).unwrap();
    let out = f
        .fly(
            &Cell::new(1.0, "lqi_estimated"),
            &mut trial_rng(7, 0),
            &mut |_| {},
        )
        .unwrap();
    let e = out.verdict.extremes.unwrap();
    println!(
        "16 deg jam: {} .. {} g",
        e.min_load_factor, e.max_load_factor
    );
    assert_eq!(
        out.verdict.indicator,
        Indicator::StableSafe,
        "{:?}",
        out.verdict
    );
    assert!(
        e.min_load_factor > 0.35 && e.max_load_factor < 1.9,
        "{} .. {} g",
        e.min_load_factor,
        e.max_load_factor
    );
}

/// The servo's keys are checked with the key in the message.
#[test]
fn the_servo_keys_are_checked() {
    let mut s = spec("rudder", 60.0, serde_json::json!([]));
    s.allocated.as_mut().unwrap().integral_weights[1] = -1.0;
    let e = SwitchingFlight::new(s).err().unwrap().to_string();
    assert_eq!(
        e,
        "allocated.integral_weights[1] = -1: an LQR weight must be finite and >= 0"
    );
    let mut s = spec("rudder", 60.0, serde_json::json!([]));
    s.allocated.as_mut().unwrap().allocation = vec![];
    let e = SwitchingFlight::new(s).err().unwrap().to_string();
    assert!(
        e.starts_with("allocated.allocation = 0: name at least one"),
        "{e}"
    );
}

/// How long the flight of `montecarlo/flight60s` and of `flight60s_allocated` is flown
/// (the judge flies on past 60 s until its verdict settles), to read the benchmark by.
#[test]
#[ignore]
fn bench_flight_lengths() {
    let mut s = thesis_spec(
        "elevator",
        &[0.9],
        &[0.9],
        1,
        5007,
        Flights {
            duration: 60.0,
            dt: 0.01,
            fault_time: 0.0,
        },
    );
    s.allocated = Some(Default::default());
    let f = SwitchingFlight::new(s).unwrap();
    for name in ["elevator_90", "lqi_oracle"] {
        let out = f
            .trial(&Cell::new(0.9, name), &mut trial_rng(5007, 3))
            .unwrap();
        println!(
            "{name}: end {} s, {:?}",
            out.verdict.end_time, out.verdict.decision
        );
    }
}

/// Prints one elevator-jam flight of the servo loop and of the nominal gain, every
/// 0.1 s around the onset: the load factor, q, θ, the surfaces and the engines.
/// `JAM_DEG` sets the jam (default 12), `CTRL` the controllers (comma-separated).
#[test]
#[ignore]
fn trace_elevator_jam() {
    let jam: f64 = std::env::var("JAM_DEG").map_or(12.0, |s| s.parse().unwrap());
    let (act, faults) = match std::env::var("FAULTS") {
        // Another fault: `ACT=rudder FAULTS='[{"input": "rudder", ..}]'`.
        Ok(j) => (
            std::env::var("ACT").unwrap_or_else(|_| "elevator".into()),
            serde_json::from_str(&j).unwrap(),
        ),
        Err(_) => (
            "elevator".to_string(),
            serde_json::json!([
                {"input": "elevator", "kind": "stuck_at", "position": jam * DEG, "start_time": 10.0},
            ]),
        ),
    };
    let f = SwitchingFlight::new(spec(&act, 60.0, faults)).unwrap();
    let ctrls = std::env::var("CTRL").unwrap_or_else(|_| "nominal,lqi_oracle".into());
    for name in ctrls.split(',') {
        let mut k = 0usize;
        let out = f
            .fly(&Cell::new(1.0, name), &mut trial_rng(7, 0), &mut |s| {
                k += 1;
                if (s.t > 9.5 && s.t < 16.0 && k.is_multiple_of(10)) || k.is_multiple_of(200) {
                    let u = s.u_applied;
                    println!(
                        "{name} t {:6.2} nz {:5.2} q {:6.2} th {:6.2} al {:5.2} phi {:6.2} V {:6.2} h {:7.1} | el {:6.2} ai {:6.2} ru {:6.2} st {:6.2} | e {:5.2} {:5.2} {:5.2} {:5.2} MN",
                        s.t, s.load_factor, s.x[1] / DEG, s.x[7] / DEG, s.x[4] / DEG, s.x[6] / DEG,
                        s.x[3] - f.x_trim[3], s.x[9] - f.x_trim[9], u[0] / DEG, u[1] / DEG, u[2] / DEG, u[3] / DEG,
                        u[4] * 1e-6, u[5] * 1e-6, u[6] * 1e-6, u[7] * 1e-6
                    );
                }
            })
            .unwrap();
        println!("{name}: {:?}", out.verdict);
    }
}

/// Elevator jams from -5 to 17 deg at 10 s, isolated `TD` s later (default 3, the study's
/// longest): each controller's verdict and load-factor extremes, one line per jam.
#[test]
#[ignore]
fn jam_sweep() {
    let td: f64 = std::env::var("TD").map_or(3.0, |s| s.parse().unwrap());
    let ctrls = std::env::var("CTRL").unwrap_or_else(|_| "nominal,lqi_passive,lqi_oracle".into());
    let f = SwitchingFlight::new(spec("elevator", 60.0, serde_json::json!([]))).unwrap();
    for p in f.servo.as_ref().unwrap().sweep(&[0.5, 1.0]).unwrap() {
        if p.passive_max_real_part.max(p.oracle_max_real_part) > -0.02 {
            println!("{p:?}");
        }
    }
    for jam in [-5.0, -3.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 14.0, 16.0] {
        let mut s = spec(
            "elevator",
            90.0,
            serde_json::json!([
                {"input": "elevator", "kind": "stuck_at", "position": jam * DEG, "start_time": 10.0},
            ]),
        );
        s.detection_delay = [td, td];
        let f = SwitchingFlight::new(s).unwrap();
        let mut line = format!("jam {jam:5.1}:");
        for name in ctrls.split(',') {
            let out = f
                .fly(&Cell::new(1.0, name), &mut trial_rng(7, 0), &mut |_| {})
                .unwrap();
            let e = out.verdict.extremes.unwrap();
            line += &format!(
                " | {name} {:?} nz [{:.2}, {:.2}] dh {:.0}",
                out.verdict.indicator, e.min_load_factor, e.max_load_factor, e.max_altitude_loss
            );
        }
        println!("{line}");
    }
}

/// An aileron stuck at 10 deg (recoverable: `recover_stuck_aileron` finds a trim over its
/// whole travel). Without the aileron the unsaturated allocator buys the roll acceleration
/// with the rudder's rolling moment and its yaw cancelled by differential thrust, behind
/// the engines' 1.5 s lag: the linear loop with the effectors' lags is unstable, and every
/// oracle and estimated flight of `recover_stuck_aileron_allocated` diverged in bank. At the
/// isolation the allocator re-weights the rows that now cost more than healthy (roll to
/// 0.0091, yaw to 0.094; pitch and speed stay 1): the lagged loop's slowest mode is then
/// -0.074 1/s, and both variants hold the bank within 10 deg after the fault (7.9 and 8.0).
#[test]
fn a_stuck_aileron_is_held_by_reweighting_the_roll_demand() {
    let f = SwitchingFlight::new(spec(
        "aileron",
        200.0,
        serde_json::json!([
            {"input": "aileron", "kind": "stuck_at", "position": 10.0 * DEG, "start_time": 10.0},
        ]),
    ))
    .unwrap();
    let d = f.servo.as_ref().unwrap();
    let mut law = d.law(montecarlo::allocated::AllocationMode::Oracle, 0.01);
    fdi_observer::ControlLaw::reset(&mut law);
    assert!(law.lagged_mode().is_nan());
    assert_eq!(law.virtual_weights(), [1.0; 4]);
    let applied = [0.0, 10.0 * DEG, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    fdi_observer::ControlLaw::isolated(
        &mut law,
        10.0,
        1,
        Some(&ftc_core::injection::ActuatorFaultKind::Stuck),
        &applied,
    );
    let w = law.virtual_weights();
    println!("W_v {w:?}, lagged mode {}", law.lagged_mode());
    // Roll 0.0091 and yaw 0.094 (without the aileron's yaw the yaw demand costs more too);
    // pitch and speed keep 1.
    assert!(w[0] > 0.005 && w[0] < 0.015, "{w:?}");
    assert!(w[2] > 0.05 && w[2] < 0.15, "{w:?}");
    assert_eq!([w[1], w[3]], [1.0, 1.0], "{w:?}");
    assert!(law.lagged_mode() < 0.0, "{}", law.lagged_mode());
    for name in ["lqi_oracle", "lqi_estimated"] {
        let r = fly(&f, name, 10.0);
        println!(
            "{name}: max bank {} deg, heading rate {} deg/s",
            r.max_bank_after, r.heading_rate
        );
        assert_eq!(r.indicator, Indicator::StableSafe, "{name}");
        assert!(r.max_bank_after < 10.0, "{name}: {} deg", r.max_bank_after);
    }
}

/// The engagement prefilter (`reference_time`): the drawn start of the flight
/// `fig5_7_allocated` lost in its 20 % cell with `lqi_passive` (h +9.84 m, V -1.83 m/s,
/// α -0.0099 rad, θ +0.0045 rad, the elevator at 80 % from 0 s). With the reference at
/// trim from the first sample (`reference_time = 0`) the regulator's answer to the altitude
/// and speed errors pitches the nose down to a load factor below 0 g within a second (out
/// of the safe set); with the reference starting where the aircraft is (the default 10 s)
/// the same flight stays above 0.6 g and below 1.1 g.
#[test]
fn the_reference_prefilter_softens_the_start() {
    let x0 = [
        ("x0.p", 0.009513587107727853),
        ("x0.q", -0.004987082549885722),
        ("x0.r", 0.004962369452153479),
        ("x0.V_TAS", -1.8305852945400822),
        ("x0.alpha", -0.009938681547512469),
        ("x0.beta", -0.0075211754643367355),
        ("x0.phi", 0.03825978627074056),
        ("x0.theta", 0.004457162021992218),
        ("x0.h", 9.84228989815703),
    ];
    let mut extremes = Vec::new();
    for reference_time in [0.0, 10.0] {
        let mut s = thesis_spec(
            "elevator",
            &[0.2],
            &[],
            1,
            5007,
            Flights {
                duration: 120.0,
                dt: 0.01,
                fault_time: 0.0,
            },
        );
        s.initial_deviation = [0.0; 10];
        s.detection_delay = [0.9683550633045419; 2];
        s.random = x0
            .iter()
            .map(|(path, v)| {
                serde_json::from_value(serde_json::json!({"path": path, "uniform": [v, v + 1e-12]}))
                    .unwrap()
            })
            .collect();
        s.allocated = Some(montecarlo::allocated::AllocatedSpec {
            reference_time,
            ..Default::default()
        });
        let f = SwitchingFlight::new(s).unwrap();
        let out = f
            .fly(
                &Cell::new(0.2, "lqi_passive"),
                &mut trial_rng(5007, 0),
                &mut |_| {},
            )
            .unwrap();
        let e = out.verdict.extremes.unwrap();
        println!(
            "reference_time {reference_time}: {:?}, {:.3} .. {:.3} g",
            out.verdict.indicator, e.min_load_factor, e.max_load_factor
        );
        extremes.push((out.verdict.indicator, e.min_load_factor, e.max_load_factor));
    }
    assert_eq!(extremes[0].0, Indicator::StableUnsafe, "{extremes:?}");
    assert!(extremes[0].1 < 0.0, "{extremes:?}");
    assert_eq!(extremes[1].0, Indicator::StableSafe, "{extremes:?}");
    assert!(extremes[1].1 > 0.6 && extremes[1].2 < 1.1, "{extremes:?}");
}

/// Prints one trial of `recover_stabilizer_runaway_allocated` (`TRIAL`, its record's
/// `index`; `CTRL` the cell's controller; `PINS=detection_delay=0.3,..` replaces draws;
/// `TT` the transfer time; `EW` the effector weights; `T0`, `T1`, `EVERY` the samples
/// printed) and its verdict:
/// `TRIAL=151 CTRL=lqi_oracle T0=6.8 T1=9 cargo test --release -p montecarlo --test
/// allocated -- --ignored trace_stabilizer_runaway --nocapture`.
#[test]
#[ignore]
fn trace_stabilizer_runaway() {
    let mut spec = study("recover_stabilizer_runaway_allocated");
    if let Ok(w) = std::env::var("TT") {
        spec.allocated.as_mut().unwrap().transfer_time = w.parse().unwrap();
    }
    if let Ok(w) = std::env::var("EW") {
        let v: Vec<f64> = w.split(',').map(|x| x.parse().unwrap()).collect();
        spec.allocated
            .as_mut()
            .unwrap()
            .effector_weights
            .copy_from_slice(&v);
    }
    let trial: u64 = std::env::var("TRIAL").unwrap().parse().unwrap();
    let ctrl = std::env::var("CTRL").unwrap();
    let mut pins = std::collections::BTreeMap::new();
    if let Ok(p) = std::env::var("PINS") {
        for kv in p.split(',') {
            let (k, v) = kv.split_once('=').unwrap();
            pins.insert(k.to_string(), v.parse::<f64>().unwrap());
        }
    }
    let f = SwitchingFlight::new(spec.clone()).unwrap();
    let t0: f64 = std::env::var("T0").map_or(0.0, |s| s.parse().unwrap());
    let t1: f64 = std::env::var("T1").map_or(1e9, |s| s.parse().unwrap());
    let every: usize = std::env::var("EVERY").map_or(10, |s| s.parse().unwrap());
    let mut k = 0usize;
    let out = f
        .fly_pinned(&Cell::new(1.0, &ctrl), &mut trial_rng(spec.seed, trial), &pins, &mut |s| {
            k += 1;
            if s.t >= t0 && s.t <= t1 && k.is_multiple_of(every) {
                let u = s.u_applied;
                println!(
                    "t {:6.2} nz {:5.2} q {:6.2} th {:6.2} al {:5.2} V {:6.2} h {:7.1} | el {:6.2} st {:6.2} | e {:5.2} {:5.2} {:5.2} {:5.2} MN",
                    s.t, s.load_factor, s.x[1] / DEG, s.x[7] / DEG, s.x[4] / DEG,
                    s.x[3] - f.x_trim[3], s.x[9] - f.x_trim[9], u[0] / DEG, u[3] / DEG,
                    u[4] * 1e-6, u[5] * 1e-6, u[6] * 1e-6, u[7] * 1e-6
                );
            }
        })
        .unwrap();
    println!("{:?}", out.verdict.indicator);
    println!("{:?}", out.verdict.extremes);
    println!("{:?} {:?}", out.verdict.first_unsafe, out.verdict.margin);
}

/// The `[campaign]` of `recover_stabilizer_runaway_allocated.toml`, without its search, with
/// the stabilizer's allocator weight `stabilizer_weight`.
fn stabilizer_runaway(stabilizer_weight: f64) -> SwitchingFlight {
    let mut spec = study("recover_stabilizer_runaway_allocated");
    spec.allocated.as_mut().unwrap().effector_weights[3] = stabilizer_weight;
    SwitchingFlight::new(spec).unwrap()
}

/// Two flights `recover_stabilizer_runaway_allocated` lost, flown on their records' streams
/// (the record's `index`), each recoverable (a trim exists) and each lost by the servo loop's
/// design, not by the physics:
///
/// - trial 224, `lqi_estimated`: the stabilizer runs to +2.73 deg (nose up) at 17.80 s and is
///   declared 1.93 s later. Until then the allocator drove the stabilizer's command to its
///   -12 deg stop, so the estimate starts there, 14.7 deg from the truth, and converges in
///   about 1.5 s; when each move of the estimate went straight to the elevator, the elevator
///   swung nose down to -12.7 deg and the load factor to -0.22 g. With every move transferred
///   as the isolation is (the bumpless transfer), the flight is stable and safe, also at the
///   stabilizer weight 0.3 the study lost it with.
/// - trial 168, `lqi_oracle`: a runaway to -8.71 deg (nose down, 0.4 deg inside the trim
///   limit) declared 1.18 s after onset. With the stabilizer's allocator weight at 0.3 the
///   unsaturated allocator gave the failed stabilizer most of the pitch demand: the elevator
///   was under 2 deg for the first 0.2 s and the load factor left the safe set 1.0 s after
///   onset, before the declaration (-0.04 g). At the default 0.5 the elevator takes its
///   share at once and the flight is saved.
#[test]
fn the_servo_saves_the_stabilizer_runaways_it_lost() {
    let fly = |f: &SwitchingFlight, controller: &str, trial: u64| {
        let out = f
            .fly(
                &Cell::new(1.0, controller),
                &mut trial_rng(f.spec.seed, trial),
                &mut |_| {},
            )
            .unwrap();
        let e = out.verdict.extremes.unwrap();
        println!(
            "{controller} trial {trial}: {:?}, {:.3} .. {:.3} g, drawn {:?}",
            out.verdict.indicator, e.min_load_factor, e.max_load_factor, out.drawn
        );
        (out.verdict.indicator, e.min_load_factor, out.drawn)
    };
    let old = stabilizer_runaway(0.3);
    let (indicator, nz, drawn) = fly(&old, "lqi_estimated", 224);
    assert!(
        (drawn["faults[0].position"] / DEG - 2.733).abs() < 1e-3,
        "{drawn:?}"
    );
    assert_eq!(indicator, Indicator::StableSafe);
    assert!(nz > 0.2, "{nz} g");
    let (indicator, nz, drawn) = fly(&old, "lqi_oracle", 168);
    assert!(
        (drawn["faults[0].position"] / DEG + 8.708).abs() < 1e-3,
        "{drawn:?}"
    );
    assert_eq!(indicator, Indicator::StableUnsafe);
    assert!(nz < 0.0, "{nz} g");
    let new = stabilizer_runaway(0.5);
    let (indicator, nz, _) = fly(&new, "lqi_oracle", 168);
    assert_eq!(indicator, Indicator::StableSafe);
    assert!(nz > 0.0, "{nz} g");
}

/// The fin and rudder lost at 10 s (damage preset `vertical_tail_loss`, the rudder's loss
/// beside it), the servo loop with its three variants, the damaged design's yaw weight
/// `recover_vertical_tail_loss_allocated`'s (100); `redesign = false` keeps the intact
/// design after the damage.
fn tail_loss(duration: f64, redesign: bool) -> SwitchingFlight {
    tail_loss_spec(duration, redesign, Some([1.0, 0.1, 100.0, 1.0]))
        .map(SwitchingFlight::new)
        .unwrap()
        .expect("the tail-loss flight builds")
}

fn tail_loss_spec(
    duration: f64,
    redesign: bool,
    virtual_weights: Option<[f64; 4]>,
) -> Option<SwitchingCampaignSpec> {
    let mut s = spec(
        "rudder",
        duration,
        serde_json::json!([
            {"input": "rudder", "kind": "loss_of_effectiveness", "eps": 1.0, "start_time": 10.0},
        ]),
    );
    s.damage = Some(
        serde_json::from_value(serde_json::json!({ "preset": "vertical_tail_loss" }))
            .expect("the damage parses"),
    );
    let a = s.allocated.as_mut()?;
    if !redesign {
        a.damaged.redesign = Some(false);
    }
    a.damaged.virtual_weights = virtual_weights;
    Some(s)
}

/// With the intact design's weights the design on the damaged aircraft is stable without
/// the effectors' lags and not with them: refused, with the numbers.
#[test]
fn a_damaged_design_unstable_with_the_lags_is_refused() {
    let e = SwitchingFlight::new(tail_loss_spec(30.0, true, None).unwrap())
        .err()
        .expect("refused");
    let text = e.to_string();
    assert!(
        text.starts_with("campaign.allocated.damaged: the LQI on the damaged aircraft's model is stable without the effectors' lags (max Re λ = -0.0535 1/s) and not with them (surfaces 0.05 s, engines 1.5 s): max Re λ = +0.0216 1/s"),
        "{text}"
    );
    let bad = tail_loss_spec(30.0, true, Some([1.0, 0.1, 0.0, 1.0])).unwrap();
    assert_eq!(
        SwitchingFlight::new(bad)
            .err()
            .expect("refused")
            .to_string(),
        "allocated.damaged.virtual_weights[2] = 0: an LQR input weight must be finite and > 0"
    );
    // A fault drawn per flight would give every flight another damaged model.
    let mut drawn = tail_loss_spec(30.0, true, Some([1.0, 0.1, 100.0, 1.0])).unwrap();
    drawn.faults = serde_json::from_value(serde_json::json!([
        {"input": "rudder", "kind": "loss_of_effectiveness", "eps": {"uniform": [0.5, 1.0]}},
    ]))
    .unwrap();
    let text = SwitchingFlight::new(drawn)
        .err()
        .expect("refused")
        .to_string();
    assert!(
        text.starts_with("campaign.allocated.damaged: faults[0].eps is drawn per flight"),
        "{text}"
    );
}

/// The committed reference of the design on the damaged aircraft
/// (`tests/data/damaged_servo.json`): the damaged model, the design's `K` and `P`, the
/// intact design's, and the eigenvalues numpy gives for both lagged loops
/// (`tests/data/make_damaged_servo_reference.py`, which assembles the loops itself).
fn reference() -> serde_json::Value {
    serde_json::from_str(include_str!("data/damaged_servo.json")).expect("the reference parses")
}

fn matrix(v: &serde_json::Value) -> Vec<Vec<f64>> {
    serde_json::from_value(v.clone()).expect("a matrix of rows")
}

fn rows(m: &faer::Mat<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

fn assert_close(what: &str, got: &[Vec<f64>], want: &[Vec<f64>], rel: f64) {
    let scale = want
        .iter()
        .flatten()
        .fold(0.0f64, |a, b| a.max(b.abs()))
        .max(f64::MIN_POSITIVE);
    assert_eq!(got.len(), want.len(), "{what}: rows");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert_eq!(g.len(), w.len(), "{what}: row {i}");
        for (j, (a, b)) in g.iter().zip(w).enumerate() {
            assert!(
                (a - b).abs() <= rel * b.abs() + 1e-9 * scale,
                "{what}[{i}][{j}] = {a} against {b}"
            );
        }
    }
}

/// Without the fin the lateral motion diverges open loop (the recoverability's PBH test
/// finds the Dutch roll at +0.1055 ± 0.26i 1/s, reached by the ailerons and differential
/// thrust). The design on the damaged aircraft's own model at its trim is verified: the
/// CARE's loop by a dense eigenvalue solve, and the loop with the effectors' lags (engines
/// 1.5 s) stable, where the intact design's regulator and allocator on the same damaged
/// model with the same lags are not. The matrices are the committed reference's to 1e-6,
/// and both lagged loops' slowest modes are numpy's (`np.linalg.eigvals` of the loop the
/// script assembles from them) to 1e-6 1/s.
#[test]
fn the_design_on_the_damaged_aircraft_holds_the_lagged_loop_the_intact_one_loses() {
    let f = tail_loss(30.0, true);
    assert_eq!(f.damaged_servo.len(), 1, "one fault level, one design");
    let d = &f.damaged_servo[0].1;
    let r = &d.report;
    assert_eq!(
        d.inputs,
        vec![2],
        "the rudder's isolation declares the damage"
    );
    assert_eq!(r.open_loop_unstable.len(), 1, "{:?}", r.open_loop_unstable);
    let [re, im] = r.open_loop_unstable[0];
    assert!(
        (re - 0.1055).abs() < 5e-4 && (im - 0.26).abs() < 0.01,
        "{re} {im}"
    );
    assert!(r.care_residual < 1e-10, "{}", r.care_residual);
    assert!(
        (r.checked_max_real_part - r.max_real_part).abs() < 1e-8,
        "{r:?}"
    );
    assert!(
        r.checked_max_real_part < 0.0 && r.lagged_max_real_part < 0.0,
        "{r:?}"
    );
    assert!(r.intact_lagged_max_real_part > 0.0, "{r:?}");

    let want = reference();
    let intact = f.servo.as_ref().unwrap();
    let model = b747_dynamics::trim::linearize(
        &b747_dynamics::damage::apply(
            &b747_dynamics::Aircraft::b747(),
            &b747_dynamics::damage::vertical_tail_loss(&b747_dynamics::Aircraft::b747()),
        )
        .unwrap(),
        &b747_dynamics::TrimPoint {
            x: r.trim_x,
            u: r.trim_u,
            residual: 0.0,
            iterations: 0,
        },
    );
    assert_close("A", &rows(&model.a), &matrix(&want["a"]), 1e-6);
    assert_close("B", &rows(&model.b), &matrix(&want["b"]), 1e-6);
    assert_close("K", &rows(&d.design.k), &matrix(&want["k"]), 1e-6);
    assert_close("P", &rows(&d.design.p), &matrix(&want["p"]), 1e-6);
    assert_close(
        "K intact",
        &rows(&intact.k),
        &matrix(&want["k_intact"]),
        1e-6,
    );
    let numpy = |key: &str| want[key].as_f64().expect("a number");
    assert!(
        (r.lagged_max_real_part - numpy("lagged_max_real_part")).abs() < 1e-6,
        "{} against numpy's {}",
        r.lagged_max_real_part,
        numpy("lagged_max_real_part")
    );
    assert!(
        (r.intact_lagged_max_real_part - numpy("intact_lagged_max_real_part")).abs() < 1e-6,
        "{} against numpy's {}",
        r.intact_lagged_max_real_part,
        numpy("intact_lagged_max_real_part")
    );
}

/// Writes `tests/data/damaged_servo.json`'s matrices (the script adds numpy's eigenvalues):
/// `cargo test --release -p montecarlo --test integration -- --ignored dump_damaged_servo`.
#[test]
#[ignore]
fn dump_damaged_servo() {
    let f = tail_loss(30.0, true);
    let d = &f.damaged_servo[0].1;
    let r = &d.report;
    let intact = f.servo.as_ref().unwrap();
    let ac = b747_dynamics::damage::apply(
        &b747_dynamics::Aircraft::b747(),
        &b747_dynamics::damage::vertical_tail_loss(&b747_dynamics::Aircraft::b747()),
    )
    .unwrap();
    let model = b747_dynamics::trim::linearize(
        &ac,
        &b747_dynamics::TrimPoint {
            x: r.trim_x,
            u: r.trim_u,
            residual: 0.0,
            iterations: 0,
        },
    );
    let out = serde_json::json!({
        "a": rows(&model.a),
        "b": rows(&model.b),
        "k": rows(&d.design.k),
        "p": rows(&d.design.p),
        "scale": d.design.scale,
        "k_intact": rows(&intact.k),
        "b_intact": rows(&ftc_core::model::LinearModel::from_toml_str(
            b747_dynamics::calibration::APPENDIX_B_PHYSICAL_ENGINES_TOML,
        ).unwrap().b),
        "scale_intact": intact.scale,
        "w_u": intact.problem.w_u(),
        "gamma": intact.problem.gamma(),
        "effectiveness": [1.0, 1.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0],
        "lag": [0.05, 0.05, 0.05, 0.05, 1.5, 1.5, 1.5, 1.5],
        "rust_lagged_max_real_part": r.lagged_max_real_part,
        "rust_intact_lagged_max_real_part": r.intact_lagged_max_real_part,
    });
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/damaged_servo.json");
    std::fs::write(&path, serde_json::to_string_pretty(&out).unwrap()).unwrap();
    println!("wrote {}", path.display());
}

/// The loss of the vertical tail at 10 s, declared 0.2-1 s later, one flight of 90 s flown
/// by the oracle variant with and without the switch to the damaged aircraft's design. On
/// that design it is stable and safe, the bank within 3 deg after the fault and the
/// sideslip over 40-90 s within 0.01 deg and decaying (its peak over 80-90 s below that over
/// 40-50 s); on the intact design (`redesign = false`) the same flight is unstable (the
/// judge flies it on to 360 s), its sideslip oscillation over 40-90 s above 0.05 deg and
/// growing (its linear loop on the damaged model, with the lags, at +0.0016 1/s).
#[test]
fn the_oracle_holds_the_loss_of_the_vertical_tail_on_the_damaged_design() {
    let fly_it = |f: &SwitchingFlight| {
        // Peak |bank| after the fault, and peak |sideslip| per 10 s window.
        let mut bank = 0.0f64;
        let mut beta = [0.0f64; 9];
        let out = f
            .fly(
                &Cell::new(1.0, "lqi_oracle"),
                &mut trial_rng(7, 0),
                &mut |s| {
                    if s.t >= 10.0 {
                        bank = bank.max((s.x[6] - f.x_trim[6]).abs() / DEG);
                    }
                    if let Some(b) = beta.get_mut((s.t / 10.0) as usize) {
                        *b = b.max((s.x[5] - f.x_trim[5]).abs() / DEG);
                    }
                },
            )
            .unwrap();
        (out.verdict, bank, beta)
    };
    let (held, bank, beta) = fly_it(&tail_loss(90.0, true));
    assert_eq!(held.indicator, Indicator::StableSafe, "{held:?}");
    assert!(bank < 3.0, "bank {bank} deg");
    let late = beta[4..].iter().fold(0.0f64, |a, &b| a.max(b));
    assert!(late < 0.01 && beta[8] < beta[4], "sideslip {beta:?} deg");
    let (lost, _, beta_i) = fly_it(&tail_loss(90.0, false));
    assert_eq!(lost.indicator, Indicator::Unstable, "{lost:?}");
    let low = beta_i[4..].iter().fold(f64::INFINITY, |a, &b| a.min(b));
    assert!(
        low > 0.05 && beta_i[8] > beta_i[4],
        "sideslip {beta_i:?} deg"
    );
}
