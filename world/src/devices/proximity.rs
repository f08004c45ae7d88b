//! The foot-bot's 24 infrared proximity sensors: their table (`[proximity]`), their rays
//! against robots and boxes, and ARGoS's reading curve.

use serde::{Deserialize, Deserializer, Serialize};

use protocol::devices::proximity::{Config, Reading, SENSORS, Sensor, Setting};

use super::noise::{self, Purpose, Source};
use super::{Compare, Device, GoldenPart, Problem, Reach, View};
use crate::sim::geometry::{CULL_MARGIN, Point, RobotShape, Vector, direction, heading};
use crate::sim::scenario::Scenario;
use crate::sim::validate::{finite, positive, sensor_height};

/// Below this distance (m) from the body surface the foot-bot model saturates at 1.
pub const SATURATION_DISTANCE: f64 = 0.009889556;
/// Numerator of the foot-bot's reading curve (`CFootBotProximityDefaultSensor`).
pub const CURVE_GAIN: f64 = 0.0100527;
/// Offset of the curve's pole, so that the reading stays finite at contact.
pub const CURVE_OFFSET: f64 = 0.000163144;

/// `[proximity]`: where the sensors point, how far they see, how high they sit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    pub count: u32,
    pub first_angle_deg: f64,
    pub spacing_deg: f64,
    pub range: f64,
    pub height: f64,
    /// ARGoS's `noise_level` l: every sensor's reading gets Uniform[-l, l], then is clamped
    /// to [0, 1]. 0 (the default): no noise and no draw.
    #[serde(default, skip_serializing_if = "noise::is_zero")]
    pub noise_level: f64,
}

impl Spec {
    /// Sensor `i`'s angle in the robot frame, signed-normalised as ARGoS reports it.
    pub fn angle(&self, i: usize) -> f64 {
        sensor_angle(self.first_angle_deg, self.spacing_deg, i)
    }
}

/// Sensor `i`'s angle in the robot frame, signed-normalised as ARGoS reports it.
pub fn sensor_angle(first_deg: f64, spacing_deg: f64, i: usize) -> f64 {
    protocol::angle::signed_normalize((first_deg + spacing_deg * i as f64).to_radians())
}

/// The reading for a hit at `distance` metres from the ray's start (on the body surface), or
/// for no hit: not exp(-d) as ARGoS's generic proximity sensor, but the foot-bot's own curve.
#[inline]
pub fn reading(distance: Option<f64>) -> f64 {
    match distance {
        None => 0.0,
        Some(d) if d < SATURATION_DISTANCE => 1.0,
        Some(d) => (CURVE_GAIN / (d + CURVE_OFFSET)).clamp(0.0, 1.0),
    }
}

/// A robot within the sensors' reach: its centre relative to the sensing robot's, and its
/// body's and gripper's centres.
#[derive(Clone, Copy, Debug)]
pub struct Blocker {
    rel: Vector,
    centre: Point,
    gripper: Point,
}

/// One sensing thread's candidates of one robot's rays.
#[derive(Default)]
pub struct Scratch {
    robots: Vec<Blocker>,
    boxes: Vec<u32>,
    /// Indices into the scene's cylinders.
    cylinders: Vec<u32>,
}

/// The sensors' rays, fixed for a run.
pub struct Model {
    shape: RobotShape,
    dirs: [Vector; SENSORS],
    angles: [f64; SENSORS],
    count: usize,
    range: f64,
    height: f64,
    noise_level: f64,
    noise: Source,
}

