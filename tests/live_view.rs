//! `swinglab run --live`: an independent Foxglove WebSocket client (tests/py/live_client.py, on
//! Python's `websockets`, subprotocol `foxglove.sdk.v1`) subscribes to every advertised channel
//! of a headless session served on an ephemeral port and must receive the same messages, in
//! the same order, with the same log times, bytes, channels and schemas, as the MCAP recording
//! of the same run (read with Python's `mcap`); a second viewer joining after the session gets
//! the latest session header, fit and solution at once.

mod py_support;

use serde_json::Value;
use std::path::{Path, PathBuf};
use swinglab::live::adapter::STATE_TOPICS;
use swinglab::record::topics::TOPICS;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn check(script_text: &str, dir: &Path) -> Value {
    let script = dir.join("s.swl");
    std::fs::write(&script, script_text).unwrap();
    let mcap = dir.join("s.mcap");
    let out = py_support::python3()
        .current_dir(root())
        .arg(root().join("tests/py/live_client.py"))
        .arg("check")
        .arg(env!("CARGO_BIN_EXE_swinglab"))
        .arg(&script)
        .arg(&mcap)
        .arg("--state-topics")
        .arg(STATE_TOPICS.join(","))
        .output()
        .expect("run python3");
    let report: Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "live_client.py printed no report ({e}):\n{}\n{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )
    });
    assert!(
        out.status.success(),
        "live view differs from the recording: {report:#}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    report
}

fn assert_same_as_recording(r: &Value) {
    assert_eq!(r["run_exit"], 0, "{r:#}");
    assert!(
        r["first_difference"].is_null(),
        "{:#}",
        r["first_difference"]
    );
    assert_eq!(r["live_messages"], r["mcap_messages"]);
    assert_eq!(r["schema_differences"], serde_json::json!({}));
    assert_eq!(r["log_times_non_decreasing"], true);
    // every topic of the recorder is advertised, before the first message
    let mut all: Vec<&str> = TOPICS.iter().map(|t| t.name).collect();
    all.sort();
    let advertised: Vec<&str> = r["advertised_topics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(advertised, all);
    assert!(r["stderr"].as_str().unwrap().contains("0 events dropped"));
}

fn join_topics(r: &Value) -> Vec<String> {
    let mut v: Vec<String> = r["join_received"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x[0].as_str().unwrap().to_string())
        .collect();
    v.sort();
    v
}

#[test]
fn a_hitter_session_live_is_its_recording_and_a_late_viewer_gets_the_fit() {
    let dir = tempfile::tempdir().unwrap();
    let r = check(
        "profile bats/wood-rod\nseed 5\nswing 3\nhit 0.2\nauto max=4 tol=0\n",
        dir.path(),
    );
    assert_same_as_recording(&r);
    let n_hits = r["counts"]["/hitter/hit"].as_u64().unwrap();
    // 3 swings and a hit, then auto up to 4 hits in all
    assert_eq!(n_hits, 4, "{r:#}");
    // a fit per hit from the third distinct position on
    assert_eq!(r["counts"]["/hitter/fit"], n_hits - 2);
    assert!(r["counts"]["/hitter/sample"].as_u64().unwrap() > 100 * n_hits);
    assert_eq!(r["join_equal"], true, "{r:#}");
    assert_eq!(join_topics(&r), ["/hitter/fit", "/session"]);
}

#[test]
fn a_mixed_session_with_a_throw_live_is_its_recording_and_a_late_viewer_gets_the_solution() {
    let dir = tempfile::tempdir().unwrap();
    let r = check(
        "profile bats/wood-rod\nseed 5\nswing 2\nprofile pitchers/dlr-pitcher\nstep 2\npitch\n\
         throw\n",
        dir.path(),
    );
    assert_same_as_recording(&r);
    for t in ["/pitcher/arm", "/pitcher/planned", "/pitcher/measured"] {
        assert!(r["counts"][t].as_u64().unwrap() > 100, "{t}: {r:#}");
    }
    assert_eq!(r["counts"]["/pitcher/throw"], 1);
    assert_eq!(r["counts"]["/hitter/hit"], 2);
    // the pitcher profile's header made the hitter's fit stale: not sent to a late viewer
    assert_eq!(r["join_equal"], true, "{r:#}");
    assert_eq!(
        join_topics(&r),
        [
            "/pitcher/margins",
            "/pitcher/scene",
            "/pitcher/trajectory",
            "/session"
        ]
    );
}

/// `swinglab rig serve --live`: the robot's side watched without the console. The served rig's
/// `/rig/samples` and `/rig/result`, received by the independent client, are the frames the
/// console (`swinglab run --rig`) recorded on the same topics, on the rig's clock.
#[test]
fn a_served_rig_live_publishes_the_frames_the_console_records() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("s.swl");
    std::fs::write(&script, "profile bats/wood-rod\nseed 7\nswing 3\n").unwrap();
    let out = py_support::python3()
        .current_dir(root())
        .arg(root().join("tests/py/live_client.py"))
        .arg("rig")
        .arg(env!("CARGO_BIN_EXE_swinglab"))
        .arg(&script)
        .arg(dir.path().join("s.mcap"))
        .arg("--rig-profile")
        .arg("bats/wood-rod")
        .output()
        .expect("run python3");
    let r: Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "live_client.py printed no report ({e}):\n{}\n{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )
    });
    assert!(out.status.success(), "{r:#}");
    assert_eq!(r["results"], 3, "{r:#}");
    assert_eq!(r["live_rig_frames"], r["mcap_rig_frames"]);
    assert!(r["first_difference"].is_null(), "{r:#}");
    let events: Vec<&str> = r["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e.as_str().unwrap())
        .collect();
    assert!(events.iter().any(|e| e.contains("armed")), "{events:?}");
}
