//! `swinglab pitch ...` (pitcher-core issue): solve one optimal control problem or the paper's
//! Table 2, headless. Progress goes to stderr (on a terminal a line rewritten in place, into a
//! file or a pipe whole lines, see [`ProgressLine`]); results to stdout (human or `--json`). Limits
//! outside their physical range (the profile key's, see `pitch::profile::ranges`) and budgets
//! that cannot be met are refused before any work (exit 1); a result that is not one (not
//! converged) is printed and exits 2.
use crate::cli::outln;
use crate::cli::reader::ReaderWatch;
use crate::pitch::profile::ranges;
use crate::pitch::solver::{
    DEFAULT_SOLVE_BUDGET_S, DEFAULT_TABLE_BUDGET_S, PAPER_TABLE2, SolveOptions, TABLE2_QMAX,
    default_threads, solve_table,
};
use crate::pitch::{Limits, PitcherProfile, Progress, Solution, solve};
use crate::profile::Range;
use clap::{Args, Subcommand};
use serde_json::json;
use std::io::{IsTerminal, Write};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

#[derive(Subcommand, Debug)]
pub enum PitchCommand {
    /// Solve the discrete optimal control problem (33) for one set of limits.
    Solve(SolveArgs),
    /// Reproduce Table 2 (Q_max = 3.787 … 9 rad/s) with the paper's values side by side.
    /// Into a pipe or a file each row is written as soon as it is solved; on a terminal the
    /// table follows the progress lines at the end.
    Table(TableArgs),
}

#[derive(Args, Debug)]
pub struct SolveArgs {
    /// Pitcher profile: a path, or a name under profiles/pitchers/ (e.g. dlr-pitcher).
    pub profile: String,
    /// Motor speed limit Q_max of (10) in rad/s (default: the profile's; 1 to 20). Above the
    /// profile's value the solve continues from the profile's optimum through the whole
    /// numbers in between, the path of `pitch table`.
    #[arg(long, allow_hyphen_values = true)]
    pub qmax: Option<f64>,
    /// Power limit P_max of (11) in W (default: the profile's; 1 to 10 000).
    #[arg(long, allow_hyphen_values = true)]
    pub pmax: Option<f64>,
    /// Pointwise constraints (10)-(11) at every step instead of the Lᵖ approximation (16);
    /// starts from the Lᵖ optimum.
    #[arg(long)]
    pub exact: bool,
    /// Drop the spring-range constraint |qm − q1| ≤ 0.25 rad (for comparison).
    #[arg(long)]
    pub no_spring_range: bool,
    /// Machine-readable output (JSON on stdout).
    #[arg(long)]
    pub json: bool,
    /// Wall-clock budget of the whole solve in seconds; a solve that reaches it stops and
    /// reports its best iterate as not converged (exit 2).
    #[arg(long, default_value_t = DEFAULT_SOLVE_BUDGET_S, allow_hyphen_values = true)]
    pub max_seconds: f64,
    /// Threads for independent runs (the starts of the multi-start side by side); the result
    /// does not depend on it.
    // signed, and `-1` taken as a value: a negative count reaches `check_budget`
    #[arg(long, default_value_t = default_threads() as i64, allow_hyphen_values = true)]
    pub threads: i64,
}

