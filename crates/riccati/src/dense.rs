//! Column-major dense kernels for the small matrices of flight control (n <= a few hundred).
//!
//! The Riccati and Lyapunov solvers spend their time in a handful of operations on 10-100
//! dimensional matrices, where call overhead and allocation matter as much as flops. These
//! kernels work on a plain column-major `Vec<f64>` and allocate only where the caller asks.

use faer::{Mat, MatRef};

/// A column-major `rows x cols` matrix.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Dense {
    pub rows: usize,
    pub cols: usize,
    pub data: Vec<f64>,
}

impl Dense {
    #[inline(always)]
    pub fn zeros(rows: usize, cols: usize) -> Self {
        Self {
            rows,
            cols,
            data: vec![0.0; rows * cols],
        }
    }

    #[inline(always)]
    pub fn identity(n: usize) -> Self {
        let mut m = Self::zeros(n, n);
        for i in 0..n {
            m.data[i * n + i] = 1.0;
        }
        m
    }

    pub fn from_faer(m: MatRef<'_, f64>) -> Self {
        let (rows, cols) = (m.nrows(), m.ncols());
        let mut data = Vec::with_capacity(rows * cols);
        if let Some(cm) = m.try_as_col_major() {
            for j in 0..cols {
                data.extend_from_slice(cm.col(j).as_slice());
            }
            return Self { rows, cols, data };
        }
        for j in 0..cols {
            for i in 0..rows {
                data.push(m[(i, j)]);
            }
        }
        Self { rows, cols, data }
    }

    pub fn to_faer(&self) -> Mat<f64> {
        Mat::from_fn(self.rows, self.cols, |i, j| self.data[j * self.rows + i])
    }

    #[inline(always)]
    pub fn at(&self, i: usize, j: usize) -> f64 {
        self.data[j * self.rows + i]
    }

    #[inline(always)]
    pub fn at_mut(&mut self, i: usize, j: usize) -> &mut f64 {
        &mut self.data[j * self.rows + i]
    }

    /// Frobenius norm.
    #[inline(always)]
    pub fn norm_fro(&self) -> f64 {
        sum_of_squares(&self.data).sqrt()
    }

    /// Induced 1-norm (largest column sum).
    pub fn norm_1(&self) -> f64 {
        self.data
            .chunks_exact(self.rows.max(1))
            .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max)
    }

    /// `(M + M') / 2` in place.
    #[inline(always)]
    pub fn symmetrize(&mut self) {
        let n = self.rows;
        for j in 0..n {
            for i in 0..j {
                let v = 0.5 * (self.data[j * n + i] + self.data[i * n + j]);
                self.data[j * n + i] = v;
                self.data[i * n + j] = v;
            }
        }
    }

    /// Whether `|m_ij - m_ji| <= rel_tol max|m|` everywhere (the test of
    /// `ftc_core::matrix::expect_symmetric`, without its explanation).
    pub fn is_symmetric(&self, rel_tol: f64) -> bool {
        let n = self.rows;
        if self.cols != n {
            return false;
        }
        let scale = abs_max_ignoring_nan(&self.data).max(f64::MIN_POSITIVE);
        (0..n).all(|j| (0..j).all(|i| (self.at(i, j) - self.at(j, i)).abs() <= rel_tol * scale))
    }

    pub fn is_finite(&self) -> bool {
        // Non-finite values have all exponent bits set; an integer maximum over the exponent
        // fields has no early exit and is associative, so it vectorises.
        const EXPONENT: u64 = 0x7ff << 52;
        self.data
            .iter()
            .fold(0u64, |m, v| m.max(v.to_bits() & EXPONENT))
            < EXPONENT
    }
}

