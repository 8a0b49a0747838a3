//! The session engine: ONE engine for both experiments, commands in, events out.
//!
//! - [`Command`] (parsed from the script language by [`command`]/[`script`]) goes in through
//!   [`Engine::handle`]; every state change comes out as an [`Event`] with a timestamp from the
//!   shell's [`Clock`], delivered to every [`Subscriber`] (the MCAP recorder, a printer, the TUI).
//! - The engine has no terminal, file or clock inside: profiles come from a [`Loader`] closure
//!   supplied by the shell ([`files::load_profile`] is the usual one), time from the `Clock`.
//! - Deterministic for a seed: one ChaCha8 stream per session, re-seeded by `seed`, `reset` and
//!   profile selection.
//! - State ([`HitterState`], [`PitcherState`]) is public and read-only through
//!   [`Engine::hitter`] / [`Engine::pitcher`], so shells draw it without recomputing anything.
//! - The pitcher's optimiser runs on a worker thread (see [`pitcher`]): [`Engine::handle`]
//!   starts it and returns; [`Engine::poll`] turns the worker's progress into events (the TUI
//!   calls it when the waker fires); [`Engine::wait`] blocks until the worker is done (headless
//!   runs). Both shells run the same code path.

pub mod command;
pub mod files;
pub mod hitter;
pub mod pitcher;
pub mod recording;
pub mod script;
pub mod study;

pub use command::{Command, Param, ParseError, Switch};
pub use hitter::{FitSummary, HitRecord, HitterState, RigSummary};
pub use pitcher::PitcherState;

use crate::bat::BatProfile;
use crate::pitch::PitcherProfile;
use serde_json::{Value, json};
use std::sync::Arc;

/// Nanoseconds since the session started (or any monotone origin the shell chooses).
pub trait Clock: Send {
    fn now_ns(&self) -> u64;
}

/// A clock for tests and replays: every reading advances by `step_ns`.
pub struct TickClock {
    next: std::sync::atomic::AtomicU64,
    step_ns: u64,
}

impl TickClock {
    pub fn new(step_ns: u64) -> Self {
        Self {
            next: std::sync::atomic::AtomicU64::new(0),
            step_ns,
        }
    }
}

impl Clock for TickClock {
    fn now_ns(&self) -> u64 {
        self.next
            .fetch_add(self.step_ns, std::sync::atomic::Ordering::Relaxed)
    }
}

/// A loaded profile, as the shell's loader returns it.
#[derive(Clone, Debug)]
pub enum LoadedProfile {
    Bat(Arc<BatProfile>),
    Pitcher(Arc<PitcherProfile>),
}

/// Loads a profile given the argument of `profile ARG`; the error text is shown as is.
pub type Loader = Box<dyn FnMut(&str) -> Result<LoadedProfile, String> + Send>;

/// Anyone who wants the events: the recorder, a printer, the TUI.
pub trait Subscriber {
    fn on_event(&mut self, event: &Event);
}

impl<F: FnMut(&Event)> Subscriber for F {
    fn on_event(&mut self, event: &Event) {
        self(event)
    }
}

/// Which experiment a profile belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Experiment {
    Hitter,
    Pitcher,
}

impl Experiment {
    pub fn kind_name(self) -> &'static str {
        match self {
            Experiment::Hitter => "bat",
            Experiment::Pitcher => "pitcher",
        }
    }
}

/// One state change, stamped with the shell's clock.
#[derive(Clone, Debug)]
pub struct Event {
    pub t_ns: u64,
    pub kind: EventKind,
}

