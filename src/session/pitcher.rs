//! Pitcher side of the engine: limits, the optimiser on a worker thread, the last solution.
//!
//! Worker design (same path for the TUI and the headless runner):
//! - `step N` moves the [`Optimizer`] state machine (new, or the one kept from the last run,
//!   which carries its iterate) into a worker thread that calls `step()` until converged,
//!   stopped, cancelled or `N` iterations are done, sending a progress message after every
//!   iteration and finally a done message with the optimiser handed back;
//! - `solve` runs the pitch module's own [`crate::pitch::solve`] on the worker (so the console
//!   gets the same answer as `swinglab pitch`: multi-start on a first solve, the Lᵖ optimum
//!   first in exact mode, pointwise repairs), its progress callback feeding the same channel,
//!   warm-started from the last controls when there are any;
//! - the cancel flag is an `Arc<AtomicBool>` shared with the optimiser's `SolveOptions`;
//! - the optional waker is called after every message so an event-driven shell redraws;
//! - [`PitcherState::drain`] turns messages into events on the engine's thread (where the
//!   recorder lives), blocking or not.
//!
//! Changing a limit drops the optimiser but keeps its controls: the next `step` starts a new
//! optimiser on the new limits warm-started from them. The next `solve` starts from them only
//! if they were made under the limits in force (continuing a stopped or stepped run); after a
//! change it solves afresh, as `swinglab pitch solve` does for those limits: a solution for
//! other limits is a poor start (a Q_max 8 optimum slowed down to Q_max 4 converged at 2.5 m,
//! against 14.7 m from the standard starts), and the console must show the answer the command
//! line gives.

use super::EventKind;
use super::command::{Param, Switch};
use crate::pitch::{
    Controls, Limits, Optimizer, PitcherProfile, Progress, Solution, SolveOptions, StepStatus,
};
use serde_json::{Value, json};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

enum Job {
    Steps(Box<Optimizer>, usize),
    Solve {
        profile: Arc<PitcherProfile>,
        limits: Limits,
        start: Option<Controls>,
        opts: Box<SolveOptions>,
    },
}

/// What the optimiser's worker thread tells the engine (through the engine's inbox).
pub(crate) enum WorkerMsg {
    Progress(Progress),
    Done {
        optimizer: Option<Box<Optimizer>>,
        status: Result<StepStatus, String>,
        solution: Box<Solution>,
    },
    Failed(String),
}

/// Everything the pitcher experiment holds (read-only for the shells).
pub struct PitcherState {
    pub profile: Arc<PitcherProfile>,
    /// The limits in force (the profile's, changed by `set qmax/pmax/taumax/taurate/spring`).
    pub limits: Limits,
    /// Exact state constraints instead of the Lᵖ approximation.
    pub exact: bool,
    /// Progress of every iteration of the current optimiser (cleared when a new one starts:
    /// first solve, or after a limit changed).
    pub progress: Vec<Progress>,
    /// The last solution (after a solve, step or pitch); its `margins` are per limit.
    pub last: Option<Arc<Solution>>,
    /// True while the worker runs.
    pub solving: bool,
    /// How the last run ended: `converged`, `continue` or the optimiser's reason.
    pub last_status: Option<String>,
    /// Iterations on the current optimiser (= `progress.len()`).
    pub iterations: usize,
    /// Throws executed on the rig (numbered from 1).
    pub throws: Vec<Arc<ThrowRecord>>,
    optimizer: Option<Box<Optimizer>>,
    warm: Option<Controls>,
    /// The limits and mode `warm` was computed under (a `solve` starts from it only under the
    /// same ones), and those of the run in progress.
    warm_for: Option<(Limits, bool)>,
    run_for: Option<(Limits, bool)>,
    /// The limits and mode `last` was solved or simulated under.
    last_for: Option<(Limits, bool)>,
    cancel: Arc<AtomicBool>,
}

/// Where the worker sends its messages (the engine's inbox; it also wakes the shell).
pub(crate) type WorkerSink = Arc<dyn Fn(WorkerMsg) + Send + Sync>;

