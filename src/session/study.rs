//! The convergence study of issue 4 ("Must show"): seeded noisy runs of the sweet-spot search
//! per bat, against the bat's true sweet spot.
//!
//! - **True sweet spots** of the simulated rig, from a noise-free sweep at 1 mm over the range
//!   (at the same constant-energy joint velocities the controller uses), refined by a parabola
//!   through the best grid point and its neighbours: the ball-speed maximum (the paper's
//!   definition, Sec. IV-C) and the τ_ratio maximum (Sec. III).
//! - **Runs**: `runs` seeds (0..runs), each a fresh search (`reset`) of `swings` swings at the
//!   profile's sensor rate and noise, with the stop rule ignored so every run has the same
//!   length (after the rule fires the controller keeps re-hitting its estimate anyway).
//! - **Swings until within 1 cm**: the first swing `n` from which every hit up to the last
//!   (`swings`) is within 1 cm of the target ("settled"; a lucky opening hit at a range limit
//!   that the search then leaves does not count). A run that never settles counts as
//!   `swings + 1` in the median.
//! - **Share within 1 cm by swing 9**: runs settled at swing 9 or earlier.

use super::hitter::HitterState;
use crate::bat::{BatProfile, Rig, SensorSettings};
use crate::hitter::p_of_x;
use rand::SeedableRng;
use std::sync::Arc;

/// Study settings.
#[derive(Clone, Copy, Debug)]
pub struct StudyOptions {
    pub runs: usize,
    pub swings: usize,
    pub within_m: f64,
    pub by_swing: usize,
    /// α override (None: the profile's `[controller] alpha`).
    pub alpha: Option<f64>,
    /// Cost form override (None: the engine's default, the inverse form).
    pub cost: Option<crate::hitter::CostForm>,
    /// Multiplies the profile's torque and angle noise (1 = the profile's sensor).
    pub noise_scale: f64,
}

impl Default for StudyOptions {
    fn default() -> Self {
        Self {
            runs: 100,
            swings: 12,
            within_m: 0.01,
            by_swing: 9,
            alpha: None,
            cost: None,
            noise_scale: 1.0,
        }
    }
}

/// Statistics against one target.
#[derive(Clone, Debug, serde::Serialize)]
pub struct TargetStats {
    pub target_p_m: f64,
    pub median_swings: f64,
    pub share_by_swing: f64,
    /// Median |estimate after swing `by_swing` − target|, m.
    pub median_estimate_error_m: f64,
}

/// One bat's row of the table.
#[derive(Clone, Debug, serde::Serialize)]
pub struct StudyRow {
    pub bat: String,
    pub runs: usize,
    pub alpha: f64,
    pub cost: String,
    pub torque_noise_nm: f64,
    pub ball_speed: TargetStats,
    pub tau_ratio: TargetStats,
    /// Median swings until the stop rule (tolerance or budget) would have fired.
    pub median_stop_swings: f64,
}

