//! The fault flags (`--kill`, `--hang`, `--resume`, `--chaos`, `--kill-world`, `--respawn`,
//! `--deadline`), turned into the run spec's validated schedule.
//!
//! The schedule's meaning is documented once, in [`world::run::faults`].

use std::time::Duration;

use clap::Args;
use world::run::faults::{DEFAULT_DEADLINE, FaultError, FaultSchedule, FaultSpecs};

/// Faults to inject into a run. Robot ids are 1..=N; ticks start at 1.
#[derive(Args, Clone, Debug, PartialEq)]
pub struct FaultArgs {
    /// SIGKILL robot ID's agent at the start of TICK; the robot fails at that tick
    /// (repeatable).
    #[arg(long = "kill", value_name = "ID@TICK")]
    pub kills: Vec<String>,
    /// SIGSTOP robot ID's agent at the start of TICK (repeatable). With `:SECS` it gets
    /// SIGCONT after SECS seconds of wall time: shorter than the deadline changes
    /// nothing, longer makes the robot fail as unresponsive at TICK.
    #[arg(long = "hang", value_name = "ID@TICK[:SECS]")]
    pub hangs: Vec<String>,
    /// SIGCONT a hung agent at the start of TICK (repeatable). The lockstep world cannot
    /// reach a later tick before the deadline expires, so a hang resumed at a later tick
    /// always fails the robot (as unresponsive, at the hang's tick).
    #[arg(long = "resume", value_name = "ID@TICK")]
    pub resumes: Vec<String>,
    /// Each tick, kill one random live agent with this probability (drawn from the run
    /// seed, reproducible).
    #[arg(long, value_name = "RATE")]
    pub chaos: Option<f64>,
    /// SIGKILL the world process at the start of TICK: the run ends without a result.
    #[arg(long, value_name = "TICK")]
    pub kill_world: Option<u64>,
    /// Start a new agent for every killed one, resuming from the controller snapshot of
    /// the last committed tick: the robot carries on as if nothing happened.
    #[arg(long)]
    pub respawn: bool,
    /// Seconds the world waits for an agent's answer before it declares it unresponsive (more
    /// than 0, at most a day).
    #[arg(long, value_name = "SECS", default_value = "2",
          value_parser = protocol::args::positive_seconds)]
    pub deadline: Duration,
}

/// No fault, and the default deadline.
impl Default for FaultArgs {
    fn default() -> Self {
        FaultArgs {
            kills: Vec::new(),
            hangs: Vec::new(),
            resumes: Vec::new(),
            chaos: None,
            kill_world: None,
            respawn: false,
            deadline: DEFAULT_DEADLINE,
        }
    }
}

impl FaultArgs {
    pub fn specs(&self) -> FaultSpecs {
        FaultSpecs {
            kills: self.kills.clone(),
            hangs: self.hangs.clone(),
            resumes: self.resumes.clone(),
            chaos: self.chaos,
            kill_world: self.kill_world,
            respawn: self.respawn,
            deadline: Some(self.deadline),
        }
    }

    /// The validated schedule for a run of `robots` robots.
    pub fn schedule(&self, robots: u32) -> Result<FaultSchedule, FaultError> {
        FaultSchedule::parse(&self.specs(), robots)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct P {
        #[command(flatten)]
        f: FaultArgs,
    }

    #[test]
    fn the_flags_are_the_schedule() {
        let p = P::try_parse_from([
            "p",
            "--kill",
            "1@5",
            "--hang",
            "2@6:0.3",
            "--chaos",
            "0.01",
            "--kill-world",
            "9",
            "--respawn",
            "--deadline",
            "0.5",
        ])
        .unwrap();
        let s = p.f.schedule(3).unwrap();
        assert_eq!(
            s.to_string(),
            "--kill 1@5 --hang 2@6:0.3 --chaos 0.01 --kill-world 9 --respawn --deadline 0.5"
        );
        assert_eq!(P::try_parse_from(["p"]).unwrap().f, FaultArgs::default());
        assert!(FaultArgs::default().schedule(1).unwrap().is_empty());
    }
}
