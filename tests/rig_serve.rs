//! The built binaries as a lab uses them: `swinglab rig serve` as a separate process on an
//! ephemeral loopback port, `swinglab run SCRIPT --rig tcp://…` through it.
//!
//! - the same hits (bit for bit, and on the same session times) as the in-process simulated rig
//!   with the same seed; the same pitcher throw (solve once, throw on both rigs);
//! - faults: a rig killed mid-swing (the run exits non-zero, reports the loss, and the MCAP holds
//!   every completed hit); garbage, oversized and NaN frames (clear warnings, no panic on either
//!   side, the same hits); a NaN result (that swing fails with the reason); a delay past the
//!   hello timeout;
//! - `stop` during a real-time swing: the rig answers `stopped` (never a `result`), halted on its
//!   clock between what the console saw and the swing's planned end (the wall-clock latency is
//!   the benchmark's: `swinglab bench --only rig`);
//! - security: a wrong or missing token is refused; a non-loopback address needs a token;
//! - the mid-motion faults on a throw (its flight is one long pacing step);
//! - a replay of a network session drives the simulated rig, or only the `--rig` given;
//! - the Python example rig driven by the headless console; it refuses an empty token file as
//!   `rig serve` does.

mod py_support;

use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::mpsc::channel;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_swinglab")
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A rig process (`swinglab rig serve …` or the Python toy rig), killed when dropped.
struct Rig {
    child: Child,
    addr: String,
    stderr: PathBuf,
    _dir: tempfile::TempDir,
}

