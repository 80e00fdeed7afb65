//! Norm-bounded models (2.6)-(2.7), (B.1): `A = A0 + E1 Δ1 F1`, `B = B0 + E2 Δ2 F2`.

use crate::error::{shape_mismatch, LftError};
use crate::polytope::PolytopicModel;
use crate::structure::{Block, DeltaStructure};
use faer::{Mat, MatRef};
use ftc_core::matrix::{expect_finite, expect_shape};
use ftc_core::LinearModel;
use rand::Rng;

/// Tolerance of the structure and norm check when a model is evaluated at a given Δ:
/// `‖block‖ <= 1 + 1e-12` and off-structure entries below `1e-12` (relative).
pub const DELTA_CHECK_TOLERANCE: f64 = 1e-12;

/// `xdot = (A0 + E1 Δ1 F1) x + (B0 + E2 Δ2 F2) u` with `Δ1`, `Δ2` in their structured unit
/// balls.
///
/// `Δ1` and `Δ2` are independent, as in Appendix B (B.1) and in the Theorem 5 LMI of its
/// listing (separate scalings `S1`, `S2`). A matrix without uncertainty has an `n x 0` E
/// and a `0 x n` (or `0 x m`) F, with an empty structure.
#[derive(Debug, Clone, PartialEq)]
pub struct NormBoundedModel {
    a0: Mat<f64>,
    b0: Mat<f64>,
    e1: Mat<f64>,
    f1: Mat<f64>,
    delta1: DeltaStructure,
    e2: Mat<f64>,
    f2: Mat<f64>,
    delta2: DeltaStructure,
}

/// One draw of the uncertainty and the model it gives.
#[derive(Debug, Clone, PartialEq)]
pub struct UncertainSample {
    /// The drawn `Δ1` (`p1 x q1`), in its structure and unit ball.
    pub delta1: Mat<f64>,
    /// The drawn `Δ2` (`p2 x q2`), in its structure and unit ball.
    pub delta2: Mat<f64>,
    /// `A = A0 + E1 Δ1 F1`, `n x n`.
    pub a: Mat<f64>,
    /// `B = B0 + E2 Δ2 F2`, `n x m`.
    pub b: Mat<f64>,
}

/// A vertex of the box of scalar parameters: every δ at `-1` or `+1`.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarVertex {
    /// One sign per scalar block of `Δ1`.
    pub delta1: Vec<f64>,
    /// One sign per scalar block of `Δ2`.
    pub delta2: Vec<f64>,
}

