//! Pitcher profiles (`profiles/pitchers/*.toml`): the robot of Table 1, the shoulder spring
//! (42)-(43), the initial state (44), the limits and the discretisation of Sec. 4.

use crate::profile::{Checker, ProfileError, parse_toml, read_text};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Which parallel-axis term enters p2 of (A.8) (ERRATA 4).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ForearmInertiaTerm {
    /// p2 = I2 + m2·lc2² + mb·l2²: derived from the Lagrangian with I2 about the forearm's COM.
    Com,
    /// p2 = I2 + m2·l2² + mb·l2²: (A.8) as printed; for comparison only.
    Printed,
}

/// Physical parameters of the two-link arm, its motor and springs (Table 1, eq. 43).
#[derive(Clone, Debug, PartialEq)]
pub struct ArmParams {
    pub l1_m: f64,
    pub l2_m: f64,
    pub lc1_m: f64,
    pub lc2_m: f64,
    pub m1_kg: f64,
    pub m2_kg: f64,
    pub i1_kg_m2: f64,
    pub i2_kg_m2: f64,
    pub ball_mass_kg: f64,
    pub gravity_m_per_s2: f64,
    pub motor_inertia_kg_m2: f64,
    pub elbow_stiffness_nm_per_rad: f64,
    pub forearm_inertia_term: ForearmInertiaTerm,
    /// τ_s = a[3] δ³ + a[2] δ² + a[1] δ + a[0], δ = qm − q1 (eq. 42), in Nm/rad^i.
    pub spring_coeffs: [f64; 4],
    /// Range |δ| of the spring fit (eq. 43: 0.25 rad).
    pub spring_fitted_range_rad: f64,
}

/// The initial state (44), ordering explicit (ERRATA 1), and the torque τ0 holding it.
#[derive(Clone, Debug, PartialEq)]
pub struct InitialState {
    pub q1_rad: f64,
    pub q2_rad: f64,
    pub qm_rad: f64,
    pub tau0_nm: f64,
}

/// The motor's limits (8)-(11) and the optional spring-range constraint.
#[derive(Clone, Debug, PartialEq)]
pub struct Limits {
    /// τ̄ of (8).
    pub tau_max_nm: f64,
    /// C_τ of (9).
    pub tau_rate_max_nm_per_s: f64,
    /// Q_max of (10).
    pub qm_dot_max_rad_s: f64,
    /// P_max of (11).
    pub power_max_w: f64,
    /// |qm − q1| ≤ this throughout the throw; `None` = constraint dropped.
    pub spring_range_rad: Option<f64>,
}

/// Time grid and the Lᵖ exponent (Sec. 4).
#[derive(Clone, Debug, PartialEq)]
pub struct Discretisation {
    pub horizon_s: f64,
    pub dt_s: f64,
    /// Number of steps N = T/Δt.
    pub steps: usize,
    pub p: f64,
}

