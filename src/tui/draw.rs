//! Drawing: `draw(frame, app)` reads the [`App`] and computes nothing but layout.
//!
//! Layouts: at ≥ 120×32 every panel of a view is shown; below that (80×24 …) one panel at a
//! time behind a tab bar (keys 1–6), the hit table kept under it when there is room. Every
//! function tolerates any area down to 0×0.

use super::app::{App, HITTER_TABS, Level, PITCHER_TABS, ProfileKind, Screen};
use super::keys;
use super::plot::{self, Axis, Label, Plot, Series, fmt_num};
use super::theme::{Role, Theme};
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::canvas::{Canvas, Line as CLine, Points};
use ratatui::widgets::{
    Block, Borders, Cell, Clear, LineGauge, List, ListItem, ListState, Paragraph, Row, Table,
    TableState, Tabs, Wrap,
};

/// Width and height from which all panels are shown at once.
pub const WIDE_W: u16 = 120;
pub const WIDE_H: u16 = 32;

/// Draws the whole console.
pub fn draw(frame: &mut Frame, app: &App) {
    let area = frame.area();
    if area.width == 0 || area.height == 0 {
        return;
    }
    let [status, body, bottom] = if area.height >= 3 {
        Layout::vertical([
            Constraint::Length(1),
            Constraint::Min(0),
            Constraint::Length(1),
        ])
        .areas(area)
    } else {
        [Rect::default(), area, Rect::default()]
    };
    draw_status(frame, status, app);
    match app.screen {
        Screen::Hitter => draw_hitter(frame, body, app),
        Screen::Pitcher => draw_pitcher(frame, body, app),
        Screen::Picker => draw_picker(frame, body, app),
    }
    draw_bottom(frame, bottom, app);
    if app.help {
        draw_help(frame, area, app);
    }
    if app.confirm_quit {
        draw_confirm(frame, area, app);
    }
}

fn draw_status(frame: &mut Frame, area: Rect, app: &App) {
    if area.height == 0 {
        return;
    }
    let t = &app.theme;
    let narrow = area.width < 110;
    let sep = Span::styled(if narrow { "│" } else { " │ " }, t.style(Role::Dim));
    let mut spans = vec![Span::styled(
        if narrow { "swinglab" } else { " swinglab " },
        t.style(Role::Accent).add_modifier(Modifier::BOLD),
    )];
    if let Some(tl) = &app.review {
        spans.push(sep.clone());
        spans.push(Span::styled(
            format!(
                "review {} step {}/{} {}",
                tl.file,
                tl.step + 1,
                tl.steps.max(1),
                tl.label
            ),
            t.style(Role::Warn),
        ));
    }
    match app.screen {
        Screen::Hitter => {
            let h = &app.hitter;
            spans.push(sep.clone());
            spans.push(Span::raw(format!(
                "hitter {}",
                if h.profile.is_empty() {
                    "(no profile)"
                } else {
                    &h.profile
                }
            )));
            spans.push(sep.clone());
            spans.push(Span::raw(format!("seed {}", h.seed)));
            spans.push(sep.clone());
            spans.push(Span::raw(format!("swings {}", h.hits.len())));
            spans.push(sep.clone());
            if h.converged {
                spans.push(Span::styled("converged ✓", t.style(Role::Good)));
            } else if h.hits.is_empty() {
                spans.push(Span::styled("ready", t.style(Role::Dim)));
            } else {
                spans.push(Span::styled("searching", t.style(Role::Warn)));
            }
            if let Some(f) = h.fit {
                spans.push(sep.clone());
                spans.push(Span::raw(format!("p* {:.3} m", f.p_min_m)));
            }
        }
        Screen::Pitcher => {
            let p = &app.pitcher;
            spans.push(sep.clone());
            spans.push(Span::raw(format!(
                "pitcher {}",
                if p.profile.is_empty() {
                    "(no profile)"
                } else {
                    &p.profile
                }
            )));
            if let Some(s) = &p.solution {
                spans.push(sep.clone());
                spans.push(Span::raw(format!("D {:.2} m", s.distance_m)));
                spans.push(sep.clone());
                spans.push(Span::raw(format!("it {}", s.iterations)));
            }
            spans.push(sep.clone());
            spans.push(Span::raw(if p.exact { "exact" } else { "Lp" }.to_string()));
            spans.push(sep.clone());
            if p.solving {
                spans.push(Span::styled("solving…", t.style(Role::Warn)));
            } else {
                let st = if p.status.is_empty() {
                    "idle"
                } else {
                    &p.status
                };
                // the full reason is in the solver panel's title and the bottom bar
                let short: String = st.chars().take(if narrow { 16 } else { 40 }).collect();
                let short = if short.chars().count() < st.chars().count() {
                    format!("{short}…")
                } else {
                    short
                };
                spans.push(Span::raw(short));
            }
        }
        Screen::Picker => {
            spans.push(sep.clone());
            spans.push(Span::raw("profiles"));
        }
    }
    if let Some(l) = &app.live {
        spans.extend([sep.clone(), Span::raw(l.clone())]);
    }
    spans.push(sep);
    spans.push(Span::styled(
        match &app.recording {
            // the file name only when narrow: the directory is in the quit message
            Some(f) if narrow => format!(
                "rec {}",
                std::path::Path::new(f)
                    .file_name()
                    .map_or(f.clone(), |n| n.to_string_lossy().to_string())
            ),
            Some(f) => format!("rec {f}"),
            None => "not recording".to_string(),
        },
        t.style(Role::Dim),
    ));
    frame.render_widget(
        Paragraph::new(Line::from(spans)).style(Style::default().add_modifier(Modifier::REVERSED)),
        area,
    );
}

