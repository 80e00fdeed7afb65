//! End-to-end tests of campaign scenarios: `ftc run` on a `[campaign]` file gives the same
//! bytes with one thread, two threads, and three shards run as separate processes and joined
//! by `ftc merge`; a killed run resumes without losing or redoing a finished trial.

use crate::common;

use common::{fresh_dir, ftc, ftc_with_env};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// A reduced Figure 5.7 without its `[[analyses]]`: 2 fault levels x 2 controllers x
/// `trials` flights of `duration` s.
fn scenario(dir: &Path, trials: u64, duration: f64) -> PathBuf {
    let text = std::fs::read_to_string(common::root().join("configs/thesis/fig5_7.toml")).unwrap();
    let text = &text[..text.find("[[analyses]]").expect("fig5_7 has [[analyses]]")];
    let text = text
        .replace(
            "values = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]",
            "values = [0.0, 1.0]",
        )
        .replace(
            r#"values = ["nominal", "elevator_10", "elevator_20", "elevator_30", "elevator_40", "elevator_50",
          "elevator_60", "elevator_70", "elevator_80", "elevator_90", "elevator_100"]"#,
            r#"values = ["nominal", "elevator_100"]"#,
        )
        .replace(
            "controller_levels = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]",
            "controller_levels = [1.0]",
        )
        .replace(
            "trials_per_cell = 50",
            &format!("trials_per_cell = {trials}"),
        )
        .replace("duration = 120.0", &format!("duration = {duration:.1}"))
        .replace("dt = 0.01", "dt = 0.02")
        .replace("switching_delay = 0.0", "switching_delay = 2.0");
    assert!(
        text.contains("values = [0.0, 1.0]")
            && text.contains(r#"values = ["nominal", "elevator_100"]"#)
            && text.contains("dt = 0.02")
    );
    std::fs::create_dir_all(dir).unwrap();
    let path = dir.join("small.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn run_ok(args: &[&str], env: &[(&str, &str)]) -> String {
    let out = ftc_with_env(args, env);
    assert!(
        out.status.success(),
        "ftc {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// The robustness profile, as `summary.json` (the scenario's summary) and `campaign.json`
/// (montecarlo's own record of the campaign) both give it.
fn profile(dir: &Path) -> Value {
    let read = |name: &str| -> Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join(name)).unwrap()).unwrap()
    };
    let summary = read("summary.json");
    let campaign = read("campaign.json");
    assert_eq!(summary["studies"], serde_json::json!(["campaign"]));
    let profile = summary["campaign"]["summary"]["profile"].clone();
    assert_eq!(profile, campaign["profile"]);
    assert!(dir.join("index.html").exists());
    profile
}

