//! Norm-bounded models (2.6)-(2.8) and the Appendix B model read through them.

use faer::{mat, Mat};
use ftc_core::LinearModel;
use lft_uncertainty::{Block, DeltaStructure, LftError, NormBoundedModel};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn appendix_b() -> NormBoundedModel {
    let model = LinearModel::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/models/b747_appendix_b.toml"
    ))
    .unwrap();
    NormBoundedModel::from_linear_model(&model).unwrap()
}

fn max_abs_diff(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    let mut w = 0.0_f64;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            w = w.max((a[(i, j)] - b[(i, j)]).abs());
        }
    }
    w
}

#[test]
fn appendix_b_has_the_printed_shapes_and_one_scalar_per_column_of_e() {
    let m = appendix_b();
    assert_eq!((m.e1().nrows(), m.e1().ncols()), (10, 25));
    assert_eq!((m.f1().nrows(), m.f1().ncols()), (25, 10));
    assert_eq!((m.e2().nrows(), m.e2().ncols()), (10, 9));
    assert_eq!((m.f2().nrows(), m.f2().ncols()), (9, 8));
    assert_eq!(m.delta1(), &DeltaStructure::scalars(25));
    assert_eq!(m.delta2(), &DeltaStructure::scalars(9));
    assert_eq!(m.n_scalar_parameters(), 34);
    // One δ per column: δ_k alone moves A0 by the rank-one E1[:,k] F1[k,:], i.e. one entry,
    // and that entry is structurally nonzero in A0.
    for k in 0..25 {
        let mut d = vec![0.0; 25];
        d[k] = 1.0;
        let (a, b) = m.evaluate_scalars(&d, &[0.0; 9]).unwrap();
        assert_eq!(max_abs_diff(&b, &m.b0().to_owned()), 0.0);
        let moved: Vec<(usize, usize)> = (0..10)
            .flat_map(|i| (0..10).map(move |j| (i, j)))
            .filter(|&(i, j)| a[(i, j)] != m.a0()[(i, j)])
            .collect();
        // Channel 24 has a slope of 7.1e-15 on Vdot/theta (-9.785): still one entry moves.
        assert_eq!(moved.len(), 1, "channel {k} moves {moved:?}");
        let (i, j) = moved[0];
        assert_ne!(m.a0()[(i, j)], 0.0, "channel {k} moves a zero of A0");
    }
    for k in 0..9 {
        let mut d = vec![0.0; 9];
        d[k] = -1.0;
        let (_, b) = m.evaluate_scalars(&[0.0; 25], &d).unwrap();
        let moved = (0..10)
            .flat_map(|i| (0..8).map(move |j| (i, j)))
            .filter(|&(i, j)| b[(i, j)] != m.b0()[(i, j)])
            .count();
        assert_eq!(moved, 1, "B channel {k}");
    }
}

#[test]
fn appendix_b_evaluates_the_altitude_row_by_hand() {
    // hdot = -232.49 alpha + 232.49 theta; E1 column 18 (alpha) and 25 (theta) carry 12.359.
    let m = appendix_b();
    let mut d1 = vec![0.0; 25];
    d1[17] = 0.5;
    d1[24] = -1.0;
    let (a, _) = m.evaluate_scalars(&d1, &[0.0; 9]).unwrap();
    assert_eq!(a[(9, 4)], -232.49 + 0.5 * 12.359);
    assert_eq!(a[(9, 7)], 232.49 - 12.359);
}

#[test]
fn delta_zero_gives_the_nominal_model() {
    let m = appendix_b();
    let (a, b) = m
        .evaluate(Mat::zeros(25, 25).as_ref(), Mat::zeros(9, 9).as_ref())
        .unwrap();
    assert_eq!(a, m.a0().to_owned());
    assert_eq!(b, m.b0().to_owned());
}

