//! The simulated rig: our models behind the rig protocol, with a modelled clock.
//!
//! - **Hitter**: the bat profile's modal model ([`crate::bat::Rig`]): the impact at `impact_p_m`
//!   with the commanded joint velocity, sampled the way the robot's sensors record it (rate,
//!   anti-aliasing, noise drawn from the command's `noise_seed`), and the ball's exit speed as
//!   the "motion capture" measurement.
//! - **Pitcher**: the arm of the pitcher profile driven by the commanded piecewise-constant torque,
//!   integrated with classical RK4 at [`PITCH_SUBSTEPS`] sub-steps per torque step (the
//!   independent re-simulation the Table 2 tests use): the "real arm" is the continuous-time
//!   model, so what it measures differs from the optimiser's Heun plan (22) by the discretisation
//!   error, as a real arm's would by its tracking error. Sampled once per torque step; the release
//!   is the first admissible crossing of x = x_r (27) with linear interpolation inside the
//!   sub-step; the distance by (7) from the release state.
//! - **Clock** (`time_s` of every reply): starts at 0 and advances only by the modelled duration
//!   of each motion: a swing takes [`SimTiming::swing_duration_s`] with the impact at its middle;
//!   a throw lasts its torque profile, or until the ball lands if that is later. The session's
//!   time axis is this clock, so a review timeline reads like the real session, hits never
//!   overlap, and the same script gives the same times in process and behind `rig serve`.
//! - **Pacing**: [`SimRig::handle`] calls a pacer for every stretch of modelled time. In process
//!   it returns at once; the server sleeps (scaled by `--speed`) and reports a `stop` that
//!   arrived meanwhile, after which the motion halts where it is.

use super::protocol::{
    self, Accepted, ErrorCode, ErrorFrame, FromRig, MotionResult, RigHello, RigKind, RigLimits,
    SamplesChunk, Stamp, Stopped, SwingCommand, SwingResult, ThrowCommand, ThrowResult, ToRig,
    channels,
};
use crate::bat::{BatProfile, SensorSettings};
use crate::pitch::PitcherProfile;
use crate::pitch::model::{Model, NX, State};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::sync::Arc;

/// RK4 sub-steps per torque step of a simulated throw: the independent re-simulation of
/// tests/pitch_table.rs, which agrees with the Heun plan to 0.03 % in distance.
pub const PITCH_SUBSTEPS: usize = 8;

/// Default duration of one simulated swing cycle (approach, swing through the ball, return), s.
/// The hitting paper gives no cycle time; a few seconds is the pace of a lab's swing-and-reset
/// cycle, and the profile's `[rig] swing_duration_s` overrides it.
pub const DEFAULT_SWING_DURATION_S: f64 = 3.0;

/// The simulated pitcher tolerates motor speeds up to this, rad/s: above the largest Q_max of the
/// pitching paper's Table 2 (9 rad/s), so every row of the table can be thrown.
pub const SIM_MOTOR_SPEED_LIMIT_RAD_S: f64 = 10.0;

/// Accepted torque steps of the simulated pitcher, s: RK4 at 8 sub-steps stays far more accurate
/// than the plan for steps up to 50 ms; below 0.1 ms the sample arrays grow past any use.
pub const SIM_DT_RANGE_S: [f64; 2] = [1e-4, 0.05];

/// Heartbeat period the simulated rig declares (and sends when served), s.
pub const SIM_HEARTBEAT_PERIOD_S: f64 = 0.5;

/// Length of one streamed `samples` preview chunk, s of rig time.
pub const STREAM_CHUNK_S: f64 = 0.05;

/// Modelled durations of the simulated rig.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimTiming {
    pub swing_duration_s: f64,
}

impl SimTiming {
    /// The profile's `[rig]` settings (range-checked when the profile was read).
    pub fn of(profile: &BatProfile) -> Self {
        Self {
            swing_duration_s: profile.rig.swing_duration_s,
        }
    }
}

impl Default for SimTiming {
    fn default() -> Self {
        Self {
            swing_duration_s: DEFAULT_SWING_DURATION_S,
        }
    }
}

