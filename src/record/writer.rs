//! The session recorder: JSON messages on the topics of [`super::topics`] into an MCAP file.
//!
//! # The file
//! - zstd-compressed chunks by default ([`Compression`]; lz4 and uncompressed on request),
//!   compressed on the calling thread (no compression threads): the output is a deterministic
//!   function of the messages written.
//! - A channel and its `jsonschema` schema are registered the first time a topic is written.
//! - `publish_time = log_time`; sequence numbers count per topic from 0.
//! - [`Recorder::flush`] closes the current chunk (its compressed frame is complete, its header
//!   patched) and flushes the file: after it returns, a killed process keeps everything written
//!   so far (TRAPS.md: an open chunk is unreadable).
//! - [`Recorder::finish`] writes the summary; dropping a `Recorder` finishes it too (also while
//!   unwinding a panic), but `process::exit`, abort and SIGKILL skip that.
//!
//! # Creating the file: never overwrite, never share
//! - [`Recorder::create`] creates `path` exclusively (`create_new`): an existing file is
//!   refused with [`RecordError::Exists`], so two sessions never write one file.
//!   [`Recorder::create_with`] with [`RecordOptions::overwrite`] replaces it (`--overwrite`).
//! - [`Recorder::create_in`] picks a default name that cannot collide:
//!   `<dir>/<UTC time to the millisecond>-<profile>.mcap`, e.g.
//!   `logs/2026-12-16T05-31-07.123Z-wood-rod.mcap`, and if that exists (another session in the
//!   same millisecond) `…-wood-rod-2.mcap`, `-3`, …, each tried with `create_new`, so the
//!   name is claimed atomically by the file system. The time fields are separated by `-`, not
//!   `:`: Windows (NTFS, FAT) forbids `:` in names, macOS Finder shows it as `/`, and `scp`,
//!   `rsync` and `tar` read `host:path` in an argument as a remote host; the dash keeps the
//!   ISO 8601 order, so names sort by time.
//! - The parent directory is created if missing; a parent that is a file is reported as such.
//!
//! # Failures: fail fast, report once
//! The first I/O error (e.g. ENOSPC, "No space left on device") is returned once as
//! [`RecordError::Write`] with the operating system's own message. From then on the file is
//! never touched again: every call returns [`RecordError::Stopped`] (which names that first
//! cause) without writing, [`Recorder::failure`] gives the cause, and neither `finish` nor the
//! drop writes a summary. Everything flushed before the failure stays readable (`review`,
//! `recover`). The caller should report the first error and stop recording.
//!
//! # The API the session recorder calls
//! ```text
//! Recorder::create(path) -> Result<Recorder, RecordError>                  // exclusive
//! Recorder::create_with(path, &RecordOptions { overwrite, compression }) -> Result<..>
//! Recorder::create_in(logs_dir, profile_name, SystemTime, &RecordOptions) -> Result<..>
//! rec.write(topic, log_time_ns, &serde_json::Value) -> Result<(), RecordError>
//! rec.attach(name, media_type, &[u8]) -> Result<(), RecordError>  // profile: application/toml
//! rec.metadata(name, BTreeMap<String, String>) -> Result<(), RecordError>
//! rec.flush() -> Result<(), RecordError>        // after every hit, at the end of a solve
//! rec.flush_if_older(1_000_000_000) -> Result<bool, RecordError>  // after each iteration
//! rec.finish() -> Result<PathBuf, RecordError>
//! rec.failure() -> Option<&str>                 // the first error's cause, once failed
//! ```

use super::RecordError;
use super::topics;
use mcap::records::{MessageHeader, Metadata};
use serde_json::Value;
use std::collections::{BTreeMap, HashMap};
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::SystemTime;

/// Name of the MCAP metadata record that repeats the `/session` message.
pub const SESSION_METADATA_NAME: &str = "swinglab.session";

/// How many names `create_in` tries (`-2` … `-N`) before giving up.
const MAX_NAME_ATTEMPTS: u32 = 10_000;

/// Library string of the MCAP header: identifies files written by this tool.
pub fn library_id() -> String {
    format!(
        "swinglab/{} ({})",
        env!("CARGO_PKG_VERSION"),
        mcap::LIBRARY_IDENTIFIER
    )
}

/// Chunk compression.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Compression {
    /// zstd at its default level (3): 2–3× smaller JSON chunks, the MCAP tools' default.
    #[default]
    Zstd,
    Lz4,
    None,
}

