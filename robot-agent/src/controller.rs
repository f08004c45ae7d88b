//! OWNER: controller helper. The public API below is the contract with the runners.

use protocol::{Command, ControllerParams, ControllerSnapshot, SensorFrame};

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SnapshotError {
    #[error("snapshot is empty")]
    Empty,
    #[error("snapshot format {found} is not the controller's format {expected}")]
    Format { found: u32, expected: u32 },
    #[error("snapshot is malformed: {0}")]
    Malformed(String),
}

pub struct Controller {}

impl Controller {
    /// A controller for robot `robot_id` in a run seeded with `run_seed`; its random stream is
    /// derived from both.
    pub fn new(robot_id: u32, params: &ControllerParams, run_seed: u64) -> Controller {
        let _ = (robot_id, params, run_seed);
        todo!()
    }

    /// Sense, think, act for one tick: reads `frame` and writes every field of `out` (tick,
    /// robot id, wheels, message, reported state and in_chain flag, and the snapshot of the
    /// state after this step). Timing fields are left alone.
    pub fn step(&mut self, frame: &SensorFrame, out: &mut Command) {
        let _ = (frame, out);
        todo!()
    }

    /// The whole state, generator included.
    pub fn snapshot(&self) -> ControllerSnapshot {
        todo!()
    }

    /// A controller that continues exactly where the one that wrote `snapshot` stopped.
    pub fn restore(
        robot_id: u32,
        params: &ControllerParams,
        snapshot: &ControllerSnapshot,
    ) -> Result<Controller, SnapshotError> {
        let _ = (robot_id, params, snapshot);
        todo!()
    }
}
