//! No input file makes the scenario loader and validator panic.
//!
//! A property test mutates the real thesis scenarios (deleted lines, values of the wrong
//! type or out of range, garbage bytes, truncations, duplicated and swapped lines) and
//! feeds each document to `ftc::check::check_text`, the parse-and-check path `ftc run` and
//! `ftc check` share: the answer must be `Ok` or `Err`, never a panic. A second property
//! test changes numbers only, runs the designs and flies the simulations that pass the check
//! (`ftc::study::run_study`, `ftc::simulation::fly_checked`, short flights only), with the same demand. A deterministic test
//! replays the corpus in `tests/data/scenario_corpus/` (cases that once broke the loader
//! or show one error each), checking each file's expected outcome from its first line:
//! `# expect: ok` or `# expect-error: <text the error contains>`.

use proptest::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

const SEEDS: [&str; 13] = [
    include_str!("../configs/thesis/example2.toml"),
    include_str!("../configs/thesis/example3.toml"),
    include_str!("../configs/thesis/example4.toml"),
    include_str!("../configs/thesis/fig4_4.toml"),
    include_str!("../configs/thesis/appendix_b_identification.toml"),
    include_str!("../configs/thesis/fig3_4.toml"),
    include_str!("../configs/thesis/fig3_5.toml"),
    include_str!("../configs/thesis/fig4_2.toml"),
    include_str!("../configs/thesis/fig4_3.toml"),
    include_str!("../configs/thesis/fig5_5.toml"),
    include_str!("../configs/thesis/fig5_6.toml"),
    include_str!("../configs/thesis/fig5_7.toml"),
    include_str!("../configs/thesis/fig5_8.toml"),
];

/// Replacement values: wrong types, out of range, non-finite, huge, empty.
const VALUES: [&str; 22] = [
    "-1.0",
    "0",
    "-0.0",
    "1.4",
    "-1e-300",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "-inf",
    "18446744073709551615",
    "-9223372036854775808",
    "\"rudr\"",
    "\"\"",
    "true",
    "[]",
    "[[]]",
    "[1.0, \"a\"]",
    "[[1.0, 2.0], [3.0]]",
    "{}",
    "{ x = 1 }",
    "1979-05-27T07:32:00Z",
];

#[derive(Debug, Clone)]
enum Mutation {
    DeleteLine(usize),
    /// Replace the value of the n-th `key = value` line.
    ReplaceValue(usize, usize),
    Truncate(usize),
    InsertBytes(usize, Vec<u8>),
    DuplicateLine(usize),
    SwapLines(usize, usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<usize>().prop_map(Mutation::DeleteLine),
        (any::<usize>(), 0..VALUES.len()).prop_map(|(l, v)| Mutation::ReplaceValue(l, v)),
        any::<usize>().prop_map(Mutation::Truncate),
        (
            any::<usize>(),
            prop::collection::vec(
                prop_oneof![
                    any::<u8>(),
                    Just(b'['),
                    Just(b']'),
                    Just(b'"'),
                    Just(b'='),
                    Just(b'\n'),
                    Just(b'#'),
                    Just(0xC3),
                    Just(0xA9)
                ],
                1..8
            )
        )
            .prop_map(|(p, b)| Mutation::InsertBytes(p, b)),
        any::<usize>().prop_map(Mutation::DuplicateLine),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapLines(a, b)),
    ]
}

fn apply(text: &str, m: &Mutation) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let n = lines.len().max(1);
    match m {
        Mutation::DeleteLine(i) => {
            if !lines.is_empty() {
                lines.remove(i % n);
            }
        }
        Mutation::ReplaceValue(i, v) => {
            let assignments: Vec<usize> = (0..lines.len())
                .filter(|&k| {
                    let t = lines[k].trim_start();
                    !t.starts_with('#') && !t.starts_with('[') && t.contains('=')
                })
                .collect();
            if !assignments.is_empty() {
                let k = assignments[i % assignments.len()];
                let key = lines[k].split('=').next().unwrap_or("").to_owned();
                lines[k] = format!("{key}= {}", VALUES[*v]);
            }
        }
        Mutation::Truncate(p) => {
            let bytes = text.as_bytes();
            let cut = p % (bytes.len() + 1);
            return String::from_utf8_lossy(&bytes[..cut]).into_owned();
        }
        Mutation::InsertBytes(p, b) => {
            let mut bytes = text.as_bytes().to_vec();
            let at = p % (bytes.len() + 1);
            bytes.splice(at..at, b.iter().copied());
            return String::from_utf8_lossy(&bytes).into_owned();
        }
        Mutation::DuplicateLine(i) => {
            if !lines.is_empty() {
                let l = lines[i % n].clone();
                lines.insert(i % n, l);
            }
        }
        Mutation::SwapLines(a, b) => {
            if !lines.is_empty() {
                lines.swap(a % n, b % n);
            }
        }
    }
    let mut s = lines.join("\n");
    s.push('\n');
    s
}

