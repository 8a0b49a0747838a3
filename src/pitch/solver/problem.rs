//! The problem (33) as the interior-point method sees it: x = (τ_1..τ_N, x_r), the objective
//! J of (32), the nonlinear constraints c(x) ≤ 0 normalised to O(1) (Lᵖ mode: G of (31); exact
//! mode: (10)-(11) at every grid point; both: the rising condition of (27), the release above
//! the ground, no earlier crossing, and the segment bounds of a pinned release), their
//! gradients by the discrete adjoint (34)-(41), and the slacks of the linear constraints (26),
//! (45).

use crate::pitch::ocp::{EvalError, Gradient, Mode, Ocp, StructJac};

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
}

pub(super) fn lin_slacks(
    x: &[f64],
    lo: &[f64],
    hi: &[f64],
    tau0: f64,
    rate: f64,
) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = x.len() - 1;
    let slo = x.iter().zip(lo).map(|(a, b)| a - b).collect();
    let shi = x.iter().zip(hi).map(|(a, b)| b - a).collect();
    let d: Vec<f64> = (0..n)
        .map(|k| x[k] - if k > 0 { x[k - 1] } else { tau0 })
        .collect();
    let srlo = d.iter().map(|v| v + rate).collect();
    let srhi = d.iter().map(|v| rate - v).collect();
    (slo, shi, srlo, srhi)
}

pub(super) fn evaluate_point(ocp: &Ocp, x: &[f64], with_grad: bool) -> Result<Point, EvalError> {
    let ground = ocp.release_above_ground;
    let n = ocp.n;
    let tau = &x[..n];
    let x_r = x[n];
    let ev = ocp.evaluate(tau, x_r)?;
    let (c, jac, grad_f) = match ocp.mode {
        Mode::Lp => {
            let scales = ocp.lp_scales();
            let mut c: Vec<f64> = ev.g_raw.iter().zip(&scales).map(|(g, s)| g / s).collect();
            c.push(-ev.rise_m_per_s / RISE_SCALE_M_PER_S);
            if ground {
                c.push(-ev.release_height_m / HEIGHT_SCALE_M);
            }
            c.push(-ev.crossing_gap_m / GAP_SCALE_M);
            c.extend(segment_constraints(ocp, ev.beta));
            if with_grad {
                let grads = ocp.gradients(&ev, tau);
                let ng = scales.len();
                // grads: [J, G.., rise, height, crossing gap, β]
                let mut sc: Vec<(usize, f64)> = scales
                    .iter()
                    .enumerate()
                    .map(|(i, s)| (1 + i, 1.0 / s))
                    .collect();
                sc.push((ng + 1, -1.0 / RISE_SCALE_M_PER_S));
                if ground {
                    sc.push((ng + 2, -1.0 / HEIGHT_SCALE_M));
                }
                sc.push((ng + 3, -1.0 / GAP_SCALE_M));
                // β ≥ 0 and β ≤ 1 of a pinned segment (zero rows when free)
                let on = if ocp.pin_release.is_some() { 1.0 } else { 0.0 };
                sc.push((ng + 4, -on));
                sc.push((ng + 4, on));
                let rows: Vec<Vec<f64>> = sc
                    .iter()
                    .map(|&(i, s)| flat(&grads[i]).iter().map(|v| v * s).collect())
                    .collect();
                let entries = (0..rows.len()).map(|i| (i, 1.0, 0, 0.0)).collect();
                (c, StructJac { rows, entries }, flat(&grads[0]))
            } else {
                (c, StructJac::default(), Vec::new())
            }
        }
        Mode::Exact => {
            let mut pw = ocp.pointwise(&ev, tau, with_grad);
            let nrow0 = pw.jac.rows.len();
            pw.values.push(-ev.rise_m_per_s / RISE_SCALE_M_PER_S);
            pw.jac.entries.push((nrow0, 1.0, 0, 0.0));
            if ground {
                pw.values.push(-ev.release_height_m / HEIGHT_SCALE_M);
                pw.jac.entries.push((nrow0 + 1, 1.0, 0, 0.0));
            }
            let nrow_p = nrow0 + 1 + usize::from(ground);
            pw.values.push(-ev.crossing_gap_m / GAP_SCALE_M);
            pw.jac.entries.push((nrow_p, 1.0, 0, 0.0));
            let nrow_b = nrow_p + 1;
            let sb = segment_constraints(ocp, ev.beta);
            pw.values.extend(sb);
            let on = if ocp.pin_release.is_some() { 1.0 } else { 0.0 };
            pw.jac.entries.push((nrow_b, -on, 0, 0.0));
            pw.jac.entries.push((nrow_b, on, 0, 0.0));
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
    })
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
