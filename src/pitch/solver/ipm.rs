//! The interior-point iteration: the state machine [`Optimizer`] and its main loop
//! [`Optimizer::step`], one phase per call (the layout of clarabel's `solver.rs`):
//!
//! 1. budgets — cancelled, wall clock, iteration cap ([`Optimizer::check_budget`]);
//! 2. barrier update — monotone Fiacco–McCormick: μ ← max(min(μ/5, μ^1.5), μ_min) while the
//!    barrier problem is solved to κ_ε μ ([`Optimizer::update_barrier`]);
//! 3. termination — scaled KKT error at μ = 0 (residuals.rs), and for a pinned release the
//!    return to the free problem where the Clarke test decides ([`Optimizer::check_termination`]);
//! 4. Newton system — (B + Σ_i (z_i/s_i) ∇s_i ∇s_iᵀ) dx = −∇φ_μ, with B the L-BFGS matrix
//!    (lbfgs.rs) factored by kkt.rs, or truncated Newton on the exact Hessian (newton.rs); the
//!    dual step dz = μ/s − z − (z/s) ds from the linearised complementarity; fraction to the
//!    boundary on the linear slacks and on z ([`Optimizer::direction`]);
//! 5. line search — backtracking Armijo on φ_μ with second-order corrections, keeping c < 0
//!    (line_search.rs);
//! 6. accept — the new point with its gradients, the dual step (one update for both families),
//!    the quasi-Newton pair, the kink sample, pinning, the stall test ([`Optimizer::accept`]).

use super::kkt::{EXACT_ROW_KEEP, Factor, factor_lowrank, factor_structured};
use super::lbfgs::Lbfgs;
use super::problem::{LinearBounds, Point, with_gradients};
use super::release::PIN_WINDOW;
use super::report::simulate_tau;
use super::{Controls, Progress, Solution, SolveError, SolveOptions, SolverEvent, StepStatus};
use crate::pitch::ocp::{Mode, Ocp, dot, eta_from_tau};
use std::collections::VecDeque;
use std::time::Instant;

/// The interior-point state machine: call [`Optimizer::step`] until it stops.
pub struct Optimizer {
    pub(super) ocp: Ocp,
    pub(super) opts: SolveOptions,
    /// The current iterate.
    pub(super) pt: Point,
    /// The linear constraints (26), (45) and their duals.
    pub(super) lin: LinearBounds,
    pub(super) z_lin: Vec<f64>,
    /// Duals of the nonlinear constraints c(x) ≤ 0.
    pub(super) z_n: Vec<f64>,
    /// Barrier parameter μ.
    pub(super) mu: f64,
    pub(super) lbfgs: Lbfgs,
    pub(super) iteration: usize,
    pub(super) forward_passes: usize,
    pub(super) adjoint_passes: usize,
    pub(super) last_step: f64,
    pub(super) kkt: f64,
    pub(super) converged: bool,
    pub(super) started: Instant,
    pub(super) controls: Controls,
    pub(super) done: Option<StepStatus>,
    /// Failed line searches in a row.
    pub(super) stall: usize,
    /// J of the accepted iterates (objective-stall test).
    pub(super) history: Vec<f64>,
    pub(super) stop_reason: String,
    /// The latest iterate on the other side of a release-index change (j ± 1), for the
    /// nonsmooth stationarity test at a kink (see [`Optimizer::kkt_error`]).
    pub(super) other_side: Option<Point>,
    /// Plain L-BFGS steps (no truncated Newton) up to this iteration, after a failed line
    /// search.
    pub(super) cg_off_until: usize,
    /// Last scaled stationarity and complementarity errors (μ = 0).
    pub(super) kkt_stat: f64,
    pub(super) kkt_comp: f64,
    /// Grid points the release has been pinned to so far (see [`Optimizer::try_pin`]).
    pub(super) pins_tried: Vec<usize>,
    /// Release index j of the last accepted iterates (zig-zag detection for pinning).
    pub(super) j_history: VecDeque<usize>,
    /// The event of the current iteration, and one that happened between iterations (it is
    /// reported with the next one).
    pub(super) event: Option<SolverEvent>,
    pub(super) pending_event: Option<SolverEvent>,
    /// Trial points of the current iteration's line search.
    pub(super) line_search_trials: usize,
}

