//! Proves that Clarabel's SDP cone works with the system OpenBLAS: a 2x2 SDP whose optimum
//! is known in closed form.

// Linking this crate brings in the system OpenBLAS (see build.rs).
extern crate lmi_synthesis;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// minimize t subject to [[t, 1], [1, t]] >= 0  ->  t* = 1 (eigenvalues t ± 1).
#[test]
fn two_by_two_sdp_reaches_its_known_optimum() {
    // Clarabel's PSD triangle cone takes the upper triangle column by column,
    // off-diagonals scaled by sqrt(2): s = (X11, sqrt2 X12, X22), with s = b - A t.
    let p = CscMatrix::<f64>::zeros((1, 1));
    let q = vec![1.0];
    let a = CscMatrix::new(3, 1, vec![0, 2], vec![0, 2], vec![-1.0, -1.0]);
    let b = vec![0.0, std::f64::consts::SQRT_2, 0.0];
    let cones = [SupportedConeT::PSDTriangleConeT(2)];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).unwrap();
    solver.solve();
    assert_eq!(solver.solution.status, SolverStatus::Solved);
    assert!(
        (solver.solution.x[0] - 1.0).abs() < 1e-7,
        "t* = {}",
        solver.solution.x[0]
    );
}
