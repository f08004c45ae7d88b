//! The chain-formation world: arena, foot-bot bodies, motion, sensors and metrics.
//!
//! A plain library, with no processes and no IPC: [`World::step`] turns one tick's commands
//! into the next tick's sensor frames. The world server and the in-process runner are thin
//! shells around it, which is why a distributed run can be compared with an in-process one bit
//! for bit.

pub mod bare;
pub mod faults;
pub mod latency;
#[cfg(feature = "server")]
pub mod server;
pub mod session;
pub mod sim;
pub mod trace;

pub use sim::body::{Body, FailureMode, Liveness, Pose};
pub use sim::scenario::Scenario;
pub use sim::{World, WorldError};
