//! A small plot widget over ratatui's `Canvas`: axes with tick labels and both axis titles
//! with their units on the bottom border (y left, x right: visible at every size that draws
//! a plot), line / point / limit-line series each in its own layer and marker (drawn in order:
//! the first below, the last on top), text labels at data coordinates (swing numbers), and a
//! legend line when there is room. The title falls back to shorter forms when it does not fit
//! (so `α=0.02` is never cut to `α=0.0`). Without colour no two datasets of the legend share a
//! marker ([`resolve_markers`]); labels never overlap or touch ([`Label`]).
//!
//! `Chart` cannot put text at data coordinates (the swing numbers of Fig. 7), so every plot of
//! the console goes through this one widget; it never panics on any area, down to 0×0. Every
//! string and glyph goes through the theme's character set.

use crate::tui::theme::{Glyph, Role, Theme};
use ratatui::Frame;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Style;
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;
use ratatui::widgets::canvas::{Canvas, Context, Line as CLine, Points};

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// Consecutive points joined by lines.
    Line,
    /// Points only.
    Points,
    /// A horizontal line at this y over the whole x range (limits).
    HLine(f64),
    /// A vertical line at this x over the whole y range (frequencies, release line).
    VLine(f64),
}

/// One dataset.
#[derive(Clone, Debug)]
pub struct Series<'a> {
    pub name: String,
    pub data: &'a [(f64, f64)],
    pub kind: Kind,
    pub role: Role,
    /// `None`: the theme's line marker for lines, its point marker for points.
    pub marker: Option<Marker>,
    /// Shown in the legend.
    pub legend: bool,
}

impl<'a> Series<'a> {
    pub fn line(name: impl Into<String>, data: &'a [(f64, f64)], role: Role) -> Self {
        Self {
            name: name.into(),
            data,
            kind: Kind::Line,
            role,
            marker: None,
            legend: true,
        }
    }
    pub fn points(name: impl Into<String>, data: &'a [(f64, f64)], role: Role) -> Self {
        Self {
            kind: Kind::Points,
            ..Self::line(name, data, role)
        }
    }
    pub fn hline(name: impl Into<String>, y: f64, role: Role) -> Self {
        Self {
            kind: Kind::HLine(y),
            ..Self::line(name, &[], role)
        }
    }
    pub fn vline(name: impl Into<String>, x: f64, role: Role) -> Self {
        Self {
            kind: Kind::VLine(x),
            ..Self::line(name, &[], role)
        }
    }
    pub fn marker(mut self, m: Marker) -> Self {
        self.marker = Some(m);
        self
    }
    pub fn no_legend(mut self) -> Self {
        self.legend = false;
        self
    }
}

/// Text at data coordinates.
#[derive(Clone, Debug)]
pub struct Label {
    pub x: f64,
    pub y: f64,
    pub text: String,
    pub role: Role,
    /// Kept off every cell the series drew and a column clear of them to either side (moved
    /// a few rows up or down, left out if no row near is free), for a label that would
    /// otherwise hide or run into the data it names.
    pub clear_of_data: bool,
}

impl Label {
    pub fn new(x: f64, y: f64, text: impl Into<String>, role: Role) -> Self {
        Self {
            x,
            y,
            text: text.into(),
            role,
            clear_of_data: false,
        }
    }
    pub fn clear_of_data(mut self) -> Self {
        self.clear_of_data = true;
        self
    }
}

/// An axis: title, bounds and where to put tick labels.
#[derive(Clone, Debug, Default)]
pub struct Axis {
    pub title: String,
    pub bounds: [f64; 2],
    pub ticks: Vec<(f64, String)>,
}

