//! Engine commands and their script syntax (one line each). `Display` writes a command back in
//! the syntax [`Command::parse`] reads, so the `/command` topic of a recording replays.

use crate::bat::profile::ranges as bat;
use crate::pitch::profile::ranges as pitch;
use crate::profile::{Range, number, show};
use std::fmt;

/// A parameter of `set NAME VALUE`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Param {
    /// α of eq. (37).
    Alpha,
    /// Cut-off c of eq. (31), Hz.
    Cutoff,
    /// Sensor sample rate, Hz.
    Rate,
    /// Torque noise (standard deviation per sample), N·m.
    Noise,
    /// Joint-angle noise, rad.
    AngleNoise,
    /// Stop-rule tolerance, m.
    Tolerance,
    /// Swing budget.
    MaxSwings,
    /// Pitcher: motor-speed limit Q_max, rad/s.
    Qmax,
    /// Pitcher: power limit P_max, W.
    Pmax,
    /// Pitcher: torque limit τ̄, N·m.
    Taumax,
    /// Pitcher: torque-rate limit, N·m/s.
    Taurate,
}

/// A switch of `set NAME on|off`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Switch {
    /// Pitcher: the spring's fitted range as a constraint.
    Spring,
    /// Pitcher: exact (non-approximated) state constraints.
    Exact,
}

/// The `set` parameters: name, help, and the physical range each value is checked against
/// when a command is read (the same ranges as the profile keys they override, so `set rate V`
/// accepts what `[sensor] rate_hz = V` accepts). Cross-checks that need the bat's modes
/// (Nyquist, the cut-off between f1 and the highest mode, the hit's work budget) are the
/// engine's, when the command runs (`Rig::check_sensor`, `Rig::check_cutoff`).
///
/// | name | unit | range | key it overrides |
/// |---|---|---|---|
/// | `alpha` | – | 0 – 10 | `controller.alpha` |
/// | `cutoff` | Hz | 0.1 – 50000 | `features.cutoff_hz` |
/// | `rate` | Hz | 100 – 100000 | `sensor.rate_hz` |
/// | `noise` | N·m | 0 – 10 | `sensor.torque_noise_nm` |
/// | `angle_noise` | rad | 0 – 0.1 | `sensor.angle_noise_rad` |
/// | `tol` | m | 0 – 0.1 | `controller.tolerance_m` |
/// | `max` | – | 3 – 10000 | `controller.max_swings` |
/// | `qmax` | rad/s | 1 – 20 | `limits.qm_dot_max_rad_s` |
/// | `pmax` | W | 1 – 10000 | `limits.power_max_w` |
/// | `taumax` | N·m | 1 – 10000 | `limits.tau_max_nm` |
/// | `taurate` | N·m/s | 1 – 1e6 | `limits.tau_rate_max_nm_per_s` |
impl Param {
    pub const ALL: &'static [(Param, &'static str, &'static str, &'static Range)] = &[
        (
            Param::Alpha,
            "alpha",
            "weight of the normalised jerk in the cost",
            &bat::ALPHA,
        ),
        (
            Param::Cutoff,
            "cutoff",
            "low-pass cut-off of τ_ratio, Hz",
            &bat::CUTOFF_HZ,
        ),
        (Param::Rate, "rate", "sensor sample rate, Hz", &bat::RATE_HZ),
        (
            Param::Noise,
            "noise",
            "torque noise (std per sample), N·m",
            &bat::TORQUE_NOISE_NM,
        ),
        (
            Param::AngleNoise,
            "angle_noise",
            "joint-angle noise (std per sample), rad",
            &bat::ANGLE_NOISE_RAD,
        ),
        (
            Param::Tolerance,
            "tol",
            "stop-rule tolerance, m",
            &bat::TOLERANCE_M,
        ),
        (Param::MaxSwings, "max", "swing budget", &bat::MAX_SWINGS),
        (
            Param::Qmax,
            "qmax",
            "pitcher motor-speed limit, rad/s",
            &pitch::QM_DOT_MAX_RAD_S,
        ),
        (
            Param::Pmax,
            "pmax",
            "pitcher power limit, W",
            &pitch::POWER_MAX_W,
        ),
        (
            Param::Taumax,
            "taumax",
            "pitcher torque limit, N·m",
            &pitch::TAU_MAX_NM,
        ),
        (
            Param::Taurate,
            "taurate",
            "pitcher torque-rate limit, N·m/s",
            &pitch::TAU_RATE_MAX_NM_PER_S,
        ),
    ];

    pub fn name(self) -> &'static str {
        Self::ALL
            .iter()
            .find(|(p, ..)| *p == self)
            .map(|(_, n, ..)| *n)
            .unwrap_or("?")
    }

    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL
            .iter()
            .find(|(_, n, ..)| *n == s)
            .map(|(p, ..)| *p)
    }

    /// The physical range of the parameter (see the table above).
    pub fn range(self) -> &'static Range {
        Self::ALL
            .iter()
            .find(|(p, ..)| *p == self)
            .map(|(.., r)| *r)
            .unwrap_or(&bat::ALPHA)
    }

    /// The one check of `set NAME VALUE`: `set rate 1e12: expected 100 ≤ rate ≤ 100000 Hz (…)`.
    pub fn check(self, v: f64) -> Result<f64, String> {
        let r = self.range();
        if r.contains(v) {
            Ok(v)
        } else {
            Err(format!(
                "set {} {}: expected {}",
                self.name(),
                number(v),
                r.describe(self.name())
            ))
        }
    }
}

