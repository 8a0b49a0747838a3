//! Recorded sessions read back by an independent reader (Python's `mcap` package, installed by
//! `.ci/run`), a SIGKILLed run, `recover`, and a replay of the `/command` topic.

use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_swinglab")
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn py(args: &[&str]) -> String {
    let out = Command::new("python3")
        .arg(root().join("tests/py/session_mcap.py"))
        .args(args)
        .output()
        .expect("python3 (with the `mcap` package: pip install mcap) must be installed");
    assert!(
        out.status.success(),
        "python {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn run(script: &Path, record: &Path) -> std::process::Output {
    let out = Command::new(bin())
        .current_dir(root())
        .arg("run")
        .arg(script)
        .arg("--record")
        .arg(record)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{:?}\n{}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

const HITTER_SCRIPT: &str = "# recorded session\nprofile bats/wood-rod\nseed 5\nswing 3\nhit 0.2\nset alpha 0.3\nauto max=7 tol=0\n";

#[test]
fn python_reads_a_recorded_session() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("s.swl");
    let pitch_steps = 2;
    std::fs::write(
        &script,
        format!("{HITTER_SCRIPT}profile pitchers/dlr-pitcher\nstep {pitch_steps}\npitch\n"),
    )
    .unwrap();
    let mcap = dir.path().join("s.mcap");
    run(&script, &mcap);
    let s: Value = serde_json::from_str(&py(&["summary", mcap.to_str().unwrap()])).unwrap();
    let counts = &s["counts"];
    // 3 opening + 1 manual + auto up to 7 swings in all.
    let hits = counts["/hitter/hit"].as_u64().unwrap();
    assert_eq!(hits, 7, "{s}");
    for t in ["/hitter/signal", "/hitter/spectrum"] {
        assert_eq!(counts[t].as_u64(), Some(hits), "{t}: {s}");
    }
    // One fit per hit, plus the refit after `set alpha`.
    assert_eq!(counts["/hitter/fit"].as_u64(), Some(hits + 1), "{s}");
    assert_eq!(
        counts["/pitcher/iterate"].as_u64(),
        Some(pitch_steps),
        "{s}"
    );
    // One trajectory + margins after the steps, one after `pitch`.
    assert_eq!(counts["/pitcher/trajectory"].as_u64(), Some(2), "{s}");
    assert_eq!(counts["/pitcher/margins"].as_u64(), Some(2), "{s}");
    // Every command line of the script, in order.
    assert_eq!(counts["/command"].as_u64(), Some(9), "{s}");
    assert!(counts["/event"].as_u64().unwrap() >= 1);
    for (topic, enc) in s["schemas"].as_object().unwrap() {
        assert_eq!(enc, "jsonschema", "{topic}");
        assert_eq!(s["message_encodings"][topic], "json", "{topic}");
    }
    // The recorded profiles are the files they came from, byte for byte.
    let sessions = s["sessions"].as_array().unwrap();
    // `/session` is written at profile selection and again when the seed changes.
    let bats: Vec<&Value> = sessions
        .iter()
        .filter(|m| m["profile_kind"] == "bat")
        .collect();
    assert_eq!(bats.len(), 2);
    assert_eq!(bats[0]["seed"], 0);
    let bat = bats[1];
    let text = std::fs::read_to_string(root().join("profiles/bats/wood-rod.toml")).unwrap();
    assert_eq!(bat["profile_text"].as_str().unwrap(), text);
    assert_eq!(bat["seed"], 5);
    let pitcher = sessions
        .iter()
        .find(|m| m["profile_kind"] == "pitcher")
        .unwrap();
    let text = std::fs::read_to_string(root().join("profiles/pitchers/dlr-pitcher.toml")).unwrap();
    assert_eq!(pitcher["profile_text"].as_str().unwrap(), text);
    assert!(
        s["metadata"]
            .as_array()
            .unwrap()
            .iter()
            .any(|m| m == "swinglab.session")
    );
}

#[test]
fn replaying_the_command_topic_reproduces_the_hits_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("s.swl");
    std::fs::write(&script, HITTER_SCRIPT).unwrap();
    let first = dir.path().join("first.mcap");
    run(&script, &first);
    let commands = py(&["commands", first.to_str().unwrap()]);
    assert!(
        commands.starts_with("profile bats/wood-rod\nseed 5\n"),
        "{commands}"
    );
    let replay = dir.path().join("replay.swl");
    std::fs::write(&replay, &commands).unwrap();
    let second = dir.path().join("second.mcap");
    run(&replay, &second);
    let a: Value = serde_json::from_str(&py(&["hits", first.to_str().unwrap()])).unwrap();
    let b: Value = serde_json::from_str(&py(&["hits", second.to_str().unwrap()])).unwrap();
    assert_eq!(a.as_array().unwrap().len(), 7);
    assert_eq!(a, b);
    // And the replay's own /command topic is the same script again.
    assert_eq!(py(&["commands", second.to_str().unwrap()]), commands);
    // `swinglab run FILE.mcap` replays the recording's /command topic directly.
    let third = dir.path().join("third.mcap");
    run(&first, &third);
    let c: Value = serde_json::from_str(&py(&["hits", third.to_str().unwrap()])).unwrap();
    assert_eq!(a, c);
}

