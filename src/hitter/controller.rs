//! The iterative sweet-spot controller (hitting paper, Sec. IV-C/D): pure maths, no rig.
//!
//! Feed it the robot's own measurements of each hit (`x`, Jerk, τ_ratio); it returns the cost,
//! the fitted cubic and the next impact coordinate.
//!
//! # Cost (eq. 37) and the jerk normalisation (ERRATA 5)
//! `H = α·Jerk_n − τ_ratio` with `Jerk_n = Jerk / Jerk_ref`, where `Jerk_ref` is the jerk of the
//! **first hit since the last reset** (the hit at x = 0, the least-extended configuration).
//! Why this reference:
//! - the robot can compute it without knowing the bat (it is its own measurement);
//! - it is fixed once taken, so the cost of an earlier hit never changes when later hits come
//!   in (a running maximum would rescale every earlier cost whenever a larger jerk shows up,
//!   which moves the fit in ways unrelated to the new hit);
//! - it makes `α` dimensionless and bat-independent: `α = 1` weighs "jerk as large as at the
//!   range start" like one unit of τ_ratio.
//!
//! The price: noise on the first hit scales the whole jerk term by a common factor (the fit's
//! minimum moves only through the balance between the two terms, not through the scale of H).
//! Changing α re-evaluates all costs with the same reference (a deliberate user action).
//!
//! # The τ_ratio term: two forms ([`CostForm`])
//! - [`CostForm::Paper`]: `H = α·Jerk_n − τ_ratio`, eq. (37) as printed.
//! - [`CostForm::Inverse`] (the default): `H = α·Jerk_n + τ_ref/τ_ratio`, with `τ_ref` the
//!   τ_ratio of the first hit (same rule as `Jerk_ref`). Minimising `1/τ_ratio` is maximising
//!   τ_ratio — the same sweet spot — but the shape the cubic of eq. (38) has to fit differs.
//!   Why: near the node of mode 2 the high-band amplitude grows linearly with the distance from
//!   the node, so its square — the denominator of eq. (31) — is ≈ `c·(x − x₀)² + ε`, and τ_ratio
//!   is a narrow Lorentzian-like peak (ERRATA 7: "a narrow peak … which a cubic fits badly").
//!   Its inverse is ≈ a parabola, which the cubic fits well. Measured on the simulated rigs
//!   (`session::study`, 20 seeds, α = 0): with the paper's form every run settles 1.5–2.5 cm off
//!   the τ_ratio maximum (wood-rod 0.650 vs 0.673 m, copper-tube 0.535 vs 0.555 m) because the
//!   global least-squares cubic is biased by the far, low hits; with the inverse form all runs
//!   settle within 1 cm by swing 5. The jerk term is unchanged; α keeps its meaning (weight of
//!   a jerk as large as the first hit's against a τ-term as large as the first hit's).

use super::fit::{Cubic, FitError};

/// How τ_ratio enters the cost (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CostForm {
    /// `H = α·Jerk_n − τ_ratio` — eq. (37) as printed.
    Paper,
    /// `H = α·Jerk_n + τ_ref/τ_ratio` — the same maximiser, a shape the cubic fits.
    #[default]
    Inverse,
}

impl CostForm {
    pub fn name(self) -> &'static str {
        match self {
            CostForm::Paper => "paper",
            CostForm::Inverse => "inverse",
        }
    }
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "paper" => Some(CostForm::Paper),
            "inverse" => Some(CostForm::Inverse),
            _ => None,
        }
    }
}

/// The controller's settings (profile `[controller]`, range from `[range]`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ControllerConfig {
    /// How τ_ratio enters the cost.
    pub cost: CostForm,
    /// Translatory range `L` (m): x ∈ [0, L].
    pub range_length_m: f64,
    /// Weight of the normalised jerk in eq. (37).
    pub alpha: f64,
    /// Stop when the planned step is below this (m).
    pub tolerance_m: f64,
    /// Swing budget.
    pub max_swings: usize,
}

/// One hit as the controller sees it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Observation {
    pub x_m: f64,
    pub jerk: f64,
    pub tau_ratio: f64,
}

/// Why the search stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum StopReason {
    /// The planned step fell below the tolerance.
    Converged,
    /// The swing budget is used up.
    Budget,
}

/// What the controller concluded after a hit.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Plan {
    /// Cost of the hit just recorded (eq. 37).
    pub cost: f64,
    /// The fit over all hits so far (from the first hit on; under-determined below 4 hits).
    pub fit: Option<Cubic>,
    /// The fit's minimum on `[0, L]` (the sweet-spot estimate), if there is a fit.
    pub x_min_m: Option<f64>,
    /// Where the next swing goes.
    pub next_x_m: f64,
    /// `|next − last|`, once the plan comes from the fit.
    pub step_m: Option<f64>,
    /// Set when the stop rule fired.
    pub stop: Option<StopReason>,
}

