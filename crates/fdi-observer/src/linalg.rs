//! Small dense kernels for the simulation loop (row-major, allocation-free stepping), the
//! SVD-based pseudo-inverse with its rank verdict, and the matrix exponential.
//!
//! faer is used for the SVD; the per-step products are plain loops over row-major storage
//! because the matrices are tiny (10x10) and the loop runs millions of times in a campaign.

use faer::{Mat, MatRef};

/// A dense row-major matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct Dense {
    /// Number of rows.
    pub rows: usize,
    /// Number of columns.
    pub cols: usize,
    /// `rows * cols` entries, row after row: entry `(i, j)` is `data[i * cols + j]`.
    pub data: Vec<f64>,
}

/// A matrix by its nonzero entries, row after row ([`Dense::sparse_rows`]).
///
/// The observer's matrices on the aircraft are mostly zeros (`C = C⁺ = I` when every state
/// is measured, the decoupled lateral and longitudinal blocks of `A` and `B`), and the loop
/// multiplies by them at every sample. A row's product adds the same nonzero terms in the
/// same order as [`Dense::mul_vec`], so it is the same number (a skipped `0 x` term adds an
/// exact zero), for finite inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct SparseRows {
    rows: usize,
    /// The square identity (every state measured): the product is a copy.
    identity: bool,
    /// Row `i`'s entries are `start[i]..start[i + 1]` of `cols` and `values`.
    start: Vec<usize>,
    cols: Vec<usize>,
    values: Vec<f64>,
}

impl SparseRows {
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// `out = self * x` (overwrites `out`).
    #[inline]
    pub fn mul_vec(&self, x: &[f64], out: &mut [f64]) {
        if self.identity {
            let n = self.rows.min(out.len()).min(x.len());
            out[..n].copy_from_slice(&x[..n]);
            return;
        }
        for (i, o) in out.iter_mut().enumerate().take(self.rows) {
            *o = self.row_dot(i, x);
        }
    }

    /// `out += self * x`.
    #[inline]
    pub fn mul_vec_add(&self, x: &[f64], out: &mut [f64]) {
        if self.identity {
            for (o, xi) in out.iter_mut().zip(x).take(self.rows) {
                *o += xi;
            }
            return;
        }
        for (i, o) in out.iter_mut().enumerate().take(self.rows) {
            *o += self.row_dot(i, x);
        }
    }

    #[inline]
    fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        let (a, b) = (self.start[i], self.start[i + 1]);
        // The same fold as `Iterator::sum` for f64 (from -0.0), term by term.
        let mut s = -0.0;
        for (&j, v) in self.cols[a..b].iter().zip(&self.values[a..b]) {
            s += v * x[j];
        }
        s
    }
}

/// A matrix stored in blocks of [`Columns::BLOCK`] rows, each block column after column,
/// without its columns of zeros ([`Dense::columns`]), for the products of the
/// sensor-isolation bank: all its residual maps multiply the same vector at every sample,
/// and stacking them lets a block's rows be summed side by side in registers (the compiler
/// vectorizes the block); the bank's maps read only the four kinematic equations, so most
/// of their columns are zeros.
///
/// Each row still adds its terms one at a time in column order, from `-0.0`, the sum of
/// [`SparseRows::mul_vec`]: a zero entry, or a column of them, adds an exact zero, so the
/// product is the same number for finite inputs (up to the sign of an exact zero result).
#[derive(Debug, Clone, PartialEq)]
pub struct Columns {
    rows: usize,
    cols: usize,
    /// The columns with a nonzero entry, ascending.
    used: Vec<usize>,
    /// Block `b` holds rows `BLOCK b ..`, entry `(BLOCK b + l, used[k])` at
    /// `data[(b used.len() + k) BLOCK + l]`; the last block is padded with zero rows.
    data: Vec<f64>,
}

impl Columns {
    /// Rows summed side by side.
    pub const BLOCK: usize = 8;

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The columns with a nonzero entry, ascending.
    pub fn used_columns(&self) -> &[usize] {
        &self.used
    }

