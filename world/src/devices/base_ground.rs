//! The foot-bot's eight base ground sensors (`footbot_base_ground`, `rot_z_only`): the floor
//! under each of ARGoS's fixed points of the robot frame, black (0) below half grey, white (1)
//! from half grey on, as `CFootBotBaseGroundRotZOnlySensor::Update` thresholds it. The floor is
//! the arena's (`Arena::grey_at`), the same the motor ground sensors read.
//!
//! Its table `[base_ground]` has one key, ARGoS's `noise_level` l: every grey level gets
//! Uniform[-l, l] before the threshold, as ARGoS draws it. A scenario without the table has no
//! model and pays nothing; without noise, nothing is drawn.

use serde::{Deserialize, Deserializer, Serialize};

use protocol::devices::base_ground::{Config, OFFSETS, Reading, SENSORS, Setting};

use super::motor_ground::{GoldenSensor, compare_ring, floor_under};
use super::noise::{self, Purpose, Source};
use super::{Compare, Device, GoldenPart, Problem, View};
use crate::sim::geometry::Vector;
use crate::sim::scenario::Scenario;

/// `[base_ground]`: the noise alone.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// ARGoS's `noise_level` l: each grey level gets Uniform[-l, l] before it is thresholded.
    /// 0 (the default): no noise and no draw.
    #[serde(default, skip_serializing_if = "noise::is_zero")]
    pub noise_level: f64,
}

pub struct Model {
    offsets: [Vector; SENSORS],
    noise_level: f64,
    noise: Source,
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

    const READS_FLOOR: bool = true;

    const ARGOS_IMPLEMENTATIONS: &'static [&'static str] = &["rot_z_only"];

    fn check(spec: &Spec, _s: &Scenario) -> Result<(), Problem> {
        noise::check_level("noise_level", spec.noise_level)
    }

    fn config(_: &Spec, _s: &Scenario) -> Config {}

    fn new(spec: &Spec, _s: &Scenario, _robots: usize) -> Model {
        Model {
            offsets: OFFSETS.map(Vector::from),
            noise_level: spec.noise_level,
            noise: Source::new(Purpose::BASE_GROUND),
        }
    }

    fn argos_default() -> Option<Spec> {
        Some(Spec::default())
    }

    noise::level_noise!();

    fn channels(r: &Reading, out: &mut dyn FnMut(String, f64)) {
        for (k, v) in r.values.iter().enumerate() {
            out(format!("base_ground[{}].value", k + 1), *v);
        }
    }

    /// The thresholded grey level under each sensor, the noise drawn before the threshold
    /// (clamping the noisy level to [0, 1] first, as the draws' helper does, changes no side
    /// of one half).
    #[inline]
    fn sense(&self, v: &View<'_>, _: &mut (), _: &mut (), out: &mut Reading) {
        floor_under(v, &self.offsets, &mut out.values);
        self.noise
            .unit_readings(v.index, self.noise_level, &mut out.values);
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

    /// `noise_ground`: on grey 128 (0.502) a level of 0.05 reads white a little more often
    /// than black, on grey 127 black a little more often; on white it always reads white.
    #[test]
    fn the_noise_is_drawn_before_the_threshold() {
        let mut source = Source::new(Purpose::BASE_GROUND);
        source.seed(noise::Streams::new(16071));
        let mut share_white = |grey: f64| {
            let mut white = 0;
            for tick in 1..=4000 {
                source.begin(tick);
                let mut values = [grey; SENSORS];
                source.unit_readings(0, 0.05, &mut values);
                white += values.iter().filter(|v| black_or_white(**v) == 1.0).count();
            }
            white as f64 / (4000 * SENSORS) as f64
        };
        // P(white) = (0.05 + grey - 0.5) / 0.1.
        let above = share_white(128.0 / 255.0);
        assert!((above - 0.5196).abs() < 0.01, "{above}");
        let below = share_white(127.0 / 255.0);
        assert!((below - 0.4804).abs() < 0.01, "{below}");
        assert_eq!(share_white(1.0), 1.0);
    }

    #[test]
    fn a_negative_level_is_refused_by_name() {
        let s = Scenario::default_landmarks();
        let bad = Spec { noise_level: -0.1 };
        assert_eq!(Model::check(&bad, &s).unwrap_err().0, "noise_level");
        assert!(Model::check(&Spec::default(), &s).is_ok());
    }

    #[test]
    fn half_grey_is_white() {
        assert_eq!(black_or_white(0.0), 0.0);
        assert_eq!(black_or_white(0.499_999_999), 0.0);
        assert_eq!(black_or_white(0.5), 1.0);
        assert_eq!(black_or_white(1.0), 1.0);
    }
}