impl Switch {
    pub fn name(self) -> &'static str {
        match self {
            Switch::Spring => "spring",
            Switch::Exact => "exact",
        }
    }
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "spring" => Some(Switch::Spring),
            "exact" => Some(Switch::Exact),
            _ => None,
        }
    }
}

/// Everything a shell can ask the engine to do.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub enum Command {
    /// Select a profile by name or path (`bats/wood-rod`, `pitchers/dlr-pitcher`, a file).
    Profile(String),
    /// Set the noise seed (re-seeds the generator; hits are kept).
    Seed(u64),
    /// Swing `n` times at the controller's planned x (ignores the stop rule).
    Swing(usize),
    /// Swing until the stop rule fires, with optional overrides of the budget and tolerance.
    Auto {
        max: Option<usize>,
        tol: Option<f64>,
    },
    /// One hit at a chosen x (m, on the range).
    Hit(f64),
    /// Forget all hits (and re-seed with the current seed).
    Reset,
    /// Change a numeric parameter.
    Set(Param, f64),
    /// Switch a pitcher option on or off.
    SetSwitch(Switch, bool),
    /// Hitter: how τ_ratio enters the cost (`set cost inverse|paper`).
    SetCost(crate::hitter::CostForm),
    /// Pitcher: run the optimiser to convergence (warm-started from the last iterate if it was
    /// made under the limits in force; after a change of limits, afresh as `pitch solve`).
    Solve,
    /// Pitcher: `n` optimiser iterations.
    Step(usize),
    /// Pitcher: simulate the current torque profile.
    Pitch,
    /// Pitcher: cancel a running solve.
    Cancel,
    /// Pitcher: execute the last solution's torque profile on the rig.
    Throw,
    /// Halt at once: the rig's motion, the rest of a batch, a solve.
    Stop,
    /// Choose or drive the rig.
    Rig(RigCommand),
}

/// `rig …`: which rig the session drives.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub enum RigCommand {
    /// `rig connect tcp://HOST:PORT`: a network rig (docs/rig-protocol.md).
    Connect(String),
    /// `rig disconnect`: no rig (motions are refused until `rig connect` or `rig sim`).
    Disconnect,
    /// `rig sim`: back to the simulated rig.
    Sim,
    /// `rig arm` / `rig disarm`.
    Arm,
    Disarm,
}

/// Largest `swing N` (each hit keeps its sampled signals and spectrum, ~10–50 kB).
pub const MAX_SWINGS_PER_COMMAND: usize = 10_000;

/// A command line that could not be parsed: 1-based column and what was expected there.
#[derive(Clone, Debug, PartialEq)]
pub struct ParseError {
    pub column: usize,
    pub expected: String,
}