fn draw_bottom(frame: &mut Frame, area: Rect, app: &App) {
    if area.height == 0 {
        return;
    }
    let t = &app.theme;
    if let Some(cl) = &app.command {
        let w = area.width as usize;
        let chars: Vec<char> = cl.text.chars().collect();
        // keep the cursor visible
        let start = (cl.cursor + 2).saturating_sub(w);
        let shown: String = chars.iter().skip(start).collect();
        frame.render_widget(Paragraph::new(format!(":{shown}")), area);
        let cx = area.x + 1 + (cl.cursor - start) as u16;
        if cx < area.x + area.width {
            frame.set_cursor_position((cx, area.y));
        }
        return;
    }
    let line = match &app.message {
        Some((lvl, m)) => {
            let role = match lvl {
                Level::Info => Role::Accent,
                Level::Warn => Role::Warn,
                Level::Error => Role::Error,
            };
            Line::styled(m.clone(), t.style(role))
        }
        None => Line::styled(keys::hint(app.ctx()), t.style(Role::Dim)),
    };
    frame.render_widget(Paragraph::new(line), area);
}

fn centered(area: Rect, w: u16, h: u16) -> Rect {
    let w = w.min(area.width);
    let h = h.min(area.height);
    Rect {
        x: area.x + (area.width - w) / 2,
        y: area.y + (area.height - h) / 2,
        width: w,
        height: h,
    }
}

fn draw_help(frame: &mut Frame, area: Rect, app: &App) {
    let rows = keys::help_rows(app.ctx());
    let kw = rows.iter().map(|r| r.0.chars().count()).max().unwrap_or(1);
    let lines: Vec<Line> = rows
        .iter()
        .map(|(k, d)| {
            Line::from(vec![
                Span::styled(format!("{k:>kw$}  "), app.theme.style(Role::Accent)),
                Span::raw(d.clone()),
            ])
        })
        .collect();
    let w = lines.iter().map(|l| l.width()).max().unwrap_or(10) as u16 + 4;
    let r = centered(area, w, rows.len() as u16 + 2);
    frame.render_widget(Clear, r);
    frame.render_widget(
        Paragraph::new(lines).block(
            Block::default()
                .borders(Borders::ALL)
                .title(Line::styled(" keys ", app.theme.style(Role::Accent))),
        ),
        r,
    );
}

fn draw_confirm(frame: &mut Frame, area: Rect, app: &App) {
    let r = centered(area, 44, 5);
    frame.render_widget(Clear, r);
    frame.render_widget(
        Paragraph::new(vec![
            Line::from("A solve is running."),
            Line::from("Quit anyway? (y = cancel it and quit)"),
        ])
        .wrap(Wrap { trim: true })
        .block(
            Block::default()
                .borders(Borders::ALL)
                .title(Line::styled(" quit? ", app.theme.style(Role::Warn))),
        ),
        r,
    );
}

fn wide(area: Rect) -> bool {
    area.width >= WIDE_W && area.height >= WIDE_H
}

/// A tab bar on the first row; returns the rest.
fn tab_bar(frame: &mut Frame, area: Rect, titles: &[&str], selected: usize, theme: &Theme) -> Rect {
    if area.height < 2 {
        return area;
    }
    let [bar, rest] = Layout::vertical([Constraint::Length(1), Constraint::Min(0)]).areas(area);
    let titles: Vec<String> = titles
        .iter()
        .enumerate()
        .map(|(i, t)| format!("{} {t}", i + 1))
        .collect();
    frame.render_widget(
        Tabs::new(titles)
            .select(selected)
            .highlight_style(theme.selected())
            .divider("│"),
        bar,
    );
    rest
}

// ---------------------------------------------------------------------------------------------
// hitter

