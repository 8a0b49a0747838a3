//! How much the Lᵖ continuation of Table 2 depends on rounding-sized differences: the chain of
//! `pitch table` (each row warm-started from the previous row's solution), once as shipped and
//! once per δ with every warm start's torque increments scaled by (1 + δ·sin k), δ tiny.
//! `cargo run --release --example pitch_robustness -- [--row1] [--exact] [--rows N]
//! [--tolerance T] [δ ...]`
//! (default δ = 1e-12 1e-9). `--row1` perturbs row 1's standard starts too (without it row 1
//! is the shipped solve in every chain); `--rows N` stops each chain after N rows. `--exact`
//! runs the chain of `pitch table --exact` instead: the Lᵖ starts of its rows once as shipped,
//! then per δ the exact rows, each from its Lᵖ start and from the previous exact row, both
//! perturbed (the sensitivity of exact mode alone). `--tolerance T` sets the stationarity
//! tolerance of every solve (default that of `SolveOptions`, 1e-2).
//!
//! A robust method would give the same rows (within the tolerance) for any δ this small; the
//! rows that change, or end unconverged (marked ?, with the reason below the chain) or below
//! the floor (marked !), show how far the shipped results rest on the exact
//! numbers of the path that produced them. The summary after the chains gives each row's
//! median and smallest distance and how many chains end it below issue 13's floor: a change to
//! the solver is judged on these, not on the one unperturbed path.
use swinglab::pitch::ocp::Ocp;
use swinglab::pitch::solver::{
    Solution, TABLE2_QMAX, advance_chain, continuation_row, lp_chain_step, solve,
    solve_with_starts, standard_starts,
};
use swinglab::pitch::{Controls, Mode, PitcherProfile, SolveOptions};

/// Issue 13's floor for each row (the distances of the day minus 0.3 %), m.
const FLOOR_M: [f64; 7] = [13.45, 14.70, 20.01, 24.43, 29.49, 30.82, 31.56];
/// The exact table's rows as shipped at this example's `--exact` (14.31 15.60 21.17 25.86 30.52
/// 32.21 33.18 m) minus 0.3 %, m: the issue gives floors for the Lᵖ rows only.
const EXACT_FLOOR_M: [f64; 7] = [14.27, 15.55, 21.11, 25.78, 30.43, 32.11, 33.08];

fn perturbed(c: &Controls, delta: f64) -> Controls {
    let eta = c
        .eta
        .iter()
        .enumerate()
        .map(|(k, e)| e * (1.0 + delta * (k as f64).sin()))
        .collect();
    Controls {
        eta,
        x_r_m: c.x_r_m,
    }
}

fn chain(
    p: &PitcherProfile,
    base_opts: &SolveOptions,
    delta: f64,
    row1: bool,
    rows: usize,
) -> Vec<Solution> {
    let opts = base_opts.clone();
    let mut out: Vec<Solution> = Vec::new();
    // the row the chain goes on from, as in `pitch table` (`advance_chain`)
    let mut base: Option<(f64, Solution)> = None;
    for &q in TABLE2_QMAX.iter().take(rows) {
        let mut lim = p.limits.clone();
        lim.qm_dot_max_rad_s = q;
        // the path of `pitch table`: the first row from the standard starts, then each row
        // from the previous one (perturbed)
        let sol = match &base {
            None if row1 => {
                let ocp = Ocp::new(p, &lim, Mode::Lp);
                let starts = standard_starts(&ocp)
                    .into_iter()
                    .map(|(label, c)| (label, perturbed(&c, delta)))
                    .collect();
                solve_with_starts(p, &lim, Some(starts), opts.clone(), &mut |_| {})
            }
            None => solve(p, &lim, None, opts.clone(), &mut |_| {}),
            Some((from, s)) => continuation_row(
                p,
                &lim,
                *from,
                (&perturbed(&s.controls, delta), s.distance_m),
                &opts,
                &mut |_| {},
            ),
        }
        .unwrap();
        advance_chain(&mut base, q, &sol);
        out.push(sol);
    }
    out
}

/// The Lᵖ start of each exact row, by the step `pitch table --exact` takes (`lp_chain_step`).
fn exact_lp_starts(p: &PitcherProfile, opts: &SolveOptions, rows: usize) -> Vec<Solution> {
    let mut prev = None;
    TABLE2_QMAX[..rows]
        .iter()
        .map(|&q| lp_chain_step(p, &p.limits, q, &mut prev, opts, &mut |_| {}).unwrap())
        .collect()
}