#[derive(Args, Debug)]
pub struct TableArgs {
    /// Pitcher profile: a path, or a name under profiles/pitchers/ (e.g. dlr-pitcher).
    pub profile: String,
    /// Pointwise constraints (10)-(11) at every step instead of the Lᵖ approximation (16);
    /// each row starts from its Lᵖ optimum and from the previous exact row.
    #[arg(long)]
    pub exact: bool,
    /// Drop the spring-range constraint |qm − q1| ≤ 0.25 rad (for comparison).
    #[arg(long)]
    pub no_spring_range: bool,
    /// Machine-readable output (JSON on stdout, every column).
    #[arg(long)]
    pub json: bool,
    /// Every column of Table 2, ours / paper (about 180 characters wide); the default fits 80.
    #[arg(long)]
    pub wide: bool,
    /// Wall-clock budget of the whole table in seconds; rows still running when it is reached
    /// stop and are reported as not converged (exit 2).
    #[arg(long, default_value_t = DEFAULT_TABLE_BUDGET_S, allow_hyphen_values = true)]
    pub max_seconds: f64,
    /// Threads for independent runs (the first row's starts; with --exact the Lᵖ rows one
    /// row ahead of the exact ones); the result does not depend on it.
    // signed, and `-1` taken as a value: a negative count reaches `check_budget`
    #[arg(long, default_value_t = default_threads() as i64, allow_hyphen_values = true)]
    pub threads: i64,
}

/// Exit code of a command whose result is not a result (a row not converged): the output is
/// printed, and the shell sees the failure.
const NOT_CONVERGED: u8 = 2;

/// Refuse `--NAME VALUE` outside the profile key's physical range, before any work.
fn check_range(flag: &str, v: f64, r: &Range) -> anyhow::Result<()> {
    if !r.contains(v) {
        anyhow::bail!("--{flag} {}: expected {}", short(v), r.describe(flag));
    }
    Ok(())
}

/// A value as the user would type it: `1e308`, not its 309 digits.
fn short(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        v.to_string()
    }
}

/// The longest wall-clock budget `--max-seconds` accepts, s: one day. The exact table, the
/// longest run, takes minutes (DEFAULT_TABLE_BUDGET_S); a larger value is a typo, not a budget.
const MAX_BUDGET_S: f64 = 86_400.0;

/// Refuse a wall-clock budget that cannot be met (or is no budget), and a thread count below 1;
/// the thread count as a `usize`.
fn check_budget(max_seconds: f64, threads: i64) -> anyhow::Result<usize> {
    if !(max_seconds.is_finite() && max_seconds > 0.0 && max_seconds <= MAX_BUDGET_S) {
        anyhow::bail!(
            "--max-seconds {}: expected a wall-clock budget 0 < s ≤ {MAX_BUDGET_S} s (one day)",
            short(max_seconds)
        );
    }
    usize::try_from(threads)
        .ok()
        .filter(|&n| n >= 1)
        .ok_or_else(|| anyhow::anyhow!("--threads {threads}: expected at least 1 thread"))
}

pub fn run(c: PitchCommand) -> anyhow::Result<ExitCode> {
    match c {
        PitchCommand::Solve(a) => run_solve(a),
        PitchCommand::Table(a) => run_table(a),
    }
}

fn load(arg: &str) -> anyhow::Result<PitcherProfile> {
    let found = crate::profile::find(arg, "pitchers")?;
    if let Some(note) = found.note(arg) {
        errln!("swinglab: note: {note}");
    }
    Ok(PitcherProfile::load(&found.path)?)
}

/// How often the in-place progress line on a terminal is redrawn at most, s: 5 times a second,
/// as fast as a reader follows the numbers (every iteration would flood a slow SSH link).
const TERMINAL_PERIOD_S: f64 = 0.2;

/// How often a progress line goes to stderr at most when stderr is a file or a pipe, s: a long
/// solve (the budgets are DEFAULT_SOLVE_BUDGET_S and DEFAULT_TABLE_BUDGET_S) shows that it is
/// alive with 12 lines a minute, and a solve of a second or two writes only its last line.
const LOG_PERIOD_S: f64 = 5.0;

/// The iterations' progress on stderr. On a terminal one line rewritten in place (`\r`) at
/// most every [`TERMINAL_PERIOD_S`]; into a file or a pipe (a log) no carriage returns, only
/// whole lines: one at most every [`LOG_PERIOD_S`], and at [`ProgressLine::end`] (a solve or a
/// table row ends) the last iteration, which is the line a terminal leaves visible.
struct ProgressLine<W: Write> {
    out: W,
    terminal: bool,
    /// When the last line was written (at first: when the progress started).
    last: Instant,
    /// Terminal: an in-place line is on the screen, unended.
    open: bool,
    /// Log: the newest iteration not written yet.
    pending: Option<Progress>,
}

