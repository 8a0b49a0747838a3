//! Table 2: every row solved (continuation in Q_max, the documented multi-start), the original
//! limits checked pointwise on the returned solution, and the distance checked against the
//! paper *and* against an independent re-simulation (RK4 with 8 sub-steps per Δt, its own
//! release detection) of the returned torque profile. Row 1's shape against Fig. 4–6.
use swinglab::pitch::model::{Model, State};
use swinglab::pitch::ocp::tau_from_eta;
use swinglab::pitch::solver::{PAPER_TABLE2, TABLE2_QMAX, solve_table};
use swinglab::pitch::{PitcherProfile, Solution, SolveOptions};

fn profile() -> PitcherProfile {
    PitcherProfile::load(&swinglab::profile::resolve("dlr-pitcher", "pitchers")).unwrap()
}

/// Independent re-simulation: classical RK4, `sub` sub-steps per torque interval, first
/// admissible crossing of x = x_r (toward −x, rising) with linear interpolation, then (7).
/// Returns (distance, max|q̇m|, max|τ q̇m|, max|qm − q1|) up to the release.
fn resimulate(
    m: &Model,
    x0: &State,
    tau: &[f64],
    dt: f64,
    x_r: f64,
    sub: usize,
) -> (f64, f64, f64, f64) {
    let h = dt / sub as f64;
    let rk4 = |th: &State, t: f64| {
        let add = |a: &State, k: &State, f: f64| {
            let mut o = *a;
            for i in 0..6 {
                o[i] += f * k[i];
            }
            o
        };
        let k1 = m.rhs(th, t);
        let k2 = m.rhs(&add(th, &k1, h / 2.0), t);
        let k3 = m.rhs(&add(th, &k2, h / 2.0), t);
        let k4 = m.rhs(&add(th, &k3, h), t);
        let mut o = *th;
        for i in 0..6 {
            o[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        o
    };
    let pos = |s: &State| {
        let (a, b) = (s[1], s[1] + s[2]);
        (
            m.l1 * a.cos() + m.l2 * b.cos(),
            m.l1 * a.sin() + m.l2 * b.sin(),
        )
    };
    let (mut qd, mut pw, mut sp) = (0.0f64, 0.0f64, 0.0f64);
    let mut th = *x0;
    for &t in tau {
        for _ in 0..sub {
            let next = rk4(&th, t);
            let (p0, p1) = (pos(&th), pos(&next));
            qd = qd.max(th[3].abs());
            pw = pw.max((t * th[3]).abs());
            sp = sp.max((th[0] - th[1]).abs());
            if p0.0 >= x_r && p1.0 < x_r && p1.1 >= p0.1 {
                let b = (x_r - p0.0) / (p1.0 - p0.0);
                let mut r = th;
                for i in 0..6 {
                    r[i] = (1.0 - b) * th[i] + b * next[i];
                }
                qd = qd.max(r[3].abs());
                pw = pw.max((t * r[3]).abs());
                let (_, y) = pos(&r);
                let (a, c) = (r[1], r[1] + r[2]);
                let vx = -m.l1 * a.sin() * r[4] - m.l2 * c.sin() * (r[4] + r[5]);
                let vy = m.l1 * a.cos() * r[4] + m.l2 * c.cos() * (r[4] + r[5]);
                let g = m.g;
                let j = x_r + vx / g * (vy + (vy * vy + 2.0 * g * y).sqrt());
                return (-j, qd, pw, sp);
            }
            th = next;
        }
    }
    panic!("re-simulation never released the ball");
}

fn check_row(p: &PitcherProfile, q: f64, s: &Solution, paper_d: f64) {
    let lim = &p.limits;
    let margin = |n: &str| s.margins.iter().find(|m| m.name == n).unwrap().clone();
    // original limits, pointwise on the returned (Heun) solution
    assert!(
        margin("qm_dot").peak <= q,
        "Q_max {q}: max|q̇m| = {}",
        margin("qm_dot").peak
    );
    assert!(
        margin("power").peak <= lim.power_max_w,
        "Q_max {q}: max|τq̇m| = {}",
        margin("power").peak
    );
    assert!(margin("tau").peak <= lim.tau_max_nm);
    assert!(margin("tau_rate").peak <= lim.tau_rate_max_nm_per_s * (1.0 + 1e-9));
    assert!(
        margin("spring_range").peak <= 0.25,
        "spring {}",
        margin("spring_range").peak
    );
    assert!(
        s.distance_m >= 0.98 * paper_d,
        "Q_max {q}: D = {} vs paper {paper_d}",
        s.distance_m
    );
    // independent re-simulation of the returned torque profile
    let m = Model::new(&p.arm);
    let i = &p.initial;
    let x0 = [i.qm_rad, i.q1_rad, i.q2_rad, 0.0, 0.0, 0.0];
    let tau = tau_from_eta(i.tau0_nm, &s.controls.eta);
    let (d, qd, pw, sp) = resimulate(&m, &x0, &tau, p.discretisation.dt_s, s.controls.x_r_m, 8);
    eprintln!(
        "Q_max {q}: D {:.3} (RK4 re-sim {d:.3}, paper {paper_d}), max|q̇m| {qd:.3}, max|P| {pw:.1}, max|δ| {sp:.3}",
        s.distance_m
    );
    assert!(
        (d - s.distance_m).abs() < 0.01 * s.distance_m,
        "re-simulation {d} vs {}",
        s.distance_m
    );
    assert!(
        d >= 0.98 * paper_d,
        "re-simulated D {d} below 98 % of the paper's {paper_d}"
    );
    // the fine re-simulation sees the limits too (1 % for the Heun-vs-RK4 discretisation gap)
    assert!(qd <= q * 1.01, "re-sim max|q̇m| {qd} > Q_max {q}");
    assert!(pw <= lim.power_max_w * 1.01, "re-sim max power {pw}");
    assert!(sp <= 0.25 * 1.01, "re-sim spring {sp}");
    // an elbow folded past 180° (the forearm through the upper arm: the model has no elbow
    // limit) is warned about on exactly the rows whose trajectory does it
    let folded = s
        .trajectory
        .q2
        .iter()
        .any(|q2| q2.abs() > std::f64::consts::PI);
    let warned = s
        .warnings
        .iter()
        .any(|w| w.contains("the elbow folds past 180°"));
    assert_eq!(folded, warned, "Q_max {q}: warnings {:?}", s.warnings);
}

#[test]
fn table2_rows_reproduced_with_limits_met_and_row1_shape() {
    let p = profile();
    // each row is handed out as it is solved (what `pitch table | head` prints at once)
    let mut handed: Vec<(f64, f64)> = Vec::new();
    let rows = solve_table(
        &p,
        &p.limits,
        &TABLE2_QMAX,
        SolveOptions::default(),
        &mut |_| {},
        &mut |(q, s, _)| handed.push((*q, s.distance_m)),
        &mut |_| {},
    )
    .unwrap();
    let returned: Vec<(f64, f64)> = rows.iter().map(|(q, s, _)| (*q, s.distance_m)).collect();
    assert_eq!(handed, returned, "rows handed out in order, as returned");
    for ((q, s, _), paper) in rows.iter().zip(PAPER_TABLE2.iter()) {
        check_row(&p, *q, s, paper[6]);
    }
    // row 1 against the text of Sec. 4 and Fig. 4–6
    let s = &rows[0].1;
    eprintln!(
        "row 1: t_r {:.3} s, x_r {:.3} m, |v| {:.3} m/s, angle {:.2}°, D {:.3} m (paper 0.843, 0.506, 11.36, 40.82, 13.25)",
        s.t_r_s, s.x_r_m, s.release_speed_mps, s.release_angle_deg, s.distance_m
    );
    assert!((s.x_r_m - 0.506).abs() < 0.03, "x_r {}", s.x_r_m);
    assert!(
        (s.release_speed_mps - 11.36).abs() < 0.03 * 11.36,
        "speed {}",
        s.release_speed_mps
    );
    assert!(
        (s.release_angle_deg - 40.82).abs() < 2.0,
        "angle {}",
        s.release_angle_deg
    );
    assert!((s.t_r_s - 0.843).abs() < 0.1 * 0.843, "t_r {}", s.t_r_s);
    let t = &s.trajectory;
    // backswing: the ball first moves away from the throwing direction (+x), q1 falls, and
    // the turn (minimum of q1) comes after roughly two thirds of the motion
    let kmin = (0..t.q1.len())
        .min_by(|&a, &b| t.q1[a].total_cmp(&t.q1[b]))
        .unwrap();
    let frac = t.t_s[kmin] / s.t_r_s;
    eprintln!(
        "row 1: backswing turns at {:.2} of t_r, q1 min {:.3} rad",
        frac, t.q1[kmin]
    );
    assert!(
        t.q1[kmin] < t.q1[0] - 0.5,
        "no backswing: q1 min {} vs start {}",
        t.q1[kmin],
        t.q1[0]
    );
    assert!(
        (0.5..0.85).contains(&frac),
        "backswing ends at {frac} of t_r"
    );
    // motor speed: down to about −Q_max first, then up to about +Q_max before the release
    let qmin = t.qm_dot.iter().cloned().fold(f64::INFINITY, f64::min);
    let qmax = t.qm_dot.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    assert!(
        qmin < -0.9 * 3.787 && qmax > 0.9 * 3.787,
        "q̇m range {qmin}..{qmax}"
    );
    let kq = t.qm_dot.iter().position(|v| *v == qmin).unwrap();
    let kp = t.qm_dot.iter().position(|v| *v == qmax).unwrap();
    assert!(kq < kp, "the negative phase must come first");
    // the method converges on every row (scaled Clarke stationarity ≤ 1e-2 m/Nm,
    // complementarity ≤ 1e-5, see `SolveOptions::tolerance`)
    let conv = rows.iter().filter(|r| r.1.converged).count();
    for (q, s, _) in &rows {
        eprintln!("Q_max {q}: converged {} ({})", s.converged, s.stop_reason);
    }
    assert!(
        conv == rows.len(),
        "only {conv} of {} rows converged",
        rows.len()
    );
    // row 9 ≥ row 8 by continuation (the paper's row 9 is a local optimum)
    assert!(rows[6].1.distance_m >= rows[5].1.distance_m - 1e-9);
}

/// Every limit met pointwise (to 1e-9 of the limit) by the solution's own simulation.
fn assert_meets_limits(s: &Solution) {
    for m in &s.margins {
        assert!(
            m.margin >= -1e-9 * m.limit,
            "{} peaks at {} > {}",
            m.name,
            m.peak,
            m.limit
        );
    }
}

#[test]
fn exact_mode_meets_the_pointwise_limits_and_throws_at_least_as_far_as_lp() {
    let p = profile();
    let lp =
        swinglab::pitch::solve(&p, &p.limits, None, SolveOptions::default(), &mut |_| {}).unwrap();
    let opts = SolveOptions {
        exact: true,
        max_iterations: 60,
        ..SolveOptions::default()
    };
    let ex = swinglab::pitch::solve(&p, &p.limits, Some(&lp.controls), opts, &mut |_| {}).unwrap();
    eprintln!(
        "row 1: Lᵖ {:.3} m, exact (60 iterations) {:.3} m",
        lp.distance_m, ex.distance_m
    );
    assert_meets_limits(&ex);
    assert!(
        ex.distance_m >= lp.distance_m - 1e-6,
        "exact {} < Lᵖ {}",
        ex.distance_m,
        lp.distance_m
    );
    // q̇m rides on its limit in exact mode (the Lᵖ heuristic keeps it below)
    let q = ex.margins.iter().find(|m| m.name == "qm_dot").unwrap();
    assert!(q.peak > 0.995 * 3.787, "exact mode q̇m peak {}", q.peak);
}

/// Exact mode converges where its plain L-BFGS steps stalled (Q_max = 7: stationarity ~9 at
/// μ = 1e-4, stopped by the objective-stall test): from the Lᵖ optimum of the row, the
/// truncated-Newton run reaches the convergence test, meets every limit pointwise and throws
/// at least as far as its start (the method is feasible: the start meets the limits, and the
/// run keeps them).
#[test]
fn exact_mode_converges_at_q_max_7_from_its_lp_optimum() {
    let p = profile();
    let mut lim = p.limits.clone();
    lim.qm_dot_max_rad_s = 7.0;
    let lp = swinglab::pitch::solve(&p, &lim, None, SolveOptions::default(), &mut |_| {}).unwrap();
    let start = swinglab::pitch::simulate(&p, &lp.controls, &lim).unwrap();
    assert_meets_limits(&start); // the Lᵖ optimum (repaired) is a feasible start
    let opts = SolveOptions {
        exact: true,
        ..SolveOptions::default()
    };
    let ex = swinglab::pitch::solve(&p, &lim, Some(&lp.controls), opts, &mut |_| {}).unwrap();
    eprintln!(
        "Q_max 7: Lᵖ optimum {:.3} m, exact {:.3} m in {} iterations ({})",
        start.distance_m, ex.distance_m, ex.iterations, ex.stop_reason
    );
    assert!(ex.converged, "not converged: {}", ex.stop_reason);
    assert_meets_limits(&ex);
    assert!(
        ex.distance_m >= start.distance_m - 1e-6,
        "exact {} < its start {}",
        ex.distance_m,
        start.distance_m
    );
}

/// Exact mode without a start above the profile's Q_max starts from the farther of two Lᵖ
/// optima, the continuation's and the standard starts' at that limit. At Q_max 5 they are
/// different optima (20.04 m and 20.23 m); from the continuation's the exact run ended at
/// 20.92 m, from the standard starts' it reaches 21.17 m (an independent IPOPT solve of the
/// same exact problem found 21.7 m).
#[test]
fn exact_mode_at_q_max_5_starts_from_the_farther_lp_optimum() {
    let p = profile();
    let mut lim = p.limits.clone();
    lim.qm_dot_max_rad_s = 5.0;
    let lp_chain =
        swinglab::pitch::solve(&p, &lim, None, SolveOptions::default(), &mut |_| {}).unwrap();
    let cold = swinglab::pitch::solver::solve_with_starts(
        &p,
        &lim,
        Some(swinglab::pitch::solver::standard_starts(
            &swinglab::pitch::ocp::Ocp::new(&p, &lim, swinglab::pitch::ocp::Mode::Lp),
        )),
        SolveOptions::default(),
        &mut |_| {},
    )
    .unwrap();
    assert!(lp_chain.converged && cold.converged);
    eprintln!(
        "Q_max 5 Lᵖ: continuation {:.3} m, standard starts {:.3} m",
        lp_chain.distance_m, cold.distance_m
    );
    let opts = SolveOptions {
        exact: true,
        ..SolveOptions::default()
    };
    let ex = swinglab::pitch::solve(&p, &lim, None, opts, &mut |_| {}).unwrap();
    eprintln!(
        "Q_max 5 exact: {:.3} m in {} iterations from {} ({})",
        ex.distance_m, ex.iterations, ex.start_label, ex.stop_reason
    );
    let farther = lp_chain.distance_m.max(cold.distance_m);
    assert!(ex.converged, "not converged: {}", ex.stop_reason);
    assert_meets_limits(&ex);
    assert!(
        ex.distance_m >= farther - 1e-6,
        "exact {} < the farther Lᵖ optimum {farther}",
        ex.distance_m
    );
    // above the 20.92 m the continuation's start gave (margin for rounding: the path of a
    // solve rests on it)
    assert!(ex.distance_m >= 21.0, "exact {} m", ex.distance_m);
}
