//! The foot-bot's infrared proximity sensors (ARGoS's `footbot_proximity`): 24 rays around the
//! body, each reading how close the nearest obstacle is.

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};
use zerocopy::FromBytes;

use super::Names;

/// Sensors around the body.
pub const SENSORS: usize = 24;

pub const NAMES: Names = Names {
    scenario_key: Some("proximity"),
    lua: "proximity",
    argos_sensor: Some("footbot_proximity"),
    argos_actuator: None,
};

/// One sensor's reading, as ARGoS delivers it: value in [0, 1] (0: nothing within range),
/// angle in the robot frame (rad, counter-clockwise, 0 = front).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, FromBytes, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::proximity::Sensor"))]
pub struct Sensor {
    pub value: f64,
    pub angle: f64,
}

/// Every sensor's reading, sensor 1 first.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, FromBytes, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::proximity::Reading"))]
pub struct Reading {
    pub sensors: [Sensor; SENSORS],
}

impl super::Reading for Reading {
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

/// Where the sensors point: what a script's `robot.proximity[i].angle` holds before the first
/// reading.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, FromBytes)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::proximity::Config"))]
pub struct Config {
    /// Sensor i's angle in the robot frame, rad.
    pub angles: [f64; SENSORS],
}

impl Default for Config {
    fn default() -> Self {
        Config {
            angles: [0.0; SENSORS],
        }
    }
}

impl super::Config for Config {}
