//! A control simulated and reported: the throw, the trajectory up to the release, and the
//! margin of every limit (8)-(11) and of the spring's fitted range checked pointwise.

#![allow(clippy::needless_range_loop)] // index loops mirror the equations

use super::{Controls, Margin, Solution, SolveError, Trajectory, validate_limits};
use crate::pitch::integrate::{Release, release_speed_angle, simulate_heun};
use crate::pitch::model::{NX, QM_DOT};
use crate::pitch::ocp::{EvalError, Mode, Ocp, tau_from_eta};
use crate::pitch::profile::{Limits, PitcherProfile};

/// Simulate given controls with Heun's method and report the throw, the margins of every
/// limit checked pointwise, and warnings (e.g. the spring leaving its fitted range).
pub fn simulate(
    profile: &PitcherProfile,
    controls: &Controls,
    limits: &Limits,
) -> Result<Solution, SolveError> {
    validate_limits(limits, profile.initial.tau0_nm)?;
    let ocp = Ocp::new(profile, limits, Mode::Lp);
    if controls.eta.len() != ocp.n {
        return Err(SolveError::Evaluation(format!(
            "{} torque increments given, the profile's grid has N = {}",
            controls.eta.len(),
            ocp.n
        )));
    }
    simulate_ocp(&ocp, controls)
}

pub(super) fn simulate_ocp(ocp: &Ocp, controls: &Controls) -> Result<Solution, SolveError> {
    let tau = tau_from_eta(ocp.tau0, &controls.eta);
    simulate_tau(ocp, &tau, controls.x_r_m, controls)
}

impl Solution {
    /// A placeholder for controls that cannot be simulated (never expected for an iterate).
    pub(super) fn unevaluable(controls: &Controls, why: String) -> Self {
        Solution {
            controls: controls.clone(),
            distance_m: f64::NAN,
            t_r_s: f64::NAN,
            x_r_m: controls.x_r_m,
            release_speed_mps: f64::NAN,
            release_angle_deg: f64::NAN,
            max_qm_dot: f64::NAN,
            max_tau: f64::NAN,
            max_power: f64::NAN,
            trajectory: Trajectory::default(),
            margins: Vec::new(),
            iterations: 0,
            converged: false,
            warnings: vec![format!("the controls cannot be simulated: {why}")],
            release_step: 0,
            release_beta: 0.0,
            forward_passes: 0,
            adjoint_passes: 0,
            start_label: String::new(),
            lp_tighten: [1.0, 1.0],
            stop_reason: why,
        }
    }
}

/// |q2| beyond which the forearm has folded back past the upper arm, rad. q2 is the elbow's
/// angle from the arm's extension line (Sec. 2.1): at ±π the forearm lies on the upper arm.
/// The model (A.1)–(A.8) has no elbow limit, so an optimum may pass it (measured: an exact
/// Q_max = 5 optimum at 29.6 m with q2 down to −3.24 rad); a real arm cannot.
const ELBOW_FOLDED_RAD: f64 = std::f64::consts::PI;

/// A warning if the elbow angle q2 of the samples (t, q2) passes ±[`ELBOW_FOLDED_RAD`], at its
/// largest |q2|.
fn elbow_fold_warning(q2: impl Iterator<Item = (f64, f64)>) -> Option<String> {
    let (t, q) = q2.max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))?;
    (q.abs() > ELBOW_FOLDED_RAD).then(|| {
        format!(
            "the elbow folds past 180° (q2 = {q:.2} rad at t = {t:.3} s): the forearm passes \
             through the upper arm, which the model allows and a real arm does not"
        )
    })
}

