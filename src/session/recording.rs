//! The MCAP recorder: a subscriber that writes what the encoder ([`super::encode`]) publishes
//! for every event, in that order (log-time order, see the encoder's contract), to an MCAP file.
//!
//! # The file's life
//! - **Created at the first work**: the shells install [`RecordingHandle::gate`] as the engine's
//!   [`super::Gate`], asked before every swing, throw and solve; the first call creates the file,
//!   named after the profile being worked on (its file stem: `logs/<UTC time>-dlr-pitcher.mcap`
//!   by default), so a session that only opened and quit leaves no file and a session that moved
//!   on to another profile before working is named after the one that was recorded. A `pitch`
//!   (a simulation, not gated) or work without a gate (library use) opens it too.
//! - Events before the file exists (the commands, the `/session` of every profile selected) are
//!   held and written first, in order.
//! - **Failures refuse the work**: a file that cannot be created (read-only directory, `--record`
//!   at a directory, `logs` being a file, an existing file without `--overwrite`) makes the gate
//!   refuse the first swing, throw or solve with one message naming the path and the cause, so
//!   nothing runs unrecorded (unless `--no-record`). A write failure (a full disk) stops the
//!   recording at once (nothing more is written, what was flushed stays readable) and the gate
//!   refuses the next work item with the cause; the shells exit non-zero.
//! - Also written: the `/session` message as MCAP metadata (`swinglab.session`, by the writer)
//!   and each profile as an attachment (`<stem>.toml`, `application/toml`), once per profile
//!   text.
//!
//! # Chunks (flush policy)
//! A chunk is closed (and the file flushed: a killed process keeps it) after every event that
//! wrote something, except: optimiser iterations are batched, the chunk closed at most
//! [`ITERATION_FLUSH_INTERVAL`] (wall clock) apart and at the solve's end; a motion's start
//! waits for its result.
//!
//! # Finishing
//! [`RecordingHandle::finish`] on normal exit; [`install_signal_handlers`] (Ctrl-C and SIGTERM)
//! and [`install_panic_hook`] finish it from elsewhere; dropping the subscriber finishes it too.
//! A shell that prints events prints them through [`RecordingHandle::if_recording`]: an event is
//! printed only while the recording is open, under the recording's lock, so a signal that
//! finishes the file can never come between recording a hit and printing it (every hit printed
//! is in the finished file).

use super::encode::{Outgoing, encode};
use super::{Event, EventKind, WorkItem};
use crate::record::{RecordError, RecordOptions, Recorder};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant, SystemTime};

/// Media type of the profile attachment.
pub const PROFILE_MEDIA_TYPE: &str = "application/toml";

/// Longest wall-clock time between chunk closes while the optimiser iterates.
pub const ITERATION_FLUSH_INTERVAL: Duration = Duration::from_secs(1);

/// Where the recording goes.
#[derive(Clone, Debug)]
pub enum Target {
    /// This file; an existing file is refused.
    File(PathBuf),
    /// This file, replacing an existing one (`--overwrite`).
    Overwrite(PathBuf),
    /// `logs_dir/<UTC time>-<profile stem>.mcap`, a name that cannot collide; `started` is the
    /// session's wall-clock start.
    Default {
        logs_dir: PathBuf,
        started: SystemTime,
    },
}

enum Pending {
    Message(Outgoing),
    Attach { name: String, text: String },
}

struct Slot {
    target: Target,
    rec: Option<Recorder>,
    path: Option<PathBuf>,
    /// Before the file exists.
    pending: Vec<Pending>,
    /// Stem of the profile of the last `/session` (for a file opened without the gate).
    last_stem: Option<String>,
    /// Profiles attached so far (path, text).
    attached: Vec<(String, String)>,
    /// Why the recording stopped (creation or write failure); nothing is written after it.
    failure: Option<String>,
    finished: bool,
    /// Messages refused by the writer's schema check (a defect, reported at the end).
    errors: Vec<String>,
    refused: usize,
    last_flush: Instant,
    hits: usize,
    iterations: usize,
    throws: usize,
}

/// Shared handle to the recording: for the gate, finishing it from the main path, a signal
/// handler or a panic hook, and for the shells' status line.
#[derive(Clone)]
pub struct RecordingHandle(Arc<Mutex<Slot>>);

