//! Drawing, one file per region (as trippy keeps `render/`): [`draw`] lays out the frame and
//! calls one renderer per region. Renderers take the [`App`] read-only and draw; nothing here
//! changes state or computes physics (plot series are derived in `view`). Every function
//! tolerates any area down to 0×0.
//!
//! Frame: the status line ([`header`]) on top; in review mode the timeline bar ([`review`]);
//! the screen ([`hitter`], [`pitcher`], [`picker`]); the message line and the hint bar (or the
//! command line) at the bottom ([`footer`]); overlays ([`help`], [`log`], [`confirm`]) on top.
//! At the end the frame is reduced to the terminal's character set ([`Charset::sanitize`]).
//!
//! [`Charset::sanitize`]: super::charset::Charset::sanitize

pub mod confirm;
pub mod footer;
pub mod header;
pub mod help;
pub mod hitter;
pub mod log;
pub mod picker;
pub mod pitcher;
pub mod review;

use super::app::{App, Overlay, Screen};
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};

/// Width and height from which all panels of a view are shown at once (below: one panel at a
/// time behind a tab bar). The size is what the pitcher's wide layout needs: three columns of
/// 40, each of three panels of [`pitcher::READABLE_ROWS`] rows or more (30 rows: 34 less the
/// status line, the message line, the hint bar and, in review, the timeline bar).
pub const WIDE_W: u16 = 120;
pub const WIDE_H: u16 = 34;

/// Whether a terminal of this size (the frame's area) gets the wide layouts.
pub fn wide(frame_area: Rect) -> bool {
    frame_area.width >= WIDE_W && frame_area.height >= WIDE_H
}

/// Whether view `i` (0 hitter, 1 pitcher) draws all its panels at once: a wide terminal
/// where no panel key asked for one panel alone ([`App::alone`]).
pub fn all_panels(frame_area: Rect, app: &App, i: usize) -> bool {
    wide(frame_area) && !app.alone[i]
}

/// The tab bar's note of view `i`: in a wide terminal showing one panel alone, the key that
/// shows all panels again; empty otherwise.
pub fn alone_note(frame_area: Rect, app: &App, i: usize) -> String {
    if wide(frame_area) && app.alone[i] {
        format!("{} again: all panels ", app.tab[i] + 1)
    } else {
        String::new()
    }
}

/// Draws the whole console.
pub fn draw(frame: &mut Frame, app: &App) {
    let area = frame.area();
    if area.width == 0 || area.height == 0 {
        return;
    }
    let message = footer::has_message(app);
    let timeline = app.review.is_some();
    let rows = [
        Constraint::Length(1),
        Constraint::Length(u16::from(timeline)),
        Constraint::Min(0),
        Constraint::Length(u16::from(message)),
        Constraint::Length(1),
    ];
    let [status, tl, body, msg, hints] = if area.height >= 4 {
        Layout::vertical(rows).areas(area)
    } else if area.height == 3 {
        let [a, b, c] = Layout::vertical([
            Constraint::Length(1),
            Constraint::Min(0),
            Constraint::Length(1),
        ])
        .areas(area);
        [a, Rect::default(), b, Rect::default(), c]
    } else {
        [
            Rect::default(),
            Rect::default(),
            area,
            Rect::default(),
            Rect::default(),
        ]
    };
    header::render(frame, status, app);
    review::render(frame, tl, app);
    match app.screen {
        Screen::Hitter => hitter::render(frame, body, app),
        Screen::Pitcher => pitcher::render(frame, body, app),
        Screen::Picker => picker::render(frame, body, app),
    }
    footer::render_message(frame, msg, app);
    footer::render_hints(frame, hints, app);
    match &app.overlay {
        Some(Overlay::Help { scroll }) => help::render(frame, area, app, *scroll),
        Some(Overlay::Log { scroll }) => log::render(frame, area, app, *scroll),
        Some(Overlay::Confirm(c)) => confirm::render(frame, area, app, c),
        None => {}
    }
    app.theme.charset.sanitize(frame.buffer_mut(), area);
}
