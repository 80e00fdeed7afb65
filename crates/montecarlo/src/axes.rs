//! Campaigns over any flight: grid axes and random parameters by key path
//! (`[[campaign.axes]]`, `[[campaign.random]]`).
//!
//! A key path names a value of the campaign's flight description, `[campaign]` as the file
//! gives it: `switching_delay`, `flight.duration`, `faults[0].rate`, `q_diag[3]`,
//! `observer.thresholds[0]` (names separated by `.`, an array entry by `[i]`).
//!
//! - A **grid axis** is a path and its values. `fault_level` (the profile's fault axis) and
//!   `controller` (the controller a cell switches to, by its name in the bank) are the
//!   profile's two axes; every other path is set in the spec's serialized value and parsed
//!   back, so each key keeps its own checks and errors. The cells are the cartesian product
//!   of the axes in file order (the first outermost); `fault_level` and `controller`, when not
//!   listed, come after them (today's fault-major order). One [`SwitchingFlight`] (trim and
//!   bank) is built per distinct combination of the non-profile axes, before any trial.
//! - A **random parameter** is a path and a distribution (`uniform`, `normal`, `choice`, as a
//!   fault template's values), drawn per flight in file order before every other draw of the
//!   flight. Only the per-flight values of a flight may be drawn ([`Target`]); a path that
//!   would change the trim or the bank is refused with a pointer to the grid axes.

use crate::campaign::Cell;
use crate::flight::{FlightError, SwitchingCampaignSpec, SwitchingFlight};
use crate::templates::{Distribution, FaultTemplate, Param, SensorFaultTemplate};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The profile's fault axis: the shorthand's loss of effectiveness, or `level_parameter`'s
/// multiplier.
pub const FAULT_LEVEL: &str = "fault_level";
/// The profile's controller axis: the gain of the bank a cell switches to, by name.
pub const CONTROLLER: &str = "controller";
/// The most distinct combinations of non-profile axes a campaign may have (each builds a
/// trim and a bank).
pub const MAX_COMBINATIONS: usize = 256;

/// A value of a grid axis: a number or a string.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum AxisValue {
    /// A number (an integer in the file is read as this number).
    Number(f64),
    /// A string (a bank name, an actuator, ...).
    Text(String),
    /// A table: a whole fault template at `faults[0]`, so that one grid flies different
    /// kinds of fault (`{ input = "rudder", kind = "hard_over", position = 0.44 }`).
    Table(toml::Table),
}

impl std::fmt::Display for AxisValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AxisValue::Number(v) => write!(f, "{v}"),
            AxisValue::Text(s) => write!(f, "{s}"),
            AxisValue::Table(t) => write!(f, "{}", table_label(t)),
        }
    }
}

/// A table's short name: a fault template's `input kind` first, then its other plain
/// values as `key=value` (a drawn value as `key~`), in key order.
fn table_label(t: &toml::Table) -> String {
    let mut parts: Vec<String> = ["input", "sensor", "kind"]
        .iter()
        .filter_map(|k| t.get(*k).and_then(|v| v.as_str()).map(str::to_string))
        .collect();
    for (k, v) in t {
        if matches!(k.as_str(), "input" | "sensor" | "kind") {
            continue;
        }
        parts.push(match v {
            toml::Value::Float(x) => format!("{k}={}", short_number(*x)),
            toml::Value::Integer(x) => format!("{k}={x}"),
            toml::Value::String(x) => format!("{k}={x}"),
            toml::Value::Boolean(x) => format!("{k}={x}"),
            _ => format!("{k}~"),
        });
    }
    parts.join(" ")
}

/// Four significant digits, without trailing zeros.
fn short_number(x: f64) -> String {
    let s = format!("{x:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s.is_empty() || s == "-" {
        "0".into()
    } else {
        s.to_string()
    }
}

impl AxisValue {
    fn to_toml(&self) -> toml::Value {
        match self {
            // An integral number is written as an integer, so that integer keys accept it
            // (and float keys still do).
            AxisValue::Number(v) if v.fract() == 0.0 && v.abs() < 9.0e15 => {
                toml::Value::Integer(*v as i64)
            }
            AxisValue::Number(v) => toml::Value::Float(*v),
            AxisValue::Text(s) => toml::Value::String(s.clone()),
            AxisValue::Table(t) => toml::Value::Table(t.clone()),
        }
    }
}

