//! # lft-uncertainty
//!
//! Linear fractional transformations and uncertainty models (thesis Chapter 2).
//!
//! Will hold lower and upper LFTs (2.2)-(2.3) on matrices and state-space systems, the Redheffer star product with a well-posedness check, norm-bounded models `A0 + E1 Δ1 F1`, `B0 + E2 Δ2 F2` with structured Δ and the commuting scaling set (2.8), polytopic models (2.11)-(2.12), and the black-box identification of Section 2.3.1 that turns linearizations over a flight envelope into such a model. Not built yet (issue 3).
