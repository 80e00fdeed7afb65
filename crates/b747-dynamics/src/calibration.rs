//! Calibration of the aerodynamic coefficients to the thesis's Appendix B model.
//!
//! The nonlinear benchmark behind A0 and B0 is not public. Each coefficient in [`TARGETS`] is
//! paired with one Appendix B entry (or, for `Cm0`, with "the elevator trims at zero"), and
//! Newton's method on this square system moves the coefficients from their published values
//! until trim + linearization at the reference condition reproduces every paired entry.

use crate::aircraft::{input, state, Aircraft};
use crate::trim::{linearize, trim, TrimError, TrimRequest};
use faer::MatRef;
use thiserror::Error;

/// The thesis's Appendix B model file, compiled in (`data/b747_appendix_b.toml`;
/// `configs/models/b747_appendix_b.toml` is the repository's user-facing copy, kept identical
/// by `tests/configs_copies.rs`).
pub const APPENDIX_B_TOML: &str = include_str!("../data/b747_appendix_b.toml");

/// Appendix B with B0's engine columns taken from this crate's aircraft (thrust along the
/// engine axes at the engine positions, at the campaign trim point), everything else as
/// printed: the model a controller for the nonlinear aircraft is designed on
/// (`data/b747_appendix_b_physical_engines.toml`, also in `configs/models/`). The printed
/// engine columns' roll, yaw, pitch, alpha and beta rows are not what thrust does (10x to
/// 2500x the rigid-body values); `tests/engine_columns.rs` compares both with the
/// linearization.
pub const APPENDIX_B_PHYSICAL_ENGINES_TOML: &str =
    include_str!("../data/b747_appendix_b_physical_engines.toml");

/// What one coefficient is calibrated to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// `A[row, col]` (state indices).
    A(usize, usize),
    /// `B[row, col]` (state row, input column).
    B(usize, usize),
    /// The trim elevator at the reference condition is zero.
    TrimElevator,
}

use state::{ALPHA, BETA, P, PHI, Q, R, V};

/// Coefficient (data-file key) and the entry it is solved from.
pub const TARGETS: [(&str, Target); 30] = [
    ("CL0", Target::A(PHI, R)),
    ("CL_alpha", Target::A(ALPHA, ALPHA)),
    ("CL_M", Target::A(ALPHA, V)),
    ("CL_q", Target::A(ALPHA, Q)),
    ("CL_de", Target::B(ALPHA, input::ELEVATOR)),
    ("CL_ih", Target::B(ALPHA, input::STABILIZER)),
    ("CD_K", Target::A(V, ALPHA)),
    ("CD_q", Target::A(V, Q)),
    ("CD_M", Target::A(V, V)),
    ("Cm0", Target::TrimElevator),
    ("Cm_alpha", Target::A(Q, ALPHA)),
    ("Cm_M", Target::A(Q, V)),
    ("Cm_q", Target::A(Q, Q)),
    ("Cm_de", Target::B(Q, input::ELEVATOR)),
    ("Cm_ih", Target::B(Q, input::STABILIZER)),
    ("CY_beta", Target::A(BETA, BETA)),
    ("CY_p", Target::A(BETA, P)),
    ("CY_r", Target::A(BETA, R)),
    ("CY_dr", Target::B(BETA, input::RUDDER)),
    ("Cl_beta", Target::A(P, BETA)),
    ("Cl_p", Target::A(P, P)),
    ("Cl_r", Target::A(P, R)),
    ("Cl_da", Target::B(P, input::AILERON)),
    ("Cl_dr", Target::B(P, input::RUDDER)),
    ("Cn_beta", Target::A(R, BETA)),
    ("Cn_p", Target::A(R, P)),
    ("Cn_r", Target::A(R, R)),
    ("Cn_betadot", Target::A(R, PHI)),
    ("Cn_da", Target::B(R, input::AILERON)),
    ("Cn_dr", Target::B(R, input::RUDDER)),
];

