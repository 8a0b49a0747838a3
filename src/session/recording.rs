//! The MCAP recorder as an event subscriber: maps engine events to the topics of
//! [`crate::record::topics`].
//!
//! | event | topics |
//! |---|---|
//! | `Session` (profile selected, seed changed) | `/session` (+ metadata `swinglab.session`) |
//! | `Command` | `/command` (`line` in script syntax, replayable) |
//! | `Hit` | `/hitter/hit`, `/hitter/signal`, `/hitter/spectrum`, `/hitter/fit`, then **flush** |
//! | `Refit` (α or cost form changed) | `/hitter/fit` with `refit: true` and every hit's new `costs` |
//! | `Iterate` | `/pitcher/iterate`, then **flush** |
//! | `Solved`, `Pitched` | `/pitcher/trajectory`, `/pitcher/margins`, then flush |
//! | `Notice`, `Stopped`, `Param`, `Reset`, `SolveStarted` | `/event` |
//!
//! The file is created at the first `Session` event (the default name needs the profile's
//! name: `logs/<UTC time>-<profile>.mcap`); messages before it (e.g. a leading `seed 7`) are
//! held back and written right after the header, in order.
//!
//! Finishing: [`RecordingHandle::finish`] on normal exit; [`install_signal_handlers`] (Ctrl-C
//! and SIGTERM through the `ctrlc` crate's `termination` feature) and
//! [`install_panic_hook`] finish it from elsewhere; dropping the subscriber (e.g. while a panic
//! unwinds the main thread) finishes it too. A SIGKILL loses only the chunk in progress, which
//! is empty after every hit and iteration.

use super::{Event, EventKind};
use crate::record::Recorder;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};

/// Where the recording goes.
#[derive(Clone, Debug)]
pub enum Target {
    /// This exact file.
    File(PathBuf),
    /// `dir/<utc_time>-<profile>.mcap` via `record::default_log_path`.
    Default { logs_dir: PathBuf, utc_time: String },
}

struct Slot {
    target: Target,
    rec: Option<Recorder>,
    path: Option<PathBuf>,
    pending: Vec<(String, u64, Value)>,
    finished: bool,
    errors: Vec<String>,
    hits: usize,
    iterations: usize,
}

/// Shared handle to the recording: for finishing it from the main path, a signal handler or a
/// panic hook, and for the shells' status line.
#[derive(Clone)]
pub struct RecordingHandle(Arc<Mutex<Slot>>);

fn lock(m: &Mutex<Slot>) -> MutexGuard<'_, Slot> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl RecordingHandle {
    /// The file being written (once the first profile was selected).
    pub fn path(&self) -> Option<PathBuf> {
        lock(&self.0).path.clone()
    }

    /// Write errors so far (a recording error never stops the session; it is reported).
    pub fn errors(&self) -> Vec<String> {
        lock(&self.0).errors.clone()
    }

    /// Hits and iterations recorded so far.
    pub fn counts(&self) -> (usize, usize) {
        let s = lock(&self.0);
        (s.hits, s.iterations)
    }

    /// Finish the file (summary + footer). Idempotent; later events are ignored.
    pub fn finish(&self) -> Result<Option<PathBuf>, String> {
        finish_slot(&mut lock(&self.0))
    }

    /// Like [`finish`](Self::finish) but gives up if the lock is held (panic hooks: the
    /// panicking thread may hold it; the subscriber's `Drop` then finishes the file).
    pub fn try_finish(&self) -> Option<Result<Option<PathBuf>, String>> {
        match self.0.try_lock() {
            Ok(mut g) => Some(finish_slot(&mut g)),
            Err(std::sync::TryLockError::Poisoned(p)) => Some(finish_slot(&mut p.into_inner())),
            Err(std::sync::TryLockError::WouldBlock) => None,
        }
    }
}

fn finish_slot(s: &mut Slot) -> Result<Option<PathBuf>, String> {
    s.finished = true;
    match s.rec.take() {
        Some(r) => r.finish().map(Some).map_err(|e| e.to_string()),
        None => Ok(s.path.clone()),
    }
}

