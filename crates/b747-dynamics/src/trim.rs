//! Trim for straight flight (wings level, no sideslip demanded) at a given true airspeed,
//! altitude and flight-path angle, and the linear model about it.

use crate::aircraft::{input, state, Aircraft, N_INPUTS, N_STATES};
use crate::atmosphere::ALTITUDE_RANGE;
use crate::linearize::{jacobian, StepControl};
use faer::Mat;
use thiserror::Error;

/// What to trim for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrimRequest {
    /// True airspeed, m/s.
    pub speed: f64,
    /// Altitude, m.
    pub altitude: f64,
    /// Flight-path angle, rad (positive climbing).
    pub gamma: f64,
    /// Stabilizer deflection held during trim, rad; the elevator balances the pitching moment.
    pub stabilizer: f64,
    /// Reject trims that need more thrust than the engines have at this altitude, or negative
    /// thrust. The thesis's envelope corners need both (gamma = +10 deg needs about 1.7 times
    /// the thrust a 747-100 has at 8 km; gamma = -10 deg at 230 m/s needs about -300 kN, i.e.
    /// speed brakes the model does not have); envelope sweeps switch this off and say so.
    pub enforce_thrust_limit: bool,
}

impl TrimRequest {
    /// Straight flight at `speed`, `altitude`, `gamma` with the stabilizer at the data file's
    /// reference setting and the thrust limit enforced.
    pub fn new(aircraft: &Aircraft, speed: f64, altitude: f64, gamma: f64) -> Self {
        Self {
            speed,
            altitude,
            gamma,
            stabilizer: aircraft.reference.stabilizer,
            enforce_thrust_limit: true,
        }
    }
}

/// A trimmed operating point.
#[derive(Debug, Clone, PartialEq)]
pub struct TrimPoint {
    /// The 10 thesis states.
    pub x: [f64; N_STATES],
    /// The 8 inputs (surfaces rad, engines in thrust units).
    pub u: [f64; N_INPUTS],
    /// Largest |xdot| of the six force and moment equations at the solution (rad/s², m/s², rad/s).
    pub residual: f64,
    /// Newton iterations used.
    pub iterations: usize,
}

impl TrimPoint {
    /// Angle of attack in degrees.
    pub fn alpha_deg(&self) -> f64 {
        self.x[state::ALPHA].to_degrees()
    }
}

/// Why there is no trim.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum TrimError {
    /// A requested condition outside the range where the model is defined.
    #[error("{what} = {value} is outside the range [{min}, {max}] where the model is defined")]
    OutOfRange {
        /// Which quantity (speed, altitude, flight-path angle, ...).
        what: &'static str,
        /// The value asked for (in the unit of the range).
        value: f64,
        /// Lower end of the range.
        min: f64,
        /// Upper end of the range.
        max: f64,
    },
    /// Newton's method did not bring the force and moment residual to zero.
    #[error("trim did not converge: residual {residual:.3e} after {iterations} Newton iterations")]
    NoConvergence {
        /// Newton iterations run.
        iterations: usize,
        /// Largest |xdot| of the trimmed equations left.
        residual: f64,
    },
    /// The trim needs a surface beyond its Table A.1 range.
    #[error("no trim within the surface limits: the {surface} would need {required_deg:.2} deg, Table A.1 allows [{min_deg}, {max_deg}] deg")]
    SurfaceLimit {
        /// The surface, e.g. `elevator`.
        surface: &'static str,
        /// The deflection the trim needs, degrees.
        required_deg: f64,
        /// Lower limit, degrees.
        min_deg: f64,
        /// Upper limit, degrees.
        max_deg: f64,
    },
    /// The trim needs more thrust than the engines give at this altitude.
    #[error("no trim within the engines' thrust: {required_n:.0} N needed, {available_n:.0} N available at {altitude} m (all four engines)")]
    ThrustLimit {
        /// Total thrust needed, N.
        required_n: f64,
        /// Total maximum thrust of the four engines at `altitude`, N.
        available_n: f64,
        /// Altitude, m.
        altitude: f64,
    },
    /// The trim needs negative thrust (a descent steeper than drag allows).
    #[error("no trim with engines alone: the descent needs {required_n:.0} N of thrust, i.e. more drag than the clean aircraft has (the model has no speed brakes)")]
    NegativeThrust {
        /// Total thrust needed (negative), N.
        required_n: f64,
    },
    /// The trim angle of attack is outside the range of the linear aerodynamics.
    #[error("trim needs alpha = {alpha_deg:.2} deg, outside the [-5, 15] deg where the linear aerodynamic expansion holds")]
    AngleOfAttack {
        /// The trim angle of attack, degrees.
        alpha_deg: f64,
    },
}

const THRUST_SCALE: f64 = 1e5;

