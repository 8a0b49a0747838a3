//! The rig protocol, version [`PROTOCOL_VERSION`] (documented for labs in
//! `docs/rig-protocol.md`, one JSON Schema per message under `docs/rig-protocol/`).
//!
//! - Transport: TCP; newline-delimited JSON, one object per line, each with a `"type"`; UTF-8;
//!   a line is at most [`MAX_LINE_BYTES`] bytes (longer lines are answered with a `too_long`
//!   error and discarded).
//! - First exchange: the console sends [`ConsoleHello`] (its protocol version, and the shared
//!   token when the rig asks for one); the rig answers [`RigHello`] (version, name, kind, sensor
//!   rate, the limits it accepts, what it measures, its clock, its heartbeat period) or an
//!   `error` and closes.
//! - **Time**: every `time_s`, `t0_s`, `impact_time_s` and `release_time_s` is on the rig's own
//!   clock (seconds, monotone, any origin; the simulated rig's clock starts at 0 and advances by
//!   each motion's modelled duration). The console maps it onto the session's time axis.
//! - Motions: `swing` (hitter) and `throw` (pitcher) carry a console-chosen `id`; the rig answers
//!   `accepted` (with the expected duration), optionally streams `samples` chunks during the
//!   motion (a preview: the `result` carries every sample again), then `result`, or `error`, or
//!   `stopped` (after a `stop`, or when it halted on its own).
//! - `stop` may be sent at any moment; the rig halts at once and answers `stopped` (also when
//!   nothing was moving).
//! - Heartbeats both ways every [`RigHello::heartbeat_period_s`]; silence for
//!   [`HEARTBEAT_TIMEOUT_PERIODS`] periods means the peer is lost.
//! - Anything malformed (bad JSON, unknown `type`, unknown or missing fields, a number that is
//!   not finite, a value outside the declared limits) is answered with an [`ErrorFrame`] and
//!   otherwise ignored; neither side crashes or closes for it.
//!
//! This module is the protocol's single definition in Rust: the types (serde), their checks
//! ([`ToRig::check`], [`FromRig::check`], [`check_swing`], [`check_throw`]) and line framing
//! ([`encode_line`], [`decode_line`]). The simulated rig ([`super::sim`]), the network client and
//! the server all use it.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The protocol version this build speaks (sent in both `hello`s).
pub const PROTOCOL_VERSION: u32 = 1;

/// Longest accepted line, bytes. A 10 s, 5 kHz, two-channel swing result is about 2 MB of JSON
/// numbers (100 000 of ~20 characters), 1.1 MB in the byte form ([`super::arrays`]); 16 MiB
/// leaves room for faster sensors while bounding the
/// memory a misbehaving peer can make us hold.
pub const MAX_LINE_BYTES: usize = 16 * 1024 * 1024;

/// Longest sample array accepted in one message (either direction): 10 s at 100 kHz.
pub const MAX_SAMPLES: usize = 1_000_000;

/// A peer silent for this many heartbeat periods is lost.
pub const HEARTBEAT_TIMEOUT_PERIODS: f64 = 4.0;

/// Shortest heartbeat period a rig may declare, s: 100 heartbeats a second is more than any
/// liveness check needs (a faster one only costs bandwidth and wake-ups).
pub const MIN_HEARTBEAT_PERIOD_S: f64 = 0.01;

/// Longest heartbeat period a rig may declare, s: with [`HEARTBEAT_TIMEOUT_PERIODS`] the console
/// notices a silent rig within 20 s at worst; a longer period would let a dead link look alive
/// for longer than an operator waits.
pub const MAX_HEARTBEAT_PERIOD_S: f64 = 5.0;

/// Longest motion a rig may announce (`accepted.duration_s`), s, and so the longest the console
/// waits for a motion's end (plus the grace of [`super::client`]). The protocol's motions are a
/// swing cycle (approach, swing through the ball, return: a few seconds; the simulated rig's
/// default is 3 s) and a throw until the ball lands (the pitching paper's horizon is 2 s, a
/// long throw flies 2–3 s more); 120 s is ten times the longest of them, while a rig announcing
/// more (a typo, `1e300`, a unit error of ms for s) cannot hold the console for longer.
pub const MAX_MOTION_DURATION_S: f64 = 120.0;

/// The name of the in-process rig on the console's status line; no network rig may take it
/// (in any case), so the operator always knows whether a real robot moves.
pub const RESERVED_RIG_NAME: &str = "SIMULATED";

/// Slack of the reach check, m: a nanometre, far below any robot's positioning accuracy, so that
/// `0.55 + 0.3 = 0.8500000000000001` is inside a declared reach ending at 0.85.
pub const REACH_TOLERANCE_M: f64 = 1e-9;

/// Largest noise seed: seeds stay below 2⁵³ so every JSON reader (JavaScript included) keeps
/// them exact.
pub const MAX_NOISE_SEED: u64 = (1 << 53) - 1;

/// Which experiment a rig serves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RigKind {
    Hitter,
    Pitcher,
}

impl RigKind {
    pub fn name(self) -> &'static str {
        match self {
            RigKind::Hitter => "hitter",
            RigKind::Pitcher => "pitcher",
        }
    }
}

/// Console → rig.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ToRig {
    Hello(ConsoleHello),
    Arm(Empty),
    Disarm(Empty),
    Swing(SwingCommand),
    Throw(ThrowCommand),
    Stop(StopCommand),
    Heartbeat(Heartbeat),
    /// The console refused a line from the rig (the same object as the rig's `error`); the rig
    /// logs it and never answers it.
    Error(ErrorFrame),
}

/// Rig → console. (Messages are moved a few times per motion: the size of the largest variant
/// costs nothing worth boxing for.)
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum FromRig {
    Hello(RigHello),
    Armed(Stamp),
    Disarmed(Stamp),
    Accepted(Accepted),
    Samples(SamplesChunk),
    Result(MotionResult),
    Error(ErrorFrame),
    Stopped(Stopped),
    Heartbeat(Heartbeat),
}

/// A message with no fields (`{"type": "arm"}`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Empty {}

/// The console's `hello`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConsoleHello {
    pub protocol: u32,
    /// E.g. `swinglab 0.1.0`.
    pub client: String,
    /// The shared secret, when the rig requires one (a rig listening beyond loopback).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub token: Option<String>,
}

/// The rig's `hello`: who it is and what it accepts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigHello {
    pub protocol: u32,
    /// Shown on the console's status line, e.g. `KUKA-lab-3` or `sim wood-rod`.
    pub name: String,
    pub kind: RigKind,
    /// True for a simulation (`swinglab rig serve`); false for hardware.
    pub simulated: bool,
    /// Rate of the sampled channels, Hz.
    pub sensor_rate_hz: f64,
    pub limits: RigLimits,
    /// What the rig measures: the channel names of its results (see [`channels`]).
    pub measures: Vec<String>,
    /// The rig's clock now, s.
    pub time_s: f64,
    /// Period of the rig's heartbeats (and of those it expects), s.
    pub heartbeat_period_s: f64,
}

