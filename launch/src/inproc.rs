//! The in-process transport: every controller runs in this process, called in robot-id order.
//! It is the oracle that a distributed run must equal bit for bit.

use protocol::{Command, ControllerParams, SensorFrame};
use robot_agent::Controller;
use world::session::{RobotLoss, Transport, TransportError};

pub struct InprocTransport {
    controllers: Vec<Controller>,
}

impl InprocTransport {
    pub fn new(robots: u32, params: &ControllerParams, seed: u64) -> InprocTransport {
        InprocTransport {
            controllers: (1..=robots)
                .map(|id| Controller::new(id, params, seed))
                .collect(),
        }
    }
}

impl Transport for InprocTransport {
    fn name(&self) -> &'static str {
        "inproc"
    }

    fn exchange(
        &mut self,
        _tick: u64,
        frames: &[SensorFrame],
        live: &[bool],
        commands: &mut [Command],
    ) -> Result<Vec<RobotLoss>, TransportError> {
        for (i, controller) in self.controllers.iter_mut().enumerate() {
            if live[i] {
                controller.step(&frames[i], &mut commands[i]);
            }
        }
        Ok(Vec::new())
    }
}
