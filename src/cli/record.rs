//! `swinglab recover | review | export`: thin shells over [`crate::record`].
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
    /// Where to write the recovered (finished, indexed) file.
    #[arg(value_name = "OUT")]
    pub output: PathBuf,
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
    /// profile, sweet_spot_m / distance_m, ...).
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
    /// Output CSV file (`-` for stdout).
    #[arg(long, value_name = "OUT")]
    pub csv: PathBuf,
}

pub fn recover(a: RecoverArgs) -> anyhow::Result<ExitCode> {
    let rep = record::recover(&a.input, &a.output)?;
    for w in &rep.warnings {
        errln!("swinglab: warning: {w}");
    }
    let code = rep.exit_code();
    let verdict = match code {
        0 => "nothing lost",
        3 => "some data lost",
        _ => "nothing readable",
    };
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
        let s = ReviewSummary::of_path(&a.file);
        if a.json {
            outln!("{}", s.to_json());
        } else {
            out!("{}", s.to_text());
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
        let mut f = std::fs::File::create(&a.csv)
            .with_context(|| format!("cannot create {}", a.csv.display()))?;
        export::export_csv(&rec, &a.topic, &mut f)?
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