impl Compression {
    fn mcap(self) -> Option<mcap::Compression> {
        match self {
            Compression::Zstd => Some(mcap::Compression::Zstd),
            Compression::Lz4 => Some(mcap::Compression::Lz4),
            Compression::None => None,
        }
    }
}

/// Options of [`Recorder::create_with`] and [`Recorder::create_in`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RecordOptions {
    /// Replace an existing file (`--overwrite`). Default: refuse it. `create_in` never
    /// overwrites (it picks another name).
    pub overwrite: bool,
    pub compression: Compression,
}

/// The write options every swinglab recording uses (also used by `recover`).
pub(crate) fn write_options(compression: Compression) -> mcap::WriteOptions {
    mcap::WriteOptions::new()
        .compression(compression.mcap())
        // Compress on the calling thread: deterministic output, no threads to outlive a kill.
        .compression_threads(0)
        .library(library_id())
        // Chunks close on every `flush()` (after each hit / iteration); this is only the
        // ceiling for a long run of messages without a flush (mcap's default, 1 MiB).
        .chunk_size(Some(mcap::WriteOptions::DEFAULT_CHUNK_SIZE))
}

/// The first I/O error of a sink, shared with the recorder that owns the writer.
#[derive(Default)]
struct FirstError {
    cause: Option<(std::io::ErrorKind, Option<i32>, String)>,
}

impl FirstError {
    fn to_io(&self) -> Option<std::io::Error> {
        let (kind, os, text) = self.cause.as_ref()?;
        Some(match os {
            Some(code) => std::io::Error::from_raw_os_error(*code),
            None => std::io::Error::new(*kind, text.clone()),
        })
    }
}

/// The file under the `BufWriter`: remembers its first error and fails every later call with
/// it at once, without touching the file again.
struct FailFast {
    file: File,
    first: Arc<Mutex<FirstError>>,
}

impl FailFast {
    fn guard<T>(&mut self, op: impl FnOnce(&mut File) -> std::io::Result<T>) -> std::io::Result<T> {
        let mut first = self
            .first
            .lock()
            .map_err(|_| std::io::Error::other("recorder state poisoned"))?;
        if let Some(e) = first.to_io() {
            return Err(e);
        }
        op(&mut self.file).inspect_err(|e| {
            first.cause = Some((e.kind(), e.raw_os_error(), e.to_string()));
        })
    }
}

impl Write for FailFast {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.guard(|f| f.write(buf))
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.guard(|f| f.flush())
    }
}

impl Seek for FailFast {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.guard(|f| f.seek(pos))
    }
}

type McapWriter = mcap::Writer<BufWriter<FailFast>>;

struct ChannelState {
    id: u16,
    next_sequence: u32,
}

/// Writes one session to an MCAP file. See the module docs.
pub struct Recorder {
    writer: Option<McapWriter>,
    path: PathBuf,
    channels: HashMap<String, ChannelState>,
    messages: u64,
    last_log_time_ns: u64,
    /// Log time of the first message since the last chunk close (`None`: none written).
    open_chunk_since_ns: Option<u64>,
    first_error: Arc<Mutex<FirstError>>,
    /// The cause of the first failure; once set, nothing is written any more.
    failed: Option<String>,
}

fn io_err(path: &Path, e: std::io::Error) -> RecordError {
    RecordError::Io {
        path: path.to_path_buf(),
        source: e,
    }
}

/// Creates the parent directory of `path` if it is missing; a parent that exists but is not a
/// directory is reported as such.
fn ensure_parent(path: &Path) -> Result<(), RecordError> {
    let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) else {
        return Ok(());
    };
    match std::fs::metadata(parent) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(RecordError::NotADirectory {
            path: parent.to_path_buf(),
        }),
        Err(_) => std::fs::create_dir_all(parent).map_err(|e| io_err(parent, e)),
    }
}

/// `<UTC time to the millisecond>-<profile>` (no extension), e.g.
/// `2026-12-16T05-31-07.123Z-wood-rod`; `n` > 1 appends `-n`. See the module docs for why
/// there is no `:`.
pub fn log_file_stem(at: SystemTime, profile_name: &str, n: u32) -> String {
    let t = time::OffsetDateTime::from(at);
    let stamp = format!(
        "{:04}-{:02}-{:02}T{:02}-{:02}-{:02}.{:03}Z",
        t.year(),
        u8::from(t.month()),
        t.day(),
        t.hour(),
        t.minute(),
        t.second(),
        t.millisecond()
    );
    let base = format!("{stamp}-{}", clean_name(profile_name, "profile"));
    if n > 1 { format!("{base}-{n}") } else { base }
}

