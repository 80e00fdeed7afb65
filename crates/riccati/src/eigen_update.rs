//! Eigenvalues of `T + E` for a real Schur form `T` and a tiny perturbation `E`, to first
//! order, with a check that first order is enough.
//!
//! The CARE solver's Newton step computes the real Schur form of the closed loop
//! `A - G X₀` and then moves `X₀` by a correction `Δ` of a few units in the last place of
//! `X`. The closed loop of the returned `X₀ + Δ` is `Z (T + E) Z'` with `E = -Z'GΔZ`, so its
//! eigenvalues are those of `T` moved by `w'Ex / w'x` (`x`, `w'` the right and left
//! eigenvectors of `T`), with an error of second order in `‖E‖`. That costs one triangular
//! eigenvector pair per eigenvalue instead of a second QR iteration.

// Index loops mirror the substitutions, which is what makes them checkable.
#![allow(clippy::needless_range_loop)]

use crate::dense::{dot_fixed, Dense};
use crate::schur::{diagonal_blocks, RealSchur};
use faer::c64;

/// Eigenvalues of `T + E` in `T`'s diagonal order (`(re, im)` pairs as [`RealSchur`] keeps
/// them), or `None` when first-order perturbation cannot be trusted to working accuracy:
/// an eigenvalue whose first-order shift bound `κ‖E‖` (`κ` its condition number), squared
/// over its distance to the other eigenvalues, is not below a tenth of a rounding of `‖T‖`,
/// or `n > 64` (then the caller computes them afresh).
#[inline(always)]
pub(crate) fn perturbed_eigenvalues(s: &RealSchur, e: &Dense) -> Option<(Vec<f64>, Vec<f64>)> {
    // Vectors of a fixed length N >= n (zero-padded), so that every column operation of the
    // substitutions is a few whole vector instructions.
    match s.t.rows {
        10 => update::<10>(s, e),
        0..=4 => update::<4>(s, e),
        5..=8 => update::<8>(s, e),
        11..=12 => update::<12>(s, e),
        13..=16 => update::<16>(s, e),
        17..=24 => update::<24>(s, e),
        25..=32 => update::<32>(s, e),
        33..=48 => update::<48>(s, e),
        49..=64 => update::<64>(s, e),
        _ => None,
    }
}

/// The columns of a matrix zero-padded to `N` rows (at `N` rows, its own storage).
enum Columns<'a, const N: usize> {
    Own(&'a [f64]),
    Padded(Vec<[f64; N]>),
}

impl<'a, const N: usize> Columns<'a, N> {
    fn of(m: &'a Dense) -> Self {
        if m.rows == N {
            Self::Own(&m.data)
        } else {
            Self::Padded((0..m.cols).map(|j| padded(m, j)).collect())
        }
    }

    #[inline(always)]
    fn col(&self, j: usize) -> &[f64; N] {
        match self {
            Self::Own(d) => d[j * N..(j + 1) * N].try_into().expect("column of N rows"),
            Self::Padded(v) => &v[j],
        }
    }
}

/// A column of a matrix zero-padded to `N` rows.
#[inline(always)]
fn padded<const N: usize>(m: &Dense, j: usize) -> [f64; N] {
    let mut c = [0.0; N];
    c[..m.rows].copy_from_slice(&m.data[j * m.rows..(j + 1) * m.rows]);
    c
}

#[inline(always)]
fn axpy_n<const N: usize>(alpha: f64, x: &[f64; N], y: &mut [f64; N]) {
    for i in 0..N {
        y[i] += alpha * x[i];
    }
}

/// A complex vector as its real and imaginary parts (the imaginary part unused, and zero,
/// for a real eigenvalue).
struct Split<const N: usize> {
    re: [f64; N],
    im: [f64; N],
}

impl<const N: usize> Split<N> {
    fn zero() -> Self {
        Self {
            re: [0.0; N],
            im: [0.0; N],
        }
    }

    fn get(&self, i: usize) -> c64 {
        c64::new(self.re[i], self.im[i])
    }

    fn set(&mut self, i: usize, v: c64) {
        self.re[i] = v.re;
        self.im[i] = v.im;
    }

    /// `Σ self_i other_i` (no conjugation).
    fn dot(&self, other: &Split<N>, complex: bool) -> c64 {
        if !complex {
            return c64::new(dot_fixed(&self.re, &other.re), 0.0);
        }
        c64::new(
            dot_fixed(&self.re, &other.re) - dot_fixed(&self.im, &other.im),
            dot_fixed(&self.re, &other.im) + dot_fixed(&self.im, &other.re),
        )
    }