pub fn progress_json(p: &Progress) -> Value {
    json!({
        "iteration": p.iteration,
        "objective": p.objective,
        "distance_m": p.distance_m,
        "constraint_violation": p.constraint_violation,
        "step_size": p.step_size,
        "forward_passes": p.forward_passes,
        "adjoint_passes": p.adjoint_passes,
    })
}

pub fn margins_json(s: &Solution) -> Value {
    json!({
        "margins": s.margins.iter().map(|m| json!({
            "name": m.name, "limit": m.limit, "peak": m.peak, "margin": m.margin,
            "worst_time_s": m.worst_time_s,
        })).collect::<Vec<_>>()
    })
}

pub fn trajectory_json(s: &Solution) -> Value {
    let t = &s.trajectory;
    json!({
        "t_s": t.t_s, "tau": t.tau, "qm_dot": t.qm_dot, "power": t.power,
        "q1": t.q1, "q2": t.q2, "qm": t.qm, "ball_x_m": t.ball_x_m, "ball_y_m": t.ball_y_m,
        "distance_m": s.distance_m, "t_r_s": s.t_r_s, "x_r_m": s.x_r_m,
        "release_speed_mps": s.release_speed_mps, "release_angle_deg": s.release_angle_deg,
    })
}

pub fn solution_summary_json(s: &Solution) -> Value {
    let mut v = json!({
        "distance_m": s.distance_m, "t_r_s": s.t_r_s, "x_r_m": s.x_r_m,
        "release_speed_mps": s.release_speed_mps, "release_angle_deg": s.release_angle_deg,
        "max_qm_dot": s.max_qm_dot, "max_tau": s.max_tau, "max_power": s.max_power,
        "iterations": s.iterations, "converged": s.converged, "warnings": s.warnings,
    });
    v["margins"] = margins_json(s)["margins"].clone();
    v
}

pub fn solution_line(s: &Solution) -> String {
    let worst = s
        .margins
        .iter()
        .min_by(|a, b| {
            (a.margin / a.limit.abs().max(1e-12)).total_cmp(&(b.margin / b.limit.abs().max(1e-12)))
        })
        .map(|m| {
            let (label, unit) = m.label();
            format!(
                ", tightest margin: {label} {:.3} {unit} at {:.3} s",
                m.margin, m.worst_time_s
            )
        })
        .unwrap_or_default();
    format!(
        "distance {:.3} m, release {:.3} m/s at {:.1}° (t = {:.3} s), max q̇m {:.3} rad/s{worst}",
        s.distance_m, s.release_speed_mps, s.release_angle_deg, s.t_r_s, s.max_qm_dot
    )
}

fn status_name(s: &StepStatus) -> String {
    match s {
        StepStatus::Continue => "continue".into(),
        StepStatus::Converged => "converged".into(),
        StepStatus::Stopped(r) => format!("stopped: {r}"),
    }
}

impl PitcherState {
    pub fn new(profile: Arc<PitcherProfile>) -> Self {
        Self {
            limits: profile.limits.clone(),
            profile,
            exact: false,
            progress: Vec::new(),
            last: None,
            solving: false,
            last_status: None,
            iterations: 0,
            throws: Vec::new(),
            optimizer: None,
            warm: None,
            warm_for: None,
            run_for: None,
            last_for: None,
            cancel: Arc::new(AtomicBool::new(false)),
        }
    }

    pub fn summary_json(&self) -> Value {
        let l = &self.limits;
        json!({
            "text": format!(
                "τ̄ = {} N·m, τ̇ ≤ {} N·m/s, Q_max = {} rad/s, P_max = {} W, spring range {}",
                l.tau_max_nm, l.tau_rate_max_nm_per_s, l.qm_dot_max_rad_s, l.power_max_w,
                l.spring_range_rad.map(|r| format!("{r} rad")).unwrap_or_else(|| "off".into())),
            "tau_max_nm": l.tau_max_nm, "tau_rate_max_nm_per_s": l.tau_rate_max_nm_per_s,
            "qm_dot_max_rad_s": l.qm_dot_max_rad_s, "power_max_w": l.power_max_w,
            "spring_range_rad": l.spring_range_rad, "exact": self.exact,
        })
    }