/// Barrier problem tolerance factor (IPOPT's κ_ε).
const KAPPA_EPS: f64 = 10.0;
/// Fraction to the boundary: τ = max(τ_min, 1 − μ) (IPOPT's τ_min).
pub(super) const TAU_MIN: f64 = 0.99;
/// The duals stay within [μ/(κ s), κ μ/s]: κ = 1e10 for the linear constraints (IPOPT's
/// κ_Σ), 10 for the few nonlinear ones (kept close to the central path, otherwise a lagging
/// dual lets the iterate hug c = 0 and the line search stalls).
const KAPPA_LIN: f64 = 1e10;
const KAPPA_N: f64 = 10.0;
/// The smallest dual after a step.
const Z_MIN: f64 = 1e-20;

/// What one iteration moves along: the Newton step and the matching dual steps.
pub(super) struct Direction {
    /// The iterate the step starts from.
    pub(super) x: Vec<f64>,
    pub(super) dx: Vec<f64>,
    pub(super) dz_lin: Vec<f64>,
    pub(super) dz_n: Vec<f64>,
    /// J dx of the nonlinear constraints (the linear prediction of c along the step).
    pub(super) jdx: Vec<f64>,
    /// ∇φ_μ · dx.
    pub(super) slope: f64,
    /// Largest steps that keep the linear slacks and the duals positive (fraction to the
    /// boundary).
    pub(super) alpha_max: f64,
    pub(super) alpha_z: f64,
    /// The factored Newton matrix (for second-order corrections).
    pub(super) factor: Factor,
}

impl Optimizer {
    pub fn controls(&self) -> &Controls {
        &self.controls
    }

    pub fn progress(&self) -> Progress {
        Progress {
            iteration: self.iteration,
            objective: self.pt.f,
            distance_m: -self.pt.f,
            constraint_violation: self.pt.c.iter().fold(0.0f64, |a, c| a.max(*c)),
            step_size: self.last_step,
            forward_passes: self.forward_passes,
            adjoint_passes: self.adjoint_passes,
            mu: self.mu,
            kkt_error: self.kkt,
            // numbered by the solve that makes the runs (policy.rs)
            run: 0,
            release_step: self.pt.release.0,
            release_beta: self.pt.release.1,
            line_search_trials: self.line_search_trials,
            event: self.event,
        }
    }

    /// The current iterate simulated, with margins and warnings.
    pub fn solution(&self) -> Solution {
        let n = self.ocp.n;
        // the iterate's own torques (no η round trip), exactly as the optimiser evaluated them
        let mut s = simulate_tau(&self.ocp, &self.pt.x[..n], self.pt.x[n], &self.controls)
            .unwrap_or_else(|e| Solution::unevaluable(&self.controls, e.to_string()));
        s.iterations = self.iteration;
        s.converged = self.converged;
        s.stop_reason = self.stop_reason.clone();
        s.forward_passes = self.forward_passes;
        s.adjoint_passes = self.adjoint_passes;
        s
    }

    /// One outer iteration of the interior-point method (see the module docs for the phases).
    pub fn step(&mut self) -> Result<StepStatus, SolveError> {
        if let Some(s) = self.check_budget() {
            return Ok(s);
        }
        self.update_barrier();
        if let Some(s) = self.check_termination() {
            return Ok(s);
        }
        self.iteration += 1;
        self.event = self.pending_event.take();
        let pinned = self.ocp.pin_release.is_some();
        // a Newton system that gives a non-finite step (a degenerate quasi-Newton memory) is
        // a failed step like a failed line search, not the end of the run: the memory is reset
        let searched = self
            .direction()
            .and_then(|dir| Ok((self.line_search(&dir)?, dir)));
        let status = match searched {
            Ok(((Some(pt), alpha), dir)) => self.accept(pt, &dir, alpha, pinned)?,
            Ok(((None, _), _)) => self.no_acceptable_step(pinned, "line search failed"),
            Err(SolveError::Numerical(why)) => self.no_acceptable_step(pinned, &why),
            Err(e) => return Err(e),
        };
        if let Some(e) = self.pending_event.take() {
            self.event = Some(e);
        }
        Ok(status)
    }

