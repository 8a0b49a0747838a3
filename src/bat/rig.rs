//! The simulated rig: one bat profile's modal model (built once), its impacts, what the
//! robot's sensors record, and the sweet-spot features.

use super::analytic::{Support, UniformBeam};
use super::fe::{self, FeError, FeSupport};
use super::impact::{self, ContactParams, ModalPoint};
use super::modal::Mode;
use super::profile::{
    AmplitudeDefinition, BallSettings, BatProfile, ContactModel, FeatureSource, ModelKind,
    SensorSettings, SwingSettings,
};
use crate::profile::{ProfileError, number};
use crate::signal::{self, Features, SampledSignals};
use rand::{RngCore, SeedableRng};

/// Samples recorded before the contact starts.
const PRE_IMPACT_S: f64 = 0.02;
/// Fine-grid oversampling for the emulated analog anti-aliasing filter.
const ANTI_ALIAS_OVERSAMPLING: usize = 8;

/// Work budgets of the rig, in work units: one mode advanced by one RK4 step of the contact,
/// or evaluated at one fine sample of a sampled hit (≈ 15–40 ns each on the 2-core CI machine:
/// a 2001-point modal sweep of copper-tube is ≈ 1.4e7 units and takes ≈ 0.4 s there).
/// A hit of the shipped profiles is ≈ 3e3 (modal) to 3e5 (sampled) units.
///
/// One hit (profile load, `set rate`, `set cutoff`): ≈ 1–2 s at most.
pub const HIT_WORK_BUDGET: f64 = 5e7;
/// One sweep (`bat sweep --points`): ≈ 10–20 s at most.
pub const SWEEP_WORK_BUDGET: f64 = 5e8;
/// Per fine sample of a sampled hit, the work besides the modes (anti-aliasing filter,
/// band filters, jerk: ≈ 8 modes' worth).
const SAMPLE_OVERHEAD_UNITS: f64 = 8.0;

#[derive(Debug, thiserror::Error)]
pub enum RigError {
    #[error("profile {0}: {1}")]
    Fe(String, FeError),
    #[error("profile {0}: the analytic model needs a uniform section")]
    NotUniform(String),
    #[error("profile {name}: found {have} modes, {want} needed")]
    TooFewModes {
        name: String,
        have: usize,
        want: usize,
    },
    /// A key inconsistent with the bat's modes, or over a work budget (names file:line:key).
    #[error("{0}")]
    Profile(Box<ProfileError>),
    /// A computation over its work budget.
    #[error("{0}")]
    Budget(String),
}

impl RigError {
    /// The error with the profile file it concerns first (`PATH: …`), unless it names its
    /// `file:line: key` already (then once is enough: the console's message line is 80
    /// columns).
    pub fn in_file(&self, path: &std::path::Path) -> String {
        match self {
            RigError::Profile(e) => e.to_string(),
            e => format!("{}: {e}", path.display()),
        }
    }
}

/// One simulated hit.
#[derive(Debug, Clone)]
pub struct HitOutcome {
    /// What the robot's sensors record.
    pub signals: SampledSignals,
    /// Features computed from `signals` (what the robot sees).
    pub features: Features,
    /// Features from the modal amplitudes (noise-free, no sensor): for reference.
    pub modal_features: Features,
    /// Ground truth the robot never sees.
    pub ball_speed_mps: f64,
    /// Bat speed at the impact point just before contact.
    pub bat_speed_mps: f64,
    pub impulse_ns: f64,
    pub contact_duration_s: f64,
}

/// Noise-free modal result of one impact.
#[derive(Debug, Clone)]
pub struct ModalHit {
    pub features: Features,
    pub ball_speed_mps: f64,
    pub bat_speed_mps: f64,
    pub impulse_ns: f64,
    pub contact_duration_s: f64,
    /// Free-vibration amplitude a_n of each mode after contact.
    pub modal_amplitudes: Vec<f64>,
    /// Torque amplitude γ|σ_n'(0)| a_n of each mode.
    pub torque_amplitudes_nm: Vec<f64>,
}

