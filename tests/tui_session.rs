//! The console's views drawn with ratatui's `TestBackend` from scripted engine sessions (the
//! same `Live` shell the terminal uses, fed the keys and `:` lines an operator would type),
//! at 80×24 and 160×48; tiny sizes; and review mode's round trip: a recorded session reviewed
//! at its last step draws the same views as the live console at the end of the session.

use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyEventState, KeyModifiers};
use ratatui::{Terminal, backend::TestBackend};
use std::path::Path;
use swinglab::session::Engine;
use swinglab::session::files::fs_loader;
use swinglab::session::recording::{SessionRecorder, Target};
use swinglab::tui::app::{App, Screen};
use swinglab::tui::live::Live;
use swinglab::tui::runtime::{Msg, Shell, handle};
use swinglab::tui::theme::Theme;
use swinglab::tui::widgets::plot::fmt_num;
use swinglab::tui::{draw, review};

mod tui_support;
use tui_support::assert_every_pitcher_panel;

fn render(app: &App, w: u16, h: u16) -> String {
    let mut t = Terminal::new(TestBackend::new(w, h)).expect("test backend");
    t.draw(|f| draw(f, app)).expect("draw");
    let buf = t.backend().buffer();
    let mut s = String::new();
    for y in 0..h {
        for x in 0..w {
            s.push_str(buf[(x, y)].symbol());
        }
        s.push('\n');
    }
    s
}

fn key(c: char) -> Msg {
    Msg::Key(KeyEvent {
        code: KeyCode::Char(c),
        modifiers: KeyModifiers::NONE,
        kind: KeyEventKind::Press,
        state: KeyEventState::NONE,
    })
}

fn code(k: KeyCode) -> Msg {
    Msg::Key(KeyEvent {
        code: k,
        modifiers: KeyModifiers::NONE,
        kind: KeyEventKind::Press,
        state: KeyEventState::NONE,
    })
}

/// Lets the work a key started finish (the rig's swings, a solve), as the event loop would
/// by polling on the waker, then copies the engine's state into the view.
fn settle(app: &mut App, live: &mut Live) {
    let _ = live.engine.wait();
    live.sync(app);
}

/// A key, then whatever it started runs to its end.
fn press(msg: Msg, app: &mut App, live: &mut Live) {
    handle(msg, app, live).expect("key");
    settle(app, live);
}

/// Types `:LINE⏎` on the command line (and lets what it started finish).
fn type_line(app: &mut App, live: &mut Live, line: &str) {
    handle(key(':'), app, live).expect("key");
    for c in line.chars() {
        handle(key(c), app, live).expect("key");
    }
    handle(code(KeyCode::Enter), app, live).expect("key");
    let m = app.message.take();
    settle(app, live);
    if m.is_some() {
        app.message = m;
    }
}

fn session(record: Option<&Path>) -> (Live, App) {
    let mut engine = Engine::new(fs_loader());
    let handle = record.map(|p| {
        let (rec, h) = SessionRecorder::new(Target::File(p.to_path_buf()));
        engine.subscribe(Box::new(rec));
        h
    });
    (
        Live::new(engine, handle, None),
        App::new(Theme::monochrome()),
    )
}

/// The hitter: wood rod, seed 7, five swings by key.
fn hitter_session(record: Option<&Path>) -> (Live, App) {
    let (mut live, mut app) = session(record);
    type_line(&mut app, &mut live, "profile bats/wood-rod");
    type_line(&mut app, &mut live, "seed 7");
    for _ in 0..5 {
        press(key('s'), &mut app, &mut live);
    }
    (live, app)
}

/// The pitcher: three optimiser iterations on the worker thread, waited for as the event loop
/// would (the waker is replaced by an explicit wait).
fn pitcher_session(record: Option<&Path>) -> (Live, App) {
    let (mut live, mut app) = session(record);
    type_line(&mut app, &mut live, "profile pitchers/dlr-pitcher");
    type_line(&mut app, &mut live, "step 3");
    let _ = live.engine.wait();
    live.sync(&mut app);
    (live, app)
}

fn assert_has(screen: &str, what: &[&str]) {
    for w in what {
        assert!(screen.contains(w), "missing `{w}` in\n{screen}");
    }
}

#[test]
fn hitter_views_80x24_and_160x48() {
    let (live, mut app) = hitter_session(None);
    let h = live.engine.hitter().expect("hitter state");
    assert_eq!(h.hits.len(), 5);
    assert_eq!(app.screen, Screen::Hitter);
    assert_eq!(app.hitter.hits.len(), 5);
    assert_eq!(app.hitter.seed, 7);

    // 80×24: the cost panel with the hit table under it
    let s = render(&app, 80, 24);
    assert_has(
        &s,
        &[
            "swings 5", "seed 7", "cost H", "x [m]", "fit", "hits", "next",
        ],
    );
    assert_has(&s, &["τ_ratio", "ball m/s", "Jerk"]);
    // the swing numbers on the plot and in the table
    let plot_rows: String = s.lines().skip(3).take(12).collect::<Vec<_>>().join("\n");
    for n in ["1", "2", "3", "4", "5"] {
        assert!(
            plot_rows.contains(n),
            "swing {n} not labelled on the plot:\n{plot_rows}"
        );
    }
    // the newest hit's x in the table, as the engine has it
    let last = h.hits.last().expect("a hit");
    assert!(s.contains(&format!("{:.4}", last.x_m)), "{s}");
    // the fit's minimum marked
    let fit = h.fit.expect("a fit after five hits");
    assert!(s.contains(&format!("min x={:.3}", fit.x_min_m)), "{s}");

    // tab 2: spectrum with the modes and the cut-off
    handle_key(&mut app, '2');
    let s = render(&app, 80, 24);
    assert_has(
        &s,
        &[
            "torque spectrum, swing 5",
            "f [Hz]",
            "f1",
            "f2",
            "cut-off",
            "log P",
            "1e",
        ],
    );
    // tab 3: the signals
    handle_key(&mut app, '3');
    let s = render(&app, 80, 24);
    assert_has(&s, &["torque, swing 5", "joint angle", "t [s]"]);
    // tab 4: the full table: all five swings
    handle_key(&mut app, '4');
    let s = render(&app, 80, 24);
    for r in &h.hits {
        assert!(
            s.contains(&format!("{:.4}", r.p_m)),
            "p of swing {} missing:\n{s}",
            r.swing
        );
    }

    // 160×48: every panel at once
    let s = render(&app, 160, 48);
    assert_has(
        &s,
        &[
            "cost H",
            "x [m]",
            "torque spectrum",
            "f [Hz]",
            "cut-off",
            "torque, swing 5",
            "joint angle",
        ],
    );
    assert_has(
        &s,
        &["τ_ratio", "ball m/s", &format!("p*={:.3} m", fit.p_min_m)],
    );
}

