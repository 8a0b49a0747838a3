//! Convergence diagnostics of one Lᵖ solve: `cargo run --release --example pitch_diag [QMAX] [ITER]`
//! prints every 100th iteration (distance, μ, KKT error, step) from the start (46).
//! Environment: `EVERY=N` print every N-th iteration; `FTOLW=N` objective-stall window (0 =
//! off); `CG=N` truncated-Newton CG iterations; `CHAIN=3.787,4,5` start from the Table 2
//! continuation through those rows; `TRACE=1` every iteration with its release step, line-search
//! trials and solver events (pinning, failed line searches) from the progress report; `EXACT=1`
//! the pointwise constraints (exact mode, μ0 = 1e-4 as for its start from the Lᵖ optimum).
use swinglab::pitch::{Optimizer, PitcherProfile, SolveOptions, StepStatus};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let p = PitcherProfile::load(&swinglab::profile::resolve("dlr-pitcher", "pitchers")).unwrap();
    let mut lim = p.limits.clone();
    if let Some(q) = args.get(1).and_then(|s| s.parse().ok()) {
        lim.qm_dot_max_rad_s = q;
    }
    let iters = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(300);
    let opts = SolveOptions {
        max_iterations: iters,
        ftol_window: std::env::var("FTOLW")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(0),
        multistart: false,
        memory: args.get(3).and_then(|s| s.parse().ok()).unwrap_or(12),
        newton_cg_iterations: std::env::var("CG")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(5),
        exact: std::env::var_os("EXACT").is_some(),
        initial_mu: std::env::var_os("EXACT").map(|_| 1e-4),
        ..SolveOptions::default()
    };
    let t = std::time::Instant::now();
    // CHAIN="3.787,4,5": warm start from the Table 2 continuation through those rows
    let start = std::env::var("CHAIN").ok().map(|c| {
        let qs: Vec<f64> = c.split(',').map(|v| v.parse().unwrap()).collect();
        let rows = swinglab::pitch::solver::solve_table(
            &p,
            &p.limits,
            &qs,
            SolveOptions::default(),
            &mut |_| {},
            &mut |_| {},
            &mut |_| {},
        )
        .unwrap();
        rows.last().unwrap().1.controls.clone()
    });
    let mut opt = Optimizer::new(&p, &lim, start.as_ref(), opts).unwrap();
    loop {
        let st = opt.step().unwrap();
        let pr = opt.progress();
        if std::env::var_os("TRACE").is_some() {
            println!(
                "it {:5} D {:8.4} mu {:.1e} kkt {:.2e} step {:.2e} j {} β {:.4} trials {} {}",
                pr.iteration,
                pr.distance_m,
                pr.mu,
                pr.kkt_error,
                pr.step_size,
                pr.release_step,
                pr.release_beta,
                pr.line_search_trials,
                pr.event.map(|e| format!("{e:?}")).unwrap_or_default()
            );
        }
        if pr.iteration.is_multiple_of(
            std::env::var("EVERY")
                .ok()
                .and_then(|s| s.parse().ok())
                .unwrap_or(100),
        ) || st != StepStatus::Continue
        {
            println!(
                "it {:5} D {:8.4} mu {:.1e} kkt {:.2e} step {:.2e} fwd {} t {:.2}",
                pr.iteration,
                pr.distance_m,
                pr.mu,
                pr.kkt_error,
                pr.step_size,
                pr.forward_passes,
                t.elapsed().as_secs_f64()
            );
        }
        if st != StepStatus::Continue {
            let s = opt.solution();
            println!("{:?} {} converged {}", st, s.stop_reason, s.converged);
            for m in &s.margins {
                println!("  {} peak {:.4} limit {}", m.name, m.peak, m.limit);
            }
            break;
        }
    }
}
