//! The flights of Section 5.5.1: the nonlinear B747 with a failing actuator, flown by the
//! nominal LQR until the fault is detected, isolated and switched on, then by one controller
//! of the bank.
//!
//! A [`SwitchingFlight`] is built once per campaign (trim, the bank of Theorem 2 gains on the
//! Appendix B model) and then flies any number of trials: each trial draws its initial
//! condition around trim, its detection-and-isolation delay `t_d` (Definition 5.2) and
//! whether the switch is improper (Definition 5.3) from the trial's random stream; the
//! switching delay `S_d` (Definition 5.4) is fixed per campaign. The controller a cell names
//! takes over at `t_F + t_d + S_d`.
//!
//! Every trial flies `fdi-observer`'s [`ClosedLoop`]: the plant through its stepper, the
//! actuator fault at the plant input, the supervisor and the bank; this module draws the
//! trial, builds the loop and judges what the loop's [`Recorder`] hands it. The FDI of the
//! loop is an oracle ([`OracleFdi`]): the thesis treats the FDI mechanism's delay as one of
//! the uncertain parameters of the Monte Carlo (Section 5.4), so the failed actuator is
//! declared found at `t_F + t_d` and the supervisor switches to the cell's controller
//! ([`SupervisorConfig::fixed_target`]) `S_d` later, or improperly to another.

use crate::campaign::{
    text_fingerprint, trial_rng, CampaignError, CampaignPlan, Cell, FdiRecord, TrialOutcome,
};
use crate::judge::{Continue, JudgeError, JudgeSettings, TrialJudge};
use crate::templates::{FaultTemplate, SensorFaultTemplate, TemplateError};
use b747_dynamics::{state, trim, ActuatedB747, Aircraft, DeviationPlant, TrimRequest, N_STATES};
use faer::Mat;
use fdi_observer::design::{nominal_gain, reconfigurable_gain};
use fdi_observer::simulation::spec::FdiSection;
use fdi_observer::simulation::{fdi_from, SimulationError};
use fdi_observer::{
    ActiveDiagnosis, BankedGain, ClosedLoop, ControllerBank, Declaration, FaultDetector,
    FaultSequence, FdiError, GroupTarget, ImproperSwitch, LoopSettings, OracleFdi, Recorder,
    ResidualGenerator, Rk4Stepper, Sample, SensorModel, SimulationOutcome, Stepper, StopReason,
    SupervisorConfig, ZohStepper,
};
use ftc_core::fault::ActuatorFault;
use ftc_core::injection::{ActuatorFaultKind, ScheduledFault};
use ftc_core::model::LinearModel;
use ftc_core::plant::Plant;
use lft_uncertainty::NormBoundedModel;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use thiserror::Error;

const DEG: f64 = std::f64::consts::PI / 180.0;
const G0: f64 = 9.80665;

/// The experiment of one campaign, as a scenario's `[campaign]` section gives it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SwitchingCampaignSpec {
    /// Name of the failing actuator (an Appendix B input: elevator, aileron, rudder,
    /// stabilizer).
    pub actuator: String,
    /// Loss of effectiveness of each fault cell, in `[0, 1]` (thesis: 0, 0.1, ..., 1); may
    /// be given as the `fault_level` grid axis instead.
    #[serde(default)]
    pub fault_levels: Vec<f64>,
    /// The bank: the nominal LQR plus one Theorem 2 gain designed for each of these levels
    /// (thesis: 0.1, ..., 1). Every fault level is flown with every controller.
    pub controller_levels: Vec<f64>,
    /// Flights per cell (thesis: 50).
    pub trials_per_cell: u64,
    /// Seed of every trial's ChaCha stream (`campaign::trial_rng(seed, trial)`).
    pub seed: u64,
    /// Trim condition and integration.
    pub flight: FlightSpec,
    /// Half-widths of the uniform initial deviations from trim, per thesis state (SI units,
    /// radians), e.g. `[0.01, 0.01, 0.01, 2.0, 0.01, 0.01, 0.02, 0.01, 0.0, 10.0]`
    /// (default: zeros; `[[campaign.random]]` with `x0.<state>` draws them instead).
    #[serde(default)]
    pub initial_deviation: [f64; 10],
    /// Detection-and-isolation delay `t_d`, drawn uniformly in `[min, max]` seconds
    /// (default `[0, 0]`; a point draws nothing).
    #[serde(default)]
    pub detection_delay: [f64; 2],
    /// Switching delay `S_d`, seconds (thesis: 0 for Figure 5.7, 5 for Figure 5.8).
    pub switching_delay: f64,
    /// Probability that the switch goes to a different controller of the bank than the cell
    /// names (improper switching, Definition 5.3), chosen uniformly among the others.
    #[serde(default)]
    pub improper_switching_probability: f64,
    /// Diagonal of the LQR state weight `Q` (10 values, one per thesis state).
    pub q_diag: Vec<f64>,
    /// Diagonal of the LQR input weight `R` (8 values, one per Appendix B input).
    pub r_diag: Vec<f64>,
    /// Stability bounds, safe set, divergence limits (defaults: Table 5.1 and the documented
    /// safe set of `judge`).
    #[serde(default)]
    pub judge: JudgeSettings,
    /// Which aircraft flies (default: the nonlinear B747).
    #[serde(default)]
    pub plant: PlantKind,
    /// The linear model the bank is designed on (default: the one that agrees with the
    /// plant, [`DesignModel::for_plant`]).
    #[serde(default)]
    pub design_model: Option<DesignModel>,
    /// A worst-case search after the Monte Carlo (`montecarlo::search`); not part of the
    /// plan, so that it never changes the records.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub search: Option<crate::search::SearchSpec>,
    /// Importance-sampling estimates of cells' failure probabilities after the Monte Carlo
    /// (`montecarlo::rare_event`); not part of the plan either.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rare_event: Option<crate::rare_event::RareEventSpec>,
    /// Fly one trial with pinned draws instead of the campaign (a search's worst case).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replay: Option<crate::search::Replay>,
    /// Which FDI flies (default: the oracle of Section 5.4, `t_d` drawn in
    /// `detection_delay`). Left out of the plan when it is the default, so the oracle
    /// campaigns keep their fingerprints.
    #[serde(default, skip_serializing_if = "FdiMode::is_oracle")]
    pub fdi: FdiMode,
    /// The observer's residual generator and thresholds for `fdi = "observer"`: the keys of
    /// a simulation's `[fdi]` section, designed on the design model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub observer: Option<FdiSection>,
    /// `[[campaign.faults]]`: the actuator faults of every flight, from the fault library,
    /// with drawn parameters ([`crate::templates`]). Without templates (and sensor
    /// templates) a flight loses `fault_levels` of `actuator`'s effectiveness (the thesis's
    /// campaigns).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<FaultTemplate>,
    /// `[[campaign.sensor_faults]]`: the sensor faults of every flight. The gains then act on
    /// the sensors' readings (with the oracle FDI too), so a frozen reading is flown on.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sensor_faults: Vec<SensorFaultTemplate>,
    /// With templates: the key path a cell's fault level multiplies (`faults[0].position`);
    /// without it there is one fault level.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub level_parameter: Option<String>,
    /// `[[campaign.axes]]`: grid axes by key path ([`crate::axes`]); without them the cells
    /// are `fault_levels` x the bank.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub axes: Vec<crate::axes::AxisSpec>,
    /// `[[campaign.random]]`: per-flight values drawn by key path, in file order, before every
    /// other draw of the flight ([`crate::axes`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub random: Vec<crate::axes::RandomSpec>,
    /// `[campaign.allocated]`: the servo loop with control allocation flown beside the bank
    /// ([`crate::allocated`]), one more controller per variant (`lqi_passive`,
    /// `lqi_oracle`). Left out of the plan when absent, so other campaigns keep their
    /// fingerprints.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub allocated: Option<crate::allocated::AllocatedSpec>,
    /// `[campaign.damage]`: airframe damage every flight suffers
    /// ([`b747_dynamics::damage::DamageSpec`]), from its onset (default: the flight's first
    /// fault's onset, `flight.fault_time` without faults). Left out of the plan when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damage: Option<b747_dynamics::damage::DamageSpec>,
    /// `[campaign.sensors]`: effector position sensors (`surface_positions = true`) beside
    /// the state sensors ([`crate::position_sensors`]). Left out of the plan when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensors: Option<crate::position_sensors::CampaignSensors>,
}

/// The name of the bank's Theorem 2 gain for `actuator` at design level `level`
/// (`elevator_10`).
pub fn gain_name(actuator: &str, level: f64) -> String {
    format!("{}_{:.0}", actuator, level * 100.0)
}

impl SwitchingCampaignSpec {
    /// Whether the flights fly fault templates rather than the loss-of-effectiveness
    /// shorthand.
    pub fn has_templates(&self) -> bool {
        !self.faults.is_empty() || !self.sensor_faults.is_empty()
    }

    /// What a profile's fault level is, in the study's words (the figures' fault axis):
    /// the shorthand's `actual loss of effectiveness of the rudder`; with a `level_parameter`
    /// the template it scales, `rudder hard_over: position = level x 25.00 deg`; templates
    /// without one fly the same faults at every level, `fault level (a label; the flights fly
    /// elevator stuck_at, position drawn)`.
    pub fn fault_axis(&self) -> String {
        use crate::templates::Param;
        if !self.has_templates() {
            return format!("actual loss of effectiveness of the {}", self.actuator);
        }
        // Angles are rad in the file; a surface's position or amplitude reads in degrees.
        let show = |t: &FaultTemplate, name: &str, v: f64| {
            let surface = !t.input.starts_with("engine");
            if surface && matches!(name, "position" | "amplitude") {
                format!("{:.2} deg", v.to_degrees())
            } else {
                format!("{v}")
            }
        };
        let scaled = self.level_parameter.as_deref().and_then(|path| {
            let rest = path.strip_prefix("faults[")?;
            let (i, name) = rest.split_once("].")?;
            let t = self.faults.get(i.parse::<usize>().ok()?)?;
            match t.parameters.get(name)? {
                Param::Fixed(v) => Some(format!(
                    "{} {}: {name} = level x {}",
                    t.input,
                    t.kind,
                    show(t, name, *v)
                )),
                Param::Drawn(_) => Some(format!(
                    "{} {}: {name} scaled by the level",
                    t.input, t.kind
                )),
            }
        });
        if let Some(text) = scaled {
            return text;
        }
        let flown: Vec<String> = self
            .faults
            .iter()
            .map(|t| {
                let drawn: Vec<&str> = t
                    .parameters
                    .iter()
                    .filter(|(_, p)| matches!(p, Param::Drawn(_)))
                    .map(|(k, _)| k.as_str())
                    .collect();
                if drawn.is_empty() {
                    format!("{} {}", t.input, t.kind)
                } else {
                    format!("{} {}, {} drawn", t.input, t.kind, drawn.join(", "))
                }
            })
            .collect();
        if flown.is_empty() {
            "fault level (a label; the flights fly sensor faults)".to_string()
        } else {
            format!(
                "fault level (a label; the flights fly {})",
                flown.join("; ")
            )
        }
    }
}

/// The FDI of a campaign's flights.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FdiMode {
    /// Thesis Section 5.4: the failed actuator is declared found at `t_F + t_d`, `t_d`
    /// drawn per flight ([`OracleFdi`]).
    #[default]
    Oracle,
    /// `fdi-observer`'s Theorem 1 residuals and threshold logic on the flown aircraft, all
    /// ten thesis states measured: the switch to the cell's controller happens when (and
    /// if) the observer isolates a fault, false alarms included.
    Observer,
}

impl FdiMode {
    /// Whether this is the default oracle (left out of the plan's fingerprint).
    pub fn is_oracle(&self) -> bool {
        *self == FdiMode::Oracle
    }
}

/// The observer of an `fdi = "observer"` campaign, built once and cloned per flight.
#[derive(Clone)]
struct Observer {
    sensors: SensorModel,
    residual: ResidualGenerator,
    detector: FaultDetector,
    /// Per input, the inputs whose B0 columns it cannot be told apart from (itself
    /// included), for naming what an isolation found.
    groups: Vec<Vec<usize>>,
    input_names: Vec<String>,
    /// `group_gains`: per group of a monitored channel (more than one actuator), its
    /// inputs and the bank index (in `controllers`) of its gain at each controller level.
    group_gains: Vec<GroupGains>,
    /// Every gain name of the loop's bank (the cells' gains, then the group gains).
    gain_names: Vec<String>,
    /// `sensor_isolation`: the nullspace bank flown beside Theorem 1's residuals.
    isolator: Option<fdi_observer::SensorIsolator>,
    /// `active`: the probes of a surface at rest, and whether each flight is flown again on
    /// the same draws without them (for the probes' cost to the margin).
    active: Option<(fdi_observer::ActiveDiagnosisConfig, bool)>,
    /// `sensor_isolation.hold`: how long an actuator verdict waits for the sensor bank, s.
    actuator_hold: f64,
}

/// A group's inputs and the bank index of its gain at each controller level.
type GroupGains = (Vec<usize>, Vec<usize>);

/// Calibration flights fly on `trial_rng(seed, CALIBRATION_STREAM + i)`: above every trial
/// stream (at most 10^6 trials) and every rare-event stream (below 2^53), so that they never
/// share random numbers with the campaign.
pub const CALIBRATION_STREAM: u64 = 1 << 63;

