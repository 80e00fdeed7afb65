//! AVX-512 kernels for the sign-function iteration on `9..=32`-dimensional matrices (the
//! Hamiltonian of a 5- to 16-state CARE; 20 x 20 for the B747).
//!
//! A column of such a matrix is two to four zmm registers, so a Gauss-Jordan step keeps the
//! pivot column in registers and updates every other column with two to four FMAs. The
//! generic kernels in [`crate::dense`] work in chunks of four (ymm) and swap rows; here the
//! matrix is copied into a 64-byte aligned buffer with columns padded to a multiple of eight
//! (every chunk is one cache line and a whole register), rows are never swapped (the pivot
//! rows are remembered and the permutation is applied once, in registers, when the inverse
//! is written back), and the row that a step pivots on is written with a masked move.
//!
//! Chosen at run time: [`invert`] and [`sign_update`] return `None` when the CPU lacks
//! AVX-512F or the size does not fit, and the caller uses the portable code.

use core::arch::x86_64::*;
use std::mem::MaybeUninit;

/// The largest dimension the kernels take (four zmm per column).
const MAX_N: usize = 32;

/// Whether the CPU runs AVX-512F (the detection is cached by `std`: one atomic load).
#[inline(always)]
fn available() -> bool {
    std::is_x86_feature_detected!("avx512f")
}

/// Gauss-Jordan inverse with partial pivoting of the column-major `n x n` matrix in `a`, in
/// place, with the contract of [`crate::dense::invert_in_place`]: `Some(log|det|)`, or
/// `Some(None)` when a pivot is zero, below `n eps ||A||_1` or not finite, or when a
/// candidate of a pivot search is NaN (NaN never becomes a pivot: the inverse would carry
/// it). `None` when the AVX-512 kernel does not apply (CPU or size), so that the caller
/// falls back to the portable code.
#[inline(always)]
pub(crate) fn invert(a: &mut [f64], n: usize) -> Option<Option<f64>> {
    if !(9..=MAX_N).contains(&n) || a.len() != n * n || !available() {
        return None;
    }
    // SAFETY: the CPU supports AVX-512F (checked above); the sizes are checked too.
    Some(unsafe { invert_avx512(a, n) })
}

/// [`invert`] without the checks, for the benchmark and the tests.
///
/// # Safety
/// The CPU must support AVX-512F; `9 <= n <= 32` and `a.len() == n * n`.
#[target_feature(enable = "avx512f")]
pub(crate) unsafe fn invert_avx512(a: &mut [f64], n: usize) -> Option<f64> {
    match n.div_ceil(8) {
        2 => gauss_jordan::<2>(a, n),
        3 => gauss_jordan::<3>(a, n),
        4 => gauss_jordan::<4>(a, n),
        _ => None,
    }
}

/// Column-major working copy, each column padded to `8 C` entries (zeros below row `n`).
#[repr(C, align(64))]
struct Padded(MaybeUninit<[f64; MAX_N * MAX_N]>);

/// Lane mask of the first `len` lanes (`len <= 8`).
#[inline(always)]
fn lanes(len: usize) -> __mmask8 {
    ((1u32 << len) - 1) as __mmask8
}

/// The 8-lane mask of chunk `i` of a row set given as one bit per row.
#[inline(always)]
fn chunk_mask(rows: u32, i: usize) -> __mmask8 {
    (rows >> (8 * i)) as __mmask8
}

/// One Gauss-Jordan step on the padded working copy: pivot in row `r` of column `k`.
struct Step {
    m: *mut f64,
    n: usize,
    k: usize,
    r: usize,
    /// `1 / |pivot|`, and whether the pivot is negative.
    inv_abs: f64,
    negative: bool,
}

