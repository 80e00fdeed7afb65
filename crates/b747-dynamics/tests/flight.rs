//! Physical sanity of the nonlinear 747 in flight.

use b747_dynamics::{
    input, simulate, state, trim, ActuatedB747, Aircraft, DeviationPlant, ForceSwitches,
    SimOptions, TrimError, TrimRequest, N_STATES,
};
use ftc_core::injection::{ActuatorFaultKind, FaultSchedule, ScheduledFault};
use ftc_core::plant::Plant;

fn trimmed() -> (ActuatedB747, Vec<f64>, [f64; 8]) {
    let ac = Aircraft::b747();
    let t = trim(&ac, &TrimRequest::new(&ac, 237.5, 8000.0, 0.0)).unwrap();
    let plant = ActuatedB747::new(ac);
    let x0 = plant.steady_state(&t.x, &t.u);
    (plant, x0, t.u)
}

#[test]
fn steady_level_flight_stays_level_for_600_s_without_control() {
    let (plant, x0, u0) = trimmed();
    let opts = SimOptions {
        dt: 0.01,
        t_end: 600.0,
        record_every: 100,
    };
    let traj = simulate(
        &plant,
        &x0,
        opts,
        |_, _, u| u.copy_from_slice(&u0),
        &mut FaultSchedule::healthy(),
    )
    .unwrap();
    let last = traj.states.last().unwrap();
    assert!(
        (last[state::H] - 8000.0).abs() < 0.5,
        "h drifted to {}",
        last[state::H]
    );
    assert!(
        (last[state::V] - 237.5).abs() < 0.01,
        "V = {}",
        last[state::V]
    );
    for s in traj.states.iter() {
        assert!(
            s[state::PHI].abs() < 1e-9 && s[state::BETA].abs() < 1e-9 && s[state::PSI].abs() < 1e-9
        );
    }
}

#[test]
fn a_speed_disturbance_excites_the_phugoid_at_its_linear_period() {
    let (plant, mut x0, u0) = trimmed();
    x0[state::V] += 2.0;
    let opts = SimOptions {
        dt: 0.02,
        t_end: 600.0,
        record_every: 5,
    };
    let traj = simulate(
        &plant,
        &x0,
        opts,
        |_, _, u| u.copy_from_slice(&u0),
        &mut FaultSchedule::healthy(),
    )
    .unwrap();
    // Upward zero crossings of V - V_trim, interpolated.
    let dv: Vec<f64> = traj.states.iter().map(|s| s[state::V] - 237.5).collect();
    let mut crossings = vec![];
    for k in 1..dv.len() {
        if dv[k - 1] < 0.0 && dv[k] >= 0.0 {
            let f = dv[k - 1] / (dv[k - 1] - dv[k]);
            crossings.push(traj.time[k - 1] + f * (traj.time[k] - traj.time[k - 1]));
        }
    }
    assert!(crossings.len() >= 3, "{crossings:?}");
    let period = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    // The linear prediction must include the altitude column: the density gradient shortens
    // the phugoid (the 4x4 longitudinal block alone, like A0, gives 2 pi / 0.0540 = 116 s).
    let ac = Aircraft::b747();
    let lin = b747_dynamics::linearize(
        &ac,
        &trim(&ac, &TrimRequest::new(&ac, 237.5, 8000.0, 0.0)).unwrap(),
    );
    let omega = lin
        .a
        .eigenvalues()
        .unwrap()
        .iter()
        .filter(|e| e.im > 1e-6)
        .map(|e| e.im)
        .fold(f64::INFINITY, f64::min);
    let linear_period = 2.0 * std::f64::consts::PI / omega;
    assert!((95.0..105.0).contains(&linear_period), "{linear_period}");
    assert!(
        (period / linear_period - 1.0).abs() < 0.03,
        "period {period} vs linear {linear_period}"
    );
    // Lightly damped and stable: the altitude excursion stays bounded (energy trade ~ V dV / g).
    let h_max = traj
        .states
        .iter()
        .map(|s| (s[state::H] - 8000.0).abs())
        .fold(0.0, f64::max);
    assert!(h_max > 10.0 && h_max < 120.0, "{h_max}");
}