impl ProgressLine<std::io::Stderr> {
    fn stderr() -> Self {
        let terminal = std::io::stderr().is_terminal();
        Self::new(std::io::stderr(), terminal, Instant::now())
    }
}

impl<W: Write> ProgressLine<W> {
    fn new(out: W, terminal: bool, now: Instant) -> Self {
        Self {
            out,
            terminal,
            last: now,
            open: false,
            pending: None,
        }
    }

    /// One iteration at time `now`.
    fn report(&mut self, p: &Progress, now: Instant) {
        let since = now.duration_since(self.last).as_secs_f64();
        if self.terminal {
            if since > TERMINAL_PERIOD_S || p.iteration == 1 {
                self.last = now;
                self.open = true;
                let _ = write!(self.out, "\r{}   ", progress_text(p));
                let _ = self.out.flush();
            }
        } else if since >= LOG_PERIOD_S {
            self.last = now;
            self.pending = None;
            let _ = writeln!(self.out, "{}", progress_text(p));
        } else {
            self.pending = Some(p.clone());
        }
    }

    /// The solve (or the table row) ended: end the terminal's line, or write the log's last
    /// iteration.
    fn end(&mut self) {
        if self.open {
            self.open = false;
            let _ = writeln!(self.out);
        }
        if let Some(p) = self.pending.take() {
            let _ = writeln!(self.out, "{}", progress_text(&p));
        }
    }
}

/// One iteration as the progress line shows it.
fn progress_text(p: &Progress) -> String {
    format!(
        "  iteration {:4}  D = {:7.3} m  violation {:.1e}  step {:.2e}  μ {:.1e}  KKT {:.1e}",
        p.iteration, p.distance_m, p.constraint_violation, p.step_size, p.mu, p.kkt_error
    )
}

fn solution_json(s: &Solution, solve_time_s: f64) -> serde_json::Value {
    let t = &s.trajectory;
    json!({
        "distance_m": s.distance_m,
        "max_qm_dot": s.max_qm_dot,
        "max_tau": s.max_tau,
        "max_power": s.max_power,
        "release_speed_mps": s.release_speed_mps,
        "release_angle_deg": s.release_angle_deg,
        "x_r_m": s.x_r_m,
        "t_r_s": s.t_r_s,
        "iterations": s.iterations,
        "solve_time_s": solve_time_s,
        "converged": s.converged,
        "forward_passes": s.forward_passes,
        "adjoint_passes": s.adjoint_passes,
        "start": s.start_label,
        "stop_reason": s.stop_reason,
        "lp_tighten": s.lp_tighten,
        "margins": s.margins.iter().map(|m| json!({
            "name": m.name, "limit": m.limit, "peak": m.peak, "margin": m.margin,
            "worst_time_s": m.worst_time_s})).collect::<Vec<_>>(),
        "warnings": s.warnings,
        "t_s": t.t_s, "tau": t.tau, "qm_dot": t.qm_dot, "power": t.power,
        "q1": t.q1, "q2": t.q2, "qm": t.qm,
    })
}

