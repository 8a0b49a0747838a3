//! Shared profile plumbing: locating profile files, reading them with bounds, parsing TOML with
//! helpful errors, and validating values against physical ranges with messages that name the
//! file, the line, the key, the value as written and what was expected:
//!
//! ```text
//! profiles/bats/x.toml:12: key ball.contact_time_s = 10: expected 1e-5 ≤ contact_time_s ≤ 0.05 s (…)
//! ```
//!
//! Every key of a profile has a [`Range`] (its unit and the reason for its bounds) next to the
//! profile's reader (`bat::profile::ranges`, `pitch::profile::ranges`); keys that depend on
//! each other are cross-checked there too.

use serde::de::DeserializeOwned;
use std::fmt;
use std::io::Read;
use std::path::{Path, PathBuf};

/// Largest profile file read (the shipped ones are below 10 kB; a bigger file is not a profile,
/// and `/dev/zero` must not be read without bound).
pub const MAX_PROFILE_BYTES: u64 = 1 << 20;

/// Characters of a value shown in an error before it is abbreviated.
pub const SHOWN_CHARS: usize = 60;

/// A broken profile: always names the file, and where it can the key, line and value.
#[derive(Debug, Clone, PartialEq)]
pub struct ProfileError {
    pub file: PathBuf,
    /// Dotted key path, e.g. `bat.length_m` or `bat.stations[2].x_m`.
    pub key: Option<String>,
    /// 1-based line number in the file.
    pub line: Option<usize>,
    /// The offending value as written, abbreviated by [`show`] (the constructors here do).
    pub value: Option<String>,
    /// What was expected, or the parser's own message.
    pub expected: String,
}

impl fmt::Display for ProfileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        write!(f, ": ")?;
        if let Some(key) = &self.key {
            write!(f, "key {key}")?;
            if let Some(v) = &self.value {
                write!(f, " = {v}")?;
            }
            write!(f, ": ")?;
        } else if let Some(v) = &self.value {
            write!(f, "value {v}: ")?;
        }
        write!(f, "{}", self.expected)
    }
}

impl std::error::Error for ProfileError {}

// ---------------------------------------------------------------------------------------------
// Ranges and how values are shown
// ---------------------------------------------------------------------------------------------

/// The physically meaningful closed interval of one quantity, its unit and why.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    pub min: f64,
    pub max: f64,
    /// SI unit as shown after the bounds ("" for a pure number).
    pub unit: &'static str,
    /// One line: a source or a physical argument for the bounds.
    pub why: &'static str,
}

impl Range {
    pub const fn new(min: f64, max: f64, unit: &'static str, why: &'static str) -> Self {
        Self {
            min,
            max,
            unit,
            why,
        }
    }

    /// Finite and within the bounds.
    pub fn contains(&self, v: f64) -> bool {
        v.is_finite() && v >= self.min && v <= self.max
    }

    /// `A ≤ NAME ≤ B UNIT (why)`.
    pub fn describe(&self, name: &str) -> String {
        bounds_text(self.min, self.max, name, self.unit, self.why)
    }
}

/// `A ≤ NAME ≤ B UNIT (why)` for bounds known only at run time (cross-checked keys).
pub fn bounds_text(min: f64, max: f64, name: &str, unit: &str, why: &str) -> String {
    let unit = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    format!("{} ≤ {name} ≤ {}{unit} ({why})", bound(min), bound(max))
}

/// A computed value for a message, to 12 significant digits: a computed bound (`bat.length_m −
/// range.length_m`) reads 0.6, not 0.6000000000000001.
pub fn bound(v: f64) -> String {
    match format!("{v:.11e}").parse::<f64>() {
        Ok(r) if v.is_finite() => number(r),
        _ => number(v),
    }
}

