//! The chain-formation controller (SPEC section 4) as a plain library.
//!
//! As in ARGoS's controller interface, the controller sees one tick's sensor readings
//! ([`protocol::SensorFrame`]) and writes one tick's actuator settings
//! ([`protocol::Command`]); it never sees the world. The agent binary (`src/main.rs`) is a thin
//! shell that feeds it frames from shared memory.

pub mod controller;
pub mod lua;

pub use controller::{
    CONTROLLER_STREAM_BASE, Controller, Position, SNAPSHOT_FORMAT, SNAPSHOT_LEN, SnapshotError,
    State,
};
