//! The montecarlo crate's integration tests: one module per file, all in one test binary.
//! `cargo test --release -p montecarlo --test integration verdicts::` runs one file's tests.

mod allocated;
mod axes;
mod campaign;
mod common;
mod flight;
mod margin;
mod observer_calibration;
mod position_sensors;
mod rare_event;
mod search_delta;
mod sensor_decision;
mod spectrum;
mod stats_reference;
mod templates;
mod verdicts;
