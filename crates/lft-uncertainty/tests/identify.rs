//! Black-box identification (Section 2.3.1), Example 2 of the thesis, grouping and
//! certainty options, and the reproduction guarantee.

use faer::{mat, Mat};
use lft_uncertainty::{identify, Grouping, IdentifyOptions, LftError, Matrix};

/// Equal up to the rounding of decimal data (a few units in the last place).
fn assert_close(a: &Mat<f64>, b: &Mat<f64>) {
    assert_eq!((a.nrows(), a.ncols()), (b.nrows(), b.ncols()));
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            let (x, y) = (a[(i, j)], b[(i, j)]);
            assert!(
                (x - y).abs() <= 4.0 * f64::EPSILON * y.abs().max(1.0),
                "({i},{j}): {x} vs {y}\n{a:?}"
            );
        }
    }
}

fn example2() -> Vec<(Mat<f64>, Mat<f64>)> {
    let b = Mat::zeros(2, 0);
    vec![
        (mat![[1.0, 2.0], [0.1, -0.2]], b.clone()),
        (mat![[-0.1, 2.0], [0.9, 3.0]], b.clone()),
        (mat![[1.1, 2.0], [0.5, 2.0]], b),
    ]
}

#[test]
fn example_2_is_reproduced_exactly() {
    let id = identify(&example2(), &IdentifyOptions::default()).unwrap();
    // A0 and the three slopes as printed in the thesis.
    let slopes: Vec<f64> = id.parameters.iter().map(|p| p.entries[0].slope).collect();
    assert_close(
        &Mat::from_fn(1, 3, |_, j| slopes[j]),
        &mat![[0.6, 0.4, 1.6]],
    );
    let moved: Vec<(usize, usize)> = id
        .parameters
        .iter()
        .map(|p| (p.entries[0].row, p.entries[0].col))
        .collect();
    assert_eq!(moved, vec![(0, 0), (1, 0), (1, 1)]);
    // E and F as printed: E = [0.6 0 0; 0 0.4 1.6], F = [1 0; 1 0; 0 1].
    assert_close(
        &id.model.e1().to_owned(),
        &mat![[0.6, 0.0, 0.0], [0.0, 0.4, 1.6]],
    );
    assert_eq!(
        id.model.f1().to_owned(),
        mat![[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]]
    );
    assert_eq!(id.model.delta1().blocks().len(), 3);
    assert_eq!((id.model.e2().nrows(), id.model.e2().ncols()), (2, 0));
    // Each A_i = A0 + E diag(δ_i) F with |δ| <= 1; δ by hand, e.g. model 1:
    // δ1 = (1 - 0.5)/0.6, δ2 = (0.1 - 0.5)/0.4 = -1, δ3 = (-0.2 - 1.4)/1.6 = -1.
    let d = &id.input_deltas;
    assert!((d[0].delta1[0] - 0.5 / 0.6).abs() < 1e-15);
    assert_close(&id.model.a0().to_owned(), &mat![[0.5, 2.0], [0.5, 1.4]]);
    assert_eq!(&d[0].delta1[1..], &[-1.0, -1.0]);
    assert_eq!(d[1].delta1[0], -1.0);
    assert_eq!(d[2].delta1[0], 1.0);
    assert!(id.verification.max_error_a < 1e-15, "{:?}", id.verification);
    assert!(id.verification.max_abs_delta <= 1.0);
    // The affine terms of (2.15).
    assert_close(&id.parameters[2].term(2, 2), &mat![[0.0, 0.0], [0.0, 1.6]]);
    // Bounds.
    assert_eq!(id.a_min.to_owned(), mat![[-0.1, 2.0], [0.1, -0.2]]);
    assert_eq!(id.a_max.to_owned(), mat![[1.1, 2.0], [0.9, 3.0]]);
}

