//! The foot-bot's LEDs (ARGoS's `leds` actuator): 12 on a ring around the body and the
//! beacon on top, each set to a colour by the controller (`robot.leds.set_single_color(i,
//! c)`, `set_all_colors(c)`). Its scenario table is `[leds]`; a scenario that declares it
//! carries the colours to the world, where the LED medium shows them to the cameras
//! ([`super::camera`]). Without the table the colours stay in the controller.

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use zerocopy::FromBytes;

use super::Names;
use crate::CommandIssues;
use crate::colour::Rgb;

/// LEDs on a foot-bot: 1..12 on the ring, 13 the beacon.
pub const LEDS: usize = 13;

/// The ring's LEDs (the beacon is the last).
pub const RING: usize = 12;

pub const NAMES: Names = Names {
    scenario_key: Some("leds"),
    lua: "leds",
    argos_sensor: None,
    argos_actuator: Some("leds"),
};

/// Every LED's colour, LED 1 first, from the next tick on until the controller sets another;
/// black is off.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, FromBytes)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::leds::Setting"))]
pub struct Setting {
    pub colours: [Rgb; LEDS],
    pub _reserved: u8,
}

impl Setting {
    /// Every LED in colour `c`.
    pub fn all(c: Rgb) -> Setting {
        Setting {
            colours: [c; LEDS],
            _reserved: 0,
        }
    }

    /// Whether some LED is lit.
    #[inline]
    pub fn lit(&self) -> bool {
        self.colours.iter().any(|c| *c != Rgb::BLACK)
    }
}

impl super::Setting for Setting {
    /// Every LED off, as ARGoS's LEDs start.
    const IDLE: Self = Setting {
        colours: [Rgb::BLACK; LEDS],
        _reserved: 0,
    };

    /// Any three bytes are a colour.
    fn checked(&self, _issues: &mut CommandIssues) -> Option<Self> {
        Some(Setting {
            colours: self.colours,
            _reserved: 0,
        })
    }
}

/// LEDs all off travel as one byte: a robot that never lights them sends nothing else.
impl Serialize for Setting {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.lit().then_some(self.colours).serialize(s)
    }
}

impl<'de> Deserialize<'de> for Setting {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let colours = Option::<[Rgb; LEDS]>::deserialize(d)?;
        Ok(Setting {
            colours: colours.unwrap_or([Rgb::BLACK; LEDS]),
            _reserved: 0,
        })
    }
}

pub type Reading = ();

pub type Config = ();
