//! The thesis's linear B747 loop (Appendix B model, full-state measurement, Theorem 1 with
//! α = 10 on aileron and rudder, LQR / Theorem 2 / Theorem 3 bank), built in code.
#![allow(dead_code)]

use fdi_observer::*;
use ftc_core::{ActuatorFault, ActuatorFaultKind, LinearModel, ScheduledFault};
use rand::SeedableRng;

pub const AILERON: usize = 1;
pub const RUDDER: usize = 2;
pub const PHI: usize = 6;
pub const DT: f64 = 0.01;
pub const ALPHA: f64 = 10.0;

/// The documented measurement noise (standard deviation per state, SI units and radians):
/// rates 1e-4 rad/s, V 0.01 m/s, angles 1e-4 rad, altitude 0.01 m.
pub const NOISE_STD: [f64; 10] = [1e-4, 1e-4, 1e-4, 0.01, 1e-4, 1e-4, 1e-4, 1e-4, 1e-4, 0.01];
/// Thresholds on the filtered residual (rad), the same for aileron and rudder.
pub const THRESHOLDS: [f64; 2] = [3e-3, 1.5e-2];

pub fn model() -> LinearModel {
    LinearModel::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/models/b747_appendix_b.toml"
    ))
    .unwrap()
}

pub fn identity(n: usize) -> faer::Mat<f64> {
    faer::Mat::identity(n, n)
}

/// Nominal LQR plus Theorem 2 gains for aileron and rudder at 20..100 %, plus the Theorem 3
/// pair design (aileron 40 %, rudder 60 %) of Figure 4.3.
pub fn bank(model: &LinearModel) -> ControllerBank {
    let (a, b) = (model.a.as_ref(), model.b.as_ref());
    let q = identity(10);
    let r = identity(8);
    let mut gains = vec![design::nominal_gain("nominal", a, b, q.as_ref(), r.as_ref()).unwrap()];
    let sweep = riccati::SweepOptions {
        grid_points: 5,
        ..riccati::SweepOptions::default()
    };
    for &(input, name) in &[(AILERON, "aileron"), (RUDDER, "rudder")] {
        for level in [0.2, 0.4, 0.6, 0.8, 1.0] {
            gains.push(
                design::reconfigurable_gain(
                    &format!("{name}_{:.0}", level * 100.0),
                    a,
                    b,
                    q.as_ref(),
                    r.as_ref(),
                    &[ActuatorFault::new(input, level).unwrap()],
                    &sweep,
                )
                .unwrap(),
            );
        }
    }
    gains.push(
        design::reconfigurable_gain(
            "aileron_40_rudder_60",
            a,
            b,
            q.as_ref(),
            r.as_ref(),
            &[
                ActuatorFault::new(AILERON, 0.4).unwrap(),
                ActuatorFault::new(RUDDER, 0.6).unwrap(),
            ],
            &sweep,
        )
        .unwrap(),
    );
    ControllerBank::new(gains, 10, 8).unwrap()
}

pub fn loe(input: usize, start_time: f64, eps: f64) -> ScheduledFault {
    ScheduledFault {
        input,
        start_time,
        kind: ActuatorFaultKind::LossOfEffectiveness { eps },
    }
}

pub fn settings() -> DetectorSettings {
    DetectorSettings {
        filter_time_constant: 0.5,
        window: 2.0,
        ..DetectorSettings::default()
    }
}

/// Roll-angle doublets: ±5 deg, reversing every 10 s from t = 5 s.
pub fn tracking() -> Tracking {
    Tracking {
        state: PHI,
        reference: Reference::Square {
            amplitude: 5f64.to_radians(),
            period: 20.0,
            start: 5.0,
        },
        integral_gain: 0.2,
    }
}

pub struct Run {
    pub outcome: SimulationOutcome,
    pub series: TimeSeries,
}

#[allow(clippy::too_many_arguments)]
pub fn run_with(
    model: &LinearModel,
    bank: ControllerBank,
    faults: Vec<ScheduledFault>,
    duration: f64,
    noise: bool,
    seed: u64,
    supervisor: SupervisorConfig,
    keep_every: usize,
) -> Run {
    let c = identity(10);
    let design = ResidualDesign {
        alpha: ALPHA,
        channels: vec![AILERON, RUDDER],
        inverse: InputInverse::default(),
    };
    let residual =
        ResidualGenerator::new(model.a.as_ref(), model.b.as_ref(), c.as_ref(), &design).unwrap();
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
    let noise_std = if noise { NOISE_STD.to_vec() } else { vec![] };
    let mut cl = ClosedLoop::new(
        Box::new(ZohStepper::from_model(model, DT).unwrap()),
        SensorModel::new(c.as_ref(), noise_std, vec![]).unwrap(),
        residual,
        detector,
        bank,
        supervisor,
        FaultSequence::new(faults, 8).unwrap(),
        LoopSettings {
            dt: DT,
            duration,
            x0: vec![0.0; 10],
            tracking: Some(tracking()),
            ..LoopSettings::default()
        },
    )
    .unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut series = TimeSeries::every(keep_every);
    let outcome = cl.run(&mut rng, &mut series).unwrap();
    Run { outcome, series }
}

pub fn supervisor() -> SupervisorConfig {
    SupervisorConfig {
        detection_delay: 0.0,
        switching_delay: 0.0,
        min_dwell: 5.0,
        level_tolerance: 0.05,
        improper: vec![],
        fixed_target: None,
        group_targets: Vec::new(),
    }
}
