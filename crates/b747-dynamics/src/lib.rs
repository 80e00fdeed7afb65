//! # b747-dynamics
//!
//! The nonlinear Boeing 747 (thesis Chapter 5, Appendix A).
//!
//! Will hold the rigid-body six-degree-of-freedom aircraft with ISA atmosphere, engines and actuators with the Table A.1 limits, trim, numerical linearization and envelope sweeps, built from public 747 data so that its linearization at the envelope centre reproduces Appendix B. Not built yet (issue 5).
