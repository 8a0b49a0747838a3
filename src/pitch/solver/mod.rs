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
//! Steps: truncated Newton — a few preconditioned CG iterations on the barrier Newton
//! system with exact Hessian–vector products (forward differences of the adjoint gradient),
//! preconditioned by the L-BFGS Newton matrix. Plain L-BFGS crawled (Table 2 row 1: 300
//! iterations to 13.26 m, 2000 to 13.45 m, the barrier problem for μ = 1.5e-4 never solved to
//! κ_ε μ; memory 30/60 no better): the reduced Hessian of the 800 torques is too spread for a
//! dozen secant pairs. With truncated Newton row 1 reaches 13.45 m in 100 iterations. Exact
//! mode the same (its plain L-BFGS steps left Q_max 7–9 of the exact table stalled), the
//! product's gradient by one sweep of the pointwise constraints' combined seed.
//!
//! The files follow the algorithm (the layout of clarabel's solver core):
//!
//! | file | job |
//! |---|---|
//! | `settings.rs` | [`SolveOptions`]: every tunable with its default |
//! | `info.rs` | what comes out: [`Progress`], [`StepStatus`], [`SolveError`], [`Solution`] |
//! | `limits.rs` | the limits (8)-(11) a solve accepts |
//! | `problem.rs` | (33) as the method sees it: x, J (32), c(x) ≤ 0 normalised, linear slacks |
//! | `ipm.rs` | the iteration [`Optimizer::step`], phase by phase |
//! | `start.rs` | a run's start made feasible (slowing the motion down, Sec. 4) |
//! | `residuals.rs` | ∇L, the scaled KKT error (Clarke at a kink), the barrier function |
//! | `newton.rs` | the truncated-Newton step (CG with Hessian–vector products) |
//! | `line_search.rs` | backtracking Armijo on φ_μ with second-order corrections |
//! | `kkt.rs` | the Newton matrix assembled and factored (Woodbury, structured, dense) |
//! | `lbfgs.rs` | the quasi-Newton memory |
//! | `linalg.rs` | kernels: tridiagonal and small dense LU |
//! | `release.rs` | the release segment: pinning, unpinning, the kink sample |
//! | `policy.rs` | starts (46), multi-start, continuation in Q_max, exact mode, repairs |
//! | `report.rs` | a control simulated, with the pointwise margins |
//! | `table.rs` | Table 2 |
//! | `bench.rs` | `swinglab bench --only pitch` |

mod bench;
mod info;
mod ipm;
mod kkt;
mod lbfgs;
mod limits;
mod linalg;
mod line_search;
mod newton;
mod policy;
mod problem;
mod release;
mod report;
mod residuals;
mod settings;
mod start;
mod table;

pub use bench::bench;
pub use info::{
    Controls, Margin, Progress, Solution, SolveError, SolverEvent, StepStatus, Trajectory,
};
pub use ipm::Optimizer;
pub use limits::validate_limits;
pub use policy::{
    advance_chain, best_release_line, continuation_row, paper_start, solve, solve_with_starts,
    standard_starts,
};
pub use report::simulate;
pub use settings::{DEFAULT_SOLVE_BUDGET_S, DEFAULT_TABLE_BUDGET_S, SolveOptions, default_threads};
pub use table::{PAPER_TABLE2, TABLE2_QMAX, lp_chain_step, solve_table};