    fn norm2(&self, complex: bool) -> f64 {
        let r = dot_fixed(&self.re, &self.re);
        if complex {
            r + dot_fixed(&self.im, &self.im)
        } else {
            r
        }
    }

    /// `self -= v · column` on the whole (padded) length.
    fn subtract(&mut self, v: c64, column: &[f64; N], complex: bool) {
        axpy_n(-v.re, column, &mut self.re);
        if complex {
            axpy_n(-v.im, column, &mut self.im);
        }
    }
}

#[inline(always)]
fn update<const N: usize>(s: &RealSchur, e: &Dense) -> Option<(Vec<f64>, Vec<f64>)> {
    let t = &s.t;
    let n = t.rows;
    let e_norm = e.norm_fro();
    let t_norm = t.norm_fro();
    if !e_norm.is_finite() || !t_norm.is_finite() {
        return None;
    }
    let (mut re, mut im) = (s.eig_re.clone(), s.eig_im.clone());
    if e_norm == 0.0 {
        return Some((re, im));
    }
    let form = Triangular {
        t,
        cols: Columns::<N>::of(t),
        blocks: diagonal_blocks(t),
        tiny: f64::EPSILON * t_norm,
    };
    let e_cols = Columns::<N>::of(e);
    for (bi, &(k, size)) in form.blocks.iter().enumerate() {
        let complex = size == 2;
        let lambda = c64::new(s.eig_re[k], s.eig_im[k]);
        let x = form.right_eigenvector(bi, lambda)?;
        let w = form.left_eigenvector(bi, lambda)?;
        // w vanishes above the block and x below it; E x on the whole length.
        let wx = w.dot(&x, complex);
        let mut ex = Split::<N>::zero();
        for j in 0..k + size {
            ex.subtract(-x.get(j), e_cols.col(j), complex);
        }
        let wex = w.dot(&ex, complex);
        let condition2 = x.norm2(complex) * w.norm2(complex) / wx.norm_sqr();
        let shift_bound2 = condition2 * e_norm * e_norm;
        // The neglected second-order term is about shift_bound² / gap (gap: the distance to
        // the nearest other eigenvalue): it must stay below a tenth of one rounding of
        // ‖T‖, the accuracy a fresh QR would give.
        let mut gap2 = f64::INFINITY;
        for j in (0..n).filter(|&j| j != k) {
            gap2 = gap2.min((c64::new(s.eig_re[j], s.eig_im[j]) - lambda).norm_sqr());
        }
        let allowed = 0.1 * f64::EPSILON * t_norm * gap2.sqrt();
        if shift_bound2.is_nan() || shift_bound2 > allowed {
            return None;
        }
        let moved = lambda + wex / wx;
        re[k] = moved.re;
        if size == 1 {
            // Real eigenvectors and a real E: the shift is real.
            im[k] = 0.0;
        } else {
            im[k] = moved.im;
            re[k + 1] = moved.re;
            im[k + 1] = -moved.im;
        }
    }
    Some((re, im))
}

/// A quasi-triangular `T` with what both eigenvector substitutions read: its zero-padded
/// columns, its diagonal blocks, and the threshold below which a shifted block is singular.
struct Triangular<'a, const N: usize> {
    t: &'a Dense,
    cols: Columns<'a, N>,
    blocks: Vec<(usize, usize)>,
    tiny: f64,
}