/// The subscriber half; give it to [`super::Engine::subscribe`].
pub struct SessionRecorder {
    slot: Arc<Mutex<Slot>>,
}

impl SessionRecorder {
    pub fn new(target: Target) -> (Self, RecordingHandle) {
        let slot = Arc::new(Mutex::new(Slot {
            target,
            rec: None,
            path: None,
            pending: Vec::new(),
            finished: false,
            errors: Vec::new(),
            hits: 0,
            iterations: 0,
        }));
        (Self { slot: slot.clone() }, RecordingHandle(slot))
    }
}

impl Drop for SessionRecorder {
    fn drop(&mut self) {
        let _ = finish_slot(&mut lock(&self.slot));
    }
}

/// The topic messages of one event, and whether to flush after them.
pub fn messages_for(event: &Event) -> (Vec<(&'static str, Value)>, bool) {
    let mut out = Vec::new();
    let mut flush = false;
    match &event.kind {
        EventKind::Command { line, source } => {
            out.push(("/command", json!({"line": line, "source": source})));
        }
        EventKind::Session {
            experiment,
            name,
            path,
            profile_text,
            seed,
            ..
        } => {
            out.push((
                "/session",
                json!({
                    "tool_version": env!("CARGO_PKG_VERSION"),
                    "schema_version": crate::record::topics::SCHEMA_VERSION,
                    "seed": seed,
                    "profile_name": name,
                    "profile_kind": experiment.kind_name(),
                    "profile_text": profile_text,
                    "profile_path": path,
                }),
            ));
            flush = true;
        }
        EventKind::Hit(h) => {
            out.push(("/hitter/hit", h.summary_json()));
            out.push((
                "/hitter/signal",
                json!({"swing": h.swing, "rate_hz": h.rate_hz, "t0_s": h.t0_s,
                       "torque_nm": h.torque_nm, "angle_rad": h.angle_rad}),
            ));
            out.push((
                "/hitter/spectrum",
                json!({"swing": h.swing, "freq_hz": h.spectrum_freq_hz, "power": h.spectrum_power,
                       "modal_frequencies_hz": h.modal_frequencies_hz, "cutoff_hz": h.cutoff_hz}),
            ));
            if let Some(f) = &h.fit {
                out.push((
                    "/hitter/fit",
                    json!({"after_swing": h.swing, "coefficients": f.coefficients,
                           "x_min_m": f.x_min_m, "p_min_m": f.p_min_m, "next_x_m": h.next_x_m}),
                ));
            }
            flush = true;
        }
        EventKind::Refit {
            after_swing,
            costs,
            fit,
            next_x_m,
        } => {
            // Same topic as the fit after a hit, plus the re-evaluated costs of every hit.
            out.push((
                "/hitter/fit",
                json!({"after_swing": after_swing, "coefficients": fit.coefficients,
                       "x_min_m": fit.x_min_m, "p_min_m": fit.p_min_m, "next_x_m": next_x_m,
                       "costs": costs, "refit": true}),
            ));
            flush = true;
        }
        EventKind::Iterate(p) => {
            out.push(("/pitcher/iterate", super::pitcher::progress_json(p)));
            flush = true;
        }
        EventKind::Solved { solution, .. } | EventKind::Pitched(solution) => {
            out.push((
                "/pitcher/trajectory",
                super::pitcher::trajectory_json(solution),
            ));
            out.push(("/pitcher/margins", super::pitcher::margins_json(solution)));
            flush = true;
        }
        EventKind::Notice { level, text } => {
            let kind = match level.as_str() {
                "error" => "error",
                "warning" => "warning",
                _ => "info",
            };
            out.push(("/event", json!({"kind": kind, "text": text})));
        }
        EventKind::Stopped { .. }
        | EventKind::Param { .. }
        | EventKind::Reset
        | EventKind::SolveStarted { .. }
        | EventKind::Thrown(_)
        | EventKind::Rig { .. } => {
            out.push(("/event", json!({"kind": "info", "text": event.human()})));
        }
        EventKind::MotionHalted { .. } => {
            out.push(("/event", json!({"kind": "warning", "text": event.human()})));
        }
        EventKind::MotionStarted { .. } | EventKind::MotionSamples(_) => {}
    }
    (out, flush)
}

impl SessionRecorder {
    fn write_event(s: &mut Slot, event: &Event) {
        if s.finished {
            return;
        }
        let (msgs, flush) = messages_for(event);
        if s.rec.is_none() {
            if let EventKind::Session { name, .. } = &event.kind {
                let path = match &s.target {
                    Target::File(p) => p.clone(),
                    Target::Default { logs_dir, utc_time } => {
                        crate::record::default_log_path(logs_dir, utc_time, name)
                    }
                };
                match Recorder::create(&path) {
                    Ok(r) => {
                        s.rec = Some(r);
                        s.path = Some(path);
                    }
                    Err(e) => {
                        s.errors.push(e.to_string());
                        s.finished = true;
                        return;
                    }
                }
                let pending = std::mem::take(&mut s.pending);
                for (topic, t, v) in pending {
                    Self::write_one(s, &topic, t, &v);
                }
            } else {
                for (topic, v) in msgs {
                    s.pending.push((topic.to_string(), event.t_ns, v));
                }
                return;
            }
        }
        for (topic, v) in &msgs {
            Self::write_one(s, topic, event.t_ns, v);
        }
        match &event.kind {
            EventKind::Hit(_) => s.hits += 1,
            EventKind::Iterate(_) => s.iterations += 1,
            _ => {}
        }
        if flush
            && let Some(r) = s.rec.as_mut()
            && let Err(e) = r.flush()
        {
            s.errors.push(e.to_string());
        }
    }

    fn write_one(s: &mut Slot, topic: &str, t: u64, v: &Value) {
        if let Some(r) = s.rec.as_mut()
            && let Err(e) = r.write(topic, t, v)
        {
            s.errors.push(e.to_string());
        }
    }
}

impl super::Subscriber for SessionRecorder {
    fn on_event(&mut self, event: &Event) {
        let mut s = lock(&self.slot);
        Self::write_event(&mut s, event);
    }
}

/// Finish the recording on Ctrl-C and SIGTERM, then exit with 130 (the shell convention for
/// SIGINT). Only one handler per process can be installed (ctrlc's rule): the error says so.
pub fn install_signal_handlers(handle: RecordingHandle) -> Result<(), String> {
    ctrlc::set_handler(move || {
        match handle.finish() {
            Ok(Some(p)) => eprintln!("swinglab: interrupted; recording finished: {}", p.display()),
            Ok(None) => eprintln!("swinglab: interrupted"),
            Err(e) => eprintln!("swinglab: interrupted; finishing the recording failed: {e}"),
        }
        std::process::exit(130);
    })
    .map_err(|e| format!("cannot install the Ctrl-C/SIGTERM handler: {e}"))
}

/// Chain a panic hook that finishes the recording (when the lock is free; otherwise the
/// subscriber's `Drop` does it while the panic unwinds).
pub fn install_panic_hook(handle: RecordingHandle) {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if let Some(Ok(Some(p))) = handle.try_finish() {
            eprintln!("swinglab: panic; recording finished: {}", p.display());
        }
        previous(info);
    }));
}

/// The UTC time for default file names, e.g. `2026-12-12T15:58:07Z` (shell side: reads the
/// clock).
pub fn utc_stamp() -> String {
    let now = time::OffsetDateTime::now_utc();
    let fmt = time::macros::format_description!("[year]-[month]-[day]T[hour]:[minute]:[second]Z");
    now.format(&fmt).unwrap_or_else(|_| "session".into())
}

/// `logs/` under the current directory.
pub fn default_logs_dir() -> PathBuf {
    Path::new("logs").to_path_buf()
}
