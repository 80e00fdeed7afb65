//! Real Schur decomposition `A = Z T Z'` (T upper quasi-triangular, Z orthogonal).
//!
//! faer 0.24 computes eigenvalues through a real Schur form but does not expose the form
//! itself, and the Bartels-Stewart Lyapunov solver needs it. This is the classical
//! Householder Hessenberg reduction followed by the Francis double-shift QR iteration
//! (EISPACK `orthes`/`hqr2`, as in JAMA), with negligible subdiagonals set to zero on
//! deflation and real 2x2 pairs split, so that every remaining 2x2 block has a complex pair.

// Index loops mirror the published algorithms line by line, which is what makes them checkable.
#![allow(clippy::needless_range_loop)]

use crate::dense::{abs_max_ignoring_nan, axpy, dot, split_exponent, Dense};

/// `T` and `Z` with `A = Z T Z'`; `eig_re`, `eig_im` are the eigenvalues in diagonal order.
pub(crate) struct RealSchur {
    pub t: Dense,
    pub z: Dense,
    pub eig_re: Vec<f64>,
    pub eig_im: Vec<f64>,
}

/// The QR iteration did not converge within `30 n` sweeps per eigenvalue (never seen on
/// finite input; NaN input is rejected before it gets here).
#[derive(Debug)]
pub(crate) struct SchurNoConvergence;

/// Real Schur form of the square matrix `a`. When `want_z` is false, `z` is left as the
/// identity and only the eigenvalues are meaningful: the QR sweeps then work on the active
/// window alone (EISPACK `hqr`), and `t` is not a Schur form.
#[inline(always)]
pub(crate) fn real_schur(a: &Dense, want_z: bool) -> Result<RealSchur, SchurNoConvergence> {
    let n = a.rows;
    let mut h = a.clone();
    let mut z = Dense::identity(n);
    if n == 0 {
        return Ok(RealSchur {
            t: h,
            z,
            eig_re: vec![],
            eig_im: vec![],
        });
    }
    // Far from 1 the shifts' products underflow or overflow (entries of 1e-200 give a
    // Schur form that is wrong in the leading digits): there the matrix is scaled by a
    // power of two near 1 / max|a_ij|, exactly, and T and the eigenvalues scaled back.
    let largest = abs_max_ignoring_nan(&h.data);
    let scale = if largest.is_finite() && largest > 0.0 && !(1e-100..=1e100).contains(&largest) {
        // Clamped so that both powers are normal numbers (exact scalings).
        let (_, e) = split_exponent(largest);
        Some(e.clamp(-1000, 1000) as i32)
    } else {
        None
    };
    if let Some(e) = scale {
        let down = 2f64.powi(-e);
        for v in &mut h.data {
            *v *= down;
        }
    }
    hessenberg(&mut h, &mut z, want_z);
    let (mut eig_re, mut eig_im) = francis_qr(&mut h, &mut z, want_z)?;
    if let Some(e) = scale {
        let up = 2f64.powi(e);
        for v in h.data.iter_mut().chain(&mut eig_re).chain(&mut eig_im) {
            *v *= up;
        }
    }
    Ok(RealSchur {
        t: h,
        z,
        eig_re,
        eig_im,
    })
}

/// The Householder vector of `x`, in place (EISPACK `orthes`): `x / scale` with `g`
/// subtracted from its first entry, where `scale = Σ|x_i|` and `g = -sign(x_0) ‖x / scale‖`.
/// Returns `(scale, g, hh)` with `hh = u'u / 2`, or `None` for a zero `x` (left as it is).
#[inline(always)]
fn householder(x: &mut [f64]) -> Option<(f64, f64, f64)> {
    let scale: f64 = x.iter().map(|v| v.abs()).sum();
    if scale == 0.0 {
        return None;
    }
    let mut hh = 0.0;
    for v in x.iter_mut().rev() {
        *v /= scale;
        hh += *v * *v;
    }
    let mut g = hh.sqrt();
    if x[0] > 0.0 {
        g = -g;
    }
    hh -= x[0] * g;
    x[0] -= g;
    Some((scale, g, hh))
}

