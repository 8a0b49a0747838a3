//! Opens any file robustly (see [`super::scan`] for the record-level rules):
//! - finished: every message, status [`Status::Finished`] (or [`Status::Recovered`] for a file
//!   written by `swinglab recover`);
//! - truncated or unfinished: every complete chunk, then [`Status::Truncated`] with the byte
//!   offset where the file broke and why;
//! - zstd, lz4 and uncompressed chunks (swinglab writes zstd; `mcap compress` and
//!   `mcap decompress` rewrite files into the others);
//! - a corrupt chunk (bad CRC, undecodable): skipped with a warning;
//! - what was lost ([`Recording::losses`]) and what is damaged without loss
//!   ([`Recording::damage`]) are listed apart: [`Recording::intact`] is true only for a finished
//!   file with neither (the exit 0 of `review --summary`, `export` and replay);
//! - not MCAP: [`ReadError::NotMcap`] naming the expected magic;
//! - MCAP from another tool, or another schema version: opened and indexed, but
//!   [`Recording::origin`] says so and the small topics are not decoded (reported, not misread).
//!
//! Large files stay cheap: the open builds an index (topic, times, file offset and length of
//! every message, chunk by chunk) and decodes only the small topics; signals, spectra and
//! trajectories are read from the file on request ([`Recording::load`]; for a compressed chunk
//! that decompresses the chunk again, and the last one decompressed is kept).
//!
//! Only regular files are opened: a directory, FIFO or device is refused by name
//! ([`ReadError::NotAFile`]) before anything is read from it.

use super::scan::{self, ChunkInfo, Item, ScanEnd, ScanReport};
use super::topics;
use serde_json::Value;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufReader, Cursor, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Errors of the reader.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(
        "{path}: not an MCAP file: expected the MCAP magic bytes 89 4D 43 41 50 30 0D 0A \
         (\"\\x89MCAP0\\r\\n\"), found {found}"
    )]
    NotMcap { path: PathBuf, found: String },
    #[error("{path}: not a regular file but {kind}; expected an MCAP recording (.mcap)")]
    NotAFile { path: PathBuf, kind: &'static str },
    #[error("{path}: message at byte {offset} on `{topic}` is not valid JSON: {reason}")]
    BadMessage {
        path: PathBuf,
        topic: String,
        offset: u64,
        reason: String,
    },
}

/// How complete the file is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Status {
    /// Finished normally (summary and footer present).
    Finished,
    /// A finished file written by `swinglab recover`, which kept `kept` messages of the
    /// original and dropped `dropped`.
    Recovered { kept: u64, dropped: u64 },
    /// The file breaks at `at_byte`: everything before it (every complete chunk) was read.
    Truncated { at_byte: u64, reason: String },
}

impl Status {
    /// `finished`, `recovered` or `truncated`.
    pub fn label(&self) -> &'static str {
        match self {
            Status::Finished => "finished",
            Status::Recovered { .. } => "recovered",
            Status::Truncated { .. } => "truncated",
        }
    }
}

/// Who wrote the file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Origin {
    /// A swinglab recording of this tool's [`topics::SCHEMA_VERSION`].
    Swinglab,
    /// A swinglab recording of another schema version: topics are not decoded.
    UnknownVersion { found: Option<u64> },
    /// No `/session` topic: not a swinglab session.
    Foreign { library: String },
}

impl Origin {
    /// A sentence for the user, or `None` for a readable swinglab recording.
    pub fn problem(&self) -> Option<String> {
        match self {
            Origin::Swinglab => None,
            Origin::UnknownVersion { found } => Some(format!(
                "a swinglab recording of schema version {}, but this swinglab reads version {} \
                 (expected `/session` with `schema_version` {})",
                found.map_or_else(|| "(missing)".to_string(), |v| v.to_string()),
                topics::SCHEMA_VERSION,
                topics::SCHEMA_VERSION
            )),
            Origin::Foreign { library } => Some(format!(
                "not a swinglab recording: no `/session` topic (written by `{}`); expected a \
                 file written by swinglab",
                if library.is_empty() {
                    "an unknown tool"
                } else {
                    library
                }
            )),
        }
    }
}

