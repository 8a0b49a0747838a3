//! The line search: backtracking Armijo on the barrier function φ_μ from the fraction-to-the-
//! boundary step, the nonlinear slacks kept off their boundary too, with up to two second-order
//! corrections of a trial that violates a nonlinear constraint.
//!
//! The release index j is an integer hidden in the smooth problem (ERRATA 9): a new *earlier*
//! crossing (the first-crossing rule over the whole horizon) makes J jump, and the line search
//! sees such a trial as worse and backtracks.

use super::SolveError;
use super::ipm::{Direction, Optimizer, TAU_MIN};
use super::kkt::Factor;
use super::linalg::SmallLu;
use super::problem::{Point, evaluate_point};
use crate::pitch::ocp::dot;

/// Armijo's sufficient-decrease constant.
const ARMIJO: f64 = 1e-4;
/// At most this many halvings of the step.
const MAX_TRIALS: usize = 40;
/// Second-order corrections per trial.
const MAX_SOC: usize = 2;

impl Optimizer {
    /// Phase 5: the accepted point and its step length α, or `None` (and the last α tried).
    pub(super) fn line_search(
        &mut self,
        dir: &Direction,
    ) -> Result<(Option<Point>, f64), SolveError> {
        let mu = self.mu;
        let tau = TAU_MIN.max(1.0 - mu);
        let phi0 = self.barrier(&self.pt, mu);
        let dx_max = dir.dx.iter().fold(0.0f64, |a, d| a.max(d.abs()));
        let mut alpha = dir.alpha_max;
        let mut accepted = None;
        let mut trials = 0;
        let mut soc_passes = 0;
        for _ in 0..MAX_TRIALS {
            let xt: Vec<f64> = dir
                .x
                .iter()
                .zip(&dir.dx)
                .map(|(a, b)| a + alpha * b)
                .collect();
            trials += 1;
            if let Ok(pt) = evaluate_point(&self.ocp, &xt, false) {
                // fraction to the boundary also for the nonlinear slacks −c, then Armijo
                let ok_c = |p: &Point| {
                    p.c.iter()
                        .zip(&self.pt.c)
                        .all(|(ct, c0)| *ct <= (1.0 - tau) * c0)
                };
                let ok_phi = |p: &Point| {
                    let phi = self.barrier(p, mu);
                    phi.is_finite() && phi <= phi0 + ARMIJO * alpha * dir.slope.min(0.0)
                };
                if ok_c(&pt) && ok_phi(&pt) {
                    accepted = Some(pt);
                    break;
                }
                // second-order correction: remove the curvature error of the violated
                // constraints, J_V d_c = −(c_V(x + αd) − c_V(x) − α J_V d), d_c = −K⁻¹J_Vᵀ λ
                let mut cur = pt;
                for _ in 0..MAX_SOC {
                    let Some(xc) =
                        self.second_order_correction(&dir.factor, &dir.x, &cur, &dir.jdx, alpha)?
                    else {
                        break;
                    };
                    soc_passes += 1;
                    match evaluate_point(&self.ocp, &xc, false) {
                        Ok(p) => {
                            if ok_c(&p) && ok_phi(&p) {
                                accepted = Some(p);
                                break;
                            }
                            cur = p;
                        }
                        Err(_) => break,
                    }
                }
                if accepted.is_some() {
                    break;
                }
            }
            alpha *= 0.5;
            if alpha * dx_max < 1e-13 {
                break;
            }
        }
        self.forward_passes += trials + soc_passes;
        self.line_search_trials = trials + soc_passes;
        Ok((accepted, alpha))
    }

    /// Second-order correction for the trial `trial` = x + αd: the corrected point, if the
    /// correction keeps the linear constraints strictly feasible.
    pub(super) fn second_order_correction(
        &self,
        factor: &Factor,
        x: &[f64],
        trial: &Point,
        jdx: &[f64],
        alpha: f64,
    ) -> Result<Option<Vec<f64>>, SolveError> {
        let n1 = x.len();
        // violated (or too close) constraints, worst first, at most 8
        let mut viol: Vec<(usize, f64)> = trial
            .c
            .iter()
            .zip(&self.pt.c)
            .enumerate()
            .filter(|(_, (ct, c0))| **ct > 0.01 * **c0)
            .map(|(i, (ct, _))| (i, *ct))
            .collect();
        if viol.is_empty() {
            return Ok(None);
        }
        viol.sort_by(|a, b| b.1.total_cmp(&a.1));
        viol.truncate(8);
        let grads: Vec<Vec<f64>> = viol
            .iter()
            .map(|&(i, _)| self.pt.jac.row_dense(i, n1))
            .collect();
        let kg: Vec<Vec<f64>> = grads
            .iter()
            .map(|g| factor.solve(g))
            .collect::<Result<_, _>>()?;
        let m = viol.len();
        let a: Vec<f64> = (0..m * m)
            .map(|ij| dot(&grads[ij / m], &kg[ij % m]))
            .collect();
        // target: the linear prediction c0 + α J d (pulled 1 % inside if that is infeasible)
        let r: Vec<f64> = (0..m)
            .map(|i| {
                let ci = viol[i].0;
                let target = (self.pt.c[ci] + alpha * jdx[ci]).min(0.5 * self.pt.c[ci]);
                trial.c[ci] - target
            })
            .collect();
        let lam = SmallLu::new(m, a).solve(&r);
        let mut xc = trial.x.clone();
        for (j, kgj) in kg.iter().enumerate() {
            let l = lam[j];
            for (xi, v) in xc.iter_mut().zip(kgj) {
                *xi -= l * v;
            }
        }
        if !xc.iter().all(|v| v.is_finite()) {
            return Ok(None);
        }
        if self.lin.slacks(&xc).iter().any(|s| *s <= 0.0) {
            return Ok(None);
        }
        Ok(Some(xc))
    }
}
