//! The encoder: the ONE place that decides what a session publishes. Every subscriber that
//! publishes a session (the MCAP recorder, a live Foxglove server) sends exactly what
//! [`encode`] returns, on the topics and schemas of [`crate::record::topics`].
//!
//! # Contract
//! `encode(&event) -> Vec<Outgoing>` is a pure function of one event (no state, no clock, no
//! I/O): the same event always gives the same messages, so a subscriber that joins late, or
//! replays, publishes the same bytes.
//! - Every message is valid for its topic ([`crate::record::topics::check`]; real sessions also
//!   validate against the JSON Schemas with Python's `jsonschema`, tested).
//! - **Time**: `log_time_ns` is the message's place on the session's time axis (the engine's
//!   module docs: the rig's clock, ns since the session started): the event's `t_ns`, or for a
//!   per-sample message the sample's own time ([`MotionTimes::sample_ns`]), a raw rig frame at
//!   the time it carries, a throw's 3D poses at their sample times. Publish time = log time.
//!   Nothing in a message reads the wall clock; the session's wall-clock start is a field of
//!   `/session` (`wall_start_utc`).
//! - **Order**: the messages of one event come sorted by `log_time_ns` (stable: same-time
//!   messages keep the order below). Samples of a motion lie inside it and before the event
//!   that reports it, and the engine's axis never runs backwards, so the concatenation of the
//!   outputs of successive events is in log-time order too: a file written in this order has no
//!   decreasing log times.
//! - What each event publishes:
//!
//! | event | topics (log time) |
//! |---|---|
//! | `Session` | `/session` (event), `/event` |
//! | `Command` | `/command`, `/event` (DEBUG) |
//! | `Hit` | `/rig/samples` (each frame's first sample), `/hitter/sample` (each sample), `/rig/result` (the swing's end), then `/hitter/hit`, `/hitter/signal`, `/hitter/spectrum`, `/hitter/fit`, `/event` (event) |
//! | `Refit` | `/hitter/fit` (`refit`, every hit's new cost), `/event` |
//! | `Iterate` | `/pitcher/iterate` (event: iterations take no session time) |
//! | `Solved`, `Pitched` | `/pitcher/trajectory`, `/pitcher/margins`, `/pitcher/scene`, `/pitcher/arm` (the release pose), `/event` (all at the event: a solution takes no time, so no per-sample messages) |
//! | `Thrown` | `/pitcher/scene` (the throw's start), `/rig/samples`, `/pitcher/planned`, `/pitcher/measured`, `/pitcher/arm` (their samples; the ball's flight until the landing), `/rig/result` (the end), then `/pitcher/throw`, `/pitcher/throw_signal`, `/event` |
//! | `MotionStarted` | `/event` (DEBUG) |
//! | `MotionHalted` | `/rig/samples` (the frames the rig had streamed for the motion), `/event` (WARNING) |
//! | `Param`, `Reset`, `Stopped`, `SolveStarted`, `Rig`, `Notice` | `/event` (`Notice`: its level; a lost rig: WARNING) |
//! | `MotionSamples` | nothing (the preview; its frames are published with the result) |
//!
//! What is not a message is the subscriber's: the MCAP recorder also stores `/session` as
//! metadata and the profile as an attachment, and decides when chunks close.

use super::hitter::{HitRecord, MotionTimes};
use super::pitcher::ThrowRecord;
use super::{Event, EventKind, RigStatus};
use crate::pitch::{PitcherProfile, Solution};
use crate::record::topics::LOG_LEVELS;
use serde_json::{Map, Value, json};
use std::sync::Arc;

/// One message to publish.
#[derive(Clone, Debug, PartialEq)]
pub struct Outgoing {
    /// A topic of [`crate::record::topics::TOPICS`].
    pub topic: &'static str,
    /// Its place on the session's time axis, ns (also its publish time).
    pub log_time_ns: u64,
    pub payload: Value,
}