/// What a pacer says about a stretch of modelled time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pace {
    /// The time passed.
    Elapsed,
    /// A `stop` arrived after this many seconds of the stretch (rig time).
    Stopped(f64),
}

enum Model_ {
    Hitter {
        bat: Box<crate::bat::Rig>,
        sensor: SensorSettings,
        range_p_m: [f64; 2],
    },
    Pitcher {
        profile: Arc<PitcherProfile>,
        model: Box<Model>,
        x0: State,
    },
}

/// The simulated rig. See the module docs.
pub struct SimRig {
    name: String,
    model: Model_,
    timing: SimTiming,
    clock_s: f64,
    greeted: bool,
    armed: bool,
    /// Stream `samples` preview chunks during motions (the server does; in process there is
    /// nobody to show them to before the result).
    pub stream_samples: bool,
}

impl SimRig {
    /// A hitter rig for a bat profile (builds the modal model: analytic or FE per the profile).
    pub fn hitter(profile: &BatProfile, timing: SimTiming) -> Result<Self, String> {
        let bat = crate::bat::Rig::new(profile).map_err(|e| e.to_string())?;
        Ok(Self::hitter_from(bat, profile, timing))
    }

    /// A hitter rig from an already-built modal model (the engine builds one for its features).
    pub fn hitter_from(bat: crate::bat::Rig, profile: &BatProfile, timing: SimTiming) -> Self {
        let range_p_m = [
            profile.range_start_m,
            profile.range_start_m + profile.range_length_m,
        ];
        Self {
            name: format!("sim {}", profile.name),
            model: Model_::Hitter {
                bat: Box::new(bat),
                sensor: profile.sensor.clone(),
                range_p_m,
            },
            timing,
            clock_s: 0.0,
            greeted: false,
            armed: false,
            stream_samples: false,
        }
    }

    /// A pitcher rig for a pitcher profile.
    pub fn pitcher(profile: Arc<PitcherProfile>) -> Self {
        let model = Model::new(&profile.arm);
        let i = &profile.initial;
        Self {
            name: format!("sim {}", profile.name),
            model: Model_::Pitcher {
                x0: [i.qm_rad, i.q1_rad, i.q2_rad, 0.0, 0.0, 0.0],
                model: Box::new(model),
                profile,
            },
            timing: SimTiming::default(),
            clock_s: 0.0,
            greeted: false,
            armed: false,
            stream_samples: false,
        }
    }

    pub fn kind(&self) -> RigKind {
        match self.model {
            Model_::Hitter { .. } => RigKind::Hitter,
            Model_::Pitcher { .. } => RigKind::Pitcher,
        }
    }

    /// The rig's clock, s.
    pub fn clock_s(&self) -> f64 {
        self.clock_s
    }

    /// The in-process rig follows the console's `set rate/noise/angle_noise` (a served rig keeps
    /// its profile's sensor).
    pub fn set_sensor(&mut self, s: SensorSettings) {
        if let Model_::Hitter { sensor, .. } = &mut self.model {
            *sensor = s;
        }
    }

    /// The rig's `hello`.
    pub fn hello(&self) -> RigHello {
        let (kind, rate, limits, measures) = match &self.model {
            Model_::Hitter {
                bat,
                sensor,
                range_p_m,
            } => (
                RigKind::Hitter,
                sensor.rate_hz,
                RigLimits {
                    impact_p_m: Some(*range_p_m),
                    // the constant-energy law never asks for more than the reference velocity
                    // scaled by √(Z(0)/Z(x)); twice the reference leaves room for any profile
                    joint_velocity_rad_s: Some(2.0 * bat.swing.reference_velocity_rad_s),
                    ..RigLimits::default()
                },
                vec![
                    channels::TORQUE_NM.to_string(),
                    channels::ANGLE_RAD.to_string(),
                    channels::BALL_SPEED_MPS.to_string(),
                ],
            ),
            Model_::Pitcher { profile, .. } => {
                let d = &profile.discretisation;
                (
                    RigKind::Pitcher,
                    1.0 / d.dt_s,
                    RigLimits {
                        torque_nm: Some(profile.limits.tau_max_nm),
                        torque_rate_nm_per_s: Some(profile.limits.tau_rate_max_nm_per_s),
                        motor_speed_rad_s: Some(SIM_MOTOR_SPEED_LIMIT_RAD_S),
                        throw_duration_s: Some(d.horizon_s),
                        dt_s: Some(SIM_DT_RANGE_S),
                        ..RigLimits::default()
                    },
                    protocol::channels::PITCHER_REQUIRED
                        .iter()
                        .chain(&[channels::DISTANCE_M])
                        .map(|s| s.to_string())
                        .collect(),
                )
            }
        };
        RigHello {
            protocol: protocol::PROTOCOL_VERSION,
            name: self.name.clone(),
            kind,
            simulated: true,
            sensor_rate_hz: rate,
            limits,
            measures,
            time_s: self.clock_s,
            heartbeat_period_s: SIM_HEARTBEAT_PERIOD_S,
        }
    }