/// How many of `xs` differ by at least [`SAME_POSITION_M`] from each other.
fn distinct_positions(xs: &[f64]) -> usize {
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    v.windows(2)
        .filter(|w| w[1] - w[0] >= SAME_POSITION_M)
        .count()
        + usize::from(!v.is_empty())
}

/// The controller's state: every hit since the last reset.
#[derive(Clone, Debug)]
pub struct SweetSpotController {
    pub config: ControllerConfig,
    hits: Vec<Observation>,
    jerk_ref: Option<f64>,
    tau_ref: Option<f64>,
    last_plan: Option<Plan>,
}

/// Number of fixed opening hits (Sec. IV-D).
pub const OPENING_HITS: usize = 3;

/// Impact points closer than this are the same position for the fit's information (1 µm: far
/// below any arm's repeatability), m.
pub const SAME_POSITION_M: f64 = 1e-6;

impl SweetSpotController {
    pub fn new(config: ControllerConfig) -> Self {
        Self {
            config,
            hits: Vec::new(),
            jerk_ref: None,
            tau_ref: None,
            last_plan: None,
        }
    }

    /// The opening design: the two range limits, then one third of the range (Sec. IV-D).
    pub fn opening_x(&self, k: usize) -> f64 {
        let l = self.config.range_length_m;
        match k {
            0 => 0.0,
            1 => l,
            _ => l / 3.0,
        }
    }

    /// Forget every hit (and the jerk reference).
    pub fn reset(&mut self) {
        self.hits.clear();
        self.jerk_ref = None;
        self.tau_ref = None;
        self.last_plan = None;
    }

    pub fn hits(&self) -> &[Observation] {
        &self.hits
    }

    pub fn jerk_reference(&self) -> Option<f64> {
        self.jerk_ref
    }

    pub fn last_plan(&self) -> Option<&Plan> {
        self.last_plan.as_ref()
    }

    /// Normalised jerk (see the module doc).
    pub fn jerk_normalised(&self, jerk: f64) -> f64 {
        match self.jerk_ref {
            Some(r) if r > 0.0 && r.is_finite() => jerk / r,
            _ => 1.0,
        }
    }

    /// The τ_ratio reference of the inverse form (the first hit's τ_ratio).
    pub fn tau_reference(&self) -> Option<f64> {
        self.tau_ref
    }

    /// The τ_ratio term of the cost: `−τ_ratio` (paper) or `τ_ref/τ_ratio` (inverse).
    pub fn tau_term(&self, tau_ratio: f64) -> f64 {
        match self.config.cost {
            CostForm::Paper => -tau_ratio,
            CostForm::Inverse => {
                let r = match self.tau_ref {
                    Some(r) if r > 0.0 && r.is_finite() => r,
                    _ => 1.0,
                };
                r / tau_ratio.max(f64::MIN_POSITIVE)
            }
        }
    }

    /// `H = α·Jerk_n − τ_ratio` — eq. (37) — or its inverse form (module docs).
    pub fn cost(&self, jerk: f64, tau_ratio: f64) -> f64 {
        self.config.alpha * self.jerk_normalised(jerk) + self.tau_term(tau_ratio)
    }

    /// Costs of all hits so far, with the current α.
    pub fn costs(&self) -> Vec<f64> {
        self.hits
            .iter()
            .map(|h| self.cost(h.jerk, h.tau_ratio))
            .collect()
    }

    /// Where the next swing goes, without recording anything.
    pub fn next_x(&self) -> f64 {
        match &self.last_plan {
            Some(p) => p.next_x_m,
            None => self.opening_x(0),
        }
    }

    /// True once the stop rule has fired (until a reset or another hit re-plans).
    pub fn stopped(&self) -> Option<StopReason> {
        self.last_plan.and_then(|p| p.stop)
    }

    /// Record one hit and plan the next.
    pub fn record(&mut self, obs: Observation) -> Result<Plan, FitError> {
        if self.jerk_ref.is_none() && obs.jerk.is_finite() && obs.jerk > 0.0 {
            self.jerk_ref = Some(obs.jerk);
        }
        if self.tau_ref.is_none() && obs.tau_ratio.is_finite() && obs.tau_ratio > 0.0 {
            self.tau_ref = Some(obs.tau_ratio);
        }
        self.hits.push(obs);
        let plan = self.replan()?;
        Ok(plan)
    }

