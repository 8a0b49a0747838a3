//! A panic inside the console (main thread, or another thread) restores the terminal (modes
//! and main screen) and leaves a finished, readable MCAP recording.
//!
//! The built binary runs in a pseudo-terminal (tests/support/pty_panic.py, Python's `pty`
//! plumbing and its `mcap` reader, installed by tests/py_support). `SWINGLAB_TUI_TEST_PANIC=!` (or
//! `!:thread`) makes the `!` key panic; the harness swings three times first.

mod py_support;

use serde_json::Value;
use std::process::Command;

fn run(mode: &str) -> (Value, std::path::PathBuf, tempfile::TempDir) {
    let dir = tempfile::tempdir().expect("tempdir");
    let rec = dir.path().join("panic.mcap");
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/support/pty_panic.py");
    let out = py_support::python3()
        .arg(script)
        .arg(env!("CARGO_BIN_EXE_swinglab"))
        .arg(&rec)
        .arg(mode)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("python3 is needed for the pty test (tests/py_support installs its packages)");
    assert!(
        out.status.success(),
        "harness failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).expect("harness prints JSON");
    (v, rec, dir)
}

fn check(mode: &str, expected_code: i64) {
    let (v, rec, _dir) = run(mode);
    assert_eq!(v["started"], true, "the console did not start: {v}");
    assert_eq!(v["code"], expected_code, "{v}");
    assert_eq!(v["restored"], true, "terminal modes not restored: {v}");
    assert_eq!(v["left_alt_screen"], true, "alternate screen not left: {v}");
    assert_eq!(
        v["message_after_restore"], true,
        "panic message not readable: {v}"
    );
    assert_eq!(v["mcap"], "finished", "{v}");
    assert_eq!(v["counts"]["/hitter/hit"], 3, "{v}");
    assert_eq!(v["counts"]["/session"], 1, "{v}");
    // and our own reader agrees that the file was finished
    let r = swinglab::record::open(&rec).expect("readable");
    assert_eq!(r.status, swinglab::record::Status::Finished);
    assert_eq!(r.count("/hitter/hit"), 3);
}

#[test]
fn panic_on_the_main_thread_restores_terminal_and_finishes_recording() {
    // the default panic exit code
    check("main", 101);
}

#[test]
fn panic_in_another_thread_restores_terminal_and_finishes_recording() {
    // the event loop learns of it, finishes the session and exits with an error
    check("thread", 1);
}

#[test]
fn without_a_terminal_the_console_fails_clearly() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = Command::new(env!("CARGO_BIN_EXE_swinglab"))
        .current_dir(dir.path())
        .env_remove("SWINGLAB_RECORD")
        .stdin(std::process::Stdio::null())
        .output()
        .expect("run swinglab");
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("needs a terminal") && err.contains("swinglab run SCRIPT"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    // nothing recorded: the terminal is checked before the session starts
    assert!(!dir.path().join("logs").exists());
}
