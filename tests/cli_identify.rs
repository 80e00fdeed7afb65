//! End-to-end tests of `ftc identify`: Example 2 of the thesis, options, and one-line errors.

use crate::common;

use common::{ftc, json, stderr_line, write_file};

use serde_json::Value;

fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect()
}

fn assert_matrix(v: &Value, expected: &[&[f64]]) {
    let m = matrix(v);
    assert_eq!(m.len(), expected.len(), "{v}");
    for (row, e) in m.iter().zip(expected) {
        assert_eq!(row.len(), e.len(), "{v}");
        for (x, y) in row.iter().zip(e.iter()) {
            assert!((x - y).abs() < 1e-15, "{x} vs {y} in {v}");
        }
    }
}

#[test]
fn example_2_from_the_thesis() {
    let v = json(&ftc(&[
        "identify",
        "configs/identify/example2.toml",
        "--json",
    ]));
    assert_eq!(v["models"], 3);
    assert_matrix(&v["A0"], &[&[0.5, 2.0], &[0.5, 1.4]]);
    assert_matrix(&v["E1"], &[&[0.6, 0.0, 0.0], &[0.0, 0.4, 1.6]]);
    assert_matrix(&v["F1"], &[&[1.0, 0.0], &[1.0, 0.0], &[0.0, 1.0]]);
    assert_eq!(v["B0"], serde_json::json!([[], []]));
    assert_eq!(v["E2"], serde_json::json!([[], []]));
    assert_eq!(v["F2"], serde_json::json!([]));
    let p = v["parameters"].as_array().unwrap();
    assert_eq!(p.len(), 3);
    let moved: Vec<(u64, u64, f64)> = p
        .iter()
        .map(|p| {
            assert_eq!(p["matrix"], "A");
            let e = &p["entries"][0];
            (
                e["row"].as_u64().unwrap(),
                e["col"].as_u64().unwrap(),
                e["slope"].as_f64().unwrap(),
            )
        })
        .collect();
    for ((r, c, s), (er, ec, es)) in moved.iter().zip([(0, 0, 0.6), (1, 0, 0.4), (1, 1, 1.6)]) {
        assert_eq!((*r, *c), (er, ec));
        assert!((s - es).abs() < 1e-15);
    }
    assert_eq!(p[1]["delta"], 2);
    // Model 2 is the minimum of entry (1,1) and the maximum of (2,1) and (2,2).
    assert_eq!(v["input_deltas"][1], serde_json::json!([-1.0, 1.0, 1.0]));
    assert!(v["verification"]["max_error_a"].as_f64().unwrap() < 1e-15);
    assert!(v["verification"]["max_abs_delta"].as_f64().unwrap() <= 1.0);
}

#[test]
fn text_report_names_the_parameters() {
    let out = ftc(&["identify", "configs/identify/example2.toml"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("3 parameters in A, 0 in B"), "{text}");
    assert!(text.contains("δ3: A[1,1] slope 1.600000e0"), "{text}");
}

#[test]
fn grouping_and_certainty_flags() {
    // Column 1 moves as one (opposite senses), B(2,1) barely moves.
    let file = write_file(
        "ftc-cli-identify",
        "grouped.toml",
        r#"
[[model]]
A = [[-0.85, 2.1], [2.55, -4.2]]
B = [[1.0], [0.5]]
[[model]]
A = [[-1.5, 1.95], [4.5, -4.0]]
B = [[1.0], [0.5000000001]]
[[model]]
A = [[-0.5, 2.02], [1.5, -3.8]]
B = [[1.0], [0.5]]
"#,
    );
    let f = file.to_str().unwrap();
    let per_entry = json(&ftc(&["identify", f, "--json"]));
    assert_eq!(per_entry["parameters"].as_array().unwrap().len(), 5);
    let v = json(&ftc(&[
        "identify",
        f,
        "--grouping",
        "column",
        "--certain-below",
        "1e-9",
        "--json",
    ]));
    assert_eq!(v["grouping"], "column");
    let p = v["parameters"].as_array().unwrap();
    assert_eq!(p.len(), 3, "{v}");
    let entries = p[0]["entries"].as_array().unwrap();
    assert_eq!(entries.len(), 2);
    assert!((entries[0]["slope"].as_f64().unwrap() - 0.5).abs() < 1e-15);
    assert!((entries[1]["slope"].as_f64().unwrap() + 1.5).abs() < 1e-15);
    assert!(p.iter().all(|p| p["matrix"] == "A"));
    assert_eq!(v["E2"], serde_json::json!([[], []]));
    assert!(v["verification"]["max_error_b"].as_f64().unwrap() <= 0.5e-10 + 1e-16);
    assert!(v["verification"]["max_error_a"].as_f64().unwrap() < 1e-14);
}

#[test]
fn bad_files_give_one_line_errors_with_the_numbers() {
    let file = write_file(
        "ftc-cli-identify",
        "shapes.toml",
        "[[model]]\nA = [[1.0, 0.0], [0.0, 1.0]]\n[[model]]\nA = [[1.0]]\n",
    );
    let err = stderr_line(&ftc(&["identify", file.to_str().unwrap()]));
    assert!(
        err.contains("shape mismatch: A of model 2 is 1x1, A of model 1 is 2x2"),
        "{err}"
    );
    let file = write_file(
        "ftc-cli-identify",
        "mixed_b.toml",
        "[[model]]\nA = [[1.0]]\nB = [[1.0]]\n[[model]]\nA = [[2.0]]\n",
    );
    let err = stderr_line(&ftc(&["identify", file.to_str().unwrap()]));
    assert!(
        err.contains("[[model]] 2 has no B but [[model]] 1 has one"),
        "{err}"
    );
    let file = write_file("ftc-cli-identify", "empty.toml", "name = \"nothing\"\n");
    let err = stderr_line(&ftc(&["identify", file.to_str().unwrap()]));
    assert!(err.contains("no [[model]] tables"), "{err}");
    let err = stderr_line(&ftc(&[
        "identify",
        "configs/identify/example2.toml",
        "--grouping",
        "diagonal",
    ]));
    assert!(
        err.contains("--grouping diagonal: expected entry, column, row or any"),
        "{err}"
    );
    let err = stderr_line(&ftc(&[
        "identify",
        "configs/identify/example2.toml",
        "--certain-below=-1",
    ]));
    assert!(err.contains("certainty_absolute = -1 is invalid"), "{err}");
}
