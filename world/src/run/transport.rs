//! How frames reach controllers and commands come back: the one list of transports
//! ([`TransportKind`], for the command line, results, batch rows and traces), the
//! [`Transport`] the lockstep loop drives, and what it reports of the robots it loses.

use protocol::{Command, SensorFrame};
use serde::{Deserialize, Serialize};

use crate::run::result::{FaultRecord, LossCause, NetworkIssues};
use crate::sim::limits::{MAX_AGENT_ROBOTS, MAX_ROBOTS};

/// Where a run's controllers run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum TransportKind {
    /// Every controller in the launcher's process (the oracle; `robot_agent::inproc`).
    Inproc,
    /// A world server and one robot-agent process per robot over iceoryx2 shared memory
    /// (`crate::server::ShmTransport`).
    Shm,
    /// A world server and agents on other hosts, over Zenoh (`crate::server::hosts`). Not a
    /// `--transport` value: `--hosts FILE` sends a distributed run's agents there.
    #[cfg_attr(feature = "clap", value(skip))]
    Hosts,
}

impl TransportKind {
    /// The name in results, batch rows and traces (the command line's and serde's too).
    pub fn name(self) -> &'static str {
        match self {
            TransportKind::Inproc => "inproc",
            TransportKind::Shm => "shm",
            TransportKind::Hosts => "hosts",
        }
    }

    /// Whether the controllers run in agent processes.
    pub fn distributed(self) -> bool {
        self != TransportKind::Inproc
    }

    /// Most robots a run over this transport holds, and the constant's name: in process the
    /// scenario's own bound (memory), with agent processes the bound of one process per robot.
    pub fn max_robots(self) -> (u32, &'static str) {
        if self.distributed() {
            (MAX_AGENT_ROBOTS, "MAX_AGENT_ROBOTS")
        } else {
            (MAX_ROBOTS, "MAX_ROBOTS")
        }
    }

    /// Refuses more robots than the transport holds, naming the limit and the transport, before
    /// any process starts or any memory is taken for them.
    pub fn check_robots(self, robots: u32) -> Result<(), String> {
        let (limit, name) = self.max_robots();
        if robots <= limit {
            return Ok(());
        }
        let how = match self {
            TransportKind::Inproc => "a run in process (--transport inproc) holds",
            TransportKind::Shm => {
                "a run with one agent process per robot on this host (--transport shm) holds"
            }
            TransportKind::Hosts => "a run with one agent process per robot across hosts holds",
        };
        let inproc = if self.distributed() {
            format!("; in process (--transport inproc) the limit is {MAX_ROBOTS}")
        } else {
            String::new()
        };
        Err(format!(
            "robots.count: {robots} robots exceed the limit of {limit} {how} \
             (world::sim::limits::{name}{inproc})"
        ))
    }
}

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
    /// The name in the run's report: a [`TransportKind`]'s.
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A result's name, serde's and (where it is one) the command line's are the same.
    #[test]
    fn one_name_everywhere() {
        for kind in [
            TransportKind::Inproc,
            TransportKind::Shm,
            TransportKind::Hosts,
        ] {
            let serde = serde_json::to_value(kind).unwrap();
            assert_eq!(serde.as_str(), Some(kind.name()));
            #[cfg(feature = "clap")]
            {
                use clap::ValueEnum;
                let flag = kind.to_possible_value().map(|v| v.get_name().to_string());
                match kind {
                    TransportKind::Hosts => assert_eq!(flag, None),
                    _ => assert_eq!(flag.as_deref(), Some(kind.name())),
                }
            }
        }
    }

    /// Each transport holds its own count of robots, and a refusal names the count, the limit,
    /// the constant and the transport.
    #[test]
    fn each_transport_refuses_past_its_own_limit() {
        assert_eq!(TransportKind::Inproc.check_robots(MAX_ROBOTS), Ok(()));
        assert_eq!(TransportKind::Shm.check_robots(MAX_AGENT_ROBOTS), Ok(()));
        let e = TransportKind::Inproc
            .check_robots(MAX_ROBOTS + 1)
            .unwrap_err();
        for w in [
            "robots.count",
            "200001",
            "limit of 200000",
            "--transport inproc",
            "MAX_ROBOTS",
        ] {
            assert!(e.contains(w), "no `{w}` in: {e}");
        }
        let e = TransportKind::Shm.check_robots(100_000).unwrap_err();
        for w in [
            "100000",
            "limit of 10000 ",
            "--transport shm",
            "MAX_AGENT_ROBOTS",
            "200000",
        ] {
            assert!(e.contains(w), "no `{w}` in: {e}");
        }
        let e = TransportKind::Hosts
            .check_robots(MAX_AGENT_ROBOTS + 1)
            .unwrap_err();
        assert!(
            e.contains("across hosts") && e.contains("MAX_AGENT_ROBOTS"),
            "{e}"
        );
    }
}
