//! A synthetic session (random but seeded values on every topic), for the recording tests and
//! the open-time benchmark. It exercises the recording layer only: the numbers are not physics.

use super::{Compression, RecordError, RecordOptions, Recorder};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::path::Path;

/// What to write.
#[derive(Clone, Debug)]
pub struct Spec {
    /// Hitter hits (each: `/command`, `/hitter/hit`, `/hitter/signal`, `/hitter/spectrum`,
    /// `/hitter/fit`, then a flush).
    pub hits: usize,
    /// Pitcher iterations (each `/pitcher/iterate` + flush), then one trajectory and margins.
    /// 0: no pitcher part.
    pub iterations: usize,
    /// Samples per signal array. 500 = 0.5 s at the paper's 1 kHz sensor rate (Sec. IV-A).
    pub signal_len: usize,
    /// Trajectory samples.
    pub trajectory_len: usize,
    pub seed: u64,
    /// Flush (close the chunk) after every hit / iteration, as the session engine does.
    pub flush_each: bool,
    /// Finish the file. `false` leaves it as a killed writer would after its last flush.
    pub finish: bool,
    /// Chunk compression (the recorder's default: zstd).
    pub compression: Compression,
    /// Attach the bat profile (`application/toml`) after the first `/session`, as the
    /// session recorder does.
    pub attach_profile: bool,
}

impl Default for Spec {
    fn default() -> Self {
        Self {
            hits: 12,
            iterations: 5,
            signal_len: 500,
            trajectory_len: 200,
            seed: 7,
            flush_each: true,
            finish: true,
            compression: Compression::default(),
            attach_profile: true,
        }
    }
}

/// A bat profile text with characters that must survive the round trip.
pub const BAT_PROFILE_TEXT: &str = "# synthetic \"bat\" — ünïcode, tabs\t and a | pipe\nname = \"wood-rod\"\n\n[range]\nstart_m = 0.5\nlength_m = 0.3\n";
/// A pitcher profile text.
pub const PITCHER_PROFILE_TEXT: &str =
    "name = \"dlr-pitcher\"\n[limits]\ntau_max_nm = 180.0\nqm_dot_max_rad_s = 5.0\n";

/// What was written, for the tests to compare with.
#[derive(Clone, Debug, Default)]
pub struct Written {
    pub messages: u64,
    pub per_topic: BTreeMap<String, u64>,
    /// Every message as written, in order: (topic, log_time_ns, value).
    pub log: Vec<(String, u64, Value)>,
    /// File length after the last flush (before `finish`).
    pub flushed_len: u64,
}

struct W<'a> {
    rec: &'a mut Recorder,
    out: Written,
    keep_log: bool,
}

impl W<'_> {
    fn put(&mut self, topic: &str, t: u64, v: Value) -> Result<(), RecordError> {
        self.rec.write(topic, t, &v)?;
        self.out.messages += 1;
        *self.out.per_topic.entry(topic.to_string()).or_insert(0) += 1;
        if self.keep_log {
            self.out.log.push((topic.to_string(), t, v));
        }
        Ok(())
    }
}

fn session(kind: &str, name: &str, text: &str, seed: u64) -> Value {
    json!({
        "tool_version": env!("CARGO_PKG_VERSION"),
        "schema_version": super::SCHEMA_VERSION,
        "seed": seed,
        "profile_name": name,
        "profile_kind": kind,
        "profile_text": text,
    })
}

/// Writes the synthetic session to `path`. The in-memory log of values is kept only for
/// sessions up to 1000 hits (the benchmark's 10 000 would hold the whole file in memory).
pub fn write_session(path: &Path, spec: &Spec) -> Result<Written, RecordError> {
    let mut rec = Recorder::create_with(
        path,
        &RecordOptions {
            overwrite: false,
            compression: spec.compression,
        },
    )?;
    let written = write_into(&mut rec, spec)?;
    if spec.finish {
        rec.finish()?;
    } else {
        // A killed writer: no summary. Forget the recorder so Drop does not finish the file
        // (the BufWriter was flushed by the last `flush()`).
        std::mem::forget(rec);
    }
    Ok(written)
}

