//! Reports of a trim point and a linearization, with every state and input named (the
//! JSON of `ftc trim --json` and `ftc linearize --json`, and their text).

use crate::{input, modes, state, Aircraft, Linearization, ModeError, TrimPoint};
use ftc_core::matrix::to_rows;
use serde::Serialize;
use std::fmt::Write;

/// A trim point as `ftc trim --json` shows it.
#[derive(Debug, Serialize)]
pub struct TrimReport {
    pub speed: f64,
    pub altitude: f64,
    pub gamma_deg: f64,
    pub states: Vec<&'static str>,
    pub inputs: Vec<&'static str>,
    /// The 10 thesis states (SI, rad).
    pub x: Vec<f64>,
    /// The 8 inputs (surfaces rad, engines in B0's unit, 0.01 N).
    pub u: Vec<f64>,
    pub alpha_deg: f64,
    pub theta_deg: f64,
    pub elevator_deg: f64,
    pub thrust_per_engine_n: f64,
    /// Largest |xdot| of the force and moment equations at the trim.
    pub residual: f64,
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
    pub name: &'static str,
    pub eigenvalue: [f64; 2],
    pub natural_frequency: f64,
    pub damping: f64,
}

/// A linearization as `ftc linearize --json` shows it.
#[derive(Debug, Serialize)]
pub struct LinearizationReport {
    pub speed: f64,
    pub altitude: f64,
    pub gamma_deg: f64,
    pub states: Vec<&'static str>,
    pub inputs: Vec<&'static str>,
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    #[serde(rename = "B")]
    pub b: Vec<Vec<f64>>,
    pub x_trim: Vec<f64>,
    pub u_trim: Vec<f64>,
    pub trim_residual: f64,
    /// Truncation-error estimate of the central differences (relative).
    pub max_relative_error_estimate: f64,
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
