//! `swinglab review FILE --summary [--json]`: what a recording holds, without a terminal.

use super::reader::{self, Recording, Status};
use serde_json::{Value, json};
use std::path::Path;

/// The summary of one file.
#[derive(Clone, Debug, PartialEq)]
pub struct ReviewSummary {
    /// `finished` (and intact), `damaged` (finished, but data was lost or the file disagrees
    /// with its own CRCs or Statistics: see `problems`), `truncated` or `unreadable`.
    pub status: &'static str,
    /// The file was written by `swinglab recover`.
    pub recovered: bool,
    pub path: String,
    pub messages: usize,
    pub hits: usize,
    pub iterations: usize,
    /// Profile of the last `/session` message (the profile in use at the end).
    pub profile: Option<String>,
    pub profile_kind: Option<String>,
    /// Every profile of the session, in order.
    pub profiles: Vec<String>,
    pub seed: Option<u64>,
    pub tool_version: Option<String>,
    pub schema_version: Option<u64>,
    /// Last `/hitter/fit` `p_min_m`.
    pub sweet_spot_m: Option<f64>,
    /// Last `/pitcher/trajectory` `distance_m`.
    pub distance_m: Option<f64>,
    /// Where and why the file broke (truncated) or why it is unreadable.
    pub at_byte: Option<u64>,
    pub reason: Option<String>,
    pub skipped_messages: u64,
    /// Damaged bytes skipped in the middle of the file.
    pub damaged_bytes: u64,
    /// Attachments (name, media type).
    pub attachments: Vec<(String, String)>,
    /// Why the exit code is not 0 (not finished, something lost, damage), one sentence each.
    pub problems: Vec<String>,
    /// Data was lost (a chunk, record or byte range holding data was skipped).
    pub data_lost: bool,
    pub warnings: Vec<String>,
}

impl ReviewSummary {
    /// 0 finished and intact (nothing lost, no damage, the Statistics record and the CRCs
    /// agree with what was read), 3 readable but truncated, unfinished, damaged or with data
    /// lost ([`ReviewSummary::problems`] says which), 1 unreadable (not a regular file, not
    /// MCAP, not a swinglab recording, or no readable message).
    pub fn exit_code(&self) -> u8 {
        match self.status {
            "unreadable" => 1,
            _ if self.problems.is_empty() => 0,
            _ => 3,
        }
    }

    fn unreadable(path: &Path, reason: String, messages: usize) -> Self {
        Self {
            status: "unreadable",
            recovered: false,
            path: path.display().to_string(),
            messages,
            hits: 0,
            iterations: 0,
            profile: None,
            profile_kind: None,
            profiles: Vec::new(),
            seed: None,
            tool_version: None,
            schema_version: None,
            sweet_spot_m: None,
            distance_m: None,
            at_byte: None,
            reason: Some(reason),
            skipped_messages: 0,
            damaged_bytes: 0,
            attachments: Vec::new(),
            problems: Vec::new(),
            data_lost: false,
            warnings: Vec::new(),
        }
    }

    /// Summarises an opened recording.
    pub fn of(rec: &Recording) -> Self {
        if let Some(problem) = rec.origin.problem() {
            let mut s = Self::unreadable(&rec.path, problem, rec.message_count());
            s.warnings = rec.warnings.clone();
            return s;
        }
        let (status, at_byte, reason) = match &rec.status {
            Status::Finished | Status::Recovered { .. } => ("finished", None, None),
            Status::Truncated { at_byte, reason } => {
                ("truncated", Some(*at_byte), Some(reason.clone()))
            }
        };
        if rec.message_count() == 0 {
            return Self::unreadable(
                &rec.path,
                reason.unwrap_or_else(|| "the file holds no messages".into()),
                0,
            );
        }
        // a finished file that lost data is not "finished" to a script reading `status`
        let problems = rec.problems();
        let status = if status == "finished" && !problems.is_empty() {
            "damaged"
        } else {
            status
        };
        let last = rec.sessions.last();
        let num = |topic: &str, key: &str| {
            rec.last_value(topic)
                .and_then(|v| v.get(key).and_then(Value::as_f64))
        };
        Self {
            status,
            recovered: matches!(rec.status, Status::Recovered { .. }),
            path: rec.path.display().to_string(),
            messages: rec.message_count(),
            hits: rec.count("/hitter/hit"),
            iterations: rec.count("/pitcher/iterate"),
            profile: last.map(|s| s.profile_name.clone()),
            profile_kind: last.map(|s| s.profile_kind.clone()),
            profiles: rec.sessions.iter().map(|s| s.profile_name.clone()).fold(
                Vec::new(),
                |mut v, p| {
                    if v.last() != Some(&p) {
                        v.push(p);
                    }
                    v
                },
            ),
            seed: last.and_then(|s| s.seed),
            tool_version: rec.session.as_ref().map(|s| s.tool_version.clone()),
            schema_version: rec.session.as_ref().and_then(|s| s.schema_version),
            sweet_spot_m: num("/hitter/fit", "p_min_m"),
            distance_m: num("/pitcher/trajectory", "distance_m"),
            at_byte,
            reason,
            skipped_messages: rec.skipped_messages,
            damaged_bytes: rec.damaged_bytes,
            attachments: rec
                .attachments
                .iter()
                .map(|a| (a.name.clone(), a.media_type.clone()))
                .collect(),
            problems,
            data_lost: !rec.losses.is_empty(),
            warnings: rec.warnings.clone(),
        }
    }

