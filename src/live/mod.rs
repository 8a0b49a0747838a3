//! Live view: the session served to Foxglove over its WebSocket protocol while it runs
//! (`--live [ADDR]` on the console and `swinglab run`).
//!
//! - **The same messages as the recording**: the live server is an engine [`Subscriber`] like
//!   the MCAP recorder, and publishes what the recorder's encoder returns for each event
//!   ([`adapter::encode`], the one seam), on one channel per topic of the recording, with the
//!   recording's schemas and encodings, at the recording's log times (session time, ns). All
//!   channels are advertised when the server starts, so a viewer can subscribe to everything
//!   before the first message.
//! - **A viewer never slows the session**: the subscriber clones the event (its bulky parts are
//!   shared, not copied) into a bounded queue ([`server::EVENT_QUEUE`]) and returns; a full
//!   queue drops the event and counts it. A publisher thread encodes and hands the messages to
//!   the `foxglove` crate, whose `log` never waits for a viewer: it puts each message into the
//!   viewer's own bounded queue ([`server::VIEWER_BACKLOG`] messages), and when that queue is
//!   full (a viewer that stopped reading) it drops the viewer's oldest messages. The crate
//!   does not count those drops; [`LiveStatus::dropped`] counts the events this module
//!   dropped.
//! - **Late viewers**: the latest message of each state topic ([`adapter::STATE_TOPICS`]:
//!   the session header, the fit, the solution) is kept and sent to a viewer as it subscribes,
//!   before any later message (the delivery table is ours, under one lock).
//! - **Loopback by default** ([`DEFAULT_ADDR`]): the protocol has no authentication, so any
//!   other address needs `--live-public` and prints a warning; from another machine, tunnel
//!   it: `ssh -L 8765:localhost:8765 HOST`, then connect Foxglove to `ws://localhost:8765`.
//!
//! Shells: [`LiveArgs`] (the flags), [`start`] (or [`LiveArgs::start`]) gives the subscriber
//! ([`LivePublisher`]) and a [`LiveHandle`] for the status line ([`LiveHandle::status`]), for
//! holding a scripted session until viewers are subscribed ([`LiveHandle::wait_for_viewers`]),
//! and for the end ([`LiveHandle::finish`]).

pub mod adapter;
pub mod server;

pub use adapter::Outgoing;

use crate::session::{Event, Subscriber};
use std::net::{SocketAddr, ToSocketAddrs};
use std::sync::Arc;
use std::time::Duration;

/// Where `--live` binds without an address: loopback, on the port Foxglove's connection
/// dialog proposes (`ws://localhost:8765`).
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

/// How long `swinglab run` keeps serving after the session while viewers are connected, so
/// they receive what is still queued for them (a viewer that disconnects ends it sooner).
pub const RUN_LINGER: Duration = Duration::from_secs(10);

/// Where to serve.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LiveOptions {
    pub addr: SocketAddr,
    /// A non-loopback address was allowed explicitly (`--live-public`).
    pub public: bool,
}

/// The live server's state, for status lines.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LiveStatus {
    /// The address served (with the real port when bound to port 0).
    pub addr: SocketAddr,
    /// Viewers connected now.
    pub viewers: usize,
    /// Events dropped before publishing because the publisher fell behind.
    pub dropped: u64,
}

impl LiveStatus {
    /// `live :8765 · 1 viewer` (`· 3 dropped` when any were), the host shown when not
    /// loopback.
    pub fn label(&self) -> String {
        let place = if self.addr.ip().is_loopback() {
            format!(":{}", self.addr.port())
        } else {
            self.addr.to_string()
        };
        let mut s = format!(
            "live {place} · {} viewer{}",
            self.viewers,
            if self.viewers == 1 { "" } else { "s" }
        );
        if self.dropped > 0 {
            s.push_str(&format!(" · {} dropped", self.dropped));
        }
        s
    }

