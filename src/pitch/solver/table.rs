//! Table 2 of the paper: its reference values, and every row solved by continuation in Q_max.

use super::policy::{
    advance_chain, better_of, continuation_row, make_ocp, numbered_runs, solve_with_starts,
    standard_starts, with_deadline,
};
use super::{Progress, Solution, SolveError, SolveOptions};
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

/// Table 2 by continuation in Q_max. Lᵖ rows: the first from the standard starts, each later
/// one warm-started from one earlier row's solution only, the previous row unless an earlier
/// one ranks higher (`advance_chain`: converged, then farther; any earlier row is feasible for
/// the looser limit; cold starts end in weaker optima there, see `policy.rs`). Exact rows:
/// from that row's farther Lᵖ optimum (the chain's or the standard starts', `lp_chain_step`)
/// and from the previous exact row, the better wins (converged, then farther). With `opts.threads` ≥ 2 the exact
/// table runs the Lᵖ rows on a second thread, one row ahead of the exact rows (the numbers do
/// not depend on it). Returns (Q_max, solution, seconds) per row; `on_row(q)` is called when a
/// row starts, `on_done(row)` when it is solved (in the order of `qmax`). Cancelled
/// (`opts.cancel`), it returns the rows up to the one that was running (that one stopped, not
/// converged).
pub fn solve_table(
    profile: &PitcherProfile,
    limits: &Limits,
    qmax: &[f64],
    opts: SolveOptions,
    on_row: &mut dyn FnMut(f64),
    on_done: &mut dyn FnMut(&(f64, Solution, f64)),
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<Vec<(f64, Solution, f64)>, SolveError> {
    let opts = with_deadline(opts)?;
    let mut numbered = numbered_runs(on_progress);
    let on_progress = &mut numbered;
    let lp_opts = SolveOptions {
        exact: false,
        ..opts.clone()
    };
    if !opts.exact {
        let mut out: Vec<(f64, Solution, f64)> = Vec::new();
        // the row the chain goes on from (`advance_chain`: the best so far)
        let mut base: Option<(f64, Solution)> = None;
        for &q in qmax {
            if opts.cancelled() {
                break;
            }
            on_row(q);
            let t = Instant::now();
            let prev = base.as_ref().map(|(pq, s)| (*pq, s));
            let sol = lp_row(profile, limits, q, prev, &lp_opts, on_progress)?;
            advance_chain(&mut base, q, &sol);
            out.push((q, sol, t.elapsed().as_secs_f64()));
            on_done(out.last().expect("just pushed"));
        }
        return Ok(out);
    }
    if opts.threads >= 2 {
        // the Lᵖ chain on a scoped thread, handing each row (with the progress it reported)
        // to the exact rows on the caller's thread
        return std::thread::scope(|scope| {
            let (tx, rx) = std::sync::mpsc::channel();
            let lp_opts = &lp_opts;
            scope.spawn(move || {
                let mut prev: Option<(f64, Solution)> = None;
                for &q in qmax {
                    if lp_opts.cancelled() {
                        break;
                    }
                    let mut seen = Vec::new();
                    let start = lp_chain_step(profile, limits, q, &mut prev, lp_opts, &mut |p| {
                        seen.push(p.clone())
                    });
                    let ok = start.is_ok();
                    if tx.send((start, seen)).is_err() || !ok {
                        break;
                    }
                }
            });
            exact_rows(
                profile,
                limits,
                qmax,
                &opts,
                (on_row, on_done),
                on_progress,
                &mut |_, on_progress| {
                    let (r, seen): (Result<Solution, SolveError>, Vec<Progress>) =
                        rx.recv().map_err(|_| {
                            SolveError::Numerical("the Lᵖ rows' thread ended early".into())
                        })?;
                    seen.iter().for_each(on_progress);
                    r
                },
            )
        });
    }
    let mut prev_lp: Option<(f64, Solution)> = None;
    exact_rows(
        profile,
        limits,
        qmax,
        &opts,
        (on_row, on_done),
        &mut *on_progress,
        &mut |q, on_progress| {
            lp_chain_step(profile, limits, q, &mut prev_lp, &lp_opts, on_progress)
        },
    )
}

/// One Lᵖ row of the table: from the standard starts (the first row) or from the chain's base
/// (`advance_chain`) only.
fn lp_row(
    profile: &PitcherProfile,
    limits: &Limits,
    q: f64,
    prev: Option<(f64, &Solution)>,
    opts: &SolveOptions,
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<Solution, SolveError> {
    let mut lim = limits.clone();
    lim.qm_dot_max_rad_s = q;
    // a continuation row keeps μ0 = 0.1: a small μ0 (1e-3, 1e-4) for the warm start was
    // measured to end rows 7–8 in weaker optima (27.8 m, 29.6 m not converged); only a row that
    // fails is retried with 1e-3 (`continuation_row`)
    match prev {
        None => {
            let starts = standard_starts(&make_ocp(profile, &lim, opts));
            solve_with_starts(profile, &lim, Some(starts), opts.clone(), on_progress)
        }
        Some((pq, s)) => continuation_row(
            profile,
            &lim,
            pq,
            (&s.controls, s.distance_m),
            opts,
            on_progress,
        ),
    }
}

/// One step of the exact table's Lᵖ chain: the Lᵖ row at `q` from `prev` (the chain's base,
/// which the row becomes unless the base ranks higher, `advance_chain`), and the exact row's
/// Lᵖ start. After the first row (whose Lᵖ row is the standard starts already) the row is also
/// solved from the standard starts and the better is the start (policy's `better_of`, as
/// exact mode's own start, `exact_mode_lp_start` in policy.rs, which says why); the chain goes
/// on from its own row (or its base) whichever wins. A cold row that fails leaves the chain's.
/// Public for `examples/pitch_robustness.rs --exact`, which measures the exact rows from it.
pub fn lp_chain_step(
    profile: &PitcherProfile,
    limits: &Limits,
    q: f64,
    prev: &mut Option<(f64, Solution)>,
    lp_opts: &SolveOptions,
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<Solution, SolveError> {
    let from = prev.as_ref().map(|(pq, s)| (*pq, s));
    let chain = lp_row(profile, limits, q, from, lp_opts, on_progress)?;
    let after_first = prev.is_some();
    advance_chain(prev, q, &chain);
    if !after_first || lp_opts.cancelled() {
        return Ok(chain);
    }
    // one thread: beside the exact rows, which use the others (the result does not depend on it)
    let one = SolveOptions {
        threads: 1,
        ..lp_opts.clone()
    };
    Ok(match lp_row(profile, limits, q, None, &one, on_progress) {
        Ok(cold) => better_of(chain, cold),
        Err(_) => chain,
    })
}

/// Solves the Lᵖ row of a Q_max, reporting its progress.
type LpRow<'a> = dyn FnMut(f64, &mut dyn FnMut(&Progress)) -> Result<Solution, SolveError> + 'a;

/// What the caller of [`solve_table`] hears of the rows: a row starts (its Q_max), a row is
/// solved.
type RowReports<'a> = (
    &'a mut dyn FnMut(f64),
    &'a mut dyn FnMut(&(f64, Solution, f64)),
);

/// The exact rows: each from its Lᵖ optimum (`lp_row(q, progress)`) and the previous exact row.
fn exact_rows(
    profile: &PitcherProfile,
    limits: &Limits,
    qmax: &[f64],
    opts: &SolveOptions,
    (on_row, on_done): RowReports<'_>,
    on_progress: &mut dyn FnMut(&Progress),
    lp_row: &mut LpRow<'_>,
) -> Result<Vec<(f64, Solution, f64)>, SolveError> {
    let mut out: Vec<(f64, Solution, f64)> = Vec::new();
    for &q in qmax {
        if opts.cancelled() {
            break;
        }
        on_row(q);
        let t = Instant::now();
        let mut lim = limits.clone();
        lim.qm_dot_max_rad_s = q;
        let lp = lp_row(q, &mut *on_progress)?;
        let mut starts = vec![(format!("Lᵖ optimum ({})", lp.start_label), lp.controls)];
        if let Some((_, prev, _)) = out.last() {
            starts.push((
                format!("continuation from Q_max = {}", prev_q(&out)),
                prev.controls.clone(),
            ));
        }
        let sol = solve_with_starts(profile, &lim, Some(starts), opts.clone(), on_progress)?;
        out.push((q, sol, t.elapsed().as_secs_f64()));
        on_done(out.last().expect("just pushed"));
    }
    Ok(out)
}

pub(super) fn prev_q(out: &[(f64, Solution, f64)]) -> f64 {
    out.last().map(|r| r.0).unwrap_or(0.0)
}

/// Q_max of the rows of Table 2.
pub const TABLE2_QMAX: [f64; 7] = [3.787, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0];