/// `C = alpha * op(A) op(B) + beta * C` for the four transpose combinations.
///
/// Loops are ordered so that the innermost one runs down a column of `C` (contiguous).
#[inline(always)]
pub(crate) fn gemm(
    alpha: f64,
    a: &Dense,
    trans_a: bool,
    b: &Dense,
    trans_b: bool,
    beta: f64,
    c: &mut Dense,
) {
    let (m, k) = if trans_a {
        (a.cols, a.rows)
    } else {
        (a.rows, a.cols)
    };
    let n = if trans_b { b.rows } else { b.cols };
    debug_assert_eq!(c.rows, m);
    debug_assert_eq!(c.cols, n);
    debug_assert_eq!(if trans_b { b.cols } else { b.rows }, k);
    if beta == 0.0 {
        c.data.fill(0.0);
    } else if beta != 1.0 {
        c.data.iter_mut().for_each(|v| *v *= beta);
    }
    let b_at = |l: usize, j: usize| {
        if trans_b {
            b.data[l * b.rows + j]
        } else {
            b.data[j * b.rows + l]
        }
    };
    if !trans_a
        && crate::simd::gemm_small(
            alpha,
            &a.data,
            m,
            k,
            &b.data,
            b.rows,
            trans_b,
            &mut c.data,
            n,
        )
    {
        return;
    }
    if !trans_a {
        // Small fixed heights keep a whole column of C in registers over the k updates.
        match m {
            4 => return gemm_nn_fixed::<4>(alpha, a, b, trans_b, c),
            6 => return gemm_nn_fixed::<6>(alpha, a, b, trans_b, c),
            8 => return gemm_nn_fixed::<8>(alpha, a, b, trans_b, c),
            10 => return gemm_nn_fixed::<10>(alpha, a, b, trans_b, c),
            12 => return gemm_nn_fixed::<12>(alpha, a, b, trans_b, c),
            16 => return gemm_nn_fixed::<16>(alpha, a, b, trans_b, c),
            20 => return gemm_nn_fixed::<20>(alpha, a, b, trans_b, c),
            _ => {}
        }
        for j in 0..n {
            let cj = &mut c.data[j * m..(j + 1) * m];
            for l in 0..k {
                let s = alpha * b_at(l, j);
                if s != 0.0 {
                    axpy(s, &a.data[l * m..(l + 1) * m], cj);
                }
            }
        }
    } else if matches!(m, 4 | 6 | 8 | 10 | 12 | 16 | 20) {
        // Small: transposing A costs m k moves against m k n multiply-adds, and the
        // no-transpose kernel then keeps columns of C in registers.
        let at = Dense::from_fn(m, k, |i, l| a.data[i * a.rows + l]);
        gemm(alpha, &at, false, b, trans_b, 1.0, c);
    } else {
        // op(A) = A': entry (i, l) is a[(l, i)], so row i of op(A) is column i of A.
        for j in 0..n {
            if trans_b {
                for i in 0..m {
                    let ai = &a.data[i * a.rows..(i + 1) * a.rows];
                    let mut s = 0.0;
                    for (l, av) in ai.iter().enumerate() {
                        s += av * b_at(l, j);
                    }
                    c.data[j * m + i] += alpha * s;
                }
            } else {
                let bj = &b.data[j * b.rows..(j + 1) * b.rows];
                for i in 0..m {
                    let s = dot(&a.data[i * a.rows..(i + 1) * a.rows], bj);
                    c.data[j * m + i] += alpha * s;
                }
            }
        }
    }
}

/// `C += alpha A op(B)` for `A` with `M` rows (`beta` already applied to `C`).
#[inline(always)]
fn gemm_nn_fixed<const M: usize>(alpha: f64, a: &Dense, b: &Dense, trans_b: bool, c: &mut Dense) {
    let k = a.cols;
    let n = c.cols;
    debug_assert_eq!(a.rows, M);
    for j in 0..n {
        let mut acc = [0.0f64; M];
        for l in 0..k {
            let s = if trans_b {
                b.data[l * b.rows + j]
            } else {
                b.data[j * b.rows + l]
            };
            let al: &[f64; M] = a.data[l * M..(l + 1) * M]
                .try_into()
                .expect("column of M rows");
            for i in 0..M {
                acc[i] += s * al[i];
            }
        }
        let cj: &mut [f64; M] = (&mut c.data[j * M..(j + 1) * M])
            .try_into()
            .expect("column of M rows");
        for i in 0..M {
            cj[i] += alpha * acc[i];
        }
    }
}

/// `y += alpha x`, in fixed chunks of four so that the compiler emits whole vector
/// operations for the short columns (10-40 entries) of flight-control matrices instead of a
/// long-vector loop plus a scalar tail.
#[inline(always)]
pub(crate) fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    let mut yc = y.chunks_exact_mut(4);
    let mut xc = x.chunks_exact(4);
    for (yv, xv) in (&mut yc).zip(&mut xc) {
        let yv: &mut [f64; 4] = yv.try_into().expect("chunk of four");
        let xv: &[f64; 4] = xv.try_into().expect("chunk of four");
        for l in 0..4 {
            yv[l] += alpha * xv[l];
        }
    }
    for (yv, xv) in yc.into_remainder().iter_mut().zip(xc.remainder()) {
        *yv += alpha * xv;
    }
}

/// `x'y` with four independent partial sums, which the compiler keeps in one vector register
/// (a single running sum is a serial chain it may not reorder).
#[inline(always)]
pub(crate) fn dot(x: &[f64], y: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let mut xc = x.chunks_exact(4);
    let mut yc = y.chunks_exact(4);
    for (xv, yv) in (&mut xc).zip(&mut yc) {
        let xv: &[f64; 4] = xv.try_into().expect("chunk of four");
        let yv: &[f64; 4] = yv.try_into().expect("chunk of four");
        for l in 0..4 {
            acc[l] += xv[l] * yv[l];
        }
    }
    let mut s = (acc[0] + acc[2]) + (acc[1] + acc[3]);
    for (xv, yv) in xc.remainder().iter().zip(yc.remainder()) {
        s += xv * yv;
    }
    s
}