fn draw_hitter(frame: &mut Frame, area: Rect, app: &App) {
    if area.width == 0 || area.height == 0 {
        return;
    }
    if wide(area) {
        let [top, bottom] =
            Layout::vertical([Constraint::Percentage(55), Constraint::Percentage(45)]).areas(area);
        let [cost, spec] =
            Layout::horizontal([Constraint::Percentage(55), Constraint::Percentage(45)]).areas(top);
        let [sig, table] =
            Layout::horizontal([Constraint::Percentage(55), Constraint::Percentage(45)])
                .areas(bottom);
        draw_cost(frame, cost, app);
        draw_spectrum(frame, spec, app);
        draw_signals(frame, sig, app);
        draw_hit_table(frame, table, app);
        return;
    }
    let tab = app.tab[0].min(HITTER_TABS.len() - 1);
    let rest = tab_bar(frame, area, &HITTER_TABS, tab, &app.theme);
    // keep the hit table under the plot when there is room for it
    let (panel, table) = if tab == 0 && rest.height >= 18 {
        let [p, t] = Layout::vertical([Constraint::Min(10), Constraint::Length(8)]).areas(rest);
        (p, Some(t))
    } else {
        (rest, None)
    };
    match tab {
        0 => draw_cost(frame, panel, app),
        1 => draw_spectrum(frame, panel, app),
        2 => draw_signals(frame, panel, app),
        _ => draw_hit_table(frame, panel, app),
    }
    if let Some(t) = table {
        draw_hit_table(frame, t, app);
    }
}

/// Cost per hit against x with the fitted cubic below, the hits on top, the swing numbers next
/// to them, the predicted minimum and the next planned hit (paper Fig. 7).
pub fn draw_cost(frame: &mut Frame, area: Rect, app: &App) {
    let h = &app.hitter;
    let d = &h.derived;
    let xb = [
        0.0,
        if h.range_length_m > 0.0 {
            h.range_length_m
        } else {
            1.0
        },
    ];
    let yb = d.cost_bounds;
    let mut series = Vec::new();
    if !d.fit_curve.is_empty() {
        series.push(Series::line("fit", &d.fit_curve, Role::Fit));
    }
    if let Some(f) = &h.fit {
        series.push(
            Series::vline("", f.x_min_m, Role::Target)
                .marker(Marker::Custom('┊'))
                .no_legend(),
        );
    }
    series.push(Series::points("hits", &d.cost_points, Role::Cost).marker(Marker::Custom('◆')));
    if !d.min_point.is_empty() {
        series.push(Series::points("min", &d.min_point, Role::Target).marker(Marker::Custom('*')));
    }
    if !d.next_point.is_empty() {
        series
            .push(Series::points("next", &d.next_point, Role::Target).marker(Marker::Custom('^')));
    }
    let dy = (yb[1] - yb[0]) * 0.06;
    let dx = (xb[1] - xb[0]) * 0.012;
    let mut labels: Vec<Label> = h
        .hits
        .iter()
        .map(|hit| Label {
            x: hit.x_m + dx,
            y: hit.cost + dy,
            text: hit.swing.to_string(),
            role: if Some(hit.swing) == app.current_hit().map(|i| h.hits[i].swing) {
                Role::Target
            } else {
                Role::Accent
            },
        })
        .collect();
    if let Some(f) = &h.fit {
        labels.push(Label {
            x: f.x_min_m + dx,
            y: yb[1],
            text: format!("min x={:.3}", f.x_min_m),
            role: Role::Target,
        });
    }
    let form = match h.cost_form.as_str() {
        "paper" => "α·Jerk_n − τ_ratio",
        "inverse" => "α·Jerk_n + τ₁/τ_ratio",
        _ => "α·Jerk_n, τ_ratio",
    };
    let title = format!(
        "cost H = {form}  α={}  (p = {:.2} m + x)",
        fmt_num(h.alpha),
        h.range_start_m
    );
    let p = Plot {
        title,
        x: Axis::new("x [m]", xb, 4),
        y: Axis::new("H", yb, 4),
        series,
        labels,
    };
    plot::render(frame, area, &p, &app.theme);
}

