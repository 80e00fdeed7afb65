//! # lft-uncertainty
//!
//! Linear fractional transformations and the uncertainty models of thesis Chapter 2: the
//! bridge from a flight envelope to a model that robust designs can use.
//!
//! ## Brief overview
//! - [`DeltaStructure`] is the structured set (2.7) `Δ = blockdiag(δ_i I_ki, Δ_j)`,
//!   `‖Δ‖ <= 1`: its [`Block`]s, a check that a given Δ belongs to it, exact uniform
//!   sampling from a caller-supplied [`rand::Rng`], and the commuting scaling set (2.8)
//!   ([`DeltaStructure::scaling`], [`ScalingBlock`]).
//! - [`NormBoundedModel`] is (2.6)/(B.1): `A = A0 + E1 Δ1 F1`, `B = B0 + E2 Δ2 F2`, built
//!   from an `ftc_core` [`LinearModel`](ftc_core::LinearModel) (one scalar δ per column of
//!   E, as in Appendix B), evaluated at a Δ, sampled ([`UncertainSample`]), and turned
//!   into its `2^k` parameter vertices ([`ScalarVertex`]) or a [`PolytopicModel`].
//! - [`identify`] is the black-box method of Section 2.3.1: from linearizations
//!   `(A_i, B_i)` it returns an [`Identification`] with the entrywise bounds, centre and
//!   slope (2.14), the [`Parameter`]s of the affine model (2.15) (which entries each δ moves
//!   and with which slope), the factorization as a [`NormBoundedModel`], and the δ of every
//!   input model with the reproduction error ([`FittedDeltas`], [`IdentifyVerification`]).
//!   [`IdentifyOptions`] set a certainty tolerance and a [`Grouping`] of entries that vary
//!   together.
//! - [`lower_lft`], [`upper_lft`] are (2.2), (2.3) on real or complex matrices
//!   ([`Scalar`]), [`star_product`] the Redheffer product of two [`Partitioned`]
//!   matrices, [`well_posedness`] the check that `I - M22 Δ` is invertible (its error
//!   names the smallest singular value); [`StateSpace::transfer_at`] is Example 1,
//!   `F_u([A B; C D], I/s) = D + C (sI - A)^-1 B`.
//! - [`PolytopicModel`] is (2.11)-(2.12): vertices, evaluation at convex coordinates θ,
//!   and membership/containment tests with a certificate ([`Membership`]).
//! - [`robust`]: robust stability of `A + E Δ F` (Δ real diagonal, `|δ_i| <= k`) without a
//!   solver: [`ray_crossing`] (the exact first crossing of the imaginary axis along a ray),
//!   [`upper_bound`] (a destabilizing Δ, verified by eigenvalues), [`hinf_norm`] (the
//!   complex-block bound), [`RobustProblem::closed_loop`] (a model with a gain and fault
//!   boxes); errors are [`RobustError`]. The certified lower bound is in `lmi-synthesis`.
//! - [`study`]: a scenario's `[identification]`: the section checked, its tables turned
//!   into linearizations, and Section 2.3.1 run on them with a report.
//!
//! Every fallible function returns an [`LftError`] whose message carries the numbers
//! (both shapes of a mismatch, the norm of a block outside the ball, ...). Nothing
//! panics on user input and nothing prints.
//!
//! ## Examples
//! - `cargo run -p lft-uncertainty --example identify_example2`: the identification of the
//!   thesis's Example 2 from its three state matrices, each input rebuilt as
//!   `A0 + E diag(δ_i) F` outside the identification (run by `cargo test`).
//!
//! ## Norm-bounded models
//! ```
//! use faer::mat;
//! use lft_uncertainty::{DeltaStructure, NormBoundedModel};
//! use rand::SeedableRng;
//!
//! // A = [[-1, 0], [0, -2]] + [[0.5], [0]] δ [[1, 0]],  B certain.
//! let model = NormBoundedModel::new(
//!     mat![[-1.0, 0.0], [0.0, -2.0]],
//!     mat![[1.0], [1.0]],
//!     mat![[0.5], [0.0]],
//!     mat![[1.0, 0.0]],
//!     DeltaStructure::scalars(1),
//!     faer::Mat::zeros(2, 0),
//!     faer::Mat::zeros(0, 1),
//!     DeltaStructure::scalars(0),
//! )
//! .unwrap();
//! let (a, _b) = model.evaluate_scalars(&[-1.0], &[]).unwrap();
//! assert_eq!(a[(0, 0)], -1.5);
//!
//! // Monte Carlo draws are reproducible: the caller owns the RNG.
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! let sample = model.sample(&mut rng).unwrap();
//! assert!((sample.a[(0, 0)] + 1.0).abs() <= 0.5);
//!
//! // Two vertices (δ = -1, +1); their convex hull holds every model of the set.
//! let polytope = model.to_polytope(16).unwrap();
//! assert_eq!(polytope.vertices().len(), 2);
//! assert!(polytope.membership(sample.a.as_ref(), sample.b.as_ref(), 1e-12).unwrap().inside);
//! ```

