//! Continuous Lyapunov equation `A' X + X A + Q = 0` by Bartels-Stewart.

// Index loops mirror the published algorithms line by line, which is what makes them checkable.
#![allow(clippy::needless_range_loop)]

use crate::dense::{dot, gemm, mul, Dense};
use crate::schur::{diagonal_blocks, real_schur, RealSchur};
use crate::{check_finite, check_square, RiccatiError};
use faer::{Mat, MatRef};

/// Solves `A' X + X A + Q = 0` for `X` (symmetric when `Q` is).
///
/// The equation has a unique solution exactly when no two eigenvalues of `A` sum to zero;
/// when two nearly do, the error names them. For stable `A` and `Q >= 0`, `X >= 0` is the
/// observability-type Gramian `∫ e^{A't} Q e^{At} dt`.
///
/// ```
/// use faer::mat;
/// let a = mat![[-1.0, 2.0], [0.0, -3.0]];
/// let q = mat![[1.0, 0.0], [0.0, 1.0]];
/// let x = riccati::solve_lyapunov(a.as_ref(), q.as_ref()).unwrap();
/// let res = a.transpose() * &x + &x * &a + &q;
/// assert!(res.norm_max() < 1e-14);
/// ```
pub fn solve_lyapunov(a: MatRef<'_, f64>, q: MatRef<'_, f64>) -> Result<Mat<f64>, RiccatiError> {
    let n = check_square("A", a)?;
    crate::expect_shape("Q", q, n, n, "Q must match A")?;
    check_finite("A", a)?;
    check_finite("Q", q)?;
    let a = Dense::from_faer(a);
    let q = Dense::from_faer(q);
    let schur = real_schur(&a, true).map_err(|_| RiccatiError::SchurFailed { n })?;
    Ok(lyapunov_with_schur(&schur, &q)?.to_faer())
}

/// Bartels-Stewart given the real Schur form of `A`: `X = Z Y Z'` with `T' Y + Y T = -Z' Q Z`.
#[inline(always)]
pub(crate) fn lyapunov_with_schur(s: &RealSchur, q: &Dense) -> Result<Dense, RiccatiError> {
    let n = s.t.rows;
    let t = &s.t;
    // C = -Z' Q Z
    let qz = mul(q, false, &s.z, false);
    let mut c = Dense::zeros(n, n);
    gemm(-1.0, &s.z, true, &qz, false, 0.0, &mut c);
    // Only a symmetric Q gives a symmetric X; then half the blocks suffice.
    // (No early exit: a symmetric Q, the common case, is read whole anyway.)
    let mut symmetric = true;
    for j in 0..n {
        for i in 0..j {
            symmetric &= q.at(i, j) == q.at(j, i);
        }
    }
    if symmetric {
        c.symmetrize();
    }
    let y = solve_quasi_triangular(t, &s.eig_re, &s.eig_im, c, symmetric)?;
    let zy = mul(&s.z, false, &y, false);
    let mut x = mul(&zy, false, &s.z, true);
    if symmetric {
        x.symmetrize();
    }
    Ok(x)
}

/// Solves `T' Y + Y T = C` block by block for upper quasi-triangular `T`, overwriting `C`.
///
/// Block (i, j) needs the blocks above it in column j and left of it in row i:
/// `T_ii' Y_ij + Y_ij T_jj = C_ij - Σ_{k<i} T_ki' Y_kj - Σ_{k<j} Y_ik T_kj`.
/// When `symmetric`, only `j >= i` is solved and the lower part is mirrored.
#[inline(always)]
fn solve_quasi_triangular(
    t: &Dense,
    eig_re: &[f64],
    eig_im: &[f64],
    mut c: Dense,
    symmetric: bool,
) -> Result<Dense, RiccatiError> {
    let n = t.rows;
    let blocks = diagonal_blocks(t);
    let t_norm = t.norm_fro().max(f64::MIN_POSITIVE);
    for (bi, &(i0, p)) in blocks.iter().enumerate() {
        let j_start = if symmetric { bi } else { 0 };
        for &(j0, qn) in &blocks[j_start..] {
            // rhs = C_ij - Σ_{k<i0} T[k, i]' Y[k, j] - Σ_{k<j0} Y[i, k] T[k, j]
            let mut rhs = [[0.0f64; 2]; 2];
            for (a, row) in rhs.iter_mut().enumerate().take(p) {
                for (b, v) in row.iter_mut().enumerate().take(qn) {
                    let (ii, jj) = (i0 + a, j0 + b);
                    let mut acc = c.at(ii, jj);
                    if symmetric {
                        // Y(ii, k) = Y(k, ii) for every k < j0 is already in column ii
                        // (solved above, or mirrored), so both sums are contiguous dots.
                        let (td, cd) = (&t.data, &c.data);
                        acc -= dot(&td[ii * n..ii * n + i0], &cd[jj * n..jj * n + i0]);
                        acc -= dot(&cd[ii * n..ii * n + j0], &td[jj * n..jj * n + j0]);
                    } else {
                        for k in 0..i0 {
                            acc -= t.at(k, ii) * c.at(k, jj);
                        }
                        for k in 0..j0 {
                            acc -= c.at(ii, k) * t.at(k, jj);
                        }
                    }
                    *v = acc;
                }
            }
            let sol = small_sylvester(t, i0, p, j0, qn, rhs).ok_or_else(|| {
                RiccatiError::LyapunovSingular {
                    lambda: (eig_re[i0], eig_im[i0]),
                    mu: (eig_re[j0], eig_im[j0]),
                    relative_gap: ((eig_re[i0] + eig_re[j0]).abs()) / t_norm,
                }
            })?;
            for a in 0..p {
                for b in 0..qn {
                    *c.at_mut(i0 + a, j0 + b) = sol[a][b];
                    if symmetric {
                        *c.at_mut(j0 + b, i0 + a) = sol[a][b];
                    }
                }
            }
        }
    }
    Ok(c)
}

