//! `ftc run FILE --out DIR`: build the scenario's loop with `fdi-observer`, fly every run,
//! write `DIR/summary.json`, one CSV per run and the plots. No numerics here: designs come
//! from `riccati` (through `fdi_observer::design`), the loop from `fdi_observer`.

use crate::inputs::diagonal_weight;
use crate::scenario::{FaultSpec, FlightScenario, GainSpec, ReferenceSpec};
use crate::FtcError;
use fdi_observer::{
    design, BankedGain, ClosedLoop, ControllerBank, DesignedFor, DetectorSettings, FaultDetector,
    FaultSequence, ImproperSwitch, InputInverse, LoopSettings, Reference, ResidualDesign,
    ResidualGenerator, ResidualReport, SensorFault, SensorFaultKind, SensorModel,
    SimulationOutcome, StopReason, SupervisorConfig, ThresholdLevels, TimeSeries, Tracking,
    ZohStepper,
};
use ftc_core::{ActuatorFault, ActuatorFaultKind, LinearModel, ScheduledFault};
use rand::SeedableRng;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// One flown run, kept for the plots.
pub struct RunResult {
    pub label: String,
    pub line: String,
    pub color: usize,
    /// Names of the gains of this run's bank, by bank index.
    pub controllers: Vec<String>,
    pub outcome: SimulationOutcome,
    pub series: TimeSeries,
}

/// Everything the plots need besides the runs.
pub struct Flown {
    pub scenario: FlightScenario,
    pub model: LinearModel,
    /// Monitored input indices, in residual order.
    pub channels: Vec<usize>,
    pub thresholds: Vec<f64>,
    pub tracked_state: Option<usize>,
    pub residual: ResidualReport,
    pub bank: Vec<BankedGain>,
    pub runs: Vec<RunResult>,
}

#[derive(Debug, Serialize)]
pub struct DetectionOut {
    pub run: String,
    pub actuator: String,
    pub fault_time: Option<f64>,
    pub detect_time: f64,
    pub isolate_time: f64,
    pub estimated_eps: Option<f64>,
    pub escalation: bool,
}

#[derive(Debug, Serialize)]
pub struct SwitchOut {
    pub run: String,
    pub time: f64,
    pub controller: String,
    pub from: String,
    pub intended: String,
    pub decided_at: f64,
    pub covered: bool,
}

#[derive(Debug, Serialize)]
pub struct GainOut {
    pub name: String,
    pub origin: String,
    pub designed_for: Vec<DesignedForOut>,
    pub verified_max_real_part: Option<f64>,
}

#[derive(Debug, Serialize)]
pub struct DesignedForOut {
    pub actuator: String,
    pub eps_max: f64,
}

#[derive(Debug, Serialize)]
pub struct RunOut {
    pub label: String,
    pub controllers: Vec<String>,
    pub stop: StopReason,
    pub final_time: f64,
    pub final_controller: String,
    pub max_abs_state: BTreeMap<String, f64>,
    pub csv: String,
}

/// `DIR/summary.json` (documented in `docs/cli.md`).
#[derive(Debug, Serialize)]
pub struct Summary {
    pub scenario: String,
    pub title: String,
    pub thesis: String,
    pub model: String,
    pub detections: Vec<DetectionOut>,
    pub switches: Vec<SwitchOut>,
    /// Largest `|x_i|` over all runs, per state (deviation from trim, SI units).
    pub max_abs_state: BTreeMap<String, f64>,
    pub runs: Vec<RunOut>,
    pub residual: ResidualReport,
    pub bank: Vec<GainOut>,
    pub files: Vec<String>,
}

impl Summary {
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "scenario {} ({}): {}",
            self.scenario, self.thesis, self.title
        );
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
        let _ = write!(s, "files: {}", self.files.join(", "));
        s
    }
}

fn input_index(model: &LinearModel, name: &str, key: &str) -> Result<usize, FtcError> {
    model.input_index(name).ok_or_else(|| {
        FtcError::Input(format!(
            "{key}: `{name}` is not an input of model `{}`; its inputs are {}",
            model.name,
            model.input_names().join(", ")
        ))
    })
}

fn state_index(model: &LinearModel, name: &str, key: &str) -> Result<usize, FtcError> {
    model
        .states
        .iter()
        .position(|s| s.name.eq_ignore_ascii_case(name))
        .ok_or_else(|| {
            FtcError::Input(format!(
                "{key}: `{name}` is not a state of model `{}`; its states are {}",
                model.name,
                model.state_names().join(", ")
            ))
        })
}

