//! Compression, the official mcap CLI's view of our files, honest exit codes and the writer's
//! create/fail rules (issues 11 and 12).
mod record_support;

use record_support::*;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use swinglab::record::reader::open_bytes;
use swinglab::record::summary::ReviewSummary;
use swinglab::record::synthetic::{self, Spec};
use swinglab::record::{self, Compression, RecordError, RecordOptions, Recorder, Status};

fn summary_json(path: &Path) -> (i32, Value) {
    let (code, out, err) = swinglab(&["review", path.to_str().unwrap(), "--summary", "--json"]);
    let v: Value = serde_json::from_str(out.trim())
        .unwrap_or_else(|e| panic!("not JSON ({e}): {out:?} / {err}"));
    (code, v)
}

/// A real session of the program: `swinglab run SCRIPT --record OUT`.
fn run_script(script: &str, out: &Path) {
    let (code, _, err) = swinglab(&["run", script, "--record", out.to_str().unwrap()]);
    assert_eq!(code, 0, "swinglab run {script}: {err}");
}

fn spec(compression: Compression) -> Spec {
    Spec {
        compression,
        ..Spec::default()
    }
}

/// Every message of a file as (topic, log time, value), via our reader.
fn messages(path: &Path) -> Vec<(String, u64, Value)> {
    let rec = record::open(path).unwrap();
    rec.iter(None)
        .map(|r| {
            let (t, time, v) = r.unwrap();
            (t.to_string(), time, v)
        })
        .collect()
}

#[test]
fn mcap_doctor_passes_recordings_compressed_and_not_and_recover_output() {
    let dir = tmp();
    let mut files: Vec<PathBuf> = Vec::new();
    for (i, c) in [Compression::Zstd, Compression::Lz4, Compression::None]
        .into_iter()
        .enumerate()
    {
        let p = dir.path().join(format!("synthetic-{i}.mcap"));
        synthetic::write_session(&p, &spec(c)).unwrap();
        files.push(p);
    }
    // Real sessions of both experiments.
    for script in [
        "profiles/scripts/wood-rod.swl",
        "profiles/scripts/pitcher.swl",
    ] {
        let p = dir.path().join(format!(
            "{}.mcap",
            Path::new(script).file_stem().unwrap().to_str().unwrap()
        ));
        run_script(script, &p);
        files.push(p);
    }
    // recover's output: of a finished file, of a killed writer, of a damaged file.
    let (killed_path, _, _) = killed(dir.path(), 3);
    let mut damaged = std::fs::read(&files[0]).unwrap();
    let n = damaged.len();
    damaged[n / 2] ^= 0x40;
    let damaged_path = dir.path().join("damaged.mcap");
    std::fs::write(&damaged_path, &damaged).unwrap();
    for (i, input) in [files[0].clone(), killed_path, damaged_path]
        .iter()
        .enumerate()
    {
        let out = dir.path().join(format!("recovered-{i}.mcap"));
        record::recover(input, &out).unwrap();
        files.push(out);
    }
    for f in &files {
        assert_doctor_clean(f);
        let (code, v) = summary_json(f);
        assert_eq!(code, 0, "{}: {v}", f.display());
    }
    // The default is zstd, every chunk.
    let (_, info) = mcap_cli(&["info", files[3].to_str().unwrap()]);
    assert!(info.contains("zstd: ["), "{info}");
    let rec = record::open(&files[3]).unwrap();
    assert!(rec.chunks.iter().all(|c| c.compression == "zstd"));
    let rec = record::open(&files[1]).unwrap();
    assert!(rec.chunks.iter().all(|c| c.compression == "lz4"));
}