/// What happened.
#[derive(Clone, Debug)]
pub enum EventKind {
    /// A command as given (script syntax), and who gave it (`script`, `tui`, …).
    Command { line: String, source: String },
    /// A profile was selected (also emitted again when the seed changes).
    Session {
        experiment: Experiment,
        name: String,
        path: String,
        profile_text: String,
        seed: u64,
        summary: Value,
    },
    /// A parameter changed.
    Param { name: String, value: String },
    /// All hits forgotten.
    Reset,
    /// One hit of the sweet-spot search, with the fit after it.
    Hit(Arc<HitRecord>),
    /// α or the cost form changed: all costs re-evaluated, the fit re-made (no new hit).
    Refit {
        after_swing: usize,
        /// Cost of every hit so far with the new settings.
        costs: Vec<f64>,
        fit: FitSummary,
        next_x_m: f64,
    },
    /// The stop rule fired.
    Stopped {
        reason: String,
        swings: usize,
        p_min_m: Option<f64>,
    },
    /// The optimiser started (solve or step) on its worker thread.
    SolveStarted {
        exact: bool,
        warm_start: bool,
        iterations: Option<usize>,
    },
    /// One optimiser iteration.
    Iterate(crate::pitch::Progress),
    /// The optimiser stopped: `status` is `converged`, `continue` (after `step`) or a reason.
    Solved {
        status: String,
        solution: Arc<crate::pitch::Solution>,
    },
    /// The current torque profile simulated.
    Pitched(Arc<crate::pitch::Solution>),
    /// Something the user should know; `error` means a command failed.
    Notice { level: String, text: String },
}

impl Event {
    /// Short event name used in `--json` output.
    pub fn name(&self) -> &'static str {
        match &self.kind {
            EventKind::Command { .. } => "command",
            EventKind::Session { .. } => "session",
            EventKind::Param { .. } => "param",
            EventKind::Reset => "reset",
            EventKind::Hit(_) => "hit",
            EventKind::Refit { .. } => "refit",
            EventKind::Stopped { .. } => "stopped",
            EventKind::SolveStarted { .. } => "solve_started",
            EventKind::Iterate(_) => "iterate",
            EventKind::Solved { .. } => "solved",
            EventKind::Pitched(_) => "pitched",
            EventKind::Notice { .. } => "notice",
        }
    }

    /// One JSON object per event (`--json`). Bulky arrays (signals, spectra, trajectories)
    /// are left out: they are in the MCAP recording.
    pub fn to_json(&self) -> Value {
        let mut v = match &self.kind {
            EventKind::Command { line, source } => json!({"line": line, "source": source}),
            EventKind::Session {
                experiment,
                name,
                path,
                seed,
                summary,
                ..
            } => json!({"experiment": experiment, "profile": name, "path": path, "seed": seed,
                         "summary": summary}),
            EventKind::Param { name, value } => json!({"name": name, "value": value}),
            EventKind::Reset => json!({}),
            EventKind::Hit(h) => h.summary_json(),
            EventKind::Refit {
                after_swing,
                costs,
                fit,
                next_x_m,
            } => json!({"after_swing": after_swing, "costs": costs,
                        "coefficients": fit.coefficients, "x_min_m": fit.x_min_m,
                        "p_min_m": fit.p_min_m, "next_x_m": next_x_m}),
            EventKind::Stopped {
                reason,
                swings,
                p_min_m,
            } => json!({"reason": reason, "swings": swings, "p_min_m": p_min_m}),
            EventKind::SolveStarted {
                exact,
                warm_start,
                iterations,
            } => json!({"exact": exact, "warm_start": warm_start, "iterations": iterations}),
            EventKind::Iterate(p) => pitcher::progress_json(p),
            EventKind::Solved { status, solution } => {
                let mut s = pitcher::solution_summary_json(solution);
                s["status"] = json!(status);
                s
            }
            EventKind::Pitched(s) => pitcher::solution_summary_json(s),
            EventKind::Notice { level, text } => json!({"level": level, "text": text}),
        };
        v["event"] = json!(self.name());
        v["t_ns"] = json!(self.t_ns);
        v
    }

    /// One human-readable line.
    pub fn human(&self) -> String {
        match &self.kind {
            EventKind::Command { line, .. } => format!("> {line}"),
            EventKind::Session {
                experiment,
                name,
                path,
                seed,
                summary,
                ..
            } => format!(
                "profile {name} ({}, {path}), seed {seed}: {}",
                experiment.kind_name(),
                summary
                    .get("text")
                    .and_then(|t| t.as_str())
                    .unwrap_or_default()
            ),
            EventKind::Param { name, value } => format!("set {name} = {value}"),
            EventKind::Reset => "reset: all hits forgotten".to_string(),
            EventKind::Hit(h) => h.human(),
            EventKind::Refit {
                after_swing,
                fit,
                next_x_m,
                ..
            } => format!(
                "refit over {after_swing} hits: estimate p = {:.4} m, next x = {next_x_m:.4} m",
                fit.p_min_m
            ),
            EventKind::Stopped {
                reason,
                swings,
                p_min_m,
            } => match p_min_m {
                Some(p) => {
                    format!("stopped ({reason}) after {swings} swings: sweet spot p = {p:.4} m")
                }
                None => format!("stopped ({reason}) after {swings} swings"),
            },
            EventKind::SolveStarted {
                exact,
                warm_start,
                iterations,
            } => format!(
                "optimiser started ({}{}, {})",
                if *exact {
                    "exact constraints"
                } else {
                    "Lp-approximated constraints"
                },
                if *warm_start { ", warm start" } else { "" },
                match iterations {
                    Some(n) => format!("{n} iteration(s)"),
                    None => "to convergence".to_string(),
                }
            ),
            EventKind::Iterate(p) => format!(
                "iteration {:>3}: distance {:.3} m, objective {:.4}, violation {:.3e}, step {:.3e}",
                p.iteration, p.distance_m, p.objective, p.constraint_violation, p.step_size
            ),
            EventKind::Solved { status, solution } => {
                format!("optimiser {status}: {}", pitcher::solution_line(solution))
            }
            EventKind::Pitched(s) => format!("pitch: {}", pitcher::solution_line(s)),
            EventKind::Notice { level, text } => format!("{level}: {text}"),
        }
    }
}

