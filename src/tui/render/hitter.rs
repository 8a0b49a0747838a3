//! The hitter view: the cost H against x with the fitted cubic, the hits and their swing
//! numbers, the fit's minimum and the next planned hit (the paper's Fig. 7); the selected
//! hit's torque spectrum (log scale, the bat's modes and the cut-off); its torque and joint
//! angle over time; the hit table. Wide: all four; compact (or a panel key pressed in the
//! wide layout): one behind a tab bar (the hit table kept under the cost plot when there is
//! room).
//!
//! Reads: `app.hitter` (rows and the series derived in `view`), `app.selected_hit`, `app.tab`.

use crate::tui::app::{App, HITTER_TABS};
use crate::tui::theme::Role;
use crate::tui::widgets::plot::{self, Axis, Label, Plot, Series, fmt_num};
use crate::tui::widgets::tab_bar;
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Modifier;
use ratatui::symbols::Marker;
use ratatui::widgets::{Cell, Row, Table, TableState};

pub fn render(frame: &mut Frame, area: Rect, app: &App) {
    if area.width == 0 || area.height == 0 {
        return;
    }
    if super::all_panels(frame.area(), app, 0) {
        let [top, bottom] =
            Layout::vertical([Constraint::Percentage(55), Constraint::Percentage(45)]).areas(area);
        let [cost_a, spec] =
            Layout::horizontal([Constraint::Percentage(55), Constraint::Percentage(45)]).areas(top);
        let [sig, table] =
            Layout::horizontal([Constraint::Percentage(55), Constraint::Percentage(45)])
                .areas(bottom);
        cost(frame, cost_a, app);
        spectrum(frame, spec, app);
        signals(frame, sig, app);
        hit_table(frame, table, app);
        return;
    }
    let tab = app.tab[0].min(HITTER_TABS.len() - 1);
    let note = super::alone_note(frame.area(), app, 0);
    let rest = tab_bar(frame, area, &HITTER_TABS, tab, &note, &app.theme);
    // keep the hit table under the plot when there is room for it
    let (panel, table) = if tab == 0 && rest.height >= 18 {
        let [p, t] = Layout::vertical([Constraint::Min(10), Constraint::Length(8)]).areas(rest);
        (p, Some(t))
    } else {
        (rest, None)
    };
    match tab {
        0 => cost(frame, panel, app),
        1 => spectrum(frame, panel, app),
        2 => signals(frame, panel, app),
        _ => hit_table(frame, panel, app),
    }
    if let Some(t) = table {
        hit_table(frame, t, app);
    }
}

/// Cost per hit against x with the fitted cubic below, the hits on top, the swing numbers next
/// to them, the predicted minimum and the next planned hit (paper Fig. 7).
pub fn cost(frame: &mut Frame, area: Rect, app: &App) {
    let h = &app.hitter;
    let d = &h.derived;
    let th = &app.theme;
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
                .marker(th.vline_marker())
                .no_legend(),
        );
    }
    series.push(Series::points("hits", &d.cost_points, Role::Cost).marker(th.hit_marker()));
    if !d.min_point.is_empty() {
        series.push(
            Series::points("fit min", &d.min_point, Role::Target).marker(Marker::Custom('+')),
        );
    }
    if !d.next_point.is_empty() {
        series
            .push(Series::points("next", &d.next_point, Role::Target).marker(Marker::Custom('^')));
    }
    let dy = (yb[1] - yb[0]) * 0.06;
    let dx = (xb[1] - xb[0]) * 0.012;
    let shown = app.current_hit().map(|i| h.hits[i].swing);
    let mut labels: Vec<Label> = h
        .hits
        .iter()
        .map(|hit| {
            let role = if Some(hit.swing) == shown {
                Role::Target
            } else {
                Role::Accent
            };
            Label::new(hit.x_m + dx, hit.cost + dy, hit.swing.to_string(), role)
        })
        .collect();
    if let Some(f) = &h.fit {
        labels.push(Label::new(
            f.x_min_m + dx,
            yb[1],
            format!("min x={:.3}", f.x_min_m),
            Role::Target,
        ));
    }
    let form = match h.cost_form.as_str() {
        "paper" => "α·Jerk_n − τ_ratio",
        "inverse" => "α·Jerk_n + τ₁/τ_ratio",
        _ => "α·Jerk_n, τ_ratio",
    };
    let alpha = fmt_num(h.alpha);
    let p = Plot {
        title: format!(
            "cost H = {form}  α={alpha}  (p = {:.2} m + x)",
            h.range_start_m
        ),
        short_titles: vec![
            format!("cost H  α={alpha}  p = {:.2} m + x", h.range_start_m),
            format!("cost H  α={alpha}"),
            format!("H α={alpha}"),
        ],
        x: Axis::new("x [m]", xb, 4),
        y: Axis::new("H [no unit]", yb, 4),
        series,
        labels,
    };
    plot::render(frame, area, &p, th);
}