/// The limits a rig accepts; the console never sends a command outside them, and the rig checks
/// again. Fields for the other kind are absent.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigLimits {
    /// Hitter: reachable impact points along the bat, [min, max] measured from the handle end, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub impact_p_m: Option<[f64; 2]>,
    /// Hitter: largest joint velocity of a swing, rad/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_velocity_rad_s: Option<f64>,
    /// Largest |torque|, N·m: the hitter's torque sensor range, the pitcher's motor torque.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque_nm: Option<f64>,
    /// Pitcher: largest |dτ/dt| between consecutive torque steps, N·m/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque_rate_nm_per_s: Option<f64>,
    /// Pitcher: largest motor speed |q̇m| the rig tolerates, rad/s (it halts beyond it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motor_speed_rad_s: Option<f64>,
    /// Pitcher: longest torque profile, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub throw_duration_s: Option<f64>,
    /// Pitcher: accepted torque step, [min, max], s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt_s: Option<[f64; 2]>,
}

/// Channel names used in `measures`, `samples` and results.
pub mod channels {
    /// Hitter: end-effector torque, N·m.
    pub const TORQUE_NM: &str = "torque_nm";
    /// Hitter: joint angle, rad.
    pub const ANGLE_RAD: &str = "angle_rad";
    /// Hitter: ball exit speed from motion capture, m/s (a scalar of the result).
    pub const BALL_SPEED_MPS: &str = "ball_speed_mps";
    /// Pitcher: applied motor torque, N·m.
    pub const APPLIED_TORQUE_NM: &str = "torque_nm";
    /// Pitcher: motor angle qm and speed q̇m.
    pub const MOTOR_ANGLE_RAD: &str = "motor_angle_rad";
    pub const MOTOR_SPEED_RAD_S: &str = "motor_speed_rad_s";
    /// Pitcher: link angles q1, q2 and rates.
    pub const LINK1_ANGLE_RAD: &str = "link1_angle_rad";
    pub const LINK2_ANGLE_RAD: &str = "link2_angle_rad";
    pub const LINK1_RATE_RAD_S: &str = "link1_rate_rad_s";
    pub const LINK2_RATE_RAD_S: &str = "link2_rate_rad_s";
    /// Pitcher: release time (a scalar of the result).
    pub const RELEASE_TIME_S: &str = "release_time_s";
    /// Pitcher: measured throw distance (a scalar of the result).
    pub const DISTANCE_M: &str = "distance_m";

    /// Channels a hitter rig must measure.
    pub const HITTER_REQUIRED: &[&str] = &[TORQUE_NM, ANGLE_RAD];
    /// Channels a pitcher rig must measure.
    pub const PITCHER_REQUIRED: &[&str] = &[
        APPLIED_TORQUE_NM,
        MOTOR_ANGLE_RAD,
        MOTOR_SPEED_RAD_S,
        LINK1_ANGLE_RAD,
        LINK2_ANGLE_RAD,
        LINK1_RATE_RAD_S,
        LINK2_RATE_RAD_S,
        RELEASE_TIME_S,
    ];
}

/// `swing`: hit the ball at `impact_p_m` (from the handle end) with the joint at
/// `joint_velocity_rad_s` (the console's constant-energy law, hitting paper eq. 32–36).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SwingCommand {
    pub id: u64,
    pub impact_p_m: f64,
    pub joint_velocity_rad_s: f64,
    /// Simulated rigs draw their sensor noise from this seed (so runs reproduce); hardware
    /// ignores it. At most [`MAX_NOISE_SEED`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise_seed: Option<u64>,
}

/// `throw`: apply `torque_nm[k]` on [k·dt_s, (k+1)·dt_s) from the motion's start (piecewise
/// constant, pitching paper Sec. 3) and release the ball at the first crossing of the line
/// x = `release_x_m` (eq. 27).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThrowCommand {
    pub id: u64,
    pub dt_s: f64,
    pub torque_nm: Vec<f64>,
    pub release_x_m: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise_seed: Option<u64>,
}

/// `stop`: halt now (the motion `id`, or whatever moves).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopCommand {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub id: Option<u64>,
}

/// `heartbeat`, both ways.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Heartbeat {
    /// The sender's clock, s (the rig's is the session's time axis; the console's is
    /// informational).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_s: Option<f64>,
}

/// `armed` / `disarmed`: the rig's clock when it happened.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stamp {
    pub time_s: f64,
}

/// `accepted`: the motion `id` starts at `time_s` and should take `duration_s`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Accepted {
    pub id: u64,
    pub time_s: f64,
    pub duration_s: f64,
}

/// `samples`: a preview chunk streamed during motion `id`: sample i of every channel is at
/// `t0_s + i / rate_hz`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SamplesChunk {
    pub id: u64,
    pub t0_s: f64,
    pub rate_hz: f64,
    /// Each channel a JSON array of numbers or `{"f64le": …}` ([`super::arrays`]).
    #[serde(with = "super::arrays::channels")]
    pub channels: BTreeMap<String, Vec<f64>>,
}

/// `result` of motion `id`, ended at `time_s`: exactly one of `swing` / `throw`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionResult {
    pub id: u64,
    pub time_s: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub swing: Option<SwingResult>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub throw: Option<ThrowResult>,
}

/// What a hitter rig measured during one swing. Sample i is at `t0_s + i / rate_hz`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SwingResult {
    pub t0_s: f64,
    pub rate_hz: f64,
    /// When the ball was struck (the rig's contact detection or its commanded impact instant).
    pub impact_time_s: f64,
    #[serde(with = "super::arrays")]
    pub torque_nm: Vec<f64>,
    #[serde(with = "super::arrays")]
    pub angle_rad: Vec<f64>,
    /// Ball exit speed, when the rig has motion capture.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ball_speed_mps: Option<f64>,
}

/// What a pitcher rig measured during one throw. Sample i is at `t0_s + i / rate_hz`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThrowResult {
    pub t0_s: f64,
    pub rate_hz: f64,
    #[serde(with = "super::arrays")]
    pub torque_nm: Vec<f64>,
    #[serde(with = "super::arrays")]
    pub motor_angle_rad: Vec<f64>,
    #[serde(with = "super::arrays")]
    pub motor_speed_rad_s: Vec<f64>,
    #[serde(with = "super::arrays")]
    pub link1_angle_rad: Vec<f64>,
    #[serde(with = "super::arrays")]
    pub link2_angle_rad: Vec<f64>,
    #[serde(with = "super::arrays")]
    pub link1_rate_rad_s: Vec<f64>,
    #[serde(with = "super::arrays")]
    pub link2_rate_rad_s: Vec<f64>,
    /// When the ball left the hand; absent if it was never released.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub release_time_s: Option<f64>,
    /// Measured throw distance, when the rig measures landings.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distance_m: Option<f64>,
}

/// `error`: something was refused or went wrong; `id` when it concerns a motion.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ErrorFrame {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub id: Option<u64>,
    pub code: ErrorCode,
    pub text: String,
}

/// Why an `error` was sent.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorCode {
    /// Not JSON, or not an object with a string `type`.
    BadJson,
    /// A `type` this peer does not know.
    UnknownType,
    /// Missing, unknown or ill-typed fields, or a number that is not finite.
    BadMessage,
    /// A line longer than [`MAX_LINE_BYTES`].
    TooLong,
    /// The other side speaks another protocol version.
    Version,
    /// Missing or wrong token.
    Unauthorized,
    /// A message before `hello`, or a second `hello`.
    NotReady,
    /// A motion while disarmed.
    NotArmed,
    /// A motion while another one runs.
    Busy,
    /// A command outside the declared limits.
    OutOfLimits,
    /// The rig halted the motion itself (fault, safety stop).
    Fault,
    /// Anything else on the rig's side.
    Internal,
}