/// What `[campaign.observer] calibrate` set, per monitored channel.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObserverCalibration {
    /// The controller the fault-free flights flew: none for the bank's nominal gain (the
    /// thresholds of every bank cell), the servo loop's first variant for the thresholds of
    /// its cells (`lqi_passive`, ...).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub controller: Option<String>,
    /// Fault-free flights flown (the campaign's initial deviations).
    pub flights: u64,
    /// The quantile of the peak ratios the thresholds clear.
    pub quantile: f64,
    /// The relative clearance above it.
    pub margin: f64,
    /// The streams: `trial_rng(seed, first_stream + i)` for flight `i`.
    pub first_stream: u64,
    /// One entry per channel, in `channels` order.
    pub channels: Vec<ChannelCalibration>,
}

/// One channel's calibration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelCalibration {
    /// The channel's actuator.
    pub channel: String,
    /// The `quantile` of `max_t |r̄| / J` over the flights, with the section's thresholds.
    pub peak_ratio_quantile: f64,
    /// The largest of those peaks.
    pub peak_ratio_max: f64,
    /// `γ = (1 + margin) peak_ratio_quantile`: what the levels and the adaptive gains were
    /// multiplied by.
    pub factor: f64,
    /// The calibrated levels.
    pub levels: Vec<f64>,
    /// The calibrated `γ k_x` and `γ k_u` (none without an adaptive threshold).
    pub state_gain: Option<f64>,
    /// See `state_gain`.
    pub input_gain: Option<f64>,
}

impl ObserverCalibration {
    /// One line per channel.
    pub fn lines(&self) -> Vec<String> {
        self.channels
            .iter()
            .map(|c| {
                let adaptive = match (c.state_gain, c.input_gain) {
                    (Some(kx), Some(ku)) => format!(", k_x {kx:.3e}, k_u {ku:.3e}"),
                    _ => String::new(),
                };
                let flown_by = match &self.controller {
                    Some(name) => format!(" for the {name} cells"),
                    None => String::new(),
                };
                format!(
                    "calibrated {}{flown_by} on {} fault-free flights: q{} peak ratio {:.3} (max {:.3}), thresholds x {:.3} -> levels {:?}{}",
                    c.channel,
                    self.flights,
                    // q99, q99.9: the percentile to the digits it has.
                    format!("{:.4}", self.quantile * 100.0)
                        .trim_end_matches('0')
                        .trim_end_matches('.'),
                    c.peak_ratio_quantile,
                    c.peak_ratio_max,
                    c.factor,
                    c.levels,
                    adaptive
                )
            })
            .collect()
    }
}

/// The fault-free flights' peak ratios a calibration scales the thresholds from, per flight
/// and channel: the bank's nominal gain's, and the servo loop's (none without it).
#[derive(Debug, Clone, Default)]
pub(crate) struct CalibrationPeaks {
    pub bank: Vec<Vec<f64>>,
    pub servo: Option<Vec<Vec<f64>>>,
}

/// Multiplies each channel's levels (and adaptive gains) of `o` by `(1 + margin)` times the
/// `quantile` of its fault-free peak ratios `peaks` (per flight, per channel).
fn scale_thresholds(
    o: &mut Observer,
    cal: &fdi_observer::simulation::spec::CalibrateSpec,
    peaks: &[Vec<f64>],
    cells: Option<&str>,
) -> Result<Vec<ChannelCalibration>, FlightError> {
    let of_cells = cells.map_or(String::new(), |c| format!(" of the {c} cells"));
    let inputs: Vec<usize> = o.detector.channel_inputs().collect();
    let adaptive = o.detector.adaptive().cloned();
    let mut channels = Vec::with_capacity(inputs.len());
    for (k, &input) in inputs.iter().enumerate() {
        let values: Vec<f64> = peaks.iter().map(|p| p[k]).collect();
        let name = o.input_names[input].clone();
        let q = fdi_observer::quantile(&values, cal.quantile).unwrap_or(f64::NAN);
        let max = values.iter().copied().fold(0.0, f64::max);
        let factor = (1.0 + cal.margin) * q;
        if !(factor.is_finite() && factor > 0.0) {
            return Err(FlightError::Calibration(format!(
                    "channel {name}: the q{} peak ratio of the fault-free flights{of_cells} is {q:e} (max {max:e}); a threshold cannot be set from it",
                    cal.quantile
                )));
        }
        o.detector.scale_channel(k, factor)?;
        channels.push(ChannelCalibration {
            channel: name,
            peak_ratio_quantile: q,
            peak_ratio_max: max,
            factor,
            levels: o.detector.channel_levels(k).unwrap_or(&[]).to_vec(),
            state_gain: adaptive.as_ref().map(|a| a.state_gain * factor),
            input_gain: adaptive.as_ref().map(|a| a.input_gain * factor),
        });
    }
    Ok(channels)
}

/// Two B0 columns whose 2-column condition number (of the columns scaled to unit length)
/// is above this are one group: the residual of one answers the other's fault (the
/// elevator and the stabilizer on Appendix B).
pub const GROUP_CONDITION: f64 = 100.0;

/// The linear model a campaign's bank is designed on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DesignModel {
    /// Appendix B as printed (its engine columns are not what thrust does on the nonlinear
    /// aircraft: a gain leaning on differential thrust has a growing heading mode there).
    AppendixB,
    /// Appendix B with B0's engine columns from the nonlinear aircraft
    /// (`b747_dynamics::calibration::APPENDIX_B_PHYSICAL_ENGINES_TOML`).
    AppendixBPhysicalEngines,
}

impl DesignModel {
    /// The model that agrees with the plant: the physical engines for the nonlinear B747,
    /// Appendix B as printed for the linear model it is.
    pub fn for_plant(plant: PlantKind) -> Self {
        match plant {
            PlantKind::NonlinearB747 => Self::AppendixBPhysicalEngines,
            PlantKind::LinearUncertain => Self::AppendixB,
        }
    }

    /// The model file's text.
    pub fn toml(self) -> &'static str {
        match self {
            Self::AppendixB => b747_dynamics::calibration::APPENDIX_B_TOML,
            Self::AppendixBPhysicalEngines => {
                b747_dynamics::calibration::APPENDIX_B_PHYSICAL_ENGINES_TOML
            }
        }
    }
}

/// The aircraft of a campaign.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlantKind {
    /// `b747-dynamics`' nonlinear aircraft with actuators and engines, about its trim.
    #[default]
    NonlinearB747,
    /// The Appendix B linear model with model mismatch: each flight draws `Δ1, Δ2` uniformly
    /// on the norm-bounded set (`lft-uncertainty`) and flies `A0 + E1 Δ1 F1`,
    /// `B0 + E2 Δ2 F2` (exact zero-order hold), about the same trim for the absolute values
    /// the safety limits look at.
    LinearUncertain,
}

/// Where and how long the aircraft flies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlightSpec {
    /// Trim true airspeed, m/s.
    pub speed: f64,
    /// Trim altitude, m.
    pub altitude: f64,
    /// Flight-path angle, degrees.
    #[serde(default)]
    pub gamma_deg: f64,
    /// Simulated time, s.
    pub duration: f64,
    /// Fixed RK4 step (also the controller's sample time), s.
    pub dt: f64,
    /// Onset of the actuator fault, s.
    pub fault_time: f64,
}

