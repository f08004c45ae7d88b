//! ARGoS's generic light sensor (`<light implementation="default"/>`, `CLightDefaultSensor`)
//! on a foot-bot: the 24 sensors of the foot-bot's light ring, each reading the sum over the
//! arena's lights of (intensity / distance)², clamped to [0, 1]. It is another model than the
//! foot-bot's own light sensor ([`super::light`]): its rays start on the body ring, not at the
//! robot's origin, and ARGoS's control interface gives the script plain numbers, so its Lua
//! table `robot.light[1..24]` holds one number per sensor, sensor 1 first. Its scenario table
//! is `[generic_light]`. As both make `robot.light`, a scenario declares one or the other.

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};
use zerocopy::FromBytes;

use super::Names;

/// Sensors on the ring, the foot-bot's light ring.
pub const SENSORS: usize = super::light::SENSORS;

pub const NAMES: Names = Names {
    scenario_key: Some("generic_light"),
    lua: "light",
    argos_sensor: Some("light"),
    argos_actuator: None,
};

/// Every sensor's value in [0, 1], sensor 1 first.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, FromBytes, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::generic_light::Reading"))]
pub struct Reading {
    pub values: [f64; SENSORS],
}

impl super::Reading for Reading {
    /// No light received: what ARGoS's table holds before the first reading.
    const EMPTY: Self = Reading {
        values: [0.0; SENSORS],
    };
}

impl Default for Reading {
    fn default() -> Self {
        <Self as super::Reading>::EMPTY
    }
}

pub type Setting = ();

pub type Config = ();
