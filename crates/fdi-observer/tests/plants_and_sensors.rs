//! The same loop through the `Plant` seam (fixed-step RK4, as a nonlinear plant would fly)
//! and with sensor faults.

use crate::common;

use common::*;
use fdi_observer::*;
use rand::SeedableRng;

#[test]
fn rk4_through_the_plant_trait_agrees_with_the_exact_zero_order_hold() {
    let m = model();
    let mut zoh = ZohStepper::from_model(&m, DT).unwrap();
    let mut rk4 = Rk4Stepper::new(&m, DT, 4).unwrap();
    let mut x1 = vec![0.01, -0.02, 0.005, 1.0, 0.01, -0.01, 0.05, 0.02, 0.0, 3.0];
    let mut x2 = x1.clone();
    let u = [0.01, -0.02, 0.015, 0.0, 0.0, 0.0, 0.0, 0.0];
    let mut worst = 0.0f64;
    for k in 0..2000 {
        let t = k as f64 * DT;
        zoh.step(t, &mut x1, &u);
        rk4.step(t, &mut x2, &u);
        for (a, b) in x1.iter().zip(&x2) {
            worst = worst.max((a - b).abs() / (1.0 + a.abs()));
        }
    }
    // RK4 local error ~ (h/4)^5 |A|^5 / 120 per step; 20 s of flight stays far below 1e-9.
    assert!(worst < 1e-9, "relative difference {worst:e}");
}

#[test]
fn an_rk4_step_from_the_known_derivative_is_the_same_step() {
    // The loop hands the stepper the derivative it evaluated for the recorder; starting the
    // first stage from it must not change a bit, with one substep or several.
    let m = model();
    for substeps in [1, 3] {
        let mut plain = Rk4Stepper::new(&m, DT, substeps).unwrap();
        let mut reused = Rk4Stepper::new(&m, DT, substeps).unwrap();
        let mut x1 = vec![0.01, -0.02, 0.005, 1.0, 0.01, -0.01, 0.05, 0.02, 0.0, 3.0];
        let mut x2 = x1.clone();
        let mut xdot = vec![0.0; 10];
        for k in 0..500 {
            let t = k as f64 * DT;
            let u = [
                0.01 * (t * 2.0).sin(),
                -0.02,
                0.015,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            ];
            plain.step(t, &mut x1, &u);
            reused.derivative(t, &x2, &u, &mut xdot);
            reused.step_from(t, &mut x2, &u, &xdot);
            assert_eq!(x1, x2, "step {k}, {substeps} substeps");
        }
        // And the state moved: the comparison is not of two untouched vectors.
        assert!(x1[3] != 1.0);
    }
}

fn loop_with(stepper: Box<dyn Stepper + '_>, sensor_faults: Vec<SensorFault>) -> SimulationOutcome {
    let m = model();
    let c = identity(10);
    let design = ResidualDesign {
        alpha: ALPHA,
        channels: vec![AILERON, RUDDER],
        inverse: InputInverse::default(),
    };
    let residual = ResidualGenerator::new(m.a.as_ref(), m.b.as_ref(), c.as_ref(), &design).unwrap();
    let thr = ThresholdLevels {
        levels: THRESHOLDS.to_vec(),
        release_ratio: 0.5,
        persistence: 0.1,
    };
    let detector = FaultDetector::new(
        &[AILERON, RUDDER],
        vec![thr.clone(), thr],
        settings(),
        ALPHA,
        DT,
    )
    .unwrap();
    let mut cl = ClosedLoop::new(
        stepper,
        SensorModel::new(c.as_ref(), NOISE_STD.to_vec(), sensor_faults).unwrap(),
        residual,
        detector,
        bank(&m),
        supervisor(),
        FaultSequence::new(vec![loe(RUDDER, 35.0, 0.6)], 8).unwrap(),
        LoopSettings {
            dt: DT,
            duration: 60.0,
            x0: vec![0.0; 10],
            tracking: Some(tracking()),
            ..LoopSettings::default()
        },
    )
    .unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    cl.run(&mut rng, &mut ()).unwrap()
}

#[test]
fn the_closed_loop_flies_any_plant_the_same_way() {
    let m = model();
    let exact = loop_with(Box::new(ZohStepper::from_model(&m, DT).unwrap()), vec![]);
    let rk4 = loop_with(Box::new(Rk4Stepper::new(&m, DT, 2).unwrap()), vec![]);
    assert_eq!(exact.detections.len(), 1);
    assert_eq!(rk4.detections.len(), 1);
    assert!((exact.detections[0].detect_time - rk4.detections[0].detect_time).abs() < 1e-9);
    let (a, b) = (
        exact.detections[0].estimated_eps.unwrap(),
        rk4.detections[0].estimated_eps.unwrap(),
    );
    assert!((a - b).abs() < 1e-6, "{a} vs {b}");
    for (x, y) in exact.max_abs_state.iter().zip(&rk4.max_abs_state) {
        assert!((x - y).abs() <= 1e-6 * (1.0 + x.abs()));
    }
}

