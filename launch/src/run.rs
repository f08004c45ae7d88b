//! `launch run`: one experiment, printed as a summary and optionally written as JSON; and
//! `launch spec`, the same flags as the run spec they make.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::Args;
use protocol::agent::{ControllerKind, Misbehave, Scheduling};
use world::run::{AgentKind, RunSpec};

use world::run::TransportKind;

use crate::runner::{self, Exec};
use crate::scenario_flags::ScenarioArgs;
use crate::summary;

#[derive(Args, Debug)]
pub struct RunArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Run seed: placement and every controller's random stream derive from it. Default 1,
    /// or an ARGoS file's `random_seed` (`--argos`).
    #[arg(long)]
    pub seed: Option<u64>,
    #[arg(long, value_enum, default_value_t = TransportKind::Shm)]
    pub transport: TransportKind,
    /// Write the result as one JSON object.
    #[arg(long)]
    pub json: Option<PathBuf>,
    #[command(flatten)]
    pub faults: crate::faults::FaultArgs,
    #[command(flatten)]
    pub trace: crate::trace_cmd::TraceArgs,
    #[command(flatten)]
    pub distributed: DistributedArgs,
    #[command(flatten)]
    pub agents: crate::agent_flags::AgentBinArgs,
    #[command(flatten)]
    pub latency: crate::latency_report::LatencyArgs,
}

/// Flags of the distributed transport on `launch run`.
#[derive(Args, Clone, Debug)]
pub struct DistributedArgs {
    /// Run id, naming every service and shared-memory file of the run (default: a fresh one).
    #[arg(long)]
    pub run_id: Option<String>,
    /// No progress line.
    #[arg(long)]
    pub quiet: bool,
    /// What the agents run (`null`: the IPC floor).
    #[arg(long, value_enum, default_value_t = ControllerKind::Chain, hide = true)]
    pub controller: ControllerKind,
    /// Robots per doorbell group: the world wakes each group's agents as soon as their frames
    /// are out (the number of robots: one ring per tick, after the world's whole step).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub bell_group: Option<u32>,
    /// Scheduling class of the agents: `batch` (default) never preempts the world.
    #[arg(long, value_enum, default_value_t = Scheduling::Batch)]
    pub agent_scheduling: Scheduling,
    /// Seconds the world waits for the next agent to join (more than 0, at most a day): a run
    /// fails when this long passes without a robot joining, however long its agents take in all.
    #[arg(long, value_name = "SECS", default_value = "20",
          value_parser = protocol::args::positive_seconds)]
    pub join_timeout: Duration,
    /// Run the lockstep alone: empty frames out, answers in and dropped, no world behind
    /// them (`world::run::bare`). With `--controller null` this is what the transport and
    /// the operating system cost by themselves; the result's digest is empty.
    #[arg(long, hide = true)]
    pub bare: bool,
    /// Run the agents on other hosts, as this file says (TOML: the world's Zenoh endpoint,
    /// and each host's name, endpoint and robots; see docs/hosts.md). Each host runs
    /// `launch host`.
    #[arg(long, value_name = "HOSTS.toml")]
    pub hosts: Option<PathBuf>,
    #[command(flatten)]
    pub link: crate::hosts_keys::LinkArgs,
    /// Make robot ID's agent send bad commands: `ID:wrong-tick|nan-wheels|huge-wheels|
    /// wrong-robot|bad-snapshot` (repeatable; for tests).
    #[arg(long, value_name = "ID:KIND", hide = true, value_parser = misbehave)]
    pub misbehave: Vec<(u32, Misbehave)>,
}

/// `--misbehave ID:KIND`.
fn misbehave(text: &str) -> Result<(u32, Misbehave), String> {
    let (id, kind) = text
        .split_once(':')
        .ok_or_else(|| format!("{text:?}: expected ID:KIND"))?;
    let id: u32 = id
        .parse()
        .map_err(|_| format!("{text:?}: {id:?} is not a robot id"))?;
    let kind = <Misbehave as clap::ValueEnum>::from_str(kind, false)
        .map_err(|e| format!("{text:?}: {e}"))?;
    Ok((id, kind))
}

impl RunArgs {
    /// The run these flags ask for, checked: every limit a flag has, the fault schedule
    /// against the robots, before any process starts.
    pub fn spec(&self) -> Result<RunSpec, Box<dyn std::error::Error>> {
        let mut spec = self.scenario.spec(self.seed)?;
        spec.faults = self.faults.schedule(spec.robots())?;
        spec.trace = self.trace.options();
        // Latencies are the distributed transport's (an in-process run is timed by the
        // bench alone).
        spec.latency = self.transport == TransportKind::Shm && self.latency.enabled();
        let d = &self.distributed;
        self.agents.check_transport(self.transport)?;
        // `--controller` is the chain controller unless set; the scenario may have chosen Lua.
        let builtin = match d.controller {
            ControllerKind::Chain => spec.agents.kind.clone(),
            other => AgentKind::Builtin(other),
        };
        spec.agents.kind = self.agents.kind(builtin);
        spec.agents.scheduling = d.agent_scheduling;
        spec.agents.misbehave = d.misbehave.iter().copied().collect::<BTreeMap<_, _>>();
        spec.lockstep.bell_group = d.bell_group;
        spec.lockstep.join_timeout = d.join_timeout;
        spec.lockstep.bare = d.bare;
        if let Some(path) = &d.hosts {
            if self.transport != TransportKind::Shm {
                return Err("--hosts runs the agents as processes: drop --transport inproc".into());
            }
            spec.hosts = Some(world::run::hosts::HostsPlan::load(path)?);
            spec.hosts_security = Some(d.link.security()?);
        } else if d.link.given() {
            return Err(
                "--hosts-keys and --hosts-plain-tcp are for a run across hosts: add \
                        --hosts HOSTS.toml"
                    .into(),
            );
        }
        spec.check()?;
        Ok(spec)
    }

