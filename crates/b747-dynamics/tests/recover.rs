//! Recoverability: the trim of the failed aircraft and the authority left at it.

use b747_dynamics::linearize::{jacobian, StepControl};
use b747_dynamics::recover::{
    recoverability, zonotope_axis_extent, NotRecoverable, Recovery, EQUATIONS,
};
use b747_dynamics::stabilizable::stabilizability;
use b747_dynamics::{input, state, trim, Aircraft, TrimRequest};
use faer::Mat;
use ftc_core::injection::ActuatorFaultKind;

const V: f64 = 237.5;
const H: f64 = 8000.0;

fn recover(faults: &[(usize, ActuatorFaultKind)]) -> Recovery {
    let ac = Aircraft::b747();
    recoverability(&ac, V, H, 0.0, faults).expect("a valid request")
}

#[test]
fn with_no_fault_the_trim_is_todays_trim() {
    let ac = Aircraft::b747();
    for (v, h, gamma_deg) in [
        (237.5f64, 8000.0, 0.0f64),
        (230.0, 6000.0, 2.0),
        (245.0, 10000.0, -3.0),
    ] {
        let today = trim(&ac, &TrimRequest::new(&ac, v, h, gamma_deg.to_radians())).unwrap();
        let r = recoverability(&ac, v, h, gamma_deg.to_radians(), &[]).unwrap();
        assert!(r.recoverable, "{r:?}");
        let t = r.trim.unwrap();
        for i in 0..10 {
            assert!(
                (t.x[i] - today.x[i]).abs() <= 1e-9 * today.x[i].abs().max(1.0),
                "x[{i}]: {} vs {}",
                t.x[i],
                today.x[i]
            );
        }
        for i in 0..8 {
            assert!(
                (t.u[i] - today.u[i]).abs() <= 1e-9 * today.u[i].abs().max(1.0),
                "u[{i}]: {} vs {}",
                t.u[i],
                today.u[i]
            );
        }
        assert!(t.residual < 1e-8);
    }
}

/// The nonlinear solve with the rudder stuck 0.2 deg off its trim agrees with scipy's SLSQP on
/// the linearized equations (`tests/data/recover_slsqp.py`); the difference is the second-order
/// term of the linearization.
#[test]
fn a_stuck_rudder_offset_agrees_with_an_independent_linearized_solve() {
    let text = include_str!("data/recover_slsqp.json");
    let reference: serde_json::Value = serde_json::from_str(text).unwrap();
    let offset = reference["rudder_offset_deg"]
        .as_f64()
        .unwrap()
        .to_radians();
    let ac = Aircraft::b747();
    let healthy = trim(&ac, &TrimRequest::new(&ac, V, H, 0.0)).unwrap();
    let position = healthy.u[input::RUDDER] + offset;
    let r = recover(&[(input::RUDDER, ActuatorFaultKind::StuckAt { position })]);
    assert!(r.recoverable, "{r:?}");
    let t = r.trim.unwrap();
    assert!(t.residual < 1e-10, "residual {}", t.residual);
    assert!(t.flight_path_residual < 1e-10);
    let dev = &reference["deviation"];
    let pairs = [
        ("beta", t.x[state::BETA] - healthy.x[state::BETA]),
        ("phi", t.x[state::PHI] - healthy.x[state::PHI]),
        ("alpha", t.x[state::ALPHA] - healthy.x[state::ALPHA]),
        ("aileron", t.u[input::AILERON] - healthy.u[input::AILERON]),
        (
            "elevator",
            t.u[input::ELEVATOR] - healthy.u[input::ELEVATOR],
        ),
        ("engine1", t.u[input::ENGINE1] - healthy.u[input::ENGINE1]),
        (
            "engine4",
            t.u[input::ENGINE1 + 3] - healthy.u[input::ENGINE1 + 3],
        ),
    ];
    let mut largest_lateral = 0.0f64;
    for (name, got) in pairs {
        let want = dev[name].as_f64().unwrap();
        if ["beta", "phi", "aileron", "engine1", "engine4"].contains(&name) {
            if name != "engine1" && name != "engine4" {
                largest_lateral = largest_lateral.max(want.abs());
            }
            // The lateral answer is first order in the offset: within 2 %.
            assert!(
                (got - want).abs() <= 0.02 * want.abs(),
                "{name}: nonlinear {got:e}, SLSQP {want:e}"
            );
        } else {
            // Longitudinal deviations are second order: tiny in both.
            assert!(
                (got - want).abs() <= 0.05 * want.abs() + 1e-3 * largest_lateral.max(1e-6),
                "{name}: nonlinear {got:e}, SLSQP {want:e}"
            );
        }
    }
    // The rudder's yawing moment is balanced by sideslip and differential thrust, and the
    // rolling moment of the sideslip by aileron: all three move.
    assert!(t.x[state::BETA].abs() > 1e-4);
    assert!(t.u[input::AILERON].abs() > 1e-4);
}

