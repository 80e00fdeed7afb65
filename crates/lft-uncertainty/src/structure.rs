//! The structured uncertainty set (2.7) `Δ = blockdiag(δ_1 I_k1, …, δ_s I_ks, Δ_1, …, Δ_f)`,
//! `‖Δ‖ <= 1`, its sampling, and the commuting scaling set (2.8).

use crate::error::LftError;
use crate::linalg::{largest_singular_value, min_eigenvalue_symmetric};
use faer::{Mat, MatRef};
use rand::Rng;
use std::fmt;

/// Largest full block that [`DeltaStructure::sample`] draws exactly.
///
/// The draw is by rejection on the singular values (see [`DeltaStructure::sample`]); the
/// acceptance rate `E Π_{i<j} |σ_i² - σ_j²|` over the unit cube is 1 for size 1, 1/3 for
/// 2, and about 3e-2, 1e-3 and 8e-6 for 3, 4 and 5 (Monte Carlo estimates, checked by the
/// test `rejection_acceptance_rates_are_as_documented`); it falls like `exp(-c k^2)`.
pub const MAX_SAMPLED_FULL_BLOCK: usize = 5;

/// One diagonal block of Δ.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Block {
    /// A repeated real scalar `δ I_size`, `|δ| <= 1` (one uncertain parameter).
    Scalar {
        /// The repetition `r` of `δ I_r`.
        size: usize,
    },
    /// A full real `size x size` block with spectral norm at most 1.
    Full {
        /// Rows (= columns) of the block.
        size: usize,
    },
}

impl Block {
    /// Rows (= columns) of the block.
    pub fn size(&self) -> usize {
        match *self {
            Block::Scalar { size } | Block::Full { size } => size,
        }
    }
}

impl fmt::Display for Block {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Block::Scalar { size: 1 } => write!(f, "δ"),
            Block::Scalar { size } => write!(f, "δI{size}"),
            Block::Full { size } => write!(f, "Δ{size}x{size}"),
        }
    }
}

/// How the scaling matrix `S` of (2.8) may look on one block of Δ so that `ΔS = SΔ` (2.9).
///
/// A repeated scalar `δ I_k` commutes with every `k x k` matrix, so its scaling block is any
/// symmetric positive definite `S_i`; a full block commutes only with multiples of the
/// identity, so its scaling block is `s_i I`, `s_i > 0`. ((2.8) in the thesis lists the
/// full `S_i` first and sizes both kinds with the `k_i` of the scalar blocks; the pairing
/// here, block by block in the order of Δ, is the one for which (2.9) holds.)
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScalingKind {
    /// A full symmetric positive definite `size x size` block.
    Full,
    /// `s I_size` with `s > 0`.
    ScalarTimesIdentity,
}

/// One block of the scaling set: where it sits and what freedom it has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ScalingBlock {
    /// First row/column of the block inside `S`.
    pub offset: usize,
    /// Rows (= columns) of the block, those of the Δ block it commutes with (2.9).
    pub size: usize,
    /// A full `S_i` (for a full Δ block) or `s_i I` (for a repeated scalar), as in (2.8).
    pub kind: ScalingKind,
}

/// The block structure of Δ: block sizes and kinds, in order along the diagonal.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct DeltaStructure {
    blocks: Vec<Block>,
}

impl fmt::Display for DeltaStructure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "blockdiag(")?;
        for (i, b) in self.blocks.iter().enumerate() {
            if i > 0 {
                write!(f, ", ")?;
            }
            write!(f, "{b}")?;
        }
        write!(f, ")")
    }
}

impl DeltaStructure {
    /// A structure from its blocks; a block of size 0 is refused.
    pub fn new(blocks: Vec<Block>) -> Result<Self, LftError> {
        if let Some(block) = blocks.iter().position(|b| b.size() == 0) {
            return Err(LftError::EmptyBlock { block });
        }
        Ok(Self { blocks })
    }

