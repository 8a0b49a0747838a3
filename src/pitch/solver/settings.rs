//! The options of one solve (clarabel's `settings.rs`): every tunable with its default and what
//! it means; nothing else.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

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
