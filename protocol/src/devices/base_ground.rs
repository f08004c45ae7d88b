//! The foot-bot's eight base ground sensors (ARGoS's `footbot_base_ground`, implementation
//! `rot_z_only`): on a ring under the base, each reading the floor black (0) or white (1), the
//! grey level under it thresholded at one half. Their places are the foot-bot's own, fixed as
//! ARGoS fixes them, so the scenario table `[base_ground]` has no keys; the Lua table is
//! `robot.base_ground[1..8]` with `offset` (cm, robot frame) and `value`.

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};
use zerocopy::FromBytes;

use super::Names;

/// Sensors on the ring, counter-clockwise from the front.
pub const SENSORS: usize = 8;

pub const NAMES: Names = Names {
    scenario_key: Some("base_ground"),
    lua: "base_ground",
    argos_sensor: Some("footbot_base_ground"),
    argos_actuator: None,
};

/// Sensor i's position in the robot frame (x forward, y to the left), metres, as
/// `CFootBotEntity` adds them (`AddSensor(CVector2(0.08, 0.0), TYPE_BLACK_WHITE, ...)`).
pub const OFFSETS: [[f64; 2]; SENSORS] = [
    [0.08, 0.0],
    [0.042, 0.065],
    [0.0, 0.08],
    [-0.042, 0.065],
    [-0.08, 0.0],
    [-0.042, -0.065],
    [0.0, -0.08],
    [0.042, -0.065],
];

/// Every sensor's value, 0 (black) or 1 (white), sensor 1 first.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, FromBytes, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::base_ground::Reading"))]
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

pub type Config = ();
