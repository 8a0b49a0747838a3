//! A primal-dual interior-point method with a limited-memory BFGS Hessian for the discrete
//! problem (33) (the paper uses fmincon's interior point with BFGS; this is the same class of
//! method, written out).
//!
//! Variables x = (τ_1..τ_N, x_r). Inequalities, all as s_i(x) > 0 with duals z_i > 0:
//! - linear, kept exactly: the box |τ_k| ≤ τ̄ and |x_r| ≤ l1 + l2 (45), and the rate bounds
//!   |τ_k − τ_{k−1}| ≤ Δt C_τ (26) — in τ these are a box plus a bidiagonal operator D, so their
//!   barrier Hessian Dᵀ Σ D is tridiagonal. Steps are cut by the fraction-to-the-boundary rule, so
//!   every iterate satisfies (26) and (45) exactly;
//! - nonlinear c(x) ≤ 0: Lᵖ mode G1, G2 (31) (and the spring-range G3), normalised by their
//!   limits; exact mode the pointwise (10)-(11) and spring-range bounds at every grid point.
//!   The method is *feasible*: the start is made feasible (slowing the start motion down, Sec. 4:
//!   "any sufficiently slow pitching motion is feasible") and the line search keeps c < 0.
//!
//! One iteration: solve (H + Σ_i (z_i/s_i) ∇s_i ∇s_iᵀ) dx = −∇φ_μ, with H the L-BFGS
//! approximation of the Lagrangian's Hessian (compact form, Byrd–Nocedal–Schnabel, Powell
//! damping), dz from the linearised complementarity, fraction-to-the-boundary, and a backtracking
//! Armijo search on the barrier φ_μ = f − μ Σ log s_i. μ decreases (Fiacco–McCormick, as in
//! IPOPT's monotone mode) when the barrier problem is solved to κ_ε μ.
//! Steps (Lᵖ mode): truncated Newton — a few preconditioned CG iterations on the barrier Newton
//! system with exact Hessian–vector products (forward differences of the adjoint gradient),
//! preconditioned by the L-BFGS Newton matrix. Plain L-BFGS crawled (Table 2 row 1: 300
//! iterations to 13.26 m, 2000 to 13.45 m, the barrier problem for μ = 1.5e-4 never solved to
//! κ_ε μ; memory 30/60 no better): the reduced Hessian of the 800 torques is too spread for a
//! dozen secant pairs. With truncated Newton row 1 reaches 13.45 m in 100 iterations.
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
//!
//! Segment pinning ([`Optimizer::try_pin`]): the free iterates zig-zag across such a kink (row
//! 1: D from 13.450 to 13.464 m over 300 iterations). When the release index changes back and
//! forth, the release is pinned to its current segment m: j = m whatever x_r, the interpolation
//! (28) extended beyond the segment, and 0 ≤ β ≤ 1 two ordinary constraints ([`Ocp::pin_release`]).
//! That problem is smooth, and a vertex optimum is an active β bound. Once it is solved the
//! iterate returns to the free problem (snapped onto the grid point if a β bound is active) and
//! the Clarke test decides; if both one-sided x_r-slopes point the same way, the neighbouring
//! segment is pinned next ([`Optimizer::pin_neighbour`]). Row 1 went from 537 to 138
//! iterations; with the no-earlier-crossing constraint below, every Table 2 row converges.
//!
//! Linear algebra: Lᵖ mode uses Woodbury on tridiagonal + low rank (O(N·m²) per iteration);
//! exact mode exploits the structure of the pointwise Jacobian (each row is α·∇q̇m(t_k) + β e_k):
//! per sensitivity row the β-parts go exactly into the tridiagonal matrix and one rank-one term
//! per active/near-active row into the Woodbury low-rank part (`factor_structured`, O(N·r²) for
//! r ≈ 250 kept rows, instead of a dense 801² assembly and Cholesky).
//!
//! The release index j is an integer hidden in the smooth problem (ERRATA 9). With the
//! interpolation (28) J and the Lᵖ norms (29) are continuous when j moves by one (the partial
//! step becomes a full one), only their derivatives kink. Two edges of the domain are made
//! explicit constraints so the method sees them instead of stepping off a cliff:
//! - the rising condition of (27), interpolated to the release,
//!   ρ = (1 − β)(y_{j+1} − y_j) + β(y_{j+2} − y_{j+1}) ≥ 0 (continuous in j; without it the
//!   release slides to the apex of the swing and the next admissible crossing is a revolution
//!   later);
//! - the release above the ground, y_b(t_r) ≥ 0 (`release_above_ground`, on by default; Fig. 3
//!   puts the ground at y = 0 and (4) assumes the ball comes down to it);
//! - no earlier crossing (the first-crossing rule over the whole horizon, ERRATA 9): a smoothed
//!   min over the segments before the release of how far each is from counting as a crossing
//!   by (27), with a 1 mm safety margin ([`Eval::crossing_gap_m`](super::ocp::Eval)). Without
//!   it the iterates ended exactly on that edge (e.g. the ball's x turning back just short of
//!   x_r, rising, in the backswing) where every step releases earlier and the line search
//!   fails; without the margin they found throws the grid calls clear but a finer integration
//!   of the same torques releases early (Table 2 row 6: 27.1 m by Heun, −0.2 m by RK4 at Δt/8).
//!
//! A new *earlier* crossing (the first-crossing rule over the whole horizon) makes J jump; the
//! line search sees such trial points as worse and backtracks.
//!
//! Local optima and how the paper's family is reached (measured, see the report and
//! `examples/pitch_local_optima.rs`):
//! - the start (46) with its best release line throws 1.4 m (released at the apex of a slow
//!   forward swing); the method leaves it and for Q_max = 3.787 ends in the paper's
//!   backswing-then-throw family (13.45 m, x_r 0.52 m, t_r 0.86 s);
//! - from the same start Q_max = 4 ends in a weaker backswing optimum (12.2 m, x_r 0.36 m, 32°),
//!   Q_max = 5…8 in a "backswing + over-the-top" family (q1 up to 2.0–2.4 rad, released near
//!   x_r ≈ 0.07–0.17 m at 30°, 16.9–20.1 m) and Q_max = 9 in a short backswing (18.5 m);
//! - the mirrored start (η = −1/6, "no a priori preference on the starting direction") spins the
//!   arm backwards: with the ground constraint it has no admissible release at all; without it
//!   it finds an "underhand" family releasing below the ground line (y_r ≈ −0.63 m, x_r ≈ −0.54
//!   m, D ≈ 43–45 m for Q_max ≥ 7; `pitch_local_optima --no-ground`);
//! - continuation in Q_max reaches the paper's family (one backswing, then the throw; x_r
//!   0.52–0.56 m, t_r 0.86–1.03 s) for every row without being told the answer: a solution for
//!   Q_max is feasible for any larger Q_max, so each row is warm-started from the previous one
//!   (and the distances are monotone in Q_max, unlike the paper's row 9, which is therefore a
//!   local optimum). [`solve`] does this by itself when the requested Q_max exceeds the
//!   profile's (through the whole numbers in between); [`solve_table`] chains the rows. The
//!   best of all starts is returned, with its label.

#![allow(clippy::needless_range_loop)] // index loops mirror the equations

use super::integrate::{Release, release_speed_angle, simulate_heun};
use super::model::{NX, QM_DOT};
use super::ocp::{
    EvalError, Gradient, Mode, Ocp, StructJac, dot, eta_from_tau, grad_eta_from_grad_tau,
    tau_from_eta,
};
use super::profile::{Limits, PitcherProfile};
use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Controls of (33): the paper's η (torque increments, η_k held from t_{k−1}) and x_r.
#[derive(Clone, Debug, PartialEq)]
pub struct Controls {
    pub eta: Vec<f64>,
    pub x_r_m: f64,
}

/// Options of one solve.
#[derive(Clone, Debug)]
pub struct SolveOptions {
    /// Pointwise constraints (10)-(11) instead of the Lᵖ approximation.
    pub exact: bool,
    pub max_iterations: usize,
    /// Stationarity tolerance: the scaled (Clarke, see `Optimizer::kkt_error`) stationarity error
    /// of the Lagrangian in the η-metric, in metres of throw per Nm of torque increment (and per
    /// m of x_r). Default 1e-2 ≈ 1 % of ‖∇_η J‖∞ ≈ 0.85 m/Nm at the Table 2 optima: the
    /// optima sit on a kink of the discrete problem (the release exactly on a grid point), and
    /// the sampled Clarke error reaches 2e-3…1e-2 there.
    pub tolerance: f64,
    /// Complementarity tolerance: converged also needs μ and the scaled complementarity
    /// |s_i z_i| below this.
    pub complementarity_tolerance: f64,
    /// Objective stall test: stop (*not* reported as converged) when J improved by less than
    /// `ftol`·(1 + |J|) over the last `ftol_window` iterations.
    pub ftol: f64,
    pub ftol_window: usize,
    pub wall_clock_limit_s: Option<f64>,
    pub cancel: Option<Arc<AtomicBool>>,
    /// L-BFGS memory.
    pub memory: usize,
    /// With no start given, try the documented family of starts (both directions) and keep the best.
    pub multistart: bool,
    /// Initial barrier parameter μ0 (default 0.1 as in IPOPT; exact mode warm-started from the
    /// Lᵖ optimum uses 1e-4 so the thousands of pointwise barriers do not push it away).
    pub initial_mu: Option<f64>,
    /// Require the release above the ground y = 0 (the landing point (J, 0) of Fig. 3 / eq. 4).
    /// Not stated in the paper; without it an "underhand" family releasing below the ground
    /// (below the shoulder) appears for Q_max ≥ 6. On by default.
    pub release_above_ground: bool,
    /// Lᵖ mode: if the returned solution violates a pointwise limit (10)-(11) (the heuristic
    /// (15) does not guarantee it), re-solve with the Lᵖ bounds tightened by the violation ratio,
    /// at most this many times.
    pub pointwise_repairs: usize,
    /// Truncated-Newton steps (Lᵖ mode): at most this many preconditioned conjugate-gradient
    /// iterations on the barrier Newton system with exact Hessian–vector products (finite
    /// differences of the adjoint gradient), the L-BFGS system as the preconditioner; 0 = plain
    /// L-BFGS steps. Exact mode always takes L-BFGS steps.
    pub newton_cg_iterations: usize,
}

