//! `swinglab bat ...` (hitter-core issue): natural frequencies and impact sweeps, headless.
use crate::bat::analytic::Support;
use crate::bat::fe::{self, FeSupport};
use crate::bat::modal::{Mode, nodes_of};
use crate::bat::profile::{FeatureSource, ModelKind};
use crate::bat::rig::uniform_beam;
use crate::bat::{BatProfile, Rig};
use crate::cli::outln;
use crate::profile::{Range, number};
use anyhow::Context;
use clap::{Args, Subcommand, ValueEnum};
use std::process::ExitCode;

/// Help of the profile arguments.
const PROFILE_HELP: &str = concat!(
    "Profile: a path, or a name under profiles/bats/ (looked up in $SWINGLAB_PROFILES, else \
     ./profiles, else ",
    env!("CARGO_MANIFEST_DIR"),
    "/profiles)"
);

/// Seed of the sensor noise of a sampled sweep without `--seed`: 1, the value `bat sweep` has
/// always used (another default would change every sampled sweep run without `--seed`).
const DEFAULT_SEED: u64 = 1;

/// `--count` of `bat modes`.
const COUNT: Range = Range::new(
    1.0,
    60.0,
    "",
    "modes of one bat; the analytic root scan and the FE mesh stay below a second",
);

/// `--points` of `bat sweep` (the work budget of `rig.rs` may allow fewer).
const POINTS: Range = Range::new(
    3.0,
    100_000.0,
    "",
    "a parabola needs 3 points; 100,000 resolve 10 µm on a 1 m bat",
);

#[derive(Subcommand, Debug)]
pub enum BatCommand {
    /// Natural frequencies of a bat (held at the joint, or free–free).
    Modes(ModesArgs),
    /// Sweep the impact point along the bat: τ_total, τ_ratio, Jerk and ball exit speed.
    Sweep(SweepArgs),
}

