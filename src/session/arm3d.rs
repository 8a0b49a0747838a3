//! The pitching arm for Foxglove's 3D panel: frame transforms (`foxglove.FrameTransforms`) and
//! the scene drawn on them (`foxglove.SceneUpdate`), built by the encoder ([`super::encode`]).
//!
//! - Frames: `world` (z up) → `shoulder` (the arm's plane, upright: its x is the model's x, its
//!   y the model's height) → `upper_arm` (rotated by q1) → `forearm` (at l1, rotated by q2) →
//!   `hand` (at l2); `shoulder` → `ball`, in the hand until the release, then on its flight.
//!   The model (pitching paper Sec. 2.2) puts the shoulder at the origin and the landing at
//!   y = 0; the throw goes toward −x.
//! - The flight after a release is the ballistic one of eq. (4)–(7): of a plan, from its release
//!   line x_r, speed and angle, through its landing at −distance; of a throw, from the measured
//!   state interpolated at the measured release.
//! - Sizes and colours are display choices, not physics (the profile has the ball's mass, not its
//!   size).

use super::pitcher::ThrowRecord;
use crate::pitch::{PitcherProfile, Solution};
use serde_json::{Value, json};

/// Diameter the ball is drawn with, m (display only: about a baseball's 73 mm).
pub const BALL_DISPLAY_DIAMETER_M: f64 = 0.07;
/// Thickness of the links as drawn, m.
const LINK_THICKNESS_M: f64 = 0.04;
/// Thickness of flight paths and the ground line, m.
const PATH_THICKNESS_M: f64 = 0.015;
/// Height of the landing labels, m.
const LABEL_SIZE_M: f64 = 0.3;
/// Poses per second of the ball's flight after the last measured sample (Foxglove interpolates
/// transforms between poses; 100 Hz is smooth at any playback speed).
pub const FLIGHT_FRAME_RATE_HZ: f64 = 100.0;
/// Points of a drawn flight parabola.
const FLIGHT_PATH_POINTS: usize = 60;

const PLAN_COLOUR: [f64; 4] = [0.25, 0.55, 1.0, 1.0];
const MEASURED_COLOUR: [f64; 4] = [1.0, 0.55, 0.1, 1.0];
const LINK_COLOUR: [f64; 4] = [0.8, 0.8, 0.8, 1.0];
const BALL_COLOUR: [f64; 4] = [1.0, 1.0, 0.9, 1.0];
const GROUND_COLOUR: [f64; 4] = [0.45, 0.45, 0.45, 1.0];

/// The arm's geometry (Table 1) and gravity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arm {
    pub l1_m: f64,
    pub l2_m: f64,
    pub g: f64,
}

/// A ball in flight: from `(x0, y0)` with velocity `(vx, vy)` at `release_s` (s from the throw's
/// start), landing `duration_s` later.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Flight {
    pub release_s: f64,
    pub x0: f64,
    pub y0: f64,
    pub vx: f64,
    pub vy: f64,
    pub g: f64,
    pub duration_s: f64,
}

impl Flight {
    /// Ballistic flight from a state; `None` when it never comes down to y = 0 (eq. 4).
    fn from_state(
        release_s: f64,
        (x0, y0): (f64, f64),
        (vx, vy): (f64, f64),
        g: f64,
    ) -> Option<Self> {
        let disc = vy * vy + 2.0 * g * y0;
        if !(disc >= 0.0 && g > 0.0) {
            return None;
        }
        let duration_s = (vy + disc.sqrt()) / g; // eq. (4)
        let f = Self {
            release_s,
            x0,
            y0,
            vx,
            vy,
            g,
            duration_s,
        };
        [release_s, x0, y0, vx, vy, duration_s]
            .iter()
            .all(|v| v.is_finite())
            .then_some(f)
    }