/// A sweep of impact positions along the bat.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Sweep {
    pub p_m: Vec<f64>,
    pub tau_total: Vec<f64>,
    pub tau_ratio: Vec<f64>,
    pub jerk: Vec<f64>,
    pub ball_speed_mps: Vec<f64>,
    pub bat_speed_mps: Vec<f64>,
    pub joint_velocity_rad_s: Vec<f64>,
    /// p of the τ_ratio maximum (parabolic refinement on the grid).
    pub sweet_spot_m: f64,
    pub tau_total_min_m: f64,
    pub ball_speed_max_m: f64,
    pub jerk_min_m: f64,
}

/// The simulated rig for one profile.
#[derive(Debug, Clone)]
pub struct Rig {
    pub name: String,
    pub length_m: f64,
    pub gamma_nm_per_rad: f64,
    pub damping_ratio: f64,
    pub modes: Vec<Mode>,
    freqs_hz: Vec<f64>,
    omegas: Vec<f64>,
    /// σ_n'(0) of each mode.
    slope0: Vec<f64>,
    cutoff_hz: f64,
    pub ball: BallSettings,
    pub contact_model: ContactModel,
    pub contact: ContactParams,
    pub amplitude: AmplitudeDefinition,
    pub feature_source: FeatureSource,
    pub window_s: f64,
    pub impulse_moment_nm_s: Option<f64>,
    pub swing: SwingSettings,
    pub sensor: SensorSettings,
    pub range_start_m: f64,
    pub range_length_m: f64,
    mass_kg: f64,
    first_moment_kg_m: f64,
    inertia_kg_m2: f64,
    pub model: ModelKind,
}

impl Rig {
    /// Build the modal model of the profile (analytic or FE, per `[features] model`).
    pub fn new(profile: &BatProfile) -> Result<Self, RigError> {
        Self::with_model(profile, profile.features.model)
    }

    /// As [`Rig::new`] with the model forced.
    pub fn with_model(profile: &BatProfile, model: ModelKind) -> Result<Self, RigError> {
        let n = profile.features.modes;
        let gamma = profile.joint.stiffness_nm_per_rad;
        let modes = match model {
            ModelKind::Analytic => {
                let beam =
                    uniform_beam(profile).ok_or(RigError::NotUniform(profile.name.clone()))?;
                beam.to_modes(n, Support::Joint)
            }
            ModelKind::FiniteElement => fe::modes(
                &profile.bat,
                FeSupport::Joint {
                    gamma_nm_per_rad: gamma,
                },
                profile.features.elements,
                n,
            )
            .map_err(|e| RigError::Fe(profile.name.clone(), e))?,
        };
        if modes.len() < 2 {
            return Err(RigError::TooFewModes {
                name: profile.name.clone(),
                have: modes.len(),
                want: n,
            });
        }
        let freqs_hz: Vec<f64> = modes.iter().map(Mode::frequency_hz).collect();
        let omegas = modes.iter().map(|m| m.omega_rad_s).collect();
        let slope0 = modes.iter().map(|m| m.shape.slope(0.0)).collect();
        // ERRATA 6: the cut-off follows the bat in hand, between f1 and f2 (geometric mean),
        // unless the profile overrides it.
        let cutoff_hz = profile
            .features
            .cutoff_hz
            .unwrap_or_else(|| (freqs_hz[0] * freqs_hz[1]).sqrt());
        let (m0, m1, m2) = fe::mass_moments(&profile.bat, profile.features.elements);
        // Default analysis window: one period of mode 1, so the low band shows its amplitude.
        let window_s = profile
            .features
            .window_s
            .unwrap_or_else(|| (1.0 / freqs_hz[0]).clamp(0.05, 2.0));
        let rig = Self {
            name: profile.name.clone(),
            length_m: profile.bat.length_m,
            gamma_nm_per_rad: gamma,
            damping_ratio: profile.bat.damping_ratio,
            modes,
            freqs_hz,
            omegas,
            slope0,
            cutoff_hz,
            ball: profile.ball.clone(),
            contact_model: profile.features.contact,
            contact: ContactParams::from_ball(&profile.ball),
            amplitude: profile.features.amplitude,
            feature_source: profile.features.source,
            window_s,
            impulse_moment_nm_s: profile.features.impulse_moment_nm_s,
            swing: profile.swing.clone(),
            sensor: profile.sensor.clone(),
            range_start_m: profile.range_start_m,
            range_length_m: profile.range_length_m,
            mass_kg: m0,
            first_moment_kg_m: m1,
            inertia_kg_m2: m2,
            model,
        };
        rig.check_profile(profile)?;
        Ok(rig)
    }

