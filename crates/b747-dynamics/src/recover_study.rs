//! A scenario's `[recoverability]` and the file of `ftc recover`: the condition, the faults
//! (the keys of `[[campaign.faults]]`, with numbers), an optional sweep of one fault
//! parameter, its checks (errors name the key) and its report (`ftc recover --json`).

use crate::aircraft::{input, state, Aircraft};
use crate::damage::DamageSpec;
use crate::recover::{recoverability, Authority, RecoverError, Recovery};
use crate::stabilizable::Stabilizability;
use ftc_core::injection::ActuatorFaultKind;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use thiserror::Error;

/// The most values a sweep may have (each is one constrained trim, plus the bisection of each
/// change of the answer).
pub const MAX_SWEEP_VALUES: usize = 400;
/// Bisection steps per boundary (the interval between two sweep values shrinks by 2^-30).
const BISECTION_STEPS: usize = 30;

/// `[recoverability]` as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecoverabilitySpec {
    /// True airspeed, m/s.
    pub speed: f64,
    /// Altitude, m.
    pub altitude: f64,
    /// Flight-path angle, degrees.
    #[serde(default)]
    pub gamma_deg: f64,
    /// `[[recoverability.faults]]`.
    #[serde(default)]
    pub faults: Vec<RecoverFault>,
    /// `[recoverability.sweep]`.
    #[serde(default)]
    pub sweep: Option<SweepSpec>,
    /// `[recoverability.damage]`: airframe damage trimmed with the faults
    /// ([`crate::damage::DamageSpec`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damage: Option<DamageSpec>,
}

/// `[[recoverability.faults]]`: an input, a kind of `ftc_core::injection`, its parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecoverFault {
    /// An input name: elevator, aileron, rudder, stabilizer, engine1..4.
    pub input: String,
    /// A kind of `ftc_core::injection::ACTUATOR_FAULT_KINDS`.
    pub kind: String,
    /// Onset, s: accepted (the keys of `[[campaign.faults]]`) and not used, the trim being
    /// the steady state after the onset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_time: Option<f64>,
    /// The kind's parameters.
    #[serde(flatten)]
    pub parameters: BTreeMap<String, f64>,
}

/// `[recoverability.sweep]`: `path = "faults[i].<parameter>"` (or `"damage.severity"`) and
/// its values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// `faults[i].<parameter>`.
    pub path: String,
    /// The values, in increasing order.
    pub values: Vec<f64>,
}

/// What is wrong with `[recoverability]`: the key and why.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{key}: {message}")]
pub struct RecoverSpecError {
    /// The key path, e.g. `recoverability.faults[0].position`.
    pub key: String,
    /// What is wrong, with the numbers.
    pub message: String,
}

/// A checked `[recoverability]`.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckedRecoverability {
    /// The spec as written.
    pub spec: RecoverabilitySpec,
    faults: Vec<(usize, ActuatorFaultKind)>,
    sweep: Option<(usize, String, Vec<f64>)>,
    /// The values of a `damage.severity` sweep.
    severity_sweep: Option<Vec<f64>>,
}

/// A sweep's values: between 1 and [`MAX_SWEEP_VALUES`] of them, increasing.
fn check_sweep_values(values: &[f64], vkey: &str) -> Result<(), RecoverSpecError> {
    if values.is_empty() || values.len() > MAX_SWEEP_VALUES {
        return Err(err(
            vkey,
            format!(
                "{} values; give between 1 and {MAX_SWEEP_VALUES}",
                values.len()
            ),
        ));
    }
    for (k, w) in values.windows(2).enumerate() {
        if w[0].is_nan() || w[1].is_nan() || w[0] >= w[1] {
            return Err(err(
                format!("{vkey}[{}]", k + 1),
                format!("{} after {}: the values must increase", w[1], w[0]),
            ));
        }
    }
    Ok(())
}

fn err(key: impl Into<String>, message: impl Into<String>) -> RecoverSpecError {
    RecoverSpecError {
        key: key.into(),
        message: message.into(),
    }
}

fn build_kind(
    f: &RecoverFault,
    override_param: Option<(&str, f64)>,
    key: &str,
) -> Result<ActuatorFaultKind, RecoverSpecError> {
    let given: Vec<&str> = f.parameters.keys().map(|s| s.as_str()).collect();
    ActuatorFaultKind::from_parameters(&f.kind, &given, |name| match override_param {
        Some((p, v)) if p == name => Some(v),
        _ => f.parameters.get(name).copied(),
    })
    .map_err(|e| err(key, e.to_string()))
}

