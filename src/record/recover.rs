//! `swinglab recover IN OUT`: rewrites a truncated, unfinished or damaged recording into a
//! valid, indexed (finished) MCAP file.
//!
//! Everything a CRC vouches for is kept: every complete chunk whose CRC checks out (zstd, lz4
//! or uncompressed, also one whose outer length field is damaged but whose own header locates
//! it), with its schemas, channels (same IDs), messages (same sequence numbers and times), the
//! metadata records and the attachments (whose CRC checks out). Dropped: chunks with a bad CRC
//! or that do not decode, the broken tail (an unclosed or cut chunk), damaged byte ranges, and
//! messages whose channel definition was lost. The output is written like a recording (zstd
//! chunks) and also carries a metadata record `swinglab.recovered` with the counts, so review
//! reports the file as recovered.
//!
//! Exit codes (like the mcap CLI's `recover`): 0 nothing of the input was lost (a finished
//! input, or one that ends cleanly after a record or in its summary section), 3 some data was
//! lost ([`RecoverReport::losses`]: a chunk, record or byte range that held data was skipped,
//! the data section's CRC or the Statistics record disagree with what was read), 1 nothing
//! could be read (no message kept).

use super::reader::ReadError;
use super::scan::{self, Item, ScanEnd};
use super::writer::write_options;
use mcap::records::{MessageHeader, Metadata};
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Name of the metadata record `recover` adds to its output.
pub const RECOVERED_METADATA_NAME: &str = "swinglab.recovered";

/// Errors of `recover`.
#[derive(Debug, thiserror::Error)]
pub enum RecoverError {
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: writing the recovered file failed: {source}")]
    Write {
        path: PathBuf,
        #[source]
        source: mcap::McapError,
    },
    #[error("refusing to overwrite the input file {0} (give another OUT)")]
    SameFile(PathBuf),
}

/// What `recover` did.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RecoverReport {
    pub kept: u64,
    /// Messages known to be dropped (bad chunks, broken tail, lost channels).
    pub dropped: u64,
    /// Chunks skipped for a bad CRC or malformed records.
    pub skipped_chunks: u64,
    /// Where the input broke, and why (`None`: it ended cleanly).
    pub broke_at: Option<(u64, String)>,
    /// Bytes of the input after the last record read whole.
    pub lost_bytes: u64,
    /// The input was already a finished file.
    pub input_finished: bool,
    /// A record holding data (a chunk, message, schema, channel, metadata) was cut.
    pub data_record_cut: bool,
    /// Damaged bytes in the middle of the input, skipped up to the next intact chunk (what
    /// they held is unknown, so it counts as lost).
    pub damaged_bytes: u64,
    /// Attachments copied.
    pub attachments: u64,
    /// What was lost, one sentence each (empty: nothing).
    pub losses: Vec<String>,
    pub warnings: Vec<String>,
}

impl RecoverReport {
    /// 0 nothing lost, 3 some lost, 1 nothing readable (no message kept).
    pub fn exit_code(&self) -> u8 {
        if self.kept == 0 {
            1
        } else if !self.losses.is_empty() || self.dropped > 0 {
            3
        } else {
            0
        }
    }

    /// A human summary, e.g. for the CLI.
    pub fn describe(&self) -> String {
        let mut s = format!("kept {} messages, dropped {}", self.kept, self.dropped);
        if self.attachments > 0 {
            s.push_str(&format!(", {} attachment(s) kept", self.attachments));
        }
        if self.skipped_chunks > 0 {
            s.push_str(&format!(
                " ({} chunks skipped for bad CRC or malformed records)",
                self.skipped_chunks
            ));
        }
        if self.damaged_bytes > 0 {
            s.push_str(&format!(
                "; {} damaged bytes skipped to the next intact chunk",
                self.damaged_bytes
            ));
        }
        match &self.broke_at {
            Some((at, why)) => s.push_str(&format!(
                "; the input broke at byte {at}: {why} ({} bytes after it discarded)",
                self.lost_bytes
            )),
            None if self.input_finished => s.push_str("; the input was already finished"),
            None => s.push_str("; the input ended cleanly after its last chunk (unfinished)"),
        }
        s
    }
}

#[derive(Default)]
struct Defs {
    schemas: BTreeMap<u16, (String, String, Vec<u8>)>,
    channels: BTreeMap<u16, (u16, String, String, BTreeMap<String, String>)>,
}