fn lock(m: &Mutex<Slot>) -> MutexGuard<'_, Slot> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

fn stem_of(path: &str) -> String {
    Path::new(path)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "session".into())
}

impl RecordingHandle {
    /// The file being written (once the first work item created it).
    pub fn path(&self) -> Option<PathBuf> {
        lock(&self.0).path.clone()
    }

    /// Why the recording stopped, if it did (the file could not be created, or a write failed).
    pub fn failure(&self) -> Option<String> {
        lock(&self.0).failure.clone()
    }

    /// Messages the writer refused (schema check): a defect of the encoder, reported at the end.
    pub fn errors(&self) -> Vec<String> {
        lock(&self.0).errors.clone()
    }

    /// Hits and optimiser iterations recorded so far.
    pub fn counts(&self) -> (usize, usize) {
        let s = lock(&self.0);
        (s.hits, s.iterations)
    }

    /// The engine's gate (see the module docs): creates the file at the first work item, named
    /// after `item.profile`; refuses the work when the recording cannot go on.
    pub fn gate(&self, item: &WorkItem) -> Result<(), String> {
        let mut s = lock(&self.0);
        if let Some(f) = &s.failure {
            return Err(f.clone());
        }
        if s.finished {
            return Err("the recording is finished: the session is ending".into());
        }
        open(&mut s, item.profile);
        match &s.failure {
            Some(f) => Err(f.clone()),
            None => Ok(()),
        }
    }

    /// Runs `print` unless the recording was finished (by a signal, a panic, the end of the
    /// session), under the recording's lock: see the module docs.
    pub fn if_recording(&self, print: impl FnOnce()) {
        let s = lock(&self.0);
        if !s.finished {
            print();
        }
        drop(s);
    }

    /// Finish the file (summary + footer). Idempotent; later events are ignored. `Ok(None)`:
    /// nothing was recorded (no work).
    pub fn finish(&self) -> Result<Option<PathBuf>, String> {
        finish_slot(&mut lock(&self.0))
    }

