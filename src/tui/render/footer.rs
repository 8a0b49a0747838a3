//! The two bottom lines: the message line (the newest message, cut to the width at a word
//! boundary, with a marker when it is cut or when more arrived: the full text is in the message
//! log, `L`), and the hint bar (the essential keys first, as many as fit) or the `:` command
//! line.
//!
//! A lost rig keeps its message on the line until it is reconnected, whatever else happens.
//!
//! Reads: `app.message`, `app.log`, `app.rig`, `app.command`, the key map.

use crate::session::RigStatus;
use crate::tui::app::{App, Level};
use crate::tui::keys;
use crate::tui::theme::{Glyph, Role, Theme};
use crate::tui::widgets::cut_words;
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;

/// The persistent line of a lost rig: what to do first (it must fit 80 columns with its
/// marker), then why (the header names the rig; the log has the loss in full).
pub fn lost_text(app: &App) -> Option<String> {
    match &app.rig.status {
        RigStatus::Lost(why) => Some(format!(
            "rig lost: `:rig connect ADDR` or `:rig sim`; {why}. The session is paused; every \
             completed hit and throw is kept"
        )),
        _ => None,
    }
}

/// Is this message one of the notices of the rig's loss? While the rig is lost the line says
/// how to go on instead (the notices are in the log).
fn about_the_loss(text: &str) -> bool {
    use crate::session::{COULD_NOT_CONNECT, LOST, RIG_LOST};
    // the loss itself, a motion halted by it (`swing halted: rig lost: …`), the rig's status
    // event as the console logs it (`rig: lost: …`), a connection that never came up
    text.starts_with(RIG_LOST)
        || text.contains(&format!(": {RIG_LOST}"))
        || text
            .strip_prefix("rig: ")
            .is_some_and(|t| t.starts_with(LOST))
        || text.starts_with(COULD_NOT_CONNECT)
}

/// Whether the message line is shown.
pub fn has_message(app: &App) -> bool {
    app.message.is_some() || lost_text(app).is_some()
}

fn role_of(l: Level) -> Role {
    match l {
        Level::Info => Role::Accent,
        Level::Warn => Role::Warn,
        Level::Error => Role::Error,
    }
}

/// The message line's text for a width: the message, cut if needed, and the marker.
pub fn message_line(
    level: Level,
    text: &str,
    more: usize,
    width: usize,
    t: &Theme,
) -> Line<'static> {
    let text = t.tx(without_place(text)).replace('\n', " ");
    let tag = match level {
        Level::Info => "",
        Level::Warn => "warning: ",
        Level::Error => "error: ",
    };
    let full = format!("{tag}{text}");
    let fits = full.chars().count() <= width;
    let marker = match (fits, more) {
        (true, 0) => String::new(),
        (true, n) => format!(" [+{n} more: L]"),
        (false, 0) => " [L: full text]".to_string(),
        (false, n) => format!(" [+{n} more, L: full text]"),
    };
    let marker = t.tx(&marker).into_owned();
    let room = width.saturating_sub(marker.chars().count());
    // an error that does not fit loses its asides before its end: the end says what was
    // found (`expected 1 ≤ qmax ≤ 20 rad/s (…), found `0``)
    let brief = format!("{tag}{}", without_asides(&text, t.glyph(Glyph::Ellipsis)));
    let shown = if fits && full.chars().count() <= room {
        full
    } else if level == Level::Error && brief.chars().count() <= room {
        brief
    } else {
        // at a word boundary: a number cut in half reads as another number
        cut_words(&full, room, t)
    };
    Line::from(vec![
        Span::styled(shown, t.style(role_of(level))),
        Span::styled(marker, t.style(Role::Dim)),
    ])
}

/// `text` with each outermost parenthesised aside shortened to `(…)`.
fn without_asides(text: &str, ellipsis: &str) -> String {
    let mut out = String::new();
    let mut depth = 0usize;
    for c in text.chars() {
        match c {
            '(' => {
                if depth == 0 {
                    out.push('(');
                    out.push_str(ellipsis);
                }
                depth += 1;
            }
            ')' if depth > 0 => {
                depth -= 1;
                if depth == 0 {
                    out.push(')');
                }
            }
            _ if depth == 0 => out.push(c),
            _ => {}
        }
    }
    if depth > 0 {
        // unbalanced: keep the text as it was
        return text.to_string();
    }
    out
}

