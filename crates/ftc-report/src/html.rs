//! The HTML pages: `index.html` of one scenario run ([`scenario_page`]) and the parts the
//! index over many scenarios is built of ([`page`], [`Section`]).
//! Each scenario is a section with what the thesis reports on the left, this run's numbers
//! on the right, and its figures below (PNG, linked to the SVG). Self-contained pages: no
//! scripts, no external style sheets, relative links only, so the directory can be copied
//! or served as it is.

use std::fmt::Write as _;

/// `&`, `<`, `>` and quotes escaped for HTML text and attributes.
pub fn escape(text: &str) -> String {
    let mut s = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => s.push_str("&amp;"),
            '<' => s.push_str("&lt;"),
            '>' => s.push_str("&gt;"),
            '"' => s.push_str("&quot;"),
            '\'' => s.push_str("&#39;"),
            c => s.push(c),
        }
    }
    s
}

const STYLE: &str = "body{font-family:sans-serif;max-width:1250px;margin:2em auto;padding:0 1em;color:#222;line-height:1.4}\
h1{font-size:1.6em}h2{font-size:1.25em;border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}\
.cols{display:flex;gap:2em;flex-wrap:wrap}.cols>div{flex:1 1 420px}\
.thesis{background:#f5f3ea;padding:.2em 1em;border-left:4px solid #b59b4c}\
.ours{background:#eef3f8;padding:.2em 1em;border-left:4px solid #3b6ea5}\
.fail{background:#fbeaea;padding:.5em 1em;border-left:4px solid #b33}\
img{max-width:100%;border:1px solid #ddd;margin:.5em 0}code{background:#f2f2f2;padding:0 .2em}\
li{margin:.2em 0}.small{color:#666;font-size:.9em}";

/// One section of a report page.
pub struct Section<'a> {
    /// The section's `<h2>` (see [`heading`]).
    pub heading: String,
    /// In bold under the heading, unless empty.
    pub title: &'a str,
    /// A paragraph under the title, unless empty.
    pub description: &'a str,
    /// The scenario file, named under the description.
    pub scenario_file: Option<&'a str>,
    /// What the thesis reports, in a column beside `numbers` (left out when empty).
    pub thesis_reports: &'a [String],
    /// This run's numbers, one list item each.
    pub numbers: &'a [String],
    /// Figure files (PNG), relative to the page.
    pub pngs: Vec<String>,
    /// Other files to link (summary.json, CSVs), relative to the page.
    pub links: Vec<String>,
    /// Why the scenario failed: then only this is shown, in place of numbers and figures.
    pub error: Option<&'a str>,
}

fn list(items: &[String], empty: &str) -> String {
    if items.is_empty() {
        return format!("<p class=\"small\">{}</p>", escape(empty));
    }
    let mut s = String::from("<ul>");
    for i in items {
        let _ = write!(s, "<li>{}</li>", escape(i));
    }
    s.push_str("</ul>");
    s
}

fn section(out: &mut String, s: &Section<'_>) {
    let _ = writeln!(out, "<h2>{}</h2>", escape(&s.heading));
    if !s.title.is_empty() {
        let _ = writeln!(out, "<p><b>{}</b></p>", escape(s.title));
    }
    if !s.description.is_empty() {
        let _ = writeln!(out, "<p>{}</p>", escape(s.description));
    }
    if let Some(f) = s.scenario_file {
        let _ = writeln!(
            out,
            "<p class=\"small\">Scenario <code>{}</code></p>",
            escape(f)
        );
    }
    if let Some(e) = s.error {
        let _ = writeln!(
            out,
            "<div class=\"fail\"><b>Failed</b>: {}</div>",
            escape(e)
        );
        return;
    }
    // A scenario of one's own quotes no thesis: then this run's numbers stand alone.
    let thesis = if s.thesis_reports.is_empty() {
        String::new()
    } else {
        format!(
            "<div class=\"thesis\"><h3>The thesis reports</h3>{}</div>",
            list(s.thesis_reports, "")
        )
    };
    let _ = writeln!(
        out,
        "<div class=\"cols\">{thesis}<div class=\"ours\"><h3>This run</h3>{}</div></div>",
        list(s.numbers, "(no numbers)")
    );
    for p in &s.pngs {
        let svg = p.strip_suffix(".png").map(|stem| format!("{stem}.svg"));
        let target = svg.as_deref().unwrap_or(p);
        let _ = writeln!(
            out,
            "<p><a href=\"{}\"><img src=\"{}\" alt=\"{}\"></a></p>",
            escape(target),
            escape(p),
            escape(p)
        );
    }
    if !s.links.is_empty() {
        let links: Vec<String> = s
            .links
            .iter()
            .map(|l| format!("<a href=\"{}\">{}</a>", escape(l), escape(l)))
            .collect();
        let _ = writeln!(out, "<p class=\"small\">Files: {}</p>", links.join(", "));
    }
}

/// A whole page: a title, an introduction (already HTML) and the sections.
pub fn page(title: &str, intro_html: &str, sections: &[Section<'_>]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title><style>{STYLE}</style></head><body>",
        escape(title)
    );
    let _ = writeln!(out, "<h1>{}</h1>", escape(title));
    out.push_str(intro_html);
    for s in sections {
        section(&mut out, s);
    }
    out.push_str("</body></html>\n");
    out
}

/// The heading of a scenario: `Figure 4.4: fig4_4`, or the name alone.
pub fn heading(thesis: &str, name: &str) -> String {
    if thesis.is_empty() {
        name.to_owned()
    } else {
        format!("{thesis}: {name}")
    }
}

