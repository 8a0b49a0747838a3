//! The live console: a [`Shell`] over the session engine.
//!
//! Every key and every `:` line becomes a line of the script language, parsed by the engine's
//! own parser ([`Command::parse`]) and handed to [`Engine::handle`] — exactly what a script
//! does, so the `/command` topic of a TUI recording replays headless. The view is copied from
//! the engine's read-only state ([`Engine::hitter`], [`Engine::pitcher`]) after each command and
//! each worker wake-up; nothing is computed here.

use super::app::{App, Level, Request, Screen};
use super::runtime::{Msg, Shell};
use super::view::{
    FitView, HitRow, HitSignals, LimitsView, MarginRow, ProgressRow, SolutionView, TrajectoryView,
};
use crate::hitter::StopReason;
use crate::session::recording::RecordingHandle;
use crate::session::script::{self, Item};
use crate::session::{Command, Engine, Event, EventKind, Experiment, HitRecord};
use std::sync::mpsc::Sender;
use std::sync::{Arc, Mutex};

/// Notices from the engine, collected by a subscriber for the bottom bar.
type Notices = Arc<Mutex<Vec<(Level, String)>>>;

/// The engine adapter.
pub struct Live {
    pub engine: Engine,
    pub recording: Option<RecordingHandle>,
    notices: Notices,
    /// Identity of the hits already copied into the view (signals are copied once).
    seen_hits: Vec<*const HitRecord>,
    seen_solution: Option<*const crate::pitch::Solution>,
    seen_profile: (String, String),
}