    /// Where the ball is `tau` s after the release (on the ground after the landing).
    pub fn position(&self, tau: f64) -> (f64, f64) {
        let tau = tau.clamp(0.0, self.duration_s);
        (
            self.x0 + self.vx * tau,
            (self.y0 + self.vy * tau - 0.5 * self.g * tau * tau).max(0.0),
        )
    }

    /// The landing abscissa, eq. (7).
    pub fn landing_x(&self) -> f64 {
        self.position(self.duration_s).0
    }

    /// The ball at `t_s` from the throw's start: `None` while it is still in the hand.
    pub fn at(&self, t_s: f64) -> Option<(f64, f64)> {
        (t_s >= self.release_s).then(|| self.position(t_s - self.release_s))
    }

    /// Poses at [`FLIGHT_FRAME_RATE_HZ`] after `after_s` up to the landing (and the landing
    /// itself), not beyond `end_s`.
    pub fn after(&self, after_s: f64, end_s: f64) -> Vec<(f64, (f64, f64))> {
        let land = self.release_s + self.duration_s;
        let stop = land.min(end_s);
        let dt = 1.0 / FLIGHT_FRAME_RATE_HZ;
        let mut out = Vec::new();
        let mut k = 1.0;
        loop {
            let t = after_s + k * dt;
            if t >= stop || out.len() > 100_000 {
                break;
            }
            if t >= self.release_s {
                out.push((t, self.position(t - self.release_s)));
            }
            k += 1.0;
        }
        if land > after_s && land <= end_s {
            out.push((land, self.position(self.duration_s)));
        }
        out
    }

    fn path(&self) -> Vec<(f64, f64)> {
        (0..=FLIGHT_PATH_POINTS)
            .map(|i| self.position(self.duration_s * i as f64 / FLIGHT_PATH_POINTS as f64))
            .collect()
    }
}

fn finite(points: &[(f64, f64)]) -> bool {
    points.iter().all(|(x, y)| x.is_finite() && y.is_finite())
}

fn vec3(x: f64, y: f64, z: f64) -> Value {
    json!({"x": x, "y": y, "z": z})
}

/// A rotation by `q` about z, as a unit quaternion.
fn rot_z(q: f64) -> Value {
    let (s, c) = (q / 2.0).sin_cos();
    json!({"x": 0.0, "y": 0.0, "z": s, "w": c})
}

fn identity() -> Value {
    json!({"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0})
}

fn colour(c: [f64; 4]) -> Value {
    json!({"r": c[0], "g": c[1], "b": c[2], "a": c[3]})
}

fn transform(t_ns: u64, parent: &str, child: &str, translation: Value, rotation: Value) -> Value {
    json!({
        "timestamp": super::encode::stamp(t_ns),
        "parent_frame_id": parent,
        "child_frame_id": child,
        "translation": translation,
        "rotation": rotation,
    })
}

fn pose(x: f64, y: f64) -> Value {
    json!({"position": vec3(x, y, 0.0), "orientation": identity()})
}

fn line(points: &[(f64, f64)], thickness: f64, c: [f64; 4]) -> Value {
    json!({
        "type": 0, // LINE_STRIP
        "pose": pose(0.0, 0.0),
        "thickness": thickness,
        "scale_invariant": false,
        "points": points.iter().map(|(x, y)| vec3(*x, *y, 0.0)).collect::<Vec<_>>(),
        "color": colour(c),
        "colors": [],
        "indices": [],
    })
}

fn text(x: f64, y: f64, s: &str, c: [f64; 4]) -> Value {
    json!({
        "pose": pose(x, y),
        "billboard": true,
        "font_size": LABEL_SIZE_M,
        "scale_invariant": false,
        "color": colour(c),
        "text": s,
    })
}

struct Entity<'a> {
    id: &'a str,
    frame: &'a str,
    locked: bool,
    what: &'a str,
    spheres: Vec<Value>,
    lines: Vec<Value>,
    texts: Vec<Value>,
}

impl Entity<'_> {
    fn json(self, t_ns: u64) -> Value {
        json!({
            "timestamp": super::encode::stamp(t_ns),
            "frame_id": self.frame,
            "id": self.id,
            "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": self.locked,
            "metadata": [{"key": "what", "value": self.what}],
            "arrows": [],
            "cubes": [],
            "spheres": self.spheres,
            "cylinders": [],
            "lines": self.lines,
            "triangles": [],
            "texts": self.texts,
            "models": [],
        })
    }
}

