//! The operator console (issues 5, 10, 14): a ratatui shell over the session engine.
//!
//! - [`term`]: terminal lifecycle (raw mode, alternate screen, restore on quit / error / panic
//!   in any thread);
//! - [`theme`], [`charset`]: colour policy (16 ANSI colours, truecolor when `COLORTERM` says
//!   so, `NO_COLOR`), the plot marker and the character set (Unicode, the Linux console, ASCII);
//! - [`keys`]: the key map (the `?` overlay, the hint bar and the docs' key table are generated
//!   from it);
//! - [`app`]: the console state and key handling (pure: keys in, requests out); [`log`]: the
//!   message log;
//! - [`view`]: what the views draw (the engine's own types, shared; series derived once);
//! - [`live`] / [`review`]: the shells that fill it from the engine or a recording;
//!   [`runtime`]: the event loop;
//! - [`render`]: `draw(frame, app)`, one file per region, pure; [`widgets`]: the plot and the
//!   other shared widgets.

pub mod app;
pub mod charset;
pub mod keys;
pub mod live;
pub mod log;
pub mod picker;
pub mod render;
pub mod review;
pub mod runtime;
pub mod sample;
pub mod term;
pub mod theme;
pub mod view;
pub mod widgets;

pub use app::App;
pub use render::draw;
pub use widgets::plot;

use std::process::ExitCode;

/// Options of the console.
#[derive(Clone, Debug, Default)]
pub struct TuiOptions {
    /// `--marker braille|halfblock|dot|ascii`; `None`: `SWINGLAB_MARKER`, or the character
    /// set's own (braille; half blocks on the Linux console; `*` in ASCII).
    pub marker: Option<String>,
    /// The profile to open (`bats/NAME`, `pitchers/NAME` or a path); `None`: `SWINGLAB_PROFILE`
    /// or `bats/wood-rod`.
    pub profile: Option<String>,
    /// Where to record; `None`: `SWINGLAB_RECORD` or `logs/<UTC time>-<profile>.mcap`.
    pub record: Option<std::path::PathBuf>,
    /// Replace `record` if it exists (otherwise an existing file is refused).
    pub overwrite: bool,
    /// Do not record this session.
    pub no_record: bool,
    /// `--live [ADDR]`: serve the session to Foxglove.
    pub live: crate::live::LiveArgs,
    /// `--rig tcp://HOST:PORT`: a network rig, connected (`rig connect`) before the profile.
    pub rig: Option<String>,
    /// `--token-file FILE`: the shared secret the rig requires.
    pub token_file: Option<std::path::PathBuf>,
}

/// `swinglab` with no arguments: the console on the default profile.
pub fn run_default() -> anyhow::Result<ExitCode> {
    run(TuiOptions::default())
}

