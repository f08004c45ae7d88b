//! What a run reports: the result every runner writes ([`RunResult`]), its fault log and the
//! network's refused messages. The key names are a public interface (scripts read the JSON).

use serde::{Deserialize, Serialize};

use crate::experiment::ExperimentKind;
use crate::experiment::chain::Outage;
use crate::sim::CommandIssues;

/// Why a robot stopped taking part.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LossCause {
    /// Its agent process died (killed, crashed or exited).
    Died,
    /// Its agent did not answer within the deadline.
    Unresponsive,
    /// A scheduled kill in the in-process transport.
    Killed,
    /// A kill survived by `--respawn`: a new agent took over from the last committed
    /// snapshot and the robot carried on. Logged as a fault, never returned as a loss.
    Respawned,
    /// Its slot in the run's control block held values no agent of this protocol writes (a
    /// join state, pid or tick the world never gave it), or its agent's claimed pid did not
    /// check out; the world's log says which value.
    CorruptSlot,
    /// Its host's bridge went away (the process ended and its Zenoh session with it): every
    /// robot of the host fails at once. A link that goes quiet instead makes its robots
    /// unresponsive at the deadline.
    HostLost,
}

/// One entry of the run's fault log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FaultRecord {
    pub tick: u64,
    pub robot: u32,
    pub kind: LossCause,
    pub detection_ms: Option<f64>,
    /// What the robot's controller said when it failed (a script's error and its traceback),
    /// when it said anything: attached by the runner, which hears the controller.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detail: Option<String>,
}

/// Everything a run reports. The key names are a public interface (scripts read the JSON):
/// add keys, never rename them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    pub transport: String,
    pub scenario: String,
    pub variant: String,
    pub seed: u64,
    pub robots: u32,
    pub ticks: u64,
    pub max_ticks: u64,
    /// What the run studied (`crate::experiment`): the figures from `completed` to `outages`
    /// are the chain study's, and false, null, 0 and empty for an experiment without them.
    /// Left out when it is the chain study, as in the results written before the choice.
    #[serde(default, skip_serializing_if = "ExperimentKind::is_default")]
    pub experiment: ExperimentKind,
    pub completed: bool,
    pub completion_tick: Option<u64>,
    pub connected_completion_tick: Option<u64>,
    pub first_target_tick: Option<u64>,
    /// Robots with the in_chain flag at completion (at the end when not completed).
    pub robots_in_chain: u32,
    pub failed_robots: u32,
    /// Ids of robots in chain that have failed: a chain with a dead member is broken.
    pub failed_in_chain: Vec<u32>,
    /// Each loss of the connection after connected completion, and when it came back: the
    /// chain's repair times.
    #[serde(default)]
    pub outages: Vec<Outage>,
    pub faults: Vec<FaultRecord>,
    pub command_issues: CommandIssues,
    /// Messages from other hosts that were refused (runs across hosts only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub network_issues: Option<NetworkIssues>,
    /// Stopped early by a signal: the figures are those of the last tick computed.
    pub interrupted: bool,
    /// Every robot had failed by this tick (the last failure's): a run with nothing alive
    /// stops there, since no tick after it could change anything but the tick count. The
    /// launcher reports it as an error after the result, quoting the first failure.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub all_failed_tick: Option<u64>,
    pub digest: String,
    /// What loop functions in Lua wrote (`crate::experiment::lua`): rows, metrics, fault.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loop_functions: Option<crate::experiment::lua::LoopOutput>,
    pub wall_s: f64,
    pub ticks_per_s: f64,
}

/// Messages from the network that the world refused, by reason (runs across hosts only):
/// each one counted, none of them applied.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct NetworkIssues {
    /// Did not decode: not a message of the protocol, truncated, a count beyond its limit.
    pub undecodable: u64,
    /// Longer than any message its sender may send.
    pub too_large: u64,
    /// From a host the plan does not name, or whose key and head disagree.
    pub unknown_host: u64,
    /// For another run, or from another epoch of the host than the one admitted (a bridge
    /// restarted behind the world's back).
    pub other_run: u64,
    /// For a tick other than the one awaited: late answers after a deadline among them.
    pub wrong_tick: u64,
    /// From a host already lost, or a bridge that tried to join once the run had started.
    pub from_lost_host: u64,
    /// Decoded, but not what the world awaited: a message of the wrong kind, or answers that
    /// do not match the frames sent (a robot missing, twice, or not the host's).
    pub malformed: u64,
}

impl NetworkIssues {
    pub fn total(&self) -> u64 {
        self.undecodable
            + self.too_large
            + self.unknown_host
            + self.other_run
            + self.wrong_tick
            + self.from_lost_host
            + self.malformed
    }
}
