//! The engine in-process: events, determinism, the constant-energy swing, the controller's
//! use of every hit, and the pitcher's worker thread (progress events, cancel, warm start).

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use swinglab::session::files::fs_loader;
use swinglab::session::{Command, Engine, Event, EventKind, Param};

fn engine() -> (Engine, Arc<Mutex<Vec<Event>>>) {
    let mut e = Engine::new(fs_loader());
    let log = Arc::new(Mutex::new(Vec::new()));
    let l = log.clone();
    e.subscribe(Box::new(move |ev: &Event| {
        l.lock().unwrap().push(ev.clone())
    }));
    (e, log)
}

fn cmd(e: &mut Engine, line: &str) {
    let c = Command::parse(line).unwrap();
    e.handle(&c).unwrap_or_else(|err| panic!("{line}: {err}"));
    e.wait().unwrap_or_else(|err| panic!("{line}: {err}"));
}

#[test]
fn events_are_stamped_on_the_rigs_clock_and_commands_come_first() {
    let (mut e, log) = engine();
    cmd(&mut e, "profile bats/wood-rod");
    cmd(&mut e, "swing 2");
    let log = log.lock().unwrap();
    let names: Vec<&str> = log.iter().map(|e| e.name()).collect();
    assert_eq!(
        names,
        [
            "command",
            "rig",
            "session",
            "command",
            "motion_started",
            "hit",
            "motion_started",
            "hit"
        ]
    );
    // The simulated rig's clock: each swing takes its modelled duration (3 s by default), the
    // hit is stamped at the swing's end, the next swing starts there.
    let swing_ns = (swinglab::rig::sim::DEFAULT_SWING_DURATION_S * 1e9) as u64;
    let t: Vec<u64> = log.iter().map(|e| e.t_ns).collect();
    assert_eq!(t, [0, 0, 0, 0, 0, swing_ns, swing_ns, 2 * swing_ns]);
    let EventKind::Hit(h) = &log[5].kind else {
        panic!("{:?}", log[5])
    };
    assert_eq!((h.times.start_ns, h.times.end_ns), (0, swing_ns));
    let last = h.times.sample_ns(h.torque_nm.len() - 1, h.rate_hz);
    assert!(h.times.t0_ns > 0 && last < swing_ns, "{:?} {last}", h.times);
}

#[test]
fn every_swing_brings_the_same_energy_and_p_is_range_start_plus_x() {
    let (mut e, _) = engine();
    cmd(&mut e, "profile bats/wood-rod");
    cmd(&mut e, "swing 5");
    let h = e.hitter().unwrap();
    let energy = h.rig_summary.swing_energy_j;
    assert!(energy > 0.0);
    // x = 0 gets the reference velocity (π/2 in the paper, the profile's value here).
    assert!(
        (h.hits[0].joint_velocity_rad_s - h.profile.swing.reference_velocity_rad_s).abs() < 1e-12
    );
    for r in &h.hits {
        assert!((r.p_m - (h.profile.range_start_m + r.x_m)).abs() < 1e-12);
        let z = h.inertia.inertia_at(r.x_m);
        let e_kin = 0.5 * z * r.joint_velocity_rad_s.powi(2);
        assert!(
            (e_kin - energy).abs() < 1e-9 * energy,
            "{e_kin} vs {energy}"
        );
        assert!(r.torque_nm.len() > 10 && r.torque_nm.len() == r.angle_rad.len());
        assert!(!r.spectrum_power.is_empty());
    }
}

#[test]
fn the_fit_uses_every_hit_and_the_next_hit_goes_to_its_minimum() {
    let (mut e, _) = engine();
    cmd(&mut e, "profile bats/copper-tube");
    cmd(&mut e, "seed 9");
    cmd(&mut e, "swing 3");
    cmd(&mut e, "hit 0.05");
    cmd(&mut e, "swing 2");
    let h = e.hitter().unwrap();
    let l = h.profile.range_length_m;
    let xs: Vec<f64> = h.hits.iter().map(|r| r.x_m).collect();
    assert_eq!(&xs[..4], &[0.0, l, l / 3.0, 0.05]);
    // Independent check of the fit after the last hit: least squares by nalgebra's SVD over
    // all hits' costs.
    let costs: Vec<f64> = h.controller.costs();
    let phi = nalgebra::DMatrix::from_fn(xs.len(), 4, |i, j| xs[i].powi(3 - j as i32));
    let sol = phi
        .svd(true, true)
        .solve(&nalgebra::DVector::from_vec(costs), 1e-14)
        .unwrap();
    let fit = h.fit.unwrap();
    for j in 0..4 {
        assert!(
            (fit.coefficients[j] - sol[j]).abs() < 1e-6 * (1.0 + sol[j].abs()),
            "{:?} vs {sol}",
            fit.coefficients
        );
    }
    // Fitted hits go to the previous fit's minimum.
    assert!((h.hits[4].x_m - h.hits[3].next_x_m).abs() < 1e-15);
    assert!((h.hits[4].x_m - h.hits[3].fit.unwrap().x_min_m).abs() < 1e-15);
    assert_eq!(h.next_x_m, fit.x_min_m);
    // A scan of the cubic on the range finds nothing lower than x_min.
    let c = fit.cubic();
    for i in 0..=300 {
        assert!(c.eval(l * i as f64 / 300.0) >= c.eval(fit.x_min_m) - 1e-12);
    }
}