    /// `ws://HOST:PORT`, the connection string for Foxglove.
    pub fn url(&self) -> String {
        format!("ws://{}", self.addr)
    }
}

/// `--live [ADDR]` and `--live-public`, shared by the shells.
#[derive(clap::Args, Clone, Debug, Default, PartialEq, Eq)]
pub struct LiveArgs {
    /// Serve the session live to Foxglove (WebSocket, `ws://localhost:8765`): ADDR is
    /// HOST:PORT, :PORT or PORT, loopback 127.0.0.1:8765 by default (port 0: any free port).
    /// Give it after the script, or as --live=ADDR.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = DEFAULT_ADDR)]
    pub live: Option<String>,
    /// Allow --live on a non-loopback address. The protocol has no authentication: anyone
    /// who reaches the port sees the session (prefer an SSH tunnel).
    #[arg(long, requires = "live")]
    pub live_public: bool,
}

impl LiveArgs {
    /// The options, or `None` without `--live`; an error names the value and what was
    /// expected (a non-loopback address without `--live-public` is refused).
    pub fn options(&self) -> Result<Option<LiveOptions>, String> {
        let Some(a) = &self.live else {
            return Ok(None);
        };
        let addr = parse_addr(a)?;
        if !addr.ip().is_loopback() && !self.live_public {
            return Err(format!(
                "--live {a}: {} is not a loopback address, and the Foxglove WebSocket protocol \
                 has no authentication (anyone who reaches the port would see the session); \
                 serve on loopback and tunnel it (`ssh -L {p}:localhost:{p} HOST`), or add \
                 --live-public to serve on {addr} anyway",
                addr.ip(),
                p = addr.port()
            ));
        }
        Ok(Some(LiveOptions {
            addr,
            public: self.live_public,
        }))
    }

    /// Starts the server when `--live` was given, subscribes it to `engine` and reports the
    /// address (and the warning of a public address) through `say`.
    pub fn start(
        &self,
        engine: &mut crate::session::Engine,
        say: &mut dyn FnMut(&str),
    ) -> Result<Option<LiveHandle>, String> {
        let Some(opts) = self.options()? else {
            return Ok(None);
        };
        let (publisher, handle) = start(&opts)?;
        engine.subscribe(Box::new(publisher));
        for line in handle.banner() {
            say(&line);
        }
        Ok(Some(handle))
    }
}

/// Parses `HOST:PORT`, `:PORT` or `PORT` (loopback); a host name is resolved.
pub fn parse_addr(s: &str) -> Result<SocketAddr, String> {
    let t = s.trim();
    let expected = "expected HOST:PORT (e.g. 127.0.0.1:8765), :PORT or PORT";
    let port_only = t.strip_prefix(':').unwrap_or(t);
    if let Ok(port) = port_only.parse::<u16>() {
        return Ok(SocketAddr::from(([127, 0, 0, 1], port)));
    }
    if let Ok(a) = t.parse::<SocketAddr>() {
        return Ok(a);
    }
    if !t.contains(':') {
        return Err(format!("--live `{s}`: {expected}"));
    }
    match t.to_socket_addrs() {
        Ok(mut it) => it
            .next()
            .ok_or_else(|| format!("--live `{s}`: the host has no address ({expected})")),
        Err(e) => Err(format!("--live `{s}`: {e} ({expected})")),
    }
}

/// Starts a server: binds the address, advertises every topic and starts the publisher
/// thread. Give the publisher to [`crate::session::Engine::subscribe`].
pub fn start(opts: &LiveOptions) -> Result<(LivePublisher, LiveHandle), String> {
    let shared = server::start(opts)?;
    Ok((
        LivePublisher {
            shared: shared.clone(),
        },
        LiveHandle {
            shared,
            public: opts.public,
        },
    ))
}

/// The engine subscriber: queues each event for the publisher thread, never waiting.
pub struct LivePublisher {
    shared: Arc<server::Shared>,
}

