//! The commands the documentation shows are run as a new user would run them, so that the
//! docs cannot go stale.
//!
//! Every `ftc ...` and `cargo run --release -- ...` line of a ```` ```sh ```` or
//! ```` ```console ```` block in README.md and docs/*.md is run with the `ftc` binary (paths
//! under `out/` and `results/` go to a temporary directory) and must succeed. In a
//! ```` ```console ```` block the lines after `$ ftc ...` are its output: each must appear, in
//! order, in what the command prints (a `...` line stands for any lines), with every number
//! compared at the precision the doc prints it. Lines that need a shell (`$VAR`, globs, pipes,
//! continuations), files the doc only describes (`bad.toml`), and `--example` runs (the test
//! suite runs the examples) are not run.
//!
//! The long commands (the full Chapter 5 campaigns, the envelope identification, the 38-parameter
//! robust margin, Theorem 6) run in `doc_commands_that_take_minutes`, an ignored test that
//! `./run test` runs in release; of those, an `ftc run` whose output no doc quotes is planned
//! with `--dry-run` instead of flown ([`plan_only_the_unquoted_runs`]).

use crate::common;

use common::root;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A command of the docs and what they say it prints.
struct DocCommand {
    origin: String,
    args: Vec<String>,
    expected: Vec<String>,
}

/// Substrings of the commands that take minutes in the dev profile.
const HEAVY: &[&str] = &[
    "fig5_7",
    "fig5_8",
    "appendix_b_identification",
    "b747_theorem5_rudder",
    "guaranteed-cost",
    "identified",
    "configs/studies/",
    "out/rudder_hard_over",
    "out/elevator_jam",
    "out/stabilizer_runaway",
    "out/engines_out_left",
    "out/frozen_roll_rate",
];

