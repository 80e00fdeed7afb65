//! Trim the nonlinear 747 for level flight at 237.5 m/s and 8000 m, fly it for 10 s with the
//! trim inputs held, then with a 2 s aileron pulse: level flight stays level, the pulse rolls
//! the aircraft.
//!
//! ```sh
//! cargo run -p b747-dynamics --example trim_and_fly
//! ```

use b747_dynamics::{
    input, simulate, state, trim, ActuatedB747, Aircraft, SimOptions, Trajectory, TrimRequest,
};
use ftc_core::injection::FaultSchedule;
use std::error::Error;

/// The two flights of `seconds` each from the trimmed state: inputs held, then an aileron
/// pulse of 2 degrees from 1 s to 3 s.
struct Flights {
    alpha_deg: f64,
    trim_residual: f64,
    held: Trajectory,
    pulse: Trajectory,
}

fn fly(seconds: f64) -> Result<Flights, Box<dyn Error>> {
    let ac = Aircraft::b747();
    let t = trim(&ac, &TrimRequest::new(&ac, 237.5, 8000.0, 0.0))?;
    let plant = ActuatedB747::new(ac);
    let x0 = plant.steady_state(&t.x, &t.u);
    let options = SimOptions {
        dt: 0.01,
        t_end: seconds,
        record_every: 10,
    };
    let u0 = t.u;
    let held = simulate(
        &plant,
        &x0,
        options,
        |_, _, u| u.copy_from_slice(&u0),
        &mut FaultSchedule::healthy(),
    )?;
    let pulse = simulate(
        &plant,
        &x0,
        options,
        |time, _, u| {
            u.copy_from_slice(&u0);
            if (1.0..3.0).contains(&time) {
                u[input::AILERON] += 2f64.to_radians();
            }
        },
        &mut FaultSchedule::healthy(),
    )?;
    Ok(Flights {
        alpha_deg: t.alpha_deg(),
        trim_residual: t.residual,
        held,
        pulse,
    })
}

fn main() -> Result<(), Box<dyn Error>> {
    let f = fly(10.0)?;
    println!(
        "trim at 237.5 m/s, 8000 m: alpha {:.3} deg, force/moment residual {:.1e}",
        f.alpha_deg, f.trim_residual
    );
    println!("   t (s)   h held (m)  V held (m/s)  phi pulse (deg)");
    for (k, time) in f.held.time.iter().enumerate().step_by(10) {
        println!(
            "{time:8.2} {:12.3} {:13.4} {:16.3}",
            f.held.states[k][state::H],
            f.held.states[k][state::V],
            f.pulse.states[k][state::PHI].to_degrees()
        );
    }
    Ok(())
}

#[cfg(test)]
#[test]
fn level_flight_stays_level_and_the_pulse_rolls() {
    main().unwrap();
    let f = fly(4.0).unwrap();
    assert!(f.trim_residual < 1e-9, "{:e}", f.trim_residual);
    let last = f.held.states.last().unwrap();
    assert!(
        (last[state::H] - 8000.0).abs() < 0.05,
        "h = {}",
        last[state::H]
    );
    assert!(
        (last[state::V] - 237.5).abs() < 1e-3,
        "V = {}",
        last[state::V]
    );
    let roll = f.pulse.states.last().unwrap()[state::PHI].to_degrees();
    // 0.91 deg at 4 s (the actuator lags and the 747 rolls slowly).
    assert!(roll.abs() > 0.5, "the aileron pulse rolled only {roll} deg");
}
