//! ARGoS's differential steering sensor: the wheel encoders. They read the speeds the wheels
//! were driven at in this tick's motion (the wheels' setting, checked), so a robot pushing a
//! wall still counts its full speed, as ARGoS's does. Its table `[wheel_encoders]` has ARGoS's
//! noise alone: each velocity gets a Uniform draw in `vel_noise_range` (cm/s), each distance,
//! computed from the noise-free speed, one in `dist_noise_range` (cm), with no clamping.

use serde::{Deserialize, Deserializer, Serialize};

use protocol::devices::wheel_encoders::{Config, Reading, Setting};

use super::noise::{self, Key, Purpose, Source};
use super::{Compare, Device, GoldenPart, Problem, View};
use crate::sim::scenario::Scenario;

/// `[wheel_encoders]`: the noise alone, ARGoS's ranges `[min, max]`; both `[0, 0]` (the
/// default): no noise and no draw.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// cm/s.
    #[serde(default, skip_serializing_if = "noise::is_empty_range")]
    pub vel_noise_range: [f64; 2],
    /// cm.
    #[serde(default, skip_serializing_if = "noise::is_empty_range")]
    pub dist_noise_range: [f64; 2],
}

pub struct Model {
    /// One tick, seconds (ARGoS's simulation clock tick).
    tick_s: f64,
    axis_length_cm: f64,
    vel_noise_range: [f64; 2],
    dist_noise_range: [f64; 2],
    noisy: bool,
    noise: Source,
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

    fn check(spec: &Spec, _s: &Scenario) -> Result<(), Problem> {
        noise::check_range("vel_noise_range", spec.vel_noise_range)?;
        noise::check_range("dist_noise_range", spec.dist_noise_range)
    }

    fn config(_: &Spec, s: &Scenario) -> Config {
        Config {
            axis_length_cm: axis_length_cm(s),
        }
    }

    fn new(spec: &Spec, s: &Scenario, _robots: usize) -> Model {
        Model {
            tick_s: s.dt(),
            axis_length_cm: axis_length_cm(s),
            vel_noise_range: spec.vel_noise_range,
            dist_noise_range: spec.dist_noise_range,
            noisy: noise::spans(spec.vel_noise_range) || noise::spans(spec.dist_noise_range),
            noise: Source::new(Purpose::ENCODERS),
        }
    }

    fn argos_default() -> Option<Spec> {
        Some(Spec::default())
    }

    fn noise(&mut self) -> Option<&mut Source> {
        Some(&mut self.noise)
    }

    const ARGOS_NOISE: &'static [&'static str] = &["vel_noise_range", "dist_noise_range"];

    fn noise_key<'a>(spec: &'a mut Spec, name: &str) -> Option<Key<'a>> {
        Some(Key::Range(match name {
            "vel_noise_range" => &mut spec.vel_noise_range,
            _ => &mut spec.dist_noise_range,
        }))
    }

    fn channels(r: &Reading, out: &mut dyn FnMut(String, f64)) {
        out("wheels.distance_left".into(), r.distance_left_cm);
        out("wheels.distance_right".into(), r.distance_right_cm);
        out("wheels.velocity_left".into(), r.velocity_left_cm_s);
        out("wheels.velocity_right".into(), r.velocity_right_cm_s);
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
        if self.noisy {
            let mut d = self.noise.draws(v.index);
            out.velocity_left_cm_s += d.uniform(self.vel_noise_range);
            out.velocity_right_cm_s += d.uniform(self.vel_noise_range);
            out.distance_left_cm += d.uniform(self.dist_noise_range);
            out.distance_right_cm += d.uniform(self.dist_noise_range);
        }
    }

    fn compare(_: &Spec, g: &Golden, got: &Reading, c: &mut Compare<'_>) {
        let Some(want) = &g.wheels else { return };
        c.count("wheel_encoders", 1);
        let tol = c.tol.distance_cm;
        let pairs = [
            ("distance_left_cm", want.distance_left, got.distance_left_cm),
            (
                "distance_right_cm",
                want.distance_right,
                got.distance_right_cm,
            ),
            (
                "velocity_left_cm_s",
                want.velocity_left,
                got.velocity_left_cm_s,
            ),
            (
                "velocity_right_cm_s",
                want.velocity_right,
                got.velocity_right_cm_s,
            ),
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
        let m = Model::new(&Spec::default(), &s, 1);
        assert_eq!(m.wheel(10.0), (10.0, 1.0));
        assert_eq!(m.wheel(-10.0), (-10.0, -1.0));
        let (v, d) = m.wheel(7.5);
        assert!(
            (v - 7.5).abs() < 1e-12 && (d - 0.75).abs() < 1e-12,
            "{v} {d}"
        );
        assert!((Model::config(&Spec::default(), &s).axis_length_cm - 14.0).abs() < 1e-9);
    }
}
