//! The agent runner: the standard agent flags, and one robot's whole life in a distributed
//! run (join, build or restore the controller, answer frames until the run ends).

use std::ffi::OsString;
use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use clap::{Args, CommandFactory, FromArgMatches, Parser};
use protocol::agent::Scheduling;

use super::{Agent, AgentError, AgentOptions, Ending, Misbehave};
use crate::{Controller, ControllerError, Setup};

/// The flags every agent takes; the launcher passes them (`launch run --agent-bin`). Flatten
/// them into your own `clap` parser to add flags of your own (`#[command(flatten)]`; then
/// `launch run --agent-arg` passes yours to every agent).
#[derive(Args, Clone, Debug)]
pub struct AgentArgs {
    /// The run to join (the world's `--run`).
    #[arg(long)]
    pub run: String,
    /// This agent's robot id, 1..=N.
    #[arg(long)]
    pub robot: u32,
    /// Seconds to wait for the world to appear and accept the join (more than 0, at most a
    /// day).
    #[arg(long, value_name = "SECS", default_value = "10",
          value_parser = protocol::args::positive_seconds)]
    pub connect_timeout: Duration,
    /// Linux scheduling class of this agent. `batch` (the default) never preempts the world
    /// when the world wakes it: the world wakes the first agents while it still senses the
    /// others, and an agent that took the world's core would hold up every other agent.
    #[arg(long, value_enum, default_value_t = Scheduling::Batch)]
    pub scheduling: Scheduling,
    /// Send bad commands on purpose (for tests of the world's input checks).
    #[arg(long, value_enum, hide = true)]
    pub misbehave: Option<Misbehave>,
    /// Announce another protocol version at join (for the refusal test).
    #[arg(long, hide = true, default_value_t = protocol::PROTOCOL_VERSION)]
    pub protocol_version: u32,
}

/// The agent flags alone, as the whole command line.
#[derive(Parser)]
#[command(about = "One robot's controller, as its own process of a chainsim run")]
struct Standard {
    #[command(flatten)]
    agent: AgentArgs,
}

/// This program's name, for help texts and error messages.
fn program() -> String {
    std::env::args_os()
        .next()
        .as_deref()
        .and_then(|a| Path::new(a).file_name().map(OsString::from))
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "robot-agent".into())
}

impl AgentArgs {
    /// The agent flags from this process's command line, and nothing else; `--help` and a bad
    /// flag print and exit (status 2), as clap does.
    pub fn from_env() -> AgentArgs {
        // Once per process: clap names a command with a static string.
        let name: &'static str = Box::leak(program().into_boxed_str());
        let matches = Standard::command().name(name).bin_name(name).get_matches();
        Standard::from_arg_matches(&matches)
            .unwrap_or_else(|e| e.exit())
            .agent
    }

    fn options(&self) -> AgentOptions {
        AgentOptions {
            run: self.run.clone(),
            robot: self.robot,
            protocol_version: self.protocol_version,
            connect_timeout: self.connect_timeout,
        }
    }
}

/// Where a restarted agent resumes: the last committed tick and its controller's snapshot.
#[derive(Clone, Copy, Debug)]
pub struct Resume<'a> {
    pub tick: u64,
    pub snapshot: &'a [u8],
}

/// `C` built for `setup`: new, or restored from `resume`. The usual `build` argument of
/// [`run_with`].
pub fn boxed<C: Controller + 'static>(
    setup: &Setup<'_>,
    resume: Option<Resume<'_>>,
) -> Result<Box<dyn Controller>, ControllerError> {
    Ok(match resume {
        None => Box::new(C::new(setup)?),
        Some(r) => Box::new(C::restore(setup, r.snapshot)?),
    })
}

/// The whole agent for controller `C`: parses the standard agent flags ([`AgentArgs`]) from
/// the command line, joins the run, and answers frames until the run ends. Returns the exit
/// status for `main`: 0 when the run ended (or a signal stopped the agent), 1 when the world
/// went away or gave up, 2 for any other error (printed on stderr, with the robot).
pub fn run<C: Controller + 'static>() -> ExitCode {
    run_with(&AgentArgs::from_env(), boxed::<C>)
}

