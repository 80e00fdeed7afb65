//! End-to-end test of `ftc reproduce --quick`: every thesis scenario runs into its own
//! directory, and `index.md` and `index.html` show each one's thesis reference, what the
//! thesis reports beside this run's key numbers, and its plots.

use crate::common;
use common::{fresh_dir, ftc};

#[test]
fn quick_reproduce_runs_every_thesis_scenario_and_writes_the_index() {
    let dir = fresh_dir("ftc-reproduce", "quick");
    let out = ftc(&["reproduce", "--quick", "--out", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "ftc reproduce failed: {}\n{}",
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&out.stdout)
    );
    let index = std::fs::read_to_string(dir.join("index.md")).expect("index.md");
    let html = std::fs::read_to_string(dir.join("index.html")).expect("index.html");
    let names = [
        ("example2", "Example 2"),
        ("example3", "Example 3"),
        ("example4", "Example 4"),
        ("fig4_4", "Figure 4.4"),
        ("appendix_b_identification", "Appendix B"),
        ("fig3_4", "Figure 3.4"),
        ("fig3_5", "Figure 3.5"),
        ("fig4_2", "Figure 4.2"),
        ("fig4_3", "Figure 4.3"),
        ("fig5_5", "Figure 5.5"),
        ("fig5_6", "Figure 5.6"),
        ("fig5_7", "Figure 5.7"),
        ("fig5_8", "Figure 5.8"),
    ];
    for (name, thesis) in names {
        assert!(
            index.contains(&format!("## {thesis}: `{name}`")),
            "no section for {name}:\n{index}"
        );
        assert!(
            html.contains(&format!("<h2>{thesis}: {name}</h2>")),
            "no HTML section for {name}"
        );
        assert!(
            dir.join(name).join("index.html").is_file(),
            "{name}/index.html"
        );
        assert!(
            dir.join(name).join("summary.json").is_file(),
            "{name}/summary.json"
        );
    }
    assert!(
        !html.contains("<b>Failed</b>"),
        "a scenario failed:\n{html}"
    );
    // What the thesis reports stands beside this run's numbers: Example 3's printed P, and
    // the check of that P against the same inequalities.
    assert!(html.contains("P = [0.1733 -0.0800; -0.0800 0.1336]"));
    assert!(
        html.contains("the given P = [0.1733 -0.08; -0.08 0.1336] satisfies the same inequalities")
    );
    assert!(
        index.contains("E1 = [0.6 0 0; 0 0.4 1.6]"),
        "Example 2's E1"
    );
    // The quick envelope is 2 x 1 x 2 trims.
    assert!(index.contains("envelope identification from 4 trimmed linearizations"));
    // Every figure in the HTML exists.
    let mut images = 0;
    for part in html.split("<img src=\"").skip(1) {
        let target = &part[..part.find('"').unwrap()];
        assert!(dir.join(target).is_file(), "{target} shown but missing");
        images += 1;
    }
    assert!(
        images >= 9,
        "at least one figure per plotted scenario, found {images}"
    );
    assert!(dir
        .join("fig4_4/reliable_rudder_90_eigenvalues.png")
        .is_file());
    // Every linked PNG exists.
    let mut links = 0;
    for part in index.split("](").skip(1) {
        let target = &part[..part.find(')').unwrap()];
        if target.ends_with(".png") {
            assert!(dir.join(target).is_file(), "{target} linked but missing");
            links += 1;
        }
    }
    assert!(
        links >= 9,
        "at least one PNG per figure, found {links} links"
    );

    // The FDI numbers are summary.json's: Figure 3.4 detects and switches twice.
    let s34: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("fig3_4/summary.json")).unwrap()).unwrap();
    let (d, w) = (
        s34["simulation"]["detections"].as_array().unwrap().len(),
        s34["simulation"]["switches"].as_array().unwrap().len(),
    );
    assert_eq!(
        (d, w),
        (2, 2),
        "Figure 3.4: two rudder faults, two switches"
    );
    assert!(index.contains(&format!("- detections: {d}, switches: {w}")));

    // The campaigns are shrunk: 2 fault levels x (nominal + 2 controller levels) x 2 flights.
    let s57: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("fig5_7/summary.json")).unwrap()).unwrap();
    let s57 = &s57["campaign"]["summary"];
    assert_eq!(s57["trials"], 12);
    let profile = s57["profile"].as_array().unwrap();
    assert_eq!(profile.len(), 6);
    let count = |k: &str| -> u64 { profile.iter().map(|c| c[k].as_u64().unwrap()).sum() };
    assert!(index.contains(&format!(
        "- 12 of 12 flights, 6 cells: stable and safe {}, stable but unsafe {}, unstable {}",
        count("stable_safe"),
        count("stable_unsafe"),
        count("unstable")
    )));
    assert!(index.contains("**Quick run**"));
    assert!(html.contains("<b>Quick run</b>"));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.trim_end().ends_with("index.md"), "{stdout}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn reproduce_starts_each_scenario_afresh_unless_resuming_and_never_clears_foreign_directories() {
    let base = fresh_dir("ftc-reproduce", "afresh");
    let configs = base.join("configs");
    std::fs::create_dir_all(&configs).unwrap();
    std::fs::copy(
        common::root().join("configs/thesis/example2.toml"),
        configs.join("example2.toml"),
    )
    .unwrap();
    let out = base.join("out");
    let args = |extra: &[&str]| {
        let mut a = vec![
            "reproduce",
            "--configs",
            configs.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        a.extend_from_slice(extra);
        a.iter().map(|s| s.to_string()).collect::<Vec<_>>()
    };
    let run = |extra: &[&str]| {
        let a = args(extra);
        ftc(&a.iter().map(String::as_str).collect::<Vec<_>>())
    };
    assert!(run(&[]).status.success());
    let stale = out.join("example2/stale.txt");
    std::fs::write(&stale, "from an earlier run").unwrap();
    assert!(run(&["--resume"]).status.success());
    assert!(stale.exists(), "--resume keeps what is there");
    let earlier_output = out.join("example2/summary.json");
    std::fs::write(&earlier_output, "{\"files\": []}").unwrap();
    assert!(run(&[]).status.success());
    assert!(
        stale.exists(),
        "a fresh run removes only the files an earlier run wrote"
    );
    assert_ne!(
        std::fs::read_to_string(&earlier_output).unwrap(),
        "{\"files\": []}",
        "an earlier output is replaced"
    );
    assert!(out.join("example2/summary.json").is_file());
    // A directory that is not an ftc output is left alone, and the scenario fails.
    std::fs::remove_dir_all(out.join("example2")).unwrap();
    std::fs::create_dir_all(out.join("example2")).unwrap();
    std::fs::write(out.join("example2/notes.txt"), "mine").unwrap();
    let o = run(&[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(out.join("example2/notes.txt").exists());
    let index = std::fs::read_to_string(out.join("index.md")).unwrap();
    assert!(
        index.contains("is not an ftc output directory (no summary.json, plan.json, index.html); choose another --out"),
        "{index}"
    );
    let _ = std::fs::remove_dir_all(&base);
}