/// Solves `T_ii' Z + Z T_jj = R` for a `p x q` block (p, q in {1, 2}) through its Kronecker
/// form with complete pivoting. `None` when singular to working precision, i.e. when an
/// eigenvalue of `T_ii` and one of `T_jj` sum to (nearly) zero.
#[inline(always)]
fn small_sylvester(
    t: &Dense,
    i0: usize,
    p: usize,
    j0: usize,
    q: usize,
    r: [[f64; 2]; 2],
) -> Option<[[f64; 2]; 2]> {
    if p == 1 && q == 1 {
        // The common case of two real eigenvalues: the general path below for a 1x1
        // system, without its loops (same pivot test, same division).
        let sum = t.at(i0, i0) + t.at(j0, j0);
        if sum.abs() <= f64::EPSILON * sum.abs().max(f64::MIN_POSITIVE) * 4.0 {
            return None;
        }
        return Some([[r[0][0] / sum, 0.0], [0.0, 0.0]]);
    }
    if p * q == 2 {
        // One 1x1 and one 2x2 block: a 2x2 system M z = r with M = T_jj' + t_ii I (row
        // vector z) or M = T_ii' + t_jj I (column vector z), entry (u, v) of M being the
        // coefficient of unknown v in equation u, as in the Kronecker form below.
        let (block, shift) = if p == 1 {
            (j0, t.at(i0, i0))
        } else {
            (i0, t.at(j0, j0))
        };
        let entry =
            |u: usize, v: usize| t.at(block + v, block + u) + if u == v { shift } else { 0.0 };
        let m = [[entry(0, 0), entry(0, 1)], [entry(1, 0), entry(1, 1)]];
        let rhs = if p == 1 {
            [r[0][0], r[0][1]]
        } else {
            [r[0][0], r[1][0]]
        };
        let z = solve_2x2_complete_pivoting(m, rhs)?;
        return Some(if p == 1 {
            [[z[0], z[1]], [0.0, 0.0]]
        } else {
            [[z[0], 0.0], [z[1], 0.0]]
        });
    }
    // Two 2x2 blocks: the 4x4 Kronecker system (a constant size, so the loops unroll).
    debug_assert_eq!(p * q, 4);
    const DIM: usize = 4;
    let dim = DIM;
    // Unknown index u = a + p * b for Z[a][b].
    let mut m = [[0.0f64; 4]; 4];
    let mut rhs = [0.0f64; 4];
    for b in 0..q {
        for a in 0..p {
            let row = a + p * b;
            rhs[row] = r[a][b];
            // (T_ii' Z)[a][b] = Σ_c T[i0 + c, i0 + a] Z[c][b]
            for cc in 0..p {
                m[row][cc + p * b] += t.at(i0 + cc, i0 + a);
            }
            // (Z T_jj)[a][b] = Σ_d Z[a][d] T[j0 + d, j0 + b]
            for dd in 0..q {
                m[row][a + p * dd] += t.at(j0 + dd, j0 + b);
            }
        }
    }
    let scale = m
        .iter()
        .take(dim)
        .flat_map(|row| row.iter().take(dim))
        .fold(0.0f64, |acc, v| acc.max(v.abs()));
    let tiny = f64::EPSILON * scale.max(f64::MIN_POSITIVE) * 4.0;
    let mut col_perm = [0usize, 1, 2, 3];
    for k in 0..dim {
        // Complete pivoting.
        let (mut pr, mut pc, mut best) = (k, k, 0.0);
        for (i, row) in m.iter().enumerate().take(dim).skip(k) {
            for (j, v) in row.iter().enumerate().take(dim).skip(k) {
                if v.abs() > best {
                    best = v.abs();
                    pr = i;
                    pc = j;
                }
            }
        }
        if best <= tiny {
            return None;
        }
        m.swap(k, pr);
        rhs.swap(k, pr);
        if pc != k {
            for row in m.iter_mut() {
                row.swap(k, pc);
            }
            col_perm.swap(k, pc);
        }
        for i in k + 1..dim {
            let f = m[i][k] / m[k][k];
            if f != 0.0 {
                for j in k..dim {
                    m[i][j] -= f * m[k][j];
                }
                rhs[i] -= f * rhs[k];
            }
        }
    }
    let mut x = [0.0f64; 4];
    for k in (0..dim).rev() {
        let mut acc = rhs[k];
        for j in k + 1..dim {
            acc -= m[k][j] * x[j];
        }
        x[k] = acc / m[k][k];
    }
    let mut unknowns = [0.0f64; 4];
    for k in 0..dim {
        unknowns[col_perm[k]] = x[k];
    }
    let mut out = [[0.0f64; 2]; 2];
    for b in 0..q {
        for a in 0..p {
            out[a][b] = unknowns[a + p * b];
        }
    }
    Some(out)
}