/// [`dot`] for vectors of a fixed length `L` (fully unrolled, the same four partial sums).
#[inline(always)]
pub(crate) fn dot_fixed<const L: usize>(x: &[f64; L], y: &[f64; L]) -> f64 {
    let mut acc = [0.0f64; 4];
    for i in 0..L {
        acc[i % 4] += x[i] * y[i];
    }
    (acc[0] + acc[2]) + (acc[1] + acc[3])
}

/// `Σ x_i²` in eight interleaved partial sums: a single running sum is a chain of
/// dependent additions (a 10 x 10 matrix: 100 of them, about 0.1 µs), which the norms of
/// the solve's small matrices would otherwise wait on.
#[inline(always)]
pub(crate) fn sum_of_squares(x: &[f64]) -> f64 {
    let mut acc = [0.0f64; 8];
    let mut chunks = x.chunks_exact(8);
    for c in &mut chunks {
        for l in 0..8 {
            acc[l] += c[l] * c[l];
        }
    }
    for (a, &v) in acc.iter_mut().zip(chunks.remainder()) {
        *a += v * v;
    }
    ((acc[0] + acc[4]) + (acc[2] + acc[6])) + ((acc[1] + acc[5]) + (acc[3] + acc[7]))
}

/// `op(A) op(B)` as a new matrix.
#[inline(always)]
pub(crate) fn mul(a: &Dense, trans_a: bool, b: &Dense, trans_b: bool) -> Dense {
    let m = if trans_a { a.cols } else { a.rows };
    let n = if trans_b { b.rows } else { b.cols };
    let mut c = Dense::zeros(m, n);
    gemm(1.0, a, trans_a, b, trans_b, 0.0, &mut c);
    c
}

/// Length of the scratch space [`invert_in_place`] needs for an `n x n` matrix.
pub(crate) const fn invert_work_len(n: usize) -> usize {
    n
}

/// In-place inverse by Gauss-Jordan elimination with partial pivoting.
///
/// Returns `log|det A|`, or `None` when a pivot is exactly zero or the matrix is singular to
/// working precision (pivot below `n * eps * ||A||_1`). `perm` (length `n`) and `work`
/// (length [`invert_work_len`]) are scratch space so that iterative callers allocate once.
///
/// On the AVX-512 path ([`crate::simd`]), `9 <= n <= 32` goes to the kernel `avx512::invert`
/// (same contract; FMAs and no row swaps, so the last bits differ from the portable code).
#[inline(always)]
pub(crate) fn invert_in_place(a: &mut Dense, perm: &mut [usize], work: &mut [f64]) -> Option<f64> {
    if let Some(result) = crate::simd::invert(&mut a.data, a.rows) {
        return result;
    }
    invert_in_place_portable(a, perm, work)
}

