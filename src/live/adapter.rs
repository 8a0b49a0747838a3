//! The one seam between the live server and the session's encoder: what an event publishes,
//! and how each topic is described to a viewer. Nothing here decides a message's content or
//! time; it forwards what the recorder's encoder returns, so the live view and the recording
//! cannot differ.

use crate::record::topics::{self, MESSAGE_ENCODING, SCHEMA_ENCODING};
use crate::session::{Event, EventKind};

/// One message to publish, exactly as the recorder writes it (the encoder's type).
pub use crate::session::encode::Outgoing;

/// Everything `event` publishes, in the recorder's order: the session's one encoder
/// ([`crate::session::encode::encode`]), which the MCAP recorder calls too.
pub fn encode(event: &Event) -> Vec<Outgoing> {
    crate::session::encode::encode(event)
}

/// The bytes of a message as the recorder writes them (compact JSON), or `None` when the
/// recorder would refuse it (not valid for its topic, [`topics::check`]): a viewer gets exactly
/// the messages the recording holds.
pub fn bytes_of(m: &Outgoing) -> Option<Vec<u8>> {
    topics::check(m.topic, &m.payload).ok()?;
    serde_json::to_vec(&m.payload).ok()
}

/// How a topic is advertised: the recording's channel and schema, field for field.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelSpec {
    pub topic: &'static str,
    /// The channel's message encoding (`json`).
    pub message_encoding: &'static str,
    pub schema_name: String,
    /// The schema's encoding (`jsonschema`).
    pub schema_encoding: &'static str,
    /// The schema, as the recording stores it (serialised JSON Schema).
    pub schema: Vec<u8>,
}

/// Every topic the recorder can write, in the order of the topic table.
pub fn channels() -> Vec<ChannelSpec> {
    topics::TOPICS
        .iter()
        .filter_map(|t| {
            let schema = topics::schema_for(t.name)?;
            Some(ChannelSpec {
                topic: t.name,
                message_encoding: MESSAGE_ENCODING,
                schema_name: topics::schema_name(t.name),
                schema_encoding: SCHEMA_ENCODING,
                schema: serde_json::to_vec(&schema).ok()?,
            })
        })
        .collect()
}

/// Topics that hold the session's current state rather than a stream of happenings: a viewer
/// that subscribes mid-session gets the latest message of each at once (the session header,
/// the fit, the solution and the 3D scene of the latest solution or throw).
pub const STATE_TOPICS: &[&str] = &[
    "/session",
    "/hitter/fit",
    "/pitcher/trajectory",
    "/pitcher/margins",
    "/pitcher/scene",
];

/// The profile an event selects (`Session`: kind and path), if any: when it changes, the
/// latest states of the previous profile are no longer the session's.
pub fn profile_of(event: &Event) -> Option<String> {
    match &event.kind {
        EventKind::Session {
            experiment, path, ..
        } => Some(format!("{}:{path}", experiment.kind_name())),
        _ => None,
    }
}

/// State topics whose latest message an event makes obsolete (`reset` forgets the fit).
pub fn forgotten_by(event: &Event) -> &'static [&'static str] {
    match &event.kind {
        EventKind::Reset => &["/hitter/fit"],
        _ => &[],
    }
}
