//! Two actuators the residuals cannot tell apart: on a two-state linear plant whose input
//! columns 0 and 1 are parallel (`b_1 = 2 b_0`), a loss on input 1 shows in the residual of
//! channel 0 as `B_S⁺ b_1 f_1 = (2, 0) f_1` (closed form: `B_S = [b_0 b_2]` is invertible and
//! `b_1 = 2 b_0`), the verdict names input 0, and a `GroupTarget` for {0, 1} sends the switch
//! to the group's gain instead of the gain the selection picks for input 0.

use faer::Mat;
use fdi_observer::*;
use ftc_core::{ActuatorFaultKind, ScheduledFault};
use rand::SeedableRng;

const DT: f64 = 0.01;

fn run(group_targets: Vec<GroupTarget>) -> SimulationOutcome {
    let a = Mat::from_fn(2, 2, |i, j| if i == j { -1.0 } else { 0.0 });
    let b_rows = [[1.0, 2.0, 0.0], [0.5, 1.0, 1.0]];
    let b = Mat::from_fn(2, 3, |i, j| b_rows[i][j]);
    let c = Mat::<f64>::identity(2, 2);
    let design = ResidualDesign {
        alpha: 10.0,
        channels: vec![0, 2],
        inverse: InputInverse::default(),
    };
    let residual = ResidualGenerator::new(a.as_ref(), b.as_ref(), c.as_ref(), &design).unwrap();
    let thr = ThresholdLevels {
        levels: vec![0.01],
        release_ratio: 0.5,
        persistence: 0.0,
    };
    let detector = FaultDetector::new(
        &[0, 2],
        vec![thr.clone(), thr],
        DetectorSettings {
            filter_time_constant: 0.05,
            ..DetectorSettings::default()
        },
        10.0,
        DT,
    )
    .unwrap();
    let k_rows = [[-0.1, 0.0], [-0.1, 0.0], [0.0, -0.1]];
    let k = Mat::from_fn(3, 2, |i, j| k_rows[i][j]);
    let gain = |name: &str, f: &[(usize, f64)]| {
        BankedGain::new(
            name,
            k.as_ref(),
            f.iter()
                .map(|&(input, eps_max)| DesignedFor { input, eps_max })
                .collect(),
            "test",
        )
    };
    let bank = ControllerBank::new(
        vec![
            gain("nominal", &[]),
            gain("in0_100", &[(0, 1.0)]),
            gain("in0_100+in1_100", &[(0, 1.0), (1, 1.0)]),
        ],
        2,
        3,
    )
    .unwrap();
    let faults = FaultSequence::new(
        vec![ScheduledFault {
            input: 1,
            start_time: 0.5,
            kind: ActuatorFaultKind::LossOfEffectiveness { eps: 0.5 },
        }],
        3,
    )
    .unwrap();
    let mut cl = ClosedLoop::new(
        Box::new(ZohStepper::new(a.as_ref(), b.as_ref(), DT).unwrap()),
        SensorModel::new(c.as_ref(), vec![], vec![]).unwrap(),
        residual,
        detector,
        bank,
        SupervisorConfig {
            level_tolerance: 0.05,
            group_targets,
            ..SupervisorConfig::default()
        },
        faults,
        LoopSettings {
            dt: DT,
            duration: 5.0,
            x0: vec![1.0, 1.0],
            ..LoopSettings::default()
        },
    )
    .unwrap();
    cl.run(&mut rand_chacha::ChaCha8Rng::seed_from_u64(0), &mut ())
        .unwrap()
}

#[test]
fn a_fault_on_a_parallel_column_is_isolated_on_its_twin_and_switches_to_the_group_gain() {
    let plain = run(Vec::new());
    // The fault is on input 1; the residual that sees it is channel 0's.
    assert!(plain.threshold_crossings.iter().all(|d| d.input == 0));
    let v = plain.verdicts.first().expect("a verdict");
    assert_eq!(v.input, 0);
    // After the onset, within the α = 10 and 0.05 s filters' rise to 0.01 of a 0.05 residual.
    assert!(
        v.detect_time > 0.5 && v.detect_time < 0.6,
        "{}",
        v.detect_time
    );
    // r_0 = 2 (-0.5 u_1) = -u_1 = -u_0 here (the gains give u_0 = u_1): ε̂ = 1.
    let eps = v.eps.expect("an estimate");
    assert!((eps - 1.0).abs() < 0.02, "{eps}");
    // Without a group target the selection takes the gain for input 0 alone.
    assert_eq!(plain.switches[0].to, 1);
    let grouped = run(vec![GroupTarget {
        inputs: vec![0, 1],
        controller: 2,
    }]);
    assert_eq!(grouped.verdicts, plain.verdicts);
    assert_eq!(grouped.switches[0].to, 2);
    assert_eq!(grouped.switches[0].intended, 2);
    assert!(grouped.switches[0].covered);
}

#[test]
fn a_group_target_outside_the_bank_is_refused() {
    let b = ControllerBank::new(
        vec![BankedGain::new(
            "nominal",
            Mat::<f64>::zeros(1, 1).as_ref(),
            vec![],
            "test",
        )],
        1,
        1,
    )
    .unwrap();
    let e = Supervisor::new(
        &b,
        SupervisorConfig {
            group_targets: vec![GroupTarget {
                inputs: vec![0],
                controller: 3,
            }],
            ..SupervisorConfig::default()
        },
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("controller 3 but the bank has 1"),
        "{e}"
    );
}
