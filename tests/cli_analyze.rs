//! `ftc analyze` on the committed example: the margin brackets the independent k* of
//! `crates/lft-uncertainty/tests/data/robust_reference.json` (case three_b, from
//! `benches/peers/make_robust_reference.py`), and the worst Δ really puts an eigenvalue of
//! `A + E diag(worst_delta) F` on the imaginary axis.

use crate::common;
use common::{ftc, json, stderr_line, write_file};
use std::path::Path;

const FIG3_4: &str = include_str!("../configs/thesis/fig3_4.toml");
const THREE: &str = include_str!("../configs/analyze/three_parameters.toml");

/// Figure 3.4 with its `[[analyses]]` replaced by `analyses` (TOML text).
fn fig3_4_with(analyses: &str) -> String {
    let cut = FIG3_4
        .find("[[analyses]]")
        .expect("fig3_4 has [[analyses]]");
    format!("{}{analyses}", &FIG3_4[..cut])
}

#[test]
fn three_parameter_example_brackets_the_reference_margin() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let out =
        ftc::analyze::analyze_file(&root.join("configs/analyze/three_parameters.toml")).unwrap();
    let text = std::fs::read_to_string(
        root.join("crates/lft-uncertainty/tests/data/robust_reference.json"),
    )
    .unwrap();
    let r: serde_json::Value = serde_json::from_str(&text).unwrap();
    let case = r["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "three_b")
        .unwrap();
    let kstar = case["kstar"].as_f64().unwrap();
    let upper = out.margin.upper.unwrap();
    assert!(out.margin.lower <= kstar && kstar <= upper * (1.0 + 1e-9));
    assert!(upper / out.margin.lower < 1.1);
    let d = out.worst_delta.clone().unwrap();
    let max = d.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    assert!((max - upper).abs() < 1e-12);
    let a = ftc_core::matrix::from_rows("A", &out.a).unwrap();
    let e = ftc_core::matrix::from_rows("E", &out.e).unwrap();
    let f = ftc_core::matrix::from_rows("F", &out.f).unwrap();
    let dd = faer::Mat::from_fn(d.len(), d.len(), |i, j| if i == j { d[i] } else { 0.0 });
    let m = &a + &e * &dd * &f;
    let ev: Vec<faer::c64> = m.eigenvalues().unwrap();
    assert!(ev.iter().any(|z| z.re.abs() < 1e-9));
    assert!(!out.robust_over_box);
    let json = serde_json::to_value(&out).unwrap();
    for key in [
        "margin",
        "worst_delta",
        "critical_frequency",
        "certificate",
        "seconds",
    ] {
        assert!(json.get(key).is_some(), "{key}");
    }
}

#[test]
fn bad_files_are_refused_with_the_reason() {
    let spec = ftc::analyze::AnalysisSpec {
        a: Some(vec![vec![-1.0]]),
        k: Some(vec![vec![1.0]]),
        ..Default::default()
    };
    let err = ftc::analyze::analyze_spec(&spec, Path::new(".")).unwrap_err();
    assert!(err.to_string().contains("not both"), "{err}");
    let unstable = ftc::analyze::AnalysisSpec {
        a: Some(vec![vec![0.5]]),
        e: Some(vec![vec![1.0]]),
        f: Some(vec![vec![1.0]]),
        ..Default::default()
    };
    let err = ftc::analyze::analyze_spec(&unstable, Path::new(".")).unwrap_err();
    assert!(err.to_string().contains("not Hurwitz"), "{err}");
}

