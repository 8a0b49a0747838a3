//! The dense and banded kernels behind the Newton systems: a small dense LU with partial
//! pivoting, a tridiagonal (Thomas) factorisation with a decoupled last entry (x_r), and the
//! products of the Woodbury low-rank part over vectors stored t-major (AVX2 where present).

#![allow(clippy::needless_range_loop)] // index loops mirror the equations

use crate::cpu::wide;

/// Dense LU with partial pivoting for the small (≤ ~100) systems of the method; avoids the
/// thread-pool overhead of a general library on matrices this size.
#[derive(Clone)]
pub(super) struct SmallLu {
    pub(super) n: usize,
    pub(super) a: Vec<f64>,
    pub(super) piv: Vec<usize>,
    /// The unit lower factor by columns, below the diagonal (column j: rows j+1..n, packed),
    /// so that the forward substitution runs down contiguous columns.
    lower_cols: Vec<f64>,
}

impl SmallLu {
    pub(super) fn new(n: usize, mut a: Vec<f64>) -> Self {
        let mut piv: Vec<usize> = (0..n).collect();
        for k in 0..n {
            let mut p = k;
            for i in k + 1..n {
                if a[i * n + k].abs() > a[p * n + k].abs() {
                    p = i;
                }
            }
            if p != k {
                for j in 0..n {
                    a.swap(k * n + j, p * n + j);
                }
                piv.swap(k, p);
            }
            let d = a[k * n + k];
            if d == 0.0 {
                continue;
            }
            // eliminate below the pivot: row i −= f_i · row k (as slices, so the update of a
            // row vectorises; the same operations in the same order)
            let (upper, lower) = a.split_at_mut((k + 1) * n);
            let pivot_row = &upper[k * n + k + 1..(k + 1) * n];
            for row in lower.chunks_exact_mut(n) {
                let f = row[k] / d;
                row[k] = f;
                for (x, p) in row[k + 1..].iter_mut().zip(pivot_row) {
                    *x -= f * p;
                }
            }
        }
        let mut lower_cols = Vec::with_capacity(n * n.saturating_sub(1) / 2);
        for j in 0..n {
            lower_cols.extend((j + 1..n).map(|i| a[i * n + j]));
        }
        Self {
            n,
            a,
            piv,
            lower_cols,
        }
    }
    pub(super) fn solve(&self, b: &[f64]) -> Vec<f64> {
        let n = self.n;
        let mut x: Vec<f64> = self.piv.iter().map(|&p| b[p]).collect();
        // forward substitution by columns: x_i −= l_ij x_j for j = 0, 1, … as by rows (each x_i
        // gets the same subtractions in the same order, so the same numbers), but the update
        // of a column vectorises where a row's sum is one chain of dependent subtractions
        let mut col = self.lower_cols.as_slice();
        for j in 0..n {
            let (lj, rest) = col.split_at(n - j - 1);
            col = rest;
            let (head, tail) = x.split_at_mut(j + 1);
            let xj = head[j];
            for (xi, l) in tail.iter_mut().zip(lj) {
                *xi -= l * xj;
            }
        }
        // back substitution by rows, the row's sum in a register (one chain of dependent
        // subtractions, without a store and a reload of x_i per term)
        for i in (0..n).rev() {
            let row = &self.a[i * n..(i + 1) * n];
            let mut xi = x[i];
            for (a, xj) in row[i + 1..].iter().zip(&x[i + 1..]) {
                xi -= a * xj;
            }
            x[i] = xi / row[i];
        }
        x
    }
}

/// Tridiagonal T over τ (diag `d`, off-diagonal `e`, e[k] couples k−1 and k) plus the scalar
/// x_r entry, factored once (Thomas algorithm).
pub(super) struct Tridiag {
    pub(super) diag: Vec<f64>,
    pub(super) off: Vec<f64>,
    pub(super) c: Vec<f64>,
    pub(super) m: Vec<f64>,
}

