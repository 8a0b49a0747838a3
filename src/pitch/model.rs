//! The two-link pitcher with a motor behind a cubic shoulder spring (Sec. 2.1, Appendix A).
//!
//! State θ = [qm, q1, q2, q̇m, q̇1, q̇2] (the paper's θ = [q, q̇] with q = [qm, q1, q2]).
//!
//! M, C, G and K are derived here from the Lagrangian (A.1), not copied from (A.4)-(A.8):
//! - kinetic energy: ½ I_m q̇m² + ½ (I1 + m1 lc1²) q̇1²
//!   plus ½ m2 |v_c2|² + ½ I2 (q̇1 + q̇2)² + ½ mb |v_b|², with the forearm COM at
//!   l1 e(q1) + lc2 e(q1 + q2) and the ball at l1 e(q1) + l2 e(q1 + q2); this gives (A.4) with
//!   p1 = I1 + m1 lc1² + (m2 + mb) l1², p2 = I2 + m2 lc2² + mb l2² (ERRATA 4: the printed
//!   m2 l2² is a parallel-axis slip; selectable for comparison), p3 = m2 l1 lc2 + mb l1 l2;
//! - gravity potential p4 sin q1 + p5 sin(q1 + q2) with p4 = (m1 lc1 + (m2 + mb) l1) g
//!   (ERRATA 2: the printed m2 g l2 breaks the equilibrium of (44)) and p5 = (m2 lc2 + mb l2) g;
//! - springs: ∫τ_s dδ (δ = qm − q1, eq. 42) and ½ k2 q2²;
//! - Coriolis/centrifugal C = p3 sin(q2) [[−q̇2, −(q̇1 + q̇2)], [q̇1, 0]] (ERRATA 3: sin, not cos).
//!
//! The state equation (1)-(2) then reads, with ERRATA 8 (sign of the spring term and the
//! velocity block [θ5; θ6]):
//! q̈m = (τ − τ_s)/I_m,  M [q̈1; q̈2] = −K − G − C [q̇1; q̇2],  K = [−τ_s; k2 q2].

#![allow(clippy::needless_range_loop)] // index loops mirror the equations

use super::profile::{ArmParams, ForearmInertiaTerm};

/// State dimension.
pub const NX: usize = 6;
/// A state vector.
pub type State = [f64; NX];
/// A 6×6 Jacobian, row-major: `jac[i][j] = ∂f_i/∂θ_j`.
pub type Jac = [[f64; NX]; NX];
/// sin q1, cos q1, sin q2, cos q2 of a state: the trigonometry of [`Model::rhs`] and
/// [`Model::rhs_jac`], computed once per state by the forward pass and reused by the adjoint.
pub type Trig = [f64; 4];

/// The [`Trig`] of a state.
#[inline]
pub fn trig(th: &State) -> Trig {
    let (s1, c1) = th[1].sin_cos();
    let (s2, c2) = th[2].sin_cos();
    [s1, c1, s2, c2]
}

/// Index of q̇m in the state (the paper's θ4).
pub const QM_DOT: usize = 3;

/// The lumped parameters p1..p5 (A.8, corrected) and everything else the right-hand side needs.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub p1: f64,
    pub p2: f64,
    pub p3: f64,
    pub p4: f64,
    pub p5: f64,
    pub motor_inertia: f64,
    pub k2: f64,
    pub spring: [f64; 4],
    pub spring_range_rad: f64,
    pub l1: f64,
    pub l2: f64,
    pub g: f64,
}

impl Model {
    /// Lumped parameters from Table 1 (derivation in the module docs).
    pub fn new(a: &ArmParams) -> Self {
        let mb = a.ball_mass_kg;
        let p2_parallel = match a.forearm_inertia_term {
            ForearmInertiaTerm::Com => a.m2_kg * a.lc2_m * a.lc2_m,
            ForearmInertiaTerm::Printed => a.m2_kg * a.l2_m * a.l2_m,
        };
        Self {
            p1: a.i1_kg_m2 + a.m1_kg * a.lc1_m.powi(2) + (a.m2_kg + mb) * a.l1_m.powi(2),
            p2: a.i2_kg_m2 + p2_parallel + mb * a.l2_m.powi(2),
            p3: a.m2_kg * a.l1_m * a.lc2_m + mb * a.l1_m * a.l2_m,
            p4: (a.m1_kg * a.lc1_m + (a.m2_kg + mb) * a.l1_m) * a.gravity_m_per_s2,
            p5: (a.m2_kg * a.lc2_m + mb * a.l2_m) * a.gravity_m_per_s2,
            motor_inertia: a.motor_inertia_kg_m2,
            k2: a.elbow_stiffness_nm_per_rad,
            spring: a.spring_coeffs,
            spring_range_rad: a.spring_fitted_range_rad,
            l1: a.l1_m,
            l2: a.l2_m,
            g: a.gravity_m_per_s2,
        }
    }

