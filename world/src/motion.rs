//! Differential-drive kinematics and the contact model.
//!
//! OWNER: world-sim helper.

use crate::arena::Arena;
use crate::body::Body;
use crate::scenario::Scenario;

pub struct Mover {}

impl Mover {
    pub fn new(scenario: &Scenario) -> Mover {
        let _ = scenario;
        todo!()
    }

    /// Moves every live body by one tick of its wheel speeds (cm/s), in robot-id order.
    pub fn advance(&mut self, arena: &Arena, bodies: &mut [Body], wheels: &[(f64, f64)]) {
        let _ = (arena, bodies, wheels);
        todo!()
    }
}