#[test]
fn evaluation_refuses_delta_outside_the_set() {
    let m = appendix_b();
    let mut d1 = Mat::<f64>::zeros(25, 25);
    d1[(3, 3)] = 1.5;
    let err = m
        .evaluate(d1.as_ref(), Mat::zeros(9, 9).as_ref())
        .unwrap_err();
    assert_eq!(err.to_string(), "block 3 of Δ (δ) has norm 1.5 > 1");
    d1[(3, 3)] = 0.0;
    d1[(0, 1)] = 0.2;
    let err = m
        .evaluate(d1.as_ref(), Mat::zeros(9, 9).as_ref())
        .unwrap_err();
    assert!(
        matches!(err, LftError::NotInStructure { row: 1, col: 2, .. }),
        "{err}"
    );
    let err = m
        .evaluate(Mat::zeros(24, 25).as_ref(), Mat::zeros(9, 9).as_ref())
        .unwrap_err();
    assert_eq!(
        err.to_string(),
        "matrix `Δ1` is 24x25 but must be 25x25: the structure blockdiag(δ, δ, δ, δ, δ, δ, δ, δ, δ, δ, δ, δ, δ, δ, δ, δ, δ, δ, δ, δ, δ, δ, δ, δ, δ) is 25x25"
    );
}

#[test]
fn shape_errors_name_both_shapes() {
    let err = NormBoundedModel::new(
        Mat::zeros(2, 2),
        Mat::zeros(3, 1),
        Mat::zeros(2, 0),
        Mat::zeros(0, 2),
        DeltaStructure::scalars(0),
        Mat::zeros(2, 0),
        Mat::zeros(0, 1),
        DeltaStructure::scalars(0),
    )
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        "shape mismatch: A0 is 2x2, B0 is 3x1 (B0 needs one row per state)"
    );
    let err = NormBoundedModel::new(
        Mat::zeros(2, 2),
        Mat::zeros(2, 1),
        Mat::zeros(2, 3),
        Mat::zeros(2, 2),
        DeltaStructure::scalars(2),
        Mat::zeros(2, 0),
        Mat::zeros(0, 1),
        DeltaStructure::scalars(0),
    )
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        "matrix `E1` is 2x3 but must be 2x2: A0 is 2x2 and Δ1 = blockdiag(δ, δ) is 2x2"
    );
}

#[test]
fn scalar_samples_are_uniform_on_the_interval_and_reproducible() {
    let m = appendix_b();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let n = 4000;
    let (mut sum, mut sum2) = (0.0, 0.0);
    for _ in 0..n {
        let s = m.sample(&mut rng).unwrap();
        for k in 0..25 {
            let d = s.delta1[(k, k)];
            assert!(d.abs() <= 1.0);
            sum += d;
            sum2 += d * d;
        }
        let (a, b) = m.evaluate(s.delta1.as_ref(), s.delta2.as_ref()).unwrap();
        assert_eq!(a, s.a);
        assert_eq!(b, s.b);
    }
    let count = (25 * n) as f64;
    let mean = sum / count;
    let var = sum2 / count - mean * mean;
    // Uniform on [-1, 1]: mean 0, variance 1/3; standard errors 0.0037 and 0.0019.
    assert!(mean.abs() < 0.015, "mean {mean}");
    assert!((var - 1.0 / 3.0).abs() < 0.008, "variance {var}");
    let first = m.sample(&mut ChaCha8Rng::seed_from_u64(3)).unwrap();
    let again = m.sample(&mut ChaCha8Rng::seed_from_u64(3)).unwrap();
    assert_eq!(first, again);
}

/// Independent sampler for the check below: rejection from the cube `[-1, 1]^4`.
fn cube_rejection_2x2(rng: &mut ChaCha8Rng) -> Mat<f64> {
    use rand::Rng;
    loop {
        let d = Mat::from_fn(2, 2, |_, _| rng.random_range(-1.0..=1.0));
        if d.singular_values().unwrap()[0] <= 1.0 {
            return d;
        }
    }
}