fn doc_files() -> Vec<PathBuf> {
    let mut files = vec![root().join("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root().join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    docs.sort();
    files.extend(docs);
    files
}

/// The ftc arguments of a documented command line, or None when it is not one to run here.
fn ftc_args(line: &str) -> Option<Vec<String>> {
    let line = line.split("  #").next().unwrap_or(line).trim();
    let rest = line
        .strip_prefix("cargo run --release -- ")
        .or_else(|| line.strip_prefix("ftc "))?;
    if rest.ends_with('\\')
        || ["$", "*", "|", ">", "--example"]
            .iter()
            .any(|c| rest.contains(c))
    {
        return None;
    }
    Some(rest.split_whitespace().map(String::from).collect())
}

fn doc_commands() -> Vec<DocCommand> {
    let mut out = vec![];
    for file in doc_files() {
        let text = std::fs::read_to_string(&file).unwrap();
        let name = file.strip_prefix(root()).unwrap().display().to_string();
        let mut block: Option<&str> = None;
        for (i, line) in text.lines().enumerate() {
            let origin = format!("{name}:{}", i + 1);
            if let Some(lang) = line.strip_prefix("```") {
                block = match block {
                    Some(_) => None,
                    None => Some(if lang == "sh" || lang == "console" {
                        lang
                    } else {
                        ""
                    }),
                };
                continue;
            }
            match block {
                Some("sh") => {
                    if let Some(args) = ftc_args(line) {
                        out.push(DocCommand {
                            origin,
                            args,
                            expected: vec![],
                        });
                    }
                }
                Some("console") => {
                    if let Some(cmd) = line.strip_prefix("$ ") {
                        match ftc_args(cmd) {
                            Some(args) => out.push(DocCommand {
                                origin,
                                args,
                                expected: vec![],
                            }),
                            // Output of a command not run here belongs to nobody.
                            None => out.push(DocCommand {
                                origin,
                                args: vec![],
                                expected: vec![],
                            }),
                        }
                    } else if let Some(last) = out.last_mut() {
                        last.expected.push(line.to_owned());
                    }
                }
                _ => {}
            }
        }
    }
    out.retain(|c| !c.args.is_empty());
    out
}

/// The argument with `out/...` and `results/...` moved under `tmp`.
fn relocate(arg: &str, tmp: &Path) -> String {
    if arg.starts_with("out/") || arg.starts_with("results/") {
        tmp.join(arg).display().to_string()
    } else {
        arg.to_owned()
    }
}

/// Words of a line, numbers as numbers with the count of decimals the doc printed.
#[derive(Debug)]
enum Token {
    Number(f64, f64),
    Word(String),
}

fn tokens(line: &str) -> Vec<Token> {
    line.split(|c: char| c.is_whitespace() || ",()[]=:".contains(c))
        .filter(|w| !w.is_empty())
        .map(|w| match w.parse::<f64>() {
            Ok(v) if w.chars().any(|c| c.is_ascii_digit()) => {
                // Half a unit of the last printed digit (of the mantissa when in e-form).
                let mantissa = w.split(['e', 'E']).next().unwrap_or(w);
                let decimals = mantissa.split('.').nth(1).map_or(0, str::len) as i32;
                let exponent = w
                    .split(['e', 'E'])
                    .nth(1)
                    .and_then(|e| e.parse::<i32>().ok())
                    .unwrap_or(0);
                Token::Number(v, 0.5 * 10f64.powi(exponent - decimals))
            }
            _ => Token::Word(w.to_owned()),
        })
        .collect()
}

fn line_matches(expected: &str, actual: &str) -> bool {
    let (e, a) = (tokens(expected), tokens(actual));
    e.len() == a.len()
        && e.iter().zip(&a).all(|(e, a)| match (e, a) {
            (Token::Number(x, half_unit), Token::Number(y, _)) => {
                (x - y).abs() <= half_unit * (1.0 + 1e-9)
            }
            (Token::Word(x), Token::Word(y)) => x == y,
            _ => false,
        })
}

/// Runs every command of `commands`; returns the failures, each with where the doc has it.
/// With `cache`, every command reads and writes that calibration store (the heavy commands
/// read back the calibrations `integrity` flew: the same bits).
fn run_all(commands: &[DocCommand], tmp: &Path, cache: Option<&Path>) -> Vec<String> {
    let mut failures = vec![];
    let mut ran: std::collections::HashMap<Vec<String>, (bool, String, String)> =
        std::collections::HashMap::new();
    for c in commands {
        let args: Vec<String> = c.args.iter().map(|a| relocate(a, tmp)).collect();
        // A file the doc only describes (`bad.toml`, no directory) or that an earlier
        // command of the doc makes with a tool outside this repository (under `out/`) is not
        // there to run on. Any other missing file is a stale path and fails below.
        let described_only = |a: &str| {
            a.ends_with(".toml")
                && !Path::new(a).exists()
                && (!a.contains('/') || Path::new(a).starts_with(tmp))
        };
        if args.iter().any(|a| described_only(a)) {
            continue;
        }
        // Two docs that show the same command (the same `--out` too) see one run: ftc is
        // deterministic, and its second run would only write the same files again.
        let (success, status, printed) = ran.entry(args.clone()).or_insert_with(|| {
            let mut command = Command::new(env!("CARGO_BIN_EXE_ftc"));
            command.args(&args).current_dir(root());
            if let Some(cache) = cache {
                command.env("FTC_CALIBRATION_CACHE", cache);
            }
            let output = command.output().expect("run ftc");
            let printed = format!(
                "{}{}",
                String::from_utf8_lossy(&output.stdout),
                String::from_utf8_lossy(&output.stderr)
            )
            .replace(&format!("{}/", tmp.display()), "");
            (output.status.success(), output.status.to_string(), printed)
        });
        let expects_error = c.expected.iter().any(|l| l.starts_with("error:"));
        if *success == expects_error {
            failures.push(format!(
                "{}: `ftc {}` exited with {}: {}",
                c.origin,
                c.args.join(" "),
                status,
                printed.lines().last().unwrap_or_default()
            ));
            continue;
        }
        let mut lines = printed.lines();
        for expected in c.expected.iter().filter(|l| l.trim() != "...") {
            if !lines.any(|a| line_matches(expected, a)) {
                failures.push(format!(
                    "{}: `ftc {}` did not print `{expected}` (in order)",
                    c.origin,
                    c.args.join(" ")
                ));
                break;
            }
        }
    }
    failures
}

/// The heavy `ftc run`s the docs show without output (a `sh` block: nothing to compare)
/// are planned with `--dry-run`, which reads, checks and plans everything the run would
/// (the file, its designs, its calibration, the output directory) and flies nothing: the
/// docs cannot go stale, and the suite does not fly a 6050-flight campaign whose result no
/// test reads. A run whose output another doc quotes, whose `--out` a later command reads
/// (`ftc merge`), or that is one shard of several, is flown in full.
fn plan_only_the_unquoted_runs(commands: &mut [DocCommand]) {
    for k in 0..commands.len() {
        let c = &commands[k];
        if !c.expected.is_empty()
            || c.args.first().map(String::as_str) != Some("run")
            || c.args.iter().any(|a| a == "--shard" || a == "--dry-run")
        {
            continue;
        }
        let Some(out) = c
            .args
            .iter()
            .position(|a| a == "--out")
            .and_then(|i| c.args.get(i + 1))
        else {
            continue;
        };
        let quoted = commands
            .iter()
            .any(|o| o.args == c.args && !o.expected.is_empty());
        let read_later = commands[k + 1..]
            .iter()
            .filter(|o| o.args != c.args)
            .any(|o| {
                o.args
                    .iter()
                    .any(|a| a == out || a.starts_with(&format!("{out}/")))
            });
        if !quoted && !read_later {
            commands[k].args.push("--dry-run".into());
        }
    }
}

fn check(heavy: bool) {
    let mut commands: Vec<DocCommand> = doc_commands()
        .into_iter()
        .filter(|c| HEAVY.iter().any(|h| c.args.iter().any(|a| a.contains(h))) == heavy)
        .collect();
    if heavy {
        plan_only_the_unquoted_runs(&mut commands);
    }
    assert!(!commands.is_empty());
    let tmp = common::fresh_dir("doc-commands", if heavy { "heavy" } else { "light" });
    std::fs::create_dir_all(&tmp).unwrap();
    let cache = heavy.then(common::calibration_cache);
    let failures = run_all(&commands, &tmp, cache.as_deref());
    let _ = std::fs::remove_dir_all(&tmp);
    assert!(
        failures.is_empty(),
        "{} of {} documented commands do not do what the docs say:\n{}",
        failures.len(),
        commands.len(),
        failures.join("\n")
    );
}

#[test]
fn documented_commands_run_and_print_what_the_docs_quote() {
    check(false);
}

#[test]
#[ignore = "heavy: the full campaigns and the long designs; ./run test runs it in release"]
fn doc_commands_that_take_minutes() {
    check(true);
}

#[test]
fn numbers_are_compared_at_the_printed_precision() {
    assert!(line_matches(
        "cost bound: 4.944e3",
        "cost bound: 4.9443514e3"
    ));
    assert!(!line_matches("cost bound: 4.944e3", "cost bound: 4.9456e3"));
    assert!(line_matches("t = 0.05 s", "t = 0.0549 s"));
    assert!(!line_matches("t = 0.05 s", "t = 0.056 s"));
    assert!(!line_matches(
        "ok: fig3_4 (simulation)",
        "ok: fig3_4 (campaign)"
    ));
}
