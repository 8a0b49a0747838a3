//! The problem (33) as the interior-point method sees it: x = (τ_1..τ_N, x_r), the objective
//! J of (32), the nonlinear constraints c(x) ≤ 0 normalised to O(1) (Lᵖ mode: G of (31); exact
//! mode: (10)-(11) at every grid point; both: the rising condition of (27), the release above
//! the ground, no earlier crossing, and the segment bounds of a pinned release), their
//! gradients by the discrete adjoint (34)-(41), and the slacks of the linear constraints (26),
//! (45).
//!
//! The release index j is an integer hidden in the smooth problem (ERRATA 9). With the
//! interpolation (28) J and the Lᵖ norms (29) are continuous when j moves by one (the partial
//! step becomes a full one), only their derivatives kink. Two edges of the domain are made
//! explicit constraints so the method sees them instead of stepping off a cliff:
//! - the rising condition of (27), interpolated to the release,
//!   ρ = (1 − β)(y_{j+1} − y_j) + β(y_{j+2} − y_{j+1}) ≥ 0 (continuous in j; without it the
//!   release slides to the apex of the swing and the next admissible crossing is a revolution
//!   later);
//! - the release above the ground, y_b(t_r) ≥ 0 (`release_above_ground`, on by default; Fig. 3
//!   puts the ground at y = 0 and (4) assumes the ball comes down to it);
//! - no earlier crossing (the first-crossing rule over the whole horizon, ERRATA 9): a smoothed
//!   min over the segments before the release of how far each is from counting as a crossing
//!   by (27), with a 1 mm safety margin ([`Eval::crossing_gap_m`](super::ocp::Eval)). Without
//!   it the iterates ended exactly on that edge (e.g. the ball's x turning back just short of
//!   x_r, rising, in the backswing) where every step releases earlier and the line search
//!   fails; without the margin they found throws the grid calls clear but a finer integration
//!   of the same torques releases early (Table 2 row 6: 27.1 m by Heun, −0.2 m by RK4 at Δt/8).

use crate::pitch::ocp::{Eval, EvalError, Gradient, Mode, Ocp, Pointwise, StructJac};

// ---------------------------------------------------------------------------------------------

/// One evaluated iterate.
#[derive(Clone)]
pub(super) struct Point {
    pub(super) x: Vec<f64>,
    pub(super) f: f64,
    /// Normalised nonlinear constraints, c ≤ 0 feasible.
    pub(super) c: Vec<f64>,
    pub(super) grad_f: Vec<f64>,
    pub(super) jac: StructJac,
    pub(super) release: (usize, f64, f64),
    /// A point evaluated without gradients keeps its evaluation, so that [`with_gradients`]
    /// adds them without a second forward pass.
    pub(super) eval: Option<Box<Eval>>,
}

/// The linear constraints (26) and (45) as one family of slacks s(x) = A x − b > 0 with duals
/// z > 0, stored in one vector in this order (N torques, n1 = N + 1 variables):
/// - `[0, n1)`: the lower box τ_k + τ̄ (8) and x_r + (l1 + l2) (45);
/// - `[n1, 2 n1)`: the upper box τ̄ − τ_k and (l1 + l2) − x_r;
/// - `[2 n1, 2 n1 + N)`: the lower rate bound η_k + Δt C_τ (26), η_k = τ_k − τ_{k−1}
///   (τ_{−1} = τ0, eq. 25);
/// - `[2 n1 + N, 2 n1 + 2N)`: the upper rate bound Δt C_τ − η_k.
///
/// ∇s is a box plus the bidiagonal difference operator, so the barrier Hessian Aᵀ Σ A is
/// tridiagonal (see `kkt.rs`), and every operation on the family is one loop.
#[derive(Clone, Debug)]
pub(super) struct LinearBounds {
    pub(super) lo: Vec<f64>,
    pub(super) hi: Vec<f64>,
    pub(super) tau0: f64,
    /// Δt C_τ, the largest torque increment (26).
    pub(super) rate: f64,
}

