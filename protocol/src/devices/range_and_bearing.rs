//! The range-and-bearing device (ARGoS's `range_and_bearing`, sensor and actuator): every robot
//! broadcasts a message of its data size (10 bytes unless its [`Config`] says fewer), and hears
//! the messages of the robots whose range reaches it, in sight and of its own data size, with
//! the sender's distance and bearing.

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use zerocopy::FromBytes;

use super::{Bounded, Names};
use crate::CommandIssues;

/// Messages a reading can carry; more are counted in `overflow` and dropped.
pub const CAPACITY: usize = 64;
/// Bytes of one message at most: a message travels as this many bytes (in shared memory and
/// across hosts alike), of which the sender's data size are its own ([`Config::data_size`]) and
/// the rest zero. ARGoS's foot-bot sends 10 (`rab_data_size`, its default); a larger data size
/// is refused where a scenario or an ARGoS file says it.
pub const PAYLOAD_BYTES: usize = 10;

pub const NAMES: Names = Names {
    scenario_key: Some("rab"),
    lua: "range_and_bearing",
    argos_sensor: Some("range_and_bearing"),
    argos_actuator: Some("range_and_bearing"),
};

/// One received message.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, FromBytes, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::range_and_bearing::Message"))]
pub struct Message {
    /// Centre-to-centre distance in cm.
    pub range_cm: f64,
    /// Horizontal bearing of the sender in the receiver's frame, in [-pi, pi].
    pub bearing: f64,
    pub data: [u8; PAYLOAD_BYTES],
    #[serde(skip)]
    pub _reserved: [u8; 6],
}

/// One tick's messages, in sender order (the world's robot order), as ARGoS delivers them. A
/// fixed array with a length, so that the reading is one block in shared memory.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, FromBytes)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::range_and_bearing::Reading"))]
pub struct Reading {
    pub len: u32,
    /// Messages that arrived but did not fit.
    pub overflow: u32,
    pub messages: [Message; CAPACITY],
}

impl Reading {
    pub fn messages(&self) -> &[Message] {
        &self.messages[..(self.len as usize).min(CAPACITY)]
    }

    /// Appends a message, or counts it as overflow when the reading is full.
    pub fn push(&mut self, message: Message) {
        let len = self.len as usize;
        if len < CAPACITY {
            self.messages[len] = message;
            self.len += 1;
        } else {
            self.overflow += 1;
        }
    }

    pub fn clear(&mut self) {
        self.len = 0;
        self.overflow = 0;
    }
}

impl super::Reading for Reading {
    const EMPTY: Self = Reading {
        len: 0,
        overflow: 0,
        messages: [Message {
            range_cm: 0.0,
            bearing: 0.0,
            data: [0; PAYLOAD_BYTES],
            _reserved: [0; 6],
        }; CAPACITY],
    };
}

impl Default for Reading {
    fn default() -> Self {
        <Self as super::Reading>::EMPTY
    }
}

/// Only the messages heard travel, and more than [`CAPACITY`] are refused.
impl Serialize for Reading {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        (self.overflow, self.messages()).serialize(s)
    }
}

impl<'de> Deserialize<'de> for Reading {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let (overflow, messages) = <(u32, Bounded<Message, CAPACITY>)>::deserialize(d)?;
        Ok(Reading {
            len: messages.len as u32,
            overflow,
            messages: messages.items,
        })
    }
}

/// The message a robot broadcasts from the next tick on, until it sets another.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, FromBytes, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::range_and_bearing::Setting"))]
pub struct Setting {
    pub payload: [u8; PAYLOAD_BYTES],
    #[serde(skip)]
    pub _reserved: [u8; 6],
}

impl super::Setting for Setting {
    /// An all-zero message.
    const IDLE: Self = Setting {
        payload: [0; PAYLOAD_BYTES],
        _reserved: [0; 6],
    };

    /// Any ten bytes are a message.
    fn checked(&self, _issues: &mut CommandIssues) -> Option<Self> {
        Some(Setting {
            payload: self.payload,
            _reserved: [0; 6],
        })
    }
}

/// What a controller knows of its range and bearing before its first message: the bytes its
/// messages carry (ARGoS's foot-bot attribute `rab_data_size`), which are also those of every
/// message it hears, since ARGoS's medium delivers messages only between robots of one data
/// size. Any bytes are a value: a number above [`PAYLOAD_BYTES`] reads as [`PAYLOAD_BYTES`].
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, FromBytes)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::range_and_bearing::Config"))]
pub struct Config {
    data_size: u32,
    _reserved: u32,
}

impl Config {
    /// Messages of `data_size` bytes (at most [`PAYLOAD_BYTES`]: more reads as that many).
    pub fn new(data_size: usize) -> Config {
        Config {
            data_size: data_size.min(PAYLOAD_BYTES) as u32,
            _reserved: 0,
        }
    }

    /// The bytes a message carries, at most [`PAYLOAD_BYTES`].
    pub fn data_size(&self) -> usize {
        (self.data_size as usize).min(PAYLOAD_BYTES)
    }
}

/// ARGoS's foot-bot's: [`PAYLOAD_BYTES`].
impl Default for Config {
    fn default() -> Self {
        Config::new(PAYLOAD_BYTES)
    }
}

impl super::Config for Config {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn any_bytes_are_a_data_size_of_at_most_the_payload() {
        assert_eq!(Config::default().data_size(), PAYLOAD_BYTES);
        assert_eq!(Config::new(4).data_size(), 4);
        assert_eq!(Config::new(0).data_size(), 0);
        assert_eq!(Config::new(99).data_size(), PAYLOAD_BYTES);
        let c = Config::read_from_bytes(&[0xff; 8]).unwrap();
        assert_eq!(c.data_size(), PAYLOAD_BYTES);
    }
}
