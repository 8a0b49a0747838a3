//! A defensive, record-level scan of an MCAP file, shared by the reader and `recover`.
//!
//! Why our own scan rather than `mcap::MessageStream`: mcap 0.26 checks chunk CRCs only with
//! `read::Options::ValidateChunkCrcs`, and then (`validate_chunk_crcs`, not `prevalidate`) it
//! reports `BadChunkCrc` *after* it has yielded the chunk's messages, so a corrupt chunk's
//! messages would already be in the views. Its record parsers (binrw) also reserve as many
//! bytes as a length field claims before reading, so a flipped length byte can ask for
//! gigabytes. This scan
//! - reads each record behind its length, checking the length against the bytes that remain;
//! - decompresses `zstd` and `lz4` chunks with the codec crates mcap itself uses, within a byte
//!   budget ([`MAX_UNCOMPRESSED_CHUNK`]: a damaged `uncompressed_size`, or a chunk that inflates
//!   without end, is capped and reported, never allocated);
//! - checks a chunk's CRC (over its uncompressed records) *before* any of its records is
//!   delivered, and skips a bad chunk with a warning (counting the message records it held, or
//!   the count its message index records give when the chunk cannot be decoded);
//! - salvages a chunk whose outer record length is damaged when the chunk's own header locates
//!   its records and its CRC vouches for them;
//! - parses the records it needs (header, schema, channel, message, chunk, metadata,
//!   attachment, statistics, footer) itself, bounds-checked, without panicking on any input;
//! - checks the data section CRC (data end record) and the summary section CRC (footer), and
//!   cross-checks what it read against the file's Statistics record;
//! - stops at the first record that runs past the end of the file (a truncated file, or an
//!   unclosed chunk, whose placeholder length is `u64::MAX`), reports the byte offset, and
//!   counts the complete message records in the broken tail (they are dropped: no CRC vouches
//!   for them).
//!
//! What it found is split in two lists of [`ScanReport`]: [`ScanReport::losses`] (a chunk,
//! record or byte range that held or may have held data was skipped) and
//! [`ScanReport::damage`] (the file is damaged, but nothing that holds data was lost: a
//! repaired length field, a damaged summary section, an index that disagrees with a chunk its
//! CRC vouches for). `recover` exits 3 on a loss; `review --summary`, `export` and replay exit
//! 3 on either (and on a file that is not finished).

use super::reader::ReadError;
use mcap::records::op;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::{Read, Seek, SeekFrom};

/// The MCAP magic: `\x89MCAP0\r\n`.
pub const MAGIC: &[u8] = mcap::MAGIC;

/// Records (other than chunks) longer than this are treated as damage: swinglab never writes
/// one (the largest is a session's profile text), and the limit keeps a flipped length byte
/// from allocating the whole file.
const MAX_RECORD_LEN: u64 = 64 << 20;
/// The decompression budget of one chunk, and the largest chunk record read: 256 MiB, 256× the
/// chunk size of mcap's writer (1 MiB, `WriteOptions::DEFAULT_CHUNK_SIZE`) and of
/// `mcap compress` (1 MiB, `--chunk-size`). A chunk that claims or inflates to more is skipped
/// as damage and reported.
pub const MAX_UNCOMPRESSED_CHUNK: u64 = 256 << 20;
const MAX_CHUNK_LEN: u64 = MAX_UNCOMPRESSED_CHUNK;
/// Bytes of a broken tail examined to count the message records it held.
const MAX_TAIL_SCAN: u64 = 64 << 20;
const OPCODE_LEN: u64 = 9;
/// Fixed part of a chunk header: start, end, uncompressed size, CRC, compression string length,
/// compressed size (the compression string itself follows the length).
const CHUNK_HEADER_FIXED: u64 = 8 + 8 + 8 + 4 + 4 + 8;
/// The compressions this reader decodes (MCAP spec: "", "zstd", "lz4").
const COMPRESSIONS: [&str; 3] = ["", "zstd", "lz4"];

/// One item found in the file, delivered in file order (a chunk's items only once its CRC
/// checked out).
#[derive(Debug)]
pub enum Item<'a> {
    Header {
        profile: &'a str,
        library: &'a str,
    },
    Schema {
        id: u16,
        name: &'a str,
        encoding: &'a str,
        data: &'a [u8],
    },
    Channel {
        id: u16,
        schema_id: u16,
        topic: &'a str,
        message_encoding: &'a str,
        metadata: BTreeMap<String, String>,
    },
    Message {
        channel_id: u16,
        sequence: u32,
        log_time: u64,
        publish_time: u64,
        data: &'a [u8],
        /// Where `data` is: the absolute file offset for a message outside chunks or in an
        /// uncompressed chunk; the offset within the chunk's decompressed records for a
        /// compressed chunk (see [`ChunkInfo::compression`]).
        offset: u64,
        /// Index of the chunk (in file order, counting skipped chunks), `None` outside chunks.
        chunk: Option<u32>,
    },
    Metadata {
        name: &'a str,
        entries: BTreeMap<String, String>,
    },
    Attachment {
        log_time: u64,
        create_time: u64,
        name: &'a str,
        media_type: &'a str,
        data: &'a [u8],
        /// Absolute file offset of `data`.
        offset: u64,
    },
}

/// How the scan ended.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ScanEnd {
    /// Footer and end magic found.
    Finished,
    /// The file ends cleanly after a complete record, but without summary and footer: the
    /// writer was stopped after a flush and never finished.
    Unfinished { at_byte: u64 },
    /// The file breaks at `at_byte` (a record runs past the end, an unclosed chunk, garbage).
    Broken { at_byte: u64, reason: String },
}

/// A chunk found in the file.
#[derive(Clone, Debug)]
pub struct ChunkInfo {
    pub offset: u64,
    pub length: u64,
    pub message_start_time: u64,
    pub message_end_time: u64,
    /// Message records counted in the chunk (0 when it could not be decoded).
    pub messages: u64,
    /// Messages the chunk's message index records list (`None`: no index followed it).
    pub indexed_messages: Option<u64>,
    pub skipped: bool,
    /// `""` (uncompressed), `"zstd"` or `"lz4"`.
    pub compression: String,
    /// File offset and length of the chunk's (compressed) records.
    pub records_offset: u64,
    pub records_len: u64,
    /// Length of the decompressed records.
    pub uncompressed_len: u64,
}

impl ChunkInfo {
    /// Messages lost when the chunk is skipped: what it held, or what its index says.
    fn lost_messages(&self) -> u64 {
        self.messages.max(self.indexed_messages.unwrap_or(0))
    }
}

/// The Statistics record of the summary section.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Statistics {
    pub message_count: u64,
    pub schema_count: u16,
    pub channel_count: u32,
    pub attachment_count: u32,
    pub metadata_count: u32,
    pub chunk_count: u32,
    pub channel_message_counts: BTreeMap<u16, u64>,
}

