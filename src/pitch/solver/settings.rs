//! The options of one solve (clarabel's `settings.rs`): every tunable with its default and what
//! it means; nothing else.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Wall-clock budget of `pitch solve` unless `--max-seconds` says otherwise, s (issue 12: no
/// input makes a command run for minutes). A cold solve of a Table 2 row takes 0.4–2 s, an
/// exact one 1–4 s, on the 2-core machine of the README's figures (up to 3× more in its slow
/// hours): the budget stops only a run that has gone wrong, or a machine much slower.
pub const DEFAULT_SOLVE_BUDGET_S: f64 = 60.0;
/// Wall-clock budget of `pitch table` unless `--max-seconds` says otherwise, s: the exact table
/// takes 15–45 s on the two cores of the README's machine (its truncated-Newton steps).
pub const DEFAULT_TABLE_BUDGET_S: f64 = 300.0;

/// Two threads where the machine has them: the solver's independent runs come in pairs (the
/// two forward ramps of the multi-start; the Lᵖ and the exact chain), more do not help. The
/// default of `pitch solve`/`pitch table --threads` and of the session engine's solves.
pub fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().min(2))
}

/// Options of one solve.
#[derive(Clone, Debug)]
pub struct SolveOptions {
    /// Pointwise constraints (10)-(11) instead of the Lᵖ approximation.
    pub exact: bool,
    /// Iteration budget of each run (a start, a continuation row, a repair, exact mode's phase).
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
    /// Wall-clock budget in seconds of the whole call ([`solve`](super::solve) with all its
    /// runs, [`solve_table`](super::solve_table) with all its rows; an [`Optimizer`]
    /// (super::Optimizer) stepped by hand: its own). A run that reaches it stops with that reason
    /// and is reported as not converged; the runs after it stop at their first step. `None`: no
    /// budget (iterations only).
    pub wall_clock_limit_s: Option<f64>,
    /// When the whole call must end: set by [`solve`](super::solve) and
    /// [`solve_table`](super::solve_table) from `wall_clock_limit_s` when they start (callers
    /// leave it `None`), and handed to every run of the call.
    pub deadline: Option<Instant>,
    /// Set from another thread to stop the solve at the next iteration.
    pub cancel: Option<Arc<AtomicBool>>,
    /// Threads for runs that do not depend on each other (the starts of the multi-start, the Lᵖ
    /// and exact continuations of a table row); 1 = everything on the caller's thread. The
    /// result does not depend on it.
    pub threads: usize,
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
    /// L-BFGS steps.
    pub newton_cg_iterations: usize,
    /// The same in exact mode, whose system the barrier terms of thousands of pointwise
    /// constraints make harder to solve: with 20 the Q_max = 7 row of `pitch table --exact`
    /// crawled at the cap (stationarity 0.1–0.5 after 800 iterations); 40 and 80 converge
    /// every row, 40 in less time (167 s against 224 s for the table on one thread, with the
    /// Jacobian's dense products of that time).
    pub exact_newton_cg_iterations: usize,
}

impl SolveOptions {
    /// Has the caller asked the solve to stop ([`SolveOptions::cancel`])?
    pub fn cancelled(&self) -> bool {
        self.cancel
            .as_ref()
            .is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
    }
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
            deadline: None,
            cancel: None,
            threads: 1,
            memory: 12,
            multistart: true,
            initial_mu: None,
            release_above_ground: true,
            pointwise_repairs: 2,
            newton_cg_iterations: 20,
            exact_newton_cg_iterations: 40,
        }
    }
}