    /// The checks of a profile that need its modes (the profile reader cannot know them):
    /// the cut-off between f1 and the highest mode, the first mode above it below the
    /// sensor's Nyquist frequency, and the work budgets of a contact and of a hit.
    fn check_profile(&self, p: &BatProfile) -> Result<(), RigError> {
        let err = |key: &str, value: String, expected: String| {
            RigError::Profile(Box::new(p.error(key, value, &expected)))
        };
        if let Some(c) = p.features.cutoff_hz {
            self.check_cutoff(c)
                .map_err(|e| err("features.cutoff_hz", number(c), e))?;
        }
        self.check_rate(p.sensor.rate_hz, self.cutoff_hz)
            .map_err(|e| err("sensor.rate_hz", number(p.sensor.rate_hz), e))?;
        if self.contact_model == ContactModel::SpringDashpot {
            let t = self.ball.contact_time_s;
            let cap = impact::contact_step_cap(t, self.omega_max());
            if cap > impact::CONTACT_STEP_BUDGET {
                // cap ≈ 100·T·ω_max once the modes set the step.
                let t_max = impact::CONTACT_STEP_BUDGET as f64 / (100.0 * self.omega_max());
                return Err(err(
                    "ball.contact_time_s",
                    number(t),
                    format!(
                        "expected contact_time_s ≤ {} s with modes up to {:.0} Hz: the contact \
                         simulation would need up to {} RK4 steps, over its budget of {} \
                         (fewer features.modes raise the limit)",
                        number(float_3(t_max)),
                        self.freqs_hz[self.freqs_hz.len() - 1],
                        number(cap as f64),
                        number(impact::CONTACT_STEP_BUDGET as f64)
                    ),
                ));
            }
        }
        self.check_hit_budget(&p.sensor).map_err(|e| {
            if p.features.window_s.is_some() {
                err("features.window_s", number(self.window_s), e)
            } else {
                err("sensor.rate_hz", number(p.sensor.rate_hz), e)
            }
        })
    }

    fn omega_max(&self) -> f64 {
        self.omegas.iter().fold(0.0f64, |a, b| a.max(*b))
    }

    /// The cut-off c of eq. (31) splits the modes: f1 < c < the highest mode kept, so that the
    /// low band holds mode 1 and the high band at least one mode.
    pub fn check_cutoff(&self, cutoff_hz: f64) -> Result<(), String> {
        let f = &self.freqs_hz;
        let (f1, last) = (f[0], f[f.len() - 1]);
        if cutoff_hz.is_finite() && cutoff_hz > f1 && cutoff_hz < last {
            Ok(())
        } else {
            Err(format!(
                "expected f1 = {f1:.1} Hz < cut-off < f{} = {last:.1} Hz (the highest mode kept): \
                 τ_ratio (eq. 31) needs mode 1 below the cut-off and a mode above it",
                f.len(),
            ))
        }
    }

    /// A cut-off given instead of the profile's (`bat sweep --cutoff-hz`), held to every rule
    /// of the profile's `features.cutoff_hz`, whatever the feature source: between f1 and the
    /// highest mode ([`Rig::check_cutoff`]), below the sensor's Nyquist frequency
    /// ([`super::profile::check_cutoff_below_nyquist`], when the profile is read) and the first mode above
    /// it below Nyquist ([`Rig::check_cutoff_at_rate`]), as `check_profile` checks them; at
    /// the sample rate `rate_hz` (a session's `set rate` changes it).
    pub fn check_cutoff_override(&self, cutoff_hz: f64, rate_hz: f64) -> Result<(), String> {
        self.check_cutoff(cutoff_hz)?;
        super::profile::check_cutoff_below_nyquist(cutoff_hz, rate_hz)?;
        self.check_cutoff_at_rate(cutoff_hz, rate_hz)
    }