/// The `/session` message.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct SessionInfo {
    pub log_time_ns: u64,
    pub tool_version: String,
    pub schema_version: Option<u64>,
    pub seed: Option<u64>,
    pub profile_name: String,
    pub profile_kind: String,
    pub profile_text: String,
}

impl SessionInfo {
    fn from_value(log_time_ns: u64, v: &Value) -> Self {
        let s = |k: &str| v.get(k).and_then(Value::as_str).unwrap_or("").to_string();
        Self {
            log_time_ns,
            tool_version: s("tool_version"),
            schema_version: v.get("schema_version").and_then(Value::as_u64),
            // a string since schema 2 (exact beyond 2^53)
            seed: v
                .get("seed")
                .and_then(|s| s.as_u64().or_else(|| s.as_str()?.parse().ok())),
            profile_name: s("profile_name"),
            profile_kind: s("profile_kind"),
            profile_text: s("profile_text"),
        }
    }
}

/// One message of the index.
#[derive(Clone, Debug)]
pub struct MessageRef {
    topic: u32,
    pub channel_id: u16,
    pub sequence: u32,
    pub log_time_ns: u64,
    pub publish_time_ns: u64,
    /// Absolute file offset and length of the message data.
    pub offset: u64,
    pub len: u32,
    /// Chunk index (into [`Recording::chunks`]), `None` outside chunks.
    pub chunk: Option<u32>,
    value: Option<Arc<Value>>,
}

/// What a timeline step is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepKind {
    Hit,
    Iteration,
}

/// One step of the review timeline.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Step {
    pub kind: StepKind,
    /// Index of the step's message in [`Recording::messages`].
    pub message: usize,
    pub log_time_ns: u64,
}

/// A topic of the file.
#[derive(Clone, Debug, Default)]
pub struct TopicInfo {
    pub name: String,
    pub message_encoding: String,
    pub schema_name: String,
    pub schema_encoding: String,
    pub messages: u64,
}

/// An attachment of the file (e.g. the session's profile, `application/toml`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AttachmentInfo {
    pub name: String,
    pub media_type: String,
    pub log_time_ns: u64,
    pub create_time_ns: u64,
    /// Absolute file offset and length of the data.
    pub offset: u64,
    pub len: u64,
}

#[derive(Clone, Debug)]
enum Backing {
    File(PathBuf),
    Memory(Arc<Vec<u8>>),
}

/// An opened recording. See the module docs.
#[derive(Debug)]
pub struct Recording {
    pub path: PathBuf,
    pub status: Status,
    pub origin: Origin,
    /// Things the user should know: skipped chunks, bad records, undecodable messages.
    pub warnings: Vec<String>,
    /// The first `/session` message (for a swinglab recording).
    pub session: Option<SessionInfo>,
    /// Every `/session` message (the profile or seed changed).
    pub sessions: Vec<SessionInfo>,
    /// MCAP header `library` field.
    pub library: String,
    /// Metadata records (name, entries), in file order.
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    /// Topics in order of first appearance.
    pub topics: Vec<TopicInfo>,
    pub chunks: Vec<ChunkInfo>,
    pub file_len: u64,
    /// Offset just past the last record read whole.
    pub valid_end: u64,
    /// Messages lost to skipped chunks (bad CRC, malformed).
    pub skipped_messages: u64,
    /// Complete message records in the broken tail (not trusted, not shown).
    pub tail_messages: u64,
    /// Damaged bytes in the middle of the file, skipped up to the next intact chunk.
    pub damaged_bytes: u64,
    /// Attachments, in file order.
    pub attachments: Vec<AttachmentInfo>,
    /// What was lost: chunks, records or byte ranges holding (or that may have held) data that
    /// were skipped, messages whose channel definition was lost.
    pub losses: Vec<String>,
    /// Damage that lost nothing (a repaired length field, a damaged summary or index, bytes
    /// after the end magic, messages that are not valid JSON).
    pub damage: Vec<String>,
    messages: Vec<MessageRef>,
    by_topic: HashMap<String, Vec<usize>>,
    backing: Backing,
    /// The last compressed chunk decompressed by a load: (chunk index, records).
    chunk_cache: std::sync::Mutex<Option<(u32, Arc<Vec<u8>>)>>,
}