impl RecoverabilitySpec {
    /// Checks every key (the same checks for `ftc check` and `ftc run`); `section` is the
    /// prefix of the key paths (`recoverability`).
    pub fn check(&self, section: &str) -> Result<CheckedRecoverability, RecoverSpecError> {
        let range = |key: &str, v: f64, lo: f64, hi: f64, unit: &str| {
            if v.is_finite() && (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(err(
                    format!("{section}.{key}"),
                    format!("{v} {unit} is outside [{lo}, {hi}] {unit}"),
                ))
            }
        };
        range("speed", self.speed, 50.0, 320.0, "m/s")?;
        range("altitude", self.altitude, 0.0, 20_000.0, "m")?;
        range("gamma_deg", self.gamma_deg, -30.0, 30.0, "deg")?;
        let mut faults = Vec::new();
        for (i, f) in self.faults.iter().enumerate() {
            let key = format!("{section}.faults[{i}]");
            let index = input::NAMES
                .iter()
                .position(|n| *n == f.input)
                .ok_or_else(|| {
                    err(
                        format!("{key}.input"),
                        format!(
                            "`{}` is not an input of the aircraft ({})",
                            f.input,
                            input::NAMES.join(", ")
                        ),
                    )
                })?;
            if let Some((j, _)) = faults.iter().find(|(j, _)| *j == index) {
                let _ = j;
                return Err(err(
                    format!("{key}.input"),
                    format!("a second fault on the {}", f.input),
                ));
            }
            if let Some(t) = f.start_time {
                if !(t.is_finite() && t >= 0.0) {
                    return Err(err(
                        format!("{key}.start_time"),
                        format!("{t} s must be a finite time >= 0"),
                    ));
                }
            }
            faults.push((index, build_kind(f, None, &key)?));
        }
        if let Some(d) = &self.damage {
            d.resolve(&Aircraft::b747(), None, &format!("{section}.damage"))
                .map_err(|e| err(e.key, e.message))?;
        }
        let mut severity_sweep = None;
        let sweep = match &self.sweep {
            None => None,
            Some(s) if s.path == "damage.severity" => {
                let Some(d) = &self.damage else {
                    return Err(err(
                        format!("{section}.sweep.path"),
                        "`damage.severity` needs a [recoverability.damage] table".to_string(),
                    ));
                };
                let vkey = format!("{section}.sweep.values");
                check_sweep_values(&s.values, &vkey)?;
                for (k, &v) in s.values.iter().enumerate() {
                    d.resolve(&Aircraft::b747(), Some(v), &format!("{section}.damage"))
                        .map_err(|e| err(format!("{vkey}[{k}]"), e.message))?;
                }
                severity_sweep = Some(s.values.clone());
                None
            }
            Some(s) => {
                let key = format!("{section}.sweep.path");
                let bad = || {
                    err(
                        key.clone(),
                        format!(
                            "`{}` is not `faults[i].<parameter>` of one of the {} faults (or `damage.severity`)",
                            s.path,
                            self.faults.len()
                        ),
                    )
                };
                let rest = s.path.strip_prefix("faults[").ok_or_else(bad)?;
                let (index, param) = rest.split_once("].").ok_or_else(bad)?;
                let i: usize = index.parse().map_err(|_| bad())?;
                let f = self.faults.get(i).ok_or_else(bad)?;
                let (_, table) = ActuatorFaultKind::parameters_of(&f.kind).ok_or_else(bad)?;
                if !table.iter().any(|p| p.name == param) {
                    return Err(err(
                        key,
                        format!(
                            "kind `{}` has no parameter `{param}` (it takes: {})",
                            f.kind,
                            table.iter().map(|p| p.name).collect::<Vec<_>>().join(", ")
                        ),
                    ));
                }
                let vkey = format!("{section}.sweep.values");
                check_sweep_values(&s.values, &vkey)?;
                for (k, &v) in s.values.iter().enumerate() {
                    build_kind(f, Some((param, v)), &format!("{vkey}[{k}]"))?;
                }
                Some((i, param.to_string(), s.values.clone()))
            }
        };
        Ok(CheckedRecoverability {
            spec: self.clone(),
            faults,
            sweep,
            severity_sweep,
        })
    }
}

/// One point of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepPoint {
    /// The parameter's value.
    pub value: f64,
    /// Whether a trim exists.
    pub recoverable: bool,
    /// The trim's 8 inputs when it exists (Appendix B order, units of `ftc trim --json`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub u: Option<[f64; 8]>,
    /// The smallest axis margin of the authority left, N m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_margin: Option<f64>,
    /// Why not, when no trim exists.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
}