impl Arm {
    pub fn of(p: &PitcherProfile) -> Self {
        Self {
            l1_m: p.arm.l1_m,
            l2_m: p.arm.l2_m,
            g: p.arm.gravity_m_per_s2,
        }
    }

    /// The hand (the ball while held) for joint angles q1, q2 (Sec. 2.2).
    pub fn hand(&self, q1: f64, q2: f64) -> (f64, f64) {
        (
            self.l1_m * q1.cos() + self.l2_m * (q1 + q2).cos(),
            self.l1_m * q1.sin() + self.l2_m * (q1 + q2).sin(),
        )
    }

    /// The hand's velocity, eqs. (3) and (6).
    fn hand_velocity(&self, q1: f64, q2: f64, w1: f64, w2: f64) -> (f64, f64) {
        let (s1, c1) = q1.sin_cos();
        let (s12, c12) = (q1 + q2).sin_cos();
        (
            -self.l1_m * s1 * w1 - self.l2_m * s12 * (w1 + w2),
            self.l1_m * c1 * w1 + self.l2_m * c12 * (w1 + w2),
        )
    }

    /// Every frame at one instant (`foxglove.FrameTransforms`).
    pub fn transforms(&self, t_ns: u64, q1: f64, q2: f64, ball: (f64, f64)) -> Value {
        let upright = {
            let h = std::f64::consts::FRAC_1_SQRT_2; // a quarter turn about x: model y → world z
            json!({"x": h, "y": 0.0, "z": 0.0, "w": h})
        };
        json!({"transforms": [
            transform(t_ns, "world", "shoulder", vec3(0.0, 0.0, 0.0), upright),
            transform(t_ns, "shoulder", "upper_arm", vec3(0.0, 0.0, 0.0), rot_z(q1)),
            transform(t_ns, "upper_arm", "forearm", vec3(self.l1_m, 0.0, 0.0), rot_z(q2)),
            transform(t_ns, "forearm", "hand", vec3(self.l2_m, 0.0, 0.0), identity()),
            transform(t_ns, "shoulder", "ball", vec3(ball.0, ball.1, 0.0), identity()),
        ]})
    }

    /// Only the ball's frame (its flight after the arm's last sample).
    pub fn ball_transform(&self, t_ns: u64, ball: (f64, f64)) -> Value {
        json!({"transforms": [
            transform(t_ns, "shoulder", "ball", vec3(ball.0, ball.1, 0.0), identity()),
        ]})
    }

    /// The flight a plan releases into: from its release line x_r with its release speed and
    /// angle (`integrate::release_speed_angle`: velocity (−v cos θ, v sin θ)), the release
    /// height the one whose parabola lands at −distance (eq. 4–7), so the drawn flight ends
    /// exactly at the plan's landing.
    pub fn planned_flight(&self, s: &Solution) -> Option<Flight> {
        let th = s.release_angle_deg.to_radians();
        let (vx, vy) = (
            -s.release_speed_mps * th.cos(),
            s.release_speed_mps * th.sin(),
        );
        let duration = (s.x_r_m + s.distance_m) / -vx; // J = x_r + ẋ T = −distance
        let y0 = 0.5 * self.g * duration * duration - vy * duration;
        Flight::from_state(s.t_r_s, (s.x_r_m, y0), (vx, vy), self.g)
    }

