//! Every scenario under `configs/thesis`, `configs/scenarios` and `configs/campaigns` keeps
//! its numbers (the studies of `configs/studies/` are checked by integrity and their docs):
//! the `summary.json` of each (and the
//! `--json` document of the one-shot commands) is compared with a snapshot under
//! `tests/data/golden/`, number by number.
//!
//! This is a regression guard, not a source of truth: the values themselves are checked
//! against independent computations (scipy, cvxpy, the thesis) by the other tests. What this
//! test catches is a refactoring that changes any number or key a user reads. Numbers are
//! compared to a relative 1e-7 (plus 1e-9 absolute): the default arithmetic is the same bits
//! on every x86-64 CPU (`riccati`'s portable and AVX2+FMA paths, the default, agree bit for
//! bit), but another platform's libm may round differently in the last digits, and a changed
//! formula moves far more than 1e-7. Wall-clock keys (`..seconds`) are not compared.
//!
//! `one_shot_commands_keep_their_numbers_on_every_simd_path` runs the same snapshots on every
//! path the CPU has: `RICCATI_PORTABLE=1` as the default, and the opt-in AVX-512 kernels
//! (`RICCATI_SIMD=avx512`), whose last bits differ, with the keys that measure rounding
//! error compared as magnitudes ([`ROUNDING_KEYS`]); a campaign plans in the reference
//! arithmetic on every path, so its fingerprint and records are compared as usual.
//!
//! After an intended change of results, rewrite the snapshots with
//! `FTC_BLESS=1 cargo test -p ftc --test integration golden::` and say why in the commit.

use crate::common;

use common::{fresh_dir, ftc, json, root};
use serde_json::Value;
use std::path::Path;

const RELATIVE: f64 = 1e-7;
const ABSOLUTE: f64 = 1e-9;
/// Wall-clock keys (`seconds`, `solve_seconds`, ...) depend on the machine and the moment.
fn compared(key: &str) -> bool {
    !key.ends_with("seconds")
}

/// Keys whose values measure the rounding error of a computation (a residual, the gap
/// between two evaluations of one matrix, allowances derived from them, the Lemma 2
/// eigenvalue that is 0 in exact arithmetic at the worst fault). Another arithmetic gives
/// another rounding: on the AVX-512 path they are compared as magnitudes, within a factor of
/// [`ROUNDING_FACTOR`] of the snapshot (or both below 1e-13 of their scale, taken as 1).
const ROUNDING_KEYS: &[&str] = &[
    "relative_residual",
    "residual",
    "x_consistency_gap",
    "cost_tolerance",
    "lemma2_tolerance",
    "max_lemma2_eigenvalue",
];
const ROUNDING_FACTOR: f64 = 100.0;

/// How numbers are compared: as on the default path, or with [`ROUNDING_KEYS`] as
/// magnitudes (the AVX-512 path).
#[derive(Clone, Copy, PartialEq)]
enum Arithmetic {
    Reference,
    Avx512,
}

fn golden_dir() -> std::path::PathBuf {
    root().join("tests/data/golden")
}

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Every difference between `expected` and `actual`, each as "key path: expected, actual",
/// in the arithmetic this test process asks of the `ftc` it runs (`RICCATI_SIMD=avx512`
/// in the environment selects the AVX-512 kernels on a CPU that has them).
fn differences(path: &str, expected: &Value, actual: &Value, out: &mut Vec<String>) {
    differences_in(ambient_arithmetic(), path, expected, actual, out)
}

fn ambient_arithmetic() -> Arithmetic {
    let asked =
        std::env::var("RICCATI_SIMD").is_ok_and(|v| v.trim().eq_ignore_ascii_case("avx512"));
    let portable = std::env::var("RICCATI_PORTABLE").is_ok_and(|v| {
        matches!(
            v.trim().to_ascii_lowercase().as_str(),
            "1" | "true" | "yes" | "on"
        )
    });
    if asked && !portable && cpu_has_avx512() {
        Arithmetic::Avx512
    } else {
        Arithmetic::Reference
    }
}

