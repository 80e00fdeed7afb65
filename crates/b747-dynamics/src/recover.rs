//! Recoverability: the trim of a failed or damaged aircraft as a constrained problem, and the
//! moment authority its healthy effectors have left at that trim.
//!
//! **The problem.** Steady straight flight (`p = q = r = 0`, so the heading rate is zero) at a
//! given true airspeed `V`, altitude `h` and flight-path angle `γ`. The unknowns are the
//! attitude `(α, β, φ, θ)` and every effector that still follows its command (the four
//! surfaces, each engine's thrust on its own); a failed effector is *held* at the value its
//! fault leaves it at. Seven equations must vanish: the six force and moment equations
//! `V̇ = α̇ = β̇ = ṗ = q̇ = ṙ = 0` and the flight path `ḣ / V = sin γ`. Every unknown has
//! bounds: Table A.1 for each surface (scaled by a remaining effectiveness), `[0, T_max(h)]`
//! for each engine, α in the model's `[-5, 15]` deg, `|β| <= 15` deg, `|φ| <= 30` deg and
//! `|θ| <= 45` deg (the last three are this module's choice: a sideslip beyond 15 deg leaves
//! the linear aerodynamics, a bank beyond 30 deg is no longer a wings-level recovery).
//!
//! **The objective.** With 12 unknowns and 7 equations, many trims exist. This module picks
//! the one of *least change from the healthy aircraft's trim* at the same condition (today's
//! [`crate::trim()`]): it minimizes `Σ_k ((z_k - z_k^ref) / s_k)^2`, where `s_k` is the half
//! travel of a surface, the maximum thrust of an engine, 15 deg of sideslip and 30 deg of
//! bank (α and θ carry a weight of 1e-6: they follow the equations). With no fault the healthy
//! trim is the answer, exactly. Where the healthy trim does not exist (e.g. a climb the
//! engines cannot hold), the reference is today's trim's starting point (wings level, no
//! sideslip, surfaces at zero and the stabilizer at its reference, equal thrust).
//!
//! **The solver** ([`recovery_trim`]): first the bounded least-squares problem `min ||F(z)||²`
//! over the box (Levenberg-Marquardt steps, each a box-constrained quadratic program solved by
//! a primal active-set method); if its minimum is not zero, no trim exists. From the feasible
//! point, an augmented-Lagrangian SQP (Gauss-Newton Hessian, the same box QP per step) moves to
//! the least-change trim; a final Newton polish on the free unknowns brings the residual to
//! that of today's trim (below 1e-11).
//!
//! **No trim is a result** ([`NotRecoverable`]): the problem is re-solved with every bound
//! widened, and the unknown that then leaves its limits the most is named with what it would
//! need ("with the rudder held at 25.00 deg the trim needs 31.2 deg of aileron and the limit is
//! 20.0 deg"); if even that has no solution, the equation that stays unbalanced is named (all
//! engines out in level flight: the speed equation, no thrust balances the drag).
//!
//! **Remaining authority** ([`Authority`]): at the trim, the moments `(L, M, N)` the healthy
//! effectors can still add form a zonotope, the image of the box of their remaining travel
//! under the moment effectiveness (central differences at the trim). Its extent along each
//! axis, keeping the other two moments at zero, is the margin of that axis, ±.

use crate::aircraft::{input, state, Aircraft, N_INPUTS, N_STATES};
use crate::atmosphere::ALTITUDE_RANGE;
use crate::linearize::{jacobian, StepControl};
use crate::stabilizable::{stabilizability, Stabilizability, StabilizabilityError};
use crate::trim::{trim, TrimError, TrimRequest};
use faer::Mat;
use ftc_core::injection::ActuatorFaultKind;
use serde::Serialize;
use std::fmt;
use thiserror::Error;

/// Number of attitude unknowns (α, β, φ, θ).
const N_ATT: usize = 4;
/// Number of equations: V̇, α̇, β̇, ṗ, q̇, ṙ and the flight path.
const N_EQ: usize = 7;
/// The flight-path equation's weight in the residual: the flight path is the condition asked
/// for, so where no trim exists the least-squares answer keeps it and shows the imbalance in
/// the force and moment equations (all engines out: the speed equation, not a glide).
const FLIGHT_PATH_WEIGHT: f64 = 1e3;
/// Largest number of unknowns.
const N_MAX: usize = N_ATT + N_INPUTS;

/// The equations, as [`NotRecoverable::Unbalanced`] names them.
pub const EQUATIONS: [&str; N_EQ] = [
    "speed (V dot, m/s^2)",
    "angle of attack (alpha dot, rad/s)",
    "sideslip (beta dot, rad/s)",
    "roll (p dot, rad/s^2)",
    "pitch (q dot, rad/s^2)",
    "yaw (r dot, rad/s^2)",
    "flight path (1000 (h dot / V - sin gamma))",
];

/// Bounds of the attitude unknowns, degrees: α (the model's range), β, φ, θ.
pub const ATTITUDE_LIMITS_DEG: [(f64, f64); N_ATT] =
    [(-5.0, 15.0), (-15.0, 15.0), (-30.0, 30.0), (-45.0, 45.0)];
/// Objective scales of β and φ, degrees (their half ranges).
const ATTITUDE_SCALE_DEG: [f64; N_ATT] = [f64::INFINITY, 15.0, 30.0, f64::INFINITY];
/// Names of the attitude unknowns.
const ATTITUDE_NAMES: [&str; N_ATT] = ["alpha", "beta", "phi", "theta"];

/// What one effector can do at the trim.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "condition", rename_all = "snake_case")]
pub enum EffectorCondition {
    /// It follows its command within `[min, max]` (input units: rad, or thrust units).
    Free {
        /// Lowest value it can deliver.
        min: f64,
        /// Highest value it can deliver.
        max: f64,
    },
    /// It is held at `value` (input units) whatever is commanded.
    Held {
        /// The value it delivers.
        value: f64,
    },
}

