//! # fdi-observer
//!
//! Fault detection and isolation and active fault-tolerant control, thesis Chapters 3 and 4:
//! the residual generator of Theorem 1, threshold logic (3.8), the switching supervisor of
//! Section 4.2 with the delays of Section 5.4, and the faulty closed loop they run in.
//!
//! ## Brief overview
//! - [`ResidualGenerator`]: the Luenberger observer with `L = (A + αI) C⁺` and the residual
//!   `r = α B_S⁺ C⁺ e` for a chosen set `S` of actuators ([`ResidualDesign`]); it refuses a
//!   `C` without full column rank and a badly conditioned `B_S`, and reports the condition
//!   numbers ([`ResidualReport`]).
//! - [`FaultDetector`]: per actuator, a multi-level [`ThresholdLogic`] with hysteresis and an
//!   [`IntensityEstimator`] of `ε` in `f_a = -ε u`; it emits [`Detection`]s and
//!   [`IsolationVerdict`]s.
//! - [`ControllerBank`] of [`BankedGain`]s (any gain `K` with what it was designed for:
//!   [`design`] fills it from `riccati`, an LMI gain plugs in through [`BankedGain::new`]),
//!   and the [`Supervisor`] that selects from it with detection delay, switching delay `S_d`,
//!   minimum dwell time and injected improper switches ([`SupervisorConfig`]).
//! - [`SensorModel`]: `y = Cx + noise + sensor faults` (Section 3.1.1); [`FaultSequence`]:
//!   actuator faults at the plant input (`ftc_core::FaultSchedule`, several in sequence per
//!   actuator).
//! - [`SurfaceMonitor`]: effector position sensors (each surface's deflection, each engine's
//!   thrust) and one residual per effector against its actuator model
//!   ([`SurfaceSensorDesign`], [`EffectorDynamics`]): each offset fault isolated to its own
//!   effector ([`ClosedLoop::with_surface_sensors`]).
//! - [`ClosedLoop`]: plant ([`Stepper`]: exact zero-order hold [`ZohStepper`] for linear
//!   models, fixed-step [`Rk4Stepper`] for any `ftc_core::Plant`) + faults + sensors +
//!   observer + supervisor + controller, with an optional outer-loop integrator for tracking
//!   ([`Tracking`], Figure 4.1). Each sample goes to a [`Recorder`]: [`TimeSeries`] keeps
//!   everything, `()` nothing; [`ClosedLoop::run`] returns the [`SimulationOutcome`]
//!   (detections, switches, largest state excursion). [`ClosedLoop::with_oracle`] flies an
//!   [`OracleFdi`] instead of the observer (detection and isolation declared at given
//!   times, Section 5.4's reading of the FDI); `montecarlo`'s campaign trials fly this loop.
//! - [`simulation`]: the simulation study of a scenario file: its sections as written
//!   ([`simulation::SimulationSpec`], serde), checked against a model with errors that carry
//!   the key path ([`simulation::check_simulation`]), the bank designed and every run flown
//!   on the linear model or a [`ftc_core::Plant`], and the report by signal name
//!   ([`simulation::SimulationReport`]); `tests/simulation.rs` flies one from JSON.
//!
//! ## Examples
//! - `cargo run -p fdi-observer --example rudder_fault`: Theorem 1 residuals on the linear
//!   B747 (Appendix B) in closed loop, no alarm without a fault, a 60 % rudder loss detected
//!   in 0.4 s and estimated at ε = 0.59 (run by `cargo test` with a shorter flight).
//!
//! ```
//! use faer::mat;
//! use fdi_observer::*;
//! use ftc_core::{ActuatorFaultKind, ScheduledFault};
//! // Two integrators driven by two actuators, full state measured.
//! let a = mat![[0.0, 0.0], [0.0, 0.0]];
//! let b = mat![[1.0, 0.0], [0.0, 1.0]];
//! let c = mat![[1.0, 0.0], [0.0, 1.0]];
//! let k = mat![[-1.0, 0.0], [0.0, -1.0]];
//! let bank = ControllerBank::new(vec![BankedGain::new("nominal", k.as_ref(), vec![], "hand")], 2, 2).unwrap();
//! let dt = 0.01;
//! let design = ResidualDesign { alpha: 10.0, channels: vec![0, 1], inverse: InputInverse::default() };
//! let residual = ResidualGenerator::new(a.as_ref(), b.as_ref(), c.as_ref(), &design).unwrap();
//! let thresholds = vec![ThresholdLevels { levels: vec![0.05], release_ratio: 0.5, persistence: 0.0 }; 2];
//! let detector = FaultDetector::new(&[0, 1], thresholds, DetectorSettings::default(), 10.0, dt).unwrap();
//! let faults = FaultSequence::new(vec![ScheduledFault {
//!     input: 1, start_time: 1.0, kind: ActuatorFaultKind::LossOfEffectiveness { eps: 0.5 } }], 2).unwrap();
//! let mut cl = ClosedLoop::new(
//!     Box::new(ZohStepper::new(a.as_ref(), b.as_ref(), dt).unwrap()),
//!     SensorModel::new(c.as_ref(), vec![], vec![]).unwrap(),
//!     residual, detector, bank, SupervisorConfig::default(), faults,
//!     LoopSettings { dt, duration: 3.0, x0: vec![0.0, 2.0], ..LoopSettings::default() },
//! ).unwrap();
//! use rand::SeedableRng;
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0); // the caller owns the noise stream
//! let out = cl.run(&mut rng, &mut ()).unwrap();
//! // The fault on input 1 is found near t = 1 s (u_1 = -x_1 ~ -0.7 there); input 0 is clean.
//! assert_eq!(out.verdicts.len(), 1);
//! assert_eq!(out.verdicts[0].input, 1);
//! assert!(out.verdicts[0].detect_time < 1.2);
//! assert!((out.verdicts[0].eps.unwrap() - 0.5).abs() < 0.02);
//! ```