/// The console with options.
///
/// Environment: `SWINGLAB_MARKER=braille|halfblock|dot|ascii`,
/// `SWINGLAB_CHARSET=unicode|linux|ascii` (default from `TERM`),
/// `SWINGLAB_PROFILE=NAME` (the profile to open, default `bats/wood-rod`),
/// `SWINGLAB_RECORD=FILE|off` (default `logs/<UTC time>-<profile>.mcap`), `NO_COLOR`,
/// `COLORTERM`.
pub fn run(opts: TuiOptions) -> anyhow::Result<ExitCode> {
    use crate::session::Engine;
    use crate::session::files::fs_loader;
    use crate::session::recording::{
        SessionRecorder, Target, default_logs_dir, install_panic_hook, rfc3339_utc,
    };
    let theme = make_theme(&opts)?;
    // before the terminal is taken: a bad address or a busy port is a plain error
    let foxglove = match opts.live.options().map_err(anyhow::Error::msg)? {
        Some(o) => Some(crate::live::start(&o).map_err(anyhow::Error::msg)?),
        None => None,
    };
    let token = match &opts.token_file {
        Some(p) => Some(crate::rig::client::read_token(p).map_err(anyhow::Error::msg)?),
        None => None,
    };
    // A profile asked for by name (--profile, SWINGLAB_PROFILE) that does not load is refused
    // here, with its whole error on stderr, as `run` and `bat` refuse it: the console would
    // open on no profile with the error cut to one line, and exit 0.
    // The same for the default (bats/wood-rod, else the first profile that loads): a console
    // with no profile to open (SWINGLAB_PROFILES pointing nowhere) is refused too.
    let entries = picker::scan(&crate::profile::profiles_dir());
    let asked = opts.profile.clone().or_else(|| {
        std::env::var("SWINGLAB_PROFILE")
            .ok()
            .filter(|p| !p.is_empty())
    });
    let first = asked.unwrap_or_else(|| {
        let default = "bats/wood-rod";
        if entries.iter().any(|e| e.name == default) {
            default.to_string()
        } else {
            entries
                .iter()
                .find(|e| e.summary.is_ok())
                .map_or(default.to_string(), |e| e.name.clone())
        }
    });
    {
        // the engine's own `profile` command: the file, and what needs the bat's modes
        let mut probe = Engine::new(fs_loader());
        let r = probe.handle(&crate::session::Command::Profile(first.clone()));
        probe.shutdown();
        if let Err(e) = r {
            anyhow::bail!("{e}");
        }
    }
    // Fails with a clear error (no panic, no file created) when there is no terminal.
    let guard = term::TerminalGuard::enter()?;
    let (tx, rx) = std::sync::mpsc::channel();
    let mut engine = Engine::new(fs_loader());
    let started = std::time::SystemTime::now();
    engine.set_wall_start(&rfc3339_utc(started));
    engine.set_connector(crate::rig::client::connector(token));
    let record_env = match (&opts.record, opts.no_record) {
        (_, true) => Ok("off".to_string()),
        (Some(p), false) => Ok(p.display().to_string()),
        (None, false) => std::env::var("SWINGLAB_RECORD"),
    };
    let target = match record_env {
        Ok(v) if v == "off" || v.is_empty() => None,
        Ok(v) if opts.overwrite => Some(Target::Overwrite(v.into())),
        Ok(v) => Some(Target::File(v.into())),
        Err(_) => Some(Target::Default {
            logs_dir: default_logs_dir(),
            started,
        }),
    };
    let handle = target.map(|t| {
        let (rec, h) = SessionRecorder::new(t);
        engine.subscribe(Box::new(rec));
        // created at the first swing, throw or solve, named after its profile; the work is
        // refused (with the path and the cause) when it cannot be recorded
        let gate = h.clone();
        engine.set_gate(Box::new(move |w| gate.gate(w)));
        // Ctrl-C arrives as a key in raw mode; SIGTERM (and SIGINT from elsewhere) restore the
        // terminal and finish the recording.
        let hs = h.clone();
        let _ = ctrlc::set_handler(move || {
            term::restore();
            // exits holding the recording's lock (see RecordingHandle::finish_then)
            hs.finish_then(|r| {
                match r {
                    Ok(Some(p)) => {
                        errln!("swinglab: terminated; recording finished: {}", p.display())
                    }
                    Ok(None) => errln!("swinglab: terminated (nothing recorded)"),
                    Err(e) => {
                        errln!("swinglab: terminated; finishing the recording failed: {e}")
                    }
                }
                std::process::exit(130);
            })
        });
        // chained after the terminal hook: finishes the file on a panic in any thread
        install_panic_hook(h.clone());
        h
    });
    let foxglove = foxglove.map(|(publisher, h)| {
        engine.subscribe(Box::new(publisher));
        let t = std::sync::Mutex::new(tx.clone());
        h.set_on_change(std::sync::Arc::new(move || {
            let _ = t.lock().map(|t| t.send(runtime::Msg::Engine));
        }));
        h
    });
    let mut live = live::Live::new(engine, handle, Some(tx.clone()));
    live.foxglove = foxglove.clone();
    let mut app = App::new(theme);
    app.started = Some(std::time::Instant::now());
    app.now = app.started;
    app.panic_key = std::env::var("SWINGLAB_TUI_TEST_PANIC").ok().and_then(|v| {
        let mut it = v.splitn(2, ':');
        let c = it.next()?.chars().next()?;
        Some((c, it.next() == Some("thread")))
    });
    app.picker.entries = entries;
    if let Some(addr) = &opts.rig {
        live.run_line(&format!("rig connect {addr}"), &mut app);
    }
    live.run_line(&format!("profile {first}"), &mut app);
    if let Some(line) = foxglove.and_then(|h| h.banner().into_iter().nth(1)) {
        app.say(app::Level::Warn, line); // the warning of a public --live address
    }
    run_shell(guard, &mut app, &mut live, tx, rx)
}

/// Review mode (issue 6): `swinglab review FILE.mcap` opens a recording in the live views,
/// with a timeline (←/→ step through hits / iterations, Home/End first / last).
pub fn review(path: &std::path::Path) -> anyhow::Result<ExitCode> {
    review_with(path, &TuiOptions::default())
}

