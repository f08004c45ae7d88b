//! ARGoS's foot-bot light sensor (`footbot_light`, `rot_z_only`): per light of the arena, in
//! the order of the lights' ids, a ray from the robot's origin on the floor to the light;
//! a light no body hides adds `exp(-2 d)` (d its distance over its intensity, nothing beyond
//! 2.5) to the 13 sensors facing it, scaled down linearly with each one's angle to it. The
//! maths is `CFootBotLightRotZOnlySensor::Update`'s, operation for operation, and the
//! occlusion is dynamics2d's three-dimensional ray query (`Dynamics2DSegmentQueryFunc`): a
//! box, a robot or any other body hides the light when the ray meets its side below its top,
//! or crosses its top face, so that a light shines over a low box and a short robot.
//!
//! Its table `[light]` has one key, ARGoS's `noise_level` l: every sensor's sum gets
//! Uniform[-l, l], then is clamped to [0, 1], also with no light in the arena. A scenario
//! without the table has no model and pays nothing; with the table, no noise and no light, a
//! robot's reading is the dark ring, with no ray cast.

use serde::{Deserialize, Deserializer, Serialize};

use protocol::devices::light::{Config, Reading, SENSORS, SPACING, Setting};

use super::noise::{self, Purpose, Source};
use super::proximity::GoldenSensor;
use super::{Compare, Device, GoldenPart, Problem, Solid, View};
use crate::sim::geometry::{BoxGeom, CULL_MARGIN, CylinderGeom, Point, RobotShape, segment_disc};
use crate::sim::scenario::Scenario;

/// `[light]`: the noise alone.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// ARGoS's `noise_level`; 0 (the default): no noise and no draw.
    #[serde(default, skip_serializing_if = "noise::is_zero")]
    pub noise_level: f64,
}

/// Beyond this distance over intensity a light adds nothing (`f_distance > 2.5f`).
pub const CUT_OFF: f64 = 2.5;

/// A light as the light sensors read it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Light {
    pub(super) position: [f64; 3],
    pub(super) intensity: f64,
}

/// The arena's lights that shine (intensity above 0; a light of intensity 0 adds nothing, and
/// its colour plays no part), in the order of their ids, as ARGoS's light sensors take them
/// from the space's map of entities by type and id.
pub(super) fn shining(s: &Scenario) -> Vec<Light> {
    let mut by_id: Vec<_> = s
        .arena
        .lights
        .iter()
        .filter(|l| l.intensity > 0.0)
        .collect();
    by_id.sort_by(|a, b| a.id.as_bytes().cmp(b.id.as_bytes()));
    by_id
        .into_iter()
        .map(|l| Light {
            position: l.position,
            intensity: l.intensity,
        })
        .collect()
}

/// The lights that shine (intensity above 0), in the order of their ids, and the robots'
/// outline for the occlusion test.
pub struct Model {
    lights: Vec<Light>,
    shape: RobotShape,
    /// Each sensor's angle, computed once.
    dark: Reading,
    noise_level: f64,
    noise: Source,
}

/// `ComputeReading`: what a light at `distance` over its intensity gives a sensor facing it.
#[inline]
pub fn received(distance: f64) -> f64 {
    if distance > CUT_OFF {
        0.0
    } else {
        (-distance * 2.0).exp()
    }
}

/// `ScaleReading`: the share a sensor `delta` rad away from the light's direction receives,
/// 1 facing it, 0 at a right angle and beyond.
#[inline]
pub fn share(delta: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, PI};
    if delta > FRAC_PI_2 {
        0.0
    } else {
        1.0 - 2.0 * delta / PI
    }
}

/// A ray in three dimensions from `start` to `end`, and whether a body's shape hides `end`:
/// the light sensor's rays and the camera's.
pub(super) struct Ray {
    pub(super) start: [f64; 3],
    pub(super) end: [f64; 3],
}

impl Ray {
    /// `CRay3::GetPoint`'s height at fraction `t`.
    #[inline]
    fn z_at(&self, t: f64) -> f64 {
        self.start[2] + t * (self.end[2] - self.start[2])
    }

    /// The fraction at which the ray crosses the plane at `top`, and the point there: the
    /// top-face test of `Dynamics2DSegmentQueryFunc`.
    #[inline]
    fn at_top(&self, top: f64) -> (f64, Point) {
        let t = (self.start[2] - top) / (self.start[2] - self.end[2]);
        let p = Point::new(
            self.start[0] + t * (self.end[0] - self.start[0]),
            self.start[1] + t * (self.end[1] - self.start[1]),
        );
        (t, p)
    }

