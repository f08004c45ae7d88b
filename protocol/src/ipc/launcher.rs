//! How a process started by the launcher (the world server, every robot agent) learns that
//! the launcher died: a crashed or SIGKILLed launcher must not leave its run behind.
//!
//! The launcher names itself in [`PARENT_PID_ENV`]. The child watches that process through a
//! pidfd (`pidfd_open`), which becomes readable when the whole process has exited, whichever
//! of its threads started the child. `PR_SET_PDEATHSIG` is not used: it fires when the
//! *thread* that forked the child exits, and a batch starts its runs from worker threads, so
//! the signal comes at a thread's end (and again at each re-parenting) rather than when the
//! launcher dies.

/// The environment variable carrying the launcher's pid to the processes it starts.
pub const PARENT_PID_ENV: &str = "CHAINSIM_PARENT_PID";

/// When [`PARENT_PID_ENV`] names our parent, calls `on_death` (from a watcher thread) as soon
/// as it has exited. It is called at once when the variable names a process that is no longer
/// our parent (the launcher died before we looked) or when the kernel cannot watch it
/// (`pidfd_open` fails: Linux before 5.3): a run whose launcher cannot be watched would
/// outlive it. Without the variable (a process started by hand) nothing is watched: a shell
/// that started it may well exit first.
pub fn watch_launcher(on_death: fn()) {
    let Some(parent) = std::env::var(PARENT_PID_ENV)
        .ok()
        .and_then(|p| p.parse::<libc::pid_t>().ok())
        .filter(|&p| p > 1)
    else {
        return;
    };
    // SAFETY: getppid has no preconditions.
    if unsafe { libc::getppid() } != parent {
        return on_death();
    }
    // SAFETY: pidfd_open takes a pid and flags and returns a new descriptor we own.
    let fd = unsafe { libc::syscall(libc::SYS_pidfd_open, parent, 0) } as libc::c_int;
    // The launcher may have died (and its pid been reused) before the pidfd was opened: only
    // a parent still ours makes the descriptor the launcher's.
    // SAFETY: as above.
    if fd < 0 || unsafe { libc::getppid() } != parent {
        if fd >= 0 {
            // SAFETY: closing the descriptor opened above.
            unsafe { libc::close(fd) };
        }
        if fd < 0 {
            eprintln!(
                "cannot watch the launcher (pid {parent}): {}",
                std::io::Error::last_os_error()
            );
        }
        return on_death();
    }
    let spawned = std::thread::Builder::new()
        .name("launcher-watch".into())
        .spawn(move || {
            let mut p = libc::pollfd {
                fd,
                events: libc::POLLIN,
                revents: 0,
            };
            loop {
                // SAFETY: poll on one pollfd we own, without a timeout.
                let r = unsafe { libc::poll(&mut p, 1, -1) };
                if r > 0 {
                    break;
                }
                if r < 0
                    && std::io::Error::last_os_error().kind() != std::io::ErrorKind::Interrupted
                {
                    eprintln!(
                        "watching the launcher failed: {}",
                        std::io::Error::last_os_error()
                    );
                    return;
                }
            }
            on_death();
        });
    if let Err(e) = spawned {
        eprintln!("cannot start the launcher watch: {e}");
    }
}
