//! Campaigns that fly the fault library: templates with drawn parameters, every value in the
//! record, the same bytes for one and two threads, and typed refusals with the key path.

use crate::common;

use common::{thesis_spec, Flights};
use montecarlo::campaign::{run_campaign, trial_rng, Cell, Shard};
use montecarlo::flight::{SwitchingCampaignSpec, SwitchingFlight};
use montecarlo::templates::{FaultTemplate, SensorFaultTemplate};
use serde_json::json;

fn spec() -> SwitchingCampaignSpec {
    SwitchingCampaignSpec {
        detection_delay: [0.5, 1.0],
        faults: vec![
            template(json!({
                "input": "rudder", "kind": "hard_over", "position": 0.2,
                "start_time": { "uniform": [2.0, 6.0] },
            })),
            template(json!({
                "input": "engine1", "kind": "engine_failure",
                "remaining": { "choice": [0.0, 0.25] },
            })),
            template(json!({
                "input": "engine2", "kind": "engine_failure",
                "remaining": { "uniform": [0.0, 0.5] }, "start_time": 3.0,
            })),
        ],
        level_parameter: Some("faults[0].position".into()),
        ..thesis_spec(
            "rudder",
            &[0.5, 1.0],
            &[],
            3,
            17,
            Flights {
                duration: 20.0,
                dt: 0.02,
                fault_time: 2.0,
            },
        )
    }
}

fn template(v: serde_json::Value) -> FaultTemplate {
    serde_json::from_value(v).unwrap()
}

fn cell(fault: f64) -> Cell {
    Cell::new(fault, "nominal")
}

#[test]
fn records_carry_every_drawn_fault_parameter_and_the_level_scales_one() {
    let flight = SwitchingFlight::new(spec()).unwrap();
    let a = flight.trial(&cell(0.5), &mut trial_rng(17, 4)).unwrap();
    assert_eq!(a, flight.trial(&cell(0.5), &mut trial_rng(17, 4)).unwrap());
    let d = &a.drawn;
    // Level 0.5 times the template's 0.2 rad.
    assert_eq!(d["faults[0].position"], 0.5 * 0.2);
    assert!((2.0..=6.0).contains(&d["faults[0].start_time"]));
    assert_eq!(d["faults[1].start_time"], 2.0, "the default onset");
    assert!([0.0, 0.25].contains(&d["faults[1].remaining"]));
    assert!((0.0..=0.5).contains(&d["faults[2].remaining"]));
    assert_eq!(d["faults[2].start_time"], 3.0);
    // The oracle declares at the first onset plus the drawn delay.
    let first = d["faults[0].start_time"].min(2.0);
    assert!((d["switch_time"] - (first + d["detection_delay"])).abs() < 1e-12);
    // Another stream, other draws; the initial deviations are those of the same stream
    // without templates (the templates draw after the thesis's draws).
    let b = flight.trial(&cell(0.5), &mut trial_rng(17, 5)).unwrap();
    assert_ne!(b.drawn["faults[0].start_time"], d["faults[0].start_time"]);
    let mut plain = spec();
    plain.faults.clear();
    plain.level_parameter = None;
    plain.fault_levels = vec![0.5];
    let plain = SwitchingFlight::new(plain).unwrap();
    let p = plain.trial(&cell(0.5), &mut trial_rng(17, 4)).unwrap();
    assert_eq!(p.drawn["x0_beta"], d["x0_beta"]);
    assert_eq!(p.drawn["detection_delay"], d["detection_delay"]);
    // Every key of a record is one the plan announces, inside its interval.
    let ranges = flight.plan("t").drawn_ranges;
    for (k, v) in d {
        let [lo, hi] = ranges[k];
        assert!(lo <= *v && *v <= hi, "{k} = {v} outside [{lo}, {hi}]");
    }
    assert_eq!(ranges["faults[0].position"], [0.1, 0.2]);
}

#[test]
fn a_template_campaign_writes_the_same_bytes_on_one_and_two_threads() {
    let flight = SwitchingFlight::new(spec()).unwrap();
    let plan = flight.plan("templates");
    let run = |threads: usize, tag: &str| {
        let dir = std::env::temp_dir().join(format!("mc-templates-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                run_campaign(
                    &plan,
                    Shard::ALL,
                    &dir,
                    0.95,
                    |_, c, rng| flight.trial(c, rng),
                    &|_, _| {},
                )
                .unwrap()
            });
        std::fs::read_to_string(dir.join("trials.jsonl")).unwrap()
    };
    let one = run(1, "one");
    let two = run(2, "two");
    let sort = |s: &str| {
        let mut l: Vec<String> = s.lines().map(String::from).collect();
        l.sort();
        l
    };
    assert_eq!(sort(&one), sort(&two));
    assert_eq!(one.lines().count(), 6);
    assert!(one.contains("\"faults[2].remaining\""));
}

#[test]
fn search_space_holds_the_drawn_fault_values_but_not_the_level_axis_nor_a_choice() {
    let flight = SwitchingFlight::new(spec()).unwrap();
    let space: Vec<String> = montecarlo::search::search_space(&flight.plan("t"))
        .into_iter()
        .map(|(k, _)| k)
        .collect();
    assert!(space.contains(&"faults[0].start_time".to_string()));
    assert!(space.contains(&"faults[2].remaining".to_string()));
    assert!(!space.contains(&"faults[0].position".to_string()));
    assert!(!space.contains(&"faults[1].remaining".to_string()));
}

