//! The live console: a [`Shell`] over the session engine.
//!
//! Every key and every `:` line becomes a line of the script language, parsed by the engine's
//! own parser ([`script::parse`]) and handed to [`Engine::handle`] — exactly what a script
//! does, so the `/command` topic of a TUI recording replays headless.
//!
//! The view is copied from the engine's read-only state ([`Engine::hitter`],
//! [`Engine::pitcher`], [`Engine::rig`]) by [`Live::sync`]: after each command, and before a
//! frame when the engine's waker fired ([`Shell::refresh`]). The copy is incremental: a
//! subscriber counts the events that change each view, so a view whose counter did not move
//! is not touched; new iterations are appended (never the whole list again); the solution and
//! the throws are shared by `Arc`, not copied. Nothing is computed here.

use super::app::{Activity, App, COMMAND_LINE, Level, Request, Screen};
use super::runtime::{Msg, Shell};
use super::view::{HitRow, HitSignals};
use crate::hitter::StopReason;
use crate::session::recording::RecordingHandle;
use crate::session::script::{self, Item};
use crate::session::{
    Command, Engine, Event, EventKind, Experiment, HitRecord, RigMode, RigStatus,
};
use std::sync::mpsc::Sender;
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// What the header shows (`rec pending`) for a recording whose file opens with the session's
/// first piece of work (see [`Live::sync`]).
const RECORDING_PENDING: &str = "pending";

/// What the subscriber collects between two syncs.
#[derive(Default)]
struct Inbox {
    /// Notices for the message log.
    notices: Vec<(Level, String)>,
    /// Counters of the events that change the hitter view, the pitcher view, and the
    /// optimiser's iteration list (a new solve starts it again).
    hitter: u64,
    pitcher: u64,
    solves: u64,
}

type Shared = Arc<Mutex<Inbox>>;

/// The engine adapter.
pub struct Live {
    pub engine: Engine,
    pub recording: Option<RecordingHandle>,
    /// The Foxglove live server (`--live`), for the status line.
    pub foxglove: Option<crate::live::LiveHandle>,
    inbox: Shared,
    /// Identity of the hits already copied into the view (signals are copied once).
    seen_hits: Vec<*const HitRecord>,
    seen_solution: Option<*const crate::pitch::Solution>,
    seen_throw: Option<*const crate::session::ThrowRecord>,
    seen_profile: (String, String),
    /// Counters at the last sync (`None`: never synced).
    seen_counts: Option<(u64, u64, u64)>,
    seen_progress: usize,
    seen_motion: Option<u64>,
    /// The engine's waker fired since the last sync.
    dirty: bool,
}

fn level_of(s: &str) -> Level {
    match s {
        "error" => Level::Error,
        "warning" => Level::Warn,
        _ => Level::Info,
    }
}

impl Live {
    /// Wraps an engine (with its recorder already subscribed). `waker` (if any) receives
    /// `Msg::Engine` whenever a worker (the rig, the optimiser) has news.
    pub fn new(
        mut engine: Engine,
        recording: Option<RecordingHandle>,
        waker: Option<Sender<Msg>>,
    ) -> Self {
        let inbox: Shared = Arc::new(Mutex::new(Inbox::default()));
        let n = inbox.clone();
        engine.subscribe(Box::new(move |ev: &Event| {
            let Ok(mut q) = n.lock() else {
                return;
            };
            let note = match &ev.kind {
                EventKind::Notice { level, text } => Some((level_of(level), text.clone())),
                EventKind::Stopped { .. }
                | EventKind::Param { .. }
                | EventKind::Solved { .. }
                | EventKind::Refit { .. }
                | EventKind::Reset
                | EventKind::Thrown(_)
                | EventKind::Pitched { .. } => Some((Level::Info, ev.human())),
                EventKind::Rig { status, text, .. } => Some((
                    if matches!(status, RigStatus::Lost(_)) {
                        Level::Error
                    } else {
                        Level::Info
                    },
                    format!("rig: {text}"),
                )),
                EventKind::MotionHalted { what, reason, .. } => {
                    Some((Level::Warn, format!("{what} halted: {reason}")))
                }
                _ => None,
            };
            match &ev.kind {
                EventKind::Hit(_)
                | EventKind::Refit { .. }
                | EventKind::Reset
                | EventKind::Stopped { .. } => q.hitter += 1,
                EventKind::SolveStarted { .. } => {
                    q.pitcher += 1;
                    q.solves += 1;
                }
                EventKind::Iterate(_)
                | EventKind::Solved { .. }
                | EventKind::Pitched { .. }
                | EventKind::Thrown(_) => q.pitcher += 1,
                EventKind::Session { .. } | EventKind::Param { .. } => {
                    q.hitter += 1;
                    q.pitcher += 1;
                }
                _ => {}
            }
            if let Some(n) = note {
                q.notices.push(n);
            }
        }));
        engine.set_source("tui");
        if let Some(tx) = waker {
            let tx = Mutex::new(tx);
            engine.set_waker(Arc::new(move || {
                if let Ok(t) = tx.lock() {
                    let _ = t.send(Msg::Engine);
                }
            }));
        }
        Self {
            engine,
            recording,
            foxglove: None,
            inbox,
            seen_hits: Vec::new(),
            seen_solution: None,
            seen_throw: None,
            seen_profile: (String::new(), String::new()),
            seen_counts: None,
            seen_progress: 0,
            seen_motion: None,
            dirty: false,
        }
    }

