//! End-to-end tests of `ftc trim`, `ftc linearize` and `ftc envelope` (the nonlinear B747).

use crate::common;

use common::{ftc, json};

use serde_json::Value;

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn trim_json_has_the_documented_keys_and_balances_the_aircraft() {
    let v = json(&ftc(&[
        "trim",
        "--speed",
        "237.5",
        "--altitude",
        "8000",
        "--gamma-deg",
        "0",
        "--json",
    ]));
    let x = floats(&v["x"]);
    let u = floats(&v["u"]);
    assert_eq!((x.len(), u.len()), (10, 8));
    assert_eq!(x[3], 237.5);
    assert_eq!(x[9], 8000.0);
    // A0[phi, r] = tan(theta) = 0.027603 at the envelope centre.
    let alpha_deg = v["alpha_deg"].as_f64().unwrap();
    assert!(
        (alpha_deg - 0.027603f64.atan().to_degrees()).abs() < 1e-3,
        "{alpha_deg}"
    );
    assert!(v["residual"].as_f64().unwrap() < 1e-10);
    // Four equal engines, thrust in B0's unit (0.01 N): about 43 kN each.
    assert!(u[4..]
        .iter()
        .all(|t| (*t - u[4]).abs() < 1e-6 && *t > 4.0e6 && *t < 4.6e6));
}

#[test]
fn linearize_json_reproduces_appendix_b_at_the_centre() {
    let v = json(&ftc(&["linearize", "--json"]));
    let a: Vec<Vec<f64>> = v["A"].as_array().unwrap().iter().map(floats).collect();
    let b: Vec<Vec<f64>> = v["B"].as_array().unwrap().iter().map(floats).collect();
    assert_eq!((a.len(), a[0].len(), b.len(), b[0].len()), (10, 10, 10, 8));
    // A few entries of (B.2) and (B.3): short-period and roll damping, control power.
    for (got, want) in [
        (a[1][1], -0.69185),
        (a[0][0], -0.79962),
        (a[4][4], -0.50424),
        (b[1][0], 2.3),
        (b[2][2], -0.22),
    ] {
        assert!((got / want - 1.0).abs() < 0.01, "{got} vs {want}");
    }
    assert_eq!(floats(&v["x_trim"]).len(), 10);
    assert_eq!(floats(&v["u_trim"]).len(), 8);
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes[0]["name"], "short period");
}

#[test]
fn climbing_beyond_the_engines_is_one_line_error_with_numbers() {
    let out = ftc(&["trim", "--gamma-deg", "10"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("N needed") && err.contains("available at 8000 m"),
        "{err}"
    );
    let out = ftc(&["linearize", "--stabilizer-deg", "-12"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("elevator would need"));
}

#[test]
fn envelope_sweeps_the_grid() {
    let v = json(&ftc(&["envelope", "--grid", "2x3x2", "--json"]));
    let models = v["models"].as_array().unwrap();
    assert_eq!(models.len(), 12);
    assert_eq!(v["grid"]["grid"], serde_json::json!([2, 3, 2]));
    // The Section 2.3.1 identification of the grid: A0 + E1 Δ1 F1, B0 + E2 Δ2 F2.
    let e1 = v["E1"].as_array().unwrap();
    let f1 = v["F1"].as_array().unwrap();
    assert_eq!(e1.len(), 10);
    assert_eq!(e1[0].as_array().unwrap().len(), f1.len());
    assert_eq!(v["A0"].as_array().unwrap().len(), 10);
    assert_eq!(v["B0"][0].as_array().unwrap().len(), 8);
    assert_eq!(v["E2"].as_array().unwrap().len(), 10);
    assert!(v["F2"].as_array().unwrap().len() >= 9);
    let params = v["parameters"].as_array().unwrap();
    assert_eq!(params.len(), f1.len() + v["F2"].as_array().unwrap().len());
    // hdot = V cos(gamma) (theta - alpha) moves with the grid: one parameter on A[h, alpha].
    assert!(params
        .iter()
        .any(|p| p["matrix"] == "A" && p["entries"][0]["row"] == 9 && p["entries"][0]["col"] == 4));
    let err = floats(&v["max_reproduction_error"]);
    assert!(err[0] < 1e-9 && err[1] < 1e-9, "{err:?}");
    // Every model is 10x10 / 10x8 and the corners of the box are there.
    assert!(models
        .iter()
        .all(|m| m["A"].as_array().unwrap().len() == 10));
    assert!(models
        .iter()
        .any(|m| m["gamma_deg"].as_f64().unwrap() == 10.0
            && m["altitude"].as_f64().unwrap() == 10000.0));
    let out = ftc(&["envelope", "--grid", "4x0x5"]);
    assert_eq!(out.status.code(), Some(1));
}
