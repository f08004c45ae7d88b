//! The foot-bot's sensors (SPEC section 3), computed from the world's ground truth.
//!
//! OWNER: world-sensors helper.

use protocol::{SensorFrame, RAB_PAYLOAD_BYTES};

use crate::arena::Arena;
use crate::body::Body;
use crate::scenario::Scenario;

pub struct SensorRig {}

impl SensorRig {
    pub fn new(scenario: &Scenario, robots: usize) -> SensorRig {
        let _ = (scenario, robots);
        todo!()
    }

    /// Fills `frames[i]` with what robot `i + 1` senses at `tick`, bodies as they are after
    /// this tick's motion. `payloads[i]` is what robot `i + 1` broadcasts (set by its previous
    /// controller step); failed robots send nothing and need no frame.
    pub fn sense(
        &mut self,
        tick: u64,
        arena: &Arena,
        bodies: &[Body],
        payloads: &[[u8; RAB_PAYLOAD_BYTES]],
        frames: &mut [SensorFrame],
    ) {
        let _ = (tick, arena, bodies, payloads, frames);
        todo!()
    }
}