/// `[[campaign.axes]]`: a key path and the values the grid takes there.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisSpec {
    /// `fault_level`, `controller`, or a key path into `[campaign]`.
    pub path: String,
    /// The values, in profile order.
    pub values: Vec<AxisValue>,
}

/// `[[campaign.random]]`: a key path and the distribution it is drawn from per flight
/// (exactly one of `uniform`, `normal`, `choice`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomSpec {
    /// A per-flight value ([`Target`]): `x0.<state>`, `detection_delay`, `switching_delay`,
    /// `improper_switching_probability`, `flight.fault_time`, `faults[i].<key>`,
    /// `sensor_faults[i].<key>`.
    pub path: String,
    /// Uniform on `[a, b]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uniform: Option<[f64; 2]>,
    /// Normal with `[mean, sd]` (only where the value has no bound: `x0.<state>`, an
    /// unbounded template parameter).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal: Option<[f64; 2]>,
    /// One of the values, each as likely.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub choice: Option<Vec<f64>>,
}

/// What a random parameter sets in a flight.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// `x0.<state>`: the initial deviation from trim of a thesis state (the shorthand's
    /// `initial_deviation` draw is added to it).
    X0(usize),
    /// `detection_delay`: `t_d`, replacing the shorthand's interval.
    DetectionDelay,
    /// `switching_delay`: `S_d` of this flight.
    SwitchingDelay,
    /// `improper_switching_probability` of this flight.
    ImproperSwitchingProbability,
    /// `flight.fault_time`: the onset of the shorthand's fault and the default onset of the
    /// templates.
    FaultTime,
    /// `faults[i].<key>` (`sensor: false`) or `sensor_faults[i].<key>`: a template's value,
    /// which the template then flies as a number (a `level_parameter` still scales it).
    Template {
        /// A sensor template.
        sensor: bool,
        /// Its index.
        index: usize,
        /// The key (`start_time` or a parameter).
        key: String,
    },
}

/// A checked random parameter.
#[derive(Debug, Clone)]
pub(crate) struct RandomDraw {
    pub path: String,
    pub target: Target,
    pub param: Param,
}

fn key_error(key: String, path: &str, value: Option<String>, reason: String) -> FlightError {
    FlightError::KeyPath {
        key,
        path: path.to_string(),
        value: value.map(|v| format!(" = {v}")).unwrap_or_default(),
        reason,
    }
}

/// Paths no random parameter may take: they are built once before the trials.
const BUILT_ONCE: &[&str] = &[
    "actuator",
    "controller_levels",
    "q_diag",
    "r_diag",
    "flight",
    "judge",
    "plant",
    "design_model",
    "fdi",
    "observer",
    "level_parameter",
    "initial_deviation",
];

/// The target of a random parameter's path, or why it cannot be drawn.
pub fn target(spec: &SwitchingCampaignSpec, path: &str) -> Result<Target, String> {
    let refused_grid = || {
        format!("`{path}` changes the trim, the bank or the judge, which are built once before the trials: make it a grid axis ([[campaign.axes]])")
    };
    if let Some(s) = path.strip_prefix("x0.") {
        return b747_dynamics::state::NAMES
            .iter()
            .position(|n| *n == s)
            .map(Target::X0)
            .ok_or_else(|| {
                format!(
                    "`{s}` is not a thesis state ({})",
                    b747_dynamics::state::NAMES.join(", ")
                )
            });
    }
    match path {
        "detection_delay" => return Ok(Target::DetectionDelay),
        "switching_delay" => return Ok(Target::SwitchingDelay),
        "improper_switching_probability" => return Ok(Target::ImproperSwitchingProbability),
        "flight.fault_time" => return Ok(Target::FaultTime),
        FAULT_LEVEL | CONTROLLER | "fault_levels" | "trials_per_cell" | "seed" => {
            return Err(format!(
                "`{path}` is a dimension of the plan, not a value of a flight: make it a grid axis ([[campaign.axes]])"
            ))
        }
        _ => {}
    }
    for (list, sensor, len) in [
        ("faults[", false, spec.faults.len()),
        ("sensor_faults[", true, spec.sensor_faults.len()),
    ] {
        let Some(rest) = path.strip_prefix(list) else {
            continue;
        };
        let parsed = rest
            .split_once("].")
            .and_then(|(i, k)| Some((i.parse::<usize>().ok()?, k)));
        let Some((index, key)) = parsed else {
            return Err(format!("write {list}i].<key>"));
        };
        if index >= len {
            return Err(format!("the campaign has {len} such templates"));
        }
        let given = if sensor {
            let t = &spec.sensor_faults[index];
            if key == "start_time" {
                t.start_time.as_ref()
            } else {
                t.parameters.get(key)
            }
        } else {
            let t = &spec.faults[index];
            if key == "start_time" {
                t.start_time.as_ref()
            } else {
                t.parameters.get(key)
            }
        };
        if matches!(given, Some(Param::Drawn(_))) {
            return Err("the template draws this value itself: give it a number there".into());
        }
        return Ok(Target::Template {
            sensor,
            index,
            key: key.to_string(),
        });
    }
    if path.starts_with("delta1_") || path.starts_with("delta2_") {
        return Err("the δ's of Δ are drawn on their norm-bounded set by plant = \"linear_uncertain\" (a search or a replay pins them); they are not a random parameter".into());
    }
    let first = path.split(['.', '[']).next().unwrap_or_default();
    if BUILT_ONCE.contains(&first) {
        return Err(refused_grid());
    }
    Err("not a per-flight value (x0.<state>, detection_delay, switching_delay, improper_switching_probability, flight.fault_time, faults[i].<key>, sensor_faults[i].<key>)".into())
}

