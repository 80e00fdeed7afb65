//! The figures of a simulation (`[[plots]]`): each `[[plots.panels]]` entry resolved against
//! the model, the monitored channels and the run labels before anything is flown
//! ([`check_plots`]), then filled from the flown runs and drawn ([`render`]).

use crate::figure::MAX_PIXELS;
use crate::{Figure, Line, LineColor, Panel, ReportError};
use fdi_observer::simulation::{RunResult, SimulationResult as Flown};
use ftc_core::LinearModel;
use serde::Deserialize;
use std::path::Path;

/// `[[plots]]`: one figure (SVG and PNG) of stacked panels.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlotSpec {
    /// File stem: `DIR/<name>.svg`, `DIR/<name>.png`.
    pub name: String,
    /// The figure's title (default: none).
    #[serde(default)]
    pub title: String,
    /// The panels, top to bottom.
    pub panels: Vec<PanelSpec>,
    /// Width in pixels (default 1000).
    #[serde(default = "default_width")]
    pub width: u32,
    /// Height of each panel in pixels (default 300).
    #[serde(default = "default_panel_height")]
    pub panel_height: u32,
}

fn default_width() -> u32 {
    1000
}
fn default_panel_height() -> u32 {
    300
}

/// `[[plots.panels]]`: one signal family against time.
///
/// `signal = "state" | "input" | "input_applied" | "residual" | "residual_filtered" |
/// "eps_estimate" | "controller"`; `channels` are state or input names (for residuals: the
/// monitored actuators); `unit = "deg"` converts radians to degrees.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PanelSpec {
    /// Which family of series the panel draws.
    pub signal: String,
    /// State or input names (default: every channel of the family).
    #[serde(default)]
    pub channels: Vec<String>,
    /// Run labels to draw (default: all).
    pub runs: Option<Vec<String>>,
    /// `"deg"`: radians shown in degrees.
    pub unit: Option<String>,
    /// The panel's title (default: from the signal and channels).
    pub title: Option<String>,
    /// Draw the `[fdi]` threshold levels (residual panels).
    #[serde(default)]
    pub thresholds: bool,
    /// Draw the reference of the tracked state (state panels).
    #[serde(default)]
    pub reference: bool,
}

fn scale_unit(unit: &str, want: Option<&str>) -> Result<(f64, String), String> {
    match want {
        None => Ok((1.0, unit.to_owned())),
        Some("deg") => match unit {
            "rad" => Ok((180.0 / std::f64::consts::PI, "deg".into())),
            "rad/s" => Ok((180.0 / std::f64::consts::PI, "deg/s".into())),
            other => Err(format!(
                "unit = \"deg\" needs a signal in rad or rad/s, not {other}"
            )),
        },
        Some(other) => Err(format!(
            "unit `{other}` is not known; use \"deg\" or leave it out"
        )),
    }
}

/// One channel of a panel, resolved against the model: what to read and how to scale it.
#[derive(Debug, Clone)]
enum ChannelRef {
    State {
        i: usize,
        k: f64,
        unit: String,
    },
    Input {
        i: usize,
        k: f64,
        unit: String,
        applied: bool,
    },
    Residual {
        c: usize,
        i: usize,
        k: f64,
        unit: String,
        filtered: bool,
    },
    Eps {
        c: usize,
        i: usize,
    },
    /// The designed-for level of the active gain on input `i`.
    Controller {
        i: usize,
    },
    /// The active gain's bank index (a `controller` panel without channels).
    BankIndex,
}

/// A `[[plots.panels]]` entry checked against the model, the monitored channels and the run
/// labels (by [`check_plots`] before anything is computed, and again when drawing).
#[derive(Debug, Clone)]
struct ResolvedPanel {
    runs: Vec<usize>,
    what: &'static str,
    default_title: &'static str,
    chans: Vec<ChannelRef>,
    /// Scale of the tracked state's reference line, if the panel draws it.
    reference_scale: Option<f64>,
}

