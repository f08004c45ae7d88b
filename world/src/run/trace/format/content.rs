//! What a trace holds, as values: the header, each recorded tick's frame with its robots, and
//! the end record.

use serde::{Deserialize, Serialize};

use crate::experiment::chain::Metrics;
use crate::sim::World;
use crate::sim::body::{Body, Liveness, Pose};
use crate::sim::scenario::Scenario;

/// What a trace says about the run that made it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TraceHeader {
    /// `CARGO_PKG_VERSION` of the world crate that wrote the trace.
    pub chainsim_version: String,
    pub protocol_version: u32,
    pub scenario_name: String,
    /// [`Scenario::to_toml_string`]: enough to redraw the arena and to rerun the experiment.
    pub scenario_toml: String,
    pub seed: u64,
    pub robots: u32,
    /// Every `trace_every`-th tick is recorded (tick 0, the placement, always is, and so is
    /// the final tick).
    pub trace_every: u64,
    pub variant: String,
    pub transport: String,
    /// How [`TraceFrame::links`] were computed, in words.
    pub links_rule: String,
}

impl TraceHeader {
    /// The scenario the trace was recorded with, parsed back.
    pub fn scenario(&self) -> Result<Scenario, crate::sim::scenario::ScenarioError> {
        Scenario::from_toml_str(&self.scenario_toml, "the trace header", &[])
    }
}

/// What [`TraceHeader::links_rule`] says for traces made by this build.
pub const LINKS_RULE: &str = "metrics::chain_links: alive robots in states 1-4 that hear each \
    other as RAB decides (range, line of sight past tall boxes, bodies and grippers)";

/// One robot at one recorded tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotRecord {
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
    /// Controller state code (`protocol::state_code`).
    pub state: u8,
    pub in_chain: bool,
    pub liveness: Liveness,
    pub failed_at: Option<u64>,
}

impl RobotRecord {
    pub fn from_body(body: &Body, state: u8, in_chain: bool) -> RobotRecord {
        RobotRecord {
            x: body.pose.x,
            y: body.pose.y,
            yaw: body.pose.yaw,
            state,
            in_chain,
            liveness: body.liveness,
            failed_at: body.failed_at,
        }
    }

    pub fn is_alive(&self) -> bool {
        self.liveness == Liveness::Alive
    }
}

/// Everything recorded about one tick. `robots[i]` is robot `i + 1`.
#[derive(Clone, Debug, PartialEq)]
pub struct TraceFrame {
    pub tick: u64,
    pub robots: Vec<RobotRecord>,
    pub robots_in_chain: u32,
    pub first_target_tick: Option<u64>,
    pub completion_tick: Option<u64>,
    pub connected_completion_tick: Option<u64>,
    /// The connected-completion condition holds at this tick.
    pub connected_now: bool,
    /// Connected completion was reached once and no longer holds.
    pub chain_broken: bool,
    pub targets_occupied: Vec<bool>,
    /// Pairs of robot ids `(a, b)`, `a < b`, of chain robots that hear each other.
    pub links: Vec<(u32, u32)>,
}

impl TraceFrame {
    /// The world as it is now.
    pub fn from_world(world: &World) -> TraceFrame {
        // The chain study's states, flags and figures; an experiment without them records
        // state 0, no flag and no figure.
        let chain = world.experiment().chain();
        let states = chain.map_or(&[][..], |c| c.states());
        let in_chain = chain.map_or(&[][..], |c| c.in_chain());
        let robots: Vec<RobotRecord> = world
            .bodies()
            .iter()
            .enumerate()
            .map(|(i, b)| {
                let state = states.get(i).copied().unwrap_or(0);
                RobotRecord::from_body(b, state, in_chain.get(i).copied().unwrap_or(false))
            })
            .collect();
        let none = Metrics::default();
        let m = chain.map_or(&none, |c| c.metrics());
        TraceFrame {
            tick: world.tick(),
            links: crate::experiment::chain::chain_links(
                world.scenario(),
                world.arena(),
                world.bodies(),
                states,
            ),
            robots,
            robots_in_chain: m.robots_in_chain,
            first_target_tick: m.first_target_tick,
            completion_tick: m.completion_tick,
            connected_completion_tick: m.connected_completion_tick,
            connected_now: m.connected_now,
            chain_broken: m.chain_broken,
            targets_occupied: m.targets_occupied.clone(),
        }
    }

    pub fn targets_occupied_count(&self) -> usize {
        self.targets_occupied.iter().filter(|&&o| o).count()
    }

    /// The bodies as the world held them, for drawing code written against a `World`.
    pub fn bodies(&self) -> Vec<Body> {
        self.robots
            .iter()
            .enumerate()
            .map(|(i, r)| Body {
                id: i as u32 + 1,
                pose: Pose {
                    x: r.x,
                    y: r.y,
                    yaw: r.yaw,
                },
                liveness: r.liveness,
                failed_at: r.failed_at,
            })
            .collect()
    }

    pub fn states(&self) -> Vec<u8> {
        self.robots.iter().map(|r| r.state).collect()
    }

    pub fn in_chain(&self) -> Vec<bool> {
        self.robots.iter().map(|r| r.in_chain).collect()
    }

    /// The recorded metrics; what a trace does not hold (the count frozen at completion,
    /// the failed members) is left at its default.
    pub fn metrics(&self) -> Metrics {
        Metrics {
            first_target_tick: self.first_target_tick,
            completion_tick: self.completion_tick,
            connected_completion_tick: self.connected_completion_tick,
            robots_in_chain: self.robots_in_chain,
            targets_occupied: self.targets_occupied.clone(),
            connected_now: self.connected_now,
            chain_broken: self.chain_broken,
            ..Metrics::default()
        }
    }
}

/// The end record: how the run finished, so a reader can tell a whole trace from a cut one.
#[derive(Clone, Debug, PartialEq)]
pub struct TraceEnd {
    pub final_tick: u64,
    pub frames: u64,
    pub digest: String,
}
