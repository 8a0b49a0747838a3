//! The console's state and its key handling. Pure: a key goes in, [`Request`]s come out; the
//! runner (or a test) carries them out against the engine.

use super::keys::{self, Action, Ctx};
pub use super::log::Level;
use super::log::Log;
use super::render;
use super::theme::Theme;
use super::view::{HitterView, PitcherView};
use crate::profile::show;
use crate::session::RigStatus;
use crate::session::command::{COMMAND_WORDS, words};
use crate::session::script::ScriptError;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};
use ratatui::layout::Rect;
use std::path::PathBuf;
use std::time::Instant;

/// Which view is in front.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Screen {
    Picker,
    #[default]
    Hitter,
    Pitcher,
}

/// Something the runner must do.
#[derive(Clone, Debug, PartialEq)]
pub enum Request {
    /// A line of the script language.
    Script(String),
    /// `stop`: halt the motion, its batch and a solve at once.
    Stop,
    /// Quit (the runner stops running work and finishes the recording).
    Quit,
    /// Review mode: show step n (0-based) of the recording.
    ReviewStep(usize),
    /// Review mode: export this topic of the recording as CSV.
    ReviewExport(&'static str),
}

/// Kind of a profile in the picker.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProfileKind {
    Bat,
    Pitcher,
}

/// One profile in the picker: a summary, or the error that loading it gave.
#[derive(Clone, Debug, PartialEq)]
pub struct PickerEntry {
    pub kind: ProfileKind,
    /// As the script language names it: `bats/wood-rod`.
    pub name: String,
    pub path: PathBuf,
    pub summary: Result<String, String>,
}

/// The profile picker.
#[derive(Clone, Debug, Default)]
pub struct Picker {
    pub entries: Vec<PickerEntry>,
    pub filter: String,
    /// Index into [`Picker::visible`].
    pub selected: usize,
}

impl Picker {
    /// Entries matching the filter (case-insensitive substring of name or summary).
    pub fn visible(&self) -> Vec<&PickerEntry> {
        let f = self.filter.to_lowercase();
        self.entries
            .iter()
            .filter(|e| {
                f.is_empty()
                    || e.name.to_lowercase().contains(&f)
                    || match &e.summary {
                        Ok(s) | Err(s) => s.to_lowercase().contains(&f),
                    }
            })
            .collect()
    }

    /// The highlighted entry.
    pub fn current(&self) -> Option<&PickerEntry> {
        let vis = self.visible();
        let n = vis.len();
        if n == 0 {
            return None;
        }
        vis.get(self.selected.min(n - 1)).copied()
    }
}

/// The `:` command line.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CommandLine {
    pub text: String,
    /// Cursor position in chars.
    pub cursor: usize,
    /// Position in the history while browsing it.
    pub history_pos: Option<usize>,
    /// A line sent after this one succeeds to parse (the limit prompt re-solves).
    pub then: Option<&'static str>,
}

impl CommandLine {
    pub fn with(text: &str) -> Self {
        Self {
            text: text.to_string(),
            cursor: text.chars().count(),
            history_pos: None,
            then: None,
        }
    }
    fn byte(&self, ch: usize) -> usize {
        self.text
            .char_indices()
            .nth(ch)
            .map_or(self.text.len(), |(i, _)| i)
    }
}

/// Review-mode timeline.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Timeline {
    pub step: usize,
    pub steps: usize,
    /// What the current step is ("hit 3", "iteration 12 of run 2").
    pub label: String,
    pub file: String,
    /// The recording's state (`finished`, `truncated: …`).
    pub status: String,
    /// The file was not finished (a killed session): shown on the timeline bar.
    pub truncated: bool,
}

/// A question before a risky action.
#[derive(Clone, Debug, PartialEq)]
pub enum Confirm {
    /// Quit while work runs (a second Ctrl-C quits at once).
    Quit,
    /// Forget all hits.
    Reset { hits: usize },
    /// Reopen the current profile: its work (`what`) would be lost.
    Reopen {
        line: String,
        what: String,
        screen: Screen,
    },
}

/// What covers the views.
#[derive(Clone, Debug, PartialEq)]
pub enum Overlay {
    /// The key map (scrolled by `scroll` rows).
    Help {
        scroll: u16,
    },
    /// The message log, `scroll` wrapped lines up from the newest.
    Log {
        scroll: usize,
    },
    Confirm(Confirm),
}

/// Long work in progress, as the status line shows it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Activity {
    /// A motion batch, a solve, or a rig connecting.
    pub busy: bool,
    /// What: `swing 3 of 10`, `auto: swing 4`, `throw`, `solve`.
    pub what: String,
    /// The console's clock when it began (for the elapsed time).
    pub since: Option<Instant>,
}

/// The rig, as the status line shows it.
#[derive(Clone, Debug, PartialEq)]
pub struct RigLine {
    /// `SIMULATED`, or the rig's name (its address while connecting).
    pub name: String,
    pub simulated: bool,
    pub status: RigStatus,
    /// When the current motion started (console clock), and how long the rig said it takes.
    pub motion_since: Option<Instant>,
    pub expected_s: Option<f64>,
}

impl Default for RigLine {
    fn default() -> Self {
        Self {
            name: "SIMULATED".into(),
            simulated: true,
            status: RigStatus::None,
            motion_since: None,
            expected_s: None,
        }
    }
}