/// Torque power spectrum of the selected hit, log scale, modal frequencies and cut-off marked.
pub fn draw_spectrum(frame: &mut Frame, area: Rect, app: &App) {
    let h = &app.hitter;
    let sel = app.current_hit();
    let data: &[(f64, f64)] = sel
        .and_then(|i| h.derived.log_power.get(i))
        .map_or(&[], |v| v.as_slice());
    // The band that matters for τ_ratio: up to a few times the cut-off and past the third
    // mode (the higher modes are marked only if they fall inside).
    let third = h
        .modes_hz
        .get(2)
        .or(h.modes_hz.last())
        .copied()
        .unwrap_or(0.0);
    let fmax_data = data.last().map_or(0.0, |p| p.0);
    let mut f_hi = (4.0 * h.cutoff_hz).max(1.2 * third).max(1.0);
    if fmax_data > 0.0 {
        f_hi = f_hi.min(fmax_data);
    }
    let shown = data.iter().filter(|p| p.0 <= f_hi).map(|p| p.1);
    let yb = plot::bounds_of(shown, 0.05);
    let mut series = vec![Series::line("P(f)", data, Role::Signal)];
    let mut labels = Vec::new();
    for (i, f) in h.modes_hz.iter().enumerate().filter(|(_, f)| **f <= f_hi) {
        series.push(
            Series::vline(if i == 0 { "modes" } else { "" }, *f, Role::Mode)
                .marker(Marker::Custom('┊')),
        );
        if i > 0
            && let Some(s) = series.last_mut()
        {
            s.legend = false;
        }
        labels.push(Label {
            x: *f,
            y: yb[1],
            text: format!("f{}", i + 1),
            role: Role::Mode,
        });
    }
    if h.cutoff_hz > 0.0 {
        series.push(
            Series::vline(
                format!("cut-off {}", fmt_num(h.cutoff_hz)),
                h.cutoff_hz,
                Role::Cutoff,
            )
            .marker(Marker::Custom('¦')),
        );
        labels.push(Label {
            x: h.cutoff_hz,
            y: yb[0] + (yb[1] - yb[0]) * 0.5,
            text: "c".into(),
            role: Role::Cutoff,
        });
    }
    let title = match sel {
        Some(i) => format!("torque spectrum, swing {}", h.hits[i].swing),
        None => "torque spectrum".into(),
    };
    let p = Plot {
        title,
        x: Axis::new("f [Hz]", [0.0, f_hi], 4),
        y: Axis::log10("log P", yb),
        series,
        labels,
    };
    plot::render(frame, area, &p, &app.theme);
}

