//! Bat profiles (`profiles/bats/*.toml`): parsing and validation.
//!
//! SI units everywhere, units in the key names. Every struct denies unknown fields, so a typo
//! is an error naming the file, the line and the key. Values are checked after parsing against
//! the physical ranges of [`ranges`]; each error names the file, the line, the dotted key, the
//! value as written and the range with its reason.
//!
//! Tables (required unless marked optional):
//! - `name`, optional `description`;
//! - `[bat]`: `length_m`, `youngs_modulus_pa`, `density_kg_m3`, `damping_ratio` (modal, all
//!   modes), optional `second_moment_m4` (uniform sections only); and either `[bat.section]`
//!   (`shape` = `circle` | `tube` | `rectangle` | `square` | `semicircle` with its sizes) or
//!   `[[bat.stations]]` (`x_m` from the handle end, strictly increasing from 0 to `length_m`;
//!   `outer_diameter_m`; `inner_diameter_m`, 0 for solid; linear in between);
//! - `[joint]`: `stiffness_nm_per_rad` (γ);
//! - `[range]`: `start_m`, `length_m` (inside the bat);
//! - `[ball]`: `mass_kg`, `radius_m`, `restitution` and `contact_time_s` (against a rigid wall;
//!   they set the contact spring and dashpot, see `impact.rs`);
//! - `[sensor]`: `rate_hz`, `torque_noise_nm`, `angle_noise_rad`, `anti_aliasing`;
//! - `[swing]`, `[controller]` (optional, defaults in [`SwingSettings`], [`ControllerSettings`]);
//! - `[rig]` (optional): the simulated rig's `swing_duration_s`, the modelled time of one swing
//!   cycle ([`RigSettings`]; the session's time axis and `swinglab rig serve`'s pace);
//! - `[features]` (optional), how the model and the features are computed:
//!   | key | values (default) | meaning |
//!   |---|---|---|
//!   | `amplitude` | `"energy"` \| `"peak"` (`energy`) | "‖·‖" of eq. 29–31 (ERRATA 3) |
//!   | `source` | `"modal"` \| `"sampled"` (`modal`) | where `bat sweep` takes the features from |
//!   | `cutoff_hz` | 0.1–50000, f1 < c < the highest mode (√(f1·f2)) | c of eq. 31 (ERRATA 6) |
//!   | `modes` | 2–40 (10) | modes kept (Sec. III: ten) |
//!   | `model` | `"analytic"` \| `"fe"` (analytic if uniform) | modal model |
//!   | `elements` | 4–1000, ≥ 2 × modes (100) | FE elements |
//!   | `contact` | `"spring-dashpot"` \| `"impulsive"` (`spring-dashpot`) | impact model |
//!   | `window_s` | 0.005–2 (one period of mode 1) | analysis window of sampled features |
//!   | `impulse_moment_nm_s` | 0.01–1000 (none) | impulsive only: fix p × J as in Fig. 3 |

use crate::profile::{Checker, ProfileError, parse_toml, read_text};
use serde::Deserialize;
use std::path::{Path, PathBuf};