/// Why a recoverability request cannot be evaluated (bad input, not "no trim").
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum RecoverError {
    /// A condition outside the model's range.
    #[error("{what} = {value} is outside [{min}, {max}]")]
    OutOfRange {
        /// Which key.
        what: &'static str,
        /// Given value.
        value: f64,
        /// Lower end.
        min: f64,
        /// Upper end.
        max: f64,
    },
    /// A fault names an input the aircraft does not have.
    #[error("fault {index}: input {input} does not exist (the aircraft has 8 inputs, 0-based)")]
    NoSuchInput {
        /// Position of the fault in the list.
        index: usize,
        /// The input index given.
        input: usize,
    },
    /// Two faults on one input.
    #[error("faults {first} and {second} both act on input {input} ({name})")]
    TwoFaults {
        /// The first fault.
        first: usize,
        /// The second fault.
        second: usize,
        /// The input.
        input: usize,
        /// Its name.
        name: &'static str,
    },
    /// A damage that cannot be applied (a study checks it first).
    #[error("damage: {message}")]
    Damage {
        /// What is wrong.
        message: String,
    },
    /// The PBH test of the trim failed (a solver, or a linearization that is not finite).
    #[error("the stabilizability test of the trim: {0}")]
    Stability(#[source] StabilizabilityError),
    /// A fault kind whose parameters are invalid.
    #[error("fault {index}: {source}")]
    Kind {
        /// Position of the fault in the list.
        index: usize,
        /// What is wrong.
        #[source]
        source: ftc_core::injection::KindError,
    },
}

/// What to trim: the condition and the state of each of the 8 inputs (Appendix B order).
#[derive(Debug, Clone, PartialEq)]
pub struct RecoveryRequest {
    /// True airspeed, m/s.
    pub speed: f64,
    /// Altitude, m.
    pub altitude: f64,
    /// Flight-path angle, rad.
    pub gamma: f64,
    /// Each input's condition.
    pub effectors: [EffectorCondition; N_INPUTS],
}

/// The healthy aircraft's trim at the request's condition (today's [`crate::trim()`]), or the
/// error that says why it has none.
pub fn healthy_trim(
    ac: &Aircraft,
    speed: f64,
    altitude: f64,
    gamma: f64,
) -> Result<crate::TrimPoint, TrimError> {
    trim(ac, &TrimRequest::new(ac, speed, altitude, gamma))
}

/// The limits of input `i` on the healthy aircraft at altitude `h` (input units).
pub fn input_limits(ac: &Aircraft, i: usize, h: f64) -> (f64, f64) {
    if i < input::ENGINE1 {
        (ac.actuators[i].min, ac.actuators[i].max)
    } else {
        (0.0, ac.engines.max_thrust(h) / ac.engines.thrust_unit)
    }
}

/// The reference point of the objective: the healthy trim, or (where there is none) today's
/// trim's starting guess. Returns `(x, u)`.
fn reference(
    ac: &Aircraft,
    speed: f64,
    altitude: f64,
    gamma: f64,
) -> ([f64; N_STATES], [f64; N_INPUTS]) {
    if let Ok(t) = healthy_trim(ac, speed, altitude, gamma) {
        return (t.x, t.u);
    }
    let air = crate::atmosphere::isa(altitude);
    let qbar_s = 0.5 * air.density * speed * speed * ac.wing_area;
    let weight = ac.mass * ac.gravity;
    let alpha = if ac.aero.lift_alpha.abs() > 1e-9 {
        ((weight * gamma.cos() / qbar_s - ac.aero.lift_0) / ac.aero.lift_alpha).clamp(-0.08, 0.25)
    } else {
        0.03
    };
    let mut x = [0.0; N_STATES];
    x[state::V] = speed;
    x[state::ALPHA] = alpha;
    x[state::THETA] = alpha + gamma;
    x[state::H] = altitude;
    let mut u = [0.0; N_INPUTS];
    u[input::STABILIZER] = ac.reference.stabilizer;
    let tmax = ac.engines.max_thrust(altitude);
    let per_engine = (weight * (0.06 + gamma.sin()) / 4.0).clamp(0.0, tmax);
    for i in 0..4 {
        u[input::ENGINE1 + i] = per_engine / ac.engines.thrust_unit;
    }
    (x, u)
}

/// The condition each input is left in by `faults` (`(input, kind)` pairs) at steady state,
/// with `onset_u` the inputs when they strike (the healthy trim's):
///
/// - `stuck_at`, `hard_over`: held at `position`, on the stop if beyond it;
/// - `stuck`: held at its onset value; `floating`: held at zero (a surface trailing in the
///   flow, or an engine with no command);
/// - `drift`: held on the stop it drifts toward (zero rate: healthy);
/// - `loss_of_effectiveness`: free, with its travel scaled by `1 - eps` (all lost: held at 0);
/// - `engine_failure`: held at `remaining` times its onset thrust;
/// - `oscillatory`: free, its travel narrowed by the amplitude on each side (the mean of the
///   oscillation is what trims);
/// - `abrupt`: free (the actuator still follows its command, the offset is absorbed by it).
pub fn effector_conditions(
    ac: &Aircraft,
    altitude: f64,
    onset_u: &[f64; N_INPUTS],
    faults: &[(usize, ActuatorFaultKind)],
) -> Result<[EffectorCondition; N_INPUTS], RecoverError> {
    let mut out = [EffectorCondition::Free { min: 0.0, max: 0.0 }; N_INPUTS];
    for (i, o) in out.iter_mut().enumerate() {
        let (min, max) = input_limits(ac, i, altitude);
        *o = EffectorCondition::Free { min, max };
    }
    let mut seen: [Option<usize>; N_INPUTS] = [None; N_INPUTS];
    for (index, &(i, kind)) in faults.iter().enumerate() {
        if i >= N_INPUTS {
            return Err(RecoverError::NoSuchInput { index, input: i });
        }
        if let Some(first) = seen[i] {
            return Err(RecoverError::TwoFaults {
                first,
                second: index,
                input: i,
                name: input::NAMES[i],
            });
        }
        seen[i] = Some(index);
        kind.check()
            .map_err(|source| RecoverError::Kind { index, source })?;
        let (min, max) = input_limits(ac, i, altitude);
        let held = |v: f64| EffectorCondition::Held {
            value: v.clamp(min, max),
        };
        out[i] = match kind {
            ActuatorFaultKind::StuckAt { position } => held(position),
            ActuatorFaultKind::HardOver { position, .. } => held(position),
            ActuatorFaultKind::Stuck => held(onset_u[i]),
            ActuatorFaultKind::Floating => held(0.0),
            ActuatorFaultKind::Drift { rate } if rate > 0.0 => held(max),
            ActuatorFaultKind::Drift { rate } if rate < 0.0 => held(min),
            ActuatorFaultKind::Drift { .. } | ActuatorFaultKind::Abrupt { .. } => {
                EffectorCondition::Free { min, max }
            }
            ActuatorFaultKind::LossOfEffectiveness { eps } if eps >= 1.0 => held(0.0),
            ActuatorFaultKind::LossOfEffectiveness { eps } => EffectorCondition::Free {
                min: (1.0 - eps) * min,
                max: (1.0 - eps) * max,
            },
            ActuatorFaultKind::EngineFailure { remaining } => held(remaining * onset_u[i]),
            ActuatorFaultKind::Oscillatory { amplitude, .. } => {
                if min + amplitude < max - amplitude {
                    EffectorCondition::Free {
                        min: min + amplitude,
                        max: max - amplitude,
                    }
                } else {
                    held(0.5 * (min + max))
                }
            }
        };
    }
    Ok(out)
}

/// The trim of the failed aircraft.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecoveredTrim {
    /// The 10 thesis states (`p = q = r = 0`, `ψ = 0`).
    pub x: [f64; N_STATES],
    /// The 8 inputs in Appendix B order (surfaces rad, engines in thrust units of 0.01 N),
    /// held ones included.
    pub u: [f64; N_INPUTS],
    /// Largest |xdot| of the six force and moment equations (as today's trim reports it).
    pub residual: f64,
    /// |ḣ/V - sin γ| at the solution.
    pub flight_path_residual: f64,
    /// Value of the objective (0 at the healthy trim).
    pub objective: f64,
    /// Solver iterations (feasibility, optimization and polish together).
    pub iterations: usize,
    /// Which inputs sit on a limit at the trim (names).
    pub on_limit: Vec<&'static str>,
}

