//! The colored-blob omnidirectional camera (ARGoS's `colored_blob_omnidirectional_camera`,
//! implementation `rot_z_only`): a camera on top of the robot looking down at a mirror, which
//! sees the lit LEDs of other robots ([`super::leds`]) and the light entities of its LED
//! medium as blobs, each with its colour, its horizontal distance and its angle. Its scenario
//! table is `[camera]`, its Lua table `robot.colored_blob_omnidirectional_camera` (1-based
//! `{distance, angle, color = {red, green, blue}}`, `enable()`, `disable()`). As ARGoS's, the
//! camera starts disabled, and a disabled camera keeps the blobs it saw last.

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use zerocopy::FromBytes;

use super::{Bounded, Names};
use crate::CommandIssues;
use crate::colour::Rgb;

/// Blobs a reading can carry; more are counted in `overflow` and dropped (ARGoS has no
/// bound: 64 is five robots' worth of lit LEDs all around).
pub const CAPACITY: usize = 64;

pub const NAMES: Names = Names {
    scenario_key: Some("camera"),
    lua: "colored_blob_omnidirectional_camera",
    argos_sensor: Some("colored_blob_omnidirectional_camera"),
    argos_actuator: None,
};

/// One blob: an LED or a light the camera sees.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, FromBytes, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::camera::Blob"))]
pub struct Blob {
    /// Horizontal distance from the camera, cm.
    pub distance_cm: f64,
    /// Angle in the robot's frame, rad, in [-pi, pi].
    pub angle: f64,
    pub colour: Rgb,
    #[serde(skip)]
    pub _reserved: [u8; 5],
}

/// One tick's blobs, in ARGoS's order (the LED medium's grid cells, then the entities'
/// order).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, FromBytes)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::camera::Reading"))]
pub struct Reading {
    pub len: u32,
    /// Blobs seen that did not fit.
    pub overflow: u32,
    pub blobs: [Blob; CAPACITY],
}

impl Reading {
    pub fn blobs(&self) -> &[Blob] {
        &self.blobs[..(self.len as usize).min(CAPACITY)]
    }

    /// Appends a blob, or counts it as overflow when the reading is full.
    pub fn push(&mut self, blob: Blob) {
        let len = self.len as usize;
        if len < CAPACITY {
            self.blobs[len] = blob;
            self.len += 1;
        } else {
            self.overflow += 1;
        }
    }

    pub fn clear(&mut self) {
        self.len = 0;
        self.overflow = 0;
    }

    /// The nearest blob of colour `c`, the first of equals.
    pub fn nearest(&self, c: Rgb) -> Option<&Blob> {
        self.blobs()
            .iter()
            .filter(|b| b.colour == c)
            .fold(None, |best: Option<&Blob>, b| match best {
                Some(x) if x.distance_cm <= b.distance_cm => Some(x),
                _ => Some(b),
            })
    }
}

impl super::Reading for Reading {
    const EMPTY: Self = Reading {
        len: 0,
        overflow: 0,
        blobs: [Blob {
            distance_cm: 0.0,
            angle: 0.0,
            colour: Rgb::BLACK,
            _reserved: [0; 5],
        }; CAPACITY],
    };
}

impl Default for Reading {
    fn default() -> Self {
        <Self as super::Reading>::EMPTY
    }
}

/// Only the blobs seen travel, and more than [`CAPACITY`] are refused.
impl Serialize for Reading {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        (self.overflow, self.blobs()).serialize(s)
    }
}

impl<'de> Deserialize<'de> for Reading {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let (overflow, blobs) = <(u32, Bounded<Blob, CAPACITY>)>::deserialize(d)?;
        Ok(Reading {
            len: blobs.len as u32,
            overflow,
            blobs: blobs.items,
        })
    }
}

/// Whether the camera senses from the next tick on (`enable()` / `disable()`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, FromBytes, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::camera::Setting"))]
pub struct Setting {
    /// 0: disabled; anything else: enabled.
    pub enabled: u32,
    #[serde(skip)]
    pub _reserved: u32,
}

impl Setting {
    pub fn new(enabled: bool) -> Setting {
        Setting {
            enabled: enabled as u32,
            _reserved: 0,
        }
    }

    pub fn is_enabled(&self) -> bool {
        self.enabled != 0
    }
}

impl super::Setting for Setting {
    /// Disabled, as ARGoS's camera starts.
    const IDLE: Self = Setting {
        enabled: 0,
        _reserved: 0,
    };

    /// Any number is a switch.
    fn checked(&self, _issues: &mut CommandIssues) -> Option<Self> {
        Some(Setting::new(self.is_enabled()))
    }
}

pub type Config = ();
