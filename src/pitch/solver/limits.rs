//! The limits (8)-(11) a solve accepts.

use super::SolveError;
use crate::pitch::profile::Limits;

/// Reject nonsensical limits with a clear reason.
pub fn validate_limits(limits: &Limits, tau0: f64) -> Result<(), SolveError> {
    let bad = |what: &str, v: f64, exp: &str| {
        Err(SolveError::InvalidLimits(format!(
            "{what} = {v}: expected {exp}"
        )))
    };
    if !(limits.qm_dot_max_rad_s.is_finite() && limits.qm_dot_max_rad_s > 0.0) {
        return bad(
            "Q_max",
            limits.qm_dot_max_rad_s,
            "a motor speed limit > 0 rad/s (with Q_max = 0 the motor cannot move and no throw exists)",
        );
    }
    if !(limits.power_max_w.is_finite() && limits.power_max_w > 0.0) {
        return bad("P_max", limits.power_max_w, "a power limit > 0 W");
    }
    if !(limits.tau_max_nm.is_finite() && limits.tau_max_nm > tau0.abs()) {
        return bad(
            "τ̄",
            limits.tau_max_nm,
            &format!("a torque limit > |τ0| = {}", tau0.abs()),
        );
    }
    if !(limits.tau_rate_max_nm_per_s.is_finite() && limits.tau_rate_max_nm_per_s > 0.0) {
        return bad(
            "C_τ",
            limits.tau_rate_max_nm_per_s,
            "a torque rate limit > 0 Nm/s",
        );
    }
    if let Some(r) = limits.spring_range_rad
        && !(r.is_finite() && r > 0.0)
    {
        return bad("spring range", r, "an angle > 0 rad");
    }
    Ok(())
}
