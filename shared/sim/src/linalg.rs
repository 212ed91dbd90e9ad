//! Dense Cholesky on fixed-size arrays: plain loops, no allocation, no generic machinery (fast
//! even in unoptimised test builds). The project's Cholesky for `[[f64; N]; N]`; a `DMatrix`
//! has `aerobot_model::linalg`'s, the QP solvers' flat workspaces `aerobot_control`'s.

// Index loops read like the textbook triangular recurrences they implement.
#![allow(clippy::needless_range_loop)]

/// Overwrites the lower triangle of the symmetric matrix `a` with its Cholesky factor `L`
/// (`a = L Lᵀ`); returns `false` if `a` is not positive definite.
pub(crate) fn cholesky<const N: usize>(a: &mut [[f64; N]; N]) -> bool {
    for j in 0..N {
        let mut d = a[j][j];
        for k in 0..j {
            d -= a[j][k] * a[j][k];
        }
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let d = d.sqrt();
        a[j][j] = d;
        for i in (j + 1)..N {
            let mut s = a[i][j];
            for k in 0..j {
                s -= a[i][k] * a[j][k];
            }
            a[i][j] = s / d;
        }
    }
    true
}

/// Solves `L y = b` in place.
pub(crate) fn forward_substitute<const N: usize>(l: &[[f64; N]; N], b: &mut [f64; N]) {
    for i in 0..N {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i][k] * b[k];
        }
        b[i] = s / l[i][i];
    }
}

/// Solves `Lᵀ x = y` in place.
pub(crate) fn backward_substitute<const N: usize>(l: &[[f64; N]; N], y: &mut [f64; N]) {
    for i in (0..N).rev() {
        let mut s = y[i];
        for k in (i + 1)..N {
            s -= l[k][i] * y[k];
        }
        y[i] = s / l[i][i];
    }
}

/// `x · y`.
pub(crate) fn dot<const N: usize>(x: &[f64; N], y: &[f64; N]) -> f64 {
    let mut s = 0.0;
    for i in 0..N {
        s += x[i] * y[i];
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factor_and_solve_match_the_matrix() {
        let a = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
        let mut l = a;
        assert!(cholesky(&mut l));
        let b = [1.0, -2.0, 0.5];
        let mut x = b;
        forward_substitute(&l, &mut x);
        backward_substitute(&l, &mut x);
        for i in 0..3 {
            assert!((dot(&a[i], &x) - b[i]).abs() < 1e-14);
        }
        let mut bad = [[1.0, 2.0], [2.0, 1.0]];
        assert!(!cholesky(&mut bad));
    }
}
