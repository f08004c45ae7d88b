//! A run's cleanup, in a child process of its own.
//!
//! iceoryx2's cleanup (`services::clean_run`, `services::clean_dead_runs`) opens the run's
//! files and trusts every byte of them: an agent that wrote garbage into a `.dynamic` or
//! `.connection` file makes it read out of bounds (SIGSEGV) or panic ("range end index ... out
//! of range"). Run in the world or the launcher, that took the process down with the run's
//! result, and every later world's start crashed on the same files. So the cleanup runs in a
//! child process (`world --run RUN --clean`), whose crash costs nothing but itself; when it
//! crashes, fails or hangs, the files are removed by their name instead
//! (`services::remove_run_files`), which never reads them and waits until no process holds
//! any of them.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

use protocol::ipc::control::ControlBlock;
use protocol::ipc::services;

/// The world's hidden flag that makes it a cleanup child.
pub const CLEAN_FLAG: &str = "--clean";
/// With [`CLEAN_FLAG`]: clean what dead runs of any id left, before the run itself.
pub const DEAD_RUNS_FLAG: &str = "--clean-dead-runs";
/// With [`CLEAN_FLAG`]: wait (at most [`LEAVE_WAIT`]) for the run's live nodes to go.
pub const AWAIT_FLAG: &str = "--clean-await";

/// How long a cleanup child may wait for nodes of agents still leaving.
pub const LEAVE_WAIT: Duration = Duration::from_secs(1);
/// How long a cleanup child may take at all before it is killed: cleaning takes
/// milliseconds, and a blocking wait for another cleaner is bounded at two seconds.
const CHILD_LIMIT: Duration = Duration::from_secs(20);

/// The child's exit status when nodes of the run still live (the run id is in use).
const IN_USE: u8 = 3;

/// What a cleanup found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cleaned {
    /// Nothing of the run's dead processes is left.
    Clean,
    /// Processes of the run still live (their nodes are there).
    InUse,
}

/// What the cleanup child does (`world --run RUN --clean`): cleans through iceoryx2, then the
/// control block of a dead world.
pub fn clean_here(run: &str, dead_runs: bool, await_leaving: bool) -> ExitCode {
    if dead_runs {
        services::clean_dead_runs();
    }
    let until = Instant::now() + LEAVE_WAIT;
    let cleanup = loop {
        match services::clean_run(run) {
            Ok(c) if c.alive_nodes > 0 && await_leaving && Instant::now() < until => {
                std::thread::sleep(Duration::from_millis(10));
            }
            Ok(c) => break c,
            Err(e) => {
                eprintln!("world: cleanup of run {run}: {e}");
                return ExitCode::FAILURE;
            }
        }
    };
    if cleanup.dead_nodes > 0 {
        tracing::info!(
            run,
            nodes = cleanup.dead_nodes,
            "removed resources of dead processes"
        );
    }
    if cleanup.alive_nodes > 0 {
        return ExitCode::from(IN_USE);
    }
    match ControlBlock::remove_stale(&services::control_path(run)) {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("world: cleanup of the control block of run {run}: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The world program that cleans: `CHAINSIM_BIN_DIR/world`, this program if it is the world,
/// else the `world` beside it (the launcher's and the world's build folder).
pub fn program() -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os("CHAINSIM_BIN_DIR") {
        return Some(Path::new(&dir).join("world")).filter(|p| p.is_file());
    }
    let me = std::env::current_exe().ok()?;
    if me.file_name().is_some_and(|n| n == "world") {
        return Some(me);
    }
    Some(me.parent()?.join("world")).filter(|p| p.is_file())
}

/// Cleans run `run` (and, with `dead_runs`, what dead runs of any id left) in a cleanup child
/// ([`clean_here`]), waiting for the nodes of agents still leaving when `await_leaving`. A
/// child that crashes, fails or hangs is logged, and the run's own files are removed by name
/// once no process holds them; with `dead_runs`, so are the files of every run that iceoryx2
/// left, once older than `services::NODELESS_GRACE` and held by no process. Without a world
/// program the cleanup runs in this process.
pub fn clean_isolated(run: &str, dead_runs: bool, await_leaving: bool) -> Result<Cleaned, String> {
    let Some(program) = program() else {
        tracing::debug!(
            run,
            "no world program to clean with: cleaning in this process"
        );
        return clean_in_process(run, dead_runs);
    };
    let mut cmd = Command::new(&program);
    cmd.args(["--run", run, CLEAN_FLAG])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    if dead_runs {
        cmd.arg(DEAD_RUNS_FLAG);
    }
    if await_leaving {
        cmd.arg(AWAIT_FLAG);
    }
    let outcome = run_bounded(cmd);
    if dead_runs {
        // What iceoryx2 could not clean, whether its child crashed or only gave up (it refuses
        // files it cannot read, `VersionMismatch`, and leaves runs with unreadable nodes alone).
        let n = services::remove_abandoned_runs();
        if n > 0 {
            tracing::info!(files = n, "removed by name what dead runs left");
        }
    }
    match outcome {
        Ok((status, _)) if status.success() => Ok(Cleaned::Clean),
        Ok((status, _)) if status.code() == Some(IN_USE.into()) => Ok(Cleaned::InUse),
        other => {
            let why = match other {
                Ok((status, said)) => format!("{status}: {}", said.trim_end()),
                Err(e) => e,
            };
            tracing::warn!(
                run,
                "iceoryx2's cleanup failed ({why}); removing the run's files by name"
            );
            services::remove_run_files(run).map(|_| Cleaned::Clean)
        }
    }
}

/// The old way, for a process without a world program beside it.
fn clean_in_process(run: &str, dead_runs: bool) -> Result<Cleaned, String> {
    if dead_runs {
        services::clean_dead_runs();
    }
    let c = services::clean_run(run)?;
    if c.alive_nodes > 0 {
        return Ok(Cleaned::InUse);
    }
    ControlBlock::remove_stale(&services::control_path(run)).map_err(|e| e.to_string())?;
    Ok(Cleaned::Clean)
}

/// Runs `cmd` to its end, at most [`CHILD_LIMIT`]; its status and standard error.
fn run_bounded(mut cmd: Command) -> Result<(std::process::ExitStatus, String), String> {
    let mut child = cmd
        .spawn()
        .map_err(|e| format!("cannot start the cleanup: {e}"))?;
    let stderr = child.stderr.take().map(|mut s| {
        std::thread::spawn(move || {
            let mut text = String::new();
            let _ = std::io::Read::read_to_string(&mut s, &mut text);
            text
        })
    });
    let until = Instant::now() + CHILD_LIMIT;
    let status = loop {
        match child.try_wait() {
            Ok(Some(s)) => break s,
            Ok(None) if Instant::now() < until => std::thread::sleep(Duration::from_millis(2)),
            Ok(None) => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(format!("it ran longer than {CHILD_LIMIT:?}"));
            }
            Err(e) => return Err(format!("cannot wait for the cleanup: {e}")),
        }
    };
    let said = stderr.and_then(|h| h.join().ok()).unwrap_or_default();
    Ok((status, said))
}
