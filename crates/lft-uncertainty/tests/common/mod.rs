//! What the reference-value tests share: the committed JSON files of
//! `benches/peers/make_*_reference.py` and their matrices.
#![allow(dead_code)]

use faer::Mat;
use serde_json::Value;

/// `tests/data/<file>`, parsed.
pub fn reference(file: &str) -> Value {
    let path = format!("{}/tests/data/{file}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap()
}

/// A matrix stored as an array of rows.
pub fn mat_of(v: &Value) -> Mat<f64> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).unwrap();
    ftc_core::matrix::from_rows("reference", &rows).unwrap()
}
