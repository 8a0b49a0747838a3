//! The start and continuation policy: the start (46) and its mirror, the multi-start, the
//! continuation in Q_max, exact mode's start from the Lᵖ optimum, and the pointwise repairs.
//!
//! Local optima and how the paper's family is reached (measured, see the report and
//! `examples/pitch_local_optima.rs`):
//! - the start (46) with its best release line throws 1.4 m (released at the apex of a slow
//!   forward swing); the method leaves it and for Q_max = 3.787 ends in the paper's
//!   backswing-then-throw family (13.45 m, x_r 0.52 m, t_r 0.86 s);
//! - from the same start Q_max = 4 ends in a weaker backswing optimum (12.2 m, x_r 0.36 m, 32°),
//!   Q_max = 5 in a deeper-backswing optimum that beats the continuation's (20.23 m against
//!   20.04 m, q1 down to −0.56 rad; exact mode starts there, see [`exact_mode_lp_start`]),
//!   Q_max = 6–7 in a "backswing + over-the-top" family (q1 up to 2.3–2.4 rad, released near
//!   x_r ≈ 0.07–0.09 m at 30°, 18.4–19.4 m) and Q_max = 8–9 in backswings short of the
//!   continuation's (29.3 m, 31.0 m) (measured 2026-12-17);
//! - from (46) a rounding-sized change of the iteration can end Q_max = 3.787 in that weaker
//!   32° optimum too (11.54 m), so the multi-start adds (46) perturbed by 10⁻³ as a second draw
//!   ([`standard_starts`]);
//! - the mirrored start (η = −1/6, "no a priori preference on the starting direction") spins the
//!   arm backwards: with the ground constraint it has no admissible release at all; without it
//!   it finds an "underhand" family releasing below the ground line (y_r ≈ −0.63 m, x_r ≈ −0.54
//!   m, D ≈ 43–45 m for Q_max ≥ 7; `pitch_local_optima --no-ground`);
//! - continuation in Q_max reaches the paper's family (one backswing, then the throw; x_r
//!   0.52–0.56 m, t_r 0.86–1.03 s) for every row without being told the answer: a solution for
//!   Q_max is feasible for any larger Q_max, so each row is warm-started from the previous one
//!   (and the distances are monotone in Q_max, unlike the paper's row 9, which is therefore a
//!   local optimum). [`solve`] does this by itself when the requested Q_max exceeds the
//!   profile's (through the whole numbers in between); [`solve_table`] chains the rows. The
//!   best of all starts is returned, with its label;
//! - the path of a continuation row is sensitive to rounding-sized differences of its start
//!   (`examples/pitch_robustness.rs` scales the warm starts' torque increments by 1 + δ sin k):
//!   a row that ends unconverged or shorter than its start is solved once more from that start
//!   with a small μ0 ([`continuation_row`]), a row still shorter returns its start, and the
//!   chain goes on from the best row so far ([`advance_chain`]);
//! - a continuation row's first run starts at IPOPT's μ0 = 0.1 although its start is an
//!   optimum: the barrier pushes the warm start back into the interior, and that is what finds
//!   the farther families. Measured on 13 perturbed chains (rows unconverged or below issue
//!   13's floor, of 91; 32 as shipped): μ0 = 1e-3 for the first run 52 (every Q_max 7 row in
//!   the 27.9 m family), 1e-2 49, 0.3 29 but 50 % more iterations, 1.0 44 (2026-12-24).

#![allow(clippy::needless_range_loop)] // index loops mirror the equations

use super::ipm::Optimizer;
use super::report::simulate_ocp;
use super::{Controls, Progress, Solution, SolveError, SolveOptions, StepStatus, validate_limits};
use crate::pitch::integrate::simulate_heun;
use crate::pitch::ocp::{Mode, Ocp, tau_from_eta};
use crate::pitch::profile::{Limits, PitcherProfile};
use std::time::{Duration, Instant};

// ---------------------------------------------------------------------------------------------
// Starts, simulation, the multi-start driver.

/// The start (46): η_k = sign/6 Nm for k = 10..80 (1-based), else 0, and the release line that
/// throws farthest for that torque (a 1-D search over first crossings, ERRATA 5).
pub fn paper_start(ocp: &Ocp, sign: f64) -> Controls {
    let mut eta = vec![0.0; ocp.n];
    for k in 10..=80usize.min(ocp.n) {
        eta[k - 1] = sign / 6.0; // eq. (46)
    }
    let tau = tau_from_eta(ocp.tau0, &eta);
    let x_r = best_release_line(ocp, &tau).unwrap_or(0.0);
    Controls { eta, x_r_m: x_r }
}