/// Householder reduction to upper Hessenberg form, accumulating the transformations in `v`.
#[inline(always)]
fn hessenberg(h: &mut Dense, v: &mut Dense, want_v: bool) {
    let n = h.rows;
    if n < 3 {
        return;
    }
    // The closed loops of flight-control models are this small: whole columns in registers.
    match n {
        8 => return hessenberg_fixed::<8>(h, v, want_v),
        10 => return hessenberg_fixed::<10>(h, v, want_v),
        12 => return hessenberg_fixed::<12>(h, v, want_v),
        _ => {}
    }
    let high = n - 1;
    let mut ort = vec![0.0; n];
    let mut f = vec![0.0; n];
    for m in 1..high {
        ort[m..=high].copy_from_slice(&h.data[(m - 1) * n + m..(m - 1) * n + high + 1]);
        let Some((scale, g, hh)) = householder(&mut ort[m..=high]) else {
            continue;
        };
        // H = (I - u u'/hh) H (I - u u'/hh), both products on contiguous columns.
        let u = &ort[m..=high];
        for j in m..n {
            let col = &mut h.data[j * n + m..j * n + high + 1];
            let f = dot(u, col) / hh;
            axpy(-f, u, col);
        }
        // Right product: f = H u / hh (a combination of columns), then column j -= f u_j.
        f.fill(0.0);
        for (jj, &uj) in u.iter().enumerate() {
            let j = m + jj;
            axpy(uj / hh, &h.data[j * n..j * n + high + 1], &mut f[..=high]);
        }
        for (jj, &uj) in u.iter().enumerate() {
            let j = m + jj;
            axpy(-uj, &f[..=high], &mut h.data[j * n..j * n + high + 1]);
        }
        ort[m] *= scale;
        *h.at_mut(m, m - 1) = scale * g;
    }
    if want_v {
        for m in (1..high).rev() {
            if h.at(m, m - 1) != 0.0 {
                for i in m + 1..=high {
                    ort[i] = h.at(i, m - 1);
                }
                let hm = h.at(m, m - 1);
                let u = &ort[m..=high];
                for col in v.data[m * n..(high + 1) * n].chunks_exact_mut(n) {
                    let vj = &mut col[m..=high];
                    let mut g = 0.0;
                    for (o, vv) in u.iter().zip(vj.iter()) {
                        g += o * vv;
                    }
                    // Double division avoids possible underflow.
                    g = (g / u[0]) / hm;
                    for (vv, o) in vj.iter_mut().zip(u) {
                        *vv += g * o;
                    }
                }
            }
        }
    }
    for j in 0..n {
        for i in j + 2..n {
            *h.at_mut(i, j) = 0.0;
        }
    }
}

/// [`hessenberg`] for `N x N`: the same reflectors, applied to whole columns of fixed length
/// (the reflector is zero above row `m`), so that each column operation is a few vector
/// instructions instead of a short loop; `v` accumulates them forwards, `V ← V (I - uu'/hh)`.
#[inline(always)]
fn hessenberg_fixed<const N: usize>(h: &mut Dense, v: &mut Dense, want_v: bool) {
    debug_assert_eq!(h.rows, N);
    fn column<const N: usize>(d: &mut [f64], j: usize) -> &mut [f64; N] {
        (&mut d[j * N..(j + 1) * N])
            .try_into()
            .expect("column of N rows")
    }
    for m in 1..N - 1 {
        let mut u = [0.0f64; N];
        u[m..].copy_from_slice(&column::<N>(&mut h.data, m - 1)[m..]);
        let Some((scale, g, hh)) = householder(&mut u[m..]) else {
            continue;
        };
        let inv_hh = 1.0 / hh;
        // H = (I - u u'/hh) H: columns m.. (the ones before have zeros where u lives).
        for j in m..N {
            let col = column::<N>(&mut h.data, j);
            let mut f = 0.0;
            for i in 0..N {
                f += u[i] * col[i];
            }
            let f = f * inv_hh;
            for i in 0..N {
                col[i] -= f * u[i];
            }
        }
        // H = H (I - u u'/hh), and V likewise.
        let right = |d: &mut [f64]| {
            let mut f = [0.0f64; N];
            for j in m..N {
                let col = column::<N>(d, j);
                for i in 0..N {
                    f[i] += u[j] * col[i];
                }
            }
            for j in m..N {
                let col = column::<N>(d, j);
                let s = u[j] * inv_hh;
                for i in 0..N {
                    col[i] -= s * f[i];
                }
            }
        };
        right(&mut h.data);
        if want_v {
            right(&mut v.data);
        }
        let hm = column::<N>(&mut h.data, m - 1);
        hm[m] = scale * g;
        for x in &mut hm[m + 1..] {
            *x = 0.0;
        }
    }
}