/// The trim of a report (`x`, `u`, residual).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrimSummary {
    /// The 10 thesis states.
    pub x: [f64; 10],
    /// The 8 inputs (surfaces rad, engines in units of 0.01 N).
    pub u: [f64; 8],
    /// Largest |xdot| of the six force and moment equations.
    pub residual: f64,
    /// Inputs and attitude unknowns on a limit.
    pub on_limit: Vec<&'static str>,
}

/// The report of `[recoverability]` (`ftc recover --json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecoverabilityReport {
    /// True airspeed, m/s.
    pub speed: f64,
    /// Altitude, m.
    pub altitude: f64,
    /// Flight-path angle, degrees.
    pub gamma_deg: f64,
    /// The state names of `trim.x`.
    pub states: [&'static str; 10],
    /// The input names of `trim.u`.
    pub inputs: [&'static str; 8],
    /// Whether a trim exists within every limit, with the faults as given.
    pub recoverable: bool,
    /// The trim when it exists.
    pub trim: Option<TrimSummary>,
    /// The trim's residual (null without a trim).
    pub residual: Option<f64>,
    /// The authority left at it.
    pub authority: Option<Authority>,
    /// The PBH test of the trim's unstable modes against the healthy effectors (null
    /// without a trim).
    pub stability: Option<Stabilizability>,
    /// Why not, when no trim exists or no effector reaches one of its unstable modes.
    pub message: Option<String>,
    /// The sweep's parameter path.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sweep_path: Option<String>,
    /// One point per sweep value.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sweep: Option<Vec<SweepPoint>>,
    /// The parameter values where the answer changes, located by bisection between the
    /// sweep values that straddle each change (to 2^-30 of their spacing).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub boundary: Option<Vec<f64>>,
    /// The airframe damage trimmed with the faults (at the spec's severity), when there is
    /// one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damage: Option<ftc_core::injection::AirframeDamage>,
}

impl CheckedRecoverability {
    fn with_value(
        &self,
        value: Option<f64>,
    ) -> Result<Vec<(usize, ActuatorFaultKind)>, RecoverError> {
        let mut faults = self.faults.clone();
        if let (Some(v), Some((i, param, _))) = (value, &self.sweep) {
            let f = &self.spec.faults[*i];
            if let Ok(k) = build_kind(f, Some((param, v)), "") {
                faults[*i].1 = k;
            }
        }
        Ok(faults)
    }

    fn evaluate(&self, ac: &Aircraft, value: Option<f64>) -> Result<Recovery, RecoverError> {
        let s = &self.spec;
        let damaged;
        let ac = match &s.damage {
            None => ac,
            Some(d) => {
                let severity = if self.severity_sweep.is_some() {
                    value
                } else {
                    None
                };
                damaged = d
                    .damaged(ac, severity, "recoverability.damage")
                    .map_err(|e| RecoverError::Damage {
                        message: e.to_string(),
                    })?;
                &damaged
            }
        };
        recoverability(
            ac,
            s.speed,
            s.altitude,
            s.gamma_deg.to_radians(),
            &self.with_value(value)?,
        )
    }

    /// Trims with the faults as given, then at every sweep value, and bisects each change.
    pub fn run(&self, ac: &Aircraft) -> Result<RecoverabilityReport, RecoverError> {
        let s = &self.spec;
        let base = self.evaluate(ac, None)?;
        let mut report = RecoverabilityReport {
            speed: s.speed,
            altitude: s.altitude,
            gamma_deg: s.gamma_deg,
            states: state::NAMES,
            inputs: input::NAMES,
            recoverable: base.recoverable,
            trim: base.trim.as_ref().map(|t| TrimSummary {
                x: t.x,
                u: t.u,
                residual: t.residual,
                on_limit: t.on_limit.clone(),
            }),
            residual: base.trim.as_ref().map(|t| t.residual),
            authority: base.authority.clone(),
            stability: base.stability.clone(),
            message: base.message.clone(),
            sweep_path: None,
            sweep: None,
            boundary: None,
            damage: match &s.damage {
                Some(d) => Some(d.resolve(ac, None, "recoverability.damage").map_err(|e| {
                    RecoverError::Damage {
                        message: e.to_string(),
                    }
                })?),
                None => None,
            },
        };
        let values = self
            .sweep
            .as_ref()
            .map(|(_, _, v)| v)
            .or(self.severity_sweep.as_ref());
        if let Some(values) = values {
            let mut points = Vec::with_capacity(values.len());
            for &v in values {
                let r = self.evaluate(ac, Some(v))?;
                points.push(SweepPoint {
                    value: v,
                    recoverable: r.recoverable,
                    u: r.trim.as_ref().map(|t| t.u),
                    min_margin: r.authority.as_ref().map(|a| a.min_margin),
                    message: r.message,
                });
            }
            let mut boundary = Vec::new();
            for w in points.windows(2) {
                if w[0].recoverable != w[1].recoverable {
                    let (mut lo, mut hi) = (w[0].value, w[1].value);
                    for _ in 0..BISECTION_STEPS {
                        let mid = 0.5 * (lo + hi);
                        let r = self.evaluate(ac, Some(mid))?;
                        if r.recoverable == w[0].recoverable {
                            lo = mid;
                        } else {
                            hi = mid;
                        }
                    }
                    boundary.push(0.5 * (lo + hi));
                }
            }
            report.sweep_path = Some(s.sweep.as_ref().map(|x| x.path.clone()).unwrap_or_default());
            report.sweep = Some(points);
            report.boundary = Some(boundary);
        }
        Ok(report)
    }
}

impl RecoverabilityReport {
    /// The text of `ftc recover`: [`RecoverabilityReport::lines`], one a line.
    pub fn to_text(&self) -> String {
        let mut s = self.lines().join("\n");
        s.push('\n');
        s
    }

    /// The key numbers as text lines.
    pub fn lines(&self) -> Vec<String> {
        let mut out = vec![format!(
            "recoverability at V = {} m/s, h = {} m, gamma = {} deg: {}",
            self.speed,
            self.altitude,
            self.gamma_deg,
            if self.recoverable {
                "recoverable"
            } else {
                "not recoverable"
            }
        )];
        if let Some(t) = &self.trim {
            out.push(format!(
                "trim: alpha {:.3} deg, beta {:.3} deg, phi {:.3} deg, theta {:.3} deg; residual {:.1e}",
                t.x[state::ALPHA].to_degrees(),
                t.x[state::BETA].to_degrees(),
                t.x[state::PHI].to_degrees(),
                t.x[state::THETA].to_degrees(),
                t.residual
            ));
            out.push(format!(
                "surfaces: elevator {:.3}, aileron {:.3}, rudder {:.3}, stabilizer {:.3} deg; thrust {:.0}, {:.0}, {:.0}, {:.0} N",
                t.u[0].to_degrees(),
                t.u[1].to_degrees(),
                t.u[2].to_degrees(),
                t.u[3].to_degrees(),
                t.u[4] * 0.01,
                t.u[5] * 0.01,
                t.u[6] * 0.01,
                t.u[7] * 0.01
            ));
            if !t.on_limit.is_empty() {
                out.push(format!("on a limit: {}", t.on_limit.join(", ")));
            }
        }
        if let Some(a) = &self.authority {
            out.push(format!(
                "authority left (N m): roll +{:.3e}/-{:.3e}, pitch +{:.3e}/-{:.3e}, yaw +{:.3e}/-{:.3e}",
                a.plus[0], a.minus[0], a.plus[1], a.minus[1], a.plus[2], a.minus[2]
            ));
        }
        if let Some(st) = &self.stability {
            out.push(stability_line(st));
        }
        if let Some(m) = &self.message {
            out.push(m.clone());
        }
        if let (Some(p), Some(points)) = (&self.sweep_path, &self.sweep) {
            let k = points.iter().filter(|p| p.recoverable).count();
            out.push(format!(
                "sweep of {p}: {k} of {} values recoverable",
                points.len()
            ));
            if let Some(b) = &self.boundary {
                let text: Vec<String> = b.iter().map(|v| format!("{v:.6}")).collect();
                out.push(format!(
                    "boundary: {}",
                    if text.is_empty() {
                        "none within the sweep".to_string()
                    } else {
                        text.join(", ")
                    }
                ));
            }
        }
        out
    }
}

/// The PBH test in one line: every unstable mode of the trim and whether it is reached.
fn stability_line(st: &Stabilizability) -> String {
    if st.unstable_modes.is_empty() {
        return "unstable modes at the trim: none".into();
    }
    let modes: Vec<String> = st
        .unstable_modes
        .iter()
        .map(|m| {
            let at = if m.im > 0.0 {
                format!("{:+.4} ± {:.4}j 1/s", m.re, m.im)
            } else {
                format!("{:+.4} 1/s", m.re)
            };
            let by = if m.reached { "reached" } else { "not reached" };
            format!(
                "{at} ({by} by the effectors left, PBH margin {:.1e})",
                m.pbh_margin
            )
        })
        .collect();
    format!("unstable modes at the trim: {}", modes.join("; "))
}
