//! Hitter side of the engine: the simulated rig, the controller and every hit's record.

use super::command::Param;
use crate::bat::{BatProfile, Rig, SensorSettings};
use crate::hitter::{
    ControllerConfig, CostForm, Cubic, InertiaModel, Observation, StopReason, SweetSpotController,
    p_of_x,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use std::sync::Arc;

/// The rig as the shells draw it.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RigSummary {
    pub frequencies_hz: Vec<f64>,
    pub cutoff_hz: f64,
    pub bat_mass_kg: f64,
    pub bat_first_moment_kg_m: f64,
    pub bat_inertia_about_handle_kg_m2: f64,
    /// Constant input energy of every swing (eq. 32–36), J.
    pub swing_energy_j: f64,
}

/// The fit after a hit: eq. (38) and its minimum.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct FitSummary {
    /// ζ1..ζ4.
    pub coefficients: [f64; 4],
    pub x_min_m: f64,
    pub p_min_m: f64,
}

impl FitSummary {
    pub fn cubic(&self) -> Cubic {
        Cubic {
            zeta: self.coefficients,
        }
    }
}

/// One hit (issue 4 §1), with its signals and torque spectrum.
#[derive(Clone, Debug, serde::Serialize)]
pub struct HitRecord {
    pub swing: usize,
    pub x_m: f64,
    pub p_m: f64,
    pub joint_velocity_rad_s: f64,
    pub jerk: f64,
    pub jerk_normalised: f64,
    pub tau_ratio: f64,
    pub tau_total: f64,
    /// Cost with the α in force when the hit was made.
    pub cost: f64,
    /// Ball exit speed as the rig measured it (motion capture; the simulated rig's is the model's
    /// ground truth, which the controller never sees). `None` when the rig does not measure it.
    pub ball_speed_mps: Option<f64>,
    pub bat_speed_mps: f64,
    /// The fit over all hits up to and including this one.
    pub fit: Option<FitSummary>,
    /// Where the controller plans the next swing.
    pub next_x_m: f64,
    /// Cut-off in force for this hit (Hz).
    pub cutoff_hz: f64,
    /// The rig's natural frequencies (Hz), for the spectrum view.
    pub modal_frequencies_hz: Vec<f64>,
    /// Sampled torque and angle; `t0_s` is relative to the ball contact.
    pub rate_hz: f64,
    pub t0_s: f64,
    pub torque_nm: Vec<f64>,
    pub angle_rad: Vec<f64>,
    /// Torque power spectrum.
    pub spectrum_freq_hz: Vec<f64>,
    pub spectrum_power: Vec<f64>,
    /// Where the hit sits on the session's time axis (ns): the motion, the contact and the
    /// first sample (sample i is at `t0_ns + i / rate_hz`).
    pub times: MotionTimes,
    /// The rig that made the hit (its `hello` name).
    pub rig_name: String,
    /// What the rig sent for this swing, as received: its `result` and any `samples` chunks.
    #[serde(skip)]
    pub rig_result: Arc<crate::rig::protocol::MotionResult>,
    #[serde(skip)]
    pub rig_samples: Vec<Arc<crate::rig::protocol::SamplesChunk>>,
}

/// A motion on the session's time axis, ns.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct MotionTimes {
    pub start_ns: u64,
    pub end_ns: u64,
    /// The ball contact (hitter) or the release (pitcher), when there is one.
    pub event_ns: Option<u64>,
    /// The first sample.
    pub t0_ns: u64,
}

impl MotionTimes {
    /// Session time of sample `i` at `rate_hz`.
    pub fn sample_ns(&self, i: usize, rate_hz: f64) -> u64 {
        self.t0_ns
            .saturating_add((i as f64 * 1e9 / rate_hz).round() as u64)
    }
}

/// A swing the controller planned, as it goes to the rig.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlannedSwing {
    pub x_m: f64,
    pub p_m: f64,
    /// Eq. (35): the joint velocity that brings the constant input energy.
    pub joint_velocity_rad_s: f64,
    /// The rig's noise seed (simulated rigs), from the session's seeded stream.
    pub noise_seed: u64,
}

