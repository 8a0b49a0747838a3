//! The question before a risky action (quit while work runs, reset all hits, reopen the
//! current profile), wrapped to the width.
//!
//! Reads: the [`Confirm`] being asked, `app.activity`, `app.rig`.

use crate::tui::app::{App, Confirm};
use crate::tui::theme::Role;
use crate::tui::widgets::{centered, wrap_words};
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::Line;
use ratatui::widgets::{Clear, Paragraph};

/// The question's title and text.
pub fn text(app: &App, c: &Confirm) -> (&'static str, String) {
    match c {
        Confirm::Quit => {
            let what = if app.pitcher.solving {
                "A solve is running".to_string()
            } else if !app.activity.what.is_empty() {
                format!("Work is running ({})", app.activity.what)
            } else {
                "Work is running".to_string()
            };
            (
                " quit? ",
                format!(
                    "{what}. Quit anyway? y stops it and quits (so does a second Ctrl-C); any other key goes back."
                ),
            )
        }
        Confirm::Reset { hits } => (
            " reset? ",
            format!("Forget all {hits} hits and the fit? y resets; any other key keeps them."),
        ),
        Confirm::Reopen { line, what, .. } => (
            " reopen? ",
            format!(
                "`{line}` is the profile in use: reopening it discards {what}. y reopens; n (or any other key) keeps them and goes back to its view."
            ),
        ),
    }
}

pub fn render(frame: &mut Frame, area: Rect, app: &App, c: &Confirm) {
    let t = &app.theme;
    let (title, body) = text(app, c);
    let w = area.width.saturating_sub(2).min(60);
    let lines: Vec<Line> = wrap_words(&t.tx(&body), w.saturating_sub(2) as usize)
        .into_iter()
        .map(Line::raw)
        .collect();
    let r = centered(area, w, lines.len() as u16 + 2);
    if r.width < 3 || r.height < 3 {
        return;
    }
    frame.render_widget(Clear, r);
    frame.render_widget(Paragraph::new(lines).block(t.block(title, Role::Warn)), r);
}