#[test]
fn held_right_aileron_rolls_right_at_the_roll_mode_rate() {
    let (plant, x0, u0) = trimmed();
    let delta = 2f64.to_radians();
    let opts = SimOptions {
        dt: 0.01,
        t_end: 8.0,
        record_every: 1,
    };
    let traj = simulate(
        &plant,
        &x0,
        opts,
        |_, _, u| {
            u.copy_from_slice(&u0);
            u[input::AILERON] += delta;
        },
        &mut FaultSchedule::healthy(),
    )
    .unwrap();
    // Roll mode: p_ss = L_da delta / |lambda_roll| = 0.23 * 0.0349 / 0.869 = 0.0092 rad/s.
    let expected = 0.23 * delta / 0.869;
    let window: Vec<f64> = traj
        .time
        .iter()
        .zip(&traj.states)
        .filter(|(t, _)| **t >= 3.0)
        .map(|(_, s)| s[state::P])
        .collect();
    let mean = window.iter().sum::<f64>() / window.len() as f64;
    assert!(mean > 0.0, "positive aileron must roll right, p = {mean}");
    assert!(
        (mean / expected - 1.0).abs() < 0.35,
        "p = {mean}, roll-mode estimate {expected}"
    );
    assert!(traj.states.last().unwrap()[state::PHI] > 0.02);
}

#[test]
fn energy_is_conserved_with_aerodynamics_and_thrust_off() {
    let mut ac = Aircraft::b747();
    ac.forces = ForceSwitches {
        aerodynamics: false,
        thrust: false,
    };
    let mut x = vec![0.0; N_STATES];
    x[state::P] = 0.03;
    x[state::Q] = 0.01;
    x[state::R] = -0.02;
    x[state::V] = 237.5;
    x[state::ALPHA] = 0.05;
    x[state::BETA] = 0.02;
    x[state::PHI] = 0.1;
    x[state::THETA] = 0.05;
    x[state::H] = 8000.0;
    let e0 = ac.energy(&x);
    let opts = SimOptions {
        dt: 0.01,
        t_end: 20.0,
        record_every: 100,
    };
    let traj = simulate(
        &ac,
        &x,
        opts,
        |_, _, u| u.fill(0.0),
        &mut FaultSchedule::healthy(),
    )
    .unwrap();
    for s in &traj.states {
        assert!(
            (ac.energy(s) / e0 - 1.0).abs() < 1e-9,
            "{}",
            ac.energy(s) / e0 - 1.0
        );
    }
    // It falls: the altitude lost is close to g t^2 / 2 from a near-level start.
    let last = traj.states.last().unwrap();
    assert!(last[state::H] < 8000.0 - 1000.0);
}

#[test]
fn table_a1_limits_and_rate_limits_are_never_exceeded() {
    let (plant, x0, u0) = trimmed();
    let faults = vec![
        ScheduledFault {
            input: input::RUDDER,
            start_time: 4.0,
            kind: ActuatorFaultKind::HardOver {
                position: 1.0,
                rate: None,
            },
        },
        ScheduledFault {
            input: input::ELEVATOR,
            start_time: 6.0,
            kind: ActuatorFaultKind::Drift { rate: -0.5 },
        },
    ];
    let mut schedule = FaultSchedule::new(faults, 8).unwrap();
    let opts = SimOptions {
        dt: 0.01,
        t_end: 12.0,
        record_every: 1,
    };
    let traj = simulate(
        &plant,
        &x0,
        opts,
        |t, _, u| {
            u.copy_from_slice(&u0);
            // Commands far beyond every limit, both ways.
            u[input::ELEVATOR] = 0.8 * (2.0 * t).sin();
            u[input::AILERON] = 0.9 * (3.0 * t).cos();
            u[input::STABILIZER] = 0.5 * (0.5 * t).sin();
        },
        &mut schedule,
    )
    .unwrap();
    let acts = plant.aircraft.actuators;
    for (k, s) in traj.states.iter().enumerate() {
        for (i, a) in acts.iter().enumerate() {
            let d = s[N_STATES + i];
            assert!(
                d >= a.min && d <= a.max,
                "surface {i} at {d} rad, limits [{}, {}]",
                a.min,
                a.max
            );
            if k > 0 {
                let prev = traj.states[k - 1][N_STATES + i];
                assert!(
                    (d - prev).abs() <= a.rate * 0.01 * (1.0 + 1e-9),
                    "surface {i} rate"
                );
            }
        }
    }
    // The hard-over command jumps to 1 rad at t = 4 s; the rudder runs away at its rate limit,
    // 50 deg/s = 0.5 deg a step, exactly (RK4 of a constant rate), while it is more than
    // rate x time constant = 2.5 deg from the stop: the runaway the fault library documents.
    let rudder = |k: usize| traj.states[k][N_STATES + input::RUDDER];
    let k0 = (4.0f64 / 0.01).round() as usize;
    assert!(traj.time[k0] >= 4.0 - 1e-9 && traj.time[k0] < 4.0 + 1e-9);
    for k in k0 + 1..=k0 + 10 {
        let step = rudder(k) - rudder(k - 1);
        assert!(
            (step - acts[input::RUDDER].rate * 0.01).abs() < 1e-12,
            "step {k}: {step}"
        );
    }
    // The hard-over rudder ends on its +25 deg stop.
    let last = traj.states.last().unwrap();
    assert!((last[N_STATES + input::RUDDER] - 25f64.to_radians()).abs() < 1e-9);
}

