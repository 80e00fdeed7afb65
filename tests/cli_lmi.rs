//! End-to-end tests of `ftc design --method polytopic|reliable|guaranteed-cost`: JSON keys,
//! exit codes, one-line errors.

use crate::common;

use common::{fresh_dir, ftc, json, root, stderr_line, write_file};

#[test]
fn reliable_rudder90_reports_status_and_verification() {
    let v = json(&ftc(&[
        "design",
        "--method",
        "reliable",
        "--actuator",
        "rudder",
        "--fault",
        "0.9",
        "--json",
    ]));
    assert_eq!(v["method"], "reliable (Theorem 5)");
    assert_eq!(v["status"], "solved");
    assert!(v["iterations"].as_u64().unwrap() > 0);
    assert!(v["solve_seconds"].as_f64().unwrap() > 0.0);
    assert!(v["lmi_min_margin"].as_f64().unwrap() > 0.0);
    assert_eq!(v["formulation"], "decoupled");
    assert_eq!(v["K"].as_array().unwrap().len(), 8);
    assert_eq!(v["K"][0].as_array().unwrap().len(), 10);
    assert_eq!(v["closed_loop_poles"].as_array().unwrap().len(), 10);
    let ver = &v["verification"];
    assert_eq!(ver["passed"], true);
    assert_eq!(ver["lmi_holds"], true);
    assert!(ver["max_real_part"].as_f64().unwrap() < 0.0);
    let blocks = ver["lmi_blocks"].as_array().unwrap();
    assert_eq!(blocks.len(), 5);
    assert_eq!(blocks[1]["name"], "(4.24) eps = [0.9]");
    assert_eq!(blocks[1]["size"], 62);
    assert_eq!(ver["spectrum"]["cases"], 11 * 33);
}

#[test]
fn reliable_as_written_is_selectable() {
    let v = json(&ftc(&[
        "design",
        "--method",
        "reliable",
        "--actuator",
        "rudder",
        "--fault",
        "0.9",
        "--formulation",
        "as-written",
        "--grid",
        "3",
        "--json",
    ]));
    assert_eq!(v["formulation"], "as-written");
    assert_eq!(v["status"], "solved");
    assert_eq!(v["verification"]["passed"], true);
}

#[test]
fn guaranteed_cost_bound_is_lambda_and_above_the_true_costs() {
    let v = json(&ftc(&[
        "design",
        "--method",
        "guaranteed-cost",
        "--actuator",
        "rudder",
        "--fault",
        "0.9",
        "--x0",
        "0,0,0,1,0,0.02,0.05,0,0,5",
        "--grid",
        "4",
        "--json",
    ]));
    assert_eq!(v["method"], "guaranteed cost (Theorem 6)");
    let ver = &v["verification"];
    assert_eq!(ver["passed"], true);
    assert_eq!(ver["cost_bound_kind"], "lambda (Theorem 6)");
    let lambda = ver["cost_bound"].as_f64().unwrap();
    let worst = ver["max_true_cost"].as_f64().unwrap();
    assert!(worst > 0.0 && worst <= lambda, "{worst} vs {lambda}");
    assert!(ver["lmi_blocks"]
        .as_array()
        .unwrap()
        .iter()
        .any(|b| b["name"] == "(4.36)"));
}

