//! The server half: the `foxglove` crate's WebSocket server, one channel per topic, the
//! publisher thread between the engine and the crate, and the subscription table.

use super::adapter::{self, ChannelSpec, Outgoing};
use super::{LiveOptions, LiveStatus};
use crate::session::Event;
use foxglove::websocket::{ChannelView, Client, ClientId, ServerListener};
use foxglove::{ChannelId, Context, PartialMetadata, RawChannel, Schema, SinkId};
use foxglove::{WebSocketServer, WebSocketServerHandle};
use std::collections::{HashMap, HashSet};
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long stopping the server waits for the viewers' close frames to go out (a viewer that
/// stopped reading is not waited for longer).
const CLOSE_WAIT: Duration = Duration::from_secs(1);

/// Events queued between the engine and the publisher thread. The publisher never waits for a
/// viewer (see the module docs), so this only fills if it falls behind on CPU; 1024 events are
/// several seconds of the densest stream the engine emits (optimiser iterations, ≈150 per
/// second in a solve of the paper's Table 2 setting, or a batch of simulated hits).
pub const EVENT_QUEUE: usize = 1024;

/// Messages the crate buffers per viewer before it drops the oldest
/// (`WebSocketServer::message_backlog_size`, 1024 by default): sized for bursts, about ten
/// hits of per-sample messages (≈1,600 a hit at the default 4 kHz sensor rate), so a viewer
/// that keeps up on average loses nothing to a hit's burst.
pub const VIEWER_BACKLOG: usize = 16_384;

pub(super) enum Item {
    Event(Box<Event>),
    Messages(Vec<Outgoing>),
    Stop,
}

#[derive(Default)]
struct Table {
    /// One channel per topic, in the topic table's order.
    channels: Vec<(&'static str, Arc<RawChannel>)>,
    /// Latest message of each state topic: (log time, JSON bytes).
    latest: HashMap<&'static str, (u64, Arc<[u8]>)>,
    /// The profile the latest states belong to.
    profile: Option<String>,
    /// Who receives each channel (kept by the listener: the delivery decision is ours, under
    /// this table's lock, so a new subscriber gets the latest state exactly once before any
    /// later message).
    subscribers: HashMap<ChannelId, Vec<SinkId>>,
    /// Channels each viewer is subscribed to.
    per_viewer: HashMap<ClientId, HashSet<ChannelId>>,
    closed: bool,
}

impl Table {
    fn channel(&self, topic: &str) -> Option<&Arc<RawChannel>> {
        self.channels
            .iter()
            .find(|(t, _)| *t == topic)
            .map(|(_, c)| c)
    }
    fn by_id(&self, id: ChannelId) -> Option<(&'static str, &Arc<RawChannel>)> {
        self.channels
            .iter()
            .find(|(_, c)| c.id() == id)
            .map(|(t, c)| (*t, c))
    }
    fn complete_viewers(&self) -> usize {
        self.per_viewer
            .values()
            .filter(|s| s.len() == self.channels.len())
            .count()
    }
}

type OnChange = Arc<dyn Fn() + Send + Sync>;

pub(super) struct Shared {
    /// The crate's context of our channels and the server's viewers (the server and the
    /// channels only hold weak references to it).
    _context: Arc<Context>,
    addr: Mutex<SocketAddr>,
    table: Mutex<Table>,
    /// Notified whenever subscriptions or connections change.
    changed: Condvar,
    dropped: AtomicU64,
    published: AtomicU64,
    closed: AtomicBool,
    on_change: Mutex<Option<OnChange>>,
    server: Mutex<Option<WebSocketServerHandle>>,
    tx: SyncSender<Item>,
    thread: Mutex<Option<JoinHandle<()>>>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Shared {
    fn notify(&self) {
        self.changed.notify_all();
        let f = lock(&self.on_change).clone();
        if let Some(f) = f {
            f();
        }
    }

    pub(super) fn status(&self) -> LiveStatus {
        LiveStatus {
            addr: *lock(&self.addr),
            viewers: lock(&self.server).as_ref().map_or(0, |s| s.client_count()),
            dropped: self.dropped.load(Ordering::Relaxed),
        }
    }

    pub(super) fn published(&self) -> u64 {
        self.published.load(Ordering::Relaxed)
    }

    pub(super) fn set_on_change(&self, f: OnChange) {
        *lock(&self.on_change) = Some(f);
    }

    /// Queues an item without ever blocking; a full queue drops it and counts it.
    pub(super) fn offer(&self, item: Item) {
        if self.closed.load(Ordering::Relaxed) {
            return;
        }
        match self.tx.try_send(item) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => {
                if self.dropped.fetch_add(1, Ordering::Relaxed) == 0 {
                    self.notify();
                }
            }
            Err(TrySendError::Disconnected(_)) => {}
        }
    }