    /// Greeted and armed without the exchange (in process: the engine's own rig, studies).
    pub fn greet(&mut self) -> RigHello {
        self.greeted = true;
        self.armed = true;
        self.hello()
    }

    /// Carries out one console message; replies go to `out`. `pace` is called for every stretch
    /// of modelled time of a motion (see the module docs).
    pub fn handle(
        &mut self,
        msg: &ToRig,
        out: &mut dyn FnMut(FromRig),
        pace: &mut dyn FnMut(f64) -> Pace,
    ) {
        let error = |id: Option<u64>, code: ErrorCode, text: String| {
            FromRig::Error(ErrorFrame { id, code, text })
        };
        if let Err(e) = msg.check() {
            out(error(
                motion_id(msg),
                ErrorCode::BadMessage,
                format!("`{}`: {e}", msg.type_name()),
            ));
            return;
        }
        match msg {
            ToRig::Hello(h) => {
                if h.protocol != protocol::PROTOCOL_VERSION {
                    out(error(
                        None,
                        ErrorCode::Version,
                        format!(
                            "this rig speaks protocol version {}, the console {}",
                            protocol::PROTOCOL_VERSION,
                            h.protocol
                        ),
                    ));
                    return;
                }
                self.greeted = true;
                out(FromRig::Hello(self.hello()));
            }
            _ if !self.greeted => out(error(
                motion_id(msg),
                ErrorCode::NotReady,
                format!("`{}` before `hello`", msg.type_name()),
            )),
            ToRig::Arm(_) => {
                self.armed = true;
                out(FromRig::Armed(Stamp {
                    time_s: self.clock_s,
                }));
            }
            ToRig::Disarm(_) => {
                self.armed = false;
                out(FromRig::Disarmed(Stamp {
                    time_s: self.clock_s,
                }));
            }
            ToRig::Stop(s) => out(FromRig::Stopped(Stopped {
                id: s.id,
                time_s: self.clock_s,
            })),
            // a console's heartbeat or its report of a line it refused: nothing to answer
            ToRig::Heartbeat(_) | ToRig::Error(_) => {}
            ToRig::Swing(_) | ToRig::Throw(_) if !self.armed => {
                out(error(
                    motion_id(msg),
                    ErrorCode::NotArmed,
                    "the rig is disarmed: send `arm` first".into(),
                ));
            }
            ToRig::Swing(s) => {
                if let Err(e) = protocol::check_swing(&self.hello(), s) {
                    out(error(Some(s.id), ErrorCode::OutOfLimits, e));
                    return;
                }
                self.swing(s, out, pace);
            }
            ToRig::Throw(t) => {
                if let Err(e) = protocol::check_throw(&self.hello(), t) {
                    out(error(Some(t.id), ErrorCode::OutOfLimits, e));
                    return;
                }
                self.throw(t, out, pace);
            }
        }
    }

