//! The interior-point iteration: the state machine [`Optimizer`] and its main loop
//! [`Optimizer::step`], phase by phase — barrier update and termination (KKT residuals), the
//! Newton system, the dual step, fraction to the boundary, the line search on the barrier
//! function, the quasi-Newton update.

#![allow(clippy::needless_range_loop)] // index loops mirror the equations

use super::kkt::{EXACT_ROW_KEEP, Factor, factor_lowrank, factor_structured};
use super::lbfgs::{Lbfgs, m0_solve};
use super::linalg::SmallLu;
use super::policy::{best_release_line, make_ocp, paper_start};
use super::problem::{Point, evaluate_point, lin_slacks};
use super::release::{KINK_RADIUS, PIN_WINDOW};
use super::report::simulate_tau;
use super::{Controls, Progress, Solution, SolveError, SolveOptions, StepStatus, validate_limits};
use crate::pitch::integrate::simulate_heun;
use crate::pitch::ocp::{Mode, Ocp, dot, eta_from_tau, grad_eta_from_grad_tau, tau_from_eta};
use crate::pitch::profile::{Limits, PitcherProfile};
use std::collections::VecDeque;
use std::sync::atomic::Ordering;
use std::time::Instant;

/// The interior-point state machine: call [`Optimizer::step`] until it stops.
pub struct Optimizer {
    pub(super) ocp: Ocp,
    pub(super) opts: SolveOptions,
    pub(super) pt: Point,
    pub(super) lo: Vec<f64>,
    pub(super) hi: Vec<f64>,
    pub(super) rate: f64,
    pub(super) z_lo: Vec<f64>,
    pub(super) z_hi: Vec<f64>,
    pub(super) z_rlo: Vec<f64>,
    pub(super) z_rhi: Vec<f64>,
    pub(super) z_n: Vec<f64>,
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
    pub(super) stall: usize,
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
}

pub(super) const KAPPA_EPS: f64 = 10.0; // barrier problem tolerance factor (IPOPT's κ_ε)
pub(super) const TAU_MIN: f64 = 0.99; // fraction to the boundary
pub(super) const KAPPA_N: f64 = 10.0; // nonlinear duals stay within [μ/(κ s), κ μ/s]

impl Optimizer {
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

