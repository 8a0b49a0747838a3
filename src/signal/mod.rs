//! Signals of the hitter: zero-phase Butterworth filtering, the sweet-spot features Jerk,
//! τ_total and τ_ratio (hitting paper eq. 29–31), sensor sampling, and power spectra.
//!
//! **Amplitude (ERRATA 3).** The paper's "‖·‖ represents the square of the amplitude" does not
//! say the amplitude of what. [`AmplitudeDefinition`] makes it explicit:
//! - `Energy` (default): the squared modal amplitudes summed (the vibration energy seen at the
//!   joint). From samples: 2 × the mean square over the analysis window, which equals the modal
//!   sum for undamped, well-separated sinusoids observed over whole periods.
//! - `Peak`: the square of the peak of the time signal in the window. From modal amplitudes:
//!   (Σ|A_n|)², the peak a sum of incommensurate sinusoids reaches.
//!
//! All features are "squares of amplitudes" in SI: τ_total in N²·m², Jerk in rad²/s⁶,
//! τ_ratio dimensionless.

pub mod filter;

pub use filter::{Butterworth, lowpass_zero_phase, split_bands};
use rand::RngCore;
use rand_distr::{Distribution, Normal};

/// Order of the zero-phase low-pass of eq. (31): 4th order, applied forward and backward
/// (8th-order magnitude roll-off, zero phase).
pub const BAND_FILTER_ORDER: usize = 4;
/// The simulated analog anti-aliasing filter: 4th-order Butterworth at 0.4 × sample rate
/// (typical of the input stage of force–torque sensor electronics).
pub const ANTI_ALIAS_ORDER: usize = 4;
pub const ANTI_ALIAS_FRACTION: f64 = 0.4;

/// Which amplitude "‖·‖" means in eq. (29)–(31) (ERRATA 3), see the module docs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AmplitudeDefinition {
    Energy,
    Peak,
}

/// What the robot's sensors record for one hit.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SampledSignals {
    pub rate_hz: f64,
    /// Time of the first sample relative to the start of contact.
    pub t0_s: f64,
    /// End-effector torque τ = γ ∂w(0,t)/∂x, sampled.
    pub torque_nm: Vec<f64>,
    /// Joint angle: the swing's rigid rotation plus ∂w(0,t)/∂x, sampled.
    pub angle_rad: Vec<f64>,
}

/// The sweet-spot features of one hit.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Features {
    /// Eq. (29): ‖∂ẅ(0,t)/∂x‖, raw SI (rad²/s⁶), "square of amplitude".
    pub jerk: f64,
    /// Eq. (30): γ‖∂w(0,t)/∂x‖ as the square of the torque amplitude (N²·m²).
    pub tau_total: f64,
    /// Eq. (31): ‖low band‖ / ‖high band‖ of the torque.
    pub tau_ratio: f64,
}

/// A one-sided power spectral density.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Spectrum {
    pub freq_hz: Vec<f64>,
    /// Power spectral density (unit²/Hz), Hann window.
    pub power: Vec<f64>,
}

/// "Square of the amplitude" of a band-limited signal segment.
pub fn squared_amplitude(x: &[f64], def: AmplitudeDefinition) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    match def {
        AmplitudeDefinition::Energy => 2.0 * x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64,
        AmplitudeDefinition::Peak => x.iter().fold(0.0f64, |m, v| m.max(v.abs())).powi(2),
    }
}

/// Combine per-mode amplitudes into a "square of amplitude" (module docs).
pub fn combine_modal(amplitudes: impl Iterator<Item = f64>, def: AmplitudeDefinition) -> f64 {
    match def {
        AmplitudeDefinition::Energy => amplitudes.map(|a| a * a).sum(),
        AmplitudeDefinition::Peak => amplitudes.map(f64::abs).sum::<f64>().powi(2),
    }
}

fn ratio(num: f64, den: f64) -> f64 {
    if den > 0.0 {
        num / den
    } else if num > 0.0 {
        f64::MAX
    } else {
        0.0
    }
}

/// Features from modal amplitudes of the free vibration after contact: `freq_hz[n]`,
/// `torque_amp_nm[n]` = γ |σ_n'(0)| a_n and `jerk_amp[n]` = |σ_n'(0)| a_n ω_n³. Modes below
/// `cutoff_hz` form the low band of eq. (31) (mode 1 for a cut-off between f1 and f2).
pub fn features_from_modal(
    freq_hz: &[f64],
    torque_amp_nm: &[f64],
    jerk_amp: &[f64],
    cutoff_hz: f64,
    def: AmplitudeDefinition,
) -> Features {
    let low = combine_modal(
        freq_hz
            .iter()
            .zip(torque_amp_nm)
            .filter(|(f, _)| **f < cutoff_hz)
            .map(|(_, a)| *a),
        def,
    );
    let high = combine_modal(
        freq_hz
            .iter()
            .zip(torque_amp_nm)
            .filter(|(f, _)| **f >= cutoff_hz)
            .map(|(_, a)| *a),
        def,
    );
    Features {
        jerk: combine_modal(jerk_amp.iter().copied(), def), // eq. (29)
        tau_total: combine_modal(torque_amp_nm.iter().copied(), def), // eq. (30)
        tau_ratio: ratio(low, high),                        // eq. (31)
    }
}

