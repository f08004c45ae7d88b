//! The contract between a controller and the runners that drive it: the agent process
//! ([`crate::agent`]) and the in-process transport ([`crate::inproc`]).
//!
//! A controller is built once per robot from what the world hands every agent ([`Setup`]), or
//! restored from the snapshot of the last committed tick when its agent was restarted. Then a
//! runner calls [`Controller::step`] once per tick with the robot's sensor frame, and, when the
//! run may restart agents, [`Controller::snapshot`] after every step. Restoring from a
//! snapshot must continue bit for bit where the controller that wrote it stopped: that is what
//! keeps the digest of a run with `--kill ... --respawn` equal to the fault-free run's.
//!
//! Determinism is the controller's part of the bargain: given the same setup and the same
//! frames, it must write the same commands. So no wall clock, no thread scheduling and no
//! randomness but the robot's own stream ([`Setup::rng`]).

use protocol::{Command, ControllerParams, Report, ReportNames, SNAPSHOT_BYTES, SensorFrame};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use zerocopy::little_endian::{U64, U128};
use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout, Unaligned};

/// Robot `i` draws from ChaCha8 stream `CONTROLLER_STREAM_BASE + i` of the run seed. The base
/// keeps the controllers' streams clear of small stream numbers that world-side generators
/// seeded from the same run seed are likely to use.
pub const CONTROLLER_STREAM_BASE: u64 = 1 << 32;

/// What a controller is built from: the same for a first start and a restart, and the same in
/// process and in an agent process (where the world hands it over at the join, so that an
/// agent never reads a scenario file and cannot disagree with the world).
#[derive(Clone, Copy, Debug)]
pub struct Setup<'a> {
    /// This robot's id, 1..=N.
    pub robot: u32,
    /// The scenario's `[controller]` table (the chain controller's parameters; another
    /// controller may use what it likes of them, `wheel_speed` say, or nothing).
    pub params: &'a ControllerParams,
    /// The run seed.
    pub run_seed: u64,
    /// What a Lua controller is made from, for a run with one (the scenario's `[lua]` table):
    /// its script, working folder, id prefix, parameters and clock. Every other controller
    /// has `None` and ignores it.
    pub lua: Option<&'a protocol::lua::LuaSettings>,
}

impl Setup<'_> {
    /// The ChaCha8 stream of the run seed that is this robot's alone
    /// ([`CONTROLLER_STREAM_BASE`] + robot id): the one source of randomness a controller
    /// may use. [`RngState`] stores it in a snapshot.
    pub fn rng(&self) -> ChaCha8Rng {
        let mut rng = ChaCha8Rng::seed_from_u64(self.run_seed);
        rng.set_stream(stream_of(self.robot));
        rng
    }
}

/// Robot `robot`'s random stream number.
pub(crate) fn stream_of(robot: u32) -> u64 {
    CONTROLLER_STREAM_BASE + u64::from(robot)
}

/// Why a snapshot cannot be restored from. A snapshot comes back through shared memory that
/// any process of the run can write, so a controller must check every byte it reads and
/// refuse what no run could have produced, never panic.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SnapshotError {
    #[error("snapshot is empty")]
    Empty,
    #[error("snapshot format {found} is not the controller's format {expected}")]
    Format { found: u32, expected: u32 },
    #[error("snapshot is malformed: {0}")]
    Malformed(String),
}

/// What can go wrong in a controller; a runner reports it with the robot and the tick, and
/// the robot's agent ends (the world then counts the robot as failed).
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    /// The controller cannot run with this setup (parameters it cannot use, a script that
    /// does not load).
    #[error("cannot set up the controller: {0}")]
    Setup(String),
    /// [`Controller::restore`] refused the snapshot.
    #[error("cannot restore the controller: {0}")]
    Restore(#[from] SnapshotError),
    /// [`Controller::step`] failed (a script error, say).
    #[error("the controller's step failed at tick {tick}: {reason}")]
    Step { tick: u64, reason: String },
    /// [`Controller::snapshot`] failed.
    #[error("the controller's snapshot failed: {0}")]
    Snapshot(String),
    /// The snapshot is longer than a run may store ([`SNAPSHOT_BYTES`]).
    #[error(
        "the controller's snapshot of {len} bytes exceeds the limit of {SNAPSHOT_BYTES} bytes \
         (protocol::SNAPSHOT_BYTES)"
    )]
    SnapshotTooLarge { len: usize },
}

