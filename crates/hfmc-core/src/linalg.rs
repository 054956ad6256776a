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
        if d.is_nan() || d <= 0.0 || !d.is_finite() {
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
    cholesky_solve_slice(l, b.as_mut_slice());
}

/// Solves `L Lᵀ X = B` in place for every column of `b` (`b` becomes `X`).
pub fn cholesky_solve_columns(l: &DMatrix<f64>, b: &mut DMatrix<f64>) {
    let n = l.nrows();
    for col in b.as_mut_slice().chunks_exact_mut(n) {
        cholesky_solve_slice(l, col);
    }
}

/// [`cholesky_solve_in_place`] on a slice of length n.
pub fn cholesky_solve_slice(l: &DMatrix<f64>, b: &mut [f64]) {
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

/// LU factorisation with partial pivoting in place: `P a = L U`, `L` unit lower (below the
/// diagonal), `U` upper; `perm[i]` is the original row now at row `i`. Fails on a pivot
/// below `1e-13` times the largest entry (numerically singular).
pub fn lu_in_place(a: &mut DMatrix<f64>, perm: &mut [usize], what: &'static str) -> Result<()> {
    let n = a.nrows();
    let scale = a.amax().max(f64::MIN_POSITIVE);
    for (i, p) in perm.iter_mut().enumerate() {
        *p = i;
    }
    for k in 0..n {
        let mut piv = k;
        let mut best = a[(k, k)].abs();
        for i in (k + 1)..n {
            if a[(i, k)].abs() > best {
                best = a[(i, k)].abs();
                piv = i;
            }
        }
        if best.is_nan() || best <= 1e-13 * scale {
            return Err(Error::Singular {
                what,
                pivot: k,
                value: best,
            });
        }
        if piv != k {
            a.swap_rows(k, piv);
            perm.swap(k, piv);
        }
        let d = a[(k, k)];
        for i in (k + 1)..n {
            let l = a[(i, k)] / d;
            a[(i, k)] = l;
            if l != 0.0 {
                for j in (k + 1)..n {
                    a[(i, j)] -= l * a[(k, j)];
                }
            }
        }
    }
    Ok(())
}

/// Solves `A x = b` with the factors of [`lu_in_place`]; `b` (length n) becomes `x`,
/// `work` is scratch of length n.
pub fn lu_solve_slice(lu: &DMatrix<f64>, perm: &[usize], b: &mut [f64], work: &mut [f64]) {
    let n = lu.nrows();
    for i in 0..n {
        work[i] = b[perm[i]];
    }
    for i in 0..n {
        let mut s = work[i];
        for k in 0..i {
            s -= lu[(i, k)] * work[k];
        }
        work[i] = s;
    }
    for i in (0..n).rev() {
        let mut s = work[i];
        for k in (i + 1)..n {
            s -= lu[(i, k)] * work[k];
        }
        work[i] = s / lu[(i, i)];
    }
    b.copy_from_slice(&work[..n]);
}

#[cfg(test)]
mod tests {
    #[test]
    fn lu_solves_general_system() {
        let a = DMatrix::from_fn(5, 5, |i, j| ((i * 7 + j * 3) % 5) as f64 - 2.0 + if i == j { 0.5 } else { 0.0 });
        let mut lu = a.clone();
        let mut perm = [0usize; 5];
        lu_in_place(&mut lu, &mut perm, "test").unwrap();
        let rhs = DVector::from_fn(5, |i, _| i as f64 - 1.5);
        let mut x = rhs.clone();
        let mut work = [0.0; 5];
        lu_solve_slice(&lu, &perm, x.as_mut_slice(), &mut work);
        assert!((&a * x - rhs).norm() < 1e-11);
        let mut s = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]);
        assert!(lu_in_place(&mut s, &mut perm[..2], "test").is_err());
    }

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
