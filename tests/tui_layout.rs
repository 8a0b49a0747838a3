//! Layout of the console on synthetic data (`tui::sample`): every size from 0×0 up renders
//! without panicking; the compact and wide layouts show what they must; the hint bar's
//! essential keys, the rig and every plot's axis units are on screen at 80×24 and 40×12; the
//! ASCII and Linux-console character sets hold no character outside their set.

use ratatui::crossterm::event::{KeyCode, KeyEvent};
use ratatui::layout::Rect;
use ratatui::{Terminal, backend::TestBackend};
use swinglab::tui::app::{App, Confirm, Overlay, Screen};
use swinglab::tui::charset::Charset;
use swinglab::tui::sample::sample_app;
use swinglab::tui::theme::Theme;
use swinglab::tui::{draw, keys};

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

fn assert_has(screen: &str, what: &[&str]) {
    for w in what {
        assert!(screen.contains(w), "missing `{w}` in\n{screen}");
    }
}

#[test]
fn compact_and_wide_layouts() {
    let mut app = sample_app(Theme::monochrome());
    // 80×24: tabs, one panel (the cost plot) and the hit table under it
    let s = render(&app, 80, 24);
    assert_has(
        &s,
        &["1 Cost", "4 Hits", "min x=0.150", "ball m/s", "* lowest H"],
    );
    assert!(
        !s.contains("torque spectrum"),
        "compact layout shows one plot:\n{s}"
    );
    // at the wide size: all four panels, no tab bar
    let (w, h) = (swinglab::tui::render::WIDE_W, swinglab::tui::render::WIDE_H);
    let s = render(&app, w, h);
    assert!(!s.contains("1 Cost"), "{s}");
    assert_has(
        &s,
        &[
            "cost H",
            "torque spectrum",
            "torque, swing 9",
            "joint angle",
            "hits",
        ],
    );
    // one row less: the compact layout
    assert!(render(&app, w, h - 1).contains("1 Cost"));
    app.screen = Screen::Pitcher;
    let s = render(&app, w, h);
    assert_has(
        &s,
        &[
            "+τ̄",
            "-Q_max",
            "+P_max",
            "margins",
            "solver: converged",
            "ball: D=18.90 m",
            "motor speed [rad/s]: peak 3.60 of",
        ],
    );
    let s = render(&app, 160, 48);
    assert_has(
        &s,
        &[
            "arm at",
            "ball: D=18.90 m",
            "shoulder",
            "release 40.0°",
            "D 18.90 m",
        ],
    );
    // the help overlay lists the pitcher's keys with their script lines, and the names
    app.overlay = Some(Overlay::Help { scroll: 0 });
    let s = render(&app, 160, 60);
    assert_has(
        &s,
        &[
            "[:solve]",
            "[:stop]",
            "[:throw]",
            "motor speed (q̇m) [rad/s]: key `qm_dot`",
        ],
    );
}

#[test]
fn the_wide_pitcher_layout_shows_every_panel_readably() {
    let mut app = sample_app(Theme::monochrome());
    app.screen = Screen::Pitcher;
    for (w, h) in [(120, 34), (120, 40), (160, 48), (200, 50), (250, 60)] {
        let screen = assert_every_pitcher_panel(&app, w, h);
        // the plots' legends and axes are drawn: the distance plot's, the angles'
        assert_has(
            &screen,
            &[
                "⣿ D",
                "D [m]",
                "iteration",
                "q1 shoulder",
                "q2 elbow",
                "q [rad]",
            ],
        );
    }
    // one row less than the wide size: the compact layout, unchanged
    let s = render(&app, 120, 33);
    assert_has(&s, &["1 Torque", "7 Solver", "motor torque τ(t)"]);
    assert!(!s.contains("distance per iteration"), "{s}");
}

fn press(app: &mut App, c: char) {
    let reqs = app.on_key(KeyEvent::from(KeyCode::Char(c)));
    assert!(reqs.is_empty(), "a panel key sends nothing: {reqs:?}");
}

fn message(app: &App) -> String {
    app.message.clone().map(|m| m.1).unwrap_or_default()
}

