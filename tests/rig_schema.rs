//! The JSON Schemas under docs/rig-protocol/ are the protocol's contract: every message type of
//! `src/rig/protocol.rs` has one schema per direction and every schema a type; messages made by
//! the Rust types (every type, both directions, from the simulated rigs' real exchanges) are
//! valid; malformed ones are refused by the schemas and by `decode_line` alike; and the Python
//! example rig (`examples/toy_rig.py`) speaks messages that validate too. Checked with Python's
//! `jsonschema` (tests/py/rig_schema.py).

mod py_support;

use serde_json::{Value, json};
use std::collections::BTreeSet;
use std::path::PathBuf;

use swinglab::rig::arrays::ArrayEncoding;
use swinglab::rig::protocol::{
    self, ConsoleHello, Empty, ErrorCode, ErrorFrame, FromRig, Heartbeat, Message, StopCommand,
    SwingCommand, ThrowCommand, ToRig,
};
use swinglab::rig::sim::{Pace, SimRig, SimTiming};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn schemas() -> PathBuf {
    root().join("docs/rig-protocol")
}

fn py(args: &[&str]) -> Value {
    let out = py_support::python3()
        .arg(root().join("tests/py/rig_schema.py"))
        .args(args)
        .output()
        .expect("python3");
    assert!(
        out.status.success(),
        "rig_schema.py {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn types_in(dir: &str) -> BTreeSet<String> {
    std::fs::read_dir(schemas().join(dir))
        .unwrap()
        .filter_map(|e| {
            let name = e.unwrap().file_name().to_string_lossy().into_owned();
            name.strip_suffix(".schema.json").map(str::to_string)
        })
        .collect()
}

#[test]
fn every_message_type_has_a_schema_and_every_schema_a_type() {
    let to: BTreeSet<String> = ToRig::TYPES.iter().map(|s| s.to_string()).collect();
    let from: BTreeSet<String> = FromRig::TYPES.iter().map(|s| s.to_string()).collect();
    assert_eq!(types_in("to-rig"), to);
    assert_eq!(types_in("from-rig"), from);
    let r = py(&["check", schemas().to_str().unwrap()]);
    assert_eq!(r["problems"], json!([]), "{r}");
    assert_eq!(
        r["schemas"].as_array().unwrap().len(),
        to.len() + from.len()
    );
    // the error codes of the schemas are the protocol's
    for dir in ["to-rig", "from-rig"] {
        let s: Value = serde_json::from_str(
            &std::fs::read_to_string(schemas().join(dir).join("error.schema.json")).unwrap(),
        )
        .unwrap();
        let codes: Vec<String> = ErrorCode::ALL
            .iter()
            .map(|c| c.name().to_string())
            .collect();
        assert_eq!(s["properties"]["code"]["enum"], json!(codes));
    }
}

/// Real messages both ways: the simulated hitter's and pitcher's exchanges, and every console
/// message with its optional fields present and absent.
fn real_messages() -> (Vec<ToRig>, Vec<FromRig>) {
    let hello = |token: Option<&str>| {
        ToRig::Hello(ConsoleHello {
            protocol: protocol::PROTOCOL_VERSION,
            client: "swinglab test".into(),
            token: token.map(str::to_string),
        })
    };
    let swing = |id, p, seed| {
        ToRig::Swing(SwingCommand {
            id,
            impact_p_m: p,
            joint_velocity_rad_s: 1.5,
            noise_seed: seed,
        })
    };
    let mut to = vec![
        hello(None),
        hello(Some("s3cret")),
        ToRig::Arm(Empty {}),
        ToRig::Disarm(Empty {}),
        swing(1, 0.7, Some(protocol::MAX_NOISE_SEED)),
        swing(2, 0.6, None),
        ToRig::Stop(StopCommand { id: None }),
        ToRig::Stop(StopCommand { id: Some(2) }),
        ToRig::Heartbeat(Heartbeat { time_s: None }),
        ToRig::Heartbeat(Heartbeat { time_s: Some(1.5) }),
        ToRig::Error(ErrorFrame {
            id: Some(3),
            code: ErrorCode::BadMessage,
            text: "x".into(),
        }),
        ToRig::Error(ErrorFrame {
            id: None,
            code: ErrorCode::TooLong,
            text: "y".into(),
        }),
    ];
    let mut from = Vec::new();
    let bat =
        swinglab::bat::BatProfile::load(&swinglab::profile::resolve("wood-rod", "bats")).unwrap();
    let mut hitter = SimRig::hitter(&bat, SimTiming::default()).unwrap();
    hitter.stream_samples = true;
    let run = |rig: &mut SimRig, msgs: &[ToRig], from: &mut Vec<FromRig>| {
        for m in msgs {
            rig.handle(m, &mut |f| from.push(f), &mut |_| Pace::Elapsed);
        }
    };
    run(
        &mut hitter,
        &[
            swing(9, 0.7, None), // not_ready
            hello(None),
            swing(10, 0.7, None), // not_armed
            ToRig::Arm(Empty {}),
            swing(11, 0.7, Some(3)),
            swing(12, 5.0, None), // out_of_limits
            ToRig::Stop(StopCommand { id: None }),
            ToRig::Disarm(Empty {}),
        ],
        &mut from,
    );
    // a swing stopped halfway
    run(&mut hitter, &[ToRig::Arm(Empty {})], &mut from);
    let mut calls = 0;
    hitter.handle(&swing(13, 0.7, None), &mut |f| from.push(f), &mut |s| {
        calls += 1;
        if calls == 3 {
            Pace::Stopped(s / 2.0)
        } else {
            Pace::Elapsed
        }
    });
    let pitcher = std::sync::Arc::new(
        swinglab::pitch::PitcherProfile::load(&swinglab::profile::resolve(
            "dlr-pitcher",
            "pitchers",
        ))
        .unwrap(),
    );
    let mut arm = SimRig::pitcher(pitcher);
    arm.stream_samples = true;
    let throw = ToRig::Throw(ThrowCommand {
        id: 20,
        dt_s: 0.005,
        torque_nm: (0..200).map(|k| 5.0 * (k as f64 / 200.0)).collect(),
        release_x_m: 0.0,
        noise_seed: Some(1),
    });
    run(
        &mut arm,
        &[hello(None), ToRig::Arm(Empty {}), throw.clone()],
        &mut from,
    );
    to.push(throw);
    from.push(FromRig::Heartbeat(Heartbeat { time_s: Some(3.0) }));
    from.push(FromRig::Heartbeat(Heartbeat { time_s: None }));
    (to, from)
}

#[test]
fn messages_of_the_rust_types_validate_and_malformed_ones_do_not() {
    let (to, from) = real_messages();
    let mut lines = Vec::new();
    let mut expected = Vec::new();
    for m in &to {
        let v = serde_json::to_value(m).unwrap();
        lines.push(json!({"direction": "to-rig", "message": v, "valid": true}));
        expected.push(true);
    }
    for m in &from {
        let v = serde_json::to_value(m).unwrap();
        lines.push(json!({"direction": "from-rig", "message": v, "valid": true}));
        expected.push(true);
        // sample arrays in the byte form too (what `rig serve` sends by default)
        if matches!(m, FromRig::Samples(_) | FromRig::Result(_)) {
            let line = protocol::encode_line_as(m, ArrayEncoding::F64le);
            assert!(line.contains(r#"{"f64le":""#), "{line}");
            assert_eq!(
                &protocol::decode_line::<FromRig>(line.trim_end()).unwrap(),
                m
            );
            let v: Value = serde_json::from_str(&line).unwrap();
            lines.push(json!({"direction": "from-rig", "message": v, "valid": true}));
            expected.push(true);
        }
    }
    // every type in both directions is among them
    let seen = |dir: &str| -> BTreeSet<String> {
        lines
            .iter()
            .filter(|l| l["direction"] == dir)
            .map(|l| l["message"]["type"].as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(seen("to-rig"), types_in("to-rig"));
    assert_eq!(seen("from-rig"), types_in("from-rig"));
    let has_code = |c: &str| {
        lines
            .iter()
            .any(|l| l["message"]["type"] == "error" && l["message"]["code"] == c)
    };
    for c in ["not_ready", "not_armed", "out_of_limits"] {
        assert!(has_code(c), "no `{c}` error among the sim's replies");
    }
    let n_real = lines.len();

    // malformed messages: the schema and decode_line must both refuse each
    let hello_ok =
        serde_json::to_value(from.iter().find(|f| matches!(f, FromRig::Hello(_)))).unwrap();
    let with = |mut v: Value, path: &[&str], x: Value| {
        let mut cur = &mut v;
        for p in &path[..path.len() - 1] {
            cur = &mut cur[*p];
        }
        cur[path[path.len() - 1]] = x;
        v
    };
    let without = |mut v: Value, key: &str| {
        v.as_object_mut().unwrap().remove(key);
        v
    };
    let bad_to = vec![
        json!({"type": "swing", "id": 1, "impact_p_m": 0.6}),
        json!({"type": "swing", "id": 1, "impact_p_m": 0.6, "joint_velocity_rad_s": 1, "x": 1}),
        json!({"type": "swing", "id": -1, "impact_p_m": 0.6, "joint_velocity_rad_s": 1}),
        json!({"type": "swing", "id": 1, "impact_p_m": 0.6, "joint_velocity_rad_s": 1,
               "noise_seed": 9007199254740992u64}),
        json!({"type": "throw", "id": 1, "dt_s": 0.01, "torque_nm": [], "release_x_m": 0}),
        json!({"type": "arm", "now": true}),
        json!({"type": "hello", "client": "x"}),
        json!({"type": "error", "code": "oops", "text": "x"}),
    ];
    let hello_ok = hello_ok.clone();
    let bad_from = vec![
        with(hello_ok.clone(), &["kind"], json!("juggler")),
        with(hello_ok.clone(), &["heartbeat_period_s"], json!(10.0)),
        with(hello_ok.clone(), &["sensor_rate_hz"], json!(0.0)),
        with(hello_ok.clone(), &["measures"], json!(["torque_nm"])),
        with(
            hello_ok.clone(),
            &["limits"],
            json!({"joint_velocity_rad_s": 3.0}),
        ),
        with(hello_ok.clone(), &["limits", "reach_m"], json!(1.0)),
        without(hello_ok.clone(), "time_s"),
        json!({"type": "accepted", "id": 1, "time_s": 0.0, "duration_s": -1.0}),
        json!({"type": "accepted", "id": 1, "time_s": 0.0, "duration_s": 1e300}),
        json!({"type": "accepted", "id": 1, "time_s": 0.0, "duration_s": 120.5}),
        with(hello_ok.clone(), &["name"], json!("SIMULATED")),
        with(hello_ok.clone(), &["name"], json!("simulated ")),
        json!({"type": "samples", "id": 1, "t0_s": 0.0, "rate_hz": 5000.0,
               "channels": {"torque_nm": ["a"]}}),
        json!({"type": "samples", "id": 1, "t0_s": 0.0, "rate_hz": 5000.0,
               "channels": {"torque_nm": {"f64le": "not base64!"}}}),
        json!({"type": "samples", "id": 1, "t0_s": 0.0, "rate_hz": 5000.0,
               "channels": {"torque_nm": {"f64le": "AAAAAAAA+D8=", "n": 1}}}),
        json!({"type": "samples", "id": 1, "t0_s": 0.0, "rate_hz": 5000.0,
               "channels": {"torque_nm": {"f32le": "AAAAAA=="}}}),
        json!({"type": "result", "id": 1, "time_s": 1.0}),
        json!({"type": "result", "id": 1, "time_s": 1.0,
               "swing": {"t0_s": 0, "rate_hz": 1, "impact_time_s": 0,
                         "torque_nm": {"f64le": ""}, "angle_rad": {"f64le": ""}}}),
        json!({"type": "result", "id": 1, "time_s": 1.0,
               "swing": {"t0_s": 0, "rate_hz": 1, "impact_time_s": 0,
                         "torque_nm": [1], "angle_rad": [1]},
               "throw": {"t0_s": 0, "rate_hz": 1, "torque_nm": [1], "motor_angle_rad": [1],
                         "motor_speed_rad_s": [1], "link1_angle_rad": [1],
                         "link2_angle_rad": [1], "link1_rate_rad_s": [1],
                         "link2_rate_rad_s": [1]}}),
        json!({"type": "result", "id": 1, "time_s": 1.0,
               "swing": {"t0_s": 0, "rate_hz": 1, "impact_time_s": 0, "torque_nm": []}}),
        json!({"type": "stopped", "id": 1}),
        json!({"type": "error", "code": "bad_json"}),
        json!({"type": "armed", "time_s": "now"}),
    ];
    for v in &bad_to {
        assert!(
            protocol::decode_line::<ToRig>(&v.to_string()).is_err(),
            "decode_line took {v}"
        );
        lines.push(json!({"direction": "to-rig", "message": v, "valid": false}));
    }
    for v in &bad_from {
        assert!(
            protocol::decode_line::<FromRig>(&v.to_string()).is_err(),
            "decode_line took {v}"
        );
        lines.push(json!({"direction": "from-rig", "message": v, "valid": false}));
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("messages.jsonl");
    let text: String = lines.iter().map(|l| format!("{l}\n")).collect();
    std::fs::write(&path, text).unwrap();
    let r = py(&[
        "validate",
        schemas().to_str().unwrap(),
        path.to_str().unwrap(),
    ]);
    let r = r.as_array().unwrap();
    assert_eq!(r.len(), lines.len());
    let disagree: Vec<&Value> = r
        .iter()
        .filter(|x| x["valid"] != x["expected_valid"])
        .collect();
    assert!(disagree.is_empty(), "schemas disagree: {disagree:#?}");
    assert!(n_real >= 30, "{n_real} real messages");
}

#[test]
fn the_python_example_rig_speaks_valid_messages() {
    // both array forms: Python's struct + base64 is an encoder independent of ours
    for arrays in ["json", "f64le"] {
        let r = py(&[
            "toy",
            schemas().to_str().unwrap(),
            root().join("examples/toy_rig.py").to_str().unwrap(),
            "--arrays",
            arrays,
        ]);
        assert_eq!(r["invalid"], json!([]), "{arrays}: {r}");
        // every message type a rig sends
        for ty in FromRig::TYPES {
            assert!(
                r["received"][ty].as_u64().unwrap_or(0) >= 1,
                "no `{ty}` from the toy rig ({arrays}): {r}"
            );
        }
        // and the Rust side takes every one of them too, in the form asked for
        let mut encoded = 0;
        for m in r["messages"].as_array().unwrap() {
            if let Err(e) = protocol::decode_line::<FromRig>(&m.to_string()) {
                panic!("decode_line refused the toy rig's {m}: {e}");
            }
            let text = m.to_string();
            encoded += usize::from(text.contains(r#"{"f64le":""#));
            if arrays == "json" {
                assert!(!text.contains("f64le"), "{text}");
            }
        }
        if arrays == "f64le" {
            assert!(encoded >= 2, "no byte-form arrays from the toy rig: {r}");
        }
    }
}
