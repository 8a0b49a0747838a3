//! Heun's method (22), the ball's kinematics, release detection (27)-(28) and the distance (7).
//!
//! Torque convention: `tau[k]` is held over [t_k, t_{k+1}) (the paper's τ_{k+1}, eq. 21), so the
//! step from Θ_k to Θ_{k+1} uses `tau[k]`.

#![allow(clippy::needless_range_loop)] // index loops mirror the equations

use super::model::{Model, NX, State, Trig, trig};

/// One Heun step (22b)-(22c); returns (Θ_{k+1}, Θ̃_{k+1}).
pub fn heun_step(model: &Model, th: &State, tau: f64, dt: f64) -> (State, State) {
    let (next, tilde, _) = heun_step_with(model, th, &trig(th), tau, dt);
    (next, tilde)
}

/// [`heun_step`] with Θ_k's [`Trig`] given; also returns Θ̃_{k+1}'s.
fn heun_step_with(
    model: &Model,
    th: &State,
    t_th: &Trig,
    tau: f64,
    dt: f64,
) -> (State, State, Trig) {
    let f0 = model.rhs_with(th, tau, t_th);
    let mut tilde = [0.0; NX];
    for i in 0..NX {
        tilde[i] = th[i] + dt * f0[i]; // eq. (22b)
    }
    let t_tilde = trig(&tilde);
    let f1 = model.rhs_with(&tilde, tau, &t_tilde);
    let mut next = [0.0; NX];
    for i in 0..NX {
        next[i] = th[i] + 0.5 * dt * (f0[i] + f1[i]); // eq. (22c)
    }
    (next, tilde, t_tilde)
}

/// Where and when the ball crosses the release line (27)-(28).
#[derive(Clone, Debug, PartialEq)]
pub struct Release {
    /// Last grid index before the crossing, eq. (27).
    pub j: usize,
    /// Interpolation weight β of (28), in [0, 1).
    pub beta: f64,
    /// t_r = t_j + β Δt.
    pub t_r_s: f64,
    /// θ_r = (1 − β) Θ_j + β Θ_{j+1} (ERRATA 7: the printed weights are swapped).
    pub state: State,
    /// x_{j+1} − x_j (negative: the ball moves toward −x).
    pub dx_m: f64,
}

/// A forward pass: states on the grid up to the release (or the horizon).
#[derive(Clone, Debug)]
pub struct Forward {
    /// Θ_0 ..= Θ_last (last = j + 2 when released and stopped after the release: the step after
    /// the crossing is needed by the interpolated rising condition).
    pub states: Vec<State>,
    /// Θ̃_k of (22b) for k = 1..=last (index k − 1).
    pub tilde: Vec<State>,
    /// The ball's position (x, y) at every Θ_k of `states`.
    pub pos: Vec<(f64, f64)>,
    /// [`Trig`] of Θ_k and of Θ̃_{k+1} for every step taken (index k), for the adjoint.
    pub trig: Vec<Trig>,
    pub trig_tilde: Vec<Trig>,
    pub release: Option<Release>,
}

/// Does the ball cross x = x_r between grid points k and k+1 moving toward −x while rising?
/// Eq. (27): x_r − x_k ≤ 0, x_r − x_{k+1} > 0, y_{k+1} − y_k ≥ 0 (ERRATA 6: toward −x).
pub fn crosses(x_r: f64, (xk, yk): (f64, f64), (xk1, yk1): (f64, f64)) -> bool {
    x_r - xk <= 0.0 && x_r - xk1 > 0.0 && yk1 - yk >= 0.0
}

