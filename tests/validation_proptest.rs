//! Property-based tests of everything a user hands the program as text (issue 12): profiles
//! (bat and pitcher: every key with a wrong type, out of range, missing, duplicated, unknown,
//! NaN/inf, huge numbers; and garbage) and scripts (random lines, long lines, a BOM, binary
//! garbage). Properties: never a panic; every profile error names file:line:key; every script
//! error names file:line:column. Case counts are small (the CI machine has 2 cores): the whole
//! file runs in seconds.
use proptest::prelude::*;
use std::path::Path;
use swinglab::bat::{BatProfile, Rig};
use swinglab::pitch::PitcherProfile;
use swinglab::profile::Range;
use swinglab::session::Command;
use swinglab::session::script;

const PITCHER: &str = include_str!("../profiles/pitchers/dlr-pitcher.toml");

/// One `key = value` line of a profile, with its dotted path (read by a tracker independent of
/// the library's: the shipped profiles use plain `[table]` / `[[array]]` headers).
#[derive(Clone, Debug)]
struct KeyLine {
    line: usize,
    path: String,
    /// The path with array indices replaced by `[i]` (as in the `ranges::KEYS` tables).
    pattern: String,
    key: String,
}

fn key_lines(text: &str) -> Vec<KeyLine> {
    let mut table = String::new();
    let mut pattern = String::new();
    let mut counts = std::collections::HashMap::<String, usize>::new();
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let l = raw.split('#').next().unwrap().trim();
        if let Some(h) = l.strip_prefix("[[").and_then(|l| l.strip_suffix("]]")) {
            let n = counts.entry(h.to_string()).or_insert(0);
            table = format!("{h}[{n}]");
            pattern = format!("{h}[i]");
            *n += 1;
        } else if let Some(h) = l.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            table = h.to_string();
            pattern = h.to_string();
        } else if let Some((k, _)) = l.split_once('=') {
            let k = k.trim().to_string();
            let q = |t: &str| {
                if t.is_empty() {
                    k.clone()
                } else {
                    format!("{t}.{k}")
                }
            };
            out.push(KeyLine {
                line: i + 1,
                path: q(&table),
                pattern: q(&pattern),
                key: k.clone(),
            });
        }
    }
    out
}

fn range_of(pattern: &str) -> Option<&'static Range> {
    swinglab::bat::profile::ranges::KEYS
        .iter()
        .chain(swinglab::pitch::profile::ranges::KEYS)
        .find(|(k, _)| *k == pattern)
        .map(|(_, r)| *r)
}

#[derive(Clone, Debug)]
enum Mutation {
    /// Replace the value (wrong type, NaN/inf, huge numbers, out of range).
    Value(String),
    /// Out of the key's physical range (`true`: above it).
    OutOfRange(bool),
    Missing,
    Duplicate,
    Unknown,
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        prop::sample::select(vec![
            "\"abc\"",
            "true",
            "[1, 2]",
            "{ a = 1 }",
            "1979-05-27",
            "nan",
            "inf",
            "-inf",
            "1e999",
            "99999999999999999999",
            "1e308",
            "-1e308",
            "1e-308",
            "0",
            "-1",
            "2.5",
            "\"\"",
        ])
        .prop_map(|v| Mutation::Value(v.to_string())),
        any::<bool>().prop_map(Mutation::OutOfRange),
        Just(Mutation::Missing),
        Just(Mutation::Duplicate),
        Just(Mutation::Unknown),
    ]
}