    /// Whether a shape the two-dimensional query entered at `t` (`None`: not entered) is an
    /// intersection closer than the ray's end: its side at a height within `[0, top]`, or its
    /// top face when the ray passes over the side (`inside` says whether a point lies in the
    /// shape's footprint). ARGoS keeps an intersection when its fraction is below 1.
    #[inline]
    fn hides(&self, t: Option<f64>, top: f64, inside: impl Fn(&Point) -> bool) -> bool {
        let Some(t) = t else { return false };
        let z = self.z_at(t);
        if (0.0..=top).contains(&z) {
            return t < 1.0;
        }
        if z > top {
            let (t, p) = self.at_top(top);
            return inside(&p) && t < 1.0;
        }
        false
    }

    fn a(&self) -> Point {
        Point::new(self.start[0], self.start[1])
    }

    fn b(&self) -> Point {
        Point::new(self.end[0], self.end[1])
    }

    /// Whether the box hides the end.
    pub(super) fn box_hides(&self, g: &BoxGeom) -> bool {
        self.hides(g.segment_entry(&self.a(), &self.b()), g.height, |p| {
            g.contains_point(p)
        })
    }

    /// Whether the cylinder hides the end.
    pub(super) fn cylinder_hides(&self, g: &CylinderGeom) -> bool {
        self.hides(g.segment_entry(&self.a(), &self.b()), g.height, |p| {
            g.contains_point(p)
        })
    }

    /// Whether a disc of radius `r` at `c`, `top` high, hides the end: Chipmunk's circle
    /// segment query, and `cpCircleShapePointQuery` (strictly within the radius) for the top.
    pub(super) fn disc_hides(&self, c: &Point, r: f64, top: f64) -> bool {
        self.hides(segment_disc(&self.a(), &self.b(), c, r), top, |p| {
            let d = p - c;
            d.dot(&d) < r * r
        })
    }

    /// Whether a robot (its body or its gripper, each a shape of its own) hides the end. A
    /// robot the segment does not come within its extent of ([`Ray::may_meet`]) is not tested.
    pub(super) fn robot_hides(&self, shape: &RobotShape, other: &Solid) -> bool {
        self.may_meet(&other.centre, shape.extent() + CULL_MARGIN)
            && (self.disc_hides(&other.centre, shape.radius, shape.height)
                || (shape.gripper_radius > 0.0
                    && self.disc_hides(&other.gripper, shape.gripper_radius, shape.height)))
    }

    /// Whether the horizontal segment may come within `reach` of `c`: false only when its
    /// line passes farther than `reach` from `c`, or `c` projects onto the line more than
    /// `reach` before the start or beyond the end. Then every point of the segment is farther
    /// than `reach` from `c`, and a disc within `reach - CULL_MARGIN` of `c` (a robot's body
    /// and gripper within its extent) is farther than its radius plus [`CULL_MARGIN`] from
    /// the segment, far above the rounding of Chipmunk's segment query: the query finds no
    /// entry and the disc hides nothing. Squares, not roots: `cross(d, w)² > reach² |d|²` for
    /// the line, `(d·w)² > reach² |d|²` on the wrong side of an end.
    #[inline]
    pub(super) fn may_meet(&self, c: &Point, reach: f64) -> bool {
        let d = [self.end[0] - self.start[0], self.end[1] - self.start[1]];
        let w = [c.x - self.start[0], c.y - self.start[1]];
        let len2 = d[0] * d[0] + d[1] * d[1];
        let r2 = reach * reach * len2;
        let cross = d[0] * w[1] - d[1] * w[0];
        let along = d[0] * w[0] + d[1] * w[1];
        let beyond = along - len2;
        cross * cross <= r2
            && (along >= 0.0 || along * along <= r2)
            && (beyond <= 0.0 || beyond * beyond <= r2)
    }
}

impl Model {
    /// How far from a sensor at `c` (on the floor) a robot's centre can be and the robot still
    /// hide `light`: the ray climbs from the floor to the light, over a robot's top (by the
    /// margin) beyond `s0 = (top + margin) d / z` of the way (`d` the light's horizontal
    /// distance, `z` its height), so a robot whose footprint lies wholly beyond `s0` meets it
    /// above its side, and the ray crosses the top's plane nearer than `s0`, off its
    /// footprint: neither of [`Ray::robot_hides`]'s tests hides. `None` for a light no higher
    /// than a robot's top, which any robot may hide.
    fn robots_reach(&self, c: &Point, light: &Light) -> Option<f64> {
        let top = self.shape.height + CULL_MARGIN;
        let z = light.position[2];
        if z <= top {
            return None;
        }
        let (dx, dy) = (light.position[0] - c.x, light.position[1] - c.y);
        let d = (dx * dx + dy * dy).sqrt();
        Some(top * d / z + self.shape.extent() + 2.0 * CULL_MARGIN)
    }

