//! The foot-bot's wheels (ARGoS's `differential_steering` actuator): the two speeds motion moves
//! a robot by. Every robot has them, so no scenario table declares them. Their sensor part
//! (ARGoS's wheel encoders) would be this module's `Reading`.

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};
use zerocopy::FromBytes;

use super::Names;
use crate::CommandIssues;

/// The wheels cannot go faster than this (cm/s); the reference controller never asks for more
/// than about 19.
pub const MAX_SPEED_CM_S: f64 = 100.0;

pub const NAMES: Names = Names {
    scenario_key: None,
    lua: "wheels",
    argos_sensor: None,
    argos_actuator: Some("differential_steering"),
};

pub type Reading = ();

/// Wheel speeds in cm/s.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, FromBytes, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::wheels::Setting"))]
pub struct Setting {
    pub left_cm_s: f64,
    pub right_cm_s: f64,
}

impl Setting {
    pub const STOPPED: Setting = Setting {
        left_cm_s: 0.0,
        right_cm_s: 0.0,
    };

    pub fn new(left_cm_s: f64, right_cm_s: f64) -> Setting {
        Setting {
            left_cm_s,
            right_cm_s,
        }
    }
}

impl super::Setting for Setting {
    const IDLE: Self = Setting::STOPPED;

    /// A speed that is not finite counts as 0, one above [`MAX_SPEED_CM_S`] is clamped; each
    /// wheel counted on its own.
    fn checked(&self, issues: &mut CommandIssues) -> Option<Self> {
        let mut wheel = |v: f64| {
            if !v.is_finite() {
                issues.non_finite_wheels += 1;
                0.0
            } else if v.abs() > MAX_SPEED_CM_S {
                issues.clamped_wheels += 1;
                v.clamp(-MAX_SPEED_CM_S, MAX_SPEED_CM_S)
            } else {
                v
            }
        };
        let left_cm_s = wheel(self.left_cm_s);
        let right_cm_s = wheel(self.right_cm_s);
        Some(Setting {
            left_cm_s,
            right_cm_s,
        })
    }
}

pub type Config = ();