/// A `:` line's error without its place (`command line:1:10: `): the line is one line, just
/// typed, so the place tells the operator nothing and costs the message line the end of the
/// error (`found \`0\``). The message log keeps the full text.
fn without_place(text: &str) -> &str {
    let Some(rest) = text
        .strip_prefix(crate::tui::app::COMMAND_LINE)
        .and_then(|r| r.strip_prefix(':'))
    else {
        return text;
    };
    let mut parts = rest.splitn(3, ':');
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    match (parts.next(), parts.next(), parts.next()) {
        (Some(line), Some(col), Some(msg)) if digits(line) && digits(col) => msg.trim_start(),
        _ => text,
    }
}

pub fn render_message(frame: &mut Frame, area: Rect, app: &App) {
    if area.height == 0 {
        return;
    }
    if let Some(line) = message_for(app, area.width as usize) {
        frame.render_widget(Paragraph::new(line), area);
    }
}

/// The message line of a width: the newest message, or while the rig is lost its line.
fn message_for(app: &App, w: usize) -> Option<Line<'static>> {
    let t = &app.theme;
    let more = app.log.unseen().saturating_sub(1);
    Some(match (&app.message, lost_text(app)) {
        (Some((_, text)), Some(lost)) if about_the_loss(text) => {
            message_line(Level::Error, &lost, more, w, t)
        }
        (Some((level, text)), _) => message_line(*level, text, more, w, t),
        (None, Some(lost)) => message_line(Level::Error, &lost, 0, w, t),
        (None, None) => return None,
    })
}

/// A key label as the theme draws it (`Up/Down` as arrows where the terminal has them).
pub fn key_label(key: &str, t: &Theme) -> String {
    key.replace("Up/Down", t.glyph(Glyph::UpDown))
        .replace("Left/Right", t.glyph(Glyph::LeftRight))
}

/// The hint bar: the context's keys by priority, as many as fit, in priority order.
pub fn hint_line(app: &App, width: usize) -> Line<'static> {
    let t = &app.theme;
    let mut spans: Vec<Span<'static>> = Vec::new();
    let mut used = 0usize;
    for (key, name) in keys::hints(app.ctx()) {
        // aliases are in `?`; the bar shows the first key only (`x` of `x / Esc`)
        let key = key.split(" / ").next().unwrap_or(key);
        let k = t.tx(&key_label(key, t)).into_owned();
        let n = t.tx(name).into_owned();
        let w = k.chars().count() + 1 + n.chars().count() + if spans.is_empty() { 0 } else { 2 };
        if used + w > width {
            break;
        }
        if !spans.is_empty() {
            spans.push(Span::raw("  "));
        }
        spans.push(Span::styled(k, t.style(Role::Accent)));
        spans.push(Span::styled(format!(" {n}"), t.style(Role::Dim)));
        used += w;
    }
    Line::from(spans)
}

