//! One robot's Lua controller behind the [`Controller`] trait, for the agent runner: what
//! `robot-agent --controller lua` runs.

use protocol::{Command, SensorFrame};

use super::{LuaConfig, LuaController};
use crate::{Controller, ControllerError, Setup};

/// A [`LuaController`] as a [`Controller`]. Its configuration (the script, its working folder
/// and parameters) is not in [`Setup`], so it is made with [`LuaRobot::build`], the agent
/// runner's build function; the trait's own constructors refuse.
///
/// Snapshots cost a walk of the script's data, so they are taken only when asked for (a run
/// that restarts agents, `robot-agent --lua-snapshots`); otherwise [`Controller::snapshot`]
/// writes nothing, and a restart from that empty snapshot is refused.
#[derive(Debug)]
pub struct LuaRobot {
    lua: LuaController,
    snapshots: bool,
}

impl LuaRobot {
    /// Robot `setup.robot`'s controller from the run's `template` (any robot id and seed in
    /// it are replaced by the setup's): new, or restored from `resume`. An empty snapshot is
    /// one taken before the first step: the controller starts afresh, as in process
    /// ([`super::LuaSwarm::respawn`]).
    pub fn build(
        template: &LuaConfig,
        setup: &Setup<'_>,
        resume: Option<&[u8]>,
        snapshots: bool,
    ) -> Result<LuaRobot, ControllerError> {
        let mut cfg = template.for_robot(setup.robot, setup.run_seed);
        cfg.rig = setup.params.rig;
        cfg.report = setup.params.report;
        let lua = match resume {
            Some(bytes) if !bytes.is_empty() => LuaController::restore(&cfg, bytes)?,
            _ => LuaController::new(&cfg)?,
        };
        Ok(LuaRobot { lua, snapshots })
    }

    pub fn controller(&self) -> &LuaController {
        &self.lua
    }
}

fn needs_script() -> ControllerError {
    ControllerError::Setup(
        "a Lua controller is made from its script: use robot_agent::lua::LuaRobot::build".into(),
    )
}

impl Controller for LuaRobot {
    fn new(_setup: &Setup<'_>) -> Result<Self, ControllerError> {
        Err(needs_script())
    }

    fn restore(_setup: &Setup<'_>, _snapshot: &[u8]) -> Result<Self, ControllerError> {
        Err(needs_script())
    }

    fn step(&mut self, frame: &SensorFrame, out: &mut Command) -> Result<(), ControllerError> {
        Ok(self.lua.step(frame, out)?)
    }

    fn report(&self, name: &str) -> Option<f64> {
        self.lua.report(name)
    }

    fn snapshot(&self, out: &mut Vec<u8>) -> Result<(), ControllerError> {
        if self.snapshots {
            out.extend_from_slice(&self.lua.snapshot()?);
        }
        Ok(())
    }
}

/// ARGoS calls `destroy` when the robot goes; so does the end of its agent.
impl Drop for LuaRobot {
    fn drop(&mut self) {
        if let Err(e) = self.lua.destroy() {
            tracing::warn!(robot = self.lua.robot_id(), "{e}");
        }
    }
}
