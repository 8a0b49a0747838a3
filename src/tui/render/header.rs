//! The status line: the rig (always), the work in progress with its elapsed time, the profile,
//! the view's state, the live view (`live :8765 · 1 viewer`), the recording. Segments are dropped least important first when the line
//! is too narrow; the rig and the running work are never dropped.
//!
//! Reads: `app.rig`, `app.review`, `app.activity`, `app.now`, `app.hitter` / `app.pitcher`
//! (profile, counts, the newest iteration), `app.live`, `app.recording`.

use crate::session::RigStatus;
use crate::tui::app::{App, Screen};
use crate::tui::theme::{Glyph, Role};
use crate::tui::widgets::{Segment, status_line};
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::style::{Modifier, Style};
use ratatui::text::Span;
use ratatui::widgets::Paragraph;

fn secs(s: f64) -> String {
    if s < 60.0 {
        format!("{s:.1} s")
    } else {
        format!("{}:{:04.1} min", (s / 60.0).floor(), s % 60.0)
    }
}

/// The most characters of a rig's name on the status line: with `rig `, the name and `moving
/// 10.0 s of 10.0 s`, 52 of the 80 columns, the rest for the running work.
const RIG_NAME_CHARS: usize = 24;

/// The rig segment: `SIMULATED`, or the rig's name, with its state; in review the rig the
/// recording was made with, `(recorded)`.
pub fn rig_text(app: &App) -> (String, Role) {
    let r = &app.rig;
    // disconnected (`rig disconnect`): the name already says so
    let name = match r.name.as_str() {
        "no rig" => "none",
        n => n,
    };
    // a lab's long rig name must not push the running work off the line (the full name is in
    // the log's `rig: connected to …` and the recording's /session)
    let cut_name = crate::tui::widgets::cut(name, RIG_NAME_CHARS, &app.theme);
    let name = cut_name.as_str();
    if app.review.is_some() {
        return (format!("rig {name} (recorded)"), Role::Dim);
    }
    let (state, role) = match &r.status {
        RigStatus::Moving => (
            match (app.motion_elapsed_s(), r.expected_s) {
                (Some(e), Some(x)) => format!("moving {} of {x:.1} s", secs(e)),
                (Some(e), None) => format!("moving {}", secs(e)),
                _ => "moving".to_string(),
            },
            Role::Warn,
        ),
        RigStatus::Lost(_) => ("LOST".to_string(), Role::Error),
        RigStatus::Armed if r.simulated => (String::new(), Role::Accent),
        RigStatus::None if r.simulated => ("(no profile)".to_string(), Role::Dim),
        RigStatus::None if name == "none" => (String::new(), Role::Warn),
        s @ (RigStatus::Connecting | RigStatus::Arming | RigStatus::Disarming) => {
            (s.label().to_string(), Role::Warn)
        }
        s => (s.label().to_string(), Role::Accent),
    };
    let text = if state.is_empty() {
        name.to_string()
    } else {
        format!("{name} {state}")
    };
    (format!("rig {text}"), role)
}

/// The running work with its progress: `swing 3 of 10 · 4.2 s`, `solving run 2 it 83 …`.
fn activity(app: &App, segs: &mut Vec<Segment>) {
    let t = &app.theme;
    let a = &app.activity;
    if !a.busy && !app.pitcher.solving {
        return;
    }
    let elapsed = app.elapsed_s().map(secs);
    if app.pitcher.solving {
        let p = &app.pitcher;
        let mut first = "solving".to_string();
        if let Some(last) = p.progress.last() {
            first.push_str(&format!(
                " run {} it {}",
                p.runs.len().max(1),
                last.iteration
            ));
        }
        segs.push(Segment::new(0, Span::styled(first, t.style(Role::Warn))));
        if let Some(last) = p.progress.last() {
            segs.push(Segment::new(
                1,
                Span::raw(format!("D {:.3} m", last.distance_m)),
            ));
            segs.push(Segment::new(
                2,
                Span::raw(format!("KKT {:.1e}", last.kkt_error)),
            ));
            if p.runs.len() > 1 {
                segs.push(Segment::new(
                    4,
                    Span::raw(format!("{} it in all", p.iterations_total())),
                ));
            }
        }
    } else {
        segs.push(Segment::new(
            0,
            Span::styled(a.what.clone(), t.style(Role::Warn)),
        ));
    }
    if let Some(e) = elapsed {
        segs.push(Segment::new(0, Span::styled(e, t.style(Role::Warn))));
    }
}