impl Step {
    /// With `c` column `k` (`col`) with a zero in row `r`, divided by the pivot: every column
    /// `j != k` gets `col_j -= m[r, j] c`, and column `k` becomes `-c` with 1 in row `r`.
    ///
    /// This is the Gauss-Jordan step with the division of row `r` by the pivot deferred:
    /// the working copy holds the pivoted rows unscaled, and their scale (`1 / pivot`, each
    /// row is pivoted on once) is applied when the inverse is written back. Candidate rows
    /// have scale 1, and in the update of row `i` its own scale cancels, so every other
    /// entry is computed as before; row `r` is simply left alone, which spares a masked
    /// move per chunk of every column (the update is one broadcast and `C` FMAs).
    ///
    /// Returns column `k + 1` updated (not stored: it is the next step's pivot column), or
    /// zeros after the last step.
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn eliminate<const C: usize>(&self, col: &[__m512d; C]) -> [__m512d; C] {
        let Step {
            m,
            n,
            k,
            r,
            inv_abs,
            negative,
        } = *self;
        let stride = 8 * C;
        let zero = _mm512_setzero_pd();
        let inv_pivot = if negative { -inv_abs } else { inv_abs };
        let inv_v = _mm512_set1_pd(inv_pivot);
        let inv_abs_v = _mm512_set1_pd(inv_abs);
        let mut c = [zero; C];
        let mut c_abs = [zero; C];
        let mut row_mask = [0 as __mmask8; C];
        for i in 0..C {
            row_mask[i] = chunk_mask(1u32 << r, i);
            let masked = _mm512_mask_mov_pd(col[i], row_mask[i], zero);
            c[i] = _mm512_mul_pd(masked, inv_v);
            c_abs[i] = _mm512_mul_pd(masked, inv_abs_v);
        }
        // Column j updated, in registers.
        let update = |j: usize| -> [__m512d; C] {
            // SAFETY: row r and the aligned chunks of column j < n, written by the copy-in.
            unsafe {
                let p = m.add(j * stride);
                let a_r = _mm512_set1_pd(*p.add(r));
                let mut v = [zero; C];
                for i in 0..C {
                    v[i] = _mm512_fnmadd_pd(a_r, c[i], _mm512_load_pd(p.add(8 * i)));
                }
                v
            }
        };
        // Column k + 1 is the next pivot column: the same products with the pivot's sign
        // moved from c to the row-r entry (exact), so that they need not wait for it.
        let next = if k + 1 < n {
            // SAFETY: as in `update`.
            unsafe {
                let p = m.add((k + 1) * stride);
                let a = *p.add(r);
                let a_r = _mm512_set1_pd(if negative { -a } else { a });
                let mut v = [zero; C];
                for i in 0..C {
                    v[i] = _mm512_fnmadd_pd(a_r, c_abs[i], _mm512_load_pd(p.add(8 * i)));
                }
                v
            }
        } else {
            [zero; C]
        };
        let store = |j: usize, v: &[__m512d; C]| {
            for (i, x) in v.iter().enumerate() {
                // SAFETY: an aligned chunk of column j < n.
                unsafe { _mm512_store_pd(m.add(j * stride + 8 * i), *x) };
            }
        };
        for j in 0..k {
            store(j, &update(j));
        }
        for j in k + 2..n {
            store(j, &update(j));
        }
        // -c (negation is exact), 1 in row r.
        let one = _mm512_set1_pd(1.0);
        let mut v = [zero; C];
        for i in 0..C {
            v[i] = _mm512_mask_mov_pd(_mm512_sub_pd(zero, c[i]), row_mask[i], one);
        }
        store(k, &v);
        next
    }
}