/// Parses and checks `text` as `ftc check` would; `Err` if it panicked.
fn check_without_panic(text: &str, path: Option<&Path>) -> Result<Result<String, String>, String> {
    catch_unwind(AssertUnwindSafe(|| {
        ftc::check::check_text(text, path)
            .map(|o| o.to_text())
            .map_err(|e| e.to_string())
    }))
    .map_err(|p| {
        p.downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "panic".into())
    })
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 6000,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn no_mutated_scenario_makes_the_loader_panic(
        seed in 0..SEEDS.len(),
        mutations in prop::collection::vec(mutation(), 1..4),
    ) {
        let mut text = SEEDS[seed].to_owned();
        for m in &mutations {
            text = apply(&text, m);
        }
        // The thesis scenarios name no model file, so no path is needed.
        let outcome = check_without_panic(&text, None);
        prop_assert!(outcome.is_ok(), "panic: {:?}\n--- document ---\n{}", outcome, text);
        if let Ok(Err(e)) = outcome {
            prop_assert!(!e.trim().is_empty(), "an empty error message");
            prop_assert_eq!(e.trim_end().lines().count(), 1, "one line: {}", e);
        }
    }
}

#[test]
fn every_thesis_scenario_checks_ok() {
    for (i, text) in SEEDS.iter().enumerate() {
        let outcome = check_without_panic(text, None).expect("no panic");
        assert!(outcome.is_ok(), "seed {i}: {outcome:?}");
    }
}

#[test]
fn the_corpus_replays_with_its_expected_outcomes() {
    let dir = root().join("tests/data/scenario_corpus");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("corpus directory")
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(files.len() >= 10, "corpus has {} files", files.len());
    for file in files {
        let bytes = std::fs::read(&file).unwrap();
        let text = String::from_utf8_lossy(&bytes);
        let first = text.lines().next().unwrap_or("").to_owned();
        // The file itself, as `ftc check FILE` reads it (invalid UTF-8 included).
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            ftc::check::check_file(&file)
                .map(|o| o.to_text())
                .map_err(|e| e.to_string())
        }))
        .unwrap_or_else(|_| panic!("{}: the loader panicked", file.display()));
        if let Some(expected) = first.strip_prefix("# expect-error: ") {
            let e = outcome.expect_err(&format!("{}: expected an error", file.display()));
            assert!(
                e.contains(expected.trim()),
                "{}: error `{e}` does not contain `{}`",
                file.display(),
                expected.trim()
            );
            assert_eq!(e.trim_end().lines().count(), 1, "one line: {e}");
        } else if first.starts_with("# expect: ok") {
            assert!(outcome.is_ok(), "{}: {outcome:?}", file.display());
        } else if first.starts_with("# expect: any") {
            // Binary garbage: any answer but a panic.
        } else {
            panic!(
                "{}: first line must say `# expect: ok`, `# expect: any` or `# expect-error: ...`",
                file.display()
            );
        }
    }
}

/// Numbers for the flight test: edge cases and plausible-but-wrong magnitudes.
const NUMBERS: [&str; 16] = [
    "-1.0", "0", "-0.0", "1.4", "-1e-300", "1e308", "nan", "inf", "0.5", "2.0", "100.0", "1e-3",
    "1e-9", "1e9", "7", "0.011",
];

/// Replaces the n-th number-valued `key = value` line's value by `value`.
fn replace_number(text: &str, n: usize, value: &str) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let numeric: Vec<usize> = (0..lines.len())
        .filter(|&k| {
            let t = lines[k].trim_start();
            !t.starts_with('#')
                && t.split_once('=').is_some_and(|(_, v)| {
                    v.split('#')
                        .next()
                        .unwrap_or("")
                        .trim()
                        .parse::<f64>()
                        .is_ok()
                })
        })
        .collect();
    if let Some(&k) = numeric.get(n % numeric.len().max(1)) {
        let key = lines[k].split('=').next().unwrap_or("").to_owned();
        lines[k] = format!("{key}= {value}");
    }
    let mut s = lines.join("\n");
    s.push('\n');
    s
}