    /// Runs one line of the script language (as typed on the `:` line or sent by a key),
    /// parsed by the engine's script parser: any command, or an `expect` whose result is shown
    /// on the message line. Unlike a headless script the console does not wait for long work:
    /// its progress arrives through the waker.
    pub fn run_line(&mut self, line: &str, app: &mut App) {
        let parsed = match script::parse(COMMAND_LINE, line) {
            Ok(s) => s,
            Err(e) => {
                app.say(Level::Error, e.to_string());
                return;
            }
        };
        for l in &parsed.lines {
            match &l.item {
                Item::Command(cmd) => {
                    if let Err(e) = self.engine.handle(cmd) {
                        // the engine also emitted it as an error notice: say it once, with the
                        // line that failed in front (unless the error already names it)
                        self.take_notices();
                        let text = if e.0.starts_with(l.text.trim()) {
                            e.0.clone()
                        } else {
                            format!("{}: {}", l.text.trim(), e.0)
                        };
                        self.sync(app);
                        app.say(Level::Error, text);
                        return;
                    }
                    if let Command::Profile(_) = cmd {
                        app.screen = match self.engine.active() {
                            Some(Experiment::Pitcher) => Screen::Pitcher,
                            Some(Experiment::Hitter) => Screen::Hitter,
                            None => app.screen,
                        };
                        app.last_view = app.screen;
                        app.selected_hit = None;
                        app.selected_iteration = None;
                    }
                    self.sync(app);
                }
                Item::Expect(x) => {
                    self.sync(app);
                    let (text, level) = match self.engine.quantity(&x.quantity) {
                        Ok(a) if x.holds(a) => {
                            (format!("expect {x}: ok (actual {a})"), Level::Info)
                        }
                        Ok(a) => (format!("expect {x}: FAILED (actual {a})"), Level::Warn),
                        Err(e) => (format!("expect {x}: {e}"), Level::Warn),
                    };
                    app.say(level, text);
                }
            }
        }
    }

    fn take_notices(&self) -> Vec<(Level, String)> {
        self.inbox
            .lock()
            .map(|mut q| std::mem::take(&mut q.notices))
            .unwrap_or_default()
    }

    /// Copies the engine's state into the view model (incrementally, see the module docs).
    pub fn sync(&mut self, app: &mut App) {
        self.dirty = false;
        let (notes, counts) = match self.inbox.lock() {
            Ok(mut q) => (
                std::mem::take(&mut q.notices),
                (q.hitter, q.pitcher, q.solves),
            ),
            Err(_) => (Vec::new(), (0, 0, 0)),
        };
        for (level, text) in notes {
            app.say(level, text);
        }
        // the file opens with the session's first piece of work (its default name carries the
        // profile): until then the header says the recording is pending, not absent
        app.recording = self.recording.as_ref().and_then(|h| match h.path() {
            Some(p) => Some(p.display().to_string()),
            None if h.failure().is_none() => Some(RECORDING_PENDING.to_string()),
            None => None,
        });
        app.live = self.foxglove.as_ref().map(|h| h.status().label());
        app.profile_path = match self.engine.active() {
            Some(Experiment::Hitter) => self.engine.hitter().map(|h| h.profile.path.clone()),
            Some(Experiment::Pitcher) => self.engine.pitcher().map(|p| p.profile.path.clone()),
            None => None,
        };
        self.sync_activity(app);
        let seen = self.seen_counts;
        self.seen_counts = Some(counts);
        if seen.is_none_or(|s| s.0 != counts.0) {
            self.sync_hitter(app);
        }
        if seen.is_none_or(|s| s.1 != counts.1) {
            let new_solve = seen.is_none_or(|s| s.2 != counts.2);
            self.sync_pitcher(app, new_solve);
        }
    }

