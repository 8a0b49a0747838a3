//! Shared helpers of the console's layout tests: a frame's cells, and a panel's height found
//! by its title.
#![allow(dead_code)]

use ratatui::{Terminal, backend::TestBackend};
use swinglab::tui::app::App;
use swinglab::tui::draw;
use swinglab::tui::render::pitcher::READABLE_ROWS;

/// The cells of the frame drawn at `w`×`h`, row by row (a cell's symbol may be more than one
/// char: `q̇`, so columns are cells, not chars of the screen's text).
pub fn cells(app: &App, w: u16, h: u16) -> Vec<Vec<String>> {
    let mut t = Terminal::new(TestBackend::new(w, h)).expect("test backend");
    t.draw(|f| draw(f, app)).expect("draw");
    let buf = t.backend().buffer();
    (0..h)
        .map(|y| (0..w).map(|x| buf[(x, y)].symbol().to_string()).collect())
        .collect()
}

/// The screen's text, a line per row.
pub fn text(cells: &[Vec<String>]) -> String {
    cells.iter().map(|r| r.concat() + "\n").collect()
}

/// The height in rows (borders included) of the first panel whose title starts with one of
/// `titles`, if one is on screen: from its top-left `┌` down to the `└` under it.
pub fn panel_rows(cells: &[Vec<String>], titles: &[&str]) -> Option<usize> {
    for (y, row) in cells.iter().enumerate() {
        for x in 0..row.len() {
            if row[x] != "┌" {
                continue;
            }
            let after: String = row[x + 1..].concat();
            if !titles.iter().any(|t| after.starts_with(&format!(" {t}"))) {
                continue;
            }
            let bottom = (y + 1..cells.len()).find(|&j| cells[j][x] == "└")?;
            return Some(bottom - y + 1);
        }
    }
    None
}

/// Every panel of the pitcher view, by the starts of its titles (long and short forms: a
/// throw's tracking errors make the limit plots' titles fall back), and whether it is a plot.
pub const PITCHER_PANELS: [(&[&str], bool); 9] = [
    (&["motor torque τ(t)", "torque"], true),
    (&["motor speed q̇m(t)", "motor speed"], true),
    (&["power τ·q̇m(t)", "power"], true),
    (&["joint angles", "angles"], true),
    (&["arm at k·t_r/7"], true),
    (&["ball: D="], true),
    (&["margins (limit − peak)"], false),
    (&["distance per iteration"], true),
    (&["solver: "], false),
];

/// Every panel of the pitcher view at `w`×`h`, each plot with [`READABLE_ROWS`] rows or more,
/// and no tab bar; the screen.
pub fn assert_every_pitcher_panel(app: &App, w: u16, h: u16) -> String {
    let c = cells(app, w, h);
    let screen = text(&c);
    assert!(
        !screen.contains("1 Torque"),
        "no tab bar at {w}x{h}:\n{screen}"
    );
    for (title, plot) in PITCHER_PANELS {
        let rows = panel_rows(&c, title)
            .unwrap_or_else(|| panic!("no `{title:?}` panel at {w}x{h}:\n{screen}"));
        assert!(
            !plot || rows >= usize::from(READABLE_ROWS),
            "`{title:?}` has {rows} rows at {w}x{h}:\n{screen}"
        );
    }
    screen
}
