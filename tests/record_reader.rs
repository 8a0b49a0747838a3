//! The reader, recover and the review summary on finished, cut, killed, damaged, foreign and
//! non-MCAP files (deterministic cases; the fuzz test covers random damage).
mod record_support;

use record_support::*;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use swinglab::record::reader::{Origin, open_bytes};
use swinglab::record::summary::ReviewSummary;
use swinglab::record::synthetic::{self, Spec};
use swinglab::record::{self, Compression, Recorder, Status};

fn summary_json(path: &std::path::Path) -> (i32, Value) {
    let (code, out, err) = swinglab(&["review", path.to_str().unwrap(), "--summary", "--json"]);
    let v: Value = serde_json::from_str(out.trim())
        .unwrap_or_else(|e| panic!("not JSON ({e}): {out:?} / {err}"));
    (code, v)
}

#[test]
fn finished_file_reads_whole_and_bulky_topics_stay_on_disk() {
    let dir = tmp();
    let (path, w) = finished(dir.path(), &Spec::default());
    let rec = record::open(&path).unwrap();
    assert_eq!(rec.status, Status::Finished);
    assert_eq!(rec.origin, Origin::Swinglab);
    assert!(rec.warnings.is_empty(), "{:?}", rec.warnings);
    assert_eq!(rec.message_count() as u64, w.messages);
    let by_topic = rec.messages_by_topic();
    for (t, n) in &w.per_topic {
        assert_eq!(by_topic[t] as u64, *n, "{t}");
    }
    // Every value equals what was written, in order.
    let got: Vec<(String, u64, Value)> = rec
        .iter(None)
        .map(|r| {
            let (t, time, v) = r.unwrap();
            (t.to_string(), time, v)
        })
        .collect();
    assert_eq!(got, w.log);
    // Small topics decoded at open, bulky ones only indexed.
    let hit = rec.topic_messages("/hitter/hit")[0];
    assert!(rec.cached(hit).is_some());
    let sig = rec.topic_messages("/hitter/signal")[0];
    assert!(rec.cached(sig).is_none());
    assert_eq!(
        rec.load(sig).unwrap()["torque_nm"]
            .as_array()
            .unwrap()
            .len(),
        500
    );
    // Sequence numbers count per topic, publish time = log time.
    let seqs: Vec<u32> = rec
        .topic_messages("/hitter/hit")
        .iter()
        .map(|m| m.sequence)
        .collect();
    assert_eq!(seqs, (0..12).collect::<Vec<u32>>());
    assert!(
        rec.messages()
            .iter()
            .all(|m| m.publish_time_ns == m.log_time_ns)
    );
    let s = rec.session.as_ref().unwrap();
    assert_eq!(s.profile_text, synthetic::BAT_PROFILE_TEXT);
    assert_eq!(s.schema_version, Some(u64::from(record::SCHEMA_VERSION)));
    assert_eq!(rec.sessions.len(), 2);
    assert!(rec.library.starts_with("swinglab/"), "{}", rec.library);

    let (code, v) = summary_json(&path);
    assert_eq!(code, 0, "{v}");
    assert_eq!(v["status"], "finished");
    assert_eq!(v["messages"], w.messages);
    assert_eq!(v["hits"], 12);
    assert_eq!(v["iterations"], 5);
    assert_eq!(v["profile"], "dlr-pitcher");
    assert_eq!(v["profiles"], json!(["wood-rod", "dlr-pitcher"]));
    assert_eq!(v["seed"], "7", "a string, as in /session");
    // The last fit's estimate and the last trajectory's distance.
    let last_fit = w
        .log
        .iter()
        .rev()
        .find(|(t, _, _)| t == "/hitter/fit")
        .unwrap();
    assert_eq!(v["sweet_spot_m"], last_fit.2["p_min_m"]);
    assert_eq!(v["distance_m"], 17.5);
}