#[test]
fn files_rewritten_by_mcap_compress_and_decompress_read_the_same() {
    let dir = tmp();
    let orig = dir.path().join("orig.mcap");
    run_script("profiles/scripts/wood-rod.swl", &orig);
    let o = orig.to_str().unwrap();
    let variants: Vec<(&str, Vec<&str>)> = vec![
        ("zstd", vec!["compress"]),
        ("lz4", vec!["compress", "--compression", "lz4"]),
        ("none", vec!["decompress"]),
        ("big-chunks", vec!["compress", "--chunk-size", "8388608"]),
    ];
    let want = messages(&orig);
    assert!(want.len() > 20);
    let (code, want_summary) = summary_json(&orig);
    assert_eq!(code, 0, "{want_summary}");
    let export = |p: &Path, topic: &str| -> (i32, String) {
        let (code, out, err) = swinglab(&[
            "export",
            p.to_str().unwrap(),
            "--topic",
            topic,
            "--csv",
            "-",
        ]);
        assert!(code == 0, "export {topic} of {}: {err}", p.display());
        (code, out)
    };
    let replay = |p: &Path| -> String {
        let (code, out, err) = swinglab(&["run", p.to_str().unwrap(), "--no-record", "--json"]);
        assert_eq!(code, 0, "replay {}: {err}", p.display());
        // Drop the wall-clock fields: the events must be the same, not their times.
        out.lines()
            .map(|l| {
                let mut v: Value = serde_json::from_str(l).unwrap();
                if let Some(o) = v.as_object_mut() {
                    o.retain(|k, _| {
                        !k.contains("time") && !k.ends_with("_ns") && !k.contains("elapsed")
                    });
                }
                v.to_string()
            })
            .collect::<Vec<_>>()
            .join("\n")
    };
    let want_replay = replay(&orig);
    assert!(want_replay.lines().count() > 5, "{want_replay}");
    for (name, args) in variants {
        let out = dir.path().join(format!("{name}.mcap"));
        let mut a = args.clone();
        a.extend([o, "-o", out.to_str().unwrap()]);
        let (code, text) = mcap_cli(&a);
        assert_eq!(code, 0, "mcap {a:?}: {text}");
        let rec = record::open(&out).unwrap();
        let expect_compression = match name {
            "lz4" => "lz4",
            "none" => "",
            _ => "zstd",
        };
        assert!(
            rec.chunks
                .iter()
                .all(|c| c.compression == expect_compression),
            "{name}"
        );
        assert!(rec.warnings.is_empty(), "{name}: {:?}", rec.warnings);
        // review --summary: exit 0, the same session.
        let (code, v) = summary_json(&out);
        assert_eq!(code, 0, "{name}: {v}");
        for k in ["messages", "hits", "profile", "seed", "sweet_spot_m"] {
            assert_eq!(v[k], want_summary[k], "{name}: {k}");
        }
        // The same messages, value for value.
        assert_eq!(messages(&out), want, "{name}");
        // export: the same CSV for every topic.
        for t in &rec.topics {
            assert_eq!(
                export(&out, &t.name),
                export(&orig, &t.name),
                "{name} {}",
                t.name
            );
        }
        // replay: the same events.
        assert_eq!(replay(&out), want_replay, "{name}");
    }
}

#[test]
fn a_chunk_header_damaged_into_zero_messages_is_a_loss_counted_from_its_index() {
    // issue 12 item 2: a damaged chunk header made the chunk read as "0 messages" and the
    // file "finished, nothing lost". Damage the compression string's length of hit 3's chunk.
    for c in [Compression::None, Compression::Zstd] {
        let dir = tmp();
        let (path, w) = finished(dir.path(), &spec(c));
        let clean = record::open(&path).unwrap();
        let hit3 = clean.topic_messages("/hitter/hit")[2];
        let chunk = clean.chunks[hit3.chunk.unwrap() as usize].clone();
        let in_chunk = chunk.messages;
        assert!(in_chunk >= 4, "{in_chunk}");
        let mut b = std::fs::read(&path).unwrap();
        b[chunk.offset as usize + 9 + 28] ^= 0x0b;
        let rec = open_bytes(b.clone(), "damaged.mcap").unwrap();
        assert_eq!(rec.message_count() as u64, w.messages - in_chunk, "{c:?}");
        assert_eq!(
            rec.skipped_messages, in_chunk,
            "{c:?}: counted from the message index"
        );
        let s = ReviewSummary::of(&rec);
        assert_eq!(s.exit_code(), 3, "{c:?}: {:?}", s.problems);
        assert!(s.data_lost);
        let p = dir.path().join("damaged.mcap");
        std::fs::write(&p, &b).unwrap();
        let (code, out, _) = swinglab(&[
            "recover",
            p.to_str().unwrap(),
            dir.path().join("fixed.mcap").to_str().unwrap(),
        ]);
        assert_eq!(code, 3, "{out}");
        assert!(out.contains("some data lost"), "{out}");
    }
}