impl LivePublisher {
    /// Publishes messages that do not come from an engine event (a shell without an engine),
    /// through the same queue.
    pub fn send(&self, messages: Vec<Outgoing>) {
        self.shared.offer(server::Item::Messages(messages));
    }
}

impl Subscriber for LivePublisher {
    fn on_event(&mut self, event: &Event) {
        self.shared
            .offer(server::Item::Event(Box::new(event.clone())));
    }
}

/// The shells' handle: status, waiting for viewers, the end. Cheap to clone.
#[derive(Clone)]
pub struct LiveHandle {
    shared: Arc<server::Shared>,
    public: bool,
}

impl LiveHandle {
    /// Address, viewers connected, events dropped.
    pub fn status(&self) -> LiveStatus {
        self.shared.status()
    }

    /// Called (from the server's threads) when a viewer connects or disconnects and at the
    /// first drop: the console redraws its status line.
    pub fn set_on_change(&self, f: Arc<dyn Fn() + Send + Sync>) {
        self.shared.set_on_change(f);
    }

    /// Lines for the user: where to connect, and the warning of a public address.
    pub fn banner(&self) -> Vec<String> {
        let st = self.status();
        let mut v = vec![format!(
            "live: serving {} (Foxglove: Open connection → Foxglove WebSocket)",
            st.url()
        )];
        if self.public {
            v.push(format!(
                "swinglab: warning: --live {} is not loopback: the Foxglove WebSocket protocol \
                 has no authentication, anyone who reaches port {} sees this session",
                st.addr,
                st.addr.port()
            ));
        }
        v
    }

    /// Blocks until `n` viewers are each subscribed to every topic (a scripted session
    /// waiting for its audience), or the server is finished.
    pub fn wait_for_viewers(&self, n: usize) {
        self.shared.wait_for_viewers(n);
    }

    /// Messages the encoder gave the live server so far (serialised and sent only to the
    /// topics a viewer subscribed to, and kept for the state topics).
    pub fn published(&self) -> u64 {
        self.shared.published()
    }

    /// Publishes everything queued, keeps serving while viewers are connected (at most
    /// `linger`), then stops the server. Idempotent.
    pub fn finish(&self, linger: Duration) {
        self.shared.finish(linger);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_parse_and_non_loopback_needs_the_flag() {
        assert_eq!(parse_addr("8765").unwrap().to_string(), "127.0.0.1:8765");
        assert_eq!(parse_addr(":9000").unwrap().to_string(), "127.0.0.1:9000");
        assert_eq!(parse_addr("127.0.0.1:0").unwrap().port(), 0);
        assert_eq!(parse_addr("[::1]:8765").unwrap().to_string(), "[::1]:8765");
        let e = parse_addr("script.txt").unwrap_err();
        assert!(e.contains("`script.txt`") && e.contains("HOST:PORT"), "{e}");
        let a = LiveArgs {
            live: Some("0.0.0.0:8765".into()),
            live_public: false,
        };
        let e = a.options().unwrap_err();
        assert!(
            e.contains("--live-public") && e.contains("ssh -L 8765"),
            "{e}"
        );
        let a = LiveArgs {
            live_public: true,
            ..a
        };
        assert!(a.options().unwrap().unwrap().public);
        assert_eq!(LiveArgs::default().options(), Ok(None));
    }

    #[test]
    fn status_label() {
        let s = LiveStatus {
            addr: "127.0.0.1:8765".parse().unwrap(),
            viewers: 1,
            dropped: 0,
        };
        assert_eq!(s.label(), "live :8765 · 1 viewer");
        assert_eq!(s.url(), "ws://127.0.0.1:8765");
        let s = LiveStatus {
            addr: "0.0.0.0:9000".parse().unwrap(),
            viewers: 2,
            dropped: 3,
        };
        assert_eq!(s.label(), "live 0.0.0.0:9000 · 2 viewers · 3 dropped");
    }
}