/// The whole console state.
#[derive(Clone, Debug, Default)]
pub struct App {
    pub theme: Theme,
    pub screen: Screen,
    pub last_view: Screen,
    pub hitter: HitterView,
    pub pitcher: PitcherView,
    pub picker: Picker,
    /// The active profile's file (the picker starts on it and asks before reopening it).
    pub profile_path: Option<PathBuf>,
    /// Selected hit; `None` follows the newest.
    pub selected_hit: Option<usize>,
    /// Selected iteration (index over all runs); `None` follows the newest.
    pub selected_iteration: Option<usize>,
    /// Panel shown in compact layouts, per screen (hitter, pitcher).
    pub tab: [usize; 2],
    /// Per screen: the wide layout shows the panel `tab` alone, as the compact layout does
    /// (its panel key was pressed there), instead of all panels at once.
    pub alone: [bool; 2],
    pub command: Option<CommandLine>,
    pub history: Vec<String>,
    pub overlay: Option<Overlay>,
    /// The newest message since the last key (also in the log).
    pub message: Option<(Level, String)>,
    pub log: Log,
    /// Review mode: the recorded session's `/event` messages up to the step shown (what the
    /// operator read then), listed in the log overlay before the review's own messages.
    pub recorded_log: Vec<crate::tui::log::Entry>,
    pub recording: Option<String>,
    /// The live server's status (`live :8765 · 1 viewer`), when serving.
    pub live: Option<String>,
    pub review: Option<Timeline>,
    pub activity: Activity,
    pub rig: RigLine,
    /// When the console started, and "now" for the elapsed times (set by the runner before
    /// each frame; tests leave them `None` and see no times).
    pub started: Option<Instant>,
    pub now: Option<Instant>,
    /// The frame's size when it was last drawn (set by the runner), to which the overlays'
    /// scroll is clamped; `None` before the first frame (no upper clamp).
    pub frame_area: Option<Rect>,
    pub quit: bool,
    /// Test hook (`SWINGLAB_TUI_TEST_PANIC=KEY[:thread]`): this key panics, on the main thread
    /// or in a spawned thread, so tests can check that a panic restores the terminal and
    /// leaves a readable recording.
    pub panic_key: Option<(char, bool)>,
}

/// Tabs of the compact layouts.
pub const HITTER_TABS: [&str; 4] = ["Cost", "Spectrum", "Signals", "Hits"];
pub const PITCHER_TABS: [&str; 7] = [
    "Torque", "Speed", "Power", "Angles", "Arm", "Margins", "Solver",
];

/// The `:` line's own commands (also `q`, `?` and `messages`); every other line is a line of
/// the script language.
pub const CONSOLE_COMMANDS: &[&str] = &["log", "help", "quit"];
const CONSOLE_ALIASES: &[&str] = &["q", "?", "messages"];

/// The script name in the errors of a `:` line (`command line:1:7: …`).
pub const COMMAND_LINE: &str = "command line";

/// The error of a `:` line that the script parser, which knows only its own commands, would
/// misreport: an unknown first word (the error lists the console's commands too), or a console
/// command with more after it.
fn console_error(line: &str) -> Option<String> {
    let code = line.split('#').next().unwrap_or("");
    let ws = words(code);
    let &(c0, head) = ws.first()?;
    if head == "expect" || COMMAND_WORDS.contains(&head) {
        return None;
    }
    let (column, message) = if CONSOLE_COMMANDS.contains(&head) || CONSOLE_ALIASES.contains(&head) {
        let &(c, next) = ws.get(1)?;
        let m = format!(
            "expected the end of the line after `{}`, found `{}`",
            show(head),
            show(next)
        );
        (c, m)
    } else {
        let m = format!(
            "unknown command `{}`: expected one of {}, expect, {}",
            show(head),
            COMMAND_WORDS.join(", "),
            CONSOLE_COMMANDS.join(", ")
        );
        (c0, m)
    };
    let e = ScriptError {
        script: COMMAND_LINE.into(),
        line: 1,
        column,
        message,
    };
    Some(e.to_string())
}

impl App {
    pub fn new(theme: Theme) -> Self {
        Self {
            theme,
            ..Default::default()
        }
    }

    /// The key context of the current screen.
    pub fn ctx(&self) -> Ctx {
        if matches!(self.overlay, Some(Overlay::Log { .. })) {
            return Ctx::Log;
        }
        if self.review.is_some() {
            return Ctx::Review;
        }
        match self.screen {
            Screen::Picker => Ctx::Picker,
            Screen::Hitter => Ctx::Hitter,
            Screen::Pitcher => Ctx::Pitcher,
        }
    }

    /// Whether work runs that quitting would interrupt.
    pub fn busy(&self) -> bool {
        self.activity.busy || self.pitcher.solving
    }

    /// Seconds since the running work began (when the clock is known).
    pub fn elapsed_s(&self) -> Option<f64> {
        Some(
            self.now?
                .saturating_duration_since(self.activity.since?)
                .as_secs_f64(),
        )
    }

    /// Seconds since the running motion began.
    pub fn motion_elapsed_s(&self) -> Option<f64> {
        Some(
            self.now?
                .saturating_duration_since(self.rig.motion_since?)
                .as_secs_f64(),
        )
    }

    /// The hit whose signals are shown.
    pub fn current_hit(&self) -> Option<usize> {
        let n = self.hitter.hits.len();
        if n == 0 {
            return None;
        }
        Some(self.selected_hit.unwrap_or(n - 1).min(n - 1))
    }

    /// Re-derives what depends on the selection (the shown hit's series, the shown run).
    pub fn prepare_selection(&mut self) {
        let h = self.current_hit();
        if self.hitter.derived.shown != h
            || self.hitter.derived.cost_points.len() != self.hitter.hits.len()
        {
            self.hitter.prepare(h);
        }
        self.pitcher.prepare_progress(self.selected_iteration);
    }

    /// A message: into the log, and on the message line until the next key.
    pub fn say(&mut self, level: Level, text: impl Into<String>) {
        let text = text.into();
        let at = match (self.started, self.now) {
            (Some(s), Some(n)) => Some(n.saturating_duration_since(s).as_secs_f64()),
            _ => None,
        };
        self.log.push(level, text.clone(), at);
        // an error is not hidden by a later notice of the same batch
        let keep = matches!(self.message, Some((Level::Error, _))) && level != Level::Error;
        if !keep {
            self.message = Some((level, text));
        }
    }