    /// `out = self * x` over the first `rows` entries of `out` (overwrites them).
    #[inline]
    pub fn mul_vec(&self, x: &[f64], out: &mut [f64]) {
        const B: usize = Columns::BLOCK;
        let out = &mut out[..self.rows];
        let (columns, _) = self.data.as_chunks::<B>();
        // Every column used (the observer's `L` and `B`): x is read in order, without the
        // index.
        let dense = self.used.len() == self.cols;
        for (block, out) in columns
            .chunks_exact(self.used.len().max(1))
            .zip(out.chunks_mut(B))
        {
            let mut acc = [-0.0f64; B];
            if dense {
                for (column, &xj) in block.iter().zip(x) {
                    for l in 0..B {
                        acc[l] += column[l] * xj;
                    }
                }
            } else {
                for (column, &j) in block.iter().zip(&self.used) {
                    let xj = x[j];
                    for l in 0..B {
                        acc[l] += column[l] * xj;
                    }
                }
            }
            // A loop, not `copy_from_slice`: a short slice copy is a call to memcpy.
            for (o, a) in out.iter_mut().zip(acc) {
                *o = a;
            }
        }
        if self.used.is_empty() {
            out.fill(-0.0);
        }
    }
}

impl Dense {
    /// The `rows x cols` zero matrix.
    pub fn zeros(rows: usize, cols: usize) -> Self {
        Self {
            rows,
            cols,
            data: vec![0.0; rows * cols],
        }
    }

    /// The `n x n` identity.
    pub fn identity(n: usize) -> Self {
        let mut m = Self::zeros(n, n);
        for i in 0..n {
            m.data[i * n + i] = 1.0;
        }
        m
    }

    /// The `rows x cols` matrix with entry `(i, j)` = `f(i, j)` (0-based).
    pub fn from_fn(rows: usize, cols: usize, f: impl Fn(usize, usize) -> f64) -> Self {
        let mut data = Vec::with_capacity(rows * cols);
        for i in 0..rows {
            for j in 0..cols {
                data.push(f(i, j));
            }
        }
        Self { rows, cols, data }
    }

    /// A row-major copy of a faer matrix.
    pub fn from_faer(m: MatRef<'_, f64>) -> Self {
        Self::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
    }

    /// A faer copy, for the factorizations faer does (SVD).
    pub fn to_faer(&self) -> Mat<f64> {
        Mat::from_fn(self.rows, self.cols, |i, j| self.at(i, j))
    }

    /// Entry `(i, j)` (0-based); panics out of range, like slice indexing.
    #[inline]
    pub fn at(&self, i: usize, j: usize) -> f64 {
        self.data[i * self.cols + j]
    }

    /// Sets entry `(i, j)` (0-based) to `v`; panics out of range.
    #[inline]
    pub fn set(&mut self, i: usize, j: usize, v: f64) {
        self.data[i * self.cols + j] = v;
    }

    /// `out = self * x` (overwrites `out`).
    #[inline]
    pub fn mul_vec(&self, x: &[f64], out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate().take(self.rows) {
            let row = &self.data[i * self.cols..(i + 1) * self.cols];
            *o = row.iter().zip(x).map(|(a, b)| a * b).sum();
        }
    }

    /// `out += self * x`.
    #[inline]
    pub fn mul_vec_add(&self, x: &[f64], out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate().take(self.rows) {
            let row = &self.data[i * self.cols..(i + 1) * self.cols];
            *o += row.iter().zip(x).map(|(a, b)| a * b).sum::<f64>();
        }
    }

    /// The entries in blocks of rows, column after column, without the columns of zeros,
    /// for products that sum the rows side by side.
    pub fn columns(&self) -> Columns {
        const B: usize = Columns::BLOCK;
        let used: Vec<usize> = (0..self.cols)
            .filter(|&j| (0..self.rows).any(|i| self.at(i, j) != 0.0))
            .collect();
        let blocks = self.rows.div_ceil(B);
        let mut data = vec![0.0; blocks * B * used.len()];
        for i in 0..self.rows {
            for (k, &j) in used.iter().enumerate() {
                data[((i / B) * used.len() + k) * B + i % B] = self.at(i, j);
            }
        }
        Columns {
            rows: self.rows,
            cols: self.cols,
            used,
            data,
        }
    }

    /// The rows of `self` and then those of `below` (the same number of columns).
    pub fn stacked(&self, below: &Dense) -> Dense {
        debug_assert_eq!(self.cols, below.cols);
        let mut data = self.data.clone();
        data.extend_from_slice(&below.data);
        Dense {
            rows: self.rows + below.rows,
            cols: self.cols,
            data,
        }
    }