/// Refuses what is not a regular file (a directory, FIFO, socket or device), naming it, before
/// it is opened: opening a FIFO would block, `/dev/zero` would read without end.
pub fn check_regular_file(path: &Path) -> Result<(), ReadError> {
    let meta = std::fs::metadata(path).map_err(|e| ReadError::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    let t = meta.file_type();
    if t.is_file() {
        return Ok(());
    }
    #[cfg(unix)]
    let special = {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            Some("a FIFO (named pipe)")
        } else if t.is_char_device() {
            Some("a character device")
        } else if t.is_block_device() {
            Some("a block device")
        } else if t.is_socket() {
            Some("a socket")
        } else {
            None
        }
    };
    #[cfg(not(unix))]
    let special: Option<&'static str> = None;
    Err(ReadError::NotAFile {
        path: path.to_path_buf(),
        kind: if t.is_dir() {
            "a directory"
        } else {
            special.unwrap_or("a special file")
        },
    })
}

/// Opens a recording file.
pub fn open(path: &Path) -> Result<Recording, ReadError> {
    let io = |e: std::io::Error| ReadError::Io {
        path: path.to_path_buf(),
        source: e,
    };
    check_regular_file(path)?;
    let file = File::open(path).map_err(io)?;
    let len = file.metadata().map_err(io)?.len();
    let mut src = BufReader::with_capacity(1 << 20, file);
    build(&mut src, len, path, Backing::File(path.to_path_buf()))
}

/// Opens a recording held in memory (tests, fuzzing); `name` is used in messages.
pub fn open_bytes(bytes: Vec<u8>, name: &str) -> Result<Recording, ReadError> {
    let bytes = Arc::new(bytes);
    let mut src = Cursor::new(bytes.as_slice());
    let len = bytes.len() as u64;
    build(
        &mut src,
        len,
        Path::new(name),
        Backing::Memory(bytes.clone()),
    )
}

#[derive(Default)]
struct Collector {
    library: String,
    schemas: HashMap<u16, (String, String)>,
    channels: HashMap<u16, (String, String, u16)>, // topic, encoding, schema id
    metadata: Vec<(String, BTreeMap<String, String>)>,
    attachments: Vec<AttachmentInfo>,
    raw: Vec<MessageRef>,
    /// Decoded small messages by raw index (only for channels known at the time).
    bad_json: usize,
    first_bad_json: Option<String>,
}

fn eager(topic: &str, encoding: &str, len: usize) -> bool {
    encoding == "json"
        && match topics::topic(topic) {
            Some(t) => !t.bulky,
            // Unknown topics: small messages only.
            None => len <= 4096,
        }
}