    /// Shoulder spring torque τ_s(δ), eq. (42), and its derivative dτ_s/dδ.
    #[inline]
    pub fn spring_torque(&self, delta: f64) -> (f64, f64) {
        let [a0, a1, a2, a3] = self.spring;
        let t = ((a3 * delta + a2) * delta + a1) * delta + a0;
        let dt = (3.0 * a3 * delta + 2.0 * a2) * delta + a1;
        (t, dt)
    }

    /// Potential energy of the shoulder spring, ∫₀^δ τ_s.
    pub fn spring_energy(&self, delta: f64) -> f64 {
        let [a0, a1, a2, a3] = self.spring;
        (((a3 / 4.0 * delta + a2 / 3.0) * delta + a1 / 2.0) * delta + a0) * delta
    }

    /// Inertia matrix M(q2) of (A.4) (with the corrected p2).
    pub fn mass_matrix(&self, q2: f64) -> [[f64; 2]; 2] {
        self.mass_matrix_cos(q2.cos())
    }

    /// [`Model::mass_matrix`] from cos q2.
    #[inline]
    fn mass_matrix_cos(&self, c2: f64) -> [[f64; 2]; 2] {
        let m12 = self.p2 + self.p3 * c2;
        [
            [self.p1 + self.p2 + 2.0 * self.p3 * c2, m12],
            [m12, self.p2],
        ]
    }

    /// Total energy: kinetic + gravity + both springs (conserved when τ = τ_s-free and unforced).
    /// With a motor torque τ the energy changes at the rate τ q̇m.
    pub fn energy(&self, th: &State) -> f64 {
        let m = self.mass_matrix(th[2]);
        let (w1, w2) = (th[4], th[5]);
        let kin = 0.5 * self.motor_inertia * th[3] * th[3]
            + 0.5 * (m[0][0] * w1 * w1 + 2.0 * m[0][1] * w1 * w2 + m[1][1] * w2 * w2);
        let grav = self.p4 * th[1].sin() + self.p5 * (th[1] + th[2]).sin();
        kin + grav + self.spring_energy(th[0] - th[1]) + 0.5 * self.k2 * th[2] * th[2]
    }

    /// Right-hand side f(θ, τ) of the state equation (1)-(2), with ERRATA 8.
    pub fn rhs(&self, th: &State, tau: f64) -> State {
        self.rhs_with(th, tau, &trig(th))
    }

    /// [`Model::rhs`] with the state's [`Trig`] given.
    #[inline]
    pub fn rhs_with(&self, th: &State, tau: f64, t: &Trig) -> State {
        let (acc, _) = self.accelerations(th, tau, false, t);
        [th[3], th[4], th[5], acc[0], acc[1], acc[2]]
    }

    /// ∂f/∂θ at (θ, τ). (∂f/∂τ is the constant e4/I_m, see [`Model::rhs_tau`].)
    pub fn rhs_jac(&self, th: &State, tau: f64) -> Jac {
        self.rhs_jac_with(th, tau, &trig(th))
    }

    /// [`Model::rhs_jac`] with the state's [`Trig`] given.
    #[inline]
    pub fn rhs_jac_with(&self, th: &State, tau: f64, t: &Trig) -> Jac {
        let (_, dacc) = self.accelerations(th, tau, true, t);
        let mut j = [[0.0; NX]; NX];
        j[0][3] = 1.0;
        j[1][4] = 1.0;
        j[2][5] = 1.0;
        j[3] = dacc[0];
        j[4] = dacc[1];
        j[5] = dacc[2];
        j
    }

    /// ∂f/∂τ: the torque acts on the motor only, eq. (A.3).
    pub fn rhs_tau(&self) -> State {
        [0.0, 0.0, 0.0, 1.0 / self.motor_inertia, 0.0, 0.0]
    }

