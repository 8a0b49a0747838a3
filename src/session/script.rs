//! The line-oriented script language of `swinglab run` (documented in `docs/script.md`).
//!
//! One command per line (see [`Command::parse`]), `#` starts a comment, blank lines are
//! ignored, plus `expect QUANTITY [OP] VALUE [+- TOL]` which checks a quantity of the engine
//! ([`super::QUANTITIES`]). The whole script is parsed before anything runs, so a typo on the
//! last line costs no simulation time. Errors read `SCRIPT:LINE:COLUMN: what was expected`.
//!
//! Bounds: a script is at most [`MAX_SCRIPT_BYTES`] of UTF-8 text ([`read_script`] stops
//! reading there, so `/dev/zero` or `yes |` end with an error), a line at most
//! [`MAX_LINE_CHARS`](super::command::MAX_LINE_CHARS) characters; parsing is linear in the
//! text. A UTF-8 byte-order mark at the start is skipped.

use super::command::{Command, ParseError, RigCommand, check_line_length, parse_number, words};
use super::{Engine, QUANTITIES, QuantityError, RigMode, quantity_names};
use crate::profile::show;
use std::fmt;
use std::io::Read;

/// Largest script read: 8 MiB (a hand-written script is a few kB; a replayed 10,000-swing
/// session's commands are ≈ 100 kB).
pub const MAX_SCRIPT_BYTES: usize = 8 << 20;

/// The UTF-8 byte-order mark some editors put at the start of a file.
const BOM: char = '\u{feff}';

/// Comparison of an `expect`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op {
    Eq,
    Ne,
    Lt,
    Le,
    Gt,
    Ge,
}

impl Op {
    fn parse(w: &str) -> Option<Op> {
        Some(match w {
            "==" | "=" => Op::Eq,
            "!=" => Op::Ne,
            "<" => Op::Lt,
            "<=" => Op::Le,
            ">" => Op::Gt,
            ">=" => Op::Ge,
            _ => return None,
        })
    }
    pub fn symbol(self) -> &'static str {
        match self {
            Op::Eq => "==",
            Op::Ne => "!=",
            Op::Lt => "<",
            Op::Le => "<=",
            Op::Gt => ">",
            Op::Ge => ">=",
        }
    }
}

/// `expect QUANTITY [OP] VALUE [+- TOL]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Expect {
    pub quantity: String,
    pub op: Op,
    pub value: f64,
    /// Tolerance of `==`/`!=` (and slack of the inequalities); 0 when not given.
    pub tol: f64,
    /// The value of a whole-number quantity compared exactly (`seed`: a u64, which an f64
    /// cannot hold beyond 2⁵³); `value` is then its nearest f64, for display only.
    pub whole: Option<u64>,
}

impl Expect {
    /// Does the whole-number `actual` satisfy the expectation (exactly, no tolerance)?
    pub fn holds_whole(&self, actual: u64) -> bool {
        let v = self.whole.unwrap_or(self.value as u64);
        match self.op {
            Op::Eq => actual == v,
            Op::Ne => actual != v,
            Op::Lt => actual < v,
            Op::Le => actual <= v,
            Op::Gt => actual > v,
            Op::Ge => actual >= v,
        }
    }

    /// Does `actual` satisfy the expectation?
    pub fn holds(&self, actual: f64) -> bool {
        let (v, t) = (self.value, self.tol);
        match self.op {
            Op::Eq => (actual - v).abs() <= t,
            Op::Ne => (actual - v).abs() > t,
            Op::Lt => actual < v + t,
            Op::Le => actual <= v + t,
            Op::Gt => actual > v - t,
            Op::Ge => actual >= v - t,
        }
    }
}

impl fmt::Display for Expect {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.whole {
            Some(w) => write!(f, "{} {} {w}", self.quantity, self.op.symbol())?,
            None => write!(f, "{} {} {}", self.quantity, self.op.symbol(), self.value)?,
        }
        if self.tol > 0.0 {
            write!(f, " +- {}", self.tol)?;
        }
        Ok(())
    }
}

/// What one script line does.
#[derive(Clone, Debug, PartialEq)]
pub enum Item {
    Command(Command),
    Expect(Expect),
}

/// One non-empty line of a script.
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    /// 1-based line number.
    pub line: usize,
    /// 1-based column of the first word.
    pub column: usize,
    /// 1-based column of the first argument (where runtime errors about it point).
    pub arg_column: usize,
    /// The text without the comment.
    pub text: String,
    pub item: Item,
}

/// A parsed script.
#[derive(Clone, Debug, PartialEq)]
pub struct Script {
    /// Name used in messages (the file name, or `-` for stdin).
    pub name: String,
    pub lines: Vec<Line>,
}

