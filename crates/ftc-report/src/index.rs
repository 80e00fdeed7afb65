//! The index over many scenario runs (`ftc reproduce`): `index.html` ([`index_html`]) and
//! `index.md` ([`index_markdown`]), one section per scenario with its thesis reference, what
//! the thesis reports beside the key numbers of the run, and its figures.

use crate::html::{self, escape, heading, Section};
use serde::Serialize;
use std::fmt::Write as _;

/// One scenario of the index (and of the JSON of `ftc reproduce`).
#[derive(Debug, Clone, Default, Serialize)]
pub struct FigureEntry {
    /// The scenario file, as the user named it.
    pub file: String,
    /// The scenario's name, empty if the file could not be read.
    pub scenario: String,
    /// The studies it holds, in run order.
    pub studies: Vec<String>,
    /// Its thesis reference (`Figure 4.4`), or empty.
    pub thesis: String,
    /// Its title (unless empty).
    pub title: String,
    /// A paragraph under the title (unless empty; HTML only).
    pub description: String,
    /// What the thesis reports, listed before the run's numbers.
    pub thesis_reports: Vec<String>,
    /// Its output directory, relative to the index.
    pub dir: String,
    /// The key numbers of the run, one line each.
    pub numbers: Vec<String>,
    /// Its PNG figures, relative to the index.
    pub pngs: Vec<String>,
    /// Why it failed, if it did.
    pub error: Option<String>,
}

impl FigureEntry {
    /// The scenario's name, or its file when it has none.
    fn name(&self) -> &str {
        if self.scenario.is_empty() {
            &self.file
        } else {
            &self.scenario
        }
    }
}

/// Sorts entries as the thesis reads: examples, then figures and tables (by file name,
/// which keeps their chapter order), then the appendix, then the rest.
pub fn sort_like_thesis(entries: &mut [FigureEntry]) {
    let rank = |thesis: &str| match thesis.split_whitespace().next() {
        Some("Example") => 0,
        Some("Figure") | Some("Table") => 1,
        Some("Appendix") => 2,
        _ => 3,
    };
    entries.sort_by(|a, b| (rank(&a.thesis), &a.file).cmp(&(rank(&b.thesis), &b.file)));
}

/// What `ftc reproduce` reports.
#[derive(Debug, Serialize)]
pub struct ReproduceReport {
    /// The output directory.
    pub out: String,
    /// The campaigns were shrunk (`--quick`).
    pub quick: bool,
    /// One entry per scenario, in index order.
    pub figures: Vec<FigureEntry>,
    /// `index.md`.
    pub index: String,
    /// `index.html`.
    pub index_html: String,
}

impl ReproduceReport {
    /// The scenarios that failed.
    pub fn failures(&self) -> usize {
        self.figures.iter().filter(|f| f.error.is_some()).count()
    }

    /// One line per scenario, then the index files.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        for f in &self.figures {
            match &f.error {
                None => {
                    let _ = writeln!(s, "{} ({}): ok, {}", f.scenario, f.thesis, f.dir);
                }
                Some(e) => {
                    let _ = writeln!(s, "{} ({}): FAILED: {e}", f.file, f.thesis);
                }
            }
        }
        let _ = write!(s, "wrote {} and {}", self.index_html, self.index);
        s
    }
}

/// How a quick run shrank the scenarios (said at the top of the index, since its numbers are
/// then not the thesis's).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QuickRun {
    /// Flights per campaign cell.
    pub trials_per_cell: u64,
    /// The identification envelope's grid (speed x flight-path angle x altitude).
    pub envelope_grid: [usize; 3],
}

/// The whole index.
#[derive(Debug, Clone)]
pub struct Index<'a> {
    /// The directory the scenarios were read from.
    pub configs: &'a str,
    /// One section each, in this order.
    pub entries: &'a [FigureEntry],
    /// `Some` for a quick run.
    pub quick: Option<QuickRun>,
}

impl Index<'_> {
    fn command(&self) -> &'static str {
        if self.quick.is_some() {
            " --quick"
        } else {
            ""
        }
    }
}

/// `index.html`.
pub fn index_html(index: &Index<'_>) -> String {
    let mut intro = format!(
        "<p>Every scenario of <code>{}</code>, run by <code>ftc reproduce{}</code>. Each section puts what the thesis reports beside the key numbers of this run (all of them are in the scenario's <code>summary.json</code>), then its figures; click a figure for its SVG.</p>",
        escape(index.configs),
        index.command()
    );
    if let Some(q) = index.quick {
        let _ = write!(
            intro,
            "<p class=\"fail\"><b>Quick run</b>: the campaigns were shrunk to {} flights per cell and their first and last fault levels (and controller levels, when no recorded flight needs the others), and the envelope identification to a {}x{}x{} grid; those numbers are not the thesis's. Run without <code>--quick</code> for them.</p>",
            q.trials_per_cell, q.envelope_grid[0], q.envelope_grid[1], q.envelope_grid[2]
        );
    }
    let _ = write!(intro, "<ul>");
    for f in index.entries {
        let _ = write!(
            intro,
            "<li>{}{}</li>",
            escape(&heading(&f.thesis, f.name())),
            if f.error.is_some() { " (FAILED)" } else { "" }
        );
    }
    let _ = write!(intro, "</ul>");
    let sections: Vec<Section<'_>> = index
        .entries
        .iter()
        .map(|f| Section {
            heading: heading(&f.thesis, f.name()),
            title: &f.title,
            description: &f.description,
            scenario_file: Some(&f.file),
            thesis_reports: &f.thesis_reports,
            numbers: &f.numbers,
            pngs: f.pngs.to_vec(),
            links: if f.error.is_none() {
                vec![
                    format!("{}/summary.json", f.dir),
                    format!("{}/index.html", f.dir),
                ]
            } else {
                vec![]
            },
            error: f.error.as_deref(),
        })
        .collect();
    html::page("The thesis, reproduced", &intro, &sections)
}