impl LinearBounds {
    pub(super) fn new(ocp: &Ocp) -> Self {
        let n = ocp.n;
        let lim = &ocp.limits;
        let mut lo = vec![-lim.tau_max_nm; n + 1];
        let mut hi = vec![lim.tau_max_nm; n + 1];
        lo[n] = -ocp.x_r_max;
        hi[n] = ocp.x_r_max;
        Self {
            lo,
            hi,
            tau0: ocp.tau0,
            rate: lim.tau_rate_max_nm_per_s * ocp.dt,
        }
    }

    /// Number of torques N.
    fn n(&self) -> usize {
        self.lo.len() - 1
    }

    /// Number of linear constraints, 4N + 2.
    pub(super) fn len(&self) -> usize {
        4 * self.n() + 2
    }

    /// The slacks s(x), in the order of the type's docs.
    pub(super) fn slacks(&self, x: &[f64]) -> Vec<f64> {
        let n = self.n();
        let mut s = Vec::with_capacity(4 * n + 2);
        s.extend(x.iter().zip(&self.lo).map(|(a, b)| a - b));
        s.extend(x.iter().zip(&self.hi).map(|(a, b)| b - a));
        let eta = |k: usize| x[k] - if k > 0 { x[k - 1] } else { self.tau0 };
        s.extend((0..n).map(|k| eta(k) + self.rate));
        s.extend((0..n).map(|k| self.rate - eta(k)));
        s
    }

    /// The change of the slacks along dx: A dx.
    pub(super) fn apply(&self, dx: &[f64]) -> Vec<f64> {
        let n = self.n();
        let mut ds = Vec::with_capacity(4 * n + 2);
        ds.extend_from_slice(&dx[..=n]);
        ds.extend(dx[..=n].iter().map(|d| -d));
        let dd = |k: usize| dx[k] - if k > 0 { dx[k - 1] } else { 0.0 };
        ds.extend((0..n).map(dd));
        ds.extend((0..n).map(|k| -dd(k)));
        ds
    }

    /// g −= Aᵀ w: a weight per constraint (a dual z, or μ/s for the barrier gradient).
    pub(super) fn sub_transpose(&self, w: &[f64], g: &mut [f64]) {
        let n = self.n();
        let n1 = n + 1;
        for i in 0..n1 {
            g[i] -= w[i] - w[n1 + i];
        }
        for k in 0..n {
            let d = w[2 * n1 + k] - w[2 * n1 + n + k];
            g[k] -= d;
            if k > 0 {
                g[k - 1] += d;
            }
        }
    }

    /// The barrier weights Σ = z/s of the family folded onto the variables: the diagonal of the
    /// box part (n1 values) and the weight of each rate bound (N values), the two pieces of the
    /// tridiagonal Aᵀ Σ A.
    pub(super) fn sigma(&self, z: &[f64], s: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let n = self.n();
        let n1 = n + 1;
        let sig_box = (0..n1)
            .map(|i| z[i] / s[i] + z[n1 + i] / s[n1 + i])
            .collect();
        let r = 2 * n1;
        let sig_rate = (0..n)
            .map(|k| z[r + k] / s[r + k] + z[r + n + k] / s[r + n + k])
            .collect();
        (sig_box, sig_rate)
    }
}

/// The point x evaluated: J, c and, `with_grad`, their gradients.
pub(super) fn evaluate_point(ocp: &Ocp, x: &[f64], with_grad: bool) -> Result<Point, EvalError> {
    let n = ocp.n;
    let ev = if with_grad {
        ocp.evaluate(&x[..n], x[n])?
    } else {
        ocp.evaluate_values(&x[..n], x[n])?
    };
    point_from(ocp, x, ev, with_grad)
}

/// A point of `evaluate_point(ocp, x, false)` with its gradients: the same as
/// `evaluate_point(ocp, x, true)`, from the forward pass it keeps (the accepted line-search
/// trial: no second forward pass).
pub(super) fn with_gradients(ocp: &Ocp, pt: Point) -> Result<Point, EvalError> {
    let n = ocp.n;
    match pt.eval {
        Some(ev) => {
            let ev = ocp.with_seeds(*ev, &pt.x[..n], pt.x[n])?;
            point_from(ocp, &pt.x, ev, true)
        }
        None => evaluate_point(ocp, &pt.x, true),
    }
}