/// A number as a person writes it: plain between 1e-3 and 1e6, else in exponent form (Rust's
/// `Display` writes 1e300 with 301 digits). Both forms parse back to the same f64.
pub fn number(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() || (1e-3..1e6).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// A value for an error message: control characters escaped, and cut after [`SHOWN_CHARS`]
/// characters with the full length said (a 100,000-element array is not echoed whole).
pub fn show(s: &str) -> String {
    let mut out = String::new();
    let mut n = 0usize;
    for ch in s.chars() {
        if n < SHOWN_CHARS {
            if ch.is_control() {
                out.extend(ch.escape_default());
            } else {
                out.push(ch);
            }
        }
        n += 1;
    }
    if n > SHOWN_CHARS {
        out.push_str(&format!("… ({n} characters)"));
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Locating and reading profile files
// ---------------------------------------------------------------------------------------------

/// Where the profile directory came from (said in notes: a name may resolve outside `./`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProfilesSource {
    /// `$SWINGLAB_PROFILES`.
    Env,
    /// `./profiles`.
    Local,
    /// The source tree's `profiles/` (the build tree; `cargo run` from anywhere).
    BuildTree,
}

impl ProfilesSource {
    /// Where the directory came from, for messages, with what is wrong with
    /// `$SWINGLAB_PROFILES` if anything ([`env_profiles_problem`], read now).
    pub fn describe(self) -> String {
        let problem = env_profiles_problem();
        match (self, problem) {
            (ProfilesSource::Env, Some(p)) => p,
            (ProfilesSource::Env, None) => "$SWINGLAB_PROFILES".into(),
            (other, problem) => {
                let base = match other {
                    ProfilesSource::Local => "./profiles",
                    _ => "the build tree's profiles; there is no ./profiles here",
                };
                match problem {
                    Some(p) => format!("{base}; {p}"),
                    None => base.into(),
                }
            }
        }
    }
}

/// The environment variable that moves the profile directory.
const PROFILES_ENV: &str = "SWINGLAB_PROFILES";

/// `$SWINGLAB_PROFILES` when it names a directory to look in: set and not empty. An empty value
/// is ignored, as the XDG Base Directory spec ignores an empty `$XDG_CONFIG_HOME`
/// (`SWINGLAB_PROFILES=$UNSET_VAR` must not make every name relative to "").
fn env_profiles_dir() -> Option<PathBuf> {
    std::env::var_os(PROFILES_ENV)
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
}

/// What is wrong with `$SWINGLAB_PROFILES`, if anything: `SWINGLAB_PROFILES=/x: no such
/// directory`, `…: not a directory`, or that it is empty and ignored. `None` when it is unset or
/// names a directory.
pub fn env_profiles_problem() -> Option<String> {
    let value = std::env::var_os(PROFILES_ENV)?;
    if value.is_empty() {
        return Some(format!("{PROFILES_ENV} is set but empty: ignored"));
    }
    let dir = Path::new(&value);
    let what = match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => return None,
        Ok(_) => "not a directory".to_string(),
        Err(e)
            if matches!(
                e.kind(),
                std::io::ErrorKind::NotFound | std::io::ErrorKind::NotADirectory
            ) =>
        {
            "no such directory".to_string()
        }
        Err(e) => format!("cannot read it as a directory: {e}"),
    };
    Some(format!("{PROFILES_ENV}={}: {what}", dir.display()))
}

/// The build tree's profile directory (the last place a name is looked up).
pub const BUILD_TREE_PROFILES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/profiles");

/// Directory holding `bats/`, `pitchers/` and `scripts/`, and where that came from.
///
/// `SWINGLAB_PROFILES` wins (unless empty: [`env_profiles_dir`]); then `./profiles` if it
/// exists; then the source tree's `profiles/` (so `cargo run` and the tests work from any
/// directory).
pub fn profiles_dir_with_source() -> (PathBuf, ProfilesSource) {
    if let Some(dir) = env_profiles_dir() {
        return (dir, ProfilesSource::Env);
    }
    let local = PathBuf::from("profiles");
    if local.is_dir() {
        return (local, ProfilesSource::Local);
    }
    (
        PathBuf::from(BUILD_TREE_PROFILES),
        ProfilesSource::BuildTree,
    )
}

/// See [`profiles_dir_with_source`].
pub fn profiles_dir() -> PathBuf {
    profiles_dir_with_source().0
}

/// A profile argument resolved to a file.
#[derive(Clone, Debug, PartialEq)]
pub struct Found {
    pub path: PathBuf,
    /// `None`: the argument was a path that exists; `Some`: found by name in that directory.
    pub by_name: Option<ProfilesSource>,
}

impl Found {
    /// A note for stderr when the file came from somewhere the user may not expect (the build
    /// tree), `None` otherwise.
    pub fn note(&self, arg: &str) -> Option<String> {
        (self.by_name == Some(ProfilesSource::BuildTree)).then(|| {
            format!(
                "profile `{arg}` is {} (from {})",
                self.path.display(),
                ProfilesSource::BuildTree.describe()
            )
        })
    }
}

/// The candidates for `arg` in the order they are tried: the argument as given, then `NAME`
/// and `KIND/NAME` under [`profiles_dir`] (`.toml` added when missing).
fn candidates(arg: &str, kind: &str) -> (Vec<PathBuf>, ProfilesSource) {
    let (dir, source) = profiles_dir_with_source();
    let with_ext = |p: PathBuf| {
        if p.extension().is_some_and(|e| e == "toml") {
            p
        } else {
            let mut s = p.into_os_string();
            s.push(".toml");
            PathBuf::from(s)
        }
    };
    let mut out = vec![PathBuf::from(arg)];
    // An absolute argument is a path, never a name (`dir.join("/x")` would be `/x` again).
    if !Path::new(arg).is_absolute() && !arg.is_empty() {
        out.push(with_ext(dir.join(arg)));
        out.push(with_ext(dir.join(kind).join(arg)));
    }
    out.dedup();
    (out, source)
}

/// Resolve a profile argument (`kind` is `bats` or `pitchers`): the argument itself if anything
/// exists there (a directory or a device is reported as such when read), else the first
/// existing `NAME`/`KIND/NAME` under [`profiles_dir`], else `KIND/NAME.toml` there (which then
/// fails to read). [`find`] says everything that was tried.
pub fn resolve(arg: &str, kind: &str) -> PathBuf {
    match find(arg, kind) {
        Ok(f) => f.path,
        Err(_) => candidates(arg, kind).0.pop().unwrap_or_else(|| arg.into()),
    }
}

/// Every path tried for `arg` as one of `kinds`, in order, without repeats.
pub fn tried(arg: &str, kinds: &[&str]) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = Vec::new();
    for k in kinds {
        for c in candidates(arg, k).0 {
            if !out.contains(&c) {
                out.push(c);
            }
        }
    }
    out
}