impl ErrorCode {
    /// The code as it is written on the wire (`bad_json`, `unauthorized`, …).
    pub fn name(self) -> &'static str {
        match self {
            ErrorCode::BadJson => "bad_json",
            ErrorCode::UnknownType => "unknown_type",
            ErrorCode::BadMessage => "bad_message",
            ErrorCode::TooLong => "too_long",
            ErrorCode::Version => "version",
            ErrorCode::Unauthorized => "unauthorized",
            ErrorCode::NotReady => "not_ready",
            ErrorCode::NotArmed => "not_armed",
            ErrorCode::Busy => "busy",
            ErrorCode::OutOfLimits => "out_of_limits",
            ErrorCode::Fault => "fault",
            ErrorCode::Internal => "internal",
        }
    }

    /// Every code, in the order of the docs.
    pub const ALL: [ErrorCode; 12] = [
        ErrorCode::BadJson,
        ErrorCode::UnknownType,
        ErrorCode::BadMessage,
        ErrorCode::TooLong,
        ErrorCode::Version,
        ErrorCode::Unauthorized,
        ErrorCode::NotReady,
        ErrorCode::NotArmed,
        ErrorCode::Busy,
        ErrorCode::OutOfLimits,
        ErrorCode::Fault,
        ErrorCode::Internal,
    ];
}

/// `stopped`: the motion `id` (if any was running) halted at `time_s`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stopped {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub id: Option<u64>,
    pub time_s: f64,
}

impl ToRig {
    /// The motion a message is about, if any (`swing`, `throw`, `stop` with an id).
    pub fn motion_id(&self) -> Option<u64> {
        match self {
            ToRig::Swing(s) => Some(s.id),
            ToRig::Throw(t) => Some(t.id),
            ToRig::Stop(s) => s.id,
            ToRig::Error(e) => e.id,
            _ => None,
        }
    }

    /// The `type` of the message.
    pub fn type_name(&self) -> &'static str {
        match self {
            ToRig::Hello(_) => "hello",
            ToRig::Arm(_) => "arm",
            ToRig::Disarm(_) => "disarm",
            ToRig::Swing(_) => "swing",
            ToRig::Throw(_) => "throw",
            ToRig::Stop(_) => "stop",
            ToRig::Heartbeat(_) => "heartbeat",
            ToRig::Error(_) => "error",
        }
    }

    /// Checks that do not depend on the rig's limits: finite numbers, bounded arrays.
    pub fn check(&self) -> Result<(), String> {
        match self {
            ToRig::Swing(s) => {
                finite("impact_p_m", s.impact_p_m)?;
                finite("joint_velocity_rad_s", s.joint_velocity_rad_s)?;
                seed(s.noise_seed)
            }
            ToRig::Throw(t) => {
                finite("dt_s", t.dt_s)?;
                finite("release_x_m", t.release_x_m)?;
                array("torque_nm", &t.torque_nm)?;
                if t.torque_nm.is_empty() {
                    return Err("torque_nm: expected at least one torque step".into());
                }
                seed(t.noise_seed)
            }
            ToRig::Heartbeat(h) => h.time_s.map_or(Ok(()), |t| finite("time_s", t)),
            ToRig::Hello(_)
            | ToRig::Arm(_)
            | ToRig::Disarm(_)
            | ToRig::Stop(_)
            | ToRig::Error(_) => Ok(()),
        }
    }
}

impl FromRig {
    pub fn type_name(&self) -> &'static str {
        match self {
            FromRig::Hello(_) => "hello",
            FromRig::Armed(_) => "armed",
            FromRig::Disarmed(_) => "disarmed",
            FromRig::Accepted(_) => "accepted",
            FromRig::Samples(_) => "samples",
            FromRig::Result(_) => "result",
            FromRig::Error(_) => "error",
            FromRig::Stopped(_) => "stopped",
            FromRig::Heartbeat(_) => "heartbeat",
        }
    }

    /// The motion a message is about, if any.
    pub fn motion_id(&self) -> Option<u64> {
        match self {
            FromRig::Accepted(a) => Some(a.id),
            FromRig::Samples(c) => Some(c.id),
            FromRig::Result(r) => Some(r.id),
            FromRig::Error(e) => e.id,
            FromRig::Stopped(s) => s.id,
            FromRig::Hello(_)
            | FromRig::Armed(_)
            | FromRig::Disarmed(_)
            | FromRig::Heartbeat(_) => None,
        }
    }

    /// The rig's clock carried by the message, if any.
    pub fn time_s(&self) -> Option<f64> {
        match self {
            FromRig::Hello(h) => Some(h.time_s),
            FromRig::Armed(s) | FromRig::Disarmed(s) => Some(s.time_s),
            FromRig::Accepted(a) => Some(a.time_s),
            FromRig::Result(r) => Some(r.time_s),
            FromRig::Stopped(s) => Some(s.time_s),
            FromRig::Heartbeat(h) => h.time_s,
            FromRig::Samples(_) | FromRig::Error(_) => None,
        }
    }

    /// Checks that do not depend on what was asked: finite numbers, positive rates, equal
    /// channel lengths, bounded arrays, a hello that declares what its kind needs.
    pub fn check(&self) -> Result<(), String> {
        if let Some(t) = self.time_s() {
            finite("time_s", t)?;
        }
        match self {
            FromRig::Hello(h) => check_hello(h),
            FromRig::Accepted(a) => motion_duration("duration_s", a.duration_s),
            FromRig::Samples(c) => {
                finite("t0_s", c.t0_s)?;
                positive("rate_hz", c.rate_hz)?;
                let mut len = None;
                for (name, v) in &c.channels {
                    array(name, v)?;
                    if *len.get_or_insert(v.len()) != v.len() {
                        return Err(format!(
                            "channels: `{name}` has {} samples, the others {}",
                            v.len(),
                            len.unwrap_or(0)
                        ));
                    }
                }
                Ok(())
            }
            FromRig::Result(r) => match (&r.swing, &r.throw) {
                (Some(s), None) => {
                    finite("swing.t0_s", s.t0_s)?;
                    positive("swing.rate_hz", s.rate_hz)?;
                    finite("swing.impact_time_s", s.impact_time_s)?;
                    same_len(&[
                        ("swing.torque_nm", &s.torque_nm),
                        ("swing.angle_rad", &s.angle_rad),
                    ])?;
                    if s.torque_nm.is_empty() {
                        return Err("swing: no samples".into());
                    }
                    s.ball_speed_mps
                        .map_or(Ok(()), |v| finite("swing.ball_speed_mps", v))
                }
                (None, Some(t)) => {
                    finite("throw.t0_s", t.t0_s)?;
                    positive("throw.rate_hz", t.rate_hz)?;
                    same_len(&[
                        ("throw.torque_nm", &t.torque_nm),
                        ("throw.motor_angle_rad", &t.motor_angle_rad),
                        ("throw.motor_speed_rad_s", &t.motor_speed_rad_s),
                        ("throw.link1_angle_rad", &t.link1_angle_rad),
                        ("throw.link2_angle_rad", &t.link2_angle_rad),
                        ("throw.link1_rate_rad_s", &t.link1_rate_rad_s),
                        ("throw.link2_rate_rad_s", &t.link2_rate_rad_s),
                    ])?;
                    if t.torque_nm.is_empty() {
                        return Err("throw: no samples".into());
                    }
                    if let Some(r) = t.release_time_s {
                        finite("throw.release_time_s", r)?;
                    }
                    t.distance_m
                        .map_or(Ok(()), |v| finite("throw.distance_m", v))
                }
                (Some(_), Some(_)) => Err("result: both `swing` and `throw` given".into()),
                (None, None) => Err("result: expected a `swing` or a `throw` object".into()),
            },
            FromRig::Armed(_)
            | FromRig::Disarmed(_)
            | FromRig::Error(_)
            | FromRig::Stopped(_)
            | FromRig::Heartbeat(_) => Ok(()),
        }
    }
}

