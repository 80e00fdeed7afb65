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
//! The fault detection itself is not simulated here: the thesis treats the FDI mechanism's
//! delay as one of the uncertain parameters of the Monte Carlo (Section 5.4), and the
//! observer of `fdi-observer` cannot tell the elevator from the stabilizer (the two B0
//! columns are nearly parallel, condition number 2586), which is the actuator pair of
//! Figures 5.7 and 5.8.

use crate::campaign::{text_fingerprint, CampaignError, CampaignPlan, Cell, TrialOutcome};
use crate::judge::{Continue, JudgeError, JudgeSettings, TrialJudge};
use b747_dynamics::{state, trim, ActuatedB747, Aircraft, DeviationPlant, TrimRequest, N_STATES};
use faer::Mat;
use fdi_observer::design::{nominal_gain, reconfigurable_gain};
use fdi_observer::{BankedGain, Rk4Stepper, Stepper, ZohStepper};
use ftc_core::fault::ActuatorFault;
use ftc_core::injection::{ActuatorFaultKind, FaultSchedule, ScheduledFault};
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
    /// Loss of effectiveness of each fault cell, in `[0, 1]` (thesis: 0, 0.1, ..., 1).
    pub fault_levels: Vec<f64>,
    /// The bank: the nominal LQR plus one Theorem 2 gain designed for each of these levels
    /// (thesis: 0.1, ..., 1). Every fault level is flown with every controller.
    pub controller_levels: Vec<f64>,
    /// Flights per cell (thesis: 50).
    pub trials_per_cell: u64,
    pub seed: u64,
    /// Trim condition and integration.
    pub flight: FlightSpec,
    /// Half-widths of the uniform initial deviations from trim, per thesis state (SI units,
    /// radians), e.g. `[0.01, 0.01, 0.01, 2.0, 0.01, 0.01, 0.02, 0.01, 0.0, 10.0]`.
    pub initial_deviation: [f64; 10],
    /// Detection-and-isolation delay `t_d`, drawn uniformly in `[min, max]` seconds.
    pub detection_delay: [f64; 2],
    /// Switching delay `S_d`, seconds (thesis: 0 for Figure 5.7, 5 for Figure 5.8).
    pub switching_delay: f64,
    /// Probability that the switch goes to a different controller of the bank than the cell
    /// names (improper switching, Definition 5.3), chosen uniformly among the others.
    #[serde(default)]
    pub improper_switching_probability: f64,
    /// Diagonal of the LQR state weight `Q` (10 values) and input weight `R` (8 values).
    pub q_diag: Vec<f64>,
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
    /// Fly one trial with pinned draws instead of the campaign (a search's worst case).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replay: Option<crate::search::Replay>,
}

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
    #[error("`{0}` is not an input of the Appendix B model (elevator, aileron, rudder, stabilizer, engine1..4)")]
    UnknownActuator(String),
    #[error("{what} = {value}: {reason}")]
    Invalid {
        what: String,
        value: f64,
        reason: &'static str,
    },
    #[error(
        "q_diag has {q} values and r_diag {r}: they need 10 (one per state) and 8 (one per input)"
    )]
    WeightLengths { q: usize, r: usize },
    #[error("no trim at V = {speed} m/s, h = {altitude} m: {source}")]
    Trim {
        speed: f64,
        altitude: f64,
        #[source]
        source: b747_dynamics::trim::TrimError,
    },
    #[error("the {name} controller could not be designed: {source}")]
    Design {
        name: String,
        #[source]
        source: fdi_observer::DesignFailure,
    },
    /// A cell names a controller the bank does not have.
    #[error("the {name} controller is not in the bank")]
    NotInBank { name: String },
    #[error(transparent)]
    Judge(#[from] JudgeError),
    #[error(transparent)]
    Plan(#[from] CampaignError),
    #[error("{what}: {estimate} is more than the {limit} a campaign may take")]
    TooMuchWork {
        what: &'static str,
        estimate: String,
        limit: String,
    },
    #[error("{0}")]
    Model(String),
}

/// Everything a trial needs that does not change between trials.
pub struct SwitchingFlight {
    pub spec: SwitchingCampaignSpec,
    pub actuator_index: usize,
    /// The nominal LQR first, then one Theorem 2 gain per design level (`u = K x` on the ten
    /// thesis states, deviations from trim).
    pub bank: Vec<BankedGain>,
    plant: DeviationPlant<ActuatedB747>,
    /// The Appendix B uncertainty model, for [`PlantKind::LinearUncertain`].
    uncertain: Option<NormBoundedModel>,
    /// Thesis states at trim (absolute).
    pub x_trim: Vec<f64>,
    pub u_trim: Vec<f64>,
}

/// One sample of a flight, for figures (Figures 5.5 and 5.6).
#[derive(Debug, Clone, Copy)]
pub struct FlightSample<'a> {
    pub t: f64,
    /// Thesis states, absolute.
    pub x: &'a [f64],
    pub xdot: &'a [f64],
    pub u_applied: &'a [f64],
    pub controller: usize,
    pub load_factor: f64,
}