// ---------------------------------------------------------------------------------------------
// Raw TOML layout
// ---------------------------------------------------------------------------------------------

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawProfile {
    name: String,
    #[serde(default)]
    description: Option<String>,
    bat: RawBat,
    joint: RawJoint,
    range: RawRange,
    ball: RawBall,
    sensor: RawSensor,
    #[serde(default)]
    swing: RawSwing,
    #[serde(default)]
    controller: RawController,
    #[serde(default)]
    rig: RawRigSettings,
    #[serde(default)]
    features: RawFeatures,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBat {
    length_m: f64,
    youngs_modulus_pa: f64,
    density_kg_m3: f64,
    damping_ratio: f64,
    #[serde(default)]
    second_moment_m4: Option<f64>,
    #[serde(default)]
    section: Option<RawSection>,
    #[serde(default)]
    stations: Option<Vec<RawStation>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSection {
    shape: String,
    #[serde(default)]
    diameter_m: Option<f64>,
    #[serde(default)]
    inner_diameter_m: Option<f64>,
    #[serde(default)]
    width_m: Option<f64>,
    #[serde(default)]
    depth_m: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStation {
    x_m: f64,
    outer_diameter_m: f64,
    inner_diameter_m: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawJoint {
    stiffness_nm_per_rad: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRange {
    start_m: f64,
    length_m: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBall {
    mass_kg: f64,
    radius_m: f64,
    restitution: f64,
    contact_time_s: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSensor {
    rate_hz: f64,
    torque_noise_nm: f64,
    angle_noise_rad: f64,
    anti_aliasing: bool,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSwing {
    reference_velocity_rad_s: Option<f64>,
    robot_inertia_kg_m2: Option<f64>,
    robot_inertia_gradient_kg_m: Option<f64>,
    swing_radius_m: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawController {
    alpha: Option<f64>,
    tolerance_m: Option<f64>,
    max_swings: Option<i64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRigSettings {
    swing_duration_s: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFeatures {
    amplitude: Option<String>,
    source: Option<String>,
    cutoff_hz: Option<f64>,
    modes: Option<i64>,
    model: Option<String>,
    elements: Option<i64>,
    contact: Option<String>,
    window_s: Option<f64>,
    impulse_moment_nm_s: Option<f64>,
}

// ---------------------------------------------------------------------------------------------
// Validated profile
// ---------------------------------------------------------------------------------------------

/// A validated bat profile.
#[derive(Debug, Clone)]
pub struct BatProfile {
    pub name: String,
    pub description: Option<String>,
    pub path: PathBuf,
    /// The TOML text as read (recorded to MCAP).
    pub source_text: String,
    /// `[range] start_m`: p of x = 0, measured from the handle end.
    pub range_start_m: f64,
    /// `[range] length_m`: 0.3 m in the paper (Sec. IV-A).
    pub range_length_m: f64,
    pub sensor: SensorSettings,
    pub swing: SwingSettings,
    pub controller: ControllerSettings,
    pub rig: RigSettings,
    pub bat: BatGeometry,
    pub joint: JointSettings,
    pub ball: BallSettings,
    pub features: FeatureSettings,
}

/// `[sensor]`: what the robot's sensors record.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorSettings {
    pub rate_hz: f64,
    /// Standard deviation of white torque noise per sample.
    pub torque_noise_nm: f64,
    /// Standard deviation of white joint-angle noise per sample.
    pub angle_noise_rad: f64,
    /// Analog anti-aliasing filter before sampling (4th-order Butterworth at 0.4 × rate).
    pub anti_aliasing: bool,
}

/// `[swing]`: the robot side of the swing (Sec. IV-A/B). All optional.
#[derive(Debug, Clone, PartialEq)]
pub struct SwingSettings {
    /// π/2 rad/s at the least-extended configuration x = 0 (Sec. IV-B).
    pub reference_velocity_rad_s: f64,
    /// Robot links + reflected motor inertia about the swing axis at x = 0.
    pub robot_inertia_kg_m2: f64,
    /// dZ/dx of the robot part as the configuration extends (linear model of eq. 36).
    pub robot_inertia_gradient_kg_m: f64,
    /// Swing axis to the bat's handle end; bat speed at p is ω·(swing_radius_m + p).
    pub swing_radius_m: f64,
}

/// `[controller]`: Sec. IV-C/D. All optional.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerSettings {
    /// Weight of the normalised jerk Jerk_n = Jerk / Jerk of the first hit (ERRATA 5) in the
    /// cost H (eq. 37; see `hitter::controller` for the cost forms).
    pub alpha: f64,
    /// Stop when the planned step is below this.
    pub tolerance_m: f64,
    /// Swing budget.
    pub max_swings: usize,
}

/// `[rig]`: the simulated rig (in process and behind `swinglab rig serve`). Optional.
#[derive(Debug, Clone, PartialEq)]
pub struct RigSettings {
    /// Modelled duration of one swing cycle (approach, swing through the ball, return), s; the
    /// impact at its middle. A cycle shorter than twice the sampled record is stretched to it.
    pub swing_duration_s: f64,
}

impl Default for RigSettings {
    fn default() -> Self {
        Self {
            swing_duration_s: crate::rig::sim::DEFAULT_SWING_DURATION_S,
        }
    }
}

/// `[joint]`.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSettings {
    /// γ of eq. (14).
    pub stiffness_nm_per_rad: f64,
}

/// `[ball]`: the ball and the contact model's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct BallSettings {
    pub mass_kg: f64,
    pub radius_m: f64,
    /// Coefficient of restitution of the ball against a rigid, immovable wall. Sets the
    /// contact dashpot (see `impact.rs`).
    pub restitution: f64,
    /// Duration of the ball's contact with a rigid wall. Sets the contact spring.
    pub contact_time_s: f64,
}

/// The bat's cross-section.
#[derive(Debug, Clone, PartialEq)]
pub enum Section {
    Circle {
        diameter_m: f64,
    },
    Tube {
        diameter_m: f64,
        inner_diameter_m: f64,
    },
    /// `depth_m` is the size along the swing direction (the bending direction).
    Rectangle {
        width_m: f64,
        depth_m: f64,
    },
    Square {
        width_m: f64,
    },
    /// The flat face hits: bending about the centroidal axis parallel to the flat face.
    Semicircle {
        diameter_m: f64,
    },
}

impl Section {
    pub fn area_m2(&self) -> f64 {
        use std::f64::consts::PI;
        match *self {
            Section::Circle { diameter_m: d } => PI * d * d / 4.0,
            Section::Tube {
                diameter_m: d,
                inner_diameter_m: di,
            } => PI * (d * d - di * di) / 4.0,
            Section::Rectangle { width_m, depth_m } => width_m * depth_m,
            Section::Square { width_m } => width_m * width_m,
            Section::Semicircle { diameter_m: d } => PI * d * d / 8.0,
        }
    }

    /// Second moment of area about the neutral axis perpendicular to the swing plane.
    pub fn second_moment_m4(&self) -> f64 {
        use std::f64::consts::PI;
        match *self {
            Section::Circle { diameter_m: d } => PI * d.powi(4) / 64.0,
            Section::Tube {
                diameter_m: d,
                inner_diameter_m: di,
            } => PI * (d.powi(4) - di.powi(4)) / 64.0,
            Section::Rectangle { width_m, depth_m } => width_m * depth_m.powi(3) / 12.0,
            Section::Square { width_m } => width_m.powi(4) / 12.0,
            // Semicircle of radius r about its centroidal axis parallel to the diameter:
            // I = (π/8 − 8/(9π)) r⁴ (standard table value, e.g. Roark's Formulas, Table A.1).
            Section::Semicircle { diameter_m: d } => {
                let r = d / 2.0;
                (PI / 8.0 - 8.0 / (9.0 * PI)) * r.powi(4)
            }
        }
    }
}

/// One station of a non-uniform bat; diameters vary linearly between stations.
#[derive(Debug, Clone, PartialEq)]
pub struct Station {
    pub x_m: f64,
    pub outer_diameter_m: f64,
    pub inner_diameter_m: f64,
}

/// Uniform or non-uniform cross-section along the bat.
#[derive(Debug, Clone, PartialEq)]
pub enum Geometry {
    Uniform(Section),
    Stations(Vec<Station>),
}

/// `[bat]`.
#[derive(Debug, Clone, PartialEq)]
pub struct BatGeometry {
    pub length_m: f64,
    pub youngs_modulus_pa: f64,
    pub density_kg_m3: f64,
    /// Modal damping ratio, the same for every mode.
    pub damping_ratio: f64,
    /// Override of the section's second moment (uniform bats only).
    pub second_moment_override_m4: Option<f64>,
    pub geometry: Geometry,
}

impl BatGeometry {
    pub fn is_uniform(&self) -> bool {
        matches!(self.geometry, Geometry::Uniform(_))
    }

    /// (A(x), I(x)) at position x from the handle end.
    pub fn section_at(&self, x_m: f64) -> (f64, f64) {
        use std::f64::consts::PI;
        match &self.geometry {
            Geometry::Uniform(s) => (
                s.area_m2(),
                self.second_moment_override_m4
                    .unwrap_or_else(|| s.second_moment_m4()),
            ),
            Geometry::Stations(st) => {
                let x = x_m.clamp(st[0].x_m, st[st.len() - 1].x_m);
                let mut i = 0;
                while i + 2 < st.len() && x > st[i + 1].x_m {
                    i += 1;
                }
                let (a, b) = (&st[i], &st[i + 1]);
                let t = ((x - a.x_m) / (b.x_m - a.x_m)).clamp(0.0, 1.0);
                let d = a.outer_diameter_m + t * (b.outer_diameter_m - a.outer_diameter_m);
                let di = a.inner_diameter_m + t * (b.inner_diameter_m - a.inner_diameter_m);
                (
                    PI * (d * d - di * di) / 4.0,
                    PI * (d.powi(4) - di.powi(4)) / 64.0,
                )
            }
        }
    }

    /// Positions where the section changes slope (element boundaries for the FE mesh).
    pub fn breakpoints_m(&self) -> Vec<f64> {
        match &self.geometry {
            Geometry::Uniform(_) => vec![0.0, self.length_m],
            Geometry::Stations(st) => st.iter().map(|s| s.x_m).collect(),
        }
    }
}

/// Which amplitude "‖·‖" means in eq. (29)–(31) (ERRATA 3); see [`crate::signal`].
pub use crate::signal::AmplitudeDefinition;

/// Where the sweep's features come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FeatureSource {
    /// From the modal amplitudes after contact (noise-free, no sensor).
    Modal,
    /// Through the simulated sensor (sampling, anti-aliasing, noise), then filtered.
    Sampled,
}

/// Which modal model the rig uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelKind {
    Analytic,
    FiniteElement,
}

/// The impact model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactModel {
    /// The paper's impulse f = J δ(x−p) δ(t) (eq. 8, 27).
    Impulsive,
    /// Ball mass against a contact spring + dashpot (see `impact.rs`).
    SpringDashpot,
}

/// `[features]`: how the modal model and the sweet-spot features are computed.
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureSettings {
    pub amplitude: AmplitudeDefinition,
    pub source: FeatureSource,
    /// None: between f1 and f2 of the bat in hand (ERRATA 6), √(f1·f2).
    pub cutoff_hz: Option<f64>,
    /// Number of modes kept (the paper considered ten, Sec. III).
    pub modes: usize,
    pub model: ModelKind,
    /// FE elements (≈ over the whole bat).
    pub elements: usize,
    pub contact: ContactModel,
    /// Analysis window after impact for sampled features; None: one period of mode 1.
    pub window_s: Option<f64>,
    /// The paper's Fig. 3 normalisation of the impulsive model: J = M / p with the moment of
    /// the impulse about the joint M = p × J fixed ("pXJ = 10 Nm", Sec. III). Applies to the
    /// vibration (features) only; the ball's exit speed always comes from the collision.
    /// None: J from the ball collision.
    pub impulse_moment_nm_s: Option<f64>,
}

impl Default for SwingSettings {
    fn default() -> Self {
        Self {
            // Sec. IV-B: q̇1 = q̇6 = π/2 rad/s at the least-extended configuration.
            reference_velocity_rad_s: std::f64::consts::FRAC_PI_2,
            // Assumed: LWR III links + reflected rotor inertia about the swing axis; the paper
            // gives no number. ~1.5 kg·m² of links (≈14 kg at ≈0.3 m) plus ≈0.5 kg·m² of
            // rotor inertia times gear ratio squared.
            robot_inertia_kg_m2: 2.0,
            // Assumed: extending the arm by 0.3 m over the range adds ≈0.6 kg·m².
            robot_inertia_gradient_kg_m: 2.0,
            // Assumed: swing axis (joint 1) to the handle end, an LWR III reach scale.
            swing_radius_m: 0.4,
        }
    }
}

impl Default for ControllerSettings {
    fn default() -> Self {
        Self {
            // Weight of the jerk normalised by the first hit's jerk (ERRATA 5). On the simulated
            // rigs the jerk feature does not track the sweet spot: at α ≥ 0.1 it pulls the search
            // 1–3 cm off the τ_ratio maximum, α ≤ 0.05 keeps every seeded run within 1 cm by
            // swing 5 (scan over α = 0, 0.02, 0.05, 0.1, 0.2, 0.5 in `session::study`).
            alpha: 0.02,
            // Finer than the paper's 2 cm test grid (Sec. IV-C).
            tolerance_m: 0.005,
            // The paper's Fig. 7 shows nine swings.
            max_swings: 9,
        }
    }
}

/// The cross-check of `features.cutoff_hz` with `sensor.rate_hz` when a profile is read: the
/// cut-off below the sensor's Nyquist frequency, or the high band of eq. (31) is not sampled.
/// A cut-off given instead of the profile's is held to it too (`Rig::check_cutoff_override`).
pub fn check_cutoff_below_nyquist(cutoff_hz: f64, rate_hz: f64) -> Result<(), String> {
    if cutoff_hz >= rate_hz / 2.0 {
        return Err(format!(
            "expected a cut-off below the sensor's Nyquist frequency, sensor.rate_hz / 2 = {} Hz \
             (the high band must be sampled)",
            crate::profile::number(rate_hz / 2.0)
        ));
    }
    Ok(())
}

/// The physical range of every numeric key of a bat profile, checked when the profile is read
/// (`FILE:LINE: key KEY = VALUE: expected A ≤ KEY ≤ B UNIT (why)`). Keys whose bounds depend
/// on other keys are cross-checked after their own range (see [`BatProfile::from_toml`]):
/// `range.start_m + range.length_m ≤ bat.length_m`, inner diameters below the outer ones by two
/// walls of [`MIN_WALL_M`], stations from 0 to `bat.length_m`, `features.elements ≥ 2 ×
/// features.modes`, `features.cutoff_hz` below the sensor's Nyquist frequency,
/// `controller.tolerance_m < range.length_m`, the robot's inertia ≥ 0 over the range; and,
/// once the modes are known (`Rig::new`), the cut-off between f1 and the highest mode with the
/// first mode above it below Nyquist, and the work budgets of `rig.rs`.
pub mod ranges {
    use crate::profile::Range;

    pub const LENGTH_M: Range = Range::new(
        0.1,
        3.0,
        "m",
        "a 10 cm test bar to 3 m, beyond any bat (MLB Rule 3.02: at most 42 in = 1.07 m)",
    );
    pub const YOUNGS_MODULUS_PA: Range = Range::new(
        1e6,
        1.2e12,
        "Pa",
        "rubber (≈1 MPa) to diamond (1.2 TPa), the stiffest bulk solid",
    );
    pub const DENSITY_KG_M3: Range = Range::new(
        10.0,
        22_600.0,
        "kg/m³",
        "a rigid foam (≈10 kg/m³) to osmium (22,590 kg/m³), the densest element",
    );
    pub const DAMPING_RATIO: Range = Range::new(
        0.0,
        0.5,
        "",
        "bats' modal tests give 0.001–0.02; the free-vibration features assume underdamped modes",
    );
    pub const SECOND_MOMENT_M4: Range = Range::new(
        1e-14,
        1e-3,
        "m⁴",
        "the second moments of the allowed sections, 2 mm to 0.3 m across (πd⁴/64: 7.9e-13 to 4e-4)",
    );
    /// Diameters, widths and depths of sections and stations.
    pub const SIZE_M: Range = Range::new(
        0.002,
        0.3,
        "m",
        "a 2 mm wire to 30 cm, 4.5 times the MLB barrel limit (Rule 3.02: 2.61 in = 6.6 cm)",
    );
    pub const STATIONS: Range = Range::new(
        2.0,
        200.0,
        "",
        "one station every 5 mm of a 1 m bat; every interval becomes at least one FE element",
    );
    pub const JOINT_STIFFNESS_NM_PER_RAD: Range = Range::new(
        10.0,
        1e7,
        "N·m/rad",
        "a compliant series-elastic joint (≈10 N·m/rad) to a rigid industrial joint; Sec. III: 500",
    );
    pub const RANGE_LENGTH_M: Range = Range::new(
        0.02,
        3.0,
        "m",
        "at least the paper's 2 cm test grid (Sec. IV-C); the robot's range is 0.3 m (Sec. IV-A)",
    );
    pub const BALL_MASS_KG: Range = Range::new(
        0.001,
        1.0,
        "kg",
        "a 1 g pellet to 1 kg; a baseball is 0.145 kg (MLB Rule 3.01), a tennis ball 0.058 kg",
    );
    pub const BALL_RADIUS_M: Range = Range::new(
        0.005,
        0.15,
        "m",
        "a 1 cm marble to a 30 cm ball; a baseball is 0.037 m, a football 0.11 m",
    );
    pub const RESTITUTION: Range = Range::new(
        0.01,
        1.0,
        "",
        "a nearly dead ball to a perfectly elastic one; e → 0 makes the contact dashpot critical",
    );
    pub const CONTACT_TIME_S: Range = Range::new(
        1e-5,
        0.05,
        "s",
        "steel on steel (tens of µs, Hertz) to a soft foam ball; a tennis ball 4–5 ms (Brody)",
    );
    pub const RATE_HZ: Range = Range::new(
        100.0,
        100_000.0,
        "Hz",
        "slow industrial F/T sensors (100 Hz) to laboratory DAQ (100 kHz); ATI Net F/T: 7 kHz",
    );
    pub const TORQUE_NOISE_NM: Range = Range::new(
        0.0,
        10.0,
        "N·m",
        "none to the size of the impact torques themselves (p × J = 10 N·m, Sec. III)",
    );
    pub const ANGLE_NOISE_RAD: Range = Range::new(
        0.0,
        0.1,
        "rad",
        "none to a 6-bit encoder's step; a 20-bit encoder's quantisation noise is 1.7e-6 rad",
    );
    pub const REFERENCE_VELOCITY_RAD_S: Range = Range::new(
        0.01,
        20.0,
        "rad/s",
        "Sec. IV-B: π/2 rad/s; 20 rad/s is a professional swing (≈35 m/s at 1.7 m from the axis)",
    );
    pub const ROBOT_INERTIA_KG_M2: Range = Range::new(
        0.0,
        100.0,
        "kg·m²",
        "the bat alone to a large industrial arm; an LWR III is ≈2 kg·m² about joint 1",
    );
    pub const ROBOT_INERTIA_GRADIENT_KG_M: Range = Range::new(
        -100.0,
        100.0,
        "kg·m",
        "dZ/dx of an arm extending along the bat: ±100 kg·m is ±30 kg·m² over a 0.3 m range",
    );
    pub const SWING_RADIUS_M: Range = Range::new(
        0.0,
        3.0,
        "m",
        "the swing axis to the handle end: 0 (on the axis) to an arm's reach (LWR III: ≈1 m)",
    );
    pub const ALPHA: Range = Range::new(
        0.0,
        10.0,
        "",
        "the jerk weight of eq. (37); Jerk is normalised by the first hit's, so α ≫ 1 ignores τ_ratio",
    );
    pub const TOLERANCE_M: Range = Range::new(
        0.0,
        0.1,
        "m",
        "0 stops on the swing budget only; the paper tests on a 2 cm grid (Sec. IV-C)",
    );
    pub const MAX_SWINGS: Range = Range::new(
        3.0,
        10_000.0,
        "",
        "the controller needs 3 initial swings (Sec. IV-C); at most the per-command cap",
    );
    pub const SWING_DURATION_S: Range = Range::new(
        0.1,
        crate::rig::protocol::MAX_MOTION_DURATION_S,
        "s",
        "a simulated swing cycle: ~its sampled record (0.1 s) to the protocol's longest motion",
    );
    pub const CUTOFF_HZ: Range = Range::new(
        0.1,
        50_000.0,
        "Hz",
        "bats bend at 1 Hz–10 kHz; 50 kHz is the Nyquist frequency of the fastest sensor allowed",
    );
    pub const MODES: Range = Range::new(
        2.0,
        40.0,
        "",
        "mode 1 and at least one above the cut-off; the paper keeps ten (Sec. III)",
    );
    pub const ELEMENTS: Range = Range::new(
        4.0,
        1000.0,
        "",
        "the dense FE eigensolver's work grows as elements³: 1000 elements take ≈10 s",
    );
    pub const WINDOW_S: Range = Range::new(
        0.005,
        2.0,
        "s",
        "a period of a 200 Hz mode to 2 s, the default's upper clamp (bounds a hit's samples)",
    );
    pub const IMPULSE_MOMENT_NM_S: Range = Range::new(
        0.01,
        1000.0,
        "N·m·s",
        "p × J held fixed along the bat; Sec. III: 10",
    );

    /// Every numeric key with its range (for the docs and the tests). Stations use
    /// `bat.stations[i].…`; `range.start_m` and the inner diameters are cross-checked only.
    pub const KEYS: &[(&str, &Range)] = &[
        ("bat.length_m", &LENGTH_M),
        ("bat.youngs_modulus_pa", &YOUNGS_MODULUS_PA),
        ("bat.density_kg_m3", &DENSITY_KG_M3),
        ("bat.damping_ratio", &DAMPING_RATIO),
        ("bat.second_moment_m4", &SECOND_MOMENT_M4),
        ("bat.section.diameter_m", &SIZE_M),
        ("bat.section.width_m", &SIZE_M),
        ("bat.section.depth_m", &SIZE_M),
        ("bat.stations[i].outer_diameter_m", &SIZE_M),
        ("joint.stiffness_nm_per_rad", &JOINT_STIFFNESS_NM_PER_RAD),
        ("range.length_m", &RANGE_LENGTH_M),
        ("ball.mass_kg", &BALL_MASS_KG),
        ("ball.radius_m", &BALL_RADIUS_M),
        ("ball.restitution", &RESTITUTION),
        ("ball.contact_time_s", &CONTACT_TIME_S),
        ("sensor.rate_hz", &RATE_HZ),
        ("sensor.torque_noise_nm", &TORQUE_NOISE_NM),
        ("sensor.angle_noise_rad", &ANGLE_NOISE_RAD),
        ("swing.reference_velocity_rad_s", &REFERENCE_VELOCITY_RAD_S),
        ("swing.robot_inertia_kg_m2", &ROBOT_INERTIA_KG_M2),
        (
            "swing.robot_inertia_gradient_kg_m",
            &ROBOT_INERTIA_GRADIENT_KG_M,
        ),
        ("swing.swing_radius_m", &SWING_RADIUS_M),
        ("controller.alpha", &ALPHA),
        ("controller.tolerance_m", &TOLERANCE_M),
        ("controller.max_swings", &MAX_SWINGS),
        ("rig.swing_duration_s", &SWING_DURATION_S),
        ("features.cutoff_hz", &CUTOFF_HZ),
        ("features.modes", &MODES),
        ("features.elements", &ELEMENTS),
        ("features.window_s", &WINDOW_S),
        ("features.impulse_moment_nm_s", &IMPULSE_MOMENT_NM_S),
    ];
}

/// Thinnest tube wall: 0.1 mm, a drink can's (thinner is foil, not a bat).
pub const MIN_WALL_M: f64 = 1e-4;

/// `v` to 3 significant digits (for values in messages).
pub(crate) fn sig3(v: f64) -> f64 {
    format!("{v:.2e}").parse().unwrap_or(v)
}

/// How far `bat.second_moment_m4` may depart from its section's own value, as a factor either
/// way: an override corrects the section's idealisation (the paper's 1 m bat uses the polar
/// moment, 2× the area moment, ERRATA 2); beyond a factor 4 the numbers are mistyped (a 5000×
/// override made `run` blame a valid `sensor.rate_hz` for the bat's 5 kHz f2).
pub const MAX_SECOND_MOMENT_RATIO: f64 = 4.0;

/// Longest `description`.
pub const MAX_DESCRIPTION_CHARS: usize = 1000;

impl BatProfile {
    /// Read and validate a profile file.
    pub fn load(path: &Path) -> Result<Self, ProfileError> {
        let text = read_text(path)?;
        Self::from_toml(&text, path)
    }

    /// An error about `key` of this profile (file, line and value as written), for the checks
    /// that need the modes (`Rig::new`).
    pub fn error(&self, key: &str, value: impl std::fmt::Display, expected: &str) -> ProfileError {
        Checker::new(&self.source_text, &self.path).error(key, value, expected)
    }

    /// Parse and validate profile text; `path` names the file in errors.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, ProfileError> {
        use ranges as r;
        crate::profile::check_kind(text, path, true)?;
        let raw: RawProfile = parse_toml(text, path)?;
        let c = Checker::new(text, path);
        let name = crate::profile::check_name(&c, "name", &raw.name)?;
        let description = match raw.description {
            Some(d) if d.chars().count() > MAX_DESCRIPTION_CHARS => {
                return Err(c.error(
                    "description",
                    format!("{d:?}"),
                    &format!("expected at most {MAX_DESCRIPTION_CHARS} characters"),
                ));
            }
            d => d,
        };

        // [bat]
        let b = &raw.bat;
        let length_m = c.range("bat.length_m", b.length_m, &r::LENGTH_M)?;
        let youngs = c.range(
            "bat.youngs_modulus_pa",
            b.youngs_modulus_pa,
            &r::YOUNGS_MODULUS_PA,
        )?;
        let density = c.range("bat.density_kg_m3", b.density_kg_m3, &r::DENSITY_KG_M3)?;
        let damping = c.range("bat.damping_ratio", b.damping_ratio, &r::DAMPING_RATIO)?;
        let i_override = match b.second_moment_m4 {
            Some(v) => Some(c.range("bat.second_moment_m4", v, &r::SECOND_MOMENT_M4)?),
            None => None,
        };
        let geometry = match (&b.section, &b.stations) {
            (Some(_), Some(_)) => {
                return Err(c.error(
                    "bat.section",
                    "[bat.section] and [[bat.stations]]",
                    "expected either a uniform [bat.section] or [[bat.stations]], not both",
                ));
            }
            (None, None) => {
                return Err(c.missing(
                    "bat.section",
                    "bat",
                    "missing: expected a uniform [bat.section] or [[bat.stations]]",
                ));
            }
            (Some(s), None) => {
                let sec = section(&c, s)?;
                if let Some(v) = i_override {
                    let own = sec.second_moment_m4();
                    let ratio = v / own;
                    if !(1.0 / MAX_SECOND_MOMENT_RATIO..=MAX_SECOND_MOMENT_RATIO).contains(&ratio) {
                        return Err(c.error(
                            "bat.second_moment_m4",
                            v,
                            &format!(
                                "expected an override within a factor {MAX_SECOND_MOMENT_RATIO} \
                                 of the [bat.section]'s own second moment {} m⁴, found {}× it: \
                                 the section or the override is mistyped (the paper's 1 m bat \
                                 needs 2×, ERRATA 2)",
                                crate::profile::number(sig3(own)),
                                crate::profile::number(sig3(ratio)),
                            ),
                        ));
                    }
                }
                Geometry::Uniform(sec)
            }
            (None, Some(st)) => {
                if let Some(v) = i_override {
                    return Err(c.error(
                        "bat.second_moment_m4",
                        v,
                        "an override of the second moment applies to a uniform [bat.section] only",
                    ));
                }
                Geometry::Stations(stations(&c, st, length_m)?)
            }
        };

        // [joint]
        let gamma = c.range(
            "joint.stiffness_nm_per_rad",
            raw.joint.stiffness_nm_per_rad,
            &r::JOINT_STIFFNESS_NM_PER_RAD,
        )?;

        // [range]
        let range_length_m = c.range("range.length_m", raw.range.length_m, &r::RANGE_LENGTH_M)?;
        let range_length_m = c.within(
            "range.length_m",
            range_length_m,
            (r::RANGE_LENGTH_M.min, length_m),
            "m",
            &format!("the range lies on the bat, bat.length_m = {length_m} m"),
        )?;
        let range_start_m = c.within(
            "range.start_m",
            raw.range.start_m,
            (0.0, length_m - range_length_m),
            "m",
            &format!(
                "from the handle end; the range of length_m = {range_length_m} m must end on the \
                 bat, bat.length_m = {length_m} m"
            ),
        )?;

        // [ball]
        let ball = BallSettings {
            mass_kg: c.range("ball.mass_kg", raw.ball.mass_kg, &r::BALL_MASS_KG)?,
            radius_m: c.range("ball.radius_m", raw.ball.radius_m, &r::BALL_RADIUS_M)?,
            restitution: c.range("ball.restitution", raw.ball.restitution, &r::RESTITUTION)?,
            contact_time_s: c.range(
                "ball.contact_time_s",
                raw.ball.contact_time_s,
                &r::CONTACT_TIME_S,
            )?,
        };

        // [sensor]
        let sensor = SensorSettings {
            rate_hz: c.range("sensor.rate_hz", raw.sensor.rate_hz, &r::RATE_HZ)?,
            torque_noise_nm: c.range(
                "sensor.torque_noise_nm",
                raw.sensor.torque_noise_nm,
                &r::TORQUE_NOISE_NM,
            )?,
            angle_noise_rad: c.range(
                "sensor.angle_noise_rad",
                raw.sensor.angle_noise_rad,
                &r::ANGLE_NOISE_RAD,
            )?,
            anti_aliasing: raw.sensor.anti_aliasing,
        };

        // [swing]
        let d = SwingSettings::default();
        let s = &raw.swing;
        let swing = SwingSettings {
            reference_velocity_rad_s: c.range_or(
                "swing.reference_velocity_rad_s",
                s.reference_velocity_rad_s,
                d.reference_velocity_rad_s,
                &r::REFERENCE_VELOCITY_RAD_S,
            )?,
            robot_inertia_kg_m2: c.range_or(
                "swing.robot_inertia_kg_m2",
                s.robot_inertia_kg_m2,
                d.robot_inertia_kg_m2,
                &r::ROBOT_INERTIA_KG_M2,
            )?,
            robot_inertia_gradient_kg_m: c.range_or(
                "swing.robot_inertia_gradient_kg_m",
                s.robot_inertia_gradient_kg_m,
                d.robot_inertia_gradient_kg_m,
                &r::ROBOT_INERTIA_GRADIENT_KG_M,
            )?,
            swing_radius_m: c.range_or(
                "swing.swing_radius_m",
                s.swing_radius_m,
                d.swing_radius_m,
                &r::SWING_RADIUS_M,
            )?,
        };
        // The robot's own inertia Z_robot + dZ/dx·x stays ≥ 0 over the range (eq. 36).
        let z_end = swing.robot_inertia_kg_m2 + swing.robot_inertia_gradient_kg_m * range_length_m;
        if z_end < 0.0 {
            let key = if s.robot_inertia_gradient_kg_m.is_some() {
                "swing.robot_inertia_gradient_kg_m"
            } else {
                "swing.robot_inertia_kg_m2"
            };
            return Err(c.error(
                key,
                crate::profile::number(swing.robot_inertia_gradient_kg_m),
                &format!(
                    "expected robot_inertia_kg_m2 + robot_inertia_gradient_kg_m × range.length_m \
                     ≥ 0 (an inertia is never negative), found {} kg·m² at the end of the range",
                    crate::profile::number(z_end)
                ),
            ));
        }

        // [controller]
        let d = ControllerSettings::default();
        let k = &raw.controller;
        let tolerance_m = c.range_or(
            "controller.tolerance_m",
            k.tolerance_m,
            d.tolerance_m,
            &r::TOLERANCE_M,
        )?;
        if tolerance_m >= range_length_m {
            return Err(c.error(
                if k.tolerance_m.is_some() {
                    "controller.tolerance_m"
                } else {
                    "range.length_m"
                },
                tolerance_m,
                &format!(
                    "expected controller.tolerance_m ({tolerance_m} m) < range.length_m \
                     ({range_length_m} m): a tolerance as wide as the range stops before searching"
                ),
            ));
        }
        let controller = ControllerSettings {
            alpha: c.range_or("controller.alpha", k.alpha, d.alpha, &r::ALPHA)?,
            tolerance_m,
            max_swings: match k.max_swings {
                Some(n) => c.count("controller.max_swings", n, &r::MAX_SWINGS)?,
                None => d.max_swings,
            },
        };

        // [rig]
        let rig = RigSettings {
            swing_duration_s: c.range_or(
                "rig.swing_duration_s",
                raw.rig.swing_duration_s,
                RigSettings::default().swing_duration_s,
                &r::SWING_DURATION_S,
            )?,
        };

        // [features]
        let f = &raw.features;
        let amplitude = match f.amplitude.as_deref() {
            None | Some("energy") => AmplitudeDefinition::Energy,
            Some("peak") => AmplitudeDefinition::Peak,
            Some(o) => {
                return Err(c.error(
                    "features.amplitude",
                    format!("{o:?}"),
                    "expected \"energy\" or \"peak\"",
                ));
            }
        };
        let source = match f.source.as_deref() {
            None | Some("modal") => FeatureSource::Modal,
            Some("sampled") => FeatureSource::Sampled,
            Some(o) => {
                return Err(c.error(
                    "features.source",
                    format!("{o:?}"),
                    "expected \"modal\" or \"sampled\"",
                ));
            }
        };
        let model = match f.model.as_deref() {
            None if matches!(geometry, Geometry::Uniform(_)) => ModelKind::Analytic,
            None => ModelKind::FiniteElement,
            Some("analytic") => {
                if !matches!(geometry, Geometry::Uniform(_)) {
                    return Err(c.error(
                        "features.model",
                        "\"analytic\"",
                        "the analytic model needs a uniform [bat.section]; use \"fe\"",
                    ));
                }
                ModelKind::Analytic
            }
            Some("fe") => ModelKind::FiniteElement,
            Some(o) => {
                return Err(c.error(
                    "features.model",
                    format!("{o:?}"),
                    "expected \"analytic\" or \"fe\"",
                ));
            }
        };
        let contact = match f.contact.as_deref() {
            None | Some("spring-dashpot") => ContactModel::SpringDashpot,
            Some("impulsive") => ContactModel::Impulsive,
            Some(o) => {
                return Err(c.error(
                    "features.contact",
                    format!("{o:?}"),
                    "expected \"impulsive\" or \"spring-dashpot\"",
                ));
            }
        };
        let modes = match f.modes {
            // Sec. III: "We considered the first ten natural frequencies".
            None => 10,
            Some(n) => c.count("features.modes", n, &r::MODES)?,
        };
        let elements = match f.elements {
            None => 100,
            Some(n) => c.count("features.elements", n, &r::ELEMENTS)?,
        };
        if elements < 2 * modes {
            return Err(c.error(
                if f.elements.is_some() {
                    "features.elements"
                } else {
                    "features.modes"
                },
                elements,
                &format!(
                    "expected features.elements ({elements}) ≥ 2 × features.modes ({modes}): \
                     an FE mesh resolves about one mode per two elements"
                ),
            ));
        }
        let cutoff_hz = match f.cutoff_hz {
            Some(v) => Some(c.range("features.cutoff_hz", v, &r::CUTOFF_HZ)?),
            None => None,
        };
        let impulse_moment_nm_s = match f.impulse_moment_nm_s {
            Some(v) => {
                if contact != ContactModel::Impulsive {
                    return Err(c.error(
                        "features.impulse_moment_nm_s",
                        v,
                        "applies to contact = \"impulsive\" only",
                    ));
                }
                Some(c.range("features.impulse_moment_nm_s", v, &r::IMPULSE_MOMENT_NM_S)?)
            }
            None => None,
        };
        let window_s = match f.window_s {
            Some(v) => Some(c.range("features.window_s", v, &r::WINDOW_S)?),
            None => None,
        };
        if let Some(cut) = cutoff_hz {
            check_cutoff_below_nyquist(cut, sensor.rate_hz)
                .map_err(|e| c.error("features.cutoff_hz", cut, &e))?;
        }

        Ok(BatProfile {
            name,
            description,
            path: path.to_path_buf(),
            source_text: text.to_string(),
            range_start_m,
            range_length_m,
            sensor,
            swing,
            controller,
            rig,
            bat: BatGeometry {
                length_m,
                youngs_modulus_pa: youngs,
                density_kg_m3: density,
                damping_ratio: damping,
                second_moment_override_m4: i_override,
                geometry,
            },
            joint: JointSettings {
                stiffness_nm_per_rad: gamma,
            },
            ball,
            features: FeatureSettings {
                amplitude,
                source,
                cutoff_hz,
                modes,
                model,
                elements,
                contact,
                window_s,
                impulse_moment_nm_s,
            },
        })
    }
}

/// A size the shape needs.
fn need(c: &Checker, key: &str, v: Option<f64>, shape: &str) -> Result<f64, ProfileError> {
    match v {
        Some(v) => c.range(key, v, &ranges::SIZE_M),
        None => Err(c.missing(
            key,
            "bat.section.shape",
            &format!(
                "missing: shape \"{shape}\" needs `{}`",
                crate::profile::leaf(key)
            ),
        )),
    }
}

fn forbid(c: &Checker, key: &str, v: Option<f64>, shape: &str) -> Result<(), ProfileError> {
    match v {
        Some(v) => Err(c.error(key, v, &format!("not a size of shape \"{shape}\""))),
        None => Ok(()),
    }
}

/// An inner diameter: 0 (solid) up to the outer one less two walls of [`MIN_WALL_M`].
fn inner(c: &Checker, key: &str, di: f64, outer_key: &str, d: f64) -> Result<f64, ProfileError> {
    c.within(
        key,
        di,
        (0.0, d - 2.0 * MIN_WALL_M),
        "m",
        &format!(
            "0 for solid; below {outer_key} = {d} m by two walls of at least 0.1 mm, a drink can's"
        ),
    )
}

fn section(c: &Checker, s: &RawSection) -> Result<Section, ProfileError> {
    const D: &str = "bat.section.diameter_m";
    const DI: &str = "bat.section.inner_diameter_m";
    const W: &str = "bat.section.width_m";
    const H: &str = "bat.section.depth_m";
    let sh = s.shape.as_str();
    let out = match sh {
        "circle" => {
            forbid(c, DI, s.inner_diameter_m, sh)?;
            forbid(c, W, s.width_m, sh)?;
            forbid(c, H, s.depth_m, sh)?;
            Section::Circle {
                diameter_m: need(c, D, s.diameter_m, sh)?,
            }
        }
        "tube" => {
            forbid(c, W, s.width_m, sh)?;
            forbid(c, H, s.depth_m, sh)?;
            let d = need(c, D, s.diameter_m, sh)?;
            let di = match s.inner_diameter_m {
                Some(v) => inner(c, DI, v, "diameter_m", d)?,
                None => {
                    return Err(c.missing(
                        DI,
                        "bat.section.shape",
                        "missing: shape \"tube\" needs `inner_diameter_m`",
                    ));
                }
            };
            Section::Tube {
                diameter_m: d,
                inner_diameter_m: di,
            }
        }
        "rectangle" => {
            forbid(c, D, s.diameter_m, sh)?;
            forbid(c, DI, s.inner_diameter_m, sh)?;
            Section::Rectangle {
                width_m: need(c, W, s.width_m, sh)?,
                depth_m: need(c, H, s.depth_m, sh)?,
            }
        }
        "square" => {
            forbid(c, D, s.diameter_m, sh)?;
            forbid(c, DI, s.inner_diameter_m, sh)?;
            forbid(c, H, s.depth_m, sh)?;
            Section::Square {
                width_m: need(c, W, s.width_m, sh)?,
            }
        }
        "semicircle" => {
            forbid(c, DI, s.inner_diameter_m, sh)?;
            forbid(c, W, s.width_m, sh)?;
            forbid(c, H, s.depth_m, sh)?;
            Section::Semicircle {
                diameter_m: need(c, D, s.diameter_m, sh)?,
            }
        }
        other => {
            return Err(c.error(
                "bat.section.shape",
                format!("{other:?}"),
                "expected one of \"circle\", \"tube\", \"rectangle\", \"square\", \"semicircle\"",
            ));
        }
    };
    Ok(out)
}

/// Station positions must be within this of 0 and of `bat.length_m` at the ends.
const STATION_END_TOLERANCE_M: f64 = 1e-9;

fn stations(c: &Checker, st: &[RawStation], length_m: f64) -> Result<Vec<Station>, ProfileError> {
    let r = &ranges::STATIONS;
    if !r.contains(st.len() as f64) {
        return Err(c.error(
            "bat.stations",
            st.len(),
            &format!("expected {}", r.describe("number of [[bat.stations]]")),
        ));
    }
    let mut out: Vec<Station> = Vec::with_capacity(st.len());
    let last = st.len() - 1;
    for (i, s) in st.iter().enumerate() {
        let k = |leaf: &str| format!("bat.stations[{i}].{leaf}");
        let x = match out.last() {
            None => c.within(
                &k("x_m"),
                s.x_m,
                (0.0, STATION_END_TOLERANCE_M),
                "m",
                "the first station is at the handle end",
            )?,
            Some(prev) => {
                let x = s.x_m;
                if !(x.is_finite() && x > prev.x_m && x <= length_m + STATION_END_TOLERANCE_M) {
                    return Err(c.error(
                        &k("x_m"),
                        x,
                        &format!(
                            "expected stations in increasing x_m: {} < x_m ≤ {length_m} m (the \
                             previous station, the bat's length_m)",
                            prev.x_m
                        ),
                    ));
                }
                x
            }
        };
        if i == last && (x - length_m).abs() > STATION_END_TOLERANCE_M {
            return Err(c.error(
                &k("x_m"),
                x,
                &format!("expected the last station at bat.length_m = {length_m} m"),
            ));
        }
        let d = c.range(&k("outer_diameter_m"), s.outer_diameter_m, &ranges::SIZE_M)?;
        let di = inner(
            c,
            &k("inner_diameter_m"),
            s.inner_diameter_m,
            "outer_diameter_m",
            d,
        )?;
        out.push(Station {
            x_m: x,
            outer_diameter_m: d,
            inner_diameter_m: di,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_lie_in_their_ranges() {
        let s = SwingSettings::default();
        assert!(ranges::REFERENCE_VELOCITY_RAD_S.contains(s.reference_velocity_rad_s));
        assert!(ranges::ROBOT_INERTIA_KG_M2.contains(s.robot_inertia_kg_m2));
        assert!(ranges::ROBOT_INERTIA_GRADIENT_KG_M.contains(s.robot_inertia_gradient_kg_m));
        assert!(ranges::SWING_RADIUS_M.contains(s.swing_radius_m));
        let k = ControllerSettings::default();
        assert!(ranges::ALPHA.contains(k.alpha));
        assert!(ranges::TOLERANCE_M.contains(k.tolerance_m));
        assert!(ranges::MAX_SWINGS.contains(k.max_swings as f64));
        assert!(ranges::MODES.contains(10.0) && ranges::ELEMENTS.contains(100.0));
        for (key, r) in ranges::KEYS {
            assert!(r.min < r.max, "{key}");
            assert!(!r.why.is_empty() && r.why.len() < 120, "{key}: one line");
        }
    }
}
