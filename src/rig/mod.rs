//! The robot as a replaceable part: the session engine drives a **rig** through one seam,
//! [`RigLink`], whatever is behind it.
//!
//! ```text
//! Engine ──ToRig──▶ RigLink::send ─┬─ SimLink: a thread running SimRig (our models, in process)
//!    ▲                             └─ network client ── TCP, docs/rig-protocol.md ── any rig
//!    └──── RigEvent (FromRig frames, or Lost) ◀── RigSink (the engine's inbox + waker)
//! ```
//!
//! - [`protocol`]: the messages, their checks and line framing: the single definition of the
//!   protocol, used by every side.
//! - [`sim`]: the simulated rig (the hitter's modal bat model, the pitcher's arm), executing the
//!   protocol's requests with a modelled clock; the same code runs in process ([`link::SimLink`])
//!   and behind `swinglab rig serve`.
//! - [`link`]: the in-process link.
//!
//! Everything above the rig (features, fit, controller, optimiser, recording, views) is the same
//! code for every rig: the engine only ever sees protocol messages.

pub mod link;
pub mod protocol;
pub mod sim;

pub use protocol::{FromRig, RigHello, RigKind, ToRig};

use std::sync::Arc;

/// What a link tells the engine.
#[allow(clippy::large_enum_variant)] // a few per motion: not worth a box
#[derive(Clone, Debug, PartialEq)]
pub enum RigEvent {
    /// A message from the rig (already checked by [`protocol::decode_line`] / the sim).
    Frame(FromRig),
    /// The link is gone: connection refused or closed, heartbeat timeout, protocol violation.
    Lost(String),
}

/// Where a link delivers its events (the engine's inbox; it also wakes the shell).
pub type RigSink = Arc<dyn Fn(RigEvent) + Send + Sync>;

/// One rig, as the engine drives it.
pub trait RigLink: Send {
    /// Sends one message. Never blocks for long: a network link queues it for its writer.
    fn send(&mut self, msg: ToRig) -> Result<(), String>;
    /// Where the rig is (`in process`, `tcp://127.0.0.1:7070`).
    fn address(&self) -> String;
    /// Closes the link; no events follow.
    fn close(&mut self);
}
