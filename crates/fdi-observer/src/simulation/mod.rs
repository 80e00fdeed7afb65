//! The simulation study of a scenario: the sections `[simulation]`, `[controllers]`,
//! `[fdi]`, `[supervisor]`, `[sensors]`, `[[faults]]` and `[[runs]]` ([`SimulationSpec`]),
//! checked against the design model before anything is computed ([`check_simulation`]),
//! then the bank designed and every run flown ([`CheckedSimulation::fly`]) into a
//! [`SimulationResult`] (the time series, for CSV files and plots) and its
//! [`SimulationReport`] (what `summary.json` shows).
//!
//! The loop flies the linear model (exact zero-order hold) or any [`Plant`] the caller
//! hands in (RK4), with the bank and the residual generator designed on the linear model.
//! Gains of another crate (Theorem 5 of `lmi-synthesis`) come through [`GainDesigner`].

pub mod spec;

pub use spec::SimulationSpec;

use crate::{
    design, BankedGain, ClosedLoop, ControllerBank, DesignedFor, DetectorSettings, FaultDetector,
    FaultSequence, FdiError, ImproperSwitch, InputInverse, LoopSettings, Reference, ResidualDesign,
    ResidualGenerator, ResidualReport, SensorFault, SensorFaultKind, SensorModel,
    SimulationOutcome, StopReason, SupervisorConfig, ThresholdLevels, TimeSeries, Tracking,
    ZohStepper,
};
use faer::MatRef;
use ftc_core::injection::KindError;
use ftc_core::values::{finite, in_range, num, positive, ValueError};
use ftc_core::{
    diagonal_weight, ActuatorFault, ActuatorFaultKind, LinearModel, Plant, ScheduledFault, Weight,
    WeightError,
};
use rand::SeedableRng;
use serde::Serialize;
use spec::{FaultSpec, GainSpec, ReferenceSpec};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use thiserror::Error;

