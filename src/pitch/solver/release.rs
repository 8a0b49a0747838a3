//! The release segment: pinning the release to one segment of the interpolation (28) where the
//! iterates zig-zag across a grid point, returning to the free problem, pinning the neighbour,
//! and the one-sided gradient sample across a kink for the Clarke stationarity test.
//!
//! Segment pinning ([`Optimizer::try_pin`]): the free iterates zig-zag across such a kink (row
//! 1: D from 13.450 to 13.464 m over 300 iterations). When the release index changes back and
//! forth, the release is pinned to its current segment m: j = m whatever x_r, the interpolation
//! (28) extended beyond the segment, and 0 ≤ β ≤ 1 two ordinary constraints ([`Ocp::pin_release`](crate::pitch::ocp::Ocp::pin_release)).
//! That problem is smooth, and a vertex optimum is an active β bound. Once it is solved the
//! iterate returns to the free problem (snapped onto the grid point if a β bound is active) and
//! the Clarke test decides; if both one-sided x_r-slopes point the same way, the neighbouring
//! segment is pinned next ([`Optimizer::pin_neighbour`]). Row 1 went from 537 to 138
//! iterations; with the no-earlier-crossing constraint (problem.rs), every Table 2 row converges.

use super::SolverEvent;
use super::ipm::Optimizer;
use super::lbfgs::Lbfgs;
use super::problem::{Point, evaluate_point};
use crate::pitch::integrate::simulate_heun;

/// The other side's sample must be this close to the iterate (max-norm in Nm for τ, m for x_r).
pub(super) const KINK_RADIUS: f64 = 1e-6;
/// An iterate with β < KINK_BETA or β > 1 − KINK_BETA counts as sitting on the kink of the
/// grid point next to it (the release line is then within KINK_BETA·|Δx| ≲ 3e-6 m of it).
pub(super) const KINK_BETA: f64 = 1e-4;

/// Pinning the release to a segment (see [`Optimizer::try_pin`]): once μ ≤ `PIN_MU`, when the
/// release index changed at least twice over the last `PIN_WINDOW` iterates; at most
/// `MAX_PINS` segments per run.
pub(super) const PIN_MU: f64 = 1e-3;
pub(super) const MAX_PINS: usize = 12;
pub(super) const PIN_WINDOW: usize = 10;
/// A pinned solution with β within SNAP_BETA of 0 or 1 is on that grid point (see
/// [`Optimizer::unpin`]); 1e-3 of one step's ball travel is ≲ 25 µm of release line.
pub(super) const SNAP_BETA: f64 = 1e-3;

impl Optimizer {
    /// Pin the release to the iterate's segment once the barrier is small and the iterates
    /// zig-zag across a grid point (the release index j changed at least twice over the last
    /// `PIN_WINDOW` iterates).
    ///
    /// The optima of (33) often sit on a kink of the release interpolation (28): for fixed
    /// torques J is a smooth function of the release state along the polyline Θ_0, Θ_1, ...,
    /// so its maximum over t_r tends to a vertex. Across the kink the free problem's iterates
    /// zig-zag (row 1: D from 13.450 to 13.464 m over 300 iterations). Pinned to segment m
    /// ([`Ocp::pin_release`](crate::pitch::ocp::Ocp::pin_release): j = m, the interpolation extended, 0 ≤ β ≤ 1 as constraints) the
    /// problem is smooth and a vertex optimum is an active β bound; once it is solved,
    /// [`Optimizer::unpin`] returns to the free problem at the same point (snapped onto the
    /// grid point if a β bound is active) and the Clarke test decides. If it fails with both
    /// one-sided x_r-slopes agreeing, [`Optimizer::pin_neighbour`] pins the segment they point
    /// to; otherwise the free iteration continues (at most `MAX_PINS` segments per run).
    pub(super) fn try_pin(&mut self) {
        if self.ocp.pin_release.is_some() || self.mu > PIN_MU || self.pins_tried.len() >= MAX_PINS {
            return;
        }
        // zig-zag: the release index changed at least twice over the last PIN_WINDOW iterates
        let changes = self
            .j_history
            .iter()
            .zip(self.j_history.iter().skip(1))
            .filter(|(a, b)| a != b)
            .count();
        if changes < 2 {
            return;
        }
        let m = self.pt.release.0;
        if self.pins_tried.contains(&m) {
            return;
        }
        self.j_history.clear();
        self.pins_tried.push(m);
        self.ocp.pin_release = Some(m);
        self.forward_passes += 1;
        self.adjoint_passes += 1;
        match evaluate_point(&self.ocp, &self.pt.x, true) {
            Ok(p) if p.c.iter().all(|c| *c < 0.0) => {
                self.switch_problem(p, SolverEvent::Pinned { segment: m });
                self.other_side = None;
            }
            _ => self.ocp.pin_release = None,
        }
    }