    /// Phase 1: stopped already, cancelled, out of wall clock or of iterations.
    fn check_budget(&mut self) -> Option<StepStatus> {
        if let Some(s) = &self.done {
            return Some(s.clone());
        }
        if self.opts.cancelled() {
            return Some(self.finish(StepStatus::Stopped("cancelled".into())));
        }
        if let Some(lim) = self.opts.wall_clock_limit_s
            && match self.opts.deadline {
                Some(end) => Instant::now() >= end,
                None => self.started.elapsed().as_secs_f64() > lim,
            }
        {
            return Some(self.finish(StepStatus::Stopped(format!(
                "wall-clock limit {lim} s reached"
            ))));
        }
        if self.iteration >= self.opts.max_iterations {
            return Some(self.finish(StepStatus::Stopped(format!(
                "iteration cap {} reached",
                self.opts.max_iterations
            ))));
        }
        None
    }

    /// Phase 2: monotone Fiacco–McCormick barrier update. The barrier problem counts as solved
    /// when its complementarity is within κ_ε μ and its stationarity within max(κ_ε μ, tol);
    /// then μ ← max(min(μ/5, μ^1.5), tol_c/10) (IPOPT's κ_μ = 0.2, θ_μ = 1.5).
    fn update_barrier(&mut self) {
        let tol = self.opts.tolerance;
        let ctol = self.opts.complementarity_tolerance;
        let mut guard = 0;
        loop {
            let (st, cp) = self.kkt_parts(self.mu);
            if !(st <= (KAPPA_EPS * self.mu).max(tol) && cp <= KAPPA_EPS * self.mu) || guard >= 20 {
                break;
            }
            if self.mu <= ctol / 10.0 + 1e-300 {
                break;
            }
            self.mu = (0.2 * self.mu).min(self.mu.powf(1.5)).max(ctol / 10.0);
            guard += 1;
        }
    }

    /// Phase 3: converged? For a pinned release whose problem is solved: back to the free
    /// problem at the same point, where the Clarke test decides (both one-sided gradients if β
    /// sits at 0 or 1), else the neighbouring segment is pinned (a step without an iteration).
    fn check_termination(&mut self) -> Option<StepStatus> {
        let (st, cp) = self.kkt_parts(0.0);
        self.kkt = st.max(cp);
        self.kkt_stat = st;
        self.kkt_comp = cp;
        if !self.within_tolerances() {
            return None;
        }
        if self.ocp.pin_release.is_none() {
            self.converged = true;
            return Some(self.finish(StepStatus::Converged));
        }
        if self.unpin() {
            let (st, cp) = self.kkt_parts(0.0);
            if let Some(SolverEvent::Unpinned {
                stationarity,
                complementarity,
                ..
            }) = &mut self.pending_event
            {
                *stationarity = st;
                *complementarity = cp;
            }
            self.kkt = st.max(cp);
            self.kkt_stat = st;
            self.kkt_comp = cp;
            if self.within_tolerances() {
                self.converged = true;
                return Some(self.finish(StepStatus::Converged));
            }
            // not optimal on this grid point: both one-sided slopes in x_r agree on a
            // direction, so the release belongs on the neighbouring segment
            if self.pin_neighbour() {
                return Some(StepStatus::Continue);
            }
        }
        None
    }