/// A command that failed; the engine state is unchanged (or consistently partial, e.g. after
/// some of `swing 5`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct EngineError(pub String);

fn err<T>(s: impl Into<String>) -> Result<T, EngineError> {
    Err(EngineError(s.into()))
}

/// The engine. See the module docs.
pub struct Engine {
    clock: Box<dyn Clock>,
    loader: Loader,
    subscribers: Vec<Box<dyn Subscriber>>,
    seed: u64,
    active: Option<Experiment>,
    hitter: Option<HitterState>,
    pitcher: Option<PitcherState>,
    waker: Option<Arc<dyn Fn() + Send + Sync>>,
    source: String,
}

/// Quantities `expect` and shells can ask for (see [`Engine::quantity`]).
pub const QUANTITIES: &[(&str, &str)] = &[
    (
        "sweet_spot_m",
        "hitter: sweet-spot estimate p_min from the handle end, m",
    ),
    (
        "sweet_spot_x_m",
        "hitter: sweet-spot estimate on the range x_min, m",
    ),
    ("swings", "hitter: hits so far"),
    (
        "converged",
        "hitter: 1 if the stop rule fired by tolerance, else 0 (pitcher: optimiser converged)",
    ),
    ("next_x_m", "hitter: impact coordinate of the next swing, m"),
    ("x_m", "hitter: last hit's x, m"),
    ("p_m", "hitter: last hit's p from the handle, m"),
    ("cost", "hitter: last hit's cost H"),
    ("jerk", "hitter: last hit's raw jerk"),
    ("tau_ratio", "hitter: last hit's τ_ratio"),
    ("tau_total", "hitter: last hit's τ_total"),
    (
        "joint_velocity_rad_s",
        "hitter: last hit's joint velocity, rad/s",
    ),
    (
        "ball_speed_mps",
        "hitter: last hit's ball speed; pitcher: release speed, m/s",
    ),
    (
        "bat_speed_mps",
        "hitter: last hit's bat speed at the impact point, m/s",
    ),
    ("cutoff_hz", "hitter: current cut-off, Hz"),
    ("f1_hz", "hitter: first natural frequency, Hz"),
    ("f2_hz", "hitter: second natural frequency, Hz"),
    ("alpha", "hitter: current α"),
    (
        "distance_m",
        "pitcher: throw distance of the last solution, m",
    ),
    (
        "iterations",
        "pitcher: optimiser iterations of the last solve (cumulative over steps)",
    ),
    ("max_qm_dot", "pitcher: peak motor speed, rad/s"),
    ("max_tau", "pitcher: peak torque, N·m"),
    ("max_power", "pitcher: peak power, W"),
    ("release_speed_mps", "pitcher: release speed, m/s"),
    ("release_angle_deg", "pitcher: release angle, degrees"),
    ("t_r_s", "pitcher: release time, s"),
    ("x_r_m", "pitcher: release position, m"),
    ("margin_qm_dot", "pitcher: Q_max − peak motor speed, rad/s"),
    ("margin_power", "pitcher: P_max − peak power, W"),
    ("margin_tau", "pitcher: τ̄ − peak torque, N·m"),
    (
        "margin_tau_rate",
        "pitcher: torque-rate limit − peak, N·m/s",
    ),
    (
        "margin_spring_range",
        "pitcher: spring range − peak |qm − q1|, rad",
    ),
    ("seed", "the current seed"),
];