fn point_from(ocp: &Ocp, x: &[f64], ev: Eval, with_grad: bool) -> Result<Point, EvalError> {
    let ground = ocp.release_above_ground;
    let n = ocp.n;
    let tau = &x[..n];
    let (c, jac, grad_f) = match ocp.mode {
        Mode::Lp => {
            let scales = ocp.lp_scales();
            let mut c: Vec<f64> = ev.g_raw.iter().zip(&scales).map(|(g, s)| g / s).collect();
            c.extend(tail_values(ocp, &ev));
            if with_grad {
                let grads = ocp.gradients(&ev, tau);
                let rows: Vec<Vec<f64>> = lp_constraint_functionals(ocp)
                    .iter()
                    .map(|&(i, s)| flat(&grads[i]).iter().map(|v| v * s).collect())
                    .collect();
                let entries = (0..rows.len()).map(|i| (i, 1.0, 0, 0.0)).collect();
                (
                    c,
                    StructJac {
                        rows,
                        entries,
                        sens: None,
                    },
                    flat(&grads[0]),
                )
            } else {
                (c, StructJac::default(), Vec::new())
            }
        }
        Mode::Exact => {
            let mut pw = exact_constraints(ocp, &ev, tau, with_grad);
            let gf = if with_grad {
                let grads = ocp.gradients(&ev, tau);
                let nf = grads.len();
                // grads: [J, G.., rise, height, crossing gap, β]
                let i_rise = nf - 4;
                let rise = flat(&grads[i_rise]);
                pw.jac
                    .rows
                    .push(rise.iter().map(|v| -v / RISE_SCALE_M_PER_S).collect());
                if ground {
                    let h = flat(&grads[i_rise + 1]);
                    pw.jac
                        .rows
                        .push(h.iter().map(|v| -v / HEIGHT_SCALE_M).collect());
                }
                let gap = flat(&grads[i_rise + 2]);
                pw.jac
                    .rows
                    .push(gap.iter().map(|v| -v / GAP_SCALE_M).collect());
                pw.jac.rows.push(flat(&grads[nf - 1]));
                flat(&grads[0])
            } else {
                Vec::new()
            };
            (pw.values, pw.jac, gf)
        }
    };
    Ok(Point {
        x: x.to_vec(),
        f: ev.objective,
        c,
        grad_f,
        jac,
        release: (ev.j, ev.beta, ev.t_r),
        eval: (!with_grad).then(|| Box::new(ev)),
    })
}

/// Exact mode: the constraints c of [`Point::c`] (the pointwise ones of [`Ocp::pointwise`], then
/// the rise, (height), crossing gap and segment constraints) and their gradients' structure;
/// with `with_jac` the pointwise rows (the rows of the functionals are added by `point_from`).
fn exact_constraints(ocp: &Ocp, ev: &Eval, tau: &[f64], with_jac: bool) -> Pointwise {
    let ground = ocp.release_above_ground;
    let mut pw = ocp.pointwise(ev, tau, with_jac);
    pw.values.extend(tail_values(ocp, ev));
    // the rows of the rise, (height) and crossing gap, then β's row for both segment bounds
    let nrow0 = pw.jac.rows.len();
    let nrow_b = nrow0 + 2 + usize::from(ground);
    pw.jac
        .entries
        .extend((nrow0..nrow_b).map(|r| (r, 1.0, 0, 0.0)));
    let on = if ocp.pin_release.is_some() { 1.0 } else { 0.0 };
    pw.jac.entries.push((nrow_b, -on, 0, 0.0));
    pw.jac.entries.push((nrow_b, on, 0, 0.0));
    pw
}

/// The values of the constraints of [`tail_functionals`], normalised, c ≤ 0 feasible.
fn tail_values(ocp: &Ocp, ev: &Eval) -> Vec<f64> {
    let mut c = vec![-ev.rise_m_per_s / RISE_SCALE_M_PER_S];
    if ocp.release_above_ground {
        c.push(-ev.release_height_m / HEIGHT_SCALE_M);
    }
    c.push(-ev.crossing_gap_m / GAP_SCALE_M);
    c.extend(segment_constraints(ocp, ev.beta));
    c
}

