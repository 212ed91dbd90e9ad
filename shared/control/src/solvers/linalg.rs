//! Small dense kernels on column-major slices (`a[i + j * ld]`), allocation-free.
//!
//! Written for the tiny matrices of the TSID QP (n = 18); loops run over contiguous
//! columns so the compiler can vectorise them.

/// Column-pivoted Householder QR in place: `W P = Q R` for `W` (`rows x cols`, `cols <= rows`).
///
/// On return the upper triangle of `w` holds `R`, the part below the diagonal the
/// Householder vectors (unit leading entry implied), `tau[k]` their factors
/// (`H_k = I - tau_k v_k v_k^T`, `Q = H_0 H_1 ... H_{cols-1}`) and `perm[k]` the original
/// index of column `k`. `colnorm` is scratch of length `cols`. Columns are chosen by the
/// largest remaining norm, so `|R_kk|` is non-increasing and rank deficiency shows as a
/// small trailing diagonal.
pub(crate) fn qr_colpiv(
    w: &mut [f64],
    rows: usize,
    cols: usize,
    tau: &mut [f64],
    perm: &mut [usize],
    colnorm: &mut [f64],
) {
    debug_assert!(cols <= rows && w.len() >= rows * cols);
    for (k, p) in perm.iter_mut().enumerate().take(cols) {
        *p = k;
    }
    for k in 0..cols {
        // Remaining squared column norms (recomputed, not downdated: cheap and exact).
        let mut best = k;
        let mut best_norm = -1.0;
        for j in k..cols {
            let col = &w[j * rows + k..(j + 1) * rows];
            let s = dot(col, col);
            colnorm[j] = s;
            if s > best_norm {
                best_norm = s;
                best = j;
            }
        }
        if best != k {
            for i in 0..rows {
                w.swap(k * rows + i, best * rows + i);
            }
            perm.swap(k, best);
        }
        // Householder reflector for x = w[k.., k].
        let (head, tail) = w.split_at_mut((k + 1) * rows);
        let col = &mut head[k * rows..];
        let alpha = col[k];
        let sigma = dot(&col[k + 1..], &col[k + 1..]);
        if sigma == 0.0 {
            // Already upper triangular in this column (possibly a zero column): H = I.
            tau[k] = 0.0;
        } else {
            let norm = (alpha * alpha + sigma).sqrt();
            let beta = if alpha >= 0.0 { -norm } else { norm };
            tau[k] = (beta - alpha) / beta;
            let scale = 1.0 / (alpha - beta);
            for v in col[k + 1..].iter_mut() {
                *v *= scale;
            }
            col[k] = beta;
        }
        let t = tau[k];
        if t != 0.0 {
            let v = &col[k + 1..rows];
            for j in (k + 1)..cols {
                let cj = &mut tail[(j - k - 1) * rows..(j - k) * rows];
                let s = t * (cj[k] + dot(v, &cj[k + 1..]));
                cj[k] -= s;
                for (c, a) in cj[k + 1..].iter_mut().zip(v) {
                    *c -= s * a;
                }
            }
        }
    }
}

/// Applies one reflector `H_k` (stored in column `k` of `w`) to the vector `y` (len `rows`).
#[inline]
fn apply_reflector(w: &[f64], rows: usize, k: usize, t: f64, y: &mut [f64]) {
    if t == 0.0 {
        return;
    }
    let v = &w[k * rows + k + 1..(k + 1) * rows];
    let s = t * (y[k] + dot(v, &y[k + 1..rows]));
    y[k] -= s;
    for (c, a) in y[k + 1..rows].iter_mut().zip(v) {
        *c -= s * a;
    }
}

/// `y <- Q^T y` with `Q` from [`qr_colpiv`].
pub(crate) fn apply_qt(w: &[f64], rows: usize, cols: usize, tau: &[f64], y: &mut [f64]) {
    for (k, &t) in tau.iter().enumerate().take(cols) {
        apply_reflector(w, rows, k, t, y);
    }
}

/// `y <- Q y` with `Q` from [`qr_colpiv`].
pub(crate) fn apply_q(w: &[f64], rows: usize, cols: usize, tau: &[f64], y: &mut [f64]) {
    for (k, &t) in tau.iter().enumerate().take(cols).rev() {
        apply_reflector(w, rows, k, t, y);
    }
}

