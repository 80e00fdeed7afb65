//! End-to-end tests of `ftc recover FILE` and of `[recoverability]` in `ftc check`.

use crate::common;

use common::{ftc, json, stderr_line, write_file};

fn recover(name: &str, faults: &str) -> serde_json::Value {
    let file = write_file(
        "ftc-recover",
        name,
        &format!("[recoverability]\nspeed = 237.5\naltitude = 8000.0\ngamma_deg = 0.0\n{faults}"),
    );
    json(&ftc(&["recover", file.to_str().unwrap(), "--json"]))
}

#[test]
fn a_healthy_aircraft_is_recoverable_with_todays_trim() {
    let v = recover("healthy.toml", "");
    assert_eq!(v["recoverable"], true);
    let trim = json(&ftc(&["trim", "--json"]));
    for key in ["x", "u"] {
        let (a, b) = (
            v["trim"][key].as_array().unwrap(),
            trim[key].as_array().unwrap(),
        );
        assert_eq!(a.len(), b.len());
        for (p, q) in a.iter().zip(b) {
            let (p, q) = (p.as_f64().unwrap(), q.as_f64().unwrap());
            assert!(
                (p - q).abs() <= 1e-9 * q.abs().max(1.0),
                "{key}: {p} vs {q}"
            );
        }
    }
    assert!(v["residual"].as_f64().unwrap() < 1e-10);
    assert!(v["authority"]["min_margin"].as_f64().unwrap() > 0.0);
}

#[test]
fn the_elevator_stuck_at_its_trim_position_is_recoverable() {
    let v = recover(
        "elevator.toml",
        "[[recoverability.faults]]\ninput = \"elevator\"\nkind = \"stuck\"\n",
    );
    assert_eq!(v["recoverable"], true, "{v}");
}

#[test]
fn all_engines_out_in_level_flight_is_not_recoverable() {
    let faults: String = (1..=4)
        .map(|e| format!("[[recoverability.faults]]\ninput = \"engine{e}\"\nkind = \"engine_failure\"\nremaining = 0.0\n"))
        .collect();
    let v = recover("engines.toml", &faults);
    assert_eq!(v["recoverable"], false);
    let msg = v["message"].as_str().unwrap();
    assert!(msg.contains("the speed (V dot, m/s^2) equation"), "{msg}");
}

#[test]
fn a_sweep_finds_the_boundary_of_the_stabilizer_runaway() {
    let v = recover(
        "sweep.toml",
        "[[recoverability.faults]]\ninput = \"stabilizer\"\nkind = \"hard_over\"\nposition = 0.0\n\
         [recoverability.sweep]\npath = \"faults[0].position\"\nvalues = [-0.2, -0.1, 0.0]\n",
    );
    let sweep = v["sweep"].as_array().unwrap();
    // Table A.1 clamps -0.2 rad to the -12 deg stop: not recoverable (the elevator would need
    // more than +17 deg); 0 is the healthy trim.
    assert_eq!(sweep[0]["recoverable"], false);
    assert_eq!(sweep[2]["recoverable"], true);
    let b = v["boundary"].as_array().unwrap();
    assert_eq!(b.len(), 1);
    let b = b[0].as_f64().unwrap();
    assert!((-0.2..0.0).contains(&b), "{b}");
}

#[test]
fn check_names_the_key_of_a_bad_recoverability_section() {
    let file = write_file(
        "ftc-recover",
        "bad.toml",
        "[scenario]\nname = \"bad\"\n[recoverability]\nspeed = 237.5\naltitude = 8000.0\n\
         [[recoverability.faults]]\ninput = \"rudder\"\nkind = \"loss_of_effectiveness\"\neps = 1.5\n",
    );
    let out = ftc(&["check", file.to_str().unwrap()]);
    assert!(!out.status.success());
    let line = stderr_line(&out);
    assert!(
        line.contains("recoverability.faults[0]") && line.contains("eps = 1.5"),
        "{line}"
    );
    let out = ftc(&["recover", file.to_str().unwrap()]);
    assert!(!out.status.success());
    // The same check refuses it; `ftc recover` also names the file.
    let recover_line = stderr_line(&out);
    assert!(
        recover_line.contains("bad.toml: recoverability.faults[0]: eps = 1.5 must be in [0, 1]"),
        "{recover_line}"
    );
}

#[test]
fn every_recover_study_checks_ok() {
    for name in [
        "recover_stuck_aileron",
        "recover_stuck_elevator",
        "recover_stabilizer_runaway",
        "recover_rudder_runaway",
        "recover_engine_separation",
        "recover_vertical_tail_loss",
    ] {
        let path = common::root().join(format!("configs/studies/{name}.toml"));
        let out = ftc(&["check", path.to_str().unwrap()]);
        assert!(out.status.success(), "{name}: {}", stderr_line(&out));
        assert!(String::from_utf8_lossy(&out.stdout).contains("recoverability"));
    }
}

