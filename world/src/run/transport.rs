//! How frames reach controllers and commands come back: the [`Transport`] the lockstep loop
//! drives (in process, shared memory with agent processes, other hosts), and what it reports
//! of the robots it loses.

use protocol::{Command, SensorFrame};
use serde::{Deserialize, Serialize};

use crate::run::result::{FaultRecord, LossCause, NetworkIssues};

/// A robot the transport found lost during an exchange.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotLoss {
    pub robot: u32,
    pub cause: LossCause,
    /// Wall time from the fault (or the frame's publication) to its detection, when known.
    pub detection_ms: Option<f64>,
}

#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    #[error("transport failed: {0}")]
    Failed(String),
    /// A stop was asked for (a signal) while the exchange could not finish (a controller that
    /// does not return): the run ends as interrupted after the last tick computed, as if the
    /// stop had come before this exchange.
    #[error("interrupted during the exchange")]
    Interrupted,
}

/// How frames reach controllers and commands come back.
pub trait Transport {
    /// `"inproc"` or `"shm"`, as in the run's report.
    fn name(&self) -> &'static str;

    /// Called once per tick before the exchange: the transport's chance to inject scheduled
    /// faults. Returns robots lost by them (the in-process transport marks a kill at once).
    fn before_exchange(&mut self, _tick: u64) -> Vec<RobotLoss> {
        Vec::new()
    }

    /// A growing prefix `ready` of tick `tick`'s frames is final while the world still senses
    /// the rest: a transport may send those frames now, so that their robots think while the
    /// world works on. `live` is who gets a frame, as at the exchange that follows, unless
    /// [`Transport::before_exchange`] injects a fault at this tick (a transport that injects
    /// faults sends nothing early at such ticks).
    fn early_frames(
        &mut self,
        _tick: u64,
        _ready: &[SensorFrame],
        _live: &[bool],
    ) -> Result<(), TransportError> {
        Ok(())
    }

    /// Delivers `frames` (all of tick `tick`) to every robot with `live[i]` and fills
    /// `commands[i]` with robot `i + 1`'s answer. Returns the robots found dead or
    /// unresponsive; their commands are ignored from now on.
    fn exchange(
        &mut self,
        tick: u64,
        frames: &[SensorFrame],
        live: &[bool],
        commands: &mut [Command],
    ) -> Result<Vec<RobotLoss>, TransportError>;

    /// Faults that cost no robot (kills survived by `--respawn`), for the fault log; taken
    /// once, when the run ends.
    fn fault_notes(&mut self) -> Vec<FaultRecord> {
        Vec::new()
    }

    /// Messages from the network refused during the run (transports over a network only).
    fn network_issues(&self) -> Option<NetworkIssues> {
        None
    }
}
