//! Trust, second round: `ftc check` and `ftc run` apply one rule, no record is adopted without
//! its plan or after a hand edit, one run at a time writes a directory, every size is bounded
//! before work starts, and every message is the same from one invocation to the next.
//!
//! Each test reproduces a problem (the examples of issue 31 and variants) and asserts the
//! refusal, with the same line from `check`, `run --dry-run` and `run`, or the correct result.
//! The campaigns are tiny (2 cells, 1 flight of 6 s each); the property test runs in-process.

use crate::common;
use common::{fresh_dir, ftc, run, write_file};
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::process::Output;

/// A tiny campaign: 2 elevator fault levels x the nominal gain and one Theorem 2 gain,
/// 1 flight each of 6 s at dt = 0.05. `#KEYS` is where a test adds `[campaign]` keys; tables
/// go at the end.
const BASE: &str = r#"[scenario]
name = "tiny"
title = "tiny campaign"

[campaign]
actuator = "elevator"
controller_levels = [0.5]
trials_per_cell = 1
seed = 7
switching_delay = 0.0
detection_delay = [0.2, 1.0]
q_diag = [1.0, 1.0, 1.0, 0.01, 1.0, 1.0, 1.0, 1.0, 1.0, 1e-4]
r_diag = [1.0, 1.0, 1.0, 1.0, 1e-14, 1e-14, 1e-14, 1e-14]
#KEYS

[campaign.flight]
speed = 237.5
altitude = 8000.0
gamma_deg = 0.0
duration = 6.0
dt = 0.05
fault_time = 1.0

[report]
confidence = 0.95
"#;

/// `BASE` with `keys` in `[campaign]` (the fault levels too, unless a test gives them as an
/// axis) and `tables` appended.
fn scenario(keys: &str, tables: &str) -> String {
    let keys = if keys.contains("fault_levels") || tables.contains("\"fault_level\"") {
        keys.to_string()
    } else {
        format!("fault_levels = [0.0, 0.5]\n{keys}")
    };
    format!("{}\n{tables}\n", BASE.replace("#KEYS", &keys))
}