/// `[[analyses]]` in a scenario: a gain of the bank is analysed on its design model with the
/// fault box it was designed for (the numbers of `ftc design --margin` for the same design),
/// and a closed loop of its own brackets the reference k* of case three_b.
#[test]
fn scenario_analyses_of_a_bank_gain_and_of_a_closed_loop() {
    // The closed loop of configs/analyze/three_parameters.toml as an [[analyses]] entry.
    let own: String = THREE
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("name"))
        .collect::<Vec<_>>()
        .join("\n");
    let text = fig3_4_with(&format!(
        "[[analyses]]\ngain = \"rudder_80\"\n\n[[analyses]]\nname = \"three_b\"\n{own}\n"
    ));
    let file = write_file("ftc-analyses", "fig3_4_analyses.toml", &text);
    let dir = common::fresh_dir("ftc-analyses", "run");
    let summary = json(&ftc(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(
        summary["studies"],
        serde_json::json!(["simulation", "analyses"])
    );
    let analyses = summary["analyses"].as_array().unwrap();
    assert_eq!(analyses.len(), 2);
    let design = json(&ftc(&[
        "design",
        "--method",
        "reconfigurable",
        "--actuator",
        "rudder",
        "--fault",
        "0.8",
        "--margin",
        "--json",
    ]));
    let margin = &design["robust_margin"];
    assert_eq!(analyses[0]["name"], "rudder_80");
    for key in [
        "lower",
        "upper",
        "parameters",
        "certificate",
        "robust_over_box",
    ] {
        assert_eq!(analyses[0][key], margin[key], "{key}");
    }
    // 34 Appendix B parameters, the rudder loss and its 3 products with Δ2.
    assert_eq!(analyses[0]["parameters"], 38);
    let lower = analyses[1]["lower"].as_f64().unwrap();
    let upper = analyses[1]["upper"].as_f64().unwrap();
    assert!(
        lower <= 0.774386 && 0.774386 <= upper * (1.0 + 1e-6),
        "{lower} {upper}"
    );
}

#[test]
fn scenario_analyses_that_name_no_gain_of_the_bank_are_refused_at_check() {
    for (analyses, message) in [
        (
            "[[analyses]]\ngain = \"rudder_90\"\n",
            "analyses[0].gain: `rudder_90` is not a gain of the bank (its gains: nominal, rudder_20, rudder_40, rudder_60, rudder_80, rudder_100)",
        ),
        (
            "[[analyses]]\nbank = true\nbuiltin = \"appendix_b\"\n",
            "analyses[0]: `gain` or `bank` analyses a gain of the scenario's bank on its own model; give either one of them or a closed loop (A, E, F, or a model with K), not both",
        ),
    ] {
        let file = write_file("ftc-analyses", "bad.toml", &fig3_4_with(analyses));
        let out = ftc(&["check", file.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(1));
        assert_eq!(
            stderr_line(&out),
            format!("error: {}: {message}\n", file.display())
        );
    }
    let lonely = "[scenario]\nname = \"lonely\"\n\n[[analyses]]\nbank = true\n";
    let file = write_file("ftc-analyses", "lonely.toml", lonely);
    let out = ftc(&["check", file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr_line(&out).contains("`gain`/`bank` need a bank of controllers"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `lqi` is a gain of a campaign's bank exactly when the campaign flies the servo loop.
#[test]
fn the_servo_gain_is_in_the_bank_of_a_campaign_with_the_allocated_loop_only() {
    let text =
        std::fs::read_to_string(common::root().join("configs/studies/fig5_7_allocated.toml"))
            .unwrap();
    assert!(text.contains("gain = \"lqi\""));
    let file = write_file("ftc-analyses", "servo.toml", &text);
    let out = ftc(&["check", file.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let without = text
        .replace(
            "[campaign.allocated]\nallocation = [\"passive\", \"oracle\", \"estimated\"]\n",
            "",
        )
        .replace(
            "values = [\"nominal\", \"lqi_passive\", \"lqi_oracle\", \"lqi_estimated\"]",
            "values = [\"nominal\"]",
        );
    assert_ne!(without, text);
    let file = write_file("ftc-analyses", "no_servo.toml", &without);
    let out = ftc(&["check", file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr_line(&out);
    assert!(
        err.contains("`lqi` is not a gain of the bank (its gains: nominal, elevator_10,"),
        "{err}"
    );
}
