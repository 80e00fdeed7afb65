//! `ftc analyze` on the committed example: the margin brackets the independent k* of
//! `crates/lft-uncertainty/tests/data/robust_reference.json` (case three_b, from
//! `benches/peers/make_robust_reference.py`), and the worst Δ really puts an eigenvalue of
//! `A + E diag(worst_delta) F` on the imaginary axis.

use std::path::Path;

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
