//! The chain-formation controller of SPEC section 4: sense, think, act once per tick, identical
//! in every robot. It implements [`crate::Controller`], through which both runners (the
//! in-process oracle and the agent process) drive it and must get bit-identical commands.
//!
//! By default it is the reference behaviour, the study's Lua controller with its quirks, since
//! that is what produced the published numbers; each place where the report's wording differs
//! is one switch of [`protocol::ControllerVariant`].

mod act;
mod sense;
mod snapshot;
mod think;

#[cfg(test)]
mod tests;

use std::fmt;

use protocol::devices::{distance_scanner, range_and_bearing};
use protocol::{Command, ControllerParams, ScannerDrive, SensorFrame};
use rand_chacha::ChaCha8Rng;

use crate::api::{Controller, ControllerError, Setup, SnapshotError};
use crate::chain_formation::ChainVariable;

pub use act::{EdgeAction, edge_action, wheel_speeds};
pub use sense::{
    Heard, NEST_GREY_MAX, NEST_GREY_MIN, Neighbourhood, Position, Vec2, classify_ground,
    is_nest_grey, obstacle_term, scanner_repulsion,
};
pub use snapshot::{SNAPSHOT_FORMAT, SNAPSHOT_LEN};

use act::EdgeAction as Edge;
use think::Percept;

/// The controller states; the discriminants are the codes broadcast in message byte 1.
/// ("Attaching", code 6, existed in the reference but was never entered.)
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum State {
    ExitNest = protocol::state_code::EXIT_NEST as isize,
    SpotReached = protocol::state_code::SPOT_REACHED as isize,
    ChainEnd = protocol::state_code::CHAIN_END as isize,
    ChainMember = protocol::state_code::CHAIN_MEMBER as isize,
    ChainJunction = protocol::state_code::CHAIN_JUNCTION as isize,
    ChainFollowing = protocol::state_code::CHAIN_FOLLOWING as isize,
    Explorer = protocol::state_code::EXPLORER as isize,
}

impl State {
    pub fn code(self) -> u8 {
        self as u8
    }

    pub fn from_code(code: u8) -> Option<State> {
        use protocol::state_code as c;
        Some(match code {
            c::EXIT_NEST => State::ExitNest,
            c::SPOT_REACHED => State::SpotReached,
            c::CHAIN_END => State::ChainEnd,
            c::CHAIN_MEMBER => State::ChainMember,
            c::CHAIN_JUNCTION => State::ChainJunction,
            c::CHAIN_FOLLOWING => State::ChainFollowing,
            c::EXPLORER => State::Explorer,
            _ => return None,
        })
    }

    pub fn is_beacon(self) -> bool {
        protocol::state_code::is_beacon(self.code())
    }
}

impl fmt::Display for State {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(protocol::state_code::name(self.code()))
    }
}

/// The study's chain-formation controller.
#[derive(Clone, Debug)]
pub struct ChainController {
    robot_id: u32,
    params: ControllerParams,
    rng: ChaCha8Rng,
    state: State,
    /// In [0, 256]: a received chain id (a byte) plus one. Broadcast as its low byte, as ARGoS
    /// casts the Lua number to a byte.
    chain_id: u16,
    spot_flag: bool,
    in_chain: bool,
    /// The reference's `isStopped`: wheels (0, 0) unless a half turn is running.
    stopped: bool,
    /// Ticks of half turn left; -1 until the first half turn is armed.
    half_turn: i32,
    /// The explorer's countdown before it may stop; -1 once it has run out.
    no_stop_steps: i64,
    /// Ticks that ran to the end (skipped ticks do not count); releases the robot.
    steps: u64,
    /// The beacon remembered on leaving the nest for the chain (the reference's
    /// `targetBeaconId`); -1 for none. Nothing reads it yet; kept as part of the state.
    target_beacon: i32,
    /// The last wheel command and message: actuators keep them when a tick is skipped.
    wheels: (f64, f64),
    message: [u8; range_and_bearing::PAYLOAD_BYTES],
}

impl ChainController {
    /// A controller for robot `robot_id` in a run seeded with `run_seed`; its random stream is
    /// derived from both ([`Setup::rng`]).
    pub fn new(robot_id: u32, params: &ControllerParams, run_seed: u64) -> ChainController {
        let rng = Setup {
            robot: robot_id,
            params,
            run_seed,
            lua: None,
        }
        .rng();
        ChainController {
            robot_id,
            params: *params,
            rng,
            state: State::ExitNest,
            chain_id: 0,
            spot_flag: false,
            in_chain: false,
            stopped: true,
            half_turn: -1,
            no_stop_steps: 0,
            steps: 0,
            target_beacon: -1,
            wheels: (0.0, 0.0),
            message: [0; range_and_bearing::PAYLOAD_BYTES],
        }
    }

    /// Sense, think, act for one tick: reads `frame` and writes every field of `out` but the
    /// report, the snapshot reference and the timing (tick, robot id, wheels, message, the
    /// scanner's drive). The runner takes [`Self::snapshot`] when it needs one, and the
    /// reported state and in_chain flag from [`Controller::report`].
    pub fn step(&mut self, frame: &SensorFrame, out: &mut Command) {
        let mut percept = Percept {
            tick: frame.tick,
            position: classify_ground(&frame.motor_ground.values),
            heard: Neighbourhood::parse(frame.range_and_bearing.messages(), self.params.rab_range),
            messages: frame.range_and_bearing.messages(),
            desired: Vec2::from_polar(1.0, 0.0),
            repulsion: scanner_repulsion(
                frame.distance_scanner.short(),
                frame.distance_scanner.long(),
                &self.params,
            ),
        };
        self.think(&mut percept);
        self.act(&mut percept, frame);
        self.write(frame.tick, out);
    }