fn handle_key(app: &mut App, c: char) {
    let reqs = app.on_key(match key(c) {
        Msg::Key(k) => k,
        _ => unreachable!(),
    });
    assert!(reqs.is_empty(), "tab keys send nothing: {reqs:?}");
}

#[test]
fn selecting_a_hit_shows_its_signals() {
    let (mut live, mut app) = hitter_session(None);
    handle(code(KeyCode::Up), &mut app, &mut live).expect("key");
    handle(code(KeyCode::Up), &mut app, &mut live).expect("key");
    assert_eq!(app.current_hit(), Some(2));
    handle_key(&mut app, '2');
    let s = render(&app, 80, 24);
    assert!(s.contains("torque spectrum, swing 3"), "{s}");
}

#[test]
fn the_spectrum_shows_the_cut_off_its_hit_was_computed_with() {
    let (mut live, mut app) = hitter_session(None);
    let before = app.hitter.cutoff_hz;
    assert!(before > 0.0 && (before - 30.0).abs() > 0.1, "{before}");
    type_line(&mut app, &mut live, "set cutoff 30");
    handle_key(&mut app, '2');
    let s = render(&app, 80, 24);
    let was = format!("cut-off {} Hz (now 30.0)", fmt_num(before));
    assert!(s.contains(&was), "{was}:\n{s}");
    // a hit taken after the change is shown with the new one
    press(key('s'), &mut app, &mut live);
    let s = render(&app, 80, 24);
    assert!(s.contains("cut-off 30.0 Hz") && !s.contains("(now"), "{s}");
}

#[test]
fn bad_command_line_is_reported_not_fatal() {
    let (mut live, mut app) = hitter_session(None);
    type_line(&mut app, &mut live, "swing x");
    let msg = app.message.clone().expect("an error message");
    // SCRIPT:LINE:COLUMN as the script language reports it
    assert!(
        msg.1.starts_with("command line:1:7:") && msg.1.contains("`x`"),
        "{msg:?}"
    );
    // an unknown command: the console's own commands are listed with the script's
    type_line(&mut app, &mut live, "foo");
    let msg = app.message.clone().expect("an error message");
    assert!(
        msg.1.starts_with("command line:1:1: unknown command `foo`")
            && msg.1.ends_with("rig, expect, log, help, quit"),
        "{msg:?}"
    );
    type_line(&mut app, &mut live, "expect swings == 5");
    let msg = app.message.clone().expect("expect result");
    assert!(msg.1.contains("ok (actual 5)"), "{msg:?}");
    type_line(&mut app, &mut live, "expect swings >= 9");
    let msg = app.message.clone().expect("expect result");
    assert!(msg.1.contains("FAILED (actual 5)"), "{msg:?}");
    type_line(&mut app, &mut live, "profile bats/no-such-bat");
    let msg = app.message.clone().expect("an error message");
    assert!(msg.1.contains("no-such-bat"), "{msg:?}");
    // the session goes on
    press(key('s'), &mut app, &mut live);
    assert_eq!(app.hitter.hits.len(), 6);
}

#[test]
fn pitcher_views_80x24_and_160x48() {
    let (live, mut app) = pitcher_session(None);
    let p = live.engine.pitcher().expect("pitcher state");
    assert_eq!(app.screen, Screen::Pitcher);
    assert!(p.last.is_some(), "a solution after step 3");
    assert!(!app.pitcher.progress.is_empty());
    let qmax = p.limits.qm_dot_max_rad_s;

    let s = render(&app, 80, 24);
    assert_has(&s, &["motor torque τ(t)", "t [s]", "+τ̄", "-τ̄", "±τ̄ 180"]);
    handle_key(&mut app, '2');
    let s = render(&app, 80, 24);
    assert_has(
        &s,
        &[
            "motor speed q̇m(t)",
            "+Q_max",
            "-Q_max",
            &format!("±Q_max {qmax:.2}"),
        ],
    );
    handle_key(&mut app, '3');
    let s = render(&app, 80, 24);
    assert_has(&s, &["power τ·q̇m(t)", "+P_max", "-P_max", "±P_max 270"]);
    handle_key(&mut app, '4');
    let s = render(&app, 80, 24);
    assert_has(&s, &["joint angles q1, q2", "q [rad]", "q1 shoulder"]);
    handle_key(&mut app, '5');
    let s = render(&app, 80, 24);
    assert_has(
        &s,
        &[
            "arm at k·t_r/7",
            "release",
            "ball: D=",
            "shoulder",
            "x [m]",
            "y [m]",
        ],
    );
    // the landing is labelled with the distance (positive), not the x coordinate
    let d = p.last.as_ref().expect("solution").distance_m;
    assert!(s.contains(&format!("D {d:.2} m")), "{s}");
    handle_key(&mut app, '6');
    let s = render(&app, 80, 24);
    assert_has(
        &s,
        &[
            "margins",
            "motor speed [rad/s]",
            "power [W]",
            "torque [N m]",
            "%",
        ],
    );
    assert!(!s.contains("qm_dot"), "internal names are for `?`:\n{s}");
    handle_key(&mut app, '7');
    let s = render(&app, 80, 24);
    assert_has(&s, &["solver", "iter", "D [m]", "KKT error", "violation"]);
    let last = p.progress.last().expect("progress");
    assert!(s.contains(&format!("{:.4}", last.distance_m)), "{s}");

    let s = render(&app, 160, 48);
    assert_has(
        &s,
        &[
            "motor torque",
            "motor speed",
            "power τ·q̇m",
            "+Q_max",
            "-P_max",
            "+τ̄",
            "margins",
            "solver",
            "arm at",
            "ball: D=",
        ],
    );
}

#[test]
fn tiny_sizes_never_panic() {
    let (_l, mut app) = hitter_session(None);
    let (_p, papp) = pitcher_session(None);
    for w in 0..=12u16 {
        for h in 0..=6u16 {
            for screen in [Screen::Hitter, Screen::Picker] {
                app.screen = screen;
                render(&app, w, h);
            }
            render(&papp, w, h);
        }
    }
    // and the odd in-between sizes of the compact layout
    for (w, h) in [
        (20, 10),
        (40, 12),
        (79, 23),
        (119, 31),
        (120, 32),
        (30, 40),
        (200, 8),
    ] {
        render(&app, w, h);
        render(&papp, w, h);
    }
}