impl Axis {
    /// An axis with `n` evenly spaced ticks labelled with [`fmt_num`].
    pub fn new(title: impl Into<String>, bounds: [f64; 2], n: usize) -> Self {
        let b = sane_bounds(bounds);
        let n = n.max(2);
        let ticks = (0..n)
            .map(|i| {
                let v = b[0] + (b[1] - b[0]) * i as f64 / (n - 1) as f64;
                (v, fmt_num(v))
            })
            .collect();
        Self {
            title: title.into(),
            bounds: b,
            ticks,
        }
    }
    /// An axis with `n` ticks near the evenly spaced ones, each moved to the roundest number
    /// within 15 % of their spacing (the end ticks only inwards, so they stay inside the
    /// bounds and still tell the range): a symmetric range of ±313 reads `300 / 150 / 0 /
    /// -150 / -300`, not `313 / 157 / 0.12 / -157 / -313`, and 0 is a tick whenever it lies
    /// within reach of one. Labels carry the decimals of the roundness found (`4.2`, `2`, `0`).
    pub fn rounded(title: impl Into<String>, bounds: [f64; 2], n: usize) -> Self {
        let b = sane_bounds(bounds);
        let n = n.max(2);
        let step = (b[1] - b[0]) / (n - 1) as f64;
        let reach = 0.15 * step;
        let ticks = (0..n)
            .map(|i| {
                let v = b[0] + step * i as f64;
                let lo = if i == 0 { v } else { v - reach };
                let hi = if i + 1 == n { v } else { v + reach };
                round_in(v, [lo, hi])
            })
            .collect();
        Self {
            title: title.into(),
            bounds: b,
            ticks,
        }
    }

    /// An axis of whole numbers (iterations): ticks at distinct integers, no decimals.
    pub fn ints(title: impl Into<String>, bounds: [f64; 2], n: usize) -> Self {
        let b = sane_bounds(bounds);
        let n = n.max(2);
        let mut ticks: Vec<(f64, String)> = Vec::new();
        for i in 0..n {
            let (lo, hi) = (b[0].ceil(), b[1].floor());
            let v = (b[0] + (b[1] - b[0]) * i as f64 / (n - 1) as f64)
                .round()
                .clamp(lo, hi.max(lo));
            if v >= b[0] - 1e-9 && v <= b[1] + 1e-9 && ticks.last().is_none_or(|t| t.0 != v) {
                ticks.push((v, format!("{v:.0}")));
            }
        }
        Self {
            title: title.into(),
            bounds: b,
            ticks,
        }
    }

    /// An axis whose data are log10 values: ticks at the integer decades, labelled `1e-3`.
    pub fn log10(title: impl Into<String>, bounds: [f64; 2]) -> Self {
        let b = sane_bounds(bounds);
        let lo = b[0].ceil() as i32;
        let hi = b[1].floor() as i32;
        let step = ((hi - lo) / 4).max(1);
        let ticks = (lo..=hi)
            .step_by(step as usize)
            .map(|d| (f64::from(d), format!("1e{d}")))
            .collect();
        Self {
            title: title.into(),
            bounds: b,
            ticks,
        }
    }
}

/// A whole plot.
#[derive(Clone, Debug, Default)]
pub struct Plot<'a> {
    pub title: String,
    /// Shorter titles, tried in order when `title` does not fit.
    pub short_titles: Vec<String>,
    pub x: Axis,
    pub y: Axis,
    pub series: Vec<Series<'a>>,
    pub labels: Vec<Label>,
}

/// The first of `candidates` that fits in `width` columns (the last one cut otherwise).
pub fn fit_title<'s>(candidates: impl IntoIterator<Item = &'s str>, width: usize) -> &'s str {
    let mut last = "";
    for c in candidates {
        if c.chars().count() <= width {
            return c;
        }
        last = c;
    }
    last
}

/// Bounds that a canvas can use: finite, increasing, non-empty.
pub fn sane_bounds(b: [f64; 2]) -> [f64; 2] {
    let (mut lo, mut hi) = (b[0], b[1]);
    if !lo.is_finite() || !hi.is_finite() {
        return [0.0, 1.0];
    }
    if lo > hi {
        std::mem::swap(&mut lo, &mut hi);
    }
    if hi - lo <= f64::EPSILON * (lo.abs() + hi.abs()).max(1e-300) {
        let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        return [lo - d, hi + d];
    }
    [lo, hi]
}

/// Bounds of the finite values of an iterator, padded by `pad` of the span on both sides.
pub fn bounds_of(values: impl IntoIterator<Item = f64>, pad: f64) -> [f64; 2] {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for v in values.into_iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return [0.0, 1.0];
    }
    let b = sane_bounds([lo, hi]);
    let d = (b[1] - b[0]) * pad;
    [b[0] - d, b[1] + d]
}

