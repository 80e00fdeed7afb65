//! The faulty closed loop of thesis Figure 4.1, sampled at a fixed `dt`.
//!
//! At each sample `t_k = k dt`:
//! 1. sensors measure `y_k` ([`SensorModel`], noise and sensor faults);
//! 2. the observer advances over the last step and gives the residual `r_k`
//!    ([`ResidualGenerator`]); the detector turns it into detections and isolation verdicts
//!    ([`FaultDetector`]); verdicts go to the [`Supervisor`], which may switch gains;
//! 3. the active gain acts on the measured state `C⁺ y_k` (minus the tracking command);
//! 4. the actuator faults turn the commanded `u_k` into the delivered one ([`FaultSequence`]);
//! 5. the [`Recorder`] sees the sample; the plant ([`Stepper`]) advances with `u_k` held.
//!
//! States, inputs and measurements are deviations from an [`OperatingPoint`] (zero for the
//! linear model); a nonlinear plant receives `x_trim + x` and `u_trim + u`.
//!
//! The FDI of step 2 is either the observer ([`ClosedLoop::new`]: sensors, residual
//! generator, detector) or an [`OracleFdi`] ([`ClosedLoop::with_oracle`]: detection and
//! isolation declared at given times, the gains acting on the true state), the Monte Carlo
//! reading of thesis Section 5.4. The gains and the observer act on the leading states of the
//! plant, the ones the design model has: a plant may carry more after them (actuator and
//! engine lags of `b747_dynamics::ActuatedB747`).

use crate::active::{ActiveDiagnosis, Probe};
use crate::detection::{Detection, DetectorEvents, FaultDetector, IsolationVerdict};
use crate::faults::FaultSequence;
use crate::isolation::{SensorIsolator, SensorVerdict};
use crate::linalg::{zoh, Dense};
use crate::oracle::OracleFdi;
use crate::residual::ResidualGenerator;
use crate::sensors::SensorModel;
use crate::supervisor::{ControllerBank, Supervisor, SupervisorConfig, SwitchEvent};
use crate::surface::SurfaceMonitor;
use crate::FdiError;
use faer::MatRef;
use ftc_core::injection::ActuatorFaultKind;
use ftc_core::Plant;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Advances a plant by one sample with the input held.
pub trait Stepper: Send {
    /// `n`, the length of the plant's state (may exceed the design model's: actuator and
    /// engine lags come after the leading states).
    fn state_dim(&self) -> usize;
    /// `m`, the number of plant inputs (actuators).
    fn input_dim(&self) -> usize;
    /// Sample time this stepper was built for (s).
    fn dt(&self) -> f64;
    /// `x(t + dt)` from `x(t)` with `u` held over the step (absolute coordinates).
    fn step(&mut self, t: f64, x: &mut [f64], u: &[f64]);
    /// `xdot = f(t, x, u)` (absolute coordinates): what the stability indicator of thesis
    /// Section 5.2 (state derivatives, Table 5.1) looks at.
    fn derivative(&self, t: f64, x: &[f64], u: &[f64], xdot: &mut [f64]);
    /// [`Stepper::step`] when `xdot = f(t, x, u)` is known already (the loop evaluates it
    /// for the recorder at every sample): a stepper whose first stage is that derivative
    /// starts from it instead of evaluating the plant again.
    fn step_from(&mut self, t: f64, x: &mut [f64], u: &[f64], _xdot: &[f64]) {
        self.step(t, x, u);
    }
}

/// Exact zero-order-hold stepping of `xdot = Ax + Bu`: `x+ = Ad x + Bd u`, with
/// `[Ad Bd] ` from the Padé scaling-and-squaring exponential of `[[A, B], [0, 0]] dt`.
#[derive(Debug, Clone)]
pub struct ZohStepper {
    a: Dense,
    b: Dense,
    ad: Dense,
    bd: Dense,
    dt: f64,
    next: Vec<f64>,
}

impl ZohStepper {
    /// `A` (n x n), `B` (n x m) and the sample time `dt` (s, > 0); refuses a non-square `A`,
    /// a `B` with other than `n` rows, non-finite entries (1-based row and column in the
    /// error) and an exponential that fails.
    pub fn new(a: MatRef<'_, f64>, b: MatRef<'_, f64>, dt: f64) -> Result<Self, FdiError> {
        let n = a.nrows();
        if a.ncols() != n {
            return Err(FdiError::Shape {
                what: "A",
                rows: n,
                cols: a.ncols(),
                expected_rows: n,
                expected_cols: n,
            });
        }
        for (what, m) in [("A", a), ("B", b)] {
            for j in 0..m.ncols() {
                for i in 0..m.nrows() {
                    if !m[(i, j)].is_finite() {
                        return Err(FdiError::NonFinite {
                            what,
                            row: i + 1,
                            col: j + 1,
                        });
                    }
                }
            }
        }
        if b.nrows() != n {
            return Err(FdiError::Shape {
                what: "B",
                rows: b.nrows(),
                cols: b.ncols(),
                expected_rows: n,
                expected_cols: b.ncols(),
            });
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(FdiError::InvalidParameter {
                name: "dt".into(),
                value: dt,
                reason: "must be > 0 s".into(),
            });
        }
        let (a, b) = (Dense::from_faer(a), Dense::from_faer(b));
        let (ad, bd) = zoh(&a, &b, dt).ok_or(FdiError::NumericalFailure {
            what: "exp([[A, B], [0, 0]] dt)",
        })?;
        Ok(Self {
            a,
            b,
            ad,
            bd,
            dt,
            next: vec![0.0; n],
        })
    }

    /// [`ZohStepper::new`] on the model's `A` and `B`.
    pub fn from_model(model: &ftc_core::LinearModel, dt: f64) -> Result<Self, FdiError> {
        Self::new(model.a.as_ref(), model.b.as_ref(), dt)
    }

    /// `(Ad, Bd)`: `Ad = e^{A dt}` (n x n) and `Bd = ∫₀^dt e^{A s} ds B` (n x m).
    pub fn matrices(&self) -> (&Dense, &Dense) {
        (&self.ad, &self.bd)
    }
}

impl Stepper for ZohStepper {
    fn state_dim(&self) -> usize {
        self.ad.rows
    }
    fn input_dim(&self) -> usize {
        self.bd.cols
    }
    fn dt(&self) -> f64 {
        self.dt
    }
    fn step(&mut self, _t: f64, x: &mut [f64], u: &[f64]) {
        self.ad.mul_vec(x, &mut self.next);
        self.bd.mul_vec_add(u, &mut self.next);
        x.copy_from_slice(&self.next);
    }
    fn derivative(&self, _t: f64, x: &[f64], u: &[f64], xdot: &mut [f64]) {
        self.a.mul_vec(x, xdot);
        self.b.mul_vec_add(u, xdot);
    }
}