impl Recorder {
    /// Creates `path` exclusively (refusing an existing file) and writes the MCAP header, with
    /// zstd chunks. Creates the parent directory (e.g. `logs/`) if it is missing.
    pub fn create(path: &Path) -> Result<Self, RecordError> {
        Self::create_with(path, &RecordOptions::default())
    }

    /// [`Recorder::create`] with options: overwrite an existing file, another compression.
    pub fn create_with(path: &Path, options: &RecordOptions) -> Result<Self, RecordError> {
        if path.is_dir() {
            return Err(RecordError::IsADirectory {
                path: path.to_path_buf(),
            });
        }
        ensure_parent(path)?;
        let mut open = OpenOptions::new();
        open.write(true);
        if options.overwrite {
            open.create(true).truncate(true);
        } else {
            open.create_new(true);
        }
        let file = open.open(path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                RecordError::Exists {
                    path: path.to_path_buf(),
                }
            } else {
                io_err(path, e)
            }
        })?;
        Self::from_file(file, path, options.compression)
    }

    /// Creates a new recording in `logs_dir` under a default name that cannot collide (see
    /// the module docs), e.g. `logs/2026-12-16T05-31-07.123Z-wood-rod.mcap`, then `-2`, `-3`
    /// …; `at` is the session's wall-clock start. Never overwrites.
    pub fn create_in(
        logs_dir: &Path,
        profile_name: &str,
        at: SystemTime,
        options: &RecordOptions,
    ) -> Result<Self, RecordError> {
        let exclusive = RecordOptions {
            overwrite: false,
            ..*options
        };
        for n in 1..=MAX_NAME_ATTEMPTS {
            let path = logs_dir.join(format!("{}.mcap", log_file_stem(at, profile_name, n)));
            match Self::create_with(&path, &exclusive) {
                Err(RecordError::Exists { .. }) => continue,
                other => return other,
            }
        }
        Err(RecordError::Exists {
            path: logs_dir.join(format!(
                "{}.mcap",
                log_file_stem(at, profile_name, MAX_NAME_ATTEMPTS)
            )),
        })
    }

    fn from_file(file: File, path: &Path, compression: Compression) -> Result<Self, RecordError> {
        let first_error = Arc::new(Mutex::new(FirstError::default()));
        let sink = FailFast {
            file,
            first: first_error.clone(),
        };
        let mut rec = Self {
            writer: None,
            path: path.to_path_buf(),
            channels: HashMap::new(),
            messages: 0,
            last_log_time_ns: 0,
            open_chunk_since_ns: None,
            first_error,
            failed: None,
        };
        match write_options(compression).create(BufWriter::new(sink)) {
            Ok(w) => rec.writer = Some(w),
            Err(e) => return Err(rec.fail(e)),
        }
        Ok(rec)
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Messages written so far.
    pub fn message_count(&self) -> u64 {
        self.messages
    }

    /// The cause of the first write failure (e.g. `No space left on device (os error 28)`),
    /// once the recorder has failed; it writes nothing after that.
    pub fn failure(&self) -> Option<&str> {
        self.failed.as_deref()
    }

    /// Turns an mcap error into the first failure (with the sink's own I/O error, not mcap's
    /// generic "I/O error from writing"), or the repeat of an earlier one.
    fn fail(&mut self, e: mcap::McapError) -> RecordError {
        if let Some(cause) = &self.failed {
            return RecordError::Stopped {
                path: self.path.clone(),
                cause: cause.clone(),
            };
        }
        let sink_error = self.first_error.lock().ok().and_then(|f| f.to_io());
        let source = match (sink_error, e) {
            (Some(io), _) => io,
            (None, mcap::McapError::Io(io)) => io,
            (None, other) => std::io::Error::other(other.to_string()),
        };
        self.failed = Some(source.to_string());
        // Dropping the mcap writer runs its `finish`, which the sink refuses at once after an
        // I/O error: the file is not touched again.
        self.writer = None;
        RecordError::Write {
            path: self.path.clone(),
            source,
        }
    }

    fn writer(&mut self) -> Result<&mut McapWriter, RecordError> {
        if let Some(cause) = &self.failed {
            return Err(RecordError::Stopped {
                path: self.path.clone(),
                cause: cause.clone(),
            });
        }
        self.writer.as_mut().ok_or(RecordError::Finished)
    }

    /// Runs one operation of the mcap writer, turning its error into the first failure.
    fn with_writer<T>(
        &mut self,
        op: impl FnOnce(&mut McapWriter) -> Result<T, mcap::McapError>,
    ) -> Result<T, RecordError> {
        let w = self.writer()?;
        match op(w) {
            Ok(v) => Ok(v),
            Err(e) => Err(self.fail(e)),
        }
    }

    fn channel_for(&mut self, topic: &str) -> Result<u16, RecordError> {
        if let Some(ch) = self.channels.get(topic) {
            return Ok(ch.id);
        }
        let schema = topics::schema_for(topic).ok_or_else(|| RecordError::UnknownTopic {
            topic: topic.to_string(),
        })?;
        let schema_bytes = serde_json::to_vec(&schema).map_err(|e| RecordError::Json {
            topic: topic.to_string(),
            source: e,
        })?;
        let name = topics::schema_name(topic);
        let id = self.with_writer(|w| {
            let schema_id = w.add_schema(&name, "jsonschema", &schema_bytes)?;
            w.add_channel(schema_id, topic, "json", &BTreeMap::new())
        })?;
        self.channels.insert(
            topic.to_string(),
            ChannelState {
                id,
                next_sequence: 0,
            },
        );
        Ok(id)
    }

    /// Writes one message. The topic must be in [`topics::TOPICS`] and the message must have
    /// its fields ([`topics::check`]); its channel and schema are registered on first use.
    /// A `/session` message is also written as the metadata record [`SESSION_METADATA_NAME`].
    pub fn write(
        &mut self,
        topic: &str,
        log_time_ns: u64,
        message: &Value,
    ) -> Result<(), RecordError> {
        self.writer()?;
        topics::check(topic, message).map_err(|reason| {
            if topics::topic(topic).is_none() {
                RecordError::UnknownTopic {
                    topic: topic.to_string(),
                }
            } else {
                RecordError::BadMessage {
                    topic: topic.to_string(),
                    reason,
                }
            }
        })?;
        let data = serde_json::to_vec(message).map_err(|e| RecordError::Json {
            topic: topic.to_string(),
            source: e,
        })?;
        let id = self.channel_for(topic)?;
        let ch = self
            .channels
            .get_mut(topic)
            .expect("channel_for registered it");
        let header = MessageHeader {
            channel_id: id,
            sequence: ch.next_sequence,
            log_time: log_time_ns,
            publish_time: log_time_ns,
        };
        ch.next_sequence = ch.next_sequence.wrapping_add(1);
        self.with_writer(|w| w.write_to_known_channel(&header, &data))?;
        self.messages += 1;
        self.last_log_time_ns = self.last_log_time_ns.max(log_time_ns);
        self.open_chunk_since_ns.get_or_insert(log_time_ns);
        if topic == "/session"
            && let Some(obj) = message.as_object()
        {
            let entries = obj
                .iter()
                .map(|(k, v)| {
                    let text = match v {
                        Value::String(s) => s.clone(),
                        other => other.to_string(),
                    };
                    (k.clone(), text)
                })
                .collect();
            self.metadata(SESSION_METADATA_NAME, entries)?;
        }
        Ok(())
    }

    /// Writes an MCAP metadata record (this closes the current chunk).
    pub fn metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), RecordError> {
        let record = Metadata {
            name: name.to_string(),
            metadata: entries,
        };
        self.with_writer(|w| w.write_metadata(&record))?;
        self.open_chunk_since_ns = None;
        Ok(())
    }

    /// Writes an MCAP attachment (this closes the current chunk), e.g. the session's profile
    /// as `attach("wood-rod.toml", "application/toml", text.as_bytes())`. Its log and create
    /// times are the latest log time written so far (the session time it belongs to).
    pub fn attach(&mut self, name: &str, media_type: &str, data: &[u8]) -> Result<(), RecordError> {
        let a = mcap::Attachment {
            log_time: self.last_log_time_ns,
            create_time: self.last_log_time_ns,
            name: name.to_string(),
            media_type: media_type.to_string(),
            data: std::borrow::Cow::Borrowed(data),
        };
        self.with_writer(|w| w.attach(&a))?;
        self.open_chunk_since_ns = None;
        Ok(())
    }

    /// Closes the current chunk and flushes the file: everything written so far survives a
    /// killed process. Call after every hit and every (batch of) optimiser iteration(s).
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.with_writer(|w| w.flush())?;
        self.open_chunk_since_ns = None;
        Ok(())
    }

    /// Batching: [`Recorder::flush`] only when the open chunk's messages span `max_span_ns`
    /// of log time or more (e.g. 1 s for optimiser iterations, which come at tens per second);
    /// returns whether it flushed. One chunk per iteration makes a pitcher file 3–4× larger
    /// than batched chunks (framing, indexes, and zstd frames too small to compress); a kill
    /// loses at most the open batch. Call `flush` at the end of the batch's work (a solve's
    /// end) so nothing waits for the next message.
    pub fn flush_if_older(&mut self, max_span_ns: u64) -> Result<bool, RecordError> {
        match self.open_chunk_since_ns {
            Some(since) if self.last_log_time_ns.saturating_sub(since) >= max_span_ns => {
                self.flush()?;
                Ok(true)
            }
            _ => Ok(false),
        }
    }

    fn finish_inner(&mut self) -> Result<(), RecordError> {
        if self.failed.is_some() {
            return self.writer().map(|_| ());
        }
        let Some(w) = self.writer.as_mut() else {
            return Ok(());
        };
        if let Err(e) = w.finish() {
            return Err(self.fail(e));
        }
        let Some(w) = self.writer.take() else {
            return Ok(());
        };
        let mut buffered = w.into_inner();
        if let Err(e) = buffered.flush() {
            return Err(self.fail(mcap::McapError::Io(e)));
        }
        Ok(())
    }

    /// Writes the summary and footer (an indexed file) and returns its path.
    pub fn finish(mut self) -> Result<PathBuf, RecordError> {
        self.finish_inner()?;
        Ok(self.path.clone())
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        // Errors cannot be reported from Drop; `finish()` reports them.
        let _ = self.finish_inner();
    }
}

