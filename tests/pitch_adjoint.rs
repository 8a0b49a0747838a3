//! Discrete adjoint (34)-(41) against central finite differences along random directions, for J
//! and both G_i (and the spring-range G3, the rising condition, the release height and the
//! no-earlier-crossing gap), at the start (46), at a converged point, and with the release
//! pinned to a grid point (the solver's smooth subproblem).
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use swinglab::pitch::ocp::{Mode, Ocp, grad_eta_from_grad_tau, tau_from_eta};
use swinglab::pitch::solver::paper_start;
use swinglab::pitch::{PitcherProfile, SolveOptions, solve};

fn profile() -> PitcherProfile {
    PitcherProfile::load(&swinglab::profile::resolve("dlr-pitcher", "pitchers")).unwrap()
}

/// Directional derivatives of [J, G1, G2, G3] in η-space along `d_eta` (and x_r along `d_xr`):
/// adjoint vs fourth-order central differences with step h.
fn check(ocp: &Ocp, eta: &[f64], x_r: f64, rng: &mut ChaCha8Rng, h: f64) -> f64 {
    let tau = tau_from_eta(ocp.tau0, eta);
    let ev = ocp.evaluate(&tau, x_r).unwrap();
    let grads = ocp.gradients(&ev, &tau);
    let mut worst = 0.0f64;
    for _ in 0..4 {
        // random direction on the controls up to the release (later ones have zero gradient)
        let d_eta: Vec<f64> = (0..eta.len())
            .map(|k| {
                if k <= ev.j + 1 {
                    rng.random_range(-1.0..1.0)
                } else {
                    0.0
                }
            })
            .collect();
        let d_xr: f64 = rng.random_range(-0.1..0.1);
        let vals = |s: f64| {
            let e: Vec<f64> = eta.iter().zip(&d_eta).map(|(a, b)| a + s * b).collect();
            let t = tau_from_eta(ocp.tau0, &e);
            let ev = ocp.evaluate(&t, x_r + s * d_xr).unwrap();
            let mut v = vec![ev.objective];
            v.extend(ev.g_raw.iter());
            v.push(ev.rise_m_per_s);
            v.push(ev.release_height_m);
            v.push(ev.crossing_gap_m);
            v.push(ev.beta);
            (v, ev.j)
        };
        // fourth-order central stencil (truncation O(h⁴)), so h can be large enough that
        // rounding does not swamp small directional derivatives (G3 at the optimum: ~6e-6)
        let (vp, jp) = vals(h);
        let (vm, jm) = vals(-h);
        let (vp2, jp2) = vals(2.0 * h);
        let (vm2, jm2) = vals(-2.0 * h);
        assert!(
            jp == jm && jp2 == jm2 && jp == jp2,
            "release step changed inside the FD stencil; pick a smaller h"
        );
        for (i, g) in grads.iter().enumerate() {
            let ge = grad_eta_from_grad_tau(&g.tau);
            let ad: f64 = ge.iter().zip(&d_eta).map(|(a, b)| a * b).sum::<f64>() + g.x_r * d_xr;
            let fd = (8.0 * (vp[i] - vm[i]) - (vp2[i] - vm2[i])) / (12.0 * h);
            let rel = (ad - fd).abs() / ad.abs().max(fd.abs()).max(1e-12);
            worst = worst.max(rel);
            assert!(
                rel < 1e-6,
                "functional {i}: adjoint {ad:.12e} vs FD {fd:.12e} (rel {rel:.2e})"
            );
        }
    }
    worst
}

#[test]
fn adjoint_matches_central_differences_at_start() {
    let p = profile();
    let ocp = Ocp::new(&p, &p.limits, Mode::Lp);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let st = paper_start(&ocp, 1.0);
    // (not x_r > x_b(0) = 0.586 m: the start (46) holds τ0 for 10 steps, the ball rests, and
    // the crossing margins of those segments tie exactly, a kink of the sorted margins)
    for x_r in [st.x_r_m, 0.3, 0.5] {
        let w = check(&ocp, &st.eta, x_r, &mut rng, 1e-4);
        eprintln!("start (46), x_r = {x_r}: worst relative error {w:.2e}");
    }
}