/// Classical fourth-order Runge-Kutta on any [`Plant`], `substeps` per sample.
pub struct Rk4Stepper<'a> {
    plant: &'a dyn Plant,
    dt: f64,
    substeps: usize,
    k: [Vec<f64>; 4],
    tmp: Vec<f64>,
}

impl<'a> Rk4Stepper<'a> {
    /// Steps `plant` over `dt` (s, > 0) in `substeps` (>= 1) equal RK4 steps of `dt /
    /// substeps`.
    pub fn new(plant: &'a dyn Plant, dt: f64, substeps: usize) -> Result<Self, FdiError> {
        if !(dt.is_finite() && dt > 0.0) || substeps == 0 {
            return Err(FdiError::InvalidParameter {
                name: "dt/substeps".into(),
                value: dt,
                reason: "dt must be > 0 s and substeps >= 1".into(),
            });
        }
        let n = plant.state_dim();
        Ok(Self {
            plant,
            dt,
            substeps,
            k: [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            tmp: vec![0.0; n],
        })
    }
}

impl Stepper for Rk4Stepper<'_> {
    fn state_dim(&self) -> usize {
        self.plant.state_dim()
    }
    fn input_dim(&self) -> usize {
        self.plant.input_dim()
    }
    fn dt(&self) -> f64 {
        self.dt
    }
    fn step(&mut self, t: f64, x: &mut [f64], u: &[f64]) {
        self.integrate(t, x, u, None);
    }
    fn step_from(&mut self, t: f64, x: &mut [f64], u: &[f64], xdot: &[f64]) {
        self.integrate(t, x, u, Some(xdot));
    }
    fn derivative(&self, t: f64, x: &[f64], u: &[f64], xdot: &mut [f64]) {
        self.plant.derivative(t, x, u, xdot);
    }
}

impl Rk4Stepper<'_> {
    /// The RK4 substeps of one sample; `xdot`, when given, is `f(t, x, u)`: the first
    /// stage of the first substep (the plant's derivative is a function of its arguments,
    /// so this is the same step bit for bit, with one evaluation of the plant fewer).
    fn integrate(&mut self, t: f64, x: &mut [f64], u: &[f64], xdot: Option<&[f64]>) {
        let h = self.dt / self.substeps as f64;
        let n = x.len();
        for s in 0..self.substeps {
            let ts = t + s as f64 * h;
            let [k1, k2, k3, k4] = &mut self.k;
            match xdot {
                Some(d) if s == 0 && d.len() == n => k1[..n].copy_from_slice(d),
                _ => self.plant.derivative(ts, x, u, k1),
            }
            for i in 0..n {
                self.tmp[i] = x[i] + 0.5 * h * k1[i];
            }
            self.plant.derivative(ts + 0.5 * h, &self.tmp, u, k2);
            for i in 0..n {
                self.tmp[i] = x[i] + 0.5 * h * k2[i];
            }
            self.plant.derivative(ts + 0.5 * h, &self.tmp, u, k3);
            for i in 0..n {
                self.tmp[i] = x[i] + h * k3[i];
            }
            self.plant.derivative(ts + h, &self.tmp, u, k4);
            for i in 0..n {
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
    }
}

/// A reference signal for the tracked state (its unit).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Reference {
    /// `value` at all times.
    Constant {
        /// The commanded value, in the tracked state's unit.
        value: f64,
    },
    /// 0 before `time`, `value` after.
    Step {
        /// When the step happens, s (`value` from `t >= time` on).
        time: f64,
        /// The level after the step, in the tracked state's unit.
        value: f64,
    },
    /// `±amplitude`, starting positive at `start`, changing sign every `period / 2`.
    Square {
        /// Half the peak-to-peak swing, in the tracked state's unit.
        amplitude: f64,
        /// Full period, s (0 or less: the reference stays 0).
        period: f64,
        /// Start time, s; 0 before it.
        start: f64,
    },
    /// `amplitude sin(2π (t - start) / period)` from `start`.
    Sine {
        /// Peak value, in the tracked state's unit.
        amplitude: f64,
        /// Period, s (0 or less: the reference stays 0).
        period: f64,
        /// Start time, s; 0 before it.
        start: f64,
    },
}

impl Reference {
    /// The reference at time `t` (s).
    pub fn value(&self, t: f64) -> f64 {
        match *self {
            Reference::Constant { value } => value,
            Reference::Step { time, value } => {
                if t >= time {
                    value
                } else {
                    0.0
                }
            }
            Reference::Square {
                amplitude,
                period,
                start,
            } => {
                if t < start || period <= 0.0 {
                    0.0
                } else if ((t - start) / period).fract() < 0.5 {
                    amplitude
                } else {
                    -amplitude
                }
            }
            Reference::Sine {
                amplitude,
                period,
                start,
            } => {
                if t < start || period <= 0.0 {
                    0.0
                } else {
                    amplitude * (std::f64::consts::TAU * (t - start) / period).sin()
                }
            }
        }
    }
}

/// Figure 4.1's outer loop: state `state` follows `reference`; the inner gain acts on
/// `x - x_cmd` with `x_cmd = e_state (ref + k_i ∫ (ref - x_state) dt)`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tracking {
    /// The tracked state (0-based index into the gains' states).
    pub state: usize,
    /// What it follows.
    pub reference: Reference,
    /// `k_i` of the outer-loop integrator (1/s); 0 = no integrator.
    pub integral_gain: f64,
}

/// Trim state and input of a nonlinear plant (the loop works in deviations from it).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OperatingPoint {
    /// Trim state `x_trim`, one entry per plant state (absolute units of the plant).
    pub x: Vec<f64>,
    /// Trim input `u_trim`, one entry per plant input.
    pub u: Vec<f64>,
}

/// How a [`ClosedLoop`] flies: sample time, duration, initial state, divergence limit, the
/// outer tracking loop, trim and the actuator limits.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoopSettings {
    /// Sample time (s); the stepper must have been built for it.
    pub dt: f64,
    /// Simulated time (s).
    pub duration: f64,
    /// Initial state (deviation from the operating point).
    pub x0: Vec<f64>,
    /// Stop when any `|x_i|` exceeds this (or becomes NaN): the loop diverged.
    pub divergence_limit: f64,
    /// The outer loop of Figure 4.1 (`None`: regulate to the operating point).
    pub tracking: Option<Tracking>,
    /// Trim of a nonlinear plant (`None`: the plant is flown in deviation coordinates, as
    /// the linear model is).
    pub operating_point: Option<OperatingPoint>,
    /// Travel limits `(min, max)` per input (deviation units), `None` for unlimited (thesis
    /// Table A.1 for the surfaces). The command is clipped before it leaves the flight
    /// computer, so the observer sees the clipped command and saturation is not a fault.
    pub input_limits: Vec<Option<(f64, f64)>>,
    /// Trim deflection of each input of a plant flown in deviation coordinates (empty: the
    /// faults act on the deviation `u`). When given, the actuator faults act on the absolute
    /// deflection `actuator_trim + u`: a loss of effectiveness scales the trim deflection
    /// too, as it does on the aircraft.
    pub actuator_trim: Vec<f64>,
}