/// [`invert_in_place`] without the AVX-512 kernel.
#[inline(always)]
pub(crate) fn invert_in_place_portable(
    a: &mut Dense,
    perm: &mut [usize],
    work: &mut [f64],
) -> Option<f64> {
    let n = a.rows;
    debug_assert_eq!(a.cols, n);
    let tiny = (n as f64) * f64::EPSILON * a.norm_1();
    let (mut det_mantissa, mut det_exponent) = (1.0f64, 0i64);
    let d = &mut a.data;
    let col = &mut work[..n];
    for k in 0..n {
        // Pivot search in column k, rows k..n.
        let colk = &d[k * n..(k + 1) * n];
        if colk[k].is_nan() {
            return None;
        }
        // The first largest |entry| in rows k.. (NaN entries never win): its value in four
        // lanes, then its first position.
        let best = abs_max_ignoring_nan(&colk[k..]);
        let p = k + colk[k..].iter().position(|v| v.abs() == best)?;
        if best == 0.0 || best <= tiny || !best.is_finite() {
            return None;
        }
        perm[k] = p;
        if p != k {
            for col in d.chunks_exact_mut(n) {
                col.swap(k, p);
            }
        }
        let pivot = d[k * n + k];
        // log|det| without a logarithm per pivot (they were 4 % of a B747 solve).
        let (m, e) = split_exponent(pivot.abs());
        let (m2, e2) = split_exponent(det_mantissa * m);
        det_mantissa = m2;
        det_exponent += e + e2;
        let inv_pivot = 1.0 / pivot;
        // Dimensions that are a small multiple of four (2n = 20 for a 10-state CARE) keep
        // column k in registers across the whole update (and never copy it to memory: a
        // `memcpy` call per pivot was most of the solve's copying); the rest go through
        // `axpy` on a copy.
        match n {
            8 => eliminate_fixed::<2>(d, k, inv_pivot),
            12 => eliminate_fixed::<3>(d, k, inv_pivot),
            16 => eliminate_fixed::<4>(d, k, inv_pivot),
            20 => eliminate_fixed::<5>(d, k, inv_pivot),
            24 => eliminate_fixed::<6>(d, k, inv_pivot),
            28 => eliminate_fixed::<7>(d, k, inv_pivot),
            32 => eliminate_fixed::<8>(d, k, inv_pivot),
            _ => {
                // Column k, with a zero in row k so that the update leaves row k alone.
                col.copy_from_slice(&d[k * n..(k + 1) * n]);
                col[k] = 0.0;
                for j in 0..n {
                    if j == k {
                        continue;
                    }
                    let f = d[j * n + k] * inv_pivot;
                    let cj = &mut d[j * n..(j + 1) * n];
                    if f != 0.0 {
                        axpy(-f, col, cj);
                    }
                    cj[k] = f;
                }
                let ck = &mut d[k * n..(k + 1) * n];
                for (v, ci) in ck.iter_mut().zip(col.iter()) {
                    *v = -ci * inv_pivot;
                }
                ck[k] = inv_pivot;
            }
        }
    }
    // Undo the row interchanges as column interchanges, in reverse order.
    for k in (0..n).rev() {
        let p = perm[k];
        if p != k {
            let (lo, hi) = (k.min(p), k.max(p));
            let (left, right) = d.split_at_mut(hi * n);
            left[lo * n..(lo + 1) * n].swap_with_slice(&mut right[..n]);
        }
    }
    Some(det_mantissa.ln() + det_exponent as f64 * std::f64::consts::LN_2)
}

/// The sign iteration's step `Z <- h1 Z + h2 inv` (`inv` = `Z⁻¹`), returning the 1-norms
/// `(‖new - old‖_1, ‖new‖_1)` for its convergence test. On the AVX-512 path (and `n >= 8`) the
/// column sums run in eight lanes (`avx512::sign_update`); the new entries are the
/// same either way.
#[inline(always)]
pub(crate) fn sign_update(z: &mut Dense, inv: &Dense, h1: f64, h2: f64) -> (f64, f64) {
    let n = z.rows;
    if let Some(norms) = crate::simd::sign_update(&mut z.data, &inv.data, n, h1, h2) {
        return norms;
    }
    sign_update_portable(z, inv, h1, h2)
}

/// [`sign_update`] without the AVX-512 kernel.
#[inline(always)]
pub(crate) fn sign_update_portable(z: &mut Dense, inv: &Dense, h1: f64, h2: f64) -> (f64, f64) {
    let n = z.rows;
    let mut diff_norm = 0.0f64;
    let mut new_norm = 0.0f64;
    for (zc, ic) in z.data.chunks_exact_mut(n).zip(inv.data.chunks_exact(n)) {
        let (mut dcol, mut ncol) = (0.0, 0.0);
        for (zv, iv) in zc.iter_mut().zip(ic) {
            let new = h1 * *zv + h2 * iv;
            dcol += (new - *zv).abs();
            ncol += new.abs();
            *zv = new;
        }
        diff_norm = diff_norm.max(dcol);
        new_norm = new_norm.max(ncol);
    }
    (diff_norm, new_norm)
}

/// `max_i |v_i|` over the entries that are not NaN (0 for none), in four lanes.
#[inline(always)]
pub(crate) fn abs_max_ignoring_nan(v: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let mut chunks = v.chunks_exact(4);
    for c in &mut chunks {
        for l in 0..4 {
            let a = c[l].abs();
            // Not f64::max, whose NaN rule keeps the compiler from using vector max.
            acc[l] = if a > acc[l] { a } else { acc[l] };
        }
    }
    for x in chunks.remainder() {
        let a = x.abs();
        acc[0] = if a > acc[0] { a } else { acc[0] };
    }
    let m01 = if acc[1] > acc[0] { acc[1] } else { acc[0] };
    let m23 = if acc[3] > acc[2] { acc[3] } else { acc[2] };
    if m23 > m01 {
        m23
    } else {
        m01
    }
}

