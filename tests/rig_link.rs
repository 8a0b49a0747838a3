//! The network client ([`NetLink`]) against fake rigs that misbehave on purpose (each test one
//! way: silence, no `accepted`, no `result`, no `stopped`, a half-closed socket, garbage,
//! `NaN`, an oversized line, a refusal before `hello`, an `accepted` beyond the longest motion,
//! a malformed or reserved `hello`, a peer that is not a rig at all), and the engine over the
//! served rig (in process): a rig lost mid-swing pauses the session, a reconnect continues it.
//!
//! The timeouts are the client's (`swinglab::rig::client`); the assertions are on the reasons
//! given, never on how long anything took.

use serde_json::{Value, json};
use std::io::{BufRead, BufReader, Write};
use std::net::{Shutdown, TcpListener, TcpStream};
use std::sync::mpsc::{Receiver, channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use swinglab::rig::client::NetLink;
use swinglab::rig::protocol::{
    self, Empty, ErrorCode, FromRig, MAX_LINE_BYTES, StopCommand, SwingCommand, ToRig,
};
use swinglab::rig::{RigEvent, RigLink, RigSink};

/// A fake rig: one connection, driven by the test's closure.
struct Fake {
    reader: BufReader<TcpStream>,
    writer: TcpStream,
}

impl Fake {
    /// Next console message (`None`: the read timed out or the console closed).
    fn read(&mut self) -> Option<Value> {
        let mut line = String::new();
        match self.reader.read_line(&mut line) {
            Ok(n) if n > 0 => Some(serde_json::from_str(&line).expect("the console sends JSON")),
            _ => None,
        }
    }
    /// Reads until a message of `ty` (answering nothing), within `secs`.
    fn expect(&mut self, ty: &str, secs: f64) -> Value {
        let end = Instant::now() + Duration::from_secs_f64(secs);
        while Instant::now() < end {
            if let Some(v) = self.read()
                && v["type"] == ty
            {
                return v;
            }
        }
        panic!("no `{ty}` from the console");
    }
    fn send_raw(&mut self, bytes: &[u8]) {
        let _ = self.writer.write_all(bytes);
    }
    fn send(&mut self, v: Value) {
        self.send_raw(format!("{v}\n").as_bytes());
    }
    fn hello(&mut self) {
        let h = self.expect("hello", 5.0);
        assert_eq!(h["protocol"], protocol::PROTOCOL_VERSION);
        self.send(
            json!({"type": "hello", "protocol": 1, "name": "fake", "kind": "hitter",
            "simulated": true, "sensor_rate_hz": 5000.0,
            "limits": {"impact_p_m": [0.5, 0.9], "joint_velocity_rad_s": 3.0},
            "measures": ["torque_nm", "angle_rad"], "time_s": 0.0,
            "heartbeat_period_s": 0.5}),
        );
    }
    fn heartbeat(&mut self) {
        self.send(json!({"type": "heartbeat", "time_s": 0.0}));
    }
}

fn fake(script: impl FnOnce(&mut Fake) + Send + 'static) -> String {
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = format!("tcp://{}", l.local_addr().unwrap());
    std::thread::spawn(move || {
        let (s, _) = l.accept().unwrap();
        s.set_read_timeout(Some(Duration::from_millis(100)))
            .unwrap();
        let mut f = Fake {
            reader: BufReader::new(s.try_clone().unwrap()),
            writer: s,
        };
        script(&mut f);
        // keep the socket open until the console is done with it
        std::thread::sleep(Duration::from_secs(20));
    });
    addr
}

fn link(addr: &str) -> (NetLink, Receiver<RigEvent>) {
    let (tx, rx) = channel();
    let tx = Mutex::new(tx);
    let sink: RigSink = Arc::new(move |e| {
        let _ = tx.lock().unwrap().send(e);
    });
    (NetLink::connect(addr, None, sink).unwrap(), rx)
}

/// Events until `Lost` (its reason) or 30 s.
fn until_lost(rx: &Receiver<RigEvent>) -> (Vec<RigEvent>, String) {
    let mut seen = Vec::new();
    loop {
        match rx.recv_timeout(Duration::from_secs(30)) {
            Ok(RigEvent::Lost(why)) => return (seen, why),
            Ok(e) => seen.push(e),
            Err(_) => panic!("no Lost within 30 s; saw {seen:?}"),
        }
    }
}

fn wait_frame(rx: &Receiver<RigEvent>, pred: impl Fn(&FromRig) -> bool) -> FromRig {
    loop {
        match rx.recv_timeout(Duration::from_secs(10)) {
            Ok(RigEvent::Frame(f)) if pred(&f) => return f,
            Ok(RigEvent::Lost(why)) => panic!("lost: {why}"),
            Ok(_) => {}
            Err(_) => panic!("no such frame within 10 s"),
        }
    }
}

fn swing(id: u64) -> ToRig {
    ToRig::Swing(SwingCommand {
        id,
        impact_p_m: 0.7,
        joint_velocity_rad_s: 1.5,
        noise_seed: None,
    })
}

/// Greeted and armed; the fake then beats every 100 ms while `script` sees each message.
fn armed_fake(mut on: impl FnMut(&mut Fake, &Value) + Send + 'static) -> String {
    fake(move |f| {
        f.hello();
        let arm = f.expect("arm", 5.0);
        assert_eq!(arm, json!({"type": "arm"}));
        f.send(json!({"type": "armed", "time_s": 0.0}));
        let end = Instant::now() + Duration::from_secs(20);
        while Instant::now() < end {
            f.heartbeat();
            if let Some(v) = f.read() {
                on(f, &v);
            }
        }
    })
}

fn armed_link(addr: &str) -> (NetLink, Receiver<RigEvent>) {
    let (mut l, rx) = link(addr);
    wait_frame(&rx, |f| matches!(f, FromRig::Hello(_)));
    l.send(ToRig::Arm(Empty {})).unwrap();
    wait_frame(&rx, |f| matches!(f, FromRig::Armed(_)));
    (l, rx)
}

#[test]
fn a_rig_that_never_accepts_the_swing_is_lost() {
    let addr = armed_fake(|_, _| {});
    let (mut l, rx) = armed_link(&addr);
    l.send(swing(1)).unwrap();
    let (_, why) = until_lost(&rx);
    assert!(
        why.contains("rig `fake` did not accept swing 1 within 5 s"),
        "{why}"
    );
}

#[test]
fn a_rig_that_accepts_but_never_ends_the_swing_is_lost() {
    let addr = armed_fake(|f, v| {
        if v["type"] == "swing" {
            f.send(json!({"type": "accepted", "id": v["id"], "time_s": 0.0, "duration_s": 0.1}));
        }
    });
    let (mut l, rx) = armed_link(&addr);
    l.send(swing(4)).unwrap();
    let (seen, why) = until_lost(&rx);
    assert!(
        seen.iter()
            .any(|e| matches!(e, RigEvent::Frame(FromRig::Accepted(a)) if a.id == 4))
    );
    assert!(
        why.contains("accepted swing 4 but sent no `result`, `stopped` or `error`"),
        "{why}"
    );
}

#[test]
fn a_rig_that_does_not_confirm_a_stop_is_lost() {
    let addr = armed_fake(|_, _| {});
    let (mut l, rx) = armed_link(&addr);
    l.send(ToRig::Stop(StopCommand { id: None })).unwrap();
    let (_, why) = until_lost(&rx);
    assert!(
        why.contains("did not confirm the `stop` within 1 s"),
        "{why}"
    );
}

#[test]
fn a_silent_rig_is_lost_after_four_heartbeat_periods() {
    let addr = fake(|f| {
        f.hello();
        // the console beats at the rig's period; the fake answers nothing from now on
        f.expect("heartbeat", 5.0);
    });
    let (_l, rx) = link(&addr);
    let (seen, why) = until_lost(&rx);
    assert!(matches!(
        seen.first(),
        Some(RigEvent::Frame(FromRig::Hello(_)))
    ));
    assert!(
        why.contains("no message from rig `fake` for 2.0 s (4 heartbeat periods of 0.5 s)"),
        "{why}"
    );
}

#[test]
fn a_rig_that_never_says_hello_is_lost() {
    let addr = fake(|f| {
        f.expect("hello", 5.0);
    });
    let (_l, rx) = link(&addr);
    let (seen, why) = until_lost(&rx);
    assert!(seen.is_empty(), "{seen:?}");
    assert!(
        why.contains("no `hello` from") && why.contains("within 5 s"),
        "{why}"
    );
}

#[test]
fn a_half_closed_socket_is_a_lost_rig() {
    let addr = fake(|f| {
        f.hello();
        let _ = f.writer.shutdown(Shutdown::Write);
    });
    let (_l, rx) = link(&addr);
    let (_, why) = until_lost(&rx);
    assert_eq!(why, "rig `fake` closed the connection");
}

#[test]
fn a_refusal_before_hello_is_final() {
    let addr = fake(|f| {
        f.expect("hello", 5.0);
        f.send(json!({"type": "error", "code": "unauthorized", "text": "wrong token"}));
    });
    let (_l, rx) = link(&addr);
    let (_, why) = until_lost(&rx);
    assert!(
        why.contains("refused the connection: unauthorized: wrong token"),
        "{why}"
    );
}

#[test]
fn bad_frames_are_answered_and_reported_and_the_link_goes_on() {
    let (tx, answers) = channel::<Value>();
    let addr = fake(move |f| {
        f.hello();
        f.send_raw(b"not json at all\n");
        f.send_raw(
            b"{\"type\": \"samples\", \"id\": 9, \"t0_s\": 0.0, \"rate_hz\": 5000.0, \
                    \"channels\": {\"torque_nm\": [NaN, 1.0]}}\n",
        );
        f.send_raw(b"{\"type\": \"dance\"}\n");
        let mut big = vec![b' '; MAX_LINE_BYTES + 10];
        big.push(b'\n');
        f.send_raw(&big);
        f.send_raw(b"\xff\xfe\n");
        // an `error` the console cannot read is not answered (no ping-pong)
        f.send_raw(b"{\"type\": \"error\", \"code\": \"nonsense\", \"text\": \"x\"}\n");
        f.heartbeat();
        let end = Instant::now() + Duration::from_secs(10);
        while Instant::now() < end {
            f.heartbeat();
            if let Some(v) = f.read()
                && v["type"] == "error"
            {
                let _ = tx.send(v);
            }
        }
    });
    let (_l, rx) = link(&addr);
    let mut refused = Vec::new();
    let end = Instant::now() + Duration::from_secs(15);
    while refused.len() < 6 && Instant::now() < end {
        match rx.recv_timeout(Duration::from_secs(1)) {
            Ok(RigEvent::Refused { id, text }) => refused.push((id, text)),
            Ok(RigEvent::Lost(why)) => panic!("lost: {why}"),
            _ => {}
        }
    }
    let texts: Vec<&str> = refused.iter().map(|(_, t)| t.as_str()).collect();
    assert_eq!(refused.len(), 6, "{texts:#?}");
    assert!(refused.iter().all(|(id, _)| id.is_none()), "{refused:?}");
    assert!(
        texts[0].starts_with("refused a line from the rig (bad_json): not JSON"),
        "{}",
        texts[0]
    );
    assert!(
        texts[1].contains("refused a `samples` (id 9) from the rig (bad_message)")
            && texts[1].contains("`NaN` at byte"),
        "{}",
        texts[1]
    );
    assert!(
        texts[2].contains("(unknown_type): unknown message type `dance`"),
        "{}",
        texts[2]
    );
    assert!(
        texts[3].contains(&format!(
            "(too_long): line of {} bytes, at most {MAX_LINE_BYTES} accepted",
            MAX_LINE_BYTES + 10
        )),
        "{}",
        texts[3]
    );
    assert!(texts[4].contains("line is not UTF-8"), "{}", texts[4]);
    assert!(texts[5].contains("refused an `error`"), "{}", texts[5]);
    // the rig got one `error` per refused line but the `error` it sent
    let mut codes = Vec::new();
    while let Ok(v) = answers.recv_timeout(Duration::from_secs(3)) {
        codes.push((v["code"].as_str().unwrap().to_string(), v["id"].as_u64()));
    }
    let want: Vec<(String, Option<u64>)> = [
        ("bad_json", None),
        ("bad_message", Some(9)),
        ("unknown_type", None),
        ("too_long", None),
        ("bad_json", None),
    ]
    .iter()
    .map(|(c, i)| (c.to_string(), *i))
    .collect();
    assert_eq!(codes, want);
}

#[test]
fn a_refused_result_ends_its_motion_with_the_reason() {
    let addr = armed_fake(|f, v| {
        if v["type"] == "swing" {
            let id = v["id"].as_u64().unwrap();
            f.send(json!({"type": "accepted", "id": id, "time_s": 0.0, "duration_s": 0.5}));
            f.send_raw(
                format!(
                    "{{\"type\": \"result\", \"id\": {id}, \"time_s\": 0.5, \"swing\": \
                     {{\"t0_s\": 0.1, \"rate_hz\": 5000.0, \"impact_time_s\": 0.25, \
                     \"torque_nm\": [0.0, Infinity], \"angle_rad\": [0.0, 0.1]}}}}\n"
                )
                .as_bytes(),
            );
        }
    });
    let (mut l, rx) = armed_link(&addr);
    l.send(swing(2)).unwrap();
    loop {
        match rx.recv_timeout(Duration::from_secs(10)).unwrap() {
            RigEvent::Refused { id, text } => {
                assert_eq!(id, Some(2), "{text}");
                assert!(
                    text.contains("refused a `result` (id 2)") && text.contains("`Infinity`"),
                    "{text}"
                );
                break;
            }
            RigEvent::Lost(why) => panic!("lost: {why}"),
            RigEvent::Frame(f) => assert!(!matches!(f, FromRig::Result(_))),
        }
    }
}

#[test]
fn an_accepted_beyond_the_longest_motion_ends_it_at_once() {
    // a rig announcing a motion of years (then beating forever) must not hold the console
    let addr = armed_fake(|f, v| {
        if v["type"] == "swing" {
            let id = v["id"].as_u64().unwrap();
            let duration_s = [1e6, 1e300, 120.5][id as usize - 1];
            f.send(json!({"type": "accepted", "id": id, "time_s": 0.0, "duration_s": duration_s}));
        }
    });
    let (mut l, rx) = armed_link(&addr);
    for (id, shown) in [(1, "1000000"), (2, "1e300"), (3, "120.5")] {
        l.send(swing(id)).unwrap();
        loop {
            match rx.recv_timeout(Duration::from_secs(10)).unwrap() {
                RigEvent::Refused { id: Some(i), text } if i == id => {
                    assert!(
                        text.contains(&format!(
                            "refused an `accepted` (id {id}) from the rig (bad_message): \
                             `accepted`: duration_s: expected 0 to {} s (the longest motion \
                             of the protocol), found {shown}",
                            protocol::MAX_MOTION_DURATION_S
                        )),
                        "{text}"
                    );
                    break;
                }
                RigEvent::Lost(why) => panic!("lost: {why}"),
                RigEvent::Frame(FromRig::Accepted(a)) => panic!("{a:?} passed"),
                _ => {}
            }
        }
    }
}

/// The reason the link is lost when the fake answers the console's `hello` with `raw`, and
/// every event before it.
fn lost_after_hello(raw: Vec<u8>) -> (Vec<RigEvent>, String, String) {
    let addr = fake(move |f| {
        f.expect("hello", 5.0);
        f.send_raw(&raw);
        // a web server goes on talking
        f.send_raw(b"<html>\n<body>\n");
    });
    let (_l, rx) = link(&addr);
    let (seen, why) = until_lost(&rx);
    (seen, why, addr)
}

#[test]
fn a_hello_the_console_cannot_take_ends_the_link_at_once_with_its_error() {
    let hello = |name: &str| {
        json!({"type": "hello", "protocol": 1, "name": name, "kind": "hitter",
        "simulated": false, "sensor_rate_hz": 5000.0,
        "limits": {"impact_p_m": [0.5, 0.9], "joint_velocity_rad_s": 3.0},
        "measures": ["torque_nm", "angle_rad"], "time_s": 0.0, "heartbeat_period_s": 0.5})
    };
    let line = |v: Value| format!("{v}\n").into_bytes();
    for (raw, want) in [
        (
            line(json!({"type": "hello", "protocol": 1})),
            "is refused (bad_message): missing field `name` (docs/rig-protocol.md §2)".to_string(),
        ),
        // the in-process rig's name, in any case: the operator could not tell the rigs apart
        (
            line(hello("Simulated")),
            "is refused (bad_message): name: `Simulated` is reserved for the console's \
             in-process rig"
                .to_string(),
        ),
        (
            line(hello(" SIMULATED ")),
            "name: ` SIMULATED ` is reserved".to_string(),
        ),
        // another version's hello, whose fields are not ours
        (
            line(json!({"type": "hello", "protocol": 2, "identity": "lab-arm"})),
            "speaks protocol version 2, this console version 1".to_string(),
        ),
    ] {
        let (seen, why, addr) = lost_after_hello(raw);
        assert!(why.contains(&want), "{why}");
        if want.contains("refused") {
            assert!(
                why.starts_with(&format!("the `hello` of the rig at {addr} is refused")),
                "{why}"
            );
        }
        // at once: not the hello timeout, and no warning before
        assert!(!why.contains("within"), "{why}");
        assert!(seen.is_empty(), "{seen:?}");
    }
    // a well-named rig is taken
    let addr = fake(move |f| {
        f.expect("hello", 5.0);
        f.send(hello("simulated-arm"));
    });
    let (_l, rx) = link(&addr);
    wait_frame(
        &rx,
        |f| matches!(f, FromRig::Hello(h) if h.name == "simulated-arm"),
    );
}

#[test]
fn a_peer_that_is_not_a_rig_is_named_at_its_first_line() {
    let mut big = vec![b'x'; MAX_LINE_BYTES + 1];
    big.push(b'\n');
    for (raw, sent) in [
        (
            b"HTTP/1.0 400 Bad request syntax ('{\"type\":\"hello\"}')\r\n".to_vec(),
            "`HTTP/1.0 400 Bad request syntax ('{\"type\":\"hello\"}')` (bad_json)".to_string(),
        ),
        // a terminal's escape sequences are shown, not played
        (
            b"\x1b[2J-ERR unknown command\n".to_vec(),
            "`\\u{1b}[2J-ERR unknown command` (bad_json)".to_string(),
        ),
        (
            b"[1, 2, 3]\n".to_vec(),
            "`[1, 2, 3]` (bad_json)".to_string(),
        ),
        (
            big,
            format!("a line of {} bytes (too_long)", MAX_LINE_BYTES + 1),
        ),
        (
            b"\xff\xfe\n".to_vec(),
            "a line that is not UTF-8 (bad_json)".to_string(),
        ),
    ] {
        let (seen, why, addr) = lost_after_hello(raw);
        assert_eq!(
            why,
            format!(
                "the peer at {addr} does not speak the rig protocol: expected a rig `hello` \
                 (docs/rig-protocol.md §2), it sent first {sent}: check the address and port"
            )
        );
        // one reason, not a warning per line
        assert!(seen.is_empty(), "{seen:?}");
    }
    // a long first line is abbreviated
    let long = format!("{}\n", "A".repeat(500)).into_bytes();
    let (_, why, _) = lost_after_hello(long);
    assert!(why.contains(&format!("`{}…`", "A".repeat(80))), "{why}");
}

#[test]
fn the_link_never_sends_what_the_rig_declared_it_cannot_do() {
    let addr = armed_fake(|_, _| {});
    let (mut l, _rx) = armed_link(&addr);
    let e = l
        .send(ToRig::Swing(SwingCommand {
            id: 1,
            impact_p_m: 0.95,
            joint_velocity_rad_s: 1.0,
            noise_seed: None,
        }))
        .unwrap_err();
    assert!(
        e.contains("0.95") && e.contains("rig `fake`'s reach [0.5, 0.9] m"),
        "{e}"
    );
    let e = l
        .send(ToRig::Swing(SwingCommand {
            id: 1,
            impact_p_m: 0.7,
            joint_velocity_rad_s: f64::NAN,
            noise_seed: None,
        }))
        .unwrap_err();
    assert!(
        e.contains("joint_velocity_rad_s: expected a finite number"),
        "{e}"
    );
    l.close();
    assert!(l.send(swing(3)).unwrap_err().contains("closed"));
}

mod engine {
    use super::*;
    use swinglab::rig::fault::Fault;
    use swinglab::rig::server::{ServeOptions, Server};
    use swinglab::rig::sim::{SimRig, SimTiming};
    use swinglab::session::files::fs_loader;
    use swinglab::session::{Command, Engine, RigStatus};

    fn served(faults: Vec<Fault>) -> String {
        let profile =
            swinglab::bat::BatProfile::load(&swinglab::profile::resolve("wood-rod", "bats"))
                .unwrap();
        let rig = SimRig::hitter(&profile, SimTiming::default()).unwrap();
        let s = Server::bind(
            rig,
            ServeOptions {
                speed: 1000.0,
                faults,
                ..ServeOptions::default()
            },
        )
        .unwrap();
        format!("tcp://{}", s.spawn().unwrap())
    }

    fn run(e: &mut Engine, line: &str) -> Result<(), String> {
        let c = Command::parse(line).unwrap();
        e.handle(&c).and_then(|()| e.wait()).map_err(|e| e.0)
    }

    #[test]
    fn a_rig_lost_mid_swing_pauses_the_session_and_a_reconnect_continues_it() {
        let addr = served(vec![Fault::DropMid(3)]);
        let mut e = Engine::new(fs_loader());
        e.set_connector(swinglab::rig::client::connector(None));
        run(&mut e, &format!("rig connect {addr}")).unwrap();
        assert_eq!(e.rig().status, RigStatus::Armed);
        run(&mut e, "profile bats/wood-rod").unwrap();
        run(&mut e, "seed 7").unwrap();
        let err = run(&mut e, "swing 5").unwrap_err();
        assert!(
            err.contains("rig lost") && err.contains("2 completed hit(s) kept"),
            "{err}"
        );
        assert!(matches!(e.rig().status, RigStatus::Lost(_)));
        assert_eq!(e.hitter().unwrap().hits.len(), 2);
        let refused = run(&mut e, "swing 1").unwrap_err();
        assert!(
            refused.contains("is lost") && refused.contains("rig connect"),
            "{refused}"
        );
        // the same session goes on after a reconnect (the rig's clock went on too)
        let t_lost = e.now_ns();
        run(&mut e, &format!("rig connect {addr}")).unwrap();
        run(&mut e, "swing 3").unwrap();
        let h = e.hitter().unwrap();
        assert_eq!(h.hits.len(), 5);
        for (i, hit) in h.hits.iter().enumerate() {
            assert_eq!(hit.swing, i + 1);
        }
        assert!(h.hits[2].times.start_ns >= t_lost);
        assert!(
            h.hits
                .windows(2)
                .all(|w| w[1].times.start_ns >= w[0].times.end_ns)
        );
    }

    #[test]
    fn a_rig_that_cannot_be_reached_fails_its_connect_command() {
        let port = TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let mut e = Engine::new(fs_loader());
        e.set_connector(swinglab::rig::client::connector(None));
        let err = run(&mut e, &format!("rig connect tcp://127.0.0.1:{port}")).unwrap_err();
        assert!(err.contains("cannot connect to tcp://127.0.0.1:"), "{err}");
        // the profile can still be chosen; motions are refused with the reason
        run(&mut e, "profile bats/wood-rod").unwrap();
        assert!(run(&mut e, "swing 1").unwrap_err().contains("is lost"));
    }

    /// A console written by hand: raw lines in, frames out.
    struct Raw {
        reader: BufReader<TcpStream>,
        writer: TcpStream,
    }

    impl Raw {
        fn connect(addr: &str) -> Self {
            let s = TcpStream::connect(addr.trim_start_matches("tcp://")).unwrap();
            s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
            Raw {
                reader: BufReader::new(s.try_clone().unwrap()),
                writer: s,
            }
        }
        fn send(&mut self, line: &str) {
            self.writer.write_all(line.as_bytes()).unwrap();
            self.writer.write_all(b"\n").unwrap();
        }
        /// The next frame that is not a heartbeat or a streamed chunk.
        fn next(&mut self) -> FromRig {
            loop {
                let mut line = String::new();
                assert!(self.reader.read_line(&mut line).unwrap() > 0, "closed");
                let f: FromRig = protocol::decode_line(line.trim_end())
                    .unwrap_or_else(|e| panic!("the served rig sent a bad line: {e}"));
                if !matches!(f, FromRig::Heartbeat(_) | FromRig::Samples(_)) {
                    return f;
                }
            }
        }
        fn error(&mut self) -> (ErrorCode, Option<u64>, String) {
            match self.next() {
                FromRig::Error(e) => (e.code, e.id, e.text),
                other => panic!("expected an error, got {other:?}"),
            }
        }
    }

    #[test]
    fn the_served_rig_checks_every_message_again_and_serves_one_console() {
        let profile =
            swinglab::bat::BatProfile::load(&swinglab::profile::resolve("wood-rod", "bats"))
                .unwrap();
        let rig = SimRig::hitter(&profile, SimTiming::default()).unwrap();
        // real time: the swing lasts its 3 s, long enough to be busy and to be stopped
        let addr = format!(
            "tcp://{}",
            Server::bind(rig, ServeOptions::default())
                .unwrap()
                .spawn()
                .unwrap()
        );
        let mut c = Raw::connect(&addr);
        let swing = r#"{"type":"swing","id":1,"impact_p_m":0.7,"joint_velocity_rad_s":1.5}"#;
        c.send(swing);
        assert_eq!(c.error().0, ErrorCode::NotReady);
        c.send(r#"{"type":"hello","protocol":1,"client":"raw test"}"#);
        let FromRig::Hello(h) = c.next() else {
            panic!("no hello")
        };
        assert_eq!((h.name.as_str(), h.simulated), ("sim wood-rod", true));
        c.send(swing);
        assert_eq!(
            c.error(),
            (
                ErrorCode::NotArmed,
                Some(1),
                "the rig is disarmed: send `arm` first".into()
            )
        );
        c.send(r#"{"type":"arm"}"#);
        assert!(matches!(c.next(), FromRig::Armed(_)));
        c.send(r#"{"type":"swing","id":2,"impact_p_m":5.0,"joint_velocity_rad_s":1.5}"#);
        let (code, id, text) = c.error();
        assert_eq!((code, id), (ErrorCode::OutOfLimits, Some(2)));
        assert!(
            text.contains("outside rig `sim wood-rod`'s reach [0.55, 0.85"),
            "{text}"
        );
        c.send(r#"{"type":"swing","id":3,"impact_p_m":NaN,"joint_velocity_rad_s":1.5}"#);
        assert_eq!(c.error().0, ErrorCode::BadMessage);
        c.send(r#"{"type":"swing","id":4,"impact_p_m":0.7,"joint_velocity_rad_s":1.5,"speed":9}"#);
        let (code, id, text) = c.error();
        assert_eq!((code, id), (ErrorCode::BadMessage, Some(4)));
        assert!(text.contains("unknown field `speed`"), "{text}");
        c.send(r#"{"type":"jump"}"#);
        assert_eq!(c.error().0, ErrorCode::UnknownType);
        // a motion, a second one while it runs, a second console, a stop
        c.send(r#"{"type":"swing","id":5,"impact_p_m":0.7,"joint_velocity_rad_s":1.5}"#);
        let FromRig::Accepted(a) = c.next() else {
            panic!("not accepted")
        };
        assert_eq!((a.id, a.duration_s), (5, 3.0));
        c.send(r#"{"type":"swing","id":6,"impact_p_m":0.7,"joint_velocity_rad_s":1.5}"#);
        let (code, id, _) = c.error();
        assert_eq!((code, id), (ErrorCode::Busy, Some(6)));
        let mut other = Raw::connect(&addr);
        let (code, _, text) = other.error();
        assert_eq!(code, ErrorCode::Busy);
        assert!(text.contains("in use by another console"), "{text}");
        c.send(r#"{"type":"stop","id":5}"#);
        let FromRig::Stopped(s) = c.next() else {
            panic!("not stopped")
        };
        assert_eq!(s.id, Some(5));
        assert!(s.time_s < a.time_s + a.duration_s, "{s:?} {a:?}");
    }
}
