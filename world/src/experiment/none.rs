//! The experiment that studies nothing: the run goes to its tick limit, reads no
//! controller variable, folds nothing of its own into the digest and reports no metric.

use protocol::Report;

use crate::experiment::{LoopFunctions, Tick, chain::StopRule};
use crate::sim::body::Body;

pub struct Nothing;

impl LoopFunctions for Nothing {
    fn init(&mut self, _bodies: &[Body]) {}

    fn post_step(&mut self, _tick: &Tick<'_>) {}

    fn settle(&mut self, _bodies: &[Body], _reports: &[Report]) {}

    fn digest_robot(&self, _i: usize, _out: &mut Vec<u8>) {}

    /// No end condition: `--until` is the chain experiment's.
    fn done(&self, _until: StopRule) -> bool {
        false
    }

    fn columns(&self) -> &'static [&'static str] {
        &[]
    }

    fn row(&self, _bodies: &[Body]) -> Vec<f64> {
        Vec::new()
    }
}
