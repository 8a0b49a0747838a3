//! `swinglab bench --only pitch`: forward and adjoint passes, each Table 2 row cold, the whole
//! table (release build, one thread).

use super::SolveOptions;
use super::policy::{paper_start, solve};
use super::table::{TABLE2_QMAX, solve_table};
use crate::pitch::ocp::{Mode, Ocp, tau_from_eta};
use crate::pitch::profile::PitcherProfile;
use std::time::Instant;

/// Benchmarks (release build, one thread): solve time per Table 2 row (cold, multi-start), the
/// whole table by continuation, and one forward + adjoint pass.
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
    for q in TABLE2_QMAX {
        let mut lim = profile.limits.clone();
        lim.qm_dot_max_rad_s = q;
        let t = Instant::now();
        let name = format!("pitch: solve Q_max = {q} (cold)");
        match solve(&profile, &lim, None, SolveOptions::default(), &mut |_| {}) {
            Ok(s) => report(
                &name,
                t.elapsed().as_secs_f64(),
                &format!(
                    "D = {:.2} m, {} iterations, {} forward / {} adjoint passes, start: {}",
                    s.distance_m, s.iterations, s.forward_passes, s.adjoint_passes, s.start_label
                ),
            ),
            Err(e) => report(&name, t.elapsed().as_secs_f64(), &e.to_string()),
        }
    }
    let t = Instant::now();
    match solve_table(
        &profile,
        &profile.limits,
        &TABLE2_QMAX,
        SolveOptions::default(),
        &mut |_| {},
        &mut |_| {},
    ) {
        Ok(rows) => {
            let it: usize = rows.iter().map(|r| r.1.iterations).sum();
            let fp: usize = rows.iter().map(|r| r.1.forward_passes).sum();
            let ap: usize = rows.iter().map(|r| r.1.adjoint_passes).sum();
            report(
                "pitch: whole Table 2 (continuation)",
                t.elapsed().as_secs_f64(),
                &format!("{it} iterations, {fp} forward / {ap} adjoint passes"),
            );
        }
        Err(e) => report(
            "pitch: whole Table 2",
            t.elapsed().as_secs_f64(),
            &e.to_string(),
        ),
    }
}
