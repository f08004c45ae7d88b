//! Process facts the server needs: whether an agent still lives, and the open-file limit.

use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};

use protocol::ipc::control::ControlBlock;

/// Whether process `pid` is alive. A zombie counts as dead: it will never answer again, and
/// the world is not its parent, so it may stay a zombie until its parent reaps it.
pub fn alive(pid: u32) -> bool {
    pid != 0 && state(pid).is_some_and(|s| s != 'Z' && s != 'X')
}

/// The state letter of `/proc/PID/stat` (`R`, `S`, `T` stopped, `Z` zombie, ...); `None`: no
/// such process.
pub fn state(pid: u32) -> Option<char> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The state follows the parenthesised command name, which may itself contain ')'.
    stat.rsplit_once(')')
        .and_then(|(_, rest)| rest.trim_start().chars().next())
}

/// An agent process the world accepted, pinned by a pidfd.
///
/// The pid comes from the agent's slot, which any process of the run can write. So the world
/// takes it only for a live process, not the world itself, that has this run's control block
/// open ([`ControlBlock::held_by`]: every agent has it from its join to its exit, and a
/// bystander has it only if it opened the run's block on purpose, which any process of the
/// same user can). The pidfd is opened first and checked last, so the process that was
/// looked at is the one it pins; from then on liveness is read from the pidfd, which a reused
/// pid cannot fool. Signals still go by pid (`kill`): between a liveness check and a signal,
/// the agent would have to exit and be reaped and its pid be reused.
#[derive(Debug)]
pub struct AgentProc {
    pid: u32,
    pidfd: OwnedFd,
}

impl AgentProc {
    /// The agent claiming to be process `pid`, if that claim holds (see the type).
    pub fn verify(pid: u32, control: &ControlBlock) -> Result<AgentProc, String> {
        if pid == 0 {
            return Err("its slot names no pid".into());
        }
        if pid == std::process::id() || pid > i32::MAX as u32 {
            return Err(format!("its slot names pid {pid}, which no agent can have"));
        }
        // SAFETY: pidfd_open takes a pid and flags; the result is checked and then owned.
        let fd = unsafe { libc::syscall(libc::SYS_pidfd_open, pid as libc::pid_t, 0) };
        if fd < 0 {
            return Err(format!(
                "its slot names pid {pid}: {}",
                std::io::Error::last_os_error()
            ));
        }
        // SAFETY: a fresh descriptor nobody else owns.
        let pidfd = unsafe { OwnedFd::from_raw_fd(fd as RawFd) };
        let agent = AgentProc { pid, pidfd };
        if !control.held_by(pid) {
            return Err(format!(
                "its slot names pid {pid}, a process without this run's control block open"
            ));
        }
        if !agent.alive() {
            return Err(format!("its slot names pid {pid}, which has exited"));
        }
        Ok(agent)
    }

    pub fn pid(&self) -> u32 {
        self.pid
    }

