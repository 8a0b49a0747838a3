//! The robot as a replaceable part: the session engine drives a **rig** through one seam,
//! [`RigLink`], whatever is behind it.
//!
//! ```text
//! Engine ──ToRig──▶ RigLink::send ─┬─ SimLink: a thread running SimRig (our models, in process)
//!    ▲                             └─ network client ── TCP, docs/rig-protocol.md ── any rig
//!    └──── RigEvent (FromRig frames, or Lost) ◀── RigSink (the engine's inbox + waker)
//! ```
//!
//! - [`protocol`]: the messages, their checks and line framing: the single definition of the
//!   protocol, used by every side.
//! - [`sim`]: the simulated rig (the hitter's modal bat model, the pitcher's arm), executing the
//!   protocol's requests with a modelled clock; the same code runs in process ([`link::SimLink`])
//!   and behind `swinglab rig serve`.
//! - [`link`]: the in-process link.
//! - [`client`]: the network rig, a [`RigLink`] over TCP (`--rig tcp://HOST:PORT`).
//! - [`server`]: `swinglab rig serve`: the simulated rig as its own process, the reference
//!   implementation of the protocol; [`fault`]: the faults it can inject for tests.
//!
//! Everything above the rig (features, fit, controller, optimiser, recording, views) is the same
//! code for every rig: the engine only ever sees protocol messages.

pub mod arrays;
pub mod client;
pub mod fault;
pub mod link;
pub mod protocol;
pub mod server;
pub mod sim;

pub use protocol::{FromRig, RigHello, RigKind, ToRig};

use std::sync::Arc;

/// What a link tells the engine.
#[allow(clippy::large_enum_variant)] // a few per motion: not worth a box
#[derive(Clone, Debug, PartialEq)]
pub enum RigEvent {
    /// A message from the rig (already checked by [`protocol::decode_line`] / the sim).
    Frame(FromRig),
    /// The link is gone: connection refused or closed, heartbeat timeout, protocol violation.
    Lost(String),
    /// A line from the rig the link could not take (bad JSON, unknown type, a non-finite
    /// number, too long); the link answered the rig with an `error` frame and goes on. `id` is
    /// set when the refused frame was the running motion's `accepted` or `result`: that motion
    /// cannot complete.
    Refused { id: Option<u64>, text: String },
}

/// Where a link delivers its events (the engine's inbox; it also wakes the shell).
pub type RigSink = Arc<dyn Fn(RigEvent) + Send + Sync>;

/// One rig, as the engine drives it.
pub trait RigLink: Send {
    /// Sends one message. Never blocks for long: a network link queues it for its writer.
    fn send(&mut self, msg: ToRig) -> Result<(), String>;
    /// Where the rig is (`in process`, `tcp://127.0.0.1:7070`).
    fn address(&self) -> String;
    /// Closes the link; no events follow.
    fn close(&mut self);
}

/// Benchmarks of the rig protocol (`swinglab bench --only rig`), medians of repeated runs, each
/// for both forms of sample arrays ([`arrays`]): decoding (and encoding) a 10 s, 5 kHz,
/// two-channel swing result; the loopback round trip of a
/// swing through `rig serve`'s server and the network client, with the server at infinite speed
/// and a zero swing cycle (no modelled motion time), minus the simulated rig's own computation
/// of the swing (measured on the same commands in this thread); a `stop` → `stopped` round trip.
pub fn bench(report: &mut dyn FnMut(&str, f64, &str)) {
    use arrays::ArrayEncoding;
    use protocol::{FromRig, MotionResult, SwingResult};
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    use std::time::Instant;
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };

    // --- decoding a 10 s, 5 kHz, two-channel result (100 000 numbers)
    let rate_hz = 5000.0;
    let n = 50_000;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let noise = Normal::new(0.0, 0.003).unwrap_or_else(|_| unreachable!());
    let torque: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 / rate_hz;
            0.8 * (2.0 * std::f64::consts::PI * 82.0 * t).sin() * (-t).exp()
                + noise.sample(&mut rng)
        })
        .collect();
    let angle: Vec<f64> = (0..n)
        .map(|i| 1.5 * i as f64 / rate_hz + 1.7e-6 * noise.sample(&mut rng) / 0.003)
        .collect();
    let frame = FromRig::Result(MotionResult {
        id: 1,
        time_s: 12.0,
        swing: Some(SwingResult {
            t0_s: 1.0,
            rate_hz,
            impact_time_s: 1.5,
            torque_nm: torque,
            angle_rad: angle,
            ball_speed_mps: Some(12.3),
        }),
        throw: None,
    });
    let reps = 21;
    for arrays in [ArrayEncoding::F64le, ArrayEncoding::Json] {
        let line = protocol::encode_line_as(&frame, arrays);
        let text = line.trim_end();
        let mut enc = Vec::new();
        let mut dec = Vec::new();
        let mut exact = true;
        for _ in 0..reps {
            let t = Instant::now();
            let l = protocol::encode_line_as(&frame, arrays);
            enc.push(t.elapsed().as_secs_f64());
            std::hint::black_box(l);
            let t = Instant::now();
            let back = protocol::decode_line::<FromRig>(text);
            dec.push(t.elapsed().as_secs_f64());
            exact &= back.as_ref().ok() == Some(&frame);
        }
        let form = arrays.name();
        report(
            &format!("rig/decode_swing_result_10s_5kHz_2ch_{form}"),
            median(dec),
            &format!(
                "median of {reps}: {} bytes, {} samples as {form}, decode_line incl. checks; \
                 round trip bit-identical: {exact}",
                line.len(),
                2 * n
            ),
        );
        report(
            &format!("rig/encode_swing_result_10s_5kHz_2ch_{form}"),
            median(enc),
            &format!("median of {reps}: encode_line_as {form}"),
        );
    }

    // --- loopback round trip of a swing through the server and the client, per array form
    for arrays in [ArrayEncoding::F64le, ArrayEncoding::Json] {
        loopback(arrays, report, &median);
    }
}

