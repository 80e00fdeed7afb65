//! Identify a norm-bounded LFT `A = A0 + E diag(δ) F`, `|δ| <= 1`, from linearizations: the
//! three state matrices of the thesis's Example 2 (Section 2.3.1, also
//! `configs/identify/example2.toml`), then check outside the identification that every input
//! matrix is `A0 + E diag(δ_i) F` for its fitted `δ_i` in the unit box.
//!
//! ```sh
//! cargo run -p lft-uncertainty --example identify_example2
//! ```

use faer::{mat, Mat};
use lft_uncertainty::{identify, IdentifyOptions};
use std::error::Error;

/// What the identification gave and the largest reproduction error recomputed here.
struct Identified {
    a0: Mat<f64>,
    e: Mat<f64>,
    f: Mat<f64>,
    deltas: Vec<Vec<f64>>,
    max_error: f64,
}

fn run() -> Result<Identified, Box<dyn Error>> {
    let no_b = Mat::zeros(2, 0);
    let models = vec![
        (mat![[1.0, 2.0], [0.1, -0.2]], no_b.clone()),
        (mat![[-0.1, 2.0], [0.9, 3.0]], no_b.clone()),
        (mat![[1.1, 2.0], [0.5, 2.0]], no_b),
    ];
    let id = identify(&models, &IdentifyOptions::default())?;
    let (a0, e, f) = (
        id.model.a0().to_owned(),
        id.model.e1().to_owned(),
        id.model.f1().to_owned(),
    );
    let mut max_error = 0.0f64;
    let mut deltas = Vec::new();
    for ((a, _), fit) in models.iter().zip(&id.input_deltas) {
        let k = fit.delta1.len();
        let d = Mat::from_fn(k, k, |i, j| if i == j { fit.delta1[i] } else { 0.0 });
        let rebuilt = &a0 + &e * &d * &f;
        max_error = max_error.max((&rebuilt - a).norm_max());
        deltas.push(fit.delta1.clone());
    }
    Ok(Identified {
        a0,
        e,
        f,
        deltas,
        max_error,
    })
}

fn main() -> Result<(), Box<dyn Error>> {
    let id = run()?;
    println!("A0 = {:?}", id.a0);
    println!("E  = {:?}", id.e);
    println!("F  = {:?}", id.f);
    for (i, d) in id.deltas.iter().enumerate() {
        println!("model {}: delta = {d:?}", i + 1);
    }
    println!(
        "largest |A_i - (A0 + E diag(delta_i) F)| = {:.1e}",
        id.max_error
    );
    Ok(())
}

#[cfg(test)]
#[test]
fn example_2_is_identified_as_the_thesis_prints_it() {
    main().unwrap();
    let id = run().unwrap();
    // The thesis: A_p = [0.5 2; 0.5 1.4] + [0.6 0 0; 0 0.4 1.6] diag(δ) [1 0; 1 0; 0 1].
    let close = |x: &Mat<f64>, y: Mat<f64>| (x - &y).norm_max() < 1e-15;
    assert!(close(&id.a0, mat![[0.5, 2.0], [0.5, 1.4]]), "{:?}", id.a0);
    assert!(
        close(&id.e, mat![[0.6, 0.0, 0.0], [0.0, 0.4, 1.6]]),
        "{:?}",
        id.e
    );
    assert!(
        close(&id.f, mat![[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]]),
        "{:?}",
        id.f
    );
    assert!(id.max_error < 1e-15, "{:e}", id.max_error);
    assert!(id.deltas.iter().flatten().all(|d| d.abs() <= 1.0));
}
