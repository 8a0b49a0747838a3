//! Widgets shared by several regions (as trippy keeps them): the plot, the tab bar, a status
//! line that drops its least important segments to fit, and cut text with a marker.

pub mod plot;

use super::theme::{Glyph, Role, Theme};
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::Tabs;

/// One segment of a status line: a priority (0 = always kept, larger = dropped first) and
/// its text.
#[derive(Clone, Debug)]
pub struct Segment {
    pub priority: u8,
    pub span: Span<'static>,
}

impl Segment {
    pub fn new(priority: u8, span: Span<'static>) -> Self {
        Self { priority, span }
    }
}

/// Keeps the segments that fit in `width` (with `sep` between them), dropping the least
/// important first and keeping the order; a segment of priority 0 that still does not fit is
/// cut with an ellipsis.
pub fn fit_segments(
    segs: &[Segment],
    sep: &Span<'static>,
    width: usize,
    theme: &Theme,
) -> Line<'static> {
    let sep_w = sep.width();
    let total = |keep: &[bool]| -> usize {
        let n = keep.iter().filter(|k| **k).count();
        segs.iter()
            .zip(keep)
            .filter(|(_, k)| **k)
            .map(|(s, _)| s.span.width())
            .sum::<usize>()
            + sep_w * n.saturating_sub(1)
    };
    let mut keep = vec![true; segs.len()];
    let mut prios: Vec<u8> = segs.iter().map(|s| s.priority).filter(|p| *p > 0).collect();
    prios.sort_unstable();
    prios.dedup();
    while total(&keep) > width {
        let Some(p) = prios.pop() else { break };
        // drop the last segment of the least important priority first, one at a time
        if let Some(i) = (0..segs.len())
            .rev()
            .find(|i| keep[*i] && segs[*i].priority == p)
        {
            keep[i] = false;
            if segs.iter().zip(&keep).any(|(s, k)| *k && s.priority == p) {
                prios.push(p);
            }
        }
    }
    let mut spans: Vec<Span<'static>> = Vec::new();
    for (s, _) in segs.iter().zip(&keep).filter(|(_, k)| **k) {
        if !spans.is_empty() {
            spans.push(sep.clone());
        }
        spans.push(s.span.clone());
    }
    let line = Line::from(spans);
    if line.width() <= width {
        return line;
    }
    cut_line(line, width, theme)
}

/// A status line: the segments in the theme's character set, separated by the theme's
/// separator, the least important dropped to fit `width`.
pub fn status_line(segs: Vec<Segment>, width: usize, theme: &Theme) -> Line<'static> {
    let segs: Vec<Segment> = segs
        .into_iter()
        .map(|s| Segment {
            span: Span::styled(theme.tx(&s.span.content).into_owned(), s.span.style),
            ..s
        })
        .collect();
    let sep = Span::styled(
        format!(" {} ", theme.glyph(Glyph::Sep)),
        theme.style(Role::Dim),
    );
    fit_segments(&segs, &sep, width, theme)
}

