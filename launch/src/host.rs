//! `launch host`: one host of a run across hosts. It connects to the world's Zenoh endpoint,
//! takes the run's spec from the world's welcome, starts one agent per robot of this host,
//! and bridges them to the world until the run ends (`world::server::hosts`).
//!
//! The host's agents and shared-memory files are named with a run id of their own (the run's
//! and the host's name), so several hosts can share one machine. Cleanup is as in a run on one
//! machine: reap every agent, kill stragglers, remove what dead processes of the host left.

use std::error::Error;
use std::process::{Child, ExitCode, Stdio};
use std::time::Duration;

use clap::Args;
use world::run::RunSpec;
use world::server::hosts::{Bridge, BridgeEnd, BridgeOptions};
use world::server::{ShmTransport, raise_fd_limit};

use crate::binaries::Binaries;
use crate::runner::distributed::{finish_agents, reap_agent, spawn_agent};

#[derive(Args, Debug)]
pub struct HostArgs {
    /// This host's name in the world's hosts file.
    #[arg(long)]
    pub name: String,
    /// The Zenoh endpoint this host listens on, as the hosts file gives it
    /// (`tcp/ADDRESS:PORT`).
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: String,
    /// The world's Zenoh endpoint (`world` in the hosts file).
    #[arg(long, value_name = "ENDPOINT")]
    pub world: String,
    /// Seconds to wait for the world's welcome (more than 0, at most a day).
    #[arg(long, value_name = "SECS", default_value = "60",
          value_parser = protocol::args::positive_seconds)]
    pub join_timeout: Duration,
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
    world::run::hosts::check_endpoint("--listen", &args.listen)?;
    world::run::hosts::check_endpoint("--world", &args.world)?;
    let stop = crate::signals::stop_on_signals();
    let bins = Binaries::locate()?;
    let mut bridge = Bridge::connect(&BridgeOptions {
        host: args.name.clone(),
        listen: args.listen.clone(),
        world: args.world.clone(),
        join_timeout: args.join_timeout,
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
    raise_fd_limit()?;
    let mut local = ShmTransport::create(
        local_run,
        spec.robots(),
        spec.seed,
        &spec.scenario.controller,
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