impl NormBoundedModel {
    /// Builds and checks a model: `A0` is `n x n`, `B0` is `n x m`, `E1` is `n x k1`, `F1`
    /// is `k1 x n`, `E2` is `n x k2`, `F2` is `k2 x m`, `k1`/`k2` the sizes of the
    /// structures.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        a0: Mat<f64>,
        b0: Mat<f64>,
        e1: Mat<f64>,
        f1: Mat<f64>,
        delta1: DeltaStructure,
        e2: Mat<f64>,
        f2: Mat<f64>,
        delta2: DeltaStructure,
    ) -> Result<Self, LftError> {
        let n = a0.nrows();
        expect_shape("A0", a0.as_ref(), n, n, "A0 must be square")?;
        let m = b0.ncols();
        if b0.nrows() != n {
            return Err(shape_mismatch(
                "A0",
                (n, n),
                "B0",
                (b0.nrows(), m),
                "B0 needs one row per state",
            ));
        }
        for (name, mat) in [
            ("A0", &a0),
            ("B0", &b0),
            ("E1", &e1),
            ("F1", &f1),
            ("E2", &e2),
            ("F2", &f2),
        ] {
            expect_finite(name, mat.as_ref())?;
        }
        let k1 = delta1.size();
        let k2 = delta2.size();
        expect_shape(
            "E1",
            e1.as_ref(),
            n,
            k1,
            &format!("A0 is {n}x{n} and Δ1 = {delta1} is {k1}x{k1}"),
        )?;
        expect_shape(
            "F1",
            f1.as_ref(),
            k1,
            n,
            &format!("Δ1 = {delta1} is {k1}x{k1} and A0 is {n}x{n}"),
        )?;
        expect_shape(
            "E2",
            e2.as_ref(),
            n,
            k2,
            &format!("B0 is {n}x{m} and Δ2 = {delta2} is {k2}x{k2}"),
        )?;
        expect_shape(
            "F2",
            f2.as_ref(),
            k2,
            m,
            &format!("Δ2 = {delta2} is {k2}x{k2} and B0 is {n}x{m}"),
        )?;
        Ok(Self {
            a0,
            b0,
            e1,
            f1,
            delta1,
            e2,
            f2,
            delta2,
        })
    }

    /// The model of a model file: `A0 = A`, `B0 = B` and the factors of its
    /// `[uncertainty]` section, with one scalar δ per column of `E1` (and of `E2`), the
    /// reading of Appendix B (B.1): `Δ1 = diag(δ_1..δ_k1)`, `Δ2 = diag(δ_1..δ_k2)`.
    ///
    /// Use [`Self::with_structures`] to declare repeated scalars or full blocks instead.
    pub fn from_linear_model(model: &LinearModel) -> Result<Self, LftError> {
        let n = model.a.nrows();
        let m = model.b.ncols();
        let (e1, f1, e2, f2) = match &model.uncertainty {
            None => (None, None, None, None),
            Some(u) => (u.e1.clone(), u.f1.clone(), u.e2.clone(), u.f2.clone()),
        };
        let e1 = e1.unwrap_or_else(|| Mat::zeros(n, 0));
        let f1 = f1.unwrap_or_else(|| Mat::zeros(0, n));
        let e2 = e2.unwrap_or_else(|| Mat::zeros(n, 0));
        let f2 = f2.unwrap_or_else(|| Mat::zeros(0, m));
        let delta1 = DeltaStructure::scalars(e1.ncols());
        let delta2 = DeltaStructure::scalars(e2.ncols());
        Self::new(
            model.a.clone(),
            model.b.clone(),
            e1,
            f1,
            delta1,
            e2,
            f2,
            delta2,
        )
    }

    /// The same factors with other block structures (their sizes must match E and F).
    pub fn with_structures(
        self,
        delta1: DeltaStructure,
        delta2: DeltaStructure,
    ) -> Result<Self, LftError> {
        Self::new(
            self.a0, self.b0, self.e1, self.f1, delta1, self.e2, self.f2, delta2,
        )
    }

    /// Number of states `n` (rows of `A0`).
    pub fn n_states(&self) -> usize {
        self.a0.nrows()
    }
    /// Number of inputs `m` (columns of `B0`).
    pub fn n_inputs(&self) -> usize {
        self.b0.ncols()
    }
    /// Nominal state matrix `A0`, `n x n` (the centre of the identified envelope).
    pub fn a0(&self) -> MatRef<'_, f64> {
        self.a0.as_ref()
    }
    /// Nominal input matrix `B0`, `n x m`.
    pub fn b0(&self) -> MatRef<'_, f64> {
        self.b0.as_ref()
    }
    /// Left factor `E1` of the A uncertainty, `n x p1` (the output structure `F` of (2.6)).
    pub fn e1(&self) -> MatRef<'_, f64> {
        self.e1.as_ref()
    }
    /// Right factor `F1` of the A uncertainty, `q1 x n` (the thesis's `E1` of (2.6)).
    pub fn f1(&self) -> MatRef<'_, f64> {
        self.f1.as_ref()
    }
    /// Left factor `E2` of the B uncertainty, `n x p2`.
    pub fn e2(&self) -> MatRef<'_, f64> {
        self.e2.as_ref()
    }
    /// Right factor `F2` of the B uncertainty, `q2 x m` (the thesis's `E2` of (2.6)).
    pub fn f2(&self) -> MatRef<'_, f64> {
        self.f2.as_ref()
    }
    /// Block structure of `Δ1` (2.7), a `p1 x q1` block-diagonal set.
    pub fn delta1(&self) -> &DeltaStructure {
        &self.delta1
    }
    /// Block structure of `Δ2` (2.7), a `p2 x q2` block-diagonal set.
    pub fn delta2(&self) -> &DeltaStructure {
        &self.delta2
    }

    /// The factors as the shared `ftc_core` type (for writing a model file); the block
    /// structures are not part of it (a model file means one scalar per column of E).
    pub fn uncertainty_data(&self) -> ftc_core::NormBoundedData {
        let pair = |e: &Mat<f64>, f: &Mat<f64>| {
            if e.ncols() == 0 {
                (None, None)
            } else {
                (Some(e.clone()), Some(f.clone()))
            }
        };
        let (e1, f1) = pair(&self.e1, &self.f1);
        let (e2, f2) = pair(&self.e2, &self.f2);
        ftc_core::NormBoundedData { e1, f1, e2, f2 }
    }

    /// The model as a `LinearModel`: `A = A0`, `B = B0` and the factors (without the block
    /// structures, which a model file reads as one scalar per column of E), with the given
    /// signals, or `x1..`, `u1..` where a list does not have the model's size.
    pub fn to_linear_model(
        &self,
        states: &[ftc_core::Signal],
        inputs: &[ftc_core::Signal],
    ) -> Result<LinearModel, ftc_core::ModelError> {
        let named = |signals: &[ftc_core::Signal], count: usize, prefix: &str| {
            if signals.len() == count {
                signals.to_vec()
            } else {
                (1..=count)
                    .map(|k| ftc_core::Signal::new(format!("{prefix}{k}"), ""))
                    .collect()
            }
        };
        let mut model = LinearModel::new(
            named(states, self.n_states(), "x"),
            named(inputs, self.n_inputs(), "u"),
            self.a0.clone(),
            self.b0.clone(),
        )?;
        let u = self.uncertainty_data();
        model.uncertainty = (u.e1.is_some() || u.e2.is_some()).then_some(u);
        Ok(model)
    }

    /// Number of scalar parameters in `Δ1` and `Δ2` together (the `k` of `2^k` vertices).
    pub fn n_scalar_parameters(&self) -> usize {
        self.delta1.n_scalar_parameters() + self.delta2.n_scalar_parameters()
    }

    /// `(A0 + E1 Δ1 F1, B0 + E2 Δ2 F2)` for Δ1, Δ2 in the set: the structure and the norm
    /// bound are checked (to [`DELTA_CHECK_TOLERANCE`]).
    pub fn evaluate(
        &self,
        delta1: MatRef<'_, f64>,
        delta2: MatRef<'_, f64>,
    ) -> Result<(Mat<f64>, Mat<f64>), LftError> {
        self.delta1
            .check(delta1, DELTA_CHECK_TOLERANCE)
            .map_err(|e| rename_delta(e, "Δ1"))?;
        self.delta2
            .check(delta2, DELTA_CHECK_TOLERANCE)
            .map_err(|e| rename_delta(e, "Δ2"))?;
        Ok(self.evaluate_unchecked(delta1, delta2))
    }

    /// [`Self::evaluate`] for all-scalar structures: one δ per scalar block of each Δ.
    pub fn evaluate_scalars(
        &self,
        deltas1: &[f64],
        deltas2: &[f64],
    ) -> Result<(Mat<f64>, Mat<f64>), LftError> {
        let d1 = self.delta1.scalar_delta(deltas1)?;
        let d2 = self.delta2.scalar_delta(deltas2)?;
        self.evaluate(d1.as_ref(), d2.as_ref())
    }

    fn evaluate_unchecked(
        &self,
        delta1: MatRef<'_, f64>,
        delta2: MatRef<'_, f64>,
    ) -> (Mat<f64>, Mat<f64>) {
        let a = &self.a0 + &self.e1 * delta1 * &self.f1;
        let b = &self.b0 + &self.e2 * delta2 * &self.f2;
        (a, b)
    }

    /// Draws `Δ1`, `Δ2` uniformly from their sets (see [`DeltaStructure::sample`]) and
    /// returns them with the model they give. The caller owns the RNG, so a seeded RNG
    /// makes Monte Carlo campaigns reproducible.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> Result<UncertainSample, LftError> {
        let delta1 = self.delta1.sample(rng)?;
        let delta2 = self.delta2.sample(rng)?;
        let (a, b) = self.evaluate_unchecked(delta1.as_ref(), delta2.as_ref());
        Ok(UncertainSample {
            delta1,
            delta2,
            a,
            b,
        })
    }

    /// The `2^k` vertices of the parameter box (`k` = [`Self::n_scalar_parameters`]),
    /// refused when `2^k > limit` or when a Δ has a full block.
    ///
    /// Vertex `v` sets parameter `i` (the scalar blocks of Δ1, then of Δ2) to `+1` when bit
    /// `i` of `v` is set and to `-1` otherwise.
    pub fn scalar_vertices(&self, limit: usize) -> Result<Vec<ScalarVertex>, LftError> {
        for (which, s) in [("Δ1", &self.delta1), ("Δ2", &self.delta2)] {
            if let Some((block, b)) = s
                .blocks()
                .iter()
                .enumerate()
                .find(|(_, b)| matches!(b, Block::Full { .. }))
            {
                return Err(LftError::FullBlockHasNoVertices {
                    which,
                    block,
                    size: b.size(),
                });
            }
        }
        let k1 = self.delta1.n_scalar_parameters();
        let k = self.n_scalar_parameters();
        let count = vertex_count(k, limit)?;
        Ok((0..count)
            .map(|v| {
                let sign = |i: usize| if (v >> i) & 1 == 1 { 1.0 } else { -1.0 };
                ScalarVertex {
                    delta1: (0..k1).map(sign).collect(),
                    delta2: (k1..k).map(sign).collect(),
                }
            })
            .collect())
    }

    /// The state matrices `A0 + E1 Δ1 F1` at the `2^k1` vertices of the Δ1 box (Δ2 left
    /// out: the polytope of `A` alone, Corollary 1's `A_i`), in the order of
    /// [`Self::scalar_vertices`]; refused when `2^k1 > limit` or Δ1 has a full block.
    pub fn delta1_vertices(&self, limit: usize) -> Result<Vec<Mat<f64>>, LftError> {
        let a_only = Self::new(
            self.a0.clone(),
            self.b0.clone(),
            self.e1.clone(),
            self.f1.clone(),
            self.delta1.clone(),
            Mat::zeros(self.n_states(), 0),
            Mat::zeros(0, self.n_inputs()),
            DeltaStructure::scalars(0),
        )?;
        a_only
            .scalar_vertices(limit)?
            .iter()
            .map(|v| {
                let d1 = self.delta1.scalar_delta(&v.delta1)?;
                Ok(&self.a0 + &self.e1 * &d1 * &self.f1)
            })
            .collect()
    }

    /// The polytopic model (2.12) whose vertices are the models at
    /// [`Self::scalar_vertices`]: since `A` and `B` are affine in each δ, the set of models
    /// of an all-scalar norm-bounded model is exactly this polytope.
    pub fn to_polytope(&self, limit: usize) -> Result<PolytopicModel, LftError> {
        let vertices = self
            .scalar_vertices(limit)?
            .iter()
            .map(|v| {
                let d1 = self.delta1.scalar_delta(&v.delta1)?;
                let d2 = self.delta2.scalar_delta(&v.delta2)?;
                Ok(self.evaluate_unchecked(d1.as_ref(), d2.as_ref()))
            })
            .collect::<Result<Vec<_>, LftError>>()?;
        PolytopicModel::new(vertices)
    }

    /// Convex coordinates of the model at scalar parameters `δ` with respect to
    /// [`Self::to_polytope`]'s vertices: `θ_v = Π_i (1 + s_{v,i} δ_i) / 2` where `s_{v,i}`
    /// is the sign of parameter `i` at vertex `v` (multilinear interpolation).
    pub fn convex_coordinates(
        &self,
        deltas1: &[f64],
        deltas2: &[f64],
        limit: usize,
    ) -> Result<Vec<f64>, LftError> {
        let k1 = self.delta1.n_scalar_parameters();
        let k2 = self.delta2.n_scalar_parameters();
        for (what, found, expected) in [
            ("δ values of Δ1", deltas1.len(), k1),
            ("δ values of Δ2", deltas2.len(), k2),
        ] {
            if found != expected {
                return Err(LftError::Length {
                    what,
                    found,
                    expected,
                    why: "one per scalar block".into(),
                });
            }
        }
        for (which, values) in [("δ of Δ1", deltas1), ("δ of Δ2", deltas2)] {
            if let Some((index, &value)) = values
                .iter()
                .enumerate()
                .find(|(_, d)| d.is_nan() || d.abs() > 1.0 + DELTA_CHECK_TOLERANCE)
            {
                return Err(LftError::ParameterOutOfRange {
                    which,
                    index,
                    value,
                });
            }
        }
        let deltas: Vec<f64> = deltas1.iter().chain(deltas2).copied().collect();
        let count = vertex_count(deltas.len(), limit)?;
        Ok((0..count)
            .map(|v| {
                deltas
                    .iter()
                    .enumerate()
                    .map(|(i, &d)| {
                        let s = if (v >> i) & 1 == 1 { 1.0 } else { -1.0 };
                        (1.0 + s * d.clamp(-1.0, 1.0)) / 2.0
                    })
                    .product()
            })
            .collect())
    }
}

fn vertex_count(k: usize, limit: usize) -> Result<usize, LftError> {
    match 1usize.checked_shl(k as u32) {
        Some(count) if k < usize::BITS as usize && count <= limit => Ok(count),
        _ => Err(LftError::TooManyVertices {
            parameters: k,
            limit,
        }),
    }
}

/// Structure errors name "Δ"; at the model level say which of Δ1, Δ2.
fn rename_delta(e: LftError, which: &str) -> LftError {
    match e {
        LftError::Matrix(ftc_core::MatrixError::Shape {
            rows,
            cols,
            expected_rows,
            expected_cols,
            why,
            ..
        }) => LftError::Matrix(ftc_core::MatrixError::Shape {
            name: which.to_owned(),
            rows,
            cols,
            expected_rows,
            expected_cols,
            why,
        }),
        other => other,
    }
}