/// [`review`] with console options (marker).
pub fn review_with(path: &std::path::Path, opts: &TuiOptions) -> anyhow::Result<ExitCode> {
    let theme = make_theme(opts)?;
    // open first: a bad file is reported without touching the terminal
    let (mut shell, mut app) = review::review_app(path, theme)?;
    let guard = term::TerminalGuard::enter()?;
    let (tx, rx) = std::sync::mpsc::channel();
    run_shell(guard, &mut app, &mut shell, tx, rx)
}

fn make_theme(opts: &TuiOptions) -> anyhow::Result<theme::Theme> {
    let mut theme = theme::Theme::from_env().map_err(anyhow::Error::msg)?;
    if let Some(m) = &opts.marker {
        theme = theme.with_marker(theme::parse_marker(m).map_err(anyhow::Error::msg)?);
    }
    Ok(theme)
}

/// Runs `shell` in the terminal owned by `guard` until the user quits; restores the terminal
/// and finishes the session (recording) on every way out: quit, error, and a panic in any
/// thread (the hook restores the terminal and wakes this loop, which then returns an error).
pub fn run_shell(
    guard: term::TerminalGuard,
    app: &mut App,
    shell: &mut dyn runtime::Shell,
    tx: std::sync::mpsc::Sender<runtime::Msg>,
    rx: std::sync::mpsc::Receiver<runtime::Msg>,
) -> anyhow::Result<ExitCode> {
    let mut guard = guard;
    let ptx = std::sync::Mutex::new(tx.clone());
    term::set_panic_listener(Some(Box::new(move |m| {
        if let Ok(t) = ptx.lock() {
            let _ = t.send(runtime::Msg::Panic(m));
        }
    })));
    let result = runtime::spawn_input(tx)
        .map_err(|e| anyhow::anyhow!("cannot start the input thread: {e}"))
        .and_then(|()| runtime::run_loop(&mut guard.terminal, app, shell, &rx));
    let done = shell.finish(app);
    drop(guard);
    term::set_panic_listener(None);
    if let Some(line) = done {
        errln!("{line}");
    }
    result.map(|()| ExitCode::SUCCESS)
}

/// Frame time of a full redraw (every cell re-sent) of the hitter, pitcher (after a throw: the
/// measured traces too) and picker views at 200×60, and of the pitcher at 80×24 and in ASCII,
/// on ratatui's `TestBackend` with the synthetic [`sample::sample_app`] data (9 hits of 4096
/// samples, a 400-sample solution, a 5 kHz throw). Reports the median (the machine may be
/// shared).
pub fn bench(report: &mut dyn FnMut(&str, f64, &str)) {
    use ratatui::{Terminal, backend::TestBackend};
    let mut app = sample::sample_app(theme::Theme::default());
    for (name, screen, w, h, ascii) in [
        (
            "tui_redraw_hitter_200x60",
            app::Screen::Hitter,
            200,
            60,
            false,
        ),
        (
            "tui_redraw_pitcher_200x60",
            app::Screen::Pitcher,
            200,
            60,
            false,
        ),
        (
            "tui_redraw_picker_200x60",
            app::Screen::Picker,
            200,
            60,
            false,
        ),
        (
            "tui_redraw_pitcher_80x24",
            app::Screen::Pitcher,
            80,
            24,
            false,
        ),
        (
            "tui_redraw_pitcher_80x24_ascii",
            app::Screen::Pitcher,
            80,
            24,
            true,
        ),
    ] {
        let Ok(mut terminal) = Terminal::new(TestBackend::new(w, h));
        app.screen = screen;
        app.theme = if ascii {
            theme::Theme::default().with_charset(charset::Charset::Ascii)
        } else {
            theme::Theme::default()
        };
        let reps = 50;
        let mut times = Vec::with_capacity(reps);
        for i in 0..reps + 3 {
            let _ = terminal.clear();
            let t0 = std::time::Instant::now();
            let _ = terminal.draw(|f| draw(f, &app));
            if i >= 3 {
                times.push(t0.elapsed().as_secs_f64());
            }
        }
        times.sort_by(f64::total_cmp);
        let median = times[reps / 2];
        let mean = times.iter().sum::<f64>() / reps as f64;
        report(
            name,
            median,
            &format!(
                "median of {reps} full redraws (clear + draw), best {:.3} ms, mean {:.3} ms",
                times[0] * 1e3,
                mean * 1e3
            ),
        );
    }
}
