//! The b747-dynamics crate's integration tests: one module per file, all in one test binary
//! (`cargo test --release -p b747-dynamics --test integration`; a module's tests by its name as a filter).

mod appendix_b;
mod closed_loop;
mod configs_copies;
mod damage;
mod engine_columns;
mod envelope;
mod flight;
mod recover;