    /// Drop the optimiser, keeping its controls (made under the limits in force now) as the
    /// warm start; called before the limits or the mode change.
    fn invalidate(&mut self) {
        if let Some(o) = self.optimizer.take() {
            self.warm = Some(o.controls().clone());
            self.warm_for = Some((self.limits.clone(), self.exact));
        }
    }

    /// Is the warm start made under the limits and mode in force?
    fn warm_fits(&self) -> bool {
        self.warm.is_some() && self.warm_for == Some((self.limits.clone(), self.exact))
    }

    pub(crate) fn set_limit(&mut self, p: Param, v: f64) -> Result<(), String> {
        p.check(v)?;
        let mut limits = self.limits.clone();
        match p {
            Param::Qmax => limits.qm_dot_max_rad_s = v,
            Param::Pmax => limits.power_max_w = v,
            Param::Taumax => limits.tau_max_nm = v,
            Param::Taurate => limits.tau_rate_max_nm_per_s = v,
            _ => return Err(format!("`{}` is a hitter parameter", p.name())),
        }
        self.invalidate();
        self.limits = limits;
        Ok(())
    }

    pub(crate) fn set_switch(&mut self, s: Switch, on: bool) {
        self.invalidate();
        match s {
            Switch::Exact => self.exact = on,
            Switch::Spring => {
                self.limits.spring_range_rad = if on {
                    self.profile.limits.spring_range_rad
                } else {
                    None
                }
            }
        }
    }

    fn options(&self) -> SolveOptions {
        SolveOptions {
            // iteration cap and tolerances: the pitch module's defaults, so a console or script
            // solve is the same solve as `swinglab pitch solve`
            exact: self.exact,
            wall_clock_limit_s: None,
            cancel: Some(self.cancel.clone()),
            // the two forward ramps of a first solve side by side, as `pitch solve` runs them
            threads: crate::pitch::solver::default_threads(),
            ..SolveOptions::default()
        }
    }

