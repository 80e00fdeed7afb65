//! Theorem 1, the threshold logic and the switching loop on the Appendix B B747
//! (the "Done means" list of issue 6). Reference values: `tests/data/reference.json`,
//! written by `tests/data/make_reference.py` (scipy), and closed forms named in each test.

use crate::common;

use common::*;
use fdi_observer::*;
use serde_json::Value;

fn reference() -> Value {
    serde_json::from_str(include_str!("data/reference.json")).unwrap()
}

fn rows(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect()
}

#[test]
fn zoh_of_appendix_b_matches_scipy_expm() {
    let m = model();
    let s = ZohStepper::from_model(&m, 0.01).unwrap();
    let (ad, bd) = s.matrices();
    let r = reference();
    for (name, ours, theirs) in [
        ("Ad", ad, rows(&r["zoh"]["Ad"])),
        ("Bd", bd, rows(&r["zoh"]["Bd"])),
    ] {
        let scale = theirs.iter().flatten().fold(0.0f64, |a, b| a.max(b.abs()));
        for (i, row) in theirs.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                assert!(
                    (ours.at(i, j) - v).abs() <= 1e-13 * scale,
                    "{name}({i},{j}) = {} but scipy gives {v}",
                    ours.at(i, j)
                );
            }
        }
    }
}

#[test]
fn conditioning_of_b0_column_sets_matches_numpy_and_is_reported() {
    let m = model();
    let r = reference();
    let c = identity(10);
    let design = |channels: Vec<usize>| ResidualDesign {
        alpha: ALPHA,
        channels,
        inverse: InputInverse::default(),
    };
    let lat = ResidualGenerator::new(m.a.as_ref(), m.b.as_ref(), c.as_ref(), &design(vec![1, 2]))
        .unwrap();
    let want = r["conditioning"]["aileron_rudder"]["condition"]
        .as_f64()
        .unwrap();
    assert!((lat.report().selected_condition - want).abs() < 1e-12 * want);
    assert!(
        lat.report().b_condition.is_infinite(),
        "B0 as a whole is column-rank deficient"
    );
    let surfaces = ResidualGenerator::new(
        m.a.as_ref(),
        m.b.as_ref(),
        c.as_ref(),
        &design(vec![0, 1, 2, 3]),
    )
    .unwrap();
    let want = r["conditioning"]["surfaces"]["condition"].as_f64().unwrap();
    assert!((surfaces.report().selected_condition - want).abs() < 1e-8 * want);
    // 530 x alpha: the elevator/stabilizer residuals amplify noise 100 times more.
    assert!(surfaces.report().noise_gain > 100.0 * lat.report().noise_gain);
    // Engines: refused with the numbers.
    let e = ResidualGenerator::new(
        m.a.as_ref(),
        m.b.as_ref(),
        c.as_ref(),
        &design(vec![2, 4, 5]),
    )
    .unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("condition number") && text.contains("truncated"),
        "{text}"
    );
    // A truncated inverse accepts them and says what it kept.
    let t = ResidualGenerator::new(
        m.a.as_ref(),
        m.b.as_ref(),
        c.as_ref(),
        &ResidualDesign {
            alpha: ALPHA,
            channels: (0..8).collect(),
            inverse: InputInverse::Truncated {
                relative_tolerance: 1e-6,
            },
        },
    )
    .unwrap();
    assert_eq!(t.report().rank_used, 4);
}

