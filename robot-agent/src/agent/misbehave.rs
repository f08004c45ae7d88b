//! Deliberate misbehaviour, for the tests of the world's input checks: the runner applies it
//! to every command after the controller's step, whatever the controller.

use clap::ValueEnum;
use protocol::Command;

/// Bad commands, sent on purpose so that tests can check that the world counts and survives
/// them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Misbehave {
    /// Answer with another tick's number.
    WrongTick,
    /// NaN and infinite wheel speeds.
    NanWheels,
    /// Wheel speeds far beyond the foot-bot's.
    HugeWheels,
    /// Claim to be another robot.
    WrongRobot,
    /// A snapshot whose length exceeds the limit.
    BadSnapshot,
}

impl Misbehave {
    /// Spoils robot `robot`'s command `out` in this way.
    pub fn apply(self, robot: u32, out: &mut Command) {
        match self {
            Misbehave::WrongTick => out.tick = out.tick.wrapping_add(1000),
            Misbehave::NanWheels => {
                out.left_cm_s = f64::NAN;
                out.right_cm_s = f64::INFINITY;
            }
            Misbehave::HugeWheels => {
                out.left_cm_s = 1e6;
                out.right_cm_s = -1e6;
            }
            Misbehave::WrongRobot => out.robot_id = robot + 1000,
            Misbehave::BadSnapshot => out.snapshot.len = u32::MAX,
        }
    }
}
