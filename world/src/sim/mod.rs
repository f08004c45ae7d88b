//! The pure simulation: from one tick's commands to the next tick's sensor frames, with no
//! processes, no IPC and no clock. Everything a run's digest depends on lives here.
//!
//! The modules build on each other in one direction: `geometry` (points, shapes, casts and
//! spatial indexes, on nalgebra and parry2d-f64) imports nothing else of the simulation;
//! `limits` and `body` are plain data; `scenario` (with `validate`) describes an experiment;
//! `arena` lays its shapes out, `placement` puts the robots in; `motion`, `sensors` and
//! `metrics` are one tick's physics, sensing and measurement, and `hearing` the line of sight
//! the sensors decide once per tick and the metrics read; `world` ties them into
//! [`World::step`]. `digest` fingerprints a trajectory, `svg` draws one tick, and
//! `conformance` checks the sensors against ARGoS's own readings.

pub mod arena;
pub mod body;
pub mod conformance;
pub mod digest;
pub mod geometry;
pub mod hearing;
pub mod limits;
pub mod metrics;
pub mod motion;
pub mod placement;
pub mod scenario;
pub mod svg;
pub(crate) mod validate;
mod world;

pub use world::{CommandIssues, World, WorldError};