#![warn(missing_docs)]

pub mod active;
pub mod design;
pub mod detection;
pub mod faults;
pub mod isolation;
pub mod linalg;
pub mod oracle;
pub mod residual;
pub mod sensors;
pub mod sim;
pub mod simulation;
pub mod supervisor;
pub mod surface;

pub use active::{ActiveDiagnosis, ActiveDiagnosisConfig, ExcitationShape, Probe, ProbeTrigger};
pub use detection::{
    quantile, AdaptiveThreshold, Detection, DetectorEvents, DetectorSettings, FaultDetector,
    IntensityEstimator, IsolationVerdict, ThresholdLevels, ThresholdLogic,
};
pub use faults::FaultSequence;
pub use isolation::{
    FrozenTest, IsolationReport, ResidualFigures, SensorIsolationDesign, SensorIsolator,
    SensorVerdict, StructureRule,
};
pub use oracle::{Declaration, OracleFdi};
pub use residual::{InputInverse, ResidualDesign, ResidualGenerator, ResidualReport};
pub use sensors::{SensorFault, SensorFaultKind, SensorModel};
pub use sim::{
    ClosedLoop, ControlLaw, DetectionReport, LoopEvent, LoopSettings, OperatingPoint, Recorder,
    Reference, Rk4Stepper, Sample, SimulationOutcome, Stepper, StopReason, TimeSeries, Tracking,
    ZohStepper,
};
pub use supervisor::{
    BankedGain, ControllerBank, DesignedFor, GroupTarget, ImproperSwitch, Selection, Supervisor,
    SupervisorConfig, SwitchEvent,
};
pub use surface::{EffectorDynamics, SurfaceMonitor, SurfaceSensorDesign};

use thiserror::Error;