    fn swing(
        &mut self,
        s: &SwingCommand,
        out: &mut dyn FnMut(FromRig),
        pace: &mut dyn FnMut(f64) -> Pace,
    ) {
        let Model_::Hitter { bat, sensor, .. } = &self.model else {
            return;
        };
        let mut rng = ChaCha8Rng::seed_from_u64(s.noise_seed.unwrap_or(s.id));
        let (signals, modal) =
            bat.sample_hit(s.impact_p_m, s.joint_velocity_rad_s, sensor, &mut rng);
        let start = self.clock_s;
        let rate = signals.rate_hz;
        let n = signals.torque_nm.len();
        let window_s = n as f64 / rate;
        // the impact at the middle of the cycle; a cycle too short for the record is stretched
        let duration = self
            .timing
            .swing_duration_s
            .max(2.0 * (window_s + signals.t0_s.abs()));
        let impact = start + 0.5 * duration;
        let t0 = impact + signals.t0_s;
        out(FromRig::Accepted(Accepted {
            id: s.id,
            time_s: start,
            duration_s: duration,
        }));
        // modelled time: up to the first sample, the samples (streamed), the rest of the cycle
        let mut elapsed = 0.0;
        let mut step = |secs: f64, elapsed: &mut f64| -> bool {
            match pace(secs) {
                Pace::Elapsed => {
                    *elapsed += secs;
                    true
                }
                Pace::Stopped(after) => {
                    *elapsed += after.clamp(0.0, secs);
                    false
                }
            }
        };
        let mut go = step(t0 - start, &mut elapsed);
        let per_chunk = ((STREAM_CHUNK_S * rate).round() as usize).max(1);
        let mut i = 0;
        while go && i < n {
            let j = (i + per_chunk).min(n);
            go = step((j - i) as f64 / rate, &mut elapsed);
            if go && self.stream_samples {
                let mut ch = BTreeMap::new();
                ch.insert(
                    channels::TORQUE_NM.to_string(),
                    signals.torque_nm[i..j].to_vec(),
                );
                ch.insert(
                    channels::ANGLE_RAD.to_string(),
                    signals.angle_rad[i..j].to_vec(),
                );
                out(FromRig::Samples(SamplesChunk {
                    id: s.id,
                    t0_s: t0 + i as f64 / rate,
                    rate_hz: rate,
                    channels: ch,
                }));
            }
            i = j;
        }
        if go {
            go = step(duration - (t0 - start) - window_s, &mut elapsed);
        }
        if !go {
            self.clock_s = start + elapsed;
            out(FromRig::Stopped(Stopped {
                id: Some(s.id),
                time_s: self.clock_s,
            }));
            return;
        }
        self.clock_s = start + duration;
        out(FromRig::Result(MotionResult {
            id: s.id,
            time_s: self.clock_s,
            swing: Some(SwingResult {
                t0_s: t0,
                rate_hz: rate,
                impact_time_s: impact,
                torque_nm: signals.torque_nm,
                angle_rad: signals.angle_rad,
                ball_speed_mps: Some(modal.ball_speed_mps),
            }),
            throw: None,
        }));
    }

    fn throw(
        &mut self,
        t: &ThrowCommand,
        out: &mut dyn FnMut(FromRig),
        pace: &mut dyn FnMut(f64) -> Pace,
    ) {
        let Model_::Pitcher { model, x0, .. } = &self.model else {
            return;
        };
        let run = simulate_throw(model, x0, &t.torque_nm, t.dt_s, t.release_x_m);
        let start = self.clock_s;
        let profile_s = t.dt_s * t.torque_nm.len() as f64;
        let duration = match run.landing_s {
            Some(l) => profile_s.max(l),
            None => profile_s,
        };
        out(FromRig::Accepted(Accepted {
            id: t.id,
            time_s: start,
            duration_s: duration,
        }));
        let rate = 1.0 / t.dt_s;
        let n = run.samples.len();
        let per_chunk = ((STREAM_CHUNK_S * rate).round() as usize).max(1);
        let mut elapsed = 0.0;
        let mut i = 0;
        let mut stopped = false;
        while i < n {
            let j = (i + per_chunk).min(n);
            let secs = (j - i) as f64 / rate;
            if let Pace::Stopped(after) = pace(secs) {
                elapsed += after.clamp(0.0, secs);
                stopped = true;
                break;
            }
            elapsed += secs;
            if self.stream_samples {
                out(FromRig::Samples(SamplesChunk {
                    id: t.id,
                    t0_s: start + i as f64 / rate,
                    rate_hz: rate,
                    channels: throw_channels(&run, &t.torque_nm, i, j),
                }));
            }
            i = j;
        }
        if !stopped && duration > elapsed {
            if let Pace::Stopped(after) = pace(duration - elapsed) {
                elapsed += after.clamp(0.0, duration - elapsed);
                stopped = true;
            } else {
                elapsed = duration;
            }
        }
        if stopped {
            self.clock_s = start + elapsed;
            out(FromRig::Stopped(Stopped {
                id: Some(t.id),
                time_s: self.clock_s,
            }));
            return;
        }
        self.clock_s = start + duration;
        let col = |f: fn(&State) -> f64| run.samples.iter().map(f).collect::<Vec<f64>>();
        out(FromRig::Result(MotionResult {
            id: t.id,
            time_s: self.clock_s,
            swing: None,
            throw: Some(ThrowResult {
                t0_s: start,
                rate_hz: rate,
                torque_nm: t.torque_nm[..n].to_vec(),
                motor_angle_rad: col(|s| s[0]),
                motor_speed_rad_s: col(|s| s[3]),
                link1_angle_rad: col(|s| s[1]),
                link2_angle_rad: col(|s| s[2]),
                link1_rate_rad_s: col(|s| s[4]),
                link2_rate_rad_s: col(|s| s[5]),
                release_time_s: run.release_s.map(|r| start + r),
                distance_m: run.distance_m,
            }),
        }));
    }
}