fn text(out: &Output) -> String {
    format!(
        "exit {:?}\n{}{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

fn check(file: &Path) -> Output {
    ftc(&["check", file.to_str().unwrap()])
}

fn ok(out: &Output) {
    assert!(out.status.success(), "{}", text(out));
}

/// `check`, `run --dry-run` and `run` of `text` all fail with the same one line, and `run`
/// wrote no record: the refusal came before the first flight. Returns the line.
fn refused_alike(name: &str, text_: &str) -> String {
    let file = write_file("ftc-integrity2", &format!("{name}.toml"), text_);
    let dir = fresh_dir("ftc-integrity2", name);
    let c = check(&file);
    let d = run(&file, &dir, &["--dry-run"]);
    assert_eq!(text(&c), text(&d), "{name}: check and run --dry-run differ");
    let r = run(&file, &dir, &[]);
    assert_eq!(text(&c), text(&r), "{name}: check and run differ");
    assert_eq!(c.status.code(), Some(1), "{name}: {}", text(&c));
    assert!(
        !dir.join("trials.jsonl").exists(),
        "{name}: run flew before refusing"
    );
    let _ = std::fs::remove_dir_all(&dir);
    String::from_utf8_lossy(&c.stderr).trim_end().to_string()
}

// One rule: what `run` refuses after planning, `check` refuses first (issue 31's examples).
#[test]
fn check_refuses_what_run_refused_after_flying() {
    let cases: [(&str, String, &str); 8] = [
        (
            "fault_level_twice",
            scenario(
                "",
                "[[campaign.axes]]\npath = \"fault_level\"\nvalues = [0.0]\n\n[[campaign.axes]]\npath = \"fault_level\"\nvalues = [0.5]",
            ),
            "campaign.axes[1]: path `fault_level`: the path is an axis twice",
        ),
        (
            "duration_axis_below_window",
            scenario(
                "",
                "[[campaign.axes]]\npath = \"flight.duration\"\nvalues = [6.0, 3.0]",
            ),
            "campaign.axes[0]: flight.duration = 3: the flight lasts 3 s, shorter than the 5 s averaging window of (5.4)",
        ),
        (
            "same_fixed_onset",
            scenario(
                "fault_levels = [1.0]\nlevel_parameter = \"faults[0].position\"",
                "[[campaign.faults]]\ninput = \"elevator\"\nkind = \"hard_over\"\nstart_time = 2.0\nposition = 0.05\n\n[[campaign.faults]]\ninput = \"elevator\"\nkind = \"hard_over\"\nstart_time = 2.0\nposition = -0.05",
            ),
            "campaign.faults[1].start_time: can start at 2 s on `elevator`, as faults[0] can",
        ),
        (
            // A variant: the default onset (flight.fault_time) shared, and a choice.
            "same_default_onset",
            scenario(
                "fault_levels = [1.0]\nlevel_parameter = \"faults[0].position\"",
                "[[campaign.faults]]\ninput = \"elevator\"\nkind = \"hard_over\"\nposition = 0.05\n\n[[campaign.faults]]\ninput = \"elevator\"\nkind = \"hard_over\"\nstart_time = { choice = [1.0, 3.0] }\nposition = -0.05",
            ),
            "campaign.faults[1].start_time: can start at 1 s on `elevator`, as faults[0] can",
        ),
        (
            "judge_limit_axis",
            scenario(
                "",
                "[[campaign.axes]]\npath = \"judge.stability.window\"\nvalues = [5.0, 10.0]",
            ),
            "campaign.axes[0]: judge.stability.window = 10: the flight lasts 6 s, shorter than the 10 s averaging window of (5.4)",
        ),
        (
            "judge_growth_axis",
            scenario(
                "",
                "[[campaign.axes]]\npath = \"judge.growth.floor\"\nvalues = [1e-3, 0.0]",
            ),
            "campaign.axes[0]: judge.growth.floor = 0: growth.floor = 0 is not a positive finite number",
        ),
        (
            "non_hurwitz_analysis",
            scenario(
                "",
                "[[analyses]]\nname = \"unstable\"\nA = [[0.5, 0.0], [0.0, -1.0]]\nE = [[1.0], [0.0]]\nF = [[1.0, 0.0]]",
            ),
            "analyses[0]: analysis: the nominal matrix A is not Hurwitz: its largest eigenvalue real part is 5e-1, so the margin is 0",
        ),
        (
            "huge_population",
            scenario(
                "search = { budget = 10, population = 1000000000 }",
                "",
            ),
            "population = 1000000000: more candidates per generation than a search may hold (10000)",
        ),
    ];
    for (name, text_, expected) in cases {
        let line = refused_alike(name, &text_);
        assert!(line.contains(expected), "{name}: {line}");
    }
}

// A `plant` axis: both plants fly, each record with the draws of its own plant.
#[test]
fn a_plant_axis_checks_and_runs() {
    let text_ = scenario(
        "",
        "[[campaign.axes]]\npath = \"plant\"\nvalues = [\"nonlinear_b747\", \"linear_uncertain\"]",
    );
    let file = write_file("ftc-integrity2", "plant_axis.toml", &text_);
    let dir = fresh_dir("ftc-integrity2", "plant_axis");
    let c = check(&file);
    ok(&c);
    let d = run(&file, &dir, &["--dry-run"]);
    assert_eq!(text(&c), text(&d));
    ok(&run(&file, &dir, &[]));
    let records = std::fs::read_to_string(dir.join("trials.jsonl")).unwrap();
    assert_eq!(records.lines().count(), 8, "{records}");
    // The linear plant draws its Δ, the nonlinear one does not.
    let with_delta = records
        .lines()
        .filter(|l| l.contains("delta1_max_abs"))
        .count();
    assert_eq!(with_delta, 4, "{records}");
    // Resumed: every record is read back against the plan.
    ok(&run(&file, &dir, &[]));
    let _ = std::fs::remove_dir_all(&dir);
}

// A variant: an `fdi` axis, whose oracle flights draw t_d and whose observer flights do not.
#[test]
fn an_fdi_axis_checks_and_runs() {
    let mut t = include_str!("../configs/studies/fig5_7_observer.toml").to_string();
    for (from, to) in [
        (
            "fault_levels = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]",
            "fault_levels = [0.0, 1.0]",
        ),
        (
            "controller_levels = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]",
            "controller_levels = [1.0]",
        ),
        ("trials_per_cell = 50", "trials_per_cell = 1"),
        ("duration = 120.0", "duration = 6.0"),
        ("fdi = \"observer\"", ""),
    ] {
        assert!(t.contains(from), "{from}");
        t = t.replacen(from, to, 1);
    }
    t.push_str("\n[[campaign.axes]]\npath = \"fdi\"\nvalues = [\"oracle\", \"observer\"]\n");
    let file = write_file("ftc-integrity2", "fdi_axis.toml", &t);
    let dir = fresh_dir("ftc-integrity2", "fdi_axis");
    let c = check(&file);
    ok(&c);
    assert_eq!(text(&c), text(&run(&file, &dir, &["--dry-run"])));
    ok(&run(&file, &dir, &[]));
    let records = std::fs::read_to_string(dir.join("trials.jsonl")).unwrap();
    // Only the observer's flights have an FDI record.
    let observed = records.lines().filter(|l| l.contains("\"fdi\":{")).count();
    assert_eq!((records.lines().count(), observed), (8, 4), "{records}");
    ok(&run(&file, &dir, &[]));
    let _ = std::fs::remove_dir_all(&dir);
}

// Every size is bounded before work starts, by check and run alike.
#[test]
fn sizes_are_bounded_before_work_starts() {
    let cases: [(&str, String, &str); 3] = [
        (
            "overflowing_uniform",
            scenario(
                "",
                "[[campaign.random]]\npath = \"x0.p\"\nuniform = [-1.79e308, 1.79e308]",
            ),
            "needs finite a <= b whose width b - a is a finite number",
        ),
        (
            "rare_event_per_level",
            scenario(
                "rare_event = { budget = 1000, per_level = 100000000000, final_flights = 10 }",
                "",
            ),
            "campaign.rare_event.per_level = 100000000000: more flights than a campaign may plan (1000000)",
        ),
        (
            "rare_event_final",
            scenario(
                "rare_event = { budget = 1000, final_flights = 100000000000 }",
                "",
            ),
            "campaign.rare_event.final_flights = 100000000000: more flights than a campaign may plan (1000000)",
        ),
    ];
    for (name, text_, expected) in cases {
        let line = refused_alike(name, &text_);
        assert!(line.contains(expected), "{name}: {line}");
    }
    // An analysis of 1000 parameters: refused at once, with its sizes (check and analyze).
    let q = 1000;
    let row = |v: f64, n: usize| format!("[{}]", vec![v.to_string(); n].join(", "));
    let big = format!(
        "A = [[-1.0, 0.0], [0.0, -2.0]]\nE = [{}, {}]\nF = [{}]\n",
        row(0.001, q),
        row(0.0, q),
        vec!["[1.0, 0.0]"; q].join(", ")
    );
    let file = write_file("ftc-integrity2", "big_analysis.toml", &big);
    let started = std::time::Instant::now();
    let out = ftc(&["analyze", file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    assert!(
        text(&out).contains("2 states and 1000 uncertain parameters; an analysis may have at most 40 states and 64 parameters"),
        "{}",
        text(&out)
    );
    // Refused from its sizes, not after minutes of work (a bound, not a timing claim).
    assert!(started.elapsed().as_secs() < 60);
    let line = refused_alike(
        "big_analysis_entry",
        &scenario("", &format!("[[analyses]]\nname = \"big\"\n{big}")),
    );
    assert!(
        line.contains("analyses[0]: analysis: 2 states and 1000 uncertain parameters"),
        "{line}"
    );
    // A small one is sized by check.
    let small = scenario(
        "",
        "[[analyses]]\nname = \"small\"\nA = [[-1.0, 0.0], [0.0, -2.0]]\nE = [[0.1], [0.0]]\nF = [[1.0, 0.0]]",
    );
    let file = write_file("ftc-integrity2", "small_analysis.toml", &small);
    let c = check(&file);
    ok(&c);
    assert!(
        text(&c).contains(
            "analysis small: 2 states, 1 parameters, about 127 rays of an order-1 eigenproblem"
        ),
        "{}",
        text(&c)
    );
}

// No record without its plan: records of another campaign left without their plan.json.
#[test]
fn records_without_their_plan_are_refused_unless_asked_to_start_afresh() {
    let dir = fresh_dir("ftc-integrity2", "orphans");
    let seed7 = write_file("ftc-integrity2", "seed7.toml", &scenario("", ""));
    ok(&run(&seed7, &dir, &[]));
    std::fs::remove_file(dir.join("plan.json")).unwrap();
    let seed8 = write_file(
        "ftc-integrity2",
        "seed8.toml",
        &scenario("", "").replace("seed = 7", "seed = 8"),
    );
    for extra in [&["--dry-run"][..], &[]] {
        let out = run(&seed8, &dir, extra);
        assert_eq!(out.status.code(), Some(1), "{}", text(&out));
        assert!(
            text(&out).contains("trials.jsonl holds ")
                && text(&out).contains("bytes of trial records but the directory has no plan.json"),
            "{}",
            text(&out)
        );
    }
    // Started afresh only when asked: the seed-8 records alone.
    ok(&run(&seed8, &dir, &["--fresh"]));
    let plan = std::fs::read_to_string(dir.join("plan.json")).unwrap();
    assert!(plan.contains("\"seed\": 8"), "{plan}");
    let records = std::fs::read_to_string(dir.join("trials.jsonl")).unwrap();
    assert_eq!(records.lines().count(), 4);
    // The same records as a run into an empty directory.
    let clean = fresh_dir("ftc-integrity2", "orphans_clean");
    ok(&run(&seed8, &clean, &[]));
    assert_eq!(
        records,
        std::fs::read_to_string(clean.join("trials.jsonl")).unwrap()
    );
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&clean);
}

/// The first record of `dir` with its verdict's margin changed to `margin` (same sign, so
/// within the range the plan allows) or its first drawn value shifted inside its range.
fn edit_first_record(dir: &Path, edit: impl Fn(&mut serde_json::Value)) {
    let path = dir.join("trials.jsonl");
    let text_ = std::fs::read_to_string(&path).unwrap();
    let mut lines: Vec<String> = text_.lines().map(String::from).collect();
    let mut record: serde_json::Value = serde_json::from_str(&lines[0]).unwrap();
    edit(&mut record);
    lines[0] = serde_json::to_string(&record).unwrap();
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
}

// A record edited by hand within its ranges is caught by its checksum, on resume and merge.
#[test]
fn hand_edited_records_are_refused_by_their_checksum() {
    let file = write_file("ftc-integrity2", "edits.toml", &scenario("", ""));
    let base = fresh_dir("ftc-integrity2", "edits");
    let shard = |name: &str, s: &str| -> PathBuf {
        let d = base.join(name);
        ok(&run(&file, &d, &["--shard", s]));
        d
    };
    let (a, b) = (shard("a", "1/2"), shard("b", "2/2"));
    // Untouched, the shards merge.
    ok(&ftc(&[
        "merge",
        file.to_str().unwrap(),
        "--out",
        base.join("m").to_str().unwrap(),
        a.to_str().unwrap(),
        b.to_str().unwrap(),
    ]));
    edit_first_record(&a, |r| {
        let m = r["verdict"]["margin"].as_f64().unwrap();
        r["verdict"]["margin"] = serde_json::json!(m * 1.5);
    });
    let out = run(&file, &a, &["--shard", "1/2"]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    assert!(
        text(&out)
            .contains("a/trials.jsonl, line 1: not a trial record of this campaign: its checksum")
            && text(&out).contains("the record was edited after it was written"),
        "{}",
        text(&out)
    );
    // A drawn value moved inside its interval, caught at merge.
    edit_first_record(&b, |r| {
        let d = r["drawn"]["detection_delay"].as_f64().unwrap();
        r["drawn"]["detection_delay"] = serde_json::json!((d + 0.2).clamp(0.2, 1.0) * 0.99);
    });
    let out = ftc(&[
        "merge",
        file.to_str().unwrap(),
        "--out",
        base.join("m2").to_str().unwrap(),
        b.to_str().unwrap(),
    ]);
    assert!(
        text(&out)
            .contains("b/trials.jsonl, line 1: not a trial record of this campaign: its checksum"),
        "{}",
        text(&out)
    );
    // A record without a checksum (a hand-written one) is refused too.
    edit_first_record(&b, |r| {
        r.as_object_mut().unwrap().remove("checksum");
    });
    let out = run(&file, &b, &["--shard", "2/2"]);
    assert!(text(&out).contains("it has no checksum"), "{}", text(&out));
    let _ = std::fs::remove_dir_all(&base);
}

// One run at a time per directory: the second is refused naming the first's pid; the lock
// goes with its holder, a killed one included.
#[test]
fn one_run_at_a_time_per_directory() {
    let file = write_file("ftc-integrity2", "lock.toml", &scenario("", ""));
    let dir = fresh_dir("ftc-integrity2", "lock");
    std::fs::create_dir_all(&dir).unwrap();
    let held = montecarlo::campaign::DirLock::acquire(&dir).unwrap();
    let me = std::process::id().to_string();
    for extra in [&["--dry-run"][..], &[]] {
        let out = run(&file, &dir, extra);
        assert_eq!(out.status.code(), Some(1), "{}", text(&out));
        assert!(
            text(&out).contains(&format!(
                "another run (pid {me}) is writing into this directory"
            )),
            "{}",
            text(&out)
        );
    }
    assert!(!dir.join("trials.jsonl").exists());
    drop(held);
    // A holder killed mid-run leaves the file but not the lock.
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_ftc"))
        .args([
            "run",
            write_file(
                "ftc-integrity2",
                "lock_long.toml",
                &scenario("", "").replace("trials_per_cell = 1", "trials_per_cell = 200"),
            )
            .to_str()
            .unwrap(),
            "--out",
            dir.to_str().unwrap(),
        ])
        .current_dir(common::root())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let pid = child.id().to_string();
    let lock = dir.join(montecarlo::campaign::LOCK_FILE);
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    while !std::fs::read_to_string(&lock).is_ok_and(|t| t.trim() == pid) {
        assert!(
            std::time::Instant::now() < deadline,
            "the run never took the lock"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let out = run(&file, &dir, &["--dry-run"]);
    assert!(
        text(&out).contains(&format!("another run (pid {pid})")),
        "{}",
        text(&out)
    );
    child.kill().unwrap();
    child.wait().unwrap();
    // Its plan is another campaign's (200 trials a cell): a fresh start, now that it is gone.
    ok(&run(&file, &dir, &["--fresh"]));
    let _ = std::fs::remove_dir_all(&dir);
}

// Deterministic messages: of several failing grid combinations, the first in grid order is
// named, on every invocation (the combinations are built in parallel).
#[test]
fn the_first_failing_combination_is_named_every_time() {
    let text_ = scenario(
        "",
        "[[campaign.axes]]\npath = \"flight.speed\"\nvalues = [237.5, 20.0, 30.0, 40.0]",
    );
    let file = write_file("ftc-integrity2", "speeds.toml", &text_);
    let first = text(&check(&file));
    assert!(
        first.contains("with flight.speed = 20: no trim at V = 20 m/s"),
        "{first}"
    );
    for _ in 0..3 {
        assert_eq!(text(&check(&file)), first);
    }
}

/// Every scenario under `configs/` (the one-shot inputs of other commands aside).
fn config_scenarios() -> Vec<PathBuf> {
    let mut out = vec![];
    for dir in ["thesis", "campaigns", "studies", "scenarios"] {
        let d = common::root().join("configs").join(dir);
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "toml") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

// Every example under configs/: check and run --dry-run print the same lines. Both read
// and write the shared calibration store, so a config's calibration is flown once, by its
// check (the store's entries give the same bits: `a_stored_calibration_flies_the_records_of_a_flown_one`).
#[test]
fn check_and_dry_run_agree_on_every_config() {
    let files = config_scenarios();
    assert!(files.len() > 20, "{files:?}");
    let cache = common::calibration_cache();
    let cache = cache.to_str().unwrap();
    let env = [("FTC_CALIBRATION_CACHE", cache)];
    let next = std::sync::atomic::AtomicUsize::new(0);
    // Two configs at a time: the serial parts of one (designs, trims) overlap the other's.
    let failures: Vec<String> = std::thread::scope(|s| {
        let worker = || {
            let mut failures = vec![];
            loop {
                let k = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                let Some(f) = files.get(k) else {
                    return failures;
                };
                let dir = fresh_dir("ftc-integrity2", &format!("configs-{k}"));
                let file = f.to_str().unwrap();
                let c = common::ftc_with_env(&["check", file], &env);
                let out = dir.to_str().unwrap();
                let d = common::ftc_with_env(&["run", file, "--out", out, "--dry-run"], &env);
                if text(&c) != text(&d) {
                    failures.push(format!(
                        "{}: check and --dry-run differ:\n{}\n---\n{}",
                        f.display(),
                        text(&c),
                        text(&d)
                    ));
                } else if !c.status.success() {
                    failures.push(format!("{}: {}", f.display(), text(&c)));
                } else if dir.exists() {
                    failures.push(format!("--dry-run created {}", dir.display()));
                }
            }
        };
        let a = s.spawn(worker);
        let mut failures = worker();
        failures.extend(a.join().unwrap());
        failures
    });
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

// A calibration stored by `check` is the one `run` flies with: the same records, byte for
// byte, as a run that flew it, and one entry in the store for the one calibration.
#[test]
fn a_stored_calibration_flies_the_records_of_a_flown_one() {
    let mut t = include_str!("../configs/studies/fdi_fault_free_theorem1.toml").to_string();
    for (from, to) in [
        ("trials_per_cell = 500", "trials_per_cell = 2"),
        ("flights = 1000", "flights = 4"),
        ("duration = 120.0", "duration = 6.0"),
    ] {
        assert!(t.contains(from), "{from}");
        t = t.replacen(from, to, 1);
    }
    let file = write_file("ftc-integrity2", "stored_calibration.toml", &t);
    let file_s = file.to_str().unwrap();
    let cache = fresh_dir("ftc-integrity2", "stored-calibration-cache");
    let cache_s = cache.to_str().unwrap();
    let (flown, stored) = (
        fresh_dir("ftc-integrity2", "calibration-flown"),
        fresh_dir("ftc-integrity2", "calibration-stored"),
    );
    ok(&run(&file, &flown, &[]));
    let c = ftc(&["check", file_s, "--calibration-cache", cache_s]);
    ok(&c);
    let entries: Vec<_> = std::fs::read_dir(&cache)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    assert_eq!(entries.len(), 1, "{entries:?}");
    assert!(entries[0].starts_with("calibration-"), "{entries:?}");
    // The environment variable names the same store.
    let env = [("FTC_CALIBRATION_CACHE", cache_s)];
    let out = stored.to_str().unwrap();
    let d = common::ftc_with_env(&["run", file_s, "--out", out, "--dry-run"], &env);
    assert_eq!(text(&c), text(&d));
    ok(&common::ftc_with_env(&["run", file_s, "--out", out], &env));
    let read = |dir: &Path, name: &str| std::fs::read_to_string(dir.join(name)).unwrap();
    assert!(
        read(&flown, "trials.jsonl") == read(&stored, "trials.jsonl"),
        "trials.jsonl differs with the stored calibration"
    );
    // The summary, the campaign's wall time aside (the calibration is in it).
    let record = |dir: &Path| {
        let mut v: serde_json::Value = serde_json::from_str(&read(dir, "summary.json")).unwrap();
        v["campaign"]["summary"]
            .as_object_mut()
            .unwrap()
            .remove("seconds");
        v
    };
    let (a, b) = (record(&flown), record(&stored));
    assert!(a.to_string().contains("peak_ratio_quantile"), "{a}");
    assert_eq!(a, b);
    assert_eq!(std::fs::read_dir(&cache).unwrap().count(), 1);
    for d in [&cache, &flown, &stored] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// `[campaign]` keys and tables the property test combines (each a class of the issue).
const KEYS: [&str; 8] = [
    "improper_switching_probability = 0.3",
    "switching_delay = 1.5",
    "initial_deviation = [0.01, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 5.0]",
    "judge = { stability = { window = 10.0 } }",
    "judge = { safety = { max_bank = 0.0 } }",
    "plant = \"linear_uncertain\"",
    "search = { budget = 4, population = 2 }",
    "rare_event = { budget = 30, per_level = 10, final_flights = 20 }",
];
const TABLES: [&str; 14] = [
    "[[campaign.axes]]\npath = \"flight.duration\"\nvalues = [6.0, 5.5]",
    "[[campaign.axes]]\npath = \"flight.duration\"\nvalues = [6.0, 4.0]",
    "[[campaign.axes]]\npath = \"plant\"\nvalues = [\"nonlinear_b747\", \"linear_uncertain\"]",
    "[[campaign.axes]]\npath = \"switching_delay\"\nvalues = [0.0, 2.0]",
    "[[campaign.axes]]\npath = \"judge.stability.window\"\nvalues = [5.0, 6.5]",
    "[[campaign.axes]]\npath = \"controller\"\nvalues = [\"elevator_50\"]",
    "[[campaign.axes]]\npath = \"flight.fault_time\"\nvalues = [1.0, 6.0]",
    "[[campaign.random]]\npath = \"detection_delay\"\nuniform = [0.0, 2.0]",
    "[[campaign.random]]\npath = \"x0.p\"\nuniform = [-1.79e308, 1.79e308]",
    "[[campaign.random]]\npath = \"x0.q\"\nnormal = [0.0, 0.001]",
    "[[campaign.random]]\npath = \"flight.fault_time\"\nuniform = [0.5, 2.0]",
    "[[campaign.random]]\npath = \"switching_delay\"\nchoice = [0.0, 1.0]",
    "[[analyses]]\nA = [[-1.0, 0.0], [0.0, 0.0]]\nE = [[1.0], [0.0]]\nF = [[1.0, 0.0]]",
    "[[analyses]]\nA = [[-1.0, 0.0], [0.0, -2.0]]\nE = [[1.0], [0.0]]\nF = [[1.0, 0.0]]",
];

/// What `ftc check` would print for `text_`, and what `ftc run --dry-run` would, in-process.
fn both(text_: &str, out: &Path) -> (Result<String, String>, Result<String, String>) {
    let file = write_file("ftc-integrity2", "prop.toml", text_);
    let c = ftc::check::check_file(&file)
        .map(|o| o.to_text())
        .map_err(|e| e.to_string());
    let d = ftc::check::dry_run_file(&file, out, None)
        .map(|o| o.to_text())
        .map_err(|e| e.to_string());
    (c, d)
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 24,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    // check and run --dry-run agree line for line; what check accepts, run flies.
    #[test]
    fn check_agrees_with_run_on_mutated_campaigns(
        keys in prop::collection::btree_set(0..KEYS.len(), 0..2),
        tables in prop::collection::btree_set(0..TABLES.len(), 0..3),
    ) {
        let keys: Vec<&str> = keys.into_iter().map(|k| KEYS[k]).collect();
        let tables: Vec<&str> = tables.into_iter().map(|t| TABLES[t]).collect();
        let text_ = scenario(&keys.join("\n"), &tables.join("\n\n"));
        let dir = fresh_dir("ftc-integrity2", "prop");
        let (c, d) = both(&text_, &dir);
        prop_assert_eq!(&c, &d, "{}", text_);
        if c.is_ok() {
            let file = write_file("ftc-integrity2", "prop.toml", &text_);
            let run = ftc::check::run_file(&file, &dir, None, false);
            prop_assert!(run.is_ok(), "check ok, run refused: {:?}\n{}", run.err().map(|e| e.to_string()), text_);
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