#[test]
fn a_sigkilled_run_keeps_every_hit_and_recovers() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("long.swl");
    std::fs::write(&script, "profile bats/wood-rod\nseed 2\nswing 10000\n").unwrap();
    let mcap = dir.path().join("killed.mcap");
    let mut child = Command::new(bin())
        .current_dir(root())
        .arg("run")
        .arg(&script)
        .arg("--record")
        .arg(&mcap)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let k = 6;
    let mut seen = 0;
    let reader = BufReader::new(child.stdout.take().unwrap());
    for line in reader.lines() {
        let line = line.unwrap();
        if line.starts_with("swing ") {
            seen += 1;
            if seen == k {
                break;
            }
        }
    }
    assert_eq!(seen, k);
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
    // A linear read of the unfinished file yields at least the k hits printed (the printer
    // subscribes after the recorder, so a printed hit is already flushed), in order.
    let hits: Value = serde_json::from_str(&py(&["linear-hits", mcap.to_str().unwrap()])).unwrap();
    let hits = hits.as_array().unwrap();
    assert!(hits.len() >= k, "{} hits", hits.len());
    for (i, h) in hits.iter().enumerate() {
        assert_eq!(h["swing"].as_u64(), Some(i as u64 + 1));
    }
    // `swinglab recover` makes an indexed file that make_reader reads.
    let fixed = dir.path().join("fixed.mcap");
    let out = Command::new(bin())
        .arg("recover")
        .arg(&mcap)
        .arg(&fixed)
        .output()
        .unwrap();
    let code = out.status.code();
    assert!(
        code == Some(0) || code == Some(3),
        "recover: {:?} {}",
        code,
        String::from_utf8_lossy(&out.stderr)
    );
    let s: Value = serde_json::from_str(&py(&["summary", fixed.to_str().unwrap()])).unwrap();
    assert!(
        s["counts"]["/hitter/hit"].as_u64().unwrap() >= k as u64,
        "{s}"
    );
    let rh: Value = serde_json::from_str(&py(&["hits", fixed.to_str().unwrap()])).unwrap();
    assert_eq!(&rh.as_array().unwrap()[..k], &hits[..k]);
}

