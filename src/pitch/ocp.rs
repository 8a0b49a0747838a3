//! The discrete optimal control problem (33) and its gradients by the discrete adjoint
//! (34)-(41).
//!
//! Decision variables seen by the solver: `tau` (N torques, `tau[k]` held over [t_k, t_{k+1}),
//! i.e. the paper's τ_{k+1}) and the release line `x_r`. The paper's controls η are the torque
//! increments, τ = τ0 + A η (25); [`tau_from_eta`] / [`grad_eta_from_grad_tau`] convert. The
//! feasible set (26) in these variables is a box on τ plus bounds on consecutive differences, so
//! it is kept *exactly* by the interior-point method (see `solver/release.rs`).
//!
//! Nonlinear constraints:
//! - Lᵖ mode: G1, G2 of (31) with the trapezoid and partial last step (29), the time-scaled norm
//!   (13); plus, when the spring range is on, G3 = ‖qm − q1‖_{ℓᵖ} − range with the plain
//!   (not time-scaled) discrete p-norm Σ|δ_k|ᵖ: that norm is ≥ max|δ_k|, so G3 ≤ 0 *guarantees*
//!   the pointwise bound on the grid (it is conservative by at most (j+1)^{1/p}).
//! - exact mode: the pointwise (10)-(11) at every grid point up to the release (both one-sided
//!   limits of the power, since τ jumps at the grid points) and |qm − q1| ≤ range.

#![allow(clippy::needless_range_loop)] // index loops mirror the equations

use super::integrate::{Forward, Release, crosses, cut_at_crossing, first_crossing, simulate_heun};
use super::model::{Model, NX, QM_DOT, State};
use super::profile::{Limits, PitcherProfile};

/// Why a control has no value: the problem (33) is undefined there.
#[derive(Clone, Debug, PartialEq)]
pub enum EvalError {
    /// The ball never crosses x = x_r toward −x while rising within the horizon.
    NoRelease,
    /// Released below the ground with too little upward speed to reach y = 0 (eq. 4 undefined).
    NoLanding,
    /// The integration blew up (non-finite state).
    NonFinite,
    /// Release pinned to segment m (see [`Ocp::pin_release`]): the ball crosses the line
    /// before step m, so the first-crossing rule (27) would release it earlier.
    EarlierCrossing(usize),
}

impl std::fmt::Display for EvalError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EvalError::NoRelease => write!(f, "the ball never crosses the release line"),
            EvalError::NoLanding => write!(f, "the release state never reaches the ground"),
            EvalError::NonFinite => write!(f, "the simulation diverged"),
            EvalError::EarlierCrossing(k) => {
                write!(f, "the ball crosses the release line earlier (step {k})")
            }
        }
    }
}

/// τ = τ0 + A η (25).
pub fn tau_from_eta(tau0: f64, eta: &[f64]) -> Vec<f64> {
    let mut acc = tau0;
    eta.iter()
        .map(|e| {
            acc += e;
            acc
        })
        .collect()
}

/// η_k = τ_k − τ_{k−1}.
pub fn eta_from_tau(tau0: f64, tau: &[f64]) -> Vec<f64> {
    let mut prev = tau0;
    tau.iter()
        .map(|&t| {
            let e = t - prev;
            prev = t;
            e
        })
        .collect()
}

/// ∇_η = Aᵀ ∇_τ (chain rule through (25)): reverse cumulative sum.
pub fn grad_eta_from_grad_tau(g: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; g.len()];
    let mut acc = 0.0;
    for k in (0..g.len()).rev() {
        acc += g[k];
        out[k] = acc;
    }
    out
}

/// Sensitivities of one scalar functional F to the trajectory: ∂F/∂Θ_k, direct ∂F/∂τ_k, ∂F/∂x_r.
/// ∂F/∂Θ_k is stored from Θ_lo on (zero before: the release's functionals touch only Θ_j..,
/// the Lᵖ norms every Θ_k) and ∂F/∂τ is stored only for a functional that has it (empty:
/// zero), so a pass makes and sums only the entries that can be nonzero.
#[derive(Clone, Debug)]
struct Seed {
    lo: usize,
    /// ∂F/∂Θ_{lo + i}.
    dth: Vec<State>,
    dtau: Vec<f64>,
    dxr: f64,
}

impl Seed {
    /// Zero sensitivities to Θ_lo..Θ_{len−1}, and to τ_0..τ_{n_tau−1} (0: no direct terms).
    fn new(lo: usize, len: usize, n_tau: usize) -> Self {
        Self {
            lo,
            dth: vec![[0.0; NX]; len.saturating_sub(lo)],
            dtau: vec![0.0; n_tau],
            dxr: 0.0,
        }
    }

    /// ∂F/∂Θ_k to add to (k ≥ lo).
    fn th(&mut self, k: usize) -> &mut State {
        &mut self.dth[k - self.lo]
    }

    /// ∂F/∂Θ_k.
    fn at(&self, k: usize) -> State {
        if k < self.lo {
            [0.0; NX]
        } else {
            self.dth[k - self.lo]
        }
    }

    /// ∂F/∂τ over n torques.
    fn dtau_full(&self, n: usize) -> Vec<f64> {
        if self.dtau.is_empty() {
            vec![0.0; n]
        } else {
            self.dtau.clone()
        }
    }
}

/// Gradient of a scalar functional with respect to (τ, x_r).
#[derive(Clone, Debug, PartialEq)]
pub struct Gradient {
    pub tau: Vec<f64>,
    pub x_r: f64,
}

/// Which constraints the solver works with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// The paper's Lᵖ approximation (29)-(31).
    Lp,
    /// The original pointwise constraints (10)-(11) at every step.
    Exact,
}

/// The discrete problem for one profile and one set of limits.
#[derive(Clone, Debug)]
pub struct Ocp {
    pub model: Model,
    pub x0: State,
    pub tau0: f64,
    pub dt: f64,
    pub n: usize,
    pub p: f64,
    pub limits: Limits,
    pub mode: Mode,
    /// |x_r| ≤ l1 + l2 (45).
    pub x_r_max: f64,
    /// Add y_b(t_r) ≥ 0 to the constraints (see `SolveOptions::release_above_ground`).
    pub release_above_ground: bool,
    /// Factors (≤ 1) on Q_max and P_max inside the Lᵖ constraints (30), used to tighten the
    /// heuristic when a solution breaks the pointwise limits; 1 = the paper's (30).
    pub lp_tighten: [f64; 2],
    /// Release pinned to segment m: j = m whatever x_r, with β = (x_r − x_m)/(x_{m+1} − x_m)
    /// of (28) not confined to [0, 1) (the interpolation extends smoothly), and 0 ≤ β ≤ 1 left
    /// to the solver as two constraints ([`Eval::beta`]). The problem restricted to one segment
    /// of the interpolation (28) is smooth; across segments J only has one-sided derivatives
    /// (see `solver::Optimizer`). An earlier crossing is an [`EvalError::EarlierCrossing`].
    pub pin_release: Option<usize>,
}

/// Everything known about one control after a forward pass.
#[derive(Clone, Debug)]
pub struct Eval {
    pub fwd: Forward,
    pub j: usize,
    pub beta: f64,
    pub t_r: f64,
    pub theta_r: State,
    /// Landing abscissa J of (7) (negative: thrown toward −x); objective (32).
    pub objective: f64,
    /// The raw Lᵖ constraint values G1, G2 of (31) and, if on, G3 (spring range), in their units.
    pub g_raw: Vec<f64>,
    /// Interpolated (y_{j+1} − y_j)/Δt in m/s: the "rising" condition of (27) (≥ 0). The solver
    /// treats it as an explicit constraint so the method sees this edge of the domain.
    pub rise_m_per_s: f64,
    /// Release height y_b(t_r) (eq. 5).
    pub release_height_m: f64,
    /// How far the trajectory before the release is from crossing x = x_r by the rule (27):
    /// the smoothed min over segments k ≤ j − 2 of max(x_r − x_k − ε_x, x_{k+1} − x_r − ε_x,
    /// y_k − y_{k+1} − ε_y) (ε: [`CROSSING_MARGIN_X_M`], [`CROSSING_MARGIN_Y_M`]), in m; must
    /// be > 0; [`NO_PASSAGE_GAP_M`] when no segment comes within that of crossing.
    pub crossing_gap_m: f64,
    seeds: Vec<Seed>,
    /// The seeds are there (see [`Ocp::evaluate_values`]).
    has_seeds: bool,
}

impl Eval {
    pub fn distance_m(&self) -> f64 {
        -self.objective
    }
}

/// Cap of [`Eval::crossing_gap_m`] (and its value with no segment before the release): beyond
/// 0.1 m (≈ 40 steps of ball travel at 10 m/s) an earlier crossing is far from the iterate and
/// the constraint is left flat.
pub const NO_PASSAGE_GAP_M: f64 = 0.1;
/// Smoothing length of the min/max in the no-earlier-crossing margin (see `Ocp::evaluate`).
pub const CROSSING_SMOOTH_M: f64 = 1e-4;
/// Safety margins of the no-earlier-crossing constraint: the ball stays 1 mm clear of the
/// release line, or falls by 25 µm per step (0.01 m/s), wherever (27) would otherwise count
/// a crossing. Without them the optimiser finds throws that pass the line within a hair
/// before the release (e.g. the ball's x turning back just short of x_r while rising): the
/// Heun grid says "no crossing", a finer integration of the same torques releases there (Table
/// 2 row 6: 27.1 m by Heun, −0.2 m by RK4 at Δt/8). The margins are far above the Heun-vs-RK4
/// gap (≈ 1e-5 m in position) and make the reported release robust to the discretisation.
pub const CROSSING_MARGIN_X_M: f64 = 1e-3;
pub const CROSSING_MARGIN_Y_M: f64 = 2.5e-5;