    /// Accelerations [q̈m, q̈1, q̈2] and, if asked, their derivatives with respect to θ.
    // inlined into each caller, so that `want_jac` is a constant there
    #[inline(always)]
    fn accelerations(
        &self,
        th: &State,
        tau: f64,
        want_jac: bool,
        t: &Trig,
    ) -> ([f64; 3], [[f64; NX]; 3]) {
        let [qm, q1, q2, _, w1, w2] = *th;
        let (ts, dts) = self.spring_torque(qm - q1);
        let [s1, c1, s2, c2] = *t;
        // sin/cos of q1 + q2 by the addition theorems (two sin_cos per call instead of three)
        let s12 = s1 * c2 + c1 * s2;
        let c12 = c1 * c2 - s1 * s2;
        let p3 = self.p3;
        // motor: I_m q̈m + τ_s = τ (A.3)
        let am = (tau - ts) / self.motor_inertia;
        // G (A.6 with corrected p4), C q̇ (A.5 with sin q2, ERRATA 3), K (A.7)
        let g1 = self.p4 * c1 + self.p5 * c12;
        let g2 = self.p5 * c12;
        let cq1 = -p3 * s2 * (2.0 * w1 * w2 + w2 * w2);
        let cq2 = p3 * s2 * w1 * w1;
        // h = −K − G − C q̇ (ERRATA 8)
        let h1 = ts - g1 - cq1;
        let h2 = -self.k2 * q2 - g2 - cq2;
        let m = self.mass_matrix_cos(c2);
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        let inv = [
            [m[1][1] / det, -m[0][1] / det],
            [-m[1][0] / det, m[0][0] / det],
        ];
        let a1 = inv[0][0] * h1 + inv[0][1] * h2;
        let a2 = inv[1][0] * h1 + inv[1][1] * h2;
        let mut d = [[0.0; NX]; 3];
        if want_jac {
            d[0][0] = -dts / self.motor_inertia;
            d[0][1] = dts / self.motor_inertia;
            // ∂h/∂θ
            let mut dh1 = [0.0; NX];
            let mut dh2 = [0.0; NX];
            dh1[0] = dts;
            dh1[1] = -dts + self.p4 * s1 + self.p5 * s12;
            dh1[2] = self.p5 * s12 + p3 * c2 * (2.0 * w1 * w2 + w2 * w2);
            dh1[4] = p3 * s2 * 2.0 * w2;
            dh1[5] = p3 * s2 * (2.0 * w1 + 2.0 * w2);
            dh2[1] = self.p5 * s12;
            dh2[2] = -self.k2 + self.p5 * s12 - p3 * c2 * w1 * w1;
            dh2[4] = -2.0 * p3 * s2 * w1;
            // ∂M/∂q2 = −p3 sin q2 [[2, 1], [1, 0]]: subtract (∂M/∂q2) a from ∂h/∂q2
            let r1 = dh1[2] + p3 * s2 * (2.0 * a1 + a2);
            let r2 = dh2[2] + p3 * s2 * a1;
            dh1[2] = r1;
            dh2[2] = r2;
            for k in 0..NX {
                d[1][k] = inv[0][0] * dh1[k] + inv[0][1] * dh2[k];
                d[2][k] = inv[1][0] * dh1[k] + inv[1][1] * dh2[k];
            }
        }
        ([am, a1, a2], d)
    }

    /// Ball position (x, y) for joint angles q1, q2 (Sec. 2.2).
    pub fn ball_position(&self, th: &State) -> (f64, f64) {
        let (s1, c1) = th[1].sin_cos();
        self.ball_position_with(th, s1, c1)
    }

    /// [`Model::ball_position`] with sin q1, cos q1 given (e.g. from the state's [`Trig`]).
    pub fn ball_position_with(&self, th: &State, s1: f64, c1: f64) -> (f64, f64) {
        let (s12, c12) = (th[1] + th[2]).sin_cos();
        (self.l1 * c1 + self.l2 * c12, self.l1 * s1 + self.l2 * s12)
    }

    /// Ball velocity (ẋ, ẏ), eqs. (3) and (6).
    pub fn ball_velocity(&self, th: &State) -> (f64, f64) {
        let (s1, c1) = th[1].sin_cos();
        let (s12, c12) = (th[1] + th[2]).sin_cos();
        let w12 = th[4] + th[5];
        (
            -self.l1 * s1 * th[4] - self.l2 * s12 * w12,
            self.l1 * c1 * th[4] + self.l2 * c12 * w12,
        )
    }

    /// ∂x_b/∂θ (only q1, q2 enter).
    pub fn ball_x_grad(&self, th: &State) -> State {
        let s1 = th[1].sin();
        let s12 = (th[1] + th[2]).sin();
        [
            0.0,
            -self.l1 * s1 - self.l2 * s12,
            -self.l2 * s12,
            0.0,
            0.0,
            0.0,
        ]
    }