#[test]
fn a_rudder_hard_over_names_the_effector_and_its_limit() {
    let r = recover(&[(
        input::RUDDER,
        ActuatorFaultKind::HardOver {
            position: 25f64.to_radians(),
            rate: None,
        },
    )]);
    assert!(!r.recoverable);
    let msg = r.message.clone().unwrap();
    assert!(msg.contains("rudder held at 25.00 deg"), "{msg}");
    match r.reason.unwrap() {
        NotRecoverable::Limit {
            unknown,
            needed,
            limit,
            unit,
            ..
        } => {
            // The widened trim (least change) balances the rudder's yawing moment with
            // differential thrust first: engine 4 would have to pull (negative thrust).
            assert_eq!((unknown, unit), ("engine4", "N"), "{msg}");
            assert!(needed < limit && limit == 0.0, "{msg}");
            assert!(msg.contains("of engine4 and the limit is 0 N"), "{msg}");
        }
        other => panic!("expected a limit, got {other:?}"),
    }
}

#[test]
fn all_engines_out_in_level_flight_is_not_recoverable() {
    let faults: Vec<_> = (0..4)
        .map(|e| {
            (
                input::ENGINE1 + e,
                ActuatorFaultKind::EngineFailure { remaining: 0.0 },
            )
        })
        .collect();
    let r = recover(&faults);
    assert!(!r.recoverable);
    match r.reason.unwrap() {
        NotRecoverable::Unbalanced {
            equation, residual, ..
        } => {
            assert_eq!(equation, EQUATIONS[0], "the speed equation");
            // Without thrust the drag decelerates: V dot < 0.
            assert!(residual < -0.1, "{residual}");
        }
        other => panic!("expected the speed equation, got {other:?}"),
    }
}

#[test]
fn the_elevator_stuck_at_its_trim_position_is_recoverable() {
    let r = recover(&[(input::ELEVATOR, ActuatorFaultKind::Stuck)]);
    assert!(r.recoverable, "{r:?}");
    let a = r.authority.unwrap();
    // The stabilizer still gives pitch authority both ways.
    assert!(a.plus[1] > 0.0 && a.minus[1] > 0.0);
}

#[test]
fn a_stuck_elevator_off_trim_is_trimmed_by_the_stabilizer() {
    let ac = Aircraft::b747();
    let healthy = trim(&ac, &TrimRequest::new(&ac, V, H, 0.0)).unwrap();
    let position = healthy.u[input::ELEVATOR] - 3f64.to_radians();
    let r = recover(&[(input::ELEVATOR, ActuatorFaultKind::StuckAt { position })]);
    assert!(r.recoverable, "{r:?}");
    let t = r.trim.unwrap();
    assert_eq!(t.u[input::ELEVATOR], position);
    // Cm_de / Cm_ih: the stabilizer moves by about 3 deg x 1.64 / 3.07 the other way round.
    let moved = (t.u[input::STABILIZER] - healthy.u[input::STABILIZER]).to_degrees();
    assert!((moved - 3.0 * 1.6423 / 3.0706).abs() < 0.2, "{moved}");
}