/// xᵖ for 0 ≤ x ≤ 1 (a ratio |u_k|/max|u| of the Lᵖ norms): for a whole-number p (the
/// profiles' p = 100; `discretisation.p` is at most 1000) by repeated squaring (`powi`, ~10
/// multiplications, several times cheaper than `powf`'s exp-log — these are most of the cost of
/// evaluating the norms at every grid point of every pass), else `powf`. The two agree to a few
/// ulps.
fn pow_ratio(x: f64, p: f64) -> f64 {
    if p.fract() == 0.0 && p.abs() <= 1024.0 {
        x.powi(p as i32)
    } else {
        x.powf(p)
    }
}

/// The ratios |u_k|/m of `u` and of the release value `ur` (the last entry), the bases of the
/// Lᵖ norms' powers (taken once per norm: its powers and its terms share them).
fn ratios(u: &[f64], ur: f64, m: f64) -> Vec<f64> {
    u.iter()
        .chain(std::iter::once(&ur))
        .map(|v| v.abs() / m)
        .collect()
}

/// [`pow_ratio`] of every entry of `r`, side by side (see [`pow_ratios`]).
fn powers(r: &[f64], p: f64) -> Vec<f64> {
    let mut y = r.to_vec();
    pow_ratios(&mut y, p);
    y
}

/// [`pow_ratio`] of every entry, in place, side by side: for a whole-number p the squarings and
/// products of `powi` (compiler-rt's and libgcc's `__powidf2`: y = x if p is odd, else 1; then
/// for each further bit of p, x ← x·x and, if the bit is set, y ← y·x), in the same order, so
/// the same numbers bit for bit; one exponent for the whole slice, so the loops vectorise
/// (AVX2 where present) instead of calling `__powidf2` per point.
fn pow_ratios(xs: &mut [f64], p: f64) {
    if !(p.fract() == 0.0 && (0.0..=1024.0).contains(&p)) {
        for x in xs.iter_mut() {
            *x = pow_ratio(*x, p);
        }
        return;
    }
    let n = p as u32;
    let mut base = xs.to_vec();
    let base = base.as_mut_slice();
    crate::cpu::wide!(pow_ratios_body(xs: &mut [f64], base: &mut [f64], n: u32) -> ())
}

#[inline(always)]
fn pow_ratios_body(xs: &mut [f64], base: &mut [f64], mut n: u32) {
    if n.is_multiple_of(2) {
        xs.fill(1.0);
    }
    n >>= 1;
    while n > 0 {
        for b in base.iter_mut() {
            *b *= *b;
        }
        if !n.is_multiple_of(2) {
            for (y, b) in xs.iter_mut().zip(base.iter()) {
                *y *= *b;
            }
        }
        n >>= 1;
    }
}

/// Time-scaled discrete Lᵖ norm (29) of u_0..u_{j+1}, with the partial step to t_r; returns the
/// norm, ∂/∂u_k and ∂/∂β.
fn time_scaled_norm(u: &[f64], j: usize, beta: f64, dt: f64, p: f64) -> (f64, Vec<f64>, f64) {
    let ur = (1.0 - beta) * u[j] + beta * u[j + 1]; // u_r (ERRATA 7 weights)
    let t_r = (j as f64 + beta) * dt;
    let mut w = vec![0.0; j + 2];
    for k in 0..j {
        w[k] += 0.5 * dt;
        w[k + 1] += 0.5 * dt;
    }
    let wr = 0.5 * beta * dt;
    w[j] += wr;
    let m = u[..=j].iter().fold(ur.abs(), |acc, v| acc.max(v.abs()));
    let mut du = vec![0.0; j + 2];
    if m == 0.0 || t_r <= 0.0 {
        return (0.0, du, 0.0);
    }
    // |u/m|^(p−1) once per point; |u/m|^p = |u/m|^(p−1)·|u/m| (one pow per point, not two,
    // and the ratio itself taken once)
    let r = ratios(&u[..=j], ur, m);
    let mut pm1 = powers(&r, p - 1.0);
    let pm1_r = pm1.pop().expect("the release's ratio");
    let a = |k: usize| pm1[k] * r[k];
    let a_r = pm1_r * r[j + 1];
    let mut s = 0.0;
    for k in 0..=j {
        s += w[k] * a(k);
    }
    s += wr * a_r;
    let norm = m * (s / t_r).powf(1.0 / p);
    let c = norm / (m * s);
    for k in 0..=j {
        du[k] = c * w[k] * pm1[k] * u[k].signum();
    }
    let dur = c * wr * pm1_r * ur.signum();
    du[j] += dur * (1.0 - beta);
    du[j + 1] += dur * beta;
    let dbeta = norm / p * (0.5 * dt * (a(j) + a_r) / s - dt / t_r) + dur * (u[j + 1] - u[j]);
    (norm, du, dbeta)
}

/// Plain discrete p-norm (Σ_{k≤j} |u_k|ᵖ + β |u_r|ᵖ)^{1/p} ≥ max |u| on the grid; continuous when
/// j changes. Returns the norm, ∂/∂u_k and ∂/∂β (without `want_grad`: the norm, no ∂/∂u_k, 0).
fn sum_norm(u: &[f64], j: usize, beta: f64, p: f64, want_grad: bool) -> (f64, Vec<f64>, f64) {
    let ur = (1.0 - beta) * u[j] + beta * u[j + 1];
    let m = u[..=j].iter().fold(ur.abs(), |acc, v| acc.max(v.abs()));
    let mut du = vec![0.0; j + 2];
    if m == 0.0 {
        return (0.0, du, 0.0);
    }
    let r = ratios(&u[..=j], ur, m);
    let mut a = powers(&r, p);
    let a_r = a.pop().expect("the release's ratio");
    let s: f64 = a.iter().sum::<f64>() + beta * a_r;
    let norm = m * s.powf(1.0 / p);
    if !want_grad {
        return (norm, Vec::new(), 0.0);
    }
    let c = norm / (m * s);
    // |u/m|^(p−1) by its own powers, not |u/m|^p / |u/m|: the numbers the iteration's paths
    // were measured with (they move with rounding, see README "Known limits")
    let pm1 = powers(&r, p - 1.0);
    for k in 0..=j {
        du[k] = c * (pm1[k] * u[k].signum());
    }
    let dur = c * beta * (pm1[j + 1] * ur.signum());
    du[j] += dur * (1.0 - beta);
    du[j + 1] += dur * beta;
    let dbeta = norm / p * a_r / s + dur * (u[j + 1] - u[j]);
    (norm, du, dbeta)
}

/// The (p+1)^{-1/p} factor of (16).
pub fn lp_factor(p: f64) -> f64 {
    (1.0 / (p + 1.0)).powf(1.0 / p)
}

/// Structured Jacobian of many constraints: row c is α_c V[row_c] + β_c e_{idx_c}. A row V may
/// be shorter than n + 1 (causal sensitivity rows end at their support): missing entries are 0.
#[derive(Clone, Debug, Default)]
pub struct StructJac {
    /// Distinct dense gradient rows, each of length n + 1 (τ then x_r).
    pub rows: Vec<Vec<f64>>,
    /// Per constraint: (row, α, direct index, β).
    pub entries: Vec<(usize, f64, usize, f64)>,
    /// Exact mode: the step matrices the first rows (the sensitivity rows of
    /// [`Ocp::pointwise`]) were made of, so that products with them run along the trajectory
    /// (O(j)) instead of over the rows (O(j²)); the same numbers up to rounding.
    pub sens: Option<std::sync::Arc<Sensitivities>>,
}

/// The recursion behind exact mode's sensitivity rows: Θ_{k+1} = Φ_k Θ_k + c_k τ_k linearised
/// along the trajectory, k = 0..=j, and the release interpolation (28) on segment j.
#[derive(Debug)]
pub struct Sensitivities {
    /// Φ_k = ∂Θ_{k+1}/∂Θ_k and c_k = ∂Θ_{k+1}/∂τ_k, k = 0..=j.
    phi: Vec<[[f64; NX]; NX]>,
    col: Vec<State>,
    /// Θ_j, Θ_{j+1}, ∇x_ball at both, β and x_{j+1} − x_j of the release.
    th_j: State,
    th_j1: State,
    gx_j: State,
    gx_j1: State,
    beta: f64,
    dx_m: f64,
    /// Rows: q̇m at Θ_1..Θ_j and the release (nv = j + 1), then, with the spring range, the
    /// deflection θ_0 − θ_1 at the same points.
    with_deflection: bool,
}

impl Sensitivities {
    fn nv(&self) -> usize {
        self.phi.len()
    }

    /// The number of rows it stands for.
    fn rows(&self) -> usize {
        self.nv() * if self.with_deflection { 2 } else { 1 }
    }

    /// The rows times d: the tangent of the trajectory for the direction d (τ then x_r).
    fn mul(&self, d: &[f64]) -> Vec<f64> {
        let nv = self.nv();
        let j = nv - 1;
        let mut out = vec![0.0; self.rows()];
        let mut t = [0.0; NX];
        let mut t_j = t;
        for k in 0..=j {
            if k == j {
                t_j = t;
            }
            t = add_scaled(mat_vec(&self.phi[k], &t), &self.col[k], d[k]);
            if k < j {
                out[k] = t[QM_DOT];
                if self.with_deflection {
                    out[nv + k] = t[0] - t[1];
                }
            }
        }
        let n = d.len() - 1;
        let (b, dx) = (self.beta, self.dx_m);
        let dbeta =
            (b - 1.0) / dx * dot(&self.gx_j, &t_j) - b / dx * dot(&self.gx_j1, &t) + d[n] / dx;
        let mut tr = [0.0; NX];
        for i in 0..NX {
            tr[i] = (1.0 - b) * t_j[i] + b * t[i] + (self.th_j1[i] - self.th_j[i]) * dbeta;
        }
        out[j] = tr[QM_DOT];
        if self.with_deflection {
            out[nv + j] = tr[0] - tr[1];
        }
        out
    }