#[test]
fn a_chunk_with_a_damaged_opcode_or_size_field_is_salvaged_by_its_crc() {
    let dir = tmp();
    let (path, w) = finished(dir.path(), &spec(Compression::Zstd));
    let clean = record::open(&path).unwrap();
    let chunk = clean.chunks[3].clone();
    let bytes = std::fs::read(&path).unwrap();
    // The opcode byte flipped into a statistics record (issue 12's `b[…]=0x0b`).
    let mut b = bytes.clone();
    b[chunk.offset as usize] = 0x0b;
    // A damaged uncompressed_size (u64::MAX) in another chunk: nothing is reserved for it.
    let other = clean.chunks[5].clone();
    let at = other.offset as usize + 9 + 16;
    b[at..at + 8].copy_from_slice(&u64::MAX.to_le_bytes());
    let rec = open_bytes(b.clone(), "salvage.mcap").unwrap();
    assert_eq!(rec.message_count() as u64, w.messages, "{:?}", rec.warnings);
    assert!(rec.losses.is_empty(), "{:?}", rec.losses);
    assert_eq!(rec.damage.len(), 2, "{:?}", rec.damage);
    assert_eq!(ReviewSummary::of(&rec).exit_code(), 3, "damaged");
    let p = dir.path().join("salvage.mcap");
    std::fs::write(&p, &b).unwrap();
    let out = dir.path().join("fixed.mcap");
    let rep = record::recover(&p, &out).unwrap();
    // Nothing lost: the data section's CRC, computed with the repaired fields, proves it.
    assert_eq!((rep.kept, rep.exit_code()), (w.messages, 0), "{rep:?}");
    assert_doctor_clean(&out);
    assert_eq!(messages(&out), messages(&path));
}

