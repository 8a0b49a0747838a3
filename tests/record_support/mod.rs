//! Shared helpers of the recording tests.
#![allow(dead_code)]

use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::Command;
use swinglab::record::synthetic::{self, Spec, Written};
use swinglab::record::{Compression, RecordOptions, Recorder};

#[path = "../py_support/mod.rs"]
mod py_support;

/// Runs the independent Python reader (`tests/py/mcap_check.py`) and parses its JSON output.
/// The interpreter has the packages of `tests/py/requirements.txt` (see `py_support`).
pub fn python(args: &[&str]) -> Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/py/mcap_check.py");
    let out = py_support::python3()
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
    killed_with(dir, hits, Compression::default())
}

/// [`killed`] with another chunk compression.
pub fn killed_with(dir: &Path, hits: usize, compression: Compression) -> (PathBuf, Written, u64) {
    let path = dir.join("killed.mcap");
    let mut rec = Recorder::create_with(
        &path,
        &RecordOptions {
            overwrite: false,
            compression,
        },
    )
    .expect("create");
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
    // Pseudo-random samples: they do not compress, so part of the chunk reaches the file.
    let torque: Vec<f64> = (0..20_000)
        .map(|i| ((i as f64) * 12.9898).sin() * 43_758.545)
        .collect();
    rec.write(
        "/hitter/signal",
        9_000_000_000_001,
        &json!({"swing": swing, "rate_hz": 1000.0, "t0_s": 0.0, "torque_nm": torque, "angle_rad": torque}),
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

/// Runs the official mcap CLI (`../shared/tools/mcap`, relative to the project root).
pub fn mcap_cli(args: &[&str]) -> (i32, String) {
    let tool = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/tools/mcap");
    assert!(
        tool.exists(),
        "the official mcap CLI is expected at {} (see the project's tools)",
        tool.display()
    );
    let out = Command::new(&tool).args(args).output().expect("run mcap");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.code().unwrap_or(-1), text)
}

/// `mcap doctor FILE` exits 0 and prints no warning or error.
pub fn assert_doctor_clean(path: &Path) {
    let (code, text) = mcap_cli(&["doctor", path.to_str().unwrap()]);
    assert_eq!(code, 0, "mcap doctor {}: {text}", path.display());
    let lower = text.to_lowercase();
    assert!(
        !lower.contains("warn") && !lower.contains("error"),
        "mcap doctor {}: {text}",
        path.display()
    );
    let (code, text) = mcap_cli(&["info", path.to_str().unwrap()]);
    assert_eq!(code, 0, "mcap info {}: {text}", path.display());
}

/// Runs the swinglab binary: (exit code, stdout, stderr).
pub fn swinglab(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_swinglab"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run swinglab");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}