    pub(super) fn wait_for_viewers(&self, n: usize) {
        let mut t = lock(&self.table);
        while t.complete_viewers() < n && !t.closed {
            t = self.changed.wait(t).unwrap_or_else(|e| e.into_inner());
        }
    }

    /// Drains the queue, then serves the connected viewers up to `linger` (until they
    /// disconnect), then stops the server. Idempotent.
    pub(super) fn finish(&self, linger: Duration) {
        if !self.closed.swap(true, Ordering::SeqCst) {
            // the publisher drains everything queued before this, then exits
            let _ = self.tx.send(Item::Stop);
        }
        if let Some(t) = lock(&self.thread).take() {
            let _ = t.join();
        }
        let deadline = Instant::now() + linger;
        let mut t = lock(&self.table);
        while self.status().viewers > 0 {
            let now = Instant::now();
            if now >= deadline {
                break;
            }
            // re-checked on every change and at least every 100 ms (a disconnect notifies)
            let wait = (deadline - now).min(Duration::from_millis(100));
            t = self
                .changed
                .wait_timeout(t, wait)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
        t.closed = true;
        drop(t);
        self.changed.notify_all();
        if let Some(s) = lock(&self.server).take() {
            // The viewers get their close frame (a normal closure, not 1006) within
            // CLOSE_WAIT; a viewer that stopped reading could hold a graceful close forever,
            // so its task is not waited for longer (it ends with the process).
            let handle = s.stop();
            let (done_tx, done_rx) = std::sync::mpsc::channel();
            let waiter = std::thread::spawn(move || {
                handle.wait_blocking();
                let _ = done_tx.send(());
            });
            if done_rx.recv_timeout(CLOSE_WAIT).is_ok() {
                let _ = waiter.join();
            }
        }
    }

    /// Publishes one event's messages: serialised outside the lock (only those someone
    /// receives: a subscribed topic or a state topic), delivered under one lock (so a viewer
    /// subscribing meanwhile gets the latest state before any later message).
    fn publish(&self, ms: Vec<Outgoing>) {
        let wanted: HashSet<&'static str> = {
            let t = lock(&self.table);
            t.channels
                .iter()
                .filter(|(topic, c)| {
                    adapter::STATE_TOPICS.contains(topic)
                        || t.subscribers.get(&c.id()).is_some_and(|s| !s.is_empty())
                })
                .map(|(topic, _)| *topic)
                .collect()
        };
        let n = ms.len() as u64;
        let ready: Vec<(Outgoing, Arc<[u8]>)> = ms
            .into_iter()
            .filter(|m| wanted.contains(m.topic))
            .filter_map(|m| {
                let b = adapter::bytes_of(&m)?;
                Some((m, b.into()))
            })
            .collect();
        // counted whether or not anyone was watching
        self.published.fetch_add(n, Ordering::Relaxed);
        if ready.is_empty() {
            return;
        }
        let mut t = lock(&self.table);
        for (m, bytes) in ready {
            let Some(channel) = t.channel(m.topic).cloned() else {
                continue;
            };
            if adapter::STATE_TOPICS.contains(&m.topic) {
                t.latest.insert(m.topic, (m.log_time_ns, bytes.clone()));
            }
            if let Some(sinks) = t.subscribers.get(&channel.id()) {
                let meta = PartialMetadata::with_log_time(m.log_time_ns);
                for s in sinks {
                    channel.log_with_meta_to_sink(&bytes, meta, Some(*s));
                }
            }
        }
    }

