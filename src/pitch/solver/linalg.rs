//! The dense and banded kernels behind the Newton systems: a small dense LU with partial
//! pivoting and a tridiagonal (Thomas) factorisation with a decoupled last entry (x_r).

#![allow(clippy::needless_range_loop)] // index loops mirror the equations

/// Dense LU with partial pivoting for the small (≤ ~100) systems of the method; avoids the
/// thread-pool overhead of a general library on matrices this size.
#[derive(Clone)]
pub(super) struct SmallLu {
    pub(super) n: usize,
    pub(super) a: Vec<f64>,
    pub(super) piv: Vec<usize>,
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
        Self { n, a, piv }
    }
    pub(super) fn solve(&self, b: &[f64]) -> Vec<f64> {
        let n = self.n;
        let mut x: Vec<f64> = self.piv.iter().map(|&p| b[p]).collect();
        for i in 0..n {
            for j in 0..i {
                x[i] -= self.a[i * n + j] * x[j];
            }
        }
        for i in (0..n).rev() {
            for j in i + 1..n {
                x[i] -= self.a[i * n + j] * x[j];
            }
            x[i] /= self.a[i * n + i];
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
        let n = self.diag.len();
        let nt = n - 1;
        let mut y = b.to_vec();
        for k in 1..nt {
            y[k] -= self.c[k] * y[k - 1];
        }
        let mut x = vec![0.0; n];
        x[nt] = y[nt] / self.m[nt];
        x[nt - 1] = y[nt - 1] / self.m[nt - 1];
        for k in (0..nt - 1).rev() {
            x[k] = (y[k] - self.off[k + 1] * x[k + 1]) / self.m[k];
        }
        x
    }

    /// [`Tridiag::solve`] for every column, four side by side: per column the same operations
    /// in the same order (the same numbers), but four independent chains hide the latency of
    /// the substitutions (one division per entry).
    pub(super) fn solve_many(&self, cols: &[Vec<f64>]) -> Vec<Vec<f64>> {
        let n = self.diag.len();
        let mut out = Vec::with_capacity(cols.len());
        let mut quads = cols.chunks_exact(4);
        for q in &mut quads {
            if q.iter().all(|c| c.len() == n) {
                out.extend(self.solve4([&q[0], &q[1], &q[2], &q[3]]));
            } else {
                out.extend(q.iter().map(|c| self.solve(c)));
            }
        }
        out.extend(quads.remainder().iter().map(|c| self.solve(c)));
        out
    }

    /// Four right-hand sides of length n, interleaved ([k][l]) through [`Tridiag::solve`].
    fn solve4(&self, b: [&[f64]; 4]) -> [Vec<f64>; 4] {
        let n = self.diag.len();
        let nt = n - 1;
        let mut y: Vec<[f64; 4]> = (0..n).map(|k| b.map(|c| c[k])).collect();
        for k in 1..nt {
            let c = self.c[k];
            let prev = y[k - 1];
            for l in 0..4 {
                y[k][l] -= c * prev[l];
            }
        }
        let mut x = vec![[0.0; 4]; n];
        for l in 0..4 {
            x[nt][l] = y[nt][l] / self.m[nt];
            x[nt - 1][l] = y[nt - 1][l] / self.m[nt - 1];
        }
        for k in (0..nt - 1).rev() {
            let (o, m) = (self.off[k + 1], self.m[k]);
            let next = x[k + 1];
            for l in 0..4 {
                x[k][l] = (y[k][l] - o * next[l]) / m;
            }
        }
        [0, 1, 2, 3].map(|l| x.iter().map(|r| r[l]).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::Tridiag;

    /// Four columns side by side are the single solves, bit for bit.
    #[test]
    fn solve_many_matches_solve() {
        let n = 37;
        let f = |i: usize, a: f64| ((i as f64) * a).sin();
        let t = Tridiag::new(
            (0..n).map(|i| 3.0 + f(i, 0.7)).collect(),
            (0..n).map(|i| 0.9 * f(i, 1.3)).collect(),
        );
        let cols: Vec<Vec<f64>> = (0..7)
            .map(|c| (0..n).map(|i| f(i + c, 0.3 + 0.2 * c as f64)).collect())
            .collect();
        let many = t.solve_many(&cols);
        assert_eq!(many.len(), cols.len());
        for (c, m) in cols.iter().zip(&many) {
            let one = t.solve(c);
            assert!(one.iter().zip(m).all(|(a, b)| a.to_bits() == b.to_bits()));
        }
    }
}
