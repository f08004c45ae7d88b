//! The foot-bot's wheels (ARGoS's `differential_steering` actuator): the two speeds motion moves
//! a robot by. Every robot has them, so no scenario table declares them; the table `[wheels]`
//! holds the actuator's noise alone. Their sensor part is the wheel encoders
//! ([`super::wheel_encoders`]).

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
    scenario_key: Some("wheels"),
    lua: "wheels",
    argos_sensor: None,
    argos_actuator: Some("differential_steering"),
};

pub type Reading = ();

/// Wheel speeds in cm/s, and which call of the controller set them.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, FromBytes, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::wheels::Setting"))]
pub struct Setting {
    pub left_cm_s: f64,
    pub right_cm_s: f64,
    /// Which of the controller's `set_velocity` calls set these speeds: a Lua script counts
    /// its calls from 1 (wrapping from `u32::MAX` to 1), so a command repeating the last
    /// one's number carries speeds set in an earlier step; 0 is a controller whose every
    /// command sets its speeds anew (a Rust controller's). It matters only to the actuator's
    /// noise, which ARGoS draws at each call and keeps until the next.
    pub call: u32,
    #[serde(skip)]
    pub _reserved: u32,
}

impl Setting {
    pub const STOPPED: Setting = Setting {
        left_cm_s: 0.0,
        right_cm_s: 0.0,
        call: 0,
        _reserved: 0,
    };

    /// Speeds set anew by this command.
    pub fn new(left_cm_s: f64, right_cm_s: f64) -> Setting {
        Setting::called(left_cm_s, right_cm_s, 0)
    }

    /// Speeds set by the controller's call number `call` ([`Setting::call`]).
    pub fn called(left_cm_s: f64, right_cm_s: f64, call: u32) -> Setting {
        Setting {
            left_cm_s,
            right_cm_s,
            call,
            _reserved: 0,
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
        Some(Setting::called(left_cm_s, right_cm_s, self.call))
    }
}

pub type Config = ();