/// What the page of one scenario run shows.
#[derive(Debug, Clone, Copy)]
pub struct ScenarioPage<'a> {
    /// The scenario's name.
    pub scenario: &'a str,
    /// Its title, in bold under the heading (unless empty).
    pub title: &'a str,
    /// Its thesis reference (`Figure 4.4`), or empty.
    pub thesis: &'a str,
    /// A paragraph under the title (unless empty).
    pub description: &'a str,
    /// What the thesis reports, shown beside this run's numbers.
    pub thesis_reports: &'a [String],
    /// The studies run, in order.
    pub studies: &'a [&'a str],
    /// This run's key numbers, one line each.
    pub numbers: &'a [String],
    /// Every file written, relative to the page: PNGs are shown (linked to their SVG), the
    /// others but `index.html` linked.
    pub files: &'a [String],
}

/// `index.html` of one scenario run (`ftc run`).
pub fn scenario_page(p: &ScenarioPage<'_>) -> String {
    let pngs: Vec<String> = p
        .files
        .iter()
        .filter(|f| f.ends_with(".png"))
        .cloned()
        .collect();
    let links: Vec<String> = p
        .files
        .iter()
        .filter(|f| !f.ends_with(".png") && !f.ends_with(".svg") && *f != "index.html")
        .cloned()
        .collect();
    let s = Section {
        heading: heading(p.thesis, p.scenario),
        title: p.title,
        description: p.description,
        scenario_file: None,
        thesis_reports: p.thesis_reports,
        numbers: p.numbers,
        pngs,
        links,
        error: None,
    };
    page(
        &format!("ftc run: {}", p.scenario),
        &format!(
            "<p class=\"small\">Studies: {}. Every number below is in <a href=\"summary.json\">summary.json</a>.</p>",
            escape(&p.studies.join(", "))
        ),
        &[s],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped_and_figures_link_to_their_svg() {
        let reports = vec!["P = [0.1733 -0.08] & <more>".to_owned()];
        let numbers = vec!["t* = 0.01".to_owned()];
        let s = Section {
            heading: heading("Example 3", "example3"),
            title: "",
            description: "",
            scenario_file: Some("configs/thesis/example3.toml"),
            thesis_reports: &reports,
            numbers: &numbers,
            pngs: vec!["fig.png".into()],
            links: vec!["summary.json".into()],
            error: None,
        };
        let html = page("t", "", &[s]);
        assert!(
            html.contains("P = [0.1733 -0.08] &amp; &lt;more&gt;"),
            "{html}"
        );
        assert!(
            html.contains("<a href=\"fig.svg\"><img src=\"fig.png\""),
            "{html}"
        );
        assert!(html.contains("<h2>Example 3: example3</h2>"));
        assert!(html.contains("<a href=\"summary.json\">summary.json</a>"));
        assert!(html.contains("The thesis reports"));
        let none: Vec<String> = vec![];
        let own = Section {
            heading: "mine".into(),
            title: "",
            description: "",
            scenario_file: None,
            thesis_reports: &none,
            numbers: &numbers,
            pngs: vec![],
            links: vec![],
            error: None,
        };
        let html = page("t", "", &[own]);
        assert!(!html.contains("The thesis reports"), "{html}");
        assert!(
            html.contains("<h3>This run</h3><ul><li>t* = 0.01</li></ul>"),
            "{html}"
        );
    }

    #[test]
    fn escape_escapes_markup_and_both_quotes_and_nothing_else() {
        assert_eq!(
            escape(r#"a & b < c > d "e" 'f' ε ±"#),
            "a &amp; b &lt; c &gt; d &quot;e&quot; &#39;f&#39; ε ±"
        );
        // Already-escaped text is escaped again (the input is text, not HTML).
        assert_eq!(escape("&amp;"), "&amp;amp;");
        assert_eq!(escape(""), "");
    }

    #[test]
    fn the_scenario_page_shows_pngs_links_the_other_files_and_lists_the_studies() {
        let files: Vec<String> = [
            "run.csv",
            "fig.svg",
            "fig.png",
            "summary.json",
            "index.html",
        ]
        .map(String::from)
        .to_vec();
        let reports = vec!["detection at 12.3 s".to_owned()];
        let numbers = vec!["detections: 1, switches: 1".to_owned()];
        let html = scenario_page(&ScenarioPage {
            scenario: "fig3_4",
            title: "Rudder fault",
            thesis: "Figure 3.4",
            description: "a <fault>",
            thesis_reports: &reports,
            studies: &["designs", "simulation"],
            numbers: &numbers,
            files: &files,
        });
        assert!(html.starts_with("<!DOCTYPE html>"));
        assert!(html.contains("<title>ftc run: fig3_4</title>"), "{html}");
        assert!(html.contains("<h2>Figure 3.4: fig3_4</h2>"), "{html}");
        assert!(html.contains("Studies: designs, simulation."), "{html}");
        assert!(html.contains("<p>a &lt;fault&gt;</p>"), "{html}");
        assert!(
            html.contains("<a href=\"fig.svg\"><img src=\"fig.png\" alt=\"fig.png\"></a>"),
            "{html}"
        );
        assert!(
            html.contains("Files: <a href=\"run.csv\">run.csv</a>, <a href=\"summary.json\">summary.json</a></p>"),
            "{html}"
        );
        assert!(html.contains("<li>detection at 12.3 s</li>"));
        assert!(html.ends_with("</body></html>\n"));
    }
}
