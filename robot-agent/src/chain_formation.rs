//! Which chain-formation controller a scenario asks for: the study's ([`ChainController`]), or
//! the lean one ([`LeanController`]) when its `[controller.variant]` says `lean = true`
//! (`--variant lean`). The choice travels with the parameters every agent is handed, so an
//! agent and the in-process runner cannot disagree about it. Both report the same variables
//! ([`ChainVariable`]), resolved against the experiment's names once, at setup.

use protocol::{Command, Report, ReportNames, ReportSlots, SensorFrame};

use crate::api::{Controller, ControllerError, Setup};
use crate::chain::ChainController;
use crate::lean::LeanController;

/// A variable a chain-formation controller reports to the experiment, as the chain study's
/// loop functions read them from ARGoS's Lua state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChainVariable {
    /// `state`: the state code its message carries.
    State,
    /// `in_chain`: 0 or 1.
    InChain,
}

impl ChainVariable {
    /// The variable an experiment names `name`.
    pub fn named(name: &str) -> Option<ChainVariable> {
        match name {
            "state" => Some(ChainVariable::State),
            "in_chain" => Some(ChainVariable::InChain),
            _ => None,
        }
    }
}

/// The chain-formation controller of `params.variant`, and its report's slots resolved.
#[derive(Clone, Debug)]
pub struct ChainFormation {
    pub controller: ChainVariant,
    report: ReportSlots<ChainVariable>,
}

/// The two chain-formation controllers.
#[derive(Clone, Debug)]
pub enum ChainVariant {
    Study(ChainController),
    Lean(LeanController),
}

impl ChainVariant {
    fn variable(&self, v: ChainVariable) -> f64 {
        match self {
            ChainVariant::Study(c) => c.variable(v),
            ChainVariant::Lean(c) => c.variable(v),
        }
    }
}

impl ChainFormation {
    fn with(setup: &Setup<'_>, controller: ChainVariant) -> ChainFormation {
        ChainFormation {
            controller,
            report: ReportSlots::resolve(&setup.params.report, ChainVariable::named),
        }
    }
}

impl Controller for ChainFormation {
    fn new(setup: &Setup<'_>) -> Result<Self, ControllerError> {
        let controller = if setup.params.variant.lean {
            ChainVariant::Lean(<LeanController as Controller>::new(setup)?)
        } else {
            ChainVariant::Study(<ChainController as Controller>::new(setup)?)
        };
        Ok(ChainFormation::with(setup, controller))
    }

    fn restore(setup: &Setup<'_>, snapshot: &[u8]) -> Result<Self, ControllerError> {
        let controller = if setup.params.variant.lean {
            ChainVariant::Lean(<LeanController as Controller>::restore(setup, snapshot)?)
        } else {
            ChainVariant::Study(<ChainController as Controller>::restore(setup, snapshot)?)
        };
        Ok(ChainFormation::with(setup, controller))
    }

    fn step(&mut self, frame: &SensorFrame, out: &mut Command) -> Result<(), ControllerError> {
        match &mut self.controller {
            ChainVariant::Study(c) => Controller::step(c, frame, out),
            ChainVariant::Lean(c) => Controller::step(c, frame, out),
        }
    }

    fn snapshot(&self, out: &mut Vec<u8>) -> Result<(), ControllerError> {
        match &self.controller {
            ChainVariant::Study(c) => Controller::snapshot(c, out),
            ChainVariant::Lean(c) => Controller::snapshot(c, out),
        }
    }

    fn report(&self, name: &str) -> Option<f64> {
        ChainVariable::named(name).map(|v| self.controller.variable(v))
    }

    fn write_report(&self, names: &ReportNames) -> Report {
        if names == self.report.names() {
            self.report.answer(|v| self.controller.variable(v))
        } else {
            Report::answer(names, |name| self.report(name))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolved_and_named_reports_agree() {
        let params = protocol::ControllerParams {
            report: ReportNames::new(&["in_chain", "nothing", "state"]).unwrap(),
            ..Default::default()
        };
        let setup = Setup {
            robot: 1,
            params: &params,
            run_seed: 3,
            lua: None,
        };
        let c = <ChainFormation as Controller>::new(&setup).unwrap();
        let resolved = c.write_report(&params.report);
        assert_eq!(resolved, Report::answer(&params.report, |n| c.report(n)));
        assert_eq!(resolved.values[1], 0.0);
        let other = ReportNames::new(&["state"]).unwrap();
        assert_eq!(c.write_report(&other).values[0], c.report("state").unwrap());
    }
}