/// Noise-free sweep: the (p of the ball-speed max, p of the τ_ratio max) of the rig.
pub fn true_sweet_spots(profile: &BatProfile, rig: &Rig) -> (f64, f64) {
    let inertia = super::hitter::inertia_model(profile, rig);
    let quiet = SensorSettings {
        torque_noise_nm: 0.0,
        angle_noise_rad: 0.0,
        ..profile.sensor.clone()
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let n = (profile.range_length_m / 0.001).round().max(2.0) as usize;
    let xs: Vec<f64> = (0..=n)
        .map(|i| profile.range_length_m * i as f64 / n as f64)
        .collect();
    let mut ball = Vec::with_capacity(xs.len());
    let mut tau = Vec::with_capacity(xs.len());
    for &x in &xs {
        let p = p_of_x(profile.range_start_m, x);
        let w = inertia.joint_velocity_at(x);
        let o = rig.hit(p, w, &quiet, &mut rng);
        ball.push(o.ball_speed_mps);
        tau.push(o.features.tau_ratio);
    }
    let argmax = |v: &[f64]| -> f64 {
        let (i, _) =
            v.iter().enumerate().fold(
                (0, f64::NEG_INFINITY),
                |b, (i, &y)| if y > b.1 { (i, y) } else { b },
            );
        let x = if i > 0 && i + 1 < v.len() {
            // Vertex of the parabola through the three grid points around the maximum.
            let (a, b, c) = (v[i - 1], v[i], v[i + 1]);
            let den = a - 2.0 * b + c;
            let h = xs[1] - xs[0];
            if den < 0.0 {
                xs[i] + 0.5 * h * (a - c) / den
            } else {
                xs[i]
            }
        } else {
            xs[i]
        };
        p_of_x(profile.range_start_m, x)
    };
    (argmax(&ball), argmax(&tau))
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Run the study for one bat. The rig is built once.
pub fn study(profile: Arc<BatProfile>, opts: StudyOptions) -> Result<StudyRow, String> {
    let rig = Rig::new(&profile).map_err(|e| e.in_file(&profile.path))?;
    let (p_ball, p_tau) = true_sweet_spots(&profile, &rig);
    let mut sim = crate::rig::sim::SimRig::hitter_from(
        rig.clone(),
        &profile,
        crate::rig::sim::SimTiming::of(&profile),
    );
    sim.greet();
    let mut state = HitterState::with_rig(profile.clone(), rig, 0);
    if let Some(a) = opts.alpha {
        state.controller.config.alpha = a;
    }
    if let Some(c) = opts.cost {
        state.controller.config.cost = c;
    }
    state.sensor.torque_noise_nm *= opts.noise_scale;
    state.sensor.angle_noise_rad *= opts.noise_scale;
    sim.set_sensor(state.sensor.clone());
    let mut settled_ball = Vec::new();
    let mut settled_tau = Vec::new();
    let mut err_ball = Vec::new();
    let mut err_tau = Vec::new();
    let mut stops = Vec::new();
    for seed in 0..opts.runs as u64 {
        state.reset(seed);
        let mut stop_at = None;
        for k in 0..opts.swings {
            state.swing_on(&mut sim, None)?;
            if stop_at.is_none() && state.stopped.is_some() {
                stop_at = Some(k + 1);
            }
        }
        stops.push(stop_at.unwrap_or(opts.swings) as f64);
        let ps: Vec<f64> = state.hits.iter().map(|h| h.p_m).collect();
        let est = state
            .hits
            .get(opts.by_swing.saturating_sub(1))
            .and_then(|h| h.fit)
            .map(|f| f.p_min_m)
            .unwrap_or(f64::NAN);
        for (target, settled, err) in [
            (p_ball, &mut settled_ball, &mut err_ball),
            (p_tau, &mut settled_tau, &mut err_tau),
        ] {
            let mut first = opts.swings + 1;
            for n in (0..ps.len()).rev() {
                if (ps[n] - target).abs() <= opts.within_m {
                    first = n + 1;
                } else {
                    break;
                }
            }
            settled.push(first as f64);
            err.push((est - target).abs());
        }
    }
    let stats = |target: f64, settled: &mut Vec<f64>, err: &mut Vec<f64>| TargetStats {
        target_p_m: target,
        share_by_swing: settled
            .iter()
            .filter(|&&s| s <= opts.by_swing as f64)
            .count() as f64
            / settled.len().max(1) as f64,
        median_swings: median(settled),
        median_estimate_error_m: median(err),
    };
    Ok(StudyRow {
        bat: profile.name.clone(),
        runs: opts.runs,
        alpha: state.controller.config.alpha,
        cost: state.controller.config.cost.name().to_string(),
        torque_noise_nm: state.sensor.torque_noise_nm,
        ball_speed: stats(p_ball, &mut settled_ball, &mut err_ball),
        tau_ratio: stats(p_tau, &mut settled_tau, &mut err_tau),
        median_stop_swings: median(&mut stops),
    })
}

/// The table as text: per target (ball-speed max, τ_ratio max) its position p*, the median
/// swings until settled within `within_m`, the share settled by swing `by_swing`, and the
/// median error of the estimate after that swing; then the median swings until the stop rule.
pub fn table(rows: &[StudyRow], opts: &StudyOptions) -> String {
    let mut s = format!(
        "{:<14} {:>5} {:>5} {:>7} {:>7} | {:>9} {:>7} {:>7} {:>8} | {:>9} {:>7} {:>7} {:>8} | {:>5}\n",
        "bat",
        "runs",
        "α",
        "cost",
        "noise",
        "ball p*",
        "median",
        format!("≤{}", opts.by_swing),
        "est.err",
        "τr p*",
        "median",
        format!("≤{}", opts.by_swing),
        "est.err",
        "stop"
    );
    for r in rows {
        s.push_str(&format!(
            "{:<14} {:>5} {:>5} {:>7} {:>7.3} | {:>8.4}m {:>7.1} {:>6.0}% {:>7.4}m | {:>8.4}m {:>7.1} {:>6.0}% {:>7.4}m | {:>5.1}\n",
            r.bat,
            r.runs,
            r.alpha,
            r.cost,
            r.torque_noise_nm,
            r.ball_speed.target_p_m,
            r.ball_speed.median_swings,
            100.0 * r.ball_speed.share_by_swing,
            r.ball_speed.median_estimate_error_m,
            r.tau_ratio.target_p_m,
            r.tau_ratio.median_swings,
            100.0 * r.tau_ratio.share_by_swing,
            r.tau_ratio.median_estimate_error_m,
            r.median_stop_swings
        ));
    }
    s
}

/// α of the study: the profiles' own `[controller] alpha` (default 0.02, see
/// `bat::profile::ControllerSettings`); `None` in [`StudyOptions::alpha`] uses it.
pub const STUDY_ALPHA: Option<f64> = None;

/// The study's default bats (issue 4).
pub const STUDY_BATS: &[&str] = &["wood-rod", "copper-tube", "baseball-bat", "paper-wood-1m"];