/// The moment authority left at a trim: the zonotope of moment increments `(L, M, N)` (N m)
/// the free effectors can still add, and its extent along each axis with the other two
/// moments held at zero.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Authority {
    /// The axes, in order: `roll`, `pitch`, `yaw` (body axes; roll positive right wing down,
    /// pitch nose up, yaw nose right).
    pub axes: [&'static str; 3],
    /// Largest positive increment along each axis alone, N m.
    pub plus: [f64; 3],
    /// Largest negative increment along each axis alone (a positive number), N m.
    pub minus: [f64; 3],
    /// The smallest of the six, N m: how far the trim sits from the set's boundary along the
    /// worst axis direction.
    pub min_margin: f64,
    /// The same six margins as angular accelerations of the rigid body, rad/s² (`I⁻¹` applied
    /// per axis with the other two moments zero).
    pub plus_rad_s2: [f64; 3],
    /// Negative margins as angular accelerations, rad/s².
    pub minus_rad_s2: [f64; 3],
}

/// Why no trim exists.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum NotRecoverable {
    /// A trim exists once the limits are widened, and this unknown then leaves its range the
    /// most.
    Limit {
        /// The failed effectors and where they are held (text).
        held: String,
        /// The unknown, e.g. `aileron`, `engine1`, `beta`.
        unknown: &'static str,
        /// What the widened trim needs (degrees, or N for an engine).
        needed: f64,
        /// The limit it passes (same unit).
        limit: f64,
        /// `deg` or `N`.
        unit: &'static str,
    },
    /// A trim exists, but one of its unstable modes is reached by no effector that still
    /// follows its command (the PBH test of [`crate::stabilizable`]).
    Unstabilizable {
        /// The failed effectors and where they are held (text).
        held: String,
        /// The mode's growth rate, 1/s.
        re: f64,
        /// Its frequency, rad/s (0 for a real mode).
        im: f64,
        /// `σ_min([λI - A, B]) / σ_max([A, B])` (at most `PBH_TOLERANCE`).
        pbh_margin: f64,
    },
    /// Even with every bound widened the equations cannot be balanced: the one with the
    /// largest residual left.
    Unbalanced {
        /// The failed effectors and where they are held (text).
        held: String,
        /// Which equation ([`EQUATIONS`]).
        equation: &'static str,
        /// What remains of it at the least-squares solution.
        residual: f64,
    },
}

impl fmt::Display for NotRecoverable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Limit {
                held,
                unknown,
                needed,
                limit,
                unit,
            } => {
                let (n, l) = if *unit == "N" {
                    (format!("{:.0} N", needed), format!("{:.0} N", limit))
                } else {
                    (format!("{needed:.2} deg"), format!("{limit:.2} deg"))
                };
                write!(
                    f,
                    "not recoverable: {held}the trim needs {n} of {unknown} and the limit is {l}"
                )
            }
            Self::Unstabilizable {
                held,
                re,
                im,
                pbh_margin,
            } => {
                let mode = if *im > 0.0 {
                    format!("{re:+.4} ± {im:.4}j")
                } else {
                    format!("{re:+.4}")
                };
                write!(
                    f,
                    "not recoverable: {held}the trim has an unstable mode at {mode} 1/s that no effector left can move (PBH margin {pbh_margin:.1e})"
                )
            }
            Self::Unbalanced {
                held,
                equation,
                residual,
            } => write!(
                f,
                "not recoverable: {held}no trim exists even with every limit widened: the {equation} equation keeps a residual of {residual:.3e}"
            ),
        }
    }
}

/// The answer to a recoverability request.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Recovery {
    /// Whether a trim exists within every limit and the effectors that still work reach
    /// each of its unstable modes ([`crate::stabilizable`]).
    pub recoverable: bool,
    /// The least-change trim, when it exists.
    pub trim: Option<RecoveredTrim>,
    /// The authority left at it.
    pub authority: Option<Authority>,
    /// The PBH test of the trim's unstable modes against the healthy effectors, when a trim
    /// exists.
    pub stability: Option<Stabilizability>,
    /// Why the aircraft cannot be recovered: no trim, or a trim no effector can hold.
    pub reason: Option<NotRecoverable>,
    /// The text of `reason`.
    pub message: Option<String>,
}

/// The unknowns of one problem and how they map to states and inputs.
struct Problem<'a> {
    ac: &'a Aircraft,
    speed: f64,
    sin_gamma: f64,
    /// Full vector template: `(x, u)` with held inputs filled in.
    x0: [f64; N_STATES],
    u0: [f64; N_INPUTS],
    /// For each unknown: 0..4 attitude, 4.. input index + 4.
    which: Vec<usize>,
    /// Per unknown: the factor from the scaled unknown to its physical unit.
    unit: Vec<f64>,
    lb: Vec<f64>,
    ub: Vec<f64>,
    zref: Vec<f64>,
    weight: Vec<f64>,
}

