//! ARGoS Lua controllers: runs a foot-bot controller script written for ARGoS 3 (Lua 5.3) on
//! this simulator's sensor frames, one Lua state per robot.
//!
//! # What the script sees
//!
//! The global `robot` table of ARGoS's Lua controller, with ARGoS's names, types, units and
//! 1-based tables (the layout follows ARGoS's `lua_controller.cpp` and the foot-bot device
//! wrappers). The devices' tables exist for the devices the run's scenario declares
//! ([`LuaConfig::rig`]), as in ARGoS, where `robot.X` exists only if the experiment file
//! declares the device; each is its device's (`crate::devices`).
//!
//! - `robot.id`: the entity id, a string: the configured prefix followed by the robot's number
//!   (`rescuer1`).
//! - `robot.proximity[1..24]`: `{angle, value}`; written in place every tick.
//! - `robot.motor_ground[1..4]`: `{offset, value}`; `offset` is `{x, y}` in cm, where the
//!   scenario's `[ground]` puts the sensor (ARGoS gives a vector userdata with the same `.x`
//!   and `.y`); `value` written in place every tick.
//! - `robot.distance_scanner`: `enable()`, `disable()`, `set_rpm(n)`, `set_angle(a)` with the
//!   semantics of ARGoS's actuator ([`ScannerSetting`]), sent in each command, and
//!   `short_range` / `long_range`, new tables every tick (as ARGoS makes them) of
//!   `{angle, distance}`, distance in cm, -1 too close, -2 nothing.
//! - `robot.range_and_bearing[i]`: one new table per message heard every tick, as ARGoS makes
//!   them: `{range (cm), horizontal_bearing, vertical_bearing (0 in this 2D world), data}`, `data`
//!   a 1-based table of 10 bytes as Lua floats; entries past the new count are set to nil.
//!   `set_data(table)` (exactly 10 numbers), `set_data(i, value)`, `clear_data()`.
//! - `robot.wheels.set_velocity(left, right)`, cm/s.
//! - `robot.leds.set_single_color(i, color)` / `(i, r, g, b)` and `set_all_colors(color)` /
//!   `(r, g, b)`, with ARGoS's colour names and `"r,g,b[,a]"` strings; i in 1..13.
//! - `robot.random`: `uniform()`, `uniform(max)`, `uniform(min, max)`, `uniform_int(max)`,
//!   `uniform_int(min, max)` (a whole number returned as a float, as ARGoS returns it), `bernoulli([p])` (a
//!   boolean; p defaults to 0.5), `gaussian(stddev [, mean])`, `exponential(mean)`,
//!   `poisson(mean)` (an integer; ARGoS's inversion up to a mean of 700, an exact rejection
//!   method beyond, and a mean that is negative, not finite or above 10^12 an error), with
//!   ARGoS's formulas on this engine's generator.
//! - `robot.params`: the scenario's parameters, every value a string as ARGoS gives the XML
//!   attributes of `<params>` (`script` included).
//! - `log(...)` and `logerr(...)`: one line each, on the tracing target `lua` at debug level
//!   (`logerr`'s lines marked `err`), so that fifty robots logging every tick neither flood
//!   a terminal nor cost a formatted line; `RUST_LOG=lua=debug` shows both. `print` is `log`.
//!
//! `init` runs once after the script has loaded, `step` every tick after the readings are
//! written, `reset` and `destroy` when the runner calls [`LuaController::reset`] and
//! [`LuaController::destroy`] (a script without them gets a no-op). Whatever the script leaves
//! in the `robot` table's variables the experiment names (`LuaConfig::report`) after a step is
//! what the robot reports: the chain study reads `robot.in_chain` (a number other than 0, as the
//! study's loop functions read it; NaN is not one) and `robot.state`.
//!
//! # The sandbox
//!
//! The environment is [`lua_sandbox`]'s, the one the world's loop functions run in too; the
//! controller adds its `robot` table, `robot.random` and its budget, memory limit and folders.
//!
//! Lua 5.3 with its base, `string`, `table`, `math`, `utf8`, `coroutine` and `package`
//! libraries, plus what stock Lua 5.3 (built with `LUA_COMPAT_5_2`, as ARGoS links it) adds:
//! `math.pow`, `math.ldexp`, `math.frexp`, `math.cosh`, `math.sinh`, `math.tanh`, `math.log10`,
//! `math.atan2`, the `bit32` library and the `__ipairs` metamethod. Besides:
//!
//! - `dofile`, `loadfile` and `require` resolve relative paths against the working folder (the
//!   folder ARGoS was started in; [`LuaConfig::work_dir`]); `require` searches the script's own
//!   folder first, then the working folder (`?.lua`, `?/init.lua`), as ARGoS sets
//!   `package.path`. One rule for all three: the file, once `..` and symbolic links are
//!   resolved, lies inside the working folder or the script's folder, and is a regular file
//!   of at most [`LUA_SOURCE_MAX_BYTES`] (a FIFO or a device is refused before it is read).
//!   Only source files load (no bytecode, no C modules); `load` takes text only.
//! - `setmetatable` refuses a metatable with `__gc`: Lua runs finalizers with hooks off, out
//!   of the instruction budget's reach (in a step, and as the state closes).
//! - Randomness: `robot.random.*` draws from ChaCha8 stream [`LUA_RANDOM_STREAM_BASE`] + robot
//!   number of the run seed, `math.random` from stream [`LUA_MATH_STREAM_BASE`] + robot number;
//!   `math.randomseed(x)` restarts the latter from the run seed and `x`, so a script that seeds
//!   itself still gives the same run for the same run seed.
//! - `os` holds only `time()` (whole simulated seconds since the start), `clock()` (simulated
//!   seconds) and `difftime`; `io` and `debug` are absent except `debug.traceback`.
//! - Each call into the script (loading, `init`, `step`, `reset`, `destroy`) may execute at
//!   most [`LUA_INSTRUCTION_BUDGET`] Lua instructions, counted every [`HOOK_INTERVAL`]; a
//!   script that exceeds it stops with [`LuaError::Budget`] (`pcall` cannot swallow it), and
//!   since the count is of instructions, the same script stops at the same tick on every
//!   machine. A state may hold at most [`LUA_MEMORY_LIMIT`] bytes; past it the call stops
//!   (`pcall` cannot catch that either). A single library call that runs long in C (a
//!   pathological `string.find` pattern) never comes back to the budget: the world's deadline
//!   fails an agent stuck in one, and in process [`LuaSwarm`]'s watchdog does the same.
//!
//! # On LuaJIT
//!
//! Built with the `luajit` feature instead of `lua53` (the `robot-agent-luajit` program), the
//! same API runs on LuaJIT 2.1 with its Lua 5.2 extensions (`table.unpack`, `goto`, `load`
//! with a mode): Lua 5.1 underneath, so no integer subtype, no `utf8`, and `//` and the
//! bitwise operators are syntax errors; `bit32`, `math.pow` and `math.atan2` are as above,
//! Lua 5.1's extra globals (`loadstring`, `unpack`, `setfenv`, ...) are removed, and `ffi`,
//! `jit` and `bit` are not opened. There is no instruction budget (a count hook would keep
//! LuaJIT from compiling anything, and compiled code never calls it), so LuaJIT runs only
//! in agent processes, where the world's deadline stops an endless loop. The memory limit
//! holds. A script gives the same run on both engines unless its results depend on the
//! order of `pairs`, which differs between them.
//!
//! What stays outside determinism, as in Lua itself and in ARGoS: the order in which
//! `pairs`/`next` visit string, table or function keys (Lua seeds its string hashes from
//! addresses), `tostring` of tables and functions, and `collectgarbage("count")`. A script
//! whose decisions depend on them differs between runs; the study's script does not.
//!
//! # Snapshots
//!
//! [`LuaController::snapshot`] captures the script's data (everything reachable from the
//! globals, `package.loaded`, metatables and the upvalues of the functions the script defined
//! while loading), and the engine's own state (actuator settings, both generators), as bytes;
//! [`LuaController::restore`] loads the script again (which recreates its functions), then puts
//! that data back, so the restored controller continues where the captured one stopped. See
//! [`snapshot`] for what it cannot capture.