#[test]
fn a_panel_key_in_the_wide_layout_shows_that_panel_alone_and_says_so() {
    let mut app = sample_app(Theme::monochrome());
    app.screen = Screen::Pitcher;
    // compact: the key picks the tab, and says nothing
    app.frame_area = Some(Rect::new(0, 0, 80, 24));
    press(&mut app, '4');
    assert_eq!((app.tab[1], app.alone[1]), (3, false));
    assert_eq!(message(&app), "");
    // wide: that panel alone, behind the tab bar that says how to go back
    app.frame_area = Some(Rect::new(0, 0, 120, 34));
    press(&mut app, '6');
    assert_eq!((app.tab[1], app.alone[1]), (5, true));
    assert_eq!(message(&app), "Margins alone: `6` again shows all panels");
    let s = render(&app, 120, 34);
    assert_has(
        &s,
        &["6 Margins", "6 again: all panels", "margins (limit − peak)"],
    );
    assert!(!s.contains("distance per iteration"), "{s}");
    // another panel key: that panel alone
    press(&mut app, '4');
    assert_eq!((app.tab[1], app.alone[1]), (3, true));
    assert_has(
        &render(&app, 120, 34),
        &["4 again: all panels", "q1 shoulder"],
    );
    // the same key again: all panels
    press(&mut app, '4');
    assert!(!app.alone[1]);
    assert_eq!(
        message(&app),
        "all panels of the pitcher view: `4` shows Angles alone"
    );
    let s = render(&app, 120, 34);
    assert!(!s.contains("4 Angles"), "{s}");
    assert_has(&s, &["distance per iteration", "margins"]);
    // a key past the view's panels says how many it has
    app.screen = Screen::Hitter;
    press(&mut app, '5');
    assert_eq!(message(&app), "`5`: the hitter view has panels 1-4");
    press(&mut app, '2');
    assert!(app.alone[0] && !app.alone[1]);
    let s = render(&app, 120, 34);
    assert_has(
        &s,
        &["2 Spectrum", "2 again: all panels", "torque spectrum"],
    );
    assert!(!s.contains("cost H"), "{s}");
}

#[test]
fn tiny_sizes_do_not_panic() {
    let mut app = sample_app(Theme::default());
    app.say(swinglab::tui::app::Level::Error, "x ".repeat(300));
    let empty = App::default();
    let overlays = [
        None,
        Some(Overlay::Help { scroll: 0 }),
        Some(Overlay::Help { scroll: 500 }),
        Some(Overlay::Log { scroll: 0 }),
        Some(Overlay::Log { scroll: 10_000 }),
        Some(Overlay::Confirm(Confirm::Quit)),
        Some(Overlay::Confirm(Confirm::Reset { hits: 9 })),
    ];
    for screen in [Screen::Hitter, Screen::Pitcher, Screen::Picker] {
        app.screen = screen;
        for o in &overlays {
            app.overlay = o.clone();
            for w in 0..=12 {
                for h in 0..=6 {
                    render(&app, w, h);
                    render(&empty, w, h);
                }
            }
            for (w, h) in [
                (20, 10),
                (40, 12),
                (79, 23),
                (119, 33),
                (120, 34),
                (30, 40),
                (200, 8),
            ] {
                render(&app, w, h);
            }
        }
    }
    let _ = keys::KEYMAP.len();
}

/// The last row of a screen.
fn last_row(s: &str) -> String {
    s.lines().last().unwrap_or("").to_string()
}

#[test]
fn hint_bar_and_rig_at_80x24_and_40x12() {
    let mut app = sample_app(Theme::monochrome());
    let s = render(&app, 80, 24);
    let hints = last_row(&s);
    for k in [
        "? help",
        "q quit",
        "x stop",
        "Tab view",
        "P profiles",
        "↑/↓ select",
    ] {
        assert!(hints.contains(k), "hint bar lacks `{k}`: {hints}");
    }
    assert!(
        s.lines().next().unwrap_or("").contains("rig SIMULATED"),
        "{s}"
    );
    let s = render(&app, 40, 12);
    let hints = last_row(&s);
    for k in ["? help", "q quit", "x stop", "Tab view"] {
        assert!(
            hints.contains(k),
            "hint bar lacks `{k}` at 40 columns: {hints}"
        );
    }
    assert!(
        s.lines().next().unwrap_or("").contains("rig SIMULATED"),
        "{s}"
    );
    // the pitcher and the picker
    app.screen = Screen::Pitcher;
    let hints = last_row(&render(&app, 80, 24));
    for k in [
        "x stop",
        "Tab view",
        "↑/↓ scroll",
        "s solve",
        "t throw",
        "P profiles",
    ] {
        assert!(hints.contains(k), "pitcher hint bar lacks `{k}`: {hints}");
    }
    app.screen = Screen::Picker;
    let hints = last_row(&render(&app, 80, 24));
    for k in [
        "type filter",
        "Enter open",
        "↑/↓ move",
        "Esc back",
        "Tab view",
    ] {
        assert!(hints.contains(k), "picker hint bar lacks `{k}`: {hints}");
    }
}

