//! The foot-bot's eight base ground sensors (`footbot_base_ground`, `rot_z_only`): the floor
//! under each of ARGoS's fixed points of the robot frame, black (0) below half grey, white (1)
//! from half grey on, as `CFootBotBaseGroundRotZOnlySensor::Update` thresholds it. The floor is
//! the arena's (`Arena::grey_at`), the same the motor ground sensors read.
//!
//! Its table `[base_ground]` has no keys (ARGoS's `noise_level` is not simulated: the importer
//! names it). A scenario without the table has no model and pays nothing.

use serde::{Deserialize, Deserializer, Serialize};

use protocol::devices::base_ground::{Config, OFFSETS, Reading, SENSORS, Setting};

use super::motor_ground::{GoldenSensor, compare_ring, floor_under};
use super::{Compare, Device, GoldenPart, Problem, View};
use crate::sim::geometry::Vector;
use crate::sim::scenario::Scenario;

/// `[base_ground]`: nothing to set.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {}

pub struct Model {
    offsets: [Vector; SENSORS],
}

/// ARGoS's threshold: a grey level below one half reads black.
#[inline]
pub fn black_or_white(grey: f64) -> f64 {
    if grey < 0.5 { 0.0 } else { 1.0 }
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

    const ARGOS_IMPLEMENTATIONS: &'static [&'static str] = &["rot_z_only"];

    fn check(_: &Spec, _s: &Scenario) -> Result<(), Problem> {
        Ok(())
    }

    fn config(_: &Spec, _s: &Scenario) -> Config {}

    fn new(_: &Spec, _s: &Scenario, _robots: usize) -> Model {
        Model {
            offsets: OFFSETS.map(Vector::from),
        }
    }

    fn argos_default() -> Option<Spec> {
        Some(Spec {})
    }

    /// The thresholded grey level under each sensor.
    #[inline]
    fn sense(&self, v: &View<'_>, _: &mut (), _: &mut (), out: &mut Reading) {
        floor_under(v, &self.offsets, &mut out.values);
        for value in &mut out.values {
            *value = black_or_white(*value);
        }
    }

    fn compare(_: &Spec, golden: &Golden, got: &Reading, c: &mut Compare<'_>) {
        if let Some(want) = &golden.base_ground {
            compare_ring("base_ground", want, &OFFSETS, &got.values, c);
        }
    }
}

/// A golden frame's `base_ground` (the study's files have it too, and their layout reads it
/// as its own key and compares nothing: the study declares no base ground sensors).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Golden {
    pub base_ground: Option<Vec<GoldenSensor>>,
}

impl GoldenPart for Golden {
    const KEYS: &'static [&'static str] = &["base_ground"];
    const SENSORS: &'static [&'static str] = &["base_ground"];
    /// `ground_image.json` has cases ARGoS itself stopped, so the tests replay it on its own.
    const FILES: &'static [&'static str] = &[];

    fn read<'de, D: Deserializer<'de>>(&mut self, _k: usize, d: D) -> Result<(), D::Error> {
        self.base_ground = Some(Vec::deserialize(d)?);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_grey_is_white() {
        assert_eq!(black_or_white(0.0), 0.0);
        assert_eq!(black_or_white(0.499_999_999), 0.0);
        assert_eq!(black_or_white(0.5), 1.0);
        assert_eq!(black_or_white(1.0), 1.0);
    }
}