/// Four generators in 3-D: `g1..g3` the unit axes and `g4 = (1, 1, 1)`, boxes
/// `s1, s3 in [-1, 1]`, `s2 in [-0.3, 1]`, `s4 in [-0.5, 1]`. Along +x with y = z = 0:
/// `s2 = s3 = -s4`, so `s4 <= 0.3` and `t = s1 + s4 <= 1.3`; along -x `s4 >= -0.5` gives
/// 1.5. Along +y: `s1 = s3 = -s4`, `t = s2 + s4` with `s4 <= 1`: 2; along -y: `s4 >= -0.5`,
/// `t = 0.3 + 0.5 = 0.8`. z is like x without the asymmetric s2: +z `s4 <= 0.3` (s2 = -s4)
/// gives 1.3, -z gives 1.5.
#[test]
fn the_attainable_set_of_a_hand_case() {
    let gens = [
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 1.0, 1.0],
    ];
    let boxes = [(-1.0, 1.0), (-0.3, 1.0), (-1.0, 1.0), (-0.5, 1.0)];
    let (plus, minus) = zonotope_axis_extent(&gens, &boxes);
    let want_plus = [1.3, 2.0, 1.3];
    let want_minus = [1.5, 0.8, 1.5];
    for a in 0..3 {
        assert!((plus[a] - want_plus[a]).abs() < 1e-12, "{plus:?}");
        assert!((minus[a] - want_minus[a]).abs() < 1e-12, "{minus:?}");
    }
    // Two generators in the x-y plane: no z authority at all, and the in-plane extents
    // (g1 = (1, 0, 0) in [-1, 2], g2 = (1, 1, 0) in [-1, 1]: along x with y = 0, s2 = 0).
    let (plus, minus) = zonotope_axis_extent(
        &[[1.0, 0.0, 0.0], [1.0, 1.0, 0.0]],
        &[(-1.0, 2.0), (-1.0, 1.0)],
    );
    assert!((plus[0] - 2.0).abs() < 1e-12 && (minus[0] - 1.0).abs() < 1e-12);
    assert!(plus[2].abs() < 1e-12 && minus[2].abs() < 1e-12);
}

fn spec(text: &str) -> b747_dynamics::recover_study::RecoverabilitySpec {
    #[derive(serde::Deserialize)]
    struct File {
        recoverability: b747_dynamics::recover_study::RecoverabilitySpec,
    }
    toml::from_str::<File>(text).unwrap().recoverability
}

#[test]
fn recoverability_checks_name_the_key() {
    let base = "[recoverability]\nspeed = 237.5\naltitude = 8000.0\n\
                [[recoverability.faults]]\ninput = \"rudder\"\nkind = \"stuck_at\"\nposition = 0.1\n";
    let cases = [
        (
            format!("{base}[recoverability.sweep]\npath = \"faults[0].eps\"\nvalues = [0.1]\n"),
            "recoverability.sweep.path: kind `stuck_at` has no parameter `eps` (it takes: position)",
        ),
        (
            format!("{base}[recoverability.sweep]\npath = \"faults[3].position\"\nvalues = [0.1]\n"),
            "recoverability.sweep.path: `faults[3].position` is not `faults[i].<parameter>` of one of the 1 faults (or `damage.severity`)",
        ),
        (
            format!("{base}[recoverability.sweep]\npath = \"faults[0].position\"\nvalues = [0.1, 0.3, 0.2]\n"),
            "recoverability.sweep.values[2]: 0.2 after 0.3: the values must increase",
        ),
        (
            base.replace("speed = 237.5", "speed = 20.0"),
            "recoverability.speed: 20 m/s is outside [50, 320] m/s",
        ),
        (
            base.replace("\"rudder\"", "\"canard\""),
            "recoverability.faults[0].input: `canard` is not an input of the aircraft (elevator, aileron, rudder, stabilizer, engine1, engine2, engine3, engine4)",
        ),
        (
            base.replace("position = 0.1", "eps = 0.1"),
            "recoverability.faults[0]: kind `stuck_at` has no parameter `eps` (it takes: position)",
        ),
    ];
    for (text, want) in cases {
        let e = spec(&text).check("recoverability").unwrap_err();
        assert_eq!(e.to_string(), want);
    }
}