mod engine;
mod random;
mod robot;
mod robot_controller;
pub mod snapshot;
pub mod swarm;

// The scripts check Lua 5.3's integers, `_VERSION` and budget; LuaJIT's agent is tested end to
// end (tests/tests/e2e/lua.rs).
#[cfg(all(test, feature = "lua53"))]
mod tests;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use lua_sandbox::{Clock, Files, Spec, budget};
use mlua::{Lua, Value};
use protocol::devices::Rig;
use protocol::{Command, Report, ReportNames, SensorFrame};

pub use crate::devices::distance_scanner::ScannerSetting;
pub use engine::ENGINE;
pub use lua_sandbox::{HOOK_INTERVAL, LUA_SOURCE_MAX_BYTES, read_regular_file};
pub use robot::{Actuators, FOOTBOT_LEDS, Rgb};
pub(crate) use robot::{need_table, number, with_actuators};
pub use robot_controller::LuaRobot;
pub use snapshot::{LUA_SNAPSHOT_FORMAT, LUA_SNAPSHOT_MAX_BYTES};
pub use swarm::LuaSwarm;

/// `robot.random` of robot i draws from ChaCha8 stream `LUA_RANDOM_STREAM_BASE + i` of the run
/// seed: clear of the Rust controller's streams (`CONTROLLER_STREAM_BASE` = 2^32) and of small
/// stream numbers.
pub const LUA_RANDOM_STREAM_BASE: u64 = 2 << 32;
/// `math.random` of robot i draws from ChaCha8 stream `LUA_MATH_STREAM_BASE + i`.
pub const LUA_MATH_STREAM_BASE: u64 = 3 << 32;
/// Lua instructions one call into the script may execute (about a tenth of a second to a
/// second on a current core); the study's `step` needs a few thousand.
pub const LUA_INSTRUCTION_BUDGET: u64 = 50_000_000;
/// Bytes one robot's Lua state may allocate. Filling them with small tables takes about half
/// a second (docs/limits.md), well inside the world's default 2 s deadline, so that a script
/// that fills its memory fails for that, at the same tick, in process and in its agent alike.
pub const LUA_MEMORY_LIMIT: usize = 64 << 20;
/// The entity id prefix ARGoS experiments conventionally give foot-bots when none is set.
pub const DEFAULT_ID_PREFIX: &str = "fb";