/// Runs the designs and flies the simulation of a mutated scenario that passed the check
/// (short flights only, to bound the time): they must answer `Ok` or `Err` too.
fn fly_without_panic(text: &str) -> Result<(), String> {
    catch_unwind(AssertUnwindSafe(|| {
        let Ok(parsed) = ftc::check::parse_text(text, None) else {
            return;
        };
        // Designs and listed-model identifications are quick: run them too (not the
        // envelope, which trims the aircraft on a grid).
        if let Some(study) = parsed.study.clone() {
            let envelope = study
                .identification
                .as_ref()
                .is_some_and(|i| i.envelope.is_some());
            if !envelope {
                if let Ok(checked) = ftc::study::check_study(&study) {
                    let dir = std::env::temp_dir().join(format!("ftc-fuzz-{}", std::process::id()));
                    let _ = ftc::study::run_study(&checked, &dir);
                }
            }
        }
        let Some(s) = parsed.simulation else {
            return;
        };
        let Ok(checked) = ftc::simulation::check_scenario(s) else {
            return;
        };
        let sim = &checked.scenario.spec.simulation;
        let steps = sim.duration / sim.dt * checked.scenario.spec.runs.len().max(1) as f64;
        if steps <= 1e5 {
            let _ = ftc::simulation::fly_checked(checked);
        }
    }))
    .map_err(|p| {
        p.downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "panic".into())
    })
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 200,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn no_checked_scenario_makes_the_designs_or_the_flight_panic(
        seed in 0..9usize,
        edits in prop::collection::vec((any::<usize>(), 0..NUMBERS.len()), 1..3),
    ) {
        // Numbers only, so that most documents parse, pass or fail the check, and fly.
        let mut text = SEEDS[seed].to_owned();
        for (line, value) in edits {
            text = replace_number(&text, line, NUMBERS[value]);
        }
        let outcome = fly_without_panic(&text);
        prop_assert!(outcome.is_ok(), "panic: {:?}\n--- document ---\n{}", outcome, text);
    }
}

// How a scenario's sections are split into studies, and what a misplaced or misspelled
// section is told.
mod sections {
    use ftc::scenario::Scenario;

    const MINIMAL: &str = r#"
[scenario]
name = "t"
[controllers]
bank = [{ name = "nominal", method = "lqr" }]
[fdi]
alpha = 10.0
channels = ["rudder"]
thresholds = [0.003]
[simulation]
dt = 0.01
duration = 1.0
"#;

    #[test]
    fn a_minimal_scenario_parses_with_defaults() {
        let s = Scenario::from_toml_str(MINIMAL).unwrap();
        let flight = s.into_parts().unwrap().simulation.unwrap();
        assert_eq!(flight.spec.controllers.bank.len(), 1);
        assert_eq!(flight.spec.simulation.record_every, 1);
        assert!(flight.spec.runs.is_empty());
    }

    #[test]
    fn sections_without_their_study_are_named_with_what_to_add() {
        let no_sim = MINIMAL.replace("[simulation]\ndt = 0.01\nduration = 1.0\n", "");
        let e = Scenario::from_toml_str(&no_sim)
            .unwrap()
            .into_parts()
            .unwrap_err()
            .to_string();
        assert_eq!(
                e,
                "[controllers] belongs to a flight simulation: add [simulation] (dt, duration) or remove [controllers]"
            );
        let e = Scenario::from_toml_str("[scenario]\nname = \"t\"\n[report]\nconfidence = 0.9\n")
            .unwrap()
            .into_parts()
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "[report] belongs to a campaign: add [campaign] or remove [report]"
        );
        let e = Scenario::from_toml_str(
                "[scenario]\nname = \"t\"\n[identification]\nmodels = [{ A = [[1.0]] }]\n[uncertainty]\npolytope = \"identification\"\n",
            )
            .unwrap()
            .into_parts()
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "[uncertainty] belongs to the designs: add [[designs]] or remove [uncertainty]"
        );
        let e = Scenario::from_toml_str("[scenario]\nname = \"t\"\n")
            .unwrap()
            .into_parts()
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("nothing to run"), "{e}");
        let no_fdi = MINIMAL.replace(
            "[fdi]\nalpha = 10.0\nchannels = [\"rudder\"]\nthresholds = [0.003]\n",
            "",
        );
        let e = Scenario::from_toml_str(&no_fdi)
            .unwrap()
            .into_parts()
            .unwrap_err()
            .to_string();
        assert_eq!(
                e,
                "[simulation] flies a bank of controllers with fault detection: it needs [fdi] (alpha, channels, thresholds) too"
            );
    }

    #[test]
    fn unknown_keys_are_named_with_their_path_and_line() {
        let text = MINIMAL.replace("duration = 1.0", "duration = 1.0\ndurration = 2.0");
        let e = Scenario::from_toml_str(&text).unwrap_err();
        assert!(
            e.starts_with("simulation.durration: unknown field `durration`"),
            "{e}"
        );
        assert!(e.contains("line 13"), "{e}");
        let text = format!("{MINIMAL}[[faults]]\nactuator = \"rudder\"\nstart_time = 1.0\nkind = \"stuck\"\n[[faults]]\nactuator = \"rudder\"\nstart = 2.0\n");
        let e = Scenario::from_toml_str(&text).unwrap_err();
        assert!(
            e.starts_with("faults[1].start: unknown field `start`"),
            "{e}"
        );
    }
}
