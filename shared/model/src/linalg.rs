//! Small dense linear algebra on `DMatrix` that works in place (no allocation): the project's
//! Cholesky factorisation of a dense `DMatrix` (the SQP's active-set QP factorises its Hessian
//! with it). The other matrix types have one each: fixed-size arrays in `aerobot_sim`'s
//! `linalg` (the contact solve, plain loops that stay fast in unoptimised test builds), and
//! the flat row-major workspaces of `aerobot_control`'s QP solvers (a relative pivot
//! tolerance, the factor stored for the Goldfarb–Idnani updates).

use nalgebra::{DMatrix, DVector};

/// The matrix handed to [`cholesky_in_place`] is not symmetric positive definite (or holds a
/// non-finite number).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("matrix is not positive definite (pivot {pivot} <= 0)")]
pub struct NotPositiveDefinite {
    /// Index of the failing pivot.
    pub pivot: usize,
}

/// Overwrites the lower triangle of the symmetric matrix `a` with its Cholesky factor `L`
/// (`a = L Lᵀ`); the strict upper triangle is left untouched.
pub fn cholesky_in_place(a: &mut DMatrix<f64>) -> Result<(), NotPositiveDefinite> {
    let n = a.nrows();
    debug_assert_eq!(n, a.ncols());
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        // Written so that a NaN or infinite pivot fails too.
        if !(d > 0.0 && d.is_finite()) {
            return Err(NotPositiveDefinite { pivot: j });
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in (j + 1)..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
        }
    }
    Ok(())
}

/// Solves `L Lᵀ x = b` in place (`b` becomes `x`), with `L` the lower triangle written by
/// [`cholesky_in_place`].
pub fn cholesky_solve_in_place(l: &DMatrix<f64>, b: &mut DVector<f64>) {
    let n = l.nrows();
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[(i, k)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in (i + 1)..n {
            s -= l[(k, i)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::unwrap_used)]
    fn solves_spd_system() {
        let a = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
        let b = DVector::from_vec(vec![1.0, -2.0, 0.5]);
        let mut l = a.clone();
        cholesky_in_place(&mut l).unwrap();
        let mut x = b.clone();
        cholesky_solve_in_place(&l, &mut x);
        assert!((&a * &x - &b).norm() < 1e-14);
    }

    #[test]
    fn rejects_indefinite() {
        let mut a = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert_eq!(
            cholesky_in_place(&mut a),
            Err(NotPositiveDefinite { pivot: 1 })
        );
    }
}
