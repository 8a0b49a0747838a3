//! Ball impacts on the swinging bat, in modal coordinates.
//!
//! Frame and assumptions (both models):
//! - The robot holds the handle end on a revolute joint of stiffness γ (w(0) = 0) and swings at
//!   constant joint velocity; over the few milliseconds of contact the swing is a uniform
//!   translation of the contact point at the bat speed V = ω·(r + p) (centrifugal and Coriolis
//!   terms ignored; the robot's own inertia does not enter: the base is driven at constant
//!   velocity until contact, as the paper's impedance controller does).
//! - The bat's deflection w(x,t) = Σ σ_n(x) q_n(t) over mass-normalised modes (`modal.rs`),
//!   each with the profile's modal damping ratio ζ: q̈_n + 2ζω_n q̇_n + ω_n² q_n = −F(t) σ_n(p).
//!   Mode 1 is the bat rotating on the joint spring (≈ a rigid rotation about the joint).
//! - The ball is initially at rest (hung from a string, Sec. IV), hit at the bat's face point p;
//!   its exit speed is its velocity when contact ends (the string is ignored during contact).
//!
//! **Impulsive model (eq. 8, 26–27).** f = J δ(x−p) δ(t): every mode starts with
//! q̇_n(0⁺) = −J σ_n(p), i.e. ψ_n(t) = −J σ_n(p)/ω_n · sin ω_n t (eq. 27 with ρA H_n = 1).
//! An instantaneous impulse on an Euler–Bernoulli beam meets the sum of the mobilities of all
//! modes, Σσ_n(p)², which diverges; so here J is fixed by a rigid-body collision of the ball
//! (restitution e against a rigid wall) with the effective mass of the modes below the
//! cut-off (mode 1: M_eff = 1/σ_1(p)² ≈ I_joint/p²):
//! J = (1 + e) m_b V / (1 + m_b Σ_{low} σ_n(p)²). This model cannot see vibration losses in the
//! exit speed; the finite-duration contact can.
//!
//! **Finite-duration contact.** Ball mass m_b against a linear contact spring k and dashpot c in
//! parallel (Kelvin–Voigt), acting on the compression δ = y_bat(p) − y_ball while δ > 0.
//! Against a rigid wall this is a damped oscillator whose half period is the contact time T and
//! whose rebound ratio is the restitution e:
//! ζ_c = −ln e / √(π² + ln² e), ω_c = π / (T √(1 − ζ_c²)), k = m_b ω_c², c = 2 ζ_c m_b ω_c.
//! Contact ends when δ returns to zero (the small tensile force the linear dashpot produces just
//! before separation is kept, so that e against a rigid wall is exactly the profile's value).
//! The bat's modes are integrated with the ball (RK4), so the exit speed depends on the bat's
//! effective mass at p and on the energy left in the vibration.
//! Note: a linear Kelvin–Voigt contact acts on the reduced mass μ = m_b M/(m_b + M) of ball and
//! bat, so against a free mass M its damping ratio is ζ_c √(1 + m_b/M) and its restitution a
//! little below the rigid-wall e (e.g. 0.504 instead of 0.55 for m_b/M = 0.29). This is the
//! model's assumption, kept rather than re-tuning c per impact point.

use super::profile::BallSettings;

/// Most RK4 steps one contact may take: the hard stop of [`spring_dashpot`]'s loop (its usual
/// stop is the separation, after ≈300–700 steps on the shipped profiles with ten modes).
/// `Rig::new` refuses a profile whose contact could need more (see [`contact_step_cap`]), so
/// this stop is a last resort, not a result.
pub const CONTACT_STEP_BUDGET: usize = 1_000_000;

/// The RK4 step of the contact simulation: resolve the contact (≥ 300 steps) and the fastest
/// mode (≤ 0.5 rad per step: RK4's amplitude error is ≈ (ω dt)⁶/144 ≈ 1e-4 per step there, on
/// the least excited mode; the sweep results move < 0.1 mm against 0.1 rad per step).
pub fn contact_dt(contact_time_s: f64, omega_max_rad_s: f64) -> f64 {
    (contact_time_s / 300.0).min(0.5 / omega_max_rad_s.max(1e-9))
}

/// The contact loop's step cap: 50 rigid-wall contact times (a contact against the compliant
/// bat lasts a little longer than against the wall, never 50 times). Saturates at `usize::MAX`.
pub fn contact_step_cap(contact_time_s: f64, omega_max_rad_s: f64) -> usize {
    (50.0 * contact_time_s / contact_dt(contact_time_s, omega_max_rad_s)).ceil() as usize
}

