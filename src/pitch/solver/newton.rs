//! The truncated-Newton step (Lᵖ mode): preconditioned conjugate gradients on the barrier
//! Newton system with exact Hessian–vector products, the L-BFGS Newton matrix as the
//! preconditioner.
//!
//! Why the steps are expensive (measured 2026-12-24, row 1 from the start (46)): in the last
//! barrier stage (μ = 1.8e-6) CG reaches its cap of 20 products with the preconditioned
//! residual *not* reduced (0.35–3 of its start); the Ritz values of P⁻¹K (from the CG
//! coefficients) span 1e-4…16, the product is symmetric to 1e-8, so the system is nearly
//! singular in some directions, not the product wrong. The long direction (‖dx‖ 30–270 against
//! 1–3 for the L-BFGS step) is cut to α ≈ 0.02–0.07 by the fraction to the boundary of the rate
//! bounds (26) before the release. Tried and rejected, judged on perturbed chains of
//! `examples/pitch_robustness.rs` (rows below issue 13's floor or unconverged): as shipped 1 of
//! 7 unperturbed and 32 of 91 over 13 chains (δ 1e-12…3e-6); stopping CG when its iterate
//! leaves the fraction-to-the-boundary region (at α < 1, 0.5, 0.2: 3–7 of 7 per chain, 3
//! chains, iterations ×2–4); CG tolerance 0.3 (4–6 of 7); a CG cap of 40 (32 of 91, 13 %
//! more iterations of more products each) or 12 (45 of 91); Morales–Nocedal automatic
//! preconditioning, the CG pairs (p, ∇²L p) added to the L-BFGS memory (2 per step: 3–6 of 7;
//! 4: 7 of 7, row 1 unconverged); the torques after the release left out of the CG system (41
//! of 91, 5 % more iterations); μ updates θ_μ = 1.2, or μ/10 without the power, μ0 = 0.01 (0–5 of 7).

#![allow(clippy::needless_range_loop)] // index loops mirror the equations

use super::SolveError;
use super::ipm::Optimizer;
use super::kkt::{Factor, tridiag_parts};
use super::problem::lagrangian_gradient;
use crate::pitch::ocp::{Mode, dot};

pub(super) const CG_REL_TOL: f64 = 0.1; // truncated Newton: relative (preconditioned) residual

impl Optimizer {
    /// The CG iterations a truncated-Newton step may take in this mode (0: plain L-BFGS steps).
    pub(super) fn cg_cap(&self) -> usize {
        match self.ocp.mode {
            Mode::Lp => self.opts.newton_cg_iterations,
            Mode::Exact => self.opts.exact_newton_cg_iterations,
        }
    }

