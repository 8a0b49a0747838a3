//! The console's state and its key handling. Pure: a key goes in, [`Request`]s come out; the
//! runner (or a test) carries them out against the engine.

use super::keys::{self, Action, Ctx};
use super::theme::Theme;
use super::view::{HitterView, PitcherView};
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};
use std::path::PathBuf;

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
    /// Cancel the running solve.
    Cancel,
    /// Quit (the runner cancels a running solve and finishes the recording).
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

/// Severity of a message in the bottom bar / log.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    Info,
    Warn,
    Error,
}

/// Review-mode timeline.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Timeline {
    pub step: usize,
    pub steps: usize,
    /// What the current step is ("hit 3 of 9", "iteration 12 of 40").
    pub label: String,
    pub file: String,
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
    /// Selected hit; `None` follows the newest.
    pub selected_hit: Option<usize>,
    /// Scroll position in the iteration list; `None` follows the newest.
    pub selected_iteration: Option<usize>,
    /// Panel shown in compact layouts, per screen (hitter, pitcher).
    pub tab: [usize; 2],
    pub command: Option<CommandLine>,
    pub history: Vec<String>,
    pub help: bool,
    pub confirm_quit: bool,
    /// The message in the bottom bar (cleared by the next key).
    pub message: Option<(Level, String)>,
    pub recording: Option<String>,
    /// The live server's status (`live :8765 · 1 viewer`), when serving.
    pub live: Option<String>,
    pub review: Option<Timeline>,
    pub quit: bool,
    /// Test hook (`SWINGLAB_TUI_TEST_PANIC=KEY[:thread]`): this key panics, on the main thread
    /// or in a spawned thread, so tests can check that a panic restores the terminal and
    /// leaves a readable recording.
    pub panic_key: Option<(char, bool)>,
}

/// Number of tabs of the compact layouts.
pub const HITTER_TABS: [&str; 4] = ["Cost", "Spectrum", "Signals", "Hits"];
pub const PITCHER_TABS: [&str; 6] = ["Torque", "q̇m", "Power", "Arm", "Margins", "Solver"];

impl App {
    pub fn new(theme: Theme) -> Self {
        Self {
            theme,
            ..Default::default()
        }
    }

    /// The key context of the current screen.
    pub fn ctx(&self) -> Ctx {
        if self.review.is_some() {
            return Ctx::Review;
        }
        match self.screen {
            Screen::Picker => Ctx::Picker,
            Screen::Hitter => Ctx::Hitter,
            Screen::Pitcher => Ctx::Pitcher,
        }
    }

    /// The hit whose signals are shown.
    pub fn current_hit(&self) -> Option<usize> {
        let n = self.hitter.hits.len();
        if n == 0 {
            return None;
        }
        Some(self.selected_hit.unwrap_or(n - 1).min(n - 1))
    }

    /// Shows a message in the bottom bar.
    pub fn say(&mut self, level: Level, text: impl Into<String>) {
        self.message = Some((level, text.into()));
    }

