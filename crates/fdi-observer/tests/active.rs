//! Active diagnosis (`fdi_observer::active`): the probe's excitation (amplitude, zero mean,
//! bounds, when it starts), and a total elevator loss at rest on the linear B747, found with
//! a doublet on the elevator's command and not without one.

use fdi_observer::*;
use ftc_core::{ActuatorFaultKind, LinearModel, ScheduledFault};
use rand::SeedableRng;

const DT: f64 = 0.01;

#[test]
fn a_doublet_is_plus_then_minus_its_amplitude_and_averages_to_zero() {
    let (a, p) = (0.03, 4.0);
    let s = |tau: f64| active::excitation(ExcitationShape::Doublet, a, p, 1, tau);
    assert_eq!(s(0.0), a);
    assert_eq!(s(1.99), a);
    assert_eq!(s(2.0), -a);
    assert_eq!(s(3.99), -a);
    // Nothing before the probe or after its one period.
    assert_eq!(s(-0.01), 0.0);
    assert_eq!(s(4.0), 0.0);
    // Over the samples of a period: 200 at +a, 200 at -a.
    let samples: Vec<f64> = (0..400).map(|k| s(k as f64 * DT)).collect();
    assert_eq!(samples.iter().filter(|v| **v == a).count(), 200);
    assert_eq!(samples.iter().filter(|v| **v == -a).count(), 200);
    assert!(samples.iter().sum::<f64>().abs() < 1e-12);
    // Two cycles: the pattern repeats, then stops.
    let two = |tau: f64| active::excitation(ExcitationShape::Doublet, a, p, 2, tau);
    assert_eq!(two(4.5), a);
    assert_eq!(two(6.5), -a);
    assert_eq!(two(8.0), 0.0);
}

#[test]
fn a_multisine_stays_within_its_amplitude_reaches_it_and_averages_to_zero() {
    let (a, p) = (0.02, 4.0);
    let n = 4000;
    let samples: Vec<f64> = (0..n)
        .map(|k| active::excitation(ExcitationShape::Multisine, a, p, 1, k as f64 * p / n as f64))
        .collect();
    let peak = samples.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(peak <= a, "{peak}");
    // Its peak is the amplitude (to the scan's resolution), not a fraction of it.
    assert!(peak > 0.9999 * a, "{peak}");
    // Harmonics 1..4 of 1/P: the sampled mean over a period is zero to roundoff.
    let mean = samples.iter().sum::<f64>() / n as f64;
    assert!(mean.abs() < 1e-15, "{mean}");
    // Its first harmonic's amplitude (a DFT bin) is A / 2.698 (the peak of the unit sum,
    // scipy's `minimize_scalar`): the shape is the four Schroeder-phased sines.
    let (mut c, mut s) = (0.0, 0.0);
    for (k, v) in samples.iter().enumerate() {
        let w = std::f64::consts::TAU * k as f64 / n as f64;
        c += v * w.cos();
        s += v * w.sin();
    }
    let first = 2.0 * (c * c + s * s).sqrt() / n as f64;
    assert!((first - a / 2.698_481_369_973_518).abs() < 1e-12, "{first}");
}

fn config(trigger: ProbeTrigger) -> ActiveDiagnosisConfig {
    ActiveDiagnosisConfig {
        input: 0,
        channel: 0,
        shape: ExcitationShape::Doublet,
        amplitude: 2f64.to_radians(),
        period: 2.0,
        cycles: 1,
        trigger,
        max_probes: 2,
    }
}

#[test]
fn probes_start_on_schedule_or_on_suspicion_and_never_overlap() {
    let mut a = ActiveDiagnosis::new(config(ProbeTrigger::Schedule {
        times: vec![1.0, 2.0, 5.0, 9.0],
    }))
    .unwrap();
    let mut out = Vec::new();
    for k in 0..1000 {
        out.push(a.excitation(k as f64 * DT, 0.0));
    }
    // 1.0 starts one (until 3.0); 2.0 falls inside it and is skipped; 5.0 starts the
    // second, and max_probes = 2 stops 9.0.
    let starts: Vec<f64> = a.probes().iter().map(|p| p.start).collect();
    assert_eq!(starts.len(), 2);
    assert!((starts[0] - 1.0).abs() < 1e-9 && (starts[1] - 5.0).abs() < 1e-9);
    assert_eq!(out[99], 0.0);
    assert_eq!(out[100], 2f64.to_radians());
    assert_eq!(out[250], -(2f64.to_radians()));
    assert_eq!(out[300], 0.0);
    assert_eq!(out[950], 0.0);

    let mut s = ActiveDiagnosis::new(config(ProbeTrigger::Suspicion {
        fraction: 0.5,
        cooldown: 1.0,
    }))
    .unwrap();
    // Suspicion 0.4: nothing; 0.6 from 1 s on: a probe at 1 s, the next only after
    // 3 s + 1 s of quiet.
    for k in 0..600 {
        let t = k as f64 * DT;
        s.excitation(t, if t >= 1.0 { 0.6 } else { 0.4 });
    }
    let starts: Vec<f64> = s.probes().iter().map(|p| p.start).collect();
    assert_eq!(starts.len(), 2, "{starts:?}");
    assert!((starts[0] - 1.0).abs() < 1e-9 && (starts[1] - 4.0).abs() < 1e-9);
}

