//! Property tests over damaged recordings (issue 12, "what it must show"): truncation at every
//! record boundary (and inside every record), byte flips in record headers and payloads, and
//! appended garbage, on zstd-compressed and uncompressed files. Never a panic; never exit 0 from
//! `review --summary` (or `export`, replay: the same [`Recording::intact`]) on a file that is
//! not the one written; `recover` keeps exactly what a CRC vouches for and exits 0 only when it
//! kept everything the damaged input still held.
mod record_support;

use proptest::prelude::*;
use record_support::*;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::OnceLock;
use swinglab::record::reader::{Recording, open_bytes};
use swinglab::record::summary::ReviewSummary;
use swinglab::record::synthetic::{self, Spec};
use swinglab::record::{self, Compression, export};

/// A top-level record of a file: [start, end), opcode, messages it holds.
#[derive(Clone, Debug)]
struct Span {
    start: usize,
    end: usize,
    opcode: u8,
    messages: u64,
}

struct Base {
    bytes: Vec<u8>,
    messages: Vec<String>,
    spans: Vec<Span>,
}

/// Schema, channel, message, chunk, attachment, metadata.
const DATA_OPCODES: [u8; 6] = [0x03, 0x04, 0x05, 0x06, 0x09, 0x0c];

fn walk(bytes: &[u8], rec: &Recording) -> Vec<Span> {
    let mut out = Vec::new();
    let mut at = 8usize;
    while at + 9 <= bytes.len() {
        let opcode = bytes[at];
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        let end = at + 9 + len;
        let messages = rec
            .chunks
            .iter()
            .find(|c| c.offset as usize == at)
            .map_or(0, |c| c.messages);
        out.push(Span {
            start: at,
            end,
            opcode,
            messages,
        });
        if opcode == 0x02 {
            break; // footer; the end magic follows
        }
        at = end;
    }
    out
}

fn key(topic: &str, t: u64, seq: u32, v: &Value) -> String {
    format!("{topic}|{t}|{seq}|{v}")
}

fn all_messages(rec: &Recording) -> Vec<String> {
    rec.messages()
        .iter()
        .zip(rec.iter(None))
        .filter_map(|(m, r)| r.ok().map(|(t, time, v)| key(t, time, m.sequence, &v)))
        .collect()
}

fn multiset(v: &[String]) -> BTreeMap<&str, usize> {
    let mut m = BTreeMap::new();
    for k in v {
        *m.entry(k.as_str()).or_insert(0) += 1;
    }
    m
}

/// The two bases: a small finished session, zstd and uncompressed.
fn bases() -> &'static [Base] {
    static B: OnceLock<Vec<Base>> = OnceLock::new();
    B.get_or_init(|| {
        let dir = tmp();
        [Compression::Zstd, Compression::None]
            .into_iter()
            .enumerate()
            .map(|(i, c)| {
                let p = dir.path().join(format!("base-{i}.mcap"));
                synthetic::write_session(
                    &p,
                    &Spec {
                        hits: 3,
                        iterations: 2,
                        signal_len: 12,
                        trajectory_len: 6,
                        compression: c,
                        ..Spec::default()
                    },
                )
                .unwrap();
                let bytes = std::fs::read(&p).unwrap();
                let rec = open_bytes(bytes.clone(), "base").unwrap();
                assert!(rec.intact(), "{:?}", rec.problems());
                let spans = walk(&bytes, &rec);
                assert!(spans.iter().filter(|s| s.opcode == 0x06).count() >= 6);
                Base {
                    messages: all_messages(&rec),
                    bytes,
                    spans,
                }
            })
            .collect()
    })
}

/// What the reader and `recover` make of `bytes`: (review exit code, messages shown, recover's (exit code, messages kept)).
type Judged = (u8, Vec<String>, Option<(u8, Vec<String>)>);