impl RandomSpec {
    /// The distribution, as a template value.
    pub fn param(&self) -> Result<Param, String> {
        match (&self.uniform, &self.normal, &self.choice) {
            (Some(u), None, None) => Ok(Param::Drawn(Distribution::Uniform(*u))),
            (None, Some(n), None) => Ok(Param::Drawn(Distribution::Normal(*n))),
            (None, None, Some(c)) => Ok(Param::Drawn(Distribution::Choice(c.clone()))),
            _ => Err(
                "give exactly one of uniform = [a, b], normal = [mean, sd], choice = [...]".into(),
            ),
        }
    }
}

/// Checks `[[campaign.random]]` (paths, distributions, the values' intervals) and returns the
/// draws in file order. A template's value is checked by the template checks, on the
/// templates with the distribution in its place ([`templates_with_random`]).
pub(crate) fn random_draws(spec: &SwitchingCampaignSpec) -> Result<Vec<RandomDraw>, FlightError> {
    let mut out: Vec<RandomDraw> = Vec::with_capacity(spec.random.len());
    for (i, r) in spec.random.iter().enumerate() {
        let key = format!("random[{i}]");
        let bad = |reason: String| key_error(key.clone(), &r.path, None, reason);
        if out.iter().any(|d| d.path == r.path) {
            return Err(bad("the path is drawn twice".into()));
        }
        let target = target(spec, &r.path).map_err(bad)?;
        let param = r.param().map_err(bad)?;
        let support = param.support().map_err(|source| FlightError::Template {
            path: key.clone(),
            source,
        })?;
        let bounded = |lo: f64, hi: f64, open_hi: bool, what: &str| -> Result<(), FlightError> {
            if param.is_normal() {
                return Err(bad(format!(
                    "a normal draw can leave [{lo}, {hi}], the interval of {what}; use uniform or choice"
                )));
            }
            match support
                .iter()
                .find(|&&v| !(v >= lo && (v < hi || (!open_hi && v == hi))))
            {
                Some(v) => Err(bad(format!(
                    "{v} is outside [{lo}, {hi}{}, the interval of {what}",
                    if open_hi { ")" } else { "]" }
                ))),
                None => Ok(()),
            }
        };
        match target {
            Target::X0(_) | Target::Template { .. } => {}
            Target::DetectionDelay => {
                bounded(0.0, f64::INFINITY, true, "a delay")?;
                let [a, b] = spec.detection_delay;
                if a != b {
                    return Err(bad(format!(
                        "detection_delay = [{a}, {b}] is drawn by the shorthand too: leave it out (or a point) when [[campaign.random]] draws it"
                    )));
                }
            }
            Target::SwitchingDelay => bounded(0.0, f64::INFINITY, true, "a delay")?,
            Target::ImproperSwitchingProbability => bounded(0.0, 1.0, false, "a probability")?,
            Target::FaultTime => bounded(0.0, spec.flight.duration, true, "the flight")?,
        }
        out.push(RandomDraw {
            path: r.path.clone(),
            target,
            param,
        });
    }
    Ok(out)
}