fn same_file(a: &Path, b: &Path) {
    let (x, y) = (std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
    assert!(
        x == y,
        "{} and {} differ ({} vs {} bytes)",
        a.display(),
        b.display(),
        x.len(),
        y.len()
    );
}

#[test]
fn threads_and_shards_give_the_same_bytes() {
    let base = fresh_dir("ftc-campaign", "bytes");
    let file = scenario(&base, 4, 12.0);
    let file = file.to_str().unwrap();
    let one = base.join("one");
    let two = base.join("two");
    let text = run_ok(
        &["run", file, "--out", one.to_str().unwrap()],
        &[("RAYON_NUM_THREADS", "1")],
    );
    assert!(text.contains("16 of 16 flights"), "{text}");
    run_ok(
        &["run", file, "--out", two.to_str().unwrap(), "--json"],
        &[("RAYON_NUM_THREADS", "2")],
    );
    same_file(&one.join("trials.jsonl"), &two.join("trials.jsonl"));
    assert_eq!(profile(&one), profile(&two));
    assert_eq!(profile(&one).as_array().unwrap().len(), 4);
    for name in ["profile.svg", "profile.png", "plan.json"] {
        assert!(one.join(name).exists(), "{name} missing");
    }

    let mut shard_dirs = vec![];
    for i in 1..=3 {
        let d = base.join(format!("shard{i}"));
        run_ok(
            &[
                "run",
                file,
                "--out",
                d.to_str().unwrap(),
                "--shard",
                &format!("{i}/3"),
            ],
            &[],
        );
        shard_dirs.push(d);
    }
    let merged = base.join("merged");
    let mut args = vec!["merge", file, "--out", merged.to_str().unwrap()];
    args.extend(shard_dirs.iter().map(|d| d.to_str().unwrap()));
    run_ok(&args, &[]);
    same_file(&one.join("trials.jsonl"), &merged.join("trials.jsonl"));
    assert_eq!(profile(&one), profile(&merged));

    // Two shards of three are not the campaign: the merge says how much is missing.
    let out = ftc(&[
        "merge",
        file,
        "--out",
        base.join("partial").to_str().unwrap(),
        shard_dirs[0].to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("merge is missing 10 of 16 trials"), "{err}");
    let out = ftc(&[
        "run",
        file,
        "--out",
        base.join("bad").to_str().unwrap(),
        "--shard",
        "4/3",
    ]);
    assert!(String::from_utf8_lossy(&out.stderr)
        .contains("shard `4/3` is not of the form i/n with 1 <= i <= n"));
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn a_killed_run_resumes_where_it_stopped() {
    let base = fresh_dir("ftc-campaign", "resume");
    let file = scenario(&base, 40, 30.0);
    let file = file.to_str().unwrap();
    let reference = base.join("reference");
    run_ok(&["run", file, "--out", reference.to_str().unwrap()], &[]);
    let total = std::fs::read_to_string(reference.join("trials.jsonl"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(total, 160);

    let dir = base.join("killed");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_ftc"))
        .args(["run", file, "--out", dir.to_str().unwrap()])
        .current_dir(common::root())
        .env("RAYON_NUM_THREADS", "1")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let trials = dir.join("trials.jsonl");
    let started = Instant::now();
    loop {
        let lines = std::fs::read_to_string(&trials).map_or(0, |t| t.lines().count());
        if lines >= 10 || started.elapsed() > Duration::from_secs(120) {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let finished = std::fs::read_to_string(&trials).unwrap().lines().count();
    assert!(
        finished >= 10 && finished < total,
        "killed after {finished} of {total} trials"
    );
    let text = run_ok(&["run", file, "--out", dir.to_str().unwrap()], &[]);
    assert!(text.contains("160 of 160 flights"), "{text}");
    same_file(&reference.join("trials.jsonl"), &trials);
    assert_eq!(profile(&reference), profile(&dir));
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn the_single_flight_figures_are_written() {
    let dir = fresh_dir("ftc-campaign", "flights");
    let out = run_ok(
        &[
            "run",
            "configs/thesis/fig5_5.toml",
            "--out",
            dir.to_str().unwrap(),
            "--json",
        ],
        &[],
    );
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["campaign"]["flights"].as_array().unwrap().len(), 2);
    assert!(v["campaign"].get("summary").is_none());
    for name in ["fig5_5_states.png", "fig5_5_derivatives.svg"] {
        assert!(dir.join(name).exists(), "{name} missing");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_search_reports_its_worst_case_and_the_worst_case_file_flies_it_again() {
    let base = fresh_dir("ftc-campaign", "search");
    let file = scenario(&base, 4, 12.0);
    let text = std::fs::read_to_string(&file).unwrap().replace(
        "improper_switching_probability = 0.0",
        "improper_switching_probability = 0.0\nsearch = { budget = 24, method = \"cem\", seed = 3, population = 8 }",
    );
    std::fs::write(&file, text).unwrap();
    let out = base.join("out");
    let text = run_ok(
        &[
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        &[],
    );
    assert!(
        text.contains("worst-case search (cem, 24 flights)"),
        "{text}"
    );
    let read = |p: PathBuf| -> Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let summary = read(out.join("summary.json"));
    let search = &summary["campaign"]["search"];
    let worst = search["worst"]["margin"].as_f64().unwrap();
    assert_eq!(search["flights"], 24);
    assert_eq!(search["generations"], 3);
    // The first generation flies the cell's worst Monte Carlo trial again, on its own
    // stream: the search can only go lower, and that trial is the profile's worst.
    let cell = summary["campaign"]["summary"]["profile"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["fault"] == search["fault"] && c["controller"] == search["controller"])
        .unwrap()
        .clone();
    let mc = search["monte_carlo_worst_margin"].as_f64().unwrap();
    assert_eq!(cell["worst_margin"].as_f64().unwrap(), mc);
    assert_eq!(cell["worst_margin_trial"], search["stream"]);
    assert!(worst <= mc, "search {worst} above Monte Carlo {mc}");
    let progress = search["progress"].as_array().unwrap();
    assert_eq!(progress.len(), 3);
    assert_eq!(progress[2][1].as_f64().unwrap(), worst);
    // Every drawn value is reported, with the indicator the margin's sign says.
    let params = search["worst"]["parameters"].as_object().unwrap();
    for k in [
        "x0.p",
        "x0.V_TAS",
        "x0.h",
        "detection_delay",
        "switch_time",
        "improper",
    ] {
        assert!(params.contains_key(k), "{k} missing from {params:?}");
    }
    assert_eq!(search["worst"]["indicator"] == 1, worst >= 0.0);

    // The worst case, flown on its own.
    assert_eq!(search["worst"]["scenario"], "worst_case.toml");
    let replay = base.join("replay");
    let text = run_ok(
        &[
            "run",
            out.join("worst_case.toml").to_str().unwrap(),
            "--out",
            replay.to_str().unwrap(),
        ],
        &[],
    );
    assert!(text.contains("1 of 1 flights"), "{text}");
    let again = read(replay.join("summary.json"));
    let m = again["campaign"]["margin"].as_f64().unwrap();
    assert!((m - worst).abs() <= 1e-9, "replayed {m}, searched {worst}");
    let record: Value = serde_json::from_str(
        std::fs::read_to_string(replay.join("trials.jsonl"))
            .unwrap()
            .lines()
            .next()
            .unwrap(),
    )
    .unwrap();
    assert_eq!(record["drawn"].as_object().unwrap(), params);
    // With its time histories.
    let files = again["files"].as_array().unwrap();
    for f in files.iter().filter_map(|f| f.as_str()) {
        assert!(
            replay.join(f).exists() || f == "summary.json" || f == "index.html",
            "{f}"
        );
    }
    assert!(
        files
            .iter()
            .any(|f| f.as_str().unwrap().ends_with("_worst_case_states.png")),
        "{files:?}"
    );
}

#[test]
fn limits_without_a_scale_for_the_margin_are_refused_by_check() {
    let base = fresh_dir("ftc-campaign", "limits");
    let file = scenario(&base, 2, 12.0);
    let mut text = std::fs::read_to_string(&file).unwrap();
    text.push_str(
        "\n[campaign.judge.safety]\nmax_bank = 0.0\nmin_pitch = -0.26\nmax_pitch = 0.43\nmax_alpha = 0.24\nmin_load_factor = 0.0\nmax_load_factor = 2.5\nmax_altitude_loss = 300.0\n",
    );
    std::fs::write(&file, text).unwrap();
    let out = ftc(&["check", file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("campaign.judge: safety.max_bank = 0: the safe set needs finite limits with a positive scale"),
        "{err}"
    );
}

#[test]
fn a_rare_event_estimate_is_checked_run_and_reported() {
    let base = fresh_dir("ftc-campaign", "rare");
    let file = scenario(&base, 3, 12.0);
    let with = |rare: &str| {
        let text = std::fs::read_to_string(&file).unwrap().replace(
            "improper_switching_probability = 0.0",
            &format!("improper_switching_probability = 0.0\nrare_event = {rare}"),
        );
        let path = base.join("rare.toml");
        std::fs::write(&path, text).unwrap();
        path
    };
    // Bad keys are refused by check, with the key path and the numbers.
    for (rare, message) in [
        (
            "{ budget = 10, seed = 3 }",
            "campaign.rare_event.budget = 10: fewer flights than the final sample needs (final_flights)",
        ),
        (
            "{ budget = 100, method = \"subset\" }",
            "campaign.rare_event.method = subset: the only method is `cem_is`",
        ),
        (
            "{ budget = 2000, fault = 0.5, controller = \"nominal\" }",
            "fault 0.5 with `nominal` is not a cell of this campaign",
        ),
        (
            "{ budget = 100, final_flights = 40, rho = 0.7 }",
            "campaign.rare_event.rho = 0.7: must be in (0, 0.5)",
        ),
    ] {
        let path = with(rare);
        let out = ftc(&["check", path.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(1), "{rare}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(message), "{rare}: {err}");
    }
    // One named cell, 30 flights: 2 levels of 10 at most, the rest in the final sample.
    let path = with(
        "{ budget = 30, seed = 1, per_level = 10, final_flights = 10, fault = 1.0, controller = \"nominal\" }",
    );
    let out = base.join("out");
    let text = run_ok(
        &[
            "run",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        &[],
    );
    assert!(
        text.contains("rare-event estimate (cem_is, 30 flights) fault 100 %, nominal"),
        "{text}"
    );
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let r = &summary["campaign"]["rare_event"];
    assert_eq!(r["flights"], 30);
    let cell = &r["cells"][0];
    assert_eq!(cell["controller"], "nominal");
    assert_eq!(cell["monte_carlo_flights"], 3);
    let e = &cell["estimate"];
    assert_eq!(e["flights"], 30);
    let (p, lo, hi) = (
        e["probability"].as_f64().unwrap(),
        e["interval"][0].as_f64().unwrap(),
        e["interval"][1].as_f64().unwrap(),
    );
    assert!(lo <= p && p <= hi && (0.0..=1.0).contains(&hi), "{e}");
    assert!(["reached", "levels_exhausted", "no_failure"].contains(&e["status"].as_str().unwrap()));
    assert!(out.join("margins.png").exists());
    // The estimate's figure, a PNG of the declared size.
    let png = std::fs::read(out.join("rare_event.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 1000);
    assert!(out.join("rare_event.svg").exists());
    // The same seed, the same estimate (the flights of a level run in parallel).
    let again = base.join("again");
    run_ok(
        &[
            "run",
            path.to_str().unwrap(),
            "--out",
            again.to_str().unwrap(),
        ],
        &[("RAYON_NUM_THREADS", "1")],
    );
    let s2: Value =
        serde_json::from_str(&std::fs::read_to_string(again.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(s2["campaign"]["rare_event"]["cells"][0]["estimate"], *e);
}