/// Everything a Lua controller is made from.
#[derive(Clone, Debug, PartialEq)]
pub struct LuaConfig {
    /// The controller script.
    pub script: PathBuf,
    /// The folder relative paths in `dofile`, `loadfile` and `require` resolve against: the
    /// folder ARGoS was started in (for the study, the folder of `landmarks.argos`).
    pub work_dir: PathBuf,
    /// The robot's number (1-based in the scenarios).
    pub robot_id: u32,
    /// `robot.id` is this prefix followed by the robot's number.
    pub id_prefix: String,
    /// The number `robot.id` ends in when it is not the robot's own: an ARGoS file's robots
    /// are numbered within their `<distribute>` from its `base_num` (`base0`, `base1`, ...).
    pub id_number: Option<u32>,
    /// `robot.params`, as strings; `script` is added when absent.
    pub params: BTreeMap<String, String>,
    /// The run seed.
    pub seed: u64,
    /// Ticks per simulated second, for `os.time` and `os.clock`.
    pub tick_rate: f64,
    /// The devices the robot carries (`robot.X` exists for those only) and what the script
    /// sees of each before the first tick: the run's scenario's (`world::Scenario::rig`).
    pub rig: Rig,
    /// The `robot` table's variables the run's experiment reads after each step, by report
    /// slot (`ControllerParams::report`: the chain study's `state` and `in_chain`).
    pub report: ReportNames,
}

impl LuaConfig {
    /// A configuration with the defaults: the working folder is the script's folder, no
    /// parameters, 10 ticks per second, no device (a runner sets the scenario's rig).
    pub fn new(script: impl Into<PathBuf>, robot_id: u32, seed: u64) -> LuaConfig {
        let script = script.into();
        let work_dir = script
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."));
        LuaConfig {
            script,
            work_dir,
            robot_id,
            id_prefix: DEFAULT_ID_PREFIX.to_string(),
            id_number: None,
            params: BTreeMap::new(),
            seed,
            tick_rate: 10.0,
            rig: Rig::default(),
            report: ReportNames::NONE,
        }
    }