/// Lᵖ mode: each nonlinear constraint c_i of [`Point::c`] as a multiple of one functional of
/// [`Ocp::gradients`] (`[J, G.., rise, height, crossing gap, β]`): (index, factor), in the
/// order of the constraints.
fn lp_constraint_functionals(ocp: &Ocp) -> Vec<(usize, f64)> {
    let scales = ocp.lp_scales();
    let mut sc: Vec<(usize, f64)> = scales
        .iter()
        .enumerate()
        .map(|(i, s)| (1 + i, 1.0 / s))
        .collect();
    sc.extend(tail_functionals(ocp));
    sc
}

/// Both modes: the constraints after the Lᵖ or pointwise ones — the rise, (the release
/// height), the crossing gap and the segment bounds β ≥ 0, β ≤ 1 — each as (index, factor) of
/// a functional of [`Ocp::gradients`], in the order of [`Point::c`].
fn tail_functionals(ocp: &Ocp) -> Vec<(usize, f64)> {
    let ng = ocp.num_lp();
    let mut sc = vec![(ng + 1, -1.0 / RISE_SCALE_M_PER_S)];
    if ocp.release_above_ground {
        sc.push((ng + 2, -1.0 / HEIGHT_SCALE_M));
    }
    sc.push((ng + 3, -1.0 / GAP_SCALE_M));
    // β ≥ 0 and β ≤ 1 of a pinned segment (zero rows when free)
    let on = if ocp.pin_release.is_some() { 1.0 } else { 0.0 };
    sc.push((ng + 4, -on));
    sc.push((ng + 4, on));
    sc
}

/// ∇_x (f + Σ_i z_i c_i)(x), the gradient of the Lagrangian's nonlinear part
/// ([`Optimizer::grad_lagrangian`](super::Optimizer) without the linear constraints) by one
/// adjoint sweep of the combined seed, and the release index j of x: Lᵖ mode
/// [`Ocp::gradient_of_sum`]; exact mode [`Ocp::pointwise_lagrangian_gradient`], the pointwise
/// constraints folded into the seed instead of the forward sensitivities of their Jacobian
/// (O(j²)). The same numbers as `grad_lagrangian(&evaluate_point(ocp, x, true)?, z)` up to
/// rounding, at a fraction of the cost: what a Hessian–vector product needs.
pub(super) fn lagrangian_gradient(
    ocp: &Ocp,
    x: &[f64],
    z: &[f64],
) -> Result<(Vec<f64>, usize), EvalError> {
    let n = ocp.n;
    let tau = &x[..n];
    let ev = ocp.evaluate(tau, x[n])?;
    // weights of the functionals [J, G.., rise, height, crossing gap, β]
    let mut w = vec![0.0; ocp.num_lp() + 5];
    w[0] = 1.0;
    let g = match ocp.mode {
        Mode::Lp => {
            for (&(f, s), zi) in lp_constraint_functionals(ocp).iter().zip(z) {
                w[f] += zi * s;
            }
            ocp.gradient_of_sum(&ev, tau, &w)
        }
        Mode::Exact => {
            // z: the pointwise constraints, then the tail (rise, (height), crossing gap,
            // β ≥ 0, β ≤ 1)
            let tail = tail_functionals(ocp);
            let (z_pw, z_tail) = z.split_at(z.len() - tail.len());
            for (&(f, s), zi) in tail.iter().zip(z_tail) {
                w[f] += zi * s;
            }
            let pw = ocp.pointwise(&ev, tau, false);
            ocp.pointwise_lagrangian_gradient(&ev, tau, &pw, z_pw, &w)
        }
    };
    Ok((flat(&g), ev.j))
}

/// The segment constraints −β ≤ 0, β − 1 ≤ 0 of a release pinned to one segment of (28)
/// ([`Ocp::pin_release`]); inactive constants (−1) when the release is free.
pub(super) fn segment_constraints(ocp: &Ocp, beta: f64) -> [f64; 2] {
    if ocp.pin_release.is_some() {
        [-beta, beta - 1.0]
    } else {
        [-1.0, -1.0]
    }
}

/// Normalisation of the rising condition (27): 1 m/s of vertical ball speed.
pub(super) const RISE_SCALE_M_PER_S: f64 = 1.0;
/// Normalisation of the release-height constraint: 1 m.
pub(super) const HEIGHT_SCALE_M: f64 = 1.0;
/// Normalisation of the no-earlier-crossing constraint: 1 m, as for the release height. (A
/// normalisation on the scale of the margins themselves, 1 mm or 1 cm, made the Newton system
/// badly scaled: Table 2 rows 7 and 9 stalled at the iteration cap.)
pub(super) const GAP_SCALE_M: f64 = 1.0;