/// Everything `event` publishes, sorted by log time (see the module docs).
pub fn encode(event: &Event) -> Vec<Outgoing> {
    let mut out = Out {
        t: event.t_ns,
        msgs: Vec::new(),
    };
    match &event.kind {
        EventKind::Command { line, source } => {
            out.at("/command", json!({"line": line, "source": source}));
        }
        EventKind::Session {
            experiment,
            name,
            path,
            profile_text,
            seed,
            rig,
            rig_address,
            wall_start_utc,
            ..
        } => {
            let stem = std::path::Path::new(path)
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let mut m = json!({
                "tool_version": env!("CARGO_PKG_VERSION"),
                "schema_version": crate::record::topics::SCHEMA_VERSION,
                "seed": seed.to_string(),
                "profile_kind": experiment.kind_name(),
                "profile_name": name,
                "profile_stem": stem,
                "profile_path": path,
                "profile_text": profile_text,
                "rig_address": rig_address,
            });
            if let Some(h) = rig {
                m["rig"] = frame("hello", h.as_ref());
            }
            if let Some(w) = wall_start_utc {
                m["wall_start_utc"] = json!(w);
            }
            out.at("/session", m);
        }
        EventKind::Hit(h) => hit(&mut out, h),
        EventKind::Refit {
            after_swing,
            costs,
            fit,
            next_x_m,
        } => {
            out.at(
                "/hitter/fit",
                json!({"after_swing": after_swing, "coefficients": fit.coefficients,
                       "x_min_m": fit.x_min_m, "p_min_m": fit.p_min_m, "next_x_m": next_x_m,
                       "refit": true, "costs": costs}),
            );
        }
        EventKind::Iterate(p) => {
            out.at(
                "/pitcher/iterate",
                json!({
                    "iteration": p.iteration, "objective": p.objective,
                    "distance_m": p.distance_m, "constraint_violation": p.constraint_violation,
                    "step_size": p.step_size, "forward_passes": p.forward_passes,
                    "adjoint_passes": p.adjoint_passes, "mu": p.mu, "kkt_error": p.kkt_error,
                }),
            );
        }
        EventKind::Solved {
            status,
            solution,
            profile,
        } => solution_messages(&mut out, status, solution, profile),
        EventKind::Pitched { solution, profile } => {
            solution_messages(&mut out, "pitched", solution, profile)
        }
        EventKind::Thrown(t) => throw(&mut out, t),
        EventKind::Param { .. }
        | EventKind::Reset
        | EventKind::Stopped { .. }
        | EventKind::SolveStarted { .. }
        | EventKind::Rig { .. }
        | EventKind::MotionStarted { .. }
        | EventKind::Notice { .. } => {}
        EventKind::MotionHalted { samples, .. } => {
            // what the rig had streamed of a motion that ended without a result
            for (t, c) in samples {
                out.push(
                    "/rig/samples",
                    (*t).min(event.t_ns),
                    frame("samples", c.as_ref()),
                );
            }
        }
        EventKind::MotionSamples(_) => return Vec::new(),
    }
    if !matches!(event.kind, EventKind::Iterate(_)) {
        out.at(
            "/event",
            json!({
                "timestamp": stamp(event.t_ns),
                "level": level(event),
                "message": event.human(),
                "name": event.name(),
            }),
        );
    }
    out.finish()
}

/// What a served rig publishes (`rig serve --live`: no session, only the rig): each frame it
/// sends, at the time on the rig's clock the frame carries. `samples` and `result` go to
/// `/rig/samples` and `/rig/result` exactly as a console records them; the other frames
/// (hello, armed, accepted, stopped, error…) are `/event` lines; heartbeats publish nothing.
/// A frame that carries no time (an `error`) is at `clock_s`, the rig's clock when it was sent.
pub fn rig_frame(f: &crate::rig::protocol::FromRig, clock_s: f64) -> Vec<Outgoing> {
    use crate::rig::protocol::FromRig;
    let ns = |t_s: f64| {
        let t = (t_s * 1e9).round();
        if t.is_finite() && t > 0.0 {
            t.min(u64::MAX as f64) as u64
        } else {
            0
        }
    };
    let log = |t_ns: u64, lvl: &str, message: String| Outgoing {
        topic: "/event",
        log_time_ns: t_ns,
        payload: json!({
            "timestamp": stamp(t_ns),
            "level": LOG_LEVELS.iter().find(|(n, _)| *n == lvl).map_or(0, |(_, v)| *v),
            "message": message,
            "name": "rig",
        }),
    };
    match f {
        FromRig::Samples(c) => vec![Outgoing {
            topic: "/rig/samples",
            log_time_ns: ns(c.t0_s),
            payload: frame("samples", c),
        }],
        FromRig::Result(r) => {
            let t = ns(r.time_s);
            vec![
                Outgoing {
                    topic: "/rig/result",
                    log_time_ns: t,
                    payload: frame("result", r),
                },
                log(t, "INFO", format!("motion {}: result", r.id)),
            ]
        }
        FromRig::Hello(h) => vec![log(
            ns(h.time_s),
            "INFO",
            format!(
                "rig `{}` ({}, {} Hz) greets a console",
                h.name,
                h.kind.name(),
                h.sensor_rate_hz
            ),
        )],
        FromRig::Armed(s) => vec![log(ns(s.time_s), "INFO", "armed".into())],
        FromRig::Disarmed(s) => vec![log(ns(s.time_s), "INFO", "disarmed".into())],
        FromRig::Accepted(a) => vec![log(
            ns(a.time_s),
            "DEBUG",
            format!("motion {}: accepted ({} s)", a.id, a.duration_s),
        )],
        FromRig::Stopped(s) => vec![log(
            ns(s.time_s),
            "WARNING",
            match s.id {
                Some(id) => format!("motion {id}: stopped"),
                None => "stopped".into(),
            },
        )],
        FromRig::Error(e) => vec![log(
            ns(clock_s),
            "ERROR",
            format!(
                "error {}{}: {}",
                e.code.name(),
                e.id.map_or(String::new(), |i| format!(" (motion {i})")),
                e.text
            ),
        )],
        FromRig::Heartbeat(_) => Vec::new(),
    }
}