/// The templates with each random template value in place of the template's own.
pub(crate) fn templates_with_random(
    spec: &SwitchingCampaignSpec,
    values: &[(&Target, Param)],
) -> (Vec<FaultTemplate>, Vec<SensorFaultTemplate>) {
    let mut faults = spec.faults.clone();
    let mut sensor_faults = spec.sensor_faults.clone();
    for (t, p) in values {
        let Target::Template { sensor, index, key } = t else {
            continue;
        };
        let (start_time, parameters) = if *sensor {
            let t = &mut sensor_faults[*index];
            (&mut t.start_time, &mut t.parameters)
        } else {
            let t = &mut faults[*index];
            (&mut t.start_time, &mut t.parameters)
        };
        if key == "start_time" {
            *start_time = Some(p.clone());
        } else {
            parameters.insert(key.clone(), p.clone());
        }
    }
    (faults, sensor_faults)
}

/// The per-flight values of one flight after its random parameters.
pub(crate) struct PerFlight {
    pub detection_delay: Option<f64>,
    pub switching_delay: f64,
    pub improper_switching_probability: f64,
    pub fault_time: f64,
    /// The templates with the drawn values in place (`None`: the spec's).
    pub templates: Option<(Vec<FaultTemplate>, Vec<SensorFaultTemplate>)>,
}

/// Draws the random parameters of one flight from `rng` in file order, `pins` replacing a
/// drawn value after it is drawn (a template's value is pinned by the template draw, after
/// its level). Initial deviations go to `x`, every value but a template's to `drawn`.
pub(crate) fn draw(
    draws: &[RandomDraw],
    spec: &SwitchingCampaignSpec,
    rng: &mut ChaCha8Rng,
    pins: &BTreeMap<String, f64>,
    x: &mut [f64],
    drawn: &mut BTreeMap<String, f64>,
) -> PerFlight {
    let mut out = PerFlight {
        detection_delay: None,
        switching_delay: spec.switching_delay,
        improper_switching_probability: spec.improper_switching_probability,
        fault_time: spec.flight.fault_time,
        templates: None,
    };
    let mut template_values = Vec::new();
    for d in draws {
        let mut v = d.param.draw(rng);
        if let Target::Template { .. } = d.target {
            template_values.push((&d.target, Param::Fixed(v)));
            continue;
        }
        if let Some(&p) = pins.get(&d.path) {
            v = p;
        }
        match d.target {
            Target::X0(i) => x[i] = v,
            Target::DetectionDelay => out.detection_delay = Some(v),
            Target::SwitchingDelay => out.switching_delay = v,
            Target::ImproperSwitchingProbability => out.improper_switching_probability = v,
            Target::FaultTime => out.fault_time = v,
            Target::Template { .. } => {}
        }
        // The detection delay is recorded where the flight records it (not for the
        // observer, which finds the fault itself).
        if d.target != Target::DetectionDelay {
            drawn.insert(d.path.clone(), v);
        }
    }
    if !template_values.is_empty() {
        out.templates = Some(templates_with_random(spec, &template_values));
    }
    out
}

/// The interval each random parameter's value lies in, by path (a normal's is
/// `[-MAX, MAX]`: it can land anywhere, and the search leaves it to the stream). Template
/// values are the templates' ranges.
pub(crate) fn random_ranges(draws: &[RandomDraw]) -> BTreeMap<String, [f64; 2]> {
    draws
        .iter()
        .filter(|d| !matches!(d.target, Target::Template { .. } | Target::DetectionDelay))
        .map(|d| (d.path.clone(), d.param.range()))
        .collect()
}

/// The range of the random parameter at `target`, if there is one.
pub(crate) fn range_of(draws: &[RandomDraw], target: &Target) -> Option<[f64; 2]> {
    draws
        .iter()
        .find(|d| d.target == *target)
        .map(|d| d.param.range())
}

/// One step of a key path.
enum Segment<'a> {
    Key(&'a str),
    Index(usize),
}

/// `a.b[2].c` -> a, b, [2], c.
fn segments(path: &str) -> Result<Vec<Segment<'_>>, String> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let (name, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(format!(
                "`{part}` is not a key (write names separated by `.`, an entry as `name[i]`)"
            ));
        }
        out.push(Segment::Key(name));
        while !rest.is_empty() {
            let Some((index, after)) = rest.strip_prefix('[').and_then(|r| r.split_once(']'))
            else {
                return Err(format!("`{part}`: an index is written `[i]`"));
            };
            let i = index
                .parse::<usize>()
                .map_err(|_| format!("`[{index}]` is not an index"))?;
            out.push(Segment::Index(i));
            rest = after;
        }
    }
    Ok(out)
}