    /// Phase 4: the Newton step of the barrier problem and the dual steps, with the largest
    /// primal and dual step lengths that keep the slacks and the duals positive.
    fn direction(&mut self) -> Result<Direction, SolveError> {
        let mu = self.mu;
        let x = self.pt.x.clone();
        let s_lin = self.lin.slacks(&x);
        let s_n: Vec<f64> = self.pt.c.iter().map(|c| -c).collect();
        // ∇φ_μ = ∇f − Σ (μ/s_i) ∇s_i
        let mut gphi = self.pt.grad_f.clone();
        let w_lin: Vec<f64> = s_lin.iter().map(|s| mu / s).collect();
        self.lin.sub_transpose(&w_lin, &mut gphi);
        let w_n: Vec<f64> = s_n.iter().map(|s| mu / s).collect();
        self.pt.jac.mul_t_add(&w_n, &mut gphi);
        // Σ = z/s: the linear part folds into a tridiagonal matrix
        let (sig_box, sig_rate) = self.lin.sigma(&self.z_lin, &s_lin);
        let sig_n: Vec<f64> = self.z_n.iter().zip(&s_n).map(|(z, s)| z / s).collect();
        let rhs: Vec<f64> = gphi.iter().map(|g| -g).collect();
        let factor = match self.ocp.mode {
            Mode::Lp => factor_lowrank(&self.lbfgs, &sig_box, &sig_rate, &self.pt.jac, &sig_n)?,
            Mode::Exact => factor_structured(
                &self.lbfgs,
                &sig_box,
                &sig_rate,
                &self.pt.jac,
                &sig_n,
                EXACT_ROW_KEEP,
            )?,
        };
        // truncated Newton in both modes. Exact mode's Hessian–vector product takes the
        // Lagrangian's gradient by one adjoint sweep of the pointwise constraints' combined seed
        // (`problem::lagrangian_gradient`); with the pointwise Jacobian rebuilt per product it cost
        // more than it saved (7.8 s vs 4.7 s for row 1), and without truncated Newton Q_max 7–9
        // of `pitch table --exact` stalled (stationarity ~9 at μ = 1e-4)
        let use_cg = self.cg_cap() > 0;
        let dx = if use_cg && self.iteration > self.cg_off_until {
            self.newton_cg(&factor, &rhs, &sig_box, &sig_rate, &sig_n)?
        } else {
            factor.solve(&rhs)?
        };
        let slope = dot(&gphi, &dx);
        // dz = μ/s − z − (z/s) ds from the linearised complementarity s z = μ
        let jdx = self.pt.jac.mul(&dx);
        let ds_lin = self.lin.apply(&dx);
        let ds_n: Vec<f64> = jdx.iter().map(|v| -v).collect();
        let dz_lin = dual_direction(&s_lin, &self.z_lin, &ds_lin, mu);
        let dz_n = dual_direction(&s_n, &self.z_n, &ds_n, mu);
        let tau = TAU_MIN.max(1.0 - mu);
        let alpha_max = fraction_to_boundary(&s_lin, &ds_lin, tau);
        let alpha_z = fraction_to_boundary(&self.z_lin, &dz_lin, tau)
            .min(fraction_to_boundary(&self.z_n, &dz_n, tau));
        Ok(Direction {
            x,
            dx,
            dz_lin,
            dz_n,
            jdx,
            slope,
            alpha_max,
            alpha_z,
            factor,
        })
    }

    /// Phase 6: continue from the accepted point `trial` = x + α dx.
    fn accept(
        &mut self,
        trial: Point,
        dir: &Direction,
        alpha: f64,
        pinned: bool,
    ) -> Result<StepStatus, SolveError> {
        self.stall = 0;
        let n = self.ocp.n;
        let xt = trial.x.clone();
        self.adjoint_passes += 1;
        // the trial's own forward pass, with the adjoint
        let newpt = with_gradients(&self.ocp, trial)
            .map_err(|e| SolveError::Numerical(format!("accepted point lost: {e}")))?;
        self.step_duals(dir, &xt, &newpt);
        // quasi-Newton update on the nonlinear part of the Lagrangian
        let g_old = self.grad_lagrangian(&self.pt, &self.z_n, false);
        let g_new = self.grad_lagrangian(&newpt, &self.z_n, false);
        let s: Vec<f64> = xt.iter().zip(&dir.x).map(|(a, b)| a - b).collect();
        let y: Vec<f64> = g_new.iter().zip(&g_old).map(|(a, b)| a - b).collect();
        self.lbfgs.update(s, y);
        self.last_step = alpha;
        self.pt = newpt;
        self.other_side = self.kink_sample();
        self.controls = Controls {
            eta: eta_from_tau(self.ocp.tau0, &self.pt.x[..n]),
            x_r_m: self.pt.x[n],
        };
        let (st, cp) = self.kkt_parts(0.0);
        self.kkt = st.max(cp);
        self.kkt_stat = st;
        self.kkt_comp = cp;
        self.history.push(self.pt.f);
        if !pinned {
            self.j_history.push_back(self.pt.release.0);
            if self.j_history.len() > PIN_WINDOW {
                self.j_history.pop_front();
            }
            self.try_pin();
        }
        // objective stall: reported as a stop, not as convergence
        if self.objective_stalled() {
            if pinned && self.unpin() {
                self.history.clear();
                return Ok(StepStatus::Continue);
            }
            return Ok(self.finish(StepStatus::Stopped(format!(
                "objective stalled: changed by less than {}·(1+|J|) over {} iterations \
                 (stationarity {:.1e}, complementarity {:.1e}, μ {:.1e}: not converged)",
                self.opts.ftol, self.opts.ftol_window, st, cp, self.mu
            ))));
        }
        Ok(StepStatus::Continue)
    }