    /// `diag(δ_1, …, δ_count)`: `count` independent scalar parameters, one per channel (the
    /// Appendix B model and the black-box identification without grouping).
    pub fn scalars(count: usize) -> Self {
        Self {
            blocks: vec![Block::Scalar { size: 1 }; count],
        }
    }

    /// The blocks in order along the diagonal.
    pub fn blocks(&self) -> &[Block] {
        &self.blocks
    }

    /// Rows (= columns) of Δ.
    pub fn size(&self) -> usize {
        self.blocks.iter().map(Block::size).sum()
    }

    /// Number of scalar blocks (uncertain real parameters δ_i).
    pub fn n_scalar_parameters(&self) -> usize {
        self.blocks
            .iter()
            .filter(|b| matches!(b, Block::Scalar { .. }))
            .count()
    }

    /// True when every block is a (possibly repeated) scalar.
    pub fn is_all_scalar(&self) -> bool {
        self.blocks
            .iter()
            .all(|b| matches!(b, Block::Scalar { .. }))
    }

    /// First row/column of each block.
    pub fn offsets(&self) -> Vec<usize> {
        let mut offsets = Vec::with_capacity(self.blocks.len());
        let mut at = 0;
        for b in &self.blocks {
            offsets.push(at);
            at += b.size();
        }
        offsets
    }

    /// Δ of an all-scalar structure from one value per scalar block (`δ_i I_ki` in order).
    ///
    /// Values outside `[-1, 1]` are accepted here (this only assembles); [`Self::check`]
    /// and the model's evaluation refuse them.
    pub fn scalar_delta(&self, deltas: &[f64]) -> Result<Mat<f64>, LftError> {
        if let Some((block, b)) = self
            .blocks
            .iter()
            .enumerate()
            .find(|(_, b)| matches!(b, Block::Full { .. }))
        {
            return Err(LftError::NotAllScalar {
                structure: self.to_string(),
                block,
                size: b.size(),
            });
        }
        if deltas.len() != self.blocks.len() {
            return Err(LftError::Length {
                what: "scalar δ values",
                found: deltas.len(),
                expected: self.blocks.len(),
                why: format!("one per block of {self}"),
            });
        }
        let n = self.size();
        let mut delta = Mat::zeros(n, n);
        for ((&offset, b), &d) in self.offsets().iter().zip(&self.blocks).zip(deltas) {
            for i in 0..b.size() {
                delta[(offset + i, offset + i)] = d;
            }
        }
        Ok(delta)
    }

    /// Checks that `delta` has this structure (zeros off the blocks, equal diagonal inside
    /// scalar blocks) and that every block has norm at most `1 + tolerance`.
    ///
    /// Equality and zeros are checked to `tolerance` relative to the largest entry of Δ
    /// (at least 1).
    pub fn check(&self, delta: MatRef<'_, f64>, tolerance: f64) -> Result<(), LftError> {
        let n = self.size();
        ftc_core::matrix::expect_shape(
            "Δ",
            delta,
            n,
            n,
            &format!("the structure {self} is {n}x{n}"),
        )?;
        ftc_core::matrix::expect_finite("Δ", delta)?;
        let scale = ftc_core::matrix::max_abs(delta).max(1.0);
        let offsets = self.offsets();
        let block_of = |i: usize| offsets.partition_point(|&o| o <= i) - 1;
        for j in 0..n {
            for i in 0..n {
                let (bi, bj) = (block_of(i), block_of(j));
                let value = delta[(i, j)];
                let off_block = bi != bj;
                let off_scalar_diagonal =
                    bi == bj && i != j && matches!(self.blocks[bi], Block::Scalar { .. });
                if (off_block || off_scalar_diagonal) && value.abs() > tolerance * scale {
                    return Err(LftError::NotInStructure {
                        row: i + 1,
                        col: j + 1,
                        value,
                        structure: self.to_string(),
                        why: if off_block {
                            "entries outside the diagonal blocks must be 0"
                        } else {
                            "a repeated scalar block δI is diagonal"
                        },
                    });
                }
            }
        }
        for (block, (b, &offset)) in self.blocks.iter().zip(&offsets).enumerate() {
            let k = b.size();
            let sub = delta.submatrix(offset, offset, k, k);
            let norm = match b {
                Block::Scalar { .. } => {
                    let d = sub[(0, 0)];
                    for i in 1..k {
                        if (sub[(i, i)] - d).abs() > tolerance * scale {
                            return Err(LftError::NotInStructure {
                                row: offset + i + 1,
                                col: offset + i + 1,
                                value: sub[(i, i)],
                                structure: self.to_string(),
                                why: "a repeated scalar block δI has equal diagonal entries",
                            });
                        }
                    }
                    d.abs()
                }
                Block::Full { .. } => largest_singular_value(sub),
            };
            if norm > 1.0 + tolerance {
                return Err(LftError::OutsideUnitBall {
                    block,
                    kind: b.to_string(),
                    norm,
                });
            }
        }
        Ok(())
    }

