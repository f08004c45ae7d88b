//! A test device, never shipped (cargo feature `test-devices`): a compass that reads the
//! robot's heading. It is the proof that a device is its modules and one line in the list
//! (`docs/architecture.md`): its scenario table is `[compass]`, its Lua table
//! `robot.compass` with `value`, its ARGoS-like XML sensor `compass`.

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};
use zerocopy::FromBytes;

use super::Names;

pub const NAMES: Names = Names {
    scenario_key: Some("compass"),
    lua: "compass",
    argos_sensor: Some("compass"),
    argos_actuator: None,
};

/// The robot's heading, rad counter-clockwise from the arena's x axis, in [-pi, pi].
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, FromBytes, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::compass::Reading"))]
pub struct Reading {
    pub value: f64,
}

impl super::Reading for Reading {
    const EMPTY: Self = Reading { value: 0.0 };
}

pub type Setting = ();

pub type Config = ();