    /// The last stationarity and complementarity errors and μ within their tolerances (the
    /// convergence test of [`Optimizer::check_termination`], for the problem the iterate is in).
    fn within_tolerances(&self) -> bool {
        let ctol = self.opts.complementarity_tolerance;
        self.kkt_stat <= self.opts.tolerance && self.kkt_comp <= ctol && self.mu <= ctol
    }

    /// The objective-stall test: J changed by less than `ftol`·(1 + |J|) over the last
    /// `ftol_window` iterates, and the iterate does not pass the convergence test with the
    /// release free (such an iterate is left to [`Optimizer::check_termination`], which
    /// reports it converged at the next step).
    pub(super) fn objective_stalled(&self) -> bool {
        let w = self.opts.ftol_window;
        if w == 0 || self.history.len() <= w {
            return false;
        }
        let old = self.history[self.history.len() - 1 - w];
        if (old - self.pt.f).abs() >= self.opts.ftol * (1.0 + self.pt.f.abs()) {
            return false;
        }
        !(self.ocp.pin_release.is_none() && self.within_tolerances())
    }

    /// The dual step z ← max(z + α_z dz, Z_MIN), then z kept within [μ/(κ s), κ μ/s] at the
    /// new point (IPOPT's safeguard), for both families of constraints.
    fn step_duals(&mut self, dir: &Direction, xt: &[f64], newpt: &Point) {
        let mu = self.mu;
        let s_lin = self.lin.slacks(xt);
        let s_n: Vec<f64> = newpt.c.iter().map(|c| -c).collect();
        for (z, dz, s, kappa) in [
            (&mut self.z_lin, &dir.dz_lin, &s_lin, KAPPA_LIN),
            (&mut self.z_n, &dir.dz_n, &s_n, KAPPA_N),
        ] {
            for ((zi, di), si) in z.iter_mut().zip(dz).zip(s) {
                *zi = (*zi + dir.alpha_z * di).max(Z_MIN);
                *zi = zi.clamp(mu / (kappa * si), kappa * mu / si);
            }
        }
    }

    /// No acceptable step. A pinned problem that hit an edge (an earlier crossing, ...) goes
    /// back to the free problem; otherwise restart the quasi-Newton model and take a few plain
    /// L-BFGS steps, at most twice in a row, then give up.
    fn no_acceptable_step(&mut self, pinned: bool, cause: &str) -> StepStatus {
        self.last_step = 0.0;
        if pinned && self.unpin() {
            return StepStatus::Continue;
        }
        self.stall += 1;
        if self.stall >= 3 {
            return self.finish(StepStatus::Stopped(format!(
                "{cause}: no further progress possible from this point"
            )));
        }
        self.event = Some(SolverEvent::LineSearchFailed { stalls: self.stall });
        self.lbfgs = Lbfgs::new(self.opts.memory.max(1), self.lbfgs.sigma * 10.0);
        // the truncated-Newton model may be what failed (a kink inside the difference step)
        self.cg_off_until = self.iteration + 5;
        // on a kink the step from one side's gradient may be useless while the other side's is
        // not: continue from the other side's sample (same torques, the release line a hair
        // across the grid point)
        if let Some(o) = self.other_side.take()
            && o.c.iter().all(|c| *c < 0.0)
        {
            self.other_side = Some(std::mem::replace(&mut self.pt, o));
        }
        StepStatus::Continue
    }

    pub(super) fn finish(&mut self, s: StepStatus) -> StepStatus {
        self.stop_reason = match &s {
            StepStatus::Converged => format!(
                "converged: stationarity {:.1e} ≤ {:.0e}, complementarity {:.1e} ≤ {:.0e}, μ {:.1e}",
                self.kkt_stat,
                self.opts.tolerance,
                self.kkt_comp,
                self.opts.complementarity_tolerance,
                self.mu
            ),
            StepStatus::Stopped(r) => r.clone(),
            StepStatus::Continue => String::new(),
        };
        self.done = Some(s.clone());
        s
    }

