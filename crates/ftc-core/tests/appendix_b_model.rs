//! Checks every claim of the header of `configs/models/b747_appendix_b.toml` (what was
//! printed in the thesis's Appendix B and what was rebuilt).

use faer::Mat;
use ftc_core::LinearModel;

fn model() -> LinearModel {
    LinearModel::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/models/b747_appendix_b.toml"
    ))
    .expect("the Appendix B model loads")
}

fn nonzeros_in_col(m: &Mat<f64>, j: usize) -> Vec<usize> {
    (0..m.nrows()).filter(|&i| m[(i, j)] != 0.0).collect()
}

fn nonzeros_in_row(m: &Mat<f64>, i: usize) -> Vec<usize> {
    (0..m.ncols()).filter(|&j| m[(i, j)] != 0.0).collect()
}

/// For each uncertainty channel k: (state row perturbed by E, column picked by F).
fn channels(e: &Mat<f64>, f: &Mat<f64>) -> Vec<(usize, usize)> {
    (0..e.ncols())
        .map(|k| {
            let rows = nonzeros_in_col(e, k);
            let cols = nonzeros_in_row(f, k);
            assert_eq!(rows.len(), 1, "channel {k}: E column has {rows:?}");
            assert_eq!(cols.len(), 1, "channel {k}: F row has {cols:?}");
            assert_eq!(f[(k, cols[0])], 1.0);
            (rows[0], cols[0])
        })
        .collect()
}

#[test]
fn names_and_shapes() {
    let m = model();
    assert_eq!(
        m.state_names(),
        ["p", "q", "r", "V_TAS", "alpha", "beta", "phi", "theta", "psi", "h"]
    );
    assert_eq!(
        m.input_names(),
        [
            "elevator",
            "aileron",
            "rudder",
            "stabilizer",
            "engine1",
            "engine2",
            "engine3",
            "engine4"
        ]
    );
    let u = m.uncertainty.as_ref().expect("uncertainty present");
    let shape = |x: &Option<Mat<f64>>| x.as_ref().map(|x| (x.nrows(), x.ncols())).unwrap();
    assert_eq!(shape(&u.e1), (10, 25));
    assert_eq!(shape(&u.f1), (25, 10));
    assert_eq!(shape(&u.e2), (10, 9));
    assert_eq!(shape(&u.f2), (9, 8));
}

#[test]
fn a0_structure_matches_the_state_names() {
    let a = model().a;
    // hdot = 232.49 (theta - alpha), g on theta in Vdot, phidot = p + 0.0276 r, thetadot = q, psidot = r.
    assert_eq!(a[(9, 7)], 232.49);
    assert_eq!(a[(9, 4)], -232.49);
    assert_eq!(a[(3, 7)], -9.785);
    assert_eq!((a[(6, 0)], a[(6, 2)]), (1.0, 0.027603));
    assert_eq!(a[(7, 1)], 1.0);
    assert_eq!(a[(8, 2)], 1.0);
    // psi and h do not feed back: two zero columns, hence two zero eigenvalues.
    assert!((0..10).all(|i| a[(i, 8)] == 0.0 && a[(i, 9)] == 0.0));
}

#[test]
fn open_loop_modes_are_those_of_data_notes() {
    let eig = model().a.eigenvalues().unwrap();
    let expected = [
        (-0.085, 1.145),   // dutch roll
        (-0.599, 1.094),   // short period
        (-0.871, 0.0),     // roll
        (-0.0021, 0.0539), // phugoid
        (-0.0091, 0.0),    // spiral
        (0.0, 0.0),        // psi, h
    ];
    for (re, im) in expected as [(f64, f64); 6] {
        let tol = 5e-4_f64.max(0.006 * re.abs());
        assert!(
            eig.iter()
                .any(|z| (z.re - re).abs() < tol && (z.im.abs() - im).abs() < 1e-3),
            "mode {re} ± {im}i not found in {eig:?}"
        );
    }
}

#[test]
fn f1_is_rebuilt_so_every_perturbed_entry_is_a_nonzero_of_a0() {
    let m = model();
    let u = m.uncertainty.unwrap();
    let (e1, f1) = (u.e1.unwrap(), u.f1.unwrap());
    let ch = channels(&e1, &f1);
    // F1's rows pick p x3, q x3, r x5, V x3, alpha x4, beta x3, phi x2, theta x2.
    let picks: Vec<usize> = ch.iter().map(|&(_, j)| j).collect();
    let expected: Vec<usize> = [
        (0, 3),
        (1, 3),
        (2, 5),
        (3, 3),
        (4, 4),
        (5, 3),
        (6, 2),
        (7, 2),
    ]
    .iter()
    .flat_map(|&(state, count)| std::iter::repeat_n(state, count))
    .collect();
    assert_eq!(picks, expected);
    for (k, &(i, j)) in ch.iter().enumerate() {
        assert!(m.a[(i, j)] != 0.0, "channel {k} perturbs A0({i},{j}) = 0");
    }
    // psidot = r is among them, and the altitude entries carry the large 12.359.
    assert!(ch.contains(&(8, 2)));
    assert_eq!(e1[(9, 17)], 12.359);
    assert_eq!(e1[(9, 24)], 12.359);
    // No two channels perturb the same entry.
    for (k, c) in ch.iter().enumerate() {
        assert!(!ch[..k].contains(c), "channel {k} repeats {c:?}");
    }
}

#[test]
fn f2_is_rebuilt_so_every_perturbed_entry_is_a_nonzero_of_b0() {
    let m = model();
    let u = m.uncertainty.unwrap();
    let ch = channels(&u.e2.unwrap(), &u.f2.unwrap());
    let picks: Vec<usize> = ch.iter().map(|&(_, j)| j).collect();
    assert_eq!(picks, [0, 0, 1, 1, 2, 2, 2, 3, 3]); // elevator x2, aileron x2, rudder x3, stabilizer x2
    for (k, &(i, j)) in ch.iter().enumerate() {
        assert!(m.b[(i, j)] != 0.0, "channel {k} perturbs B0({i},{j}) = 0");
    }
}