fn run_solve(a: SolveArgs) -> anyhow::Result<ExitCode> {
    let profile = load(&a.profile)?;
    let mut limits: Limits = profile.limits.clone();
    if let Some(q) = a.qmax {
        check_range("qmax", q, &ranges::QM_DOT_MAX_RAD_S)?;
        limits.qm_dot_max_rad_s = q;
    }
    if let Some(p) = a.pmax {
        check_range("pmax", p, &ranges::POWER_MAX_W)?;
        limits.power_max_w = p;
    }
    if a.no_spring_range {
        limits.spring_range_rad = None;
    }
    let threads = check_budget(a.max_seconds, a.threads)?;
    let opts = SolveOptions {
        exact: a.exact,
        wall_clock_limit_s: Some(a.max_seconds),
        threads,
        ..SolveOptions::default()
    };
    let t0 = Instant::now();
    let mut pr = ProgressLine::stderr();
    let sol = solve(&profile, &limits, None, opts, &mut |p| {
        pr.report(p, Instant::now())
    });
    pr.end();
    let sol = sol?;
    let dt = t0.elapsed().as_secs_f64();
    if a.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&solution_json(&sol, dt))?
        );
        return Ok(verdict_solve(&sol));
    }
    outln!(
        "{} — Q_max {} rad/s, P_max {} W, {} constraints{}",
        profile.name,
        limits.qm_dot_max_rad_s,
        limits.power_max_w,
        if a.exact { "pointwise (exact)" } else { "Lᵖ" },
        if limits.spring_range_rad.is_none() {
            ", spring range dropped"
        } else {
            ""
        }
    );
    outln!("  distance        {:8.3} m", sol.distance_m);
    outln!(
        "  release time    {:8.3} s   line x_r = {:.3} m",
        sol.t_r_s,
        sol.x_r_m
    );
    outln!(
        "  release speed   {:8.3} m/s at {:.2}° above the horizontal",
        sol.release_speed_mps,
        sol.release_angle_deg
    );
    outln!(
        "  max |q̇m| {:.3} rad/s   max |τ| {:.2} Nm   max |τ q̇m| {:.2} W",
        sol.max_qm_dot,
        sol.max_tau,
        sol.max_power
    );
    outln!("  margins (limit − peak, checked pointwise up to the release):");
    for m in &sol.margins {
        outln!(
            "    {:13} limit {:9.3}  peak {:9.3}  margin {:9.3}  at t = {:.3} s",
            m.name,
            m.limit,
            m.peak,
            m.margin,
            m.worst_time_s
        );
    }
    outln!(
        "  {} iterations, {} forward / {} adjoint passes, {:.2} s, converged: {}, start: {}",
        sol.iterations,
        sol.forward_passes,
        sol.adjoint_passes,
        dt,
        sol.converged,
        sol.start_label
    );
    outln!("  {}", sol.stop_reason);
    for w in &sol.warnings {
        outln!("  warning: {w}");
    }
    Ok(verdict_solve(&sol))
}

/// Success, or [`NOT_CONVERGED`] with the reason on stderr.
fn verdict_solve(sol: &Solution) -> ExitCode {
    if sol.converged && sol.distance_m.is_finite() {
        ExitCode::SUCCESS
    } else {
        errln!("swinglab pitch solve: not converged: {}", sol.stop_reason);
        ExitCode::from(NOT_CONVERGED)
    }
}