#[test]
fn sensor_faults_disturb_the_residuals_they_feed() {
    // Theorem 1 assumes healthy sensors: a yaw-rate bias enters e, hence r = α B⁺ C⁺ e,
    // directly (a step of α B_S⁺ e_r d), and the detector, which only knows actuators, blames
    // one. A bias on the altitude, which B_S⁺ does not read, leaves the lateral residuals alone.
    let m = model();
    let yaw_bias = SensorFault {
        output: 2,
        start_time: 20.0,
        kind: SensorFaultKind::Bias { value: 2e-3 },
    };
    let o = loop_with(
        Box::new(ZohStepper::from_model(&m, DT).unwrap()),
        vec![yaw_bias],
    );
    let first = o.threshold_crossings.first().expect("the bias is seen");
    assert!(first.time >= 20.0 && first.time < 21.0, "{first:?}");
    let h_bias = SensorFault {
        output: 9,
        start_time: 20.0,
        kind: SensorFaultKind::Bias { value: 5.0 },
    };
    let o = loop_with(
        Box::new(ZohStepper::from_model(&m, DT).unwrap()),
        vec![h_bias],
    );
    assert!(
        o.threshold_crossings.iter().all(|c| c.time >= 35.0),
        "{:?}",
        o.threshold_crossings
    );
    let frozen_phi = SensorFault {
        output: PHI,
        start_time: 10.0,
        kind: SensorFaultKind::Freezing,
    };
    let o = loop_with(
        Box::new(ZohStepper::from_model(&m, DT).unwrap()),
        vec![frozen_phi],
    );
    assert_eq!(o.stop, StopReason::Completed);
}

#[test]
fn one_loop_reruns_with_other_faults_delays_and_initial_states() {
    // What a Monte Carlo trial does: build once, change the draws, run again.
    let m = model();
    let c = identity(10);
    let design = ResidualDesign {
        alpha: ALPHA,
        channels: vec![AILERON, RUDDER],
        inverse: InputInverse::default(),
    };
    let thr = ThresholdLevels {
        levels: THRESHOLDS.to_vec(),
        release_ratio: 0.5,
        persistence: 0.1,
    };
    let mut cl = ClosedLoop::new(
        Box::new(ZohStepper::from_model(&m, DT).unwrap()),
        SensorModel::new(c.as_ref(), vec![], vec![]).unwrap(),
        ResidualGenerator::new(m.a.as_ref(), m.b.as_ref(), c.as_ref(), &design).unwrap(),
        FaultDetector::new(
            &[AILERON, RUDDER],
            vec![thr.clone(), thr],
            settings(),
            ALPHA,
            DT,
        )
        .unwrap(),
        bank(&m),
        supervisor(),
        FaultSequence::healthy(8),
        LoopSettings {
            dt: DT,
            duration: 50.0,
            x0: vec![0.0; 10],
            tracking: Some(tracking()),
            ..LoopSettings::default()
        },
    )
    .unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let healthy = cl.run(&mut rng, &mut ()).unwrap();
    assert!(healthy.detections.is_empty());
    cl.set_faults(FaultSequence::new(vec![loe(RUDDER, 35.0, 0.4)], 8).unwrap());
    cl.set_supervisor(SupervisorConfig {
        switching_delay: 5.0,
        ..supervisor()
    })
    .unwrap();
    let faulty = cl.run(&mut rng, &mut ()).unwrap();
    assert_eq!(faulty.detections.len(), 1);
    let s = faulty.switches[0];
    assert!((s.time - s.decided_at - 5.0).abs() < DT);
    // Same loop, run again: the same answer (every part is reset by run).
    let again = cl.run(&mut rng, &mut ()).unwrap();
    assert_eq!(again.switches, faulty.switches);
    assert!(cl.set_initial_state(vec![0.0; 3]).is_err());
    cl.set_initial_state(vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.0])
        .unwrap();
    let from_sideslip = cl.run(&mut rng, &mut ()).unwrap();
    assert!(from_sideslip.max_abs_state[5] >= 0.01);
}