impl scan::Visitor for Collector {
    fn item(&mut self, item: Item<'_>) {
        match item {
            Item::Header { library, .. } => self.library = library.to_string(),
            Item::Schema {
                id, name, encoding, ..
            } => {
                self.schemas
                    .entry(id)
                    .or_insert_with(|| (name.to_string(), encoding.to_string()));
            }
            Item::Channel {
                id,
                schema_id,
                topic,
                message_encoding,
                ..
            } => {
                self.channels.entry(id).or_insert_with(|| {
                    (topic.to_string(), message_encoding.to_string(), schema_id)
                });
            }
            Item::Metadata { name, entries } => self.metadata.push((name.to_string(), entries)),
            Item::Attachment {
                log_time,
                create_time,
                name,
                media_type,
                data,
                offset,
            } => self.attachments.push(AttachmentInfo {
                name: name.to_string(),
                media_type: media_type.to_string(),
                log_time_ns: log_time,
                create_time_ns: create_time,
                offset,
                len: data.len() as u64,
            }),
            Item::Message {
                channel_id,
                sequence,
                log_time,
                publish_time,
                data,
                offset,
                chunk,
            } => {
                let mut value = None;
                if let Some((topic, enc, _)) = self.channels.get(&channel_id)
                    && eager(topic, enc, data.len())
                {
                    match serde_json::from_slice::<Value>(data) {
                        Ok(v) => value = Some(Arc::new(v)),
                        Err(e) => {
                            self.bad_json += 1;
                            if self.first_bad_json.is_none() {
                                self.first_bad_json =
                                    Some(format!("byte {offset} on `{topic}`: {e}"));
                            }
                        }
                    }
                }
                self.raw.push(MessageRef {
                    topic: u32::MAX,
                    channel_id,
                    sequence,
                    log_time_ns: log_time,
                    publish_time_ns: publish_time,
                    offset,
                    len: u32::try_from(data.len()).unwrap_or(u32::MAX),
                    chunk,
                    value,
                });
            }
        }
    }
}

