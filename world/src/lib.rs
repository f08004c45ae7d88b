//! The chain-formation world: arena, foot-bot bodies, motion, sensors, and the experiments
//! that measure them.
//!
//! A plain library, with no processes and no IPC: [`World::step`] turns one tick's commands
//! into the next tick's sensor frames. The world server and the in-process runner are thin
//! shells around it, which is why a distributed run can be compared with an in-process one bit
//! for bit.
//!
//! The rooms: [`sim`] is the pure simulation; [`devices`] the robots' sensors and actuators;
//! [`experiment`] what a run studies (ARGoS's loop functions: the chain study's metrics and
//! end condition); [`run`] runs an experiment (its spec, the lockstep loop and its transport
//! trait, faults, latency, traces); [`server`] is the world server's side of a distributed
//! run (iceoryx2 transport, joins, signals, events).

pub mod devices;
pub mod experiment;
pub mod run;
#[cfg(feature = "server")]
pub mod server;
pub mod sim;

pub use sim::body::{Body, FailureMode, Liveness, Pose};
pub use sim::scenario::Scenario;
pub use sim::{World, WorldError};
