//! The console's view model: what the screens draw, copied from the engine's state (or built
//! from a recording) after each event. The pitcher's solution, margins, iterations and throws
//! are the engine's own types ([`crate::pitch::Solution`], [`crate::pitch::Margin`],
//! [`crate::pitch::Progress`], [`ThrowRecord`]), shared by `Arc` (nothing is copied per
//! wake-up); review mode builds the same types from the recorded JSON in one place
//! (`review::solution_from_json`).
//!
//! Plot series (the fitted cubic sampled on the range, the selected hit's log-power, arm
//! snapshots, the flight …) are derived here by [`HitterView::prepare`] /
//! [`PitcherView::prepare`], once per change, so the renderers only read slices.

use crate::pitch::{Limits, Progress, Solution};
use crate::session::ThrowRecord;
use crate::session::hitter::FitSummary;
use std::sync::Arc;

/// One hit (a row of the hit table).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HitRow {
    pub swing: usize,
    pub x_m: f64,
    pub p_m: f64,
    pub joint_velocity_rad_s: f64,
    pub jerk: f64,
    pub tau_ratio: f64,
    pub tau_total: f64,
    pub cost: f64,
    pub ball_speed_mps: f64,
}

/// The sampled signals and spectrum of one hit (what the robot recorded).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HitSignals {
    pub rate_hz: f64,
    pub t0_s: f64,
    pub torque_nm: Vec<f64>,
    pub angle_rad: Vec<f64>,
    pub freq_hz: Vec<f64>,
    pub power: Vec<f64>,
    /// The cut-off this hit's τ_ratio was computed with (Hz; 0 when not known).
    pub cutoff_hz: f64,
}

/// The fitted cubic at x (Horner; eq. 38 as the hitter module writes it, ζ1 x³ + … + ζ4).
pub fn fit_eval(f: &FitSummary, x: f64) -> f64 {
    f.cubic().eval(x)
}

/// Everything the hitter view shows.
#[derive(Clone, Debug, Default)]
pub struct HitterView {
    pub profile: String,
    pub seed: u64,
    pub range_start_m: f64,
    pub range_length_m: f64,
    pub alpha: f64,
    /// How τ_ratio enters the cost: `inverse` or `paper` (the engine's `set cost`).
    pub cost_form: String,
    /// The cut-off in force now (Hz): later hits use it; each hit keeps its own.
    pub cutoff_hz: f64,
    pub modes_hz: Vec<f64>,
    pub hits: Vec<HitRow>,
    /// Parallel to `hits` (may be shorter: signals not kept).
    pub signals: Vec<HitSignals>,
    pub fit: Option<FitSummary>,
    /// Where the controller will hit next (x).
    pub next_x_m: Option<f64>,
    pub converged: bool,
    pub stop_reason: Option<String>,
    pub derived: HitterDerived,
}

/// Plot data derived from a [`HitterView`].
#[derive(Clone, Debug, Default)]
pub struct HitterDerived {
    pub cost_points: Vec<(f64, f64)>,
    pub fit_curve: Vec<(f64, f64)>,
    pub cost_bounds: [f64; 2],
    pub min_point: Vec<(f64, f64)>,
    pub next_point: Vec<(f64, f64)>,
    /// The hit whose series follow, and its (t, torque), (t, angle), (f, log10 power).
    pub shown: Option<usize>,
    pub torque: Vec<(f64, f64)>,
    pub angle: Vec<(f64, f64)>,
    pub log_power: Vec<(f64, f64)>,
}

/// Number of samples of the fitted cubic over the range.
const FIT_SAMPLES: usize = 121;
/// Plot series longer than this are reduced to a min/max envelope of `MAX_POINTS / 2` buckets:
/// a 200-column Braille plot has 400 dots across, so nothing visible is lost, peaks included.
pub const MAX_POINTS: usize = 1600;

/// Min/max envelope of a series (each bucket keeps its lowest and highest point, in order).
pub fn decimate(points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    let n = points.len();
    if n <= MAX_POINTS {
        return points;
    }
    let buckets = MAX_POINTS / 2;
    let mut out = Vec::with_capacity(MAX_POINTS);
    for b in 0..buckets {
        let (lo, hi) = (b * n / buckets, ((b + 1) * n / buckets).min(n));
        let chunk = &points[lo..hi];
        if chunk.is_empty() {
            continue;
        }
        let (mut imin, mut imax) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p.1 < chunk[imin].1 {
                imin = i;
            }
            if p.1 > chunk[imax].1 {
                imax = i;
            }
        }
        let (a, c) = if imin <= imax {
            (imin, imax)
        } else {
            (imax, imin)
        };
        out.push(chunk[a]);
        if c != a {
            out.push(chunk[c]);
        }
    }
    out
}

