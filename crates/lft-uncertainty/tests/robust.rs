//! The robust-stability margin's upper bound (a destabilizing Δ) and the complex-block
//! H∞ norm against `tests/data/robust_reference.json`, written by
//! `benches/peers/make_robust_reference.py` (scipy: QZ on the Kronecker sum for the exact
//! one-parameter k*, a dense grid of ray directions for two and three parameters, a dense
//! frequency grid plus bounded minimization for the H∞ norm).

use crate::common;

use faer::{mat, Mat};
use lft_uncertainty::robust::{bialternate_sum, spectral_abscissa};
use lft_uncertainty::{
    hinf_norm, ray_crossing, upper_bound, FaultParameter, RobustError, RobustProblem, UpperBound,
    UpperBoundOptions,
};
use serde_json::Value;

fn reference() -> Value {
    common::reference("robust_reference.json")
}

fn mat_of(v: &Value) -> Mat<f64> {
    common::mat_of(v)
}

fn problem_of(case: &Value) -> RobustProblem {
    let blocks = case["blocks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b.as_u64().unwrap() as usize)
        .collect();
    RobustProblem::new(
        mat_of(&case["a"]),
        mat_of(&case["e"]),
        mat_of(&case["f"]),
        blocks,
    )
    .unwrap()
}

#[test]
fn bialternate_sum_has_the_pairwise_eigenvalue_sums() {
    let a = mat![
        [-1.0, 2.0, 0.5, 0.0],
        [0.3, -2.0, 1.0, 0.7],
        [0.0, -1.5, -0.5, 2.0],
        [1.0, 0.0, -0.4, -3.0]
    ];
    let lam: Vec<faer::c64> = a.eigenvalues().unwrap();
    let mut sums: Vec<(f64, f64)> = Vec::new();
    for i in 0..4 {
        for j in (i + 1)..4 {
            let s = lam[i] + lam[j];
            sums.push((s.re, s.im));
        }
    }
    let mut got: Vec<(f64, f64)> = bialternate_sum(a.as_ref())
        .eigenvalues()
        .unwrap()
        .iter()
        .map(|z| (z.re, z.im))
        .collect();
    let key = |x: &(f64, f64)| (x.0 * 1e6).round() as i64 * 1_000_000 + (x.1 * 1e3).round() as i64;
    sums.sort_by_key(key);
    got.sort_by_key(key);
    assert_eq!(got.len(), 6);
    for (s, g) in sums.iter().zip(&got) {
        assert!(
            (s.0 - g.0).abs() < 1e-10 && (s.1 - g.1).abs() < 1e-10,
            "{s:?} vs {g:?}"
        );
    }
}

#[test]
fn one_parameter_crossing_is_exact() {
    // A + t B = [[-1, t], [-t, -1]] + ... : eigenvalues -1 + t(b) ... a pair crossing.
    // A = [[-1, 1], [-1, -1]] (λ = -1 ± j), B = I: A + tI crosses at t = 1 with ω = 1.
    let a = mat![[-1.0, 1.0], [-1.0, -1.0]];
    let c = ray_crossing(a.as_ref(), Mat::<f64>::identity(2, 2).as_ref())
        .unwrap()
        .unwrap();
    assert!(
        (c.t - 1.0).abs() < 1e-12 && (c.omega - 1.0).abs() < 1e-12,
        "{c:?}"
    );
    // Along -I it never crosses.
    let none = ray_crossing(
        a.as_ref(),
        (Mat::<f64>::identity(2, 2) * faer::Scale(-1.0)).as_ref(),
    );
    assert_eq!(none.unwrap(), None);
}

#[test]
fn upper_bound_matches_the_independent_margin() {
    let r = reference();
    for case in r["cases"].as_array().unwrap() {
        let name = case["name"].as_str().unwrap();
        let kstar = case["kstar"].as_f64().unwrap();
        let p = problem_of(case);
        let UpperBound::Found(found) = upper_bound(&p, &UpperBoundOptions::default()).unwrap()
        else {
            panic!("{name}: no destabilizing Δ found");
        };
        let ratio = found.size / kstar;
        if case["exact"].as_bool().unwrap() {
            assert!(
                (ratio - 1.0).abs() < 1e-9,
                "{name}: {} vs exact {kstar}",
                found.size
            );
        } else {
            // The reference is a grid minimum (>= k*); the search must reach it within the
            // grid's resolution, and can only beat it by finding a Δ between grid points.
            assert!(
                ratio < 1.0 + 1e-9 && ratio > 0.99,
                "{name}: {} vs grid {kstar}",
                found.size
            );
        }
        assert!(found.verification.holds, "{name}: {:?}", found.verification);
        let max = found.delta.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        assert!((max - found.size).abs() <= 1e-12 * found.size);
        // A + EΔF (Δ expanded over the repeated blocks) has the eigenvalue on the axis.
        let d = p.expand(&found.delta);
        let dd = Mat::from_fn(d.len(), d.len(), |i, j| if i == j { d[i] } else { 0.0 });
        let m = p.a() + p.e() * &dd * p.f();
        let ev = m.eigenvalues().unwrap();
        let closest = ev.iter().map(|z| z.re.abs()).fold(f64::INFINITY, f64::min);
        assert!(
            closest < 1e-9 * m.norm_max().max(1.0),
            "{name}: {closest:e}"
        );
        let near = ev.iter().any(|z| {
            (z.im.abs() - found.critical_frequency).abs() < 1e-6 * (1.0 + found.critical_frequency)
        });
        assert!(near, "{name}: ω = {}", found.critical_frequency);
    }
}

#[test]
fn complex_block_norm_matches_the_frequency_grid() {
    let r = reference();
    for case in r["cases"].as_array().unwrap() {
        let name = case["name"].as_str().unwrap();
        let gamma = case["hinf"].as_f64().unwrap();
        let p = problem_of(case);
        let h = hinf_norm(p.a(), p.e(), p.f(), 1e-9).unwrap();
        assert!(h.certified, "{name}");
        assert!(
            h.lower <= gamma * (1.0 + 1e-8),
            "{name}: {} > {gamma}",
            h.lower
        );
        assert!(
            h.upper >= gamma * (1.0 - 1e-12),
            "{name}: {} < {gamma}",
            h.upper
        );
        assert!(
            (h.lower / gamma - 1.0).abs() < 1e-7,
            "{name}: {} vs {gamma}",
            h.lower
        );
        // 1/‖G‖∞ bounds the real margin from below.
        assert!(1.0 / h.upper <= case["kstar"].as_f64().unwrap());
    }
}

#[test]
fn errors_carry_the_numbers() {
    let unstable = RobustProblem::scalars(mat![[0.5]], mat![[1.0]], mat![[1.0]]).unwrap();
    let err = upper_bound(&unstable, &UpperBoundOptions::default()).unwrap_err();
    assert_eq!(err, RobustError::NotHurwitz { max_real_part: 0.5 });
    let err = RobustProblem::new(mat![[-1.0]], mat![[1.0, 1.0]], mat![[1.0], [1.0]], vec![1])
        .unwrap_err();
    assert_eq!(err, RobustError::Blocks { sum: 1, columns: 2 });
    let err = RobustProblem::scalars(mat![[-1.0]], mat![[f64::NAN]], mat![[1.0]]).unwrap_err();
    assert!(matches!(err, RobustError::NonFinite { what: "E", .. }));
}

#[test]
fn closed_loop_with_a_fault_box_is_the_model_at_every_corner() {
    let model = ftc_core::LinearModel::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/models/b747_appendix_b.toml"
    ))
    .unwrap();
    let n = model.n_states();
    let inputs = model.n_inputs();
    let gain = Mat::from_fn(inputs, n, |i, j| 0.01 * ((i + 2 * j) % 5) as f64 - 0.02);
    let rudder = model.input_index("rudder").unwrap();
    let fault = FaultParameter {
        input: rudder,
        eps_min: 0.0,
        eps_max: 0.8,
    };
    let p = RobustProblem::closed_loop(&model, gain.as_ref(), &[fault]).unwrap();
    let u = model.uncertainty.as_ref().unwrap();
    let (e1, f1, e2, f2) = (
        u.e1.as_ref().unwrap(),
        u.f1.as_ref().unwrap(),
        u.e2.as_ref().unwrap(),
        u.f2.as_ref().unwrap(),
    );
    // At δ1 = 0.3·1, δ2 = -0.7·1, ε = 0.8 (δ_ε = 1, η = δ2·1): the model's own closed loop.
    let labels = p.labels().to_vec();
    let delta: Vec<f64> = labels
        .iter()
        .map(|l| {
            if l.starts_with("delta1") {
                0.3
            } else if l.starts_with("delta2") || l.starts_with("eta") {
                -0.7
            } else {
                1.0
            }
        })
        .collect();
    let d1 = Mat::<f64>::identity(e1.ncols(), e1.ncols()) * faer::Scale(0.3);
    let d2 = Mat::<f64>::identity(e2.ncols(), e2.ncols()) * faer::Scale(-0.7);
    let mut l = Mat::<f64>::identity(inputs, inputs);
    l[(rudder, rudder)] = 1.0 - 0.8;
    let expected = &model.a + e1 * &d1 * f1 + (&model.b + e2 * &d2 * f2) * &l * &gain;
    let got = p.evaluate(&delta);
    let diff = (&got - &expected).norm_max();
    assert!(diff < 1e-12, "{diff:e}");
    assert!(spectral_abscissa(got.as_ref()).unwrap().is_finite());
}