impl Rig {
    fn start(program: &str, args: &[&str]) -> Rig {
        let dir = tempfile::tempdir().unwrap();
        let stderr = dir.path().join("rig.stderr");
        let mut child = Command::new(program)
            .current_dir(root())
            .args(args)
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(&stderr).unwrap())
            .spawn()
            .unwrap();
        let mut first = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut first)
            .unwrap();
        let addr = first
            .strip_prefix("listening ")
            .unwrap_or_else(|| {
                panic!(
                    "{program} {args:?}: first line `{first}`; stderr: {}",
                    std::fs::read_to_string(&stderr).unwrap_or_default()
                )
            })
            .trim()
            .to_string();
        assert!(addr.starts_with("tcp://127.0.0.1:"), "{addr}");
        Rig {
            child,
            addr,
            stderr,
            _dir: dir,
        }
    }

    fn serve(profile: &str, extra: &[&str]) -> Rig {
        let mut args = vec!["rig", "serve", profile, "--listen", "127.0.0.1:0"];
        args.extend_from_slice(extra);
        Rig::start(bin(), &args)
    }

    fn log(&self) -> String {
        std::fs::read_to_string(&self.stderr).unwrap_or_default()
    }

    /// The exit status, if the process ended (within `secs`).
    fn ended(&mut self, secs: f64) -> Option<std::process::ExitStatus> {
        let end = Instant::now() + Duration::from_secs_f64(secs);
        while Instant::now() < end {
            if let Ok(Some(s)) = self.child.try_wait() {
                return Some(s);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        None
    }
}

impl Drop for Rig {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn run(script: &str, args: &[&str]) -> Output {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.swl");
    std::fs::write(&path, script).unwrap();
    Command::new(bin())
        .current_dir(root())
        .arg("run")
        .arg(&path)
        .args(args)
        .output()
        .unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "status {:?}\n--- stdout\n{}\n--- stderr\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The hits of a session without their `rig` field (the rig's name: `sim wood-rod` served,
/// `SIMULATED` in process), after checking that every hit names `rig`.
fn hits_on(path: &Path, rig: &str) -> Vec<(u64, Value)> {
    let mut v = messages(path, "/hitter/hit");
    for (_, h) in &mut v {
        assert_eq!(h["rig"], rig, "{h}");
        h.as_object_mut().unwrap().remove("rig");
    }
    v
}

/// Every message of `topic` with its log time, read with the project's reader.
fn messages(path: &Path, topic: &str) -> Vec<(u64, Value)> {
    let rec = swinglab::record::open(path).unwrap();
    rec.iter(Some(topic))
        .map(|m| {
            let (_, t, v) = m.unwrap();
            (t, v)
        })
        .collect()
}

fn py_mcap(args: &[&str]) -> Value {
    let out = py_support::python3()
        .arg(root().join("tests/py/session_mcap.py"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn mcap_doctor(path: &Path) {
    let tool = root().join("../shared/tools/mcap");
    if !tool.exists() {
        return; // the official CLI is optional (tests/session_recording.rs says the same)
    }
    let out = Command::new(tool).arg("doctor").arg(path).output().unwrap();
    assert!(
        out.status.success(),
        "mcap doctor {}: {}",
        path.display(),
        text(&out)
    );
}

const HITTER: &str = "profile bats/wood-rod\nseed 7\nswing 3\nauto max=12 tol=0.005\n";

#[test]
fn the_served_rig_gives_the_same_hits_as_the_in_process_rig() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim.mcap");
    let o = run(HITTER, &["--record", sim.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    // the two simulated rigs have one name: the profile line says where each is
    assert!(
        text(&o).contains("rig sim wood-rod (simulated, in process):"),
        "{}",
        text(&o)
    );
    // both forms of sample arrays: the bytes (the default) and decimal numbers
    for arrays in ["f64le", "json"] {
        let rig = Rig::serve("bats/wood-rod", &["--speed", "1000", "--arrays", arrays]);
        let net = dir.path().join(format!("net-{arrays}.mcap"));
        let o = run(
            HITTER,
            &["--rig", &rig.addr, "--record", net.to_str().unwrap()],
        );
        assert!(o.status.success(), "{arrays}: {}", text(&o));
        assert!(
            text(&o).contains(&format!("rig sim wood-rod (simulated, at {}):", rig.addr)),
            "{}",
            text(&o)
        );
        assert!(
            rig.log().contains(&format!("arrays {arrays}")),
            "{}",
            rig.log()
        );
        let (a, b) = (hits_on(&net, "sim wood-rod"), hits_on(&sim, "SIMULATED"));
        assert!(a.len() >= 4, "{} hits", a.len());
        // bit for bit (serde_json round-trips f64; bytes are bytes), on the same session times
        assert_eq!(a, b, "{arrays}");
        assert_eq!(
            messages(&net, "/hitter/signal"),
            messages(&sim, "/hitter/signal"),
            "{arrays}"
        );
        // the first command is the connection, recorded like any other
        let cmds = messages(&net, "/command");
        assert_eq!(
            cmds[0].1["line"].as_str().unwrap(),
            format!("rig connect {}", rig.addr)
        );
        // the rig it ran on is in the recording
        let events = messages(&net, "/event");
        assert!(
            events.iter().any(|(_, e)| e["message"]
                == "rig: connected to `sim wood-rod` (hitter, simulated, 5000 Hz), arming"),
            "{events:?}"
        );
        // what the rig sent is recorded as numbers, whichever form it came in
        let results = messages(&net, "/rig/result");
        assert!(
            results[0].1["swing"]["torque_nm"].is_array(),
            "{:?}",
            results[0].1["swing"]
        );
        mcap_doctor(&net);
    }
}

#[test]
fn the_served_pitcher_throws_as_the_in_process_one() {
    let rig = Rig::serve("pitchers/dlr-pitcher", &["--speed", "1000"]);
    // one solve, then the same throw on the in-process rig and on the served one
    let script = format!(
        "profile pitchers/dlr-pitcher\nset qmax 5\nsolve\nthrow\nrig connect {}\nthrow\n",
        rig.addr
    );
    let o = run(&script, &["--no-record", "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let thrown: Vec<Value> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .filter(|v| v["event"] == "thrown")
        .collect();
    assert_eq!(thrown.len(), 2, "{}", text(&o));
    let strip = |v: &Value| {
        let mut v = v.clone();
        for k in ["throw", "rig", "t_ns", "t_s"] {
            v.as_object_mut().unwrap().remove(k);
        }
        v
    };
    assert!(
        thrown[0]["distance_m"].as_f64().unwrap() > 15.0,
        "{}",
        thrown[0]
    );
    assert_eq!(strip(&thrown[0]), strip(&thrown[1]));
    assert_eq!(thrown[1]["rig"], "sim DLR pitcher");
}

#[test]
fn a_rig_killed_mid_swing_fails_the_run_and_keeps_every_completed_hit() {
    let mut rig = Rig::serve(
        "bats/wood-rod",
        &["--speed", "100", "--fault", "kill-mid=3"],
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("killed.mcap");
    let o = run(
        "profile bats/wood-rod\nseed 7\nswing 6\n",
        &["--rig", &rig.addr, "--record", path.to_str().unwrap()],
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let all = text(&o);
    assert!(
        all.contains("swing halted: rig lost: rig `sim wood-rod` closed the connection"),
        "{all}"
    );
    assert!(all.contains("2 completed hit(s) kept"), "{all}");
    // the rig process really died mid-swing
    let status = rig.ended(10.0).expect("the rig process did not exit");
    assert_eq!(status.code(), Some(137));
    assert!(rig.log().contains("fault kill-mid"), "{}", rig.log());
    // every completed hit is in the recording (read by Python's mcap and by our reader)
    let hits = py_mcap(&["hits", path.to_str().unwrap()]);
    let swings: Vec<u64> = hits
        .as_array()
        .unwrap()
        .iter()
        .map(|h| h["swing"].as_u64().unwrap())
        .collect();
    assert_eq!(swings, [1, 2]);
    assert_eq!(messages(&path, "/hitter/hit").len(), 2);
    mcap_doctor(&path);
}

#[test]
fn garbage_oversized_and_nan_frames_are_refused_and_the_session_goes_on() {
    let rig = Rig::serve(
        "bats/wood-rod",
        &[
            "--speed",
            "1000",
            "--fault",
            "garbage",
            "--fault",
            "oversized",
            "--fault",
            "nan-samples",
        ],
    );
    let script = "profile bats/wood-rod\nseed 7\nswing 2\n";
    let dir = tempfile::tempdir().unwrap();
    let net = dir.path().join("net.mcap");
    let sim = dir.path().join("sim.mcap");
    let o = run(
        script,
        &["--rig", &rig.addr, "--record", net.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", text(&o));
    let out = text(&o);
    for want in [
        "warning: rig `sim wood-rod`: refused a line from the rig (bad_json): not JSON",
        "(unknown_type): unknown message type `dance`",
        "line is not UTF-8",
        "(too_long): line of 16777217 bytes, at most 16777216 accepted",
        "refused a `samples` (id 1) from the rig (bad_message): `samples` (id 1): `NaN` at byte",
    ] {
        assert!(out.contains(want), "missing `{want}` in\n{out}");
    }
    assert!(!out.contains("panicked"), "{out}");
    // the rig heard the console's errors and lives on
    let log = rig.log();
    assert!(log.contains("refused a line of ours: too_long"), "{log}");
    assert!(!log.contains("panicked"), "{log}");
    // the results were intact: the same hits as in process
    let o = run(script, &["--record", sim.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(hits_on(&net, "sim wood-rod"), hits_on(&sim, "SIMULATED"));
}

#[test]
fn a_nan_result_fails_its_swing_with_the_reason() {
    let rig = Rig::serve(
        "bats/wood-rod",
        &["--speed", "1000", "--fault", "nan-result=2"],
    );
    let o = run(
        "profile bats/wood-rod\nseed 7\nswing 3\n",
        &["--rig", &rig.addr, "--no-record"],
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let out = text(&o);
    assert!(
        out.contains("swing halted: rig `sim wood-rod`: refused a `result` (id 2) from the rig")
            && out.contains("`NaN` at byte"),
        "{out}"
    );
    assert_eq!(out.matches("\nswing  ").count(), 1, "{out}");
}

#[test]
fn a_rig_slower_than_the_hello_timeout_is_lost_with_the_reason() {
    let rig = Rig::serve("bats/wood-rod", &["--fault", "delay=6"]);
    let o = run(
        "profile bats/wood-rod\nswing 1\n",
        &["--rig", &rig.addr, "--no-record"],
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let out = text(&o);
    assert!(
        out.contains(&format!(
            "swinglab: error: --rig {}: could not connect to the rig: no `hello` from {} within 5 s",
            rig.addr, rig.addr
        )),
        "{out}"
    );
    // a small delay only slows it down
    let rig = Rig::serve(
        "bats/wood-rod",
        &["--speed", "1000", "--fault", "delay=0.2"],
    );
    let o = run(
        "profile bats/wood-rod\nswing 1\n",
        &["--rig", &rig.addr, "--no-record"],
    );
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn tokens_are_checked_and_only_loopback_goes_without() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.token");
    let bad = dir.path().join("bad.token");
    std::fs::write(&good, "correct horse battery staple\n").unwrap();
    std::fs::write(&bad, "incorrect\n").unwrap();
    let rig = Rig::serve(
        "bats/wood-rod",
        &["--speed", "1000", "--token-file", good.to_str().unwrap()],
    );
    let script = "profile bats/wood-rod\nswing 1\n";
    let o = run(
        script,
        &[
            "--rig",
            &rig.addr,
            "--no-record",
            "--token-file",
            bad.to_str().unwrap(),
        ],
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains("refused the connection: unauthorized: rig `sim wood-rod` requires the shared token: the token is wrong"),
        "{}",
        text(&o)
    );
    let o = run(script, &["--rig", &rig.addr, "--no-record"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("none was sent"), "{}", text(&o));
    let o = run(
        script,
        &[
            "--rig",
            &rig.addr,
            "--no-record",
            "--token-file",
            good.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(rig.log().contains("unauthorized"), "{}", rig.log());
    // beyond loopback a token is required
    let o = Command::new(bin())
        .current_dir(root())
        .args(["rig", "serve", "bats/wood-rod", "--listen", "0.0.0.0:0"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains("--listen 0.0.0.0:0: not a loopback address: a rig reachable from the network requires --token-file FILE"),
        "{}",
        text(&o)
    );
    // a missing token file is named
    let o = run(
        script,
        &[
            "--rig",
            &rig.addr,
            "--no-record",
            "--token-file",
            "/nonexistent/x.token",
        ],
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o).contains("cannot read the token file /nonexistent/x.token"),
        "{}",
        text(&o)
    );
}

#[test]
fn a_stop_during_a_swing_halts_it_on_the_rig_clock() {
    use swinglab::rig::client::NetLink;
    use swinglab::rig::protocol::{Empty, FromRig, StopCommand, SwingCommand, ToRig};
    use swinglab::rig::{RigEvent, RigLink, RigSink};
    // real time: a 3 s swing, the impact (and the first streamed chunk) 1.5 s in
    let rig = Rig::serve("bats/wood-rod", &[]);
    let (tx, rx) = channel::<RigEvent>();
    let tx = Mutex::new(tx);
    let sink: RigSink = Arc::new(move |e| {
        let _ = tx.lock().unwrap().send(e);
    });
    let mut link = NetLink::connect(&rig.addr, None, sink).unwrap();
    let next = |pred: &dyn Fn(&FromRig) -> bool| -> FromRig {
        loop {
            match rx.recv_timeout(Duration::from_secs(10)).unwrap() {
                RigEvent::Frame(f) if pred(&f) => return f,
                RigEvent::Frame(FromRig::Result(r)) => panic!("swing {} was not stopped", r.id),
                RigEvent::Lost(why) => panic!("lost: {why}"),
                _ => {}
            }
        }
    };
    next(&|f| matches!(f, FromRig::Hello(_)));
    link.send(ToRig::Arm(Empty {})).unwrap();
    next(&|f| matches!(f, FromRig::Armed(_)));
    let mut halted_at_s = None;
    for id in 1..=2u64 {
        link.send(ToRig::Swing(SwingCommand {
            id,
            impact_p_m: 0.7,
            joint_velocity_rad_s: 1.5,
            noise_seed: None,
        }))
        .unwrap();
        let FromRig::Accepted(a) = next(&|f| matches!(f, FromRig::Accepted(a) if a.id == id))
        else {
            unreachable!()
        };
        assert_eq!(a.duration_s, 3.0, "the default swing cycle");
        // the rig's clock went on from the halt of the previous swing, not from its planned end
        if let Some(t) = halted_at_s {
            assert_eq!(a.time_s, t);
        }
        // mid-swing: the first streamed chunk
        let FromRig::Samples(c) = next(&|f| matches!(f, FromRig::Samples(c) if c.id == id)) else {
            unreachable!()
        };
        let chunk_end_s = c.t0_s + c.channels["torque_nm"].len() as f64 / c.rate_hz;
        link.send(ToRig::Stop(StopCommand { id: Some(id) }))
            .unwrap();
        // stopped, never a result (`next` panics on one)
        let FromRig::Stopped(s) = next(&|f| matches!(f, FromRig::Stopped(_))) else {
            unreachable!()
        };
        assert_eq!(s.id, Some(id));
        // on the rig's clock: after the chunk the console saw, before the swing's planned end
        assert!(s.time_s >= chunk_end_s, "{s:?} {c:?}");
        assert!(s.time_s < a.time_s + a.duration_s, "{s:?} {a:?}");
        halted_at_s = Some(s.time_s);
    }
    // the wall-clock latency of a stop is measured by `swinglab bench --only rig`
}

#[test]
fn the_python_example_rig_runs_a_headless_session() {
    let rig = Rig::start(
        "python3",
        &["examples/toy_rig.py", "--port", "0", "--cycle", "0.4"],
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("toy.mcap");
    let o = run(
        "profile bats/wood-rod\nseed 3\nswing 3\nauto max=8 tol=0.005\n",
        &["--rig", &rig.addr, "--record", path.to_str().unwrap()],
    );
    assert!(
        o.status.success(),
        "{}\n--- toy rig\n{}",
        text(&o),
        rig.log()
    );
    let hits = messages(&path, "/hitter/hit");
    assert!(hits.len() >= 4, "{} hits\n{}", hits.len(), text(&o));
    // the toy's sweet spot is at 0.70 m; the search ends near it
    let p = hits.last().unwrap().1["p_min_m"].as_f64().unwrap();
    assert!((p - 0.70).abs() < 0.02, "estimate {p} m");
    assert!(
        text(&o).contains("connected to `toy-hitter`"),
        "{}",
        text(&o)
    );
    mcap_doctor(&path);
}

/// The rig's log once it holds `want` (the rig writes it a moment after the console saw the
/// effect), within 10 s.
fn log_with(rig: &Rig, want: &str) -> String {
    let end = Instant::now() + Duration::from_secs(10);
    loop {
        let log = rig.log();
        if log.contains(want) || Instant::now() > end {
            return log;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn mid_motion_faults_fire_on_a_throw_whose_flight_is_one_long_pacing_step() {
    // the throw's flight, from the release (0.88 s) to the landing (2.5 s), is one pacing step
    // across the motion's midpoint: the faults must fire inside it
    let script = "profile pitchers/dlr-pitcher\nsolve\nthrow\n";
    let mut rig = Rig::serve(
        "pitchers/dlr-pitcher",
        &["--speed", "10", "--fault", "kill-mid=1"],
    );
    let o = run(script, &["--rig", &rig.addr, "--no-record"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains("throw halted: rig lost: rig `sim DLR pitcher` closed the connection"),
        "{}",
        text(&o)
    );
    // a pitcher session keeps its throws, not hits
    assert!(
        text(&o).contains("0 completed throw(s) kept"),
        "{}",
        text(&o)
    );
    let status = rig.ended(10.0).expect("the rig process did not exit");
    assert_eq!(status.code(), Some(137));
    let rig = Rig::serve(
        "pitchers/dlr-pitcher",
        &["--speed", "10", "--fault", "drop-mid=1"],
    );
    let o = run(script, &["--rig", &rig.addr, "--no-record"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let log = log_with(&rig, "throw 1 stopped, rig clock ");
    assert!(log.contains("closed (fault: drop mid-motion)"), "{log}");
    // halted at the midpoint on the rig's clock (from 0: the rig's first motion), not at the
    // landing; the console prints the announced duration to 0.1 s
    let accepted_s: f64 = text(&o)
        .split("started throw 1 (about ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("{}", text(&o)));
    let halted_s: f64 = log
        .split("throw 1 stopped, rig clock ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("{log}"));
    assert!(
        (halted_s - 0.5 * accepted_s).abs() < 0.06,
        "{halted_s} s\n{log}"
    );
}

#[test]
fn a_replay_never_drives_the_recorded_rig() {
    let rig = Rig::serve("bats/wood-rod", &["--speed", "1000"]);
    let dir = tempfile::tempdir().unwrap();
    let net = dir.path().join("net.mcap");
    let o = run(
        "profile bats/wood-rod\nseed 7\nswing 2\n",
        &["--rig", &rig.addr, "--record", net.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", text(&o));
    let replay = |args: &[&str]| {
        Command::new(bin())
            .current_dir(root())
            .arg("run")
            .arg(&net)
            .args(args)
            .output()
            .unwrap()
    };
    // without --rig: the simulated rig, one warning; the served rig sees no second console
    let sim = dir.path().join("replayed.mcap");
    let o = replay(&["--record", sim.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let warning = format!(
        "swinglab: warning: the recording drove {}; replayed on the simulated rig (give --rig \
         ADDR to drive a rig)",
        rig.addr
    );
    assert_eq!(text(&o).matches(&warning).count(), 1, "{}", text(&o));
    assert_eq!(rig.log().matches(": connected").count(), 1, "{}", rig.log());
    assert_eq!(hits_on(&sim, "SIMULATED"), hits_on(&net, "sim wood-rod"));
    let cmds = messages(&sim, "/command");
    assert!(
        cmds.iter()
            .all(|(_, c)| !c["line"].as_str().unwrap().starts_with("rig ")),
        "{cmds:?}"
    );
    // with --rig: that rig is driven, connected once
    let o = replay(&["--no-record", "--rig", &rig.addr]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains(&format!(
            "the recording drove {}; replayed on {}",
            rig.addr, rig.addr
        )),
        "{}",
        text(&o)
    );
    let log = log_with(&rig, "swing 2 done, rig clock 12.000 s");
    assert_eq!(log.matches(": connected").count(), 2, "{log}");
    assert!(log.contains("swing 2 done, rig clock 12.000 s"), "{log}");
}

#[test]
fn the_python_example_rig_refuses_an_empty_token_file_as_rig_serve_does() {
    let dir = tempfile::tempdir().unwrap();
    for (i, content) in ["", " \n\t\n"].iter().enumerate() {
        let path = dir.path().join(format!("empty-{i}.token"));
        std::fs::write(&path, content).unwrap();
        let token = path.to_str().unwrap();
        let toy = Command::new("python3")
            .current_dir(root())
            .args(["examples/toy_rig.py", "--port", "0", "--token-file", token])
            .output()
            .unwrap();
        let served = Command::new(bin())
            .current_dir(root())
            .args(["rig", "serve", "bats/wood-rod", "--listen", "127.0.0.1:0"])
            .args(["--token-file", token])
            .output()
            .unwrap();
        let want = format!("token file {token}: expected a shared secret, found an empty file");
        for (who, o) in [("toy rig", &toy), ("rig serve", &served)] {
            assert!(!o.status.success(), "{who} {content:?}: {}", text(o));
            assert!(text(o).contains(&want), "{who} {content:?}: {}", text(o));
            assert!(!text(o).contains("listening"), "{who}: {}", text(o));
        }
    }
}

/// `rig disarm` and `rig arm` in a script wait for the rig's `disarmed` / `armed`: the next line
/// runs on the state the command asked for (the late `disarmed` was taken for the rig disarming
/// itself during the next swing, which failed with "the rig disarmed"), and a swing while
/// disarmed says what to do.
#[test]
fn a_script_waits_for_the_rigs_answer_to_disarm_and_arm() {
    let rig = Rig::serve("bats/wood-rod", &["--speed", "1000"]);
    let o = run(
        &format!(
            "profile bats/wood-rod\nrig connect {}\nswing 1\nrig disarm\nrig arm\nswing 1\n",
            rig.addr
        ),
        &["--no-record"],
    );
    let out = text(&o);
    assert_eq!(o.status.code(), Some(0), "{out}");
    assert_eq!(out.matches("\nswing  ").count(), 2, "{out}");
    let at = |s: &str| out.find(s).unwrap_or_else(|| panic!("no `{s}` in {out}"));
    assert!(at("`sim wood-rod` disarmed") < at("> rig arm"), "{out}");
    assert!(
        at("> rig arm") < out.rfind("`sim wood-rod` armed").unwrap(),
        "{out}"
    );
    assert!(
        out.rfind("`sim wood-rod` armed").unwrap() < out.rfind("> swing 1").unwrap(),
        "{out}"
    );
    let o = run(
        &format!(
            "profile bats/wood-rod\nrig connect {}\nrig disarm\nswing 1\n",
            rig.addr
        ),
        &["--no-record"],
    );
    let out = text(&o);
    assert_eq!(o.status.code(), Some(1), "{out}");
    assert!(
        out.contains("s.swl:4:1: rig `sim wood-rod` is disarmed: `rig arm` first"),
        "{out}"
    );
}