    /// out += Σ_r c_r row_r: the adjoint of [`Sensitivities::mul`].
    fn mul_t_add(&self, c: &[f64], out: &mut [f64]) {
        let nv = self.nv();
        let j = nv - 1;
        let n = out.len() - 1;
        let seed = |r: usize| {
            let mut s = [0.0; NX];
            s[QM_DOT] = c[r];
            if self.with_deflection {
                s[0] += c[nv + r];
                s[1] -= c[nv + r];
            }
            s
        };
        // the release: θ_r = (1 − β)Θ_j + βΘ_{j+1} + (Θ_{j+1} − Θ_j) δβ
        let wr = seed(j);
        let (b, dx) = (self.beta, self.dx_m);
        let mut db = 0.0;
        for i in 0..NX {
            db += wr[i] * (self.th_j1[i] - self.th_j[i]);
        }
        out[n] += db / dx;
        let mut lam = [0.0; NX];
        let mut at_j = [0.0; NX];
        for i in 0..NX {
            lam[i] = b * wr[i] - db * b / dx * self.gx_j1[i];
            at_j[i] = (1.0 - b) * wr[i] + db * (b - 1.0) / dx * self.gx_j[i];
        }
        for k in (0..=j).rev() {
            // λ_{k+1} is the adjoint of Θ_{k+1}: τ_k's share, then λ_k
            out[k] += dot(&self.col[k], &lam);
            lam = mat_t_vec(&self.phi[k], &lam);
            if k == j {
                lam = add_scaled(lam, &at_j, 1.0);
            }
            if k >= 1 {
                lam = add_scaled(lam, &seed(k - 1), 1.0);
            }
        }
    }
}

/// a + f b.
fn add_scaled(mut a: State, b: &State, f: f64) -> State {
    for i in 0..NX {
        a[i] += f * b[i];
    }
    a
}

/// Aᵀ v (the transpose of [`mat_vec`]).
fn mat_t_vec(a: &[[f64; NX]; NX], v: &State) -> State {
    let mut out = [0.0; NX];
    for r in 0..NX {
        for i in 0..NX {
            out[i] += a[r][i] * v[r];
        }
    }
    out
}

impl StructJac {
    /// Products with the distinct rows: by the recursion for the sensitivity rows, by dots for
    /// the rest.
    fn row_dots(&self, d: &[f64]) -> Vec<f64> {
        match &self.sens {
            Some(s) => {
                let mut vd = s.mul(d);
                vd.extend(dots(&self.rows[s.rows()..], d));
                vd
            }
            None => dots(&self.rows, d),
        }
    }

    /// J d.
    pub fn mul(&self, d: &[f64]) -> Vec<f64> {
        let vd = self.row_dots(d);
        self.entries
            .iter()
            .map(|&(r, a, i, b)| a * vd[r] + b * d[i])
            .collect()
    }
    /// Row `c` as a dense vector of length `n1`.
    pub fn row_dense(&self, c: usize, n1: usize) -> Vec<f64> {
        let (r, a, i, b) = self.entries[c];
        let mut v: Vec<f64> = self.rows[r].iter().map(|x| a * x).collect();
        v.resize(n1, 0.0);
        v[i] += b;
        v
    }

    /// Jᵀ v added into `out`.
    pub fn mul_t_add(&self, v: &[f64], out: &mut [f64]) {
        let mut coef = vec![0.0; self.rows.len()];
        for (&(r, a, i, b), &vc) in self.entries.iter().zip(v) {
            coef[r] += a * vc;
            out[i] += b * vc;
        }
        match &self.sens {
            Some(s) => {
                let m = s.rows();
                s.mul_t_add(&coef[..m], out);
                add_rows(out, &coef[m..], &self.rows[m..]);
            }
            None => add_rows(out, &coef, &self.rows),
        }
    }
}

/// out += Σ_r c_r row_r over the rows with c_r ≠ 0, in order (rows may be shorter than `out`).
fn add_rows(out: &mut [f64], coef: &[f64], rows: &[Vec<f64>]) {
    crate::cpu::wide!(add_rows_body(out: &mut [f64], coef: &[f64], rows: &[Vec<f64>]) -> ())
}

#[inline(always)]
fn add_rows_body(out: &mut [f64], coef: &[f64], rows: &[Vec<f64>]) {
    for (row, &c) in rows.iter().zip(coef) {
        if c != 0.0 {
            for (o, x) in out.iter_mut().zip(row) {
                *o += c * x;
            }
        }
    }
}

pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `dot(r, v)` for every row `r`, four sums side by side: each in the order of [`dot`] (from
/// −0, as `sum` does), so the same numbers, but four independent chains hide the latency of
/// one addition.
pub(crate) fn dots<R: AsRef<[f64]>>(rows: &[R], v: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(rows.len());
    let mut quads = rows.chunks_exact(4);
    for q in &mut quads {
        let len = q[0].as_ref().len().min(v.len());
        if q.iter().any(|r| r.as_ref().len().min(v.len()) != len) {
            out.extend(q.iter().map(|r| dot(r.as_ref(), v)));
            continue;
        }
        let (a, b, c, d) = (
            &q[0].as_ref()[..len],
            &q[1].as_ref()[..len],
            &q[2].as_ref()[..len],
            &q[3].as_ref()[..len],
        );
        let v = &v[..len];
        let (mut s0, mut s1, mut s2, mut s3) = (-0.0, -0.0, -0.0, -0.0);
        for i in 0..len {
            s0 += a[i] * v[i];
            s1 += b[i] * v[i];
            s2 += c[i] * v[i];
            s3 += d[i] * v[i];
        }
        out.extend([s0, s1, s2, s3]);
    }
    out.extend(quads.remainder().iter().map(|r| dot(r.as_ref(), v)));
    out
}

/// Why a pass over `states` has no release: the ball never crosses the line, or the motion
/// blew up.
fn no_release_error(states: &[State]) -> EvalError {
    if states.iter().all(|s| s.iter().all(|v| v.is_finite())) {
        EvalError::NoRelease
    } else {
        EvalError::NonFinite
    }
}

/// Pointwise constraints of exact mode: values c_i (dimensionless, ≤ 0 feasible) and Jacobian.
#[derive(Clone, Debug)]
pub struct Pointwise {
    pub values: Vec<f64>,
    pub jac: StructJac,
    /// What each constraint is: (kind, grid index).
    pub labels: Vec<(&'static str, usize)>,
}

impl Ocp {
    pub fn new(profile: &PitcherProfile, limits: &Limits, mode: Mode) -> Self {
        let model = Model::new(&profile.arm);
        let i = &profile.initial;
        Self {
            x_r_max: model.l1 + model.l2,
            model,
            x0: [i.qm_rad, i.q1_rad, i.q2_rad, 0.0, 0.0, 0.0],
            tau0: i.tau0_nm,
            dt: profile.discretisation.dt_s,
            n: profile.discretisation.steps,
            p: profile.discretisation.p,
            limits: limits.clone(),
            mode,
            release_above_ground: true,
            lp_tighten: [1.0, 1.0],
            pin_release: None,
        }
    }

    /// Number of Lᵖ constraints (2 or 3).
    pub fn num_lp(&self) -> usize {
        2 + usize::from(self.limits.spring_range_rad.is_some())
    }

    /// Limits the raw G_i are measured against, for normalisation: G_i / scale_i.
    pub fn lp_scales(&self) -> Vec<f64> {
        let c = lp_factor(self.p);
        let mut v = vec![
            c * self.limits.qm_dot_max_rad_s,
            c * self.limits.power_max_w,
        ];
        if let Some(r) = self.limits.spring_range_rad {
            v.push(r);
        }
        v
    }

    /// Forward pass up to the release and the values of J and the Lᵖ constraints, with the
    /// seeds [`Ocp::gradients`] starts from.
    pub fn evaluate(&self, tau: &[f64], x_r: f64) -> Result<Eval, EvalError> {
        self.evaluate_from(self.forward(tau, x_r)?, tau, x_r, true)
    }

    /// [`Ocp::evaluate`] without the seeds (a line-search trial needs the values only): the
    /// same values; [`Ocp::with_seeds`] adds the seeds later without another forward pass.
    pub fn evaluate_values(&self, tau: &[f64], x_r: f64) -> Result<Eval, EvalError> {
        self.evaluate_from(self.forward(tau, x_r)?, tau, x_r, false)
    }

    /// An [`Eval`] of `evaluate_values(tau, x_r)` completed with its seeds: the same as
    /// `evaluate(tau, x_r)`, from the stored forward pass.
    pub fn with_seeds(&self, ev: Eval, tau: &[f64], x_r: f64) -> Result<Eval, EvalError> {
        if ev.has_seeds {
            return Ok(ev);
        }
        self.evaluate_from(ev.fwd, tau, x_r, true)
    }

    /// [`Ocp::evaluate_values`] for the release line `x_r` from `full`, the free pass of the
    /// same torques over the whole horizon (`simulate_heun(.., f64::NAN, false)`, see
    /// [`cut_at_release`]): the same values without integrating again. Free release only.
    pub fn evaluate_values_cut(
        &self,
        full: &Forward,
        tau: &[f64],
        x_r: f64,
    ) -> Result<Eval, EvalError> {
        assert!(
            self.pin_release.is_none(),
            "a pinned release has its own pass"
        );
        let Some(k) = first_crossing(&full.pos, x_r) else {
            // no crossing: the cut would be the whole pass, whose evaluation ends here (no
            // copy of it for the many lines of a search that the ball never crosses)
            return Err(no_release_error(&full.states));
        };
        self.evaluate_from(
            cut_at_crossing(full, Some(k), x_r, self.dt),
            tau,
            x_r,
            false,
        )
    }

    fn forward(&self, tau: &[f64], x_r: f64) -> Result<Forward, EvalError> {
        Ok(match self.pin_release {
            None => simulate_heun(&self.model, &self.x0, tau, self.dt, x_r, true),
            Some(m) => self.simulate_pinned(tau, m, x_r)?,
        })
    }

    /// The values (and, `want_seeds`, the adjoint seeds) of the forward pass `fwd`.
    fn evaluate_from(
        &self,
        fwd: Forward,
        tau: &[f64],
        x_r: f64,
        want_seeds: bool,
    ) -> Result<Eval, EvalError> {
        let Some(rel) = fwd.release.clone() else {
            return Err(no_release_error(&fwd.states));
        };
        if !rel.state.iter().all(|v| v.is_finite()) {
            return Err(EvalError::NonFinite);
        }
        let (j, beta) = (rel.j, rel.beta);
        let len = j + 2;
        let n = tau.len();
        let ns = fwd.states.len();
        let th = &fwd.states;
        // objective (32): J at the interpolated release state
        let Some((obj, dj)) = self.model.landing(x_r, &rel.state) else {
            return Err(EvalError::NoLanding);
        };
        let mut seeds = Vec::new();
        if want_seeds {
            let mut sj = Seed::new(j, ns, 0);
            sj.dxr += 1.0;
            self.add_release(&fwd, &mut sj, &dj, 0.0);
            seeds.push(sj);
        }
        let mut g_raw = Vec::new();
        let c = lp_factor(self.p);
        // G1: ‖θ4‖ (30a)
        let u: Vec<f64> = th[..len].iter().map(|s| s[QM_DOT]).collect();
        let (nrm, du, db) = time_scaled_norm(&u, j, beta, self.dt, self.p);
        g_raw.push(nrm - c * self.limits.qm_dot_max_rad_s * self.lp_tighten[0]);
        if want_seeds {
            let mut s1 = Seed::new(0, ns, 0);
            for k in 0..len {
                s1.th(k)[QM_DOT] += du[k];
            }
            self.add_release(&fwd, &mut s1, &[0.0; NX], db);
            seeds.push(s1);
        }
        // G2: ‖P‖ with P_k = τ_k Θ_{k,4} (paper's indexing: the torque held up to t_k) (30b)
        let tau_at = |k: usize| if k == 0 { self.tau0 } else { tau[k - 1] };
        let u: Vec<f64> = (0..len).map(|k| tau_at(k) * th[k][QM_DOT]).collect();
        let (nrm, du, db) = time_scaled_norm(&u, j, beta, self.dt, self.p);
        g_raw.push(nrm - c * self.limits.power_max_w * self.lp_tighten[1]);
        if want_seeds {
            let mut s2 = Seed::new(0, ns, n);
            for k in 0..len {
                s2.th(k)[QM_DOT] += du[k] * tau_at(k);
                if k > 0 {
                    s2.dtau[k - 1] += du[k] * th[k][QM_DOT];
                }
            }
            self.add_release(&fwd, &mut s2, &[0.0; NX], db);
            seeds.push(s2);
        }
        // G3: spring range (not in the paper), plain p-norm ≥ max
        if let Some(range) = self.limits.spring_range_rad {
            let u: Vec<f64> = th[..len].iter().map(|s| s[0] - s[1]).collect();
            let (nrm, du, db) = sum_norm(&u, j, beta, self.p, want_seeds);
            g_raw.push(nrm - range);
            if want_seeds {
                let mut s3 = Seed::new(0, ns, 0);
                for k in 0..len {
                    s3.th(k)[0] += du[k];
                    s3.th(k)[1] -= du[k];
                }
                self.add_release(&fwd, &mut s3, &[0.0; NX], db);
                seeds.push(s3);
            }
        }
        // The rising condition of (27), y_{j+1} − y_j ≥ 0, interpolated to the release:
        // ρ = (1 − β)(y_{j+1} − y_j) + β(y_{j+2} − y_{j+1}) ≥ 0. It is continuous when j changes
        // (at β → 1 it becomes the condition of the next segment), so the solver can treat it as
        // an explicit constraint and sees this edge of the domain.
        let y = |k: usize| fwd.pos[k.min(ns - 1)].1;
        let gy = |k: usize| {
            let s = &th[k.min(ns - 1)];
            self.height_gradient(s[1].cos(), (s[1] + s[2]).cos())
        };
        let has_next = ns > j + 2;
        let r0 = (y(j + 1) - y(j)) / self.dt;
        let r1 = if has_next {
            (y(j + 2) - y(j + 1)) / self.dt
        } else {
            r0
        };
        let rise = (1.0 - beta) * r0 + beta * r1;
        if want_seeds {
            let mut sr = Seed::new(j, ns, 0);
            let (g0, g1) = (gy(j), gy(j + 1));
            for i in 0..NX {
                sr.th(j + 1)[i] += (1.0 - beta) * g1[i] / self.dt;
                sr.th(j)[i] -= (1.0 - beta) * g0[i] / self.dt;
            }
            if has_next {
                let g2 = gy(j + 2);
                for i in 0..NX {
                    sr.th(j + 2)[i] += beta * g2[i] / self.dt;
                    sr.th(j + 1)[i] -= beta * g1[i] / self.dt;
                }
            } else {
                for i in 0..NX {
                    sr.th(j + 1)[i] += beta * g1[i] / self.dt;
                    sr.th(j)[i] -= beta * g0[i] / self.dt;
                }
            }
            self.add_release(&fwd, &mut sr, &[0.0; NX], r1 - r0);
            seeds.push(sr);
        }
        // release height y(θ_r) (eq. 5): the ground is y = 0 (Fig. 3); see `SolveOptions`
        let (s1, c1) = rel.state[1].sin_cos();
        let (s12, c12) = (rel.state[1] + rel.state[2]).sin_cos();
        let height = self.model.l1 * s1 + self.model.l2 * s12;
        if want_seeds {
            let mut sh = Seed::new(j, ns, 0);
            self.add_release(&fwd, &mut sh, &self.height_gradient(c1, c12), 0.0);
            seeds.push(sh);
        }
        // No earlier crossing (the first-crossing rule (27) over the whole horizon, ERRATA 9)
        // as an explicit constraint, so the method sees this edge of the domain instead of
        // stepping over it (J jumps there). Segment k crosses iff x_{k+1} < x_r ≤ x_k and
        // y_{k+1} ≥ y_k, so it stays clear iff its margin
        //   m_k = max(x_r − x_k − ε_x, x_{k+1} − x_r − ε_x, y_k − y_{k+1} − ε_y) > 0
        // (ε: safety margins, see CROSSING_MARGIN_X_M), for all k ≤ j − 2 (k = j − 1 belongs
        // to the release crossing itself: at β = 0 its margin is 0). The min and max are
        // smoothed (log-sum-exp at CROSSING_SMOOTH_M = 0.1 mm): a plain min over segments has
        // its maximum, where the barrier pushes the iterate, on ties between segments — kinks a
        // line search cannot pass, and exact ties while the ball rests at the start. The
        // smoothed min is below the true one (conservative) by at most 0.1 mm·ln(#segments
        // within a few 0.1 mm of it); the smoothed max is above by at most 0.1 mm·ln 3, far
        // inside the 1 mm margin.
        let xb = |k: usize| fwd.pos[k].0;
        let tsm = CROSSING_SMOOTH_M;
        // (segments ≥ NO_PASSAGE_GAP_M from crossing are left out: their weight in the
        // smoothed min is below e^-(NO_PASSAGE_GAP_M - min)/tsm, nil unless all are that far,
        // and then the constraint is flat anyway)
        let segs: Vec<(usize, [f64; 3], f64)> = (0..j.saturating_sub(1))
            .filter_map(|k| {
                let t = [
                    x_r - xb(k) - CROSSING_MARGIN_X_M,
                    xb(k + 1) - x_r - CROSSING_MARGIN_X_M,
                    y(k) - y(k + 1) - CROSSING_MARGIN_Y_M,
                ];
                let tmax = t.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                (tmax < NO_PASSAGE_GAP_M).then(|| {
                    let a = t.map(|v| (v - tmax) / tsm);
                    // one term at the max and the others below e^-40 ≈ 4e-18: the sum of the
                    // exponentials is 1 exactly (the small ones vanish in the rounding), its
                    // log 0, so the exponentials need not be taken (the same numbers)
                    let alone = a.iter().filter(|ai| **ai == 0.0).count() == 1
                        && a.iter().all(|ai| *ai == 0.0 || *ai < -40.0);
                    let ln_sum = if alone {
                        0.0
                    } else {
                        a.iter().map(|ai| ai.exp()).sum::<f64>().ln()
                    };
                    (k, t, tmax + tsm * ln_sum)
                })
            })
            .collect();
        let mut gap = NO_PASSAGE_GAP_M;
        // (the segments are in time order: the first is the earliest state the gap depends on)
        let sp_lo = segs.first().map_or(ns, |s| s.0);
        let mut sp = Seed::new(
            if want_seeds { sp_lo } else { 0 },
            if want_seeds { ns } else { 0 },
            0,
        );
        let mmin = segs.iter().map(|s| s.2).fold(f64::INFINITY, f64::min);
        if mmin < NO_PASSAGE_GAP_M {
            // (e^x is 0 for x < −746: those terms are not taken, the same sum)
            let weight = |m: f64| {
                let a = -(m - mmin) / tsm;
                if a < -746.0 { 0.0 } else { a.exp() }
            };
            let wsum: f64 = segs.iter().map(|s| weight(s.2)).sum();
            gap = mmin - tsm * wsum.ln();
            for &(k, ref t, m) in segs.iter().filter(|_| want_seeds) {
                // below e^-37 ≈ 8.5e-17 the weight is under the cut of 1e-16 (wsum ≥ 1)
                if -(m - mmin) / tsm < -37.0 {
                    continue;
                }
                let w = weight(m) / wsum; // ∂gap/∂m_k
                if w < 1e-16 {
                    continue;
                }
                let v: Vec<f64> = t.iter().map(|ti| w * ((ti - m) / tsm).exp()).collect();
                let (gk, gk1) = (
                    self.model.ball_x_grad(&th[k]),
                    self.model.ball_x_grad(&th[k + 1]),
                );
                let (yk, yk1) = (gy(k), gy(k + 1));
                for i in 0..NX {
                    sp.th(k)[i] += -v[0] * gk[i] + v[2] * yk[i];
                    sp.th(k + 1)[i] += v[1] * gk1[i] - v[2] * yk1[i];
                }
                sp.dxr += v[0] - v[1];
            }
        }
        if want_seeds {
            seeds.push(sp);
            // β itself (the segment constraints 0 ≤ β ≤ 1 of a pinned release)
            let mut sb = Seed::new(j, ns, 0);
            self.add_release(&fwd, &mut sb, &[0.0; NX], 1.0);
            seeds.push(sb);
        }
        Ok(Eval {
            has_seeds: want_seeds,
            crossing_gap_m: gap,
            release_height_m: height,
            rise_m_per_s: rise,
            j,
            beta,
            t_r: rel.t_r_s,
            theta_r: rel.state,
            objective: obj,
            g_raw,
            fwd,
            seeds,
        })
    }

    /// Forward pass with the release pinned to segment m (see [`Ocp::pin_release`]):
    /// Θ_0..Θ_{m+2}, released on segment m with the (extended) interpolation (28); no
    /// admissible crossing (27) of x = x_r may come earlier, and the ball must move toward −x.
    fn simulate_pinned(&self, tau: &[f64], m: usize, x_r: f64) -> Result<Forward, EvalError> {
        let steps = (m + 2).min(tau.len());
        if m + 1 > steps {
            return Err(EvalError::NoRelease);
        }
        let mut fwd = simulate_heun(
            &self.model,
            &self.x0,
            &tau[..steps],
            self.dt,
            f64::NAN,
            true,
        );
        let th = &fwd.states;
        if !th.iter().all(|s| s.iter().all(|v| v.is_finite())) {
            return Err(EvalError::NonFinite);
        }
        let pos = &fwd.pos;
        if let Some(k) = (0..m).find(|&k| crosses(x_r, pos[k], pos[k + 1])) {
            return Err(EvalError::EarlierCrossing(k));
        }
        let dx = pos[m + 1].0 - pos[m].0;
        if dx >= 0.0 {
            return Err(EvalError::NoRelease);
        }
        let beta = (x_r - pos[m].0) / dx; // eq. (28), extended
        let mut st = [0.0; NX];
        for i in 0..NX {
            st[i] = (1.0 - beta) * th[m][i] + beta * th[m + 1][i];
        }
        fwd.release = Some(Release {
            j: m,
            beta,
            t_r_s: (m as f64 + beta) * self.dt,
            state: st,
            dx_m: dx,
        });
        Ok(fwd)
    }

    /// ∂y/∂x of the hand's height y = l1 sin q1 + l2 sin(q1 + q2) (eq. 5), from cos q1 and
    /// cos(q1 + q2).
    fn height_gradient(&self, c1: f64, c12: f64) -> State {
        [
            0.0,
            self.model.l1 * c1 + self.model.l2 * c12,
            self.model.l2 * c12,
            0.0,
            0.0,
            0.0,
        ]
    }

    /// Chain rule through θ_r = (1 − β)Θ_j + βΘ_{j+1} and β = (x_r − x_j)/(x_{j+1} − x_j).
    fn add_release(&self, fwd: &Forward, seed: &mut Seed, dthr: &State, dbeta: f64) {
        let rel = fwd.release.as_ref().expect("release present");
        let (j, beta) = (rel.j, rel.beta);
        let a = fwd.states[j];
        let b = fwd.states[j + 1];
        let mut db = dbeta;
        for i in 0..NX {
            seed.th(j)[i] += (1.0 - beta) * dthr[i];
            seed.th(j + 1)[i] += beta * dthr[i];
            db += dthr[i] * (b[i] - a[i]);
        }
        let dx = rel.dx_m;
        let gj = self.model.ball_x_grad(&a);
        let gj1 = self.model.ball_x_grad(&b);
        // ∂β/∂x_j = (β − 1)/Δx, ∂β/∂x_{j+1} = −β/Δx, ∂β/∂x_r = 1/Δx
        for i in 0..NX {
            seed.th(j)[i] += db * (beta - 1.0) / dx * gj[i];
            seed.th(j + 1)[i] += db * (-beta / dx) * gj1[i];
        }
        seed.dxr += db / dx;
    }

    /// Discrete adjoint (36)-(37) backward in time for all functionals at once, then (39)-(40):
    /// gradients of [J, G1, G2, (G3), rise, release height, crossing gap, β] with respect to
    /// (τ, x_r). The functionals are independent lanes of one sweep ([`ADJOINT_LANES`] at a
    /// time, component-major so the compiler vectorises across them): the step Jacobians are
    /// built once per step for all of them, and each lane does exactly the arithmetic of a
    /// sweep of its own, in the same order (the same numbers).
    pub fn gradients(&self, ev: &Eval, tau: &[f64]) -> Vec<Gradient> {
        assert!(
            ev.has_seeds,
            "gradients of an Eval without seeds (see Ocp::with_seeds)"
        );
        ev.seeds
            .chunks(ADJOINT_LANES)
            .flat_map(|lanes| self.adjoint_sweep::<ADJOINT_LANES>(&ev.fwd, tau, lanes))
            .collect()
    }

    /// The gradient of Σ_f w_f F_f, F_f the functionals of [`Ocp::gradients`] in its order
    /// (`w` as long as that list): one adjoint sweep of the combined seed Σ_f w_f ∂F_f/∂Θ (the
    /// adjoint (36)-(37) and (39)-(40) are linear in the seed). A gradient of the Lagrangian,
    /// as a Hessian–vector product needs it, at the cost of one lane instead of
    /// [`ADJOINT_LANES`]; the same gradient as Σ_f w_f [`Ocp::gradients`]`[f]` up to rounding.
    pub fn gradient_of_sum(&self, ev: &Eval, tau: &[f64], w: &[f64]) -> Gradient {
        assert!(
            ev.has_seeds,
            "gradients of an Eval without seeds (see Ocp::with_seeds)"
        );
        assert_eq!(w.len(), ev.seeds.len(), "one weight per functional");
        // the combined seed of `combined_seed`, summed where the sweep reads it instead of
        // stored first: per entry 0 + Σ_f w_f ∂F_f in the order of the functionals, over those
        // with w_f ≠ 0 that store the entry (the same numbers)
        let active: Vec<(&Seed, f64)> = ev
            .seeds
            .iter()
            .zip(w)
            .filter(|(_, wf)| **wf != 0.0)
            .map(|(s, &wf)| (s, wf))
            .collect();
        let mut gt = vec![0.0; tau.len()];
        let mut dxr = 0.0;
        for &(s, wf) in &active {
            for (a, b) in gt.iter_mut().zip(&s.dtau) {
                *a += wf * b;
            }
            dxr += wf * s.dxr;
        }
        self.sweep::<1>(&ev.fwd, tau, vec![gt], &[dxr], |k, seed| {
            let mut d = [0.0; NX];
            for &(s, wf) in &active {
                if k >= s.lo {
                    let b = &s.dth[k - s.lo];
                    for i in 0..NX {
                        d[i] += wf * b[i];
                    }
                }
            }
            for i in 0..NX {
                seed[i][0] = d[i];
            }
        })
        .pop()
        .expect("one lane")
    }

    /// Exact mode: the gradient of Σ_i z_i c_i over the pointwise constraints of
    /// [`Ocp::pointwise`] (`z` in that order) plus Σ_f w_f F_f over the functionals of
    /// [`Ocp::gradients`], by one adjoint sweep of the combined seed. A pointwise constraint
    /// is α v + β τ_i with v the motor speed or spring deflection at a grid point (or at the
    /// release): its share of the seed is α z on that state's entry (through the release
    /// interpolation (28) for the release) and β z on τ_i directly. The Lagrangian's gradient
    /// for a Hessian–vector product without the forward sensitivities the Jacobian needs
    /// (O(j²)): the same as `Jᵀ z + Σ_f w_f ∇F_f` of [`Ocp::pointwise`] with its Jacobian, up
    /// to rounding.
    ///
    /// `pw` is [`Ocp::pointwise`] of `ev` (its first `z.len()` entries are used; the Jacobian's
    /// rows are not).
    pub fn pointwise_lagrangian_gradient(
        &self,
        ev: &Eval,
        tau: &[f64],
        pw: &Pointwise,
        z: &[f64],
        w: &[f64],
    ) -> Gradient {
        let mut sum = self.combined_seed(ev, tau, w);
        assert!(
            z.len() <= pw.jac.entries.len(),
            "one dual per pointwise constraint"
        );
        // rows 0..nv: q̇m at Θ_1..Θ_j, then at the release; rows nv..2nv: the spring
        // deflection θ_0 − θ_1 at the same points (see `pointwise`)
        let nv = ev.j + 1;
        let mut w_row = vec![0.0; 2 * nv];
        for (&(r, a, i, b), &zi) in pw.jac.entries.iter().zip(z) {
            w_row[r] += a * zi;
            sum.dtau[i] += b * zi;
        }
        let mut dthr = [0.0; NX];
        for r in 0..nv {
            let (wv, wd) = (w_row[r], w_row[nv + r]);
            let th = if r + 1 < nv { sum.th(r + 1) } else { &mut dthr };
            th[QM_DOT] += wv;
            th[0] += wd;
            th[1] -= wd;
        }
        self.add_release(&ev.fwd, &mut sum, &dthr, 0.0);
        self.adjoint_sweep::<1>(&ev.fwd, tau, std::slice::from_ref(&sum))
            .pop()
            .expect("one lane")
    }

    /// Σ_f w_f ∂F_f/∂Θ (and ∂/∂τ, ∂/∂x_r) of the functionals of [`Ocp::gradients`].
    fn combined_seed(&self, ev: &Eval, tau: &[f64], w: &[f64]) -> Seed {
        assert!(
            ev.has_seeds,
            "gradients of an Eval without seeds (see Ocp::with_seeds)"
        );
        assert_eq!(w.len(), ev.seeds.len(), "one weight per functional");
        let mut sum = Seed::new(0, ev.fwd.states.len(), tau.len());
        for (s, &wf) in ev.seeds.iter().zip(w).filter(|(_, wf)| **wf != 0.0) {
            // (entries a seed does not store are zeros: adding them changes no sum)
            for (a, b) in sum.dth[s.lo..].iter_mut().zip(&s.dth) {
                for i in 0..NX {
                    a[i] += wf * b[i];
                }
            }
            for (a, b) in sum.dtau.iter_mut().zip(&s.dtau) {
                *a += wf * b;
            }
            sum.dxr += wf * s.dxr;
        }
        sum
    }

    /// One backward sweep (36)-(37), (39)-(40) for up to `L` seeds side by side (lanes past
    /// `seeds.len()` stay zero).
    fn adjoint_sweep<const L: usize>(
        &self,
        fwd: &Forward,
        tau: &[f64],
        seeds: &[Seed],
    ) -> Vec<Gradient> {
        assert!(seeds.len() <= L);
        let gt: Vec<Vec<f64>> = seeds.iter().map(|s| s.dtau_full(tau.len())).collect();
        let dxr: Vec<f64> = seeds.iter().map(|s| s.dxr).collect();
        self.sweep::<L>(fwd, tau, gt, &dxr, |k, seed| {
            for (f, s) in seeds.iter().enumerate() {
                let d = s.at(k);
                for i in 0..NX {
                    seed[i][f] = d[i];
                }
            }
        })
    }

    /// The sweep of [`Ocp::adjoint_sweep`] for `gt.len()` ≤ `L` lanes: `gt` the direct ∂F/∂τ
    /// (the gradients are added to it), `dxr` the ∂F/∂x_r, and `seed_at(k, s)` writing
    /// ∂F/∂Θ_k of each lane into `s[i][f]` (zeros on entry).
    fn sweep<const L: usize>(
        &self,
        fwd: &Forward,
        tau: &[f64],
        mut gt: Vec<Vec<f64>>,
        dxr: &[f64],
        seed_at: impl Fn(usize, &mut [[f64; L]; NX]),
    ) -> Vec<Gradient> {
        assert!(gt.len() <= L && dxr.len() == gt.len());
        let last = fwd.states.len() - 1;
        let b = self.model.rhs_tau();
        let dt = self.dt;
        let half_dt = 0.5 * dt;
        let half_dt2 = 0.5 * dt * dt;
        // λ of the lanes, lam[i][f]
        let mut lam = [[0.0; L]; NX];
        seed_at(last, &mut lam);
        for k in (0..last).rev() {
            // the forward pass's trigonometry (bit-identical to recomputing it)
            let a1 = self
                .model
                .rhs_jac_with(&fwd.states[k], tau[k], &fwd.trig[k]);
            let a2 = self
                .model
                .rhs_jac_with(&fwd.tilde[k], tau[k], &fwd.trig_tilde[k]);
            // ∂Θ_{k+1}/∂τ_k = Δt b + Δt²/2 A2 b
            let mut dtau_col = [0.0; NX];
            for i in 0..NX {
                dtau_col[i] = dt * b[i] + 0.5 * dt * dt * a2[i][QM_DOT] * b[QM_DOT];
            }
            // eq. (39)/(40): −λᵀ ∂F/∂τ (the sum of `dot`, from −0)
            let mut g = [-0.0; L];
            for i in 0..NX {
                for f in 0..L {
                    g[f] += lam[i][f] * dtau_col[i];
                }
            }
            for (f, gf) in gt.iter_mut().enumerate() {
                gf[k] += g[f];
            }
            // λ_k = ∂F/∂Θ_k + (∂Θ_{k+1}/∂Θ_k)ᵀ λ_{k+1}   (eq. 37)
            let a2l = jac_t_lanes(&a2, &lam);
            // A1ᵀ (Δt/2 λ + Δt²/2 A2ᵀ λ)
            let mut sa = [[0.0; L]; NX];
            for i in 0..NX {
                for f in 0..L {
                    sa[i][f] = half_dt * lam[i][f] + half_dt2 * a2l[i][f];
                }
            }
            let a1s = jac_t_lanes(&a1, &sa);
            let mut seed = [[0.0; L]; NX];
            seed_at(k, &mut seed);
            for i in 0..NX {
                for f in 0..L {
                    lam[i][f] = seed[i][f] + lam[i][f] + a1s[i][f] + half_dt * a2l[i][f];
                }
            }
        }
        gt.into_iter()
            .zip(dxr)
            .map(|(tau, &x_r)| Gradient { tau, x_r })
            .collect()
    }

    /// [`Ocp::gradients`] one functional after the other (the sweep before the lanes): the
    /// reference the lanes must reproduce bit for bit.
    #[cfg(test)]
    fn gradients_one_by_one(&self, ev: &Eval, tau: &[f64]) -> Vec<Gradient> {
        let r = ev.seeds.len();
        let last = ev.fwd.states.len() - 1;
        let mut lam: Vec<State> = ev.seeds.iter().map(|s| s.at(last)).collect();
        let mut gt: Vec<Vec<f64>> = ev.seeds.iter().map(|s| s.dtau_full(tau.len())).collect();
        let b = self.model.rhs_tau();
        let dt = self.dt;
        for k in (0..last).rev() {
            // the forward pass's trigonometry (bit-identical to recomputing it)
            let a1 = self
                .model
                .rhs_jac_with(&ev.fwd.states[k], tau[k], &ev.fwd.trig[k]);
            let a2 = self
                .model
                .rhs_jac_with(&ev.fwd.tilde[k], tau[k], &ev.fwd.trig_tilde[k]);
            // ∂Θ_{k+1}/∂τ_k = Δt b + Δt²/2 A2 b
            let mut dtau_col = [0.0; NX];
            for i in 0..NX {
                dtau_col[i] = dt * b[i] + 0.5 * dt * dt * a2[i][QM_DOT] * b[QM_DOT];
            }
            for f in 0..r {
                let l = lam[f];
                gt[f][k] += dot(&l, &dtau_col); // eq. (39)/(40): −λᵀ ∂F/∂τ
                // λ_k = ∂F/∂Θ_k + (∂Θ_{k+1}/∂Θ_k)ᵀ λ_{k+1}   (eq. 37)
                let a2l = jac_t_vec(&a2, &l);
                // A1ᵀ (Δt/2 λ + Δt²/2 A2ᵀ λ)
                let mut sa = [0.0; NX];
                for i in 0..NX {
                    sa[i] = 0.5 * dt * l[i] + 0.5 * dt * dt * a2l[i];
                }
                let a1s = jac_t_vec(&a1, &sa);
                let seed = &ev.seeds[f].at(k);
                let mut nl = [0.0; NX];
                for i in 0..NX {
                    nl[i] = seed[i] + l[i] + a1s[i] + 0.5 * dt * a2l[i];
                }
                lam[f] = nl;
            }
        }
        (0..r)
            .map(|f| Gradient {
                tau: std::mem::take(&mut gt[f]),
                x_r: ev.seeds[f].dxr,
            })
            .collect()
    }

    /// Exact mode: the pointwise constraints and their Jacobian by forward sensitivities.
    ///
    /// For every grid point k = 1..N a value v_k = q̇m(t_k) (k ≤ j) or q̇m(t_r) (k > j, clamped to
    /// the release so the set has a fixed size and is continuous when j changes):
    /// ±v_k/Q − 1 ≤ 0 (10); ±τ_{k}·v_k/P − 1 ≤ 0 and ±τ_{k+1}·v_k/P − 1 ≤ 0 (11, both one-sided
    /// limits of the piecewise constant torque at t_k); ±δ_k/R − 1 ≤ 0 (spring range).
    pub fn pointwise(&self, ev: &Eval, tau: &[f64], with_jac: bool) -> Pointwise {
        let n = tau.len();
        let ncol = n + 1;
        let (j, beta) = (ev.j, ev.beta);
        let dt = self.dt;
        let b = self.model.rhs_tau();
        let states = &ev.fwd.states;
        // forward sensitivities S_k = ∂Θ_k/∂τ (columns 0..k)
        let mut sens: Vec<State> = Vec::with_capacity(j + 1);
        let mut rows_v: Vec<Vec<f64>> = Vec::with_capacity(j + 2);
        let mut rows_d: Vec<Vec<f64>> = Vec::with_capacity(j + 2);
        let mut full_j: Vec<State> = Vec::new();
        let mut phis = Vec::with_capacity(if with_jac { j + 1 } else { 0 });
        let mut cols = Vec::with_capacity(phis.capacity());
        let mut recursion = None;
        for k in 0..=j {
            if !with_jac {
                break;
            }
            // step k: Θ_k → Θ_{k+1}
            // the forward pass's trigonometry (bit-identical to recomputing it)
            let a1 = self.model.rhs_jac_with(&states[k], tau[k], &ev.fwd.trig[k]);
            let a2 = self
                .model
                .rhs_jac_with(&ev.fwd.tilde[k], tau[k], &ev.fwd.trig_tilde[k]);
            let phi = step_matrix(&a1, &a2, dt);
            if k == j {
                full_j = sens.clone();
            }
            for s in sens.iter_mut() {
                *s = mat_vec(&phi, s);
            }
            let mut col = [0.0; NX];
            for i in 0..NX {
                col[i] = dt * b[i] + 0.5 * dt * dt * a2[i][QM_DOT] * b[QM_DOT];
            }
            sens.push(col);
            phis.push(phi);
            cols.push(col);
            if k < j {
                // causal: Θ_{k+1} depends on τ_0..τ_k only, so the row is stored up to its
                // support (consumers treat missing entries as zeros)
                let rv: Vec<f64> = sens.iter().map(|s| s[QM_DOT]).collect();
                let rd: Vec<f64> = sens.iter().map(|s| s[0] - s[1]).collect();
                rows_v.push(rv);
                rows_d.push(rd);
            }
        }
        let full_j1 = sens;
        if with_jac {
            // release row: ∇θ_r = (1−β)S_j + βS_{j+1} + (Θ_{j+1} − Θ_j) ∇β
            let a = states[j];
            let bb = states[j + 1];
            let dx = ev.fwd.release.as_ref().map(|r| r.dx_m).unwrap_or(1.0);
            let gj = self.model.ball_x_grad(&a);
            let gj1 = self.model.ball_x_grad(&bb);
            let mut dbeta = vec![0.0; ncol];
            for c in 0..=j {
                let sj = if c < full_j.len() {
                    full_j[c]
                } else {
                    [0.0; NX]
                };
                let sj1 = full_j1[c];
                dbeta[c] = (beta - 1.0) / dx * dot(&gj, &sj) - beta / dx * dot(&gj1, &sj1);
            }
            dbeta[n] = 1.0 / dx;
            let mut grad_r = vec![[0.0; NX]; ncol];
            for c in 0..ncol {
                let sj = if c < full_j.len() {
                    full_j[c]
                } else {
                    [0.0; NX]
                };
                let sj1 = if c < full_j1.len() {
                    full_j1[c]
                } else {
                    [0.0; NX]
                };
                for i in 0..NX {
                    grad_r[c][i] = (1.0 - beta) * sj[i] + beta * sj1[i] + (bb[i] - a[i]) * dbeta[c];
                }
            }
            rows_v.push(grad_r.iter().map(|g| g[QM_DOT]).collect());
            rows_d.push(grad_r.iter().map(|g| g[0] - g[1]).collect());
            recursion = Some(std::sync::Arc::new(Sensitivities {
                phi: phis,
                col: cols,
                th_j: a,
                th_j1: bb,
                gx_j: gj,
                gx_j1: gj1,
                beta,
                dx_m: dx,
                with_deflection: self.limits.spring_range_rad.is_some(),
            }));
        }
        let nv = j + 1; // rows for k = 1..j, then the release
        let lim = &self.limits;
        let (q, p) = (lim.qm_dot_max_rad_s, lim.power_max_w);
        // per grid point and sign: q̇m, one or two power entries, the spring range
        let per_point = 2 * (3 + usize::from(lim.spring_range_rad.is_some()));
        let mut values = Vec::with_capacity(per_point * n);
        let mut entries = Vec::with_capacity(per_point * n);
        let mut labels = Vec::with_capacity(per_point * n);
        let th_r = ev.theta_r;
        for k in 1..=n {
            let (row, v, d) = if k <= j {
                (k - 1, states[k][QM_DOT], states[k][0] - states[k][1])
            } else {
                (nv - 1, th_r[QM_DOT], th_r[0] - th_r[1])
            };
            for sg in [1.0, -1.0] {
                values.push(sg * v / q - 1.0);
                entries.push((row, sg / q, 0, 0.0));
                labels.push(("qm_dot", k));
                let tl = tau[k - 1];
                values.push(sg * tl * v / p - 1.0);
                entries.push((row, sg * tl / p, k - 1, sg * v / p));
                labels.push(("power", k));
                if k < n {
                    let tr = tau[k];
                    values.push(sg * tr * v / p - 1.0);
                    entries.push((row, sg * tr / p, k, sg * v / p));
                    labels.push(("power", k));
                }
                if let Some(rg) = lim.spring_range_rad {
                    values.push(sg * d / rg - 1.0);
                    entries.push((nv + row, sg / rg, 0, 0.0));
                    labels.push(("spring_range", k));
                }
            }
        }
        let mut rows = rows_v;
        if with_jac && lim.spring_range_rad.is_some() {
            rows.extend(rows_d);
        }
        Pointwise {
            values,
            jac: StructJac {
                rows,
                entries,
                sens: recursion,
            },
            labels,
        }
    }
}

/// Aᵀ v for a Jacobian A of [`Model::rhs_jac`], whose rows 0–2 are the unit rows e3, e4, e5
/// (q̇ = d/dt q): the sums of the full product, in the same order, without the exact zeros.
#[cfg(test)]
fn jac_t_vec(a: &[[f64; NX]; NX], v: &State) -> State {
    let mut out = [0.0; NX];
    for k in 0..NX {
        let mut acc = if k >= 3 { v[k - 3] } else { 0.0 };
        for i in 3..NX {
            acc += a[i][k] * v[i];
        }
        out[k] = acc;
    }
    out
}

/// Functionals one adjoint sweep carries side by side (the Lᵖ problem has 7 or 8).
pub const ADJOINT_LANES: usize = 8;

/// [`jac_t_vec`] for `L` vectors at once, component-major (`v[i][f]`): the same sums in the
/// same order per lane.
fn jac_t_lanes<const L: usize>(a: &[[f64; NX]; NX], v: &[[f64; L]; NX]) -> [[f64; L]; NX] {
    let mut out = [[0.0; L]; NX];
    for k in 0..NX {
        let mut acc = if k >= 3 { v[k - 3] } else { [0.0; L] };
        for i in 3..NX {
            for f in 0..L {
                acc[f] += a[i][k] * v[i][f];
            }
        }
        out[k] = acc;
    }
    out
}

fn mat_vec(a: &[[f64; NX]; NX], v: &State) -> State {
    let mut out = [0.0; NX];
    for i in 0..NX {
        out[i] = dot(&a[i], v);
    }
    out
}

/// ∂Θ_{k+1}/∂Θ_k = I + Δt/2 (A1 + A2 + Δt A2 A1) of Heun's method.
fn step_matrix(a1: &[[f64; NX]; NX], a2: &[[f64; NX]; NX], dt: f64) -> [[f64; NX]; NX] {
    let mut m = [[0.0; NX]; NX];
    for i in 0..NX {
        for k in 0..NX {
            let mut a2a1 = 0.0;
            for l in 0..NX {
                a2a1 += a2[i][l] * a1[l][k];
            }
            m[i][k] = 0.5 * dt * (a1[i][k] + a2[i][k] + dt * a2a1);
        }
        m[i][i] += 1.0;
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pitch::integrate::cut_at_release;
    use crate::pitch::solver::paper_start;

    fn ocp() -> Ocp {
        let p = PitcherProfile::load(&crate::profile::resolve("dlr-pitcher", "pitchers")).unwrap();
        Ocp::new(&p, &p.limits, Mode::Lp)
    }

    /// `f(ocp, evaluation, τ, x_r)` at the paper's start, the release free and then pinned to
    /// its segment.
    fn at_paper_start_free_and_pinned(mut f: impl FnMut(&Ocp, &Eval, &[f64], f64)) {
        let mut ocp = ocp();
        let st = paper_start(&ocp, 1.0);
        let tau = tau_from_eta(ocp.tau0, &st.eta);
        let j = ocp.evaluate(&tau, st.x_r_m).unwrap().j;
        for pin in [None, Some(j)] {
            ocp.pin_release = pin;
            let ev = ocp.evaluate(&tau, st.x_r_m).unwrap();
            f(&ocp, &ev, &tau, st.x_r_m);
        }
    }

    /// The lanes of the adjoint sweep give the numbers of one sweep per functional, bit for bit
    /// (free and pinned release), and the values-only evaluation completed with its seeds is
    /// the full evaluation.
    #[test]
    fn adjoint_lanes_match_one_by_one() {
        at_paper_start_free_and_pinned(|ocp, ev, tau, x_r_m| {
            let a = ocp.gradients(ev, tau);
            let b = ocp.gradients_one_by_one(ev, tau);
            assert_eq!(a.len(), b.len());
            for (ga, gb) in a.iter().zip(&b) {
                assert_eq!(ga.x_r.to_bits(), gb.x_r.to_bits());
                for (x, y) in ga.tau.iter().zip(&gb.tau) {
                    assert_eq!(x.to_bits(), y.to_bits());
                }
            }
            let v = ocp.evaluate_values(tau, x_r_m).unwrap();
            assert_eq!(v.objective.to_bits(), ev.objective.to_bits());
            assert_eq!(v.g_raw, ev.g_raw);
            let v = ocp.with_seeds(v, tau, x_r_m).unwrap();
            assert_eq!(ocp.gradients(&v, tau), a);
        });
    }

    /// One sweep of the combined seed gives Σ_f w_f ∇F_f of the per-functional sweeps (to
    /// rounding), free and pinned release.
    #[test]
    fn combined_seed_is_the_sum_of_the_gradients() {
        at_paper_start_free_and_pinned(|ocp, ev, tau, _| {
            let all = ocp.gradients(ev, tau);
            let w: Vec<f64> = (0..all.len()).map(|f| 1.0 - 0.3 * f as f64).collect();
            let sum = ocp.gradient_of_sum(ev, tau, &w);
            let expect = |k: Option<usize>| -> f64 {
                all.iter()
                    .zip(&w)
                    .map(|(g, wf)| wf * k.map_or(g.x_r, |k| g.tau[k]))
                    .sum()
            };
            let scale = (0..tau.len())
                .map(|k| expect(Some(k)).abs())
                .fold(expect(None).abs(), f64::max);
            assert!(scale > 0.0);
            // the seed summed where the sweep reads it is the stored combined seed's sweep, bit
            // for bit (weights 0 left out as there)
            let mut w0 = w.clone();
            w0[2] = 0.0;
            for w in [&w, &w0] {
                let stored = ocp.combined_seed(ev, tau, w);
                let want = ocp
                    .adjoint_sweep::<1>(&ev.fwd, tau, std::slice::from_ref(&stored))
                    .pop()
                    .unwrap();
                let got = ocp.gradient_of_sum(ev, tau, w);
                assert_eq!(got.x_r.to_bits(), want.x_r.to_bits());
                assert!(
                    got.tau
                        .iter()
                        .zip(&want.tau)
                        .all(|(a, b)| a.to_bits() == b.to_bits())
                );
            }
            assert!((sum.x_r - expect(None)).abs() <= 1e-12 * scale);
            for k in 0..tau.len() {
                assert!(
                    (sum.tau[k] - expect(Some(k))).abs() <= 1e-12 * scale,
                    "τ_{k}: {} vs {}",
                    sum.tau[k],
                    expect(Some(k))
                );
            }
        });
    }

    /// The slice powers are `powi`'s (and `powf`'s for a fractional p), bit for bit.
    #[test]
    fn pow_ratios_match_powi() {
        let xs: Vec<f64> = (0..=400)
            .map(|i| (i as f64 / 400.0).powf(0.3))
            .chain([0.0, 1.0, 1e-300, 0.999_999_9, 0.5])
            .collect();
        for p in [0.0, 1.0, 2.0, 7.0, 99.0, 100.0, 1000.0, 2.5] {
            let mut got = xs.clone();
            super::pow_ratios(&mut got, p);
            for (x, g) in xs.iter().zip(&got) {
                let want = if p.fract() == 0.0 {
                    x.powi(p as i32)
                } else {
                    x.powf(p)
                };
                assert_eq!(g.to_bits(), want.to_bits(), "{x}^{p}");
            }
        }
    }

    /// The four-chain dot products are `dot`'s, bit for bit (also for rows of other lengths).
    #[test]
    fn dots_match_dot() {
        let f = |i: usize, a: f64| ((i as f64) * a).sin() * 1e3f64.powf(((i * 7) % 5) as f64 - 2.0);
        let v: Vec<f64> = (0..801).map(|i| f(i, 0.37)).collect();
        let rows: Vec<Vec<f64>> = (0..11)
            .map(|r| {
                (0..801 - 90 * (r % 3 == 2) as usize)
                    .map(|i| f(i + r, 0.11 * r as f64 + 0.3))
                    .collect()
            })
            .collect();
        let d = dots(&rows, &v);
        assert_eq!(d.len(), rows.len());
        for (r, x) in rows.iter().zip(&d) {
            assert_eq!(dot(r, &v).to_bits(), x.to_bits());
        }
    }

    /// Exact mode: the products with the pointwise Jacobian along the trajectory (the step
    /// matrices) are the products with its dense sensitivity rows, to rounding: J d and Jᵀ u,
    /// free and pinned release, with and without the spring-range rows.
    #[test]
    fn sensitivity_recursion_matches_the_rows() {
        for range in [true, false] {
            at_paper_start_free_and_pinned(|ocp, ev, tau, _| {
                let mut ocp = ocp.clone();
                if !range {
                    ocp.limits.spring_range_rad = None;
                }
                let jac = ocp.pointwise(ev, tau, true).jac;
                assert!(jac.sens.is_some());
                let dense = StructJac {
                    sens: None,
                    ..jac.clone()
                };
                let n1 = tau.len() + 1;
                let d: Vec<f64> = (0..n1).map(|i| (0.37 * i as f64).sin()).collect();
                let (a, b) = (jac.mul(&d), dense.mul(&d));
                let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for (x, y) in a.iter().zip(&b) {
                    assert!((x - y).abs() <= 1e-12 * scale, "J d: {x} vs {y}");
                }
                let u: Vec<f64> = (0..jac.entries.len())
                    .map(|i| (0.11 * i as f64).cos())
                    .collect();
                let (mut a, mut b) = (vec![0.0; n1], vec![0.0; n1]);
                jac.mul_t_add(&u, &mut a);
                dense.mul_t_add(&u, &mut b);
                let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for (x, y) in a.iter().zip(&b) {
                    assert!((x - y).abs() <= 1e-12 * scale, "Jᵀ u: {x} vs {y}");
                }
            });
        }
    }

    /// Jᵀv's row sum (AVX2 where present, and the plain code) is the row-by-row loop, bit for
    /// bit, with rows shorter than the output and zero weights skipped.
    #[test]
    fn add_rows_match_the_loop() {
        let f = |i: usize, a: f64| ((i as f64) * a).sin() * 1e3f64.powf(((i * 7) % 5) as f64 - 2.0);
        let rows: Vec<Vec<f64>> = (0..13)
            .map(|r| {
                (0..801 - 57 * r)
                    .map(|i| f(i + r, 0.11 * r as f64 + 0.3))
                    .collect()
            })
            .collect();
        let coef: Vec<f64> = (0..13)
            .map(|r| if r % 4 == 1 { 0.0 } else { f(r, 0.9) })
            .collect();
        let base: Vec<f64> = (0..801).map(|i| f(i, 0.37)).collect();
        let mut want = base.clone();
        for (row, &c) in rows.iter().zip(&coef) {
            if c != 0.0 {
                for (o, x) in want.iter_mut().zip(row) {
                    *o += c * x;
                }
            }
        }
        let (mut a, mut b) = (base.clone(), base);
        add_rows(&mut a, &coef, &rows);
        add_rows_body(&mut b, &coef, &rows);
        for got in [a, b] {
            assert!(
                got.iter()
                    .zip(&want)
                    .all(|(p, q)| p.to_bits() == q.to_bits())
            );
        }
    }

    /// A release line's evaluation cut from the pass over the whole horizon is the evaluation
    /// of its own pass: the same states, release and values, bit for bit (or the same error).
    #[test]
    fn cut_pass_matches_own_pass() {
        let ocp = ocp();
        let st = paper_start(&ocp, 1.0);
        let tau = tau_from_eta(ocp.tau0, &st.eta);
        let full = simulate_heun(&ocp.model, &ocp.x0, &tau, ocp.dt, f64::NAN, false);
        assert_eq!(full.states.len(), ocp.n + 1);
        let (mut released, mut never_crossed) = (0, 0);
        for i in 0..=40 {
            let x_r = ocp.x_r_max * (2.0 * i as f64 / 40.0 - 1.0);
            let own = simulate_heun(&ocp.model, &ocp.x0, &tau, ocp.dt, x_r, true);
            let cut = cut_at_release(&full, x_r, ocp.dt);
            assert_eq!(own.states, cut.states);
            assert_eq!(own.tilde, cut.tilde);
            assert_eq!(own.pos, cut.pos);
            assert_eq!(own.trig, cut.trig);
            assert_eq!(own.trig_tilde, cut.trig_tilde);
            assert_eq!(own.release, cut.release);
            match (
                ocp.evaluate_values(&tau, x_r),
                ocp.evaluate_values_cut(&full, &tau, x_r),
            ) {
                (Ok(a), Ok(b)) => {
                    released += 1;
                    assert_eq!(a.objective.to_bits(), b.objective.to_bits());
                    assert_eq!(a.g_raw, b.g_raw);
                    assert_eq!(a.crossing_gap_m.to_bits(), b.crossing_gap_m.to_bits());
                }
                (Err(a), Err(b)) => {
                    never_crossed += usize::from(own.release.is_none());
                    assert_eq!(a, b)
                }
                (a, b) => panic!("x_r {x_r}: {:?} vs {:?}", a.err(), b.err()),
            }
        }
        // both paths of the cut evaluation: lines crossed, and lines the ball never reaches
        assert!(
            released > 0 && never_crossed > 0,
            "{released} {never_crossed}"
        );
    }
}
