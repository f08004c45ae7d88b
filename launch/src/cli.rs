//! The command line: every subcommand and its flags. Parsing only; each subcommand's module
//! turns its flags into what it runs (the run commands into a `world::run::RunSpec`).

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "launch",
    version,
    about = "Chain-formation experiments: runs, faults, latency, batches"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Run one experiment.
    Run(crate::run::RunArgs),
    /// Serve one host of a run across hosts (`run --hosts`): start this host's agents and
    /// bridge them to the world over Zenoh.
    Host(crate::host::HostArgs),
    /// Write the keys of a run across hosts: a new CA, and a certificate and key for the world
    /// and each host of a hosts file, one folder per machine.
    HostsKeys(crate::hosts_keys::HostsKeysArgs),
    /// Print the run spec (JSON) that `run` with the same flags executes, for starting a
    /// world server by hand: `launch spec --robots 5 | world --run R`.
    Spec(crate::run::RunArgs),
    /// Many chaos runs back to back: counts kills, world hangs, crashes and leaked files.
    Soak(crate::soak::SoakArgs),
    /// Draw one tick of a trace (`run --trace`) as an SVG picture.
    Snapshot(crate::trace_cmd::SnapshotArgs),
    /// Turn a trace into one self-contained HTML page that plays the run.
    Replay(crate::trace_cmd::ReplayArgs),
    /// Run many seeds (optionally sweeping a parameter) into a folder; resumable.
    Batch(crate::batch::BatchArgs),
    /// Statistics, plots and report.md for a batch folder.
    Report(crate::report::ReportArgs),
    /// Ticks per second in process, distributed, and at the IPC floor (null controllers).
    Bench(crate::bench::BenchArgs),
    /// Compare the world's sensors with ARGoS's golden readings (argos-golden/*.json).
    Conformance(crate::conformance::ConformanceArgs),
    /// Turn an ARGoS experiment file (.argos) into a scenario, onto a base scenario.
    ImportArgos(crate::argos::ImportArgs),
}

#[cfg(test)]
mod tests {
    use super::*;
    use world::Scenario;

    fn refusal(argv: &[&str]) -> String {
        match Cli::try_parse_from(std::iter::once("launch").chain(argv.iter().copied())) {
            Ok(_) => panic!("{argv:?} was accepted"),
            Err(e) => e.to_string(),
        }
    }

    /// A scenario naming a Lua script runs it: the spec's agents are the Lua controller, with
    /// the script relative to the scenario's folder; another controller is refused.
    #[test]
    fn a_lua_scenario_runs_its_script() {
        let dir = std::env::temp_dir().join(format!("chainsim-cli-lua-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("lua.toml");
        let text = format!(
            "{}\n[lua]\nscript = \"controller.lua\"\nid_prefix = \"fb\"\n",
            world::sim::scenario::DEFAULT_SCENARIO_TOML
        );
        std::fs::write(&path, text).unwrap();
        let spec = |extra: &[&str]| {
            let argv = ["launch", "run", "--scenario", path.to_str().unwrap()];
            let cli = Cli::try_parse_from(argv.iter().chain(extra)).unwrap();
            let Command::Run(run) = cli.command else {
                panic!("not a run")
            };
            run.spec().map_err(|e| e.to_string())
        };
        let s = spec(&[]);
        let refused = spec(&["--controller", "null"]);
        std::fs::remove_dir_all(&dir).unwrap();
        let s = s.unwrap();
        assert_eq!(
            s.agents.kind,
            world::run::AgentKind::Builtin(protocol::agent::ControllerKind::Lua)
        );
        let lua = s.scenario.lua.unwrap();
        assert_eq!(lua.script, dir.join("controller.lua").display().to_string());
        let e = refused.unwrap_err();
        assert!(
            e.contains("agents.kind") && e.contains("controller.lua"),
            "{e}"
        );
    }

    /// Every flag in seconds goes through `protocol::args::positive_seconds`: a clear error
    /// naming the flag and the value, never a panic.
    #[test]
    fn every_seconds_flag_refuses_what_is_not_a_sane_duration() {
        let flags: [&[&str]; 3] = [
            &["run", "--deadline"],
            &["soak", "--deadline"],
            &["soak", "--run-timeout"],
        ];
        for flag in flags {
            for bad in ["nan", "inf", "1e300", "-1", "0", "x"] {
                let arg = format!("{}={bad}", flag[1]);
                let argv = [flag[0], &arg];
                let e = refusal(&argv);
                assert!(
                    e.contains(flag[1]) && e.contains(&format!("'{bad}'")),
                    "{argv:?}: {e}"
                );
            }
        }
        assert!(Cli::try_parse_from(["launch", "soak", "--run-timeout", "86400"]).is_ok());
    }

    /// `--agent-bin` names a file this user can execute, or the flag and the reason.
    #[test]
    fn agent_bin_must_be_an_executable_file() {
        let e = refusal(&["run", "--agent-bin", "/nonexistent/agent"]);
        assert!(
            e.contains("--agent-bin")
                && e.contains("/nonexistent/agent")
                && e.contains("No such file"),
            "{e}"
        );
        let e = refusal(&["run", "--agent-bin", "/tmp"]);
        assert!(e.contains("--agent-bin") && e.contains("not a file"), "{e}");
        let plain = std::env::temp_dir().join(format!("chainsim-agent-bin-{}", std::process::id()));
        std::fs::write(&plain, "not a program").unwrap();
        let e = refusal(&["run", "--agent-bin", plain.to_str().unwrap()]);
        std::fs::remove_file(&plain).unwrap();
        assert!(
            e.contains("--agent-bin") && e.contains("not executable"),
            "{e}"
        );
        let Ok(cli) = Cli::try_parse_from(["launch", "run", "--agent-bin", "/bin/true"]) else {
            panic!("/bin/true is an executable file");
        };
        let Command::Run(run) = cli.command else {
            panic!("not a run");
        };
        assert!(
            run.agents
                .agent_bin
                .as_ref()
                .is_some_and(|p| p.is_absolute())
        );
        let e = run
            .agents
            .check_transport(world::run::TransportKind::Inproc)
            .unwrap_err();
        assert!(
            e.contains("--agent-bin") && e.contains("--transport shm"),
            "{e}"
        );
    }

    #[test]
    fn tick_limits_and_threads_are_bounded() {
        let e = refusal(&["run", "--max-ticks", "0"]);
        assert!(e.contains("--max-ticks") && e.contains("'0'"), "{e}");
        let e = refusal(&["batch", "--out", "x", "--world-threads", "100000"]);
        assert!(e.contains("--world-threads") && e.contains("100000"), "{e}");
        assert!(Cli::try_parse_from(["launch", "run", "--world-threads", "64"]).is_ok());
        // The world enforces the limit itself, for callers without the flag.
        let mut w = world::World::new(&Scenario::default_landmarks(), 1).unwrap();
        let e = w.set_threads(world::World::MAX_THREADS + 1).unwrap_err();
        assert!(e.to_string().contains("at most 64"), "{e}");
        w.set_threads(0).unwrap();
        assert!((1..=world::World::MAX_THREADS).contains(&w.threads()));
    }
}