/// Compares two screens line by line, naming the first lines that differ.
fn assert_same_screen(a: &str, b: &str) {
    let (la, lb): (Vec<&str>, Vec<&str>) = (a.lines().collect(), b.lines().collect());
    assert_eq!(la.len(), lb.len(), "different heights");
    let diffs: Vec<String> = la
        .iter()
        .zip(&lb)
        .enumerate()
        .filter(|(_, (x, y))| x != y)
        .map(|(i, (x, y))| format!("line {i}:\n  {x}\n  {y}"))
        .collect();
    assert!(diffs.is_empty(), "screens differ:\n{}", diffs.join("\n"));
}

/// Body rows of a live screen: everything but the status line and the hint bar.
fn body(s: &str) -> String {
    let lines: Vec<&str> = s.lines().collect();
    lines[1..lines.len() - 1].join("\n")
}

/// Body rows of a review screen (one row taller: the timeline bar under the status line).
fn review_body(s: &str) -> String {
    let lines: Vec<&str> = s.lines().collect();
    lines[2..lines.len() - 1].join("\n")
}

#[test]
fn review_of_a_recording_draws_the_live_views() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("hitter.mcap");
    let (mut live, mut app) = hitter_session(Some(&path));
    app.message = None;
    let live_wide = render(&app, 160, 48);
    let live_small = render(&app, 80, 24);
    live.finish(&mut app.clone());

    let (rev, mut rapp) = review::review_app(&path, Theme::monochrome()).expect("review");
    rapp.message = None;
    let tl = rapp.review.clone().expect("timeline");
    assert_eq!(tl.steps, 5, "one step per hit");
    assert_eq!(tl.step, 4);
    assert_eq!(rapp.screen, Screen::Hitter);
    assert_same_screen(&review_body(&render(&rapp, 160, 49)), &body(&live_wide));
    assert_same_screen(&review_body(&render(&rapp, 80, 25)), &body(&live_small));

    // stepping back shows the session after hit 3
    let reqs = rapp.on_key(match code(KeyCode::Left) {
        Msg::Key(k) => k,
        _ => unreachable!(),
    });
    let mut rev = rev;
    for r in reqs {
        rev.request(r, &mut rapp);
    }
    assert_eq!(rapp.review.as_ref().map(|t| t.step), Some(3));
    assert_eq!(rapp.hitter.hits.len(), 4);
    let s = render(&rapp, 80, 24);
    assert!(s.contains("review step 4/5"), "{s}");
    let s = render(&rapp, 40, 12);
    assert!(s.contains("review step 4/5"), "{s}");
}

#[test]
fn review_of_a_pitcher_recording() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("pitcher.mcap");
    let (mut live, mut app) = pitcher_session(Some(&path));
    app.message = None;
    let live_s = render(&app, 160, 48);
    live.finish(&mut app.clone());
    let (_rev, mut rapp) = review::review_app(&path, Theme::monochrome()).expect("review");
    rapp.message = None;
    assert_eq!(rapp.screen, Screen::Pitcher);
    let p = &rapp.pitcher;
    assert_eq!(p.progress.len(), app.pitcher.progress.len());
    let (a, b) = (
        p.solution.as_ref().expect("solution"),
        app.pitcher.solution.as_ref().expect("solution"),
    );
    assert_eq!(a.distance_m, b.distance_m);
    let (ta, tb) = (&a.trajectory, &b.trajectory);
    assert_eq!(
        (
            &ta.t_s,
            &ta.tau,
            &ta.qm_dot,
            &ta.power,
            &ta.q1,
            &ta.q2,
            &ta.ball_x_m,
            &ta.ball_y_m
        ),
        (
            &tb.t_s,
            &tb.tau,
            &tb.qm_dot,
            &tb.power,
            &tb.q1,
            &tb.q2,
            &tb.ball_x_m,
            &tb.ball_y_m
        )
    );
    assert_eq!(a.margins, b.margins);
    let r = render(&rapp, 160, 49);
    assert_has(&r, &["+Q_max", "margins", "solver"]);
    // the whole screen, the solver panel included: how the solve ended (from `/event`) and
    // each iteration's KKT error and μ (`/pitcher/iterate`) are recorded
    assert_same_screen(&review_body(&r), &body(&live_s));
}

#[test]
fn review_rejects_a_file_that_is_not_mcap() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("junk.mcap");
    std::fs::write(&path, b"this is not an mcap file at all").expect("write");
    let e = review::review_app(&path, Theme::monochrome())
        .err()
        .expect("an error");
    let t = e.to_string();
    assert!(t.contains("junk.mcap") && t.contains("MCAP"), "{t}");
}

#[test]
fn review_reevaluates_costs_after_alpha_and_cost_form_change() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("alpha.mcap");
    let (mut live, mut app) = hitter_session(Some(&path));
    type_line(&mut app, &mut live, "set alpha 0.8");
    type_line(&mut app, &mut live, "set cost paper");
    press(key('s'), &mut app, &mut live);
    assert_eq!(app.hitter.hits.len(), 6);
    assert_eq!(app.hitter.cost_form, "paper");
    // the first hit's cost is now α·Jerk_n − τ_ratio with the new α
    let h = live.engine.hitter().expect("hitter");
    let first = &h.hits[0];
    let expected = 0.8 * first.jerk_normalised - first.tau_ratio;
    assert!((app.hitter.hits[0].cost - expected).abs() < 1e-12);
    app.message = None;
    let live_s = render(&app, 160, 48);
    assert!(live_s.contains("α·Jerk_n − τ_ratio  α=0.8 "), "{live_s}");
    live.finish(&mut app.clone());
    let (_r, mut rapp) = review::review_app(&path, Theme::monochrome()).expect("review");
    rapp.message = None;
    assert_eq!(rapp.hitter.hits, app.hitter.hits);
    assert_same_screen(&review_body(&render(&rapp, 160, 49)), &body(&live_s));
}

