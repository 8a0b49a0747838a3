//! Colour and marker policy.
//!
//! - 16 ANSI colours by default (they follow the user's terminal palette, work over SSH and in
//!   tmux);
//! - truecolor only when `COLORTERM` is `truecolor` or `24bit`;
//! - `NO_COLOR` (any non-empty value, <https://no-color.org>) disables colour entirely: every
//!   style then carries modifiers only, and datasets differ by marker and legend.
//! - The marker of line plots: `braille` (default), `halfblock` or `dot`, for terminals without
//!   Braille fonts, or `ascii` (also switches the whole console to ASCII). Set by `--marker` or
//!   `SWINGLAB_MARKER`.
//! - The character set ([`Charset`]) from `TERM` (`linux`, `vt100`, `dumb` …) or
//!   `SWINGLAB_CHARSET`; it also picks the default marker (half blocks on the Linux console,
//!   `*` in ASCII) and every glyph the console draws ([`Theme::glyph`]).

pub use super::charset::Charset;
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::{Marker, border};

/// How colours are emitted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColorMode {
    /// `NO_COLOR`: no colour at all.
    None,
    /// The 16 ANSI colours (default).
    Ansi16,
    /// 24-bit colour, only when `COLORTERM` says so.
    TrueColor,
}

/// What a colour is used for; one place maps roles to colours.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// The fitted cubic / estimated curves (paper Fig. 7: solid blue trace).
    Fit,
    /// Measured cost points (paper: blue diamonds).
    Cost,
    /// Ball speed (paper: orange circles).
    Ball,
    /// Bat speed at the contact point (paper: brown squares).
    Bat,
    /// Limit lines (±Q_max, ±P_max, ±τ̄).
    Limit,
    /// Modal frequencies.
    Mode,
    /// The cut-off c of τ_ratio's band split.
    Cutoff,
    /// Predicted minimum / next planned hit.
    Target,
    /// Titles and highlights.
    Accent,
    /// A primary signal trace (torque).
    Signal,
    /// A secondary signal trace (angle, forearm).
    Signal2,
    /// Good news (converged, margin positive).
    Good,
    /// Warnings.
    Warn,
    /// Errors.
    Error,
    /// De-emphasised text.
    Dim,
}

/// Marker names accepted by `--marker`.
pub const MARKER_NAMES: [&str; 4] = ["braille", "halfblock", "dot", "ascii"];

/// The line marker of ASCII mode.
pub const ASCII_MARKER: Marker = Marker::Custom('*');

/// Parses a `--marker` value (`ascii` is the ASCII mode's marker, see [`Theme::with_marker`]).
pub fn parse_marker(s: &str) -> Result<Marker, String> {
    match s.trim().to_ascii_lowercase().as_str() {
        "braille" => Ok(Marker::Braille),
        "halfblock" | "half-block" | "half" => Ok(Marker::HalfBlock),
        "dot" => Ok(Marker::Dot),
        "ascii" => Ok(ASCII_MARKER),
        other => Err(format!(
            "--marker `{other}`: expected one of {}",
            MARKER_NAMES.join(", ")
        )),
    }
}

/// A glyph the console draws, spelled per [`Charset`] by [`Theme::glyph`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Glyph {
    /// Between segments of the status line and tabs.
    Sep,
    Ellipsis,
    /// Plot axes: vertical, horizontal, corner, tick on the x axis.
    AxisV,
    AxisH,
    AxisCorner,
    AxisTick,
    /// Gauge fill.
    Full,
    Empty,
    /// Up/down keys.
    UpDown,
    LeftRight,
    Check,
}

/// Colour mode, plot marker and character set, decided once at start-up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Theme {
    pub mode: ColorMode,
    /// Marker for line-like datasets (curves, traces).
    pub marker: Marker,
    /// What the terminal can show.
    pub charset: Charset,
}

impl Default for Theme {
    fn default() -> Self {
        Self {
            mode: ColorMode::Ansi16,
            marker: Marker::Braille,
            charset: Charset::Unicode,
        }
    }
}

impl Theme {
    /// Decides the colour mode from the environment (`NO_COLOR`, `COLORTERM`); `get` is
    /// `std::env::var` in the binary and a closure in tests.
    pub fn color_mode_from(get: &dyn Fn(&str) -> Option<String>) -> ColorMode {
        if get("NO_COLOR").is_some_and(|v| !v.is_empty()) {
            return ColorMode::None;
        }
        match get("COLORTERM").map(|v| v.to_ascii_lowercase()) {
            Some(v) if v == "truecolor" || v == "24bit" => ColorMode::TrueColor,
            _ => ColorMode::Ansi16,
        }
    }