/// Contact spring and dashpot for the finite-duration model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactParams {
    pub ball_mass_kg: f64,
    pub stiffness_n_per_m: f64,
    pub damping_ns_per_m: f64,
    /// The rigid-wall contact time the parameters were set from.
    pub contact_time_s: f64,
    pub restitution: f64,
}

impl ContactParams {
    /// k and c from the ball's restitution and rigid-wall contact time (module docs).
    pub fn from_ball(ball: &BallSettings) -> Self {
        let ln_e = ball.restitution.ln();
        let zeta = -ln_e / (std::f64::consts::PI.powi(2) + ln_e * ln_e).sqrt();
        let omega = std::f64::consts::PI / (ball.contact_time_s * (1.0 - zeta * zeta).sqrt());
        Self {
            ball_mass_kg: ball.mass_kg,
            stiffness_n_per_m: ball.mass_kg * omega * omega,
            damping_ns_per_m: 2.0 * zeta * ball.mass_kg * omega,
            contact_time_s: ball.contact_time_s,
            restitution: ball.restitution,
        }
    }
}

/// The modal data of the bat seen from the contact point p.
#[derive(Debug, Clone)]
pub struct ModalPoint<'a> {
    pub omega_rad_s: &'a [f64],
    /// σ_n(p), mass-normalised.
    pub sigma_p: &'a [f64],
    pub damping_ratio: f64,
}

/// Result of one impact.
#[derive(Debug, Clone, Default)]
pub struct ImpactResult {
    pub ball_speed_mps: f64,
    /// ∫F dt delivered to the ball.
    pub impulse_ns: f64,
    /// Time from first touch to separation (0 for the impulsive model).
    pub contact_duration_s: f64,
    /// Peak contact force (0 for the impulsive model, whose force is a Dirac pulse).
    pub peak_force_n: f64,
    /// RK4 steps taken (0 for the impulsive model).
    pub steps: usize,
    /// False when the contact loop stopped at its cap before the ball separated.
    pub separated: bool,
    /// Modal displacements and velocities at separation.
    pub q: Vec<f64>,
    pub qdot: Vec<f64>,
    /// Optional history during contact: times and q (row-major, one row of n modes per time).
    pub history_t_s: Vec<f64>,
    pub history_q: Vec<f64>,
}

/// The paper's impulsive impact (eq. 8, 27); `low` marks the modes that carry the rigid-body
/// collision (those below the cut-off).
pub fn impulsive(
    m: &ModalPoint,
    low: &[bool],
    ball: &BallSettings,
    bat_speed_mps: f64,
) -> ImpactResult {
    let mob: f64 = m
        .sigma_p
        .iter()
        .zip(low)
        .filter(|(_, l)| **l)
        .map(|(s, _)| s * s)
        .sum();
    let j = (1.0 + ball.restitution) * ball.mass_kg * bat_speed_mps / (1.0 + ball.mass_kg * mob);
    ImpactResult {
        ball_speed_mps: j / ball.mass_kg,
        impulse_ns: j,
        contact_duration_s: 0.0,
        peak_force_n: 0.0,
        steps: 0,
        separated: true,
        q: vec![0.0; m.sigma_p.len()],
        // eq. (26): ψ̇_n(0⁺) = J σ_n(p) / (ρA H_n) with the force opposing the swing.
        qdot: m.sigma_p.iter().map(|s| -j * s).collect(),
        history_t_s: vec![],
        history_q: vec![],
    }
}