#[test]
fn fit_deltas_gives_the_inputs_back() {
    let models = example2();
    let id = identify(&models, &IdentifyOptions::default()).unwrap();
    for (i, (a, b)) in models.iter().enumerate() {
        let fit = id.fit_deltas(a.as_ref(), b.as_ref()).unwrap();
        for (x, y) in fit.delta1.iter().zip(&id.input_deltas[i].delta1) {
            assert!((x - y).abs() < 1e-15);
        }
        assert!(fit.error_a < 1e-15);
        assert_eq!(id.box_excess(a.as_ref(), b.as_ref()).unwrap(), 0.0);
    }
    // A model outside the box: (2,2) = 3.5 is 0.5 above the largest input value.
    let outside = mat![[0.5, 2.0], [0.5, 3.5]];
    assert_eq!(
        id.box_excess(outside.as_ref(), Mat::zeros(2, 0).as_ref())
            .unwrap(),
        0.5
    );
    let fit = id
        .fit_deltas(outside.as_ref(), Mat::zeros(2, 0).as_ref())
        .unwrap();
    assert_eq!(fit.delta1[2], 1.0); // clamped
    assert!((fit.error_a - 0.5).abs() < 1e-15);
}

/// Four models whose column 1 moves with one parameter (entries in opposite senses),
/// whose (1,2) and (2,2) move independently, and whose B(2,1) moves with a third.
fn column_structured() -> Vec<(Mat<f64>, Mat<f64>)> {
    let p = [0.3, -1.0, 1.0, 0.25];
    let q = [1.0, -0.5, 0.2, -1.0];
    let r = [-1.0, 0.0, 1.0, 0.5];
    let w = [0.1, 0.9, -0.4, 0.6];
    (0..4)
        .map(|i| {
            let a = mat![
                [-1.0 + 0.5 * p[i], 2.0 + 0.1 * q[i]],
                [3.0 - 1.5 * p[i], -4.0 + 0.2 * r[i]]
            ];
            let b = mat![[1.0], [0.5 + 0.05 * w[i]]];
            (a, b)
        })
        .collect()
}

