//! The profile picker: every profile with a one-line summary (or its loading error), the
//! filter in the title, and under the list the highlighted profile's summary or error in full,
//! wrapped (a broken profile's error names the file, line and key: it must be readable).
//!
//! Reads: `app.picker`, `app.profile_path`.

use crate::tui::app::{App, ProfileKind};
use crate::tui::theme::Role;
use crate::tui::widgets::{cut, wrap_words};
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::{List, ListItem, ListState, Paragraph};

pub fn render(frame: &mut Frame, area: Rect, app: &App) {
    if area.width == 0 || area.height == 0 {
        return;
    }
    let t = &app.theme;
    let vis = app.picker.visible();
    let sel = if vis.is_empty() {
        None
    } else {
        Some(app.picker.selected.min(vis.len() - 1))
    };
    // the highlighted entry in full, under the list
    let detail: Vec<String> = match sel.and_then(|i| vis.get(i)) {
        Some(e) => {
            let text = match &e.summary {
                Ok(s) => format!("{} ({}): {s}", e.name, e.path.display()),
                Err(err) => format!("{} cannot be opened: {err}", e.name),
            };
            wrap_words(&t.tx(&text), area.width.saturating_sub(2) as usize)
        }
        None => vec![
            t.tx("no profile matches the filter: Backspace erases, Esc clears")
                .into_owned(),
        ],
    };
    let detail_h = (detail.len() as u16 + 2).min(area.height / 2).max(3);
    let [list_area, detail_area] = if area.height >= 8 {
        Layout::vertical([Constraint::Min(3), Constraint::Length(detail_h)]).areas(area)
    } else {
        [area, Rect::default()]
    };
    let name_w = vis
        .iter()
        .map(|e| e.name.chars().count())
        .max()
        .unwrap_or(10);
    let row_w = list_area.width.saturating_sub(4) as usize;
    let items: Vec<ListItem> = vis
        .iter()
        .map(|e| {
            let kind = match e.kind {
                ProfileKind::Bat => "bat    ",
                ProfileKind::Pitcher => "pitcher",
            };
            let current = app.profile_path.as_ref().is_some_and(|p| p == &e.path);
            let (summary, role) = match &e.summary {
                Ok(s) => (s.clone(), Role::Dim),
                Err(err) => (format!("error: {err}"), Role::Error),
            };
            let head = format!(
                "{kind} {}{:<name_w$} ",
                if current { "*" } else { " " },
                e.name
            );
            let rest = row_w.saturating_sub(head.chars().count());
            ListItem::new(Line::from(vec![
                Span::styled(head, t.style(Role::Accent)),
                Span::styled(cut(&t.tx(&summary), rest, t), t.style(role)),
            ]))
        })
        .collect();
    let title = if app.picker.filter.is_empty() {
        format!(
            " profiles ({}; * in use): type to filter, Enter opens, Esc back ",
            vis.len()
        )
    } else {
        format!(
            " profiles matching `{}` ({}): Backspace erases, Esc clears ",
            app.picker.filter,
            vis.len()
        )
    };
    let list = List::new(items)
        .highlight_style(t.selected())
        .highlight_symbol("> ")
        .block(t.block(&title, Role::Accent));
    let mut state = ListState::default().with_selected(sel);
    frame.render_stateful_widget(list, list_area, &mut state);
    if detail_area.height > 0 {
        let role = match sel.and_then(|i| vis.get(i)).map(|e| e.summary.is_err()) {
            Some(true) => Role::Error,
            _ => Role::Dim,
        };
        let lines: Vec<Line> = detail
            .into_iter()
            .map(|l| Line::styled(l, t.style(role)))
            .collect();
        frame.render_widget(
            Paragraph::new(lines).block(t.block(" selected ", Role::Accent)),
            detail_area,
        );
    }
}