impl Tridiag {
    pub(super) fn new(diag: Vec<f64>, off: Vec<f64>) -> Self {
        // off[k] = T[k−1][k] for k ≥ 1 (off[0] unused); last entry (x_r) decoupled.
        let n = diag.len();
        let mut c = vec![0.0; n];
        let mut m = vec![0.0; n];
        let nt = n - 1;
        m[0] = diag[0];
        for k in 1..nt {
            c[k] = off[k] / m[k - 1];
            m[k] = diag[k] - c[k] * off[k];
        }
        m[nt] = diag[nt];
        Self { diag, off, c, m }
    }
    pub(super) fn solve(&self, b: &[f64]) -> Vec<f64> {
        let mut x = b[..self.diag.len()].to_vec();
        self.solve_in_place(&mut x);
        x
    }

    /// [`Tridiag::solve`] of `x` in place (one buffer, no copies): y = L⁻¹ b overwrites b, then
    /// x = U⁻¹ y overwrites y, each entry with the same operations in the same order. The
    /// substitutions are chains of dependent operations: the previous entry stays in a register
    /// instead of a store and a reload of it per entry.
    pub(super) fn solve_in_place(&self, x: &mut [f64]) {
        let n = self.diag.len();
        let nt = n - 1;
        let x = &mut x[..n];
        // y_k −= c_k y_{k−1}, k = 1..nt−1
        let mut prev = x[0];
        for (y, c) in x[1..nt].iter_mut().zip(&self.c[1..nt]) {
            *y -= c * prev;
            prev = *y;
        }
        x[nt] /= self.m[nt];
        x[nt - 1] /= self.m[nt - 1];
        // x_k = (y_k − e_{k+1} x_{k+1}) / m_k, k = nt−2 down to 0
        let mut next = x[nt - 1];
        for ((y, o), m) in x[..nt - 1]
            .iter_mut()
            .zip(&self.off[1..nt])
            .zip(&self.m[..nt - 1])
            .rev()
        {
            *y = (*y - o * next) / m;
            next = *y;
        }
    }

    /// [`Tridiag::solve`] for every column (each at least as long as the matrix): per column the
    /// same operations in the same order (the same numbers), all columns side by side
    /// ([`Tridiag::solve_t_major`]).
    #[cfg(test)]
    pub(super) fn solve_many(&self, cols: &[Vec<f64>]) -> Vec<Vec<f64>> {
        let n = self.diag.len();
        let mut x = t_major(cols, n);
        self.solve_t_major(&mut x, padded(cols.len()));
        columns(&x, cols.len(), n)
    }

    /// [`Tridiag::solve`] of every vector of `x`, stored t-major ([`t_major`]) with `kp`
    /// entries per row, in place: per vector the same operations in the same order (the same
    /// numbers), a row of all vectors at a time, so that the substitutions of the vectors run
    /// side by side (vectorised; the latency of the division per entry is hidden).
    pub(super) fn solve_t_major(&self, x: &mut [f64], kp: usize) {
        let (c, off, m) = (&self.c[..], &self.off[..], &self.m[..]);
        wide!(solve_t_major_body(c: &[f64], off: &[f64], m: &[f64], x: &mut [f64], kp: usize) -> ())
    }
}

#[inline(always)]
fn solve_t_major_body(c: &[f64], off: &[f64], m: &[f64], x: &mut [f64], kp: usize) {
    let n = m.len();
    let nt = n - 1;
    if kp == 0 {
        return;
    }
    let x = &mut x[..n * kp];
    // y_k −= c_k y_{k−1}, k = 1..nt−1
    for k in 1..nt {
        let (before, from) = x.split_at_mut(k * kp);
        let prev = &before[(k - 1) * kp..];
        let ck = c[k];
        for (y, p) in from[..kp].iter_mut().zip(prev) {
            *y -= ck * p;
        }
    }
    for y in &mut x[nt * kp..] {
        *y /= m[nt];
    }
    for y in &mut x[(nt - 1) * kp..nt * kp] {
        *y /= m[nt - 1];
    }
    // x_k = (y_k − e_{k+1} x_{k+1}) / m_k, k = nt−2 down to 0
    for k in (0..nt - 1).rev() {
        let (upto, after) = x.split_at_mut((k + 1) * kp);
        let (o, mk) = (off[k + 1], m[k]);
        for (y, nx) in upto[k * kp..].iter_mut().zip(&after[..kp]) {
            *y = (*y - o * nx) / mk;
        }
    }
}

/// Columns per t-major row: the vector count rounded up to a multiple of [`LANES`].
pub(super) fn padded(k: usize) -> usize {
    k.div_ceil(LANES) * LANES
}