/// [`resolve`], or an error naming every path tried.
pub fn find(arg: &str, kind: &str) -> Result<Found, ProfileError> {
    let (cands, source) = candidates(arg, kind);
    for (i, c) in cands.iter().enumerate() {
        // `exists` follows symlinks; a dangling link is "not found" like a missing file.
        if c.exists() {
            return Ok(Found {
                path: c.clone(),
                by_name: (i > 0).then_some(source),
            });
        }
    }
    let tried: Vec<String> = cands.iter().map(|p| p.display().to_string()).collect();
    let expected = match (source, env_profiles_problem()) {
        // the directory names are looked up in is not one: say that first
        (ProfilesSource::Env, Some(problem)) => format!(
            "profile not found: {problem} (names are looked up there); looked for {}",
            tried.join(", ")
        ),
        _ => format!(
            "profile not found: expected a file, or a name under {} ({}); looked for {}",
            profiles_dir().display(),
            source.describe(),
            tried.join(", ")
        ),
    };
    Err(ProfileError {
        file: PathBuf::from(arg),
        key: None,
        line: None,
        value: None,
        expected,
    })
}

/// What a non-regular file is, for the error message.
fn file_kind(meta: &std::fs::Metadata) -> &'static str {
    let t = meta.file_type();
    if t.is_dir() {
        return "a directory";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    "not a regular file"
}

/// Read a profile file: a regular file of at most [`MAX_PROFILE_BYTES`] of UTF-8 text.
/// Errors say what the path is (a directory, a FIFO, a device) and which path was tried.
pub fn read_text(path: &Path) -> Result<String, ProfileError> {
    let fail = |line: Option<usize>, expected: String| ProfileError {
        file: path.to_path_buf(),
        key: None,
        line,
        value: None,
        expected,
    };
    let meta =
        std::fs::metadata(path).map_err(|e| fail(None, format!("cannot read profile: {e}")))?;
    if !meta.is_file() {
        return Err(fail(
            None,
            format!(
                "cannot read profile: {} is {}, expected a regular TOML file",
                path.display(),
                file_kind(&meta)
            ),
        ));
    }
    let too_big = |n: u64| {
        fail(
            None,
            format!(
                "cannot read profile: {n} bytes or more, expected at most {MAX_PROFILE_BYTES} \
                 bytes (a profile is a page of TOML; the shipped ones are below 10 kB)"
            ),
        )
    };
    if meta.len() > MAX_PROFILE_BYTES {
        return Err(too_big(meta.len()));
    }
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_PROFILE_BYTES + 1).read_to_end(&mut bytes))
        .map_err(|e| fail(None, format!("cannot read profile: {e}")))?;
    if bytes.len() as u64 > MAX_PROFILE_BYTES {
        return Err(too_big(bytes.len() as u64));
    }
    String::from_utf8(bytes).map_err(|e| {
        let ok = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        let (line, col) = line_col(&String::from_utf8_lossy(&bytes[..ok]), ok);
        fail(
            Some(line),
            format!(
                "not UTF-8 text: byte 0x{:02x} at column {col}, expected a TOML file",
                bytes[ok]
            ),
        )
    })
}

/// 1-based line and column (in characters) of byte `offset` of `text`.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = floor_char_boundary(text, offset);
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[start..].chars().count() + 1)
}

fn floor_char_boundary(text: &str, offset: usize) -> usize {
    let mut o = offset.min(text.len());
    while !text.is_char_boundary(o) {
        o -= 1;
    }
    o
}

fn line_of_offset(text: &str, offset: usize) -> usize {
    line_col(text, offset).0
}

// ---------------------------------------------------------------------------------------------
// Parsing
// ---------------------------------------------------------------------------------------------

/// Refuse a profile of the other kind before reading it key by key: a pitcher profile (it has
/// `[arm]`) given where a bat is expected, or a bat profile (`[bat]`) where a pitcher is, is
/// named for what it is instead of failing on its first foreign key.
pub fn check_kind(text: &str, file: &Path, want_bat: bool) -> Result<(), ProfileError> {
    let Ok(t) = text.parse::<toml::Table>() else {
        return Ok(()); // the parser's own error follows, with its line
    };
    let (is_bat, is_pitcher) = (t.contains_key("bat"), t.contains_key("arm"));
    let c = Checker::new(text, file);
    match (want_bat, is_bat, is_pitcher) {
        (true, false, true) => Err(c.error(
            "arm",
            "[arm]",
            "expected a bat profile (with a [bat] table); this is a pitcher profile (it has \
             [arm]): use it with `pitch …` or as `pitchers/NAME`",
        )),
        (false, true, false) => Err(c.error(
            "bat",
            "[bat]",
            "expected a pitcher profile (with an [arm] table); this is a bat profile (it has \
             [bat]): use it with `bat …` or as `bats/NAME`",
        )),
        _ => Ok(()),
    }
}

