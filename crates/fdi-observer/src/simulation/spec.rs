//! The serde form of the simulation sections of a scenario file, as written: `[simulation]`,
//! `[controllers]`, `[fdi]`, `[supervisor]`, `[sensors]`, `[[faults]]` and `[[runs]]`.
//! Parsing is strict (`deny_unknown_fields`); [`super::check_simulation`] checks every value
//! against the model.

use serde::{Deserialize, Serialize};

/// The sections a simulation reads, as the scenario file wrote them.
#[derive(Debug, Clone)]
pub struct SimulationSpec {
    /// `[sensors]`.
    pub sensors: SensorsSection,
    /// `[controllers]`.
    pub controllers: ControllersSection,
    /// `[fdi]`.
    pub fdi: FdiSection,
    /// `[supervisor]`.
    pub supervisor: SupervisorSection,
    /// `[[faults]]`: the actuator faults of every run without its own.
    pub faults: Vec<FaultSpec>,
    /// `[simulation]`.
    pub simulation: SimulationSection,
    /// `[[runs]]`; empty: one run of the whole bank with `[[faults]]`.
    pub runs: Vec<RunSpec>,
}

/// `[sensors]`: `y = C x + noise + faults`; `C` defaults to the identity (every state
/// measured, Assumption 3.1).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorsSection {
    /// `C` by rows (`p x n`, outputs x states); it must have full column rank (Theorem 1).
    #[serde(rename = "C")]
    pub c: Option<Vec<Vec<f64>>>,
    /// Standard deviation per output (or one for all); empty: no noise.
    #[serde(default)]
    pub noise_std: Vec<f64>,
    /// `[[sensors.faults]]`.
    #[serde(default)]
    pub faults: Vec<SensorFaultSpec>,
}

/// `[[sensors.faults]]`: Section 3.1.1 sensor faults on output `output` (0-based).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorFaultSpec {
    /// The faulty output (row of `C`, 0-based).
    pub output: usize,
    /// Onset `t_F`, s, within `[0, simulation.duration]`.
    pub start_time: f64,
    /// `bias` (`value`), `drift` (`rate`), `loss_of_accuracy` (`bound`), `freezing`.
    pub kind: String,
    /// `bias`: the constant offset `d`, in the output's unit.
    pub value: Option<f64>,
    /// `drift`: `λ` of `d = λ (t - t_F)`, output units per second.
    pub rate: Option<f64>,
    /// `loss_of_accuracy`: the bound of the uniform error `|d(t)| <= bound`, output units.
    pub bound: Option<f64>,
}

/// `[controllers]`: weights and the bank.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllersSection {
    /// Diagonal of Q (one per state, or one for all; default Q = I).
    #[serde(default)]
    pub q_diag: Vec<f64>,
    /// Diagonal of R (default R = I).
    #[serde(default)]
    pub r_diag: Vec<f64>,
    /// Grid points per actuator of the Theorem 2/3 verification sweep.
    #[serde(default = "default_grid")]
    pub sweep_grid: usize,
    /// `[[controllers.bank]]`: the gains, exactly one of them nominal (no `actuators`).
    pub bank: Vec<GainSpec>,
}

fn default_grid() -> usize {
    5
}

/// `[[controllers.bank]]`: one gain.
///
/// `method = "lqr"` (nominal, (4.4)), `"reconfigurable"` (Theorem 2 for one actuator,
/// Theorem 3 for several; needs `actuators` and `eps_max`), `"reliable"` (Theorem 5 on the
/// model's norm-bounded uncertainty), or `"gain"` (a given `K`, with `actuators`/`eps_max`
/// saying what it was designed for).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GainSpec {
    /// Unique name in the bank (runs, improper switches and reports refer to it).
    pub name: String,
    /// `"lqr"`, `"reconfigurable"`, `"reliable"` or `"gain"`.
    pub method: String,
    /// Input names of the actuators the gain is designed to tolerate; empty for the nominal
    /// gain.
    #[serde(default)]
    pub actuators: Vec<String>,
    /// Largest loss `ε_imax` in `[0, 1]` per actuator (or one for all).
    #[serde(default)]
    pub eps_max: Vec<f64>,
    /// `method = "gain"`: `K` by rows, `m x n` (inputs x states), `u = K x`.
    #[serde(rename = "K")]
    pub k: Option<Vec<Vec<f64>>>,
    /// `method = "gain"`: where `K` came from, for the report (default "given in the
    /// scenario").
    pub origin: Option<String>,
}