/// What the scan found besides the items.
#[derive(Clone, Debug)]
pub struct ScanReport {
    pub end: ScanEnd,
    pub file_len: u64,
    /// Offset just past the last record that was read whole.
    pub valid_end: u64,
    pub warnings: Vec<String>,
    pub chunks: Vec<ChunkInfo>,
    /// Message records in skipped (bad-CRC, undecodable, malformed) chunks.
    pub skipped_messages: u64,
    /// Complete message records found in the broken tail (dropped).
    pub tail_messages: u64,
    /// The data-end record was reached (the summary section follows).
    pub data_end_seen: bool,
    /// Opcode of the record the file broke in (`None`: a clean end, or a cut record header).
    pub broken_opcode: Option<u8>,
    /// Bytes skipped in the middle of the file: damage after which the scan found the next
    /// intact chunk (its CRC checks out) and went on.
    pub damaged_bytes: u64,
    /// Records outside chunks that were skipped: malformed, an attachment with a bad CRC, a
    /// reserved (unknown) opcode in the data section.
    pub bad_records: u64,
    /// Messages delivered.
    pub messages: u64,
    /// Messages delivered per channel ID.
    pub channel_messages: BTreeMap<u16, u64>,
    /// Attachments delivered.
    pub attachments: u64,
    /// The Statistics record, if the summary held one.
    pub statistics: Option<Statistics>,
    /// The file breaks in a message index record that is only cut (what remains of it is a
    /// valid start of the index of the chunk before it): no data record was lost.
    pub benign_break: bool,
    /// Data lost: a chunk, record or byte range that held (or may have held) data was
    /// skipped. Empty: everything the file holds was delivered.
    pub losses: Vec<String>,
    /// Damage that lost no data (repaired, or in records that hold none).
    pub damage: Vec<String>,
}

/// Receives the items of a scan.
pub trait Visitor {
    fn item(&mut self, item: Item<'_>);
}

impl<F: FnMut(Item<'_>)> Visitor for F {
    fn item(&mut self, item: Item<'_>) {
        self(item)
    }
}

/// A bounds-checked little-endian cursor.
struct Cur<'a> {
    b: &'a [u8],
}

impl<'a> Cur<'a> {
    fn new(b: &'a [u8]) -> Self {
        Self { b }
    }
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        if self.b.len() < n {
            return None;
        }
        let (h, t) = self.b.split_at(n);
        self.b = t;
        Some(h)
    }
    fn u16(&mut self) -> Option<u16> {
        Some(u16::from_le_bytes(self.take(2)?.try_into().ok()?))
    }
    fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }
    fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }
    fn bytes32(&mut self) -> Option<&'a [u8]> {
        let n = usize::try_from(self.u32()?).ok()?;
        self.take(n)
    }
    fn bytes64(&mut self) -> Option<&'a [u8]> {
        let n = usize::try_from(self.u64()?).ok()?;
        self.take(n)
    }
    fn str(&mut self) -> Option<&'a str> {
        std::str::from_utf8(self.bytes32()?).ok()
    }
    fn map(&mut self) -> Option<BTreeMap<String, String>> {
        let mut inner = Cur::new(self.bytes32()?);
        let mut m = BTreeMap::new();
        while !inner.b.is_empty() {
            let k = inner.str()?;
            let v = inner.str()?;
            if m.insert(k.to_string(), v.to_string()).is_some() {
                return None;
            }
        }
        Some(m)
    }
    fn rest(&mut self) -> &'a [u8] {
        std::mem::take(&mut self.b)
    }
    fn consumed(&self, of: &[u8]) -> usize {
        of.len() - self.b.len()
    }
}

struct ChunkHeader<'a> {
    start: u64,
    end: u64,
    uncompressed_size: u64,
    crc: u32,
    compression: &'a str,
    records: &'a [u8],
    /// Offset of `records` within the chunk body.
    records_at: usize,
}

/// Parses a chunk body. The records must fill the body exactly (`compressed_size` = what
/// follows the header): a body of another length is a damaged chunk or a damaged length field.
fn parse_chunk_header(body: &[u8]) -> Option<ChunkHeader<'_>> {
    let mut c = Cur::new(body);
    let start = c.u64()?;
    let end = c.u64()?;
    let uncompressed_size = c.u64()?;
    let crc = c.u32()?;
    let compression = c.str()?;
    let compressed_size = usize::try_from(c.u64()?).ok()?;
    let records_at = c.consumed(body);
    if body.len() - records_at != compressed_size {
        return None;
    }
    let records = c.take(compressed_size)?;
    Some(ChunkHeader {
        start,
        end,
        uncompressed_size,
        crc,
        compression,
        records,
        records_at,
    })
}

/// The body length a chunk's own header implies (header fields + `compressed_size`), from the
/// first bytes of its body. `None` when the header does not parse or the sum overflows.
fn chunk_len_from_header(prefix: &[u8]) -> Option<u64> {
    let mut c = Cur::new(prefix);
    c.take(8 + 8 + 8 + 4)?;
    let compression = c.str()?;
    if !COMPRESSIONS.contains(&compression) {
        return None;
    }
    let compressed = c.u64()?;
    (c.consumed(prefix) as u64).checked_add(compressed)
}

/// Splits a run of records into (opcode, body, offset of body within `buf`); stops at the
/// first record that does not fit (returned as `Err(offset)`).
fn records(buf: &[u8]) -> impl Iterator<Item = Result<(u8, &[u8], usize), usize>> {
    let mut at = 0usize;
    let mut failed = false;
    std::iter::from_fn(move || {
        if failed || at >= buf.len() {
            return None;
        }
        let rest = &buf[at..];
        if rest.len() < OPCODE_LEN as usize {
            failed = true;
            return Some(Err(at));
        }
        let opcode = rest[0];
        let len = u64::from_le_bytes(rest[1..9].try_into().unwrap_or([0xff; 8]));
        let avail = (rest.len() - OPCODE_LEN as usize) as u64;
        if len > avail {
            failed = true;
            return Some(Err(at));
        }
        let len = len as usize;
        let body = &rest[OPCODE_LEN as usize..OPCODE_LEN as usize + len];
        let body_at = at + OPCODE_LEN as usize;
        at = body_at + len;
        Some(Ok((opcode, body, body_at)))
    })
}

fn count_messages(buf: &[u8]) -> u64 {
    records(buf)
        .filter(|r| matches!(r, Ok((op::MESSAGE, _, _))))
        .count() as u64
}

fn opcode_name(opcode: u8) -> String {
    match opcode {
        op::HEADER => "header".into(),
        op::FOOTER => "footer".into(),
        op::SCHEMA => "schema".into(),
        op::CHANNEL => "channel".into(),
        op::MESSAGE => "message".into(),
        op::CHUNK => "chunk".into(),
        op::MESSAGE_INDEX => "message index".into(),
        op::CHUNK_INDEX => "chunk index".into(),
        op::ATTACHMENT => "attachment".into(),
        op::ATTACHMENT_INDEX => "attachment index".into(),
        op::STATISTICS => "statistics".into(),
        op::METADATA => "metadata".into(),
        op::METADATA_INDEX => "metadata index".into(),
        op::SUMMARY_OFFSET => "summary offset".into(),
        op::DATA_END => "data end".into(),
        o => format!("opcode {o:#04x}"),
    }
}

