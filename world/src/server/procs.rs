//! Process facts the server needs: whether an agent still lives, the shared clock, and the
//! open-file limit.

/// Whether process `pid` is alive. A zombie counts as dead: it will never answer again, and
/// the world is not its parent, so it may stay a zombie until its parent reaps it.
pub fn alive(pid: u32) -> bool {
    if pid == 0 {
        return false;
    }
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        // The state follows the parenthesised command name, which may itself contain ')'.
        Ok(stat) => stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.trim_start().chars().next())
            .is_some_and(|state| state != 'Z' && state != 'X'),
        Err(_) => false,
    }
}

/// CLOCK_MONOTONIC in nanoseconds: one clock for every process on the host, so the
/// timestamps in frames and commands can be compared across processes.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes the timespec we own.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Raises the soft open-file limit to the hard one: the world holds about ten descriptors per
/// robot (at 50 agents about 470), so the usual soft limit of 1024 fails near 100 agents.
/// Returns the new soft limit.
pub fn raise_fd_limit() -> std::io::Result<u64> {
    use nix::sys::resource::{Resource, getrlimit, setrlimit};
    let (soft, hard) = getrlimit(Resource::RLIMIT_NOFILE).map_err(std::io::Error::from)?;
    if soft < hard {
        setrlimit(Resource::RLIMIT_NOFILE, hard, hard).map_err(std::io::Error::from)?;
    }
    Ok(hard.max(soft))
}

#[cfg(test)]
mod tests {
    #[test]
    fn this_process_lives_and_pid_zero_does_not() {
        assert!(super::alive(std::process::id()));
        assert!(!super::alive(0));
    }
}