/// The `foxglove.LogLevel` of an event's `/event` line.
fn level(event: &Event) -> u64 {
    let named = |n: &str| {
        LOG_LEVELS
            .iter()
            .find(|(name, _)| *name == n)
            .map_or(0, |(_, v)| *v)
    };
    named(match &event.kind {
        EventKind::Command { .. } | EventKind::MotionStarted { .. } => "DEBUG",
        EventKind::Notice { level, .. } => match level.as_str() {
            "error" => "ERROR",
            "warning" => "WARNING",
            _ => "INFO",
        },
        EventKind::MotionHalted { .. } => "WARNING",
        EventKind::Rig {
            status: RigStatus::Lost(_),
            ..
        } => "WARNING",
        EventKind::Solved { status, .. }
            if status != "converged" && status != "continue" && !status.contains("cancelled") =>
        {
            "WARNING"
        }
        _ => "INFO",
    })
}

/// A Foxglove time: `{sec, nsec}` of session time.
pub fn stamp(t_ns: u64) -> Value {
    json!({"sec": t_ns / 1_000_000_000, "nsec": t_ns % 1_000_000_000})
}

/// A rig frame as it travels (the protocol's `type` tag and its fields).
fn frame<T: serde::Serialize>(ty: &str, body: &T) -> Value {
    let mut v = serde_json::to_value(body).unwrap_or_else(|_| json!({}));
    if let Value::Object(m) = &mut v {
        let mut tagged = Map::new();
        tagged.insert("type".into(), json!(ty));
        tagged.extend(std::mem::take(m));
        *m = tagged;
    }
    v
}

struct Out {
    /// The event's time.
    t: u64,
    msgs: Vec<Outgoing>,
}

impl Out {
    fn push(&mut self, topic: &'static str, log_time_ns: u64, payload: Value) {
        self.msgs.push(Outgoing {
            topic,
            log_time_ns,
            payload,
        });
    }
    /// At the event's time.
    fn at(&mut self, topic: &'static str, payload: Value) {
        let t = self.t;
        self.push(topic, t, payload);
    }
    fn finish(mut self) -> Vec<Outgoing> {
        self.msgs.sort_by_key(|m| m.log_time_ns); // stable
        self.msgs
    }
}

/// Where a motion's samples may lie on the axis: inside the motion, and not after the event
/// reporting it (the engine guarantees both; this only keeps a rig's rounding from breaking
/// the order).
fn window(times: &MotionTimes, event_ns: u64) -> (u64, u64) {
    let hi = times.end_ns.min(event_ns);
    (times.start_ns.min(hi), hi)
}

/// Session time of a rig-clock time `t_s`, given that rig time `ref_s` is at `ref_ns`.
fn rig_ns(t_s: f64, ref_s: f64, ref_ns: u64, (lo, hi): (u64, u64)) -> u64 {
    let d = ((t_s - ref_s) * 1e9).round();
    let t = if d.is_finite() {
        (ref_ns as f64 + d).max(0.0) as u64
    } else {
        ref_ns
    };
    t.clamp(lo, hi)
}