pub fn render_hints(frame: &mut Frame, area: Rect, app: &App) {
    if area.height == 0 {
        return;
    }
    if let Some(cl) = &app.command {
        let w = area.width as usize;
        let chars: Vec<char> = cl.text.chars().collect();
        // keep the cursor visible
        let start = (cl.cursor + 2).saturating_sub(w);
        let shown: String = chars.iter().skip(start).collect();
        let shown = app.theme.tx(&shown).into_owned();
        frame.render_widget(Paragraph::new(format!(":{shown}")), area);
        let cx = area.x + 1 + (cl.cursor - start) as u16;
        if cx < area.x + area.width {
            frame.set_cursor_position((cx, area.y));
        }
        return;
    }
    frame.render_widget(Paragraph::new(hint_line(app, area.width as usize)), area);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A lost rig's line says how to go on within 80 columns, in place of the loss's notice;
    /// another message (a typo at the `:` line) is shown as it is.
    #[test]
    fn a_lost_rig_says_how_to_go_on_at_80_columns() {
        let mut app = App::new(Theme::monochrome());
        let why = "rig `sim wood-rod` closed the connection (end of stream)";
        app.rig.status = RigStatus::Lost(why.into());
        app.message = Some((
            Level::Error,
            format!(
                "rig lost: {why}. The session is paused; 2 completed hit(s) kept. Reconnect \
                 with `rig connect ADDRESS`, or `rig sim`"
            ),
        ));
        let l = message_for(&app, 80).unwrap().to_string();
        assert!(
            l.starts_with("error: rig lost: `:rig connect ADDR` or `:rig sim`; "),
            "{l}"
        );
        assert!(l.chars().count() <= 80, "{l}");
        app.message = Some((Level::Error, "unknown command `foo`".into()));
        let l = message_for(&app, 80).unwrap().to_string();
        assert_eq!(l, "error: unknown command `foo`");
        app.message = None;
        let l = message_for(&app, 80).unwrap().to_string();
        assert!(l.contains("`:rig sim`"), "{l}");
    }

    #[test]
    fn a_command_line_error_shows_no_place() {
        let t = Theme::monochrome();
        let text = "command line:1:10: expected 1 ≤ qmax ≤ 20 rad/s, found `0`";
        let l = message_line(Level::Error, text, 0, 80, &t).to_string();
        assert_eq!(l, "error: expected 1 ≤ qmax ≤ 20 rad/s, found `0`");
        // a script's place stays (it names a file and a line of it)
        let text = "s.swl:3:1: unknown command `foo`";
        let l = message_line(Level::Error, text, 0, 80, &t).to_string();
        assert_eq!(l, "error: s.swl:3:1: unknown command `foo`");
        // too long: the asides go before the end
        let text = "command line:1:10: expected 1 ≤ qmax ≤ 20 rad/s (Table 2: 3.787–9 rad/s; \
                    above ≈7 rad/s the limit is inactive (Sec. 4)), found `0`";
        let l = message_line(Level::Error, text, 0, 80, &t).to_string();
        assert_eq!(
            l,
            "error: expected 1 ≤ qmax ≤ 20 rad/s (…), found `0` [L: full text]"
        );
    }

    #[test]
    fn a_long_message_is_cut_with_a_marker() {
        let t = Theme::monochrome();
        let text = "hit 0.5: expected an impact coordinate x in [0, 0.3] m (the profile's range), found 0.5";
        let l = message_line(Level::Error, text, 0, 80, &t).to_string();
        // cut before the word that does not fit (`(the`), so a little short of 80
        assert_eq!(
            l,
            "error: hit 0.5: expected an impact coordinate x in [0, 0.3] m … [L: full text]"
        );
        let l = message_line(Level::Info, "short", 2, 80, &t).to_string();
        assert_eq!(l, "short [+2 more: L]");
        let l = message_line(Level::Info, "short", 0, 80, &t).to_string();
        assert_eq!(l, "short");
    }

    #[test]
    fn a_cut_message_never_cuts_a_number() {
        let t = Theme::monochrome();
        let warn = "solution: the elbow folds past 180° (q2 = -3.19 rad at t = 0.412 s): the \
                    forearm passes through the upper arm, which the model allows and a real arm \
                    does not";
        let l = message_line(Level::Warn, warn, 1, 80, &t).to_string();
        assert_eq!(
            l,
            "warning: solution: the elbow folds past 180° (q2 = … [+1 more, L: full text]"
        );
        let info = "optimiser converged: distance 13.476 m, release 11.468 m/s at 41.1° \
                    (θ_r), 57 iterations";
        let l = message_line(Level::Info, info, 0, 80, &t).to_string();
        assert_eq!(
            l,
            "optimiser converged: distance 13.476 m, release 11.468 m/s at … [L: full text]"
        );
        // at every width: the words shown are the message's own, whole
        for w in 20..120 {
            let l = message_line(Level::Info, info, 0, w, &t).to_string();
            assert!(l.chars().count() <= w, "{w}: {l}");
            if let Some((kept, _)) = l.split_once(" … [") {
                assert!(
                    info.starts_with(kept) && info[kept.len()..].starts_with(' '),
                    "{l}"
                );
            }
        }
    }
}
