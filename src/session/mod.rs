//! The session engine: ONE engine for both experiments, commands in, events out.
//!
//! - [`Command`] (parsed from the script language by [`command`]/[`script`]) goes in through
//!   [`Engine::handle`]; every state change comes out as an [`Event`] stamped on the session's
//!   time axis, delivered to every [`Subscriber`] (the MCAP recorder, a printer, the TUI).
//! - The engine has no terminal, file, socket or clock inside: profiles come from a [`Loader`]
//!   closure, network rigs from a [`Connector`] closure, both supplied by the shell.
//! - **The robot is a rig** ([`crate::rig`]): swings and throws go to it as protocol messages and
//!   its measurements come back the same way, from the in-process simulated rig (the default) or
//!   a network rig. Features, fit, controller, optimiser and recording are the same code for both.
//! - **Long work runs off the caller's thread**: a batch of swings, a throw, a solve. `handle`
//!   starts it and returns; the rig's thread (or socket) and the optimiser's worker report into
//!   one inbox; [`Engine::poll`] (the TUI, when the waker fires) and [`Engine::wait`] (headless)
//!   turn what arrived into events, on the caller's thread. `stop` halts at once.
//! - **Time** ([`Event::t_ns`], MCAP log time): the rig's clock, mapped onto ns since the session
//!   started. The simulated rig's clock advances only by each motion's modelled duration; a
//!   network rig's is its own (its heartbeats move it while idle). A motion's samples sit inside
//!   its interval; events between motions carry the time of the last motion's end; the axis
//!   never runs backwards, and it does not move during a motion until its result is in, so every
//!   recorded message of a motion lies within it. Optimiser iterations take no time on it.
//! - Deterministic for a seed: one ChaCha8 stream per session, re-seeded by `seed`, `reset` and
//!   profile selection; each swing's noise seed is drawn from it and sent to the rig.
//! - State ([`HitterState`], [`PitcherState`], [`RigView`]) is public and read-only through
//!   [`Engine::hitter`] / [`Engine::pitcher`] / [`Engine::rig`], so shells draw it without
//!   recomputing anything.

pub mod arm3d;
pub mod command;
pub mod encode;
mod event;
pub mod files;
pub mod hitter;
pub mod pitcher;
pub mod recording;
mod rig_view;
pub mod script;
pub mod study;

pub use command::{Command, Param, ParseError, RigCommand, Switch};
pub use event::{Event, EventKind};
pub use hitter::{FitSummary, HitRecord, HitterState, MotionTimes, RigSummary};
pub use pitcher::{PitcherState, ThrowRecord};
pub use rig_view::{MotionView, RigMode, RigStatus, RigView};

use crate::bat::BatProfile;
use crate::pitch::PitcherProfile;
use crate::rig::protocol::{self, FromRig, RigHello, RigKind, SamplesChunk, ToRig};
use crate::rig::{RigEvent, RigLink, RigSink};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};

/// A loaded profile, as the shell's loader returns it.
#[derive(Clone, Debug)]
pub enum LoadedProfile {
    Bat(Arc<BatProfile>),
    Pitcher(Arc<PitcherProfile>),
}

/// Loads a profile given the argument of `profile ARG`; the error text is shown as is.
pub type Loader = Box<dyn FnMut(&str) -> Result<LoadedProfile, String> + Send>;

/// Opens a network rig at an address (`tcp://HOST:PORT`): returns at once with a link that
/// connects in the background and reports its `hello` (or the failure) through the sink.
pub type Connector = Box<dyn FnMut(&str, RigSink) -> Result<Box<dyn RigLink>, String> + Send>;

/// What a [`Gate`] is asked about: work that is about to produce data.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorkItem<'a> {
    /// `swing`, `throw` or `solve`.
    pub what: &'static str,
    pub experiment: Experiment,
    /// The active profile's file stem (e.g. `wood-rod`).
    pub profile: &'a str,
}

