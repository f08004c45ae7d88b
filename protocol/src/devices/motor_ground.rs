//! The foot-bot's four motor ground sensors (ARGoS's `footbot_motor_ground`): the floor's grey
//! level under fixed points of the robot frame.

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};
use zerocopy::FromBytes;

use super::Names;

/// Sensors under the body: front-left, back-left, back-right, front-right.
pub const SENSORS: usize = 4;

pub const NAMES: Names = Names {
    scenario_key: Some("ground"),
    lua: "motor_ground",
    argos_sensor: Some("footbot_motor_ground"),
    argos_actuator: None,
};

/// Every sensor's grey level, 0 (black) to 1 (white), sensor 1 first.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, FromBytes, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::motor_ground::Reading"))]
pub struct Reading {
    pub values: [f64; SENSORS],
}

impl super::Reading for Reading {
    /// White floor.
    const EMPTY: Self = Reading {
        values: [1.0; SENSORS],
    };
}

impl Default for Reading {
    fn default() -> Self {
        <Self as super::Reading>::EMPTY
    }
}

pub type Setting = ();

/// Where the sensors sit: what a script's `robot.motor_ground[i].offset` holds.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, FromBytes)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::motor_ground::Config"))]
pub struct Config {
    /// Sensor i's position in the robot frame (x forward, y to the left), metres.
    pub offsets: [[f64; 2]; SENSORS],
}

impl super::Config for Config {}