    /// Opens the picker on the current profile.
    fn enter_picker(&mut self) {
        if self.screen != Screen::Picker {
            self.last_view = self.screen;
        }
        self.screen = Screen::Picker;
        self.picker.filter.clear();
        let cur = self.profile_path.clone();
        self.picker.selected = cur
            .and_then(|p| {
                self.picker
                    .visible()
                    .iter()
                    .position(|e| crate::record::same_file(&e.path, &p))
            })
            .unwrap_or(0);
    }

    /// Handles a terminal key event; only presses count (some terminals also report releases
    /// and repeats, which would double every key).
    pub fn on_key(&mut self, key: KeyEvent) -> Vec<Request> {
        if key.kind != KeyEventKind::Press {
            return Vec::new();
        }
        self.message = None;
        self.log.mark_seen();
        if let (Some((c, in_thread)), KeyCode::Char(k)) = (self.panic_key, key.code)
            && c == k
            && self.command.is_none()
        {
            if in_thread {
                let _ = std::thread::Builder::new()
                    .name("tui-test-panic".into())
                    .spawn(|| panic!("injected test panic (worker thread)"));
            } else {
                panic!("injected test panic (main thread)");
            }
        }
        let ctrl_c =
            key.modifiers.contains(KeyModifiers::CONTROL) && key.code == KeyCode::Char('c');
        if ctrl_c && self.command.is_none() {
            if self.overlay == Some(Overlay::Confirm(Confirm::Quit)) || !self.busy() {
                // a second Ctrl-C while asking quits at once
                self.overlay = None;
                self.quit = true;
                return vec![Request::Stop, Request::Quit];
            }
            self.overlay = Some(Overlay::Confirm(Confirm::Quit));
            return Vec::new();
        }
        match self.overlay.clone() {
            // the scroll is clamped to what the last frame can show, so that one key in the
            // other direction always moves
            Some(Overlay::Help { scroll }) => {
                let next = match key.code {
                    KeyCode::Up => Some(scroll.saturating_sub(1)),
                    KeyCode::Down => Some(scroll.saturating_add(1)),
                    KeyCode::PageUp => Some(scroll.saturating_sub(10)),
                    KeyCode::PageDown => Some(scroll.saturating_add(10)),
                    _ => None,
                };
                let max = self
                    .frame_area
                    .map_or(u16::MAX, |a| render::help::max_scroll(self, a));
                self.overlay = next.map(|s| Overlay::Help { scroll: s.min(max) });
                return Vec::new();
            }
            Some(Overlay::Log { scroll }) => {
                let max = self
                    .frame_area
                    .map_or(usize::MAX / 2, |a| render::log::max_scroll(self, a));
                let next = match keys::lookup(Ctx::Log, &key) {
                    Some(Action::SelectPrev) => Some(scroll.saturating_add(1)),
                    Some(Action::SelectNext) => Some(scroll.saturating_sub(1)),
                    Some(Action::Jump(n)) if n < 0 => {
                        Some(scroll.saturating_add(n.unsigned_abs() as usize))
                    }
                    Some(Action::Jump(n)) => Some(scroll.saturating_sub(n as usize)),
                    Some(Action::SelectFirst) => Some(max),
                    Some(Action::SelectLast) => Some(0),
                    Some(Action::Back) => None,
                    _ => Some(scroll),
                };
                self.overlay = next.map(|s| Overlay::Log { scroll: s.min(max) });
                return Vec::new();
            }
            Some(Overlay::Confirm(c)) => {
                self.overlay = None;
                let yes = matches!(
                    key.code,
                    KeyCode::Char('y') | KeyCode::Char('Y') | KeyCode::Enter
                );
                return self.on_confirm(c, yes);
            }
            None => {}
        }
        if self.command.is_some() {
            return self.on_command_key(key);
        }
        if self.screen == Screen::Picker
            && self.review.is_none()
            && let Some(r) = self.on_picker_key(&key)
        {
            return r;
        }
        if self.review.is_some() {
            // the live console's engine keys: say why nothing happens
            let live = match self.screen {
                Screen::Pitcher => Ctx::Pitcher,
                _ => Ctx::Hitter,
            };
            if let Some(b) = keys::refused_in_review(live, &key) {
                let what = b.hint.map_or(b.help, |h| h.1);
                self.say(
                    Level::Warn,
                    format!(
                        "review is read-only: `{}` ({what}) needs the live console",
                        b.key
                    ),
                );
                return Vec::new();
            }
        }
        // review's own key context has neither experiment's keys: ask as its view's
        let view_ctx = match (self.review.is_some(), self.screen) {
            (true, Screen::Pitcher) => Ctx::Pitcher,
            (true, Screen::Hitter) => Ctx::Hitter,
            _ => self.ctx(),
        };
        if keys::lookup(self.ctx(), &key).is_none()
            && let Some((b, view)) = keys::of_other_view(view_ctx, &key)
        {
            // a key of the other experiment: say where it works instead of nothing (in review
            // too: the other view is there)
            let what = b.hint.map_or(b.help, |h| h.1);
            self.say(
                Level::Info,
                format!(
                    "`{}` ({what}) is a {view} key: Tab to the {view} view",
                    b.key
                ),
            );
            return Vec::new();
        }
        let Some(action) = keys::lookup(self.ctx(), &key) else {
            return Vec::new();
        };
        self.on_action(action)
    }