#[test]
fn alpha_reweighs_and_reset_restarts_deterministically() {
    let (mut e, _) = engine();
    cmd(&mut e, "profile bats/wood-rod");
    cmd(&mut e, "seed 4");
    cmd(&mut e, "reset");
    cmd(&mut e, "swing 4");
    let first: Vec<(f64, f64)> = e
        .hitter()
        .unwrap()
        .hits
        .iter()
        .map(|h| (h.x_m, h.tau_ratio))
        .collect();
    cmd(&mut e, "set alpha 2");
    let h = e.hitter().unwrap();
    let c = h.controller.costs();
    let j0 = h.hits[0].jerk;
    let t0 = h.hits[0].tau_ratio;
    // The default (inverse) form: H = α·J/J₁ + τ₁/τ.
    for (r, c) in h.hits.iter().zip(&c) {
        assert!((c - (2.0 * r.jerk / j0 + t0 / r.tau_ratio)).abs() < 1e-12);
    }
    // The paper's form: H = α·J/J₁ − τ.
    cmd(&mut e, "set cost paper");
    let h = e.hitter().unwrap();
    for (r, c) in h.hits.iter().zip(&h.controller.costs()) {
        assert!((c - (2.0 * r.jerk / j0 - r.tau_ratio)).abs() < 1e-12);
    }
    cmd(&mut e, "set cost inverse");
    cmd(&mut e, "set alpha 0.5");
    cmd(&mut e, "reset");
    cmd(&mut e, "swing 4");
    let again: Vec<(f64, f64)> = e
        .hitter()
        .unwrap()
        .hits
        .iter()
        .map(|h| (h.x_m, h.tau_ratio))
        .collect();
    // Same seed, same α as the profile's? Only if the profile's α is 0.5; compare the
    // opening hits, which do not depend on α.
    assert_eq!(&first[..3], &again[..3]);
}

#[test]
fn auto_stops_by_the_rule_and_reports_it() {
    let (mut e, log) = engine();
    cmd(&mut e, "profile bats/baseball-bat");
    cmd(&mut e, "auto max=6 tol=0");
    let h = e.hitter().unwrap();
    assert_eq!(h.hits.len(), 6);
    let log = log.lock().unwrap();
    let stopped: Vec<&Event> = log
        .iter()
        .filter(|e| matches!(e.kind, EventKind::Stopped { .. }))
        .collect();
    assert_eq!(stopped.len(), 1);
    match &stopped[0].kind {
        EventKind::Stopped { reason, swings, .. } => {
            assert_eq!(reason, "budget");
            assert_eq!(*swings, 6);
        }
        _ => unreachable!(),
    }
}

#[test]
fn commands_for_the_wrong_experiment_fail_cleanly() {
    let (mut e, _) = engine();
    let r = e.handle(&Command::Swing(1));
    assert!(r.unwrap_err().0.contains("needs a bat profile"));
    cmd(&mut e, "profile bats/wood-rod");
    let r = e.handle(&Command::Solve);
    assert!(r.unwrap_err().0.contains("needs a pitcher profile"));
    let r = e.handle(&Command::Hit(5.0));
    assert!(
        r.unwrap_err()
            .0
            .contains("expected an impact coordinate x in [0, 0.3] m")
    );
    let r = e.handle(&Command::Set(Param::Rate, -1.0));
    assert!(
        r.unwrap_err()
            .0
            .contains("set rate -1: expected 100 ≤ rate ≤ 100000 Hz (")
    );
    assert!(e.quantity("nope").is_err());
    assert!(e.quantity("distance_m").is_err());
}