/// `SCRIPT:LINE:COLUMN: message`.
#[derive(Clone, Debug, PartialEq)]
pub struct ScriptError {
    pub script: String,
    pub line: usize,
    pub column: usize,
    pub message: String,
}

impl fmt::Display for ScriptError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}:{}:{}: {}",
            self.script, self.line, self.column, self.message
        )
    }
}

impl std::error::Error for ScriptError {}

fn parse_expect(text: &str) -> Result<Expect, ParseError> {
    let ws = words(text);
    let end = text.chars().count() + 1;
    let Some(&(qc, q)) = ws.get(1) else {
        return Err(ParseError {
            column: end,
            expected: "expected a quantity after `expect` (e.g. `expect swings <= 9`)".into(),
        });
    };
    if !QUANTITIES.iter().any(|(n, _)| *n == q) {
        return Err(ParseError {
            column: qc,
            expected: format!(
                "unknown quantity `{}`: expected one of {}",
                show(q),
                quantity_names()
            ),
        });
    }
    let mut i = 2;
    let op = match ws.get(i).and_then(|&(_, w)| Op::parse(w)) {
        Some(op) => {
            i += 1;
            op
        }
        None => Op::Eq,
    };
    let Some(&(vc, v)) = ws.get(i) else {
        return Err(ParseError {
            column: end,
            expected: format!("expected a value to compare `{q}` with"),
        });
    };
    // the seed is a u64: compared exactly, as a whole number
    let whole = if q == "seed" {
        let w: u64 = v.parse().map_err(|_| ParseError {
            column: vc,
            expected: format!(
                "expected a seed to compare with: a whole number 0 ≤ seed ≤ {}, found `{}`",
                u64::MAX,
                show(v)
            ),
        })?;
        if let Some(&(pc, _)) = ws.get(i + 1) {
            return Err(ParseError {
                column: pc,
                expected: "expected the end of the line (a seed is compared exactly, without                            a tolerance)"
                    .into(),
            });
        }
        Some(w)
    } else {
        None
    };
    let value = match whole {
        Some(w) => w as f64,
        None => parse_number(vc, v, &format!("a number to compare `{q}` with"))?,
    };
    i += 1;
    let mut tol = 0.0;
    if let Some(&(pc, pm)) = ws.get(i) {
        if pm != "+-" && pm != "±" {
            return Err(ParseError {
                column: pc,
                expected: format!(
                    "expected `+- TOLERANCE` or the end of the line, found `{}`",
                    show(pm)
                ),
            });
        }
        let Some(&(tc, t)) = ws.get(i + 1) else {
            return Err(ParseError {
                column: end,
                expected: "expected a tolerance after `+-`".into(),
            });
        };
        tol = parse_number(tc, t, "a tolerance (a number >= 0)")?;
        if tol < 0.0 {
            return Err(ParseError {
                column: tc,
                expected: format!("expected a tolerance >= 0, found `{}`", show(t)),
            });
        }
        if let Some(&(xc, x)) = ws.get(i + 2) {
            return Err(ParseError {
                column: xc,
                expected: format!("expected the end of the line, found `{}`", show(x)),
            });
        }
    }
    Ok(Expect {
        quantity: q.to_string(),
        op,
        value,
        tol,
        whole,
    })
}

/// Read a script from `r` (a file, stdin, a FIFO): at most [`MAX_SCRIPT_BYTES`] of UTF-8.
/// Errors name the script, the line and the column where reading stopped.
pub fn read_script(mut r: impl Read, name: &str) -> Result<String, ScriptError> {
    let mut bytes = Vec::new();
    r.by_ref()
        .take(MAX_SCRIPT_BYTES as u64 + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| ScriptError {
            script: name.to_string(),
            line: 1,
            column: 1,
            message: format!("cannot read the script: {e}"),
        })?;
    let at = |bytes: &[u8], offset: usize, message: String| {
        let (line, column) =
            crate::profile::line_col(&String::from_utf8_lossy(&bytes[..offset]), offset);
        ScriptError {
            script: name.to_string(),
            line,
            column,
            message,
        }
    };
    if bytes.len() > MAX_SCRIPT_BYTES {
        return Err(at(
            &bytes,
            MAX_SCRIPT_BYTES,
            format!(
                "the script goes on past {MAX_SCRIPT_BYTES} bytes (8 MiB): expected a script of \
                 commands (is this a stream without end, like /dev/zero or `yes`?)"
            ),
        ));
    }
    String::from_utf8(bytes).map_err(|e| {
        let ok = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        at(
            bytes,
            ok,
            format!(
                "not UTF-8 text: byte 0x{:02x}, expected a script of commands",
                bytes[ok]
            ),
        )
    })
}