impl Engine {
    pub fn new(clock: Box<dyn Clock>, loader: Loader) -> Self {
        Self {
            clock,
            loader,
            subscribers: Vec::new(),
            seed: 0,
            active: None,
            hitter: None,
            pitcher: None,
            waker: None,
            source: "script".to_string(),
        }
    }

    /// Add a subscriber; it receives every later event.
    pub fn subscribe(&mut self, s: Box<dyn Subscriber>) {
        self.subscribers.push(s);
    }

    /// Called (from the worker thread) whenever the worker has news: the TUI posts a wake-up
    /// to its own event loop and then calls [`Engine::poll`].
    pub fn set_waker(&mut self, waker: Arc<dyn Fn() + Send + Sync>) {
        self.waker = Some(waker);
    }

    /// Label of the `/command` source (`script`, `tui`, `replay`).
    pub fn set_source(&mut self, source: &str) {
        self.source = source.to_string();
    }

    pub fn seed(&self) -> u64 {
        self.seed
    }
    pub fn active(&self) -> Option<Experiment> {
        self.active
    }
    pub fn hitter(&self) -> Option<&HitterState> {
        self.hitter.as_ref()
    }
    pub fn pitcher(&self) -> Option<&PitcherState> {
        self.pitcher.as_ref()
    }
    /// True while the optimiser's worker thread runs.
    pub fn busy(&self) -> bool {
        self.pitcher.as_ref().is_some_and(|p| p.solving)
    }

    fn emit(&mut self, kind: EventKind) {
        let ev = Event {
            t_ns: self.clock.now_ns(),
            kind,
        };
        for s in &mut self.subscribers {
            s.on_event(&ev);
        }
    }

    fn notice(&mut self, level: &str, text: String) {
        self.emit(EventKind::Notice {
            level: level.to_string(),
            text,
        });
    }

    /// Execute one command. The command itself is emitted first (so the recording replays);
    /// a failure is emitted as an `error` notice and returned.
    pub fn handle(&mut self, cmd: &Command) -> Result<(), EngineError> {
        let line = cmd.to_string();
        let source = self.source.clone();
        self.emit(EventKind::Command { line, source });
        let r = self.dispatch(cmd);
        if let Err(e) = &r {
            self.notice("error", e.0.clone());
        }
        r
    }

    fn need_hitter(&mut self) -> Result<&mut HitterState, EngineError> {
        match (self.active, self.hitter.as_mut()) {
            (Some(Experiment::Hitter), Some(h)) => Ok(h),
            _ => err("this command needs a bat profile: select one with `profile bats/NAME`"),
        }
    }

