//! One robot's Lua controller behind the [`Controller`] trait, for the agent runner: what
//! `robot-agent --controller lua` runs.

use protocol::{Command, ReportNames, SensorFrame};

use super::{LuaConfig, LuaController};
use crate::{Controller, ControllerError, Setup};

/// A [`LuaController`] as a [`Controller`], made from the run's Lua settings the world hands
/// over with the rest of the [`Setup`] ([`Setup::lua`]): its script, working folder and
/// parameters.
///
/// Snapshots cost a walk of the script's data, so they are taken only when the settings ask
/// for them (a run that restarts agents, [`protocol::lua::LuaSettings::snapshots`]); otherwise
/// [`Controller::snapshot`] writes nothing, and a restart from that empty snapshot starts the
/// script afresh.
#[derive(Debug)]
pub struct LuaRobot {
    lua: LuaController,
    snapshots: bool,
}

impl LuaRobot {
    /// Robot `setup.robot`'s controller from its entry in the run's Lua settings in `setup`
    /// (a robot without one is refused): new, or
    /// restored from `resume`. An empty snapshot is one taken before the first step: the
    /// controller starts afresh, as in process ([`super::LuaSwarm::respawn`]).
    pub fn build(setup: &Setup<'_>, resume: Option<&[u8]>) -> Result<LuaRobot, ControllerError> {
        let settings = setup.lua.ok_or_else(|| {
            ControllerError::Setup(
                "a Lua controller is made from the run's Lua settings, and this run has none \
                 (its scenario has no [lua] table)"
                    .into(),
            )
        })?;
        let mut cfg = LuaConfig::from_settings(settings, setup.robot)
            .map_err(ControllerError::Setup)?
            .for_robot(setup.robot, setup.run_seed);
        cfg.rig = setup.params.rig;
        cfg.report = setup.params.report;
        let lua = match resume {
            Some(bytes) if !bytes.is_empty() => LuaController::restore(&cfg, bytes)?,
            _ => LuaController::new(&cfg)?,
        };
        Ok(LuaRobot {
            lua,
            snapshots: settings.snapshots,
        })
    }

    pub fn controller(&self) -> &LuaController {
        &self.lua
    }
}

impl Controller for LuaRobot {
    fn new(setup: &Setup<'_>) -> Result<Self, ControllerError> {
        LuaRobot::build(setup, None)
    }

    fn restore(setup: &Setup<'_>, snapshot: &[u8]) -> Result<Self, ControllerError> {
        LuaRobot::build(setup, Some(snapshot))
    }

    fn step(&mut self, frame: &SensorFrame, out: &mut Command) -> Result<(), ControllerError> {
        Ok(self.lua.step(frame, out)?)
    }

    /// [`LuaController::step`] writes the report with the command, of the setup's names
    /// (`setup.params.report`, the names every runner passes), so it is not read twice.
    fn step_reporting(
        &mut self,
        frame: &SensorFrame,
        _names: &ReportNames,
        out: &mut Command,
    ) -> Result<(), ControllerError> {
        Ok(self.lua.step(frame, out)?)
    }

    /// What `init` set, with the report after it ([`LuaController::first`]).
    fn first(
        &mut self,
        frame: &SensorFrame,
        _names: &ReportNames,
        out: &mut Command,
    ) -> Result<(), ControllerError> {
        Ok(self.lua.first(frame, out)?)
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