/// Torque and angle of the selected hit over time.
pub fn draw_signals(frame: &mut Frame, area: Rect, app: &App) {
    let h = &app.hitter;
    let sel = app.current_hit();
    let torque: &[(f64, f64)] = sel
        .and_then(|i| h.derived.torque.get(i))
        .map_or(&[], |v| v.as_slice());
    let angle: &[(f64, f64)] = sel
        .and_then(|i| h.derived.angle.get(i))
        .map_or(&[], |v| v.as_slice());
    let tb = plot::bounds_of(torque.iter().chain(angle).map(|p| p.0), 0.0);
    let swing = sel.map(|i| h.hits[i].swing);
    let [a, b] =
        Layout::vertical([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(area);
    let p1 = Plot {
        title: match swing {
            Some(s) => format!("torque, swing {s}"),
            None => "torque".into(),
        },
        x: Axis::new("t [s]", tb, 3),
        y: Axis::new(
            "τ [N m]",
            plot::bounds_of(torque.iter().map(|p| p.1), 0.05),
            3,
        ),
        series: vec![Series::line("τ", torque, Role::Signal)],
        labels: vec![],
    };
    let p2 = Plot {
        title: "joint angle".into(),
        x: Axis::new("t [s]", tb, 3),
        y: Axis::new(
            "q [rad]",
            plot::bounds_of(angle.iter().map(|p| p.1), 0.05),
            3,
        ),
        series: vec![Series::line("q", angle, Role::Signal2)],
        labels: vec![],
    };
    plot::render(frame, a, &p1, &app.theme);
    plot::render(frame, b, &p2, &app.theme);
}

/// The hit table: swing, x, p, Jerk, τ_ratio, cost, ball speed.
pub fn draw_hit_table(frame: &mut Frame, area: Rect, app: &App) {
    let h = &app.hitter;
    let t = &app.theme;
    let best = h.best().map(|b| b.swing);
    let header = Row::new(["#", "x [m]", "p [m]", "Jerk", "τ_ratio", "cost", "ball m/s"])
        .style(t.style(Role::Accent).add_modifier(Modifier::BOLD));
    let rows: Vec<Row> = h
        .hits
        .iter()
        .map(|hit| {
            let mark = if Some(hit.swing) == best { "*" } else { "" };
            Row::new(vec![
                Cell::from(format!("{}{mark}", hit.swing)),
                Cell::from(format!("{:.4}", hit.x_m)),
                Cell::from(format!("{:.4}", hit.p_m)),
                Cell::from(format!("{:.3e}", hit.jerk)),
                Cell::from(format!("{:.4}", hit.tau_ratio)),
                Cell::from(format!("{:+.4}", hit.cost)),
                Cell::from(format!("{:.2}", hit.ball_speed_mps)),
            ])
        })
        .collect();
    let widths = [
        Constraint::Length(4),
        Constraint::Length(7),
        Constraint::Length(7),
        Constraint::Length(9),
        Constraint::Length(7),
        Constraint::Length(8),
        Constraint::Length(8),
    ];
    let title = match (&h.fit, h.next_x_m) {
        (Some(f), Some(nx)) => format!(" hits  p*={:.3} m  next x={:.3} ", f.p_min_m, nx),
        (Some(f), None) => format!(" hits  p*={:.3} m ", f.p_min_m),
        (None, Some(nx)) => format!(" hits  next x={nx:.3} "),
        _ => " hits ".to_string(),
    };
    let title = if let Some(r) = &h.stop_reason {
        format!("{title}stop: {r} ")
    } else {
        title
    };
    let table = Table::new(rows, widths)
        .header(header)
        .column_spacing(1)
        .row_highlight_style(t.selected())
        .block(
            Block::default()
                .borders(Borders::ALL)
                .title(Line::styled(title, t.style(Role::Accent))),
        );
    let mut state = TableState::default().with_selected(app.current_hit());
    frame.render_stateful_widget(table, area, &mut state);
}

// ---------------------------------------------------------------------------------------------
// pitcher

fn draw_pitcher(frame: &mut Frame, area: Rect, app: &App) {
    if area.width == 0 || area.height == 0 {
        return;
    }
    if wide(area) {
        let [left, right] =
            Layout::horizontal([Constraint::Percentage(55), Constraint::Percentage(45)])
                .areas(area);
        let [a, b, c] = Layout::vertical([
            Constraint::Ratio(1, 3),
            Constraint::Ratio(1, 3),
            Constraint::Ratio(1, 3),
        ])
        .areas(left);
        draw_limited(frame, a, app, LimitedSignal::Torque);
        draw_limited(frame, b, app, LimitedSignal::MotorSpeed);
        draw_limited(frame, c, app, LimitedSignal::Power);
        let n_margins = app.pitcher.solution.as_ref().map_or(0, |s| s.margins.len()) as u16;
        let solver_h = if right.height >= 44 { 18 } else { 10 };
        let [arm, margins, solver] = Layout::vertical([
            Constraint::Min(8),
            Constraint::Length(n_margins.max(1) * 2 + 2),
            Constraint::Length(solver_h),
        ])
        .areas(right);
        draw_arm(frame, arm, app);
        draw_margins(frame, margins, app);
        draw_solver(frame, solver, app);
        return;
    }
    let tab = app.tab[1].min(PITCHER_TABS.len() - 1);
    let rest = tab_bar(frame, area, &PITCHER_TABS, tab, &app.theme);
    match tab {
        0 => draw_limited(frame, rest, app, LimitedSignal::Torque),
        1 => draw_limited(frame, rest, app, LimitedSignal::MotorSpeed),
        2 => draw_limited(frame, rest, app, LimitedSignal::Power),
        3 => draw_arm(frame, rest, app),
        4 => draw_margins(frame, rest, app),
        _ => draw_solver(frame, rest, app),
    }
}

fn limit_plot<'a>(
    title: &str,
    y_title: &str,
    data: &'a [(f64, f64)],
    limit: f64,
    limit_name: &str,
    t_bounds: [f64; 2],
) -> Plot<'a> {
    let lim = if limit.is_finite() && limit > 0.0 {
        Some(limit)
    } else {
        None
    };
    let mut yb = plot::bounds_of(
        data.iter()
            .map(|p| p.1)
            .chain(lim.into_iter().flat_map(|l| [l, -l])),
        0.08,
    );
    if data.is_empty() && lim.is_none() {
        yb = [-1.0, 1.0];
    }
    let mut series = Vec::new();
    let mut labels = Vec::new();
    if let Some(l) = lim {
        series.push(Series::hline(
            format!("±{limit_name} {}", fmt_num(l)),
            l,
            Role::Limit,
        ));
        series.push(Series::hline("", -l, Role::Limit).no_legend());
        labels.push(Label {
            x: t_bounds[0],
            y: l,
            text: format!("+{limit_name}"),
            role: Role::Limit,
        });
        labels.push(Label {
            x: t_bounds[0],
            y: -l,
            text: format!("-{limit_name}"),
            role: Role::Limit,
        });
    }
    series.push(Series::line(y_title.to_string(), data, Role::Signal));
    Plot {
        title: title.to_string(),
        x: Axis::new("t [s]", t_bounds, 4),
        y: Axis::new(y_title, yb, 5),
        series,
        labels,
    }
}