/// Why the calibration failed.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum CalibrationError {
    /// A Newton iterate could not be trimmed at the reference condition.
    #[error("trim at the reference condition failed during calibration: {0}")]
    Trim(#[from] TrimError),
    /// Newton's method stopped before every target matched.
    #[error("calibration did not converge: largest relative mismatch {mismatch:.3e} after {iterations} iterations")]
    NoConvergence {
        /// Newton iterations run.
        iterations: usize,
        /// Largest relative mismatch left over the targets.
        mismatch: f64,
    },
    /// A coefficient does not move its target entry (a zero column of the Jacobian).
    #[error(
        "the calibration Jacobian is singular (coefficient {key} has no effect on its target)"
    )]
    Singular {
        /// The data-file key of the coefficient.
        key: &'static str,
    },
    /// The target `A0`/`B0` do not have the Appendix B shapes.
    #[error("A0 must be 10x10 and B0 10x8; found {a_rows}x{a_cols} and {b_rows}x{b_cols}")]
    Dimension {
        /// Rows of the given `A0`.
        a_rows: usize,
        /// Columns of the given `A0`.
        a_cols: usize,
        /// Rows of the given `B0`.
        b_rows: usize,
        /// Columns of the given `B0`.
        b_cols: usize,
    },
}

/// The calibrated aircraft and how well it fits.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// The aircraft with the calibrated coefficients.
    pub aircraft: Aircraft,
    /// Newton iterations taken.
    pub iterations: usize,
    /// Largest |model - target| / |target| over the targets (trim elevator: |δe| / 1 mrad).
    pub max_relative_mismatch: f64,
    /// Calibrated value of each coefficient in [`TARGETS`] order.
    pub values: Vec<(&'static str, f64)>,
}

fn evaluate(ac: &Aircraft) -> Result<Vec<f64>, TrimError> {
    let r = &ac.reference;
    let t = trim(
        ac,
        &TrimRequest {
            speed: r.speed,
            altitude: r.altitude,
            gamma: r.gamma,
            stabilizer: r.stabilizer,
            enforce_thrust_limit: true,
        },
    )?;
    let lin = linearize(ac, &t);
    Ok(TARGETS
        .iter()
        .map(|(_, target)| match *target {
            Target::A(i, j) => lin.a[(i, j)],
            Target::B(i, j) => lin.b[(i, j)],
            Target::TrimElevator => t.u[input::ELEVATOR],
        })
        .collect())
}

fn scales(wanted: &[f64]) -> Vec<f64> {
    wanted.iter().map(|w| w.abs().max(1e-3)).collect()
}

/// Solves `J d = -r` (n x n, Gaussian elimination with partial pivoting).
fn solve(mut j: Vec<Vec<f64>>, mut r: Vec<f64>) -> Result<Vec<f64>, usize> {
    let n = r.len();
    for c in 0..n {
        let piv = (c..n)
            .max_by(|&a, &b| j[a][c].abs().total_cmp(&j[b][c].abs()))
            .unwrap_or(c);
        if j[piv][c].abs() < 1e-14 {
            return Err(c);
        }
        j.swap(c, piv);
        r.swap(c, piv);
        for row in c + 1..n {
            let f = j[row][c] / j[c][c];
            for k in c..n {
                j[row][k] -= f * j[c][k];
            }
            r[row] -= f * r[c];
        }
    }
    let mut d = vec![0.0; n];
    for c in (0..n).rev() {
        let mut s = -r[c];
        for k in c + 1..n {
            s -= j[c][k] * d[k];
        }
        d[c] = s / j[c][c];
    }
    Ok(d)
}