fn build(
    src: &mut dyn scan::Source,
    len: u64,
    path: &Path,
    backing: Backing,
) -> Result<Recording, ReadError> {
    let name = path.display().to_string();
    let mut c = Collector::default();
    let rep: ScanReport = scan::scan(src, len, &name, &mut c)?;
    let mut warnings = rep.warnings.clone();

    // Resolve channels (a channel may be defined after its first message if chunks were
    // reordered, or only in the summary section).
    let mut topics_v: Vec<TopicInfo> = Vec::new();
    let mut topic_index: HashMap<String, u32> = HashMap::new();
    let mut by_topic: HashMap<String, Vec<usize>> = HashMap::new();
    let mut messages = Vec::with_capacity(c.raw.len());
    let mut orphans = 0u64;
    for mut m in std::mem::take(&mut c.raw) {
        let Some((topic, enc, schema_id)) = c.channels.get(&m.channel_id) else {
            orphans += 1;
            continue;
        };
        let ti = *topic_index.entry(topic.clone()).or_insert_with(|| {
            let (schema_name, schema_encoding) =
                c.schemas.get(schema_id).cloned().unwrap_or_default();
            topics_v.push(TopicInfo {
                name: topic.clone(),
                message_encoding: enc.clone(),
                schema_name,
                schema_encoding,
                messages: 0,
            });
            (topics_v.len() - 1) as u32
        });
        topics_v[ti as usize].messages += 1;
        m.topic = ti;
        by_topic
            .entry(topic.clone())
            .or_default()
            .push(messages.len());
        messages.push(m);
    }
    let mut losses = rep.losses.clone();
    let mut damage = rep.damage.clone();
    if orphans > 0 {
        let what = format!(
            "{orphans} messages refer to a channel whose definition was lost (in a skipped \
             chunk); they are not shown"
        );
        warnings.push(what.clone());
        losses.push(what);
    }
    if c.bad_json > 0 {
        let what = format!(
            "{} messages are not valid JSON (first: {})",
            c.bad_json,
            c.first_bad_json.clone().unwrap_or_default()
        );
        warnings.push(what.clone());
        damage.push(what);
    }

    let mut rec = Recording {
        path: path.to_path_buf(),
        status: Status::Finished,
        origin: Origin::Swinglab,
        warnings,
        session: None,
        sessions: Vec::new(),
        library: c.library.clone(),
        metadata: std::mem::take(&mut c.metadata),
        topics: topics_v,
        chunks: rep.chunks.clone(),
        file_len: rep.file_len,
        valid_end: rep.valid_end,
        skipped_messages: rep.skipped_messages,
        tail_messages: rep.tail_messages,
        damaged_bytes: rep.damaged_bytes,
        attachments: std::mem::take(&mut c.attachments),
        losses,
        damage,
        messages,
        by_topic,
        backing,
        chunk_cache: std::sync::Mutex::new(None),
    };

    // Small messages whose channel came later were not decoded during the scan.
    let late: Vec<usize> = (0..rec.messages.len())
        .filter(|&i| {
            let m = &rec.messages[i];
            let t = &rec.topics[m.topic as usize];
            m.value.is_none() && eager(&t.name, &t.message_encoding, m.len as usize)
        })
        .collect();
    if !late.is_empty() {
        let mut reader = rec.raw_reader()?;
        for i in late {
            let m = rec.messages[i].clone();
            if let Ok(v) = rec.load_with(&mut reader, &m) {
                rec.messages[i].value = Some(Arc::new(v));
            }
        }
    }

    rec.status = match &rep.end {
        ScanEnd::Finished => Status::Finished,
        ScanEnd::Unfinished { at_byte } => Status::Truncated {
            at_byte: *at_byte,
            reason: "the file ends after its last complete chunk, without summary or footer \
                     (the writer was stopped and never finished the file)"
                .into(),
        },
        ScanEnd::Broken { at_byte, reason } => Status::Truncated {
            at_byte: *at_byte,
            reason: reason.clone(),
        },
    };
    if rec.status == Status::Finished
        && let Some((_, m)) = rec
            .metadata
            .iter()
            .find(|(n, _)| n == super::recover::RECOVERED_METADATA_NAME)
    {
        let num = |k: &str| m.get(k).and_then(|s| s.parse().ok()).unwrap_or(0);
        rec.status = Status::Recovered {
            kept: num("kept"),
            dropped: num("dropped"),
        };
    }

    // Who wrote it.
    let session_msgs: Vec<(u64, Option<Arc<Value>>)> = rec
        .topic_messages("/session")
        .iter()
        .map(|m| (m.log_time_ns, m.value.clone()))
        .collect();
    if session_msgs.is_empty() {
        rec.origin = Origin::Foreign {
            library: rec.library.clone(),
        };
    } else {
        for (t, v) in &session_msgs {
            if let Some(v) = v {
                rec.sessions.push(SessionInfo::from_value(*t, v));
            }
        }
        rec.session = rec.sessions.first().cloned();
        let version = rec.session.as_ref().and_then(|s| s.schema_version);
        if version != Some(u64::from(topics::SCHEMA_VERSION)) {
            rec.origin = Origin::UnknownVersion { found: version };
        }
    }
    if rec.origin != Origin::Swinglab {
        // Reported, not misread: drop the decoded values of everything but /session.
        for m in rec.messages.iter_mut() {
            if rec.topics[m.topic as usize].name != "/session" {
                m.value = None;
            }
        }
    }
    Ok(rec)
}

enum RawReader {
    File(BufReader<File>),
    Memory(Cursor<ArcBytes>),
}

impl RawReader {
    fn read_at(&mut self, offset: u64, buf: &mut [u8]) -> std::io::Result<()> {
        match self {
            RawReader::File(f) => {
                f.seek(SeekFrom::Start(offset))?;
                f.read_exact(buf)
            }
            RawReader::Memory(c) => {
                c.seek(SeekFrom::Start(offset))?;
                c.read_exact(buf)
            }
        }
    }
}

impl AsRef<[u8]> for ArcBytes {
    fn as_ref(&self) -> &[u8] {
        &self.0
    }
}
struct ArcBytes(Arc<Vec<u8>>);

impl Recording {
    fn raw_reader(&self) -> Result<RawReader, ReadError> {
        Ok(match &self.backing {
            Backing::File(p) => RawReader::File(BufReader::with_capacity(
                64 << 10,
                File::open(p).map_err(|e| ReadError::Io {
                    path: p.clone(),
                    source: e,
                })?,
            )),
            Backing::Memory(b) => RawReader::Memory(Cursor::new(ArcBytes(b.clone()))),
        })
    }