/// `[fdi]`: Theorem 1 and the threshold logic.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FdiSection {
    /// `α > 0` of (3.6)-(3.7), rad/s (the thesis flies 10).
    pub alpha: f64,
    /// Actuators that get a residual (input names).
    pub channels: Vec<String>,
    /// Threshold levels on the filtered residual, for every channel (input units).
    pub thresholds: Vec<f64>,
    /// Per-actuator levels that replace `thresholds` for that channel, e.g.
    /// `channel_thresholds = { rudder = [0.004, 0.02] }`.
    #[serde(default)]
    pub channel_thresholds: std::collections::BTreeMap<String, Vec<f64>>,
    /// A raised level is released below `release_ratio * T`, in `(0, 1]` (default 0.5).
    #[serde(default = "default_release")]
    pub release_ratio: f64,
    /// How long, s, `|r̄| >= T` must hold before a level is raised (default 0.1).
    #[serde(default = "default_persistence")]
    pub persistence: f64,
    /// Time constant, s, of the residual filter; 0 = none (default 0.2).
    #[serde(default)]
    pub filter_time_constant: Option<f64>,
    /// Least-squares window, s, of the `ε` estimate (default 1).
    pub window: Option<f64>,
    /// Time, s, after a detection before the estimate starts collecting (default 0.6).
    pub settle_time: Option<f64>,
    /// Samples with `|ū|` below this (input units) are ignored by the estimate (default
    /// 1e-3).
    pub min_input: Option<f64>,
    /// Fraction of the window in `(0, 1]` that must be informative (default 0.5).
    pub min_informative_fraction: Option<f64>,
    /// Longest wait, s, from a detection to its verdict (default 10; at least
    /// `settle_time + window`).
    pub max_isolation_wait: Option<f64>,
    /// Rise of the estimate above the last verdict that is a worsening fault (default 0.1).
    pub escalation_margin: Option<f64>,
    /// `"exact"` (default) or `"truncated"`.
    #[serde(default = "default_inverse")]
    pub inverse: String,
    /// Exact: refuse `cond(B_S)` above this. Truncated: drop `σ < tol σ_max`.
    pub max_condition: Option<f64>,
    /// `inverse = "truncated"`: the relative cut-off `tol` in `[0, 1)` (default 1e-6).
    pub truncation_tolerance: Option<f64>,
    /// Levels that grow with the signals the model mismatch scales with (none: fixed
    /// levels, (3.8) as printed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adaptive: Option<AdaptiveSpec>,
    /// Campaigns only (`[campaign.observer]`): set every channel's thresholds from
    /// fault-free flights before the campaign flies.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibrate: Option<CalibrateSpec>,
    /// Campaigns only (`[campaign.observer]`): when an isolation names an actuator that
    /// cannot be told apart from another (a group), switch to a gain designed for the whole
    /// group at the cell's level instead of the cell's controller.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub group_gains: bool,
    /// Campaigns only (`[campaign.observer]`): the sensor-isolation bank beside Theorem 1's
    /// residuals (`fdi_observer::isolation`); none: Theorem 1's residuals alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor_isolation: Option<SensorIsolationSpec>,
    /// Campaigns only (`[campaign.observer.active]`): probes of a surface at rest
    /// (`fdi_observer::active`); none: the loop flies without them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub active: Option<ActiveSpec>,
}