/// Torque power spectrum of the selected hit, log scale, modal frequencies and the cut-off its
/// τ_ratio was computed with marked (and the current setting named when it differs).
pub fn spectrum(frame: &mut Frame, area: Rect, app: &App) {
    let h = &app.hitter;
    let th = &app.theme;
    let sel = app.current_hit();
    let data: &[(f64, f64)] = &h.derived.log_power;
    // The band that matters for τ_ratio: up to a few times the cut-off and past the third
    // mode (the higher modes are marked only if they fall inside).
    let third = h
        .modes_hz
        .get(2)
        .or(h.modes_hz.last())
        .copied()
        .unwrap_or(0.0);
    let fmax_data = data.last().map_or(0.0, |p| p.0);
    // the hit's own cut-off: the setting may have changed since it was taken
    let cutoff_hz = h.shown_cutoff_hz();
    let mut f_hi = (4.0 * cutoff_hz).max(1.2 * third).max(1.0);
    if fmax_data > 0.0 {
        f_hi = f_hi.min(fmax_data);
    }
    let shown = data.iter().filter(|p| p.0 <= f_hi).map(|p| p.1);
    let yb = plot::bounds_of(shown, 0.05);
    let mut series = vec![Series::line("PSD", data, Role::Signal)];
    let mut labels = Vec::new();
    for (i, f) in h.modes_hz.iter().enumerate().filter(|(_, f)| **f <= f_hi) {
        let mut s = Series::vline(if i == 0 { "modes f1…" } else { "" }, *f, Role::Mode)
            .marker(th.vline_marker());
        if i > 0 {
            s.legend = false;
        }
        series.push(s);
        labels.push(Label::new(*f, yb[1], format!("f{}", i + 1), Role::Mode));
    }
    if cutoff_hz > 0.0 {
        let mut name = format!("cut-off {} Hz", fmt_num(cutoff_hz));
        if h.cutoff_hz > 0.0 && fmt_num(h.cutoff_hz) != fmt_num(cutoff_hz) {
            name.push_str(&format!(" (now {})", fmt_num(h.cutoff_hz)));
        }
        series.push(Series::vline(name, cutoff_hz, Role::Cutoff).marker(th.vline_marker()));
        labels.push(Label::new(
            cutoff_hz,
            yb[0] + (yb[1] - yb[0]) * 0.5,
            "c",
            Role::Cutoff,
        ));
    }
    let title = match sel {
        Some(i) => format!("torque spectrum, swing {}", h.hits[i].swing),
        None => "torque spectrum".into(),
    };
    let p = Plot {
        title,
        short_titles: vec!["spectrum".into()],
        x: Axis::new("f [Hz]", [0.0, f_hi], 4),
        y: Axis::log10("log P [(N m)²/Hz]", yb),
        series,
        labels,
    };
    plot::render(frame, area, &p, th);
}

/// Torque and angle of the selected hit over time.
pub fn signals(frame: &mut Frame, area: Rect, app: &App) {
    let h = &app.hitter;
    let sel = app.current_hit();
    let torque: &[(f64, f64)] = &h.derived.torque;
    let angle: &[(f64, f64)] = &h.derived.angle;
    let tb = plot::bounds_of(torque.iter().chain(angle).map(|p| p.0), 0.0);
    let swing = sel.map(|i| h.hits[i].swing);
    let [a, b] =
        Layout::vertical([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(area);
    let p1 = Plot {
        title: match swing {
            Some(s) => format!("torque, swing {s}"),
            None => "torque".into(),
        },
        short_titles: vec!["torque".into()],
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
        short_titles: vec![],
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

/// The hit table: swing, x, p, Jerk, τ_ratio, cost, ball speed; `*` marks the lowest cost.
pub fn hit_table(frame: &mut Frame, area: Rect, app: &App) {
    let h = &app.hitter;
    let t = &app.theme;
    let best = h.best().map(|b| b.swing);
    let header = Row::new(
        [
            "#", "x [m]", "p [m]", "Jerk", "τ_ratio", "cost H", "ball m/s",
        ]
        .map(|s| t.tx(s).into_owned()),
    )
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
        Constraint::Length(5),
        Constraint::Length(7),
        Constraint::Length(7),
        Constraint::Length(9),
        Constraint::Length(7),
        Constraint::Length(8),
        Constraint::Length(8),
    ];
    let mut title = " hits (* lowest H)".to_string();
    if let Some(f) = &h.fit {
        title.push_str(&format!("  p*={:.3} m", f.p_min_m));
    }
    if let Some(nx) = h.next_x_m {
        title.push_str(&format!("  next x={nx:.3}"));
    }
    if let Some(r) = &h.stop_reason {
        title.push_str(&format!("  stop: {r}"));
    }
    title.push(' ');
    let table = Table::new(rows, widths)
        .header(header)
        .column_spacing(1)
        .row_highlight_style(t.selected())
        .block(t.block(&title, Role::Accent));
    let mut state = TableState::default().with_selected(app.current_hit());
    frame.render_stateful_widget(table, area, &mut state);
}