/// Francis double-shift QR on an upper Hessenberg `h`, accumulating into `v`.
#[inline(always)]
fn francis_qr(
    h: &mut Dense,
    v: &mut Dense,
    want_v: bool,
) -> Result<(Vec<f64>, Vec<f64>), SchurNoConvergence> {
    let nn = h.rows;
    let mut d = vec![0.0; nn];
    let mut e = vec![0.0; nn];
    let eps = f64::EPSILON;
    let mut exshift = 0.0;
    let (mut p, mut q, mut r, mut s, mut z);
    let (mut w, mut x, mut y);
    let mut norm = 0.0;
    for i in 0..nn {
        for j in i.saturating_sub(1)..nn {
            norm += h.at(i, j).abs();
        }
    }
    let mut n = nn as isize - 1;
    let mut iter = 0usize;
    let mut total_iter = 0usize;
    let max_total = 30 * nn.max(1) * 4;
    while n >= 0 {
        let nu = n as usize;
        // Look for a single small subdiagonal element.
        let mut l = nu;
        while l > 0 {
            s = h.at(l - 1, l - 1).abs() + h.at(l, l).abs();
            if s == 0.0 {
                s = norm;
            }
            if h.at(l, l - 1).abs() <= eps * s {
                *h.at_mut(l, l - 1) = 0.0;
                break;
            }
            l -= 1;
        }
        if l == nu {
            // One root found.
            *h.at_mut(nu, nu) += exshift;
            d[nu] = h.at(nu, nu);
            e[nu] = 0.0;
            n -= 1;
            iter = 0;
        } else if l + 1 == nu {
            // Two roots found.
            let m1 = nu - 1;
            w = h.at(nu, m1) * h.at(m1, nu);
            p = (h.at(m1, m1) - h.at(nu, nu)) / 2.0;
            q = p * p + w;
            z = q.abs().sqrt();
            *h.at_mut(nu, nu) += exshift;
            *h.at_mut(m1, m1) += exshift;
            x = h.at(nu, nu);
            if q >= 0.0 {
                // Real pair: rotate the 2x2 block to upper triangular form.
                z = if p >= 0.0 { p + z } else { p - z };
                d[m1] = x + z;
                d[nu] = d[m1];
                if z != 0.0 {
                    d[nu] = x - w / z;
                }
                e[m1] = 0.0;
                e[nu] = 0.0;
                x = h.at(nu, m1);
                s = x.abs() + z.abs();
                p = x / s;
                q = z / s;
                r = (p * p + q * q).sqrt();
                p /= r;
                q /= r;
                let (j_end, i_start) = if want_v { (nn, 0) } else { (nu + 1, m1) };
                for j in m1..j_end {
                    z = h.at(m1, j);
                    *h.at_mut(m1, j) = q * z + p * h.at(nu, j);
                    *h.at_mut(nu, j) = q * h.at(nu, j) - p * z;
                }
                for i in i_start..=nu {
                    z = h.at(i, m1);
                    *h.at_mut(i, m1) = q * z + p * h.at(i, nu);
                    *h.at_mut(i, nu) = q * h.at(i, nu) - p * z;
                }
                if want_v {
                    for i in 0..nn {
                        z = v.at(i, m1);
                        *v.at_mut(i, m1) = q * z + p * v.at(i, nu);
                        *v.at_mut(i, nu) = q * v.at(i, nu) - p * z;
                    }
                }
                *h.at_mut(nu, m1) = 0.0;
                // Diagonal after the rotation, for consistency with T.
                d[m1] = h.at(m1, m1);
                d[nu] = h.at(nu, nu);
            } else {
                // Complex pair.
                d[m1] = x + p;
                d[nu] = x + p;
                e[m1] = z;
                e[nu] = -z;
            }
            n -= 2;
            iter = 0;
        } else {
            // No convergence yet: form the shift.
            x = h.at(nu, nu);
            y = 0.0;
            w = 0.0;
            if l < nu {
                y = h.at(nu - 1, nu - 1);
                w = h.at(nu, nu - 1) * h.at(nu - 1, nu);
            }
            if iter == 10 {
                // Wilkinson's original ad hoc shift.
                exshift += x;
                for i in 0..=nu {
                    *h.at_mut(i, i) -= x;
                }
                s = h.at(nu, nu - 1).abs() + h.at(nu - 1, nu - 2).abs();
                x = 0.75 * s;
                y = x;
                w = -0.4375 * s * s;
            }
            if iter == 30 {
                // MATLAB's ad hoc shift.
                s = (y - x) / 2.0;
                s = s * s + w;
                if s > 0.0 {
                    s = s.sqrt();
                    if y < x {
                        s = -s;
                    }
                    s = x - w / ((y - x) / 2.0 + s);
                    for i in 0..=nu {
                        *h.at_mut(i, i) -= s;
                    }
                    exshift += s;
                    x = 0.964;
                    y = x;
                    w = x;
                }
            }
            iter += 1;
            total_iter += 1;
            if total_iter > max_total {
                return Err(SchurNoConvergence);
            }
            // Look for two consecutive small subdiagonal elements.
            let mut m = nu - 2;
            loop {
                z = h.at(m, m);
                r = x - z;
                s = y - z;
                p = (r * s - w) / h.at(m + 1, m) + h.at(m, m + 1);
                q = h.at(m + 1, m + 1) - z - r - s;
                r = h.at(m + 2, m + 1);
                s = p.abs() + q.abs() + r.abs();
                p /= s;
                q /= s;
                r /= s;
                if m == l {
                    break;
                }
                if h.at(m, m - 1).abs() * (q.abs() + r.abs())
                    < eps
                        * (p.abs()
                            * (h.at(m - 1, m - 1).abs() + z.abs() + h.at(m + 1, m + 1).abs()))
                {
                    break;
                }
                m -= 1;
            }
            // The bulge of earlier sweeps leaves stale entries two and three below the
            // diagonal; they are treated as zero, and cleared here, also below the active
            // window where the whole-column reflections below would otherwise read them.
            for i in m + 2..nn {
                *h.at_mut(i, i - 2) = 0.0;
                if i > m + 2 {
                    *h.at_mut(i, i - 3) = 0.0;
                }
            }
            // Double QR step on rows l..=n and columns m..=n.
            let mut k = m;
            while k < nu {
                let notlast = k != nu - 1;
                if k != m {
                    p = h.at(k, k - 1);
                    q = h.at(k + 1, k - 1);
                    r = if notlast { h.at(k + 2, k - 1) } else { 0.0 };
                    x = p.abs() + q.abs() + r.abs();
                    if x == 0.0 {
                        k += 1;
                        continue;
                    }
                    // The scaling only keeps p² + q² + r² from overflowing or underflowing;
                    // in between it is a division on the chain from one reflector to the
                    // next (about 0.3 us of the B747's 12 sweeps), so it is skipped there.
                    // (Above 1e-100 the largest square is far from underflow, and squares
                    // that underflow are below its rounding.)
                    if (1e-100..=1e100).contains(&x) {
                        x = 1.0;
                    } else {
                        p /= x;
                        q /= x;
                        r /= x;
                    }
                }
                s = (p * p + q * q + r * r).sqrt();
                if p < 0.0 {
                    s = -s;
                }
                if s != 0.0 {
                    if k != m {
                        *h.at_mut(k, k - 1) = -s * x;
                    } else if l != m {
                        *h.at_mut(k, k - 1) = -h.at(k, k - 1);
                    }
                    p += s;
                    x = p / s;
                    y = q / s;
                    z = r / s;
                    q /= p;
                    r /= p;
                    let j_end = if want_v { nn } else { nu + 1 };
                    reflect_rows(h, k, notlast, j_end, [x, y, z, q, r]);
                    let i_start = if want_v { 0 } else { l };
                    // Below row k + 3 (and below row nu) these columns are zero, which the
                    // reflector leaves zero: at the fixed sizes whole columns are cheaper.
                    let i_end = if want_v && matches!(nn, 8 | 10 | 12) {
                        nn
                    } else {
                        nu.min(k + 3) + 1
                    };
                    reflect_columns(h, k, notlast, i_start, i_end, [x, y, z, q, r]);
                    if want_v {
                        reflect_columns(v, k, notlast, 0, nn, [x, y, z, q, r]);
                    }
                }
                k += 1;
            }
        }
    }
    // Everything below the first subdiagonal is zero in exact arithmetic.
    for j in 0..nn {
        for i in j + 2..nn {
            *h.at_mut(i, j) = 0.0;
        }
    }
    Ok((d, e))
}