    /// Start the worker: `Some(n)` steps the kept optimiser (or a new one from the last
    /// controls) `n` iterations; `None` runs the pitch module's full [`crate::pitch::solve`]
    /// (multi-start on a first solve, the Lᵖ optimum first in exact mode, pointwise repairs),
    /// warm-started from the last controls when they were made under the limits in force (see
    /// the module docs). Returns whether the run is warm-started.
    pub(crate) fn start(
        &mut self,
        iterations: Option<usize>,
        sink: WorkerSink,
    ) -> Result<bool, String> {
        if self.solving {
            return Err("the optimiser is already running".into());
        }
        self.cancel.store(false, Ordering::SeqCst);
        let (job, warm) = match iterations {
            Some(n) => match self.optimizer.take() {
                Some(o) => (Job::Steps(o, n), true),
                None => {
                    // from a converged solution for these limits: μ0 the barrier it converged
                    // at (the interior point's floor, a tenth of the complementarity
                    // tolerance), so the steps go on from the optimum; IPOPT's μ0 = 0.1 pushed
                    // it back into the interior (5 steps: 13.476 → 13.40 m; exact Q_max 6:
                    // 22.46 → 22.21 m), and even 1e-4 cost 13.476 → 13.467 m
                    let from_optimum = self.warm.is_some()
                        && self.warm_fits()
                        && self.last_status.as_deref() == Some("converged");
                    let mut opts = self.options();
                    if from_optimum && opts.initial_mu.is_none() {
                        opts.initial_mu = Some(opts.complementarity_tolerance / 10.0);
                    }
                    let o = Optimizer::new(&self.profile, &self.limits, self.warm.as_ref(), opts)
                        .map_err(|e| format!("cannot start the optimiser: {e}"))?;
                    self.iterations = 0;
                    self.progress.clear();
                    (Job::Steps(Box::new(o), n), self.warm.is_some())
                }
            },
            None => {
                self.invalidate();
                self.iterations = 0;
                self.progress.clear();
                let warm = self.warm_fits();
                (
                    Job::Solve {
                        profile: self.profile.clone(),
                        limits: self.limits.clone(),
                        start: if warm { self.warm.clone() } else { None },
                        opts: Box::new(self.options()),
                    },
                    warm,
                )
            }
        };
        self.run_for = Some((self.limits.clone(), self.exact));
        let cancel = self.cancel.clone();
        let spawn = crate::compute::spawn("pitch-optimiser", move || {
            let msg = match job {
                Job::Steps(mut opt, n) => {
                    let mut done = 0usize;
                    let status = loop {
                        if cancel.load(Ordering::SeqCst) {
                            break Ok(StepStatus::Stopped("cancelled".into()));
                        }
                        let before = opt.progress().iteration;
                        match opt.step() {
                            Ok(s) => {
                                done += 1;
                                // a step that only reports the end (converged, cap, ...)
                                // took no iteration: nothing new to show or record
                                let p = opt.progress();
                                if p.iteration != before {
                                    sink(WorkerMsg::Progress(p));
                                }
                                match s {
                                    StepStatus::Continue if done < n => {}
                                    other => break Ok(other),
                                }
                            }
                            Err(e) => break Err(e.to_string()),
                        }
                    };
                    let solution = Box::new(opt.solution());
                    WorkerMsg::Done {
                        optimizer: Some(opt),
                        status,
                        solution,
                    }
                }
                Job::Solve {
                    profile,
                    limits,
                    start,
                    opts,
                } => {
                    let mut on_progress = |p: &Progress| {
                        sink(WorkerMsg::Progress(p.clone()));
                    };
                    match crate::pitch::solve(
                        &profile,
                        &limits,
                        start.as_ref(),
                        *opts,
                        &mut on_progress,
                    ) {
                        Ok(sol) => {
                            let status = if sol.converged {
                                StepStatus::Converged
                            } else if cancel.load(Ordering::SeqCst) {
                                StepStatus::Stopped("cancelled".into())
                            } else {
                                // its warnings, if any, follow the `solved` event as notices
                                StepStatus::Stopped("not converged".into())
                            };
                            WorkerMsg::Done {
                                optimizer: None,
                                status: Ok(status),
                                solution: Box::new(sol),
                            }
                        }
                        Err(e) => WorkerMsg::Failed(format!("optimiser failed: {e}")),
                    }
                }
            };
            sink(msg);
        });
        if let Err(e) = spawn {
            return Err(format!("cannot start the optimiser thread: {e}"));
        }
        self.solving = true;
        Ok(warm)
    }

    pub(crate) fn cancel(&mut self) {
        if self.solving {
            self.cancel.store(true, Ordering::SeqCst);
        }
    }

    /// One message of the worker becomes events (on the engine's thread, where the recorder
    /// lives).
    pub(crate) fn on_worker(&mut self, msg: WorkerMsg) -> Vec<EventKind> {
        let mut out = Vec::new();
        match msg {
            WorkerMsg::Progress(p) => {
                self.iterations += 1;
                self.progress.push(p.clone());
                out.push(EventKind::Iterate(p));
            }
            WorkerMsg::Done {
                optimizer,
                status,
                solution,
            } => {
                self.solving = false;
                let sol: Arc<Solution> = Arc::from(solution);
                self.warm = Some(match &optimizer {
                    Some(o) => o.controls().clone(),
                    None => sol.controls.clone(),
                });
                let ran_for = self.run_for.take();
                self.warm_for = ran_for.clone();
                self.optimizer = optimizer;
                match status {
                    Ok(s) => {
                        let name = status_name(&s);
                        self.last_status = Some(name.clone());
                        self.last = Some(sol.clone());
                        self.last_for = ran_for;
                        // what the solution warns of (the elbow folded past 180°, the spring
                        // outside its fitted range, …) reaches the operator before a throw
                        let warnings: Vec<EventKind> = sol
                            .warnings
                            .iter()
                            .map(|w| EventKind::Notice {
                                level: "warning".into(),
                                text: format!("solution: {w}"),
                            })
                            .collect();
                        out.push(EventKind::Solved {
                            status: name,
                            solution: sol,
                            profile: self.profile.clone(),
                        });
                        out.extend(warnings);
                    }
                    Err(e) => {
                        self.last_status = Some(format!("error: {e}"));
                        self.optimizer = None;
                        out.push(EventKind::Notice {
                            level: "error".into(),
                            text: format!("optimiser failed: {e}"),
                        });
                    }
                }
            }
            WorkerMsg::Failed(e) => {
                self.solving = false;
                self.last_status = Some(format!("error: {e}"));
                out.push(EventKind::Notice {
                    level: "error".into(),
                    text: e,
                });
            }
        }
        out
    }

