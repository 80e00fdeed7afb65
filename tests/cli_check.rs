//! End-to-end tests of `ftc check`: every thesis scenario passes, and the errors a person
//! acts on (syntax with line and column, key paths, ranges, names) have exactly this text.
//! `ftc run` gives the same line, before it computes or writes anything.

use crate::common;
use common::{ftc, json, root, stderr_line, write_file};
use std::path::Path;

const FIG3_4: &str = include_str!("../configs/thesis/fig3_4.toml");
const FIG5_5: &str = include_str!("../configs/thesis/fig5_5.toml");
const FIG5_7: &str = include_str!("../configs/thesis/fig5_7.toml");

/// `text` with `from` replaced once (which must be there).
fn edit(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "`{from}` is not in the scenario");
    text.replacen(from, to, 1)
}

/// The 1-based line of the first occurrence of `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    text[..text.find(needle).expect("needle")]
        .matches('\n')
        .count()
        + 1
}

/// `ftc check` on `text` (written to `name`): the file and its one stderr line.
fn check_error(name: &str, text: &str) -> (std::path::PathBuf, String) {
    let file = write_file("ftc-check", name, text);
    let out = ftc(&["check", file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "exit code 1 for {name}");
    assert!(out.stdout.is_empty(), "nothing on stdout");
    (file.clone(), stderr_line(&out))
}

fn expect(file: &Path, message: &str) -> String {
    format!("error: {}: {message}\n", file.display())
}

#[test]
fn every_thesis_scenario_checks_ok_with_its_name_and_studies() {
    for (file, kind) in [
        ("example2", "identification"),
        ("example3", "identification, designs"),
        ("example4", "designs"),
        ("fig4_4", "designs"),
        ("appendix_b_identification", "identification"),
        ("fig3_4", "simulation, analyses"),
        ("fig3_5", "simulation, analyses"),
        ("fig4_2", "simulation"),
        ("fig4_3", "simulation"),
        ("fig5_5", "campaign"),
        ("fig5_6", "campaign"),
        ("fig5_7", "campaign, analyses"),
        ("fig5_8", "campaign"),
    ] {
        let path = format!("configs/thesis/{file}.toml");
        let out = ftc(&["check", &path]);
        assert!(
            out.status.success(),
            "{path}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8_lossy(&out.stdout);
        let first = text.lines().next().unwrap_or_default();
        assert_eq!(first, format!("ok: {file} ({kind})"));
        // A campaign's second line is its work; Figures 5.7 and 5.8 are 121 cells x 50
        // flights of 120 s at 100 Hz, each flown on to at most 4 x 120 s, and at most one
        // recoverability trim per flight.
        if ["fig5_7", "fig5_8"].contains(&file) {
            assert_eq!(
                text.lines().nth(1),
                Some("work: 121 cells, 6050 flights (6050 Monte Carlo, 0 search, 0 rare-event at most, 0 calibration) x 48001 steps (12001 nominal, flown on until the verdict settles) = 2.904e8 steps at most; 6050 recoverability trims at most (one per distinct fault set)")
            );
        } else if kind.starts_with("campaign") {
            assert!(
                text.lines().nth(1).is_some_and(|l| l.starts_with("work: ")),
                "{text}"
            );
        } else {
            assert_eq!(text.lines().count(), 1, "{text}");
        }
    }
    let v = json(&ftc(&["check", "configs/thesis/fig5_7.toml", "--json"]));
    assert_eq!(v["scenario"], "fig5_7");
    assert_eq!(v["studies"], serde_json::json!(["campaign", "analyses"]));
    // Every file of configs/thesis is in the list above.
    let listed = std::fs::read_dir(common::root().join("configs/thesis"))
        .unwrap()
        .count();
    assert_eq!(listed, 13);
}

#[test]
fn an_out_of_range_fault_intensity_names_the_key_path_and_the_range() {
    let (file, err) = check_error("eps.toml", &edit(FIG3_4, "eps = 0.8", "eps = 1.4"));
    assert_eq!(err, expect(&file, "faults[1].eps = 1.4: must be in [0, 1]"));
}

#[test]
fn a_negative_time_step_is_refused() {
    let (file, err) = check_error("dt.toml", &edit(FIG3_4, "dt = 0.01", "dt = -0.01"));
    assert_eq!(
        err,
        expect(&file, "simulation.dt = -0.01: must be finite and > 0 s")
    );
}

#[test]
fn a_fault_after_the_end_of_the_simulation_is_refused() {
    let text = edit(FIG3_4, "start_time = 75.0", "start_time = 175.0");
    let (file, err) = check_error("late.toml", &text);
    assert_eq!(
        err,
        expect(
            &file,
            "faults[1].start_time = 175: must be in [0, 120], the simulated time (simulation.duration = 120 s)"
        )
    );
}

#[test]
fn an_actuator_not_in_the_model_lists_the_models_inputs() {
    let text = edit(FIG3_4, "actuator = \"rudder\"", "actuator = \"rudr\"");
    let (file, err) = check_error("rudr.toml", &text);
    assert_eq!(
        err,
        expect(
            &file,
            "faults[0].actuator: `rudr` is not an input of model `b747_appendix_b`; its inputs are elevator, aileron, rudder, stabilizer, engine1, engine2, engine3, engine4"
        )
    );
}

#[test]
fn a_toml_syntax_error_names_file_line_and_column() {
    let text = edit(FIG3_4, "[simulation]", "[simulation");
    let line = line_of(&text, "[simulation");
    let (file, err) = check_error("syntax.toml", &text);
    assert_eq!(
        err,
        format!(
            "error: {}:{line}:12: TOML syntax error: unclosed table, expected `]`\n",
            file.display()
        )
    );
}

#[test]
fn unknown_missing_and_mistyped_keys_name_their_path_line_and_column() {
    let text = edit(FIG3_4, "dt = 0.01", "dt = 0.01\nddt = 1");
    let line = line_of(&text, "ddt = 1");
    let (file, err) = check_error("unknown.toml", &text);
    assert_eq!(
        err,
        expect(
            &file,
            &format!("simulation.ddt: unknown field `ddt`, expected one of `dt`, `duration`, `x0`, `seed`, `record_every`, `divergence_limit`, `input_limits`, `input_limits_deg`, `tracking`, `plant` (line {line}, column 1)")
        )
    );

    let text = edit(FIG3_4, "dt = 0.01\n", "");
    let line = line_of(&text, "[simulation]");
    let (file, err) = check_error("missing.toml", &text);
    assert_eq!(
        err,
        expect(
            &file,
            &format!("simulation: missing field `dt` (line {line}, column 1)")
        )
    );

    let text = edit(FIG3_4, "duration = 120.0", "duration = \"long\"");
    let line = line_of(&text, "duration = \"long\"");
    let (file, err) = check_error("type.toml", &text);
    assert_eq!(
        err,
        expect(
            &file,
            &format!(
                "simulation.duration: invalid type: string \"long\", expected f64 (line {line}, column 12)"
            )
        )
    );
}

#[test]
fn plot_panels_are_checked_before_anything_is_flown() {
    let text = edit(
        FIG3_4,
        "channels = [\"rudder\", \"aileron\"]\ntitle = \"residuals",
        "channels = [\"rudder\", \"elevator\"]\ntitle = \"residuals",
    );
    let (file, err) = check_error("plot.toml", &text);
    assert_eq!(
        err,
        expect(
            &file,
            "plots[0] (`fig3_4`).panels[0]: channels: `elevator` has no residual (fdi.channels are the monitored actuators)"
        )
    );
}

#[test]
fn campaign_scenarios_are_checked_by_the_same_path() {
    let text = edit(
        FIG5_7,
        "0.9, 1.0]\n\n[[campaign.axes]]",
        "0.9, 1.4]\n\n[[campaign.axes]]",
    );
    let (file, err) = check_error("levels.toml", &text);
    assert_eq!(
        err,
        expect(
            &file,
            "campaign.axes[0].values[10] = 1.4: a loss of effectiveness must be in [0, 1]"
        )
    );

    let text = edit(FIG5_7, "fault_time = 0.0", "fault_time = 190.0");
    let (file, err) = check_error("campaign_late.toml", &text);
    assert_eq!(
        err,
        expect(
            &file,
            "campaign.flight.fault_time = 190: the fault must start within the flight"
        )
    );

    let text = edit(
        FIG5_5,
        "controller = \"elevator_90\"",
        "controller = \"elevator_95\"",
    );
    let (file, err) = check_error("flight.toml", &text);
    assert_eq!(
        err,
        expect(
            &file,
            "flights[1].controller: `elevator_95` is not in the bank (nominal, elevator_10, elevator_20, elevator_30, elevator_40, elevator_50, elevator_60, elevator_70, elevator_80, elevator_90, elevator_100)"
        )
    );

    let text = edit(FIG5_7, "actuator = \"elevator\"", "actuator = \"elevatr\"");
    let (file, err) = check_error("campaign_actuator.toml", &text);
    assert_eq!(
        err,
        expect(
            &file,
            "campaign.actuator: `elevatr` is not an input of the Appendix B model (elevator, aileron, rudder, stabilizer, engine1..4)"
        )
    );
}

// A search of the recoverable flights only needs flights that say whether they were: the
// nonlinear plant's.
#[test]
fn a_recoverable_only_search_on_the_linear_plant_is_refused_with_its_key() {
    let text = edit(
        include_str!("../configs/campaigns/appendix_b_uncertain_rudder.toml"),
        "[campaign]\n",
        "[campaign]\nsearch = { budget = 10, recoverable_only = true }\n",
    );
    let (file, err) = check_error("recoverable_only.toml", &text);
    assert_eq!(
        err,
        expect(
            &file,
            "campaign.search.recoverable_only = true needs plant = \"nonlinear_b747\" (plant = \"linear_uncertain\": its flights say nothing of recoverability)"
        )
    );
}

#[test]
fn run_refuses_the_same_file_with_the_same_line_before_writing_anything() {
    let text = edit(FIG3_4, "eps = 0.8", "eps = 1.4");
    let (file, check_err) = check_error("run_eps.toml", &text);
    let out_dir = std::env::temp_dir().join(format!("ftc-check-run-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out_dir);
    let out = ftc(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(stderr_line(&out), check_err);
    assert!(!out_dir.exists(), "nothing written for an invalid scenario");
}

#[test]
fn a_missing_file_is_one_line_naming_it() {
    let out = ftc(&["check", "configs/thesis/no_such_figure.toml"]);
    assert_eq!(out.status.code(), Some(1));
    let line = stderr_line(&out);
    assert!(
        line.starts_with("error: cannot read configs/thesis/no_such_figure.toml: "),
        "{line}"
    );
    assert!(root().join("configs/thesis").is_dir());
}

const EXAMPLE3: &str = include_str!("../configs/thesis/example3.toml");
const EXAMPLE4: &str = include_str!("../configs/thesis/example4.toml");

#[test]
fn design_and_identification_errors_name_the_entry_and_the_key() {
    for (name, from, to, message) in [
        (
            "actuator.toml",
            "actuators = [\"rudder\"]",
            "actuators = [\"rudr\"]",
            "designs[0] (`reliable_rudder_90`).actuators: `rudr` is not an input of model `b747_appendix_b`; its inputs are elevator, aileron, rudder, stabilizer, engine1, engine2, engine3, engine4",
        ),
        (
            "eps.toml",
            "eps_max = [0.9]",
            "eps_max = [1.9]",
            "designs[0] (`reliable_rudder_90`).eps_max[0] = 1.9: must be in [0, 1]",
        ),
        (
            "method.toml",
            "method = \"reliable\"",
            "method = \"hinf\"",
            "designs[0] (`reliable_rudder_90`).method = \"hinf\": use lqr, reconfigurable, polytopic, reliable, guaranteed_cost or lyapunov_inequality",
        ),
        // Each method's own keys are checked before anything is designed.
        (
            "lqr_with_faults.toml",
            "method = \"reliable\"",
            "method = \"lqr\"",
            "designs[0] (`reliable_rudder_90`): method = \"lqr\" is the nominal design; it takes no actuators or eps_max",
        ),
        (
            "theorem6_without_x0.toml",
            "method = \"reliable\"",
            "method = \"guaranteed_cost\"",
            "designs[0] (`reliable_rudder_90`): method = \"guaranteed_cost\" needs x0 (the initial state of Theorem 6, one value per state)",
        ),
        (
            "formulation.toml",
            "grid = 11",
            "grid = 11\nformulation = \"dense\"",
            "designs[0] (`reliable_rudder_90`).formulation = \"dense\": use decoupled, condensed or as-written",
        ),
        (
            "eps_count.toml",
            "eps_max = [0.9]",
            "eps_max = [0.9, 0.5]",
            "designs[0] (`reliable_rudder_90`).eps_max: 2 values for 1 actuators; give one for all or one each",
        ),
    ] {
        let (file, err) = check_error(name, &edit(EXAMPLE4, from, to));
        assert_eq!(err, expect(&file, message));
    }
    // The polytope of Example 3 comes from [identification]; without it the file says so.
    let start = EXAMPLE3.find("[identification]").unwrap();
    let end = EXAMPLE3.find("[uncertainty]").unwrap();
    let without = format!("{}{}", &EXAMPLE3[..start], &EXAMPLE3[end..]);
    let (file, err) = check_error("no_identification.toml", &without);
    assert_eq!(
        err,
        expect(
            &file,
            "uncertainty: `identification` is named as a source, but the scenario has no [identification]"
        )
    );
    // A [report] without a [campaign] belongs to nothing.
    let (file, err) = check_error(
        "orphan.toml",
        &format!("{EXAMPLE4}\n[report]\nconfidence = 0.9\n"),
    );
    assert_eq!(
        err,
        expect(
            &file,
            "[report] belongs to a campaign: add [campaign] or remove [report]"
        )
    );
}

#[test]
fn one_file_holds_several_studies_and_runs_them_all() {
    // Example 4's design (with its robust margin) and Figure 3.4's flight (without its bank's
    // analyses) in one scenario: both run, one summary.
    let design = &EXAMPLE4[EXAMPLE4.find("[[designs]]").unwrap()..];
    let flight = &FIG3_4[..FIG3_4.find("[[analyses]]").unwrap()];
    let text = format!(
        "{}\n{design}",
        edit(flight, "name = \"fig3_4\"", "name = \"both\"")
    );
    let file = write_file("ftc-check", "both.toml", &text);
    let out = ftc(&["check", file.to_str().unwrap()]);
    assert_eq!(
        String::from_utf8_lossy(&out.stdout),
        "ok: both (designs, simulation)\n"
    );
    let v = run_json("both.toml", &text);
    assert_eq!(v["studies"], serde_json::json!(["designs", "simulation"]));
    assert_eq!(v["designs"][0]["report"]["status"], "solved");
    assert_eq!(
        v["designs"][0]["report"]["robust_margin"]["robust_over_box"],
        true
    );
    assert_eq!(v["simulation"]["detections"].as_array().unwrap().len(), 2);
    // --shard splits campaigns only.
    let dir = common::fresh_dir("ftc-check", "both-shard");
    let out = ftc(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
        "--shard",
        "1/2",
    ]);
    assert_eq!(
        stderr_line(&out),
        format!(
            "error: {}: --shard splits a campaign: it applies to scenarios whose only study is [campaign] (with [[analyses]], which a shard skips)\n",
            file.display()
        )
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `ftc run` on `text` (written to `name`): its `summary.json`.
fn run_json(name: &str, text: &str) -> serde_json::Value {
    let file = write_file("ftc-check", name, text);
    let dir = common::fresh_dir("ftc-check", &format!("{name}-out"));
    common::run_scenario(file.to_str().unwrap(), &dir);
    let v =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    v
}

#[test]
fn designs_run_on_the_linearized_nonlinear_b747_and_on_an_identified_model() {
    // [model] aircraft = "b747": the nonlinear aircraft trimmed and linearized; a Theorem 2
    // design on it is verified like one on Appendix B.
    let v = run_json(
        "linearized.toml",
        r#"
[scenario]
name = "linearized"
[model]
aircraft = "b747"
trim = { speed = 237.5, altitude = 8000.0 }
[[designs]]
name = "rudder_80"
method = "reconfigurable"
actuators = ["rudder"]
eps_max = [0.8]
q_diag = [1.0, 1.0, 1.0, 0.01, 1.0, 1.0, 1.0, 1.0, 1.0, 1e-4]
r_diag = [1.0, 1.0, 1.0, 1.0, 1e-14, 1e-14, 1e-14, 1e-14]
"#,
    );
    let d = &v["designs"][0];
    assert_eq!(d["model"], "b747_linearized_V237.5_h8000_gamma0");
    assert_eq!(d["passed"], true);
    assert!(
        d["report"]["verification"]["max_real_part"]
            .as_f64()
            .unwrap()
            < 0.0
    );
    // norm_bounded = "identification": the identified A0, B0 (centres of the three models)
    // and the factors E1 F1 E2 F2 are the model the LQR design sees.
    let v = run_json(
        "identified.toml",
        r#"
[scenario]
name = "identified"
[identification]
models = [
  { A = [[0.0, 1.0], [-1.0, -0.5]], B = [[0.0], [1.0]] },
  { A = [[0.0, 1.0], [-2.0, -0.5]], B = [[0.0], [1.5]] },
  { A = [[0.0, 1.0], [-1.5, -0.5]], B = [[0.0], [1.2]] },
]
[uncertainty]
norm_bounded = "identification"
[[designs]]
name = "lqr"
method = "lqr"
"#,
    );
    assert_eq!(
        v["studies"],
        serde_json::json!(["identification", "designs"])
    );
    assert_eq!(v["identification"]["source"], "models");
    assert_eq!(
        v["identification"]["A0"],
        serde_json::json!([[0.0, 1.0], [-1.5, -0.5]])
    );
    assert_eq!(
        v["identification"]["B0"],
        serde_json::json!([[0.0], [1.25]])
    );
    let d = &v["designs"][0];
    assert_eq!(d["model"], "identified");
    assert_eq!(d["report"]["states"], serde_json::json!(["x1", "x2"]));
    // The LQR on that A0, B0 with Q = I, R = I: scipy 1.17's solve_continuous_are gives
    // X = [[1.58005897, 0.28963995], [0.28963995, 0.73505409]], and K = -R⁻¹B'X.
    let scipy_x = [
        [1.5800589668618505, 0.2896399481450647],
        [0.2896399481450647, 0.735054090379106],
    ];
    let x = &d["report"]["X"];
    let k = d["report"]["K"][0].as_array().unwrap();
    for i in 0..2 {
        for j in 0..2 {
            assert!(
                (x[i][j].as_f64().unwrap() - scipy_x[i][j]).abs() < 1e-12,
                "X = {x}"
            );
        }
        assert!(
            (k[i].as_f64().unwrap() + 1.25 * scipy_x[1][i]).abs() < 1e-12,
            "K = {k:?}"
        );
    }
}

#[test]
fn a_polytope_too_large_to_enumerate_is_refused_before_any_design_runs() {
    let text = r#"
[scenario]
name = "box"
[[designs]]
name = "lqr_first"
method = "lqr"
[[designs]]
name = "on_the_box"
method = "polytopic"
actuators = ["rudder"]
eps_max = [0.5]
"#;
    let (file, err) = check_error("box.toml", text);
    assert_eq!(
        err,
        expect(
            &file,
            "designs[1] (`on_the_box`): the polytope: model `b747_appendix_b` has 25 uncertain entries in A, so its Δ1 box has 2^25 vertices (more than 64); give the polytope with [uncertainty] vertices = [A_1, A_2, ...] (each an array of rows)"
        )
    );
}

#[test]
fn a_guaranteed_cost_design_runs_from_a_scenario() {
    // Theorem 6 for 50 % rudder loss from a given x(0): λ bounds every sampled true cost.
    let v = run_json(
        "theorem6.toml",
        r#"
[scenario]
name = "theorem6"
[[designs]]
name = "gc_rudder_50"
method = "guaranteed_cost"
actuators = ["rudder"]
eps_max = [0.5]
x0 = [0.01, 0.0, 0.0, 1.0, 0.0, 0.01, 0.02, 0.0, 0.0, 0.0]
grid = 3
"#,
    );
    let d = &v["designs"][0];
    assert_eq!(d["passed"], true);
    let ver = &d["report"]["verification"];
    assert_eq!(ver["cost_bound_kind"], "lambda (Theorem 6)");
    let lambda = ver["cost_bound"].as_f64().unwrap();
    let worst = ver["max_true_cost"].as_f64().unwrap();
    assert!(
        worst > 0.0 && worst <= lambda,
        "true cost {worst} vs λ {lambda}"
    );
}

const STABILIZER_RUNAWAY: &str = include_str!("../configs/studies/stabilizer_runaway.toml");

// The studies the docs name, by name (a renamed file fails here). The observer studies,
// whose check flies their calibration, are left to integrity's
// `check_and_dry_run_agree_on_every_config`, which checks every file under configs/.
#[test]
fn every_study_checks_ok() {
    for name in [
        "rudder_hard_over",
        "elevator_jam",
        "stabilizer_runaway",
        "engines_out_left",
        "frozen_roll_rate",
        "rudder_hard_over_allocated",
        "elevator_jam_allocated",
        "engines_out_left_allocated",
        "frozen_roll_rate_isolated",
        "roll_rate_bias_isolated",
        "pitch_attitude_drift_isolated",
        "fault_free_isolated",
        "recover_vertical_tail_loss",
        "recover_engine_separation",
    ] {
        let path = root().join(format!("configs/studies/{name}.toml"));
        let out = ftc(&["check", path.to_str().unwrap()]);
        assert!(out.status.success(), "{name}: {}", stderr_line(&out));
    }
}

#[test]
fn bad_allocated_keys_are_named() {
    let text = include_str!("../configs/studies/engines_out_left_allocated.toml");
    let (file, line) = check_error(
        "allocated_weight.toml",
        &edit(
            text,
            "allocation = [\"passive\", \"oracle\", \"estimated\"]",
            "allocation = [\"passive\"]\nintegral_weights = [0.01, -1.0, 0.001]",
        ),
    );
    assert_eq!(
        line,
        expect(
            &file,
            "campaign.allocated.integral_weights[1] = -1: an LQR weight must be finite and >= 0"
        )
    );
    let (_, line) = check_error(
        "allocated_mode.toml",
        &edit(text, "\"passive\", \"oracle\"", "\"active\""),
    );
    assert!(line.contains("unknown variant `active`"), "{line}");
}

#[test]
fn bad_fault_templates_name_the_key_path_and_the_numbers() {
    let rate = "rate = { uniform = [0.0017453292519943296, 0.017453292519943295] }";
    let (file, line) = check_error(
        "normal_rate.toml",
        &edit(
            STABILIZER_RUNAWAY,
            rate,
            "rate = { normal = [0.01, 0.002] }",
        ),
    );
    assert_eq!(
        line,
        expect(
            &file,
            "campaign: campaign.faults[0].rate: a normal draw can leave [0, inf], the interval of `rate`; use uniform or choice"
        )
    );
    let (file, line) = check_error(
        "kind.toml",
        &edit(
            STABILIZER_RUNAWAY,
            "kind = \"hard_over\"",
            "kind = \"hardover\"",
        ),
    );
    assert_eq!(
        line,
        expect(
            &file,
            "campaign: campaign.faults[0].kind: `hardover` is not an actuator fault; use one of loss_of_effectiveness, abrupt, stuck, stuck_at, drift, hard_over, floating, oscillatory, engine_failure"
        )
    );
    let (file, line) = check_error(
        "late.toml",
        &edit(
            STABILIZER_RUNAWAY,
            "start_time = { uniform = [5.0, 20.0] }",
            "start_time = { uniform = [5.0, 95.0] }",
        ),
    );
    assert_eq!(
        line,
        expect(
            &file,
            "campaign: campaign.faults[0].start_time: 95 s is not within the flight, [0, 90) s"
        )
    );
}

/// The work line counts the calibration's fault-free flights: one set for the bank and one
/// for the servo cells when the servo loop flies with the observer, and one set for every
/// grid combination that differs only in how the peaks are read (the margin axis of the
/// threshold sweep: 24 combinations, one set). Three flights a set keep the check cheap.
#[test]
fn the_work_line_counts_the_calibration_flights() {
    let work = |name: &str, from: &str, to: &str| {
        let path = root().join(format!("configs/studies/{name}.toml"));
        let text = std::fs::read_to_string(path).unwrap();
        let file = write_file(
            "ftc-check-work",
            &format!("{name}.toml"),
            &edit(&text, from, to),
        );
        let out = ftc(&["check", file.to_str().unwrap()]);
        assert!(out.status.success(), "{name}: {}", stderr_line(&out));
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .nth(1)
            .unwrap_or_default()
            .to_string()
    };
    let servo = work(
        "recover_stabilizer_runaway_observed",
        "calibrate = { flights = 200,",
        "calibrate = { flights = 3,",
    );
    assert!(
        servo.starts_with("work: 4 cells, 406 flights (200 Monte Carlo, 200 search, 0 rare-event at most, 6 calibration) x 36001 steps"),
        "{servo}"
    );
    // The calibration flights ask for no recoverability trim.
    assert!(
        servo.ends_with("; 400 recoverability trims at most (one per distinct fault set)"),
        "{servo}"
    );
    let sweep = work(
        "fdi_threshold_sweep",
        "calibrate = { flights = 1000,",
        "calibrate = { flights = 3,",
    );
    assert!(
        sweep.starts_with("work: 24 cells, 1203 flights (1200 Monte Carlo, 0 search, 0 rare-event at most, 3 calibration)"),
        "{sweep}"
    );
}
