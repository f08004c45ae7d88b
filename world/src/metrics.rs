//! The study's metrics (SPEC section 5), updated every tick.
//!
//! OWNER: world-sim helper.

use crate::arena::Arena;
use crate::body::Body;
use crate::scenario::Scenario;

#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Metrics {
    /// First tick at which any robot centre is on a target.
    pub first_target_tick: Option<u64>,
    /// First tick at which every target holds a robot centre (the reference's criterion).
    pub completion_tick: Option<u64>,
    /// First tick at which one connected component of the can-hear graph of chain robots
    /// reaches from the nest opening to every target.
    pub connected_completion_tick: Option<u64>,
    /// Robots with the in_chain flag set, now.
    pub robots_in_chain: u32,
    /// The same, frozen at the completion tick.
    pub robots_in_chain_at_completion: Option<u32>,
    /// Which targets hold a robot centre now.
    pub targets_occupied: Vec<bool>,
}

pub struct MetricsTracker {
    metrics: Metrics,
}

impl MetricsTracker {
    pub fn new(scenario: &Scenario) -> MetricsTracker {
        let _ = scenario;
        todo!()
    }

    pub fn update(
        &mut self,
        tick: u64,
        arena: &Arena,
        bodies: &[Body],
        states: &[u8],
        in_chain: &[bool],
    ) {
        let _ = (tick, arena, bodies, states, in_chain);
        todo!()
    }

    pub fn metrics(&self) -> &Metrics {
        &self.metrics
    }
}