#[test]
fn limit_key_changes_the_limit_and_resolves() {
    let (mut live, mut app) = pitcher_session(None);
    let before = app.pitcher.solution.clone().expect("a solution");
    handle(key('l'), &mut app, &mut live).expect("key");
    assert_eq!(
        app.command.as_ref().map(|c| c.text.as_str()),
        Some("set qmax ")
    );
    for c in "5".chars() {
        handle(key(c), &mut app, &mut live).expect("key");
    }
    handle(code(KeyCode::Enter), &mut app, &mut live).expect("key");
    let _ = live.engine.wait();
    live.sync(&mut app);
    let p = live.engine.pitcher().expect("pitcher");
    assert_eq!(p.limits.qm_dot_max_rad_s, 5.0);
    assert_eq!(app.pitcher.limits.qm_dot_max_rad_s, 5.0);
    let after = app.pitcher.solution.as_ref().expect("a solution");
    assert_ne!(after.trajectory, before.trajectory, "re-solved");
    let s = render(&app, 80, 24);
    assert!(s.contains("±τ̄ 180"), "{s}");
    handle_key(&mut app, '2');
    let s = render(&app, 80, 24);
    assert!(s.contains("±Q_max 5.00"), "{s}");
    // the limits differ from the profile's: reopening it asks first
    assert!(app.pitcher.limits_changed);
    // a bad value stops before the solve
    handle(key('l'), &mut app, &mut live).expect("key");
    for c in "-1".chars() {
        handle(key(c), &mut app, &mut live).expect("key");
    }
    let iters = live.engine.pitcher().map(|p| p.iterations);
    handle(code(KeyCode::Enter), &mut app, &mut live).expect("key");
    let _ = live.engine.wait();
    assert!(
        matches!(app.message, Some((swinglab::tui::app::Level::Error, _))),
        "{:?}",
        app.message
    );
    assert_eq!(
        live.engine.pitcher().map(|p| p.iterations),
        iters,
        "no solve after a failed set"
    );
}

/// A limit changed on the command line without a solve: the status line says the solution is
/// for the old limits (its D and margins are not the answer for Q_max 8) until the next solve.
#[test]
fn a_solution_for_old_limits_says_so_until_the_next_solve() {
    let (mut live, mut app) = pitcher_session(None);
    let s = render(&app, 80, 24);
    assert!(!s.contains("old limits"), "{s}");
    type_line(&mut app, &mut live, "set qmax 8");
    let s = render(&app, 80, 24);
    assert!(
        s.lines().next().unwrap().contains("old limits: s solves"),
        "{s}"
    );
    type_line(&mut app, &mut live, "step 1");
    let s = render(&app, 80, 24);
    assert!(
        !s.contains("old limits"),
        "a step under the new limits: {s}"
    );
}

#[test]
fn review_export_key_writes_the_views_topic_as_csv() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("hitter.mcap");
    let (mut live, app) = hitter_session(Some(&path));
    let swings = app.hitter.hits.len();
    live.finish(&mut app.clone());

    let (mut rev, mut rapp) = review::review_app(&path, Theme::monochrome()).expect("review");
    let reqs = rapp.on_key(match key('E') {
        Msg::Key(k) => k,
        _ => unreachable!(),
    });
    assert_eq!(reqs.len(), 1, "E asks for an export: {reqs:?}");
    for r in reqs {
        rev.request(r, &mut rapp);
    }
    let csv_path = dir.path().join("hitter-hitter-hit.csv");
    let text = std::fs::read_to_string(&csv_path).expect("the CSV beside the recording");
    let mut lines = text.lines();
    let header = lines.next().expect("header");
    assert!(header.starts_with("log_time_ns,swing,x_m,p_m"), "{header}");
    assert_eq!(lines.count(), swings, "one row per recorded hit");
    assert!(render(&rapp, 80, 24).contains("exported /hitter/hit"));
    // a second E replaces nothing: the file stays, the message names it and the command
    std::fs::write(&csv_path, "kept\n").expect("write");
    let reqs = rapp.on_key(match key('E') {
        Msg::Key(k) => k,
        _ => unreachable!(),
    });
    for r in reqs {
        rev.request(r, &mut rapp);
    }
    assert_eq!(std::fs::read_to_string(&csv_path).expect("csv"), "kept\n");
    let msg = rapp
        .message
        .as_ref()
        .map(|m| m.1.clone())
        .unwrap_or_default();
    assert!(
        msg.contains("hitter-hitter-hit.csv exists and is kept") && msg.contains("--overwrite"),
        "{msg}"
    );
}