/// Unknowns z = [alpha, beta, elevator, aileron, rudder, total thrust / 1e5 N] -> (x, u).
fn assemble(ac: &Aircraft, req: &TrimRequest, z: &[f64; 6]) -> ([f64; N_STATES], [f64; N_INPUTS]) {
    let mut x = [0.0; N_STATES];
    x[state::V] = req.speed;
    x[state::ALPHA] = z[0];
    x[state::BETA] = z[1];
    x[state::H] = req.altitude;
    // Wings level: sin(gamma) = cos(beta) sin(theta - alpha).
    x[state::THETA] = z[0] + (req.gamma.sin() / z[1].cos()).clamp(-1.0, 1.0).asin();
    let mut u = [0.0; N_INPUTS];
    u[input::ELEVATOR] = z[2];
    u[input::AILERON] = z[3];
    u[input::RUDDER] = z[4];
    u[input::STABILIZER] = req.stabilizer;
    let per_engine = z[5] * THRUST_SCALE / 4.0 / ac.engines.thrust_unit;
    for i in 0..4 {
        u[input::ENGINE1 + i] = per_engine;
    }
    (x, u)
}

fn residual(ac: &Aircraft, req: &TrimRequest, z: &[f64; 6]) -> [f64; 6] {
    let (x, u) = assemble(ac, req, z);
    let mut xdot = [0.0; N_STATES];
    ac.derivative_unlimited(&x, &u, &mut xdot);
    [
        xdot[state::V],
        xdot[state::ALPHA],
        xdot[state::BETA],
        xdot[state::P],
        xdot[state::Q],
        xdot[state::R],
    ]
}

fn norm(r: &[f64; 6]) -> f64 {
    r.iter().fold(0.0, |a, v| a.max(v.abs()))
}

/// Solves 6x6 `J d = -r` by Gaussian elimination with partial pivoting; `None` if singular.
fn solve6(mut j: [[f64; 6]; 6], mut r: [f64; 6]) -> Option<[f64; 6]> {
    for c in 0..6 {
        let piv = (c..6).max_by(|&a, &b| j[a][c].abs().total_cmp(&j[b][c].abs()))?;
        if j[piv][c].abs() < 1e-300 {
            return None;
        }
        j.swap(c, piv);
        r.swap(c, piv);
        for row in c + 1..6 {
            let f = j[row][c] / j[c][c];
            for k in c..6 {
                j[row][k] -= f * j[c][k];
            }
            r[row] -= f * r[c];
        }
    }
    let mut d = [0.0; 6];
    for c in (0..6).rev() {
        let mut s = -r[c];
        for k in c + 1..6 {
            s -= j[c][k] * d[k];
        }
        d[c] = s / j[c][c];
    }
    Some(d)
}

/// Trims the aircraft: Newton's method on the six force and moment equations for angle of
/// attack, sideslip, elevator, aileron, rudder and (equal) engine thrust, with a backtracking
/// line search. Then checks the answer against Table A.1 and the engines' thrust.
pub fn trim(ac: &Aircraft, req: &TrimRequest) -> Result<TrimPoint, TrimError> {
    let range = |what, value: f64, min: f64, max: f64| {
        if value.is_finite() && (min..=max).contains(&value) {
            Ok(())
        } else {
            Err(TrimError::OutOfRange {
                what,
                value,
                min,
                max,
            })
        }
    };
    range("speed (m/s)", req.speed, 50.0, 320.0)?;
    range("altitude (m)", req.altitude, 0.0, ALTITUDE_RANGE.1)?;
    range("gamma (deg)", req.gamma.to_degrees(), -30.0, 30.0)?;
    range("stabilizer (rad)", req.stabilizer, -0.5, 0.5)?;

    // Start: lift = weight at alpha from CL0/CL_alpha; thrust = weight * (0.06 + sin gamma).
    let air = crate::atmosphere::isa(req.altitude);
    let qbar_s = 0.5 * air.density * req.speed * req.speed * ac.wing_area;
    let weight = ac.mass * ac.gravity;
    let alpha0 = if ac.aero.lift_alpha.abs() > 1e-9 {
        ((weight * req.gamma.cos() / qbar_s - ac.aero.lift_0) / ac.aero.lift_alpha)
            .clamp(-0.1, 0.25)
    } else {
        0.03
    };
    let thrust0 = (weight * (0.06 + req.gamma.sin())).max(1e4) / THRUST_SCALE;
    let mut z = [alpha0, 0.0, 0.0, 0.0, 0.0, thrust0];
    let mut r = residual(ac, req, &z);
    let tolerance = 1e-11;
    let max_iterations = 60;
    let mut iterations = 0;
    while norm(&r) > tolerance && iterations < max_iterations {
        iterations += 1;
        let mut jac = [[0.0; 6]; 6];
        for k in 0..6 {
            let h = 1e-6 * z[k].abs().max(1e-2);
            let mut zp = z;
            let mut zm = z;
            zp[k] += h;
            zm[k] -= h;
            let rp = residual(ac, req, &zp);
            let rm = residual(ac, req, &zm);
            for i in 0..6 {
                jac[i][k] = (rp[i] - rm[i]) / (zp[k] - zm[k]);
            }
        }
        let Some(step) = solve6(jac, r) else {
            return Err(TrimError::NoConvergence {
                iterations,
                residual: norm(&r),
            });
        };
        let mut lambda = 1.0;
        loop {
            let mut zn = z;
            for k in 0..6 {
                zn[k] += lambda * step[k];
            }
            let rn = residual(ac, req, &zn);
            if norm(&rn) < norm(&r) || lambda < 1e-4 {
                z = zn;
                r = rn;
                break;
            }
            lambda *= 0.5;
        }
    }
    let res = norm(&r);
    if res.is_nan() || res > 1e-8 {
        return Err(TrimError::NoConvergence {
            iterations,
            residual: res,
        });
    }
    let (x, u) = assemble(ac, req, &z);
    let alpha_deg = x[state::ALPHA].to_degrees();
    if !(-5.0..=15.0).contains(&alpha_deg) {
        return Err(TrimError::AngleOfAttack { alpha_deg });
    }
    let surfaces = ["elevator", "aileron", "rudder", "stabilizer"];
    for (i, name) in surfaces.iter().enumerate() {
        let act = &ac.actuators[i];
        // A hair of tolerance so that a trim exactly on a stop is accepted.
        if u[i] < act.min - 1e-12 || u[i] > act.max + 1e-12 {
            return Err(TrimError::SurfaceLimit {
                surface: name,
                required_deg: u[i].to_degrees(),
                min_deg: act.min.to_degrees(),
                max_deg: act.max.to_degrees(),
            });
        }
    }
    let total = z[5] * THRUST_SCALE;
    let available = 4.0 * ac.engines.max_thrust(req.altitude);
    if req.enforce_thrust_limit && total < 0.0 {
        return Err(TrimError::NegativeThrust { required_n: total });
    }
    if req.enforce_thrust_limit && total > available {
        return Err(TrimError::ThrustLimit {
            required_n: total,
            available_n: available,
            altitude: req.altitude,
        });
    }
    Ok(TrimPoint {
        x,
        u,
        residual: res,
        iterations,
    })
}