pub fn render(frame: &mut Frame, area: Rect, app: &App) {
    if area.height == 0 || area.width == 0 {
        return;
    }
    let t = &app.theme;
    let mut segs: Vec<Segment> = Vec::new();
    segs.push(Segment::new(
        6,
        Span::styled(
            "swinglab",
            t.style(Role::Accent).add_modifier(Modifier::BOLD),
        ),
    ));
    let (rig, role) = rig_text(app);
    segs.push(Segment::new(0, Span::styled(rig, t.style(role))));
    activity(app, &mut segs);
    match app.screen {
        Screen::Hitter => {
            let h = &app.hitter;
            let name = if h.profile.is_empty() {
                "(no profile)"
            } else {
                &h.profile
            };
            segs.push(Segment::new(1, Span::raw(format!("hitter {name}"))));
            segs.push(Segment::new(
                2,
                Span::raw(format!("swings {}", h.hits.len())),
            ));
            let (state, role) = if h.converged {
                (format!("converged {}", t.glyph(Glyph::Check)), Role::Good)
            } else if let Some(r) = &h.stop_reason {
                (format!("stopped: {r}"), Role::Warn)
            } else if h.hits.is_empty() {
                ("ready".to_string(), Role::Dim)
            } else {
                ("searching".to_string(), Role::Warn)
            };
            segs.push(Segment::new(3, Span::styled(state, t.style(role))));
            if let Some(f) = h.fit {
                segs.push(Segment::new(3, Span::raw(format!("p* {:.3} m", f.p_min_m))));
            }
            segs.push(Segment::new(4, Span::raw(format!("seed {}", h.seed))));
        }
        Screen::Pitcher => {
            let p = &app.pitcher;
            let name = if p.profile.is_empty() {
                "(no profile)"
            } else {
                &p.profile
            };
            segs.push(Segment::new(1, Span::raw(format!("pitcher {name}"))));
            // a solve runs (live, or at the review step): the last solution's D is not its
            if let Some(s) = &p.solution
                && !p.solve_running()
            {
                segs.push(Segment::new(
                    2,
                    Span::raw(format!("D {:.2} m", s.distance_m)),
                ));
            }
            segs.push(Segment::new(
                3,
                Span::raw(if p.exact { "exact" } else { "Lp" }.to_string()),
            ));
            if !p.solving && p.stale {
                // the solution shown is for other limits: its D and margins are not the
                // answer for the limits in force (views 2 and 6 would disagree)
                // (review cannot solve: the hint is the live console's)
                let text = if app.review.is_some() {
                    "old limits"
                } else {
                    "old limits: s solves"
                };
                segs.push(Segment::new(2, Span::styled(text, t.style(Role::Warn))));
            } else if !p.solving
                && p.status == "running"
                && let Some(last) = p.progress.last()
            {
                // review, a step inside a solve: where it is, as the live line says it
                let it = format!("running run {} it {}", p.runs.len().max(1), last.iteration);
                segs.push(Segment::new(1, Span::styled(it, t.style(Role::Warn))));
                segs.push(Segment::new(
                    3,
                    Span::raw(format!("D {:.3} m", last.distance_m)),
                ));
            } else if !p.solving {
                let st = if p.status.is_empty() {
                    "idle"
                } else {
                    &p.status
                };
                // the full reason is in the message log and the solver panel; a solve that
                // did not converge is said before the rest is (at 80 columns it was dropped)
                let failed = !matches!(st, "idle" | "converged" | "continue" | "recorded");
                let st = st.strip_prefix("stopped: ").unwrap_or(st);
                let short = crate::tui::widgets::cut(st, 24, t);
                if failed {
                    segs.push(Segment::new(1, Span::styled(short, t.style(Role::Warn))));
                } else {
                    segs.push(Segment::new(3, Span::raw(short)));
                }
            }
        }
        Screen::Picker => segs.push(Segment::new(1, Span::raw("profiles"))),
    }
    if let Some(l) = &app.live {
        // as important as the profile's counts: a colleague may be watching
        segs.push(Segment::new(
            2,
            Span::styled(l.clone(), t.style(Role::Accent)),
        ));
    }
    let rec = match &app.recording {
        Some(f) => format!(
            "rec {}",
            std::path::Path::new(f)
                .file_name()
                .map_or(f.clone(), |n| n.to_string_lossy().to_string())
        ),
        None if app.review.is_some() => String::new(),
        None => "not recording".to_string(),
    };
    if !rec.is_empty() {
        segs.push(Segment::new(5, Span::styled(rec, t.style(Role::Dim))));
    }
    let line = status_line(segs, area.width as usize, t);
    frame.render_widget(
        Paragraph::new(line).style(Style::default().add_modifier(Modifier::REVERSED)),
        area,
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tui::theme::Theme;

    /// A long rig name is cut on the status line; its state stays whole.
    #[test]
    fn a_long_rig_name_is_cut_and_its_state_kept() {
        let mut app = App::new(Theme::monochrome());
        app.rig.name = "KUKA lab 3 west wing hitter cell with a long rig name".into();
        app.rig.simulated = false;
        app.rig.status = RigStatus::Moving;
        app.rig.expected_s = Some(3.0);
        let (text, _) = rig_text(&app);
        assert!(text.starts_with("rig KUKA lab 3 west wing h"), "{text}");
        assert!(text.ends_with("moving"), "{text}");
        assert!(
            text.chars().count() <= 4 + RIG_NAME_CHARS + 1 + "moving".len(),
            "{text}"
        );
        app.rig.name = "lab-3".into();
        assert_eq!(rig_text(&app).0, "rig lab-3 moving");
    }
}