pub(super) fn simulate_tau(
    ocp: &Ocp,
    tau: &[f64],
    x_r: f64,
    controls: &Controls,
) -> Result<Solution, SolveError> {
    let m = &ocp.model;
    let tau = tau.to_vec();
    let fwd = simulate_heun(m, &ocp.x0, &tau, ocp.dt, x_r, true);
    let Some(Release {
        j,
        beta,
        t_r_s,
        state: th_r,
        ..
    }) = fwd.release.clone()
    else {
        return Err(SolveError::Evaluation(EvalError::NoRelease.to_string()));
    };
    let Some((jv, _)) = m.landing(x_r, &th_r) else {
        return Err(SolveError::Evaluation(EvalError::NoLanding.to_string()));
    };
    let dt = ocp.dt;
    let mut tr = Trajectory::default();
    for k in 0..=j {
        let s = &fwd.states[k];
        let (bx, by) = m.ball_position(s);
        tr.t_s.push(k as f64 * dt);
        tr.tau.push(tau[k]);
        tr.qm_dot.push(s[QM_DOT]);
        tr.power.push(tau[k] * s[QM_DOT]);
        tr.qm.push(s[0]);
        tr.q1.push(s[1]);
        tr.q2.push(s[2]);
        tr.q1_dot.push(s[4]);
        tr.q2_dot.push(s[5]);
        tr.ball_x_m.push(bx);
        tr.ball_y_m.push(by);
    }
    let lim = &ocp.limits;
    // pointwise checks on [0, t_r]: grid points 0..=j and the release state
    let mut pts: Vec<(f64, [f64; NX])> = (0..=j).map(|k| (k as f64 * dt, fwd.states[k])).collect();
    pts.push((t_r_s, th_r));
    let peak = |vals: &mut dyn Iterator<Item = (f64, f64)>| Margin::peak_abs(vals);
    let (qpk, qt) = peak(&mut pts.iter().map(|(t, s)| (*t, s[QM_DOT])));
    // power: both one-sided limits at every grid point (torque jumps there)
    let mut pw = Vec::new();
    for (k, s) in fwd.states[..=j].iter().enumerate() {
        pw.push((k as f64 * dt, tau[k] * s[QM_DOT]));
        if k > 0 {
            pw.push((k as f64 * dt, tau[k - 1] * s[QM_DOT]));
        }
    }
    pw.push((t_r_s, tau[j] * th_r[QM_DOT]));
    let (ppk, pt) = peak(&mut pw.into_iter());
    let (tpk, tt) = peak(&mut (0..=j).map(|k| (k as f64 * dt, tau[k])));
    let (rpk, rt) = peak(&mut (0..=j).map(|k| {
        let prev = if k == 0 { ocp.tau0 } else { tau[k - 1] };
        (k as f64 * dt, (tau[k] - prev) / dt)
    }));
    let (spk, st) = peak(&mut pts.iter().map(|(t, s)| (*t, s[0] - s[1])));
    let fitted = m.spring_range_rad;
    let margins = Margin::all(
        lim,
        fitted,
        [(qpk, qt), (ppk, pt), (tpk, tt), (rpk, rt), (spk, st)],
    );
    let mut warnings = Vec::new();
    if spk > fitted {
        warnings.push(format!(
            "|qm − q1| reaches {spk:.3} rad at t = {st:.3} s, outside the spring model's fitted \
             range {fitted} rad (eq. 43): the cubic spring is extrapolated there"
        ));
    }
    if let Some(w) = elbow_fold_warning(pts.iter().map(|(t, s)| (*t, s[2]))) {
        warnings.push(w);
    }
    for mg in &margins[..4] {
        if mg.margin < -1e-9 * mg.limit {
            warnings.push(format!(
                "{} peaks at {:.4} (limit {}) at t = {:.4} s",
                mg.name, mg.peak, mg.limit, mg.worst_time_s
            ));
        }
    }
    let (speed, angle) = release_speed_angle(m, &th_r);
    Ok(Solution {
        controls: controls.clone(),
        distance_m: -jv,
        t_r_s,
        x_r_m: x_r,
        release_speed_mps: speed,
        release_angle_deg: angle,
        max_qm_dot: qpk,
        max_tau: tpk,
        max_power: ppk,
        trajectory: tr,
        margins,
        iterations: 0,
        converged: false,
        warnings,
        release_step: j,
        release_beta: beta,
        forward_passes: 1,
        adjoint_passes: 0,
        start_label: String::new(),
        lp_tighten: ocp.lp_tighten,
        stop_reason: String::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::elbow_fold_warning;

    /// The warning names the sample with the largest |q2| once it passes ±π, and only then.
    #[test]
    fn an_elbow_folded_past_180_degrees_is_warned_about() {
        let q2 = |v: &[f64]| {
            let samples: Vec<(f64, f64)> = v
                .iter()
                .enumerate()
                .map(|(k, q)| (0.1 * k as f64, *q))
                .collect();
            elbow_fold_warning(samples.into_iter())
        };
        assert_eq!(q2(&[]), None);
        assert_eq!(
            q2(&[0.0, -2.53, 0.88]),
            None,
            "the shipped exact Q_max 5 row's range"
        );
        assert_eq!(
            q2(&[0.0, std::f64::consts::PI, -3.0]),
            None,
            "folded flat, not past"
        );
        let w = q2(&[0.0, -3.2447, 3.15, 1.6]).expect("past −π");
        assert!(w.contains("q2 = -3.24 rad at t = 0.100 s"), "{w}");
        let w = q2(&[0.5, 3.3]).expect("past +π");
        assert!(w.contains("q2 = 3.30 rad at t = 0.100 s"), "{w}");
    }
}
