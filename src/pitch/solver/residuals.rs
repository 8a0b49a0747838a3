//! The residuals of the barrier problem: the gradient of the Lagrangian, the scaled KKT error
//! (stationarity in the Clarke sense at a kink of the release interpolation), and the barrier
//! function the line search decreases.
//!
//! Convergence: the optima often sit on kinks of the discrete problem (the release exactly on a
//! grid point, β → 0/1: for fixed torques J is a smooth function of the release state along the
//! polyline Θ_0, Θ_1, ..., so its maximum over t_r tends to a vertex), where only one-sided
//! gradients exist and the smooth KKT error stalls at the jump (0.05–0.25 m/Nm against
//! ‖∇_η J‖∞ ≈ 0.85). Stationarity is therefore measured in the Clarke sense by sampling the
//! gradient of the neighbouring segment at the same torques (see [`Optimizer::kkt_error`]);
//! converged means stationarity ≤ `tolerance` (1e-2) and complementarity and μ ≤
//! `complementarity_tolerance` (1e-5). An objective stall is reported as a stop, not as
//! convergence.

use super::ipm::Optimizer;
use super::problem::Point;
use super::release::KINK_RADIUS;
use crate::pitch::ocp::grad_eta_from_grad_tau;

impl Optimizer {
    /// Scaled KKT error of the barrier problem for barrier parameter `mu` (IPOPT's scaled
    /// stationarity and complementarity, stationarity in the η-metric).
    ///
    /// The release index j makes J and the Lᵖ norms piecewise smooth: continuous, with a kink
    /// in the derivative where t_r crosses a grid point (the interpolation (28) changes
    /// segment). Optima tend to sit exactly on such a kink (β → 0 / 1), where no single gradient
    /// vanishes and the smooth KKT error stalls at the size of the jump. There stationarity is
    /// Clarke stationarity: 0 must lie in the convex hull of the one-sided gradients. The two
    /// one-sided gradients are sampled by the current iterate and the latest one on the other
    /// side of the kink (within `KINK_RADIUS`), and the stationarity error is the smallest
    /// over their convex combinations (gradient sampling, Burke–Lewis–Overton). Away from a
    /// kink this is the ordinary smooth error.
    pub(super) fn kkt_error(&self, mu: f64) -> f64 {
        let (stat, comp) = self.kkt_parts(mu);
        stat.max(comp)
    }

    /// (stationarity, complementarity) of [`Optimizer::kkt_error`], both scaled.
    pub(super) fn kkt_parts(&self, mu: f64) -> (f64, f64) {
        let x = &self.pt.x;
        let n = self.ocp.n;
        let s_lin = self.lin.slacks(x);
        let mut gl = self.grad_lagrangian(&self.pt, &self.z_n, true);
        if let Some(o) = &self.other_side {
            let close = o.x.iter().zip(x).all(|(a, b)| (a - b).abs() <= KINK_RADIUS);
            if close && o.release.0.abs_diff(self.pt.release.0) == 1 {
                let go = self.grad_lagrangian(o, &self.z_n, true);
                let err = |t: f64| {
                    let g: Vec<f64> = gl
                        .iter()
                        .zip(&go)
                        .map(|(a, b)| t * a + (1.0 - t) * b)
                        .collect();
                    let ge = grad_eta_from_grad_tau(&g[..n]);
                    ge.iter().fold(g[n].abs(), |a, v| a.max(v.abs()))
                };
                // the error is convex in the weight: golden-section search on [0, 1]
                let (mut a, mut b) = (0.0f64, 1.0f64);
                let r = 0.5 * (5f64.sqrt() - 1.0);
                for _ in 0..40 {
                    let c = b - r * (b - a);
                    let d = a + r * (b - a);
                    if err(c) <= err(d) {
                        b = d;
                    } else {
                        a = c;
                    }
                }
                let t = 0.5 * (a + b);
                if err(t) < err(1.0) {
                    gl = gl
                        .iter()
                        .zip(&go)
                        .map(|(a, b)| t * a + (1.0 - t) * b)
                        .collect();
                }
            }
        }
        // IPOPT's scaling s_d of the stationarity and complementarity (s_max = 100)
        let zsum: f64 = self.z_lin.iter().chain(&self.z_n).map(|z| z.abs()).sum();
        let mtot = (self.lin.len() + self.z_n.len()) as f64;
        let sd = (zsum / mtot).max(100.0) / 100.0;
        // stationarity measured in the η-coordinates of (25) (∇_η = Aᵀ∇_τ), the metric of B0
        let ge = grad_eta_from_grad_tau(&gl[..n]);
        let stat = ge.iter().fold(gl[n].abs(), |a, g| a.max(g.abs())) / sd;
        let mut comp = 0.0f64;
        for (si, zi) in s_lin.iter().zip(&self.z_lin) {
            comp = comp.max((si * zi - mu).abs());
        }
        for (c, z) in self.pt.c.iter().zip(&self.z_n) {
            comp = comp.max((-c * z - mu).abs());
        }
        (stat, comp / sd)
    }

    /// ∇f − Σ z ∇s (with `linear`, the linear constraints' duals included).
    pub(super) fn grad_lagrangian(&self, pt: &Point, z_n: &[f64], linear: bool) -> Vec<f64> {
        let mut g = pt.grad_f.clone();
        pt.jac.mul_t_add(z_n, &mut g); // −Σ z ∇(−c) = + Jᵀ z
        if linear {
            self.lin.sub_transpose(&self.z_lin, &mut g);
        }
        g
    }

    /// The barrier function φ_μ = f − μ Σ log s_i (+∞ outside the domain).
    pub(super) fn barrier(&self, pt: &Point, mu: f64) -> f64 {
        let mut b = pt.f;
        for s in &self.lin.slacks(&pt.x) {
            if *s <= 0.0 {
                return f64::INFINITY;
            }
            b -= mu * s.ln();
        }
        for c in &pt.c {
            if *c >= 0.0 {
                return f64::INFINITY;
            }
            b -= mu * (-c).ln();
        }
        b
    }
}