fn check_hello(h: &RigHello) -> Result<(), String> {
    if h.name.trim().eq_ignore_ascii_case(RESERVED_RIG_NAME) {
        return Err(format!(
            "name: `{}` is reserved for the console's in-process rig: expected the rig's own \
             name, e.g. `KUKA-lab-3`",
            abbreviate(&h.name, 40)
        ));
    }
    positive("sensor_rate_hz", h.sensor_rate_hz)?;
    positive("heartbeat_period_s", h.heartbeat_period_s)?;
    if !(MIN_HEARTBEAT_PERIOD_S..=MAX_HEARTBEAT_PERIOD_S).contains(&h.heartbeat_period_s) {
        return Err(format!(
            "heartbeat_period_s: expected {MIN_HEARTBEAT_PERIOD_S} to {MAX_HEARTBEAT_PERIOD_S} s, \
             found {}",
            h.heartbeat_period_s
        ));
    }
    let l = &h.limits;
    let need = |name: &str, v: Option<f64>| -> Result<(), String> {
        match v {
            Some(x) => positive(&format!("limits.{name}"), x),
            None => Err(format!(
                "limits.{name}: a {} rig must declare it",
                h.kind.name()
            )),
        }
    };
    let range = |name: &str, v: Option<[f64; 2]>| -> Result<(), String> {
        match v {
            Some([a, b]) if a.is_finite() && b.is_finite() && a <= b => Ok(()),
            Some([a, b]) => Err(format!(
                "limits.{name}: expected [min, max] with min <= max, found [{a}, {b}]"
            )),
            None => Err(format!(
                "limits.{name}: a {} rig must declare it",
                h.kind.name()
            )),
        }
    };
    let required = match h.kind {
        RigKind::Hitter => {
            range("impact_p_m", l.impact_p_m)?;
            need("joint_velocity_rad_s", l.joint_velocity_rad_s)?;
            channels::HITTER_REQUIRED
        }
        RigKind::Pitcher => {
            need("torque_nm", l.torque_nm)?;
            need("torque_rate_nm_per_s", l.torque_rate_nm_per_s)?;
            need("motor_speed_rad_s", l.motor_speed_rad_s)?;
            need("throw_duration_s", l.throw_duration_s)?;
            if let Some(d) = l.throw_duration_s {
                motion_duration("limits.throw_duration_s", d)?;
            }
            range("dt_s", l.dt_s)?;
            channels::PITCHER_REQUIRED
        }
    };
    for c in required {
        if !h.measures.iter().any(|m| m == c) {
            return Err(format!(
                "measures: a {} rig must measure `{c}` (it declares {:?})",
                h.kind.name(),
                h.measures
            ));
        }
    }
    Ok(())
}

/// A swing against the rig's declared limits (the console checks before sending, the rig
/// again on receipt). The error names the value, the limit and the rig.
pub fn check_swing(hello: &RigHello, s: &SwingCommand) -> Result<(), String> {
    if hello.kind != RigKind::Hitter {
        return Err(format!(
            "rig `{}` is a {}: it does not swing a bat",
            hello.name,
            hello.kind.name()
        ));
    }
    if let Some([lo, hi]) = hello.limits.impact_p_m
        && !within_reach(&hello.limits, s.impact_p_m)
    {
        return Err(format!(
            "impact point p = {} m is outside rig `{}`'s reach [{lo}, {hi}] m",
            crate::profile::bound(s.impact_p_m),
            hello.name
        ));
    }
    if let Some(w) = hello.limits.joint_velocity_rad_s
        && s.joint_velocity_rad_s.abs() > w
    {
        return Err(format!(
            "joint velocity {} rad/s exceeds rig `{}`'s limit {w} rad/s",
            crate::profile::bound(s.joint_velocity_rad_s),
            hello.name
        ));
    }
    Ok(())
}

/// Is the impact point `p_m` inside the rig's declared reach (to [`REACH_TOLERANCE_M`])? A rig
/// that declares none reaches everywhere.
pub fn within_reach(limits: &RigLimits, p_m: f64) -> bool {
    limits
        .impact_p_m
        .is_none_or(|[lo, hi]| (lo - REACH_TOLERANCE_M..=hi + REACH_TOLERANCE_M).contains(&p_m))
}

/// A throw against the rig's declared limits (torque, torque rate, duration, step).
pub fn check_throw(hello: &RigHello, t: &ThrowCommand) -> Result<(), String> {
    if hello.kind != RigKind::Pitcher {
        return Err(format!(
            "rig `{}` is a {}: it does not throw",
            hello.name,
            hello.kind.name()
        ));
    }
    let l = &hello.limits;
    if let Some([lo, hi]) = l.dt_s
        && !(lo..=hi).contains(&t.dt_s)
    {
        return Err(format!(
            "torque step dt = {} s is outside rig `{}`'s accepted [{lo}, {hi}] s",
            t.dt_s, hello.name
        ));
    }
    let duration = t.dt_s * t.torque_nm.len() as f64;
    if let Some(d) = l.throw_duration_s
        && duration > d * (1.0 + 1e-12)
    {
        return Err(format!(
            "torque profile of {} s is longer than rig `{}`'s limit {d} s",
            crate::profile::bound(duration),
            hello.name
        ));
    }
    if let Some(m) = l.torque_nm
        && let Some((k, v)) = t
            .torque_nm
            .iter()
            .enumerate()
            .find(|(_, v)| v.abs() > m * (1.0 + 1e-12))
    {
        return Err(format!(
            "torque {v} N·m at step {k} exceeds rig `{}`'s limit {m} N·m",
            hello.name
        ));
    }
    if let Some(r) = l.torque_rate_nm_per_s
        && let Some((k, w)) = t
            .torque_nm
            .windows(2)
            .enumerate()
            .find(|(_, w)| (w[1] - w[0]).abs() / t.dt_s > r * (1.0 + 1e-9))
    {
        return Err(format!(
            "torque rate {} N·m/s between steps {k} and {} exceeds rig `{}`'s limit {r} N·m/s",
            (w[1] - w[0]).abs() / t.dt_s,
            k + 1,
            hello.name
        ));
    }
    Ok(())
}

fn finite(name: &str, v: f64) -> Result<(), String> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(format!("{name}: expected a finite number, found {v}"))
    }
}