impl scan::Visitor for Defs {
    fn item(&mut self, item: Item<'_>) {
        match item {
            Item::Schema {
                id,
                name,
                encoding,
                data,
            } => {
                self.schemas
                    .entry(id)
                    .or_insert_with(|| (name.to_string(), encoding.to_string(), data.to_vec()));
            }
            Item::Channel {
                id,
                schema_id,
                topic,
                message_encoding,
                metadata,
            } => {
                self.channels.entry(id).or_insert_with(|| {
                    (
                        schema_id,
                        topic.to_string(),
                        message_encoding.to_string(),
                        metadata,
                    )
                });
            }
            _ => {}
        }
    }
}

struct Copier<'a> {
    out: &'a mut mcap::Writer<BufWriter<File>>,
    /// Channels that were copied, and whether their messages are JSON.
    known: &'a HashMap<u16, bool>,
    kept: u64,
    orphans: u64,
    /// Messages dropped because their JSON does not parse: a damaged record outside a chunk
    /// (no CRC protects it, e.g. a message index whose opcode was flipped into a message).
    invalid: u64,
    error: Option<mcap::McapError>,
    library: Option<String>,
    metadata: Vec<Metadata>,
    attachments: u64,
}

impl scan::Visitor for Copier<'_> {
    fn item(&mut self, item: Item<'_>) {
        if self.error.is_some() {
            return;
        }
        match item {
            Item::Message {
                channel_id,
                sequence,
                log_time,
                publish_time,
                data,
                ..
            } => {
                let Some(&json) = self.known.get(&channel_id) else {
                    self.orphans += 1;
                    return;
                };
                if json && serde_json::from_slice::<serde::de::IgnoredAny>(data).is_err() {
                    self.invalid += 1;
                    return;
                }
                let header = MessageHeader {
                    channel_id,
                    sequence,
                    log_time,
                    publish_time,
                };
                match self.out.write_to_known_channel(&header, data) {
                    Ok(()) => self.kept += 1,
                    Err(e) => self.error = Some(e),
                }
            }
            Item::Metadata { name, entries } => self.metadata.push(Metadata {
                name: name.to_string(),
                metadata: entries,
            }),
            Item::Attachment {
                log_time,
                create_time,
                name,
                media_type,
                data,
                ..
            } => {
                let a = mcap::Attachment {
                    log_time,
                    create_time,
                    name: name.to_string(),
                    media_type: media_type.to_string(),
                    data: std::borrow::Cow::Borrowed(data),
                };
                match self.out.attach(&a) {
                    Ok(()) => self.attachments += 1,
                    Err(e) => self.error = Some(e),
                }
            }
            Item::Header { library, .. } => self.library = Some(library.to_string()),
            _ => {}
        }
    }
}

fn open_src(path: &Path) -> Result<(BufReader<File>, u64), RecoverError> {
    let io = |e| ReadError::Io {
        path: path.to_path_buf(),
        source: e,
    };
    super::reader::check_regular_file(path)?;
    let f = File::open(path).map_err(io)?;
    let len = f.metadata().map_err(io)?.len();
    Ok((BufReader::with_capacity(1 << 20, f), len))
}