fn hit(out: &mut Out, h: &HitRecord) {
    let times = h.times;
    let win = window(&times, out.t);
    let swing_t0_s = h.rig_result.swing.as_ref().map_or(0.0, |s| s.t0_s);
    for c in &h.rig_samples {
        let t = rig_ns(c.t0_s, swing_t0_s, times.t0_ns, win);
        out.push("/rig/samples", t, frame("samples", c.as_ref()));
    }
    for (i, (tq, a)) in h.torque_nm.iter().zip(&h.angle_rad).enumerate() {
        let t = times.sample_ns(i, h.rate_hz).clamp(win.0, win.1);
        out.push(
            "/hitter/sample",
            t,
            json!({"swing": h.swing, "torque_nm": tq, "angle_rad": a}),
        );
    }
    out.push("/rig/result", win.1, frame("result", h.rig_result.as_ref()));
    let mut m = json!({
        "swing": h.swing,
        "motion_id": h.rig_result.id,
        "rig": h.rig_name,
        "x_m": h.x_m,
        "p_m": h.p_m,
        "joint_velocity_rad_s": h.joint_velocity_rad_s,
        "jerk": h.jerk,
        "jerk_normalised": h.jerk_normalised,
        "tau_ratio": h.tau_ratio,
        "tau_total": h.tau_total,
        "cost": h.cost,
        "bat_speed_mps": h.bat_speed_mps,
        "next_x_m": h.next_x_m,
        "cutoff_hz": h.cutoff_hz,
        "motion_start_ns": times.start_ns,
        "motion_end_ns": times.end_ns,
    });
    if let Some(v) = h.ball_speed_mps {
        m["ball_speed_mps"] = json!(v);
    }
    if let Some(f) = &h.fit {
        m["coefficients"] = json!(f.coefficients);
        m["x_min_m"] = json!(f.x_min_m);
        m["p_min_m"] = json!(f.p_min_m);
    }
    if let Some(c) = times.event_ns {
        m["contact_ns"] = json!(c);
    }
    out.at("/hitter/hit", m);
    let t_s: Vec<f64> = (0..h.torque_nm.len())
        .map(|i| h.t0_s + i as f64 / h.rate_hz)
        .collect();
    out.at(
        "/hitter/signal",
        json!({"swing": h.swing, "rate_hz": h.rate_hz, "t0_s": h.t0_s, "t0_ns": times.t0_ns,
               "t_s": t_s, "torque_nm": h.torque_nm, "angle_rad": h.angle_rad}),
    );
    out.at(
        "/hitter/spectrum",
        json!({"swing": h.swing, "freq_hz": h.spectrum_freq_hz, "power": h.spectrum_power,
               "modal_frequencies_hz": h.modal_frequencies_hz, "cutoff_hz": h.cutoff_hz}),
    );
    if let Some(f) = &h.fit {
        out.at(
            "/hitter/fit",
            json!({"after_swing": h.swing, "coefficients": f.coefficients,
                   "x_min_m": f.x_min_m, "p_min_m": f.p_min_m, "next_x_m": h.next_x_m,
                   "refit": false}),
        );
    }
}

fn margins_json(m: &[crate::pitch::Margin]) -> Value {
    json!(
        m.iter()
            .map(|m| json!({"name": m.name, "limit": m.limit, "peak": m.peak,
                            "margin": m.margin, "worst_time_s": m.worst_time_s}))
            .collect::<Vec<_>>()
    )
}

fn solution_messages(
    out: &mut Out,
    status: &str,
    s: &Arc<Solution>,
    profile: &Arc<PitcherProfile>,
) {
    let t = &s.trajectory;
    out.at(
        "/pitcher/trajectory",
        json!({
            "status": status, "converged": s.converged, "iterations": s.iterations,
            "t_s": t.t_s, "tau": t.tau, "qm_dot": t.qm_dot, "power": t.power,
            "q1": t.q1, "q2": t.q2, "qm": t.qm, "q1_dot": t.q1_dot, "q2_dot": t.q2_dot,
            "ball_x_m": t.ball_x_m, "ball_y_m": t.ball_y_m,
            "distance_m": s.distance_m, "t_r_s": s.t_r_s, "x_r_m": s.x_r_m,
            "release_speed_mps": s.release_speed_mps, "release_angle_deg": s.release_angle_deg,
            "max_qm_dot_rad_s": s.max_qm_dot, "max_tau_nm": s.max_tau,
            "max_power_w": s.max_power, "warnings": s.warnings,
        }),
    );
    out.at(
        "/pitcher/margins",
        json!({"margins": margins_json(&s.margins)}),
    );
    let arm = super::arm3d::Arm::of(profile);
    if let Some(scene) = arm.solution_scene(s, out.t) {
        out.at("/pitcher/scene", scene);
    }
    if let (Some(q1), Some(q2)) = (t.q1.last(), t.q2.last()) {
        let ball = arm.hand(*q1, *q2);
        out.at("/pitcher/arm", arm.transforms(out.t, *q1, *q2, ball));
    }
}