#[test]
fn a_file_cut_at_60_percent_is_truncated_and_keeps_a_prefix() {
    let dir = tmp();
    let (path, w) = finished(dir.path(), &Spec::default());
    let bytes = std::fs::read(&path).unwrap();
    let cut = bytes.len() * 6 / 10;
    let cut_path = dir.path().join("cut.mcap");
    std::fs::write(&cut_path, &bytes[..cut]).unwrap();
    let rec = record::open(&cut_path).unwrap();
    let Status::Truncated { at_byte, reason } = &rec.status else {
        panic!("{:?}", rec.status)
    };
    assert!(*at_byte <= cut as u64 && *at_byte > 0);
    assert!(
        reason.contains("only") && reason.contains("remain"),
        "{reason}"
    );
    let n = rec.message_count();
    assert!(n > 0 && (n as u64) < w.messages);
    let got: Vec<(String, u64, Value)> = rec
        .iter(None)
        .map(|r| {
            let (t, time, v) = r.unwrap();
            (t.to_string(), time, v)
        })
        .collect();
    assert_eq!(got[..], w.log[..n]);
    assert!(
        rec.status_line()
            .contains(&format!("{n} messages recovered"))
    );

    let (code, v) = summary_json(&cut_path);
    assert_eq!(code, 3, "{v}");
    assert_eq!(v["status"], "truncated");
    assert_eq!(v["messages"], n);
    assert_eq!(v["at_byte"], *at_byte);
    assert_eq!(v["profile"], "wood-rod");

    // recover: some lost -> 3, output finished and reviewable.
    let out = dir.path().join("rec.mcap");
    let (code, stdout, _) =
        swinglab(&["recover", cut_path.to_str().unwrap(), out.to_str().unwrap()]);
    assert_eq!(code, 3, "{stdout}");
    assert!(stdout.contains(&format!("kept {n} messages")), "{stdout}");
    let (code, v) = summary_json(&out);
    assert_eq!(code, 0, "{v}");
    assert_eq!(v["status"], "finished");
    assert_eq!(v["recovered"], true);
}