    pub(super) fn from_start(
        ocp: Ocp,
        start: Controls,
        opts: SolveOptions,
    ) -> Result<Self, SolveError> {
        let n = ocp.n;
        let lim = &ocp.limits;
        let rate = lim.tau_rate_max_nm_per_s * ocp.dt;
        let mut lo = vec![-lim.tau_max_nm; n + 1];
        let mut hi = vec![lim.tau_max_nm; n + 1];
        lo[n] = -ocp.x_r_max;
        hi[n] = ocp.x_r_max;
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
        for (attempt, f) in factors.iter().enumerate() {
            if attempt > 0 {
                let total: f64 = factors[1..=attempt].iter().product();
                for (t, o) in tau.iter_mut().zip(&original) {
                    *t = ocp.tau0 + total * (*o - ocp.tau0);
                }
                let _ = f;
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
            match evaluate_point(&ocp, &x, true) {
                Ok(p) => {
                    let worst = p.c.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                    if worst < 0.0 {
                        found = Some(p);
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
        let m_n = pt.c.len();
        let mu0 = opts.initial_mu.unwrap_or(0.1);
        let x = &pt.x;
        let (slo, shi, srlo, srhi) = lin_slacks(x, &lo, &hi, ocp.tau0, rate);
        let z = |s: &[f64]| s.iter().map(|v| (mu0 / v).min(1e3)).collect::<Vec<f64>>();
        let z_n = pt.c.iter().map(|c| (mu0 / (-c)).min(1e3)).collect();
        // σ0: the first quasi-Newton step changes the torque increments by about 1 Nm (η-norm)
        let gnorm = dot(&pt.grad_f, &m0_solve(&pt.grad_f)).sqrt();
        let controls = Controls {
            eta: eta_from_tau(ocp.tau0, &pt.x[..n]),
            x_r_m: pt.x[n],
        };
        let mut me = Self {
            z_lo: z(&slo),
            z_hi: z(&shi),
            z_rlo: z(&srlo),
            z_rhi: z(&srhi),
            z_n,
            lbfgs: Lbfgs::new(opts.memory.max(1), gnorm.max(1e-6)),
            ocp,
            opts,
            pt,
            lo,
            hi,
            rate,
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
        };
        let _ = m_n;
        me.kkt = me.kkt_error(0.0);
        Ok(me)
    }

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
        let (slo, shi, srlo, srhi) = lin_slacks(x, &self.lo, &self.hi, self.ocp.tau0, self.rate);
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
        let zsum: f64 = self
            .z_lo
            .iter()
            .chain(&self.z_hi)
            .chain(&self.z_rlo)
            .chain(&self.z_rhi)
            .chain(&self.z_n)
            .map(|z| z.abs())
            .sum();
        let mtot = (4 * n + 2 + self.z_n.len()) as f64;
        let sd = (zsum / mtot).max(100.0) / 100.0;
        // stationarity measured in the η-coordinates of (25) (∇_η = Aᵀ∇_τ), the metric of B0
        let ge = grad_eta_from_grad_tau(&gl[..n]);
        let stat = ge.iter().fold(gl[n].abs(), |a, g| a.max(g.abs())) / sd;
        let mut comp = 0.0f64;
        for (s, z) in [
            (&slo, &self.z_lo),
            (&shi, &self.z_hi),
            (&srlo, &self.z_rlo),
            (&srhi, &self.z_rhi),
        ] {
            for (si, zi) in s.iter().zip(z.iter()) {
                comp = comp.max((si * zi - mu).abs());
            }
        }
        for (c, z) in self.pt.c.iter().zip(&self.z_n) {
            comp = comp.max((-c * z - mu).abs());
        }
        (stat, comp / sd)
    }

    /// ∇f − Σ z ∇s (with `linear`, the linear constraints' duals included).
    pub(super) fn grad_lagrangian(&self, pt: &Point, z_n: &[f64], linear: bool) -> Vec<f64> {
        let n = self.ocp.n;
        let mut g = pt.grad_f.clone();
        pt.jac.mul_t_add(z_n, &mut g); // −Σ z ∇(−c) = + Jᵀ z
        if linear {
            for i in 0..=n {
                g[i] -= self.z_lo[i] - self.z_hi[i];
            }
            for k in 0..n {
                let w = self.z_rlo[k] - self.z_rhi[k];
                g[k] -= w;
                if k > 0 {
                    g[k - 1] += w;
                }
            }
        }
        g
    }

    pub(super) fn barrier(&self, pt: &Point, mu: f64) -> f64 {
        let (slo, shi, srlo, srhi) =
            lin_slacks(&pt.x, &self.lo, &self.hi, self.ocp.tau0, self.rate);
        let mut b = pt.f;
        for s in slo.iter().chain(&shi).chain(&srlo).chain(&srhi) {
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

    /// One outer iteration of the interior-point method.
    pub fn step(&mut self) -> Result<StepStatus, SolveError> {
        if let Some(s) = &self.done {
            return Ok(s.clone());
        }
        if let Some(c) = &self.opts.cancel
            && c.load(Ordering::Relaxed)
        {
            return Ok(self.finish(StepStatus::Stopped("cancelled".into())));
        }
        if let Some(lim) = self.opts.wall_clock_limit_s
            && self.started.elapsed().as_secs_f64() > lim
        {
            return Ok(self.finish(StepStatus::Stopped(format!(
                "wall-clock limit {lim} s reached"
            ))));
        }
        if self.iteration >= self.opts.max_iterations {
            return Ok(self.finish(StepStatus::Stopped(format!(
                "iteration cap {} reached",
                self.opts.max_iterations
            ))));
        }
        let tol = self.opts.tolerance;
        let ctol = self.opts.complementarity_tolerance;
        // barrier update (monotone Fiacco–McCormick): the barrier problem counts as solved when
        // its complementarity is within κ_ε μ and its stationarity within max(κ_ε μ, tol)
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
        let (st, cp) = self.kkt_parts(0.0);
        self.kkt = st.max(cp);
        self.kkt_stat = st;
        self.kkt_comp = cp;
        if st <= tol && cp <= ctol && self.mu <= ctol {
            if self.ocp.pin_release.is_none() {
                self.converged = true;
                return Ok(self.finish(StepStatus::Converged));
            }
            // the pinned problem is solved: back to the original problem at the same point, where
            // the Clarke test decides (both one-sided gradients if β sits at 0 or 1)
            if self.unpin() {
                let (st, cp) = self.kkt_parts(0.0);
                if std::env::var_os("PITCH_DEBUG").is_some() {
                    let g = self.grad_lagrangian(&self.pt, &self.z_n, true);
                    let go = self.other_side.as_ref().map(|o| {
                        (
                            o.release,
                            self.grad_lagrangian(o, &self.z_n, true)[self.ocp.n],
                        )
                    });
                    eprintln!(
                        "  clarke st {st:.2e} cp {cp:.2e} (pinned st {:.2e}) g_xr {:.3e} other {go:?}",
                        self.kkt_stat, g[self.ocp.n]
                    );
                }
                self.kkt = st.max(cp);
                self.kkt_stat = st;
                self.kkt_comp = cp;
                if st <= tol && cp <= ctol {
                    self.converged = true;
                    return Ok(self.finish(StepStatus::Converged));
                }
                // not optimal on this grid point: both one-sided slopes in x_r agree on a
                // direction, so the release belongs on the neighbouring segment
                if self.pin_neighbour() {
                    return Ok(StepStatus::Continue);
                }
            }
        }
        self.iteration += 1;
        let pinned = self.ocp.pin_release.is_some();
        let mu = self.mu;
        let n = self.ocp.n;
        let x = self.pt.x.clone();
        let (slo, shi, srlo, srhi) = lin_slacks(&x, &self.lo, &self.hi, self.ocp.tau0, self.rate);
        let sn: Vec<f64> = self.pt.c.iter().map(|c| -c).collect();
        // ∇φ_μ
        let mut gphi = self.pt.grad_f.clone();
        for i in 0..=n {
            gphi[i] -= mu / slo[i] - mu / shi[i];
        }
        for k in 0..n {
            let w = mu / srlo[k] - mu / srhi[k];
            gphi[k] -= w;
            if k > 0 {
                gphi[k - 1] += w;
            }
        }
        let wn: Vec<f64> = sn.iter().map(|s| mu / s).collect();
        self.pt.jac.mul_t_add(&wn, &mut gphi);
        // Σ's
        let sig_box: Vec<f64> = (0..=n)
            .map(|i| self.z_lo[i] / slo[i] + self.z_hi[i] / shi[i])
            .collect();
        let sig_rate: Vec<f64> = (0..n)
            .map(|k| self.z_rlo[k] / srlo[k] + self.z_rhi[k] / srhi[k])
            .collect();
        let sig_n: Vec<f64> = self.z_n.iter().zip(&sn).map(|(z, s)| z / s).collect();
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
        // truncated Newton in Lᵖ mode only: in exact mode a Hessian–vector product would rebuild
        // the pointwise Jacobian (forward sensitivities, O(j²)) and costs more than it saves
        // (measured: 7.8 s vs 4.7 s for row 1, the same distance within 0.1 %)
        let use_cg = self.opts.newton_cg_iterations > 0 && self.ocp.mode == Mode::Lp;
        let dx = if use_cg && self.iteration > self.cg_off_until {
            self.newton_cg(&factor, &rhs, &sig_box, &sig_rate, &sig_n)?
        } else {
            factor.solve(&rhs)?
        };

        let slope = dot(&gphi, &dx);
        // dz
        let jdx = self.pt.jac.mul(&dx);
        let dd: Vec<f64> = (0..n)
            .map(|k| dx[k] - if k > 0 { dx[k - 1] } else { 0.0 })
            .collect();
        let dz = |s: &[f64], z: &[f64], ds: &dyn Fn(usize) -> f64| -> Vec<f64> {
            (0..s.len())
                .map(|i| mu / s[i] - z[i] - z[i] / s[i] * ds(i))
                .collect()
        };
        let dz_lo = dz(&slo, &self.z_lo, &|i| dx[i]);
        let dz_hi = dz(&shi, &self.z_hi, &|i| -dx[i]);
        let dz_rlo = dz(&srlo, &self.z_rlo, &|k| dd[k]);
        let dz_rhi = dz(&srhi, &self.z_rhi, &|k| -dd[k]);
        let dz_n = dz(&sn, &self.z_n, &|i| -jdx[i]);
        let tau_ftb = TAU_MIN.max(1.0 - mu);
        // fraction to the boundary on the linear slacks (exact) and on z
        let mut amax = 1.0f64;
        let ftb = |s: &[f64], ds: &dyn Fn(usize) -> f64, a: &mut f64| {
            for (i, &si) in s.iter().enumerate() {
                let d = ds(i);
                if d < 0.0 {
                    *a = a.min(-tau_ftb * si / d);
                }
            }
        };
        ftb(&slo, &|i| dx[i], &mut amax);
        ftb(&shi, &|i| -dx[i], &mut amax);
        ftb(&srlo, &|k| dd[k], &mut amax);
        ftb(&srhi, &|k| -dd[k], &mut amax);
        let mut az = 1.0f64;
        ftb(&self.z_lo, &|i| dz_lo[i], &mut az);
        ftb(&self.z_hi, &|i| dz_hi[i], &mut az);
        ftb(&self.z_rlo, &|i| dz_rlo[i], &mut az);
        ftb(&self.z_rhi, &|i| dz_rhi[i], &mut az);
        ftb(&self.z_n, &|i| dz_n[i], &mut az);
        // backtracking Armijo on φ_μ
        let phi0 = self.barrier(&self.pt, mu);
        let mut alpha = amax;
        let mut accepted = None;
        let mut soc_passes = 0;
        for _ in 0..40 {
            let xt: Vec<f64> = x.iter().zip(&dx).map(|(a, b)| a + alpha * b).collect();
            self.forward_passes += 1;
            let trial = evaluate_point(&self.ocp, &xt, false);
            if std::env::var_os("PITCH_DEBUG2").is_some() {
                match &trial {
                    Ok(pt) => eprintln!(
                        "   alpha {alpha:.2e}: f {:.5} c {:?} phi {:.6} phi0 {:.6} rel {:?}",
                        pt.f,
                        &pt.c,
                        self.barrier(pt, mu),
                        phi0,
                        pt.release
                    ),
                    Err(e) => {
                        let f = simulate_heun(
                            &self.ocp.model,
                            &self.ocp.x0,
                            &xt[..n],
                            self.ocp.dt,
                            xt[n],
                            true,
                        );
                        let r = f.release.as_ref().map(|r| (r.j, r.beta));
                        let pos = r.map(|(j, _)| self.ocp.model.ball_position(&f.states[j]));
                        let vel = r.map(|(j, _)| self.ocp.model.ball_velocity(&f.states[j]));
                        eprintln!(
                            "   alpha {alpha:.2e}: {e} rel {r:?} pos {pos:?} vel {vel:?} cur {:?}",
                            self.pt.release
                        )
                    }
                }
            }
            if let Ok(pt) = trial {
                let ok_c = |p: &Point| {
                    p.c.iter()
                        .zip(&self.pt.c)
                        .all(|(ct, c0)| *ct <= (1.0 - tau_ftb) * c0)
                };
                let ok_phi = |p: &Point| {
                    let phi = self.barrier(p, mu);
                    phi.is_finite() && phi <= phi0 + 1e-4 * alpha * slope.min(0.0)
                };
                // (fraction to the boundary also for the nonlinear slacks −c)
                if ok_c(&pt) && ok_phi(&pt) {
                    accepted = Some(pt);
                    break;
                }
                // second-order correction: remove the curvature error of the violated
                // constraints, J_V d_c = −(c_V(x + αd) − c_V(x) − α J_V d), d_c = −K⁻¹J_Vᵀ λ
                let mut cur = pt;
                for _ in 0..2 {
                    let Some(xc) = self.second_order_correction(&factor, &x, &cur, &jdx, alpha)?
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
            if alpha * dx.iter().fold(0.0f64, |a, d| a.max(d.abs())) < 1e-13 {
                break;
            }
        }
        self.forward_passes += soc_passes;
        if std::env::var_os("PITCH_DEBUG").is_some() {
            eprintln!(
                "it {} f {:.4} mu {:.2e} slope {:.3e} amax {:.3e} alpha {:.3e} |dx| {:.3e} dxr {:.3e} c {:?} rel {:?} acc {}",
                self.iteration,
                self.pt.f,
                mu,
                slope,
                amax,
                alpha,
                dx.iter().fold(0.0f64, |a, d| a.max(d.abs())),
                dx[n],
                &self.pt.c,
                self.pt.release,
                accepted.is_some()
            );
        }
        if accepted.is_none() && pinned && self.unpin() {
            // the pinned problem hit an edge (an earlier crossing, ...): the original problem
            // goes on from here
            self.last_step = 0.0;
            return Ok(StepStatus::Continue);
        }
        if accepted.is_none() {
            // no acceptable step: restart the quasi-Newton model once, then give up
            self.stall += 1;
            if self.stall >= 3 {
                return Ok(self.finish(StepStatus::Stopped(
                    "line search failed: no further progress possible from this point".into(),
                )));
            }
            self.lbfgs = Lbfgs::new(self.opts.memory.max(1), self.lbfgs.sigma * 10.0);
            // the truncated-Newton model may be what failed (a kink inside the difference
            // step): a few plain quasi-Newton steps
            self.cg_off_until = self.iteration + 5;
            // on a kink the step from one side's gradient may be useless while the other
            // side's is not: continue from the other side's sample (same torques, the release
            // line a hair across the grid point)
            if let Some(o) = self.other_side.take()
                && o.c.iter().all(|c| *c < 0.0)
            {
                self.other_side = Some(std::mem::replace(&mut self.pt, o));
            }
            self.last_step = 0.0;
            return Ok(StepStatus::Continue);
        }
        self.stall = 0;
        let xt: Vec<f64> = accepted.map(|p| p.x).unwrap_or_default();
        self.adjoint_passes += 1;
        let newpt = evaluate_point(&self.ocp, &xt, true)
            .map_err(|e| SolveError::Numerical(format!("accepted point lost: {e}")))?;
        // dual step
        let upd = |z: &mut Vec<f64>, d: &[f64]| {
            for (zi, di) in z.iter_mut().zip(d) {
                *zi = (*zi + az * di).max(1e-20);
            }
        };
        upd(&mut self.z_lo, &dz_lo);
        upd(&mut self.z_hi, &dz_hi);
        upd(&mut self.z_rlo, &dz_rlo);
        upd(&mut self.z_rhi, &dz_rhi);
        upd(&mut self.z_n, &dz_n);
        // keep z within [μ/(κ s), κ μ/s] (IPOPT's safeguard, κ = 1e10)
        let (slo, shi, srlo, srhi) = lin_slacks(&xt, &self.lo, &self.hi, self.ocp.tau0, self.rate);
        let clampz = |z: &mut Vec<f64>, s: &[f64]| {
            for (zi, si) in z.iter_mut().zip(s) {
                *zi = zi.clamp(mu / (1e10 * si), 1e10 * mu / si);
            }
        };
        clampz(&mut self.z_lo, &slo);
        clampz(&mut self.z_hi, &shi);
        clampz(&mut self.z_rlo, &srlo);
        clampz(&mut self.z_rhi, &srhi);
        // the few nonlinear constraints are kept close to the central path (κ = 10), otherwise
        // a lagging dual lets the iterate hug c = 0 and the line search stalls
        let snn: Vec<f64> = newpt.c.iter().map(|c| -c).collect();
        for (zi, si) in self.z_n.iter_mut().zip(&snn) {
            *zi = zi.clamp(mu / (KAPPA_N * si), KAPPA_N * mu / si);
        }
        // quasi-Newton update on the nonlinear part of the Lagrangian
        let g_old = self.grad_lagrangian(&self.pt, &self.z_n, false);
        let g_new = self.grad_lagrangian(&newpt, &self.z_n, false);
        let s: Vec<f64> = xt.iter().zip(&x).map(|(a, b)| a - b).collect();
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
        let w = self.opts.ftol_window;
        if w > 0 && self.history.len() > w {
            let old = self.history[self.history.len() - 1 - w];
            if (old - self.pt.f).abs() < self.opts.ftol * (1.0 + self.pt.f.abs()) {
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
        }
        Ok(StepStatus::Continue)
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
        let (slo, shi, srlo, srhi) = lin_slacks(&xc, &self.lo, &self.hi, self.ocp.tau0, self.rate);
        if slo
            .iter()
            .chain(&shi)
            .chain(&srlo)
            .chain(&srhi)
            .any(|s| *s <= 0.0)
        {
            return Ok(None);
        }
        Ok(Some(xc))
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