    /// The decompressed records of compressed chunk `ci` (from the cache, or the file).
    fn chunk_data(&self, r: &mut RawReader, ci: u32) -> Result<Arc<Vec<u8>>, ReadError> {
        if let Ok(cache) = self.chunk_cache.lock()
            && let Some((i, data)) = cache.as_ref()
            && *i == ci
        {
            return Ok(data.clone());
        }
        let c = &self.chunks[ci as usize];
        let bad = |reason: String| ReadError::Io {
            path: self.path.clone(),
            source: std::io::Error::new(std::io::ErrorKind::InvalidData, reason),
        };
        let n = usize::try_from(c.records_len).map_err(|_| bad("chunk too large".into()))?;
        let mut compressed = vec![0u8; n];
        r.read_at(c.records_offset, &mut compressed)
            .map_err(|e| ReadError::Io {
                path: self.path.clone(),
                source: e,
            })?;
        let data = Arc::new(scan::chunk_records(c, &compressed).map_err(bad)?);
        if let Ok(mut cache) = self.chunk_cache.lock() {
            *cache = Some((ci, data.clone()));
        }
        Ok(data)
    }

    fn load_with(&self, r: &mut RawReader, m: &MessageRef) -> Result<Value, ReadError> {
        if let Some(v) = &m.value {
            return Ok((**v).clone());
        }
        let topic = self.topic_name(m).to_string();
        let parse = |bytes: &[u8]| {
            serde_json::from_slice(bytes).map_err(|e| ReadError::BadMessage {
                path: self.path.clone(),
                topic: topic.clone(),
                offset: m.offset,
                reason: e.to_string(),
            })
        };
        if let Some(ci) = m.chunk
            && self
                .chunks
                .get(ci as usize)
                .is_some_and(|c| !c.compression.is_empty())
        {
            let data = self.chunk_data(r, ci)?;
            let start = usize::try_from(m.offset).unwrap_or(usize::MAX);
            let bytes = start
                .checked_add(m.len as usize)
                .and_then(|end| data.get(start..end))
                .ok_or_else(|| ReadError::BadMessage {
                    path: self.path.clone(),
                    topic: topic.clone(),
                    offset: m.offset,
                    reason: "the message lies outside its decompressed chunk".into(),
                })?;
            return parse(bytes);
        }
        let mut buf = vec![0u8; m.len as usize];
        r.read_at(m.offset, &mut buf).map_err(|e| ReadError::Io {
            path: self.path.clone(),
            source: e,
        })?;
        parse(&buf)
    }

