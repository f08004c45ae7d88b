//! ARGoS's generic light sensor on a foot-bot (`<light implementation="default"/>`,
//! `CLightDefaultSensor::Update`): per sensor of the foot-bot's light ring (24 on the body's
//! circle, 0.06f above the floor, the first at half a spacing), a ray from the sensor to each
//! light that shines, in the order of the lights' ids; a light no body hides adds
//! (intensity / distance)², and the sum is clamped to [0, 1].
//!
//! No body is left out of the occlusion test, not even the robot's own (ARGoS asks for the
//! closest body on the ray without excluding the sensing robot). A ray from a sensor facing
//! away from a light goes into the robot's own body, and whether Chipmunk's circle query finds
//! the body depends on whether the sensor's place rounds to just inside the circle or just
//! outside it: so the ring's places and the body's orientation are computed as ARGoS computes
//! them, operation for operation (`AddSensorRing`'s angles and `RotateZ`, the anchor's
//! quaternion and `CVector3::Rotate`), and the readings of such sensors are the full value or
//! 0 as ARGoS's are.
//!
//! Its table `[generic_light]` has one key, ARGoS's `noise_level` l: every sensor's sum gets
//! Uniform[-l, l], then is clamped to [0, 1], also with no light in the arena. A scenario
//! without the table has no model and pays nothing.

use serde::{Deserialize, Deserializer, Serialize};

use protocol::devices::generic_light::{Config, Reading, SENSORS, Setting};

use super::light::{Light, Ray, shining};
use super::noise::{self, Purpose, Source};
use super::{Compare, Device, GoldenPart, Problem, View};
use crate::sim::geometry::RobotShape;
use crate::sim::scenario::Scenario;

/// `[generic_light]`: the noise alone.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// ARGoS's `noise_level`; 0 (the default): no noise and no draw.
    #[serde(default, skip_serializing_if = "noise::is_zero")]
    pub noise_level: f64,
}

/// `PROXIMITY_SENSOR_RING_ELEVATION`, the light ring's too: a `float` literal in ARGoS.
pub const RING_ELEVATION: f64 = 0.06f32 as f64;

/// Sensor `i`'s place in the robot frame, on a ring of `radius` (the body's): ARGoS's
/// `CLightSensorEquippedEntity::AddSensorRing`, its angle `start + i * spacing`
/// signed-normalised, with `start = (PI / 12.0f) * 0.5f` and `spacing = TWO_PI / 24`.
pub fn ring_place(radius: f64, i: usize) -> [f64; 3] {
    use std::f64::consts::PI;
    let start = (PI / 12.0) * 0.5;
    let spacing = (2.0 * PI) / SENSORS as f64;
    let angle = protocol::angle::signed_normalize(start + i as f64 * spacing);
    let (sin, cos) = (angle.sin(), angle.cos());
    [radius * cos, radius * sin, RING_ELEVATION]
}

/// `CalculateReading`: what a light of `intensity` at `distance` gives.
#[inline]
pub fn received(distance: f64, intensity: f64) -> f64 {
    (intensity * intensity) / (distance * distance)
}

pub struct Model {
    lights: Vec<Light>,
    shape: RobotShape,
    /// Each sensor's place in the robot frame.
    ring: [[f64; 3]; SENSORS],
    noise_level: f64,
    noise: Source,
}

