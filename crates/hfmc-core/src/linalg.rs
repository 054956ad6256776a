//! Small allocation-free dense linear algebra on preallocated buffers.

use nalgebra::{DMatrix, DVector};

use crate::error::{Error, Result};

/// Overwrites the lower triangle of the symmetric matrix `a` with its Cholesky factor `L`
/// (`a = L Lᵀ`); the strict upper triangle is zeroed. Fails on a non-positive pivot.
pub fn cholesky_in_place(a: &mut DMatrix<f64>, what: &'static str) -> Result<()> {
    let n = a.nrows();
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if !(d > 0.0) || !d.is_finite() {
            return Err(Error::NotPositiveDefinite {
                what,
                pivot: j,
                value: d,
            });
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in (j + 1)..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
            a[(j, i)] = 0.0;
        }
    }
    Ok(())
}

/// Solves `L Lᵀ x = b` in place (`b` becomes `x`) with the factor of [`cholesky_in_place`].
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
    fn cholesky_solves_spd_system() {
        let b = DMatrix::from_fn(5, 5, |i, j| ((i * 7 + j * 3) % 5) as f64 - 2.0);
        let a = &b * b.transpose() + DMatrix::identity(5, 5);
        let mut l = a.clone();
        cholesky_in_place(&mut l, "test").unwrap();
        assert!((&l * l.transpose() - &a).norm() < 1e-12);
        let rhs = DVector::from_fn(5, |i, _| i as f64 + 1.0);
        let mut x = rhs.clone();
        cholesky_solve_in_place(&l, &mut x);
        assert!((&a * x - rhs).norm() < 1e-12);
    }

    #[test]
    fn cholesky_rejects_indefinite() {
        let mut a = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        let e = cholesky_in_place(&mut a, "test").unwrap_err();
        assert!(matches!(e, Error::NotPositiveDefinite { pivot: 1, .. }));
    }
}
