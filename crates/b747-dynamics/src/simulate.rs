//! Fixed-step fourth-order Runge-Kutta flight with actuator faults applied at the plant input.

use crate::aircraft::Constrained;
use ftc_core::injection::FaultSchedule;
use thiserror::Error;

/// Why a simulation cannot run.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SimError {
    /// A vector does not have the plant's dimension.
    #[error("{what}: expected {expected}, found {found}")]
    Dimension {
        /// Which vector (e.g. `initial state`, `operating point`).
        what: &'static str,
        /// The dimension needed, in words.
        expected: String,
        /// The dimension given, in words.
        found: String,
    },
    /// A step `dt` or final time `t_end` that is zero, negative or not finite.
    #[error("{what} = {value} must be positive and finite")]
    BadStep {
        /// Which option (`dt` or `t_end`).
        what: &'static str,
        /// The value given.
        value: f64,
    },
    /// The state became NaN or infinite.
    #[error("the state became non-finite at t = {time} s (state {index})")]
    Diverged {
        /// Time of the first non-finite state, s.
        time: f64,
        /// 0-based index of the first non-finite state entry.
        index: usize,
    },
}

/// How to fly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimOptions {
    /// Step, s.
    pub dt: f64,
    /// Final time, s.
    pub t_end: f64,
    /// Keep every k-th step in the trajectory (1 = all).
    pub record_every: usize,
}

/// A flown trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Recorded times, s, from 0.
    pub time: Vec<f64>,
    /// States, one row per recorded time.
    pub states: Vec<Vec<f64>>,
    /// Inputs the plant received (after faults), one row per recorded time.
    pub inputs: Vec<Vec<f64>>,
}

/// Flies `plant` from `x0` for `options.t_end` seconds with fixed-step RK4.
///
/// At every step `command(t, x, u)` writes the commanded inputs, then `faults` overwrite what
/// failed actuators deliver (ftc-core's [`FaultSchedule`], the same faults the linear loop
/// uses); the input is held over the step (zero-order hold, as a digital controller does).
/// After each step the plant projects its state back into range (actuators against stops).
pub fn simulate<P: Constrained>(
    plant: &P,
    x0: &[f64],
    options: SimOptions,
    mut command: impl FnMut(f64, &[f64], &mut [f64]),
    faults: &mut FaultSchedule,
) -> Result<Trajectory, SimError> {
    let n = plant.state_dim();
    let m = plant.input_dim();
    if x0.len() != n {
        return Err(SimError::Dimension {
            what: "initial state",
            expected: format!("{n} entries"),
            found: format!("{} entries", x0.len()),
        });
    }
    for (what, value) in [("dt", options.dt), ("t_end", options.t_end)] {
        if !(value.is_finite() && value > 0.0) {
            return Err(SimError::BadStep { what, value });
        }
    }
    let steps = (options.t_end / options.dt).round() as usize;
    let every = options.record_every.max(1);
    let mut traj = Trajectory {
        time: Vec::with_capacity(steps / every + 2),
        states: Vec::with_capacity(steps / every + 2),
        inputs: Vec::with_capacity(steps / every + 2),
    };
    let mut x = x0.to_vec();
    let mut u = vec![0.0; m];
    let mut stepper = Rk4::new(n);
    for k in 0..=steps {
        let t = k as f64 * options.dt;
        command(t, &x, &mut u);
        faults.apply(t, &mut u);
        if k % every == 0 || k == steps {
            traj.time.push(t);
            traj.states.push(x.clone());
            traj.inputs.push(u.clone());
        }
        if k == steps {
            break;
        }
        stepper.step(plant, t, options.dt, &mut x, &u);
        plant.project(&mut x);
        if let Some(index) = x.iter().position(|v| !v.is_finite()) {
            return Err(SimError::Diverged {
                time: t + options.dt,
                index,
            });
        }
    }
    Ok(traj)
}

/// RK4 with its work buffers, reusable across steps without allocating.
#[derive(Debug, Clone)]
pub struct Rk4 {
    k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    tmp: Vec<f64>,
}

impl Rk4 {
    /// Work buffers for a state of `n` entries.
    pub fn new(n: usize) -> Self {
        Self {
            k1: vec![0.0; n],
            k2: vec![0.0; n],
            k3: vec![0.0; n],
            k4: vec![0.0; n],
            tmp: vec![0.0; n],
        }
    }

    /// One step of length `dt` from `(t, x)` with input `u` held; overwrites `x`.
    pub fn step<P: ftc_core::plant::Plant + ?Sized>(
        &mut self,
        plant: &P,
        t: f64,
        dt: f64,
        x: &mut [f64],
        u: &[f64],
    ) {
        let n = x.len();
        plant.derivative(t, x, u, &mut self.k1);
        for i in 0..n {
            self.tmp[i] = x[i] + 0.5 * dt * self.k1[i];
        }
        plant.derivative(t + 0.5 * dt, &self.tmp, u, &mut self.k2);
        for i in 0..n {
            self.tmp[i] = x[i] + 0.5 * dt * self.k2[i];
        }
        plant.derivative(t + 0.5 * dt, &self.tmp, u, &mut self.k3);
        for i in 0..n {
            self.tmp[i] = x[i] + dt * self.k3[i];
        }
        plant.derivative(t + dt, &self.tmp, u, &mut self.k4);
        for i in 0..n {
            x[i] += dt / 6.0 * (self.k1[i] + 2.0 * self.k2[i] + 2.0 * self.k3[i] + self.k4[i]);
        }
    }
}
