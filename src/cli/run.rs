//! `swinglab run SCRIPT [--record FILE | --no-record] [--json] [--rig tcp://HOST:PORT
//! [--token-file FILE]]` (session-engine issue): the headless shell over the session engine.
//!
//! - `SCRIPT` is a file or `-` for stdin; the script language is in `docs/script.md`.
//! - Events go to stdout, one per line: human text, or one JSON object each with `--json`.
//!   Progress (the file being recorded, expectation results) goes to stderr.
//! - Recording (`session::recording`): `logs/<UTC time>-<profile>.mcap` by default,
//!   `--record FILE` (an existing file is refused unless `--overwrite`), or `--no-record`. The
//!   file is created at the first swing, throw or solve (a script without any leaves none); if
//!   it cannot be created, that first work is refused with the path and the cause. The file is
//!   finished on normal exit, on Ctrl-C/SIGTERM and on a panic; every event printed is in it.
//! - Rig: the simulated one, or with `--rig` a network rig: `rig connect ADDR` is the first
//!   command (recorded like any other); a rig that cannot be reached fails the run before the
//!   script starts, and a rig lost mid-script fails the command that was running (every hit
//!   completed before is recorded).
//! - Replay (`SCRIPT.mcap`): the recording's `/command` lines, going on after a command that
//!   fails. A recorded `rig connect ADDR` never connects to ADDR (that would move a robot no one
//!   asked to move): the replay runs on the simulated rig, or on the `--rig` given, with one
//!   warning naming what the recording drove ([`script::Replay`]).
//! - Exit status: 0 all good, 1 a command failed (or the script does not parse, the recording
//!   failed, the rig was lost, or a replayed command failed that succeeded in the recording), 2 an `expect` failed, 3 a replayed recording was truncated or damaged
//!   (the commands it still held were replayed, with a warning).

use crate::session::files::fs_loader;
use crate::session::recording::{
    SessionRecorder, Target, default_logs_dir, install_panic_hook, install_signal_handlers,
    rfc3339_utc,
};
use crate::session::{Command, Engine, Event, RigCommand, script};
use clap::Args;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct RunArgs {
    /// Script file, `-` to read it from stdin, or a recorded session (`.mcap`) to replay its
    /// `/command` topic.
    pub script: String,
    /// Record the session to this MCAP file (default: logs/<UTC time>-<profile>.mcap); an
    /// existing file is refused unless --overwrite.
    #[arg(long, value_name = "FILE", conflicts_with = "no_record")]
    pub record: Option<PathBuf>,
    /// Replace the --record FILE if it exists.
    #[arg(long, requires = "record")]
    pub overwrite: bool,
    /// Do not record the session.
    #[arg(long)]
    pub no_record: bool,
    /// Print one JSON object per event on stdout instead of human-readable lines.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub live: crate::live::LiveArgs,
    /// With --live: hold the script until N viewers are subscribed to every topic.
    #[arg(long, value_name = "N", requires = "live", value_parser = crate::cli::whole_number, allow_hyphen_values = true)]
    pub live_wait: Option<u64>,
    /// Drive a network rig (docs/rig-protocol.md): `rig connect ADDR` runs (and is recorded)
    /// before the script's first line. A replay drives only this rig: without it, a recorded
    /// `rig connect` replays on the simulated rig.
    #[arg(long, value_name = "tcp://HOST:PORT")]
    pub rig: Option<String>,
    /// The shared secret the rig requires, sent in the hello (with --rig).
    #[arg(long, value_name = "FILE", requires = "rig")]
    pub token_file: Option<PathBuf>,
}