impl HitRecord {
    /// The `/hitter/hit` message (and the `--json` hit event): everything but the arrays.
    pub fn summary_json(&self) -> Value {
        let (coefficients, x_min, p_min) = match &self.fit {
            Some(f) => (json!(f.coefficients), json!(f.x_min_m), json!(f.p_min_m)),
            None => (json!([0.0, 0.0, 0.0, 0.0]), Value::Null, Value::Null),
        };
        json!({
            "swing": self.swing,
            "x_m": self.x_m,
            "p_m": self.p_m,
            "joint_velocity_rad_s": self.joint_velocity_rad_s,
            "jerk": self.jerk,
            "jerk_normalised": self.jerk_normalised,
            "tau_ratio": self.tau_ratio,
            "tau_total": self.tau_total,
            "cost": self.cost,
            "ball_speed_mps": self.ball_speed_mps,
            "bat_speed_mps": self.bat_speed_mps,
            "coefficients": coefficients,
            "x_min_m": x_min,
            "p_min_m": p_min,
            "next_x_m": self.next_x_m,
        })
    }

    pub fn human(&self) -> String {
        let est = match &self.fit {
            Some(f) => format!(", estimate p = {:.4} m", f.p_min_m),
            None => String::new(),
        };
        let ball = match self.ball_speed_mps {
            Some(v) => format!(", ball {v:.3} m/s"),
            None => String::new(),
        };
        format!(
            "swing {:>2}: x = {:.4} m (p = {:.4} m), q̇ = {:.4} rad/s, Jerk_n = {:.4}, τ_ratio = {:.4}, \
             H = {:.4}{ball}{est}, next x = {:.4} m",
            self.swing,
            self.x_m,
            self.p_m,
            self.joint_velocity_rad_s,
            self.jerk_normalised,
            self.tau_ratio,
            self.cost,
            self.next_x_m
        )
    }
}

/// Everything the hitter experiment holds. Public fields for the shells to draw; only the
/// engine changes them (shells get `&HitterState`).
pub struct HitterState {
    pub profile: Arc<BatProfile>,
    pub rig_summary: RigSummary,
    /// The simulated rig's sensor settings (the profile's, changed by `set rate/noise`).
    pub sensor: SensorSettings,
    pub inertia: InertiaModel,
    pub controller: SweetSpotController,
    pub hits: Vec<Arc<HitRecord>>,
    /// The fit after the last hit.
    pub fit: Option<FitSummary>,
    pub next_x_m: f64,
    /// Set when the stop rule fired (cleared by reset or a changed budget/tolerance).
    pub stopped: Option<StopReason>,
    pub(crate) stop_reported: bool,
    /// The bat model: modal frequencies, the cut-off, the analysis window and the mass
    /// properties the features and the constant-energy law need (the console's knowledge of the
    /// bat, whichever rig swings it).
    rig: Rig,
    rng: ChaCha8Rng,
}

pub fn stop_name(r: StopReason) -> &'static str {
    match r {
        StopReason::Converged => "converged",
        StopReason::Budget => "budget",
    }
}

/// The robot's inertia model for a profile and its rig (see `hitter::energy`). The bat helper's
/// rig puts the handle end at a fixed `swing_radius_m` from the axis (bat speed at p is
/// ω·(swing_radius_m + p)), so the handle radius does not change with x; the configuration's
/// change of inertia is the robot's own linear model.
pub fn inertia_model(profile: &BatProfile, rig: &Rig) -> InertiaModel {
    InertiaModel {
        robot_inertia_kg_m2: profile.swing.robot_inertia_kg_m2,
        robot_inertia_gradient_kg_m: profile.swing.robot_inertia_gradient_kg_m,
        handle_radius_m: profile.swing.swing_radius_m,
        handle_radius_gradient: 0.0,
        bat_mass_kg: rig.bat_mass_kg(),
        bat_first_moment_kg_m: rig.bat_first_moment_kg_m(),
        bat_inertia_about_handle_kg_m2: rig.bat_inertia_about_handle_kg_m2(),
        reference_velocity_rad_s: profile.swing.reference_velocity_rad_s,
    }
}