/// Why a simulation cannot be checked, designed or flown. Every variant names the key path
/// of the scenario it is about.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum SimulationError {
    /// A value that does not fit the model or the other sections; `key` is the key path the
    /// message starts with.
    #[error("{message}")]
    Invalid {
        /// Key path, e.g. `fdi.channels[1]` or `runs[0].controllers`.
        key: String,
        /// The whole message, starting with the key path: what was found and what fits.
        message: String,
    },
    /// A number out of its range.
    #[error(transparent)]
    Value(#[from] ValueError),
    /// `controllers.q_diag` or `controllers.r_diag`.
    #[error(transparent)]
    Weight(#[from] WeightError),
    /// A gain of the bank, the residual generator or the loop could not be built.
    #[error("{key}: {source}")]
    Fdi {
        /// Key path of the section or entry: `fdi`, `runs[1]`, or a bank entry with its
        /// name, e.g. ``controllers.bank[0] (`nominal`)``.
        key: String,
        /// What this crate refused.
        #[source]
        source: FdiError,
    },
    /// A gain designed by another crate through [`GainDesigner`] failed.
    #[error("{key}: {source}")]
    Design {
        /// Key path of the bank entry.
        key: String,
        /// The designer's own error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

impl SimulationError {
    /// The key path of the scenario the error is about.
    pub fn key(&self) -> &str {
        match self {
            SimulationError::Invalid { key, .. }
            | SimulationError::Fdi { key, .. }
            | SimulationError::Design { key, .. } => key,
            SimulationError::Value(
                ValueError::OutOfRange { key, .. }
                | ValueError::NotPositive { key, .. }
                | ValueError::NotFinite { key, .. },
            ) => key,
            SimulationError::Weight(
                WeightError::Length { key, .. }
                | WeightError::NonFinite { key, .. }
                | WeightError::Indefinite { key, .. },
            ) => key,
            _ => "",
        }
    }
}

/// The error of a message that starts with the key path it is about (`key: ...`,
/// `key = value: ...` or `key (`name`)...`).
fn invalid(message: String) -> SimulationError {
    let key = message
        .split([':', ' '])
        .next()
        .unwrap_or_default()
        .to_owned();
    SimulationError::Invalid { key, message }
}

fn fdi_error(key: &str) -> impl Fn(FdiError) -> SimulationError + '_ {
    move |source| SimulationError::Fdi {
        key: key.to_owned(),
        source,
    }
}

/// Designs the gains of the bank that come from another crate: `method = "reliable"`
/// (Theorem 5, `lmi-synthesis`), for `faults` on `model`'s norm-bounded uncertainty with
/// `grid` fault levels per actuator in its verification. The gain must have passed its
/// verification; an error says why not.
pub trait GainDesigner {
    /// The Theorem 5 gain `name` for `model` with weights `q` (`n x n`) and `r` (`m x m`),
    /// tolerating every `faults` entry (actuator and `ε_max`), verified on `grid` levels per
    /// actuator. The gain returned must carry its [`BankedGain::designed_for`]: the
    /// supervisor selects on it.
    fn reliable(
        &self,
        name: &str,
        model: &LinearModel,
        q: MatRef<'_, f64>,
        r: MatRef<'_, f64>,
        faults: &[ActuatorFault],
        grid: usize,
    ) -> Result<BankedGain, Box<dyn std::error::Error + Send + Sync>>;
}

/// One flown run: its time series and outcome, with what the plots need to draw it.
pub struct RunResult {
    /// `runs[i].label` (`"run"` for the default run).
    pub label: String,
    /// `"solid"` or `"dashed"` in plots.
    pub line: String,
    /// Colour index in the plot palette.
    pub color: usize,
    /// Names of the gains of this run's bank, by bank index.
    pub controllers: Vec<String>,
    /// Detections, switches, largest excursions and how the run ended.
    pub outcome: SimulationOutcome,
    /// Every `simulation.record_every`-th sample.
    pub series: TimeSeries,
}

/// Every run of a simulation, with the model, bank and residual generator they flew.
pub struct SimulationResult {
    /// The design model (its names label every series).
    pub model: LinearModel,
    /// Monitored input indices, in residual order.
    pub channels: Vec<usize>,
    /// `fdi.thresholds`, the levels drawn on residual plots.
    pub thresholds: Vec<f64>,
    /// Index of the state the outer loop tracks (`simulation.tracking.state`), if any.
    pub tracked_state: Option<usize>,
    /// The simulated time, s.
    pub duration: f64,
    /// The residual generator's singular values, condition numbers and noise gain.
    pub residual: ResidualReport,
    /// Every gain of `controllers.bank`, designed, in bank order.
    pub bank: Vec<BankedGain>,
    /// The runs, in `[[runs]]` order.
    pub runs: Vec<RunResult>,
}

/// A detection of one run, with the actuator by name.
#[derive(Debug, Clone, Serialize)]
pub struct DetectionReport {
    /// The run's label.
    pub run: String,
    /// Input name of the actuator found faulty.
    pub actuator: String,
    /// Onset, s, of the fault active on that actuator at the detection; `None` for a false
    /// alarm.
    pub fault_time: Option<f64>,
    /// Threshold crossing (or escalation), s.
    pub detect_time: f64,
    /// Isolation verdict, s.
    pub isolate_time: f64,
    /// `ε̂` of the verdict; `None` when the input was too small to tell.
    pub estimated_eps: Option<f64>,
    /// The detection came from the estimate rising (a worsening fault), not a threshold.
    pub escalation: bool,
}

/// A switch of one run, with the gains by name.
#[derive(Debug, Clone, Serialize)]
pub struct SwitchReport {
    /// The run's label.
    pub run: String,
    /// When the new gain entered the loop, s.
    pub time: f64,
    /// The gain that entered the loop.
    pub controller: String,
    /// The gain that left it.
    pub from: String,
    /// The gain the logic chose (differs from `controller` for an improper switch).
    pub intended: String,
    /// When the supervisor decided, s (verdict time + detection delay).
    pub decided_at: f64,
    /// Whether the chosen gain's design covers every estimated fault.
    pub covered: bool,
}

/// A gain of the bank and what it was designed for.
#[derive(Debug, Clone, Serialize)]
pub struct GainReport {
    /// The gain's name in the bank.
    pub name: String,
    /// Who designed it and how (e.g. `riccati::reconfigurable_design (Theorem 2)`).
    pub origin: String,
    /// The actuators and losses it was designed for; empty for the nominal gain.
    pub designed_for: Vec<DesignedForReport>,
    /// Largest closed-loop real part its designer verified over its fault box, 1/s.
    pub verified_max_real_part: Option<f64>,
}

/// An actuator and the largest loss a gain was designed for.
#[derive(Debug, Clone, Serialize)]
pub struct DesignedForReport {
    /// Input name.
    pub actuator: String,
    /// Largest loss of effectiveness `ε_imax` in `[0, 1]`.
    pub eps_max: f64,
}

/// How one run ended.
#[derive(Debug, Clone, Serialize)]
pub struct RunReport {
    /// The run's label.
    pub label: String,
    /// Names of the gains of its bank, by bank index.
    pub controllers: Vec<String>,
    /// Completed, or diverged (time and state) or stopped by the recorder.
    pub stop: StopReason,
    /// Time of the last sample flown, s.
    pub final_time: f64,
    /// The gain in the loop at the end.
    pub final_controller: String,
    /// Largest `|x_i|` over the run, per state name (deviation from trim, SI units).
    pub max_abs_state: BTreeMap<String, f64>,
    /// The file the run's time series was written to.
    pub csv: String,
}

/// What a simulation shows a reader (`summary.json`'s `simulation`, documented in
/// `docs/cli.md`): signals by name, not index.
#[derive(Debug, Clone, Serialize)]
pub struct SimulationReport {
    /// The design model's name.
    pub model: String,
    /// Every isolation verdict of every run, in run order then time order.
    pub detections: Vec<DetectionReport>,
    /// Every switch of every run, in run order then time order.
    pub switches: Vec<SwitchReport>,
    /// Largest `|x_i|` over all runs, per state (deviation from trim, SI units).
    pub max_abs_state: BTreeMap<String, f64>,
    /// How each run ended.
    pub runs: Vec<RunReport>,
    /// The residual generator's numbers ([`ResidualReport`]).
    pub residual: ResidualReport,
    /// The designed bank.
    pub bank: Vec<GainReport>,
}

impl SimulationReport {
    /// The key numbers, one line each (a scenario's summary and its pages): the counts,
    /// then every detection, switch and run.
    pub fn lines(&self) -> Vec<String> {
        let mut v = vec![format!(
            "detections: {}, switches: {}",
            self.detections.len(),
            self.switches.len()
        )];
        for d in &self.detections {
            v.push(format!(
                "run `{}`: {} fault at {} detected at {:.2} s, isolated at {:.2} s, estimated eps {}",
                d.run,
                d.actuator,
                d.fault_time
                    .map_or("(none: false alarm)".into(), |t| format!("{t} s")),
                d.detect_time,
                d.isolate_time,
                d.estimated_eps
                    .map_or("unknown".into(), |e| format!("{e:.3}"))
            ));
        }
        for w in &self.switches {
            v.push(format!(
                "run `{}`: switch from `{}` to `{}` at {:.2} s",
                w.run, w.from, w.controller, w.time
            ));
        }
        for r in &self.runs {
            v.push(format!(
                "run `{}`: {:?} at {} s, final controller `{}`",
                r.label, r.stop, r.final_time, r.final_controller
            ));
        }
        v
    }

    /// One line per run, detection and switch.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        for r in &self.runs {
            let _ = writeln!(
                s,
                "run `{}`: {:?}, ended with `{}`",
                r.label, r.stop, r.final_controller
            );
        }
        for d in &self.detections {
            let _ = writeln!(
                s,
                "  [{}] {} fault at {} s: detected {:.2} s, isolated {:.2} s, eps {}",
                d.run,
                d.actuator,
                d.fault_time
                    .map_or("none (false alarm)".into(), |t| format!("{t}")),
                d.detect_time,
                d.isolate_time,
                d.estimated_eps
                    .map_or("unknown".into(), |e| format!("{e:.3}"))
            );
        }
        for w in &self.switches {
            let _ = writeln!(
                s,
                "  [{}] switch to `{}` at {:.2} s",
                w.run, w.controller, w.time
            );
        }
        s
    }
}

fn input_index(model: &LinearModel, name: &str, key: &str) -> Result<usize, SimulationError> {
    model.input_index(name).ok_or_else(|| {
        invalid(format!(
            "{key}: `{name}` is not an input of model `{}`; its inputs are {}",
            model.name,
            model.input_names().join(", ")
        ))
    })
}

fn state_index(model: &LinearModel, name: &str, key: &str) -> Result<usize, SimulationError> {
    model
        .states
        .iter()
        .position(|s| s.name.eq_ignore_ascii_case(name))
        .ok_or_else(|| {
            invalid(format!(
                "{key}: `{name}` is not a state of model `{}`; its states are {}",
                model.name,
                model.state_names().join(", ")
            ))
        })
}

/// The most time steps one run may take (10⁸: hours of a 100 Hz loop; beyond that a
/// scenario is a typo, and the recorded series would not fit in memory).
pub const MAX_STEPS: f64 = 1e8;

/// The most values all the runs of one simulation may record (8 bytes each in memory, about
/// 15 in the CSV): 3e7 is about 250 MB in memory and 450 MB of CSV.
pub const MAX_RECORDED_VALUES: f64 = 3e7;

/// Refuses a simulation whose recorded series would be beyond [`MAX_RECORDED_VALUES`], with
/// the estimate; `ftc check` and `ftc run` share it.
fn check_recorded_work(
    sim: &spec::SimulationSection,
    runs: usize,
    values_per_sample: usize,
) -> Result<(), SimulationError> {
    let samples = (sim.duration / sim.dt / sim.record_every as f64).floor() + 1.0;
    let values = samples * runs.max(1) as f64 * values_per_sample as f64;
    if values > MAX_RECORDED_VALUES {
        return Err(invalid(format!(
            "simulation: {} runs x {} samples x {values_per_sample} values = {:.3e} recorded values (about {:.0} MB of CSV); at most {MAX_RECORDED_VALUES:e} are recorded: raise simulation.record_every or shorten simulation.duration",
            runs.max(1),
            num(samples),
            values,
            values * 15.0 / 1e6
        )));
    }
    Ok(())
}