/// Sets `path` in `root` to `value` (a missing last key is added; the parse back refuses
/// keys the spec does not have).
fn set(root: &mut toml::Value, path: &str, value: toml::Value) -> Result<(), String> {
    let segs = segments(path)?;
    let mut cur = root;
    let mut at = String::new();
    for (n, seg) in segs.iter().enumerate() {
        let last = n + 1 == segs.len();
        match seg {
            Segment::Key(k) => {
                let table = cur
                    .as_table_mut()
                    .ok_or_else(|| format!("`{at}` is not a table"))?;
                if !at.is_empty() {
                    at.push('.');
                }
                at.push_str(k);
                if last {
                    table.insert((*k).to_string(), value);
                    return Ok(());
                }
                cur = table
                    .get_mut(*k)
                    .ok_or_else(|| format!("`{at}` is not in the campaign"))?;
            }
            Segment::Index(i) => {
                let array = cur
                    .as_array_mut()
                    .ok_or_else(|| format!("`{at}` is not an array"))?;
                let len = array.len();
                let slot = array
                    .get_mut(*i)
                    .ok_or_else(|| format!("`{at}` has {len} entries, no [{i}]"))?;
                at.push_str(&format!("[{i}]"));
                if last {
                    *slot = value;
                    return Ok(());
                }
                cur = slot;
            }
        }
    }
    Err("an empty path".into())
}

/// One combination of the non-profile axes: (axis index, path, value) of each.
pub(crate) type Combination = Vec<(usize, String, AxisValue)>;
/// Axis values by path.
pub(crate) type AxisValues = BTreeMap<String, AxisValue>;

/// Paths a grid axis may not set.
const NOT_AXES: &[&str] = &[
    "seed",
    "trials_per_cell",
    "axes",
    "random",
    "search",
    "rare_event",
    "replay",
    "fault_levels",
];

fn is_profile(path: &str) -> bool {
    path == FAULT_LEVEL || path == CONTROLLER
}

/// Whether the spec has a grid axis other than the profile's two.
pub fn has_grid(spec: &SwitchingCampaignSpec) -> bool {
    spec.axes.iter().any(|a| !is_profile(&a.path))
}

/// `spec` without axes, with `settings` (path, value) set through its serialized value.
fn resolve(
    spec: &SwitchingCampaignSpec,
    settings: &[(usize, &str, &AxisValue)],
) -> Result<SwitchingCampaignSpec, FlightError> {
    let mut base = spec.clone();
    base.axes.clear();
    let mut v = toml::Value::try_from(&base).map_err(|e| FlightError::Model(e.to_string()))?;
    for &(i, path, value) in settings {
        set(&mut v, path, value.to_toml()).map_err(|reason| {
            key_error(format!("axes[{i}]"), path, Some(value.to_string()), reason)
        })?;
    }
    v.try_into().map_err(|source| {
        let (i, path, value) = settings
            .last()
            .copied()
            .unwrap_or((0, "", &AxisValue::Number(0.0)));
        FlightError::AxisValue {
            key: format!("axes[{i}]"),
            path: path.to_string(),
            value: value.to_string(),
            source: Box::new(source),
        }
    })
}