/// (t, v) pairs of a signal on a time grid, decimated for plotting.
fn zip_t(t_s: &[f64], v: &[f64]) -> Vec<(f64, f64)> {
    decimate(t_s.iter().zip(v).map(|(t, y)| (*t, *y)).collect())
}

impl HitterView {
    /// Recomputes the derived plot data for the hit `shown` (its signals and spectrum); call
    /// after changing the fields or the selection.
    /// The cut-off the shown hit's τ_ratio was computed with (the setting when no hit is shown
    /// or its cut-off is not known).
    pub fn shown_cutoff_hz(&self) -> f64 {
        self.derived
            .shown
            .and_then(|i| self.signals.get(i))
            .map(|s| s.cutoff_hz)
            .filter(|c| *c > 0.0)
            .unwrap_or(self.cutoff_hz)
    }

    pub fn prepare(&mut self, shown: Option<usize>) {
        let x_end = self.range_length_m.max(1e-9);
        let mut d = HitterDerived {
            cost_points: self.hits.iter().map(|h| (h.x_m, h.cost)).collect(),
            shown,
            ..Default::default()
        };
        if let Some(fit) = &self.fit {
            d.fit_curve = (0..FIT_SAMPLES)
                .map(|i| {
                    let x = x_end * i as f64 / (FIT_SAMPLES - 1) as f64;
                    (x, fit_eval(fit, x))
                })
                .collect();
            d.min_point = vec![(fit.x_min_m, fit_eval(fit, fit.x_min_m))];
        }
        if let (Some(x), Some(fit)) = (self.next_x_m, &self.fit) {
            d.next_point = vec![(x, fit_eval(fit, x))];
        } else if let Some(x) = self.next_x_m {
            d.next_point = vec![(x, f64::NAN)];
        }
        d.cost_bounds = super::widgets::plot::bounds_of(
            d.cost_points.iter().chain(d.fit_curve.iter()).map(|p| p.1),
            0.12,
        );
        if let Some(p) = d.next_point.first_mut()
            && !p.1.is_finite()
        {
            p.1 = d.cost_bounds[0];
        }
        if let Some(s) = shown.and_then(|i| self.signals.get(i)) {
            let dt = if s.rate_hz > 0.0 {
                1.0 / s.rate_hz
            } else {
                0.0
            };
            let t = |i: usize| s.t0_s + i as f64 * dt;
            d.torque = decimate(
                s.torque_nm
                    .iter()
                    .enumerate()
                    .map(|(i, v)| (t(i), *v))
                    .collect(),
            );
            d.angle = decimate(
                s.angle_rad
                    .iter()
                    .enumerate()
                    .map(|(i, v)| (t(i), *v))
                    .collect(),
            );
            d.log_power = decimate(
                s.freq_hz
                    .iter()
                    .zip(s.power.iter())
                    .filter(|(f, p)| **f > 0.0 && **p > 0.0)
                    .map(|(f, p)| (*f, p.log10()))
                    .collect(),
            );
        }
        self.derived = d;
    }

    /// The best hit so far (lowest cost).
    pub fn best(&self) -> Option<&HitRow> {
        self.hits
            .iter()
            .filter(|h| h.cost.is_finite())
            .min_by(|a, b| a.cost.total_cmp(&b.cost))
    }
}

/// One run of the optimiser inside a solve (a start of the multi-start, a continuation step,
/// a pointwise repair): its iterations are numbered from 1 again.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Run {
    /// Index of its first iteration in [`PitcherView::progress`].
    pub first: usize,
    /// One past its last.
    pub end: usize,
}

/// Everything the pitcher view shows.
#[derive(Clone, Debug)]
pub struct PitcherView {
    pub profile: String,
    /// The limits in force.
    pub limits: Limits,
    /// They differ from the profile's (`set qmax …`).
    pub limits_changed: bool,
    pub exact: bool,
    /// Arm and forearm lengths l1, l2 (for the snapshots).
    pub link_lengths_m: (f64, f64),
    pub solution: Option<Arc<Solution>>,
    /// Every iteration of the current solve, in order (the engine's records).
    pub progress: Vec<Progress>,
    /// The runs among them.
    pub runs: Vec<Run>,
    pub solving: bool,
    /// Last solver status ("converged", "stopped: cap" …).
    pub status: String,
    /// The solution shown was made under other limits (changed since): its margins are
    /// against those; the status line says so until the next solve.
    pub stale: bool,
    /// The last throw on the rig, when it executed the solution shown.
    pub throw: Option<Arc<ThrowRecord>>,
    /// Throws in this session.
    pub throws: usize,
    pub derived: PitcherDerived,
}