fn throw_channels(
    run: &ThrowRun,
    torque: &[f64],
    i: usize,
    j: usize,
) -> BTreeMap<String, Vec<f64>> {
    let mut ch = BTreeMap::new();
    let col = |k: usize| run.samples[i..j].iter().map(|s| s[k]).collect::<Vec<f64>>();
    ch.insert(
        channels::APPLIED_TORQUE_NM.to_string(),
        torque[i..j].to_vec(),
    );
    ch.insert(channels::MOTOR_ANGLE_RAD.to_string(), col(0));
    ch.insert(channels::LINK1_ANGLE_RAD.to_string(), col(1));
    ch.insert(channels::LINK2_ANGLE_RAD.to_string(), col(2));
    ch.insert(channels::MOTOR_SPEED_RAD_S.to_string(), col(3));
    ch.insert(channels::LINK1_RATE_RAD_S.to_string(), col(4));
    ch.insert(channels::LINK2_RATE_RAD_S.to_string(), col(5));
    ch
}

fn motion_id(msg: &ToRig) -> Option<u64> {
    match msg {
        ToRig::Swing(s) => Some(s.id),
        ToRig::Throw(t) => Some(t.id),
        ToRig::Stop(s) => s.id,
        _ => None,
    }
}

/// A simulated throw: the state at the start of every torque step, the release and the landing.
pub struct ThrowRun {
    /// State [qm, q1, q2, q̇m, q̇1, q̇2] at t_k = k·dt, one per torque step.
    pub samples: Vec<State>,
    /// Release time from the start of the throw, s.
    pub release_s: Option<f64>,
    /// Throw distance (7), m.
    pub distance_m: Option<f64>,
    /// Landing time from the start of the throw, s.
    pub landing_s: Option<f64>,
}