fn positive(name: &str, v: f64) -> Result<(), String> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(format!("{name}: expected a finite number > 0, found {v}"))
    }
}

/// A motion's duration: finite, 0 to [`MAX_MOTION_DURATION_S`].
fn motion_duration(name: &str, v: f64) -> Result<(), String> {
    if (0.0..=MAX_MOTION_DURATION_S).contains(&v) {
        Ok(())
    } else {
        Err(format!(
            "{name}: expected 0 to {MAX_MOTION_DURATION_S} s (the longest motion of the \
             protocol), found {}",
            short_number(v)
        ))
    }
}

/// `v` as a person reads it: `1e300`, not three hundred digits.
fn short_number(v: f64) -> String {
    if v.abs() < 1e9 {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

fn array(name: &str, v: &[f64]) -> Result<(), String> {
    if v.len() > MAX_SAMPLES {
        return Err(format!(
            "{name}: {} values, at most {MAX_SAMPLES} accepted",
            v.len()
        ));
    }
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(format!(
            "{name}[{i}]: expected a finite number, found {}",
            v[i]
        )),
        None => Ok(()),
    }
}

fn same_len(arrays: &[(&str, &Vec<f64>)]) -> Result<(), String> {
    for (name, v) in arrays {
        array(name, v)?;
    }
    if let Some((first, v0)) = arrays.first() {
        for (name, v) in &arrays[1..] {
            if v.len() != v0.len() {
                return Err(format!(
                    "{name} has {} samples, {first} has {}",
                    v.len(),
                    v0.len()
                ));
            }
        }
    }
    Ok(())
}

fn seed(s: Option<u64>) -> Result<(), String> {
    match s {
        Some(v) if v > MAX_NOISE_SEED => Err(format!(
            "noise_seed: expected at most 2^53 - 1 = {MAX_NOISE_SEED}, found {v}"
        )),
        _ => Ok(()),
    }
}

/// One message as one line (JSON + `\n`), sample arrays as JSON numbers.
pub fn encode_line<T: Serialize>(msg: &T) -> String {
    encode_line_as(msg, super::arrays::ArrayEncoding::Json)
}

/// One message as one line, sample arrays in the given form ([`super::arrays`]).
pub fn encode_line_as<T: Serialize>(msg: &T, arrays: super::arrays::ArrayEncoding) -> String {
    super::arrays::with_encoding(arrays, || encode_line_json(msg))
}

fn encode_line_json<T: Serialize>(msg: &T) -> String {
    // serde_json cannot fail on these types (string keys, finite numbers are checked before
    // sending; a non-finite number serialises as `null` and is refused by the peer).
    let mut s = serde_json::to_string(msg).unwrap_or_else(|e| {
        format!(
            r#"{{"type":"error","code":"internal","text":{}}}"#,
            serde_json::Value::String(format!("cannot encode a message: {e}"))
        )
    });
    s.push('\n');
    s
}

/// A line that could not be taken: the error frame to answer with.
#[derive(Clone, Debug, PartialEq)]
pub struct DecodeError {
    pub code: ErrorCode,
    pub text: String,
    /// The `id` of the offending message, when it had one.
    pub id: Option<u64>,
    /// Its `type`, when it had one.
    pub message_type: Option<String>,
}

impl DecodeError {
    pub fn frame(&self) -> ErrorFrame {
        ErrorFrame {
            id: self.id,
            code: self.code,
            text: self.text.clone(),
        }
    }
}

impl std::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}: {}", self.code, self.text)
    }
}

/// Parse one line (without its `\n`) into a message of type `T` ([`ToRig`] or [`FromRig`]),
/// telling bad JSON, unknown types and bad fields apart, and running the message's own checks.
///
/// A well-formed line is parsed once, straight into `T`; only a line that fails is parsed again
/// (into a `serde_json::Value`) to say what is wrong with it. `NaN`, `Infinity` and `-Infinity`
/// (what Python's `json.dumps` writes for non-finite floats unless `allow_nan=False`) are not
/// JSON: such a line is answered `bad_message` naming the message, its `id` and the token.
pub fn decode_line<T: Message>(line: &str) -> Result<T, DecodeError> {
    let bad = |code, text: String, id, ty: Option<&str>| DecodeError {
        code,
        text,
        id,
        message_type: ty.map(str::to_string),
    };
    if line.len() > MAX_LINE_BYTES {
        return Err(bad(
            ErrorCode::TooLong,
            format!(
                "line of {} bytes, at most {MAX_LINE_BYTES} accepted",
                line.len()
            ),
            None,
            None,
        ));
    }
    let line = line.trim_end_matches('\r');
    if let Ok(TypeFirst(msg)) = serde_json::from_str::<TypeFirst<T>>(line) {
        return match msg.check_message() {
            Ok(()) => Ok(msg),
            Err(e) => {
                let id = serde_json::from_str::<serde_json::Value>(line)
                    .ok()
                    .and_then(|v| v.get("id").and_then(serde_json::Value::as_u64));
                let ty = msg.type_name();
                Err(bad(
                    ErrorCode::BadMessage,
                    format!("`{ty}`: {e}"),
                    id,
                    Some(ty),
                ))
            }
        };
    }
    let value: serde_json::Value = match serde_json::from_str(line) {
        Ok(v) => v,
        Err(e) => return Err(diagnose_not_json(line, &e)),
    };
    let id = value.get("id").and_then(serde_json::Value::as_u64);
    let Some(ty) = value
        .get("type")
        .and_then(serde_json::Value::as_str)
        .map(str::to_string)
    else {
        return Err(bad(
            ErrorCode::BadJson,
            "expected a JSON object with a string `type`".into(),
            id,
            None,
        ));
    };
    let ty = ty.as_str();
    if !T::TYPES.contains(&ty) {
        return Err(bad(
            ErrorCode::UnknownType,
            format!(
                "unknown message type `{}`: expected one of {}",
                abbreviate(ty, 40),
                T::TYPES.join(", ")
            ),
            id,
            Some(ty),
        ));
    }
    // any key order: the message from the rest of the object
    let serde_json::Value::Object(mut fields) = value else {
        unreachable!("an object: it has a `type`")
    };
    fields.remove("type");
    let rest = serde::de::value::MapDeserializer::<_, serde_json::Error>::new(fields.into_iter());
    let msg: T = T::from_tag(ty, rest)
        .map_err(|e| bad(ErrorCode::BadMessage, format!("`{ty}`: {e}"), id, Some(ty)))?;
    msg.check_message()
        .map_err(|e| bad(ErrorCode::BadMessage, format!("`{ty}`: {e}"), id, Some(ty)))?;
    Ok(msg)
}

