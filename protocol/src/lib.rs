//! Wire types shared by every chainsim process.
//!
//! Everything here is plain, fixed-size `#[repr(C)]` data, so the same structs serve the
//! in-process oracle (where they are passed by reference) and the distributed run (where they
//! live in iceoryx2 shared memory). The zero-copy derives are behind the `ipc` feature so the
//! pure simulation and controller libraries build and test without iceoryx2.

pub mod agent;
pub mod angle;
pub mod args;
pub mod cargo;
pub mod colour;
mod command;
pub mod devices;
mod frame;
pub mod ipc;
#[cfg(feature = "ipc")]
pub mod logging;
pub mod lua;
mod params;
mod report;

pub use command::{Command, CommandIssues, CommandTiming, SNAPSHOT_BYTES, SnapshotRef};
pub use devices::distance_scanner::ScannerDrive;
pub use frame::{FrameTiming, INIT_TICK, SensorFrame, is_step};
pub use params::{ControllerParams, ControllerVariant, FORGOTTEN_TICKS, LEAN_MAX_HOP, LeanParams};
pub use report::{REPORT_NAME_BYTES, REPORT_SLOTS, Report, ReportNames, ReportSlots};

/// Bumped whenever a wire type changes layout or meaning; checked when an agent joins.
///
/// 2: the run's control block (`control`): doorbell, arrival counter and join slots.
/// 3: doorbell groups: agents sleep on their group's bit, and frames may come before the
///    ring of the whole tick.
/// 4: the control block is a sealed memfd behind a link, and carries the world's end
///    commitment and secret.
/// 5: snapshots of any size up to `SNAPSHOT_BYTES` live in each robot's snapshot area of the
///    control block; a command carries only a reference to its tick's snapshot.
/// 6: the controller parameters carry the lean controller's (`LeanParams`, `variant.lean`).
/// 7: `LeanParams` carries `bridge` and `holder_prune_ticks`.
/// 8: a command carries the distance scanner's drive (`scanner_drive`, `scanner_value`);
///    `LeanParams` carries `kept_prune_ticks` and `bridge_memory`.
/// 9: `LeanParams` carries `bridge_clearance`.
/// 10: frames and commands hold one reading and one setting per device, in the devices' list
///     order (`for_each_device`); `ControllerParams` carries the robots' rig.
/// 11: a command carries the variables the experiment reads (`report`) instead of `state`
///     and `in_chain`; `ControllerParams` carries their names (`report`).
/// 12: the control block carries the run's Lua settings (`lua::LuaSettings`) after the
///     snapshot areas, their length in the header.
/// 13: each robot's slot carries its own rig (robots of one run may differ, as ARGoS's
///     foot-bots' attributes do); the range and bearing's config is its data size; the
///     header's frozen part ends with the build's [`LAYOUT`], which an agent's slot declares
///     too.
pub const PROTOCOL_VERSION: u32 = 13;

/// What this build lays out in shared memory that its protocol version does not say: a
/// fingerprint of its device list (the Lua names, in list order) and of the sizes of what
/// crosses processes (a robot's rig, the controller parameters, a sensor frame, a command).
/// Two builds of one version differ in it when they were compiled with other devices (the
/// tests' `test-devices` feature adds one): a world and an agent of such builds would read
/// each other's memory at the wrong offsets, so the control block refuses the pairing by
/// name instead ([`ipc::control`]).
pub const LAYOUT: u32 = {
    let mut h = fnv1a(0x811c_9dc5, &PROTOCOL_VERSION.to_le_bytes());
    let mut k = 0;
    while k < devices::ALL_NAMES.len() {
        h = fnv1a(h, devices::ALL_NAMES[k].lua.as_bytes());
        h = fnv1a(h, b",");
        k += 1;
    }
    let sizes = [
        std::mem::size_of::<devices::Rig>(),
        std::mem::size_of::<ControllerParams>(),
        std::mem::size_of::<SensorFrame>(),
        std::mem::size_of::<Command>(),
    ];
    let mut k = 0;
    while k < sizes.len() {
        h = fnv1a(h, &(sizes[k] as u64).to_le_bytes());
        k += 1;
    }
    h
};

/// 32-bit FNV-1a of `bytes`, continued from `h`: a compile-time hash for [`LAYOUT`].
const fn fnv1a(mut h: u32, bytes: &[u8]) -> u32 {
    let mut i = 0;
    while i < bytes.len() {
        h ^= bytes[i] as u32;
        h = h.wrapping_mul(0x0100_0193);
        i += 1;
    }
    h
}

/// CLOCK_MONOTONIC in nanoseconds, the clock of the timing fields in frames and commands: one
/// clock for every process on the host, so that their timestamps compare across processes.
#[cfg(feature = "ipc")]
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes the timespec we own.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Controller state codes as broadcast in RAB byte 1 (SPEC section 4).
pub mod state_code {
    pub const EXIT_NEST: u8 = 0;
    pub const SPOT_REACHED: u8 = 1;
    pub const CHAIN_END: u8 = 2;
    pub const CHAIN_MEMBER: u8 = 3;
    pub const CHAIN_JUNCTION: u8 = 4;
    pub const CHAIN_FOLLOWING: u8 = 5;
    pub const ATTACHING: u8 = 6;
    pub const EXPLORER: u8 = 7;

    /// Beacons are the robots a chain is made of.
    pub fn is_beacon(code: u8) -> bool {
        matches!(code, CHAIN_END | CHAIN_MEMBER | CHAIN_JUNCTION)
    }

    pub fn name(code: u8) -> &'static str {
        match code {
            EXIT_NEST => "exit nest",
            SPOT_REACHED => "spot reached",
            CHAIN_END => "chain end",
            CHAIN_MEMBER => "chain member",
            CHAIN_JUNCTION => "chain junction",
            CHAIN_FOLLOWING => "chain following",
            ATTACHING => "attaching",
            EXPLORER => "explorer",
            _ => "unknown",
        }
    }
}