/// The frequency-domain μ bound on the Appendix B closed loop of the Theorem 5 rudder gain
/// (38 real parameters) against `tests/data/mu_b747_reference.json`
/// (`make_mu_reference.py`: scipy BFGS over the diagonal scaling at six frequencies, and the
/// upper bound of the verified destabilizing Δ).
#[test]
fn mu_bound_on_the_b747_closed_loop_is_certified_and_within_the_bfgs_scaling() {
    use lft_uncertainty::mu::{mu_bound, MuOptions};
    let r = common::reference("mu_b747_reference.json");
    let p = RobustProblem::scalars(mat_of(&r["A"]), mat_of(&r["E"]), mat_of(&r["F"])).unwrap();
    let out = mu_bound(&p, &MuOptions::default()).unwrap();
    let upper = r["upper_bound"].as_f64().unwrap();
    let bfgs: Vec<f64> = serde_json::from_value(r["mu_d_bfgs"].clone()).unwrap();
    let bfgs_peak = bfgs.iter().copied().fold(0.0, f64::max);
    assert!(out.covered, "{out:?}");
    // Certified below the destabilizing Δ, and as tight as the BFGS scaling allows.
    assert!(out.lower <= upper, "{} > {upper}", out.lower);
    assert!(
        out.lower >= (1.0 / bfgs_peak) * (1.0 - 2e-3),
        "{out:?} vs {bfgs_peak}"
    );
    assert!(
        (out.peak - bfgs_peak).abs() <= 1e-3 * bfgs_peak,
        "{out:?} vs {bfgs_peak}"
    );
    assert_eq!(out.peak_frequency, 0.0);
    assert!(out.lower / upper > 0.999, "gap {}", upper / out.lower);
}