    /// Reads the data of attachment `i` of [`Recording::attachments`].
    pub fn attachment_data(&self, i: usize) -> Result<Vec<u8>, ReadError> {
        let a = self.attachments.get(i).ok_or_else(|| ReadError::Io {
            path: self.path.clone(),
            source: std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!(
                    "no attachment {i} (the file has {})",
                    self.attachments.len()
                ),
            ),
        })?;
        let mut r = self.raw_reader()?;
        let mut buf = vec![0u8; usize::try_from(a.len).unwrap_or(0)];
        r.read_at(a.offset, &mut buf).map_err(|e| ReadError::Io {
            path: self.path.clone(),
            source: e,
        })?;
        Ok(buf)
    }

    /// True for a finished file from which nothing was lost and that shows no damage: the
    /// condition for exit 0 of `review --summary`, `export` and replay.
    pub fn intact(&self) -> bool {
        matches!(self.status, Status::Finished | Status::Recovered { .. })
            && self.losses.is_empty()
            && self.damage.is_empty()
    }

    /// Why the file is not [`Recording::intact`], one sentence per problem (empty when it is).
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        let break_listed = self
            .losses
            .iter()
            .chain(&self.damage)
            .any(|l| l.starts_with("the file breaks at byte"));
        if let Status::Truncated { at_byte, reason } = &self.status
            && !break_listed
        {
            out.push(format!(
                "the file is not finished: it breaks at byte {at_byte} of {}: {reason}",
                self.file_len
            ));
        }
        out.extend(self.losses.iter().cloned());
        out.extend(self.damage.iter().cloned());
        out.dedup();
        out
    }

    /// Total messages indexed.
    pub fn message_count(&self) -> usize {
        self.messages.len()
    }

    /// Every message, in file order.
    pub fn messages(&self) -> &[MessageRef] {
        &self.messages
    }

    /// The messages of one topic, in file order (empty for an absent topic).
    pub fn topic_messages(&self, topic: &str) -> Vec<&MessageRef> {
        self.by_topic
            .get(topic)
            .map(|v| v.iter().map(|&i| &self.messages[i]).collect())
            .unwrap_or_default()
    }

    /// Number of messages on a topic.
    pub fn count(&self, topic: &str) -> usize {
        self.by_topic.get(topic).map_or(0, Vec::len)
    }

    /// Messages per topic.
    pub fn messages_by_topic(&self) -> BTreeMap<String, usize> {
        self.by_topic
            .iter()
            .map(|(k, v)| (k.clone(), v.len()))
            .collect()
    }

    /// The topic of a message.
    pub fn topic_name(&self, m: &MessageRef) -> &str {
        self.topics
            .get(m.topic as usize)
            .map_or("", |t| t.name.as_str())
    }

    /// The decoded value if the open already decoded it (small topics of a swinglab file).
    pub fn cached<'a>(&self, m: &'a MessageRef) -> Option<&'a Value> {
        m.value.as_deref()
    }

    /// Decodes one message (from the cache, or from the file for bulky topics).
    pub fn load(&self, m: &MessageRef) -> Result<Value, ReadError> {
        if let Some(v) = &m.value {
            return Ok((**v).clone());
        }
        let mut r = self.raw_reader()?;
        self.load_with(&mut r, m)
    }

    /// Every message of `topic` (all topics if `None`) as (topic, log_time_ns, value), decoded
    /// one at a time with a single open file.
    pub fn iter(
        &self,
        topic: Option<&str>,
    ) -> impl Iterator<Item = Result<(&str, u64, Value), ReadError>> + '_ {
        let idx: Vec<usize> = match topic {
            Some(t) => self.by_topic.get(t).cloned().unwrap_or_default(),
            None => (0..self.messages.len()).collect(),
        };
        self.iter_indices(idx)
    }

    /// [`Recording::iter`] over several topics, interleaved in the file's order (a command and
    /// the events it caused, say).
    pub fn iter_topics(
        &self,
        topics: &[&str],
    ) -> impl Iterator<Item = Result<(&str, u64, Value), ReadError>> + '_ {
        let mut idx: Vec<usize> = topics
            .iter()
            .flat_map(|t| self.by_topic.get(*t).cloned().unwrap_or_default())
            .collect();
        idx.sort_unstable();
        idx.dedup();
        self.iter_indices(idx)
    }

    /// The messages at these indices of `messages`, decoded one at a time with one open file.
    fn iter_indices(
        &self,
        idx: Vec<usize>,
    ) -> impl Iterator<Item = Result<(&str, u64, Value), ReadError>> + '_ {
        let mut reader: Option<Result<RawReader, ()>> = None;
        idx.into_iter().map(move |i| {
            let m = &self.messages[i];
            let name = self.topic_name(m);
            if let Some(v) = &m.value {
                return Ok((name, m.log_time_ns, (**v).clone()));
            }
            if reader.is_none() {
                reader = Some(self.raw_reader().map_err(|_| ()));
            }
            match reader.as_mut() {
                Some(Ok(r)) => self.load_with(r, m).map(|v| (name, m.log_time_ns, v)),
                _ => self.load(m).map(|v| (name, m.log_time_ns, v)),
            }
        })
    }

    /// The last decoded message of a topic, if any.
    pub fn last_value(&self, topic: &str) -> Option<Value> {
        let list = self.topic_messages(topic);
        let m = list.last()?;
        self.load(m).ok()
    }

    /// The review timeline: one step per `/hitter/hit` and per `/pitcher/iterate`, in file
    /// order. Step `k` covers every message from the start of the file up to (not including)
    /// step `k + 1`'s message, so its views are the session as it was after that step.
    pub fn timeline(&self) -> Vec<Step> {
        self.messages
            .iter()
            .enumerate()
            .filter_map(|(i, m)| {
                let kind = match self.topic_name(m) {
                    "/hitter/hit" => StepKind::Hit,
                    "/pitcher/iterate" => StepKind::Iteration,
                    _ => return None,
                };
                Some(Step {
                    kind,
                    message: i,
                    log_time_ns: m.log_time_ns,
                })
            })
            .collect()
    }

    /// The last message of `topic` among the first `end` messages (file order), e.g. the fit,
    /// signal or spectrum in force at a timeline step (`end` = the next step's `message`).
    pub fn last_before(&self, topic: &str, end: usize) -> Option<&MessageRef> {
        let list = self.by_topic.get(topic)?;
        let n = list.partition_point(|&i| i < end);
        n.checked_sub(1).map(|j| &self.messages[list[j]])
    }

    /// The messages of `topic` among the first `end` messages (e.g. the hit table at a step).
    pub fn topic_messages_before(&self, topic: &str, end: usize) -> Vec<&MessageRef> {
        let Some(list) = self.by_topic.get(topic) else {
            return Vec::new();
        };
        let n = list.partition_point(|&i| i < end);
        list[..n].iter().map(|&i| &self.messages[i]).collect()
    }

    /// Where step `k` of `timeline` ends (exclusive message index).
    pub fn step_end(&self, timeline: &[Step], k: usize) -> usize {
        timeline
            .get(k + 1)
            .map_or(self.messages.len(), |s| s.message)
    }

    /// Rough bytes held by the index and the decoded values (for the benchmark).
    pub fn approx_memory_bytes(&self) -> usize {
        fn value_bytes(v: &Value) -> usize {
            std::mem::size_of::<Value>()
                + match v {
                    Value::String(s) => s.capacity(),
                    Value::Array(a) => a.iter().map(value_bytes).sum(),
                    Value::Object(o) => o.iter().map(|(k, v)| k.len() + 32 + value_bytes(v)).sum(),
                    _ => 0,
                }
        }
        let refs = self.messages.capacity() * std::mem::size_of::<MessageRef>();
        let values: usize = self
            .messages
            .iter()
            .filter_map(|m| m.value.as_deref())
            .map(value_bytes)
            .sum();
        let topic_idx: usize = self
            .by_topic
            .values()
            .map(|v| v.capacity() * std::mem::size_of::<usize>())
            .sum();
        refs + values + topic_idx + self.chunks.capacity() * std::mem::size_of::<ChunkInfo>()
    }

    /// Whether this is a readable swinglab recording of this schema version.
    pub fn is_swinglab(&self) -> bool {
        self.origin == Origin::Swinglab
    }

    /// A one-line status for the review console, e.g.
    /// `truncated at byte 1234: … — 120 messages recovered`.
    pub fn status_line(&self) -> String {
        let n = self.messages.len();
        match &self.status {
            Status::Finished => format!("finished — {n} messages"),
            Status::Recovered { kept, dropped } => format!(
                "recovered file ({kept} messages kept, {dropped} dropped by recover) — {n} messages"
            ),
            Status::Truncated { at_byte, reason } => format!(
                "truncated at byte {at_byte} of {}: {reason} — {n} messages recovered",
                self.file_len
            ),
        }
    }
}