/// `M z = r` for a 2x2 `M` by Gaussian elimination with complete pivoting (the general
/// path of [`small_sylvester`] for `dim = 2`, without its loops); `None` when a pivot is
/// below `4 eps max|M|`.
#[inline(always)]
fn solve_2x2_complete_pivoting(m: [[f64; 2]; 2], r: [f64; 2]) -> Option<[f64; 2]> {
    let scale = m[0][0]
        .abs()
        .max(m[0][1].abs())
        .max(m[1][0].abs())
        .max(m[1][1].abs());
    let tiny = f64::EPSILON * scale.max(f64::MIN_POSITIVE) * 4.0;
    // Largest entry first (ties: the first in row-major order, as the general path).
    let mut best = (0, 0, m[0][0].abs());
    for (i, j) in [(0, 1), (1, 0), (1, 1)] {
        if m[i][j].abs() > best.2 {
            best = (i, j, m[i][j].abs());
        }
    }
    let (pr, pc, big) = best;
    if big <= tiny {
        return None;
    }
    let (or, oc) = (1 - pr, 1 - pc);
    let f = m[or][pc] / m[pr][pc];
    let m22 = m[or][oc] - f * m[pr][oc];
    if m22.abs() <= tiny {
        return None;
    }
    let r2 = r[or] - f * r[pr];
    let mut z = [0.0; 2];
    z[oc] = r2 / m22;
    z[pc] = (r[pr] - m[pr][oc] * z[oc]) / m[pr][pc];
    Some(z)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `T_ii' Z + Z T_jj - R` for the blocks at `i0` (size `p`) and `j0` (size `q`).
    fn block_residual(
        t: &Dense,
        i0: usize,
        p: usize,
        j0: usize,
        q: usize,
        z: [[f64; 2]; 2],
        r: [[f64; 2]; 2],
    ) -> f64 {
        let mut worst = 0.0f64;
        for a in 0..p {
            for b in 0..q {
                let mut v = -r[a][b];
                for c in 0..p {
                    v += t.at(i0 + c, i0 + a) * z[c][b];
                }
                for d in 0..q {
                    v += z[a][d] * t.at(j0 + d, j0 + b);
                }
                worst = worst.max(v.abs());
            }
        }
        worst
    }

    #[test]
    fn small_sylvester_solves_every_block_shape() {
        // T = diag(-0.7, [[-0.3, 1.2], [-0.9, -0.3]], -2.5) plus a strictly upper part.
        let mut t = Dense::zeros(4, 4);
        for (i, j, v) in [
            (0, 0, -0.7),
            (1, 1, -0.3),
            (1, 2, 1.2),
            (2, 1, -0.9),
            (2, 2, -0.3),
            (3, 3, -2.5),
            (0, 1, 0.4),
            (0, 3, -1.1),
            (1, 3, 0.8),
        ] {
            *t.at_mut(i, j) = v;
        }
        let r = [[0.3, -1.7], [2.2, 0.5]];
        for (i0, p, j0, q) in [
            (0, 1, 0, 1),
            (0, 1, 1, 2),
            (1, 2, 0, 1),
            (1, 2, 1, 2),
            (1, 2, 3, 1),
            (3, 1, 1, 2),
        ] {
            let z = small_sylvester(&t, i0, p, j0, q, r).unwrap();
            assert!(
                block_residual(&t, i0, p, j0, q, z, r) < 1e-14,
                "{p}x{q} at ({i0}, {j0})"
            );
        }
        // λ + μ ≈ 0: the 1x1 block 0.3 against a 2x2 block whose eigenvalues are -0.3 (up to
        // 1e-150): singular to working precision, so no solution.
        let mut s = Dense::zeros(3, 3);
        for (i, j, v) in [(0, 0, 0.3), (1, 1, -0.3), (1, 2, 1.0), (2, 2, -0.3)] {
            *s.at_mut(i, j) = v;
        }
        *s.at_mut(2, 1) = 1e-300;
        assert!(small_sylvester(&s, 0, 1, 1, 2, r).is_none());
    }
}