#[derive(Args, Debug)]
pub struct ModesArgs {
    #[arg(help = PROFILE_HELP)]
    pub profile: String,
    /// Print JSON (key `frequencies_hz`, ascending).
    #[arg(long)]
    pub json: bool,
    /// Both ends free (compare with published free–free modal tests); rigid-body modes dropped.
    #[arg(long)]
    pub free_free: bool,
    /// Use the finite-element model.
    #[arg(long, conflicts_with = "analytic")]
    pub fe: bool,
    /// Use the analytic model (uniform bats only).
    #[arg(long)]
    pub analytic: bool,
    /// Number of modes, 1–60 (default: the profile's `[features] modes`).
    // signed, and `-1` taken as a value: a negative count reaches the range check (COUNT)
    #[arg(long, allow_hyphen_values = true)]
    pub count: Option<i64>,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum SourceArg {
    Modal,
    Sampled,
}

#[derive(Args, Debug)]
pub struct SweepArgs {
    #[arg(help = PROFILE_HELP)]
    pub profile: String,
    /// Number of impact positions from 2 % of the length to the tip (3–100000, and within the
    /// sweep's work budget).
    // signed, and `-1` taken as a value: a negative count reaches the range check (POINTS)
    #[arg(long, default_value_t = 101, allow_hyphen_values = true)]
    pub points: i64,
    /// Print JSON: per impact point `p_m` (m), `tau_total` (N²·m²) and `jerk` (rad²/s⁶), the
    /// squared amplitudes of eq. (30) and (29), `tau_ratio` (dimensionless), and
    /// `ball_speed_mps`, `bat_speed_mps`, `joint_velocity_rad_s`; the extrema's `…_m`.
    #[arg(long)]
    pub json: bool,
    /// Features from modal amplitudes or through the simulated sensor (default: profile).
    #[arg(long, value_enum)]
    pub source: Option<SourceArg>,
    /// Seed of the sensor noise for `--source sampled` (default 1); refused with modal
    /// features, which have no noise.
    #[arg(long, value_parser = crate::cli::whole_number, allow_hyphen_values = true)]
    pub seed: Option<u64>,
    /// Override the cut-off frequency of eq. (31), Hz.
    #[arg(long, allow_hyphen_values = true)]
    pub cutoff_hz: Option<f64>,
}

pub fn run(c: BatCommand) -> anyhow::Result<ExitCode> {
    match c {
        BatCommand::Modes(a) => modes(a),
        BatCommand::Sweep(a) => sweep(a),
    }
}

/// Find and load a bat profile; a note on stderr when the name resolved to the build tree.
fn load(arg: &str) -> anyhow::Result<BatProfile> {
    let found = crate::profile::find(arg, "bats").map_err(|e| anyhow::anyhow!("{e}"))?;
    if let Some(note) = found.note(arg) {
        errln!("swinglab: note: {note}");
    }
    BatProfile::load(&found.path).map_err(|e| anyhow::anyhow!("{e}"))
}

/// An option's value within its range: `--NAME VALUE: expected A ≤ NAME ≤ B (why)`.
fn check_option(name: &str, value: f64, r: &Range) -> anyhow::Result<()> {
    anyhow::ensure!(
        r.contains(value),
        "--{name} {}: expected {}",
        number(value),
        r.describe(name)
    );
    Ok(())
}

fn modes(a: ModesArgs) -> anyhow::Result<ExitCode> {
    if let Some(n) = a.count {
        check_option("count", n as f64, &COUNT)?;
    }
    let p = load(&a.profile)?;
    // within COUNT (1–60): the cast is exact
    let n = a.count.map_or(p.features.modes, |n| n as usize);
    let model = if a.fe {
        ModelKind::FiniteElement
    } else if a.analytic {
        ModelKind::Analytic
    } else {
        p.features.model
    };
    let modes: Vec<Mode> = match model {
        ModelKind::Analytic => {
            let beam = uniform_beam(&p).ok_or_else(|| {
                anyhow::anyhow!(
                    "{}: the analytic model needs a uniform [bat.section]; use --fe",
                    p.path.display()
                )
            })?;
            let support = if a.free_free {
                Support::FreeFree
            } else {
                Support::Joint
            };
            beam.to_modes(n, support)
        }
        ModelKind::FiniteElement => {
            let support = if a.free_free {
                FeSupport::FreeFree
            } else {
                FeSupport::Joint {
                    gamma_nm_per_rad: p.joint.stiffness_nm_per_rad,
                }
            };
            let elements = p.features.elements.max(2 * n + 4);
            fe::modes(&p.bat, support, elements, n).with_context(|| p.path.display().to_string())?
        }
    };
    let freqs: Vec<f64> = modes.iter().map(Mode::frequency_hz).collect();
    let nodes: Vec<Vec<f64>> = modes
        .iter()
        .map(|m| nodes_of(&m.shape, p.bat.length_m))
        .collect();
    let model_name = match model {
        ModelKind::Analytic => "analytic",
        ModelKind::FiniteElement => "fe",
    };
    let support = if a.free_free { "free-free" } else { "joint" };
    if a.json {
        let v = serde_json::json!({
            "profile": p.name,
            "path": p.path.display().to_string(),
            "model": model_name,
            "support": support,
            "length_m": p.bat.length_m,
            "frequencies_hz": freqs,
            "nodes_m": nodes,
        });
        outln!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        outln!(
            "{}  ({model_name}, {support}, l = {} m)",
            p.name,
            p.bat.length_m
        );
        outln!(
            "{:>4}  {:>12}  nodes from the handle end (m)",
            "mode",
            "f (Hz)"
        );
        for (i, (f, nd)) in freqs.iter().zip(&nodes).enumerate() {
            let list: Vec<String> = nd.iter().map(|x| format!("{x:.4}")).collect();
            outln!("{:>4}  {:>12.3}  {}", i + 1, f, list.join(" "));
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn sweep(a: SweepArgs) -> anyhow::Result<ExitCode> {
    // Options first: a typo costs no model build.
    check_option("points", a.points as f64, &POINTS)?;
    // within POINTS (3–100000): the cast is exact
    let points = a.points as usize;
    if let Some(c) = a.cutoff_hz {
        check_option("cutoff-hz", c, &crate::bat::profile::ranges::CUTOFF_HZ)?;
    }
    let p = load(&a.profile)?;
    let source = match a.source {
        Some(SourceArg::Modal) => FeatureSource::Modal,
        Some(SourceArg::Sampled) => FeatureSource::Sampled,
        None => p.features.source,
    };
    // the seed of modal features would be ignored: refused, as an option the command does not take
    if let (Some(seed), FeatureSource::Modal) = (a.seed, source) {
        errln!(
            "swinglab: error: --seed {seed} applies to `--source sampled` only (it seeds the \
             sensor noise); the features of this sweep are modal, without noise ({})",
            if a.source.is_some() {
                "--source modal".to_string()
            } else {
                format!(
                    "features.source of {}, modal by default; give --source sampled for sensor \
                     noise",
                    p.path.display()
                )
            }
        );
        return Ok(ExitCode::from(crate::cli::EXIT_USAGE));
    }
    let mut rig = Rig::new(&p).map_err(|e| anyhow::anyhow!("{e}"))?;
    if let Some(c) = a.cutoff_hz {
        // the rules of the profile's features.cutoff_hz (its range is checked above)
        rig.check_cutoff_override(c, p.sensor.rate_hz)
            .map_err(|e| anyhow::anyhow!("--cutoff-hz {}: {e}", number(c)))?;
        rig.set_cutoff_hz(c);
    }
    let s = rig
        .sweep(points, source, a.seed.unwrap_or(DEFAULT_SEED))
        .map_err(|e| anyhow::anyhow!("--points {points}: {e}"))?;
    if a.json {
        let v = serde_json::json!({
            "profile": p.name,
            "path": p.path.display().to_string(),
            "source": format!("{source:?}").to_lowercase(),
            "cutoff_hz": rig.cutoff_hz(),
            "frequencies_hz": rig.frequencies_hz(),
            "p_m": s.p_m,
            "tau_total": s.tau_total,
            "tau_ratio": s.tau_ratio,
            "jerk": s.jerk,
            "ball_speed_mps": s.ball_speed_mps,
            "bat_speed_mps": s.bat_speed_mps,
            "joint_velocity_rad_s": s.joint_velocity_rad_s,
            "sweet_spot_m": s.sweet_spot_m,
            "tau_total_min_m": s.tau_total_min_m,
            "ball_speed_max_m": s.ball_speed_max_m,
            "jerk_min_m": s.jerk_min_m,
        });
        outln!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(ExitCode::SUCCESS);
    }
    outln!(
        "{}  ({:?} features, cut-off {:.1} Hz, f1..f3 = {})",
        p.name,
        source,
        rig.cutoff_hz(),
        rig.frequencies_hz()
            .iter()
            .take(3)
            .map(|f| format!("{f:.1}"))
            .collect::<Vec<_>>()
            .join(" / ")
    );
    // τ_total and Jerk are squared amplitudes (eq. 30, 29; `crate::signal`): (N·m)², (rad/s³)²
    outln!(
        "{:>8} {:>15} {:>12} {:>12} {:>9} {:>9}",
        "p (m)",
        "tau_total N²·m²",
        "tau_ratio",
        "jerk rad²/s⁶",
        "ball m/s",
        "bat m/s"
    );
    let step = (s.p_m.len() / 25).max(1);
    for i in (0..s.p_m.len()).step_by(step) {
        outln!(
            "{:>8.3} {:>15.4e} {:>12.4e} {:>12.4e} {:>9.3} {:>9.3}",
            s.p_m[i],
            s.tau_total[i],
            s.tau_ratio[i],
            s.jerk[i],
            s.ball_speed_mps[i],
            s.bat_speed_mps[i]
        );
    }
    outln!("sweet spot (tau_ratio max): {:.4} m", s.sweet_spot_m);
    outln!("tau_total minimum:          {:.4} m", s.tau_total_min_m);
    outln!("ball speed maximum:         {:.4} m", s.ball_speed_max_m);
    outln!("jerk minimum:               {:.4} m", s.jerk_min_m);
    Ok(ExitCode::SUCCESS)
}
