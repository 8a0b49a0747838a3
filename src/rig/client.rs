//! The network rig: a [`RigLink`] over TCP that speaks the rig protocol
//! (`docs/rig-protocol.md`, [`super::protocol`]) to any rig: `swinglab rig serve`, the Python
//! example `examples/toy_rig.py`, or a lab's own driver.
//!
//! - **Never blocks the caller.** [`NetLink::connect`] returns at once; one thread (`rig-net-io`)
//!   resolves the address, connects, then reads; a writer thread (`rig-net-write`) sends the
//!   queued lines; a watchdog thread (`rig-net-watch`) sends heartbeats and enforces every
//!   timeout below. [`RigLink::send`] only checks the message and queues it; a `stop` jumps the
//!   queue (it goes out right after the line being written, if any).
//! - **The first exchange.** The console's `hello` (protocol version, client name, the token from
//!   `--token-file`) is the first line; the rig must answer its `hello` (or an `error`, which is
//!   final: wrong token, another version, busy) within [`HELLO_TIMEOUT_S`]. A refused `hello`
//!   (a missing field, the reserved name `SIMULATED`) or a line that is not the protocol before
//!   it (the peer is a web server, or the wrong port) ends the link at once, with the reason.
//! - **Every frame is checked** by [`protocol::decode_line`] before the engine sees it. A line
//!   the console cannot take (bad JSON, unknown type, a non-finite number, a line over
//!   [`protocol::MAX_LINE_BYTES`], not UTF-8) is answered with an `error` frame (never for a
//!   refused `error`: no ping-pong) and reported as [`RigEvent::Refused`]; the link goes on.
//!   When the refused line was the running motion's `accepted` or `result`, that motion cannot
//!   complete and the engine ends it. Nothing a peer sends can panic this module.
//! - **Every wait has a timeout**, and a missed one is [`RigEvent::Lost`] with the reason:
//!
//! | wait | timeout | why this value |
//! |---|---|---|
//! | TCP connect | [`CONNECT_TIMEOUT_S`] = 5 s | Linux retransmits a lost SYN after 1 s and 3 s: 5 s covers two retries on a congested lab network; a rig that is up answers a connect in milliseconds |
//! | the rig's `hello` | [`HELLO_TIMEOUT_S`] = 5 s | the rig answers from its own state, no motion involved; silence means the port is not a rig |
//! | `armed` / `disarmed` | [`ARM_TIMEOUT_S`] = 10 s | enabling drives (releasing brakes, closing the servo loops) takes 1–3 s on industrial arms; 10 s leaves room without hiding a hung driver |
//! | `accepted` after `swing`/`throw` | [`ACCEPT_TIMEOUT_S`] = 5 s | the rig checks and plans the motion before it starts; planning a few-second motion is well under a second |
//! | `result`/`stopped`/`error` after `accepted` | `duration_s` + max([`MOTION_GRACE_MIN_S`] = 2 s, [`MOTION_GRACE_FRACTION`] = 25 % of it), at most 150 s | the rig declared the duration itself; the grace absorbs its estimate being off and the transfer of a large result; an `accepted` beyond [`protocol::MAX_MOTION_DURATION_S`] = 120 s is refused (and the wait capped there), so no rig holds the console longer |
//! | `stopped` after `stop` | [`STOP_TIMEOUT_S`] = 1 s | a controlled stop (IEC 60204-1 category 1) of a light arm takes a few hundred ms; a rig that does not confirm within 1 s must be treated as out of control |
//! | silence from the rig | [`protocol::HEARTBEAT_TIMEOUT_PERIODS`] = 4 × the rig's `heartbeat_period_s` | any bytes count (a long result line keeps the link alive while it arrives); 4 periods tolerate a lost heartbeat or two |
//! | a blocked write | [`WRITE_TIMEOUT_S`] = 5 s | a peer that stops reading fills the socket buffers; 5 s is longer than any result takes on a LAN |
//! | flushing at close | [`CLOSE_FLUSH_TIMEOUT_S`] = 0.5 s | `close` lets the writer send what is queued (a final `stop`) but never holds the console for longer |
//!
//! DNS resolution (for a host name rather than an address) has no timeout of ours: the system
//! resolver's own (a few seconds per attempt) applies.
//! - **Time**: frames pass unchanged; the engine maps the rig's clock onto the session axis. The
//!   console's heartbeats carry its own clock (seconds since the link started), informational.