/// In-place Cholesky `A = L L^T` of the symmetric `n x n` matrix `a` (lower triangle read
/// and overwritten with `L`; the strict upper triangle is zeroed): the project's Cholesky for
/// flat row-major workspaces (a `DMatrix` has `aerobot_model::linalg`'s, fixed-size arrays
/// `aerobot_sim`'s).
///
/// Fails with the pivot index when a pivot is not above `rel_tol * max_i A_ii` (so the
/// matrix is not numerically positive definite).
pub(crate) fn cholesky_lower(a: &mut [f64], n: usize, rel_tol: f64) -> Result<(), usize> {
    let mut max_diag = 0.0_f64;
    for i in 0..n {
        max_diag = max_diag.max(a[i * n + i]);
    }
    let threshold = rel_tol * max_diag;
    for j in 0..n {
        // a[j.., j] -= L[j.., 0..j] * L[j, 0..j]^T
        for k in 0..j {
            let ljk = a[k * n + j];
            if ljk != 0.0 {
                let (left, right) = a.split_at_mut(j * n);
                let colk = &left[k * n + j..(k + 1) * n];
                for (c, l) in right[j..n].iter_mut().zip(colk) {
                    *c -= ljk * l;
                }
            }
        }
        let d = a[j * n + j];
        if d.is_nan() || d <= threshold || d <= 0.0 {
            return Err(j);
        }
        let ljj = d.sqrt();
        let inv = 1.0 / ljj;
        a[j * n + j] = ljj;
        for v in a[j * n + j + 1..(j + 1) * n].iter_mut() {
            *v *= inv;
        }
        for i in 0..j {
            a[j * n + i] = 0.0;
        }
    }
    Ok(())
}

/// Given the lower Cholesky factor `l` (`n x n`), writes `J = L^{-T}` (upper triangular)
/// into `j_out`, so that `J J^T = A^{-1}`.
pub(crate) fn inverse_transpose_lower(l: &[f64], n: usize, j_out: &mut [f64]) {
    j_out[..n * n].fill(0.0);
    // Column c of L^{-1} (lower triangular) solves L x = e_c; row c of J = that column.
    // Compute X = L^{-1} column by column and store its transpose.
    for c in 0..n {
        // forward substitution for x with x[0..c] = 0
        // store x_i at J[c, i] = j_out[i * n + c]
        for i in c..n {
            let mut s = if i == c { 1.0 } else { 0.0 };
            for k in c..i {
                s -= l[k * n + i] * j_out[k * n + c];
            }
            j_out[i * n + c] = s / l[i * n + i];
        }
    }
}

/// Givens rotation `(c, s, h)` with `[c s; -s c] [a; b] = [h; 0]`, `h >= 0`.
#[inline]
pub(crate) fn givens(a: f64, b: f64) -> (f64, f64, f64) {
    let h = (a * a + b * b).sqrt();
    if h == 0.0 {
        (1.0, 0.0, 0.0)
    } else {
        (a / h, b / h, h)
    }
}

/// Rotates columns `p` and `q` (`p != q`) of the column-major `rows`-row matrix `m`:
/// `col_p <- c col_p + s col_q`, `col_q <- -s col_p + c col_q`.
#[inline]
pub(crate) fn rotate_columns(m: &mut [f64], rows: usize, p: usize, q: usize, c: f64, s: f64) {
    debug_assert!(p < q);
    let (left, right) = m.split_at_mut(q * rows);
    let cp = &mut left[p * rows..(p + 1) * rows];
    let cq = &mut right[..rows];
    for (x, y) in cp.iter_mut().zip(cq.iter_mut()) {
        let (a, b) = (*x, *y);
        *x = c * a + s * b;
        *y = -s * a + c * b;
    }
}