#[test]
fn a_killed_writer_is_truncated_in_the_summary_and_recover_says_what_it_dropped() {
    let dir = tmp();
    let (path, w, flushed) = killed(dir.path(), 3);
    let (code, v) = summary_json(&path);
    assert_eq!(code, 3, "{v}");
    assert_eq!(v["status"], "truncated");
    assert_eq!(v["hits"], 3);
    assert_eq!(v["messages"], w.messages);
    assert_eq!(v["at_byte"], flushed);

    // Stopped right after a flush: nothing lost, recover exits 0.
    let clean = dir.path().join("clean.mcap");
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&clean, &bytes[..flushed as usize]).unwrap();
    let rec = record::open(&clean).unwrap();
    assert!(
        matches!(&rec.status, Status::Truncated { reason, .. } if reason.contains("never finished"))
    );
    let rep = record::recover(&clean, &dir.path().join("o1.mcap")).unwrap();
    assert_eq!((rep.kept, rep.dropped, rep.exit_code()), (w.messages, 0, 0));

    // Killed before the first flush: nothing readable, recover exits 1.
    let early = dir.path().join("early.mcap");
    let mut r = Recorder::create(&early).unwrap();
    let big: Vec<f64> = (0..3000).map(f64::from).collect();
    r.write(
        "/hitter/signal",
        1,
        &json!({"swing": 1, "rate_hz": 1e3, "t0_s": 0.0, "t0_ns": 0, "t_s": big,
                "torque_nm": big, "angle_rad": big}),
    )
    .unwrap();
    std::mem::forget(r);
    let (code, v) = summary_json(&early);
    assert_eq!(code, 1, "{v}");
    assert_eq!(v["status"], "unreadable");
    let (code, out, _) = swinglab(&[
        "recover",
        early.to_str().unwrap(),
        dir.path().join("o2.mcap").to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{out}");
}

#[test]
fn a_chunk_with_a_bad_crc_is_skipped_with_a_warning() {
    for compression in [Compression::None, Compression::Zstd, Compression::Lz4] {
        bad_crc_chunk(compression);
    }
}

fn bad_crc_chunk(compression: Compression) {
    let dir = tmp();
    let spec = Spec {
        compression,
        ..Spec::default()
    };
    let (path, w) = finished(dir.path(), &spec);
    let clean = record::open(&path).unwrap();
    // Flip one byte inside the (compressed) records of the third hit's chunk.
    let hit3 = clean.topic_messages("/hitter/hit")[2];
    let chunk = &clean.chunks[hit3.chunk.unwrap() as usize];
    let in_chunk = clean
        .messages()
        .iter()
        .filter(|m| m.chunk == hit3.chunk)
        .count() as u64;
    let mut bytes = std::fs::read(&path).unwrap();
    let at = if compression == Compression::None {
        hit3.offset as usize + 5
    } else {
        (chunk.records_offset + chunk.records_len / 2) as usize
    };
    bytes[at] ^= 0x20;
    let rec = open_bytes(bytes.clone(), "damaged.mcap").unwrap();
    assert_eq!(rec.status, Status::Finished);
    assert_eq!(rec.message_count() as u64, w.messages - in_chunk);
    // Counted from the records, or (a chunk that no longer decodes) from its message index.
    assert_eq!(rec.skipped_messages, in_chunk, "{compression:?}");
    assert_eq!(rec.count("/hitter/hit"), 11);
    assert!(
        rec.warnings
            .iter()
            .any(|x| x.contains(&format!("chunk at byte {}", chunk.offset))
                && (x.contains("bad CRC") || x.contains("does not decode"))),
        "{:?}",
        rec.warnings
    );
    assert!(!rec.losses.is_empty());
    // The summary reports the damage: exit 3.
    let s = ReviewSummary::of(&rec);
    assert_eq!((s.status, s.exit_code()), ("damaged", 3));
    // recover drops exactly that chunk.
    let damaged = dir.path().join("damaged.mcap");
    std::fs::write(&damaged, &bytes).unwrap();
    let rep = record::recover(&damaged, &dir.path().join("fixed.mcap")).unwrap();
    assert_eq!(
        (rep.kept, rep.dropped, rep.skipped_chunks),
        (w.messages - in_chunk, in_chunk, 1)
    );
    assert_eq!(rep.exit_code(), 3);
}

#[test]
fn not_mcap_files_name_the_expected_magic() {
    let dir = tmp();
    for (name, bytes) in [
        ("text.mcap", b"hello, this is not a recording\n".to_vec()),
        ("empty.mcap", Vec::new()),
        ("short.mcap", vec![0x89, b'M']),
    ] {
        let p = dir.path().join(name);
        std::fs::write(&p, &bytes).unwrap();
        let e = record::open(&p).unwrap_err().to_string();
        assert!(
            e.contains("not an MCAP file") && e.contains("89 4D 43 41 50 30 0D 0A"),
            "{e}"
        );
        assert!(e.contains(name), "{e}");
        let (code, v) = summary_json(&p);
        assert_eq!(code, 1);
        assert_eq!(v["status"], "unreadable");
        assert!(v["reason"].as_str().unwrap().contains("MCAP magic"), "{v}");
    }
    let e = record::open(&dir.path().join("text.mcap"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("found 68 65 6C 6C 6F"), "{e}");
    let (code, _, err) = swinglab(&[
        "export",
        dir.path().join("empty.mcap").to_str().unwrap(),
        "--topic",
        "/x",
        "--csv",
        "-",
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("an empty file"), "{err}");
}

#[test]
fn mcap_from_another_tool_or_version_is_reported_not_misread() {
    let dir = tmp();
    // Another tool: plain mcap writer, a /hitter/hit-like topic but no /session.
    let p = dir.path().join("other.mcap");
    {
        let mut w = mcap::WriteOptions::new()
            .compression(None)
            .library("other-tool/2.0")
            .create(std::io::BufWriter::new(std::fs::File::create(&p).unwrap()))
            .unwrap();
        let ch = w
            .add_channel(0, "/hitter/hit", "json", &BTreeMap::new())
            .unwrap();
        let header = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: 0,
            log_time: 5,
            publish_time: 5,
        };
        w.write_to_known_channel(&header, br#"{"swing": 99}"#)
            .unwrap();
        w.finish().unwrap();
    }
    let rec = record::open(&p).unwrap();
    assert_eq!(rec.status, Status::Finished);
    assert_eq!(
        rec.origin,
        Origin::Foreign {
            library: "other-tool/2.0".into()
        }
    );
    assert_eq!(rec.count("/hitter/hit"), 1);
    assert!(
        rec.cached(rec.topic_messages("/hitter/hit")[0]).is_none(),
        "not interpreted"
    );
    let (code, v) = summary_json(&p);
    assert_eq!(code, 1, "{v}");
    assert_eq!(v["status"], "unreadable");
    assert_eq!(v["hits"], 0);
    let reason = v["reason"].as_str().unwrap();
    assert!(
        reason.contains("no `/session` topic") && reason.contains("other-tool/2.0"),
        "{reason}"
    );

    // A future schema version of swinglab.
    let p = dir.path().join("future.mcap");
    let mut r = Recorder::create(&p).unwrap();
    r.write(
        "/session",
        0,
        &json!({"tool_version": "9.0.0", "schema_version": 99, "seed": "1",
        "profile_name": "x", "profile_kind": "bat", "profile_stem": "x",
        "profile_path": "x.toml", "profile_text": "", "rig_address": "none"}),
    )
    .unwrap();
    r.write("/command", 1, &json!({"line": "swing", "source": "script"}))
        .unwrap();
    r.finish().unwrap();
    let rec = record::open(&p).unwrap();
    assert_eq!(rec.origin, Origin::UnknownVersion { found: Some(99) });
    let (code, v) = summary_json(&p);
    assert_eq!(code, 1);
    let reason = v["reason"].as_str().unwrap();
    assert!(
        reason.contains("schema version 99") && reason.contains("reads version 2"),
        "{reason}"
    );
}

#[test]
fn recorder_rejects_unknown_topics_and_bad_messages() {
    let dir = tmp();
    let mut r = Recorder::create(&dir.path().join("x.mcap")).unwrap();
    let e = r.write("/nope", 0, &json!({})).unwrap_err().to_string();
    assert!(e.contains("unknown topic `/nope`"), "{e}");
    let log = json!({"timestamp": {"sec": 0, "nsec": 0}, "level": 3, "name": "notice"});
    let e = r.write("/event", 0, &log).unwrap_err().to_string();
    assert!(
        e.contains("/event") && e.contains("missing field `message`"),
        "{e}"
    );
    let mut ok = log.clone();
    ok["message"] = json!("ok");
    r.write("/event", 0, &ok).unwrap();
    let path = r.finish().unwrap();
    assert_eq!(record::open(&path).unwrap().count("/event"), 1);
}

#[test]
fn export_cli_writes_csv_and_names_missing_topics() {
    let dir = tmp();
    let (path, w) = finished(dir.path(), &Spec::default());
    let csv = dir.path().join("fit.csv");
    let (code, _, err) = swinglab(&[
        "export",
        path.to_str().unwrap(),
        "--topic",
        "/hitter/fit",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert!(
        header.starts_with(
            "log_time_ns,after_swing,coefficients.0,coefficients.1,coefficients.2,coefficients.3,x_min_m,p_min_m,next_x_m,refit"
        ),
        "{header}"
    );
    assert_eq!(lines.count() as u64, w.per_topic["/hitter/fit"]);
    let (code, _, err) = swinglab(&[
        "export",
        path.to_str().unwrap(),
        "--topic",
        "/hitter/hits",
        "--csv",
        "-",
    ]);
    assert_eq!(code, 1);
    assert!(
        err.contains("no messages on topic `/hitter/hits`") && err.contains("/hitter/hit (12)"),
        "{err}"
    );
}

#[test]
fn the_same_session_gives_the_same_bytes() {
    let dir = tmp();
    let a = dir.path().join("a.mcap");
    let b = dir.path().join("b.mcap");
    synthetic::write_session(&a, &Spec::default()).unwrap();
    synthetic::write_session(&b, &Spec::default()).unwrap();
    let (a, b) = (std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
    assert!(a.len() > 10_000);
    assert!(a == b, "two recordings of one session differ");
}

#[test]
fn the_timeline_gives_each_steps_views() {
    let dir = tmp();
    let (path, w) = finished(dir.path(), &Spec::default());
    let rec = record::open(&path).unwrap();
    let tl = rec.timeline();
    assert_eq!(tl.len(), 12 + 5);
    use swinglab::record::reader::StepKind;
    assert!(tl[..12].iter().all(|s| s.kind == StepKind::Hit));
    assert!(tl[12..].iter().all(|s| s.kind == StepKind::Iteration));
    // After hit 5: five rows in the hit table, the fit and the signal of swing 5.
    let end = rec.step_end(&tl, 4);
    assert_eq!(rec.topic_messages_before("/hitter/hit", end).len(), 5);
    let fit = rec
        .load(rec.last_before("/hitter/fit", end).unwrap())
        .unwrap();
    assert_eq!(fit["after_swing"], 5);
    let sig = rec
        .load(rec.last_before("/hitter/signal", end).unwrap())
        .unwrap();
    assert_eq!(sig["swing"], 5);
    let written_fit5 = w
        .log
        .iter()
        .filter(|(t, _, _)| t == "/hitter/fit")
        .nth(4)
        .unwrap();
    assert_eq!(fit, written_fit5.2);
    assert!(rec.last_before("/pitcher/iterate", end).is_none());
    // The last step sees everything.
    let end = rec.step_end(&tl, tl.len() - 1);
    assert_eq!(end, rec.message_count());
    assert!(rec.last_before("/pitcher/margins", end).is_some());
    assert!(rec.last_before("/pitcher/margins", 0).is_none());
}

#[test]
fn damage_in_the_middle_is_skipped_up_to_the_next_intact_chunk() {
    for compression in [Compression::None, Compression::Zstd] {
        damage_in_the_middle(compression);
    }
}

fn damage_in_the_middle(compression: Compression) {
    let dir = tmp();
    let spec = Spec {
        compression,
        ..Spec::default()
    };
    let (path, w) = finished(dir.path(), &spec);
    let clean = record::open(&path).unwrap();
    let hit3 = clean.topic_messages("/hitter/hit")[2];
    let ci = hit3.chunk.unwrap() as usize;
    let chunk = clean.chunks[ci].clone();
    let in_chunk = clean
        .messages()
        .iter()
        .filter(|m| m.chunk == hit3.chunk)
        .count();
    let bytes = std::fs::read(&path).unwrap();

    // 1. The chunk's outer length field smashed (too long, too short): its own header still
    // locates its records and its CRC vouches for them, so nothing is lost; the data
    // section's CRC, computed with the repaired length, proves it.
    for smashed in [u64::MAX - 7, chunk.length - 9 - 1, chunk.length - 9 + 100] {
        let mut b = bytes.clone();
        let at = chunk.offset as usize + 1;
        b[at..at + 8].copy_from_slice(&smashed.to_le_bytes());
        let rec = open_bytes(b.clone(), "smashed.mcap").unwrap();
        assert_eq!(rec.status, Status::Finished, "{:?}", rec.warnings);
        assert_eq!(rec.message_count() as u64, w.messages, "{:?}", rec.warnings);
        assert!(rec.losses.is_empty(), "{:?}", rec.losses);
        assert!(
            rec.damage.iter().any(|x| x.contains(&format!(
                "chunk at byte {}: its record length",
                chunk.offset
            ))),
            "{:?}",
            rec.damage
        );
        let s = ReviewSummary::of(&rec);
        assert_eq!((s.status, s.exit_code()), ("damaged", 3), "damaged: exit 3");
        let p = dir.path().join("smashed.mcap");
        std::fs::write(&p, &b).unwrap();
        let out = dir.path().join("smashed-fixed.mcap");
        let _ = std::fs::remove_file(&out);
        let rep = record::recover(&p, &out).unwrap();
        assert_eq!((rep.kept, rep.exit_code()), (w.messages, 0), "{rep:?}");
        assert_doctor_clean(&out);
    }
    // ... but with the chunk's CRC damaged too, nothing vouches for it: lost, the scan goes
    // on at the next intact chunk.
    let mut b = bytes.clone();
    let at = chunk.offset as usize + 1;
    b[at..at + 8].copy_from_slice(&(u64::MAX - 7).to_le_bytes());
    let crc_at = chunk.offset as usize + 9 + 24;
    b[crc_at] ^= 0x01;
    let rec = open_bytes(b, "smashed.mcap").unwrap();
    assert_eq!(rec.status, Status::Finished, "{:?}", rec.warnings);
    assert_eq!(rec.message_count(), w.messages as usize - in_chunk);
    assert!(rec.damaged_bytes >= chunk.length, "{}", rec.damaged_bytes);
    assert!(
        rec.warnings
            .iter()
            .any(|x| x.contains(&format!("bytes {}..", chunk.offset))
                && x.contains("skipped to the next intact chunk")),
        "{:?}",
        rec.warnings
    );
    let s = ReviewSummary::of(&rec);
    assert_eq!((s.status, s.exit_code()), ("damaged", 3));
    assert!(s.data_lost);

    // 2. Junk inserted between two chunks: nothing lost but the junk.
    let mut b = bytes.clone();
    let junk: Vec<u8> = (0..37u8).map(|i| i.wrapping_mul(97) | 0x81).collect();
    b.splice(chunk.offset as usize..chunk.offset as usize, junk);
    let rec = open_bytes(b.clone(), "junk.mcap").unwrap();
    assert_eq!(rec.message_count() as u64, w.messages);
    assert_eq!(rec.damaged_bytes, 37);
    let junk_path = dir.path().join("junk.mcap");
    std::fs::write(&junk_path, &b).unwrap();
    let rep = record::recover(&junk_path, &dir.path().join("fixed.mcap")).unwrap();
    assert_eq!(
        (rep.kept, rep.dropped, rep.damaged_bytes),
        (w.messages, 0, 37)
    );
    assert_eq!(
        rep.exit_code(),
        3,
        "damage of unknown content counts as a loss"
    );
}

#[test]
fn markdown_topic_table_covers_every_topic() {
    let md = swinglab::record::topics::markdown_table();
    if std::env::var("PRINT_TOPIC_TABLE").is_ok() {
        println!("{md}");
    }
    let rows = md.lines().filter(|l| l.starts_with("| `/")).count();
    assert_eq!(rows, swinglab::record::topics::TOPICS.len());
    assert!(md.contains("| | `coefficients` | number[4] |"));
    assert!(md.contains("{name, limit, peak, margin, worst_time_s}[]"));
}
