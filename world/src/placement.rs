//! Seeded initial placement (SPEC section 1).
//!
//! OWNER: world-sim helper.

use crate::arena::Arena;
use crate::body::Pose;
use crate::scenario::Scenario;

#[derive(Debug, thiserror::Error)]
pub enum PlacementError {
    #[error("cannot place robot {robot}: no free spot after {attempts} draws")]
    NoRoom { robot: u32, attempts: u32 },
}

pub fn place(scenario: &Scenario, arena: &Arena, seed: u64) -> Result<Vec<Pose>, PlacementError> {
    let _ = (scenario, arena, seed);
    todo!()
}