    /// The flight of a throw from the measured state at the measured release (linear
    /// interpolation between the samples around it).
    pub fn measured_flight(&self, r: &ThrowRecord) -> Option<Flight> {
        let m = &r.measured;
        let tr = r.release_time_s?;
        let n = m.t_s.len().min(m.q1.len()).min(m.q2.len());
        let n = n.min(m.q1_dot.len()).min(m.q2_dot.len());
        if n == 0 {
            return None;
        }
        let i = m.t_s[..n].partition_point(|t| *t <= tr).clamp(1, n) - 1;
        let j = (i + 1).min(n - 1);
        let b = if j > i && m.t_s[j] > m.t_s[i] {
            ((tr - m.t_s[i]) / (m.t_s[j] - m.t_s[i])).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let at = |v: &[f64]| v[i] + b * (v[j] - v[i]);
        let (q1, q2) = (at(&m.q1), at(&m.q2));
        let p = self.hand(q1, q2);
        let v = self.hand_velocity(q1, q2, at(&m.q1_dot), at(&m.q2_dot));
        Flight::from_state(tr, p, v, self.g)
    }

    fn arm_entities(&self) -> Vec<Entity<'static>> {
        vec![
            Entity {
                id: "upper_arm",
                frame: "upper_arm",
                locked: true,
                what: "model",
                spheres: vec![],
                lines: vec![line(
                    &[(0.0, 0.0), (self.l1_m, 0.0)],
                    LINK_THICKNESS_M,
                    LINK_COLOUR,
                )],
                texts: vec![],
            },
            Entity {
                id: "forearm",
                frame: "forearm",
                locked: true,
                what: "model",
                spheres: vec![],
                lines: vec![line(
                    &[(0.0, 0.0), (self.l2_m, 0.0)],
                    LINK_THICKNESS_M,
                    LINK_COLOUR,
                )],
                texts: vec![],
            },
            Entity {
                id: "ball",
                frame: "ball",
                locked: true,
                what: "model",
                spheres: vec![json!({
                    "pose": pose(0.0, 0.0),
                    "size": vec3(BALL_DISPLAY_DIAMETER_M, BALL_DISPLAY_DIAMETER_M,
                                 BALL_DISPLAY_DIAMETER_M),
                    "color": colour(BALL_COLOUR),
                })],
                lines: vec![],
                texts: vec![],
            },
        ]
    }