fn resolve_panel(
    model: &LinearModel,
    monitored_inputs: &[usize],
    tracked_state: Option<usize>,
    run_labels: &[&str],
    spec: &PanelSpec,
    key: &str,
) -> Result<ResolvedPanel, ReportError> {
    let err = |m: String| ReportError::Plots(format!("{key}: {m}"));
    let runs: Vec<usize> = match &spec.runs {
        None => (0..run_labels.len()).collect(),
        Some(labels) => labels
            .iter()
            .map(|l| {
                run_labels
                    .iter()
                    .position(|r| r == l)
                    .ok_or_else(|| err(format!("runs: `{l}` is not a run label")))
            })
            .collect::<Result<Vec<_>, _>>()?,
    };
    let state = |name: &str| {
        model
            .states
            .iter()
            .position(|s| s.name.eq_ignore_ascii_case(name))
            .ok_or_else(|| {
                err(format!(
                    "channels: `{name}` is not a state ({})",
                    model.state_names().join(", ")
                ))
            })
    };
    let input = |name: &str| {
        model.input_index(name).ok_or_else(|| {
            err(format!(
                "channels: `{name}` is not an input ({})",
                model.input_names().join(", ")
            ))
        })
    };
    let monitored = |name: &str| -> Result<usize, ReportError> {
        let i = input(name)?;
        monitored_inputs
            .iter()
            .position(|&c| c == i)
            .ok_or_else(|| {
                err(format!(
                    "channels: `{name}` has no residual (fdi.channels are the monitored actuators)"
                ))
            })
    };
    let (what, default_title) = match spec.signal.as_str() {
        "state" => ("state", "states"),
        "input" => ("input", "commanded inputs"),
        "input_applied" => ("input_applied", "inputs delivered by the actuators"),
        "residual" => ("residual", "residuals r = α B⁺ C⁺ e (Theorem 1)"),
        "residual_filtered" => ("residual_filtered", "filtered residuals and thresholds (3.8)"),
        "eps_estimate" => ("eps_estimate", "estimated loss of effectiveness ε (least squares over the window)"),
        "controller" => ("controller", "active controller"),
        other => {
            return Err(err(format!(
                "signal: `{other}` is not a signal; use state, input, input_applied, residual, residual_filtered, eps_estimate or controller"
            )))
        }
    };
    let mut chans = vec![];
    for name in &spec.channels {
        chans.push(match what {
            "state" => {
                let i = state(name)?;
                let (k, unit) =
                    scale_unit(&model.states[i].unit, spec.unit.as_deref()).map_err(err)?;
                ChannelRef::State { i, k, unit }
            }
            "input" | "input_applied" => {
                let i = input(name)?;
                let (k, unit) =
                    scale_unit(&model.inputs[i].unit, spec.unit.as_deref()).map_err(err)?;
                ChannelRef::Input {
                    i,
                    k,
                    unit,
                    applied: what == "input_applied",
                }
            }
            "residual" | "residual_filtered" => {
                let c = monitored(name)?;
                let i = monitored_inputs[c];
                let (k, unit) =
                    scale_unit(&model.inputs[i].unit, spec.unit.as_deref()).map_err(err)?;
                ChannelRef::Residual {
                    c,
                    i,
                    k,
                    unit,
                    filtered: what == "residual_filtered",
                }
            }
            "eps_estimate" => {
                let c = monitored(name)?;
                ChannelRef::Eps {
                    c,
                    i: monitored_inputs[c],
                }
            }
            _ => ChannelRef::Controller { i: input(name)? },
        });
    }
    if chans.is_empty() {
        if what == "controller" {
            chans.push(ChannelRef::BankIndex);
        } else {
            return Err(err("channels: name at least one signal to draw".into()));
        }
    }
    let reference_scale = match (spec.reference, tracked_state, what) {
        (true, Some(ts), "state") => Some(
            scale_unit(&model.states[ts].unit, spec.unit.as_deref())
                .map_err(err)?
                .0,
        ),
        _ => None,
    };
    Ok(ResolvedPanel {
        runs,
        what,
        default_title,
        chans,
        reference_scale,
    })
}

/// Checks every `[[plots]]` entry against the model, the monitored inputs and the run
/// labels, before anything is computed (part of `crate::simulation::check_scenario`).
pub fn check_plots(
    plots: &[PlotSpec],
    model: &LinearModel,
    monitored_inputs: &[usize],
    tracked_state: Option<usize>,
    run_labels: &[&str],
) -> Result<(), ReportError> {
    for (pi, plot) in plots.iter().enumerate() {
        let key = format!("plots[{pi}] (`{}`)", plot.name);
        if plot.panels.is_empty() {
            return Err(ReportError::Plots(format!("{key}: no panels")));
        }
        let height = u64::from(plot.panel_height) * plot.panels.len() as u64 + 40;
        for (what, v) in [("width", u64::from(plot.width)), ("panel_height", height)] {
            if !(100..=u64::from(MAX_PIXELS)).contains(&v) {
                return Err(ReportError::Plots(format!(
                    "{key}.{what}: the figure would be {} x {height} pixels; each side must be in [100, {MAX_PIXELS}]",
                    plot.width
                )));
            }
        }
        for (k, p) in plot.panels.iter().enumerate() {
            resolve_panel(
                model,
                monitored_inputs,
                tracked_state,
                run_labels,
                p,
                &format!("{key}.panels[{k}]"),
            )?;
        }
    }
    Ok(())
}