#[test]
fn the_pitcher_runs_on_a_worker_with_progress_cancel_and_warm_start() {
    let (mut e, log) = engine();
    let wakes = Arc::new(AtomicUsize::new(0));
    let w = wakes.clone();
    e.set_waker(Arc::new(move || {
        w.fetch_add(1, Ordering::SeqCst);
    }));
    cmd(&mut e, "profile pitchers/dlr-pitcher");
    // Step: a fixed number of iterations, on the worker, polled like the TUI does.
    e.handle(&Command::Step(2)).unwrap();
    while e.busy() {
        if !e.poll() {
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
    }
    let p = e.pitcher().unwrap();
    assert!(!p.solving);
    assert_eq!(p.iterations, 2);
    assert_eq!(p.progress.len(), 2);
    assert!(p.last.is_some());
    assert!(wakes.load(Ordering::SeqCst) >= 3, "2 progress + done");
    let d2 = p.last.as_ref().unwrap().distance_m;
    // One more step continues the same optimiser (warm).
    cmd(&mut e, "step 1");
    assert_eq!(e.pitcher().unwrap().iterations, 3);
    // A solve cancelled at once stops with the reason, and the state stays usable.
    e.handle(&Command::Solve).unwrap();
    e.handle(&Command::Cancel).unwrap();
    e.wait().unwrap();
    let p = e.pitcher().unwrap();
    assert!(!p.solving);
    let status = p.last_status.clone().unwrap();
    assert!(
        status.contains("cancelled") || status == "converged",
        "{status}"
    );
    // A changed limit re-solves warm-started from the last controls.
    cmd(&mut e, "set qmax 5");
    e.handle(&Command::Step(1)).unwrap();
    e.wait().unwrap();
    let log = log.lock().unwrap();
    let warm: Vec<bool> = log
        .iter()
        .filter_map(|ev| match &ev.kind {
            EventKind::SolveStarted { warm_start, .. } => Some(*warm_start),
            _ => None,
        })
        .collect();
    assert_eq!(warm, [false, true, true, true]);
    let iterates = log
        .iter()
        .filter(|ev| matches!(ev.kind, EventKind::Iterate(_)))
        .count();
    assert!(iterates >= 4, "{iterates}");
    let p = e.pitcher().unwrap();
    assert_eq!((p.iterations, p.progress.len()), (1, 1));
    assert!(d2.is_finite());
}

/// The warning notices that follow event `at` (up to the next event of another kind than a
/// notice).
fn warnings_after(log: &[Event], at: usize) -> Vec<String> {
    log[at + 1..]
        .iter()
        .map_while(|ev| match &ev.kind {
            EventKind::Notice { level, text } => Some((level == "warning").then(|| text.clone())),
            _ => None,
        })
        .flatten()
        .collect()
}

/// What a solution warns of reaches the operator as notices after its `solved` event: at
/// Q_max = 8 the shipped row folds the elbow past 180° (README, known limits). And a limit the
/// measured throw broke is a warning notice after the `thrown` event, one per limit (at
/// Q_max 8 the simulated rig's measured power peaks 0.3 % over P_max).
#[test]
fn a_solutions_and_a_throws_warnings_come_as_notices_after_them() {
    let (mut e, log) = engine();
    cmd(&mut e, "profile pitchers/dlr-pitcher");
    cmd(&mut e, "set qmax 8");
    cmd(&mut e, "solve");
    cmd(&mut e, "throw");
    let log = log.lock().unwrap();
    let at = log
        .iter()
        .position(|ev| matches!(ev.kind, EventKind::Solved { .. }))
        .expect("solved");
    let EventKind::Solved { solution, .. } = &log[at].kind else {
        unreachable!()
    };
    assert!(
        solution
            .warnings
            .iter()
            .any(|w| w.contains("the elbow folds past 180°")),
        "{:?}",
        solution.warnings
    );
    let want: Vec<String> = solution
        .warnings
        .iter()
        .map(|w| format!("solution: {w}"))
        .collect();
    assert_eq!(warnings_after(&log, at), want);
    // the throw
    let at = log
        .iter()
        .position(|ev| matches!(ev.kind, EventKind::Thrown(_)))
        .expect("thrown");
    let EventKind::Thrown(rec) = &log[at].kind else {
        unreachable!()
    };
    let mut broken: Vec<_> = rec.margins.iter().filter(|m| m.margin < 0.0).collect();
    assert!(!broken.is_empty(), "{:?}", rec.margins);
    // the worst first, each by its name for the operator
    broken.sort_by(|a, b| b.overshoot().total_cmp(&a.overshoot()));
    let notices = warnings_after(&log, at);
    assert_eq!(notices.len(), broken.len(), "{notices:?}");
    for (n, m) in notices.iter().zip(&broken) {
        let (label, unit) = m.label();
        assert!(
            n.starts_with(&format!(
                "throw 1: the measured motion broke a limit: {label} peak {:.4} of {:.4} {unit}",
                m.peak, m.limit
            )),
            "{n}"
        );
    }
}

/// A throw whose plan breaks the limits in force is refused before the robot moves: the
/// Q_max 3.787 optimum (peak q̇m 3.68 rad/s) after `set qmax 2`. Under looser limits the same
/// plan is thrown.
#[test]
fn a_throw_that_breaks_the_limits_in_force_is_refused() {
    let (mut e, log) = engine();
    cmd(&mut e, "profile pitchers/dlr-pitcher");
    cmd(&mut e, "solve");
    cmd(&mut e, "set qmax 2");
    let r = e.handle(&Command::parse("throw").unwrap()).and(e.wait());
    let err = r.expect_err("a throw over the motor speed limit").0;
    assert!(
        err.starts_with("throw refused: motor speed q̇m peak 3.6")
            && err.contains(" > 2.0000 rad/s in force (+8")
            && err
                .ends_with("the plan was made under other limits: `solve` for these limits first"),
        "{err}"
    );
    assert!(
        !log.lock()
            .unwrap()
            .iter()
            .any(|ev| matches!(ev.kind, EventKind::MotionStarted { .. })),
        "no motion"
    );
    cmd(&mut e, "set qmax 6");
    cmd(&mut e, "throw");
    assert_eq!(e.pitcher().unwrap().throws.len(), 1);
}

/// `step` after a converged solve goes on from the optimum (μ0 the barrier it converged at):
/// with IPOPT's μ0 = 0.1 five steps took row 1 from 13.476 to 13.40 m.
#[test]
fn steps_after_a_converged_solve_keep_the_optimum() {
    let (mut e, _log) = engine();
    cmd(&mut e, "profile pitchers/dlr-pitcher");
    cmd(&mut e, "solve");
    let solved = e.pitcher().unwrap().last.as_ref().unwrap().distance_m;
    cmd(&mut e, "step 5");
    let stepped = e.pitcher().unwrap().last.as_ref().unwrap().distance_m;
    assert!(stepped >= solved - 1e-3, "{solved} → {stepped}");
}

/// After a change of limits, `solve` solves afresh, as `swinglab pitch solve` does for those
/// limits (one engine: the console shows the command line's answer). Warm-started from the
/// Q_max 8 optimum slowed down to Q_max 4 it converged at 2.5 m; from the standard starts and
/// the continuation it is the Table 2 row (14.71 m). Back at the same limits, a solve continues
/// from its own last iterate.
#[test]
fn a_solve_after_a_change_of_limits_is_the_command_lines_solve() {
    let (mut e, log) = engine();
    cmd(&mut e, "profile pitchers/dlr-pitcher");
    cmd(&mut e, "set qmax 8");
    cmd(&mut e, "solve");
    assert!(!e.pitcher().unwrap().solution_is_stale());
    cmd(&mut e, "set qmax 4");
    assert!(
        e.pitcher().unwrap().solution_is_stale(),
        "the Q_max 8 solution under Q_max 4 limits"
    );
    cmd(&mut e, "solve");
    assert!(!e.pitcher().unwrap().solution_is_stale());
    let console = e.pitcher().unwrap().last.clone().expect("a solution");
    let p = swinglab::pitch::PitcherProfile::load(&swinglab::profile::resolve(
        "dlr-pitcher",
        "pitchers",
    ))
    .unwrap();
    let mut lim = p.limits.clone();
    lim.qm_dot_max_rad_s = 4.0;
    let cli = swinglab::pitch::solve(
        &p,
        &lim,
        None,
        swinglab::pitch::SolveOptions::default(),
        &mut |_| {},
    )
    .unwrap();
    assert!(console.converged, "{}", console.stop_reason);
    assert_eq!(
        console.distance_m, cli.distance_m,
        "the command line's solve"
    );
    assert!(console.distance_m > 14.6, "{}", console.distance_m);
    // the same limits again: continues from its own iterate (warm)
    cmd(&mut e, "solve");
    let warm: Vec<bool> = log
        .lock()
        .unwrap()
        .iter()
        .filter_map(|ev| match &ev.kind {
            EventKind::SolveStarted { warm_start, .. } => Some(*warm_start),
            _ => None,
        })
        .collect();
    assert_eq!(warm, [false, false, true]);
}