/// A reduced rudder-runaway campaign: the hard-over to 0 (the rudder's trim position) and to
/// 20 % of the 25 deg travel (5 deg) have a trim, to the full 25 deg there is none
/// (docs/recoverability.md: the boundary is 22.53 deg). Each record's `recoverable` and
/// `authority_margin` must be what `ftc recover` says of the same fault, and the profile
/// cells and the text report must count them (some recoverable flight being saved).
#[test]
fn campaign_records_say_whether_their_flight_was_recoverable() {
    const TRAVEL: f64 = 0.4363323129985824;
    let file = write_file(
        "ftc-recover",
        "campaign.toml",
        &format!(
            "[scenario]\nname = \"recoverable_records\"\n\
             [campaign]\nactuator = \"rudder\"\nfault_levels = [0.0, 0.2, 1.0]\n\
             level_parameter = \"faults[0].position\"\ncontroller_levels = [1.0]\n\
             trials_per_cell = 1\nseed = 7\ndetection_delay = [0.5, 1.0]\n\
             q_diag = [1.0, 1.0, 1.0, 0.01, 1.0, 1.0, 1.0, 1.0, 1.0, 1e-4]\n\
             r_diag = [1.0, 1.0, 1.0, 1.0, 1e-14, 1e-14, 1e-14, 1e-14]\n\
             initial_deviation = [0.01, 0.01, 0.01, 2.0, 0.01, 0.01, 0.05, 0.01, 0.0, 10.0]\n\
             switching_delay = 0.0\nimproper_switching_probability = 0.0\n\
             [[campaign.faults]]\ninput = \"rudder\"\nkind = \"hard_over\"\n\
             position = {TRAVEL:?}\nstart_time = {{ uniform = [1.0, 3.0] }}\n\
             [campaign.flight]\nspeed = 237.5\naltitude = 8000.0\ngamma_deg = 0.0\n\
             duration = 30.0\ndt = 0.01\nfault_time = 2.0\n\
             [campaign.judge.extension]\nmax_factor = 1.0\n"
        ),
    );
    let dir = common::fresh_dir("ftc-recover", "campaign");
    let out = common::run(&file, &dir, &[]);
    assert!(out.status.success(), "{}", stderr_line(&out));
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let trials = std::fs::read_to_string(dir.join("trials.jsonl")).unwrap();
    let records: Vec<serde_json::Value> = trials
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(records.len(), 6, "3 levels x (nominal, rudder_100)");
    for r in &records {
        let level = r["fault"].as_f64().unwrap();
        let position = level * TRAVEL;
        let v = recover(
            &format!("level{level}.toml"),
            &format!(
                "[[recoverability.faults]]\ninput = \"rudder\"\nkind = \"hard_over\"\nposition = {position:?}\n"
            ),
        );
        assert_eq!(r["recoverable"], v["recoverable"], "level {level}: {r}");
        assert_eq!(r["recoverable"], level < 0.5, "level {level}");
        let margin = &v["authority"]["min_margin"];
        assert_eq!(
            r["authority_margin"].as_f64(),
            margin.as_f64(),
            "level {level}"
        );
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("campaign.json")).unwrap()).unwrap();
    for c in summary["profile"].as_array().unwrap() {
        let recoverable = u64::from(c["fault"].as_f64().unwrap() < 0.5);
        assert_eq!(c["recoverable"].as_u64(), Some(recoverable), "{c}");
        let safe = c["stable_safe"].as_u64().unwrap() * recoverable;
        assert_eq!(c["stable_safe_recoverable"].as_u64(), Some(safe), "{c}");
        let line = format!("stable and safe: {safe} of {recoverable} recoverable (1 flown)");
        assert!(text.contains(&line), "{line} not in:\n{text}");
    }
    // The count is not trivially zero: some recoverable flight is saved.
    let saved: u64 = summary["profile"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["stable_safe_recoverable"].as_u64().unwrap())
        .sum();
    assert!(saved > 0, "{text}");
    let line = format!("every cell: stable and safe: {saved} of 4 recoverable (6 flown)");
    assert!(text.contains(&line), "{line} not in:\n{text}");
    // Survival per controller: its recoverable flights (levels 0 and 0.2: 2 each) and how
    // many of them it kept stable and safe, summed from the records.
    let survival = summary["survival"].as_array().unwrap();
    assert_eq!(survival.len(), 2, "{survival:?}");
    for s in survival {
        let controller = s["controller"].as_str().unwrap();
        let mine: Vec<&serde_json::Value> = records
            .iter()
            .filter(|r| r["controller"] == controller)
            .collect();
        let kept = mine
            .iter()
            .filter(|r| r["recoverable"] == true && r["indicator"] == 1)
            .count() as u64;
        assert_eq!(s["flown"].as_u64(), Some(3), "{s}");
        assert_eq!(s["recoverable"].as_u64(), Some(2), "{s}");
        assert_eq!(s["stable_safe_recoverable"].as_u64(), Some(kept), "{s}");
        assert_eq!(s["rate"].as_f64(), Some(kept as f64 / 2.0), "{s}");
        let line =
            format!("survival, {controller}: {kept} of 2 recoverable flights stable and safe");
        assert!(text.contains(&line), "{line} not in:\n{text}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A reduced damaged campaign (the vertical-tail loss, 2 flights of 20 s): the damage strikes
/// with the rudder fault (its default onset, recorded as `damage.start_time`), the flights
/// differ from the same campaign without the damage (same seed, same draws), the records'
/// `recoverable` is what `ftc recover` says of the damaged aircraft, and `ftc check` names the
/// key of a bad damage table.
#[test]
fn a_campaign_flies_its_airframe_damage_from_the_first_fault_onset() {
    let campaign = |damage: &str| {
        format!(
            "[scenario]\nname = \"damaged\"\n\
             [campaign]\nactuator = \"rudder\"\nfault_levels = [1.0]\ncontroller_levels = []\n\
             trials_per_cell = 2\nseed = 11\ndetection_delay = [0.5, 1.0]\n\
             q_diag = [1.0, 1.0, 1.0, 0.01, 1.0, 1.0, 1.0, 1.0, 1.0, 1e-4]\n\
             r_diag = [1.0, 1.0, 1.0, 1.0, 1e-14, 1e-14, 1e-14, 1e-14]\n\
             initial_deviation = [0.01, 0.01, 0.01, 2.0, 0.01, 0.01, 0.05, 0.01, 0.0, 10.0]\n\
             switching_delay = 0.0\nimproper_switching_probability = 0.0\n\
             [[campaign.faults]]\ninput = \"rudder\"\nkind = \"loss_of_effectiveness\"\n\
             eps = 1.0\nstart_time = {{ uniform = [1.0, 3.0] }}\n{damage}\
             [campaign.flight]\nspeed = 237.5\naltitude = 8000.0\ngamma_deg = 0.0\n\
             duration = 20.0\ndt = 0.01\nfault_time = 2.0\n\
             [campaign.judge.extension]\nmax_factor = 1.0\n"
        )
    };
    let records = |name: &str, text: &str| -> Vec<serde_json::Value> {
        let file = write_file("ftc-recover", name, text);
        let dir = common::fresh_dir("ftc-recover", name);
        let out = common::run(&file, &dir, &[]);
        assert!(out.status.success(), "{}", stderr_line(&out));
        let trials = std::fs::read_to_string(dir.join("trials.jsonl")).unwrap();
        let r = trials
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        let _ = std::fs::remove_dir_all(&dir);
        r
    };
    let damaged = records(
        "damaged.toml",
        &campaign("[campaign.damage]\npreset = \"vertical_tail_loss\"\n"),
    );
    let intact = records("intact.toml", &campaign(""));
    assert_eq!(damaged.len(), 2);
    let v = recover(
        "tail.toml",
        "[[recoverability.faults]]\ninput = \"rudder\"\nkind = \"loss_of_effectiveness\"\neps = 1.0\n\
         [recoverability.damage]\npreset = \"vertical_tail_loss\"\n",
    );
    for (d, i) in damaged.iter().zip(&intact) {
        let onset = d["drawn"]["faults[0].start_time"].as_f64().unwrap();
        assert_eq!(d["drawn"]["damage.start_time"].as_f64(), Some(onset), "{d}");
        assert_eq!(i["drawn"]["faults[0].start_time"].as_f64(), Some(onset));
        assert!(i["drawn"].get("damage.start_time").is_none());
        assert_eq!(d["recoverable"], v["recoverable"], "{d}");
        let bank =
            |r: &serde_json::Value| r["verdict"]["extremes"]["max_abs_bank"].as_f64().unwrap();
        assert!(
            (bank(d) - bank(i)).abs() > 1e-6,
            "the damage changed nothing: {} vs {}",
            bank(d),
            bank(i)
        );
    }
    let bad = write_file(
        "ftc-recover",
        "bad_damage.toml",
        &campaign(
            "[campaign.damage]\npreset = \"vertical_tail_loss\"\ndeltas = { Cn_betta = 0.1 }\n",
        ),
    );
    let out = ftc(&["check", bad.to_str().unwrap()]);
    assert!(!out.status.success());
    let line = stderr_line(&out);
    assert!(
        line.contains("campaign.damage.deltas.Cn_betta") && line.contains("is not a coefficient"),
        "{line}"
    );
}