#[test]
fn input_limits_clip_the_command_and_are_not_taken_for_a_fault() {
    // Table A.1: rudder +-25 deg, aileron (inboard) +-20 deg; a 30 deg roll command drives
    // the surfaces into their limits. The observer sees the clipped command, so no alarm.
    let m = model();
    let c = identity(10);
    let design = ResidualDesign {
        alpha: ALPHA,
        channels: vec![AILERON, RUDDER],
        inverse: InputInverse::default(),
    };
    let thr = ThresholdLevels {
        levels: THRESHOLDS.to_vec(),
        release_ratio: 0.5,
        persistence: 0.1,
    };
    let mut limits = vec![None; 8];
    limits[AILERON] = Some((-20f64.to_radians(), 20f64.to_radians()));
    limits[RUDDER] = Some((-25f64.to_radians(), 25f64.to_radians()));
    let mut tr = tracking();
    tr.reference = Reference::Square {
        amplitude: 30f64.to_radians(),
        period: 20.0,
        start: 1.0,
    };
    let mut cl = ClosedLoop::new(
        Box::new(ZohStepper::from_model(&m, DT).unwrap()),
        SensorModel::new(c.as_ref(), vec![], vec![]).unwrap(),
        ResidualGenerator::new(m.a.as_ref(), m.b.as_ref(), c.as_ref(), &design).unwrap(),
        FaultDetector::new(
            &[AILERON, RUDDER],
            vec![thr.clone(), thr],
            settings(),
            ALPHA,
            DT,
        )
        .unwrap(),
        bank(&m),
        supervisor(),
        FaultSequence::healthy(8),
        LoopSettings {
            dt: DT,
            duration: 40.0,
            x0: vec![0.0; 10],
            tracking: Some(tr),
            input_limits: limits,
            ..LoopSettings::default()
        },
    )
    .unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut ts = TimeSeries::every(1);
    let o = cl.run(&mut rng, &mut ts).unwrap();
    let peak = |i: usize| {
        ts.u_commanded
            .iter()
            .map(|u| u[i].abs())
            .fold(0.0, f64::max)
    };
    assert!(
        (peak(AILERON) - 20f64.to_radians()).abs() < 1e-12,
        "aileron reaches its limit"
    );
    assert!(peak(RUDDER) <= 25f64.to_radians() + 1e-12);
    assert!(
        o.threshold_crossings.is_empty(),
        "{:?}",
        o.threshold_crossings
    );
}

/// Keeps only what a Monte Carlo judge of thesis Section 5.2 needs: the mean state
/// derivative over the last 5 s, and stops a run whose roll angle leaves +-60 deg.
struct LastFiveSeconds {
    end: f64,
    sum: Vec<f64>,
    count: usize,
    unsafe_roll: bool,
}

impl Recorder for LastFiveSeconds {
    fn sample(&mut self, s: &Sample<'_>) {
        if s.t >= self.end - 5.0 {
            for (a, b) in self.sum.iter_mut().zip(s.xdot) {
                *a += b;
            }
            self.count += 1;
        }
        self.unsafe_roll |= s.x[PHI].abs() > 60f64.to_radians();
    }
    fn keep_going(&self) -> bool {
        !self.unsafe_roll
    }
}

#[test]
fn a_recorder_can_judge_the_run_from_state_derivatives() {
    let m = model();
    let c = identity(10);
    let design = ResidualDesign {
        alpha: ALPHA,
        channels: vec![AILERON, RUDDER],
        inverse: InputInverse::default(),
    };
    let thr = ThresholdLevels {
        levels: THRESHOLDS.to_vec(),
        release_ratio: 0.5,
        persistence: 0.1,
    };
    let mut cl = ClosedLoop::new(
        Box::new(ZohStepper::from_model(&m, DT).unwrap()),
        SensorModel::new(c.as_ref(), vec![], vec![]).unwrap(),
        ResidualGenerator::new(m.a.as_ref(), m.b.as_ref(), c.as_ref(), &design).unwrap(),
        FaultDetector::new(
            &[AILERON, RUDDER],
            vec![thr.clone(), thr],
            settings(),
            ALPHA,
            DT,
        )
        .unwrap(),
        bank(&m),
        supervisor(),
        FaultSequence::new(vec![loe(RUDDER, 5.0, 0.8)], 8).unwrap(),
        // Regulation from a 10 deg bank angle, no reference: the states settle.
        LoopSettings {
            dt: DT,
            duration: 120.0,
            x0: vec![
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                10f64.to_radians(),
                0.0,
                0.0,
                0.0,
            ],
            ..LoopSettings::default()
        },
    )
    .unwrap();
    let mut judge = LastFiveSeconds {
        end: 120.0,
        sum: vec![0.0; 10],
        count: 0,
        unsafe_roll: false,
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let o = cl.run(&mut rng, &mut judge).unwrap();
    assert_eq!(o.stop, StopReason::Completed);
    assert_eq!(judge.count, 501);
    // Table 5.1: |mean p-dot, r-dot| below 0.05 deg/s^2 counts as stable.
    for i in [0, 2] {
        let mean = judge.sum[i] / judge.count as f64;
        assert!(mean.abs().to_degrees() < 0.05, "state {i}: {mean:e}");
    }
    // xdot really is f(x, u): compare with the plant's own derivative at the last sample.
    let mut ts = TimeSeries::every(1);
    cl.run(&mut rng, &mut ts).unwrap();
    let k = ts.t.len() / 2;
    let mut want = vec![0.0; 10];
    ftc_core::Plant::derivative(&m, ts.t[k], &ts.x[k], &ts.u_applied[k], &mut want);
    let (x1, x0) = (&ts.x[k + 1], &ts.x[k]);
    for i in 0..10 {
        // One-step difference of the exact ZOH solution agrees with f to O(dt).
        let fd = (x1[i] - x0[i]) / DT;
        assert!(
            (fd - want[i]).abs() <= 0.05 * want[i].abs() + 1e-6,
            "state {i}: {fd} vs {}",
            want[i]
        );
    }
}
