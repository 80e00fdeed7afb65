//! Effector position sensors in the loop: on a plant whose two effectors push the same state
//! (Theorem 1 sees one group), each effector's offset fault raises its own position residual
//! and no other, and the residual is the closed-form response of the actuator's lag.

use fdi_observer::*;
use ftc_core::injection::{ActuatorFaultKind, ScheduledFault};
use ftc_core::Plant;
use rand::SeedableRng;

const DT: f64 = 0.01;
const TAU: f64 = 0.1;
const RATE: f64 = 1.0;
const LIMIT: f64 = 0.5;

/// `ẋ = -x + a_0 + a_1`, each `a_i` a rate-limited lag toward its command (the B747's
/// actuator law): the two effectors' columns are identical, as the elevator's and the
/// stabilizer's nearly are.
struct TwinEffectors;

fn actuator() -> EffectorDynamics {
    EffectorDynamics {
        state: 0,
        scale: 1.0,
        min: -LIMIT,
        max: LIMIT,
        rate: RATE,
        time_constant: TAU,
        trim_position: 0.0,
        trim_command: 0.0,
    }
}

impl Plant for TwinEffectors {
    fn state_dim(&self) -> usize {
        3
    }
    fn input_dim(&self) -> usize {
        2
    }
    fn derivative(&self, _t: f64, x: &[f64], u: &[f64], xdot: &mut [f64]) {
        let a = actuator();
        xdot[0] = -x[0] + x[1] + x[2];
        xdot[1] = a.rate_toward(x[1], u[0]);
        xdot[2] = a.rate_toward(x[2], u[1]);
    }
}

fn monitor(noise: f64) -> SurfaceMonitor {
    SurfaceMonitor::new(
        SurfaceSensorDesign {
            effectors: vec![
                Some(EffectorDynamics {
                    state: 1,
                    ..actuator()
                }),
                Some(EffectorDynamics {
                    state: 2,
                    ..actuator()
                }),
            ],
            noise_std: vec![noise; 2],
            thresholds: vec![0.01; 2],
            persistence: 0.1,
            filter_time_constant: 0.1,
        },
        DT,
    )
    .unwrap()
}

