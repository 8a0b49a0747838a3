//! Recorded sessions read back by an independent reader (Python's `mcap` and `jsonschema`:
//! `tests/py_support`), a SIGKILLed run, `recover`, and a replay of the `/command` topic.

mod py_support;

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

/// `swinglab run ARGS` in `dir`.
fn run_args_in<S: AsRef<std::ffi::OsStr>>(dir: &Path, args: &[S]) -> std::process::Output {
    Command::new(bin())
        .current_dir(dir)
        .arg("run")
        .args(args)
        .output()
        .unwrap()
}

fn py(args: &[&str]) -> String {
    let out = py_support::python3()
        .arg(root().join("tests/py/session_mcap.py"))
        .args(args)
        .output()
        .expect("python3 runs");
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
    // One fit per hit from the third distinct position on (hits 3..), plus the refit after
    // `set alpha`.
    assert_eq!(counts["/hitter/fit"].as_u64(), Some(hits - 2 + 1), "{s}");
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
    assert_eq!(bats[0]["seed"], "0");
    let bat = bats[1];
    let text = std::fs::read_to_string(root().join("profiles/bats/wood-rod.toml")).unwrap();
    assert_eq!(bat["profile_text"].as_str().unwrap(), text);
    assert_eq!(bat["seed"], "5");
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
        err.contains("warning: replayed command failed (as in the recording): ")
            && err.contains(
                "tui.mcap#/command:3:5: expected an impact coordinate x in [0, 0.3] m (the \
                 profile's range), found 7"
            ),
        "{err}"
    );
    let a: Value = serde_json::from_str(&py(&["hits", mcap.to_str().unwrap()])).unwrap();
    let b: Value = serde_json::from_str(&py(&["hits", replayed.to_str().unwrap()])).unwrap();
    assert_eq!(a.as_array().unwrap().len(), 4);
    assert_eq!(a, b);
}

/// A replay whose profile file changed since the session warns: its numbers may differ. The
/// same file replays without a word.
#[test]
fn a_replay_with_a_changed_profile_file_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let profile = dir.path().join("rod.toml");
    let rod = std::fs::read_to_string(root().join("profiles/bats/wood-rod.toml")).unwrap();
    std::fs::write(&profile, &rod).unwrap();
    std::fs::write(
        dir.path().join("s.swl"),
        "profile ./rod.toml\nseed 3\nswing 1\n",
    )
    .unwrap();
    let run = |args: &[&str]| run_args_in(dir.path(), args);
    assert!(run(&["s.swl", "--record", "s.mcap"]).status.success());
    let warning = "profile ./rod.toml is not the file the session recorded";
    let same = run(&["s.mcap", "--no-record"]);
    assert!(same.status.success());
    assert!(!String::from_utf8_lossy(&same.stderr).contains(warning));
    let noisier = rod.replace("torque_noise_nm = 0.003", "torque_noise_nm = 0.5");
    assert_ne!(noisier, rod);
    std::fs::write(&profile, noisier).unwrap();
    let changed = run(&["s.mcap", "--no-record"]);
    let err = String::from_utf8_lossy(&changed.stderr);
    assert!(changed.status.success(), "{err}");
    assert!(err.contains(warning), "{err}");
}

