//! A controller of your own, complete: a random walk that turns away from obstacles seen by the
//! 24 proximity sensors. One file, its own `main`, run by the agent runner; `launch run
//! --agent-bin` makes it every robot's agent process:
//!
//!     cargo build --release -p robot-agent --example random_walk
//!     launch run --robots 20 --max-ticks 2000 --until never \
//!         --agent-bin target/release/examples/random_walk
//!
//! Walk: straight ahead at the scenario's `controller.wheel_speed`; each tick, with
//! probability 1 in 20, a turn on the spot of 5 to 24 ticks, left or right at random.
//! Avoid: when a proximity reading exceeds 0.1, turn on the spot away from the side the
//! readings are strongest on (front readings turn right), which overrides the walk.
//!
//! Every random number comes from the robot's own stream ([`Setup::rng`]), and the snapshot
//! holds the whole state (the turn under way and the generator), so a run is the same bit for
//! bit with `--kill ID@TICK --respawn` as without.

use std::process::ExitCode;

use protocol::devices::range_and_bearing;
use protocol::{Command, SensorFrame, state_code};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use robot_agent::{Controller, ControllerError, RngState, Setup, SnapshotError};
use zerocopy::little_endian::U32;
use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout, Unaligned};

/// A proximity reading above this is an obstacle.
const NEAR: f64 = 0.1;
/// Chance per tick of starting a random turn.
const TURN_CHANCE: f64 = 0.05;

/// The snapshot's layout version.
const FORMAT: u32 = 1;

/// The snapshot: little-endian and unaligned, so that any bytes of its length are a value of
/// it and `restore` only judges the fields.
#[repr(C)]
#[derive(FromBytes, IntoBytes, KnownLayout, Immutable, Unaligned)]
struct Snapshot {
    format: U32,
    /// Ticks of random turn left.
    turn_left: U32,
    /// 0 left, 1 right.
    turn_right: u8,
    zero: [u8; 7],
    rng: RngState,
}

pub struct RandomWalk {
    robot: u32,
    speed: f64,
    rng: ChaCha8Rng,
    /// Ticks of random turn left.
    turn_left: u32,
    /// The random turn's direction.
    turn_right: bool,
}

impl RandomWalk {
    /// Wheel speeds turning on the spot.
    fn spin(&self, right: bool) -> (f64, f64) {
        if right {
            (self.speed, -self.speed)
        } else {
            (-self.speed, self.speed)
        }
    }
}

impl Controller for RandomWalk {
    fn new(setup: &Setup<'_>) -> Result<Self, ControllerError> {
        let speed = setup.params.wheel_speed;
        if !(speed.is_finite() && speed > 0.0) {
            return Err(ControllerError::Setup(format!(
                "controller.wheel_speed {speed} is not a positive speed"
            )));
        }
        Ok(RandomWalk {
            robot: setup.robot,
            speed,
            rng: setup.rng(),
            turn_left: 0,
            turn_right: false,
        })
    }

    fn restore(setup: &Setup<'_>, snapshot: &[u8]) -> Result<Self, ControllerError> {
        let mut c = Self::new(setup)?;
        let s = Snapshot::ref_from_bytes(snapshot).map_err(|_| {
            SnapshotError::Malformed(format!(
                "length {} is not {}",
                snapshot.len(),
                size_of::<Snapshot>()
            ))
        })?;
        let format = s.format.get();
        if format != FORMAT {
            return Err(SnapshotError::Format {
                found: format,
                expected: FORMAT,
            }
            .into());
        }
        c.turn_left = s.turn_left.get();
        if c.turn_left >= 25 || s.turn_right > 1 || s.zero != [0; 7] {
            return Err(SnapshotError::Malformed("turn state out of range".into()).into());
        }
        c.turn_right = s.turn_right == 1;
        c.rng = s.rng.rng(setup.robot)?;
        Ok(c)
    }

    fn step(&mut self, frame: &SensorFrame, out: &mut Command) -> Result<(), ControllerError> {
        // Where the obstacles are: the readings summed as vectors in the robot's frame.
        let (mut y, mut nearest) = (0.0, 0.0f64);
        for p in &frame.proximity.sensors {
            y += p.value * p.angle.sin();
            nearest = nearest.max(p.value);
        }
        let wheels = if nearest > NEAR {
            // Obstacle on the left (y > 0) or dead ahead: turn right, else left.
            self.spin(y >= 0.0)
        } else if self.turn_left > 0 {
            self.turn_left -= 1;
            self.spin(self.turn_right)
        } else if self.rng.random_bool(TURN_CHANCE) {
            self.turn_left = self.rng.random_range(5..25);
            self.turn_right = self.rng.random_bool(0.5);
            self.spin(self.turn_right)
        } else {
            (self.speed, self.speed)
        };
        (out.wheels.left_cm_s, out.wheels.right_cm_s) = wheels;
        // Tell the neighbours who we are (byte 0, as the chain controller does).
        out.range_and_bearing.payload = [0; range_and_bearing::PAYLOAD_BYTES];
        out.range_and_bearing.payload[0] = self.robot as u8;
        Ok(())
    }

    /// To the chain study, always an explorer, never in the chain.
    fn report(&self, name: &str) -> Option<f64> {
        (name == "state").then_some(f64::from(state_code::EXPLORER))
    }

    fn snapshot(&self, out: &mut Vec<u8>) -> Result<(), ControllerError> {
        let s = Snapshot {
            format: FORMAT.into(),
            turn_left: self.turn_left.into(),
            turn_right: u8::from(self.turn_right),
            zero: [0; 7],
            rng: RngState::of(&self.rng),
        };
        out.extend_from_slice(s.as_bytes());
        Ok(())
    }
}

fn main() -> ExitCode {
    robot_agent::agent::run::<RandomWalk>()
}