/// Decompresses `input` (`compression` as named in a chunk header), reading at most `budget`
/// bytes of output and reserving at most `min(claimed, 16 MiB)` up front, so neither a damaged
/// `uncompressed_size` nor a chunk that inflates without end allocates more than the budget.
/// `partial`: keep what decoded before an error (a cut chunk) instead of failing.
fn decompress(
    compression: &str,
    input: &[u8],
    claimed: u64,
    budget: u64,
    partial: bool,
) -> Result<Vec<u8>, String> {
    fn read_bounded(
        r: &mut dyn Read,
        out: &mut Vec<u8>,
        budget: u64,
        partial: bool,
    ) -> Result<(), String> {
        let mut limited = r.take(budget.saturating_add(1));
        match limited.read_to_end(out) {
            Ok(_) => {}
            Err(_) if partial => {}
            Err(e) => return Err(format!("its data does not decode: {e}")),
        }
        if out.len() as u64 > budget {
            if partial {
                out.truncate(budget as usize);
            } else {
                return Err(format!(
                    "it decompresses to more than the reader's budget of {} MiB per chunk",
                    budget >> 20
                ));
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    let reserve = claimed.min(budget).min(16 << 20) as usize;
    out.try_reserve(reserve)
        .map_err(|_| "out of memory for the decompressed chunk".to_string())?;
    match compression {
        // One call into a reused context when the claimed size is plausible: 64× the input
        // bounds what zstd makes of real JSON chunks (2–4×); a larger claim, a wrong one, or
        // data that does not decode fall back to the bounded stream below, which says why.
        "zstd"
            if claimed <= budget
                && claimed <= (input.len() as u64).saturating_mul(64) + (64 << 10)
                && zstd_bulk(input, claimed as usize, &mut out) =>
        {
            debug_assert_eq!(out.len() as u64, claimed);
        }
        "zstd" => {
            out.clear();
            let mut d = zstd::stream::read::Decoder::with_buffer(input)
                .map_err(|e| format!("the zstd decoder did not start: {e}"))?;
            read_bounded(&mut d, &mut out, budget, partial)?;
        }
        "lz4" => {
            let mut d = lz4::Decoder::new(input)
                .map_err(|e| format!("its lz4 frame header does not decode: {e}"))?;
            read_bounded(&mut d, &mut out, budget, partial)?;
        }
        "" => out.extend_from_slice(&input[..input.len().min(budget as usize)]),
        other => {
            return Err(format!(
                "its compression `{}` is not one this reader knows (\"\", \"zstd\", \"lz4\")",
                other.escape_default()
            ));
        }
    }
    Ok(out)
}

/// Decompresses a zstd chunk of exactly `size` bytes into `out` with a decompression context
/// reused across chunks (creating one per chunk was 5 % of opening a 10 000-hit file).
/// `false`: it did not decode to exactly `size` bytes (`out` is then in an unspecified state).
fn zstd_bulk(input: &[u8], size: usize, out: &mut Vec<u8>) -> bool {
    thread_local! {
        static DCTX: std::cell::RefCell<Option<zstd::bulk::Decompressor<'static>>> =
            const { std::cell::RefCell::new(None) };
    }
    out.clear();
    if out.try_reserve_exact(size).is_err() {
        return false;
    }
    DCTX.with(|cell| {
        let Ok(mut slot) = cell.try_borrow_mut() else {
            return false;
        };
        if slot.is_none() {
            *slot = zstd::bulk::Decompressor::new().ok();
        }
        let Some(d) = slot.as_mut() else {
            return false;
        };
        // zstd writes into the vector's spare capacity only, and fails when it is too small.
        matches!(d.decompress_to_buffer(input, out), Ok(n) if n == size)
    })
}

/// Parses one schema/channel/message record into an item. `None`: malformed.
fn parse_item<'a>(
    opcode: u8,
    body: &'a [u8],
    body_offset: u64,
    chunk: Option<u32>,
) -> Option<Item<'a>> {
    let mut c = Cur::new(body);
    Some(match opcode {
        op::SCHEMA => Item::Schema {
            id: c.u16()?,
            name: c.str()?,
            encoding: c.str()?,
            data: c.bytes32()?,
        },
        op::CHANNEL => Item::Channel {
            id: c.u16()?,
            schema_id: c.u16()?,
            topic: c.str()?,
            message_encoding: c.str()?,
            metadata: c.map()?,
        },
        op::MESSAGE => {
            let channel_id = c.u16()?;
            let sequence = c.u32()?;
            let log_time = c.u64()?;
            let publish_time = c.u64()?;
            Item::Message {
                channel_id,
                sequence,
                log_time,
                publish_time,
                data: c.rest(),
                offset: body_offset + 22,
                chunk,
            }
        }
        _ => return None,
    })
}

/// Parses an attachment record and checks its CRC. `Err`: why it was skipped.
fn parse_attachment(body: &[u8], body_offset: u64) -> Result<Item<'_>, String> {
    let mut c = Cur::new(body);
    let parsed = (|| {
        let log_time = c.u64()?;
        let create_time = c.u64()?;
        let name = c.str()?;
        let media_type = c.str()?;
        let data = c.bytes64()?;
        let data_at = c.consumed(body) - data.len();
        let covered = c.consumed(body);
        let crc = c.u32()?;
        if !c.b.is_empty() {
            return None;
        }
        Some((
            log_time,
            create_time,
            name,
            media_type,
            data,
            data_at,
            covered,
            crc,
        ))
    })();
    let Some((log_time, create_time, name, media_type, data, data_at, covered, crc)) = parsed
    else {
        return Err("malformed attachment record".into());
    };
    if crc != 0 {
        let calculated = crc32fast::hash(&body[..covered]);
        if calculated != crc {
            return Err(format!(
                "attachment `{}`: bad CRC (saved {crc:08X}, calculated {calculated:08X})",
                name.escape_default()
            ));
        }
    }
    Ok(Item::Attachment {
        log_time,
        create_time,
        name,
        media_type,
        data,
        offset: body_offset + data_at as u64,
    })
}

fn parse_statistics(body: &[u8]) -> Option<Statistics> {
    let mut c = Cur::new(body);
    let message_count = c.u64()?;
    let schema_count = c.u16()?;
    let channel_count = c.u32()?;
    let attachment_count = c.u32()?;
    let metadata_count = c.u32()?;
    let chunk_count = c.u32()?;
    let _start = c.u64()?;
    let _end = c.u64()?;
    let mut inner = Cur::new(c.bytes32()?);
    let mut channel_message_counts = BTreeMap::new();
    while !inner.b.is_empty() {
        let id = inner.u16()?;
        let n = inner.u64()?;
        channel_message_counts.insert(id, n);
    }
    Some(Statistics {
        message_count,
        schema_count,
        channel_count,
        attachment_count,
        metadata_count,
        chunk_count,
        channel_message_counts,
    })
}