impl Problem<'_> {
    fn n(&self) -> usize {
        self.which.len()
    }

    fn assemble(&self, z: &[f64]) -> ([f64; N_STATES], [f64; N_INPUTS]) {
        let mut x = self.x0;
        let mut u = self.u0;
        for (k, &w) in self.which.iter().enumerate() {
            let v = z[k] * self.unit[k];
            match w {
                0 => x[state::ALPHA] = v,
                1 => x[state::BETA] = v,
                2 => x[state::PHI] = v,
                3 => x[state::THETA] = v,
                i => u[i - N_ATT] = v,
            }
        }
        (x, u)
    }

    fn residual(&self, z: &[f64]) -> [f64; N_EQ] {
        let (x, u) = self.assemble(z);
        let mut xdot = [0.0; N_STATES];
        self.ac.derivative_unlimited(&x, &u, &mut xdot);
        [
            xdot[state::V],
            xdot[state::ALPHA],
            xdot[state::BETA],
            xdot[state::P],
            xdot[state::Q],
            xdot[state::R],
            FLIGHT_PATH_WEIGHT * (xdot[state::H] / self.speed - self.sin_gamma),
        ]
    }

    /// Central-difference Jacobian, `jac[i][k] = ∂F_i/∂z_k`.
    fn jacobian(&self, z: &[f64]) -> Vec<[f64; N_EQ]> {
        let n = self.n();
        let mut cols = vec![[0.0; N_EQ]; n];
        let mut zp = z.to_vec();
        for k in 0..n {
            let h = 1e-6 * z[k].abs().max(1e-2);
            zp[k] = z[k] + h;
            let rp = self.residual(&zp);
            zp[k] = z[k] - h;
            let rm = self.residual(&zp);
            zp[k] = z[k];
            for i in 0..N_EQ {
                cols[k][i] = (rp[i] - rm[i]) / (2.0 * h);
            }
        }
        cols
    }

    fn objective(&self, z: &[f64]) -> f64 {
        z.iter()
            .zip(&self.zref)
            .zip(&self.weight)
            .map(|((a, b), w)| w * (a - b) * (a - b))
            .sum()
    }
}

fn max_abs(r: &[f64]) -> f64 {
    r.iter().fold(0.0, |a, v| a.max(v.abs()))
}

/// Solves the dense symmetric positive definite system `H x = b` (n <= 12) by Gaussian
/// elimination with partial pivoting; `None` when singular.
fn solve_dense(h: &[Vec<f64>], b: &[f64]) -> Option<Vec<f64>> {
    let n = b.len();
    let mut a: Vec<Vec<f64>> = h.to_vec();
    let mut r = b.to_vec();
    for c in 0..n {
        let piv = (c..n).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        if a[piv][c].is_nan() || a[piv][c].abs() <= 1e-300 {
            return None;
        }
        a.swap(c, piv);
        r.swap(c, piv);
        for row in c + 1..n {
            let f = a[row][c] / a[c][c];
            if f != 0.0 {
                for k in c..n {
                    a[row][k] -= f * a[c][k];
                }
                r[row] -= f * r[c];
            }
        }
    }
    let mut x = vec![0.0; n];
    for c in (0..n).rev() {
        let mut s = r[c];
        for k in c + 1..n {
            s -= a[c][k] * x[k];
        }
        x[c] = s / a[c][c];
    }
    if x.iter().all(|v| v.is_finite()) {
        Some(x)
    } else {
        None
    }
}

/// `min ½ d'Hd + c'd` over `lo <= d <= hi` (H symmetric positive definite, `lo <= 0 <= hi`),
/// by a primal active-set method started at `d = 0`.
pub(crate) fn box_qp(h: &[Vec<f64>], c: &[f64], lo: &[f64], hi: &[f64]) -> Vec<f64> {
    let n = c.len();
    let mut d = vec![0.0; n];
    // 0: free, -1: at lo, +1: at hi.
    let mut active = vec![0i8; n];
    for k in 0..n {
        if lo[k] >= 0.0 && hi[k] <= 0.0 {
            active[k] = -1;
            d[k] = lo[k].max(hi[k].min(0.0));
        }
    }
    for _ in 0..(10 * n + 20) {
        let free: Vec<usize> = (0..n).filter(|&k| active[k] == 0).collect();
        // Newton point on the free variables with the active ones fixed.
        let mut target = d.clone();
        if !free.is_empty() {
            let hff: Vec<Vec<f64>> = free
                .iter()
                .map(|&i| free.iter().map(|&j| h[i][j]).collect())
                .collect();
            let rhs: Vec<f64> = free
                .iter()
                .map(|&i| {
                    let mut s = -c[i];
                    for j in 0..n {
                        if active[j] != 0 {
                            s -= h[i][j] * d[j];
                        }
                    }
                    s
                })
                .collect();
            let Some(sol) = solve_dense(&hff, &rhs) else {
                return d;
            };
            for (a, &i) in free.iter().enumerate() {
                target[i] = sol[a];
            }
        }
        // Step toward it, stopping at the first bound it crosses.
        let mut t = 1.0;
        let mut block = None;
        for &i in &free {
            let step = target[i] - d[i];
            if step > 0.0 && target[i] > hi[i] {
                let ti = (hi[i] - d[i]) / step;
                if ti < t {
                    t = ti;
                    block = Some((i, 1i8));
                }
            } else if step < 0.0 && target[i] < lo[i] {
                let ti = (lo[i] - d[i]) / step;
                if ti < t {
                    t = ti;
                    block = Some((i, -1i8));
                }
            }
        }
        for &i in &free {
            d[i] += t * (target[i] - d[i]);
        }
        if let Some((i, side)) = block {
            active[i] = side;
            d[i] = if side > 0 { hi[i] } else { lo[i] };
            continue;
        }
        // At the subproblem's minimum: release the bound whose multiplier has the wrong sign.
        let mut worst = None;
        let mut worst_value = 0.0;
        for k in 0..n {
            if active[k] == 0 || lo[k] == hi[k] {
                continue;
            }
            let g: f64 = c[k] + (0..n).map(|j| h[k][j] * d[j]).sum::<f64>();
            // At the lower bound the gradient must be >= 0, at the upper <= 0.
            let wrong = if active[k] < 0 { -g } else { g };
            if wrong > worst_value {
                worst_value = wrong;
                worst = Some(k);
            }
        }
        match worst {
            Some(k) => active[k] = 0,
            None => return d,
        }
    }
    d
}

