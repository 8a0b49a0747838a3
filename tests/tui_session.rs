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
use swinglab::tui::{draw, review};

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
fn bad_command_line_is_reported_not_fatal() {
    let (mut live, mut app) = hitter_session(None);
    type_line(&mut app, &mut live, "swing x");
    let msg = app.message.clone().expect("an error message");
    // SCRIPT:LINE:COLUMN as the script language reports it
    assert!(
        msg.1.starts_with("command line:1:7:") && msg.1.contains("`x`"),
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
    assert_has(&s, &["arm at k·t_r/7", "release", "ball: D="]);
    handle_key(&mut app, '5');
    let s = render(&app, 80, 24);
    assert_has(&s, &["margins", "qm_dot", "power", "tau", "%"]);
    handle_key(&mut app, '6');
    let s = render(&app, 80, 24);
    assert_has(&s, &["solver", "iter", "distance [m]", "violation"]);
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

/// Body rows (everything but the status and bottom lines, which say "review …" / "rec …").
fn body(s: &str) -> String {
    let lines: Vec<&str> = s.lines().collect();
    lines[1..lines.len() - 1].join("\n")
}

#[test]
fn review_of_a_recording_draws_the_live_views() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("hitter.mcap");
    let (mut live, app) = hitter_session(Some(&path));
    let live_wide = render(&app, 160, 48);
    let live_small = render(&app, 80, 24);
    live.finish(&mut app.clone());

    let (rev, mut rapp) = review::review_app(&path, Theme::monochrome()).expect("review");
    let tl = rapp.review.clone().expect("timeline");
    assert_eq!(tl.steps, 5, "one step per hit");
    assert_eq!(tl.step, 4);
    assert_eq!(rapp.screen, Screen::Hitter);
    assert_same_screen(&body(&render(&rapp, 160, 48)), &body(&live_wide));
    assert_same_screen(&body(&render(&rapp, 80, 24)), &body(&live_small));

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
    assert!(s.contains("step 4/5"), "{s}");
}

#[test]
fn review_of_a_pitcher_recording() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("pitcher.mcap");
    let (mut live, app) = pitcher_session(Some(&path));
    let live_s = render(&app, 160, 48);
    live.finish(&mut app.clone());
    let (_rev, rapp) = review::review_app(&path, Theme::monochrome()).expect("review");
    assert_eq!(rapp.screen, Screen::Pitcher);
    let p = &rapp.pitcher;
    assert_eq!(p.progress.len(), app.pitcher.progress.len());
    let (a, b) = (
        p.solution.as_ref().expect("solution"),
        app.pitcher.solution.as_ref().expect("solution"),
    );
    assert_eq!(a.distance_m, b.distance_m);
    assert_eq!(a.trajectory, b.trajectory);
    assert_eq!(a.margins, b.margins);
    let r = render(&rapp, 160, 48);
    assert_has(&r, &["+Q_max", "margins", "solver"]);
    // How the solve ended (`continue`, `converged`) is not in the recorded topics (reported to
    // the engine's owner), so the solver panel's title is left out of the comparison.
    let norm = |s: &str| -> String {
        s.lines()
            .map(|l| match l.find("┌ solver: ") {
                Some(i) => format!("{}┌ solver", &l[..i]),
                None => l.to_string(),
            })
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_same_screen(&norm(&body(&r)), &norm(&body(&live_s)));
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
    let live_s = render(&app, 160, 48);
    assert!(live_s.contains("α·Jerk_n − τ_ratio  α=0.8 "), "{live_s}");
    live.finish(&mut app.clone());
    let (_r, rapp) = review::review_app(&path, Theme::monochrome()).expect("review");
    assert_eq!(rapp.hitter.hits, app.hitter.hits);
    assert_same_screen(&body(&render(&rapp, 160, 48)), &body(&live_s));
}

#[test]
fn limit_key_changes_the_limit_and_resolves_warm() {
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
}
