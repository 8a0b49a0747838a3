//! The key map: one table, from which the dispatcher, the `?` help overlay, the hint bar and
//! the key table of `docs/tui.md` ([`markdown_table`], checked by tests/tui_docs.rs) are made,
//! so keys, help and docs cannot disagree (as bottom generates its help).
//!
//! Every engine action is a line of the script language: a key either sends that line as is
//! (`Send`) or opens the `:` command line pre-filled with it (`Prompt`), so the console issues
//! exactly the commands a script would.

use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

/// Where a binding applies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ctx {
    /// Everywhere (unless a text input or an overlay has focus).
    Global,
    /// The hitter view.
    Hitter,
    /// The pitcher view.
    Pitcher,
    /// The profile picker.
    Picker,
    /// Review mode.
    Review,
    /// The message log overlay.
    Log,
}

impl Ctx {
    /// All contexts, in the order of the docs' key table.
    pub const ALL: [Ctx; 6] = [
        Ctx::Global,
        Ctx::Hitter,
        Ctx::Pitcher,
        Ctx::Picker,
        Ctx::Review,
        Ctx::Log,
    ];

    /// The name used in the docs' key table.
    pub fn name(self) -> &'static str {
        match self {
            Ctx::Global => "everywhere",
            Ctx::Hitter => "hitter",
            Ctx::Pitcher => "pitcher",
            Ctx::Picker => "picker",
            Ctx::Review => "review",
            Ctx::Log => "message log",
        }
    }
}