/// The double-shift step's reflector applied from the left to rows `k`, `k + 1` (and
/// `k + 2` unless `last`) of `m`, columns `k..j_end`: `p = m_k + q m_k1 + r m_k2`,
/// `m_k -= p x`, `m_k1 -= p y`, `m_k2 -= p z`. The rows are strided in column-major storage;
/// walking the columns as slices keeps the index checks out of the loop.
#[inline(always)]
fn reflect_rows(m: &mut Dense, k: usize, notlast: bool, j_end: usize, c: [f64; 5]) {
    let [x, y, z, q, r] = c;
    let rows = m.rows;
    let cols = &mut m.data[k * rows..j_end * rows];
    if notlast {
        for col in cols.chunks_exact_mut(rows) {
            let t: &mut [f64; 3] = (&mut col[k..k + 3]).try_into().expect("three rows");
            let mut p = t[0] + q * t[1];
            p += r * t[2];
            t[2] -= p * z;
            t[0] -= p * x;
            t[1] -= p * y;
        }
    } else {
        for col in cols.chunks_exact_mut(rows) {
            let t: &mut [f64; 2] = (&mut col[k..k + 2]).try_into().expect("two rows");
            let p = t[0] + q * t[1];
            t[0] -= p * x;
            t[1] -= p * y;
        }
    }
}

