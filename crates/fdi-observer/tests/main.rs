//! The fdi-observer crate's integration tests: one module per file, all in one test binary
//! (`cargo test --release -p fdi-observer --test integration`; a module's tests by its name as a filter).

mod active;
mod appendix_b;
mod common;
mod group_switch;
mod isolation;
mod plants_and_sensors;
mod simulation;
mod surface_sensors;
