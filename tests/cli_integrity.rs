//! Hostile input and the integrity of results, end to end: one test per way a scenario,
//! a record file or a flag written by someone else could mix results, write outside
//! `--out`, exhaust the machine, panic or mislead. Each reproduces the problem and asserts
//! the clear refusal, the correct result or the clean verdict that replaces it.

use crate::common;
use common::{fresh_dir, ftc, run, stderr_line, write_file};
use std::io::Read;
use std::process::{Command, Stdio};

/// The shorthand form of Figure 5.7 (the thesis config is written with grid axes and random
/// parameters; both fly the same campaign, `montecarlo/tests/axes.rs`).
const FIG5_7: &str = include_str!("data/fig5_7_shorthand.toml");
const FIG3_4: &str = include_str!("../configs/thesis/fig3_4.toml");

fn edit(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "`{from}` is not in the scenario");
    text.replacen(from, to, 1)
}

/// A reduced Figure 5.7: 2 fault levels x 2 controllers x 3 flights of 8 s.
fn small_campaign() -> String {
    let t = edit(
        FIG5_7,
        "fault_levels = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]",
        "fault_levels = [0.0, 1.0]",
    );
    let t = edit(
        &t,
        "controller_levels = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]",
        "controller_levels = [1.0]",
    );
    let t = edit(&t, "trials_per_cell = 50", "trials_per_cell = 3");
    let t = edit(&t, "duration = 120.0", "duration = 8.0");
    edit(&t, "dt = 0.01", "dt = 0.02")
}