    fn on_confirm(&mut self, c: Confirm, yes: bool) -> Vec<Request> {
        match (c, yes) {
            (Confirm::Quit, true) => {
                self.quit = true;
                vec![Request::Stop, Request::Quit]
            }
            (Confirm::Quit, false) => {
                self.say(Level::Info, "quit cancelled: the work goes on");
                Vec::new()
            }
            (Confirm::Reset { .. }, true) => vec![Request::Script("reset".into())],
            (Confirm::Reset { .. }, false) => {
                self.say(Level::Info, "reset cancelled: the hits are kept");
                Vec::new()
            }
            (Confirm::Reopen { line, screen, .. }, true) => {
                self.picker.filter.clear();
                self.screen = screen;
                self.last_view = screen;
                vec![Request::Script(line)]
            }
            (Confirm::Reopen { line, screen, .. }, false) => {
                self.picker.filter.clear();
                self.screen = screen;
                self.last_view = screen;
                let name = line.trim_start_matches("profile ").to_string();
                self.say(
                    Level::Info,
                    format!("kept the current session of {name} (not reopened)"),
                );
                Vec::new()
            }
        }
    }

    fn on_action(&mut self, action: Action) -> Vec<Request> {
        match action {
            Action::Help => self.overlay = Some(Overlay::Help { scroll: 0 }),
            Action::Log => self.overlay = Some(Overlay::Log { scroll: 0 }),
            Action::Quit => {
                if self.busy() {
                    self.overlay = Some(Overlay::Confirm(Confirm::Quit));
                } else {
                    self.quit = true;
                    return vec![Request::Quit];
                }
            }
            Action::Stop => {
                if self.review.is_none() {
                    return vec![Request::Stop];
                }
            }
            Action::CommandLine => {
                if self.review.is_some() {
                    self.say(Level::Warn, "review mode is read-only: no commands");
                } else {
                    self.command = Some(CommandLine::default());
                }
            }
            Action::NextView => {
                let next = match self.screen {
                    Screen::Hitter => Screen::Pitcher,
                    Screen::Pitcher if self.review.is_some() => Screen::Hitter,
                    Screen::Pitcher => Screen::Picker,
                    Screen::Picker => Screen::Hitter,
                };
                if next == Screen::Picker {
                    self.enter_picker();
                } else {
                    self.screen = next;
                    self.last_view = next;
                }
            }
            Action::Picker => {
                if self.review.is_none() {
                    self.enter_picker();
                }
            }
            Action::Tab(n) => self.on_panel_key(usize::from(n)),
            Action::SelectPrev
            | Action::SelectNext
            | Action::SelectFirst
            | Action::SelectLast
            | Action::Jump(_) => {
                return self.on_select(action);
            }
            Action::Send(line) => return vec![Request::Script(line.to_string())],
            Action::Prompt(line) => {
                let mut cl = CommandLine::with(line);
                // "change a limit and re-solve" (warm-started from the last iterate)
                if self.screen == Screen::Pitcher && line.starts_with("set ") {
                    cl.then = Some("solve");
                }
                self.command = Some(cl);
            }
            Action::Reset => {
                let hits = self.hitter.hits.len();
                if hits == 0 {
                    return vec![Request::Script("reset".into())];
                }
                self.overlay = Some(Overlay::Confirm(Confirm::Reset { hits }));
            }
            Action::ToggleExact => {
                let on = if self.pitcher.exact { "off" } else { "on" };
                return vec![Request::Script(format!("set exact {on}"))];
            }
            Action::Open | Action::Back => {}
            Action::Export => {
                if self.review.is_some() {
                    let topic = match self.screen {
                        Screen::Pitcher => "/pitcher/iterate",
                        _ => "/hitter/hit",
                    };
                    return vec![Request::ReviewExport(topic)];
                }
            }
        }
        Vec::new()
    }

    /// A panel key (`1`–`7`, `n` from 0). Compact layout: that panel. Wide layout (the last
    /// frame's size): that panel alone, and the same key again all panels; each time the
    /// message line says which, and how to go back.
    fn on_panel_key(&mut self, n: usize) {
        let (i, view, names) = match self.screen {
            Screen::Hitter => (0, "hitter", &HITTER_TABS[..]),
            Screen::Pitcher => (1, "pitcher", &PITCHER_TABS[..]),
            Screen::Picker => return,
        };
        let Some(name) = names.get(n) else {
            self.say(
                Level::Info,
                format!("`{}`: the {view} view has panels 1-{}", n + 1, names.len()),
            );
            return;
        };
        if !self.frame_area.is_some_and(render::wide) {
            self.tab[i] = n;
            return;
        }
        let k = n + 1;
        if self.alone[i] && self.tab[i] == n {
            self.alone[i] = false;
            self.say(
                Level::Info,
                format!("all panels of the {view} view: `{k}` shows {name} alone"),
            );
        } else {
            self.alone[i] = true;
            self.tab[i] = n;
            self.say(
                Level::Info,
                format!("{name} alone: `{k}` again shows all panels"),
            );
        }
    }

    fn on_select(&mut self, action: Action) -> Vec<Request> {
        if let Some(t) = &mut self.review {
            let last = t.steps.saturating_sub(1);
            let step = match action {
                Action::SelectPrev => t.step.saturating_sub(1),
                Action::SelectNext => (t.step + 1).min(last),
                Action::SelectFirst => 0,
                Action::Jump(n) if n < 0 => t.step.saturating_sub(n.unsigned_abs() as usize),
                Action::Jump(n) => (t.step + n as usize).min(last),
                _ => last,
            };
            return if step != t.step || t.steps > 0 {
                vec![Request::ReviewStep(step)]
            } else {
                Vec::new()
            };
        }
        let pick = |cur: usize, n: usize| match action {
            Action::SelectPrev => cur.saturating_sub(1),
            Action::SelectNext => (cur + 1).min(n - 1),
            Action::SelectFirst => 0,
            _ => n - 1,
        };
        match self.screen {
            Screen::Hitter => {
                let n = self.hitter.hits.len();
                if n == 0 {
                    return Vec::new();
                }
                let next = pick(self.current_hit().unwrap_or(0), n);
                // Selecting the newest hit follows new hits again.
                self.selected_hit = if next == n - 1 { None } else { Some(next) };
            }
            Screen::Pitcher => {
                let n = self.pitcher.progress.len();
                if n == 0 {
                    return Vec::new();
                }
                let next = pick(self.selected_iteration.unwrap_or(n - 1).min(n - 1), n);
                self.selected_iteration = if next == n - 1 { None } else { Some(next) };
            }
            Screen::Picker => {
                let n = self.picker.visible().len();
                if n == 0 {
                    return Vec::new();
                }
                self.picker.selected = pick(self.picker.selected.min(n - 1), n);
            }
        }
        self.prepare_selection();
        Vec::new()
    }