    fn sync_activity(&mut self, app: &mut App) {
        let busy = self.engine.busy();
        let solving = self.engine.pitcher().is_some_and(|p| p.solving);
        let what = match self.engine.job_progress() {
            Some(("swing", done, Some(total))) => {
                format!("swing {} of {total}", (done + 1).min(total))
            }
            Some(("swing", done, None)) => format!("auto: swing {}", done + 1),
            Some((what, _, _)) => what.to_string(),
            None if solving => "solve".to_string(),
            None if busy => "rig".to_string(),
            None => String::new(),
        };
        app.activity = Activity {
            busy,
            since: if busy {
                app.activity.since.or_else(|| Some(Instant::now()))
            } else {
                None
            },
            what,
        };
        let rig = self.engine.rig();
        app.rig.name = rig.name();
        app.rig.simulated = rig.mode == RigMode::Simulated;
        app.rig.status = rig.status.clone();
        let motion = rig.motion.as_ref().map(|m| m.id);
        let expected_s = rig.motion.as_ref().and_then(|m| m.expected_duration_s);
        let accepted = (app.rig.expected_s.is_some(), expected_s.is_some());
        if motion_timer_starts(self.seen_motion, motion, accepted) {
            app.rig.motion_since = motion.map(|_| Instant::now());
        }
        self.seen_motion = motion;
        app.rig.expected_s = expected_s;
    }

    fn sync_hitter(&mut self, app: &mut App) {
        let Some(h) = self.engine.hitter() else {
            return;
        };
        let v = &mut app.hitter;
        let profile_key = (h.profile.name.clone(), h.profile.path.display().to_string());
        v.profile = h.profile.name.clone();
        v.seed = self.engine.seed();
        v.range_start_m = h.profile.range_start_m;
        v.range_length_m = h.profile.range_length_m;
        v.alpha = h.controller.config.alpha;
        v.cost_form = h.controller.config.cost.name().to_string();
        v.cutoff_hz = h.rig_summary.cutoff_hz;
        v.modes_hz = h.rig_summary.frequencies_hz.clone();
        // costs with the α in force now (set alpha re-evaluates them)
        let costs = h.controller.costs();
        v.hits = h
            .hits
            .iter()
            .enumerate()
            .map(|(i, r)| HitRow {
                swing: r.swing,
                x_m: r.x_m,
                p_m: r.p_m,
                joint_velocity_rad_s: r.joint_velocity_rad_s,
                jerk: r.jerk,
                tau_ratio: r.tau_ratio,
                tau_total: r.tau_total,
                cost: if costs.len() == h.hits.len() {
                    costs[i]
                } else {
                    r.cost
                },
                ball_speed_mps: r.ball_speed_mps.unwrap_or(f64::NAN),
            })
            .collect();
        let ptrs: Vec<*const HitRecord> = h.hits.iter().map(Arc::as_ptr).collect();
        let same_prefix = profile_key == self.seen_profile
            && self.seen_hits.len() <= ptrs.len()
            && self.seen_hits[..] == ptrs[..self.seen_hits.len()];
        if !same_prefix {
            v.signals.clear();
            self.seen_hits.clear();
            app.selected_hit = None;
        }
        for r in &h.hits[self.seen_hits.len()..] {
            v.signals.push(HitSignals {
                rate_hz: r.rate_hz,
                t0_s: r.t0_s,
                torque_nm: r.torque_nm.clone(),
                angle_rad: r.angle_rad.clone(),
                freq_hz: r.spectrum_freq_hz.clone(),
                power: r.spectrum_power.clone(),
                cutoff_hz: r.cutoff_hz,
            });
        }
        self.seen_hits = ptrs;
        self.seen_profile = profile_key;
        v.fit = h.fit;
        v.next_x_m = Some(h.next_x_m);
        v.converged = h.stopped == Some(StopReason::Converged);
        v.stop_reason = h
            .stopped
            .map(|r| crate::session::hitter::stop_name(r).to_string());
        let shown = app.current_hit();
        app.hitter.prepare(shown);
    }