/// `H = J'J` (scaled by `rho`) plus `diag(mu)`, and `J' v`.
fn normal_matrix(jac: &[[f64; N_EQ]], rho: f64, diag: &[f64]) -> Vec<Vec<f64>> {
    let n = jac.len();
    let mut h = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..=i {
            let s: f64 = (0..N_EQ).map(|e| jac[i][e] * jac[j][e]).sum::<f64>() * rho;
            h[i][j] = s;
            h[j][i] = s;
        }
        h[i][i] += diag[i];
    }
    h
}

fn jt(jac: &[[f64; N_EQ]], v: &[f64; N_EQ]) -> Vec<f64> {
    jac.iter()
        .map(|col| (0..N_EQ).map(|e| col[e] * v[e]).sum())
        .collect()
}

/// Bounded Levenberg-Marquardt on `½||F||²` from `z`. Returns the point and its iterations.
fn least_squares(p: &Problem, mut z: Vec<f64>, iterations: &mut usize) -> Vec<f64> {
    let n = p.n();
    let mut r = p.residual(&z);
    let mut cost = 0.5 * r.iter().map(|v| v * v).sum::<f64>();
    let mut mu = 1e-8;
    for _ in 0..200 {
        if max_abs(&r) < 1e-13 {
            break;
        }
        *iterations += 1;
        let jac = p.jacobian(&z);
        let g = jt(&jac, &r);
        let base = normal_matrix(&jac, 1.0, &vec![0.0; n]);
        let lo: Vec<f64> = (0..n).map(|k| p.lb[k] - z[k]).collect();
        let hi: Vec<f64> = (0..n).map(|k| p.ub[k] - z[k]).collect();
        let mut improved = false;
        for _ in 0..30 {
            let mut h = base.clone();
            for k in 0..n {
                h[k][k] += mu * (base[k][k] + 1e-12);
            }
            let d = box_qp(&h, &g, &lo, &hi);
            let zn: Vec<f64> = (0..n)
                .map(|k| (z[k] + d[k]).clamp(p.lb[k], p.ub[k]))
                .collect();
            let rn = p.residual(&zn);
            let cn = 0.5 * rn.iter().map(|v| v * v).sum::<f64>();
            if cn.is_finite() && cn < cost {
                let small = max_abs(&d) < 1e-15;
                z = zn;
                r = rn;
                cost = cn;
                mu = (mu * 0.1).max(1e-12);
                improved = !small;
                break;
            }
            mu *= 10.0;
        }
        if !improved {
            break;
        }
    }
    z
}

/// Augmented-Lagrangian SQP from a feasible `z` toward the least-change trim.
fn optimize(p: &Problem, mut z: Vec<f64>, iterations: &mut usize) -> Vec<f64> {
    let n = p.n();
    let rho = 1e6;
    let mut lambda = [0.0; N_EQ];
    let merit = |z: &[f64], lambda: &[f64; N_EQ]| {
        let r = p.residual(z);
        p.objective(z)
            + (0..N_EQ)
                .map(|e| lambda[e] * r[e] + 0.5 * rho * r[e] * r[e])
                .sum::<f64>()
    };
    for _outer in 0..20 {
        for _ in 0..50 {
            *iterations += 1;
            let r = p.residual(&z);
            let jac = p.jacobian(&z);
            let mut v = [0.0; N_EQ];
            for e in 0..N_EQ {
                v[e] = lambda[e] + rho * r[e];
            }
            let mut c = jt(&jac, &v);
            for k in 0..n {
                c[k] += 2.0 * p.weight[k] * (z[k] - p.zref[k]);
            }
            let diag: Vec<f64> = p.weight.iter().map(|w| 2.0 * w).collect();
            let h = normal_matrix(&jac, rho, &diag);
            let lo: Vec<f64> = (0..n).map(|k| p.lb[k] - z[k]).collect();
            let hi: Vec<f64> = (0..n).map(|k| p.ub[k] - z[k]).collect();
            let d = box_qp(&h, &c, &lo, &hi);
            if max_abs(&d) < 1e-12 {
                break;
            }
            let m0 = merit(&z, &lambda);
            let mut t = 1.0;
            let mut moved = false;
            while t > 1e-6 {
                let zn: Vec<f64> = (0..n)
                    .map(|k| (z[k] + t * d[k]).clamp(p.lb[k], p.ub[k]))
                    .collect();
                if merit(&zn, &lambda) <= m0 {
                    z = zn;
                    moved = true;
                    break;
                }
                t *= 0.5;
            }
            if !moved {
                break;
            }
        }
        let r = p.residual(&z);
        if max_abs(&r) < 1e-12 {
            break;
        }
        for e in 0..N_EQ {
            lambda[e] += rho * r[e];
        }
    }
    z
}

/// Newton on the unknowns off their bounds (least weighted-norm steps), to the residual of
/// today's trim.
fn polish(p: &Problem, mut z: Vec<f64>, iterations: &mut usize) -> Vec<f64> {
    let n = p.n();
    for _ in 0..20 {
        let r = p.residual(&z);
        if max_abs(&r) < 1e-13 {
            break;
        }
        *iterations += 1;
        let jac = p.jacobian(&z);
        let free: Vec<usize> = (0..n)
            .filter(|&k| z[k] > p.lb[k] + 1e-12 && z[k] < p.ub[k] - 1e-12)
            .collect();
        if free.is_empty() {
            break;
        }
        // d_F = W⁻¹ J_F' (J_F W⁻¹ J_F' + εI)⁻¹ (-r)
        let winv: Vec<f64> = free.iter().map(|&k| 1.0 / p.weight[k].max(1e-6)).collect();
        let mut m = vec![vec![0.0; N_EQ]; N_EQ];
        for a in 0..N_EQ {
            for b in 0..N_EQ {
                m[a][b] = free
                    .iter()
                    .enumerate()
                    .map(|(f, &k)| jac[k][a] * winv[f] * jac[k][b])
                    .sum();
            }
        }
        let trace: f64 = (0..N_EQ).map(|a| m[a][a]).sum();
        for a in 0..N_EQ {
            m[a][a] += 1e-13 * trace.max(1e-300);
        }
        let rhs: Vec<f64> = r.iter().map(|v| -v).collect();
        let Some(y) = solve_dense(&m, &rhs) else {
            break;
        };
        let zn: Vec<f64> = {
            let mut zn = z.clone();
            for (f, &k) in free.iter().enumerate() {
                let dk: f64 = winv[f] * (0..N_EQ).map(|a| jac[k][a] * y[a]).sum::<f64>();
                zn[k] = (z[k] + dk).clamp(p.lb[k], p.ub[k]);
            }
            zn
        };
        if max_abs(&p.residual(&zn)) < max_abs(&r) {
            z = zn;
        } else {
            break;
        }
    }
    z
}

