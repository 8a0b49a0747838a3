//! Command-line shell: parses arguments and dispatches to the subcommand modules.
//! Every subcommand returns an exit code; errors are printed once, here, never as a panic.

pub mod bat;
pub mod bench;
pub mod pitch;
pub mod record;
pub mod rig;
pub mod run;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(
    name = "swinglab",
    version,
    about = "Terminal console for a sweet-spot hitting robot and an optimal-control pitching robot",
    long_about = "Terminal console for a sweet-spot hitting robot and an optimal-control pitching \
robot.\n\nWith no subcommand, opens the operator console (TUI) on the default profile."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Console only: the profile to open (`bats/NAME`, `pitchers/NAME` or a path).
    #[arg(long, global = false)]
    pub profile: Option<String>,
    /// Console only: plot marker for terminals without Braille fonts.
    #[arg(long, value_parser = ["braille", "halfblock", "dot"])]
    pub marker: Option<String>,
    /// Console only: record to this file instead of `logs/<UTC time>-<profile>.mcap`.
    #[arg(long, conflicts_with = "no_record")]
    pub record: Option<std::path::PathBuf>,
    /// Console only: do not record this session.
    #[arg(long)]
    pub no_record: bool,
    /// Console only: drive a network rig (docs/rig-protocol.md) instead of the simulated one.
    #[arg(long, value_name = "tcp://HOST:PORT")]
    pub rig: Option<String>,
    /// Console only: the shared secret the rig requires, sent in the hello.
    #[arg(long, value_name = "FILE")]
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

/// Entry point used by `main`.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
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
            no_record: cli.no_record,
            rig: cli.rig,
            token_file: cli.token_file,
        }),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("swinglab: error: {e:#}");
            ExitCode::from(1)
        }
    }
}
