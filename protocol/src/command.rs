//! The command: what one robot's controller decided in one tick.

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;

use crate::frame::RAB_PAYLOAD_BYTES;

/// The most bytes one controller snapshot may hold: the room per buffer of each robot's
/// snapshot area in the run's control block (`crate::control`). A command that claims a longer
/// snapshot is bad input: the world counts it (`malformed_snapshots`) and never restarts the
/// robot from it. 64 KiB holds the chain controller's 132 bytes many times over and a script
/// controller's state of some tens of KiB; each robot's area is twice this (two buffers),
/// mapped lazily, so a run pays in memory only for the pages its controllers write.
pub const SNAPSHOT_BYTES: usize = 64 * 1024;

/// Where a controller's snapshot of one tick is, opaque to the world: the bytes lie in the
/// robot's snapshot area of the control block, in buffer `tick % 2`, written by the agent
/// before it sends the command. The world keeps only this reference of every committed tick
/// (16 bytes per robot), and reads the bytes only when it restarts the robot, checking them
/// against the checksum first: a restarted agent continues exactly where the dead one
/// stopped.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::SnapshotRef"))]
pub struct SnapshotRef {
    /// Bytes in use; 0 means "no snapshot" (a controller with no state, or a run without
    /// restarts). Written by agents: anything above [`SNAPSHOT_BYTES`] is malformed.
    pub len: u32,
    pub _reserved: u32,
    /// The first 8 bytes of the BLAKE3 hash of the snapshot's bytes (`control::checksum`).
    pub checksum: u64,
}

impl SnapshotRef {
    pub const NONE: SnapshotRef = SnapshotRef {
        len: 0,
        _reserved: 0,
        checksum: 0,
    };

    /// Whether the length is within [`SNAPSHOT_BYTES`]: the only check the world makes at
    /// commit time.
    pub fn in_bounds(&self) -> bool {
        self.len as usize <= SNAPSHOT_BYTES
    }
}

/// Timestamps (CLOCK_MONOTONIC, ns) for latency measurement; never read by the simulation.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::CommandTiming"))]
pub struct CommandTiming {
    pub frame_received_ns: u64,
    pub compute_ns: u64,
    pub command_published_ns: u64,
}

/// One robot's actuator settings after its controller step at `tick`.
///
/// Like ARGoS actuators, the settings persist: a controller that skips a tick repeats its last
/// wheel speeds and message.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::Command"))]
pub struct Command {
    pub tick: u64,
    pub robot_id: u32,
    /// Controller state code (see `state_code`), reported for metrics and the digest.
    pub state: u8,
    /// The study's "robots in chain" flag: set once the robot first became a chain end.
    pub in_chain: u8,
    /// The distance scanner's drive: a [`ScannerDrive`] code (see [`Command::scanner`]), with
    /// its value in `scanner_value`.
    pub scanner_drive: u8,
    pub _reserved: u8,
    /// Wheel speeds in cm/s.
    pub left_cm_s: f64,
    pub right_cm_s: f64,
    /// The 10-byte range-and-bearing broadcast.
    pub rab_payload: [u8; RAB_PAYLOAD_BYTES],
    pub _reserved2: [u8; 6],
    /// The locked angle (rad) or the turning speed (rad/s) of `scanner_drive`.
    pub scanner_value: f64,
    /// The controller's snapshot after this step, for a restart (set by the agent runner,
    /// never by the controller; [`SnapshotRef::NONE`] in process).
    pub snapshot: SnapshotRef,
    pub timing: CommandTiming,
}

impl Command {
    /// Wheels stopped, an all-zero message: what a robot does before its first step.
    pub fn idle(robot_id: u32) -> Self {
        Command {
            tick: 0,
            robot_id,
            state: 0,
            in_chain: 0,
            scanner_drive: ScannerDrive::SCENARIO,
            _reserved: 0,
            left_cm_s: 0.0,
            right_cm_s: 0.0,
            rab_payload: [0; RAB_PAYLOAD_BYTES],
            _reserved2: [0; 6],
            scanner_value: 0.0,
            snapshot: SnapshotRef::NONE,
            timing: CommandTiming::default(),
        }
    }

    /// The scanner drive this command asks for; `None` for a code no drive has (a misbehaving
    /// agent's), which the world counts and ignores.
    pub fn scanner(&self) -> Option<ScannerDrive> {
        ScannerDrive::from_code(self.scanner_drive, self.scanner_value)
    }

    pub fn set_scanner(&mut self, drive: ScannerDrive) {
        (self.scanner_drive, self.scanner_value) = drive.code();
    }
}

/// What a robot's controller does with its distance scanner's turret, as ARGoS's foot-bot
/// distance-scanner actuator leaves it after a step (its mode, rotation and speed), applied
/// before the next tick's readings. The study's controllers never drive the scanner: they send
/// `Scenario`, and the turret turns as the scenario's `[scanner]` table says, the same for
/// every robot. A Lua script's `enable`, `disable`, `set_angle` and `set_rpm` send the others.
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

    /// The drive as a code and its value (0 for the drives without one): the form a command,
    /// and a Lua controller's snapshot, store it in.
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