#[test]
fn full_blocks_are_uniform_on_the_spectral_norm_ball() {
    // For the uniform distribution on the unit ball of any norm in R^(k x k),
    // P(‖Δ‖ <= r) = r^(k²) (volume scales like r^(k²)).
    for (k, r) in [(2usize, 0.8f64), (3, 0.9), (4, 0.95)] {
        let s = DeltaStructure::new(vec![Block::Full { size: k }]).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(11 + k as u64);
        let n = 4000;
        let mut inside = 0;
        for _ in 0..n {
            let d = s.sample(&mut rng).unwrap();
            let norm = d.singular_values().unwrap()[0];
            assert!(norm <= 1.0 + 1e-12);
            if norm <= r {
                inside += 1;
            }
        }
        let p = r.powi((k * k) as i32);
        let frac = inside as f64 / n as f64;
        let se = (p * (1.0 - p) / n as f64).sqrt();
        assert!((frac - p).abs() < 4.0 * se, "k={k}: {frac} vs {p}");
    }
    // Second moments against an independent sampler (rejection from the cube).
    let s = DeltaStructure::new(vec![Block::Full { size: 2 }]).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let n = 20000;
    let (mut ours, mut cube) = ([0.0; 2], [0.0; 2]);
    for _ in 0..n {
        let d = s.sample(&mut rng).unwrap();
        let c = cube_rejection_2x2(&mut rng);
        ours[0] += d[(0, 0)].powi(2);
        ours[1] += d[(0, 0)] * d[(1, 1)] - d[(0, 1)] * d[(1, 0)]; // det
        cube[0] += c[(0, 0)].powi(2);
        cube[1] += c[(0, 0)] * c[(1, 1)] - c[(0, 1)] * c[(1, 0)];
    }
    for i in 0..2 {
        let (a, b) = (ours[i] / n as f64, cube[i] / n as f64);
        assert!((a - b).abs() < 0.01, "moment {i}: {a} vs {b}");
    }
}

#[test]
fn big_full_blocks_are_refused_for_sampling() {
    let s = DeltaStructure::new(vec![Block::Scalar { size: 2 }, Block::Full { size: 6 }]).unwrap();
    let err = s.sample(&mut ChaCha8Rng::seed_from_u64(1)).unwrap_err();
    assert!(matches!(
        err,
        LftError::FullBlockTooLargeToSample { size: 6, max: 5 }
    ));
}

#[test]
fn repeated_scalars_and_full_blocks_have_their_shape() {
    let s = DeltaStructure::new(vec![
        Block::Scalar { size: 2 },
        Block::Full { size: 2 },
        Block::Scalar { size: 1 },
    ])
    .unwrap();
    assert_eq!(s.size(), 5);
    assert_eq!(s.offsets(), vec![0, 2, 4]);
    assert_eq!(s.to_string(), "blockdiag(δI2, Δ2x2, δ)");
    let d = s.sample(&mut ChaCha8Rng::seed_from_u64(2)).unwrap();
    s.check(d.as_ref(), 1e-12).unwrap();
    assert_eq!(d[(0, 0)], d[(1, 1)]);
    assert_eq!(d[(0, 1)], 0.0);
    assert_eq!(d[(4, 2)], 0.0);
    let mut bad = d.clone();
    bad[(1, 1)] = -bad[(0, 0)] + 0.5;
    assert!(matches!(
        s.check(bad.as_ref(), 1e-12),
        Err(LftError::NotInStructure { row: 2, col: 2, .. })
    ));
}