    /// Re-evaluate the costs and the fit (after a hit, or when α changed).
    pub fn replan(&mut self) -> Result<Plan, FitError> {
        let n = self.hits.len();
        let l = self.config.range_length_m;
        let costs = self.costs();
        let cost = costs.last().copied().unwrap_or(f64::NAN);
        let xs: Vec<f64> = self.hits.iter().map(|h| h.x_m).collect();
        // The sweet-spot estimate needs the fit over as many distinct positions as the opening
        // design gives (its three points are what Sec. IV-D fits first): over fewer, the
        // minimum-norm cubic's minimum is no estimate (hits all at one x put it at a range
        // end never hit), so there is none, and the plan goes to an opening position not hit.
        let missing = (0..OPENING_HITS)
            .map(|k| self.opening_x(k))
            .find(|x| !xs.iter().any(|h| (h - x).abs() < SAME_POSITION_M));
        let determined = distinct_positions(&xs) >= OPENING_HITS;
        let (fit, x_min) = if n == 0 {
            (None, None)
        } else {
            let c = Cubic::fit(&xs, &costs)?;
            (Some(c), determined.then(|| c.argmin_on(0.0, l)))
        };
        let (next, step) = if n < OPENING_HITS || !determined {
            // the opening design in its order, skipping a position hit already (`hit X`)
            (
                missing.unwrap_or(self.opening_x(n.min(OPENING_HITS - 1))),
                None,
            )
        } else {
            let x_min = x_min.unwrap_or(0.0);
            let last = self.hits[n - 1].x_m;
            (x_min, Some((x_min - last).abs()))
        };
        // Stop rule: a planned step below tolerance once at least one fitted hit has been
        // made (so the opening design alone cannot stop the search), or the budget.
        let stop = if n > OPENING_HITS && step.is_some_and(|s| s < self.config.tolerance_m) {
            Some(StopReason::Converged)
        } else if n >= self.config.max_swings {
            Some(StopReason::Budget)
        } else {
            None
        };
        let plan = Plan {
            cost,
            fit,
            x_min_m: x_min,
            next_x_m: next,
            step_m: step,
            stop,
        };
        self.last_plan = Some(plan);
        Ok(plan)
    }

    /// Change the cost form: all costs are re-evaluated and the fit re-made.
    pub fn set_cost_form(&mut self, form: CostForm) -> Result<Option<Plan>, FitError> {
        self.config.cost = form;
        if self.hits.is_empty() {
            return Ok(None);
        }
        self.replan().map(Some)
    }