/// A fault onset within the simulated time `[0, duration]`.
fn onset_in_flight(key: &str, start_time: f64, duration: f64) -> Result<(), SimulationError> {
    if start_time >= 0.0 && start_time <= duration {
        Ok(())
    } else {
        Err(invalid(format!(
            "{key} = {}: must be in [0, {d}], the simulated time (simulation.duration = {d} s)",
            num(start_time),
            d = num(duration)
        )))
    }
}

fn fault_from(
    model: &LinearModel,
    f: &FaultSpec,
    key: &str,
    duration: f64,
) -> Result<ScheduledFault, SimulationError> {
    let input = input_index(model, &f.actuator, &format!("{key}.actuator"))?;
    onset_in_flight(&format!("{key}.start_time"), f.start_time, duration)?;
    let given = f.parameters();
    let names: Vec<&str> = given.iter().map(|(k, _)| *k).collect();
    let kind = ActuatorFaultKind::from_parameters(&f.kind, &names, |p| {
        given.iter().find(|(k, _)| *k == p).map(|(_, v)| *v)
    })
    .map_err(|e| match e {
        KindError::OutOfRange {
            parameter,
            value,
            min,
            max,
        } => match in_range(&format!("{key}.{parameter}"), value, min, max) {
            Err(v) => SimulationError::from(v),
            Ok(_) => invalid(format!("{key}.{parameter}: {e}")),
        },
        KindError::NotFinite { parameter, value } => {
            match finite(&format!("{key}.{parameter}"), value) {
                Err(v) => SimulationError::from(v),
                Ok(_) => invalid(format!("{key}.{parameter}: {e}")),
            }
        }
        KindError::UnknownKind { .. } => invalid(format!("{key}.kind: {e}")),
        other => invalid(format!("{key}: {other}")),
    })?;
    Ok(ScheduledFault {
        input,
        start_time: f.start_time,
        kind,
    })
}

fn faults_from(
    model: &LinearModel,
    list: &[FaultSpec],
    key: &str,
    duration: f64,
) -> Result<FaultSequence, SimulationError> {
    let faults = list
        .iter()
        .enumerate()
        .map(|(i, f)| fault_from(model, f, &format!("{key}[{i}]"), duration))
        .collect::<Result<Vec<_>, _>>()?;
    FaultSequence::new(faults, model.n_inputs()).map_err(|e| invalid(format!("{key}: {e}")))
}

/// One `[[controllers.bank]]` entry, checked against the model but not yet designed.
#[derive(Debug, Clone)]
enum GainPlan {
    /// The nominal LQR (4.4).
    Lqr { name: String, key: String },
    /// Theorem 2 / 3 for these actuator faults.
    Reconfigurable {
        name: String,
        key: String,
        faults: Vec<ActuatorFault>,
    },
    /// Theorem 5 (`lmi-synthesis`) for these actuator faults and the model's norm-bounded
    /// uncertainty.
    Reliable {
        name: String,
        key: String,
        faults: Vec<ActuatorFault>,
    },
    /// A gain given in the file.
    Given(BankedGain),
}

impl GainPlan {
    fn name(&self) -> &str {
        match self {
            GainPlan::Lqr { name, .. }
            | GainPlan::Reconfigurable { name, .. }
            | GainPlan::Reliable { name, .. } => name,
            GainPlan::Given(g) => &g.name,
        }
    }
}

fn gain_plan(model: &LinearModel, g: &GainSpec, key: &str) -> Result<GainPlan, SimulationError> {
    let key = format!("{key} (`{}`)", g.name);
    let actuators = g
        .actuators
        .iter()
        .map(|a| input_index(model, a, &format!("{key}.actuators")))
        .collect::<Result<Vec<_>, _>>()?;
    let eps: Vec<f64> = match g.eps_max.len() {
        1 => vec![g.eps_max[0]; actuators.len()],
        k if k == actuators.len() => g.eps_max.clone(),
        k => {
            return Err(invalid(format!(
                "{key}.eps_max: {k} values for {} actuators; give one for all or one each",
                actuators.len()
            )))
        }
    };
    for (i, &e) in g.eps_max.iter().enumerate() {
        in_range(&format!("{key}.eps_max[{i}]"), e, 0.0, 1.0)?;
    }
    match g.method.as_str() {
        "lqr" => {
            if !actuators.is_empty() {
                return Err(invalid(format!(
                    "{key}: `lqr` is the nominal design; it takes no `actuators`"
                )));
            }
            Ok(GainPlan::Lqr {
                name: g.name.clone(),
                key,
            })
        }
        method @ ("reconfigurable" | "reliable") => {
            if actuators.is_empty() {
                return Err(invalid(format!(
                    "{key}: `{method}` needs `actuators` and `eps_max`"
                )));
            }
            if method == "reliable" && model.uncertainty.is_none() {
                return Err(invalid(format!(
                    "{key}: `reliable` (Theorem 5) needs a model with norm-bounded uncertainty (E1 F1 E2 F2); model `{}` has none",
                    model.name
                )));
            }
            let faults = actuators
                .iter()
                .zip(&eps)
                .map(|(&i, &e)| {
                    ActuatorFault::new(i, e)
                        .map_err(|e| invalid(format!("{key}.eps_max: {e}")))
                })
                .collect::<Result<Vec<_>, _>>()?;
            let name = g.name.clone();
            Ok(if method == "reliable" {
                GainPlan::Reliable { name, key, faults }
            } else {
                GainPlan::Reconfigurable { name, key, faults }
            })
        }
        "gain" => {
            let rows =
                g.k.as_ref()
                    .ok_or_else(|| invalid(format!("{key}: method `gain` needs `K`")))?;
            let k = ftc_core::matrix::from_rows("K", rows)
                .map_err(|e| invalid(format!("{key}.K: {e}")))?;
            let (m, n) = (model.n_inputs(), model.n_states());
            if (k.nrows(), k.ncols()) != (m, n) {
                return Err(invalid(format!(
                    "{key}.K: is {}x{} but the model needs {m}x{n} (inputs x states)",
                    k.nrows(),
                    k.ncols()
                )));
            }
            let designed_for = actuators
                .iter()
                .zip(&eps)
                .map(|(&input, &eps_max)| DesignedFor { input, eps_max })
                .collect();
            Ok(GainPlan::Given(BankedGain::new(
                &g.name,
                k.as_ref(),
                designed_for,
                g.origin
                    .clone()
                    .unwrap_or_else(|| "given in the scenario".into()),
            )))
        }
        other => Err(invalid(format!(
            "{key}.method: `{other}` is not a design method; use lqr, reconfigurable, reliable or gain"
        ))),
    }
}