/// Why a campaign cannot be set up.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum FlightError {
    /// `[campaign.damage]` cannot be applied (the key and the number).
    #[error("{0}")]
    Damage(String),
    /// The servo design on the damaged aircraft (`[campaign.allocated]` with
    /// `[campaign.damage]`) was refused: why, with the numbers.
    #[error("campaign.allocated.damaged: {0}")]
    DamagedDesign(String),
    /// `actuator` names no input of the design model.
    #[error("`{0}` is not an input of the Appendix B model (elevator, aileron, rudder, stabilizer, engine1..4)")]
    UnknownActuator(String),
    /// A number of the spec out of its range.
    #[error("{what} = {value}: {reason}")]
    Invalid {
        /// The key (`trials_per_cell`, `flight.dt`, ...).
        what: String,
        /// The value given.
        value: f64,
        /// Which range it must be in.
        reason: &'static str,
    },
    /// `q_diag` or `r_diag` of the wrong length.
    #[error(
        "q_diag has {q} values and r_diag {r}: they need 10 (one per state) and 8 (one per input)"
    )]
    WeightLengths {
        /// Values given for `Q`.
        q: usize,
        /// Values given for `R`.
        r: usize,
    },
    /// A flight's faults cannot be trimmed for its recoverability (an input the aircraft
    /// lacks, a parameter out of range): what the recovery trim refused.
    #[error("the recoverability of this flight's faults: {0}")]
    Recovery(#[from] b747_dynamics::recover::RecoverError),
    /// The aircraft has no trim at `[campaign.flight]`'s condition.
    #[error("no trim at V = {speed} m/s, h = {altitude} m: {source}")]
    Trim {
        /// True airspeed asked for, m/s.
        speed: f64,
        /// Altitude asked for, m.
        altitude: f64,
        /// Why the trim failed.
        #[source]
        source: b747_dynamics::trim::TrimError,
    },
    /// A gain of the bank could not be designed or failed its verification.
    #[error("the {name} controller could not be designed: {source}")]
    Design {
        /// The gain's name in the bank.
        name: String,
        /// What the designer reported.
        #[source]
        source: fdi_observer::DesignFailure,
    },
    /// A cell names a controller the bank does not have.
    #[error("the {name} controller is not in the bank")]
    NotInBank {
        /// The name asked for.
        name: String,
    },
    /// The judge's settings were refused.
    #[error(transparent)]
    Judge(#[from] JudgeError),
    /// The plan or its records were refused.
    #[error(transparent)]
    Plan(#[from] CampaignError),
    /// `fdi = "observer"` without `[campaign.observer]`, or a section that does not fit.
    #[error("campaign.observer: {0}")]
    Observer(String),
    /// `[campaign.sensors]` was refused (the key and the numbers).
    #[error(transparent)]
    Sensors(#[from] crate::position_sensors::SensorsError),
    /// `[campaign.observer]` was refused by the simulation's `[fdi]` checks.
    #[error("campaign.observer: {0}")]
    ObserverSection(#[source] SimulationError),
    /// `group_gains`: Theorem 3 refused the gain for a group at a level.
    #[error("campaign.observer.group_gains: the gain {name} for {group} at loss {level} could not be designed: {source}")]
    GroupDesign {
        /// The group (`elevator+stabilizer`).
        group: String,
        /// The controller level, a loss of effectiveness of every member.
        level: f64,
        /// The gain's name.
        name: String,
        /// What Theorem 3 reported.
        #[source]
        source: Box<fdi_observer::DesignFailure>,
    },
    /// `calibrate` could not set a channel's thresholds.
    #[error("campaign.observer.calibrate: {0}")]
    Calibration(String),
    /// The work estimated before anything is built exceeds a bound.
    #[error("{what}: {estimate} is more than the {limit} a campaign may take")]
    TooMuchWork {
        /// What was counted (flights, integration steps).
        what: &'static str,
        /// The estimate, with its factors.
        estimate: String,
        /// The bound.
        limit: String,
    },
    /// The design model or the plant could not be built (the message says which).
    #[error("{0}")]
    Model(String),
    /// The closed loop refused its parts.
    #[error("the closed loop: {0}")]
    Loop(#[from] FdiError),
    /// The closed loop of the bank could not be linearized at trim.
    #[error("the bank's closed loop at trim: {0}")]
    Spectrum(#[from] crate::spectrum::SpectrumError),
    /// A `[[campaign.axes]]` or `[[campaign.random]]` entry that cannot be used.
    #[error("campaign.{key}: path `{path}`{value}: {reason}")]
    KeyPath {
        /// `axes[i]` or `random[i]`.
        key: String,
        /// The entry's path.
        path: String,
        /// ` = <value>` for a value of an axis, else empty.
        value: String,
        /// Why not.
        reason: String,
    },
    /// An axis value the spec does not parse once set at its path.
    // The parse's message without its `in \`key\`` line: the path names the key, and an
    // error is one line.
    #[error("campaign.{key}: {path} = {value}: {}", .source.message().trim().replace('\n', " "))]
    AxisValue {
        /// `axes[i]`.
        key: String,
        /// The axis's path.
        path: String,
        /// The value.
        value: String,
        /// What the parse said.
        #[source]
        source: Box<toml::de::Error>,
    },
    /// An axis value the spec's checks refuse once set at its path.
    #[error("campaign.{key}: {path} = {value}: {source}")]
    AxisCheck {
        /// `axes[i]`.
        key: String,
        /// The axis's path.
        path: String,
        /// The value.
        value: String,
        /// What the check said.
        #[source]
        source: Box<FlightError>,
    },
    /// The flight of one combination of the grid axes could not be built.
    #[error("with {combination}: {source}")]
    Combination {
        /// `switching_delay = 2, ...`.
        combination: String,
        /// Why.
        #[source]
        source: Box<FlightError>,
    },
    /// A cell's axis values are not a combination of the grid.
    #[error("{combination} is not a combination of the campaign's grid axes")]
    NotInGrid {
        /// The values asked for.
        combination: String,
    },
    /// A fault template that cannot be flown, at its key path below `campaign.`.
    #[error("campaign.{path}: {source}")]
    Template {
        /// Key path (`faults[0].position`).
        path: String,
        /// What is wrong, with the numbers.
        #[source]
        source: TemplateError,
    },
}

/// [`crate::spectrum::bank_spectra`] of the actuated B747 about its trim, with difference
/// steps scaled to the thesis states' sizes (0.1 rad, 100 m/s, 1000 m), 0.1 rad for a surface
/// and 10 kN for an engine.
fn bank_spectra_at_trim(
    plant: &DeviationPlant<ActuatedB747>,
    bank: &[BankedGain],
) -> Result<Vec<crate::spectrum::GainSpectrum>, crate::spectrum::SpectrumError> {
    let thrust_unit = plant.plant.aircraft.engines.thrust_unit;
    let mut x_typical = b747_dynamics::trim::STATE_TYPICAL.to_vec();
    x_typical.extend([0.1; 4].into_iter().chain([1e4; 4]));
    let u_typical: Vec<f64> = [0.1; 4].into_iter().chain([1e4 / thrust_unit; 4]).collect();
    crate::spectrum::bank_spectra(plant, &x_typical, &u_typical, bank)
}

/// Everything a trial needs that does not change between trials.
pub struct SwitchingFlight {
    /// The spec, checked.
    pub spec: SwitchingCampaignSpec,
    /// The failing actuator's input index (0-based) in the design model.
    pub actuator_index: usize,
    /// The design model's input names (what a template's `input` names).
    input_names: Vec<String>,
    /// The nominal LQR first, then one Theorem 2 gain per design level (`u = K x` on the ten
    /// thesis states, deviations from trim).
    pub bank: Vec<BankedGain>,
    /// The same gains as the loop's bank (checked once), then the group gains.
    controllers: ControllerBank,
    observer: Option<Observer>,
    /// What `[campaign.observer] calibrate` set (none without it).
    pub calibration: Option<ObserverCalibration>,
    /// The observer the servo loop's cells fly, its thresholds calibrated on fault-free
    /// flights of the servo loop (none without `calibrate` and `[campaign.allocated]`: then
    /// they fly `observer`). Why apart: the servo's engagement and integrators move the
    /// effectors otherwise than the bank's gain, and thresholds set on the bank's flights
    /// alarmed before the onset in 30 of 50 servo flights of
    /// `recover_stabilizer_runaway_observed` (1 of 50 of the bank's).
    servo_observer: Option<Observer>,
    /// What the servo loop's calibration set.
    pub servo_calibration: Option<ObserverCalibration>,
    plant: DeviationPlant<ActuatedB747>,
    /// The Appendix B uncertainty model, for [`PlantKind::LinearUncertain`].
    uncertain: Option<NormBoundedModel>,
    /// Thesis states at trim (absolute).
    pub x_trim: Vec<f64>,
    /// Inputs at trim (absolute: rad, engine input units); zeros for the linear plant.
    pub u_trim: Vec<f64>,
    /// The linearized closed loop of the flown plant with each gain of the bank at trim
    /// (for the uncertain linear plant: at Δ = 0), in bank order.
    pub spectra: Vec<crate::spectrum::GainSpectrum>,
    /// `[[campaign.random]]`, checked.
    random: Vec<crate::axes::RandomDraw>,
    /// The other combinations of the non-profile grid axes (this flight flies the first).
    pub(crate) grid: Option<Box<crate::axes::Grid>>,
    /// The recoverability of each distinct fault set flown, at this flight's condition, on
    /// the nonlinear aircraft (none for the linear plant, which has no trim of its own).
    recovery: Option<crate::recovery::RecoveryCache>,
    /// The damaged aircraft of `[campaign.damage]`, flown from each flight's damage onset.
    damaged: Option<Aircraft>,
    /// The LQI on the allocated loop, with `[campaign.allocated]`.
    pub servo: Option<crate::allocated::ServoDesign>,
    /// The servo design on the damaged aircraft per fault level, with `[campaign.damage]`
    /// and a variant that hears of isolations (the same design for levels with the same
    /// faults).
    pub damaged_servo: Vec<(f64, std::sync::Arc<crate::allocated::DamagedServo>)>,
    /// `[campaign.sensors] surface_positions`: the effector position sensors of every flight.
    surface: Option<fdi_observer::SurfaceMonitor>,
}

/// One sample of a flight, for figures (Figures 5.5 and 5.6).
#[derive(Debug, Clone, Copy)]
pub struct FlightSample<'a> {
    /// Time since the start, s.
    pub t: f64,
    /// Thesis states, absolute.
    pub x: &'a [f64],
    /// Their derivatives (what Table 5.1's averages are taken of).
    pub xdot: &'a [f64],
    /// The inputs the plant received after the faults, deviations from trim.
    pub u_applied: &'a [f64],
    /// Index in the bank of the controller flying.
    pub controller: usize,
    /// Normal load factor, g.
    pub load_factor: f64,
    /// The observer's filtered residuals, one per monitored actuator (empty for the oracle).
    pub residual_filtered: &'a [f64],
}

impl SwitchingFlight {
    /// The servo designs on the damaged aircraft, each once (empty without one).
    pub fn damaged_servo_reports(&self) -> Vec<crate::allocated::DamagedServoReport> {
        let mut out: Vec<&std::sync::Arc<crate::allocated::DamagedServo>> = Vec::new();
        for (_, d) in &self.damaged_servo {
            if !out.iter().any(|o| std::sync::Arc::ptr_eq(o, d)) {
                out.push(d);
            }
        }
        out.into_iter().map(|d| d.report.clone()).collect()
    }

    /// `[campaign.observer] sensor_isolation`: the residual bank's design figures
    /// (structure matrix, J1, J2, smallest detectable faults), Theorem 1's channels
    /// included; none without the key.
    pub fn observer_design(&self) -> Option<fdi_observer::IsolationReport> {
        self.observer
            .as_ref()
            .and_then(|o| o.isolator.as_ref())
            .map(|iso| iso.report().clone())
    }

    /// Trims the aircraft and designs the bank; checks the spec's numbers first.
    ///
    /// The trim, the bank and the observer are computed in the CARE solver's reference
    /// arithmetic whatever `RICCATI_SIMD` asks ([`riccati::with_reference_arithmetic`]): the
    /// plan hashes the gains to the bit, and shards flown on CPUs with and without AVX-512
    /// must plan the same campaign.
    pub fn new(spec: SwitchingCampaignSpec) -> Result<Self, FlightError> {
        riccati::with_reference_arithmetic(|| {
            Self::new_in_reference_arithmetic(spec, Calibrate::Now)
        })
    }

    /// [`SwitchingFlight::new`] of one grid combination, its calibration left to the grid
    /// (which flies it once per [`SwitchingFlight::calibration_key`]).
    pub(crate) fn new_uncalibrated(spec: SwitchingCampaignSpec) -> Result<Self, FlightError> {
        riccati::with_reference_arithmetic(|| {
            Self::new_in_reference_arithmetic(spec, Calibrate::Later)
        })
    }

    fn new_in_reference_arithmetic(
        spec: SwitchingCampaignSpec,
        calibrate: Calibrate,
    ) -> Result<Self, FlightError> {
        let spec = crate::axes::with_profile_levels(spec)?;
        if !spec.axes.is_empty() && !crate::axes::has_grid(&spec) {
            // The profile's two axes alone: their checks are those of a grid's axes.
            crate::axes::combinations(&spec)?;
        }
        if crate::axes::has_grid(&spec) {
            return crate::axes::build_grid(spec);
        }
        let design_model = spec
            .design_model
            .unwrap_or(DesignModel::for_plant(spec.plant));
        let model = LinearModel::from_toml_str(design_model.toml())
            .map_err(|e| FlightError::Model(e.to_string()))?;
        let actuator_index = model
            .input_index(&spec.actuator)
            .ok_or_else(|| FlightError::UnknownActuator(spec.actuator.clone()))?;
        check_spec(&spec)?;
        let random = crate::axes::random_draws(&spec)?;
        let input_names: Vec<String> = model.inputs.iter().map(|i| i.name.clone()).collect();
        let drawn: Vec<_> = random
            .iter()
            .map(|d| (&d.target, d.param.clone()))
            .collect();
        let (faults, sensor_faults) = crate::axes::templates_with_random(&spec, &drawn);
        crate::templates::check_templates(
            &faults,
            &sensor_faults,
            spec.level_parameter.as_deref(),
            &spec.fault_levels,
            &input_names,
            spec.flight.duration,
        )
        .map_err(|(path, source)| FlightError::Template { path, source })?;
        // A drawn fault time is the default onset of no fixed value.
        let fault_time_drawn = random
            .iter()
            .any(|d| d.target == crate::axes::Target::FaultTime);
        crate::templates::check_distinct_onsets(
            &faults,
            spec.level_parameter.as_deref(),
            &spec.fault_levels,
            (!fault_time_drawn).then_some(spec.flight.fault_time),
        )
        .map_err(|(path, source)| FlightError::Template { path, source })?;
        let ac = Aircraft::b747();
        let request = TrimRequest::new(
            &ac,
            spec.flight.speed,
            spec.flight.altitude,
            spec.flight.gamma_deg * DEG,
        );
        let point = trim(&ac, &request).map_err(|source| FlightError::Trim {
            speed: spec.flight.speed,
            altitude: spec.flight.altitude,
            source,
        })?;
        let damaged = match &spec.damage {
            Some(d) => Some(
                d.damaged(&ac, None, "campaign.damage")
                    .map_err(|e| FlightError::Damage(e.to_string()))?,
            ),
            None => None,
        };
        // A damaged flight could be saved if the damaged aircraft has a trim.
        let recovery = match spec.plant {
            PlantKind::NonlinearB747 => Some(crate::recovery::RecoveryCache::new(
                damaged.clone().unwrap_or_else(|| ac.clone()),
                spec.flight.speed,
                spec.flight.altitude,
                spec.flight.gamma_deg * DEG,
            )),
            PlantKind::LinearUncertain => None,
        };
        let actuated = ActuatedB747::new(ac);
        let full_trim = actuated.steady_state(&point.x, &point.u);
        let surface = match &spec.sensors {
            Some(s) => s.monitor(
                &actuated,
                &full_trim,
                &point.u,
                spec.flight.altitude,
                spec.flight.dt,
            )?,
            None => None,
        };
        let plant = DeviationPlant::new(actuated, full_trim, point.u.to_vec())
            .map_err(|e| FlightError::Model(e.to_string()))?;
        let q = Mat::from_fn(10, 10, |i, j| if i == j { spec.q_diag[i] } else { 0.0 });
        let r = Mat::from_fn(8, 8, |i, j| if i == j { spec.r_diag[i] } else { 0.0 });
        let design_error = |e: fdi_observer::FdiError| match e {
            fdi_observer::FdiError::Design { name, source } => FlightError::Design {
                name,
                source: *source,
            },
            other => FlightError::Model(other.to_string()),
        };
        let (a0, b0) = (model.a.as_ref(), model.b.as_ref());
        let mut bank = Vec::with_capacity(spec.controller_levels.len() + 1);
        bank.push(nominal_gain("nominal", a0, b0, q.as_ref(), r.as_ref()).map_err(design_error)?);
        for &level in &spec.controller_levels {
            let name = gain_name(&spec.actuator, level);
            let fault =
                ActuatorFault::new(actuator_index, level).map_err(|e| FlightError::Design {
                    name: name.clone(),
                    source: e.into(),
                })?;
            // Refused when Theorem 2's sweep does not verify it.
            let gain = reconfigurable_gain(
                &name,
                a0,
                b0,
                q.as_ref(),
                r.as_ref(),
                &[fault],
                &riccati::SweepOptions::default(),
            )
            .map_err(design_error)?;
            bank.push(gain);
        }
        // The linear plant is the thesis's model as printed, whatever the bank is designed on.
        let uncertain = match spec.plant {
            PlantKind::NonlinearB747 => None,
            PlantKind::LinearUncertain => {
                let printed =
                    LinearModel::from_toml_str(b747_dynamics::calibration::APPENDIX_B_TOML)
                        .map_err(|e| FlightError::Model(e.to_string()))?;
                Some(
                    NormBoundedModel::from_linear_model(&printed)
                        .map_err(|e| FlightError::Model(e.to_string()))?,
                )
            }
        };
        // The linear model is in deviations already: its inputs have no trim offset.
        let u_trim = match spec.plant {
            PlantKind::NonlinearB747 => point.u.to_vec(),
            PlantKind::LinearUncertain => vec![0.0; point.u.len()],
        };
        let mut observer = match spec.fdi {
            FdiMode::Oracle => None,
            FdiMode::Observer => Some(observer(&spec, &model)?),
        };
        if let Some((cfg, _)) = observer.as_ref().and_then(|o| o.active.as_ref()) {
            check_probe_travel(
                cfg,
                &plant.plant.aircraft,
                &point.u,
                spec.flight.altitude,
                &input_names,
            )?;
        }
        let mut loop_gains = bank.clone();
        if let Some(o) = observer.as_mut() {
            if spec.observer.as_ref().is_some_and(|s| s.group_gains) {
                o.group_gains = group_gains(&spec, &model, o, &q, &r, &mut loop_gains)?;
            }
            o.gain_names = loop_gains.iter().map(|g| g.name.clone()).collect();
        }
        let controllers = ControllerBank::new(loop_gains, N_STATES, plant.input_dim())?;
        let servo = match &spec.allocated {
            None => None,
            Some(a) => {
                let limits = crate::allocated::EffectorLimits::b747(
                    &plant.plant.aircraft,
                    &point.u,
                    spec.flight.altitude,
                );
                Some(crate::allocated::ServoDesign::new(
                    &model,
                    &spec.q_diag,
                    a,
                    &limits,
                    spec.flight.dt,
                )?)
            }
        };
        // The design on the damaged aircraft, for the variants that hear of isolations.
        let damaged_servo = match (&spec.allocated, &servo, &damaged) {
            (Some(a), Some(intact), Some(ac))
                if a.damaged.redesign()
                    && a.allocation
                        .iter()
                        .any(|m| *m != crate::allocated::AllocationMode::Passive) =>
            {
                let mut designs: Vec<(f64, std::sync::Arc<crate::allocated::DamagedServo>)> =
                    Vec::new();
                let mut by_set: Vec<(String, std::sync::Arc<crate::allocated::DamagedServo>)> =
                    Vec::new();
                for (level, set) in damage_fault_sets(&spec, &faults, &input_names, actuator_index)?
                {
                    if set.is_empty() {
                        continue;
                    }
                    let key = format!("{set:?}");
                    let d = match by_set.iter().find(|(k, _)| *k == key) {
                        Some((_, d)) => d.clone(),
                        None => {
                            let d = std::sync::Arc::new(crate::allocated::DamagedServo::new(
                                ac,
                                &set,
                                (
                                    spec.flight.speed,
                                    spec.flight.altitude,
                                    spec.flight.gamma_deg * DEG,
                                ),
                                &point.x,
                                &point.u,
                                &spec.q_diag,
                                a,
                                intact,
                                spec.flight.dt,
                            )?);
                            by_set.push((key, d.clone()));
                            d
                        }
                    };
                    designs.push((level, d));
                }
                designs
            }
            _ => Vec::new(),
        };
        let spectra = match &uncertain {
            None => bank_spectra_at_trim(&plant, &bank)?,
            Some(m) => {
                let nominal = LinearModel::new(
                    model.states.clone(),
                    model.inputs.clone(),
                    m.a0().to_owned(),
                    m.b0().to_owned(),
                )
                .map_err(|e| FlightError::Model(e.to_string()))?;
                let n = nominal.n_states();
                crate::spectrum::bank_spectra(
                    &nominal,
                    &vec![1.0; n],
                    &vec![1.0; nominal.n_inputs()],
                    &bank,
                )?
            }
        };
        let flight = Self {
            spec,
            actuator_index,
            input_names,
            bank,
            controllers,
            observer,
            calibration: None,
            servo_observer: None,
            servo_calibration: None,
            plant,
            uncertain,
            x_trim: point.x.to_vec(),
            u_trim,
            spectra,
            random,
            grid: None,
            recovery,
            damaged,
            servo,
            damaged_servo,
            surface,
        };
        crate::axes::cells(&flight)?;
        match calibrate {
            Calibrate::Now => flight.calibrated(),
            Calibrate::Later => Ok(flight),
        }
    }

    /// `[campaign.observer] calibrate`: flies the fault-free flights and scales each
    /// channel's thresholds (identity without it).
    fn calibrated(self) -> Result<Self, FlightError> {
        match self.calibration_peaks()? {
            Some(peaks) => self.with_calibration(&peaks),
            None => Ok(self),
        }
    }

    /// What the calibration flights depend on, as text: the spec without its faults, its
    /// grid axes and the quantile and margin the peaks are read with (the calibration flies
    /// no fault, and the peaks do not depend on how they are read). Grid combinations with
    /// the same key share one set of calibration flights.
    pub(crate) fn calibration_key(spec: &SwitchingCampaignSpec) -> Option<String> {
        spec.observer.as_ref()?.calibrate.as_ref()?;
        let mut s = spec.clone();
        s.faults.clear();
        s.sensor_faults.clear();
        s.axes.clear();
        s.level_parameter = None;
        s.fault_levels.clear();
        if let Some(c) = s.observer.as_mut().and_then(|o| o.calibrate.as_mut()) {
            c.quantile = 0.0;
            c.margin = 0.0;
        }
        serde_json::to_string(&s).ok()
    }

    /// `[campaign.observer] calibrate`, its keys checked (none without it).
    fn checked_calibration(
        &self,
    ) -> Result<Option<fdi_observer::simulation::spec::CalibrateSpec>, FlightError> {
        let cal = self
            .spec
            .observer
            .as_ref()
            .and_then(|o| o.calibrate.clone());
        if let Some(c) = &cal {
            check_calibration(c)?;
        }
        Ok(cal)
    }

    /// The calibration flights' peak ratios, per flight and channel (none without
    /// `calibrate`): the bank's nominal gain's flights, and the servo loop's when the
    /// campaign flies it.
    pub(crate) fn calibration_peaks(&self) -> Result<Option<CalibrationPeaks>, FlightError> {
        self.calibration_peaks_in(crate::calibration_store::store().as_ref())
    }

    /// [`SwitchingFlight::calibration_peaks`] read from `store` when it has these very
    /// flights (the same bits, `crate::calibration_store`), else flown and written to it.
    pub(crate) fn calibration_peaks_in(
        &self,
        store: Option<&crate::calibration_store::CalibrationStore>,
    ) -> Result<Option<CalibrationPeaks>, FlightError> {
        let Some(cal) = self.checked_calibration()? else {
            return Ok(None);
        };
        let stored = store.and_then(|store| Some((store, Self::calibration_key(&self.spec)?)));
        if let Some(peaks) = stored.as_ref().and_then(|(store, key)| store.load(key)) {
            return Ok(Some(peaks));
        }
        let bank = self.fault_free_peaks(&self.bank[0].name, cal.flights)?;
        let servo = match self.servo_calibration_controller() {
            Some(name) => Some(self.fault_free_peaks(name, cal.flights)?),
            None => None,
        };
        let peaks = CalibrationPeaks { bank, servo };
        if let Some((store, key)) = &stored {
            store.save(key, &peaks);
        }
        Ok(Some(peaks))
    }

    /// The servo variant the servo loop's calibration flies: the first of
    /// `[campaign.allocated] allocation` (none without the servo loop or an observer).
    fn servo_calibration_controller(&self) -> Option<&'static str> {
        self.observer.as_ref()?;
        self.servo.as_ref()?;
        let modes = &self.spec.allocated.as_ref()?.allocation;
        modes.first().map(|m| m.controller_name())
    }

    /// `flights` fault-free flights of `controller`'s cell on the calibration streams, with
    /// the thresholds as they are: each flight's peak ratio per channel.
    fn fault_free_peaks(
        &self,
        controller: &str,
        flights: u64,
    ) -> Result<Vec<Vec<f64>>, FlightError> {
        use rayon::prelude::*;
        let cell = Cell::new(0.0, controller.to_string());
        let seed = self.spec.seed;
        // In order whatever the threads: the calibration is a function of the seed.
        (0..flights)
            .into_par_iter()
            .map(|i| {
                let mut rng = trial_rng(seed, CALIBRATION_STREAM + i);
                self.fly_inner(&cell, &mut rng, &BTreeMap::new(), &mut |_| {}, Faults::None)
                    .map(|(_, p)| p)
            })
            .collect::<Vec<_>>()
            // In order: the error is the first failing flight's, whatever the threads did.
            .into_iter()
            .collect()
    }

    /// Scales each channel's thresholds from the calibration flights' `peaks`: the bank's
    /// observer from the bank's flights, the servo cells' own copy (of the thresholds as
    /// they were) from the servo's.
    pub(crate) fn with_calibration(
        mut self,
        peaks: &CalibrationPeaks,
    ) -> Result<Self, FlightError> {
        let Some(cal) = self.checked_calibration()? else {
            return Ok(self);
        };
        let Some(o) = self.observer.as_ref() else {
            return Err(FlightError::Calibration("needs fdi = \"observer\"".into()));
        };
        if let (Some(servo_peaks), Some(name)) = (&peaks.servo, self.servo_calibration_controller())
        {
            let mut servo = o.clone();
            let channels = scale_thresholds(&mut servo, &cal, servo_peaks, Some(name))?;
            self.servo_calibration = Some(ObserverCalibration {
                controller: Some(name.to_string()),
                flights: cal.flights,
                quantile: cal.quantile,
                margin: cal.margin,
                first_stream: CALIBRATION_STREAM,
                channels,
            });
            self.servo_observer = Some(servo);
        }
        let o = self
            .observer
            .as_mut()
            .ok_or_else(|| FlightError::Calibration("needs fdi = \"observer\"".into()))?;
        let channels = scale_thresholds(o, &cal, &peaks.bank, None)?;
        self.calibration = Some(ObserverCalibration {
            controller: None,
            flights: cal.flights,
            quantile: cal.quantile,
            margin: cal.margin,
            first_stream: CALIBRATION_STREAM,
            channels,
        });
        Ok(self)
    }

    /// Every controller a cell may name: the bank's gains, then the servo's variants.
    pub fn controller_names(&self) -> Vec<String> {
        let servo = self
            .spec
            .allocated
            .iter()
            .flat_map(|a| a.allocation.iter().map(|m| m.controller_name().to_string()));
        self.bank
            .iter()
            .map(|g| g.name.clone())
            .chain(servo)
            .collect()
    }

    /// The servo variant a controller name flies, with its index in
    /// [`SwitchingFlight::controller_names`] (`None` for a gain of the bank).
    fn servo_variant(&self, name: &str) -> Option<(usize, crate::allocated::AllocationMode)> {
        let a = self.spec.allocated.as_ref()?;
        a.allocation
            .iter()
            .position(|m| m.controller_name() == name)
            .map(|i| (self.bank.len() + i, a.allocation[i]))
    }

    /// The same flights `factor` times as long: the trim, the bank, the observer and its
    /// calibrated thresholds as they are, every grid combination's `flight.duration`
    /// multiplied by `factor` (checked as a spec's is). For asking whether a verdict depends
    /// on how long a flight is flown, with nothing else changed (a spec with a longer
    /// duration would also calibrate its thresholds on longer flights).
    pub fn flown_longer(mut self, factor: f64) -> Result<Self, FlightError> {
        fn lengthen(spec: &mut SwitchingCampaignSpec, factor: f64) -> Result<(), FlightError> {
            spec.flight.duration *= factor;
            check_spec(spec)
        }
        if !(factor.is_finite() && factor >= 1.0) {
            return Err(FlightError::Invalid {
                what: "flown_longer factor".into(),
                value: factor,
                reason: "must be finite and >= 1",
            });
        }
        lengthen(&mut self.spec, factor)?;
        if let Some(grid) = self.grid.as_mut() {
            for f in &mut grid.flights {
                lengthen(&mut f.spec, factor)?;
            }
            grid.spec.flight.duration *= factor;
            estimate_work(&grid.spec)?;
        }
        Ok(self)
    }

    /// The model the bank was designed on.
    pub fn design_model(&self) -> DesignModel {
        self.spec
            .design_model
            .unwrap_or(DesignModel::for_plant(self.spec.plant))
    }

    /// The cells of the campaign: every fault level with every controller of the bank, and
    /// the experiment that decides each trial (the whole spec after defaults, which aircraft
    /// and model data, the trim point, every gain of the bank) with the ranges of the drawn
    /// values, so that records of another experiment are never resumed or merged.
    pub fn plan(&self, name: &str) -> CampaignPlan {
        // `new` built the cells once already: they cannot fail here.
        let cells = crate::axes::cells(self).unwrap_or_default();
        let rows = |k: &Mat<f64>| -> Vec<Vec<f64>> {
            (0..k.nrows())
                .map(|i| (0..k.ncols()).map(|j| k[(i, j)]).collect())
                .collect()
        };
        let bank: Vec<serde_json::Value> = self
            .bank
            .iter()
            .map(|g| serde_json::json!({ "name": g.name, "k": rows(&g.k) }))
            .collect();
        let mut spec = self.grid.as_ref().map_or(&self.spec, |g| &g.spec).clone();
        spec.search = None;
        spec.rare_event = None;
        let mut experiment = serde_json::json!({
            "spec": spec,
            "design_model_fnv1a": text_fingerprint(self.design_model().toml()),
            "aircraft_data_fnv1a": text_fingerprint(b747_dynamics::data::B747_TOML),
            "trim": { "x": self.x_trim, "u": self.u_trim },
            "bank": bank,
        });
        // The servo gain decides its cells' trials (absent without it, so that other
        // campaigns keep their fingerprints).
        if let (Some(servo), Some(map)) = (&self.servo, experiment.as_object_mut()) {
            map.insert("servo".into(), serde_json::json!({ "k": rows(&servo.k) }));
        }
        // So does the design on the damaged aircraft (absent without one).
        if let (false, Some(map)) = (self.damaged_servo.is_empty(), experiment.as_object_mut()) {
            let designs: Vec<serde_json::Value> = self
                .damaged_servo
                .iter()
                .map(|(level, d)| {
                    serde_json::json!({
                        "level": level,
                        "k": rows(&d.design.k),
                        "x_offset": d.x_offset,
                        "u_offset": d.u_offset,
                    })
                })
                .collect();
            map.insert("damaged_servo".into(), serde_json::Value::Array(designs));
        }
        // The calibrated thresholds decide every trial's FDI: part of the experiment (absent
        // without a calibration, so that other campaigns keep their fingerprints).
        for (key, c) in [
            ("observer_calibration", &self.calibration),
            ("servo_observer_calibration", &self.servo_calibration),
        ] {
            if let (Some(c), Some(map)) = (c, experiment.as_object_mut()) {
                map.insert(key.into(), serde_json::to_value(c).unwrap_or_default());
            }
        }
        let mut drawn_ranges = self.drawn_ranges();
        let mut optional_drawn = std::collections::BTreeSet::new();
        if let Some(g) = &self.grid {
            // Each other combination's own experiment (its resolved spec, trim and bank), and
            // the hull of every combination's intervals.
            let others: Vec<serde_json::Value> =
                g.flights.iter().map(|f| f.plan(name).experiment).collect();
            experiment["combinations"] = serde_json::json!(g.combinations);
            experiment["other_combinations"] = serde_json::Value::Array(others);
            let mut optional = std::collections::BTreeSet::new();
            for f in &g.flights {
                let theirs = f.drawn_ranges();
                optional.extend(
                    drawn_ranges
                        .keys()
                        .filter(|k| !theirs.contains_key(*k))
                        .cloned(),
                );
                for (k, [lo, hi]) in theirs {
                    if !drawn_ranges.contains_key(&k) {
                        // Drawn by this combination, not by the first.
                        optional.insert(k.clone());
                    }
                    let r = drawn_ranges.entry(k).or_insert([lo, hi]);
                    *r = [r[0].min(lo), r[1].max(hi)];
                }
            }
            optional_drawn = optional;
        }
        let mut plan = CampaignPlan::new(name, self.spec.seed, cells, self.spec.trials_per_cell);
        plan.experiment = experiment;
        plan.drawn_ranges = drawn_ranges;
        plan.optional_drawn = optional_drawn;
        plan
    }

    /// What [`SwitchingFlight::fly`] draws, and the interval each value lies in.
    fn drawn_ranges(&self) -> BTreeMap<String, [f64; 2]> {
        use crate::axes::{range_of, Target};
        let spec = &self.spec;
        let mut ranges = crate::axes::random_ranges(&self.random);
        for (i, &half) in spec.initial_deviation.iter().enumerate() {
            // With random parameters a zero half-width records nothing.
            if self.random.is_empty() || half > 0.0 {
                ranges.insert(format!("x0_{}", state::NAMES[i]), [-half, half]);
            }
        }
        let [td_min, td_max] =
            range_of(&self.random, &Target::DetectionDelay).unwrap_or(spec.detection_delay);
        let [sd_min, sd_max] =
            range_of(&self.random, &Target::SwitchingDelay).unwrap_or([spec.switching_delay; 2]);
        let fault_time =
            range_of(&self.random, &Target::FaultTime).unwrap_or([spec.flight.fault_time; 2]);
        let drawn: Vec<_> = self
            .random
            .iter()
            .map(|d| (&d.target, d.param.clone()))
            .collect();
        let (faults, sensor_faults) = crate::axes::templates_with_random(spec, &drawn);
        let template_ranges = |t: f64| {
            crate::templates::ranges(
                &faults,
                &sensor_faults,
                spec.level_parameter.as_deref(),
                &spec.fault_levels,
                t,
            )
        };
        // A drawn fault time is a template's default onset: the hull of both ends.
        let mut templates = template_ranges(fault_time[0]);
        for (k, [lo, hi]) in template_ranges(fault_time[1]) {
            let r = templates.entry(k).or_insert([lo, hi]);
            *r = [r[0].min(lo), r[1].max(hi)];
        }
        // The first onset is the least of the templates' onsets: its range runs from the
        // least low end to the least high end.
        let onsets: Vec<[f64; 2]> = templates
            .iter()
            .filter(|(k, _)| k.ends_with(".start_time"))
            .map(|(_, r)| *r)
            .collect();
        let onset = if onsets.is_empty() {
            fault_time
        } else {
            [
                onsets.iter().map(|r| r[0]).fold(f64::INFINITY, f64::min),
                onsets.iter().map(|r| r[1]).fold(f64::INFINITY, f64::min),
            ]
        };
        if self.observer.is_none() {
            ranges.insert("detection_delay".into(), [td_min, td_max]);
            // Rounded additions are monotone: the ends bound every drawn switch time.
            ranges.insert(
                "switch_time".into(),
                [onset[0] + td_min + sd_min, onset[1] + td_max + sd_max],
            );
        }
        ranges.extend(templates);
        if let Some(d) = &spec.damage {
            use b747_dynamics::damage::DamageOnset;
            let r = match d.start_time {
                None => onset,
                Some(DamageOnset::Fixed(t)) => [t, t],
                Some(DamageOnset::Drawn { uniform }) => uniform,
            };
            ranges.insert("damage.start_time".into(), r);
        }
        ranges.insert("improper".into(), [0.0, 1.0]);
        ranges.insert(
            "switched_to".into(),
            [0.0, self.controller_names().len().saturating_sub(1) as f64],
        );
        if let Some(model) = &self.uncertain {
            ranges.insert("delta1_max_abs".into(), [0.0, 1.0]);
            ranges.insert("delta2_max_abs".into(), [0.0, 1.0]);
            if model.delta1().is_all_scalar() && model.delta2().is_all_scalar() {
                for (which, s) in [("delta1", model.delta1()), ("delta2", model.delta2())] {
                    for k in 1..=s.n_scalar_parameters() {
                        ranges.insert(format!("{which}_{k}"), [-1.0, 1.0]);
                    }
                }
            }
        }
        ranges
    }

    /// One trial of a cell: draws its uncertain parameters from `rng`, flies, judges.
    pub fn trial(&self, cell: &Cell, rng: &mut ChaCha8Rng) -> Result<TrialOutcome, String> {
        self.fly(cell, rng, &mut |_| {}).map_err(|e| e.to_string())
    }

    /// Flies one trial, showing every sample to `observe` (a figure keeps them; a campaign
    /// passes a closure that does nothing).
    pub fn fly(
        &self,
        cell: &Cell,
        rng: &mut ChaCha8Rng,
        observe: &mut dyn FnMut(&FlightSample<'_>),
    ) -> Result<TrialOutcome, FlightError> {
        self.fly_pinned(cell, rng, &BTreeMap::new(), observe)
    }

    /// [`SwitchingFlight::fly`] with some draws replaced by `pins` (by their name in
    /// `drawn`: `x0_<state>`, `detection_delay`). Every value is still drawn first, so the
    /// rest of the stream is the unpinned trial's.
    pub fn fly_pinned(
        &self,
        cell: &Cell,
        rng: &mut ChaCha8Rng,
        pins: &BTreeMap<String, f64>,
        observe: &mut dyn FnMut(&FlightSample<'_>),
    ) -> Result<TrialOutcome, FlightError> {
        self.fly_inner(cell, rng, pins, observe, Faults::Drawn)
            .map(|(o, _)| o)
    }

    /// [`SwitchingFlight::fly_pinned`], and the observer's peak residual ratios per channel
    /// (empty for the oracle), which a calibration sets the thresholds from.
    fn fly_inner(
        &self,
        cell: &Cell,
        rng: &mut ChaCha8Rng,
        pins: &BTreeMap<String, f64>,
        observe: &mut dyn FnMut(&FlightSample<'_>),
        flown: Faults,
    ) -> Result<(TrialOutcome, Vec<f64>), FlightError> {
        // A cell of another combination of the grid axes flies that combination's flight.
        let combination = crate::axes::flight_of(self, &cell.axes)?;
        if !std::ptr::eq(combination, self) {
            let own = Cell::new(cell.fault, cell.controller.clone());
            return combination.fly_inner(&own, rng, pins, observe, flown);
        }
        let spec = &self.spec;
        // A servo cell flies the allocated loop; the supervisor keeps the nominal gain.
        let servo = self.servo_variant(&cell.controller);
        let target = match servo {
            Some(_) => 0,
            None => self
                .bank
                .iter()
                .position(|g| g.name == cell.controller)
                .ok_or_else(|| FlightError::NotInBank {
                    name: cell.controller.clone(),
                })?,
        };
        // Draws, always in the same order so that a trial is a function of its stream.
        let mut drawn = BTreeMap::new();
        let mut x = vec![0.0; N_STATES];
        // The random parameters first: a file that draws the initial deviations and t_d
        // there (with zero half-widths and a point t_d) draws the shorthand's stream.
        let per = crate::axes::draw(&self.random, spec, rng, pins, &mut x, &mut drawn);
        let (switching_delay, fault_time) = (per.switching_delay, per.fault_time);
        for (i, half) in spec.initial_deviation.iter().enumerate() {
            // `check_spec` keeps the half-widths finite, so the width 2 h is finite too.
            let mut d = if *half > 0.0 {
                uniform(rng, -half, *half)?
            } else {
                0.0
            };
            let name = format!("x0_{}", state::NAMES[i]);
            if let Some(&v) = pins.get(&name) {
                d = v;
            }
            x[i] += d;
            if self.random.is_empty() || *half > 0.0 {
                drawn.insert(name, d);
            }
        }
        let [td_min, td_max] = spec.detection_delay;
        let mut detection_delay = match per.detection_delay {
            Some(v) => v,
            None if td_max > td_min => uniform(rng, td_min, td_max)?,
            None => td_min,
        };
        if let Some(&v) = pins.get("detection_delay") {
            detection_delay = v;
        }
        let improper_draw: f64 = rng.random();
        // Drawn in every cell (the stream stays the bank's), flown only by a bank cell.
        let improper = improper_draw < per.improper_switching_probability
            && self.bank.len() > 1
            && servo.is_none();
        let other: usize = rng.random_range(0..self.bank.len().max(2) - 1);
        let switched_to = if let Some((index, _)) = servo {
            index
        } else if improper {
            if other >= target {
                other + 1
            } else {
                other
            }
        } else {
            target
        };
        let inputs = self.plant.input_dim();
        // The templates draw after every draw of the thesis's flight, so that the shorthand
        // keeps its streams (and Figures 5.7 and 5.8 their records).
        let templated = if spec.has_templates() && flown == Faults::Drawn {
            let (faults, sensor_faults) = match &per.templates {
                Some((f, s)) => (&f[..], &s[..]),
                None => (&spec.faults[..], &spec.sensor_faults[..]),
            };
            let d = crate::templates::draw(
                faults,
                sensor_faults,
                spec.level_parameter.as_deref(),
                cell.fault,
                &self.input_names,
                fault_time,
                rng,
                pins,
            )
            .map_err(|(path, source)| FlightError::Template { path, source })?;
            Some(d)
        } else {
            None
        };
        let onset = templated
            .as_ref()
            .and_then(|d| d.first_onset())
            .unwrap_or(fault_time);
        let switch_time = onset + detection_delay + switching_delay;
        let scheduled = if let Some(d) = &templated {
            d.faults.clone()
        } else if cell.fault > 0.0 && flown == Faults::Drawn {
            vec![ScheduledFault {
                input: self.actuator_index,
                start_time: fault_time,
                kind: ActuatorFaultKind::LossOfEffectiveness { eps: cell.fault },
            }]
        } else {
            Vec::new()
        };
        // Could any controller have saved this flight: the trim of the aircraft with these
        // faults at their final values (one per distinct fault set, kept in the cache).
        let recovery = match &self.recovery {
            Some(cache) => Some(cache.get(&scheduled)?),
            None => None,
        };
        // What failed, by the names an isolation gives, and the kinds of fault, for the
        // FDI's record: actuators by input name, sensors as `sensor_<state>`.
        let failed = FailedParts::of(
            &scheduled,
            templated.as_ref().map_or(&[][..], |d| &d.sensor_faults[..]),
            &self.input_names,
        );
        let faults = if scheduled.is_empty() {
            FaultSequence::healthy(inputs)
        } else {
            FaultSequence::new(scheduled, inputs)?
        };
        // The airframe damage strikes at its own onset (by default with the flight's first
        // fault), drawn after every other draw of the flight so that campaigns without damage
        // keep their streams.
        let damaged_plant;
        let mut damage_onset = None;
        let plant: &DeviationPlant<ActuatedB747> = match (&self.damaged, &spec.damage) {
            (Some(ac), Some(d)) => {
                let mut t = match d.start_time {
                    None => onset,
                    Some(b747_dynamics::damage::DamageOnset::Fixed(t)) => t,
                    Some(b747_dynamics::damage::DamageOnset::Drawn { uniform: [a, b] }) => {
                        if b > a {
                            uniform(rng, a, b)?
                        } else {
                            a
                        }
                    }
                };
                if let Some(&v) = pins.get("damage.start_time") {
                    t = v;
                }
                drawn.insert("damage.start_time".to_string(), t);
                damage_onset = Some(t);
                damaged_plant = DeviationPlant {
                    plant: self.plant.plant.clone().with_damage(t, ac.clone()),
                    x_trim: self.plant.x_trim.clone(),
                    u_trim: self.plant.u_trim.clone(),
                };
                &damaged_plant
            }
            _ => &self.plant,
        };
        let stepper: Box<dyn Stepper + '_> = match &self.uncertain {
            None => Box::new(Rk4Stepper::new(plant, spec.flight.dt, 1)?),
            Some(model) => {
                let mut sample = model
                    .sample(rng)
                    .map_err(|e| FlightError::Model(e.to_string()))?;
                // An all-scalar Δ (Appendix B's) is a box of δ's: each is a drawn value that
                // a search or a replay may pin.
                if let (Some(mut d1), Some(mut d2)) = (
                    scalar_deltas(model.delta1(), &sample.delta1),
                    scalar_deltas(model.delta2(), &sample.delta2),
                ) {
                    let mut pinned = false;
                    for (which, d) in [("delta1", &mut d1), ("delta2", &mut d2)] {
                        for (k, v) in d.iter_mut().enumerate() {
                            let name = format!("{which}_{}", k + 1);
                            if let Some(&p) = pins.get(&name) {
                                *v = p;
                                pinned = true;
                            }
                            drawn.insert(name, *v);
                        }
                    }
                    if pinned {
                        let err = |e: lft_uncertainty::LftError| FlightError::Model(e.to_string());
                        sample.delta1 = model.delta1().scalar_delta(&d1).map_err(err)?;
                        sample.delta2 = model.delta2().scalar_delta(&d2).map_err(err)?;
                        (sample.a, sample.b) = model
                            .evaluate(sample.delta1.as_ref(), sample.delta2.as_ref())
                            .map_err(err)?;
                    }
                }
                drawn.insert("delta1_max_abs".to_string(), sample.delta1.norm_max());
                drawn.insert("delta2_max_abs".to_string(), sample.delta2.norm_max());
                Box::new(ZohStepper::new(
                    sample.a.as_ref(),
                    sample.b.as_ref(),
                    spec.flight.dt,
                )?)
            }
        };
        // The nonlinear plant carries actuator and engine states after the ten thesis states.
        x.resize(stepper.state_dim(), 0.0);
        let supervisor = SupervisorConfig {
            switching_delay,
            fixed_target: Some(target),
            improper: if improper {
                vec![ImproperSwitch {
                    switch_index: 0,
                    controller: switched_to,
                }]
            } else {
                Vec::new()
            },
            // A group isolation goes to the group's gain at the cell's level (the nominal
            // cell flies the nominal gain whatever is isolated).
            group_targets: match (&self.observer, target) {
                (Some(o), level @ 1..) => o
                    .group_gains
                    .iter()
                    .map(|(inputs, gains)| GroupTarget {
                        inputs: inputs.clone(),
                        controller: gains[level - 1],
                    })
                    .collect(),
                _ => Vec::new(),
            },
            ..SupervisorConfig::default()
        };
        let settings = LoopSettings {
            dt: spec.flight.dt,
            // Flown on past the nominal end until the judge settles the verdict.
            duration: spec.judge.extension.max_factor * spec.flight.duration,
            x0: x,
            // The judge stops a diverging flight; the loop stops only at a NaN.
            divergence_limit: f64::INFINITY,
            tracking: None,
            operating_point: None,
            input_limits: Vec::new(),
            // Faults act on the surface deflection the actuator is asked for (absolute), so
            // a loss of effectiveness scales the whole deflection, trim included.
            actuator_trim: self.u_trim.clone(),
        };
        // Sensor faults need sensors the gains read: all ten states, noise-free.
        let sensors = match &templated {
            Some(d) if !d.sensor_faults.is_empty() => {
                let c = Mat::<f64>::identity(N_STATES, N_STATES);
                Some(SensorModel::new(
                    c.as_ref(),
                    Vec::new(),
                    d.sensor_faults.clone(),
                )?)
            }
            _ => None,
        };
        // A servo cell flies the observer calibrated on the servo loop's flights.
        let observer = match (servo, &self.servo_observer) {
            (Some(_), Some(o)) => Some(o),
            _ => self.observer.as_ref(),
        };
        let mut cl = match observer {
            // The oracle FDI: the failed actuator found at t_F + t_d (the supervisor adds S_d).
            None => ClosedLoop::with_oracle(
                stepper,
                OracleFdi::new(
                    match (&templated, servo) {
                        // The servo's oracle allocator hears of every failed effector, each
                        // t_d after its own onset (two engines out are two isolations).
                        (Some(d), Some(_)) => servo_declarations(&d.faults, detection_delay),
                        _ => vec![Declaration {
                            input: self.actuator_index,
                            time: onset + detection_delay,
                            // A template's size is not a loss of effectiveness.
                            eps: templated.is_none().then_some(cell.fault),
                        }],
                    },
                    inputs,
                )?,
                self.controllers.clone(),
                supervisor,
                faults,
                settings,
            )
            .and_then(|cl| match &sensors {
                Some(s) => cl.with_oracle_sensors(s.clone()),
                None => Ok(cl),
            })?,
            Some(o) => ClosedLoop::new(
                stepper,
                sensors.clone().unwrap_or_else(|| o.sensors.clone()),
                o.residual.clone(),
                o.detector.clone(),
                self.controllers.clone(),
                supervisor,
                faults,
                settings,
            )
            .and_then(|cl| match &o.isolator {
                Some(iso) => cl.with_sensor_isolation(iso.clone()),
                None => Ok(cl),
            })
            .and_then(|cl| match &self.surface {
                Some(mon) => cl.with_surface_sensors(mon.clone()),
                None => Ok(cl),
            })
            .and_then(|cl| {
                if o.actuator_hold > 0.0 {
                    cl.with_actuator_hold(o.actuator_hold)
                } else {
                    Ok(cl)
                }
            })
            .and_then(|cl| {
                let probes = o
                    .active
                    .as_ref()
                    .map(|(cfg, _)| ActiveDiagnosis::new(cfg.clone()));
                cl.with_active_diagnosis(probes.transpose()?)
            })?,
        };
        // The same draws flown again without the probes (a calibration flight is not).
        let compare = flown == Faults::Drawn
            && self
                .observer
                .as_ref()
                .and_then(|o| o.active.as_ref())
                .is_some_and(|(_, compare)| *compare);
        let mut rng_unprobed = compare.then(|| rng.clone());
        // The variants that hear of isolations switch to the design on the damaged aircraft
        // when the damage is declared.
        let damaged_servo = match (servo, damage_onset) {
            (Some((_, mode)), Some(t)) if mode != crate::allocated::AllocationMode::Passive => self
                .damaged_servo
                .iter()
                .find(|(level, _)| *level == cell.fault)
                .map(|(_, d)| (d, t)),
            _ => None,
        };
        if let (Some((_, mode)), Some(design)) = (servo, &self.servo) {
            let law = design.law(mode, spec.flight.dt);
            cl = match damaged_servo {
                Some((d, onset)) => cl.with_law(Box::new(crate::allocated::DamageSwitch::new(
                    law,
                    d.law(mode, spec.flight.dt),
                    onset,
                    d.inputs.clone(),
                ))),
                None => cl.with_law(Box::new(law)),
            };
        }
        // The trend window is set by the slowest mode of the gain that flies last, at trim,
        // healthy or with its design fault (the servo's: of its design loop, and of the
        // damaged design's loop with the effectors' lags when it may take over).
        let slowest = match (servo, &self.servo) {
            (Some(_), Some(design)) => Some(damaged_servo.map_or(
                design.checked_max_real_part,
                |(d, _)| {
                    design
                        .checked_max_real_part
                        .max(d.report.checked_max_real_part)
                        .max(d.report.lagged_max_real_part)
                },
            )),
            _ => self.spectra.get(switched_to).map(|g| {
                g.designed_fault_max_real_part
                    .map_or(g.max_real_part, |f| f.max(g.max_real_part))
            }),
        };
        let mut judge = TrialJudge::new(spec.judge, spec.flight.duration)?;
        if let Some(rate) = slowest {
            judge = judge.with_slowest_rate(rate);
        }
        let mut judged = Judged {
            judge,
            x_trim: &self.x_trim,
            observe,
            absolute: [0.0; N_STATES],
            error: None,
            stop: false,
        };
        let outcome = cl.run(rng, &mut judged)?;
        let peaks = cl.detector().map_or_else(Vec::new, |d| {
            let mut p = vec![0.0; d.channel_inputs().count()];
            d.peak_ratios(&mut p);
            p
        });
        if let Some(e) = judged.error {
            return Err(e.into());
        }
        let mut judge = judged.judge;
        // A state that became NaN ends the loop before the sample: the judge sees it so.
        if let StopReason::Diverged { time, .. } = outcome.stop {
            judge.observe(time, &[f64::NAN; N_STATES], &[f64::NAN; N_STATES], f64::NAN)?;
        }
        let unprobed = match rng_unprobed.as_mut() {
            None => None,
            Some(rng2) => {
                let mut cl = cl.with_active_diagnosis(None)?;
                let mut judge = TrialJudge::new(spec.judge, spec.flight.duration)?;
                if let Some(rate) = slowest {
                    judge = judge.with_slowest_rate(rate);
                }
                let mut quiet = |_: &FlightSample<'_>| {};
                let mut judged = Judged {
                    judge,
                    x_trim: &self.x_trim,
                    observe: &mut quiet,
                    absolute: [0.0; N_STATES],
                    error: None,
                    stop: false,
                };
                let out2 = cl.run(rng2, &mut judged)?;
                if let Some(e) = judged.error {
                    return Err(e.into());
                }
                let mut judge = judged.judge;
                if let StopReason::Diverged { time, .. } = out2.stop {
                    judge.observe(time, &[f64::NAN; N_STATES], &[f64::NAN; N_STATES], f64::NAN)?;
                }
                Some(judge.verdict())
            }
        };
        // The observer finds the fault itself: the drawn delay is not flown (it is still
        // drawn, so that both modes give a trial the same initial condition).
        if self.observer.is_none() {
            drawn.insert("detection_delay".to_string(), detection_delay);
            drawn.insert("switch_time".to_string(), switch_time);
        }
        drawn.insert("improper".to_string(), if improper { 1.0 } else { 0.0 });
        drawn.insert("switched_to".to_string(), switched_to as f64);
        let faulty = match &templated {
            Some(d) => d.first_onset().is_some() && !failed.names.is_empty(),
            None => cell.fault > 0.0,
        };
        let verdict = judge.verdict();
        let fdi = self.observer.as_ref().map(|o| {
            let mut r = o.record(&outcome, onset, faulty, failed);
            if o.active.is_some() {
                r.probes = outcome.probes.iter().map(|p| p.start).collect();
                r.margin_without_probes = unprobed.as_ref().map(|v| v.margin);
                r.margin_term_without_probes = unprobed.as_ref().map(|v| v.margin_term.clone());
                r.margin_with_probes = unprobed.as_ref().map(|_| verdict.margin);
            }
            r
        });
        if let Some(d) = templated {
            drawn.extend(d.values);
        }
        Ok((
            TrialOutcome {
                verdict,
                drawn,
                fdi,
                recovery,
            },
            peaks,
        ))
    }
}

/// The final condition of each failed input: `(input, fault)`.
type FaultSet = Vec<(usize, ActuatorFaultKind)>;

/// The faults a flight of each fault level ends with, for the design on the damaged
/// aircraft: the templates' faults at their final values ([`crate::recovery::faults_at_end`]),
/// or the shorthand's loss of `actuator`. A template parameter drawn per flight would give
/// every flight another damaged model: refused, naming it.
fn damage_fault_sets(
    spec: &SwitchingCampaignSpec,
    templates: &[FaultTemplate],
    input_names: &[String],
    actuator: usize,
) -> Result<Vec<(f64, FaultSet)>, FlightError> {
    let one = [1.0];
    let levels = if spec.fault_levels.is_empty() {
        &one[..]
    } else {
        &spec.fault_levels[..]
    };
    if !spec.has_templates() {
        return Ok(levels
            .iter()
            .map(|&l| {
                let set = if l > 0.0 {
                    vec![(actuator, ActuatorFaultKind::LossOfEffectiveness { eps: l })]
                } else {
                    Vec::new()
                };
                (l, set)
            })
            .collect());
    }
    for (i, t) in templates.iter().enumerate() {
        if let Some((k, _)) = t
            .parameters
            .iter()
            .find(|(_, p)| matches!(p, crate::templates::Param::Drawn(_)))
        {
            return Err(FlightError::DamagedDesign(format!(
                "faults[{i}].{k} is drawn per flight: the design on the damaged aircraft needs the faults that come with the damage fixed (give a number, or redesign = false under [campaign.allocated.damaged])"
            )));
        }
    }
    let mut out = Vec::with_capacity(levels.len());
    for &level in levels {
        // Every parameter is a number: the stream draws only onsets, which do not matter.
        let mut rng = trial_rng(0, 0);
        let d = crate::templates::draw(
            templates,
            &[],
            spec.level_parameter.as_deref(),
            level,
            input_names,
            spec.flight.fault_time,
            &mut rng,
            &BTreeMap::new(),
        )
        .map_err(|(path, source)| FlightError::Template { path, source })?;
        out.push((level, crate::recovery::faults_at_end(&d.faults)));
    }
    Ok(out)
}

/// One declaration per failed input of `faults`, at its first onset plus `delay`.
fn servo_declarations(faults: &[ScheduledFault], delay: f64) -> Vec<Declaration> {
    let mut out: Vec<Declaration> = Vec::new();
    for f in faults {
        let time = f.start_time + delay;
        match out.iter_mut().find(|d| d.input == f.input) {
            Some(d) => d.time = d.time.min(time),
            None => out.push(Declaration {
                input: f.input,
                time,
                eps: None,
            }),
        }
    }
    out
}

/// Builds the observer of `spec.observer` on the design model: all ten states measured,
/// the residual generator and thresholds of the section.
fn observer(spec: &SwitchingCampaignSpec, model: &LinearModel) -> Result<Observer, FlightError> {
    let section = spec.observer.as_ref().ok_or_else(|| {
        FlightError::Observer(
            "fdi = \"observer\" needs a [campaign.observer] section (the keys of a simulation's [fdi]: alpha, channels, thresholds, ...)".into(),
        )
    })?;
    let (design, detector) =
        fdi_from(section, model, spec.flight.dt).map_err(FlightError::ObserverSection)?;
    let n = model.n_states();
    let c = Mat::<f64>::identity(n, n);
    let residual = ResidualGenerator::new(model.a.as_ref(), model.b.as_ref(), c.as_ref(), &design)?;
    let sensors = SensorModel::new(c.as_ref(), Vec::new(), Vec::new())?;
    // The campaigns' sensors are noise-free: the bank's figures carry no noise terms.
    let isolator = match fdi_observer::simulation::sensor_isolation_from(section, model, &[])
        .map_err(FlightError::ObserverSection)?
    {
        None => None,
        Some(d) => {
            let rows: Vec<(usize, Vec<f64>, f64)> = residual
                .residual_rows()
                .into_iter()
                .zip(&design.channels)
                .map(|(row, &ch)| {
                    (
                        ch,
                        row.iter().map(|v| v / design.alpha).collect(),
                        section
                            .channel_thresholds
                            .iter()
                            .find(|(k, _)| k.eq_ignore_ascii_case(&model.inputs[ch].name))
                            .map_or(&section.thresholds, |(_, v)| v)
                            .first()
                            .copied()
                            .unwrap_or(f64::NAN),
                    )
                })
                .collect();
            let inputs: Vec<String> = model.inputs.iter().map(|i| i.name.clone()).collect();
            let states: Vec<String> = model.states.iter().map(|s| s.name.clone()).collect();
            Some(fdi_observer::SensorIsolator::new(
                model.a.as_ref(),
                model.b.as_ref(),
                design.alpha,
                spec.flight.dt,
                &d,
                &rows,
                &inputs,
                &states,
            )?)
        }
    };
    let b = &model.b;
    let m = b.ncols();
    let column = |j: usize| (0..n).map(move |i| b[(i, j)]);
    let dot = |i: usize, j: usize| column(i).zip(column(j)).map(|(x, y)| x * y).sum::<f64>();
    // cond([b_i b_j]) of the unit columns (scale-free: the engine columns are 1e-10 of the
    // surfaces'), sqrt((1 + |cos|) / (1 - |cos|)) from the angle between them.
    let condition = |i: usize, j: usize| {
        let cos = (dot(i, j) / (dot(i, i) * dot(j, j)).sqrt()).abs().min(1.0);
        if cos < 1.0 {
            ((1.0 + cos) / (1.0 - cos)).sqrt()
        } else {
            f64::INFINITY
        }
    };
    let groups = (0..m)
        .map(|i| {
            (0..m)
                .filter(|&j| j == i || (dot(j, j) > 0.0 && condition(i, j) > GROUP_CONDITION))
                .collect()
        })
        .collect();
    Ok(Observer {
        sensors,
        residual,
        detector,
        groups,
        input_names: model.inputs.iter().map(|i| i.name.clone()).collect(),
        group_gains: Vec::new(),
        gain_names: Vec::new(),
        actuator_hold: fdi_observer::simulation::actuator_hold_from(section)
            .map_err(FlightError::ObserverSection)?,
        isolator,
        active: fdi_observer::simulation::active_from(section, model)
            .map_err(FlightError::ObserverSection)?
            .map(|cfg| {
                let compare = section
                    .active
                    .as_ref()
                    .and_then(|a| a.compare)
                    .unwrap_or(true);
                (cfg, compare)
            }),
    })
}

/// The probe's trim deflection plus or minus its amplitude must stay within the surface's
/// travel (Table A.1 on the healthy aircraft), or the excitation would be clipped by the
/// actuator and its size would not be what the key says.
fn check_probe_travel(
    cfg: &fdi_observer::ActiveDiagnosisConfig,
    ac: &Aircraft,
    u_trim: &[f64],
    altitude: f64,
    input_names: &[String],
) -> Result<(), FlightError> {
    let (lo, hi) = b747_dynamics::recover::input_limits(ac, cfg.input, altitude);
    let trim = u_trim.get(cfg.input).copied().unwrap_or(0.0);
    let room = (hi - trim).min(trim - lo);
    if cfg.amplitude > room {
        return Err(FlightError::Observer(format!(
            "active.amplitude_deg = {:.3}: the {} trims at {:.3} deg and travels {:.3}..{:.3} deg, so a probe may be at most {:.3} deg",
            cfg.amplitude.to_degrees(),
            input_names.get(cfg.input).map_or("surface", String::as_str),
            trim.to_degrees(),
            lo.to_degrees(),
            hi.to_degrees(),
            room.max(0.0).to_degrees()
        )));
    }
    Ok(())
}

/// `group_gains`: for each group of actuators a monitored channel belongs to (more than
/// one), a Theorem 3 gain tolerating the loss of every member at each controller level,
/// appended to `gains`; returns each group with its gains' indices. Refused, with Theorem
/// 3's numbers, when a level cannot be designed.
fn group_gains(
    spec: &SwitchingCampaignSpec,
    model: &LinearModel,
    o: &Observer,
    q: &Mat<f64>,
    r: &Mat<f64>,
    gains: &mut Vec<BankedGain>,
) -> Result<Vec<GroupGains>, FlightError> {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for input in o.detector.channel_inputs() {
        let g = &o.groups[input];
        if g.len() > 1 && !groups.contains(g) {
            groups.push(g.clone());
        }
    }
    let mut out = Vec::with_capacity(groups.len());
    for g in groups {
        let group = o.name(g[0]);
        let mut indices = Vec::with_capacity(spec.controller_levels.len());
        for &level in &spec.controller_levels {
            let name = g
                .iter()
                .map(|&i| format!("{}_{:.0}", o.input_names[i], level * 100.0))
                .collect::<Vec<_>>()
                .join("+");
            let faults = g
                .iter()
                .map(|&i| ActuatorFault::new(i, level))
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| FlightError::GroupDesign {
                    group: group.clone(),
                    level,
                    name: name.clone(),
                    source: Box::new(e.into()),
                })?;
            let gain = reconfigurable_gain(
                &name,
                model.a.as_ref(),
                model.b.as_ref(),
                q.as_ref(),
                r.as_ref(),
                &faults,
                &riccati::SweepOptions::default(),
            )
            .map_err(|e| match e {
                FdiError::Design { source, .. } => FlightError::GroupDesign {
                    group: group.clone(),
                    level,
                    name: name.clone(),
                    source,
                },
                other => FlightError::Loop(other),
            })?;
            indices.push(gains.len());
            gains.push(gain);
        }
        out.push((g, indices));
    }
    Ok(out)
}

impl Observer {
    /// The state a sensor verdict named (every state is measured, output `i` is state `i`).
    fn state_name(&self, output: usize) -> String {
        self.isolator
            .as_ref()
            .and_then(|iso| iso.report().faults.get(self.input_names.len() + output))
            .map_or_else(
                || format!("output {output}"),
                |f| f.trim_start_matches("sensor:").to_owned(),
            )
    }
    /// The actuator an isolation named, or its group (`elevator+stabilizer`).
    fn name(&self, input: usize) -> String {
        self.groups[input]
            .iter()
            .map(|&j| self.input_names[j].as_str())
            .collect::<Vec<_>>()
            .join("+")
    }

    /// Detection, isolation, false alarm and switch of one flown loop with a fault at
    /// `onset` (or none).
    fn record(
        &self,
        out: &SimulationOutcome,
        onset: f64,
        faulty: bool,
        failed: FailedParts,
    ) -> FdiRecord {
        let after = |t: f64| faulty && t >= onset - fdi_observer::supervisor::TIME_TOLERANCE;
        let detected = out.threshold_crossings.iter().find(|d| after(d.time));
        let isolated = out.verdicts.iter().find(|v| after(v.time));
        FdiRecord {
            fault_kind: failed.kind,
            failed: failed.names,
            detect_time: detected.map(|d| d.time),
            detection_delay: detected.map(|d| d.time - onset),
            isolate_time: isolated.map(|v| v.time),
            // A position residual names its own effector, not the group Theorem 1 gives.
            isolated: isolated.map(|v| {
                if out.position_verdicts.contains(v) {
                    self.input_names[v.input].clone()
                } else {
                    self.name(v.input)
                }
            }),
            isolated_sensor: out
                .sensor_verdicts
                .iter()
                .find(|v| after(v.time))
                .and_then(|v| self.isolator.as_ref().map(|_| self.state_name(v.output))),
            sensor_isolate_time: out
                .sensor_verdicts
                .iter()
                .find(|v| after(v.time))
                .map(|v| v.time),
            sensor_false_alarm: out.sensor_verdicts.iter().any(|v| !after(v.time)),
            false_alarm: out.threshold_crossings.iter().any(|d| !after(d.time)),
            switch_time: out.switches.first().map(|s| s.time),
            // Only with group gains, so that the records of a campaign without them stay.
            switched_to: if self.group_gains.is_empty() {
                None
            } else {
                out.switches
                    .first()
                    .and_then(|s| self.gain_names.get(s.to).cloned())
            },
            group_switch: out.switches.first().is_some_and(|s| {
                self.group_gains
                    .iter()
                    .any(|(_, gains)| gains.contains(&s.to))
            }),
            probes: Vec::new(),
            margin_with_probes: None,
            margin_without_probes: None,
            margin_term_without_probes: None,
        }
    }
}

/// The bounds of `[campaign.observer] calibrate`'s keys.
fn check_calibration(
    cal: &fdi_observer::simulation::spec::CalibrateSpec,
) -> Result<(), FlightError> {
    if cal.flights == 0 || cal.flights > 100_000 {
        return Err(FlightError::Calibration(format!(
            "flights = {}: must be in [1, 100000]",
            cal.flights
        )));
    }
    if !(cal.quantile > 0.0 && cal.quantile <= 1.0) {
        return Err(FlightError::Calibration(format!(
            "quantile = {}: must be in (0, 1]",
            cal.quantile
        )));
    }
    if !(cal.margin.is_finite() && cal.margin >= 0.0) {
        return Err(FlightError::Calibration(format!(
            "margin = {}: must be finite and >= 0",
            cal.margin
        )));
    }
    Ok(())
}

/// Whether [`SwitchingFlight::new`] flies the calibration itself, or leaves it to a grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Calibrate {
    Now,
    Later,
}

/// Whether a flight flies its drawn faults, or none (a calibration flight: the thresholds
/// are set on fault-free flights whatever the templates say).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Faults {
    Drawn,
    None,
}

/// What a flight's faults break, as its FDI record names them.
struct FailedParts {
    /// Each failed actuator by input name, each failed sensor as `sensor_<state>`, in the
    /// order of the schedule, each once.
    names: Vec<String>,
    /// The distinct fault kinds, `+`-joined in that order (a sensor's as `sensor_<kind>`);
    /// none for a fault-free flight.
    kind: Option<String>,
}

impl FailedParts {
    fn of(
        faults: &[ScheduledFault],
        sensor_faults: &[fdi_observer::SensorFault],
        input_names: &[String],
    ) -> Self {
        let mut names: Vec<String> = Vec::new();
        let mut kinds: Vec<String> = Vec::new();
        let add = |list: &mut Vec<String>, item: String| {
            if !list.contains(&item) {
                list.push(item);
            }
        };
        // A fault that changes nothing (a loss of 0, a bias of 0, ...) is no fault: its
        // flights are scored as fault-free ones, so that a grid can fly both.
        for f in faults.iter().filter(|f| !actuator_fault_is_null(&f.kind)) {
            let name = input_names
                .get(f.input)
                .cloned()
                .unwrap_or_else(|| format!("input_{}", f.input));
            add(&mut names, name);
            add(&mut kinds, f.kind.name().to_string());
        }
        for f in sensor_faults
            .iter()
            .filter(|f| !sensor_fault_is_null(&f.kind))
        {
            let state = crate::judge::STATE_NAMES
                .get(f.output)
                .map_or_else(|| format!("y{}", f.output), |s| s.to_string());
            add(&mut names, format!("sensor_{state}"));
            add(&mut kinds, format!("sensor_{}", f.kind.name()));
        }
        Self {
            kind: (!kinds.is_empty()).then(|| kinds.join("+")),
            names,
        }
    }
}

/// Whether an actuator fault leaves the input as it is.
fn actuator_fault_is_null(kind: &ActuatorFaultKind) -> bool {
    use ActuatorFaultKind as K;
    matches!(
        kind,
        K::LossOfEffectiveness { eps: 0.0 }
            | K::Abrupt { eps: 0.0 }
            | K::Drift { rate: 0.0 }
            | K::Oscillatory { amplitude: 0.0, .. }
    )
}

/// Whether a sensor fault leaves the reading as it is.
fn sensor_fault_is_null(kind: &fdi_observer::SensorFaultKind) -> bool {
    use fdi_observer::SensorFaultKind as K;
    matches!(
        kind,
        K::Bias { value: 0.0 } | K::Drift { rate: 0.0 } | K::LossOfAccuracy { bound: 0.0 }
    )
}

/// The judge as the loop's recorder: absolute thesis states, load factor, the figure's
/// observer, and a stop when the judge has seen enough.
struct Judged<'a, 'o> {
    judge: TrialJudge,
    x_trim: &'a [f64],
    observe: &'a mut (dyn FnMut(&FlightSample<'_>) + 'o),
    absolute: [f64; N_STATES],
    error: Option<JudgeError>,
    stop: bool,
}

impl Recorder for Judged<'_, '_> {
    fn sample(&mut self, s: &Sample<'_>) {
        for i in 0..N_STATES {
            self.absolute[i] = self.x_trim[i] + s.x[i];
        }
        let xdot = &s.xdot[..N_STATES];
        let load_factor = load_factor(&self.absolute, xdot);
        (self.observe)(&FlightSample {
            t: s.t,
            x: &self.absolute,
            xdot,
            u_applied: s.u_applied,
            controller: s.controller,
            load_factor,
            residual_filtered: s.residual_filtered,
        });
        self.judge.set_faults_settling_at(s.faults_settle_at);
        match self.judge.observe(s.t, &self.absolute, xdot, load_factor) {
            Ok(Continue::Stop) => self.stop = true,
            Ok(Continue::Yes) => {}
            Err(e) => {
                self.error = Some(e);
                self.stop = true;
            }
        }
    }

    fn keep_going(&self) -> bool {
        !self.stop
    }

    // Neither the judge nor a flight's figure reads the ε estimates.
    fn wants_estimates(&self) -> bool {
        false
    }
}

/// A uniform draw on `[lo, hi]`, the same number `rng.random_range(lo..=hi)` draws, but an
/// error instead of a panic for an interval rand refuses.
fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> Result<f64, FlightError> {
    use rand::distr::uniform::{UniformFloat, UniformSampler};
    UniformFloat::<f64>::sample_single_inclusive(lo, hi, rng).map_err(|e| FlightError::Invalid {
        what: format!("the interval [{lo}, {hi}]"),
        value: hi - lo,
        reason: if e == rand::distr::uniform::Error::NonFinite {
            "its width is not a finite number"
        } else {
            "it is empty"
        },
    })
}

/// The most integration steps one flight may take (`duration / dt`).
pub const MAX_STEPS_PER_FLIGHT: u64 = 10_000_000;

/// The most integration steps all the flights of one campaign may take together: about
/// 14 hours of one core at the 0.5 µs a step of `montecarlo/flight60s` (docs/performance.md).
pub const MAX_CAMPAIGN_STEPS: u64 = 100_000_000_000;

/// The work a campaign asks for, computed from its spec before anything is built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct WorkEstimate {
    /// Cells of the profile.
    pub cells: u64,
    /// Monte Carlo flights.
    pub flights: u64,
    /// Flights of `[campaign] search` (its budget).
    pub search_flights: u64,
    /// Flights `[campaign] rare_event` may fly at most (its budget per cell, for every cell
    /// unless it names one).
    pub rare_event_flights: u64,
    /// Fault-free flights of `[campaign.observer] calibrate`: its `flights` for each distinct
    /// set of calibration flights (grid combinations that differ only in their faults or in
    /// how the peaks are read share one), twice when the servo loop flies beside the bank
    /// (its cells calibrate on their own flights).
    pub calibration_flights: u64,
    /// Integration steps of one flight of the nominal duration (`duration / dt`).
    pub steps_per_flight: u64,
    /// Steps of one flight flown on to its longest (`judge.extension.max_factor` times
    /// the duration): what a flight whose verdict does not settle early costs.
    pub max_steps_per_flight: u64,
    /// Steps of all the flights together at their longest (Monte Carlo, search,
    /// rare-event and calibration): the most the campaign can cost.
    pub steps: u64,
    /// Recoverability trims at most ([`crate::recovery`]): one per distinct fault set flown,
    /// so never more than the flights (0 for the linear plant, which has none). Each is a
    /// constrained trim of about 10 ms in release (docs/recoverability.md), about a flight's cost.
    pub recovery_trims: u64,
}

impl WorkEstimate {
    /// One line: the flights of each kind, the steps of a flight and of them all.
    pub fn line(&self) -> String {
        format!(
            "work: {} cells, {} flights ({} Monte Carlo, {} search, {} rare-event at most, {} calibration) x {} steps ({} nominal, flown on until the verdict settles) = {:.3e} steps at most; {} recoverability trims at most (one per distinct fault set)",
            self.cells,
            self.flights + self.search_flights + self.rare_event_flights + self.calibration_flights,
            self.flights,
            self.search_flights,
            self.rare_event_flights,
            self.calibration_flights,
            self.max_steps_per_flight,
            self.steps_per_flight,
            self.steps as f64,
            self.recovery_trims
        )
    }
}

/// Estimates the work of `spec` and refuses what is beyond [`crate::campaign::MAX_TRIALS`],
/// [`MAX_STEPS_PER_FLIGHT`] or [`MAX_CAMPAIGN_STEPS`], with the numbers. `ftc check` and
/// `ftc run` both call it (through [`SwitchingFlight::new`]), so they agree.
pub fn estimate_work(spec: &SwitchingCampaignSpec) -> Result<WorkEstimate, FlightError> {
    // Grid axes may set the flight's length: the longest combination counts.
    let mut steps_per_flight = 0;
    let mut max_steps_per_flight = 0;
    for (_, s) in crate::axes::resolved_specs(spec)? {
        let f = &s.flight;
        let steps = (f.duration / f.dt).round();
        let factor = s.judge.extension.max_factor;
        let longest = (factor * f.duration / f.dt).round();
        if !(steps.is_finite() && longest.is_finite() && longest <= MAX_STEPS_PER_FLIGHT as f64) {
            return Err(FlightError::TooMuchWork {
                what: "judge.extension.max_factor x flight.duration / flight.dt",
                estimate: format!(
                    "{factor} x {} / {} = {longest:.3e} steps a flight at its longest",
                    f.duration, f.dt
                ),
                limit: format!("{MAX_STEPS_PER_FLIGHT:.0e}"),
            });
        }
        steps_per_flight = steps_per_flight.max(steps as u64 + 1);
        max_steps_per_flight = max_steps_per_flight.max((longest as u64).max(steps as u64) + 1);
    }
    let cells = crate::axes::cell_count(spec);
    let flights = crate::campaign::check_trial_count(cells, spec.trials_per_cell)?;
    let search_flights = spec.search.as_ref().map_or(0, |s| s.budget);
    // Which cells have no failure is known only after the Monte Carlo: every cell counts.
    let rare_event_flights =
        spec.rare_event
            .as_ref()
            .map_or(0, |r| match (r.fault, &r.controller) {
                (Some(_), Some(_)) => r.budget,
                _ => r.budget.saturating_mul(cells as u64),
            });
    let calibration_flights = calibration_flights(spec)?;
    let all = flights
        .saturating_add(search_flights)
        .saturating_add(rare_event_flights)
        .saturating_add(calibration_flights);
    // `[campaign.observer.active] compare`: every Monte Carlo flight is flown twice.
    let compared = spec
        .observer
        .as_ref()
        .and_then(|o| o.active.as_ref())
        .is_some_and(|a| a.compare.unwrap_or(true));
    let steps = all
        .saturating_add(if compared { flights } else { 0 })
        .saturating_mul(max_steps_per_flight);
    if steps > MAX_CAMPAIGN_STEPS {
        return Err(FlightError::TooMuchWork {
            what: "the campaign",
            estimate: format!(
                "{all} flights ({flights} Monte Carlo, {search_flights} search, {rare_event_flights} rare-event at most, {calibration_flights} calibration) x {max_steps_per_flight} steps at their longest = {steps:.3e} steps",
                steps = steps as f64
            ),
            limit: format!("{MAX_CAMPAIGN_STEPS:.0e} steps"),
        });
    }
    Ok(WorkEstimate {
        cells: cells as u64,
        flights,
        search_flights,
        rare_event_flights,
        calibration_flights,
        steps_per_flight,
        max_steps_per_flight,
        steps,
        recovery_trims: match spec.plant {
            // The calibration flights fly no fault: they ask for no recoverability trim.
            PlantKind::NonlinearB747 => all - calibration_flights,
            PlantKind::LinearUncertain => 0,
        },
    })
}

/// The fault-free flights `[campaign.observer] calibrate` flies before the campaign, counted
/// as [`SwitchingFlight::calibration_peaks`] flies them: one set per distinct
/// [`SwitchingFlight::calibration_key`] over the grid's combinations, a second set for the
/// servo cells when the servo loop flies with the observer.
fn calibration_flights(spec: &SwitchingCampaignSpec) -> Result<u64, FlightError> {
    let mut keys = std::collections::BTreeSet::new();
    let mut total: u64 = 0;
    for (_, s) in crate::axes::resolved_specs(spec)? {
        let Some(cal) = s.observer.as_ref().and_then(|o| o.calibrate.as_ref()) else {
            continue;
        };
        let Some(key) = SwitchingFlight::calibration_key(&s) else {
            continue;
        };
        if keys.insert(key) {
            let servo = s.fdi == FdiMode::Observer
                && s.allocated
                    .as_ref()
                    .is_some_and(|a| !a.allocation.is_empty());
            total = total.saturating_add(cal.flights.saturating_mul(if servo { 2 } else { 1 }));
        }
    }
    Ok(total)
}

/// Normal load factor in g from the thesis states and their derivatives: the flight-path
/// curvature `V γ̇ / g` plus the gravity component `cos γ cos φ`, with `γ = θ - α` (wings
/// nearly level, small sideslip). Exact in steady level flight (1 g) and in a symmetric
/// pull-up.
pub fn load_factor(x: &[f64], xdot: &[f64]) -> f64 {
    let gamma = x[state::THETA] - x[state::ALPHA];
    let gamma_dot = xdot[state::THETA] - xdot[state::ALPHA];
    x[state::V] * gamma_dot / G0 + gamma.cos() * x[state::PHI].cos()
}

/// [`check_spec`] of a spec a grid axis value resolved to.
pub(crate) fn check_resolved(spec: &SwitchingCampaignSpec) -> Result<(), FlightError> {
    check_spec(spec)
}

fn check_spec(spec: &SwitchingCampaignSpec) -> Result<(), FlightError> {
    let invalid = |what: &str, value: f64, reason| FlightError::Invalid {
        what: what.to_string(),
        value,
        reason,
    };
    // Levels given as the `fault_level` axis are named there.
    let axis = spec
        .axes
        .iter()
        .position(|a| a.path == crate::axes::FAULT_LEVEL);
    let level_key = |k: usize| match axis {
        Some(i) => format!("axes[{i}].values[{k}]"),
        None => format!("fault_levels[{k}]"),
    };
    for (k, &v) in spec.fault_levels.iter().enumerate() {
        if spec.has_templates() && !v.is_finite() {
            return Err(invalid(
                &level_key(k),
                v,
                "with fault templates a level is the multiplier of level_parameter: a finite number",
            ));
        }
        if !spec.has_templates() && !(0.0..=1.0).contains(&v) {
            return Err(invalid(
                &level_key(k),
                v,
                "a loss of effectiveness must be in [0, 1]",
            ));
        }
    }
    for (k, &v) in spec.controller_levels.iter().enumerate() {
        if !(v > 0.0 && v <= 1.0) {
            return Err(invalid(
                &format!("controller_levels[{k}]"),
                v,
                "a design level must be in (0, 1]",
            ));
        }
    }
    if spec.q_diag.len() != 10 || spec.r_diag.len() != 8 {
        return Err(FlightError::WeightLengths {
            q: spec.q_diag.len(),
            r: spec.r_diag.len(),
        });
    }
    let f = &spec.flight;
    if !(f.dt > 0.0 && f.dt <= 0.1) {
        return Err(invalid("flight.dt", f.dt, "the step must be in (0, 0.1] s"));
    }
    if !(f.duration > 0.0 && f.duration.is_finite()) {
        return Err(invalid(
            "flight.duration",
            f.duration,
            "must be a positive number of seconds",
        ));
    }
    if !(f.fault_time >= 0.0 && f.fault_time < f.duration) {
        return Err(invalid(
            "flight.fault_time",
            f.fault_time,
            "the fault must start within the flight",
        ));
    }
    let [a, b] = spec.detection_delay;
    if !(a >= 0.0 && b >= a) {
        return Err(invalid("detection_delay[1]", b, "need 0 <= min <= max"));
    }
    if !(spec.switching_delay >= 0.0 && spec.switching_delay.is_finite()) {
        return Err(invalid(
            "switching_delay",
            spec.switching_delay,
            "must be >= 0 s",
        ));
    }
    if !(0.0..=1.0).contains(&spec.improper_switching_probability) {
        return Err(invalid(
            "improper_switching_probability",
            spec.improper_switching_probability,
            "a probability is in [0, 1]",
        ));
    }
    if let Some(d) = &spec.damage {
        if spec.plant != PlantKind::NonlinearB747 {
            return Err(FlightError::Damage(
                "campaign.damage: airframe damage needs the nonlinear aircraft (plant = \"nonlinear_b747\")"
                    .to_string(),
            ));
        }
        d.damaged(&Aircraft::b747(), None, "campaign.damage")
            .map_err(|e| FlightError::Damage(e.to_string()))?;
    }
    if let Some(sensors) = &spec.sensors {
        sensors.check(f.dt)?;
        if sensors.surface_positions {
            let needs = |what: &str| {
                Err(crate::position_sensors::SensorsError {
                    key: "surface_positions",
                    value: 1.0,
                    reason: format!("needs {what}"),
                })
            };
            if spec.fdi != FdiMode::Observer {
                return needs(
                    "fdi = \"observer\" (the position residuals are part of the observer FDI)",
                )?;
            }
            if spec.plant != PlantKind::NonlinearB747 {
                return needs("the nonlinear aircraft (plant = \"nonlinear_b747\"): the linear plant has no actuator states to measure")?;
            }
        }
    }
    for (i, &h) in spec.initial_deviation.iter().enumerate() {
        if !(0.0..=f64::MAX / 2.0).contains(&h) {
            return Err(invalid(
                &format!("initial_deviation[{i}]"),
                h,
                "a half-width must be a finite number >= 0",
            ));
        }
    }
    // LQR theory asks for Q >= 0 and R > 0; a diagonal weight is that when its entries are.
    let weight = |name: &str, values: &[f64], definite: bool, reason| match values
        .iter()
        .enumerate()
        .find(|(_, &v)| !(v.is_finite() && (v > 0.0 || (!definite && v == 0.0))))
    {
        Some((i, &v)) => Err(invalid(&format!("{name}[{i}]"), v, reason)),
        None => Ok(()),
    };
    weight(
        "q_diag",
        &spec.q_diag,
        false,
        "a diagonal state weight must be finite and >= 0 (Q positive semidefinite)",
    )?;
    weight(
        "r_diag",
        &spec.r_diag,
        true,
        "a diagonal input weight must be finite and > 0 (R positive definite)",
    )?;
    // The judge every flight builds, built once here, so that `ftc check` refuses what the
    // first flight would: its settings against the flight's length (a `flight.duration` or
    // a judge limit set by a grid axis is checked per combination, since each
    // combination's spec comes through this function).
    TrialJudge::new(spec.judge, f.duration)?;
    estimate_work(spec)?;
    crate::axes::random_draws(spec)?;
    Ok(())
}

/// The δ of each block of a drawn `delta` whose structure `s` is all scalar (the diagonal
/// entry at each block's offset), `None` when `s` has a full block.
fn scalar_deltas(s: &lft_uncertainty::DeltaStructure, delta: &Mat<f64>) -> Option<Vec<f64>> {
    if !s.is_all_scalar() {
        return None;
    }
    Some(s.offsets().into_iter().map(|o| delta[(o, o)]).collect())
}