/// Entries of a message index record. `None`: malformed.
fn message_index_entries(body: &[u8]) -> Option<u64> {
    let mut c = Cur::new(body);
    c.u16()?;
    let entries = c.bytes32()?;
    if !entries.len().is_multiple_of(16) || !c.b.is_empty() {
        return None;
    }
    Some(entries.len() as u64 / 16)
}

/// Whether `tail` (what the file still holds of a message index record claiming `len` body
/// bytes) is the start of a valid index of `chunk`: the channel and array length agree with
/// `len`, and every complete entry lies in the chunk (log time within its times, offset within
/// its records). A length field damaged into running past the end fails this on the first
/// entry that is really the next record.
fn cut_message_index(tail: &[u8], len: u64, chunk: &ChunkInfo) -> bool {
    if chunk.skipped {
        return false;
    }
    let mut c = Cur::new(tail);
    let (Some(_channel), Some(array_len)) = (c.u16(), c.u32()) else {
        return tail.len() < 6;
    };
    if u64::from(array_len) + 6 != len || !array_len.is_multiple_of(16) {
        return false;
    }
    while c.b.len() >= 16 {
        let (Some(t), Some(offset)) = (c.u64(), c.u64()) else {
            return false;
        };
        if t < chunk.message_start_time
            || t > chunk.message_end_time
            || offset >= chunk.uncompressed_len
        {
            return false;
        }
    }
    true
}

/// The source of a scan: any seekable reader of known length.
pub trait Source: Read + Seek {}
impl<T: Read + Seek> Source for T {}

fn read_exact_at(src: &mut dyn Source, buf: &mut Vec<u8>, n: u64) -> std::io::Result<()> {
    buf.clear();
    let n = usize::try_from(n).map_err(|_| std::io::Error::other("record too large"))?;
    buf.try_reserve_exact(n)
        .map_err(|_| std::io::Error::other("out of memory for record"))?;
    buf.resize(n, 0);
    src.read_exact(buf)
}

/// Running CRCs of the data section (from the magic up to the data end record) and of the
/// summary section (from its start through the footer's offsets), fed in file order.
struct Crcs {
    /// `None` once bytes were skipped (the CRC can no longer be checked).
    data: Option<crc32fast::Hasher>,
    summary: Option<crc32fast::Hasher>,
}

impl Crcs {
    fn feed(&mut self, bytes: &[u8]) {
        if let Some(h) = self.data.as_mut() {
            h.update(bytes);
        }
        if let Some(h) = self.summary.as_mut() {
            h.update(bytes);
        }
    }
    fn gap(&mut self) {
        self.data = None;
        self.summary = None;
    }
}

/// Counts of what was delivered, for the cross-check with the Statistics record.
#[derive(Default)]
struct Delivered {
    metadata: u64,
    chunks: u64,
}

