//! The one runner: executes a [`RunSpec`] in this process or as a world server with one agent
//! process per robot. `launch run`, `batch`, `soak` and `bench` all run their experiments
//! through [`run`], so that a spec means the same whichever command built it.

pub mod distributed;
pub mod inproc;

use std::error::Error;
use std::sync::atomic::AtomicBool;

use clap::ValueEnum;
use world::run::RunSpec;
use world::run::latency::LatencySummary;
use world::run::session::{LossCause, RunResult};

/// Where a run's controllers run (`--transport`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum TransportKind {
    /// Every controller in this process (the oracle).
    Inproc,
    /// A world server and one robot-agent process per robot over iceoryx2 shared memory.
    Shm,
}

/// How a spec is executed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Exec {
    /// The world and every controller in this process.
    InProcess,
    /// A world server and one agent process per robot.
    Distributed {
        /// Names every service and file of the run (a fresh one when `None`).
        run_id: Option<String>,
        /// The world's progress line on stderr, once a second.
        progress: bool,
    },
}

impl Exec {
    /// `transport` with the distributed run's defaults: a fresh run id, no progress line.
    pub fn quiet(transport: TransportKind) -> Exec {
        match transport {
            TransportKind::Inproc => Exec::InProcess,
            TransportKind::Shm => Exec::Distributed {
                run_id: None,
                progress: false,
            },
        }
    }
}

/// What a run gives back.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    pub result: RunResult,
    /// When the spec asks for latencies.
    pub latency: Option<LatencySummary>,
}

/// Runs `spec` as `exec` says. `stop` (set by a signal handler) stops it in order after the
/// current tick, with every figure computed so far (`interrupted` in the result).
///
/// A Lua script is loaded once first, as robot 1's controller: one that does not load (a
/// syntax error, a missing file, an error in `init`) is refused before anything starts.
pub fn run(spec: &RunSpec, exec: &Exec, stop: &AtomicBool) -> Result<Outcome, Box<dyn Error>> {
    check_lua(spec)?;
    match exec {
        Exec::InProcess => inproc::run(spec, stop),
        Exec::Distributed { run_id, progress } => {
            distributed::run(spec, run_id.as_deref(), *progress, stop)
        }
    }
}

/// Loads `spec`'s Lua script as robot 1's controller, if it has one: a script that does not
/// load stops the run before it starts. Warns (once per process) when the distance scanner
/// the script set up in `init` is not the one the world simulates.
fn check_lua(spec: &RunSpec) -> Result<(), Box<dyn Error>> {
    let Some(template) = lua_template(spec) else {
        return Ok(());
    };
    let lua = robot_agent::lua::LuaController::new(&template.for_robot(1, spec.seed))
        .map_err(|e| format!("the Lua controller does not load: {e}"))?;
    static WARNED: AtomicBool = AtomicBool::new(false);
    if let Some(w) = scanner_mismatch(&lua.actuators().scanner, &spec.scenario.scanner)
        && !WARNED.swap(true, std::sync::atomic::Ordering::Relaxed)
    {
        eprintln!("launch: warning: {w}");
    }
    Ok(())
}

/// The world's distance scanner turns (or stays locked) as the scenario's `[scanner]` table
/// says, the same for every robot and the whole run, and is always on: a command carries no
/// scanner setting. What a script asks for in `init` is compared with it, so that a script
/// that wants another scanner is told how to get it.
fn scanner_mismatch(
    script: &robot_agent::lua::ScannerSetting,
    world: &world::sim::scenario::ScannerSpec,
) -> Option<String> {
    use robot_agent::lua::ScannerDrive;
    use world::sim::scenario::ScannerMode;
    if !script.enabled {
        return Some(
            "robot 1's script leaves the distance scanner disabled after init, but the world's \
             scanner always reads (as the scenario's [scanner] table says): its readings are \
             there all the same"
                .into(),
        );
    }
    let same = match (script.drive, world.mode) {
        (ScannerDrive::Angle(a), ScannerMode::Angle) => {
            let wrap = |x: f64| x.rem_euclid(2.0 * std::f64::consts::PI);
            (wrap(a) - wrap(world.value)).abs() < 1e-9
        }
        (ScannerDrive::Rpm(rpm), ScannerMode::Rpm | ScannerMode::RadPerS) => {
            (rpm * std::f64::consts::PI / 30.0 - world.omega()).abs() < 1e-9
        }
        _ => false,
    };
    if same {
        return None;
    }
    let asked = match script.drive {
        ScannerDrive::Angle(a) => format!("locked at {a} rad (set_angle)"),
        ScannerDrive::Rpm(rpm) => format!("turning at set_rpm({rpm})"),
    };
    let hint = match script.drive {
        ScannerDrive::Angle(a) => format!("--set scanner.mode=angle --set scanner.value={a}"),
        ScannerDrive::Rpm(rpm) => format!("--set scanner.mode=rpm --set scanner.value={rpm}"),
    };
    Some(format!(
        "robot 1's script sets the distance scanner {asked}, but the world's scanner follows the \
         scenario's [scanner] table ({:?}, value {}): for the script's, {hint}",
        world.mode, world.value
    ))
}

/// The Lua controller of `spec`'s robots (robot id and seed still to set), when the
/// scenario has a `[lua]` table: the one reading of that table for both transports.
pub fn lua_template(spec: &RunSpec) -> Option<robot_agent::lua::LuaConfig> {
    let lua = spec.scenario.lua.as_ref()?;
    let mut cfg = robot_agent::lua::LuaConfig::new(&lua.script, 0, spec.seed);
    if let Some(dir) = &lua.work_dir {
        cfg.work_dir = dir.into();
    }
    cfg.id_prefix = lua.id_prefix.clone();
    cfg.params = lua.param_strings();
    cfg.tick_rate = spec.scenario.tick_rate;
    Some(cfg)
}

/// What a robot's controller said as it failed: the text of its error, multi-line for a Lua
/// traceback.
#[derive(Clone, Debug, PartialEq)]
pub struct Detail {
    pub robot: u32,
    pub text: String,
}

/// Gives each fault of a robot that failed (not a respawn) what its controller said, when it
/// said something.
pub fn attach_details(result: &mut RunResult, details: Vec<Detail>) {
    for d in details {
        if let Some(f) = result
            .faults
            .iter_mut()
            .find(|f| f.robot == d.robot && f.kind != LossCause::Respawned && f.detail.is_none())
        {
            f.detail = Some(d.text);
        }
    }
}
