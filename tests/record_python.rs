//! Recordings read back by an independent reader: Python's `mcap` package.
mod record_support;

use record_support::*;
use swinglab::record::synthetic::{self, Spec};
use swinglab::record::{self, Status, topics};

#[test]
fn python_reads_every_topic_of_a_finished_session() {
    let dir = tmp();
    let (path, w) = finished(dir.path(), &Spec::default());
    let out = python(&["indexed", path.to_str().unwrap()]);
    assert!(out["error"].is_null(), "{}", out["error"]);
    assert_eq!(out["has_summary"], true);
    assert_eq!(out["statistics_count"], w.messages);
    let got = out["topics"].as_object().unwrap();
    for t in topics::TOPICS {
        let g = &got[t.name];
        assert!(g.is_object(), "topic {} missing in {got:?}", t.name);
        assert_eq!(g["count"], w.per_topic[t.name], "{}", t.name);
        assert_eq!(g["schema_encoding"], "jsonschema", "{}", t.name);
        assert_eq!(g["schema_type"], "object", "{}", t.name);
        assert_eq!(g["schema_name"], topics::schema_name(t.name), "{}", t.name);
        assert_eq!(g["message_encoding"], "json", "{}", t.name);
        assert_eq!(g["publish_equals_log"], true, "{}", t.name);
    }
    assert_eq!(got.len(), topics::TOPICS.len());
    assert_eq!(w.per_topic["/hitter/hit"], 12);
    assert_eq!(w.per_topic["/pitcher/iterate"], 5);
    // The profile texts, byte for byte.
    let sessions = out["sessions"].as_array().unwrap();
    assert_eq!(sessions.len(), 2);
    assert_eq!(sessions[0], synthetic::BAT_PROFILE_TEXT);
    assert_eq!(sessions[1], synthetic::PITCHER_PROFILE_TEXT);
    // /session is also metadata.
    let md = out["metadata"].as_array().unwrap();
    assert_eq!(md.len(), 2, "{md:?}");
    assert_eq!(md[0]["name"], "swinglab.session");
    assert_eq!(
        md[0]["metadata"]["profile_text"],
        synthetic::BAT_PROFILE_TEXT
    );
    assert_eq!(md[0]["metadata"]["profile_name"], "wood-rod");
    assert_eq!(
        md[0]["metadata"]["schema_version"],
        record::SCHEMA_VERSION.to_string()
    );
    assert_eq!(md[1]["metadata"]["profile_kind"], "pitcher");
    // One chunk per flush: 12 hits + 5 iterations + the pitcher tail, plus the chunks the
    // /session metadata records closed before them.
    assert!(out["chunk_indexes"].as_u64().unwrap() >= 18);
}

#[test]
fn a_killed_writer_reads_back_linearly_in_python_and_in_ours() {
    let dir = tmp();
    let k = 4;
    let (path, w, flushed) = killed(dir.path(), k);
    let out = python(&["linear", path.to_str().unwrap()]);
    assert!(
        !out["error"].is_null(),
        "Python should stop at the unclosed chunk"
    );
    assert_eq!(out["topics"]["/hitter/hit"]["count"], k as u64);
    assert_eq!(out["topics"]["/hitter/signal"]["count"], k as u64);
    assert_eq!(out["topics"]["/command"]["count"], k as u64);

    let rec = record::open(&path).unwrap();
    assert_eq!(rec.count("/hitter/hit"), k);
    assert_eq!(rec.count("/hitter/fit"), k);
    assert_eq!(rec.count("/command"), k, "the unflushed command is lost");
    assert_eq!(rec.message_count() as u64, w.messages);
    match &rec.status {
        Status::Truncated { at_byte, reason } => {
            assert_eq!(*at_byte, flushed, "breaks where the open chunk starts");
            assert!(reason.contains("never closed"), "{reason}");
        }
        s => panic!("expected truncated, got {s:?}"),
    }
    // The open chunk's records are not shown (no CRC vouches for them); what of its zstd
    // stream reached the file is decoded only to count them, and the loss is listed.
    assert!(!rec.losses.is_empty());
    assert!(!rec.intact());
    // Values equal what was written.
    let hits: Vec<_> = rec
        .iter(Some("/hitter/hit"))
        .map(|r| r.unwrap().2)
        .collect();
    let written: Vec<_> = w
        .log
        .iter()
        .filter(|(t, _, _)| t == "/hitter/hit")
        .map(|(_, _, v)| v.clone())
        .collect();
    assert_eq!(hits, written);
}

