//! `swinglab rig serve`: the simulated rig ([`SimRig`]) as its own process, speaking the rig
//! protocol over TCP: the reference implementation for labs, and the robot of the tests.
//!
//! - **Threads.** The accept loop (the caller's thread); per console a reader thread (it decodes
//!   every line, answers what is malformed, and raises the stop flag the moment a `stop`
//!   arrives) and a heartbeat thread; one rig thread for the server's life that owns the
//!   [`SimRig`] and executes requests in order through [`SimRig::handle`]. Replies are written
//!   under one lock per connection, a line at a time.
//! - **Real time.** The pacer sleeps the modelled time divided by `--speed` (1: a 3 s swing takes
//!   3 s) on a condition variable that the reader signals: a `stop` halts the motion within
//!   microseconds of its arrival (the issue asks for 100 ms). `samples` chunks are streamed as
//!   the motion runs ([`SimRig::stream_samples`]).
//! - **Time axis.** The rig's clock is the simulated rig's (it advances by each motion's modelled
//!   duration, not while idle), so a script gives the same session times here as in process.
//!   Heartbeats carry it.
//! - **One console at a time.** A second connection while one is served gets an `error` `busy`
//!   naming the console in charge, and is closed (waiting in line would leave a second operator
//!   staring at a console that says "connecting" while someone else moves the robot); it only
//!   waits [`ADMIT_WAIT_S`] for a console that is just leaving (a reconnect).
//!   A console that has not sent its `hello` within [`HELLO_TIMEOUT_S`], or falls silent for
//!   [`protocol::HEARTBEAT_TIMEOUT_PERIODS`] heartbeat periods, is dropped so it cannot hold the
//!   rig.
//! - **When a console goes** (closed, silent, dropped): the running motion halts and the rig is
//!   disarmed; the next console must `arm` again. The clock and the motion count go on.
//! - **Security.** It binds 127.0.0.1 unless told otherwise; a non-loopback address requires
//!   `--token-file`, and whenever a token is set the console's `hello` must carry it (compared in
//!   constant time): a wrong or missing token is answered `error` `unauthorized` and closed.
//! - **Checks.** Every message is decoded and checked ([`protocol::decode_line`]); the rig checks
//!   motions against its own limits again ([`SimRig::handle`]); a motion while one runs is
//!   answered `busy`.
//! - **Faults** for tests: [`super::fault`].

