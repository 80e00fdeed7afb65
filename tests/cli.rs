//! End-to-end tests of the `ftc` binary: JSON keys, exit codes, and one-line errors.

use crate::common;

use common::{ftc, json, root, stderr_line, write_file};

use serde_json::Value;

#[test]
fn care_json_has_the_documented_keys_and_a_stabilizing_answer() {
    let v = json(&ftc(&[
        "care",
        "configs/problems/care_b747_nominal.toml",
        "--json",
    ]));
    let x = v["X"].as_array().unwrap();
    assert_eq!(x.len(), 10);
    assert_eq!(v["K"].as_array().unwrap().len(), 8);
    let poles = v["closed_loop_poles"].as_array().unwrap();
    assert_eq!(poles.len(), 10);
    assert!(poles.iter().all(|p| p[0].as_f64().unwrap() < 0.0));
    assert!(v["relative_residual"].as_f64().unwrap() < 1e-13);
    // Against scipy's answer committed by benches/peers/make_reference_values.py.
    let reference: Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("crates/riccati/tests/data/care_reference.json"))
            .unwrap(),
    )
    .unwrap();
    let case = &reference["cases"][0];
    assert_eq!(case["name"], "b747_nominal");
    let x_ref = case["X"].as_array().unwrap();
    let scale = 1.925e4;
    for (row, row_ref) in x.iter().zip(x_ref) {
        for (v, r) in row
            .as_array()
            .unwrap()
            .iter()
            .zip(row_ref.as_array().unwrap())
        {
            assert!((v.as_f64().unwrap() - r.as_f64().unwrap()).abs() < 1e-8 * scale);
        }
    }
}

#[test]
fn design_reconfigurable_reports_the_sweep() {
    let v = json(&ftc(&[
        "design",
        "--method",
        "reconfigurable",
        "--actuator",
        "rudder",
        "--fault",
        "0.8",
        "--json",
    ]));
    assert_eq!(v["faults"][0]["actuator"], "rudder");
    assert_eq!(v["faults"][0]["input"], 2);
    let ver = &v["verification"];
    assert_eq!(ver["passed"], true);
    assert!(ver["max_real_part"].as_f64().unwrap() < 0.0);
    assert_eq!(ver["sweep"]["cases_checked"], 11);
    assert!(
        ver["sweep"]["max_cost"].as_f64().unwrap()
            <= ver["cost_bound"].as_f64().unwrap() * (1.0 + 1e-9)
    );
    assert_eq!(v["K"].as_array().unwrap().len(), 8);
}

#[test]
fn design_theorem3_with_two_actuators_and_x0() {
    let v = json(&ftc(&[
        "design",
        "--method",
        "reconfigurable",
        "--actuator",
        "aileron,rudder",
        "--fault",
        "0.5,0.8",
        "--grid",
        "5",
        "--x0",
        "0,0,0,1,0.01,0.01,0,0,0,10",
        "--json",
    ]));
    assert_eq!(v["method"], "reconfigurable (Theorem 3)");
    assert_eq!(v["verification"]["sweep"]["cases_checked"], 25);
    assert_eq!(v["verification"]["cost_bound_kind"], "x0'Xx0");
    assert_eq!(v["verification"]["passed"], true);
}

#[test]
fn nominal_design_differs_from_the_reconfigurable_one() {
    let nominal = json(&ftc(&["design", "--json"]));
    let reconf = json(&ftc(&[
        "design",
        "--method",
        "reconfigurable",
        "--actuator",
        "rudder",
        "--fault",
        "0.8",
        "--json",
    ]));
    let k_rudder = |v: &Value| v["K"][2][2].as_f64().unwrap();
    assert!((k_rudder(&nominal) - k_rudder(&reconf)).abs() > 1e-3);
    assert_eq!(nominal["verification"]["passed"], true);
}

#[test]
fn unknown_actuator_is_one_clear_line() {
    let out = ftc(&[
        "design",
        "--method",
        "reconfigurable",
        "--actuator",
        "flaps",
        "--fault",
        "0.5",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let line = stderr_line(&out);
    assert!(
        line.contains("`flaps`") && line.contains("rudder"),
        "{line}"
    );
}

#[test]
fn fault_out_of_range_is_refused() {
    let out = ftc(&[
        "design",
        "--method",
        "reconfigurable",
        "--actuator",
        "rudder",
        "--fault",
        "1.5",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr_line(&out).contains("outside [0, 1]"));
}

#[test]
fn unstabilizable_care_names_the_mode() {
    let file = write_file("ftc-cli", "unstab.toml", "A = [[1.0, 0.0], [0.0, -1.0]]\nB = [[0.0], [1.0]]\nQ = [[1.0, 0.0], [0.0, 1.0]]\nR = [[1.0]]\n");
    let out = ftc(&["care", file.to_str().unwrap(), "--json"]);
    assert_eq!(out.status.code(), Some(1));
    let line = stderr_line(&out);
    assert!(
        line.contains("not stabilizable") && line.contains("state 1"),
        "{line}"
    );
}

#[test]
fn bad_shape_in_a_care_file_names_both_shapes() {
    let file = write_file("ftc-cli", "shape.toml", "A = [[1.0, 0.0], [0.0, -1.0]]\nB = [[0.0], [1.0], [2.0]]\nQ = [[1.0, 0.0], [0.0, 1.0]]\nR = [[1.0]]\n");
    let out = ftc(&["care", file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let line = stderr_line(&out);
    assert!(line.contains("3x1") && line.contains("2x1"), "{line}");
}