    /// Robot `robot`'s configuration from a run's Lua settings (the scenario's `[lua]`
    /// table and groups, as the world hands them to every agent): its program's script,
    /// working folder (the script's folder when the settings name none), id prefix and
    /// parameters, the number its `robot.id` ends in, and the run's clock; seed, rig and report still to set. A robot the settings give no program
    /// is refused.
    pub fn from_settings(
        settings: &protocol::lua::LuaSettings,
        robot: u32,
    ) -> Result<LuaConfig, String> {
        let (program, number) = settings.of(robot)?;
        let mut cfg = LuaConfig::new(&program.script, robot, 0);
        cfg.id_number = (number != robot).then_some(number);
        if let Some(dir) = &program.work_dir {
            cfg.work_dir = dir.into();
        }
        cfg.id_prefix = program.id_prefix.clone();
        cfg.params = program.params.iter().cloned().collect();
        cfg.tick_rate = settings.tick_rate;
        Ok(cfg)
    }

    /// This configuration for robot `robot` of a run seeded with `seed`: what a runner makes
    /// of one template per run.
    pub fn for_robot(&self, robot: u32, seed: u64) -> LuaConfig {
        LuaConfig {
            robot_id: robot,
            seed,
            ..self.clone()
        }
    }

    /// `robot.id`.
    pub fn entity_id(&self) -> String {
        format!(
            "{}{}",
            self.id_prefix,
            self.id_number.unwrap_or(self.robot_id)
        )
    }
}

/// Which call into the script failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    Load,
    Init,
    Step,
    Reset,
    Destroy,
}

impl std::fmt::Display for Phase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Phase::Load => "loading",
            Phase::Init => "init",
            Phase::Step => "step",
            Phase::Reset => "reset",
            Phase::Destroy => "destroy",
        })
    }
}

#[derive(Debug, thiserror::Error)]
pub enum LuaError {
    #[error("Lua script {path}: {problem}")]
    Script { path: String, problem: String },
    /// The message starts with `file:line:`.
    #[error("Lua syntax error: {message}")]
    Syntax { message: String },
    /// `message` carries Lua's message and its stack traceback.
    #[error("robot {robot}: Lua error in {phase} (tick {tick}): {message}")]
    Runtime {
        robot: u32,
        phase: Phase,
        tick: u64,
        message: String,
    },
    #[error(
        "robot {robot}: Lua {phase} (tick {tick}) ran more than LUA_INSTRUCTION_BUDGET ({budget}) instructions, stopped: {traceback}"
    )]
    Budget {
        robot: u32,
        phase: Phase,
        tick: u64,
        budget: u64,
        traceback: String,
    },
    #[error(
        "robot {robot}: Lua {phase} (tick {tick}) needed more than LUA_MEMORY_LIMIT ({limit} bytes)"
    )]
    Memory {
        robot: u32,
        phase: Phase,
        tick: u64,
        limit: usize,
    },
    /// State a snapshot cannot hold; `path` names where it is (`sensed[3].co`).
    #[error("Lua snapshot: {path} holds {what}, which a snapshot cannot capture ({why})")]
    Unsnapshottable {
        path: String,
        what: String,
        why: &'static str,
    },
    /// A check's load or `init` that did not return: a library call or a finalizer that never
    /// comes back to the instruction budget.
    #[error(
        "robot {robot}: loading the Lua script and its init did not return within {secs} s (a \
         library call that never returns, such as a pathological string.find?)"
    )]
    Stuck { robot: u32, secs: f64 },
    /// A signal came while a check loaded the script.
    #[error("interrupted while the Lua script loaded")]
    Interrupted,
    #[error("Lua snapshot of {len} bytes is larger than LUA_SNAPSHOT_MAX_BYTES ({max})")]
    SnapshotTooLarge { len: usize, max: usize },
    #[error("Lua snapshot is malformed: {0}")]
    Malformed(String),
    #[error("Lua engine: {0}")]
    Engine(String),
}

