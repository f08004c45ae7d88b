//! The static arena: boxes, floor colours, targets and nest, compiled from a scenario for fast
//! queries.
//!
//! OWNER: world-sim helper (floor/targets) and world-sensors helper (box geometry for rays).

use crate::scenario::Scenario;

/// A static box, ready for ray and contact queries.
#[derive(Clone, Debug)]
pub struct Obstacle {
    pub name: String,
    pub centre: [f64; 2],
    pub half_extents: [f64; 2],
    pub yaw: f64,
    pub height: f64,
}

pub struct Arena {
    pub min: [f64; 2],
    pub max: [f64; 2],
    pub obstacles: Vec<Obstacle>,
}

impl Arena {
    pub fn new(scenario: &Scenario) -> Arena {
        let _ = scenario;
        todo!("compile boxes, floor and targets")
    }

    /// Grey level of the floor at a point: 0 black, 1 white.
    pub fn grey_at(&self, x: f64, y: f64) -> f64 {
        let _ = (x, y);
        todo!()
    }
}