/// Everything that can go wrong, with the numbers that explain it.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum FdiError {
    /// A matrix argument has the wrong dimensions.
    #[error("matrix `{what}` is {rows}x{cols} but must be {expected_rows}x{expected_cols}")]
    Shape {
        /// Which matrix (`"A"`, `"B"`, `"C"`, ...).
        what: &'static str,
        /// Rows of the matrix given.
        rows: usize,
        /// Columns of the matrix given.
        cols: usize,
        /// Rows it must have.
        expected_rows: usize,
        /// Columns it must have.
        expected_cols: usize,
    },
    /// A matrix argument holds a NaN or an infinity.
    #[error("matrix `{what}` has a non-finite entry at row {row}, column {col}")]
    NonFinite {
        /// Which matrix.
        what: &'static str,
        /// Row of the first non-finite entry found (1-based).
        row: usize,
        /// Its column (1-based).
        col: usize,
    },
    /// `C` (`p x n`) does not have full column rank, so `C⁺C = I` fails and Theorem 1's
    /// observer (3.6) does not exist.
    #[error("C is {rows}x{cols} with rank {rank} (σ_min = {sigma_min:e}, σ_max = {sigma_max:e}); Theorem 1 needs full column rank {cols} (Assumption 3.1: every state measured)")]
    CNotFullColumnRank {
        /// Outputs `p`.
        rows: usize,
        /// States `n`, the rank Theorem 1 needs.
        cols: usize,
        /// Numerical rank: singular values above `1e-12 max(p, n) σ_max`.
        rank: usize,
        /// The `n`-th singular value of `C` (0 when `p < n`).
        sigma_min: f64,
        /// The largest singular value of `C`.
        sigma_max: f64,
    },
    /// The selected columns `B_S` of `B` are too close to rank-deficient for the exact left
    /// inverse `B_S⁺` of the residual (3.7) ([`InputInverse::Exact`]).
    #[error("the input columns {channels:?} of B have condition number {condition:e} (singular values {singular_values:?}), above the limit {limit:e}; monitor fewer or better separated actuators, or use a truncated pseudo-inverse")]
    InputsIllConditioned {
        /// The selected input indices `S` (0-based).
        channels: Vec<usize>,
        /// `σ_max / σ_min` of `B_S` (infinite when a singular value is zero).
        condition: f64,
        /// The `max_condition` it exceeded.
        limit: f64,
        /// Singular values of `B_S`, largest first.
        singular_values: Vec<f64>,
    },
    /// A [`ControlLaw`](sim::ControlLaw) could not give a command.
    #[error("the control law at t = {time} s: {reason}")]
    ControlLaw {
        /// The sample time, s.
        time: f64,
        /// What the law reported.
        reason: String,
    },
    /// A scalar setting outside its range.
    #[error("{name} = {value}: {reason}")]
    InvalidParameter {
        /// The setting (`"alpha"`, `"window"`, `"thresholds[1]"`, ...).
        name: String,
        /// The value given.
        value: f64,
        /// The range it must lie in.
        reason: String,
    },
    /// [`ResidualDesign::channels`] is empty.
    #[error("no residual channels selected; name at least one actuator")]
    NoChannels,
    /// An input index beyond the plant's inputs.
    #[error("input {input} does not exist, the plant has {inputs} inputs (0-based index)")]
    NoSuchInput {
        /// The index given (0-based).
        input: usize,
        /// The plant's number of inputs `m`.
        inputs: usize,
    },
    /// The same input appears twice in [`ResidualDesign::channels`].
    #[error("input {input} is selected twice as a residual channel")]
    DuplicateChannel {
        /// The repeated input index (0-based).
        input: usize,
    },
    /// [`FaultDetector::new`] needs one [`ThresholdLevels`] per residual channel.
    #[error("{channels} residual channels but {thresholds} threshold sets; give one per channel")]
    ThresholdCount {
        /// Residual channels (monitored inputs).
        channels: usize,
        /// Threshold sets given.
        thresholds: usize,
    },
    /// An SVD or eigenvalue computation of `faer` failed.
    #[error("{what} failed (non-finite entries?)")]
    NumericalFailure {
        /// The computation, e.g. `"the SVD of C"`.
        what: &'static str,
    },
    /// An actuator fault of a [`FaultSequence`] is invalid or collides with another.
    #[error("fault {index}: {message}")]
    Fault {
        /// Position of the fault in the list given (0-based).
        index: usize,
        /// What is wrong with it.
        message: String,
    },
    /// The [`ControllerBank`] or a bank index of the [`SupervisorConfig`] is invalid (empty
    /// bank, wrong gain shape, two nominal gains, a target beyond the bank, ...); the text
    /// names the gain and the numbers.
    #[error("{0}")]
    Bank(String),
    /// A gain of the bank could not be designed ([`design`]).
    #[error("design of `{name}` failed: {source}")]
    Design {
        /// The gain's name in the bank.
        name: String,
        /// Why the design failed.
        #[source]
        source: Box<DesignFailure>,
    },
    /// Parts of the closed loop disagree on a dimension (bank states, `x0` entries, ...).
    #[error("{what}: {found} but the loop needs {expected}")]
    Dimension {
        /// What was counted.
        what: &'static str,
        /// The count found.
        found: usize,
        /// The count the loop needs.
        expected: usize,
    },
}

/// Why a gain of the bank could not be designed.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum DesignFailure {
    /// The Riccati solver refused (no stabilizing solution, uncontrollable mode, ...).
    #[error(transparent)]
    Riccati(#[from] riccati::RiccatiError),
    /// Theorem 2/3's sweep over the fault box did not verify the gain.
    #[error("the fault sweep did not verify the design (max real part {max_real_part:e}, Lemma 2 eigenvalue {max_lemma2_eigenvalue:e})")]
    NotVerified {
        /// Largest real part of the closed-loop eigenvalues over the swept fault box
        /// (negative when stable).
        max_real_part: f64,
        /// Largest eigenvalue of Lemma 2's matrix (4.13) `X(A + B̂K) + (A + B̂K)'X + Q + K'RK`
        /// over the sweep (the theorem needs it `<= 0`).
        max_lemma2_eigenvalue: f64,
    },
    /// The fault the gain is designed for is not a loss in `[0, 1]`.
    #[error(transparent)]
    Fault(#[from] ftc_core::FaultError),
}