    fn need_pitcher(&mut self) -> Result<&mut PitcherState, EngineError> {
        match (self.active, self.pitcher.as_mut()) {
            (Some(Experiment::Pitcher), Some(p)) => Ok(p),
            _ => {
                err("this command needs a pitcher profile: select one with `profile pitchers/NAME`")
            }
        }
    }

    fn dispatch(&mut self, cmd: &Command) -> Result<(), EngineError> {
        if self.busy() && !matches!(cmd, Command::Cancel | Command::Seed(_)) {
            return err("the optimiser is running: wait for it or `cancel` it first");
        }
        match cmd {
            Command::Profile(arg) => {
                let loaded = (self.loader)(arg).map_err(EngineError)?;
                self.select(loaded)
            }
            Command::Seed(s) => {
                self.seed = *s;
                if let Some(h) = self.hitter.as_mut() {
                    h.reseed(*s);
                }
                self.emit(EventKind::Param {
                    name: "seed".into(),
                    value: s.to_string(),
                });
                self.emit_session();
                Ok(())
            }
            Command::Swing(n) => {
                self.need_hitter()?;
                for _ in 0..*n {
                    self.swing_once(None)?;
                }
                Ok(())
            }
            Command::Auto { max, tol } => {
                let h = self.need_hitter()?;
                if let Some(m) = max {
                    h.controller.config.max_swings = *m;
                }
                if let Some(t) = tol {
                    h.controller.config.tolerance_m = *t;
                }
                // A previous stop (e.g. budget) is re-evaluated with the new settings.
                h.refresh_stop();
                loop {
                    let h = self.need_hitter()?;
                    if h.stopped.is_some() {
                        break;
                    }
                    self.swing_once(None)?;
                }
                Ok(())
            }
            Command::Hit(x) => {
                let h = self.need_hitter()?;
                let l = h.profile.range_length_m;
                if !(0.0..=l).contains(x) {
                    return err(format!(
                        "hit {x}: expected an impact coordinate x in [0, {l}] m (the profile's range)"
                    ));
                }
                self.swing_once(Some(*x))
            }
            Command::Reset => {
                let seed = self.seed;
                let h = self.need_hitter()?;
                h.reset(seed);
                self.emit(EventKind::Reset);
                Ok(())
            }
            Command::Set(p, v) => self.set_param(*p, *v),
            Command::SetSwitch(s, on) => {
                let p = self.need_pitcher()?;
                p.set_switch(*s, *on);
                self.emit(EventKind::Param {
                    name: s.name().into(),
                    value: if *on { "on" } else { "off" }.into(),
                });
                Ok(())
            }
            Command::SetCost(form) => {
                let h = self.need_hitter()?;
                h.set_cost_form(*form).map_err(EngineError)?;
                self.emit(EventKind::Param {
                    name: "cost".into(),
                    value: form.name().into(),
                });
                self.emit_refit();
                Ok(())
            }
            Command::Solve => self.start_solve(None),
            Command::Step(n) => self.start_solve(Some((*n).max(1))),
            Command::Pitch => {
                let p = self.need_pitcher()?;
                let s = p.pitch().map_err(EngineError)?;
                self.emit(EventKind::Pitched(s));
                Ok(())
            }
            Command::Cancel => {
                if let Some(p) = self.pitcher.as_mut() {
                    p.cancel();
                }
                Ok(())
            }
        }
    }

    fn select(&mut self, loaded: LoadedProfile) -> Result<(), EngineError> {
        match loaded {
            LoadedProfile::Bat(b) => {
                let st = HitterState::new(b, self.seed).map_err(EngineError)?;
                self.hitter = Some(st);
                self.active = Some(Experiment::Hitter);
            }
            LoadedProfile::Pitcher(p) => {
                let st = PitcherState::new(p);
                self.pitcher = Some(st);
                self.active = Some(Experiment::Pitcher);
            }
        }
        self.emit_session();
        Ok(())
    }