    /// Finishes the file and runs `then` with the result while still holding the recording's
    /// lock, for a signal handler that ends the process in `then`: no other thread can record,
    /// print (see [`if_recording`](Self::if_recording)) or pass the gate between the file's end
    /// and the process's.
    pub fn finish_then(&self, then: impl FnOnce(Result<Option<PathBuf>, String>)) {
        let mut s = lock(&self.0);
        let r = finish_slot(&mut s);
        then(r);
        drop(s);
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

    /// Finishes the recording and says what it holds, for the shells' last line: `recorded FILE
    /// (…)`, `nothing recorded (…)`, or the failure (its cause only if `failure_shown` is false:
    /// the shell did not print it already). The bool: the recording failed, or lost messages
    /// that did not match their schema (the shells exit non-zero).
    pub fn finish_line(&self, failure_shown: bool) -> (String, bool) {
        let done = self.finish();
        let s = lock(&self.0);
        let what = format!(
            "{} hits, {} iterations, {} throws",
            s.hits, s.iterations, s.throws
        );
        let mut line = match (&s.failure, done) {
            (Some(f), _) => (
                match (&s.path, failure_shown) {
                    (Some(p), true) => format!(
                        "swinglab: {} holds what was recorded before the failure ({what})",
                        p.display()
                    ),
                    (Some(p), false) => format!(
                        "swinglab: error: {f} ({} holds {what} recorded before it)",
                        p.display()
                    ),
                    (None, true) => "swinglab: nothing was recorded".to_string(),
                    (None, false) => format!("swinglab: error: {f}"),
                },
                true,
            ),
            (None, Ok(Some(p))) => (format!("recorded {} ({what})", p.display()), false),
            (None, Ok(None)) => (
                "nothing recorded (no swing, throw or solve: no file written)".to_string(),
                false,
            ),
            (None, Err(e)) => (
                format!("swinglab: error: finishing the recording: {e}"),
                true,
            ),
        };
        if s.refused > 0 {
            // data lost: the shells exit non-zero
            line.0.push_str(&format!(
                "\nswinglab: error: {} message(s) did not match their schema and were not \
                 recorded; the first: {}",
                s.refused,
                s.errors.first().map_or("", |e| e.as_str())
            ));
            line.1 = true;
        }
        line
    }
}

fn finish_slot(s: &mut Slot) -> Result<Option<PathBuf>, String> {
    s.finished = true;
    match s.rec.take() {
        Some(r) => match r.finish() {
            Ok(p) => Ok(Some(p)),
            Err(e) => {
                let text = e.to_string();
                if s.failure.is_none() {
                    s.failure = Some(format!("the recording failed: {text}"));
                }
                Err(text)
            }
        },
        None => Ok(s.path.clone()),
    }
}

/// Creates the file (once): see the module docs. A failure is kept in `s.failure`.
fn open(s: &mut Slot, stem: &str) {
    if s.rec.is_some() || s.failure.is_some() || s.finished {
        return;
    }
    match create(&s.target, stem) {
        Ok(r) => {
            s.path = Some(r.path().to_path_buf());
            s.rec = Some(r);
            for p in std::mem::take(&mut s.pending) {
                match p {
                    Pending::Message(m) => write_one(s, &m),
                    Pending::Attach { name, text } => attach(s, &name, &text),
                }
            }
            flush(s);
        }
        Err(e) => {
            s.failure = Some(format!(
                "cannot record the session: {e} (choose another file with --record FILE, or run \
                 without recording: --no-record)"
            ));
        }
    }
}

/// The recorder for the target: created exclusively (an existing file is refused) unless
/// `--overwrite`; default names never collide (`-2`, `-3`, … when taken).
fn create(target: &Target, stem: &str) -> Result<Recorder, RecordError> {
    let options = RecordOptions::default();
    match target {
        Target::File(p) => Recorder::create_with(p, &options),
        Target::Overwrite(p) => Recorder::create_with(
            p,
            &RecordOptions {
                overwrite: true,
                ..options
            },
        ),
        Target::Default { logs_dir, started } => {
            Recorder::create_in(logs_dir, stem, *started, &options)
        }
    }
}

/// The profile's text as an attachment (`application/toml`).
fn attach(s: &mut Slot, name: &str, text: &str) {
    let Some(r) = s.rec.as_mut() else {
        return;
    };
    if let Err(e) = r.attach(name, PROFILE_MEDIA_TYPE, text.as_bytes()) {
        fail(s, e);
    }
}

fn fail(s: &mut Slot, e: RecordError) {
    match e {
        RecordError::BadMessage { .. } | RecordError::UnknownTopic { .. } => {
            s.refused += 1;
            if s.errors.len() < 10 {
                s.errors.push(e.to_string());
            }
        }
        e => {
            if s.failure.is_none() {
                let path = s
                    .path
                    .as_ref()
                    .map_or_else(String::new, |p| format!("{}: ", p.display()));
                s.failure = Some(format!(
                    "the recording stopped: {}; nothing more is recorded, so the session stops \
                     ({path}what was recorded before is kept: `swinglab recover` makes it an \
                     indexed file)",
                    e
                ));
            }
            // nothing is written after a write failure (the writer refuses it too)
            s.rec = None;
        }
    }
}

fn write_one(s: &mut Slot, m: &Outgoing) {
    let Some(r) = s.rec.as_mut() else {
        return;
    };
    if let Err(e) = r.write(m.topic, m.log_time_ns, &m.payload) {
        fail(s, e);
    }
}

fn flush(s: &mut Slot) {
    if let Some(r) = s.rec.as_mut()
        && let Err(e) = r.flush()
    {
        fail(s, e);
    }
    s.last_flush = Instant::now();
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
            last_stem: None,
            attached: Vec::new(),
            failure: None,
            finished: false,
            errors: Vec::new(),
            refused: 0,
            last_flush: Instant::now(),
            hits: 0,
            iterations: 0,
            throws: 0,
        }));
        (Self { slot: slot.clone() }, RecordingHandle(slot))
    }
}

impl Drop for SessionRecorder {
    fn drop(&mut self) {
        let _ = finish_slot(&mut lock(&self.slot));
    }
}