/// `index.md`.
pub fn index_markdown(index: &Index<'_>) -> String {
    let mut s = String::from("# The thesis, reproduced\n\n");
    let _ = writeln!(
        s,
        "Every scenario of `{}`, run by `ftc reproduce{}`. Each section names the thesis \
         figure the scenario reproduces, the key numbers of its `summary.json` and its plots.\n",
        index.configs,
        index.command()
    );
    if let Some(q) = index.quick {
        let _ = writeln!(
            s,
            "**Quick run**: the campaigns were shrunk to {} flights per \
             cell and their first and last fault levels (and controller levels, when no \
             recorded flight needs the others), and the envelope identification to a \
             {}x{}x{} grid; their numbers are not the thesis's. Run without `--quick` for \
             those.\n",
            q.trials_per_cell, q.envelope_grid[0], q.envelope_grid[1], q.envelope_grid[2]
        );
    }
    for f in index.entries {
        let thesis = if f.thesis.is_empty() {
            "(no thesis reference)"
        } else {
            &f.thesis
        };
        let _ = writeln!(s, "## {thesis}: `{}`\n", f.name());
        if !f.title.is_empty() {
            let _ = writeln!(s, "{}\n", f.title);
        }
        let _ = writeln!(s, "Scenario `{}` ({}).", f.file, f.studies.join(", "));
        if let Some(e) = &f.error {
            let _ = writeln!(s, "\n**Failed**: {e}\n");
            continue;
        }
        let _ = writeln!(
            s,
            "Output [`{}/`]({}/), [`summary.json`]({}/summary.json).\n",
            f.dir, f.dir, f.dir
        );
        if !f.thesis_reports.is_empty() {
            let _ = writeln!(s, "The thesis reports:\n");
            for n in &f.thesis_reports {
                let _ = writeln!(s, "- {n}");
            }
            let _ = writeln!(s, "\nThis run:\n");
        }
        for n in &f.numbers {
            let _ = writeln!(s, "- {n}");
        }
        s.push('\n');
        for p in &f.pngs {
            let _ = writeln!(s, "[![{p}]({p})]({p})\n");
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entries(numbers: &[String], pngs: &[String]) -> Vec<FigureEntry> {
        vec![
            FigureEntry {
                file: "configs/thesis/example3.toml".into(),
                scenario: "example3".into(),
                studies: vec!["designs".into()],
                thesis: "Example 3".into(),
                title: "Polytopic stability".into(),
                dir: "example3".into(),
                numbers: numbers.to_vec(),
                pngs: pngs.to_vec(),
                ..Default::default()
            },
            FigureEntry {
                file: "configs/thesis/broken.toml".into(),
                error: Some("line 3: <bad> key".into()),
                ..Default::default()
            },
        ]
    }

    #[test]
    fn the_markdown_index_has_a_section_per_entry_and_says_what_failed() {
        let numbers = vec!["t* = 0.01".to_owned()];
        let pngs = vec!["example3/fig.png".to_owned()];
        let e = entries(&numbers, &pngs);
        let md = index_markdown(&Index {
            configs: "configs/thesis",
            entries: &e,
            quick: None,
        });
        assert!(md.starts_with("# The thesis, reproduced\n\nEvery scenario of `configs/thesis`, run by `ftc reproduce`."), "{md}");
        assert!(md.contains("## Example 3: `example3`\n\nPolytopic stability\n\nScenario `configs/thesis/example3.toml` (designs).\nOutput [`example3/`](example3/), [`summary.json`](example3/summary.json).\n\n- t* = 0.01\n\n[![example3/fig.png](example3/fig.png)](example3/fig.png)\n"), "{md}");
        assert!(md.contains("## (no thesis reference): `configs/thesis/broken.toml`\n\nScenario `configs/thesis/broken.toml` ().\n\n**Failed**: line 3: <bad> key\n"), "{md}");
        assert!(!md.contains("Quick run"));
    }

    #[test]
    fn the_html_index_lists_every_entry_and_warns_of_a_quick_run() {
        let numbers = vec![];
        let e = entries(&numbers, &[]);
        let html = index_html(&Index {
            configs: "configs/<thesis>",
            entries: &e,
            quick: Some(QuickRun {
                trials_per_cell: 2,
                envelope_grid: [2, 1, 2],
            }),
        });
        assert!(
            html.contains(
                "<code>configs/&lt;thesis&gt;</code>, run by <code>ftc reproduce --quick</code>"
            ),
            "{html}"
        );
        assert!(html.contains("shrunk to 2 flights per cell"), "{html}");
        assert!(html.contains("to a 2x1x2 grid"), "{html}");
        assert!(
            html.contains(
                "<ul><li>Example 3: example3</li><li>configs/thesis/broken.toml (FAILED)</li></ul>"
            ),
            "{html}"
        );
        assert!(
            html.contains("<div class=\"fail\"><b>Failed</b>: line 3: &lt;bad&gt; key</div>"),
            "{html}"
        );
        assert!(
            html.contains("<a href=\"example3/summary.json\">example3/summary.json</a>"),
            "{html}"
        );
        assert!(
            html.contains("<p class=\"small\">(no numbers)</p>"),
            "{html}"
        );
    }
}