/// Why a line is not JSON: a non-finite token (`NaN`, `Infinity`, `-Infinity`) in an otherwise
/// valid message is named with the message's type and id; anything else is `bad_json`.
fn diagnose_not_json(line: &str, e: &serde_json::Error) -> DecodeError {
    if let Some((at, token)) = non_finite_token(line) {
        let nulled = null_non_finite(line);
        let v = serde_json::from_str::<serde_json::Value>(&nulled).ok();
        let id = v
            .as_ref()
            .and_then(|v| v.get("id"))
            .and_then(serde_json::Value::as_u64);
        let ty = v
            .as_ref()
            .and_then(|v| v.get("type"))
            .and_then(serde_json::Value::as_str)
            .map(|t| abbreviate(t, 40));
        let message_type = ty.clone();
        let what = match (ty, id) {
            (Some(t), Some(i)) => format!("`{t}` (id {i}): "),
            (Some(t), None) => format!("`{t}`: "),
            _ => String::new(),
        };
        return DecodeError {
            code: if v.is_some() {
                ErrorCode::BadMessage
            } else {
                ErrorCode::BadJson
            },
            text: format!(
                "{what}`{token}` at byte {at} is not a JSON number: every number must be finite \
                 (Python: json.dumps(msg, allow_nan=False) refuses NaN and infinities before \
                 they are sent)"
            ),
            id,
            message_type,
        };
    }
    DecodeError {
        code: ErrorCode::BadJson,
        text: format!("not JSON: {e}"),
        id: None,
        message_type: None,
    }
}

/// The first `NaN`, `Infinity` or `-Infinity` outside a string: (byte offset, token).
fn non_finite_token(line: &str) -> Option<(usize, &'static str)> {
    let b = line.as_bytes();
    let mut in_string = false;
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if in_string {
            match c {
                b'\\' => i += 1,
                b'"' => in_string = false,
                _ => {}
            }
        } else {
            match c {
                b'"' => in_string = true,
                b'N' if b[i..].starts_with(b"NaN") => return Some((i, "NaN")),
                b'I' if b[i..].starts_with(b"Infinity") => return Some((i, "Infinity")),
                b'-' if b[i..].starts_with(b"-Infinity") => return Some((i, "-Infinity")),
                _ => {}
            }
        }
        i += 1;
    }
    None
}

/// The line with every non-finite token outside strings replaced by `null` (to read the type and
/// id of a message that is JSON but for them).
fn null_non_finite(line: &str) -> String {
    let mut out = String::with_capacity(line.len());
    let mut rest = line;
    while let Some((at, token)) = non_finite_token(rest) {
        out.push_str(&rest[..at]);
        out.push_str("null");
        rest = &rest[at + token.len()..];
    }
    out.push_str(rest);
    out
}

/// One line read by [`LineReader`].
#[derive(Clone, Debug, PartialEq)]
pub enum Line {
    /// A complete line, without its `\n` (and `\r`).
    Text(String),
    /// A line longer than the cap, discarded; its length in bytes.
    TooLong(usize),
    /// A line that is not UTF-8, discarded.
    NotUtf8,
}

/// Line framing on a byte stream with a length cap: a line longer than `max` bytes is skipped to
/// its `\n` without being held in memory, and reported as [`Line::TooLong`]. Both sides of the
/// protocol read with it.
pub struct LineReader<R> {
    inner: std::io::BufReader<R>,
    max: usize,
    line: Vec<u8>,
}

impl<R: std::io::Read> LineReader<R> {
    /// A reader capped at [`MAX_LINE_BYTES`].
    pub fn new(inner: R) -> Self {
        Self::with_max(inner, MAX_LINE_BYTES)
    }

    pub fn with_max(inner: R, max: usize) -> Self {
        Self {
            inner: std::io::BufReader::with_capacity(64 * 1024, inner),
            max,
            line: Vec::new(),
        }
    }

    /// The next line; `Ok(None)` at the end of the stream. A last line without `\n` counts.
    pub fn next_line(&mut self) -> std::io::Result<Option<Line>> {
        use std::io::{BufRead, Read};
        self.line.clear();
        let limit = self.max as u64 + 1;
        let n = (&mut self.inner)
            .take(limit)
            .read_until(b'\n', &mut self.line)?;
        if n == 0 {
            return Ok(None);
        }
        if self.line.last() == Some(&b'\n') {
            self.line.pop();
            if self.line.last() == Some(&b'\r') {
                self.line.pop();
            }
        } else if self.line.len() > self.max {
            // skip to the end of the line, never holding more than one buffer of it
            let mut total = self.line.len();
            self.line = Vec::new();
            loop {
                let buf = self.inner.fill_buf()?;
                if buf.is_empty() {
                    break;
                }
                match buf.iter().position(|&c| c == b'\n') {
                    Some(i) => {
                        total += i;
                        self.inner.consume(i + 1);
                        break;
                    }
                    None => {
                        let l = buf.len();
                        total += l;
                        self.inner.consume(l);
                    }
                }
            }
            return Ok(Some(Line::TooLong(total)));
        }
        let bytes = std::mem::take(&mut self.line);
        Ok(Some(match String::from_utf8(bytes) {
            Ok(s) => Line::Text(s),
            Err(_) => Line::NotUtf8,
        }))
    }
}

impl DecodeError {
    /// The error for a [`Line::TooLong`] / [`Line::NotUtf8`].
    pub fn of_line(line: &Line) -> Option<DecodeError> {
        match line {
            Line::Text(_) => None,
            Line::TooLong(n) => Some(DecodeError {
                code: ErrorCode::TooLong,
                text: format!("line of {n} bytes, at most {MAX_LINE_BYTES} accepted"),
                id: None,
                message_type: None,
            }),
            Line::NotUtf8 => Some(DecodeError {
                code: ErrorCode::BadJson,
                text: "line is not UTF-8".into(),
                id: None,
                message_type: None,
            }),
        }
    }
}

/// What [`decode_line`] needs of a direction's message type.
pub trait Message: Serialize + Sized {
    /// Every `type` of this direction.
    const TYPES: &'static [&'static str];
    fn check_message(&self) -> Result<(), String>;
    fn type_name(&self) -> &'static str;
    /// The message of type `tag` from the rest of its object (see [`TypeFirst`]).
    fn from_tag<'de, A: serde::de::MapAccess<'de>>(tag: &str, map: A) -> Result<Self, A::Error>;
}

/// The fast path of [`decode_line`]: an object whose first key is `type` (as every encoder here
/// writes it, and Python's `json.dumps` of a dict built type-first) is read in one pass straight
/// into its message's struct. serde's derived internally tagged enums first buffer the whole
/// object to find the tag anywhere in it, which costs a quarter more on a 2 MB result. Any
/// other key order is read from the parsed object, with the same result.
struct TypeFirst<T>(T);

impl<'de, T: Message> Deserialize<'de> for TypeFirst<T> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visit<T>(std::marker::PhantomData<T>);
        impl<'de, T: Message> serde::de::Visitor<'de> for Visit<T> {
            type Value = TypeFirst<T>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a JSON object whose first key is `type`")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> Result<Self::Value, A::Error> {
                match map.next_key::<std::borrow::Cow<'de, str>>()? {
                    Some(k) if k == "type" => {}
                    _ => return Err(serde::de::Error::custom("`type` is not the first key")),
                }
                let tag: std::borrow::Cow<'de, str> = map.next_value()?;
                T::from_tag(&tag, map).map(TypeFirst)
            }
        }
        d.deserialize_map(Visit(std::marker::PhantomData))
    }
}

/// `from_tag` of a direction's enum: each `type` to its variant, read from the map.
macro_rules! from_tag {
    ($enum:ident { $($tag:literal => $variant:ident),* $(,)? }) => {
        fn from_tag<'de, A: serde::de::MapAccess<'de>>(
            tag: &str,
            map: A,
        ) -> Result<Self, A::Error> {
            let rest = serde::de::value::MapAccessDeserializer::new(map);
            match tag {
                $($tag => Deserialize::deserialize(rest).map($enum::$variant),)*
                other => Err(serde::de::Error::unknown_variant(other, Self::TYPES)),
            }
        }
    };
}