/// The double-shift step's reflector applied from the right to columns `k`, `k + 1` (and
/// `k + 2` unless `last`) of `m`, rows `i0..i1`, on contiguous column slices so that the
/// loop vectorises: `p = x m_k + y m_k1 + z m_k2`, `m_k -= p`, `m_k1 -= p q`, `m_k2 -= p r`.
#[inline(always)]
fn reflect_columns(m: &mut Dense, k: usize, notlast: bool, i0: usize, i1: usize, c: [f64; 5]) {
    if i0 == 0 && i1 == m.rows {
        match m.rows {
            8 => return reflect_whole_columns::<8>(m, k, notlast, c),
            10 => return reflect_whole_columns::<10>(m, k, notlast, c),
            12 => return reflect_whole_columns::<12>(m, k, notlast, c),
            _ => {}
        }
    }
    let [x, y, z, q, r] = c;
    let rows = m.rows;
    let (left, right) = m.data.split_at_mut((k + 1) * rows);
    let ck = &mut left[k * rows + i0..k * rows + i1];
    let (c1, rest) = right.split_at_mut(rows);
    let ck1 = &mut c1[i0..i1];
    if notlast {
        let ck2 = &mut rest[i0..i1];
        for ((a, b), d) in ck.iter_mut().zip(ck1.iter_mut()).zip(ck2.iter_mut()) {
            let p = x * *a + y * *b + z * *d;
            *d -= p * r;
            *a -= p;
            *b -= p * q;
        }
    } else {
        for (a, b) in ck.iter_mut().zip(ck1.iter_mut()) {
            let p = x * *a + y * *b;
            *a -= p;
            *b -= p * q;
        }
    }
}

/// [`reflect_columns`] on whole columns of an `N x N` matrix (fixed length, so each column
/// is a few vector registers).
#[inline(always)]
fn reflect_whole_columns<const N: usize>(m: &mut Dense, k: usize, notlast: bool, c: [f64; 5]) {
    let [x, y, z, q, r] = c;
    let (left, right) = m.data.split_at_mut((k + 1) * N);
    let ck: &mut [f64; N] = (&mut left[k * N..]).try_into().expect("column of N rows");
    let (c1, rest) = right.split_at_mut(N);
    let ck1: &mut [f64; N] = c1.try_into().expect("column of N rows");
    if notlast {
        let ck2: &mut [f64; N] = (&mut rest[..N]).try_into().expect("column of N rows");
        for i in 0..N {
            let p = x * ck[i] + y * ck1[i] + z * ck2[i];
            ck2[i] -= p * r;
            ck[i] -= p;
            ck1[i] -= p * q;
        }
    } else {
        for i in 0..N {
            let p = x * ck[i] + y * ck1[i];
            ck[i] -= p;
            ck1[i] -= p * q;
        }
    }
}