/// One Gauss-Jordan elimination step on an `n x n` matrix, `n = 4 C`: with `c` column `k`
/// with a zero in row `k` (its `C` chunks of four stay in registers), every column `j != k`
/// gets `col_j -= (d[k, j] / pivot) c` and then `d[k, j] = d[k, j] / pivot`, and column `k`
/// becomes `-c / pivot` with `1 / pivot` in row `k`.
#[inline(always)]
fn eliminate_fixed<const C: usize>(d: &mut [f64], k: usize, inv_pivot: f64) {
    let n = 4 * C;
    let mut cv = [[0.0f64; 4]; C];
    for (c, chunk) in cv.iter_mut().zip(d[k * n..(k + 1) * n].chunks_exact(4)) {
        c.copy_from_slice(chunk);
    }
    cv[k / 4][k % 4] = 0.0;
    for (j, cj) in d.chunks_exact_mut(n).enumerate() {
        if j == k {
            continue;
        }
        let f = cj[k] * inv_pivot;
        if f != 0.0 {
            for (y, c) in cj.chunks_exact_mut(4).zip(cv.iter()) {
                for l in 0..4 {
                    y[l] -= f * c[l];
                }
            }
        }
        cj[k] = f;
    }
    let ck = &mut d[k * n..(k + 1) * n];
    for (v, c) in ck.chunks_exact_mut(4).zip(cv.iter()) {
        for l in 0..4 {
            v[l] = -c[l] * inv_pivot;
        }
    }
    ck[k] = inv_pivot;
}

/// `x = m 2^e` with `m` in `[1, 2)`, for a positive finite `x`.
#[inline(always)]
pub(crate) fn split_exponent(x: f64) -> (f64, i64) {
    const EXP_MASK: u64 = 0x7ff << 52;
    let bits = x.to_bits();
    let e = ((bits & EXP_MASK) >> 52) as i64;
    if e == 0 {
        // Subnormal: scale into the normal range first (exact).
        let (m, e2) = split_exponent(x * f64::from_bits((1023 + 64) << 52));
        return (m, e2 - 64);
    }
    (f64::from_bits((bits & !EXP_MASK) | (1023 << 52)), e - 1023)
}

/// Least-squares solution of the overdetermined `A X = B` (`A` is `m x n`, `m >= n`, full
/// column rank) by Householder QR, overwriting `a` and `b`; returns `X` (`n x k`), or `None`
/// when a column of `A` is (numerically) dependent on the others.
///
/// faer's QR does the same, but for the 20 x 10 systems of a 10-state CARE its set-up costs
/// more than the arithmetic.
#[inline(always)]
pub(crate) fn lstsq_in_place(a: &mut Dense, b: &mut Dense) -> Option<Dense> {
    let (m, n, k) = (a.rows, a.cols, b.cols);
    debug_assert!(m >= n);
    debug_assert_eq!(b.rows, m);
    let scale = a.norm_1();
    let mut diag = vec![0.0; n];
    for j in 0..n {
        let (head, tail) = a.data.split_at_mut((j + 1) * m);
        let v = &mut head[j * m + j..];
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm == 0.0 || norm <= (m as f64) * f64::EPSILON * scale || !norm.is_finite() {
            return None;
        }
        // Reflect onto -sign(v0) ||v|| e1, so that v0 - alpha never cancels.
        let alpha = if v[0] > 0.0 { -norm } else { norm };
        v[0] -= alpha;
        let vnorm2 = v.iter().map(|x| x * x).sum::<f64>();
        let tau = 2.0 / vnorm2;
        diag[j] = alpha;
        let v: &[f64] = v;
        for c in tail.chunks_exact_mut(m) {
            let cj = &mut c[j..];
            let f = tau * v.iter().zip(cj.iter()).map(|(x, y)| x * y).sum::<f64>();
            for (y, x) in cj.iter_mut().zip(v) {
                *y -= f * x;
            }
        }
        for c in b.data.chunks_exact_mut(m) {
            let cj = &mut c[j..];
            let f = tau * v.iter().zip(cj.iter()).map(|(x, y)| x * y).sum::<f64>();
            for (y, x) in cj.iter_mut().zip(v) {
                *y -= f * x;
            }
        }
    }
    // Back substitution R X = (Q'B)[..n].
    let mut x = Dense::zeros(n, k);
    for c in 0..k {
        for i in (0..n).rev() {
            let mut s = b.data[c * m + i];
            for l in i + 1..n {
                s -= a.data[l * m + i] * x.data[c * n + l];
            }
            x.data[c * n + i] = s / diag[i];
        }
    }
    Some(x)
}

