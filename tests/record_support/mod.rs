//! Shared helpers of the recording tests.
#![allow(dead_code)]

use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::Command;
use swinglab::record::Recorder;
use swinglab::record::synthetic::{self, Spec, Written};

/// Runs the independent Python reader (`tests/py/mcap_check.py`) and parses its JSON output.
/// Fails with a clear message when Python or its `mcap` package is missing.
pub fn python(args: &[&str]) -> Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/py/mcap_check.py");
    let probe = Command::new("python3")
        .args(["-c", "import mcap"])
        .output()
        .unwrap_or_else(|e| panic!("these tests need python3 with the `mcap` package: {e}"));
    assert!(
        probe.status.success(),
        "Python's `mcap` package is missing: run `python3 -m pip install mcap` (.ci/run does): {}",
        String::from_utf8_lossy(&probe.stderr)
    );
    let out = Command::new("python3")
        .arg(&script)
        .args(args)
        .output()
        .expect("run python3");
    assert!(
        out.status.success(),
        "python {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "python output is not JSON ({e}): {}",
            String::from_utf8_lossy(&out.stdout)
        )
    })
}

pub fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

/// A finished synthetic session.
pub fn finished(dir: &Path, spec: &Spec) -> (PathBuf, Written) {
    let path = dir.join("session.mcap");
    let w = synthetic::write_session(&path, spec).expect("write session");
    (path, w)
}

/// A writer "killed" after `hits` flushed hits, in the middle of the next hit: the next hit's
/// messages (more than the BufWriter holds) were written but neither flushed nor finished, so
/// the file ends inside a chunk that still has its placeholder header.
pub fn killed(dir: &Path, hits: usize) -> (PathBuf, Written, u64) {
    let path = dir.join("killed.mcap");
    let mut rec = Recorder::create(&path).expect("create");
    let spec = Spec {
        hits,
        iterations: 0,
        ..Spec::default()
    };
    let w = synthetic::write_into(&mut rec, &spec).expect("write");
    let flushed = std::fs::metadata(&path).unwrap().len();
    let swing = hits + 1;
    rec.write(
        "/command",
        9_000_000_000_000,
        &json!({"line": "swing 1", "source": "script"}),
    )
    .unwrap();
    let torque: Vec<f64> = (0..4000).map(|i| (i as f64).sin()).collect();
    rec.write(
        "/hitter/signal",
        9_000_000_000_001,
        &json!({"swing": swing, "rate_hz": 1000.0, "t0_s": 0.0, "t0_ns": 9_000_000_000_001u64,
                "t_s": torque, "torque_nm": torque, "angle_rad": torque}),
    )
    .unwrap();
    // The process dies: no Drop, no finish, the BufWriter's buffer is lost.
    std::mem::forget(rec);
    let len = std::fs::metadata(&path).unwrap().len();
    assert!(
        len > flushed,
        "part of the open chunk should have reached the file"
    );
    (path, w, flushed)
}