    /// Handles a terminal key event; only presses count (some terminals also report releases
    /// and repeats, which would double every key).
    pub fn on_key(&mut self, key: KeyEvent) -> Vec<Request> {
        if key.kind != KeyEventKind::Press {
            return Vec::new();
        }
        self.message = None;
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
        if self.help {
            self.help = false;
            return Vec::new();
        }
        if self.confirm_quit {
            self.confirm_quit = false;
            return match key.code {
                KeyCode::Char('y') | KeyCode::Char('Y') | KeyCode::Enter => {
                    self.quit = true;
                    vec![Request::Cancel, Request::Quit]
                }
                _ => {
                    self.say(Level::Info, "quit cancelled");
                    Vec::new()
                }
            };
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
        let Some(action) = keys::lookup(self.ctx(), &key) else {
            return Vec::new();
        };
        self.on_action(action)
    }

    fn on_action(&mut self, action: Action) -> Vec<Request> {
        match action {
            Action::Help => self.help = true,
            Action::Quit => {
                if self.pitcher.solving {
                    self.confirm_quit = true;
                } else {
                    self.quit = true;
                    return vec![Request::Quit];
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
                self.screen = match self.screen {
                    Screen::Hitter => Screen::Pitcher,
                    Screen::Pitcher if self.review.is_some() => Screen::Hitter,
                    Screen::Pitcher => Screen::Picker,
                    Screen::Picker => Screen::Hitter,
                };
                if self.screen != Screen::Picker {
                    self.last_view = self.screen;
                }
            }
            Action::Picker => {
                if self.review.is_none() {
                    self.screen = Screen::Picker;
                }
            }
            Action::Tab(n) => {
                let (i, max) = match self.screen {
                    Screen::Hitter => (0, HITTER_TABS.len()),
                    Screen::Pitcher => (1, PITCHER_TABS.len()),
                    Screen::Picker => return Vec::new(),
                };
                if usize::from(n) < max {
                    self.tab[i] = usize::from(n);
                }
            }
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
            Action::Cancel => {
                if self.pitcher.solving {
                    return vec![Request::Cancel];
                }
            }
            Action::ToggleExact => {
                let on = if self.pitcher.exact { "off" } else { "on" };
                return vec![Request::Script(format!("set exact {on}"))];
            }
            Action::Open => {}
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
        match self.screen {
            Screen::Hitter => {
                let n = self.hitter.hits.len();
                if n == 0 {
                    return Vec::new();
                }
                let cur = self.current_hit().unwrap_or(0);
                let next = match action {
                    Action::SelectPrev => cur.saturating_sub(1),
                    Action::SelectNext => (cur + 1).min(n - 1),
                    Action::SelectFirst => 0,
                    _ => n - 1,
                };
                // Selecting the newest hit follows new hits again.
                self.selected_hit = if next == n - 1 { None } else { Some(next) };
            }
            Screen::Pitcher => {
                let n = self.pitcher.progress.len();
                if n == 0 {
                    return Vec::new();
                }
                let cur = self.selected_iteration.unwrap_or(n - 1).min(n - 1);
                let next = match action {
                    Action::SelectPrev => cur.saturating_sub(1),
                    Action::SelectNext => (cur + 1).min(n - 1),
                    Action::SelectFirst => 0,
                    _ => n - 1,
                };
                self.selected_iteration = if next == n - 1 { None } else { Some(next) };
            }
            Screen::Picker => {
                let n = self.picker.visible().len();
                if n == 0 {
                    return Vec::new();
                }
                let cur = self.picker.selected.min(n - 1);
                self.picker.selected = match action {
                    Action::SelectPrev => cur.saturating_sub(1),
                    Action::SelectNext => (cur + 1).min(n - 1),
                    Action::SelectFirst => 0,
                    _ => n - 1,
                };
            }
        }
        Vec::new()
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
                let vis = self.picker.visible();
                let Some(e) = vis.get(self.picker.selected.min(vis.len().saturating_sub(1))) else {
                    return Some(Vec::new());
                };
                if let Err(err) = &e.summary {
                    let msg = format!("{} cannot be opened: {err}", e.name);
                    self.say(Level::Error, msg);
                    return Some(Vec::new());
                }
                let line = format!("profile {}", e.name);
                let kind = e.kind;
                self.screen = match kind {
                    ProfileKind::Bat => Screen::Hitter,
                    ProfileKind::Pitcher => Screen::Pitcher,
                };
                self.last_view = self.screen;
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
                    if line == "q" || line == "quit" {
                        return self.on_action(Action::Quit);
                    }
                    if line == "help" || line == "?" {
                        self.help = true;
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
    }

    #[test]
    fn quit_asks_while_solving() {
        let mut app = App {
            screen: Screen::Pitcher,
            ..Default::default()
        };
        app.pitcher.solving = true;
        assert!(app.on_key(press(KeyCode::Char('q'))).is_empty());
        assert!(app.confirm_quit && !app.quit);
        assert!(app.on_key(press(KeyCode::Char('n'))).is_empty());
        assert!(!app.quit);
        app.on_key(press(KeyCode::Char('q')));
        assert_eq!(
            app.on_key(press(KeyCode::Char('y'))),
            vec![Request::Cancel, Request::Quit]
        );
        assert!(app.quit);
        let mut idle = App::default();
        assert_eq!(idle.on_key(press(KeyCode::Char('q'))), vec![Request::Quit]);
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
        // review is read-only: no command line
        assert!(app.on_key(press(KeyCode::Char(':'))).is_empty());
        assert!(app.command.is_none());
    }

    #[test]
    fn picker_filters_and_opens() {
        let mut app = App {
            screen: Screen::Picker,
            ..Default::default()
        };
        app.picker.entries = vec![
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
        ];
        for c in "pit".chars() {
            app.on_key(press(KeyCode::Char(c)));
        }
        assert_eq!(app.picker.visible().len(), 1);
        let r = app.on_key(press(KeyCode::Enter));
        assert_eq!(r, vec![Request::Script("profile pitchers/dlr".into())]);
        assert_eq!(app.screen, Screen::Pitcher);
        // a broken profile gives a message, no request
        app.screen = Screen::Picker;
        app.picker.filter = "broken".into();
        assert!(app.on_key(press(KeyCode::Enter)).is_empty());
        assert!(matches!(app.message, Some((Level::Error, _))));
    }
}