/// The held effectors as text, e.g. `with the rudder held at 25.00 deg, `.
fn held_text(ac: &Aircraft, effectors: &[EffectorCondition; N_INPUTS]) -> String {
    let parts: Vec<String> = effectors
        .iter()
        .enumerate()
        .filter_map(|(i, e)| match e {
            EffectorCondition::Held { value } if i < input::ENGINE1 => Some(format!(
                "the {} held at {:.2} deg",
                input::NAMES[i],
                value.to_degrees()
            )),
            EffectorCondition::Held { value } => Some(format!(
                "{} held at {:.0} N",
                input::NAMES[i],
                value * ac.engines.thrust_unit
            )),
            _ => None,
        })
        .collect();
    if parts.is_empty() {
        String::new()
    } else {
        format!("with {}, ", parts.join(", "))
    }
}

/// Builds the problem; `widen` multiplies every bound's distance from the reference.
fn problem<'a>(
    ac: &'a Aircraft,
    req: &RecoveryRequest,
    xref: &[f64; N_STATES],
    uref: &[f64; N_INPUTS],
    widen: bool,
) -> Problem<'a> {
    let mut x0 = [0.0; N_STATES];
    x0[state::V] = req.speed;
    x0[state::H] = req.altitude;
    let mut u0 = *uref;
    let mut which = Vec::with_capacity(N_MAX);
    let mut unit = Vec::with_capacity(N_MAX);
    let mut lb = Vec::with_capacity(N_MAX);
    let mut ub = Vec::with_capacity(N_MAX);
    let mut zref = Vec::with_capacity(N_MAX);
    let mut weight = Vec::with_capacity(N_MAX);
    let att_ref = [
        xref[state::ALPHA],
        xref[state::BETA],
        xref[state::PHI],
        xref[state::THETA],
    ];
    for k in 0..N_ATT {
        let (lo, hi) = ATTITUDE_LIMITS_DEG[k];
        let (lo, hi) = if widen { (-80.0, 80.0) } else { (lo, hi) };
        which.push(k);
        unit.push(1.0);
        lb.push(lo.to_radians());
        ub.push(hi.to_radians());
        zref.push(att_ref[k]);
        let s = ATTITUDE_SCALE_DEG[k].to_radians();
        weight.push(if s.is_finite() { 1.0 / (s * s) } else { 1e-6 });
    }
    let tmax_units = ac.engines.max_thrust(req.altitude) / ac.engines.thrust_unit;
    for i in 0..N_INPUTS {
        match req.effectors[i] {
            EffectorCondition::Held { value } => u0[i] = value,
            EffectorCondition::Free { min, max } => {
                let (scale, half) = if i < input::ENGINE1 {
                    let (a, b) = (ac.actuators[i].min, ac.actuators[i].max);
                    (1.0, 0.5 * (b - a))
                } else {
                    (tmax_units, 1.0)
                };
                let (mut lo, mut hi) = (min / scale, max / scale);
                if widen {
                    let w = if i < input::ENGINE1 {
                        60f64.to_radians()
                    } else {
                        3.0
                    };
                    lo = -w;
                    hi = w;
                }
                which.push(N_ATT + i);
                unit.push(scale);
                lb.push(lo);
                ub.push(hi);
                zref.push(uref[i] / scale);
                weight.push(1.0 / (half * half));
            }
        }
    }
    Problem {
        ac,
        speed: req.speed,
        sin_gamma: req.gamma.sin(),
        x0,
        u0,
        which,
        unit,
        lb,
        ub,
        zref,
        weight,
    }
}

/// The name of unknown `w` of a problem.
fn unknown_name(w: usize) -> &'static str {
    if w < N_ATT {
        ATTITUDE_NAMES[w]
    } else {
        input::NAMES[w - N_ATT]
    }
}

/// Solves one problem from its reference point (clamped into the box): `(z, residual)`.
fn solve(p: &Problem, iterations: &mut usize) -> (Vec<f64>, f64) {
    let z0: Vec<f64> = (0..p.n())
        .map(|k| p.zref[k].clamp(p.lb[k], p.ub[k]))
        .collect();
    let r0 = p.residual(&z0);
    let at_reference = z0 == p.zref;
    if at_reference && max_abs(&r0) < 1e-11 {
        // The reference is itself a trim within the limits (no fault): it is the answer.
        return (z0, max_abs(&r0));
    }
    let z = least_squares(p, z0, iterations);
    let rf = max_abs(&p.residual(&z));
    if rf.is_nan() || rf >= 1e-9 {
        return (z, rf);
    }
    let z = optimize(p, z, iterations);
    let z = polish(p, z, iterations);
    let r = max_abs(&p.residual(&z));
    (z, r)
}