#[test]
fn c_without_full_column_rank_is_refused_with_its_rank() {
    let m = model();
    // Measure 9 of 10 states.
    let c = faer::Mat::from_fn(9, 10, |i, j| if i == j { 1.0 } else { 0.0 });
    let design = ResidualDesign {
        alpha: ALPHA,
        channels: vec![1, 2],
        inverse: InputInverse::default(),
    };
    let e = ResidualGenerator::new(m.a.as_ref(), m.b.as_ref(), c.as_ref(), &design).unwrap_err();
    assert!(
        matches!(
            e,
            FdiError::CNotFullColumnRank {
                rows: 9,
                cols: 10,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("Assumption 3.1"));
    let e = ResidualGenerator::new(
        m.a.as_ref(),
        m.b.as_ref(),
        identity(10).as_ref(),
        &ResidualDesign {
            alpha: 0.0,
            ..design
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("alpha = 0"));
}

/// `α ∫₀ᵗ e^{-α(t-τ)} f(τ) dτ` for `f` constant over each step: the recursion
/// `r_{k+1} = e^{-αh} r_k + (1 - e^{-αh}) f_k` is that integral in closed form.
fn theorem1_closed_form(f: &[Vec<f64>], h: f64) -> Vec<Vec<f64>> {
    let a = (-ALPHA * h).exp();
    let mut r = vec![vec![0.0; f[0].len()]];
    for fk in &f[..f.len() - 1] {
        let prev = r.last().unwrap();
        r.push(
            prev.iter()
                .zip(fk)
                .map(|(r, f)| a * r + (1.0 - a) * f)
                .collect(),
        );
    }
    r
}

/// Open-loop flight with a commanded input, a fault at the plant input, the residual of
/// Theorem 1 against its closed form. Returns max |r - closed form| and max |r|.
fn residual_against_closed_form(
    a: &faer::Mat<f64>,
    b: &faer::Mat<f64>,
    channels: Vec<usize>,
    command: impl Fn(f64) -> Vec<f64>,
    faults: Vec<ftc_core::ScheduledFault>,
    h: f64,
    duration: f64,
) -> (f64, f64) {
    let n = a.nrows();
    let m = b.ncols();
    let c = identity(n);
    let mut gen = ResidualGenerator::new(
        a.as_ref(),
        b.as_ref(),
        c.as_ref(),
        &ResidualDesign {
            alpha: ALPHA,
            channels: channels.clone(),
            inverse: InputInverse::default(),
        },
    )
    .unwrap();
    let mut plant = ZohStepper::new(a.as_ref(), b.as_ref(), h).unwrap();
    let mut faults = FaultSequence::new(faults, m).unwrap();
    let mut x = vec![0.0; n];
    let mut r = vec![0.0; channels.len()];
    let mut got = vec![];
    let mut f = vec![];
    let steps = (duration / h).round() as usize;
    let mut u_prev = vec![0.0; m];
    for k in 0..=steps {
        let t = k as f64 * h;
        if k == 0 {
            gen.start(&x, &mut r);
        } else {
            gen.update(h, &u_prev, &x, &mut r);
        }
        got.push(r.clone());
        let u = command(t);
        let mut ua = u.clone();
        faults.apply(t, &mut ua);
        f.push(channels.iter().map(|&i| ua[i] - u[i]).collect::<Vec<_>>());
        plant.step(t, &mut x, &ua);
        u_prev = u;
    }
    let want = theorem1_closed_form(&f, h);
    let mut err = 0.0f64;
    let mut size = 0.0f64;
    for (g, w) in got.iter().zip(&want) {
        for (a, b) in g.iter().zip(w) {
            err = err.max((a - b).abs());
            size = size.max(b.abs());
        }
    }
    (err, size)
}

#[test]
fn residual_equals_the_filtered_fault_exactly_when_y_is_affine() {
    // Integrators (A = 0) under a constant command: y is affine over every step, so the
    // first-order hold is exact and r is Theorem 1's closed form to roundoff:
    // r(t) = -eps u (1 - e^{-alpha (t - t_F)}).
    let a = faer::Mat::<f64>::zeros(3, 3);
    let b = faer::Mat::from_fn(3, 2, |i, j| [[1.0, 0.5], [0.0, 2.0], [-1.0, 0.0]][i][j]);
    let (err, size) = residual_against_closed_form(
        &a,
        &b,
        vec![0, 1],
        |_| vec![0.3, -0.2],
        vec![loe(1, 0.5, 0.25), loe(0, 1.0, 0.6)],
        0.01,
        3.0,
    );
    assert!(size > 0.1);
    assert!(err < 1e-13, "max |r - closed form| = {err:e}");
}

#[test]
fn residual_matches_theorem_1_on_the_b747_to_second_order_in_the_step() {
    // A0, B0 of Appendix B, an aileron/rudder doublet-like command, rudder loss 30 % at
    // t = 2 s and an aileron drift from 4 s. The only approximation is the first-order hold
    // of y between samples: the error must shrink ~4x when h halves.
    let m = model();
    let cmd = |t: f64| {
        let mut u = vec![0.0; 8];
        u[1] = 0.05 * (0.7 * t).sin();
        u[2] = -0.04 * (1.3 * t).cos();
        u
    };
    let faults = || {
        vec![
            loe(RUDDER, 2.0, 0.3),
            ftc_core::ScheduledFault {
                input: AILERON,
                start_time: 4.0,
                kind: ftc_core::ActuatorFaultKind::Drift { rate: 0.002 },
            },
        ]
    };
    let (e1, size) = residual_against_closed_form(&m.a, &m.b, vec![1, 2], cmd, faults(), 0.01, 8.0);
    let (e2, _) = residual_against_closed_form(&m.a, &m.b, vec![1, 2], cmd, faults(), 0.005, 8.0);
    assert!(size > 0.01, "the residual is not trivially small: {size}");
    assert!(e1 < 2e-3 * size, "error {e1:e} vs residual size {size:e}");
    eprintln!("h = 0.01: {e1:e}, h = 0.005: {e2:e}, ratio {}", e1 / e2);
    let ratio = e1 / e2;
    assert!(
        (3.0..5.0).contains(&ratio),
        "second order: error ratio {ratio} for h/2"
    );
}

#[test]
fn an_abrupt_20_percent_surface_fault_is_detected_within_one_second_and_isolated() {
    let m = model();
    let b = bank(&m);
    for (input, other) in [(RUDDER, AILERON), (AILERON, RUDDER)] {
        for seed in [1, 2] {
            let run = run_with(
                &m,
                b.clone(),
                vec![loe(input, 35.0, 0.2)],
                60.0,
                true,
                seed,
                supervisor(),
                100,
            );
            let o = &run.outcome;
            assert_eq!(o.detections.len(), 1, "{:?}", o.detections);
            let d = o.detections[0];
            assert_eq!(d.input, input);
            assert_eq!(d.fault_time, Some(35.0));
            assert!(
                d.detect_time - 35.0 < 1.0,
                "detected {:.2} s after the fault",
                d.detect_time - 35.0
            );
            assert!((d.estimated_eps.unwrap() - 0.2).abs() < 0.03, "{d:?}");
            assert!(o.threshold_crossings.iter().all(|c| c.input != other));
            // Switched to the 20 % design for that actuator.
            assert_eq!(o.switches.len(), 1);
            let g = &b.gains()[o.switches[0].to];
            assert_eq!(g.level_for(input), Some(0.2), "{}", g.name);
        }
    }
    // The thesis's other abrupt fault (Section 3.1.2): u_F = u - eps u(t_F), a constant
    // offset of 0.2 u(t_F); detected and isolated the same way.
    let run = run_with(
        &m,
        b.clone(),
        vec![ftc_core::ScheduledFault {
            input: RUDDER,
            start_time: 25.1,
            kind: ftc_core::ActuatorFaultKind::Abrupt { eps: 0.2 },
        }],
        40.0,
        true,
        3,
        supervisor(),
        100,
    );
    let d = run.outcome.detections[0];
    assert_eq!(d.input, RUDDER);
    assert!(d.detect_time - 25.1 < 1.0, "{d:?}");
}

#[test]
fn multiple_faults_are_isolated_to_their_actuators_and_a_worsening_fault_is_tracked() {
    let m = model();
    let b = bank(&m);
    // Figure 3.5: rudder 60 % at 75 s, aileron 40 % at 150 s.
    let run = run_with(
        &m,
        b.clone(),
        vec![loe(RUDDER, 75.0, 0.6), loe(AILERON, 150.0, 0.4)],
        200.0,
        true,
        4,
        supervisor(),
        100,
    );
    let d = &run.outcome.detections;
    assert_eq!(d.len(), 2, "{d:?}");
    assert_eq!((d[0].input, d[0].fault_time), (RUDDER, Some(75.0)));
    assert_eq!((d[1].input, d[1].fault_time), (AILERON, Some(150.0)));
    assert!((d[0].estimated_eps.unwrap() - 0.6).abs() < 0.03);
    assert!((d[1].estimated_eps.unwrap() - 0.4).abs() < 0.03);
    // No aileron alarm while only the rudder is faulty.
    assert!(run
        .outcome
        .threshold_crossings
        .iter()
        .all(|c| c.input != AILERON || c.time >= 150.0));
    let last = run.outcome.switches.last().unwrap();
    assert_eq!(b.gains()[last.to].name, "aileron_40_rudder_60");
    // Figure 3.4: rudder 20 % at 35 s, then 80 % at 75 s.
    let run = run_with(
        &m,
        b.clone(),
        vec![loe(RUDDER, 35.0, 0.2), loe(RUDDER, 75.0, 0.8)],
        120.0,
        true,
        5,
        supervisor(),
        100,
    );
    let d = &run.outcome.detections;
    assert_eq!(d.len(), 2, "{d:?}");
    assert_eq!(d[0].fault_time, Some(35.0));
    assert_eq!(d[1].fault_time, Some(75.0));
    assert!(d[1].escalation);
    assert!((d[1].estimated_eps.unwrap() - 0.8).abs() < 0.05, "{d:?}");
    let names: Vec<&str> = run
        .outcome
        .switches
        .iter()
        .map(|s| b.gains()[s.to].name.as_str())
        .collect();
    assert_eq!(names, ["rudder_20", "rudder_80"]);
}

#[test]
fn no_false_alarm_in_600_s_of_fault_free_flight_with_the_documented_noise() {
    let m = model();
    let b = bank(&m);
    for seed in [11, 12] {
        let run = run_with(&m, b.clone(), vec![], 600.0, true, seed, supervisor(), 1);
        assert!(
            run.outcome.threshold_crossings.is_empty(),
            "{:?}",
            run.outcome.threshold_crossings
        );
        assert!(run.outcome.switches.is_empty());
        let peak = run
            .series
            .residual_filtered
            .iter()
            .flatten()
            .fold(0.0f64, |a, b| a.max(b.abs()));
        // Margin: the noise peak stays below 70 % of the lowest threshold.
        assert!(
            peak < 0.7 * THRESHOLDS[0],
            "peak filtered residual {peak:e}"
        );
        assert!(peak > 1e-4, "the noise is really there: {peak:e}");
    }
}

/// Largest |phi - reference| over `[from, to)`.
fn tracking_error(run: &Run, from: f64, to: f64) -> f64 {
    run.series
        .t
        .iter()
        .zip(run.series.x.iter().zip(&run.series.reference))
        .filter(|(t, _)| **t >= from && **t < to)
        .map(|(_, (x, r))| (x[PHI] - r).abs())
        .fold(0.0, f64::max)
}

/// Stable in the sense the figures show: bounded, and the roll-tracking error over the last
/// 20 s (one doublet cycle) no larger than over the same manoeuvre before any fault.
fn assert_no_growth(run: &Run, end: f64, case: &str) {
    assert_eq!(run.outcome.stop, StopReason::Completed, "{case}");
    assert!(
        run.outcome.max_abs_state[PHI] < 3.0 * 5f64.to_radians(),
        "{case}"
    );
    let before = tracking_error(run, 15.0, 35.0);
    let after = tracking_error(run, end - 20.0, end);
    assert!(
        after <= 1.2 * before,
        "{case}: tracking error {after:e} at the end vs {before:e} before the fault"
    );
}

#[test]
fn robust_controllers_keep_every_figure_4_2_and_4_3_case_stable() {
    let m = model();
    let b = bank(&m);
    let r = reference();
    let rudder80 = b.index_of("rudder_80").unwrap();
    let k80 = &b.gains()[rudder80].k;
    let kn = &b.gains()[b.nominal()].k;
    // Eigenvalues: scipy's values for the nominal and the 80 % Theorem 2 gain.
    let cases: Vec<f64> = r["closed_loop"]["rudder_eps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    for (k, &eps) in cases.iter().enumerate() {
        let ours = design::closed_loop_max_real_part(
            m.a.as_ref(),
            m.b.as_ref(),
            k80.as_ref(),
            &[(RUDDER, eps)],
        )
        .unwrap();
        let want = r["closed_loop"]["robust80_max_real"][k].as_f64().unwrap();
        assert!(
            ours < 0.0 && (ours - want).abs() < 1e-8,
            "eps {eps}: {ours} vs scipy {want}"
        );
        let ours = design::closed_loop_max_real_part(
            m.a.as_ref(),
            m.b.as_ref(),
            kn.as_ref(),
            &[(RUDDER, eps)],
        )
        .unwrap();
        let want = r["closed_loop"]["nominal_max_real"][k].as_f64().unwrap();
        assert!(
            (ours - want).abs() < 1e-8,
            "nominal, eps {eps}: {ours} vs scipy {want}"
        );
    }
    // Simulation, Figure 4.2: rudder failures of several intensities at 35 s, switched loop.
    for eps in [0.2, 0.4, 0.6, 0.8] {
        let run = run_with(
            &m,
            b.clone(),
            vec![loe(RUDDER, 35.0, eps)],
            120.0,
            true,
            21,
            supervisor(),
            10,
        );
        let active = &b.gains()[run.outcome.final_controller];
        assert!(
            active.level_for(RUDDER).unwrap() + 0.05 >= eps,
            "{eps}: ended with {}",
            active.name
        );
        let fault = [(RUDDER, eps)];
        let re = design::closed_loop_max_real_part(
            m.a.as_ref(),
            m.b.as_ref(),
            active.k.as_ref(),
            &fault,
        )
        .unwrap();
        assert!(re < 0.0, "{eps}: {re}");
        assert_no_growth(&run, 115.0, &format!("rudder {eps}"));
    }
    // Figure 4.3: rudder 60 % at 80 s, aileron 40 % at 150 s: the pair design ends in the
    // loop, stable for every loss in its box (riccati's sweep) and in the simulation.
    let run = run_with(
        &m,
        b.clone(),
        vec![loe(RUDDER, 80.0, 0.6), loe(AILERON, 150.0, 0.4)],
        200.0,
        true,
        22,
        supervisor(),
        10,
    );
    let active = &b.gains()[run.outcome.final_controller];
    assert_eq!(active.name, "aileron_40_rudder_60");
    assert!(active.verified_max_real_part.unwrap() < 0.0);
    for ea in [0.0, 0.2, 0.4] {
        for er in [0.0, 0.3, 0.6] {
            let re = design::closed_loop_max_real_part(
                m.a.as_ref(),
                m.b.as_ref(),
                active.k.as_ref(),
                &[(AILERON, ea), (RUDDER, er)],
            )
            .unwrap();
            assert!(re < 0.0);
        }
    }
    assert_no_growth(&run, 195.0, "figure 4.3");
}

#[test]
fn delays_and_an_improper_switch_show_in_the_switch_record() {
    let m = model();
    let b = bank(&m);
    let wrong = b.index_of("aileron_100").unwrap();
    let cfg = SupervisorConfig {
        detection_delay: 0.5,
        switching_delay: 5.0,
        min_dwell: 5.0,
        level_tolerance: 0.05,
        improper: vec![ImproperSwitch {
            switch_index: 0,
            controller: wrong,
        }],
        fixed_target: None,
        group_targets: Vec::new(),
    };
    let run = run_with(
        &m,
        b.clone(),
        vec![loe(RUDDER, 35.0, 0.6)],
        80.0,
        false,
        0,
        cfg,
        10,
    );
    let v = run.outcome.verdicts[0];
    let s = run.outcome.switches[0];
    assert!((s.decided_at - (v.time + 0.5)).abs() < DT);
    assert!((s.time - (s.decided_at + 5.0)).abs() < DT);
    assert_eq!(s.to, wrong);
    assert_eq!(b.gains()[s.intended].name, "rudder_60");
    // The misrouted gain (designed for a dead aileron) is not the rudder design; the record
    // keeps both, and this one happens to keep the loop bounded.
    assert_eq!(run.outcome.stop, StopReason::Completed);
}