/// The command words, for help texts and error messages.
pub const COMMAND_WORDS: &[&str] = &[
    "profile", "seed", "swing", "auto", "hit", "reset", "set", "solve", "step", "pitch", "throw",
    "stop", "cancel", "rig",
];

/// Longest command line, in characters (a command is a few words; a longer line is not one,
/// and is refused before it is split).
pub const MAX_LINE_CHARS: usize = 4096;

/// Split a line into words with their 1-based start columns (comments already removed), in
/// one pass (columns counted as it goes: linear in the line's length).
pub(crate) fn words(line: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut start: Option<(usize, usize)> = None;
    for (col, (i, ch)) in line.char_indices().enumerate() {
        if ch.is_whitespace() {
            if let Some((c, s)) = start.take() {
                out.push((c, &line[s..i]));
            }
        } else if start.is_none() {
            start = Some((col + 1, i));
        }
    }
    if let Some((c, s)) = start {
        out.push((c, &line[s..]));
    }
    out
}

/// A line over [`MAX_LINE_CHARS`]: the error points at the first character past the limit.
pub(crate) fn check_line_length(line: &str) -> Result<(), ParseError> {
    match line.char_indices().nth(MAX_LINE_CHARS) {
        None => Ok(()),
        Some(_) => Err(ParseError {
            column: MAX_LINE_CHARS + 1,
            expected: format!(
                "line of {} characters: expected a command of at most {MAX_LINE_CHARS} characters",
                line.chars().count()
            ),
        }),
    }
}

pub(crate) fn parse_number(col: usize, w: &str, what: &str) -> Result<f64, ParseError> {
    match w.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(ParseError {
            column: col,
            expected: format!("expected {what}, found `{}`", show(w)),
        }),
    }
}

/// A count from `lo` to `hi`: the error names the range (`swing -1` and `swing 2.5` are read
/// as what they are, not only as "not a whole number"), short enough for the console's
/// 80-column message line. `what` reads after the range: `swings`, `iterations`.
fn parse_count(col: usize, w: &str, what: &str, lo: usize, hi: usize) -> Result<usize, ParseError> {
    w.parse::<usize>().map_err(|_| ParseError {
        column: col,
        expected: format!(
            "expected {lo} to {hi} {what} (a whole number), found `{}`",
            show(w)
        ),
    })
}

/// The whole-number bounds of a count parameter's [`Range`].
fn count_bounds(r: &Range) -> (usize, usize) {
    (r.min as usize, r.max as usize)
}

/// A value read for a quantity with a physical range: the error names the range and why.
fn in_range(col: usize, v: f64, w: &str, name: &str, r: &Range) -> Result<f64, ParseError> {
    if r.contains(v) {
        Ok(v)
    } else {
        Err(ParseError {
            column: col,
            expected: format!("expected {}, found `{}`", r.describe(name), show(w)),
        })
    }
}

/// Largest `step N` (a solve converges in well under 1000 iterations; the solver's own
/// iteration cap is 800).
pub const MAX_STEPS_PER_COMMAND: usize = 10_000;

