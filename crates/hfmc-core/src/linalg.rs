//! Small allocation-free dense linear algebra on preallocated buffers.

use nalgebra::{DMatrix, DVector};

use crate::error::{Error, Result};

/// Overwrites the lower triangle of the symmetric matrix `a` with its Cholesky factor `L`
/// (`a = L Lᵀ`); the strict upper triangle is zeroed. Fails on a non-positive pivot.
pub fn cholesky_in_place(a: &mut DMatrix<f64>, what: &'static str) -> Result<()> {
    let n = a.nrows();
    let data = a.as_mut_slice();
    // column-major: a[(i, j)] = data[i + j n]; left-looking, column by column
    for j in 0..n {
        let (done, rest) = data.split_at_mut(j * n);
        let col = &mut rest[..n];
        for k in 0..j {
            let ck = &done[k * n..(k + 1) * n];
            let l_jk = ck[j];
            if l_jk != 0.0 {
                for (x, l) in col[j..].iter_mut().zip(&ck[j..]) {
                    *x -= l_jk * l;
                }
            }
        }
        let d = col[j];
        if d.is_nan() || d <= 0.0 || !d.is_finite() {
            return Err(Error::NotPositiveDefinite {
                what,
                pivot: j,
                value: d,
            });
        }
        let d = d.sqrt();
        col[j] = d;
        let inv = 1.0 / d;
        for x in &mut col[j + 1..] {
            *x *= inv;
        }
        for x in &mut col[..j] {
            *x = 0.0;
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
    let data = l.as_slice();
    let b = &mut b[..n];
    // L y = b, column-oriented
    for k in 0..n {
        let col = &data[k * n..(k + 1) * n];
        let y = b[k] / col[k];
        b[k] = y;
        for (x, l) in b[k + 1..].iter_mut().zip(&col[k + 1..]) {
            *x -= l * y;
        }
    }
    // Lᵀ x = y: row i of Lᵀ is column i of L
    for i in (0..n).rev() {
        let col = &data[i * n..(i + 1) * n];
        let s: f64 = col[i + 1..]
            .iter()
            .zip(&b[i + 1..])
            .map(|(l, x)| l * x)
            .sum();
        b[i] = (b[i] - s) / col[i];
    }
}

/// `out = a aᵀ` (the Gram matrix of the rows of `a`), without allocating.
pub fn gram_rows(a: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    let (m, n) = a.shape();
    for i in 0..m {
        for j in 0..=i {
            let mut s = 0.0;
            for k in 0..n {
                s += a[(i, k)] * a[(j, k)];
            }
            out[(i, j)] = s;
            out[(j, i)] = s;
        }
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
    let data = a.as_mut_slice();
    for k in 0..n {
        let colk = &data[k * n..(k + 1) * n];
        let (mut piv, mut best) = (k, colk[k].abs());
        for (i, v) in colk.iter().enumerate().skip(k + 1) {
            if v.abs() > best {
                best = v.abs();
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
            for j in 0..n {
                data.swap(k + j * n, piv + j * n);
            }
            perm.swap(k, piv);
        }
        let d = data[k + k * n];
        let inv = 1.0 / d;
        for i in (k + 1)..n {
            data[i + k * n] *= inv;
        }
        // rank-1 update of the trailing block, column by column
        let (left, right) = data.split_at_mut((k + 1) * n);
        let lcol = &left[k * n..(k + 1) * n];
        for col in right.chunks_exact_mut(n) {
            let u = col[k];
            if u != 0.0 {
                for (x, l) in col[k + 1..].iter_mut().zip(&lcol[k + 1..]) {
                    *x -= l * u;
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
    let data = lu.as_slice();
    let w = &mut work[..n];
    for (wi, &p) in w.iter_mut().zip(perm) {
        *wi = b[p];
    }
    // L y = P b (unit diagonal), column-oriented
    for k in 0..n {
        let y = w[k];
        if y != 0.0 {
            let col = &data[k * n..(k + 1) * n];
            for (x, l) in w[k + 1..].iter_mut().zip(&col[k + 1..]) {
                *x -= l * y;
            }
        }
    }
    // U x = y, column-oriented from the back
    for k in (0..n).rev() {
        let col = &data[k * n..(k + 1) * n];
        let x = w[k] / col[k];
        w[k] = x;
        for (v, u) in w[..k].iter_mut().zip(&col[..k]) {
            *v -= u * x;
        }
    }
    b[..n].copy_from_slice(w);
}

#[cfg(test)]
mod tests {
    #[test]
    fn lu_solves_general_system() {
        let a = DMatrix::from_fn(5, 5, |i, j| {
            ((i * 7 + j * 3) % 5) as f64 - 2.0 + if i == j { 0.5 } else { 0.0 }
        });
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