//! ## Black-box identification (Example 2)
//! ```
//! use faer::mat;
//! use lft_uncertainty::{identify, IdentifyOptions};
//! let none = faer::Mat::zeros(2, 0); // Example 2 has no B
//! let models = vec![
//!     (mat![[1.0, 2.0], [0.1, -0.2]], none.clone()),
//!     (mat![[-0.1, 2.0], [0.9, 3.0]], none.clone()),
//!     (mat![[1.1, 2.0], [0.5, 2.0]], none.clone()),
//! ];
//! let id = identify(&models, &IdentifyOptions::default()).unwrap();
//! // A_p = [0.5 2; 0.5 1.4] + [0.6 0 0; 0 0.4 1.6] diag(δ1, δ2, δ3) [1 0; 1 0; 0 1]
//! let e1 = id.model.e1();
//! assert!((e1[(0, 0)] - 0.6).abs() < 1e-15 && (e1[(1, 2)] - 1.6).abs() < 1e-15);
//! assert_eq!(id.model.f1()[(1, 0)], 1.0);
//! // Every input is A0 + E1 Δ_i F1 with |δ| <= 1.
//! assert!(id.verification.max_abs_delta <= 1.0);
//! assert!(id.verification.max_error_a < 1e-15);
//! let delta_of_model_2 = &id.input_deltas[1].delta1;
//! assert_eq!(delta_of_model_2[0], -1.0); // A_2(1,1) = -0.1 is the minimum
//! ```
//!
//! ## Δ structures and the scaling set (2.8)
//! ```
//! use faer::mat;
//! use lft_uncertainty::{Block, DeltaStructure};
//! use rand::SeedableRng;
//! // Δ = blockdiag(δ I2, Δ_full 2x2)
//! let s = DeltaStructure::new(vec![Block::Scalar { size: 2 }, Block::Full { size: 2 }]).unwrap();
//! assert_eq!(s.to_string(), "blockdiag(δI2, Δ2x2)");
//! let delta = s.sample(&mut rand_chacha::ChaCha8Rng::seed_from_u64(4)).unwrap();
//! s.check(delta.as_ref(), 1e-12).unwrap(); // structured, every block of norm <= 1
//! // S = blockdiag(S1 > 0 (2x2, full: δ I commutes with anything), 3 I2) commutes with Δ.
//! let scaling = s.scaling(&[mat![[2.0, 0.5], [0.5, 1.0]], mat![[3.0]]]).unwrap();
//! let gap = &delta * &scaling - &scaling * &delta;
//! assert!(gap.norm_max() < 1e-14);
//! ```
//!
//! ## LFTs and Example 1
//! ```
//! use faer::{c64, mat};
//! use lft_uncertainty::{lower_lft, star_product, LftError, Partitioned, StateSpace};
//! // F_l([1 2; 3 4], 0.1) = 1 + 2 (0.1) (1 - 0.4)^-1 3 = 2.
//! let m = mat![[1.0_f64, 2.0], [3.0, 4.0]];
//! let f = lower_lft(m.as_ref(), mat![[0.1]].as_ref()).unwrap();
//! assert!((f[(0, 0)] - 2.0).abs() < 1e-15);
//! // Δ = 0.25 makes I - M22 Δ = 0: refused, naming σ_min.
//! let err = lower_lft(m.as_ref(), mat![[0.25]].as_ref()).unwrap_err();
//! assert!(matches!(err, LftError::IllPosed { sigma_min, .. } if sigma_min == 0.0));
//! // Example 1: 1/(s + 1) at s = i is (1 - i)/2.
//! let g = StateSpace::new(mat![[-1.0]], mat![[1.0]], mat![[1.0]], mat![[0.0]]).unwrap();
//! let h = g.transfer_at(c64::new(0.0, 1.0)).unwrap();
//! assert!((h[(0, 0)] - c64::new(0.5, -0.5)).norm() < 1e-15);
//! // The star product of [A B; C D] with [0 1; 1 0] (a pass-through) is the system itself.
//! let sys = g.system_matrix();
//! let through = Partitioned::new(mat![[0.0, 1.0], [1.0, 0.0]], 1, 1).unwrap();
//! assert_eq!(star_product(&sys, &through).unwrap().matrix(), sys.matrix());
//! ```
//!
//! ## Polytopes
//! ```
//! use faer::{mat, Mat};
//! use lft_uncertainty::PolytopicModel;
//! let none = Mat::zeros(1, 0);
//! let poly = PolytopicModel::new(vec![(mat![[-1.0]], none.clone()), (mat![[-3.0]], none.clone())]).unwrap();
//! let (a, _) = poly.evaluate(&[0.25, 0.75]).unwrap();
//! assert_eq!(a[(0, 0)], -2.5);
//! let inside = poly.membership(mat![[-2.0]].as_ref(), none.as_ref(), 1e-12).unwrap();
//! assert!(inside.inside && (inside.theta[0] - 0.5).abs() < 1e-12);
//! let outside = poly.membership(mat![[0.0]].as_ref(), none.as_ref(), 1e-12).unwrap();
//! assert!(!outside.inside && outside.distance_lower > 0.1); // a certified "no"
//! ```

#![warn(missing_docs)]

mod error;
mod identify;
mod lft;
mod linalg;
pub mod mu;
mod norm_bounded;
mod polytope;
pub mod report;
pub mod robust;
mod structure;
pub mod study;

pub use error::LftError;
pub use identify::{
    identify, FittedDeltas, Grouping, Identification, IdentifyOptions, IdentifyVerification,
    Matrix, Parameter, ParameterEntry,
};
pub use lft::{
    lower_lft, star_product, upper_lft, well_posedness, Partitioned, StateSpace,
    WELL_POSEDNESS_TOLERANCE,
};
pub use linalg::Scalar;
pub use norm_bounded::{NormBoundedModel, ScalarVertex, UncertainSample, DELTA_CHECK_TOLERANCE};
pub use polytope::{Membership, PolytopicModel, CONVEX_TOLERANCE};
pub use robust::{
    hinf_norm, ray_crossing, upper_bound, Crossing, DestabilizingDelta, FaultParameter, HinfNorm,
    RobustError, RobustProblem, UpperBound, UpperBoundOptions,
};
pub use structure::{Block, DeltaStructure, ScalingBlock, ScalingKind, MAX_SAMPLED_FULL_BLOCK};