    fn ground(&self, far_x: f64) -> Entity<'static> {
        Entity {
            id: "ground",
            frame: "shoulder",
            locked: false,
            what: "model",
            spheres: vec![],
            lines: vec![line(
                &[(1.0, 0.0), (far_x, 0.0)],
                PATH_THICKNESS_M,
                GROUND_COLOUR,
            )],
            texts: vec![],
        }
    }

    /// The plan's path: the ball in the hand up to the release, then its flight.
    fn plan_path(&self, s: &Solution) -> Option<(Vec<(f64, f64)>, Flight)> {
        let flight = self.planned_flight(s)?;
        let t = &s.trajectory;
        let mut pts: Vec<(f64, f64)> = t
            .ball_x_m
            .iter()
            .copied()
            .zip(t.ball_y_m.iter().copied())
            .collect();
        pts.extend(flight.path());
        finite(&pts).then_some((pts, flight))
    }

    fn scene(&self, mut entities: Vec<Entity>, delete: &[&str], t_ns: u64) -> Value {
        json!({
            "deletions": delete.iter().map(|id| json!({
                "timestamp": super::encode::stamp(t_ns), "type": 0, "id": id,
            })).collect::<Vec<_>>(),
            "entities": entities.drain(..).map(|e| e.json(t_ns)).collect::<Vec<_>>(),
        })
    }

    /// The planned path (hand to the release, then the flight) with its distance at the
    /// landing, and the landing's x; `None` when the plan cannot be drawn.
    fn plan_entity(&self, s: &Solution) -> Option<(Entity<'static>, f64)> {
        let (pts, flight) = self.plan_path(s)?;
        let land = flight.landing_x();
        let plan = Entity {
            id: "flight_planned",
            frame: "shoulder",
            locked: false,
            what: "plan",
            spheres: vec![],
            lines: vec![line(&pts, PATH_THICKNESS_M, PLAN_COLOUR)],
            texts: vec![text(
                land,
                0.4,
                &format!("plan {:.2} m", s.distance_m),
                PLAN_COLOUR,
            )],
        };
        Some((plan, land))
    }

    /// A solution's scene: links, ball, the planned path and landing, the ground. `None` when
    /// the solution cannot be drawn (not simulated: non-finite numbers).
    pub fn solution_scene(&self, s: &Solution, t_ns: u64) -> Option<Value> {
        let (plan, land) = self.plan_entity(s)?;
        let mut e = self.arm_entities();
        e.push(plan);
        e.push(self.ground(land.min(0.0) - 1.0));
        // a plan has no measured flight: the last throw's is gone
        Some(self.scene(e, &["flight_measured"], t_ns))
    }

    /// A throw's scene: as a solution's, plus the measured path (the hand up to the measured
    /// release, then the flight from it) and the measured landing.
    pub fn throw_scene(&self, r: &ThrowRecord, flight: &Option<Flight>, t_ns: u64) -> Value {
        let mut e = self.arm_entities();
        let mut far = -1.0f64;
        if let Some((plan, land)) = self.plan_entity(&r.planned) {
            far = far.min(land - 1.0);
            e.push(plan);
        }
        if let Some(f) = flight {
            let m = &r.measured;
            let mut pts: Vec<(f64, f64)> = m
                .t_s
                .iter()
                .zip(m.q1.iter().zip(&m.q2))
                .take_while(|(t, _)| **t < f.release_s)
                .map(|(_, (q1, q2))| self.hand(*q1, *q2))
                .collect();
            pts.extend(f.path());
            if finite(&pts) {
                let land = f.landing_x();
                far = far.min(land - 1.0);
                let label = match r.distance_m {
                    Some(d) => format!("measured {d:.2} m"),
                    None => format!("from the measured release {:.2} m", -land),
                };
                e.push(Entity {
                    id: "flight_measured",
                    frame: "shoulder",
                    locked: false,
                    what: "measured",
                    spheres: vec![],
                    lines: vec![line(&pts, PATH_THICKNESS_M, MEASURED_COLOUR)],
                    texts: vec![text(land, 0.9, &label, MEASURED_COLOUR)],
                });
            }
        }
        e.push(self.ground(far));
        let delete: &[&str] = if flight.is_some() {
            &[]
        } else {
            &["flight_measured"]
        };
        self.scene(e, delete, t_ns)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flight_lands_where_eq_7_says() {
        // straight up from 1 m at 2 m/s: lands after (2 + √(4 + 2·9.81))/9.81 s, back at x0
        let f = Flight::from_state(0.5, (3.0, 1.0), (0.0, 2.0), 9.81).unwrap();
        let t = (2.0 + (4.0f64 + 2.0 * 9.81).sqrt()) / 9.81;
        assert!((f.duration_s - t).abs() < 1e-12);
        assert_eq!(f.landing_x(), 3.0);
        assert_eq!(f.at(0.4), None);
        assert_eq!(f.at(0.5), Some((3.0, 1.0)));
        let (_, top) = f.position(2.0 / 9.81);
        assert!((top - (1.0 + 4.0 / (2.0 * 9.81))).abs() < 1e-12);
        // poses at 100 Hz until the landing, then the landing itself
        let poses = f.after(0.5, 10.0);
        assert_eq!(poses.len(), (t * FLIGHT_FRAME_RATE_HZ).ceil() as usize);
        assert_eq!(poses.last().unwrap().1, (3.0, 0.0));
        // a motion that ends first: no pose past its end
        assert!(f.after(0.5, 0.6).iter().all(|(t, _)| *t < 0.6));
        // never comes down
        assert!(Flight::from_state(0.0, (0.0, -1.0), (0.0, 0.0), 9.81).is_none());
    }
}
