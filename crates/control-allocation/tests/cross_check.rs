//! Warm start, direct allocation and the redistributed pseudo-inverse, each checked against
//! an independent computation: a cold start, Clarabel's LP, the closed-form weighted
//! pseudo-inverse, and the inequalities that optimality implies.

// The checks index several per-effector arrays by one effector index.
#![allow(clippy::needless_range_loop)]

use crate::common;

use common::{clarabel_direct_scale, max_diff, random, rng};
use control_allocation::{
    direct_allocation, redistributed_pseudo_inverse, Reach, Status, WlsAllocator,
};

#[test]
fn a_warm_start_gives_the_same_answer_in_no_more_iterations() {
    let mut r = rng(3);
    let raw = random(&mut r, 3, 8, 1e6, 1.0);
    let rate_min = vec![-1.0; 8];
    let rate_max = vec![1.0; 8];
    let dt = 0.01;
    let problem = raw
        .problem()
        .with_rate_limits(&rate_min, &rate_max, dt)
        .unwrap();
    let mut warm = WlsAllocator::new(problem.clone());
    let mut u_prev = vec![0.0; 8];
    let (mut u, mut u_cold) = (vec![0.0; 8], vec![0.0; 8]);
    let (mut total_warm, mut total_cold, mut saturated) = (0, 0, 0);
    // 2 s of a 100 Hz loop: the demand turns once around a circle at twice its size.
    for n in 0..200 {
        let phase = std::f64::consts::TAU * n as f64 / 200.0;
        let v: Vec<f64> = raw
            .v
            .iter()
            .enumerate()
            .map(|(i, x)| 2.0 * x * (phase + i as f64).cos())
            .collect();
        let w = warm.allocate(&v, Some(&u_prev), &mut u).unwrap();
        let mut cold = WlsAllocator::new(problem.clone());
        let c = cold.allocate(&v, Some(&u_prev), &mut u_cold).unwrap();
        assert_eq!((w.status, c.status), (Status::Optimal, Status::Optimal));
        assert!(max_diff(&u, &u_cold) < 1e-10, "sample {n}");
        assert!(w.iterations <= c.iterations, "sample {n}: {w:?} vs {c:?}");
        total_warm += w.iterations;
        total_cold += c.iterations;
        saturated += usize::from(!warm.saturations().is_empty());
        u_prev.copy_from_slice(&u);
    }
    assert!(saturated > 20, "only {saturated} samples saturate");
    assert!(total_warm < total_cold, "{total_warm} vs {total_cold}");
}

#[test]
fn direct_allocation_finds_clarabels_scale_and_bounds_the_wls_error() {
    let mut r = rng(5);
    let (mut attainable, mut scaled) = (0, 0);
    for case in 0..24 {
        let raw = random(&mut r, 3 + case % 2, 8, 1e6, [0.5, 3.0][case % 2]);
        let problem = raw.problem();
        let d = direct_allocation(&problem, &raw.v, None).unwrap();
        let rho = d.scale.unwrap();
        let reference = clarabel_direct_scale(&raw);
        assert!(
            (rho - reference).abs() < 1e-7 * (1.0 + reference),
            "case {case}: {rho} vs {reference}"
        );
        let u_da = d.u.clone().unwrap();
        for j in 0..8 {
            assert!(raw.lo[j] <= u_da[j] && u_da[j] <= raw.hi[j]);
        }
        // B u_da = min(ρ, 1) v.
        let target: Vec<f64> = raw.v.iter().map(|x| x * rho.min(1.0)).collect();
        let bu: Vec<f64> = raw
            .error(&u_da)
            .iter()
            .zip(&raw.v)
            .map(|(e, v)| e + v)
            .collect();
        assert!(max_diff(&bu, &target) < 1e-9, "case {case}");
        match d.reach {
            Reach::Attainable => attainable += 1,
            Reach::Scaled => scaled += 1,
            other => panic!("case {case}: {other:?}"),
        }
        assert_eq!(d.reach == Reach::Attainable, rho >= 1.0);
        // WLS is optimal, u_da is feasible: J(u_wls) <= J(u_da).
        let mut a = WlsAllocator::new(problem);
        let mut u = vec![0.0; 8];
        a.allocate(&raw.v, None, &mut u).unwrap();
        assert!(
            raw.objective(&u) <= raw.objective(&u_da) * (1.0 + 1e-12),
            "case {case}"
        );
        if d.reach == Reach::Attainable {
            // v attainable: the WLS error is of the order of the W_u term over gamma.
            let e: f64 = a.unattained().iter().map(|x| x * x).sum::<f64>().sqrt();
            assert!(e < 1e-4, "case {case}: {e}");
        }
    }
    assert!(
        attainable >= 8 && scaled >= 8,
        "{attainable} attainable, {scaled} scaled"
    );
}

#[test]
fn the_pseudo_inverse_is_the_closed_form_when_nothing_saturates_and_never_beats_wls() {
    let mut r = rng(19);
    let mut closed_form = 0;
    for case in 0..24 {
        let raw = random(&mut r, 3 + case % 2, 8, 1e6, [0.1, 2.0][case % 2]);
        let problem = raw.problem();
        let p = redistributed_pseudo_inverse(&problem, &raw.v, None).unwrap();
        for j in 0..8 {
            assert!(raw.lo[j] <= p.u[j] && p.u[j] <= raw.hi[j]);
        }
        let mut a = WlsAllocator::new(problem);
        let mut u = vec![0.0; 8];
        a.allocate(&raw.v, None, &mut u).unwrap();
        assert!(
            raw.objective(&u) <= raw.objective(&p.u) * (1.0 + 1e-12),
            "case {case}"
        );
        if p.saturated.is_empty() {
            // u = u_d + W⁻² B' (B W⁻² B')⁻¹ (v - B u_d), W = W_u, by the normal equations.
            use faer::linalg::solvers::Solve;
            let b = raw.b_mat();
            let winv2 =
                faer::Mat::from_fn(8, 8, |i, j| if i == j { raw.w_u[i].powi(-2) } else { 0.0 });
            let ud = faer::Mat::from_fn(8, 1, |i, _| raw.u_d[i]);
            let v = faer::Mat::from_fn(raw.k, 1, |i, _| raw.v[i]);
            let g = &b * &winv2 * b.transpose();
            let y = g.full_piv_lu().solve(&(&v - &b * &ud));
            let x = &ud + &winv2 * b.transpose() * &y;
            let x: Vec<f64> = (0..8).map(|i| x[(i, 0)]).collect();
            assert!(max_diff(&p.u, &x) < 1e-12, "case {case}");
            closed_form += 1;
        }
    }
    assert!(closed_form >= 8, "{closed_form}");
}