    /// The nonzero entries, row by row, for the products of the per-sample path.
    pub fn sparse_rows(&self) -> SparseRows {
        let mut start = Vec::with_capacity(self.rows + 1);
        let (mut cols, mut values) = (Vec::new(), Vec::new());
        start.push(0);
        for i in 0..self.rows {
            for j in 0..self.cols {
                let v = self.at(i, j);
                if v != 0.0 {
                    cols.push(j);
                    values.push(v);
                }
            }
            start.push(cols.len());
        }
        let identity = self.rows == self.cols
            && cols.len() == self.rows
            && cols.iter().enumerate().all(|(i, &j)| i == j)
            && values.iter().all(|&v| v == 1.0);
        SparseRows {
            rows: self.rows,
            identity,
            start,
            cols,
            values,
        }
    }

    /// `self * other` (`rows x other.cols`; `self.cols` must equal `other.rows`).
    pub fn matmul(&self, other: &Dense) -> Dense {
        let mut out = Dense::zeros(self.rows, other.cols);
        for i in 0..self.rows {
            for k in 0..self.cols {
                let a = self.data[i * self.cols + k];
                if a == 0.0 {
                    continue;
                }
                let orow = &other.data[k * other.cols..(k + 1) * other.cols];
                let out_row = &mut out.data[i * other.cols..(i + 1) * other.cols];
                for (o, b) in out_row.iter_mut().zip(orow) {
                    *o += a * b;
                }
            }
        }
        out
    }

    /// `s * self`.
    pub fn scaled(&self, s: f64) -> Dense {
        Dense {
            rows: self.rows,
            cols: self.cols,
            data: self.data.iter().map(|v| v * s).collect(),
        }
    }

    /// `self + s * other`.
    pub fn add_scaled(&self, s: f64, other: &Dense) -> Dense {
        Dense {
            rows: self.rows,
            cols: self.cols,
            data: self
                .data
                .iter()
                .zip(&other.data)
                .map(|(a, b)| a + s * b)
                .collect(),
        }
    }

    /// Largest absolute column sum.
    pub fn norm_1(&self) -> f64 {
        (0..self.cols)
            .map(|j| (0..self.rows).map(|i| self.at(i, j).abs()).sum::<f64>())
            .fold(0.0, f64::max)
    }

    /// The block of rows `r0..r0+rows`, columns `c0..c0+cols`.
    pub fn block(&self, r0: usize, c0: usize, rows: usize, cols: usize) -> Dense {
        Dense::from_fn(rows, cols, |i, j| self.at(r0 + i, c0 + j))
    }

    /// The columns listed in `cols`, in that order.
    pub fn select_columns(&self, cols: &[usize]) -> Dense {
        Dense::from_fn(self.rows, cols.len(), |i, j| self.at(i, cols[j]))
    }

    /// Solves `self * X = rhs` by Gaussian elimination with partial pivoting; `None` when a
    /// pivot is exactly zero (singular to working precision).
    pub fn solve(&self, rhs: &Dense) -> Option<Dense> {
        let n = self.rows;
        let mut a = self.clone();
        let mut b = rhs.clone();
        for k in 0..n {
            let p = (k..n).max_by(|&x, &y| a.at(x, k).abs().total_cmp(&a.at(y, k).abs()))?;
            if a.at(p, k) == 0.0 {
                return None;
            }
            if p != k {
                for j in 0..n {
                    a.data.swap(k * n + j, p * n + j);
                }
                for j in 0..b.cols {
                    b.data.swap(k * b.cols + j, p * b.cols + j);
                }
            }
            let pivot = a.at(k, k);
            for i in k + 1..n {
                let f = a.at(i, k) / pivot;
                if f == 0.0 {
                    continue;
                }
                for j in k..n {
                    let v = a.at(i, j) - f * a.at(k, j);
                    a.set(i, j, v);
                }
                for j in 0..b.cols {
                    let v = b.at(i, j) - f * b.at(k, j);
                    b.set(i, j, v);
                }
            }
        }
        for k in (0..n).rev() {
            for j in 0..b.cols {
                let mut v = b.at(k, j);
                for i in k + 1..n {
                    v -= a.at(k, i) * b.at(i, j);
                }
                b.set(k, j, v / a.at(k, k));
            }
        }
        Some(b)
    }
}

/// A left pseudo-inverse computed from an SVD, with what the SVD says about it.
#[derive(Debug, Clone, PartialEq)]
pub struct PseudoInverse {
    /// `cols x rows`.
    pub matrix: Dense,
    /// All singular values, largest first.
    pub singular_values: Vec<f64>,
    /// Singular values kept (those above the cut-off).
    pub rank: usize,
    /// `σ_max / σ_min` over all singular values (infinite when one is zero).
    pub condition: f64,
    /// `σ_max / σ_rank`: the condition number of what was actually inverted.
    pub condition_used: f64,
}