/// A sweep of the stuck elevator locates the boundary between two sweep values, and the
/// bisected boundary is where the trim's answer changes.
#[test]
fn a_sweep_bisects_the_boundary() {
    let text = "[recoverability]\nspeed = 237.5\naltitude = 8000.0\n\
                [[recoverability.faults]]\ninput = \"elevator\"\nkind = \"stuck_at\"\nposition = 0.0\n\
                [recoverability.sweep]\npath = \"faults[0].position\"\nvalues = [-0.2, -0.05, 0.0]\n";
    let checked = spec(text).check("recoverability").unwrap();
    let ac = Aircraft::b747();
    let r = checked.run(&ac).unwrap();
    let sweep = r.sweep.unwrap();
    assert_eq!(
        sweep.iter().map(|p| p.recoverable).collect::<Vec<_>>(),
        [false, true, true]
    );
    let b = r.boundary.unwrap();
    assert_eq!(b.len(), 1);
    let just = |v: f64| {
        recoverability(
            &ac,
            V,
            H,
            0.0,
            &[(input::ELEVATOR, ActuatorFaultKind::StuckAt { position: v })],
        )
        .unwrap()
        .recoverable
    };
    assert!(!just(b[0] - 1e-6) && just(b[0] + 1e-6), "boundary {}", b[0]);
}

/// The healthy aircraft is open-loop stable at the campaigns' condition: nothing to test.
/// Without its fin, its dutch roll diverges (+0.1055 ± 0.26j 1/s) and the
/// aileron and the differential thrust still reach it; the elevator and the stabilizer alone
/// do not.
#[test]
fn the_tailless_dutch_roll_is_reached_by_the_lateral_effectors_only() {
    let healthy = recover(&[]);
    let s = healthy.stability.as_ref().expect("a trim has its PBH test");
    assert!(s.unstable_modes.is_empty() && s.stabilizable, "{s:?}");

    let ac = Aircraft::b747();
    let tail = b747_dynamics::damage::vertical_tail_loss(&ac);
    let tailless = b747_dynamics::damage::apply(&ac, &tail).expect("the preset applies");
    let rudder_gone = [(
        input::RUDDER,
        ActuatorFaultKind::LossOfEffectiveness { eps: 1.0 },
    )];
    let r = recoverability(&tailless, V, H, 0.0, &rudder_gone).unwrap();
    let s = r.stability.as_ref().unwrap();
    assert_eq!(s.unstable_modes.len(), 1, "{s:?}");
    let mode = s.unstable_modes[0];
    assert!(
        (0.2..0.3).contains(&mode.im) && (0.1..0.11).contains(&mode.re),
        "{mode:?}"
    );
    assert!(mode.reached && mode.pbh_margin > 1e-4, "{mode:?}");
    assert!(r.recoverable && r.reason.is_none(), "{r:?}");

    // The same trim with the aileron and the engines held there as well: the elevator and
    // the stabilizer are all that is left, and they do not reach the dutch roll. (Asked of
    // `recoverability` directly, this trim has seven equations in six unknowns, which its
    // solver balances only to 4e-9; the test is made on the trim above.)
    let t = r.trim.as_ref().unwrap();
    let f = |x: &[f64], u: &[f64], out: &mut [f64]| tailless.derivative_unlimited(x, u, out);
    let j = jacobian(f, &t.x, &t.u, &[1.0; 10], &[1.0; 8], StepControl::default());
    let rigid = [0, 1, 2, 3, 4, 5, 6, 7];
    let a = Mat::<f64>::from_fn(8, 8, |i, k| j.a[(rigid[i], rigid[k])]);
    let pitch_only = [input::ELEVATOR, input::STABILIZER];
    let b = Mat::<f64>::from_fn(8, 2, |i, k| j.b[(rigid[i], pitch_only[k])]);
    let blind = stabilizability(a.as_ref(), b.as_ref()).unwrap();
    assert!(
        (blind.unstable_modes[0].re - mode.re).abs() < 1e-6 * mode.re,
        "{blind:?}"
    );
    assert!(
        !blind.stabilizable && blind.unstable_modes[0].pbh_margin < 1e-9,
        "{blind:?}"
    );
    let with_aileron = [input::ELEVATOR, input::STABILIZER, input::AILERON];
    let b = Mat::<f64>::from_fn(8, 3, |i, k| j.b[(rigid[i], with_aileron[k])]);
    assert!(
        stabilizability(a.as_ref(), b.as_ref())
            .unwrap()
            .stabilizable
    );
}