#[test]
fn scalings_commute_with_every_delta_of_the_structure() {
    let s = DeltaStructure::new(vec![Block::Scalar { size: 2 }, Block::Full { size: 2 }]).unwrap();
    let scaling = s
        .scaling(&[mat![[2.0, 0.5], [0.5, 1.0]], mat![[3.0]]])
        .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for _ in 0..20 {
        let d = s.sample(&mut rng).unwrap();
        let gap = max_abs_diff(&(&d * &scaling), &(&scaling * &d));
        assert!(gap < 1e-14, "ΔS - SΔ = {gap}");
    }
    let err = s
        .scaling(&[mat![[1.0, 2.0], [2.0, 1.0]], mat![[3.0]]])
        .unwrap_err();
    assert!(err.to_string().contains("positive definite"), "{err}");
    let blocks = s.scaling_blocks();
    assert_eq!(blocks[1].offset, 2);
    assert_eq!(
        blocks[1].kind,
        lft_uncertainty::ScalingKind::ScalarTimesIdentity
    );
}

#[test]
fn vertices_number_two_to_the_k_and_are_refused_above_the_limit() {
    let m = appendix_b();
    let err = m.scalar_vertices(1 << 20).unwrap_err();
    assert_eq!(
        err.to_string(),
        "34 scalar parameters give 2^34 vertices, above the limit of 1048576 vertices"
    );
    let small = NormBoundedModel::new(
        mat![[1.0, 0.0], [0.0, 2.0]],
        mat![[1.0], [0.0]],
        mat![[1.0, 0.0], [0.0, 1.0]],
        mat![[1.0, 0.0], [0.0, 1.0]],
        DeltaStructure::scalars(2),
        mat![[0.5], [0.0]],
        mat![[1.0]],
        DeltaStructure::scalars(1),
    )
    .unwrap();
    let vertices = small.scalar_vertices(8).unwrap();
    assert_eq!(vertices.len(), 8);
    assert_eq!(vertices[5].delta1, vec![1.0, -1.0]);
    assert_eq!(vertices[5].delta2, vec![1.0]);
    assert!(small.scalar_vertices(7).is_err());
    // Multilinear coordinates reproduce the model at δ.
    let polytope = small.to_polytope(8).unwrap();
    let theta = small.convex_coordinates(&[0.3, -0.7], &[0.1], 8).unwrap();
    assert!((theta.iter().sum::<f64>() - 1.0).abs() < 1e-15);
    let (a, b) = polytope.evaluate(&theta).unwrap();
    let (a_ref, b_ref) = small.evaluate_scalars(&[0.3, -0.7], &[0.1]).unwrap();
    assert!(max_abs_diff(&a, &a_ref) < 1e-15);
    assert!(max_abs_diff(&b, &b_ref) < 1e-15);
    assert_eq!(a_ref, mat![[1.3, 0.0], [0.0, 1.3]]);
    assert_eq!(b_ref, mat![[1.05], [0.0]]);
}

#[test]
fn full_blocks_have_no_vertex_list() {
    let m = NormBoundedModel::new(
        Mat::zeros(2, 2),
        Mat::zeros(2, 1),
        Mat::identity(2, 2),
        Mat::identity(2, 2),
        DeltaStructure::new(vec![Block::Full { size: 2 }]).unwrap(),
        Mat::zeros(2, 0),
        Mat::zeros(0, 1),
        DeltaStructure::scalars(0),
    )
    .unwrap();
    let err = m.scalar_vertices(100).unwrap_err();
    assert_eq!(
        err.to_string(),
        "vertices need scalar blocks only, but block 0 of Δ1 is a full 2x2 block"
    );
}

#[test]
fn convex_coordinates_refuse_parameters_outside_the_box() {
    let m = NormBoundedModel::new(
        mat![[0.0]],
        mat![[1.0]],
        mat![[1.0]],
        mat![[1.0]],
        DeltaStructure::scalars(1),
        mat![[1.0]],
        mat![[1.0]],
        DeltaStructure::scalars(1),
    )
    .unwrap();
    let err = m.convex_coordinates(&[0.5], &[-1.25], 4).unwrap_err();
    assert_eq!(
        err.to_string(),
        "parameter δ of Δ2[0] = -1.25 is outside [-1, 1]"
    );
    let full = DeltaStructure::new(vec![Block::Full { size: 2 }]).unwrap();
    let err = full.scalar_delta(&[0.5]).unwrap_err();
    assert_eq!(
        err.to_string(),
        "one δ value per block needs scalar blocks only, but block 0 of blockdiag(Δ2x2) is a full 2x2 block"
    );
    // The factors round-trip through the shared ftc-core type.
    let data = m.uncertainty_data();
    assert_eq!(data.e2, Some(mat![[1.0]]));
}