    /// Whether the pinned process has not exited yet (a zombie has).
    pub fn alive(&self) -> bool {
        let mut p = libc::pollfd {
            fd: self.pidfd.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: poll on one pollfd we own, without waiting.
        let r = unsafe { libc::poll(&mut p, 1, 0) };
        r == 0
    }
}

/// Open files the world server holds per agent: the iceoryx2 ports, segments and connections
/// of the robot's two services and the agent's pidfd (11,011 files at 1,000 agents, measured,
/// docs/limits.md).
pub const FILES_PER_AGENT: u64 = 12;

/// Open files the world server holds whatever its robot count: its own node, the control
/// block, its pipes and the libraries it maps, with room to spare.
pub const FILES_BESIDE_AGENTS: u64 = 256;

/// Raises the soft open-file limit to the hard one: the world holds about eleven descriptors per
/// robot, so the usual soft limit of 1024 fails near 100 agents. Refuses `agents` agents that
/// even the hard limit cannot serve, naming the limit and what raises it, before any service
/// is created: past the limit iceoryx2 fails in the middle of creating a service with an
/// error that does not say why. Returns the new soft limit.
pub fn raise_fd_limit(agents: u32) -> Result<u64, String> {
    use nix::sys::resource::{Resource, getrlimit, setrlimit};
    let (soft, hard) = getrlimit(Resource::RLIMIT_NOFILE)
        .map_err(|e| format!("cannot read the open-file limit (RLIMIT_NOFILE): {e}"))?;
    check_fd_limit(agents, hard.max(soft))?;
    if soft < hard {
        setrlimit(Resource::RLIMIT_NOFILE, hard, hard)
            .map_err(|e| format!("cannot raise the open-file limit to {hard}: {e}"))?;
    }
    Ok(hard.max(soft))
}

/// Whether `limit` open files serve a world of `agents` agents.
fn check_fd_limit(agents: u32, limit: u64) -> Result<(), String> {
    let need = FILES_BESIDE_AGENTS + FILES_PER_AGENT * u64::from(agents);
    if need <= limit {
        return Ok(());
    }
    Err(format!(
        "{agents} agent processes need about {need} open files in the world server \
         ({FILES_PER_AGENT} per agent and {FILES_BESIDE_AGENTS}), more than its open-file \
         limit of {limit} (RLIMIT_NOFILE, hard): raise the hard limit (`ulimit -Hn`, \
         `LimitNOFILE=` for a systemd service, `nofile` in /etc/security/limits.conf) to at \
         least {need}, or run fewer agents (docs/limits.md)"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A world whose open-file limit cannot serve its agents is refused with the figures and
    /// what raises the limit; one that can is not.
    #[test]
    fn too_few_open_files_are_refused_by_name() {
        assert_eq!(check_fd_limit(1000, 20_000), Ok(()));
        assert_eq!(check_fd_limit(1645, 20_000), Ok(()));
        assert!(check_fd_limit(1646, 20_000).is_err());
        let e = check_fd_limit(1000, 4096).unwrap_err();
        for w in [
            "1000 agent processes",
            "12256 open files",
            "4096",
            "RLIMIT_NOFILE",
            "ulimit -Hn",
        ] {
            assert!(e.contains(w), "no `{w}` in: {e}");
        }
    }

    #[test]
    fn this_process_lives_and_pid_zero_does_not() {
        assert!(super::alive(std::process::id()));
        assert!(!super::alive(0));
    }

    /// A process that does not hold the control block is no agent, nor is the world, nor a
    /// pid out of range; a process that holds it is, until it exits.
    #[test]
    fn only_a_live_holder_of_the_block_is_an_agent() {
        use protocol::ipc::control::ControlBlock;
        let path = std::path::PathBuf::from(format!(
            "/dev/shm/chainsim_unitprocs{}.control",
            std::process::id()
        ));
        let control = ControlBlock::create(&path, "procs", 1, 1, &Default::default()).unwrap();
        for pid in [0, std::process::id(), u32::MAX, 1] {
            assert!(AgentProc::verify(pid, &control).is_err(), "pid {pid}");
        }
        let mut bystander = std::process::Command::new("sleep")
            .arg("5")
            .spawn()
            .unwrap();
        let why = AgentProc::verify(bystander.id(), &control).unwrap_err();
        assert!(why.contains("without this run's control block"), "{why}");
        let _ = bystander.kill();
        let _ = bystander.wait();
        // A child that opened the block through the path (the shell keeps it open on fd 3),
        // and says so.
        let mut agent = std::process::Command::new("sh")
            .arg("-c")
            .arg(format!("exec 3<{}; echo open; read _", path.display()))
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let mut line = String::new();
        std::io::BufRead::read_line(
            &mut std::io::BufReader::new(agent.stdout.take().unwrap()),
            &mut line,
        )
        .unwrap();
        assert_eq!(line, "open\n");
        let proc = AgentProc::verify(agent.id(), &control).unwrap();
        assert!(proc.alive());
        drop(agent.stdin.take());
        agent.wait().unwrap();
        assert!(
            !proc.alive(),
            "a reaped agent is dead, whoever gets its pid next"
        );
    }
}