/// What a key does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    Help,
    Quit,
    CommandLine,
    /// Cycle hitter → pitcher → picker.
    NextView,
    Picker,
    /// The message log overlay.
    Log,
    /// Select the previous / next hit (or iteration, or log line).
    SelectPrev,
    SelectNext,
    SelectFirst,
    SelectLast,
    /// Review: jump this many steps (PageUp/PageDown); log: scroll a page.
    Jump(i32),
    /// Show panel n in compact layouts; in the wide ones, panel n alone (or all again).
    Tab(u8),
    /// Send a script line to the engine.
    Send(&'static str),
    /// Open the command line with this text.
    Prompt(&'static str),
    /// `stop`: halt the motion, its batch and a solve.
    Stop,
    /// `reset`, after a confirmation.
    Reset,
    /// `set exact on|off`, the opposite of the current setting.
    ToggleExact,
    /// Picker: open the highlighted profile.
    Open,
    /// Picker: clear the filter, or back to the last view; log: close.
    Back,
    /// Review: export the current view's topic as CSV beside the recording.
    Export,
}

/// One row of the key map.
#[derive(Clone, Copy, Debug)]
pub struct Binding {
    pub code: KeyCode,
    /// Ctrl held.
    pub ctrl: bool,
    /// Shown in the help overlay and the docs (empty: an alias listed with the row before).
    pub key: &'static str,
    pub ctx: Ctx,
    pub action: Action,
    pub help: &'static str,
    /// In the hint bar: (priority, 1 = essential, shown first; short name).
    pub hint: Option<(u8, &'static str)>,
}

const fn b(
    code: KeyCode,
    key: &'static str,
    ctx: Ctx,
    action: Action,
    help: &'static str,
    hint: Option<(u8, &'static str)>,
) -> Binding {
    Binding {
        code,
        ctrl: false,
        key,
        ctx,
        action,
        help,
        hint,
    }
}

/// An alias of the row before (same action, not listed separately).
const fn alias(code: KeyCode, ctx: Ctx, action: Action) -> Binding {
    b(code, "", ctx, action, "", None)
}

use Action as A;
use KeyCode as K;

/// The key map. Order = order in the help overlay and the docs.
pub const KEYMAP: &[Binding] = &[
    b(
        K::Char('?'),
        "?",
        Ctx::Global,
        A::Help,
        "this help (Up/Down scroll, any other key closes it)",
        Some((1, "help")),
    ),
    b(
        K::Char('q'),
        "q",
        Ctx::Global,
        A::Quit,
        "quit (asks first while a swing, throw or solve runs)",
        Some((1, "quit")),
    ),
    Binding {
        ctrl: true,
        ..b(
            K::Char('c'),
            "Ctrl-C",
            Ctx::Global,
            A::Quit,
            "quit; a second Ctrl-C while it asks quits at once (the work is stopped)",
            None,
        )
    },
    b(
        K::Char('x'),
        "x / Esc",
        Ctx::Global,
        A::Stop,
        "stop at once: the motion, the rest of its batch, and a running solve",
        Some((1, "stop")),
    ),
    alias(K::Esc, Ctx::Global, A::Stop),
    b(
        K::Tab,
        "Tab",
        Ctx::Global,
        A::NextView,
        "next view: hitter / pitcher / profiles",
        Some((1, "view")),
    ),
    b(
        K::Char('P'),
        "P",
        Ctx::Global,
        A::Picker,
        "profile picker",
        Some((1, "profiles")),
    ),
    b(
        K::Char('L'),
        "L",
        Ctx::Global,
        A::Log,
        "message log: every notice, warning and error in full   [:log]",
        Some((2, "log")),
    ),
    b(
        K::Char(':'),
        ":",
        Ctx::Global,
        A::CommandLine,
        "command line: any script line, `log`, `help`, `quit` (Enter runs, Esc closes, Up/Down history)",
        Some((2, "cmd")),
    ),
    b(
        K::Char('1'),
        "1-7",
        Ctx::Global,
        A::Tab(0),
        "panel shown in the compact layout; in the wide one (from 120×34) that panel alone, the same key again all panels",
        Some((4, "panel")),
    ),
    alias(K::Char('2'), Ctx::Global, A::Tab(1)),
    alias(K::Char('3'), Ctx::Global, A::Tab(2)),
    alias(K::Char('4'), Ctx::Global, A::Tab(3)),
    alias(K::Char('5'), Ctx::Global, A::Tab(4)),
    alias(K::Char('6'), Ctx::Global, A::Tab(5)),
    alias(K::Char('7'), Ctx::Global, A::Tab(6)),
    // hitter
    b(
        K::Char('s'),
        "s",
        Ctx::Hitter,
        A::Send("swing"),
        "swing once",
        Some((2, "swing")),
    ),
    b(
        K::Char('a'),
        "a",
        Ctx::Hitter,
        A::Send("auto"),
        "swing until the stop rule (x stops)",
        Some((2, "auto")),
    ),
    b(
        K::Char('h'),
        "h",
        Ctx::Hitter,
        A::Prompt("hit "),
        "hit at a typed x (m on the reachable range)",
        Some((3, "hit x")),
    ),
    b(
        K::Char('r'),
        "r",
        Ctx::Hitter,
        A::Reset,
        "reset the search: forget all hits (asks first)",
        Some((4, "reset")),
    ),
    b(
        K::Char('A'),
        "A",
        Ctx::Hitter,
        A::Prompt("set alpha "),
        "set α, the jerk weight of the cost",
        Some((5, "α")),
    ),
    b(
        K::Char('c'),
        "c",
        Ctx::Hitter,
        A::Prompt("set cutoff "),
        "set the τ_ratio band split c (Hz, eq. 31)",
        Some((5, "cut-off")),
    ),
    b(
        K::Char('n'),
        "n",
        Ctx::Hitter,
        A::Prompt("set noise "),
        "set the torque noise (N m, simulated rig)",
        Some((5, "noise")),
    ),
    b(
        K::Char('S'),
        "S",
        Ctx::Hitter,
        A::Prompt("seed "),
        "set the seed",
        Some((5, "seed")),
    ),
    b(
        K::Up,
        "Up/Down",
        Ctx::Hitter,
        A::SelectPrev,
        "select a hit (its spectrum and signals are shown)",
        Some((1, "select")),
    ),
    alias(K::Down, Ctx::Hitter, A::SelectNext),
    b(
        K::Home,
        "Home/End",
        Ctx::Hitter,
        A::SelectFirst,
        "first / last hit",
        None,
    ),
    alias(K::End, Ctx::Hitter, A::SelectLast),
    // pitcher
    b(
        K::Char('s'),
        "s",
        Ctx::Pitcher,
        A::Send("solve"),
        "solve to convergence (off the UI thread; x stops)",
        Some((2, "solve")),
    ),
    b(
        K::Char('t'),
        "t",
        Ctx::Pitcher,
        A::Send("throw"),
        "throw: execute the solution on the rig, measured against planned",
        Some((2, "throw")),
    ),
    b(
        K::Char('i'),
        "i",
        Ctx::Pitcher,
        A::Send("step"),
        "one optimiser iteration",
        Some((3, "step")),
    ),
    b(
        K::Char('l'),
        "l",
        Ctx::Pitcher,
        A::Prompt("set qmax "),
        "change a limit (qmax, pmax, taumax, taurate), then solve for it afresh (as `pitch solve`)",
        Some((3, "limit")),
    ),
    b(
        K::Char('e'),
        "e",
        Ctx::Pitcher,
        A::ToggleExact,
        "exact state constraints on/off   [:set exact on|off]",
        Some((4, "exact")),
    ),
    b(
        K::Char('g'),
        "g",
        Ctx::Pitcher,
        A::Send("pitch"),
        "simulate the current torque profile in the model (no rig)",
        Some((4, "simulate")),
    ),
    b(
        K::Up,
        "Up/Down",
        Ctx::Pitcher,
        A::SelectPrev,
        "scroll the iterations",
        Some((1, "scroll")),
    ),
    alias(K::Down, Ctx::Pitcher, A::SelectNext),
    // picker
    b(
        K::Enter,
        "Enter",
        Ctx::Picker,
        A::Open,
        "open the highlighted profile (asks before discarding the current one's work)",
        Some((1, "open")),
    ),
    b(
        K::Up,
        "Up/Down",
        Ctx::Picker,
        A::SelectPrev,
        "move; type to filter, Backspace erases",
        Some((1, "move")),
    ),
    alias(K::Down, Ctx::Picker, A::SelectNext),
    b(
        K::Esc,
        "Esc",
        Ctx::Picker,
        A::Back,
        "clear the filter, or back to the last view",
        Some((1, "back")),
    ),
    // review
    b(
        K::Left,
        "Left/Right",
        Ctx::Review,
        A::SelectPrev,
        "previous / next step of the recording",
        Some((1, "step")),
    ),
    alias(K::Right, Ctx::Review, A::SelectNext),
    b(
        K::PageUp,
        "PgUp/PgDn",
        Ctx::Review,
        A::Jump(-10),
        "10 steps back / forward",
        Some((3, "10 steps")),
    ),
    alias(K::PageDown, Ctx::Review, A::Jump(10)),
    b(
        K::Home,
        "Home/End",
        Ctx::Review,
        A::SelectFirst,
        "first / last step",
        Some((3, "first/last")),
    ),
    alias(K::End, Ctx::Review, A::SelectLast),
    b(
        K::Char('E'),
        "E",
        Ctx::Review,
        A::Export,
        "export this view's topic (/hitter/hit or /pitcher/iterate) as CSV beside the file (an existing CSV is kept)",
        Some((2, "export")),
    ),
    // message log
    b(
        K::Up,
        "Up/Down",
        Ctx::Log,
        A::SelectPrev,
        "scroll a line",
        Some((1, "scroll")),
    ),
    alias(K::Down, Ctx::Log, A::SelectNext),
    b(
        K::PageUp,
        "PgUp/PgDn",
        Ctx::Log,
        A::Jump(-10),
        "scroll a page",
        Some((2, "page")),
    ),
    alias(K::PageDown, Ctx::Log, A::Jump(10)),
    b(
        K::Home,
        "Home/End",
        Ctx::Log,
        A::SelectFirst,
        "oldest / newest message",
        Some((3, "oldest/newest")),
    ),
    alias(K::End, Ctx::Log, A::SelectLast),
    b(
        K::Esc,
        "Esc / L / q",
        Ctx::Log,
        A::Back,
        "close the log",
        Some((1, "close")),
    ),
    alias(K::Char('L'), Ctx::Log, A::Back),
    alias(K::Char('q'), Ctx::Log, A::Back),
];

fn matches(b: &Binding, key: &KeyEvent) -> bool {
    if b.ctrl != key.modifiers.contains(KeyModifiers::CONTROL) {
        return false;
    }
    // Shifted letters arrive as the upper-case char (with or without SHIFT reported).
    b.code == key.code
}

/// The action bound to `key` in context `ctx`: the context's bindings first, then the global
/// ones (the message log has no global keys but Ctrl-C).
pub fn lookup(ctx: Ctx, key: &KeyEvent) -> Option<Action> {
    let own = KEYMAP.iter().filter(|b| b.ctx == ctx);
    let global = KEYMAP
        .iter()
        .filter(|b| b.ctx == Ctx::Global && (ctx != Ctx::Log || b.ctrl));
    own.chain(global)
        .find(|b| matches(b, key))
        .map(|b| b.action)
}

/// Whether a binding works in review mode, which is read-only: not the keys that give the
/// engine a command (script lines, stop, reset, the command line) or open a profile.
pub fn works_in_review(b: &Binding) -> bool {
    !matches!(
        b.action,
        A::Send(_)
            | A::Prompt(_)
            | A::Stop
            | A::Reset
            | A::ToggleExact
            | A::CommandLine
            | A::Picker
    )
}

/// In review mode, the live console's binding that `key` has in `live` (the view's context),
/// when it is one review refuses: the row that names it (not an alias), for the message that
/// says review is read-only. `None` when review binds the key itself or it does nothing live.
pub fn refused_in_review(live: Ctx, key: &KeyEvent) -> Option<&'static Binding> {
    if KEYMAP
        .iter()
        .any(|b| b.ctx == Ctx::Review && matches(b, key))
    {
        return None;
    }
    let own = KEYMAP.iter().filter(|b| b.ctx == live);
    let global = KEYMAP.iter().filter(|b| b.ctx == Ctx::Global);
    let b = own.chain(global).find(|b| matches(b, key))?;
    if works_in_review(b) {
        return None;
    }
    KEYMAP
        .iter()
        .find(|n| n.ctx == b.ctx && n.action == b.action && !n.key.is_empty())
}

/// In a live experiment view (`Hitter` or `Pitcher`), the binding `key` has in the other one
/// when it does nothing here: the row that names it, and the other view's name, for the
/// message that says where the key works (`a` in the pitcher view is the hitter's auto).
pub fn of_other_view(ctx: Ctx, key: &KeyEvent) -> Option<(&'static Binding, &'static str)> {
    let (other, name) = match ctx {
        Ctx::Hitter => (Ctx::Pitcher, "pitcher"),
        Ctx::Pitcher => (Ctx::Hitter, "hitter"),
        _ => return None,
    };
    if lookup(ctx, key).is_some() {
        return None;
    }
    let b = KEYMAP.iter().find(|b| b.ctx == other && matches(b, key))?;
    KEYMAP
        .iter()
        .find(|n| n.ctx == other && n.action == b.action && !n.key.is_empty())
        .map(|n| (n, name))
}

/// The script line a binding sends, for help and docs.
pub fn script_line(b: &Binding) -> Option<String> {
    match b.action {
        A::Send(line) => Some(format!("[:{line}]")),
        A::Prompt(line) => Some(format!("[:{line}…]")),
        A::Stop => Some("[:stop]".into()),
        A::Reset => Some("[:reset]".into()),
        _ => None,
    }
}

/// Help rows `(key, description)` for a context: its own bindings, then the global ones.
pub fn help_rows(ctx: Ctx) -> Vec<(&'static str, String)> {
    KEYMAP
        .iter()
        .filter(|b| b.ctx == ctx)
        .chain(
            KEYMAP
                .iter()
                .filter(|b| b.ctx == Ctx::Global && ctx != Ctx::Global),
        )
        .filter(|b| !b.key.is_empty())
        .filter(|b| ctx != Ctx::Review || works_in_review(b))
        .map(|b| {
            let d = match script_line(b) {
                Some(l) if !b.help.contains("[:") => format!("{}   {l}", b.help),
                // review has no command line: not its `[:log]`
                _ if ctx == Ctx::Review => b.help.split("   [:").next().unwrap_or("").into(),
                _ => b.help.to_string(),
            };
            (b.key, d)
        })
        .collect()
}

/// The hint bar's items for a context, essential first: `(key, short name)`.
pub fn hints(ctx: Ctx) -> Vec<(&'static str, &'static str)> {
    let mut items: Vec<(u8, usize, &Binding)> = KEYMAP
        .iter()
        .enumerate()
        .filter(|(_, b)| {
            b.ctx == ctx || (b.ctx == Ctx::Global && !matches!(ctx, Ctx::Log | Ctx::Picker))
        })
        .filter(|(_, b)| ctx != Ctx::Review || works_in_review(b))
        .filter_map(|(i, b)| b.hint.map(|(p, _)| (p, i, b)))
        .collect();
    if ctx == Ctx::Picker {
        // the picker takes letters as its filter: only the global keys that still work
        items.extend(
            KEYMAP
                .iter()
                .enumerate()
                .filter(|(_, b)| {
                    b.ctx == Ctx::Global
                        && matches!(b.action, A::NextView | A::Quit)
                        && !b.ctrl
                        && b.code != K::Char('q')
                })
                .filter_map(|(i, b)| b.hint.map(|(p, _)| (p, i, b))),
        );
    }
    // own essentials before global ones of the same priority (select before help …)
    items.sort_by_key(|(p, i, b)| (*p, b.ctx == Ctx::Global && *p > 1, *i));
    let mut out: Vec<(&'static str, &'static str)> = items
        .into_iter()
        .map(|(_, _, b)| (b.key, b.hint.map_or("", |h| h.1)))
        .collect();
    if ctx == Ctx::Picker {
        out.insert(0, ("type", "filter"));
        out.push(("Ctrl-C", "quit"));
    }
    out
}

/// The key table of `docs/tui.md`, generated from the map (tests/tui_docs.rs checks that the
/// file holds exactly this between its `keys:begin` / `keys:end` markers).
pub fn markdown_table() -> String {
    let mut s = String::from("| view | key | what it does |\n|---|---|---|\n");
    for ctx in Ctx::ALL {
        for b in KEYMAP.iter().filter(|b| b.ctx == ctx && !b.key.is_empty()) {
            let line = match script_line(b) {
                Some(l) if !b.help.contains("[:") => format!(" `{}`", l.trim_matches(['[', ']'])),
                _ => String::new(),
            };
            let help = b
                .help
                .replace('|', "\\|")
                .replace("   [:", " `:")
                .replace(']', "`");
            s.push_str(&format!(
                "| {} | `{}` | {}{} |\n",
                ctx.name(),
                b.key,
                help,
                line
            ));
        }
    }
    s
}

/// User-facing names of the pitcher's quantities and their internal keys (script quantities,
/// recorded fields, margins), listed in the help overlay: (name, symbol, key, unit).
pub const NAMES: &[(&str, &str, &str, &str)] = &[
    ("motor speed", "q̇m", "qm_dot", "rad/s"),
    ("torque", "τ", "tau", "N m"),
    ("torque rate", "τ̇", "tau_rate", "N m/s"),
    ("power", "τ·q̇m", "power", "W"),
    ("spring range", "|qm − q1|", "spring_range", "rad"),
    ("shoulder angle", "q1", "q1", "rad"),
    ("elbow angle", "q2", "q2", "rad"),
];

/// The user-facing name of an internal quantity key (`qm_dot` → `motor speed`).
pub fn display_name(key: &str) -> &str {
    NAMES.iter().find(|n| n.2 == key).map_or(key, |n| n.0)
}

/// The unit of an internal quantity key.
pub fn unit_of(key: &str) -> &'static str {
    NAMES.iter().find(|n| n.2 == key).map_or("", |n| n.3)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ratatui::crossterm::event::{KeyEventKind, KeyEventState};

    fn key(code: KeyCode) -> KeyEvent {
        KeyEvent {
            code,
            modifiers: KeyModifiers::NONE,
            kind: KeyEventKind::Press,
            state: KeyEventState::NONE,
        }
    }

    #[test]
    fn context_first_then_global() {
        assert_eq!(
            lookup(Ctx::Hitter, &key(K::Char('s'))),
            Some(A::Send("swing"))
        );
        assert_eq!(
            lookup(Ctx::Pitcher, &key(K::Char('s'))),
            Some(A::Send("solve"))
        );
        assert_eq!(lookup(Ctx::Pitcher, &key(K::Char('q'))), Some(A::Quit));
        assert_eq!(lookup(Ctx::Hitter, &key(K::Char('?'))), Some(A::Help));
        assert_eq!(lookup(Ctx::Hitter, &key(K::Char('x'))), Some(A::Stop));
        assert_eq!(lookup(Ctx::Pitcher, &key(K::Esc)), Some(A::Stop));
        assert_eq!(lookup(Ctx::Picker, &key(K::Esc)), Some(A::Back));
        assert_eq!(lookup(Ctx::Log, &key(K::Char('q'))), Some(A::Back));
        assert_eq!(lookup(Ctx::Log, &key(K::Char('s'))), None);
        assert_eq!(lookup(Ctx::Hitter, &key(K::Char('Z'))), None);
        let mut c = key(K::Char('c'));
        c.modifiers = KeyModifiers::CONTROL;
        assert_eq!(lookup(Ctx::Hitter, &c), Some(A::Quit));
        assert_eq!(lookup(Ctx::Log, &c), Some(A::Quit));
        // plain `c` is the hitter's cut-off, not Ctrl-C's quit
        assert_eq!(
            lookup(Ctx::Hitter, &key(K::Char('c'))),
            Some(A::Prompt("set cutoff "))
        );
        assert_eq!(lookup(Ctx::Pitcher, &key(K::Char('c'))), None);
    }

    #[test]
    fn no_duplicate_keys_in_a_context() {
        for ctx in Ctx::ALL {
            let codes: Vec<_> = KEYMAP
                .iter()
                .filter(|b| b.ctx == ctx)
                .map(|b| (b.code, b.ctrl))
                .collect();
            for (i, c) in codes.iter().enumerate() {
                assert!(!codes[..i].contains(c), "{c:?} bound twice in {ctx:?}");
            }
        }
    }

    #[test]
    fn help_is_generated_from_the_map() {
        let rows = help_rows(Ctx::Hitter);
        assert!(
            rows.iter()
                .any(|(k, d)| *k == "s" && d.contains("[:swing]"))
        );
        assert!(
            rows.iter()
                .any(|(k, d)| *k == "x / Esc" && d.contains("[:stop]"))
        );
        assert!(rows.iter().any(|(k, _)| *k == "q"));
        assert_eq!(
            rows.len(),
            KEYMAP
                .iter()
                .filter(|b| (b.ctx == Ctx::Hitter || b.ctx == Ctx::Global) && !b.key.is_empty())
                .count()
        );
    }

    #[test]
    fn review_lists_and_takes_only_what_works_there() {
        let live_only = [A::Stop, A::Picker, A::CommandLine];
        for (key, _) in help_rows(Ctx::Review) {
            let b = KEYMAP.iter().find(|b| b.key == key).expect("a row");
            assert!(works_in_review(b), "review's help lists `{key}`");
            assert!(
                !live_only.contains(&b.action),
                "review's help lists `{key}`"
            );
        }
        let rows = help_rows(Ctx::Review);
        assert!(rows.iter().all(|(_, d)| !d.contains("[:")), "{rows:?}");
        for k in ["Left/Right", "E", "Tab", "L", "?", "q", "1-7"] {
            assert!(rows.iter().any(|(key, _)| *key == k), "{k} not in {rows:?}");
        }
        let h = hints(Ctx::Review);
        for k in ["x / Esc", "P", ":", "s", "t"] {
            assert!(!h.iter().any(|x| x.0 == k), "{k} hinted in review: {h:?}");
        }
        // the views' engine keys are refused (named by their row), review's own are not
        let name = |ctx, k| refused_in_review(ctx, &key(k)).map(|b| b.key);
        assert_eq!(name(Ctx::Pitcher, K::Char('s')), Some("s"));
        assert_eq!(name(Ctx::Pitcher, K::Char('t')), Some("t"));
        assert_eq!(name(Ctx::Hitter, K::Char('a')), Some("a"));
        assert_eq!(name(Ctx::Pitcher, K::Esc), Some("x / Esc"));
        assert_eq!(name(Ctx::Hitter, K::Char(':')), Some(":"));
        assert_eq!(name(Ctx::Hitter, K::Char('P')), Some("P"));
        for k in [
            K::Home,
            K::Left,
            K::Char('E'),
            K::Tab,
            K::Char('q'),
            K::Char('Z'),
        ] {
            assert_eq!(name(Ctx::Hitter, k), None, "{k:?}");
        }
    }

    #[test]
    fn hints_put_the_essential_keys_first() {
        let h = hints(Ctx::Hitter);
        let first: Vec<&str> = h.iter().take(7).map(|x| x.0).collect();
        for k in ["?", "q", "x / Esc", "Tab", "P", "Up/Down"] {
            assert!(first.contains(&k), "{k} not among the first hints: {h:?}");
        }
        let p = hints(Ctx::Picker);
        assert_eq!(p[0], ("type", "filter"));
        assert!(p.iter().any(|x| x.0 == "Enter") && p.iter().any(|x| x.0 == "Tab"));
        assert_eq!(display_name("qm_dot"), "motor speed");
        assert_eq!(display_name("other"), "other");
    }
}