/// One robot's controller. Implement it, then run it with [`crate::agent::run`] (one process
/// per robot, `launch run --agent-bin`) or [`crate::inproc::run`] (every robot in one
/// process). See `docs/controllers.md` and `examples/random_walk.rs`.
///
/// [`Controller::new`] and [`Controller::restore`] are the constructors (`Self: Sized`, so
/// that the other methods can be called through a `Box<dyn Controller>`, which is how the
/// agent runner holds it).
pub trait Controller {
    /// A controller for a robot's first tick.
    fn new(setup: &Setup<'_>) -> Result<Self, ControllerError>
    where
        Self: Sized;

    /// The controller that wrote `snapshot` (with [`Controller::snapshot`]) after its last
    /// step, for a restarted agent: the next [`Controller::step`] must write exactly what the
    /// dead controller's next step would have. `snapshot` is untrusted input (see
    /// [`SnapshotError`]); it is empty when the dead controller's snapshot was.
    fn restore(setup: &Setup<'_>, snapshot: &[u8]) -> Result<Self, ControllerError>
    where
        Self: Sized;

    /// One tick: reads `frame` (the robot's sensors at tick `frame.tick`) and sets the
    /// actuators in `out`: one setting per device (wheel speeds in cm/s, the 10-byte
    /// range-and-bearing message, the scanner's drive). The variables the experiment reads
    /// are [`Controller::report`]'s.
    ///
    /// `out` holds the previous tick's command (an idle one before the first step, and after
    /// a restart), with `tick` and `robot_id` already set for this tick by the runner: as
    /// ARGoS actuators, what the step leaves alone persists. Leave `snapshot` and `timing`
    /// to the runner.
    fn step(&mut self, frame: &SensorFrame, out: &mut Command) -> Result<(), ControllerError>;

    /// Appends the controller's whole state after its last step to `out` (empty when it is
    /// called), generator included ([`RngState`]): what [`Controller::restore`] continues
    /// from. At most [`SNAPSHOT_BYTES`]. A controller without state writes nothing.
    ///
    /// The agent runner calls it after every step (the world keeps the snapshot of the last
    /// committed tick to restart the robot from); the in-process runner only when a fault
    /// schedule restarts the robot.
    fn snapshot(&self, out: &mut Vec<u8>) -> Result<(), ControllerError>;

    /// The variable `name` as the last step left it, for the run's experiment, which names
    /// the variables it reads (the chain study: `state`, the state code, and `in_chain`);
    /// `None` when the controller has no such variable (the experiment reads 0).
    fn report(&self, _name: &str) -> Option<f64> {
        None
    }

    /// The variables `names` as the last step left them: [`Controller::report`] of each
    /// named slot. A controller that reports every step resolves its setup's names once
    /// ([`protocol::ReportSlots`]) and answers from that table instead, so that no name is
    /// read per step.
    fn write_report(&self, names: &ReportNames) -> Report {
        Report::answer(names, |name| self.report(name))
    }

    /// The answer to frame 0, the world before its first step: what the controller's
    /// initialisation set, which acts during tick 1, as what an ARGoS script sets in `init`
    /// does. Called instead of [`Controller::step`], with `out` idle; the default leaves it
    /// so (a Rust controller starts acting at its first step) and reports nothing.
    fn first(
        &mut self,
        _frame: &SensorFrame,
        _names: &ReportNames,
        _out: &mut Command,
    ) -> Result<(), ControllerError> {
        Ok(())
    }

    /// [`Controller::step`], then the variables `names` (the experiment's,
    /// `setup.params.report`) into `out.report`: a runner's answer to every frame after
    /// frame 0.
    fn step_reporting(
        &mut self,
        frame: &SensorFrame,
        names: &ReportNames,
        out: &mut Command,
    ) -> Result<(), ControllerError> {
        self.step(frame, out)?;
        out.report = self.write_report(names);
        Ok(())
    }

    /// What every runner calls for a frame, `out.tick` set to its tick:
    /// [`Controller::first`] for tick 0, [`Controller::step_reporting`] for the others.
    fn answer(
        &mut self,
        frame: &SensorFrame,
        names: &ReportNames,
        out: &mut Command,
    ) -> Result<(), ControllerError> {
        if protocol::is_step(out.tick) {
            self.step_reporting(frame, names, out)
        } else {
            self.first(frame, names, out)
        }
    }
}

/// A [`ChaCha8Rng`]'s whole state as 56 little-endian bytes: seed (32), stream (8) and word
/// position (16). Restoring is O(1), however many numbers were drawn. Any 56 bytes are a
/// value of it; [`RngState::rng`] says whether they are a generator this robot can have.
#[repr(C)]
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, FromBytes, IntoBytes, KnownLayout, Immutable, Unaligned,
)]
pub struct RngState {
    seed: [u8; 32],
    stream: U64,
    word_pos: U128,
}

const _: () = assert!(size_of::<RngState>() == RngState::LEN);

impl RngState {
    pub const LEN: usize = 56;

    /// `rng`'s state.
    pub fn of(rng: &ChaCha8Rng) -> RngState {
        RngState {
            seed: rng.get_seed(),
            stream: rng.get_stream().into(),
            word_pos: rng.get_word_pos().into(),
        }
    }

    /// The generator stored here, which must be robot `robot`'s stream (a snapshot of another
    /// robot, or a forged one, is refused).
    pub fn rng(&self, robot: u32) -> Result<ChaCha8Rng, SnapshotError> {
        let stream = self.stream.get();
        if stream != stream_of(robot) {
            return Err(SnapshotError::Malformed(format!(
                "random stream {stream} is not robot {robot}'s"
            )));
        }
        let word_pos = self.word_pos.get();
        // ChaCha8's word position is a 68-bit number; anything above would not round-trip.
        if word_pos >= 1 << 68 {
            return Err(SnapshotError::Malformed(
                "random word position beyond 2^68".into(),
            ));
        }
        let mut rng = ChaCha8Rng::from_seed(self.seed);
        rng.set_stream(stream);
        rng.set_word_pos(word_pos);
        Ok(rng)
    }
}

/// The controller that does nothing: wheels stopped, a silent message, no state. The IPC
/// floor of `launch bench` (the same lockstep with no thinking).
#[derive(Clone, Debug)]
pub struct NullController {
    robot: u32,
}

impl Controller for NullController {
    fn new(setup: &Setup<'_>) -> Result<Self, ControllerError> {
        Ok(NullController { robot: setup.robot })
    }

    fn restore(setup: &Setup<'_>, _snapshot: &[u8]) -> Result<Self, ControllerError> {
        Self::new(setup)
    }

    fn step(&mut self, frame: &SensorFrame, out: &mut Command) -> Result<(), ControllerError> {
        *out = Command::idle(self.robot);
        out.tick = frame.tick;
        Ok(())
    }

    fn snapshot(&self, _out: &mut Vec<u8>) -> Result<(), ControllerError> {
        Ok(())
    }
}