impl Message for ToRig {
    const TYPES: &'static [&'static str] = &[
        "hello",
        "arm",
        "disarm",
        "swing",
        "throw",
        "stop",
        "heartbeat",
        "error",
    ];
    fn check_message(&self) -> Result<(), String> {
        self.check()
    }
    fn type_name(&self) -> &'static str {
        Self::type_name(self)
    }
    from_tag!(ToRig {
        "hello" => Hello,
        "arm" => Arm,
        "disarm" => Disarm,
        "swing" => Swing,
        "throw" => Throw,
        "stop" => Stop,
        "heartbeat" => Heartbeat,
        "error" => Error,
    });
}

impl Message for FromRig {
    const TYPES: &'static [&'static str] = &[
        "hello",
        "armed",
        "disarmed",
        "accepted",
        "samples",
        "result",
        "error",
        "stopped",
        "heartbeat",
    ];
    fn check_message(&self) -> Result<(), String> {
        self.check()
    }
    fn type_name(&self) -> &'static str {
        Self::type_name(self)
    }
    from_tag!(FromRig {
        "hello" => Hello,
        "armed" => Armed,
        "disarmed" => Disarmed,
        "accepted" => Accepted,
        "samples" => Samples,
        "result" => Result,
        "error" => Error,
        "stopped" => Stopped,
        "heartbeat" => Heartbeat,
    });
}

