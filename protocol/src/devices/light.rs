//! The foot-bot's light sensor (ARGoS's `footbot_light`, implementation `rot_z_only`, the only
//! one ARGoS has): 24 sensors around the body, each reading how much of the arena's lights it
//! receives. Its scenario table is `[light]` (no keys), its Lua table `robot.light[1..24]`
//! with `angle` (rad, robot frame) and `value` (0..1), its ARGoS XML sensor
//! `<footbot_light implementation="rot_z_only"/>`. The lights themselves are arena entities
//! (`[[arena.lights]]`).

use super::Names;
pub use super::proximity::Sensor;

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};
use zerocopy::FromBytes;

/// Sensors around the body.
pub const SENSORS: usize = 24;

pub const NAMES: Names = Names {
    scenario_key: Some("light"),
    lua: "light",
    argos_sensor: Some("footbot_light"),
    argos_actuator: None,
};

/// The angle between two sensors, rad: `CRadians(ARGOS_PI / 12.0f)`, as the control
/// interface and the simulated sensor both spell it.
pub const SPACING: f64 = std::f64::consts::PI / 12.0;

/// Sensor `i`'s angle in the robot frame (`i` from 0): half a spacing, then one spacing per
/// sensor counter-clockwise, signed-normalised, as `CCI_FootBotLightSensor`'s constructor
/// computes it (so sensors 13..24 have negative angles).
pub fn angle(i: usize) -> f64 {
    crate::angle::signed_normalize(SPACING * 0.5 + i as f64 * SPACING)
}

/// Every sensor's reading, sensor 1 first: `value` in [0, 1], `angle` where the sensor
/// points.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, FromBytes, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::light::Reading"))]
pub struct Reading {
    pub sensors: [Sensor; SENSORS],
}

impl Reading {
    /// Nothing received: every sensor at 0, at its own angle (what ARGoS's table holds before
    /// the first reading, and what a robot reads in an arena without lights).
    pub fn dark() -> Reading {
        Reading {
            sensors: std::array::from_fn(|i| Sensor {
                value: 0.0,
                angle: angle(i),
            }),
        }
    }

    /// The sensor that receives the most light, the first of equals; `None` when every
    /// sensor reads 0: what a controller steering towards a light wants of the ring.
    pub fn strongest(&self) -> Option<&Sensor> {
        self.sensors
            .iter()
            .fold(None, |best: Option<&Sensor>, s| match best {
                Some(b) if b.value >= s.value => Some(b),
                _ if s.value > 0.0 => Some(s),
                _ => best,
            })
    }
}

impl super::Reading for Reading {
    /// All zeros, as any frame before the first tick; a device the scenario declares reads
    /// [`Reading::dark`] from its first tick on.
    const EMPTY: Self = Reading {
        sensors: [Sensor {
            value: 0.0,
            angle: 0.0,
        }; SENSORS],
    };
}

impl Default for Reading {
    fn default() -> Self {
        <Self as super::Reading>::EMPTY
    }
}

pub type Setting = ();

pub type Config = ();

#[cfg(test)]
mod tests {
    use super::*;

    /// `light.json`'s angles: sensor 1 at pi/24, sensor 12 just below pi, 13 just above -pi.
    #[test]
    fn angles_are_argos_s() {
        assert_eq!(angle(0), 0.1308996938995747);
        assert_eq!(angle(11), 3.010692959690218);
        assert_eq!(angle(12), -3.0106929596902186);
        assert_eq!(angle(23), -0.13089969389957545);
    }

    #[test]
    fn the_strongest_sensor_is_the_first_of_the_brightest() {
        let mut r = Reading::dark();
        assert!(r.strongest().is_none());
        r.sensors[3].value = 0.5;
        r.sensors[7].value = 0.5;
        r.sensors[1].value = 0.2;
        assert_eq!(r.strongest().map(|s| s.angle), Some(angle(3)));
    }
}
