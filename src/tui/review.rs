//! Review mode (issue 6): the live views drawn from a recording alone, with a timeline.
//!
//! The steps of the timeline are the recording's hits (`/hitter/hit`), optimiser iterations
//! (`/pitcher/iterate`), solutions (`/pitcher/trajectory`: a solve's end, a `pitch`) and throws
//! on the rig (`/pitcher/throw`), in file order. The view at
//! step k is rebuilt by replaying the small, already-decoded topics up to that message
//! (`/session`, `/hitter/hit`, `/pitcher/iterate`, `/pitcher/margins`, `/event`); the bulky
//! ones (the selected hit's `/hitter/signal` and `/hitter/spectrum`, the current
//! `/pitcher/trajectory` and the shown throw's `/pitcher/throw_signal`) are loaded from the
//! file only for the step shown, so a 10 000-hit
//! recording stays interactive. Nothing is re-simulated.
//!
//! The pitcher's solution, margins and iterations are built as the engine's own types
//! ([`crate::pitch::Solution`], [`crate::pitch::Margin`], [`crate::pitch::Progress`]) in one
//! place each ([`solution_from_json`], [`margin_from_json`], [`progress_from_json`]): what the
//! recorded topics do not hold (the controls, the link rates) is left empty or NaN. The status
//! line names the rig of the step's `/session` header, marked `(recorded)`.

use super::app::{App, Level, Request, Screen, Timeline};
use super::runtime::Shell;
use super::view::{HitRow, HitSignals, HitterView, PitcherView};
use crate::pitch::{Controls, Limits, Margin, Progress, Solution, Trajectory};
use crate::record::{Recording, Status, open};
use crate::session::ThrowRecord;
use crate::session::hitter::{FitSummary, MotionTimes};
use crate::session::pitcher::{MeasuredThrow, Tracking};
use serde_json::Value;
use std::path::Path;
use std::sync::Arc;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum StepKind {
    Hit,
    Iterate,
    Trajectory,
    Throw,
}

/// The step a message of `topic` makes on the timeline, if it makes one.
fn step_kind(topic: &str) -> Option<StepKind> {
    match topic {
        "/hitter/hit" => Some(StepKind::Hit),
        "/pitcher/iterate" => Some(StepKind::Iterate),
        "/pitcher/trajectory" => Some(StepKind::Trajectory),
        "/pitcher/throw" => Some(StepKind::Throw),
        _ => None,
    }
}

/// A recording opened for review.
pub struct Review {
    pub rec: Recording,
    /// (index into `rec.messages()`, kind)
    steps: Vec<(usize, StepKind)>,
    file: String,
}

fn f(v: &Value, k: &str) -> f64 {
    v.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN)
}

fn fvec(v: &Value, k: &str) -> Vec<f64> {
    v.get(k)
        .and_then(Value::as_array)
        .map(|a| a.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect())
        .unwrap_or_default()
}

/// A recorded `/pitcher/iterate` message as the engine's record (a field the file lacks, as
/// one of an older schema may, is NaN or 0).
pub fn progress_from_json(v: &Value) -> Progress {
    let u = |k: &str| v.get(k).and_then(Value::as_u64).unwrap_or(0) as usize;
    Progress {
        iteration: u("iteration"),
        objective: f(v, "objective"),
        distance_m: f(v, "distance_m"),
        constraint_violation: f(v, "constraint_violation"),
        step_size: f(v, "step_size"),
        forward_passes: u("forward_passes"),
        adjoint_passes: u("adjoint_passes"),
        mu: f(v, "mu"),
        kkt_error: f(v, "kkt_error"),
        ..Default::default()
    }
}

/// One entry of a recorded `/pitcher/margins` message.
pub fn margin_from_json(m: &Value) -> Margin {
    Margin {
        name: m.get("name").and_then(Value::as_str).unwrap_or("").into(),
        limit: f(m, "limit"),
        peak: f(m, "peak"),
        margin: f(m, "margin"),
        worst_time_s: f(m, "worst_time_s"),
    }
}