fn record_event(s: &mut Slot, event: &Event) {
    if s.finished || s.failure.is_some() {
        return;
    }
    let msgs = encode(event);
    let profile = match &event.kind {
        EventKind::Session {
            path, profile_text, ..
        } => {
            s.last_stem = Some(stem_of(path));
            let key = (path.clone(), profile_text.clone());
            if s.attached.contains(&key) {
                None
            } else {
                s.attached.push(key);
                Some((format!("{}.toml", stem_of(path)), profile_text.clone()))
            }
        }
        _ => None,
    };
    let work = matches!(
        event.kind,
        EventKind::Hit(_)
            | EventKind::Thrown(_)
            | EventKind::Iterate(_)
            | EventKind::Solved { .. }
            | EventKind::Pitched { .. }
    );
    if s.rec.is_none() && work {
        let stem = s.last_stem.clone().unwrap_or_else(|| "session".into());
        open(s, &stem);
        if s.failure.is_some() {
            return;
        }
    }
    if s.rec.is_none() {
        s.pending.extend(msgs.into_iter().map(Pending::Message));
        if let Some((name, text)) = profile {
            s.pending.push(Pending::Attach { name, text });
        }
        return;
    }
    for m in &msgs {
        write_one(s, m);
    }
    if let Some((name, text)) = profile {
        attach(s, &name, &text);
    }
    match &event.kind {
        EventKind::Hit(_) => s.hits += 1,
        EventKind::Iterate(_) => s.iterations += 1,
        EventKind::Thrown(_) => s.throws += 1,
        _ => {}
    }
    let now = match &event.kind {
        EventKind::Iterate(_) => s.last_flush.elapsed() >= ITERATION_FLUSH_INTERVAL,
        EventKind::MotionStarted { .. } | EventKind::MotionSamples(_) => false,
        _ => !msgs.is_empty(),
    };
    if now {
        flush(s);
    }
}

impl super::Subscriber for SessionRecorder {
    fn on_event(&mut self, event: &Event) {
        record_event(&mut lock(&self.slot), event);
    }
}

/// Finish the recording on Ctrl-C and SIGTERM, then exit with 130 (the shell convention for
/// SIGINT). Only one handler per process can be installed (ctrlc's rule): the error says so.
pub fn install_signal_handlers(handle: RecordingHandle) -> Result<(), String> {
    ctrlc::set_handler(move || {
        // exits holding the recording's lock: the session cannot go on (or end another way)
        // once the file is finished
        handle.finish_then(|r| {
            match r {
                Ok(Some(p)) => {
                    errln!("swinglab: interrupted; recording finished: {}", p.display())
                }
                Ok(None) => errln!("swinglab: interrupted (nothing recorded)"),
                Err(e) => errln!("swinglab: interrupted; finishing the recording failed: {e}"),
            }
            exit_delay_for_tests();
            std::process::exit(130);
        })
    })
    .map_err(|e| format!("cannot install the Ctrl-C/SIGTERM handler: {e}"))
}

/// `SWINGLAB_TEST_EXIT_DELAY_MS`: the signal handler waits this long between finishing the file
/// and exiting, widening the window in which the rest of the session could still run (the
/// repeated-kill test uses it; with the handler holding the lock, nothing can).
fn exit_delay_for_tests() {
    if let Some(ms) = std::env::var("SWINGLAB_TEST_EXIT_DELAY_MS")
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
    {
        std::thread::sleep(std::time::Duration::from_millis(ms.min(1000)));
    }
}

/// Chain a panic hook that finishes the recording (when the lock is free; otherwise the
/// subscriber's `Drop` does it while the panic unwinds).
pub fn install_panic_hook(handle: RecordingHandle) {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if let Some(Ok(Some(p))) = handle.try_finish() {
            errln!("swinglab: panic; recording finished: {}", p.display());
        }
        previous(info);
    }));
}

/// A wall-clock time as UTC RFC 3339 with milliseconds, e.g. `2026-12-12T15:58:07.123Z` (the
/// session's `wall_start_utc`; shell side: the engine reads no clock).
pub fn rfc3339_utc(t: SystemTime) -> String {
    let t = time::OffsetDateTime::from(t);
    format!(
        "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:03}Z",
        t.year(),
        u8::from(t.month()),
        t.day(),
        t.hour(),
        t.minute(),
        t.second(),
        t.millisecond()
    )
}

/// `logs/` under the current directory.
pub fn default_logs_dir() -> PathBuf {
    Path::new("logs").to_path_buf()
}
