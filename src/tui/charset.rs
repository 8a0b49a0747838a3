//! Which characters the terminal can show, and how the console's text falls back to them.
//!
//! - [`Charset::Unicode`] (default): everything (Braille plots, `τ̄`, `q̇m`, `◆`, `┊`, `₁`).
//! - [`Charset::Linux`] (`TERM=linux`): the Linux text console's default font, which holds the
//!   256 glyphs of the PC code page 437 (box drawing, block elements, `·°±²`, a few Greek
//!   letters such as `α τ µ π`, the arrows `↑↓←→`). No Braille, no combining characters, no
//!   sub- or superscripts: plots use half blocks.
//! - [`Charset::Ascii`] (`TERM=vt100`, `vt102`, `vt220`, `vt52`, `dumb`, or `--marker ascii` /
//!   `SWINGLAB_CHARSET=ascii`): printable 7-bit ASCII only: borders of `+-|`, plots of `*`,
//!   `τ̄` spelled `tau_max`, `q̇m` spelled `qm_dot`.
//!
//! Text is translated where it is built ([`Charset::text`]); after every frame
//! [`Charset::sanitize`] replaces whatever still slipped through (a widget's own symbol) by a
//! one-cell fallback, so a frame never holds a character outside the set.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use std::borrow::Cow;

/// The character set the console draws with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Charset {
    #[default]
    Unicode,
    Linux,
    Ascii,
}

/// Names accepted by `SWINGLAB_CHARSET`.
pub const CHARSET_NAMES: [&str; 3] = ["unicode", "linux", "ascii"];

/// The non-ASCII characters of code page 437 that the console uses, as the Linux console's
/// default font maps them from Unicode (the kernel's `cp437.uni`).
const CP437_EXTRA: &str = "─│┌┐└┘├┤┬┴┼═║╔╗╚╝╠╣╦╩╬█▄▀▌▐░▒▓■·°±²√≤≥÷≈αßΓπΣσµτΦΘΩδ∞φε∩≡•↑↓→←▲▼►◄♦«»¬";

/// Whole words translated before single characters (a combining mark changes the meaning of
/// the letter before it, so these cannot go character by character).
const PHRASES: &[(&str, &str)] = &[
    ("q̇m", "qm_dot"),
    ("q̇", "q_dot"),
    ("τ̄", "tau_max"),
    ("τ̇", "tau_dot"),
    ("Lᵖ", "Lp"),
    ("τ₁", "tau1"),
];

/// ASCII spellings of the single characters the console's text uses.
fn ascii_of(c: char) -> Option<&'static str> {
    Some(match c {
        'τ' => "tau",
        'α' => "alpha",
        'β' => "beta",
        'ρ' => "rho",
        'µ' | 'μ' => "mu",
        'ζ' => "zeta",
        'η' => "eta",
        'π' => "pi",
        'θ' => "theta",
        'ω' => "omega",
        'Δ' => "D",
        'σ' => "sigma",
        'φ' => "phi",
        '·' | '⋅' | '•' | '∙' => "*",
        '×' => "x",
        '±' => "+/-",
        '−' | '–' | '‐' => "-",
        '—' => "--",
        '…' => "...",
        '°' => " deg",
        '²' => "^2",
        '³' => "^3",
        'ᵖ' => "^p",
        '≤' => "<=",
        '≥' => ">=",
        '≈' => "~",
        '→' => "->",
        '←' => "<-",
        '↑' => "Up",
        '↓' => "Down",
        '✓' => "ok",
        '✗' => "x",
        '◆' | '♦' => "#",
        '┊' | '¦' | '│' | '║' | '▏' => "|",
        '─' | '═' | '┈' => "-",
        '┌' | '┐' | '└' | '┘' | '├' | '┤' | '┬' | '┴' | '┼' => "+",
        '█' | '▓' | '▒' | '■' => "#",
        '░' => ".",
        '▀' | '▄' | '▌' | '▐' => "#",
        '‖' => "||",
        '∞' => "inf",
        '√' => "sqrt",
        '«' => "<<",
        '»' => ">>",
        '’' | '‘' => "'",
        '“' | '”' => "\"",
        '₀' => "0",
        '₁' => "1",
        '₂' => "2",
        '₃' => "3",
        '₄' => "4",
        '₅' => "5",
        '₆' => "6",
        '₇' => "7",
        '₈' => "8",
        '₉' => "9",
        '\u{0307}' => "_dot",
        '\u{0304}' => "_bar",
        _ => return None,
    })
}

impl Charset {
    /// The set a terminal type can show: `linux` the console font, `vt*` and `dumb` ASCII,
    /// anything else (xterm, tmux, screen, …) Unicode.
    pub fn from_term(term: Option<&str>) -> Self {
        let Some(t) = term.map(str::to_ascii_lowercase) else {
            return Charset::Unicode;
        };
        if t == "linux" || t.starts_with("linux-") {
            Charset::Linux
        } else if t == "dumb" || t.starts_with("vt") {
            Charset::Ascii
        } else {
            Charset::Unicode
        }
    }