    fn on_event(&self, ev: &Event) {
        {
            let mut t = lock(&self.table);
            if let Some(p) = adapter::profile_of(ev)
                && t.profile.as_ref() != Some(&p)
            {
                t.latest.clear();
                t.profile = Some(p);
            }
            for topic in adapter::forgotten_by(ev) {
                t.latest.remove(topic);
            }
        }
        self.publish(adapter::encode(ev));
    }
}

fn publisher(shared: Arc<Shared>, rx: Receiver<Item>) {
    for item in rx {
        match item {
            Item::Event(ev) => shared.on_event(&ev),
            Item::Messages(ms) => shared.publish(ms),
            Item::Stop => return,
        }
    }
}

/// The crate's callbacks: keep the subscription table, send the latest states to a new
/// subscriber, wake whoever shows the viewer count.
struct Listener(std::sync::Weak<Shared>);

impl ServerListener for Listener {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        let (Some(shared), Some(sink)) = (self.0.upgrade(), client.sink_id()) else {
            return;
        };
        {
            let mut t = lock(&shared.table);
            let id = channel.id();
            let Some((topic, ch)) = t.by_id(id).map(|(t, c)| (t, c.clone())) else {
                return;
            };
            let subs = t.subscribers.entry(id).or_default();
            if !subs.contains(&sink) {
                subs.push(sink);
            }
            t.per_viewer.entry(client.id()).or_default().insert(id);
            if let Some((time, bytes)) = t.latest.get(topic) {
                ch.log_with_meta_to_sink(bytes, PartialMetadata::with_log_time(*time), Some(sink));
            }
        }
        shared.changed.notify_all();
    }

    fn on_unsubscribe(&self, client: Client, channel: ChannelView) {
        let Some(shared) = self.0.upgrade() else {
            return;
        };
        {
            let mut t = lock(&shared.table);
            let id = channel.id();
            if let Some(sink) = client.sink_id()
                && let Some(subs) = t.subscribers.get_mut(&id)
            {
                subs.retain(|s| *s != sink);
            }
            if let Some(set) = t.per_viewer.get_mut(&client.id()) {
                set.remove(&id);
                if set.is_empty() {
                    t.per_viewer.remove(&client.id());
                }
            }
        }
        shared.changed.notify_all();
    }

    fn on_client_connect(&self) {
        if let Some(s) = self.0.upgrade() {
            s.notify();
        }
    }

    fn on_client_disconnect(&self) {
        if let Some(s) = self.0.upgrade() {
            s.notify();
        }
    }
}

fn build_channel(ctx: &Arc<Context>, spec: ChannelSpec) -> Result<Arc<RawChannel>, String> {
    ctx.channel_builder(spec.topic)
        .message_encoding(spec.message_encoding)
        .schema(Schema::new(
            spec.schema_name,
            spec.schema_encoding,
            spec.schema,
        ))
        .build_raw()
        .map_err(|e| format!("cannot create the live channel {}: {e}", spec.topic))
}

/// Binds the server, creates every channel and starts the publisher thread.
pub(super) fn start(opts: &LiveOptions) -> Result<Arc<Shared>, String> {
    let ctx = Context::new();
    let channels = adapter::channels()
        .into_iter()
        .map(|spec| Ok((spec.topic, build_channel(&ctx, spec)?)))
        .collect::<Result<Vec<_>, String>>()?;
    let (tx, rx) = sync_channel(EVENT_QUEUE);
    let shared = Arc::new(Shared {
        _context: ctx.clone(),
        addr: Mutex::new(opts.addr),
        table: Mutex::new(Table {
            channels,
            ..Table::default()
        }),
        changed: Condvar::new(),
        dropped: AtomicU64::new(0),
        published: AtomicU64::new(0),
        closed: AtomicBool::new(false),
        on_change: Mutex::new(None),
        server: Mutex::new(None),
        tx,
        thread: Mutex::new(None),
    });
    let server = WebSocketServer::new()
        .name(format!("swinglab {}", env!("CARGO_PKG_VERSION")))
        .bind(opts.addr.ip().to_string(), opts.addr.port())
        .message_backlog_size(VIEWER_BACKLOG)
        .listener(Arc::new(Listener(Arc::downgrade(&shared))))
        .context(&ctx)
        .start_blocking()
        .map_err(|e| bind_error(opts.addr, &e))?;
    // the port the system chose for `:0`
    lock(&shared.addr).set_port(server.port());
    *lock(&shared.server) = Some(server);
    let s2 = shared.clone();
    let t = std::thread::Builder::new()
        .name("live-publisher".into())
        .spawn(move || publisher(s2, rx))
        .map_err(|e| format!("cannot start the live publisher thread: {e}"))?;
    *lock(&shared.thread) = Some(t);
    Ok(shared)
}

fn bind_error(addr: SocketAddr, e: &foxglove::FoxgloveError) -> String {
    format!(
        "cannot serve --live on {addr}: {e} (is another swinglab --live running? choose \
         another port, e.g. --live {}:{})",
        addr.ip(),
        addr.port().wrapping_add(1)
    )
}
