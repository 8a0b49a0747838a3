//! The pitcher view: torque, motor speed and power against their limits (the paper's Fig. 4–5),
//! the joint angles; after a throw the measured traces over the planned ones with the tracking
//! error; the arm at k·t_r/7 with the ball path (Fig. 6) and the ball's flight with ground,
//! release and landing marks (Fig. 7); the margins of the plan and of the measured motion, with
//! measured against predicted release and distance; the optimiser's iterations, one run (a
//! start, a continuation step, a repair) at a time. While a solve runs, its progress (run,
//! iteration, distance, KKT error, elapsed time) is on the default tab too. Wide: every panel
//! at once, three columns of three ([`READABLE_ROWS`] rows or more each plot); compact (or a
//! panel key pressed in the wide layout): one panel behind a tab bar.
//!
//! Reads: `app.pitcher` (the engine's solution, iterations and throw, and the series derived
//! in `view`), `app.selected_iteration`, `app.tab`, `app.now`, `app.review` (the empty states).

use crate::session::pitcher::Tracking;
use crate::tui::app::{App, PITCHER_TABS};
use crate::tui::keys::{display_name, unit_of};
use crate::tui::theme::{Glyph, Role, Theme};
use crate::tui::widgets::plot::{self, Axis, Label, Plot, Series, fmt_num};
use crate::tui::widgets::{tab_bar, wrap_words};
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Modifier;
use ratatui::symbols::Marker;
use ratatui::text::Line;
use ratatui::widgets::{LineGauge, Paragraph, Row, Table, TableState};

/// Rows from which a plot reads: its border, its legend, four rows of graph or more and the
/// two rows of its x axis (`plot::render` shows the legend from 9 rows).
pub const READABLE_ROWS: u16 = 9;

/// Rows of the iteration table in the wide layout at least: its border, the header and four
/// iterations.
const TABLE_ROWS: u16 = 7;

pub fn render(frame: &mut Frame, area: Rect, app: &App) {
    if area.width == 0 || area.height == 0 {
        return;
    }
    let p = &app.pitcher;
    if super::all_panels(frame.area(), app, 1) {
        all_at_once(frame, area, app);
        return;
    }
    let tab = app.tab[1].min(PITCHER_TABS.len() - 1);
    let note = super::alone_note(frame.area(), app, 1);
    let rest = tab_bar(frame, area, &PITCHER_TABS, tab, &note, &app.theme);
    match tab {
        0 => {
            // the default tab shows the solve's progress while it runs
            if (p.solving || p.solution.is_none()) && rest.height >= 8 {
                let [a, b] =
                    Layout::vertical([Constraint::Length(4), Constraint::Min(0)]).areas(rest);
                progress_box(frame, a, app);
                limited(frame, b, app, Signal::Torque);
            } else {
                limited(frame, rest, app, Signal::Torque);
            }
        }
        1 => limited(frame, rest, app, Signal::MotorSpeed),
        2 => limited(frame, rest, app, Signal::Power),
        3 => angles(frame, rest, app),
        4 => arm(frame, rest, app),
        5 => margins(frame, rest, app),
        _ => solver(frame, rest, app),
    }
}