/// Angular jerk by the 5-point central third difference
/// (x[i+2] − 2x[i+1] + 2x[i−1] − x[i−2]) / (2 dt³); the ends are copied from their neighbours.
pub fn third_derivative(x: &[f64], rate_hz: f64) -> Vec<f64> {
    let n = x.len();
    let mut out = vec![0.0; n];
    if n < 5 {
        return out;
    }
    let s = rate_hz.powi(3) / 2.0;
    for i in 2..n - 2 {
        out[i] = (x[i + 2] - 2.0 * x[i + 1] + 2.0 * x[i - 1] - x[i - 2]) * s;
    }
    out[0] = out[2];
    out[1] = out[2];
    out[n - 1] = out[n - 3];
    out[n - 2] = out[n - 3];
    out
}

/// Features from sampled signals (what the robot computes, Sec. IV-C): the torque split at
/// `cutoff_hz` by the zero-phase Butterworth low-pass (high = signal − low), the jerk by the
/// third difference of the joint angle; amplitudes over `[0, window_s)` after contact.
pub fn features_from_signals(
    s: &SampledSignals,
    cutoff_hz: f64,
    def: AmplitudeDefinition,
    window_s: f64,
) -> Features {
    let n = s.torque_nm.len().min(s.angle_rad.len());
    // The first sample at or after the contact. A sample within 1e-6 of a period of the contact
    // counts as at it: t0 comes from rig clock readings (t0 − t_contact), whose rounding must not
    // move the window by a whole sample.
    let i0 = ((-s.t0_s * s.rate_hz - 1e-6).ceil().max(0.0) as usize).min(n);
    let nw = ((window_s * s.rate_hz).round() as usize).max(1);
    let i1 = (i0 + nw).min(n);
    let (low, high) = split_bands(&s.torque_nm[..n], cutoff_hz, s.rate_hz, BAND_FILTER_ORDER);
    let jerk = third_derivative(&s.angle_rad[..n], s.rate_hz);
    let lo = squared_amplitude(&low[i0..i1], def);
    let hi = squared_amplitude(&high[i0..i1], def);
    Features {
        jerk: squared_amplitude(&jerk[i0..i1], def), // eq. (29)
        tau_total: squared_amplitude(&s.torque_nm[i0..i1], def), // eq. (30)
        tau_ratio: ratio(lo, hi),                    // eq. (31)
    }
}

/// Sample a finely resolved continuous-time signal (`fine`, at `rate_hz · decimation`) the way
/// a sensor does: optionally through the analog anti-aliasing filter (emulated at the fine
/// rate, causal, from rest), then every `decimation`-th value, then white Gaussian noise.
pub fn sample_sensor(
    fine: &[f64],
    rate_hz: f64,
    decimation: usize,
    anti_aliasing: bool,
    noise_std: f64,
    rng: &mut dyn RngCore,
) -> Vec<f64> {
    let decimation = decimation.max(1);
    let filtered;
    let src: &[f64] = if anti_aliasing {
        let aa = Butterworth::lowpass(
            ANTI_ALIAS_ORDER,
            ANTI_ALIAS_FRACTION * rate_hz,
            rate_hz * decimation as f64,
        );
        filtered = aa.filter(fine);
        &filtered
    } else {
        fine
    };
    let mut out: Vec<f64> = src.iter().step_by(decimation).copied().collect();
    if noise_std > 0.0
        && let Ok(normal) = Normal::new(0.0, noise_std)
    {
        for v in out.iter_mut() {
            *v += normal.sample(rng);
        }
    }
    out
}

/// One-sided power spectral density of `signal` (mean removed, Hann window) with realfft.
pub fn power_spectrum(signal: &[f64], rate_hz: f64) -> Spectrum {
    let n = signal.len();
    if n < 2 || rate_hz.is_nan() || rate_hz <= 0.0 {
        return Spectrum {
            freq_hz: vec![],
            power: vec![],
        };
    }
    let mean = signal.iter().sum::<f64>() / n as f64;
    let w: Vec<f64> = (0..n)
        .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos())
        .collect();
    let mut input: Vec<f64> = signal.iter().zip(&w).map(|(x, w)| (x - mean) * w).collect();
    let mut planner = realfft::RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(n);
    let mut spec = fft.make_output_vec();
    // realfft overwrites its input buffer (TRAPS.md): `input` is a scratch copy.
    if fft.process(&mut input, &mut spec).is_err() {
        return Spectrum {
            freq_hz: vec![],
            power: vec![],
        };
    }
    let wss: f64 = w.iter().map(|v| v * v).sum();
    let scale = 1.0 / (rate_hz * wss);
    let m = spec.len();
    let power = spec
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let p = c.norm_sqr() * scale;
            // One-sided: double all bins but DC and (for even n) Nyquist.
            if k == 0 || (n.is_multiple_of(2) && k == m - 1) {
                p
            } else {
                2.0 * p
            }
        })
        .collect();
    let freq_hz = (0..m).map(|k| k as f64 * rate_hz / n as f64).collect();
    Spectrum { freq_hz, power }
}