#[test]
fn recover_output_is_read_by_python_make_reader() {
    let dir = tmp();
    let k = 5;
    let (path, w, _) = killed(dir.path(), k);
    let out_path = dir.path().join("recovered.mcap");
    let rep = record::recover(&path, &out_path).unwrap();
    assert_eq!(rep.kept, w.messages);
    assert!(!rep.losses.is_empty(), "the cut chunk is a loss");
    assert_eq!(rep.exit_code(), 3);
    let out = python(&["indexed", out_path.to_str().unwrap()]);
    assert!(out["error"].is_null(), "{}", out["error"]);
    assert_eq!(out["statistics_count"], w.messages);
    assert_eq!(out["topics"]["/hitter/hit"]["count"], k as u64);
    assert_eq!(
        out["topics"]["/hitter/hit"]["schema_encoding"],
        "jsonschema"
    );
    assert_eq!(out["sessions"][0], synthetic::BAT_PROFILE_TEXT);
    let names: Vec<&str> = out["metadata"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["swinglab.session", "swinglab.recovered"]);
    // Our reader sees a recovered file.
    let rec = record::open(&out_path).unwrap();
    assert_eq!(
        rec.status,
        Status::Recovered {
            kept: w.messages,
            dropped: rep.dropped
        }
    );
    assert_eq!(rec.message_count() as u64, w.messages);
}

#[test]
fn csv_export_matches_the_json_in_python() {
    let dir = tmp();
    let (path, w) = finished(dir.path(), &Spec::default());
    let rec = record::open(&path).unwrap();
    for topic in [
        "/hitter/hit",
        "/pitcher/margins",
        "/event",
        "/hitter/signal",
    ] {
        let csv = dir.path().join(format!("{}.csv", topic.replace('/', "_")));
        let mut f = std::fs::File::create(&csv).unwrap();
        let rep = record::export::export_csv(&rec, topic, &mut f).unwrap();
        drop(f);
        let n = w.per_topic[topic];
        // Rows: one per sample for array topics, one per message otherwise.
        let (rows, long) = match topic {
            "/hitter/signal" | "/hitter/spectrum" => {
                let per = if topic == "/hitter/signal" { 500 } else { 251 };
                (n * per, true)
            }
            "/pitcher/trajectory" => (n * 200, true),
            "/pitcher/margins" => (n * 2, true),
            _ => (n, false),
        };
        assert_eq!((rep.rows as u64, rep.long), (rows, long), "{topic}");
        assert_eq!(rep.messages as u64, n, "{topic}");
        let out = python(&["csv", path.to_str().unwrap(), topic, csv.to_str().unwrap()]);
        assert_eq!(out["mismatches"], serde_json::json!([]), "{topic}");
        assert_eq!(out["messages"], n, "{topic}");
        assert_eq!(out["rows"], rows, "{topic}");
        assert_eq!(out["long"], long, "{topic}");
        assert!(out["cells"].as_u64().unwrap() > 0);
        assert_eq!(out["header"][0], "log_time_ns");
    }
    // The signal in long form, the way pandas loads it.
    let mut buf = Vec::new();
    record::export::export_csv(&rec, "/hitter/signal", &mut buf).unwrap();
    let text = String::from_utf8(buf).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "log_time_ns,swing,rate_hz,t0_s,i,torque_nm,angle_rad"
    );
    let first_signal = &w
        .log
        .iter()
        .find(|(t, _, _)| t == "/hitter/signal")
        .unwrap();
    let row1: Vec<&str> = lines.nth(1).unwrap().split(',').collect();
    assert_eq!(row1[0], first_signal.1.to_string());
    assert_eq!(row1[1], "1");
    assert_eq!(row1[4], "1");
    assert_eq!(row1[5], first_signal.2["torque_nm"][1].to_string());
    assert_eq!(row1[6], first_signal.2["angle_rad"][1].to_string());
    // Margins: one row per limit.
    let mut buf = Vec::new();
    record::export::export_csv(&rec, "/pitcher/margins", &mut buf).unwrap();
    let text = String::from_utf8(buf).unwrap();
    assert!(
        text.starts_with("log_time_ns,i,margins.limit,margins.margin,margins.name,margins.peak,margins.worst_time_s\n"),
        "{text}"
    );
    assert_eq!(
        text.lines().nth(2).unwrap().split(',').nth(4),
        Some("qm_dot")
    );
    // The hit table's columns: log time, then the table's field order, arrays indexed.
    let mut buf = Vec::new();
    record::export::export_csv(&rec, "/hitter/hit", &mut buf).unwrap();
    let text = String::from_utf8(buf).unwrap();
    let header = text.lines().next().unwrap();
    assert!(
        header.starts_with("log_time_ns,swing,x_m,p_m,joint_velocity_rad_s,jerk,"),
        "{header}"
    );
    assert!(header.contains(",coefficients.0,coefficients.1,coefficients.2,coefficients.3,"));
}

