//! iceoryx2 service names and the per-run iceoryx2 configuration. Every name lives under
//! `chainsim/<run id>/`, and every file iceoryx2 creates for a run carries the run id in its
//! name (the configuration's global prefix), so two runs on one machine never see each other
//! and a finished run can be checked for leftovers by name.

/// A run id is embedded in service and file names: keep it to characters every backend
/// accepts. It never contains '.', which is what makes the file prefix `cs_<run>.` unambiguous
/// (run `a` cannot claim the files of run `a_b`).
pub fn validate_run_id(run: &str) -> Result<(), String> {
    if run.is_empty() || run.len() > 48 {
        return Err(format!("run id {run:?} must be 1 to 48 characters long"));
    }
    if !run
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(format!(
            "run id {run:?} may contain only ASCII letters, digits, '-' and '_'"
        ));
    }
    Ok(())
}

pub fn service_name(run: &str, leaf: &str) -> String {
    format!("chainsim/{run}/{leaf}")
}

/// World to robot `id`: its sensor frame, one per tick. One service per robot, because a
/// shared service would copy every frame into every agent's queue (50 x 50 per tick).
pub fn frames(run: &str, id: u32) -> String {
    service_name(run, &format!("frames/{id}"))
}

/// Robot `id` to world: its command, one per tick. One service per robot, so that the world
/// knows who sent a command even when the command itself names another robot.
pub fn commands(run: &str, id: u32) -> String {
    service_name(run, &format!("commands/{id}"))
}

/// The prefix of every file iceoryx2 creates for this run.
pub fn file_prefix(run: &str) -> String {
    format!("cs_{run}.")
}

/// The run's control block (see [`crate::control`]): in `/dev/shm`, named with the run id.
pub fn control_path(run: &str) -> std::path::PathBuf {
    std::path::PathBuf::from(format!("/dev/shm/chainsim_{run}.control"))
}

#[cfg(feature = "ipc")]
pub use ipc::*;

#[cfg(feature = "ipc")]
mod ipc {
    use iceoryx2::prelude::*;

    /// The iceoryx2 configuration of one run, built in code so that no process depends on a
    /// config file (and none warns about a missing one). Its prefix puts the run id into the
    /// name of every file in `/dev/shm` and `/tmp/iceoryx2`.
    pub fn run_config(run: &str) -> Result<Config, String> {
        super::validate_run_id(run)?;
        let mut cfg = Config::default();
        cfg.global.prefix = FileName::new(super::file_prefix(run).as_bytes())
            .map_err(|e| format!("run id {run:?} gives no valid file prefix: {e:?}"))?;
        Ok(cfg)
    }

    /// An agent's configuration: the run's, without the node-level scans for dead nodes. Fifty
    /// agents starting at once each scanned every node (quadratic), and a node still being
    /// created looked dead to them: iceoryx2 then fell back to its global configuration (wrong
    /// prefix, a warning per agent). The world cleans the run at its start and end, the
    /// launcher after the last process; opening a service still reclaims that service's dead
    /// ports, which a restarted agent needs.
    pub fn agent_config(run: &str) -> Result<Config, String> {
        let mut cfg = run_config(run)?;
        cfg.global.node.cleanup_dead_nodes_on_creation = false;
        cfg.global.node.cleanup_dead_nodes_on_destruction = false;
        Ok(cfg)
    }

    /// What [`clean_run`] found.
    #[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
    pub struct Cleanup {
        /// Nodes of the run whose process is gone; their resources were removed.
        pub dead_nodes: usize,
        /// Nodes of the run still alive.
        pub alive_nodes: usize,
    }

    /// Removes, through iceoryx2, every resource of run `run` that belongs to a dead process;
    /// when no node of the run is alive any more it also removes the run's global management
    /// segment (the one file iceoryx2 keeps after its last node is gone). Never deletes folders
    /// by hand: other runs may live there.
    pub fn clean_run(run: &str) -> Result<Cleanup, String> {
        let cfg = run_config(run)?;
        let mut dead = Vec::new();
        let mut found = Cleanup::default();
        Node::<ipc::Service>::list(&cfg, |state| {
            match state {
                NodeState::Dead(d) => dead.push(d),
                NodeState::Alive(_) | NodeState::Inaccessible(_) | NodeState::Undefined(_) => {
                    found.alive_nodes += 1
                }
            }
            CallbackProgression::Continue
        })
        .map_err(|e| format!("cannot list the nodes of run {run}: {e:?}"))?;
        for d in dead {
            found.dead_nodes += 1;
            if let Err(e) = d.try_remove_stale_resources() {
                return Err(format!("cannot clean a dead node of run {run}: {e:?}"));
            }
        }
        if found.alive_nodes == 0 {
            // SAFETY: no node of this run's domain (its prefix) is alive, so no process uses
            // the segment; a process that starts later creates a fresh one.
            unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(&cfg) }
                .map_err(|e| format!("cannot remove the management segment of run {run}: {e:?}"))?;
        }
        Ok(found)
    }
}

// ---- what a finished run must not leave ------------------------------------------------
// Shared by `launch soak` and the end-to-end tests, which both check every run they make.

/// Files in `/dev/shm` and `/tmp/iceoryx2` whose names contain `run`: a finished run must
/// leave none.
pub fn leftover_files(run: &str) -> Vec<std::path::PathBuf> {
    let mut found = Vec::new();
    for root in ["/dev/shm", "/tmp/iceoryx2"] {
        collect_named(std::path::Path::new(root), run, &mut found);
    }
    found
}

fn collect_named(dir: &std::path::Path, run: &str, found: &mut Vec<std::path::PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.file_name()
            .and_then(|s| s.to_str())
            .is_some_and(|s| s.contains(run))
        {
            found.push(p.clone());
        }
        if p.is_dir() {
            collect_named(&p, run, found);
        }
    }
}

/// Processes whose command line mentions `run`: a finished run must leave none.
pub fn leftover_processes(run: &str) -> Vec<String> {
    let mut found = Vec::new();
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return found;
    };
    let me = std::process::id().to_string();
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(pid) = name
            .to_str()
            .filter(|s| s.chars().all(|c| c.is_ascii_digit()))
        else {
            continue;
        };
        if pid == me {
            continue;
        }
        if let Ok(cmdline) = std::fs::read(e.path().join("cmdline")) {
            let cmdline = String::from_utf8_lossy(&cmdline).replace('\0', " ");
            if cmdline.contains(run) {
                found.push(format!("{pid}: {cmdline}"));
            }
        }
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefixes_of_different_runs_never_contain_each_other() {
        assert!(!file_prefix("a_b").starts_with(&file_prefix("a")));
        assert!(validate_run_id("a.b").is_err());
    }
}