    /// The sensor samples the first mode above the cut-off: it lies below the Nyquist
    /// frequency rate/2, else τ_ratio's high band holds no mode (and the ratio is noise).
    pub fn check_rate(&self, rate_hz: f64, cutoff_hz: f64) -> Result<(), String> {
        let Some((k, fk)) = self
            .freqs_hz
            .iter()
            .copied()
            .enumerate()
            .find(|(_, f)| *f > cutoff_hz)
        else {
            return self.check_cutoff(cutoff_hz);
        };
        if rate_hz.is_finite() && fk < rate_hz / 2.0 {
            Ok(())
        } else {
            Err(format!(
                "expected a sample rate above {:.1} Hz: f{} = {fk:.1} Hz, the first mode above the \
                 cut-off ({cutoff_hz:.1} Hz), must be below the sensor's Nyquist frequency rate/2, \
                 or τ_ratio's high band (eq. 31) holds no mode",
                2.0 * fk,
                k + 1,
            ))
        }
    }

    /// [`Rig::check_rate`] read as a bound on the cut-off, for a cut-off changed at a given
    /// rate: the first mode above the cut-off lies below the Nyquist frequency rate/2 when the
    /// cut-off lies below the highest mode under it, so the error names that mode.
    pub fn check_cutoff_at_rate(&self, cutoff_hz: f64, rate_hz: f64) -> Result<(), String> {
        if self.check_rate(rate_hz, cutoff_hz).is_ok() {
            return Ok(());
        }
        let nyquist_hz = rate_hz / 2.0;
        let highest = self
            .freqs_hz
            .iter()
            .enumerate()
            .rfind(|(_, f)| **f < nyquist_hz);
        Err(match highest {
            Some((k, fk)) if k > 0 => format!(
                "expected a cut-off below f{} = {fk:.1} Hz at the sample rate {} Hz: the first \
                 mode above the cut-off must lie below the Nyquist frequency {nyquist_hz:.1} Hz, \
                 or τ_ratio's high band (eq. 31) holds no mode",
                k + 1,
                crate::profile::number(rate_hz),
            ),
            _ => format!(
                "no cut-off works at the sample rate {} Hz: it samples no mode above f1 (the \
                 Nyquist frequency is {nyquist_hz:.1} Hz); raise the rate first (`set rate`)",
                crate::profile::number(rate_hz),
            ),
        })
    }

    /// (pre-impact samples, samples, fine samples) of one hit with `sensor`.
    fn samples(&self, sensor: &SensorSettings) -> (f64, f64, f64) {
        let rate = sensor.rate_hz;
        let k = if sensor.anti_aliasing {
            ANTI_ALIAS_OVERSAMPLING
        } else {
            1
        };
        let pre = (PRE_IMPACT_S * rate).round();
        let duration = self.window_s * 1.1 + 0.02;
        let n_out = pre + (duration * rate).ceil();
        (pre, n_out, n_out * k as f64)
    }

    /// Work units of the contact of one hit (an estimate: two rigid-wall contact times).
    pub fn contact_work(&self) -> f64 {
        let n = self.modes.len() as f64;
        match self.contact_model {
            ContactModel::Impulsive => n,
            ContactModel::SpringDashpot => {
                let t = self.ball.contact_time_s;
                2.0 * (t / impact::contact_dt(t, self.omega_max())).ceil() * n
            }
        }
    }

    /// Work units of one sampled hit with `sensor` (contact plus sampling).
    pub fn hit_work(&self, sensor: &SensorSettings) -> f64 {
        let (_, _, fine) = self.samples(sensor);
        self.contact_work() + fine * (self.modes.len() as f64 + SAMPLE_OVERHEAD_UNITS)
    }