#[test]
fn a_stuck_surface_stays_where_it_was_commanded_at_onset() {
    let (plant, x0, u0) = trimmed();
    let mut schedule = FaultSchedule::new(
        vec![ScheduledFault {
            input: input::AILERON,
            start_time: 2.0,
            kind: ActuatorFaultKind::Stuck,
        }],
        8,
    )
    .unwrap();
    let opts = SimOptions {
        dt: 0.01,
        t_end: 6.0,
        record_every: 1,
    };
    let traj = simulate(
        &plant,
        &x0,
        opts,
        |t, _, u| {
            u.copy_from_slice(&u0);
            u[input::AILERON] = 0.05 * t;
        },
        &mut schedule,
    )
    .unwrap();
    // From onset the delivered command is frozen at 0.1 rad; the surface settles there.
    for (t, u) in traj.time.iter().zip(&traj.inputs) {
        if *t >= 2.0 {
            assert!((u[input::AILERON] - 0.1).abs() < 1e-12);
        }
    }
    let last = traj.states.last().unwrap();
    assert!((last[N_STATES + input::AILERON] - 0.1).abs() < 1e-6);
}

#[test]
fn deviation_plant_is_at_rest_at_the_trim() {
    let (plant, x0, u0) = trimmed();
    let dev = DeviationPlant::new(plant, x0, u0.to_vec()).unwrap();
    let mut xdot = vec![0.0; dev.state_dim()];
    dev.derivative(0.0, &vec![0.0; dev.state_dim()], &[0.0; 8], &mut xdot);
    assert!(xdot.iter().all(|v| v.abs() < 1e-9), "{xdot:?}");
}

#[test]
fn no_trim_beyond_the_limits_says_which_and_by_how_much() {
    let ac = Aircraft::b747();
    // Climbing at 10 deg at 8000 m needs more than the four JT9Ds deliver there.
    let e = trim(
        &ac,
        &TrimRequest::new(&ac, 237.5, 8000.0, 10f64.to_radians()),
    )
    .unwrap_err();
    assert!(matches!(e, TrimError::ThrustLimit { .. }), "{e}");
    assert!(e.to_string().contains("N needed"), "{e}");
    // Slow at altitude: lift needs an angle of attack or elevator the model does not allow.
    let e = trim(&ac, &TrimRequest::new(&ac, 120.0, 10000.0, 0.0)).unwrap_err();
    assert!(
        matches!(
            e,
            TrimError::AngleOfAttack { .. } | TrimError::SurfaceLimit { .. }
        ),
        "{e}"
    );
    let e = trim(
        &ac,
        &TrimRequest::new(&ac, 237.5, 8000.0, -10f64.to_radians()),
    )
    .unwrap_err();
    assert!(
        matches!(e, TrimError::NegativeThrust { required_n } if required_n < -1e5),
        "{e}"
    );
    let e = trim(&ac, &TrimRequest::new(&ac, 237.5, 30000.0, 0.0)).unwrap_err();
    assert_eq!(
        e.to_string(),
        "altitude (m) = 30000 is outside the range [0, 20000] where the model is defined"
    );
    // The stabilizer held at its -12 deg stop forces the elevator past its +17 deg stop.
    let mut req = TrimRequest::new(&ac, 237.5, 8000.0, 0.0);
    req.stabilizer = -12f64.to_radians();
    let e = trim(&ac, &req).unwrap_err();
    assert!(
        matches!(
            e,
            TrimError::SurfaceLimit {
                surface: "elevator",
                ..
            }
        ),
        "{e}"
    );
}
