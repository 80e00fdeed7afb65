//! The Δ of the linear uncertain plant is part of a campaign's search space: every δ of
//! Appendix B's all-scalar Δ1 (25) and Δ2 (9) is a drawn value in `[-1, 1]`, a flight with
//! every drawn value pinned is the same flight on any stream, and a search moves the δ's.

use crate::common;

use common::{thesis_spec, Flights};
use montecarlo::campaign::{trial_rng, Cell};
use montecarlo::flight::{PlantKind, SwitchingCampaignSpec, SwitchingFlight};
use montecarlo::search::{cross_entropy, search_space, CemSettings, FlightObjective, Objective};
use std::collections::BTreeMap;

fn spec() -> SwitchingCampaignSpec {
    SwitchingCampaignSpec {
        switching_delay: 2.0,
        plant: PlantKind::LinearUncertain,
        ..thesis_spec(
            "rudder",
            &[0.9],
            &[0.9],
            2,
            2026,
            Flights {
                duration: 20.0,
                dt: 0.02,
                fault_time: 0.0,
            },
        )
    }
}

#[test]
fn every_delta_of_the_appendix_b_set_is_a_searched_draw_and_pins_the_flight() {
    let flight = SwitchingFlight::new(spec()).unwrap();
    let plan = flight.plan("delta");
    let space = search_space(&plan);
    let names: Vec<&str> = space.iter().map(|(k, _)| k.as_str()).collect();
    for (which, count) in [("delta1", 25), ("delta2", 9)] {
        for k in 1..=count {
            let name = format!("{which}_{k}");
            let (_, range) = space.iter().find(|(n, _)| *n == name).unwrap_or_else(|| {
                panic!("{name} not in the search space {names:?}");
            });
            assert_eq!(*range, [-1.0, 1.0]);
        }
    }
    assert!(!names.contains(&"delta1_max_abs") && !names.contains(&"delta1_26"));
    // 9 initial deviations (psi's half-width is 0), the detection delay, 34 δ's.
    assert_eq!(space.len(), 9 + 1 + 34, "{names:?}");

    let cell = Cell::new(0.9, "rudder_90");
    let a = flight.trial(&cell, &mut trial_rng(2026, 1)).unwrap();
    let deltas: Vec<f64> = (1..=25).map(|k| a.drawn[&format!("delta1_{k}")]).collect();
    assert!(deltas.iter().all(|d| d.abs() <= 1.0));
    let largest = deltas.iter().fold(0.0f64, |m, d| m.max(d.abs()));
    // The recorded δ's are the drawn Δ1: its largest entry is `delta1_max_abs`.
    assert_eq!(largest.to_bits(), a.drawn["delta1_max_abs"].to_bits());
    // Every searched value pinned: the same flight on another trial's stream, to the bit.
    let pins: BTreeMap<String, f64> = space.iter().map(|(k, _)| (k.clone(), a.drawn[k])).collect();
    let b = flight
        .fly_pinned(&cell, &mut trial_rng(2026, 7), &pins, &mut |_| {})
        .unwrap();
    assert_eq!(a.verdict.margin.to_bits(), b.verdict.margin.to_bits());
    assert_eq!(a.drawn, b.drawn);
    // One δ moved: another model, another margin, and the record says which δ.
    let mut moved = pins.clone();
    moved.insert("delta1_3".into(), -a.drawn["delta1_3"].signum());
    let c = flight
        .fly_pinned(&cell, &mut trial_rng(2026, 1), &moved, &mut |_| {})
        .unwrap();
    assert_eq!(c.drawn["delta1_3"], -a.drawn["delta1_3"].signum());
    assert_ne!(a.verdict.margin, c.verdict.margin);

    // A short search over the 44 values: its best flight replays with its δ's.
    let objective = FlightObjective {
        flight: &flight,
        cell: cell.clone(),
        seed: plan.seed,
        stream: 1,
        space: space.clone(),
        recoverable_only: false,
        fresh_streams: None,
    };
    let seed = space.iter().map(|(k, _)| a.drawn[k]).collect::<Vec<_>>();
    let r = cross_entropy(&objective, &[seed], &CemSettings::new(24, 2)).unwrap();
    assert!(r.best_margin <= a.verdict.margin);
    let again = objective.evaluate(&r.best_x).unwrap().0;
    assert_eq!(again.to_bits(), r.best_margin.to_bits());
    for ((k, _), x) in space.iter().zip(&r.best_x) {
        assert_eq!(r.best_outcome.drawn[k].to_bits(), x.to_bits(), "{k}");
    }
}