/// Apply `m` to line `kl` of `text`; `Some(key)` is the key the error must name (`None`: any).
fn apply(text: &str, kl: &KeyLine, m: &Mutation) -> Option<(String, Option<String>)> {
    let lines: Vec<&str> = text.lines().collect();
    let l = lines[kl.line - 1];
    let mut out: Vec<String> = Vec::new();
    let mut expect = Some(kl.path.clone());
    for (i, line) in lines.iter().enumerate() {
        if i + 1 != kl.line {
            out.push(line.to_string());
            continue;
        }
        match m {
            Mutation::Value(v) => {
                out.push(format!("{} = {v}", kl.key));
                // A value that is valid for the key may load, or fail a cross-check elsewhere.
                expect = None;
            }
            Mutation::OutOfRange(above) => {
                let r = range_of(&kl.pattern)?;
                let v = if *above {
                    r.max * 10.0 + 1.0
                } else if r.min > 0.0 {
                    r.min / 10.0
                } else {
                    r.min - 1.0 - r.min.abs()
                };
                out.push(format!("{} = {v:e}", kl.key));
            }
            Mutation::Missing => expect = None,
            Mutation::Duplicate => {
                out.push(line.to_string());
                out.push(line.to_string());
            }
            Mutation::Unknown => {
                out.push(l.replacen(&kl.key, &format!("{}_typo", kl.key), 1));
                expect = Some(format!("{}_typo", kl.path));
            }
        }
    }
    Some((out.join("\n") + "\n", expect))
}

/// The properties of one profile error.
fn check_error(e: &swinglab::profile::ProfileError, file: &str, expect: &Option<String>) {
    let s = e.to_string();
    let line = e.line.unwrap_or_else(|| panic!("no line: {s}"));
    let key = e.key.as_deref().unwrap_or_else(|| panic!("no key: {s}"));
    assert!(
        s.starts_with(&format!("{file}:{line}: key {key}")),
        "file:line:key first: {s}"
    );
    if let Some(k) = expect {
        assert_eq!(key, k, "{s}");
    }
    assert!(s.len() < 1000, "errors stay short: {s}");
}

fn bat_texts() -> Vec<&'static str> {
    swinglab::bat::SHIPPED.iter().map(|(_, t)| *t).collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn every_bat_profile_key_mutated(which in 0usize..8, pick in any::<prop::sample::Index>(), m in mutation()) {
        let text = bat_texts()[which];
        let keys = key_lines(text);
        let kl = pick.get(&keys).clone();
        if let Some((t, expect)) = apply(text, &kl, &m) {
            match BatProfile::from_toml(&t, Path::new("b.toml")) {
                Err(e) => check_error(&e, "b.toml", &expect),
                Ok(p) => {
                    prop_assert!(expect.is_none(), "{m:?} of {} loaded", kl.path);
                    // A loadable profile builds a rig or says why, with file:line:key.
                    if let Err(swinglab::bat::RigError::Profile(e)) = Rig::new(&p) {
                        check_error(&e, "b.toml", &None);
                    }
                }
            }
        }
    }

    #[test]
    fn every_pitcher_profile_key_mutated(pick in any::<prop::sample::Index>(), m in mutation()) {
        let keys = key_lines(PITCHER);
        let kl = pick.get(&keys).clone();
        if let Some((t, expect)) = apply(PITCHER, &kl, &m) {
            match PitcherProfile::from_toml(&t, Path::new("p.toml")) {
                Err(e) => check_error(&e, "p.toml", &expect),
                Ok(_) => prop_assert!(expect.is_none(), "{m:?} of {} loaded", kl.path),
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// Garbage spliced into a profile: a parse error names file and line (and a key when the
    /// garbage sits in a key's place); never a panic.
    #[test]
    fn garbage_in_profiles(which in 0usize..9, at in any::<prop::sample::Index>(), junk in ".{0,40}") {
        let text = if which == 8 { PITCHER } else { bat_texts()[which] };
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        let i = at.index(lines.len());
        lines.insert(i, junk);
        let t = lines.join("\n");
        let r = if which == 8 {
            PitcherProfile::from_toml(&t, Path::new("g.toml")).err()
        } else {
            BatProfile::from_toml(&t, Path::new("g.toml")).err()
        };
        if let Some(e) = r {
            let s = e.to_string();
            prop_assert!(e.line.is_some() && s.starts_with("g.toml:"), "{s}");
        }
    }
}

/// Words a script line is made of: commands, numbers of every size, garbage.
fn word() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(vec![
            "profile",
            "seed",
            "swing",
            "auto",
            "hit",
            "reset",
            "set",
            "solve",
            "step",
            "pitch",
            "cancel",
            "expect",
            "rate",
            "noise",
            "cutoff",
            "alpha",
            "tol",
            "max",
            "qmax",
            "cost",
            "on",
            "off",
            "max=3",
            "tol=0.01",
            "+-",
            "<=",
            "==",
            "#",
            "1",
            "0",
            "-1",
            "1e12",
            "1e308",
            "nan",
            "inf",
            "0.5",
            "swings",
            "sweet_spot_m",
            "\u{feff}",
            "ü",
            "\t",
        ])
        .prop_map(str::to_string),
        any::<f64>().prop_map(|v| v.to_string()),
        "[^\n]{0,12}",
    ]
}