impl Live {
    /// Wraps an engine (with its recorder already subscribed). `waker` (if any) receives
    /// `Msg::Engine` whenever the worker thread has news.
    pub fn new(
        mut engine: Engine,
        recording: Option<RecordingHandle>,
        waker: Option<Sender<Msg>>,
    ) -> Self {
        let notices: Notices = Arc::new(Mutex::new(Vec::new()));
        let n = notices.clone();
        engine.subscribe(Box::new(move |ev: &Event| {
            let item = match &ev.kind {
                EventKind::Notice { level, text } => Some((
                    match level.as_str() {
                        "error" => Level::Error,
                        "warning" => Level::Warn,
                        _ => Level::Info,
                    },
                    text.clone(),
                )),
                EventKind::Stopped { .. } | EventKind::Param { .. } | EventKind::Solved { .. } => {
                    Some((Level::Info, ev.human()))
                }
                _ => None,
            };
            if let (Some(item), Ok(mut q)) = (item, n.lock()) {
                q.push(item);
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
            notices,
            seen_hits: Vec::new(),
            seen_solution: None,
            seen_profile: (String::new(), String::new()),
        }
    }

    /// Runs one line of the script language (as typed on the `:` line or sent by a key),
    /// parsed by the engine's script parser: any command, or an `expect` whose result is shown
    /// in the bottom bar. Unlike a headless script the console does not wait for a solve: the
    /// worker's progress arrives through the waker.
    pub fn run_line(&mut self, line: &str, app: &mut App) {
        let parsed = match script::parse("command line", line) {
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
                        // the engine also emitted it as an error notice
                        self.notices_take();
                        app.say(Level::Error, format!("{}: {}", l.text, e.0));
                        self.sync_keep_message(app);
                        return;
                    }
                    if let Command::Profile(_) = cmd {
                        app.screen = match self.engine.active() {
                            Some(Experiment::Pitcher) => Screen::Pitcher,
                            Some(Experiment::Hitter) => Screen::Hitter,
                            None => app.screen,
                        };
                        app.last_view = app.screen;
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

    fn sync_keep_message(&mut self, app: &mut App) {
        let m = app.message.take();
        self.sync(app);
        if m.is_some() {
            app.message = m;
        }
    }

    fn notices_take(&self) -> Vec<(Level, String)> {
        self.notices
            .lock()
            .map(|mut q| std::mem::take(&mut *q))
            .unwrap_or_default()
    }

    /// Copies the engine's state into the view model.
    pub fn sync(&mut self, app: &mut App) {
        // the last notice wins the bottom bar; errors before others
        let notes = self.notices_take();
        if let Some(n) = notes
            .iter()
            .rev()
            .find(|n| n.0 == Level::Error)
            .or(notes.last())
        {
            app.say(n.0, n.1.clone());
        }
        app.recording = self
            .recording
            .as_ref()
            .and_then(|h| h.path())
            .map(|p| p.display().to_string());
        self.sync_hitter(app);
        self.sync_pitcher(app);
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
            });
        }
        self.seen_hits = ptrs;
        self.seen_profile = profile_key;
        v.fit = h.fit.map(|f| FitView {
            coefficients: f.coefficients,
            x_min_m: f.x_min_m,
            p_min_m: f.p_min_m,
        });
        v.next_x_m = Some(h.next_x_m);
        v.converged = h.stopped == Some(StopReason::Converged);
        v.stop_reason = h
            .stopped
            .map(|r| crate::session::hitter::stop_name(r).to_string());
        v.prepare();
    }

    fn sync_pitcher(&mut self, app: &mut App) {
        let Some(p) = self.engine.pitcher() else {
            return;
        };
        let v = &mut app.pitcher;
        v.profile = p.profile.name.clone();
        v.limits = LimitsView {
            tau_max_nm: p.limits.tau_max_nm,
            tau_rate_max_nm_per_s: p.limits.tau_rate_max_nm_per_s,
            qm_dot_max_rad_s: p.limits.qm_dot_max_rad_s,
            power_max_w: p.limits.power_max_w,
            spring_range_rad: p.limits.spring_range_rad,
        };
        v.exact = p.exact;
        v.link_lengths_m = (p.profile.arm.l1_m, p.profile.arm.l2_m);
        v.solving = p.solving;
        v.status = p.last_status.clone().unwrap_or_default();
        v.progress = p
            .progress
            .iter()
            .map(|r| ProgressRow {
                iteration: r.iteration,
                objective: r.objective,
                distance_m: r.distance_m,
                constraint_violation: r.constraint_violation,
                step_size: r.step_size,
            })
            .collect();
        let ptr = p.last.as_ref().map(Arc::as_ptr);
        if ptr != self.seen_solution {
            self.seen_solution = ptr;
            v.solution = p.last.as_ref().map(|s| SolutionView {
                distance_m: s.distance_m,
                t_r_s: s.t_r_s,
                x_r_m: s.x_r_m,
                release_speed_mps: s.release_speed_mps,
                release_angle_deg: s.release_angle_deg,
                iterations: s.iterations,
                converged: s.converged,
                trajectory: TrajectoryView {
                    t_s: s.trajectory.t_s.clone(),
                    tau: s.trajectory.tau.clone(),
                    qm_dot: s.trajectory.qm_dot.clone(),
                    power: s.trajectory.power.clone(),
                    q1: s.trajectory.q1.clone(),
                    q2: s.trajectory.q2.clone(),
                    ball_x_m: s.trajectory.ball_x_m.clone(),
                    ball_y_m: s.trajectory.ball_y_m.clone(),
                },
                margins: s
                    .margins
                    .iter()
                    .map(|m| MarginRow {
                        name: m.name.clone(),
                        limit: m.limit,
                        peak: m.peak,
                        margin: m.margin,
                        worst_time_s: m.worst_time_s,
                    })
                    .collect(),
                warnings: s.warnings.clone(),
            });
        }
        if let Some(s) = v.solution.as_mut() {
            s.iterations = p.iterations.max(s.iterations);
        }
        v.prepare();
    }
}

impl Shell for Live {
    fn request(&mut self, req: Request, app: &mut App) {
        match req {
            Request::Script(line) => self.run_line(&line, app),
            Request::Cancel => {
                if self.engine.busy() {
                    self.run_line("cancel", app);
                }
            }
            Request::Quit => {}
            Request::ReviewStep(_) | Request::ReviewExport(_) => {}
        }
    }

    fn poll(&mut self, app: &mut App) {
        if self.engine.poll() {
            self.sync(app);
        }
    }

    fn finish(&mut self, _app: &mut App) -> Option<String> {
        self.engine.shutdown();
        let h = self.recording.as_ref()?;
        Some(match h.finish() {
            Ok(Some(p)) => {
                let (hits, iterations) = h.counts();
                format!(
                    "recorded {} ({hits} hits, {iterations} iterations)",
                    p.display()
                )
            }
            Ok(None) => "nothing recorded (no profile was selected)".to_string(),
            Err(e) => format!("swinglab: error: finishing the recording: {e}"),
        })
    }
}