    /// The landing abscissa J of (7) for a release at line `x_r` with state `th`, and ∂J/∂θ,
    /// ∂J/∂x_r (= 1). `None` when the ball never comes down to y = 0 (ẏ² + 2 g y < 0).
    pub fn landing(&self, x_r: f64, th: &State) -> Option<(f64, State)> {
        let g = self.g;
        let (s1, c1) = th[1].sin_cos();
        let (s12, c12) = (th[1] + th[2]).sin_cos();
        let (w1, w2) = (th[4], th[5]);
        let w12 = w1 + w2;
        let y = self.l1 * s1 + self.l2 * s12; // eq. (5)
        let xd = -self.l1 * s1 * w1 - self.l2 * s12 * w12; // eq. (3)
        let yd = self.l1 * c1 * w1 + self.l2 * c12 * w12; // eq. (6)
        let disc = yd * yd + 2.0 * g * y;
        if disc.is_nan() || disc <= 0.0 {
            return None;
        }
        let r = disc.sqrt();
        let flight = (yd + r) / g; // eq. (4)
        let j = x_r + xd * flight; // eq. (7)
        // derivatives
        let dflight_dyd = (1.0 + yd / r) / g;
        let dflight_dy = 1.0 / r; // (g / r) / g
        let dj_dxd = flight;
        let dj_dyd = xd * dflight_dyd;
        let dj_dy = xd * dflight_dy;
        let mut grad = [0.0; NX];
        // y: ∂/∂q1 = l1 c1 + l2 c12, ∂/∂q2 = l2 c12
        // xd: ∂/∂q1 = −l1 c1 w1 − l2 c12 w12, ∂/∂q2 = −l2 c12 w12, ∂/∂w1 = −l1 s1 − l2 s12, ∂/∂w2 = −l2 s12
        // yd: ∂/∂q1 = −l1 s1 w1 − l2 s12 w12, ∂/∂q2 = −l2 s12 w12, ∂/∂w1 = l1 c1 + l2 c12, ∂/∂w2 = l2 c12
        grad[1] = dj_dy * (self.l1 * c1 + self.l2 * c12)
            + dj_dxd * (-self.l1 * c1 * w1 - self.l2 * c12 * w12)
            + dj_dyd * (-self.l1 * s1 * w1 - self.l2 * s12 * w12);
        grad[2] = dj_dy * self.l2 * c12
            + dj_dxd * (-self.l2 * c12 * w12)
            + dj_dyd * (-self.l2 * s12 * w12);
        grad[4] =
            dj_dxd * (-self.l1 * s1 - self.l2 * s12) + dj_dyd * (self.l1 * c1 + self.l2 * c12);
        grad[5] = dj_dxd * (-self.l2 * s12) + dj_dyd * (self.l2 * c12);
        Some((j, grad))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pitch::profile::PitcherProfile;

    fn model() -> Model {
        let p = PitcherProfile::load(&crate::profile::resolve("dlr-pitcher", "pitchers")).unwrap();
        Model::new(&p.arm)
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let m = model();
        let th = [0.9, 0.7, -0.4, 1.3, -2.1, 3.2];
        let j = m.rhs_jac(&th, 20.0);
        for c in 0..NX {
            let h = 1e-6;
            let mut a = th;
            let mut b = th;
            a[c] += h;
            b[c] -= h;
            let fa = m.rhs(&a, 20.0);
            let fb = m.rhs(&b, 20.0);
            for r in 0..NX {
                let fd = (fa[r] - fb[r]) / (2.0 * h);
                assert!(
                    (fd - j[r][c]).abs() < 1e-5 * (1.0 + fd.abs()),
                    "{r},{c}: {fd} vs {}",
                    j[r][c]
                );
            }
        }
    }

    #[test]
    fn landing_gradient_matches_fd() {
        let m = model();
        let th = [0.9, 0.8, 0.3, 1.3, 4.1, 6.2];
        let (_, g) = m.landing(0.5, &th).unwrap();
        for c in 0..NX {
            let h = 1e-6;
            let mut a = th;
            let mut b = th;
            a[c] += h;
            b[c] -= h;
            let fd = (m.landing(0.5, &a).unwrap().0 - m.landing(0.5, &b).unwrap().0) / (2.0 * h);
            assert!(
                (fd - g[c]).abs() < 1e-6 * (1.0 + fd.abs()),
                "{c}: {fd} vs {}",
                g[c]
            );
        }
    }
}
