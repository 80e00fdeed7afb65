//! The lft-uncertainty crate's integration tests: one module per file, all in one test binary
//! (`cargo test --release -p lft-uncertainty --test integration`; a module's tests by its name as a filter).

mod common;
mod identify;
mod lft;
mod norm_bounded;
mod properties;
mod reference;
mod robust;