/// For a fixed torque, the release line (on a grid over |x_r| ≤ l1 + l2) whose first admissible
/// crossing throws farthest while meeting the nonlinear constraints; `None` if none does.
pub fn best_release_line(ocp: &Ocp, tau: &[f64]) -> Option<f64> {
    let mut best: Option<(f64, f64)> = None;
    let m = 160;
    // the release line does not change the motion: one pass over the whole horizon serves
    // every line (`cut_at_release`; a pinned release has its own pass)
    let full = ocp
        .pin_release
        .is_none()
        .then(|| simulate_heun(&ocp.model, &ocp.x0, tau, ocp.dt, f64::NAN, false));
    for i in 0..=m {
        let x_r = ocp.x_r_max * 0.98 * (2.0 * i as f64 / m as f64 - 1.0);
        let ev = match &full {
            Some(full) => ocp.evaluate_values_cut(full, tau, x_r),
            None => ocp.evaluate_values(tau, x_r),
        };
        if let Ok(ev) = ev {
            let feasible = match ocp.mode {
                Mode::Lp => ev.g_raw.iter().all(|g| *g < 0.0),
                Mode::Exact => ocp
                    .pointwise(&ev, tau, false)
                    .values
                    .iter()
                    .all(|c| *c < 0.0),
            };
            if feasible && best.is_none_or(|(d, _)| ev.distance_m() > d) {
                best = Some((ev.distance_m(), x_r));
            }
        }
    }
    best.map(|(_, x)| x)
}

/// The caller's progress callback with [`Progress::run`] numbered: a run starts whenever the
/// iteration count starts again (each run counts its iterations from 1).
pub(super) fn numbered_runs(on_progress: &mut dyn FnMut(&Progress)) -> impl FnMut(&Progress) + '_ {
    let mut run = 0;
    let mut last_iteration = 0;
    move |p: &Progress| {
        if p.iteration <= last_iteration {
            run += 1;
        }
        last_iteration = p.iteration;
        let mut p = p.clone();
        p.run = run;
        on_progress(&p)
    }
}

