//! `swinglab bench --only pitch`: forward and adjoint passes, each Table 2 row cold, exact row
//! 1, the Lᵖ and the exact table, against issue 13's targets.

use super::SolveOptions;
use super::policy::{paper_start, solve};
use super::table::{TABLE2_QMAX, solve_table};
use crate::pitch::ocp::{Mode, Ocp, tau_from_eta};
use crate::pitch::profile::PitcherProfile;
use std::time::Instant;

/// Benchmarks (release build, one thread unless said): one forward + adjoint pass, the cold
/// solve of every Table 2 row, the exact row 1, the Lᵖ table on one and two threads and the
/// exact table, each with issue 13's figure before and its target.
pub fn bench(report: &mut dyn FnMut(&str, f64, &str)) {
    faer::set_global_parallelism(faer::Par::Seq);
    let path = crate::profile::resolve("dlr-pitcher", "pitchers");
    let profile = match PitcherProfile::load(&path) {
        Ok(p) => p,
        Err(e) => {
            report("pitch: profile missing", 0.0, &e.to_string());
            return;
        }
    };
    // one forward pass (to the release) and one adjoint pass for J, G1, G2, G3 and the
    // rising/height constraints, at the start (46)
    let ocp = Ocp::new(&profile, &profile.limits, Mode::Lp);
    let st = paper_start(&ocp, 1.0);
    let tau = tau_from_eta(ocp.tau0, &st.eta);
    let reps = 200;
    let t = Instant::now();
    let mut ev = None;
    for _ in 0..reps {
        ev = ocp.evaluate(&tau, st.x_r_m).ok();
    }
    report(
        "pitch: forward pass",
        t.elapsed().as_secs_f64() / reps as f64,
        "Heun to the release",
    );
    if let Some(ev) = ev {
        let t = Instant::now();
        for _ in 0..reps {
            std::hint::black_box(ocp.gradients(&ev, &tau));
        }
        report(
            "pitch: adjoint pass",
            t.elapsed().as_secs_f64() / reps as f64,
            "all functionals at once",
        );
    }
    // the targets of issue 13: (what, figure before, target), one thread unless said
    let target = |before: &str, goal: &str| format!("[issue 13: was {before}, target {goal}]");
    let solve_row = |q: f64, exact: bool, threads: usize| {
        let mut lim = profile.limits.clone();
        lim.qm_dot_max_rad_s = q;
        let opts = SolveOptions {
            exact,
            threads,
            ..SolveOptions::default()
        };
        let t = Instant::now();
        let r = solve(&profile, &lim, None, opts, &mut |_| {});
        (t.elapsed().as_secs_f64(), r)
    };
    let describe = |r: &Result<super::Solution, super::SolveError>| match r {
        Ok(s) => format!(
            "D = {:.2} m, {} iterations, {} fwd / {} adj, converged {}",
            s.distance_m, s.iterations, s.forward_passes, s.adjoint_passes, s.converged
        ),
        Err(e) => e.to_string(),
    };
    for q in TABLE2_QMAX {
        let (dt, r) = solve_row(q, false, 1);
        let goal = if q == TABLE2_QMAX[0] {
            target("0.55 s", "≤ 0.25 s")
        } else {
            target("5–11 s", "≤ 1 s")
        };
        report(
            &format!("pitch: solve --qmax {q} (cold)"),
            dt,
            &format!("{} {goal}", describe(&r)),
        );
    }
    for q in [TABLE2_QMAX[0], 9.0] {
        let (dt, r) = solve_row(q, false, 2);
        report(
            &format!("pitch: solve --qmax {q} (cold, 2 threads)"),
            dt,
            &describe(&r),
        );
    }
    let (dt, r) = solve_row(TABLE2_QMAX[0], true, 1);
    report(
        "pitch: solve --exact, row 1 (cold)",
        dt,
        &format!("{} {}", describe(&r), target("3.9 s", "≤ 1 s")),
    );
    let table = |exact: bool, threads: usize| {
        let t = Instant::now();
        let opts = SolveOptions {
            exact,
            threads,
            ..SolveOptions::default()
        };
        let r = solve_table(
            &profile,
            &profile.limits,
            &TABLE2_QMAX,
            opts,
            &mut |_| {},
            &mut |_| {},
            &mut |_| {},
        );
        let note = match &r {
            Ok(rows) => {
                let it: usize = rows.iter().map(|r| r.1.iterations).sum();
                let conv = rows.iter().filter(|r| r.1.converged).count();
                let d: Vec<String> = rows
                    .iter()
                    .map(|r| format!("{:.2}", r.1.distance_m))
                    .collect();
                format!("{it} iterations, {conv}/7 converged, D = {} m", d.join(" "))
            }
            Err(e) => e.to_string(),
        };
        (t.elapsed().as_secs_f64(), note)
    };
    let (dt, note) = table(false, 1);
    report(
        "pitch: table, Lᵖ",
        dt,
        &format!("{note} {}", target("5.6 s", "≤ 2 s")),
    );
    let (dt, note) = table(false, 2);
    report(
        "pitch: table, Lᵖ (2 threads)",
        dt,
        &format!("{note} {}", target("5.6 s", "≤ 1.2 s")),
    );
    let (dt, note) = table(true, 2);
    report(
        "pitch: table --exact (2 threads)",
        dt,
        &format!("{note} {}", target("63 s", "≤ 15 s")),
    );
}
