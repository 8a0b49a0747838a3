//! Review mode's timeline bar: the file, the step and what it is, and whether the recording
//! is truncated (a killed session; the recovered part is shown).
//!
//! Reads: `app.review`.

use crate::tui::app::App;
use crate::tui::theme::Role;
use crate::tui::widgets::{Segment, status_line};
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::Span;
use ratatui::widgets::Paragraph;

pub fn render(frame: &mut Frame, area: Rect, app: &App) {
    let Some(tl) = &app.review else {
        return;
    };
    if area.height == 0 {
        return;
    }
    let t = &app.theme;
    let mut segs = vec![
        Segment::new(
            0,
            Span::styled(
                format!("review step {}/{}", tl.step + 1, tl.steps.max(1)),
                t.style(Role::Accent),
            ),
        ),
        Segment::new(1, Span::raw(tl.label.clone())),
    ];
    if tl.truncated {
        segs.push(Segment::new(
            0,
            Span::styled("TRUNCATED (L: details)", t.style(Role::Error)),
        ));
    }
    let file = std::path::Path::new(&tl.file)
        .file_name()
        .map_or(tl.file.clone(), |n| n.to_string_lossy().to_string());
    segs.push(Segment::new(2, Span::styled(file, t.style(Role::Dim))));
    segs.push(Segment::new(
        3,
        Span::styled(tl.status.clone(), t.style(Role::Dim)),
    ));
    frame.render_widget(
        Paragraph::new(status_line(segs, area.width as usize, t)),
        area,
    );
}