fn judge(bytes: &[u8], dir: &Path) -> Judged {
    let b = bytes.to_vec();
    let seen = std::panic::catch_unwind(move || match open_bytes(b, "mutated.mcap") {
        Ok(rec) => {
            let s = ReviewSummary::of(&rec);
            let _ = (s.to_json(), s.to_text(), rec.status_line());
            for t in rec.topics.iter().take(4) {
                let _ = export::export_csv(&rec, &t.name, &mut Vec::new());
            }
            assert_eq!(s.exit_code() == 0, rec.intact());
            (s.exit_code(), all_messages(&rec))
        }
        Err(e) => {
            let _ = e.to_string();
            (1, Vec::new())
        }
    });
    let Ok((code, shown)) = seen else {
        let p = dir.join("panic.mcap");
        std::fs::write(&p, bytes).unwrap();
        panic!("the reader panicked (input saved to {})", p.display());
    };
    let input = dir.join("in.mcap");
    let output = dir.join("out.mcap");
    std::fs::write(&input, bytes).unwrap();
    let r = std::panic::catch_unwind(|| record::recover(&input, &output))
        .unwrap_or_else(|_| panic!("recover panicked"));
    let recovered = r.ok().map(|rep| {
        let back = record::open(&output).expect("recover's output opens");
        assert!(back.intact(), "recover's output: {:?}", back.problems());
        assert_eq!(back.message_count() as u64, rep.kept);
        (rep.exit_code(), all_messages(&back))
    });
    (code, shown, recovered)
}

#[test]
fn truncation_at_and_inside_every_record() {
    let dir = tmp();
    for (bi, base) in bases().iter().enumerate() {
        let mut cuts: Vec<usize> = Vec::new();
        for s in &base.spans {
            for c in [
                s.start,
                s.start + 1,
                s.start + 9,
                (s.start + s.end) / 2,
                s.end - 1,
            ] {
                if c < base.bytes.len() {
                    cuts.push(c);
                }
            }
        }
        cuts.extend([0, 3, 8, base.bytes.len() - 1, base.bytes.len() - 8]);
        cuts.sort_unstable();
        cuts.dedup();
        for cut in cuts {
            let label = format!("base {bi}, cut at {cut} of {}", base.bytes.len());
            let (code, shown, recovered) = judge(&base.bytes[..cut], dir.path());
            assert_ne!(code, 0, "{label}: review exit 0 on a cut file");
            // Every chunk that ends before the cut is read, in order.
            let whole: u64 = base
                .spans
                .iter()
                .filter(|s| s.end <= cut)
                .map(|s| s.messages)
                .sum();
            assert_eq!(shown.len() as u64, whole, "{label}");
            assert_eq!(
                &base.messages[..shown.len()],
                &shown[..],
                "{label}: not a prefix"
            );
            // A data record of the data section (the summary's schemas and channels repeat
            // the data section's) spans the cut.
            let data_end = base.spans.iter().find(|s| s.opcode == 0x0f).unwrap().start;
            let cut_data = base.spans.iter().any(|s| {
                s.start < cut
                    && cut < s.end
                    && s.end <= data_end
                    && DATA_OPCODES.contains(&s.opcode)
            });
            // The cut lies in the body of a message index that follows a complete chunk:
            // only index bytes are gone.
            let cut_index = base.spans.iter().enumerate().any(|(k, s)| {
                s.opcode == 0x07
                    && s.start + 9 <= cut
                    && cut < s.end
                    && base.spans[..k]
                        .iter()
                        .rev()
                        .find(|p| p.opcode != 0x07)
                        .is_some_and(|p| p.opcode == 0x06)
            });
            match recovered {
                Some((rc, kept)) => {
                    assert_eq!(kept, shown, "{label}: recover keeps what the reader reads");
                    if cut_index {
                        assert_eq!(rc, 0, "{label}: a cut message index loses no data");
                    }
                    if kept.is_empty() {
                        assert_eq!(rc, 1, "{label}");
                    } else if cut_data {
                        assert_eq!(rc, 3, "{label}: a cut data record is a loss");
                    }
                }
                None => assert!(cut < 8, "{label}: recover refused a file with the magic"),
            }
        }
    }
}