fn build_panel(flown: &Flown, spec: &PanelSpec, key: &str) -> Result<Panel, ReportError> {
    let model = &flown.model;
    let labels: Vec<&str> = flown.runs.iter().map(|r| r.label.as_str()).collect();
    let resolved = resolve_panel(
        model,
        &flown.channels,
        flown.tracked_state,
        &labels,
        spec,
        key,
    )?;
    let what = resolved.what;
    let default_title = resolved.default_title;
    let runs: Vec<&RunResult> = resolved.runs.iter().map(|&i| &flown.runs[i]).collect();
    // (channel label, unit, extractor)
    type Getter<'a> = Box<dyn Fn(&RunResult, usize) -> f64 + 'a>;
    let mut chans: Vec<(String, String, Getter)> = vec![];
    for ch in resolved.chans {
        chans.push(match ch {
            ChannelRef::State { i, k, unit } => (
                model.states[i].name.clone(),
                unit,
                Box::new(move |r: &RunResult, s| k * r.series.x[s][i]),
            ),
            ChannelRef::Input {
                i,
                k,
                unit,
                applied,
            } => (
                model.inputs[i].name.clone(),
                unit,
                Box::new(move |r: &RunResult, s| {
                    k * if applied {
                        r.series.u_applied[s][i]
                    } else {
                        r.series.u_commanded[s][i]
                    }
                }),
            ),
            ChannelRef::Residual {
                c,
                i,
                k,
                unit,
                filtered,
            } => (
                model.inputs[i].name.clone(),
                unit,
                Box::new(move |r: &RunResult, s| {
                    k * if filtered {
                        r.series.residual_filtered[s][c]
                    } else {
                        r.series.residual[s][c]
                    }
                }),
            ),
            ChannelRef::Eps { c, i } => (
                model.inputs[i].name.clone(),
                "-".into(),
                Box::new(move |r: &RunResult, s| r.series.eps_estimate[s][c]),
            ),
            ChannelRef::Controller { i } => {
                let bank = &flown.bank;
                (
                    format!("ε_max on {}", model.inputs[i].name),
                    "-".into(),
                    Box::new(move |r: &RunResult, s| {
                        let g = &r.controllers[r.series.controller[s]];
                        bank.iter()
                            .find(|b| &b.name == g)
                            .and_then(|b| b.level_for(i))
                            .unwrap_or(0.0)
                    }),
                )
            }
            ChannelRef::BankIndex => (
                "bank index".into(),
                "-".into(),
                Box::new(|r: &RunResult, s| r.series.controller[s] as f64),
            ),
        });
    }
    let multi_run = runs.len() > 1;
    let mut lines = vec![];
    for (ci, (cname, _, get)) in chans.iter().enumerate() {
        for r in &runs {
            let label = match (multi_run, chans.len() > 1) {
                (true, true) => format!("{}: {cname}", r.label),
                (true, false) => r.label.clone(),
                _ => cname.clone(),
            };
            // Several runs of one signal: a colour per run. Several signals: a colour per
            // signal (runs then differ by their dash).
            let color = if multi_run && chans.len() == 1 {
                LineColor::Palette(r.color)
            } else {
                LineColor::Palette(ci)
            };
            lines.push(Line {
                label,
                color,
                dashed: r.line == "dashed",
                points: (0..r.series.t.len())
                    .map(|s| (r.series.t[s], get(r, s)))
                    .collect(),
            });
        }
    }
    let mut guides = vec![];
    if spec.thresholds {
        for &t in &flown.thresholds {
            guides.push((t, format!("±{t:e}")));
            guides.push((-t, String::new()));
        }
    }
    if let Some(k) = resolved.reference_scale {
        {
            if let Some(r) = runs.first() {
                lines.push(Line {
                    label: "reference".into(),
                    color: LineColor::Reference,
                    dashed: false,
                    points: r
                        .series
                        .t
                        .iter()
                        .zip(&r.series.reference)
                        .map(|(&t, v)| (t, k * v))
                        .collect(),
                });
            }
        }
    }
    let units: Vec<&str> = chans.iter().map(|c| c.1.as_str()).collect();
    let unit = if units.iter().all(|u| *u == units[0]) {
        units[0].to_owned()
    } else {
        units.join(", ")
    };
    let base = match what {
        "state" if chans.len() == 1 => model
            .states
            .iter()
            .find(|s| s.name == chans[0].0)
            .map(|s| {
                if s.description.is_empty() {
                    s.name.clone()
                } else {
                    s.description.clone()
                }
            })
            .unwrap_or_default(),
        "eps_estimate" => "ε estimate".into(),
        "controller" => "designed-for level".into(),
        "residual" | "residual_filtered" => "residual".into(),
        _ => spec.channels.join(", "),
    };
    Ok(Panel {
        title: spec.title.clone().unwrap_or_else(|| default_title.into()),
        y_label: format!("{base} ({unit})"),
        lines,
        guides,
    })
}

/// Writes `DIR/<name>.svg` and `DIR/<name>.png` for every `[[plots]]` entry; returns the
/// file names.
pub fn render(plots: &[PlotSpec], flown: &Flown, out: &Path) -> Result<Vec<String>, ReportError> {
    let mut files = vec![];
    for (pi, plot) in plots.iter().enumerate() {
        let key = format!("plots[{pi}] (`{}`)", plot.name);
        let panels = plot
            .panels
            .iter()
            .enumerate()
            .map(|(k, p)| build_panel(flown, p, &format!("{key}.panels[{k}]")))
            .collect::<Result<Vec<_>, _>>()?;
        let size = (
            plot.width,
            plot.panel_height * panels.len() as u32 + if plot.title.is_empty() { 0 } else { 40 },
        );
        let figure = Figure {
            title: plot.title.clone(),
            x_end: flown.duration,
            panels,
        };
        files.extend(crate::write_figure(out, &plot.name, &figure, size)?);
    }
    Ok(files)
}
