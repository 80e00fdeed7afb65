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

use crate::dense::{axpy, dot, Dense};
use crate::schur::RealSchur;
use faer::c64;

/// Eigenvalues of `T + E` in `T`'s diagonal order (`(re, im)` pairs as [`RealSchur`] keeps
/// them), or `None` when first-order perturbation cannot be trusted to working accuracy:
/// an eigenvalue whose condition number times `‖E‖` is not far below both `‖T‖` and its
/// distance to the other eigenvalues (then the caller computes them afresh).
#[inline(always)]
pub(crate) fn perturbed_eigenvalues(s: &RealSchur, e: &Dense) -> Option<(Vec<f64>, Vec<f64>)> {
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
    let tiny = f64::EPSILON * t_norm;
    // Complex vectors as separate real and imaginary parts, so that the substitutions are
    // real column operations.
    let mut x = Split::zeros(n);
    let mut w = Split::zeros(n);
    let mut ex = Split::zeros(n);
    let mut k = 0;
    while k < n {
        let size = if k + 1 < n && t.at(k + 1, k) != 0.0 {
            2
        } else {
            1
        };
        let lambda = c64::new(s.eig_re[k], s.eig_im[k]);
        right_eigenvector(t, k, size, lambda, tiny, &mut x)?;
        left_eigenvector(t, k, size, lambda, tiny, &mut w)?;
        let end = k + size;
        // w'x: w vanishes above the block and x below it.
        let complex = size == 2;
        let wx = w.dot(&x, k, end, complex);
        // (E x) on w's support, then w'(E x).
        ex.re[k..].fill(0.0);
        ex.im[k..].fill(0.0);
        for j in 0..end {
            let ej = &e.data[j * n + k..(j + 1) * n];
            axpy(x.re[j], ej, &mut ex.re[k..]);
            if size == 2 {
                axpy(x.im[j], ej, &mut ex.im[k..]);
            }
        }
        let wex = w.dot(&ex, k, n, complex);
        let condition2 = x.norm2(0, end, complex) * w.norm2(k, n, complex) / wx.norm_sqr();
        let shift_bound2 = condition2 * e_norm * e_norm;
        // Second-order terms are about shift_bound² / gap: demand both ratios tiny.
        let mut gap2 = f64::INFINITY;
        for j in (0..n).filter(|&j| j != k) {
            gap2 = gap2.min((c64::new(s.eig_re[j], s.eig_im[j]) - lambda).norm_sqr());
        }
        if !shift_bound2.is_finite()
            || shift_bound2 > 1e-16 * t_norm * t_norm
            || shift_bound2 > 1e-12 * gap2
        {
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
        k = end;
    }
    Some((re, im))
}

/// A complex vector as its real and imaginary parts.
struct Split {
    re: Vec<f64>,
    im: Vec<f64>,
}

impl Split {
    fn zeros(n: usize) -> Self {
        Self {
            re: vec![0.0; n],
            im: vec![0.0; n],
        }
    }

    fn get(&self, i: usize) -> c64 {
        c64::new(self.re[i], self.im[i])
    }

    fn set(&mut self, i: usize, v: c64) {
        self.re[i] = v.re;
        self.im[i] = v.im;
    }

    /// `Σ self_i other_i` over `lo..hi` (no conjugation); the imaginary parts are read only
    /// when `complex`.
    fn dot(&self, other: &Split, lo: usize, hi: usize, complex: bool) -> c64 {
        let (ar, br) = (&self.re[lo..hi], &other.re[lo..hi]);
        if !complex {
            return c64::new(dot(ar, br), 0.0);
        }
        let (ai, bi) = (&self.im[lo..hi], &other.im[lo..hi]);
        c64::new(dot(ar, br) - dot(ai, bi), dot(ar, bi) + dot(ai, br))
    }

    fn norm2(&self, lo: usize, hi: usize, complex: bool) -> f64 {
        let r = &self.re[lo..hi];
        if !complex {
            return dot(r, r);
        }
        let i = &self.im[lo..hi];
        dot(r, r) + dot(i, i)
    }
}

/// `x` with `(T - λI) x = 0` for the block of `size` at `k`, nonzero only down to the block's
/// end, by column-oriented back substitution through the blocks above. `None` when a block
/// above has an eigenvalue within roundoff of `λ`.
#[inline(always)]
fn right_eigenvector(
    t: &Dense,
    k: usize,
    size: usize,
    lambda: c64,
    tiny: f64,
    x: &mut Split,
) -> Option<()> {
    let n = t.rows;
    let complex = size == 2;
    x.re.fill(0.0);
    if complex {
        x.im.fill(0.0);
    }
    if size == 1 {
        x.re[k] = 1.0;
    } else {
        // (t_kk - λ) x_k + t_k,k+1 x_k+1 = 0; t_k,k+1 is nonzero in a complex block.
        x.re[k] = t.at(k, k + 1);
        x.set(k + 1, lambda - t.at(k, k));
    }
    // x[..i] accumulates -Σ_j T[.., j] x_j over the solved entries j.
    let subtract_column = |x: &mut Split, j: usize, upto: usize| {
        let tj = &t.data[j * n..j * n + upto];
        let (xr, xi) = (x.re[j], x.im[j]);
        axpy(-xr, tj, &mut x.re[..upto]);
        if complex {
            axpy(-xi, tj, &mut x.im[..upto]);
        }
    };
    for j in k..k + size {
        subtract_column(x, j, k);
    }
    let mut i = k;
    while i > 0 {
        let (i0, p) = if i >= 2 && t.at(i - 1, i - 2) != 0.0 {
            (i - 2, 2)
        } else {
            (i - 1, 1)
        };
        if complex {
            let rhs = [x.get(i0), x.get(i0 + p - 1)];
            let sol = solve_shifted(t, i0, p, lambda, rhs, false, tiny)?;
            for a in 0..p {
                x.set(i0 + a, sol[a]);
            }
        } else {
            let rhs = [x.re[i0], x.re[i0 + p - 1]];
            let sol = solve_shifted_real(t, i0, p, lambda.re, rhs, false, tiny)?;
            x.re[i0..i0 + p].copy_from_slice(&sol[..p]);
        }
        for j in i0..i0 + p {
            subtract_column(x, j, i0);
        }
        i = i0;
    }
    Some(())
}

/// `w` with `w'(T - λI) = 0` (no conjugation: `w'` is the left eigenvector's transpose),
/// nonzero only from the start of the block at `k`, by forward substitution (dot products
/// down the columns of `T`).
#[inline(always)]
fn left_eigenvector(
    t: &Dense,
    k: usize,
    size: usize,
    lambda: c64,
    tiny: f64,
    w: &mut Split,
) -> Option<()> {
    let n = t.rows;
    let complex = size == 2;
    w.re.fill(0.0);
    if complex {
        w.im.fill(0.0);
    }
    if size == 1 {
        w.re[k] = 1.0;
    } else {
        // w_k (t_kk - λ) + w_k+1 t_k+1,k = 0.
        w.re[k] = t.at(k + 1, k);
        w.set(k + 1, lambda - t.at(k, k));
    }
    let mut j0 = k + size;
    while j0 < n {
        let q = if j0 + 1 < n && t.at(j0 + 1, j0) != 0.0 {
            2
        } else {
            1
        };
        let column = |b: usize| &t.data[(j0 + b) * n + k..(j0 + b) * n + j0];
        if complex {
            let mut rhs = [c64::new(0.0, 0.0); 2];
            for b in 0..q {
                rhs[b] = -c64::new(dot(&w.re[k..j0], column(b)), dot(&w.im[k..j0], column(b)));
            }
            let sol = solve_shifted(t, j0, q, lambda, rhs, true, tiny)?;
            for b in 0..q {
                w.set(j0 + b, sol[b]);
            }
        } else {
            let mut rhs = [0.0; 2];
            for b in 0..q {
                rhs[b] = -dot(&w.re[k..j0], column(b));
            }
            let sol = solve_shifted_real(t, j0, q, lambda.re, rhs, true, tiny)?;
            w.re[j0..j0 + q].copy_from_slice(&sol[..q]);
        }
        j0 += q;
    }
    Some(())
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
        return Some([r[0] / d, c64::new(0.0, 0.0)]);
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
    Some([(r[0] * d - r[1] * b) / det, (r[1] * a - r[0] * c) / det])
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
        return Some([r[0] / d, 0.0]);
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
    Some([(r[0] * d - r[1] * b) / det, (r[1] * a - r[0] * c) / det])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dense::{gemm, mul};
    use crate::schur::real_schur;

    fn sample(n: usize, seed: u64) -> Dense {
        let mut s = seed;
        let mut m = Dense::zeros(n, n);
        for v in m.data.iter_mut() {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            *v = ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5;
        }
        m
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
            e.data.iter_mut().for_each(|v| *v *= 1e-9);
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
                // Second-order terms are of order 1e-18 here, roundoff of order 1e-15.
                assert!((g - w).norm() < 1e-13, "n={n}: {g} vs {w}");
                moved = moved.max((o - w).norm());
            }
            // The perturbation itself is far above that tolerance.
            assert!(
                moved > 1e-11,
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