#[test]
fn the_readme_python_snippets_read_finished_and_truncated_files() {
    let dir = tmp();
    let (path, w) = finished(dir.path(), &Spec::default());
    let fin = path.to_str().unwrap();
    // Snippet 0 (make_reader) on a finished file: every message.
    let out = python(&["snippet", "0", fin]);
    assert_eq!(out["snippets"], 2, "{out}");
    assert_eq!(out["messages"], w.messages, "{out}");
    // Snippet 1 (NonSeekingReader, log_time_order=False) on a killed writer's file: every
    // flushed message, then the note where the file breaks.
    let (cut, wk, _) = killed(dir.path(), 4);
    let out = python(&["snippet", "1", cut.to_str().unwrap()]);
    assert_eq!(out["messages"], wk.messages, "{out}");
    assert!(
        out["other"][0]
            .as_str()
            .unwrap()
            .starts_with("stopped at the break"),
        "{out}"
    );
    // ... and on the finished file: everything, no break.
    let out = python(&["snippet", "1", fin]);
    assert_eq!(out["messages"], w.messages, "{out}");
    assert_eq!(out["other"], serde_json::json!([]), "{out}");
}

#[test]
fn the_profile_attachment_is_read_by_python_and_kept_by_recover() {
    let dir = tmp();
    let (path, _) = finished(dir.path(), &Spec::default());
    let out = python(&["attachments", path.to_str().unwrap()]);
    assert_eq!(
        out,
        serde_json::json!([{"name": "wood-rod.toml", "media_type": "application/toml",
                            "text": synthetic::BAT_PROFILE_TEXT}])
    );
    let rec = record::open(&path).unwrap();
    assert_eq!(rec.attachments.len(), 1);
    assert_eq!(rec.attachments[0].media_type, "application/toml");
    assert_eq!(
        rec.attachment_data(0).unwrap(),
        synthetic::BAT_PROFILE_TEXT.as_bytes()
    );
    let fixed = dir.path().join("fixed.mcap");
    let rep = record::recover(&path, &fixed).unwrap();
    assert_eq!((rep.attachments, rep.exit_code()), (1, 0));
    let out = python(&["attachments", fixed.to_str().unwrap()]);
    assert_eq!(out[0]["text"], synthetic::BAT_PROFILE_TEXT);
}
