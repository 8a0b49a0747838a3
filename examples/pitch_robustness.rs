//! How much the Lᵖ continuation of Table 2 depends on rounding-sized differences: the chain of
//! `pitch table` (each row warm-started from the previous row's solution), once as shipped and
//! once with every warm start's torque increments scaled by (1 + δ·sin k), δ tiny.
//! `cargo run --release --example pitch_robustness [δ ...]` (default δ = 1e-12 1e-9).
//!
//! A robust method would give the same rows (within the tolerance) for any δ this small; the
//! rows that change, or end unconverged, show how far the shipped results rest on the exact
//! numbers of the path that produced them.
use swinglab::pitch::solver::{Solution, TABLE2_QMAX, continuation_row, solve};
use swinglab::pitch::{Controls, PitcherProfile, SolveOptions};

/// Smallest distance each row must reach (issue 13: the shipped result minus 0.3 %), m.
const ALLOWED_M: [f64; 7] = [13.41, 14.66, 19.95, 24.36, 29.40, 30.73, 31.47];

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

fn chain(p: &PitcherProfile, delta: f64) -> Vec<Solution> {
    let opts = SolveOptions::default();
    let mut out: Vec<Solution> = Vec::new();
    for (i, &q) in TABLE2_QMAX.iter().enumerate() {
        let mut lim = p.limits.clone();
        lim.qm_dot_max_rad_s = q;
        // the path of `pitch table`: the first row from the standard starts, then each row
        // from the previous one (perturbed)
        let sol = match out.last() {
            None => solve(p, &lim, None, opts.clone(), &mut |_| {}),
            Some(s) => continuation_row(
                p,
                &lim,
                TABLE2_QMAX[i - 1],
                (&perturbed(&s.controls, delta), s.distance_m),
                &opts,
                &mut |_| {},
            ),
        }
        .unwrap();
        out.push(sol);
    }
    out
}

fn main() {
    let deltas: Vec<f64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let deltas = if deltas.is_empty() {
        vec![0.0, 1e-12, 1e-9]
    } else {
        std::iter::once(0.0).chain(deltas).collect()
    };
    let p = PitcherProfile::load(&swinglab::profile::resolve("dlr-pitcher", "pitchers")).unwrap();
    for delta in deltas {
        let t = std::time::Instant::now();
        let rows = chain(&p, delta);
        let mut line = format!("δ = {delta:<8.0e}");
        let mut bad = 0;
        let mut its = 0;
        for (i, s) in rows.iter().enumerate() {
            let ok = s.converged && s.distance_m >= ALLOWED_M[i];
            bad += usize::from(!ok);
            its += s.iterations;
            line += &format!(
                " {:6.2}/{}{}",
                s.distance_m,
                s.iterations,
                if ok { "" } else { "!" }
            );
        }
        println!(
            "{line}  ({its} iterations, {:.1} s){}",
            t.elapsed().as_secs_f64(),
            if bad > 0 {
                format!(", {bad} rows unconverged or short")
            } else {
                String::new()
            }
        );
    }
}