/// The wide layout: every panel at once, in three columns of three. The signals against
/// their limits (torque, motor speed, power); the motion (joint angles, the arm at
/// k·t_r/7, the ball's flight); the solve (the margins, the distance per iteration, the
/// iteration table), under the solve's progress while a solve runs or before the first
/// solution. The margins take the rows their lines need, up to what leaves the distance
/// plot [`READABLE_ROWS`] and the table [`TABLE_ROWS`]; the two share the rest.
fn all_at_once(frame: &mut Frame, area: Rect, app: &App) {
    let [signals, motion, solve] = Layout::horizontal([Constraint::Ratio(1, 3); 3]).areas(area);
    let [a, b, c] = Layout::vertical([Constraint::Ratio(1, 3); 3]).areas(signals);
    limited(frame, a, app, Signal::Torque);
    limited(frame, b, app, Signal::MotorSpeed);
    limited(frame, c, app, Signal::Power);
    let [a, b, c] = Layout::vertical([Constraint::Ratio(1, 3); 3]).areas(motion);
    angles(frame, a, app);
    snapshots(frame, b, app);
    flight(frame, c, app);

    let p = &app.pitcher;
    let t = &app.theme;
    let w = solve.width.saturating_sub(2) as usize;
    let progress = (p.solving || p.solution.is_none()).then(|| {
        let (title, lines, role) = progress_text(app);
        let lines: Vec<String> = lines.iter().flat_map(|l| wrap_words(&t.tx(l), w)).collect();
        (title, lines, role)
    });
    let progress_h = progress.as_ref().map_or(0, |q| q.1.len() as u16 + 2);
    let free = solve
        .height
        .saturating_sub(progress_h + READABLE_ROWS + TABLE_ROWS);
    let margins_h = margins_rows(app, w, free);
    let rest = solve.height.saturating_sub(progress_h + margins_h);
    let distance_h = (rest / 2).max(READABLE_ROWS).min(rest);
    let [progress_a, margins_a, distance_a, table_a] = Layout::vertical([
        Constraint::Length(progress_h),
        Constraint::Length(margins_h),
        Constraint::Length(distance_h),
        Constraint::Min(0),
    ])
    .areas(solve);
    if let Some((title, lines, role)) = progress {
        let text: Vec<Line> = lines.into_iter().map(Line::raw).collect();
        frame.render_widget(Paragraph::new(text).block(t.block(title, role)), progress_a);
    }
    margins_in(frame, margins_a, app, true);
    distance_plot(frame, distance_a, app);
    iteration_table(frame, table_a, app);
}

/// The rows the margins panel needs at inner width `w`, up to `free`: what [`margins_in`]
/// draws there, the tracking errors kept before the gauges.
fn margins_rows(app: &App, w: usize, free: u16) -> u16 {
    for tracking in [true, false] {
        let lines = margin_lines(app, w, tracking);
        let gauges = lines.iter().filter(|l| l.2.is_some()).count();
        for n in [lines.len() + gauges, lines.len()] {
            let rows = u16::try_from(n + 2).unwrap_or(u16::MAX);
            if rows <= free {
                return rows;
            }
        }
    }
    free
}

fn secs(s: f64) -> String {
    format!("{s:.1} s")
}

/// The solve's progress: run, iteration, distance, KKT error, elapsed time; each line cut to
/// the box.
pub fn progress_box(frame: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    let (title, lines, role) = progress_text(app);
    let w = area.width.saturating_sub(2) as usize;
    let text: Vec<Line> = lines
        .iter()
        .map(|l| Line::raw(crate::tui::widgets::cut(&t.tx(l), w, t)))
        .collect();
    frame.render_widget(Paragraph::new(text).block(t.block(title, role)), area);
}

/// The progress box's title, lines and role: the running solve's run, iteration, distance,
/// KKT error and elapsed time; in review the state at the step; else how to get a solution.
fn progress_text(app: &App) -> (&'static str, Vec<String>, Role) {
    let p = &app.pitcher;
    if p.solving {
        let mode = if p.exact { "exact" } else { "Lp" };
        let mut l1 = format!("solving ({mode})");
        let mut l2 = String::new();
        if let Some(last) = p.progress.last() {
            l1.push_str(&format!(
                ": run {}, iteration {}",
                p.runs.len().max(1),
                last.iteration
            ));
            if p.runs.len() > 1 {
                l1.push_str(&format!(" ({} in all)", p.iterations_total()));
            }
            l2 = format!(
                "D {:.3} m  KKT error {:.1e}  violation {:.1e}  step {:.1e}",
                last.distance_m, last.kkt_error, last.constraint_violation, last.step_size
            );
        } else {
            l1.push_str(": starting");
        }
        if let Some(e) = app.elapsed_s() {
            l1.push_str(&format!("  {}", secs(e)));
        }
        (" solver running (x stops) ", vec![l1, l2], Role::Warn)
    } else if app.review.is_some() {
        review_state(app)
    } else {
        (
            " no solution yet ",
            vec![
                "s solves (off the UI thread), i one iteration, g simulates the start".into(),
                "t throws the solution on the rig".into(),
            ],
            Role::Dim,
        )
    }
}