    /// At a grid point v (free iterate with β = 0 on segment v, `other_side` on segment v − 1)
    /// that fails the Clarke test because both one-sided x_r-slopes of the Lagrangian have the
    /// same sign: pin the segment they point to (v − 1 if J improves with a larger x_r, an
    /// earlier release; v if with a smaller one), the release line moved 1 % into it. True if
    /// pinned.
    pub(super) fn pin_neighbour(&mut self) -> bool {
        let n = self.ocp.n;
        let Some(o) = &self.other_side else {
            return false;
        };
        let (v, beta, _) = self.pt.release;
        let g_here = self.grad_lagrangian(&self.pt, &self.z_n, true)[n];
        let g_other = self.grad_lagrangian(o, &self.z_n, true)[n];
        if beta != 0.0 || g_here * g_other <= 0.0 {
            return false;
        }
        let target = if g_here < 0.0 { v.wrapping_sub(1) } else { v };
        if target == usize::MAX || self.pins_tried.contains(&target) {
            return false;
        }
        // ball positions at the segment's ends
        self.forward_passes += 1;
        let steps = (target + 2).min(n);
        let fwd = simulate_heun(
            &self.ocp.model,
            &self.ocp.x0,
            &self.pt.x[..steps],
            self.ocp.dt,
            f64::NAN,
            true,
        );
        let (Some(a), Some(b)) = (fwd.states.get(target), fwd.states.get(target + 1)) else {
            return false;
        };
        let (xa, xb) = (
            self.ocp.model.ball_position(a).0,
            self.ocp.model.ball_position(b).0,
        );
        let into = if target < v { 0.99 } else { 0.01 };
        let mut x = self.pt.x.clone();
        x[n] = xa + into * (xb - xa);
        self.pins_tried.push(target);
        self.ocp.pin_release = Some(target);
        self.forward_passes += 1;
        self.adjoint_passes += 1;
        match evaluate_point(&self.ocp, &x, true) {
            Ok(p) if p.c.iter().all(|c| *c < 0.0) => {
                self.switch_problem(
                    p,
                    SolverEvent::PinnedNeighbour {
                        segment: target,
                        grid_point: v,
                    },
                );
                self.other_side = None;
                true
            }
            _ => {
                self.ocp.pin_release = None;
                false
            }
        }
    }

    /// Continue from `p`, evaluated in the problem just switched to (pinned or free): the two
    /// segment constraints' duals on the central path, a fresh quasi-Newton model (the
    /// Hessian is another one) and stall history.
    pub(super) fn switch_problem(&mut self, p: Point, event: SolverEvent) {
        self.pending_event = Some(event);
        let nc = p.c.len();
        for i in nc - 2..nc {
            self.z_n[i] = self.mu / -p.c[i];
        }
        self.pt = p;
        self.lbfgs = Lbfgs::new(self.opts.memory.max(1), self.lbfgs.sigma);
        self.history.clear();
    }

    /// Back from the pinned problem to the free one at the same point, with x_r snapped onto
    /// the grid point when a β bound is active (β within `SNAP_BETA` of 0 or 1). False if that
    /// point is not the same release in the free problem (the iterate stays pinned).
    pub(super) fn unpin(&mut self) -> bool {
        let Some(m) = self.ocp.pin_release.take() else {
            return false;
        };
        self.forward_passes += 1;
        self.adjoint_passes += 1;
        // the same point in the free problem (the same release for β ∈ [0, 1)); a segment
        // constraint that is active (β within SNAP_BETA of 0 or 1) is taken as sitting on the
        // grid point, the release line moved onto it exactly, so the Clarke test sees the kink
        let n = self.ocp.n;
        let mut x = self.pt.x.clone();
        let beta = self.pt.release.1;
        if !(SNAP_BETA..=1.0 - SNAP_BETA).contains(&beta) {
            let k = if beta < SNAP_BETA { m } else { m + 1 };
            let steps = (k + 1).min(n);
            self.forward_passes += 1;
            let fwd = simulate_heun(
                &self.ocp.model,
                &self.ocp.x0,
                &x[..steps],
                self.ocp.dt,
                f64::NAN,
                true,
            );
            if let Some(st) = fwd.states.get(k) {
                x[n] = self.ocp.model.ball_position(st).0;
            }
        }
        match evaluate_point(&self.ocp, &x, true) {
            Ok(p) if p.c.iter().all(|c| *c < 0.0) && (p.release.0 == m || p.release.0 == m + 1) => {
                self.switch_problem(
                    p,
                    SolverEvent::Unpinned {
                        segment: m,
                        stationarity: f64::NAN,
                        complementarity: f64::NAN,
                    },
                );
                self.other_side = self.kink_sample();
                true
            }
            _ => {
                self.ocp.pin_release = Some(m);
                false
            }
        }
    }

    /// At a kink (β within `KINK_BETA` of 0 or 1): the same torques with the release line moved
    /// just across the grid point, i.e. the one-sided gradient from the neighbouring segment.
    pub(super) fn kink_sample(&mut self) -> Option<Point> {
        if self.ocp.pin_release.is_some() {
            return None;
        }
        let (j, beta, _) = self.pt.release;
        let n = self.ocp.n;
        let side = if beta < KINK_BETA {
            j
        } else if beta > 1.0 - KINK_BETA {
            j + 1
        } else {
            return None;
        };
        // the ball's x at that grid point (the first-crossing rule is x_{k+1} < x_r ≤ x_k)
        let fwd = simulate_heun(
            &self.ocp.model,
            &self.ocp.x0,
            &self.pt.x[..n],
            self.ocp.dt,
            self.pt.x[n],
            true,
        );
        let xk = self.ocp.model.ball_position(fwd.states.get(side)?).0;
        let tiny = 1e-12 * (1.0 + xk.abs());
        let mut x = self.pt.x.clone();
        x[n] = if side == j { xk + tiny } else { xk - tiny };
        self.forward_passes += 2;
        self.adjoint_passes += 1;
        let p = evaluate_point(&self.ocp, &x, true).ok()?;
        (p.release.0.abs_diff(j) == 1).then_some(p)
    }
}