impl Default for SolveOptions {
    fn default() -> Self {
        Self {
            exact: false,
            max_iterations: 800,
            tolerance: 1e-2,
            complementarity_tolerance: 1e-5,
            ftol: 1e-6,
            ftol_window: 100,
            wall_clock_limit_s: None,
            cancel: None,
            memory: 12,
            multistart: true,
            initial_mu: None,
            release_above_ground: true,
            pointwise_repairs: 2,
            newton_cg_iterations: 20,
        }
    }
}

/// What the console shows while solving.
#[derive(Clone, Debug, PartialEq)]
pub struct Progress {
    pub iteration: usize,
    pub objective: f64,
    pub distance_m: f64,
    /// max(0, c_i) in the normalised constraints (0 while the method stays feasible).
    pub constraint_violation: f64,
    pub step_size: f64,
    pub forward_passes: usize,
    pub adjoint_passes: usize,
    /// Barrier parameter μ and the KKT error.
    pub mu: f64,
    pub kkt_error: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub enum StepStatus {
    Continue,
    Converged,
    /// Stopped with a reason: iteration cap, wall clock, cancelled, no progress...
    Stopped(String),
}

#[derive(Debug, Clone, PartialEq)]
pub enum SolveError {
    /// Nonsensical limits (Q_max ≤ 0, P_max < 0, ...).
    InvalidLimits(String),
    /// No feasible starting control could be found.
    Infeasible(String),
    /// The given controls cannot be evaluated (no release, ...).
    Evaluation(String),
    /// A linear system could not be solved.
    Numerical(String),
}

impl std::fmt::Display for SolveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SolveError::InvalidLimits(s) => write!(f, "invalid limits: {s}"),
            SolveError::Infeasible(s) => write!(f, "infeasible: {s}"),
            SolveError::Evaluation(s) => write!(f, "cannot evaluate the controls: {s}"),
            SolveError::Numerical(s) => write!(f, "numerical failure: {s}"),
        }
    }
}

impl std::error::Error for SolveError {}

/// The state trajectory up to the release: `t_s[k] = k Δt` for k = 0..=j; `tau[k]` held over
/// [t_k, t_{k+1}); states at t_k; `power[k] = tau[k]·qm_dot[k]`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trajectory {
    pub t_s: Vec<f64>,
    pub tau: Vec<f64>,
    pub qm_dot: Vec<f64>,
    pub power: Vec<f64>,
    pub q1: Vec<f64>,
    pub q2: Vec<f64>,
    pub qm: Vec<f64>,
    pub q1_dot: Vec<f64>,
    pub q2_dot: Vec<f64>,
    pub ball_x_m: Vec<f64>,
    pub ball_y_m: Vec<f64>,
}

/// A limit checked pointwise on the solution.
#[derive(Clone, Debug, PartialEq)]
pub struct Margin {
    pub name: String,
    pub limit: f64,
    pub peak: f64,
    pub margin: f64,
    pub worst_time_s: f64,
}

#[derive(Clone, Debug)]
pub struct Solution {
    pub controls: Controls,
    pub distance_m: f64,
    pub t_r_s: f64,
    pub x_r_m: f64,
    pub release_speed_mps: f64,
    pub release_angle_deg: f64,
    pub max_qm_dot: f64,
    pub max_tau: f64,
    pub max_power: f64,
    pub trajectory: Trajectory,
    pub margins: Vec<Margin>,
    pub iterations: usize,
    pub converged: bool,
    pub warnings: Vec<String>,
    /// Release grid index j and weight β.
    pub release_step: usize,
    pub release_beta: f64,
    pub forward_passes: usize,
    pub adjoint_passes: usize,
    /// Which start produced this solution (multi-start), e.g. "backward ramp".
    pub start_label: String,
    /// Lᵖ bound factors used (1 = the paper's (30); < 1 after a pointwise repair).
    pub lp_tighten: [f64; 2],
    /// Why the optimiser stopped.
    pub stop_reason: String,
}