/// Checks `[[campaign.axes]]`: known paths, each once, non-empty values without repeats of
/// the right type for the profile axes, each other value set alone and checked by the spec's
/// own checks, at most [`MAX_COMBINATIONS`] combinations. Returns the combinations of the
/// non-profile axes (one empty combination without them).
pub(crate) fn combinations(spec: &SwitchingCampaignSpec) -> Result<Vec<Combination>, FlightError> {
    let mut count: usize = 1;
    for (i, a) in spec.axes.iter().enumerate() {
        let key = format!("axes[{i}]");
        let bad = |reason: String| key_error(key.clone(), &a.path, None, reason);
        if spec.axes[..i].iter().any(|b| b.path == a.path) {
            return Err(bad("the path is an axis twice".into()));
        }
        let first = a.path.split(['.', '[']).next().unwrap_or_default();
        if NOT_AXES.contains(&first) {
            return Err(bad(match first {
                "fault_levels" => "write the fault axis as path = \"fault_level\"".into(),
                _ => "the plan's own settings are not an axis".into(),
            }));
        }
        if spec.random.iter().any(|r| r.path == a.path) {
            return Err(bad("the path is a random parameter too".into()));
        }
        if a.values.is_empty() {
            return Err(bad("an axis needs at least one value".into()));
        }
        for (k, v) in a.values.iter().enumerate() {
            if a.values[..k].contains(v) {
                return Err(key_error(
                    key.clone(),
                    &a.path,
                    Some(v.to_string()),
                    "the value is given twice".into(),
                ));
            }
            let wrong = |what: &str| {
                key_error(
                    key.clone(),
                    &a.path,
                    Some(v.to_string()),
                    format!("the values of `{}` are {what}", a.path),
                )
            };
            match (a.path.as_str(), v) {
                (FAULT_LEVEL, AxisValue::Text(_) | AxisValue::Table(_)) => {
                    return Err(wrong("numbers"))
                }
                (CONTROLLER, AxisValue::Number(_) | AxisValue::Table(_)) => {
                    return Err(wrong("names of the bank"))
                }
                (FAULT_LEVEL | CONTROLLER, _) => {}
                _ => {
                    let resolved = resolve(spec, &[(i, &a.path, v)])?;
                    crate::flight::check_resolved(&resolved).map_err(|source| {
                        FlightError::AxisCheck {
                            key: key.clone(),
                            path: a.path.clone(),
                            value: v.to_string(),
                            source: Box::new(source),
                        }
                    })?;
                }
            }
        }
        if !is_profile(&a.path) {
            count = count.saturating_mul(a.values.len());
            if count > MAX_COMBINATIONS {
                return Err(FlightError::TooMuchWork {
                    what: "the grid axes other than fault_level and controller",
                    estimate: format!(
                        "more than {MAX_COMBINATIONS} combinations (each a trim and a bank)"
                    ),
                    limit: format!("{MAX_COMBINATIONS}"),
                });
            }
        }
    }
    let mut out: Vec<Combination> = vec![Vec::new()];
    for (i, a) in spec.axes.iter().enumerate() {
        if is_profile(&a.path) {
            continue;
        }
        out = out
            .into_iter()
            .flat_map(|c| {
                a.values.iter().map(move |v| {
                    let mut c = c.clone();
                    c.push((i, a.path.clone(), v.clone()));
                    c
                })
            })
            .collect();
    }
    Ok(out)
}

/// The cell count of the spec's grid, without building anything.
pub(crate) fn cell_count(spec: &SwitchingCampaignSpec) -> usize {
    let listed = |p: &str| spec.axes.iter().find(|a| a.path == p);
    let mut n = spec
        .axes
        .iter()
        .filter(|a| !is_profile(&a.path))
        .fold(1usize, |n, a| n.saturating_mul(a.values.len()));
    n = n.saturating_mul(listed(FAULT_LEVEL).map_or(spec.fault_levels.len(), |a| a.values.len()));
    n.saturating_mul(listed(CONTROLLER).map_or(
        spec.controller_levels.len()
            + 1
            + spec.allocated.as_ref().map_or(0, |a| a.allocation.len()),
        |a| a.values.len(),
    ))
}

/// The spec a flight of each combination flies (the spec itself without non-profile axes).
pub(crate) fn resolved_specs(
    spec: &SwitchingCampaignSpec,
) -> Result<Vec<(AxisValues, SwitchingCampaignSpec)>, FlightError> {
    if !has_grid(spec) {
        return Ok(vec![(BTreeMap::new(), spec.clone())]);
    }
    combinations(spec)?
        .into_iter()
        .map(|c| {
            let settings: Vec<(usize, &str, &AxisValue)> =
                c.iter().map(|(i, p, v)| (*i, p.as_str(), v)).collect();
            let s = resolve(spec, &settings)?;
            let axes = c.into_iter().map(|(_, p, v)| (p, v)).collect();
            Ok((axes, s))
        })
        .collect()
}

