//! End-to-end tests of `ftc run FILE --out DIR`: the thesis scenarios write the documented
//! files and keys, and a bad scenario fails with one line naming the key.

use crate::common;

use common::{fresh_dir, ftc, root};

use serde_json::Value;

/// The simulation part of `DIR/summary.json` (a scenario whose studies are a `[simulation]`,
/// and for the thesis banks the `[[analyses]]` of its gains).
fn summary(dir: &std::path::Path) -> Value {
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let studies = &v["studies"];
    assert!(
        *studies == serde_json::json!(["simulation"])
            || *studies == serde_json::json!(["simulation", "analyses"]),
        "{studies}"
    );
    v["simulation"].clone()
}

/// Figure 3.4's two rudder faults (20 % at 35 s, 80 % at 75 s): each detected within 1 s, its
/// loss estimated within `tolerance`, and the switches to `rudder_20` then `rudder_80`.
fn assert_figure_3_4_detections(v: &Value, tolerance: f64) {
    let d = v["detections"].as_array().unwrap();
    assert_eq!(d.len(), 2, "{d:?}");
    for (det, (fault_time, eps)) in d.iter().zip([(35.0, 0.2), (75.0, 0.8)]) {
        assert_eq!(det["actuator"], "rudder");
        assert_eq!(det["fault_time"].as_f64(), Some(fault_time));
        let delay = det["detect_time"].as_f64().unwrap() - fault_time;
        assert!((0.0..1.0).contains(&delay), "{det}");
        assert!(
            (det["estimated_eps"].as_f64().unwrap() - eps).abs() < tolerance,
            "{det}"
        );
    }
    let s = v["switches"].as_array().unwrap();
    let names: Vec<&str> = s
        .iter()
        .map(|w| w["controller"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["rudder_20", "rudder_80"]);
    assert!(s.iter().all(|w| w["time"].as_f64().is_some()));
}

#[test]
fn fig3_4_writes_summary_csv_and_plots_with_two_detections() {
    let dir = fresh_dir("ftc-cli-run", "fig3_4");
    let out = ftc(&[
        "run",
        "configs/thesis/fig3_4.toml",
        "--out",
        dir.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout: Value = serde_json::from_slice(&out.stdout).expect("one JSON document");
    let v = summary(&dir);
    assert_eq!(stdout["simulation"]["scenario"], v["scenario"]);
    assert_eq!(stdout["scenario"], "fig3_4");
    assert_figure_3_4_detections(&v, 0.05);
    let max = v["max_abs_state"].as_object().unwrap();
    assert_eq!(max.len(), 10);
    assert!(max["phi"].as_f64().unwrap() < 0.2);
    for f in [
        "run.csv",
        "fig3_4.svg",
        "fig3_4.png",
        "summary.json",
        "index.html",
    ] {
        let meta = std::fs::metadata(dir.join(f)).unwrap_or_else(|_| panic!("{f} missing"));
        assert!(meta.len() > 1000, "{f} is too small");
    }
    let png = std::fs::read(dir.join("fig3_4.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let csv = std::fs::read_to_string(dir.join("run.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(
        header.starts_with("t,p,q,r,V_TAS,alpha,beta,phi")
            && header.contains("r_filtered_rudder")
            && header.ends_with("controller,reference")
    );
    // 120 s at dt = 0.01 keeping every 5th sample: 2401 rows + header.
    assert_eq!(csv.lines().count(), 2402);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn fig4_2_flies_every_run_and_each_robust_run_switches_once() {
    let dir = fresh_dir("ftc-cli-run", "fig4_2");
    common::run_scenario("configs/thesis/fig4_2.toml", &dir);
    let v = summary(&dir);
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 8);
    assert!(runs.iter().all(|r| r["stop"]["kind"] == "completed"));
    let switches = v["switches"].as_array().unwrap();
    assert_eq!(switches.len(), 4);
    assert!(switches.iter().all(
        |w| w["controller"] == "rudder_80" && w["run"].as_str().unwrap().starts_with("robust")
    ));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_misspelled_key_or_signal_fails_with_one_line_naming_it() {
    let dir = fresh_dir("ftc-cli-run", "bad");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(root().join("configs/thesis/fig3_4.toml")).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, text.replace("window = 2.0", "windw = 2.0")).unwrap();
    let out = ftc(&[
        "run",
        bad.to_str().unwrap(),
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("fdi.windw: unknown field `windw`"), "{err}");
    std::fs::write(
        &bad,
        text.replace(
            "actuator = \"rudder\"\nstart_time = 75.0",
            "actuator = \"rudr\"\nstart_time = 75.0",
        ),
    )
    .unwrap();
    let out = ftc(&[
        "run",
        bad.to_str().unwrap(),
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("faults[1].actuator: `rudr` is not an input of model `b747_appendix_b`"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn per_channel_thresholds_replace_the_common_ones() {
    let dir = fresh_dir("ftc-cli-run", "channel_thresholds");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(root().join("configs/thesis/fig3_4.toml")).unwrap();
    let file = dir.join("high.toml");
    // A rudder threshold of 1 rad is never reached: no detection, no switch.
    std::fs::write(
        &file,
        text.replace(
            "thresholds = [0.003, 0.015]",
            "thresholds = [0.003, 0.015]\nchannel_thresholds = { rudder = [1.0] }",
        ),
    )
    .unwrap();
    let out = ftc(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = summary(&dir.join("o"));
    assert!(v["detections"].as_array().unwrap().is_empty());
    assert!(v["switches"].as_array().unwrap().is_empty());
    std::fs::write(
        &file,
        text.replace(
            "thresholds = [0.003, 0.015]",
            "thresholds = [0.003, 0.015]\nchannel_thresholds = { elevator = [1.0] }",
        ),
    )
    .unwrap();
    let out = ftc(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("fdi.channel_thresholds.elevator: `elevator` is not in fdi.channels"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_fdi_loop_flies_the_nonlinear_b747_and_isolates_both_rudder_faults() {
    // Figure 3.4's experiment on the nonlinear aircraft (plant = "nonlinear_b747"), with the
    // bank and residual generator designed on its linearization at the trim point.
    let dir = fresh_dir("ftc-cli-run", "nonlinear");
    common::run_scenario("configs/scenarios/fig3_4_nonlinear_b747.toml", &dir);
    let v = summary(&dir);
    assert_eq!(v["model"], "b747_linearized_V237.5_h8000_gamma0");
    assert_figure_3_4_detections(&v, 0.02);
    assert_eq!(v["runs"][0]["stop"]["kind"], "completed");
    // The doublets stay doublets: the roll angle never leaves +-10 deg.
    assert!(v["max_abs_state"]["phi"].as_f64().unwrap() < 10f64.to_radians());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_nonlinear_plant_needs_the_nonlinear_aircraft_in_the_model_section() {
    let text = std::fs::read_to_string(root().join("configs/thesis/fig3_4.toml"))
        .unwrap()
        .replace(
            "[simulation]\n",
            "[simulation]\nplant = \"nonlinear_b747\"\n",
        );
    let file = common::write_file("ftc-cli-run", "nl_linear_model.toml", &text);
    let out = ftc(&["check", file.to_str().unwrap()]);
    assert_eq!(
        common::stderr_line(&out),
        format!(
            "error: {}: simulation.plant = \"nonlinear_b747\" flies the aircraft of [model] aircraft = \"b747\" with trim = {{ speed, altitude, gamma_deg }}; give that [model]\n",
            file.display()
        )
    );
}

#[test]
fn a_theorem5_gain_flies_in_the_bank() {
    // Figure 3.4 with the 80 % gain designed by Theorem 5 (lmi-synthesis) instead of Theorem 2.
    let text = std::fs::read_to_string(root().join("configs/thesis/fig3_4.toml"))
        .unwrap()
        .replace(
            "{ name = \"rudder_80\", method = \"reconfigurable\"",
            "{ name = \"rudder_80\", method = \"reliable\"",
        );
    assert!(text.contains("method = \"reliable\""));
    let file = common::write_file("ftc-cli-run", "reliable_bank.toml", &text);
    let dir = fresh_dir("ftc-cli-run", "reliable_bank");
    common::run_scenario(file.to_str().unwrap(), &dir);
    let v = summary(&dir);
    let gain = v["bank"]
        .as_array()
        .unwrap()
        .iter()
        .find(|g| g["name"] == "rudder_80")
        .unwrap();
    assert_eq!(gain["origin"], "lmi-synthesis Theorem 5 (reliable)");
    assert!(gain["verified_max_real_part"].as_f64().unwrap() < 0.0);
    let names: Vec<&str> = v["switches"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["controller"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["rudder_20", "rudder_80"]);
    assert_eq!(v["runs"][0]["stop"]["kind"], "completed");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_scenario_on_a_model_file_designs_and_flies_it() {
    // configs/scenarios/lateral_own_model.toml: a 4-state lateral model from a file (path
    // relative to the scenario), two verified designs and a switching flight.
    let dir = fresh_dir("ftc-cli-run", "lateral");
    common::run_scenario("configs/scenarios/lateral_own_model.toml", &dir);
    let all: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(all["studies"], serde_json::json!(["designs", "simulation"]));
    for d in all["designs"].as_array().unwrap() {
        assert_eq!(d["model"], "b747_lateral_cruise");
        assert_eq!(d["passed"], true, "{}", d["name"]);
    }
    let v = &all["simulation"];
    let d = v["detections"].as_array().unwrap();
    assert_eq!(d.len(), 1, "{d:?}");
    assert_eq!(d[0]["actuator"], "aileron");
    assert!(
        (d[0]["estimated_eps"].as_f64().unwrap() - 0.6).abs() < 0.05,
        "{}",
        d[0]
    );
    assert_eq!(v["switches"][0]["controller"], "aileron_60");
    let _ = std::fs::remove_dir_all(&dir);
}