/// Offsets of record-header bytes (opcode and length) of a base.
fn header_bytes(base: &Base) -> Vec<usize> {
    base.spans
        .iter()
        .flat_map(|s| s.start..(s.start + 9).min(base.bytes.len()))
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn one_byte_flipped_anywhere(bi in 0usize..2, at in any::<prop::sample::Index>(), mask in 1u8..=255) {
        let dir = tmp();
        let base = &bases()[bi];
        let mut b = base.bytes.clone();
        let i = at.index(b.len());
        b[i] ^= mask;
        let (code, shown, recovered) = judge(&b, dir.path());
        prop_assert_ne!(code, 0, "flip of byte {} by {:#04x}: review exit 0", i, mask);
        let orig = multiset(&base.messages);
        for (k, n) in multiset(&shown) {
            prop_assert!(orig.get(k).copied().unwrap_or(0) >= n, "misread {}", k);
        }
        if let Some((0, kept)) = recovered {
            prop_assert_eq!(multiset(&kept), orig, "recover exit 0 but lost messages (flip {})", i);
        }
    }

    #[test]
    fn record_headers_and_payloads_flipped(
        bi in 0usize..2,
        picks in prop::collection::vec((any::<bool>(), any::<prop::sample::Index>(), 1u8..=255), 1..6),
    ) {
        let dir = tmp();
        let base = &bases()[bi];
        let heads = header_bytes(base);
        let mut b = base.bytes.clone();
        for (head, at, mask) in &picks {
            let i = if *head { heads[at.index(heads.len())] } else { at.index(b.len()) };
            b[i] ^= mask;
        }
        prop_assume!(b != base.bytes);
        let (code, _, recovered) = judge(&b, dir.path());
        prop_assert_ne!(code, 0, "{:?}: review exit 0", picks);
        if let Some((0, kept)) = recovered {
            prop_assert_eq!(multiset(&kept), multiset(&base.messages), "{:?}", picks);
        }
    }

    #[test]
    fn garbage_appended(bi in 0usize..2, unfinished in any::<bool>(), junk in prop::collection::vec(any::<u8>(), 1..300)) {
        let dir = tmp();
        let base = &bases()[bi];
        // Unfinished: the file as a killed writer leaves it after its last flush (up to the
        // data end record).
        let mut b = if unfinished {
            let data_end = base.spans.iter().find(|s| s.opcode == 0x0f).unwrap().start;
            base.bytes[..data_end].to_vec()
        } else {
            base.bytes.clone()
        };
        b.extend_from_slice(&junk);
        let (code, shown, recovered) = judge(&b, dir.path());
        prop_assert_ne!(code, 0);
        prop_assert_eq!(&shown, &base.messages);
        let (rc, kept) = recovered.expect("recover reads it");
        prop_assert_eq!(&kept, &base.messages);
        if !unfinished {
            prop_assert_eq!(rc, 0, "garbage after the end magic holds no data");
        }
    }
}

/// A message index whose length field is damaged into running past the end of the file
/// hides the chunk after it; with that chunk damaged too (no CRC to salvage it by) its
/// messages are lost, which `recover` must say (proptest found exit 0 here, see
/// record_prop.proptest-regressions: a break in a message index counted as harmless).
#[test]
fn a_message_index_running_past_the_end_hides_a_loss() {
    let base = &bases()[1];
    let k = (1..base.spans.len())
        .find(|&k| {
            base.spans[k].opcode == 0x07
                && base.spans[k + 1].opcode == 0x06
                && base.spans[k + 1].messages > 0
        })
        .expect("a message index followed by a chunk with messages");
    let (index, chunk) = (&base.spans[k], &base.spans[k + 1]);
    let mut b = base.bytes.clone();
    let past_end = (b.len() - index.start) as u64;
    b[index.start + 1..index.start + 9].copy_from_slice(&past_end.to_le_bytes());
    b[(chunk.start + chunk.end) / 2] ^= 1;
    let dir = tmp();
    let (code, shown, recovered) = judge(&b, dir.path());
    assert_eq!(code, 3);
    // Every chunk but the damaged one is still found (by the summary's chunk indexes).
    let rest = base.messages.len() as u64 - chunk.messages;
    assert_eq!(
        shown.len() as u64,
        rest,
        "index at {}, chunk at {}",
        index.start,
        chunk.start
    );
    let (rc, kept) = recovered.expect("recover reads it");
    assert_eq!(kept, shown);
    assert_eq!(rc, 3, "messages lost: recover must not exit 0");
}