    /// A hit with `sensor` stays within [`HIT_WORK_BUDGET`].
    pub fn check_hit_budget(&self, sensor: &SensorSettings) -> Result<(), String> {
        let w = self.hit_work(sensor);
        if w <= HIT_WORK_BUDGET {
            return Ok(());
        }
        let (_, n_out, _) = self.samples(sensor);
        Err(format!(
            "a hit would record {} samples over the analysis window of {} s and take ≈{} work \
             units, over the budget of {} (≈1–2 s): use a lower rate, a shorter \
             features.window_s or fewer features.modes",
            number(n_out),
            number(float_3(self.window_s)),
            number(float_3(w)),
            number(HIT_WORK_BUDGET)
        ))
    }

    /// A sensor the session may switch to (`set rate`, `set noise`): Nyquist and the budget.
    pub fn check_sensor(&self, sensor: &SensorSettings) -> Result<(), String> {
        self.check_rate(sensor.rate_hz, self.cutoff_hz)?;
        self.check_hit_budget(sensor)
    }

    fn point_work(&self, source: FeatureSource) -> f64 {
        match source {
            FeatureSource::Modal => self.contact_work(),
            FeatureSource::Sampled => self.hit_work(&self.sensor),
        }
    }

    /// Work units of a sweep of `points` (at least 3) with features from `source`.
    pub fn sweep_work(&self, points: usize, source: FeatureSource) -> f64 {
        points.max(3) as f64 * self.point_work(source)
    }

    /// Most sweep points within [`SWEEP_WORK_BUDGET`].
    pub fn max_sweep_points(&self, source: FeatureSource) -> usize {
        (SWEEP_WORK_BUDGET / self.point_work(source)).floor() as usize
    }

    pub fn frequencies_hz(&self) -> &[f64] {
        &self.freqs_hz
    }

    /// The cut-off c of eq. (31): default √(f1·f2), or the override.
    pub fn cutoff_hz(&self) -> f64 {
        self.cutoff_hz
    }

    pub fn set_cutoff_hz(&mut self, c: f64) {
        if c.is_finite() && c > 0.0 {
            self.cutoff_hz = c;
        }
    }

    pub fn bat_mass_kg(&self) -> f64 {
        self.mass_kg
    }

    /// ∫ρA x² dx.
    pub fn bat_inertia_about_handle_kg_m2(&self) -> f64 {
        self.inertia_kg_m2
    }

    /// ∫ρA x dx.
    pub fn bat_first_moment_kg_m(&self) -> f64 {
        self.first_moment_kg_m
    }

    /// The bat's inertia about the swing axis, ∫ρA (r + x)² dx.
    pub fn bat_inertia_about_swing_axis_kg_m2(&self) -> f64 {
        let r = self.swing.swing_radius_m;
        self.inertia_kg_m2 + 2.0 * r * self.first_moment_kg_m + r * r * self.mass_kg
    }

    /// Bat speed at p for a joint velocity: v = ω·(swing_radius_m + p).
    pub fn bat_speed_mps(&self, p_m: f64, joint_velocity_rad_s: f64) -> f64 {
        joint_velocity_rad_s * (self.swing.swing_radius_m + p_m)
    }

    /// Eq. (35)–(36) with the linear inertia model of `[swing]`: the joint velocity that gives
    /// the same kinetic energy as `reference_velocity_rad_s` at x = 0, for the configuration
    /// that puts the impact at p (x = p − range_start_m). Z(x) = Z_robot + dZ/dx·x + J_bat,axis.
    /// x is clamped to the robot's range [0, range_length_m]: outside it no configuration exists,
    /// and extrapolating the linear inertia model there would invent fast swings (a sweep over
    /// the whole bat holds the nearest configuration's velocity).
    pub fn equal_energy_joint_velocity(&self, p_m: f64) -> f64 {
        let jb = self.bat_inertia_about_swing_axis_kg_m2();
        let z = |x: f64| {
            (self.swing.robot_inertia_kg_m2 + self.swing.robot_inertia_gradient_kg_m * x).max(0.0)
                + jb
        };
        let e_const = 0.5 * z(0.0) * self.swing.reference_velocity_rad_s.powi(2); // eq. (32)
        let x = (p_m - self.range_start_m).clamp(0.0, self.range_length_m);
        (2.0 * e_const / z(x)).sqrt() // eq. (35)
    }

