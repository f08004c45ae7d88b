//! `launch host`: one host of a run across hosts. It connects to the world's Zenoh endpoint,
//! takes the run's spec from the world's welcome, starts one agent per robot of this host,
//! and bridges them to the world until the run ends (`world::server::hosts`).
//!
//! The host's agents and shared-memory files are named with a run id of their own (the run's
//! and the host's name), so several hosts can share one machine. Cleanup is as in a run on one
//! machine: reap every agent, kill stragglers, remove what dead processes of the host left.
//!
//! The host decides what runs on it: its own agent programs, and only the other programs and
//! Lua folders its command line allows (`world::server::hosts::policy`).

use std::error::Error;
use std::path::PathBuf;
use std::process::{Child, ExitCode, Stdio};
use std::time::Duration;

use clap::Args;
use world::run::RunSpec;
use world::server::hosts::{Bridge, BridgeEnd, BridgeOptions, HostPolicy};
use world::server::{ShmTransport, raise_fd_limit};

use crate::binaries::Binaries;
use crate::runner::distributed::{finish_agents, reap_agent, spawn_agent};

#[derive(Args, Debug)]
pub struct HostArgs {
    /// This host's name in the world's hosts file (1 to 16 letters, digits, `-` or `_`).
    #[arg(long, value_parser = host_name)]
    pub name: String,
    /// The Zenoh endpoint this host listens on, as the hosts file gives it
    /// (`tls/ADDRESS:PORT`).
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: String,
    /// The world's Zenoh endpoint (`world` in the hosts file).
    #[arg(long, value_name = "ENDPOINT")]
    pub world: String,
    /// Seconds to wait for the world's welcome (more than 0, at most a day).
    #[arg(long, value_name = "SECS", default_value = "60",
          value_parser = protocol::args::positive_seconds)]
    pub join_timeout: Duration,
    #[command(flatten)]
    pub link: crate::hosts_keys::LinkArgs,
    /// Allow runs whose agents are PATH (`launch run --agent-bin PATH`) on this host
    /// (repeatable). Without it, only this build's own robot-agent programs run here.
    #[arg(long, value_name = "PATH", value_parser = crate::agent_flags::executable)]
    pub allow_agent_bin: Vec<PathBuf>,
    /// Allow Lua scripts, and their working folders, inside DIR (repeatable). Without it, no
    /// run's Lua script runs here.
    #[arg(long, value_name = "DIR", value_parser = folder)]
    pub lua_root: Vec<PathBuf>,
    /// The most agents this host starts for one run.
    #[arg(long, value_name = "N",
          default_value_t = world::server::hosts::policy::DEFAULT_MAX_AGENTS as u32,
          value_parser = clap::value_parser!(u32).range(1..))]
    pub max_agents: u32,
}

/// `--name`: a host name the hosts file could hold.
fn host_name(text: &str) -> Result<String, String> {
    world::run::hosts::check_name(text).map(|()| text.to_string())
}

/// `--lua-root`: an existing folder, as the file system has it.
fn folder(text: &str) -> Result<PathBuf, String> {
    let path = PathBuf::from(text)
        .canonicalize()
        .map_err(|e| format!("cannot use it: {e}"))?;
    if !path.is_dir() {
        return Err("not a folder".into());
    }
    Ok(path)
}

impl HostArgs {
    /// What this host agrees to run: its own agent programs, and what its flags allow.
    fn policy(&self, bins: &Binaries) -> HostPolicy {
        HostPolicy {
            agent_bins: self
                .allow_agent_bin
                .iter()
                .filter_map(|p| p.canonicalize().ok())
                .collect(),
            lua_roots: self.lua_root.clone(),
            max_agents: self.max_agents as usize,
            ..HostPolicy::own_only(bins.agent_programs())
        }
    }
}

/// The host's agent processes. Dropping it kills and reaps whatever still runs and removes
/// what the host's dead processes left.
struct Agents {
    run: String,
    bins: Binaries,
    spec: RunSpec,
    children: Vec<(u32, Child)>,
}

impl Agents {
    fn start(&mut self, robot: u32) -> Result<(), String> {
        let child = spawn_agent(&self.spec, &self.bins, &self.run, robot, Stdio::inherit())?;
        self.children.push((robot, child));
        Ok(())
    }

    /// Starts a new agent for `robot` after the bridge killed its old one (a respawn).
    fn replace(&mut self, robot: u32) -> Result<(), String> {
        reap_agent(&mut self.children, robot);
        self.start(robot)
    }

    /// Agents leave on their own once the bridge ends the local run; stragglers are killed.
    fn finish(&mut self) {
        finish_agents(&mut self.children);
    }
}

impl Drop for Agents {
    fn drop(&mut self) {
        self.finish();
        crate::runner::distributed::clean_up(&self.run);
    }
}

pub fn main(args: HostArgs) -> Result<ExitCode, Box<dyn Error>> {
    let security = args.link.security()?;
    let stop = crate::signals::stop_on_signals();
    let bins = Binaries::locate()?;
    let mut bridge = Bridge::connect(&BridgeOptions {
        host: args.name.clone(),
        listen: args.listen.clone(),
        world: args.world.clone(),
        join_timeout: args.join_timeout,
        security,
        policy: args.policy(&bins),
    })?;
    let welcome = bridge.join(stop, args.join_timeout)?;
    let local_run = bridge.local_run()?;
    eprintln!(
        "host {}: joined run {} with robots {} (local run id {local_run})",
        args.name,
        welcome.run,
        world::run::hosts::format_ranges(&welcome.robots)
    );
    let outcome = bins
        .for_spec(&welcome.spec)
        .map_err(Into::into)
        .and_then(|bins| {
            serve(
                &mut bridge,
                &welcome.spec,
                &welcome.robots,
                &local_run,
                bins,
                stop,
            )
        });
    if let Err(e) = &outcome {
        bridge.give_up(0, &e.to_string());
    }
    let issues = bridge.issues();
    if issues.total() > 0 {
        eprintln!(
            "host {}: refused messages from the network: {issues:?}",
            args.name
        );
    }
    bridge.close();
    match outcome? {
        BridgeEnd::Finished => {
            eprintln!("host {}: the run ended", args.name);
            Ok(ExitCode::SUCCESS)
        }
        BridgeEnd::Dropped(why) => {
            Err(format!("host {}: dropped from the run: {why}", args.name).into())
        }
    }
}

fn serve(
    bridge: &mut Bridge,
    spec: &RunSpec,
    robots: &[u32],
    local_run: &str,
    bins: Binaries,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<BridgeEnd, Box<dyn Error>> {
    raise_fd_limit(robots.len() as u32)?;
    let mut local = ShmTransport::create(
        local_run,
        spec.robots(),
        spec.seed,
        &spec.scenario.controller,
        &spec.scenario.rigs(),
        spec.lua_settings().as_ref(),
        Bridge::local_options(spec),
    )?;
    local.serve_only(robots);
    let mut agents = Agents {
        run: local_run.to_string(),
        bins,
        spec: spec.clone(),
        children: Vec::new(),
    };
    for &r in robots {
        agents.start(r)?;
    }
    local.await_agents(stop)?;
    bridge.ready()?;
    let end = bridge.serve(&mut local, &mut |robot| agents.replace(robot), stop)?;
    if end == BridgeEnd::Finished {
        local.finish();
    } else {
        // Dropping the transport tells the agents the run was aborted.
        drop(local);
    }
    agents.finish();
    Ok(end)
}