/// `[campaign.observer.active]`: a doublet or multisine on one monitored surface's command,
/// added after the control law, on a suspicion or at given times.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActiveSpec {
    /// The probed surface (an input name among `channels`).
    pub surface: String,
    /// `"doublet"` or `"multisine"`.
    pub kind: String,
    /// Peak of the excitation, deg, > 0 (the trim deflection plus or minus it must stay in
    /// the surface's travel).
    pub amplitude_deg: f64,
    /// Period of the waveform, s, > 0.
    pub period: f64,
    /// Periods per probe (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cycles: Option<usize>,
    /// `"suspicion"` (default) or `"schedule"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trigger: Option<String>,
    /// `trigger = "suspicion"`: the fraction of the lowest level, in `(0, 1]`, the surface's
    /// filtered residual must reach (default 0.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub suspicion: Option<f64>,
    /// `trigger = "suspicion"`: quiet time after a probe before the next, s (default: one
    /// period).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cooldown: Option<f64>,
    /// `trigger = "schedule"`: the start times, s, increasing.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub times: Vec<f64>,
    /// Probes per flight at most (default 3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_probes: Option<usize>,
    /// Fly every flight a second time on the same draws without the excitation, and record
    /// that flight's robustness margin beside the probed one's (default true).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compare: Option<bool>,
}

/// `[campaign.observer] sensor_isolation = { sensors, threshold, ... }`: one nullspace
/// residual per named sensor, decoupled from the actuators and from that sensor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorIsolationSpec {
    /// The monitored sensors, by state name (every state is measured in a campaign).
    pub sensors: Vec<String>,
    /// Threshold on each residual's filtered norm (the residual's units: those of the
    /// kinematic equations, rad/s), `> 0`.
    pub threshold: f64,
    /// Per-sensor thresholds that replace `threshold` for that sensor's residual.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub sensor_thresholds: std::collections::BTreeMap<String, f64>,
    /// Time, s, from the first raised residual to the decision (default 0.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decision_time: Option<f64>,
    /// How long, s, a residual must stay above its threshold (default: the section's
    /// `persistence`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub persistence: Option<f64>,
    /// The inputs the residuals are decoupled from, by name (default: every input).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decouple: Option<Vec<String>>,
    /// How long, s, an actuator verdict waits for this bank before the supervisor hears of
    /// it; dropped if the bank names a sensor meanwhile (default 0: no wait).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hold: Option<f64>,
    /// Which quiet residuals count against naming a sensor: `"weak"` (default: every
    /// residual that sees it at some frequency) or `"steady"` (those that see it at steady
    /// state, and those that see it only while it changes when they stayed near zero).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub structure: Option<String>,
    /// The frozen-reading test: a monitored reading that has not moved (by more than
    /// `frozen_tolerance`) for this long, s, is named when an alarm asks the bank (default:
    /// no test).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frozen_window: Option<f64>,
    /// The largest change, in the sensor's unit, the frozen-reading test counts as none
    /// (default 0: the campaigns' sensors are noise-free; needs `frozen_window`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frozen_tolerance: Option<f64>,
}

/// `[campaign.observer] calibrate = { flights, quantile, margin }`: fly `flights`
/// fault-free flights with the nominal gain before the campaign, and scale each channel's
/// thresholds (levels and adaptive allowance together) so that the `quantile` of the
/// flights' peak `|r̄| / J` is `1 / (1 + margin)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrateSpec {
    /// Fault-free calibration flights, at least 1.
    pub flights: u64,
    /// The quantile in `(0, 1]` of the peak ratios that the thresholds must clear.
    pub quantile: f64,
    /// Relative clearance above that quantile, `>= 0` (0.2: thresholds 20 % above it).
    pub margin: f64,
}