impl Default for PitcherView {
    fn default() -> Self {
        Self {
            profile: String::new(),
            limits: Limits {
                tau_max_nm: f64::NAN,
                tau_rate_max_nm_per_s: f64::NAN,
                qm_dot_max_rad_s: f64::NAN,
                power_max_w: f64::NAN,
                spring_range_rad: None,
            },
            limits_changed: false,
            stale: false,
            exact: false,
            link_lengths_m: (f64::NAN, f64::NAN),
            solution: None,
            progress: Vec::new(),
            runs: Vec::new(),
            solving: false,
            status: String::new(),
            throw: None,
            throws: 0,
            derived: PitcherDerived::default(),
        }
    }
}

/// Measured channels of a throw, as plot series.
#[derive(Clone, Debug, Default)]
pub struct MeasuredSeries {
    pub tau: Vec<(f64, f64)>,
    pub qm_dot: Vec<(f64, f64)>,
    pub power: Vec<(f64, f64)>,
    pub q1: Vec<(f64, f64)>,
    pub q2: Vec<(f64, f64)>,
}

/// Plot data derived from a [`PitcherView`].
#[derive(Clone, Debug, Default)]
pub struct PitcherDerived {
    pub tau: Vec<(f64, f64)>,
    pub qm_dot: Vec<(f64, f64)>,
    pub power: Vec<(f64, f64)>,
    pub q1: Vec<(f64, f64)>,
    pub q2: Vec<(f64, f64)>,
    pub measured: Option<MeasuredSeries>,
    pub t_bounds: [f64; 2],
    /// Arm snapshots: shoulder, elbow, hand (paper Fig. 6: 8 snapshots at k·t_r/7).
    pub snapshots: Vec<[(f64, f64); 3]>,
    /// Ball path up to release, then the ballistic flight to the ground.
    pub ball_path: Vec<(f64, f64)>,
    pub flight: Vec<(f64, f64)>,
    /// Release point and landing point (x on the ground).
    pub release: Option<(f64, f64)>,
    pub landing_x_m: Option<f64>,
    pub scene_x: [f64; 2],
    pub scene_y: [f64; 2],
    /// The run whose iterations the plot and table show (1-based number, the run).
    pub run_shown: Option<(usize, Run)>,
    /// (iteration, distance) of that run.
    pub distance_series: Vec<(f64, f64)>,
}

/// Standard gravity (m/s²), as in the pitching paper's eq. (4).
const G_MPS2: f64 = 9.81;
/// Snapshots as in the paper's Fig. 6: t = k·t_r/7, k = 0..7.
const SNAPSHOTS: usize = 8;
/// Points of the drawn flight curve.
const FLIGHT_POINTS: usize = 60;

impl PitcherView {
    /// Adds iterations (the engine's records, in order) and splits them into runs: a run
    /// starts where the iteration number does not grow.
    pub fn push_progress(&mut self, new: &[Progress]) {
        for p in new {
            let starts_run = self
                .progress
                .last()
                .is_none_or(|last| p.iteration <= last.iteration);
            let i = self.progress.len();
            if starts_run {
                self.runs.push(Run {
                    first: i,
                    end: i + 1,
                });
            } else if let Some(r) = self.runs.last_mut() {
                r.end = i + 1;
            }
            self.progress.push(p.clone());
        }
    }

    /// Forgets the iterations (a new solve).
    pub fn clear_progress(&mut self) {
        self.progress.clear();
        self.runs.clear();
    }

    /// The run holding iteration index `i` (1-based number, the run).
    pub fn run_of(&self, i: usize) -> Option<(usize, Run)> {
        self.runs
            .iter()
            .enumerate()
            .find(|(_, r)| (r.first..r.end).contains(&i))
            .map(|(k, r)| (k + 1, *r))
    }