    /// The torque profile of the last solution as a rig command: the planned torque up to
    /// [`THROW_TAIL_S`] past the planned release (what the optimiser left after the release is
    /// unconstrained by (33) and is not sent), and the release line.
    pub(crate) fn throw_command(&self, id: u64, noise_seed: u64) -> Result<ThrowPlan, String> {
        let Some(sol) = self.last.clone() else {
            return Err("throw: there is no solution to throw yet: `solve` first".into());
        };
        if !sol.distance_m.is_finite() {
            return Err("throw: the last solution cannot be simulated; `solve` again".into());
        }
        // the plan must meet the limits in force (the motor's): a plan made for others, or an
        // iterate that breaks them, is refused before the robot moves
        let now = if self.solution_is_stale() {
            crate::pitch::simulate(&self.profile, &sol.controls, &self.limits)
                .map_err(|e| format!("throw: the plan cannot be simulated: {e}"))?
                .margins
        } else {
            sol.margins.clone()
        };
        let mut over: Vec<_> = now
            .iter()
            .filter(|m| m.overshoot() > PLAN_LIMIT_SLACK)
            .collect();
        over.sort_by(|a, b| b.overshoot().total_cmp(&a.overshoot()));
        if let Some(w) = over.first() {
            // what broke first: the console's message line shows the first ~60 characters
            let (label, unit) = w.label();
            return Err(format!(
                "throw refused: {label} peak {:.4} > {:.4} {unit} in force (+{:.2} % at t = \
                 {:.3} s){}; {}: `solve` for these limits first",
                w.peak,
                w.limit,
                100.0 * w.overshoot(),
                w.worst_time_s,
                match over.len() {
                    1 => String::new(),
                    n => format!(", and {} more limit(s)", n - 1),
                },
                if self.solution_is_stale() {
                    "the plan was made under other limits"
                } else {
                    "the plan breaks the limits in force"
                },
            ));
        }
        let tau = crate::pitch::ocp::tau_from_eta(self.profile.initial.tau0_nm, &sol.controls.eta);
        let dt = self.profile.discretisation.dt_s;
        let tail = (THROW_TAIL_S / dt).ceil() as usize;
        let n = (sol.release_step + 1 + tail).min(tau.len());
        Ok(ThrowPlan {
            command: crate::rig::protocol::ThrowCommand {
                id,
                dt_s: dt,
                torque_nm: tau[..n].to_vec(),
                release_x_m: sol.controls.x_r_m,
                noise_seed: Some(noise_seed),
            },
            planned: sol,
        })
    }

    /// Simulate the current torque profile (the last iterate, or the optimiser's start).
    pub(crate) fn pitch(&mut self) -> Result<Arc<Solution>, String> {
        let controls = match (&self.optimizer, &self.warm) {
            (Some(o), _) => o.controls().clone(),
            (None, Some(c)) => c.clone(),
            (None, None) => {
                let opts = SolveOptions {
                    exact: self.exact,
                    max_iterations: 0,
                    wall_clock_limit_s: None,
                    cancel: None,
                    ..SolveOptions::default()
                };
                let o = Optimizer::new(&self.profile, &self.limits, None, opts)
                    .map_err(|e| format!("cannot build the initial torque profile: {e}"))?;
                o.controls().clone()
            }
        };
        let s = crate::pitch::simulate(&self.profile, &controls, &self.limits)
            .map_err(|e| format!("pitch: {e}"))?;
        let s = Arc::new(s);
        self.last = Some(s.clone());
        self.last_for = Some((self.limits.clone(), self.exact));
        Ok(s)
    }