/// `[fdi] adaptive = { state_gain, input_gain, time_constant, state_weights, input_weights }`:
/// every level `T` becomes `T + k_x F[‖W_x x‖] + k_u F[‖W_u u‖]`
/// (`fdi_observer::AdaptiveThreshold`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptiveSpec {
    /// `k_x`, residual units per unit of the weighted state norm, `>= 0`.
    pub state_gain: f64,
    /// `k_u`, residual units per unit of the weighted command norm, `>= 0`.
    #[serde(default)]
    pub input_gain: f64,
    /// Time constant (s) of the first-order filter on both norms, `> 0`.
    pub time_constant: f64,
    /// `W_x`, one per state (default: all ones).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub state_weights: Vec<f64>,
    /// `W_u`, one per input (default: all ones).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub input_weights: Vec<f64>,
}

fn default_release() -> f64 {
    0.5
}
fn default_persistence() -> f64 {
    0.1
}
fn default_inverse() -> String {
    "exact".into()
}

/// `[supervisor]`: Section 4.2 switching with the delays of Section 5.4.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupervisorSection {
    /// Extra detection-and-isolation delay `T_d`, s (Definition 5.2; default 0).
    #[serde(default)]
    pub detection_delay: f64,
    /// Switching delay `S_d`, s (Definition 5.4; default 0).
    #[serde(default)]
    pub switching_delay: f64,
    /// Minimum time between two switches, s (Assumption 5.1; default 0).
    #[serde(default)]
    pub min_dwell: f64,
    /// Allowance on `ε̂` when matching a bank level (default 0).
    #[serde(default)]
    pub level_tolerance: f64,
    /// `[[supervisor.improper]]`.
    #[serde(default)]
    pub improper: Vec<ImproperSpec>,
}

/// `[[supervisor.improper]]`: the `switch_index`-th switch goes to `controller` (Definition 5.3).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImproperSpec {
    /// Which switch of the logic (0 = the first).
    pub switch_index: usize,
    /// The name of the gain it goes to instead (in the run's bank).
    pub controller: String,
}

/// `[[faults]]`: an actuator fault at the plant input.
///
/// `kind = "loss_of_effectiveness"` (`eps` in [0, 1]), `"abrupt"` (`eps` in [-1, 1]),
/// `"stuck"`, `"stuck_at"` (`position`), `"drift"` (`rate`, input units per second),
/// `"hard_over"` (`position`, optional `rate`), `"floating"`, `"oscillatory"` (`amplitude`,
/// `frequency` in Hz, `phase` in rad), `"engine_failure"` (`remaining`, default 0): the kinds
/// of `ftc_core::injection::ACTUATOR_FAULT_KINDS`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    /// Input name of the model.
    pub actuator: String,
    /// Onset, s.
    pub start_time: f64,
    /// The kind's TOML name.
    pub kind: String,
    /// Loss of effectiveness or abrupt step.
    pub eps: Option<f64>,
    /// Drift slope, or a hard-over's slew rate.
    pub rate: Option<f64>,
    /// Where a hard-over ends or a jam holds.
    pub position: Option<f64>,
    /// Oscillatory amplitude.
    pub amplitude: Option<f64>,
    /// Oscillatory frequency, Hz.
    pub frequency: Option<f64>,
    /// Oscillatory phase, rad.
    pub phase: Option<f64>,
    /// Engine failure: share of the onset thrust left.
    pub remaining: Option<f64>,
}

impl FaultSpec {
    /// The parameters given, by key.
    pub fn parameters(&self) -> Vec<(&'static str, f64)> {
        [
            ("eps", self.eps),
            ("rate", self.rate),
            ("position", self.position),
            ("amplitude", self.amplitude),
            ("frequency", self.frequency),
            ("phase", self.phase),
            ("remaining", self.remaining),
        ]
        .into_iter()
        .filter_map(|(k, v)| v.map(|v| (k, v)))
        .collect()
    }
}