#[test]
fn column_grouping_finds_the_column_that_varies_together() {
    let models = column_structured();
    let per_entry = identify(&models, &IdentifyOptions::default()).unwrap();
    assert_eq!(per_entry.parameters.len(), 5);
    let column = identify(
        &models,
        &IdentifyOptions {
            grouping: Grouping::Column,
            ..Default::default()
        },
    )
    .unwrap();
    // Column 1 is one δ, (1,2) and (2,2) stay apart, B has one.
    assert_eq!(column.parameters.len(), 4);
    let first = &column.parameters[0];
    assert_eq!(first.matrix, Matrix::A);
    assert_eq!(first.block_size, 1);
    let entries: Vec<(usize, usize, f64)> = first
        .entries
        .iter()
        .map(|e| (e.row, e.col, e.slope))
        .collect();
    assert_eq!(entries, vec![(0, 0, 0.5), (1, 0, -1.5)]);
    // Its E column carries both slopes, its F row picks column 1.
    assert_eq!(column.model.e1().col(0).to_owned()[0], 0.5);
    assert_eq!(column.model.e1().col(0).to_owned()[1], -1.5);
    assert_eq!(column.model.f1().row(0).to_owned()[0], 1.0);
    assert_eq!(column.model.f1().row(0).to_owned()[1], 0.0);
    assert_eq!(column.parameters_of(Matrix::B).count(), 1);
    for id in [&per_entry, &column] {
        assert!(id.verification.max_error_a < 1e-14, "{:?}", id.verification);
        assert!(id.verification.max_error_b < 1e-15);
        assert!(id.verification.max_abs_delta <= 1.0);
    }
    // Rows do not vary together here: row grouping keeps five parameters.
    let row = identify(
        &models,
        &IdentifyOptions {
            grouping: Grouping::Row,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(row.parameters.len(), 5);
}

#[test]
fn any_grouping_makes_a_repeated_scalar_for_a_diagonal_pattern() {
    // (1,1) and (2,2) move together: a term δ diag(0.2, 0.4), which needs δ I_2.
    let t = [-1.0, 0.5, 1.0];
    let models: Vec<(Mat<f64>, Mat<f64>)> = t
        .iter()
        .map(|&d| {
            (
                mat![[1.0 + 0.2 * d, 0.0], [0.0, 2.0 + 0.4 * d]],
                Mat::zeros(2, 0),
            )
        })
        .collect();
    let id = identify(
        &models,
        &IdentifyOptions {
            grouping: Grouping::Any,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(id.parameters.len(), 1);
    assert_eq!(id.parameters[0].block_size, 2);
    assert_eq!(id.model.delta1().to_string(), "blockdiag(δI2)");
    assert_close(&id.model.e1().to_owned(), &mat![[0.2, 0.0], [0.0, 0.4]]);
    assert_eq!(id.model.f1().to_owned(), mat![[1.0, 0.0], [0.0, 1.0]]);
    assert!(id.verification.max_error_a < 1e-15);
    // Column grouping cannot join them (different columns).
    let column = identify(
        &models,
        &IdentifyOptions {
            grouping: Grouping::Column,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(column.parameters.len(), 2);
}

#[test]
fn certainty_tolerance_drops_entries_that_barely_move() {
    let models = vec![
        (mat![[1.0, 1e-9], [0.0, -1.0]], mat![[1.0], [0.0]]),
        (mat![[1.2, -1e-9], [0.0, -1.0]], mat![[1.0 + 1e-12], [0.0]]),
    ];
    let exact = identify(&models, &IdentifyOptions::default()).unwrap();
    assert_eq!(exact.parameters.len(), 3);
    let tolerant = identify(
        &models,
        &IdentifyOptions {
            certainty_absolute: 1e-8,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(tolerant.parameters.len(), 1);
    assert_eq!(tolerant.model.a0()[(0, 1)], 0.0);
    // Dropped entries are reproduced within their slope, and the report says so.
    assert!((tolerant.verification.max_error_a - 1e-9).abs() < 1e-20);
    assert!(tolerant.verification.max_error_b <= 0.5e-12 + 1e-16);
    // A relative tolerance: B(1,1) moves by 5e-13 relative to 1.
    let relative = identify(
        &models,
        &IdentifyOptions {
            certainty_relative: 1e-10,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(relative.parameters_of(Matrix::B).count(), 0);
    assert_eq!(relative.parameters_of(Matrix::A).count(), 2);
}

#[test]
fn bad_input_is_refused_with_the_numbers() {
    let mut models = example2();
    models[1].0 = Mat::zeros(3, 3);
    let err = identify(&models, &IdentifyOptions::default()).unwrap_err();
    assert_eq!(
        err.to_string(),
        "shape mismatch: A of model 2 is 3x3, A of model 1 is 2x2 (every model has a square A of one size)"
    );
    let mut models = example2();
    models[2].1 = Mat::zeros(2, 1);
    let err = identify(&models, &IdentifyOptions::default()).unwrap_err();
    assert_eq!(
        err.to_string(),
        "shape mismatch: B of model 3 is 2x1, B of model 1 is 2x0 (every model has a B of one shape, one row per state)"
    );
    let err = identify(&[], &IdentifyOptions::default()).unwrap_err();
    assert_eq!(err.to_string(), "models to identify from: none given");
    let err = identify(
        &example2(),
        &IdentifyOptions {
            group_tolerance: -1.0,
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(matches!(
        err,
        LftError::InvalidOption {
            name: "group_tolerance",
            ..
        }
    ));
    let mut models = example2();
    models[0].0[(1, 1)] = f64::INFINITY;
    let err = identify(&models, &IdentifyOptions::default()).unwrap_err();
    assert_eq!(
        err.to_string(),
        "matrix `A of model 1` has a non-finite entry inf at row 2, column 2"
    );
}

#[test]
fn identifying_appendix_b_at_its_two_extreme_corners_recovers_its_factors() {
    use ftc_core::LinearModel;
    use lft_uncertainty::NormBoundedModel;
    let model = LinearModel::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/models/b747_appendix_b.toml"
    ))
    .unwrap();
    let nb = NormBoundedModel::from_linear_model(&model).unwrap();
    let corners: Vec<(Mat<f64>, Mat<f64>)> = [1.0, -1.0]
        .iter()
        .map(|&s| nb.evaluate_scalars(&[s; 25], &[s; 9]).unwrap())
        .collect();
    let id = identify(&corners, &IdentifyOptions::default()).unwrap();
    // Every channel moves its own entry, so one δ per channel comes back.
    assert_eq!(id.parameters_of(Matrix::A).count(), 25);
    assert_eq!(id.parameters_of(Matrix::B).count(), 9);
    let scale = 232.49;
    for j in 0..10 {
        for i in 0..10 {
            assert!((id.model.a0()[(i, j)] - nb.a0()[(i, j)]).abs() <= 4e-16 * scale);
        }
    }
    // Each printed E1 column k (row i, F1 picking column j) is a parameter on (i, j) with
    // slope |E1(i, k)|.
    for k in 0..25 {
        let i = (0..10).find(|&i| nb.e1()[(i, k)] != 0.0).unwrap();
        let j = (0..10).find(|&j| nb.f1()[(k, j)] != 0.0).unwrap();
        let p = id
            .parameters_of(Matrix::A)
            .find(|p| p.entries[0].row == i && p.entries[0].col == j)
            .unwrap_or_else(|| panic!("channel {k} at ({i},{j}) not found"));
        let expected = nb.e1()[(i, k)].abs();
        assert!(
            (p.entries[0].slope - expected).abs() <= 1e-15 * scale,
            "channel {k}: {} vs {expected}",
            p.entries[0].slope
        );
    }
    assert!(id.verification.max_error_a <= 1e-15 * scale);
    // With two models every entry varies together: one δ per column of A.
    let grouped = identify(
        &corners,
        &IdentifyOptions {
            grouping: Grouping::Column,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(grouped.parameters_of(Matrix::A).count(), 8); // columns p..theta
    assert!(grouped.verification.max_error_a <= 1e-15 * scale);
}

#[test]
fn identical_models_give_a_certain_model() {
    let models = vec![(mat![[1.0, 2.0], [3.0, 4.0]], mat![[1.0], [0.0]]); 3];
    let id = identify(&models, &IdentifyOptions::default()).unwrap();
    assert!(id.parameters.is_empty());
    assert_eq!((id.model.e1().nrows(), id.model.e1().ncols()), (2, 0));
    assert_eq!(id.model.a0().to_owned(), models[0].0);
    assert_eq!(id.verification.max_error_a, 0.0);
    assert_eq!(id.model.uncertainty_data().e1, None);
    // One model is a valid input too.
    let one = identify(&models[..1], &IdentifyOptions::default()).unwrap();
    assert!(one.parameters.is_empty());
}

#[test]
fn the_report_numbers_the_deltas_as_example_2_and_names_the_matrices() {
    let options = IdentifyOptions::default();
    let id = identify(&example2(), &options).unwrap();
    let report = lft_uncertainty::report::IdentificationReport::new(&id, Grouping::PerEntry);
    // Example 2: three δ, all in A, on entries (0,0), (1,0), (1,1) with slopes 0.6, 0.4, 1.6.
    assert_eq!(report.models, 3);
    assert_eq!(report.grouping, "entry");
    let deltas: Vec<(usize, &str, usize, usize)> = report
        .parameters
        .iter()
        .map(|p| (p.delta, p.matrix, p.entries[0].row, p.entries[0].col))
        .collect();
    assert_eq!(deltas, [(1, "A", 0, 0), (2, "A", 1, 0), (3, "A", 1, 1)]);
    assert!((report.parameters[2].entries[0].slope - 1.6).abs() < 1e-12);
    assert_eq!(report.factors.a0, [[0.5, 2.0], [0.5, 1.4]]);
    let json = serde_json::to_value(&report).unwrap();
    assert_eq!(json["E1"].as_array().unwrap().len(), 2);
    assert!(json["verification"]["max_error_a"].as_f64().unwrap() < 1e-12);
    assert!(report.to_text().contains("3 parameters in A, 0 in B"));
}
