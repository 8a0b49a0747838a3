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
//! Changing a limit drops the optimiser but keeps its controls: the next solve starts a new
//! optimiser on the new limits warm-started from them.

use super::EventKind;
use super::command::{Param, Switch};
use crate::pitch::{
    Controls, Limits, Optimizer, PitcherProfile, Progress, Solution, SolveOptions, StepStatus,
};
use serde_json::{Value, json};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError, channel};

enum Job {
    Steps(Box<Optimizer>, usize),
    Solve {
        profile: Arc<PitcherProfile>,
        limits: Limits,
        start: Option<Controls>,
        opts: SolveOptions,
    },
}

enum WorkerMsg {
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
    optimizer: Option<Box<Optimizer>>,
    warm: Option<Controls>,
    cancel: Arc<AtomicBool>,
    rx: Option<Receiver<WorkerMsg>>,
}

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
            format!(
                ", tightest {} margin {:.3} at {:.3} s",
                m.name, m.margin, m.worst_time_s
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
            optimizer: None,
            warm: None,
            cancel: Arc::new(AtomicBool::new(false)),
            rx: None,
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

    fn invalidate(&mut self) {
        if let Some(o) = self.optimizer.take() {
            self.warm = Some(o.controls().clone());
        }
    }

    pub(crate) fn set_limit(&mut self, p: Param, v: f64) -> Result<(), String> {
        p.check(v)?;
        match p {
            Param::Qmax => self.limits.qm_dot_max_rad_s = v,
            Param::Pmax => self.limits.power_max_w = v,
            Param::Taumax => self.limits.tau_max_nm = v,
            Param::Taurate => self.limits.tau_rate_max_nm_per_s = v,
            _ => return Err(format!("`{}` is a hitter parameter", p.name())),
        }
        self.invalidate();
        Ok(())
    }

    pub(crate) fn set_switch(&mut self, s: Switch, on: bool) {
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
        self.invalidate();
    }

    fn options(&self) -> SolveOptions {
        SolveOptions {
            // iteration cap and tolerances: the pitch module's defaults, so a console or script
            // solve is the same solve as `swinglab pitch solve`
            exact: self.exact,
            wall_clock_limit_s: None,
            cancel: Some(self.cancel.clone()),
            ..SolveOptions::default()
        }
    }

    /// Start the worker: `Some(n)` steps the kept optimiser (or a new one from the last
    /// controls) `n` iterations; `None` runs the pitch module's full [`crate::pitch::solve`]
    /// (multi-start on a first solve, the Lᵖ optimum first in exact mode, pointwise repairs),
    /// warm-started from the last controls when there are any. Returns whether the run is
    /// warm-started.
    pub(crate) fn start(
        &mut self,
        iterations: Option<usize>,
        waker: Option<Arc<dyn Fn() + Send + Sync>>,
    ) -> Result<bool, String> {
        if self.solving {
            return Err("the optimiser is already running".into());
        }
        self.cancel.store(false, Ordering::SeqCst);
        let (job, warm) = match iterations {
            Some(n) => match self.optimizer.take() {
                Some(o) => (Job::Steps(o, n), true),
                None => {
                    let o = Optimizer::new(
                        &self.profile,
                        &self.limits,
                        self.warm.as_ref(),
                        self.options(),
                    )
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
                let warm = self.warm.is_some();
                (
                    Job::Solve {
                        profile: self.profile.clone(),
                        limits: self.limits.clone(),
                        start: self.warm.clone(),
                        opts: self.options(),
                    },
                    warm,
                )
            }
        };
        let (tx, rx) = channel();
        let cancel = self.cancel.clone();
        let spawn = std::thread::Builder::new()
            .name("pitch-optimiser".into())
            .spawn(move || {
                let wake = || {
                    if let Some(w) = &waker {
                        w()
                    }
                };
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
                                        let _ = tx.send(WorkerMsg::Progress(p));
                                        wake();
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
                            let _ = tx.send(WorkerMsg::Progress(p.clone()));
                            wake();
                        };
                        match crate::pitch::solve(
                            &profile,
                            &limits,
                            start.as_ref(),
                            opts,
                            &mut on_progress,
                        ) {
                            Ok(sol) => {
                                let status = if sol.converged {
                                    StepStatus::Converged
                                } else if cancel.load(Ordering::SeqCst) {
                                    StepStatus::Stopped("cancelled".into())
                                } else if sol.warnings.is_empty() {
                                    StepStatus::Stopped("not converged".into())
                                } else {
                                    StepStatus::Stopped(sol.warnings.join("; "))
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
                let _ = tx.send(msg);
                wake();
            });
        if let Err(e) = spawn {
            return Err(format!("cannot start the optimiser thread: {e}"));
        }
        self.rx = Some(rx);
        self.solving = true;
        Ok(warm)
    }

    pub(crate) fn cancel(&mut self) {
        if self.solving {
            self.cancel.store(true, Ordering::SeqCst);
        }
    }

    /// Turn the worker's messages into events. With `block`, waits for at least one message.
    pub(crate) fn drain(&mut self, block: bool) -> Vec<EventKind> {
        let mut out = Vec::new();
        let Some(rx) = self.rx.as_ref() else {
            return out;
        };
        let mut first = block;
        loop {
            let msg = if first {
                first = false;
                match rx.recv() {
                    Ok(m) => m,
                    Err(_) => WorkerMsg::Failed("the optimiser thread ended unexpectedly".into()),
                }
            } else {
                match rx.try_recv() {
                    Ok(m) => m,
                    Err(TryRecvError::Empty) => break,
                    Err(TryRecvError::Disconnected) => {
                        WorkerMsg::Failed("the optimiser thread ended unexpectedly".into())
                    }
                }
            };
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
                    self.rx = None;
                    let sol: Arc<Solution> = Arc::from(solution);
                    self.warm = Some(match &optimizer {
                        Some(o) => o.controls().clone(),
                        None => sol.controls.clone(),
                    });
                    self.optimizer = optimizer;
                    match status {
                        Ok(s) => {
                            let name = status_name(&s);
                            self.last_status = Some(name.clone());
                            self.last = Some(sol.clone());
                            out.push(EventKind::Solved {
                                status: name,
                                solution: sol,
                            });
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
                    break;
                }
                WorkerMsg::Failed(e) => {
                    self.solving = false;
                    self.rx = None;
                    self.last_status = Some(format!("error: {e}"));
                    out.push(EventKind::Notice {
                        level: "error".into(),
                        text: e,
                    });
                    break;
                }
            }
        }
        out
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
        Ok(s)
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
