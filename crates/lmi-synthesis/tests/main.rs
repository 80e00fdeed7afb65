//! The lmi-synthesis crate's integration tests: one module per file, all in one test binary
//! (`cargo test --release -p lmi-synthesis --test integration`; a module's tests by its name as a filter).

mod common;
mod corollary1;
mod designs;
mod example3;
mod listing_vs_theorem;
mod robust_margin;
mod sdp_known_optima;
mod sdp_link;
mod theorem5_b747;
mod theorem6;
