//! # fdi-observer
//!
//! Fault detection and isolation (thesis Chapter 3).
//!
//! Will hold the observer-based residual generator of Theorem 1, threshold logic, and the switching supervisor over a bank of controllers with detection and switching delays, together with the closed loop it runs in. Not built yet.
