//! # b747-dynamics
//!
//! The nonlinear Boeing 747 of the thesis's Chapter 5: a rigid-body six-degree-of-freedom
//! aircraft whose linearization at the envelope centre reproduces the thesis's Appendix B model
//! (A0, B0), with trim, numerical linearization, actuators with the Table A.1 limits, engines,
//! and fixed-step simulation with in-flight actuator faults.
//!
//! ## Brief overview
//! - [`Aircraft`]: the 747 with the thesis's 10 states `[p, q, r, V_TAS, alpha, beta, phi,
//!   theta, psi, h]` and 8 inputs `[elevator, aileron, rudder, stabilizer, engine1..4]`; data from
//!   the crate's `data/b747.toml`, compiled in (`configs/aircraft/b747.toml` is the repository's
//!   identical user-facing copy) (published 747 values, calibrated to Appendix B where the thesis
//!   implies other values, both kept). ISA atmosphere ([`atmosphere`]), forces scaled by dynamic
//!   pressure, Mach and alpha dependence, drag polar, inertial coupling, thrust moments.
//! - [`ActuatedB747`]: the same aircraft with rate-limited first-order actuators (never past
//!   Table A.1) and lagging engines as extra states (18 in all; the first 10 are the thesis's).
//! - [`DeviationPlant`]: any plant in deviation coordinates about a trim, so the linear
//!   closed loops of the thesis fly the nonlinear aircraft unchanged.
//! - [`trim()`] / [`TrimRequest`] / [`TrimPoint`]: straight flight at V, h, gamma by Newton's
//!   method, with [`TrimError`] when no trim exists. [`linearize()`]: central differences with
//!   Richardson extrapolation ([`linearize::jacobian`]). [`modes()`]: the five rigid-body modes.
//! - [`simulate()`]: RK4 at a fixed step, ftc-core's [`FaultSchedule`](ftc_core::FaultSchedule)
//!   applied at the plant input. [`calibration`]: how the coefficients were fitted.
//!   [`envelope`]: linearizations over a grid of the Section 2.3 envelope and the
//!   norm-bounded model identified from them (Section 2.3.1, through `lft-uncertainty`).
//! - [`recover`]: recoverability: the trim of a failed or damaged aircraft as a bounded
//!   problem (attitude and every healthy effector within its limits, the failed ones held,
//!   least change from the healthy trim), why there is none when there is none, and the
//!   moment authority left at it. [`stabilizable`]: whether the effectors left reach every
//!   unstable mode of that trim (the PBH test; a trim no effector can hold is not
//!   recoverable).
//! - [`damage`]: airframe damage (coefficients by name, mass, inertia, centre of gravity)
//!   applied to the aircraft, the RECOVER presets (`vertical_tail_loss`, `el_al_1862`) and a
//!   scenario's damage table; [`ActuatedB747::with_damage`] flies it from an onset.
//! - [`model_spec`]: a scenario's `[model]`: the Appendix B model, a model file, or this
//!   aircraft trimmed and linearized (and the trimmed aircraft a simulation flies).
//!
//! ## Examples
//! - `cargo run -p b747-dynamics --example trim_and_fly`: trim for level flight at 237.5 m/s
//!   and 8000 m, fly 10 s with the trim inputs held and with an aileron pulse (run by
//!   `cargo test` with 4 s).
//!
//! ```
//! use b747_dynamics::{trim, linearize, modes, Aircraft, TrimRequest};
//! let ac = Aircraft::b747();
//! let point = trim(&ac, &TrimRequest::new(&ac, 237.5, 8000.0, 0.0)).unwrap();
//! assert!(point.residual < 1e-8);
//! let lin = linearize(&ac, &point);
//! let m = modes(lin.a.as_ref()).unwrap();
//! assert_eq!(m[0].name, "short period");
//! // Appendix B: short period -0.599 ± 1.094j.
//! assert!((m[0].natural_frequency - 1.247).abs() < 0.1);
//! ```

#![warn(missing_docs)]
// Index loops mirror the matrix formulas (Gaussian elimination, RK4 stages).
#![allow(clippy::needless_range_loop)]

pub mod aircraft;
pub mod atmosphere;
pub mod calibration;
pub mod damage;
pub mod data;
pub mod envelope;
pub mod linearize;
pub mod model_spec;
pub mod modes;
pub mod recover;
pub mod recover_study;
pub mod report;
pub mod simulate;
pub mod stabilizable;
pub mod trim;

pub use aircraft::{
    input, state, ActuatedB747, ActuatorSpec, AeroCoefficients, Aircraft, Constrained,
    DeviationPlant, Engines, ForceSwitches, ReferenceCondition, N_ACTUATED_STATES, N_INPUTS,
    N_STATES,
};
pub use data::{AircraftFile, DataError};
pub use modes::{modes, Mode, ModeError};
pub use simulate::{simulate, Rk4, SimError, SimOptions, Trajectory};
pub use trim::{
    linearize, trim, trim_and_linearize, Linearization, TrimError, TrimPoint, TrimRequest,
};
