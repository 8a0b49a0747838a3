//! The message log overlay (`L`, `:log`): every notice, warning and error of the session in
//! full, wrapped to the width, newest at the bottom, with the time since the console started.
//!
//! Reads: `app.log`, and in review `app.recorded_log`.

use crate::tui::app::{App, Level};
use crate::tui::theme::Role;
use crate::tui::widgets::wrap_words;
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Clear, Paragraph};

/// Every entry's wrapped lines, oldest first. In review the recorded session's messages up to
/// the step come first (their times are session time), then the review's own.
pub fn lines(app: &App, width: usize) -> Vec<Line<'static>> {
    let t = &app.theme;
    let mut out = Vec::new();
    if !app.recorded_log.is_empty() {
        out.push(Line::styled(
            "recorded, up to this step (session time):",
            t.style(Role::Dim),
        ));
        push_entries(&mut out, app, &app.recorded_log, width);
        if !app.log.entries.is_empty() {
            out.push(Line::styled("review:", t.style(Role::Dim)));
        }
    }
    if app.log.dropped > 0 {
        out.push(Line::styled(
            format!("({} older messages dropped)", app.log.dropped),
            t.style(Role::Dim),
        ));
    }
    push_entries(&mut out, app, &app.log.entries, width);
    if out.is_empty() {
        out.push(Line::styled("no messages yet", t.style(Role::Dim)));
    }
    out
}

/// The wrapped lines of `entries`, each with its time and level tag.
fn push_entries(
    out: &mut Vec<Line<'static>>,
    app: &App,
    entries: &[crate::tui::log::Entry],
    width: usize,
) {
    let t = &app.theme;
    for e in entries {
        let head = match e.at_s {
            Some(s) => format!("{s:>7.1} s "),
            None => String::new(),
        };
        let (tag, role) = match e.level {
            Level::Info => ("", Role::Accent),
            Level::Warn => ("warning: ", Role::Warn),
            Level::Error => ("error: ", Role::Error),
        };
        let indent = head.chars().count();
        let text = format!("{tag}{}", t.tx(&e.text));
        for (i, part) in wrap_words(&text, width.saturating_sub(indent).max(8))
            .into_iter()
            .enumerate()
        {
            let lead = if i == 0 {
                head.clone()
            } else {
                " ".repeat(indent)
            };
            out.push(Line::from(vec![
                Span::styled(lead, t.style(Role::Dim)),
                Span::styled(part, t.style(role)),
            ]));
        }
    }
}

/// Rows of text inside the overlay's frame, and the width its lines are wrapped to.
fn inner(area: Rect) -> (usize, usize) {
    (
        area.height.saturating_sub(2) as usize,
        area.width.saturating_sub(2) as usize,
    )
}

/// The largest scroll (lines up from the newest) in a frame of this size: the oldest line at
/// the top. The key handling clamps to it.
pub fn max_scroll(app: &App, area: Rect) -> usize {
    let (rows, width) = inner(area);
    lines(app, width).len().saturating_sub(rows)
}

pub fn render(frame: &mut Frame, area: Rect, app: &App, scroll: usize) {
    let t = &app.theme;
    if area.width < 4 || area.height < 3 {
        return;
    }
    let (rows, width) = inner(area);
    let lines = lines(app, width);
    let max = lines.len().saturating_sub(rows);
    let from_bottom = scroll.min(max);
    let top = max - from_bottom;
    let title = format!(
        " message log: {} ({}{}) Esc closes ",
        app.log.len() + app.log.dropped,
        if lines.len() > rows {
            format!(
                "lines {}-{} of {}, ",
                top + 1,
                (top + rows).min(lines.len()),
                lines.len()
            )
        } else {
            String::new()
        },
        "Up/Down PgUp/PgDn scroll"
    );
    frame.render_widget(Clear, area);
    frame.render_widget(
        Paragraph::new(lines)
            .scroll((top.min(u16::MAX as usize) as u16, 0))
            .block(t.block(&title, Role::Accent)),
        area,
    );
}