/// The roundest number in `window` (a multiple of the largest of 10^k, 5·10^k, 2·10^k that
/// has one there; the one nearest `v` of them) with its label, in the decimals of that
/// roundness; [`fmt_num`] of `v` outside 1e-3 … 1e5 or for an empty window.
fn round_in(v: f64, window: [f64; 2]) -> (f64, String) {
    let [lo, hi] = window;
    let big = lo.abs().max(hi.abs());
    if !(lo.is_finite() && hi.is_finite() && hi > lo && (1e-3..1e5).contains(&big)) {
        return (v, fmt_num(v));
    }
    if lo <= 0.0 && hi >= 0.0 {
        return (0.0, "0".into());
    }
    // from the decade above the window's values down to the window's own width
    let mut k = big.log10().ceil() as i32;
    let floor = (hi - lo).log10().floor() as i32 - 1;
    while k >= floor {
        for m in [10.0, 5.0, 2.0] {
            let unit = m * 10f64.powi(k - 1);
            let r = (v / unit).round() * unit;
            let r = if r < lo {
                r + unit
            } else if r > hi {
                r - unit
            } else {
                r
            };
            if (lo..=hi).contains(&r) {
                let decimals = (-(unit.log10().floor() as i32)).max(0) as usize;
                return (r, format!("{r:.decimals$}"));
            }
        }
        k -= 1;
    }
    (v, fmt_num(v))
}