/// Designs one checked gain (the numerics are `crate::design`, i.e. `riccati`, and
/// `lmi-synthesis` for Theorem 5).
fn design_gain(
    plan: &GainPlan,
    model: &LinearModel,
    q: &faer::Mat<f64>,
    r: &faer::Mat<f64>,
    grid: usize,
    designer: &dyn GainDesigner,
) -> Result<BankedGain, SimulationError> {
    let (a, b) = (model.a.as_ref(), model.b.as_ref());
    match plan {
        GainPlan::Lqr { name, key } => {
            design::nominal_gain(name, a, b, q.as_ref(), r.as_ref()).map_err(fdi_error(key))
        }
        GainPlan::Reconfigurable { name, key, faults } => {
            let sweep = riccati::SweepOptions {
                grid_points: grid.max(2),
                ..riccati::SweepOptions::default()
            };
            design::reconfigurable_gain(name, a, b, q.as_ref(), r.as_ref(), faults, &sweep)
                .map_err(fdi_error(key))
        }
        GainPlan::Reliable { name, key, faults } => designer
            .reliable(name, model, q.as_ref(), r.as_ref(), faults, grid.max(2))
            .map_err(|source| SimulationError::Design {
                key: key.clone(),
                source,
            }),
        GainPlan::Given(g) => Ok(g.clone()),
    }
}

fn reference_from(r: &ReferenceSpec) -> Result<Reference, SimulationError> {
    let key = "simulation.tracking.reference";
    let pick = |plain: Option<f64>, deg: Option<f64>, what: &str| -> Result<f64, SimulationError> {
        match (plain, deg) {
            (Some(v), None) => Ok(v),
            (None, Some(d)) => Ok(d.to_radians()),
            (None, None) => Err(invalid(format!(
                "{key}: kind `{}` needs `{what}` or `{what}_deg`",
                r.kind
            ))),
            (Some(_), Some(_)) => Err(invalid(format!(
                "{key}: give `{what}` or `{what}_deg`, not both"
            ))),
        }
    };
    let need = |v: Option<f64>, what: &str| {
        v.ok_or_else(|| invalid(format!("{key}: kind `{}` needs `{what}`", r.kind)))
    };
    Ok(match r.kind.as_str() {
        "constant" => Reference::Constant {
            value: pick(r.value, r.value_deg, "value")?,
        },
        "step" => Reference::Step {
            time: need(r.time, "time")?,
            value: pick(r.value, r.value_deg, "value")?,
        },
        "square" => Reference::Square {
            amplitude: pick(r.amplitude, r.amplitude_deg, "amplitude")?,
            period: need(r.period, "period")?,
            start: r.start.unwrap_or(0.0),
        },
        "sine" => Reference::Sine {
            amplitude: pick(r.amplitude, r.amplitude_deg, "amplitude")?,
            period: need(r.period, "period")?,
            start: r.start.unwrap_or(0.0),
        },
        other => {
            return Err(invalid(format!(
                "{key}.kind: `{other}` is not a reference; use constant, step, square or sine"
            )))
        }
    })
}

/// One `[[runs]]` entry, checked: its bank (indices into the scenario's bank), its
/// improper switches (indices into that run's bank) and its faults.
#[derive(Debug, Clone)]
struct RunPlan {
    key: String,
    spec: spec::RunSpec,
    bank: Vec<usize>,
    improper: Vec<ImproperSwitch>,
    faults: FaultSequence,
}

/// A simulation checked against its model before anything is computed: every name
/// resolved, every number in its range, every section consistent with the others. `ftc
/// check` stops here; `ftc run` designs the bank and flies it ([`CheckedSimulation::fly`]).
pub struct CheckedSimulation {
    spec: SimulationSpec,
    model: LinearModel,
    q: faer::Mat<f64>,
    r: faer::Mat<f64>,
    gains: Vec<GainPlan>,
    c: faer::Mat<f64>,
    sensors: SensorModel,
    channels: Vec<usize>,
    residual_design: ResidualDesign,
    detector: FaultDetector,
    tracked_state: Option<usize>,
    loop_settings: LoopSettings,
    runs: Vec<RunPlan>,
}

impl CheckedSimulation {
    /// The design model.
    pub fn model(&self) -> &LinearModel {
        &self.model
    }
    /// The monitored inputs (`fdi.channels`), in residual order.
    pub fn channels(&self) -> &[usize] {
        &self.channels
    }
    /// The state the outer loop tracks (`simulation.tracking.state`).
    pub fn tracked_state(&self) -> Option<usize> {
        self.tracked_state
    }
    /// The labels of the runs, in order.
    pub fn run_labels(&self) -> Vec<&str> {
        self.runs.iter().map(|r| r.spec.label.as_str()).collect()
    }
}