/// The exact rows of `pitch table --exact` from the given Lᵖ starts, every start perturbed.
fn exact_chain(
    p: &PitcherProfile,
    base_opts: &SolveOptions,
    lp: &[Solution],
    delta: f64,
) -> Vec<Solution> {
    let opts = SolveOptions {
        exact: true,
        ..base_opts.clone()
    };
    let mut out: Vec<Solution> = Vec::new();
    for (lp_row, &q) in lp.iter().zip(&TABLE2_QMAX) {
        let mut lim = p.limits.clone();
        lim.qm_dot_max_rad_s = q;
        let mut starts = vec![("Lᵖ optimum".to_string(), perturbed(&lp_row.controls, delta))];
        if let Some(prev) = out.last() {
            starts.push((
                "previous exact row".into(),
                perturbed(&prev.controls, delta),
            ));
        }
        out.push(solve_with_starts(p, &lim, Some(starts), opts.clone(), &mut |_| {}).unwrap());
    }
    out
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn main() {
    let mut row1 = false;
    let mut exact = false;
    let mut opts = SolveOptions::default();
    let mut rows = TABLE2_QMAX.len();
    let mut deltas = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--row1" => row1 = true,
            "--exact" => exact = true,
            "--tolerance" => {
                opts.tolerance = args
                    .next()
                    .and_then(|t| t.parse().ok())
                    .filter(|t: &f64| *t > 0.0 && *t < 1.0)
                    .unwrap_or_else(|| {
                        eprintln!("--tolerance: expected a stationarity tolerance in (0, 1)");
                        std::process::exit(2)
                    })
            }
            "--rows" => {
                rows = args
                    .next()
                    .and_then(|n| n.parse().ok())
                    .filter(|n| (1..=TABLE2_QMAX.len()).contains(n))
                    .unwrap_or_else(|| {
                        eprintln!("--rows: expected a number of rows from 1 to 7");
                        std::process::exit(2)
                    })
            }
            d => match d.parse::<f64>() {
                Ok(d) => deltas.push(d),
                Err(_) => {
                    eprintln!(
                        "{d}: expected --row1, --exact, --rows N, --tolerance T or a relative perturbation δ"
                    );
                    std::process::exit(2)
                }
            },
        }
    }
    if deltas.is_empty() {
        deltas = vec![1e-12, 1e-9];
    }
    let deltas: Vec<f64> = std::iter::once(0.0).chain(deltas).collect();
    let p = PitcherProfile::load(&swinglab::profile::resolve("dlr-pitcher", "pitchers")).unwrap();
    let floor = if exact { EXACT_FLOOR_M } else { FLOOR_M };
    let lp_starts = if exact {
        exact_lp_starts(&p, &opts, rows)
    } else {
        Vec::new()
    };
    let mut all: Vec<Vec<Solution>> = Vec::new();
    let mut times = Vec::new();
    for &delta in &deltas {
        let t = std::time::Instant::now();
        let sols = if exact {
            exact_chain(&p, &opts, &lp_starts, delta)
        } else {
            chain(&p, &opts, delta, row1, rows)
        };
        times.push(t.elapsed().as_secs_f64());
        let mut line = format!("δ = {delta:<8.0e}");
        let mut bad = 0;
        let mut its = 0;
        for (i, s) in sols.iter().enumerate() {
            let ok = s.converged && s.distance_m >= floor[i];
            bad += usize::from(!ok);
            its += s.iterations;
            // ? unconverged, ! converged below the floor
            let mark = match (s.converged, ok) {
                (false, _) => "?",
                (true, false) => "!",
                (true, true) => "",
            };
            line += &format!(" {:6.2}/{}{mark}", s.distance_m, s.iterations);
        }
        println!(
            "{line}  ({its} iterations, {:.1} s){}",
            times.last().unwrap(),
            if bad > 0 {
                format!(", {bad} rows unconverged or below the floor")
            } else {
                String::new()
            }
        );
        for (s, q) in sols.iter().zip(TABLE2_QMAX).filter(|(s, _)| !s.converged) {
            println!("    Q_max {q}: {}", s.stop_reason);
        }
        all.push(sols);
    }
    // the distribution over the chains (the unperturbed one included)
    let n = all.len();
    println!(
        "summary over {n} chains{}:",
        if row1 { " (row 1 perturbed)" } else { "" }
    );
    for i in 0..rows {
        let d: Vec<f64> = all.iter().map(|c| c[i].distance_m).collect();
        let low = d.iter().fold(f64::INFINITY, |a, &v| a.min(v));
        let below = all
            .iter()
            .filter(|c| !c[i].converged || c[i].distance_m < floor[i])
            .count();
        let its = median(all.iter().map(|c| c[i].iterations as f64).collect());
        // the warning of `report.rs`: the forearm through the upper arm (no limit in the model)
        let folded = all
            .iter()
            .filter(|c| c[i].warnings.iter().any(|w| w.contains("elbow folds")))
            .count();
        println!(
            "  Q_max {:5}: median {:6.2} m, lowest {:6.2} m, {below}/{n} unconverged or below \
             {:.2} m, {folded}/{n} fold the elbow past 180°, median {its:.0} iterations",
            TABLE2_QMAX[i],
            median(d),
            low,
            floor[i]
        );
    }
    let its: Vec<f64> = all
        .iter()
        .map(|c| c.iter().map(|s| s.iterations as f64).sum())
        .collect();
    println!(
        "  chain: mean {:.0} iterations (largest {:.0}), mean {:.1} s",
        its.iter().sum::<f64>() / n as f64,
        its.iter().fold(0.0f64, |a, &v| a.max(v)),
        times.iter().sum::<f64>() / n as f64
    );
}