/// A recorded `/pitcher/trajectory` message (with its margins) as the engine's solution. The
/// controls, the link rates and the solver's counters are not recorded (empty, NaN or 0).
pub fn solution_from_json(
    t: &Value,
    margins: Vec<Margin>,
    iterations: usize,
    converged: bool,
    warnings: Vec<String>,
) -> Solution {
    let trajectory = Trajectory {
        t_s: fvec(t, "t_s"),
        tau: fvec(t, "tau"),
        qm_dot: fvec(t, "qm_dot"),
        power: fvec(t, "power"),
        q1: fvec(t, "q1"),
        q2: fvec(t, "q2"),
        qm: fvec(t, "qm"),
        q1_dot: Vec::new(),
        q2_dot: Vec::new(),
        ball_x_m: fvec(t, "ball_x_m"),
        ball_y_m: fvec(t, "ball_y_m"),
    };
    let peak = |v: &[f64]| v.iter().fold(f64::NAN, |m, x| m.max(x.abs()));
    Solution {
        controls: Controls {
            eta: Vec::new(),
            x_r_m: f(t, "x_r_m"),
        },
        distance_m: f(t, "distance_m"),
        t_r_s: f(t, "t_r_s"),
        x_r_m: f(t, "x_r_m"),
        release_speed_mps: f(t, "release_speed_mps"),
        release_angle_deg: f(t, "release_angle_deg"),
        max_qm_dot: peak(&trajectory.qm_dot),
        max_tau: peak(&trajectory.tau),
        max_power: peak(&trajectory.power),
        trajectory,
        margins,
        iterations,
        converged,
        warnings,
        release_step: 0,
        release_beta: f64::NAN,
        forward_passes: 0,
        adjoint_passes: 0,
        start_label: String::new(),
        lp_tighten: [1.0, 1.0],
        stop_reason: String::new(),
    }
}

/// One recorded `/event` message as a log entry: its `foxglove.LogLevel` (4 ERROR and up an
/// error, 3 WARNING a warning, the rest information), its text without the level word the
/// log's own tag repeats, at its session time.
fn recorded_entry(v: &Value, text: &str, log_time_ns: u64) -> crate::tui::log::Entry {
    let level = match v.get("level").and_then(Value::as_u64) {
        Some(l) if l >= 4 => Level::Error,
        Some(3) => Level::Warn,
        _ => Level::Info,
    };
    let text = match level {
        Level::Error => text.strip_prefix("error: ").unwrap_or(text),
        Level::Warn => text.strip_prefix("warning: ").unwrap_or(text),
        Level::Info => text.strip_prefix("info: ").unwrap_or(text),
    };
    crate::tui::log::Entry {
        level,
        text: text.to_string(),
        at_s: Some(log_time_ns as f64 * 1e-9),
    }
}