/// Checks the simulation sections against the design `model` (the one validation of
/// `ftc run` and `ftc check`); designs nothing.
pub fn check_simulation(
    spec: SimulationSpec,
    model: LinearModel,
) -> Result<CheckedSimulation, SimulationError> {
    let s = &spec;
    let (n, m) = (model.n_states(), model.n_inputs());

    // Simulation first: the fault times are checked against its duration.
    let sim = &s.simulation;
    positive("simulation.dt", sim.dt, true, " s")?;
    positive("simulation.duration", sim.duration, true, " s")?;
    if sim.dt > sim.duration {
        return Err(invalid(format!(
            "simulation.dt = {}: the step is longer than simulation.duration = {} s",
            sim.dt, sim.duration
        )));
    }
    let steps = sim.duration / sim.dt;
    if steps > MAX_STEPS {
        return Err(invalid(format!(
            "simulation.duration = {} s at simulation.dt = {} s is {} steps; at most {MAX_STEPS:e} are flown",
            num(sim.duration),
            num(sim.dt),
            num(steps)
        )));
    }
    positive(
        "simulation.divergence_limit",
        sim.divergence_limit,
        true,
        "",
    )?;
    if sim.record_every == 0 {
        return Err(invalid(
            "simulation.record_every: must be at least 1".into(),
        ));
    }
    let x0 = if sim.x0.is_empty() {
        vec![0.0; n]
    } else {
        sim.x0.clone()
    };
    if x0.len() != n {
        return Err(invalid(format!(
            "simulation.x0: {} values but the model has {n} states",
            x0.len()
        )));
    }
    for (i, &v) in x0.iter().enumerate() {
        finite(&format!("simulation.x0[{i}]"), v)?;
    }
    let tracking = match &sim.tracking {
        None => None,
        Some(t) => Some(Tracking {
            state: state_index(&model, &t.state, "simulation.tracking.state")?,
            reference: reference_from(&t.reference)?,
            integral_gain: finite("simulation.tracking.integral_gain", t.integral_gain)?,
        }),
    };
    let tracked_state = tracking.as_ref().map(|t| t.state);
    let mut input_limits: Vec<Option<(f64, f64)>> = vec![None; m];
    for (key, map, scale) in [
        ("simulation.input_limits", &sim.input_limits, 1.0),
        (
            "simulation.input_limits_deg",
            &sim.input_limits_deg,
            std::f64::consts::PI / 180.0,
        ),
    ] {
        for (name, [lo, hi]) in map {
            let i = input_index(&model, name, key)?;
            if input_limits[i].is_some() {
                return Err(invalid(format!(
                    "{key}.{name}: the limits of `{name}` are given twice"
                )));
            }
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(invalid(format!(
                    "{key}.{name}: needs [min, max] with min <= max, got [{lo}, {hi}]"
                )));
            }
            input_limits[i] = Some((lo * scale, hi * scale));
        }
    }
    let input_limits = if input_limits.iter().all(Option::is_none) {
        vec![]
    } else {
        input_limits
    };
    let loop_settings = LoopSettings {
        dt: sim.dt,
        duration: sim.duration,
        x0,
        divergence_limit: sim.divergence_limit,
        tracking,
        operating_point: None,
        input_limits,
        actuator_trim: Vec::new(),
    };

    // Weights and the bank.
    let q = diagonal_weight(
        "controllers.q_diag",
        &s.controllers.q_diag,
        n,
        Weight::State,
    )?;
    let r = diagonal_weight(
        "controllers.r_diag",
        &s.controllers.r_diag,
        m,
        Weight::Input,
    )?;
    if s.controllers.bank.is_empty() {
        return Err(invalid(
            "controllers.bank: the bank is empty; add at least the nominal gain".into(),
        ));
    }
    let gains = s
        .controllers
        .bank
        .iter()
        .enumerate()
        .map(|(i, g)| gain_plan(&model, g, &format!("controllers.bank[{i}]")))
        .collect::<Result<Vec<_>, _>>()?;
    for (i, g) in gains.iter().enumerate() {
        if gains[..i].iter().any(|o| o.name() == g.name()) {
            return Err(invalid(format!(
                "controllers.bank[{i}].name: `{}` is used twice",
                g.name()
            )));
        }
    }

    // Sensors.
    let c = match &s.sensors.c {
        Some(rows) => ftc_core::matrix::from_rows("C", rows)
            .map_err(|e| invalid(format!("sensors.C: {e}")))?,
        None => faer::Mat::identity(n, n),
    };
    if c.ncols() != n {
        return Err(invalid(format!(
            "sensors.C: has {} columns but the model has {n} states",
            c.ncols()
        )));
    }
    let p = c.nrows();
    let noise = match s.sensors.noise_std.len() {
        0 => vec![],
        1 => vec![s.sensors.noise_std[0]; p],
        k if k == p => s.sensors.noise_std.clone(),
        k => {
            return Err(invalid(format!(
            "sensors.noise_std: {k} values but the sensors have {p} outputs (or give one for all)"
        )))
        }
    };
    for (i, &v) in s.sensors.noise_std.iter().enumerate() {
        positive(&format!("sensors.noise_std[{i}]"), v, false, "")?;
    }
    let sensor_faults = s
        .sensors
        .faults
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let key = format!("sensors.faults[{i}]");
            if f.output >= p {
                return Err(invalid(format!(
                    "{key}.output = {}: the sensors have outputs 0..{}",
                    f.output,
                    p.saturating_sub(1)
                )));
            }
            onset_in_flight(&format!("{key}.start_time"), f.start_time, sim.duration)?;
            let need = |v: Option<f64>, what: &str| v.ok_or_else(|| invalid(format!("{key}: kind `{}` needs `{what}`", f.kind)));
            let kind = match f.kind.as_str() {
                "bias" => SensorFaultKind::Bias { value: need(f.value, "value")? },
                "drift" => SensorFaultKind::Drift { rate: need(f.rate, "rate")? },
                "loss_of_accuracy" => SensorFaultKind::LossOfAccuracy { bound: need(f.bound, "bound")? },
                "freezing" => SensorFaultKind::Freezing,
                other => return Err(invalid(format!("{key}.kind: `{other}` is not a sensor fault; use bias, drift, loss_of_accuracy or freezing"))),
            };
            Ok(SensorFault { output: f.output, start_time: f.start_time, kind })
        })
        .collect::<Result<Vec<_>, SimulationError>>()?;
    let sensors = SensorModel::new(c.as_ref(), noise, sensor_faults)
        .map_err(|e| invalid(format!("sensors: {e}")))?;

    // FDI.
    if s.fdi.sensor_isolation.is_some() {
        return Err(invalid(
            "fdi.sensor_isolation: a key of a campaign's [campaign.observer] today (the campaigns measure every state, C = I, which the bank needs); a simulation's [fdi] flies Theorem 1's residuals alone".into(),
        ));
    }
    if s.fdi.active.is_some() {
        return Err(invalid(
            "fdi.active: a key of a campaign's [campaign.observer] today (its probes are judged by the campaign's robustness margin); a simulation's [fdi] flies without probes".into(),
        ));
    }
    if s.fdi.calibrate.is_some() || s.fdi.group_gains {
        return Err(invalid(
            "fdi: calibrate and group_gains are keys of a campaign's [campaign.observer] (they fly fault-free flights and pick among a campaign's cells); a simulation's [fdi] gives its levels and adaptive gains directly".into(),
        ));
    }
    let (residual_design, detector) = fdi_from(&s.fdi, &model, sim.dt)?;
    let channels = residual_design.channels.clone();

    // Supervisor.
    let sup = &s.supervisor;
    positive(
        "supervisor.detection_delay",
        sup.detection_delay,
        false,
        " s",
    )?;
    positive(
        "supervisor.switching_delay",
        sup.switching_delay,
        false,
        " s",
    )?;
    positive("supervisor.min_dwell", sup.min_dwell, false, " s")?;
    positive("supervisor.level_tolerance", sup.level_tolerance, false, "")?;

    // Runs.
    let default_run = spec::RunSpec {
        label: "run".into(),
        controllers: None,
        faults: None,
        seed: None,
        line: "solid".into(),
        color: None,
    };
    let run_specs = if s.runs.is_empty() {
        vec![default_run]
    } else {
        s.runs.clone()
    };
    let mut runs = Vec::new();
    for (ri, rs) in run_specs.iter().enumerate() {
        let key = format!("runs[{ri}]");
        if run_specs[..ri].iter().any(|o| o.label == rs.label) {
            return Err(invalid(format!(
                "{key}.label: `{}` is used twice",
                rs.label
            )));
        }
        let bank: Vec<usize> = match &rs.controllers {
            None => (0..gains.len()).collect(),
            Some(names) => names
                .iter()
                .map(|name| {
                    gains.iter().position(|g| g.name() == name).ok_or_else(|| {
                        invalid(format!(
                            "{key}.controllers: `{name}` is not in controllers.bank ({})",
                            gains
                                .iter()
                                .map(GainPlan::name)
                                .collect::<Vec<_>>()
                                .join(", ")
                        ))
                    })
                })
                .collect::<Result<Vec<_>, _>>()?,
        };
        let improper = sup
            .improper
            .iter()
            .enumerate()
            .map(|(i, sp)| {
                bank.iter()
                    .position(|&g| gains[g].name() == sp.controller)
                    .map(|controller| ImproperSwitch { switch_index: sp.switch_index, controller })
                    .ok_or_else(|| invalid(format!("supervisor.improper[{i}].controller: `{}` is not in the bank of run `{}`", sp.controller, rs.label)))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let faults = match &rs.faults {
            Some(list) => faults_from(&model, list, &format!("{key}.faults"), sim.duration)?,
            None => faults_from(&model, &s.faults, "faults", sim.duration)?,
        };
        runs.push(RunPlan {
            key,
            spec: rs.clone(),
            bank,
            improper,
            faults,
        });
    }
    check_recorded_work(
        &s.simulation,
        runs.len(),
        // t, x, u commanded and applied, three series per channel, controller, reference
        1 + n + 2 * m + 3 * channels.len() + 2,
    )?;
    Ok(CheckedSimulation {
        model,
        q,
        r,
        gains,
        c,
        sensors,
        channels,
        residual_design,
        detector,
        tracked_state,
        loop_settings,
        runs,
        spec,
    })
}

/// The residual design and the threshold logic of an `[fdi]` section on `model`, sampled at
/// `dt`: what a simulation flies and what a campaign with `fdi = "observer"` flies. Errors
/// name the key path (`fdi.channels[1]`, ...).
pub fn fdi_from(
    f: &spec::FdiSection,
    model: &LinearModel,
    dt: f64,
) -> Result<(ResidualDesign, FaultDetector), SimulationError> {
    positive("fdi.alpha", f.alpha, true, " 1/s")?;
    let channels = f
        .channels
        .iter()
        .enumerate()
        .map(|(i, a)| input_index(model, a, &format!("fdi.channels[{i}]")))
        .collect::<Result<Vec<_>, _>>()?;
    let inverse = match f.inverse.as_str() {
        "exact" => InputInverse::Exact {
            max_condition: f.max_condition.unwrap_or(1e6),
        },
        "truncated" => InputInverse::Truncated {
            relative_tolerance: f.truncation_tolerance.unwrap_or(1e-6),
        },
        other => {
            return Err(invalid(format!(
                "fdi.inverse: `{other}` is not an inverse; use exact or truncated"
            )))
        }
    };
    let residual_design = ResidualDesign {
        alpha: f.alpha,
        channels: channels.clone(),
        inverse,
    };
    let defaults = DetectorSettings::default();
    let settings = DetectorSettings {
        filter_time_constant: f
            .filter_time_constant
            .unwrap_or(defaults.filter_time_constant),
        window: f.window.unwrap_or(defaults.window),
        min_input: f.min_input.unwrap_or(defaults.min_input),
        min_informative_fraction: f
            .min_informative_fraction
            .unwrap_or(defaults.min_informative_fraction),
        settle_time: f.settle_time.unwrap_or(defaults.settle_time),
        max_isolation_wait: f.max_isolation_wait.unwrap_or(defaults.max_isolation_wait),
        escalation_margin: f.escalation_margin.unwrap_or(defaults.escalation_margin),
    };
    for name in f.channel_thresholds.keys() {
        let i = input_index(model, name, "fdi.channel_thresholds")?;
        if !channels.contains(&i) {
            return Err(invalid(format!(
                "fdi.channel_thresholds.{name}: `{name}` is not in fdi.channels"
            )));
        }
    }
    let channel_thresholds: Vec<ThresholdLevels> = f
        .channels
        .iter()
        .map(|name| {
            let levels = f
                .channel_thresholds
                .iter()
                .find(|(k, _)| k.eq_ignore_ascii_case(name))
                .map(|(_, v)| v.clone())
                .unwrap_or_else(|| f.thresholds.clone());
            ThresholdLevels {
                levels,
                release_ratio: f.release_ratio,
                persistence: f.persistence,
            }
        })
        .collect();
    let mut detector = FaultDetector::new(&channels, channel_thresholds, settings, f.alpha, dt)
        .map_err(|e| invalid(format!("fdi: {e}")))?;
    if let Some(a) = &f.adaptive {
        for (what, w, n) in [
            ("state_weights", &a.state_weights, model.n_states()),
            ("input_weights", &a.input_weights, model.n_inputs()),
        ] {
            if !w.is_empty() && w.len() != n {
                return Err(invalid(format!(
                    "fdi.adaptive.{what}: {} entries, the model has {n} (or leave it out for all ones)",
                    w.len()
                )));
            }
        }
        detector = detector
            .with_adaptive(crate::detection::AdaptiveThreshold {
                state_gain: a.state_gain,
                input_gain: a.input_gain,
                time_constant: a.time_constant,
                state_weights: a.state_weights.clone(),
                input_weights: a.input_weights.clone(),
            })
            .map_err(|e| invalid(format!("fdi.{e}")))?;
    }
    Ok((residual_design, detector))
}

/// The probes of `f.active` (`None` without the key), checked against `model` and the
/// section's channels; the amplitude in radians. Errors name the key under `fdi.active`
/// (the travel of the surface is the caller's to check: the model does not carry it).
pub fn active_from(
    f: &spec::FdiSection,
    model: &LinearModel,
) -> Result<Option<crate::active::ActiveDiagnosisConfig>, SimulationError> {
    use crate::active::{ActiveDiagnosisConfig, ExcitationShape, ProbeTrigger};
    let Some(a) = &f.active else {
        return Ok(None);
    };
    let key = "fdi.active";
    let input = input_index(model, &a.surface, &format!("{key}.surface"))?;
    let channel = f
        .channels
        .iter()
        .position(|c| c.eq_ignore_ascii_case(&model.inputs[input].name))
        .ok_or_else(|| {
            invalid(format!(
                "{key}.surface: `{}` has no residual (channels = [{}]): a probe is judged by its surface's residual",
                a.surface,
                f.channels.join(", ")
            ))
        })?;
    let shape = match a.kind.as_str() {
        "doublet" => ExcitationShape::Doublet,
        "multisine" => ExcitationShape::Multisine,
        other => {
            return Err(invalid(format!(
                "{key}.kind: `{other}` is not a probe; use doublet or multisine"
            )))
        }
    };
    positive(
        &format!("{key}.amplitude_deg"),
        a.amplitude_deg,
        true,
        " deg",
    )?;
    positive(&format!("{key}.period"), a.period, true, " s")?;
    let cycles = a.cycles.unwrap_or(1);
    let max_probes = a.max_probes.unwrap_or(3);
    for (name, v) in [("cycles", cycles), ("max_probes", max_probes)] {
        if v == 0 {
            return Err(invalid(format!("{key}.{name} = 0: must be >= 1")));
        }
    }
    let trigger = match a.trigger.as_deref().unwrap_or("suspicion") {
        "suspicion" => {
            if !a.times.is_empty() {
                return Err(invalid(format!(
                    "{key}.times: given with trigger = \"suspicion\"; set trigger = \"schedule\" to probe at given times"
                )));
            }
            let fraction = a.suspicion.unwrap_or(0.5);
            if !(fraction > 0.0 && fraction <= 1.0) {
                return Err(invalid(format!(
                    "{key}.suspicion = {fraction}: must be in (0, 1] (a fraction of the surface's lowest level)"
                )));
            }
            let cooldown = a.cooldown.unwrap_or(a.period);
            positive(&format!("{key}.cooldown"), cooldown, false, " s")?;
            ProbeTrigger::Suspicion { fraction, cooldown }
        }
        "schedule" => {
            if a.suspicion.is_some() || a.cooldown.is_some() {
                return Err(invalid(format!(
                    "{key}.suspicion/cooldown: keys of trigger = \"suspicion\", given with trigger = \"schedule\""
                )));
            }
            if a.times.is_empty() {
                return Err(invalid(format!(
                    "{key}.times: empty; trigger = \"schedule\" probes at these times (s)"
                )));
            }
            ProbeTrigger::Schedule {
                times: a.times.clone(),
            }
        }
        other => {
            return Err(invalid(format!(
                "{key}.trigger: `{other}` is not a trigger; use suspicion or schedule"
            )))
        }
    };
    let cfg = ActiveDiagnosisConfig {
        input,
        channel,
        shape,
        amplitude: a.amplitude_deg.to_radians(),
        period: a.period,
        cycles,
        trigger,
        max_probes,
    };
    cfg.check().map_err(|e| invalid(format!("fdi.{e}")))?;
    Ok(Some(cfg))
}

/// `f.sensor_isolation.hold`, s (0 without the bank or the key), checked finite and >= 0:
/// how long the loop keeps an actuator verdict from the supervisor while the bank may still
/// name a sensor ([`crate::ClosedLoop::with_actuator_hold`]).
pub fn actuator_hold_from(f: &spec::FdiSection) -> Result<f64, SimulationError> {
    let Some(hold) = f.sensor_isolation.as_ref().and_then(|s| s.hold) else {
        return Ok(0.0);
    };
    positive("fdi.sensor_isolation.hold", hold, false, " s")?;
    Ok(hold)
}

/// The sensor-isolation bank of `f.sensor_isolation` (`None` without the key), checked
/// against `model` with every state measured (`C = I`); `noise_std` per state (empty: none)
/// for the design figures. Errors name the key under `fdi.sensor_isolation`.
pub fn sensor_isolation_from(
    f: &spec::FdiSection,
    model: &LinearModel,
    noise_std: &[f64],
) -> Result<Option<crate::isolation::SensorIsolationDesign>, SimulationError> {
    let Some(si) = &f.sensor_isolation else {
        return Ok(None);
    };
    let key = "fdi.sensor_isolation";
    if si.sensors.is_empty() {
        return Err(invalid(format!(
            "{key}.sensors: empty; name at least one of {}",
            model.state_names().join(", ")
        )));
    }
    let sensors = si
        .sensors
        .iter()
        .enumerate()
        .map(|(i, s)| state_index(model, s, &format!("{key}.sensors[{i}]")))
        .collect::<Result<Vec<_>, _>>()?;
    for (i, s) in sensors.iter().enumerate() {
        if sensors[..i].contains(s) {
            return Err(invalid(format!(
                "{key}.sensors[{i}]: `{}` is named twice",
                si.sensors[i]
            )));
        }
    }
    positive(&format!("{key}.threshold"), si.threshold, true, "")?;
    for (name, &t) in &si.sensor_thresholds {
        let i = state_index(model, name, &format!("{key}.sensor_thresholds"))?;
        if !sensors.contains(&i) {
            return Err(invalid(format!(
                "{key}.sensor_thresholds.{name}: `{name}` is not in {key}.sensors"
            )));
        }
        positive(&format!("{key}.sensor_thresholds.{name}"), t, true, "")?;
    }
    let thresholds = sensors
        .iter()
        .map(|&s| {
            si.sensor_thresholds
                .iter()
                .find(|(k, _)| k.eq_ignore_ascii_case(&model.states[s].name))
                .map_or(si.threshold, |(_, &t)| t)
        })
        .collect();
    let decision_time = si.decision_time.unwrap_or(0.5);
    positive(&format!("{key}.decision_time"), decision_time, false, " s")?;
    let persistence = si.persistence.unwrap_or(f.persistence);
    positive(&format!("{key}.persistence"), persistence, false, " s")?;
    let decoupled_inputs = match &si.decouple {
        None => (0..model.n_inputs()).collect(),
        Some(names) => names
            .iter()
            .enumerate()
            .map(|(i, a)| input_index(model, a, &format!("{key}.decouple[{i}]")))
            .collect::<Result<Vec<_>, _>>()?,
    };
    let structure = match si.structure.as_deref() {
        None | Some("weak") => crate::isolation::StructureRule::Weak,
        Some("steady") => crate::isolation::StructureRule::Steady,
        Some(other) => {
            return Err(invalid(format!(
                "{key}.structure: `{other}` is not a rule; use \"weak\" or \"steady\""
            )))
        }
    };
    let frozen = match (si.frozen_window, si.frozen_tolerance) {
        (None, None) => None,
        (None, Some(tol)) => {
            return Err(invalid(format!(
                "{key}.frozen_tolerance = {tol}: needs {key}.frozen_window (the test it widens)"
            )))
        }
        (Some(window), tol) => {
            positive(&format!("{key}.frozen_window"), window, true, " s")?;
            let tolerance = tol.unwrap_or(0.0);
            positive(&format!("{key}.frozen_tolerance"), tolerance, false, "")?;
            Some(crate::isolation::FrozenTest { window, tolerance })
        }
    };
    Ok(Some(crate::isolation::SensorIsolationDesign {
        structure,
        frozen,
        sensors,
        decoupled_inputs,
        thresholds,
        persistence,
        filter_time_constant: f
            .filter_time_constant
            .unwrap_or(DetectorSettings::default().filter_time_constant),
        decision_time,
        noise_std: noise_std.to_vec(),
    }))
}

impl CheckedSimulation {
    /// Designs the bank (gains of another crate through `designer`) and flies every run:
    /// on `plant` if given (RK4, e.g. the nonlinear aircraft in deviation coordinates),
    /// else on the linear design model (exact zero-order hold).
    pub fn fly(
        self,
        designer: &dyn GainDesigner,
        plant: Option<&dyn Plant>,
    ) -> Result<SimulationResult, SimulationError> {
        let CheckedSimulation {
            spec,
            model,
            q,
            r,
            gains,
            c,
            sensors,
            channels,
            residual_design,
            detector,
            tracked_state,
            loop_settings,
            runs: run_plans,
        } = self;
        let s = &spec;
        let (n, m) = (model.n_states(), model.n_inputs());
        let sim = &s.simulation;
        let gains = gains
            .iter()
            .map(|g| design_gain(g, &model, &q, &r, s.controllers.sweep_grid, designer))
            .collect::<Result<Vec<_>, _>>()?;
        ControllerBank::new(gains.clone(), n, m).map_err(fdi_error("controllers.bank"))?;
        let probe = ResidualGenerator::new(
            model.a.as_ref(),
            model.b.as_ref(),
            c.as_ref(),
            &residual_design,
        )
        .map_err(fdi_error("fdi"))?;
        let mut runs = Vec::new();
        for (ri, plan) in run_plans.into_iter().enumerate() {
            let RunPlan {
                key,
                spec: rs,
                bank,
                improper,
                faults,
            } = plan;
            let subset: Vec<BankedGain> = bank.iter().map(|&g| gains[g].clone()).collect();
            let bank = ControllerBank::new(subset, n, m)
                .map_err(fdi_error(&format!("{key}.controllers")))?;
            let supervisor = SupervisorConfig {
                detection_delay: s.supervisor.detection_delay,
                switching_delay: s.supervisor.switching_delay,
                min_dwell: s.supervisor.min_dwell,
                level_tolerance: s.supervisor.level_tolerance,
                improper,
                fixed_target: None,
                group_targets: Vec::new(),
            };
            let residual = ResidualGenerator::new(
                model.a.as_ref(),
                model.b.as_ref(),
                c.as_ref(),
                &residual_design,
            )
            .map_err(fdi_error("fdi"))?;
            let stepper: Box<dyn crate::Stepper + '_> = match plant {
                None => Box::new(
                    ZohStepper::from_model(&model, sim.dt).map_err(fdi_error("simulation"))?,
                ),
                // One RK4 step per sample: the aircraft's fastest mode (roll, about 1 s) is
                // far slower than the sample times the check allows.
                Some(plant) => Box::new(
                    crate::Rk4Stepper::new(plant, sim.dt, 1).map_err(fdi_error("simulation"))?,
                ),
            };
            let controllers: Vec<String> = bank.gains().iter().map(|g| g.name.clone()).collect();
            let mut cl = ClosedLoop::new(
                stepper,
                sensors.clone(),
                residual,
                detector.clone(),
                bank,
                supervisor,
                faults,
                loop_settings.clone(),
            )
            .map_err(fdi_error(&key))?;
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(rs.seed.unwrap_or(sim.seed));
            let mut series = TimeSeries::every(sim.record_every);
            let outcome = cl.run(&mut rng, &mut series).map_err(fdi_error(&key))?;
            runs.push(RunResult {
                label: rs.label.clone(),
                line: rs.line.clone(),
                color: rs.color.unwrap_or(ri),
                controllers,
                outcome,
                series,
            });
        }
        let thresholds = s.fdi.thresholds.clone();
        Ok(SimulationResult {
            residual: probe.report().clone(),
            duration: s.simulation.duration,
            model,
            channels,
            thresholds,
            tracked_state,
            bank: gains,
            runs,
        })
    }
}