/// Asked before every swing, throw and solve; an `Err` refuses the work with that message (the
/// shells use it to open the recording before the first data, and to stop a session whose
/// recording failed).
pub type Gate = Box<dyn FnMut(&WorkItem) -> Result<(), String> + Send>;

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
    fn rig_kind(self) -> RigKind {
        match self {
            Experiment::Hitter => RigKind::Hitter,
            Experiment::Pitcher => RigKind::Pitcher,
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

/// What arrives from the threads that work for the engine.
#[allow(clippy::large_enum_variant)] // a few per motion or iteration: not worth a box
enum Inbox {
    Rig { generation: u64, event: RigEvent },
    Solver(pitcher::WorkerMsg),
}

type Waker = Arc<Mutex<Option<Arc<dyn Fn() + Send + Sync>>>>;

fn wake(w: &Waker) {
    if let Some(f) = w.lock().ok().and_then(|g| g.clone()) {
        f();
    }
}

/// The link to the rig, by kind (the in-process rig also follows `set rate/noise`).
enum Link {
    Sim(crate::rig::link::SimLink),
    Net(Box<dyn RigLink>),
}

impl Link {
    fn send(&mut self, m: ToRig) -> Result<(), String> {
        match self {
            Link::Sim(l) => l.send(m),
            Link::Net(l) => l.send(m),
        }
    }
    fn address(&self) -> String {
        match self {
            Link::Sim(l) => l.address(),
            Link::Net(l) => l.address(),
        }
    }
    fn close(&mut self) {
        match self {
            Link::Sim(l) => l.close(),
            Link::Net(l) => l.close(),
        }
    }
}

/// The motion the rig is executing.
struct Pending {
    id: u64,
    what: Planned,
    /// Session time when it was sent.
    sent_ns: u64,
    accepted: Option<protocol::Accepted>,
    samples: Vec<Arc<SamplesChunk>>,
}

enum Planned {
    Swing(hitter::PlannedSwing),
    Throw(Arc<crate::pitch::Solution>),
}

impl Planned {
    fn name(&self) -> &'static str {
        match self {
            Planned::Swing(_) => "swing",
            Planned::Throw(_) => "throw",
        }
    }
}

/// A batch of motions (`swing N`, `auto`, `hit X`, `throw`).
struct Job {
    kind: JobKind,
    done: usize,
    stop_requested: bool,
}

enum JobKind {
    /// `total`: `None` = until the stop rule (`auto`); `at`: one hit at this x.
    Swings {
        total: Option<usize>,
        at: Option<f64>,
    },
    Throw,
}

/// The engine. See the module docs.
pub struct Engine {
    loader: Loader,
    connector: Option<Connector>,
    gate: Option<Gate>,
    subscribers: Vec<Box<dyn Subscriber>>,
    seed: u64,
    active: Option<Experiment>,
    hitter: Option<HitterState>,
    pitcher: Option<PitcherState>,
    waker: Waker,
    source: String,
    wall_start_utc: Option<String>,
    /// The session's time axis, ns (see the module docs).
    now_ns: u64,
    inbox_tx: Sender<Inbox>,
    inbox: Receiver<Inbox>,
    rig: RigView,
    link: Option<Link>,
    /// Incremented for every new link: events of an old one are dropped.
    generation: u64,
    /// The rig's clock at its hello, and the session time it maps to.
    origin: Option<(f64, u64)>,
    next_motion_id: u64,
    pending: Option<Pending>,
    job: Option<Job>,
    /// How the last long work ended, for [`Engine::wait`] (headless runs exit non-zero on it).
    outcome: Option<EngineError>,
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

/// Largest number of inbox messages one [`Engine::poll`] handles before it returns (and wakes
/// the shell again), so a burst never holds the shell's thread for long.
const POLL_BUDGET: usize = 32;

/// How the notices of a rig's loss begin (the console's message line shows how to go on in
/// their place, `tui::render::footer`): the loss, its status event (`rig: lost: …`), and a
/// connection that never came up.
pub const RIG_LOST: &str = "rig lost";
pub const LOST: &str = "lost";
pub const COULD_NOT_CONNECT: &str = "could not connect to the rig";

impl Engine {
    /// An engine with no profile and the simulated rig (created at the first profile).
    pub fn new(loader: Loader) -> Self {
        let (inbox_tx, inbox) = channel();
        Self {
            loader,
            connector: None,
            gate: None,
            subscribers: Vec::new(),
            seed: 0,
            active: None,
            hitter: None,
            pitcher: None,
            waker: Arc::new(Mutex::new(None)),
            source: "script".to_string(),
            wall_start_utc: None,
            now_ns: 0,
            inbox_tx,
            inbox,
            rig: RigView {
                mode: RigMode::Simulated,
                status: RigStatus::None,
                hello: None,
                motion: None,
            },
            link: None,
            generation: 0,
            origin: None,
            next_motion_id: 1,
            pending: None,
            job: None,
            outcome: None,
        }
    }

    /// How `rig connect ADDR` opens a network rig (the shell's: sockets are not the engine's).
    pub fn set_connector(&mut self, c: Connector) {
        self.connector = Some(c);
    }

    /// Asked before every swing, throw and solve (see [`Gate`]).
    pub fn set_gate(&mut self, g: Gate) {
        self.gate = Some(g);
    }

    /// The wall-clock start of the session (UTC, RFC 3339), for the session header.
    pub fn set_wall_start(&mut self, utc: &str) {
        self.wall_start_utc = Some(utc.to_string());
    }

    /// Add a subscriber; it receives every later event.
    pub fn subscribe(&mut self, s: Box<dyn Subscriber>) {
        self.subscribers.push(s);
    }

    /// Called (from a worker thread) whenever there is news for [`Engine::poll`]: the TUI posts
    /// a wake-up to its own event loop and then calls `poll`.
    pub fn set_waker(&mut self, waker: Arc<dyn Fn() + Send + Sync>) {
        if let Ok(mut w) = self.waker.lock() {
            *w = Some(waker);
        }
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
    /// The rig: mode, status, its hello, the motion in progress.
    pub fn rig(&self) -> &RigView {
        &self.rig
    }
    /// The session's time axis now, ns.
    pub fn now_ns(&self) -> u64 {
        self.now_ns
    }

    /// True while long work runs: motions, a solve, or a rig connecting.
    pub fn busy(&self) -> bool {
        self.job.is_some()
            || self.pitcher.as_ref().is_some_and(|p| p.solving)
            || self.awaiting_rig_reply()
    }

    /// Waiting for the rig's `hello`, `armed` or `disarmed` (a script's next line waits too:
    /// `rig disarm` then `rig arm` must not race the replies).
    fn awaiting_rig_reply(&self) -> bool {
        matches!(
            self.rig.status,
            RigStatus::Connecting | RigStatus::Arming | RigStatus::Disarming
        )
    }

    /// `what k of N` of the running batch, for progress displays.
    pub fn job_progress(&self) -> Option<(&'static str, usize, Option<usize>)> {
        let j = self.job.as_ref()?;
        Some(match &j.kind {
            JobKind::Swings { total, .. } => ("swing", j.done, *total),
            JobKind::Throw => ("throw", j.done, Some(1)),
        })
    }

    fn emit(&mut self, kind: EventKind) {
        let ev = Event {
            t_ns: self.now_ns,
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
    /// a failure is emitted as an `error` notice and returned. Long work (swings, throws,
    /// solves, connecting) is started and runs on; see [`Engine::poll`] and [`Engine::wait`].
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

    fn busy_error(&self) -> String {
        if let Some((what, done, total)) = self.job_progress() {
            let of = match total {
                Some(t) => format!(" {} of {t}", (done + 1).min(t)),
                None => format!(" {} (auto)", done + 1),
            };
            format!("the rig is busy ({what}{of}): wait, or `stop` it first")
        } else if self.pitcher.as_ref().is_some_and(|p| p.solving) {
            "the optimiser is running: wait for it, or `stop` it first".into()
        } else {
            format!(
                "the rig is {} ({}): wait, or `rig sim` / `rig disconnect`",
                self.rig.status.label(),
                self.rig.name()
            )
        }
    }

    fn dispatch(&mut self, cmd: &Command) -> Result<(), EngineError> {
        // a rig still connecting refuses only motions (rig_ready says why), so a profile can be
        // chosen meanwhile (the console sends `rig connect` before its first `profile`)
        let working = self.job.is_some() || self.pitcher.as_ref().is_some_and(|p| p.solving);
        if working
            && !matches!(
                cmd,
                Command::Cancel
                    | Command::Stop
                    | Command::Rig(RigCommand::Disconnect | RigCommand::Sim)
            )
        {
            return Err(EngineError(self.busy_error()));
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
                if *n == 0 {
                    return Ok(());
                }
                self.start_job(JobKind::Swings {
                    total: Some(*n),
                    at: None,
                })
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
                if let Some(r) = h.stopped {
                    let (n, max) = (h.hits.len(), h.controller.config.max_swings);
                    let tol = h.controller.config.tolerance_m;
                    self.notice(
                        "info",
                        format!(
                            "auto: no swing: the stop rule is met already ({} after {n} swings; \
                             max={max}, tol={} m)",
                            hitter::stop_name(r),
                            crate::profile::number(tol)
                        ),
                    );
                    return Ok(());
                }
                self.start_job(JobKind::Swings {
                    total: None,
                    at: None,
                })
            }
            Command::Hit(x) => {
                let h = self.need_hitter()?;
                let l = h.profile.range_length_m;
                if !(0.0..=l).contains(x) {
                    return err(format!(
                        "expected an impact coordinate x in [0, {l}] m (the profile's range), found {x}"
                    ));
                }
                self.start_job(JobKind::Swings {
                    total: Some(1),
                    at: Some(*x),
                })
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
                let profile = p.profile.clone();
                self.emit(EventKind::Pitched {
                    solution: s,
                    profile,
                });
                Ok(())
            }
            Command::Throw => {
                self.need_pitcher()?;
                self.start_job(JobKind::Throw)
            }
            Command::Cancel => {
                if let Some(p) = self.pitcher.as_mut() {
                    p.cancel();
                }
                Ok(())
            }
            Command::Stop => {
                self.stop();
                Ok(())
            }
            Command::Rig(r) => self.rig_command(r),
        }
    }

    /// Halt whatever runs: the motion (the rig answers `stopped`), the rest of its batch, and a
    /// solve. With nothing running, the rig is still told to stop (a stop is always safe).
    fn stop(&mut self) {
        if let Some(p) = self.pitcher.as_mut() {
            p.cancel();
        }
        let id = self.pending.as_ref().map(|p| p.id);
        if let Some(j) = self.job.as_mut() {
            j.stop_requested = true;
        }
        if let Some(l) = self.link.as_mut() {
            let _ = l.send(ToRig::Stop(protocol::StopCommand { id }));
        }
        if self.job.is_some() && self.pending.is_none() {
            self.end_job(Ok(Some("stopped by the operator".into())));
        }
    }

    fn rig_command(&mut self, r: &RigCommand) -> Result<(), EngineError> {
        match r {
            RigCommand::Connect(addr) => {
                if self.connector.is_none() {
                    return err("this shell cannot open network rigs");
                }
                self.close_link();
                self.rig.mode = RigMode::Network(addr.clone());
                let sink = self.sink();
                let link = match self.connector.as_mut() {
                    Some(c) => c(addr, sink),
                    None => Err("no connector".into()),
                };
                match link {
                    Ok(l) => {
                        self.link = Some(Link::Net(l));
                        self.set_rig_status(RigStatus::Connecting, format!("connecting to {addr}"));
                        Ok(())
                    }
                    Err(e) => {
                        self.set_rig_status(
                            RigStatus::Lost(e.clone()),
                            format!("cannot connect to {addr}: {e}"),
                        );
                        err(format!("rig connect {addr}: {e}"))
                    }
                }
            }
            RigCommand::Disconnect => {
                self.abort_motion("the rig was disconnected");
                self.close_link();
                self.rig.mode = RigMode::Disconnected;
                self.set_rig_status(RigStatus::None, "disconnected: no rig".into());
                self.emit_session();
                Ok(())
            }
            RigCommand::Sim => {
                self.abort_motion("the rig was switched to the simulated one");
                self.close_link();
                self.rig.mode = RigMode::Simulated;
                self.open_sim()
            }
            RigCommand::Arm | RigCommand::Disarm => {
                let arm = matches!(r, RigCommand::Arm);
                match self.link.as_mut() {
                    Some(l) if self.rig.hello.is_some() => {
                        l.send(if arm {
                            ToRig::Arm(protocol::Empty {})
                        } else {
                            ToRig::Disarm(protocol::Empty {})
                        })
                        .map_err(EngineError)?;
                        // busy until the rig answers `armed` / `disarmed` (or the link's
                        // ARM_TIMEOUT_S ends it as lost): a script's next line waits for it
                        // (a moving rig is armed: its header keeps `moving`)
                        let name = self.rig.name().to_string();
                        if !arm {
                            self.set_rig_status(
                                RigStatus::Disarming,
                                format!("disarming `{name}`"),
                            );
                        } else if self.pending.is_none() {
                            self.set_rig_status(RigStatus::Arming, format!("arming `{name}`"));
                        }
                        Ok(())
                    }
                    _ => err(format!(
                        "rig {}: there is no connected rig ({})",
                        if arm { "arm" } else { "disarm" },
                        self.rig.status.label()
                    )),
                }
            }
        }
    }

    /// A sink for a new link: its events go to the inbox, tagged with its generation.
    fn sink(&mut self) -> RigSink {
        self.generation += 1;
        let generation = self.generation;
        let tx = Mutex::new(self.inbox_tx.clone());
        let w = self.waker.clone();
        Arc::new(move |event| {
            if let Ok(t) = tx.lock() {
                let _ = t.send(Inbox::Rig { generation, event });
            }
            wake(&w);
        })
    }

    fn close_link(&mut self) {
        if let Some(mut l) = self.link.take() {
            l.close();
        }
        self.generation += 1;
        self.rig.hello = None;
        self.origin = None;
    }

    /// The simulated rig for the active profile, greeted and armed at once (in process there
    /// is nothing to wait for, and the events come in a deterministic order).
    fn open_sim(&mut self) -> Result<(), EngineError> {
        let rig = match self.active {
            Some(Experiment::Hitter) => match self.hitter.as_ref() {
                Some(h) => crate::rig::sim::SimRig::hitter_from(
                    h.rig().clone(),
                    &h.profile,
                    crate::rig::sim::SimTiming::of(&h.profile),
                ),
                None => return Ok(()),
            },
            Some(Experiment::Pitcher) => match self.pitcher.as_ref() {
                Some(p) => crate::rig::sim::SimRig::pitcher(p.profile.clone()),
                None => return Ok(()),
            },
            None => {
                self.set_rig_status(RigStatus::None, "simulated rig (no profile yet)".into());
                return Ok(());
            }
        };
        let sink = self.sink();
        let (mut link, hello) =
            crate::rig::link::SimLink::spawn_greeted(rig, sink).map_err(EngineError)?;
        if let (Some(h), Some(Experiment::Hitter)) = (self.hitter.as_ref(), self.active) {
            let _ = link.set_sensor(h.sensor.clone());
        }
        self.link = Some(Link::Sim(link));
        self.origin = Some((hello.time_s, self.now_ns));
        let text = format!("simulated rig `{}` ({})", hello.name, hello.kind.name());
        self.rig.hello = Some(hello);
        self.set_rig_status(RigStatus::Armed, text);
        self.emit_session();
        Ok(())
    }

    fn set_rig_status(&mut self, status: RigStatus, text: String) {
        self.rig.status = status.clone();
        let kind = EventKind::Rig {
            status,
            mode: self.rig.mode.clone(),
            name: self.rig.name(),
            text,
        };
        self.emit(kind);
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
        match self.rig.mode {
            RigMode::Simulated => {
                self.close_link();
                self.open_sim()?;
            }
            RigMode::Network(_) | RigMode::Disconnected => {
                self.emit_session();
                self.check_rig_kind();
            }
        }
        Ok(())
    }

    /// A network rig of the other kind: say so (its motions will be refused).
    fn check_rig_kind(&mut self) {
        if let (Some(h), Some(a)) = (&self.rig.hello, self.active)
            && h.kind != a.rig_kind()
        {
            let text = format!(
                "rig `{}` is a {} rig, the profile a {}: its motions will be refused; \
                 `rig sim` switches to the simulated rig",
                h.name,
                h.kind.name(),
                a.kind_name()
            );
            self.notice("warning", text);
        }
        // a hitter profile whose range reaches beyond the rig's: said once, at the connection
        // (each swing outside is refused before it is sent, with the same numbers)
        if let (Some(h), Some(Experiment::Hitter), Some(st)) =
            (&self.rig.hello, self.active, self.hitter.as_ref())
            && h.kind == RigKind::Hitter
            && let Some([lo, hi]) = h.limits.impact_p_m
        {
            let (p0, p1) = (
                st.profile.range_start_m,
                st.profile.range_start_m + st.profile.range_length_m,
            );
            if !protocol::within_reach(&h.limits, p0) || !protocol::within_reach(&h.limits, p1) {
                let text = format!(
                    "the profile's range p = {}..{} m reaches beyond rig `{}`'s reach [{lo}, \
                     {hi}] m: swings outside it will be refused",
                    crate::profile::bound(p0),
                    crate::profile::bound(p1),
                    h.name
                );
                self.notice("warning", text);
            }
        }
    }

    fn emit_session(&mut self) {
        let rig = self.rig.hello.clone().map(Box::new);
        let rig_address = self
            .link
            .as_ref()
            .map(Link::address)
            .unwrap_or_else(|| "none".into());
        let wall = self.wall_start_utc.clone();
        let kind = match self.active {
            Some(Experiment::Hitter) => self.hitter.as_ref().map(|h| EventKind::Session {
                experiment: Experiment::Hitter,
                name: h.profile.name.clone(),
                path: h.profile.path.display().to_string(),
                profile_text: h.profile.source_text.clone(),
                seed: self.seed,
                summary: h.summary_json(),
                rig,
                rig_address,
                wall_start_utc: wall,
            }),
            Some(Experiment::Pitcher) => self.pitcher.as_ref().map(|p| EventKind::Session {
                experiment: Experiment::Pitcher,
                name: p.profile.name.clone(),
                path: p.profile.path.display().to_string(),
                profile_text: p.profile.source_text.clone(),
                seed: self.seed,
                summary: p.summary_json(),
                rig,
                rig_address,
                wall_start_utc: wall,
            }),
            None => None,
        };
        if let Some(k) = kind {
            self.emit(k);
        }
    }

    /// The active profile's file stem, for the gate and file names.
    fn profile_stem(&self) -> String {
        let path = match self.active {
            Some(Experiment::Hitter) => self.hitter.as_ref().map(|h| h.profile.path.clone()),
            Some(Experiment::Pitcher) => self.pitcher.as_ref().map(|p| p.profile.path.clone()),
            None => None,
        };
        path.and_then(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
            .unwrap_or_else(|| "session".into())
    }

    fn pass_gate(&mut self, what: &'static str) -> Result<(), EngineError> {
        let Some(experiment) = self.active else {
            return Ok(());
        };
        let profile = self.profile_stem();
        match self.gate.as_mut() {
            Some(g) => g(&WorkItem {
                what,
                experiment,
                profile: &profile,
            })
            .map_err(EngineError),
            None => Ok(()),
        }
    }

    /// The rig must be greeted, armed, of the right kind.
    fn rig_ready(&self, kind: RigKind) -> Result<&RigHello, EngineError> {
        let name = self.rig.name();
        match (&self.rig.status, &self.rig.hello) {
            (RigStatus::Armed, Some(h)) if h.kind == kind => Ok(h),
            (RigStatus::Armed, Some(h)) => err(format!(
                "rig `{}` is a {} rig: it cannot {}; `rig sim` switches to the simulated rig",
                h.name,
                h.kind.name(),
                if kind == RigKind::Hitter {
                    "swing a bat"
                } else {
                    "throw"
                }
            )),
            (RigStatus::Lost(why), _) => err(format!(
                "rig `{name}` is lost ({why}): the session is paused; every completed hit is \
                 kept. Reconnect with `rig connect ADDRESS` or switch with `rig sim`"
            )),
            (RigStatus::Disarmed, _) => err(format!("rig `{name}` is disarmed: `rig arm` first")),
            (RigStatus::None, _) => {
                err("there is no rig: `rig sim` or `rig connect ADDRESS` first")
            }
            (s, _) => err(format!("rig `{name}` is {}: wait for it", s.label())),
        }
    }

    fn start_job(&mut self, kind: JobKind) -> Result<(), EngineError> {
        self.job = Some(Job {
            kind,
            done: 0,
            stop_requested: false,
        });
        match self.next_motion() {
            Ok(()) => Ok(()),
            Err(e) => {
                self.job = None;
                Err(e)
            }
        }
    }

    /// Sends the job's next motion, or ends the job when it is complete.
    fn next_motion(&mut self) -> Result<(), EngineError> {
        let Some(job) = self.job.as_ref() else {
            return Ok(());
        };
        if job.stop_requested {
            self.end_job(Ok(Some(format!(
                "stopped by the operator after {} motion(s)",
                job.done
            ))));
            return Ok(());
        }
        let (what, at) = match &job.kind {
            JobKind::Swings { total, at } => {
                let finished = match total {
                    Some(t) => job.done >= *t,
                    None => self.hitter.as_ref().is_none_or(|h| h.stopped.is_some()),
                };
                if finished {
                    self.end_job(Ok(None));
                    return Ok(());
                }
                ("swing", *at)
            }
            JobKind::Throw => {
                if job.done >= 1 {
                    self.end_job(Ok(None));
                    return Ok(());
                }
                ("throw", None)
            }
        };
        self.pass_gate(what)?;
        let id = self.next_motion_id;
        let (msg, planned) = if what == "swing" {
            let hello = self.rig_ready(RigKind::Hitter)?.clone();
            let h = self.need_hitter()?;
            let plan = h.plan(at);
            let cmd = protocol::SwingCommand {
                id,
                impact_p_m: plan.p_m,
                joint_velocity_rad_s: plan.joint_velocity_rad_s,
                noise_seed: Some(plan.noise_seed),
            };
            protocol::check_swing(&hello, &cmd).map_err(|e| EngineError(format!("swing: {e}")))?;
            (ToRig::Swing(cmd), Planned::Swing(plan))
        } else {
            let hello = self.rig_ready(RigKind::Pitcher)?.clone();
            let seed = self.seed;
            let p = self.need_pitcher()?;
            if p.solving {
                return err("throw: the optimiser is running: wait for it first");
            }
            let plan = p.throw_command(id, seed >> 11).map_err(EngineError)?;
            protocol::check_throw(&hello, &plan.command)
                .map_err(|e| EngineError(format!("throw: {e}")))?;
            if let Some(limit) = hello.limits.motor_speed_rad_s
                && plan.planned.max_qm_dot > limit
            {
                return err(format!(
                    "throw: the plan's motor speed {:.3} rad/s exceeds rig `{}`'s limit {limit} rad/s",
                    plan.planned.max_qm_dot, hello.name
                ));
            }
            (ToRig::Throw(plan.command), Planned::Throw(plan.planned))
        };
        let link = self
            .link
            .as_mut()
            .ok_or_else(|| EngineError("there is no rig".into()))?;
        link.send(msg).map_err(EngineError)?;
        self.next_motion_id += 1;
        let (index, total) = match self.job.as_ref().map(|j| (&j.kind, j.done)) {
            Some((JobKind::Swings { total, .. }, d)) => (d + 1, *total),
            Some((JobKind::Throw, _)) => (1, Some(1)),
            None => (1, Some(1)),
        };
        self.rig.motion = Some(MotionView {
            id,
            what,
            index,
            total,
            start_ns: None,
            expected_duration_s: None,
            samples: Vec::new(),
        });
        self.pending = Some(Pending {
            id,
            what: planned,
            sent_ns: self.now_ns,
            accepted: None,
            samples: Vec::new(),
        });
        Ok(())
    }

    /// The batch is over: `Ok(Some(text))` an end worth a notice (a stop), `Ok(None)` the
    /// ordinary end, `Err` a failure (an error notice, and the outcome [`Engine::wait`] returns).
    fn end_job(&mut self, result: Result<Option<String>, String>) {
        let had_job = self.job.take().is_some();
        self.pending = None;
        self.rig.motion = None;
        if matches!(self.rig.status, RigStatus::Moving) {
            self.rig.status = RigStatus::Armed;
        }
        if !had_job {
            return;
        }
        match result {
            Ok(Some(text)) => self.notice("info", text),
            Ok(None) => {}
            Err(e) => {
                self.notice("error", e.clone());
                self.outcome = Some(EngineError(e));
            }
        }
    }

    /// A motion that ends without a result: its samples so far go with the event, and the
    /// clock moves to the last of them (the rig's clock was there at least; the axis stays in
    /// order). Call it before the rig's clock origin is dropped.
    fn halt(&mut self, p: Pending, reason: String) {
        let samples: Vec<(u64, Arc<SamplesChunk>)> = p
            .samples
            .iter()
            .map(|c| (self.map_rig_time(c.t0_s), c.clone()))
            .collect();
        if let Some(last) = p.samples.last() {
            let n = last.channels.values().map(Vec::len).max().unwrap_or(0);
            let end_s = last.t0_s + n.saturating_sub(1) as f64 / last.rate_hz;
            if end_s.is_finite() {
                self.advance_to(end_s);
            }
        }
        self.emit(EventKind::MotionHalted {
            what: p.what.name(),
            id: p.id,
            reason,
            samples,
        });
    }

    /// The motion in flight ends without a result (disconnect, switch of rig).
    fn abort_motion(&mut self, why: &str) {
        if let Some(p) = self.pending.take() {
            self.halt(p, why.to_string());
        }
        if self.job.is_some() {
            self.end_job(Err(why.to_string()));
        }
    }

    /// Maps the rig's clock onto the session's axis (never before the session's start).
    fn map_rig_time(&self, t_s: f64) -> u64 {
        match self.origin {
            Some((o_s, o_ns)) => {
                let d = ((t_s - o_s) * 1e9).round();
                if d.is_nan() || d <= 0.0 {
                    o_ns
                } else {
                    o_ns.saturating_add(d as u64)
                }
            }
            None => self.now_ns,
        }
    }

    /// Moves the session's clock to the rig's time `t_s` (never backwards).
    fn advance_to(&mut self, t_s: f64) {
        let t = self.map_rig_time(t_s);
        self.now_ns = self.now_ns.max(t);
    }

    fn on_rig(&mut self, ev: RigEvent) {
        match ev {
            RigEvent::Refused { id, text } => {
                let text = format!("rig `{}`: {text}", self.rig.name());
                match self.pending.as_ref() {
                    Some(p) if id == Some(p.id) => {
                        let id = p.id;
                        // a refused `accepted` leaves the rig moving on what it announced (an
                        // hour-long motion): halt it; after a refused `result` nothing moves
                        // and the `stop` only gets its own `stopped`
                        if let Some(l) = self.link.as_mut() {
                            let _ = l.send(ToRig::Stop(protocol::StopCommand { id: Some(id) }));
                        }
                        if let Some(p) = self.pending.take() {
                            self.halt(p, text.clone());
                        }
                        self.end_job(Err(text));
                    }
                    _ => self.notice("warning", text),
                }
            }
            RigEvent::Lost(why) => {
                // a connection that never got ready fails its `rig connect`, an unanswered
                // `rig arm` / `rig disarm` its command (scripts stop there)
                let never_greeted = self.rig.status == RigStatus::Connecting;
                let lost = if never_greeted {
                    format!("{COULD_NOT_CONNECT}: {why}")
                } else {
                    format!("{RIG_LOST}: {why}")
                };
                if self.awaiting_rig_reply() {
                    self.outcome = Some(EngineError(lost.clone()));
                }
                // the motion's samples so far go with its halt, on the rig's clock
                if let Some(p) = self.pending.take() {
                    self.halt(p, format!("{RIG_LOST}: {why}"));
                }
                self.link = None;
                self.rig.hello = None;
                self.origin = None;
                // what is kept is the active experiment's work: hits, or throws
                let kept = match self.active {
                    Some(Experiment::Pitcher) => {
                        let n = self.pitcher.as_ref().map_or(0, |p| p.throws.len());
                        format!("{n} completed throw(s)")
                    }
                    _ => {
                        let n = self.hitter.as_ref().map_or(0, |h| h.hits.len());
                        format!("{n} completed hit(s)")
                    }
                };
                self.set_rig_status(RigStatus::Lost(why.clone()), format!("{LOST}: {why}"));
                let text = if never_greeted {
                    format!(
                        "{lost}. The session is paused; {kept} kept. Try again with `rig \
                         connect ADDRESS`, or `rig sim`"
                    )
                } else {
                    format!(
                        "{lost}. The session is paused; {kept} kept. Reconnect with `rig \
                         connect ADDRESS`, or `rig sim`"
                    )
                };
                if self.job.is_some() {
                    self.end_job(Err(text));
                } else {
                    self.notice("error", text);
                }
            }
            RigEvent::Frame(f) => self.on_frame(f),
        }
    }

    fn on_frame(&mut self, f: FromRig) {
        let pending_id = self.pending.as_ref().map(|p| p.id);
        match f {
            FromRig::Hello(h) => {
                self.origin = Some((h.time_s, self.now_ns));
                let text = format!(
                    "connected to `{}` ({}{}, {} Hz), arming",
                    h.name,
                    h.kind.name(),
                    if h.simulated { ", simulated" } else { "" },
                    h.sensor_rate_hz
                );
                self.rig.hello = Some(h);
                self.set_rig_status(RigStatus::Arming, text);
                self.emit_session();
                self.check_rig_kind();
                if let Some(l) = self.link.as_mut()
                    && let Err(e) = l.send(ToRig::Arm(protocol::Empty {}))
                {
                    self.on_rig(RigEvent::Lost(format!("cannot send `arm`: {e}")));
                }
            }
            FromRig::Armed(s) => {
                if self.pending.is_none() {
                    self.advance_to(s.time_s);
                }
                self.set_rig_status(RigStatus::Armed, format!("`{}` armed", self.rig.name()));
            }
            FromRig::Disarmed(s) => {
                if self.pending.is_none() {
                    self.advance_to(s.time_s);
                }
                self.abort_motion("the rig disarmed");
                self.set_rig_status(
                    RigStatus::Disarmed,
                    format!("`{}` disarmed", self.rig.name()),
                );
            }
            FromRig::Heartbeat(h) => {
                if self.pending.is_none()
                    && let Some(t) = h.time_s
                {
                    self.advance_to(t);
                }
            }
            FromRig::Accepted(a) if Some(a.id) == pending_id => {
                self.advance_to(a.time_s);
                let start = self.now_ns;
                self.rig.status = RigStatus::Moving;
                let (what, index, total) = match self.rig.motion.as_mut() {
                    Some(m) => {
                        m.start_ns = Some(start);
                        m.expected_duration_s = Some(a.duration_s);
                        (m.what, m.index, m.total)
                    }
                    None => ("motion", 1, None),
                };
                let (id, duration) = (a.id, a.duration_s);
                if let Some(p) = self.pending.as_mut() {
                    p.accepted = Some(a);
                }
                // the number the swing or throw will have in the session (`swing  4: …`)
                let number = 1 + match what {
                    "throw" => self.pitcher.as_ref().map_or(0, |p| p.throws.len()),
                    _ => self.hitter.as_ref().map_or(0, |h| h.hits.len()),
                };
                self.emit(EventKind::MotionStarted {
                    what,
                    id,
                    index,
                    total,
                    number,
                    expected_duration_s: duration,
                });
            }
            FromRig::Samples(c) if Some(c.id) == pending_id => {
                let c = Arc::new(c);
                if let Some(p) = self.pending.as_mut() {
                    p.samples.push(c.clone());
                }
                if let Some(m) = self.rig.motion.as_mut() {
                    m.samples.push(c.clone());
                }
                self.emit(EventKind::MotionSamples(c));
            }
            FromRig::Result(r) if Some(r.id) == pending_id => self.on_result(r),
            FromRig::Error(e) if pending_id.is_some() && (e.id == pending_id || e.id.is_none()) => {
                // refused before it started, or halted by the rig (fault) while moving
                let p = self.pending.take();
                let what = p.as_ref().map_or("motion", |p| p.what.name());
                let verb = if p.as_ref().is_some_and(|p| p.accepted.is_some()) {
                    "halted"
                } else {
                    "refused"
                };
                let text = format!(
                    "rig `{}` {verb} the {what}: `{}`: {}",
                    self.rig.name(),
                    e.code.name(),
                    protocol::abbreviate(&e.text, 300)
                );
                if let Some(p) = p {
                    self.halt(p, text.clone());
                }
                self.end_job(Err(text));
            }
            FromRig::Error(e) => {
                let text = format!(
                    "rig `{}` reports `{}`: {}",
                    self.rig.name(),
                    e.code.name(),
                    protocol::abbreviate(&e.text, 300)
                );
                self.notice("warning", text);
            }
            FromRig::Stopped(s) if s.id.is_some() && s.id == pending_id => {
                self.advance_to(s.time_s);
                let p = self.pending.take();
                let requested = self.job.as_ref().is_some_and(|j| j.stop_requested);
                if let Some(p) = p {
                    let reason = if requested {
                        "stopped by the operator"
                    } else {
                        "the rig stopped it"
                    };
                    self.halt(p, reason.into());
                }
                let done = self.job.as_ref().map_or(0, |j| j.done);
                if requested {
                    self.end_job(Ok(Some(format!(
                        "stopped by the operator after {done} completed motion(s)"
                    ))));
                } else {
                    self.end_job(Err(format!(
                        "rig `{}` stopped the motion on its own after {done} completed motion(s)",
                        self.rig.name()
                    )));
                }
            }
            FromRig::Stopped(s) => {
                if self.pending.is_none() {
                    self.advance_to(s.time_s);
                    if self.job.as_ref().is_some_and(|j| j.stop_requested) {
                        self.end_job(Ok(Some("stopped by the operator".into())));
                    }
                }
            }
            // frames of another motion (a late reply to one already ended): nothing to do
            FromRig::Accepted(_) | FromRig::Samples(_) | FromRig::Result(_) => {}
        }
    }

    fn on_result(&mut self, r: protocol::MotionResult) {
        let Some(p) = self.pending.take() else {
            return;
        };
        let start_ns = match &p.accepted {
            Some(a) => self.map_rig_time(a.time_s).max(p.sent_ns),
            None => p.sent_ns,
        };
        let end_ns = self.map_rig_time(r.time_s).max(start_ns);
        let clamp = |t: u64| t.clamp(start_ns, end_ns);
        let rig_name = self.rig.name();
        let r = Arc::new(r);
        let outcome = match &p.what {
            Planned::Swing(plan) => {
                let Some(s) = r.swing.as_ref() else {
                    self.end_job(Err(format!(
                        "rig `{rig_name}` answered a swing with a throw result"
                    )));
                    return;
                };
                let times = MotionTimes {
                    start_ns,
                    end_ns,
                    event_ns: Some(clamp(self.map_rig_time(s.impact_time_s))),
                    t0_ns: clamp(self.map_rig_time(s.t0_s)),
                };
                self.now_ns = self.now_ns.max(end_ns);
                let rec = self
                    .hitter
                    .as_mut()
                    .ok_or_else(|| "the bat profile is gone".to_string())
                    .and_then(|h| h.record_result(plan, r.clone(), p.samples, times, &rig_name));
                match rec {
                    Ok(rec) => {
                        self.emit_hit(rec);
                        Ok(())
                    }
                    Err(e) => Err(e),
                }
            }
            Planned::Throw(sol) => {
                let Some(t) = r.throw.as_ref() else {
                    self.end_job(Err(format!(
                        "rig `{rig_name}` answered a throw with a swing result"
                    )));
                    return;
                };
                let times = MotionTimes {
                    start_ns,
                    end_ns,
                    event_ns: t.release_time_s.map(|x| clamp(self.map_rig_time(x))),
                    t0_ns: clamp(self.map_rig_time(t.t0_s)),
                };
                self.now_ns = self.now_ns.max(end_ns);
                let rec = self
                    .pitcher
                    .as_mut()
                    .ok_or_else(|| "the pitcher profile is gone".to_string())
                    .and_then(|ps| {
                        ps.record_throw(sol.clone(), r.clone(), p.samples, times, &rig_name)
                    });
                match rec {
                    Ok(rec) => {
                        // a limit the measured motion broke (the rig's tracking, the plan's
                        // rounding) is said, not only drawn in the margins view
                        // rounding, the worst breach first (the message line shows one)
                        let mut over: Vec<_> =
                            rec.margins.iter().filter(|m| m.margin < 0.0).collect();
                        over.sort_by(|a, b| b.overshoot().total_cmp(&a.overshoot()));
                        let broken: Vec<EventKind> = over
                            .iter()
                            .map(|m| EventKind::Notice {
                                level: "warning".into(),
                                text: format!(
                                    "throw {}: the measured motion broke a limit: {}",
                                    rec.throw,
                                    m.breach_text()
                                ),
                            })
                            .collect();
                        self.emit(EventKind::Thrown(rec));
                        for n in broken {
                            self.emit(n);
                        }
                        Ok(())
                    }
                    Err(e) => Err(e),
                }
            }
        };
        if matches!(self.rig.status, RigStatus::Moving) {
            self.rig.status = RigStatus::Armed;
        }
        self.rig.motion = None;
        match outcome {
            Ok(()) => {
                if let Some(j) = self.job.as_mut() {
                    j.done += 1;
                }
                if let Err(e) = self.next_motion() {
                    self.end_job(Err(e.0));
                }
            }
            Err(e) => self.end_job(Err(e)),
        }
    }

    fn emit_hit(&mut self, rec: Arc<HitRecord>) {
        let Some(h) = self.hitter.as_mut() else {
            return;
        };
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
    }

    fn set_param(&mut self, p: Param, v: f64) -> Result<(), EngineError> {
        use Param::*;
        match p {
            Alpha | Cutoff | Tolerance | MaxSwings => {
                let h = self.need_hitter()?;
                h.set_param(p, v).map_err(EngineError)?;
            }
            Rate | Noise | AngleNoise => {
                self.need_hitter()?;
                let sim = matches!(self.link, Some(Link::Sim(_)));
                if !sim {
                    return err(format!(
                        "set {}: the sensor belongs to rig `{}` (its hello declares {} Hz); \
                         only the simulated rig takes sensor settings",
                        p.name(),
                        self.rig.name(),
                        self.rig
                            .hello
                            .as_ref()
                            .map_or("no".into(), |h| h.sensor_rate_hz.to_string())
                    ));
                }
                let h = self.need_hitter()?;
                h.set_param(p, v).map_err(EngineError)?;
                let sensor = h.sensor.clone();
                if let Some(Link::Sim(l)) = self.link.as_mut() {
                    l.set_sensor(sensor).map_err(EngineError)?;
                }
                if let Some(h) = self.rig.hello.as_mut() {
                    h.sensor_rate_hz = self
                        .hitter
                        .as_ref()
                        .map_or(h.sensor_rate_hz, |h| h.sensor.rate_hz);
                }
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
        self.need_pitcher()?;
        self.pass_gate("solve")?;
        let tx = Mutex::new(self.inbox_tx.clone());
        let w = self.waker.clone();
        let sink: pitcher::WorkerSink = Arc::new(move |m| {
            if let Ok(t) = tx.lock() {
                let _ = t.send(Inbox::Solver(m));
            }
            wake(&w);
        });
        let p = self.need_pitcher()?;
        let warm = p.start(iterations, sink).map_err(EngineError)?;
        let exact = p.exact;
        self.emit(EventKind::SolveStarted {
            exact,
            warm_start: warm,
            iterations,
        });
        Ok(())
    }

    fn process(&mut self, m: Inbox) {
        match m {
            Inbox::Rig { generation, event } => {
                if generation == self.generation {
                    self.on_rig(event);
                }
            }
            Inbox::Solver(msg) => {
                let Some(p) = self.pitcher.as_mut() else {
                    return;
                };
                let kinds = p.on_worker(msg);
                for k in kinds {
                    // a solve that ended without converging failed its command: the reason is an
                    // error notice (the console's message line, the recording, a replay's
                    // comparison with it) and the script's error
                    let failed = match &k {
                        EventKind::Solved {
                            status, solution, ..
                        } if status != "converged"
                            && status != "continue"
                            && !status.contains("cancelled") =>
                        {
                            // the reason first: the message line shows ~60 characters
                            Some(format!(
                                "the optimiser did not converge: {}",
                                solution.stop_reason
                            ))
                        }
                        _ => None,
                    };
                    if let EventKind::Notice { level, text } = &k
                        && level == "error"
                    {
                        self.outcome = Some(EngineError(text.clone()));
                    }
                    self.emit(k);
                    if let Some(text) = failed {
                        self.notice("error", text.clone());
                        self.outcome = Some(EngineError(text));
                    }
                }
            }
        }
    }

    /// Turn what the rig and the optimiser sent into events (non-blocking, at most
    /// [`POLL_BUDGET`] messages; more are left for the next call, and the waker fires again).
    /// Returns true if anything arrived.
    pub fn poll(&mut self) -> bool {
        let mut n = 0;
        while n < POLL_BUDGET {
            match self.inbox.try_recv() {
                Ok(m) => {
                    self.process(m);
                    n += 1;
                }
                Err(_) => return n > 0,
            }
        }
        wake(&self.waker);
        true
    }

    /// Block until no long work runs, emitting events as they come. Returns how the work
    /// ended: an error when a motion failed or was refused, the rig was lost, or a solve did
    /// not converge (headless runs exit non-zero on it).
    pub fn wait(&mut self) -> Result<(), EngineError> {
        while self.busy() {
            match self.inbox.recv() {
                Ok(m) => self.process(m),
                Err(_) => break,
            }
        }
        // a last look: frames that arrived with the end of the work
        while let Ok(m) = self.inbox.try_recv() {
            self.process(m);
        }
        match self.outcome.take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Stop everything and wait for the optimiser (quit, Ctrl-C): the motion is stopped, the
    /// link closed; nothing waits for the rig's answer.
    pub fn shutdown(&mut self) {
        if self.job.is_some() || self.pending.is_some() {
            self.stop();
            self.abort_motion("the session ended");
        }
        if let Some(p) = self.pitcher.as_mut() {
            p.cancel();
        }
        while self.pitcher.as_ref().is_some_and(|p| p.solving) {
            match self.inbox.recv() {
                Ok(m) => self.process(m),
                Err(_) => break,
            }
        }
        self.close_link();
        self.outcome = None;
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
        if let Some(l) = self.link.as_mut() {
            if self.pending.is_some() {
                let _ = l.send(ToRig::Stop(protocol::StopCommand { id: None }));
            }
            l.close();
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
        let mut engine = Engine::new(Box::new({
            let p = profile.clone();
            move |_: &str| Ok(LoadedProfile::Bat(p.clone()))
        }));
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
        let _ = engine.wait();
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

/// Issue 13's "console solve of row 1 vs headless": Table 2's row 1 solved through the engine
/// (the path of the console and of `run`: the optimiser on its worker thread, every iteration
/// an event) against the solver called directly with the same options, one thread each. Part of
/// `swinglab bench --only pitch` (the benchmarks), run by the bench shell.
pub fn bench_pitch_solve(report: &mut dyn FnMut(&str, f64, &str)) {
    use std::time::Instant;
    let name = "pitch: row 1 (cold)";
    let profile = match PitcherProfile::load(&crate::profile::resolve("dlr-pitcher", "pitchers")) {
        Ok(p) => Arc::new(p),
        Err(e) => return report(name, f64::NAN, &format!("skipped: {e}")),
    };
    let mut engine = Engine::new(Box::new({
        let p = profile.clone();
        move |_: &str| Ok(LoadedProfile::Pitcher(p.clone()))
    }));
    if let Err(e) = engine.handle(&Command::Profile("pitchers/dlr-pitcher".into())) {
        return report(name, f64::NAN, &format!("skipped: {}", e.0));
    }
    let t = Instant::now();
    let through_engine = engine
        .handle(&Command::Solve)
        .and_then(|_| engine.wait())
        .map(|_| t.elapsed().as_secs_f64());
    let t = Instant::now();
    let direct = crate::pitch::solve(
        &profile,
        &profile.limits,
        None,
        crate::pitch::SolveOptions {
            threads: crate::pitch::solver::default_threads(),
            ..crate::pitch::SolveOptions::default()
        },
        &mut |_| {},
    );
    let direct_s = t.elapsed().as_secs_f64();
    match (through_engine, direct) {
        (Ok(e), Ok(sol)) => {
            report(
                &format!("{name} via the session engine"),
                e,
                &format!(
                    "{:+.1} % against the direct solve [issue 13: was 5×, target within 10 %]",
                    100.0 * (e / direct_s - 1.0)
                ),
            );
            report(
                &format!("{name} direct, same options"),
                direct_s,
                &format!("D = {:.2} m, {} iterations", sol.distance_m, sol.iterations),
            );
        }
        (Err(e), _) => report(name, f64::NAN, &format!("failed: {}", e.0)),
        (_, Err(e)) => report(name, f64::NAN, &format!("failed: {e}")),
    }
}
