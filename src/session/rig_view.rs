//! The rig as the shells see it: which rig, its state, the motion in progress.

use crate::rig::protocol::{RigHello, SamplesChunk};
use std::sync::Arc;

/// Which rig the session drives.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RigMode {
    /// Our models, in process (the default).
    Simulated,
    /// A network rig at this address.
    Network(String),
    /// None (after `rig disconnect`): motions are refused.
    Disconnected,
}

/// The rig's state, as the status line shows it.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RigStatus {
    /// No rig (no profile yet, or disconnected).
    None,
    /// Connecting, waiting for the rig's `hello`.
    Connecting,
    /// Greeted, waiting for `armed` (after the hello, or a `rig arm`).
    Arming,
    /// Waiting for `disarmed` after a `rig disarm`.
    Disarming,
    /// Greeted, disarmed.
    Disarmed,
    /// Ready to move.
    Armed,
    /// A motion runs.
    Moving,
    /// The link is gone (the reason).
    Lost(String),
}

impl RigStatus {
    pub fn label(&self) -> &str {
        match self {
            RigStatus::None => "no rig",
            RigStatus::Connecting => "connecting",
            RigStatus::Arming => "arming",
            RigStatus::Disarming => "disarming",
            RigStatus::Disarmed => "disarmed",
            RigStatus::Armed => "armed",
            RigStatus::Moving => "moving",
            RigStatus::Lost(_) => "lost",
        }
    }
}

/// A motion in progress.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionView {
    pub id: u64,
    /// `swing` or `throw`.
    pub what: &'static str,
    /// Position in its batch (1-based) and the batch size (`None`: `auto`, until the stop rule).
    pub index: usize,
    pub total: Option<usize>,
    /// The rig's `accepted`: when it started (session ns) and how long it should take.
    pub start_ns: Option<u64>,
    pub expected_duration_s: Option<f64>,
    /// Preview chunks streamed so far.
    pub samples: Vec<Arc<SamplesChunk>>,
}

/// The rig as the shells draw it.
#[derive(Clone, Debug, PartialEq)]
pub struct RigView {
    pub mode: RigMode,
    pub status: RigStatus,
    /// The rig's `hello` (name, kind, limits, what it measures).
    pub hello: Option<RigHello>,
    pub motion: Option<MotionView>,
}

impl RigView {
    /// `SIMULATED`, or the rig's name (or address while connecting).
    pub fn name(&self) -> String {
        match (&self.mode, &self.hello) {
            (RigMode::Simulated, _) => "SIMULATED".into(),
            (_, Some(h)) => h.name.clone(),
            (RigMode::Network(a), None) => a.clone(),
            (RigMode::Disconnected, None) => "no rig".into(),
        }
    }
}