/// The fault levels of the spec: `fault_level`'s values when it is an axis (then
/// `fault_levels` must not be given too).
pub(crate) fn with_profile_levels(
    mut spec: SwitchingCampaignSpec,
) -> Result<SwitchingCampaignSpec, FlightError> {
    // Checked here, before anything else reads the axes: every campaign comes through this
    // (a grid of the profile's two axes only never reaches `combinations`).
    for (i, a) in spec.axes.iter().enumerate() {
        if spec.axes[..i].iter().any(|b| b.path == a.path) {
            return Err(key_error(
                format!("axes[{i}]"),
                &a.path,
                None,
                "the path is an axis twice".into(),
            ));
        }
    }
    if let Some((i, a)) = spec
        .axes
        .iter()
        .enumerate()
        .find(|(_, a)| a.path == FAULT_LEVEL)
    {
        if !spec.fault_levels.is_empty() {
            return Err(key_error(
                format!("axes[{i}]"),
                FAULT_LEVEL,
                None,
                "fault_levels is given too: give the levels once".into(),
            ));
        }
        let mut levels = Vec::with_capacity(a.values.len());
        for v in &a.values {
            match v {
                AxisValue::Number(x) => levels.push(*x),
                AxisValue::Text(_) | AxisValue::Table(_) => {
                    return Err(key_error(
                        format!("axes[{i}]"),
                        FAULT_LEVEL,
                        Some(v.to_string()),
                        "the values of `fault_level` are numbers".into(),
                    ))
                }
            }
        }
        spec.fault_levels = levels;
    }
    Ok(spec)
}

/// The combinations of a grid and the flights of all but the first (the flight that holds
/// the grid flies the first).
pub struct Grid {
    /// The whole spec, axes included.
    pub spec: SwitchingCampaignSpec,
    /// Every combination's values by path, in grid order.
    pub combinations: Vec<BTreeMap<String, AxisValue>>,
    /// The flights of combinations 1.. (trim and bank each).
    pub flights: Vec<SwitchingFlight>,
}

/// Builds one flight per combination of the non-profile axes (in parallel), the first one
/// holding the grid.
pub(crate) fn build_grid(spec: SwitchingCampaignSpec) -> Result<SwitchingFlight, FlightError> {
    use rayon::prelude::*;
    crate::flight::estimate_work(&spec)?;
    let specs = resolved_specs(&spec)?;
    let in_combination = |axes: &AxisValues| {
        let combination = label(axes);
        move |source| FlightError::Combination {
            combination,
            source: Box::new(source),
        }
    };
    let built: Vec<SwitchingFlight> = specs
        .par_iter()
        .map(|(axes, s)| SwitchingFlight::new_uncalibrated(s.clone()).map_err(in_combination(axes)))
        .collect::<Vec<_>>()
        // In grid order: the error is the first failing combination's, whatever the threads
        // did (rayon's own collect into a Result keeps whichever failed first in time).
        .into_iter()
        .collect::<Result<_, _>>()?;
    // The calibration flies no fault, so the combinations that differ only in their faults
    // (or in the quantile and margin it is read with) share one set of calibration flights.
    let mut peaks_of: Vec<(String, crate::flight::CalibrationPeaks)> = Vec::new();
    let mut calibrated = Vec::with_capacity(built.len());
    for ((axes, s), flight) in specs.iter().zip(built) {
        let Some(key) = SwitchingFlight::calibration_key(s) else {
            calibrated.push(flight);
            continue;
        };
        let k = match peaks_of.iter().position(|(k, _)| *k == key) {
            Some(k) => k,
            None => {
                let peaks = riccati::with_reference_arithmetic(|| flight.calibration_peaks())
                    .map_err(in_combination(axes))?
                    .unwrap_or_default();
                peaks_of.push((key, peaks));
                peaks_of.len() - 1
            }
        };
        calibrated.push(
            flight
                .with_calibration(&peaks_of[k].1)
                .map_err(in_combination(axes))?,
        );
    }
    let built = calibrated;
    let mut flights = built.into_iter();
    let Some(mut first) = flights.next() else {
        return Err(FlightError::Model("a grid without a combination".into()));
    };
    first.grid = Some(Box::new(Grid {
        spec,
        combinations: specs.into_iter().map(|(a, _)| a).collect(),
        flights: flights.collect(),
    }));
    cells(&first)?;
    Ok(first)
}