    /// What reopening the current profile would discard (`None`: nothing).
    fn work_of_current(&self, kind: ProfileKind) -> Option<String> {
        match kind {
            ProfileKind::Bat if !self.hitter.hits.is_empty() => {
                Some(format!("its {} hit(s) and the fit", self.hitter.hits.len()))
            }
            ProfileKind::Pitcher => {
                let mut w = Vec::new();
                if self.pitcher.solution.is_some() || !self.pitcher.progress.is_empty() {
                    w.push("its solution");
                }
                if self.pitcher.limits_changed {
                    w.push("the changed limits");
                }
                if self.pitcher.throws > 0 {
                    w.push("its throws");
                }
                (!w.is_empty()).then(|| w.join(" and "))
            }
            ProfileKind::Bat => None,
        }
    }

    /// Picker keys: typing filters, Enter opens, Esc goes back. `None` = not handled here.
    fn on_picker_key(&mut self, key: &KeyEvent) -> Option<Vec<Request>> {
        if key.modifiers.contains(KeyModifiers::CONTROL) {
            return None;
        }
        match key.code {
            KeyCode::Char(c) if c != '?' && c != ':' => {
                self.picker.filter.push(c);
                self.picker.selected = 0;
                Some(Vec::new())
            }
            KeyCode::Backspace => {
                self.picker.filter.pop();
                self.picker.selected = 0;
                Some(Vec::new())
            }
            KeyCode::Esc => {
                if !self.picker.filter.is_empty() {
                    self.picker.filter.clear();
                } else {
                    self.screen = self.last_view;
                }
                Some(Vec::new())
            }
            KeyCode::Enter => {
                let Some(e) = self.picker.current().cloned() else {
                    let f = self.picker.filter.clone();
                    self.say(
                        Level::Warn,
                        format!("no profile matches `{f}`: Backspace or Esc clears the filter"),
                    );
                    return Some(Vec::new());
                };
                if let Err(err) = &e.summary {
                    let msg = format!("{} cannot be opened: {err}", e.name);
                    self.say(Level::Error, msg);
                    return Some(Vec::new());
                }
                let line = format!("profile {}", e.name);
                let screen = match e.kind {
                    ProfileKind::Bat => Screen::Hitter,
                    ProfileKind::Pitcher => Screen::Pitcher,
                };
                let is_current = self
                    .profile_path
                    .as_ref()
                    .is_some_and(|p| crate::record::same_file(&e.path, p));
                if is_current && let Some(what) = self.work_of_current(e.kind) {
                    self.overlay = Some(Overlay::Confirm(Confirm::Reopen { line, what, screen }));
                    return Some(Vec::new());
                }
                self.picker.filter.clear();
                self.screen = screen;
                self.last_view = screen;
                Some(vec![Request::Script(line)])
            }
            _ => None,
        }
    }