/// As [`run`], with flags parsed by the caller and a controller built by `build` (new for
/// `None`, restored for `Some`): for a `main` with flags of its own, or more than one kind of
/// controller.
pub fn run_with<F>(args: &AgentArgs, build: F) -> ExitCode
where
    F: FnOnce(&Setup<'_>, Option<Resume<'_>>) -> Result<Box<dyn Controller>, ControllerError>,
{
    protocol::logging::init_stderr("warn");
    match try_run_with(args, build) {
        Ok(Ending::Finished) | Ok(Ending::Stopped) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{} {}: error: {e}", program(), args.robot);
            ExitCode::from(e.exit_status())
        }
    }
}

/// As [`run_with`], returning how the agent ended instead of an exit status, and without
/// setting up logging (`protocol::logging::init_stderr` is what [`run_with`] uses).
pub fn try_run_with<F>(args: &AgentArgs, build: F) -> Result<Ending, AgentError>
where
    F: FnOnce(&Setup<'_>, Option<Resume<'_>>) -> Result<Box<dyn Controller>, ControllerError>,
{
    // When the launcher started us, its death is ours, so that no agent outlives a crashed
    // launcher: the agent leaves at its next wake-up, as on SIGTERM. A world started by hand
    // is watched through the control block's lock instead.
    protocol::ipc::launcher::watch_launcher(protocol::ipc::signals::request_stop);
    // SIGINT or SIGTERM: the agent leaves cleanly at its next wake-up.
    let stop = protocol::ipc::signals::stop_on_signals(protocol::ipc::signals::Interrupt::Wake);
    watch_leaving(stop, args.robot);
    if args.scheduling == Scheduling::Batch {
        be_batch();
    }
    let agent = Agent::join(&args.options(), stop)?;
    let welcome = agent.welcome();
    let setup = Setup {
        robot: args.robot,
        params: &welcome.params,
        run_seed: welcome.run_seed,
        lua: welcome.lua.as_ref(),
    };
    let resume = welcome.resume.as_ref().map(|(tick, snapshot)| Resume {
        tick: *tick,
        snapshot,
    });
    let mut controller = build(&setup, resume).map_err(|source| match resume {
        Some(r) => AgentError::Resume {
            robot: args.robot,
            tick: r.tick,
            source,
        },
        None => AgentError::Controller(source),
    })?;
    let ending = agent.serve(controller.as_mut(), args.misbehave, stop);
    LEAVING.store(true, Ordering::SeqCst);
    // The controller's end (a Lua script's `destroy`, its state closing) runs here.
    drop(controller);
    ending
}

/// How long an agent that was asked to leave (a signal, its launcher's death) or whose run has
/// ended may take to get out before it exits where it is: a controller stuck in a call that
/// never returns (a Lua library call, say) would otherwise keep it, deaf to signals, forever.
pub const LEAVE_GRACE: Duration = Duration::from_secs(5);

/// Set once the run is over for this agent, before its controller is dropped.
static LEAVING: AtomicBool = AtomicBool::new(false);

/// Watches, on a thread of its own, for a request to leave; [`LEAVE_GRACE`] after it, a
/// process still there says so and exits with status 2.
fn watch_leaving(stop: &'static AtomicBool, robot: u32) {
    let spawned = std::thread::Builder::new()
        .name("leave-watch".into())
        .spawn(move || {
            while !stop.load(Ordering::SeqCst) && !LEAVING.load(Ordering::SeqCst) {
                std::thread::sleep(Duration::from_millis(50));
            }
            std::thread::sleep(LEAVE_GRACE);
            eprintln!(
                "{} {robot}: error: still in the controller {} s after being asked to leave (a \
                 call that never returns): exiting",
                program(),
                LEAVE_GRACE.as_secs()
            );
            // SAFETY: _exit ends the process at once; nothing of this thread needs dropping.
            unsafe { libc::_exit(2) }
        });
    if let Err(e) = spawned {
        tracing::warn!("cannot watch for a controller that never returns: {e}");
    }
}

/// Moves this process to SCHED_BATCH (no privilege needed); on failure it stays as it was.
fn be_batch() {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: plain syscall on this process with a parameter we own.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_BATCH, &param) } != 0 {
        tracing::warn!(
            "cannot switch to SCHED_BATCH: {}",
            std::io::Error::last_os_error()
        );
    }
}