fn run_table(a: TableArgs) -> anyhow::Result<ExitCode> {
    let profile = load(&a.profile)?;
    let mut limits = profile.limits.clone();
    if a.no_spring_range {
        limits.spring_range_rad = None;
    }
    let threads = check_budget(a.max_seconds, a.threads)?;
    // a closed output (`pitch table | head -3`) stops the solve at its next iteration
    let cancel = Arc::new(AtomicBool::new(false));
    let opts = SolveOptions {
        exact: a.exact,
        wall_clock_limit_s: Some(a.max_seconds),
        threads,
        cancel: Some(cancel.clone()),
        ..SolveOptions::default()
    };
    let stream = !a.json && !std::io::stdout().is_terminal();
    if stream {
        print_table_header(a.exact, a.wide)?;
    }
    // a pipe whose reader has gone stops the solve at once, not at the next row's write
    let watch = (!std::io::stdout().is_terminal()).then(|| ReaderWatch::start(cancel.clone()));
    let mut write_error: Option<std::io::Error> = None;
    let mut done = 0;
    let t0 = Instant::now();
    // the row callback ends the previous row's progress line before naming the new row
    let pr = std::cell::RefCell::new(ProgressLine::stderr());
    let rows = solve_table(
        &profile,
        &limits,
        &TABLE2_QMAX,
        opts,
        &mut |q| {
            pr.borrow_mut().end();
            errln!("Q_max = {q} rad/s");
        },
        &mut |row| {
            if stream
                && write_error.is_none()
                && let Err(e) = print_table_row(a.wide, row, &PAPER_TABLE2[done])
            {
                write_error = Some(e);
                cancel.store(true, Ordering::Relaxed);
            }
            done += 1;
        },
        &mut |p| pr.borrow_mut().report(p, Instant::now()),
    );
    pr.borrow_mut().end();
    if let Some(e) = write_error {
        return Err(e.into());
    }
    if watch.as_ref().is_some_and(|w| w.gone()) {
        return Err(std::io::Error::from(std::io::ErrorKind::BrokenPipe).into());
    }
    drop(watch);
    let rows = rows?;
    let total = t0.elapsed().as_secs_f64();
    if a.json {
        let v: Vec<_> = rows
            .iter()
            .zip(PAPER_TABLE2.iter())
            .map(|((q, s, dt), p)| {
                let mut j = solution_json(s, *dt);
                if let Some(o) = j.as_object_mut() {
                    for k in ["t_s", "tau", "qm_dot", "power", "q1", "q2", "qm"] {
                        o.remove(k);
                    }
                    o.insert("q_max".into(), json!(q));
                    o.insert(
                        "paper".into(),
                        json!({"max_qm_dot": p[1], "max_tau": p[2],
                        "max_power": p[3], "release_speed_mps": p[4], "release_angle_deg": p[5],
                        "distance_m": p[6]}),
                    );
                    o.insert("distance_diff_m".into(), json!(s.distance_m - p[6]));
                }
                j
            })
            .collect();
        outln!(
            "{}",
            serde_json::to_string_pretty(&json!({"rows": v, "total_time_s": total}))?
        );
    } else {
        if !stream {
            print_table_header(a.exact, a.wide)?;
            for (row, p) in rows.iter().zip(PAPER_TABLE2.iter()) {
                print_table_row(a.wide, row, p)?;
            }
        }
        outln!("total {total:.2} s");
        for (q, s, _) in &rows {
            for w in &s.warnings {
                outln!("Q_max {q}: warning: {w}");
            }
        }
    }
    let failed: Vec<_> = rows
        .iter()
        .filter(|(_, s, _)| !(s.converged && s.distance_m.is_finite()))
        .collect();
    for (q, s, _) in &failed {
        errln!(
            "swinglab pitch table: Q_max {q}: not converged: {}",
            s.stop_reason
        );
    }
    Ok(if failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(NOT_CONVERGED)
    })
}

/// Table 2 in 80 columns (the distance against the paper's, the peaks of the limits that bind,
/// the release angle, and how the row went) or, `wide`, every column and the winning start.
/// Each row goes out when it is solved if the output is not a terminal (`pitch table | head`
/// shows the first rows at once); on a terminal, where the progress lines are, once at the end.
fn print_table_header(exact: bool, wide: bool) -> std::io::Result<()> {
    if wide {
        outln!(
            "Table 2 ({} constraints) — ours / paper (difference)",
            if exact { "pointwise" } else { "Lᵖ" }
        );
        outln!(
            "{:>6} | {:>15} | {:>17} | {:>17} | {:>15} | {:>15} | {:>22} | {:>5} {:>6} | winning start",
            "Q_max",
            "max|q̇m| rad/s",
            "max|τ| Nm",
            "max|τq̇m| W",
            "|v_b| m/s",
            "angle °",
            "D m",
            "iter",
            "time s",
        );
    } else {
        outln!(
            "Table 2, {} constraints: ours vs the paper (--wide: every column)",
            if exact { "pointwise" } else { "Lᵖ" }
        );
        outln!(
            "{:>6} {:>7} {:>6} {:>6} {:>8} {:>7} {:>6} {:>6} {:>5} {:>6} {:>4}",
            "Q_max",
            "D m",
            "paper",
            "diff",
            "q̇m rad/s",
            "power W",
            "angle°",
            "paper",
            "iter",
            "time s",
            "conv"
        );
    }
    Ok(())
}