/// Gauss-Jordan on an `n x n` matrix, `8 (C - 1) < n <= 8 C`.
#[inline]
#[target_feature(enable = "avx512f")]
fn gauss_jordan<const C: usize>(a: &mut [f64], n: usize) -> Option<f64> {
    debug_assert!(n > 8 * (C - 1) && n <= 8 * C && a.len() == n * n);
    let stride = 8 * C;
    let tail = lanes(n - 8 * (C - 1));
    let mut padded = Padded(MaybeUninit::uninit());
    let m = padded.0.as_mut_ptr().cast::<f64>();
    // Chunk `i` of column `j` of the working copy.
    let at = |j: usize, i: usize| j * stride + 8 * i;

    // Copy in, with the column sums of |A| for the singularity threshold. The last
    // `t = n - 8 (C - 1)` rows of a column are the top lanes of the eight-row window ending
    // it, moved down: whole loads and stores only (masked ones keep loads that overlap them
    // from being forwarded, and the caller has just written or is about to read `a`).
    let t = n - 8 * (C - 1);
    let shift_down = _mm512_add_epi64(
        _mm512_set_epi64(7, 6, 5, 4, 3, 2, 1, 0),
        _mm512_set1_epi64(8 - t as i64),
    );
    let mut norm_1 = 0.0f64;
    for j in 0..n {
        let src = a[j * n..(j + 1) * n].as_ptr();
        let mut sum = _mm512_setzero_pd();
        for i in 0..C {
            // SAFETY: chunk i < C - 1 reads entries 8 i..8 i + 8 <= 8 (C - 1) < n of column
            // j, the last one entries n - 8..n (n > 8); the store is an aligned chunk of
            // `padded` (at(j, i) + 8 <= 8 C n <= MAX_N^2).
            let v = unsafe {
                let v = if i + 1 < C {
                    _mm512_loadu_pd(src.add(8 * i))
                } else {
                    _mm512_maskz_permutexvar_pd(tail, shift_down, _mm512_loadu_pd(src.add(n - 8)))
                };
                _mm512_store_pd(m.add(at(j, i)), v);
                v
            };
            sum = _mm512_add_pd(sum, _mm512_abs_pd(v));
        }
        let s = _mm512_reduce_add_pd(sum);
        // NaN sums never win, as in `Dense::norm_1`.
        if s > norm_1 {
            norm_1 = s;
        }
    }
    let tiny = (n as f64) * f64::EPSILON * norm_1;

    let mut candidates: u32 = ((1u64 << n) - 1) as u32;
    let mut pivot_rows = [0i64; MAX_N];
    let mut inv_pivots = [0.0f64; MAX_N];
    let (mut det_mantissa, mut det_exponent) = (_mm_set_sd(1.0), _mm_setzero_pd());
    let zero = _mm512_setzero_pd();
    // The pivot column of the coming step lives in registers: step k updates column k + 1
    // first and keeps it, so that the chain from one pivot search to the next (the critical
    // path of the inverse) never goes through memory.
    let mut col = [zero; C];
    for (i, v) in col.iter_mut().enumerate() {
        // SAFETY: an aligned chunk of column 0, written by the copy-in.
        *v = unsafe { _mm512_load_pd(m.add(at(0, i))) };
    }
    for k in 0..n {
        // The largest |entry| of column k among the rows not yet pivoted on, in every lane,
        // and the rows where the column is negative or NaN. The maximum is taken on the bit
        // patterns (for doubles without sign, integer order is numeric order, and a NaN
        // candidate is refused anyway): integer maxima take one cycle, vmaxpd four, and
        // this search is the critical path of the inverse.
        let sign = _mm512_set1_epi64(i64::MAX);
        let mut abs = [_mm512_setzero_si512(); C];
        let mut nan_rows = 0u32;
        let mut negative_rows = 0u32;
        for i in 0..C {
            let cand = chunk_mask(candidates, i);
            abs[i] = _mm512_maskz_and_epi64(cand, _mm512_castpd_si512(col[i]), sign);
            nan_rows |=
                (_mm512_mask_cmp_pd_mask::<_CMP_UNORD_Q>(cand, col[i], col[i]) as u32) << (8 * i);
            negative_rows |=
                (_mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(cand, col[i], zero) as u32) << (8 * i);
        }
        // A tree over the chunks, then a butterfly over the lanes.
        let mut best = abs[0];
        if C == 4 {
            best = _mm512_max_epi64(
                _mm512_max_epi64(abs[0], abs[1]),
                _mm512_max_epi64(abs[2], abs[3 % C]),
            );
        } else {
            for a in &abs[1..] {
                best = _mm512_max_epi64(best, *a);
            }
        }
        best = _mm512_max_epi64(best, _mm512_shuffle_i64x2::<0b01_00_11_10>(best, best));
        best = _mm512_max_epi64(best, _mm512_shuffle_i64x2::<0b10_11_00_01>(best, best));
        best = _mm512_max_epi64(best, _mm512_shuffle_epi32::<0b01_00_11_10>(best));
        let best_abs = _mm512_cvtsd_f64(_mm512_castsi512_pd(best));
        // Started before the row is known: 1 / -x is exactly -(1 / x).
        let inv_abs = 1.0 / best_abs;
        if nan_rows != 0 {
            return None;
        }
        if best_abs == 0.0 || best_abs <= tiny || !best_abs.is_finite() {
            return None;
        }
        // The first candidate row holding it.
        let mut hits = 0u32;
        for i in 0..C {
            let cand = chunk_mask(candidates, i);
            hits |= (_mm512_mask_cmpeq_epi64_mask(cand, abs[i], best) as u32) << (8 * i);
        }
        if hits == 0 {
            return None;
        }
        let r = hits.trailing_zeros() as usize;
        candidates &= !(1u32 << r);
        pivot_rows[k] = r as i64;
        let negative = negative_rows & (1u32 << r) != 0;
        let inv_pivot = if negative { -inv_abs } else { inv_abs };
        // log|det| as a mantissa in [1, 2) and a sum of exponents (vgetmant / vgetexp: exact,
        // subnormals included, and no call that would clear the upper halves of the
        // registers holding the column).
        let b = _mm_set_sd(best_abs);
        let product = _mm_mul_sd(
            det_mantissa,
            _mm_getmant_sd::<_MM_MANT_NORM_1_2, _MM_MANT_SIGN_ZERO>(b, b),
        );
        det_exponent = _mm_add_sd(
            det_exponent,
            _mm_add_sd(_mm_getexp_sd(b, b), _mm_getexp_sd(product, product)),
        );
        det_mantissa = _mm_getmant_sd::<_MM_MANT_NORM_1_2, _MM_MANT_SIGN_ZERO>(product, product);
        inv_pivots[k] = inv_pivot;
        let step = Step {
            m,
            n,
            k,
            r,
            inv_abs,
            negative,
        };
        col = step.eliminate::<C>(&col);
    }

    // Step k pivoted on row r_k, so the working copy M is the inverse with rows and columns
    // relabelled, and row r_k still to be divided by pivot k: inv(A)[k, r_j] =
    // M[r_k, j] / pivot_k. Column r_j of the inverse gathers column j of M at rows r_0, r_1,
    // ..: a permutation within the C registers of a column, then a product with the
    // reciprocal pivots in step order.
    // Output chunk o covers rows 8 o.., the last one rows n - 8..n (overlapping the one
    // before it with the same values: whole stores, for the reason of the copy-in).
    let out_row = |o: usize| if o + 1 < C { 8 * o } else { n - 8 };
    let mut index = [_mm512_setzero_si512(); C];
    let mut high = [0 as __mmask8; C];
    let mut scale = [zero; C];
    for o in 0..C {
        // SAFETY: 8 entries of `pivot_rows` and `inv_pivots` (out_row(o) + 8 <= n <= MAX_N).
        unsafe {
            index[o] = _mm512_loadu_si512(pivot_rows.as_ptr().add(out_row(o)).cast());
            scale[o] = _mm512_loadu_pd(inv_pivots.as_ptr().add(out_row(o)));
        }
        high[o] = _mm512_test_epi64_mask(index[o], _mm512_set1_epi64(16));
    }
    for j in 0..n {
        let mut col = [zero; C];
        for (i, v) in col.iter_mut().enumerate() {
            // SAFETY: an aligned chunk of column j < n.
            *v = unsafe { _mm512_load_pd(m.add(at(j, i))) };
        }
        let dst = a[pivot_rows[j] as usize * n..][..n].as_mut_ptr();
        for o in 0..C {
            // Lanes choose among 16 entries by index bits 0-3 (bit 3 picks the second
            // table), and between the two tables of 16 by bit 4.
            let low = _mm512_permutex2var_pd(col[0], index[o], col[1.min(C - 1)]);
            let v = if C > 2 {
                let upper = _mm512_permutex2var_pd(col[2.min(C - 1)], index[o], col[C - 1]);
                _mm512_mask_blend_pd(high[o], low, upper)
            } else {
                low
            };
            let v = _mm512_mul_pd(v, scale[o]);
            // SAFETY: rows out_row(o)..out_row(o) + 8 <= n of a column of `a`.
            unsafe { _mm512_storeu_pd(dst.add(out_row(o)), v) };
        }
    }
    Some(_mm_cvtsd_f64(det_mantissa).ln() + _mm_cvtsd_f64(det_exponent) * std::f64::consts::LN_2)
}