fn throw(out: &mut Out, r: &ThrowRecord) {
    let times = r.times;
    let win = window(&times, out.t);
    let m = &r.measured;
    let arm = super::arm3d::Arm::of(&r.profile);
    let start_s = r.rig_result.throw.as_ref().map_or(0.0, |x| x.t0_s);
    let flight = arm.measured_flight(r);
    out.push("/pitcher/scene", win.0, arm.throw_scene(r, &flight, win.0));
    for c in &r.rig_samples {
        let t = rig_ns(c.t0_s, start_s, times.t0_ns, win);
        out.push("/rig/samples", t, frame("samples", c.as_ref()));
    }
    let sample_t = |t_s: f64| {
        let d = (t_s * 1e9).round();
        let t = if d.is_finite() && d > 0.0 {
            times.t0_ns.saturating_add(d as u64)
        } else {
            times.t0_ns
        };
        t.clamp(win.0, win.1)
    };
    let plan = &r.planned.trajectory;
    for k in 0..plan.t_s.len() {
        let g = |v: &Vec<f64>| v.get(k).copied().unwrap_or(f64::NAN);
        out.push(
            "/pitcher/planned",
            sample_t(plan.t_s[k]),
            json!({
                "throw": r.throw, "tau_nm": g(&plan.tau), "qm_rad": g(&plan.qm),
                "qm_dot_rad_s": g(&plan.qm_dot), "q1_rad": g(&plan.q1), "q2_rad": g(&plan.q2),
                "q1_dot_rad_s": g(&plan.q1_dot), "q2_dot_rad_s": g(&plan.q2_dot),
                "power_w": g(&plan.power), "ball_x_m": g(&plan.ball_x_m),
                "ball_y_m": g(&plan.ball_y_m),
            }),
        );
    }
    for i in 0..m.t_s.len() {
        let g = |v: &Vec<f64>| v.get(i).copied().unwrap_or(f64::NAN);
        let t = sample_t(m.t_s[i]);
        out.push(
            "/pitcher/measured",
            t,
            json!({
                "throw": r.throw, "tau_nm": g(&m.tau), "qm_rad": g(&m.qm),
                "qm_dot_rad_s": g(&m.qm_dot), "q1_rad": g(&m.q1), "q2_rad": g(&m.q2),
                "q1_dot_rad_s": g(&m.q1_dot), "q2_dot_rad_s": g(&m.q2_dot),
                "power_w": g(&m.power),
            }),
        );
        let (q1, q2) = (g(&m.q1), g(&m.q2));
        let ball = flight
            .as_ref()
            .and_then(|f| f.at(m.t_s[i]))
            .unwrap_or_else(|| arm.hand(q1, q2));
        out.push("/pitcher/arm", t, arm.transforms(t, q1, q2, ball));
    }
    // the ball's flight after the last measured sample, until it lands (inside the motion)
    if let Some(f) = &flight {
        let last = m.t_s.last().copied().unwrap_or(0.0);
        let end_s = times.end_ns.saturating_sub(times.t0_ns) as f64 / 1e9;
        for (t_s, ball) in f.after(last, end_s) {
            let t = sample_t(t_s);
            out.push("/pitcher/arm", t, arm.ball_transform(t, ball));
        }
    }
    out.push("/rig/result", win.1, frame("result", r.rig_result.as_ref()));
    let mut s = json!({
        "throw": r.throw,
        "motion_id": r.rig_result.id,
        "rig": r.rig_name,
        "rate_hz": r.rate_hz,
        "planned_distance_m": r.planned.distance_m,
        "planned_release_time_s": r.planned.t_r_s,
        "motion_start_ns": times.start_ns,
        "motion_end_ns": times.end_ns,
        "tracking": r.tracking.iter().map(|t| json!({"name": t.name, "unit": t.unit,
            "rms": t.rms, "max_abs": t.max_abs})).collect::<Vec<_>>(),
        "margins": margins_json(&r.margins),
    });
    if let Some(d) = r.distance_m {
        s["distance_m"] = json!(d);
    }
    if let Some(t) = r.release_time_s {
        s["release_time_s"] = json!(t);
    }
    if let Some(t) = times.event_ns {
        s["release_ns"] = json!(t);
    }
    out.at("/pitcher/throw", s);
    out.at(
        "/pitcher/throw_signal",
        json!({
            "throw": r.throw, "rate_hz": r.rate_hz, "t0_ns": times.t0_ns, "t_s": m.t_s,
            "tau_nm": m.tau, "qm_rad": m.qm, "qm_dot_rad_s": m.qm_dot, "q1_rad": m.q1,
            "q2_rad": m.q2, "q1_dot_rad_s": m.q1_dot, "q2_dot_rad_s": m.q2_dot,
            "power_w": m.power,
        }),
    );
}