fn line() -> impl Strategy<Value = String> {
    prop::collection::vec(word(), 0..6).prop_map(|w| w.join(" "))
}

fn check_script_error(e: &script::ScriptError, name: &str, text: &str) {
    let s = e.to_string();
    assert!(e.line >= 1 && e.column >= 1, "{s}");
    let n_lines = text.lines().count().max(1);
    assert!(e.line <= n_lines + 1, "line {} of {n_lines}: {s}", e.line);
    assert!(
        s.starts_with(&format!("{name}:{}:{}: ", e.line, e.column)),
        "file:line:column first: {s}"
    );
    assert!(s.len() < 1000, "errors stay short: {}", s.len());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn random_scripts(lines in prop::collection::vec(line(), 0..12), bom in any::<bool>()) {
        let body = lines.join("\n");
        let text = if bom { format!("\u{feff}{body}") } else { body.clone() };
        match script::parse("s.swl", &text) {
            Err(e) => check_script_error(&e, "s.swl", &text),
            Ok(s) => {
                // A BOM changes nothing.
                prop_assert_eq!(script::parse("s.swl", &body).ok(), Some(s));
            }
        }
    }

    #[test]
    fn long_lines(n in 0usize..10_000, c in prop::sample::select(vec!['x', ' ', 'é', '1'])) {
        let text = format!("seed 1\nswing {}\n", c.to_string().repeat(n));
        match script::parse("l.swl", &text) {
            Err(e) => {
                check_script_error(&e, "l.swl", &text);
                if n + 6 > swinglab::session::command::MAX_LINE_CHARS {
                    prop_assert_eq!((e.line, e.column), (2, 4097));
                }
            }
            Ok(_) => prop_assert!(n + 6 <= swinglab::session::command::MAX_LINE_CHARS),
        }
    }

    #[test]
    fn binary_garbage(bytes in prop::collection::vec(any::<u8>(), 0..300)) {
        match script::read_script(&bytes[..], "b.swl") {
            Err(e) => {
                let lossy = String::from_utf8_lossy(&bytes);
                check_script_error(&e, "b.swl", &lossy);
            }
            Ok(text) => {
                if let Err(e) = script::parse("b.swl", &text) {
                    check_script_error(&e, "b.swl", &text);
                }
            }
        }
    }

    /// `set NAME V` is read within the parameter's range or refused at the value's column.
    #[test]
    fn set_values(i in 0usize..11, v in prop_oneof![any::<f64>(), -1e6f64..1e6, 0f64..2.0]) {
        let (p, name, _, r) = swinglab::session::Param::ALL[i];
        let line = format!("set {name} {v}");
        match Command::parse(&line) {
            Ok(Command::Set(q, x)) => {
                prop_assert_eq!(q, p);
                prop_assert!(r.contains(x), "{line}");
            }
            Ok(c) => prop_assert!(false, "{line}: {c:?}"),
            Err(e) => prop_assert_eq!(e.column, 6 + name.chars().count()),
        }
    }
}