/// A compact number: 3 significant digits, scientific outside 1e-3 … 1e5.
pub fn fmt_num(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if a == 0.0 || a < 1e-12 {
        "0".to_string()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.1e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 10.0 {
        format!("{v:.1}")
    } else if a >= 1.0 {
        format!("{v:.2}")
    } else {
        let s = format!("{v:.3}");
        // 0.150 -> 0.15
        let s = s.trim_end_matches('0').to_string();
        if s.ends_with('.') { s + "0" } else { s }
    }
}

/// The legend's sample of a marker.
pub fn marker_symbol(m: Marker) -> String {
    match m {
        Marker::Braille => "⣿".into(),
        Marker::HalfBlock => "▀".into(),
        Marker::Block => "█".into(),
        Marker::Bar => "▄".into(),
        Marker::Custom(c) => c.to_string(),
        _ => "•".into(),
    }
}

fn series_marker(s: &Series, theme: &Theme) -> Marker {
    s.marker.unwrap_or(match s.kind {
        Kind::Points => theme.point_marker(),
        Kind::Line => theme.marker,
        Kind::HLine(_) | Kind::VLine(_) => theme.limit_marker(),
    })
}

/// The marker each series is drawn (and shown in the legend) with. With colour, the one it
/// asks for. Without colour the legend is all that tells datasets apart, so no two series in
/// it share a marker: one whose marker an earlier series of the legend uses takes the first of
/// [`Theme::spare_markers`] that no series of the plot uses. A series outside the legend keeps
/// its own marker, unless it is part of one that is in it: the same name (the ball before and
/// after release), or no name and the kind of the series before it (the lower limit line, the
/// further arm snapshots), whose marker it then takes.
pub fn resolve_markers(series: &[Series], theme: &Theme) -> Vec<Marker> {
    let own: Vec<Marker> = series.iter().map(|s| series_marker(s, theme)).collect();
    if theme.has_color() {
        return own;
    }
    let mut out = own.clone();
    let mut taken: Vec<Marker> = Vec::new();
    for (i, s) in series.iter().enumerate().filter(|(_, s)| s.legend) {
        if taken.contains(&own[i]) {
            let vertical = matches!(s.kind, Kind::VLine(_));
            if let Some(m) = theme
                .spare_markers(vertical)
                .into_iter()
                .find(|m| !taken.contains(m) && !own.contains(m))
            {
                out[i] = m;
            }
        }
        taken.push(out[i]);
    }
    for i in 0..series.len() {
        let s = &series[i];
        if s.legend {
            continue;
        }
        let named = (!s.name.is_empty())
            .then(|| series.iter().position(|o| o.legend && o.name == s.name))
            .flatten();
        if let Some(j) = named {
            out[i] = out[j];
        } else if s.name.is_empty()
            && i > 0
            && std::mem::discriminant(&series[i - 1].kind) == std::mem::discriminant(&s.kind)
        {
            out[i] = out[i - 1];
        }
    }
    out
}

/// The y values a series draws inside the x range `xb`, for the y axis' bounds: its points
/// inside the range, and for a line also its value where a segment crosses an end of the
/// range (so samples outside the plotted time, a measured trace's tail, set no scale).
pub fn y_within(data: &[(f64, f64)], xb: [f64; 2], line: bool) -> Vec<f64> {
    let inside = |x: f64| x >= xb[0] && x <= xb[1];
    let mut out: Vec<f64> = data
        .iter()
        .filter(|p| inside(p.0) && p.1.is_finite())
        .map(|p| p.1)
        .collect();
    if line {
        for w in data.windows(2) {
            let ((x0, y0), (x1, y1)) = (w[0], w[1]);
            for edge in xb {
                if (x0 - edge) * (x1 - edge) < 0.0 {
                    out.push(y0 + (y1 - y0) * (edge - x0) / (x1 - x0));
                }
            }
        }
    }
    out.retain(|y| y.is_finite());
    out
}

/// Renders `plot` in `area` with a bordered block. Never panics, whatever the area.
pub fn render(frame: &mut Frame, area: Rect, plot: &Plot, theme: &Theme) {
    let room = (area.width as usize).saturating_sub(4);
    let titles: Vec<String> = std::iter::once(&plot.title)
        .chain(&plot.short_titles)
        .map(|t| theme.tx(t).into_owned())
        .collect();
    let title = fit_title(titles.iter().map(String::as_str), room);
    let block = theme
        .block(&format!(" {title} "), Role::Accent)
        .title_bottom(Line::from(format!(" {} ", theme.tx(&plot.y.title))).left_aligned())
        .title_bottom(Line::from(format!(" {} ", theme.tx(&plot.x.title))).right_aligned());
    let inner = block.inner(area);
    frame.render_widget(block, area);
    if inner.width < 4 || inner.height < 2 {
        return;
    }
    let mut inner = inner;

    // Legend on the first row when there is room for it; on two when it does not fit on
    // one and the plot has a row to spare (the entries are not split).
    let markers = resolve_markers(&plot.series, theme);
    let legend: Vec<(&Series, Marker)> = plot
        .series
        .iter()
        .zip(markers.iter().copied())
        .filter(|(s, _)| s.legend)
        .collect();
    if inner.height >= 7 && !legend.is_empty() {
        let mut rows: Vec<Vec<Span>> = vec![Vec::new()];
        let mut used = 0usize;
        let two = inner.height >= 8;
        for (s, m) in legend {
            let sym = Span::styled(
                format!(" {} ", theme.tx(&marker_symbol(m))),
                theme.style(s.role),
            );
            let name = Span::raw(theme.tx(&s.name).into_owned());
            let w = sym.width() + name.width();
            if two && used > 0 && used + w > inner.width as usize && rows.len() < 2 {
                rows.push(Vec::new());
                used = 0;
            }
            used += w;
            let row = rows.last_mut().expect("a legend row");
            row.push(sym);
            row.push(name);
        }
        let n = rows.len() as u16;
        let lines: Vec<Line> = rows.into_iter().map(Line::from).collect();
        frame.render_widget(Paragraph::new(lines), Rect { height: n, ..inner });
        inner.y += n;
        inner.height -= n;
    }

    let xb = sane_bounds(plot.x.bounds);
    let yb = sane_bounds(plot.y.bounds);

    // Tick labels: a column on the left, a row at the bottom, if there is room.
    let ylab_w = plot
        .y
        .ticks
        .iter()
        .map(|(_, s)| s.chars().count())
        .max()
        .unwrap_or(0)
        .min(9) as u16;
    let show_axes = inner.width > ylab_w + 6 && inner.height >= 4;
    let graph = if show_axes {
        Rect {
            x: inner.x + ylab_w + 1,
            y: inner.y,
            width: inner.width - ylab_w - 1,
            height: inner.height - 2,
        }
    } else {
        inner
    };
    if graph.width == 0 || graph.height == 0 {
        return;
    }

    if show_axes {
        let buf = frame.buffer_mut();
        let dim = theme.style(Role::Dim);
        // y axis line and x axis line
        for row in graph.y..graph.y + graph.height {
            buf.set_string(graph.x - 1, row, theme.glyph(Glyph::AxisV), dim);
        }
        let axis_row = graph.y + graph.height;
        buf.set_string(graph.x - 1, axis_row, theme.glyph(Glyph::AxisCorner), dim);
        buf.set_string(
            graph.x,
            axis_row,
            theme.glyph(Glyph::AxisH).repeat(graph.width as usize),
            dim,
        );
        // y ticks
        let h = f64::from(graph.height.saturating_sub(1).max(1));
        let mut used_rows: Vec<u16> = Vec::new();
        let ytol = (yb[1] - yb[0]) * 1e-9;
        for (v, s) in &plot.y.ticks {
            if !(yb[0] - ytol..=yb[1] + ytol).contains(v) {
                continue;
            }
            let row = graph.y + ((yb[1] - v) / (yb[1] - yb[0]) * h).round().max(0.0) as u16;
            let row = row.min(graph.y + graph.height - 1);
            if used_rows.contains(&row) {
                continue;
            }
            used_rows.push(row);
            let s: String = s.chars().take(ylab_w as usize).collect();
            let pad = ylab_w as usize - s.chars().count();
            buf.set_string(inner.x + pad as u16, row, &s, Style::default());
        }
        // x ticks
        let w = f64::from(graph.width.saturating_sub(1).max(1));
        let label_row = axis_row + 1;
        let mut next_free = graph.x.saturating_sub(ylab_w);
        let xtol = (xb[1] - xb[0]) * 1e-9;
        for (v, s) in &plot.x.ticks {
            if !(xb[0] - xtol..=xb[1] + xtol).contains(v) {
                continue;
            }
            let col = graph.x + ((v - xb[0]) / (xb[1] - xb[0]) * w).round().max(0.0) as u16;
            let col = col.min(graph.x + graph.width - 1);
            let len = s.chars().count() as u16;
            let mut start = col.saturating_sub(len / 2).max(next_free);
            if start + len > inner.x + inner.width {
                start = (inner.x + inner.width).saturating_sub(len);
                if start < next_free {
                    continue;
                }
            }
            let end = start + len;
            buf.set_string(start, label_row, s, Style::default());
            buf.set_string(col, axis_row, theme.glyph(Glyph::AxisTick), dim);
            next_free = end + 1;
        }
    }

    let canvas = Canvas::default()
        .x_bounds(xb)
        .y_bounds(yb)
        .marker(theme.marker)
        .paint(|ctx: &mut Context| {
            for (s, m) in plot.series.iter().zip(markers.iter().copied()) {
                ctx.marker(m);
                let color = theme.color(s.role);
                match s.kind {
                    Kind::Line => {
                        for w in s.data.windows(2) {
                            let (a, b) = (w[0], w[1]);
                            if a.0.is_finite()
                                && a.1.is_finite()
                                && b.0.is_finite()
                                && b.1.is_finite()
                            {
                                ctx.draw(&CLine::new(a.0, a.1, b.0, b.1, color));
                            }
                        }
                        if s.data.len() == 1 {
                            ctx.draw(&Points {
                                coords: s.data,
                                color,
                            });
                        }
                    }
                    Kind::Points => ctx.draw(&Points {
                        coords: s.data,
                        color,
                    }),
                    Kind::HLine(y) => {
                        if y.is_finite() {
                            ctx.draw(&CLine::new(xb[0], y, xb[1], y, color))
                        }
                    }
                    Kind::VLine(x) => {
                        if x.is_finite() {
                            ctx.draw(&CLine::new(x, yb[0], x, yb[1], color))
                        }
                    }
                }
                ctx.layer();
            }
        });
    frame.render_widget(canvas, graph);
    place_labels(frame.buffer_mut(), graph, xb, yb, &plot.labels, theme);
}

/// Writes the labels into the graph over the series, in the order given: each at the cell of
/// its data coordinates, moved left to end inside the graph. A label that would overlap or
/// touch one already written (a column between them at least, so `1` and `0` never read as
/// `10`) goes a row up or down where no series drew (so it does not land beside some other
/// mark), or is left out; one [`Label::clear_of_data`] keeps off every drawn cell everywhere.
fn place_labels(
    buf: &mut Buffer,
    graph: Rect,
    xb: [f64; 2],
    yb: [f64; 2],
    labels: &[Label],
    theme: &Theme,
) {
    // (row, first column, end column) of the labels written
    let mut placed: Vec<(u16, u16, u16)> = Vec::new();
    for l in labels {
        if !l.x.is_finite() || !l.y.is_finite() {
            continue;
        }
        let span = Span::styled(theme.tx(&l.text).into_owned(), theme.style(l.role));
        let len = (span.width() as u16).min(graph.width);
        if len == 0 {
            continue;
        }
        // the canvas' own mapping of data to cells
        let fx = (l.x.clamp(xb[0], xb[1]) - xb[0]) / (xb[1] - xb[0]);
        let fy = (yb[1] - l.y.clamp(yb[0], yb[1])) / (yb[1] - yb[0]);
        let col = (graph.x + (fx * f64::from(graph.width - 1)) as u16).min(graph.right() - len);
        let row0 = graph.y + (fy * f64::from(graph.height - 1)) as u16;
        let moves: &[i32] = if l.clear_of_data {
            &[0, -1, 1, -2, 2, -3, 3]
        } else {
            &[0, -1, 1]
        };
        let free = |buf: &Buffer, row: u16| {
            let apart = placed
                .iter()
                .all(|&(r, a, b)| r != row || col > b || col + len < a);
            // a label clear of the data also keeps a blank column to either side of it
            let (c0, c1) = if l.clear_of_data {
                (
                    col.saturating_sub(1).max(graph.x),
                    (col + len + 1).min(graph.right()),
                )
            } else {
                (col, col + len)
            };
            let blank = || (c0..c1).all(|c| buf[(c, row)].symbol() == " ");
            apart && ((row == row0 && !l.clear_of_data) || blank())
        };
        let row = moves
            .iter()
            .map(|d| i32::from(row0) + d)
            .filter(|r| (i32::from(graph.y)..i32::from(graph.bottom())).contains(r))
            .map(|r| r as u16)
            .find(|&r| free(buf, r));
        if let Some(row) = row {
            buf.set_span(col, row, &span, len);
            placed.push((row, col, col + len));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tui::charset::Charset;

    #[test]
    fn numbers() {
        assert_eq!(fmt_num(0.15), "0.15");
        assert_eq!(fmt_num(0.3), "0.3");
        assert_eq!(fmt_num(12.34), "12.3");
        assert_eq!(fmt_num(270.0), "270");
        assert_eq!(fmt_num(-5.0), "-5.00");
        assert_eq!(fmt_num(0.0), "0");
        assert_eq!(fmt_num(2.5e-5), "2.5e-5");
    }

    #[test]
    fn bounds() {
        assert_eq!(sane_bounds([1.0, 1.0]), [0.9, 1.1]);
        assert_eq!(sane_bounds([0.0, 0.0]), [-1.0, 1.0]);
        assert_eq!(sane_bounds([2.0, 1.0]), [1.0, 2.0]);
        assert_eq!(sane_bounds([f64::NAN, 1.0]), [0.0, 1.0]);
        assert_eq!(bounds_of([1.0, 3.0, f64::NAN], 0.0), [1.0, 3.0]);
        assert_eq!(bounds_of([1.0, 3.0], 0.5), [0.0, 4.0]);
        assert_eq!(bounds_of([], 0.1), [0.0, 1.0]);
        let a = Axis::log10("P", [-6.3, 1.2]);
        assert_eq!(a.ticks.first().map(|t| t.1.as_str()), Some("1e-6"));
        let i = Axis::ints("iteration", [1.0, 69.5], 4);
        let labels: Vec<&str> = i.ticks.iter().map(|t| t.1.as_str()).collect();
        assert_eq!(labels, ["1", "24", "47", "69"]);
        assert!(labels.iter().all(|l| !l.contains('.')), "{labels:?}");
        assert_eq!(fit_title(["a long title", "short"], 6), "short");
        assert_eq!(fit_title(["a long title", "still long"], 3), "still long");
    }

    #[test]
    fn rounded_ticks_are_round_numbers_inside_the_range() {
        let labels = |a: &Axis| a.ticks.iter().map(|t| t.1.clone()).collect::<Vec<_>>();
        // the power plot after a throw: a range not quite symmetric about 0
        let a = Axis::rounded("P [W]", [-313.0, 313.24], 5);
        assert_eq!(labels(&a), ["-300", "-150", "0", "150", "300"]);
        assert_eq!(a.ticks[2].0, 0.0);
        let a = Axis::rounded("q̇m", [-4.39, 4.39], 5);
        assert_eq!(labels(&a), ["-4.2", "-2", "0", "2", "4.2"]);
        let a = Axis::rounded("q [rad]", [-2.32, 1.30], 5);
        assert_eq!(labels(&a), ["-2.2", "-1.5", "-0.5", "0.5", "1.2"]);
        let a = Axis::rounded("D [m]", [12.91, 13.62], 3);
        assert_eq!(labels(&a), ["12.95", "13.3", "13.6"]);
        // every tick inside the bounds, in order, distinct
        for b in [
            [-313.0, 313.24],
            [0.0, 1.0],
            [1e-4, 3e-4],
            [-1e6, 2e6],
            [5.0, 5.0],
        ] {
            let a = Axis::rounded("y", b, 5);
            let lo = a.bounds[0] - 1e-9 * (a.bounds[1] - a.bounds[0]);
            let hi = a.bounds[1] + 1e-9 * (a.bounds[1] - a.bounds[0]);
            assert!(
                a.ticks.windows(2).all(|w| w[0].0 < w[1].0),
                "{b:?}: {:?}",
                a.ticks
            );
            assert!(
                a.ticks.iter().all(|t| (lo..=hi).contains(&t.0)),
                "{b:?}: {:?}",
                a.ticks
            );
        }
    }

    /// The markers of the series shown in the legend.
    fn legend_markers(series: &[Series], theme: &Theme) -> Vec<Marker> {
        series
            .iter()
            .zip(resolve_markers(series, theme))
            .filter(|(s, _)| s.legend)
            .map(|(_, m)| m)
            .collect()
    }

    fn distinct(ms: &[Marker]) -> bool {
        ms.iter().enumerate().all(|(i, m)| !ms[..i].contains(m))
    }

    #[test]
    fn without_colour_every_dataset_of_the_legend_has_its_own_marker() {
        let d: &[(f64, f64)] = &[(0.0, 0.0), (1.0, 1.0)];
        let mono = Theme::monochrome();
        // the throw's joint angles: two measured point sets over two planned lines
        let angles = |t: &Theme| {
            vec![
                Series::points("q1 measured", d, Role::Ball).marker(t.measured_marker()),
                Series::points("q2 measured", d, Role::Bat).marker(t.point_marker()),
                Series::line("q1 shoulder", d, Role::Signal),
                Series::line("q2 elbow", d, Role::Signal2),
            ]
        };
        // the spectrum: modes and the cut-off, both vertical mark lines
        let spectrum = |t: &Theme| {
            vec![
                Series::line("PSD", d, Role::Signal),
                Series::vline("modes", 1.0, Role::Mode).marker(t.vline_marker()),
                Series::vline("", 2.0, Role::Mode)
                    .marker(t.vline_marker())
                    .no_legend(),
                Series::vline("cut-off", 3.0, Role::Cutoff).marker(t.vline_marker()),
            ]
        };
        for cs in [Charset::Unicode, Charset::Linux, Charset::Ascii] {
            let t = mono.with_charset(cs);
            for series in [angles(&t), spectrum(&t)] {
                let ms = legend_markers(&series, &t);
                assert!(distinct(&ms), "{cs:?}: {ms:?}");
                // every marker has a legend sample in the character set
                for m in &ms {
                    let sym = marker_symbol(*m);
                    assert!(t.tx(&sym).chars().all(|c| cs.allows(c)), "{cs:?} {sym}");
                }
            }
            // the second mode line stays with the first, the cut-off differs
            let ms = resolve_markers(&spectrum(&t), &t);
            assert_eq!(ms[1], ms[2], "{cs:?}");
            assert_ne!(ms[1], ms[3], "{cs:?}");
        }
        // a limit pair and further arm snapshots keep the marker of the first of them
        let series = vec![
            Series::hline("±P_max", 1.0, Role::Limit),
            Series::hline("", -1.0, Role::Limit).no_legend(),
            Series::line("ball", d, Role::Ball).no_legend(),
            Series::points("x", d, Role::Ball).marker(mono.limit_marker()),
            Series::line("ball", d, Role::Ball),
        ];
        let ms = resolve_markers(&series, &mono);
        assert_eq!(ms[0], ms[1]);
        assert_eq!(ms[2], ms[4]);
        assert!(distinct(&legend_markers(&series, &mono)), "{ms:?}");
        // with colour each series keeps the marker it asks for
        let colour = Theme::default();
        let ms = legend_markers(&angles(&colour), &colour);
        assert_eq!(ms[2], ms[3]);
    }

    #[test]
    fn the_y_range_comes_from_the_points_inside_the_x_range() {
        // a tail after the plotted time (the measured motion after release) sets no scale
        let data = [
            (0.0, 1.0),
            (0.5, -2.0),
            (1.0, 3.0),
            (1.5, 1000.0),
            (2.0, -500.0),
        ];
        let mut ys = y_within(&data, [0.0, 1.0], false);
        ys.sort_by(f64::total_cmp);
        assert_eq!(ys, [-2.0, 1.0, 3.0]);
        // a line is drawn up to the edge: its value where it leaves the range counts
        let ys = y_within(&data, [0.0, 1.25], true);
        assert!(ys.contains(&501.5), "{ys:?}");
        assert!(!ys.contains(&1000.0) && !ys.contains(&-500.0), "{ys:?}");
        assert_eq!(
            bounds_of(y_within(&data, [0.0, 1.0], true), 0.0),
            [-2.0, 3.0]
        );
        assert!(y_within(&data, [3.0, 4.0], true).is_empty());
    }

    /// The plot drawn into a `w`×`h` test terminal, as text.
    fn draw(plot: &Plot, w: u16, h: u16) -> Vec<String> {
        let mut t =
            ratatui::Terminal::new(ratatui::backend::TestBackend::new(w, h)).expect("test backend");
        t.draw(|f| render(f, f.area(), plot, &Theme::monochrome()))
            .expect("draw");
        let buf = t.backend().buffer();
        (0..h)
            .map(|y| (0..w).map(|x| buf[(x, y)].symbol()).collect())
            .collect()
    }

    #[test]
    fn labels_never_touch_each_other_and_can_keep_off_the_data() {
        let line: &[(f64, f64)] = &[(0.0, 0.0), (8.0, 1.0)];
        let label = |x: f64, y: f64, t: &str| Label::new(x, y, t, Role::Dim);
        // 40×12: a graph of 33×8 cells (x = 0.25 a column), right of the tick labels
        let plot = Plot {
            title: "t".into(),
            x: Axis::new("x", [0.0, 8.0], 2),
            y: Axis::new("y", [0.0, 1.0], 2),
            series: vec![Series::line("l", line, Role::Signal).no_legend()],
            labels: vec![
                label(4.0, 0.8, "release"),
                // the column right after `release`, and two numbers side by side
                label(5.77, 0.8, "7"),
                label(0.8, 0.5, "1"),
                label(1.02, 0.5, "0"),
                // on the line: moved off it
                label(4.8, 0.6, "D 2.52 m").clear_of_data(),
            ],
            ..Default::default()
        };
        let rows = draw(&plot, 40, 12);
        let screen = rows.join("\n");
        for bad in ["release7", "7release", "10", "01"] {
            assert!(!screen.contains(bad), "{bad}:\n{screen}");
        }
        for good in ["release", "7", "1", "D 2.52 m"] {
            assert!(screen.contains(good), "{good}:\n{screen}");
        }
        let braille = |c: char| ('\u{2800}'..='\u{28ff}').contains(&c);
        assert!(
            rows.iter().any(|r| r.chars().any(braille)),
            "the line is drawn:\n{screen}"
        );
        // the distance label alone: it hides no cell of the line, and a blank column either
        // side keeps it from running into it
        let alone = Plot {
            labels: vec![label(4.8, 0.6, "D 2.52 m").clear_of_data()],
            ..plot.clone()
        };
        let bare = Plot {
            labels: vec![],
            ..plot.clone()
        };
        let (with, without) = (draw(&alone, 40, 12), draw(&bare, 40, 12));
        let screen = with.join("\n");
        for (a, b) in with.iter().zip(&without) {
            for (ca, cb) in a.chars().zip(b.chars()) {
                assert!(!braille(cb) || ca == cb, "the line is hidden:\n{screen}");
            }
        }
        let d = with
            .iter()
            .find(|r| r.contains("D 2.52 m"))
            .expect("the distance label");
        let (before, after) = d.split_once("D 2.52 m").expect("label");
        assert!(
            before.ends_with(' ') && after.starts_with(' '),
            "the label runs into the line:\n{screen}"
        );
    }
}
