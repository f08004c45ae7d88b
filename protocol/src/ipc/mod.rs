//! The IPC building blocks of a run on one host: the run's control block (wake-ups, joins,
//! snapshots, the end), iceoryx2's service names and per-run configuration, the signals
//! every process answers, and a started process's watch on its launcher. The wire types they
//! carry are the crate's own; what needs iceoryx2, futexes or pidfds is behind the `ipc`
//! feature (the service names are plain text, and the pure cores use them too).

#[cfg(feature = "ipc")]
pub mod control;
#[cfg(feature = "ipc")]
pub mod launcher;
pub mod services;
#[cfg(feature = "ipc")]
pub mod signals;

/// Most robots a run's control block holds: its arrival counter holds the expected count in
/// 16 bits. The Lua settings (`crate::lua`) hold to it too, without the `ipc` feature.
pub const MAX_ROBOTS: u32 = u16::MAX as u32;
