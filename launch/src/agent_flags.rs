//! Which program every robot's agent process runs in a distributed run: `robot-agent`, or a
//! user's own (`--agent-bin`), with extra arguments.

use std::path::PathBuf;

use clap::Args;
use world::run::{AgentKind, TransportKind};

/// Which program every robot's agent process runs, in a distributed run.
#[derive(Args, Clone, Debug, Default)]
pub struct AgentBinArgs {
    /// Run PATH as every robot's agent process instead of `robot-agent`: a program whose
    /// `main` calls `robot_agent::agent::run` with a controller of your own
    /// (docs/controllers.md). Distributed runs only (`--transport shm`); checked to be an
    /// executable file before anything starts.
    #[arg(long, value_name = "PATH", value_parser = executable)]
    pub agent_bin: Option<PathBuf>,
    /// One more argument for every agent process, after the standard ones (repeatable; for
    /// the flags of your own agent: `--agent-arg=--gain=2`).
    #[arg(long = "agent-arg", value_name = "ARG", allow_hyphen_values = true)]
    pub agent_args: Vec<String>,
}

impl AgentBinArgs {
    /// Refuses the agent flags for a run that starts no agent process.
    pub fn check_transport(&self, transport: TransportKind) -> Result<(), String> {
        if transport.distributed() {
            return Ok(());
        }
        match (&self.agent_bin, self.agent_args.first()) {
            (Some(p), _) => Err(format!(
                "--agent-bin {}: agent programs run only in distributed runs (--transport \
                 shm); in process, only the chain controller and Lua scripts run (docs/controllers.md)",
                p.display()
            )),
            (None, Some(a)) => Err(format!(
                "--agent-arg {a}: agent arguments are for distributed runs (--transport shm)"
            )),
            (None, None) => Ok(()),
        }
    }

    /// The agent kind these flags ask for, `builtin` when no `--agent-bin` is given.
    pub fn kind(&self, builtin: AgentKind) -> AgentKind {
        match &self.agent_bin {
            Some(path) => AgentKind::Program {
                path: path.clone(),
                args: self.agent_args.clone(),
            },
            None => builtin,
        }
    }

    /// What a batch folder records of the agents, so that runs of another agent program (or
    /// of the same path rebuilt) are never pooled with these: the path, the BLAKE3 of the
    /// file, and the extra arguments. `None` for `robot-agent`.
    pub fn identity(&self) -> Result<Option<String>, String> {
        let Some(p) = &self.agent_bin else {
            return Ok(None);
        };
        let bytes = std::fs::read(p)
            .map_err(|e| format!("--agent-bin {}: cannot read it: {e}", p.display()))?;
        Ok(Some(format!(
            "{} (blake3 {}) {:?}",
            p.display(),
            blake3::hash(&bytes).to_hex(),
            self.agent_args
        )))
    }
}

/// `--agent-bin`'s check: an existing file this user may execute, as an absolute path (so
/// that starting it never searches `PATH`).
pub fn executable(raw: &str) -> Result<PathBuf, String> {
    let path = PathBuf::from(raw);
    let meta = std::fs::metadata(&path).map_err(|e| format!("cannot use it: {e}"))?;
    if !meta.is_file() {
        return Err("not a file".into());
    }
    nix::unistd::access(&path, nix::unistd::AccessFlags::X_OK).map_err(|e| {
        use std::os::unix::fs::PermissionsExt;
        format!(
            "not executable by this user (mode {:o}: {e})",
            meta.permissions().mode() & 0o7777
        )
    })?;
    std::fs::canonicalize(&path).map_err(|e| format!("cannot resolve it: {e}"))
}
