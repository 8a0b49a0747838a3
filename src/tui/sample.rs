//! Synthetic, clearly fake view data (closed-form curves, no physics) for the frame-time
//! benchmark and for layout tests that must not depend on the engine. The engine-backed tests
//! (tests/tui_*.rs) draw real sessions.

use super::app::App;
use super::theme::Theme;
use super::view::{HitRow, HitSignals, PitcherView};
use crate::pitch::{Controls, Limits, Margin, Progress, Solution, Trajectory};
use crate::session::hitter::FitSummary;
use std::sync::Arc;

/// An app with 9 hits (4096-sample signals), a fit, and a pitcher solution of 400 samples.
pub fn sample_app(theme: Theme) -> App {
    let mut app = App::new(theme);
    let h = &mut app.hitter;
    h.profile = "bats/sample".into();
    h.seed = 7;
    h.range_start_m = 0.55;
    h.range_length_m = 0.3;
    h.alpha = 1.0;
    h.cutoff_hz = 300.0;
    h.modes_hz = vec![180.0, 520.0, 1010.0];
    let xs = [0.0, 0.3, 0.1, 0.16, 0.14, 0.15, 0.152, 0.149, 0.151];
    for (i, x) in xs.iter().enumerate() {
        let cost = 4.0 * (x - 0.15) * (x - 0.15) - 0.9 + 0.01 * (i as f64).sin();
        h.hits.push(HitRow {
            swing: i + 1,
            x_m: *x,
            p_m: 0.55 + x,
            joint_velocity_rad_s: 1.57,
            jerk: 1e-3 * (1.0 + x),
            tau_ratio: 0.9 - x,
            tau_total: 2.0,
            cost,
            ball_speed_mps: 20.0 - 30.0 * (x - 0.15).abs(),
        });
        let n = 4096;
        let rate = 10_000.0;
        let torque: Vec<f64> = (0..n)
            .map(|k| {
                let t = k as f64 / rate;
                (-t * 30.0).exp() * (2.0 * std::f64::consts::PI * 180.0 * t).sin()
            })
            .collect();
        let angle: Vec<f64> = (0..n).map(|k| 0.001 * k as f64 / rate).collect();
        let freq: Vec<f64> = (0..n / 2).map(|k| k as f64 * rate / n as f64).collect();
        let power: Vec<f64> = freq
            .iter()
            .map(|f| 1.0 / (1.0 + ((f - 180.0) / 10.0).powi(2)) + 1e-6)
            .collect();
        h.signals.push(HitSignals {
            rate_hz: rate,
            t0_s: 0.0,
            torque_nm: torque,
            angle_rad: angle,
            freq_hz: freq,
            power,
            cutoff_hz: 300.0,
        });
    }
    h.fit = Some(FitSummary {
        coefficients: [0.0, 4.0, -1.2, 4.0 * 0.0225 - 0.9],
        x_min_m: 0.15,
        p_min_m: 0.70,
    });
    h.next_x_m = Some(0.15);
    h.converged = true;
    h.prepare(Some(8));

    let p: &mut PitcherView = &mut app.pitcher;
    p.profile = "pitchers/sample".into();
    p.limits = Limits {
        tau_max_nm: 180.0,
        tau_rate_max_nm_per_s: 1000.0,
        qm_dot_max_rad_s: 3.7,
        power_max_w: 270.0,
        spring_range_rad: None,
    };
    p.link_lengths_m = (0.6, 0.5);
    let n = 400;
    let tr = 0.843;
    let t: Vec<f64> = (0..n).map(|i| tr * i as f64 / (n - 1) as f64).collect();
    let tau: Vec<f64> = t.iter().map(|t| 90.0 * (7.0 * t).sin()).collect();
    let qm_dot: Vec<f64> = t.iter().map(|t| 3.6 * (5.0 * t).sin()).collect();
    let power: Vec<f64> = tau.iter().zip(&qm_dot).map(|(a, b)| a * b).collect();
    let q1: Vec<f64> = t.iter().map(|t| -1.5 + 2.0 * t / tr).collect();
    let q2: Vec<f64> = t.iter().map(|t| 0.5 * (4.0 * t).sin()).collect();
    let bx: Vec<f64> = q1
        .iter()
        .zip(&q2)
        .map(|(a, b)| 0.6 * a.cos() + 0.5 * (a + b).cos())
        .collect();
    let by: Vec<f64> = q1
        .iter()
        .zip(&q2)
        .map(|(a, b)| 0.6 * a.sin() + 0.5 * (a + b).sin() + 1.2)
        .collect();
    let x_r_m = *bx.last().unwrap_or(&0.0);
    let margin = |name: &str, limit: f64, peak: f64, worst_time_s: f64| Margin {
        name: name.into(),
        limit,
        peak,
        margin: limit - peak,
        worst_time_s,
    };
    p.solution = Some(Arc::new(Solution {
        controls: Controls {
            eta: Vec::new(),
            x_r_m,
        },
        distance_m: 18.9,
        t_r_s: tr,
        x_r_m,
        release_speed_mps: 13.0,
        release_angle_deg: 40.0,
        max_qm_dot: 3.6,
        max_tau: 90.0,
        max_power: 250.0,
        iterations: 40,
        converged: true,
        trajectory: Trajectory {
            t_s: t,
            tau,
            qm_dot,
            power,
            q1,
            q2,
            ball_x_m: bx,
            ball_y_m: by,
            ..Default::default()
        },
        margins: vec![
            margin("qm_dot", 3.7, 3.6, 0.31),
            margin("power", 270.0, 250.0, 0.8),
            margin("tau", 180.0, 90.0, 0.22),
            margin("tau_rate", 1000.0, 630.0, 0.0),
        ],
        warnings: vec![],
        release_step: n - 1,
        release_beta: 0.0,
        forward_passes: 0,
        adjoint_passes: 0,
        start_label: "sample".into(),
        lp_tighten: [1.0, 1.0],
        stop_reason: "converged".into(),
    }));
    let progress: Vec<Progress> = (1..=40)
        .map(|i| Progress {
            iteration: i,
            objective: -18.9 + 10.0 / i as f64,
            distance_m: 18.9 - 10.0 / i as f64,
            constraint_violation: 1.0 / (i * i) as f64,
            step_size: 0.5,
            forward_passes: i,
            adjoint_passes: i,
            mu: 0.1 / i as f64,
            kkt_error: 1.0 / i as f64,
            ..Default::default()
        })
        .collect();
    p.push_progress(&progress);
    p.status = "converged".into();
    p.prepare();
    p.prepare_progress(None);
    app
}