    /// The sums over the lights, not yet clamped.
    fn sense_exact(&self, v: &View<'_>, out: &mut Reading) {
        *out = self.dark;
        if self.lights.is_empty() {
            return;
        }
        let c = v.me.centre;
        // The yaw as the embodied entity's orientation gives it back (`ToEulerAngles`).
        let yaw = super::positioning::orientation(v.me.yaw).euler_zyx()[0];
        let half = SPACING * 0.5;
        for light in &self.lights {
            let ray = Ray {
                start: [c.x, c.y, 0.0],
                end: light.position,
            };
            let hidden = v.scene.boxes.geoms.iter().any(|g| ray.box_hides(g))
                || v.scene.cylinders.iter().any(|g| ray.cylinder_hides(g))
                || match self
                    .robots_reach(&c, light)
                    .filter(|&r| r + CULL_MARGIN < v.near.radius())
                {
                    Some(reach) => {
                        let limit = v.near.ring_limit(reach);
                        v.near
                            .robots
                            .iter()
                            .take_while(|n| n.ring <= limit)
                            .filter(|n| n.dist <= reach)
                            .any(|n| {
                                let o = &v.scene.solids[n.index as usize];
                                o.solid && ray.robot_hides(&self.shape, o)
                            })
                    }
                    None => v.scene.solids.iter().enumerate().any(|(j, o)| {
                        j != v.index && o.solid && ray.robot_hides(&self.shape, o)
                    }),
                };
            if hidden {
                continue;
            }
            let to = [
                (light.position[0] - c.x) / light.intensity,
                (light.position[1] - c.y) / light.intensity,
                (light.position[2] - 0.0) / light.intensity,
            ];
            let a = to[1].atan2(to[0]) - yaw;
            let f = (a - half) / SPACING;
            // Rounded away from 0 by truncation, as ARGoS's `SInt32` cast.
            let nearest = (if f > 0.0 { f + 0.5 } else { f - 0.5 }) as i32;
            let d = (to[0] * to[0] + to[1] * to[1] + to[2] * to[2]).sqrt();
            let r = received(d);
            for offset in -6..7 {
                let k = (nearest.saturating_add(offset)).rem_euclid(SENSORS as i32) as usize;
                let s = &mut out.sensors[k];
                let delta = protocol::angle::signed_normalize(a - s.angle).abs();
                s.value += r * share(delta);
            }
        }
    }
}

impl Device for Model {
    type Spec = Spec;
    type Reading = Reading;
    type Setting = Setting;
    type Config = Config;
    type Scratch = ();
    type Slot = ();
    type GoldenCase = ();
    type GoldenFrame = Golden;

    /// `show_rays` draws; `implementation` is checked against [`Device::ARGOS_IMPLEMENTATIONS`].
    const ARGOS_IGNORED: &'static [&'static str] = &["implementation", "show_rays"];

    const ARGOS_IMPLEMENTATIONS: &'static [&'static str] = &["rot_z_only"];

    fn check(spec: &Spec, _s: &Scenario) -> Result<(), Problem> {
        noise::check_level("noise_level", spec.noise_level)
    }

    fn config(_: &Spec, _s: &Scenario) -> Config {}

    fn new(spec: &Spec, s: &Scenario, _robots: usize) -> Model {
        Model {
            lights: shining(s),
            shape: crate::sim::arena::robot_shape(s),
            dark: Reading::dark(),
            noise_level: spec.noise_level,
            noise: Source::new(Purpose::LIGHT),
        }
    }

    fn argos_default() -> Option<Spec> {
        Some(Spec::default())
    }

    noise::level_noise!();

    fn channels(r: &Reading, out: &mut dyn FnMut(String, f64)) {
        for (k, s) in r.sensors.iter().enumerate() {
            out(format!("light[{}].value", k + 1), s.value);
        }
    }

    fn sense(&self, v: &View<'_>, _: &mut (), _: &mut (), out: &mut Reading) {
        self.sense_exact(v, out);
        let values = out.sensors.iter_mut().map(|s| &mut s.value);
        if self.noise_level > 0.0 {
            self.noise.unit_readings(v.index, self.noise_level, values);
        } else {
            values.for_each(|v| *v = v.clamp(0.0, 1.0));
        }
    }

    fn compare(_: &Spec, g: &Golden, got: &Reading, c: &mut Compare<'_>) {
        let Some(want) = &g.light else { return };
        c.lengths("light", want.len(), got.sensors.len(), "sensors");
        for (k, (want, have)) in want.iter().zip(&got.sensors).enumerate() {
            let tol = c.tol;
            let problems = [
                c.check("light", "value", want.value, have.value, tol.value),
                c.check("light", "angle", want.angle, have.angle, tol.angle),
            ];
            c.outside_if("light", Some(k), problems.into_iter().flatten().collect());
        }
    }
}

