//! The event loop: blocks on one channel fed by an input thread (terminal events), the engine's
//! waker (rig and optimiser progress) and the panic hook.
//!
//! - Idle, it sleeps in `recv()`: no tick, no CPU.
//! - A key is handled at once and the frame drawn at once (keys are never queued behind work:
//!   the work runs on other threads).
//! - While work runs, engine wake-ups are coalesced: the engine is polled on every wake-up,
//!   but the view is copied and drawn at most every [`BUSY_FRAME`]; a light timer
//!   ([`BUSY_TICK`]) moves the elapsed times on the status line, only while busy.

use super::app::{App, Level, Request};
use super::render::draw;
use ratatui::Terminal;
use ratatui::backend::Backend;
use ratatui::crossterm::event::{self, Event as TermEvent, KeyEventKind};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender};
use std::time::{Duration, Instant};

/// Shortest time between two frames drawn for engine progress (10 frames/s: a solve reports
/// hundreds of iterations per second; the eye needs far fewer).
pub const BUSY_FRAME: Duration = Duration::from_millis(100);
/// How often the elapsed time is redrawn while work runs and nothing else happens.
pub const BUSY_TICK: Duration = Duration::from_millis(250);

/// What wakes the loop.
#[derive(Debug)]
pub enum Msg {
    /// A key press (releases and repeats are dropped at the source).
    Key(ratatui::crossterm::event::KeyEvent),
    /// The terminal was resized (or focus regained: anything that needs a redraw).
    Redraw,
    /// The engine has events to poll (a worker made progress).
    Engine,
    /// A thread panicked (the hook already restored the terminal).
    Panic(String),
    /// Reading the terminal failed.
    InputError(String),
}

/// What the loop drives: the engine adapter or the review timeline.
pub trait Shell {
    /// Carries out one request.
    fn request(&mut self, req: Request, app: &mut App);
    /// The engine's waker fired: take in what arrived (cheap; the view is copied later).
    fn poll(&mut self, app: &mut App);
    /// Before a frame: copy what changed into `app`.
    fn refresh(&mut self, _app: &mut App) {}
    /// Whether work runs (the loop then ticks for the elapsed times).
    fn busy(&self) -> bool {
        false
    }
    /// The session ends (quit, error or panic): stop work, finish the recording. Returns a
    /// line for the user (the recording's file name).
    fn finish(&mut self, app: &mut App) -> Option<String>;
}

/// Spawns the thread that reads the terminal and forwards key presses and resizes.
pub fn spawn_input(tx: Sender<Msg>) -> std::io::Result<()> {
    std::thread::Builder::new()
        .name("tui-input".into())
        .spawn(move || {
            loop {
                let msg = match event::read() {
                    Ok(TermEvent::Key(k)) if k.kind == KeyEventKind::Press => Msg::Key(k),
                    Ok(TermEvent::Key(_)) => continue,
                    Ok(TermEvent::Resize(..)) | Ok(TermEvent::FocusGained) => Msg::Redraw,
                    Ok(_) => continue,
                    Err(e) => Msg::InputError(e.to_string()),
                };
                let stop = matches!(msg, Msg::InputError(_));
                if tx.send(msg).is_err() || stop {
                    return;
                }
            }
        })
        .map(|_| ())
}

/// Handles one message; returns `Err` for fatal ones (a panic elsewhere, input gone).
pub fn handle(msg: Msg, app: &mut App, shell: &mut dyn Shell) -> anyhow::Result<()> {
    match msg {
        Msg::Key(k) => {
            for r in app.on_key(k) {
                shell.request(r, app);
            }
        }
        Msg::Redraw => {}
        Msg::Engine => shell.poll(app),
        Msg::Panic(m) => anyhow::bail!("{m}"),
        Msg::InputError(e) => anyhow::bail!("reading the terminal failed: {e}"),
    }
    Ok(())
}

/// Runs until the app quits. Draws once at start, then as the module docs say.
pub fn run_loop<B: Backend>(
    terminal: &mut Terminal<B>,
    app: &mut App,
    shell: &mut dyn Shell,
    rx: &Receiver<Msg>,
) -> anyhow::Result<()> {
    let frame = |terminal: &mut Terminal<B>, app: &mut App| -> anyhow::Result<Instant> {
        let now = Instant::now();
        app.now = Some(now);
        terminal
            .draw(|f| {
                app.frame_area = Some(f.area());
                draw(f, app)
            })
            .map_err(|e| anyhow::anyhow!("drawing failed: {e}"))?;
        Ok(now)
    };
    app.started.get_or_insert_with(Instant::now);
    app.now = Some(Instant::now());
    shell.refresh(app);
    let mut last_frame = frame(terminal, app)?;
    // engine news not drawn yet
    let mut pending = false;
    while !app.quit {
        let busy = shell.busy() || app.busy();
        let wait = if pending {
            Some(BUSY_FRAME.saturating_sub(last_frame.elapsed()))
        } else if busy {
            Some(BUSY_TICK.saturating_sub(last_frame.elapsed()))
        } else {
            None
        };
        let first = match wait {
            None => match rx.recv() {
                Ok(m) => Some(m),
                Err(_) => break,
            },
            Some(d) => match rx.recv_timeout(d) {
                Ok(m) => Some(m),
                Err(RecvTimeoutError::Timeout) => None,
                Err(RecvTimeoutError::Disconnected) => break,
            },
        };
        let mut now_draw = first.is_none();
        let mut next = first;
        // whatever else is already queued, in one batch
        while let Some(m) = next.take() {
            match m {
                Msg::Engine => pending = true,
                Msg::Key(_) | Msg::Redraw => now_draw = true,
                _ => {}
            }
            app.now = Some(Instant::now());
            handle(m, app, shell)?;
            if app.quit {
                break;
            }
            next = rx.try_recv().ok();
        }
        if app.quit {
            break;
        }
        if pending && last_frame.elapsed() >= BUSY_FRAME {
            now_draw = true;
        }
        if now_draw {
            shell.refresh(app);
            pending = false;
            last_frame = frame(terminal, app)?;
        }
    }
    Ok(())
}

/// Shows an error from a request on the message line (and in the log).
pub fn report(app: &mut App, e: impl std::fmt::Display) {
    app.say(Level::Error, e.to_string());
}
