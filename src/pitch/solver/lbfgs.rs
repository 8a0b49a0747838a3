//! The quasi-Newton memory: limited-memory BFGS in compact form (Byrd–Nocedal–Schnabel) with
//! Powell damping, in the η-metric of the paper's parameterisation (25).
//!
//! B0 = σ M0, M0 = blockdiag(Dᵀ D, 1) where D is the difference operator τ ↦ η of (25). In
//! η-coordinates M0 is the identity, so the quasi-Newton model starts from the paper's
//! parameterisation (smooth torque corrections) while the variables stay τ (whose bounds (26)
//! are then a box and a bidiagonal operator). B = B0 − W Mid⁻¹ Wᵀ with W = [B0 S, Y] and
//! Mid = [[Sᵀ B0 S, L], [Lᵀ, −D]].

#![allow(clippy::needless_range_loop)] // index loops mirror the equations

use super::linalg::{SmallLu, Tridiag, gram_t_major, gram_upper_t_major, t_major};
use crate::pitch::ocp::{dot, dots};
use faer::Mat;
use std::collections::VecDeque;

// ---------------------------------------------------------------------------------------------
// L-BFGS in compact form with the η-metric: B0 = σ M0, M0 = blockdiag(Dᵀ D, 1) where D is the
// difference operator τ ↦ η. In η-coordinates M0 is the identity, so the quasi-Newton model
// starts from the paper's parameterisation (25) (smooth torque corrections) while the
// variables stay τ (whose bounds (26) are then a box and a bidiagonal operator).
// B = B0 − W Mid⁻¹ Wᵀ, W = [B0 S, Y], Mid = [[Sᵀ B0 S, L], [Lᵀ, −D]] (Byrd–Nocedal–Schnabel).

/// M0 v.
pub(super) fn m0_apply(v: &[f64]) -> Vec<f64> {
    let n = v.len() - 1;
    let mut out = vec![0.0; n + 1];
    for k in 0..n {
        let diag = if k + 1 < n { 2.0 } else { 1.0 };
        out[k] = diag * v[k];
        if k > 0 {
            out[k] -= v[k - 1];
        }
        if k + 1 < n {
            out[k] -= v[k + 1];
        }
    }
    out[n] = v[n];
    out
}

/// M0⁻¹ v (tridiagonal solve).
pub(super) fn m0_solve(v: &[f64]) -> Vec<f64> {
    let n1 = v.len();
    let (d, off) = m0_parts(n1, 1.0);
    Tridiag::new(d, off).solve(v)
}

pub(super) fn m0_parts(n1: usize, sigma: f64) -> (Vec<f64>, Vec<f64>) {
    let n = n1 - 1;
    let mut d = vec![0.0; n1];
    let mut off = vec![0.0; n1];
    for k in 0..n {
        d[k] = sigma * if k + 1 < n { 2.0 } else { 1.0 };
        if k > 0 {
            off[k] = -sigma;
        }
    }
    d[n] = sigma;
    (d, off)
}

pub(super) struct Lbfgs {
    pub(super) mem: usize,
    pub(super) s: VecDeque<Vec<f64>>,
    pub(super) y: VecDeque<Vec<f64>>,
    pub(super) sigma: f64,
    /// Cached compact form (W columns, Mid row-major, LU of Mid).
    pub(super) cache: Option<(Vec<Vec<f64>>, Vec<f64>, SmallLu)>,
}

