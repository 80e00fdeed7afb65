//! # montecarlo
//!
//! Monte Carlo robustness and safety analysis (thesis Section 5.5).
//!
//! Will hold trials of the switching closed loop on the nonlinear aircraft, the indicator function of Table 5.2, campaigns parallelised with rayon under deterministic per-trial seeds, statistics and sharding. Not built yet.