/// The trim of the failed aircraft `ac` for `req`, or why none exists, with the authority
/// left. Errors only for a condition outside the model's range.
pub fn recovery_trim(ac: &Aircraft, req: &RecoveryRequest) -> Result<Recovery, RecoverError> {
    let range = |what, value: f64, min: f64, max: f64| {
        if value.is_finite() && (min..=max).contains(&value) {
            Ok(())
        } else {
            Err(RecoverError::OutOfRange {
                what,
                value,
                min,
                max,
            })
        }
    };
    range("speed", req.speed, 50.0, 320.0)?;
    range("altitude", req.altitude, 0.0, ALTITUDE_RANGE.1)?;
    range("gamma_deg", req.gamma.to_degrees(), -30.0, 30.0)?;
    for (i, e) in req.effectors.iter().enumerate() {
        let what = input::NAMES[i];
        match *e {
            EffectorCondition::Held { value } => range(what, value, -1e12, 1e12)?,
            EffectorCondition::Free { min, max } => {
                range(what, min, -1e12, 1e12)?;
                range(what, max, min, 1e12)?;
            }
        }
    }
    let (xref, uref) = reference(ac, req.speed, req.altitude, req.gamma);
    let p = problem(ac, req, &xref, &uref, false);
    let mut iterations = 0;
    let (z, res) = solve(&p, &mut iterations);
    let flight_path = p.residual(&z)[N_EQ - 1].abs() / FLIGHT_PATH_WEIGHT;
    if res < 1e-9 {
        let (x, u) = p.assemble(&z);
        let mut xdot = [0.0; N_STATES];
        ac.derivative_unlimited(&x, &u, &mut xdot);
        let residual = [
            state::V,
            state::ALPHA,
            state::BETA,
            state::P,
            state::Q,
            state::R,
        ]
        .iter()
        .fold(0.0f64, |a, &s| a.max(xdot[s].abs()));
        let on_limit = (0..p.n())
            .filter(|&k| {
                let tol = 1e-9 * (p.ub[k] - p.lb[k]).abs().max(1e-12);
                z[k] <= p.lb[k] + tol || z[k] >= p.ub[k] - tol
            })
            .map(|k| unknown_name(p.which[k]))
            .collect();
        let authority = authority(&p, &z);
        let stability = trim_stability(&p, &x, &u)?;
        // A trim whose unstable mode no healthy effector reaches cannot be held.
        let unreached = stability.unstable_modes.iter().find(|m| !m.reached);
        let reason = unreached.map(|m| NotRecoverable::Unstabilizable {
            held: held_text(ac, &req.effectors),
            re: m.re,
            im: m.im,
            pbh_margin: m.pbh_margin,
        });
        return Ok(Recovery {
            recoverable: reason.is_none(),
            message: reason.as_ref().map(|r| r.to_string()),
            reason,
            stability: Some(stability),
            trim: Some(RecoveredTrim {
                x,
                u,
                residual,
                flight_path_residual: flight_path,
                objective: p.objective(&z),
                iterations,
                on_limit,
            }),
            authority: Some(authority),
        });
    }
    // No trim within the limits: widen them to say which one is in the way.
    let held = held_text(ac, &req.effectors);
    let wide = problem(ac, req, &xref, &uref, true);
    let (zw, rw) = solve(&wide, &mut iterations);
    let reason = if rw < 1e-9 {
        // The unknown farthest outside its (narrow) range, relative to that range.
        let mut worst: Option<(usize, f64)> = None;
        for k in 0..wide.n() {
            let (lo, hi) = (p.lb[k], p.ub[k]);
            let excess = if zw[k] > hi {
                zw[k] - hi
            } else if zw[k] < lo {
                lo - zw[k]
            } else {
                0.0
            } / (hi - lo).abs().max(1e-12);
            if excess > worst.map_or(0.0, |w| w.1) {
                worst = Some((k, excess));
            }
        }
        match worst {
            Some((k, _)) => {
                let w = wide.which[k];
                let (lo, hi) = (p.lb[k], p.ub[k]);
                let limit = if zw[k] > hi { hi } else { lo };
                let (to, unit) = if w >= N_ATT + input::ENGINE1 {
                    (wide.unit[k] * ac.engines.thrust_unit, "N")
                } else {
                    (wide.unit[k].to_degrees(), "deg")
                };
                NotRecoverable::Limit {
                    held,
                    unknown: unknown_name(w),
                    needed: zw[k] * to,
                    limit: limit * to,
                    unit,
                }
            }
            None => NotRecoverable::Unbalanced {
                held,
                equation: worst_equation(&p.residual(&z)).0,
                residual: res,
            },
        }
    } else {
        let (equation, residual) = worst_equation(&wide.residual(&zw));
        NotRecoverable::Unbalanced {
            held,
            equation,
            residual,
        }
    };
    Ok(Recovery {
        recoverable: false,
        trim: None,
        authority: None,
        stability: None,
        message: Some(reason.to_string()),
        reason: Some(reason),
    })
}

/// The PBH test of the trim `(x, u)`: `A` on the eight rigid-body states, `B` the columns of
/// the unknowns that are effectors, each scaled by half its range (what it can still do).
fn trim_stability(
    p: &Problem,
    x: &[f64; N_STATES],
    u: &[f64; N_INPUTS],
) -> Result<Stabilizability, RecoverError> {
    let f = |x: &[f64], u: &[f64], out: &mut [f64]| p.ac.derivative_unlimited(x, u, out);
    let mut x_typical = [1.0; N_STATES];
    x_typical[state::V] = 100.0;
    x_typical[state::H] = 1000.0;
    let mut u_typical = [1.0; N_INPUTS];
    for t in &mut u_typical[input::ENGINE1..] {
        *t = p.ac.engines.max_thrust(x[state::H]) / p.ac.engines.thrust_unit;
    }
    let j = jacobian(f, x, u, &x_typical, &u_typical, StepControl::default());
    let free: Vec<(usize, f64)> = (0..p.n())
        .filter(|&k| p.which[k] >= N_ATT)
        .map(|k| (p.which[k] - N_ATT, 0.5 * (p.ub[k] - p.lb[k]) * p.unit[k]))
        .collect();
    let rows = RIGID_BODY_STATES;
    let a = Mat::<f64>::from_fn(rows.len(), rows.len(), |i, k| j.a[(rows[i], rows[k])]);
    let b = Mat::<f64>::from_fn(rows.len(), free.len(), |i, k| {
        j.b[(rows[i], free[k].0)] * free[k].1
    });
    stabilizability(a.as_ref(), b.as_ref()).map_err(RecoverError::Stability)
}

/// The states of the PBH test: every state but the heading and the altitude.
const RIGID_BODY_STATES: [usize; 8] = [
    state::P,
    state::Q,
    state::R,
    state::V,
    state::ALPHA,
    state::BETA,
    state::PHI,
    state::THETA,
];

fn worst_equation(r: &[f64; N_EQ]) -> (&'static str, f64) {
    let mut best = (EQUATIONS[0], r[0]);
    for e in 1..N_EQ {
        if r[e].abs() > best.1.abs() {
            best = (EQUATIONS[e], r[e]);
        }
    }
    best
}

