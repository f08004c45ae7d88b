//! ARGoS's differential steering sensor: the wheel encoders. They read the speeds the wheels
//! were driven at in this tick's motion (the wheels' setting, checked), so a robot pushing a
//! wall still counts its full speed, as ARGoS's does. Its table `[wheel_encoders]` has no keys
//! (ARGoS's noise attributes are not simulated: the importer names them).

use serde::{Deserialize, Deserializer, Serialize};

use protocol::devices::wheel_encoders::{Config, Reading, Setting};

use super::{Compare, Device, GoldenPart, Problem, View};
use crate::sim::scenario::Scenario;

/// `[wheel_encoders]`: nothing to set.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {}

pub struct Model {
    /// One tick, seconds (ARGoS's simulation clock tick).
    tick_s: f64,
    axis_length_cm: f64,
}

/// The distance between the wheels, cm.
fn axis_length_cm(s: &Scenario) -> f64 {
    s.robots.wheel_base * 100.0
}

impl Model {
    /// A wheel's reading of its speed (cm/s) as ARGoS computes it: the actuator keeps m/s
    /// (`cm/s * 0.01`), the sensor gives cm/s back (`* 100`), and the distance is that speed
    /// for one tick.
    fn wheel(&self, cm_s: f64) -> (f64, f64) {
        let velocity = cm_s * 0.01 * 100.0;
        (velocity, velocity * self.tick_s)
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

    fn check(_: &Spec, _s: &Scenario) -> Result<(), Problem> {
        Ok(())
    }

    fn config(_: &Spec, s: &Scenario) -> Config {
        Config {
            axis_length_cm: axis_length_cm(s),
        }
    }

    fn new(_: &Spec, s: &Scenario, _robots: usize) -> Model {
        Model {
            tick_s: s.dt(),
            axis_length_cm: axis_length_cm(s),
        }
    }

    fn argos_default() -> Option<Spec> {
        Some(Spec {})
    }

    fn sense(&self, v: &View<'_>, _: &mut (), _: &mut (), out: &mut Reading) {
        let (l, r) = v.scene.drive.get(v.index).copied().unwrap_or((0.0, 0.0));
        let (velocity_left_cm_s, distance_left_cm) = self.wheel(l);
        let (velocity_right_cm_s, distance_right_cm) = self.wheel(r);
        *out = Reading {
            distance_left_cm,
            distance_right_cm,
            velocity_left_cm_s,
            velocity_right_cm_s,
            axis_length_cm: self.axis_length_cm,
        };
    }

    fn compare(_: &Spec, g: &Golden, got: &Reading, c: &mut Compare<'_>) {
        let Some(want) = &g.wheels else { return };
        c.count("wheel_encoders", 1);
        let tol = c.tol.distance_cm;
        let pairs = [
            ("distance_left_cm", want.distance_left, got.distance_left_cm),
            ("distance_right_cm", want.distance_right, got.distance_right_cm),
            ("velocity_left_cm_s", want.velocity_left, got.velocity_left_cm_s),
            ("velocity_right_cm_s", want.velocity_right, got.velocity_right_cm_s),
            ("axis_length_cm", want.axis_length, got.axis_length_cm),
        ];
        let problems = pairs
            .into_iter()
            .filter_map(|(q, w, h)| c.check("wheel_encoders", q, w, h, tol))
            .collect();
        c.outside_if("wheel_encoders", None, problems);
    }
}

/// ARGoS's reading in a golden frame (`wheels`), as its Lua script read `robot.wheels`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoldenWheels {
    pub distance_left: f64,
    pub distance_right: f64,
    pub velocity_left: f64,
    pub velocity_right: f64,
    pub axis_length: f64,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Golden {
    pub wheels: Option<GoldenWheels>,
}

impl GoldenPart for Golden {
    const KEYS: &'static [&'static str] = &["wheels"];
    const SENSORS: &'static [&'static str] = &["wheel_encoders"];

    fn read<'de, D: Deserializer<'de>>(&mut self, _k: usize, d: D) -> Result<(), D::Error> {
        self.wheels = Some(GoldenWheels::deserialize(d)?);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `wheels.json`: 10 cm/s reads 10 cm/s and 1 cm per tick at 10 ticks/s; the axis is the
    /// robot's wheel base.
    #[test]
    fn the_encoders_read_the_commanded_speed_for_one_tick() {
        let s = Scenario::default_landmarks();
        let m = Model::new(&Spec {}, &s, 1);
        assert_eq!(m.wheel(10.0), (10.0, 1.0));
        assert_eq!(m.wheel(-10.0), (-10.0, -1.0));
        let (v, d) = m.wheel(7.5);
        assert!((v - 7.5).abs() < 1e-12 && (d - 0.75).abs() < 1e-12, "{v} {d}");
        assert!((Model::config(&Spec {}, &s).axis_length_cm - 14.0).abs() < 1e-9);
    }
}