/// The empty-state panel in review: the state at the step shown, and the keys that step
/// (review is read-only: no solve, throw or simulation to offer).
fn review_state(app: &App) -> (&'static str, Vec<String>, Role) {
    let p = &app.pitcher;
    let keys = super::footer::key_label("Left/Right", &app.theme);
    match p.progress.last() {
        Some(last) => {
            let run = if p.runs.len() > 1 {
                format!(" of run {}", p.runs.len())
            } else {
                String::new()
            };
            (
                " no solution yet at this step ",
                vec![
                    format!(
                        "iterating: no solution yet at this step (iteration {}{run})",
                        last.iteration
                    ),
                    format!(
                        "D {:.3} m  KKT error {:.1e}  violation {:.1e}  step {:.1e}",
                        last.distance_m, last.kkt_error, last.constraint_violation, last.step_size
                    ),
                ],
                Role::Dim,
            )
        }
        None => (
            " no solution at this step ",
            vec![
                if p.profile.is_empty() {
                    "no pitcher profile at this step of the recording".into()
                } else {
                    "no iteration recorded up to this step".into()
                },
                format!("{keys} steps the recording, Home/End go to its first/last step"),
            ],
            Role::Dim,
        ),
    }
}

/// What a panel without a solution says: how to get one (live), or that the step has none.
fn no_solution(app: &App) -> &'static str {
    if app.review.is_some() {
        "no solution at this step"
    } else {
        "no solution yet: s solves"
    }
}

/// A pitcher signal drawn against its ± limit.
#[derive(Clone, Copy, Debug)]
pub enum Signal {
    /// Torque τ(t) against ±τ̄.
    Torque,
    /// Motor speed q̇m(t) against ±Q_max.
    MotorSpeed,
    /// Power τ·q̇m against ±P_max.
    Power,
}

/// ` tracking rms … max … unit` of a channel of the throw shown, if any.
fn tracking(app: &App, name: &str) -> String {
    app.pitcher
        .throw
        .as_ref()
        .and_then(|th| th.tracking.iter().find(|x| x.name == name))
        .map(|x| {
            format!(
                "  tracking rms {} max {} {}",
                fmt_num(x.rms),
                fmt_num(x.max_abs),
                x.unit
            )
        })
        .unwrap_or_default()
}

/// The tracking errors of several channels of the throw shown, each after its short name:
/// (`  tracking q1 rms … max …, q2 rms … max … rad`, `  tracking rms q1 …, q2 … rad`), the
/// unit once at the end when they share it; empty without a throw.
fn tracking_named(app: &App, channels: &[(&str, &str)]) -> (String, String) {
    let Some(th) = &app.pitcher.throw else {
        return Default::default();
    };
    let found: Vec<(&str, &Tracking)> = channels
        .iter()
        .filter_map(|(short, name)| {
            th.tracking
                .iter()
                .find(|x| x.name == *name)
                .map(|x| (*short, x))
        })
        .collect();
    let Some((_, first)) = found.first() else {
        return Default::default();
    };
    let one_unit = found.iter().all(|(_, x)| x.unit == first.unit);
    let unit = |x: &Tracking| {
        if one_unit {
            String::new()
        } else {
            format!(" {}", x.unit)
        }
    };
    let end = if one_unit {
        format!(" {}", first.unit)
    } else {
        String::new()
    };
    let long: Vec<String> = found
        .iter()
        .map(|(n, x)| {
            format!(
                "{n} rms {} max {}{}",
                fmt_num(x.rms),
                fmt_num(x.max_abs),
                unit(x)
            )
        })
        .collect();
    let short: Vec<String> = found
        .iter()
        .map(|(n, x)| format!("{n} {}{}", fmt_num(x.rms), unit(x)))
        .collect();
    (
        format!("  tracking {}{end}", long.join(", ")),
        format!("  tracking rms {}{end}", short.join(", ")),
    )
}