/// The acceptance rates quoted in the docs of `MAX_SAMPLED_FULL_BLOCK`: the mean of
/// `Π_{i<j} |σ_i² - σ_j²|` for σ uniform on the unit cube (1/3 exactly for k = 2).
#[test]
fn rejection_acceptance_rates_are_as_documented() {
    use rand::Rng;
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    for (k, lo, hi) in [
        (2usize, 0.325, 0.342),
        (3, 0.028, 0.039),
        (4, 6e-4, 1.4e-3),
        (5, 4e-6, 1.2e-5),
    ] {
        let n = 400_000;
        let mut sum = 0.0;
        for _ in 0..n {
            let s: Vec<f64> = (0..k).map(|_| rng.random::<f64>()).collect();
            let mut p = 1.0;
            for i in 0..k {
                for j in i + 1..k {
                    p *= (s[i] * s[i] - s[j] * s[j]).abs();
                }
            }
            sum += p;
        }
        let rate = sum / n as f64;
        assert!((lo..hi).contains(&rate), "k = {k}: {rate}");
    }
}

#[test]
fn delta1_vertices_are_the_a_matrices_at_the_corners_of_the_delta1_box() {
    // A0 + E1 diag(δ1, δ2) F1 with E1 = I, F1 = diag(2, 3): A at the corners by hand.
    let m = NormBoundedModel::new(
        mat![[1.0, 0.5], [0.0, -1.0]],
        mat![[1.0], [0.0]],
        Mat::identity(2, 2),
        mat![[2.0, 0.0], [0.0, 3.0]],
        DeltaStructure::scalars(2),
        mat![[1.0], [1.0]],
        mat![[0.1]],
        DeltaStructure::scalars(1),
    )
    .unwrap();
    let v = m.delta1_vertices(64).unwrap();
    assert_eq!(v.len(), 4, "Δ2 is not part of the A polytope");
    // Vertex bit i set means δ_i = +1.
    let corner = |d1: f64, d2: f64| mat![[1.0 + 2.0 * d1, 0.5], [0.0, -1.0 + 3.0 * d2]];
    for (i, (d1, d2)) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)]
        .iter()
        .enumerate()
    {
        assert_eq!(v[i], corner(*d1, *d2), "vertex {i}");
    }
    assert!(matches!(
        m.delta1_vertices(3),
        Err(LftError::TooManyVertices {
            parameters: 2,
            limit: 3
        })
    ));
}

#[test]
fn to_linear_model_keeps_the_factors_and_names_the_signals() {
    let m = appendix_b();
    let named = m.to_linear_model(&[], &[]).unwrap();
    assert_eq!(named.states[0].name, "x1");
    assert_eq!(named.inputs[7].name, "u8");
    assert_eq!(named.a, m.a0().to_owned());
    // Read back as a model file reads it: the same model, one scalar per column of E.
    let back = NormBoundedModel::from_linear_model(&named).unwrap();
    assert_eq!(back.e1(), m.e1());
    assert_eq!(back.f2(), m.f2());
    assert_eq!(back.n_scalar_parameters(), m.n_scalar_parameters());
    // Without factors the model carries no uncertainty.
    let certain = NormBoundedModel::new(
        mat![[-1.0]],
        mat![[1.0]],
        Mat::zeros(1, 0),
        Mat::zeros(0, 1),
        DeltaStructure::scalars(0),
        Mat::zeros(1, 0),
        Mat::zeros(0, 1),
        DeltaStructure::scalars(0),
    )
    .unwrap();
    assert!(certain
        .to_linear_model(&[], &[])
        .unwrap()
        .uncertainty
        .is_none());
}