    /// Objective value (J, m) of the current iterate.
    pub fn objective(&self) -> f64 {
        self.pt.f
    }

    /// Release grid index and weight of the current iterate.
    pub fn release(&self) -> (usize, f64, f64) {
        self.pt.release
    }
}

/// dz = μ/s − z − (z/s) ds: the dual step from the linearised complementarity s z = μ.
fn dual_direction(s: &[f64], z: &[f64], ds: &[f64], mu: f64) -> Vec<f64> {
    (0..s.len())
        .map(|i| mu / s[i] - z[i] - z[i] / s[i] * ds[i])
        .collect()
}

/// The largest α ≤ 1 with v + α dv ≥ (1 − τ) v (fraction to the boundary).
fn fraction_to_boundary(v: &[f64], dv: &[f64], tau: f64) -> f64 {
    let mut a = 1.0f64;
    for (&vi, &d) in v.iter().zip(dv) {
        if d < 0.0 {
            a = a.min(-tau * vi / d);
        }
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pitch::PitcherProfile;

    /// An optimiser for the DLR profile at the start (46), one run.
    fn at_paper_start() -> Optimizer {
        let p = PitcherProfile::load(&crate::profile::resolve("dlr-pitcher", "pitchers")).unwrap();
        let opts = SolveOptions {
            multistart: false,
            ..SolveOptions::default()
        };
        Optimizer::new(&p, &p.limits, None, opts).unwrap()
    }

    /// A Newton system that gives a non-finite step (here a poisoned quasi-Newton memory) is a
    /// failed step: the memory is reset and the run goes on from the same point, instead of the
    /// run, and a whole table, ending in a numerical error.
    #[test]
    fn a_non_finite_newton_step_resets_the_memory_and_the_run_goes_on() {
        let mut opt = at_paper_start();
        for _ in 0..3 {
            assert_eq!(opt.step().unwrap(), StepStatus::Continue);
        }
        let n1 = opt.pt.x.len();
        opt.lbfgs.s.push_back(vec![f64::NAN; n1]);
        opt.lbfgs.y.push_back(vec![1.0; n1]);
        opt.lbfgs.refresh();
        assert!(
            opt.direction().is_err(),
            "the poisoned memory gives no step"
        );
        let f = opt.pt.f;
        assert_eq!(opt.step().unwrap(), StepStatus::Continue);
        assert_eq!(
            opt.progress().event,
            Some(SolverEvent::LineSearchFailed { stalls: 1 })
        );
        assert_eq!(opt.pt.f, f, "no step was taken");
        assert!(opt.lbfgs.s.is_empty(), "the memory was reset");
        for _ in 0..5 {
            assert_eq!(opt.step().unwrap(), StepStatus::Continue);
        }
        assert!(opt.pt.f < f, "the run went on: J {} → {}", f, opt.pt.f);
    }

    /// An iterate that passes the convergence test on the iteration the objective-stall window
    /// runs out is not a stall (the next step reports it converged); one that does not is.
    #[test]
    fn a_converged_point_is_not_an_objective_stall() {
        let mut opt = at_paper_start();
        let (tol, ctol) = (opt.opts.tolerance, opt.opts.complementarity_tolerance);
        opt.history = vec![opt.pt.f; opt.opts.ftol_window + 2];
        (opt.kkt_stat, opt.kkt_comp, opt.mu) = (10.0 * tol, 0.5 * ctol, 0.5 * ctol);
        assert!(opt.objective_stalled(), "flat J, not stationary: a stall");
        opt.kkt_stat = 0.5 * tol;
        assert!(
            !opt.objective_stalled(),
            "flat J at a converged point: not a stall"
        );
        opt.mu = 2.0 * ctol;
        assert!(opt.objective_stalled(), "μ above its tolerance: a stall");
        opt.mu = 0.5 * ctol;
        opt.ocp.pin_release = Some(opt.pt.release.0);
        assert!(
            opt.objective_stalled(),
            "pinned: the free problem decides (unpinned first)"
        );
        opt.ocp.pin_release = None;
        opt.history.iter_mut().for_each(|f| *f += 1.0); // J was 1 m shorter a window ago
        (opt.kkt_stat, opt.kkt_comp) = (10.0 * tol, 10.0 * ctol);
        assert!(!opt.objective_stalled(), "J still moving: no stall");
    }
}