/// Parse a whole script; the first error is returned.
pub fn parse(name: &str, text: &str) -> Result<Script, ScriptError> {
    let text = text.strip_prefix(BOM).unwrap_or(text);
    let mut lines = Vec::new();
    for (n, raw) in text.lines().enumerate() {
        check_line_length(raw).map_err(|e| ScriptError {
            script: name.to_string(),
            line: n + 1,
            column: e.column,
            message: e.expected,
        })?;
        let code = raw.split('#').next().unwrap_or("");
        let ws = words(code);
        let Some(&(col, head)) = ws.first() else {
            continue;
        };
        let arg_column = ws.get(1).map(|w| w.0).unwrap_or(col);
        let item = if head == "expect" {
            parse_expect(code).map(Item::Expect)
        } else {
            Command::parse(code).map(Item::Command)
        }
        .map_err(|e| ScriptError {
            script: name.to_string(),
            line: n + 1,
            column: e.column,
            message: e.expected,
        })?;
        lines.push(Line {
            line: n + 1,
            column: col,
            arg_column,
            text: code.trim().to_string(),
            item,
        });
    }
    Ok(Script {
        name: name.to_string(),
        lines,
    })
}

/// The result of one `expect`.
#[derive(Clone, Debug, PartialEq)]
pub struct ExpectResult {
    pub line: usize,
    pub expect: Expect,
    /// `None` when the quantity has no value in this session.
    pub actual: Option<f64>,
    /// The exact value of a whole-number quantity (`seed`).
    pub actual_whole: Option<u64>,
    pub passed: bool,
}

impl fmt::Display for ExpectResult {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let verdict = if self.passed { "ok" } else { "FAILED" };
        match (self.actual_whole, self.actual) {
            (Some(w), _) => write!(f, "expect {}: {verdict} (actual {w})", self.expect),
            (None, Some(a)) => write!(f, "expect {}: {verdict} (actual {a})", self.expect),
            (None, None) => write!(
                f,
                "expect {}: FAILED ({} has no value in this session)",
                self.expect, self.expect.quantity
            ),
        }
    }
}

/// What a run did.
#[derive(Clone, Debug, Default)]
pub struct Outcome {
    pub expects: Vec<ExpectResult>,
    /// The command that failed (the run stops there).
    pub error: Option<ScriptError>,
    /// Commands that failed in a `keep_going` run (replays).
    pub skipped: Vec<ScriptError>,
}

impl Outcome {
    pub fn failed_expects(&self) -> usize {
        self.expects.iter().filter(|e| !e.passed).count()
    }
    /// 0 all good, 1 a command failed, 2 an expectation failed.
    pub fn exit_code(&self) -> u8 {
        if self.error.is_some() {
            1
        } else if self.failed_expects() > 0 {
            2
        } else {
            0
        }
    }
}

/// Run a parsed script on an engine: every command, waiting for the optimiser after each (a
/// headless run); `on_expect` sees each `expect` as it is checked..
pub fn run(
    engine: &mut Engine,
    script: &Script,
    on_expect: &mut dyn FnMut(&ExpectResult),
) -> Outcome {
    run_with(engine, script, on_expect, None)
}

/// How a replay of a recorded session runs its commands.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Replay {
    /// The rig the replay drives (`--rig`) in place of every recorded `rig connect`; `None`:
    /// the simulated rig. A replay never connects to the address it recorded: replaying a file
    /// must not move a robot no one asked it to move.
    pub rig: Option<String>,
}

impl Replay {
    /// What a recorded `rig connect` becomes: the replay's own rig, unless the engine is on it
    /// already (`None`: nothing to do).
    fn rig_command(&self, engine: &Engine) -> Option<Command> {
        let mode = &engine.rig().mode;
        match &self.rig {
            Some(a) if *mode == RigMode::Network(a.clone()) => None,
            Some(a) => Some(Command::Rig(RigCommand::Connect(a.clone()))),
            None if *mode == RigMode::Simulated => None,
            None => Some(Command::Rig(RigCommand::Sim)),
        }
    }
}

/// The addresses a script's `rig connect` commands name, each once, in order (a replay warns
/// that it does not drive them).
pub fn rig_addresses(script: &Script) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for l in &script.lines {
        if let Item::Command(Command::Rig(RigCommand::Connect(a))) = &l.item
            && !out.contains(a)
        {
            out.push(a.clone());
        }
    }
    out
}