impl SwitchingFlight {
    /// Trims the aircraft and designs the bank; checks the spec's numbers first.
    pub fn new(spec: SwitchingCampaignSpec) -> Result<Self, FlightError> {
        let design_model = spec
            .design_model
            .unwrap_or(DesignModel::for_plant(spec.plant));
        let model = LinearModel::from_toml_str(design_model.toml())
            .map_err(|e| FlightError::Model(e.to_string()))?;
        let actuator_index = model
            .input_index(&spec.actuator)
            .ok_or_else(|| FlightError::UnknownActuator(spec.actuator.clone()))?;
        check_spec(&spec)?;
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
        let actuated = ActuatedB747::new(ac);
        let full_trim = actuated.steady_state(&point.x, &point.u);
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
            let name = format!("{}_{:.0}", spec.actuator, level * 100.0);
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
        Ok(Self {
            spec,
            actuator_index,
            bank,
            plant,
            uncertain,
            x_trim: point.x.to_vec(),
            u_trim,
        })
    }

    /// The cells of the campaign: every fault level with every controller of the bank, and
    /// the experiment that decides each trial (the whole spec after defaults, which aircraft
    /// and model data, the trim point, every gain of the bank) with the ranges of the drawn
    /// values, so that records of another experiment are never resumed or merged.
    /// The model the bank was designed on.
    pub fn design_model(&self) -> DesignModel {
        self.spec
            .design_model
            .unwrap_or(DesignModel::for_plant(self.spec.plant))
    }

    pub fn plan(&self, name: &str) -> CampaignPlan {
        let cells = self
            .spec
            .fault_levels
            .iter()
            .flat_map(|&fault| {
                self.bank.iter().map(move |g| Cell {
                    fault,
                    controller: g.name.clone(),
                })
            })
            .collect();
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
        let mut spec = self.spec.clone();
        spec.search = None;
        let experiment = serde_json::json!({
            "spec": spec,
            "design_model_fnv1a": text_fingerprint(self.design_model().toml()),
            "aircraft_data_fnv1a": text_fingerprint(b747_dynamics::data::B747_TOML),
            "trim": { "x": self.x_trim, "u": self.u_trim },
            "bank": bank,
        });
        let mut plan = CampaignPlan::new(name, self.spec.seed, cells, self.spec.trials_per_cell);
        plan.experiment = experiment;
        plan.drawn_ranges = self.drawn_ranges();
        plan
    }