    fn emit_session(&mut self) {
        let kind = match self.active {
            Some(Experiment::Hitter) => self.hitter.as_ref().map(|h| EventKind::Session {
                experiment: Experiment::Hitter,
                name: h.profile.name.clone(),
                path: h.profile.path.display().to_string(),
                profile_text: h.profile.source_text.clone(),
                seed: self.seed,
                summary: h.summary_json(),
            }),
            Some(Experiment::Pitcher) => self.pitcher.as_ref().map(|p| EventKind::Session {
                experiment: Experiment::Pitcher,
                name: p.profile.name.clone(),
                path: p.profile.path.display().to_string(),
                profile_text: p.profile.source_text.clone(),
                seed: self.seed,
                summary: p.summary_json(),
            }),
            None => None,
        };
        if let Some(k) = kind {
            self.emit(k);
        }
    }

    fn swing_once(&mut self, at: Option<f64>) -> Result<(), EngineError> {
        let h = self.need_hitter()?;
        let rec = h.swing(at).map_err(EngineError)?;
        let stop = h.stopped;
        let p_min = rec.fit.as_ref().map(|f| f.p_min_m);
        let swings = h.hits.len();
        let newly_stopped = stop.is_some() && !h.stop_reported;
        if newly_stopped {
            h.stop_reported = true;
        }
        self.emit(EventKind::Hit(rec));
        if newly_stopped && let Some(r) = stop {
            self.emit(EventKind::Stopped {
                reason: hitter::stop_name(r).to_string(),
                swings,
                p_min_m: p_min,
            });
        }
        Ok(())
    }

    fn set_param(&mut self, p: Param, v: f64) -> Result<(), EngineError> {
        use Param::*;
        match p {
            Alpha | Cutoff | Rate | Noise | AngleNoise | Tolerance | MaxSwings => {
                let h = self.need_hitter()?;
                h.set_param(p, v).map_err(EngineError)?;
            }
            Qmax | Pmax | Taumax | Taurate => {
                let ps = self.need_pitcher()?;
                ps.set_limit(p, v).map_err(EngineError)?;
            }
        }
        self.emit(EventKind::Param {
            name: p.name().into(),
            value: format!("{v}"),
        });
        if p == Alpha {
            self.emit_refit();
        }
        Ok(())
    }

    /// After α or the cost form changed: every cost and the fit are new.
    fn emit_refit(&mut self) {
        let kind = self.hitter.as_ref().and_then(|h| {
            h.fit.map(|fit| EventKind::Refit {
                after_swing: h.hits.len(),
                costs: h.controller.costs(),
                fit,
                next_x_m: h.next_x_m,
            })
        });
        if let Some(k) = kind {
            self.emit(k);
        }
    }

    fn start_solve(&mut self, iterations: Option<usize>) -> Result<(), EngineError> {
        let waker = self.waker.clone();
        let p = self.need_pitcher()?;
        let warm = p.start(iterations, waker).map_err(EngineError)?;
        let exact = p.exact;
        self.emit(EventKind::SolveStarted {
            exact,
            warm_start: warm,
            iterations,
        });
        Ok(())
    }

    /// Drain the worker's news into events (non-blocking). Returns true if anything arrived.
    pub fn poll(&mut self) -> bool {
        self.pump(false)
    }

    /// Block until the worker (if any) is done, emitting its events as they come.
    pub fn wait(&mut self) {
        while self.busy() {
            self.pump(true);
        }
    }

    fn pump(&mut self, block: bool) -> bool {
        let Some(p) = self.pitcher.as_mut() else {
            return false;
        };
        let kinds = p.drain(block);
        let any = !kinds.is_empty();
        for k in kinds {
            self.emit(k);
        }
        any
    }

    /// Cancel a running solve and wait for the worker (profile change, quit, Ctrl-C).
    pub fn shutdown(&mut self) {
        if let Some(p) = self.pitcher.as_mut() {
            p.cancel();
        }
        self.wait();
    }