    /// Recomputes the iteration plot for the run holding iteration index `selected`
    /// (`None`: the newest); cheap (one run), called on every change of the iterations.
    pub fn prepare_progress(&mut self, selected: Option<usize>) {
        let n = self.progress.len();
        let d = &mut self.derived;
        d.run_shown = if n == 0 {
            None
        } else {
            let i = selected.unwrap_or(n - 1).min(n - 1);
            self.runs
                .iter()
                .enumerate()
                .find(|(_, r)| (r.first..r.end).contains(&i))
                .map(|(k, r)| (k + 1, *r))
        };
        d.distance_series = match d.run_shown {
            Some((_, r)) => self.progress[r.first..r.end]
                .iter()
                .map(|p| (p.iteration as f64, p.distance_m))
                .collect(),
            None => Vec::new(),
        };
    }

    /// Recomputes the derived plot data of the solution and the throw; call when either
    /// changed.
    pub fn prepare(&mut self) {
        let keep = (
            std::mem::take(&mut self.derived.run_shown),
            std::mem::take(&mut self.derived.distance_series),
        );
        let mut d = PitcherDerived {
            run_shown: keep.0,
            distance_series: keep.1,
            ..Default::default()
        };
        if let Some(sol) = &self.solution {
            let tr = &sol.trajectory;
            d.tau = zip_t(&tr.t_s, &tr.tau);
            d.qm_dot = zip_t(&tr.t_s, &tr.qm_dot);
            d.power = zip_t(&tr.t_s, &tr.power);
            d.q1 = zip_t(&tr.t_s, &tr.q1);
            d.q2 = zip_t(&tr.t_s, &tr.q2);
            d.t_bounds = super::widgets::plot::bounds_of(tr.t_s.iter().copied(), 0.0);
            let (l1, l2) = self.link_lengths_m;
            let n = tr.t_s.len().min(tr.q1.len()).min(tr.q2.len());
            if n > 0 {
                for k in 0..SNAPSHOTS {
                    let i = ((n - 1) * k) / (SNAPSHOTS - 1);
                    let (q1, q2) = (tr.q1[i], tr.q2[i]);
                    // Forward kinematics of the paper's Sec. 2.2 (x_b, eq. 5).
                    let elbow = (l1 * q1.cos(), l1 * q1.sin());
                    let hand = (
                        elbow.0 + l2 * (q1 + q2).cos(),
                        elbow.1 + l2 * (q1 + q2).sin(),
                    );
                    d.snapshots.push([(0.0, 0.0), elbow, hand]);
                }
            }
            d.ball_path = tr
                .ball_x_m
                .iter()
                .zip(&tr.ball_y_m)
                .map(|(x, y)| (*x, *y))
                .collect();
            // Ballistic flight after release (no drag, paper eq. 4 and 7): from the release
            // point with the release speed and angle, the angle measured from the throwing
            // direction −x (`pitch::integrate::release_speed_angle`: atan2(ẏ, −ẋ)); the ground
            // is y = 0, the shoulder's height, as in eq. (4).
            if let Some(&(_, y_last)) = d.ball_path.last() {
                let x0 = sol.x_r_m;
                let y0 = y_last;
                let a = sol.release_angle_deg.to_radians();
                let (vx, vy) = (
                    -sol.release_speed_mps * a.cos(),
                    sol.release_speed_mps * a.sin(),
                );
                let t_flight = (vy + (vy * vy + 2.0 * G_MPS2 * y0.max(0.0)).sqrt()) / G_MPS2;
                if x0.is_finite() && y0.is_finite() && t_flight.is_finite() && t_flight > 0.0 {
                    d.release = Some((x0, y0));
                    for i in 0..=FLIGHT_POINTS {
                        let t = t_flight * i as f64 / FLIGHT_POINTS as f64;
                        d.flight
                            .push((x0 + vx * t, (y0 + vy * t - 0.5 * G_MPS2 * t * t).max(0.0)));
                    }
                    d.landing_x_m = d.flight.last().map(|p| p.0);
                }
            }
            let xs = d
                .snapshots
                .iter()
                .flat_map(|s| s.iter().map(|p| p.0))
                .chain(d.ball_path.iter().map(|p| p.0))
                .chain(d.flight.iter().map(|p| p.0))
                .chain(std::iter::once(0.0));
            d.scene_x = super::widgets::plot::bounds_of(xs, 0.05);
            let ys = d
                .snapshots
                .iter()
                .flat_map(|s| s.iter().map(|p| p.1))
                .chain(d.ball_path.iter().map(|p| p.1))
                .chain(d.flight.iter().map(|p| p.1))
                .chain(std::iter::once(0.0));
            d.scene_y = super::widgets::plot::bounds_of(ys, 0.08);
        }
        if self.solution.is_none() {
            // no time axis yet: the limits over a unit interval
            d.t_bounds = [0.0, 1.0];
        }
        if let Some(th) = &self.throw {
            let m = &th.measured;
            d.measured = Some(MeasuredSeries {
                tau: zip_t(&m.t_s, &m.tau),
                qm_dot: zip_t(&m.t_s, &m.qm_dot),
                power: zip_t(&m.t_s, &m.power),
                q1: zip_t(&m.t_s, &m.q1),
                q2: zip_t(&m.t_s, &m.q2),
            });
            // the plots cover the plan up to its release; the measured samples after it (the
            // profile's tail) are cut off at the larger of the two releases
            let end = th
                .release_time_s
                .unwrap_or(f64::NAN)
                .max(th.planned.t_r_s)
                .max(d.t_bounds[1]);
            if end.is_finite() && end > d.t_bounds[0] {
                d.t_bounds[1] = end;
            }
        }
        self.derived = d;
    }