/// A pitcher signal drawn against its ± limit (the paper's Fig. 4–5 panels).
#[derive(Clone, Copy, Debug)]
pub enum LimitedSignal {
    /// Torque profile τ(t) against ±τ̄.
    Torque,
    /// q̇m(t) against ±Q_max.
    MotorSpeed,
    /// τ·q̇m against ±P_max.
    Power,
}

/// Draws one [`LimitedSignal`] of the current solution with its limit lines.
pub fn draw_limited(frame: &mut Frame, area: Rect, app: &App, which: LimitedSignal) {
    let p = &app.pitcher;
    let (title, y_title, data, limit, limit_name) = match which {
        LimitedSignal::Torque => (
            "motor torque τ(t)",
            "τ [N m]",
            &p.derived.tau,
            p.limits.tau_max_nm,
            "τ̄",
        ),
        LimitedSignal::MotorSpeed => (
            "motor speed q̇m(t)",
            "q̇m [rad/s]",
            &p.derived.qm_dot,
            p.limits.qm_dot_max_rad_s,
            "Q_max",
        ),
        LimitedSignal::Power => (
            "power τ·q̇m(t)",
            "P [W]",
            &p.derived.power,
            p.limits.power_max_w,
            "P_max",
        ),
    };
    let plot = limit_plot(title, y_title, data, limit, limit_name, p.derived.t_bounds);
    plot::render(frame, area, &plot, &app.theme);
}

/// Bounds with equal metres per dot in x and y (a cell is about twice as tall as wide):
/// the short side is extended (y upwards from the ground, x about the centre).
fn equal_aspect(xb: [f64; 2], yb: [f64; 2], area: Rect) -> ([f64; 2], [f64; 2]) {
    if area.width == 0 || area.height == 0 {
        return (xb, yb);
    }
    let sx = (xb[1] - xb[0]) / f64::from(area.width);
    let sy = (yb[1] - yb[0]) / f64::from(area.height);
    if sy < 2.0 * sx {
        (xb, [yb[0], yb[0] + 2.0 * sx * f64::from(area.height)])
    } else {
        let half = sy / 2.0 * f64::from(area.width) / 2.0;
        let mid = (xb[0] + xb[1]) / 2.0;
        ([mid - half, mid + half], yb)
    }
}