/// Sizes (1 or 2) of the diagonal blocks of a quasi-triangular `t`, in order.
pub(crate) fn diagonal_blocks(t: &Dense) -> Vec<(usize, usize)> {
    let n = t.rows;
    let mut blocks = Vec::with_capacity(n);
    let mut i = 0;
    while i < n {
        if i + 1 < n && t.at(i + 1, i) != 0.0 {
            blocks.push((i, 2));
            i += 2;
        } else {
            blocks.push((i, 1));
            i += 1;
        }
    }
    blocks
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dense::mul;

    fn check(a: &Dense) {
        let n = a.rows;
        let s = real_schur(a, true).unwrap();
        // Z orthogonal.
        let ztz = mul(&s.z, true, &s.z, false);
        for i in 0..n {
            for j in 0..n {
                let e = if i == j { 1.0 } else { 0.0 };
                assert!((ztz.at(i, j) - e).abs() < 1e-13, "Z'Z");
            }
        }
        // A = Z T Z'.
        let zt = mul(&s.z, false, &s.t, false);
        let back = mul(&zt, false, &s.z, true);
        let scale = a.norm_fro().max(1.0);
        for i in 0..n {
            for j in 0..n {
                assert!(
                    (back.at(i, j) - a.at(i, j)).abs() < 1e-13 * scale * n as f64,
                    "ZTZ' != A at ({i},{j})"
                );
            }
        }
        // Quasi-triangular, and 2x2 blocks carry complex pairs.
        for j in 0..n {
            for i in j + 2..n {
                assert_eq!(s.t.at(i, j), 0.0);
            }
        }
        for (start, size) in diagonal_blocks(&s.t) {
            if size == 2 {
                assert!(s.eig_im[start] != 0.0);
                assert!(s.t.at(start + 1, start) * s.t.at(start, start + 1) < 0.0);
            }
        }
        // Eigenvalues match faer's.
        let mut ours: Vec<(f64, f64)> = s
            .eig_re
            .iter()
            .copied()
            .zip(s.eig_im.iter().copied())
            .collect();
        let mut theirs: Vec<(f64, f64)> = a
            .to_faer()
            .eigenvalues()
            .unwrap()
            .iter()
            .map(|c| (c.re, c.im))
            .collect();
        let key =
            |v: &(f64, f64)| (v.0 * 1e6).round() as i64 * 1_000_000 + (v.1 * 1e3).round() as i64;
        ours.sort_by_key(key);
        theirs.sort_by_key(key);
        for (o, t) in ours.iter().zip(&theirs) {
            assert!((o.0 - t.0).abs() < 1e-8 * scale && (o.1 - t.1).abs() < 1e-8 * scale);
        }
    }

    fn sample(n: usize, seed: u64) -> Dense {
        crate::dense::sample(n, n, seed)
    }

    #[test]
    fn random_matrices_factor_exactly() {
        for n in [1, 2, 3, 4, 7, 10, 20, 50] {
            for seed in 0..3 {
                check(&sample(n, 100 * n as u64 + seed));
            }
        }
    }

    #[test]
    fn structured_matrices_factor_exactly() {
        // Rotation generator (pure imaginary pair), a Jordan block, and a zero matrix.
        let mut rot = Dense::zeros(2, 2);
        *rot.at_mut(0, 1) = 1.0;
        *rot.at_mut(1, 0) = -1.0;
        check(&rot);
        let mut jordan = Dense::zeros(4, 4);
        for i in 0..4 {
            *jordan.at_mut(i, i) = -1.0;
            if i + 1 < 4 {
                *jordan.at_mut(i, i + 1) = 1.0;
            }
        }
        check(&jordan);
        check(&Dense::zeros(3, 3));
        // Companion matrix with roots 1..6 (graded, poorly conditioned eigenvalues).
        let coeffs = [-720.0, 1764.0, -1624.0, 735.0, -175.0, 21.0];
        let mut c = Dense::zeros(6, 6);
        for i in 0..5 {
            *c.at_mut(i + 1, i) = 1.0;
        }
        for (i, &v) in coeffs.iter().enumerate() {
            *c.at_mut(i, 5) = -v;
        }
        check(&c);
    }

    #[test]
    fn extreme_scales_factor_exactly() {
        // Entries far outside [1e-100, 1e100], where the shifts' products underflow or
        // overflow (unscaled, 1e-200 gave a backward error of 40 %): the factorization stays
        // exact relative to the matrix.
        for scale in [1e-200, 1e-120, 1e120, 1e200] {
            for n in [3, 6, 10] {
                let mut a = sample(n, 900 + n as u64);
                for v in &mut a.data {
                    *v *= scale;
                }
                let s = real_schur(&a, true).unwrap();
                let zt = mul(&s.z, false, &s.t, false);
                let back = mul(&zt, false, &s.z, true);
                // (A Frobenius norm would underflow or overflow here.)
                let norm = abs_max_ignoring_nan(&a.data);
                let err = back
                    .data
                    .iter()
                    .zip(&a.data)
                    .fold(0.0f64, |m, (b, x)| m.max((b - x).abs()));
                assert!(
                    err < 1e-13 * norm * n as f64,
                    "scale {scale:e}, n {n}: {err:e}"
                );
                assert!(s.eig_re.iter().chain(&s.eig_im).all(|v| v.is_finite()));
            }
        }
    }
}