/// The linear model `xdot = A x + B u` (deviations) about a trim point.
#[derive(Debug, Clone)]
pub struct Linearization {
    /// `∂f/∂x` at the trim (10 x 10), central differences.
    pub a: Mat<f64>,
    /// `∂f/∂u` at the trim (10 x 8), central differences.
    pub b: Mat<f64>,
    /// The operating point `(x*, u*)`.
    pub trim: TrimPoint,
    /// The Jacobians' truncation-error estimate (see [`crate::linearize::Jacobians`]).
    pub max_relative_error_estimate: f64,
}

impl Linearization {
    /// The linearization as a `LinearModel` with the states and inputs of the thesis's
    /// Appendix B model (names, units and order, which this crate's state and input vectors
    /// follow), named `name`; it carries no norm-bounded uncertainty.
    pub fn to_linear_model(
        &self,
        name: String,
        description: String,
    ) -> Result<ftc_core::LinearModel, ftc_core::ModelError> {
        let reference = ftc_core::LinearModel::from_toml_str(crate::calibration::APPENDIX_B_TOML)?;
        let mut model = ftc_core::LinearModel::new(
            reference.states,
            reference.inputs,
            self.a.clone(),
            self.b.clone(),
        )?;
        model.name = name;
        model.description = description;
        model.source = "b747-dynamics (trim + Richardson central differences)".into();
        Ok(model)
    }
}

/// Typical sizes of the states and inputs, for the difference steps.
pub const STATE_TYPICAL: [f64; N_STATES] = [0.1, 0.1, 0.1, 100.0, 0.1, 0.1, 0.1, 0.1, 0.1, 1000.0];

/// Linearizes the thesis's 10-state model (no limits, instantaneous actuators) about a trim.
pub fn linearize(ac: &Aircraft, trim: &TrimPoint) -> Linearization {
    let mut u_typical = [0.1; N_INPUTS];
    for t in u_typical.iter_mut().skip(input::ENGINE1) {
        *t = 1e4 / ac.engines.thrust_unit;
    }
    let j = jacobian(
        |x, u, xdot| ac.derivative_unlimited(x, u, xdot),
        &trim.x,
        &trim.u,
        &STATE_TYPICAL,
        &u_typical,
        StepControl::default(),
    );
    Linearization {
        a: j.a,
        b: j.b,
        trim: trim.clone(),
        max_relative_error_estimate: j.max_relative_error_estimate,
    }
}

/// Trim and linearize in one call.
pub fn trim_and_linearize(ac: &Aircraft, req: &TrimRequest) -> Result<Linearization, TrimError> {
    let t = trim(ac, req)?;
    Ok(linearize(ac, &t))
}