impl Model {
    /// The readings without noise.
    fn sense_exact(&self, v: &View<'_>, s: &mut Scratch, out: &mut Reading) {
        let (c, h) = (&v.me.centre, &v.me.heading);
        let near = v.near;
        let index = v.scene.boxes;
        let r = self.shape.radius;
        let e = self.shape.extent();
        let reach = r + self.range;
        s.robots.clear();
        s.boxes.clear();
        s.cylinders.clear();
        if self.height <= self.shape.height {
            let limit = near.ring_limit(reach + CULL_MARGIN + e);
            let solids = v.scene.solids;
            s.robots.extend(
                near.robots
                    .iter()
                    .take_while(|n| n.ring <= limit)
                    .filter(|n| n.dist - e < reach + CULL_MARGIN)
                    .map(|n| {
                        let other = &solids[n.index as usize];
                        Blocker {
                            rel: n.rel,
                            centre: other.centre,
                            gripper: other.gripper,
                        }
                    }),
            );
        }
        s.boxes.extend(
            near.boxes
                .iter()
                .filter(|b| {
                    b.dist < reach + CULL_MARGIN
                        && index.geoms[b.index as usize].blocks_at(self.height)
                })
                .map(|b| b.index),
        );
        let cylinders = v.scene.cylinders;
        s.cylinders.extend(
            near.cylinders
                .iter()
                .filter(|b| {
                    b.dist < reach + CULL_MARGIN
                        && cylinders[b.index as usize].blocks_at(self.height)
                })
                .map(|b| b.index),
        );
        for k in 0..SENSORS {
            out.sensors[k] = Sensor {
                value: 0.0,
                angle: self.angles[k],
            };
        }
        if s.robots.is_empty() && s.boxes.is_empty() && s.cylinders.is_empty() {
            return;
        }
        let reach_end = r + self.range;
        for k in 0..self.count {
            let dir = h * self.dirs[k];
            let a = c + dir * r;
            let b = c + dir * reach_end;
            let mut best = 1.0;
            let mut hit = false;
            for n in &s.robots {
                // Behind the sensor, or off to the side of its ray.
                let maybe = (dir.dot(&n.rel) >= -e) & (dir.perp(&n.rel).abs() <= e + CULL_MARGIN);
                if !maybe {
                    continue;
                }
                if let Some(t) = self
                    .shape
                    .segment_entry(&a, &b, &n.centre, &n.gripper)
                    .filter(|&t| t < best)
                {
                    best = t;
                    hit = true;
                }
            }
            for &g in &s.boxes {
                if let Some(t) = index.geoms[g as usize]
                    .segment_entry(&a, &b)
                    .filter(|&t| t < best)
                {
                    best = t;
                    hit = true;
                }
            }
            for &g in &s.cylinders {
                if let Some(t) = cylinders[g as usize]
                    .segment_entry(&a, &b)
                    .filter(|&t| t < best)
                {
                    best = t;
                    hit = true;
                }
            }
            let len = (b - a).dot(&(b - a)).sqrt();
            out.sensors[k].value = reading(hit.then_some(best * len));
        }
    }
}

impl Device for Model {
    type Spec = Spec;
    type Reading = Reading;
    type Setting = Setting;
    type Config = Config;
    type Scratch = Scratch;
    type Slot = ();
    type GoldenCase = ();
    type GoldenFrame = Golden;

    fn check(p: &Spec, s: &Scenario) -> Result<(), Problem> {
        if p.count as usize != SENSORS {
            return Err((
                "count".into(),
                format!(
                    "the foot-bot and the sensor frame have {SENSORS} proximity sensors, got {}",
                    p.count
                ),
            ));
        }
        finite("first_angle_deg", p.first_angle_deg)?;
        finite("spacing_deg", p.spacing_deg)?;
        positive("range", p.range)?;
        noise::check_level("noise_level", p.noise_level)?;
        sensor_height("height", p.height, s.robots.body_height)
    }

    fn config(p: &Spec, _s: &Scenario) -> Config {
        Config {
            angles: std::array::from_fn(|i| p.angle(i)),
        }
    }

    fn new(p: &Spec, s: &Scenario, _robots: usize) -> Model {
        let count = (p.count as usize).min(SENSORS);
        let mut dirs = [Vector::zeros(); SENSORS];
        let mut angles = [0.0; SENSORS];
        for i in 0..count {
            angles[i] = p.angle(i);
            dirs[i] = direction(&heading(angles[i]));
        }
        Model {
            shape: crate::sim::arena::robot_shape(s),
            dirs,
            angles,
            count,
            range: p.range,
            height: p.height,
            noise_level: p.noise_level,
            noise: Source::new(Purpose::PROXIMITY),
        }
    }

    noise::level_noise!();

    fn channels(r: &Reading, out: &mut dyn FnMut(String, f64)) {
        for (k, s) in r.sensors.iter().enumerate() {
            out(format!("proximity[{}].value", k + 1), s.value);
        }
    }

    fn reach(&self) -> Reach {
        let r = self.shape.radius;
        Reach {
            robots: r + self.range + self.shape.extent(),
            boxes: r + self.range,
        }
    }

    /// The robots and boxes within the sensors' reach are picked out of the robot's
    /// neighbourhood once, and each of the 24 rays tests only those. A ray's reading is the
    /// nearest entry among the candidates it may touch, whatever their order, so it is the
    /// one a test of every neighbour per ray finds.
    fn sense(&self, v: &View<'_>, s: &mut Scratch, _: &mut (), out: &mut Reading) {
        self.sense_exact(v, s, out);
        let values = out.sensors.iter_mut().map(|s| &mut s.value);
        self.noise.unit_readings(v.index, self.noise_level, values);
    }

    fn compare(_p: &Spec, g: &Golden, got: &Reading, c: &mut Compare<'_>) {
        let Some(want) = &g.proximity else { return };
        c.lengths("proximity", want.len(), got.sensors.len(), "sensors");
        for (k, (want, have)) in want.iter().zip(&got.sensors).enumerate() {
            let tol = c.tol;
            let problems = [
                c.check("proximity", "value", want.value, have.value, tol.value),
                c.check("proximity", "angle", want.angle, have.angle, tol.angle),
            ];
            c.outside_if(
                "proximity",
                Some(k),
                problems.into_iter().flatten().collect(),
            );
        }
    }
}

/// One sensor as ARGoS read it.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoldenSensor {
    pub value: f64,
    pub angle: f64,
}

/// A golden frame's `proximity`: every sensor as ARGoS read it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Golden {
    pub proximity: Option<Vec<GoldenSensor>>,
}