fn cpu_has_avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx512f")
            && std::is_x86_feature_detected!("avx2")
            && std::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether the last key of `path` (before any `[i]`) is one of [`ROUNDING_KEYS`].
fn is_rounding_key(path: &str) -> bool {
    let last = path.rsplit('.').next().unwrap_or(path);
    let key = last.split('[').next().unwrap_or(last);
    ROUNDING_KEYS.contains(&key)
}

fn differences_in(
    arithmetic: Arithmetic,
    path: &str,
    expected: &Value,
    actual: &Value,
    out: &mut Vec<String>,
) {
    let differences = |path: &str, e: &Value, a: &Value, out: &mut Vec<String>| {
        differences_in(arithmetic, path, e, a, out)
    };
    match (expected, actual) {
        (Value::Number(e), Value::Number(a)) => {
            let (e, a) = (e.as_f64().unwrap(), a.as_f64().unwrap());
            if arithmetic == Arithmetic::Avx512 && is_rounding_key(path) {
                let tiny = e.abs().max(a.abs()) <= 1e-13;
                let same_magnitude =
                    a.abs() <= ROUNDING_FACTOR * e.abs() && e.abs() <= ROUNDING_FACTOR * a.abs();
                if !(tiny || same_magnitude) {
                    out.push(format!("{path}: was {e:e}, now {a:e} (a rounding measure)"));
                }
            } else if (e - a).abs() > ABSOLUTE + RELATIVE * e.abs().max(a.abs()) {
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

/// The one-shot commands of the snapshots: their names and arguments.
fn one_shot_cases() -> &'static [(&'static str, &'static [&'static str])] {
    &[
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
    ]
}

#[test]
fn one_shot_commands_keep_their_numbers() {
    let mut diffs = Vec::new();
    for (name, args) in one_shot_cases() {
        let value = json(&ftc(args));
        diffs.extend(compare(name, &value));
    }
    assert_none(diffs);
}

/// The paths to run the snapshots on besides the default, with their environment and how
/// their numbers compare; a path the CPU lacks is named on stderr.
fn other_simd_paths() -> Vec<(&'static str, (&'static str, &'static str), Arithmetic)> {
    let mut paths = vec![("portable", ("RICCATI_PORTABLE", "1"), Arithmetic::Reference)];
    if cpu_has_avx512() {
        paths.push(("avx512", ("RICCATI_SIMD", "avx512"), Arithmetic::Avx512));
    } else {
        eprintln!("SKIPPED the avx512 path: this CPU lacks AVX-512F");
    }
    paths
}

#[test]
fn one_shot_commands_keep_their_numbers_on_every_simd_path() {
    if std::env::var_os("FTC_BLESS").is_some() {
        return;
    }
    // One campaign besides the one-shot commands: its plan (fingerprint, hashed gains) and
    // records must be the same on every path.
    let campaign = "configs/campaigns/rudder_hard_over_switching_delay.toml";
    let mut diffs = Vec::new();
    for (path, env, arithmetic) in other_simd_paths() {
        for (name, args) in one_shot_cases() {
            let value = json(&common::ftc_with_env(args, &[env]));
            let mut d = Vec::new();
            differences_in(
                arithmetic,
                name,
                &read_json(&golden_dir().join(format!("{name}.json"))),
                &value,
                &mut d,
            );
            diffs.extend(d.into_iter().map(|d| format!("{path}: {d}")));
        }
        let out_dir = fresh_dir("golden-path", path);
        let out = common::ftc_with_env(
            &["run", campaign, "--out", out_dir.to_str().unwrap()],
            &[env],
        );
        assert!(
            out.status.success(),
            "{path}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let mut d = Vec::new();
        differences_in(
            Arithmetic::Reference,
            "campaigns_rudder_hard_over_switching_delay",
            &read_json(&golden_dir().join("campaigns_rudder_hard_over_switching_delay.json")),
            &read_json(&out_dir.join("summary.json")),
            &mut d,
        );
        diffs.extend(d.into_iter().map(|d| format!("{path}: {d}")));
        let _ = std::fs::remove_dir_all(&out_dir);
    }
    assert_none(diffs);
}