impl HitterState {
    pub fn new(profile: Arc<BatProfile>, seed: u64) -> Result<Self, String> {
        let rig = Rig::new(&profile).map_err(|e| e.in_file(&profile.path))?;
        Ok(Self::with_rig(profile, rig, seed))
    }

    /// Build from an already-made rig (the convergence study reuses one rig per bat).
    pub fn with_rig(profile: Arc<BatProfile>, rig: Rig, seed: u64) -> Self {
        let inertia = inertia_model(&profile, &rig);
        let controller = SweetSpotController::new(ControllerConfig {
            cost: CostForm::default(),
            range_length_m: profile.range_length_m,
            alpha: profile.controller.alpha,
            tolerance_m: profile.controller.tolerance_m,
            max_swings: profile.controller.max_swings,
        });
        let rig_summary = RigSummary {
            frequencies_hz: rig.frequencies_hz().to_vec(),
            cutoff_hz: rig.cutoff_hz(),
            bat_mass_kg: rig.bat_mass_kg(),
            bat_first_moment_kg_m: rig.bat_first_moment_kg_m(),
            bat_inertia_about_handle_kg_m2: rig.bat_inertia_about_handle_kg_m2(),
            swing_energy_j: inertia.energy_j(),
        };
        let next_x_m = controller.next_x();
        Self {
            sensor: profile.sensor.clone(),
            profile,
            rig_summary,
            inertia,
            controller,
            hits: Vec::new(),
            fit: None,
            next_x_m,
            stopped: None,
            stop_reported: false,
            rig,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    pub fn rig(&self) -> &Rig {
        &self.rig
    }

    pub(crate) fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    pub(crate) fn reset(&mut self, seed: u64) {
        self.controller.reset();
        self.hits.clear();
        self.fit = None;
        self.next_x_m = self.controller.next_x();
        self.stopped = None;
        self.stop_reported = false;
        self.reseed(seed);
    }

    /// Re-evaluate the stop rule after the budget or tolerance changed.
    pub(crate) fn refresh_stop(&mut self) {
        if self.hits.is_empty() {
            self.stopped = None;
            self.stop_reported = false;
            return;
        }
        if let Ok(plan) = self.controller.replan() {
            self.stopped = plan.stop;
            if plan.stop.is_none() {
                self.stop_reported = false;
            }
        }
    }

    pub fn summary_json(&self) -> Value {
        let f = &self.rig_summary.frequencies_hz;
        let text = format!(
            "range p = {:.3}..{:.3} m, f = [{}] Hz, cut-off {:.1} Hz, rate {} Hz, noise {} N·m, α = {}, cost {}",
            self.profile.range_start_m,
            self.profile.range_start_m + self.profile.range_length_m,
            f.iter()
                .take(4)
                .map(|x| format!("{x:.1}"))
                .collect::<Vec<_>>()
                .join(", "),
            self.rig_summary.cutoff_hz,
            self.sensor.rate_hz,
            self.sensor.torque_noise_nm,
            self.controller.config.alpha,
            self.controller.config.cost.name()
        );
        json!({
            "text": text,
            "range_start_m": self.profile.range_start_m,
            "range_length_m": self.profile.range_length_m,
            "rig": self.rig_summary,
            "alpha": self.controller.config.alpha,
            "cost_form": self.controller.config.cost.name(),
            "tolerance_m": self.controller.config.tolerance_m,
            "max_swings": self.controller.config.max_swings,
            "rate_hz": self.sensor.rate_hz,
            "torque_noise_nm": self.sensor.torque_noise_nm,
        })
    }

    /// The next swing: at `at` (a chosen x) or at the controller's plan; eq. (35) gives its
    /// joint velocity. Draws the rig's noise seed from the session's stream.
    pub(crate) fn plan(&mut self, at: Option<f64>) -> PlannedSwing {
        use rand::RngCore;
        let x = at.unwrap_or(self.next_x_m);
        PlannedSwing {
            x_m: x,
            p_m: p_of_x(self.profile.range_start_m, x),
            joint_velocity_rad_s: self.inertia.joint_velocity_at(x), // eq. (35)
            noise_seed: self.rng.next_u64() >> 11,                   // < 2^53
        }
    }

    /// What the rig measured for a planned swing becomes a hit: features (eq. 29–31) from the
    /// samples, the cost and the fit (eq. 37–38), the spectrum. The same code for every rig.
    pub(crate) fn record_result(
        &mut self,
        planned: &PlannedSwing,
        result: Arc<crate::rig::protocol::MotionResult>,
        samples: Vec<Arc<crate::rig::protocol::SamplesChunk>>,
        times: MotionTimes,
        rig_name: &str,
    ) -> Result<Arc<HitRecord>, String> {
        let Some(r) = result.swing.as_ref() else {
            return Err("the rig's result has no swing data".into());
        };
        let signals = crate::signal::SampledSignals {
            rate_hz: r.rate_hz,
            t0_s: r.t0_s - r.impact_time_s,
            torque_nm: r.torque_nm.clone(),
            angle_rad: r.angle_rad.clone(),
        };
        let feat = crate::signal::features_from_signals(
            &signals,
            self.rig.cutoff_hz(),
            self.rig.amplitude,
            self.rig.window_s,
        );
        let x = planned.x_m;
        let plan = self
            .controller
            .record(Observation {
                x_m: x,
                jerk: feat.jerk,
                tau_ratio: feat.tau_ratio,
            })
            .map_err(|e| format!("swing {}: {e}", self.hits.len() + 1))?;
        let fit = match (plan.fit, plan.x_min_m) {
            (Some(c), Some(xm)) => Some(FitSummary {
                coefficients: c.zeta,
                x_min_m: xm,
                p_min_m: p_of_x(self.profile.range_start_m, xm),
            }),
            _ => None,
        };
        let spectrum = crate::signal::power_spectrum(&signals.torque_nm, signals.rate_hz);
        let rec = Arc::new(HitRecord {
            swing: self.hits.len() + 1,
            x_m: x,
            p_m: planned.p_m,
            joint_velocity_rad_s: planned.joint_velocity_rad_s,
            jerk: feat.jerk,
            jerk_normalised: self.controller.jerk_normalised(feat.jerk),
            tau_ratio: feat.tau_ratio,
            tau_total: feat.tau_total,
            cost: plan.cost,
            ball_speed_mps: r.ball_speed_mps,
            bat_speed_mps: self
                .rig
                .bat_speed_mps(planned.p_m, planned.joint_velocity_rad_s),
            fit,
            next_x_m: plan.next_x_m,
            cutoff_hz: self.rig_summary.cutoff_hz,
            modal_frequencies_hz: self.rig_summary.frequencies_hz.clone(),
            rate_hz: signals.rate_hz,
            t0_s: signals.t0_s,
            torque_nm: signals.torque_nm,
            angle_rad: signals.angle_rad,
            spectrum_freq_hz: spectrum.freq_hz,
            spectrum_power: spectrum.power,
            times,
            rig_name: rig_name.to_string(),
            rig_result: result.clone(),
            rig_samples: samples,
        });
        self.hits.push(rec.clone());
        self.fit = fit;
        self.next_x_m = plan.next_x_m;
        self.stopped = plan.stop;
        Ok(rec)
    }

    /// One swing on a simulated rig in this thread, for studies and benches (no engine, no
    /// events, no time axis): the same plan, rig protocol and features as a session's swing.
    pub fn swing_on(
        &mut self,
        rig: &mut crate::rig::sim::SimRig,
        at: Option<f64>,
    ) -> Result<Arc<HitRecord>, String> {
        use crate::rig::protocol::{FromRig, SwingCommand, ToRig};
        let plan = self.plan(at);
        let mut result = None;
        let mut refused = None;
        rig.handle(
            &ToRig::Swing(SwingCommand {
                id: self.hits.len() as u64 + 1,
                impact_p_m: plan.p_m,
                joint_velocity_rad_s: plan.joint_velocity_rad_s,
                noise_seed: Some(plan.noise_seed),
            }),
            &mut |f| match f {
                FromRig::Result(r) => result = Some(r),
                FromRig::Error(e) => refused = Some(e.text),
                _ => {}
            },
            &mut |_| crate::rig::sim::Pace::Elapsed,
        );
        match (result, refused) {
            (Some(r), _) => {
                let name = rig.hello().name;
                self.record_result(
                    &plan,
                    Arc::new(r),
                    Vec::new(),
                    MotionTimes::default(),
                    &name,
                )
            }
            (None, Some(e)) => Err(format!("the simulated rig refused the swing: {e}")),
            (None, None) => Err("the simulated rig gave no result".into()),
        }
    }

    fn apply_replan(&mut self, plan: Option<crate::hitter::Plan>) {
        if let Some(plan) = plan {
            self.next_x_m = plan.next_x_m;
            self.fit = match (plan.fit, plan.x_min_m) {
                (Some(c), Some(xm)) => Some(FitSummary {
                    coefficients: c.zeta,
                    x_min_m: xm,
                    p_min_m: p_of_x(self.profile.range_start_m, xm),
                }),
                _ => None,
            };
            self.stopped = plan.stop;
        }
    }

    pub(crate) fn set_cost_form(&mut self, form: CostForm) -> Result<(), String> {
        let plan = self
            .controller
            .set_cost_form(form)
            .map_err(|e| e.to_string())?;
        self.apply_replan(plan);
        Ok(())
    }

    pub(crate) fn set_param(&mut self, p: Param, v: f64) -> Result<(), String> {
        // The physical range of the table in `command.rs`, then what needs the bat's modes.
        p.check(v)?;
        let at = |e: String| format!("set {} {}: {e}", p.name(), crate::profile::number(v));
        match p {
            Param::Alpha => {
                let plan = self.controller.set_alpha(v).map_err(|e| e.to_string())?;
                self.apply_replan(plan);
            }
            Param::Cutoff => {
                // the rules of the profile's features.cutoff_hz and of `bat sweep --cutoff-hz`
                self.rig
                    .check_cutoff_override(v, self.sensor.rate_hz)
                    .map_err(at)?;
                self.rig.set_cutoff_hz(v);
                self.rig_summary.cutoff_hz = self.rig.cutoff_hz();
            }
            Param::Rate => {
                let sensor = SensorSettings {
                    rate_hz: v,
                    ..self.sensor.clone()
                };
                self.rig.check_sensor(&sensor).map_err(at)?;
                self.sensor.rate_hz = v;
            }
            Param::Noise => self.sensor.torque_noise_nm = v,
            Param::AngleNoise => self.sensor.angle_noise_rad = v,
            Param::Tolerance => {
                self.controller.config.tolerance_m = v;
                self.refresh_stop();
            }
            Param::MaxSwings => {
                self.controller.config.max_swings = v as usize;
                self.refresh_stop();
            }
            _ => return Err(format!("`{}` is a pitcher limit", p.name())),
        }
        Ok(())
    }

    pub fn quantity(&self, name: &str) -> Option<f64> {
        let last = self.hits.last();
        match name {
            "sweet_spot_m" => self.fit.map(|f| f.p_min_m),
            "sweet_spot_x_m" => self.fit.map(|f| f.x_min_m),
            "swings" => Some(self.hits.len() as f64),
            "converged" => Some(f64::from(u8::from(
                self.stopped == Some(StopReason::Converged),
            ))),
            "next_x_m" => Some(self.next_x_m),
            "x_m" => last.map(|h| h.x_m),
            "p_m" => last.map(|h| h.p_m),
            "cost" => last.map(|h| h.cost),
            "jerk" => last.map(|h| h.jerk),
            "tau_ratio" => last.map(|h| h.tau_ratio),
            "tau_total" => last.map(|h| h.tau_total),
            "joint_velocity_rad_s" => last.map(|h| h.joint_velocity_rad_s),
            "ball_speed_mps" => last.and_then(|h| h.ball_speed_mps),
            "bat_speed_mps" => last.map(|h| h.bat_speed_mps),
            "cutoff_hz" => Some(self.rig_summary.cutoff_hz),
            "f1_hz" => self.rig_summary.frequencies_hz.first().copied(),
            "f2_hz" => self.rig_summary.frequencies_hz.get(1).copied(),
            "alpha" => Some(self.controller.config.alpha),
            _ => None,
        }
    }
}