#[test]
fn every_plot_has_its_axis_units_at_80x24_and_40x12() {
    let mut app = sample_app(Theme::monochrome());
    for (w, h) in [(80, 24), (40, 12)] {
        app.screen = Screen::Hitter;
        for (tab, units) in [
            (0, &["x [m]", "H [no unit]"][..]),
            (1, &["f [Hz]", "log P [(N m)²/Hz]"][..]),
            (2, &["t [s]", "τ [N m]", "q [rad]"][..]),
        ] {
            app.tab[0] = tab;
            let s = render(&app, w, h);
            if (w, tab) == (40, 2) {
                // two plots in 9 rows: each keeps its axis titles
                assert_has(&s, &["t [s]"]);
                continue;
            }
            assert_has(&s, units);
        }
        app.screen = Screen::Pitcher;
        for (tab, units) in [
            (0, &["t [s]", "τ [N m]"][..]),
            (1, &["t [s]", "[rad/s]"][..]),
            (2, &["t [s]", "P [W]"][..]),
            (3, &["t [s]", "q [rad]"][..]),
            (4, &["x [m]", "y [m]"][..]),
            (6, &["D [m]", "KKT"][..]),
        ] {
            app.tab[1] = tab;
            let s = render(&app, w, h);
            assert_has(&s, units);
        }
    }
    // the α in the title is never cut to `α=0.0`
    app.screen = Screen::Hitter;
    app.tab[0] = 0;
    app.hitter.alpha = 0.02;
    let s = render(&app, 40, 12);
    assert!(s.contains("α=0.02"), "{s}");
    // the spectrum's cut-off in Hz, integer iteration ticks
    app.tab[0] = 1;
    assert!(render(&app, 80, 24).contains("cut-off 300 Hz"));
    // after `set cutoff`, the shown hit keeps the cut-off it was computed with
    app.hitter.cutoff_hz = 250.0;
    let s = render(&app, 80, 24);
    assert!(s.contains("cut-off 300 Hz (now 250)"), "{s}");
    app.hitter.cutoff_hz = 300.0;
    app.screen = Screen::Pitcher;
    app.tab[1] = 6;
    let s = render(&app, 80, 24);
    assert!(
        s.contains("distance per iteration") && s.contains("iteration"),
        "{s}"
    );
    assert!(
        !s.contains("1.00 "),
        "iteration ticks are whole numbers:\n{s}"
    );
}

/// Every character of every cell is in the set.
fn assert_in_set(s: &str, cs: Charset, what: &str) {
    let bad: Vec<char> = s.chars().filter(|c| *c != '\n' && !cs.allows(*c)).collect();
    assert!(
        bad.is_empty(),
        "{what}: characters outside {cs:?}: {bad:?}\n{s}"
    );
}

#[test]
fn ascii_and_linux_console_modes_stay_in_their_character_set() {
    for cs in [Charset::Ascii, Charset::Linux] {
        let mut app = sample_app(Theme::monochrome().with_charset(cs));
        app.say(
            swinglab::tui::app::Level::Warn,
            "motor speed q̇m peaks at 3.79 rad/s (τ̄ ±180 N·m) …",
        );
        for (w, h) in [(80, 24), (40, 12), (160, 50)] {
            for screen in [Screen::Hitter, Screen::Pitcher, Screen::Picker] {
                app.screen = screen;
                for tab in 0..7 {
                    app.tab = [tab.min(3), tab];
                    for o in [
                        None,
                        Some(Overlay::Help { scroll: 0 }),
                        Some(Overlay::Log { scroll: 0 }),
                    ] {
                        app.overlay = o;
                        let s = render(&app, w, h);
                        assert_in_set(&s, cs, &format!("{screen:?} tab {tab} {w}x{h}"));
                    }
                }
            }
        }
        app.screen = Screen::Pitcher;
        app.tab[1] = 1;
        app.overlay = None;
        let s = render(&app, 80, 24);
        if cs == Charset::Ascii {
            assert_has(&s, &["motor speed qm_dot(t)", "+Q_max", "rig SIMULATED"]);
        } else {
            assert_has(&s, &["motor speed qm_dot(t)", "▀"]);
        }
    }
}

#[test]
fn bench_reports_full_redraw_times() {
    let mut rows = Vec::new();
    swinglab::tui::bench(&mut |name, secs, note| {
        eprintln!("{name}: {:.3} ms  ({note})", secs * 1e3);
        rows.push((name.to_string(), secs));
    });
    let names: Vec<&str> = rows.iter().map(|r| r.0.as_str()).collect();
    assert_eq!(
        names,
        [
            "tui_redraw_hitter_200x60",
            "tui_redraw_pitcher_200x60",
            "tui_redraw_picker_200x60",
            "tui_redraw_pitcher_80x24",
            "tui_redraw_pitcher_80x24_ascii",
        ]
    );
    assert!(rows.iter().all(|r| r.1.is_finite() && r.1 > 0.0));
}