    /// A solve runs: live, or at the review step shown (status `running`). The solution
    /// shown, if any, is the one from before it.
    pub fn solve_running(&self) -> bool {
        self.solving || self.status == "running"
    }

    /// Iterations of the current solve, over all its runs.
    pub fn iterations_total(&self) -> usize {
        self.progress.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_curve_and_markers() {
        let mut v = HitterView {
            range_length_m: 0.3,
            hits: vec![
                HitRow {
                    swing: 1,
                    x_m: 0.0,
                    cost: 1.0,
                    ..Default::default()
                },
                HitRow {
                    swing: 2,
                    x_m: 0.3,
                    cost: 2.0,
                    ..Default::default()
                },
            ],
            // (x - 0.1)^2 + 0.5 as a cubic with zero cubic term
            fit: Some(FitSummary {
                coefficients: [0.0, 1.0, -0.2, 0.51],
                x_min_m: 0.1,
                p_min_m: 0.6,
            }),
            next_x_m: Some(0.1),
            ..Default::default()
        };
        v.prepare(None);
        assert_eq!(v.derived.fit_curve.len(), FIT_SAMPLES);
        assert!((v.derived.fit_curve[40].0 - 0.1).abs() < 1e-12);
        assert!((v.derived.min_point[0].1 - 0.5).abs() < 1e-12);
        assert_eq!(v.derived.next_point, vec![(0.1, 0.5)]);
        assert_eq!(v.best().map(|h| h.swing), Some(1));
    }

    #[test]
    fn decimation_keeps_the_extremes() {
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|i| {
                (
                    i as f64,
                    if i == 7_777 {
                        5.0
                    } else {
                        (i as f64 * 0.01).sin()
                    },
                )
            })
            .collect();
        let d = decimate(pts.clone());
        assert!(d.len() <= MAX_POINTS);
        assert!(d.iter().any(|p| p == &(7_777.0, 5.0)), "the spike survives");
        let min = pts.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        assert_eq!(d.iter().map(|p| p.1).fold(f64::INFINITY, f64::min), min);
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0), "x stays increasing");
        let short = vec![(0.0, 1.0), (1.0, 2.0)];
        assert_eq!(decimate(short.clone()), short);
    }

    fn progress(iteration: usize, distance_m: f64) -> Progress {
        Progress {
            iteration,
            objective: -distance_m,
            distance_m,
            constraint_violation: 0.0,
            step_size: 1.0,
            forward_passes: 0,
            adjoint_passes: 0,
            mu: 0.1,
            kkt_error: 1.0,
            ..Default::default()
        }
    }

    #[test]
    fn iterations_split_into_runs() {
        let mut v = PitcherView::default();
        let a: Vec<Progress> = (1..=3).map(|i| progress(i, i as f64)).collect();
        let b: Vec<Progress> = (1..=2).map(|i| progress(i, 10.0 + i as f64)).collect();
        v.push_progress(&a);
        v.push_progress(&b[..1]);
        v.push_progress(&b[1..]);
        assert_eq!(
            v.runs,
            vec![Run { first: 0, end: 3 }, Run { first: 3, end: 5 }]
        );
        v.prepare_progress(None);
        assert_eq!(v.derived.run_shown.map(|r| r.0), Some(2));
        assert_eq!(v.derived.distance_series, vec![(1.0, 11.0), (2.0, 12.0)]);
        v.prepare_progress(Some(1));
        assert_eq!(v.derived.run_shown.map(|r| r.0), Some(1));
        assert_eq!(v.derived.distance_series.len(), 3);
        assert_eq!(v.iterations_total(), 5);
    }
}