/// `switching_delay = 2, actuator = rudder`.
pub fn label(axes: &BTreeMap<String, AxisValue>) -> String {
    axes.iter()
        .map(|(k, v)| format!("{k} = {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The flight of the combination `axes` names (the flight itself for none).
pub(crate) fn flight_of<'a>(
    flight: &'a SwitchingFlight,
    axes: &BTreeMap<String, AxisValue>,
) -> Result<&'a SwitchingFlight, FlightError> {
    if axes.is_empty() {
        return Ok(flight);
    }
    let not_found = || FlightError::NotInGrid {
        combination: label(axes),
    };
    let grid = flight.grid.as_ref().ok_or_else(not_found)?;
    match grid.combinations.iter().position(|c| c == axes) {
        Some(0) => Ok(flight),
        Some(k) => grid.flights.get(k - 1).ok_or_else(not_found),
        None => Err(not_found()),
    }
}

/// The cells of a flight's campaign: the axes in file order (the first outermost), then
/// `fault_level` and `controller` when not listed; a listed controller must be in the bank
/// of its combination.
pub(crate) fn cells(flight: &SwitchingFlight) -> Result<Vec<Cell>, FlightError> {
    let spec = flight.grid.as_ref().map_or(&flight.spec, |g| &g.spec);
    enum Dim<'a> {
        Listed(usize, &'a AxisSpec),
        Faults,
        Controllers,
    }
    let mut dims: Vec<Dim> = spec
        .axes
        .iter()
        .enumerate()
        .map(|(i, a)| Dim::Listed(i, a))
        .collect();
    if !spec.axes.iter().any(|a| a.path == FAULT_LEVEL) {
        dims.push(Dim::Faults);
    }
    if !spec.axes.iter().any(|a| a.path == CONTROLLER) {
        dims.push(Dim::Controllers);
    }
    let mut partial: Vec<(Cell, Option<usize>)> = vec![(Cell::new(f64::NAN, ""), None)];
    for d in &dims {
        let mut next = Vec::with_capacity(partial.len());
        for (c, listed_controller) in partial {
            match d {
                Dim::Listed(i, a) => {
                    for v in &a.values {
                        let mut c = c.clone();
                        let mut lc = listed_controller;
                        match (a.path.as_str(), v) {
                            (FAULT_LEVEL, AxisValue::Number(x)) => c.fault = *x,
                            (CONTROLLER, AxisValue::Text(s)) => {
                                c.controller = s.clone();
                                lc = Some(*i);
                            }
                            _ => {
                                c.axes.insert(a.path.clone(), v.clone());
                            }
                        }
                        next.push((c, lc));
                    }
                }
                Dim::Faults => {
                    for &x in &spec.fault_levels {
                        let mut c = c.clone();
                        c.fault = x;
                        next.push((c, listed_controller));
                    }
                }
                Dim::Controllers => {
                    for name in flight_of(flight, &c.axes)?.controller_names() {
                        let mut c = c.clone();
                        c.controller = name;
                        next.push((c, listed_controller));
                    }
                }
            }
        }
        partial = next;
    }
    for (c, listed) in &partial {
        let names = flight_of(flight, &c.axes)?.controller_names();
        if let (Some(i), false) = (listed, names.contains(&c.controller)) {
            return Err(key_error(
                format!("axes[{i}]"),
                CONTROLLER,
                Some(c.controller.clone()),
                format!("not in the bank ({})", names.join(", ")),
            ));
        }
    }
    Ok(partial.into_iter().map(|(c, _)| c).collect())
}

impl SwitchingCampaignSpec {
    /// `ftc reproduce --quick`'s campaign: `trials` flights per cell, the first and last
    /// fault level (of `fault_levels` or the `fault_level` axis), and unless `keep_bank`
    /// the first and last controller level (a `controller` axis keeps the names still in
    /// the bank).
    pub fn shrink(&mut self, trials: u64, keep_bank: bool) {
        let ends = |v: &mut Vec<f64>| {
            if v.len() > 2 {
                *v = vec![v[0], v[v.len() - 1]];
            }
        };
        self.trials_per_cell = self.trials_per_cell.min(trials);
        ends(&mut self.fault_levels);
        if !keep_bank {
            ends(&mut self.controller_levels);
        }
        let names: Vec<String> = std::iter::once("nominal".to_string())
            .chain(
                self.controller_levels
                    .iter()
                    .map(|l| crate::flight::gain_name(&self.actuator, *l)),
            )
            .collect();
        for a in &mut self.axes {
            if a.path == FAULT_LEVEL && a.values.len() > 2 {
                a.values = vec![a.values[0].clone(), a.values[a.values.len() - 1].clone()];
            }
            if a.path == CONTROLLER {
                a.values
                    .retain(|v| matches!(v, AxisValue::Text(s) if names.contains(s)));
            }
        }
    }
}