/// Polls the engine as the event loop does on its waker, until `done` or 60 s.
fn poll_until(app: &mut App, live: &mut Live, done: impl Fn(&App) -> bool) {
    let t0 = std::time::Instant::now();
    loop {
        live.poll(app);
        live.refresh(app);
        if done(app) || t0.elapsed().as_secs() > 60 {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

#[test]
fn pitcher_mid_solve_shows_its_progress_and_stops() {
    let (mut live, mut app) = session(None);
    type_line(&mut app, &mut live, "profile pitchers/dlr-pitcher");
    handle(key('s'), &mut app, &mut live).expect("key");
    poll_until(&mut app, &mut live, |a| {
        a.pitcher.progress.len() >= 15 || !a.pitcher.solving
    });
    assert!(app.pitcher.solving, "the solve still runs");
    let last = app.pitcher.progress.last().cloned().expect("iterations");
    for (w, h) in [(80, 24), (40, 12)] {
        let s = render(&app, w, h);
        let status = s.lines().next().unwrap_or("").to_string();
        assert!(status.contains("rig SIMULATED"), "{status}");
        assert!(
            status.contains(&format!("solving run 1 it {}", last.iteration)),
            "{status}"
        );
        if w == 80 {
            assert!(
                status.contains(&format!("D {:.3} m", last.distance_m)),
                "{status}"
            );
            // the default tab shows the progress too, with the KKT error
            assert_has(&s, &["solver running (x stops)", "KKT error", "iteration"]);
        }
    }
    // the solver tab: the same run's iterations as the status line says
    handle_key(&mut app, '7');
    let s = render(&app, 80, 24);
    assert_has(&s, &["solver: running", &format!("{:.4}", last.distance_m)]);
    // the stop key stops it
    handle(key('x'), &mut app, &mut live).expect("key");
    settle(&mut app, &mut live);
    assert!(!app.pitcher.solving);
    assert!(
        app.log
            .entries
            .iter()
            .any(|e| e.text.contains("> stop") || e.text.contains("cancelled")),
        "{:?}",
        app.log.entries
    );
}

#[test]
fn a_throw_overlays_measured_on_planned() {
    let (mut live, mut app) = pitcher_session(None);
    press(key('t'), &mut app, &mut live);
    let p = live.engine.pitcher().expect("pitcher");
    assert_eq!(p.throws.len(), 1, "{:?}", app.log.entries);
    let th = app
        .pitcher
        .throw
        .clone()
        .expect("the throw of the solution shown");
    for (w, h) in [(80, 24), (40, 12)] {
        handle_key(&mut app, '1');
        let s = render(&app, w, h);
        if w == 80 {
            assert_has(&s, &["planned", "measured", "τ [N m]", "tracking rms"]);
            // the power plot too has its tracking error in its title
            handle_key(&mut app, '3');
            let s3 = render(&app, w, h);
            let title = s3
                .lines()
                .find(|l| l.contains("power"))
                .expect("power title");
            assert!(title.contains("tracking rms"), "{title}");
            handle_key(&mut app, '1');
        } else {
            assert_has(&s, &["τ [N m]", "t [s]"]);
        }
        handle_key(&mut app, '4');
        let s = render(&app, w, h);
        assert_has(&s, &["q [rad]"]);
        handle_key(&mut app, '6');
        let s = render(&app, w, h);
        assert_has(&s, &["throw 1", "predicted"]);
    }
    handle_key(&mut app, '6');
    let s = render(&app, 80, 24);
    let planned = th.planned.distance_m;
    assert!(s.contains(&format!("{planned:.3} m predicted")), "{s}");
    assert_has(&s, &["measured: peak", "release at"]);
}

/// The y tick labels of the one plot on a compact screen: the rows `│ <label>│`.
fn y_ticks(s: &str) -> Vec<String> {
    s.lines()
        .filter_map(|l| {
            let (tick, _) = l.strip_prefix('│')?.split_once('│')?;
            let tick = tick.trim();
            tick.parse::<f64>().is_ok().then(|| tick.to_string())
        })
        .collect()
}

#[test]
fn the_wide_pitcher_layout_shows_every_panel_before_and_after_a_throw() {
    // the tester's case: the DLR pitcher solved to convergence, then thrown
    let (mut live, mut app) = session(None);
    type_line(&mut app, &mut live, "profile pitchers/dlr-pitcher");
    press(key('s'), &mut app, &mut live);
    assert!(app.pitcher.solution.is_some(), "{:?}", app.log.entries);
    for (w, h) in [(120, 34), (200, 50)] {
        let s = assert_every_pitcher_panel(&app, w, h);
        // the angles before a throw: planned only
        assert_has(&s, &["q1 shoulder", "q2 elbow", "distance per iteration"]);
        assert!(!s.contains("q1 measured"), "{s}");
    }
    press(key('t'), &mut app, &mut live);
    assert!(app.pitcher.throw.is_some(), "{:?}", app.log.entries);
    for (w, h) in [(120, 34), (200, 50)] {
        let s = assert_every_pitcher_panel(&app, w, h);
        assert_has(&s, &["q1 measured", "throw 1 on", "tracking rms"]);
    }
    // the margins that do not fit at 120×34 say how to see them all
    let s = render(&app, 120, 34);
    assert_has(&s, &["more lines: 6 shows them all"]);
    // the power plot's y ticks after the throw: round, with 0 in the middle (they read
    // `313 / 157 / 0.12 / -157 / -313`)
    handle_key(&mut app, '3');
    for (w, h) in [(80, 24), (100, 30)] {
        let ticks = y_ticks(&render(&app, w, h));
        assert_eq!(ticks.len(), 5, "{w}x{h}: {ticks:?}");
        assert_eq!(ticks[2], "0", "{w}x{h}: {ticks:?}");
        assert!(
            ticks
                .iter()
                .all(|t| t == "0" || t.parse::<f64>().is_ok_and(|v| v % 10.0 == 0.0)),
            "{w}x{h}: {ticks:?}"
        );
    }
}

/// The value of the top y tick of the plot on screen: the first row `│ <number>│`.
fn top_y_tick(s: &str) -> f64 {
    s.lines()
        .find_map(|l| {
            let (tick, _) = l.strip_prefix('│')?.split_once('│')?;
            tick.trim().parse().ok()
        })
        .unwrap_or_else(|| panic!("no y tick in\n{s}"))
}

#[test]
fn a_throws_plots_scale_to_what_they_draw_and_tell_q1_from_q2() {
    // the QA case: a throw of the solution at Q_max 8 rad/s, whose measured motion after the
    // release runs far past the limits
    let (mut live, mut app) = session(None);
    type_line(&mut app, &mut live, "profile pitchers/dlr-pitcher");
    type_line(&mut app, &mut live, "set qmax 8");
    press(key('s'), &mut app, &mut live);
    press(key('t'), &mut app, &mut live);
    assert!(app.pitcher.throw.is_some(), "{:?}", app.log.entries);
    let d = app.pitcher.derived.clone();
    let m = d.measured.clone().expect("measured series");
    let (tb, lim) = (d.t_bounds, app.pitcher.limits.clone());
    // the y axis comes from the samples inside the time axis and the limits (padded by 8 % of
    // the span): the measured motion after release sets no scale
    let mut outside_matters = false;
    for (tab, planned, measured, limit) in [
        ('1', &d.tau, &m.tau, lim.tau_max_nm),
        ('2', &d.qm_dot, &m.qm_dot, lim.qm_dot_max_rad_s),
        ('3', &d.power, &m.power, lim.power_max_w),
    ] {
        let peak = |inside_only: bool| {
            planned
                .iter()
                .chain(measured)
                .filter(|p| !inside_only || (tb[0]..=tb[1]).contains(&p.0))
                .map(|p| p.1.abs())
                .fold(limit, f64::max)
        };
        outside_matters |= peak(false) > 1.3 * peak(true);
        handle_key(&mut app, tab);
        for (w, h) in [(80, 24), (100, 30)] {
            let s = render(&app, w, h);
            let top = top_y_tick(&s);
            assert!(
                top <= 1.2 * peak(true) && top >= peak(true),
                "tab {tab} at {w}x{h}: top tick {top}, drawn peak {}:\n{s}",
                peak(true)
            );
        }
    }
    assert!(
        outside_matters,
        "the throw has samples outside the plotted time beyond the drawn ones"
    );
    // without colour (the sessions' theme) the four angle datasets differ by marker, and
    // the title's tracking errors say which is which
    handle_key(&mut app, '4');
    for (w, h) in [(80, 24), (100, 30), (200, 50)] {
        let s = render(&app, w, h);
        let legend = s
            .lines()
            .find(|l| l.contains("q1 measured"))
            .unwrap_or_else(|| panic!("legend at {w}x{h}:\n{s}"));
        let marks: Vec<char> = ["q1 measured", "q2 measured", "q1 shoulder", "q2 elbow"]
            .iter()
            .map(|n| {
                let (before, _) = legend.split_once(n).expect("legend entry");
                before.trim_end().chars().last().expect("marker")
            })
            .collect();
        for (i, c) in marks.iter().enumerate() {
            assert!(!marks[..i].contains(c), "{w}x{h}: {marks:?} in {legend}");
        }
        // the angles' own title (the wide layout has other plots' titles on its row)
        let line = s.lines().find(|l| l.contains("angles")).expect("title");
        let (_, title) = line.split_once("angles").expect("title");
        let title = title.split('┐').next().unwrap_or(title);
        assert_eq!(title.matches("tracking").count(), 1, "{title}");
        let (_, track) = title.split_once("tracking").expect("tracking");
        let (q1, q2) = (track.find("q1"), track.find("q2"));
        assert!(q1.is_some() && q2 > q1, "{w}x{h}: {title}");
    }
    // the arm view: no snapshot number runs into the release mark
    handle_key(&mut app, '5');
    for (w, h) in [(80, 24), (100, 30)] {
        let s = render(&app, w, h);
        for l in s.lines() {
            for (i, _) in l.match_indices("release") {
                let before = l[..i].chars().last();
                let after = l[i + "release".len()..].chars().next();
                assert!(
                    !before.is_some_and(|c| c.is_ascii_digit())
                        && !after.is_some_and(|c| c.is_ascii_digit()),
                    "{w}x{h}: {l}"
                );
            }
        }
        assert!(!s.contains("x D "), "{s}");
        assert_has(&s, &["release", "D "]);
    }
}

/// The wrapped lines of the message log overlay, page by page (Home, then PgDn): the body
/// rows without the borders, joined with spaces.
fn log_text(app: &mut App, w: u16, h: u16) -> String {
    let total = swinglab::tui::render::log::lines(app, (w - 2) as usize).len();
    let rows = (h - 2) as usize;
    let mut seen: Vec<Option<String>> = vec![None; total];
    let max = total.saturating_sub(rows);
    let mut scroll = max;
    loop {
        app.overlay = Some(swinglab::tui::app::Overlay::Log { scroll });
        let s = render(app, w, h);
        let top = max - scroll.min(max);
        for (i, l) in s.lines().skip(1).take(rows).enumerate() {
            if top + i < total {
                let inner: String = l.chars().skip(1).take((w - 2) as usize).collect();
                seen[top + i] = Some(inner.trim_end().to_string());
            }
        }
        if scroll == 0 {
            break;
        }
        scroll = scroll.saturating_sub(rows);
    }
    app.overlay = None;
    seen.into_iter()
        .map(|l| l.expect("every line was shown"))
        .collect::<Vec<_>>()
        .join(" ")
}

fn squash(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[test]
fn message_log_holds_every_error_in_full() {
    let (mut live, mut app) = hitter_session(None);
    for line in [
        "hit 0.5",
        "swng 2",
        "rig connect tcp://127.0.0.1:9",
        "set qmax -1",
        "profile bats/no-such-bat",
        "expect swings >= 9",
    ] {
        type_line(&mut app, &mut live, line);
    }
    // the message line shows the newest one, cut with a marker at 40 columns
    let s = render(&app, 40, 12);
    let msg_row = s.lines().rev().nth(1).unwrap_or("");
    assert!(msg_row.contains("[L: full text]"), "{s}");
    let errors: Vec<String> = app
        .log
        .entries
        .iter()
        .filter(|e| e.level != swinglab::tui::app::Level::Info)
        .map(|e| e.text.clone())
        .collect();
    assert!(errors.len() >= 5, "{errors:?}");
    let longest = app.log.longest().expect("messages").text.clone();
    assert!(longest.chars().count() > 120, "{longest}");
    assert!(
        !longest.contains("hit 0.5: hit 0.5"),
        "no doubled prefix: {longest}"
    );
    // wrapping may split a long word (a path) between lines: compare without white space
    let bare = |s: &str| -> String { s.chars().filter(|c| !c.is_whitespace()).collect() };
    for (w, h) in [(80, 24), (40, 12)] {
        let text = log_text(&mut app, w, h);
        for e in &errors {
            assert!(
                bare(&text).contains(&bare(e)),
                "{w}x{h}: `{e}` not in full in the log:\n{text}"
            );
        }
        // and the word-wrapped text is the message's words in order where no word was split
        assert!(squash(&text).contains("expected an impact coordinate x in [0, 0.3] m"));
    }
    // `L` opens it
    handle_key(&mut app, 'L');
    assert!(matches!(
        app.overlay,
        Some(swinglab::tui::app::Overlay::Log { .. })
    ));
}

#[test]
fn picker_shows_a_broken_profiles_error_in_full() {
    let dir = tempfile::tempdir().expect("tempdir");
    let bats = dir.path().join("bats");
    std::fs::create_dir_all(&bats).expect("dir");
    std::fs::create_dir_all(dir.path().join("pitchers")).expect("dir");
    let good = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/bats/wood-rod.toml"),
    )
    .expect("wood-rod");
    std::fs::write(bats.join("good.toml"), &good).expect("write");
    std::fs::write(
        bats.join("typo-bat.toml"),
        format!("{good}\nlenght_m = 1.0\n"),
    )
    .expect("write");
    let (_live, mut app) = session(None);
    app.picker.entries = swinglab::tui::picker::scan(dir.path());
    let err = app
        .picker
        .entries
        .iter()
        .find_map(|e| e.summary.clone().err())
        .expect("the typo is an error");
    assert!(err.contains("lenght_m"), "{err}");
    handle_key(&mut app, 'P');
    // move to the broken one
    for c in "typo".chars() {
        handle_key(&mut app, c);
    }
    for (w, h) in [(80, 24), (40, 12)] {
        let s = render(&app, w, h);
        let rows: Vec<String> = s
            .lines()
            .map(|l| l.trim_matches(|c| c == '│' || c == ' ').to_string())
            .collect();
        let text = squash(&rows.join(" "));
        assert!(text.contains("lenght_m"), "{w}x{h}:\n{s}");
    }
}

#[test]
fn help_at_80x24_and_40x12() {
    let (_live, mut app) = hitter_session(None);
    handle_key(&mut app, '?');
    let s = render(&app, 80, 24);
    assert_has(&s, &["[:swing]", "[:stop]", "[:reset]"]);
    let s = render(&app, 40, 12);
    assert_has(&s, &["keys (1/"]);
    // scrolled to the end, the last rows are there
    app.overlay = Some(swinglab::tui::app::Overlay::Help { scroll: 500 });
    let s = render(&app, 40, 12);
    assert_has(&s, &["lowest cost"]);
}

#[test]
fn ascii_mode_of_a_live_session_stays_ascii() {
    use swinglab::tui::charset::Charset;
    let (mut live, mut app) = pitcher_session(None);
    press(key('t'), &mut app, &mut live);
    app.theme = Theme::monochrome().with_charset(Charset::Ascii);
    for tab in ['1', '2', '3', '4', '5', '6', '7'] {
        handle_key(&mut app, tab);
        for (w, h) in [(80, 24), (40, 12)] {
            let s = render(&app, w, h);
            let bad: Vec<char> = s
                .chars()
                .filter(|c| *c != '\n' && !Charset::Ascii.allows(*c))
                .collect();
            assert!(bad.is_empty(), "tab {tab} {w}x{h}: {bad:?}\n{s}");
        }
    }
}

/// A recording asked for on the command line opens its file with the session's first piece of
/// work: until then the header says `rec pending`, not `not recording`; then the file's name.
#[test]
fn the_header_shows_a_pending_recording_then_its_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("header.mcap");
    let (mut live, mut app) = session(Some(&path));
    live.sync(&mut app);
    let screen = render(&app, 160, 48);
    let top = screen.lines().next().unwrap_or_default();
    assert!(
        top.contains("rec pending"),
        "header before any command: {top}"
    );
    type_line(&mut app, &mut live, "profile bats/wood-rod");
    press(key('s'), &mut app, &mut live);
    let screen = render(&app, 160, 48);
    let top = screen.lines().next().unwrap_or_default();
    assert!(
        top.contains("rec header.mcap"),
        "header after a swing: {top}"
    );
    assert!(path.exists(), "the file exists once the header names it");
    // without a recording: `not recording`
    let (mut live, mut app) = session(None);
    live.sync(&mut app);
    let screen = render(&app, 160, 48);
    assert!(
        screen
            .lines()
            .next()
            .unwrap_or_default()
            .contains("not recording")
    );
}

/// Review mode is read-only and says so: the header names the recording's rig as recorded
/// (the live one names it as it is), the pitcher's empty panel describes the step shown (not
/// the live keys), hints and `?` list no live-only key, and a live key says review is
/// read-only on the message line.
#[test]
fn review_is_read_only_and_describes_the_step() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("pitcher.mcap");
    let (mut live, mut app) = pitcher_session(Some(&path));
    app.message = None;
    let live_top = render(&app, 80, 24)
        .lines()
        .next()
        .unwrap_or_default()
        .to_string();
    assert!(live_top.contains("rig SIMULATED │"), "{live_top}");
    live.finish(&mut app.clone());

    let (mut rev, mut rapp) = review::review_app(&path, Theme::monochrome()).expect("review");
    rapp.message = None;
    let mut send = |rapp: &mut App, msg: Msg| {
        let Msg::Key(k) = msg else { unreachable!() };
        for r in rapp.on_key(k) {
            rev.request(r, rapp);
        }
    };
    send(&mut rapp, code(KeyCode::Home));
    assert_eq!(rapp.screen, Screen::Pitcher);
    let s = render(&rapp, 80, 24);
    let lines: Vec<&str> = s.lines().collect();
    assert!(lines[0].contains("rig SIMULATED (recorded)"), "{s}");
    assert!(!lines[0].contains("no profile"), "{s}");
    assert_has(
        &s,
        &[
            "iterating: no solution yet at this step (iteration 1)",
            "KKT error",
        ],
    );
    for live_only in ["s solves", "t throws", "x stop", "P profiles", ": cmd"] {
        assert!(!s.contains(live_only), "`{live_only}` in review:\n{s}");
    }
    // the margins panel says the step has no solution (not how to make one)
    send(&mut rapp, key('6'));
    let s = render(&rapp, 80, 24);
    assert_has(&s, &["no solution at this step"]);
    assert!(!s.contains("s solves"), "{s}");
    send(&mut rapp, key('1'));
    // live keys: nothing happens, and the message line says why
    for (k, what) in [('s', "solve"), ('t', "throw"), ('i', "step"), ('x', "stop")] {
        let step = rapp.review.as_ref().map(|t| t.step);
        send(&mut rapp, key(k));
        assert_eq!(rapp.review.as_ref().map(|t| t.step), step);
        let s = render(&rapp, 80, 24);
        let msg = format!("warning: review is read-only: `{}", k);
        let line = s.lines().nth(22).unwrap_or_default();
        assert!(line.starts_with(&msg) && line.contains(what), "{s}");
    }
    // `?` lists no live-only key
    send(&mut rapp, key('?'));
    rapp.overlay = Some(swinglab::tui::app::Overlay::Help { scroll: 0 });
    let s = render(&rapp, 80, 60);
    assert_has(
        &s,
        &["previous / next step", "export this view", "read-only"],
    );
    for live_only in [
        "command line:",
        "stop at once",
        "profile picker",
        "[:",
        "throw (t)",
    ] {
        assert!(
            !s.contains(live_only),
            "`{live_only}` in review's help:\n{s}"
        );
    }
    // at the end: the solution; the recorded KKT error and μ are in the table, as live
    rapp.overlay = None;
    send(&mut rapp, code(KeyCode::End));
    let (a, b) = (&rapp.pitcher.progress, &app.pitcher.progress);
    assert_eq!(a.len(), b.len());
    for (r, l) in a.iter().zip(b) {
        assert!(r.kkt_error.is_finite() && r.mu.is_finite(), "{r:?}");
        assert_eq!((r.kkt_error, r.mu), (l.kkt_error, l.mu));
    }
    send(&mut rapp, key('7'));
    let s = render(&rapp, 80, 24);
    let row = s
        .lines()
        .find(|l| l.trim_start_matches('│').starts_with("3 "))
        .unwrap_or_else(|| panic!("iteration 3's row in\n{s}"));
    assert!(!row.contains(" - "), "{row}");
}

/// The rig segment after `rig disconnect` says `rig none` (not `rig no rig no rig`).
#[test]
fn the_header_says_when_there_is_no_rig() {
    let (mut live, mut app) = hitter_session(None);
    type_line(&mut app, &mut live, "rig disconnect");
    let top = render(&app, 80, 24)
        .lines()
        .next()
        .unwrap_or_default()
        .to_string();
    assert!(top.contains("rig none"), "{top}");
    assert!(!top.contains("no rig"), "{top}");
}

/// A review step holds what was recorded up to its own message: the last iteration of a solve
/// has no solution yet (it is written after it, as the next step).
#[test]
fn review_shows_no_solution_before_it_is_written() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("pitcher.mcap");
    let (mut live, app) = pitcher_session(Some(&path));
    live.finish(&mut app.clone());
    let (rev, mut rapp) = review::review_app(&path, Theme::monochrome()).expect("review");
    // steps: iterations 1, 2, 3, then the solution
    assert_eq!(rapp.review.as_ref().map(|t| t.steps), Some(4));
    rev.apply(2, &mut rapp);
    assert_eq!(rapp.pitcher.progress.len(), 3);
    assert!(rapp.pitcher.solution.is_none(), "a solution at iteration 3");
    let s = render(&rapp, 80, 24);
    assert!(!s.lines().next().unwrap_or("").contains(" m │"), "{s}");
    rev.apply(3, &mut rapp);
    assert!(rapp.pitcher.solution.is_some());
}