/// Exit code and the one stderr line of `ftc ARGS`.
fn fails(args: &[&str]) -> (Option<i32>, String) {
    let out = ftc(args);
    assert!(!out.status.success(), "ftc {args:?} succeeded");
    assert_ne!(
        out.status.code(),
        Some(101),
        "ftc {args:?} panicked: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.code(), stderr_line(&out).trim_end().to_string())
}

fn check_fails(name: &str, text: &str) -> String {
    let file = write_file("ftc-integrity", name, text);
    let (code, line) = fails(&["check", file.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{line}");
    line
}

// 1. Resume and merge never mix configurations.
#[test]
fn resume_and_merge_refuse_another_configuration_naming_the_key() {
    let dir = fresh_dir("ftc-integrity", "resume");
    let file = write_file("ftc-integrity", "campaign.toml", &small_campaign());
    let out = run(&file, &dir.join("a"), &["--shard", "1/2"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let changed = edit(
        &small_campaign(),
        "initial_deviation = [0.01, 0.01, 0.01, 2.0, 0.01, 0.01, 0.05,",
        "initial_deviation = [0.01, 0.01, 0.01, 2.0, 0.01, 0.01, 0.06,",
    );
    let changed_file = write_file("ftc-integrity", "changed.toml", &changed);
    let out = run(&changed_file, &dir.join("a"), &["--shard", "1/2"]);
    assert_eq!(out.status.code(), Some(1));
    let line = stderr_line(&out);
    assert!(
        line.contains("this directory holds a different campaign: plan.experiment.spec.initial_deviation[6]: was 0.05, now 0.06"),
        "{line}"
    );
    // A shard of the changed configuration does not merge with one of the original.
    let out = run(&changed_file, &dir.join("b"), &["--shard", "2/2"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (code, line) = fails(&[
        "merge",
        file.to_str().unwrap(),
        "--out",
        dir.join("merged").to_str().unwrap(),
        dir.join("a").to_str().unwrap(),
        dir.join("b").to_str().unwrap(),
    ]);
    assert_eq!(code, Some(1));
    assert!(
        line.contains("shard 2/2 of a different campaign: plan.experiment.spec.initial_deviation[6]: was 0.06, now 0.05"),
        "{line}"
    );
    // 5. A record that does not belong to the plan is refused with its file and line.
    let out = run(&file, &dir.join("c"), &["--shard", "2/2"]);
    assert!(out.status.success());
    let trials = dir.join("c/trials.jsonl");
    let text = std::fs::read_to_string(&trials).unwrap();
    let first = text.lines().next().unwrap();
    let index = first.split(',').next().unwrap().to_string(); // {"index":1
    std::fs::write(&trials, text.replacen(&index, "{\"index\":99999", 1)).unwrap();
    let (_, line) = fails(&[
        "merge",
        file.to_str().unwrap(),
        "--out",
        dir.join("merged").to_str().unwrap(),
        dir.join("a").to_str().unwrap(),
        dir.join("c").to_str().unwrap(),
    ]);
    assert!(
        line.ends_with("c/trials.jsonl, line 1: not a trial record of this campaign: index 99999 is outside the plan's 0..12"),
        "{line}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

// 2. and 6. Work limits: check refuses what run would refuse, with the numbers.
#[test]
fn check_refuses_campaigns_beyond_the_work_limits_and_empty_ones() {
    let line = check_fails(
        "huge_trials.toml",
        &edit(
            FIG5_7,
            "trials_per_cell = 50",
            "trials_per_cell = 1000000000",
        ),
    );
    assert!(
        line.contains("121 cells x 1000000000 trials per cell = 121000000000 trials; a campaign may plan at most 1000000"),
        "{line}"
    );
    let line = check_fails(
        "overflow_trials.toml",
        &edit(
            FIG5_7,
            "trials_per_cell = 50",
            "trials_per_cell = 9223372036854775807",
        ),
    );
    assert!(line.contains("= more than 2^64 trials"), "{line}");
    let line = check_fails(
        "zero_trials.toml",
        &edit(FIG5_7, "trials_per_cell = 50", "trials_per_cell = 0"),
    );
    assert!(
        line.contains("the campaign has no trials: 121 cells x 0 trials per cell"),
        "{line}"
    );
    let line = check_fails(
        "no_levels.toml",
        &edit(
            FIG5_7,
            "fault_levels = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]",
            "fault_levels = []",
        ),
    );
    assert!(
        line.contains("the campaign has no trials: 0 cells x 50 trials per cell"),
        "{line}"
    );
    let line = check_fails("tiny_dt.toml", &edit(FIG5_7, "dt = 0.01", "dt = 1e-12"));
    assert!(
        line.contains("judge.extension.max_factor x flight.duration / flight.dt: 4 x 120 / 0.000000000001 = 4.800e14 steps a flight at its longest is more than the 1e7 a campaign may take"),
        "{line}"
    );
    let line = check_fails(
        "long_flight.toml",
        &edit(FIG5_7, "duration = 120.0", "duration = 1e12"),
    );
    assert!(
        line.contains("= 4.000e14 steps a flight at its longest"),
        "{line}"
    );
    // A simulation whose recorded series would not fit in memory.
    let line = check_fails(
        "long_simulation.toml",
        &edit(FIG3_4, "duration = 120.0", "duration = 100000.0"),
    );
    assert!(line.contains("recorded values (about"), "{line}");
    assert!(line.contains("at most 3e7 are recorded"), "{line}");
}

// 3. Nothing is written or deleted outside --out.
#[test]
fn names_that_would_leave_the_output_directory_are_refused() {
    for (name, text, key) in [
        (
            "plot_escape.toml",
            FIG3_4.replacen(
                "[[plots]]\nname = \"",
                "[[plots]]\nname = \"../../escape",
                1,
            ),
            "plots[0].name = \"../../escape",
        ),
        (
            "absolute.toml",
            FIG3_4.replacen("[[plots]]\nname = \"", "[[plots]]\nname = \"/tmp/abs", 1),
            "plots[0].name = \"/tmp/abs",
        ),
        (
            "scenario_escape.toml",
            edit(FIG5_7, "name = \"fig5_7\"", "name = \"../victim\""),
            "scenario.name = \"../victim\": it starts with `.`",
        ),
        (
            "unicode.toml",
            edit(FIG5_7, "name = \"fig5_7\"", "name = \"fig5_7é\""),
            "scenario.name = \"fig5_7é\": it contains a character",
        ),
    ] {
        let line = check_fails(name, &text);
        assert!(line.contains(key), "{name}: {line}");
    }
}

#[test]
fn reproduce_never_deletes_what_it_did_not_write() {
    let base = fresh_dir("ftc-integrity", "reproduce");
    let configs = base.join("configs");
    std::fs::create_dir_all(&configs).unwrap();
    let victim = base.join("victim");
    std::fs::create_dir_all(&victim).unwrap();
    std::fs::write(victim.join("precious.txt"), "keep me").unwrap();
    std::fs::write(
        configs.join("bad.toml"),
        edit(
            include_str!("../configs/thesis/example3.toml"),
            "name = \"example3\"",
            "name = \"../victim\"",
        ),
    )
    .unwrap();
    std::fs::write(
        configs.join("good.toml"),
        include_str!("../configs/thesis/example3.toml"),
    )
    .unwrap();
    let rep = base.join("rep");
    // An earlier output of example3 with an unrelated file in it.
    std::fs::create_dir_all(rep.join("example3")).unwrap();
    std::fs::write(
        rep.join("example3/summary.json"),
        "{\"files\": [\"old.csv\", \"../../victim/precious.txt\"]}",
    )
    .unwrap();
    std::fs::write(rep.join("example3/old.csv"), "t\n").unwrap();
    std::fs::write(rep.join("example3/notes.txt"), "mine").unwrap();
    let out = ftc(&[
        "reproduce",
        "--configs",
        configs.to_str().unwrap(),
        "--out",
        rep.to_str().unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(1),
        "the bad scenario fails the reproduce run"
    );
    assert_eq!(
        std::fs::read_to_string(victim.join("precious.txt")).unwrap(),
        "keep me"
    );
    assert_eq!(
        std::fs::read_to_string(rep.join("example3/notes.txt")).unwrap(),
        "mine"
    );
    assert!(
        !rep.join("example3/old.csv").exists(),
        "an output the earlier run listed is removed"
    );
    assert!(
        rep.join("example3/summary.json").exists(),
        "the good scenario ran"
    );
    let index = std::fs::read_to_string(rep.join("index.md")).unwrap();
    assert!(
        index.contains("scenario.name = \\\"../victim\\\"")
            || index.contains("scenario.name = \"../victim\""),
        "{index}"
    );
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn a_symbolic_link_inside_the_output_directory_is_refused() {
    let base = fresh_dir("ftc-integrity", "symlink");
    let out = base.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let outside = base.join("outside.json");
    std::fs::write(&outside, "untouched").unwrap();
    std::os::unix::fs::symlink(&outside, out.join("summary.json")).unwrap();
    let (code, line) = fails(&[
        "run",
        "configs/thesis/example3.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(1));
    assert!(
        line.contains(
            "summary.json is a symbolic link: ftc writes only inside the output directory"
        ),
        "{line}"
    );
    assert_eq!(std::fs::read_to_string(&outside).unwrap(), "untouched");
    let _ = std::fs::remove_dir_all(&base);
}

// 4. A flight that blows up is a verdict, not a panic.
#[test]
fn an_absurd_initial_deviation_is_a_clean_verdict_or_a_refusal() {
    let text = small_campaign().replacen(
        "initial_deviation = [0.01,",
        "initial_deviation = [1e300,",
        1,
    );
    let file = write_file("ftc-integrity", "blowup.toml", &text);
    let dir = fresh_dir("ftc-integrity", "blowup");
    let out = run(&file, &dir, &["--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.stderr.len() < 1000,
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for cell in summary["campaign"]["summary"]["profile"]
        .as_array()
        .unwrap()
    {
        assert_eq!(cell["unstable"], 3, "{cell}");
    }
    let line = check_fails(
        "too_wide.toml",
        &small_campaign().replacen(
            "initial_deviation = [0.01,",
            "initial_deviation = [1e308,",
            1,
        ),
    );
    assert!(
        line.contains("campaign.initial_deviation[0] = 100000000000000000000000000000000000000"),
        "{line}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

// 7. A closed pipe ends the process quietly.
#[test]
fn a_reader_that_closes_the_pipe_early_is_not_an_error() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_ftc"))
        .args(["care", "configs/problems/care_b747_nominal.toml", "--json"])
        .current_dir(common::root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = child.stdout.take().unwrap();
    let mut first = [0u8; 10];
    stdout.read_exact(&mut first).unwrap();
    drop(stdout);
    let mut stderr = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut stderr)
        .unwrap();
    let status = child.wait().unwrap();
    assert!(
        status.success() || status.code().is_none(),
        "{status:?}: {stderr}"
    );
    assert!(
        !stderr.contains("panicked") && !stderr.contains("Broken pipe"),
        "{stderr}"
    );
}

// 8. Physical nonsense is refused; a NaN never passes.
#[test]
fn design_weights_and_initial_states_must_make_sense() {
    let x0_inf = "inf,0,0,0,0,0,0,0,0,0";
    let (code, line) = fails(&["design", "--x0", x0_inf]);
    assert_eq!(code, Some(1));
    assert_eq!(line, "error: --x0[0] = inf is not a finite number");
    let (_, line) = fails(&["design", "--q-diag", "-1"]);
    assert_eq!(
        line,
        "error: --q-diag[0] = -1: Q must be positive semidefinite, every diagonal entry >= 0"
    );
    let (_, line) = fails(&["design", "--r-diag", "0"]);
    assert_eq!(
        line,
        "error: --r-diag[0] = 0: R must be positive definite, every diagonal entry > 0"
    );
    let (_, line) = fails(&[
        "design",
        "--method",
        "reconfigurable",
        "--actuator",
        "rudder",
        "--fault",
        "0.5",
        "--x0",
        "1e308,1e308,0,0,0,0,0,0,0,0",
    ]);
    assert!(
        line.contains("is not a finite number (x0 too large for X"),
        "{line}"
    );
}

// 9. Messages that say what is wrong.
#[test]
fn messages_name_the_real_problem() {
    let file = write_file(
        "ftc-integrity",
        "nonsquare.toml",
        "[[model]]\nA = [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]\n",
    );
    let (_, line) = fails(&["identify", file.to_str().unwrap()]);
    assert!(
        line.ends_with("matrix `A of model 1` is 2x3 but must be 2x2: a state matrix is square"),
        "{line}"
    );
    let file = write_file(
        "ftc-integrity",
        "huge.toml",
        "[[model]]\nA = [[1e308]]\n[[model]]\nA = [[-1e308]]\n",
    );
    let (_, line) = fails(&["identify", file.to_str().unwrap()]);
    assert!(
        line.contains("A of model 1 has the entry 1e308 at row 1, column 1"),
        "{line}"
    );
    let file = write_file(
        "ftc-integrity",
        "care_overflow.toml",
        "A = [[1e308, 0.0], [0.0, -1.0]]\nB = [[1.0], [1.0]]\nQ = [[1.0, 0.0], [0.0, 1.0]]\nR = [[1.0]]\n",
    );
    let (_, line) = fails(&["care", file.to_str().unwrap()]);
    assert!(
        line.contains("`A` has an entry of magnitude 1e308"),
        "{line}"
    );
    let file = write_file(
        "ftc-integrity",
        "bad_model.toml",
        "name = \"x\"\nA = [[1.0]\n",
    );
    let (_, line) = fails(&["design", "--model", file.to_str().unwrap()]);
    assert!(line.contains("line 2, column"), "{line}");
    let (_, line) = fails(&["envelope", "--grid", "51x1x1"]);
    assert!(line.contains("each between 1 and 50"), "{line}");
    let dir = fresh_dir("ftc-integrity", "badshard");
    let (_, line) = fails(&[
        "run",
        "configs/thesis/fig5_7.toml",
        "--out",
        dir.to_str().unwrap(),
        "--shard",
        "3/2",
    ]);
    assert!(
        line.contains("shard `3/2` is not of the form i/n"),
        "{line}"
    );
    assert!(!dir.exists(), "a refused run creates no output directory");
    let (_, line) = fails(&["care", "/dev/zero"]);
    assert!(
        line.contains("is larger than the 16777216 bytes an input file may have"),
        "{line}"
    );
}

// Usage errors keep clap's status 2; a failed verification has its own (3, docs/cli.md).
#[test]
fn a_usage_error_is_status_2() {
    let out = ftc(&["design", "--no-such-flag"]);
    assert_eq!(out.status.code(), Some(2));
}

mod hostile_arguments {
    use super::*;
    use proptest::prelude::*;

    const COMMANDS: [&[&str]; 7] = [
        &["design"],
        &["design", "--method", "reconfigurable"],
        &["design", "--method", "reliable", "--actuator", "rudder"],
        &["care"],
        &["identify"],
        &["trim"],
        &["linearize"],
    ];
    const FLAGS: [&str; 12] = [
        "--actuator",
        "--fault",
        "--q-diag",
        "--r-diag",
        "--x0",
        "--grid",
        "--speed",
        "--altitude",
        "--gamma-deg",
        "--grouping",
        "--json",
        "--model",
    ];
    const VALUES: [&str; 18] = [
        "rudder",
        "aileron,rudder",
        "0.5",
        "-1",
        "1e308",
        "nan",
        "inf",
        "0",
        "",
        "1,2,3",
        "1e-320",
        "2",
        "x",
        "/dev/zero",
        "configs/thesis/fig5_7.toml",
        "configs/problems/care_b747_nominal.toml",
        "18446744073709551616",
        "-0",
    ];

    proptest! {
        #![proptest_config(ProptestConfig { cases: 40, ..ProptestConfig::default() })]

        /// Any mix of the flags and hostile values ends with a report or one error line,
        /// never a panic (status 101).
        #[test]
        fn no_argument_list_makes_the_binary_panic(
            command in 0..COMMANDS.len(),
            pairs in proptest::collection::vec((0..FLAGS.len(), 0..VALUES.len()), 0..4),
            file in 0..VALUES.len(),
        ) {
            let mut args: Vec<&str> = COMMANDS[command].to_vec();
            if matches!(args[0], "care" | "identify") {
                args.push(VALUES[file]);
            }
            for (f, v) in pairs {
                args.push(FLAGS[f]);
                if FLAGS[f] != "--json" {
                    args.push(VALUES[v]);
                }
            }
            let out = ftc(&args);
            let stderr = String::from_utf8_lossy(&out.stderr);
            prop_assert_ne!(out.status.code(), Some(101), "ftc {:?}: {}", args, stderr);
            prop_assert!(!stderr.contains("panicked"), "ftc {:?}: {}", args, stderr);
        }
    }
}
