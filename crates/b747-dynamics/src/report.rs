//! Reports of a trim point and a linearization, with every state and input named (the
//! JSON of `ftc trim --json` and `ftc linearize --json`, and their text).

use crate::{input, modes, state, Aircraft, Linearization, ModeError, TrimPoint};
use ftc_core::matrix::to_rows;
use serde::Serialize;
use std::fmt::Write;

/// A trim point as `ftc trim --json` shows it.
#[derive(Debug, Serialize)]
pub struct TrimReport {
    /// True airspeed asked for, m/s.
    pub speed: f64,
    /// Altitude asked for, m.
    pub altitude: f64,
    /// Flight-path angle asked for, degrees.
    pub gamma_deg: f64,
    /// The names of the 10 states, in the order of `x`.
    pub states: Vec<&'static str>,
    /// The names of the 8 inputs, in the order of `u`.
    pub inputs: Vec<&'static str>,
    /// The 10 thesis states (SI, rad).
    pub x: Vec<f64>,
    /// The 8 inputs (surfaces rad, engines in B0's unit, 0.01 N).
    pub u: Vec<f64>,
    /// Trim angle of attack, degrees.
    pub alpha_deg: f64,
    /// Trim pitch angle, degrees.
    pub theta_deg: f64,
    /// Trim elevator, degrees.
    pub elevator_deg: f64,
    /// Trim thrust of one engine, N.
    pub thrust_per_engine_n: f64,
    /// Largest |xdot| of the force and moment equations at the trim.
    pub residual: f64,
    /// Newton iterations of the trim.
    pub iterations: usize,
}

impl TrimReport {
    /// The report of trim point `t` of `ac`, asked for at `speed` m/s, `altitude` m and
    /// flight-path angle `gamma_deg`.
    pub fn new(ac: &Aircraft, speed: f64, altitude: f64, gamma_deg: f64, t: &TrimPoint) -> Self {
        Self {
            speed,
            altitude,
            gamma_deg,
            states: state::NAMES.to_vec(),
            inputs: input::NAMES.to_vec(),
            x: t.x.to_vec(),
            u: t.u.to_vec(),
            alpha_deg: t.alpha_deg(),
            theta_deg: t.x[state::THETA].to_degrees(),
            elevator_deg: t.u[input::ELEVATOR].to_degrees(),
            thrust_per_engine_n: t.u[input::ENGINE1] * ac.engines.thrust_unit,
            residual: t.residual,
            iterations: t.iterations,
        }
    }

    /// The text of `ftc trim`: the condition, the trim angles and thrust, `x` and `u`.
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "B747 trimmed for straight flight at V = {} m/s, h = {} m, gamma = {} deg",
            self.speed, self.altitude, self.gamma_deg
        );
        let _ = writeln!(
            out,
            "alpha = {:.4} deg, theta = {:.4} deg, elevator = {:.4} deg, thrust = 4 x {:.0} N",
            self.alpha_deg, self.theta_deg, self.elevator_deg, self.thrust_per_engine_n
        );
        let _ = writeln!(
            out,
            "residual {:.2e} after {} Newton iterations",
            self.residual, self.iterations
        );
        let _ = writeln!(out, "\nstates x:");
        for (n, v) in self.states.iter().zip(&self.x) {
            let _ = writeln!(out, "  {n:>6} = {v:.6}");
        }
        let _ = writeln!(out, "inputs u (surfaces rad, engines in 0.01 N):");
        for (n, v) in self.inputs.iter().zip(&self.u) {
            let _ = writeln!(out, "  {n:>10} = {v:.6}");
        }
        out
    }
}

/// One mode in a report.
#[derive(Debug, Serialize)]
pub struct ModeReport {
    /// `short period`, `phugoid`, `dutch roll`, `roll` or `spiral`.
    pub name: &'static str,
    /// The eigenvalue as `[re, im]`, rad/s.
    pub eigenvalue: [f64; 2],
    /// `|λ|`, rad/s.
    pub natural_frequency: f64,
    /// Damping ratio `-Re λ / |λ|`.
    pub damping: f64,
}