/// Entries per block of the t-major kernels: eight f64, two AVX2 registers.
const LANES: usize = 8;

/// `k` vectors of length `n` stored entry-major ("t-major"), padded with zero vectors to
/// [`padded`]`(k)`: `out[t * padded(k) + i] = cols[i][t]`, so that the entries of one grid
/// point are contiguous and a kernel over t vectorises across the vectors.
pub(super) fn t_major<C: AsRef<[f64]>>(cols: &[C], n: usize) -> Vec<f64> {
    let kp = padded(cols.len());
    let mut out = vec![0.0; n * kp];
    let cols: Vec<&[f64]> = cols.iter().map(|c| &c.as_ref()[..n]).collect();
    // row by row: contiguous writes, one sequential read stream per vector
    for (t, row) in out.chunks_exact_mut(kp.max(1)).enumerate().take(n) {
        for (o, c) in row.iter_mut().zip(&cols) {
            *o = c[t];
        }
    }
    out
}

/// The first `k` vectors of the t-major `a` ([`t_major`]) as columns of length `n`.
pub(super) fn columns(a: &[f64], k: usize, n: usize) -> Vec<Vec<f64>> {
    let kp = padded(k);
    let mut out = vec![vec![0.0; n]; k];
    // row by row: one sequential read stream, one sequential write stream per column
    for (t, row) in a.chunks_exact(kp.max(1)).enumerate().take(n) {
        for (col, v) in out.iter_mut().zip(row) {
            col[t] = *v;
        }
    }
    out
}

/// `g[i * k + j] = Σ_t a[t][i] b[t][j]` for every `i ≤ j < k` (the rest 0), `a` and `b`
/// t-major ([`t_major`]) with `k` vectors each: every entry summed over t in order from −0, as
/// [`dot`](crate::pitch::ocp::dot) sums one pair (the same numbers), in blocks of 4×8 entries
/// whose sums stay in registers over the whole pass.
pub(super) fn gram_upper_t_major(a: &[f64], b: &[f64], k: usize) -> Vec<f64> {
    let upper = true;
    wide!(gram_body(a: &[f64], b: &[f64], k: usize, upper: bool) -> Vec<f64>)
}

/// [`gram_upper_t_major`] with every entry, `i` and `j` < `k` (the same numbers as `dot` of
/// each pair).
pub(super) fn gram_t_major(a: &[f64], b: &[f64], k: usize) -> Vec<f64> {
    let upper = false;
    wide!(gram_body(a: &[f64], b: &[f64], k: usize, upper: bool) -> Vec<f64>)
}

#[cfg(test)]
fn gram_upper_body(a: &[f64], b: &[f64], k: usize) -> Vec<f64> {
    gram_body(a, b, k, true)
}

#[inline(always)]
fn gram_body(a: &[f64], b: &[f64], k: usize, upper: bool) -> Vec<f64> {
    let kp = padded(k);
    let mut g = vec![0.0; k * k];
    if k == 0 {
        return g;
    }
    for j0 in (0..kp).step_by(LANES) {
        let rows = if upper { (j0 + LANES).min(k) } else { k };
        for i0 in (0..rows).step_by(4) {
            let mut acc = [[-0.0f64; LANES]; 4];
            for (at, bt) in a.chunks_exact(kp).zip(b.chunks_exact(kp)) {
                let bj: &[f64; LANES] = bt[j0..j0 + LANES].try_into().expect("padded row");
                for p in 0..4 {
                    let x = at[i0 + p];
                    for q in 0..LANES {
                        acc[p][q] += x * bj[q];
                    }
                }
            }
            for p in 0..4 {
                for q in 0..LANES {
                    let (i, j) = (i0 + p, j0 + q);
                    if (!upper || i <= j) && i < k && j < k {
                        g[i * k + j] = acc[p][q];
                    }
                }
            }
        }
    }
    g
}

/// `out[i] = Σ_t a[t][i] v[t]`, `a` t-major ([`t_major`]) with `k` vectors: per entry the sum
/// of `dot(a_i, v)` in its order (the same numbers), all entries in one pass over t.
pub(super) fn t_major_dots(a: &[f64], k: usize, v: &[f64]) -> Vec<f64> {
    wide!(t_major_dots_body(a: &[f64], k: usize, v: &[f64]) -> Vec<f64>)
}