    /// The value of a named quantity (for `expect` and shells); `Err` lists the known names
    /// when the name is unknown, or says why the value is not available yet.
    pub fn quantity(&self, name: &str) -> Result<f64, QuantityError> {
        if !QUANTITIES.iter().any(|(n, _)| *n == name) {
            return Err(QuantityError::Unknown(name.to_string()));
        }
        if name == "seed" {
            return Ok(self.seed as f64);
        }
        let v = match self.active {
            Some(Experiment::Hitter) => self.hitter.as_ref().and_then(|h| h.quantity(name)),
            Some(Experiment::Pitcher) => self.pitcher.as_ref().and_then(|p| p.quantity(name)),
            None => None,
        };
        v.ok_or_else(|| QuantityError::Unavailable(name.to_string()))
    }
}

impl Drop for Engine {
    fn drop(&mut self) {
        if let Some(p) = self.pitcher.as_mut() {
            p.cancel();
        }
    }
}

/// Why [`Engine::quantity`] has no value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QuantityError {
    #[error("unknown quantity `{0}`")]
    Unknown(String),
    #[error("`{0}` has no value yet in this session (wrong experiment, or nothing done yet)")]
    Unavailable(String),
}

/// Known quantity names, comma separated (for error messages).
pub fn quantity_names() -> String {
    QUANTITIES
        .iter()
        .map(|(n, _)| *n)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Benchmarks of the session engine (wired into `swinglab bench` by the coordinator): one
/// swing of each study bat through the engine, and the 100-run convergence study (issue 4),
/// reported one row per bat in the note.
pub fn bench(report: &mut dyn FnMut(&str, f64, &str)) {
    use std::time::Instant;
    for bat in study::STUDY_BATS {
        let path = crate::profile::resolve(bat, "bats");
        let profile = match BatProfile::load(&path) {
            Ok(p) => Arc::new(p),
            Err(e) => {
                report(&format!("session/{bat}"), 0.0, &format!("skipped: {e}"));
                continue;
            }
        };
        let t = Instant::now();
        let mut engine = Engine::new(
            Box::new(TickClock::new(1)),
            Box::new({
                let p = profile.clone();
                move |_: &str| Ok(LoadedProfile::Bat(p.clone()))
            }),
        );
        if engine
            .handle(&Command::Profile((*bat).to_string()))
            .is_err()
        {
            continue;
        }
        report(
            &format!("session/{bat}/profile+rig"),
            t.elapsed().as_secs_f64(),
            "",
        );
        let n = 20;
        let t = Instant::now();
        let _ = engine.handle(&Command::Swing(n));
        report(
            &format!("session/{bat}/swing"),
            t.elapsed().as_secs_f64() / n as f64,
            "per swing: simulated hit, features, spectrum, fit",
        );
        let opts = study::StudyOptions {
            alpha: study::STUDY_ALPHA,
            ..study::StudyOptions::default()
        };
        let t = Instant::now();
        match study::study(profile, opts) {
            Ok(row) => {
                let note = format!(
                    "ball-speed max p*={:.4} m: median {} swings, {:.0}% within 1 cm by swing {}; \
                     τ_ratio max p*={:.4} m: median {} swings, {:.0}% by swing {}",
                    row.ball_speed.target_p_m,
                    row.ball_speed.median_swings,
                    100.0 * row.ball_speed.share_by_swing,
                    opts.by_swing,
                    row.tau_ratio.target_p_m,
                    row.tau_ratio.median_swings,
                    100.0 * row.tau_ratio.share_by_swing,
                    opts.by_swing
                );
                report(
                    &format!("session/{bat}/convergence-study-{}-runs", opts.runs),
                    t.elapsed().as_secs_f64(),
                    &note,
                );
            }
            Err(e) => report(&format!("session/{bat}/convergence-study"), 0.0, &e),
        }
    }
}
