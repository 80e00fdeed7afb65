//! The end-to-end tests of the `ftc` binary and the documentation: one module per file, all
//! in one test binary (`cargo test --release -p ftc --test integration`; a module's tests by
//! its name as a filter, e.g. `integrity::`).

mod cli;
mod cli_aircraft;
mod cli_allocate;
mod cli_analyze;
mod cli_campaign;
mod cli_check;
mod cli_identify;
mod cli_integrity;
mod cli_lmi;
mod cli_recover;
mod cli_reproduce;
mod cli_run;
mod common;
mod doc_commands;
mod golden;
mod integrity;
mod scenario_fuzz;