/// Sanitises a name part to `[A-Za-z0-9._-]` (other characters become `-`, runs of `-` one),
/// at most 64 characters; `fallback` when nothing is left.
fn clean_name(s: &str, fallback: &str) -> String {
    let mut out = String::new();
    for c in s.trim().chars() {
        let c = if c.is_ascii_alphanumeric() || c == '.' || c == '_' || c == '-' {
            c
        } else {
            '-'
        };
        if !(c == '-' && out.ends_with('-')) {
            out.push(c);
        }
    }
    let out = out.trim_matches(|c| c == '-' || c == '.').to_string();
    let out: String = out.chars().take(64).collect();
    if out.is_empty() {
        fallback.to_string()
    } else {
        out
    }
}

/// `logs_dir/<UTC time>-<profile>.mcap` from a clock reading passed in by the shell (e.g.
/// `2026-12-12T15:58:07Z`); both parts are sanitised to `[A-Za-z0-9._-]` (`:` and other
/// characters become `-`). Prefer [`Recorder::create_in`], whose names cannot collide.
pub fn default_log_path(logs_dir: &Path, utc_time: &str, profile_name: &str) -> PathBuf {
    logs_dir.join(format!(
        "{}-{}.mcap",
        clean_name(utc_time, "session"),
        clean_name(profile_name, "profile")
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, UNIX_EPOCH};

    #[test]
    fn log_path_is_sanitised() {
        let p = default_log_path(
            Path::new("logs"),
            "2026-12-12T15:58:07Z",
            "../bats/wood rod",
        );
        assert_eq!(p, Path::new("logs/2026-12-12T15-58-07Z-bats-wood-rod.mcap"));
        let p = default_log_path(Path::new("logs"), "", "");
        assert_eq!(p, Path::new("logs/session-profile.mcap"));
    }

    #[test]
    fn default_names_have_milliseconds_and_no_colon() {
        // 2026-12-16T05:31:07.123Z = 1 797 399 067.123 s after the epoch.
        let at = UNIX_EPOCH + Duration::from_millis(1_797_399_067_123);
        assert_eq!(
            log_file_stem(at, "wood-rod", 1),
            "2026-12-16T05-31-07.123Z-wood-rod"
        );
        assert_eq!(
            log_file_stem(at, "wood rod", 3),
            "2026-12-16T05-31-07.123Z-wood-rod-3"
        );
    }
}
