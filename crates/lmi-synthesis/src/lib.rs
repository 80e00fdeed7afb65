//! # lmi-synthesis
//!
//! LMI designs for uncertainty plus actuator faults (thesis Chapter 4): a small modelling
//! layer over Clarabel's PSD cones, and the designs of Corollary 1 (polytopic), Theorem 5
//! (reliable control) and Theorem 6 (guaranteed cost), each answer verified outside the
//! solver. Not built yet (issue 4).
//!
//! What is here today is the link to a BLAS/LAPACK that Clarabel's SDP support needs: the
//! system OpenBLAS (Debian: `libopenblas-dev`), linked by `build.rs`, instead of
//! `clarabel/sdp-openblas`, which downloads and builds OpenBLAS and so cannot work offline.
//! The test `tests/sdp_link.rs` solves a small SDP with a known optimum to prove that the
//! link works.

pub use clarabel;