impl Command {
    /// Parse one command line (no comment, no `expect`: see `script`).
    pub fn parse(line: &str) -> Result<Command, ParseError> {
        check_line_length(line)?;
        let ws = words(line);
        let end_col = line.chars().count() + 1;
        let Some(&(c0, head)) = ws.first() else {
            return Err(ParseError {
                column: 1,
                expected: format!("expected a command ({})", COMMAND_WORDS.join(", ")),
            });
        };
        let arg = |i: usize, what: &str| -> Result<(usize, &str), ParseError> {
            ws.get(i).copied().ok_or_else(|| ParseError {
                column: end_col,
                expected: format!("expected {what} after `{}`", show(head)),
            })
        };
        let no_more = |n: usize| -> Result<(), ParseError> {
            match ws.get(n) {
                Some(&(c, w)) => Err(ParseError {
                    column: c,
                    expected: format!(
                        "expected the end of the line after `{}`, found `{}`",
                        show(head),
                        show(w)
                    ),
                }),
                None => Ok(()),
            }
        };
        let cmd = match head {
            "profile" => {
                let (_, w) = arg(1, "a profile name or path (e.g. bats/wood-rod)")?;
                no_more(2)?;
                Command::Profile(w.to_string())
            }
            "seed" => {
                let (c, w) = arg(1, "a seed (a whole number)")?;
                no_more(2)?;
                Command::Seed(w.parse::<u64>().map_err(|_| ParseError {
                    column: c,
                    expected: format!("expected a seed (a whole number), found `{}`", show(w)),
                })?)
            }
            "swing" => {
                let n = match ws.get(1) {
                    Some(&(c, w)) => {
                        let n = parse_count(c, w, "swings", 1, MAX_SWINGS_PER_COMMAND)?;
                        if n == 0 {
                            return Err(ParseError {
                                column: c,
                                expected: "expected at least 1 swing, found `0`".into(),
                            });
                        }
                        if n > MAX_SWINGS_PER_COMMAND {
                            return Err(ParseError {
                                column: c,
                                expected: format!(
                                    "expected at most {MAX_SWINGS_PER_COMMAND} swings per command \
                                     (every hit keeps its signals in memory), found {n}"
                                ),
                            });
                        }
                        n
                    }
                    None => 1,
                };
                no_more(2)?;
                Command::Swing(n)
            }
            "auto" => {
                let mut max = None;
                let mut tol = None;
                for &(c, w) in &ws[1..] {
                    if let Some(v) = w.strip_prefix("max=") {
                        let (lo, hi) = count_bounds(Param::MaxSwings.range());
                        let m = parse_count(c + 4, v, "swings after max=", lo, hi)?;
                        in_range(c + 4, m as f64, v, "max", Param::MaxSwings.range())?;
                        max = Some(m);
                    } else if let Some(v) = w.strip_prefix("tol=") {
                        let t = parse_number(c + 4, v, "a tolerance in metres after tol=")?;
                        tol = Some(in_range(c + 4, t, v, "tol", Param::Tolerance.range())?);
                    } else {
                        return Err(ParseError {
                            column: c,
                            expected: format!(
                                "expected `max=N` or `tol=METRES`, found `{}`",
                                show(w)
                            ),
                        });
                    }
                }
                Command::Auto { max, tol }
            }
            "hit" => {
                let (c, w) = arg(1, "an impact coordinate x in metres")?;
                no_more(2)?;
                Command::Hit(parse_number(c, w, "an impact coordinate x in metres")?)
            }
            "reset" => {
                no_more(1)?;
                Command::Reset
            }
            "set" => {
                let names: Vec<&str> = Param::ALL
                    .iter()
                    .map(|(_, n, ..)| *n)
                    .chain(["spring", "exact", "cost"])
                    .collect();
                let (c, name) = arg(1, &format!("a parameter ({})", names.join(", ")))?;
                let (vc, v) = arg(2, &format!("a value for `{}`", show(name)))?;
                no_more(3)?;
                if name == "cost" {
                    match crate::hitter::CostForm::from_name(v) {
                        Some(f) => Command::SetCost(f),
                        None => {
                            return Err(ParseError {
                                column: vc,
                                expected: format!(
                                    "expected `inverse` or `paper`, found `{}`",
                                    show(v)
                                ),
                            });
                        }
                    }
                } else if let Some(s) = Switch::from_name(name) {
                    let on = match v {
                        "on" | "true" | "1" => true,
                        "off" | "false" | "0" => false,
                        _ => {
                            return Err(ParseError {
                                column: vc,
                                expected: format!("expected `on` or `off`, found `{}`", show(v)),
                            });
                        }
                    };
                    Command::SetSwitch(s, on)
                } else if let Some(p) = Param::from_name(name) {
                    let value = if p == Param::MaxSwings {
                        let (lo, hi) = count_bounds(p.range());
                        parse_count(vc, v, "swings for `max`", lo, hi)? as f64
                    } else {
                        parse_number(vc, v, &format!("a number for `{name}`"))?
                    };
                    Command::Set(p, in_range(vc, value, v, name, p.range())?)
                } else {
                    return Err(ParseError {
                        column: c,
                        expected: format!(
                            "expected a parameter ({}), found `{}`",
                            names.join(", "),
                            show(name)
                        ),
                    });
                }
            }
            "solve" => {
                no_more(1)?;
                Command::Solve
            }
            "step" => {
                let n = match ws.get(1) {
                    Some(&(c, w)) => {
                        let n = parse_count(c, w, "iterations", 1, MAX_STEPS_PER_COMMAND)?;
                        if n == 0 {
                            return Err(ParseError {
                                column: c,
                                expected: "expected at least 1 iteration, found `0`".into(),
                            });
                        }
                        if n > MAX_STEPS_PER_COMMAND {
                            return Err(ParseError {
                                column: c,
                                expected: format!(
                                    "expected at most {MAX_STEPS_PER_COMMAND} iterations per \
                                     command (a cold Table 2 solve takes 200–2000), found {n}"
                                ),
                            });
                        }
                        n
                    }
                    None => 1,
                };
                no_more(2)?;
                Command::Step(n)
            }
            "pitch" => {
                no_more(1)?;
                Command::Pitch
            }
            "cancel" => {
                no_more(1)?;
                Command::Cancel
            }
            "throw" => {
                no_more(1)?;
                Command::Throw
            }
            "stop" => {
                no_more(1)?;
                Command::Stop
            }
            "rig" => {
                let (c, w) = arg(
                    1,
                    "`connect ADDRESS`, `disconnect`, `sim`, `arm` or `disarm`",
                )?;
                let r = match w {
                    "connect" => {
                        let (ac, a) = arg(2, "a rig address (tcp://HOST:PORT)")?;
                        no_more(3)?;
                        if !a.starts_with("tcp://") {
                            return Err(ParseError {
                                column: ac,
                                expected: format!(
                                    "expected a rig address tcp://HOST:PORT, found `{a}`"
                                ),
                            });
                        }
                        RigCommand::Connect(a.to_string())
                    }
                    "disconnect" => RigCommand::Disconnect,
                    "sim" => RigCommand::Sim,
                    "arm" => RigCommand::Arm,
                    "disarm" => RigCommand::Disarm,
                    other => {
                        return Err(ParseError {
                            column: c,
                            expected: format!(
                                "expected `connect ADDRESS`, `disconnect`, `sim`, `arm` or \
                                 `disarm` after `rig`, found `{other}`"
                            ),
                        });
                    }
                };
                if !matches!(r, RigCommand::Connect(_)) {
                    no_more(2)?;
                }
                Command::Rig(r)
            }
            other => {
                return Err(ParseError {
                    column: c0,
                    expected: format!(
                        "unknown command `{}`: expected one of {}, expect",
                        show(other),
                        COMMAND_WORDS.join(", ")
                    ),
                });
            }
        };
        Ok(cmd)
    }
}