/// How a runner of [`crate::Controller`]s reports a Lua failure: load failures are setup
/// errors, failures of a call into the script step errors at their tick, and a snapshot the
/// engine refuses to write or read a snapshot error.
impl From<LuaError> for crate::ControllerError {
    fn from(e: LuaError) -> Self {
        use crate::ControllerError as C;
        match e {
            LuaError::Script { .. }
            | LuaError::Syntax { .. }
            | LuaError::Engine(_)
            | LuaError::Stuck { .. }
            | LuaError::Interrupted => C::Setup(e.to_string()),
            LuaError::Runtime { tick, .. }
            | LuaError::Budget { tick, .. }
            | LuaError::Memory { tick, .. } => C::Step {
                tick,
                reason: e.to_string(),
            },
            LuaError::Unsnapshottable { .. } => C::Snapshot(e.to_string()),
            LuaError::SnapshotTooLarge { len, .. } => C::SnapshotTooLarge { len },
            LuaError::Malformed(m) => C::Restore(crate::SnapshotError::Malformed(m)),
        }
    }
}

/// One robot's ARGoS Lua controller.
pub struct LuaController {
    lua: Lua,
    robot_id: u32,
    rig: Rig,
    /// The variables the experiment reads, by slot.
    report: ReportNames,
    known: snapshot::Known,
    tick: u64,
}

impl std::fmt::Debug for LuaController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LuaController")
            .field("robot_id", &self.robot_id)
            .field("tick", &self.tick)
            .finish_non_exhaustive()
    }
}

/// How long loading a script and running its `init` may take in a check before a run (both
/// are held to the instruction budget; this bounds a library call that never returns).
pub const LUA_CHECK_TIMEOUT: Duration = Duration::from_secs(20);

/// Loads the script as a controller would (its files, its requires, `init`) and drops it: for
/// a launcher to refuse a broken script before the run starts. Returns what `init` left in
/// the actuators. The load runs on a thread of its own: one that has not finished after
/// [`LUA_CHECK_TIMEOUT`], or when `stop` is set, is left where it is (a call stuck in C
/// cannot be stopped; the process's exit ends it) and reported.
pub fn check(cfg: &LuaConfig, stop: &AtomicBool) -> Result<Actuators, LuaError> {
    let (tx, rx) = std::sync::mpsc::channel();
    let theirs = cfg.clone();
    std::thread::Builder::new()
        .name("lua-check".into())
        .spawn(move || {
            let _ = tx.send(LuaController::new(&theirs).map(|c| c.actuators()));
        })
        .map_err(|e| LuaError::Engine(format!("cannot start a thread to load the script: {e}")))?;
    let started = Instant::now();
    loop {
        match rx.recv_timeout(Duration::from_millis(20)) {
            Ok(loaded) => return loaded,
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                return Err(LuaError::Engine(
                    "the thread loading the script died".into(),
                ));
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
        }
        if stop.load(Ordering::Relaxed) {
            return Err(LuaError::Interrupted);
        }
        if started.elapsed() > LUA_CHECK_TIMEOUT {
            return Err(LuaError::Stuck {
                robot: cfg.robot_id,
                secs: LUA_CHECK_TIMEOUT.as_secs_f64(),
            });
        }
    }
}

impl LuaController {
    /// A new state, the `robot` table, the script loaded and its `init` run.
    pub fn new(cfg: &LuaConfig) -> Result<LuaController, LuaError> {
        let mut c = LuaController::load(cfg)?;
        c.call(Phase::Init, "init", true)?;
        Ok(c)
    }