    /// Change α: all costs are re-evaluated (same jerk reference) and the fit re-made.
    pub fn set_alpha(&mut self, alpha: f64) -> Result<Option<Plan>, FitError> {
        self.config.alpha = alpha;
        if self.hits.is_empty() {
            return Ok(None);
        }
        self.replan().map(Some)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> ControllerConfig {
        ControllerConfig {
            cost: CostForm::Paper,
            range_length_m: 0.3,
            alpha: 0.5,
            tolerance_m: 0.002,
            max_swings: 12,
        }
    }

    #[test]
    fn no_estimate_until_three_positions_are_hit() {
        // hits all at one x: the minimum-norm cubic's minimum would be a range end never hit
        let mut c = SweetSpotController::new(cfg());
        let obs = |x: f64| Observation {
            x_m: x,
            jerk: 10.0 * (1.0 - x),
            tau_ratio: 3.0 - 50.0 * (x - 0.2) * (x - 0.2),
        };
        for k in 0..5 {
            let p = c.record(obs(0.15)).unwrap();
            assert_eq!(p.x_min_m, None, "hit {k}");
            assert_eq!(p.step_m, None, "hit {k}");
            assert_eq!(p.stop, None, "hit {k}");
            // from the third hit on, the plan goes to the first opening position not hit
            if k >= 2 {
                assert_eq!(p.next_x_m, 0.0, "hit {k}");
            }
        }
        // two positions: still none; the plan goes to the one of the opening design missing
        c.record(obs(0.0)).unwrap();
        let p = c.record(obs(0.0)).unwrap();
        assert_eq!((p.x_min_m, p.next_x_m), (None, 0.3));
        // the third position: the estimate is the fit's minimum, as in the opening design
        let p = c.record(obs(0.3)).unwrap();
        let x = p.x_min_m.expect("an estimate over three positions");
        assert!((x - 0.205).abs() < 0.02, "{x}");
        assert_eq!(p.next_x_m, x);
        assert_eq!(distinct_positions(&[0.1, 0.1 + 1e-7, 0.2]), 2);
        assert_eq!(distinct_positions(&[]), 0);
    }

    #[test]
    fn opening_design_then_fit() {
        let mut c = SweetSpotController::new(cfg());
        assert_eq!(c.next_x(), 0.0);
        // Noise-free synthetic bat: τ_ratio peaks at x = 0.2, jerk falls linearly.
        let obs = |x: f64| Observation {
            x_m: x,
            jerk: 10.0 * (1.0 - x),
            tau_ratio: 3.0 - 50.0 * (x - 0.2) * (x - 0.2),
        };
        let p1 = c.record(obs(0.0)).unwrap();
        assert_eq!(p1.next_x_m, 0.3);
        // First hit: Jerk_n = 1 ⇒ H = 0.5 − (3 − 2) = −0.5.
        assert!((p1.cost + 0.5).abs() < 1e-12);
        let p2 = c.record(obs(0.3)).unwrap();
        assert!((p2.next_x_m - 0.1).abs() < 1e-12);
        // Second: Jerk_n = 0.7 ⇒ H = 0.35 − (3 − 0.5) = −2.15.
        assert!((p2.cost + 2.15).abs() < 1e-12);
        let p3 = c.record(obs(0.1)).unwrap();
        assert!(p3.stop.is_none());
        // The true cost H(x) = 0.5(1 − x) − 3 + 50(x − 0.2)² is a parabola with its minimum
        // at x = 0.2 + 0.5/100 = 0.205. The first fit interpolates it nearly (min-norm cubic).
        let x3 = p3.next_x_m;
        assert!((x3 - 0.205).abs() < 0.02, "{x3}");
        // From four hits on the fit is exact (the cost is a polynomial of degree ≤ 3).
        let p4 = c.record(obs(x3)).unwrap();
        assert!((p4.next_x_m - 0.205).abs() < 1e-9, "{}", p4.next_x_m);
        let p5 = c.record(obs(p4.next_x_m)).unwrap();
        assert_eq!(p5.stop, Some(StopReason::Converged));
        assert_eq!(c.stopped(), Some(StopReason::Converged));
    }

    #[test]
    fn inverse_form_finds_a_narrow_peak_the_paper_form_misses() {
        // τ_ratio = 1 / ((x − 0.17)² + 0.002): a narrow peak (200× its floor), like the
        // simulated rods near the node of mode 2; no jerk (α = 0). The inverse form's cost is
        // exactly quadratic, so from four hits on the fit is exact and the search lands on 0.17;
        // the paper's form (−τ_ratio) fits a cubic to the peak and settles elsewhere.
        let tau = |x: f64| 1.0 / ((x - 0.17) * (x - 0.17) + 0.002);
        let run = |form: CostForm| {
            let mut c = SweetSpotController::new(ControllerConfig {
                cost: form,
                alpha: 0.0,
                tolerance_m: 0.0,
                ..cfg()
            });
            for _ in 0..10 {
                let x = c.next_x();
                c.record(Observation {
                    x_m: x,
                    jerk: 1.0,
                    tau_ratio: tau(x),
                })
                .unwrap();
            }
            c.next_x()
        };
        let inverse = run(CostForm::Inverse);
        assert!((inverse - 0.17).abs() < 1e-9, "{inverse}");
        let paper = run(CostForm::Paper);
        assert!((paper - 0.17).abs() > 0.005, "{paper}");
    }

    #[test]
    fn budget_stops_the_search() {
        let mut c = SweetSpotController::new(ControllerConfig {
            max_swings: 4,
            tolerance_m: 0.0,
            ..cfg()
        });
        let mut x = c.next_x();
        let mut last = None;
        for k in 0..4 {
            let p = c
                .record(Observation {
                    x_m: x,
                    jerk: 1.0 + k as f64,
                    tau_ratio: (x * 20.0).sin(),
                })
                .unwrap();
            x = p.next_x_m;
            last = Some(p);
        }
        assert_eq!(last.unwrap().stop, Some(StopReason::Budget));
    }

    #[test]
    fn alpha_change_reweighs_costs_without_moving_the_reference() {
        let mut c = SweetSpotController::new(cfg());
        for (x, j, t) in [(0.0, 8.0, 1.0), (0.3, 4.0, 2.0), (0.1, 6.0, 1.5)] {
            c.record(Observation {
                x_m: x,
                jerk: j,
                tau_ratio: t,
            })
            .unwrap();
        }
        assert_eq!(c.jerk_reference(), Some(8.0));
        assert_eq!(c.tau_reference(), Some(1.0));
        c.set_alpha(2.0).unwrap();
        let costs = c.costs();
        // H = 2·J/8 − τ: 1, −1, 0.
        for (a, b) in costs.iter().zip([1.0, -1.0, 0.0]) {
            assert!((a - b).abs() < 1e-12);
        }
        // Inverse form: H = 2·J/8 + 1/τ: 3, 1.5, 2.1666...
        c.set_cost_form(CostForm::Inverse).unwrap();
        for (a, b) in c.costs().iter().zip([3.0, 1.5, 1.5 + 2.0 / 3.0]) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
        c.reset();
        assert!(c.hits().is_empty());
        assert_eq!(c.jerk_reference(), None);
        assert_eq!(c.next_x(), 0.0);
    }
}