/// The moment increments `(L, M, N)` (N m) per unit of each free input at the trim, as the
/// columns of a 3 x m matrix, with each input's remaining travel `[lo, hi]` (scaled units).
fn moment_effectiveness(p: &Problem, z: &[f64]) -> (Vec<[f64; 3]>, Vec<(f64, f64)>) {
    let [ixx, iyy, izz, ixz] = p.ac.inertia;
    let moments = |z: &[f64]| {
        let (x, u) = p.assemble(z);
        let mut xdot = [0.0; N_STATES];
        p.ac.derivative_unlimited(&x, &u, &mut xdot);
        // At p = q = r = 0 Euler's equations are I ω̇ = (L, M, N).
        let (pd, qd, rd) = (xdot[state::P], xdot[state::Q], xdot[state::R]);
        [ixx * pd - ixz * rd, iyy * qd, izz * rd - ixz * pd]
    };
    let mut cols = Vec::new();
    let mut boxes = Vec::new();
    let mut zp = z.to_vec();
    for k in 0..p.n() {
        if p.which[k] < N_ATT {
            continue;
        }
        let h = 1e-6 * z[k].abs().max(1e-2);
        zp[k] = z[k] + h;
        let mp = moments(&zp);
        zp[k] = z[k] - h;
        let mm = moments(&zp);
        zp[k] = z[k];
        cols.push([0, 1, 2].map(|a| (mp[a] - mm[a]) / (2.0 * h)));
        boxes.push((p.lb[k] - z[k], p.ub[k] - z[k]));
    }
    (cols, boxes)
}

/// Extent of the zonotope `{Σ g_k s_k : lo_k <= s_k <= hi_k}` (which contains the origin)
/// along `+e` and `-e` for each unit axis `e`: `(plus, minus)`.
///
/// The zonotope is the intersection of the half-spaces `n'y <= h(n)` over its facet normals
/// (the cross products of pairs of generators, and for a flat set the normals within its
/// plane); the ray `t e` leaves it at `min h(n) / n'e` over the normals with `n'e > 0`.
/// Normals that are not facets give valid but looser half-spaces, so extra candidates never
/// change the answer.
pub fn zonotope_axis_extent(gens: &[[f64; 3]], boxes: &[(f64, f64)]) -> ([f64; 3], [f64; 3]) {
    let cross = |a: &[f64; 3], b: &[f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let dot = |a: &[f64; 3], b: &[f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let norm = |a: &[f64; 3]| dot(a, a).sqrt();
    let scale = gens.iter().map(norm).fold(0.0, f64::max).max(1e-300);
    let mut normals: Vec<[f64; 3]> = Vec::new();
    let axes = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let mut push = |n: [f64; 3]| {
        let l = norm(&n);
        // The generators are normalized below, so a cross product this small is degenerate.
        if l > 1e-12 && l.is_finite() {
            normals.push([n[0] / l, n[1] / l, n[2] / l]);
        }
    };
    let g: Vec<[f64; 3]> = gens.iter().map(|v| v.map(|c| c / scale)).collect();
    for i in 0..g.len() {
        for j in i + 1..g.len() {
            let n = cross(&g[i], &g[j]);
            push(n);
            for k in 0..g.len() {
                push(cross(&n, &g[k]));
            }
        }
        for a in &axes {
            push(cross(a, &g[i]));
            push(cross(&cross(a, &g[i]), &g[i]));
        }
    }
    for a in &axes {
        push(*a);
    }
    // Support function of the zonotope in direction n.
    let support = |n: &[f64; 3]| -> f64 {
        gens.iter()
            .zip(boxes)
            .map(|(gk, &(lo, hi))| {
                let s = dot(n, gk);
                (s * lo).max(s * hi)
            })
            .sum::<f64>()
    };
    let mut plus = [f64::INFINITY; 3];
    let mut minus = [f64::INFINITY; 3];
    for n in &normals {
        for sign in [1.0, -1.0] {
            let n = [sign * n[0], sign * n[1], sign * n[2]];
            let h = support(&n).max(0.0);
            for a in 0..3 {
                if n[a] > 1e-12 {
                    plus[a] = plus[a].min(h / n[a]);
                } else if n[a] < -1e-12 {
                    minus[a] = minus[a].min(h / -n[a]);
                }
            }
        }
    }
    // With no generator at all the set is the origin.
    for a in 0..3 {
        if !plus[a].is_finite() {
            plus[a] = 0.0;
        }
        if !minus[a].is_finite() {
            minus[a] = 0.0;
        }
    }
    (plus, minus)
}

fn authority(p: &Problem, z: &[f64]) -> Authority {
    let (cols, boxes) = moment_effectiveness(p, z);
    let (plus, minus) = zonotope_axis_extent(&cols, &boxes);
    let [ixx, iyy, izz, ixz] = p.ac.inertia;
    // Angular acceleration of a pure moment along each axis: I⁻¹ e_a, its a-th component.
    let gamma = ixx * izz - ixz * ixz;
    let per_axis = [izz / gamma, 1.0 / iyy, ixx / gamma];
    Authority {
        axes: ["roll", "pitch", "yaw"],
        plus,
        minus,
        min_margin: plus
            .iter()
            .chain(minus.iter())
            .fold(f64::INFINITY, |a, &b| a.min(b)),
        plus_rad_s2: [0, 1, 2].map(|a| plus[a] * per_axis[a]),
        minus_rad_s2: [0, 1, 2].map(|a| minus[a] * per_axis[a]),
    }
}

/// The recoverability of `ac` at `speed`, `altitude`, `gamma` with `faults` (`(input, kind)`
/// pairs), the onset inputs being the healthy trim's (or the reference guess where the
/// healthy aircraft has no trim).
pub fn recoverability(
    ac: &Aircraft,
    speed: f64,
    altitude: f64,
    gamma: f64,
    faults: &[(usize, ActuatorFaultKind)],
) -> Result<Recovery, RecoverError> {
    let (_, uref) = reference(ac, speed, altitude, gamma);
    let effectors = effector_conditions(ac, altitude, &uref, faults)?;
    recovery_trim(
        ac,
        &RecoveryRequest {
            speed,
            altitude,
            gamma,
            effectors,
        },
    )
}