/// Calibrates `start`'s coefficients in [`TARGETS`] so that its linearization at the reference
/// condition reproduces `a0`, `b0` (and trims with zero elevator).
pub fn calibrate(
    start: &Aircraft,
    a0: MatRef<'_, f64>,
    b0: MatRef<'_, f64>,
) -> Result<Calibration, CalibrationError> {
    if a0.nrows() != 10 || a0.ncols() != 10 || b0.nrows() != 10 || b0.ncols() != 8 {
        return Err(CalibrationError::Dimension {
            a_rows: a0.nrows(),
            a_cols: a0.ncols(),
            b_rows: b0.nrows(),
            b_cols: b0.ncols(),
        });
    }
    let wanted: Vec<f64> = TARGETS
        .iter()
        .map(|(_, t)| match *t {
            Target::A(i, j) => a0[(i, j)],
            Target::B(i, j) => b0[(i, j)],
            Target::TrimElevator => 0.0,
        })
        .collect();
    let scale = scales(&wanted);
    let n = TARGETS.len();
    let mut ac = start.clone();
    let mismatch = |ac: &Aircraft| -> Result<Vec<f64>, TrimError> {
        let got = evaluate(ac)?;
        Ok((0..n).map(|i| (got[i] - wanted[i]) / scale[i]).collect())
    };
    let worst = |r: &[f64]| r.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    let mut r = mismatch(&ac)?;
    let mut iterations = 0;
    while worst(&r) > 1e-9 && iterations < 30 {
        iterations += 1;
        let mut jac = vec![vec![0.0; n]; n];
        for (k, (key, _)) in TARGETS.iter().enumerate() {
            let theta = ac.aero.get(key).unwrap_or(0.0);
            let h = 1e-4 * theta.abs().max(1e-2);
            let mut plus = ac.clone();
            plus.aero.set(key, theta + h);
            let mut minus = ac.clone();
            minus.aero.set(key, theta - h);
            let rp = mismatch(&plus)?;
            let rm = mismatch(&minus)?;
            for i in 0..n {
                jac[i][k] = (rp[i] - rm[i]) / (2.0 * h);
            }
        }
        let step =
            solve(jac, r.clone()).map_err(|c| CalibrationError::Singular { key: TARGETS[c].0 })?;
        // Backtracking: take the full Newton step unless it makes things worse.
        let mut lambda = 1.0;
        loop {
            let mut trial = ac.clone();
            for (k, (key, _)) in TARGETS.iter().enumerate() {
                let theta = ac.aero.get(key).unwrap_or(0.0);
                trial.aero.set(key, theta + lambda * step[k]);
            }
            match mismatch(&trial) {
                Ok(rt) if worst(&rt) < worst(&r) || lambda < 1e-3 => {
                    ac = trial;
                    r = rt;
                    break;
                }
                Err(e) if lambda < 1e-3 => return Err(e.into()),
                _ => lambda *= 0.5,
            }
        }
    }
    let max_relative_mismatch = worst(&r);
    if max_relative_mismatch > 1e-6 {
        return Err(CalibrationError::NoConvergence {
            iterations,
            mismatch: max_relative_mismatch,
        });
    }
    let values = TARGETS
        .iter()
        .map(|(key, _)| (*key, ac.aero.get(key).unwrap_or(f64::NAN)))
        .collect();
    Ok(Calibration {
        aircraft: ac,
        iterations,
        max_relative_mismatch,
        values,
    })
}

/// The aircraft with every calibrated coefficient reset to its published value (or to the
/// documented starting value where none is published): the calibration's starting point.
pub fn published_start(
    file: &crate::data::AircraftFile,
) -> Result<Aircraft, crate::data::DataError> {
    let mut ac = Aircraft::from_file(file)?;
    for (key, entry) in file.aero_entries() {
        if let Some(p) = entry.published {
            ac.aero.set(key, p);
        }
    }
    // Documented starting values for the coefficients with no published value.
    for (key, start) in [
        ("CL_ih", -0.6),
        ("CD_K", 0.045),
        ("Cm_ih", 2.4),
        ("Cn_betadot", 0.0),
    ] {
        ac.aero.set(key, start);
    }
    Ok(ac)
}

/// Rewrites the `value = ...` of each `KEY = { value = ...` line of a data file's text.
pub fn rewrite_values(text: &str, values: &[(&str, f64)]) -> String {
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        let mut replaced = None;
        for (key, v) in values {
            let prefix = format!("{key} = {{ value = ");
            if let Some(rest) = line.strip_prefix(&prefix) {
                if let Some(comma) = rest.find(',') {
                    replaced = Some(format!("{prefix}{v:.6e}{}", &rest[comma..]));
                }
            }
        }
        out.push_str(replaced.as_deref().unwrap_or(line));
        out.push('\n');
    }
    out
}