/// `line` cut to `width` columns with an ellipsis at the end.
pub fn cut_line(line: Line<'static>, width: usize, theme: &Theme) -> Line<'static> {
    let ell = theme.glyph(Glyph::Ellipsis);
    let room = width.saturating_sub(ell.chars().count());
    let mut used = 0;
    let mut spans = Vec::new();
    for s in line.spans {
        let w = s.width();
        if used + w <= room {
            used += w;
            spans.push(s);
            continue;
        }
        let part: String = s.content.chars().take(room - used).collect();
        spans.push(Span::styled(part, s.style));
        break;
    }
    if width >= ell.chars().count() {
        spans.push(Span::raw(ell));
    }
    Line::from(spans)
}

/// `s` cut to `width` characters, with an ellipsis when cut.
pub fn cut(s: &str, width: usize, theme: &Theme) -> String {
    if s.chars().count() <= width {
        return s.to_string();
    }
    let ell = theme.glyph(Glyph::Ellipsis);
    let room = width.saturating_sub(ell.chars().count());
    let mut out: String = s.chars().take(room).collect();
    if width >= ell.chars().count() {
        out.push_str(ell);
    }
    out
}

/// `s` cut to `width` characters at a word boundary, with ` …` when cut: the words that fit
/// are kept whole and the first one that does not is dropped, so a number is never cut into a
/// different one (`41.1°` shown as `41…`). Only a first word wider than `width` is cut inside.
pub fn cut_words(s: &str, width: usize, theme: &Theme) -> String {
    if s.chars().count() <= width {
        return s.to_string();
    }
    let ell = theme.glyph(Glyph::Ellipsis);
    let tail = 1 + ell.chars().count();
    // byte index where the last word that fits (with ` …` after it) ends
    let mut end = None;
    let mut in_word = false;
    for (n, (i, ch)) in s.char_indices().enumerate() {
        if ch.is_whitespace() && in_word {
            if n + tail > width {
                break;
            }
            end = Some(i);
        }
        in_word = !ch.is_whitespace();
    }
    match end {
        Some(e) => format!("{} {ell}", &s[..e]),
        None => cut(s, width, theme),
    }
}

/// A tab bar on the first row of `area`; returns the rest. When the names do not all fit,
/// the selected tab keeps its name and the others show their key only. A `note` (the wide
/// layout's way back to all panels) is put at the right end when it fits beside the tabs.
pub fn tab_bar(
    frame: &mut Frame,
    area: Rect,
    titles: &[&str],
    selected: usize,
    note: &str,
    theme: &Theme,
) -> Rect {
    if area.height < 2 {
        return area;
    }
    let [bar, rest] = Layout::vertical([Constraint::Length(1), Constraint::Min(0)]).areas(area);
    let sep = theme.glyph(Glyph::Sep);
    let full: Vec<String> = titles
        .iter()
        .enumerate()
        .map(|(i, t)| format!("{} {t}", i + 1))
        .collect();
    let width: usize = full.iter().map(|t| t.chars().count() + 3).sum();
    let shown: Vec<String> = if width <= bar.width as usize {
        full
    } else {
        titles
            .iter()
            .enumerate()
            .map(|(i, t)| {
                if i == selected {
                    format!("{} {t}", i + 1)
                } else {
                    format!("{}", i + 1)
                }
            })
            .collect()
    };
    // a tab is its name padded by a space either side, the tabs apart by the divider
    let used: usize = shown.iter().map(|t| t.chars().count() + 3).sum();
    frame.render_widget(
        Tabs::new(shown)
            .select(selected)
            .highlight_style(theme.selected())
            .style(theme.style(Role::Dim))
            .divider(sep),
        bar,
    );
    let note = theme.tx(note);
    let len = note.chars().count();
    if len > 0 && used + 2 + len <= bar.width as usize {
        let at = Rect {
            x: bar.right() - len as u16,
            width: len as u16,
            ..bar
        };
        frame.render_widget(Line::styled(note.into_owned(), theme.style(Role::Dim)), at);
    }
    rest
}

/// Greedy word wrap of `text` to `width` columns (words longer than a line are split).
pub fn wrap_words(text: &str, width: usize) -> Vec<String> {
    let width = width.max(1);
    let mut lines = Vec::new();
    for para in text.split('\n') {
        let mut line = String::new();
        let mut len = 0usize;
        for word in para.split(' ') {
            let mut w: Vec<char> = word.chars().collect();
            // a word longer than a line: split it
            while w.len() > width {
                if len > 0 {
                    lines.push(std::mem::take(&mut line));
                    len = 0;
                }
                let rest = w.split_off(width);
                lines.push(w.iter().collect());
                w = rest;
            }
            let wl = w.len();
            if len > 0 && len + 1 + wl > width {
                lines.push(std::mem::take(&mut line));
                len = 0;
            }
            if len > 0 {
                line.push(' ');
                len += 1;
            }
            line.extend(w);
            len += wl;
        }
        lines.push(line);
    }
    lines
}

/// The rectangle of `w`×`h` centred in `area` (clamped to it).
pub fn centered(area: Rect, w: u16, h: u16) -> Rect {
    let w = w.min(area.width);
    let h = h.min(area.height);
    Rect {
        x: area.x + (area.width - w) / 2,
        y: area.y + (area.height - h) / 2,
        width: w,
        height: h,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_drop_by_priority() {
        let t = Theme::monochrome();
        let sep = Span::raw("|");
        let segs = vec![
            Segment::new(0, Span::raw("RIG")),
            Segment::new(3, Span::raw("rec file")),
            Segment::new(1, Span::raw("solving")),
            Segment::new(2, Span::raw("seed 7")),
        ];
        let s = |w| fit_segments(&segs, &sep, w, &t).to_string();
        assert_eq!(s(80), "RIG|rec file|solving|seed 7");
        assert_eq!(s(20), "RIG|solving|seed 7");
        assert_eq!(s(12), "RIG|solving");
        assert_eq!(s(3), "RIG");
        assert_eq!(s(2), "R…");
        assert_eq!(cut("abcdef", 4, &t), "abc…");
        assert_eq!(cut("abc", 4, &t), "abc");
    }

    #[test]
    fn cut_words_never_cuts_inside_a_word() {
        let t = Theme::monochrome();
        let s = "release 11.468 m/s at 41.1°, elbow q2 = -3.19 rad";
        assert_eq!(cut_words(s, 80, &t), s);
        assert_eq!(cut_words(s, 26, &t), "release 11.468 m/s at …");
        assert_eq!(cut_words(s, 24, &t), "release 11.468 m/s at …");
        assert_eq!(cut_words(s, 23, &t), "release 11.468 m/s at …");
        assert_eq!(cut_words(s, 22, &t), "release 11.468 m/s …");
        // a first word wider than the line has no boundary to cut at
        assert_eq!(cut_words("abcdef gh", 4, &t), "abc…");
        let ell = t.glyph(Glyph::Ellipsis);
        for w in 0..s.chars().count() {
            let c = cut_words(s, w, &t);
            assert!(c.chars().count() <= w.max(ell.chars().count()), "{w}: {c}");
            // what is kept is whole words of the text, in place
            if let Some(kept) = c.strip_suffix(&format!(" {ell}")) {
                assert!(s.starts_with(kept), "{w}: {c}");
                assert!(s[kept.len()..].starts_with(' '), "{w}: {c}");
            }
        }
    }

    #[test]
    fn words_wrap() {
        assert_eq!(wrap_words("aa bb cc", 5), ["aa bb", "cc"]);
        assert_eq!(wrap_words("abcdefgh x", 3), ["abc", "def", "gh", "x"]);
        assert_eq!(wrap_words("a\nb", 10), ["a", "b"]);
        let long = "word ".repeat(50);
        assert!(
            wrap_words(&long, 17)
                .iter()
                .all(|l| l.chars().count() <= 17)
        );
    }
}