/// Writes the session's messages into an open recorder (no finish).
pub fn write_into(rec: &mut Recorder, spec: &Spec) -> Result<Written, RecordError> {
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let mut w = W {
        rec,
        out: Written::default(),
        keep_log: spec.hits <= 1000,
    };
    let ms = 1_000_000u64;
    let mut t = 0u64;
    w.put(
        "/session",
        t,
        session("bat", "wood-rod", BAT_PROFILE_TEXT, spec.seed),
    )?;
    if spec.attach_profile {
        w.rec.attach(
            "wood-rod.toml",
            "application/toml",
            BAT_PROFILE_TEXT.as_bytes(),
        )?;
    }
    for swing in 1..=spec.hits {
        t += 1500 * ms;
        let x: f64 = rng.random_range(0.0..0.3);
        let p = 0.5 + x;
        let coeffs: Vec<f64> = (0..4).map(|_| rng.random_range(-2.0..2.0)).collect();
        w.put(
            "/command",
            t,
            json!({"line": format!("hit x={x}"), "source": "script"}),
        )?;
        let torque: Vec<f64> = (0..spec.signal_len)
            .map(|_| rng.random_range(-5.0..5.0))
            .collect();
        let angle: Vec<f64> = (0..spec.signal_len)
            .map(|i| 1e-3 * i as f64 + rng.random_range(-1e-4..1e-4))
            .collect();
        w.put(
            "/hitter/hit",
            t + ms,
            json!({
                "swing": swing, "x_m": x, "p_m": p,
                "joint_velocity_rad_s": rng.random_range(1.0..2.0),
                "jerk": rng.random_range(0.0..1e4), "jerk_normalised": rng.random_range(0.0..1.0),
                "tau_ratio": rng.random_range(0.0..1.0), "tau_total": rng.random_range(0.0..50.0),
                "cost": rng.random_range(-1.0..1.0), "ball_speed_mps": rng.random_range(10.0..40.0),
                "bat_speed_mps": rng.random_range(5.0..30.0), "coefficients": coeffs,
                "x_min_m": x * 0.9, "p_min_m": 0.5 + x * 0.9,
            }),
        )?;
        w.put(
            "/hitter/signal",
            t + ms,
            json!({"swing": swing, "rate_hz": 1000.0, "t0_s": -0.1, "torque_nm": torque, "angle_rad": angle}),
        )?;
        let nbins = spec.signal_len / 2 + 1;
        let freq: Vec<f64> = (0..nbins)
            .map(|i| i as f64 * 1000.0 / spec.signal_len.max(1) as f64)
            .collect();
        let power: Vec<f64> = (0..nbins).map(|_| rng.random_range(0.0..1.0)).collect();
        w.put(
            "/hitter/spectrum",
            t + ms,
            json!({"swing": swing, "freq_hz": freq, "power": power,
                   "modal_frequencies_hz": [95.2, 380.1, 851.0], "cutoff_hz": 200.0}),
        )?;
        w.put(
            "/hitter/fit",
            t + 2 * ms,
            json!({"after_swing": swing, "coefficients": coeffs, "x_min_m": x * 0.9,
                   "p_min_m": 0.5 + x * 0.9, "next_x_m": x * 0.8}),
        )?;
        if spec.flush_each {
            w.rec.flush()?;
        }
    }
    if spec.iterations > 0 {
        t += 1000 * ms;
        w.put(
            "/session",
            t,
            session("pitcher", "dlr-pitcher", PITCHER_PROFILE_TEXT, spec.seed),
        )?;
        w.put("/command", t, json!({"line": "solve", "source": "script"}))?;
        for it in 1..=spec.iterations {
            t += 10 * ms;
            w.put(
                "/pitcher/iterate",
                t,
                json!({"iteration": it, "objective": -(it as f64), "distance_m": 15.0 + it as f64 * 0.5,
                       "constraint_violation": 1.0 / it as f64, "step_size": 0.5}),
            )?;
            if spec.flush_each {
                w.rec.flush()?;
            }
        }
        let n = spec.trajectory_len;
        let arr = |rng: &mut ChaCha8Rng| -> Vec<f64> {
            (0..n).map(|_| rng.random_range(-10.0..10.0)).collect()
        };
        let ts: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
        let distance = 15.0 + spec.iterations as f64 * 0.5;
        let traj = json!({
            "t_s": ts, "tau": arr(&mut rng), "qm_dot": arr(&mut rng), "power": arr(&mut rng),
            "q1": arr(&mut rng), "q2": arr(&mut rng), "qm": arr(&mut rng),
            "ball_x_m": arr(&mut rng), "ball_y_m": arr(&mut rng),
            "distance_m": distance, "t_r_s": 0.2, "x_r_m": 1.1,
            "release_speed_mps": 14.2, "release_angle_deg": 41.0,
        });
        w.put("/pitcher/trajectory", t + ms, traj)?;
        w.put(
            "/pitcher/margins",
            t + ms,
            json!({"margins": [
                {"name": "tau", "limit": 180.0, "peak": 179.5, "margin": 0.5, "worst_time_s": 0.12},
                {"name": "qm_dot", "limit": 5.0, "peak": 5.0, "margin": 0.0, "worst_time_s": 0.19},
            ]}),
        )?;
        w.put(
            "/event",
            t + 2 * ms,
            json!({"kind": "info", "text": "converged, \"quoted\", comma"}),
        )?;
        if spec.flush_each {
            w.rec.flush()?;
        }
    }
    w.out.flushed_len = std::fs::metadata(w.rec.path())
        .map(|m| m.len())
        .unwrap_or(0);
    Ok(w.out)
}
