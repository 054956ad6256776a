//! Small allocation-free dense linear algebra on preallocated buffers.

use nalgebra::{DMatrix, DVector};

use crate::error::{Error, Result};

/// [`cholesky_in_place`] for `n = $n`: one [`cholesky_column`] per column, the size and the
/// column's index literals (inlined: loops of constant length, unrolled, no bounds checks).
macro_rules! chol_unrolled {
    ($data:expr, $what:expr, $n:literal; $($j:literal)*) => {{
        let data = &mut $data[..$n * $n];
        $(cholesky_column($n, $j, data, $what)?;)*
        Ok(())
    }};
}

/// Column `j` of the left-looking Cholesky factorisation of the `n × n` column-major `data`
/// (the columns before `j` done): the updates by the done columns, the pivot's square root,
/// the column scaled below it and zeroed above.
#[inline(always)]
fn cholesky_column(n: usize, j: usize, data: &mut [f64], what: &'static str) -> Result<()> {
    // column-major: a[(i, j)] = data[i + j n]
    let (done, rest) = data[..n * n].split_at_mut(j * n);
    let col = &mut rest[..n];
    for ck in done.chunks_exact(n) {
        let l_jk = ck[j];
        for i in j..n {
            col[i] -= l_jk * ck[i];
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
    Ok(())
}

/// Overwrites the lower triangle of the symmetric matrix `a` with its Cholesky factor `L`
/// (`a = L Lᵀ`); the strict upper triangle is zeroed. Fails on a non-positive pivot.
pub fn cholesky_in_place(a: &mut DMatrix<f64>, what: &'static str) -> Result<()> {
    let n = a.nrows();
    let data = a.as_mut_slice();
    // the same arithmetic for every n; the arms give the optimiser the robots' sizes and
    // each column's index as constants (unrolled loops, no bounds checks)
    match n {
        1 => chol_unrolled!(data, what, 1; 0),
        2 => chol_unrolled!(data, what, 2; 0 1),
        3 => chol_unrolled!(data, what, 3; 0 1 2),
        4 => chol_unrolled!(data, what, 4; 0 1 2 3),
        5 => chol_unrolled!(data, what, 5; 0 1 2 3 4),
        6 => chol_unrolled!(data, what, 6; 0 1 2 3 4 5),
        7 => chol_unrolled!(data, what, 7; 0 1 2 3 4 5 6),
        8 => chol_unrolled!(data, what, 8; 0 1 2 3 4 5 6 7),
        9 => chol_unrolled!(data, what, 9; 0 1 2 3 4 5 6 7 8),
        _ => cholesky_kernel(n, data, what),
    }
}

/// [`cholesky_in_place`] for any `n`, column by column.
fn cholesky_kernel(n: usize, data: &mut [f64], what: &'static str) -> Result<()> {
    for j in 0..n {
        cholesky_column(n, j, data, what)?;
    }
    Ok(())
}

/// `1 / l_kk` of the `N × N` column-major `l`: the substitutions multiply by them, so the
/// `N` divisions run side by side, off the substitutions' chain of dependent operations.
#[inline(always)]
fn reciprocal_diagonal<const N: usize>(l: &[f64]) -> [f64; N] {
    let mut inv = [0.0f64; N];
    for (k, x) in inv.iter_mut().enumerate() {
        *x = 1.0 / l[k * N + k];
    }
    inv
}

/// `L Lᵀ x = b` in place with the reciprocals `inv` of `L`'s diagonal.
#[inline(always)]
fn cholesky_solve_fixed_inv<const N: usize>(l: &[f64], inv: &[f64; N], b: &mut [f64]) {
    let b = &mut b[..N];
    for k in 0..N {
        let y = b[k] * inv[k];
        b[k] = y;
        for i in k + 1..N {
            b[i] -= l[k * N + i] * y;
        }
    }
    for i in (0..N).rev() {
        let mut s = 0.0;
        for j in i + 1..N {
            s += l[i * N + j] * b[j];
        }
        b[i] = (b[i] - s) * inv[i];
    }
}

/// [`cholesky_solve_columns`] for `n = N`: the reciprocals formed once for every column.
#[inline(always)]
fn cholesky_solve_columns_fixed<const N: usize>(data: &[f64], b: &mut [f64]) {
    let l = &data[..N * N];
    let inv = reciprocal_diagonal::<N>(l);
    for col in b.chunks_exact_mut(N) {
        cholesky_solve_fixed_inv::<N>(l, &inv, col);
    }
}

/// `P a x = b` in place (`b`: `N` entries) with the factors of [`lu_in_place`] and the
/// reciprocals `inv` of `U`'s diagonal.
#[inline(always)]
fn lu_solve_fixed_inv<const N: usize>(lu: &[f64], perm: &[usize], inv: &[f64; N], b: &mut [f64]) {
    let (perm, b) = (&perm[..N], &mut b[..N]);
    let mut w = [0.0f64; N];
    for (wi, &p) in w.iter_mut().zip(perm) {
        *wi = b[p];
    }
    for k in 0..N {
        let y = w[k];
        if y != 0.0 {
            for i in k + 1..N {
                w[i] -= lu[k * N + i] * y;
            }
        }
    }
    for k in (0..N).rev() {
        let x = w[k] * inv[k];
        w[k] = x;
        for i in 0..k {
            w[i] -= lu[k * N + i] * x;
        }
    }
    b.copy_from_slice(&w);
}

/// Solves `L Lᵀ x = b` in place (`b` becomes `x`) with the factor of [`cholesky_in_place`].
pub fn cholesky_solve_in_place(l: &DMatrix<f64>, b: &mut DVector<f64>) {
    cholesky_solve_slice(l, b.as_mut_slice());
}

/// Solves `L Lᵀ X = B` in place for every column of `b` (`b` becomes `X`).
pub fn cholesky_solve_columns(l: &DMatrix<f64>, b: &mut DMatrix<f64>) {
    cholesky_solve_columns_slice(l, b.as_mut_slice());
}

/// [`cholesky_solve_columns`] on the column-major entries of `b` (n rows, any number of
/// columns: `b.len()` a multiple of n): one size dispatch for all of them.
pub fn cholesky_solve_columns_slice(l: &DMatrix<f64>, b: &mut [f64]) {
    let n = l.nrows();
    let data = l.as_slice();
    match n {
        1 => cholesky_solve_columns_fixed::<1>(data, b),
        2 => cholesky_solve_columns_fixed::<2>(data, b),
        3 => cholesky_solve_columns_fixed::<3>(data, b),
        4 => cholesky_solve_columns_fixed::<4>(data, b),
        5 => cholesky_solve_columns_fixed::<5>(data, b),
        6 => cholesky_solve_columns_fixed::<6>(data, b),
        7 => cholesky_solve_columns_fixed::<7>(data, b),
        8 => cholesky_solve_columns_fixed::<8>(data, b),
        9 => cholesky_solve_columns_fixed::<9>(data, b),
        _ => {
            for col in b.chunks_exact_mut(n) {
                cholesky_solve_kernel(n, data, col);
            }
        }
    }
}

/// [`cholesky_solve_in_place`] on a slice of length n (a solve of one column).
pub fn cholesky_solve_slice(l: &DMatrix<f64>, b: &mut [f64]) {
    let n = l.nrows();
    cholesky_solve_columns_slice(l, &mut b[..n]);
}

#[inline(always)]
fn cholesky_solve_kernel(n: usize, data: &[f64], b: &mut [f64]) {
    let data = &data[..n * n];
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

/// [`lu_in_place_scaled`] for `n = $n`: one [`lu_step`] per pivot, the size and the pivot's
/// index literals (inlined: loops of constant length, unrolled, no bounds checks).
macro_rules! lu_unrolled {
    ($data:expr, $perm:expr, $tiny:expr, $what:expr, $n:literal; $($k:literal)*) => {{
        let data = &mut $data[..$n * $n];
        let perm = &mut $perm[..$n];
        for (i, p) in perm.iter_mut().enumerate() {
            *p = i;
        }
        $(lu_step($n, $k, data, perm, $tiny, $what)?;)*
        Ok(())
    }};
}

/// LU factorisation with partial pivoting in place: `P a = L U`, `L` unit lower (below the
/// diagonal), `U` upper; `perm[i]` is the original row now at row `i`. Fails on a pivot
/// below `1e-13` times the largest entry (numerically singular).
pub fn lu_in_place(a: &mut DMatrix<f64>, perm: &mut [usize], what: &'static str) -> Result<()> {
    let scale = max_abs(a.as_slice());
    lu_in_place_scaled(a, perm, scale, what)
}

/// The largest `|x|` of `x` (at least the smallest positive normal number).
pub fn max_abs(x: &[f64]) -> f64 {
    x.iter()
        .fold(0.0f64, |m, v| m.max(v.abs()))
        .max(f64::MIN_POSITIVE)
}

/// [`lu_in_place`] failing on a pivot below `1e-13 · scale` instead of `1e-13` times the
/// largest entry: for a matrix whose entries may all be round-off (a product that vanishes
/// at a singularity), `scale` is that of the factors it came from.
pub fn lu_in_place_scaled(
    a: &mut DMatrix<f64>,
    perm: &mut [usize],
    scale: f64,
    what: &'static str,
) -> Result<()> {
    let n = a.nrows();
    let data = a.as_mut_slice();
    let tiny = 1e-13 * scale;
    match n {
        1 => lu_unrolled!(data, perm, tiny, what, 1; 0),
        2 => lu_unrolled!(data, perm, tiny, what, 2; 0 1),
        3 => lu_unrolled!(data, perm, tiny, what, 3; 0 1 2),
        4 => lu_unrolled!(data, perm, tiny, what, 4; 0 1 2 3),
        5 => lu_unrolled!(data, perm, tiny, what, 5; 0 1 2 3 4),
        6 => lu_unrolled!(data, perm, tiny, what, 6; 0 1 2 3 4 5),
        7 => lu_unrolled!(data, perm, tiny, what, 7; 0 1 2 3 4 5 6),
        8 => lu_unrolled!(data, perm, tiny, what, 8; 0 1 2 3 4 5 6 7),
        9 => lu_unrolled!(data, perm, tiny, what, 9; 0 1 2 3 4 5 6 7 8),
        _ => lu_kernel(n, data, perm, tiny, what),
    }
}

/// Pivot `k` of the LU factorisation of the `n × n` column-major `data` (the pivots before
/// `k` done): partial pivoting, failing on a pivot of at most `tiny`; the multipliers below
/// the diagonal; the rank-1 update of the trailing block.
#[inline(always)]
fn lu_step(
    n: usize,
    k: usize,
    data: &mut [f64],
    perm: &mut [usize],
    tiny: f64,
    what: &'static str,
) -> Result<()> {
    // column-major: a[(i, j)] = data[i + j n]
    let data = &mut data[..n * n];
    let perm = &mut perm[..n];
    let (mut piv, mut best) = (k, data[k * n + k].abs());
    for i in k + 1..n {
        let v = data[k * n + i].abs();
        if v > best {
            best = v;
            piv = i;
        }
    }
    if best.is_nan() || best <= tiny {
        return Err(Error::Singular {
            what,
            pivot: k,
            value: best,
        });
    }
    if piv != k {
        for c in data.chunks_exact_mut(n) {
            c.swap(k, piv);
        }
        perm.swap(k, piv);
    }
    let inv = 1.0 / data[k * n + k];
    for i in k + 1..n {
        data[k * n + i] *= inv;
    }
    let (left, right) = data.split_at_mut((k + 1) * n);
    let lk = &left[k * n..];
    for c in right.chunks_exact_mut(n) {
        let u = c[k];
        for i in k + 1..n {
            c[i] -= lk[i] * u;
        }
    }
    Ok(())
}

/// [`lu_in_place_scaled`] for any `n`, pivot by pivot.
fn lu_kernel(
    n: usize,
    data: &mut [f64],
    perm: &mut [usize],
    tiny: f64,
    what: &'static str,
) -> Result<()> {
    for (i, p) in perm[..n].iter_mut().enumerate() {
        *p = i;
    }
    for k in 0..n {
        lu_step(n, k, data, perm, tiny, what)?;
    }
    Ok(())
}

/// Solves `A x = b` with the factors of [`lu_in_place`]; `b` (length n) becomes `x`,
/// `work` is scratch of length n (a solve of one column).
pub fn lu_solve_slice(lu: &DMatrix<f64>, perm: &[usize], b: &mut [f64], work: &mut [f64]) {
    let n = lu.nrows();
    lu_solve_columns(lu, perm, &mut b[..n], work);
}

/// [`lu_solve_slice`] for every column of `b` (column-major, n rows, any number of
/// columns): one size dispatch for all of them.
pub fn lu_solve_columns(lu: &DMatrix<f64>, perm: &[usize], b: &mut [f64], work: &mut [f64]) {
    let n = lu.nrows();
    let data = lu.as_slice();
    macro_rules! cols {
        ($($k:literal)*) => {
            match n {
                $($k => {
                    let lu = &data[..$k * $k];
                    let inv = reciprocal_diagonal::<$k>(lu);
                    for col in b.chunks_exact_mut($k) {
                        lu_solve_fixed_inv::<$k>(lu, perm, &inv, col);
                    }
                })*
                _ => {
                    for col in b.chunks_exact_mut(n.max(1)) {
                        lu_solve_kernel(n, data, perm, col, work);
                    }
                }
            }
        };
    }
    cols!(1 2 3 4 5 6 7 8 9)
}

#[inline(always)]
fn lu_solve_kernel(n: usize, data: &[f64], perm: &[usize], b: &mut [f64], work: &mut [f64]) {
    let data = &data[..n * n];
    let (perm, b) = (&perm[..n], &mut b[..n]);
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
    b.copy_from_slice(w);
}

// --- small dense products on column-major slices (the hot paths' matrices are at most
// 9×9): plain loops that the size dispatch lets the optimiser unroll, instead of nalgebra's
// generic dynamic-size gemm/gemv with its shape bookkeeping ---

/// Dispatches the shape `($r, $k)` to the const-generic kernel `$f::<R, K>` for
/// `1 ≤ R, K ≤ 9` (every product of the hot paths of robots up to n = 9, e.g. the Panda with
/// its fingers: m ≤ 6, f, n and the 6 of twists and wrenches), where
/// the loops unroll and the bounds checks go; any other shape runs `$generic`.
macro_rules! dispatch_rk {
    ($r:expr, $k:expr, $f:ident, ($($arg:expr),*), $generic:expr) => {
        match ($r, $k) {
            (1, 1) => $f::<1, 1>($($arg),*),
            (1, 2) => $f::<1, 2>($($arg),*),
            (1, 3) => $f::<1, 3>($($arg),*),
            (1, 4) => $f::<1, 4>($($arg),*),
            (1, 5) => $f::<1, 5>($($arg),*),
            (1, 6) => $f::<1, 6>($($arg),*),
            (1, 7) => $f::<1, 7>($($arg),*),
            (1, 8) => $f::<1, 8>($($arg),*),
            (1, 9) => $f::<1, 9>($($arg),*),
            (2, 1) => $f::<2, 1>($($arg),*),
            (2, 2) => $f::<2, 2>($($arg),*),
            (2, 3) => $f::<2, 3>($($arg),*),
            (2, 4) => $f::<2, 4>($($arg),*),
            (2, 5) => $f::<2, 5>($($arg),*),
            (2, 6) => $f::<2, 6>($($arg),*),
            (2, 7) => $f::<2, 7>($($arg),*),
            (2, 8) => $f::<2, 8>($($arg),*),
            (2, 9) => $f::<2, 9>($($arg),*),
            (3, 1) => $f::<3, 1>($($arg),*),
            (3, 2) => $f::<3, 2>($($arg),*),
            (3, 3) => $f::<3, 3>($($arg),*),
            (3, 4) => $f::<3, 4>($($arg),*),
            (3, 5) => $f::<3, 5>($($arg),*),
            (3, 6) => $f::<3, 6>($($arg),*),
            (3, 7) => $f::<3, 7>($($arg),*),
            (3, 8) => $f::<3, 8>($($arg),*),
            (3, 9) => $f::<3, 9>($($arg),*),
            (4, 1) => $f::<4, 1>($($arg),*),
            (4, 2) => $f::<4, 2>($($arg),*),
            (4, 3) => $f::<4, 3>($($arg),*),
            (4, 4) => $f::<4, 4>($($arg),*),
            (4, 5) => $f::<4, 5>($($arg),*),
            (4, 6) => $f::<4, 6>($($arg),*),
            (4, 7) => $f::<4, 7>($($arg),*),
            (4, 8) => $f::<4, 8>($($arg),*),
            (4, 9) => $f::<4, 9>($($arg),*),
            (5, 1) => $f::<5, 1>($($arg),*),
            (5, 2) => $f::<5, 2>($($arg),*),
            (5, 3) => $f::<5, 3>($($arg),*),
            (5, 4) => $f::<5, 4>($($arg),*),
            (5, 5) => $f::<5, 5>($($arg),*),
            (5, 6) => $f::<5, 6>($($arg),*),
            (5, 7) => $f::<5, 7>($($arg),*),
            (5, 8) => $f::<5, 8>($($arg),*),
            (5, 9) => $f::<5, 9>($($arg),*),
            (6, 1) => $f::<6, 1>($($arg),*),
            (6, 2) => $f::<6, 2>($($arg),*),
            (6, 3) => $f::<6, 3>($($arg),*),
            (6, 4) => $f::<6, 4>($($arg),*),
            (6, 5) => $f::<6, 5>($($arg),*),
            (6, 6) => $f::<6, 6>($($arg),*),
            (6, 7) => $f::<6, 7>($($arg),*),
            (6, 8) => $f::<6, 8>($($arg),*),
            (6, 9) => $f::<6, 9>($($arg),*),
            (7, 1) => $f::<7, 1>($($arg),*),
            (7, 2) => $f::<7, 2>($($arg),*),
            (7, 3) => $f::<7, 3>($($arg),*),
            (7, 4) => $f::<7, 4>($($arg),*),
            (7, 5) => $f::<7, 5>($($arg),*),
            (7, 6) => $f::<7, 6>($($arg),*),
            (7, 7) => $f::<7, 7>($($arg),*),
            (7, 8) => $f::<7, 8>($($arg),*),
            (7, 9) => $f::<7, 9>($($arg),*),
            (8, 1) => $f::<8, 1>($($arg),*),
            (8, 2) => $f::<8, 2>($($arg),*),
            (8, 3) => $f::<8, 3>($($arg),*),
            (8, 4) => $f::<8, 4>($($arg),*),
            (8, 5) => $f::<8, 5>($($arg),*),
            (8, 6) => $f::<8, 6>($($arg),*),
            (8, 7) => $f::<8, 7>($($arg),*),
            (8, 8) => $f::<8, 8>($($arg),*),
            (8, 9) => $f::<8, 9>($($arg),*),
            (9, 1) => $f::<9, 1>($($arg),*),
            (9, 2) => $f::<9, 2>($($arg),*),
            (9, 3) => $f::<9, 3>($($arg),*),
            (9, 4) => $f::<9, 4>($($arg),*),
            (9, 5) => $f::<9, 5>($($arg),*),
            (9, 6) => $f::<9, 6>($($arg),*),
            (9, 7) => $f::<9, 7>($($arg),*),
            (9, 8) => $f::<9, 8>($($arg),*),
            (9, 9) => $f::<9, 9>($($arg),*),
            _ => $generic,
        }
    };
}

/// `out = a b` for `a` (r×k), `b` (k×c), `out` (r×c), column-major slices. Each column of
/// `out` is `Σ_l a_l b_lj` summed in increasing `l` (the order of nalgebra's `mul_to`).
#[inline]
pub fn mul_into(a: &[f64], r: usize, k: usize, b: &[f64], c: usize, out: &mut [f64]) {
    dispatch_rk!(
        r,
        k,
        mul_fixed,
        (a, b, c, out, false),
        mul_kernel(a, r, k, b, c, out, false)
    )
}

/// `out += a b` (shapes as [`mul_into`]).
#[inline]
pub fn mul_add_into(a: &[f64], r: usize, k: usize, b: &[f64], c: usize, out: &mut [f64]) {
    dispatch_rk!(
        r,
        k,
        mul_fixed,
        (a, b, c, out, true),
        mul_kernel(a, r, k, b, c, out, true)
    )
}

#[inline(always)]
fn mul_kernel(a: &[f64], r: usize, k: usize, b: &[f64], c: usize, out: &mut [f64], add: bool) {
    let (a, b, out) = (&a[..r * k], &b[..k * c], &mut out[..r * c]);
    if k == 0 {
        if !add {
            out.fill(0.0);
        }
        return;
    }
    for j in 0..c {
        let (bc, oc) = (&b[j * k..(j + 1) * k], &mut out[j * r..(j + 1) * r]);
        // the first term assigned (= 0 + a_0 b_0j), then the others added in order
        let (a0, b0) = (&a[..r], bc[0]);
        if add {
            for i in 0..r {
                oc[i] += a0[i] * b0;
            }
        } else {
            for i in 0..r {
                oc[i] = a0[i] * b0;
            }
        }
        for l in 1..k {
            let (al, blj) = (&a[l * r..(l + 1) * r], bc[l]);
            for i in 0..r {
                oc[i] += al[i] * blj;
            }
        }
    }
}

/// [`mul_kernel`] with the shape as constants.
#[inline(always)]
fn mul_fixed<const R: usize, const K: usize>(
    a: &[f64],
    b: &[f64],
    c: usize,
    out: &mut [f64],
    add: bool,
) {
    let a = &a[..R * K];
    for j in 0..c {
        let (bc, oc) = (&b[j * K..(j + 1) * K], &mut out[j * R..(j + 1) * R]);
        let mut acc = [0.0f64; R];
        if add {
            acc.copy_from_slice(oc);
            for i in 0..R {
                acc[i] += a[i] * bc[0];
            }
        } else {
            for i in 0..R {
                acc[i] = a[i] * bc[0];
            }
        }
        for l in 1..K {
            let blj = bc[l];
            for i in 0..R {
                acc[i] += a[l * R + i] * blj;
            }
        }
        oc.copy_from_slice(&acc);
    }
}

/// [`tr_mul_kernel`] with the shape as constants (`a` is K×R).
#[inline(always)]
fn tr_mul_fixed<const R: usize, const K: usize>(a: &[f64], b: &[f64], c: usize, out: &mut [f64]) {
    let a = &a[..K * R];
    for j in 0..c {
        let (bc, oc) = (&b[j * K..(j + 1) * K], &mut out[j * R..(j + 1) * R]);
        for i in 0..R {
            let mut s = 0.0;
            for l in 0..K {
                s += a[i * K + l] * bc[l];
            }
            oc[i] = s;
        }
    }
}

/// `out = aᵀ b` for `a` (k×r), `b` (k×c), `out` (r×c), column-major slices: entry `(i, j)`
/// is the dot product of columns `i` of `a` and `j` of `b`, summed in increasing index.
#[inline]
pub fn tr_mul_into(a: &[f64], k: usize, r: usize, b: &[f64], c: usize, out: &mut [f64]) {
    dispatch_rk!(
        r,
        k,
        tr_mul_fixed,
        (a, b, c, out),
        tr_mul_kernel(a, k, r, b, c, out)
    )
}

#[inline(always)]
fn tr_mul_kernel(a: &[f64], k: usize, r: usize, b: &[f64], c: usize, out: &mut [f64]) {
    let (a, b, out) = (&a[..k * r], &b[..k * c], &mut out[..r * c]);
    for j in 0..c {
        let (bc, oc) = (&b[j * k..(j + 1) * k], &mut out[j * r..(j + 1) * r]);
        for (i, o) in oc.iter_mut().enumerate() {
            let ac = &a[i * k..(i + 1) * k];
            let mut s = 0.0;
            for l in 0..k {
                s += ac[l] * bc[l];
            }
            *o = s;
        }
    }
}

/// `out = a − b` entry by entry (equal lengths; on slices, not nalgebra's iterators).
#[inline]
pub fn sub_into(out: &mut [f64], a: &[f64], b: &[f64]) {
    for ((o, x), y) in out.iter_mut().zip(a).zip(b) {
        *o = x - y;
    }
}

/// `out = a + b` entry by entry (equal lengths).
#[inline]
pub fn add_into(out: &mut [f64], a: &[f64], b: &[f64]) {
    for ((o, x), y) in out.iter_mut().zip(a).zip(b) {
        *o = x + y;
    }
}

/// `out = aᵀ` for `a` (r×c) into `out` (c×r), column-major slices.
#[inline]
pub fn transpose_into(a: &[f64], r: usize, c: usize, out: &mut [f64]) {
    let (a, out) = (&a[..r * c], &mut out[..r * c]);
    for j in 0..c {
        for i in 0..r {
            out[j + i * c] = a[i + j * r];
        }
    }
}

/// The Frobenius norm `sqrt(Σ x²)` of the entries of `x`.
#[inline]
pub fn frobenius(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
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

    /// Every size, the fixed-size arms (1–9) and the generic one (10–12): factors and
    /// solves against the matrices they came from.
    #[test]
    fn kernels_of_every_size() {
        for n in 1..=12 {
            let b = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3 + n) % 5) as f64 - 2.0);
            let a = &b * b.transpose() + DMatrix::identity(n, n);
            let mut l = a.clone();
            cholesky_in_place(&mut l, "test").unwrap();
            assert!((&l * l.transpose() - &a).amax() < 1e-12, "n = {n}");
            let rhs = DVector::from_fn(n, |i, _| i as f64 - 1.5);
            let mut x = rhs.clone();
            cholesky_solve_in_place(&l, &mut x);
            assert!((&a * &x - &rhs).amax() < 1e-11, "n = {n}");
            // diagonally dominant, rows reversed: regular, and the pivoting has work to do
            let dominant = &b + DMatrix::identity(n, n) * (2 * n + 1) as f64;
            let g = DMatrix::from_fn(n, n, |i, j| dominant[(n - 1 - i, j)]);
            let mut lu = g.clone();
            let mut perm = vec![0usize; n];
            lu_in_place(&mut lu, &mut perm, "test").unwrap();
            let mut y = rhs.clone();
            let mut work = vec![0.0; n];
            lu_solve_slice(&lu, &perm, y.as_mut_slice(), &mut work);
            assert!((&g * &y - &rhs).amax() < 1e-10, "n = {n}");
            // several columns at once (the reciprocals of the diagonal formed once for all
            // of them): each column as its own single solve gives it, bit for bit
            for cols in [1usize, 3, 4] {
                let rhs_m = DMatrix::from_fn(n, cols, |i, j| (i * 5 + j * 3) as f64 * 0.25 - 1.0);
                let mut xs = rhs_m.clone();
                cholesky_solve_columns(&l, &mut xs);
                assert!(
                    (&a * &xs - &rhs_m).amax() < 1e-11,
                    "n = {n}, {cols} columns"
                );
                let mut ys = rhs_m.clone();
                lu_solve_columns(&lu, &perm, ys.as_mut_slice(), &mut work);
                assert!(
                    (&g * &ys - &rhs_m).amax() < 1e-10,
                    "n = {n}, {cols} columns"
                );
                for j in 0..cols {
                    let mut x1 = rhs_m.column(j).clone_owned();
                    cholesky_solve_in_place(&l, &mut x1);
                    assert_eq!(x1, xs.column(j), "n = {n}, column {j}");
                    let mut y1 = rhs_m.column(j).clone_owned();
                    lu_solve_slice(&lu, &perm, y1.as_mut_slice(), &mut work);
                    assert_eq!(y1, ys.column(j), "n = {n}, column {j}");
                }
            }
        }
    }

    /// The product kernels against nalgebra's, every shape up to 8 (the dispatched sizes
    /// and the generic arm, empty ones included).
    #[test]
    fn product_kernels_match_nalgebra() {
        for r in 0..=8 {
            for k in 0..=8 {
                for c in 0..=3 {
                    let a = DMatrix::from_fn(r, k, |i, j| (i as f64 + 0.3) * (j as f64 - 1.7));
                    let b = DMatrix::from_fn(k, c, |i, j| 0.5 * i as f64 - j as f64 + 0.1);
                    let mut out = DMatrix::from_element(r, c, 7.0);
                    mul_into(a.as_slice(), r, k, b.as_slice(), c, out.as_mut_slice());
                    assert!((&out - &a * &b).amax() < 1e-12, "{r}×{k}×{c}");
                    mul_add_into(a.as_slice(), r, k, b.as_slice(), c, out.as_mut_slice());
                    assert!((&out - &a * &b * 2.0).amax() < 1e-12, "{r}×{k}×{c}");
                    let at = a.transpose();
                    let mut out2 = DMatrix::from_element(r, c, 7.0);
                    tr_mul_into(at.as_slice(), k, r, b.as_slice(), c, out2.as_mut_slice());
                    assert!((&out2 - &a * &b).amax() < 1e-12, "{r}×{k}×{c}");
                    let mut t = DMatrix::zeros(k, r);
                    transpose_into(a.as_slice(), r, k, t.as_mut_slice());
                    assert_eq!(t, at);
                }
            }
        }
        assert_eq!(frobenius(&[3.0, 4.0]), 5.0);
    }

    #[test]
    fn cholesky_rejects_indefinite() {
        let mut a = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        let e = cholesky_in_place(&mut a, "test").unwrap_err();
        assert!(matches!(e, Error::NotPositiveDefinite { pivot: 1, .. }));
    }
}