    fn low_mask(&self) -> Vec<bool> {
        self.freqs_hz.iter().map(|f| *f < self.cutoff_hz).collect()
    }

    fn impact(&self, p_m: f64, bat_speed: f64, record: bool) -> impact::ImpactResult {
        let sigma_p: Vec<f64> = self.modes.iter().map(|m| m.shape.value(p_m)).collect();
        let mp = ModalPoint {
            omega_rad_s: &self.omegas,
            sigma_p: &sigma_p,
            damping_ratio: self.damping_ratio,
        };
        match self.contact_model {
            ContactModel::Impulsive => {
                let mut r = impact::impulsive(&mp, &self.low_mask(), &self.ball, bat_speed);
                if let Some(moment) = self.impulse_moment_nm_s {
                    // Sec. III, Fig. 3: p × J fixed; rescale the modal response to J = M / p.
                    let scale = moment / p_m.max(1e-9) / r.impulse_ns.max(1e-300);
                    for v in r.qdot.iter_mut() {
                        *v *= scale;
                    }
                }
                r
            }
            ContactModel::SpringDashpot => {
                impact::spring_dashpot(&mp, &self.contact, bat_speed, record)
            }
        }
    }

    /// Noise-free impact at p: modal features and the ball's exit speed.
    pub fn modal_hit(&self, p_m: f64, joint_velocity_rad_s: f64) -> ModalHit {
        let v = self.bat_speed_mps(p_m, joint_velocity_rad_s);
        let r = self.impact(p_m, v, false);
        self.modal_from(&r, v)
    }

    fn modal_from(&self, r: &impact::ImpactResult, v: f64) -> ModalHit {
        let z = self.damping_ratio;
        let amps: Vec<f64> = (0..self.modes.len())
            .map(|i| impact::free_amplitude(r.q[i], r.qdot[i], self.omegas[i], z))
            .collect();
        let torque: Vec<f64> = amps
            .iter()
            .zip(&self.slope0)
            .map(|(a, s)| self.gamma_nm_per_rad * s.abs() * a)
            .collect();
        // Jerk of the joint slope: |σ_n'(0)| a_n ω_n³ (|d/dt| of a damped sinusoid is ω_n).
        let jerk: Vec<f64> = amps
            .iter()
            .zip(&self.slope0)
            .zip(&self.omegas)
            .map(|((a, s), w)| s.abs() * a * w.powi(3))
            .collect();
        let features = signal::features_from_modal(
            &self.freqs_hz,
            &torque,
            &jerk,
            self.cutoff_hz,
            self.amplitude,
        );
        ModalHit {
            features,
            ball_speed_mps: r.ball_speed_mps,
            bat_speed_mps: v,
            impulse_ns: r.impulse_ns,
            contact_duration_s: r.contact_duration_s,
            modal_amplitudes: amps,
            torque_amplitudes_nm: torque,
        }
    }

    /// One simulated hit: ball at p_m (from the handle), bat swung at `joint_velocity_rad_s`.
    /// Noise drawn from `rng` (deterministic for a seeded rng).
    pub fn hit(
        &self,
        p_m: f64,
        joint_velocity_rad_s: f64,
        sensor: &SensorSettings,
        rng: &mut dyn RngCore,
    ) -> HitOutcome {
        let (signals, modal) = self.sample_hit(p_m, joint_velocity_rad_s, sensor, rng);
        let features =
            signal::features_from_signals(&signals, self.cutoff_hz, self.amplitude, self.window_s);
        HitOutcome {
            signals,
            features,
            modal_features: modal.features,
            ball_speed_mps: modal.ball_speed_mps,
            bat_speed_mps: modal.bat_speed_mps,
            impulse_ns: modal.impulse_ns,
            contact_duration_s: modal.contact_duration_s,
        }
    }

