//! `swinglab recover | review | export`: thin shells over [`crate::record`].
use crate::cli::output::Output;
use crate::cli::{out, outln};
use crate::record::{self, export, summary::ReviewSummary};
use anyhow::Context;
use clap::Args;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
#[command(
    after_help = "Exit status: 0 nothing of the input was lost, 3 some data was lost \
(a chunk, record or byte range holding data was skipped: truncated or damaged input), 1 \
nothing could be read."
)]
pub struct RecoverArgs {
    /// The truncated, unfinished or damaged recording.
    #[arg(value_name = "IN")]
    pub input: PathBuf,
    /// Where to write the recovered (finished, indexed) file; an existing file is refused
    /// unless --overwrite, and nothing is written when nothing could be read.
    #[arg(value_name = "OUT")]
    pub output: PathBuf,
    /// Replace OUT if it exists.
    #[arg(long)]
    pub overwrite: bool,
}

#[derive(Args, Debug)]
#[command(
    after_help = "Exit status with --summary: 0 finished and intact, 3 truncated, \
unfinished or damaged (some data was lost, or the file disagrees with its own CRCs and \
Statistics), 1 unreadable (not a regular file, not MCAP, not a swinglab recording, or no \
readable message)."
)]
pub struct ReviewArgs {
    /// The recording (.mcap).
    pub file: PathBuf,
    /// Print a summary instead of opening the review console (no terminal needed).
    #[arg(long)]
    pub summary: bool,
    /// With --summary: print one JSON object (keys status, messages, hits, iterations,
    /// profile, sweet_spot_m / distance_m; for a pitcher session throws, solve_status and
    /// solve_converged of the last solve, ...).
    #[arg(long, requires = "summary")]
    pub json: bool,
    /// Console: plot marker for terminals without Braille fonts; `ascii` also draws the whole
    /// console in ASCII.
    #[arg(long, value_parser = ["braille", "halfblock", "dot", "ascii"])]
    pub marker: Option<String>,
}

#[derive(Args, Debug)]
#[command(
    after_help = "Arrays of one length in a message (a signal's samples, a trajectory) are \
written in long form, one row per sample with its index `i`; other fields repeat on each row. \
Exit status: 0 the file is finished and intact, 3 the CSV was written from a truncated or \
damaged file (some data may be missing), 1 nothing was exported."
)]
pub struct ExportArgs {
    /// The recording (.mcap).
    pub file: PathBuf,
    /// Topic to export, e.g. /hitter/hit.
    #[arg(long, value_name = "T")]
    pub topic: String,
    /// Output CSV file (`-` for stdout); an existing file is refused unless --overwrite, and
    /// nothing is written when the export fails.
    #[arg(long, value_name = "OUT")]
    pub csv: PathBuf,
    /// Replace the CSV file if it exists.
    #[arg(long)]
    pub overwrite: bool,
}

pub fn recover(a: RecoverArgs) -> anyhow::Result<ExitCode> {
    if !a.input.exists() {
        // said here, before OUT is touched (the reader would say it too, after the checks)
        anyhow::bail!("{}: no such file", a.input.display());
    }
    let out = Output::begin(&a.output, &a.input, a.overwrite)?;
    let rep = record::recover(&a.input, out.path())?;
    for w in &rep.warnings {
        errln!("swinglab: warning: {w}");
    }
    let code = rep.exit_code();
    let verdict = match code {
        0 => "nothing lost",
        3 => "some data lost",
        _ => "nothing readable",
    };
    if code == 1 {
        // nothing to recover: no file of nothing (and an existing OUT stays as it was)
        drop(out);
        outln!(
            "{}: {} ({verdict}); {} not written",
            a.input.display(),
            rep.describe(),
            a.output.display()
        );
        return Ok(ExitCode::from(code));
    }
    out.commit()?;
    outln!(
        "{} -> {}: {} ({verdict})",
        a.input.display(),
        a.output.display(),
        rep.describe()
    );
    Ok(ExitCode::from(code))
}