pub(super) fn flat(g: &Gradient) -> Vec<f64> {
    let mut v = g.tau.clone();
    v.push(g.x_r);
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pitch::PitcherProfile;
    use crate::pitch::ocp::tau_from_eta;
    use crate::pitch::solver::paper_start;

    /// The Lagrangian's gradient by one sweep of the combined seed is ∇f + Jᵀ z of the full
    /// evaluation (to rounding), free and pinned release.
    #[test]
    fn lagrangian_gradient_by_combined_seed() {
        let p = PitcherProfile::load(&crate::profile::resolve("dlr-pitcher", "pitchers")).unwrap();
        let mut ocp = Ocp::new(&p, &p.limits, Mode::Lp);
        let st = paper_start(&ocp, 1.0);
        let mut x = tau_from_eta(ocp.tau0, &st.eta);
        x.push(st.x_r_m);
        let j = evaluate_point(&ocp, &x, false).unwrap().release.0;
        for pin in [None, Some(j)] {
            ocp.pin_release = pin;
            let pt = evaluate_point(&ocp, &x, true).unwrap();
            let z: Vec<f64> = (0..pt.c.len()).map(|i| 0.5 + 0.25 * i as f64).collect();
            let mut expect = pt.grad_f.clone();
            pt.jac.mul_t_add(&z, &mut expect);
            let (g, j1) = lagrangian_gradient(&ocp, &x, &z).unwrap();
            assert_eq!(j1, pt.release.0);
            let scale = expect.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            for (a, b) in g.iter().zip(&expect) {
                assert!((a - b).abs() <= 1e-12 * scale, "{a} vs {b}");
            }
        }
    }

    /// Exact mode: the Lagrangian's gradient by one sweep of the combined seed is ∇f + Jᵀ z
    /// with the Jacobian of the forward sensitivities (to rounding), free and pinned release,
    /// with the spring range and without, at a start whose release is late (most constraints
    /// on grid points before it) and one released early.
    #[test]
    fn exact_lagrangian_gradient_by_combined_seed() {
        let p = PitcherProfile::load(&crate::profile::resolve("dlr-pitcher", "pitchers")).unwrap();
        for range in [p.limits.spring_range_rad, None] {
            let mut lim = p.limits.clone();
            lim.spring_range_rad = range;
            let mut ocp = Ocp::new(&p, &lim, Mode::Exact);
            let st = paper_start(&ocp, 1.0);
            let mut releases = Vec::new();
            for dx_r in [0.0, -0.1, 0.1, 0.2] {
                let mut x = tau_from_eta(ocp.tau0, &st.eta);
                x.push(st.x_r_m + dx_r);
                ocp.pin_release = None;
                let Ok(pt) = evaluate_point(&ocp, &x, false) else {
                    continue; // no release on this line
                };
                let j = pt.release.0;
                releases.push(j);
                for pin in [None, Some(j)] {
                    ocp.pin_release = pin;
                    let pt = evaluate_point(&ocp, &x, true).unwrap();
                    // duals of every size, the tail (rise, height, gap, β) included
                    let z: Vec<f64> = (0..pt.c.len())
                        .map(|i| 0.5 + ((i * 37) % 11) as f64 * 0.3)
                        .collect();
                    let mut expect = pt.grad_f.clone();
                    pt.jac.mul_t_add(&z, &mut expect);
                    let (g, j1) = lagrangian_gradient(&ocp, &x, &z).unwrap();
                    assert_eq!(j1, pt.release.0);
                    let scale = expect.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                    let err = g
                        .iter()
                        .zip(&expect)
                        .fold(0.0f64, |a, (u, v)| a.max((u - v).abs()));
                    assert!(
                        err <= 1e-11 * scale,
                        "range {range:?} j {j} pin {pin:?}: error {err:e}, scale {scale:e}"
                    );
                }
            }
            releases.dedup();
            assert!(releases.len() >= 2, "releases tried: {releases:?}");
        }
    }
}