/// The loopback part of [`bench`] with the server writing sample arrays as `arrays`.
fn loopback(
    arrays: arrays::ArrayEncoding,
    report: &mut dyn FnMut(&str, f64, &str),
    median: &dyn Fn(Vec<f64>) -> f64,
) {
    use protocol::FromRig;
    use std::time::Instant;
    let form = arrays.name();
    let path = crate::profile::resolve("wood-rod", "bats");
    let profile = match crate::bat::BatProfile::load(&path) {
        Ok(p) => p,
        Err(e) => return report("rig/loopback", f64::NAN, &format!("skipped: {e}")),
    };
    let timing = sim::SimTiming {
        swing_duration_s: 0.0,
    };
    let (Ok(served), Ok(mut local)) = (
        sim::SimRig::hitter(&profile, timing),
        sim::SimRig::hitter(&profile, timing),
    ) else {
        return report("rig/loopback", f64::NAN, "skipped: cannot build the rig");
    };
    let addr = match server::Server::bind(
        served,
        server::ServeOptions {
            speed: f64::INFINITY,
            arrays,
            ..server::ServeOptions::default()
        },
    )
    .and_then(server::Server::spawn)
    {
        Ok(a) => a,
        Err(e) => return report("rig/loopback", f64::NAN, &format!("skipped: {e}")),
    };
    let (tx, rx) = std::sync::mpsc::channel::<(Instant, RigEvent)>();
    let tx = std::sync::Mutex::new(tx);
    let sink: RigSink = Arc::new(move |e| {
        if let Ok(t) = tx.lock() {
            let _ = t.send((Instant::now(), e));
        }
    });
    let timeout = std::time::Duration::from_secs(10);
    let mut link = match client::NetLink::connect(&format!("tcp://{addr}"), None, sink) {
        Ok(l) => l,
        Err(e) => return report("rig/loopback", f64::NAN, &format!("skipped: {e}")),
    };
    let wait_for = |pred: &dyn Fn(&FromRig) -> bool| -> Option<Instant> {
        loop {
            match rx.recv_timeout(timeout) {
                Ok((t, RigEvent::Frame(f))) if pred(&f) => return Some(t),
                Ok((_, RigEvent::Lost(_))) | Err(_) => return None,
                Ok(_) => {}
            }
        }
    };
    if wait_for(&|f| matches!(f, FromRig::Hello(_))).is_none()
        || link.send(ToRig::Arm(protocol::Empty {})).is_err()
        || wait_for(&|f| matches!(f, FromRig::Armed(_))).is_none()
    {
        return report(
            "rig/loopback",
            f64::NAN,
            "skipped: the served rig did not arm",
        );
    }
    local.greet();
    let swing = |id: u64| {
        ToRig::Swing(protocol::SwingCommand {
            id,
            impact_p_m: 0.7,
            joint_velocity_rad_s: 1.5,
            noise_seed: Some(id),
        })
    };
    let reps = 41;
    let (mut total, mut compute, mut accept) = (Vec::new(), Vec::new(), Vec::new());
    for id in 1..=reps as u64 {
        let t = Instant::now();
        local.handle(&swing(id), &mut |f| drop(f), &mut |_| sim::Pace::Elapsed);
        compute.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        if link.send(swing(id)).is_err() {
            return report("rig/loopback", f64::NAN, "skipped: send failed");
        }
        let Some(a) = wait_for(&|f| matches!(f, FromRig::Accepted(a) if a.id == id)) else {
            return report("rig/loopback", f64::NAN, "skipped: no accepted");
        };
        let Some(r) = wait_for(&|f| matches!(f, FromRig::Result(r) if r.id == id)) else {
            return report("rig/loopback", f64::NAN, "skipped: no result");
        };
        accept.push((a - t).as_secs_f64());
        total.push((r - t).as_secs_f64());
    }
    let (tm, cm) = (median(total), median(compute));
    report(
        &format!("rig/loopback_swing_round_trip_{form}"),
        tm - cm,
        &format!(
            "median of {reps}: send → result {:.3} ms minus the rig's own computation {:.3} ms \
             (send → accepted {:.3} ms); zero cycle time, speed ∞, samples streamed as {form}",
            tm * 1e3,
            cm * 1e3,
            median(accept) * 1e3
        ),
    );
    let mut stops = Vec::new();
    for _ in 0..reps {
        let t = Instant::now();
        if link
            .send(ToRig::Stop(protocol::StopCommand { id: None }))
            .is_err()
        {
            break;
        }
        match wait_for(&|f| matches!(f, FromRig::Stopped(_))) {
            Some(s) => stops.push((s - t).as_secs_f64()),
            None => break,
        }
    }
    if !stops.is_empty() {
        let k = stops.len();
        report(
            &format!("rig/loopback_stop_round_trip_{form}"),
            median(stops),
            &format!("median of {k}: `stop` sent → `stopped` received, idle rig"),
        );
    }
    link.close();
}