pub fn run(a: RunArgs) -> anyhow::Result<ExitCode> {
    let mut replay_problem: Option<String> = None;
    let mut failed_when_recorded: Vec<bool> = Vec::new();
    let mut recorded_profiles: Vec<(String, String)> = Vec::new();
    // Scripts are read with a size cap (`script::read_script`): stdin or a FIFO may not end.
    let (name, text) = if a.script == "-" {
        match script::read_script(std::io::stdin().lock(), "-") {
            Ok(s) => ("-".to_string(), s),
            Err(e) => {
                errln!("swinglab: error: {e}");
                return Ok(ExitCode::from(1));
            }
        }
    } else if a.script.ends_with(".mcap") {
        let r = commands_of_recording(&a.script)?;
        if let Some(p) = &r.problem {
            errln!(
                "swinglab: warning: {}: {p}; replaying the {} command(s) it still holds",
                a.script,
                r.commands
            );
        }
        replay_problem = r.problem;
        failed_when_recorded = r.failed_when_recorded;
        recorded_profiles = r.profiles;
        (format!("{}#/command", a.script), r.text)
    } else {
        if std::fs::metadata(&a.script).is_ok_and(|m| m.is_dir()) {
            anyhow::bail!("cannot read script {}: it is a directory", a.script);
        }
        let f = std::fs::File::open(&a.script)
            .map_err(|e| anyhow::anyhow!("cannot read script {}: {e}", a.script))?;
        match script::read_script(f, &a.script) {
            Ok(t) => (a.script.clone(), t),
            Err(e) => {
                errln!("swinglab: error: {e}");
                return Ok(ExitCode::from(1));
            }
        }
    };
    let replay = a.script.ends_with(".mcap");
    let parsed = match script::parse(&name, &text) {
        Ok(s) => s,
        Err(e) => {
            errln!("swinglab: error: {e}");
            return Ok(ExitCode::from(1));
        }
    };

    let token = match &a.token_file {
        Some(p) => match crate::rig::client::read_token(p) {
            Ok(t) => Some(t),
            Err(e) => {
                errln!("swinglab: error: {e}");
                return Ok(ExitCode::from(1));
            }
        },
        None => None,
    };
    let mut engine = Engine::new(fs_loader());
    engine.set_connector(crate::rig::client::connector(token));
    if replay {
        engine.set_source("replay");
    }
    let started = std::time::SystemTime::now();
    engine.set_wall_start(&rfc3339_utc(started));
    let handle = if a.no_record {
        None
    } else {
        let target = match &a.record {
            Some(p) if a.overwrite => Target::Overwrite(p.clone()),
            Some(p) => Target::File(p.clone()),
            None => Target::Default {
                logs_dir: default_logs_dir(),
                started,
            },
        };
        let (rec, handle) = SessionRecorder::new(target);
        engine.subscribe(Box::new(rec));
        // the file is created at the first swing, throw or solve; refused work if it cannot be
        let gate = handle.clone();
        engine.set_gate(Box::new(move |w| gate.gate(w)));
        if let Err(e) = install_signal_handlers(handle.clone()) {
            errln!("swinglab: warning: {e}");
        }
        install_panic_hook(handle.clone());
        Some(handle)
    };

    // a replay compares the profile files it selects with the recorded ones
    let replayed_profiles = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    if replay {
        let seen = replayed_profiles.clone();
        engine.subscribe(Box::new(move |ev: &Event| {
            if let crate::session::EventKind::Session {
                path, profile_text, ..
            } = &ev.kind
                && let Ok(mut l) = seen.lock()
            {
                push_profile(&mut l, path.clone(), profile_text.clone());
            }
        }));
    }
    let live = a.live.start(&mut engine, &mut |l| errln!("{l}"));
    let live = live.map_err(anyhow::Error::msg)?;
    // The printer subscribes after the recorder, and prints under the recording's lock only
    // while it is open: when a hit's line appears on stdout it is already flushed to the file,
    // and a signal finishing the file cannot come in between (tested with repeated kills).
    let json = a.json;
    let printing = handle.clone();
    engine.subscribe(Box::new(move |ev: &Event| {
        // preview chunks stream many times a second: they are for live views, not the log
        if matches!(ev.kind, crate::session::EventKind::MotionSamples(_)) {
            return;
        }
        let print = || {
            let mut out = std::io::stdout().lock();
            let line = if json {
                ev.to_json().to_string()
            } else {
                ev.human()
            };
            let _ = writeln!(out, "{line}");
            let _ = out.flush();
        };
        match &printing {
            Some(h) => h.if_recording(print),
            None => print(),
        }
    }));

    let connected = match &a.rig {
        Some(addr) => {
            let cmd = Command::Rig(RigCommand::Connect(addr.clone()));
            engine
                .handle(&cmd)
                .and_then(|()| engine.wait())
                .map_err(|e| format!("--rig {addr}: {e}"))
        }
        None => Ok(()),
    };
    if let (Some(l), Some(n), Ok(())) = (&live, a.live_wait, &connected) {
        errln!("live: waiting for {n} viewer(s) subscribed to every topic");
        // more viewers than a usize holds never come: waiting for them is waiting for ever
        l.wait_for_viewers(usize::try_from(n).unwrap_or(usize::MAX));
        errln!("live: {n} viewer(s) subscribed; the session starts");
    }
    // a replay never connects to the rig it recorded (it would move a robot unasked)
    let replay = replay.then(|| script::Replay { rig: a.rig.clone() });
    let recorded_rigs = script::rig_addresses(&parsed);
    if let (Some(r), false) = (&replay, recorded_rigs.is_empty()) {
        let drove = recorded_rigs.join(", ");
        match &r.rig {
            Some(rig) => {
                errln!("swinglab: warning: the recording drove {drove}; replayed on {rig}")
            }
            None => errln!(
                "swinglab: warning: the recording drove {drove}; replayed on the simulated rig \
                 (give --rig ADDR to drive a rig)"
            ),
        }
    }
    let outcome = match &connected {
        Ok(()) => script::run_with(
            &mut engine,
            &parsed,
            &mut |r| errln!("{}:{}: {r}", name, r.line),
            replay.as_ref(),
        ),
        Err(_) => script::Outcome::default(),
    };
    engine.shutdown();
    // A failed recording refuses every later work item with the same message: say it once.
    let failure = handle.as_ref().and_then(|h| h.failure());
    let is_failure = |m: &str| failure.as_deref() == Some(m);
    let refused = outcome
        .skipped
        .iter()
        .filter(|e| is_failure(&e.message))
        .count();
    if let Ok(l) = replayed_profiles.lock() {
        for (now, then) in changed_profiles(&recorded_profiles, &l) {
            errln!(
                "swinglab: warning: profile {now} is not the file the session recorded (as \
                 {then}): the replay's numbers may differ from the recording's"
            );
        }
    }
    // a replayed command that succeeded in the recorded session but fails now: the replay does
    // not reproduce the session (a profile file gone or changed, say)
    let mut diverged = 0;
    for e in outcome.skipped.iter().filter(|e| !is_failure(&e.message)) {
        let as_recorded = failed_when_recorded
            .get(e.line.wrapping_sub(1))
            .copied()
            .unwrap_or(false);
        if as_recorded {
            errln!("swinglab: warning: replayed command failed (as in the recording): {e}");
        } else {
            diverged += 1;
            errln!("swinglab: error: replayed command failed (it succeeded in the recording): {e}");
        }
    }
    if let Some(e) = &outcome.error {
        errln!("swinglab: error: {e}");
    }
    if let Err(e) = &connected {
        errln!("swinglab: error: {e}");
    }
    let mut recording_failed = false;
    if let Some(h) = &handle {
        let shown = outcome
            .error
            .as_ref()
            .is_some_and(|e| is_failure(&e.message));
        let (line, failed) = h.finish_line(shown);
        recording_failed = failed;
        errln!("{line}");
        if refused > 0 {
            errln!("swinglab: {refused} later replayed command(s) were refused for it");
        }
    }
    if let Some(l) = &live {
        l.finish(crate::live::RUN_LINGER);
        let st = l.status();
        errln!(
            "live: stopped ({} messages published, {} events dropped)",
            l.published(),
            st.dropped
        );
    }
    let failed = outcome.failed_expects();
    if failed > 0 {
        errln!(
            "{failed} of {} expectation(s) failed",
            outcome.expects.len()
        );
    }
    if connected.is_err() {
        return Ok(ExitCode::from(1));
    }
    let code = outcome.exit_code();
    let code = if (recording_failed || diverged > 0) && code == 0 {
        1
    } else {
        code
    };
    if diverged > 0 {
        errln!(
            "swinglab: the replay did not reproduce the recording: {diverged} command(s) that \
             succeeded when recorded failed"
        );
    }
    if code == 0 && replay_problem.is_some() {
        errln!(
            "swinglab: warning: {}: the replay is incomplete (the recording is truncated or \
             damaged): exit 3",
            a.script
        );
        return Ok(ExitCode::from(3));
    }
    Ok(ExitCode::from(code))
}

