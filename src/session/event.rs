//! What the engine emits: one [`Event`] per state change, on the session's time axis, with
//! its human line and its JSON object (the shells print them; the encoder publishes them).

use super::{Experiment, FitSummary, HitRecord, RigMode, RigStatus, ThrowRecord, pitcher};
use crate::pitch::PitcherProfile;
use crate::rig::protocol::{RigHello, SamplesChunk};
use serde_json::{Value, json};
use std::sync::Arc;

/// One state change, stamped on the session's time axis (see the module docs).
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
    /// A profile was selected (also emitted again when the seed or the rig changes).
    Session {
        experiment: Experiment,
        name: String,
        path: String,
        profile_text: String,
        seed: u64,
        summary: Value,
        /// The rig's `hello`, as received, and where it is.
        rig: Option<Box<RigHello>>,
        rig_address: String,
        /// Wall-clock start of the session (UTC, RFC 3339), when the shell gave one.
        wall_start_utc: Option<String>,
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
    /// `profile` is the pitcher it was solved for (its arm, for the 3D view of the recording).
    Solved {
        status: String,
        solution: Arc<crate::pitch::Solution>,
        profile: Arc<PitcherProfile>,
    },
    /// The current torque profile simulated (the plan, in the model: no rig, no time).
    Pitched {
        solution: Arc<crate::pitch::Solution>,
        profile: Arc<PitcherProfile>,
    },
    /// A throw executed on the rig: planned against measured.
    Thrown(Arc<ThrowRecord>),
    /// The rig's connection state changed (connecting, armed, lost, …).
    Rig {
        status: RigStatus,
        mode: RigMode,
        name: String,
        text: String,
    },
    /// The rig accepted a motion (progress of a batch: `index` of `total`).
    MotionStarted {
        what: &'static str,
        id: u64,
        /// This motion's place in its command's batch (1 of `total`; `auto`: no total).
        index: usize,
        total: Option<usize>,
        /// The session's number of the swing or throw this motion makes (`swing  4: …`).
        number: usize,
        expected_duration_s: f64,
    },
    /// A preview chunk of the running motion (for live views; the full samples come with the
    /// result and are recorded with it).
    MotionSamples(Arc<SamplesChunk>),
    /// A motion ended without a result: stopped, refused, or the rig was lost.
    MotionHalted {
        what: &'static str,
        id: u64,
        reason: String,
        /// The frames of samples the rig had streamed for it, each at its session time (the
        /// recording keeps them on `/rig/samples`: the last frames before a failure are what a
        /// reviewer wants to see).
        samples: Vec<(u64, Arc<SamplesChunk>)>,
    },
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
            EventKind::Pitched { .. } => "pitched",
            EventKind::Thrown(_) => "thrown",
            EventKind::Rig { .. } => "rig",
            EventKind::MotionStarted { .. } => "motion_started",
            EventKind::MotionSamples(_) => "motion_samples",
            EventKind::MotionHalted { .. } => "motion_halted",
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
                rig,
                rig_address,
                ..
            } => json!({"experiment": experiment, "profile": name, "path": path,
                         "seed": seed.to_string(), "summary": summary,
                         "rig": rig.as_ref().map(|h| h.name.clone()),
                         "rig_address": rig_address}),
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
            EventKind::Solved {
                status, solution, ..
            } => {
                let mut s = pitcher::solution_summary_json(solution);
                s["status"] = json!(status);
                s
            }
            EventKind::Pitched { solution, .. } => pitcher::solution_summary_json(solution),
            EventKind::Thrown(t) => t.summary_json(),
            EventKind::Rig {
                status,
                mode,
                name,
                text,
            } => json!({"status": status.label(), "mode": mode, "name": name, "text": text}),
            EventKind::MotionStarted {
                what,
                id,
                index,
                total,
                number,
                expected_duration_s,
            } => json!({"what": what, "id": id, "index": index, "total": total,
                        "number": number, "expected_duration_s": expected_duration_s}),
            EventKind::MotionSamples(c) => json!({"id": c.id, "t0_s": c.t0_s}),
            EventKind::MotionHalted {
                what,
                id,
                reason,
                samples,
            } => json!({"what": what, "id": id, "reason": reason, "sample_frames": samples.len()}),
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
                rig,
                rig_address,
                ..
            } => format!(
                "profile {name} ({}, {path}), seed {seed}, rig {}: {}",
                experiment.kind_name(),
                // a served rig says where it is: the in-process and a served simulated rig
                // have the same name
                match (rig, rig_address.as_str()) {
                    (Some(h), "in process") if h.simulated => {
                        format!("{} (simulated, in process)", h.name)
                    }
                    (Some(h), at) if h.simulated => format!("{} (simulated, at {at})", h.name),
                    (Some(h), at) => format!("{} (at {at})", h.name),
                    (None, _) => "none".into(),
                },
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
                // `auto` stops here; `swing N` goes on (it ignores the stop rule)
                Some(p) => format!(
                    "stop rule met ({reason}) after {swings} swings: sweet spot p = {p:.4} m"
                ),
                None => format!("stop rule met ({reason}) after {swings} swings"),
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
            EventKind::Solved {
                status, solution, ..
            } => {
                format!("optimiser {status}: {}", pitcher::solution_line(solution))
            }
            EventKind::Pitched { solution, .. } => {
                format!("pitch: {}", pitcher::solution_line(solution))
            }
            EventKind::Thrown(t) => t.human(),
            EventKind::Rig { text, .. } => format!("rig: {text}"),
            EventKind::MotionStarted {
                what,
                index,
                total,
                number,
                expected_duration_s,
                ..
            } => format!(
                "started {what} {number} ({}about {expected_duration_s:.1} s)",
                match total {
                    Some(1) => String::new(),
                    Some(t) => format!("{index} of {t}, "),
                    None => format!("{index} of this auto, "),
                }
            ),
            EventKind::MotionSamples(c) => format!("samples of motion {}", c.id),
            EventKind::MotionHalted { what, reason, .. } => format!("{what} halted: {reason}"),
            EventKind::Notice { level, text } => format!("{level}: {text}"),
        }
    }
}