    /// Theme from the process environment (`NO_COLOR`, `COLORTERM`, `TERM`,
    /// `SWINGLAB_CHARSET`, `SWINGLAB_MARKER`).
    pub fn from_env() -> Result<Self, String> {
        Self::from_env_with(&|k: &str| std::env::var(k).ok())
    }

    /// [`Theme::from_env`] with the environment given as a function (tests).
    pub fn from_env_with(get: &dyn Fn(&str) -> Option<String>) -> Result<Self, String> {
        let mode = Self::color_mode_from(get);
        let charset = match get("SWINGLAB_CHARSET") {
            Some(c) if !c.is_empty() => Charset::parse(&c)?,
            _ => Charset::from_term(get("TERM").as_deref()),
        };
        let theme = Self {
            mode,
            marker: Marker::Braille,
            charset,
        }
        .with_charset(charset);
        match get("SWINGLAB_MARKER") {
            Some(m) if !m.is_empty() => Ok(theme.with_marker(parse_marker(&m)?)),
            _ => Ok(theme),
        }
    }

    /// The theme for a character set, with that set's default marker (Braille, half blocks on
    /// the Linux console, `*` in ASCII).
    pub fn with_charset(self, charset: Charset) -> Self {
        Self {
            charset,
            marker: match charset {
                Charset::Unicode => Marker::Braille,
                Charset::Linux => Marker::HalfBlock,
                Charset::Ascii => ASCII_MARKER,
            },
            ..self
        }
    }

    /// An explicit marker: `ascii` also switches to the ASCII character set; a marker the
    /// character set cannot draw (Braille on the Linux console) is drawn as its fallback.
    pub fn with_marker(self, marker: Marker) -> Self {
        if marker == ASCII_MARKER {
            return self.with_charset(Charset::Ascii);
        }
        Self { marker, ..self }
    }

    /// A theme without colour (tests, `NO_COLOR`).
    pub fn monochrome() -> Self {
        Self {
            mode: ColorMode::None,
            ..Self::default()
        }
    }

