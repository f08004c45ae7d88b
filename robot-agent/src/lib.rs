//! Robot controllers for chainsim, and the runners that drive them.
//!
//! As in ARGoS's controller interface, a controller sees one tick's sensor readings
//! ([`protocol::SensorFrame`]) and writes one tick's actuator settings
//! ([`protocol::Command`]); it never sees the world. Every controller implements
//! [`Controller`]; this crate has three, the study's chain-formation controller
//! ([`ChainController`], SPEC section 4), the lean chain controller ([`LeanController`]) and
//! [`NullController`]; [`ChainFormation`] is whichever of the first two a scenario asks for.
//!
//! A controller runs in one of two ways, with the same results bit for bit:
//! - [`agent::run`] (feature `agent`, on by default): a robot's own process, joined to a
//!   distributed run's world. Call it from your `main` and hand your binary to
//!   `launch run --agent-bin`; the `robot-agent` binary is this crate's own such `main`.
//! - [`inproc::run`] (feature `inproc`): every robot in the calling process, the oracle.
//!
//! `docs/controllers.md` is the guide; `examples/random_walk.rs` a complete controller.

mod api;
pub mod chain;
mod chain_formation;
pub mod devices;
pub mod lean;
pub mod lua;
pub mod swarm;

#[cfg(feature = "agent")]
pub mod agent;
#[cfg(feature = "inproc")]
pub mod inproc;

pub use api::{
    CONTROLLER_STREAM_BASE, Controller, ControllerError, NullController, RngState, Setup,
    SnapshotError,
};
pub use chain::{ChainController, Position, SNAPSHOT_FORMAT, SNAPSHOT_LEN, State};
pub use chain_formation::{ChainFormation, ChainVariable, ChainVariant};
pub use lean::LeanController;