/// The finite-duration spring–dashpot contact, integrated with the modes (RK4).
pub fn spring_dashpot(
    m: &ModalPoint,
    c: &ContactParams,
    bat_speed_mps: f64,
    record: bool,
) -> ImpactResult {
    let n = m.sigma_p.len();
    let w_max = m.omega_rad_s.iter().fold(0.0f64, |a, b| a.max(*b));
    let dt = contact_dt(c.contact_time_s, w_max);
    let zeta = m.damping_ratio;
    let (k, cc, mb) = (c.stiffness_n_per_m, c.damping_ns_per_m, c.ball_mass_kg);
    let v = bat_speed_mps;
    // State: [y_ball, v_ball, q_1..q_n, qd_1..qd_n]; time separate.
    let dim = 2 + 2 * n;
    let mut y = vec![0.0; dim];
    let deriv = |t: f64, y: &[f64], d: &mut [f64]| -> f64 {
        let mut ys = v * t;
        let mut vs = v;
        for i in 0..n {
            ys += m.sigma_p[i] * y[2 + i];
            vs += m.sigma_p[i] * y[2 + n + i];
        }
        let delta = ys - y[0];
        let f = k * delta + cc * (vs - y[1]);
        d[0] = y[1];
        d[1] = f / mb;
        for i in 0..n {
            let w = m.omega_rad_s[i];
            d[2 + i] = y[2 + n + i];
            d[2 + n + i] = -2.0 * zeta * w * y[2 + n + i] - w * w * y[2 + i] - f * m.sigma_p[i];
        }
        f
    };
    let compression = |t: f64, y: &[f64]| -> f64 {
        let mut ys = v * t;
        for i in 0..n {
            ys += m.sigma_p[i] * y[2 + i];
        }
        ys - y[0]
    };
    let (mut k1, mut k2, mut k3, mut k4) = (
        vec![0.0; dim],
        vec![0.0; dim],
        vec![0.0; dim],
        vec![0.0; dim],
    );
    let mut tmp = vec![0.0; dim];
    let mut t = 0.0;
    let mut peak = 0.0f64;
    let mut hist_t = Vec::new();
    let mut hist_q = Vec::new();
    if record {
        hist_t.push(0.0);
        hist_q.extend_from_slice(&y[2..2 + n]);
    }
    let max_steps = contact_step_cap(c.contact_time_s, w_max).min(CONTACT_STEP_BUDGET);
    let mut steps = 0usize;
    let mut separated = false;
    let mut end_t = 0.0;
    let mut prev = vec![0.0; dim];
    let mut d_prev = compression(0.0, &y);
    for _ in 0..max_steps {
        steps += 1;
        let f = deriv(t, &y, &mut k1);
        peak = peak.max(f);
        for i in 0..dim {
            tmp[i] = y[i] + 0.5 * dt * k1[i];
        }
        deriv(t + 0.5 * dt, &tmp, &mut k2);
        for i in 0..dim {
            tmp[i] = y[i] + 0.5 * dt * k2[i];
        }
        deriv(t + 0.5 * dt, &tmp, &mut k3);
        for i in 0..dim {
            tmp[i] = y[i] + dt * k3[i];
        }
        deriv(t + dt, &tmp, &mut k4);
        prev.copy_from_slice(&y);
        for i in 0..dim {
            y[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        t += dt;
        let d_now = compression(t, &y);
        if d_now <= 0.0 && t > 0.5 * dt {
            // Separation inside this step: interpolate linearly to δ = 0.
            let s = if d_prev > d_now {
                d_prev / (d_prev - d_now)
            } else {
                1.0
            };
            for i in 0..dim {
                y[i] = prev[i] + s * (y[i] - prev[i]);
            }
            end_t = t - dt + s * dt;
            separated = true;
            if record {
                hist_t.push(end_t);
                hist_q.extend_from_slice(&y[2..2 + n]);
            }
            break;
        }
        end_t = t;
        d_prev = d_now;
        if record {
            hist_t.push(t);
            hist_q.extend_from_slice(&y[2..2 + n]);
        }
    }
    ImpactResult {
        ball_speed_mps: y[1],
        impulse_ns: mb * y[1],
        contact_duration_s: end_t,
        peak_force_n: peak,
        steps,
        separated,
        q: y[2..2 + n].to_vec(),
        qdot: y[2 + n..].to_vec(),
        history_t_s: hist_t,
        history_q: hist_q,
    }
}

/// Amplitude of the free, damped vibration starting from (q0, q̇0):
/// q(t) = e^{−ζωt}(q0 cos ω_d t + (q̇0 + ζω q0)/ω_d sin ω_d t).
pub fn free_amplitude(q0: f64, qd0: f64, omega: f64, zeta: f64) -> f64 {
    let wd = omega * (1.0 - zeta * zeta).sqrt();
    let b = (qd0 + zeta * omega * q0) / wd;
    (q0 * q0 + b * b).sqrt()
}

/// The free, damped response at time `t` after (q0, q̇0).
pub fn free_response(q0: f64, qd0: f64, omega: f64, zeta: f64, t: f64) -> f64 {
    let wd = omega * (1.0 - zeta * zeta).sqrt();
    let b = (qd0 + zeta * omega * q0) / wd;
    let (s, c) = (wd * t).sin_cos();
    (-zeta * omega * t).exp() * (q0 * c + b * s)
}