#[test]
fn bad_probe_settings_are_refused_with_the_value() {
    let mut c = config(ProbeTrigger::Schedule { times: vec![1.0] });
    c.amplitude = -0.01;
    let e = ActiveDiagnosis::new(c).unwrap_err().to_string();
    assert!(e.contains("active.amplitude = -0.01"), "{e}");
    let e = ActiveDiagnosis::new(config(ProbeTrigger::Schedule {
        times: vec![3.0, 2.0],
    }))
    .unwrap_err()
    .to_string();
    assert!(e.contains("times[1] = 2") && e.contains("increase"), "{e}");
    let e = ActiveDiagnosis::new(config(ProbeTrigger::Suspicion {
        fraction: 1.5,
        cooldown: 0.0,
    }))
    .unwrap_err()
    .to_string();
    assert!(e.contains("suspicion = 1.5") && e.contains("(0, 1]"), "{e}");
}

/// The linear B747 (the campaigns' design model) with the nominal LQR, noise-free, Theorem 1
/// on the elevator, aileron and rudder; the elevator lost entirely at 8 s, once the response
/// to a small initial pitch rate has died down; the probe (when given) at 9 s.
fn fly(fault: bool, probe: Option<ActiveDiagnosis>) -> SimulationOutcome {
    let m = LinearModel::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/models/b747_appendix_b_physical_engines.toml"
    ))
    .unwrap();
    let q = faer::Mat::<f64>::from_fn(10, 10, |i, j| {
        if i != j {
            0.0
        } else {
            [1.0, 1.0, 1.0, 0.01, 1.0, 1.0, 1.0, 1.0, 1.0, 1e-4][i]
        }
    });
    let r = faer::Mat::<f64>::from_fn(8, 8, |i, j| {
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
        r.as_ref(),
    )
    .unwrap();
    let bank = ControllerBank::new(vec![k], 10, 8).unwrap();
    let c = faer::Mat::<f64>::identity(10, 10);
    let design = ResidualDesign {
        alpha: 10.0,
        channels: vec![0, 1, 2],
        inverse: InputInverse::default(),
    };
    let gen = ResidualGenerator::new(m.a.as_ref(), m.b.as_ref(), c.as_ref(), &design).unwrap();
    let levels = ThresholdLevels {
        levels: vec![5e-3],
        release_ratio: 0.5,
        persistence: 0.1,
    };
    let detector = FaultDetector::new(
        &[0, 1, 2],
        vec![levels; 3],
        DetectorSettings {
            filter_time_constant: 0.5,
            ..DetectorSettings::default()
        },
        10.0,
        DT,
    )
    .unwrap();
    let mut x0 = vec![0.0; 10];
    x0[1] = 0.005;
    let faults = if fault {
        vec![ScheduledFault {
            input: 0,
            start_time: 8.0,
            kind: ActuatorFaultKind::LossOfEffectiveness { eps: 1.0 },
        }]
    } else {
        vec![]
    };
    let mut cl = ClosedLoop::new(
        Box::new(ZohStepper::new(m.a.as_ref(), m.b.as_ref(), DT).unwrap()),
        SensorModel::new(c.as_ref(), vec![], vec![]).unwrap(),
        gen,
        detector,
        bank,
        SupervisorConfig::default(),
        FaultSequence::new(faults, 8).unwrap(),
        LoopSettings {
            dt: DT,
            duration: 14.0,
            x0,
            ..LoopSettings::default()
        },
    )
    .unwrap()
    .with_active_diagnosis(probe)
    .unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    cl.run(&mut rng, &mut ()).unwrap()
}

fn probe_at_9s() -> ActiveDiagnosis {
    ActiveDiagnosis::new(config(ProbeTrigger::Schedule { times: vec![9.0] })).unwrap()
}

#[test]
fn a_total_elevator_loss_at_rest_is_found_by_a_doublet_and_not_without_one() {
    // Without the probe: the elevator barely moves after 8 s, and nothing crosses.
    let quiet = fly(true, None);
    assert!(
        quiet.threshold_crossings.is_empty(),
        "{:?}",
        quiet.threshold_crossings
    );
    assert!(quiet.probes.is_empty());
    // With it: the elevator residual is -ε s̄ = -s̄, 2 deg = 0.035 rad against 5e-3, found
    // within the doublet's first half (persistence 0.1 s after the filtered residual rises).
    let probed = fly(true, Some(probe_at_9s()));
    assert_eq!(probed.probes.len(), 1);
    let d = probed
        .threshold_crossings
        .first()
        .expect("the probe shows the loss");
    assert_eq!(d.input, 0, "{:?}", probed.threshold_crossings);
    assert!(d.time > 9.0 && d.time < 10.0, "{d:?}");
    // The verdict's estimate is the loss itself (Theorem 1 is exact on this plant).
    let v = probed.verdicts.first().expect("a verdict");
    assert_eq!(v.input, 0);
    assert!((v.eps.unwrap() - 1.0).abs() < 0.02, "{v:?}");
    // A healthy elevator probed the same way leaves every residual at zero (the observer
    // is told the excitation): no false alarm from the probe itself.
    let healthy = fly(false, Some(probe_at_9s()));
    assert_eq!(healthy.probes.len(), 1);
    assert!(healthy.threshold_crossings.is_empty());
    // And without the key the loop flies as before, bit for bit.
    let plain = fly(false, None);
    let again = fly(false, None);
    assert_eq!(plain.final_state, again.final_state);
    assert!(healthy.max_abs_state[1] > plain.max_abs_state[1]);
}