#[inline(always)]
fn t_major_dots_body(a: &[f64], k: usize, v: &[f64]) -> Vec<f64> {
    let kp = padded(k);
    let mut out = vec![-0.0; kp];
    let mut c0 = 0;
    // 32 sums side by side where there are as many vectors, then 8 (sums in registers)
    while c0 + 4 * LANES <= kp {
        out[c0..c0 + 4 * LANES].copy_from_slice(&t_major_dots_block::<{ 4 * LANES }>(a, kp, c0, v));
        c0 += 4 * LANES;
    }
    while c0 < kp {
        out[c0..c0 + LANES].copy_from_slice(&t_major_dots_block::<LANES>(a, kp, c0, v));
        c0 += LANES;
    }
    out.truncate(k);
    out
}

/// Entries `c0..c0 + W` of [`t_major_dots`].
#[inline(always)]
fn t_major_dots_block<const W: usize>(a: &[f64], kp: usize, c0: usize, v: &[f64]) -> [f64; W] {
    let mut acc = [-0.0f64; W];
    for (at, vt) in a.chunks_exact(kp).zip(v) {
        let x: &[f64; W] = at[c0..c0 + W].try_into().expect("padded row");
        for q in 0..W {
            acc[q] += x[q] * vt;
        }
    }
    acc
}

/// x −= Σ_i c_i col_i, the columns in order (per entry the same operations in the same order
/// as one column after the other).
pub(super) fn sub_columns(x: &mut [f64], c: &[f64], cols: &[Vec<f64>]) {
    wide!(sub_columns_body(x: &mut [f64], c: &[f64], cols: &[Vec<f64>]) -> ())
}