/// SVD pseudo-inverse keeping singular values `σ > relative_cutoff * σ_max`.
///
/// Returns `None` only when the SVD itself fails (non-finite input).
pub fn pseudo_inverse(m: &Dense, relative_cutoff: f64) -> Option<PseudoInverse> {
    let fm = m.to_faer();
    let svd = fm.thin_svd().ok()?;
    let s = svd.S().column_vector();
    let k = s.nrows();
    let sv: Vec<f64> = (0..k).map(|i| s[i]).collect();
    let smax = sv.first().copied().unwrap_or(0.0);
    let rank = sv
        .iter()
        .filter(|&&x| x > relative_cutoff * smax && x > 0.0)
        .count();
    let u = svd.U();
    let v = svd.V();
    let mut out = Dense::zeros(m.cols, m.rows);
    for r in 0..rank {
        let inv = 1.0 / sv[r];
        for i in 0..m.cols {
            let vi = v[(i, r)] * inv;
            for j in 0..m.rows {
                out.data[i * m.rows + j] += vi * u[(j, r)];
            }
        }
    }
    let smin = sv.last().copied().unwrap_or(0.0);
    Some(PseudoInverse {
        matrix: out,
        condition: if smin > 0.0 {
            smax / smin
        } else {
            f64::INFINITY
        },
        condition_used: if rank > 0 {
            smax / sv[rank - 1]
        } else {
            f64::INFINITY
        },
        singular_values: sv,
        rank,
    })
}

/// Padé-13 coefficients (Higham 2005, "The scaling and squaring method for the matrix
/// exponential revisited").
const PADE13: [f64; 14] = [
    64764752532480000.0,
    32382376266240000.0,
    7771770303897600.0,
    1187353796428800.0,
    129060195264000.0,
    10559470521600.0,
    670442572800.0,
    33522128640.0,
    1323241920.0,
    40840800.0,
    960960.0,
    16380.0,
    182.0,
    1.0,
];
/// Largest 1-norm for which the degree-13 approximant is accurate to unit roundoff.
const THETA13: f64 = 5.371920351148152;

/// `exp(M)` by scaling and squaring with the degree-13 Padé approximant (Higham 2005).
///
/// Returns `None` when the Padé denominator is singular (only for non-finite input).
pub fn expm(m: &Dense) -> Option<Dense> {
    let n = m.rows;
    let norm = m.norm_1();
    if !norm.is_finite() {
        return None;
    }
    let s = if norm > THETA13 {
        (norm / THETA13).log2().ceil().max(0.0) as i32
    } else {
        0
    };
    let a = m.scaled(0.5f64.powi(s));
    let b = &PADE13;
    let id = Dense::identity(n);
    let a2 = a.matmul(&a);
    let a4 = a2.matmul(&a2);
    let a6 = a4.matmul(&a2);
    // U = A [A6 (b13 A6 + b11 A4 + b9 A2) + b7 A6 + b5 A4 + b3 A2 + b1 I]
    let inner_u = a6
        .scaled(b[13])
        .add_scaled(b[11], &a4)
        .add_scaled(b[9], &a2);
    let u_poly = a6
        .matmul(&inner_u)
        .add_scaled(b[7], &a6)
        .add_scaled(b[5], &a4)
        .add_scaled(b[3], &a2)
        .add_scaled(b[1], &id);
    let u = a.matmul(&u_poly);
    // V = A6 (b12 A6 + b10 A4 + b8 A2) + b6 A6 + b4 A4 + b2 A2 + b0 I
    let inner_v = a6
        .scaled(b[12])
        .add_scaled(b[10], &a4)
        .add_scaled(b[8], &a2);
    let v = a6
        .matmul(&inner_v)
        .add_scaled(b[6], &a6)
        .add_scaled(b[4], &a4)
        .add_scaled(b[2], &a2)
        .add_scaled(b[0], &id);
    let p = v.add_scaled(1.0, &u);
    let q = v.add_scaled(-1.0, &u);
    let mut r = q.solve(&p)?;
    for _ in 0..s {
        r = r.matmul(&r);
    }
    Some(r)
}