/// A pitcher profile as loaded and validated.
#[derive(Clone, Debug)]
pub struct PitcherProfile {
    pub name: String,
    pub path: PathBuf,
    pub source_text: String,
    pub arm: ArmParams,
    pub initial: InitialState,
    pub limits: Limits,
    pub discretisation: Discretisation,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawProfile {
    name: String,
    arm: RawArm,
    shoulder_spring: RawSpring,
    initial: RawInitial,
    limits: RawLimits,
    discretisation: RawDisc,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawArm {
    l1_m: f64,
    l2_m: f64,
    lc1_m: f64,
    lc2_m: f64,
    m1_kg: f64,
    m2_kg: f64,
    i1_kg_m2: f64,
    i2_kg_m2: f64,
    ball_mass_kg: f64,
    gravity_m_per_s2: f64,
    motor_inertia_kg_m2: f64,
    elbow_stiffness_nm_per_rad: f64,
    #[serde(default)]
    forearm_inertia_term: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpring {
    a0_nm: f64,
    a1_nm_per_rad: f64,
    a2_nm_per_rad2: f64,
    a3_nm_per_rad3: f64,
    fitted_range_rad: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawInitial {
    q1_rad: f64,
    q2_rad: f64,
    qm_rad: f64,
    tau0_nm: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLimits {
    tau_max_nm: f64,
    tau_rate_max_nm_per_s: f64,
    qm_dot_max_rad_s: f64,
    power_max_w: f64,
    #[serde(default = "default_true")]
    spring_range_constraint: bool,
}

fn default_true() -> bool {
    true
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDisc {
    horizon_s: f64,
    dt_s: f64,
    p: f64,
}

/// The physical range of every numeric key of a pitcher profile, checked when the profile is
/// read (`FILE:LINE: key KEY = VALUE: expected A ≤ KEY ≤ B UNIT (why)`). Cross-checked after
/// their own ranges: `lc1_m ≤ l1_m`, `lc2_m ≤ l2_m`, the spring restoring (dτ_s/dδ > 0) over
/// its fitted range, the initial state inside the spring range when that constraint is on,
/// `|tau0_nm| ≤ tau_max_nm`, `horizon_s / dt_s` a whole number N within [`STEPS`](ranges::STEPS),
/// and `dt_s` resolving the elbow and shoulder springs (see [`heun_growth`]).
pub mod ranges {
    use crate::profile::Range;

    pub const LINK_LENGTH_M: Range = Range::new(
        0.05,
        3.0,
        "m",
        "a 5 cm link to 3 m, beyond any arm; Table 1: 0.3 and 0.542 m",
    );
    pub const LINK_MASS_KG: Range = Range::new(
        0.01,
        100.0,
        "kg",
        "10 g to a heavy industrial link; Table 1: 2.934 and 1.102 kg",
    );
    pub const LINK_INERTIA_KG_M2: Range = Range::new(
        0.0,
        100.0,
        "kg·m²",
        "about the link's centre of mass; Table 1: 0.2067 and 0.1362 kg·m²",
    );
    pub const BALL_MASS_KG: Range = Range::new(
        0.0,
        1.0,
        "kg",
        "no ball to 1 kg; Table 1: 0.064 kg (a baseball is 0.145 kg)",
    );
    pub const GRAVITY_M_PER_S2: Range = Range::new(
        1.0,
        30.0,
        "m/s²",
        "the Moon (1.62) to beyond Jupiter (24.8); 9.81 on Earth",
    );
    pub const MOTOR_INERTIA_KG_M2: Range = Range::new(
        1e-3,
        100.0,
        "kg·m²",
        "the rotor's reflected inertia; Table 1: 0.934 kg·m²",
    );
    pub const ELBOW_STIFFNESS_NM_PER_RAD: Range = Range::new(
        0.0,
        1e4,
        "N·m/rad",
        "a free elbow (0) to a stiff spring; Table 1: 14.15 N·m/rad",
    );
    pub const SPRING_A0_NM: Range = Range::new(
        -100.0,
        100.0,
        "N·m",
        "the fit's torque at δ = 0, small against the 180 N·m limit; eq. (43): −0.0334",
    );
    pub const SPRING_A1_NM_PER_RAD: Range = Range::new(
        0.1,
        1e5,
        "N·m/rad",
        "a restoring spring; eq. (43): 77.8 N·m/rad",
    );
    pub const SPRING_A2_NM_PER_RAD2: Range = Range::new(
        -1e5,
        1e5,
        "N·m/rad²",
        "eq. (43): 2.98; the term stays below 10⁴ N·m for |δ| ≤ 0.3 rad",
    );
    pub const SPRING_A3_NM_PER_RAD3: Range = Range::new(
        -1e6,
        1e6,
        "N·m/rad³",
        "eq. (43): 7762; the term stays below 3·10⁴ N·m for |δ| ≤ 0.3 rad",
    );
    pub const SPRING_FITTED_RANGE_RAD: Range = Range::new(
        0.01,
        1.5,
        "rad",
        "eq. (43): 0.25 rad; 1.5 rad (86°) is beyond any spring's travel",
    );
    pub const ANGLE_RAD: Range = Range::new(
        -std::f64::consts::TAU,
        std::f64::consts::TAU,
        "rad",
        "one turn either way; eq. (44): 0.908, −0.172, 0.978 rad",
    );
    pub const TAU0_NM: Range = Range::new(
        -1e4,
        1e4,
        "N·m",
        "the holding torque, within ±tau_max_nm (cross-checked); eq. (44): 8.213",
    );
    pub const TAU_MAX_NM: Range = Range::new(
        1.0,
        1e4,
        "N·m",
        "Table 1: 180 N·m; 10⁴ N·m is a large industrial joint",
    );
    pub const TAU_RATE_MAX_NM_PER_S: Range =
        Range::new(1.0, 1e6, "N·m/s", "eq. (9): C_τ = 1000 N·m/s");
    pub const QM_DOT_MAX_RAD_S: Range = Range::new(
        1.0,
        20.0,
        "rad/s",
        "Table 2: 3.787–9 rad/s; above ≈7 rad/s the limit is inactive (Sec. 4)",
    );
    pub const POWER_MAX_W: Range = Range::new(
        1.0,
        1e4,
        "W",
        "Table 1: 270 W; 10 kW is a large industrial drive",
    );
    pub const HORIZON_S: Range = Range::new(0.1, 10.0, "s", "Sec. 4: T = 2 s for a 0.84 s throw");
    pub const DT_S: Range = Range::new(
        1e-4,
        0.01,
        "s",
        "Sec. 4: Δt = 2.5 ms; Heun's method (22) needs Δt well below the springs' periods",
    );
    /// N = horizon_s / dt_s.
    pub const STEPS: Range = Range::new(
        10.0,
        4000.0,
        "",
        "Sec. 4: N = 800; the solver's work grows with N (4000 is 5× the paper's grid)",
    );
    pub const P: Range = Range::new(
        1.0,
        1000.0,
        "",
        "the Lᵖ exponent; Sec. 4: p = 100 (2^p overflows f64 beyond p ≈ 1000)",
    );

    /// Every numeric key with its range (for the docs and the tests; `lc1_m`, `lc2_m` are
    /// cross-checked against the link lengths).
    pub const KEYS: &[(&str, &Range)] = &[
        ("arm.l1_m", &LINK_LENGTH_M),
        ("arm.l2_m", &LINK_LENGTH_M),
        ("arm.m1_kg", &LINK_MASS_KG),
        ("arm.m2_kg", &LINK_MASS_KG),
        ("arm.i1_kg_m2", &LINK_INERTIA_KG_M2),
        ("arm.i2_kg_m2", &LINK_INERTIA_KG_M2),
        ("arm.ball_mass_kg", &BALL_MASS_KG),
        ("arm.gravity_m_per_s2", &GRAVITY_M_PER_S2),
        ("arm.motor_inertia_kg_m2", &MOTOR_INERTIA_KG_M2),
        (
            "arm.elbow_stiffness_nm_per_rad",
            &ELBOW_STIFFNESS_NM_PER_RAD,
        ),
        ("shoulder_spring.a0_nm", &SPRING_A0_NM),
        ("shoulder_spring.a1_nm_per_rad", &SPRING_A1_NM_PER_RAD),
        ("shoulder_spring.a2_nm_per_rad2", &SPRING_A2_NM_PER_RAD2),
        ("shoulder_spring.a3_nm_per_rad3", &SPRING_A3_NM_PER_RAD3),
        ("shoulder_spring.fitted_range_rad", &SPRING_FITTED_RANGE_RAD),
        ("initial.q1_rad", &ANGLE_RAD),
        ("initial.q2_rad", &ANGLE_RAD),
        ("initial.qm_rad", &ANGLE_RAD),
        ("initial.tau0_nm", &TAU0_NM),
        ("limits.tau_max_nm", &TAU_MAX_NM),
        ("limits.tau_rate_max_nm_per_s", &TAU_RATE_MAX_NM_PER_S),
        ("limits.qm_dot_max_rad_s", &QM_DOT_MAX_RAD_S),
        ("limits.power_max_w", &POWER_MAX_W),
        ("discretisation.horizon_s", &HORIZON_S),
        ("discretisation.dt_s", &DT_S),
        ("discretisation.p", &P),
    ];
}

/// Growth of an undamped oscillation of ω over N steps of Heun's method (22): the amplification
/// per step is √(1 + (ωΔt)⁴/4) ≈ 1 + (ωΔt)⁴/8, so N·(ωΔt)⁴/8 is the log of the total growth.
/// A grid is accepted while this stays ≤ 1 (at most e-fold spurious growth over the horizon).
pub fn heun_growth(omega_rad_s: f64, dt_s: f64, steps: usize) -> f64 {
    steps as f64 * (omega_rad_s * dt_s).powi(4) / 8.0
}

impl PitcherProfile {
    /// Read and validate a pitcher profile.
    pub fn load(path: &Path) -> Result<Self, ProfileError> {
        let text = read_text(path)?;
        Self::from_toml(&text, path)
    }

    /// Parse and validate profile text; `path` names the file in error messages.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, ProfileError> {
        use crate::profile::number;
        use ranges as r;
        crate::profile::check_kind(text, path, false)?;
        let raw: RawProfile = parse_toml(text, path)?;
        let c = Checker::new(text, path);
        let name = crate::profile::check_name(&c, "name", &raw.name)?;
        let a = &raw.arm;
        let l1 = c.range("arm.l1_m", a.l1_m, &r::LINK_LENGTH_M)?;
        let l2 = c.range("arm.l2_m", a.l2_m, &r::LINK_LENGTH_M)?;
        let lc1 = c.within(
            "arm.lc1_m",
            a.lc1_m,
            (0.0, l1),
            "m",
            "the arm's centre of mass lies on the arm, 0 ≤ lc1_m ≤ l1_m",
        )?;
        let lc2 = c.within(
            "arm.lc2_m",
            a.lc2_m,
            (0.0, l2),
            "m",
            "the forearm's centre of mass lies on the forearm, 0 ≤ lc2_m ≤ l2_m",
        )?;
        let forearm_inertia_term = match a.forearm_inertia_term.as_deref() {
            None | Some("com") => ForearmInertiaTerm::Com,
            Some("printed") => ForearmInertiaTerm::Printed,
            Some(other) => {
                return Err(c.error(
                    "arm.forearm_inertia_term",
                    format!("{other:?}"),
                    "expected \"com\" (derived, ERRATA 4) or \"printed\" (A.8 as printed)",
                ));
            }
        };
        let s = &raw.shoulder_spring;
        let arm = ArmParams {
            l1_m: l1,
            l2_m: l2,
            lc1_m: lc1,
            lc2_m: lc2,
            m1_kg: c.range("arm.m1_kg", a.m1_kg, &r::LINK_MASS_KG)?,
            m2_kg: c.range("arm.m2_kg", a.m2_kg, &r::LINK_MASS_KG)?,
            i1_kg_m2: c.range("arm.i1_kg_m2", a.i1_kg_m2, &r::LINK_INERTIA_KG_M2)?,
            i2_kg_m2: c.range("arm.i2_kg_m2", a.i2_kg_m2, &r::LINK_INERTIA_KG_M2)?,
            ball_mass_kg: c.range("arm.ball_mass_kg", a.ball_mass_kg, &r::BALL_MASS_KG)?,
            gravity_m_per_s2: c.range(
                "arm.gravity_m_per_s2",
                a.gravity_m_per_s2,
                &r::GRAVITY_M_PER_S2,
            )?,
            motor_inertia_kg_m2: c.range(
                "arm.motor_inertia_kg_m2",
                a.motor_inertia_kg_m2,
                &r::MOTOR_INERTIA_KG_M2,
            )?,
            elbow_stiffness_nm_per_rad: c.range(
                "arm.elbow_stiffness_nm_per_rad",
                a.elbow_stiffness_nm_per_rad,
                &r::ELBOW_STIFFNESS_NM_PER_RAD,
            )?,
            forearm_inertia_term,
            spring_coeffs: [
                c.range("shoulder_spring.a0_nm", s.a0_nm, &r::SPRING_A0_NM)?,
                c.range(
                    "shoulder_spring.a1_nm_per_rad",
                    s.a1_nm_per_rad,
                    &r::SPRING_A1_NM_PER_RAD,
                )?,
                c.range(
                    "shoulder_spring.a2_nm_per_rad2",
                    s.a2_nm_per_rad2,
                    &r::SPRING_A2_NM_PER_RAD2,
                )?,
                c.range(
                    "shoulder_spring.a3_nm_per_rad3",
                    s.a3_nm_per_rad3,
                    &r::SPRING_A3_NM_PER_RAD3,
                )?,
            ],
            spring_fitted_range_rad: c.range(
                "shoulder_spring.fitted_range_rad",
                s.fitted_range_rad,
                &r::SPRING_FITTED_RANGE_RAD,
            )?,
        };
        // A spring restores over its whole fitted range: dτ_s/dδ = a1 + 2 a2 δ + 3 a3 δ² > 0.
        let [_, a1, a2, a3] = arm.spring_coeffs;
        let range_rad = arm.spring_fitted_range_rad;
        let stiffness = |d: f64| a1 + 2.0 * a2 * d + 3.0 * a3 * d * d;
        let mut softest = stiffness(-range_rad).min(stiffness(range_rad));
        if a3 > 0.0 && (a2 / (3.0 * a3)).abs() <= range_rad {
            softest = softest.min(stiffness(-a2 / (3.0 * a3)));
        }
        let stiffest = stiffness(-range_rad).max(stiffness(range_rad)).max(a1);
        if softest <= 0.0 {
            return Err(c.error(
                "shoulder_spring.a1_nm_per_rad",
                a1,
                &format!(
                    "expected dτ_s/dδ = a1 + 2·a2·δ + 3·a3·δ² > 0 for |δ| ≤ fitted_range_rad \
                     = {range_rad} rad (a spring that restores), found {} N·m/rad",
                    number(softest)
                ),
            ));
        }
        let i = &raw.initial;
        let initial = InitialState {
            q1_rad: c.range("initial.q1_rad", i.q1_rad, &r::ANGLE_RAD)?,
            q2_rad: c.range("initial.q2_rad", i.q2_rad, &r::ANGLE_RAD)?,
            qm_rad: c.range("initial.qm_rad", i.qm_rad, &r::ANGLE_RAD)?,
            tau0_nm: c.range("initial.tau0_nm", i.tau0_nm, &r::TAU0_NM)?,
        };
        let lim = &raw.limits;
        let limits = Limits {
            tau_max_nm: c.range("limits.tau_max_nm", lim.tau_max_nm, &r::TAU_MAX_NM)?,
            tau_rate_max_nm_per_s: c.range(
                "limits.tau_rate_max_nm_per_s",
                lim.tau_rate_max_nm_per_s,
                &r::TAU_RATE_MAX_NM_PER_S,
            )?,
            qm_dot_max_rad_s: c.range(
                "limits.qm_dot_max_rad_s",
                lim.qm_dot_max_rad_s,
                &r::QM_DOT_MAX_RAD_S,
            )?,
            power_max_w: c.range("limits.power_max_w", lim.power_max_w, &r::POWER_MAX_W)?,
            spring_range_rad: lim
                .spring_range_constraint
                .then_some(arm.spring_fitted_range_rad),
        };
        c.within(
            "initial.tau0_nm",
            initial.tau0_nm,
            (-limits.tau_max_nm, limits.tau_max_nm),
            "N·m",
            &format!("|τ0| ≤ limits.tau_max_nm = {} N·m", limits.tau_max_nm),
        )?;
        if let Some(sr) = limits.spring_range_rad {
            let d = initial.qm_rad - initial.q1_rad;
            if d.abs() > sr {
                return Err(c.error(
                    "initial.qm_rad",
                    initial.qm_rad,
                    &format!(
                        "expected |qm_rad − q1_rad| ≤ shoulder_spring.fitted_range_rad = {sr} rad \
                         (the start must meet the spring-range constraint; found {})",
                        number(d.abs())
                    ),
                ));
            }
        }
        let d = &raw.discretisation;
        let horizon_s = c.range("discretisation.horizon_s", d.horizon_s, &r::HORIZON_S)?;
        let dt_s = c.range("discretisation.dt_s", d.dt_s, &r::DT_S)?;
        let steps_f = horizon_s / dt_s;
        let steps = steps_f.round();
        if (steps_f - steps).abs() > 1e-6 * steps.max(1.0) || !r::STEPS.contains(steps) {
            return Err(c.error(
                "discretisation.dt_s",
                dt_s,
                &format!(
                    "expected a step dividing horizon_s = {horizon_s} s into N equal steps, {} \
                     (found N = {})",
                    r::STEPS.describe("N"),
                    number(steps_f)
                ),
            ));
        }
        let steps = steps as usize;
        // The fastest oscillations Heun's method must resolve: the forearm (and ball) on the
        // elbow spring, I_e = I2 + m2·lc2² + mb·l2² about the elbow; and the motor on the
        // shoulder spring at its stiffest within the fit (the arm held: ω² = k/I_m, a lower
        // bound of the coupled frequency).
        let i_elbow = arm.i2_kg_m2 + arm.m2_kg * lc2 * lc2 + arm.ball_mass_kg * l2 * l2;
        let springs = [
            (
                "the elbow spring",
                (arm.elbow_stiffness_nm_per_rad / i_elbow.max(1e-12)).sqrt(),
            ),
            (
                "the shoulder spring at its fitted range",
                (stiffest / arm.motor_inertia_kg_m2).sqrt(),
            ),
        ];
        for (what, omega) in springs {
            let g = heun_growth(omega, dt_s, steps);
            if g > 1.0 {
                let dt_max = (8.0 / steps as f64).powf(0.25) / omega;
                return Err(c.error(
                    "discretisation.dt_s",
                    dt_s,
                    &format!(
                        "expected dt_s ≤ {} s: {what} oscillates at ω = {} rad/s and Heun's \
                         method (22) grows it by N·(ωΔt)⁴/8 = {} e-folds over N = {steps} steps \
                         (at most 1)",
                        number(dt_max),
                        number(omega),
                        number(g)
                    ),
                ));
            }
        }
        let p = c.range("discretisation.p", d.p, &r::P)?;
        // after the grid checks: a stiff elbow is the step size's problem first
        check_at_rest(&c, &arm, &initial)?;
        Ok(Self {
            name,
            path: path.to_path_buf(),
            source_text: text.to_string(),
            arm,
            initial,
            limits,
            discretisation: Discretisation {
                horizon_s,
                dt_s,
                steps,
                p,
            },
        })
    }
}

/// The robot starts at rest, τ0 holding it there (the profile's [initial], eq. 44, ERRATA 1):
/// the motor's torque balances the shoulder spring's, and the links' spring and gravity torques
/// balance. The paper's rounded values leave 0.12 N·m at the motor and link accelerations of
/// 0.32 and 0.47 rad/s²; the tolerances are four times that, so a typo is caught and the
/// paper's start passes.
const AT_REST_MOTOR_TOLERANCE_NM: f64 = 0.5;
const AT_REST_LINK_TOLERANCE_RAD_S2: f64 = 2.0;

fn check_at_rest(c: &Checker, arm: &ArmParams, i: &InitialState) -> Result<(), ProfileError> {
    use crate::profile::number;
    let model = super::model::Model::new(arm);
    let delta = i.qm_rad - i.q1_rad;
    let (spring_nm, _) = model.spring_torque(delta);
    if (i.tau0_nm - spring_nm).abs() > AT_REST_MOTOR_TOLERANCE_NM {
        return Err(c.error(
            "initial.tau0_nm",
            i.tau0_nm,
            &format!(
                "expected the torque that holds the motor at rest: the shoulder spring's \
                 τ_s(qm − q1) = τ_s({}) = {} N·m (eq. 42) within ±{AT_REST_MOTOR_TOLERANCE_NM} \
                 N·m; the robot starts at rest (eq. 44, ERRATA 1)",
                number((delta * 1e4).round() / 1e4),
                number((spring_nm * 1e3).round() / 1e3),
            ),
        ));
    }
    let f = model.rhs(&[i.qm_rad, i.q1_rad, i.q2_rad, 0.0, 0.0, 0.0], i.tau0_nm);
    let (q1_dd, q2_dd) = (f[4], f[5]);
    if q1_dd.abs().max(q2_dd.abs()) > AT_REST_LINK_TOLERANCE_RAD_S2 {
        let key = if q2_dd.abs() > q1_dd.abs() {
            "initial.q2_rad"
        } else {
            "initial.q1_rad"
        };
        let v = if key == "initial.q2_rad" {
            i.q2_rad
        } else {
            i.q1_rad
        };
        return Err(c.error(
            key,
            v,
            &format!(
                "expected a start at rest (eq. 44, ERRATA 1): at q1 = {}, q2 = {}, qm = {} rad \
                 the spring and gravity torques leave the links accelerating at q̈1 = {}, \
                 q̈2 = {} rad/s² (at most {AT_REST_LINK_TOLERANCE_RAD_S2} rad/s² each)",
                number(i.q1_rad),
                number(i.q2_rad),
                number(i.qm_rad),
                number((q1_dd * 100.0).round() / 100.0),
                number((q2_dd * 100.0).round() / 100.0),
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text() -> String {
        std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/profiles/pitchers/dlr-pitcher.toml"
        ))
        .unwrap()
    }

    #[test]
    fn loads_dlr_profile() {
        let p = PitcherProfile::from_toml(&text(), Path::new("dlr.toml")).unwrap();
        assert_eq!(p.discretisation.steps, 800);
        assert_eq!(p.limits.spring_range_rad, Some(0.25));
        assert_eq!(p.initial.qm_rad, 0.978);
    }

    #[test]
    fn errors_name_key_and_line() {
        let t = text().replace("l2_m = 0.542", "l2_m = -0.542");
        let e = PitcherProfile::from_toml(&t, Path::new("x.toml")).unwrap_err();
        let s = e.to_string();
        assert!(s.starts_with("x.toml:"), "{s}");
        assert!(
            s.contains("key arm.l2_m = -0.542: expected 0.05 ≤ l2_m ≤ 3 m"),
            "{s}"
        );
        let t = text().replace("p = 100.0", "p = 100.0\nq = 3");
        let e = PitcherProfile::from_toml(&t, Path::new("x.toml")).unwrap_err();
        assert!(e.to_string().contains("unknown field `q`"), "{e}");
        let t = text().replace("dt_s = 0.0025", "dt_s = 0.003");
        let e = PitcherProfile::from_toml(&t, Path::new("x.toml")).unwrap_err();
        assert!(e.to_string().contains("discretisation.dt_s"), "{e}");
        // A type error names the key and the line (issue 12 §8).
        let t = text().replace("dt_s = 0.0025", "dt_s = \"abc\"");
        let e = PitcherProfile::from_toml(&t, Path::new("x.toml")).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("discretisation.dt_s"), "{e}");
        assert_eq!(e.value.as_deref(), Some("\"abc\""), "{e}");
        assert!(e.line.is_some(), "{e}");
    }

    #[test]
    fn a_start_that_is_not_at_rest_is_refused() {
        // τ0 for another posture: the motor would accelerate at 45 rad/s²
        let t = text().replace("tau0_nm = 8.213", "tau0_nm = 50.0");
        let e = PitcherProfile::from_toml(&t, Path::new("x.toml")).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("initial.tau0_nm"), "{e}");
        assert!(
            e.expected
                .contains("the shoulder spring's τ_s(qm − q1) = τ_s(0.07) = 8.09 N·m"),
            "{e}"
        );
        // an elbow angle its spring and gravity do not hold
        let t = text().replace("q2_rad = -0.172", "q2_rad = -0.5");
        let e = PitcherProfile::from_toml(&t, Path::new("x.toml")).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("initial.q2_rad"), "{e}");
        assert!(e.expected.contains("q̈2 = 38.51 rad/s²"), "{e}");
        // the paper's start (44), rounded as printed, is at rest within the tolerances
        let t = text().replace("tau0_nm = 8.213", "tau0_nm = 8.09");
        PitcherProfile::from_toml(&t, Path::new("x.toml")).unwrap();
    }

    #[test]
    fn a_grid_of_one_step_fails_at_read_time() {
        // dt_s = horizon_s makes N = 1 (issue 12 §8): refused here, with file, line and key.
        let t = text().replace("dt_s = 0.0025", "dt_s = 2.0");
        let e = PitcherProfile::from_toml(&t, Path::new("x.toml")).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("discretisation.dt_s"), "{e}");
        let line = t.lines().position(|l| l.starts_with("dt_s")).unwrap() + 1;
        assert_eq!(e.line, Some(line), "{e}");
        // Inside dt_s's own range but N = 10000 (> 4000 steps): the grid check names N.
        let t = text()
            .replace("horizon_s = 2.0", "horizon_s = 10.0")
            .replace("dt_s = 0.0025", "dt_s = 0.001");
        let e = PitcherProfile::from_toml(&t, Path::new("x.toml")).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("discretisation.dt_s"), "{e}");
        assert!(e.expected.contains("(found N = 10000)"), "{e}");
        // A stiff elbow that Heun's method cannot resolve at Δt = 2.5 ms.
        let t = text().replace(
            "elbow_stiffness_nm_per_rad = 14.1543",
            "elbow_stiffness_nm_per_rad = 9000",
        );
        let e = PitcherProfile::from_toml(&t, Path::new("x.toml")).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("discretisation.dt_s"), "{e}");
        assert!(e.expected.contains("elbow spring"), "{e}");
    }

    #[test]
    fn the_dlr_profile_resolves_its_springs() {
        // Elbow ω = √(14.15/0.236) ≈ 7.7 rad/s, shoulder at the fit's edge √(1534/0.934) ≈ 40.5
        // rad/s: at Δt = 2.5 ms, N = 800 both grow by far less than one e-fold.
        let p = PitcherProfile::from_toml(&text(), Path::new("dlr.toml")).unwrap();
        let a = &p.arm;
        let i_e = a.i2_kg_m2 + a.m2_kg * a.lc2_m.powi(2) + a.ball_mass_kg * a.l2_m.powi(2);
        let w_e = (a.elbow_stiffness_nm_per_rad / i_e).sqrt();
        assert!((w_e - 7.74).abs() < 0.05, "{w_e}");
        assert!(heun_growth(w_e, 0.0025, 800) < 1e-4);
        assert!(heun_growth(40.5, 0.0025, 800) < 0.02);
    }
}