/// Cholesky factor `A = L L'` of a symmetric positive definite `a` in place (lower triangle
/// read, `L` written there; the strict upper triangle is scratch afterwards). Returns the smallest
/// over the largest diagonal entry of `L` (their square is a cheap lower bound on
/// `1 / cond(A)`'s scale), or `None` when a pivot is not positive (not definite to working
/// precision).
#[inline(always)]
pub(crate) fn cholesky_in_place(a: &mut Dense) -> Option<f64> {
    let n = a.rows;
    debug_assert_eq!(a.cols, n);
    match n {
        8 => return cholesky_fixed::<8>(a),
        10 => return cholesky_fixed::<10>(a),
        12 => return cholesky_fixed::<12>(a),
        _ => {}
    }
    let d = &mut a.data;
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    // Right-looking: column k is scaled, then subtracted from the trailing columns.
    for k in 0..n {
        let (l_kk, inv) = cholesky_pivot(d[k * n + k], &mut lo, &mut hi)?;
        d[k * n + k] = l_kk;
        for v in &mut d[k * n + k + 1..(k + 1) * n] {
            *v *= inv;
        }
        let (head, tail) = d.split_at_mut((k + 1) * n);
        let col = &head[k * n..];
        for (jj, cj) in tail.chunks_exact_mut(n).enumerate() {
            let j = k + 1 + jj;
            let f = col[j];
            if f != 0.0 {
                axpy(-f, &col[j..], &mut cj[j..]);
            }
        }
    }
    Some(if n == 0 { 1.0 } else { lo / hi })
}

/// [`cholesky_in_place`] for `N x N` on whole columns: the updates also run over the strict
/// upper triangle (which only ever receives scratch values), so each is a fixed-length
/// vector operation.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn cholesky_fixed<const N: usize>(a: &mut Dense) -> Option<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for k in 0..N {
        let (head, tail) = a.data.split_at_mut((k + 1) * N);
        let col: &mut [f64; N] = (&mut head[k * N..]).try_into().expect("column of N rows");
        let (l_kk, inv) = cholesky_pivot(col[k], &mut lo, &mut hi)?;
        for v in col.iter_mut() {
            *v *= inv;
        }
        col[k] = l_kk;
        // Rows above k of this column are scratch: zero them so the updates below read
        // only the factor's column.
        for v in &mut col[..k] {
            *v = 0.0;
        }
        let col: [f64; N] = *col;
        for (jj, cj) in tail.chunks_exact_mut(N).enumerate() {
            let f = col[k + 1 + jj];
            let cj: &mut [f64; N] = cj.try_into().expect("column of N rows");
            for i in 0..N {
                cj[i] -= f * col[i];
            }
        }
    }
    Some(lo / hi)
}

/// `(√pivot, 1/√pivot)` of a Cholesky step, tracking the smallest and largest `√pivot`;
/// `None` unless the pivot is positive and finite.
#[inline(always)]
fn cholesky_pivot(pivot: f64, lo: &mut f64, hi: &mut f64) -> Option<(f64, f64)> {
    if !(pivot > 0.0 && pivot.is_finite()) {
        return None;
    }
    let l_kk = pivot.sqrt();
    *lo = lo.min(l_kk);
    *hi = hi.max(l_kk);
    Some((l_kk, 1.0 / l_kk))
}

/// `b = L⁻¹ b` for the factor of [`cholesky_in_place`], column by column.
#[inline(always)]
pub(crate) fn lower_solve_in_place(l: &Dense, b: &mut Dense) {
    let n = l.rows;
    // Reciprocals once, so that the substitution's serial chain multiplies instead of
    // dividing.
    let inv_diag: Vec<f64> = (0..n).map(|k| 1.0 / l.data[k * n + k]).collect();
    for c in b.data.chunks_exact_mut(n) {
        for k in 0..n {
            let y = c[k] * inv_diag[k];
            c[k] = y;
            axpy(-y, &l.data[k * n + k + 1..(k + 1) * n], &mut c[k + 1..]);
        }
    }
}

/// Solves `A X = B` for symmetric positive definite `A` by Cholesky (`a` overwritten by its
/// factor, `b` by `X`). Returns what [`cholesky_in_place`] returns.
#[inline(always)]
pub(crate) fn cholesky_solve_in_place(a: &mut Dense, b: &mut Dense) -> Option<f64> {
    let ratio = cholesky_in_place(a)?;
    // Square right-hand sides at the fixed sizes: the substitutions on whole rows.
    match (a.rows, b.cols == a.rows) {
        (8, true) => cholesky_substitute_rows::<8>(a, b),
        (10, true) => cholesky_substitute_rows::<10>(a, b),
        (12, true) => cholesky_substitute_rows::<12>(a, b),
        _ => {
            lower_solve_in_place(a, b);
            let n = a.rows;
            let d = &a.data;
            for c in b.data.chunks_exact_mut(n) {
                // L' x = y, dot products down the columns of L.
                for k in (0..n).rev() {
                    let s = dot(&d[k * n + k + 1..(k + 1) * n], &c[k + 1..]);
                    c[k] = (c[k] - s) / d[k * n + k];
                }
            }
        }
    }
    Some(ratio)
}