    fn exec(&self) -> Exec {
        Exec {
            transport: self.transport,
            run_id: self.distributed.run_id.clone(),
            progress: !self.distributed.quiet,
        }
    }
}

/// Every file the run will write, checked before it starts: a result is never lost to a
/// folder that does not exist at the end of a long run.
fn check_outputs(args: &RunArgs, spec: &RunSpec) -> Result<(), String> {
    use protocol::args::{check_output_dir, check_output_file};
    if let Some(p) = &args.json {
        check_output_file("--json", p)?;
    }
    if let Some(t) = &spec.trace {
        check_output_file("--trace", &t.path)?;
    }
    if spec.latency {
        let dir = args.latency.latency_out.as_deref();
        if let Some(d) = dir {
            check_output_dir("--latency-out", d)?;
        }
        if let Some(out) = crate::latency_report::outputs(dir, args.json.as_deref()) {
            for p in [&out.json, &out.csv, &out.svg] {
                match dir {
                    // The folder may not exist yet; a file already in it must be one.
                    Some(_) => protocol::args::output_target("--latency-out", p).map(|_| ())?,
                    None => check_output_file("--json (the latency files beside it)", p)?,
                }
            }
        }
    }
    Ok(())
}

pub fn main(args: RunArgs) -> Result<ExitCode, Box<dyn std::error::Error>> {
    let spec = args.spec()?;
    check_outputs(&args, &spec)?;
    let outcome = runner::run(&spec, &args.exec(), crate::signals::stop_on_signals())?;
    let result = &outcome.result;
    summary::print(result, spec.scenario.lua.is_some());
    if let Some(path) = &args.json {
        summary::write_json(path, result)?;
    }
    if let Some(l) = &outcome.latency {
        print!("{}", crate::latency_report::table(l));
        let out = crate::latency_report::outputs(
            args.latency.latency_out.as_deref(),
            args.json.as_deref(),
        );
        if let Some(out) = out {
            crate::latency_report::write_all(l, &out)?;
            println!(
                "latency written to {}, {} and {}",
                out.json.display(),
                out.csv.display(),
                out.svg.display()
            );
        }
    }
    if result.interrupted {
        return Ok(crate::signals::interrupted_exit_code());
    }
    if let Some(e) = summary::all_failed(result) {
        return Err(e.into());
    }
    if let Some(e) = summary::loop_fault(result) {
        return Err(e.into());
    }
    Ok(ExitCode::SUCCESS)
}

/// `launch spec`: the spec on stdout, one line of JSON.
pub fn print_spec(args: RunArgs) -> Result<ExitCode, Box<dyn std::error::Error>> {
    println!("{}", args.spec()?.to_json()?);
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct P {
        #[command(flatten)]
        run: RunArgs,
    }

    fn spec(argv: &[&str]) -> Result<RunSpec, String> {
        P::try_parse_from(std::iter::once("run").chain(argv.iter().copied()))
            .map_err(|e| e.to_string())?
            .run
            .spec()
            .map_err(|e| e.to_string())
    }

    #[test]
    fn the_flags_make_one_spec() {
        let s = spec(&[
            "--robots",
            "5",
            "--seed",
            "9",
            "--until",
            "never",
            "--variant",
            "report",
            "--kill",
            "2@10",
            "--controller",
            "null",
            "--agent-scheduling",
            "normal",
            "--misbehave",
            "3:nan-wheels",
            "--bell-group",
            "2",
        ])
        .unwrap();
        assert_eq!((s.robots(), s.seed), (5, 9));
        assert_eq!(s.stop, world::run::session::StopRule::Never);
        assert_eq!(
            s.scenario.controller.variant,
            protocol::ControllerVariant::REPORT
        );
        assert_eq!(s.faults.kills.len(), 1);
        assert_eq!(s.agents.kind, AgentKind::Builtin(ControllerKind::Null));
        assert_eq!(s.agents.scheduling, Scheduling::Normal);
        assert_eq!(s.agents.misbehave[&3], Misbehave::NanWheels);
        assert_eq!(s.lockstep.bell_group, Some(2));
        assert!(s.latency, "latency is on by default for distributed runs");
        let s = spec(&["--transport", "inproc"]).unwrap();
        assert!(!s.latency);
    }

    #[test]
    fn bad_flags_are_named_before_anything_runs() {
        let e = spec(&["--robots", "3", "--kill", "4@10"]).unwrap_err();
        assert!(e.contains("robot 4 does not exist"), "{e}");
        let e = spec(&["--misbehave", "1:sulk"]).unwrap_err();
        assert!(e.contains("--misbehave") && e.contains("sulk"), "{e}");
        let e = spec(&["--bare", "--chaos", "0.1"]).unwrap_err();
        assert!(e.contains("--bare"), "{e}");
        let e = spec(&["--robots", "2", "--misbehave", "3:nan-wheels"]).unwrap_err();
        assert!(e.contains("robot 3"), "{e}");
    }
}
