//! The chain-formation controller of SPEC section 4: sense, think, act once per tick, identical
//! in every robot. The public API below is the contract with the runners (the in-process oracle
//! and the agent binary), which must get bit-identical commands from it.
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

use protocol::{Command, ControllerParams, ControllerSnapshot, RAB_PAYLOAD_BYTES, SensorFrame};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

pub use act::{EdgeAction, edge_action, wheel_speeds};
pub use sense::{
    Heard, NEST_GREY_MAX, NEST_GREY_MIN, Neighbourhood, Position, Vec2, classify_ground,
    obstacle_term, scanner_repulsion,
};
pub use snapshot::{SNAPSHOT_FORMAT, SNAPSHOT_LEN};

use act::EdgeAction as Edge;
use think::Percept;

/// Robot `i` draws from ChaCha8 stream `CONTROLLER_STREAM_BASE + i` of the run seed. The base
/// keeps the controllers' streams clear of small stream numbers that world-side generators
/// seeded from the same run seed are likely to use.
pub const CONTROLLER_STREAM_BASE: u64 = 1 << 32;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SnapshotError {
    #[error("snapshot is empty")]
    Empty,
    #[error("snapshot format {found} is not the controller's format {expected}")]
    Format { found: u32, expected: u32 },
    #[error("snapshot is malformed: {0}")]
    Malformed(String),
}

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

#[derive(Clone, Debug)]
pub struct Controller {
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
    message: [u8; RAB_PAYLOAD_BYTES],
}

impl Controller {
    /// A controller for robot `robot_id` in a run seeded with `run_seed`; its random stream is
    /// derived from both.
    pub fn new(robot_id: u32, params: &ControllerParams, run_seed: u64) -> Controller {
        let mut rng = ChaCha8Rng::seed_from_u64(run_seed);
        rng.set_stream(Self::stream(robot_id));
        Controller {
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
            message: [0; RAB_PAYLOAD_BYTES],
        }
    }

    fn stream(robot_id: u32) -> u64 {
        CONTROLLER_STREAM_BASE + u64::from(robot_id)
    }

    /// Sense, think, act for one tick: reads `frame` and writes every field of `out` (tick,
    /// robot id, wheels, message, reported state and in_chain flag, and the snapshot of the
    /// state after this step). Timing fields are left alone. An agent sends the snapshot
    /// every tick because the world keeps it to restart the robot from if the agent dies.
    pub fn step(&mut self, frame: &SensorFrame, out: &mut Command) {
        self.step_without_snapshot(frame, out);
        out.snapshot = self.snapshot();
    }

    /// As [`Self::step`], but `out` carries no snapshot (its length is set to 0): for a runner
    /// that holds the controller itself and takes [`Self::snapshot`] only when it needs one,
    /// as the in-process transport does. The command is otherwise the same bit for bit.
    pub fn step_without_snapshot(&mut self, frame: &SensorFrame, out: &mut Command) {
        let mut percept = Percept {
            tick: frame.tick,
            position: classify_ground(&frame.ground),
            heard: Neighbourhood::parse(frame.rab(), self.params.rab_range),
            messages: frame.rab(),
            desired: Vec2::from_polar(1.0, 0.0),
            repulsion: scanner_repulsion(frame.scanner_short(), frame.scanner_long(), &self.params),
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
        self.message = [0; RAB_PAYLOAD_BYTES];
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
                p.desired += obstacle_term(&frame.proximity, self.params.obstacle_gain);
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
        out.state = self.state.code();
        out.in_chain = u8::from(self.in_chain);
        out._reserved = [0; 2];
        out.left_cm_s = self.wheels.0;
        out.right_cm_s = self.wheels.1;
        out.rab_payload = self.message;
        out._reserved2 = [0; 6];
        out.snapshot.len = 0;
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

    /// The whole state, generator included.
    pub fn snapshot(&self) -> ControllerSnapshot {
        snapshot::encode(self)
    }

    /// A controller that continues exactly where the one that wrote `snapshot` stopped.
    pub fn restore(
        robot_id: u32,
        params: &ControllerParams,
        snapshot: &ControllerSnapshot,
    ) -> Result<Controller, SnapshotError> {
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
    pub fn message(&self) -> [u8; RAB_PAYLOAD_BYTES] {
        self.message
    }
}