/// `[simulation]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSection {
    /// Sample time, s (at most `duration`).
    pub dt: f64,
    /// Simulated time, s (at most 10⁸ steps of `dt`).
    pub duration: f64,
    /// Initial state (default zeros).
    #[serde(default)]
    pub x0: Vec<f64>,
    /// Seed of the ChaCha8 stream the sensors draw from (noise, loss-of-accuracy errors;
    /// default 0).
    #[serde(default)]
    pub seed: u64,
    /// Keep every n-th sample in the CSV and plots.
    #[serde(default = "one")]
    pub record_every: usize,
    /// A run stops as diverged when some `|x_i|` exceeds this (default 1e6).
    #[serde(default = "default_divergence")]
    pub divergence_limit: f64,
    /// Travel limits by input name, `[min, max]` (input units), e.g. from thesis Table A.1.
    #[serde(default)]
    pub input_limits: std::collections::BTreeMap<String, [f64; 2]>,
    /// The same in degrees.
    #[serde(default)]
    pub input_limits_deg: std::collections::BTreeMap<String, [f64; 2]>,
    /// `[simulation.tracking]`; without it the loop regulates to zero.
    pub tracking: Option<TrackingSpec>,
    /// `"linear"` (default): fly `[model]`'s linear model (exact zero-order hold);
    /// `"nonlinear_b747"`: fly the nonlinear B747 of `[model] aircraft = "b747"` about its
    /// trim (RK4), with the bank and the residual generator designed on its linearization.
    #[serde(default)]
    pub plant: FlownPlant,
}

/// `[simulation] plant`: which plant the runs fly.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FlownPlant {
    /// `[model]`'s linear model, exact zero-order hold.
    #[default]
    Linear,
    /// The nonlinear B747 of `[model] aircraft = "b747"` about its trim (RK4).
    NonlinearB747,
}

fn one() -> usize {
    1
}
fn default_divergence() -> f64 {
    1e6
}

/// `[simulation.tracking]`: Figure 4.1's outer loop.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackingSpec {
    /// State name, e.g. "phi".
    pub state: String,
    /// `k_i` of the outer-loop integrator, 1/s; 0 (default) = none.
    #[serde(default)]
    pub integral_gain: f64,
    /// `[simulation.tracking.reference]`: what the state follows.
    pub reference: ReferenceSpec,
}

/// `kind = "constant" | "step" | "square" | "sine"`; values in the state's unit or `_deg`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSpec {
    /// `"constant"`, `"step"`, `"square"` or `"sine"`.
    pub kind: String,
    /// `constant` and `step`: the level, in the state's unit.
    pub value: Option<f64>,
    /// The same in degrees (give one of the two).
    pub value_deg: Option<f64>,
    /// `square` and `sine`: the amplitude, in the state's unit.
    pub amplitude: Option<f64>,
    /// The same in degrees.
    pub amplitude_deg: Option<f64>,
    /// `square` and `sine`: the period, s.
    pub period: Option<f64>,
    /// `square` and `sine`: when the signal starts, s (0 before; default 0).
    pub start: Option<f64>,
    /// `step`: when the step happens, s (0 before).
    pub time: Option<f64>,
}

/// `[[runs]]`: variants flown with the same setup (e.g. nominal-only against the switched
/// bank). Without any, one run flies the whole bank with `[[faults]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    /// Unique label (plots, CSV file and report).
    pub label: String,
    /// Bank subset by name (must contain the nominal gain); default: the whole bank.
    pub controllers: Option<Vec<String>>,
    /// Replaces `[[faults]]` for this run.
    pub faults: Option<Vec<FaultSpec>>,
    /// Replaces `simulation.seed` for this run's sensors.
    pub seed: Option<u64>,
    /// `"solid"` (default) or `"dashed"` in plots.
    #[serde(default = "solid")]
    pub line: String,
    /// Colour index in the plot palette (default: run order).
    pub color: Option<usize>,
}

fn solid() -> String {
    "solid".into()
}
