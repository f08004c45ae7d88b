//! The chain-formation study as an experiment: the targets and the nest opening are its
//! parameters (the scenario's `targets` and `nest`), the controllers' state codes and
//! "in chain" flags what it reads of them (report slots `state` and `in_chain`), and
//! [`Metrics`] what it measures: completion, connected completion, robots in chain,
//! outages. `--until` ([`StopRule`]) is its end condition.

pub mod metrics;
pub mod svg;

use protocol::Report;
use serde::{Deserialize, Serialize};

pub use metrics::{Metrics, MetricsTracker, Outage, chain_links, is_chain_node};

use crate::experiment::{LoopFunctions, Tick};
use crate::sim::body::Body;
use crate::sim::scenario::Scenario;

/// What the study reads of each controller, in report slot order: the state code
/// (`protocol::state_code`) and the "in chain" flag (set once the robot first became a
/// chain end).
pub const REPORTED: &[&str] = &["state", "in_chain"];
/// The slot of `state` in a report.
pub const STATE: usize = 0;
/// The slot of `in_chain` in a report.
pub const IN_CHAIN: usize = 1;

/// When a run ends, besides the tick limit (`--until`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum StopRule {
    /// The reference criterion: every target holds a robot.
    #[default]
    Completion,
    /// The stricter one: a connected chain from the nest opening to every target.
    Connected,
    /// Only the tick limit.
    Never,
}

/// A reported state as a code: a whole number in 0..=255, anything else 0 (exit nest, no
/// chain node), as a Lua script's `robot.state` always was.
fn state_code(v: f64) -> u8 {
    if v.fract() == 0.0 && (0.0..=255.0).contains(&v) {
        v as u8
    } else {
        0
    }
}

/// A reported flag: a number other than 0 (NaN is none).
fn flag(v: f64) -> bool {
    v != 0.0 && !v.is_nan()
}

pub struct Chain {
    tracker: MetricsTracker,
    /// Each robot's state code and flag as last reported.
    states: Vec<u8>,
    in_chain: Vec<bool>,
}

impl Chain {
    pub fn new(scenario: &Scenario, robots: usize) -> Chain {
        Chain {
            tracker: MetricsTracker::new(scenario),
            states: vec![0; robots],
            in_chain: vec![false; robots],
        }
    }

    fn read(&mut self, reports: &[Report]) {
        for ((s, c), r) in self.states.iter_mut().zip(&mut self.in_chain).zip(reports) {
            *s = state_code(r.values[STATE]);
            *c = flag(r.values[IN_CHAIN]);
        }
    }

    /// Controller states as last reported (state codes, `protocol::state_code`).
    pub fn states(&self) -> &[u8] {
        &self.states
    }

    /// The "in chain" flags as last reported.
    pub fn in_chain(&self) -> &[bool] {
        &self.in_chain
    }

    pub fn metrics(&self) -> &Metrics {
        self.tracker.metrics()
    }
}

impl LoopFunctions for Chain {
    fn init(&mut self, bodies: &[Body]) {
        self.states = vec![0; bodies.len()];
        self.in_chain = vec![false; bodies.len()];
    }

    /// The chain graph's links are the pairs the sensors just delivered messages between.
    fn post_step(&mut self, t: &Tick<'_>) {
        self.read(t.reports);
        self.tracker
            .update(t.tick, t.bodies, &self.states, &self.in_chain, t.hearing);
    }

    fn settle(&mut self, bodies: &[Body], reports: &[Report]) {
        self.read(reports);
        self.tracker.count_chain(bodies, &self.in_chain);
    }

    /// The state code and the flag, one byte each.
    fn digest_robot(&self, i: usize, out: &mut Vec<u8>) {
        out.extend_from_slice(&[
            self.states.get(i).copied().unwrap_or(0),
            u8::from(self.in_chain.get(i).copied().unwrap_or(false)),
        ]);
    }

    fn done(&self, until: StopRule) -> bool {
        let m = self.metrics();
        match until {
            StopRule::Completion => m.completion_tick.is_some(),
            StopRule::Connected => m.connected_completion_tick.is_some(),
            StopRule::Never => false,
        }
    }

    fn columns(&self) -> &'static [&'static str] {
        &[
            "targets_occupied",
            "targets",
            "robots_in_chain",
            "connected",
        ]
    }

    fn row(&self, _bodies: &[Body]) -> Vec<f64> {
        let m = self.metrics();
        vec![
            m.targets_occupied.iter().filter(|&&o| o).count() as f64,
            m.targets_occupied.len() as f64,
            f64::from(m.robots_in_chain),
            f64::from(u8::from(m.connected_now)),
        ]
    }
}

#[cfg(test)]
mod tests {
    use protocol::{Command, SensorFrame};

    use super::*;
    use crate::sim::body::FailureMode;
    use crate::{Scenario, World};

    /// The chain experiment measures what the controllers reported in the step before the
    /// tick, exactly as the chain metrics fed those states and flags by hand do.
    #[test]
    fn the_chain_experiment_reads_the_reports_of_the_step_before() {
        let mut s = Scenario::default_landmarks();
        s.robots.count = 30;
        let mut world = World::new(&s, 5).unwrap();
        let hearing = crate::devices::range_and_bearing::hearing(&s, world.arena()).unwrap();
        let mut tracker = MetricsTracker::new(&s);
        let n = world.robot_count();
        let mut frames = vec![SensorFrame::EMPTY; n];
        let mut commands: Vec<Command> = (1..=n as u32).map(Command::idle).collect();
        let (mut states, mut in_chain) = (vec![0u8; n], vec![false; n]);
        for t in 0..300u64 {
            world.step(&commands, &mut frames).unwrap();
            tracker.update(
                world.tick(),
                world.bodies(),
                &states,
                &in_chain,
                &hearing.view(world.bodies()),
            );
            let chain = world.experiment().chain().unwrap();
            assert_eq!(chain.metrics(), tracker.metrics(), "tick {}", world.tick());
            assert_eq!(
                (chain.states(), chain.in_chain()),
                (&states[..], &in_chain[..])
            );
            if t == 150 {
                world.fail(4, FailureMode::Inert).unwrap();
            }
            for (k, c) in commands.iter_mut().enumerate() {
                c.tick = world.tick();
                (c.wheels.left_cm_s, c.wheels.right_cm_s) =
                    [(10.0, 10.0), (10.0, -10.0)][(t as usize / 30 + k) % 2];
                let state = ((t as usize + k) / 20 % 9) as u8;
                c.report.values[STATE] = f64::from(state);
                c.report.values[IN_CHAIN] = if k % 3 == 0 && t > 40 { 1.0 } else { 0.0 };
                if world.bodies()[k].is_alive() {
                    states[k] = state;
                    in_chain[k] = k % 3 == 0 && t > 40;
                }
            }
        }
        assert!(tracker.metrics().robots_in_chain > 0);
    }

    #[test]
    fn reported_numbers_read_as_codes_and_flags() {
        assert_eq!(state_code(2.0), 2);
        assert_eq!(state_code(255.0), 255);
        for v in [256.0, -1.0, 2.5, f64::NAN, f64::INFINITY] {
            assert_eq!(state_code(v), 0, "{v}");
        }
        assert!(flag(1.0) && flag(-0.5) && flag(f64::INFINITY));
        assert!(!flag(0.0) && !flag(-0.0) && !flag(f64::NAN));
    }
}