/// At most `max` characters of `s`, with `…` when cut (for echoing peer input in errors).
pub fn abbreviate(s: &str, max: usize) -> String {
    if s.chars().count() <= max {
        s.to_string()
    } else {
        let mut out: String = s.chars().take(max).collect();
        out.push('…');
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The one-pass reader (`type` first) reads every message exactly, and a `type` elsewhere
    /// in the object reads the same (through the parsed object).
    #[test]
    fn type_first_fast_path_agrees_with_the_derived_reader() {
        let mut channels = BTreeMap::new();
        channels.insert("torque_nm".to_string(), vec![0.1, -2.5e-7, 3.0]);
        let from = vec![
            FromRig::Samples(SamplesChunk {
                id: 3,
                t0_s: 1.25,
                rate_hz: 5000.0,
                channels,
            }),
            FromRig::Armed(Stamp { time_s: 2.0 }),
            FromRig::Stopped(Stopped {
                id: Some(4),
                time_s: 3.5,
            }),
            FromRig::Heartbeat(Heartbeat { time_s: None }),
        ];
        for m in from {
            let line = encode_line(&m);
            let fast = serde_json::from_str::<TypeFirst<FromRig>>(line.trim_end())
                .unwrap()
                .0;
            assert_eq!(fast, m);
            // the same object with `type` last reads the same (through the object)
            let mut v = serde_json::to_value(&m).unwrap();
            let ty = v.as_object_mut().unwrap().remove("type").unwrap();
            let mut text = serde_json::to_string(&v).unwrap();
            text.pop();
            let sep = if text.len() > 1 { "," } else { "" };
            let late = format!("{text}{sep}\"type\":{ty}}}");
            assert_eq!(decode_line::<FromRig>(&late).unwrap(), m, "{late}");
        }
        let late = r#"{"id":7,"impact_p_m":0.65,"joint_velocity_rad_s":1.5,"type":"swing"}"#;
        assert!(serde_json::from_str::<TypeFirst<ToRig>>(late).is_err());
        let m: ToRig = decode_line(late).unwrap();
        assert!(matches!(m, ToRig::Swing(SwingCommand { id: 7, .. })));
        // an unknown field is refused on both paths, as before
        let extra = r#"{"type":"arm","x":1}"#;
        assert!(serde_json::from_str::<TypeFirst<ToRig>>(extra).is_err());
        assert!(decode_line::<ToRig>(extra).is_err());
    }

    #[test]
    fn messages_round_trip_as_one_line_each() {
        let msgs = vec![
            ToRig::Hello(ConsoleHello {
                protocol: PROTOCOL_VERSION,
                client: "swinglab test".into(),
                token: None,
            }),
            ToRig::Arm(Empty {}),
            ToRig::Swing(SwingCommand {
                id: 7,
                impact_p_m: 0.65,
                joint_velocity_rad_s: 1.5,
                noise_seed: Some(MAX_NOISE_SEED),
            }),
            ToRig::Stop(StopCommand { id: None }),
        ];
        for m in msgs {
            let line = encode_line(&m);
            assert!(line.ends_with('\n') && !line[..line.len() - 1].contains('\n'));
            let back: ToRig = decode_line(line.trim_end()).unwrap();
            assert_eq!(back, m);
        }
        assert_eq!(encode_line(&ToRig::Arm(Empty {})), "{\"type\":\"arm\"}\n");
        for c in ErrorCode::ALL {
            assert_eq!(serde_json::to_value(c).unwrap(), c.name());
        }
    }

    #[test]
    fn bad_lines_get_the_right_error_code() {
        let code = |l: &str| decode_line::<ToRig>(l).unwrap_err().code;
        assert_eq!(code("{not json"), ErrorCode::BadJson);
        assert_eq!(code("[1,2]"), ErrorCode::BadJson);
        assert_eq!(code(r#"{"type":"dance"}"#), ErrorCode::UnknownType);
        assert_eq!(
            code(r#"{"type":"swing","id":1,"impact_p_m":0.6}"#),
            ErrorCode::BadMessage
        );
        assert_eq!(
            code(r#"{"type":"swing","id":1,"impact_p_m":0.6,"joint_velocity_rad_s":1,"x":2}"#),
            ErrorCode::BadMessage
        );
        // NaN is not JSON (Python's json.dumps writes it): named with the message and its id
        let e = decode_line::<ToRig>(
            r#"{"type":"swing","id":5,"impact_p_m":NaN,"joint_velocity_rad_s":1}"#,
        )
        .unwrap_err();
        assert_eq!((e.code, e.id), (ErrorCode::BadMessage, Some(5)));
        assert!(
            e.text.contains("`swing` (id 5)") && e.text.contains("`NaN` at byte 36"),
            "{}",
            e.text
        );
        let e = decode_line::<FromRig>(r#"{"type":"heartbeat","time_s":-Infinity}"#).unwrap_err();
        assert!(e.text.contains("`-Infinity`"), "{}", e.text);
        // inside a string it is only text
        assert_eq!(code(r#"{"type":"NaN Infinity"}"#), ErrorCode::UnknownType);
        // 1e400 overflows f64
        assert_eq!(
            code(r#"{"type":"swing","id":1,"impact_p_m":1e400,"joint_velocity_rad_s":1}"#),
            ErrorCode::BadJson
        );
        let e = decode_line::<ToRig>(
            r#"{"type":"swing","id":3,"impact_p_m":0.6,"joint_velocity_rad_s":1,"noise_seed":9007199254740992}"#,
        )
        .unwrap_err();
        assert_eq!((e.code, e.id), (ErrorCode::BadMessage, Some(3)));
    }

    #[test]
    fn byte_form_arrays_are_checked_like_numbers() {
        let nan = super::super::arrays::f64le_base64(&[1.0, f64::NAN]);
        let two = super::super::arrays::f64le_base64(&[1.0, 2.0]);
        let line = |torque: &str, angle: &str| {
            format!(
                r#"{{"type":"result","id":4,"time_s":1,"swing":{{"t0_s":0,"rate_hz":5000,"impact_time_s":0,"torque_nm":{{"f64le":"{torque}"}},"angle_rad":{angle}}}}}"#
            )
        };
        let ok = decode_line::<FromRig>(&line(&two, "[3,4]")).unwrap();
        let FromRig::Result(r) = ok else { panic!() };
        assert_eq!(r.swing.unwrap().torque_nm, [1.0, 2.0]);
        let e = decode_line::<FromRig>(&line(&nan, "[3,4]")).unwrap_err();
        assert_eq!((e.code, e.id), (ErrorCode::BadMessage, Some(4)));
        assert!(
            e.text
                .contains("swing.torque_nm[1]: expected a finite number"),
            "{}",
            e.text
        );
        let e = decode_line::<FromRig>(&line(&two, "[3]")).unwrap_err();
        assert!(e.text.contains("samples"), "{}", e.text);
        let e = decode_line::<FromRig>(&line("AAAA", "[3,4]")).unwrap_err();
        assert_eq!((e.code, e.id), (ErrorCode::BadMessage, Some(4)));
        assert!(
            e.text.contains("not a whole number of 8-byte doubles"),
            "{}",
            e.text
        );
    }

    #[test]
    fn lines_are_capped_and_framed() {
        let input: &[u8] = b"{\"type\":\"arm\"}\r\n0123456789abcdef\nshort\n\xff\xfe\nlast";
        let mut r = LineReader::with_max(input, 8);
        assert_eq!(
            r.next_line().unwrap(),
            Some(Line::TooLong(15)),
            "the 15-byte line is over the cap of 8"
        );
        assert_eq!(r.next_line().unwrap(), Some(Line::TooLong(16)));
        assert_eq!(r.next_line().unwrap(), Some(Line::Text("short".into())));
        assert_eq!(r.next_line().unwrap(), Some(Line::NotUtf8));
        assert_eq!(r.next_line().unwrap(), Some(Line::Text("last".into())));
        assert_eq!(r.next_line().unwrap(), None);
        let mut r = LineReader::new(&b"{\"type\":\"arm\"}\r\n"[..]);
        assert_eq!(
            r.next_line().unwrap(),
            Some(Line::Text("{\"type\":\"arm\"}".into()))
        );
    }

    #[test]
    fn a_well_formed_message_that_fails_its_checks_keeps_its_id() {
        let e = decode_line::<FromRig>(
            r#"{"type":"samples","id":4,"t0_s":0,"rate_hz":0,"channels":{}}"#,
        )
        .unwrap_err();
        assert_eq!((e.code, e.id), (ErrorCode::BadMessage, Some(4)));
        assert!(e.text.contains("rate_hz"), "{}", e.text);
    }

    /// A hitter rig's hello with limits, named `name`.
    fn hitter_hello(name: &str, simulated: bool) -> RigHello {
        RigHello {
            protocol: PROTOCOL_VERSION,
            name: name.into(),
            kind: RigKind::Hitter,
            simulated,
            sensor_rate_hz: 5000.0,
            limits: RigLimits {
                impact_p_m: Some([0.5, 0.8]),
                joint_velocity_rad_s: Some(3.0),
                ..RigLimits::default()
            },
            measures: vec!["torque_nm".into(), "angle_rad".into()],
            time_s: 0.0,
            heartbeat_period_s: 0.5,
        }
    }

    #[test]
    fn limits_are_checked_with_the_rig_named() {
        let hello = hitter_hello("lab", false);
        assert!(FromRig::Hello(hello.clone()).check().is_ok());
        let s = |p, w| SwingCommand {
            id: 1,
            impact_p_m: p,
            joint_velocity_rad_s: w,
            noise_seed: None,
        };
        assert!(check_swing(&hello, &s(0.6, 2.0)).is_ok());
        let e = check_swing(&hello, &s(0.9, 2.0)).unwrap_err();
        assert!(
            e.contains("0.9") && e.contains("lab") && e.contains("[0.5, 0.8]"),
            "{e}"
        );
        assert!(check_swing(&hello, &s(0.6, 3.5)).is_err());
        let mut no_angle = hello.clone();
        no_angle.measures = vec!["torque_nm".into()];
        assert!(FromRig::Hello(no_angle).check().is_err());
    }

    #[test]
    fn a_motion_longer_than_the_protocol_allows_is_refused_naming_the_value() {
        let accepted =
            |d: f64| format!(r#"{{"type":"accepted","id":3,"time_s":1.0,"duration_s":{d:e}}}"#);
        for ok in [0.0, 2.5, MAX_MOTION_DURATION_S] {
            assert!(decode_line::<FromRig>(&accepted(ok)).is_ok(), "{ok}");
        }
        for (bad, shown) in [
            (120.001, "120.001"),
            (1e6, "1000000"),
            (1e300, "1e300"),
            (-1.0, "-1"),
        ] {
            let e = decode_line::<FromRig>(&accepted(bad)).unwrap_err();
            assert_eq!((e.code, e.id), (ErrorCode::BadMessage, Some(3)));
            assert_eq!(
                e.text,
                format!(
                    "`accepted`: duration_s: expected 0 to 120 s (the longest motion of the \
                     protocol), found {shown}"
                )
            );
        }
        // a pitcher may not declare throws longer than that either
        let mut l = RigLimits {
            torque_nm: Some(5.0),
            torque_rate_nm_per_s: Some(100.0),
            motor_speed_rad_s: Some(4.0),
            throw_duration_s: Some(2.0),
            dt_s: Some([1e-3, 1e-2]),
            ..RigLimits::default()
        };
        let pitcher = |l: &RigLimits| {
            FromRig::Hello(RigHello {
                protocol: PROTOCOL_VERSION,
                name: "arm".into(),
                kind: RigKind::Pitcher,
                simulated: false,
                sensor_rate_hz: 400.0,
                limits: l.clone(),
                measures: channels::PITCHER_REQUIRED
                    .iter()
                    .map(|c| c.to_string())
                    .collect(),
                time_s: 0.0,
                heartbeat_period_s: 0.5,
            })
            .check()
        };
        assert!(pitcher(&l).is_ok());
        l.throw_duration_s = Some(3600.0);
        let e = pitcher(&l).unwrap_err();
        assert!(
            e.starts_with("limits.throw_duration_s: expected 0 to 120 s"),
            "{e}"
        );
    }

    #[test]
    fn no_network_rig_may_call_itself_simulated() {
        let hello = |name: &str| hitter_hello(name, true);
        for name in ["SIMULATED", "simulated", "Simulated", " SIMULATED\t"] {
            let e = FromRig::Hello(hello(name)).check().unwrap_err();
            assert!(
                e.contains("is reserved for the console's in-process rig"),
                "{name:?}: {e}"
            );
        }
        for name in ["sim wood-rod", "SIMULATED-2", "simulator"] {
            assert!(FromRig::Hello(hello(name)).check().is_ok(), "{name}");
        }
    }
}
