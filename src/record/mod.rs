//! MCAP recording of sessions: the topic table ([`topics`]), the writer ([`writer::Recorder`],
//! zstd chunks, exclusive create, fail-fast errors), a robust reader for finished, truncated,
//! damaged and foreign files, compressed or not ([`reader::open`]), recovery into a valid
//! indexed file ([`recover::recover`]) and CSV export in long form ([`export`]).
//!
//! Exit codes of the commands over it (`review --summary`, `export`, replay with
//! `run FILE.mcap`, `recover`): 0 nothing lost, 3 something lost or damaged, 1 nothing
//! readable; the details are in [`summary::ReviewSummary::exit_code`] and
//! [`recover::RecoverReport::exit_code`].
//!
//! The recording layer knows nothing of the physics: messages are `serde_json::Value`s on the
//! named topics of [`topics::TOPICS`].

pub mod export;
pub mod reader;
pub mod recover;
pub mod scan;
pub mod summary;
pub mod synthetic;
pub mod topics;
pub mod writer;

pub use reader::{MessageRef, ReadError, Recording, SessionInfo, Status, open};
pub use recover::{RecoverReport, recover};
pub use topics::{SCHEMA_VERSION, schema_for};
pub use writer::{Compression, RecordOptions, Recorder, default_log_path};

use std::path::{Path, PathBuf};

/// Are `a` and `b` one file, whatever their names (a hard link, `./x` and `x`, a symlink)?
/// Two paths that do not exist are one file only if they are the same path.
pub fn same_file(a: &Path, b: &Path) -> bool {
    if a == b {
        return true;
    }
    let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) else {
        return false;
    };
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        (ma.dev(), ma.ino()) == (mb.dev(), mb.ino())
    }
    #[cfg(not(unix))]
    {
        let _ = (ma, mb);
        matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y)
    }
}

/// Errors of the writer.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: MCAP write failed: {source}")]
    Mcap {
        path: PathBuf,
        #[source]
        source: mcap::McapError,
    },
    #[error(
        "{path} already exists: refusing to overwrite it (give another file, or --overwrite \
         to replace it)"
    )]
    Exists { path: PathBuf },
    #[error("{path} is not a directory (expected a directory to hold the recording)")]
    NotADirectory { path: PathBuf },
    #[error("{path} is a directory (expected the name of the recording file to create)")]
    IsADirectory { path: PathBuf },
    /// The first write failure, with the operating system's message (e.g. "No space left on
    /// device (os error 28)"). Returned once; later calls return [`RecordError::Stopped`].
    #[error("{path}: writing the recording failed: {source}")]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A call after the first write failure: nothing is written any more.
    #[error("{path}: the recording stopped at an earlier write error ({cause})")]
    Stopped { path: PathBuf, cause: String },
    #[error("unknown topic `{topic}` (expected one of the topics in record::topics::TOPICS)")]
    UnknownTopic { topic: String },
    #[error("message on `{topic}` does not match its schema: {reason}")]
    BadMessage { topic: String, reason: String },
    #[error("message on `{topic}` could not be serialised: {source}")]
    Json {
        topic: String,
        #[source]
        source: serde_json::Error,
    },
    #[error("the recording is already finished")]
    Finished,
}

/// Benchmarks of the recording layer (wired into `swinglab bench` by the coordinator):
/// writing a synthetic 10 000-hit session, then the time to open it (index every message,
/// decode the small topics, leave signals and spectra on disk) and the memory the index holds,
/// and the time to load one signal from the middle.
pub fn bench(report: &mut dyn FnMut(&str, f64, &str)) {
    use std::time::Instant;
    let dir = match tempfile_dir() {
        Ok(d) => d,
        Err(e) => {
            report("record: temp dir", 0.0, &format!("failed: {e}"));
            return;
        }
    };
    let path = dir.join("bench-10000-hits.mcap");
    let spec = synthetic::Spec {
        hits: 10_000,
        iterations: 0,
        ..synthetic::Spec::default()
    };
    let t = Instant::now();
    let written = match synthetic::write_session(&path, &spec) {
        Ok(w) => w,
        Err(e) => {
            report("record: write 10 000 hits", 0.0, &format!("failed: {e}"));
            return;
        }
    };
    let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    report(
        "record: write 10 000 hits (flush per hit)",
        t.elapsed().as_secs_f64(),
        &format!(
            "{} messages, {:.1} MB, {} samples per signal",
            written.messages,
            size as f64 / 1e6,
            spec.signal_len
        ),
    );
    let rss_before = resident_bytes();
    let t = Instant::now();
    match open(&path) {
        Ok(rec) => {
            let secs = t.elapsed().as_secs_f64();
            let rss = match (rss_before, resident_bytes()) {
                (Some(a), Some(b)) => format!(
                    ", resident memory +{:.1} MB",
                    b.saturating_sub(a) as f64 / 1e6
                ),
                _ => String::new(),
            };
            report(
                "record: open 10 000-hit file",
                secs,
                &format!(
                    "{} messages indexed, index+decoded values ≈ {:.1} MB ({:.2} % of the \
                     {:.0} MB file){rss}, status {}",
                    rec.message_count(),
                    rec.approx_memory_bytes() as f64 / 1e6,
                    100.0 * rec.approx_memory_bytes() as f64 / size.max(1) as f64,
                    size as f64 / 1e6,
                    rec.status.label()
                ),
            );
            let signals = rec.topic_messages("/hitter/signal");
            if let Some(m) = signals.get(signals.len() / 2) {
                let t = Instant::now();
                let ok = rec.load(m).is_ok();
                report(
                    "record: load one signal",
                    t.elapsed().as_secs_f64(),
                    if ok { "ok" } else { "failed" },
                );
            }
        }
        Err(e) => report("record: open 10 000-hit file", 0.0, &format!("failed: {e}")),
    }
    // The same file cut at 60 % (a truncated recording): linear scan up to the break.
    let cut = dir.join("bench-cut.mcap");
    let copied = std::fs::File::open(&path).and_then(|f| {
        use std::io::Read;
        let mut out = std::fs::File::create(&cut)?;
        std::io::copy(&mut f.take(size * 6 / 10), &mut out)
    });
    if copied.is_ok() {
        let t = Instant::now();
        match open(&cut) {
            Ok(rec) => report(
                "record: open it cut at 60 %",
                t.elapsed().as_secs_f64(),
                &format!(
                    "{} messages, {} hits, status {}",
                    rec.message_count(),
                    rec.count("/hitter/hit"),
                    rec.status.label()
                ),
            ),
            Err(e) => report("record: open it cut at 60 %", 0.0, &format!("failed: {e}")),
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Resident set size of this process (Linux `/proc/self/status`), if available.
fn resident_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

fn tempfile_dir() -> std::io::Result<PathBuf> {
    let dir = std::env::temp_dir().join(format!("swinglab-record-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}