#[test]
fn adjoint_matches_central_differences_at_optimum() {
    let p = profile();
    let ocp = Ocp::new(&p, &p.limits, Mode::Lp);
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let sol = solve(&p, &p.limits, None, SolveOptions::default(), &mut |_| {}).unwrap();
    // The optimum may sit on a kink of the discrete problem: the release exactly on a grid
    // point (β = 0, see `solver.rs`), where J is continuous but only one-sided derivatives
    // exist, so any central-difference stencil straddles the kink. Check at the optimum if
    // β ∈ [0.05, 0.95], else on the smooth piece next to it: the same torques with the release
    // line moved to β = 0.05 (0.95), i.e. by 5 % of one step's ball travel (≲ 1.5 mm).
    let tau = tau_from_eta(ocp.tau0, &sol.controls.eta);
    let ev = ocp.evaluate(&tau, sol.controls.x_r_m).unwrap();
    let dx = ev.fwd.release.as_ref().unwrap().dx_m;
    let target = ev.beta.clamp(0.05, 0.95);
    let x_r = sol.controls.x_r_m + (target - ev.beta) * dx;
    assert!((x_r - sol.controls.x_r_m).abs() <= 0.05 * dx.abs() + 1e-12);
    let w = check(&ocp, &sol.controls.eta, x_r, &mut rng, 2e-5);
    eprintln!(
        "converged point (D = {:.2} m): worst relative error {w:.2e}",
        sol.distance_m
    );
}

#[test]
fn adjoint_matches_central_differences_with_the_release_pinned() {
    let p = profile();
    let free = Ocp::new(&p, &p.limits, Mode::Lp);
    let mut ocp = free.clone();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let sol = solve(&p, &p.limits, None, SolveOptions::default(), &mut |_| {}).unwrap();
    let tau = tau_from_eta(ocp.tau0, &sol.controls.eta);
    // the ball's path on the grid, from the free problem at the optimum (Θ_0..Θ_{j+2})
    let fe = free.evaluate(&tau, sol.controls.x_r_m).unwrap();
    let m0 = fe.j;
    let path = fe.fwd.states;
    for m in [m0 - 1, m0, m0 + 1] {
        ocp.pin_release = Some(m);
        let x = |k: usize| p_model_x(&ocp, &path[k]);
        let (xm, xm1) = (x(m), x(m + 1));
        // inside the segment, and beyond it (the pinned interpolation (28) extends smoothly)
        for beta in [0.3, 1.2] {
            let x_r = xm + beta * (xm1 - xm);
            let ev = ocp.evaluate(&tau, x_r).unwrap();
            assert_eq!(ev.j, m);
            assert!((ev.beta - beta).abs() < 1e-9);
            let w = check(&ocp, &sol.controls.eta, x_r, &mut rng, 1e-5);
            eprintln!("pinned to segment {m}, β = {beta}: worst relative error {w:.2e}");
            if beta < 1.0 {
                // inside its segment the pinned problem is the free one
                let f = free.evaluate(&tau, x_r).unwrap();
                assert_eq!((f.j, f.beta), (ev.j, ev.beta));
                assert_eq!(f.objective, ev.objective);
                assert_eq!(f.g_raw, ev.g_raw);
            }
        }
    }
}

fn p_model_x(ocp: &Ocp, st: &[f64; 6]) -> f64 {
    ocp.model.ball_position(st).0
}

#[test]
fn pointwise_jacobian_matches_central_differences() {
    let p = profile();
    let ocp = Ocp::new(&p, &p.limits, Mode::Exact);
    let st = paper_start(&ocp, 1.0);
    let tau = tau_from_eta(ocp.tau0, &st.eta);
    let ev = ocp.evaluate(&tau, st.x_r_m).unwrap();
    let pw = ocp.pointwise(&ev, &tau, true);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let n = tau.len();
    let mut d: Vec<f64> = (0..=n).map(|_| rng.random_range(-1.0..1.0)).collect();
    d[n] *= 0.01;
    let jd = pw.jac.mul(&d);
    let h = 1e-5;
    let at = |s: f64| {
        let t: Vec<f64> = tau.iter().zip(&d).map(|(a, b)| a + s * b).collect();
        let ev = ocp.evaluate(&t, st.x_r_m + s * d[n]).unwrap();
        ocp.pointwise(&ev, &t, false).values
    };
    let (vp, vm) = (at(h), at(-h));
    let scale = jd.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    for i in 0..jd.len() {
        let fd = (vp[i] - vm[i]) / (2.0 * h);
        assert!(
            (fd - jd[i]).abs() < 1e-6 * scale,
            "{i} {:?}: {fd} vs {}",
            pw.labels[i],
            jd[i]
        );
    }
}