/// One row of the table (see [`print_table_header`]); `p` the paper's row.
fn print_table_row(
    wide: bool,
    (q, s, dt): &(f64, Solution, f64),
    p: &[f64; 7],
) -> std::io::Result<()> {
    if wide {
        outln!(
            "{:>6} | {:6.3} / {:6.3} | {:7.2} / {:7.2} | {:7.2} / {:7.2} | {:6.2} / {:6.2} | {:6.2} / {:6.2} | {:6.2} / {:6.2} ({:+5.2}) | {:>5} {:6.2} | {}",
            q,
            s.max_qm_dot,
            p[1],
            s.max_tau,
            p[2],
            s.max_power,
            p[3],
            s.release_speed_mps,
            p[4],
            s.release_angle_deg,
            p[5],
            s.distance_m,
            p[6],
            s.distance_m - p[6],
            s.iterations,
            dt,
            s.start_label
        );
    } else {
        outln!(
            "{:>6} {:7.2} {:6.2} {:+6.2} {:8.3} {:7.2} {:6.2} {:6.2} {:>5} {:6.2} {:>4}",
            q,
            s.distance_m,
            p[6],
            s.distance_m - p[6],
            s.max_qm_dot,
            s.max_power,
            s.release_angle_deg,
            p[5],
            s.iterations,
            dt,
            if s.converged { "yes" } else { "NO" }
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn iteration(i: u64) -> Progress {
        Progress {
            iteration: i as usize,
            distance_m: 13.0,
            ..Progress::default()
        }
    }

    /// The iteration numbers of the lines written.
    fn iterations(text: &str) -> Vec<usize> {
        text.lines()
            .map(|l| {
                let rest = l.trim_start_matches('\r').trim_start();
                let n = rest.strip_prefix("iteration").expect(l).split_whitespace();
                n.into_iter().next().unwrap().parse().unwrap()
            })
            .collect()
    }

    /// `iterations` reports, one every 100 ms from `t0`, then the end.
    fn run(terminal: bool, iterations: u64) -> String {
        let t0 = Instant::now();
        let mut pr = ProgressLine::new(Vec::new(), terminal, t0);
        for i in 1..=iterations {
            pr.report(&iteration(i), t0 + Duration::from_millis(100 * i));
        }
        pr.end();
        String::from_utf8(pr.out).unwrap()
    }

    #[test]
    fn into_a_log_whole_lines_every_log_period_and_the_last_iteration_at_the_end() {
        // 12 s of iterations: a line at 5 s and 10 s, and the last one at the end
        let log = run(false, 120);
        assert!(!log.contains('\r'), "{log:?}");
        assert_eq!(iterations(&log), [50, 100, 120], "{log}");
        // the last iteration written already is not written again
        assert_eq!(iterations(&run(false, 100)), [50, 100]);
        // a short solve: its last line only
        assert_eq!(iterations(&run(false, 7)), [7]);
        assert_eq!(run(false, 0), "", "no iterations, no lines");
    }

    #[test]
    fn on_a_terminal_one_line_rewritten_in_place_and_ended_at_the_end() {
        let tty = run(true, 12);
        // iteration 1 at once, then at most every TERMINAL_PERIOD_S (0.2 s: every 3rd report)
        assert!(
            tty.starts_with("\r  iteration    1  D =  13.000 m"),
            "{tty:?}"
        );
        let shown: Vec<&str> = tty.split('\r').skip(1).collect();
        assert_eq!(shown.len(), 4, "{tty:?}");
        assert!(
            tty.ends_with('\n') && tty.matches('\n').count() == 1,
            "{tty:?}"
        );
    }
}