/// Scans `src` (of length `file_len`), delivering items to `visitor`. Errors only for I/O and a
/// file that does not start with the MCAP magic; every kind of damage after the magic ends in a
/// [`ScanEnd`], warnings, and entries of [`ScanReport::losses`] / [`ScanReport::damage`].
pub fn scan(
    src: &mut dyn Source,
    file_len: u64,
    name: &str,
    visitor: &mut dyn Visitor,
) -> Result<ScanReport, ReadError> {
    let io = |e: std::io::Error| ReadError::Io {
        path: name.into(),
        source: e,
    };
    src.seek(SeekFrom::Start(0)).map_err(io)?;
    let mut magic = vec![0u8; MAGIC.len().min(file_len as usize)];
    src.read_exact(&mut magic).map_err(io)?;
    if magic != MAGIC {
        return Err(ReadError::NotMcap {
            path: name.into(),
            found: describe_start(&magic, file_len),
        });
    }
    let mut rep = ScanReport {
        end: ScanEnd::Unfinished { at_byte: 0 },
        file_len,
        valid_end: MAGIC.len() as u64,
        warnings: Vec::new(),
        chunks: Vec::new(),
        skipped_messages: 0,
        tail_messages: 0,
        data_end_seen: false,
        broken_opcode: None,
        damaged_bytes: 0,
        bad_records: 0,
        messages: 0,
        channel_messages: BTreeMap::new(),
        attachments: 0,
        statistics: None,
        benign_break: false,
        losses: Vec::new(),
        damage: Vec::new(),
    };
    let mut crcs = Crcs {
        data: Some(crc32fast::Hasher::new()),
        summary: None,
    };
    crcs.feed(MAGIC);
    let mut delivered = Delivered::default();
    let mut summary_crc_ok: Option<bool> = None;
    let mut pos = MAGIC.len() as u64;
    let mut body = Vec::new();
    let mut spare = Vec::new();
    let mut head = [0u8; OPCODE_LEN as usize];
    let mut unknown_warned = 0usize;
    // The chunk the message index records that follow belong to.
    let mut last_chunk: Option<usize> = None;
    loop {
        if pos == file_len {
            rep.end = ScanEnd::Unfinished { at_byte: pos };
            break;
        }
        let remaining = file_len - pos;
        if remaining < OPCODE_LEN {
            rep.end = ScanEnd::Broken {
                at_byte: pos,
                reason: format!("the file ends {remaining} bytes into a record header"),
            };
            break;
        }
        src.read_exact(&mut head).map_err(io)?;
        let opcode = head[0];
        let len = u64::from_le_bytes(head[1..9].try_into().unwrap_or([0xff; 8]));
        let avail = remaining - OPCODE_LEN;
        let body_at = pos + OPCODE_LEN;
        if opcode != op::MESSAGE_INDEX {
            last_chunk = None;
        }
        if opcode == op::CHUNK && !rep.data_end_seen {
            // A chunk whose length field disagrees with its own header: salvage it when the
            // header locates records that its CRC vouches for.
            let fits = len <= avail && len <= MAX_CHUNK_LEN;
            if fits {
                read_exact_at(src, &mut body, len).map_err(io)?;
            }
            let prefix_len = if fits {
                body.len()
            } else {
                avail.min(CHUNK_HEADER_FIXED + 16) as usize
            };
            let derived = if fits {
                chunk_len_from_header(&body[..prefix_len])
            } else {
                src.seek(SeekFrom::Start(body_at)).map_err(io)?;
                read_exact_at(src, &mut spare, prefix_len as u64).map_err(io)?;
                chunk_len_from_header(&spare)
            };
            if let Some(d) = derived.filter(|&d| d != len && d <= avail && d <= MAX_CHUNK_LEN) {
                let candidate: &[u8] = if fits && d <= len {
                    &body[..d as usize]
                } else {
                    src.seek(SeekFrom::Start(body_at)).map_err(io)?;
                    read_exact_at(src, &mut spare, d).map_err(io)?;
                    &spare
                };
                if verified_chunk(candidate) {
                    let index = rep.chunks.len();
                    let mut fixed = head;
                    fixed[1..9].copy_from_slice(&d.to_le_bytes());
                    scan_chunk(candidate, pos, body_at, d, index as u32, &mut rep, visitor);
                    feed_chunk(&mut crcs, &fixed, candidate, &rep.chunks[index]);
                    rep.damage.push(format!(
                        "chunk at byte {pos}: its record length field says {len} bytes but \
                         its header locates {d}; read by its header (the chunk's CRC checks \
                         out, the length field is damaged)"
                    ));
                    rep.warnings
                        .push(rep.damage.last().cloned().unwrap_or_default());
                    if !rep.chunks[index].skipped {
                        delivered.chunks += 1;
                    }
                    last_chunk = Some(index);
                    pos = body_at + d;
                    src.seek(SeekFrom::Start(pos)).map_err(io)?;
                    rep.valid_end = pos;
                    continue;
                }
            }
            if fits {
                if !(derived.is_none() || derived == Some(len)) {
                    // Restore the reader position after a look at a longer candidate.
                    src.seek(SeekFrom::Start(body_at + len)).map_err(io)?;
                }
                let index = rep.chunks.len();
                scan_chunk(&body, pos, body_at, len, index as u32, &mut rep, visitor);
                feed_chunk(&mut crcs, &head, &body, &rep.chunks[index]);
                if !rep.chunks[index].skipped {
                    delivered.chunks += 1;
                }
                last_chunk = Some(index);
                pos = body_at + len;
                rep.valid_end = pos;
                continue;
            }
            // The chunk does not fit: an unclosed chunk, a cut file, or a damaged length.
            if len == u64::MAX {
                rep.broken_opcode = Some(opcode);
                rep.end = ScanEnd::Broken {
                    at_byte: pos,
                    reason: "the chunk starting here was never closed (the writer stopped \
                             before its next flush)"
                        .into(),
                };
                rep.tail_messages = tail_count(src, pos, file_len, &mut body);
                break;
            }
        }
        let limit = if opcode == op::CHUNK {
            MAX_CHUNK_LEN
        } else {
            MAX_RECORD_LEN
        };
        if len > avail || len > limit {
            let reason = if len > avail {
                format!(
                    "a {} record of {len} bytes starts here but only {avail} bytes remain \
                     (the file was cut or is damaged)",
                    opcode_name(opcode)
                )
            } else {
                format!(
                    "a {} record claims an implausible length of {len} bytes (damaged)",
                    opcode_name(opcode)
                )
            };
            if let Some(q) = try_resync(src, pos, file_len, &mut body, &mut rep, &reason, name)? {
                crcs.gap();
                pos = q;
                continue;
            }
            rep.broken_opcode = Some(opcode);
            rep.end = ScanEnd::Broken {
                at_byte: pos,
                reason,
            };
            if opcode == op::CHUNK && len <= avail.saturating_add(MAX_CHUNK_LEN) {
                rep.tail_messages = tail_count(src, pos, file_len, &mut body);
            }
            if opcode == op::MESSAGE_INDEX
                && len <= MAX_RECORD_LEN
                && let Some(ci) = last_chunk
            {
                src.seek(SeekFrom::Start(body_at)).map_err(io)?;
                read_exact_at(src, &mut body, avail).map_err(io)?;
                rep.benign_break = cut_message_index(&body, len, &rep.chunks[ci]);
            }
            break;
        }
        let next = body_at + len;
        read_exact_at(src, &mut body, len).map_err(io)?;
        if opcode == op::DATA_END {
            // The data section CRC covers every byte before this record.
            let saved = Cur::new(&body).u32();
            match (crcs.data.take(), saved) {
                (Some(h), Some(saved)) if saved != 0 => {
                    let calculated = h.finalize();
                    if calculated != saved {
                        rep.losses.push(format!(
                            "the data section's CRC does not match (saved {saved:08X}, \
                             calculated {calculated:08X}): a record that no chunk CRC \
                             protects (metadata, a message index, a header) was altered"
                        ));
                    }
                }
                (_, None) => rep
                    .damage
                    .push(format!("byte {pos}: malformed data end record")),
                _ => {}
            }
            rep.data_end_seen = true;
            crcs.data = None;
            crcs.summary = Some(crc32fast::Hasher::new());
            pos = next;
            rep.valid_end = pos;
            continue;
        }
        if opcode == op::FOOTER {
            if body.len() >= 20 {
                let summary_start = u64::from_le_bytes(body[..8].try_into().unwrap_or([0; 8]));
                if summary_start == 0 {
                    // No summary section: the CRC covers the footer's own fields only.
                    crcs.summary = Some(crc32fast::Hasher::new());
                }
                crcs.feed(&head);
                crcs.feed(&body[..16]);
                let saved = u32::from_le_bytes(body[16..20].try_into().unwrap_or([0; 4]));
                if let Some(h) = crcs.summary.take()
                    && saved != 0
                {
                    let calculated = h.finalize();
                    summary_crc_ok = Some(calculated == saved);
                    if calculated != saved {
                        rep.damage.push(format!(
                            "the summary section's CRC does not match (saved {saved:08X}, \
                             calculated {calculated:08X}): its indexes and statistics are \
                             not trusted"
                        ));
                    }
                }
            }
            let ok = body.len() == 20;
            let mut end = vec![0u8; MAGIC.len()];
            let tail_ok = file_len - next >= MAGIC.len() as u64
                && src.read_exact(&mut end).is_ok()
                && end == MAGIC;
            if ok && tail_ok {
                rep.valid_end = next + MAGIC.len() as u64;
                if file_len > rep.valid_end {
                    rep.warnings.push(format!(
                        "{} bytes after the end magic ignored",
                        file_len - rep.valid_end
                    ));
                    rep.damage.push(format!(
                        "{} bytes of garbage after the end magic",
                        file_len - rep.valid_end
                    ));
                }
                rep.end = ScanEnd::Finished;
            } else {
                rep.valid_end = pos;
                rep.end = ScanEnd::Broken {
                    at_byte: pos,
                    reason: "the footer record is not followed by the MCAP end magic".into(),
                };
            }
            break;
        }
        let in_data = !rep.data_end_seen;
        // Any other record in the data section may be a chunk whose opcode byte was damaged:
        // its CRC tells (a record of another kind practically never passes: its bytes would
        // have to spell a chunk header whose sizes fill the record and whose CRC matches).
        if in_data && verified_chunk(&body) {
            // The data CRC was computed over the true opcode: feed that, so a match proves
            // the opcode byte was the only damage.
            let mut fixed = head;
            fixed[0] = op::CHUNK;
            let index = rep.chunks.len();
            scan_chunk(&body, pos, body_at, len, index as u32, &mut rep, visitor);
            feed_chunk(&mut crcs, &fixed, &body, &rep.chunks[index]);
            if !rep.chunks[index].skipped {
                delivered.chunks += 1;
            }
            let what = format!(
                "chunk at byte {pos}: its opcode byte is damaged ({} instead of {:#04x}); \
                 read as a chunk (its CRC checks out)",
                opcode_name(opcode),
                op::CHUNK
            );
            rep.warnings.push(what.clone());
            rep.damage.push(what);
            last_chunk = Some(index);
            pos = next;
            rep.valid_end = pos;
            continue;
        }
        crcs.feed(&head);
        crcs.feed(&body);
        let summary_only = matches!(
            opcode,
            op::CHUNK_INDEX
                | op::ATTACHMENT_INDEX
                | op::METADATA_INDEX
                | op::SUMMARY_OFFSET
                | op::STATISTICS
        );
        if in_data && summary_only {
            let what = format!(
                "byte {pos}: a {} record ({len} bytes) in the data section, where the MCAP \
                 format has none (a damaged record?); skipped",
                opcode_name(opcode)
            );
            rep.warnings.push(what.clone());
            rep.bad_records += 1;
            rep.losses.push(what);
            pos = next;
            rep.valid_end = pos;
            continue;
        }
        match opcode {
            op::HEADER => {
                let mut c = Cur::new(&body);
                match (c.str(), c.str()) {
                    (Some(profile), Some(library)) => {
                        visitor.item(Item::Header { profile, library })
                    }
                    _ => rep
                        .damage
                        .push(format!("byte {pos}: malformed MCAP header record")),
                }
            }
            op::SCHEMA | op::CHANNEL | op::MESSAGE => {
                match parse_item(opcode, &body, body_at, None) {
                    Some(item) => {
                        if let Item::Message { channel_id, .. } = &item {
                            *rep.channel_messages.entry(*channel_id).or_insert(0) += 1;
                            rep.messages += 1;
                        }
                        visitor.item(item)
                    }
                    None => {
                        let what = format!(
                            "byte {pos}: malformed {} record skipped",
                            opcode_name(opcode)
                        );
                        rep.warnings.push(what.clone());
                        if in_data {
                            rep.bad_records += 1;
                            rep.losses.push(what);
                        } else {
                            rep.damage.push(what);
                        }
                    }
                }
            }
            op::METADATA => {
                let mut c = Cur::new(&body);
                match (c.str(), c.map()) {
                    (Some(name), Some(entries)) => {
                        delivered.metadata += 1;
                        visitor.item(Item::Metadata { name, entries })
                    }
                    _ => {
                        let what = format!("byte {pos}: malformed metadata record skipped");
                        rep.warnings.push(what.clone());
                        rep.bad_records += 1;
                        rep.losses.push(what);
                    }
                }
            }
            op::ATTACHMENT => match parse_attachment(&body, body_at) {
                Ok(item) => {
                    rep.attachments += 1;
                    visitor.item(item)
                }
                Err(why) => {
                    let what = format!("byte {pos}: {why}; attachment skipped");
                    rep.warnings.push(what.clone());
                    rep.bad_records += 1;
                    rep.losses.push(what);
                }
            },
            op::CHUNK => {
                // A chunk after the data end record (e.g. a damaged opcode made a record look
                // like the data end): not where data lives, so its messages are not read —
                // data skipped, not only damage
                rep.losses.push(format!(
                    "byte {pos}: a chunk record in the summary section (after the data end \
                     record); its messages are not read"
                ));
            }
            op::MESSAGE_INDEX => {
                if let (Some(ci), Some(n)) = (last_chunk, message_index_entries(&body)) {
                    let c = &mut rep.chunks[ci];
                    c.indexed_messages = Some(c.indexed_messages.unwrap_or(0) + n);
                }
            }
            op::STATISTICS => match parse_statistics(&body) {
                Some(s) => rep.statistics = Some(s),
                None => rep
                    .damage
                    .push(format!("byte {pos}: malformed statistics record")),
            },
            op::CHUNK_INDEX | op::ATTACHMENT_INDEX | op::METADATA_INDEX | op::SUMMARY_OFFSET => {}
            o if o >= 0x80 => {} // private records of other tools
            o => {
                unknown_warned += 1;
                let what = format!(
                    "byte {pos}: unknown record opcode {o:#04x} ({len} bytes) skipped \
                     (damaged file?)"
                );
                if unknown_warned <= 5 {
                    rep.warnings.push(what.clone());
                }
                if in_data {
                    rep.bad_records += 1;
                    rep.losses.push(what);
                } else {
                    rep.damage.push(what);
                }
            }
        }
        pos = next;
        rep.valid_end = pos;
    }
    if unknown_warned > 5 {
        rep.warnings.push(format!(
            "{} more unknown records skipped",
            unknown_warned - 5
        ));
    }
    finalize(&mut rep, &delivered, summary_crc_ok);
    Ok(rep)
}

