//! The control-allocation crate's integration tests: one module per file, all in one test binary
//! (`cargo test --release -p control-allocation --test integration`; a module's tests by its name as a filter).

mod common;
mod cross_check;
mod reference;
mod validation;