    /// Was the last solution made under other limits or another mode than those in force (a
    /// limit changed since)? Its margins are then against the old limits: the shells say so
    /// until the next solve.
    pub fn solution_is_stale(&self) -> bool {
        self.last.is_some() && self.last_for != Some((self.limits.clone(), self.exact))
    }

    pub fn quantity(&self, name: &str) -> Option<f64> {
        let s = self.last.as_ref();
        let margin =
            |n: &str| s.and_then(|s| s.margins.iter().find(|m| m.name == n).map(|m| m.margin));
        match name {
            "distance_m" => s.map(|s| s.distance_m),
            "iterations" => Some(self.iterations as f64),
            "converged" => Some(f64::from(u8::from(
                self.last_status.as_deref() == Some("converged"),
            ))),
            "max_qm_dot" => s.map(|s| s.max_qm_dot),
            "max_tau" => s.map(|s| s.max_tau),
            "max_power" => s.map(|s| s.max_power),
            "release_speed_mps" | "ball_speed_mps" => s.map(|s| s.release_speed_mps),
            "release_angle_deg" => s.map(|s| s.release_angle_deg),
            "t_r_s" => s.map(|s| s.t_r_s),
            "x_r_m" => s.map(|s| s.x_r_m),
            "margin_qm_dot" => margin("qm_dot"),
            "margin_power" => margin("power"),
            "margin_tau" => margin("tau"),
            "margin_tau_rate" => margin("tau_rate"),
            "margin_spring_range" => margin("spring_range"),
            _ => None,
        }
    }
}

/// How far over a limit a plan may peak and still be thrown, relative to the limit: the
/// optimiser meets the limits pointwise to rounding (its Lᵖ repairs aim 0.2 % inside them), so
/// this only absorbs the last digits of a simulation.
pub const PLAN_LIMIT_SLACK: f64 = 1e-9;

/// How far past the planned release the torque profile sent to the rig goes, s: a measured
/// release that comes later than planned (tracking error) still happens inside the profile.
/// The simulated arm releases within 0.03 % of the plan; 0.1 s is 40 steps of the DLR grid.
pub const THROW_TAIL_S: f64 = 0.1;

/// A throw ready for the rig, with the solution it executes.
pub(crate) struct ThrowPlan {
    pub command: crate::rig::protocol::ThrowCommand,
    pub planned: Arc<Solution>,
}

/// What the rig measured, on the planned trajectory's time base (s from the throw's start).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct MeasuredThrow {
    pub t_s: Vec<f64>,
    pub tau: Vec<f64>,
    pub qm: Vec<f64>,
    pub qm_dot: Vec<f64>,
    pub q1: Vec<f64>,
    pub q2: Vec<f64>,
    pub q1_dot: Vec<f64>,
    pub q2_dot: Vec<f64>,
    /// τ·q̇m, W.
    pub power: Vec<f64>,
}

/// Planned against measured for one channel, over the planned trajectory up to its release.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Tracking {
    pub name: &'static str,
    pub unit: &'static str,
    pub rms: f64,
    pub max_abs: f64,
}

/// One throw executed on the rig.
#[derive(Clone, Debug)]
pub struct ThrowRecord {
    /// Number of the throw in this session, from 1.
    pub throw: usize,
    pub planned: Arc<Solution>,
    pub measured: MeasuredThrow,
    pub rate_hz: f64,
    /// Release and distance as measured (`None`: not released / not measured).
    pub release_time_s: Option<f64>,
    pub distance_m: Option<f64>,
    /// Margins of the limits in force for the measured motion, up to the measured release.
    pub margins: Vec<crate::pitch::Margin>,
    pub tracking: Vec<Tracking>,
    pub times: super::hitter::MotionTimes,
    pub rig_name: String,
    /// What the rig sent, as received.
    pub rig_result: Arc<crate::rig::protocol::MotionResult>,
    pub rig_samples: Vec<Arc<crate::rig::protocol::SamplesChunk>>,
    /// The pitcher profile thrown with (its arm, for the 3D view of the recording).
    pub profile: Arc<PitcherProfile>,
}

