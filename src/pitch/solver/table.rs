//! Table 2 of the paper: its reference values, and every row solved by continuation in Q_max.

use super::policy::{make_ocp, numbered_runs, solve_with_starts, standard_starts};
use super::{Controls, Progress, Solution, SolveError, SolveOptions};
use crate::pitch::profile::{Limits, PitcherProfile};
use std::time::Instant;

/// Reference values of Table 2: [Q_max, max|q̇m|, max|τ|, max|τq̇m|, |v_b|, angle °, D m].
pub const PAPER_TABLE2: [[f64; 7]; 7] = [
    [3.787, 3.717, 89.537, 264.617, 11.364, 40.82, 13.25],
    [4.0, 3.907, 75.718, 223.110, 11.689, 40.94, 14.02],
    [5.0, 4.876, 83.982, 262.915, 13.606, 41.73, 18.96],
    [6.0, 5.867, 92.137, 262.673, 15.201, 42.79, 23.61],
    [7.0, 6.484, 99.619, 262.415, 16.128, 43.52, 26.55],
    [8.0, 6.649, 107.756, 263.005, 16.756, 44.83, 28.64],
    [9.0, 6.421, 96.028, 261.963, 16.163, 44.06, 26.68],
];

/// Table 2 by continuation in Q_max: each row starts from the standard starts *and* from the
/// previous row's solution (feasible for the looser limit), the farthest throw wins. Returns
/// (Q_max, solution, seconds) per row.
pub fn solve_table(
    profile: &PitcherProfile,
    limits: &Limits,
    qmax: &[f64],
    opts: SolveOptions,
    on_row: &mut dyn FnMut(f64),
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<Vec<(f64, Solution, f64)>, SolveError> {
    let mut numbered = numbered_runs(on_progress);
    let on_progress = &mut numbered;
    let mut out: Vec<(f64, Solution, f64)> = Vec::new();
    let mut prev_lp: Option<Controls> = None;
    for &q in qmax {
        on_row(q);
        let t = Instant::now();
        let mut lim = limits.clone();
        lim.qm_dot_max_rad_s = q;
        let ocp = make_ocp(profile, &lim, &opts);
        let mut starts = if opts.exact {
            let lp_opts = SolveOptions {
                exact: false,
                ..opts.clone()
            };
            let mut st = standard_starts(&ocp);
            if let Some(prev) = &prev_lp {
                st.push(("continuation".into(), prev.clone()));
            }
            let lp = solve_with_starts(profile, &lim, Some(st), lp_opts, on_progress)?;
            let c = lp.controls.clone();
            prev_lp = Some(c.clone());
            vec![(format!("Lᵖ optimum ({})", lp.start_label), c)]
        } else if out.is_empty() {
            standard_starts(&ocp)
        } else {
            // later rows: continuation only (cold starts end in weaker optima there, see the
            // module docs)
            Vec::new()
        };
        if let Some((_, prev, _)) = out.last() {
            starts.push((
                format!("continuation from Q_max = {}", prev_q(&out)),
                prev.controls.clone(),
            ));
        }
        let sol = solve_with_starts(profile, &lim, Some(starts), opts.clone(), on_progress)?;
        out.push((q, sol, t.elapsed().as_secs_f64()));
    }
    Ok(out)
}

pub(super) fn prev_q(out: &[(f64, Solution, f64)]) -> f64 {
    out.last().map(|r| r.0).unwrap_or(0.0)
}

/// Q_max of the rows of Table 2.
pub const TABLE2_QMAX: [f64; 7] = [3.787, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0];