impl Default for LoopSettings {
    fn default() -> Self {
        Self {
            dt: 0.01,
            duration: 10.0,
            x0: Vec::new(),
            divergence_limit: 1e6,
            tracking: None,
            operating_point: None,
            input_limits: Vec::new(),
            actuator_trim: Vec::new(),
        }
    }
}

/// One sample of the loop, as a [`Recorder`] sees it (deviation coordinates).
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    /// Sample time `t_k = k dt`, s.
    pub t: f64,
    /// Plant state, all `n` entries (deviation from the operating point).
    pub x: &'a [f64],
    /// `xdot = f(t, x_trim + x, u_trim + u_applied)`: the state derivative at this sample.
    pub xdot: &'a [f64],
    /// Measurements `y_k` (empty for an oracle loop without sensors).
    pub y: &'a [f64],
    /// The gain's command after the travel limits, one per input.
    pub u_commanded: &'a [f64],
    /// What the actuators deliver after the actuator faults, held over the next step.
    pub u_applied: &'a [f64],
    /// Raw residual `r = α B_S⁺ C⁺ e`, one per monitored channel.
    pub residual: &'a [f64],
    /// Filtered residual `r̄` the thresholds look at.
    pub residual_filtered: &'a [f64],
    /// `ε̂` per channel (NaN when the input was too small to tell).
    pub eps_estimate: &'a [f64],
    /// Bank index of the gain in the loop.
    pub controller: usize,
    /// The tracking reference at `t` (`None` without tracking).
    pub reference: Option<f64>,
    /// When the actuator faults stop changing the delivered inputs by themselves, s
    /// ([`FaultSequence::settled_at`]).
    pub faults_settle_at: f64,
}