/// Reject nonsensical limits with a clear reason.
pub fn validate_limits(limits: &Limits, tau0: f64) -> Result<(), SolveError> {
    let bad = |what: &str, v: f64, exp: &str| {
        Err(SolveError::InvalidLimits(format!(
            "{what} = {v}: expected {exp}"
        )))
    };
    if !(limits.qm_dot_max_rad_s.is_finite() && limits.qm_dot_max_rad_s > 0.0) {
        return bad(
            "Q_max",
            limits.qm_dot_max_rad_s,
            "a motor speed limit > 0 rad/s (with Q_max = 0 the motor cannot move and no throw exists)",
        );
    }
    if !(limits.power_max_w.is_finite() && limits.power_max_w > 0.0) {
        return bad("P_max", limits.power_max_w, "a power limit > 0 W");
    }
    if !(limits.tau_max_nm.is_finite() && limits.tau_max_nm > tau0.abs()) {
        return bad(
            "τ̄",
            limits.tau_max_nm,
            &format!("a torque limit > |τ0| = {}", tau0.abs()),
        );
    }
    if !(limits.tau_rate_max_nm_per_s.is_finite() && limits.tau_rate_max_nm_per_s > 0.0) {
        return bad(
            "C_τ",
            limits.tau_rate_max_nm_per_s,
            "a torque rate limit > 0 Nm/s",
        );
    }
    if let Some(r) = limits.spring_range_rad
        && !(r.is_finite() && r > 0.0)
    {
        return bad("spring range", r, "an angle > 0 rad");
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// L-BFGS in compact form with the η-metric: B0 = σ M0, M0 = blockdiag(Dᵀ D, 1) where D is the
// difference operator τ ↦ η. In η-coordinates M0 is the identity, so the quasi-Newton model
// starts from the paper's parameterisation (25) (smooth torque corrections) while the
// variables stay τ (whose bounds (26) are then a box and a bidiagonal operator).
// B = B0 − W Mid⁻¹ Wᵀ, W = [B0 S, Y], Mid = [[Sᵀ B0 S, L], [Lᵀ, −D]] (Byrd–Nocedal–Schnabel).

/// M0 v.
fn m0_apply(v: &[f64]) -> Vec<f64> {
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
fn m0_solve(v: &[f64]) -> Vec<f64> {
    let n1 = v.len();
    let (d, off) = m0_parts(n1, 1.0);
    Tridiag::new(d, off).solve(v)
}

fn m0_parts(n1: usize, sigma: f64) -> (Vec<f64>, Vec<f64>) {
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

/// Dense LU with partial pivoting for the small (≤ ~100) systems of the method; avoids the
/// thread-pool overhead of a general library on matrices this size.
#[derive(Clone)]
struct SmallLu {
    n: usize,
    a: Vec<f64>,
    piv: Vec<usize>,
}

impl SmallLu {
    fn new(n: usize, mut a: Vec<f64>) -> Self {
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
    fn solve(&self, b: &[f64]) -> Vec<f64> {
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

struct Lbfgs {
    mem: usize,
    s: VecDeque<Vec<f64>>,
    y: VecDeque<Vec<f64>>,
    sigma: f64,
    /// Cached compact form (W columns, Mid row-major, LU of Mid).
    cache: Option<(Vec<Vec<f64>>, Vec<f64>, SmallLu)>,
}

impl Lbfgs {
    fn new(mem: usize, sigma: f64) -> Self {
        Self {
            mem,
            s: VecDeque::new(),
            y: VecDeque::new(),
            sigma,
            cache: None,
        }
    }
    fn refresh(&mut self) {
        let (w, mid) = self.compact_build();
        let m2 = w.len();
        let flat: Vec<f64> = (0..m2 * m2).map(|i| mid[(i / m2, i % m2)]).collect();
        let lu = SmallLu::new(m2, flat.clone());
        self.cache = Some((w, flat, lu));
    }
    /// W (columns), Mid (row-major) and its LU (B = σM0 − W Mid⁻¹ Wᵀ).
    fn compact(&self) -> (&[Vec<f64>], &[f64], Option<&SmallLu>) {
        match &self.cache {
            Some((w, m, lu)) => (w, m, Some(lu)),
            None => (&[], &[], None),
        }
    }
    fn compact_build(&self) -> (Vec<Vec<f64>>, Mat<f64>) {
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
        for i in 0..m {
            for k in 0..m {
                mid[(i, k)] = dot(&self.s[i], &w[k]);
                if i > k {
                    let l = dot(&self.s[i], &self.y[k]);
                    mid[(i, m + k)] = l;
                    mid[(m + k, i)] = l;
                }
            }
            mid[(m + i, m + i)] = -dot(&self.s[i], &self.y[i]);
        }
        (w, mid)
    }
    /// B v.
    fn apply(&self, v: &[f64]) -> Vec<f64> {
        let mut out: Vec<f64> = m0_apply(v).iter().map(|x| self.sigma * x).collect();
        let (w, _, lu) = self.compact();
        let Some(lu) = lu else {
            return out;
        };
        let wtv: Vec<f64> = w.iter().map(|c| dot(c, v)).collect();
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
    fn update(&mut self, s: Vec<f64>, mut y: Vec<f64>) {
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

// ---------------------------------------------------------------------------------------------

/// One evaluated iterate.
#[derive(Clone)]
struct Point {
    x: Vec<f64>,
    f: f64,
    /// Normalised nonlinear constraints, c ≤ 0 feasible.
    c: Vec<f64>,
    grad_f: Vec<f64>,
    jac: StructJac,
    release: (usize, f64, f64),
}

/// The interior-point state machine: call [`Optimizer::step`] until it stops.
pub struct Optimizer {
    ocp: Ocp,
    opts: SolveOptions,
    pt: Point,
    lo: Vec<f64>,
    hi: Vec<f64>,
    rate: f64,
    z_lo: Vec<f64>,
    z_hi: Vec<f64>,
    z_rlo: Vec<f64>,
    z_rhi: Vec<f64>,
    z_n: Vec<f64>,
    mu: f64,
    lbfgs: Lbfgs,
    iteration: usize,
    forward_passes: usize,
    adjoint_passes: usize,
    last_step: f64,
    kkt: f64,
    converged: bool,
    started: Instant,
    controls: Controls,
    done: Option<StepStatus>,
    stall: usize,
    history: Vec<f64>,
    stop_reason: String,
    /// The latest iterate on the other side of a release-index change (j ± 1), for the
    /// nonsmooth stationarity test at a kink (see [`Optimizer::kkt_error`]).
    other_side: Option<Point>,
    /// Plain L-BFGS steps (no truncated Newton) up to this iteration, after a failed line
    /// search.
    cg_off_until: usize,
    /// Last scaled stationarity and complementarity errors (μ = 0).
    kkt_stat: f64,
    kkt_comp: f64,
    /// Grid points the release has been pinned to so far (see [`Optimizer::try_pin`]).
    pins_tried: Vec<usize>,
    /// Release index j of the last accepted iterates (zig-zag detection for pinning).
    j_history: VecDeque<usize>,
}

/// The other side's sample must be this close to the iterate (max-norm in Nm for τ, m for x_r).
const KINK_RADIUS: f64 = 1e-6;
/// An iterate with β < KINK_BETA or β > 1 − KINK_BETA counts as sitting on the kink of the
/// grid point next to it (the release line is then within KINK_BETA·|Δx| ≲ 3e-6 m of it).
const KINK_BETA: f64 = 1e-4;

/// Pinning the release to a segment (see [`Optimizer::try_pin`]): once μ ≤ `PIN_MU`, when the
/// release index changed at least twice over the last `PIN_WINDOW` iterates; at most
/// `MAX_PINS` segments per run.
const PIN_MU: f64 = 1e-3;
const MAX_PINS: usize = 12;
const PIN_WINDOW: usize = 10;
/// A pinned solution with β within SNAP_BETA of 0 or 1 is on that grid point (see
/// [`Optimizer::unpin`]); 1e-3 of one step's ball travel is ≲ 25 µm of release line.
const SNAP_BETA: f64 = 1e-3;

const KAPPA_EPS: f64 = 10.0; // barrier problem tolerance factor (IPOPT's κ_ε)
const TAU_MIN: f64 = 0.99; // fraction to the boundary
const KAPPA_N: f64 = 10.0; // nonlinear duals stay within [μ/(κ s), κ μ/s]
const CG_REL_TOL: f64 = 0.1; // truncated Newton: relative (preconditioned) residual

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

    fn from_start(ocp: Ocp, start: Controls, opts: SolveOptions) -> Result<Self, SolveError> {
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
    fn kkt_error(&self, mu: f64) -> f64 {
        let (stat, comp) = self.kkt_parts(mu);
        stat.max(comp)
    }

    /// (stationarity, complementarity) of [`Optimizer::kkt_error`], both scaled.
    fn kkt_parts(&self, mu: f64) -> (f64, f64) {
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
    fn grad_lagrangian(&self, pt: &Point, z_n: &[f64], linear: bool) -> Vec<f64> {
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

    fn barrier(&self, pt: &Point, mu: f64) -> f64 {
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

    /// Pin the release to the iterate's segment once the barrier is small and the iterates
    /// zig-zag across a grid point (the release index j changed at least twice over the last
    /// `PIN_WINDOW` iterates).
    ///
    /// The optima of (33) often sit on a kink of the release interpolation (28): for fixed
    /// torques J is a smooth function of the release state along the polyline Θ_0, Θ_1, ...,
    /// so its maximum over t_r tends to a vertex. Across the kink the free problem's iterates
    /// zig-zag (row 1: D from 13.450 to 13.464 m over 300 iterations). Pinned to segment m
    /// ([`Ocp::pin_release`]: j = m, the interpolation extended, 0 ≤ β ≤ 1 as constraints) the
    /// problem is smooth and a vertex optimum is an active β bound; once it is solved,
    /// [`Optimizer::unpin`] returns to the free problem at the same point (snapped onto the
    /// grid point if a β bound is active) and the Clarke test decides. If it fails with both
    /// one-sided x_r-slopes agreeing, [`Optimizer::pin_neighbour`] pins the segment they point
    /// to; otherwise the free iteration continues (at most `MAX_PINS` segments per run).
    fn try_pin(&mut self) {
        if self.ocp.pin_release.is_some() || self.mu > PIN_MU || self.pins_tried.len() >= MAX_PINS {
            return;
        }
        // zig-zag: the release index changed at least twice over the last PIN_WINDOW iterates
        let changes = self
            .j_history
            .iter()
            .zip(self.j_history.iter().skip(1))
            .filter(|(a, b)| a != b)
            .count();
        if changes < 2 {
            return;
        }
        let m = self.pt.release.0;
        if self.pins_tried.contains(&m) {
            return;
        }
        self.j_history.clear();
        self.pins_tried.push(m);
        self.ocp.pin_release = Some(m);
        self.forward_passes += 1;
        self.adjoint_passes += 1;
        match evaluate_point(&self.ocp, &self.pt.x, true) {
            Ok(p) if p.c.iter().all(|c| *c < 0.0) => {
                self.switch_problem(p, &format!("pin segment {m}"));
                self.other_side = None;
            }
            _ => self.ocp.pin_release = None,
        }
    }

    /// At a grid point v (free iterate with β = 0 on segment v, `other_side` on segment v − 1)
    /// that fails the Clarke test because both one-sided x_r-slopes of the Lagrangian have the
    /// same sign: pin the segment they point to (v − 1 if J improves with a larger x_r, an
    /// earlier release; v if with a smaller one), the release line moved 1 % into it. True if
    /// pinned.
    fn pin_neighbour(&mut self) -> bool {
        let n = self.ocp.n;
        let Some(o) = &self.other_side else {
            return false;
        };
        let (v, beta, _) = self.pt.release;
        let g_here = self.grad_lagrangian(&self.pt, &self.z_n, true)[n];
        let g_other = self.grad_lagrangian(o, &self.z_n, true)[n];
        if beta != 0.0 || g_here * g_other <= 0.0 {
            return false;
        }
        let target = if g_here < 0.0 { v.wrapping_sub(1) } else { v };
        if target == usize::MAX || self.pins_tried.contains(&target) {
            return false;
        }
        // ball positions at the segment's ends
        self.forward_passes += 1;
        let steps = (target + 2).min(n);
        let fwd = simulate_heun(
            &self.ocp.model,
            &self.ocp.x0,
            &self.pt.x[..steps],
            self.ocp.dt,
            f64::NAN,
            true,
        );
        let (Some(a), Some(b)) = (fwd.states.get(target), fwd.states.get(target + 1)) else {
            return false;
        };
        let (xa, xb) = (
            self.ocp.model.ball_position(a).0,
            self.ocp.model.ball_position(b).0,
        );
        let into = if target < v { 0.99 } else { 0.01 };
        let mut x = self.pt.x.clone();
        x[n] = xa + into * (xb - xa);
        self.pins_tried.push(target);
        self.ocp.pin_release = Some(target);
        self.forward_passes += 1;
        self.adjoint_passes += 1;
        match evaluate_point(&self.ocp, &x, true) {
            Ok(p) if p.c.iter().all(|c| *c < 0.0) => {
                self.switch_problem(p, &format!("pin neighbour segment {target} of {v}"));
                self.other_side = None;
                true
            }
            _ => {
                self.ocp.pin_release = None;
                false
            }
        }
    }

    /// Continue from `p`, evaluated in the problem just switched to (pinned or free): the two
    /// segment constraints' duals on the central path, a fresh quasi-Newton model (the
    /// Hessian is another one) and stall history.
    fn switch_problem(&mut self, p: Point, what: &str) {
        if std::env::var_os("PITCH_DEBUG").is_some() {
            eprintln!(
                "{what} at it {}: f {} -> {}",
                self.iteration, self.pt.f, p.f
            );
        }
        let nc = p.c.len();
        for i in nc - 2..nc {
            self.z_n[i] = self.mu / -p.c[i];
        }
        self.pt = p;
        self.lbfgs = Lbfgs::new(self.opts.memory.max(1), self.lbfgs.sigma);
        self.history.clear();
    }

    /// Back from the pinned problem to the free one at the same point, with x_r snapped onto
    /// the grid point when a β bound is active (β within `SNAP_BETA` of 0 or 1). False if that
    /// point is not the same release in the free problem (the iterate stays pinned).
    fn unpin(&mut self) -> bool {
        let Some(m) = self.ocp.pin_release.take() else {
            return false;
        };
        self.forward_passes += 1;
        self.adjoint_passes += 1;
        // the same point in the free problem (the same release for β ∈ [0, 1)); a segment
        // constraint that is active (β within SNAP_BETA of 0 or 1) is taken as sitting on the
        // grid point, the release line moved onto it exactly, so the Clarke test sees the kink
        let n = self.ocp.n;
        let mut x = self.pt.x.clone();
        let beta = self.pt.release.1;
        if !(SNAP_BETA..=1.0 - SNAP_BETA).contains(&beta) {
            let k = if beta < SNAP_BETA { m } else { m + 1 };
            let steps = (k + 1).min(n);
            self.forward_passes += 1;
            let fwd = simulate_heun(
                &self.ocp.model,
                &self.ocp.x0,
                &x[..steps],
                self.ocp.dt,
                f64::NAN,
                true,
            );
            if let Some(st) = fwd.states.get(k) {
                x[n] = self.ocp.model.ball_position(st).0;
            }
        }
        match evaluate_point(&self.ocp, &x, true) {
            Ok(p) if p.c.iter().all(|c| *c < 0.0) && (p.release.0 == m || p.release.0 == m + 1) => {
                self.switch_problem(p, &format!("unpin segment {m}"));
                self.other_side = self.kink_sample();
                true
            }
            _ => {
                self.ocp.pin_release = Some(m);
                false
            }
        }
    }

    /// At a kink (β within `KINK_BETA` of 0 or 1): the same torques with the release line moved
    /// just across the grid point, i.e. the one-sided gradient from the neighbouring segment.
    fn kink_sample(&mut self) -> Option<Point> {
        if self.ocp.pin_release.is_some() {
            return None;
        }
        let (j, beta, _) = self.pt.release;
        let n = self.ocp.n;
        let side = if beta < KINK_BETA {
            j
        } else if beta > 1.0 - KINK_BETA {
            j + 1
        } else {
            return None;
        };
        // the ball's x at that grid point (the first-crossing rule is x_{k+1} < x_r ≤ x_k)
        let fwd = simulate_heun(
            &self.ocp.model,
            &self.ocp.x0,
            &self.pt.x[..n],
            self.ocp.dt,
            self.pt.x[n],
            true,
        );
        let xk = self.ocp.model.ball_position(fwd.states.get(side)?).0;
        let tiny = 1e-12 * (1.0 + xk.abs());
        let mut x = self.pt.x.clone();
        x[n] = if side == j { xk + tiny } else { xk - tiny };
        self.forward_passes += 2;
        self.adjoint_passes += 1;
        let p = evaluate_point(&self.ocp, &x, true).ok()?;
        (p.release.0.abs_diff(j) == 1).then_some(p)
    }

    /// Truncated Newton: solve K dx = rhs with K = ∇²L + Σ-terms by preconditioned CG, ∇²L v
    /// by a forward difference of the adjoint gradient of the Lagrangian (one forward and one
    /// adjoint pass per product), the L-BFGS Newton matrix as preconditioner. Stops at
    /// negative curvature or when the preconditioned residual fell by `CG_REL_TOL`; from the
    /// zero start every CG iterate is a descent direction of φ_μ, and with no CG progress the
    /// L-BFGS step is returned.
    fn newton_cg(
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
            let pt = evaluate_point(&me.ocp, &xt, true).ok()?;
            if pt.release.0 != j0 {
                return None; // the release index moved: the derivative kinks there
            }
            let g1 = me.grad_lagrangian(&pt, &me.z_n, false);
            let mut out: Vec<f64> = g1.iter().zip(&g0).map(|(a, b)| (a - b) / eps).collect();
            // barrier terms of the linear constraints (tridiagonal) and of the nonlinear ones
            let nt = n1 - 1;
            for k in 0..nt {
                let mut t = td[k] * v[k];
                if k > 0 {
                    t += toff[k] * v[k - 1];
                }
                if k + 1 < nt {
                    t += toff[k + 1] * v[k + 1];
                }
                out[k] += t;
            }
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
        for _ in 0..self.opts.newton_cg_iterations {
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

    /// Second-order correction for the trial `trial` = x + αd: the corrected point, if the
    /// correction keeps the linear constraints strictly feasible.
    fn second_order_correction(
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

    fn finish(&mut self, s: StepStatus) -> StepStatus {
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

fn lin_slacks(
    x: &[f64],
    lo: &[f64],
    hi: &[f64],
    tau0: f64,
    rate: f64,
) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = x.len() - 1;
    let slo = x.iter().zip(lo).map(|(a, b)| a - b).collect();
    let shi = x.iter().zip(hi).map(|(a, b)| b - a).collect();
    let d: Vec<f64> = (0..n)
        .map(|k| x[k] - if k > 0 { x[k - 1] } else { tau0 })
        .collect();
    let srlo = d.iter().map(|v| v + rate).collect();
    let srhi = d.iter().map(|v| rate - v).collect();
    (slo, shi, srlo, srhi)
}

fn evaluate_point(ocp: &Ocp, x: &[f64], with_grad: bool) -> Result<Point, EvalError> {
    let ground = ocp.release_above_ground;
    let n = ocp.n;
    let tau = &x[..n];
    let x_r = x[n];
    let ev = ocp.evaluate(tau, x_r)?;
    let (c, jac, grad_f) = match ocp.mode {
        Mode::Lp => {
            let scales = ocp.lp_scales();
            let mut c: Vec<f64> = ev.g_raw.iter().zip(&scales).map(|(g, s)| g / s).collect();
            c.push(-ev.rise_m_per_s / RISE_SCALE_M_PER_S);
            if ground {
                c.push(-ev.release_height_m / HEIGHT_SCALE_M);
            }
            c.push(-ev.crossing_gap_m / GAP_SCALE_M);
            c.extend(segment_constraints(ocp, ev.beta));
            if with_grad {
                let grads = ocp.gradients(&ev, tau);
                let ng = scales.len();
                // grads: [J, G.., rise, height, crossing gap, β]
                let mut sc: Vec<(usize, f64)> = scales
                    .iter()
                    .enumerate()
                    .map(|(i, s)| (1 + i, 1.0 / s))
                    .collect();
                sc.push((ng + 1, -1.0 / RISE_SCALE_M_PER_S));
                if ground {
                    sc.push((ng + 2, -1.0 / HEIGHT_SCALE_M));
                }
                sc.push((ng + 3, -1.0 / GAP_SCALE_M));
                // β ≥ 0 and β ≤ 1 of a pinned segment (zero rows when free)
                let on = if ocp.pin_release.is_some() { 1.0 } else { 0.0 };
                sc.push((ng + 4, -on));
                sc.push((ng + 4, on));
                let rows: Vec<Vec<f64>> = sc
                    .iter()
                    .map(|&(i, s)| flat(&grads[i]).iter().map(|v| v * s).collect())
                    .collect();
                let entries = (0..rows.len()).map(|i| (i, 1.0, 0, 0.0)).collect();
                (c, StructJac { rows, entries }, flat(&grads[0]))
            } else {
                (c, StructJac::default(), Vec::new())
            }
        }
        Mode::Exact => {
            let mut pw = ocp.pointwise(&ev, tau, with_grad);
            let nrow0 = pw.jac.rows.len();
            pw.values.push(-ev.rise_m_per_s / RISE_SCALE_M_PER_S);
            pw.jac.entries.push((nrow0, 1.0, 0, 0.0));
            if ground {
                pw.values.push(-ev.release_height_m / HEIGHT_SCALE_M);
                pw.jac.entries.push((nrow0 + 1, 1.0, 0, 0.0));
            }
            let nrow_p = nrow0 + 1 + usize::from(ground);
            pw.values.push(-ev.crossing_gap_m / GAP_SCALE_M);
            pw.jac.entries.push((nrow_p, 1.0, 0, 0.0));
            let nrow_b = nrow_p + 1;
            let sb = segment_constraints(ocp, ev.beta);
            pw.values.extend(sb);
            let on = if ocp.pin_release.is_some() { 1.0 } else { 0.0 };
            pw.jac.entries.push((nrow_b, -on, 0, 0.0));
            pw.jac.entries.push((nrow_b, on, 0, 0.0));
            let gf = if with_grad {
                let grads = ocp.gradients(&ev, tau);
                let nf = grads.len();
                // grads: [J, G.., rise, height, crossing gap, β]
                let i_rise = nf - 4;
                let rise = flat(&grads[i_rise]);
                pw.jac
                    .rows
                    .push(rise.iter().map(|v| -v / RISE_SCALE_M_PER_S).collect());
                if ground {
                    let h = flat(&grads[i_rise + 1]);
                    pw.jac
                        .rows
                        .push(h.iter().map(|v| -v / HEIGHT_SCALE_M).collect());
                }
                let gap = flat(&grads[i_rise + 2]);
                pw.jac
                    .rows
                    .push(gap.iter().map(|v| -v / GAP_SCALE_M).collect());
                pw.jac.rows.push(flat(&grads[nf - 1]));
                flat(&grads[0])
            } else {
                Vec::new()
            };
            (pw.values, pw.jac, gf)
        }
    };
    Ok(Point {
        x: x.to_vec(),
        f: ev.objective,
        c,
        grad_f,
        jac,
        release: (ev.j, ev.beta, ev.t_r),
    })
}

/// The segment constraints −β ≤ 0, β − 1 ≤ 0 of a release pinned to one segment of (28)
/// ([`Ocp::pin_release`]); inactive constants (−1) when the release is free.
fn segment_constraints(ocp: &Ocp, beta: f64) -> [f64; 2] {
    if ocp.pin_release.is_some() {
        [-beta, beta - 1.0]
    } else {
        [-1.0, -1.0]
    }
}

/// Normalisation of the rising condition (27): 1 m/s of vertical ball speed.
const RISE_SCALE_M_PER_S: f64 = 1.0;
/// Normalisation of the release-height constraint: 1 m.
const HEIGHT_SCALE_M: f64 = 1.0;
/// Normalisation of the no-earlier-crossing constraint: 1 m, as for the release height. (A
/// normalisation on the scale of the margins themselves, 1 mm or 1 cm, made the Newton system
/// badly scaled: Table 2 rows 7 and 9 stalled at the iteration cap.)
const GAP_SCALE_M: f64 = 1.0;

fn flat(g: &Gradient) -> Vec<f64> {
    let mut v = g.tau.clone();
    v.push(g.x_r);
    v
}

/// Tridiagonal T over τ (diag `d`, off-diagonal `e`, e[k] couples k−1 and k) plus the scalar
/// x_r entry, factored once (Thomas algorithm).
struct Tridiag {
    diag: Vec<f64>,
    off: Vec<f64>,
    c: Vec<f64>,
    m: Vec<f64>,
}

impl Tridiag {
    fn new(diag: Vec<f64>, off: Vec<f64>) -> Self {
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
    fn solve(&self, b: &[f64]) -> Vec<f64> {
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

fn tridiag_parts(sigma: f64, sig_box: &[f64], sig_rate: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let n1 = sig_box.len();
    let (mut d, mut off) = m0_parts(n1, sigma);
    for (di, s) in d.iter_mut().zip(sig_box) {
        *di += s;
    }
    for (k, &w) in sig_rate.iter().enumerate() {
        d[k] += w;
        if k > 0 {
            d[k - 1] += w;
            off[k] -= w;
        }
    }
    (d, off)
}

/// A factored Newton matrix K = B + Σ-terms, applied as K⁻¹.
enum Factor {
    /// Woodbury on tridiagonal + low rank: K⁻¹ r = T⁻¹r − T⁻¹U cap⁻¹ Uᵀ T⁻¹ r.
    LowRank {
        t: Tridiag,
        u: Vec<Vec<f64>>,
        tu: Vec<Vec<f64>>,
        cap: SmallLu,
    },
    Dense(faer::linalg::solvers::Llt<f64>),
}

impl Factor {
    fn solve(&self, r: &[f64]) -> Result<Vec<f64>, SolveError> {
        let out = match self {
            Factor::LowRank { t, u, tu, cap } => {
                let tr = t.solve(r);
                let k = u.len();
                let mut x = tr.clone();
                if k > 0 {
                    let rhs: Vec<f64> = u.iter().map(|c| dot(c, &tr)).collect();
                    let sol = cap.solve(&rhs);
                    for (i, c) in tu.iter().enumerate() {
                        let s = sol[i];
                        for (xi, ci) in x.iter_mut().zip(c) {
                            *xi -= s * ci;
                        }
                    }
                }
                x
            }
            Factor::Dense(llt) => {
                let n1 = r.len();
                let rhs = Mat::<f64>::from_fn(n1, 1, |i, _| r[i]);
                let x = llt.solve(&rhs);
                (0..n1).map(|i| x[(i, 0)]).collect()
            }
        };
        if out.iter().all(|v| v.is_finite()) {
            Ok(out)
        } else {
            Err(SolveError::Numerical(
                "Newton system gave a non-finite step".into(),
            ))
        }
    }
}

/// Lᵖ mode: K = T + W K_L Wᵀ + Jᵀ Σ J with T tridiagonal and few constraint rows (Woodbury).
fn factor_lowrank(
    lb: &Lbfgs,
    sig_box: &[f64],
    sig_rate: &[f64],
    jac: &StructJac,
    sig_n: &[f64],
) -> Result<Factor, SolveError> {
    let (d, off) = tridiag_parts(lb.sigma, sig_box, sig_rate);
    let t = Tridiag::new(d, off);
    let (w, mid, _) = lb.compact();
    let mw = w.len();
    // U = [W, Jᵀ √Σ]; C⁻¹ = blockdiag(−Mid, I)
    let mut u: Vec<Vec<f64>> = w.to_vec();
    for (ci, &(row, a, _, _)) in jac.entries.iter().enumerate() {
        let s = sig_n[ci].sqrt() * a;
        u.push(jac.rows[row].iter().map(|v| v * s).collect());
    }
    let k = u.len();
    let tu: Vec<Vec<f64>> = u.iter().map(|c| t.solve(c)).collect();
    let mut cap = vec![0.0; k * k];
    for i in 0..k {
        for jj in i..k {
            let cinv = if i < mw && jj < mw {
                -mid[i * mw + jj]
            } else if i == jj {
                1.0
            } else {
                0.0
            };
            let v = cinv + dot(&u[i], &tu[jj]);
            cap[i * k + jj] = v;
            cap[jj * k + i] = v;
        }
    }
    let cap = SmallLu::new(k, cap);
    Ok(Factor::LowRank { t, u, tu, cap })
}

/// Woodbury on T + U C Uᵀ with U = [W, extra columns], C = blockdiag(−Mid⁻¹, diag(sign)).
fn woodbury(
    t: Tridiag,
    lb: &Lbfgs,
    extra: Vec<Vec<f64>>,
    sign: &[f64],
) -> Result<Factor, SolveError> {
    let (w, mid, _) = lb.compact();
    let mw = w.len();
    let mut u: Vec<Vec<f64>> = w.to_vec();
    u.extend(extra);
    let k = u.len();
    let tu: Vec<Vec<f64>> = u.iter().map(|c| t.solve(c)).collect();
    // Uᵀ T⁻¹ U as one matrix product (one thread: the method is sequential by design)
    let n1 = t.diag.len();
    let um = Mat::<f64>::from_fn(n1, k, |i, c| u[c][i]);
    let tum = Mat::<f64>::from_fn(n1, k, |i, c| tu[c][i]);
    let mut g = Mat::<f64>::zeros(k, k);
    faer::linalg::matmul::matmul(
        g.as_mut(),
        faer::Accum::Replace,
        um.transpose(),
        tum.as_ref(),
        1.0,
        faer::Par::Seq,
    );
    let mut cap = vec![0.0; k * k];
    for i in 0..k {
        for jj in i..k {
            let cinv = if i < mw && jj < mw {
                -mid[i * mw + jj]
            } else if i == jj {
                sign[i - mw]
            } else {
                0.0
            };
            // symmetrised (T⁻¹ is symmetric)
            let v = cinv + 0.5 * (g[(i, jj)] + g[(jj, i)]);
            cap[i * k + jj] = v;
            cap[jj * k + i] = v;
        }
    }
    let cap = SmallLu::new(k, cap);
    Ok(Factor::LowRank { t, u, tu, cap })
}

/// Relative cut-off for the pointwise constraint rows kept in the low-rank part of exact mode's
/// Newton matrix (the rest keep only their exact tridiagonal part, see [`factor_structured`]).
const EXACT_ROW_KEEP: f64 = 1e-7;

/// Exact mode without a dense matrix. Every pointwise constraint c has the gradient
/// w_c = α_c V_r + β_c e_i (V_r the sensitivity row ∇q̇m(t_k) or ∇(qm − q1)(t_k), e_i a torque
/// direction). Grouped by row, Σ_c σ_c w_c w_cᵀ = A_r ũ ũᵀ + [diag(D_r) − b_r b_rᵀ/A_r] with
/// A_r = Σσα², b_r = Σσαβ e_i, D_r = Σσβ² e_i e_iᵀ and ũ = V_r + b_r/A_r — exactly. The bracket is
/// positive semidefinite (Cauchy–Schwarz) and, for a grid row, lives on the two adjacent torques
/// τ_{k−1}, τ_k: it goes into the tridiagonal part T exactly (otherwise, for the release row, as
/// a negative rank-one Woodbury column). The rank-one terms A_r ũ ũᵀ of the active and
/// near-active constraints (the barrier weight σ = z/s of an inactive one is ~10⁸ times
/// smaller) go into the Woodbury low-rank part together with the L-BFGS columns; those below
/// `EXACT_ROW_KEEP` of the largest are left out — a positive semidefinite omission, so the
/// matrix stays positive definite and the step a descent direction of the barrier function,
/// which the line search checks anyway. Cost O(N·r²) for r kept rows instead of O(N³).
fn factor_structured(
    lb: &Lbfgs,
    sig_box: &[f64],
    sig_rate: &[f64],
    jac: &StructJac,
    sig_n: &[f64],
    keep: f64,
) -> Result<Factor, SolveError> {
    let n1 = sig_box.len();
    let (mut d, mut off) = tridiag_parts(lb.sigma, sig_box, sig_rate);
    let nr = jac.rows.len();
    let mut a = vec![0.0; nr];
    let mut b: Vec<Vec<(usize, f64)>> = vec![Vec::new(); nr];
    for (ci, &(row, al, idx, be)) in jac.entries.iter().enumerate() {
        let wgt = sig_n[ci];
        a[row] += wgt * al * al;
        if be != 0.0 {
            d[idx] += wgt * be * be;
            let v = wgt * al * be;
            match b[row].iter_mut().find(|e| e.0 == idx) {
                Some(e) => e.1 += v,
                None => b[row].push((idx, v)),
            }
        }
    }
    let mut cand: Vec<(usize, f64)> = Vec::new();
    let mut neg: Vec<Vec<f64>> = Vec::new();
    for r in 0..nr {
        if a[r] <= 0.0 {
            continue;
        }
        let br = &b[r];
        let adjacent = match br.len() {
            0 | 1 => true,
            2 => br[0].0.abs_diff(br[1].0) == 1,
            _ => false,
        };
        if adjacent {
            for &(i, v) in br {
                d[i] -= v * v / a[r];
            }
            if br.len() == 2 {
                let hi = br[0].0.max(br[1].0);
                off[hi] -= br[0].1 * br[1].1 / a[r];
            }
        } else {
            let mut col = vec![0.0; n1];
            let s = 1.0 / a[r].sqrt();
            for &(i, v) in br {
                col[i] += v * s;
            }
            neg.push(col);
        }
        // weight of the rank-one term: A ‖ũ‖²
        let mut nrm = dot(&jac.rows[r], &jac.rows[r]);
        for &(i, v) in br {
            let u = jac.rows[r].get(i).copied().unwrap_or(0.0);
            nrm += 2.0 * u * v / a[r] + v * v / (a[r] * a[r]);
        }
        cand.push((r, a[r] * nrm));
    }
    let wmax = cand.iter().fold(0.0f64, |m, c| m.max(c.1));
    let mut extra = Vec::new();
    let mut sign = Vec::new();
    for &(r, wgt) in &cand {
        if wgt < keep * wmax {
            continue;
        }
        let s = a[r].sqrt();
        let mut col: Vec<f64> = jac.rows[r].iter().map(|v| v * s).collect();
        col.resize(n1, 0.0);
        for &(i, v) in &b[r] {
            col[i] += v / s;
        }
        extra.push(col);
        sign.push(1.0);
    }
    for col in neg {
        extra.push(col);
        sign.push(-1.0);
    }
    woodbury(Tridiag::new(d, off), lb, extra, &sign)
}

/// Exact mode, the former dense assembly and Cholesky (faer), O(N³) per iteration; kept as the
/// independent reference of `factor_structured` in the unit test.
#[cfg_attr(not(test), allow(dead_code))]
fn factor_dense(
    lb: &Lbfgs,
    sig_box: &[f64],
    sig_rate: &[f64],
    jac: &StructJac,
    sig_n: &[f64],
) -> Result<Factor, SolveError> {
    let n1 = sig_box.len();
    let (d, off) = tridiag_parts(lb.sigma, sig_box, sig_rate);
    let mut k = Mat::<f64>::zeros(n1, n1);
    for i in 0..n1 {
        k[(i, i)] = d[i];
        if i > 0 && i < n1 - 1 {
            k[(i - 1, i)] = off[i];
            k[(i, i - 1)] = off[i];
        }
    }
    // B − σM0 = −W Mid⁻¹ Wᵀ
    let (w, _, lu) = lb.compact();
    if let Some(lu) = lu {
        let m2 = w.len();
        let wm = Mat::<f64>::from_fn(n1, m2, |i, c| w[c][i]);
        let cols: Vec<Vec<f64>> = (0..m2)
            .map(|c| {
                lu.solve(
                    &(0..m2)
                        .map(|r| f64::from(u8::from(r == c)))
                        .collect::<Vec<_>>(),
                )
            })
            .collect();
        let midinv = Mat::<f64>::from_fn(m2, m2, |r, c| cols[c][r]);
        let t = &wm * &midinv;
        let corr = &t * wm.transpose();
        for jj in 0..n1 {
            for i in 0..n1 {
                k[(i, jj)] -= corr[(i, jj)];
            }
        }
    }
    // Jᵀ Σ J with rows α V_r + β e_i
    let nr = jac.rows.len();
    let mut a = vec![0.0; nr];
    for (ci, &(row, al, idx, be)) in jac.entries.iter().enumerate() {
        let wgt = sig_n[ci];
        a[row] += wgt * al * al;
        if be != 0.0 {
            let v = wgt * al * be;
            let vr = &jac.rows[row];
            for i in 0..vr.len().min(n1) {
                let t = v * vr[i];
                if t != 0.0 {
                    k[(i, idx)] += t;
                    k[(idx, i)] += t;
                }
            }
            k[(idx, idx)] += wgt * be * be;
        }
    }
    let mut used = vec![false; n1];
    for row in &jac.rows {
        for (i, v) in row.iter().enumerate() {
            if *v != 0.0 {
                used[i] = true;
            }
        }
    }
    let cols: Vec<usize> = (0..n1).filter(|&i| used[i]).collect();
    if !cols.is_empty() && nr > 0 {
        let vs = Mat::<f64>::from_fn(nr, cols.len(), |rr, c| {
            a[rr].sqrt() * jac.rows[rr].get(cols[c]).copied().unwrap_or(0.0)
        });
        let g = vs.transpose() * &vs;
        for (jj, &cj) in cols.iter().enumerate() {
            for (ii, &ci) in cols.iter().enumerate() {
                k[(ci, cj)] += g[(ii, jj)];
            }
        }
    }
    // the dense form of the L-BFGS matrix can lose definiteness to rounding: regularise if so
    let dmax = (0..n1).fold(0.0f64, |a, i| a.max(k[(i, i)].abs()));
    let mut delta = 0.0;
    for _ in 0..6 {
        if delta > 0.0 {
            for i in 0..n1 {
                k[(i, i)] += delta;
            }
        }
        if let Ok(llt) = k.llt(Side::Lower) {
            return Ok(Factor::Dense(llt));
        }
        delta = if delta == 0.0 {
            1e-10 * dmax
        } else {
            delta * 100.0
        };
    }
    Err(SolveError::Numerical(
        "Newton matrix not positive definite even after regularisation".into(),
    ))
}

// ---------------------------------------------------------------------------------------------
// Starts, simulation, the multi-start driver.

/// The start (46): η_k = sign/6 Nm for k = 10..80 (1-based), else 0, and the release line that
/// throws farthest for that torque (a 1-D search over first crossings, ERRATA 5).
pub fn paper_start(ocp: &Ocp, sign: f64) -> Controls {
    let mut eta = vec![0.0; ocp.n];
    for k in 10..=80usize.min(ocp.n) {
        eta[k - 1] = sign / 6.0; // eq. (46)
    }
    let tau = tau_from_eta(ocp.tau0, &eta);
    let x_r = best_release_line(ocp, &tau).unwrap_or(0.0);
    Controls { eta, x_r_m: x_r }
}

/// For a fixed torque, the release line (on a grid over |x_r| ≤ l1 + l2) whose first admissible
/// crossing throws farthest while meeting the nonlinear constraints; `None` if none does.
pub fn best_release_line(ocp: &Ocp, tau: &[f64]) -> Option<f64> {
    let mut best: Option<(f64, f64)> = None;
    let m = 160;
    for i in 0..=m {
        let x_r = ocp.x_r_max * 0.98 * (2.0 * i as f64 / m as f64 - 1.0);
        if let Ok(ev) = ocp.evaluate(tau, x_r) {
            let feasible = match ocp.mode {
                Mode::Lp => ev.g_raw.iter().all(|g| *g < 0.0),
                Mode::Exact => ocp
                    .pointwise(&ev, tau, false)
                    .values
                    .iter()
                    .all(|c| *c < 0.0),
            };
            if feasible && best.is_none_or(|(d, _)| ev.distance_m() > d) {
                best = Some((ev.distance_m(), x_r));
            }
        }
    }
    best.map(|(_, x)| x)
}

/// Simulate given controls with Heun's method and report the throw, the margins of every
/// limit checked pointwise, and warnings (e.g. the spring leaving its fitted range).
pub fn simulate(
    profile: &PitcherProfile,
    controls: &Controls,
    limits: &Limits,
) -> Result<Solution, SolveError> {
    validate_limits(limits, profile.initial.tau0_nm)?;
    let ocp = Ocp::new(profile, limits, Mode::Lp);
    if controls.eta.len() != ocp.n {
        return Err(SolveError::Evaluation(format!(
            "{} torque increments given, the profile's grid has N = {}",
            controls.eta.len(),
            ocp.n
        )));
    }
    simulate_ocp(&ocp, controls)
}

fn simulate_ocp(ocp: &Ocp, controls: &Controls) -> Result<Solution, SolveError> {
    let tau = tau_from_eta(ocp.tau0, &controls.eta);
    simulate_tau(ocp, &tau, controls.x_r_m, controls)
}

impl Solution {
    /// A placeholder for controls that cannot be simulated (never expected for an iterate).
    fn unevaluable(controls: &Controls, why: String) -> Self {
        Solution {
            controls: controls.clone(),
            distance_m: f64::NAN,
            t_r_s: f64::NAN,
            x_r_m: controls.x_r_m,
            release_speed_mps: f64::NAN,
            release_angle_deg: f64::NAN,
            max_qm_dot: f64::NAN,
            max_tau: f64::NAN,
            max_power: f64::NAN,
            trajectory: Trajectory::default(),
            margins: Vec::new(),
            iterations: 0,
            converged: false,
            warnings: vec![format!("the controls cannot be simulated: {why}")],
            release_step: 0,
            release_beta: 0.0,
            forward_passes: 0,
            adjoint_passes: 0,
            start_label: String::new(),
            lp_tighten: [1.0, 1.0],
            stop_reason: why,
        }
    }
}

fn simulate_tau(
    ocp: &Ocp,
    tau: &[f64],
    x_r: f64,
    controls: &Controls,
) -> Result<Solution, SolveError> {
    let m = &ocp.model;
    let tau = tau.to_vec();
    let fwd = simulate_heun(m, &ocp.x0, &tau, ocp.dt, x_r, true);
    let Some(Release {
        j,
        beta,
        t_r_s,
        state: th_r,
        ..
    }) = fwd.release.clone()
    else {
        return Err(SolveError::Evaluation(EvalError::NoRelease.to_string()));
    };
    let Some((jv, _)) = m.landing(x_r, &th_r) else {
        return Err(SolveError::Evaluation(EvalError::NoLanding.to_string()));
    };
    let dt = ocp.dt;
    let mut tr = Trajectory::default();
    for k in 0..=j {
        let s = &fwd.states[k];
        let (bx, by) = m.ball_position(s);
        tr.t_s.push(k as f64 * dt);
        tr.tau.push(tau[k]);
        tr.qm_dot.push(s[QM_DOT]);
        tr.power.push(tau[k] * s[QM_DOT]);
        tr.qm.push(s[0]);
        tr.q1.push(s[1]);
        tr.q2.push(s[2]);
        tr.q1_dot.push(s[4]);
        tr.q2_dot.push(s[5]);
        tr.ball_x_m.push(bx);
        tr.ball_y_m.push(by);
    }
    let lim = &ocp.limits;
    // pointwise checks on [0, t_r]: grid points 0..=j and the release state
    let mut pts: Vec<(f64, [f64; NX])> = (0..=j).map(|k| (k as f64 * dt, fwd.states[k])).collect();
    pts.push((t_r_s, th_r));
    let peak = |vals: &mut dyn Iterator<Item = (f64, f64)>| {
        vals.fold((0.0f64, 0.0f64), |(p, t), (ti, v)| {
            if v.abs() > p { (v.abs(), ti) } else { (p, t) }
        })
    };
    let (qpk, qt) = peak(&mut pts.iter().map(|(t, s)| (*t, s[QM_DOT])));
    // power: both one-sided limits at every grid point (torque jumps there)
    let mut pw = Vec::new();
    for (k, s) in fwd.states[..=j].iter().enumerate() {
        pw.push((k as f64 * dt, tau[k] * s[QM_DOT]));
        if k > 0 {
            pw.push((k as f64 * dt, tau[k - 1] * s[QM_DOT]));
        }
    }
    pw.push((t_r_s, tau[j] * th_r[QM_DOT]));
    let (ppk, pt) = peak(&mut pw.into_iter());
    let (tpk, tt) = peak(&mut (0..=j).map(|k| (k as f64 * dt, tau[k])));
    let (rpk, rt) = peak(&mut (0..=j).map(|k| {
        let prev = if k == 0 { ocp.tau0 } else { tau[k - 1] };
        (k as f64 * dt, (tau[k] - prev) / dt)
    }));
    let (spk, st) = peak(&mut pts.iter().map(|(t, s)| (*t, s[0] - s[1])));
    let mk = |name: &str, limit: f64, peak: f64, t: f64| Margin {
        name: name.into(),
        limit,
        peak,
        margin: limit - peak,
        worst_time_s: t,
    };
    let fitted = m.spring_range_rad;
    let margins = vec![
        mk("qm_dot", lim.qm_dot_max_rad_s, qpk, qt),
        mk("power", lim.power_max_w, ppk, pt),
        mk("tau", lim.tau_max_nm, tpk, tt),
        mk("tau_rate", lim.tau_rate_max_nm_per_s, rpk, rt),
        mk(
            "spring_range",
            lim.spring_range_rad.unwrap_or(fitted),
            spk,
            st,
        ),
    ];
    let mut warnings = Vec::new();
    if spk > fitted {
        warnings.push(format!(
            "|qm − q1| reaches {spk:.3} rad at t = {st:.3} s, outside the spring model's fitted \
             range {fitted} rad (eq. 43): the cubic spring is extrapolated there"
        ));
    }
    for mg in &margins[..4] {
        if mg.margin < -1e-9 * mg.limit {
            warnings.push(format!(
                "{} peaks at {:.4} (limit {}) at t = {:.4} s",
                mg.name, mg.peak, mg.limit, mg.worst_time_s
            ));
        }
    }
    let (speed, angle) = release_speed_angle(m, &th_r);
    Ok(Solution {
        controls: controls.clone(),
        distance_m: -jv,
        t_r_s,
        x_r_m: x_r,
        release_speed_mps: speed,
        release_angle_deg: angle,
        max_qm_dot: qpk,
        max_tau: tpk,
        max_power: ppk,
        trajectory: tr,
        margins,
        iterations: 0,
        converged: false,
        warnings,
        release_step: j,
        release_beta: beta,
        forward_passes: 1,
        adjoint_passes: 0,
        start_label: String::new(),
        lp_tighten: ocp.lp_tighten,
        stop_reason: String::new(),
    })
}

/// Run one optimiser to the end.
fn run_one(
    mut opt: Optimizer,
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<(Solution, StepStatus), SolveError> {
    loop {
        let before = opt.iteration;
        let st = opt.step()?;
        if opt.iteration != before {
            on_progress(&opt.progress());
        }
        if st != StepStatus::Continue {
            return Ok((opt.solution(), st));
        }
    }
}

fn make_ocp(profile: &PitcherProfile, limits: &Limits, opts: &SolveOptions) -> Ocp {
    let mode = if opts.exact { Mode::Exact } else { Mode::Lp };
    let mut ocp = Ocp::new(profile, limits, mode);
    ocp.release_above_ground = opts.release_above_ground;
    ocp
}

/// The multi-start of ERRATA 9 (documented in the module docs and the report): the start (46),
/// forward ramp η = +1/6 Nm for k = 10..80, and its mirror image η = −1/6 Nm ("no a priori
/// preference on the starting direction"), each with the release line that throws farthest for
/// that torque.
pub fn standard_starts(ocp: &Ocp) -> Vec<(String, Controls)> {
    vec![
        ("forward ramp (46)".into(), paper_start(ocp, 1.0)),
        ("backward ramp (46 mirrored)".into(), paper_start(ocp, -1.0)),
    ]
}

/// Run the given starts on `ocp`, keep the farthest converged throw that meets the pointwise
/// limits (else the farthest converged one, else the farthest of all; in exact mode simply the
/// farthest).
fn best_of(
    ocp: &Ocp,
    starts: Vec<(String, Controls)>,
    opts: &SolveOptions,
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<Solution, SolveError> {
    let mut best: Option<Solution> = None;
    let mut last_err = None;
    let (mut fp, mut ap, mut it) = (0, 0, 0);
    for (label, st) in starts {
        // exact mode: a start that meets the pointwise limits (the Lᵖ optimum) is itself a
        // feasible answer; if the run from it ends shorter, the start is kept
        let start_sol = (ocp.mode == Mode::Exact)
            .then(|| simulate_ocp(ocp, &st).ok())
            .flatten()
            .filter(|s| s.margins.iter().all(|m| m.margin >= -1e-9 * m.limit));
        match Optimizer::from_start(ocp.clone(), st, opts.clone()) {
            Ok(opt) => {
                let (mut sol, _) = run_one(opt, on_progress)?;
                fp += sol.forward_passes;
                ap += sol.adjoint_passes;
                it += sol.iterations;
                if let Some(s0) = start_sol
                    && s0.distance_m > sol.distance_m
                {
                    let reason = format!(
                        "the run from this start ended shorter ({:.3} m, {}); the start is \
                         returned",
                        sol.distance_m, sol.stop_reason
                    );
                    sol = Solution {
                        stop_reason: reason,
                        converged: false,
                        iterations: sol.iterations,
                        ..s0
                    };
                }
                if std::env::var_os("PITCH_DEBUG").is_some() {
                    eprintln!(
                        "start {label}: D {:.3} converged {} ({})",
                        sol.distance_m, sol.converged, sol.stop_reason
                    );
                }
                sol.start_label = label;
                // Lᵖ mode: a converged result meeting the pointwise limits (no repair needed)
                // beats a converged one that breaks them, which beats an unconverged one; then
                // the farther throw. Exact mode: every iterate meets the limits (the method is
                // feasible), the farther throw wins (converged or not, as reported)
                let key = |s: &Solution| {
                    let ok = violation_ratios(s).iter().all(|v| *v <= 1.0);
                    let conv = s.converged || ocp.mode == Mode::Exact;
                    (conv && ok, conv, s.distance_m)
                };
                let better = |b: &Solution| key(&sol) > key(b);
                if best.as_ref().is_none_or(better) {
                    best = Some(sol);
                }
            }
            Err(e) => last_err = Some(e),
        }
    }
    match best {
        Some(mut b) => {
            b.forward_passes = fp;
            b.adjoint_passes = ap;
            b.iterations = it;
            Ok(b)
        }
        None => Err(last_err.unwrap_or_else(|| SolveError::Infeasible("no start".into()))),
    }
}

/// Pointwise violation ratios (peak/limit) of q̇m and power.
fn violation_ratios(s: &Solution) -> [f64; 2] {
    let r = |name: &str| {
        s.margins
            .iter()
            .find(|m| m.name == name)
            .map(|m| m.peak / m.limit)
            .unwrap_or(0.0)
    };
    [r("qm_dot"), r("power")]
}

/// Solve (33). With a `start`, one run from there. Without, the multi-start of
/// [`standard_starts`]; the best converged result wins. In Lᵖ mode a solution breaking a
/// pointwise limit triggers a re-solve with the Lᵖ bound tightened by the violation ratio.
pub fn solve(
    profile: &PitcherProfile,
    limits: &Limits,
    start: Option<&Controls>,
    opts: SolveOptions,
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<Solution, SolveError> {
    solve_with_starts(
        profile,
        limits,
        start.map(|s| vec![("given start".to_string(), s.clone())]),
        opts,
        on_progress,
    )
}

/// [`solve`] with an explicit list of labelled starts (`None` = [`standard_starts`]).
pub fn solve_with_starts(
    profile: &PitcherProfile,
    limits: &Limits,
    starts: Option<Vec<(String, Controls)>>,
    opts: SolveOptions,
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<Solution, SolveError> {
    validate_limits(limits, profile.initial.tau0_nm)?;
    let mut ocp = make_ocp(profile, limits, &opts);
    let starts = match starts {
        Some(s) => s,
        // exact mode starts from the Lᵖ optimum: it meets the pointwise limits (checked and
        // repaired there), so it is a feasible start, and exact mode shows what the
        // approximation (15)-(16) gives away
        None if opts.exact => {
            let lp_opts = SolveOptions {
                exact: false,
                ..opts.clone()
            };
            let lp = solve_with_starts(profile, limits, None, lp_opts, on_progress)?;
            vec![(format!("Lᵖ optimum ({})", lp.start_label), lp.controls)]
        }
        None if opts.multistart => {
            let mut st = standard_starts(&ocp);
            // continuation in Q_max (see the module docs): from the profile's own limit up to
            // the requested one through the whole numbers in between, each warm-started from the
            // last; its end point joins the multi-start
            let q_base = profile.limits.qm_dot_max_rad_s;
            let q_goal = limits.qm_dot_max_rad_s;
            if q_goal > q_base + 1e-9 {
                let mut lim = limits.clone();
                lim.qm_dot_max_rad_s = q_base;
                let inner = SolveOptions {
                    multistart: false,
                    ..opts.clone()
                };
                let mut cur = solve_with_starts(profile, &lim, None, inner.clone(), on_progress)?;
                // through the whole numbers between (the Table 2 grid: solve --qmax 7 takes
                // the path of the table, 3.787 → 4 → 5 → 6 → 7)
                let mut q = q_base;
                loop {
                    let next = (q + 1e-9).ceil();
                    if next >= q_goal - 1e-9 {
                        break;
                    }
                    q = next;
                    lim.qm_dot_max_rad_s = q;
                    let warm = vec![("continuation".to_string(), cur.controls.clone())];
                    cur = solve_with_starts(profile, &lim, Some(warm), inner.clone(), on_progress)?;
                }
                st.push((format!("continuation in Q_max from {q_base}"), cur.controls));
            }
            st
        }
        None => standard_starts(&ocp).into_iter().take(1).collect(),
    };
    for s in &starts {
        if s.1.eta.len() != ocp.n {
            return Err(SolveError::Evaluation(format!(
                "start has {} torque increments, the profile's grid has N = {}",
                s.1.eta.len(),
                ocp.n
            )));
        }
    }
    let mut opts = opts;
    if ocp.mode == Mode::Exact && opts.initial_mu.is_none() {
        opts.initial_mu = Some(1e-4);
    }
    let mut sol = best_of(&ocp, starts.clone(), &opts, on_progress)?;
    if ocp.mode == Mode::Lp {
        for _ in 0..opts.pointwise_repairs {
            let r = violation_ratios(&sol);
            if r.iter().all(|v| *v <= 1.0) {
                break;
            }
            for i in 0..2 {
                if r[i] > 1.0 {
                    ocp.lp_tighten[i] /= r[i] * 1.002;
                }
            }
            // re-solve from the solution that broke the limit (slowed down just enough to meet
            // the tightened bound, see `from_start`)
            let st = vec![(
                format!("repair of {}", sol.start_label),
                sol.controls.clone(),
            )];
            // warm start from a converged solution: a small initial barrier parameter (as for
            // exact mode) keeps the barrier from pushing the nearly optimal iterate back into the
            // interior. An unconverged one keeps μ0: the larger barrier lets it leave its bad
            // neighbourhood (measured before segment pinning: with 1e-4, row 9 ended at 18 m).
            let repair_opts = SolveOptions {
                initial_mu: match (opts.initial_mu, sol.converged) {
                    (None, true) => Some(REPAIR_MU),
                    (mu, _) => mu,
                },
                ..opts.clone()
            };
            let mut s2 = best_of(&ocp, st, &repair_opts, on_progress)?;
            s2.iterations += sol.iterations;
            s2.forward_passes += sol.forward_passes;
            s2.adjoint_passes += sol.adjoint_passes;
            sol = s2;
        }
        sol.lp_tighten = ocp.lp_tighten;
    }
    Ok(sol)
}

/// Initial barrier parameter of a pointwise repair's warm start: the μ exact mode uses for its
/// warm start from the Lᵖ optimum (see [`SolveOptions::initial_mu`]).
const REPAIR_MU: f64 = 1e-4;

/// Reference values of Table 2: [Q_max, max|q̇m|, max|τ|, max|τq̇m|, |v_b|, angle °, D m].
pub const PAPER_TABLE2: [[f64; 7]; 7] = [
    [3.787, 3.717, 89.537, 264.617, 11.364, 40.82, 13.25],
    [4.0, 3.907, 75.718, 223.110, 11.689, 40.94, 14.02],
    [5.0, 4.876, 83.982, 262.915, 13.606, 41.73, 18.96],
    [6.0, 5.867, 92.137, 262.673, 15.201, 42.79, 23.61],
    [7.0, 6.484, 99.619, 262.415, 16.128, 43.52, 26.55],
    [8.0, 6.649, 107.756, 263.005, 16.756, 44.83, 28.64],
    [9.0, 6.421, 96.028, 261.963, 16.163, 44.06, 26.68],
];

/// Table 2 by continuation in Q_max: each row starts from the standard starts *and* from the
/// previous row's solution (feasible for the looser limit), the farthest throw wins. Returns
/// (Q_max, solution, seconds) per row.
pub fn solve_table(
    profile: &PitcherProfile,
    limits: &Limits,
    qmax: &[f64],
    opts: SolveOptions,
    on_row: &mut dyn FnMut(f64),
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<Vec<(f64, Solution, f64)>, SolveError> {
    let mut out: Vec<(f64, Solution, f64)> = Vec::new();
    let mut prev_lp: Option<Controls> = None;
    for &q in qmax {
        on_row(q);
        let t = Instant::now();
        let mut lim = limits.clone();
        lim.qm_dot_max_rad_s = q;
        let ocp = make_ocp(profile, &lim, &opts);
        let mut starts = if opts.exact {
            let lp_opts = SolveOptions {
                exact: false,
                ..opts.clone()
            };
            let mut st = standard_starts(&ocp);
            if let Some(prev) = &prev_lp {
                st.push(("continuation".into(), prev.clone()));
            }
            let lp = solve_with_starts(profile, &lim, Some(st), lp_opts, on_progress)?;
            let c = lp.controls.clone();
            prev_lp = Some(c.clone());
            vec![(format!("Lᵖ optimum ({})", lp.start_label), c)]
        } else if out.is_empty() {
            standard_starts(&ocp)
        } else {
            // later rows: continuation only (cold starts end in weaker optima there, see the
            // module docs)
            Vec::new()
        };
        if let Some((_, prev, _)) = out.last() {
            starts.push((
                format!("continuation from Q_max = {}", prev_q(&out)),
                prev.controls.clone(),
            ));
        }
        let sol = solve_with_starts(profile, &lim, Some(starts), opts.clone(), on_progress)?;
        out.push((q, sol, t.elapsed().as_secs_f64()));
    }
    Ok(out)
}

fn prev_q(out: &[(f64, Solution, f64)]) -> f64 {
    out.last().map(|r| r.0).unwrap_or(0.0)
}

/// Benchmarks (release build, one thread): solve time per Table 2 row (cold, multi-start), the
/// whole table by continuation, and one forward + adjoint pass.
pub fn bench(report: &mut dyn FnMut(&str, f64, &str)) {
    faer::set_global_parallelism(faer::Par::Seq);
    let path = crate::profile::resolve("dlr-pitcher", "pitchers");
    let profile = match PitcherProfile::load(&path) {
        Ok(p) => p,
        Err(e) => {
            report("pitch: profile missing", 0.0, &e.to_string());
            return;
        }
    };
    // one forward pass (to the release) and one adjoint pass for J, G1, G2, G3 and the
    // rising/height constraints, at the start (46)
    let ocp = Ocp::new(&profile, &profile.limits, Mode::Lp);
    let st = paper_start(&ocp, 1.0);
    let tau = tau_from_eta(ocp.tau0, &st.eta);
    let reps = 200;
    let t = Instant::now();
    let mut ev = None;
    for _ in 0..reps {
        ev = ocp.evaluate(&tau, st.x_r_m).ok();
    }
    report(
        "pitch: forward pass",
        t.elapsed().as_secs_f64() / reps as f64,
        "Heun to the release",
    );
    if let Some(ev) = ev {
        let t = Instant::now();
        for _ in 0..reps {
            std::hint::black_box(ocp.gradients(&ev, &tau));
        }
        report(
            "pitch: adjoint pass",
            t.elapsed().as_secs_f64() / reps as f64,
            "all functionals at once",
        );
    }
    for q in TABLE2_QMAX {
        let mut lim = profile.limits.clone();
        lim.qm_dot_max_rad_s = q;
        let t = Instant::now();
        let name = format!("pitch: solve Q_max = {q} (cold)");
        match solve(&profile, &lim, None, SolveOptions::default(), &mut |_| {}) {
            Ok(s) => report(
                &name,
                t.elapsed().as_secs_f64(),
                &format!(
                    "D = {:.2} m, {} iterations, {} forward / {} adjoint passes, start: {}",
                    s.distance_m, s.iterations, s.forward_passes, s.adjoint_passes, s.start_label
                ),
            ),
            Err(e) => report(&name, t.elapsed().as_secs_f64(), &e.to_string()),
        }
    }
    let t = Instant::now();
    match solve_table(
        &profile,
        &profile.limits,
        &TABLE2_QMAX,
        SolveOptions::default(),
        &mut |_| {},
        &mut |_| {},
    ) {
        Ok(rows) => {
            let it: usize = rows.iter().map(|r| r.1.iterations).sum();
            let fp: usize = rows.iter().map(|r| r.1.forward_passes).sum();
            let ap: usize = rows.iter().map(|r| r.1.adjoint_passes).sum();
            report(
                "pitch: whole Table 2 (continuation)",
                t.elapsed().as_secs_f64(),
                &format!("{it} iterations, {fp} forward / {ap} adjoint passes"),
            );
        }
        Err(e) => report(
            "pitch: whole Table 2",
            t.elapsed().as_secs_f64(),
            &e.to_string(),
        ),
    }
}

/// Q_max of the rows of Table 2.
pub const TABLE2_QMAX: [f64; 7] = [3.787, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0];

#[cfg(test)]
mod tests {
    use super::*;

    /// The structured (tridiagonal + Woodbury) exact-mode factor solves the same system as the
    /// dense assembly when no row is dropped, on a problem with every kind of row: grid rows
    /// with power entries on two adjacent torques, a release row touching many torques, and a
    /// few L-BFGS pairs.
    #[test]
    fn structured_exact_factor_matches_dense() {
        let n = 40;
        let n1 = n + 1;
        let f = |i: usize, a: f64| ((i as f64) * a).sin();
        let mut lb = Lbfgs::new(4, 0.7);
        for p in 0..4 {
            let s: Vec<f64> = (0..n1)
                .map(|i| f(i + 3 * p, 0.31 + 0.1 * p as f64))
                .collect();
            let y: Vec<f64> = (0..n1)
                .map(|i| 1.5 * s[i] + 0.2 * f(i, 0.77 + p as f64))
                .collect();
            lb.update(s, y);
        }
        assert!(lb.compact().2.is_some());
        let sig_box: Vec<f64> = (0..n1).map(|i| 0.1 + f(i, 1.3).abs()).collect();
        let sig_rate: Vec<f64> = (0..n).map(|i| 0.05 + f(i, 0.9).abs()).collect();
        // rows: causal sensitivity rows for k = 1..10, then a "release" row
        let mut rows = Vec::new();
        for k in 1..=11usize {
            rows.push(
                (0..n1)
                    .map(|c| if c < k { f(c + k, 0.21) } else { 0.0 })
                    .collect(),
            );
        }
        let mut entries = Vec::new();
        for k in 1..=10usize {
            entries.push((k - 1, 0.8, 0, 0.0));
            entries.push((k - 1, -0.3, k - 1, 0.5));
            entries.push((k - 1, 0.4, k, -0.7));
        }
        for k in 11..n {
            entries.push((10, 0.6, k, 0.2 + 0.01 * k as f64));
        }
        let jac = StructJac { rows, entries };
        let sig_n: Vec<f64> = (0..jac.entries.len())
            .map(|c| 0.3 + f(c, 2.1).abs())
            .collect();
        let dense = factor_dense(&lb, &sig_box, &sig_rate, &jac, &sig_n).unwrap();
        let st = factor_structured(&lb, &sig_box, &sig_rate, &jac, &sig_n, 0.0).unwrap();
        let r: Vec<f64> = (0..n1).map(|i| f(i, 0.57) + 0.1).collect();
        let a = dense.solve(&r).unwrap();
        let b = st.solve(&r).unwrap();
        let err = a
            .iter()
            .zip(&b)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        let scale = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(
            err < 1e-9 * scale,
            "structured vs dense: {err} (scale {scale})"
        );
    }
}