/// A linearization as `ftc linearize --json` shows it.
#[derive(Debug, Serialize)]
pub struct LinearizationReport {
    /// True airspeed, m/s.
    pub speed: f64,
    /// Altitude, m.
    pub altitude: f64,
    /// Flight-path angle, degrees.
    pub gamma_deg: f64,
    /// The names of the 10 states (rows and columns of `A`).
    pub states: Vec<&'static str>,
    /// The names of the 8 inputs (columns of `B`).
    pub inputs: Vec<&'static str>,
    /// `∂f/∂x` at the trim (10 x 10), as rows.
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    /// `∂f/∂u` at the trim (10 x 8), as rows.
    #[serde(rename = "B")]
    pub b: Vec<Vec<f64>>,
    /// The trim state (SI, rad).
    pub x_trim: Vec<f64>,
    /// The trim input (surfaces rad, engines in B0's unit).
    pub u_trim: Vec<f64>,
    /// Largest |xdot| of the force and moment equations at the trim.
    pub trim_residual: f64,
    /// Truncation-error estimate of the central differences (relative).
    pub max_relative_error_estimate: f64,
    /// The five classical modes of `A` (short period, phugoid, dutch roll, roll, spiral).
    pub modes: Vec<ModeReport>,
}

impl LinearizationReport {
    /// The report of `lin`, asked for at `speed` m/s, `altitude` m and `gamma_deg`, with
    /// its modes.
    pub fn new(
        speed: f64,
        altitude: f64,
        gamma_deg: f64,
        lin: &Linearization,
    ) -> Result<Self, ModeError> {
        let m = modes(lin.a.as_ref())?;
        Ok(Self {
            speed,
            altitude,
            gamma_deg,
            states: state::NAMES.to_vec(),
            inputs: input::NAMES.to_vec(),
            a: to_rows(lin.a.as_ref()),
            b: to_rows(lin.b.as_ref()),
            x_trim: lin.trim.x.to_vec(),
            u_trim: lin.trim.u.to_vec(),
            trim_residual: lin.trim.residual,
            max_relative_error_estimate: lin.max_relative_error_estimate,
            modes: m
                .iter()
                .map(|m| ModeReport {
                    name: m.name,
                    eigenvalue: [m.eigenvalue.re, m.eigenvalue.im],
                    natural_frequency: m.natural_frequency,
                    damping: m.damping,
                })
                .collect(),
        })
    }

    /// The text of `ftc linearize`: the condition, `A` and `B` with names, and the modes.
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "B747 linearized about straight flight at V = {} m/s, h = {} m, gamma = {} deg",
            self.speed, self.altitude, self.gamma_deg
        );
        let _ = writeln!(
            out,
            "trim residual {:.2e}, difference error estimate {:.1e}",
            self.trim_residual, self.max_relative_error_estimate
        );
        let matrix = |out: &mut String, name: &str, m: &[Vec<f64>], cols: &[&str]| {
            let _ = writeln!(out, "\n{name} (rows {}):", self.states.join(", "));
            let _ = writeln!(out, "  columns: {}", cols.join(", "));
            for row in m {
                let cells: Vec<String> = row.iter().map(|v| format!("{v:>11.4e}")).collect();
                let _ = writeln!(out, "  {}", cells.join(" "));
            }
        };
        matrix(&mut out, "A", &self.a, &self.states);
        matrix(&mut out, "B", &self.b, &self.inputs);
        let _ = writeln!(out, "\nmodes:");
        for m in &self.modes {
            let _ = writeln!(
                out,
                "  {:>12}: {:.4} {:+.4}j  (wn {:.4} rad/s, zeta {:.4})",
                m.name, m.eigenvalue[0], m.eigenvalue[1], m.natural_frequency, m.damping
            );
        }
        out
    }
}
