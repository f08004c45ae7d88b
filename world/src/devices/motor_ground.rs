//! The foot-bot's four motor ground sensors: the floor's grey level under fixed points of the
//! robot frame. Their table (`[ground]`) is the one home of where they sit: the world senses
//! there, and a Lua script's `robot.motor_ground[i].offset` says so.

use serde::{Deserialize, Deserializer, Serialize};

use protocol::devices::motor_ground::{Config, Reading, SENSORS, Setting};

use super::noise::{self, Purpose, Source};
use super::{Compare, Device, GoldenPart, Problem, View};
use crate::sim::geometry::Vector;
use crate::sim::scenario::Scenario;
use crate::sim::validate::finite2;

/// `[ground]`: the sensors' positions in the robot frame, metres, sensor 1 first.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    pub offsets: [[f64; 2]; SENSORS],
    /// ARGoS's `noise_level` l: each grey level gets Uniform[-l, l], then is clamped to
    /// [0, 1]. 0 (the default): no noise and no draw.
    #[serde(default, skip_serializing_if = "noise::is_zero")]
    pub noise_level: f64,
}

pub struct Model {
    offsets: [Vector; SENSORS],
    noise_level: f64,
    noise: Source,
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

    const READS_FLOOR: bool = true;

    /// Ground sensors sit under the body.
    fn check(g: &Spec, s: &Scenario) -> Result<(), Problem> {
        let radius = s.robots.body_radius;
        for (i, o) in g.offsets.iter().enumerate() {
            let field = format!("offsets[{i}]");
            finite2(&field, *o)?;
            if o[0].hypot(o[1]) > radius {
                return Err((
                    field,
                    format!(
                        "{o:?} lies outside the body (radius {radius}): a ground sensor is under the robot"
                    ),
                ));
            }
        }
        noise::check_level("noise_level", g.noise_level)
    }

    fn config(g: &Spec, _s: &Scenario) -> Config {
        Config { offsets: g.offsets }
    }

    fn new(g: &Spec, _s: &Scenario, _robots: usize) -> Model {
        Model {
            offsets: g.offsets.map(Vector::from),
            noise_level: g.noise_level,
            noise: Source::new(Purpose::GROUND),
        }
    }

    noise::level_noise!();

    fn channels(r: &Reading, out: &mut dyn FnMut(String, f64)) {
        for (k, v) in r.values.iter().enumerate() {
            out(format!("motor_ground[{}].value", k + 1), *v);
        }
    }

    /// The grey level under each offset.
    #[inline]
    fn sense(&self, v: &View<'_>, _: &mut (), _: &mut (), out: &mut Reading) {
        floor_under(v, &self.offsets, &mut out.values);
        self.noise
            .unit_readings(v.index, self.noise_level, &mut out.values);
    }

    fn compare(g: &Spec, golden: &Golden, got: &Reading, c: &mut Compare<'_>) {
        if let Some(want) = &golden.motor_ground {
            compare_ring("ground", want, &g.offsets, &got.values, c);
        }
    }
}

/// The floor's grey level (`Arena::grey_at`) under each of `offsets` (robot frame) of robot
/// `v`, into `values`: what a ring of ground sensors reads, the motor ground's as it is and
/// the base ground's thresholded.
#[inline]
pub fn floor_under(v: &View<'_>, offsets: &[Vector], values: &mut [f64]) {
    let (centre, h) = (&v.me.centre, &v.me.heading);
    for (o, value) in offsets.iter().zip(values.iter_mut()) {
        let p = centre + h * o;
        *value = v.scene.arena.grey_at(p.x, p.y);
    }
}

/// Compares a ring of ground sensors with ARGoS's: each sensor's value, and where it sits
/// (`offsets`, metres, against ARGoS's cm); `sensor` names the ring in the problems.
pub fn compare_ring(
    sensor: &str,
    want: &[GoldenSensor],
    offsets: &[[f64; 2]],
    got: &[f64],
    c: &mut Compare<'_>,
) {
    c.lengths(sensor, want.len(), got.len(), "sensors");
    for (k, (want, have)) in want.iter().zip(got).enumerate() {
        let tol = c.tol;
        let mut problems: Vec<String> = c
            .check(sensor, "value", want.value, *have, tol.value)
            .into_iter()
            .collect();
        let o = offsets[k];
        for (axis, (w, h)) in [
            (want.offset[0], o[0] * 100.0),
            (want.offset[1], o[1] * 100.0),
        ]
        .into_iter()
        .enumerate()
        {
            if let Some(p) = c.check(sensor, "offset_cm", w, h, tol.distance_cm) {
                problems.push(format!("{} {p}", ["x", "y"][axis]));
            }
        }
        c.outside_if(sensor, Some(k), problems);
    }
}

/// One sensor as ARGoS read it: its value and where it sits (cm, robot frame).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoldenSensor {
    pub value: f64,
    pub offset: [f64; 2],
}

/// A golden frame's `motor_ground`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Golden {
    pub motor_ground: Option<Vec<GoldenSensor>>,
}

impl GoldenPart for Golden {
    const KEYS: &'static [&'static str] = &["motor_ground"];
    const SENSORS: &'static [&'static str] = &["ground"];
    const FILES: &'static [&'static str] = &["ground.json"];

    fn read<'de, D: Deserializer<'de>>(&mut self, _k: usize, d: D) -> Result<(), D::Error> {
        self.motor_ground = Some(Vec::deserialize(d)?);
        Ok(())
    }

    fn missing(&self) -> Option<&'static str> {
        self.motor_ground.is_none().then_some("motor_ground")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::rig::{Nearby, Solid};
    use crate::sim::arena::Arena;
    use crate::sim::geometry::{Point, heading};

    const NEST: f64 = 0.898039275524663;

    fn read(x: f64, y: f64, yaw_deg: f64) -> [f64; 4] {
        let s = Scenario::default_landmarks();
        let a = Arena::new(&s);
        let model = Model::new(s.devices.motor_ground.as_ref().unwrap(), &s, 1);
        let me = Solid {
            centre: Point::new(x, y),
            heading: heading(yaw_deg.to_radians()),
            ..Solid::default()
        };
        let mut out = Reading { values: [9.0; 4] };
        crate::devices::rig::with_view(&s, &a, &me, &Nearby::default(), |v| {
            model.sense(v, &mut (), &mut (), &mut out)
        });
        out.values
    }

    #[test]
    fn white_nest_and_target() {
        assert_eq!(read(0.0, 0.0, 0.0), [1.0; 4]);
        assert_eq!(read(0.0, -3.0, 37.0), [NEST; 4]);
        assert_eq!(read(-3.5, -4.5, 0.0), [0.0; 4]);
    }

    #[test]
    fn straddling_edges() {
        // On the nest's north edge facing +x: the left sensors (1, 2) are outside.
        assert_eq!(read(0.0, -1.0, 0.0), [1.0, 1.0, NEST, NEST]);
        // Facing +y: the front sensors (1, 4) are outside.
        assert_eq!(read(0.0, -1.0, 90.0), [1.0, NEST, NEST, 1.0]);
        // 0.25 m east of a target's centre facing +x: only the back sensors are on it.
        assert_eq!(read(1.25, 4.5, 0.0), [1.0, 0.0, 0.0, 1.0]);
    }
}