/// Run one optimiser to the end.
pub(super) fn run_one(
    mut opt: Optimizer,
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<(Solution, StepStatus), SolveError> {
    loop {
        let before = opt.iteration;
        let st = opt.step()?;
        if opt.iteration != before {
            on_progress(&opt.progress());
        }
        if st != StepStatus::Continue {
            return Ok((opt.solution(), st));
        }
    }
}

pub(super) fn make_ocp(profile: &PitcherProfile, limits: &Limits, opts: &SolveOptions) -> Ocp {
    let mode = if opts.exact { Mode::Exact } else { Mode::Lp };
    let mut ocp = Ocp::new(profile, limits, mode);
    ocp.release_above_ground = opts.release_above_ground;
    ocp
}

/// Relative size of the perturbation of the second forward ramp of [`standard_starts`].
pub const RAMP_PERTURBATION: f64 = 1e-3;

/// The multi-start of ERRATA 9 (documented in the module docs and the report): the start (46),
/// forward ramp η = +1/6 Nm for k = 10..80; the same ramp with each increment scaled by
/// 1 + [`RAMP_PERTURBATION`]·sin k; and the mirror image η = −1/6 Nm of (46) ("no a priori
/// preference on the starting direction"); each with the release line that throws farthest
/// for the unperturbed torque. In this order: on 2 threads the two forward ramps run side by
/// side (the mirrored one fails at once with the ground constraint, see the module docs).
///
/// Why the perturbed ramp: which optimum a run from (46) ends in is decided by rounding-sized
/// details of its first iterations. Of 15 runs at Q_max 3.787 from (46) with its increments
/// scaled by 1 + δ sin k (δ from 2e-15 to 1e-6), 3 ended in a weaker optimum released at 32°
/// (11.54 m) and 2 more below 13.45 m; a table from such a first row stays 20–35 % short in
/// every row. The perturbed ramp is a second, nearly independent draw: with it, the best of
/// the two was 13.45–13.48 m in all 15 (`examples/pitch_robustness.rs --row1 --rows 1`).
pub fn standard_starts(ocp: &Ocp) -> Vec<(String, Controls)> {
    let forward = paper_start(ocp, 1.0);
    let mut perturbed = forward.clone();
    for (k, e) in perturbed.eta.iter_mut().enumerate() {
        *e *= 1.0 + RAMP_PERTURBATION * (k as f64).sin();
    }
    vec![
        ("forward ramp (46)".into(), forward),
        ("forward ramp (46), perturbed".into(), perturbed),
        ("backward ramp (46 mirrored)".into(), paper_start(ocp, -1.0)),
    ]
}

/// One start run to its end: the start's own simulation (exact mode keeps a start that meets
/// the pointwise limits if the run ends shorter), the run, its label.
fn run_start(
    ocp: &Ocp,
    label: String,
    st: Controls,
    opts: &SolveOptions,
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<Solution, SolveError> {
    // exact mode: a start that meets the pointwise limits (the Lᵖ optimum) is itself a
    // feasible answer; if the run from it ends shorter, the start is kept
    let start_sol = (ocp.mode == Mode::Exact)
        .then(|| simulate_ocp(ocp, &st).ok())
        .flatten()
        .filter(within_limits);
    let opt = Optimizer::from_start(ocp.clone(), st, opts.clone())?;
    let (mut sol, _) = run_one(opt, on_progress)?;
    if let Some(s0) = start_sol
        && s0.distance_m > sol.distance_m
    {
        sol = start_returned(s0, sol, "run from this start");
    }
    sol.start_label = label;
    Ok(sol)
}

/// Does `s` meet every limit pointwise (to rounding)?
fn within_limits(s: &Solution) -> bool {
    s.margins.iter().all(|m| m.margin >= -1e-9 * m.limit)
}

/// The start's own simulation `s0` in place of `run` (the `what`, e.g. "run from this start"),
/// which ended shorter: not converged, with the run's work and the reason.
fn start_returned(s0: Solution, run: Solution, what: &str) -> Solution {
    Solution {
        stop_reason: format!(
            "the {what} ended shorter ({:.3} m, {}); the start is returned",
            run.distance_m, run.stop_reason
        ),
        converged: false,
        iterations: run.iterations,
        forward_passes: run.forward_passes,
        adjoint_passes: run.adjoint_passes,
        ..s0
    }
}

/// The runs of `starts`, in their order. With `opts.threads` ≥ 2 they run side by side on
/// scoped threads (the starts do not depend on each other); the first on the caller's thread
/// reports its progress as it goes, the others' reports are passed on in order once it is
/// done. The results are the same numbers whatever the thread count.
fn run_starts(
    ocp: &Ocp,
    starts: Vec<(String, Controls)>,
    opts: &SolveOptions,
    on_progress: &mut dyn FnMut(&Progress),
) -> Vec<Result<Solution, SolveError>> {
    let threads = opts.threads.max(1).min(starts.len().max(1));
    if threads <= 1 {
        return starts
            .into_iter()
            .map(|(label, st)| run_start(ocp, label, st, opts, on_progress))
            .collect();
    }
    // start i runs on worker i mod threads (worker 0: the caller's thread)
    let mut lanes: Vec<Vec<(usize, String, Controls)>> = vec![Vec::new(); threads];
    for (i, (label, st)) in starts.into_iter().enumerate() {
        lanes[i % threads].push((i, label, st));
    }
    let mut mine = lanes.remove(0);
    type Lane = Vec<(usize, Result<Solution, SolveError>, Vec<Progress>)>;
    let (first, others): (Lane, Vec<Lane>) = std::thread::scope(|scope| {
        let handles: Vec<_> = lanes
            .into_iter()
            .map(|lane| {
                scope.spawn(move || {
                    lane.into_iter()
                        .map(|(i, label, st)| {
                            let mut seen = Vec::new();
                            let r = run_start(ocp, label, st, opts, &mut |p: &Progress| {
                                seen.push(p.clone())
                            });
                            (i, r, seen)
                        })
                        .collect::<Lane>()
                })
            })
            .collect();
        let first: Lane = mine
            .drain(..)
            .map(|(i, label, st)| (i, run_start(ocp, label, st, opts, on_progress), Vec::new()))
            .collect();
        let others = handles
            .into_iter()
            .map(|h| {
                h.join().unwrap_or_else(|_| {
                    vec![(
                        usize::MAX,
                        Err(SolveError::Numerical("a start's thread panicked".into())),
                        Vec::new(),
                    )]
                })
            })
            .collect();
        (first, others)
    });
    let mut all: Lane = first
        .into_iter()
        .chain(others.into_iter().flatten())
        .collect();
    all.sort_by_key(|r| r.0);
    all.into_iter()
        .map(|(_, r, seen)| {
            seen.iter().for_each(&mut *on_progress);
            r
        })
        .collect()
}

/// Run the given starts on `ocp`, keep the farthest converged throw that meets the pointwise
/// limits (else the farthest converged one, else the farthest of all; in exact mode simply the
/// farthest).
pub(super) fn best_of(
    ocp: &Ocp,
    starts: Vec<(String, Controls)>,
    opts: &SolveOptions,
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<Solution, SolveError> {
    let mut best: Option<Solution> = None;
    let mut last_err = None;
    let (mut fp, mut ap, mut it) = (0, 0, 0);
    for r in run_starts(ocp, starts, opts, on_progress) {
        match r {
            Ok(sol) => {
                fp += sol.forward_passes;
                ap += sol.adjoint_passes;
                it += sol.iterations;
                // a converged result meeting the pointwise limits (Lᵖ: no repair needed)
                // beats a converged one that breaks them, which beats an unconverged one; then
                // the farther throw (exact mode: every iterate meets the limits, the method is
                // feasible, so a converged run beats a farther unconverged one)
                let better = |b: &Solution| rank(&sol) > rank(b);
                if best.as_ref().is_none_or(better) {
                    best = Some(sol);
                }
            }
            // a cancelled or failed run ends the solve only if no start gave a result
            Err(e) => last_err = Some(e),
        }
    }
    match best {
        Some(mut b) => {
            b.forward_passes = fp;
            b.adjoint_passes = ap;
            b.iterations = it;
            Ok(b)
        }
        None => Err(last_err.unwrap_or_else(|| SolveError::Infeasible("no start".into()))),
    }
}

/// Exact mode's start at `limits` when none is given: the Lᵖ optimum. At the profile's own
/// Q_max that is the Lᵖ multi-start; above it, the continuation in Q_max (the Lᵖ path) *and* the
/// standard starts at `limits` are solved, and the better by [`rank`] is the start (the work of
/// both counted). The two can end in different optima, and the farther Lᵖ optimum leads the
/// exact run farther: at Table 2's Q_max = 5 the continuation ends at 20.04 m, the forward ramp
/// at 20.23 m (a deeper backswing, q1 down to −0.56 rad against −0.63), and exact mode reaches
/// 21.17 m from the latter against 20.92 m from the former. At Table 2's other rows the
/// continuation wins (measured). With `opts.threads` ≥ 2 the standard starts run on a
/// second thread beside the continuation; the result does not depend on it.
fn exact_mode_lp_start(
    profile: &PitcherProfile,
    limits: &Limits,
    lp_opts: &SolveOptions,
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<Solution, SolveError> {
    let above_base = limits.qm_dot_max_rad_s > profile.limits.qm_dot_max_rad_s + 1e-9;
    if !above_base || !lp_opts.multistart {
        return solve_with_starts(profile, limits, None, lp_opts.clone(), on_progress);
    }
    let cold = || {
        let starts = standard_starts(&make_ocp(profile, limits, lp_opts));
        let opts = SolveOptions {
            threads: 1,
            ..lp_opts.clone()
        };
        let mut seen = Vec::new();
        let r = solve_with_starts(profile, limits, Some(starts), opts, &mut |p: &Progress| {
            seen.push(p.clone())
        });
        (r, seen)
    };
    let (chain, (cold, seen)) = if lp_opts.threads >= 2 {
        std::thread::scope(|scope| {
            let h = scope.spawn(cold);
            let chain = solve_with_starts(profile, limits, None, lp_opts.clone(), on_progress);
            let other = h.join().unwrap_or_else(|_| {
                let e = SolveError::Numerical("the standard starts' thread panicked".into());
                (Err(e), Vec::new())
            });
            (chain, other)
        })
    } else {
        let chain = solve_with_starts(profile, limits, None, lp_opts.clone(), on_progress);
        (chain, cold())
    };
    seen.iter().for_each(&mut *on_progress);
    match (chain, cold) {
        (Ok(a), Ok(b)) => Ok(better_of(a, b)),
        (Ok(a), Err(_)) | (Err(_), Ok(a)) => Ok(a),
        (Err(e), Err(_)) => Err(e),
    }
}

/// The better of two results by [`rank`] (the first on a tie), with the work of both.
pub(super) fn better_of(a: Solution, b: Solution) -> Solution {
    let (mut best, other) = if rank(&b) > rank(&a) { (b, a) } else { (a, b) };
    Work::of(&other).add_to(&mut best);
    best
}

/// How [`best_of`] and [`continuation_row`] rank results (larger is better): converged and
/// within the pointwise limits, then converged, then the distance. The same in both modes.
fn rank(s: &Solution) -> (bool, bool, f64) {
    let ok = violation_ratios(s).iter().all(|v| *v <= 1.0);
    (s.converged && ok, s.converged, s.distance_m)
}

/// Where a continuation in Q_max goes on from once the row at `q` is solved: that row, unless
/// the row it went on from (`base`) ranks higher by [`rank`] (converged within the pointwise
/// limits, then converged, then farther). A row's solution meets the limits of every later,
/// looser row, so the best row so far is always a feasible warm start. A row that ended
/// unconverged (in a farther family it could not finish) or converged shorter than its start
/// is a poor one: the next row from it fell to 2.98 m at Q_max 8 (from 35.6 m unconverged at
/// Q_max 7) and to 18.4 m (from 37.1 m), in chains of `examples/pitch_robustness.rs`.
pub fn advance_chain(base: &mut Option<(f64, Solution)>, q: f64, row: &Solution) {
    if base.as_ref().is_none_or(|(_, b)| rank(row) >= rank(b)) {
        *base = Some((q, row.clone()));
    }
}

/// Initial barrier parameter of a continuation row's retry (see [`continuation_row`]).
pub(super) const RETRY_MU: f64 = 1e-3;

/// One row of the continuation in Q_max (Lᵖ mode): the solve from the previous row's solution
/// `prev` (controls and distance, at Q_max `prev_q`), which meets this row's looser limits, so
/// the row's optimum throws at least as far. The run keeps μ0 = 0.1 (see `lp_row` in table.rs).
/// A run that ends unconverged or shorter than its start has gone wrong: the path of a
/// continuation is sensitive to rounding-sized differences of its start (measured with
/// `examples/pitch_robustness.rs`: a relative change of 1e-12 in the torques left the rows at
/// Q_max 6 and 7 short and unconverged), so such a row is solved once more from the same
/// start with the small μ0 [`RETRY_MU`], and the better of the two results is kept
/// ([`best_of`]'s ranking), with the work of both; if that is still shorter than the start,
/// the start is returned, not converged ([`not_shorter_than_start`]). A run that succeeds is
/// returned as it is.
pub fn continuation_row(
    profile: &PitcherProfile,
    limits: &Limits,
    prev_q: f64,
    prev: (&Controls, f64),
    opts: &SolveOptions,
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<Solution, SolveError> {
    let label = format!("continuation from Q_max = {prev_q}");
    let warm = vec![(label.clone(), prev.0.clone())];
    let first = solve_with_starts(profile, limits, Some(warm), opts.clone(), on_progress)?;
    if first.converged && first.distance_m >= prev.1 || opts.cancelled() {
        return Ok(first);
    }
    let retry_opts = SolveOptions {
        initial_mu: opts.initial_mu.or(Some(RETRY_MU)),
        ..opts.clone()
    };
    let warm = vec![(
        format!("{label}, retried with μ0 = {RETRY_MU:e}"),
        prev.0.clone(),
    )];
    // a retry that cannot be evaluated leaves the first result
    let best = match solve_with_starts(profile, limits, Some(warm), retry_opts, on_progress) {
        Ok(second) => better_of(first, second),
        Err(_) => first,
    };
    Ok(not_shorter_than_start(profile, limits, prev, best, &label))
}

/// A continuation row whose runs all ended shorter than their start: the start itself, within
/// this row's (looser) limits, reported as not converged with the runs' work, instead of a throw
/// shorter than the previous row's. Measured in chains of `examples/pitch_robustness.rs`: a
/// row warm-started from a far optimum of an earlier row (18.1 m at Q_max 4) ended at 3.0 m
/// after both runs, and the table would have printed it. A start that breaks this row's
/// pointwise limits (it cannot, coming from a row with tighter ones, but the check is cheap)
/// leaves the row's own result.
fn not_shorter_than_start(
    profile: &PitcherProfile,
    limits: &Limits,
    (start, start_m): (&Controls, f64),
    row: Solution,
    label: &str,
) -> Solution {
    if row.distance_m >= start_m {
        return row;
    }
    match super::simulate(profile, start, limits) {
        Ok(s0) if within_limits(&s0) => Solution {
            start_label: label.to_string(),
            ..start_returned(s0, row, "runs from the start")
        },
        _ => row,
    }
}

/// Pointwise violation ratios (peak/limit) of q̇m and power.
pub(super) fn violation_ratios(s: &Solution) -> [f64; 2] {
    let r = |name: &str| {
        s.margins
            .iter()
            .find(|m| m.name == name)
            .map(|m| m.peak / m.limit)
            .unwrap_or(0.0)
    };
    [r("qm_dot"), r("power")]
}

/// Solve (33). With a `start`, one run from there. Without, the multi-start of
/// [`standard_starts`]; the best converged result wins. In Lᵖ mode a solution breaking a
/// pointwise limit triggers a re-solve with the Lᵖ bound tightened by the violation ratio.
pub fn solve(
    profile: &PitcherProfile,
    limits: &Limits,
    start: Option<&Controls>,
    opts: SolveOptions,
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<Solution, SolveError> {
    let mut numbered = numbered_runs(on_progress);
    solve_with_starts(
        profile,
        limits,
        start.map(|s| vec![("given start".to_string(), s.clone())]),
        opts,
        &mut numbered,
    )
}

/// [`solve`] with an explicit list of labelled starts (`None` = [`standard_starts`]).
pub fn solve_with_starts(
    profile: &PitcherProfile,
    limits: &Limits,
    starts: Option<Vec<(String, Controls)>>,
    opts: SolveOptions,
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<Solution, SolveError> {
    validate_limits(limits, profile.initial.tau0_nm)?;
    let opts = with_deadline(opts)?;
    let mut ocp = make_ocp(profile, limits, &opts);
    // the work of the runs that made the start (exact mode's Lᵖ solve, the continuation)
    let mut prior = Work::default();
    let starts = match starts {
        Some(s) => s,
        // exact mode starts from the Lᵖ optimum: it meets the pointwise limits (checked and
        // repaired there), so it is a feasible start, and exact mode shows what the
        // approximation (15)-(16) gives away
        None if opts.exact => {
            let lp_opts = SolveOptions {
                exact: false,
                ..opts.clone()
            };
            let lp = exact_mode_lp_start(profile, limits, &lp_opts, on_progress)?;
            prior.add(&lp);
            vec![(format!("Lᵖ optimum ({})", lp.start_label), lp.controls)]
        }
        None if opts.multistart => {
            // continuation in Q_max (see the module docs), the path of `pitch table`: above the
            // profile's own limit, that limit is solved from the standard starts, then the
            // whole numbers in between and the requested limit, each warm-started from the
            // last only (cold starts end in weaker optima there, as in [`solve_table`])
            let q_base = profile.limits.qm_dot_max_rad_s;
            let q_goal = limits.qm_dot_max_rad_s;
            if q_goal > q_base + 1e-9 {
                let mut lim = limits.clone();
                lim.qm_dot_max_rad_s = q_base;
                let base_ocp = make_ocp(profile, &lim, &opts);
                let first = solve_with_starts(
                    profile,
                    &lim,
                    Some(standard_starts(&base_ocp)),
                    opts.clone(),
                    on_progress,
                )?;
                prior.add(&first);
                let mut base = Some((q_base, first));
                for q in continuation_path(q_base, q_goal) {
                    if q >= q_goal - 1e-9 {
                        break;
                    }
                    let (from, b) = base.as_ref().expect("the first row is the chain's base");
                    lim.qm_dot_max_rad_s = q;
                    let prev = (&b.controls, b.distance_m);
                    let row = continuation_row(profile, &lim, *from, prev, &opts, on_progress)?;
                    prior.add(&row);
                    advance_chain(&mut base, q, &row);
                }
                let (from, b) = base.expect("the first row is the chain's base");
                vec![(
                    format!("continuation from Q_max = {from} (path from {q_base})"),
                    b.controls,
                )]
            } else {
                standard_starts(&ocp)
            }
        }
        None => standard_starts(&ocp).into_iter().take(1).collect(),
    };
    for s in &starts {
        if s.1.eta.len() != ocp.n {
            return Err(SolveError::Evaluation(format!(
                "start has {} torque increments, the profile's grid has N = {}",
                s.1.eta.len(),
                ocp.n
            )));
        }
    }
    let mut opts = opts;
    if ocp.mode == Mode::Exact && opts.initial_mu.is_none() {
        opts.initial_mu = Some(1e-4);
    }
    let mut sol = best_of(&ocp, starts.clone(), &opts, on_progress)?;
    if ocp.mode == Mode::Lp {
        for _ in 0..opts.pointwise_repairs {
            let r = violation_ratios(&sol);
            if r.iter().all(|v| *v <= 1.0) {
                break;
            }
            for i in 0..2 {
                if r[i] > 1.0 {
                    ocp.lp_tighten[i] /= r[i] * 1.002;
                }
            }
            // re-solve from the solution that broke the limit (slowed down just enough to meet
            // the tightened bound, see `from_start`)
            let st = vec![(
                format!("repair of {}", sol.start_label),
                sol.controls.clone(),
            )];
            // warm start from a converged solution: a small initial barrier parameter (as for
            // exact mode) keeps the barrier from pushing the nearly optimal iterate back into the
            // interior. An unconverged one keeps μ0: the larger barrier lets it leave its bad
            // neighbourhood (measured before segment pinning: with 1e-4, row 9 ended at 18 m).
            let repair_opts = SolveOptions {
                initial_mu: match (opts.initial_mu, sol.converged) {
                    (None, true) => Some(REPAIR_MU),
                    (mu, _) => mu,
                },
                ..opts.clone()
            };
            let mut s2 = best_of(&ocp, st, &repair_opts, on_progress)?;
            Work::of(&sol).add_to(&mut s2);
            sol = s2;
        }
        sol.lp_tighten = ocp.lp_tighten;
    }
    prior.add_to(&mut sol);
    Ok(sol)
}

/// Iterations and passes of runs whose result is not the one returned (starts, repaired and
/// retried runs), added to the one that is.
#[derive(Default)]
struct Work {
    iterations: usize,
    forward_passes: usize,
    adjoint_passes: usize,
}

impl Work {
    fn of(s: &Solution) -> Self {
        let mut w = Self::default();
        w.add(s);
        w
    }
    fn add(&mut self, s: &Solution) {
        self.iterations += s.iterations;
        self.forward_passes += s.forward_passes;
        self.adjoint_passes += s.adjoint_passes;
    }
    fn add_to(&self, s: &mut Solution) {
        s.iterations += self.iterations;
        s.forward_passes += self.forward_passes;
        s.adjoint_passes += self.adjoint_passes;
    }
}

/// `opts` with the deadline of the whole call set from its wall-clock budget (if not set by an
/// enclosing call already); a budget that cannot be met is refused before any work.
pub(super) fn with_deadline(mut opts: SolveOptions) -> Result<SolveOptions, SolveError> {
    if let Some(lim) = opts.wall_clock_limit_s {
        if !(lim >= 0.0 && lim.is_finite()) {
            return Err(SolveError::InvalidLimits(format!(
                "wall-clock budget {lim} s: expected a finite budget ≥ 0 s"
            )));
        }
        // a budget too large for the clock (1e20 s) is no deadline at all, not a panic
        if opts.deadline.is_none() {
            opts.deadline = Duration::try_from_secs_f64(lim)
                .ok()
                .and_then(|d| Instant::now().checked_add(d));
        }
    }
    Ok(opts)
}

/// The Q_max values a continuation from `q_base` to `q_goal` passes through: the whole numbers
/// strictly between (the Table 2 grid: `solve --qmax 7` takes the path of the table, 3.787 → 4
/// → 5 → 6 → 7), then `q_goal`.
pub(super) fn continuation_path(q_base: f64, q_goal: f64) -> Vec<f64> {
    let mut path = Vec::new();
    let mut q = q_base;
    loop {
        let next = (q + 1e-9).ceil();
        if next >= q_goal - 1e-9 {
            break;
        }
        path.push(next);
        q = next;
    }
    path.push(q_goal);
    path
}

/// Initial barrier parameter of a pointwise repair's warm start: the μ exact mode uses for its
/// warm start from the Lᵖ optimum (see [`SolveOptions::initial_mu`]).
pub(super) const REPAIR_MU: f64 = 1e-4;

#[cfg(test)]
mod tests {
    use super::*;

    /// A continuation row that ends unconverged (here: an iteration cap far too small) is
    /// solved once more from the same start with μ0 = RETRY_MU, and the work of both runs is
    /// counted; one that succeeds is the plain warm-started solve.
    #[test]
    fn a_failed_continuation_row_is_retried_from_its_start_with_a_small_mu0() {
        // row 1 of Table 2, and the limits of row 2
        let p = PitcherProfile::load(&crate::profile::resolve("dlr-pitcher", "pitchers")).unwrap();
        let row1 = solve(&p, &p.limits, None, SolveOptions::default(), &mut |_| {}).unwrap();
        assert!(row1.converged);
        let mut lim = p.limits.clone();
        lim.qm_dot_max_rad_s = 4.0;
        let start = (&row1.controls, row1.distance_m);
        let capped = SolveOptions {
            max_iterations: 12,
            pointwise_repairs: 0,
            ..SolveOptions::default()
        };
        let mut firsts = Vec::new(); // (μ at each run's first iteration)
        let r = continuation_row(&p, &lim, 3.787, start, &capped, &mut |pr: &Progress| {
            if pr.iteration == 1 {
                firsts.push(pr.mu);
            }
        })
        .unwrap();
        assert!(!r.converged);
        assert_eq!(firsts.len(), 2, "two runs: {firsts:?}");
        assert!(firsts[0] > 1e-2, "the first run keeps μ0 = 0.1: {firsts:?}");
        assert!(
            firsts[1] <= RETRY_MU,
            "the retry starts at μ0 = 1e-3: {firsts:?}"
        );
        assert_eq!(r.iterations, 24, "both runs' iterations are counted");
        // a row that converges the first time: exactly the warm-started solve
        let ok = continuation_row(
            &p,
            &lim,
            3.787,
            start,
            &SolveOptions::default(),
            &mut |_| {},
        )
        .unwrap();
        let warm = vec![("w".to_string(), row1.controls.clone())];
        let plain =
            solve_with_starts(&p, &lim, Some(warm), SolveOptions::default(), &mut |_| {}).unwrap();
        assert!(ok.converged && ok.distance_m >= row1.distance_m);
        assert_eq!(ok.iterations, plain.iterations);
        assert_eq!(ok.distance_m.to_bits(), plain.distance_m.to_bits());
    }

    /// The start (46) simulated at the profile's limits: a [`Solution`] to vary.
    fn simulated_paper_start() -> Solution {
        let p = PitcherProfile::load(&crate::profile::resolve("dlr-pitcher", "pitchers")).unwrap();
        let ocp = make_ocp(&p, &p.limits, &SolveOptions::default());
        crate::pitch::solver::simulate(&p, &paper_start(&ocp, 1.0), &p.limits).unwrap()
    }

    /// A converged result beats a farther unconverged one, in either mode (exact runs are
    /// feasible at every iterate, but an unconverged one is not an optimum); among converged
    /// ones the farther throw wins.
    #[test]
    fn a_converged_result_outranks_a_farther_unconverged_one() {
        let base = simulated_paper_start();
        let converged = Solution {
            converged: true,
            ..base.clone()
        };
        let farther_unconverged = Solution {
            converged: false,
            distance_m: base.distance_m + 5.0,
            ..base.clone()
        };
        assert!(rank(&converged) > rank(&farther_unconverged));
        let farther_converged = Solution {
            distance_m: base.distance_m + 1.0,
            ..converged.clone()
        };
        assert!(rank(&farther_converged) > rank(&converged));
    }

    /// The chain goes on from the row just solved unless it ranks below its base: an
    /// unconverged row (however far) or a converged one shorter than the base leaves the base;
    /// a converged row at least as far replaces it, with its own Q_max.
    #[test]
    fn the_chain_goes_on_from_the_best_row_so_far() {
        let sim = simulated_paper_start();
        let at = |d: f64, converged: bool| Solution {
            converged,
            distance_m: d,
            ..sim.clone()
        };
        let mut base = None;
        advance_chain(&mut base, 6.0, &at(24.4, true));
        let base_of = |b: &Option<(f64, Solution)>| b.as_ref().map(|(q, s)| (*q, s.distance_m));
        assert_eq!(base_of(&base), Some((6.0, 24.4)));
        advance_chain(&mut base, 7.0, &at(35.6, false));
        assert_eq!(
            base_of(&base),
            Some((6.0, 24.4)),
            "an unconverged row is no base"
        );
        advance_chain(&mut base, 8.0, &at(3.0, true));
        assert_eq!(base_of(&base), Some((6.0, 24.4)), "nor a shorter one");
        advance_chain(&mut base, 9.0, &at(30.8, true));
        assert_eq!(base_of(&base), Some((9.0, 30.8)));
        // the first row is the base whatever it is
        let mut first = None;
        advance_chain(&mut first, 3.787, &at(11.5, false));
        assert_eq!(base_of(&first), Some((3.787, 11.5)));
    }

    /// A continuation row whose runs ended shorter than their start returns the start (its
    /// simulation at the row's limits), not converged, with the runs' work and the reason; a
    /// row at least as far as its start is returned as it is.
    #[test]
    fn a_row_shorter_than_its_start_returns_the_start() {
        let p = PitcherProfile::load(&crate::profile::resolve("dlr-pitcher", "pitchers")).unwrap();
        let ocp = make_ocp(&p, &p.limits, &SolveOptions::default());
        let start = paper_start(&ocp, 1.0);
        let sim = simulated_paper_start();
        let mut lim = p.limits.clone();
        lim.qm_dot_max_rad_s = 5.0; // a looser row than the start's
        let short = Solution {
            converged: true,
            distance_m: sim.distance_m - 0.5,
            iterations: 1234,
            forward_passes: 5678,
            stop_reason: "converged: test".into(),
            ..sim.clone()
        };
        let out = not_shorter_than_start(&p, &lim, (&start, sim.distance_m), short, "from (46)");
        assert!(!out.converged);
        assert_eq!(out.distance_m.to_bits(), sim.distance_m.to_bits());
        assert_eq!(out.controls.eta, start.eta);
        assert_eq!((out.iterations, out.forward_passes), (1234, 5678));
        assert_eq!(out.start_label, "from (46)");
        assert!(
            out.stop_reason.contains("ended shorter"),
            "{}",
            out.stop_reason
        );
        let farther = Solution {
            converged: true,
            distance_m: sim.distance_m + 0.5,
            ..sim.clone()
        };
        let kept = not_shorter_than_start(&p, &lim, (&start, sim.distance_m), farther, "x");
        assert!(kept.converged);
        assert_eq!(kept.distance_m, sim.distance_m + 0.5);
    }

    #[test]
    fn continuation_passes_through_the_table_rows() {
        // `solve --qmax 9` from the DLR profile's 3.787 rad/s takes the rows of Table 2
        assert_eq!(
            continuation_path(3.787, 9.0),
            vec![4.0, 5.0, 6.0, 7.0, 8.0, 9.0]
        );
        assert_eq!(continuation_path(3.787, 4.0), vec![4.0]);
        assert_eq!(continuation_path(3.787, 5.5), vec![4.0, 5.0, 5.5]);
        // a whole-number base is not repeated
        assert_eq!(continuation_path(4.0, 6.0), vec![5.0, 6.0]);
    }
}
