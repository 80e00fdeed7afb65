//! `ftc allocate` on the shipped B747 files, text and `--json`, and `ftc check` of the same
//! files: the JSON's `u` attains `v` up to the reported `unattained` (recomputed here from
//! the file's `B`), stays within the bounds, and `ftc check` refuses what `ftc allocate`
//! refuses with the same line.

use crate::common;
use common::{ftc, json, stderr_line, write_file};

const MOMENTS: &str = "configs/allocation/b747_moments.toml";
const JAM: &str = "configs/allocation/b747_rudder_jam.toml";

#[test]
fn allocate_prints_text_and_json_that_agree_with_the_file() {
    let out = ftc(&["allocate", MOMENTS]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("saturated: rudder at its upper position limit 0.4363"),
        "{text}"
    );
    assert!(text.contains("direct allocation: v attainable"), "{text}");

    let j = json(&ftc(&["allocate", MOMENTS, "--json"]));
    let spec: toml::Table =
        toml::from_str(&std::fs::read_to_string(common::root().join(MOMENTS)).unwrap()).unwrap();
    let rows = |key: &str| -> Vec<f64> {
        spec[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_float().unwrap())
            .collect()
    };
    let b: Vec<Vec<f64>> = spec["B"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_float().unwrap())
                .collect()
        })
        .collect();
    let num = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let (u, unattained, v) = (num(&j["u"]), num(&j["unattained"]), rows("v"));
    let (lo, hi) = (rows("u_min"), rows("u_max"));
    for i in 0..3 {
        let bu: f64 = (0..8).map(|c| b[i][c] * u[c]).sum();
        assert!((v[i] - bu - unattained[i]).abs() < 1e-12, "row {i}");
        assert!(unattained[i].abs() < 1e-4, "row {i}: {}", unattained[i]);
    }
    for c in 0..8 {
        assert!(lo[c] <= u[c] && u[c] <= hi[c], "effector {c}");
    }
    assert_eq!(j["status"], "optimal");
    assert!(j["iterations"].as_u64().unwrap() >= 1);
    let saturated: Vec<&str> = j["saturated"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["effector"].as_str().unwrap())
        .collect();
    assert_eq!(saturated, ["rudder", "stabilizer"]);
    assert_eq!(j["direct"]["reach"], "attainable");
    // The WLS answer is optimal: the baseline's objective is not below it.
    assert!(j["objective"].as_f64().unwrap() <= j["pseudo_inverse"]["objective"].as_f64().unwrap());
}

#[test]
fn the_rudder_jam_is_held_and_the_rate_limits_bind() {
    let j = json(&ftc(&["allocate", JAM, "--json"]));
    assert_eq!(j["u"][2].as_f64().unwrap(), 0.174533);
    assert_eq!(j["states"][2]["state"], "stuck");
    assert!(j["saturated"]
        .as_array()
        .unwrap()
        .iter()
        .any(|s| s["limit"] == "rate"));
    let out = ftc(&["check", JAM]);
    assert!(out.status.success());
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        "ok: allocation (3 virtual controls, 8 effectors, rate limits, 1 not healthy)"
    );
}

#[test]
fn check_and_allocate_refuse_a_bad_file_with_the_same_line() {
    let text = std::fs::read_to_string(common::root().join(JAM))
        .unwrap()
        .replace(
            "u_prev = [0.0, 0.0, 0.0, 0.0,",
            "u_prev = [0.0, 0.45, 0.0, 0.0,",
        );
    let file = write_file("cli_allocate", "bad_rate_box.toml", &text);
    let f = file.to_str().unwrap();
    let check = stderr_line(&ftc(&["check", f]));
    let allocate = stderr_line(&ftc(&["allocate", f]));
    assert_eq!(check, allocate);
    assert!(
        check.trim_end().ends_with("bad_rate_box.toml: effector 1: the rate limits leave no position: max(u_min = -0.349066, u_prev + rate_min dt = 0.45 + -0.785398 x 0.01) = 0.44214602000000003 > min(u_max = 0.349066, u_prev + rate_max dt = 0.45 + 0.785398 x 0.01) = 0.349066 (effector 1 is `aileron`)"),
        "{check}"
    );
    let run = stderr_line(&ftc(&["run", f, "--out", "/nonexistent"]));
    assert!(run.contains("an allocation file"), "{run}");
}