impl Model {
    /// The sums over the lights, not yet clamped.
    fn sense_exact(&self, v: &View<'_>, out: &mut Reading) {
        out.values = [0.0; SENSORS];
        if self.lights.is_empty() {
            return;
        }
        let c = v.me.centre;
        // The body's anchor, as dynamics2d writes it back: `FromAngleAxis` of its angle.
        let q = super::positioning::orientation(v.me.yaw);
        for (value, place) in out.values.iter_mut().zip(&self.ring) {
            let p = q.rotate(*place);
            let start = [p[0] + c.x, p[1] + c.y, p[2] + 0.0];
            for light in &self.lights {
                let ray = Ray {
                    start,
                    end: light.position,
                };
                let hidden = v.scene.boxes.geoms.iter().any(|g| ray.box_hides(g))
                    || v.scene.cylinders.iter().any(|g| ray.cylinder_hides(g))
                    || v.scene
                        .solids
                        .iter()
                        .any(|o| o.solid && ray.robot_hides(&self.shape, o));
                if hidden {
                    continue;
                }
                let to = [
                    light.position[0] - start[0],
                    light.position[1] - start[1],
                    light.position[2] - start[2],
                ];
                let d = (to[0] * to[0] + to[1] * to[1] + to[2] * to[2]).sqrt();
                *value += received(d, light.intensity);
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

    /// `show_rays` draws.
    const ARGOS_IGNORED: &'static [&'static str] = &["implementation", "show_rays"];

    fn check(spec: &Spec, s: &Scenario) -> Result<(), Problem> {
        noise::check_level("noise_level", spec.noise_level)?;
        if s.devices.light.is_some() {
            return Err((
                String::new(),
                "[light] (ARGoS's footbot_light) is declared too, and both are robot.light: a robot has one or the other".into(),
            ));
        }
        Ok(())
    }

    fn config(_: &Spec, _s: &Scenario) -> Config {}

    fn new(spec: &Spec, s: &Scenario, _robots: usize) -> Model {
        let radius = s.robots.body_radius;
        Model {
            lights: shining(s),
            shape: crate::sim::arena::robot_shape(s),
            ring: std::array::from_fn(|i| ring_place(radius, i)),
            noise_level: spec.noise_level,
            noise: Source::new(Purpose::GENERIC_LIGHT),
        }
    }

    fn argos_default() -> Option<Spec> {
        Some(Spec::default())
    }

    noise::level_noise!();

    fn channels(r: &Reading, out: &mut dyn FnMut(String, f64)) {
        for (k, v) in r.values.iter().enumerate() {
            out(format!("light_generic[{}]", k + 1), *v);
        }
    }

    fn sense(&self, v: &View<'_>, _: &mut (), _: &mut (), out: &mut Reading) {
        self.sense_exact(v, out);
        if self.noise_level > 0.0 {
            self.noise
                .unit_readings(v.index, self.noise_level, &mut out.values);
        } else {
            out.values.iter_mut().for_each(|v| *v = v.clamp(0.0, 1.0));
        }
    }

    fn compare(_: &Spec, g: &Golden, got: &Reading, c: &mut Compare<'_>) {
        let Some(want) = &g.light_generic else { return };
        c.lengths("generic_light", want.len(), got.values.len(), "sensors");
        for (k, (want, have)) in want.iter().zip(&got.values).enumerate() {
            let tol = c.tol.value;
            let problem = c.check("generic_light", "value", *want, *have, tol);
            c.outside_if("generic_light", Some(k), problem.into_iter().collect());
        }
    }
}

/// A golden frame's `light_generic`: every sensor's number as ARGoS's script read it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Golden {
    pub light_generic: Option<Vec<f64>>,
}

impl GoldenPart for Golden {
    const KEYS: &'static [&'static str] = &["light_generic"];
    const SENSORS: &'static [&'static str] = &["generic_light"];

    fn read<'de, D: Deserializer<'de>>(&mut self, _k: usize, d: D) -> Result<(), D::Error> {
        self.light_generic = Some(Vec::deserialize(d)?);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::rig::{Nearby, Solid, with_view};
    use crate::sim::arena::Arena;
    use crate::sim::geometry::{Point, heading};
    use crate::sim::scenario::LightSpec;

    /// `light_generic_sensor`'s arena: one light of intensity 1 at (0, 0, 0.5).
    fn scenario() -> Scenario {
        let mut s = Scenario::default_landmarks();
        s.arena.boxes.clear();
        s.arena.lights = vec![LightSpec {
            id: "light".into(),
            position: [0.0, 0.0, 0.5],
            colour: protocol::colour::Rgb(255, 255, 0),
            intensity: 1.0,
            medium: Some("leds".into()),
        }];
        s.devices.light = None;
        s.devices.generic_light = Some(Spec::default());
        s
    }

    /// The reading of a robot alone at `(x, y)`, heading `yaw_deg`.
    fn read(s: &Scenario, (x, y, yaw_deg): (f64, f64, f64)) -> [f64; SENSORS] {
        let a = Arena::new(s);
        let model = Model::new(s.devices.generic_light.as_ref().unwrap(), s, 1);
        let shape = crate::sim::arena::robot_shape(s);
        let centre = Point::new(x, y);
        let h = heading(yaw_deg.to_radians());
        let me = Solid {
            centre,
            heading: h,
            gripper: shape.gripper_centre(&centre, &h),
            yaw: yaw_deg.to_radians(),
            alive: true,
            solid: true,
        };
        let mut out = Reading::default();
        with_view(s, &a, &me, &Nearby::default(), |v| {
            model.sense(v, &mut (), &mut (), &mut out)
        });
        out.values
    }

    /// ARGoS's readings of `light_generic_sensor`, bit for bit: the sensors facing away from
    /// the light read it or not as their places round inside or outside the body.
    #[test]
    fn the_ring_reads_argos_s_numbers_self_occlusion_included() {
        // The case's three robots stand far from each other's rays: each is read alone.
        let s = scenario();
        let fb1 = [
            1, 1, 1, 1, 1, 0, 0, 1, 0, 1, 0, 0, 0, 1, 1, 0, 1, 1, 0, 1, 1, 1, 1, 1,
        ];
        assert_eq!(read(&s, (0.5, 0.0, 180.0)), fb1.map(f64::from));
        let fb2 = read(&s, (6.123233995736766e-17, 1.0, 180.0));
        assert_eq!(fb2[0], 0.8484410974305387);
        assert_eq!(fb2[15], 0.7486376829830094);
        assert_eq!(fb2[12], 0.0);
        let fb3 = read(&s, (-2.0, 2.4492935982947064e-16, 180.0));
        assert_eq!(fb3[11], 0.25882635147125915);
        assert_eq!(fb3[1], 0.0);
        assert_eq!(fb3[14], 0.25438984804171044);
    }

    #[test]
    fn the_ring_is_the_light_ring_of_the_foot_bot() {
        let r = 0.0850367546081543;
        let first = ring_place(r, 0);
        assert!((first[1].atan2(first[0]) - 7.5f64.to_radians()).abs() < 1e-15);
        assert!((first[0].hypot(first[1]) - r).abs() < 1e-17);
        let last = ring_place(r, 23);
        assert!((last[1].atan2(last[0]) + 7.5f64.to_radians()).abs() < 1e-15);
        assert_eq!(first[2], f64::from(0.06f32));
        assert_eq!(received(0.5, 1.0), 4.0);
    }

    #[test]
    fn no_light_reads_dark_and_both_light_sensors_are_refused() {
        let mut s = scenario();
        s.arena.lights.clear();
        assert_eq!(read(&s, (0.0, 0.0, 0.0)), [0.0; SENSORS]);
        s.devices.light = Some(Default::default());
        let (field, why) = Model::check(&Spec::default(), &s).unwrap_err();
        assert_eq!(field, "");
        assert!(why.contains("robot.light"), "{why}");
    }
}