#[test]
fn sigterm_and_ctrl_c_finish_the_recording() {
    for signal in ["TERM", "INT"] {
        let dir = tempfile::tempdir().unwrap();
        let script = dir.path().join("long.swl");
        std::fs::write(&script, "profile bats/copper-tube\nswing 10000\n").unwrap();
        let mcap = dir.path().join("term.mcap");
        let mut child = Command::new(bin())
            .current_dir(root())
            .arg("run")
            .arg(&script)
            .arg("--record")
            .arg(&mcap)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let reader = BufReader::new(child.stdout.take().unwrap());
        let mut seen = 0;
        for line in reader.lines() {
            if line.unwrap().starts_with("swing ") {
                seen += 1;
                if seen == 3 {
                    break;
                }
            }
        }
        let st = Command::new("kill")
            .arg(format!("-{signal}"))
            .arg(child.id().to_string())
            .status()
            .unwrap();
        assert!(st.success());
        let out = child.wait_with_output().unwrap();
        assert_eq!(out.status.code(), Some(130), "SIG{signal}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("recording finished"),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        // Finished: make_reader (which needs the summary) reads it.
        let s: Value = serde_json::from_str(&py(&["summary", mcap.to_str().unwrap()])).unwrap();
        assert!(s["counts"]["/hitter/hit"].as_u64().unwrap() >= 3, "{s}");
    }
}

#[test]
fn a_panic_on_the_main_thread_leaves_a_finished_file() {
    use swinglab::session::recording::{SessionRecorder, Target};
    use swinglab::session::{Command as Cmd, Engine, files::fs_loader};
    let dir = tempfile::tempdir().unwrap();
    let mcap = dir.path().join("panic.mcap");
    let path = mcap.clone();
    let r = std::panic::catch_unwind(move || {
        let mut e = Engine::new(fs_loader());
        let (rec, _handle) = SessionRecorder::new(Target::File(path));
        e.subscribe(Box::new(rec));
        e.handle(&Cmd::Profile("bats/wood-rod".into())).unwrap();
        e.handle(&Cmd::Swing(2)).unwrap();
        e.wait().unwrap();
        panic!("boom");
    });
    assert!(r.is_err());
    let s: Value = serde_json::from_str(&py(&["summary", mcap.to_str().unwrap()])).unwrap();
    assert_eq!(s["counts"]["/hitter/hit"].as_u64(), Some(2), "{s}");
}

#[test]
fn commands_before_the_first_profile_are_recorded_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("s.swl");
    std::fs::write(&script, "seed 5\nprofile bats/wood-rod\nswing 1\n").unwrap();
    let mcap = dir.path().join("s.mcap");
    run(&script, &mcap);
    assert_eq!(
        py(&["commands", mcap.to_str().unwrap()]),
        "seed 5\nprofile bats/wood-rod\nswing 1\n"
    );
    // The default file name carries the profile: logs/<UTC time>-wood-rod.mcap.
    let out = Command::new(bin())
        .current_dir(dir.path())
        .env("SWINGLAB_PROFILES", root().join("profiles"))
        .arg("run")
        .arg(&script)
        .output()
        .unwrap();
    assert!(out.status.success());
    let logs: Vec<String> = std::fs::read_dir(dir.path().join("logs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(logs.len(), 1, "{logs:?}");
    assert!(logs[0].ends_with("-wood-rod.mcap"), "{logs:?}");
}

#[test]
fn a_replay_goes_on_after_a_command_that_failed_in_the_session() {
    // A console session: a typo'd hit (out of range) fails, the session goes on. Build the
    // recording through the engine as the TUI does (source `tui`).
    use swinglab::session::recording::{SessionRecorder, Target};
    use swinglab::session::{Command as Cmd, Engine, files::fs_loader};
    let dir = tempfile::tempdir().unwrap();
    let mcap = dir.path().join("tui.mcap");
    {
        let mut e = Engine::new(fs_loader());
        e.set_source("tui");
        let (rec, handle) = SessionRecorder::new(Target::File(mcap.clone()));
        e.subscribe(Box::new(rec));
        e.handle(&Cmd::Profile("bats/wood-rod".into())).unwrap();
        e.handle(&Cmd::Swing(2)).unwrap();
        e.wait().unwrap();
        assert!(e.handle(&Cmd::Hit(7.0)).is_err());
        e.handle(&Cmd::Swing(2)).unwrap();
        e.wait().unwrap();
        handle.finish().unwrap();
    }
    let replayed = dir.path().join("replayed.mcap");
    let out = Command::new(bin())
        .current_dir(root())
        .arg("run")
        .arg(&mcap)
        .arg("--record")
        .arg(&replayed)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(
            "tui.mcap#/command:3:5: expected an impact coordinate x in [0, 0.3] m (the profile's range), found 7"
        ),
        "{err}"
    );
    let a: Value = serde_json::from_str(&py(&["hits", mcap.to_str().unwrap()])).unwrap();
    let b: Value = serde_json::from_str(&py(&["hits", replayed.to_str().unwrap()])).unwrap();
    assert_eq!(a.as_array().unwrap().len(), 4);
    assert_eq!(a, b);
}
