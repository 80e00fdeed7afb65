//! Solve the Boeing 747's CARE (thesis Appendix B nominal `A0`, `B0`, with `Q = I10`,
//! `R = I8`: the problem of `configs/problems/care_b747_nominal.toml`) and check the answer
//! independently of the solver: the residual recomputed here from `X`, the symmetry of `X`,
//! and the closed-loop poles against faer's eigenvalues of `A - B R⁻¹ B' X`.
//!
//! ```sh
//! cargo run -p riccati --example b747_care
//! ```

use faer::{c64, Mat};
use std::error::Error;

/// Appendix B's `A0` (states p, q, r, V_TAS, alpha, beta, phi, theta, psi, h; SI units, rad).
const A0: [[f64; 10]; 10] = [
    [
        -0.79962, 0.0, 0.31731, 0.0, 0.0, -3.2597, 0.0, 0.0, 0.0, 0.0,
    ],
    [
        0.0,
        -0.69185,
        0.0,
        -7.7746e-06,
        -1.2034,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        -0.024198, 0.0, -0.15071, 0.0, 0.0, 1.1682, -0.002, 0.0, 0.0, 0.0,
    ],
    [
        0.0, -0.081745, 0.0, -0.0054007, 5.7634, 0.0, 0.0, -9.785, 0.0, 0.0,
    ],
    [
        0.0,
        1.0021,
        0.0,
        -0.00038798,
        -0.50424,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        0.027569, 0.0, -0.99552, 0.0, 0.0, -0.099411, 0.042187, 0.0, 0.0, 0.0,
    ],
    [1.0, 0.0, 0.027603, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, -232.49, 0.0, 0.0, 232.49, 0.0, 0.0],
];

/// Appendix B's `B0` (inputs elevator, aileron, rudder, stabilizer, engines 1-4).
const B0: [[f64; 8]; 10] = [
    [0.0, 0.23, 0.06, 0.0, 5.3e-08, 3e-08, -3e-08, -5.3e-08],
    [
        2.3, -1.7e-13, -1.2e-13, 4.3, 2.1e-08, 5.6e-08, 5.6e-08, 2.1e-08,
    ],
    [0.0, 0.014, -0.22, 0.0, 3.1e-08, 1.8e-08, -1.8e-08, -3.1e-08],
    [0.0, 0.0, 5.5e-13, 0.0, 3.3e-08, 3.3e-08, 3.3e-08, 3.3e-08],
    [0.046, 0.0, 0.0, 0.09, -1e-08, -1e-08, -1e-08, -1e-08],
    [0.0, 0.0, 0.0036, 0.0, 5e-09, 5e-09, -5e-09, -5e-09],
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
];

/// What the example checked.
struct Checked {
    /// `‖A'X + XA - XBR⁻¹B'X + Q‖_F / (‖A'X‖_F + ‖XA‖_F + ‖XBR⁻¹B'X‖_F + ‖Q‖_F)`, here.
    residual: f64,
    /// The solver's own figure of the same quantity.
    reported_residual: f64,
    /// `max |X - X'| / max |X|`.
    asymmetry: f64,
    /// The largest distance from a reported pole to the nearest of faer's eigenvalues, over
    /// the largest pole magnitude.
    pole_mismatch: f64,
    /// The largest real part of the closed loop.
    max_real_part: f64,
}

fn rows<const C: usize>(m: &[[f64; C]]) -> Mat<f64> {
    Mat::from_fn(m.len(), C, |i, j| m[i][j])
}

fn solve_and_check() -> Result<Checked, Box<dyn Error>> {
    let (a, b) = (rows(&A0), rows(&B0));
    let q = Mat::<f64>::identity(10, 10);
    let r = Mat::<f64>::identity(8, 8);
    let s = riccati::solve_care(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref())?;
    let x = &s.x;

    // The residual with plain faer products (R = I, so G = BB').
    let g = &b * b.transpose();
    let (atx, xa, xgx) = (a.transpose() * x, x * &a, x * &g * x);
    let res = &atx + &xa - &xgx + &q;
    let residual = res.norm_l2() / (atx.norm_l2() + xa.norm_l2() + xgx.norm_l2() + q.norm_l2());
    let asymmetry = (x - x.transpose()).norm_max() / x.norm_max();

    // The closed loop A - GX and its eigenvalues by faer, unrelated to the solver's.
    let closed = &a - &g * x;
    let eig: Vec<c64> = closed
        .eigenvalues()
        .map_err(|e| format!("faer's eigenvalues failed: {e:?}"))?;
    let scale = eig.iter().map(|l| l.norm()).fold(1.0, f64::max);
    let pole_mismatch = s
        .closed_loop_poles
        .iter()
        .map(|p| {
            eig.iter()
                .map(|l| (p - l).norm())
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
        / scale;
    Ok(Checked {
        residual,
        reported_residual: s.report.relative_residual,
        asymmetry,
        pole_mismatch,
        max_real_part: s.report.max_closed_loop_real_part,
    })
}

fn main() -> Result<(), Box<dyn Error>> {
    let c = solve_and_check()?;
    println!(
        "B747 CARE (Appendix B A0, B0; Q = I10, R = I8) on the {} path",
        riccati::simd_path()
    );
    println!("  relative residual, recomputed here: {:.2e}", c.residual);
    println!(
        "  relative residual, reported:        {:.2e}",
        c.reported_residual
    );
    println!("  max |X - X'| / max |X|:             {:.2e}", c.asymmetry);
    println!(
        "  poles vs faer's eigenvalues:        {:.2e} (relative)",
        c.pole_mismatch
    );
    println!(
        "  largest closed-loop real part:      {:.4}",
        c.max_real_part
    );
    Ok(())
}

#[cfg(test)]
#[test]
fn the_b747_solution_checks_out() {
    main().unwrap();
    let c = solve_and_check().unwrap();
    // A residual of a few roundings both ways (4.3e-15 here, 4.1e-15 reported).
    assert!(c.residual < 1e-14, "{:e}", c.residual);
    assert!(c.reported_residual < 1e-14, "{:e}", c.reported_residual);
    assert!(c.asymmetry == 0.0, "X is symmetrized: {:e}", c.asymmetry);
    // The 747's closed loop has ill-conditioned poles near -4 (docs/performance.md): faer's
    // eigenvalues and the solver's agree to 2.3e-11 of the largest pole.
    assert!(c.pole_mismatch < 1e-10, "{:e}", c.pole_mismatch);
    assert!(c.max_real_part < 0.0);
}