/// `b = L⁻ᵀ L⁻¹ b` for an `N x N` `b` and the factor in `l`. The
/// substitutions run over the rows of `b` (the columns of its transpose), each a fixed-length
/// vector update, instead of a short update per entry and column.
// Index loops mirror the substitution's formulas.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn cholesky_substitute_rows<const N: usize>(l: &Dense, b: &mut Dense) {
    let at = |i: usize, j: usize| l.data[j * N + i];
    let inv_diag: [f64; N] = std::array::from_fn(|k| 1.0 / at(k, k));
    // rows[i] = row i of b.
    let mut rows: [[f64; N]; N] =
        std::array::from_fn(|i| std::array::from_fn(|j| b.data[j * N + i]));
    // L Y = B: row k of Y, then subtracted from the rows below.
    for k in 0..N {
        let yk: [f64; N] = std::array::from_fn(|j| rows[k][j] * inv_diag[k]);
        rows[k] = yk;
        for i in k + 1..N {
            let f = at(i, k);
            for j in 0..N {
                rows[i][j] -= f * yk[j];
            }
        }
    }
    // L' X = Y: row k of X, then subtracted from the rows above.
    for k in (0..N).rev() {
        let xk: [f64; N] = std::array::from_fn(|j| rows[k][j] * inv_diag[k]);
        rows[k] = xk;
        for i in 0..k {
            let f = at(k, i);
            for j in 0..N {
                rows[i][j] -= f * xk[j];
            }
        }
    }
    for (j, col) in b.data.chunks_exact_mut(N).enumerate() {
        for (i, v) in col.iter_mut().enumerate() {
            *v = rows[i][j];
        }
    }
}

impl Dense {
    #[inline(always)]
    pub fn from_fn(rows: usize, cols: usize, f: impl Fn(usize, usize) -> f64) -> Self {
        let mut data = Vec::with_capacity(rows * cols);
        for j in 0..cols {
            for i in 0..rows {
                data.push(f(i, j));
            }
        }
        Self { rows, cols, data }
    }
}

