//! Experiments: what a run studies, outside the world's physics, as ARGoS's loop functions
//! are outside its simulator. The world ([`crate::World`]) moves bodies, senses and folds the
//! digest; the experiment the scenario names (`experiment = "..."`, [`ExperimentKind`]) sees
//! each tick through the same hooks ARGoS gives loop functions:
//!
//! * init, once the robots are placed;
//! * post_step, after each tick's motion and sensing: the bodies, the tick's can-hear
//!   relation and the variables each controller reported ([`protocol::Report`], whose slots
//!   the experiment names: [`Experiment::report_names`]);
//! * settle, the controllers' answers to a run's last tick, which move nothing;
//! * its per-robot bytes of the digest, its end condition, its metrics and its per-tick
//!   output row.
//!
//! The timing is the one the study's figures were made with: post_step at tick t sees the
//! variables the controllers reported in their step of tick t - 1 (ARGoS's PostStep follows
//! the controllers' step of the same tick).
//!
//! Each experiment is one module; [`Experiment`] dispatches to them statically.

pub mod chain;
pub mod lua;
pub mod none;

use protocol::{Report, ReportNames, SensorFrame};
use serde::{Deserialize, Serialize};

use crate::sim::arena::Arena;
use crate::sim::body::Body;
use crate::sim::hearing::Hears;
use crate::sim::scenario::Scenario;

/// The experiment a scenario names (`experiment = "chain"`, the default, so that a file
/// without the key means what it always meant).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExperimentKind {
    /// The chain-formation study ([`chain`]): targets, nest, completion, outages.
    #[default]
    Chain,
    /// Nothing studied ([`none`]): the run goes to its tick limit and reports no metric.
    None,
    /// Loop functions in Lua ([`lua`]): the scenario's `[loop_functions]` script.
    Lua,
}

impl ExperimentKind {
    pub fn is_default(&self) -> bool {
        *self == ExperimentKind::default()
    }

    /// The name a scenario gives it (`experiment = "none"`).
    pub fn name(self) -> &'static str {
        match self {
            ExperimentKind::Chain => "chain",
            ExperimentKind::None => "none",
            ExperimentKind::Lua => "lua",
        }
    }

    /// The names of the variables the experiment reads of every controller (for `lua`, the
    /// script's are the scenario's: `Scenario::report_names`).
    pub fn report_names(self) -> ReportNames {
        let names: &[&str] = match self {
            ExperimentKind::Chain => chain::REPORTED,
            ExperimentKind::None | ExperimentKind::Lua => &[],
        };
        ReportNames::new(names).expect("the experiments' names fit a report")
    }
}

/// One tick as an experiment sees it after the world's motion and sensing.
pub struct Tick<'a> {
    pub tick: u64,
    /// The bodies after the tick's motion.
    pub bodies: &'a [Body],
    /// What each robot last reported, in the slots of [`ExperimentKind::report_names`]
    /// (a failed robot's stays its last).
    pub reports: &'a [Report],
    /// The tick's can-hear relation over `bodies` (the range-and-bearing device's).
    pub hearing: &'a dyn Hears,
    /// Each robot's frame of the tick, as its controller receives it.
    pub frames: &'a [SensorFrame],
}

/// The loop functions' hooks, one implementation per experiment module.
pub trait LoopFunctions {
    /// Once, after placement.
    fn init(&mut self, bodies: &[Body]);
    /// After every tick's motion and sensing.
    fn post_step(&mut self, tick: &Tick<'_>);
    /// The controllers' answers to the last tick, when no step follows: they move nothing
    /// but count in the final figures.
    fn settle(&mut self, bodies: &[Body], reports: &[Report]);
    /// What robot index `i` adds to the digest, after its pose and liveness.
    fn digest_robot(&self, i: usize, out: &mut Vec<u8>);
    /// Whether the run is over by the experiment's end condition (`until`).
    fn done(&self, until: chain::StopRule) -> bool;
    /// The per-tick output row's columns.
    fn columns(&self) -> &'static [&'static str];
    /// The per-tick output row, one value per column.
    fn row(&self, bodies: &[Body]) -> Vec<f64>;
    /// Hands `arena` the floor the hooks painted since the last call, once the world has
    /// called them (after init, pre_step and post_step); loop functions that paint nothing
    /// leave it.
    fn repaint(&mut self, _arena: &mut Arena) {}
}