#[test]
fn polytopic_with_a_vertices_file() {
    let text = std::fs::read_to_string(root().join("configs/models/b747_appendix_b.toml")).unwrap();
    let model: toml::Value = toml::from_str(&text).unwrap();
    let a = model["nominal"]["A"].clone();
    // A second vertex: roll damping L_p 10 % weaker.
    let mut a2 = a.clone();
    let lp = a2[0][0].as_float().unwrap();
    a2.as_array_mut().unwrap()[0].as_array_mut().unwrap()[0] = toml::Value::Float(0.9 * lp);
    let mut doc = toml::map::Map::new();
    doc.insert("vertices".into(), toml::Value::Array(vec![a, a2]));
    let file = write_file(
        "ftc-cli-lmi",
        "vertices.toml",
        &toml::to_string(&doc).unwrap(),
    );
    let v = json(&ftc(&[
        "design",
        "--method",
        "polytopic",
        "--actuator",
        "rudder",
        "--fault",
        "0.8",
        "--vertices",
        file.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(v["method"], "polytopic (Corollary 1, 2 vertices)");
    assert_eq!(v["status"], "solved");
    assert_eq!(v["verification"]["passed"], true);
    assert_eq!(v["verification"]["spectrum"]["model_cases"], 2);
}

#[test]
fn polytopic_on_the_b747_box_asks_for_vertices() {
    let out = ftc(&[
        "design",
        "--method",
        "polytopic",
        "--actuator",
        "rudder",
        "--fault",
        "0.8",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let line = stderr_line(&out);
    assert!(
        line.contains("2^25") && line.contains("--vertices"),
        "{line}"
    );
}

#[test]
fn bad_input_is_one_clear_line() {
    for (args, needle) in [
        (
            vec![
                "--method",
                "reliable",
                "--actuator",
                "flaps",
                "--fault",
                "0.5",
            ],
            "`flaps`",
        ),
        (
            vec![
                "--method",
                "reliable",
                "--actuator",
                "rudder",
                "--fault",
                "1.5",
            ],
            "outside [0, 1]",
        ),
        (vec!["--method", "reliable", "--fault", "0.5"], "--actuator"),
        (
            vec![
                "--method",
                "guaranteed-cost",
                "--actuator",
                "rudder",
                "--fault",
                "0.9",
            ],
            "--x0",
        ),
        (
            vec![
                "--method",
                "reliable",
                "--actuator",
                "rudder",
                "--fault",
                "0.9",
                "--formulation",
                "fast",
            ],
            "decoupled, condensed or as-written",
        ),
        (
            vec![
                "--method",
                "guaranteed-cost",
                "--actuator",
                "rudder",
                "--fault",
                "0.9",
                "--x0",
                "1,2",
            ],
            "10 states",
        ),
        (
            vec![
                "--method",
                "reconfigurable",
                "--actuator",
                "rudder",
                "--fault",
                "0.9",
                "--formulation",
                "condensed",
            ],
            "LMI methods",
        ),
    ] {
        let mut all = vec!["design"];
        all.extend(args.iter());
        let out = ftc(&all);
        assert_eq!(out.status.code(), Some(1), "{all:?}");
        let line = stderr_line(&out);
        assert!(line.contains(needle), "{all:?}: {line}");
    }
}

#[test]
fn plot_writes_the_figure_4_4_eigenvalue_map_and_json_carries_the_spectra() {
    let dir = fresh_dir("ftc-cli-lmi-plot", "fig4_4");
    let d = dir.to_str().unwrap();
    let out = ftc(&[
        "design",
        "--method",
        "reliable",
        "--actuator",
        "rudder",
        "--fault",
        "0.9",
        "--grid",
        "5",
        "--plot",
        d,
        "--json",
    ]);
    let v = json(&out);
    let spectra = v["verification"]["spectrum"]["first_model_spectra"]
        .as_array()
        .unwrap();
    assert_eq!(spectra.len(), 5, "one entry per grid point");
    assert_eq!(spectra[4]["eps"][0].as_f64().unwrap(), 0.9);
    for point in spectra {
        let poles = point["poles"].as_array().unwrap();
        assert_eq!(poles.len(), 10);
        // Theorem 5's promise, point by point: every pole in the open left half plane.
        assert!(poles.iter().all(|p| p[0].as_f64().unwrap() < 0.0));
    }
    for f in ["eigenvalues.svg", "eigenvalues.png"] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
    let out = ftc(&["design", "--method", "nominal", "--plot", d]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr_line(&out).contains("--plot draws the fault-grid spectrum of the LMI methods"));
    let _ = std::fs::remove_dir_all(&dir);
}