#[test]
fn a_frozen_sensor_is_flown_on_by_the_oracle_loop() {
    let mut s = spec();
    s.faults.clear();
    s.level_parameter = None;
    s.fault_levels = vec![1.0];
    let healthy = {
        let mut h = s.clone();
        h.sensor_faults = vec![serde_json::from_value::<SensorFaultTemplate>(json!({
            "sensor": "p", "kind": "bias", "value": 0.0,
        }))
        .unwrap()];
        SwitchingFlight::new(h).unwrap()
    };
    s.sensor_faults = vec![serde_json::from_value(json!({
        "sensor": "p", "kind": "freezing", "start_time": 2.0,
    }))
    .unwrap()];
    let frozen = SwitchingFlight::new(s).unwrap();
    let a = healthy.trial(&cell(1.0), &mut trial_rng(17, 1)).unwrap();
    let b = frozen.trial(&cell(1.0), &mut trial_rng(17, 1)).unwrap();
    assert_eq!(a.drawn["x0_p"], b.drawn["x0_p"]);
    // A zero bias reads the true state: the flight is the sensor-free one to the bit.
    let mut none = spec();
    none.faults.clear();
    none.level_parameter = None;
    none.fault_levels = vec![1.0];
    none.sensor_faults.clear();
    let c = SwitchingFlight::new(none)
        .unwrap()
        .trial(&cell(1.0), &mut trial_rng(17, 1));
    assert_eq!(
        a.verdict.margin.to_bits(),
        c.unwrap().verdict.margin.to_bits()
    );
    // The frozen reading changes the flight (its derivatives at the deciding check); the
    // margin may not move, as both flights settle and are scored by the same transient.
    assert_ne!(a.verdict.mean_derivative, b.verdict.mean_derivative);
}

fn refusal(edit: impl FnOnce(&mut SwitchingCampaignSpec)) -> String {
    let mut s = spec();
    edit(&mut s);
    match SwitchingFlight::new(s) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_templates_are_refused_with_the_key_path_and_the_numbers() {
    assert_eq!(
        refusal(|s| s.faults[0] = template(json!({"input": "rudder", "kind": "hard_over"}))),
        "campaign.faults[0]: kind `hard_over` needs `position`"
    );
    assert_eq!(
        refusal(|s| s.faults[1] = template(json!({
            "input": "engine1", "kind": "loss_of_effectiveness", "eps": { "uniform": [0.5, 1.5] }
        }))),
        "campaign.faults[1].eps: eps = 1.5 must be in [0, 1]"
    );
    assert_eq!(
        refusal(|s| s.faults[1] = template(json!({
            "input": "engine1", "kind": "engine_failure", "remaining": { "normal": [0.1, 0.05] }
        }))),
        "campaign.faults[1].remaining: a normal draw can leave [0, 1], the interval of `remaining`; use uniform or choice"
    );
    assert!(refusal(|s| s.faults[0].input = "flap".into())
        .starts_with("campaign.faults[0].input: `flap` is not an input of the Appendix B model"));
    assert_eq!(
        refusal(|s| s.faults[2] = template(json!({
            "input": "engine2", "kind": "engine_failure", "start_time": { "uniform": [5.0, 40.0] }
        }))),
        "campaign.faults[2].start_time: 40 s is not within the flight, [0, 20) s"
    );
    assert_eq!(
        refusal(|s| s.faults[0].kind = "jammed".into()),
        "campaign.faults[0].kind: `jammed` is not an actuator fault; use one of loss_of_effectiveness, abrupt, stuck, stuck_at, drift, hard_over, floating, oscillatory, engine_failure"
    );
    assert_eq!(
        refusal(|s| s.faults[1] = template(json!({
            "input": "engine1", "kind": "floating", "eps": 0.3
        }))),
        "campaign.faults[1]: kind `floating` has no parameter `eps` (it takes: none)"
    );
    assert!(
        refusal(|s| s.level_parameter = Some("faults[0].rate".into()))
            .starts_with("campaign.level_parameter: `faults[0].rate` names no parameter")
    );
    assert!(refusal(|s| s.level_parameter = None).starts_with(
        "campaign.fault_levels: 2 fault levels with fault templates and no level_parameter"
    ));
    assert_eq!(
        refusal(|s| s.faults[0].start_time =
            serde_json::from_value(json!({ "uniform": [6.0, 2.0] })).unwrap()),
        "campaign.faults[0].start_time: uniform [6.0, 2.0]: needs finite a <= b whose width b - a is a finite number"
    );
    assert!(
        refusal(|s| s.sensor_faults = vec![serde_json::from_value(json!({
            "sensor": "nz", "kind": "freezing"
        }))
        .unwrap()])
        .starts_with("campaign.sensor_faults[0].sensor: `nz` is not a measured state")
    );
}

#[test]
fn the_fault_axis_says_what_the_level_scales() {
    // 0.2 rad is 11.459 deg.
    assert_eq!(
        spec().fault_axis(),
        "rudder hard_over: position = level x 11.46 deg"
    );
    let labels = SwitchingCampaignSpec {
        level_parameter: None,
        ..spec()
    };
    assert_eq!(
        labels.fault_axis(),
        "fault level (a label; the flights fly rudder hard_over; engine1 engine_failure, remaining drawn; engine2 engine_failure, remaining drawn)"
    );
    let shorthand = SwitchingCampaignSpec {
        faults: vec![],
        level_parameter: None,
        ..spec()
    };
    assert_eq!(
        shorthand.fault_axis(),
        "actual loss of effectiveness of the rudder"
    );
}