/// A bound that cannot cover the frequency axis within its budget says so and certifies
/// nothing: no log-spaced grid, only ω = 0 and the poles' frequencies, and no frequency may
/// be added.
#[test]
fn mu_bound_out_of_frequencies_certifies_nothing() {
    use lft_uncertainty::mu::{mu_bound, MuOptions};
    let r = common::reference("mu_b747_reference.json");
    let p = RobustProblem::scalars(mat_of(&r["A"]), mat_of(&r["E"]), mat_of(&r["F"])).unwrap();
    let options = MuOptions {
        grid_points: 0,
        max_frequencies: 1,
        ..MuOptions::default()
    };
    let out = mu_bound(&p, &options).unwrap();
    assert!(!out.covered, "{out:?}");
    assert_eq!(out.lower, 0.0);
    assert!(out.frequencies < 10, "{out:?}");
}

/// A search over crossings through 0 only finds points where the loop is not Hurwitz, so
/// never below the full search's first crossing (nor below k*); on the Appendix B closed loop,
/// whose worst Δ puts a real eigenvalue at 0, it finds the same Δ.
#[test]
fn real_crossings_only_never_beats_the_full_search_and_matches_it_at_a_real_crossing() {
    let options = UpperBoundOptions::default();
    let real_only = UpperBoundOptions {
        real_crossings_only: true,
        ..UpperBoundOptions::default()
    };
    let size = |p: &RobustProblem, o: &UpperBoundOptions| match upper_bound(p, o).unwrap() {
        UpperBound::Found(d) => Some(d),
        UpperBound::NoneFound { .. } => None,
    };
    let r = reference();
    for case in r["cases"].as_array().unwrap() {
        let p = problem_of(case);
        let kstar = case["kstar"].as_f64().unwrap();
        if let Some(d) = size(&p, &real_only) {
            assert!(
                d.size >= kstar * (1.0 - 1e-9),
                "{}: {} < {kstar}",
                case["name"],
                d.size
            );
        }
    }
    let b747 = common::reference("mu_b747_reference.json");
    let p =
        RobustProblem::scalars(mat_of(&b747["A"]), mat_of(&b747["E"]), mat_of(&b747["F"])).unwrap();
    let (full, real) = (size(&p, &options).unwrap(), size(&p, &real_only).unwrap());
    assert!(real.verification.holds && real.critical_frequency == 0.0);
    assert!(
        (real.size - full.size).abs() <= 1e-9 * full.size,
        "{} vs {}",
        real.size,
        full.size
    );
}