pub fn review(a: ReviewArgs) -> anyhow::Result<ExitCode> {
    if a.summary {
        let (s, pitcher) = match record::open(&a.file) {
            Ok(rec) => (ReviewSummary::of(&rec), PitcherSummary::of(&rec)),
            Err(_) => (ReviewSummary::of_path(&a.file), None),
        };
        if a.json {
            let mut v = s.to_json();
            if let Some(p) = &pitcher {
                v["throws"] = p.throws.into();
                v["solve_status"] = p.solve_status.clone().into();
                v["solve_converged"] = p.solve_converged.into();
            }
            outln!("{v}");
        } else {
            out!(
                "{}",
                pitcher.map_or_else(|| s.to_text(), |p| p.text(&s.to_text()))
            );
        }
        return Ok(ExitCode::from(s.exit_code()));
    }
    crate::tui::review_with(
        &a.file,
        &crate::tui::TuiOptions {
            marker: a.marker.clone(),
            ..Default::default()
        },
    )
}

/// What `review --summary` adds for a pitcher session: the throws on the rig and how the
/// last solve ended (`converged`, `stopped: not converged` …, from its `/pitcher/trajectory`).
struct PitcherSummary {
    throws: usize,
    solve_status: Option<String>,
    solve_converged: Option<bool>,
}

impl PitcherSummary {
    /// `None` for a file without pitcher data (nothing to add).
    fn of(rec: &record::Recording) -> Option<Self> {
        let throws = rec.count("/pitcher/throw");
        let last = rec.last_value("/pitcher/trajectory");
        let pitcher = rec.sessions.iter().any(|s| s.profile_kind == "pitcher");
        if !pitcher && throws == 0 && last.is_none() {
            return None;
        }
        let get = |k: &str| last.as_ref().and_then(|v| v.get(k).cloned());
        Some(Self {
            throws,
            solve_status: get("status").and_then(|v| v.as_str().map(String::from)),
            solve_converged: get("converged").and_then(|v| v.as_bool()),
        })
    }

    /// The summary's text with the throws after the iterations and the last solve's status
    /// after the distance (its solution's).
    fn text(&self, summary: &str) -> String {
        let mut out = String::new();
        for line in summary.split_inclusive('\n') {
            out.push_str(line);
            if line.starts_with("  iterations  ") {
                out.push_str(&format!("  throws      {}\n", self.throws));
            }
            if line.starts_with("  distance    ")
                && let Some(st) = &self.solve_status
            {
                out.push_str(&format!("  last solve  {st}\n"));
            }
        }
        out
    }
}

pub fn export(a: ExportArgs) -> anyhow::Result<ExitCode> {
    let rec = record::open(&a.file)?;
    for w in &rec.warnings {
        errln!("swinglab: warning: {w}");
    }
    if let Some(p) = rec.origin.problem() {
        errln!("swinglab: warning: {}: {p}", a.file.display());
    }
    let report = if a.csv.as_os_str() == "-" {
        let stdout = std::io::stdout();
        let mut lock = stdout.lock();
        let r = export::export_csv(&rec, &a.topic, &mut lock)?;
        lock.flush()?;
        r
    } else {
        let mut out = Output::begin(&a.csv, &a.file, a.overwrite)?;
        let mut w = std::io::BufWriter::new(out.file());
        let r = export::export_csv(&rec, &a.topic, &mut w)?;
        w.flush()
            .with_context(|| format!("cannot write {}", a.csv.display()))?;
        drop(w);
        out.commit()?;
        r
    };
    errln!(
        "{}: {} rows × {} columns of {} written to {}",
        a.file.display(),
        report.rows,
        report.columns,
        a.topic,
        a.csv.display(),
    );
    if rec.intact() {
        return Ok(ExitCode::SUCCESS);
    }
    for p in rec.problems() {
        if !rec.warnings.contains(&p) {
            errln!("swinglab: warning: {}: {p}", a.file.display());
        }
    }
    errln!(
        "swinglab: warning: {}: the CSV holds what could be read ({}); some data may be missing",
        a.file.display(),
        rec.status_line()
    );
    Ok(ExitCode::from(3))
}
