//! The foot-bot's distance scanner (ARGoS's `footbot_distance_scanner`, sensor and actuator): a
//! turret with two short-range and two long-range sensors, turning or locked, read as two
//! lists of (angle, distance) sorted by angle.

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use zerocopy::FromBytes;

use super::{Bounded, Names};
use crate::CommandIssues;

/// Readings per range class (short or long) per tick: 2 rays x 6 sub-steps when rotating.
pub const CAPACITY: usize = 12;

pub const NAMES: Names = Names {
    scenario_key: Some("scanner"),
    lua: "distance_scanner",
    argos_sensor: Some("footbot_distance_scanner"),
    argos_actuator: Some("footbot_distance_scanner"),
};

/// One reading: distance in cm from the body surface, -1 (long range, too close) or -2 (no
/// hit); angle in the robot frame in [-pi, pi].
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, FromBytes, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::distance_scanner::Ray"))]
pub struct Ray {
    pub angle: f64,
    pub distance_cm: f64,
}

/// One tick's readings: the short-range and the long-range list, each sorted by ascending
/// angle as ARGoS delivers them. Fixed arrays with a length, so that the reading is one block
/// in shared memory; entries past the length are never read.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, FromBytes)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::distance_scanner::Reading"))]
pub struct Reading {
    pub short_len: u32,
    pub long_len: u32,
    pub short: [Ray; CAPACITY],
    pub long: [Ray; CAPACITY],
}

impl Reading {
    pub fn short(&self) -> &[Ray] {
        &self.short[..(self.short_len as usize).min(CAPACITY)]
    }

    pub fn long(&self) -> &[Ray] {
        &self.long[..(self.long_len as usize).min(CAPACITY)]
    }
}

impl super::Reading for Reading {
    const EMPTY: Self = Reading {
        short_len: 0,
        long_len: 0,
        short: [Ray {
            angle: 0.0,
            distance_cm: 0.0,
        }; CAPACITY],
        long: [Ray {
            angle: 0.0,
            distance_cm: 0.0,
        }; CAPACITY],
    };
}

impl Default for Reading {
    fn default() -> Self {
        <Self as super::Reading>::EMPTY
    }
}

/// Only the lists' entries travel (a scanner with two readings sends two), and a list
/// longer than [`CAPACITY`] is refused.
impl Serialize for Reading {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        (self.short(), self.long()).serialize(s)
    }
}

impl<'de> Deserialize<'de> for Reading {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let (short, long) = <(Bounded<Ray, CAPACITY>, Bounded<Ray, CAPACITY>)>::deserialize(d)?;
        Ok(Reading {
            short_len: short.len as u32,
            long_len: long.len as u32,
            short: short.items,
            long: long.items,
        })
    }
}

/// What a robot's controller does with the turret, as ARGoS's foot-bot distance-scanner
/// actuator leaves it after a step (its mode, rotation and speed), applied before the next
/// tick's readings. The study's controllers never drive the scanner: they send `Scenario`,
/// and the turret turns as the scenario's `[scanner]` table says, the same for every robot.
/// A Lua script's `enable`, `disable`, `set_angle` and `set_rpm` send the others.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ScannerDrive {
    /// As the scenario's `[scanner]` table says.
    Scenario,
    /// Switched off: no readings (ARGoS's `MODE_OFF`).
    Off,
    /// Locked at this angle, rad, from the robot's heading (`MODE_POSITION_CONTROL`).
    Angle(f64),
    /// Turning at this speed, rad/s (`MODE_SPEED_CONTROL`; `set_rpm(n)` is n * pi / 30).
    Turning(f64),
}

impl ScannerDrive {
    /// ARGoS's `RPM_TO_RADIANS_PER_SEC`: `set_rpm(n)` turns at n times this, rad/s.
    pub const RPM_TO_RAD_PER_S: f64 = std::f64::consts::PI / 30.0;

    /// What ARGoS's `set_rpm(n)` asks for.
    pub fn rpm(n: f64) -> ScannerDrive {
        ScannerDrive::Turning(n * Self::RPM_TO_RAD_PER_S)
    }

    pub const SCENARIO: u8 = 0;
    pub const OFF: u8 = 1;
    pub const ANGLE: u8 = 2;
    pub const TURNING: u8 = 3;

    /// The drive as a code and its value (0 for the drives without one): the form a
    /// [`Setting`], and a Lua controller's snapshot, store it in.
    pub fn code(self) -> (u8, f64) {
        match self {
            ScannerDrive::Scenario => (Self::SCENARIO, 0.0),
            ScannerDrive::Off => (Self::OFF, 0.0),
            ScannerDrive::Angle(a) => (Self::ANGLE, a),
            ScannerDrive::Turning(w) => (Self::TURNING, w),
        }
    }

    /// The drive of `code`, `None` for a code no drive has.
    pub fn from_code(code: u8, value: f64) -> Option<ScannerDrive> {
        Some(match code {
            Self::SCENARIO => ScannerDrive::Scenario,
            Self::OFF => ScannerDrive::Off,
            Self::ANGLE => ScannerDrive::Angle(value),
            Self::TURNING => ScannerDrive::Turning(value),
            _ => return None,
        })
    }
}

/// The drive a command carries: a [`ScannerDrive`] code and its value.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, FromBytes, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::distance_scanner::Setting"))]
pub struct Setting {
    pub drive: u8,
    #[serde(skip)]
    pub _reserved: [u8; 7],
    /// The locked angle (rad) or the turning speed (rad/s).
    pub value: f64,
}

impl Setting {
    pub fn new(drive: ScannerDrive) -> Setting {
        let (drive, value) = drive.code();
        Setting {
            drive,
            _reserved: [0; 7],
            value,
        }
    }

    /// The drive asked for; `None` for a code no drive has, or an angle or speed that is not
    /// finite (a misbehaving agent's), which the world counts and ignores.
    pub fn drive(&self) -> Option<ScannerDrive> {
        match ScannerDrive::from_code(self.drive, self.value)? {
            ScannerDrive::Angle(v) | ScannerDrive::Turning(v) if !v.is_finite() => None,
            d => Some(d),
        }
    }
}

impl super::Setting for Setting {
    const IDLE: Self = Setting {
        drive: ScannerDrive::SCENARIO,
        _reserved: [0; 7],
        value: 0.0,
    };

    /// A drive with an unknown code or a value that is not finite is ignored: the scanner
    /// keeps its drive.
    fn checked(&self, issues: &mut CommandIssues) -> Option<Self> {
        if self.drive().is_none() {
            issues.bad_scanner += 1;
            return None;
        }
        Some(*self)
    }
}

impl Default for Setting {
    fn default() -> Self {
        <Self as super::Setting>::IDLE
    }
}

pub type Config = ();