/// Rewrites `input` into a finished, indexed `output`. See the module docs.
pub fn recover(input: &Path, output: &Path) -> Result<RecoverReport, RecoverError> {
    // the same file under another name too (a hard link): creating OUT would truncate IN
    if super::same_file(input, output) {
        return Err(RecoverError::SameFile(input.to_path_buf()));
    }
    let name = input.display().to_string();
    // Pass 1: every schema and channel definition the file still holds (a chunk may use a
    // channel defined later, or only in the summary section).
    let mut defs = Defs::default();
    let (mut src, len) = open_src(input)?;
    scan::scan(&mut src, len, &name, &mut defs)?;

    let werr = |e| RecoverError::Write {
        path: output.to_path_buf(),
        source: e,
    };
    let file = File::create(output).map_err(|e| RecoverError::Io {
        path: output.to_path_buf(),
        source: e,
    })?;
    let mut out = write_options(super::writer::Compression::default())
        .create(BufWriter::new(file))
        .map_err(werr)?;
    let mut warnings = Vec::new();
    for (id, (name, enc, data)) in &defs.schemas {
        if *id == 0 {
            continue;
        }
        if let Err(e) = out.add_schema_with_id(*id, name, enc, data) {
            warnings.push(format!("schema {id} `{name}` not copied: {e}"));
        }
    }
    let mut known = HashMap::new();
    for (id, (schema_id, topic, enc, meta)) in &defs.channels {
        let sid = if defs.schemas.contains_key(schema_id) {
            *schema_id
        } else {
            if *schema_id != 0 {
                warnings.push(format!(
                    "channel `{topic}`: its schema {schema_id} was lost; copied without a schema"
                ));
            }
            0
        };
        match out.add_channel_with_id(*id, sid, topic, enc, meta) {
            Ok(_) => {
                known.insert(*id, enc == "json");
            }
            Err(e) => warnings.push(format!("channel {id} `{topic}` not copied: {e}")),
        }
    }

    // Pass 2: copy the messages of every trusted chunk.
    let (mut src, len) = open_src(input)?;
    let mut copier = Copier {
        out: &mut out,
        known: &known,
        kept: 0,
        orphans: 0,
        invalid: 0,
        error: None,
        library: None,
        metadata: Vec::new(),
        attachments: 0,
    };
    let rep = scan::scan(&mut src, len, &name, &mut copier)?;
    if let Some(e) = copier.error.take() {
        return Err(werr(e));
    }
    let kept = copier.kept;
    let orphans = copier.orphans;
    let invalid = copier.invalid;
    let metadata = std::mem::take(&mut copier.metadata);
    let source_library = copier.library.take();
    let attachments = copier.attachments;
    for m in &metadata {
        out.write_metadata(m).map_err(werr)?;
    }
    warnings.extend(rep.warnings.iter().cloned());
    let mut losses = rep.losses.clone();
    if orphans > 0 {
        let what = format!("{orphans} messages dropped: their channel definition was lost");
        warnings.push(what.clone());
        losses.push(what);
    }
    if invalid > 0 {
        let what = format!(
            "{invalid} messages dropped: their JSON does not parse (damaged outside a chunk)"
        );
        warnings.push(what.clone());
        losses.push(what);
    }
    for d in &rep.damage {
        if !warnings.contains(d) {
            warnings.push(d.clone());
        }
    }
    let broke_at = match &rep.end {
        ScanEnd::Broken { at_byte, reason } => Some((*at_byte, reason.clone())),
        _ => None,
    };
    let data_record_cut =
        matches!(
            rep.broken_opcode,
            Some(
                mcap::records::op::CHUNK
                    | mcap::records::op::MESSAGE
                    | mcap::records::op::SCHEMA
                    | mcap::records::op::CHANNEL
                    | mcap::records::op::METADATA
            )
        ) || (broke_at.is_some() && rep.broken_opcode.is_none() && !rep.data_end_seen);
    let report = RecoverReport {
        kept,
        dropped: rep.skipped_messages + rep.tail_messages + orphans + invalid,
        skipped_chunks: rep.chunks.iter().filter(|c| c.skipped).count() as u64,
        lost_bytes: rep.file_len.saturating_sub(rep.valid_end),
        broke_at,
        input_finished: rep.end == ScanEnd::Finished,
        data_record_cut,
        damaged_bytes: rep.damaged_bytes,
        attachments,
        losses,
        warnings,
    };
    let mut entries = BTreeMap::new();
    entries.insert("source".to_string(), name);
    entries.insert("kept".to_string(), report.kept.to_string());
    entries.insert("dropped".to_string(), report.dropped.to_string());
    entries.insert("lost_bytes".to_string(), report.lost_bytes.to_string());
    if let Some(lib) = source_library {
        entries.insert("source_library".to_string(), lib);
    }
    if let Some((at, why)) = &report.broke_at {
        entries.insert("broke_at_byte".to_string(), at.to_string());
        entries.insert("broke_because".to_string(), why.clone());
    }
    out.write_metadata(&Metadata {
        name: RECOVERED_METADATA_NAME.to_string(),
        metadata: entries,
    })
    .map_err(werr)?;
    out.finish().map_err(werr)?;
    out.into_inner().flush().map_err(|e| RecoverError::Io {
        path: output.to_path_buf(),
        source: e,
    })?;
    Ok(report)
}