    /// Parses a `SWINGLAB_CHARSET` value.
    pub fn parse(s: &str) -> Result<Self, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "unicode" | "utf8" | "utf-8" => Ok(Charset::Unicode),
            "linux" | "cp437" => Ok(Charset::Linux),
            "ascii" => Ok(Charset::Ascii),
            other => Err(format!(
                "SWINGLAB_CHARSET `{other}`: expected one of {}",
                CHARSET_NAMES.join(", ")
            )),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Charset::Unicode => "unicode",
            Charset::Linux => "linux",
            Charset::Ascii => "ascii",
        }
    }

    /// Whether the terminal can show `c`.
    pub fn allows(self, c: char) -> bool {
        match self {
            Charset::Unicode => true,
            Charset::Ascii => c == ' ' || c.is_ascii_graphic(),
            Charset::Linux => c == ' ' || c.is_ascii_graphic() || CP437_EXTRA.contains(c),
        }
    }

    /// `s` in this set: unchanged when every character is allowed, else translated.
    pub fn text<'a>(self, s: &'a str) -> Cow<'a, str> {
        if s.chars().all(|c| self.allows(c)) {
            return Cow::Borrowed(s);
        }
        let mut s = s.to_string();
        for (from, to) in PHRASES {
            if s.contains(from) && !from.chars().all(|c| self.allows(c)) {
                s = s.replace(from, to);
            }
        }
        let mut out = String::with_capacity(s.len());
        for c in s.chars() {
            if self.allows(c) {
                out.push(c);
            } else if let Some(a) = ascii_of(c) {
                out.push_str(a);
            } else if !is_combining(c) {
                out.push('?');
            }
        }
        Cow::Owned(out)
    }

    /// One allowed character standing for `c` (for cells that must stay one cell wide).
    pub fn fallback(self, c: char) -> char {
        if self.allows(c) {
            return c;
        }
        match c {
            // Braille dots and other blocks: a filled cell
            '\u{2800}'..='\u{28ff}' => {
                if c == '\u{2800}' {
                    ' '
                } else {
                    '*'
                }
            }
            _ => ascii_of(c)
                .and_then(|a| a.chars().find(|ch| !ch.is_whitespace()))
                .unwrap_or('?'),
        }
    }

    /// Replaces, in `area` of `buf`, every cell symbol that holds a character outside the set:
    /// allowed characters are kept (a combining mark is dropped from its letter), a cell with
    /// none left gets [`Charset::fallback`] of its first character.
    pub fn sanitize(self, buf: &mut Buffer, area: Rect) {
        if self == Charset::Unicode {
            return;
        }
        let area = area.intersection(buf.area);
        for y in area.top()..area.bottom() {
            for x in area.left()..area.right() {
                let cell = &mut buf[(x, y)];
                let sym = cell.symbol();
                if sym.chars().all(|c| self.allows(c)) {
                    continue;
                }
                let kept: String = sym.chars().filter(|c| self.allows(*c)).collect();
                let new = if kept.is_empty() {
                    sym.chars()
                        .next()
                        .map_or(' ', |c| self.fallback(c))
                        .to_string()
                } else {
                    kept
                };
                cell.set_symbol(&new);
            }
        }
    }
}

/// Combining marks (they have no cell of their own).
fn is_combining(c: char) -> bool {
    matches!(c, '\u{0300}'..='\u{036f}' | '\u{1ab0}'..='\u{1aff}' | '\u{20d0}'..='\u{20ff}')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terminal_types() {
        assert_eq!(Charset::from_term(Some("linux")), Charset::Linux);
        assert_eq!(Charset::from_term(Some("vt100")), Charset::Ascii);
        assert_eq!(Charset::from_term(Some("vt220")), Charset::Ascii);
        assert_eq!(Charset::from_term(Some("dumb")), Charset::Ascii);
        assert_eq!(Charset::from_term(Some("xterm-256color")), Charset::Unicode);
        assert_eq!(Charset::from_term(Some("tmux-256color")), Charset::Unicode);
        assert_eq!(Charset::from_term(None), Charset::Unicode);
        assert!(
            Charset::parse("klingon")
                .unwrap_err()
                .contains("unicode, linux, ascii")
        );
    }

    #[test]
    fn translation() {
        let a = Charset::Ascii;
        assert_eq!(a.text("motor speed q̇m(t)"), "motor speed qm_dot(t)");
        assert_eq!(a.text("±τ̄ 180"), "+/-tau_max 180");
        assert_eq!(a.text("α=0.02"), "alpha=0.02");
        assert_eq!(a.text("plain"), "plain");
        assert!(matches!(a.text("plain"), Cow::Borrowed(_)));
        // the console font has τ and α but no combining marks and no subscripts
        let l = Charset::Linux;
        assert_eq!(l.text("α τ₁"), "α tau1");
        assert_eq!(l.text("q̇m"), "qm_dot");
        assert_eq!(l.text("┌─┐ █ ·"), "┌─┐ █ ·");
        for s in ["cost H = α·Jerk_n + τ₁/τ_ratio", "✓ … ◆ ┊ ⣿ q̇ ₂ ×"] {
            for cs in [a, l] {
                let t = cs.text(s);
                assert!(t.chars().all(|c| cs.allows(c)), "{cs:?}: {t}");
            }
        }
    }

    #[test]
    fn sanitize_a_buffer() {
        let mut buf = Buffer::empty(Rect::new(0, 0, 6, 1));
        buf.set_string(0, 0, "⣿q̇┊ab", ratatui::style::Style::default());
        Charset::Ascii.sanitize(&mut buf, Rect::new(0, 0, 6, 1));
        let s: String = (0..6).map(|x| buf[(x, 0)].symbol().to_string()).collect();
        assert_eq!(s, "*q|ab ");
    }
}