    fn sync_pitcher(&mut self, app: &mut App, new_solve: bool) {
        let Some(p) = self.engine.pitcher() else {
            return;
        };
        let v = &mut app.pitcher;
        v.profile = p.profile.name.clone();
        v.limits = p.limits.clone();
        v.limits_changed = p.limits != p.profile.limits;
        v.exact = p.exact;
        v.link_lengths_m = (p.profile.arm.l1_m, p.profile.arm.l2_m);
        v.solving = p.solving;
        v.status = p.last_status.clone().unwrap_or_default();
        v.stale = p.solution_is_stale();
        v.throws = p.throws.len();
        // iterations: appended, never copied again (a new solve starts the list anew)
        if new_solve || p.progress.len() < self.seen_progress {
            v.clear_progress();
            self.seen_progress = 0;
            app.selected_iteration = None;
        }
        v.push_progress(&p.progress[self.seen_progress..]);
        self.seen_progress = p.progress.len();
        // the solution and the throw that executed it: shared, re-derived only when new
        let sol = p.last.as_ref().map(Arc::as_ptr);
        let throw = p
            .throws
            .last()
            .filter(|t| p.last.as_ref().is_some_and(|s| Arc::ptr_eq(&t.planned, s)));
        let throw_ptr = throw.map(Arc::as_ptr);
        if sol != self.seen_solution || throw_ptr != self.seen_throw {
            self.seen_solution = sol;
            self.seen_throw = throw_ptr;
            v.solution = p.last.clone();
            v.throw = throw.cloned();
            v.prepare();
        }
        let sel = app.selected_iteration;
        app.pitcher.prepare_progress(sel);
    }
}

impl Shell for Live {
    fn request(&mut self, req: Request, app: &mut App) {
        match req {
            Request::Script(line) => self.run_line(&line, app),
            Request::Stop => {
                let busy = self.engine.busy();
                self.run_line("stop", app);
                if !busy {
                    app.say(
                        Level::Info,
                        "stop: nothing was running (the rig was told to stop)",
                    );
                }
            }
            Request::Quit => {}
            Request::ReviewStep(_) | Request::ReviewExport(_) => {}
        }
    }

    fn poll(&mut self, app: &mut App) {
        if self.engine.poll() {
            self.dirty = true;
        } else {
            // a viewer connected or left (the live server's change callback wakes the loop)
            app.live = self.foxglove.as_ref().map(|h| h.status().label());
        }
    }

    fn refresh(&mut self, app: &mut App) {
        if self.dirty {
            self.sync(app);
        } else {
            // the clocks of the status line move while work runs
            self.sync_activity(app);
        }
    }

    fn busy(&self) -> bool {
        self.engine.busy()
    }

    fn finish(&mut self, _app: &mut App) -> Option<String> {
        self.engine.shutdown();
        if let Some(h) = &self.foxglove {
            h.finish(std::time::Duration::ZERO);
        }
        let h = self.recording.as_ref()?;
        Some(h.finish_line(false).0)
    }
}

/// Does the operator's motion timer (`moving 0.8 s of 3.0 s`) start again at this poll? At a
/// new motion (or none: it stops), and when the rig accepts the motion it was asked for (the
/// duration comes with the `accepted`): the motion runs from there, not from the request (a rig
/// 3 s slow to accept read `moving 4.3 s of 3.0 s`). `accepted`: (at the last poll, now).
fn motion_timer_starts(seen: Option<u64>, motion: Option<u64>, accepted: (bool, bool)) -> bool {
    motion != seen || (motion.is_some() && accepted == (false, true))
}

#[cfg(test)]
mod tests {
    use super::motion_timer_starts;

    #[test]
    fn the_motion_timer_starts_at_the_request_and_again_at_the_accepted() {
        // motion 1 requested, not yet accepted: the timer starts
        assert!(motion_timer_starts(None, Some(1), (false, false)));
        // still waiting for the rig: it runs on
        assert!(!motion_timer_starts(Some(1), Some(1), (false, false)));
        // the rig accepted it: from zero again
        assert!(motion_timer_starts(Some(1), Some(1), (false, true)));
        // moving: it runs on
        assert!(!motion_timer_starts(Some(1), Some(1), (true, true)));
        // the next motion, and the end of all motion
        assert!(motion_timer_starts(Some(1), Some(2), (true, false)));
        assert!(motion_timer_starts(Some(2), None, (true, false)));
        assert!(!motion_timer_starts(None, None, (false, false)));
    }
}