/// Deserialize TOML text into `T` (which should use `#[serde(deny_unknown_fields)]` so typos
/// are errors). The parser's error is given the line, the dotted key and the value as written
/// (it knows only a byte span): wrong types, unknown, missing and duplicate keys all name them.
pub fn parse_toml<T: DeserializeOwned>(text: &str, file: &Path) -> Result<T, ProfileError> {
    toml::from_str::<T>(text).map_err(|e| parse_error(text, file, e.message(), e.span()))
}

fn parse_error(
    text: &str,
    file: &Path,
    msg: &str,
    span: Option<std::ops::Range<usize>>,
) -> ProfileError {
    let msg = msg.trim();
    let backticked = msg
        .split('`')
        .nth(1)
        .filter(|_| msg.matches('`').count() >= 2)
        .map(str::to_string);
    let start = span.as_ref().map_or(0, |s| s.start.min(text.len()));
    let mut e = ProfileError {
        file: file.to_path_buf(),
        key: None,
        line: Some(line_of_offset(text, start)),
        value: None,
        expected: msg.to_string(),
    };
    let keys = KeyIndex::new(text);
    if msg.starts_with("missing field") {
        // The span covers the table (its header, inline table or dotted key) that lacks the
        // key; an empty span is the top level.
        let table = match &span {
            Some(s) if !s.is_empty() => key_path_at(text, s.start).unwrap_or_default(),
            _ => String::new(),
        };
        if let Some(leaf) = backticked {
            let key = qualify(&table, &leaf);
            e.expected = if table.is_empty() {
                format!("missing: the profile needs `{leaf}`")
            } else {
                format!("missing: [{}] needs `{leaf}`", strip_index(&table))
            };
            e.key = Some(key);
        }
        return e;
    }
    let key = key_path_at(text, start);
    if let Some(k) = &key {
        if msg.starts_with("invalid type") || msg.contains("overflow") || msg.contains("invalid") {
            if let Some(s) = &span
                && !s.is_empty()
            {
                e.value = text.get(s.clone()).map(show);
            }
        } else {
            e.value = keys.value_of_occurrence(k, start).map(show);
        }
        if msg == "duplicate key" {
            match keys.first(k).filter(|f| f.key_offset < start) {
                Some(first) => {
                    e.expected = format!(
                        "duplicate key: already set on line {} (a key is given once)",
                        line_of_offset(text, first.key_offset)
                    )
                }
                None => e.expected = "duplicate key (a key or table is given once)".to_string(),
            }
        }
    }
    if key.is_none()
        && let Some(s) = &span
        && !s.is_empty()
    {
        e.value = text.get(s.clone()).map(show);
    }
    e.key = key;
    e
}

fn qualify(table: &str, leaf: &str) -> String {
    if table.is_empty() {
        leaf.to_string()
    } else {
        format!("{table}.{leaf}")
    }
}