fn load_model(s: &FlightScenario) -> Result<LinearModel, FtcError> {
    crate::inputs::scenario_model(&s.model, &s.base_dir())
}

/// A number as a person reads it: plain, or in exponent form when very large or small.
pub(crate) fn num(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && a.is_finite() && !(1e-6..1e9).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// `key = value: must be in [lo, hi]` unless `lo <= value <= hi` (NaN is never in range).
pub(crate) fn in_range(key: &str, value: f64, lo: f64, hi: f64) -> Result<f64, FtcError> {
    if value >= lo && value <= hi {
        Ok(value)
    } else {
        Err(FtcError::Input(format!(
            "{key} = {}: must be in [{}, {}]",
            num(value),
            num(lo),
            num(hi)
        )))
    }
}

/// A finite number `> 0` (`strict`) or `>= 0`, with the unit named in the error.
pub(crate) fn positive(key: &str, value: f64, strict: bool, unit: &str) -> Result<f64, FtcError> {
    let ok = value.is_finite() && if strict { value > 0.0 } else { value >= 0.0 };
    if ok {
        Ok(value)
    } else {
        let rel = if strict { ">" } else { ">=" };
        Err(FtcError::Input(format!(
            "{key} = {}: must be finite and {rel} 0{unit}",
            num(value)
        )))
    }
}

/// A finite number (TOML also reads `nan` and `inf`).
pub(crate) fn finite(key: &str, value: f64) -> Result<f64, FtcError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(FtcError::Input(format!(
            "{key} = {}: must be a finite number",
            num(value)
        )))
    }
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
    sim: &crate::scenario::SimulationSection,
    runs: usize,
    values_per_sample: usize,
) -> Result<(), FtcError> {
    let samples = (sim.duration / sim.dt / sim.record_every as f64).floor() + 1.0;
    let values = samples * runs.max(1) as f64 * values_per_sample as f64;
    if values > MAX_RECORDED_VALUES {
        return Err(FtcError::Input(format!(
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
fn onset_in_flight(key: &str, start_time: f64, duration: f64) -> Result<(), FtcError> {
    if start_time >= 0.0 && start_time <= duration {
        Ok(())
    } else {
        Err(FtcError::Input(format!(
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
) -> Result<ScheduledFault, FtcError> {
    let input = input_index(model, &f.actuator, &format!("{key}.actuator"))?;
    onset_in_flight(&format!("{key}.start_time"), f.start_time, duration)?;
    let need = |v: Option<f64>, what: &str| {
        v.ok_or_else(|| FtcError::Input(format!("{key}: kind `{}` needs `{what}`", f.kind)))
    };
    let eps_key = format!("{key}.eps");
    let kind = match f.kind.as_str() {
        "loss_of_effectiveness" => ActuatorFaultKind::LossOfEffectiveness {
            eps: in_range(&eps_key, need(f.eps, "eps")?, 0.0, 1.0)?,
        },
        "abrupt" => ActuatorFaultKind::Abrupt {
            eps: in_range(&eps_key, need(f.eps, "eps")?, -1.0, 1.0)?,
        },
        "stuck" => ActuatorFaultKind::Stuck,
        "drift" => ActuatorFaultKind::Drift {
            rate: finite(&format!("{key}.rate"), need(f.rate, "rate")?)?,
        },
        "hard_over" => ActuatorFaultKind::HardOver {
            position: finite(&format!("{key}.position"),
                need(f.position, "position")?)?,
        },
        other => {
            return Err(FtcError::Input(format!(
                "{key}.kind: `{other}` is not an actuator fault; use loss_of_effectiveness, abrupt, stuck, drift or hard_over"
            )))
        }
    };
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
) -> Result<FaultSequence, FtcError> {
    let faults = list
        .iter()
        .enumerate()
        .map(|(i, f)| fault_from(model, f, &format!("{key}[{i}]"), duration))
        .collect::<Result<Vec<_>, _>>()?;
    FaultSequence::new(faults, model.n_inputs()).map_err(|e| FtcError::Input(format!("{key}: {e}")))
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

fn gain_plan(model: &LinearModel, g: &GainSpec, key: &str) -> Result<GainPlan, FtcError> {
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
            return Err(FtcError::Input(format!(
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
                return Err(FtcError::Input(format!(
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
                return Err(FtcError::Input(format!(
                    "{key}: `{method}` needs `actuators` and `eps_max`"
                )));
            }
            if method == "reliable" && model.uncertainty.is_none() {
                return Err(FtcError::Input(format!(
                    "{key}: `reliable` (Theorem 5) needs a model with norm-bounded uncertainty (E1 F1 E2 F2); model `{}` has none",
                    model.name
                )));
            }
            let faults = actuators
                .iter()
                .zip(&eps)
                .map(|(&i, &e)| {
                    ActuatorFault::new(i, e)
                        .map_err(|e| FtcError::Input(format!("{key}.eps_max: {e}")))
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
                    .ok_or_else(|| FtcError::Input(format!("{key}: method `gain` needs `K`")))?;
            let k = ftc_core::matrix::from_rows("K", rows)
                .map_err(|e| FtcError::Input(format!("{key}.K: {e}")))?;
            let (m, n) = (model.n_inputs(), model.n_states());
            if (k.nrows(), k.ncols()) != (m, n) {
                return Err(FtcError::Input(format!(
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
        other => Err(FtcError::Input(format!(
            "{key}.method: `{other}` is not a design method; use lqr, reconfigurable, reliable or gain"
        ))),
    }
}

/// Designs one checked gain (the numerics are `fdi_observer::design`, i.e. `riccati`, and
/// `lmi-synthesis` for Theorem 5).
fn design_gain(
    plan: &GainPlan,
    model: &LinearModel,
    q: &faer::Mat<f64>,
    r: &faer::Mat<f64>,
    grid: usize,
) -> Result<BankedGain, FtcError> {
    let (a, b) = (model.a.as_ref(), model.b.as_ref());
    match plan {
        GainPlan::Lqr { name, key } => design::nominal_gain(name, a, b, q.as_ref(), r.as_ref())
            .map_err(|e| FtcError::Input(format!("{key}: {e}"))),
        GainPlan::Reconfigurable { name, key, faults } => {
            let sweep = riccati::SweepOptions {
                grid_points: grid.max(2),
                ..riccati::SweepOptions::default()
            };
            design::reconfigurable_gain(name, a, b, q.as_ref(), r.as_ref(), faults, &sweep)
                .map_err(|e| FtcError::Input(format!("{key}: {e}")))
        }
        GainPlan::Reliable { name, key, faults } => {
            let options = lmi_synthesis::ReliableOptions {
                fault_grid_points: grid.max(2),
                ..lmi_synthesis::ReliableOptions::default()
            };
            let d = lmi_synthesis::reliable_design(model, q.as_ref(), r.as_ref(), faults, &options)
                .map_err(|e| FtcError::Lmi(format!("{key}: {e}")))?;
            let v = &d.verification;
            if !v.passed {
                return Err(FtcError::Lmi(format!(
                    "{key}: the Theorem 5 gain failed its verification (smallest LMI margin {:e}, worst sampled closed-loop real part {:e}); it is not put in the bank",
                    v.lmi_min_margin, v.spectrum.max_real_part
                )));
            }
            let designed_for = faults
                .iter()
                .map(|f| DesignedFor {
                    input: f.input,
                    eps_max: f.eps_max,
                })
                .collect();
            let mut gain = BankedGain::new(
                name,
                d.k.as_ref(),
                designed_for,
                "lmi-synthesis Theorem 5 (reliable)",
            );
            gain.verified_max_real_part = Some(v.spectrum.max_real_part);
            Ok(gain)
        }
        GainPlan::Given(g) => Ok(g.clone()),
    }
}

fn reference_from(r: &ReferenceSpec) -> Result<Reference, FtcError> {
    let key = "simulation.tracking.reference";
    let pick = |plain: Option<f64>, deg: Option<f64>, what: &str| -> Result<f64, FtcError> {
        match (plain, deg) {
            (Some(v), None) => Ok(v),
            (None, Some(d)) => Ok(d.to_radians()),
            (None, None) => Err(FtcError::Input(format!(
                "{key}: kind `{}` needs `{what}` or `{what}_deg`",
                r.kind
            ))),
            (Some(_), Some(_)) => Err(FtcError::Input(format!(
                "{key}: give `{what}` or `{what}_deg`, not both"
            ))),
        }
    };
    let need = |v: Option<f64>, what: &str| {
        v.ok_or_else(|| FtcError::Input(format!("{key}: kind `{}` needs `{what}`", r.kind)))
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
            return Err(FtcError::Input(format!(
                "{key}.kind: `{other}` is not a reference; use constant, step, square or sine"
            )))
        }
    })
}

pub(crate) fn slug(label: &str) -> String {
    let s: String = label
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect();
    let s = s
        .split('_')
        .filter(|p| !p.is_empty())
        .collect::<Vec<_>>()
        .join("_");
    if s.is_empty() {
        "run".into()
    } else {
        s
    }
}

/// Builds and flies every run of a scenario.
/// One `[[runs]]` entry, checked: its bank (indices into the scenario's bank), its
/// improper switches (indices into that run's bank) and its faults.
#[derive(Debug, Clone)]
struct RunPlan {
    key: String,
    spec: crate::scenario::RunSpec,
    bank: Vec<usize>,
    improper: Vec<ImproperSwitch>,
    faults: FaultSequence,
}

/// A scenario checked against its model before anything is computed: every name resolved,
/// every number in its range, every section consistent with the others. `ftc check` stops
/// here; `ftc run` designs the bank and flies it ([`fly_checked`]).
pub struct CheckedScenario {
    pub scenario: FlightScenario,
    pub model: LinearModel,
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
    /// `plant = "nonlinear_b747"`: the aircraft flown instead of `model`.
    nonlinear: Option<crate::aircraft::TrimmedB747>,
}

/// Checks a parsed scenario against its model (the one validation of `ftc run` and
/// `ftc check`). Reads the model file if the scenario names one; designs nothing.
pub fn check_scenario(scenario: FlightScenario) -> Result<CheckedScenario, FtcError> {
    let s = &scenario;
    let (model, nonlinear) = match s.simulation.plant.as_str() {
        "linear" => (load_model(s)?, None),
        "nonlinear_b747" => {
            let trim = match (&s.model.aircraft, &s.model.trim) {
                (Some(a), Some(t)) if a == "b747" => t,
                _ => {
                    return Err(FtcError::Input(
                        "simulation.plant = \"nonlinear_b747\" flies the aircraft of [model] aircraft = \"b747\" with trim = { speed, altitude, gamma_deg }; give that [model]".into(),
                    ))
                }
            };
            let (model, plant) =
                crate::aircraft::trimmed_b747(trim.speed, trim.altitude, trim.gamma_deg)?;
            (model, Some(plant))
        }
        other => {
            return Err(FtcError::Input(format!(
                "simulation.plant = \"{other}\": use linear or nonlinear_b747"
            )))
        }
    };
    let (n, m) = (model.n_states(), model.n_inputs());

    // Simulation first: the fault times are checked against its duration.
    let sim = &s.simulation;
    positive("simulation.dt", sim.dt, true, " s")?;
    positive("simulation.duration", sim.duration, true, " s")?;
    if sim.dt > sim.duration {
        return Err(FtcError::Input(format!(
            "simulation.dt = {}: the step is longer than simulation.duration = {} s",
            sim.dt, sim.duration
        )));
    }
    let steps = sim.duration / sim.dt;
    if steps > MAX_STEPS {
        return Err(FtcError::Input(format!(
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
        return Err(FtcError::Input(
            "simulation.record_every: must be at least 1".into(),
        ));
    }
    let x0 = if sim.x0.is_empty() {
        vec![0.0; n]
    } else {
        sim.x0.clone()
    };
    if x0.len() != n {
        return Err(FtcError::Input(format!(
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
                return Err(FtcError::Input(format!(
                    "{key}.{name}: the limits of `{name}` are given twice"
                )));
            }
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(FtcError::Input(format!(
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
    };

    // Weights and the bank.
    let q = diagonal_weight(
        "controllers.q_diag",
        &s.controllers.q_diag,
        n,
        crate::inputs::Weight::State,
    )?;
    let r = diagonal_weight(
        "controllers.r_diag",
        &s.controllers.r_diag,
        m,
        crate::inputs::Weight::Input,
    )?;
    if s.controllers.bank.is_empty() {
        return Err(FtcError::Input(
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
            return Err(FtcError::Input(format!(
                "controllers.bank[{i}].name: `{}` is used twice",
                g.name()
            )));
        }
    }

    // Sensors.
    let c = match &s.sensors.c {
        Some(rows) => ftc_core::matrix::from_rows("C", rows)
            .map_err(|e| FtcError::Input(format!("sensors.C: {e}")))?,
        None => faer::Mat::identity(n, n),
    };
    if c.ncols() != n {
        return Err(FtcError::Input(format!(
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
            return Err(FtcError::Input(format!(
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
                return Err(FtcError::Input(format!(
                    "{key}.output = {}: the sensors have outputs 0..{}",
                    f.output,
                    p.saturating_sub(1)
                )));
            }
            onset_in_flight(&format!("{key}.start_time"), f.start_time, sim.duration)?;
            let need = |v: Option<f64>, what: &str| v.ok_or_else(|| FtcError::Input(format!("{key}: kind `{}` needs `{what}`", f.kind)));
            let kind = match f.kind.as_str() {
                "bias" => SensorFaultKind::Bias { value: need(f.value, "value")? },
                "drift" => SensorFaultKind::Drift { rate: need(f.rate, "rate")? },
                "loss_of_accuracy" => SensorFaultKind::LossOfAccuracy { bound: need(f.bound, "bound")? },
                "freezing" => SensorFaultKind::Freezing,
                other => return Err(FtcError::Input(format!("{key}.kind: `{other}` is not a sensor fault; use bias, drift, loss_of_accuracy or freezing"))),
            };
            Ok(SensorFault { output: f.output, start_time: f.start_time, kind })
        })
        .collect::<Result<Vec<_>, FtcError>>()?;
    let sensors = SensorModel::new(c.as_ref(), noise, sensor_faults)
        .map_err(|e| FtcError::Input(format!("sensors: {e}")))?;

    // FDI.
    let f = &s.fdi;
    positive("fdi.alpha", f.alpha, true, " 1/s")?;
    let channels = f
        .channels
        .iter()
        .enumerate()
        .map(|(i, a)| input_index(&model, a, &format!("fdi.channels[{i}]")))
        .collect::<Result<Vec<_>, _>>()?;
    let inverse = match f.inverse.as_str() {
        "exact" => InputInverse::Exact {
            max_condition: f.max_condition.unwrap_or(1e6),
        },
        "truncated" => InputInverse::Truncated {
            relative_tolerance: f.truncation_tolerance.unwrap_or(1e-6),
        },
        other => {
            return Err(FtcError::Input(format!(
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
        let i = input_index(&model, name, "fdi.channel_thresholds")?;
        if !channels.contains(&i) {
            return Err(FtcError::Input(format!(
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
    let detector = FaultDetector::new(&channels, channel_thresholds, settings, f.alpha, sim.dt)
        .map_err(|e| FtcError::Input(format!("fdi: {e}")))?;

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
    let default_run = crate::scenario::RunSpec {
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
            return Err(FtcError::Input(format!(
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
                        FtcError::Input(format!(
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
                    .ok_or_else(|| FtcError::Input(format!("supervisor.improper[{i}].controller: `{}` is not in the bank of run `{}`", sp.controller, rs.label)))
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
    let labels: Vec<&str> = runs.iter().map(|r| r.spec.label.as_str()).collect();
    crate::plots::check_plots(s, &model, &channels, tracked_state, &labels)?;
    check_recorded_work(
        &s.simulation,
        runs.len(),
        // t, x, u commanded and applied, three series per channel, controller, reference
        1 + n + 2 * m + 3 * channels.len() + 2,
    )?;
    Ok(CheckedScenario {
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
        scenario,
        nonlinear,
    })
}

/// Builds and flies every run of a scenario: [`check_scenario`], then [`fly_checked`].
pub fn fly(scenario: FlightScenario) -> Result<Flown, FtcError> {
    fly_checked(check_scenario(scenario)?)
}

/// Designs the bank of a checked scenario and flies every run.
pub fn fly_checked(checked: CheckedScenario) -> Result<Flown, FtcError> {
    let CheckedScenario {
        scenario,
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
        nonlinear,
    } = checked;
    let s = &scenario;
    let (n, m) = (model.n_states(), model.n_inputs());
    let sim = &s.simulation;
    let gains = gains
        .iter()
        .map(|g| design_gain(g, &model, &q, &r, s.controllers.sweep_grid))
        .collect::<Result<Vec<_>, _>>()?;
    ControllerBank::new(gains.clone(), n, m)
        .map_err(|e| FtcError::Input(format!("controllers.bank: {e}")))?;
    let fdi_err = |e: fdi_observer::FdiError| FtcError::Input(format!("fdi: {e}"));
    let probe = ResidualGenerator::new(
        model.a.as_ref(),
        model.b.as_ref(),
        c.as_ref(),
        &residual_design,
    )
    .map_err(fdi_err)?;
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
            .map_err(|e| FtcError::Input(format!("{key}.controllers: {e}")))?;
        let supervisor = SupervisorConfig {
            detection_delay: s.supervisor.detection_delay,
            switching_delay: s.supervisor.switching_delay,
            min_dwell: s.supervisor.min_dwell,
            level_tolerance: s.supervisor.level_tolerance,
            improper,
        };
        let residual = ResidualGenerator::new(
            model.a.as_ref(),
            model.b.as_ref(),
            c.as_ref(),
            &residual_design,
        )
        .map_err(fdi_err)?;
        let stepper: Box<dyn fdi_observer::Stepper + '_> = match &nonlinear {
            None => Box::new(
                ZohStepper::from_model(&model, sim.dt)
                    .map_err(|e| FtcError::Input(format!("simulation: {e}")))?,
            ),
            // One RK4 step per sample: the aircraft's fastest mode (roll, about 1 s) is
            // far slower than the sample times the check allows.
            Some(plant) => Box::new(
                fdi_observer::Rk4Stepper::new(plant, sim.dt, 1)
                    .map_err(|e| FtcError::Input(format!("simulation: {e}")))?,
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
        .map_err(|e| FtcError::Input(format!("{key}: {e}")))?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(rs.seed.unwrap_or(sim.seed));
        let mut series = TimeSeries::every(sim.record_every);
        let outcome = cl
            .run(&mut rng, &mut series)
            .map_err(|e| FtcError::Input(format!("{key}: {e}")))?;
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
    Ok(Flown {
        residual: probe.report().clone(),
        scenario,
        model,
        channels,
        thresholds,
        tracked_state,
        bank: gains,
        runs,
    })
}

fn write_csv(flown: &Flown, run: &RunResult, path: &Path) -> Result<(), FtcError> {
    let model = &flown.model;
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
    for &c in &flown.channels {
        let _ = write!(s, ",r_{}", model.inputs[c].name);
    }
    for &c in &flown.channels {
        let _ = write!(s, ",r_filtered_{}", model.inputs[c].name);
    }
    for &c in &flown.channels {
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
    std::fs::write(path, s)
        .map_err(|e| FtcError::Input(format!("cannot write {}: {e}", path.display())))
}

/// Prefixes an input error with the file it is about.
pub(crate) fn in_file(path: &Path, e: FtcError) -> FtcError {
    match e {
        FtcError::Input(msg) => FtcError::Input(format!("{}: {msg}", path.display())),
        other => other,
    }
}

/// Designs, flies and reports a checked scenario into `out` (CSVs and plots; the caller
/// writes the summary); `path` names it in errors.
pub fn run_checked(checked: CheckedScenario, path: &Path, out: &Path) -> Result<Summary, FtcError> {
    let flown = fly_checked(checked).map_err(|e| in_file(path, e))?;
    std::fs::create_dir_all(out)
        .map_err(|e| FtcError::Input(format!("cannot create {}: {e}", out.display())))?;
    let model = &flown.model;
    let input = |i: usize| model.inputs[i].name.clone();
    let mut files = vec![];
    let mut detections = vec![];
    let mut switches = vec![];
    let mut max_abs: BTreeMap<String, f64> = BTreeMap::new();
    let mut runs = vec![];
    for run in &flown.runs {
        let csv = format!("{}.csv", slug(&run.label));
        write_csv(&flown, run, &out.join(&csv))?;
        files.push(csv.clone());
        for d in &run.outcome.detections {
            detections.push(DetectionOut {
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
            switches.push(SwitchOut {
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
        runs.push(RunOut {
            label: run.label.clone(),
            controllers: run.controllers.clone(),
            stop: run.outcome.stop,
            final_time: run.outcome.final_time,
            final_controller: run.controllers[run.outcome.final_controller].clone(),
            max_abs_state: per_run,
            csv,
        });
    }
    files.extend(crate::plots::render(&flown, out)?);
    let summary = Summary {
        scenario: flown.scenario.scenario.name.clone(),
        title: flown.scenario.scenario.title.clone(),
        thesis: flown.scenario.scenario.thesis.clone(),
        model: model.name.clone(),
        detections,
        switches,
        max_abs_state: max_abs,
        runs,
        residual: flown.residual.clone(),
        bank: flown
            .bank
            .iter()
            .map(|g| GainOut {
                name: g.name.clone(),
                origin: g.origin.clone(),
                designed_for: g
                    .designed_for
                    .iter()
                    .map(|d| DesignedForOut {
                        actuator: input(d.input),
                        eps_max: d.eps_max,
                    })
                    .collect(),
                verified_max_real_part: g.verified_max_real_part,
            })
            .collect(),
        files,
    };
    Ok(summary)
}