impl GoldenPart for Golden {
    const KEYS: &'static [&'static str] = &["proximity"];
    const SENSORS: &'static [&'static str] = &["proximity"];
    const FILES: &'static [&'static str] = &["proximity.json"];

    fn read<'de, D: Deserializer<'de>>(&mut self, _k: usize, d: D) -> Result<(), D::Error> {
        self.proximity = Some(Vec::deserialize(d)?);
        Ok(())
    }

    fn missing(&self) -> Option<&'static str> {
        self.proximity.is_none().then_some("proximity")
    }
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use super::*;

    #[test]
    fn curve_saturates_and_decays() {
        assert_eq!(reading(None), 0.0);
        assert_eq!(reading(Some(0.0)), 1.0);
        assert_eq!(reading(Some(0.009889)), 1.0);
        // The curve is not continuous at saturation: just past it, it reads 0.99996.
        assert!((reading(Some(0.00989)) - 0.0100527 / (0.00989 + 0.000163144)).abs() < 1e-15);
        assert!(reading(Some(0.00989)) < 1.0);
        let d = 0.02;
        assert!((reading(Some(d)) - 0.0100527 / 0.020163144).abs() < 1e-15);
        assert!((reading(Some(0.1)) - 0.10035).abs() < 1e-4);
    }

    /// A crowd against walls: every ray reads, bit for bit, the nearest entry among every
    /// other robot and every box, so the candidates picked per robot drop none that a ray
    /// enters.
    #[test]
    fn crowd_reads_the_nearest_of_everything() {
        use crate::devices::Rig;
        use crate::sim::arena::{Arena, robot_shape};
        use crate::sim::body::{Body, Liveness, Pose};

        let s = Scenario::default_landmarks();
        let spec = s
            .devices
            .proximity
            .clone()
            .expect("the study declares proximity");
        let mut bodies = Vec::new();
        for k in 0..48u32 {
            let (i, j) = (k % 8, k / 8);
            bodies.push(Body {
                id: k + 1,
                pose: Pose {
                    // Centres 0.18 to 0.22 m apart, so that neighbours sit within the
                    // sensors' reach, against the nest's west wall and the arena's south one.
                    x: -1.88 + f64::from(i) * 0.2 + f64::from(k * 7 % 5) * 0.005,
                    y: -4.85 + f64::from(j) * 0.2 + f64::from(k * 3 % 7) * 0.003,
                    yaw: f64::from(k * 37 % 360).to_radians(),
                },
                liveness: Liveness::Alive,
                failed_at: None,
            });
        }
        let arena = Arena::new(&s);
        let mut rig = Rig::new(&s, bodies.len());
        let mut frames = vec![protocol::SensorFrame::EMPTY; bodies.len()];
        rig.sense(1, &arena, &bodies, &mut frames);
        let shape = robot_shape(&s);
        let boxes = arena.box_index(1.0);
        let mut hits = 0;
        for (i, me) in bodies.iter().enumerate() {
            let c = me.pose.centre();
            let h = heading(me.pose.yaw);
            for k in 0..SENSORS {
                let dir = h * direction(&heading(spec.angle(k)));
                let a = c + dir * shape.radius;
                let b = c + dir * (shape.radius + spec.range);
                let mut best: Option<f64> = None;
                let mut consider = |t: Option<f64>| {
                    if let Some(t) = t {
                        best = Some(best.map_or(t, |b: f64| b.min(t)));
                    }
                };
                for (j, o) in bodies.iter().enumerate() {
                    if j != i {
                        let oc = o.pose.centre();
                        let g = shape.gripper_centre(&oc, &heading(o.pose.yaw));
                        consider(shape.segment_entry(&a, &b, &oc, &g));
                    }
                }
                for g in boxes.geoms.iter().filter(|g| g.blocks_at(spec.height)) {
                    consider(g.segment_entry(&a, &b));
                }
                hits += usize::from(best.is_some());
                let len = (b - a).dot(&(b - a)).sqrt();
                let want = reading(best.filter(|&t| t < 1.0).map(|t| t * len));
                assert_eq!(
                    frames[i].proximity.sensors[k].value.to_bits(),
                    want.to_bits(),
                    "robot {} sensor {k}",
                    i + 1
                );
            }
        }
        // The crowd is dense enough that many rays read something.
        assert!(hits > 200, "{hits} rays hit");
    }

    #[test]
    fn angles_match_argos_convention() {
        assert!((sensor_angle(7.5, 15.0, 0) - PI / 24.0).abs() < 1e-15);
        assert!((sensor_angle(7.5, 15.0, 11) - 3.010692959690218).abs() < 1e-15);
        assert!((sensor_angle(7.5, 15.0, 12) + 3.0106929596902186).abs() < 1e-15);
        assert!((sensor_angle(7.5, 15.0, 23) + PI / 24.0).abs() < 1e-15);
        assert_eq!(sensor_angle(0.0, 180.0, 1), PI);
    }
}
