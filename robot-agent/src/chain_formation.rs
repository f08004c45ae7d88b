//! Which chain-formation controller a scenario asks for: the study's ([`ChainController`]), or
//! the lean one ([`LeanController`]) when its `[controller.variant]` says `lean = true`
//! (`--variant lean`). The choice travels with the parameters every agent is handed, so an
//! agent and the in-process runner cannot disagree about it.

use protocol::{Command, SensorFrame};

use crate::api::{Controller, ControllerError, Setup};
use crate::chain::ChainController;
use crate::lean::LeanController;

/// The chain-formation controller of `params.variant`.
#[derive(Clone, Debug)]
pub enum ChainFormation {
    Study(ChainController),
    Lean(LeanController),
}

impl Controller for ChainFormation {
    fn new(setup: &Setup<'_>) -> Result<Self, ControllerError> {
        Ok(if setup.params.variant.lean {
            ChainFormation::Lean(<LeanController as Controller>::new(setup)?)
        } else {
            ChainFormation::Study(<ChainController as Controller>::new(setup)?)
        })
    }

    fn restore(setup: &Setup<'_>, snapshot: &[u8]) -> Result<Self, ControllerError> {
        Ok(if setup.params.variant.lean {
            ChainFormation::Lean(<LeanController as Controller>::restore(setup, snapshot)?)
        } else {
            ChainFormation::Study(<ChainController as Controller>::restore(setup, snapshot)?)
        })
    }

    fn step(&mut self, frame: &SensorFrame, out: &mut Command) -> Result<(), ControllerError> {
        match self {
            ChainFormation::Study(c) => Controller::step(c, frame, out),
            ChainFormation::Lean(c) => Controller::step(c, frame, out),
        }
    }

    fn snapshot(&self, out: &mut Vec<u8>) -> Result<(), ControllerError> {
        match self {
            ChainFormation::Study(c) => Controller::snapshot(c, out),
            ChainFormation::Lean(c) => Controller::snapshot(c, out),
        }
    }

    fn report(&self, name: &str) -> Option<f64> {
        match self {
            ChainFormation::Study(c) => Controller::report(c, name),
            ChainFormation::Lean(c) => Controller::report(c, name),
        }
    }
}
