//! The `?` overlay: the key map of the current view, generated from `keys::KEYMAP` with the
//! script line each key sends, wrapped to the width; the plot markers; and the user-facing
//! names of the pitcher's quantities with their internal keys (script quantities, recorded
//! fields). Scrolls with ↑/↓ when it is taller than the screen.
//!
//! Reads: `app.ctx()`, `app.screen`, `app.review`, the key map.

use super::footer::key_label;
use crate::tui::app::{App, Screen};
use crate::tui::keys;
use crate::tui::theme::Role;
use crate::tui::widgets::{centered, wrap_words};
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Clear, Paragraph};

/// The overlay's lines for a text width.
pub fn lines(app: &App, width: usize) -> Vec<Line<'static>> {
    let t = &app.theme;
    let rows = keys::help_rows(app.ctx());
    let labels: Vec<String> = rows
        .iter()
        .map(|(k, _)| t.tx(&key_label(k, t)).into_owned())
        .collect();
    let kw = labels.iter().map(|k| k.chars().count()).max().unwrap_or(1);
    let dw = width.saturating_sub(kw + 2).max(8);
    let mut out = Vec::new();
    for ((_, d), k) in rows.iter().zip(&labels) {
        for (i, part) in wrap_words(&t.tx(d), dw).into_iter().enumerate() {
            let key = if i == 0 { k.clone() } else { String::new() };
            out.push(Line::from(vec![
                Span::styled(format!("{key:>kw$}  "), t.style(Role::Accent)),
                Span::raw(part),
            ]));
        }
    }
    let mut section = |title: &str, body: &[String]| {
        out.push(Line::raw(""));
        out.push(Line::styled(
            t.tx(title).into_owned(),
            t.style(Role::Accent),
        ));
        for b in body {
            for part in wrap_words(&t.tx(b), width.saturating_sub(2).max(8)) {
                out.push(Line::raw(format!("  {part}")));
            }
        }
    };
    match app.screen {
        Screen::Hitter => section(
            "marks",
            &[
                format!(
                    "cost plot: {} measured hits (swing numbers beside them), fit = the least-squares cubic, \
                     + fit min = its minimum (min x=), ^ next = the next planned hit",
                    crate::tui::widgets::plot::marker_symbol(t.hit_marker())
                ),
                "hit table: * = the hit with the lowest cost H so far (not the fit's minimum)"
                    .into(),
                "spectrum: f1, f2 … the bat's modes, c the hit's τ_ratio band split (Hz)".into(),
            ],
        ),
        Screen::Pitcher => {
            let mut names: Vec<String> = keys::NAMES
                .iter()
                .map(|(name, sym, key, unit)| format!("{name} ({sym}) [{unit}]: key `{key}`"))
                .collect();
            names.push("limits: τ̄ torque, C_τ torque rate, Q_max motor speed, P_max power".into());
            let throw = if app.review.is_some() {
                "after a recorded throw"
            } else {
                "after a throw (t)"
            };
            names.push(format!(
                "{throw}: measured traces over the planned ones, the tracking error in each title, \
                 measured against predicted release and distance in Margins"
            ));
            section("names", &names);
        }
        Screen::Picker => {}
    }
    if app.review.is_some() {
        section(
            "review",
            &["read-only: the live console's commands (solve, throw, stop, profiles, the command \
               line) are refused, with a message"
                .into()],
        );
    }
    out
}

/// The overlay's box in a frame of this size and its lines.
fn layout(app: &App, area: Rect) -> (Rect, Vec<Line<'static>>) {
    let w = area.width.saturating_sub(2).min(100);
    let lines = lines(app, w.saturating_sub(2) as usize);
    let h = (lines.len() as u16 + 2).min(area.height);
    (centered(area, w, h), lines)
}

/// The largest scroll (rows) in a frame of this size: the last line at the bottom. The key
/// handling clamps to it.
pub fn max_scroll(app: &App, area: Rect) -> u16 {
    let (r, lines) = layout(app, area);
    (lines.len() as u16).saturating_sub(r.height.saturating_sub(2))
}

pub fn render(frame: &mut Frame, area: Rect, app: &App, scroll: u16) {
    let t = &app.theme;
    let (r, lines) = layout(app, area);
    if r.width < 3 || r.height < 3 {
        return;
    }
    let max_scroll = (lines.len() as u16).saturating_sub(r.height - 2);
    let scroll = scroll.min(max_scroll);
    let title = if max_scroll > 0 {
        format!(
            " keys ({}/{}; Up/Down scroll, other keys close) ",
            scroll + 1,
            max_scroll + 1
        )
    } else {
        " keys (any key closes) ".to_string()
    };
    frame.render_widget(Clear, r);
    frame.render_widget(
        Paragraph::new(lines)
            .scroll((scroll, 0))
            .block(t.block(&title, Role::Accent)),
        r,
    );
}