#[test]
fn a_replay_whose_commands_fail_where_the_session_did_not_exits_1() {
    // The recording's profile file is gone: its `profile` and `swing` lines, which succeeded in
    // the session, fail in the replay. The replay goes on (it may still do some of the work),
    // names both, and exits 1: it did not reproduce the session. The typo that failed in the
    // session too is only a warning.
    let dir = tempfile::tempdir().unwrap();
    let profile = dir.path().join("rod.toml");
    std::fs::copy(root().join("profiles/bats/wood-rod.toml"), &profile).unwrap();
    let script = dir.path().join("s.swl");
    std::fs::write(&script, "profile ./rod.toml\nswing 1\n").unwrap();
    let mcap = dir.path().join("s.mcap");
    let run = |args: &[&std::ffi::OsStr]| run_args_in(dir.path(), args);
    let out = run(&[script.as_os_str(), "--record".as_ref(), mcap.as_os_str()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // as recorded, it replays with exit 0
    let out = run(&[mcap.as_os_str(), "--no-record".as_ref()]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::remove_file(&profile).unwrap();
    let out = run(&[mcap.as_os_str(), "--no-record".as_ref()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("replayed command failed (it succeeded in the recording): ")
            && err.contains("s.mcap#/command:1:9: profile `./rod.toml` not found")
            && err.contains("s.mcap#/command:2:1: this command needs a bat profile"),
        "{err}"
    );
    assert!(
        err.contains(
            "the replay did not reproduce the recording: 2 command(s) that succeeded when \
             recorded failed"
        ),
        "{err}"
    );
}

// ---------------------------------------------------------------------------------------------
// Issue 11/12/14: the time axis, the schemas, the encoder's contract, the file's life.

/// `tests/py/validate_mcap.py` (Python's `mcap` + `jsonschema`) on a file.
fn validate(args: &[&str]) -> Value {
    let out = py_support::python3()
        .arg(root().join("tests/py/validate_mcap.py"))
        .args(args)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "validate {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn dump(topic: &str, path: &Path) -> Vec<(u64, Value)> {
    let v = validate(&["--dump", topic, path.to_str().unwrap()]);
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| (p[0].as_u64().unwrap(), p[1].clone()))
        .collect()
}

/// The official MCAP CLI (`../shared/tools/mcap` from the project root): `doctor` with strict
/// message order and `info` must pass without a word of warning.
fn mcap_tools_accept(path: &Path) {
    let tool = root().join("../shared/tools/mcap");
    let out = Command::new(&tool)
        .args(["doctor", "--strict-message-order"])
        .arg(path)
        .output()
        .expect("the MCAP CLI at ../shared/tools/mcap");
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "mcap doctor {path:?}: {said}");
    assert!(
        !said.to_lowercase().contains("warn") && !said.to_lowercase().contains("error"),
        "mcap doctor {path:?}: {said}"
    );
    let out = Command::new(&tool).arg("info").arg(path).output().unwrap();
    assert!(
        out.status.success(),
        "mcap info {path:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Runs a script (`--record FILE` plus `extra`) and returns its output.
fn run_text(dir: &Path, script: &str, mcap: &Path, extra: &[&str]) -> std::process::Output {
    let s = dir.join("script.swl");
    std::fs::write(&s, script).unwrap();
    Command::new(bin())
        .current_dir(root())
        .arg("run")
        .arg(&s)
        .arg("--record")
        .arg(mcap)
        .args(extra)
        .output()
        .unwrap()
}

fn is_valid(v: &Value, what: &str) {
    assert_eq!(v["invalid"], 0, "{what}: {}", v["errors"]);
    assert_eq!(
        v["decreasing"], 0,
        "{what}: log times decrease in file order"
    );
    assert_eq!(v["publish_differs"], 0, "{what}: publish_time != log_time");
    assert!(v["messages"].as_u64().unwrap() > 0, "{what}");
}

#[test]
fn every_kind_of_session_validates_against_its_schemas_and_the_mcap_tools() {
    let dir = tempfile::tempdir().unwrap();
    // a hitter script: swings, a chosen hit, refits (α, cost form), auto, reset; a seed
    // beyond 2^53 (exact only as a string)
    let hitter = dir.path().join("hitter.mcap");
    let out = run_text(
        dir.path(),
        "profile bats/wood-rod\nseed 18446744073709551615\nswing 3\nhit 0.2\nset alpha 0.3\n\
         set cost paper\nauto max=6 tol=0\nreset\nswing 1\n",
        &hitter,
        &[],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = validate(&[hitter.to_str().unwrap()]);
    is_valid(&v, "hitter");
    mcap_tools_accept(&hitter);
    let c = &v["counts"];
    assert_eq!(c["/hitter/hit"], 7, "{c}");
    assert_eq!(c["/rig/result"], 7, "{c}");
    // one message per sample: as many as the signals hold
    let samples: usize = dump("/hitter/signal", &hitter)
        .iter()
        .map(|(_, s)| s["torque_nm"].as_array().unwrap().len())
        .sum();
    assert_eq!(c["/hitter/sample"].as_u64(), Some(samples as u64));
    let refits = dump("/hitter/fit", &hitter)
        .iter()
        .filter(|(_, f)| f["refit"] == true)
        .count();
    assert_eq!(refits, 2, "set alpha and set cost refit");
    let s = &v["sessions"];
    assert_eq!(s[1]["seed"], "18446744073709551615");
    assert_eq!(s[1]["rig"]["type"], "hello");
    let wall = s[0]["wall_start_utc"].as_str().unwrap();
    assert!(
        wall.len() == 24 && wall.ends_with('Z') && wall.as_bytes()[10] == b'T',
        "{wall}"
    );
    assert_eq!(
        v["attachments"],
        serde_json::json!([[
            "wood-rod.toml",
            "application/toml",
            std::fs::read(root().join("profiles/bats/wood-rod.toml"))
                .unwrap()
                .len()
        ]]),
        "the profile once (the seed's /session has the same text)"
    );

    // a pitcher: steps, a solve, a throw, a pitch, exact mode
    let pitcher = dir.path().join("pitcher.mcap");
    let out = run_text(
        dir.path(),
        "profile pitchers/dlr-pitcher\nstep 3\nsolve\nthrow\npitch\nset exact on\nstep 2\n",
        &pitcher,
        &[],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = validate(&[pitcher.to_str().unwrap()]);
    is_valid(&v, "pitcher");
    mcap_tools_accept(&pitcher);
    let c = &v["counts"];
    for t in [
        "/pitcher/iterate",
        "/pitcher/trajectory",
        "/pitcher/margins",
        "/pitcher/throw",
        "/pitcher/throw_signal",
        "/pitcher/planned",
        "/pitcher/measured",
        "/pitcher/arm",
        "/pitcher/scene",
        "/rig/result",
        "/event",
        "/command",
        "/session",
    ] {
        assert!(c[t].as_u64().unwrap_or(0) > 0, "{t}: {c}");
    }
    assert_eq!(c["/pitcher/trajectory"], 4, "step, solve, pitch, step: {c}");
    assert_eq!(v["schemas"]["/event"], "foxglove.Log");
    assert_eq!(v["schemas"]["/pitcher/arm"], "foxglove.FrameTransforms");
    assert_eq!(v["schemas"]["/pitcher/scene"], "foxglove.SceneUpdate");

    // an error: the failed command is in the log at ERROR (foxglove.LogLevel 4)
    let error = dir.path().join("error.mcap");
    let out = run_text(
        dir.path(),
        "profile bats/wood-rod\nswing 1\nhit 7\n",
        &error,
        &[],
    );
    assert_eq!(out.status.code(), Some(1));
    let v = validate(&[error.to_str().unwrap()]);
    is_valid(&v, "error");
    mcap_tools_accept(&error);
    let log = dump("/event", &error);
    assert!(
        log.iter().any(|(_, l)| l["level"] == 4
            && l["message"]
                .as_str()
                .unwrap()
                .contains("expected an impact coordinate x in [0, 0.3] m")),
        "{log:?}"
    );
}

#[test]
fn a_hitter_session_spans_the_modelled_duration_of_its_swings() {
    let dir = tempfile::tempdir().unwrap();
    let mcap = dir.path().join("h.mcap");
    let n = 4u64;
    let out = run_text(dir.path(), "profile bats/wood-rod\nswing 4\n", &mcap, &[]);
    assert!(out.status.success());
    // the simulated rig: each swing takes DEFAULT_SWING_DURATION_S, the contact at its middle
    let d_ns = (swinglab::rig::sim::DEFAULT_SWING_DURATION_S * 1e9) as u64;
    let v = validate(&[mcap.to_str().unwrap()]);
    assert_eq!(v["first_ns"], 0);
    assert_eq!(v["last_ns"].as_u64(), Some(n * d_ns), "{v}");
    let hits = dump("/hitter/hit", &mcap);
    let signals = dump("/hitter/signal", &mcap);
    let samples = dump("/hitter/sample", &mcap);
    let results = dump("/rig/result", &mcap);
    let mut k = 0;
    for (i, ((t, h), (_, s))) in hits.iter().zip(&signals).enumerate() {
        let start = h["motion_start_ns"].as_u64().unwrap();
        let end = h["motion_end_ns"].as_u64().unwrap();
        assert_eq!(
            start,
            i as u64 * d_ns,
            "hits follow each other, never overlap"
        );
        assert_eq!(end, start + d_ns);
        assert_eq!(*t, end, "a hit is logged when its swing ends");
        assert_eq!(h["contact_ns"].as_u64(), Some(start + d_ns / 2));
        // every sample at its own time, inside its swing, on the signal's time array
        let rate = s["rate_hz"].as_f64().unwrap();
        let t0 = s["t0_ns"].as_u64().unwrap();
        let torque = s["torque_nm"].as_array().unwrap();
        let t_s = s["t_s"].as_array().unwrap();
        for (j, q) in torque.iter().enumerate() {
            let (ts, m) = &samples[k];
            k += 1;
            assert_eq!(*ts, t0 + (j as f64 * 1e9 / rate).round() as u64);
            assert!(start <= *ts && *ts <= end);
            assert_eq!(&m["torque_nm"], q);
            let from_contact = (*ts as f64 - (start + d_ns / 2) as f64) / 1e9;
            assert!((from_contact - t_s[j].as_f64().unwrap()).abs() < 1e-6);
        }
        // the rig's frame as received: the same samples
        let (rt, r) = &results[i];
        assert_eq!(*rt, end);
        assert_eq!(&r["swing"]["torque_nm"], &s["torque_nm"]);
        assert_eq!(r["id"], h["motion_id"]);
    }
    assert_eq!(k, samples.len());
}

#[test]
fn a_throw_records_plan_measurement_and_a_3d_view_that_lands_where_measured() {
    let dir = tempfile::tempdir().unwrap();
    let mcap = dir.path().join("p.mcap");
    let out = run_text(
        dir.path(),
        "profile pitchers/dlr-pitcher\nsolve\nthrow\n",
        &mcap,
        &[],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let throw = &dump("/pitcher/throw", &mcap)[0].1;
    let (start, end) = (
        throw["motion_start_ns"].as_u64().unwrap(),
        throw["motion_end_ns"].as_u64().unwrap(),
    );
    let traj = &dump("/pitcher/trajectory", &mcap)[0].1;
    let signal = &dump("/pitcher/throw_signal", &mcap)[0].1;
    let planned = dump("/pitcher/planned", &mcap);
    let measured = dump("/pitcher/measured", &mcap);
    let t_plan = traj["t_s"].as_array().unwrap();
    assert_eq!(planned.len(), t_plan.len());
    for ((t, p), ts) in planned.iter().zip(t_plan) {
        assert_eq!(*t, start + (ts.as_f64().unwrap() * 1e9).round() as u64);
        assert!(*t <= end);
        assert_eq!(p["throw"], 1);
    }
    assert_eq!(planned[0].1["tau_nm"], traj["tau"][0]);
    assert_eq!(measured.len(), signal["t_s"].as_array().unwrap().len());
    assert_eq!(measured[5].1["q1_rad"], signal["q1_rad"][5]);
    // 3D: every pose inside the throw; the ball's last pose on the ground at the measured
    // distance (the flight from the measured release state, eq. 4-7)
    let arm = dump("/pitcher/arm", &mcap);
    let throw_poses: Vec<&(u64, Value)> = arm.iter().filter(|(t, _)| *t >= start).collect();
    assert!(throw_poses.iter().all(|(t, _)| *t <= end));
    let (t_last, last) = throw_poses.last().unwrap();
    // the simulated throw ends when the ball lands (its landing from its own release state;
    // ours from the measured samples around the release: within a millisecond)
    assert!(end - *t_last < 1_000_000, "{t_last} vs {end}");
    let ball = last["transforms"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["child_frame_id"] == "ball")
        .unwrap();
    let distance = throw["distance_m"].as_f64().unwrap();
    assert!(
        (ball["translation"]["x"].as_f64().unwrap() + distance).abs() < 0.01,
        "{ball} vs {distance}"
    );
    assert!(ball["translation"]["y"].as_f64().unwrap().abs() < 1e-9);
    // the planned flight drawn ends exactly at the plan's landing
    let scene = &dump("/pitcher/scene", &mcap)[0].1;
    let flight = scene["entities"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["id"] == "flight_planned")
        .unwrap();
    let end_point = flight["lines"][0]["points"]
        .as_array()
        .unwrap()
        .last()
        .unwrap();
    assert!((end_point["x"].as_f64().unwrap() + traj["distance_m"].as_f64().unwrap()).abs() < 1e-9);
}

#[test]
fn the_file_holds_exactly_what_the_encoder_publishes() {
    use std::sync::{Arc, Mutex};
    use swinglab::session::encode::encode;
    use swinglab::session::recording::{SessionRecorder, Target};
    use swinglab::session::{Command as Cmd, Engine, files::fs_loader};
    let dir = tempfile::tempdir().unwrap();
    let mcap = dir.path().join("enc.mcap");
    let published = Arc::new(Mutex::new(Vec::new()));
    {
        let mut e = Engine::new(fs_loader());
        let (rec, handle) = SessionRecorder::new(Target::File(mcap.clone()));
        e.subscribe(Box::new(rec));
        let p = published.clone();
        e.subscribe(Box::new(move |ev: &swinglab::session::Event| {
            p.lock().unwrap().extend(encode(ev));
        }));
        let g = handle.clone();
        e.set_gate(Box::new(move |w| g.gate(w)));
        for c in [
            Cmd::Profile("bats/wood-rod".into()),
            Cmd::Swing(2),
            Cmd::Profile("pitchers/dlr-pitcher".into()),
            Cmd::Step(2),
            Cmd::Throw,
        ] {
            e.handle(&c).unwrap();
            e.wait().unwrap();
        }
        handle.finish().unwrap();
    }
    let rec = swinglab::record::open(&mcap).unwrap();
    let file: Vec<(String, u64, Value)> = rec
        .iter(None)
        .map(|m| {
            let (topic, t, v) = m.unwrap();
            (topic.to_string(), t, v)
        })
        .collect();
    let enc: Vec<(String, u64, Value)> = published
        .lock()
        .unwrap()
        .iter()
        .map(|o| (o.topic.to_string(), o.log_time_ns, o.payload.clone()))
        .collect();
    assert_eq!(file.len(), enc.len());
    assert!(
        file == enc,
        "the file is the encoder's output, in its order"
    );
    assert!(
        enc.windows(2).all(|w| w[0].1 <= w[1].1),
        "in log-time order"
    );
}

#[test]
fn chunks_close_after_every_hit_and_batch_optimiser_iterations() {
    let dir = tempfile::tempdir().unwrap();
    let hitter = dir.path().join("h.mcap");
    assert!(
        run_text(dir.path(), "profile bats/wood-rod\nswing 6\n", &hitter, &[])
            .status
            .success()
    );
    let v = validate(&[hitter.to_str().unwrap()]);
    assert!(v["chunks"].as_u64().unwrap() >= 6, "a chunk per hit: {v}");
    let solve = dir.path().join("s.mcap");
    assert!(
        run_text(
            dir.path(),
            "profile pitchers/dlr-pitcher\nsolve\n",
            &solve,
            &[]
        )
        .status
        .success()
    );
    let v = validate(&[solve.to_str().unwrap()]);
    let iterations = v["counts"]["/pitcher/iterate"].as_u64().unwrap();
    let chunks = v["chunks"].as_u64().unwrap();
    assert!(iterations >= 100, "{v}");
    // at most one chunk per second of solving, plus the header's and the end's: far fewer
    // than one per iteration
    assert!(
        chunks * 4 < iterations,
        "{chunks} chunks for {iterations} iterations"
    );
}

/// Runs a script in `cwd` with the project's profiles and the default recording target.
fn run_in(cwd: &Path, script: &str, extra: &[&str]) -> std::process::Output {
    let s = cwd.join("script.swl");
    std::fs::write(&s, script).unwrap();
    Command::new(bin())
        .current_dir(cwd)
        .env("SWINGLAB_PROFILES", root().join("profiles"))
        .arg("run")
        .arg(&s)
        .args(extra)
        .output()
        .unwrap()
}

fn logs(cwd: &Path) -> Vec<String> {
    match std::fs::read_dir(cwd.join("logs")) {
        Ok(d) => d
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect(),
        Err(_) => Vec::new(),
    }
}

#[test]
fn a_session_without_work_leaves_no_file_and_files_are_named_after_what_was_recorded() {
    let dir = tempfile::tempdir().unwrap();
    let out = run_in(dir.path(), "profile bats/wood-rod\nset alpha 0.1\n", &[]);
    assert!(out.status.success());
    assert_eq!(logs(dir.path()), Vec::<String>::new());
    assert!(String::from_utf8_lossy(&out.stderr).contains("nothing recorded"));
    let named = dir.path().join("named.mcap");
    let out = run_in(
        dir.path(),
        "profile bats/wood-rod\n",
        &["--record", named.to_str().unwrap()],
    );
    assert!(out.status.success());
    assert!(!named.exists());
    // the session moved on to the pitcher before any work: named after the pitcher's file
    // (`dlr-pitcher`, not its TOML name `DLR pitcher`, nor the first profile)
    let out = run_in(
        dir.path(),
        "profile bats/wood-rod\nprofile pitchers/dlr-pitcher\nstep 1\n",
        &[],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let files = logs(dir.path());
    assert_eq!(files.len(), 1, "{files:?}");
    assert!(files[0].ends_with("-dlr-pitcher.mcap"), "{files:?}");
    // everything before the first work is in it, in order
    let f = dir.path().join("logs").join(&files[0]);
    let v = validate(&[f.to_str().unwrap()]);
    assert_eq!(v["counts"]["/session"], 2);
    assert_eq!(v["counts"]["/command"], 3);
}

/// The first work is refused with one message naming the path and the cause; nothing ran.
fn refused(out: &std::process::Output, path: &str, cause: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        !stdout.contains("\nswing "),
        "a swing ran unrecorded: {stdout}"
    );
    assert_eq!(
        err.matches("cannot record the session").count(),
        1,
        "one message: {err}"
    );
    assert!(err.contains(path) && err.contains(cause), "{err}");
}

#[test]
fn a_recording_that_cannot_be_created_refuses_the_work() {
    let dir = tempfile::tempdir().unwrap();
    let script = "profile bats/wood-rod\nswing 2\n";
    // --record at a directory
    let d = dir.path().join("adir");
    std::fs::create_dir(&d).unwrap();
    let out = run_in(dir.path(), script, &["--record", d.to_str().unwrap()]);
    refused(&out, "adir", "directory");
    // a directory nobody may write (sysfs refuses even root)
    let out = run_in(dir.path(), script, &["--record", "/sys/swinglab-test.mcap"]);
    refused(&out, "/sys/swinglab-test.mcap", "Permission denied");
    // `logs` is a file
    let cwd = dir.path().join("logs-file");
    std::fs::create_dir(&cwd).unwrap();
    std::fs::write(cwd.join("logs"), "not a directory").unwrap();
    let out = run_in(&cwd, script, &[]);
    refused(&out, "logs", "directory");
    // an existing file: refused unless --overwrite
    let existing = dir.path().join("existing.mcap");
    std::fs::write(&existing, "keep me").unwrap();
    let out = run_in(
        dir.path(),
        script,
        &["--record", existing.to_str().unwrap()],
    );
    refused(&out, "existing.mcap", "exists");
    assert_eq!(std::fs::read_to_string(&existing).unwrap(), "keep me");
    let out = run_in(
        dir.path(),
        script,
        &["--record", existing.to_str().unwrap(), "--overwrite"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        validate(&[existing.to_str().unwrap()])["counts"]["/hitter/hit"],
        2
    );
}

#[test]
fn a_read_only_logs_directory_refuses_the_work() {
    // as root, permissions do not stop writes: run as `nobody` (setpriv) when root
    let dir = tempfile::tempdir().unwrap();
    let cwd = dir.path();
    let ro = cwd.join("logs");
    std::fs::create_dir(&ro).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(cwd, std::fs::Permissions::from_mode(0o755)).unwrap();
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    let script = cwd.join("s.swl");
    std::fs::write(&script, "profile bats/wood-rod\nswing 2\n").unwrap();
    std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o644)).unwrap();
    let uid = Command::new("id").arg("-u").output().unwrap();
    let root_user = String::from_utf8_lossy(&uid.stdout).trim() == "0";
    let mut cmd = if root_user {
        let mut c = Command::new("setpriv");
        c.args(["--reuid=65534", "--regid=65534", "--clear-groups"])
            .arg(bin());
        c
    } else {
        Command::new(bin())
    };
    let out = cmd
        .current_dir(cwd)
        .env("SWINGLAB_PROFILES", root().join("profiles"))
        .arg("run")
        .arg(&script)
        .output()
        .unwrap();
    refused(&out, "logs/", "Permission denied");
    assert_eq!(logs(cwd), Vec::<String>::new());
}

#[test]
fn a_full_disk_stops_the_session_with_one_message() {
    // /dev/full: every write fails with ENOSPC, as on a full disk
    let dir = tempfile::tempdir().unwrap();
    let out = run_in(
        dir.path(),
        "profile bats/wood-rod\nswing 5\nswing 5\n",
        &["--record", "/dev/full", "--overwrite"],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert_eq!(
        err.matches("No space left on device").count(),
        1,
        "one message naming the cause: {err}"
    );
    assert!(err.lines().count() <= 3, "{err}");
}

#[test]
fn a_write_failure_keeps_everything_flushed_before_it_readable() {
    // a file-size limit (ulimit -f, SIGXFSZ ignored): writes beyond it fail with EFBIG
    let dir = tempfile::tempdir().unwrap();
    let mcap = dir.path().join("limited.mcap");
    let script = dir.path().join("s.swl");
    std::fs::write(&script, "profile bats/wood-rod\nswing 40\n").unwrap();
    let out = Command::new("bash")
        .arg("-c")
        .arg(format!(
            "trap '' XFSZ; ulimit -f 1024; exec '{}' run '{}' --record '{}'",
            bin(),
            script.display(),
            mcap.display()
        ))
        .current_dir(root())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert_eq!(err.matches("File too large").count(), 1, "{err}");
    let printed = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| l.starts_with("swing "))
        .count();
    assert!(printed < 40, "the session stopped: {printed} swings");
    let v = validate(&["--linear", mcap.to_str().unwrap()]);
    assert_eq!(v["invalid"], 0, "{v}");
    let kept = v["counts"]["/hitter/hit"].as_u64().unwrap_or(0) as usize;
    assert!(kept >= 1 && kept <= printed, "{kept} of {printed}: {v}");
}

#[test]
fn every_hit_printed_before_sigterm_or_sigint_is_in_the_finished_file() {
    // the race of issue 12: a signal finishing the file between recording a hit and printing
    // it; repeated many times, at varying moments
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("long.swl");
    std::fs::write(&script, "profile bats/wood-rod\nswing 10000\n").unwrap();
    for run in 0..20 {
        let signal = if run % 2 == 0 { "TERM" } else { "INT" };
        let mcap = dir.path().join(format!("run{run}.mcap"));
        let mut child = Command::new(bin())
            .current_dir(root())
            // the handler waits 20 ms between finishing the file and exiting: without the fix
            // the session records nothing more but goes on printing hits meanwhile
            .env("SWINGLAB_TEST_EXIT_DELAY_MS", "20")
            .arg("run")
            .arg(&script)
            .arg("--record")
            .arg(&mcap)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
        // the signal arrives while a swing runs (after its start is printed, before its hit):
        // the moment the race needs
        let kill_after = 1 + run % 5;
        let (mut printed, mut started) = (0, 0);
        for line in lines.by_ref() {
            let line = line.unwrap();
            if line.starts_with("swing ") {
                printed += 1;
            }
            if line.starts_with("started swing") {
                started += 1;
                if started == kill_after {
                    break;
                }
            }
        }
        assert_eq!(started, kill_after, "run {run}: the session ended early");
        let st = Command::new("kill")
            .arg(format!("-{signal}"))
            .arg(child.id().to_string())
            .status()
            .unwrap();
        assert!(st.success());
        // whatever it still printed before it exited
        for line in lines {
            if line.unwrap().starts_with("swing ") {
                printed += 1;
            }
        }
        assert_eq!(child.wait().unwrap().code(), Some(130), "SIG{signal}");
        let hits = dump("/hitter/hit", &mcap);
        assert!(
            hits.len() >= printed,
            "run {run} (SIG{signal}): {printed} hits printed, {} in the file",
            hits.len()
        );
        for (i, (_, h)) in hits.iter().enumerate() {
            assert_eq!(h["swing"].as_u64(), Some(i as u64 + 1));
        }
    }
}

/// The console in a pseudo-terminal (tests/py/pty_record.py): `lines` typed on its `:` line,
/// then `q`.
fn console(lines: &[&str]) -> (Value, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let out = py_support::python3()
        .arg(root().join("tests/py/pty_record.py"))
        .arg(bin())
        .arg(dir.path())
        .arg(root().join("profiles"))
        .args(lines)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    (serde_json::from_slice(&out.stdout).unwrap(), dir)
}

#[test]
fn the_console_records_only_work_and_names_the_file_after_it() {
    // opened and quit at once: no file
    let (v, _d) = console(&[]);
    assert_eq!(v["code"], 0, "{v}");
    assert_eq!(v["logs"], serde_json::json!([]), "{v}");
    assert!(
        v["after"].as_str().unwrap().contains("nothing recorded"),
        "{v}"
    );
    // started on the default bat, moved to the pitcher, solved there: named after the pitcher
    let (v, d) = console(&["profile pitchers/dlr-pitcher", "step 2"]);
    assert_eq!(v["code"], 0, "{v}");
    let logs = v["logs"].as_array().unwrap();
    assert_eq!(logs.len(), 1, "{v}");
    let name = logs[0].as_str().unwrap();
    assert!(name.ends_with("-dlr-pitcher.mcap"), "{v}");
    let f = d.path().join("logs").join(name);
    let r = validate(&[f.to_str().unwrap()]);
    is_valid(&r, "console");
    assert_eq!(r["counts"]["/pitcher/iterate"], 2, "{r}");
    assert_eq!(r["counts"]["/session"], 2, "both profiles' headers: {r}");
}
