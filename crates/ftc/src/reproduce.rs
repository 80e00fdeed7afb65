//! `ftc reproduce [--out DIR] [--quick]`: run every scenario under `configs/thesis/` (one
//! per figure, table and example) into `DIR/<scenario name>/`, then write `DIR/index.html`
//! and `DIR/index.md`: for each, its thesis reference, what the thesis reports beside the
//! key numbers of this run, and its figures.
//!
//! Each scenario goes through the same parse, check and run as `ftc run`
//! ([`crate::check::parse_file`], [`crate::check::run_parsed`]); `--quick` only shrinks the
//! campaigns' sizes and the identification envelope between the parse and the check. No
//! numerics here.

use crate::campaign::CampaignScenario;
use crate::check;
use crate::FtcError;
use ftc_report::index::{index_html, index_markdown, sort_like_thesis, Index, QuickRun};
pub use ftc_report::index::{FigureEntry, ReproduceReport};
use std::path::{Path, PathBuf};

/// How `--quick` shrinks a campaign: this many flights per cell.
pub const QUICK_TRIALS_PER_CELL: u64 = 2;

/// The scenario files of `dir` (`*.toml`), sorted by name.
pub fn scenario_files(dir: &Path) -> Result<Vec<PathBuf>, FtcError> {
    let entries = std::fs::read_dir(dir).map_err(FtcError::io("read", dir))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(FtcError::Input(format!(
            "{}: no scenario files (*.toml)",
            dir.display()
        )));
    }
    Ok(files)
}

/// `--quick` on an identification envelope: this grid (speed x flight-path angle x altitude).
pub const QUICK_ENVELOPE_GRID: [usize; 3] = [2, 1, 2];

/// `--quick` on a campaign: `QUICK_TRIALS_PER_CELL` flights per cell, only the first and
/// last fault level, and (when no `[[flights]]` entry needs the others) only the first and
/// last controller level (`SwitchingCampaignSpec::shrink`, grid axes included).
pub fn shrink(c: &mut CampaignScenario) {
    let keep_bank = !c.flights.is_empty();
    c.campaign.shrink(QUICK_TRIALS_PER_CELL, keep_bank);
}

fn pngs(files: &[String], dir: &str) -> Vec<String> {
    files
        .iter()
        .filter(|f| f.ends_with(".png"))
        .map(|f| format!("{dir}/{f}"))
        .collect()
}

/// Files only an `ftc run` output directory holds; a directory with none of them (and not
/// empty) is not touched.
const OUTPUT_MARKERS: [&str; 3] = ["summary.json", "plan.json", "index.html"];

/// Removes what an earlier run of this tool wrote into `dir`, so that nothing of it (a
/// finished campaign would otherwise be resumed, not flown again) survives; files the tool
/// did not write stay.
fn start_afresh(dir: &Path) -> Result<(), FtcError> {
    let Ok(mut entries) = std::fs::read_dir(dir) else {
        return Ok(()); // does not exist yet
    };
    let empty = entries.next().is_none();
    if !empty && !OUTPUT_MARKERS.iter().any(|m| dir.join(m).exists()) {
        return Err(FtcError::Input(format!(
            "{} exists and is not an ftc output directory (no {}); choose another --out",
            dir.display(),
            OUTPUT_MARKERS.join(", ")
        )));
    }
    crate::output::prepare(dir)?;
    crate::output::remove_earlier_outputs(dir)
}

/// The entry of a file not run (yet).
fn entry_of(path: &Path) -> FigureEntry {
    FigureEntry {
        file: path.display().to_string(),
        ..Default::default()
    }
}

fn reproduce_one(path: &Path, out: &Path, quick: bool, resume: bool) -> FigureEntry {
    let mut entry = entry_of(path);
    let mut parsed = match check::parse_file(path) {
        Ok(p) => p,
        Err(e) => {
            entry.error = Some(e.to_string());
            return entry;
        }
    };
    let meta = parsed.meta.clone();
    entry.scenario = meta.name.clone();
    entry.studies = parsed
        .studies()
        .iter()
        .map(|s| s.as_str().to_owned())
        .collect();
    entry.thesis = meta.thesis;
    entry.title = meta.title;
    entry.description = meta.description;
    entry.thesis_reports = meta.thesis_reports;
    entry.dir = entry.scenario.clone();
    if quick {
        if let Some(c) = &mut parsed.campaign {
            shrink(c);
        }
        if let Some(env) = parsed
            .study
            .as_mut()
            .and_then(|s| s.identification.as_mut())
            .and_then(|i| i.envelope.as_mut())
        {
            env.grid = QUICK_ENVELOPE_GRID;
        }
    }
    let dir = out.join(&entry.scenario);
    if !resume {
        if let Err(e) = start_afresh(&dir) {
            entry.error = Some(e.to_string());
            return entry;
        }
    }
    match check::run_parsed(parsed, path, &dir, None) {
        Ok(summary) => {
            entry.numbers = summary.numbers();
            entry.pngs = pngs(&summary.files, &entry.dir);
        }
        Err(e) => entry.error = Some(e.to_string()),
    }
    entry
}

/// `ftc reproduce`: every scenario of `configs` into `out/<name>/` (emptied first unless
/// `resume`), and `out/index.html`, `out/index.md`. A scenario that fails is reported in the
/// index and the report; the others still run.
pub fn reproduce(
    configs: &Path,
    out: &Path,
    quick: bool,
    resume: bool,
) -> Result<ReproduceReport, FtcError> {
    let files = scenario_files(configs)?;
    crate::output::prepare(out)?;
    let mut names = std::collections::BTreeMap::new();
    let figures: Vec<FigureEntry> = files
        .iter()
        .map(|f| {
            // Two files of one name would write one directory: the second is refused.
            let name = check::parse_file(f).map(|p| p.meta.name).unwrap_or_default();
            match names.get(&name) {
                Some(first) if !name.is_empty() => FigureEntry {
                    error: Some(format!(
                        "scenario.name = {name:?} is the name of {first} too: each scenario writes DIR/<name>/"
                    )),
                    scenario: name.clone(),
                    ..entry_of(f)
                },
                _ => {
                    names.insert(name, f.display().to_string());
                    reproduce_one(f, out, quick, resume)
                }
            }
        })
        .collect();
    let mut figures = figures;
    sort_like_thesis(&mut figures);
    let configs_text = configs.display().to_string();
    let pages = Index {
        configs: &configs_text,
        entries: &figures,
        quick: quick.then_some(QuickRun {
            trials_per_cell: QUICK_TRIALS_PER_CELL,
            envelope_grid: QUICK_ENVELOPE_GRID,
        }),
    };
    let index = out.join("index.md");
    std::fs::write(&index, index_markdown(&pages)).map_err(FtcError::io("write", &index))?;
    let index_html_path = out.join("index.html");
    std::fs::write(&index_html_path, index_html(&pages))
        .map_err(FtcError::io("write", &index_html_path))?;
    Ok(ReproduceReport {
        out: out.display().to_string(),
        quick,
        figures,
        index: index.display().to_string(),
        index_html: index_html_path.display().to_string(),
    })
}
