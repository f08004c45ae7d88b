//! ARGoS's differential steering sensor (`<differential_steering>` in a controller's
//! `<sensors>`, `default` implementation): the wheel encoders. Its scenario table is
//! `[wheel_encoders]` (no keys); its Lua fields join the wheels' table, as ARGoS's do:
//! `robot.wheels.distance_left`, `distance_right` (cm), `velocity_left`, `velocity_right`
//! (cm/s) and `axis_length` (cm).

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};
use zerocopy::FromBytes;

use super::Names;

pub const NAMES: Names = Names {
    scenario_key: Some("wheel_encoders"),
    lua: "wheels",
    argos_sensor: Some("differential_steering"),
    argos_actuator: None,
};

/// What the encoders count in one tick: the speeds the wheels were driven at in this tick's
/// motion (the commanded speeds, not the motion a wall may stop), and the distances those
/// speeds cover in one tick.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, FromBytes, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::wheel_encoders::Reading"))]
pub struct Reading {
    pub distance_left_cm: f64,
    pub distance_right_cm: f64,
    pub velocity_left_cm_s: f64,
    pub velocity_right_cm_s: f64,
    /// The distance between the wheels, cm (ARGoS repeats it in every reading).
    pub axis_length_cm: f64,
}

impl super::Reading for Reading {
    const EMPTY: Self = Reading {
        distance_left_cm: 0.0,
        distance_right_cm: 0.0,
        velocity_left_cm_s: 0.0,
        velocity_right_cm_s: 0.0,
        axis_length_cm: 0.0,
    };
}

pub type Setting = ();

/// What a controller knows before its first reading: ARGoS sets the axis length when the
/// sensor is attached, so a script's `init()` already reads it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, FromBytes)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::wheel_encoders::Config"))]
pub struct Config {
    pub axis_length_cm: f64,
}

impl super::Config for Config {}