/// The script of a recorded session, for a replay.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReplayScript {
    /// The `/command` lines, one per line (line N is the N-th command).
    pub text: String,
    pub commands: usize,
    /// For each command (index N − 1 for line N): did it fail in the recorded session?
    pub failed_when_recorded: Vec<bool>,
    /// The profiles the session selected, in order: (path, file text), as `/session` has them.
    pub profiles: Vec<(String, String)>,
    /// Why the replay may be incomplete (the file is truncated, unfinished or damaged), one
    /// line; `None` for an intact recording.
    pub problem: Option<String>,
}

/// Append a profile selection unless it repeats the last one (a seed change re-sends it).
fn push_profile(list: &mut Vec<(String, String)>, path: String, text: String) {
    if list.last().is_none_or(|(p, t)| *p != path || *t != text) {
        list.push((path, text));
    }
}

/// The profiles of a replay whose file text differs from the recorded session's, in order of
/// selection: (replayed path, recorded path). Their numbers may differ from the recording's.
pub fn changed_profiles(
    recorded: &[(String, String)],
    replayed: &[(String, String)],
) -> Vec<(String, String)> {
    recorded
        .iter()
        .zip(replayed)
        .filter(|(r, p)| r.1 != p.1)
        .map(|(r, p)| (p.0.clone(), r.0.clone()))
        .collect()
}