impl SimulationResult {
    /// The time series of run `run` as CSV: `t`, the states, the inputs commanded and
    /// applied, per monitored input the residual, its filtered value and the `ε` estimate,
    /// the controller in the loop and the reference (an empty field where a value is NaN).
    pub fn csv(&self, run: &RunResult) -> String {
        let model = &self.model;
        let mut s = String::from("t");
        for st in &model.states {
            let _ = write!(s, ",{}", st.name);
        }
        for i in &model.inputs {
            let _ = write!(s, ",u_{}", i.name);
        }
        for i in &model.inputs {
            let _ = write!(s, ",u_applied_{}", i.name);
        }
        for &c in &self.channels {
            let _ = write!(s, ",r_{}", model.inputs[c].name);
        }
        for &c in &self.channels {
            let _ = write!(s, ",r_filtered_{}", model.inputs[c].name);
        }
        for &c in &self.channels {
            let _ = write!(s, ",eps_hat_{}", model.inputs[c].name);
        }
        s.push_str(",controller,reference\n");
        let ts = &run.series;
        for k in 0..ts.t.len() {
            let _ = write!(s, "{}", ts.t[k]);
            for v in ts.x[k]
                .iter()
                .chain(&ts.u_commanded[k])
                .chain(&ts.u_applied[k])
                .chain(&ts.residual[k])
                .chain(&ts.residual_filtered[k])
                .chain(&ts.eps_estimate[k])
            {
                if v.is_nan() {
                    s.push(',');
                } else {
                    let _ = write!(s, ",{v:e}");
                }
            }
            let _ = write!(s, ",{}", run.controllers[ts.controller[k]]);
            if ts.reference[k].is_nan() {
                s.push_str(",\n");
            } else {
                let _ = writeln!(s, ",{:e}", ts.reference[k]);
            }
        }
        s
    }