/// The scenario's experiment. One per world, held inline (not boxed): its size costs
/// nothing, and its hooks run every tick.
#[allow(clippy::large_enum_variant)]
pub enum Experiment {
    Chain(chain::Chain),
    None(none::Nothing),
    Lua(lua::LuaLoop),
}

impl Experiment {
    /// The experiment `scenario` names, for `robots` robots of a run seeded with `seed`.
    pub fn new(scenario: &Scenario, robots: usize, seed: u64) -> Experiment {
        match scenario.experiment {
            ExperimentKind::Chain => Experiment::Chain(chain::Chain::new(scenario, robots)),
            ExperimentKind::None => Experiment::None(none::Nothing),
            ExperimentKind::Lua => Experiment::Lua(lua::LuaLoop::new(scenario, robots, seed)),
        }
    }

    /// The chain-formation study's state, when that is the experiment.
    pub fn chain(&self) -> Option<&chain::Chain> {
        match self {
            Experiment::Chain(c) => Some(c),
            Experiment::None(_) | Experiment::Lua(_) => None,
        }
    }

    /// The Lua loop functions' state, when that is the experiment.
    pub fn lua(&self) -> Option<&lua::LuaLoop> {
        match self {
            Experiment::Lua(l) => Some(l),
            _ => None,
        }
    }

    /// ARGoS's PreStep: only loop functions in Lua have one.
    pub fn pre_step(
        &mut self,
        tick: u64,
        bodies: &[Body],
        reports: &[Report],
        frames: &[SensorFrame],
    ) {
        if let Experiment::Lua(l) = self {
            l.pre_step(tick, bodies, reports, frames);
        }
    }

    fn hooks(&self) -> &dyn LoopFunctions {
        match self {
            Experiment::Chain(c) => c,
            Experiment::None(n) => n,
            Experiment::Lua(l) => l,
        }
    }

    fn hooks_mut(&mut self) -> &mut dyn LoopFunctions {
        match self {
            Experiment::Chain(c) => c,
            Experiment::None(n) => n,
            Experiment::Lua(l) => l,
        }
    }
}

/// Dispatch by `match`, so that the per-tick hooks inline into the world's step; the rare
/// ones go through [`Experiment::hooks`].
impl LoopFunctions for Experiment {
    fn init(&mut self, bodies: &[Body]) {
        self.hooks_mut().init(bodies)
    }

    fn post_step(&mut self, tick: &Tick<'_>) {
        match self {
            Experiment::Chain(c) => c.post_step(tick),
            Experiment::None(n) => n.post_step(tick),
            Experiment::Lua(l) => l.post_step(tick),
        }
    }

    fn settle(&mut self, bodies: &[Body], reports: &[Report]) {
        self.hooks_mut().settle(bodies, reports)
    }

    fn digest_robot(&self, i: usize, out: &mut Vec<u8>) {
        match self {
            Experiment::Chain(c) => c.digest_robot(i, out),
            Experiment::None(n) => n.digest_robot(i, out),
            Experiment::Lua(l) => l.digest_robot(i, out),
        }
    }

    fn done(&self, until: chain::StopRule) -> bool {
        self.hooks().done(until)
    }

    fn columns(&self) -> &'static [&'static str] {
        self.hooks().columns()
    }

    fn row(&self, bodies: &[Body]) -> Vec<f64> {
        self.hooks().row(bodies)
    }

    fn repaint(&mut self, arena: &mut Arena) {
        match self {
            Experiment::Chain(c) => c.repaint(arena),
            Experiment::None(n) => n.repaint(arena),
            Experiment::Lua(l) => l.repaint(arena),
        }
    }
}