/// A `rows x cols` test matrix with entries uniform in [-0.5, 0.5) from a linear
/// congruential generator (the same stream for the same seed everywhere).
#[cfg(test)]
pub(crate) fn sample(rows: usize, cols: usize, seed: u64) -> Dense {
    let mut s = seed;
    let mut m = Dense::zeros(rows, cols);
    for v in m.data.iter_mut() {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        *v = ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5;
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(n: usize, seed: u64) -> Dense {
        crate::dense::sample(n, n, seed)
    }

    #[test]
    fn gemm_matches_faer_for_every_transpose_combination() {
        // 5: the portable loops; 8..16 rows: the AVX-512 kernel where the CPU has it (with
        // column counts that are not a multiple of its four-column blocks), and the
        // alpha/beta update of an existing C.
        for (n, k) in [
            (5, 5),
            (8, 3),
            (10, 10),
            (10, 7),
            (13, 6),
            (16, 16),
            (20, 20),
            (23, 9),
        ] {
            let a = sample(n, 1);
            let b = sample(n, 2);
            let (fa, fb) = (a.to_faer(), b.to_faer());
            for (ta, tb) in [(false, false), (true, false), (false, true), (true, true)] {
                let c0 = Dense::from_fn(n, k, |i, j| (i as f64) - 0.3 * j as f64);
                let oa = if ta {
                    fa.transpose().to_owned()
                } else {
                    fa.clone()
                };
                let ob = if tb {
                    fb.transpose().to_owned()
                } else {
                    fb.clone()
                };
                let ob = ob.subcols(0, k).to_owned();
                let b_used = if tb {
                    Dense::from_fn(k, n, |i, j| b.at(i, j))
                } else {
                    Dense::from_fn(n, k, |i, j| b.at(i, j))
                };
                let mut c = c0.clone();
                gemm(-0.5, &a, ta, &b_used, tb, 2.0, &mut c);
                let expected = (&oa * &ob) * -0.5 + c0.to_faer() * 2.0;
                for i in 0..n {
                    for j in 0..k {
                        assert!(
                            (c.at(i, j) - expected[(i, j)]).abs() < 1e-13,
                            "n={n} k={k} {ta} {tb}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn inverse_times_matrix_is_identity_and_log_det_matches_lu() {
        for n in [
            1, 2, 3, 7, 8, 9, 10, 12, 15, 16, 17, 20, 23, 24, 25, 28, 31, 32, 33, 40,
        ] {
            let a = sample(n, n as u64 + 10);
            let mut inv = a.clone();
            let mut perm = vec![0; n];
            let mut work = vec![0.0; invert_work_len(n)];
            let log_det = invert_in_place(&mut inv, &mut perm, &mut work).unwrap();
            let prod = mul(&a, false, &inv, false);
            for i in 0..n {
                for j in 0..n {
                    let e = if i == j { 1.0 } else { 0.0 };
                    assert!((prod.at(i, j) - e).abs() < 1e-11, "n={n}");
                }
            }
            let det = a.to_faer().determinant();
            assert!((log_det - det.abs().ln()).abs() < 1e-10);
        }
    }

    #[test]
    fn least_squares_matches_faer_qr() {
        for (m, n, k) in [(20, 10, 10), (7, 3, 2), (4, 4, 1)] {
            let a = Dense::from_fn(m, n, |i, j| {
                ((i * 7 + j * 3) % 11) as f64 - 5.0 + 0.1 * (i * j) as f64
            });
            let b = Dense::from_fn(m, k, |i, j| ((i + 2 * j) % 5) as f64 - 2.0);
            let expected =
                faer::linalg::solvers::SolveLstsq::solve_lstsq(&a.to_faer().qr(), b.to_faer());
            let x = lstsq_in_place(&mut a.clone(), &mut b.clone()).unwrap();
            for i in 0..n {
                for j in 0..k {
                    assert!(
                        (x.at(i, j) - expected[(i, j)]).abs() < 1e-11,
                        "{m}x{n}: {i},{j}"
                    );
                }
            }
        }
        let mut rank_deficient = Dense::from_fn(6, 2, |i, _| i as f64);
        assert!(lstsq_in_place(&mut rank_deficient, &mut Dense::zeros(6, 1)).is_none());
    }

    #[test]
    fn cholesky_solve_matches_faer_and_refuses_indefinite_matrices() {
        // Square right-hand sides at 8, 10 and 12 take the row-oriented path.
        for (n, k) in [
            (1, 2),
            (3, 2),
            (10, 2),
            (13, 2),
            (8, 8),
            (10, 10),
            (12, 12),
            (13, 13),
        ] {
            let m = sample(n, 40 + n as u64);
            // M'M + I: symmetric positive definite.
            let mut a = mul(&m, true, &m, false);
            for i in 0..n {
                *a.at_mut(i, i) += 1.0;
            }
            let b = Dense::from_fn(n, k, |i, j| {
                (i as f64) - 0.5 * j as f64 + 0.1 * (i * j) as f64
            });
            let expected = faer::linalg::solvers::Solve::solve(
                &a.to_faer().llt(faer::Side::Lower).unwrap(),
                b.to_faer(),
            );
            let (mut af, mut x) = (a.clone(), b.clone());
            let ratio = cholesky_solve_in_place(&mut af, &mut x).unwrap();
            assert!(ratio > 0.0 && ratio <= 1.0);
            for i in 0..n {
                for j in 0..k {
                    assert!((x.at(i, j) - expected[(i, j)]).abs() < 1e-12, "n={n}");
                }
            }
        }
        let mut indefinite = Dense::from_fn(2, 2, |i, j| if i == j { 1.0 } else { 2.0 });
        assert!(cholesky_solve_in_place(&mut indefinite, &mut Dense::zeros(2, 1)).is_none());
    }

    #[test]
    fn lane_reductions_match_the_plain_ones() {
        for len in 0..=27 {
            let x: Vec<f64> = (0..len).map(|i| ((i * 7919) % 23) as f64 - 11.5).collect();
            let plain: f64 = x.iter().map(|v| v * v).sum();
            // The partial sums of squares of these small integers and halves are exact.
            assert_eq!(sum_of_squares(&x), plain, "len {len}");
            let max = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            assert_eq!(abs_max_ignoring_nan(&x), max, "len {len}");
        }
        assert_eq!(abs_max_ignoring_nan(&[1.0, f64::NAN, -3.0]), 3.0);
    }

    #[test]
    fn split_exponent_is_exact() {
        for x in [
            1.0,
            1.5,
            2.0,
            3.0,
            0.75,
            1e-300,
            1e300,
            5e-324,
            2.5e-310,
            f64::MAX,
        ] {
            let (m, e) = split_exponent(x);
            assert!((1.0..2.0).contains(&m), "{x}");
            let back = if e < -1000 {
                m * 2f64.powi(e as i32 + 200) * 2f64.powi(-200)
            } else {
                m * 2f64.powi(e as i32)
            };
            assert_eq!(back, x);
        }
    }

    #[test]
    fn singular_matrix_is_reported() {
        let mut a = Dense::zeros(3, 3);
        *a.at_mut(0, 0) = 1.0;
        *a.at_mut(1, 1) = 1.0;
        let mut perm = vec![0; 3];
        let mut work = vec![0.0; invert_work_len(3)];
        assert!(invert_in_place(&mut a, &mut perm, &mut work).is_none());
    }
}
