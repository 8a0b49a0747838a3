//! Command-line shell: parses arguments and dispatches to the subcommand modules.
//! Every subcommand returns an exit code; errors are printed once, here, never as a panic.
//!
//! Subcommand output goes through [`outln!`]/[`out!`], which return the write error instead of
//! panicking as `println!` does: when stdout is closed early (`swinglab bat modes X | head -1`)
//! the command stops quietly with exit status 141 (128 + SIGPIPE, what a shell reports for a
//! program stopped by SIGPIPE, e.g. `seq` under `set -o pipefail`), as ripgrep stops quietly.
//! `run` is the exception: its events are a side channel and the session (and its recording)
//! goes on when nobody reads them.

pub mod bat;
pub mod bench;
pub mod output;
pub mod pitch;
pub mod reader;
pub mod record;
pub mod rig;
pub mod run;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Exit status of options the command does not take (also clap's, for options it refuses).
pub const EXIT_USAGE: u8 = 2;

/// Exit status when stdout was closed before the output was written (see the module docs).
pub const EXIT_BROKEN_PIPE: u8 = 141;

/// `println!` for subcommand output: `?`-propagates the write error (see the module docs).
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*)?
    }};
}
/// `print!` for subcommand output (see [`outln!`]).
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        write!(std::io::stdout().lock(), $($arg)*)?
    }};
}
pub(crate) use {out, outln};

/// Value parser of an option that takes a whole number and has no range of its own (`--seed`,
/// `--live-wait`): `-1` (taken as a value, `allow_hyphen_values`) is refused with the bounds,
/// not with the standard library's "invalid digit found in string". Options with a range take
/// a signed number and check it themselves, so their message gives the range and its reason.
pub fn whole_number(s: &str) -> Result<u64, String> {
    s.parse::<u64>()
        .map_err(|_| format!("expected a whole number from 0 to {}", u64::MAX))
}

/// Is `e` (or its cause) a write to a closed pipe?
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

#[derive(Parser, Debug)]
#[command(
    name = "swinglab",
    version,
    about = "Terminal console for a sweet-spot hitting robot and an optimal-control pitching robot",
    long_about = "Terminal console for a sweet-spot hitting robot and an optimal-control pitching \
robot.\n\nWith no subcommand, opens the operator console (TUI) on the default profile.",
    after_long_help = concat!(
        "Profiles: a path, or a name (wood-rod, bats/wood-rod, pitchers/dlr-pitcher) looked up \
         in $SWINGLAB_PROFILES (ignored when empty), else ./profiles, else the build tree's ",
        env!("CARGO_MANIFEST_DIR"),
        "/profiles (a note on stderr says when that one was used).\n\n\
         Exit status: 0 success; 1 an error; 2 a failed `expect` (run), or options the \
         command does not take; 3 data lost (review --summary, recover); 141 stdout closed before \
         the output was written (e.g. piped into head), except for `run`, whose session goes on \
         (and is recorded in full) when nobody reads its events."
    )
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Console only: the profile to open (`bats/NAME`, `pitchers/NAME` or a path; names are
    /// looked up as `--help` says).
    #[arg(long, global = false)]
    pub profile: Option<String>,
    /// Console only: plot marker for terminals without Braille fonts; `ascii` also draws the
    /// whole console in ASCII (the default follows TERM: linux, vt100, dumb).
    #[arg(long, value_parser = ["braille", "halfblock", "dot", "ascii"])]
    pub marker: Option<String>,
    /// Console only: record to this file instead of `logs/<UTC time>-<profile>.mcap` (an
    /// existing file is refused unless --overwrite).
    #[arg(long, conflicts_with = "no_record")]
    pub record: Option<std::path::PathBuf>,
    /// Console only: replace the --record FILE if it exists.
    #[arg(long, requires = "record")]
    pub overwrite: bool,
    /// Console only: do not record this session.
    #[arg(long)]
    pub no_record: bool,
    #[command(flatten)]
    pub live: crate::live::LiveArgs,
    /// Console only: drive a network rig (docs/rig-protocol.md) instead of the simulated one.
    #[arg(long, value_name = "tcp://HOST:PORT")]
    pub rig: Option<String>,
    /// Console only: the shared secret the rig requires, sent in the hello (with --rig).
    #[arg(long, value_name = "FILE", requires = "rig")]
    pub token_file: Option<std::path::PathBuf>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Bat models: natural frequencies and impact sweeps.
    #[command(subcommand)]
    Bat(bat::BatCommand),
    /// Pitcher optimal control: solve one problem or the paper's Table 2.
    #[command(subcommand)]
    Pitch(pitch::PitchCommand),
    /// Run a session script headless (no terminal needed).
    Run(run::RunArgs),
    /// Rewrite a truncated or unfinished MCAP recording into a valid, indexed file.
    Recover(record::RecoverArgs),
    /// Reopen a recorded session (TUI, or --summary without a terminal).
    Review(record::ReviewArgs),
    /// Export one topic of a recording as CSV.
    Export(record::ExportArgs),
    /// Measure the speed of the numerics (release build recommended).
    Bench(bench::BenchArgs),
    /// Rigs: serve a profile's simulated rig over the network (`rig serve PROFILE`).
    #[command(subcommand)]
    Rig(rig::RigCommand),
}

/// The first console-only option given (they would be ignored by a subcommand).
fn console_flag(cli: &Cli) -> Option<&'static str> {
    [
        (cli.profile.is_some(), "--profile"),
        (cli.marker.is_some(), "--marker"),
        (cli.record.is_some(), "--record"),
        (cli.overwrite, "--overwrite"),
        (cli.no_record, "--no-record"),
        (cli.live.live.is_some(), "--live"),
        (cli.rig.is_some(), "--rig"),
        (cli.token_file.is_some(), "--token-file"),
    ]
    .into_iter()
    .find_map(|(given, flag)| given.then_some(flag))
}

/// The error and its causes, `: `-joined, each cause once: an error whose own text already ends
/// in its cause's (`{path}: {source}`) does not repeat it.
pub fn error_text(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for c in e.chain() {
        let part = c.to_string();
        if text.contains(&part) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&part);
    }
    text
}

/// Entry point used by `main`.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Some(flag) = cli.command.as_ref().and(console_flag(&cli)) {
        errln!(
            "swinglab: error: {flag} is an option of the console (swinglab with no subcommand); \
             for a subcommand give its own options after it (e.g. `swinglab run SCRIPT \
             --no-record`; see `swinglab SUBCOMMAND --help`)"
        );
        return ExitCode::from(EXIT_USAGE);
    }
    let result = match cli.command {
        Some(Command::Bat(c)) => bat::run(c),
        Some(Command::Pitch(c)) => pitch::run(c),
        Some(Command::Run(a)) => run::run(a),
        Some(Command::Recover(a)) => record::recover(a),
        Some(Command::Review(a)) => record::review(a),
        Some(Command::Export(a)) => record::export(a),
        Some(Command::Bench(a)) => bench::run(a),
        Some(Command::Rig(c)) => rig::run(c),
        None => crate::tui::run(crate::tui::TuiOptions {
            marker: cli.marker,
            profile: cli.profile,
            record: cli.record,
            overwrite: cli.overwrite,
            no_record: cli.no_record,
            live: cli.live,
            rig: cli.rig,
            token_file: cli.token_file,
        }),
    };
    match result {
        Ok(code) => code,
        Err(e) if is_broken_pipe(&e) => ExitCode::from(EXIT_BROKEN_PIPE),
        Err(e) => {
            errln!("swinglab: error: {}", error_text(&e));
            ExitCode::from(1)
        }
    }
}
