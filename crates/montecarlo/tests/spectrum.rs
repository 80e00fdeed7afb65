//! The linearized closed loop of the campaign's aircraft (the 18-state actuated B747) with
//! each gain of the Figure 5.7 bank at trim, against the 10-state linearization of
//! `b747_dynamics::linearize` (instantaneous actuators) closed with the same gains: the
//! actuators are fast, so the slow modes agree.

use crate::common;

use b747_dynamics::{linearize, trim, Aircraft, TrimRequest};
use common::{thesis_spec, Flights};
use montecarlo::flight::{SwitchingCampaignSpec, SwitchingFlight};

fn spec() -> SwitchingCampaignSpec {
    thesis_spec(
        "elevator",
        &[0.0, 1.0],
        &[0.5, 1.0],
        1,
        1,
        Flights {
            duration: 10.0,
            dt: 0.01,
            fault_time: 0.0,
        },
    )
}

#[test]
fn the_bank_at_trim_is_stable_and_its_slow_modes_are_those_of_the_instant_actuator_model() {
    let flight = SwitchingFlight::new(spec()).unwrap();
    let spectra = &flight.spectra;
    assert_eq!(spectra.len(), 3);
    let ac = Aircraft::b747();
    let point = trim(&ac, &TrimRequest::new(&ac, 237.5, 8000.0, 0.0)).unwrap();
    let lin = linearize(&ac, &point);
    for (s, gain) in spectra.iter().zip(&flight.bank) {
        let acl = &lin.a + &lin.b * &gain.k;
        let reference = acl
            .eigenvalues()
            .unwrap()
            .iter()
            .map(|z| z.re)
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(s.max_real_part < 0.0, "{}: {s:?}", s.name);
        assert!(
            (s.max_real_part - reference).abs() <= 0.05 * reference.abs(),
            "{}: actuated {} vs instant actuators {reference}",
            s.name,
            s.max_real_part
        );
        // 18 states: at least 9 eigenvalues in the upper half plane (a pair counts once).
        assert!(s.eigenvalues.len() >= 9, "{s:?}");
    }
    // The gains designed for 50 % and 100 % elevator loss keep the loop stable with it.
    for s in &spectra[1..] {
        assert!(s.designed_fault_max_real_part.unwrap() < 0.0, "{s:?}");
    }
    assert_eq!(spectra[0].designed_fault_max_real_part, None);
}