/// Integrate with Heun's method. The release is the *first* admissible crossing of x = x_r
/// (27) over the whole horizon (ERRATA 9). With `stop_at_release` the pass stops at Θ_{j+2}.
pub fn simulate_heun(
    model: &Model,
    x0: &State,
    tau: &[f64],
    dt: f64,
    x_r: f64,
    stop_at_release: bool,
) -> Forward {
    let n = tau.len();
    let mut states = Vec::with_capacity(n + 1);
    let mut tilde = Vec::with_capacity(n);
    states.push(*x0);
    let mut release: Option<Release> = None;
    let mut pos = model.ball_position(x0);
    let mut positions = Vec::with_capacity(n + 1);
    let mut trigs = Vec::with_capacity(n);
    let mut trigs_tilde = Vec::with_capacity(n);
    positions.push(pos);
    let mut t_k = trig(x0);
    for (k, &tk) in tau.iter().enumerate() {
        if stop_at_release && release.as_ref().is_some_and(|r| k >= r.j + 2) {
            break;
        }
        let (next, til, t_til) = heun_step_with(model, &states[k], &t_k, tk, dt);
        trigs.push(t_k);
        trigs_tilde.push(t_til);
        // Θ_{k+1}'s trigonometry serves its ball position and the next step
        t_k = trig(&next);
        let pos1 = model.ball_position_with(&next, t_k[0], t_k[1]);
        positions.push(pos1);
        states.push(next);
        tilde.push(til);
        if release.is_none() && crosses(x_r, pos, pos1) {
            let dx = pos1.0 - pos.0;
            let beta = (x_r - pos.0) / dx; // eq. (28)
            let a = &states[k];
            let b = &states[k + 1];
            let mut st = [0.0; NX];
            for i in 0..NX {
                st[i] = (1.0 - beta) * a[i] + beta * b[i]; // ERRATA 7
            }
            release = Some(Release {
                j: k,
                beta,
                t_r_s: (k as f64 + beta) * dt,
                state: st,
                dx_m: dx,
            });
        }
        pos = pos1;
    }
    Forward {
        states,
        tilde,
        pos: positions,
        trig: trigs,
        trig_tilde: trigs_tilde,
        release,
    }
}

/// The first segment k of `pos` whose ball crosses the release line `x_r` by (27).
pub fn first_crossing(pos: &[(f64, f64)], x_r: f64) -> Option<usize> {
    (0..pos.len().saturating_sub(1)).find(|&k| crosses(x_r, pos[k], pos[k + 1]))
}

/// The pass `simulate_heun(model, x0, tau, dt, x_r, true)` makes, cut from `full`, the pass
/// of the same torques over the whole horizon (`simulate_heun(.., f64::NAN, false)`): the
/// release line only decides where a pass stops (27)-(28), not its states, so the two are the
/// same numbers. A search over release lines for one torque thus integrates once.
pub fn cut_at_release(full: &Forward, x_r: f64, dt: f64) -> Forward {
    cut_at_crossing(full, first_crossing(&full.pos, x_r), x_r, dt)
}

/// [`cut_at_release`] with its [`first_crossing`] `k` known (`None`: the whole pass).
pub fn cut_at_crossing(full: &Forward, k: Option<usize>, x_r: f64, dt: f64) -> Forward {
    let n = full.states.len() - 1;
    let pos = &full.pos;
    let release = k.map(|k| {
        let dx = pos[k + 1].0 - pos[k].0;
        let beta = (x_r - pos[k].0) / dx; // eq. (28)
        let a = &full.states[k];
        let b = &full.states[k + 1];
        let mut st = [0.0; NX];
        for i in 0..NX {
            st[i] = (1.0 - beta) * a[i] + beta * b[i]; // ERRATA 7
        }
        Release {
            j: k,
            beta,
            t_r_s: (k as f64 + beta) * dt,
            state: st,
            dx_m: dx,
        }
    });
    // steps taken: up to Θ_{j+2} after a release, else the whole horizon
    let steps = release.as_ref().map_or(n, |r| (r.j + 2).min(n));
    Forward {
        states: full.states[..=steps].to_vec(),
        tilde: full.tilde[..steps].to_vec(),
        pos: full.pos[..=steps].to_vec(),
        trig: full.trig[..steps].to_vec(),
        trig_tilde: full.trig_tilde[..steps].to_vec(),
        release,
    }
}

/// Ballistic flight of the ball after release (no drag): position at time `t` after release.
pub fn ballistic_position(g: f64, (x, y): (f64, f64), (vx, vy): (f64, f64), t: f64) -> (f64, f64) {
    (x + vx * t, y + vy * t - 0.5 * g * t * t)
}

/// Release speed |v_b| (m/s) and angle above the horizontal, measured in the throwing direction
/// (−x), in degrees.
pub fn release_speed_angle(model: &Model, th: &State) -> (f64, f64) {
    let (vx, vy) = model.ball_velocity(th);
    ((vx * vx + vy * vy).sqrt(), vy.atan2(-vx).to_degrees())
}
