//! The engine against a rig it does not simulate: a scripted fake behind the `Connector` seam,
//! driven frame by frame. Checks the rig's state machine as the engine sees it (hello → armed →
//! moving → result), the limits checked before sending, the session's time axis (the rig's
//! clock), stop, a refused `accepted` (the swing fails and the rig is told to stop), loss (the
//! session pauses, hits are kept, `wait` reports the failure) and reconnecting to the same
//! session.

use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};
use swinglab::rig::protocol::{
    Accepted, FromRig, MotionResult, RigHello, RigKind, RigLimits, Stamp, Stopped, SwingResult,
    ToRig,
};
use swinglab::rig::{RigEvent, RigLink, RigSink};
use swinglab::session::files::fs_loader;
use swinglab::session::{Command, Engine, Event, EventKind, RigStatus};

/// The console side of the fake: what the engine sent.
struct FakeLink {
    sent: Sender<ToRig>,
}

impl RigLink for FakeLink {
    fn send(&mut self, msg: ToRig) -> Result<(), String> {
        self.sent.send(msg).map_err(|e| e.to_string())
    }
    fn address(&self) -> String {
        "fake".into()
    }
    fn close(&mut self) {}
}

struct Rig {
    sink: RigSink,
    sent: Receiver<ToRig>,
}

