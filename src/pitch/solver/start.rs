//! The start of a run: any control made feasible, as the method requires.
//!
//! The interior-point method keeps every iterate strictly feasible, so the start must be: inside
//! the linear constraints (26), (45), and c(x) < 0 for the nonlinear ones. Sec. 4: "any
//! sufficiently slow pitching motion is feasible" — the torque's deviation from τ0 is shrunk
//! (gently first, so a warm start that misses a tightened bound by a little stays close to
//! itself, then geometrically) until the start is feasible; once the motion has changed, the
//! release line is re-chosen for it ([`best_release_line`]). The duals start on the central path
//! of μ0, the L-BFGS scale σ0 so that the first step moves the increments η by about 1 Nm.

use super::ipm::Optimizer;
use super::lbfgs::{Lbfgs, m0_solve};
use super::policy::{best_release_line, make_ocp, paper_start};
use super::problem::{LinearBounds, evaluate_point, with_gradients};
use super::{Controls, SolveError, SolveOptions, validate_limits};
use crate::pitch::ocp::{Ocp, dot, eta_from_tau, tau_from_eta};
use crate::pitch::profile::{Limits, PitcherProfile};
use std::collections::VecDeque;
use std::time::Instant;

impl Optimizer {
    /// An optimiser for `limits` from `start` (default: the start (46)), made feasible.
    pub fn new(
        profile: &PitcherProfile,
        limits: &Limits,
        start: Option<&Controls>,
        opts: SolveOptions,
    ) -> Result<Self, SolveError> {
        validate_limits(limits, profile.initial.tau0_nm)?;
        let ocp = make_ocp(profile, limits, &opts);
        let start = match start {
            Some(c) => c.clone(),
            None => paper_start(&ocp, 1.0),
        };
        if start.eta.len() != ocp.n {
            return Err(SolveError::Evaluation(format!(
                "start has {} torque increments, the profile's grid has N = {}",
                start.eta.len(),
                ocp.n
            )));
        }
        Self::from_start(ocp, start, opts)
    }

    /// An optimiser on `ocp` from `start`, made feasible (see the module docs).
    pub(super) fn from_start(
        ocp: Ocp,
        start: Controls,
        opts: SolveOptions,
    ) -> Result<Self, SolveError> {
        let n = ocp.n;
        let lim = &ocp.limits;
        let lin = LinearBounds::new(&ocp);
        let rate = lin.rate;
        let mut forward_passes = 0;
        // Make the start strictly inside the linear constraints (26), (45) and feasible for the
        // nonlinear ones: shrink the torque deviation from τ0 ("slower motion") until it is.
        let mut tau = tau_from_eta(ocp.tau0, &start.eta);
        let shrink_lin = |tau: &mut Vec<f64>| {
            // strictly inside (26): only a start on or outside a bound is pulled in (an
            // interior-point iterate used as a warm start is left untouched)
            let eta = eta_from_tau(ocp.tau0, tau);
            let emax = eta.iter().fold(0.0f64, |a, e| a.max(e.abs()));
            if emax >= rate * (1.0 - 1e-9) {
                let s = (1.0 - 1e-3) * rate / emax;
                let scaled: Vec<f64> = eta.iter().map(|e| e * s).collect();
                *tau = tau_from_eta(ocp.tau0, &scaled);
            }
            let tmax = tau.iter().fold(0.0f64, |a, t| a.max(t.abs()));
            if tmax >= lim.tau_max_nm * (1.0 - 1e-9) {
                let f = ((1.0 - 1e-3) * lim.tau_max_nm - ocp.tau0.abs()) / (tmax - ocp.tau0.abs());
                for t in tau.iter_mut() {
                    *t = ocp.tau0 + (*t - ocp.tau0) * f;
                }
            }
        };
        shrink_lin(&mut tau);
        let mut x_r = start.x_r_m.clamp(-0.98 * ocp.x_r_max, 0.98 * ocp.x_r_max);
        let mut found = None;
        let mut last_reason = String::new();
        // slow-down factors of the torque deviation from τ0: gentle first (a warm start that
        // misses a tightened bound by a little stays close to itself), then geometric
        let factors = [
            1.0, 0.995, 0.985, 0.96, 0.9, 0.8, 0.6, 0.6, 0.6, 0.6, 0.6, 0.6, 0.6,
        ];
        let original = tau.clone();
        let x_r0 = x_r;
        for attempt in 0..factors.len() {
            if attempt > 0 {
                let total: f64 = factors[1..=attempt].iter().product();
                for (t, o) in tau.iter_mut().zip(&original) {
                    *t = ocp.tau0 + total * (*o - ocp.tau0);
                }
                // keep the release line while the motion is nearly the same
                x_r = if attempt <= 4 {
                    x_r0
                } else {
                    best_release_line(&ocp, &tau).unwrap_or(x_r0)
                };
            }
            let mut x = tau.clone();
            x.push(x_r);
            forward_passes += 1;
            // values first: the gradients only for the attempt that is kept
            match evaluate_point(&ocp, &x, false) {
                Ok(p) => {
                    let worst = p.c.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                    if worst < 0.0 {
                        found = Some(
                            with_gradients(&ocp, p)
                                .map_err(|e| SolveError::Evaluation(e.to_string()))?,
                        );
                        break;
                    }
                    last_reason =
                        format!("a constraint is violated (max normalised c = {worst:.3})");
                }
                Err(e) => last_reason = e.to_string(),
            }
        }
        let Some(pt) = found else {
            return Err(SolveError::Infeasible(format!(
                "no feasible start found even after slowing the start motion down ({last_reason}); \
                 the limits Q_max = {}, P_max = {} leave no throw",
                lim.qm_dot_max_rad_s, lim.power_max_w
            )));
        };
        // duals on the central path of μ0, z s = μ0 (at most 1e3)
        let mu0 = opts.initial_mu.unwrap_or(0.1);
        let z_lin = lin
            .slacks(&pt.x)
            .iter()
            .map(|v| (mu0 / v).min(1e3))
            .collect();
        let z_n = pt.c.iter().map(|c| (mu0 / (-c)).min(1e3)).collect();
        // σ0: the first quasi-Newton step changes the torque increments by about 1 Nm (η-norm)
        let gnorm = dot(&pt.grad_f, &m0_solve(&pt.grad_f)).sqrt();
        let controls = Controls {
            eta: eta_from_tau(ocp.tau0, &pt.x[..n]),
            x_r_m: pt.x[n],
        };
        let mut me = Self {
            z_lin,
            z_n,
            lbfgs: Lbfgs::new(opts.memory.max(1), gnorm.max(1e-6)),
            ocp,
            opts,
            pt,
            lin,
            mu: mu0,
            iteration: 0,
            forward_passes,
            adjoint_passes: 1,
            last_step: 0.0,
            kkt: f64::INFINITY,
            converged: false,
            started: Instant::now(),
            controls,
            done: None,
            stall: 0,
            history: Vec::new(),
            stop_reason: String::new(),
            other_side: None,
            cg_off_until: 0,
            kkt_stat: f64::INFINITY,
            kkt_comp: f64::INFINITY,
            pins_tried: Vec::new(),
            j_history: VecDeque::new(),
            event: None,
            pending_event: None,
            line_search_trials: 0,
        };
        me.kkt = me.kkt_error(0.0);
        Ok(me)
    }
}