/// Dot product of two equal-length slices.
///
/// Four independent partial sums: a single running sum would be one long chain of
/// dependent additions (4 cycles each), which dominated the solve time for these short
/// vectors. The summation order differs from a naive loop only in rounding.
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let len = a.len().min(b.len());
    let (a, b) = (&a[..len], &b[..len]);
    let mut acc = [0.0_f64; 4];
    let mut ca = a.chunks_exact(4);
    let mut cb = b.chunks_exact(4);
    for (x, y) in (&mut ca).zip(&mut cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    let mut tail = 0.0;
    for (x, y) in ca.remainder().iter().zip(cb.remainder()) {
        tail += x * y;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// `y += alpha * x` on equal-length slices.
#[inline]
pub(crate) fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (v, u) in y.iter_mut().zip(x) {
        *v += alpha * u;
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    fn sample(rows: usize, cols: usize, seed: u64) -> DMatrix<f64> {
        // Small deterministic pseudo-random generator (xorshift) for kernel tests.
        let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        DMatrix::from_fn(rows, cols, |_, _| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        })
    }

    #[test]
    fn qr_colpiv_reconstructs_and_orders_diagonal() {
        let (rows, cols) = (7, 4);
        let a = sample(rows, cols, 3);
        let mut w = a.clone();
        let (mut tau, mut perm, mut cn) = (vec![0.0; cols], vec![0; cols], vec![0.0; cols]);
        qr_colpiv(w.as_mut_slice(), rows, cols, &mut tau, &mut perm, &mut cn);
        // Reconstruct A P column by column: (A P)[:, k] = Q R[:, k].
        for k in 0..cols {
            let mut y = vec![0.0; rows];
            for i in 0..=k {
                y[i] = w[(i, k)];
            }
            apply_q(w.as_slice(), rows, cols, &tau, &mut y);
            for i in 0..rows {
                assert!((y[i] - a[(i, perm[k])]).abs() < 1e-12, "entry ({i},{k})");
            }
        }
        for k in 1..cols {
            assert!(w[(k, k)].abs() <= w[(k - 1, k - 1)].abs() * (1.0 + 1e-12));
        }
        // Q^T Q = I on a vector.
        let mut y: Vec<f64> = (0..rows).map(|i| i as f64 - 2.5).collect();
        let y0 = y.clone();
        apply_qt(w.as_slice(), rows, cols, &tau, &mut y);
        apply_q(w.as_slice(), rows, cols, &tau, &mut y);
        for i in 0..rows {
            assert!((y[i] - y0[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn qr_colpiv_reveals_rank_deficiency() {
        let (rows, cols) = (6, 3);
        let mut a = sample(rows, cols, 11);
        for i in 0..rows {
            a[(i, 2)] = 2.0 * a[(i, 0)] - a[(i, 1)];
        }
        let (mut tau, mut perm, mut cn) = (vec![0.0; cols], vec![0; cols], vec![0.0; cols]);
        qr_colpiv(a.as_mut_slice(), rows, cols, &mut tau, &mut perm, &mut cn);
        assert!(a[(2, 2)].abs() < 1e-12 * a[(0, 0)].abs());
        assert!(a[(1, 1)].abs() > 1e-3);
    }

    #[test]
    fn cholesky_and_inverse() {
        let n = 5;
        let b = sample(n, n, 5);
        let a = &b * b.transpose() + DMatrix::identity(n, n) * 0.1;
        let mut l = a.clone();
        cholesky_lower(l.as_mut_slice(), n, 1e-14).unwrap();
        let llt = &l * l.transpose();
        assert!((llt - &a).abs().max() < 1e-12);
        let mut j = DMatrix::zeros(n, n);
        inverse_transpose_lower(l.as_slice(), n, j.as_mut_slice());
        let ainv = &j * j.transpose();
        assert!((ainv * &a - DMatrix::<f64>::identity(n, n)).abs().max() < 1e-10);
        for c in 0..n {
            for r in (c + 1)..n {
                assert_eq!(j[(r, c)], 0.0, "J must be upper triangular");
            }
        }
    }

    #[test]
    fn cholesky_rejects_indefinite() {
        let mut a = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert_eq!(cholesky_lower(a.as_mut_slice(), 2, 1e-14), Err(1));
        let mut z = DMatrix::<f64>::zeros(2, 2);
        assert_eq!(cholesky_lower(z.as_mut_slice(), 2, 1e-14), Err(0));
    }

    #[test]
    fn givens_zeroes_second_component() {
        let (c, s, h) = givens(3.0, -4.0);
        assert!((h - 5.0).abs() < 1e-15);
        assert!((-s * 3.0 + c * -4.0).abs() < 1e-15);
        assert!((c * 3.0 + s * -4.0 - h).abs() < 1e-15);
    }
}