/// RK4 at [`PITCH_SUBSTEPS`] sub-steps per torque step from `x0`; the release at the first
/// admissible crossing of x = x_r (27: moving toward −x, the ball rising), linearly interpolated
/// inside the sub-step (as (28) does inside a step); the distance and flight time by (4)–(7).
pub fn simulate_throw(model: &Model, x0: &State, torque: &[f64], dt: f64, x_r: f64) -> ThrowRun {
    let h = dt / PITCH_SUBSTEPS as f64;
    let rk4 = |th: &State, tau: f64| {
        let add = |a: &State, k: &State, f: f64| {
            let mut o = *a;
            for i in 0..NX {
                o[i] += f * k[i];
            }
            o
        };
        let k1 = model.rhs(th, tau);
        let k2 = model.rhs(&add(th, &k1, h / 2.0), tau);
        let k3 = model.rhs(&add(th, &k2, h / 2.0), tau);
        let k4 = model.rhs(&add(th, &k3, h), tau);
        let mut o = *th;
        for i in 0..NX {
            o[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        o
    };
    let mut th = *x0;
    let mut samples = Vec::with_capacity(torque.len());
    let mut release: Option<(f64, State)> = None;
    for (k, &tau) in torque.iter().enumerate() {
        samples.push(th);
        for sub in 0..PITCH_SUBSTEPS {
            let next = rk4(&th, tau);
            if release.is_none() {
                let p0 = model.ball_position(&th);
                let p1 = model.ball_position(&next);
                if crate::pitch::integrate::crosses(x_r, p0, p1) {
                    let b = (x_r - p0.0) / (p1.0 - p0.0);
                    let mut r = th;
                    for i in 0..NX {
                        r[i] = (1.0 - b) * th[i] + b * next[i];
                    }
                    release = Some(((k * PITCH_SUBSTEPS + sub) as f64 * h + b * h, r));
                }
            }
            th = next;
        }
    }
    let (release_s, distance_m, landing_s) = match release {
        Some((t_r, r)) => match model.landing(x_r, &r) {
            Some((j, _)) => {
                // flight time (4) from the release state: (ẏ + √(ẏ² + 2 g y)) / g
                let (_, y) = model.ball_position(&r);
                let (_, yd) = model.ball_velocity(&r);
                let flight = (yd + (yd * yd + 2.0 * model.g * y).max(0.0).sqrt()) / model.g;
                (Some(t_r), Some(-j), Some(t_r + flight))
            }
            None => (Some(t_r), None, None),
        },
        None => (None, None, None),
    };
    ThrowRun {
        samples,
        release_s,
        distance_m,
        landing_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::protocol::{ConsoleHello, Empty};

    fn greet(rig: &mut SimRig) -> Vec<FromRig> {
        let mut got = Vec::new();
        for m in [
            ToRig::Hello(ConsoleHello {
                protocol: protocol::PROTOCOL_VERSION,
                client: "test".into(),
                token: None,
            }),
            ToRig::Arm(Empty {}),
        ] {
            rig.handle(&m, &mut |f| got.push(f), &mut |_| Pace::Elapsed);
        }
        got
    }

    #[test]
    fn the_swing_cycle_is_the_profiles_rig_key_checked_where_it_is_read() {
        let path = crate::profile::resolve("wood-rod", "bats");
        let text = std::fs::read_to_string(&path).unwrap();
        let profile = BatProfile::load(&path).unwrap();
        assert_eq!(
            SimTiming::of(&profile).swing_duration_s,
            DEFAULT_SWING_DURATION_S
        );
        let with = |v: &str| {
            BatProfile::from_toml(&format!("{text}\n[rig]\nswing_duration_s = {v}\n"), &path)
        };
        let p = with("7.5").unwrap();
        let mut rig = SimRig::hitter(&p, SimTiming::of(&p)).unwrap();
        greet(&mut rig);
        let mut got = Vec::new();
        rig.handle(
            &ToRig::Swing(SwingCommand {
                id: 1,
                impact_p_m: 0.6,
                joint_velocity_rad_s: 1.5,
                noise_seed: Some(9),
            }),
            &mut |f| got.push(f),
            &mut |_| Pace::Elapsed,
        );
        assert!(matches!(&got[0], FromRig::Accepted(a) if a.duration_s == 7.5));
        assert!(matches!(got.last(), Some(FromRig::Result(r)) if r.time_s == 7.5));
        // out of range: file, line, key, value and the range with its unit
        let line = text.lines().count() + 3;
        // (at most the protocol's longest motion: a served rig must not announce more)
        for bad in ["0.01", "121", "1e4", "nan"] {
            let e = with(bad).unwrap_err().to_string();
            assert!(
                e.contains(&format!("wood-rod.toml:{line}:"))
                    && e.contains("rig.swing_duration_s")
                    && e.contains("≤ 120 s"),
                "{e}"
            );
        }
    }

    #[test]
    fn a_swing_takes_its_modelled_time_and_samples_sit_inside_it() {
        let profile = BatProfile::load(&crate::profile::resolve("wood-rod", "bats")).unwrap();
        let mut rig = SimRig::hitter(&profile, SimTiming::default()).unwrap();
        let hello = greet(&mut rig);
        assert!(matches!(&hello[0], FromRig::Hello(h) if h.kind == RigKind::Hitter));
        assert!(FromRig::Hello(rig.hello()).check().is_ok());
        let mut got = Vec::new();
        for id in 1..=2 {
            rig.handle(
                &ToRig::Swing(SwingCommand {
                    id,
                    impact_p_m: 0.6,
                    joint_velocity_rad_s: 1.5,
                    noise_seed: Some(9),
                }),
                &mut |f| got.push(f),
                &mut |_| Pace::Elapsed,
            );
        }
        let results: Vec<&MotionResult> = got
            .iter()
            .filter_map(|f| match f {
                FromRig::Result(r) => Some(r),
                _ => None,
            })
            .collect();
        assert_eq!(results.len(), 2);
        for (k, r) in results.iter().enumerate() {
            let s = r.swing.as_ref().unwrap();
            let start = k as f64 * DEFAULT_SWING_DURATION_S;
            assert!((r.time_s - start - DEFAULT_SWING_DURATION_S).abs() < 1e-9);
            assert!((s.impact_time_s - start - 1.5).abs() < 1e-9);
            let last = s.t0_s + (s.torque_nm.len() - 1) as f64 / s.rate_hz;
            assert!(s.t0_s > start && last < r.time_s, "{} {last}", s.t0_s);
        }
        // the same seed, the same samples
        let (a, b) = (
            results[0].swing.as_ref().unwrap(),
            results[1].swing.as_ref().unwrap(),
        );
        assert_eq!(a.torque_nm, b.torque_nm);
    }

    #[test]
    fn a_stop_halts_the_swing_where_it_is() {
        let profile = BatProfile::load(&crate::profile::resolve("wood-rod", "bats")).unwrap();
        let mut rig = SimRig::hitter(&profile, SimTiming::default()).unwrap();
        greet(&mut rig);
        let mut got = Vec::new();
        let mut calls = 0;
        rig.handle(
            &ToRig::Swing(SwingCommand {
                id: 4,
                impact_p_m: 0.6,
                joint_velocity_rad_s: 1.5,
                noise_seed: None,
            }),
            &mut |f| got.push(f),
            &mut |s| {
                calls += 1;
                if calls == 2 {
                    Pace::Stopped(s / 2.0)
                } else {
                    Pace::Elapsed
                }
            },
        );
        assert!(matches!(got.last(), Some(FromRig::Stopped(s)) if s.id == Some(4)));
        assert!(!got.iter().any(|f| matches!(f, FromRig::Result(_))));
        assert!(rig.clock_s() > 0.0 && rig.clock_s() < DEFAULT_SWING_DURATION_S);
    }

    #[test]
    fn limits_and_arming_are_enforced_by_the_rig_too() {
        let profile = BatProfile::load(&crate::profile::resolve("wood-rod", "bats")).unwrap();
        let mut rig = SimRig::hitter(&profile, SimTiming::default()).unwrap();
        let swing = |p| {
            ToRig::Swing(SwingCommand {
                id: 1,
                impact_p_m: p,
                joint_velocity_rad_s: 1.0,
                noise_seed: None,
            })
        };
        let code = |rig: &mut SimRig, m: &ToRig| {
            let mut got = Vec::new();
            rig.handle(m, &mut |f| got.push(f), &mut |_| Pace::Elapsed);
            match got.first() {
                Some(FromRig::Error(e)) => Some(e.code),
                _ => None,
            }
        };
        assert_eq!(code(&mut rig, &swing(0.6)), Some(ErrorCode::NotReady));
        rig.handle(
            &ToRig::Hello(ConsoleHello {
                protocol: protocol::PROTOCOL_VERSION,
                client: "t".into(),
                token: None,
            }),
            &mut |_| {},
            &mut |_| Pace::Elapsed,
        );
        assert_eq!(code(&mut rig, &swing(0.6)), Some(ErrorCode::NotArmed));
        rig.handle(&ToRig::Arm(Empty {}), &mut |_| {}, &mut |_| Pace::Elapsed);
        assert_eq!(code(&mut rig, &swing(5.0)), Some(ErrorCode::OutOfLimits));
        assert_eq!(
            code(&mut rig, &swing(f64::NAN)),
            Some(ErrorCode::BadMessage)
        );
        assert_eq!(code(&mut rig, &swing(0.6)), None);
    }
}