/// Arm snapshots at t = k·t_r/7 with the ball's path up to release (paper Fig. 6), and the
/// ball's flight to the ground (Fig. 7), side by side when there is room.
pub fn draw_arm(frame: &mut Frame, area: Rect, app: &App) {
    if area.width >= 60 {
        let [a, b] = Layout::horizontal([Constraint::Percentage(45), Constraint::Percentage(55)])
            .areas(area);
        draw_snapshots(frame, a, app);
        draw_flight(frame, b, app);
    } else if area.height >= 16 {
        let [a, b] =
            Layout::vertical([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(area);
        draw_snapshots(frame, a, app);
        draw_flight(frame, b, app);
    } else {
        draw_snapshots(frame, area, app);
    }
}

/// The arm at 8 instants and the ball up to release (Fig. 6).
pub fn draw_snapshots(frame: &mut Frame, area: Rect, app: &App) {
    let p = &app.pitcher;
    let d = &p.derived;
    let t = app.theme;
    let title = match &p.solution {
        Some(s) => format!(" arm at k·t_r/7, t_r={:.3} s ", s.t_r_s),
        None => " arm (no solution yet: s solves) ".to_string(),
    };
    let block = Block::default()
        .borders(Borders::ALL)
        .title(Line::styled(title, t.style(Role::Accent)));
    if d.snapshots.is_empty() {
        frame.render_widget(block, area);
        return;
    }
    let inner = block.inner(area);
    let xs = d.snapshots.iter().flat_map(|s| s.iter().map(|p| p.0));
    let ys = d.snapshots.iter().flat_map(|s| s.iter().map(|p| p.1));
    let (xb, yb) = equal_aspect(
        plot::bounds_of(xs.chain(d.ball_path.iter().map(|p| p.0)), 0.08),
        plot::bounds_of(ys.chain(d.ball_path.iter().map(|p| p.1)), 0.08),
        inner,
    );
    let n = d.snapshots.len();
    let x_r = p.solution.as_ref().map(|s| s.x_r_m);
    let canvas = Canvas::default()
        .block(block)
        .marker(t.marker)
        .x_bounds(plot::sane_bounds(xb))
        .y_bounds(plot::sane_bounds(yb))
        .paint(move |ctx| {
            ctx.marker(t.point_marker());
            ctx.draw(&Points {
                coords: &d.ball_path,
                color: t.color(Role::Ball),
            });
            ctx.layer();
            ctx.marker(t.marker);
            for (k, s) in d.snapshots.iter().enumerate() {
                let role = if k + 1 == n {
                    Role::Accent
                } else {
                    Role::Signal
                };
                let c = t.color(role);
                ctx.draw(&CLine::new(s[0].0, s[0].1, s[1].0, s[1].1, c));
                ctx.draw(&CLine::new(s[1].0, s[1].1, s[2].0, s[2].1, c));
            }
            if let Some(x) = x_r {
                ctx.layer();
                ctx.marker(Marker::Custom('┊'));
                ctx.draw(&CLine::new(x, yb[0], x, yb[1], t.color(Role::Target)));
                ctx.print(x, yb[1], Span::styled("release", t.style(Role::Target)));
            }
            for (k, s) in d.snapshots.iter().enumerate() {
                ctx.print(
                    s[2].0,
                    s[2].1,
                    Span::styled(k.to_string(), t.style(Role::Dim)),
                );
            }
        });
    frame.render_widget(canvas, area);
}

/// The ball's path and its ballistic flight to the landing point (Fig. 7).
pub fn draw_flight(frame: &mut Frame, area: Rect, app: &App) {
    let p = &app.pitcher;
    let d = &p.derived;
    let t = app.theme;
    let title = match &p.solution {
        Some(s) => format!(
            " ball: D={:.2} m  v={:.2} m/s  {:.1}° ",
            s.distance_m, s.release_speed_mps, s.release_angle_deg
        ),
        None => " ball flight ".to_string(),
    };
    let block = Block::default()
        .borders(Borders::ALL)
        .title(Line::styled(title, t.style(Role::Accent)));
    if d.flight.is_empty() && d.ball_path.is_empty() {
        frame.render_widget(block, area);
        return;
    }
    let inner = block.inner(area);
    let (xb, yb) = equal_aspect(d.scene_x, d.scene_y, inner);
    let canvas = Canvas::default()
        .block(block)
        .marker(t.marker)
        .x_bounds(plot::sane_bounds(xb))
        .y_bounds(plot::sane_bounds(yb))
        .paint(move |ctx| {
            ctx.marker(t.limit_marker());
            ctx.draw(&CLine::new(xb[0], 0.0, xb[1], 0.0, t.color(Role::Dim)));
            ctx.layer();
            ctx.marker(t.marker);
            for w in d.ball_path.windows(2).chain(d.flight.windows(2)) {
                ctx.draw(&CLine::new(
                    w[0].0,
                    w[0].1,
                    w[1].0,
                    w[1].1,
                    t.color(Role::Ball),
                ));
            }
            ctx.print(0.0, 0.0, Span::styled("o shoulder", t.style(Role::Dim)));
            if let Some(l) = d.flight.last() {
                ctx.print(
                    l.0,
                    l.1,
                    Span::styled(format!("×{:.1} m", l.0), t.style(Role::Ball)),
                );
            }
        });
    frame.render_widget(canvas, area);
}

/// Each limit's smallest margin, when it occurs, and a gauge of peak / limit.
pub fn draw_margins(frame: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    let block = Block::default().borders(Borders::ALL).title(Line::styled(
        " margins (limit − peak) ",
        t.style(Role::Accent),
    ));
    let inner = block.inner(area);
    frame.render_widget(block, area);
    let Some(sol) = &app.pitcher.solution else {
        frame.render_widget(Paragraph::new("no solution"), inner);
        return;
    };
    let two_rows = inner.height as usize >= sol.margins.len() * 2;
    let mut y = inner.y;
    for m in &sol.margins {
        if y >= inner.y + inner.height {
            break;
        }
        let ratio = if m.limit > 0.0 {
            (m.peak.abs() / m.limit).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let role = if m.margin < 0.0 {
            Role::Error
        } else if ratio > 0.98 {
            Role::Warn
        } else {
            Role::Good
        };
        let text = format!(
            "{:<12} peak {:>8} / {:>8}  margin {:>8} at t={:.3} s",
            m.name,
            fmt_num(m.peak),
            fmt_num(m.limit),
            fmt_num(m.margin),
            m.worst_time_s
        );
        let row = Rect {
            x: inner.x,
            y,
            width: inner.width,
            height: 1,
        };
        if two_rows {
            frame.render_widget(Paragraph::new(Line::styled(text, t.style(role))), row);
            y += 1;
            if y >= inner.y + inner.height {
                break;
            }
            let g = LineGauge::default()
                .ratio(ratio)
                .label(format!("{:>5.1}%", ratio * 100.0))
                .filled_symbol("█")
                .unfilled_symbol("░")
                .filled_style(t.style(role))
                .unfilled_style(t.style(Role::Dim));
            frame.render_widget(g, Rect { y, ..row });
        } else {
            let g = LineGauge::default()
                .ratio(ratio)
                .label(format!("{:<8} {:>5.1}%", m.name, ratio * 100.0))
                .filled_symbol("█")
                .unfilled_symbol("░")
                .filled_style(t.style(role))
                .unfilled_style(t.style(Role::Dim));
            frame.render_widget(g, row);
        }
        y += 1;
    }
}

/// The solver's live progress: iteration, distance, constraint violation.
pub fn draw_solver(frame: &mut Frame, area: Rect, app: &App) {
    let p = &app.pitcher;
    // With room, the distance per iteration above the table.
    let area = if area.height >= 16 && p.progress.len() >= 2 {
        let [top, rest] =
            Layout::vertical([Constraint::Percentage(45), Constraint::Min(6)]).areas(area);
        let d = &p.derived.distance_series;
        let xb = plot::bounds_of(d.iter().map(|q| q.0), 0.0);
        let yb = plot::bounds_of(d.iter().map(|q| q.1), 0.08);
        let plot = Plot {
            title: "distance per iteration".into(),
            x: Axis::new("iteration", xb, 3),
            y: Axis::new("D [m]", yb, 3),
            series: vec![Series::line("D", d, Role::Ball)],
            labels: vec![],
        };
        plot::render(frame, top, &plot, &app.theme);
        rest
    } else {
        area
    };
    let t = &app.theme;
    let title = if p.solving {
        " solver: running (x cancels) ".to_string()
    } else {
        format!(
            " solver: {} ",
            if p.status.is_empty() {
                "idle"
            } else {
                &p.status
            }
        )
    };
    let header = Row::new(["iter", "distance [m]", "violation", "step", "objective"])
        .style(t.style(Role::Accent).add_modifier(Modifier::BOLD));
    let rows: Vec<Row> = p
        .progress
        .iter()
        .map(|r| {
            Row::new(vec![
                format!("{}", r.iteration),
                format!("{:.4}", r.distance_m),
                format!("{:.2e}", r.constraint_violation),
                format!("{:.2e}", r.step_size),
                format!("{:.5}", r.objective),
            ])
        })
        .collect();
    let sel = if p.progress.is_empty() {
        None
    } else {
        Some(
            app.selected_iteration
                .unwrap_or(p.progress.len() - 1)
                .min(p.progress.len() - 1),
        )
    };
    let table = Table::new(
        rows,
        [
            Constraint::Length(5),
            Constraint::Length(12),
            Constraint::Length(10),
            Constraint::Length(9),
            Constraint::Length(11),
        ],
    )
    .header(header)
    .row_highlight_style(t.selected())
    .block(Block::default().borders(Borders::ALL).title(Line::styled(
        title,
        t.style(if p.solving { Role::Warn } else { Role::Accent }),
    )));
    let mut state = TableState::default().with_selected(sel);
    frame.render_stateful_widget(table, area, &mut state);
}

// ---------------------------------------------------------------------------------------------
// picker

fn draw_picker(frame: &mut Frame, area: Rect, app: &App) {
    if area.width == 0 || area.height == 0 {
        return;
    }
    let t = &app.theme;
    let vis = app.picker.visible();
    let name_w = vis
        .iter()
        .map(|e| e.name.chars().count())
        .max()
        .unwrap_or(10);
    let items: Vec<ListItem> = vis
        .iter()
        .map(|e| {
            let kind = match e.kind {
                ProfileKind::Bat => "bat    ",
                ProfileKind::Pitcher => "pitcher",
            };
            let (summary, role) = match &e.summary {
                Ok(s) => (s.clone(), Role::Dim),
                Err(err) => (format!("error: {err}"), Role::Error),
            };
            ListItem::new(Line::from(vec![
                Span::styled(format!("{kind} "), t.style(Role::Accent)),
                Span::raw(format!("{:<name_w$} ", e.name)),
                Span::styled(summary, t.style(role)),
            ]))
        })
        .collect();
    let title = if app.picker.filter.is_empty() {
        format!(
            " profiles ({}) – type to filter, Enter opens, Esc back ",
            vis.len()
        )
    } else {
        format!(
            " profiles matching `{}` ({}) ",
            app.picker.filter,
            vis.len()
        )
    };
    let list = List::new(items)
        .highlight_style(t.selected())
        .highlight_symbol("> ")
        .block(
            Block::default()
                .borders(Borders::ALL)
                .title(Line::styled(title, t.style(Role::Accent))),
        );
    let sel = if vis.is_empty() {
        None
    } else {
        Some(app.picker.selected.min(vis.len() - 1))
    };
    let mut state = ListState::default().with_selected(sel);
    frame.render_stateful_widget(list, area, &mut state);
}