impl Rig {
    fn say(&self, f: FromRig) {
        (self.sink)(RigEvent::Frame(f));
    }
    /// The next message the engine sends, polling the engine meanwhile (it handles the
    /// frames injected before, as the TUI does on its waker).
    fn next(&self, e: &mut Engine) -> ToRig {
        for _ in 0..5000 {
            if let Ok(m) = self.sent.try_recv() {
                return m;
            }
            if !e.poll() {
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
        }
        panic!(
            "the engine sent nothing; rig {:?}, busy {}, hits {:?}",
            e.rig().status,
            e.busy(),
            e.hitter().map(|h| h.hits.len())
        )
    }
}

fn hello(time_s: f64) -> RigHello {
    RigHello {
        protocol: swinglab::rig::protocol::PROTOCOL_VERSION,
        name: "lab-arm".into(),
        kind: RigKind::Hitter,
        simulated: false,
        sensor_rate_hz: 5000.0,
        limits: RigLimits {
            impact_p_m: Some([0.55, 0.85]),
            joint_velocity_rad_s: Some(3.0),
            ..RigLimits::default()
        },
        measures: vec!["torque_nm".into(), "angle_rad".into()],
        time_s,
        heartbeat_period_s: 0.5,
    }
}

/// An engine on the wood rod, connected to the fake rig (greeted and armed at rig time 100 s).
fn connected() -> (Engine, Rig, Arc<Mutex<Vec<Event>>>) {
    let mut e = Engine::new(fs_loader());
    let log = Arc::new(Mutex::new(Vec::new()));
    let l = log.clone();
    e.subscribe(Box::new(move |ev: &Event| {
        l.lock().unwrap().push(ev.clone())
    }));
    let (tx, rx) = channel();
    let slot: Arc<Mutex<Option<RigSink>>> = Arc::new(Mutex::new(None));
    let s2 = slot.clone();
    e.set_connector(Box::new(move |_addr, sink| {
        *s2.lock().unwrap() = Some(sink);
        Ok(Box::new(FakeLink { sent: tx.clone() }) as Box<dyn RigLink>)
    }));
    e.handle(&Command::parse("profile bats/wood-rod").unwrap())
        .unwrap();
    e.handle(&Command::parse("rig connect tcp://127.0.0.1:1").unwrap())
        .unwrap();
    assert_eq!(e.rig().status, RigStatus::Connecting);
    let rig = Rig {
        sink: slot.lock().unwrap().clone().unwrap(),
        sent: rx,
    };
    rig.say(FromRig::Hello(hello(100.0)));
    while e.rig().status == RigStatus::Connecting {
        e.poll();
    }
    assert!(matches!(rig.next(&mut e), ToRig::Arm(_)));
    rig.say(FromRig::Armed(Stamp { time_s: 100.0 }));
    e.wait().unwrap();
    assert_eq!(e.rig().status, RigStatus::Armed);
    assert_eq!(e.rig().name(), "lab-arm");
    (e, rig, log)
}

/// Plays one swing on the fake: accepted at `t`, a 1 s motion, samples from t+0.4 s.
fn play_swing(e: &mut Engine, rig: &Rig, t: f64) -> u64 {
    let ToRig::Swing(s) = rig.next(e) else {
        panic!("expected a swing")
    };
    assert!((0.55..=0.85 + 1e-9).contains(&s.impact_p_m));
    rig.say(FromRig::Accepted(Accepted {
        id: s.id,
        time_s: t,
        duration_s: 1.0,
    }));
    let n = 800;
    let rate = 5000.0;
    let impact = t + 0.5;
    let torque: Vec<f64> = (0..n)
        .map(|i| {
            let tt = i as f64 / rate - 0.1;
            if tt < 0.0 {
                0.0
            } else {
                (-5.0 * tt).exp()
                    * ((2.0 * std::f64::consts::PI * 4.0 * tt).sin()
                        + 0.05 * (2.0 * std::f64::consts::PI * 150.0 * tt).sin())
            }
        })
        .collect();
    let angle: Vec<f64> = torque.iter().map(|x| 1e-3 * x).collect();
    rig.say(FromRig::Result(MotionResult {
        id: s.id,
        time_s: t + 1.0,
        swing: Some(SwingResult {
            t0_s: impact - 0.1,
            rate_hz: rate,
            impact_time_s: impact,
            torque_nm: torque,
            angle_rad: angle,
            ball_speed_mps: None,
        }),
        throw: None,
    }));
    s.id
}

/// A batch of `n` swings: the first played, the second accepted at rig time 101 s (a 1 s
/// motion); its id.
fn second_swing_accepted(e: &mut Engine, rig: &Rig, n: usize) -> u64 {
    e.handle(&Command::Swing(n)).unwrap();
    play_swing(e, rig, 100.0);
    let ToRig::Swing(s) = rig.next(e) else {
        panic!("expected the second swing")
    };
    rig.say(FromRig::Accepted(Accepted {
        id: s.id,
        time_s: 101.0,
        duration_s: 1.0,
    }));
    s.id
}

#[test]
fn swings_go_to_the_rig_and_hits_sit_on_its_clock() {
    let (mut e, rig, log) = connected();
    e.handle(&Command::Swing(2)).unwrap();
    assert!(e.busy());
    play_swing(&mut e, &rig, 100.0);
    play_swing(&mut e, &rig, 103.0);
    e.wait().unwrap();
    let h = e.hitter().unwrap();
    assert_eq!(h.hits.len(), 2);
    // the rig's clock at its hello (100 s) is where the session stood then (0 ns)
    let t = &h.hits[1].times;
    assert_eq!(t.start_ns, 3_000_000_000);
    assert_eq!(t.end_ns, 4_000_000_000);
    assert_eq!(t.event_ns, Some(3_500_000_000));
    assert_eq!(t.t0_ns, 3_400_000_000);
    assert_eq!(h.hits[1].rig_name, "lab-arm");
    assert_eq!(h.hits[1].ball_speed_mps, None);
    // the features come from the rig's samples: t0 relative to the contact
    assert!((h.hits[1].t0_s + 0.1).abs() < 1e-9);
    assert!(h.hits[1].tau_ratio > 0.0);
    // the axis never runs backwards
    let log = log.lock().unwrap();
    assert!(log.windows(2).all(|w| w[0].t_ns <= w[1].t_ns));
    assert_eq!(e.now_ns(), 4_000_000_000);
}

#[test]
fn a_swing_outside_the_rigs_reach_is_refused_before_sending() {
    let (mut e, rig, log) = connected();
    // x = 0 → p = 0.55 m on the wood rod: inside; x = 0.3 → p = 0.85: inside; the fake's
    // reach ends at 0.85. Narrow it with a new hello and try the range end.
    rig.say(FromRig::Hello(RigHello {
        limits: RigLimits {
            impact_p_m: Some([0.55, 0.7]),
            joint_velocity_rad_s: Some(3.0),
            ..RigLimits::default()
        },
        ..hello(100.0)
    }));
    while e.rig().status != RigStatus::Arming {
        e.poll();
    }
    assert!(matches!(rig.next(&mut e), ToRig::Arm(_)));
    rig.say(FromRig::Armed(Stamp { time_s: 100.0 }));
    e.wait().unwrap();
    // said once at the connection: the profile reaches beyond the rig
    let warned = log
        .lock()
        .unwrap()
        .iter()
        .filter(|ev| {
            matches!(&ev.kind, EventKind::Notice { level, text } if level == "warning"
                && text == "the profile's range p = 0.55..0.85 m reaches beyond rig `lab-arm`'s \
                            reach [0.55, 0.7] m: swings outside it will be refused")
        })
        .count();
    assert_eq!(warned, 1);
    let err = e.handle(&Command::Hit(0.3)).unwrap_err();
    assert!(
        err.0.contains("0.85") && err.0.contains("lab-arm") && err.0.contains("[0.55, 0.7]"),
        "{err}"
    );
    assert!(rig.sent.try_recv().is_err(), "nothing was sent");
    assert!(!e.busy());
}

#[test]
fn stop_halts_the_batch_and_the_rest_is_not_sent() {
    let (mut e, rig, log) = connected();
    let id = second_swing_accepted(&mut e, &rig, 5);
    while e.rig().status != RigStatus::Moving {
        e.poll();
    }
    e.handle(&Command::Stop).unwrap();
    assert!(matches!(rig.next(&mut e), ToRig::Stop(st) if st.id == Some(id)));
    rig.say(FromRig::Stopped(Stopped {
        id: Some(id),
        time_s: 101.3,
    }));
    e.wait().unwrap();
    assert_eq!(e.hitter().unwrap().hits.len(), 1);
    assert!(rig.sent.try_recv().is_err(), "no swing after the stop");
    assert_eq!(e.rig().status, RigStatus::Armed);
    let log = log.lock().unwrap();
    assert!(log.iter().any(|ev| matches!(&ev.kind,
        EventKind::MotionHalted { reason, .. } if reason.contains("operator"))));
}

#[test]
fn a_refused_accepted_fails_the_swing_and_halts_the_rig() {
    let (mut e, rig, log) = connected();
    e.handle(&Command::Swing(3)).unwrap();
    play_swing(&mut e, &rig, 100.0);
    let ToRig::Swing(s) = rig.next(&mut e) else {
        panic!("expected the second swing")
    };
    // what the network link reports for an `accepted` it refused (a duration of 1e300 s)
    let why = "refused an `accepted` (id 2) from the rig (bad_message): `accepted`: duration_s: \
               expected 0 to 120 s (the longest motion of the protocol), found 1e300";
    (rig.sink)(RigEvent::Refused {
        id: Some(s.id),
        text: why.into(),
    });
    let err = e.wait().unwrap_err();
    assert!(err.0.contains(why), "{err}");
    // the rig may be moving on what it announced: the console halts it, and sends nothing else
    assert!(matches!(rig.next(&mut e), ToRig::Stop(st) if st.id == Some(s.id)));
    assert!(rig.sent.try_recv().is_err(), "no swing after the refusal");
    assert_eq!(e.hitter().unwrap().hits.len(), 1);
    let log = log.lock().unwrap();
    assert!(log.iter().any(|ev| matches!(&ev.kind,
        EventKind::MotionHalted { id, reason, .. } if *id == s.id && reason.contains("1e300"))));
}

#[test]
fn a_lost_rig_pauses_the_session_keeps_the_hits_and_reconnects() {
    let (mut e, rig, _) = connected();
    e.handle(&Command::Swing(3)).unwrap();
    play_swing(&mut e, &rig, 100.0);
    let ToRig::Swing(_) = rig.next(&mut e) else {
        panic!("expected the second swing")
    };
    (rig.sink)(RigEvent::Lost("connection reset by peer".into()));
    let err = e.wait().unwrap_err();
    assert!(
        err.0.contains("connection reset") && err.0.contains("1 completed hit"),
        "{err}"
    );
    assert!(matches!(e.rig().status, RigStatus::Lost(_)));
    assert_eq!(e.hitter().unwrap().hits.len(), 1);
    // the session is paused: motions are refused with what to do
    let refused = e.handle(&Command::Swing(1)).unwrap_err();
    assert!(refused.0.contains("rig connect"), "{refused}");
    // reconnect (a new hello on a fresh clock) and go on with the same session
    e.handle(&Command::parse("rig connect tcp://127.0.0.1:1").unwrap())
        .unwrap();
    rig.say(FromRig::Hello(hello(0.0))); // the old sink belongs to the lost link: ignored
    e.poll();
    assert_eq!(e.rig().status, RigStatus::Connecting);
    assert_eq!(e.hitter().unwrap().hits.len(), 1, "the session goes on");
}

#[test]
fn a_rig_of_the_other_kind_is_named_and_its_motions_refused() {
    let (mut e, rig, log) = connected();
    rig.say(FromRig::Hello(RigHello {
        kind: RigKind::Pitcher,
        limits: RigLimits {
            torque_nm: Some(180.0),
            torque_rate_nm_per_s: Some(1000.0),
            motor_speed_rad_s: Some(10.0),
            throw_duration_s: Some(2.0),
            dt_s: Some([1e-4, 0.05]),
            ..RigLimits::default()
        },
        measures: swinglab::rig::protocol::channels::PITCHER_REQUIRED
            .iter()
            .map(|s| s.to_string())
            .collect(),
        ..hello(100.0)
    }));
    while e.rig().status != RigStatus::Arming {
        e.poll();
    }
    rig.say(FromRig::Armed(Stamp { time_s: 100.0 }));
    e.wait().unwrap();
    let err = e.handle(&Command::Swing(1)).unwrap_err();
    assert!(
        err.0.contains("pitcher rig") && err.0.contains("rig sim"),
        "{err}"
    );
    assert!(log.lock().unwrap().iter().any(|ev| matches!(&ev.kind,
        EventKind::Notice { level, text } if level == "warning" && text.contains("pitcher rig"))));
    // back to the simulated rig: swings work again, on the same session's axis
    let before = e.now_ns();
    e.handle(&Command::parse("rig sim").unwrap()).unwrap();
    e.handle(&Command::Swing(1)).unwrap();
    e.wait().unwrap();
    let h = e.hitter().unwrap();
    assert_eq!(h.hits.len(), 1);
    assert!(h.hits[0].times.start_ns >= before);
    assert_eq!(e.rig().name(), "SIMULATED");
}

#[test]
fn sensor_settings_belong_to_the_rig() {
    let (mut e, _rig, _) = connected();
    let err = e
        .handle(&Command::parse("set rate 1000").unwrap())
        .unwrap_err();
    assert!(err.0.contains("lab-arm") && err.0.contains("5000"), "{err}");
    e.handle(&Command::parse("rig sim").unwrap()).unwrap();
    e.handle(&Command::parse("set rate 4000").unwrap()).unwrap();
    e.handle(&Command::Swing(1)).unwrap();
    e.wait().unwrap();
    assert_eq!(e.hitter().unwrap().hits[0].rate_hz, 4000.0);
}

/// A motion that ends without a result keeps what the rig streamed of it: the halt carries the
/// frames (the recording writes them to `/rig/samples`), and the halt sits after them on the
/// rig's clock, not at the motion's start.
#[test]
fn a_lost_motion_keeps_its_streamed_samples_on_the_rigs_clock() {
    use std::collections::BTreeMap;
    use swinglab::rig::protocol::SamplesChunk;
    use swinglab::session::encode::encode;
    let (mut e, rig, log) = connected();
    let id = second_swing_accepted(&mut e, &rig, 2);
    let chunk = |t0_s: f64| {
        let mut channels = BTreeMap::new();
        channels.insert("torque_nm".to_string(), vec![0.5; 250]);
        channels.insert("angle_rad".to_string(), vec![0.01; 250]);
        SamplesChunk {
            id,
            t0_s,
            rate_hz: 5000.0,
            channels,
        }
    };
    rig.say(FromRig::Samples(chunk(101.40)));
    rig.say(FromRig::Samples(chunk(101.45)));
    (rig.sink)(RigEvent::Lost("connection reset by peer".into()));
    assert!(e.wait().is_err());
    let log = log.lock().unwrap();
    let halt = log
        .iter()
        .find(|ev| matches!(ev.kind, EventKind::MotionHalted { .. }))
        .expect("a halt");
    let EventKind::MotionHalted { samples, .. } = &halt.kind else {
        unreachable!()
    };
    assert_eq!(samples.len(), 2);
    // the swing was accepted at 101 s on the rig's clock = 1 s into this session's axis
    let accepted_ns = log
        .iter()
        .rfind(|ev| matches!(ev.kind, EventKind::MotionStarted { .. }))
        .unwrap()
        .t_ns;
    assert_eq!(samples[0].0, accepted_ns + 400_000_000);
    assert_eq!(samples[1].0, accepted_ns + 450_000_000);
    // the halt is at the end of the last frame (249 samples after 101.45 s), not at the start
    assert_eq!(halt.t_ns, accepted_ns + 450_000_000 + 49_800_000);
    let out = encode(halt);
    let frames: Vec<u64> = out
        .iter()
        .filter(|m| m.topic == "/rig/samples")
        .map(|m| m.log_time_ns)
        .collect();
    assert_eq!(frames, [samples[0].0, samples[1].0]);
    assert!(out.iter().any(|m| m.topic == "/event"));
}