    /// What [`SwitchingFlight::fly`] draws, and the interval each value lies in.
    fn drawn_ranges(&self) -> BTreeMap<String, [f64; 2]> {
        let spec = &self.spec;
        let mut ranges = BTreeMap::new();
        for (i, &half) in spec.initial_deviation.iter().enumerate() {
            ranges.insert(format!("x0_{}", state::NAMES[i]), [-half, half]);
        }
        let [td_min, td_max] = spec.detection_delay;
        ranges.insert("detection_delay".into(), [td_min, td_max]);
        // Rounded additions are monotone: the ends bound every drawn switch time.
        ranges.insert(
            "switch_time".into(),
            [
                spec.flight.fault_time + td_min + spec.switching_delay,
                spec.flight.fault_time + td_max + spec.switching_delay,
            ],
        );
        ranges.insert("improper".into(), [0.0, 1.0]);
        ranges.insert(
            "switched_to".into(),
            [0.0, self.bank.len().saturating_sub(1) as f64],
        );
        if self.uncertain.is_some() {
            ranges.insert("delta1_max_abs".into(), [0.0, 1.0]);
            ranges.insert("delta2_max_abs".into(), [0.0, 1.0]);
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
        let spec = &self.spec;
        let target = self
            .bank
            .iter()
            .position(|g| g.name == cell.controller)
            .ok_or_else(|| FlightError::NotInBank {
                name: cell.controller.clone(),
            })?;
        // Draws, always in the same order so that a trial is a function of its stream.
        let mut drawn = BTreeMap::new();
        let mut x = vec![0.0; N_STATES];
        for (i, half) in spec.initial_deviation.iter().enumerate() {
            // `check_spec` keeps the half-widths finite, so the width 2 h is finite too.
            x[i] = if *half > 0.0 {
                uniform(rng, -half, *half)?
            } else {
                0.0
            };
            let name = format!("x0_{}", state::NAMES[i]);
            if let Some(&v) = pins.get(&name) {
                x[i] = v;
            }
            drawn.insert(name, x[i]);
        }
        let [td_min, td_max] = spec.detection_delay;
        let mut detection_delay = if td_max > td_min {
            uniform(rng, td_min, td_max)?
        } else {
            td_min
        };
        if let Some(&v) = pins.get("detection_delay") {
            detection_delay = v;
        }
        let improper_draw: f64 = rng.random();
        let improper = improper_draw < spec.improper_switching_probability && self.bank.len() > 1;
        let other: usize = rng.random_range(0..self.bank.len().max(2) - 1);
        let switched_to = if improper {
            if other >= target {
                other + 1
            } else {
                other
            }
        } else {
            target
        };
        let switch_time = spec.flight.fault_time + detection_delay + spec.switching_delay;

        let mut faults = if cell.fault > 0.0 {
            FaultSchedule::new(
                vec![ScheduledFault {
                    input: self.actuator_index,
                    start_time: spec.flight.fault_time,
                    kind: ActuatorFaultKind::LossOfEffectiveness { eps: cell.fault },
                }],
                self.plant.input_dim(),
            )
            .map_err(|e| FlightError::Model(e.to_string()))?
        } else {
            FaultSchedule::healthy()
        };
        let mut stepper: Box<dyn Stepper + '_> = match &self.uncertain {
            None => Box::new(
                Rk4Stepper::new(&self.plant, spec.flight.dt, 1)
                    .map_err(|e| FlightError::Model(e.to_string()))?,
            ),
            Some(model) => {
                let sample = model
                    .sample(rng)
                    .map_err(|e| FlightError::Model(e.to_string()))?;
                drawn.insert("delta1_max_abs".to_string(), sample.delta1.norm_max());
                drawn.insert("delta2_max_abs".to_string(), sample.delta2.norm_max());
                Box::new(
                    ZohStepper::new(sample.a.as_ref(), sample.b.as_ref(), spec.flight.dt)
                        .map_err(|e| FlightError::Model(e.to_string()))?,
                )
            }
        };
        // The nonlinear plant carries actuator and engine states after the ten thesis states.
        x.resize(stepper.state_dim(), 0.0);
        let weights: [f64; N_STATES] = std::array::from_fn(|i| spec.q_diag[i]);
        let reference: [f64; N_STATES] = std::array::from_fn(|i| self.x_trim[i]);
        let mut judge = TrialJudge::new(spec.judge, spec.flight.duration)?.with_reference(
            reference,
            weights,
            spec.flight.duration,
        )?;
        let steps = (spec.flight.duration / spec.flight.dt).round() as usize;
        let mut u = vec![0.0; stepper.input_dim()];
        let mut xdot = vec![0.0; stepper.state_dim()];
        let mut absolute = [0.0; N_STATES];
        let mut active = 0usize;
        for step in 0..=steps {
            let t = step as f64 * spec.flight.dt;
            if t >= switch_time - 1e-9 {
                active = switched_to;
            }
            // u = K x on the thesis states (deviations), the fault at the plant input.
            let k = &self.bank[active].k;
            for (i, ui) in u.iter_mut().enumerate() {
                let mut s = 0.0;
                for j in 0..N_STATES {
                    s += k[(i, j)] * x[j];
                }
                *ui = s;
            }
            // Faults act on the surface deflection the actuator is asked for (absolute), so a
            // loss of effectiveness scales the whole deflection, trim included.
            for (ui, trim) in u.iter_mut().zip(&self.u_trim) {
                *ui += trim;
            }
            faults.apply(t, &mut u);
            for (ui, trim) in u.iter_mut().zip(&self.u_trim) {
                *ui -= trim;
            }
            stepper.derivative(t, &x, &u, &mut xdot);
            for i in 0..N_STATES {
                absolute[i] = self.x_trim[i] + x[i];
            }
            let load_factor = load_factor(&absolute, &xdot[..N_STATES]);
            observe(&FlightSample {
                t,
                x: &absolute,
                xdot: &xdot[..N_STATES],
                u_applied: &u,
                controller: active,
                load_factor,
            });
            if judge.observe(t, &absolute, &xdot[..N_STATES], load_factor)? == Continue::Stop {
                break;
            }
            if step < steps {
                stepper.step(t, &mut x, &u);
            }
        }
        drawn.insert("detection_delay".to_string(), detection_delay);
        drawn.insert("switch_time".to_string(), switch_time);
        drawn.insert("improper".to_string(), if improper { 1.0 } else { 0.0 });
        drawn.insert("switched_to".to_string(), switched_to as f64);
        Ok(TrialOutcome {
            verdict: judge.verdict(),
            drawn,
        })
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
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WorkEstimate {
    pub cells: u64,
    pub flights: u64,
    pub steps_per_flight: u64,
    pub steps: u64,
}

/// Estimates the work of `spec` and refuses what is beyond [`crate::campaign::MAX_TRIALS`],
/// [`MAX_STEPS_PER_FLIGHT`] or [`MAX_CAMPAIGN_STEPS`], with the numbers. `ftc check` and
/// `ftc run` both call it (through [`SwitchingFlight::new`]), so they agree.
pub fn estimate_work(spec: &SwitchingCampaignSpec) -> Result<WorkEstimate, FlightError> {
    let f = &spec.flight;
    let steps = (f.duration / f.dt).round();
    if !(steps.is_finite() && steps <= MAX_STEPS_PER_FLIGHT as f64) {
        return Err(FlightError::TooMuchWork {
            what: "flight.duration / flight.dt",
            estimate: format!("{} / {} = {steps:.3e} steps a flight", f.duration, f.dt),
            limit: format!("{MAX_STEPS_PER_FLIGHT:.0e}"),
        });
    }
    let steps_per_flight = steps as u64 + 1;
    let cells = spec
        .fault_levels
        .len()
        .saturating_mul(spec.controller_levels.len() + 1);
    let flights = crate::campaign::check_trial_count(cells, spec.trials_per_cell)?;
    let steps = flights.saturating_mul(steps_per_flight);
    if steps > MAX_CAMPAIGN_STEPS {
        return Err(FlightError::TooMuchWork {
            what: "the campaign",
            estimate: format!(
                "{flights} flights x {steps_per_flight} steps = {steps:.3e} steps",
                steps = steps as f64
            ),
            limit: format!("{MAX_CAMPAIGN_STEPS:.0e} steps"),
        });
    }
    Ok(WorkEstimate {
        cells: cells as u64,
        flights,
        steps_per_flight,
        steps,
    })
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

fn check_spec(spec: &SwitchingCampaignSpec) -> Result<(), FlightError> {
    let invalid = |what: &str, value: f64, reason| FlightError::Invalid {
        what: what.to_string(),
        value,
        reason,
    };
    for (k, &v) in spec.fault_levels.iter().enumerate() {
        if !(0.0..=1.0).contains(&v) {
            return Err(invalid(
                &format!("fault_levels[{k}]"),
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
    estimate_work(spec)?;
    Ok(())
}