    /// SPEC section 4, Act 1 to 9. A skipped tick returns before the message, the wheels, the
    /// half-turn countdown and the step counter: ARGoS actuators keep their last setting.
    fn act(&mut self, p: &mut Percept<'_>, frame: &SensorFrame) {
        let steer = match edge_action(p.position, self.params.variant.steer_on_edges) {
            Edge::Skip { arm_half_turn } => {
                if arm_half_turn {
                    self.half_turn = self.half_turn_ticks();
                }
                return;
            }
            Edge::Steer(angle) => Some(angle),
            Edge::None => None,
        };

        if p.position == Position::InSpot && p.heard.spot_reached == 0 {
            self.chain_id = u16::from(p.heard.closest_beacon.chain_id) + 1;
            self.stopped = true;
            self.spot_flag = true;
            self.enter(State::SpotReached, p.tick);
        }

        // Ids and chain ids are sent as their low byte, as ARGoS casts the Lua numbers.
        self.message = [0; range_and_bearing::PAYLOAD_BYTES];
        self.message[..4].copy_from_slice(&[
            self.robot_id as u8,
            self.state.code(),
            self.chain_id as u8,
            u8::from(self.spot_flag),
        ]);

        match steer {
            // The variant's edge steering alone decides the heading: adding the obstacle
            // term's forward push (2, 0) would cancel a turn-around exactly.
            Some(angle) => p.desired = Vec2::from_polar(1.0, angle),
            None => {
                p.desired += obstacle_term(&frame.proximity.sensors, self.params.obstacle_gain);
                if p.position == Position::OutOfNest || self.state == State::ExitNest {
                    p.desired += p.repulsion;
                }
            }
        }

        let release = u64::from(self.params.deployment_delay) * u64::from(self.robot_id);
        if self.steps == release {
            self.stopped = false;
        }

        // The half turn overrides even a stopped robot, as in the reference.
        self.wheels = if self.half_turn > 0 {
            self.half_turn -= 1;
            (self.params.wheel_speed, -self.params.wheel_speed)
        } else if self.stopped {
            (0.0, 0.0)
        } else {
            wheel_speeds(p.desired.angle(), &self.params)
        };

        // Saturating only so that a hand-made snapshot at u64::MAX cannot panic.
        self.steps = self.steps.saturating_add(1);
    }

    fn write(&self, tick: u64, out: &mut Command) {
        out.tick = tick;
        out.robot_id = self.robot_id;
        out._reserved = 0;
        out.distance_scanner = distance_scanner::Setting::new(ScannerDrive::Scenario);
        out.wheels.left_cm_s = self.wheels.0;
        out.wheels.right_cm_s = self.wheels.1;
        out.range_and_bearing.payload = self.message;
    }

    fn enter(&mut self, to: State, tick: u64) {
        if to != self.state {
            tracing::debug!(robot = self.robot_id, tick, from = %self.state, to = %to, "state transition");
            self.state = to;
        }
    }

    fn half_turn_ticks(&self) -> i32 {
        i32::try_from(self.params.half_turn_ticks).unwrap_or(i32::MAX)
    }

    /// The whole state, generator included ([`SNAPSHOT_LEN`] bytes, layout in `snapshot.rs`).
    pub fn snapshot(&self) -> [u8; SNAPSHOT_LEN] {
        snapshot::encode(self)
    }

    /// A controller that continues exactly where the one that wrote `snapshot` stopped.
    pub fn restore(
        robot_id: u32,
        params: &ControllerParams,
        snapshot: &[u8],
    ) -> Result<ChainController, SnapshotError> {
        snapshot::decode(robot_id, params, snapshot)
    }

    pub fn robot_id(&self) -> u32 {
        self.robot_id
    }

    pub fn state(&self) -> State {
        self.state
    }

    /// The study's "robots in chain" flag.
    pub fn in_chain(&self) -> bool {
        self.in_chain
    }

    /// `variable` as the last step left it, for the experiment's report.
    pub fn variable(&self, variable: ChainVariable) -> f64 {
        match variable {
            ChainVariable::State => f64::from(self.state.code()),
            ChainVariable::InChain => f64::from(u8::from(self.in_chain)),
        }
    }

    pub fn chain_id(&self) -> u16 {
        self.chain_id
    }

    pub fn spot_flag(&self) -> bool {
        self.spot_flag
    }

    pub fn is_stopped(&self) -> bool {
        self.stopped
    }

    /// Completed (not skipped) steps so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The last wheel command (left, right) in cm/s.
    pub fn wheels(&self) -> (f64, f64) {
        self.wheels
    }

    /// The last message broadcast.
    pub fn message(&self) -> [u8; range_and_bearing::PAYLOAD_BYTES] {
        self.message
    }
}

impl Controller for ChainController {
    fn new(setup: &Setup<'_>) -> Result<Self, ControllerError> {
        Ok(ChainController::new(
            setup.robot,
            setup.params,
            setup.run_seed,
        ))
    }

    fn restore(setup: &Setup<'_>, snapshot: &[u8]) -> Result<Self, ControllerError> {
        Ok(ChainController::restore(
            setup.robot,
            setup.params,
            snapshot,
        )?)
    }

    fn step(&mut self, frame: &SensorFrame, out: &mut Command) -> Result<(), ControllerError> {
        ChainController::step(self, frame, out);
        Ok(())
    }

    fn snapshot(&self, out: &mut Vec<u8>) -> Result<(), ControllerError> {
        out.extend_from_slice(&ChainController::snapshot(self));
        Ok(())
    }

    /// `state` (its code) and `in_chain` (0 or 1), as the chain study reads them.
    fn report(&self, name: &str) -> Option<f64> {
        ChainVariable::named(name).map(|v| self.variable(v))
    }
}