impl<const N: usize> Triangular<'_, N> {
    /// `x` with `(T - λI) x = 0` for block `bi`, nonzero only down to the block's end, by
    /// back substitution through the blocks above. Each solved block's columns are subtracted
    /// from the whole vector (zero below the block; the block's own entries are put back), and
    /// what remains above is the next block's right-hand side. `None` when a block above has
    /// an eigenvalue within roundoff of `λ`.
    #[inline(always)]
    fn right_eigenvector(&self, bi: usize, lambda: c64) -> Option<Split<N>> {
        let (t, t_cols, blocks, tiny) = (self.t, &self.cols, &self.blocks, self.tiny);
        let (k, size) = blocks[bi];
        let complex = size == 2;
        let mut x = Split::<N>::zero();
        let mut solved = [c64::new(0.0, 0.0); 2];
        if size == 1 {
            solved[0] = c64::new(1.0, 0.0);
        } else {
            // (t_kk - λ) x_k + t_k,k+1 x_k+1 = 0; t_k,k+1 is nonzero in a complex block.
            solved = [c64::new(t.at(k, k + 1), 0.0), lambda - t.at(k, k)];
        }
        // Above the block, x accumulates -Σ T[.., j] x_j over the solved columns j: first the
        // block's own, then each block's as it is solved. The columns also touch the block they
        // belong to, whose solved entries are put back.
        for a in 0..size {
            x.subtract(solved[a], t_cols.col(k + a), complex);
        }
        for a in 0..size {
            x.set(k + a, solved[a]);
        }
        for &(i0, p) in blocks[..bi].iter().rev() {
            let rhs = [x.get(i0), x.get(i0 + p - 1)];
            let sol = solve_block(t, i0, p, lambda, rhs, false, tiny, complex)?;
            for a in 0..p {
                x.subtract(sol[a], t_cols.col(i0 + a), complex);
            }
            for a in 0..p {
                x.set(i0 + a, sol[a]);
            }
        }
        Some(x)
    }

    /// `w` with `w'(T - λI) = 0` (no conjugation: `w'` is the left eigenvector's transpose),
    /// nonzero only from the start of block `bi`, by forward substitution (dot products of the
    /// zero-padded `w` with whole columns of `T`).
    #[inline(always)]
    fn left_eigenvector(&self, bi: usize, lambda: c64) -> Option<Split<N>> {
        let (t, t_cols, blocks, tiny) = (self.t, &self.cols, &self.blocks, self.tiny);
        let (k, size) = blocks[bi];
        let complex = size == 2;
        let mut w = Split::<N>::zero();
        if size == 1 {
            w.re[k] = 1.0;
        } else {
            // w_k (t_kk - λ) + w_k+1 t_k+1,k = 0.
            w.re[k] = t.at(k + 1, k);
            w.set(k + 1, lambda - t.at(k, k));
        }
        for &(j0, q) in &blocks[bi + 1..] {
            // The unsolved entries of w are still zero, so whole-column dots sum over k..j0.
            let mut rhs = [c64::new(0.0, 0.0); 2];
            for b in 0..q {
                let col = t_cols.col(j0 + b);
                rhs[b] = if complex {
                    -c64::new(dot_fixed(&w.re, col), dot_fixed(&w.im, col))
                } else {
                    c64::new(-dot_fixed(&w.re, col), 0.0)
                };
            }
            let sol = solve_block(t, j0, q, lambda, rhs, true, tiny, complex)?;
            for b in 0..q {
                w.set(j0 + b, sol[b]);
            }
        }
        Some(w)
    }
}

/// [`solve_shifted`], or [`solve_shifted_real`] for a real `λ` (`complex` false: the
/// substitution of a real eigenvalue stays real).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn solve_block(
    t: &Dense,
    i0: usize,
    p: usize,
    lambda: c64,
    r: [c64; 2],
    transpose: bool,
    tiny: f64,
    complex: bool,
) -> Option<[c64; 2]> {
    if complex {
        return solve_shifted(t, i0, p, lambda, r, transpose, tiny);
    }
    let v = solve_shifted_real(t, i0, p, lambda.re, [r[0].re, r[1].re], transpose, tiny)?;
    Some([c64::new(v[0], 0.0), c64::new(v[1], 0.0)])
}

/// Solves `(T_bb - λI) v = r` (or its transpose) for the diagonal block at `i0` of size `p`.
#[inline(always)]
fn solve_shifted(
    t: &Dense,
    i0: usize,
    p: usize,
    lambda: c64,
    r: [c64; 2],
    transpose: bool,
    tiny: f64,
) -> Option<[c64; 2]> {
    if p == 1 {
        let d = t.at(i0, i0) - lambda;
        if d.norm_sqr() <= tiny * tiny {
            return None;
        }
        // The reciprocal does not depend on r, so it is computed off the substitution's
        // serial chain, which then carries a multiplication instead of a division.
        return Some([r[0] * d.inv(), c64::new(0.0, 0.0)]);
    }
    let a = t.at(i0, i0) - lambda;
    let d = t.at(i0 + 1, i0 + 1) - lambda;
    let (b, c) = if transpose {
        (t.at(i0 + 1, i0), t.at(i0, i0 + 1))
    } else {
        (t.at(i0, i0 + 1), t.at(i0 + 1, i0))
    };
    // [a b; c d] v = r by Cramer's rule (2x2, complex).
    let det = a * d - b * c;
    let scale = a.norm() + d.norm() + b.abs() + c.abs();
    if det.norm() <= tiny * scale {
        return None;
    }
    let inv_det = det.inv();
    Some([
        (r[0] * d - r[1] * b) * inv_det,
        (r[1] * a - r[0] * c) * inv_det,
    ])
}