/// A golden frame's `light`: every sensor as ARGoS read it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Golden {
    pub light: Option<Vec<GoldenSensor>>,
}

impl GoldenPart for Golden {
    const KEYS: &'static [&'static str] = &["light"];
    const SENSORS: &'static [&'static str] = &["light"];
    /// `light.json` is not among the files whose every case must pass: one of its cases is
    /// one where ARGoS itself stops, so the tests replay it on its own.
    const FILES: &'static [&'static str] = &[];

    fn read<'de, D: Deserializer<'de>>(&mut self, _k: usize, d: D) -> Result<(), D::Error> {
        self.light = Some(Vec::deserialize(d)?);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reading_curve_is_argos_s() {
        assert_eq!(received(0.0), 1.0);
        assert_eq!(received(2.5), (-5.0f64).exp());
        assert_eq!(received(2.5000001), 0.0);
        assert_eq!(share(0.0), 1.0);
        // 0 at a right angle; a hair nearer, a hair above 0 (as ARGoS's 1.19e-17 of
        // `light_relative_angles`, whose angle misses pi/2 in its last bits).
        let right = std::f64::consts::FRAC_PI_2;
        assert_eq!(share(right), 0.0);
        assert!(share(right - 1e-15) > 0.0);
        assert_eq!(share(1.6), 0.0);
    }

    fn ray(to: [f64; 3]) -> Ray {
        Ray {
            start: [0.0, 0.0, 0.0],
            end: to,
        }
    }

    /// `light_low_box`: a 0.1 m box half-way to a light 0.5 m high lets it shine over; the
    /// same box next to the robot hides it; a box the ray leaves through the top hides it.
    #[test]
    fn a_ray_passes_over_a_low_box_and_not_a_near_one() {
        let low_far = BoxGeom::new(Point::new(0.5, 0.0), [0.05, 0.2].into(), 0.0, 0.1);
        assert!(!ray([1.0, 0.0, 0.5]).box_hides(&low_far));
        let low_near = BoxGeom::new(Point::new(0.18, 0.0), [0.02, 0.2].into(), 0.0, 0.1);
        assert!(ray([1.0, 0.0, 0.5]).box_hides(&low_near));
        let tall = BoxGeom::new(Point::new(0.5, 0.0), [0.05, 0.2].into(), 0.0, 0.5);
        assert!(ray([1.0, 0.0, 0.5]).box_hides(&tall));
        // Beyond the light: not on the ray.
        assert!(!ray([0.3, 0.0, 0.5]).box_hides(&tall));
    }

    proptest::proptest! {
        /// [`Ray::may_meet`] says no only for discs the exact test does not find: segments
        /// anywhere, and discs beside them, across them and past their ends, grazing them
        /// within a hair of the margin.
        #[test]
        fn a_disc_out_of_reach_hides_nothing(
            start in proptest::array::uniform3(-1.0f64..1.0),
            end in proptest::array::uniform3(-1.0f64..1.0),
            along in -0.3f64..1.3,
            r in 0.005f64..0.1,
            off in proptest::prop_oneof![
                proptest::strategy::Just(0.0),
                proptest::strategy::Just(1e-12),
                proptest::strategy::Just(-1e-12),
                proptest::strategy::Just(CULL_MARGIN),
                proptest::strategy::Just(CULL_MARGIN * 1.0001),
                -0.05f64..0.05
            ],
            top in 0.0f64..1.0,
        ) {
            let ray = Ray { start: [start[0], start[1], start[2].abs()], end: [end[0], end[1], end[2].abs()] };
            let d = [end[0] - start[0], end[1] - start[1]];
            let len = d[0].hypot(d[1]).max(1e-12);
            let c = Point::new(
                start[0] + along * d[0] - d[1] / len * (r + off),
                start[1] + along * d[1] + d[0] / len * (r + off),
            );
            if !ray.may_meet(&c, r + CULL_MARGIN) {
                proptest::prop_assert!(!ray.disc_hides(&c, r, top));
                proptest::prop_assert!(segment_disc(&ray.a(), &ray.b(), &c, r).is_none());
            }
        }
    }

    #[test]
    fn a_ray_passes_over_a_short_robot() {
        let shape = RobotShape {
            radius: 0.085,
            gripper_radius: 0.01,
            height: 0.1469,
        };
        let other = Solid {
            centre: Point::new(0.5, 0.0),
            gripper: Point::new(0.585, 0.0),
            solid: true,
            ..Solid::default()
        };
        // 0.04 m high where it meets the robot: hidden.
        assert!(ray([1.0, 0.0, 0.1]).robot_hides(&shape, &other));
        // 0.28 m high: over it.
        assert!(!ray([1.0, 0.0, 1.0]).robot_hides(&shape, &other));
    }
}