    /// The report of every run, signals by name; `csv_files[i]` is where run `i`'s series
    /// was written.
    pub fn report(&self, csv_files: &[String]) -> SimulationReport {
        let model = &self.model;
        let input = |i: usize| model.inputs[i].name.clone();
        let mut detections = vec![];
        let mut switches = vec![];
        let mut max_abs: BTreeMap<String, f64> = BTreeMap::new();
        let mut runs = vec![];
        for (ri, run) in self.runs.iter().enumerate() {
            for d in &run.outcome.detections {
                detections.push(DetectionReport {
                    run: run.label.clone(),
                    actuator: input(d.input),
                    fault_time: d.fault_time,
                    detect_time: d.detect_time,
                    isolate_time: d.isolate_time,
                    estimated_eps: d.estimated_eps,
                    escalation: d.escalation,
                });
            }
            for w in &run.outcome.switches {
                switches.push(SwitchReport {
                    run: run.label.clone(),
                    time: w.time,
                    controller: run.controllers[w.to].clone(),
                    from: run.controllers[w.from].clone(),
                    intended: run.controllers[w.intended].clone(),
                    decided_at: w.decided_at,
                    covered: w.covered,
                });
            }
            let mut per_run = BTreeMap::new();
            for (st, &v) in model.states.iter().zip(&run.outcome.max_abs_state) {
                per_run.insert(st.name.clone(), v);
                let e = max_abs.entry(st.name.clone()).or_insert(0.0);
                *e = e.max(v);
            }
            runs.push(RunReport {
                label: run.label.clone(),
                controllers: run.controllers.clone(),
                stop: run.outcome.stop,
                final_time: run.outcome.final_time,
                final_controller: run.controllers[run.outcome.final_controller].clone(),
                max_abs_state: per_run,
                csv: csv_files.get(ri).cloned().unwrap_or_default(),
            });
        }
        SimulationReport {
            model: model.name.clone(),
            detections,
            switches,
            max_abs_state: max_abs,
            runs,
            residual: self.residual.clone(),
            bank: self
                .bank
                .iter()
                .map(|g| GainReport {
                    name: g.name.clone(),
                    origin: g.origin.clone(),
                    designed_for: g
                        .designed_for
                        .iter()
                        .map(|d| DesignedForReport {
                            actuator: input(d.input),
                            eps_max: d.eps_max,
                        })
                        .collect(),
                    verified_max_real_part: g.verified_max_real_part,
                })
                .collect(),
        }
    }
}