    /// Draws Δ uniformly from the set: each scalar δ uniform on `[-1, 1]`, each full block
    /// uniform (Lebesgue measure) on the unit spectral-norm ball, all independent.
    ///
    /// A full block is drawn as `U diag(σ) V'` with `U`, `V` Haar-distributed orthogonal
    /// matrices (Gram-Schmidt on Gaussian matrices) and `σ` from the singular-value
    /// density of the uniform ball, `∝ Π_{i<j} |σ_i² - σ_j²|` on `[0, 1]^k` (the Jacobian of
    /// the real SVD of a square matrix), by rejection from the uniform cube. This is exact;
    /// blocks above [`MAX_SAMPLED_FULL_BLOCK`] are refused because the rejection would
    /// take too long.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> Result<Mat<f64>, LftError> {
        for b in &self.blocks {
            if let Block::Full { size } = *b {
                if size > MAX_SAMPLED_FULL_BLOCK {
                    return Err(LftError::FullBlockTooLargeToSample {
                        size,
                        max: MAX_SAMPLED_FULL_BLOCK,
                    });
                }
            }
        }
        let n = self.size();
        let mut delta = Mat::zeros(n, n);
        for (b, offset) in self.blocks.iter().zip(self.offsets()) {
            match *b {
                Block::Scalar { size } => {
                    let d: f64 = rng.random_range(-1.0..=1.0);
                    for i in 0..size {
                        delta[(offset + i, offset + i)] = d;
                    }
                }
                Block::Full { size } => {
                    let block = sample_spectral_ball(size, rng);
                    delta
                        .submatrix_mut(offset, offset, size, size)
                        .copy_from(&block);
                }
            }
        }
        Ok(delta)
    }

    /// The blocks of the commuting scaling set (2.8), in the order of Δ's blocks.
    pub fn scaling_blocks(&self) -> Vec<ScalingBlock> {
        self.blocks
            .iter()
            .zip(self.offsets())
            .map(|(b, offset)| ScalingBlock {
                offset,
                size: b.size(),
                kind: match b {
                    Block::Scalar { .. } => ScalingKind::Full,
                    Block::Full { .. } => ScalingKind::ScalarTimesIdentity,
                },
            })
            .collect()
    }

    /// Assembles a member `S` of the scaling set (2.8) from one part per block: a symmetric
    /// positive definite `k x k` matrix for a scalar block `δ I_k`, a `1 x 1` positive
    /// number `s` (giving `s I_k`) for a full block. `ΔS = SΔ` (2.9) then holds for every Δ
    /// of this structure.
    pub fn scaling(&self, parts: &[Mat<f64>]) -> Result<Mat<f64>, LftError> {
        if parts.len() != self.blocks.len() {
            return Err(LftError::Length {
                what: "scaling blocks",
                found: parts.len(),
                expected: self.blocks.len(),
                why: format!("one per block of {self}"),
            });
        }
        let n = self.size();
        let mut s = Mat::zeros(n, n);
        for (block, ((b, offset), part)) in self
            .blocks
            .iter()
            .zip(self.offsets())
            .zip(parts)
            .enumerate()
        {
            let k = b.size();
            let name = format!("scaling block {block}");
            match b {
                Block::Scalar { .. } => {
                    ftc_core::matrix::expect_shape(
                        &name,
                        part.as_ref(),
                        k,
                        k,
                        &format!("block {block} of Δ is {b}"),
                    )?;
                    ftc_core::matrix::expect_symmetric(&name, part.as_ref(), 1e-12)?;
                    let min_eig = min_eigenvalue_symmetric(part.as_ref());
                    if min_eig.is_nan() || min_eig <= 0.0 {
                        return Err(LftError::InvalidOption {
                            name: "scaling block (smallest eigenvalue)",
                            value: min_eig,
                            why: "a scaling block must be positive definite",
                        });
                    }
                    s.submatrix_mut(offset, offset, k, k).copy_from(part);
                }
                Block::Full { .. } => {
                    ftc_core::matrix::expect_shape(
                        &name,
                        part.as_ref(),
                        1,
                        1,
                        &format!("block {block} of Δ is the full block {b}, scaled by s I"),
                    )?;
                    let v = part[(0, 0)];
                    if !(v > 0.0 && v.is_finite()) {
                        return Err(LftError::InvalidOption {
                            name: "scaling factor s",
                            value: v,
                            why: "s must be positive and finite",
                        });
                    }
                    for i in 0..k {
                        s[(offset + i, offset + i)] = v;
                    }
                }
            }
        }
        Ok(s)
    }
}