/// Sorts what the scan found into losses and damage, and cross-checks the Statistics record.
fn finalize(rep: &mut ScanReport, delivered: &Delivered, summary_crc_ok: Option<bool>) {
    let skipped: Vec<&ChunkInfo> = rep.chunks.iter().filter(|c| c.skipped).collect();
    rep.skipped_messages = skipped.iter().map(|c| c.lost_messages()).sum();
    if !skipped.is_empty() {
        rep.losses.push(format!(
            "{} chunk(s) skipped (at byte {}), holding {} message(s)",
            skipped.len(),
            skipped
                .iter()
                .map(|c| c.offset.to_string())
                .collect::<Vec<_>>()
                .join(", "),
            rep.skipped_messages
        ));
    }
    for c in rep.chunks.iter().filter(|c| !c.skipped) {
        if let Some(n) = c.indexed_messages
            && n != c.messages
        {
            rep.damage.push(format!(
                "chunk at byte {}: its message index lists {n} messages but the chunk (its \
                 CRC checks out) holds {}",
                c.offset, c.messages
            ));
        }
    }
    if rep.damaged_bytes > 0 {
        rep.losses.push(format!(
            "{} damaged bytes skipped (what they held is unknown)",
            rep.damaged_bytes
        ));
    }
    if let ScanEnd::Broken { at_byte, reason } = &rep.end {
        // A cut message index at the very end (after a complete chunk) or damage in the
        // summary section loses no data; anything else in the data section may have.
        let harmless = rep.data_end_seen || rep.benign_break;
        let tail = if rep.tail_messages > 0 {
            format!(
                " ({} complete message records in it dropped)",
                rep.tail_messages
            )
        } else {
            String::new()
        };
        let what = format!("the file breaks at byte {at_byte}: {reason}{tail}");
        if harmless {
            rep.damage.push(what);
        } else {
            rep.losses.push(what);
        }
    }
    // The Statistics record, when the summary section is intact (or has no CRC).
    if summary_crc_ok != Some(false)
        && let Some(s) = &rep.statistics
    {
        let mut short = Vec::new();
        if rep.messages < s.message_count {
            short.push(format!(
                "{} of the {} messages it lists",
                rep.messages, s.message_count
            ));
        } else {
            for (ch, &n) in &s.channel_message_counts {
                let got = rep.channel_messages.get(ch).copied().unwrap_or(0);
                if got < n {
                    short.push(format!("{got} of the {n} messages of channel {ch}"));
                }
            }
        }
        if delivered.chunks < u64::from(s.chunk_count) {
            short.push(format!(
                "{} of its {} chunks",
                delivered.chunks, s.chunk_count
            ));
        }
        if delivered.metadata < u64::from(s.metadata_count) {
            short.push(format!(
                "{} of its {} metadata records",
                delivered.metadata, s.metadata_count
            ));
        }
        if rep.attachments < u64::from(s.attachment_count) {
            short.push(format!(
                "{} of its {} attachments",
                rep.attachments, s.attachment_count
            ));
        }
        if !short.is_empty() {
            rep.losses.push(format!(
                "the file's Statistics record does not match what was read: {}",
                short.join(", ")
            ));
        } else if rep.messages > s.message_count {
            rep.damage.push(format!(
                "{} messages read, more than the {} the Statistics record lists (a \
                 duplicated chunk?)",
                rep.messages, s.message_count
            ));
        }
    }
    for l in &rep.losses {
        if !rep.warnings.contains(l) {
            rep.warnings.push(l.clone());
        }
    }
}

