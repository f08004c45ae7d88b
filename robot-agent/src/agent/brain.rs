//! What answers a frame: the real controller, a controller that does nothing (the IPC floor of
//! the benchmark: the same lockstep with no thinking), and deliberate misbehaviour for the
//! tests of the world's input checks.

use protocol::agent::{ControllerKind, Misbehave};
use protocol::{Command, ControllerSnapshot, SensorFrame};

use robot_agent::Controller;

use super::{AgentError, Welcome};

pub struct Brain {
    robot: u32,
    controller: Option<Controller>,
    misbehave: Option<Misbehave>,
}

impl Brain {
    pub fn new(
        robot: u32,
        kind: ControllerKind,
        welcome: &Welcome,
        misbehave: Option<Misbehave>,
    ) -> Result<Brain, AgentError> {
        let controller = match (kind, &welcome.resume) {
            (ControllerKind::Null, _) => None,
            (ControllerKind::Chain, None) => {
                Some(Controller::new(robot, &welcome.params, welcome.run_seed))
            }
            (ControllerKind::Chain, Some((tick, snapshot))) => Some(
                Controller::restore(robot, &welcome.params, snapshot).map_err(|e| {
                    AgentError::Setup(format!("cannot resume robot {robot} at tick {tick}: {e}"))
                })?,
            ),
        };
        Ok(Brain {
            robot,
            controller,
            misbehave,
        })
    }

    /// Writes every field of `out` but the timing.
    pub fn step(&mut self, frame: &SensorFrame, out: &mut Command) {
        match &mut self.controller {
            Some(c) => c.step(frame, out),
            None => {
                *out = Command::idle(self.robot);
                out.tick = frame.tick;
            }
        }
        match self.misbehave {
            None => {}
            Some(Misbehave::WrongTick) => out.tick = out.tick.wrapping_add(1000),
            Some(Misbehave::NanWheels) => {
                out.left_cm_s = f64::NAN;
                out.right_cm_s = f64::INFINITY;
            }
            Some(Misbehave::HugeWheels) => {
                out.left_cm_s = 1e6;
                out.right_cm_s = -1e6;
            }
            Some(Misbehave::WrongRobot) => out.robot_id = self.robot + 1000,
            Some(Misbehave::BadSnapshot) => {
                out.snapshot = ControllerSnapshot {
                    len: u32::MAX,
                    ..out.snapshot
                }
            }
        }
    }
}