/// Something that happened at a sample.
#[derive(Debug, Clone, Copy)]
pub enum LoopEvent<'a> {
    /// A threshold crossing or an escalation of the detector.
    Detection(&'a Detection),
    /// An isolation verdict, passed on to the supervisor.
    Verdict(&'a IsolationVerdict),
    /// The supervisor put another gain in the loop.
    Switch(&'a SwitchEvent),
}

/// The seam where a run's data goes: a figure keeps every sample, a Monte Carlo trial keeps
/// what it judges (and may stop the run early through [`Recorder::keep_going`]).
pub trait Recorder {
    /// Called once per sample, after the control and the faults and before the plant steps.
    fn sample(&mut self, sample: &Sample<'_>);
    /// Called for each detection, verdict and switch, before the sample they happen at is
    /// passed to [`Recorder::sample`]; ignored by default.
    fn event(&mut self, _event: &LoopEvent<'_>) {}
    /// Checked after each sample; `false` ends the run (`StopReason::RecorderStopped`).
    fn keep_going(&self) -> bool {
        true
    }
    /// Whether [`Sample::eps_estimate`] is read. Each estimate is a least-squares sum over
    /// the detector's whole window, the dearest part of a sample, so a recorder that never
    /// reads it (a Monte Carlo judge) says `false` and sees NaN there.
    fn wants_estimates(&self) -> bool {
        true
    }
}

/// Keeps nothing.
impl Recorder for () {
    fn sample(&mut self, _sample: &Sample<'_>) {}
}

/// A control law with a state of its own (integrators, an allocator's working set), flown
/// in place of the bank's gain `u = K x` ([`ClosedLoop::with_law`]). The supervisor still
/// runs (its switches are recorded) but the law decides the command; what it learns of the
/// faults comes through [`ControlLaw::isolated`] and nowhere else.
pub trait ControlLaw: Send {
    /// Back to the state before the first sample (called at the start of every run).
    fn reset(&mut self);
    /// The FDI isolated `input` at `t`: `fault` is the injected fault active on it then (what
    /// an oracle knows; `None` for a false alarm), `applied` what each actuator was driven to
    /// over the last step after the faults (deviation units). A law that ignores
    /// isolations (a passive one) does nothing here.
    fn isolated(
        &mut self,
        t: f64,
        input: usize,
        fault: Option<&ActuatorFaultKind>,
        applied: &[f64],
    );
    /// The command `u` (deviation, one per input) at `t` from `x`, the state the gains would
    /// act on (the leading states, deviation, after tracking), and `u_prev`, the command held
    /// over the last step. An `Err` ends the run with [`FdiError::ControlLaw`].
    fn command(&mut self, t: f64, x: &[f64], u_prev: &[f64], u: &mut [f64]) -> Result<(), String>;
}

/// Keeps every `every`-th sample of everything.
#[derive(Debug, Clone, Default, Serialize)]
pub struct TimeSeries {
    /// Decimation: samples `0, every, 2 every, ...` are kept (>= 1).
    pub every: usize,
    /// Time of each kept sample, s.
    pub t: Vec<f64>,
    /// [`Sample::x`] per kept sample (samples x states).
    pub x: Vec<Vec<f64>>,
    /// [`Sample::u_commanded`] per kept sample (samples x inputs).
    pub u_commanded: Vec<Vec<f64>>,
    /// [`Sample::u_applied`] per kept sample (samples x inputs).
    pub u_applied: Vec<Vec<f64>>,
    /// [`Sample::residual`] per kept sample (samples x channels).
    pub residual: Vec<Vec<f64>>,
    /// [`Sample::residual_filtered`] per kept sample (samples x channels).
    pub residual_filtered: Vec<Vec<f64>>,
    /// [`Sample::eps_estimate`] per kept sample (samples x channels).
    pub eps_estimate: Vec<Vec<f64>>,
    /// Bank index of the gain in the loop at each kept sample.
    pub controller: Vec<usize>,
    /// The tracking reference at each kept sample (NaN without tracking).
    pub reference: Vec<f64>,
    #[serde(skip)]
    count: usize,
}

impl TimeSeries {
    /// An empty series keeping every `every`-th sample (0 is taken as 1).
    pub fn every(every: usize) -> Self {
        Self {
            every: every.max(1),
            ..Self::default()
        }
    }
}

impl Recorder for TimeSeries {
    fn sample(&mut self, s: &Sample<'_>) {
        let keep = self.count.is_multiple_of(self.every.max(1));
        self.count += 1;
        if !keep {
            return;
        }
        self.t.push(s.t);
        self.x.push(s.x.to_vec());
        self.u_commanded.push(s.u_commanded.to_vec());
        self.u_applied.push(s.u_applied.to_vec());
        self.residual.push(s.residual.to_vec());
        self.residual_filtered.push(s.residual_filtered.to_vec());
        self.eps_estimate.push(s.eps_estimate.to_vec());
        self.controller.push(s.controller);
        self.reference.push(s.reference.unwrap_or(f64::NAN));
    }
}

/// Why the run ended.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
pub enum StopReason {
    /// The run reached `duration`.
    Completed,
    /// `|x_state|` exceeded the divergence limit (or became NaN) at `time`.
    Diverged {
        /// Time of the first sample over the limit, s.
        time: f64,
        /// The last state over the limit at that sample (0-based, deviation coordinates).
        state: usize,
    },
    /// [`Recorder::keep_going`] returned `false`.
    RecorderStopped {
        /// Time of the sample after which the recorder asked to stop, s.
        time: f64,
    },
}

/// A verdict paired with the fault that caused it (if any: `fault_time` is `None` for a
/// false alarm).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DetectionReport {
    /// The actuator declared faulty (input index, 0-based).
    pub input: usize,
    /// Start time of the latest injected fault on that actuator that had started by
    /// `detect_time`, s; `None` for a false alarm.
    pub fault_time: Option<f64>,
    /// When the detection the verdict answers was raised, s.
    pub detect_time: f64,
    /// When the verdict was issued, s.
    pub isolate_time: f64,
    /// The verdict's `ε̂` of `f_a = -ε u` (`None` when the input was too small to tell).
    pub estimated_eps: Option<f64>,
    /// True when the detection was an escalation of an earlier verdict (a worsening
    /// fault), not a threshold crossing.
    pub escalation: bool,
}

/// What a run produced besides what the recorder kept.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimulationOutcome {
    /// One per isolation verdict, in time order.
    pub detections: Vec<DetectionReport>,
    /// Threshold crossings and escalations, in time order.
    pub threshold_crossings: Vec<Detection>,
    /// The isolation verdicts, in time order.
    pub verdicts: Vec<IsolationVerdict>,
    /// The gain switches the supervisor made, in time order.
    pub switches: Vec<SwitchEvent>,
    /// `max_t |x_i(t)|` per state (deviation coordinates).
    pub max_abs_state: Vec<f64>,
    /// Plant state at the last sample, all `n` entries (deviation coordinates).
    pub final_state: Vec<f64>,
    /// Time of the last sample, s.
    pub final_time: f64,
    /// Bank index of the gain in the loop at the last sample.
    pub final_controller: usize,
    /// Why the run ended.
    pub stop: StopReason,
    /// How many samples the recorder saw.
    pub samples: usize,
    /// With sensor isolation ([`ClosedLoop::with_sensor_isolation`]): the sensor the bank
    /// excluded, when and why (at most one per run).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub sensor_verdicts: Vec<SensorVerdict>,
    /// With sensor isolation: actuator verdicts held back from the supervisor because a
    /// sensor residual was raised when they came, or, with
    /// [`ClosedLoop::with_actuator_hold`], because the bank named a sensor while they waited
    /// (a sensor fault moves Theorem 1's residuals too), or because a position sensor named an
    /// effector while they waited. A verdict still waiting when the run ends is in neither
    /// this list nor `verdicts`.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub held_verdicts: Vec<IsolationVerdict>,
    /// With effector position sensors ([`ClosedLoop::with_surface_sensors`]): the verdicts
    /// their residuals gave (also in `verdicts`), one effector each.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub position_verdicts: Vec<IsolationVerdict>,
    /// With active diagnosis ([`ClosedLoop::with_active_diagnosis`]): the probes flown.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub probes: Vec<Probe>,
}

/// A sensor the bank names is excluded from now on: the gains fly on its reconstruction, and
/// Theorem 1's observer and detector restart from it (what they had pending came from the
/// faulty reading).
fn exclude_sensor(
    v: SensorVerdict,
    iso: &SensorIsolator,
    y: &mut [f64],
    residual: &mut ResidualGenerator,
    r: &mut [f64],
    detector: &mut FaultDetector,
    out: &mut SimulationOutcome,
) {
    y[v.output] = iso.estimate(v.output).unwrap_or(y[v.output]);
    residual.reset();
    residual.start(y, r);
    detector.reset();
    out.sensor_verdicts.push(v);
}

/// Where the loop's detections and isolation verdicts come from. One per loop, so the size
/// of the observer variant does not matter.
#[allow(clippy::large_enum_variant)]
enum Fdi {
    /// Sensors, Theorem 1 residuals and the threshold logic.
    Observer {
        sensors: SensorModel,
        residual: ResidualGenerator,
        detector: FaultDetector,
    },
    /// Declared at given times; the gains see the true state, or the readings of full-state
    /// sensors when there are some ([`ClosedLoop::with_oracle_sensors`]).
    Oracle {
        oracle: OracleFdi,
        sensors: Option<SensorModel>,
    },
}

/// Plant, faults, FDI (sensors, observer, detector; or an oracle), supervisor and the bank,
/// wired together.
pub struct ClosedLoop<'a> {
    stepper: Box<dyn Stepper + 'a>,
    fdi: Fdi,
    bank: ControllerBank,
    supervisor: Supervisor,
    faults: FaultSequence,
    settings: LoopSettings,
    /// Flown instead of the bank's gain when set.
    law: Option<Box<dyn ControlLaw + 'a>>,
    /// The sensor-isolation bank beside Theorem 1's residuals, when set.
    isolator: Option<SensorIsolator>,
    /// The effector position sensors and their residuals, when set.
    surface: Option<SurfaceMonitor>,
    /// Probes of a surface added to its command after the control law, when set.
    active: Option<ActiveDiagnosis>,
    /// With sensor isolation: how long, s, an actuator verdict waits for the sensor bank
    /// before it reaches the supervisor (0: it goes at once).
    actuator_hold: f64,
}

impl<'a> ClosedLoop<'a> {
    /// Checks that every part agrees on the dimensions and the sample time.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        stepper: Box<dyn Stepper + 'a>,
        sensors: SensorModel,
        residual: ResidualGenerator,
        detector: FaultDetector,
        bank: ControllerBank,
        supervisor: SupervisorConfig,
        faults: FaultSequence,
        settings: LoopSettings,
    ) -> Result<Self, FdiError> {
        let nd = bank.dims().0;
        dim("observer states", residual.state_dim(), nd)?;
        dim("observer inputs", residual.input_dim(), bank.dims().1)?;
        dim(
            "sensor outputs",
            sensors.output_dim(),
            residual.output_dim(),
        )?;
        Self::build(
            stepper,
            Fdi::Observer {
                sensors,
                residual,
                detector,
            },
            bank,
            supervisor,
            faults,
            settings,
        )
    }

    /// The loop with an oracle FDI instead of the observer: the supervisor hears of each
    /// declared fault at its time, and the gains act on the true (leading) states.
    pub fn with_oracle(
        stepper: Box<dyn Stepper + 'a>,
        oracle: OracleFdi,
        bank: ControllerBank,
        supervisor: SupervisorConfig,
        faults: FaultSequence,
        settings: LoopSettings,
    ) -> Result<Self, FdiError> {
        if let Some(d) = oracle
            .declarations()
            .iter()
            .find(|d| d.input >= bank.dims().1)
        {
            return Err(FdiError::NoSuchInput {
                input: d.input,
                inputs: bank.dims().1,
            });
        }
        Self::build(
            stepper,
            Fdi::Oracle {
                oracle,
                sensors: None,
            },
            bank,
            supervisor,
            faults,
            settings,
        )
    }

    /// An oracle loop whose gains act on what `sensors` read (noise and sensor faults
    /// included) instead of the true state: the sensors must measure every state the gains
    /// use, in order (`C = I`), so that a frozen or biased reading is what the controller flies
    /// on while the oracle still declares the actuator faults on time.
    pub fn with_oracle_sensors(mut self, sensors: SensorModel) -> Result<Self, FdiError> {
        let nd = self.bank.dims().0;
        dim("sensor outputs", sensors.output_dim(), nd)?;
        match &mut self.fdi {
            Fdi::Oracle { sensors: s, .. } => *s = Some(sensors),
            Fdi::Observer { .. } => {
                return Err(FdiError::InvalidParameter {
                    name: "sensors".into(),
                    value: sensors.output_dim() as f64,
                    reason: "the observer loop has its sensors already (ClosedLoop::new)".into(),
                })
            }
        }
        Ok(self)
    }

    fn build(
        stepper: Box<dyn Stepper + 'a>,
        fdi: Fdi,
        bank: ControllerBank,
        supervisor: SupervisorConfig,
        faults: FaultSequence,
        settings: LoopSettings,
    ) -> Result<Self, FdiError> {
        let n = stepper.state_dim();
        let m = stepper.input_dim();
        // The gains act on the leading states; a plant may carry more after them.
        if bank.dims().0 > n {
            return Err(FdiError::Dimension {
                what: "bank states",
                found: bank.dims().0,
                expected: n,
            });
        }
        dim("bank inputs", bank.dims().1, m)?;
        if !settings.actuator_trim.is_empty() {
            dim("actuator_trim entries", settings.actuator_trim.len(), m)?;
        }
        dim("x0 entries", settings.x0.len(), n)?;
        if let Some(op) = &settings.operating_point {
            dim("operating point states", op.x.len(), n)?;
            dim("operating point inputs", op.u.len(), m)?;
        }
        if !settings.input_limits.is_empty() {
            dim("input_limits entries", settings.input_limits.len(), m)?;
            for (i, l) in settings.input_limits.iter().enumerate() {
                if let Some((lo, hi)) = *l {
                    if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                        return Err(FdiError::InvalidParameter {
                            name: format!("input_limits[{i}]"),
                            value: lo,
                            reason: format!("needs finite min <= max, got ({lo}, {hi})"),
                        });
                    }
                }
            }
        }
        if let Some(tr) = &settings.tracking {
            if tr.state >= bank.dims().0 {
                return Err(FdiError::InvalidParameter {
                    name: "tracking.state".into(),
                    value: tr.state as f64,
                    reason: format!("the gains act on {} states (0-based index)", bank.dims().0),
                });
            }
        }
        if (stepper.dt() - settings.dt).abs() > 1e-12 * settings.dt {
            return Err(FdiError::InvalidParameter {
                name: "dt".into(),
                value: settings.dt,
                reason: format!("the stepper was built for dt = {}", stepper.dt()),
            });
        }
        if !(settings.duration.is_finite() && settings.duration > 0.0) {
            return Err(FdiError::InvalidParameter {
                name: "duration".into(),
                value: settings.duration,
                reason: "must be > 0 s".into(),
            });
        }
        let supervisor = Supervisor::new(&bank, supervisor)?;
        Ok(Self {
            stepper,
            fdi,
            bank,
            supervisor,
            faults,
            settings,
            law: None,
            isolator: None,
            surface: None,
            active: None,
            actuator_hold: 0.0,
        })
    }

    /// Adds the sensor-isolation bank ([`crate::isolation`]) to an observer loop whose
    /// sensors measure every state (`C = I`): a sensor it names is replaced by its
    /// reconstruction for the gains and Theorem 1's observer, and actuator verdicts that come
    /// while its residuals are raised are held back from the supervisor.
    pub fn with_sensor_isolation(mut self, isolator: SensorIsolator) -> Result<Self, FdiError> {
        let Fdi::Observer { residual, .. } = &self.fdi else {
            return Err(FdiError::InvalidParameter {
                name: "sensor_isolation".into(),
                value: 0.0,
                reason: "needs the observer FDI, not an oracle".into(),
            });
        };
        if !residual.measures_states_directly() {
            return Err(FdiError::InvalidParameter {
                name: "sensor_isolation".into(),
                value: residual.output_dim() as f64,
                reason: format!(
                    "needs C = I (each of the {} states measured by its own output)",
                    residual.state_dim()
                ),
            });
        }
        if (isolator.dt() - self.settings.dt).abs() > 1e-12 * self.settings.dt {
            return Err(FdiError::InvalidParameter {
                name: "sensor_isolation.dt".into(),
                value: isolator.dt(),
                reason: format!("the loop samples every {} s", self.settings.dt),
            });
        }
        self.isolator = Some(isolator);
        Ok(self)
    }

    /// Adds effector position sensors ([`crate::surface`]) to an observer loop: a verdict of
    /// their residuals names one effector and goes to the supervisor; Theorem 1's verdicts
    /// that come while a position residual is raised (or has isolated) are held back
    /// (`SimulationOutcome::held_verdicts`), since the position sensors tell the effectors
    /// apart where Theorem 1 gives only a group. With the sensor-isolation bank, a position
    /// verdict also drops the actuator verdicts waiting in the hold and the bank names no
    /// sensor after it ([`SensorIsolator::stand_down`]). Each effector's position must be a
    /// plant state.
    pub fn with_surface_sensors(mut self, monitor: SurfaceMonitor) -> Result<Self, FdiError> {
        if !matches!(self.fdi, Fdi::Observer { .. }) {
            return Err(FdiError::InvalidParameter {
                name: "surface_sensors".into(),
                value: 0.0,
                reason: "needs the observer FDI, not an oracle".into(),
            });
        }
        let (n, m) = (self.stepper.state_dim(), self.stepper.input_dim());
        dim("surface sensor inputs", monitor.design().effectors.len(), m)?;
        if let Some((i, e)) = monitor
            .design()
            .effectors
            .iter()
            .enumerate()
            .find_map(|(i, e)| e.filter(|e| e.state >= n).map(|e| (i, e)))
        {
            return Err(FdiError::InvalidParameter {
                name: format!("surface_sensors.effectors[{i}].state"),
                value: e.state as f64,
                reason: format!("the plant has {n} states (0-based index)"),
            });
        }
        if (monitor.dt() - self.settings.dt).abs() > 1e-12 * self.settings.dt {
            return Err(FdiError::InvalidParameter {
                name: "surface_sensors.dt".into(),
                value: monitor.dt(),
                reason: format!("the loop samples every {} s", self.settings.dt),
            });
        }
        self.surface = Some(monitor);
        Ok(self)
    }

    /// The effector position sensors, when the loop has them.
    pub fn surface_sensors(&self) -> Option<&SurfaceMonitor> {
        self.surface.as_ref()
    }

    /// Adds active diagnosis ([`crate::active`]) to an observer loop: the probe's excitation
    /// is added to its surface's command after the control law (before the travel limits),
    /// and the observer and the detector are given the command with it. `None` removes it
    /// (the loop then flies as one built without it, bit for bit).
    pub fn with_active_diagnosis(
        mut self,
        active: Option<ActiveDiagnosis>,
    ) -> Result<Self, FdiError> {
        if let Some(a) = &active {
            let Fdi::Observer { detector, .. } = &self.fdi else {
                return Err(FdiError::InvalidParameter {
                    name: "active".into(),
                    value: 0.0,
                    reason: "needs the observer FDI, not an oracle".into(),
                });
            };
            let cfg = a.config();
            let channel_input = detector.channel_inputs().nth(cfg.channel);
            if channel_input != Some(cfg.input) {
                return Err(FdiError::InvalidParameter {
                    name: "active.channel".into(),
                    value: cfg.channel as f64,
                    reason: format!(
                        "channel {} monitors input {:?}, not the probed input {}",
                        cfg.channel, channel_input, cfg.input
                    ),
                });
            }
        }
        self.active = active;
        Ok(self)
    }

    /// With sensor isolation: every actuator verdict waits `hold` s (>= 0, finite) before
    /// the supervisor hears of it, and is dropped (kept in
    /// [`SimulationOutcome::held_verdicts`]) if the bank names a sensor meanwhile. A sensor
    /// fault moves Theorem 1's residuals, often before the kinematic residuals reach their
    /// threshold; the wait gives the bank that time, at the price of a later switch for an
    /// actuator fault. A verdict that goes on carries the time it reached the supervisor
    /// (`time`; `detect_time` is the crossing's). While one comes or waits, the bank's
    /// frozen-reading test is asked ([`SensorIsolator::name_frozen`]): a frozen reading it
    /// names drops them. Refused: a negative or non-finite `hold`,
    /// and a positive one without [`ClosedLoop::with_sensor_isolation`] before it.
    pub fn with_actuator_hold(mut self, hold: f64) -> Result<Self, FdiError> {
        if !(hold.is_finite() && hold >= 0.0) {
            return Err(FdiError::InvalidParameter {
                name: "sensor_isolation.hold".into(),
                value: hold,
                reason: "must be finite and >= 0 s".into(),
            });
        }
        if hold > 0.0 && self.isolator.is_none() {
            return Err(FdiError::InvalidParameter {
                name: "sensor_isolation.hold".into(),
                value: hold,
                reason: "waits for the sensor-isolation bank, which this loop does not have".into(),
            });
        }
        self.actuator_hold = hold;
        Ok(self)
    }

    /// The sensor-isolation bank, when the loop has one.
    pub fn sensor_isolator(&self) -> Option<&SensorIsolator> {
        self.isolator.as_ref()
    }

    /// Flies `law` instead of the bank's gains (the supervisor still runs and is recorded).
    pub fn with_law(mut self, law: Box<dyn ControlLaw + 'a>) -> Self {
        self.law = Some(law);
        self
    }

    /// The gains the supervisor selects from.
    pub fn bank(&self) -> &ControllerBank {
        &self.bank
    }

    /// Sample time, duration, initial state and the rest the loop flies with.
    pub fn settings(&self) -> &LoopSettings {
        &self.settings
    }

    /// Replaces the actuator faults (a Monte Carlo trial draws its own); the loop must have
    /// as many inputs as the sequence was built for.
    pub fn set_faults(&mut self, faults: FaultSequence) {
        self.faults = faults;
    }

    /// Replaces the delays, dwell time and improper switches (checked against the bank).
    pub fn set_supervisor(&mut self, config: SupervisorConfig) -> Result<(), FdiError> {
        self.supervisor = Supervisor::new(&self.bank, config)?;
        Ok(())
    }

    /// Replaces the initial state (deviation from the operating point).
    pub fn set_initial_state(&mut self, x0: Vec<f64>) -> Result<(), FdiError> {
        if x0.len() != self.stepper.state_dim() {
            return Err(FdiError::Dimension {
                what: "x0 entries",
                found: x0.len(),
                expected: self.stepper.state_dim(),
            });
        }
        self.settings.x0 = x0;
        Ok(())
    }

    /// The observer's residual generator (`None` with an oracle FDI).
    pub fn residual_generator(&self) -> Option<&ResidualGenerator> {
        match &self.fdi {
            Fdi::Observer { residual, .. } => Some(residual),
            Fdi::Oracle { .. } => None,
        }
    }

    /// The observer's detector (`None` with an oracle FDI); after a run it holds that run's
    /// peak residual ratios ([`FaultDetector::peak_ratios`]).
    pub fn detector(&self) -> Option<&FaultDetector> {
        match &self.fdi {
            Fdi::Observer { detector, .. } => Some(detector),
            Fdi::Oracle { .. } => None,
        }
    }

    /// Runs from `x0` for `duration`; every part is reset first, so a loop can run again.
    pub fn run<R: Rng + ?Sized, Rec: Recorder + ?Sized>(
        &mut self,
        rng: &mut R,
        recorder: &mut Rec,
    ) -> Result<SimulationOutcome, FdiError> {
        let (p, k) = match &mut self.fdi {
            Fdi::Observer {
                sensors,
                residual,
                detector,
            } => {
                residual.reset();
                detector.reset();
                sensors.reset();
                (sensors.output_dim(), residual.channels().len())
            }
            Fdi::Oracle { oracle, sensors } => {
                oracle.reset();
                match sensors {
                    Some(s) => {
                        s.reset();
                        (s.output_dim(), 0)
                    }
                    None => (0, 0),
                }
            }
        };
        self.supervisor.reset();
        self.faults.reset();
        if let Some(iso) = self.isolator.as_mut() {
            iso.reset();
        }
        if let Some(s) = self.surface.as_mut() {
            s.reset();
        }
        if let Some(law) = self.law.as_mut() {
            law.reset();
        }
        if let Some(a) = self.active.as_mut() {
            a.reset();
        }
        let n = self.stepper.state_dim();
        let nd = self.bank.dims().0;
        let m = self.stepper.input_dim();
        let dt = self.settings.dt;
        let steps = (self.settings.duration / dt).round() as usize;
        let (x_trim, u_trim) = match &self.settings.operating_point {
            Some(op) => (op.x.clone(), op.u.clone()),
            None => (vec![0.0; n], vec![0.0; m]),
        };
        let mut x_abs: Vec<f64> = self
            .settings
            .x0
            .iter()
            .zip(&x_trim)
            .map(|(a, b)| a + b)
            .collect();
        let mut x = self.settings.x0.clone();
        let mut y = vec![0.0; p];
        let mut x_meas = vec![0.0; nd];
        let mut x_err = vec![0.0; nd];
        let mut u_cmd = vec![0.0; m];
        let mut u_prev = vec![0.0; m];
        let mut u_app = vec![0.0; m];
        let mut u_abs = vec![0.0; m];
        let mut xdot = vec![0.0; n];
        let mut r = vec![0.0; k];
        let mut r_f = vec![0.0; k];
        let wants_estimates = recorder.wants_estimates();
        let mut eps = vec![if wants_estimates { 0.0 } else { f64::NAN }; k];
        let mut events = DetectorEvents::default();
        let mut integrator = 0.0;
        let mut out = SimulationOutcome {
            detections: vec![],
            threshold_crossings: vec![],
            verdicts: vec![],
            switches: vec![],
            max_abs_state: vec![0.0; n],
            final_state: vec![],
            final_time: 0.0,
            final_controller: self.bank.nominal(),
            stop: StopReason::Completed,
            samples: 0,
            sensor_verdicts: vec![],
            held_verdicts: vec![],
            position_verdicts: vec![],
            probes: vec![],
        };
        // The position residuals' events of a sample and the loss-of-effectiveness mask their
        // sensors read (empty without them).
        let mut position_events = DetectorEvents::default();
        let with_surface = self.surface.is_some();
        let mut effectiveness_only = vec![false; if with_surface { m } else { 0 }];
        // The measurement the loop used at the last sample (a reconstruction in place of an
        // excluded sensor), what the reconstructions integrate over the step.
        let mut y_used_prev = vec![0.0; p];
        // Actuator verdicts waiting for the sensor bank (`actuator_hold`), with when they go.
        let mut waiting: Vec<(IsolationVerdict, f64)> = Vec::new();
        let mut ready: Vec<IsolationVerdict> = Vec::new();
        for step in 0..=steps {
            let t = step as f64 * dt;
            // The bank named a frozen reading at this sample on an actuator verdict's asking.
            let mut frozen_named = false;
            // Deviation state and its bounds.
            for i in 0..n {
                x[i] = x_abs[i] - x_trim[i];
                let a = x[i].abs();
                if a.is_nan() || a > self.settings.divergence_limit {
                    out.stop = StopReason::Diverged { time: t, state: i };
                }
                if a > out.max_abs_state[i] || a.is_nan() {
                    out.max_abs_state[i] = a;
                }
            }
            if matches!(out.stop, StopReason::Diverged { .. }) {
                out.final_time = t;
                break;
            }
            match &mut self.fdi {
                Fdi::Observer {
                    sensors,
                    residual,
                    detector,
                } => {
                    sensors.measure(t, &x[..nd], rng, &mut y);
                    if let Some(iso) = self.isolator.as_mut() {
                        if step == 0 {
                            iso.start(&y);
                        } else {
                            iso.reconstruct(&y_used_prev, &u_prev);
                        }
                        if let Some(v) = iso.verdict() {
                            y[v.output] = iso.estimate(v.output).unwrap_or(y[v.output]);
                        }
                    }
                    if step == 0 {
                        residual.start(&y, &mut r);
                    } else {
                        residual.update(dt, &u_prev, &y, &mut r);
                    }
                    if let Some(iso) = self.isolator.as_mut() {
                        if let Some(v) = iso.update(t, residual.output_error(), &y) {
                            exclude_sensor(v, iso, &mut y, residual, &mut r, detector, &mut out);
                        }
                        y_used_prev.copy_from_slice(&y);
                    }
                    // The state the gain flies on below; the adaptive levels follow it and
                    // the command held over the step that ended here.
                    residual.measured_state(&y, &mut x_meas);
                    detector.observe_signals(&x_meas, &u_prev);
                    detector.update(t, &r, &u_prev, &mut events);
                    // An actuator verdict that comes or waits asks the bank's frozen-reading
                    // test: a reading that stopped moving explains it.
                    if let Some(iso) = self.isolator.as_mut() {
                        if !events.verdicts.is_empty() || !waiting.is_empty() {
                            if let Some(v) = iso.name_frozen(t) {
                                exclude_sensor(
                                    v, iso, &mut y, residual, &mut r, detector, &mut out,
                                );
                                y_used_prev.copy_from_slice(&y);
                                residual.measured_state(&y, &mut x_meas);
                                frozen_named = true;
                            }
                        }
                    }
                    if let Some(mon) = self.surface.as_mut() {
                        position_events.detections.clear();
                        position_events.verdicts.clear();
                        if step == 0 {
                            mon.start(&x, rng);
                        } else {
                            for (i, e) in effectiveness_only.iter_mut().enumerate() {
                                *e = matches!(
                                    self.faults.active_fault(i, t).map(|f| &f.kind),
                                    Some(ActuatorFaultKind::LossOfEffectiveness { .. })
                                );
                            }
                            mon.update(
                                t,
                                &x,
                                &u_prev,
                                &effectiveness_only,
                                rng,
                                &mut position_events,
                            );
                        }
                    }
                }
                Fdi::Oracle { oracle, sensors } => {
                    if let Some(s) = sensors {
                        s.measure(t, &x[..nd], rng, &mut y);
                    }
                    oracle.update(t, &mut events)
                }
            }
            for d in events.detections.iter().chain(&position_events.detections) {
                recorder.event(&LoopEvent::Detection(d));
                out.threshold_crossings.push(*d);
            }
            let surface_alarm = self.surface.as_ref().is_some_and(|s| s.alarm());
            ready.clear();
            for v in &events.verdicts {
                if surface_alarm
                    || frozen_named
                    || self.isolator.as_ref().is_some_and(|iso| iso.alarm())
                {
                    out.held_verdicts.push(*v);
                    continue;
                }
                if self.actuator_hold > 0.0 {
                    waiting.push((*v, v.time + self.actuator_hold));
                } else {
                    ready.push(*v);
                }
            }
            // A position residual names its effector: it needs no wait for the sensor bank.
            for v in &position_events.verdicts {
                out.position_verdicts.push(*v);
                ready.push(*v);
                // The effector explains what the other residuals show: the Theorem 1
                // verdicts still waiting are dropped, and the sensor bank names no sensor
                // from now on (a large deflection leaves its residuals' linear model).
                out.held_verdicts.extend(waiting.drain(..).map(|(w, _)| w));
                if let Some(iso) = self.isolator.as_mut() {
                    iso.stand_down();
                }
            }
            if !waiting.is_empty() {
                // A sensor named while they waited explains them: they are dropped.
                let named = out.sensor_verdicts.last().map(|s| s.time);
                let tol = crate::supervisor::TIME_TOLERANCE;
                waiting.retain(|(v, due)| {
                    if named.is_some_and(|s| s >= v.time - tol) {
                        out.held_verdicts.push(*v);
                        false
                    } else if t >= due - tol {
                        // Issued to the supervisor now.
                        ready.push(IsolationVerdict { time: t, ..*v });
                        false
                    } else {
                        true
                    }
                });
            }
            for v in &ready {
                recorder.event(&LoopEvent::Verdict(v));
                out.verdicts.push(*v);
                let fault_time = self
                    .faults
                    .active_fault(v.input, v.detect_time)
                    .map(|f| f.start_time);
                let escalation = out
                    .threshold_crossings
                    .iter()
                    .rev()
                    .find(|d| d.input == v.input && (d.time - v.detect_time).abs() < 1e-12)
                    .is_some_and(|d| d.escalation);
                out.detections.push(DetectionReport {
                    input: v.input,
                    fault_time,
                    detect_time: v.detect_time,
                    isolate_time: v.time,
                    estimated_eps: v.eps,
                    escalation,
                });
                self.supervisor.notify(*v);
                if let Some(law) = self.law.as_mut() {
                    let fault = self.faults.active_fault(v.input, t).map(|f| &f.kind);
                    law.isolated(t, v.input, fault, &u_app);
                }
            }
            if let Some(sw) = self.supervisor.update(t, &self.bank) {
                recorder.event(&LoopEvent::Switch(&sw));
                out.switches.push(sw);
            }
            let active = self.supervisor.active();
            // Control: u = K (C⁺ y - x_cmd), the true state for an oracle.
            match &self.fdi {
                // Measured already, before the detector.
                Fdi::Observer { .. } => {}
                Fdi::Oracle { sensors: None, .. } => x_meas.copy_from_slice(&x[..nd]),
                Fdi::Oracle {
                    sensors: Some(_), ..
                } => x_meas.copy_from_slice(&y),
            }
            x_err.copy_from_slice(&x_meas);
            let reference = self.settings.tracking.as_ref().map(|tr| {
                let rv = tr.reference.value(t);
                x_err[tr.state] -= rv + tr.integral_gain * integrator;
                integrator += dt * (rv - x_meas[tr.state]);
                rv
            });
            match self.law.as_mut() {
                None => self.bank.dense(active).mul_vec(&x_err, &mut u_cmd),
                Some(law) => law
                    .command(t, &x_err, &u_prev, &mut u_cmd)
                    .map_err(|reason| FdiError::ControlLaw { time: t, reason })?,
            }
            // The probe after the law: the gain sees its effect only through the state.
            if let (Some(a), Fdi::Observer { detector, .. }) = (self.active.as_mut(), &self.fdi) {
                let suspicion = detector.current_ratio(a.config().channel);
                u_cmd[a.config().input] += a.excitation(t, suspicion);
            }
            for (u, l) in u_cmd.iter_mut().zip(&self.settings.input_limits) {
                if let Some((lo, hi)) = *l {
                    *u = u.clamp(lo, hi);
                }
            }
            u_app.copy_from_slice(&u_cmd);
            let trim = &self.settings.actuator_trim;
            if trim.is_empty() {
                self.faults.apply(t, &mut u_app);
            } else {
                for (u, tr) in u_app.iter_mut().zip(trim) {
                    *u += tr;
                }
                self.faults.apply(t, &mut u_app);
                for (u, tr) in u_app.iter_mut().zip(trim) {
                    *u -= tr;
                }
            }
            for i in 0..m {
                u_abs[i] = u_trim[i] + u_app[i];
            }
            self.stepper.derivative(t, &x_abs, &u_abs, &mut xdot);
            if let Fdi::Observer { detector, .. } = &self.fdi {
                detector.filtered_residuals(&mut r_f);
                if wants_estimates {
                    detector.estimates(&mut eps);
                }
            }
            recorder.sample(&Sample {
                t,
                x: &x,
                xdot: &xdot,
                y: &y,
                u_commanded: &u_cmd,
                u_applied: &u_app,
                residual: &r,
                residual_filtered: &r_f,
                eps_estimate: &eps,
                controller: active,
                reference,
                faults_settle_at: self.faults.settled_at(),
            });
            out.samples += 1;
            out.final_time = t;
            out.final_controller = active;
            if !recorder.keep_going() {
                out.stop = StopReason::RecorderStopped { time: t };
                break;
            }
            if step == steps {
                break;
            }
            self.stepper.step_from(t, &mut x_abs, &u_abs, &xdot);
            u_prev.copy_from_slice(&u_cmd);
        }
        out.final_state = x.clone();
        if let Some(a) = &self.active {
            out.probes = a.probes().to_vec();
        }
        Ok(out)
    }
}

fn dim(what: &'static str, found: usize, expected: usize) -> Result<(), FdiError> {
    if found == expected {
        Ok(())
    } else {
        Err(FdiError::Dimension {
            what,
            found,
            expected,
        })
    }
}