impl ThrowRecord {
    pub fn summary_json(&self) -> Value {
        json!({
            "throw": self.throw,
            "rig": self.rig_name,
            "planned_distance_m": self.planned.distance_m,
            "planned_release_time_s": self.planned.t_r_s,
            "distance_m": self.distance_m,
            "release_time_s": self.release_time_s,
            "tracking": self.tracking,
            "margins": self.margins.iter().map(|m| json!({
                "name": m.name, "limit": m.limit, "peak": m.peak, "margin": m.margin,
                "worst_time_s": m.worst_time_s,
            })).collect::<Vec<_>>(),
        })
    }

    pub fn human(&self) -> String {
        let opt = |v: Option<f64>, unit: &str| match v {
            Some(x) => format!("{x:.3} {unit}"),
            None => "not measured".into(),
        };
        let worst = self
            .tracking
            .iter()
            .map(|t| format!("{} {:.3} {}", t.name, t.max_abs, t.unit))
            .collect::<Vec<_>>()
            .join(", ");
        format!(
            "throw {}: distance {} (planned {:.3} m), release at {} (planned {:.3} s); \
             largest tracking error: {worst}",
            self.throw,
            opt(self.distance_m, "m"),
            self.planned.distance_m,
            opt(self.release_time_s, "s"),
            self.planned.t_r_s
        )
    }
}

impl PitcherState {
    /// The rig's result of a throw becomes a record: measured channels, release and distance,
    /// the tracking error against the plan, and the margins of the measured motion.
    pub(crate) fn record_throw(
        &mut self,
        planned: Arc<Solution>,
        result: Arc<crate::rig::protocol::MotionResult>,
        samples: Vec<Arc<crate::rig::protocol::SamplesChunk>>,
        times: super::hitter::MotionTimes,
        rig_name: &str,
    ) -> Result<Arc<ThrowRecord>, String> {
        let Some(r) = result.throw.as_ref() else {
            return Err("the rig's result has no throw data".into());
        };
        let n = r.torque_nm.len();
        let t_s: Vec<f64> = (0..n)
            .map(|i| (r.t0_s - result_start_s(&result, r)) + i as f64 / r.rate_hz)
            .collect();
        let measured = MeasuredThrow {
            power: r
                .torque_nm
                .iter()
                .zip(&r.motor_speed_rad_s)
                .map(|(t, w)| t * w)
                .collect(),
            t_s,
            tau: r.torque_nm.clone(),
            qm: r.motor_angle_rad.clone(),
            qm_dot: r.motor_speed_rad_s.clone(),
            q1: r.link1_angle_rad.clone(),
            q2: r.link2_angle_rad.clone(),
            q1_dot: r.link1_rate_rad_s.clone(),
            q2_dot: r.link2_rate_rad_s.clone(),
        };
        let start_s = result_start_s(&result, r);
        let release_time_s = r.release_time_s.map(|t| t - start_s);
        let tracking = tracking(&planned.trajectory, &measured);
        let margins = measured_margins(
            &measured,
            release_time_s,
            &self.limits,
            self.profile.initial.tau0_nm,
            self.profile.arm.spring_fitted_range_rad,
        );
        let rec = Arc::new(ThrowRecord {
            throw: self.throws.len() + 1,
            planned,
            rate_hz: r.rate_hz,
            release_time_s,
            distance_m: r.distance_m,
            margins,
            tracking,
            measured,
            times,
            rig_name: rig_name.to_string(),
            rig_result: result.clone(),
            rig_samples: samples,
            profile: self.profile.clone(),
        });
        self.throws.push(rec.clone());
        Ok(rec)
    }
}

/// The throw's start on the rig's clock: its first sample (a throw's samples start with the
/// motion: the torque profile's first step).
fn result_start_s(
    _result: &crate::rig::protocol::MotionResult,
    r: &crate::rig::protocol::ThrowResult,
) -> f64 {
    r.t0_s
}

