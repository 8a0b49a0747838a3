//! What a solve hands back and reports (clarabel's info and status types): the controls of (33),
//! the progress of each iteration, why the iteration stopped, the errors, and the solution with
//! its trajectory and the margins of every limit checked pointwise.

/// Controls of (33): the paper's η (torque increments, η_k held from t_{k−1}) and x_r.
#[derive(Clone, Debug, PartialEq)]
pub struct Controls {
    pub eta: Vec<f64>,
    pub x_r_m: f64,
}

/// One iteration as a caller watches it (clarabel's callback payload). Plain numbers, no heap:
/// reporting every iteration costs a copy of this struct.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Progress {
    /// Iteration of the current run (each start, continuation row, repair and exact-mode phase
    /// is a run of its own and counts from 1).
    pub iteration: usize,
    /// J of (32), m (negative: the ball lands at −x).
    pub objective: f64,
    pub distance_m: f64,
    /// max(0, c_i) in the normalised constraints (0 while the method stays feasible).
    pub constraint_violation: f64,
    /// Step length α the line search accepted (0: no step was taken).
    pub step_size: f64,
    pub forward_passes: usize,
    pub adjoint_passes: usize,
    /// Barrier parameter μ and the KKT error.
    pub mu: f64,
    pub kkt_error: f64,
    /// Which run of the solve this iteration belongs to, counted from 0 in the order the runs
    /// are made (see `policy.rs`): a plot can show one run at a time.
    pub run: usize,
    /// Release grid index j of (27) and weight β of (28) of the iterate.
    pub release_step: usize,
    pub release_beta: f64,
    /// Trial points the line search evaluated in this iteration (second-order corrections
    /// included).
    pub line_search_trials: usize,
    /// Anything besides the step that happened since the previous report.
    pub event: Option<SolverEvent>,
}

/// Events of the iteration beyond the step itself: what a debugging reader wants to see, reported
/// through the progress callback (no output of the solver's own).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SolverEvent {
    /// The release was pinned to segment `segment` of (28) (see `release.rs`).
    Pinned { segment: usize },
    /// The pinned problem was solved on grid point `grid_point` and both one-sided x_r slopes
    /// pointed to the neighbouring segment, which is pinned now.
    PinnedNeighbour { segment: usize, grid_point: usize },
    /// Back from segment `segment` to the free problem; its Clarke stationarity and
    /// complementarity there (scaled).
    Unpinned {
        segment: usize,
        stationarity: f64,
        complementarity: f64,
    },
    /// No acceptable step: the quasi-Newton memory was reset (`stalls` in a row so far).
    LineSearchFailed { stalls: usize },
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

impl Margin {
    /// The largest |value| of a signal of (time s, value) pairs, and its time: (peak, t).
    pub fn peak_abs(vals: impl Iterator<Item = (f64, f64)>) -> (f64, f64) {
        vals.fold((0.0f64, 0.0f64), |(p, t), (ti, v)| {
            if v.abs() > p { (v.abs(), ti) } else { (p, t) }
        })
    }

    /// What the operator reads for this margin's quantity, and its unit: `motor speed q̇m`,
    /// `rad/s` for `qm_dot` (the names of [`Margin::all`]).
    pub fn label(&self) -> (&'static str, &'static str) {
        match self.name.as_str() {
            "qm_dot" => ("motor speed q̇m", "rad/s"),
            "power" => ("power τ·q̇m", "W"),
            "tau" => ("torque τ", "N·m"),
            "tau_rate" => ("torque rate τ̇", "N·m/s"),
            "spring_range" => ("spring deflection |qm − q1|", "rad"),
            _ => ("limit", ""),
        }
    }

    /// By how much the peak is over the limit, relative to it (≤ 0: within it).
    pub fn overshoot(&self) -> f64 {
        (self.peak - self.limit) / self.limit.abs().max(f64::MIN_POSITIVE)
    }

    /// `motor speed q̇m peak 3.6887 of 2.0000 rad/s (over by 84.44 %) at t = 0.807 s`.
    pub fn breach_text(&self) -> String {
        let (label, unit) = self.label();
        format!(
            "{label} peak {:.4} of {:.4} {unit} (over by {:.2} %) at t = {:.3} s",
            self.peak,
            self.limit,
            100.0 * self.overshoot(),
            self.worst_time_s
        )
    }

    /// The five margins of a motion, planned or measured, in their fixed order: motor speed
    /// (eq. 10), power (11), torque (8), torque rate (9), spring range, each from its
    /// (peak, time) pair; `fitted_range_rad` when the limits leave the spring range unset.
    pub fn all(
        lim: &crate::pitch::profile::Limits,
        fitted_range_rad: f64,
        [qm_dot, power, tau, tau_rate, spring]: [(f64, f64); 5],
    ) -> Vec<Margin> {
        let mk = |name: &str, limit: f64, (peak, t): (f64, f64)| Margin {
            name: name.into(),
            limit,
            peak,
            margin: limit - peak,
            worst_time_s: t,
        };
        vec![
            mk("qm_dot", lim.qm_dot_max_rad_s, qm_dot),
            mk("power", lim.power_max_w, power),
            mk("tau", lim.tau_max_nm, tau),
            mk("tau_rate", lim.tau_rate_max_nm_per_s, tau_rate),
            mk(
                "spring_range",
                lim.spring_range_rad.unwrap_or(fitted_range_rad),
                spring,
            ),
        ]
    }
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
