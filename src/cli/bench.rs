//! `swinglab bench`: timings of the numerics, one group per area. Each area owns its
//! measurements (`bat::bench`, `pitch::solver::bench`, `record::bench`, ...); this shell only
//! selects the groups and prints `name  time  note` lines. Run it from a release build.
use clap::{Args, ValueEnum};
use std::process::ExitCode;

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum Group {
    /// Modes and a 201-point sweep per shipped bat profile.
    Bat,
    /// Pitcher: forward/adjoint passes, Table 2 rows and the whole table (one thread), and row 1
    /// through the session engine (the console's path) against the direct solve.
    Pitch,
    /// Recording: writing and opening a 10 000-hit session.
    Record,
    /// Console: a full redraw at 200×60.
    Tui,
    /// Session engine: per-swing cost and the seeded convergence study per bat.
    Session,
    /// Rig protocol: loopback round trip of a swing, decoding a 10 s 5 kHz result.
    Rig,
}

#[derive(Args, Debug, Default)]
pub struct BenchArgs {
    /// Run only these groups (default: all). Repeatable: --only bat --only pitch.
    #[arg(long, value_enum)]
    pub only: Vec<Group>,
}

type BenchFn = fn(&mut dyn FnMut(&str, f64, &str));

const GROUPS: &[(Group, BenchFn)] = &[
    (Group::Bat, crate::bat::bench),
    (Group::Pitch, pitch_group),
    (Group::Record, crate::record::bench),
    (Group::Tui, crate::tui::bench),
    (Group::Session, crate::session::bench),
    (Group::Rig, crate::rig::bench),
];

/// The solver's own benchmarks, then the same row-1 solve through the session engine (the
/// console's path), which the pitch module cannot see.
fn pitch_group(report: &mut dyn FnMut(&str, f64, &str)) {
    crate::pitch::solver::bench(report);
    crate::session::bench_pitch_solve(report);
}

pub fn run(args: BenchArgs) -> anyhow::Result<ExitCode> {
    if cfg!(debug_assertions) {
        errln!(
            "swinglab bench: warning: debug build; timings are not representative (use --release)"
        );
    }
    let mut report = |name: &str, seconds: f64, note: &str| {
        let time = if seconds.is_finite() {
            if seconds < 1e-3 {
                format!("{:9.1} µs", seconds * 1e6)
            } else if seconds < 1.0 {
                format!("{:9.2} ms", seconds * 1e3)
            } else {
                format!("{:9.3} s ", seconds)
            }
        } else {
            format!("{:>12}", "-")
        };
        // The report callback cannot return the error: a closed stdout ends the benchmark
        // here, quietly (nothing to finish), as `outln!` would (see `cli`).
        use std::io::Write as _;
        if writeln!(std::io::stdout().lock(), "{name:<44} {time}  {note}").is_err() {
            std::process::exit(i32::from(crate::cli::EXIT_BROKEN_PIPE));
        }
    };
    for (group, f) in GROUPS {
        if args.only.is_empty() || args.only.contains(group) {
            f(&mut report);
        }
    }
    Ok(ExitCode::SUCCESS)
}