/// Shortest decimal that parses back to the same f64 (Rust's `Display` for f64 does that).
fn num(v: f64) -> String {
    format!("{v}")
}

impl fmt::Display for Command {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Command::Profile(p) => write!(f, "profile {p}"),
            Command::Seed(s) => write!(f, "seed {s}"),
            Command::Swing(n) => write!(f, "swing {n}"),
            Command::Auto { max, tol } => {
                write!(f, "auto")?;
                if let Some(m) = max {
                    write!(f, " max={m}")?;
                }
                if let Some(t) = tol {
                    write!(f, " tol={}", num(*t))?;
                }
                Ok(())
            }
            Command::Hit(x) => write!(f, "hit {}", num(*x)),
            Command::Reset => write!(f, "reset"),
            Command::Set(p, v) => write!(f, "set {} {}", p.name(), num(*v)),
            Command::SetSwitch(s, on) => {
                write!(f, "set {} {}", s.name(), if *on { "on" } else { "off" })
            }
            Command::SetCost(c) => write!(f, "set cost {}", c.name()),
            Command::Solve => write!(f, "solve"),
            Command::Step(n) => write!(f, "step {n}"),
            Command::Pitch => write!(f, "pitch"),
            Command::Cancel => write!(f, "cancel"),
            Command::Throw => write!(f, "throw"),
            Command::Stop => write!(f, "stop"),
            Command::Rig(r) => match r {
                RigCommand::Connect(a) => write!(f, "rig connect {a}"),
                RigCommand::Disconnect => write!(f, "rig disconnect"),
                RigCommand::Sim => write!(f, "rig sim"),
                RigCommand::Arm => write!(f, "rig arm"),
                RigCommand::Disarm => write!(f, "rig disarm"),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_through_display() {
        for line in [
            "profile bats/wood-rod",
            "seed 7",
            "swing 3",
            "auto max=12 tol=0.005",
            "auto",
            "hit 0.12",
            "reset",
            "set alpha 0.5",
            "set max 9",
            "set exact on",
            "set spring off",
            "set cost paper",
            "set cost inverse",
            "solve",
            "step 1",
            "pitch",
            "cancel",
            "throw",
            "stop",
            "rig connect tcp://127.0.0.1:7070",
            "rig disconnect",
            "rig sim",
            "rig arm",
            "rig disarm",
        ] {
            let c = Command::parse(line).unwrap();
            assert_eq!(c.to_string(), line);
            assert_eq!(Command::parse(&c.to_string()).unwrap(), c);
        }
        // 0.1 + 0.2 survives the round trip bit for bit.
        let c = Command::Hit(0.1 + 0.2);
        assert_eq!(Command::parse(&c.to_string()).unwrap(), c);
    }

    #[test]
    fn errors_name_the_column() {
        let e = Command::parse("swing three").unwrap_err();
        assert_eq!(e.column, 7);
        assert!(e.expected.contains("1 to 10000 swings"), "{}", e.expected);
        let e = Command::parse("  jump 3").unwrap_err();
        assert_eq!(e.column, 3);
        assert!(e.expected.starts_with("unknown command `jump`"));
        let e = Command::parse("set colour 3").unwrap_err();
        assert_eq!(e.column, 5);
        let e = Command::parse("auto max=x").unwrap_err();
        assert_eq!(e.column, 10);
        // a key given twice: the last counts (as options do on most command lines)
        assert_eq!(
            Command::parse("auto max=3 tol=0 max=7").unwrap(),
            Command::Auto {
                max: Some(7),
                tol: Some(0.0)
            }
        );
        let e = Command::parse("hit").unwrap_err();
        assert_eq!(e.column, 4);
        let e = Command::parse("swing 10001").unwrap_err();
        assert_eq!(e.column, 7);
        assert!(
            e.expected.starts_with("expected at most 10000 swings"),
            "{}",
            e.expected
        );
        let e = Command::parse("set cost cubic").unwrap_err();
        assert_eq!(e.column, 10);
        assert_eq!(e.expected, "expected `inverse` or `paper`, found `cubic`");
        // zero swings or iterations is no work: refused, not run as one (or silently none)
        let e = Command::parse("step 0").unwrap_err();
        assert_eq!(
            (e.column, e.expected.as_str()),
            (6, "expected at least 1 iteration, found `0`")
        );
        let e = Command::parse("swing 0").unwrap_err();
        assert_eq!(
            (e.column, e.expected.as_str()),
            (7, "expected at least 1 swing, found `0`")
        );
        // a negative or fractional count names the range, not only "a whole number"
        let e = Command::parse("swing -1").unwrap_err();
        assert_eq!(
            (e.column, e.expected.as_str()),
            (7, "expected 1 to 10000 swings (a whole number), found `-1`")
        );
        let e = Command::parse("auto max=-3").unwrap_err();
        assert_eq!(
            e.expected,
            "expected 3 to 10000 swings after max= (a whole number), found `-3`"
        );
        let e = Command::parse("set max 2.5").unwrap_err();
        assert_eq!(
            e.expected,
            "expected 3 to 10000 swings for `max` (a whole number), found `2.5`"
        );
        let e = Command::parse("step -2").unwrap_err();
        assert_eq!(
            e.expected,
            "expected 1 to 10000 iterations (a whole number), found `-2`"
        );
    }
}