    /// Truncated Newton: solve K dx = rhs with K = ∇²L + Σ-terms by preconditioned CG, ∇²L v
    /// by a forward difference of the adjoint gradient of the Lagrangian (one forward and one
    /// adjoint pass per product), the L-BFGS Newton matrix as preconditioner. Stops at
    /// negative curvature or when the preconditioned residual fell by `CG_REL_TOL`; from the
    /// zero start every CG iterate is a descent direction of φ_μ, and with no CG progress the
    /// L-BFGS step is returned.
    pub(super) fn newton_cg(
        &mut self,
        pre: &Factor,
        rhs: &[f64],
        sig_box: &[f64],
        sig_rate: &[f64],
        sig_n: &[f64],
    ) -> Result<Vec<f64>, SolveError> {
        let n1 = rhs.len();
        let (td, toff) = tridiag_parts(0.0, sig_box, sig_rate);
        let g0 = self.grad_lagrangian(&self.pt, &self.z_n, false);
        let x0 = self.pt.x.clone();
        let j0 = self.pt.release.0;
        let kv = |me: &mut Self, v: &[f64]| -> Option<Vec<f64>> {
            let vmax = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            if vmax == 0.0 || !vmax.is_finite() {
                return None;
            }
            // perturb the torques by at most 1e-5 Nm (x_r by 1e-5 m)
            let eps = 1e-5 / vmax;
            let xt: Vec<f64> = x0.iter().zip(v).map(|(a, b)| a + eps * b).collect();
            me.forward_passes += 1;
            me.adjoint_passes += 1;
            // ∇L at the perturbed point: one adjoint sweep of the Lagrangian's combined seed
            let (g1, j1) = lagrangian_gradient(&me.ocp, &xt, &me.z_n).ok()?;
            if j1 != j0 {
                return None; // the release index moved: the derivative kinks there
            }
            let mut out: Vec<f64> = g1.iter().zip(&g0).map(|(a, b)| (a - b) / eps).collect();
            // barrier terms of the linear constraints (tridiagonal) and of the nonlinear ones
            let nt = n1 - 1;
            tridiag_mul_add(&td[..nt], &toff[..nt], &v[..nt], &mut out[..nt]);
            out[nt] += td[nt] * v[nt];
            let jv: Vec<f64> = me
                .pt
                .jac
                .mul(v)
                .iter()
                .zip(sig_n)
                .map(|(a, s)| a * s)
                .collect();
            me.pt.jac.mul_t_add(&jv, &mut out);
            Some(out)
        };
        let mut x = vec![0.0; n1];
        let mut r = rhs.to_vec();
        let mut z = pre.solve(&r)?;
        let z0 = z.clone();
        let mut p = z.clone();
        let mut rz = dot(&r, &z);
        let rz0 = rz;
        let mut moved = false;
        for _ in 0..self.cg_cap() {
            let Some(kp) = kv(self, &p) else { break };
            let pkp = dot(&p, &kp);
            if pkp <= 0.0 || !pkp.is_finite() {
                break; // negative curvature: keep the last iterate
            }
            let a = rz / pkp;
            for i in 0..n1 {
                x[i] += a * p[i];
                r[i] -= a * kp[i];
            }
            moved = true;
            z = pre.solve(&r)?;
            let rz1 = dot(&r, &z);
            if rz1 <= CG_REL_TOL * CG_REL_TOL * rz0 {
                break;
            }
            let b = rz1 / rz;
            rz = rz1;
            for i in 0..n1 {
                p[i] = z[i] + b * p[i];
            }
        }
        Ok(if moved { x } else { z0 })
    }
}

/// out += T v for the tridiagonal T (diagonal `d`, off-diagonal `e`, e[k] couples k − 1 and
/// k): per entry d_k v_k + e_k v_{k−1} + e_{k+1} v_{k+1} in that order; the interior without
/// branches, so that it vectorises.
fn tridiag_mul_add(d: &[f64], e: &[f64], v: &[f64], out: &mut [f64]) {
    let n = d.len();
    if n == 0 {
        return;
    }
    if n == 1 {
        out[0] += d[0] * v[0];
        return;
    }
    out[0] += d[0] * v[0] + e[1] * v[1];
    for k in 1..n - 1 {
        out[k] += d[k] * v[k] + e[k] * v[k - 1] + e[k + 1] * v[k + 1];
    }
    out[n - 1] += d[n - 1] * v[n - 1] + e[n - 1] * v[n - 2];
}

#[cfg(test)]
mod tests {
    use super::tridiag_mul_add;

    /// The branch-free product is the entry-by-entry loop with its branches, bit for bit.
    #[test]
    fn tridiag_mul_add_matches_the_loop() {
        let f = |i: usize, a: f64| ((i as f64) * a).sin() * 1e3f64.powf(((i * 7) % 5) as f64 - 2.0);
        for n in [0, 1, 2, 3, 800] {
            let d: Vec<f64> = (0..n).map(|i| f(i, 0.3)).collect();
            let e: Vec<f64> = (0..n).map(|i| f(i, 0.7)).collect();
            let v: Vec<f64> = (0..n).map(|i| f(i, 1.1)).collect();
            let base: Vec<f64> = (0..n).map(|i| f(i, 0.2)).collect();
            let mut want = base.clone();
            for k in 0..n {
                let mut t = d[k] * v[k];
                if k > 0 {
                    t += e[k] * v[k - 1];
                }
                if k + 1 < n {
                    t += e[k + 1] * v[k + 1];
                }
                want[k] += t;
            }
            let mut got = base;
            tridiag_mul_add(&d, &e, &v, &mut got);
            assert!(
                got.iter()
                    .zip(&want)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "n {n}"
            );
        }
    }
}