    /// What the sensors record of one hit (t0 relative to the start of contact), and the
    /// noise-free modal result (the ball's exit speed: ground truth). The features are the
    /// caller's: the session engine computes them from the samples of whatever rig it drives.
    pub fn sample_hit(
        &self,
        p_m: f64,
        joint_velocity_rad_s: f64,
        sensor: &SensorSettings,
        rng: &mut dyn RngCore,
    ) -> (SampledSignals, ModalHit) {
        let v = self.bat_speed_mps(p_m, joint_velocity_rad_s);
        let r = self.impact(p_m, v, true);
        let modal = self.modal_from(&r, v);
        let rate = sensor.rate_hz;
        let k = if sensor.anti_aliasing {
            ANTI_ALIAS_OVERSAMPLING
        } else {
            1
        };
        let fine_rate = rate * k as f64;
        // Sized from the sensor: the shells check it first (`check_sensor`, `Rig::new`).
        let (pre, n_out, _) = self.samples(sensor);
        let t0 = -pre / rate;
        let n_out = n_out as usize;
        let n_fine = n_out * k;
        let nm = self.modes.len();
        let z = self.damping_ratio;
        let mut slope_fine = vec![0.0; n_fine];
        let ht = &r.history_t_s;
        let mut hi = 0usize;
        for (i, out) in slope_fine.iter_mut().enumerate() {
            let t = t0 + i as f64 / fine_rate;
            if t < 0.0 {
                continue;
            }
            let mut s = 0.0;
            if t < r.contact_duration_s && ht.len() >= 2 {
                while hi + 2 < ht.len() && ht[hi + 1] < t {
                    hi += 1;
                }
                let (ta, tb) = (ht[hi], ht[hi + 1]);
                let u = if tb > ta {
                    ((t - ta) / (tb - ta)).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                for m in 0..nm {
                    let qa = r.history_q[hi * nm + m];
                    let qb = r.history_q[(hi + 1) * nm + m];
                    s += self.slope0[m] * (qa + u * (qb - qa));
                }
            } else {
                let tt = t - r.contact_duration_s;
                for m in 0..nm {
                    s += self.slope0[m]
                        * impact::free_response(r.q[m], r.qdot[m], self.omegas[m], z, tt);
                }
            }
            *out = s;
        }
        let torque_fine: Vec<f64> = slope_fine
            .iter()
            .map(|s| self.gamma_nm_per_rad * s)
            .collect();
        let torque = signal::sample_sensor(
            &torque_fine,
            rate,
            k,
            sensor.anti_aliasing,
            sensor.torque_noise_nm,
            rng,
        );
        let vib = signal::sample_sensor(
            &slope_fine,
            rate,
            k,
            sensor.anti_aliasing,
            sensor.angle_noise_rad,
            rng,
        );
        // Joint angle: the swing's rigid rotation (zero at contact) plus the joint deflection.
        let angle: Vec<f64> = vib
            .iter()
            .enumerate()
            .map(|(i, d)| joint_velocity_rad_s * (t0 + i as f64 / rate) + d)
            .collect();
        let signals = SampledSignals {
            rate_hz: rate,
            t0_s: t0,
            torque_nm: torque,
            angle_rad: angle,
        };
        (signals, modal)
    }

    /// Sweep p over (0, l] in `points` steps (from 2 % of the length to the tip), each swung at
    /// the equal-energy joint velocity of eq. (35). Features from `source`; a sampled sweep
    /// draws its sensor noise from a ChaCha8 generator seeded with `seed`. Refused before any
    /// work when it would exceed [`SWEEP_WORK_BUDGET`].
    pub fn sweep(
        &self,
        points: usize,
        source: FeatureSource,
        seed: u64,
    ) -> Result<Sweep, RigError> {
        let points = points.max(3);
        let work = self.sweep_work(points, source);
        if work > SWEEP_WORK_BUDGET {
            return Err(RigError::Budget(format!(
                "a sweep of {points} points would take ≈{} work units, over the budget of {} \
                 (≈10–20 s): this profile allows at most {} points with {} features",
                number(float_3(work)),
                number(SWEEP_WORK_BUDGET),
                self.max_sweep_points(source),
                match source {
                    FeatureSource::Modal => "modal",
                    FeatureSource::Sampled => "sampled",
                }
            )));
        }
        let l = self.length_m;
        let p0 = 0.02 * l;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut s = Sweep {
            p_m: Vec::with_capacity(points),
            tau_total: Vec::with_capacity(points),
            tau_ratio: Vec::with_capacity(points),
            jerk: Vec::with_capacity(points),
            ball_speed_mps: Vec::with_capacity(points),
            bat_speed_mps: Vec::with_capacity(points),
            joint_velocity_rad_s: Vec::with_capacity(points),
            sweet_spot_m: f64::NAN,
            tau_total_min_m: f64::NAN,
            ball_speed_max_m: f64::NAN,
            jerk_min_m: f64::NAN,
        };
        for i in 0..points {
            let p = p0 + (l - p0) * i as f64 / (points - 1) as f64;
            let w = self.equal_energy_joint_velocity(p);
            let (f, ball, bat) = match source {
                FeatureSource::Modal => {
                    let h = self.modal_hit(p, w);
                    (h.features, h.ball_speed_mps, h.bat_speed_mps)
                }
                FeatureSource::Sampled => {
                    let h = self.hit(p, w, &self.sensor, &mut rng);
                    (h.features, h.ball_speed_mps, h.bat_speed_mps)
                }
            };
            s.p_m.push(p);
            s.tau_total.push(f.tau_total);
            s.tau_ratio.push(f.tau_ratio);
            s.jerk.push(f.jerk);
            s.ball_speed_mps.push(ball);
            s.bat_speed_mps.push(bat);
            s.joint_velocity_rad_s.push(w);
        }
        s.sweet_spot_m = extremum(&s.p_m, &s.tau_ratio, true);
        s.tau_total_min_m = extremum(&s.p_m, &s.tau_total, false);
        s.ball_speed_max_m = extremum(&s.p_m, &s.ball_speed_mps, true);
        s.jerk_min_m = extremum(&s.p_m, &s.jerk, false);
        Ok(s)
    }
}

use super::profile::sig3 as float_3;

/// The analytic beam of a uniform profile (EI with the `second_moment_m4` override).
pub fn uniform_beam(profile: &BatProfile) -> Option<UniformBeam> {
    if !profile.bat.is_uniform() {
        return None;
    }
    let (a, i) = profile.bat.section_at(0.0);
    Some(UniformBeam {
        length_m: profile.bat.length_m,
        ei_nm2: profile.bat.youngs_modulus_pa * i,
        rho_a_kg_m: profile.bat.density_kg_m3 * a,
        gamma_nm_per_rad: profile.joint.stiffness_nm_per_rad,
    })
}

/// Location of the maximum (or minimum) of y(x) on a grid, refined by the parabola through
/// the extreme point and its neighbours.
pub fn extremum(x: &[f64], y: &[f64], max: bool) -> f64 {
    let sgn = if max { 1.0 } else { -1.0 };
    let mut best = 0;
    for i in 0..y.len() {
        if y[i].is_finite() && (!y[best].is_finite() || sgn * y[i] > sgn * y[best]) {
            best = i;
        }
    }
    if x.is_empty() {
        return f64::NAN;
    }
    if best == 0 || best + 1 >= x.len() {
        return x[best];
    }
    let (y0, y1, y2) = (y[best - 1], y[best], y[best + 1]);
    let den = y0 - 2.0 * y1 + y2;
    if den == 0.0 || !den.is_finite() {
        return x[best];
    }
    let h = x[best + 1] - x[best];
    let off = 0.5 * (y0 - y2) / den;
    x[best] + off.clamp(-0.5, 0.5) * h
}