use super::arrays::ArrayEncoding;
use super::fault::{Action, Fault, Faults};
use super::protocol::{
    self, DecodeError, ErrorCode, ErrorFrame, FromRig, Heartbeat, Line, LineReader,
    PROTOCOL_VERSION, RigHello, ToRig,
};
use super::sim::{Pace, SimRig};
use std::io::{Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// A console must send its `hello` within this, s (as the console expects the rig's: see
/// [`super::client::HELLO_TIMEOUT_S`]); a connection that says nothing must not hold the rig.
pub const HELLO_TIMEOUT_S: f64 = 5.0;

/// Writes to a console that stopped reading give up after this, s (then the console is
/// dropped; as [`super::client::WRITE_TIMEOUT_S`]).
pub const WRITE_TIMEOUT_S: f64 = 5.0;

/// A connection arriving while a console is served waits this long for it to leave before it
/// is refused, s: a console that reconnects (`rig connect` again) closes its old connection a
/// moment before the new one arrives; 1 s covers the close handshake on any network while a
/// second operator still hears "busy" at once.
pub const ADMIT_WAIT_S: f64 = 1.0;

/// How the server is run.
#[derive(Clone)]
pub struct ServeOptions {
    /// `HOST:PORT` to listen on (`127.0.0.1:0`: an ephemeral port).
    pub listen: String,
    /// The shared secret the console's `hello` must carry.
    pub token: Option<String>,
    /// Modelled time runs this many times faster than the wall clock (> 0; `inf`: no waits).
    pub speed: f64,
    pub faults: Vec<Fault>,
    /// Where the server logs connections and motions (stderr for `rig serve`).
    pub log: Arc<dyn Fn(&str) + Send + Sync>,
    /// Sees every frame the rig sends, as it goes out (`rig serve --live` publishes them).
    pub observe: Option<Observer>,
    /// How sample arrays are written ([`super::arrays`]): bytes by default, exact and cheap to
    /// read; `json` for traffic a person reads.
    pub arrays: ArrayEncoding,
}

/// A watcher of the frames a served rig sends (with the rig's clock, s); it must not block.
pub type Observer = Arc<dyn Fn(&FromRig, f64) + Send + Sync>;

impl Default for ServeOptions {
    fn default() -> Self {
        Self {
            listen: "127.0.0.1:0".into(),
            token: None,
            speed: 1.0,
            faults: Vec::new(),
            log: Arc::new(|_: &str| {}),
            observe: None,
            arrays: ArrayEncoding::F64le,
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// The stop flag the reader raises and the pacer waits on.
#[derive(Default)]
struct StopSignal {
    raised: Mutex<bool>,
    cv: Condvar,
}

impl StopSignal {
    fn raise(&self) {
        *lock(&self.raised) = true;
        self.cv.notify_all();
    }
    fn clear(&self) {
        *lock(&self.raised) = false;
    }
    /// Sleeps `wall`; `Some(elapsed)` when the flag was (or got) raised.
    fn sleep(&self, wall: Duration) -> Option<Duration> {
        let start = Instant::now();
        let mut g = lock(&self.raised);
        loop {
            if *g {
                return Some(start.elapsed());
            }
            let e = start.elapsed();
            if e >= wall {
                return None;
            }
            g = self
                .cv
                .wait_timeout(g, wall - e)
                .map(|(g, _)| g)
                .unwrap_or_else(|p| p.into_inner().0);
        }
    }
}

struct Job {
    msg: ToRig,
    /// Where the replies go (`None`: the console is gone, e.g. the disarm after it left).
    conn: Option<Arc<Conn>>,
}

struct Shared {
    jobs: Mutex<Sender<Job>>,
    stop: StopSignal,
    /// A motion is queued or running.
    moving: AtomicBool,
    /// The rig's clock, s (f64 bits), after the last request.
    clock_bits: AtomicU64,
    heartbeat_period_s: f64,
    name: String,
    token: Option<String>,
    active: Mutex<Option<SocketAddr>>,
    active_cv: Condvar,
    log: Arc<dyn Fn(&str) + Send + Sync>,
    observe: Option<Observer>,
    arrays: ArrayEncoding,
}

impl Shared {
    fn clock_s(&self) -> f64 {
        f64::from_bits(self.clock_bits.load(Ordering::Relaxed))
    }
    fn submit(&self, job: Job) {
        let _ = lock(&self.jobs).send(job);
    }
}

/// One console's connection.
struct Conn {
    peer: SocketAddr,
    stream: TcpStream,
    writer: Mutex<TcpStream>,
    open: AtomicBool,
    greeted: AtomicBool,
    /// Our `hello` went out: from then on we beat, and the console's silence counts (it cannot
    /// beat before it knows our period, and our `hello` may be delayed by `--fault delay`).
    ready: AtomicBool,
    epoch: Instant,
    last_rx_ns: AtomicU64,
    sh: Arc<Shared>,
}

impl Conn {
    fn send(&self, f: &FromRig) {
        if let Some(o) = &self.sh.observe
            && self.open.load(Ordering::SeqCst)
        {
            o(f, self.sh.clock_s());
        }
        self.send_bytes(protocol::encode_line_as(f, self.sh.arrays).as_bytes());
    }

    fn send_bytes(&self, b: &[u8]) {
        if !self.open.load(Ordering::SeqCst) {
            return;
        }
        let mut w = lock(&self.writer);
        if let Err(e) = w.write_all(b) {
            drop(w);
            self.close(&format!("writing failed: {e}"));
        }
    }

    fn error(&self, id: Option<u64>, code: ErrorCode, text: String) {
        self.send(&FromRig::Error(ErrorFrame { id, code, text }));
    }

    /// The console is gone (closed, silent, dropped): halt what moves and disarm (queued before
    /// anything of the next console), then free the rig for the next one. Once.
    fn close(&self, why: &str) {
        if self.open.swap(false, Ordering::SeqCst) {
            let sh = &self.sh;
            (sh.log)(&format!("console {}: closed ({why})", self.peer));
            sh.stop.raise();
            sh.submit(Job {
                msg: ToRig::Disarm(protocol::Empty {}),
                conn: None,
            });
            {
                let mut active = lock(&sh.active);
                if *active == Some(self.peer) {
                    *active = None;
                }
            }
            sh.active_cv.notify_all();
            // last: the console may reconnect the moment it sees the end of the stream
            let _ = self.stream.shutdown(Shutdown::Both);
        }
    }

    fn touch(&self) {
        let ns = self.epoch.elapsed().as_nanos().min(u64::MAX as u128) as u64;
        self.last_rx_ns.store(ns, Ordering::Relaxed);
    }

    fn silent_for(&self) -> Duration {
        let last = self.epoch + Duration::from_nanos(self.last_rx_ns.load(Ordering::Relaxed));
        last.elapsed()
    }
}

struct Touch(Arc<Conn>);

impl Read for Touch {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = (&self.0.stream).read(buf)?;
        if n > 0 {
            self.0.touch();
        }
        Ok(n)
    }
}

/// A bound server, ready to [`Server::run`].
pub struct Server {
    listener: TcpListener,
    local: SocketAddr,
    shared: Arc<Shared>,
}

/// Whether every address `listen` names is a loopback address.
pub fn is_loopback(listen: &str) -> Result<bool, String> {
    let addrs: Vec<SocketAddr> = listen
        .to_socket_addrs()
        .map_err(|e| format!("--listen {listen}: expected HOST:PORT ({e})"))?
        .collect();
    if addrs.is_empty() {
        return Err(format!(
            "--listen {listen}: the name resolves to no address"
        ));
    }
    Ok(addrs.iter().all(|a| a.ip().is_loopback()))
}

impl Server {
    /// Binds `opts.listen` and starts the rig's thread. A non-loopback address without a token
    /// is refused.
    pub fn bind(mut rig: SimRig, opts: ServeOptions) -> Result<Self, String> {
        if opts.speed.is_nan() || opts.speed <= 0.0 {
            return Err(format!(
                "--speed {}: expected a number > 0 (1: real time; 100: a 3 s swing in 30 ms)",
                opts.speed
            ));
        }
        if !is_loopback(&opts.listen)? && opts.token.is_none() {
            return Err(format!(
                "--listen {}: not a loopback address: a rig reachable from the network requires \
                 --token-file FILE (a shared secret the console sends in its hello, \
                 `swinglab --rig … --token-file FILE`)",
                opts.listen
            ));
        }
        let listener = TcpListener::bind(&opts.listen)
            .map_err(|e| format!("cannot listen on {}: {e}", opts.listen))?;
        let local = listener
            .local_addr()
            .map_err(|e| format!("cannot read the bound address: {e}"))?;
        rig.stream_samples = true;
        let hello: RigHello = rig.hello();
        let (tx, rx) = channel();
        let shared = Arc::new(Shared {
            jobs: Mutex::new(tx),
            stop: StopSignal::default(),
            moving: AtomicBool::new(false),
            clock_bits: AtomicU64::new(rig.clock_s().to_bits()),
            heartbeat_period_s: hello.heartbeat_period_s,
            name: hello.name.clone(),
            token: opts.token.clone(),
            active: Mutex::new(None),
            active_cv: Condvar::new(),
            log: opts.log.clone(),
            observe: opts.observe.clone(),
            arrays: opts.arrays,
        });
        let sh = shared.clone();
        let faults = Faults::new(opts.faults.clone());
        let speed = opts.speed;
        crate::compute::spawn("rig-serve-rig", move || run_rig(rig, rx, sh, faults, speed))
            .map_err(|e| format!("cannot start the rig's thread: {e}"))?;
        Ok(Self {
            listener,
            local,
            shared,
        })
    }

    /// The address it listens on (with the chosen port for `:0`).
    pub fn local_addr(&self) -> SocketAddr {
        self.local
    }

    /// Accepts consoles until the process ends.
    pub fn run(self) -> Result<(), String> {
        for s in self.listener.incoming() {
            match s {
                Ok(stream) => self.admit(stream),
                Err(e) => {
                    (self.shared.log)(&format!("accept failed: {e}"));
                    // e.g. out of file descriptors: do not spin
                    std::thread::sleep(Duration::from_millis(50));
                }
            }
        }
        Ok(())
    }

    /// Runs the server on a thread of its own (tests, benches); returns its address.
    pub fn spawn(self) -> Result<SocketAddr, String> {
        let addr = self.local;
        std::thread::Builder::new()
            .name("rig-serve".into())
            .spawn(move || {
                let _ = self.run();
            })
            .map_err(|e| format!("cannot start the server's thread: {e}"))?;
        Ok(addr)
    }

    fn admit(&self, stream: TcpStream) {
        let sh = &self.shared;
        let peer = stream
            .peer_addr()
            .unwrap_or_else(|_| SocketAddr::from(([0, 0, 0, 0], 0)));
        let _ = stream.set_nodelay(true);
        let _ = stream.set_write_timeout(Some(Duration::from_secs_f64(WRITE_TIMEOUT_S)));
        // a console that just left may still be closing on our side: give it a moment
        let mut active = lock(&sh.active);
        let until = Instant::now() + Duration::from_secs_f64(ADMIT_WAIT_S);
        while active.is_some() {
            let left = until.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            active = sh
                .active_cv
                .wait_timeout(active, left)
                .map(|(g, _)| g)
                .unwrap_or_else(|p| p.into_inner().0);
        }
        if let Some(other) = *active {
            drop(active);
            (sh.log)(&format!(
                "console {peer}: refused, the rig is in use by {other}"
            ));
            let mut s = stream;
            let line = protocol::encode_line(&FromRig::Error(ErrorFrame {
                id: None,
                code: ErrorCode::Busy,
                text: format!(
                    "rig `{}` is in use by another console ({other}); one console at a time",
                    sh.name
                ),
            }));
            let _ = s.write_all(line.as_bytes());
            let _ = s.shutdown(Shutdown::Both);
            return;
        }
        let (writer, reader) = match (stream.try_clone(), stream.try_clone()) {
            (Ok(w), Ok(r)) => (w, r),
            _ => return,
        };
        *active = Some(peer);
        drop(active);
        (sh.log)(&format!("console {peer}: connected"));
        let conn = Arc::new(Conn {
            peer,
            stream: reader,
            writer: Mutex::new(writer),
            open: AtomicBool::new(true),
            greeted: AtomicBool::new(false),
            ready: AtomicBool::new(false),
            epoch: Instant::now(),
            last_rx_ns: AtomicU64::new(0),
            sh: sh.clone(),
        });
        drop(stream);
        let (c1, s1) = (conn.clone(), sh.clone());
        let (c2, s2) = (conn, sh.clone());
        let spawned = std::thread::Builder::new()
            .name("rig-serve-heartbeat".into())
            .spawn(move || run_heartbeat(c1, s1))
            .and_then(|_| {
                std::thread::Builder::new()
                    .name("rig-serve-read".into())
                    .spawn(move || run_reader(c2, s2))
            });
        if let Err(e) = spawned {
            (sh.log)(&format!("console {peer}: cannot start its threads: {e}"));
            *lock(&sh.active) = None;
        }
    }
}

fn run_heartbeat(conn: Arc<Conn>, sh: Arc<Shared>) {
    let period = Duration::from_secs_f64(sh.heartbeat_period_s);
    let silence = period.mul_f64(protocol::HEARTBEAT_TIMEOUT_PERIODS);
    // wake at least every 100 ms to notice a closed connection soon
    let tick = period.min(Duration::from_millis(100));
    let mut next_beat = Instant::now();
    while conn.open.load(Ordering::SeqCst) {
        std::thread::sleep(tick.min(next_beat.saturating_duration_since(Instant::now())));
        if !conn.open.load(Ordering::SeqCst) {
            break;
        }
        if !conn.greeted.load(Ordering::SeqCst) {
            if conn.epoch.elapsed().as_secs_f64() > HELLO_TIMEOUT_S {
                conn.error(
                    None,
                    ErrorCode::NotReady,
                    format!("no `hello` within {HELLO_TIMEOUT_S} s of connecting"),
                );
                conn.close("no hello");
            }
            continue;
        }
        if !conn.ready.load(Ordering::SeqCst) {
            continue;
        }
        if conn.silent_for() > silence {
            conn.close(&format!(
                "silent for {:.1} s ({} heartbeat periods)",
                silence.as_secs_f64(),
                protocol::HEARTBEAT_TIMEOUT_PERIODS
            ));
            break;
        }
        let now = Instant::now();
        if now >= next_beat {
            conn.send(&FromRig::Heartbeat(Heartbeat {
                time_s: Some(sh.clock_s()),
            }));
            next_beat = (next_beat + period).max(now);
        }
    }
}

/// Constant-time comparison of the token (no early exit on the first wrong byte).
fn token_matches(given: Option<&str>, expected: &str) -> bool {
    let Some(g) = given else { return false };
    let (a, b) = (g.as_bytes(), expected.as_bytes());
    let mut diff = a.len() ^ b.len();
    for (i, &y) in b.iter().enumerate() {
        let x = a.get(i).copied().unwrap_or(0);
        diff |= usize::from(x ^ y);
    }
    diff == 0
}

fn run_reader(conn: Arc<Conn>, sh: Arc<Shared>) {
    conn.touch();
    let mut lines = LineReader::new(Touch(conn.clone()));
    let peer = conn.peer;
    loop {
        let line = match lines.next_line() {
            Ok(Some(l)) => l,
            Ok(None) => {
                conn.close("the console closed the connection");
                break;
            }
            Err(e) => {
                conn.close(&format!("reading failed: {e}"));
                break;
            }
        };
        if !conn.open.load(Ordering::SeqCst) {
            break;
        }
        let text = match line {
            Line::Text(t) => t,
            other => {
                if let Some(e) = DecodeError::of_line(&other) {
                    conn.send(&FromRig::Error(e.frame()));
                }
                continue;
            }
        };
        let msg = match protocol::decode_line::<ToRig>(&text) {
            Ok(m) => m,
            Err(e) => {
                (sh.log)(&format!("console {peer}: refused a line: {}", e.text));
                // never answer an error with an error
                if e.message_type.as_deref() != Some("error") {
                    conn.send(&FromRig::Error(e.frame()));
                }
                continue;
            }
        };
        if !conn.greeted.load(Ordering::SeqCst) {
            match msg {
                ToRig::Hello(h) => {
                    if h.protocol != PROTOCOL_VERSION {
                        conn.error(
                            None,
                            ErrorCode::Version,
                            format!(
                                "rig `{}` speaks protocol version {PROTOCOL_VERSION}, the \
                                 console {}",
                                sh.name, h.protocol
                            ),
                        );
                        conn.close("protocol version");
                        break;
                    }
                    if let Some(t) = &sh.token
                        && !token_matches(h.token.as_deref(), t)
                    {
                        conn.error(
                            None,
                            ErrorCode::Unauthorized,
                            format!(
                                "rig `{}` requires the shared token: {} (the console sends the \
                                 content of its --token-file)",
                                sh.name,
                                if h.token.is_some() {
                                    "the token is wrong"
                                } else {
                                    "none was sent"
                                }
                            ),
                        );
                        conn.close("unauthorized: wrong or missing token");
                        break;
                    }
                    (sh.log)(&format!("console {peer}: hello from `{}`", h.client));
                    conn.greeted.store(true, Ordering::SeqCst);
                    sh.submit(Job {
                        msg: ToRig::Hello(h),
                        conn: Some(conn.clone()),
                    });
                }
                ToRig::Error(_) => {}
                other => conn.error(
                    other.motion_id(),
                    ErrorCode::NotReady,
                    format!("`{}` before `hello`", other.type_name()),
                ),
            }
            continue;
        }
        match msg {
            ToRig::Hello(_) => conn.error(
                None,
                ErrorCode::NotReady,
                "a second `hello` on this connection: ignored".into(),
            ),
            ToRig::Heartbeat(_) => {}
            ToRig::Error(e) => (sh.log)(&format!(
                "console {peer} refused a line of ours: {}: {}",
                e.code.name(),
                protocol::abbreviate(&e.text, 300)
            )),
            ToRig::Stop(_) => {
                // at once: the running motion's pacer wakes on it
                sh.stop.raise();
                sh.submit(Job {
                    msg,
                    conn: Some(conn.clone()),
                });
            }
            ToRig::Disarm(_) => {
                if sh.moving.load(Ordering::SeqCst) {
                    sh.stop.raise();
                }
                sh.submit(Job {
                    msg,
                    conn: Some(conn.clone()),
                });
            }
            ToRig::Swing(_) | ToRig::Throw(_) => {
                if sh.moving.swap(true, Ordering::SeqCst) {
                    conn.error(
                        msg.motion_id(),
                        ErrorCode::Busy,
                        format!(
                            "`{}` while another motion runs: wait for its result, or `stop` it",
                            msg.type_name()
                        ),
                    );
                } else {
                    sh.submit(Job {
                        msg,
                        conn: Some(conn.clone()),
                    });
                }
            }
            ToRig::Arm(_) => sh.submit(Job {
                msg,
                conn: Some(conn.clone()),
            }),
        }
    }
    conn.close("the reader ended");
}

fn run_rig(mut rig: SimRig, rx: Receiver<Job>, sh: Arc<Shared>, faults: Faults, speed: f64) {
    let faults = std::cell::RefCell::new(faults);
    // the last motion ended with its own `stopped`: the `stop` that halted it is answered by
    // that frame (a motion ends with exactly one of result/stopped/error), not by a second one
    let halted = std::cell::Cell::new(false);
    while let Ok(job) = rx.recv() {
        if let Some(d) = faults.borrow().delay_s()
            && job.conn.is_some()
        {
            std::thread::sleep(Duration::from_secs_f64(d));
        }
        let is_motion = matches!(job.msg, ToRig::Swing(_) | ToRig::Throw(_));
        if matches!(job.msg, ToRig::Stop(_) | ToRig::Disarm(_)) {
            sh.stop.clear();
        }
        if halted.replace(false) && matches!(job.msg, ToRig::Stop(_)) {
            continue;
        }
        let conn = job.conn.clone();
        // progress of the running motion in rig time, for the mid-motion faults
        let duration_s = std::cell::Cell::new(f64::INFINITY);
        let elapsed_s = std::cell::Cell::new(0.0);
        // the code of a motion refused by an `error` frame (for the log line)
        let refused: std::cell::Cell<Option<&'static str>> = std::cell::Cell::new(None);
        let mut out = |f: FromRig| {
            if let FromRig::Error(e) = &f
                && is_motion
            {
                refused.set(Some(e.code.name()));
            }
            if let FromRig::Accepted(a) = &f {
                duration_s.set(a.duration_s);
                elapsed_s.set(0.0);
            }
            if is_motion && matches!(f, FromRig::Stopped(_)) {
                halted.set(true);
            }
            // the motion's last frame: the rig is free before the console can hear of it
            if is_motion
                && matches!(
                    f,
                    FromRig::Result(_) | FromRig::Stopped(_) | FromRig::Error(_)
                )
            {
                sh.moving.store(false, Ordering::SeqCst);
            }
            if let (Some(o), Some(c)) = (&sh.observe, &conn)
                && c.open.load(Ordering::SeqCst)
            {
                o(&f, sh.clock_s()); // the frame as meant (before any injected fault)
            }
            let (lines, then) = faults.borrow_mut().outgoing(&f, sh.arrays);
            if let Some(c) = &conn {
                for l in &lines {
                    c.send_bytes(l);
                }
                if matches!(f, FromRig::Hello(_)) {
                    // the console's silence counts from now
                    c.touch();
                    c.ready.store(true, Ordering::SeqCst);
                }
                if let Some(Action::Drop) = then {
                    c.close("fault: drop after the result");
                }
            }
        };
        let acts_mid = faults.borrow().acts_mid_motion();
        // the motion passes its midpoint: the mid-motion faults (each fires once)
        let mid_motion = || match faults.borrow_mut().mid_motion() {
            Some(Action::Kill) => {
                (sh.log)("fault kill-mid: the rig process exits mid-motion");
                std::process::exit(137);
            }
            Some(Action::Drop) => {
                if let Some(c) = &conn {
                    c.close("fault: drop mid-motion");
                }
            }
            None => {}
        };
        // sleeps `secs` of modelled time; `Some(modelled s)` when a stop came first
        let sleep = |secs: f64| -> Option<f64> {
            let wall = if speed.is_finite() {
                Duration::from_secs_f64((secs / speed).clamp(0.0, 1e7))
            } else {
                Duration::ZERO
            };
            sh.stop
                .sleep(wall)
                .map(|after| after.as_secs_f64() * speed.min(1e12))
        };
        let mut pace = |secs: f64| -> Pace {
            let start = elapsed_s.get();
            let to_mid = 0.5 * duration_s.get() - start;
            if acts_mid && to_mid <= 0.0 {
                mid_motion();
            }
            // a step across the midpoint (it may be long: a throw's whole flight after the
            // release is one) is slept in two, the mid-motion faults in between
            let first = if acts_mid && to_mid > 0.0 && to_mid < secs {
                to_mid
            } else {
                secs
            };
            if let Some(after) = sleep(first) {
                return Pace::Stopped(after);
            }
            if first < secs {
                mid_motion();
                if let Some(after) = sleep(secs - first) {
                    return Pace::Stopped(first + after);
                }
            }
            elapsed_s.set(start + secs);
            Pace::Elapsed
        };
        let what = job.msg.type_name();
        let id = job.msg.motion_id();
        rig.handle(&job.msg, &mut out, &mut pace);
        sh.clock_bits
            .store(rig.clock_s().to_bits(), Ordering::Relaxed);
        if is_motion {
            sh.moving.store(false, Ordering::SeqCst);
            let end = match (refused.get(), halted.get()) {
                (Some(code), _) => format!("answered with error `{code}`"),
                (None, true) => "stopped".into(),
                (None, false) => "done".into(),
            };
            (sh.log)(&format!(
                "{what} {} {end}, rig clock {:.3} s",
                id.unwrap_or(0),
                rig.clock_s()
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_compare_whole() {
        assert!(token_matches(Some("s3cret"), "s3cret"));
        assert!(!token_matches(Some("s3cre"), "s3cret"));
        assert!(!token_matches(Some("s3cretX"), "s3cret"));
        assert!(!token_matches(Some("S3cret"), "s3cret"));
        assert!(!token_matches(None, "s3cret"));
    }

    #[test]
    fn only_loopback_goes_without_a_token() {
        assert!(is_loopback("127.0.0.1:0").unwrap());
        assert!(is_loopback("[::1]:0").unwrap());
        assert!(!is_loopback("0.0.0.0:0").unwrap());
        let profile =
            crate::bat::BatProfile::load(&crate::profile::resolve("wood-rod", "bats")).unwrap();
        let rig = SimRig::hitter(&profile, crate::rig::sim::SimTiming::default()).unwrap();
        let e = Server::bind(
            rig,
            ServeOptions {
                listen: "0.0.0.0:0".into(),
                ..ServeOptions::default()
            },
        )
        .err()
        .unwrap();
        assert!(e.contains("--token-file") && e.contains("0.0.0.0:0"), "{e}");
    }
}