/// [`solve_shifted`] for a real `λ` (the eigenvectors of a real eigenvalue are real).
#[inline(always)]
fn solve_shifted_real(
    t: &Dense,
    i0: usize,
    p: usize,
    lambda: f64,
    r: [f64; 2],
    transpose: bool,
    tiny: f64,
) -> Option<[f64; 2]> {
    if p == 1 {
        let d = t.at(i0, i0) - lambda;
        if d.abs() <= tiny {
            return None;
        }
        return Some([r[0] * (1.0 / d), 0.0]);
    }
    let a = t.at(i0, i0) - lambda;
    let d = t.at(i0 + 1, i0 + 1) - lambda;
    let (b, c) = if transpose {
        (t.at(i0 + 1, i0), t.at(i0, i0 + 1))
    } else {
        (t.at(i0, i0 + 1), t.at(i0 + 1, i0))
    };
    let det = a * d - b * c;
    if det.abs() <= tiny * (a.abs() + d.abs() + b.abs() + c.abs()) {
        return None;
    }
    let inv_det = 1.0 / det;
    Some([
        (r[0] * d - r[1] * b) * inv_det,
        (r[1] * a - r[0] * c) * inv_det,
    ])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dense::{gemm, mul};
    use crate::schur::real_schur;

    fn sample(n: usize, seed: u64) -> Dense {
        crate::dense::sample(n, n, seed)
    }

    fn sorted(re: &[f64], im: &[f64]) -> Vec<c64> {
        let mut v: Vec<c64> = re.iter().zip(im).map(|(&r, &i)| c64::new(r, i)).collect();
        crate::care::sort_poles(&mut v);
        v
    }

    /// The first-order update of `Z'AZ + E` agrees with a fresh QR of `A + Z E Z'` to within
    /// roundoff, and with the unperturbed eigenvalues only to within the perturbation.
    #[test]
    fn first_order_update_matches_a_fresh_eigenvalue_computation() {
        for (n, seed) in [(6, 3), (10, 7), (10, 11), (13, 5)] {
            let a = sample(n, seed);
            let s = real_schur(&a, true).unwrap();
            let e_small = sample(n, seed + 100);
            let mut e = e_small.clone();
            e.data.iter_mut().for_each(|v| *v *= 3e-11);
            // A + Z E Z' has Schur-basis matrix T + E.
            let ze = mul(&s.z, false, &e, false);
            let mut perturbed = a.clone();
            gemm(1.0, &ze, false, &s.z, true, 1.0, &mut perturbed);
            let fresh = real_schur(&perturbed, false).unwrap();
            let (re, im) = perturbed_eigenvalues(&s, &e).expect("well conditioned");
            let (got, want, old) = (
                sorted(&re, &im),
                sorted(&fresh.eig_re, &fresh.eig_im),
                sorted(&s.eig_re, &s.eig_im),
            );
            let mut moved = 0.0f64;
            for ((g, w), o) in got.iter().zip(&want).zip(&old) {
                // Second-order terms are of order 1e-20 here, roundoff of order 1e-15.
                assert!((g - w).norm() < 2e-14, "n={n}: {g} vs {w}");
                moved = moved.max((o - w).norm());
            }
            // The perturbation itself is far above that tolerance.
            assert!(
                moved > 1e-12,
                "n={n}: the test perturbation moved nothing ({moved})"
            );
        }
    }

    #[test]
    fn a_double_eigenvalue_is_left_to_the_caller() {
        // T = diag(1, 1, -2) in Schur form: the repeated eigenvalue has no gap.
        let a = Dense::from_fn(3, 3, |i, j| match (i, j) {
            (0, 0) | (1, 1) => 1.0,
            (2, 2) => -2.0,
            (0, 1) => 0.5,
            _ => 0.0,
        });
        let s = real_schur(&a, true).unwrap();
        let e = Dense::from_fn(3, 3, |i, j| 1e-12 * (1.0 + i as f64 + 2.0 * j as f64));
        assert!(perturbed_eigenvalues(&s, &e).is_none());
        // No perturbation: the eigenvalues of T as they are.
        let (re, _) = perturbed_eigenvalues(&s, &Dense::zeros(3, 3)).unwrap();
        assert_eq!(re, s.eig_re);
    }
}