/// Feeds a chunk record to the running CRCs. For a chunk read despite a damaged
/// `uncompressed_size` field (its CRC vouched for its records), the true size is fed instead,
/// so the data section's CRC proves whether that field was the only damage.
fn feed_chunk(crcs: &mut Crcs, head: &[u8], body: &[u8], info: &ChunkInfo) {
    crcs.feed(head);
    let claimed = body
        .get(16..24)
        .and_then(|b| b.try_into().ok())
        .map(u64::from_le_bytes);
    if !info.skipped && claimed.is_some_and(|c| c != info.uncompressed_len) {
        crcs.feed(&body[..16]);
        crcs.feed(&info.uncompressed_len.to_le_bytes());
        crcs.feed(&body[24..]);
    } else {
        crcs.feed(body);
    }
}

/// Whether a chunk body decodes and its CRC (non-zero) vouches for records that parse.
fn verified_chunk(body: &[u8]) -> bool {
    let Some(h) = parse_chunk_header(body) else {
        return false;
    };
    if h.crc == 0 {
        return false;
    }
    let Ok(data) = decompress(
        h.compression,
        h.records,
        h.uncompressed_size,
        MAX_UNCOMPRESSED_CHUNK,
        false,
    ) else {
        return false;
    };
    crc32fast::hash(&data) == h.crc && records(&data).all(|r| r.is_ok())
}

fn scan_chunk(
    body: &[u8],
    pos: u64,
    body_at: u64,
    len: u64,
    index: u32,
    rep: &mut ScanReport,
    visitor: &mut dyn Visitor,
) {
    let mut info = ChunkInfo {
        offset: pos,
        length: len + OPCODE_LEN,
        message_start_time: 0,
        message_end_time: 0,
        messages: 0,
        indexed_messages: None,
        skipped: true,
        compression: String::new(),
        records_offset: body_at,
        records_len: 0,
        uncompressed_len: 0,
    };
    let Some(h) = parse_chunk_header(body) else {
        rep.warnings.push(format!(
            "chunk at byte {pos}: malformed chunk header, chunk skipped"
        ));
        rep.chunks.push(info);
        return;
    };
    info.message_start_time = h.start;
    info.message_end_time = h.end;
    info.compression = h.compression.to_string();
    info.records_offset = body_at + h.records_at as u64;
    info.records_len = h.records.len() as u64;
    let data: Cow<[u8]> = if h.compression.is_empty() {
        Cow::Borrowed(h.records)
    } else {
        match decompress(
            h.compression,
            h.records,
            h.uncompressed_size,
            MAX_UNCOMPRESSED_CHUNK,
            false,
        ) {
            Ok(d) => Cow::Owned(d),
            Err(why) => {
                rep.warnings.push(format!(
                    "chunk at byte {pos} (`{}`-compressed): {why}; chunk skipped",
                    h.compression.escape_default()
                ));
                rep.chunks.push(info);
                return;
            }
        }
    };
    info.uncompressed_len = data.len() as u64;
    let n_messages = count_messages(&data);
    info.messages = n_messages;
    if h.crc != 0 {
        let calculated = crc32fast::hash(&data);
        if calculated != h.crc {
            rep.warnings.push(format!(
                "chunk at byte {pos}: bad CRC (saved {:08X}, calculated {calculated:08X}); \
                 chunk skipped with its {n_messages} messages",
                h.crc
            ));
            rep.chunks.push(info);
            return;
        }
    }
    if h.uncompressed_size != data.len() as u64 {
        let what = format!(
            "chunk at byte {pos}: its uncompressed size field says {} bytes but it holds {}",
            h.uncompressed_size,
            data.len()
        );
        if h.crc == 0 {
            rep.warnings.push(format!(
                "{what} and no CRC vouches for it; chunk skipped with its {n_messages} messages"
            ));
            rep.chunks.push(info);
            return;
        }
        rep.damage
            .push(format!("{what} (its CRC checks out: the field is damaged)"));
    }
    // Parse all records first: a chunk is delivered whole or not at all. Offsets are absolute
    // in the file for an uncompressed chunk, within the decompressed records otherwise.
    let base = if h.compression.is_empty() {
        info.records_offset
    } else {
        0
    };
    let mut items = Vec::new();
    let mut bad: Option<String> = None;
    for r in records(&data) {
        match r {
            Ok((opcode, b, at)) => match parse_item(opcode, b, base + at as u64, Some(index)) {
                Some(item) => items.push(item),
                None => {
                    bad = Some(format!(
                        "malformed or unexpected {} record at byte {} of its records",
                        opcode_name(opcode),
                        at as u64 - OPCODE_LEN
                    ));
                    break;
                }
            },
            Err(at) => {
                bad = Some(format!(
                    "a record at byte {at} of its records runs past the chunk's end"
                ));
                break;
            }
        }
    }
    if let Some(why) = bad {
        rep.warnings.push(format!(
            "chunk at byte {pos}: {why}; chunk skipped with its {n_messages} messages"
        ));
        rep.chunks.push(info);
        return;
    }
    info.skipped = false;
    rep.chunks.push(info);
    rep.messages += n_messages;
    for item in items {
        if let Item::Message { channel_id, .. } = &item {
            *rep.channel_messages.entry(*channel_id).or_insert(0) += 1;
        }
        visitor.item(item);
    }
}

/// After damage at `pos` in the data section, looks for the next intact chunk; on success
/// records a warning, positions `src` there and returns its offset.
fn try_resync(
    src: &mut dyn Source,
    pos: u64,
    file_len: u64,
    buf: &mut Vec<u8>,
    rep: &mut ScanReport,
    reason: &str,
    name: &str,
) -> Result<Option<u64>, ReadError> {
    if rep.data_end_seen {
        return Ok(None);
    }
    let io = |e: std::io::Error| ReadError::Io {
        path: name.into(),
        source: e,
    };
    let Some(q) = find_next_chunk(src, pos + 1, file_len, buf).map_err(io)? else {
        return Ok(None);
    };
    rep.warnings.push(format!(
        "bytes {pos}..{q} are damaged ({reason}); skipped to the next intact chunk at byte {q}"
    ));
    rep.damaged_bytes += q - pos;
    src.seek(SeekFrom::Start(q)).map_err(io)?;
    Ok(Some(q))
}

