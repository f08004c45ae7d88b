//! The command: what one robot's controller decided in one tick.

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};
use zerocopy::FromBytes;

use crate::devices;
use crate::report::Report;

/// The most bytes one controller snapshot may hold: the room per buffer of each robot's
/// snapshot area in the run's control block (`crate::ipc::control`). A command that claims a longer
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
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, FromBytes, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::SnapshotRef"))]
pub struct SnapshotRef {
    /// Bytes in use; 0 means "no snapshot" (a controller with no state, or a run without
    /// restarts). Written by agents: anything above [`SNAPSHOT_BYTES`] is malformed.
    pub len: u32,
    #[serde(skip)]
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
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, FromBytes, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::CommandTiming"))]
pub struct CommandTiming {
    pub frame_received_ns: u64,
    pub compute_ns: u64,
    pub command_published_ns: u64,
}

macro_rules! command {
    ($($(#[$m:meta])* $name:ident,)*) => {
        /// One robot's actuator settings after its controller step at `tick`: one setting per
        /// device, in the devices' list order ([`crate::for_each_device`]).
        ///
        /// Like ARGoS actuators, the settings persist: a controller that skips a tick repeats
        /// its last wheel speeds and message.
        ///
        /// Its serde form (the host wire's) is every device's setting's own, so that a device
        /// crosses hosts with no codec of its own.
        #[repr(C)]
        #[derive(Clone, Copy, Debug, PartialEq, FromBytes, Serialize, Deserialize)]
        #[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
        #[cfg_attr(feature = "ipc", type_name("chainsim::Command"))]
        pub struct Command {
            pub tick: u64,
            pub robot_id: u32,
            #[serde(skip)]
            pub _reserved: u32,
            /// The variables the experiment reads of the controller, in the slots it named
            /// ([`crate::ControllerParams::report`]): set by the runner after each step.
            #[serde(with = "report_values")]
            pub report: Report,
            $($(#[$m])* pub $name: devices::$name::Setting,)*
            /// The controller's snapshot after this step, for a restart (set by the agent
            /// runner, never by the controller; [`SnapshotRef::NONE`] in process).
            pub snapshot: SnapshotRef,
            pub timing: CommandTiming,
        }

        impl Command {
            /// Every setting idle (wheels stopped, an all-zero message, the scanner as the
            /// scenario says): what a robot does before its first step.
            pub fn idle(robot_id: u32) -> Self {
                Command {
                    tick: 0,
                    robot_id,
                    _reserved: 0,
                    report: Report::NONE,
                    $($(#[$m])* $name: <devices::$name::Setting as devices::Setting>::IDLE,)*
                    snapshot: SnapshotRef::NONE,
                    timing: CommandTiming::default(),
                }
            }

            /// Every flaw the world counts in this command as robot `robot`'s answer to the
            /// frame of `tick` ([`Command::check_head`], then every device's setting), for a
            /// log of bad commands: the world itself applies through the same checks.
            pub fn issues(&self, tick: u64, robot: u32) -> CommandIssues {
                let mut issues = CommandIssues::default();
                if self.check_head(tick, robot, &mut issues) {
                    $($(#[$m])* let _ = devices::Setting::checked(&self.$name, &mut issues);)*
                }
                issues
            }
        }
    };
}

crate::for_each_device!(command);

/// A [`Report`]'s serde form: its numbers, slot by slot.
mod report_values {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    use crate::report::{REPORT_SLOTS, Report};

    pub fn serialize<S: Serializer>(r: &Report, s: S) -> Result<S::Ok, S::Error> {
        r.values.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Report, D::Error> {
        Ok(Report {
            values: <[f64; REPORT_SLOTS]>::deserialize(d)?,
        })
    }
}

impl Command {
    /// Whether the command answers robot `robot`'s frame of `tick`; a command for another
    /// robot or another tick is refused (the robot stops). A snapshot longer than its buffer
    /// is counted either way (it is never stored for a restart; the robot itself goes on).
    pub fn check_head(&self, tick: u64, robot: u32, issues: &mut CommandIssues) -> bool {
        if !self.snapshot.in_bounds() {
            issues.malformed_snapshots += 1;
        }
        if self.robot_id != robot {
            issues.wrong_robot += 1;
            return false;
        }
        if self.tick != tick {
            issues.wrong_tick += 1;
            return false;
        }
        true
    }
}

/// Commands the world refused or repaired, by reason. A distributed run reports them; a
/// misbehaving agent never stops the world.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct CommandIssues {
    /// Wheel speeds that were NaN or infinite: replaced by 0.
    pub non_finite_wheels: u64,
    /// Wheel speeds above the physical limit: clamped.
    pub clamped_wheels: u64,
    /// A command carrying another robot's id: ignored (the robot stops).
    pub wrong_robot: u64,
    /// A command answering another tick's frame: ignored (the robot stops).
    pub wrong_tick: u64,
    /// A controller snapshot longer than its buffer: never stored for a restart (the robot
    /// itself goes on).
    #[serde(default)]
    pub malformed_snapshots: u64,
    /// A distance-scanner drive with an unknown code or a value that is not finite: ignored
    /// (the scanner keeps its drive).
    #[serde(default)]
    pub bad_scanner: u64,
}
