//! What every end-to-end test of the `ftc` binary needs: run it from the repository root,
//! and a fresh temporary directory per test.

#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The calibration store the heavy tests share (`--calibration-cache`): every test binary of
/// one build writes and reads the same one, and ftc reads back only entries of its own
/// build, so a calibration that `integrity` flew is not flown again by `doc_commands`.
pub fn calibration_cache() -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("ftc-calibration-cache")
}

/// `ftc ARGS` from the repository root, with extra environment variables.
pub fn ftc_with_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_ftc"));
    cmd.args(args).current_dir(root());
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().expect("run ftc")
}

pub fn ftc(args: &[&str]) -> Output {
    ftc_with_env(args, &[])
}

/// `ftc run FILE --out OUT EXTRA...`, not checked.
pub fn run(file: &std::path::Path, out: &std::path::Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    ftc(&args)
}

/// An empty directory under the system temp dir, unique to this process and `name`.
pub fn fresh_dir(prefix: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("{prefix}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// `ftc run SCENARIO --out DIR`, checked to succeed.
pub fn run_scenario(scenario: &str, dir: &std::path::Path) -> Output {
    let out = ftc(&["run", scenario, "--out", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "ftc run {scenario} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The one JSON document `ftc --json` printed, after checking that it succeeded.
pub fn json(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "ftc failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON document on stdout")
}

/// stderr, checked to be the one line an error is.
pub fn stderr_line(out: &Output) -> String {
    let text = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(
        text.trim_end().lines().count(),
        1,
        "one line on stderr: {text}"
    );
    text
}

/// Writes `text` to `name` in a per-process temporary directory named after `prefix`.
pub fn write_file(prefix: &str, name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("{prefix}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join(name);
    std::fs::write(&file, text).unwrap();
    file
}