impl Lbfgs {
    pub(super) fn new(mem: usize, sigma: f64) -> Self {
        Self {
            mem,
            s: VecDeque::new(),
            y: VecDeque::new(),
            sigma,
            cache: None,
        }
    }
    pub(super) fn refresh(&mut self) {
        let (w, mid) = self.compact_build();
        let m2 = w.len();
        let flat: Vec<f64> = (0..m2 * m2).map(|i| mid[(i / m2, i % m2)]).collect();
        let lu = SmallLu::new(m2, flat.clone());
        self.cache = Some((w, flat, lu));
    }
    /// W (columns), Mid (row-major) and its LU (B = σM0 − W Mid⁻¹ Wᵀ).
    pub(super) fn compact(&self) -> (&[Vec<f64>], &[f64], Option<&SmallLu>) {
        match &self.cache {
            Some((w, m, lu)) => (w, m, Some(lu)),
            None => (&[], &[], None),
        }
    }
    pub(super) fn compact_build(&self) -> (Vec<Vec<f64>>, Mat<f64>) {
        let m = self.s.len();
        let mut w = Vec::with_capacity(2 * m);
        for s in &self.s {
            w.push(
                m0_apply(s)
                    .iter()
                    .map(|v| self.sigma * v)
                    .collect::<Vec<f64>>(),
            );
        }
        for y in &self.y {
            w.push(y.clone());
        }
        let mut mid = Mat::<f64>::zeros(2 * m, 2 * m);
        let ss: Vec<&[f64]> = self.s.iter().map(|s| s.as_slice()).collect();
        let ys: Vec<&[f64]> = self.y.iter().map(|y| y.as_slice()).collect();
        let n1 = ss.first().map_or(0, |s| s.len());
        if ss.iter().chain(&ys).all(|v| v.len() == n1) {
            // sᵢ·(B0 sₖ) for every i, k and yₖ·sᵢ for k ≤ i as two products over the vectors
            // stored t-major (register-blocked, AVX2 where present): each entry the sum of its
            // `dot` in its order (the same numbers: the products commute)
            let s_t = t_major(&ss, n1);
            let sbs = gram_t_major(&s_t, &t_major(&w[..m], n1), m);
            let ys_g = gram_upper_t_major(&t_major(&ys, n1), &s_t, m);
            for i in 0..m {
                for k in 0..m {
                    mid[(i, k)] = sbs[i * m + k];
                    if i > k {
                        let sy = ys_g[k * m + i];
                        mid[(i, m + k)] = sy;
                        mid[(m + k, i)] = sy;
                    }
                }
                mid[(m + i, m + i)] = -ys_g[i * m + i];
            }
            return (w, mid);
        }
        for i in 0..m {
            // sᵢ·(B0 sₖ) for every k, and sᵢ·yₖ for k ≤ i, several dots side by side (the
            // same numbers as one `dot` each: the products commute, the order of the sum is kept)
            let sbs = dots(&w[..m], &self.s[i]);
            let sy = dots(&ys[..=i], &self.s[i]);
            for k in 0..m {
                mid[(i, k)] = sbs[k];
                if i > k {
                    mid[(i, m + k)] = sy[k];
                    mid[(m + k, i)] = sy[k];
                }
            }
            mid[(m + i, m + i)] = -sy[i];
        }
        (w, mid)
    }
    /// B v.
    pub(super) fn apply(&self, v: &[f64]) -> Vec<f64> {
        let mut out: Vec<f64> = m0_apply(v).iter().map(|x| self.sigma * x).collect();
        let (w, _, lu) = self.compact();
        let Some(lu) = lu else {
            return out;
        };
        let wtv = dots(w, v);
        let sol = lu.solve(&wtv);
        for (i, col) in w.iter().enumerate() {
            let c = sol[i];
            for (o, x) in out.iter_mut().zip(col) {
                *o -= c * x;
            }
        }
        out
    }
    /// Powell-damped update with the pair (s, y).
    pub(super) fn update(&mut self, s: Vec<f64>, mut y: Vec<f64>) {
        let ss = dot(&s, &s);
        if ss <= 0.0 || !ss.is_finite() {
            return;
        }
        let bs = self.apply(&s);
        let sbs = dot(&s, &bs);
        let sy = dot(&s, &y);
        if sy < 0.2 * sbs {
            let th = 0.8 * sbs / (sbs - sy);
            for (yi, bi) in y.iter_mut().zip(&bs) {
                *yi = th * *yi + (1.0 - th) * bi;
            }
        }
        let sy = dot(&s, &y);
        let yhy = dot(&y, &m0_solve(&y));
        if sy <= 1e-14 * ss.sqrt() * dot(&y, &y).sqrt() || !sy.is_finite() {
            return;
        }
        if self.s.len() == self.mem {
            self.s.pop_front();
            self.y.pop_front();
        }
        self.sigma = (yhy / sy).clamp(1e-10, 1e10);
        self.s.push_back(s);
        self.y.push_back(y);
        self.refresh();
    }
}

/// A secant pair (s, y) of length `n1` made of the test function `f`, the `p`-th of a series
/// (unit tests of the memory and of the factors built on it).
#[cfg(test)]
pub(super) fn synthetic_pair(
    n1: usize,
    p: usize,
    f: impl Fn(usize, f64) -> f64,
) -> (Vec<f64>, Vec<f64>) {
    let s: Vec<f64> = (0..n1)
        .map(|i| f(i + 3 * p, 0.31 + 0.1 * p as f64))
        .collect();
    let y: Vec<f64> = (0..n1)
        .map(|i| 1.5 * s[i] + 0.2 * f(i, 0.77 + p as f64))
        .collect();
    (s, y)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The compact form's Mid by the t-major products is the one of a `dot` per entry, bit for
    /// bit.
    #[test]
    fn mid_by_products_matches_the_dots() {
        let n1 = 803;
        let f = |i: usize, a: f64| ((i as f64) * a).sin() * 1e2f64.powf(((i * 7) % 5) as f64 - 2.0);
        let mut lb = Lbfgs::new(12, 0.7);
        for p in 0..14 {
            let (s, y) = synthetic_pair(n1, p, f);
            lb.update(s, y);
            let m = lb.s.len();
            let (w, mid) = lb.compact_build();
            for i in 0..m {
                for k in 0..m {
                    assert_eq!(mid[(i, k)].to_bits(), dot(&w[k], &lb.s[i]).to_bits());
                    let sy = dot(&lb.y[k], &lb.s[i]);
                    if i > k {
                        assert_eq!(mid[(i, m + k)].to_bits(), sy.to_bits());
                        assert_eq!(mid[(m + k, i)].to_bits(), sy.to_bits());
                    }
                    if i == k {
                        assert_eq!(mid[(m + i, m + i)].to_bits(), (-sy).to_bits());
                    }
                }
            }
        }
        assert_eq!(lb.s.len(), 12, "the memory is full and has dropped pairs");
    }
}