/// `bat.stations[2]` → `bat.stations`.
fn strip_index(path: &str) -> String {
    let mut out = String::new();
    let mut depth = 0;
    for ch in path.chars() {
        match ch {
            '[' => depth += 1,
            ']' => depth -= 1,
            _ if depth == 0 => out.push(ch),
            _ => {}
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Where keys are: a small TOML walker (tables, arrays of tables, dotted keys, inline tables,
// strings, comments), good enough to name the key of any byte of a profile.
// ---------------------------------------------------------------------------------------------

/// One key (or table header) of a TOML text.
#[derive(Clone, Debug, PartialEq)]
pub struct KeyAt {
    /// Dotted path, arrays of tables with their index: `bat.stations[2].x_m`.
    pub path: String,
    /// Byte offset of the key (the `[` of a header).
    pub key_offset: usize,
    /// Byte offset of the value (`None` for a header).
    pub value_offset: Option<usize>,
}

/// The keys of a text, in order.
#[derive(Clone, Debug, Default)]
pub struct KeyIndex {
    text: String,
    keys: Vec<KeyAt>,
}

impl KeyIndex {
    pub fn new(text: &str) -> Self {
        let mut keys = Vec::new();
        walk(text, None, Some(&mut keys));
        Self {
            text: text.to_string(),
            keys,
        }
    }

    /// The first occurrence of `path`.
    pub fn first(&self, path: &str) -> Option<&KeyAt> {
        self.keys.iter().find(|k| k.path == path)
    }

    /// The line of `path`; a table without a header (dotted keys, inline) is found by its
    /// first key.
    pub fn line(&self, path: &str) -> Option<usize> {
        let hit = self.first(path).or_else(|| {
            self.keys.iter().find(|k| {
                k.path
                    .strip_prefix(path)
                    .is_some_and(|rest| rest.starts_with('.') || rest.starts_with('['))
            })
        })?;
        Some(line_of_offset(&self.text, hit.key_offset))
    }

    /// The value of `path` as written (first occurrence).
    pub fn value(&self, path: &str) -> Option<&str> {
        let v = self.first(path)?.value_offset?;
        Some(value_text(&self.text, v))
    }

    /// The value of the occurrence of `path` at or before byte `offset`.
    fn value_of_occurrence(&self, path: &str, offset: usize) -> Option<&str> {
        let k = self
            .keys
            .iter()
            .rev()
            .find(|k| k.path == path && k.key_offset <= offset)?;
        Some(value_text(&self.text, k.value_offset?))
    }
}

/// The 1-based line of a dotted key such as `bat.section.diameter_m` or
/// `bat.stations[2].x_m` (any TOML layout: tables, dotted keys, inline tables).
pub fn line_of_key(text: &str, dotted: &str) -> Option<usize> {
    KeyIndex::new(text).line(dotted)
}

/// The dotted key that byte `offset` of `text` belongs to: a header's table, a key, or the key
/// whose value holds the offset.
pub fn key_path_at(text: &str, offset: usize) -> Option<String> {
    walk(text, Some(offset), None)
}

/// The text of the value starting at byte `start` (a scalar, a string or a bracketed value).
fn value_text(text: &str, start: usize) -> &str {
    let b = text.as_bytes();
    let end = match b.get(start) {
        Some(b'"') | Some(b'\'') => skip_string(b, start),
        Some(b'[') | Some(b'{') => {
            let mut depth = 0usize;
            let mut i = start;
            while i < b.len() {
                match b[i] {
                    b'"' | b'\'' => {
                        i = skip_string(b, i);
                        continue;
                    }
                    b'#' => {
                        while i < b.len() && b[i] != b'\n' {
                            i += 1;
                        }
                        continue;
                    }
                    b'[' | b'{' => depth += 1,
                    b']' | b'}' => {
                        depth = depth.saturating_sub(1);
                        if depth == 0 {
                            i += 1;
                            break;
                        }
                    }
                    _ => {}
                }
                i += 1;
            }
            i
        }
        _ => scalar_end(b, start),
    };
    text.get(start..end.min(text.len()))
        .unwrap_or("")
        .trim_end()
}

fn scalar_end(b: &[u8], start: usize) -> usize {
    let mut i = start;
    while i < b.len() && !matches!(b[i], b'\n' | b',' | b']' | b'}' | b'#') {
        i += 1;
    }
    // Trailing blanks are not part of the value (`1.0   # c`).
    while i > start && matches!(b[i - 1], b' ' | b'\t' | b'\r') {
        i -= 1;
    }
    i
}

/// End (exclusive) of the string starting at `i` (`"`, `'`, `"""` or `'''`).
fn skip_string(b: &[u8], i: usize) -> usize {
    let q = b[i];
    let triple = b.len() >= i + 3 && b[i + 1] == q && b[i + 2] == q;
    if triple {
        let mut j = i + 3;
        while j < b.len() {
            if q == b'"' && b[j] == b'\\' {
                j += 2;
                continue;
            }
            if b[j] == q && b.len() >= j + 3 && b[j + 1] == q && b[j + 2] == q {
                // Up to two more quotes may belong to the content (`""""` ends with one).
                let mut k = j + 3;
                while k < b.len() && b[k] == q && k < j + 5 {
                    k += 1;
                }
                return k;
            }
            j += 1;
        }
        return b.len();
    }
    let mut j = i + 1;
    while j < b.len() {
        match b[j] {
            b'\\' if q == b'"' => j += 2,
            b'\n' => return j,
            c if c == q => return j + 1,
            _ => j += 1,
        }
    }
    b.len()
}

fn is_bare_key_byte(c: u8) -> bool {
    c.is_ascii_alphanumeric() || c == b'_' || c == b'-'
}

/// One key part at `i` (bare or quoted): its text and end offset; `None` if none starts there.
fn key_part(text: &str, i: usize) -> Option<(String, usize)> {
    let b = text.as_bytes();
    match b[i] {
        b'"' | b'\'' => {
            let end = skip_string(b, i);
            let inner = text
                .get(i + 1..end.saturating_sub(1).max(i + 1))
                .unwrap_or("");
            Some((inner.to_string(), end))
        }
        c if is_bare_key_byte(c) => {
            let mut j = i;
            while j < b.len() && is_bare_key_byte(b[j]) {
                j += 1;
            }
            Some((text[i..j].to_string(), j))
        }
        _ => None,
    }
}

fn join_path(table: &str, frames: &[Frame], parts: &[String]) -> String {
    let mut out = table.to_string();
    let mut push = |s: &str| {
        if !out.is_empty() {
            out.push('.');
        }
        out.push_str(s);
    };
    for f in frames {
        if let Frame::Inline(k) = f {
            for p in k {
                push(p);
            }
        }
    }
    for p in parts {
        push(p);
    }
    out
}

#[derive(Clone, Debug)]
enum Frame {
    /// An inline table, the value of this key (relative to the frame below).
    Inline(Vec<String>),
    Array,
}

/// Walk `text`: with `stop`, return the key path at that byte; with `keys`, collect every key.
fn walk(text: &str, stop: Option<usize>, mut keys: Option<&mut Vec<KeyAt>>) -> Option<String> {
    let b = text.as_bytes();
    let mut table = String::new();
    let mut counts: std::collections::HashMap<String, usize> = Default::default();
    let mut frames: Vec<Frame> = Vec::new();
    let mut pending: Vec<String> = Vec::new();
    let mut pending_start = 0usize;
    let mut assigned: Vec<String> = Vec::new();
    let mut in_value = false;
    let mut i = 0usize;
    let stop_at = |i: usize| stop.is_some_and(|s| s < i);
    while i < b.len() {
        let c = b[i];
        match c {
            b' ' | b'\t' | b'\r' => {
                i += 1;
                continue;
            }
            b'\n' => {
                // A statement ends at the end of its line (inside brackets it goes on).
                if frames.is_empty() {
                    in_value = false;
                    pending.clear();
                }
                i += 1;
                continue;
            }
            b'#' => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            _ => {}
        }
        if !in_value {
            // The stop was in blanks before this token.
            if stop_at(i) {
                return Some(join_path(&table, &frames, &pending)).filter(|p| !p.is_empty());
            }
            match c {
                b'[' if frames.is_empty() && pending.is_empty() => {
                    let double = b.get(i + 1) == Some(&b'[');
                    let start = i;
                    let mut j = i + if double { 2 } else { 1 };
                    let mut parts = Vec::new();
                    while j < b.len() && b[j] != b']' && b[j] != b'\n' {
                        if let Some((p, end)) = key_part(text, j) {
                            parts.push(p);
                            j = end;
                        } else {
                            j += text[j..].chars().next().map_or(1, char::len_utf8);
                        }
                    }
                    while j < b.len() && b[j] == b']' {
                        j += 1;
                    }
                    let path = parts.join(".");
                    table = if double {
                        let n = counts.entry(path.clone()).or_insert(0);
                        *n += 1;
                        format!("{path}[{}]", *n - 1)
                    } else {
                        path
                    };
                    if let Some(k) = keys.as_deref_mut() {
                        k.push(KeyAt {
                            path: table.clone(),
                            key_offset: start,
                            value_offset: None,
                        });
                    }
                    if stop.is_some_and(|s| s >= start && s < j) {
                        return Some(table);
                    }
                    i = j;
                }
                b'}' => {
                    // `{}` or a trailing comma: the inline table ends; back in its value.
                    if let Some(Frame::Inline(k)) = frames.pop() {
                        assigned = k;
                    }
                    in_value = true;
                    i += 1;
                }
                b'.' | b',' => i += 1,
                b'=' => {
                    assigned = std::mem::take(&mut pending);
                    in_value = true;
                    i += 1;
                    // Record the key with the offset of its value.
                    let mut v = i;
                    while v < b.len() && matches!(b[v], b' ' | b'\t') {
                        v += 1;
                    }
                    if let Some(k) = keys.as_deref_mut() {
                        k.push(KeyAt {
                            path: join_path(&table, &frames, &assigned),
                            key_offset: pending_start,
                            value_offset: Some(v),
                        });
                    }
                }
                _ => match key_part(text, i) {
                    Some((p, end)) => {
                        if pending.is_empty() {
                            pending_start = i;
                        }
                        pending.push(p);
                        if stop.is_some_and(|s| s >= i && s < end) {
                            return Some(join_path(&table, &frames, &pending));
                        }
                        i = end;
                    }
                    None => i += text[i..].chars().next().map_or(1, char::len_utf8),
                },
            }
        } else {
            if stop_at(i) || stop == Some(i) {
                return Some(join_path(&table, &frames, &assigned)).filter(|p| !p.is_empty());
            }
            match c {
                b'{' => {
                    frames.push(Frame::Inline(std::mem::take(&mut assigned)));
                    in_value = false;
                    pending.clear();
                    i += 1;
                }
                b'[' => {
                    frames.push(Frame::Array);
                    i += 1;
                }
                b']' => {
                    if matches!(frames.last(), Some(Frame::Array)) {
                        frames.pop();
                    }
                    i += 1;
                }
                b'}' => {
                    if let Some(Frame::Inline(k)) = frames.pop() {
                        assigned = k;
                    }
                    i += 1;
                }
                b',' => {
                    if matches!(frames.last(), Some(Frame::Inline(_))) {
                        in_value = false;
                        pending.clear();
                    }
                    i += 1;
                }
                b'"' | b'\'' => {
                    let end = skip_string(b, i);
                    if stop.is_some_and(|s| s < end) {
                        return Some(join_path(&table, &frames, &assigned));
                    }
                    i = end;
                }
                _ => {
                    let mut end = i;
                    while end < b.len()
                        && !matches!(
                            b[end],
                            b' ' | b'\t' | b'\r' | b'\n' | b',' | b']' | b'}' | b'#' | b'[' | b'{'
                        )
                    {
                        end += 1;
                    }
                    let end = end.max(i + 1);
                    if stop.is_some_and(|s| s < end) {
                        return Some(join_path(&table, &frames, &assigned));
                    }
                    i = end;
                }
            }
        }
    }
    if stop.is_some() {
        let parts = if in_value { &assigned } else { &pending };
        return Some(join_path(&table, &frames, parts)).filter(|p| !p.is_empty());
    }
    None
}

// ---------------------------------------------------------------------------------------------
// Validation
// ---------------------------------------------------------------------------------------------

/// Validation helper bound to one profile's text and file name.
pub struct Checker<'a> {
    pub text: &'a str,
    pub file: &'a Path,
    keys: KeyIndex,
}

/// `bat.stations[2].x_m` → `x_m`.
pub fn leaf(key: &str) -> &str {
    key.rsplit('.').next().unwrap_or(key)
}

impl<'a> Checker<'a> {
    pub fn new(text: &'a str, file: &'a Path) -> Self {
        Self {
            text,
            file,
            keys: KeyIndex::new(text),
        }
    }

    /// The line of `key` (or of its table).
    pub fn line(&self, key: &str) -> Option<usize> {
        self.keys.line(key)
    }

    /// An error at `key` with the offending `value` and what was `expected`. The value is
    /// shown as written in the file when the key is there, else as given.
    pub fn error(&self, key: &str, value: impl fmt::Display, expected: &str) -> ProfileError {
        let written = self.keys.value(key).map(str::to_string);
        ProfileError {
            file: self.file.to_path_buf(),
            key: Some(key.to_string()),
            line: self.line(key),
            value: Some(show(&written.unwrap_or_else(|| value.to_string()))),
            expected: expected.to_string(),
        }
    }

    /// An error at `key` for a key that is missing (line: its table's).
    pub fn missing(&self, key: &str, table: &str, expected: &str) -> ProfileError {
        ProfileError {
            file: self.file.to_path_buf(),
            key: Some(key.to_string()),
            line: self.line(table).or(Some(1)),
            value: None,
            expected: expected.to_string(),
        }
    }

    /// `value` within `r`.
    pub fn range(&self, key: &str, value: f64, r: &Range) -> Result<f64, ProfileError> {
        if r.contains(value) {
            Ok(value)
        } else {
            Err(self.error(
                key,
                number(value),
                &format!("expected {}", r.describe(leaf(key))),
            ))
        }
    }

    /// `value` within bounds known only at run time (from other keys).
    pub fn within(
        &self,
        key: &str,
        value: f64,
        (min, max): (f64, f64),
        unit: &str,
        why: &str,
    ) -> Result<f64, ProfileError> {
        if value.is_finite() && value >= min && value <= max {
            Ok(value)
        } else {
            Err(self.error(
                key,
                number(value),
                &format!("expected {}", bounds_text(min, max, leaf(key), unit, why)),
            ))
        }
    }

    /// An optional key: `default` when absent (defaults lie in their ranges, see the tests).
    pub fn range_or(
        &self,
        key: &str,
        value: Option<f64>,
        default: f64,
        r: &Range,
    ) -> Result<f64, ProfileError> {
        match value {
            Some(v) => self.range(key, v, r),
            None => Ok(default),
        }
    }

    /// A whole number within `r`.
    pub fn count(&self, key: &str, value: i64, r: &Range) -> Result<usize, ProfileError> {
        if (value as f64) >= r.min && (value as f64) <= r.max {
            Ok(value as usize)
        } else {
            Err(self.error(key, value, &format!("expected {}", r.describe(leaf(key)))))
        }
    }
}

/// Longest profile `name` (it titles the console and names recordings).
pub const MAX_NAME_CHARS: usize = 100;

/// `name`: non-empty, at most [`MAX_NAME_CHARS`], no control characters.
pub fn check_name(c: &Checker, key: &str, name: &str) -> Result<String, ProfileError> {
    let name = name.trim();
    if name.is_empty()
        || name.chars().count() > MAX_NAME_CHARS
        || name.chars().any(char::is_control)
    {
        return Err(c.error(
            key,
            format!("{name:?}"),
            &format!(
                "expected a name of 1 to {MAX_NAME_CHARS} characters without control characters \
                 (it titles the console and names recordings)"
            ),
        ));
    }
    Ok(name.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A computed bound reads as a person writes it; exponent forms stay.
    #[test]
    fn bounds_read_to_twelve_digits() {
        assert_eq!(bound(1.0 - 0.4), "0.6");
        assert_eq!(bound(0.1 + 0.2), "0.3");
        assert_eq!(bound(1e300), "1e300");
        assert_eq!(bound(123.456), "123.456");
        assert_eq!(
            bounds_text(0.0, 1.0 - 0.4, "start_m", "m", "why"),
            "0 ≤ start_m ≤ 0.6 m (why)"
        );
    }

    #[test]
    fn finds_keys_in_tables_and_arrays() {
        let text = "name = \"x\"\n[bat]\nlength_m = 1\n[[bat.stations]]\nx_m = 0\n[[bat.stations]]\nx_m = 0.5 # c\n";
        assert_eq!(line_of_key(text, "name"), Some(1));
        assert_eq!(line_of_key(text, "bat.length_m"), Some(3));
        assert_eq!(line_of_key(text, "bat.stations[0].x_m"), Some(5));
        assert_eq!(line_of_key(text, "bat.stations[1].x_m"), Some(7));
        assert_eq!(line_of_key(text, "bat.stations[1]"), Some(6));
        assert_eq!(line_of_key(text, "bat.nope"), None);
        assert_eq!(
            KeyIndex::new(text).value("bat.stations[1].x_m"),
            Some("0.5")
        );
    }

    #[test]
    fn finds_keys_in_dotted_and_inline_tables() {
        let text = "name = 'x' # a\nbat.length_m = 2\nball = { mass_kg = 0.1, radius_m = \"r\" }\n\
                    [sensor]\n\"rate_hz\" = [\n  1,\n  2 ]\nnext = 3\n";
        assert_eq!(line_of_key(text, "bat.length_m"), Some(2));
        assert_eq!(line_of_key(text, "bat"), Some(2));
        assert_eq!(line_of_key(text, "ball.radius_m"), Some(3));
        assert_eq!(line_of_key(text, "sensor.rate_hz"), Some(5));
        assert_eq!(line_of_key(text, "sensor.next"), Some(8));
        let at = |needle: &str| key_path_at(text, text.find(needle).unwrap());
        assert_eq!(at("\"r\"").as_deref(), Some("ball.radius_m"));
        assert_eq!(at("mass_kg").as_deref(), Some("ball.mass_kg"));
        assert_eq!(at("{ mass").as_deref(), Some("ball"));
        assert_eq!(at("2 ]").as_deref(), Some("sensor.rate_hz"));
        assert_eq!(at("[sensor]").as_deref(), Some("sensor"));
        assert_eq!(at("length_m").as_deref(), Some("bat.length_m"));
        let idx = KeyIndex::new(text);
        assert_eq!(idx.value("ball.radius_m"), Some("\"r\""));
        assert_eq!(idx.value("sensor.rate_hz"), Some("[\n  1,\n  2 ]"));
    }

    #[test]
    fn error_names_file_line_key_value_and_range() {
        let text = "[bat]\nlength_m = -1e308  # x\n";
        let c = Checker::new(text, Path::new("p.toml"));
        let r = Range::new(0.1, 3.0, "m", "why");
        let e = c.range("bat.length_m", -1e308, &r).unwrap_err();
        assert_eq!(
            e.to_string(),
            "p.toml:2: key bat.length_m = -1e308: expected 0.1 ≤ length_m ≤ 3 m (why)"
        );
    }

    #[test]
    fn numbers_and_values_are_shown_short() {
        assert_eq!(number(1e308), "1e308");
        assert_eq!(number(100000.0), "100000");
        assert_eq!(number(2.5e-5), "2.5e-5");
        assert_eq!(number(0.0), "0");
        let long = "[".to_string() + &"1, ".repeat(100_000) + "]";
        let s = show(&long);
        assert!(s.chars().count() < 100, "{s}");
        assert!(s.ends_with("(300002 characters)"), "{s}");
        assert_eq!(show("a\u{0}b\n"), "a\\u{0}b\\n");
    }

    #[test]
    fn parse_errors_name_key_line_value() {
        #[derive(Debug, serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct T {
            a: A,
        }
        #[derive(Debug, serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct A {
            x: f64,
        }
        let e = |t: &str| parse_toml::<T>(t, Path::new("f.toml")).unwrap_err();
        let d = e("[a]\nx = 1\nx = 2\n");
        assert_eq!((d.key.as_deref(), d.line), (Some("a.x"), Some(3)));
        assert!(d.expected.contains("already set on line 2"), "{d}");
        let d = e("[a]\nx = \"abc\"\n");
        assert_eq!(
            d.to_string(),
            "f.toml:2: key a.x = \"abc\": invalid type: string \"abc\", expected f64"
        );
        let d = e("[a]\nx = 1\ny = 2\n");
        assert_eq!(
            (d.key.as_deref(), d.line, d.value.as_deref()),
            (Some("a.y"), Some(3), Some("2"))
        );
        let d = e("[a]\n");
        assert_eq!((d.key.as_deref(), d.line), (Some("a.x"), Some(1)));
        let d = e("b = 1\n");
        assert_eq!(d.key.as_deref(), Some("b"));
        let d = e("a = {}\n");
        assert_eq!(d.key.as_deref(), Some("a.x"));
        let d = e("[a]\nx = 1e999\n");
        assert_eq!(
            (d.key.as_deref(), d.value.as_deref()),
            (Some("a.x"), Some("1e999"))
        );
    }
}