use super::protocol::{
    self, ConsoleHello, DecodeError, ErrorCode, ErrorFrame, FromRig, Heartbeat, Line, LineReader,
    PROTOCOL_VERSION, RigHello, ToRig,
};
use super::{RigEvent, RigLink, RigSink};
use std::collections::VecDeque;
use std::io::{Read, Write};
use std::net::{Shutdown, TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// See the module docs for every timeout and why it has its value.
pub const CONNECT_TIMEOUT_S: f64 = 5.0;
pub const HELLO_TIMEOUT_S: f64 = 5.0;
pub const ARM_TIMEOUT_S: f64 = 10.0;
pub const ACCEPT_TIMEOUT_S: f64 = 5.0;
pub const MOTION_GRACE_MIN_S: f64 = 2.0;
pub const MOTION_GRACE_FRACTION: f64 = 0.25;
pub const STOP_TIMEOUT_S: f64 = 1.0;
pub const WRITE_TIMEOUT_S: f64 = 5.0;
pub const CLOSE_FLUSH_TIMEOUT_S: f64 = 0.5;

/// Refused lines reported (to the engine, and answered to the rig) per connection; a rig that
/// sends garbage in a loop must not flood the console's log.
pub const REFUSALS_REPORTED: usize = 20;

fn secs(s: f64) -> Duration {
    Duration::from_secs_f64(s)
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // a panic in another holder cannot leave these small states inconsistent
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// `tcp://HOST:PORT` → `HOST:PORT` (IPv6 as `tcp://[::1]:7070`).
pub fn parse_address(address: &str) -> Result<String, String> {
    let rest = address.strip_prefix("tcp://").ok_or_else(|| {
        format!("expected a rig address tcp://HOST:PORT, found `{address}` (no tcp://)")
    })?;
    let rest = rest.trim_end_matches('/');
    let (host, port) = rest.rsplit_once(':').ok_or_else(|| {
        format!("expected a rig address tcp://HOST:PORT, found `{address}` (no port)")
    })?;
    if host.is_empty() {
        return Err(format!(
            "expected a rig address tcp://HOST:PORT, found `{address}` (no host)"
        ));
    }
    match port.parse::<u16>() {
        Ok(p) if p > 0 => Ok(rest.to_string()),
        _ => Err(format!(
            "expected a rig address tcp://HOST:PORT with a port 1 to 65535, found `{address}`"
        )),
    }
}

/// The shared token of a `--token-file`: its content without surrounding whitespace.
pub fn read_token(path: &std::path::Path) -> Result<String, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read the token file {}: {e}", path.display()))?;
    let t = text.trim();
    if t.is_empty() {
        return Err(format!(
            "token file {}: expected a shared secret, found an empty file",
            path.display()
        ));
    }
    if t.chars().any(char::is_control) {
        return Err(format!(
            "token file {}: expected one line of text, found control characters or several lines",
            path.display()
        ));
    }
    Ok(t.to_string())
}

/// The engine's [`crate::session::Connector`] for network rigs, with the token to send.
pub fn connector(token: Option<String>) -> crate::session::Connector {
    Box::new(move |address: &str, sink: RigSink| {
        NetLink::connect(address, token.clone(), sink).map(|l| Box::new(l) as Box<dyn RigLink>)
    })
}

struct OutQueue {
    lines: VecDeque<String>,
    /// The console's hello is still in the queue (a `stop` goes right after it).
    hello_queued: bool,
    closing: bool,
    writer_started: bool,
    writer_done: bool,
}

struct MotionWatch {
    id: u64,
    what: &'static str,
    deadline: Instant,
    accepted: bool,
}

#[derive(Default)]
struct Watch {
    hello_deadline: Option<Instant>,
    period: Option<Duration>,
    next_heartbeat: Option<Instant>,
    motion: Option<MotionWatch>,
    stop_deadline: Option<Instant>,
    /// `arm`/`disarm` sent, waiting for `armed`/`disarmed`.
    arm: Option<(Instant, &'static str)>,
    /// The last `error` the rig sent (quoted when a wait times out).
    last_error: Option<String>,
    done: bool,
}

struct Shared {
    address: String,
    sink: RigSink,
    /// False after `close` or loss: no event follows.
    alive: Mutex<bool>,
    out: Mutex<OutQueue>,
    out_cv: Condvar,
    watch: Mutex<Watch>,
    watch_cv: Condvar,
    stream: Mutex<Option<TcpStream>>,
    epoch: Instant,
    last_rx_ns: AtomicU64,
    hello: Mutex<Option<RigHello>>,
    refusals: AtomicUsize,
}

impl Shared {
    fn is_alive(&self) -> bool {
        *lock(&self.alive)
    }

    /// Delivers an event unless the link is closed or lost.
    fn deliver(&self, ev: RigEvent) {
        let alive = lock(&self.alive);
        if *alive {
            (self.sink)(ev);
        }
    }

    /// The link is gone: one `Lost`, then silence; the socket is shut down.
    fn lose(&self, why: String) {
        {
            let mut alive = lock(&self.alive);
            if *alive {
                *alive = false;
                (self.sink)(RigEvent::Lost(why));
            }
        }
        self.shutdown(Shutdown::Both);
    }

    fn shutdown(&self, how: Shutdown) {
        if let Some(s) = lock(&self.stream).as_ref() {
            let _ = s.shutdown(how);
        }
        lock(&self.out).closing = true;
        self.out_cv.notify_all();
        lock(&self.watch).done = true;
        self.watch_cv.notify_all();
    }

    fn enqueue(&self, line: String, urgent: bool) {
        let mut q = lock(&self.out);
        if urgent {
            let at = usize::from(q.hello_queued).min(q.lines.len());
            q.lines.insert(at, line);
        } else {
            q.lines.push_back(line);
        }
        drop(q);
        self.out_cv.notify_all();
    }

    /// The rig's name once greeted, else its address.
    fn who(&self) -> String {
        match lock(&self.hello).as_ref() {
            Some(h) => format!("rig `{}`", h.name),
            None => format!("the rig at {}", self.address),
        }
    }

    fn touch(&self) {
        let ns = self.epoch.elapsed().as_nanos().min(u64::MAX as u128) as u64;
        self.last_rx_ns.store(ns, Ordering::Relaxed);
    }

    fn last_rx(&self) -> Instant {
        self.epoch + Duration::from_nanos(self.last_rx_ns.load(Ordering::Relaxed))
    }

    fn greeted(&self) -> bool {
        lock(&self.hello).is_some()
    }

    fn on_line(&self, line: &str) {
        match protocol::decode_line::<FromRig>(line) {
            Ok(f) => self.on_frame(f),
            Err(e) if !self.greeted() => {
                // another version's hello may well not decode as ours: say the version
                let version = serde_json::from_str::<serde_json::Value>(line)
                    .ok()
                    .and_then(|v| v.get("protocol").and_then(serde_json::Value::as_u64))
                    .filter(|&v| v != u64::from(PROTOCOL_VERSION));
                if let (Some(v), Some("hello")) = (version, e.message_type.as_deref()) {
                    return self.lose(format!(
                        "the rig at {} speaks protocol version {v}, this console version \
                         {PROTOCOL_VERSION}",
                        self.address
                    ));
                }
                let sent = format!("`{}`", printable(&protocol::abbreviate(line.trim(), 80)));
                self.refuse_before_hello(&e, &sent)
            }
            Err(e) => self.refuse(e),
        }
    }

    /// A line the console cannot take before the rig's `hello`: the connection is over at once.
    /// A refused `hello` (a missing field, a reserved name) is the rig's mistake, said as such;
    /// anything else means the peer does not speak the protocol (a web server, a database, the
    /// wrong port): waiting for a `hello` after it, or warning about each of its lines, helps no
    /// one. `sent` says what it sent (the line, abbreviated).
    fn refuse_before_hello(&self, e: &DecodeError, sent: &str) {
        if e.message_type.as_deref() == Some("hello") {
            let why = e.text.strip_prefix("`hello`: ").unwrap_or(&e.text);
            return self.lose(format!(
                "the `hello` of the rig at {} is refused ({}): {} (docs/rig-protocol.md §2)",
                self.address,
                e.code.name(),
                protocol::abbreviate(why, 300)
            ));
        }
        self.lose(format!(
            "the peer at {} does not speak the rig protocol: expected a rig `hello` \
             (docs/rig-protocol.md §2), it sent first {sent} ({}): check the address and port",
            self.address,
            e.code.name()
        ));
    }

    fn on_frame(&self, f: FromRig) {
        let greeted = lock(&self.hello).is_some();
        if !greeted {
            match f {
                FromRig::Hello(h) => {
                    if h.protocol != PROTOCOL_VERSION {
                        return self.lose(format!(
                            "rig `{}` at {} speaks protocol version {}, this console version \
                             {PROTOCOL_VERSION}",
                            h.name, self.address, h.protocol
                        ));
                    }
                    {
                        let mut w = lock(&self.watch);
                        w.hello_deadline = None;
                        w.period = Some(secs(h.heartbeat_period_s));
                        w.next_heartbeat = Some(Instant::now());
                    }
                    self.watch_cv.notify_all();
                    *lock(&self.hello) = Some(h.clone());
                    self.deliver(RigEvent::Frame(FromRig::Hello(h)));
                }
                FromRig::Error(e) => self.lose(format!(
                    "the rig at {} refused the connection: {}: {}",
                    self.address,
                    e.code.name(),
                    protocol::abbreviate(&e.text, 300)
                )),
                // a rig may beat before it greets
                FromRig::Heartbeat(_) => {}
                other => self.deliver(RigEvent::Refused {
                    id: None,
                    text: format!("`{}` before the rig's `hello`: ignored", other.type_name()),
                }),
            }
            return;
        }
        {
            let mut w = lock(&self.watch);
            let watched = w.motion.as_ref().map(|m| m.id);
            match &f {
                FromRig::Hello(_) => {
                    drop(w);
                    return self.refuse(DecodeError {
                        code: ErrorCode::NotReady,
                        text: "a second `hello` from the rig: ignored".into(),
                        id: None,
                        message_type: Some("hello".into()),
                    });
                }
                FromRig::Accepted(a) if Some(a.id) == watched => {
                    // decode_line refused a duration outside 0..=MAX_MOTION_DURATION_S; the cap
                    // holds whatever reaches here, so no rig can make the console wait longer
                    let max = protocol::MAX_MOTION_DURATION_S;
                    // (not `clamp`: a NaN must become the cap, not a panic in `secs`)
                    let duration = if a.duration_s <= max {
                        a.duration_s.max(0.0)
                    } else {
                        max
                    };
                    if let Some(m) = w.motion.as_mut() {
                        m.accepted = true;
                        m.deadline = Instant::now() + secs(duration + motion_grace_s(duration));
                    }
                }
                FromRig::Result(r) if Some(r.id) == watched => w.motion = None,
                FromRig::Stopped(s) => {
                    w.stop_deadline = None;
                    if s.id.is_some() && s.id == watched {
                        w.motion = None;
                    }
                }
                FromRig::Error(e) => {
                    if watched.is_some() && (e.id.is_none() || e.id == watched) {
                        w.motion = None;
                    }
                    w.last_error = Some(format!(
                        "{}: {}",
                        e.code.name(),
                        protocol::abbreviate(&e.text, 200)
                    ));
                }
                FromRig::Armed(_) => w.arm = None,
                FromRig::Disarmed(_) => {
                    w.arm = None;
                    w.motion = None;
                }
                _ => {}
            }
        }
        self.watch_cv.notify_all();
        self.deliver(RigEvent::Frame(f));
    }

    /// A line the console cannot take: answer the rig, tell the engine (both rate-limited).
    fn refuse(&self, e: DecodeError) {
        let n = self.refusals.fetch_add(1, Ordering::Relaxed);
        let ty = e.message_type.as_deref();
        if n < REFUSALS_REPORTED && ty != Some("error") {
            let line = error_line(ErrorFrame {
                id: e.id,
                code: e.code,
                text: format!("the console refused a line: {}", e.text),
            });
            self.enqueue(line, false);
        }
        // the running motion's accepted or result: that motion cannot complete
        let fatal = {
            let mut w = lock(&self.watch);
            match w.motion.as_ref() {
                Some(m) if e.id == Some(m.id) && matches!(ty, Some("accepted" | "result")) => {
                    let id = m.id;
                    w.motion = None;
                    Some(id)
                }
                _ => None,
            }
        };
        // "an `accepted`", "a `result`"
        let article = |t: &str| {
            if t.starts_with(['a', 'e', 'i', 'o', 'u']) {
                "an"
            } else {
                "a"
            }
        };
        let what = match (ty, e.id) {
            (Some(t), Some(i)) => format!("{} `{t}` (id {i})", article(t)),
            (Some(t), None) => format!("{} `{t}`", article(t)),
            _ => "a line".into(),
        };
        if fatal.is_some() || n < REFUSALS_REPORTED {
            self.deliver(RigEvent::Refused {
                id: fatal,
                text: format!(
                    "refused {what} from the rig ({}): {}",
                    e.code.name(),
                    protocol::abbreviate(&e.text, 300)
                ),
            });
        } else if n == REFUSALS_REPORTED {
            self.deliver(RigEvent::Refused {
                id: None,
                text: format!(
                    "{REFUSALS_REPORTED} lines refused: further refused lines are not reported"
                ),
            });
        }
    }
}

/// The grace after a motion's announced duration before the console gives up on its end, s.
pub fn motion_grace_s(duration_s: f64) -> f64 {
    MOTION_GRACE_MIN_S.max(MOTION_GRACE_FRACTION * duration_s)
}

/// A peer's text with control characters (a terminal's escape sequences) written as escapes.
fn printable(s: &str) -> String {
    s.chars()
        .flat_map(|c| {
            let e: Vec<char> = if c.is_control() {
                c.escape_default().collect()
            } else {
                vec![c]
            };
            e
        })
        .collect()
}

/// An `error` frame as the console sends it.
fn error_line(frame: ErrorFrame) -> String {
    protocol::encode_line(&ToRig::Error(frame))
}

/// Marks the link alive whenever bytes arrive (a long line keeps it alive while it comes).
struct Touch {
    inner: TcpStream,
    shared: Arc<Shared>,
}

impl Read for Touch {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        if n > 0 {
            self.shared.touch();
        }
        Ok(n)
    }
}

/// A network rig. See the module docs.
pub struct NetLink {
    shared: Arc<Shared>,
    closed: bool,
}

impl NetLink {
    /// Starts connecting to `address` (`tcp://HOST:PORT`) and returns at once: the rig's
    /// `hello`, or the failure, arrives through `sink`. Errs only on a malformed address or
    /// when no thread can be started.
    pub fn connect(address: &str, token: Option<String>, sink: RigSink) -> Result<Self, String> {
        let hostport = parse_address(address)?;
        let hello = protocol::encode_line(&ToRig::Hello(ConsoleHello {
            protocol: PROTOCOL_VERSION,
            client: format!("swinglab {}", env!("CARGO_PKG_VERSION")),
            token,
        }));
        let shared = Arc::new(Shared {
            address: address.to_string(),
            sink,
            alive: Mutex::new(true),
            out: Mutex::new(OutQueue {
                lines: VecDeque::from([hello]),
                hello_queued: true,
                closing: false,
                writer_started: false,
                writer_done: false,
            }),
            out_cv: Condvar::new(),
            watch: Mutex::new(Watch::default()),
            watch_cv: Condvar::new(),
            stream: Mutex::new(None),
            epoch: Instant::now(),
            last_rx_ns: AtomicU64::new(0),
            hello: Mutex::new(None),
            refusals: AtomicUsize::new(0),
        });
        let sh = shared.clone();
        std::thread::Builder::new()
            .name("rig-net-io".into())
            .spawn(move || run_io(sh, hostport))
            .map_err(|e| format!("cannot start the rig link's thread: {e}"))?;
        let sh = shared.clone();
        std::thread::Builder::new()
            .name("rig-net-watch".into())
            .spawn(move || run_watch(sh))
            .map_err(|e| format!("cannot start the rig link's watchdog: {e}"))?;
        Ok(Self {
            shared,
            closed: false,
        })
    }

    /// The rig's `hello`, once it came.
    pub fn hello(&self) -> Option<RigHello> {
        lock(&self.shared.hello).clone()
    }
}

fn run_io(sh: Arc<Shared>, hostport: String) {
    let addrs: Vec<_> = match hostport.to_socket_addrs() {
        Ok(a) => a.collect(),
        Err(e) => return sh.lose(format!("cannot resolve {}: {e}", sh.address)),
    };
    if addrs.is_empty() {
        return sh.lose(format!("cannot resolve {}: no address", sh.address));
    }
    let mut failures = Vec::new();
    let mut stream = None;
    for a in &addrs {
        if !sh.is_alive() {
            return;
        }
        match TcpStream::connect_timeout(a, secs(CONNECT_TIMEOUT_S)) {
            Ok(s) => {
                stream = Some(s);
                break;
            }
            Err(e) => failures.push(format!("{a}: {e}")),
        }
    }
    let Some(stream) = stream else {
        return sh.lose(format!(
            "cannot connect to {} ({}; is `swinglab rig serve` or the rig's driver running?)",
            sh.address,
            failures.join("; ")
        ));
    };
    let _ = stream.set_nodelay(true);
    let _ = stream.set_write_timeout(Some(secs(WRITE_TIMEOUT_S)));
    let (reader, writer) = match (stream.try_clone(), stream.try_clone()) {
        (Ok(r), Ok(w)) => (r, w),
        (Err(e), _) | (_, Err(e)) => {
            return sh.lose(format!("cannot use the connection to {}: {e}", sh.address));
        }
    };
    {
        let mut g = lock(&sh.stream);
        if !sh.is_alive() {
            let _ = stream.shutdown(Shutdown::Both);
            return;
        }
        *g = Some(stream);
    }
    sh.touch();
    lock(&sh.watch).hello_deadline = Some(Instant::now() + secs(HELLO_TIMEOUT_S));
    sh.watch_cv.notify_all();
    lock(&sh.out).writer_started = true;
    let shw = sh.clone();
    if let Err(e) = std::thread::Builder::new()
        .name("rig-net-write".into())
        .spawn(move || run_writer(shw, writer))
    {
        return sh.lose(format!("cannot start the rig link's writer: {e}"));
    }
    let mut lines = LineReader::new(Touch {
        inner: reader,
        shared: sh.clone(),
    });
    loop {
        let next = lines.next_line();
        if !sh.is_alive() {
            // closed by us: drain until the rig closes too, or the read timeout of `close`
            return;
        }
        match next {
            Ok(Some(Line::Text(t))) => sh.on_line(&t),
            Ok(Some(other)) => {
                if let Some(e) = DecodeError::of_line(&other) {
                    if sh.greeted() {
                        sh.refuse(e);
                    } else {
                        let sent = match other {
                            Line::TooLong(n) => format!("a line of {n} bytes"),
                            _ => "a line that is not UTF-8".into(),
                        };
                        sh.refuse_before_hello(&e, &sent);
                    }
                }
            }
            Ok(None) => return sh.lose(format!("{} closed the connection", sh.who())),
            Err(e) => return sh.lose(format!("reading from {} failed: {e}", sh.who())),
        }
    }
}

fn run_writer(sh: Arc<Shared>, mut stream: TcpStream) {
    loop {
        let line = {
            let mut q = lock(&sh.out);
            loop {
                if let Some(l) = q.lines.pop_front() {
                    q.hello_queued = false;
                    break Some(l);
                }
                if q.closing {
                    break None;
                }
                q = sh.out_cv.wait(q).unwrap_or_else(|p| p.into_inner());
            }
        };
        let Some(line) = line else { break };
        if let Err(e) = stream.write_all(line.as_bytes()) {
            sh.lose(format!("writing to {} failed: {e}", sh.who()));
            break;
        }
    }
    // everything queued is out: end our direction (the rig sees the end of the stream)
    let _ = stream.shutdown(Shutdown::Write);
    lock(&sh.out).writer_done = true;
    sh.out_cv.notify_all();
}

fn run_watch(sh: Arc<Shared>) {
    let mut w = lock(&sh.watch);
    loop {
        if w.done {
            return;
        }
        let now = Instant::now();
        if let (Some(p), Some(next)) = (w.period, w.next_heartbeat)
            && now >= next
        {
            let hb = ToRig::Heartbeat(Heartbeat {
                time_s: Some(sh.epoch.elapsed().as_secs_f64()),
            });
            sh.enqueue(protocol::encode_line(&hb), false);
            w.next_heartbeat = Some((next + p).max(now));
        }
        let who = sh.who();
        let mut wake = now + secs(1.0);
        let mut check = |deadline: Option<Instant>, why: &dyn Fn() -> String| match deadline {
            Some(d) if now >= d => Some(why()),
            Some(d) => {
                wake = wake.min(d);
                None
            }
            None => None,
        };
        let last_error = w
            .last_error
            .as_ref()
            .map(|e| format!(" (its last error: {e})"))
            .unwrap_or_default();
        let silence = w.period.map(|p| {
            (
                p,
                sh.last_rx() + p.mul_f64(protocol::HEARTBEAT_TIMEOUT_PERIODS),
            )
        });
        let failed = check(w.hello_deadline, &|| {
            format!(
                "no `hello` from {} within {HELLO_TIMEOUT_S} s of connecting (is it a rig \
                 speaking docs/rig-protocol.md?)",
                sh.address
            )
        })
        .or_else(|| {
            check(silence.map(|s| s.1), &|| {
                let p = silence.map_or(0.0, |s| s.0.as_secs_f64());
                format!(
                    "no message from {who} for {:.1} s ({} heartbeat periods of {p} s)",
                    p * protocol::HEARTBEAT_TIMEOUT_PERIODS,
                    protocol::HEARTBEAT_TIMEOUT_PERIODS
                )
            })
        })
        .or_else(|| {
            let m = w.motion.as_ref();
            check(m.map(|m| m.deadline), &|| match m {
                Some(m) if m.accepted => format!(
                    "{who} accepted {} {} but sent no `result`, `stopped` or `error` within its \
                     duration and the grace{last_error}",
                    m.what, m.id
                ),
                Some(m) => format!(
                    "{who} did not accept {} {} within {ACCEPT_TIMEOUT_S} s{last_error}",
                    m.what, m.id
                ),
                None => String::new(),
            })
        })
        .or_else(|| {
            check(w.stop_deadline, &|| {
                format!(
                    "{who} did not confirm the `stop` within {STOP_TIMEOUT_S} s: check the robot \
                     (use its emergency stop)"
                )
            })
        })
        .or_else(|| {
            let a = w.arm;
            check(a.map(|a| a.0), &|| {
                format!(
                    "{who} did not answer `{}` within {ARM_TIMEOUT_S} s{last_error}",
                    a.map_or("arm", |a| a.1)
                )
            })
        });
        if let Some(why) = failed {
            drop(w);
            sh.lose(why);
            return;
        }
        if let Some(n) = w.next_heartbeat {
            wake = wake.min(n);
        }
        let timeout = wake.saturating_duration_since(Instant::now());
        w = sh
            .watch_cv
            .wait_timeout(w, timeout)
            .map(|(g, _)| g)
            .unwrap_or_else(|p| p.into_inner().0);
    }
}

impl RigLink for NetLink {
    fn send(&mut self, msg: ToRig) -> Result<(), String> {
        let sh = &self.shared;
        if self.closed || !sh.is_alive() {
            return Err(format!("the link to {} is closed", sh.address));
        }
        msg.check()
            .map_err(|e| format!("`{}`: {e}", msg.type_name()))?;
        let hello = lock(&sh.hello).clone();
        match (&msg, &hello) {
            (ToRig::Swing(s), Some(h)) => protocol::check_swing(h, s)?,
            (ToRig::Throw(t), Some(h)) => protocol::check_throw(h, t)?,
            (ToRig::Swing(_) | ToRig::Throw(_), None) => {
                return Err(format!("{} has not greeted yet", sh.who()));
            }
            _ => {}
        }
        let line = protocol::encode_line(&msg);
        if line.len() > protocol::MAX_LINE_BYTES {
            return Err(format!(
                "`{}` of {} bytes is longer than a protocol line ({} bytes)",
                msg.type_name(),
                line.len(),
                protocol::MAX_LINE_BYTES
            ));
        }
        let now = Instant::now();
        {
            let mut w = lock(&sh.watch);
            match &msg {
                ToRig::Swing(s) => {
                    w.motion = Some(MotionWatch {
                        id: s.id,
                        what: "swing",
                        deadline: now + secs(ACCEPT_TIMEOUT_S),
                        accepted: false,
                    })
                }
                ToRig::Throw(t) => {
                    w.motion = Some(MotionWatch {
                        id: t.id,
                        what: "throw",
                        deadline: now + secs(ACCEPT_TIMEOUT_S),
                        accepted: false,
                    })
                }
                ToRig::Arm(_) => w.arm = Some((now + secs(ARM_TIMEOUT_S), "arm")),
                ToRig::Disarm(_) => w.arm = Some((now + secs(ARM_TIMEOUT_S), "disarm")),
                // a rig that has not greeted runs nothing of ours: no confirmation to wait for
                ToRig::Stop(_) if hello.is_some() && w.stop_deadline.is_none() => {
                    w.stop_deadline = Some(now + secs(STOP_TIMEOUT_S))
                }
                _ => {}
            }
        }
        sh.watch_cv.notify_all();
        sh.enqueue(line, matches!(msg, ToRig::Stop(_)));
        Ok(())
    }

    fn address(&self) -> String {
        self.shared.address.clone()
    }

    fn close(&mut self) {
        if self.closed {
            return;
        }
        self.closed = true;
        let sh = &self.shared;
        *lock(&sh.alive) = false;
        lock(&sh.watch).done = true;
        sh.watch_cv.notify_all();
        // let the writer send what is queued (a last `stop`), for a bounded time
        let deadline = Instant::now() + secs(CLOSE_FLUSH_TIMEOUT_S);
        {
            let mut q = lock(&sh.out);
            q.closing = true;
            sh.out_cv.notify_all();
            while q.writer_started && !q.writer_done {
                let left = deadline.saturating_duration_since(Instant::now());
                if left.is_zero() {
                    break;
                }
                q = sh
                    .out_cv
                    .wait_timeout(q, left)
                    .map(|(g, _)| g)
                    .unwrap_or_else(|p| p.into_inner().0);
            }
        }
        // the reader drains until the rig closes its side, for at most the flush time
        if let Some(s) = lock(&sh.stream).as_ref() {
            let _ = s.shutdown(Shutdown::Write);
            let _ = s.set_read_timeout(Some(secs(CLOSE_FLUSH_TIMEOUT_S)));
        }
    }
}

impl Drop for NetLink {
    fn drop(&mut self) {
        self.close();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_are_checked() {
        assert_eq!(
            parse_address("tcp://127.0.0.1:7070").unwrap(),
            "127.0.0.1:7070"
        );
        assert_eq!(parse_address("tcp://[::1]:7070").unwrap(), "[::1]:7070");
        assert_eq!(parse_address("tcp://rig.lab:80/").unwrap(), "rig.lab:80");
        for bad in [
            "127.0.0.1:7070",
            "tcp://127.0.0.1",
            "tcp://:7070",
            "tcp://h:0",
            "tcp://h:70000",
        ] {
            assert!(parse_address(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_refused_connection_is_lost_with_the_address() {
        // a port nobody listens on: bind, read the port, close
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let (tx, rx) = std::sync::mpsc::channel();
        let tx = Mutex::new(tx);
        let sink: RigSink = Arc::new(move |e| {
            let _ = lock(&tx).send(e);
        });
        let addr = format!("tcp://127.0.0.1:{port}");
        let _link = NetLink::connect(&addr, None, sink).unwrap();
        match rx.recv_timeout(Duration::from_secs(10)).unwrap() {
            RigEvent::Lost(why) => assert!(
                why.contains("cannot connect") && why.contains(&addr),
                "{why}"
            ),
            other => panic!("expected Lost, got {other:?}"),
        }
    }
}