    /// `s` in the theme's character set.
    pub fn tx<'a>(&self, s: &'a str) -> std::borrow::Cow<'a, str> {
        self.charset.text(s)
    }

    /// A glyph in the theme's character set.
    pub fn glyph(&self, g: Glyph) -> &'static str {
        let ascii = self.charset == Charset::Ascii;
        let linux = self.charset == Charset::Linux;
        match g {
            Glyph::Sep if ascii => "|",
            Glyph::Sep => "│",
            Glyph::Ellipsis if ascii || linux => "...",
            Glyph::Ellipsis => "…",
            Glyph::AxisV if ascii => "|",
            Glyph::AxisV => "│",
            Glyph::AxisH if ascii => "-",
            Glyph::AxisH => "─",
            Glyph::AxisCorner if ascii => "+",
            Glyph::AxisCorner => "└",
            Glyph::AxisTick if ascii => "+",
            Glyph::AxisTick => "┴",
            Glyph::Full if ascii => "#",
            Glyph::Full => "█",
            Glyph::Empty if ascii => ".",
            Glyph::Empty => "░",
            Glyph::UpDown if ascii => "Up/Down",
            Glyph::UpDown => "↑/↓",
            Glyph::LeftRight if ascii => "Left/Right",
            Glyph::LeftRight => "←/→",
            Glyph::Check if ascii || linux => "ok",
            Glyph::Check => "✓",
        }
    }

    /// Border symbols of blocks.
    pub fn border(&self) -> border::Set<'static> {
        match self.charset {
            Charset::Ascii => border::Set {
                top_left: "+",
                top_right: "+",
                bottom_left: "+",
                bottom_right: "+",
                vertical_left: "|",
                vertical_right: "|",
                horizontal_top: "-",
                horizontal_bottom: "-",
            },
            _ => border::PLAIN,
        }
    }

    /// A bordered block with a title, in the theme's character set.
    pub fn block<'a>(&self, title: &str, role: Role) -> ratatui::widgets::Block<'a> {
        ratatui::widgets::Block::default()
            .borders(ratatui::widgets::Borders::ALL)
            .border_set(self.border())
            .title(ratatui::text::Line::styled(
                self.tx(title).into_owned(),
                self.style(role),
            ))
    }

    /// Marker of the vertical mark lines (fit minimum, modes, cut-off, release).
    pub fn vline_marker(&self) -> Marker {
        match self.charset {
            Charset::Unicode => Marker::Custom('┊'),
            Charset::Linux => Marker::Custom('│'),
            Charset::Ascii => Marker::Custom('|'),
        }
    }

    /// Marker of the measured hits in the cost plot.
    pub fn hit_marker(&self) -> Marker {
        match self.charset {
            Charset::Unicode => Marker::Custom('◆'),
            Charset::Linux => Marker::Custom('♦'),
            Charset::Ascii => Marker::Custom('#'),
        }
    }

    /// Whether colour is used at all.
    pub fn has_color(&self) -> bool {
        self.mode != ColorMode::None
    }

    /// The colour of a role (`Color::Reset` under `NO_COLOR`).
    pub fn color(&self, role: Role) -> Color {
        match self.mode {
            ColorMode::None => Color::Reset,
            ColorMode::Ansi16 => match role {
                Role::Fit | Role::Cost => Color::LightBlue,
                Role::Ball => Color::LightYellow,
                Role::Bat => Color::Yellow,
                Role::Limit | Role::Error => Color::LightRed,
                Role::Mode => Color::Magenta,
                Role::Cutoff => Color::LightRed,
                Role::Target => Color::LightGreen,
                Role::Accent => Color::Cyan,
                Role::Signal => Color::LightCyan,
                Role::Signal2 => Color::LightMagenta,
                Role::Good => Color::Green,
                Role::Warn => Color::Yellow,
                Role::Dim => Color::DarkGray,
            },
            // Paper colours (Fig. 6–7): blue cost, orange ball, brown bat.
            ColorMode::TrueColor => match role {
                Role::Fit | Role::Cost => Color::Rgb(0x4f, 0x8f, 0xff),
                Role::Ball => Color::Rgb(0xff, 0x9f, 0x1c),
                Role::Bat => Color::Rgb(0xb0, 0x70, 0x40),
                Role::Limit | Role::Error => Color::Rgb(0xff, 0x55, 0x55),
                Role::Mode => Color::Rgb(0xc0, 0x7f, 0xff),
                Role::Cutoff => Color::Rgb(0xff, 0x55, 0x55),
                Role::Target => Color::Rgb(0x5f, 0xd7, 0x5f),
                Role::Accent => Color::Rgb(0x5f, 0xd7, 0xd7),
                Role::Signal => Color::Rgb(0x87, 0xd7, 0xff),
                Role::Signal2 => Color::Rgb(0xff, 0x87, 0xd7),
                Role::Good => Color::Rgb(0x5f, 0xd7, 0x5f),
                Role::Warn => Color::Rgb(0xff, 0xd7, 0x00),
                Role::Dim => Color::Rgb(0x80, 0x80, 0x80),
            },
        }
    }

    /// A style for a role. Without colour, roles that must stand out get modifiers.
    pub fn style(&self, role: Role) -> Style {
        let s = Style::default().fg(self.color(role));
        if self.has_color() {
            return s;
        }
        match role {
            Role::Accent | Role::Target | Role::Error => s.add_modifier(Modifier::BOLD),
            Role::Dim => s.add_modifier(Modifier::DIM),
            Role::Warn => s.add_modifier(Modifier::UNDERLINED),
            _ => s,
        }
    }

    /// Style of the selected row / item (reversed video works without colour).
    pub fn selected(&self) -> Style {
        Style::default().add_modifier(Modifier::REVERSED)
    }

    /// Marker of point datasets: always differs from the line marker so datasets sharing a
    /// Braille cell stay distinguishable without colour.
    pub fn point_marker(&self) -> Marker {
        match (self.charset, self.marker) {
            (Charset::Ascii, _) => Marker::Custom('o'),
            (_, Marker::Dot) => Marker::Custom('+'),
            _ => Marker::Dot,
        }
    }

    /// Marker of a second line dataset (limit lines): differs from the primary marker.
    pub fn limit_marker(&self) -> Marker {
        match (self.charset, self.marker) {
            (Charset::Ascii, _) => Marker::Custom('-'),
            (_, Marker::Braille | Marker::HalfBlock) => Marker::Dot,
            _ => Marker::Custom('·'),
        }
    }

    /// Marker of a measured trace drawn over a planned one (throws): differs from both the line
    /// and the limit marker.
    pub fn measured_marker(&self) -> Marker {
        match (self.charset, self.marker) {
            (Charset::Ascii, _) => Marker::Custom('+'),
            (_, Marker::Dot) => Marker::Custom('x'),
            (Charset::Linux, _) => Marker::Custom('+'),
            _ => Marker::Custom('x'),
        }
    }

    /// Markers to draw a dataset with when the one it asks for is already taken in its plot
    /// (without colour, every dataset in a legend needs a marker of its own), best first:
    /// for vertical mark lines two more dashed-looking ones, then the line marker, the other
    /// grid markers the character set can draw, and plain characters.
    pub fn spare_markers(&self, vertical: bool) -> Vec<Marker> {
        let mut v = Vec::new();
        if vertical {
            v.extend([Marker::Custom(':'), Marker::Custom('!')]);
        }
        v.push(self.marker);
        if self.charset != Charset::Ascii {
            v.extend([Marker::HalfBlock, Marker::Dot]);
        }
        v.extend(['x', '+', 'o', '*', '#', '=', '%', '@', '&', '$'].map(Marker::Custom));
        let mut seen = Vec::new();
        v.retain(|m| {
            let new = !seen.contains(m);
            seen.push(*m);
            new
        });
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(pairs: &'static [(&'static str, &'static str)]) -> impl Fn(&str) -> Option<String> {
        move |k| {
            pairs
                .iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    }

    #[test]
    fn color_policy() {
        assert_eq!(Theme::color_mode_from(&env(&[])), ColorMode::Ansi16);
        assert_eq!(
            Theme::color_mode_from(&env(&[("COLORTERM", "truecolor")])),
            ColorMode::TrueColor
        );
        assert_eq!(
            Theme::color_mode_from(&env(&[("COLORTERM", "24bit")])),
            ColorMode::TrueColor
        );
        assert_eq!(
            Theme::color_mode_from(&env(&[("COLORTERM", "yes")])),
            ColorMode::Ansi16
        );
        assert_eq!(
            Theme::color_mode_from(&env(&[("NO_COLOR", "1"), ("COLORTERM", "truecolor")])),
            ColorMode::None
        );
        // An empty NO_COLOR does not count (no-color.org).
        assert_eq!(
            Theme::color_mode_from(&env(&[("NO_COLOR", "")])),
            ColorMode::Ansi16
        );
        let t = Theme::monochrome();
        assert_eq!(t.color(Role::Fit), Color::Reset);
        assert_ne!(t.point_marker(), t.marker);
    }

    #[test]
    fn spare_markers_are_distinct_and_in_the_character_set() {
        for cs in [Charset::Unicode, Charset::Linux, Charset::Ascii] {
            let t = Theme::monochrome().with_charset(cs);
            for vertical in [false, true] {
                let ms = t.spare_markers(vertical);
                assert!(ms.len() >= 8, "{cs:?}");
                assert!(
                    ms.iter().enumerate().all(|(i, m)| !ms[..i].contains(m)),
                    "{cs:?}: {ms:?}"
                );
                assert!(!ms.contains(&Marker::Braille) || cs == Charset::Unicode);
                if cs == Charset::Ascii {
                    assert!(
                        ms.iter()
                            .all(|m| matches!(m, Marker::Custom(c) if c.is_ascii())),
                        "{ms:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn markers() {
        assert_eq!(parse_marker("braille"), Ok(Marker::Braille));
        assert_eq!(parse_marker("HalfBlock"), Ok(Marker::HalfBlock));
        assert_eq!(parse_marker("dot"), Ok(Marker::Dot));
        let e = parse_marker("sixel").unwrap_err();
        assert!(
            e.contains("sixel") && e.contains("braille, halfblock, dot, ascii"),
            "{e}"
        );
    }

    #[test]
    fn charset_from_the_environment() {
        let t = Theme::from_env_with(&env(&[("TERM", "linux")])).expect("theme");
        assert_eq!((t.charset, t.marker), (Charset::Linux, Marker::HalfBlock));
        let t = Theme::from_env_with(&env(&[("TERM", "vt100")])).expect("theme");
        assert_eq!((t.charset, t.marker), (Charset::Ascii, ASCII_MARKER));
        let t = Theme::from_env_with(&env(&[("TERM", "xterm"), ("SWINGLAB_MARKER", "ascii")]))
            .expect("theme");
        assert_eq!(t.charset, Charset::Ascii);
        let t = Theme::from_env_with(&env(&[("TERM", "xterm"), ("SWINGLAB_MARKER", "dot")]))
            .expect("theme");
        assert_eq!((t.charset, t.marker), (Charset::Unicode, Marker::Dot));
        let t = Theme::from_env_with(&env(&[("TERM", "linux"), ("SWINGLAB_CHARSET", "unicode")]))
            .expect("theme");
        assert_eq!(t.charset, Charset::Unicode);
        for g in [
            Glyph::Sep,
            Glyph::Ellipsis,
            Glyph::AxisTick,
            Glyph::UpDown,
            Glyph::Check,
        ] {
            let t = Theme::default().with_charset(Charset::Ascii);
            assert!(t.glyph(g).is_ascii(), "{g:?}");
        }
    }
}