/// At a step inside a later solve the status is `running` (not how the solve before it
/// ended), the iterations are that solve's own, numbered from 1, and the margins say they
/// are the previous solution's.
#[test]
fn review_inside_a_later_solve_says_it_runs() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("pitcher.mcap");
    let (mut live, mut app) = pitcher_session(Some(&path));
    type_line(&mut app, &mut live, "step 3");
    let _ = live.engine.wait();
    live.finish(&mut app.clone());
    let (rev, mut rapp) = review::review_app(&path, Theme::monochrome()).expect("review");
    // iterations 1–3, a solution, the warm-started solve's iterations 1–3, its solution
    assert_eq!(rapp.review.as_ref().map(|t| t.steps), Some(8));
    rev.apply(5, &mut rapp);
    let p = &rapp.pitcher;
    assert_eq!(p.status, "running");
    assert_eq!(p.progress.len(), 2, "the second solve's own iterations");
    // a warm-started `step` goes on with the engine's iteration numbers, as live shows them
    let it = p.progress.last().map_or(0, |x| x.iteration);
    let label = rapp
        .review
        .as_ref()
        .map(|t| t.label.clone())
        .unwrap_or_default();
    assert_eq!(label, format!("iteration {it} of run 1, solve 2"));
    let s = render(&rapp, 120, 40);
    let top = s.lines().next().unwrap_or_default();
    assert!(top.contains(&format!("running run 1 it {it}")), "{top}");
    let first = format!(
        "D {:.2} m",
        p.solution.as_ref().expect("solution").distance_m
    );
    assert!(!top.contains(&first), "the previous solution's D: {top}");
    rapp.tab[1] = 5;
    let s = render(&rapp, 80, 24);
    assert_has(&s, &["a solve runs at this step"]);
}

