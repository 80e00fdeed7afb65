//! The WLS allocator against Clarabel on the same QP, built from the raw data in `common`
//! (bounds as inequalities, stuck effectors as equalities, lost and weakened ones as scaled
//! columns), on random problems with 8 effectors and 3 or 4 virtual controls.
//!
//! Comparing `u` to 1e-8 needs a reference more accurate than an interior-point answer: at
//! `gamma = 1e6` the curvature along `B`'s null space is `1e-6` of the largest, so Clarabel's
//! `u` is good to about 1e-6 there. The reference is therefore Clarabel's active set with
//! the stationarity equations of the free effectors solved exactly (`common::polished`),
//! accepted only when it satisfies the KKT conditions to 1e-11: for this strictly convex
//! problem that point is the unique optimum, whichever solver found the active set.

// The checks index several per-effector arrays by one effector index.
#![allow(clippy::needless_range_loop)]

use crate::common;

use common::{clarabel_qp, max_diff, polished, random, rng, Raw};
use control_allocation::{EffectorState, Limit, Status, WlsAllocator};

fn wls(
    raw: &Raw,
    problem: control_allocation::Problem,
    u_prev: Option<&[f64]>,
) -> (Vec<f64>, WlsAllocator) {
    let mut a = WlsAllocator::new(problem);
    let mut u = vec![0.0; raw.m];
    let out = a.allocate(&raw.v, u_prev, &mut u).unwrap();
    assert_eq!(out.status, Status::Optimal);
    (u, a)
}

fn reference(raw: &Raw) -> Vec<f64> {
    let c = clarabel_qp(raw);
    let p = polished(raw, &c).expect("Clarabel's active set gives the KKT point");
    assert!(max_diff(&c, &p) < 1e-4, "Clarabel {c:?} vs polished {p:?}");
    p
}

#[test]
fn random_problems_match_the_clarabel_qp_to_1e_8() {
    let mut r = rng(29);
    let (mut saturated, mut unsaturated) = (0, 0);
    for case in 0..48 {
        let k = 3 + case % 2;
        let reach = [0.3, 1.0, 2.0, 4.0][case % 4];
        let gamma = [1.0, 1e3, 1e6][case % 3];
        let raw = random(&mut r, k, 8, gamma, reach);
        let (u, a) = wls(&raw, raw.problem(), None);
        let p = reference(&raw);
        let d = max_diff(&u, &p);
        assert!(d < 1e-8, "case {case} (gamma {gamma}): |u - u_ref| = {d:e}");
        assert!(raw.kkt_violation(&u) < 1e-11, "case {case}");
        if a.saturations().is_empty() {
            unsaturated += 1;
        } else {
            saturated += 1;
        }
    }
    // Both kinds of problem were met: some with bounds active at the optimum, some without.
    assert!(
        saturated >= 12 && unsaturated >= 12,
        "{saturated} saturated, {unsaturated} not"
    );
}

#[test]
fn rate_limits_narrow_the_bounds_and_are_reported_as_such() {
    let mut r = rng(7);
    let mut rate_bound = 0;
    for case in 0..16 {
        use rand::Rng;
        let mut raw = random(&mut r, 3 + case % 2, 8, 1e6, 2.0);
        let (u_min, u_max) = (raw.lo.clone(), raw.hi.clone());
        let u_prev: Vec<f64> = (0..8).map(|j| r.random_range(u_min[j]..u_max[j])).collect();
        let rate_min = vec![-2.0; 8];
        let rate_max: Vec<f64> = (0..8).map(|_| r.random_range(0.5..3.0)).collect();
        let dt = 0.1;
        // The sample's bounds, computed here: max(u_min, u_prev + rate_min dt), ...
        for j in 0..8 {
            raw.lo[j] = u_min[j].max(u_prev[j] + rate_min[j] * dt);
            raw.hi[j] = u_max[j].min(u_prev[j] + rate_max[j] * dt);
        }
        let problem = control_allocation::Problem::new(raw.b_mat().as_ref(), &u_min, &u_max)
            .unwrap()
            .with_weights(&raw.w_u, &raw.w_v)
            .unwrap()
            .with_gamma(raw.gamma)
            .unwrap()
            .with_preferred(&raw.u_d)
            .unwrap()
            .with_rate_limits(&rate_min, &rate_max, dt)
            .unwrap();
        let (u, a) = wls(&raw, problem, Some(&u_prev));
        let p = reference(&raw);
        assert!(max_diff(&u, &p) < 1e-8, "case {case}");
        for s in a.saturations() {
            let j = s.effector;
            let position = if s.value == raw.lo[j] {
                u_min[j]
            } else {
                u_max[j]
            };
            assert_eq!(
                s.limit == Limit::Rate,
                s.value != position,
                "case {case}: {s:?}"
            );
            rate_bound += usize::from(s.limit == Limit::Rate);
            assert_eq!(u[j], s.value);
        }
    }
    assert!(rate_bound >= 5, "{rate_bound} rate-limited saturations");
}

