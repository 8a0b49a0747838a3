//! Engine commands and their script syntax (one line each). `Display` writes a command back in
//! the syntax [`Command::parse`] reads, so the `/command` topic of a recording replays.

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

impl Param {
    pub const ALL: &'static [(Param, &'static str, &'static str)] = &[
        (
            Param::Alpha,
            "alpha",
            "weight of the normalised jerk in the cost",
        ),
        (Param::Cutoff, "cutoff", "low-pass cut-off of τ_ratio, Hz"),
        (Param::Rate, "rate", "sensor sample rate, Hz"),
        (Param::Noise, "noise", "torque noise (std per sample), N·m"),
        (
            Param::AngleNoise,
            "angle_noise",
            "joint-angle noise (std per sample), rad",
        ),
        (Param::Tolerance, "tol", "stop-rule tolerance, m"),
        (Param::MaxSwings, "max", "swing budget"),
        (Param::Qmax, "qmax", "pitcher motor-speed limit, rad/s"),
        (Param::Pmax, "pmax", "pitcher power limit, W"),
        (Param::Taumax, "taumax", "pitcher torque limit, N·m"),
        (
            Param::Taurate,
            "taurate",
            "pitcher torque-rate limit, N·m/s",
        ),
    ];

    pub fn name(self) -> &'static str {
        Self::ALL
            .iter()
            .find(|(p, _, _)| *p == self)
            .map(|(_, n, _)| *n)
            .unwrap_or("?")
    }

    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL
            .iter()
            .find(|(_, n, _)| *n == s)
            .map(|(p, _, _)| *p)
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
    /// Pitcher: run the optimiser to convergence (warm-started from the last iterate).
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

/// Split a line into words with their 1-based start columns (comments already removed).
pub(crate) fn words(line: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, ch) in line.char_indices() {
        if ch.is_whitespace() {
            if let Some(s) = start.take() {
                out.push((s, &line[s..i]));
            }
        } else if start.is_none() {
            start = Some(i);
        }
    }
    if let Some(s) = start {
        out.push((s, &line[s..]));
    }
    out.into_iter()
        .map(|(b, w)| (line[..b].chars().count() + 1, w))
        .collect()
}

pub(crate) fn parse_number(col: usize, w: &str, what: &str) -> Result<f64, ParseError> {
    match w.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(ParseError {
            column: col,
            expected: format!("expected {what}, found `{w}`"),
        }),
    }
}

fn parse_count(col: usize, w: &str, what: &str) -> Result<usize, ParseError> {
    w.parse::<usize>().map_err(|_| ParseError {
        column: col,
        expected: format!("expected {what} (a whole number), found `{w}`"),
    })
}

impl Command {
    /// Parse one command line (no comment, no `expect`: see `script`).
    pub fn parse(line: &str) -> Result<Command, ParseError> {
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
                expected: format!("expected {what} after `{head}`"),
            })
        };
        let no_more = |n: usize| -> Result<(), ParseError> {
            match ws.get(n) {
                Some(&(c, w)) => Err(ParseError {
                    column: c,
                    expected: format!("expected the end of the line after `{head}`, found `{w}`"),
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
                    expected: format!("expected a seed (a whole number), found `{w}`"),
                })?)
            }
            "swing" => {
                let n = match ws.get(1) {
                    Some(&(c, w)) => {
                        let n = parse_count(c, w, "a number of swings")?;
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
                        let m = parse_count(c + 4, v, "a swing budget after max=")?;
                        if m > MAX_SWINGS_PER_COMMAND {
                            return Err(ParseError {
                                column: c + 4,
                                expected: format!(
                                    "expected a swing budget of at most {MAX_SWINGS_PER_COMMAND}, found {m}"
                                ),
                            });
                        }
                        max = Some(m);
                    } else if let Some(v) = w.strip_prefix("tol=") {
                        tol = Some(parse_number(c + 4, v, "a tolerance in metres after tol=")?);
                    } else {
                        return Err(ParseError {
                            column: c,
                            expected: format!("expected `max=N` or `tol=METRES`, found `{w}`"),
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
                    .map(|(_, n, _)| *n)
                    .chain(["spring", "exact", "cost"])
                    .collect();
                let (c, name) = arg(1, &format!("a parameter ({})", names.join(", ")))?;
                let (vc, v) = arg(2, &format!("a value for `{name}`"))?;
                no_more(3)?;
                if name == "cost" {
                    match crate::hitter::CostForm::from_name(v) {
                        Some(f) => Command::SetCost(f),
                        None => {
                            return Err(ParseError {
                                column: vc,
                                expected: format!("expected `inverse` or `paper`, found `{v}`"),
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
                                expected: format!("expected `on` or `off`, found `{v}`"),
                            });
                        }
                    };
                    Command::SetSwitch(s, on)
                } else if let Some(p) = Param::from_name(name) {
                    let value = if p == Param::MaxSwings {
                        parse_count(vc, v, "a swing budget")? as f64
                    } else {
                        parse_number(vc, v, &format!("a number for `{name}`"))?
                    };
                    Command::Set(p, value)
                } else {
                    return Err(ParseError {
                        column: c,
                        expected: format!(
                            "expected a parameter ({}), found `{name}`",
                            names.join(", ")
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
                    Some(&(c, w)) => parse_count(c, w, "a number of iterations")?,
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
                        "unknown command `{other}`: expected one of {}, expect",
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
        assert!(e.expected.contains("a number of swings"), "{}", e.expected);
        let e = Command::parse("  jump 3").unwrap_err();
        assert_eq!(e.column, 3);
        assert!(e.expected.starts_with("unknown command `jump`"));
        let e = Command::parse("set colour 3").unwrap_err();
        assert_eq!(e.column, 5);
        let e = Command::parse("auto max=x").unwrap_err();
        assert_eq!(e.column, 10);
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
    }
}