/// Flies 3 s with `fault` from 1 s (none: fault-free), with or without the position
/// sensors; the gain is `u = 0.5 (0 - x)` on the one rigid state, on both effectors.
fn fly(plant: &TwinEffectors, fault: Option<ScheduledFault>, sensors: bool) -> SimulationOutcome {
    let a = faer::mat![[-1.0]];
    let b = faer::mat![[1.0, 1.0]];
    let c = faer::mat![[1.0]];
    let k = faer::mat![[-0.5], [-0.5]];
    let bank = ControllerBank::new(
        vec![BankedGain::new("nominal", k.as_ref(), vec![], "hand")],
        1,
        2,
    )
    .unwrap();
    // Theorem 1 can monitor one of two identical columns: the group's residual.
    let design = ResidualDesign {
        alpha: 10.0,
        channels: vec![0],
        inverse: InputInverse::default(),
    };
    let residual = ResidualGenerator::new(a.as_ref(), b.as_ref(), c.as_ref(), &design).unwrap();
    let thresholds = vec![ThresholdLevels {
        levels: vec![0.02],
        release_ratio: 0.5,
        persistence: 0.1,
    }];
    let detector =
        FaultDetector::new(&[0], thresholds, DetectorSettings::default(), 10.0, DT).unwrap();
    let faults = match fault {
        Some(f) => FaultSequence::new(vec![f], 2).unwrap(),
        None => FaultSequence::healthy(2),
    };
    let mut cl = ClosedLoop::new(
        Box::new(Rk4Stepper::new(plant, DT, 1).unwrap()),
        SensorModel::new(c.as_ref(), vec![], vec![]).unwrap(),
        residual,
        detector,
        bank,
        SupervisorConfig::default(),
        faults,
        LoopSettings {
            dt: DT,
            duration: 3.0,
            x0: vec![0.2, 0.0, 0.0],
            ..LoopSettings::default()
        },
    )
    .unwrap();
    if sensors {
        cl = cl.with_surface_sensors(monitor(0.0)).unwrap();
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    cl.run(&mut rng, &mut ()).unwrap()
}

fn stuck(input: usize, position: f64) -> ScheduledFault {
    ScheduledFault {
        input,
        start_time: 1.0,
        kind: ActuatorFaultKind::StuckAt { position },
    }
}

#[test]
fn each_effector_fault_fires_its_own_position_residual_only() {
    let plant = TwinEffectors;
    // (A floating surface, `u_F = 0`, is left out: this loop's command at 1 s is within the
    // 0.01 threshold of 0, so the surface sits near where it is commanded.)
    let kinds = |input: usize| {
        [
            stuck(input, 0.3),
            ScheduledFault {
                input,
                start_time: 1.0,
                kind: ActuatorFaultKind::HardOver {
                    position: -LIMIT,
                    rate: None,
                },
            },
        ]
    };
    for input in 0..2 {
        for fault in kinds(input) {
            // With the sensors: one position verdict, on the faulty effector; Theorem 1's
            // verdict on the group is held.
            let out = fly(&plant, Some(fault), true);
            let named: Vec<usize> = out.position_verdicts.iter().map(|v| v.input).collect();
            assert_eq!(named, vec![input], "{fault:?}: {:?}", out.position_verdicts);
            assert_eq!(
                out.verdicts.first().map(|v| v.input),
                Some(input),
                "{fault:?}"
            );
            assert!(out.verdicts.iter().all(|v| v.input == input), "{fault:?}");
            // Within two samples of the persistence after the onset (the rate limit moves
            // the surface 0.01 rad per sample, the threshold).
            let delay = out.position_verdicts[0].time - 1.0;
            assert!((0.1..0.2).contains(&delay), "{fault:?}: {delay}");
            // Without them: Theorem 1's group residual answers both effectors' faults, and
            // names input 0 whichever failed.
            let out = fly(&plant, Some(fault), false);
            assert!(out.position_verdicts.is_empty());
            assert!(
                out.threshold_crossings.iter().all(|d| d.input == 0)
                    && !out.threshold_crossings.is_empty(),
                "{fault:?}: {:?}",
                out.threshold_crossings
            );
        }
    }
    // A loss of effectiveness leaves the surface where it is commanded: no position verdict.
    let out = fly(
        &plant,
        Some(ScheduledFault {
            input: 1,
            start_time: 1.0,
            kind: ActuatorFaultKind::LossOfEffectiveness { eps: 0.8 },
        }),
        true,
    );
    assert!(
        out.position_verdicts.is_empty(),
        "{:?}",
        out.position_verdicts
    );
    // And in a fault-free flight no position residual rises: the model is the plant's
    // actuator law. (This toy residual design crosses on the initial 0.2 transient at 0.2 s,
    // a Theorem 1 false alarm, which is not held back since no position residual is raised.)
    let out = fly(&plant, None, true);
    assert!(out.position_verdicts.is_empty(), "{out:?}");
    assert!(out.held_verdicts.is_empty(), "{out:?}");
    assert!(
        out.threshold_crossings.iter().all(|d| d.time < 1.0),
        "{out:?}"
    );
}

#[test]
fn residual_is_the_lag_response_of_the_stuck_effector() {
    // The command stays 0 and the surface at 0 until a jam at P = 0.05 rad (below the rate
    // limit's reach: |P| / τ = 0.5 rad/s < 1 rad/s) from t_F = 1 s: the plant's surface
    // follows P (1 - e^{-(t - t_F)/τ}) while the model stays at 0, so the raw residual is that
    // lag response, and the filtered one its first-order filter (closed form below).
    let mut mon = monitor(0.0);
    let plant = TwinEffectors;
    let mut x = vec![0.0; 3];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    mon.start(&x, &mut rng);
    let mut ev = DetectorEvents::default();
    let p = 0.05;
    let a = 1.0 - (-DT / 0.1f64).exp();
    let z = -DT / TAU;
    let rk4_factor = 1.0 + z + z * z / 2.0 + z.powi(3) / 6.0 + z.powi(4) / 24.0;
    let mut expected_filtered = 0.0;
    let mut crossed: Option<f64> = None;
    let mut stepper = Rk4Stepper::new(&plant, DT, 1).unwrap();
    for k in 1..=150i32 {
        let t_prev = (k - 1) as f64 * DT;
        let u = if t_prev >= 1.0 { [0.0, p] } else { [0.0, 0.0] };
        stepper.step(t_prev, &mut x, &u);
        let t = k as f64 * DT;
        mon.update(t, &x, &[0.0, 0.0], &[], &mut rng, &mut ev);
        // The jam's command holds from the step that starts at 1.0 s: by sample k the
        // surface has moved n = k - 100 steps of RK4 on the linear lag (the rate limit is not
        // reached), each multiplying the distance to P by RK4's amplification factor R(-h/τ).
        let n = (k - 100).max(0);
        let lag = p * (1.0 - rk4_factor.powi(n));
        expected_filtered += a * (lag - expected_filtered);
        if expected_filtered >= 0.01 && crossed.is_none() {
            crossed = Some(t);
        }
        let r = mon.filtered_residuals();
        // The same arithmetic up to rounding.
        assert!(
            (r[1] - expected_filtered).abs() < 1e-12,
            "t = {t}: {} vs {expected_filtered}",
            r[1]
        );
        assert_eq!(r[0], 0.0, "t = {t}: the healthy effector's residual");
    }
    // It crossed the 0.01 threshold where the closed form does and held 0.1 s: one verdict,
    // effector 1.
    // 0.08 s after the jam: the filtered lag response reaches 0.01 at the eighth sample.
    let crossed = crossed.unwrap();
    assert!((crossed - 1.08).abs() < 1e-9, "{crossed}");
    assert_eq!(ev.verdicts.len(), 1);
    assert_eq!(ev.verdicts[0].input, 1);
    assert!(
        (ev.verdicts[0].detect_time - crossed).abs() < 1e-9,
        "{:?}",
        ev.verdicts[0]
    );
    assert!(
        (ev.verdicts[0].time - crossed - 0.1).abs() < 1e-9,
        "{:?}",
        ev.verdicts[0]
    );
    assert!(expected_filtered > 0.04);
}
