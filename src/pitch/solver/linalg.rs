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
            for i in k + 1..n {
                let f = a[i * n + k] / d;
                a[i * n + k] = f;
                for j in k + 1..n {
                    a[i * n + j] -= f * a[k * n + j];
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
}