/// A throw is a step of its own, at its place in time, drawn as the live console draws it
/// after the throw: measured over planned, the tracking errors, the throw's margins.
#[test]
fn review_has_a_step_per_throw() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("pitcher.mcap");
    let (mut live, mut app) = pitcher_session(Some(&path));
    press(key('t'), &mut app, &mut live);
    poll_until(&mut app, &mut live, |a| a.pitcher.throw.is_some());
    let th = app.pitcher.throw.clone().expect("the live throw");
    app.message = None;
    let live_s = render(&app, 160, 48);
    live.finish(&mut app.clone());
    let (rev, mut rapp) = review::review_app(&path, Theme::monochrome()).expect("review");
    rapp.message = None;
    // iterations 1–3, the solution, the throw
    let tl = rapp.review.clone().expect("timeline");
    assert_eq!((tl.steps, tl.step), (5, 4), "{}", tl.label);
    assert_eq!(tl.label, "throw 1");
    let p = &rapp.pitcher;
    let r = p.throw.as_ref().expect("the recorded throw");
    assert_eq!(r.measured.t_s, th.measured.t_s);
    assert_eq!(r.measured.power, th.measured.power);
    assert_eq!(r.tracking, th.tracking);
    assert_eq!(r.margins, th.margins);
    assert_eq!(
        (r.distance_m, r.release_time_s),
        (th.distance_m, th.release_time_s)
    );
    assert_eq!(p.throws, 1);
    let s = render(&rapp, 160, 49);
    assert_has(&s, &["measured", "tracking rms", "throw 1 on"]);
    assert_same_screen(&review_body(&s), &body(&live_s));
    // the step before it: the solution alone
    rev.apply(3, &mut rapp);
    assert!(rapp.pitcher.throw.is_none());
    assert!(!render(&rapp, 160, 49).contains("throw 1 on"));
}

