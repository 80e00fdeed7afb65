//! Every scenario under `configs/` keeps its numbers: the `summary.json` of each (and the
//! `--json` document of the one-shot commands) is compared with a snapshot under
//! `tests/data/golden/`, number by number.
//!
//! This is a regression guard, not a source of truth: the values themselves are checked
//! against independent computations (scipy, cvxpy, the thesis) by the other tests. What this
//! test catches is a refactoring that changes any number or key a user reads. Numbers are
//! compared to a relative 1e-7 (plus 1e-9 absolute): the AVX2 and portable paths of `riccati`
//! (`RICCATI_PORTABLE=1`) give identical bits on an AMD EPYC, but another CPU's kernels or
//! libm may round differently in the last digits, and a changed formula moves far more than
//! 1e-7. Wall-clock keys (`..seconds`) are not compared.
//!
//! After an intended change of results, rewrite the snapshots with
//! `FTC_BLESS=1 cargo test -p ftc --test golden` and say why in the commit.

mod common;

use common::{fresh_dir, ftc, json, root};
use serde_json::Value;
use std::path::Path;

const RELATIVE: f64 = 1e-7;
const ABSOLUTE: f64 = 1e-9;
/// Wall-clock keys (`seconds`, `solve_seconds`, ...) depend on the machine and the moment.
fn compared(key: &str) -> bool {
    !key.ends_with("seconds")
}

fn golden_dir() -> std::path::PathBuf {
    root().join("tests/data/golden")
}

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Every difference between `expected` and `actual`, each as "key path: expected, actual".
fn differences(path: &str, expected: &Value, actual: &Value, out: &mut Vec<String>) {
    match (expected, actual) {
        (Value::Number(e), Value::Number(a)) => {
            let (e, a) = (e.as_f64().unwrap(), a.as_f64().unwrap());
            if (e - a).abs() > ABSOLUTE + RELATIVE * e.abs().max(a.abs()) {
                out.push(format!("{path}: was {e:e}, now {a:e}"));
            }
        }
        (Value::Object(e), Value::Object(a)) => {
            for (k, ev) in e {
                if !compared(k) {
                    continue;
                }
                match a.get(k) {
                    Some(av) => differences(&format!("{path}.{k}"), ev, av, out),
                    None => out.push(format!("{path}.{k}: missing now")),
                }
            }
            for k in a.keys().filter(|k| !e.contains_key(*k) && compared(k)) {
                out.push(format!("{path}.{k}: new key"));
            }
        }
        (Value::Array(e), Value::Array(a)) => {
            if e.len() != a.len() {
                out.push(format!("{path}: {} entries, now {}", e.len(), a.len()));
            }
            for (i, (ev, av)) in e.iter().zip(a).enumerate() {
                differences(&format!("{path}[{i}]"), ev, av, out);
            }
        }
        _ if expected != actual => out.push(format!("{path}: was {expected}, now {actual}")),
        _ => {}
    }
}

/// Compares `actual` with the snapshot `name`, or writes it when `FTC_BLESS` is set.
fn compare(name: &str, actual: &Value) -> Vec<String> {
    let file = golden_dir().join(format!("{name}.json"));
    if std::env::var_os("FTC_BLESS").is_some() {
        std::fs::create_dir_all(golden_dir()).unwrap();
        let text = serde_json::to_string_pretty(actual).unwrap();
        std::fs::write(&file, text + "\n").unwrap();
        return Vec::new();
    }
    let mut out = Vec::new();
    differences(name, &read_json(&file), actual, &mut out);
    out
}

fn assert_none(diffs: Vec<String>) {
    assert!(
        diffs.is_empty(),
        "{} difference(s) from tests/data/golden (first 20):\n{}",
        diffs.len(),
        diffs
            .iter()
            .take(20)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
}

#[test]
fn thesis_scenarios_keep_their_numbers() {
    let dir = fresh_dir("golden", "reproduce");
    let out = ftc(&["reproduce", "--quick", "--out", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut names: Vec<String> = std::fs::read_dir(root().join("configs/thesis"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert!(
        names.len() >= 13,
        "configs/thesis holds {} scenarios",
        names.len()
    );
    let mut diffs = Vec::new();
    for name in &names {
        let summary = read_json(&dir.join(name).join("summary.json"));
        diffs.extend(compare(&format!("thesis_quick_{name}"), &summary));
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert_none(diffs);
}

#[test]
fn scenario_and_campaign_configs_keep_their_numbers() {
    let mut diffs = Vec::new();
    for dir_name in ["scenarios", "campaigns"] {
        let mut files: Vec<_> = std::fs::read_dir(root().join("configs").join(dir_name))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        files.sort();
        for file in files {
            let stem = file.file_stem().unwrap().to_string_lossy().into_owned();
            let out_dir = fresh_dir("golden", &stem);
            let out = ftc(&[
                "run",
                file.to_str().unwrap(),
                "--out",
                out_dir.to_str().unwrap(),
            ]);
            assert!(
                out.status.success(),
                "{stem}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
            let summary = read_json(&out_dir.join("summary.json"));
            diffs.extend(compare(&format!("{dir_name}_{stem}"), &summary));
            let _ = std::fs::remove_dir_all(&out_dir);
        }
    }
    assert_none(diffs);
}

#[test]
fn one_shot_commands_keep_their_numbers() {
    let cases: &[(&str, &[&str])] = &[
        (
            "care_b747_nominal",
            &["care", "configs/problems/care_b747_nominal.toml", "--json"],
        ),
        (
            "identify_example2",
            &["identify", "configs/identify/example2.toml", "--json"],
        ),
        (
            "analyze_three_parameters",
            &["analyze", "configs/analyze/three_parameters.toml", "--json"],
        ),
        (
            "design_reconfigurable_rudder",
            &[
                "design",
                "--method",
                "reconfigurable",
                "--actuator",
                "rudder",
                "--fault",
                "0.8",
                "--json",
            ],
        ),
        (
            "design_nominal",
            &["design", "--method", "nominal", "--json"],
        ),
        (
            "design_reliable_rudder",
            &[
                "design",
                "--method",
                "reliable",
                "--actuator",
                "rudder",
                "--fault",
                "0.8",
                "--json",
            ],
        ),
        (
            "linearize_cruise",
            &[
                "linearize",
                "--speed",
                "237.5",
                "--altitude",
                "8000",
                "--json",
            ],
        ),
    ];
    let mut diffs = Vec::new();
    for (name, args) in cases {
        let value = json(&ftc(args));
        diffs.extend(compare(name, &value));
    }
    assert_none(diffs);
}
