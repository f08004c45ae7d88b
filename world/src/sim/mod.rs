//! The pure simulation: from one tick's commands to the next tick's sensor frames, with no
//! processes, no IPC and no clock. It knows nothing of what a run studies: the experiment
//! (`crate::experiment`) gets the bodies after each tick through its hooks and adds its own
//! bytes to the digest.
//!
//! The modules build on each other in one direction: `geometry` (points, shapes, casts and
//! spatial indexes, on nalgebra and parry2d-f64) imports nothing else of the simulation;
//! `limits` and `body` are plain data; `scenario` (with `validate`) describes an experiment;
//! `arena` lays its shapes out (`floor` is an image floor's pixels), `placement` puts the robots in; `motion` and the devices
//! (`crate::devices`) are one tick's physics and sensing, and `hearing` the line of sight
//! the sensors decide once per tick and the experiment reads; `world` ties them into
//! [`World::step`]. `digest` fingerprints a trajectory, and `conformance` checks the sensors
//! against ARGoS's own readings (`golden_arena` reads the files whose cases bring their own
//! arena, `golden_stops` checks the cases where ARGoS itself stopped, and `golden` is the
//! layout both kinds of file share).

pub mod arena;
pub mod body;
pub mod conformance;
pub mod digest;
pub mod floor;
pub mod geometry;
pub mod golden;
pub mod golden_arena;
pub mod golden_stops;
pub mod hearing;
pub mod limits;
pub mod motion;
pub mod noise_check;
pub mod placement;
pub mod scenario;
pub(crate) mod validate;
mod world;

pub use world::{CommandIssues, StepTimes, World, WorldError};