#[inline(always)]
fn sub_columns_body(x: &mut [f64], c: &[f64], cols: &[Vec<f64>]) {
    for (ci, col) in c.iter().zip(cols) {
        for (xi, v) in x.iter_mut().zip(col) {
            *xi -= ci * v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{
        SmallLu, Tridiag, gram_body, gram_t_major, gram_upper_body, gram_upper_t_major,
        sub_columns, sub_columns_body, t_major, t_major_dots, t_major_dots_body,
    };
    use crate::pitch::ocp::dot;

    /// The forward substitution by columns gives the row-by-row substitution's numbers bit for
    /// bit, and the solve solves the system.
    #[test]
    fn lu_solve_by_columns_matches_the_rows() {
        let f =
            |i: usize, a: f64| ((i as f64) * a).sin() + if i.is_multiple_of(7) { 3.0 } else { 0.0 };
        for n in [0, 1, 2, 5, 64, 231] {
            // pivoting needed (small diagonal entries), well conditioned (a dominant diagonal
            // after the row swaps)
            let a: Vec<f64> = (0..n * n)
                .map(|i| {
                    f(i, 0.37)
                        + if i % n == (i / n + 1) % n {
                            n as f64
                        } else {
                            0.0
                        }
                })
                .collect();
            let b: Vec<f64> = (0..n).map(|i| f(i, 1.3)).collect();
            let lu = SmallLu::new(n, a.clone());
            // the substitution as it was written before, row by row
            let mut want: Vec<f64> = lu.piv.iter().map(|&p| b[p]).collect();
            for i in 0..n {
                for j in 0..i {
                    want[i] -= lu.a[i * n + j] * want[j];
                }
            }
            for i in (0..n).rev() {
                for j in i + 1..n {
                    want[i] -= lu.a[i * n + j] * want[j];
                }
                want[i] /= lu.a[i * n + i];
            }
            let got = lu.solve(&b);
            assert!(
                got.iter()
                    .zip(&want)
                    .all(|(x, y)| x.to_bits() == y.to_bits()),
                "n {n}"
            );
            for i in 0..n {
                let r: f64 = (0..n).map(|j| a[i * n + j] * got[j]).sum::<f64>() - b[i];
                assert!(r.abs() < 1e-8, "n {n}, row {i}: residual {r}");
            }
        }
    }

    /// The columns side by side (t-major, any number of them) are the single solves, bit for
    /// bit, and the single solve in place is the substitution as written before (two buffers,
    /// entries stored and reloaded).
    #[test]
    fn solve_many_matches_solve() {
        let n = 37;
        let f = |i: usize, a: f64| ((i as f64) * a).sin();
        let t = Tridiag::new(
            (0..n).map(|i| 3.0 + f(i, 0.7)).collect(),
            (0..n).map(|i| 0.9 * f(i, 1.3)).collect(),
        );
        for k in [0, 1, 7, 8, 13] {
            let cols: Vec<Vec<f64>> = (0..k)
                .map(|c| (0..n).map(|i| f(i + c, 0.3 + 0.2 * c as f64)).collect())
                .collect();
            let many = t.solve_many(&cols);
            assert_eq!(many.len(), cols.len());
            for (c, m) in cols.iter().zip(&many) {
                let one = t.solve(c);
                assert!(one.iter().zip(m).all(|(a, b)| a.to_bits() == b.to_bits()));
                let nt = n - 1;
                let mut y = c.clone();
                for k in 1..nt {
                    y[k] -= t.c[k] * y[k - 1];
                }
                let mut want = vec![0.0; n];
                want[nt] = y[nt] / t.m[nt];
                want[nt - 1] = y[nt - 1] / t.m[nt - 1];
                for k in (0..nt - 1).rev() {
                    want[k] = (y[k] - t.off[k + 1] * want[k + 1]) / t.m[k];
                }
                assert!(
                    one.iter()
                        .zip(&want)
                        .all(|(a, b)| a.to_bits() == b.to_bits())
                );
            }
        }
    }

    /// The t-major kernels give `dot`'s numbers, bit for bit.
    #[test]
    fn t_major_kernels_match_dot() {
        let f = |i: usize, a: f64| ((i as f64) * a).sin() * 1e3f64.powf(((i * 7) % 5) as f64 - 2.0);
        let n = 801;
        for k in [0, 1, 5, 29] {
            let a: Vec<Vec<f64>> = (0..k)
                .map(|r| (0..n).map(|i| f(i + r, 0.11 * r as f64 + 0.3)).collect())
                .collect();
            let b: Vec<Vec<f64>> = (0..k)
                .map(|r| {
                    (0..n)
                        .map(|i| f(i + 2 * r, 0.07 * r as f64 + 0.2))
                        .collect()
                })
                .collect();
            let v: Vec<f64> = (0..n).map(|i| f(i, 0.37)).collect();
            let (at, bt) = (t_major(&a, n), t_major(&b, n));
            // the dispatched kernels (AVX2 on a processor that has it) and the plain code
            for (g, d) in [
                (gram_upper_t_major(&at, &bt, k), t_major_dots(&at, k, &v)),
                (gram_upper_body(&at, &bt, k), t_major_dots_body(&at, k, &v)),
            ] {
                for i in 0..k {
                    assert_eq!(d[i].to_bits(), dot(&a[i], &v).to_bits(), "k {k} dots[{i}]");
                    for j in 0..k {
                        let want = if i <= j { dot(&a[i], &b[j]) } else { 0.0 };
                        assert_eq!(g[i * k + j].to_bits(), want.to_bits(), "k {k} g[{i}][{j}]");
                    }
                }
            }
            // every entry: the dispatched kernel and the plain code
            for g in [gram_t_major(&at, &bt, k), gram_body(&at, &bt, k, false)] {
                for i in 0..k {
                    for j in 0..k {
                        let want = dot(&a[i], &b[j]);
                        assert_eq!(
                            g[i * k + j].to_bits(),
                            want.to_bits(),
                            "k {k} full g[{i}][{j}]"
                        );
                    }
                }
            }
            // x −= Σ c_i b_i: column after column
            let c: Vec<f64> = (0..k).map(|i| f(i, 0.9)).collect();
            let mut want = v.clone();
            for (ci, col) in c.iter().zip(&b) {
                for (x, y) in want.iter_mut().zip(col) {
                    *x -= ci * y;
                }
            }
            let (mut x1, mut x2) = (v.clone(), v.clone());
            sub_columns(&mut x1, &c, &b);
            sub_columns_body(&mut x2, &c, &b);
            for x in [x1, x2] {
                assert!(
                    x.iter().zip(&want).all(|(p, q)| p.to_bits() == q.to_bits()),
                    "k {k}"
                );
            }
        }
    }
}