    /// Everything but `init`: a state with the script's functions defined, the starting point
    /// of both [`Self::new`] and [`Self::restore`].
    fn load(cfg: &LuaConfig) -> Result<LuaController, LuaError> {
        let engine = |e: mlua::Error| LuaError::Engine(e.to_string());
        let lua = lua_sandbox::state(&Spec {
            memory_limit: LUA_MEMORY_LIMIT,
            budget: (LUA_INSTRUCTION_BUDGET, "LUA_INSTRUCTION_BUDGET"),
            files: Some(Files {
                work_dir: &cfg.work_dir,
                script: &cfg.script,
            }),
            clock: Clock {
                robot: Some(cfg.robot_id),
                tick: 0,
                tick_rate: cfg.tick_rate,
            },
            random: (cfg.seed, random::math_stream(cfg.robot_id)),
        })
        .map_err(engine)?;
        random::install(&lua, cfg).map_err(engine)?;
        robot::install(&lua, cfg).map_err(engine)?;

        let mut c = LuaController {
            lua,
            robot_id: cfg.robot_id,
            rig: cfg.rig,
            report: cfg.report,
            known: snapshot::Known::default(),
            tick: 0,
        };
        let chunk = lua_sandbox::load_file(&c.lua, &cfg.script, None).map_err(|e| match e {
            lua_sandbox::LoadError::Io(problem) => LuaError::Script {
                path: cfg.script.display().to_string(),
                problem,
            },
            lua_sandbox::LoadError::Lua(e) => c.classify(Phase::Load, e),
        })?;
        c.run(Phase::Load, || chunk.call::<()>(()))?;
        for name in ["init", "step"] {
            if !matches!(c.lua.globals().raw_get(name), Ok(Value::Function(_))) {
                return Err(LuaError::Script {
                    path: cfg.script.display().to_string(),
                    problem: format!("defines no function `{name}` (ARGoS calls it)"),
                });
            }
        }
        c.known = snapshot::Known::collect(&c.lua).map_err(engine)?;
        Ok(c)
    }

    /// Writes `frame` into the `robot` table, runs `step`, and writes tick, robot id, the
    /// devices' settings and the report into `out`; `snapshot` and `timing` are the runner's (see
    /// [`Self::snapshot`]).
    ///
    /// The report holds, slot by slot, the `robot` table's variables the experiment named
    /// (`LuaConfig::report`), as [`Self::report`] reads them. An error leaves `out`
    /// untouched; the runner fails the robot at this tick.
    pub fn step(&mut self, frame: &SensorFrame, out: &mut Command) -> Result<(), LuaError> {
        self.tick = frame.tick;
        self.set_clock();
        let lua = self.lua.clone();
        let rig = self.rig;
        self.run(Phase::Step, || robot::write_readings(&lua, &rig, frame))?;
        self.call(Phase::Step, "step", true)?;
        self.write_command(frame.tick, out);
        Ok(())
    }

    /// The answer to frame 0, the world before its first step, the moment ARGoS runs `init`:
    /// what `init` set, and the report after it; `step` is not called. So, as in ARGoS, whose
    /// every tick acts before it senses, wheels set in `init` move the robot during tick 1, a
    /// message set there is heard at tick 1, and `step` first runs on tick 1's readings.
    pub fn first(&mut self, frame: &SensorFrame, out: &mut Command) -> Result<(), LuaError> {
        self.tick = frame.tick;
        self.set_clock();
        self.write_command(frame.tick, out);
        Ok(())
    }

    /// The devices' settings and the report into `out`, for `tick`.
    fn write_command(&self, tick: u64, out: &mut Command) {
        out.report = Report::answer(&self.report, |name| robot::read_report(&self.lua, name));
        let act = self.actuators();
        out.tick = tick;
        out.robot_id = self.robot_id;
        out._reserved = 0;
        crate::devices::command(&act.devices, &self.rig, out);
    }

    /// The `robot` table's variable `name` after the last step: a number, or a table's
    /// `encoding` (the study's script keeps its state so); `None` for anything else.
    pub fn report(&self, name: &str) -> Option<f64> {
        robot::read_report(&self.lua, name)
    }

    /// Runs the script's `reset`, as ARGoS does when an experiment is reset.
    pub fn reset(&mut self) -> Result<(), LuaError> {
        self.call(Phase::Reset, "reset", false)
    }

    /// Runs the script's `destroy`, as ARGoS does when the robot is removed.
    pub fn destroy(&mut self) -> Result<(), LuaError> {
        self.call(Phase::Destroy, "destroy", false)
    }

    /// The actuator settings the script has made so far (they persist between ticks, as ARGoS
    /// actuators do). Wheels, message and the distance scanner's drive travel in [`Command`];
    /// the LEDs have no field in it, so a runner reads them here.
    pub fn actuators(&self) -> Actuators {
        *self
            .lua
            .app_data_ref::<Actuators>()
            .expect("actuators are set at creation")
    }

