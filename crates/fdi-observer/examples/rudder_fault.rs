//! A Theorem 1 residual generator (`L = (A + αI)C⁺`, α = 10, residuals on aileron and rudder)
//! on the thesis's linear B747 (Appendix B `A0`, `B0`, every state measured with the
//! documented noise) in closed loop with the LQR / Theorem 2 / Theorem 3 bank: a fault-free
//! flight raises no alarm, and a 60 % loss of rudder effectiveness is detected, isolated and
//! its intensity estimated. The loop is the one of the crate's tests (`tests/common`).
//!
//! ```sh
//! cargo run -p fdi-observer --example rudder_fault
//! ```
#[path = "../tests/common/mod.rs"]
mod common;
use common::*;

/// What the two flights found: alarms without a fault, and the rudder detection.
struct Found {
    false_alarms: usize,
    rudder: Option<(f64, f64, Option<f64>)>,
    other_inputs: usize,
}

/// Flies `duration` seconds healthy, then the same with the rudder losing 60 % at
/// `fault_time`; returns (detection delay, isolation delay, estimated ε) for the rudder.
fn fly(duration: f64, fault_time: f64) -> Found {
    let m = model();
    let b = bank(&m);
    let healthy = run_with(&m, b.clone(), vec![], duration, true, 1, supervisor(), 100);
    let faulty = run_with(
        &m,
        b,
        vec![loe(RUDDER, fault_time, 0.6)],
        duration,
        true,
        1,
        supervisor(),
        100,
    );
    let rudder = faulty
        .outcome
        .detections
        .iter()
        .find(|d| d.input == RUDDER)
        .map(|d| {
            let t0 = d.fault_time.unwrap_or(fault_time);
            (d.detect_time - t0, d.isolate_time - t0, d.estimated_eps)
        });
    Found {
        false_alarms: healthy.outcome.detections.len(),
        rudder,
        other_inputs: faulty
            .outcome
            .detections
            .iter()
            .filter(|d| d.input != RUDDER)
            .count(),
    }
}

fn main() {
    let f = fly(60.0, 20.0);
    println!("fault-free 60 s: {} detections", f.false_alarms);
    match f.rudder {
        Some((detect, isolate, eps)) => println!(
            "rudder 60 % at 20 s: detected {detect:.2} s later, isolated {isolate:.2} s later, \
             estimated eps {}",
            eps.map_or("none".to_string(), |e| format!("{e:.3}"))
        ),
        None => println!("rudder 60 % at 20 s: not detected"),
    }
    println!("detections on other inputs: {}", f.other_inputs);
}

#[cfg(test)]
#[test]
fn the_rudder_fault_is_found_and_nothing_else() {
    main();
    let f = fly(25.0, 10.0);
    assert_eq!(f.false_alarms, 0);
    assert_eq!(f.other_inputs, 0);
    let (detect, isolate, eps) = f.rudder.expect("the rudder fault is detected");
    assert!(detect > 0.0 && detect < 2.0, "detected after {detect} s");
    assert!(
        isolate >= detect && isolate < 5.0,
        "isolated after {isolate} s"
    );
    let eps = eps.expect("an estimate of eps");
    assert!((eps - 0.6).abs() < 0.05, "estimated eps {eps}");
}
