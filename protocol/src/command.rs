//! The command: what one robot's controller decided in one tick.

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;

use crate::frame::RAB_PAYLOAD_BYTES;

/// Room for a controller's whole state, generator included.
pub const SNAPSHOT_BYTES: usize = 192;

/// A controller's complete state, opaque to the world: it is stored with every committed tick
/// so that a restarted agent can continue exactly where the dead one stopped.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::ControllerSnapshot"))]
pub struct ControllerSnapshot {
    /// Bytes in use; 0 means "no snapshot".
    pub len: u32,
    /// Layout version of the controller that wrote it.
    pub format: u32,
    pub bytes: [u8; SNAPSHOT_BYTES],
}

impl ControllerSnapshot {
    pub const EMPTY: ControllerSnapshot = ControllerSnapshot {
        len: 0,
        format: 0,
        bytes: [0; SNAPSHOT_BYTES],
    };

    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes[..(self.len as usize).min(SNAPSHOT_BYTES)]
    }
}

impl Default for ControllerSnapshot {
    fn default() -> Self {
        Self::EMPTY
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
    pub _reserved: [u8; 2],
    /// Wheel speeds in cm/s.
    pub left_cm_s: f64,
    pub right_cm_s: f64,
    /// The 10-byte range-and-bearing broadcast.
    pub rab_payload: [u8; RAB_PAYLOAD_BYTES],
    pub _reserved2: [u8; 6],
    pub snapshot: ControllerSnapshot,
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
            _reserved: [0; 2],
            left_cm_s: 0.0,
            right_cm_s: 0.0,
            rab_payload: [0; RAB_PAYLOAD_BYTES],
            _reserved2: [0; 6],
            snapshot: ControllerSnapshot::EMPTY,
            timing: CommandTiming::default(),
        }
    }
}