/// The offset of the first chunk record at or after `from` whose CRC checks out. Candidates
/// are filtered on their header (opcode, a length that fits, a known compression string, a
/// compressed size that fills the record, a non-zero CRC) before they are decoded and their
/// CRC checked, so the search reads the rest of the file about once.
fn find_next_chunk(
    src: &mut dyn Source,
    from: u64,
    file_len: u64,
    buf: &mut Vec<u8>,
) -> std::io::Result<Option<u64>> {
    const WIN: u64 = 1 << 20;
    // Bytes to judge a candidate: opcode, length, the header with a 4-byte compression name.
    let need = OPCODE_LEN + CHUNK_HEADER_FIXED + 4;
    let min = OPCODE_LEN + CHUNK_HEADER_FIXED;
    let mut start = from;
    let mut win = Vec::new();
    while start + min <= file_len {
        let n = (WIN + need).min(file_len - start);
        src.seek(SeekFrom::Start(start))?;
        win.clear();
        win.resize(n as usize, 0);
        src.read_exact(&mut win)?;
        let last = (n - min) as usize; // last candidate position in this window
        for i in 0..=last {
            if win[i] != op::CHUNK {
                continue;
            }
            let q = start + i as u64;
            let h = i + OPCODE_LEN as usize;
            let Some(len) = win.get(i + 1..h).and_then(|b| b.try_into().ok()) else {
                continue;
            };
            let len = u64::from_le_bytes(len);
            if !(CHUNK_HEADER_FIXED..=MAX_CHUNK_LEN).contains(&len)
                || len > file_len - q - OPCODE_LEN
            {
                continue;
            }
            let prefix = &win[h..win.len().min(h + (CHUNK_HEADER_FIXED + 4) as usize)];
            let crc = prefix
                .get(24..28)
                .map(|b| u32::from_le_bytes(b.try_into().unwrap()));
            if crc.is_none_or(|c| c == 0) || chunk_len_from_header(prefix) != Some(len) {
                continue;
            }
            src.seek(SeekFrom::Start(q + OPCODE_LEN))?;
            read_exact_at(src, buf, len)?;
            if verified_chunk(buf) {
                return Ok(Some(q));
            }
        }
        if start + n >= file_len {
            break;
        }
        start += last as u64 + 1;
    }
    Ok(None)
}

/// Counts the complete message records in a broken chunk from `pos` to the end of the file
/// (decompressing what can be decompressed of a compressed one).
fn tail_count(src: &mut dyn Source, pos: u64, file_len: u64, buf: &mut Vec<u8>) -> u64 {
    let n = (file_len - pos).min(MAX_TAIL_SCAN);
    if src.seek(SeekFrom::Start(pos)).is_err() || read_exact_at(src, buf, n).is_err() {
        return 0;
    }
    // Skip the opcode, length and the chunk header fields (whose sizes may be placeholders).
    let mut c = Cur::new(&buf[..]);
    let header = (|| {
        c.take(OPCODE_LEN as usize)?;
        c.take(8 + 8 + 8 + 4)?;
        let compression = c.str()?;
        c.u64()?;
        Some(compression)
    })();
    match header {
        None => 0,
        Some("") => count_messages(c.b),
        Some(compression) => {
            decompress(compression, c.b, 0, MAX_TAIL_SCAN, true).map_or(0, |d| count_messages(&d))
        }
    }
}

fn describe_start(bytes: &[u8], file_len: u64) -> String {
    if file_len == 0 {
        return "an empty file".into();
    }
    let hex: Vec<String> = bytes.iter().map(|b| format!("{b:02X}")).collect();
    let text: String = bytes
        .iter()
        .map(|&b| {
            if b.is_ascii_graphic() || b == b' ' {
                b as char
            } else {
                '.'
            }
        })
        .collect();
    format!("{} (\"{text}\")", hex.join(" "))
}

/// Decompresses the records of a chunk found by a scan (for loading one message later).
pub fn chunk_records(chunk: &ChunkInfo, compressed: &[u8]) -> Result<Vec<u8>, String> {
    let data = decompress(
        &chunk.compression,
        compressed,
        chunk.uncompressed_len,
        MAX_UNCOMPRESSED_CHUNK,
        false,
    )?;
    if data.len() as u64 != chunk.uncompressed_len {
        return Err(format!(
            "the chunk at byte {} now decompresses to {} bytes, not the {} read at open (the \
             file changed?)",
            chunk.offset,
            data.len(),
            chunk.uncompressed_len
        ));
    }
    Ok(data)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cursor_never_reads_past_the_end() {
        let mut c = Cur::new(&[1, 0, 0, 0, b'a']);
        assert_eq!(c.str(), Some("a"));
        let mut c = Cur::new(&[0xff, 0xff, 0xff, 0xff, b'a']);
        assert_eq!(c.str(), None);
        let mut c = Cur::new(&[8, 0, 0, 0, 1, 0, 0, 0, b'k', 0, 0, 0]);
        assert_eq!(c.map(), None); // value length runs past the map
    }

    #[test]
    fn record_splitter_stops_at_a_record_running_past_the_end() {
        let mut buf = vec![op::MESSAGE];
        buf.extend_from_slice(&3u64.to_le_bytes());
        buf.extend_from_slice(&[1, 2, 3]);
        buf.push(op::MESSAGE);
        buf.extend_from_slice(&100u64.to_le_bytes());
        let v: Vec<_> = records(&buf).collect();
        assert_eq!(v.len(), 2);
        assert!(matches!(v[0], Ok((op::MESSAGE, b, 9)) if b == [1, 2, 3]));
        assert_eq!(v[1], Err(12));
    }

    #[test]
    fn decompression_stays_within_its_budget() {
        // 64 MiB of zeros compress to a few kB; a 1 MiB budget stops the inflation.
        let zeros = vec![0u8; 64 << 20];
        let z = zstd::bulk::compress(&zeros, 3).unwrap();
        assert!(z.len() < 64 << 10, "{}", z.len());
        let e = decompress("zstd", &z, u64::MAX, 1 << 20, false).unwrap_err();
        assert!(e.contains("more than the reader's budget of 1 MiB"), "{e}");
        // A claimed size of u64::MAX reserves no more than the 16 MiB cap.
        let small = zstd::bulk::compress(b"hello", 3).unwrap();
        let d = decompress("zstd", &small, u64::MAX, MAX_UNCOMPRESSED_CHUNK, false).unwrap();
        assert_eq!(d, b"hello");
        assert!(d.capacity() <= 16 << 20);
        let mut lz = lz4::EncoderBuilder::new().build(Vec::new()).unwrap();
        std::io::Write::write_all(&mut lz, b"lz4 frame").unwrap();
        let (lz, r) = lz.finish();
        r.unwrap();
        assert_eq!(
            decompress("lz4", &lz, 9, 1 << 20, false).unwrap(),
            b"lz4 frame"
        );
        // A cut lz4 frame may decode to a prefix without an error: the chunk CRC catches it.
        let cut = decompress("lz4", &lz[..lz.len() / 2], 9, 1 << 20, false).unwrap_or_default();
        assert_ne!(cut, b"lz4 frame");
        assert!(decompress("brotli", b"x", 1, 1 << 20, false).is_err());
    }
}