    fn on_command_key(&mut self, key: KeyEvent) -> Vec<Request> {
        let Some(cl) = self.command.as_mut() else {
            return Vec::new();
        };
        if key.modifiers.contains(KeyModifiers::CONTROL) {
            match key.code {
                KeyCode::Char('c') => self.command = None,
                KeyCode::Char('u') => {
                    cl.text.clear();
                    cl.cursor = 0;
                }
                KeyCode::Char('a') => cl.cursor = 0,
                KeyCode::Char('e') => cl.cursor = cl.text.chars().count(),
                _ => {}
            }
            return Vec::new();
        }
        match key.code {
            KeyCode::Esc => self.command = None,
            KeyCode::Enter => {
                let line = cl.text.trim().to_string();
                let then = cl.then;
                self.command = None;
                if !line.is_empty() {
                    if self.history.last() != Some(&line) {
                        self.history.push(line.clone());
                    }
                    // the console's own commands (CONSOLE_COMMANDS, with their aliases), a
                    // comment after them ignored as in the script language
                    match line.split('#').next().unwrap_or("").trim() {
                        "q" | "quit" => return self.on_action(Action::Quit),
                        "help" | "?" => return self.on_action(Action::Help),
                        "log" | "messages" => return self.on_action(Action::Log),
                        _ => {}
                    }
                    if let Some(e) = console_error(&line) {
                        self.say(Level::Error, e);
                        return Vec::new();
                    }
                    // one script of two lines: the second runs only if the first succeeds
                    return vec![Request::Script(match then {
                        Some(t) => format!("{line}\n{t}"),
                        None => line,
                    })];
                }
            }
            KeyCode::Char(c) => {
                let at = cl.byte(cl.cursor);
                cl.text.insert(at, c);
                cl.cursor += 1;
            }
            KeyCode::Backspace => {
                if cl.cursor > 0 {
                    cl.cursor -= 1;
                    let at = cl.byte(cl.cursor);
                    cl.text.remove(at);
                } else if cl.text.is_empty() {
                    self.command = None;
                }
            }
            KeyCode::Delete if cl.cursor < cl.text.chars().count() => {
                let at = cl.byte(cl.cursor);
                cl.text.remove(at);
            }
            KeyCode::Left => cl.cursor = cl.cursor.saturating_sub(1),
            KeyCode::Right => cl.cursor = (cl.cursor + 1).min(cl.text.chars().count()),
            KeyCode::Home => cl.cursor = 0,
            KeyCode::End => cl.cursor = cl.text.chars().count(),
            KeyCode::Up | KeyCode::Down => {
                let n = self.history.len();
                if n == 0 {
                    return Vec::new();
                }
                let pos = match (key.code, cl.history_pos) {
                    (KeyCode::Up, None) => n - 1,
                    (KeyCode::Up, Some(p)) => p.saturating_sub(1),
                    (_, None) => return Vec::new(),
                    (_, Some(p)) => {
                        if p + 1 >= n {
                            *cl = CommandLine::default();
                            return Vec::new();
                        }
                        p + 1
                    }
                };
                *cl = CommandLine::with(&self.history[pos]);
                cl.history_pos = Some(pos);
            }
            _ => {}
        }
        Vec::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ratatui::crossterm::event::KeyEventState;

    fn press(code: KeyCode) -> KeyEvent {
        KeyEvent {
            code,
            modifiers: KeyModifiers::NONE,
            kind: KeyEventKind::Press,
            state: KeyEventState::NONE,
        }
    }

    fn ctrl_c() -> KeyEvent {
        KeyEvent {
            modifiers: KeyModifiers::CONTROL,
            ..press(KeyCode::Char('c'))
        }
    }

    /// An app at the design size, drawn once (the runner's part: the frame's size).
    fn app_80x24() -> App {
        App {
            frame_area: Some(Rect::new(0, 0, 80, 24)),
            ..Default::default()
        }
    }

    fn log_scroll(app: &App) -> usize {
        match app.overlay {
            Some(Overlay::Log { scroll }) => scroll,
            ref o => panic!("log not open: {o:?}"),
        }
    }

    #[test]
    fn log_scroll_stays_in_range_so_the_other_way_always_moves() {
        let mut app = app_80x24();
        for i in 0..37 {
            app.say(Level::Info, format!("notice {i}"));
        }
        let max = render::log::max_scroll(&app, app.frame_area.unwrap());
        assert!(max > 10, "{max}");
        app.on_key(press(KeyCode::Char('L')));
        // Home: the oldest line on top; Down and PgDn move from there at once
        app.on_key(press(KeyCode::Home));
        assert_eq!(log_scroll(&app), max);
        app.on_key(press(KeyCode::Up));
        assert_eq!(log_scroll(&app), max);
        app.on_key(press(KeyCode::Down));
        assert_eq!(log_scroll(&app), max - 1);
        app.on_key(press(KeyCode::Home));
        app.on_key(press(KeyCode::PageDown));
        assert_eq!(log_scroll(&app), max - 10);
        // PgUp past the top from the bottom, then one PgDn
        app.on_key(press(KeyCode::End));
        for _ in 0..3 {
            app.on_key(press(KeyCode::PageUp));
        }
        assert_eq!(log_scroll(&app), max);
        app.on_key(press(KeyCode::PageDown));
        assert_eq!(log_scroll(&app), max - 10);
        // past the bottom
        app.on_key(press(KeyCode::End));
        app.on_key(press(KeyCode::Down));
        app.on_key(press(KeyCode::PageDown));
        app.on_key(press(KeyCode::Up));
        assert_eq!(log_scroll(&app), 1);
    }

    #[test]
    fn help_scroll_stays_in_range_so_up_moves_after_too_many_downs() {
        let mut app = app_80x24();
        let max = render::help::max_scroll(&app, app.frame_area.unwrap());
        assert!(max > 0 && max < 15, "{max}");
        app.on_key(press(KeyCode::Char('?')));
        for _ in 0..15 {
            app.on_key(press(KeyCode::Down));
        }
        assert_eq!(app.overlay, Some(Overlay::Help { scroll: max }));
        app.on_key(press(KeyCode::Up));
        assert_eq!(app.overlay, Some(Overlay::Help { scroll: max - 1 }));
        app.on_key(press(KeyCode::PageDown));
        assert_eq!(app.overlay, Some(Overlay::Help { scroll: max }));
        // past the top
        for _ in 0..3 {
            app.on_key(press(KeyCode::PageUp));
        }
        app.on_key(press(KeyCode::Up));
        app.on_key(press(KeyCode::Down));
        assert_eq!(app.overlay, Some(Overlay::Help { scroll: 1 }));
    }

    #[test]
    fn an_unknown_command_lists_the_consoles_own_too() {
        let mut app = App::default();
        for c in ":foo 3".chars() {
            app.on_key(press(KeyCode::Char(c)));
        }
        assert!(app.on_key(press(KeyCode::Enter)).is_empty());
        let (level, text) = app.message.clone().expect("an error");
        assert_eq!(level, Level::Error);
        assert!(
            text.starts_with("command line:1:1: unknown command `foo`: expected one of profile,")
                && text.ends_with("rig, expect, log, help, quit"),
            "{text}"
        );
        // a console command takes nothing after it
        assert_eq!(
            console_error("log 3").as_deref(),
            Some("command line:1:5: expected the end of the line after `log`, found `3`")
        );
        // script lines go to the script language
        for line in ["swing 3", "expect swings == 1", "# a comment", "swing x"] {
            assert_eq!(console_error(line), None, "{line}");
        }
    }

    #[test]
    fn releases_are_ignored() {
        let mut app = App::default();
        let mut k = press(KeyCode::Char('s'));
        k.kind = KeyEventKind::Release;
        assert!(app.on_key(k).is_empty());
        k.kind = KeyEventKind::Repeat;
        assert!(app.on_key(k).is_empty());
        assert_eq!(
            app.on_key(press(KeyCode::Char('s'))),
            vec![Request::Script("swing".into())]
        );
    }

    #[test]
    fn command_line_edits_and_sends() {
        let mut app = App::default();
        app.on_key(press(KeyCode::Char(':')));
        for c in "swing 3".chars() {
            app.on_key(press(KeyCode::Char(c)));
        }
        app.on_key(press(KeyCode::Left));
        app.on_key(press(KeyCode::Backspace)); // removes the space
        app.on_key(press(KeyCode::Char(' ')));
        let r = app.on_key(press(KeyCode::Enter));
        assert_eq!(r, vec![Request::Script("swing 3".into())]);
        assert!(app.command.is_none());
        // history
        app.on_key(press(KeyCode::Char(':')));
        app.on_key(press(KeyCode::Up));
        assert_eq!(
            app.command.as_ref().map(|c| c.text.as_str()),
            Some("swing 3")
        );
        app.on_key(press(KeyCode::Esc));
        assert!(app.command.is_none());
        // a prompt key pre-fills
        app.on_key(press(KeyCode::Char('h')));
        assert_eq!(app.command.as_ref().map(|c| c.text.as_str()), Some("hit "));
        app.on_key(press(KeyCode::Esc));
        // the pitcher's limit prompt re-solves after the change
        app.screen = Screen::Pitcher;
        app.on_key(press(KeyCode::Char('l')));
        for c in "5".chars() {
            app.on_key(press(KeyCode::Char(c)));
        }
        assert_eq!(
            app.on_key(press(KeyCode::Enter)),
            vec![Request::Script("set qmax 5\nsolve".into())]
        );
        // `:log` opens the log
        app.on_key(press(KeyCode::Char(':')));
        for c in "log".chars() {
            app.on_key(press(KeyCode::Char(c)));
        }
        assert!(app.on_key(press(KeyCode::Enter)).is_empty());
        assert_eq!(app.overlay, Some(Overlay::Log { scroll: 0 }));
        app.on_key(press(KeyCode::Up));
        assert_eq!(app.overlay, Some(Overlay::Log { scroll: 1 }));
        app.on_key(press(KeyCode::Esc));
        assert_eq!(app.overlay, None);
        // with a comment after it, as in a script, it is still the console's own command
        app.on_key(press(KeyCode::Char(':')));
        for c in " log   # what happened".chars() {
            app.on_key(press(KeyCode::Char(c)));
        }
        assert!(app.on_key(press(KeyCode::Enter)).is_empty());
        assert_eq!(app.overlay, Some(Overlay::Log { scroll: 0 }));
    }

    #[test]
    fn quit_asks_while_busy_and_a_second_ctrl_c_forces_it() {
        let mut app = App {
            screen: Screen::Pitcher,
            ..Default::default()
        };
        app.pitcher.solving = true;
        assert!(app.on_key(press(KeyCode::Char('q'))).is_empty());
        assert!(app.overlay == Some(Overlay::Confirm(Confirm::Quit)) && !app.quit);
        assert!(app.on_key(press(KeyCode::Char('n'))).is_empty());
        assert!(!app.quit);
        app.on_key(press(KeyCode::Char('q')));
        assert_eq!(
            app.on_key(press(KeyCode::Char('y'))),
            vec![Request::Stop, Request::Quit]
        );
        assert!(app.quit);
        // Ctrl-C asks while busy, a second one quits
        let mut busy = App::default();
        busy.activity.busy = true;
        assert!(busy.on_key(ctrl_c()).is_empty());
        assert!(!busy.quit);
        assert_eq!(busy.on_key(ctrl_c()), vec![Request::Stop, Request::Quit]);
        assert!(busy.quit);
        let mut idle = App::default();
        assert_eq!(idle.on_key(press(KeyCode::Char('q'))), vec![Request::Quit]);
        let mut idle = App::default();
        assert_eq!(idle.on_key(ctrl_c()), vec![Request::Stop, Request::Quit]);
    }

    #[test]
    fn stop_key_and_reset_asks() {
        let mut app = App::default();
        assert_eq!(app.on_key(press(KeyCode::Char('x'))), vec![Request::Stop]);
        assert_eq!(app.on_key(press(KeyCode::Esc)), vec![Request::Stop]);
        // nothing to lose: reset at once
        assert_eq!(
            app.on_key(press(KeyCode::Char('r'))),
            vec![Request::Script("reset".into())]
        );
        app.hitter.hits.push(Default::default());
        assert!(app.on_key(press(KeyCode::Char('r'))).is_empty());
        assert_eq!(
            app.overlay,
            Some(Overlay::Confirm(Confirm::Reset { hits: 1 }))
        );
        assert!(app.on_key(press(KeyCode::Char('n'))).is_empty());
        assert!(app.overlay.is_none());
        app.on_key(press(KeyCode::Char('r')));
        assert_eq!(
            app.on_key(press(KeyCode::Char('y'))),
            vec![Request::Script("reset".into())]
        );
    }

    #[test]
    fn messages_go_to_the_log() {
        let mut app = App::default();
        app.say(Level::Error, "first, an error");
        app.say(Level::Info, "then a notice");
        // the error keeps the message line; both are in the log
        assert_eq!(app.message.as_ref().map(|m| m.0), Some(Level::Error));
        assert_eq!(app.log.len(), 2);
        assert_eq!(app.log.unseen(), 2);
        app.on_key(press(KeyCode::Char('?')));
        assert!(app.message.is_none());
        assert_eq!(app.log.unseen(), 0);
    }

    #[test]
    fn review_timeline_keys() {
        let mut app = App {
            review: Some(Timeline {
                step: 45,
                steps: 50,
                ..Default::default()
            }),
            ..Default::default()
        };
        assert_eq!(
            app.on_key(press(KeyCode::PageDown)),
            vec![Request::ReviewStep(49)]
        );
        assert_eq!(
            app.on_key(press(KeyCode::PageUp)),
            vec![Request::ReviewStep(35)]
        );
        assert_eq!(
            app.on_key(press(KeyCode::Left)),
            vec![Request::ReviewStep(44)]
        );
        assert_eq!(
            app.on_key(press(KeyCode::Home)),
            vec![Request::ReviewStep(0)]
        );
        assert_eq!(
            app.on_key(press(KeyCode::End)),
            vec![Request::ReviewStep(49)]
        );
        // review is read-only: no command line, no stop, no engine key; each says so once
        for (k, screen) in [
            (':', Screen::Hitter),
            ('x', Screen::Hitter),
            ('P', Screen::Hitter),
            ('s', Screen::Hitter),
            ('s', Screen::Pitcher),
            ('t', Screen::Pitcher),
            ('i', Screen::Pitcher),
        ] {
            app.screen = screen;
            let logged = app.log.len();
            assert!(app.on_key(press(KeyCode::Char(k))).is_empty(), "{k}");
            assert!(app.command.is_none() && app.overlay.is_none(), "{k}");
            assert_eq!(app.screen, screen, "{k}");
            let msg = app.message.clone().map(|m| m.1).unwrap_or_default();
            assert!(
                msg.starts_with(&format!("review is read-only: `{k}")),
                "{k}: {msg}"
            );
            assert_eq!(app.log.len(), logged + 1, "{k}: one message");
        }
        assert_eq!(
            app.message.as_ref().map(|m| m.1.as_str()),
            Some("review is read-only: `i` (step) needs the live console")
        );
        // review's own keys still work, and say nothing
        assert_eq!(
            app.on_key(press(KeyCode::Home)),
            vec![Request::ReviewStep(0)]
        );
        assert!(app.message.is_none());
    }

    #[test]
    fn a_key_of_the_other_experiment_says_where_it_works() {
        let mut app = App::new(Theme::monochrome());
        app.screen = Screen::Pitcher;
        for k in ['a', 'r', 'h'] {
            assert!(app.on_key(press(KeyCode::Char(k))).is_empty(), "{k}");
            assert!(app.overlay.is_none(), "{k}: no question");
            let msg = app.message.clone().map(|m| m.1).unwrap_or_default();
            assert!(
                msg.starts_with(&format!("`{k}` ("))
                    && msg.ends_with("is a hitter key: Tab to the hitter view"),
                "{k}: {msg}"
            );
        }
        app.screen = Screen::Hitter;
        assert!(app.on_key(press(KeyCode::Char('t'))).is_empty());
        let msg = app.message.clone().map(|m| m.1).unwrap_or_default();
        assert_eq!(msg, "`t` (throw) is a pitcher key: Tab to the pitcher view");
        // a key of this view still does its work
        assert!(!app.on_key(press(KeyCode::Char('s'))).is_empty());
        // in review too
        app.review = Some(Timeline::default());
        app.screen = Screen::Pitcher;
        app.message = None;
        assert!(app.on_key(press(KeyCode::Char('a'))).is_empty());
        let msg = app.message.clone().map(|m| m.1).unwrap_or_default();
        assert!(
            msg.ends_with("is a hitter key: Tab to the hitter view"),
            "{msg}"
        );
    }

    fn entries() -> Vec<PickerEntry> {
        vec![
            PickerEntry {
                kind: ProfileKind::Bat,
                name: "bats/wood-rod".into(),
                path: "profiles/bats/wood-rod.toml".into(),
                summary: Ok("1.0 m wood".into()),
            },
            PickerEntry {
                kind: ProfileKind::Bat,
                name: "bats/broken".into(),
                path: "profiles/bats/broken.toml".into(),
                summary: Err("broken.toml:3: key `x`".into()),
            },
            PickerEntry {
                kind: ProfileKind::Pitcher,
                name: "pitchers/dlr".into(),
                path: "profiles/pitchers/dlr.toml".into(),
                summary: Ok("Q_max 3.7".into()),
            },
        ]
    }

    #[test]
    fn picker_filters_opens_and_clears_the_filter() {
        let mut app = App::default();
        app.picker.entries = entries();
        app.on_key(press(KeyCode::Char('P')));
        assert_eq!(app.screen, Screen::Picker);
        for c in "pit".chars() {
            app.on_key(press(KeyCode::Char(c)));
        }
        assert_eq!(app.picker.visible().len(), 1);
        let r = app.on_key(press(KeyCode::Enter));
        assert_eq!(r, vec![Request::Script("profile pitchers/dlr".into())]);
        assert_eq!(app.screen, Screen::Pitcher);
        assert!(app.picker.filter.is_empty(), "the filter is cleared");
        // a broken profile gives a message, no request
        app.screen = Screen::Picker;
        app.picker.filter = "broken".into();
        assert!(app.on_key(press(KeyCode::Enter)).is_empty());
        assert!(matches!(app.message, Some((Level::Error, _))));
        // no match: a message, not silence
        app.picker.filter = "zzz".into();
        assert!(app.on_key(press(KeyCode::Enter)).is_empty());
        assert!(matches!(app.message, Some((Level::Warn, _))));
    }

    #[test]
    fn picker_starts_on_the_current_profile_and_asks_before_reopening() {
        let mut app = App {
            screen: Screen::Pitcher,
            profile_path: Some("profiles/pitchers/dlr.toml".into()),
            ..Default::default()
        };
        app.picker.entries = entries();
        app.on_key(press(KeyCode::Char('P')));
        assert_eq!(
            app.picker.current().map(|e| e.name.as_str()),
            Some("pitchers/dlr")
        );
        // nothing to lose: reopens at once
        assert_eq!(
            app.on_key(press(KeyCode::Enter)),
            vec![Request::Script("profile pitchers/dlr".into())]
        );
        app.pitcher.limits_changed = true;
        app.on_key(press(KeyCode::Char('P')));
        assert!(app.on_key(press(KeyCode::Enter)).is_empty());
        assert!(matches!(
            app.overlay,
            Some(Overlay::Confirm(Confirm::Reopen { .. }))
        ));
        // no: back to the view, the work kept
        assert!(app.on_key(press(KeyCode::Char('n'))).is_empty());
        assert_eq!(app.screen, Screen::Pitcher);
        app.on_key(press(KeyCode::Char('P')));
        app.on_key(press(KeyCode::Enter));
        assert_eq!(
            app.on_key(press(KeyCode::Char('y'))),
            vec![Request::Script("profile pitchers/dlr".into())]
        );
    }
}