/// A standard normal draw (Box-Muller; `rand` itself has no normal distribution).
pub(crate) fn standard_normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    let u1 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// A Haar-distributed orthogonal `k x k` matrix: Gram-Schmidt (QR with positive `R`
/// diagonal) of a Gaussian matrix. Twice-iterated Gram-Schmidt keeps it orthogonal to
/// working precision.
fn haar_orthogonal<R: Rng + ?Sized>(k: usize, rng: &mut R) -> Mat<f64> {
    loop {
        let mut q = Mat::from_fn(k, k, |_, _| standard_normal(rng));
        let mut ok = true;
        for j in 0..k {
            for _ in 0..2 {
                for p in 0..j {
                    let dot: f64 = (0..k).map(|i| q[(i, p)] * q[(i, j)]).sum();
                    for i in 0..k {
                        q[(i, j)] -= dot * q[(i, p)];
                    }
                }
            }
            let norm = (0..k).map(|i| q[(i, j)] * q[(i, j)]).sum::<f64>().sqrt();
            if norm < 1e-8 {
                ok = false; // probability zero; draw again
                break;
            }
            for i in 0..k {
                q[(i, j)] /= norm;
            }
        }
        if ok {
            return q;
        }
    }
}

fn sample_spectral_ball<R: Rng + ?Sized>(k: usize, rng: &mut R) -> Mat<f64> {
    let sigma: Vec<f64> = loop {
        let s: Vec<f64> = (0..k).map(|_| rng.random::<f64>()).collect();
        let mut density = 1.0;
        for i in 0..k {
            for j in i + 1..k {
                density *= (s[i] * s[i] - s[j] * s[j]).abs();
            }
        }
        // Each factor is at most 1, so the density is bounded by 1 on the cube.
        if rng.random::<f64>() < density {
            break s;
        }
    };
    let u = haar_orthogonal(k, rng);
    let v = haar_orthogonal(k, rng);
    Mat::from_fn(k, k, |i, j| {
        (0..k).map(|p| u[(i, p)] * sigma[p] * v[(j, p)]).sum()
    })
}
