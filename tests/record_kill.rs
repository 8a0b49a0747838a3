//! A writer process really killed (SIGKILL) mid-session: the test re-runs its own binary as
//! the child (env `SWINGLAB_REC_CHILD`), which records 4 flushed hits, starts a 5th without
//! flushing, reports on stdout and waits to be killed.
mod record_support;

use record_support::*;
use serde_json::json;
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use swinglab::record::synthetic::{self, Spec};
use swinglab::record::{self, Recorder, Status};

const HITS: usize = 4;

fn child(path: &str) {
    let mut rec = Recorder::create(std::path::Path::new(path)).unwrap();
    let spec = Spec {
        hits: HITS,
        iterations: 0,
        ..Spec::default()
    };
    synthetic::write_into(&mut rec, &spec).unwrap();
    println!("SWINGLAB-CHILD flushed {HITS}");
    let big: Vec<f64> = (0..5000).map(|i| i as f64 * 0.5).collect();
    rec.write(
        "/hitter/signal",
        1 << 50,
        &json!({"swing": HITS + 1, "rate_hz": 1e3, "t0_s": 0.0, "t0_ns": 1u64 << 50,
        "t_s": big, "torque_nm": big, "angle_rad": big}),
    )
    .unwrap();
    println!("SWINGLAB-CHILD mid-hit");
    // Wait to be killed (give up after a minute if the parent died).
    std::thread::sleep(std::time::Duration::from_secs(60));
    std::process::abort();
}

#[test]
fn a_sigkilled_writer_keeps_every_flushed_hit() {
    if let Ok(path) = std::env::var("SWINGLAB_REC_CHILD") {
        child(&path);
        return;
    }
    let dir = tmp();
    let path = dir.path().join("killed.mcap");
    let mut kid = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "a_sigkilled_writer_keeps_every_flushed_hit",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("SWINGLAB_REC_CHILD", &path)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let out = kid.stdout.take().unwrap();
    let mut seen = Vec::new();
    for line in BufReader::new(out).lines() {
        let line = line.unwrap();
        if line.contains("SWINGLAB-CHILD") {
            seen.push(line.clone());
            if line.ends_with("mid-hit") {
                break;
            }
        }
    }
    assert_eq!(
        seen.len(),
        2,
        "child did not reach the kill point: {seen:?}"
    );
    kid.kill().unwrap(); // SIGKILL on Unix: no Drop, no finish
    kid.wait().unwrap();

    let py = python(&["linear", path.to_str().unwrap()]);
    assert_eq!(py["topics"]["/hitter/hit"]["count"], HITS as u64, "{py}");
    assert!(!py["error"].is_null());
    let rec = record::open(&path).unwrap();
    assert!(
        matches!(rec.status, Status::Truncated { .. }),
        "{:?}",
        rec.status
    );
    assert_eq!(rec.count("/hitter/hit"), HITS);
    assert_eq!(rec.count("/hitter/signal"), HITS);
    let out = dir.path().join("recovered.mcap");
    let rep = record::recover(&path, &out).unwrap();
    assert_eq!(rep.kept as usize, rec.message_count());
    assert_eq!(rep.exit_code(), 3);
    let py = python(&["indexed", out.to_str().unwrap()]);
    assert!(py["error"].is_null(), "{py}");
    assert_eq!(py["topics"]["/hitter/hit"]["count"], HITS as u64);
}
