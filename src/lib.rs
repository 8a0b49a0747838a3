//! swinglab: a terminal console for two robot ball-sport experiments.
//!
//! Layout (one engine, several shells):
//! - [`bat`]: bat profiles, Euler–Bernoulli modal models (analytic and FE), ball impacts
//!   (hitting paper, Sec. II–III).
//! - [`signal`]: filters, spectra and the sweet-spot features Jerk, τ_total, τ_ratio (eq. 29–31).
//! - [`hitter`]: the iterative sweet-spot controller (Sec. IV: eq. 32–38).
//! - [`pitch`]: the two-link pitcher, discrete adjoint and constrained optimiser (pitching paper).
//! - [`session`]: the session engine (commands in, events out) and the script language.
//! - [`record`]: MCAP recording (a subscriber to engine events), recovery and reading.
//! - [`rig`]: the robot as a replaceable part: the rig protocol, the simulated rig, the links.
//! - [`tui`], [`cli`]: the shells.
//! - [`compute`]: how threads that run the models and the optimiser start.
//!
//! Pure library code (everything but `tui`, `cli` and `record`'s file I/O) has no terminal,
//! file or clock inside.

/// `eprintln!` that never panics: a message for the user on stderr, dropped when stderr is gone
/// (`2>&1 | head` closed the pipe; `eprintln!` would panic there and exit 101).
macro_rules! errln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr().lock(), $($arg)*);
    }};
}

pub mod bat;
pub mod cli;
pub mod compute;
pub mod cpu;
pub mod hitter;
pub mod live;
pub mod pitch;
pub mod profile;
pub mod record;
pub mod rig;
pub mod session;
pub mod signal;
pub mod tui;
