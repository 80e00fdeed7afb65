//! Criterion benchmarks of the nonlinear 747: one derivative evaluation (`b747/rhs`) and 100 s
//! of flight, fixed-step RK4 at 100 Hz (`b747/sim100s`). `benches/peers/jsbsim_b747.py` flies
//! JSBSim's 747 for the same 100 s in the same run (docs/performance.md).

use b747_dynamics::{input, simulate, trim, ActuatedB747, Aircraft, SimOptions, TrimRequest};
use criterion::{criterion_group, criterion_main, Criterion};
use ftc_core::injection::FaultSchedule;
use ftc_core::plant::Plant;
use std::hint::black_box;

fn setup() -> (ActuatedB747, Vec<f64>, [f64; 8]) {
    let ac = Aircraft::b747();
    let t = trim(&ac, &TrimRequest::new(&ac, 237.5, 8000.0, 0.0)).expect("trim at the centre");
    let plant = ActuatedB747::new(ac);
    let x0 = plant.steady_state(&t.x, &t.u);
    (plant, x0, t.u)
}

fn b747(c: &mut Criterion) {
    let (plant, x0, u0) = setup();
    let mut group = c.benchmark_group("b747");
    let mut xdot = vec![0.0; x0.len()];
    group.bench_function("rhs", |b| {
        b.iter(|| plant.derivative(0.0, black_box(&x0), black_box(&u0), &mut xdot));
    });
    group.bench_function("sim100s", |b| {
        b.iter(|| {
            // Trim commands plus a 1-degree aileron doublet, so the aircraft actually moves.
            let opts = SimOptions {
                dt: 0.01,
                t_end: 100.0,
                record_every: 100,
            };
            let traj = simulate(
                &plant,
                black_box(&x0),
                opts,
                |t, _, u| {
                    u.copy_from_slice(&u0);
                    if (1.0..3.0).contains(&t) {
                        u[input::AILERON] += 1f64.to_radians();
                    } else if (3.0..5.0).contains(&t) {
                        u[input::AILERON] -= 1f64.to_radians();
                    }
                },
                &mut FaultSchedule::healthy(),
            )
            .expect("finite flight");
            black_box(traj.states.len())
        });
    });
    group.finish();
}

criterion_group!(benches, b747);
criterion_main!(benches);