/// RMS and largest |planned − measured| of torque, motor speed and the link angles, at the
/// planned trajectory's grid points up to its release (the measured samples nearest in time).
fn tracking(plan: &crate::pitch::Trajectory, m: &MeasuredThrow) -> Vec<Tracking> {
    let pairs = |planned: &[f64], measured: &[f64]| -> (f64, f64) {
        let mut sum = 0.0;
        let mut max = 0.0f64;
        let mut count = 0usize;
        for (k, p) in planned.iter().enumerate() {
            let Some(t) = plan.t_s.get(k) else { break };
            let Some(i) = nearest(&m.t_s, *t) else { break };
            let Some(v) = measured.get(i) else { break };
            let e = v - p;
            sum += e * e;
            max = max.max(e.abs());
            count += 1;
        }
        if count == 0 {
            (f64::NAN, f64::NAN)
        } else {
            ((sum / count as f64).sqrt(), max)
        }
    };
    [
        ("torque", "N·m", &plan.tau, &m.tau),
        ("motor speed", "rad/s", &plan.qm_dot, &m.qm_dot),
        ("power", "W", &plan.power, &m.power),
        ("shoulder angle q1", "rad", &plan.q1, &m.q1),
        ("elbow angle q2", "rad", &plan.q2, &m.q2),
    ]
    .into_iter()
    .map(|(name, unit, p, q)| {
        let (rms, max_abs) = pairs(p, q);
        Tracking {
            name,
            unit,
            rms,
            max_abs,
        }
    })
    .collect()
}

/// Index of the sample of `t_s` (sorted) nearest to `t`.
fn nearest(t_s: &[f64], t: f64) -> Option<usize> {
    if t_s.is_empty() {
        return None;
    }
    let i = t_s.partition_point(|x| *x < t);
    if i == 0 {
        return Some(0);
    }
    if i >= t_s.len() {
        return Some(t_s.len() - 1);
    }
    Some(if (t_s[i] - t) < (t - t_s[i - 1]) {
        i
    } else {
        i - 1
    })
}

/// The margins of the limits in force, checked pointwise on the measured samples up to the
/// measured release (or all of them, if the ball was never released): the same names and
/// meaning as the plan's margins (eq. 8–11 and the spring range).
fn measured_margins(
    m: &MeasuredThrow,
    release_s: Option<f64>,
    lim: &crate::pitch::Limits,
    tau0: f64,
    fitted_range_rad: f64,
) -> Vec<crate::pitch::Margin> {
    let end = match release_s {
        Some(t) => m.t_s.partition_point(|x| *x <= t),
        None => m.t_s.len(),
    }
    .max(1)
    .min(m.t_s.len());
    let peak = |vals: &mut dyn Iterator<Item = (f64, f64)>| crate::pitch::Margin::peak_abs(vals);
    let ts = &m.t_s[..end];
    let (qpk, qt) = peak(&mut ts.iter().zip(&m.qm_dot).map(|(t, v)| (*t, *v)));
    let (ppk, pt) = peak(&mut ts.iter().zip(&m.power).map(|(t, v)| (*t, *v)));
    let (tpk, tt) = peak(&mut ts.iter().zip(&m.tau).map(|(t, v)| (*t, *v)));
    let (rpk, rt) = peak(&mut (0..end).map(|k| {
        let prev = if k == 0 { tau0 } else { m.tau[k - 1] };
        let dt = if k == 0 {
            m.t_s.get(1).map_or(1.0, |t1| t1 - m.t_s[0])
        } else {
            m.t_s[k] - m.t_s[k - 1]
        };
        (m.t_s[k], (m.tau[k] - prev) / dt)
    }));
    let (spk, st) = peak(
        &mut ts
            .iter()
            .zip(m.qm.iter().zip(&m.q1))
            .map(|(t, (a, b))| (*t, a - b)),
    );
    crate::pitch::Margin::all(
        lim,
        fitted_range_rad,
        [(qpk, qt), (ppk, pt), (tpk, tt), (rpk, rt), (spk, st)],
    )
}