#[test]
fn a_stuck_effector_is_held_and_the_others_compensate_for_it() {
    let mut r = rng(11);
    for case in 0..12 {
        let mut raw = random(&mut r, 3 + case % 2, 8, [1.0, 1e6][case % 2], 1.0);
        let j = case % 8;
        let position = 0.8 * raw.hi[j];
        raw.fixed[j] = Some(position);
        let mut problem = raw.problem();
        problem
            .set_state(j, EffectorState::Stuck { position })
            .unwrap();
        let (u, _) = wls(&raw, problem, None);
        assert_eq!(u[j], position);
        let p = reference(&raw);
        assert!(max_diff(&u, &p) < 1e-8, "case {case}");
    }
}

#[test]
fn lost_and_weakened_effectors_are_scaled_columns() {
    let mut r = rng(13);
    for case in 0..12 {
        let mut raw = random(&mut r, 3 + case % 2, 8, 1e6, 1.5);
        let (lost, weak, loss) = (case % 8, (case + 3) % 8, 0.6);
        let mut problem = raw.problem();
        problem.set_state(lost, EffectorState::Lost).unwrap();
        problem
            .set_state(weak, EffectorState::Weakened { loss })
            .unwrap();
        for row in raw.b.iter_mut() {
            row[lost] = 0.0;
            row[weak] *= 1.0 - loss;
        }
        let (u, _) = wls(&raw, problem, None);
        // A zero column leaves only the W_u term: the lost effector rests at u_d.
        assert_eq!(u[lost], raw.u_d[lost]);
        let p = reference(&raw);
        assert!(max_diff(&u, &p) < 1e-8, "case {case}");
    }
}

#[test]
fn an_unattainable_demand_gives_the_bounded_least_squares_answer() {
    let mut r = rng(17);
    for case in 0..12 {
        let raw = random(&mut r, 3 + case % 2, 8, 1e6, 6.0);
        let (u, a) = wls(&raw, raw.problem(), None);
        assert!(!a.saturations().is_empty());
        // Bounded least squares min ‖W_v (B u - v)‖ alone, solved by Clarabel: the WLS
        // answer's error is that minimum up to the W_u term, weighted by 1/gamma:
        // γ E_wls² <= ‖W_u (u_ls - u_d)‖² + γ E_ls² (u_wls minimizes the sum).
        let e_ls = common::clarabel_least_squares_error(&raw);
        let e_wls = a
            .unattained()
            .iter()
            .zip(&raw.w_v)
            .map(|(e, w)| (w * e).powi(2))
            .sum::<f64>()
            .sqrt();
        let c: f64 = (0..8)
            .map(|j| {
                let far = (raw.lo[j] - raw.u_d[j])
                    .abs()
                    .max((raw.hi[j] - raw.u_d[j]).abs());
                (raw.w_u[j] * far).powi(2)
            })
            .sum();
        assert!(e_ls > 0.1, "case {case}: v is attainable (error {e_ls})");
        assert!(
            e_wls >= e_ls * (1.0 - 1e-7),
            "case {case}: {e_wls} < {e_ls}"
        );
        assert!(
            e_wls * e_wls <= e_ls * e_ls + c / raw.gamma + 1e-9,
            "case {case}: {e_wls} vs {e_ls}"
        );
        let p = reference(&raw);
        assert!(max_diff(&u, &p) < 1e-8, "case {case}");
    }
}
