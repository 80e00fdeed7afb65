//! The robustness margin says what the indicator of Table 5.2 says, on every flight of a
//! reduced campaign of the nonlinear B747 that has flights of every class, and each cell
//! reports its worst margin and the trial that has it.

use crate::common;

use common::{thesis_spec, Flights};
use montecarlo::campaign::{run_campaign, Shard, TrialRecord};
use montecarlo::flight::{SwitchingCampaignSpec, SwitchingFlight};
use montecarlo::judge::{margin_agrees, Indicator};

fn spec() -> SwitchingCampaignSpec {
    SwitchingCampaignSpec {
        // Initial banks up to 40 deg: some flights start outside the 35 deg of the safe set.
        initial_deviation: [0.02, 0.02, 0.02, 2.0, 0.02, 0.01, 0.7, 0.02, 0.0, 10.0],
        switching_delay: 5.0,
        improper_switching_probability: 0.3,
        ..thesis_spec(
            "elevator",
            &[0.0, 1.0],
            &[0.9],
            6,
            5,
            Flights {
                duration: 30.0,
                dt: 0.02,
                fault_time: 2.0,
            },
        )
    }
}

#[test]
fn the_margin_agrees_with_the_indicator_on_every_flight_of_a_reduced_campaign() {
    let mut s = spec();
    // Raw weights on the elevator's pitch states too: the flights that diverge are class 3.
    s.q_diag[7] = 1.0;
    // Judged at their 30 s end (no extension): the flights still moving then are class 3,
    // and the margin's trend term meets its rule at the longest flight.
    s.judge.extension.max_factor = 1.0;
    let flight = SwitchingFlight::new(s).unwrap();
    let plan = flight.plan("margin");
    let dir = std::env::temp_dir().join(format!("montecarlo-margin-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let summary = run_campaign(
        &plan,
        Shard::ALL,
        &dir,
        0.95,
        |_, cell, rng| flight.trial(cell, rng),
        &|_, _| {},
    )
    .unwrap();
    let text = std::fs::read_to_string(dir.join("trials.jsonl")).unwrap();
    let records: Vec<TrialRecord> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(records.len() as u64, plan.total_trials());
    let mut classes = [0usize; 3];
    for r in &records {
        let v = &r.verdict;
        assert!(
            margin_agrees(v.margin, v.indicator),
            "trial {}: margin {} ({}) but indicator {:?}",
            r.index,
            v.margin,
            v.margin_term,
            v.indicator
        );
        // A stable flight passes every stability term: an unsafe one is bound by a limit
        // of the safe set.
        if v.indicator == Indicator::StableUnsafe {
            assert!(
                [
                    "bank",
                    "min_pitch",
                    "max_pitch",
                    "angle_of_attack",
                    "min_load_factor",
                    "max_load_factor",
                    "altitude_loss"
                ]
                .contains(&v.margin_term.as_str()),
                "trial {}: stable and unsafe, margin term {}",
                r.index,
                v.margin_term
            );
        }
        classes[v.indicator.value() as usize - 1] += 1;
    }
    assert!(
        classes.iter().all(|&c| c > 0),
        "the reduced campaign needs flights of every class: {classes:?}"
    );
    for (k, cell) in summary.profile.iter().enumerate() {
        let in_cell: Vec<&TrialRecord> = records.iter().filter(|r| r.cell == k).collect();
        let worst = in_cell
            .iter()
            .min_by(|a, b| a.verdict.margin.total_cmp(&b.verdict.margin))
            .unwrap();
        assert_eq!(cell.worst_margin, Some(worst.verdict.margin));
        assert_eq!(cell.worst_margin_trial, Some(worst.index));
        // A cell with a failure has a negative worst margin, and only then.
        assert_eq!(cell.stable_safe < cell.n, worst.verdict.margin < 0.0);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