/// The `/command` lines of a recording: a script that replays the session. Reads unfinished,
/// truncated and damaged files too, and says so in [`ReplayScript::problem`].
pub fn commands_of_recording(path: &str) -> anyhow::Result<ReplayScript> {
    let rec = crate::record::open(std::path::Path::new(path))
        .map_err(|e| anyhow::anyhow!("cannot replay {path}: {e}"))?;
    let mut text = String::new();
    let mut commands = 0;
    let mut failed_when_recorded = Vec::new();
    // a command failed in the recorded session if an error notice follows it before the next
    // command (the engine emits the command, then its failure; long work's failure comes before
    // the next command of a script, and of a console, which refuses commands while it runs)
    let error_level = crate::record::topics::LOG_LEVELS
        .iter()
        .find(|(n, _)| *n == "ERROR")
        .map(|(_, v)| *v);
    let warning_level = crate::record::topics::LOG_LEVELS
        .iter()
        .find(|(n, _)| *n == "WARNING")
        .map(|(_, v)| *v);
    for m in rec.iter_topics(&["/command", "/event"]) {
        let (topic, _, v) = m.map_err(|e| anyhow::anyhow!("cannot replay {path}: {e}"))?;
        if topic == "/event" {
            // an error notice; or a solve that ended unconverged (recordings before 2026-12-24
            // have no error notice for it, only the `solved` line's warning)
            let name = v.get("name").and_then(|n| n.as_str());
            let level = v.get("level").and_then(|l| l.as_u64());
            let failure = match name {
                Some("notice") => level == error_level,
                Some("solved") => level.is_some() && level >= warning_level,
                _ => false,
            };
            if failure && let Some(f) = failed_when_recorded.last_mut() {
                *f = true;
            }
            continue;
        }
        match v.get("line").and_then(|l| l.as_str()) {
            Some(l) => {
                text.push_str(l);
                text.push('\n');
                commands += 1;
                failed_when_recorded.push(false);
            }
            None => anyhow::bail!("cannot replay {path}: a /command message has no `line`: {v}"),
        }
    }
    if text.is_empty() {
        anyhow::bail!(
            "cannot replay {path}: it has no /command messages (expected a swinglab session recording){}",
            rec.problems()
                .first()
                .map(|p| format!("; {p}"))
                .unwrap_or_default()
        );
    }
    let problems = rec.problems();
    let problem = (!problems.is_empty()).then(|| {
        let mut p = problems.join("; ");
        if problems.len() > 3 {
            p = format!(
                "{}; and {} more",
                problems[..3].join("; "),
                problems.len() - 3
            );
        }
        p
    });
    // the profiles the session selected, in order (a `/session` header per selection, and
    // again at a seed change: consecutive repeats dropped)
    let mut profiles: Vec<(String, String)> = Vec::new();
    for m in rec.iter(Some("/session")) {
        let Ok((_, _, v)) = m else { continue };
        let field = |k: &str| v.get(k).and_then(|x| x.as_str()).unwrap_or("").to_string();
        push_profile(&mut profiles, field("profile_path"), field("profile_text"));
    }
    Ok(ReplayScript {
        text,
        commands,
        failed_when_recorded,
        profiles,
        problem,
    })
}