    /// Opens and summarises a file; never fails (an unopenable file is `unreadable`).
    pub fn of_path(path: &Path) -> Self {
        match reader::open(path) {
            Ok(rec) => Self::of(&rec),
            Err(e) => Self::unreadable(path, e.to_string(), 0),
        }
    }

    /// The JSON form (`--json`).
    pub fn to_json(&self) -> Value {
        json!({
            "status": self.status,
            "recovered": self.recovered,
            "path": self.path,
            "messages": self.messages,
            "hits": self.hits,
            "iterations": self.iterations,
            "profile": self.profile,
            "profile_kind": self.profile_kind,
            "profiles": self.profiles,
            "seed": self.seed.map(|v| v.to_string()), // a string: exact beyond 2⁵³, as in /session
            "tool_version": self.tool_version,
            "schema_version": self.schema_version,
            "sweet_spot_m": self.sweet_spot_m,
            "distance_m": self.distance_m,
            "at_byte": self.at_byte,
            "reason": self.reason,
            "skipped_messages": self.skipped_messages,
            "damaged_bytes": self.damaged_bytes,
            "attachments": self.attachments.iter().map(|(n, t)| json!({"name": n, "media_type": t})).collect::<Vec<_>>(),
            "problems": self.problems,
            "data_lost": self.data_lost,
            "warnings": self.warnings,
            "exit_code": self.exit_code(),
        })
    }

    /// The human form.
    pub fn to_text(&self) -> String {
        let mut s = format!("{}: {}", self.path, self.status);
        if self.recovered {
            s.push_str(" (written by `swinglab recover`)");
        }
        s.push('\n');
        if let Some(r) = &self.reason {
            match self.at_byte {
                Some(at) => s.push_str(&format!("  broke at byte {at}: {r}\n")),
                None => s.push_str(&format!("  {r}\n")),
            }
        }
        if self.status != "unreadable" {
            let opt = |o: &Option<String>| o.clone().unwrap_or_else(|| "?".into());
            s.push_str(&format!(
                "  profile     {} ({})\n",
                opt(&self.profile),
                opt(&self.profile_kind)
            ));
            if self.profiles.len() > 1 {
                s.push_str(&format!("  profiles    {}\n", self.profiles.join(" → ")));
            }
            s.push_str(&format!(
                "  seed        {}\n  tool        swinglab {} (schema {})\n",
                self.seed.map_or("?".into(), |v| v.to_string()),
                opt(&self.tool_version),
                self.schema_version.map_or("?".into(), |v| v.to_string()),
            ));
            s.push_str(&format!(
                "  messages    {}\n  hits        {}\n  iterations  {}\n",
                self.messages, self.hits, self.iterations
            ));
            if let Some(x) = self.sweet_spot_m {
                s.push_str(&format!("  sweet spot  {x:.4} m from the handle\n"));
            }
            if let Some(d) = self.distance_m {
                s.push_str(&format!("  distance    {d:.3} m\n"));
            }
            for (n, t) in &self.attachments {
                s.push_str(&format!("  attachment  {n} ({t})\n"));
            }
        }
        for w in &self.warnings {
            s.push_str(&format!("  warning: {w}\n"));
        }
        for p in self.problems.iter().filter(|p| !self.warnings.contains(p)) {
            s.push_str(&format!("  problem: {p}\n"));
        }
        s
    }
}