/// Draws one [`Signal`] of the current solution with its limit lines (and the measured trace
/// of the throw that executed it).
pub fn limited(frame: &mut Frame, area: Rect, app: &App, which: Signal) {
    let p = &app.pitcher;
    let d = &p.derived;
    let m = d.measured.as_ref();
    let (title, short, y_title, data, meas, limit, limit_name, track) = match which {
        Signal::Torque => (
            "motor torque τ(t)",
            "torque",
            "τ [N m]",
            &d.tau,
            m.map(|m| &m.tau),
            p.limits.tau_max_nm,
            "τ̄",
            "torque",
        ),
        Signal::MotorSpeed => (
            "motor speed q̇m(t)",
            "motor speed",
            "motor speed [rad/s]",
            &d.qm_dot,
            m.map(|m| &m.qm_dot),
            p.limits.qm_dot_max_rad_s,
            "Q_max",
            "motor speed",
        ),
        Signal::Power => (
            "power τ·q̇m(t)",
            "power",
            "P [W]",
            &d.power,
            m.map(|m| &m.power),
            p.limits.power_max_w,
            "P_max",
            "power",
        ),
    };
    // no solution yet: the limits over a unit time axis
    let t_bounds = if p.solution.is_some() {
        d.t_bounds
    } else {
        [0.0, 1.0]
    };
    let lim = (limit.is_finite() && limit > 0.0).then_some(limit);
    // the y range of what is drawn: the samples inside the time axis, and the limits
    let mut yb = plot::bounds_of(
        plot::y_within(data, t_bounds, true)
            .into_iter()
            .chain(meas.map_or(Vec::new(), |m| plot::y_within(m, t_bounds, false)))
            .chain(lim.into_iter().flat_map(|l| [l, -l])),
        0.08,
    );
    if data.is_empty() && lim.is_none() {
        yb = [-1.0, 1.0];
    }
    let mut series = Vec::new();
    let mut labels = Vec::new();
    if let Some(l) = lim {
        let unit = match which {
            Signal::Torque => "N m",
            Signal::MotorSpeed => "rad/s",
            Signal::Power => "W",
        };
        series.push(Series::hline(
            format!("±{limit_name} {} {unit}", fmt_num(l)),
            l,
            Role::Limit,
        ));
        series.push(Series::hline("", -l, Role::Limit).no_legend());
        labels.push(Label::new(
            t_bounds[0],
            l,
            format!("+{limit_name}"),
            Role::Limit,
        ));
        labels.push(Label::new(
            t_bounds[0],
            -l,
            format!("-{limit_name}"),
            Role::Limit,
        ));
    }
    // the measured trace under the planned one: where they agree the plan is drawn, where
    // they part the measured marks show
    if let Some(ms) = meas {
        series.push(Series::points("measured", ms, Role::Ball).marker(app.theme.measured_marker()));
    }
    let planned = if meas.is_some() { "planned" } else { short };
    series.push(Series::line(planned, data, Role::Signal));
    let track = if track.is_empty() {
        String::new()
    } else {
        tracking(app, track)
    };
    let plot = Plot {
        title: format!("{title}{track}"),
        short_titles: vec![
            format!("{short}{track}"),
            title.to_string(),
            short.to_string(),
        ],
        x: Axis::new("t [s]", t_bounds, 4),
        y: Axis::rounded(y_title, yb, 5),
        series,
        labels,
    };
    plot::render(frame, area, &plot, &app.theme);
}

/// The joint angles q1 (shoulder) and q2 (elbow), planned and (after a throw) measured.
pub fn angles(frame: &mut Frame, area: Rect, app: &App) {
    let p = &app.pitcher;
    let d = &p.derived;
    let m = d.measured.as_ref();
    // the y range of what is drawn: the samples inside the time axis
    let tb = d.t_bounds;
    let mut ys = plot::y_within(&d.q1, tb, true);
    ys.extend(plot::y_within(&d.q2, tb, true));
    if let Some(m) = m {
        ys.extend(plot::y_within(&m.q1, tb, false));
        ys.extend(plot::y_within(&m.q2, tb, false));
    }
    let yb = plot::bounds_of(ys, 0.08);
    let mut series = Vec::new();
    if let Some(m) = m {
        series.push(
            Series::points("q1 measured", &m.q1, Role::Ball).marker(app.theme.measured_marker()),
        );
        series
            .push(Series::points("q2 measured", &m.q2, Role::Bat).marker(app.theme.point_marker()));
    }
    series.push(Series::line("q1 shoulder", &d.q1, Role::Signal));
    series.push(Series::line("q2 elbow", &d.q2, Role::Signal2));
    let (track, track_short) = tracking_named(
        app,
        &[("q1", "shoulder angle q1"), ("q2", "elbow angle q2")],
    );
    let plot = Plot {
        title: format!("joint angles q1, q2{track}"),
        short_titles: vec![
            format!("joint angles{track}"),
            format!("joint angles{track_short}"),
            format!("angles{track_short}"),
            "joint angles q1, q2".into(),
            "angles".into(),
        ],
        x: Axis::new("t [s]", d.t_bounds, 4),
        y: Axis::rounded("q [rad]", yb, 5),
        series,
        labels: vec![],
    };
    plot::render(frame, area, &plot, &app.theme);
}

