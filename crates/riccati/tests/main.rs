//! The riccati crate's integration tests: one module per file, all in one test binary
//! (`cargo test --release -p riccati --test integration`; a module's tests by its name as a filter).

mod hard_cases;
mod paths;
mod properties;
mod reference;