/// A solve that did not converge says so on the status line at 80 columns, live and in review
/// (it was the first segment dropped: `… │ D 11.97 m │ Lp` and nothing more).
#[test]
fn an_unconverged_solve_is_on_the_status_line_at_80_columns() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("u.mcap");
    let (mut live, mut app) = session(Some(&path));
    type_line(&mut app, &mut live, "profile pitchers/dlr-pitcher");
    // a torque rate this low leaves the line search nowhere to go (measured: not converged)
    type_line(&mut app, &mut live, "set taurate 300");
    type_line(&mut app, &mut live, "solve");
    let _ = live.engine.wait();
    live.sync(&mut app);
    let status = live.engine.pitcher().unwrap().last_status.clone().unwrap();
    assert!(
        status.starts_with("stopped: ") && !status.contains("cancelled"),
        "{status}"
    );
    let first = |s: &str| s.lines().next().unwrap_or("").to_string();
    let top = first(&render(&app, 80, 24));
    assert!(top.contains("not converged"), "{top}");
    live.finish(&mut app.clone());
    let (_rev, rapp) = review::review_app(&path, Theme::monochrome()).expect("review");
    let top = first(&render(&rapp, 80, 24));
    assert!(
        top.contains("not converged") && top.contains("(recorded)"),
        "{top}"
    );
    // the log holds what the operator read, the solver's reason with it
    let last = rapp.recorded_log.last().expect("recorded messages");
    assert_eq!(last.level, swinglab::tui::app::Level::Error);
    assert!(
        last.text
            .starts_with("the optimiser did not converge: line search failed"),
        "{}",
        last.text
    );
    assert!(
        rapp.recorded_log
            .iter()
            .any(|e| e.text == "> set taurate 300"),
        "{:?}",
        rapp.recorded_log
    );
}

/// Review marks a solution made under other limits, as the live console does: a throw after
/// `set qmax 6` executes the Q_max 3.787 plan.
#[test]
fn review_says_when_the_solution_shown_is_for_old_limits() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("old.mcap");
    let (mut live, mut app) = session(Some(&path));
    for line in [
        "profile pitchers/dlr-pitcher",
        "solve",
        "set qmax 6",
        "throw",
    ] {
        type_line(&mut app, &mut live, line);
        let _ = live.engine.wait();
    }
    live.sync(&mut app);
    assert_eq!(live.engine.pitcher().unwrap().throws.len(), 1);
    let live_top = render(&app, 80, 24)
        .lines()
        .next()
        .unwrap_or("")
        .to_string();
    assert!(live_top.contains("old limits: s solves"), "{live_top}");
    live.finish(&mut app.clone());
    let (_rev, rapp) = review::review_app(&path, Theme::monochrome()).expect("review");
    assert_eq!(
        rapp.review.as_ref().map(|t| t.label.as_str()),
        Some("throw 1")
    );
    let top = render(&rapp, 80, 24)
        .lines()
        .next()
        .unwrap_or("")
        .to_string();
    assert!(
        top.contains("old limits") && !top.contains("s solves"),
        "{top}"
    );
}