    pub fn robot_id(&self) -> u32 {
        self.robot_id
    }

    /// The tick of the last step (0 before the first).
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// The script's data and the engine's state, at most [`LUA_SNAPSHOT_MAX_BYTES`] bytes.
    pub fn snapshot(&self) -> Result<Vec<u8>, LuaError> {
        snapshot::encode(self)
    }

    /// A controller that continues exactly where the one that wrote `bytes` stopped: the
    /// script is loaded again (not initialised), then its data put back. `cfg` must be the
    /// configuration the snapshot's controller was made with.
    pub fn restore(cfg: &LuaConfig, bytes: &[u8]) -> Result<LuaController, LuaError> {
        let mut c = LuaController::load(cfg)?;
        snapshot::decode(&mut c, bytes)?;
        c.set_clock();
        Ok(c)
    }

    fn set_clock(&self) {
        lua_sandbox::set_tick(&self.lua, self.tick);
    }

    /// Calls the global function `name`; a missing one is an error when `required`.
    fn call(&mut self, phase: Phase, name: &str, required: bool) -> Result<(), LuaError> {
        let f = match self.lua.globals().get::<Value>(name) {
            Ok(Value::Function(f)) => f,
            Ok(Value::Nil) if !required => return Ok(()),
            Ok(other) => {
                return Err(LuaError::Runtime {
                    robot: self.robot_id,
                    phase,
                    tick: self.tick,
                    message: format!(
                        "the global `{name}` is a {}, not a function",
                        other.type_name()
                    ),
                });
            }
            Err(e) => return Err(self.classify(phase, e)),
        };
        self.run(phase, || f.call::<()>(()))
    }

    /// Runs `body` with a fresh instruction budget and turns its failure into a [`LuaError`].
    fn run<T>(&self, phase: Phase, body: impl FnOnce() -> mlua::Result<T>) -> Result<T, LuaError> {
        budget::reset(&self.lua);
        let result = body();
        let exhausted = budget::exhausted(&self.lua);
        match result {
            Ok(v) if !exhausted => Ok(v),
            Ok(_) => Err(LuaError::Budget {
                robot: self.robot_id,
                phase,
                tick: self.tick,
                budget: LUA_INSTRUCTION_BUDGET,
                traceback: String::new(),
            }),
            Err(e) if exhausted => Err(LuaError::Budget {
                robot: self.robot_id,
                phase,
                tick: self.tick,
                budget: LUA_INSTRUCTION_BUDGET,
                traceback: traceback_of(&e),
            }),
            Err(e) => Err(self.classify(phase, e)),
        }
    }

    fn classify(&self, phase: Phase, e: mlua::Error) -> LuaError {
        // Lua's auxiliary library reports a failed buffer allocation as a runtime error.
        let out_of_memory = matches!(root_cause(&e), mlua::Error::MemoryError(_))
            || e.to_string().contains("not enough memory");
        if out_of_memory {
            return LuaError::Memory {
                robot: self.robot_id,
                phase,
                tick: self.tick,
                limit: LUA_MEMORY_LIMIT,
            };
        }
        match root_cause(&e) {
            mlua::Error::SyntaxError { message, .. } => LuaError::Syntax {
                message: message.clone(),
            },
            _ => LuaError::Runtime {
                robot: self.robot_id,
                phase,
                tick: self.tick,
                message: e.to_string().trim_end().to_string(),
            },
        }
    }

    pub(crate) fn lua(&self) -> &Lua {
        &self.lua
    }
}

fn root_cause(e: &mlua::Error) -> &mlua::Error {
    match e {
        mlua::Error::CallbackError { cause, .. } => root_cause(cause),
        mlua::Error::WithContext { cause, .. } => root_cause(cause),
        other => other,
    }
}

/// The stack traceback part of an error's text.
fn traceback_of(e: &mlua::Error) -> String {
    let text = e.to_string();
    match text.find("stack traceback:") {
        Some(at) => text[at..].trim_end().to_string(),
        None => text.trim_end().to_string(),
    }
}