/// [`run`], or with `replay` a replay: it goes on after a failed command (a command that failed
/// in the recorded session — e.g. a typo at the console — fails again and is reported in
/// [`Outcome::skipped`], as the original session went on too), and each recorded `rig connect`
/// drives the replay's rig instead ([`Replay`]).
pub fn run_with(
    engine: &mut Engine,
    script: &Script,
    on_expect: &mut dyn FnMut(&ExpectResult),
    replay: Option<&Replay>,
) -> Outcome {
    let keep_going = replay.is_some();
    let mut out = Outcome::default();
    for l in &script.lines {
        match &l.item {
            Item::Command(c) => {
                let instead;
                let c = match (replay, c) {
                    (Some(r), Command::Rig(RigCommand::Connect(_))) => {
                        match r.rig_command(engine) {
                            Some(cmd) => {
                                instead = cmd;
                                &instead
                            }
                            None => continue,
                        }
                    }
                    _ => c,
                };
                // the command, then whatever long work it started (swings, a throw, a solve)
                let r = engine.handle(c);
                let w = engine.wait();
                if let Err(e) = r.and(w) {
                    let column = match c {
                        Command::Profile(_) | Command::Hit(_) | Command::Set(..) => l.arg_column,
                        _ => l.column,
                    };
                    let err = ScriptError {
                        script: script.name.clone(),
                        line: l.line,
                        column,
                        message: e.0,
                    };
                    if keep_going {
                        out.skipped.push(err);
                        continue;
                    }
                    out.error = Some(err);
                    return out;
                }
            }
            Item::Expect(x) => {
                let (actual, passed) = match engine.quantity(&x.quantity) {
                    Ok(a) => (Some(a), x.holds(a)),
                    Err(QuantityError::Unavailable(_)) | Err(QuantityError::Unknown(_)) => {
                        (None, false)
                    }
                };
                // the seed exactly (its f64 above is rounded beyond 2⁵³)
                let actual_whole = (x.quantity == "seed").then(|| engine.seed());
                let passed = match actual_whole {
                    Some(w) => x.holds_whole(w),
                    None => passed,
                };
                let r = ExpectResult {
                    line: l.line,
                    expect: x.clone(),
                    actual,
                    actual_whole,
                    passed,
                };
                on_expect(&r);
                out.expects.push(r);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_issue_example() {
        let text = "profile bats/wood-rod\nseed 7\nswing 3   # opening\nauto max=12 tol=0.005\n\
                    expect sweet_spot_m 0.70 +- 0.03\nexpect swings <= 9\n\n# pitcher\n\
                    profile pitchers/dlr-pitcher\nset qmax 5\nsolve\nexpect distance_m >= 18.5\n";
        let s = parse("ex.swl", text).unwrap();
        assert_eq!(s.lines.len(), 10);
        assert_eq!(s.lines[2].item, Item::Command(Command::Swing(3)));
        assert_eq!(
            s.lines[4].item,
            Item::Expect(Expect {
                quantity: "sweet_spot_m".into(),
                op: Op::Eq,
                value: 0.70,
                tol: 0.03,
                whole: None,
            })
        );
        assert_eq!(s.lines[9].line, 12);
    }

    #[test]
    fn errors_name_script_line_column() {
        let e = parse("s.swl", "seed 1\n  swing x\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "s.swl:2:9: expected 1 to 10000 swings (a whole number), found `x`"
        );
        let e = parse("s.swl", "expect sweetspot 1\n").unwrap_err();
        assert_eq!((e.line, e.column), (1, 8));
        assert!(
            e.message
                .starts_with("unknown quantity `sweetspot`: expected one of sweet_spot_m")
        );
        let e = parse("s.swl", "expect swings <= nine\n").unwrap_err();
        assert_eq!(e.column, 18);
        let e = parse("s.swl", "expect swings <= 9 +-\n").unwrap_err();
        assert_eq!(e.column, 22);
    }

    /// A seed is a u64 compared exactly: 2⁶⁴ − 1 and 2⁶⁴ − 2 are one f64, not one seed.
    #[test]
    fn a_seed_is_compared_as_a_whole_number() {
        let s = parse("s.swl", "expect seed == 18446744073709551614\n").unwrap();
        let Item::Expect(x) = &s.lines[0].item else {
            panic!("an expect")
        };
        assert_eq!(x.whole, Some(u64::MAX - 1));
        assert!(!x.holds_whole(u64::MAX));
        assert!(x.holds_whole(u64::MAX - 1));
        assert_eq!(x.to_string(), "seed == 18446744073709551614");
        for bad in [
            "expect seed == 1.5",
            "expect seed == -1",
            "expect seed == 3 +- 1",
        ] {
            assert!(parse("s.swl", bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn expect_comparisons() {
        let x = |op, value, tol| Expect {
            quantity: "q".into(),
            op,
            value,
            tol,
            whole: None,
        };
        assert!(x(Op::Eq, 0.7, 0.03).holds(0.72));
        assert!(!x(Op::Eq, 0.7, 0.03).holds(0.74));
        assert!(x(Op::Le, 9.0, 0.0).holds(9.0));
        assert!(!x(Op::Lt, 9.0, 0.0).holds(9.0));
        assert!(x(Op::Ge, 18.5, 0.0).holds(18.6));
        assert!(x(Op::Ne, 1.0, 0.0).holds(1.5));
    }
}