#[test]
fn recover_of_magic_and_random_bytes_says_nothing_readable() {
    let dir = tmp();
    let p = dir.path().join("random.mcap");
    let mut b = mcap::MAGIC.to_vec();
    let mut x = 0x2545_f491_4f6c_dd1du64;
    for _ in 0..5000 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        b.push((x >> 24) as u8);
    }
    std::fs::write(&p, &b).unwrap();
    let (code, out, _) = swinglab(&[
        "recover",
        p.to_str().unwrap(),
        dir.path().join("o.mcap").to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{out}");
    assert!(!out.contains("nothing lost"), "{out}");
    let (code, v) = summary_json(&p);
    assert_eq!(code, 1, "{v}");
}

#[test]
fn export_and_replay_of_a_truncated_recording_exit_3_after_doing_what_they_can() {
    let dir = tmp();
    let orig = dir.path().join("orig.mcap");
    run_script("profiles/scripts/wood-rod.swl", &orig);
    let bytes = std::fs::read(&orig).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let rec = record::open(&cut).unwrap();
    let hits = rec.count("/hitter/hit");
    let commands = rec.count("/command");
    assert!(hits >= 1 && commands >= 2, "{hits} {commands}");
    // export: the CSV of what could be read, a warning, exit 3.
    let csv = dir.path().join("hits.csv");
    let (code, _, err) = swinglab(&[
        "export",
        cut.to_str().unwrap(),
        "--topic",
        "/hitter/hit",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("some data may be missing"), "{err}");
    assert_eq!(
        std::fs::read_to_string(&csv).unwrap().lines().count(),
        hits + 1
    );
    // The intact file exports with 0.
    let (code, _, err) = swinglab(&[
        "export",
        orig.to_str().unwrap(),
        "--topic",
        "/hitter/hit",
        "--csv",
        "-",
    ]);
    assert_eq!(code, 0, "{err}");
    // replay: the commands it holds are replayed, with a warning, exit 3.
    let (code, out, err) = swinglab(&["run", cut.to_str().unwrap(), "--no-record"]);
    assert_eq!(code, 3, "{out}\n{err}");
    assert!(
        err.contains(&format!(
            "replaying the {commands} command(s) it still holds"
        )),
        "{err}"
    );
    assert!(!out.is_empty());
}

#[test]
fn not_regular_files_are_refused_by_name() {
    let dir = tmp();
    let fifo = dir.path().join("pipe.mcap");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    let mut cases: Vec<(PathBuf, &str)> = vec![
        (PathBuf::from("/dev/zero"), "a character device"),
        (dir.path().to_path_buf(), "a directory"),
    ];
    if made {
        cases.push((fifo, "a FIFO"));
    }
    for (p, kind) in cases {
        let ps = p.to_str().unwrap();
        let (code, v) = summary_json(&p);
        assert_eq!(code, 1, "{v}");
        let reason = v["reason"].as_str().unwrap();
        assert!(
            reason.contains(kind) && reason.contains(ps) && !reason.contains("empty"),
            "{reason}"
        );
        let (code, _, err) = swinglab(&["export", ps, "--topic", "/x", "--csv", "-"]);
        assert_eq!(code, 1);
        assert!(err.contains(kind), "{err}");
        let out = dir.path().join("out.mcap");
        let (code, _, err) = swinglab(&["recover", ps, out.to_str().unwrap()]);
        assert_eq!(code, 1);
        assert!(err.contains(kind), "{err}");
    }
}

#[test]
fn the_recorder_never_overwrites_unless_asked() {
    let dir = tmp();
    let p = dir.path().join("a.mcap");
    synthetic::write_session(&p, &Spec::default()).unwrap();
    let before = std::fs::read(&p).unwrap();
    let e = Recorder::create(&p).err().expect("refused");
    assert!(matches!(e, RecordError::Exists { .. }), "{e}");
    let text = e.to_string();
    assert!(
        text.contains("a.mcap already exists") && text.contains("--overwrite"),
        "{text}"
    );
    assert_eq!(std::fs::read(&p).unwrap(), before, "untouched");
    // --overwrite replaces it.
    let mut r = Recorder::create_with(
        &p,
        &RecordOptions {
            overwrite: true,
            ..RecordOptions::default()
        },
    )
    .unwrap();
    r.write("/event", 1, &json!({"kind": "info", "text": "new"}))
        .unwrap();
    r.finish().unwrap();
    assert_eq!(record::open(&p).unwrap().message_count(), 1);
    // A parent that is a file, a path that is a directory.
    let file = dir.path().join("logs");
    std::fs::write(&file, "not a directory").unwrap();
    let e = Recorder::create(&file.join("x.mcap")).err().unwrap();
    assert!(
        matches!(e, RecordError::NotADirectory { .. }) && e.to_string().contains("logs"),
        "{e}"
    );
    let e = Recorder::create(dir.path()).err().unwrap();
    assert!(matches!(e, RecordError::IsADirectory { .. }), "{e}");
}

#[test]
fn default_names_cannot_collide_even_in_one_millisecond() {
    let dir = tmp();
    let logs = dir.path().join("logs");
    // 2026-12-16T05:31:07.123Z.
    let at = std::time::UNIX_EPOCH + std::time::Duration::from_millis(1_797_399_067_123);
    let mut names = Vec::new();
    for _ in 0..3 {
        let r = Recorder::create_in(&logs, "wood rod", at, &RecordOptions::default()).unwrap();
        names.push(r.path().file_name().unwrap().to_str().unwrap().to_string());
        r.finish().unwrap();
    }
    assert_eq!(
        names,
        [
            "2026-12-16T05-31-07.123Z-wood-rod.mcap",
            "2026-12-16T05-31-07.123Z-wood-rod-2.mcap",
            "2026-12-16T05-31-07.123Z-wood-rod-3.mcap"
        ]
    );
    // Eight sessions starting at once (threads racing on one name): eight files.
    let paths: Vec<PathBuf> = std::thread::scope(|s| {
        let hs: Vec<_> = (0..8)
            .map(|_| {
                s.spawn(|| {
                    let mut r =
                        Recorder::create_in(&logs, "race", at, &RecordOptions::default()).unwrap();
                    r.write("/event", 1, &json!({"kind": "info", "text": "mine"}))
                        .unwrap();
                    r.finish().unwrap()
                })
            })
            .collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let unique: std::collections::BTreeSet<_> = paths.iter().collect();
    assert_eq!(unique.len(), 8);
    for p in &paths {
        let rec = record::open(p).unwrap();
        assert_eq!((rec.message_count(), rec.intact()), (1, true));
    }
}

#[test]
fn a_full_disk_fails_once_with_its_cause_and_stays_failed() {
    // /dev/full: every write fails with ENOSPC.
    if !Path::new("/dev/full").exists() {
        eprintln!("no /dev/full on this system: skipped");
        return;
    }
    let mut r = Recorder::create_with(
        Path::new("/dev/full"),
        &RecordOptions {
            overwrite: true,
            ..RecordOptions::default()
        },
    )
    .unwrap();
    let big: Vec<f64> = (0..2000).map(f64::from).collect();
    let msg = json!({"swing": 1, "rate_hz": 1e3, "t0_s": 0.0, "torque_nm": big, "angle_rad": big});
    let mut first = None;
    for i in 0..50 {
        let res = r.write("/hitter/signal", i, &msg).and_then(|_| r.flush());
        if let Err(e) = res {
            first = Some(e);
            break;
        }
    }
    let first = first.expect("a write to /dev/full fails");
    assert!(matches!(first, RecordError::Write { .. }), "{first}");
    let text = first.to_string();
    assert!(text.contains("No space left on device"), "{text}");
    assert!(!text.contains("attempted another write"), "{text}");
    // From then on: the same cause, without writing.
    assert_eq!(
        r.failure(),
        Some(std::io::Error::from_raw_os_error(28).to_string().as_str())
    );
    for _ in 0..3 {
        let e = r.write("/hitter/signal", 99, &msg).unwrap_err();
        assert!(matches!(e, RecordError::Stopped { .. }), "{e}");
        assert!(e.to_string().contains("No space left on device"), "{e}");
    }
    let e = r.finish().unwrap_err();
    assert!(e.to_string().contains("No space left on device"), "{e}");
}

#[test]
fn compression_makes_the_files_smaller_and_stays_deterministic() {
    let dir = tmp();
    let mut sizes = Vec::new();
    for c in [Compression::None, Compression::Zstd, Compression::Lz4] {
        let a = dir.path().join(format!("{c:?}-a.mcap"));
        let b = dir.path().join(format!("{c:?}-b.mcap"));
        synthetic::write_session(&a, &spec(c)).unwrap();
        synthetic::write_session(&b, &spec(c)).unwrap();
        let (a, b) = (std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
        assert!(a == b, "{c:?}: two recordings of one session differ");
        sizes.push(a.len());
    }
    // The synthetic signals are random numbers (≈ 17 significant digits each), the hardest
    // case for a compressor; zstd still saves a third.
    assert!(
        (sizes[1] as f64) < 0.67 * sizes[0] as f64,
        "zstd {} vs none {}",
        sizes[1],
        sizes[0]
    );
    assert!(sizes[2] < sizes[0], "lz4 {} vs none {}", sizes[2], sizes[0]);
}

#[test]
fn a_killed_zstd_writer_keeps_every_flushed_hit() {
    let dir = tmp();
    let (path, w, flushed) = killed_with(dir.path(), 3, Compression::Zstd);
    let rec = record::open(&path).unwrap();
    assert!(
        matches!(&rec.status, Status::Truncated { at_byte, .. } if *at_byte == flushed),
        "{:?}",
        rec.status
    );
    assert_eq!(rec.message_count() as u64, w.messages);
    assert_eq!(rec.count("/hitter/hit"), 3);
    let (code, v) = summary_json(&path);
    assert_eq!(code, 3, "{v}");
}

#[test]
fn flush_if_older_batches_by_log_time() {
    let dir = tmp();
    let p = dir.path().join("batched.mcap");
    let mut r = Recorder::create(&p).unwrap();
    let ms = 1_000_000u64;
    let mut flushes = 0;
    // 100 iterations 40 ms apart (25 per second), batched to 1 s of log time.
    for it in 1..=100u64 {
        r.write(
            "/pitcher/iterate",
            it * 40 * ms,
            &json!({"iteration": it, "objective": -1.0, "distance_m": 15.0,
                    "constraint_violation": 0.0, "step_size": 0.5}),
        )
        .unwrap();
        if r.flush_if_older(1000 * ms).unwrap() {
            flushes += 1;
        }
    }
    r.flush().unwrap();
    r.finish().unwrap();
    // A chunk closes when its first and last messages are 1 s apart: 26 iterations each.
    assert_eq!(flushes, 3);
    let rec = record::open(&p).unwrap();
    assert_eq!(rec.chunks.len(), 4);
    assert_eq!(rec.chunks[0].messages, 26);
    assert!(rec.intact());
}