/// The sign iteration's update `Z <- h1 Z + h2 Z⁻¹` on the column-major `n x n` matrices
/// `z` and `inv` (`n >= 8`), returning `(max_j sum_i |new - old|, max_j sum_i |new|)`, the
/// 1-norms of the change and of the new iterate. Each entry is computed as the portable
/// loop computes it (`h1 z + h2 inv`, two products and a sum, no FMA); the column sums run
/// in eight lanes. `None` when the CPU lacks AVX-512F or `n < 8`.
#[inline(always)]
pub(crate) fn sign_update(
    z: &mut [f64],
    inv: &[f64],
    n: usize,
    h1: f64,
    h2: f64,
) -> Option<(f64, f64)> {
    if n < 8 || z.len() != n * n || inv.len() != n * n || !available() {
        return None;
    }
    // SAFETY: the CPU supports AVX-512F (checked above); the sizes are checked too.
    Some(unsafe { sign_update_avx512(z, inv, n, h1, h2) })
}

#[target_feature(enable = "avx512f")]
fn sign_update_avx512(z: &mut [f64], inv: &[f64], n: usize, h1: f64, h2: f64) -> (f64, f64) {
    let (h1v, h2v) = (_mm512_set1_pd(h1), _mm512_set1_pd(h2));
    let full = n / 8;
    let left = n % 8;
    // The last n % 8 rows are the top lanes of the eight-row window ending the column: a
    // whole load and store (a masked store would stall the next column's loads, which
    // overlap its masked-off lanes, until it reaches the cache).
    let window = (0xffu32 << (8 - left)) as __mmask8;
    let (mut diff_norm, mut new_norm) = (0.0f64, 0.0f64);
    for (zc, ic) in z.chunks_exact_mut(n).zip(inv.chunks_exact(n)) {
        let (zp, ip) = (zc.as_mut_ptr(), ic.as_ptr());
        let (mut dsum, mut nsum) = (_mm512_setzero_pd(), _mm512_setzero_pd());
        let new_of = |zv: __m512d, iv: __m512d| {
            _mm512_add_pd(_mm512_mul_pd(h1v, zv), _mm512_mul_pd(h2v, iv))
        };
        // The window first, from the old entries (the last whole chunk overlaps it).
        let tail = (left != 0).then(|| {
            // SAFETY: entries n - 8..n of the columns zc and ic (n >= 8).
            let zv = unsafe { _mm512_loadu_pd(zp.add(n - 8)) };
            let new = new_of(zv, unsafe { _mm512_loadu_pd(ip.add(n - 8)) });
            dsum = _mm512_mask_abs_pd(_mm512_setzero_pd(), window, _mm512_sub_pd(new, zv));
            nsum = _mm512_mask_abs_pd(_mm512_setzero_pd(), window, new);
            new
        });
        for c in 0..full {
            // SAFETY: entries 8 c..8 c + 8 <= n of the columns zc and ic (length n).
            unsafe {
                let zv = _mm512_loadu_pd(zp.add(8 * c));
                let new = new_of(zv, _mm512_loadu_pd(ip.add(8 * c)));
                dsum = _mm512_add_pd(dsum, _mm512_abs_pd(_mm512_sub_pd(new, zv)));
                nsum = _mm512_add_pd(nsum, _mm512_abs_pd(new));
                _mm512_storeu_pd(zp.add(8 * c), new);
            }
        }
        if let Some(new) = tail {
            // SAFETY: entries n - 8..n of the column zc; the rows it shares with the last
            // whole chunk get the same values again.
            unsafe { _mm512_storeu_pd(zp.add(n - 8), new) };
        }
        diff_norm = diff_norm.max(_mm512_reduce_add_pd(dsum));
        new_norm = new_norm.max(_mm512_reduce_add_pd(nsum));
    }
    (diff_norm, new_norm)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dense::{invert_in_place_portable, invert_work_len, Dense};

    /// Entries uniform in [-0.5, 0.5) from a linear congruential generator.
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

    fn portable(a: &Dense) -> (Dense, Option<f64>) {
        let n = a.rows;
        let mut inv = a.clone();
        let log_det = invert_in_place_portable(
            &mut inv,
            &mut vec![0; n],
            &mut vec![0.0; invert_work_len(n)],
        );
        (inv, log_det)
    }

    /// The AVX-512 result, or `None` on a CPU without AVX-512F (the comparison is skipped).
    fn vectorised(a: &Dense) -> Option<(Dense, Option<f64>)> {
        let mut inv = a.clone();
        invert(&mut inv.data, a.rows).map(|log_det| (inv, log_det))
    }

    /// Largest `|x - y| / (r_i c_j)` over the entries, for positive row and column weights.
    fn weighted_diff(x: &Dense, y: &Dense, r: &[f64], c: &[f64]) -> f64 {
        let mut worst = 0.0f64;
        for j in 0..x.cols {
            for i in 0..x.rows {
                worst = worst.max((x.at(i, j) - y.at(i, j)).abs() / (r[i] * c[j]));
            }
        }
        worst
    }

    #[test]
    fn matches_the_portable_inverse_on_random_matrices() {
        if !available() {
            return;
        }
        for n in 9..=MAX_N {
            for seed in 0..5 {
                let a = sample(n, 1000 * n as u64 + seed);
                let (expected, expected_log_det) = portable(&a);
                let (inv, log_det) = vectorised(&a).expect("AVX-512F kernel for 9..=32");
                let scale = expected.data.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let ones = vec![1.0; n];
                let diff = weighted_diff(&inv, &expected, &ones, &ones) / scale;
                assert!(diff < 1e-12, "n={n} seed={seed}: {diff:e}");
                let (l, el) = (log_det.unwrap(), expected_log_det.unwrap());
                assert!(
                    (l - el).abs() < 1e-12 * el.abs().max(1.0),
                    "n={n}: {l} {el}"
                );
            }
        }
    }

    #[test]
    fn matches_the_portable_inverse_on_badly_scaled_matrices() {
        if !available() {
            return;
        }
        // A = D1 S D2 with D1, D2 spanning 1e-3..1e3 (entries over twelve decades; wider and
        // the small pivots fall below the singularity threshold n eps ||A||_1): inv(A) = D2⁻¹ inv(S) D1⁻¹, so entry
        // (i, j) is measured against 1 / (d2_i d1_j) (times the size of inv(S)).
        for n in [9, 12, 16, 20, 23, 24, 31, 32] {
            let s = sample(n, 77 + n as u64);
            let d1: Vec<f64> = (0..n)
                .map(|i| 10f64.powf(-3.0 + 6.0 * ((i * 7) % n) as f64 / (n - 1) as f64))
                .collect();
            let d2: Vec<f64> = (0..n)
                .map(|i| 10f64.powf(3.0 - 6.0 * ((i * 5) % n) as f64 / (n - 1) as f64))
                .collect();
            let a = Dense::from_fn(n, n, |i, j| d1[i] * s.at(i, j) * d2[j]);
            let (expected, expected_log_det) = portable(&a);
            let (inv, log_det) = vectorised(&a).unwrap();
            let (s_inv, _) = portable(&s);
            let s_scale = s_inv.data.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let r: Vec<f64> = d2.iter().map(|v| s_scale / v).collect();
            let c: Vec<f64> = d1.iter().map(|v| 1.0 / v).collect();
            let diff = weighted_diff(&inv, &expected, &r, &c);
            assert!(diff < 1e-12, "n={n}: {diff:e}");
            // As accurate as the portable code against inv(S) scaled (1e-14 for both).
            let reference = Dense::from_fn(n, n, |i, j| s_inv.at(i, j) / (d2[i] * d1[j]));
            let (err, expected_err) = (
                weighted_diff(&inv, &reference, &r, &c),
                weighted_diff(&expected, &reference, &r, &c),
            );
            assert!(
                err < 1e-12 && err < 10.0 * expected_err + 1e-14,
                "n={n}: {err:e} {expected_err:e}"
            );
            let (l, el) = (log_det.unwrap(), expected_log_det.unwrap());
            assert!(
                (l - el).abs() < 1e-12 * el.abs().max(1.0),
                "n={n}: {l} {el}"
            );
        }
    }

    #[test]
    fn pivots_on_the_largest_entry_of_a_permuted_matrix() {
        if !available() {
            return;
        }
        // A permutation matrix with tiny entries elsewhere: every step must pick the row of
        // the 1, and the inverse is the transpose up to O(1e-10).
        let n = 20;
        let target = |j: usize| (7 * j + 3) % n;
        let a = Dense::from_fn(n, n, |i, j| {
            if i == target(j) {
                1.0
            } else {
                1e-10 * ((i + 2 * j) % 5) as f64
            }
        });
        let (inv, log_det) = vectorised(&a).unwrap();
        for j in 0..n {
            for i in 0..n {
                let e = if j == target(i) { 1.0 } else { 0.0 };
                assert!((inv.at(i, j) - e).abs() < 1e-8, "({i}, {j})");
            }
        }
        assert!(log_det.unwrap().abs() < 1e-8);
    }

    #[test]
    fn nan_and_singular_matrices_give_none() {
        if !available() {
            return;
        }
        for n in [9, 20, 32] {
            let a = sample(n, 5 + n as u64);
            for (i, j) in [(0, 0), (n - 1, 0), (3, n - 1), (n - 1, n - 1)] {
                let mut bad = a.clone();
                *bad.at_mut(i, j) = f64::NAN;
                assert_eq!(vectorised(&bad).unwrap().1, None, "NaN at ({i}, {j})");
                assert_eq!(portable(&bad).1, None, "portable, NaN at ({i}, {j})");
                *bad.at_mut(i, j) = f64::INFINITY;
                assert_eq!(vectorised(&bad).unwrap().1, None, "inf at ({i}, {j})");
            }
            // Two equal columns: singular to working precision.
            let mut singular = a.clone();
            for i in 0..n {
                *singular.at_mut(i, n - 1) = singular.at(i, 1);
            }
            assert_eq!(vectorised(&singular).unwrap().1, None);
            assert_eq!(portable(&singular).1, None);
            assert_eq!(vectorised(&Dense::zeros(n, n)).unwrap().1, None);
        }
    }

    #[test]
    fn sign_update_matches_the_portable_loop() {
        if !available() {
            return;
        }
        for n in [8, 9, 20, 23, 40] {
            let z = sample(n, 3 + n as u64);
            let inv = sample(n, 4 + n as u64);
            let (h1, h2) = (0.37, 1.9);
            let mut expected = z.clone();
            let (mut diff_norm, mut new_norm) = (0.0f64, 0.0f64);
            for (zc, ic) in expected
                .data
                .chunks_exact_mut(n)
                .zip(inv.data.chunks_exact(n))
            {
                let (mut d, mut s) = (0.0, 0.0);
                for (zv, iv) in zc.iter_mut().zip(ic) {
                    let new = h1 * *zv + h2 * iv;
                    d += (new - *zv).abs();
                    s += new.abs();
                    *zv = new;
                }
                diff_norm = diff_norm.max(d);
                new_norm = new_norm.max(s);
            }
            let mut got = z.clone();
            let (d, s) = sign_update(&mut got.data, &inv.data, n, h1, h2).unwrap();
            assert_eq!(got, expected, "n={n}");
            assert!((d - diff_norm).abs() <= 1e-14 * diff_norm, "n={n}");
            assert!((s - new_norm).abs() <= 1e-14 * new_norm, "n={n}");
        }
        assert!(sign_update(&mut [0.0; 49], &[0.0; 49], 7, 1.0, 1.0).is_none());
    }
}