/// The engine's names of the tracked channels and their units (`Tracking` holds static
/// strings); a name a later schema adds is kept as `?`.
fn tracking_from_json(t: &Value) -> Tracking {
    use crate::record::topics::{TRACKING_NAMES, TRACKING_UNITS};
    let pick = |key: &str, of: &[&'static str]| -> &'static str {
        let v = t.get(key).and_then(Value::as_str).unwrap_or("");
        of.iter().copied().find(|n| *n == v).unwrap_or("?")
    };
    // recordings before the unit `N·m` wrote `N m`
    let unit = match pick("unit", TRACKING_UNITS) {
        "?" if t.get("unit").and_then(Value::as_str) == Some("N m") => "N m",
        u => u,
    };
    Tracking {
        name: pick("name", TRACKING_NAMES),
        unit,
        rms: f(t, "rms"),
        max_abs: f(t, "max_abs"),
    }
}

/// A recorded throw (`/pitcher/throw`, and its `/pitcher/throw_signal` when it was read) as
/// the engine's record of it, executing `planned` with the arm of `profile`. What the topics
/// do not hold (the rig's raw frames) is left empty.
pub fn throw_from_json(
    th: &Value,
    signal: Option<&Value>,
    planned: Arc<Solution>,
    profile: Arc<crate::pitch::PitcherProfile>,
) -> ThrowRecord {
    let u = |v: &Value, k: &str| v.get(k).and_then(Value::as_u64);
    let empty = Value::Null;
    let sig = signal.unwrap_or(&empty);
    let measured = MeasuredThrow {
        t_s: fvec(sig, "t_s"),
        tau: fvec(sig, "tau_nm"),
        qm: fvec(sig, "qm_rad"),
        qm_dot: fvec(sig, "qm_dot_rad_s"),
        q1: fvec(sig, "q1_rad"),
        q2: fvec(sig, "q2_rad"),
        q1_dot: fvec(sig, "q1_dot_rad_s"),
        q2_dot: fvec(sig, "q2_dot_rad_s"),
        power: fvec(sig, "power_w"),
    };
    let start_ns = u(th, "motion_start_ns").unwrap_or(0);
    let list = |k: &str| {
        th.get(k)
            .and_then(Value::as_array)
            .cloned()
            .unwrap_or_default()
    };
    ThrowRecord {
        throw: u(th, "throw").unwrap_or(0) as usize,
        planned,
        measured,
        rate_hz: f(th, "rate_hz"),
        release_time_s: th.get("release_time_s").and_then(Value::as_f64),
        distance_m: th.get("distance_m").and_then(Value::as_f64),
        margins: list("margins").iter().map(margin_from_json).collect(),
        tracking: list("tracking").iter().map(tracking_from_json).collect(),
        times: MotionTimes {
            start_ns,
            end_ns: u(th, "motion_end_ns").unwrap_or(start_ns),
            event_ns: u(th, "release_ns"),
            t0_ns: u(sig, "t0_ns").unwrap_or(start_ns),
        },
        rig_name: th.get("rig").and_then(Value::as_str).unwrap_or("").into(),
        rig_result: Arc::new(crate::rig::protocol::MotionResult {
            id: u(th, "motion_id").unwrap_or(0),
            time_s: f64::NAN,
            swing: None,
            throw: None,
        }),
        rig_samples: Vec::new(),
        profile,
    }
}

/// A number from a profile's TOML text, e.g. `range.start_m`.
fn toml_num(text: &str, dotted: &str) -> Option<f64> {
    let v: toml::Value = toml::from_str(text).ok()?;
    let mut cur = &v;
    for k in dotted.split('.') {
        cur = cur.get(k)?;
    }
    cur.as_float()
        .or_else(|| cur.as_integer().map(|i| i as f64))
}

impl Review {
    /// Opens a recording; errors name the file and what was expected.
    pub fn open(path: &Path) -> anyhow::Result<Self> {
        let rec = open(path).map_err(|e| anyhow::anyhow!("{e}"))?;
        if let Some(problem) = rec.origin.problem() {
            anyhow::bail!("{}: {problem}", path.display());
        }
        let steps = rec
            .messages()
            .iter()
            .enumerate()
            .filter_map(|(i, m)| Some((i, step_kind(rec.topic_name(m))?)))
            .collect();
        Ok(Self {
            rec,
            steps,
            file: path.display().to_string(),
        })
    }

    /// Number of steps of the timeline (at least 1: the session itself).
    pub fn steps(&self) -> usize {
        self.steps.len().max(1)
    }

    /// Rebuilds the views as they were after `step` (clamped).
    pub fn apply(&self, step: usize, app: &mut App) {
        let step = step.min(self.steps().saturating_sub(1));
        // Up to the step's message and what it caused (the fit, margins, a stop notice …):
        // everything before the next step or the next command.
        let msgs = self.rec.messages();
        // The next step's message is never part of this one: a solve's last iteration is
        // followed by its solution (`/pitcher/trajectory`, a step of its own), which did not
        // exist yet at the iteration.
        let mut end = self.steps.get(step).map_or(msgs.len(), |s| s.0 + 1);
        while end < msgs.len() {
            let t = self.rec.topic_name(&msgs[end]);
            if t == "/command" || step_kind(t).is_some() {
                break;
            }
            end += 1;
        }
        let mut hv = HitterView::default();
        let mut pv = PitcherView::default();
        let mut hit_msgs: Vec<usize> = Vec::new();
        // per hit: normalised jerk, and the α and cost form in force when it was recorded
        let mut jn: Vec<f64> = Vec::new();
        let mut made_with: Vec<(f64, String)> = Vec::new();
        let default_form = crate::hitter::CostForm::default().name().to_string();
        let mut traj_msg: Option<usize> = None;
        let mut margins: Option<Value> = None;
        let mut screen = app.screen;
        // solves started up to the step, and whether the newest solution came after the
        // newest start (else a solve runs at the step, or ended without a solution)
        let mut solves = 0usize;
        let mut solution_is_last = false;
        // the newest throw of the solution shown (a new solution ends it, as live), the
        // message of its measured signal, the throws so far, the pitcher profile's text
        let mut throw: Option<Value> = None;
        let mut throw_signal: Option<usize> = None;
        let mut throws = 0usize;
        let mut pitcher_text: Option<(String, String)> = None;
        let mut warnings = Vec::new();
        let mut recorded_log = Vec::new();
        // a limit or the mode changed after the last solution: it was made for others (the
        // live console's `old limits: s solves`)
        let mut limits_since_solution = false;
        // the rig the session drove at this step, named as the live status line names it
        let mut rig = super::app::RigLine::default();
        for (i, m) in self.rec.messages()[..end].iter().enumerate() {
            let topic = self.rec.topic_name(m);
            if topic == "/pitcher/trajectory" {
                limits_since_solution = false;
            }
            let Some(v) = self.rec.cached(m) else {
                if topic == "/pitcher/trajectory" {
                    traj_msg = Some(i);
                    solution_is_last = true;
                    throw = None;
                    throw_signal = None;
                } else if topic == "/pitcher/throw_signal" && throw.is_some() {
                    throw_signal = Some(i);
                }
                continue;
            };
            match topic {
                "/session" => {
                    let text = v.get("profile_text").and_then(Value::as_str).unwrap_or("");
                    let name = v
                        .get("profile_name")
                        .and_then(Value::as_str)
                        .unwrap_or("")
                        .to_string();
                    // a string since schema 2 (exact beyond 2^53)
                    let seed = v
                        .get("seed")
                        .and_then(|s| s.as_u64().or_else(|| s.as_str()?.parse().ok()))
                        .unwrap_or(0);
                    let address = v.get("rig_address").and_then(Value::as_str).unwrap_or("");
                    let hello = v.get("rig").and_then(|h| h.get("name")?.as_str());
                    rig.simulated = address == "in process";
                    rig.name = match (address, hello) {
                        ("in process", _) => "SIMULATED".into(),
                        (_, Some(name)) => name.into(),
                        ("" | "none", None) => "no rig".into(),
                        (a, None) => a.into(),
                    };
                    if v.get("profile_kind").and_then(Value::as_str) == Some("pitcher") {
                        let keep_same = pv.profile == name;
                        if !keep_same {
                            pv = PitcherView::default();
                            traj_msg = None;
                            margins = None;
                            throw = None;
                            throw_signal = None;
                            throws = 0;
                        }
                        let path = v.get("profile_path").and_then(Value::as_str).unwrap_or("");
                        pitcher_text = Some((text.to_string(), path.to_string()));
                        pv.profile = name;
                        pv.link_lengths_m = (
                            toml_num(text, "arm.l1_m").unwrap_or(f64::NAN),
                            toml_num(text, "arm.l2_m").unwrap_or(f64::NAN),
                        );
                        pv.limits = Limits {
                            tau_max_nm: toml_num(text, "limits.tau_max_nm").unwrap_or(f64::NAN),
                            tau_rate_max_nm_per_s: toml_num(text, "limits.tau_rate_max_nm_per_s")
                                .unwrap_or(f64::NAN),
                            qm_dot_max_rad_s: toml_num(text, "limits.qm_dot_max_rad_s")
                                .unwrap_or(f64::NAN),
                            power_max_w: toml_num(text, "limits.power_max_w").unwrap_or(f64::NAN),
                            spring_range_rad: None,
                        };
                        screen = Screen::Pitcher;
                    } else {
                        let same = hv.profile == name;
                        if !same {
                            hv = HitterView::default();
                            hv.cost_form = default_form.clone();
                            hit_msgs.clear();
                            jn.clear();
                            made_with.clear();
                        }
                        hv.profile = name;
                        hv.seed = seed;
                        // the recorded profile text, parsed (no physics): α and the range
                        // with the profile's documented defaults
                        let path = v.get("profile_path").and_then(Value::as_str).unwrap_or("");
                        match crate::bat::BatProfile::from_toml(text, Path::new(path)) {
                            Ok(b) => {
                                hv.range_start_m = b.range_start_m;
                                hv.range_length_m = b.range_length_m;
                                hv.alpha = b.controller.alpha;
                            }
                            Err(e) => {
                                warnings.push(format!("recorded profile: {e}"));
                                hv.range_start_m =
                                    toml_num(text, "range.start_m").unwrap_or(f64::NAN);
                                hv.range_length_m =
                                    toml_num(text, "range.length_m").unwrap_or(f64::NAN);
                                hv.alpha = toml_num(text, "controller.alpha").unwrap_or(f64::NAN);
                            }
                        }
                        screen = Screen::Hitter;
                    }
                }
                "/hitter/hit" => {
                    hv.hits.push(HitRow {
                        swing: v.get("swing").and_then(Value::as_u64).unwrap_or(0) as usize,
                        x_m: f(v, "x_m"),
                        p_m: f(v, "p_m"),
                        joint_velocity_rad_s: f(v, "joint_velocity_rad_s"),
                        jerk: f(v, "jerk"),
                        tau_ratio: f(v, "tau_ratio"),
                        tau_total: f(v, "tau_total"),
                        cost: f(v, "cost"),
                        ball_speed_mps: f(v, "ball_speed_mps"),
                    });
                    jn.push(f(v, "jerk_normalised"));
                    made_with.push((hv.alpha, hv.cost_form.clone()));
                    hit_msgs.push(i);
                    let c = fvec(v, "coefficients");
                    hv.fit = match (c.as_slice(), v.get("x_min_m").and_then(Value::as_f64)) {
                        ([a, b, cc, d], Some(x)) => Some(FitSummary {
                            coefficients: [*a, *b, *cc, *d],
                            x_min_m: x,
                            p_min_m: f(v, "p_min_m"),
                        }),
                        _ => None,
                    };
                    hv.next_x_m = v.get("next_x_m").and_then(Value::as_f64);
                    hv.converged = false;
                    hv.stop_reason = None;
                    screen = Screen::Hitter;
                }
                "/pitcher/iterate" => {
                    pv.push_progress(&[progress_from_json(v)]);
                    screen = Screen::Pitcher;
                }
                "/pitcher/margins" => margins = Some(v.clone()),
                "/pitcher/trajectory" => {
                    traj_msg = Some(i);
                    solution_is_last = true;
                    throw = None;
                    throw_signal = None;
                }
                "/pitcher/throw" => {
                    throws += 1;
                    throw = Some(v.clone());
                    throw_signal = None;
                    screen = Screen::Pitcher;
                }
                "/command" => {
                    let line = v.get("line").and_then(Value::as_str).unwrap_or("");
                    let mut w = line.split_whitespace();
                    if let (Some("set"), Some("exact"), Some(on)) = (w.next(), w.next(), w.next()) {
                        pv.exact = on == "on";
                    }
                }
                "/event" => {
                    // foxglove.Log since schema 2: `message`, `level` 3 = WARNING
                    let text = v
                        .get("message")
                        .or_else(|| v.get("text"))
                        .and_then(Value::as_str)
                        .unwrap_or("");
                    let warning = v.get("level").and_then(Value::as_u64) == Some(3)
                        || v.get("kind").and_then(Value::as_str) == Some("warning");
                    recorded_log.push(recorded_entry(v, text, m.log_time_ns));
                    if ["qmax", "pmax", "taumax", "taurate", "exact"]
                        .iter()
                        .any(|k| text.starts_with(&format!("set {k} = ")))
                    {
                        limits_since_solution = true;
                    }
                    if text.starts_with("reset:") {
                        hv.hits.clear();
                        hit_msgs.clear();
                        jn.clear();
                        made_with.clear();
                        hv.fit = None;
                        hv.converged = false;
                        hv.stop_reason = None;
                    } else if let Some(rest) = text
                        .strip_prefix("stop rule met (")
                        .or_else(|| text.strip_prefix("stopped ("))
                    // recordings before 2026-12-24
                    {
                        let reason = rest.split(')').next().unwrap_or("").to_string();
                        hv.converged = reason == "converged";
                        hv.stop_reason = Some(reason);
                    } else if let Some(a) = text.strip_prefix("set alpha = ") {
                        if let Ok(a) = a.trim().parse::<f64>() {
                            hv.alpha = a;
                        }
                    } else if let Some(c) = text.strip_prefix("set cost = ") {
                        hv.cost_form = c.trim().to_string();
                    } else if text.starts_with("optimiser started") {
                        // every solve starts its iterations anew, warm-started or not, as
                        // the live console does (its runs are numbered from 1)
                        pv.clear_progress();
                        pv.status = "running".into();
                        solves += 1;
                        solution_is_last = false;
                    } else if let Some(rest) = text.strip_prefix("optimiser ") {
                        pv.status = rest.split(':').next().unwrap_or("").to_string();
                    } else if warning {
                        warnings.push(text.to_string());
                    }
                }
                _ => {}
            }
        }
        // Costs with the α and cost form in force at this step, as the live view shows them
        // (the engine re-evaluates every hit when they change): eq. (37) with the normalised
        // jerk, in the engine's two forms (hitter::CostForm); τ₁ is the first hit's τ_ratio.
        let tau1 = hv.hits.first().map(|h| h.tau_ratio);
        for ((h, j), (a, form)) in hv.hits.iter_mut().zip(&jn).zip(&made_with) {
            if *a == hv.alpha && *form == hv.cost_form {
                continue;
            }
            let tau_term = match (hv.cost_form.as_str(), tau1) {
                ("paper", _) => -h.tau_ratio,
                (_, Some(t1)) => t1 / h.tau_ratio,
                (_, None) => f64::NAN,
            };
            h.cost = hv.alpha * j + tau_term;
        }
        // the selected hit's signals and spectrum, loaded from the file for this step only
        let sel = match (app.selected_hit, hv.hits.len()) {
            (_, 0) => None,
            (Some(s), n) => Some(s.min(n - 1)),
            (None, n) => Some(n - 1),
        };
        hv.signals = vec![HitSignals::default(); hv.hits.len()];
        if let Some(s) = sel {
            let swing = hv.hits[s].swing as u64;
            let after = hit_msgs.get(s).copied().unwrap_or(0);
            let mut sig = HitSignals::default();
            for m in self.rec.messages()[after..].iter().take(8) {
                let topic = self.rec.topic_name(m);
                if topic != "/hitter/signal" && topic != "/hitter/spectrum" {
                    continue;
                }
                let Ok(v) = self.rec.load(m) else { continue };
                if v.get("swing").and_then(Value::as_u64) != Some(swing) {
                    continue;
                }
                if topic == "/hitter/signal" {
                    sig.rate_hz = f(&v, "rate_hz");
                    sig.t0_s = f(&v, "t0_s");
                    sig.torque_nm = fvec(&v, "torque_nm");
                    sig.angle_rad = fvec(&v, "angle_rad");
                } else {
                    sig.freq_hz = fvec(&v, "freq_hz");
                    sig.power = fvec(&v, "power");
                    hv.modes_hz = fvec(&v, "modal_frequencies_hz");
                    sig.cutoff_hz = f(&v, "cutoff_hz");
                    hv.cutoff_hz = sig.cutoff_hz;
                }
            }
            hv.signals[s] = sig;
        }
        if let Some(i) = traj_msg
            && let Ok(t) = self.rec.load(&self.rec.messages()[i])
        {
            let margins: Vec<Margin> = margins
                .as_ref()
                .and_then(|m| m.get("margins"))
                .and_then(Value::as_array)
                .map(|a| a.iter().map(margin_from_json).collect())
                .unwrap_or_default();
            // the limits in force are the ones the margins were measured against
            for m in &margins {
                match m.name.as_str() {
                    "qm_dot" => pv.limits.qm_dot_max_rad_s = m.limit,
                    "power" => pv.limits.power_max_w = m.limit,
                    "tau" => pv.limits.tau_max_nm = m.limit,
                    "tau_rate" => pv.limits.tau_rate_max_nm_per_s = m.limit,
                    "spring_range" => pv.limits.spring_range_rad = Some(m.limit),
                    _ => {}
                }
            }
            // How the solve ended, as the trajectory records it (since schema 2; `/event`
            // says it in short). A solve started after this solution is the status: it
            // runs at this step (the solution shown is the one before it).
            let recorded = t.get("status").and_then(Value::as_str);
            if solution_is_last {
                if let Some(st) = recorded {
                    pv.status = st.to_string();
                } else if pv.status == "running" {
                    pv.status = "recorded".to_string();
                }
            }
            pv.limits_changed = false;
            let iterations = if solution_is_last {
                pv.iterations_total()
            } else {
                0
            };
            pv.solution = Some(Arc::new(solution_from_json(
                &t,
                margins,
                iterations,
                recorded == Some("converged"),
                warnings,
            )));
        }
        // the throw that executed the solution shown: planned against measured, as live
        pv.throws = throws;
        if let (Some(th), Some(sol), Some((text, path))) = (&throw, &pv.solution, &pitcher_text) {
            let signal = throw_signal.and_then(|i| self.rec.load(&self.rec.messages()[i]).ok());
            match crate::pitch::PitcherProfile::from_toml(text, Path::new(path)) {
                Ok(profile) => {
                    pv.throw = Some(Arc::new(throw_from_json(
                        th,
                        signal.as_ref(),
                        sol.clone(),
                        Arc::new(profile),
                    )));
                }
                Err(e) => app.say(
                    Level::Warn,
                    format!("throw not shown: the recorded profile does not load: {e}"),
                ),
            }
        }
        let shown = sel;
        hv.prepare(shown);
        pv.prepare();
        pv.prepare_progress(None);
        let label = match self.steps.get(step).map(|s| s.1) {
            Some(StepKind::Hit) => format!("hit {}", hv.hits.last().map_or(0, |h| h.swing)),
            // like the live status line (`solving run 2 it 83`): the run always, the
            // iterations of all runs when there are several, and which solve of the file
            Some(StepKind::Iterate) => {
                let solve = if solves > 0 {
                    format!(", solve {solves}")
                } else {
                    String::new()
                };
                match (pv.progress.last(), pv.runs.len()) {
                    (Some(p), n) if n > 1 => format!(
                        "iteration {} of run {n} ({} in all){solve}",
                        p.iteration,
                        pv.iterations_total()
                    ),
                    (Some(p), _) => format!("iteration {} of run 1{solve}", p.iteration),
                    (None, _) => "iteration".to_string(),
                }
            }
            Some(StepKind::Trajectory) => "solution".to_string(),
            Some(StepKind::Throw) => match &pv.throw {
                Some(t) => format!("throw {}", t.throw),
                None => format!("throw {throws}"),
            },
            None => "session".to_string(),
        };
        pv.stale = limits_since_solution && pv.solution.is_some();
        app.hitter = hv;
        app.pitcher = pv;
        // as the live log, the newest CAPACITY messages
        let cut = recorded_log.len().saturating_sub(crate::tui::log::CAPACITY);
        recorded_log.drain(..cut);
        app.recorded_log = recorded_log;
        app.screen = screen;
        app.rig = rig;
        app.review = Some(Timeline {
            step,
            steps: self.steps(),
            label,
            file: self.file.clone(),
            status: self.rec.status_line(),
            truncated: matches!(self.rec.status, Status::Truncated { .. }),
        });
        app.recording = None;
    }
}

impl Review {
    /// Writes `topic` as CSV (the same format as `swinglab export`) to
    /// `<recording stem>-<topic>.csv` beside the recording; returns what was written. An
    /// existing file is never replaced (the CLI's rule without `--overwrite`): the error names
    /// it and the command that replaces it. Written as `swinglab export` writes (a temporary
    /// file renamed into place, [`crate::cli::output::Output`]).
    pub fn export(&self, topic: &str) -> anyhow::Result<String> {
        use std::io::Write;
        let rec_path = Path::new(&self.file);
        let stem = rec_path
            .file_stem()
            .map_or_else(|| "recording".into(), |s| s.to_string_lossy().into_owned());
        let slug = topic.trim_start_matches('/').replace('/', "-");
        let out = rec_path.with_file_name(format!("{stem}-{slug}.csv"));
        if out.symlink_metadata().is_ok() {
            anyhow::bail!(
                "{} exists and is kept (E never replaces a file); `swinglab export {} \
                 --topic {topic} --csv {} --overwrite` replaces it",
                out.display(),
                rec_path.display(),
                out.display()
            );
        }
        let mut o = crate::cli::output::Output::begin(&out, rec_path, false)?;
        let mut w = std::io::BufWriter::new(o.file());
        let rep = crate::record::export::export_csv(&self.rec, topic, &mut w)
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        w.flush()
            .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", out.display()))?;
        drop(w);
        o.commit()?;
        Ok(format!(
            "exported {topic} to {} ({} rows, {} columns)",
            out.display(),
            rep.rows,
            rep.columns
        ))
    }
}

impl Shell for Review {
    fn request(&mut self, req: Request, app: &mut App) {
        match req {
            Request::ReviewStep(s) => {
                app.selected_hit = None;
                self.apply(s, app);
            }
            Request::ReviewExport(topic) => match self.export(topic) {
                Ok(msg) => app.say(Level::Info, msg),
                Err(e) => app.say(Level::Error, format!("export failed: {e}")),
            },
            Request::Script(_) => app.say(Level::Warn, "review mode is read-only"),
            Request::Stop | Request::Quit => {}
        }
    }
    fn poll(&mut self, _app: &mut App) {}
    fn finish(&mut self, _app: &mut App) -> Option<String> {
        None
    }
}

/// Opens `path` and builds the app at its last step (tests draw it with `TestBackend`).
pub fn review_app(path: &Path, theme: super::theme::Theme) -> anyhow::Result<(Review, App)> {
    let r = Review::open(path)?;
    let mut app = App::new(theme);
    r.apply(usize::MAX, &mut app);
    // every warning of the reader in the log; the message line shows the newest with a marker
    if let Status::Truncated { .. } = r.rec.status {
        app.say(Level::Warn, r.rec.status_line());
    }
    for w in &r.rec.warnings {
        app.say(Level::Warn, w.clone());
    }
    Ok((r, app))
}