/// Bounds with equal metres per dot in x and y for a plot of `area` (a cell is about twice as
/// tall as wide): the short side is extended (y upwards from its bottom, x about the centre).
fn equal_aspect(xb: [f64; 2], yb: [f64; 2], area: Rect) -> ([f64; 2], [f64; 2]) {
    // the plot's inner graph: borders, tick labels and the axis rows
    let w = f64::from(area.width.saturating_sub(10).max(1));
    let h = f64::from(area.height.saturating_sub(5).max(1));
    let sx = (xb[1] - xb[0]) / w;
    let sy = (yb[1] - yb[0]) / h;
    if sy < 2.0 * sx {
        (xb, [yb[0], yb[0] + 2.0 * sx * h])
    } else {
        let half = sy / 2.0 * w / 2.0;
        let mid = (xb[0] + xb[1]) / 2.0;
        ([mid - half, mid + half], yb)
    }
}

/// Arm snapshots (Fig. 6) and the ball's flight (Fig. 7), side by side when there is room.
pub fn arm(frame: &mut Frame, area: Rect, app: &App) {
    if area.width >= 60 {
        let [a, b] = Layout::horizontal([Constraint::Percentage(45), Constraint::Percentage(55)])
            .areas(area);
        snapshots(frame, a, app);
        flight(frame, b, app);
    } else if area.height >= 16 {
        let [a, b] =
            Layout::vertical([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(area);
        snapshots(frame, a, app);
        flight(frame, b, app);
    } else {
        flight(frame, area, app);
    }
}

/// x-distance of one column of a plot in `area` spanning `xb`.
fn col_m(xb: [f64; 2], area: Rect) -> f64 {
    (xb[1] - xb[0]) / f64::from(area.width.saturating_sub(10).max(1))
}

/// The arm at 8 instants and the ball up to release (Fig. 6), with axes in metres.
pub fn snapshots(frame: &mut Frame, area: Rect, app: &App) {
    let p = &app.pitcher;
    let d = &p.derived;
    let title = match &p.solution {
        Some(s) => format!("arm at k·t_r/7, t_r={:.3} s", s.t_r_s),
        None => format!("arm ({})", no_solution(app)),
    };
    let xs = d.snapshots.iter().flat_map(|s| s.iter().map(|p| p.0));
    let ys = d.snapshots.iter().flat_map(|s| s.iter().map(|p| p.1));
    let (xb, yb) = equal_aspect(
        plot::bounds_of(xs.chain(d.ball_path.iter().map(|p| p.0)), 0.08),
        plot::bounds_of(ys.chain(d.ball_path.iter().map(|p| p.1)), 0.08),
        area,
    );
    let n = d.snapshots.len();
    let mut series = vec![Series::points("ball path", &d.ball_path, Role::Ball)];
    for (k, s) in d.snapshots.iter().enumerate() {
        let role = if k + 1 == n {
            Role::Accent
        } else {
            Role::Signal
        };
        let name = if k == 0 { "arm" } else { "" };
        let mut s = Series::line(name, &s[..], role);
        if k > 0 {
            s.legend = false;
        }
        series.push(s);
    }
    // the release mark first: a snapshot number that would touch it moves or is left out
    let mut labels = Vec::new();
    if let Some((x, y)) = d.release {
        series.push(
            Series::vline("", x, Role::Target)
                .marker(app.theme.vline_marker())
                .no_legend(),
        );
        labels.push(Label::new(x + col_m(xb, area), y, "release", Role::Target));
    }
    labels.extend(
        d.snapshots
            .iter()
            .enumerate()
            .map(|(k, s)| Label::new(s[2].0, s[2].1, k.to_string(), Role::Dim)),
    );
    let plot = Plot {
        title,
        short_titles: vec!["arm".into()],
        x: Axis::new("x [m]", xb, 3),
        y: Axis::new("y [m]", yb, 3),
        series,
        labels,
    };
    plot::render(frame, area, &plot, &app.theme);
}

/// The ball's path and its ballistic flight to the ground (Fig. 7): ground line, shoulder,
/// release and landing marked, axes in metres.
pub fn flight(frame: &mut Frame, area: Rect, app: &App) {
    let p = &app.pitcher;
    let d = &p.derived;
    let title = match (&p.solution, &p.throw) {
        (Some(s), Some(th)) => format!(
            "ball: D={:.2} m planned, {} measured",
            s.distance_m,
            th.distance_m
                .map_or("not".to_string(), |m| format!("{m:.2} m"))
        ),
        (Some(s), None) => format!(
            "ball: D={:.2} m  v={:.2} m/s at {:.1}°",
            s.distance_m, s.release_speed_mps, s.release_angle_deg
        ),
        _ => "ball flight (no solution yet)".to_string(),
    };
    let short = match &p.solution {
        Some(s) => format!("ball: D={:.2} m", s.distance_m),
        None => "ball".to_string(),
    };
    let (xb, yb) = equal_aspect(d.scene_x, d.scene_y, area);
    let origin: &[(f64, f64)] = &[(0.0, 0.0)];
    let release: Vec<(f64, f64)> = d.release.into_iter().collect();
    let mut series = vec![
        Series::hline("ground", 0.0, Role::Dim),
        Series::line("ball", &d.ball_path, Role::Ball).no_legend(),
        Series::line("ball", &d.flight, Role::Ball),
        Series::points("shoulder", origin, Role::Accent)
            .marker(Marker::Custom('o'))
            .no_legend(),
    ];
    let step = col_m(xb, area);
    // to the left of its mark: the shoulder sits at the right end of a throw towards −x
    let mut labels = vec![Label::new(
        -(("shoulder".len() + 1) as f64) * step,
        0.0,
        "shoulder",
        Role::Dim,
    )];
    // the release angle and the distance above the path, not over it
    if let (Some((x, y)), Some(s)) = (d.release, &p.solution) {
        labels.push(
            Label::new(
                x + step,
                y + (yb[1] - yb[0]) * 0.08,
                format!("release {:.1}°", s.release_angle_deg),
                Role::Target,
            )
            .clear_of_data(),
        );
    }
    let landing: Vec<(f64, f64)> = d.landing_x_m.into_iter().map(|x| (x, 0.0)).collect();
    if let (Some(x), Some(s)) = (d.landing_x_m, &p.solution) {
        labels.push(
            Label::new(
                x,
                (yb[1] - yb[0]) * 0.12,
                format!("D {:.2} m", s.distance_m),
                Role::Ball,
            )
            .clear_of_data(),
        );
    }
    series.push(
        Series::points("release", &release, Role::Target)
            .marker(Marker::Custom('*'))
            .no_legend(),
    );
    if !landing.is_empty() {
        series.push(Series::points("landing", &landing, Role::Ball).marker(Marker::Custom('x')));
    }
    let plot = Plot {
        title,
        short_titles: vec![short, "ball".into()],
        x: Axis::new("x [m]", xb, 4),
        y: Axis::new("y [m]", yb, 3),
        series,
        labels,
    };
    plot::render(frame, area, &plot, &app.theme);
}

/// The margins panel's text lines for a width: the throw's measured against predicted values
/// and (with `tracking`) its tracking errors, then each limit's margin (plan, and measured
/// after a throw).
pub fn margin_lines(app: &App, width: usize, tracking: bool) -> Vec<(String, Role, Option<f64>)> {
    let p = &app.pitcher;
    let t = &app.theme;
    let mut out: Vec<(String, Role, Option<f64>)> = Vec::new();
    let mut push = |s: String, role: Role, gauge: Option<f64>| {
        let parts = wrap_words(&t.tx(&s), width.max(8));
        let n = parts.len();
        for (i, part) in parts.into_iter().enumerate() {
            out.push((part, role, if i + 1 == n { gauge } else { None }));
        }
    };
    let Some(sol) = &p.solution else {
        push(no_solution(app).into(), Role::Dim, None);
        return out;
    };
    if p.solve_running() {
        let at = if app.review.is_some() {
            " at this step"
        } else {
            ""
        };
        push(
            format!(
                "a solve runs{at}: the margins of the solution before it (D {:.3} m)",
                sol.distance_m
            ),
            Role::Warn,
            None,
        );
    }
    if let Some(th) = &p.throw {
        let dist = match th.distance_m {
            Some(m) => format!(
                "{m:.3} m measured, {:.3} m predicted ({:+.3} m)",
                th.planned.distance_m,
                m - th.planned.distance_m
            ),
            None => format!("not measured, {:.3} m predicted", th.planned.distance_m),
        };
        push(
            format!("throw {} on {}: distance {dist}", th.throw, th.rig_name),
            Role::Accent,
            None,
        );
        let rel = match th.release_time_s {
            Some(r) => format!(
                "release at {r:.4} s measured, {:.4} s predicted ({:+.4} s)",
                th.planned.t_r_s,
                r - th.planned.t_r_s
            ),
            None => format!("not released (predicted at {:.4} s)", th.planned.t_r_s),
        };
        push(rel, Role::Accent, None);
    }
    if let Some(th) = p.throw.as_ref().filter(|_| tracking) {
        let track: Vec<String> = th
            .tracking
            .iter()
            .map(|x| {
                format!(
                    "{} rms {} max {} {}",
                    x.name,
                    fmt_num(x.rms),
                    fmt_num(x.max_abs),
                    x.unit
                )
            })
            .collect();
        push(
            format!("tracking error: {}", track.join("; ")),
            Role::Dim,
            None,
        );
    }
    for m in &sol.margins {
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
        let unit = unit_of(&m.name);
        push(
            format!(
                "{} [{unit}]: peak {} of {}, margin {} at t={:.3} s",
                display_name(&m.name),
                fmt_num(m.peak),
                fmt_num(m.limit),
                fmt_num(m.margin),
                m.worst_time_s
            ),
            role,
            Some(ratio),
        );
        if let Some(th) = &p.throw
            && let Some(mm) = th.margins.iter().find(|x| x.name == m.name)
        {
            let role = if mm.margin < 0.0 {
                Role::Error
            } else {
                Role::Dim
            };
            push(
                // against the limit in force at the throw, which a later `set` may have made
                // another than the plan's
                format!(
                    "  measured: peak {} of {}, margin {} at t={:.3} s",
                    fmt_num(mm.peak),
                    fmt_num(mm.limit),
                    fmt_num(mm.margin),
                    mm.worst_time_s
                ),
                role,
                None,
            );
        }
    }
    out
}

/// Each limit's smallest margin, when it occurs, and a gauge of peak / limit.
pub fn margins(frame: &mut Frame, area: Rect, app: &App) {
    margins_in(frame, area, app, false);
}

/// The margins panel; `in_grid`: one panel of the wide layout, whose last line, when lines
/// do not fit, names the key that shows the panel alone. Lines that do not fit: first the
/// throw's tracking errors go (each plot's title has its own), then the last lines, for
/// `… N more lines`.
fn margins_in(frame: &mut Frame, area: Rect, app: &App, in_grid: bool) {
    let t = &app.theme;
    let block = t.block(" margins (limit − peak) ", Role::Accent);
    let inner = block.inner(area);
    frame.render_widget(block, area);
    let w = inner.width as usize;
    let room = inner.height as usize;
    let mut lines = margin_lines(app, w, true);
    if lines.len() > room {
        lines = margin_lines(app, w, false);
    }
    if lines.len() > room && room > 0 {
        let hidden = lines.len() + 1 - room;
        lines.truncate(room - 1);
        let ell = t.glyph(Glyph::Ellipsis);
        let key = PITCHER_TABS
            .iter()
            .position(|n| *n == "Margins")
            .unwrap_or(5)
            + 1;
        let more = if in_grid {
            format!("{ell} {hidden} more lines: {key} shows them all")
        } else {
            format!("{ell} {hidden} more lines")
        };
        lines.push((crate::tui::widgets::cut(&more, w, t), Role::Dim, None));
    }
    let gauges = lines.iter().filter(|l| l.2.is_some()).count();
    let with_gauges = inner.height as usize >= lines.len() + gauges;
    let mut y = inner.y;
    for (text, role, gauge) in lines {
        if y >= inner.y + inner.height {
            break;
        }
        let row = Rect {
            x: inner.x,
            y,
            width: inner.width,
            height: 1,
        };
        frame.render_widget(Paragraph::new(Line::styled(text, t.style(role))), row);
        y += 1;
        if let (Some(ratio), true) = (gauge, with_gauges) {
            if y >= inner.y + inner.height {
                break;
            }
            gauge_row(frame, Rect { y, ..row }, ratio, role, t);
            y += 1;
        }
    }
}

fn gauge_row(frame: &mut Frame, row: Rect, ratio: f64, role: Role, t: &Theme) {
    let g = LineGauge::default()
        .ratio(ratio)
        .label(format!("{:>5.1}% of the limit", ratio * 100.0))
        .filled_symbol(t.glyph(Glyph::Full))
        .unfilled_symbol(t.glyph(Glyph::Empty))
        .filled_style(t.style(role))
        .unfilled_style(t.style(Role::Dim));
    frame.render_widget(g, row);
}

/// The optimiser's iterations: distance per iteration and the table, one run at a time (the
/// run of the selected iteration, the newest by default).
pub fn solver(frame: &mut Frame, area: Rect, app: &App) {
    let p = &app.pitcher;
    // With room, the distance per iteration above the table.
    let area = if area.height >= 16 && p.derived.distance_series.len() >= 2 {
        let [top, rest] =
            Layout::vertical([Constraint::Percentage(45), Constraint::Min(6)]).areas(area);
        distance_plot(frame, top, app);
        rest
    } else {
        area
    };
    iteration_table(frame, area, app);
}

/// `, run k of n` when a solve has several runs, the run shown.
fn run_name(app: &App) -> String {
    let p = &app.pitcher;
    match p.derived.run_shown {
        Some((k, _)) if p.runs.len() > 1 => format!(", run {k} of {}", p.runs.len()),
        _ => String::new(),
    }
}

/// The distance per iteration of the run shown (empty before two iterations).
pub fn distance_plot(frame: &mut Frame, area: Rect, app: &App) {
    let d = &app.pitcher.derived.distance_series;
    let xb = plot::bounds_of(d.iter().map(|q| q.0), 0.0);
    let yb = plot::bounds_of(d.iter().map(|q| q.1), 0.08);
    let run_name = run_name(app);
    let plot = Plot {
        title: format!("distance per iteration{run_name}"),
        short_titles: vec!["distance per iteration".into(), "D".into()],
        x: Axis::ints("iteration", xb, 4),
        y: Axis::rounded("D [m]", yb, 3),
        series: vec![Series::line("D", d, Role::Ball)],
        labels: vec![],
    };
    plot::render(frame, area, &plot, &app.theme);
}

/// The iterations of the run shown: D, KKT error, violation, step, μ (the last two go when
/// narrow), the selected one highlighted.
pub fn iteration_table(frame: &mut Frame, area: Rect, app: &App) {
    let p = &app.pitcher;
    let t = &app.theme;
    let shown = p.derived.run_shown;
    let run_name = run_name(app);
    let title = if p.solving {
        format!(" solver: running{run_name} (x stops) ")
    } else {
        format!(
            " solver: {}{run_name} ",
            if p.status.is_empty() {
                "idle"
            } else {
                &p.status
            }
        )
    };
    // narrow: the step and μ columns go first
    let all = area.width >= 58;
    let names: &[&str] = if all {
        &["iter", "D [m]", "KKT error", "violation", "step", "μ"]
    } else {
        &["iter", "D [m]", "KKT", "violation"]
    };
    let header = Row::new(names.iter().map(|s| t.tx(s).into_owned()))
        .style(t.style(Role::Accent).add_modifier(Modifier::BOLD));
    let (first, end) = shown.map_or((0, 0), |(_, r)| (r.first, r.end));
    let e = |v: f64| {
        if v.is_finite() {
            format!("{v:.1e}")
        } else {
            "-".to_string()
        }
    };
    let rows: Vec<Row> = p.progress[first..end.min(p.progress.len())]
        .iter()
        .map(|r| {
            let mut c = vec![
                format!("{}", r.iteration),
                format!("{:.4}", r.distance_m),
                e(r.kkt_error),
                e(r.constraint_violation),
            ];
            if all {
                c.push(e(r.step_size));
                c.push(e(r.mu));
            }
            Row::new(c)
        })
        .collect();
    let sel = if end > first {
        Some(
            app.selected_iteration
                .unwrap_or(p.progress.len().saturating_sub(1))
                .clamp(first, end - 1)
                - first,
        )
    } else {
        None
    };
    let widths: &[Constraint] = if all {
        &[
            Constraint::Length(5),
            Constraint::Length(9),
            Constraint::Length(9),
            Constraint::Length(9),
            Constraint::Length(8),
            Constraint::Length(7),
        ]
    } else {
        &[
            Constraint::Length(5),
            Constraint::Length(8),
            Constraint::Length(8),
            Constraint::Length(9),
        ]
    };
    let table = Table::new(rows, widths.to_vec())
        .header(header)
        .row_highlight_style(t.selected())
        .block(t.block(&title, if p.solving { Role::Warn } else { Role::Accent }));
    let mut state = TableState::default().with_selected(sel);
    frame.render_stateful_widget(table, area, &mut state);
}
