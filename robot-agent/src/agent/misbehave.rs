//! Deliberate misbehaviour, for the tests of the world's input checks: the runner applies it
//! to every command after the controller's step, whatever the controller.

use protocol::Command;

pub use protocol::agent::Misbehave;

/// Spoils robot `robot`'s command `out` in the way `how` says.
pub fn apply(how: Misbehave, robot: u32, out: &mut Command) {
    match how {
        Misbehave::WrongTick => out.tick = out.tick.wrapping_add(1000),
        Misbehave::NanWheels => {
            out.wheels.left_cm_s = f64::NAN;
            out.wheels.right_cm_s = f64::INFINITY;
        }
        Misbehave::HugeWheels => {
            out.wheels.left_cm_s = 1e6;
            out.wheels.right_cm_s = -1e6;
        }
        Misbehave::WrongRobot => out.robot_id = robot + 1000,
        Misbehave::BadSnapshot => out.snapshot.len = u32::MAX,
    }
}