/// Zero-order-hold discretization of `xdot = A x + B u` over a step `h`:
/// `exp([[A, B], [0, 0]] h) = [[Ad, Bd], [0, I]]`, exact for inputs held over the step.
pub fn zoh(a: &Dense, b: &Dense, h: f64) -> Option<(Dense, Dense)> {
    let n = a.rows;
    let m = b.cols;
    let big = Dense::from_fn(n + m, n + m, |i, j| {
        if i < n && j < n {
            a.at(i, j) * h
        } else if i < n {
            b.at(i, j - n) * h
        } else {
            0.0
        }
    });
    let e = expm(&big)?;
    Some((e.block(0, 0, n, n), e.block(0, n, n, m)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn max_diff(a: &Dense, b: &Dense) -> f64 {
        a.data
            .iter()
            .zip(&b.data)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn expm_of_a_rotation_generator_is_a_rotation() {
        for &t in &[0.1, 1.0, 7.5, 40.0] {
            let m = Dense::from_fn(2, 2, |i, j| match (i, j) {
                (0, 1) => t,
                (1, 0) => -t,
                _ => 0.0,
            });
            let e = expm(&m).unwrap();
            let want = Dense::from_fn(2, 2, |i, j| match (i, j) {
                (0, 0) | (1, 1) => t.cos(),
                (0, 1) => t.sin(),
                _ => -t.sin(),
            });
            assert!(max_diff(&e, &want) < 1e-13 * (1.0 + t), "t = {t}");
        }
    }

    #[test]
    fn expm_of_a_jordan_block_and_a_triangular_matrix() {
        // exp([[l, 1], [0, l]] t) = e^{lt} [[1, t], [0, 1]]
        let (l, t) = (-3.0, 2.5);
        let m = Dense::from_fn(2, 2, |i, j| match (i, j) {
            (0, 0) | (1, 1) => l * t,
            (0, 1) => t,
            _ => 0.0,
        });
        let e = expm(&m).unwrap();
        let el = (l * t).exp();
        let want = Dense::from_fn(2, 2, |i, j| match (i, j) {
            (0, 0) | (1, 1) => el,
            (0, 1) => t * el,
            _ => 0.0,
        });
        assert!(max_diff(&e, &want) < 1e-15 * 10.0);
        // [[a, b], [0, c]] -> [[e^a, b (e^a - e^c)/(a - c)], [0, e^c]], large norm to exercise squaring.
        let (a, b, c) = (2.0, 30.0, -5.0);
        let m = Dense::from_fn(2, 2, |i, j| match (i, j) {
            (0, 0) => a,
            (0, 1) => b,
            (1, 1) => c,
            _ => 0.0,
        });
        let e = expm(&m).unwrap();
        let e01 = b * (a.exp() - c.exp()) / (a - c);
        assert!((e.at(0, 0) - a.exp()).abs() < 1e-14 * a.exp());
        assert!((e.at(0, 1) - e01).abs() < 1e-13 * e01.abs());
        assert!((e.at(1, 1) - c.exp()).abs() < 1e-14);
        assert_eq!(e.at(1, 0), 0.0);
    }

    #[test]
    fn zoh_of_a_first_order_lag_matches_the_closed_form() {
        // xdot = -a x + b u: Ad = e^{-ah}, Bd = b (1 - e^{-ah}) / a.
        let (a, b, h) = (2.0, 3.0, 0.05);
        let (ad, bd) = zoh(
            &Dense::from_fn(1, 1, |_, _| -a),
            &Dense::from_fn(1, 1, |_, _| b),
            h,
        )
        .unwrap();
        assert!((ad.at(0, 0) - (-a * h).exp()).abs() < 1e-16);
        assert!((bd.at(0, 0) - b * (-(-a * h).exp_m1()) / a).abs() < 1e-16);
    }

    #[test]
    fn pseudo_inverse_reports_rank_and_condition() {
        let m = Dense::from_fn(3, 2, |i, j| match (i, j) {
            (0, 0) => 2.0,
            (1, 1) => 1e-9,
            _ => 0.0,
        });
        let p = pseudo_inverse(&m, 1e-6).unwrap();
        assert_eq!(p.rank, 1);
        assert!((p.condition - 2e9).abs() < 1.0);
        assert!((p.matrix.at(0, 0) - 0.5).abs() < 1e-15);
        assert_eq!(p.matrix.at(1, 1), 0.0);
        let p = pseudo_inverse(&m, 0.0).unwrap();
        assert_eq!(p.rank, 2);
        assert!((p.matrix.at(1, 1) - 1e9).abs() < 1e-3);
    }

    /// A 5x7 matrix of mostly zeros with entries of every magnitude, a row of zeros and a
    /// row with one entry (-2.5e-9 at column 4), and a vector to multiply it by.
    fn mostly_zero() -> (Dense, Vec<f64>) {
        let a = Dense::from_fn(5, 7, |i, j| match (i, j) {
            (1, _) => 0.0,
            (3, 4) => -2.5e-9,
            (3, _) => 0.0,
            _ if (i + 2 * j) % 3 == 0 => ((i * 7 + j) as f64).sin() * 10f64.powi(j as i32 - 3),
            _ => 0.0,
        });
        let x = (0..7).map(|j| (j as f64 * 1.3).cos() * 1e3).collect();
        (a, x)
    }

    #[test]
    fn sparse_rows_give_the_dense_products_bit_for_bit() {
        // The mostly-zero matrix, and the identity, which is copied.
        let (a, x) = mostly_zero();
        let (mut dense, mut sparse) = (vec![0.0; 5], vec![f64::NAN; 5]);
        a.mul_vec(&x, &mut dense);
        let rows = a.sparse_rows();
        rows.mul_vec(&x, &mut sparse);
        assert_eq!(dense, sparse);
        assert_eq!(sparse[1], 0.0);
        assert_eq!(sparse[3], -2.5e-9 * x[4]);
        let mut added = vec![1.0; 5];
        rows.mul_vec_add(&x, &mut added);
        let expected: Vec<f64> = dense.iter().map(|d| 1.0 + d).collect();
        assert_eq!(added, expected);
        assert!(!rows.identity);
        let eye = Dense::identity(7).sparse_rows();
        assert!(eye.identity);
        let mut copied = vec![0.0; 7];
        eye.mul_vec(&x, &mut copied);
        assert_eq!(copied, x);
        // A scaled identity is not a copy.
        assert!(!Dense::identity(3).scaled(2.0).sparse_rows().identity);
    }

    #[test]
    fn columns_give_the_sparse_products_bit_for_bit() {
        // The same mostly-zero matrix as above, with the rows summed side by side; and a
        // stacked pair, whose product is the two products one after the other.
        let (a, x) = mostly_zero();
        let (mut sparse, mut by_columns) = (vec![0.0; 5], vec![f64::NAN; 6]);
        a.sparse_rows().mul_vec(&x, &mut sparse);
        a.columns().mul_vec(&x, &mut by_columns);
        assert_eq!(&by_columns[..5], &sparse[..]);
        assert!(by_columns[5].is_nan(), "only the matrix's rows are written");
        assert_eq!(by_columns[3], -2.5e-9 * x[4]);
        let b = Dense::from_fn(2, 7, |i, j| (i + j) as f64 - 3.0);
        let stacked = a.stacked(&b);
        assert_eq!((stacked.rows, stacked.cols), (7, 7));
        let mut both = vec![0.0; 7];
        stacked.columns().mul_vec(&x, &mut both);
        let mut lower = vec![0.0; 2];
        b.mul_vec(&x, &mut lower);
        assert_eq!(&both[..5], &sparse[..]);
        assert_eq!(&both[5..], &lower[..]);
        // Several blocks, the last one padded.
        let tall = stacked.stacked(&stacked).stacked(&a);
        assert!(tall.rows > 2 * Columns::BLOCK && !tall.rows.is_multiple_of(Columns::BLOCK));
        let (mut by_rows, mut by_blocks) = (vec![0.0; tall.rows], vec![0.0; tall.rows]);
        tall.sparse_rows().mul_vec(&x, &mut by_rows);
        tall.columns().mul_vec(&x, &mut by_blocks);
        assert_eq!(by_rows, by_blocks);
        assert_eq!(Dense::zeros(0, 3).columns().rows(), 0);
        // Columns of zeros are not stored, and their entries of x are not read.
        let c = Dense::from_fn(3, 6, |i, j| if j % 2 == 1 { (i + j) as f64 } else { 0.0 });
        assert_eq!(c.columns().used_columns(), &[1, 3, 5]);
        let mut x6 = vec![f64::NAN; 6];
        for j in [1, 3, 5] {
            x6[j] = j as f64;
        }
        let mut out3 = vec![0.0; 3];
        c.columns().mul_vec(&x6, &mut out3);
        assert_eq!(
            out3,
            vec![1.0 + 9.0 + 25.0, 2.0 + 12.0 + 30.0, 3.0 + 15.0 + 35.0]
        );
        let mut zero = vec![1.0; 2];
        Dense::zeros(2, 4).columns().mul_vec(&x6, &mut zero);
        assert_eq!(zero, vec![0.0, 0.0]);
    }
}
