//! Loop functions written in Lua (`experiment = "lua"`, `[loop_functions]`): an experiment
//! script with ARGoS's hooks, run in the world, which owns the ground truth.
//!
//! The script defines any of the global functions `init`, `pre_step`, `post_step`,
//! `is_experiment_finished`, `reset` and `destroy` (ARGoS's `CLoopFunctions` names, in Lua's
//! case). Before each call the world sets:
//!
//! * `loop.tick` (the tick the hook belongs to), `loop.tick_rate`, `loop.arena`
//!   (`{min = {x, y}, max = {x, y}}`, metres);
//! * `loop.robots[i]`, one table per robot in id order: `id`, `alive`,
//!   `pose = {x, y, yaw}` (metres, radians, the yaw in [-pi, pi]), `vars.NAME` for each name of
//!   [`LoopFunctionsSpec::reads`] (what the controller's `robot.NAME` held after its last
//!   step, through the report every command carries), and `readings`, the robot's last sensor
//!   frame, each device's reading in its serde form, made only when the script reads it;
//!   `loop.robot(i)` is the same table, or an error naming `i` when no robot has that number;
//! * `floor.paint(min_x, min_y, max_x, max_y, grey)` and `floor.set_background(grey)`: the
//!   ground sensors read the new floor from the next sensing on ([`crate::sim::arena::Arena::paint`]);
//!   `floor.grey_at(x, y)` reads it;
//! * `output.row{NAME = number, ...}`: the tick's output row; `output.metric(NAME, number)`:
//!   a final figure (the last value set wins). Both are the run's result
//!   ([`LoopOutput`]), which `launch run`, `batch` and `report` show.
//!
//! The script runs in a controller's sandbox ([`lua_sandbox`]), without file loading: no
//! `io`, no `dofile`, `loadfile` or `require`, text only, `os` with simulated time only
//! (`os.clock()` is `loop.tick / loop.tick_rate`), `log` and `print` on the tracing target
//! `lua`. `math.random` and `math.randomseed` behave as in a controller, drawn from ChaCha8
//! stream [`LOOP_MATH_STREAM`] of the run seed (no robot's stream), so that a run that draws
//! in its loop functions is the same in process and with agent processes: the loop functions
//! run in the world in both. Each hook may execute at most [`LOOP_INSTRUCTION_BUDGET`]
//! instructions (counted, so it stops at the same tick on every machine; `pcall` cannot
//! swallow it) and the state at most [`LOOP_MEMORY_LIMIT`] bytes. An error, a runaway hook or
//! a bad output value becomes the run's [`LoopFault`], naming the script, its line and the
//! tick; the run ends there, with the rows and metrics so far.

use std::collections::BTreeMap;
use std::path::Path;

use lua_sandbox::{Clock, Spec, budget};
use mlua::{Function, Lua, LuaSerdeExt, Table, Value};
use protocol::{Report, ReportNames, SensorFrame};
use serde::{Deserialize, Serialize};

use crate::experiment::{LoopFunctions, Tick, chain::StopRule};
use crate::sim::arena::Arena;
use crate::sim::body::Body;
use crate::sim::scenario::{FloorRect, Scenario};

/// Lua instructions one hook may execute, as a controller's step.
pub const LOOP_INSTRUCTION_BUDGET: u64 = 50_000_000;
/// Bytes the loop functions' Lua state may allocate.
pub const LOOP_MEMORY_LIMIT: usize = 256 << 20;
/// The ChaCha8 stream of the run seed that the script's `math.random` draws from: the loop
/// functions' own, clear of the world's and every robot's.
pub const LOOP_MATH_STREAM: u64 = u64::from_le_bytes(*b"loopmath");

/// `[loop_functions]`: the script and the controllers' variables it reads.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoopFunctionsSpec {
    /// The script; a relative path is relative to the scenario file's folder.
    pub script: String,
    /// The `robot` table variables the script reads of every controller (`vars.NAME`): at
    /// most [`protocol::REPORT_SLOTS`], sent in each command's report, so that an agent
    /// sends these and no others.
    #[serde(default)]
    pub reads: Vec<String>,
}

impl LoopFunctionsSpec {
    /// The report's slots: [`LoopFunctionsSpec::reads`] in order.
    pub fn report_names(&self) -> Result<ReportNames, String> {
        let names: Vec<&str> = self.reads.iter().map(String::as_str).collect();
        ReportNames::new(&names)
    }
}

/// What loop functions wrote: the run's per-tick rows and final metrics, and the fault that
/// ended it early, if one did.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LoopOutput {
    #[serde(default)]
    pub metrics: BTreeMap<String, f64>,
    #[serde(default)]
    pub rows: Vec<OutputRow>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fault: Option<LoopFault>,
}

/// One `output.row{...}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OutputRow {
    pub tick: u64,
    pub values: BTreeMap<String, f64>,
}

/// Why the loop functions stopped the run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LoopFault {
    pub tick: u64,
    /// The hook that failed (`load` for the script's own chunk).
    pub hook: String,
    /// Lua's message: `script:line: what`.
    pub message: String,
}

impl std::fmt::Display for LoopFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "loop functions failed in {} at tick {}: {}",
            self.hook, self.tick, self.message
        )
    }
}

/// A change the script made to the floor, applied by the world after the hook.
#[derive(Clone, Debug, PartialEq)]
pub enum FloorChange {
    Paint(FloorRect),
    Background(f64),
}

/// What one hook sees of the world.
struct View<'a> {
    bodies: &'a [Body],
    reports: &'a [Report],
    frames: &'a [SensorFrame],
}

/// What the script's `floor` and `output` functions have asked for during a hook.
#[derive(Default)]
struct Requests {
    floor: Vec<FloorChange>,
    rows: BTreeMap<String, f64>,
    metrics: BTreeMap<String, f64>,
}

pub struct LuaLoop {
    /// `None` once a hook has failed: nothing more is called.
    lua: Option<Lua>,
    script: String,
    reads: ReportNames,
    tick_rate: f64,
    arena: ([f64; 2], [f64; 2]),
    floor: Vec<FloorChange>,
    output: LoopOutput,
    finished: bool,
    /// The last tick a hook saw.
    tick: u64,
    /// The variables each robot last reported, for the digest.
    vars: Vec<Report>,
}

impl LuaLoop {
    /// The script of `scenario`'s `[loop_functions]`, loaded, for `robots` robots of a run
    /// seeded with `seed`.
    pub fn new(scenario: &Scenario, robots: usize, seed: u64) -> LuaLoop {
        let spec = scenario
            .loop_functions
            .clone()
            .unwrap_or(LoopFunctionsSpec {
                script: String::new(),
                reads: Vec::new(),
            });
        let mut lf = LuaLoop {
            lua: None,
            script: spec.script.clone(),
            reads: scenario.controller.report,
            tick_rate: scenario.tick_rate,
            arena: (scenario.arena.min, scenario.arena.max),
            floor: Vec::new(),
            output: LoopOutput::default(),
            finished: false,
            tick: 0,
            vars: vec![Report::NONE; robots],
        };
        match load(&spec.script, scenario.tick_rate, seed) {
            Ok(lua) => lf.lua = Some(lua),
            Err(message) => lf.fail(0, "load", message),
        }
        lf
    }

    /// The rows, metrics and fault so far.
    pub fn output(&self) -> &LoopOutput {
        &self.output
    }

    /// The script as the scenario names it.
    pub fn script(&self) -> &str {
        &self.script
    }

    fn fail(&mut self, tick: u64, hook: &str, message: String) {
        tracing::error!(target: "loop_functions", tick, hook, "{message}");
        self.output.fault = Some(LoopFault {
            tick,
            hook: hook.to_string(),
            message,
        });
        self.lua = None;
    }

    /// Runs `hook` if the script defines it, returning what it returned.
    fn call(&mut self, hook: &str, tick: u64, view: View<'_>) -> Option<bool> {
        let lua = self.lua.as_ref()?;
        let outcome = run_hook(
            lua,
            hook,
            tick,
            self.tick_rate,
            self.arena,
            &self.reads,
            &view,
        );
        let requests = lua.remove_app_data::<Requests>().unwrap_or_default();
        match outcome {
            Ok(returned) => {
                self.floor.extend(requests.floor);
                if !requests.rows.is_empty() {
                    self.output.rows.push(OutputRow {
                        tick,
                        values: requests.rows,
                    });
                }
                self.output.metrics.extend(requests.metrics);
                Some(returned)
            }
            Err(e) => {
                // What the hook wrote before it failed is kept.
                self.output.metrics.extend(requests.metrics);
                self.fail(tick, hook, message_of(&e));
                None
            }
        }
    }
}

/// Lua's message without mlua's wrapping: `script:line: what`.
fn message_of(e: &mlua::Error) -> String {
    match e {
        mlua::Error::RuntimeError(m) | mlua::Error::SyntaxError { message: m, .. } => m.clone(),
        mlua::Error::CallbackError { cause, traceback } => {
            // An error raised by one of the world's functions (`loop.robot`, `output.row`) or
            // by the sandbox's (an exhausted budget) carries no position: the script's
            // innermost frame in the traceback is it.
            let cause = message_of(cause);
            let at = traceback
                .lines()
                .map(str::trim)
                .find(|l| {
                    !l.starts_with('[')
                        && !l.starts_with("stack traceback")
                        && !l.starts_with(lua_sandbox::GUARDS_CHUNK)
                        && l.contains(": in ")
                })
                .and_then(|l| l.split(": in ").next());
            match at {
                Some(at) if !cause.starts_with(at) => format!("{at}: {cause}"),
                _ => cause,
            }
        }
        mlua::Error::MemoryError(m) => format!("out of memory ({LOOP_MEMORY_LIMIT} bytes): {m}"),
        other => other.to_string(),
    }
}

/// A fresh state with the script loaded and its chunk run.
fn load(script: &str, tick_rate: f64, seed: u64) -> Result<Lua, String> {
    let lua = lua_sandbox::state(&Spec {
        memory_limit: LOOP_MEMORY_LIMIT,
        budget: (LOOP_INSTRUCTION_BUDGET, "LOOP_INSTRUCTION_BUDGET"),
        files: None,
        clock: Clock {
            robot: None,
            tick: 0,
            tick_rate,
        },
        random: (seed, LOOP_MATH_STREAM),
    })
    .and_then(|lua| install_tables(&lua, &lua.globals()).map(|()| lua))
    .map_err(|e| format!("{script}: cannot set up Lua: {e}"))?;
    lua.set_app_data(Requests::default());
    let chunk = lua_sandbox::load_file(&lua, Path::new(script), None).map_err(|e| match e {
        lua_sandbox::LoadError::Io(why) => format!("{script}: {why}"),
        lua_sandbox::LoadError::Lua(e) => message_of(&e),
    })?;
    budget::reset(&lua);
    chunk.call::<()>(()).map_err(|e| message_of(&e))?;
    lua.remove_app_data::<Requests>();
    Ok(lua)
}

fn finite(v: f64, what: &str) -> mlua::Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(mlua::Error::runtime(format!(
            "{what}: {v} is not a finite number"
        )))
    }
}

fn requests(lua: &Lua) -> mlua::AppDataRefMut<'_, Requests> {
    if lua.app_data_ref::<Requests>().is_none() {
        lua.set_app_data(Requests::default());
    }
    lua.app_data_mut::<Requests>()
        .expect("the requests were just set")
}

fn install_tables(lua: &Lua, g: &Table) -> mlua::Result<()> {
    let floor = lua.create_table()?;
    floor.raw_set(
        "paint",
        lua.create_function(|lua, (x0, y0, x1, y1, grey): (f64, f64, f64, f64, f64)| {
            for (v, w) in [(x0, "min_x"), (y0, "min_y"), (x1, "max_x"), (y1, "max_y")] {
                finite(v, &format!("floor.paint {w}"))?;
            }
            if !(0.0..=1.0).contains(&grey) {
                return Err(mlua::Error::runtime(format!(
                    "floor.paint: grey {grey} is not in 0..1"
                )));
            }
            if x0 > x1 || y0 > y1 {
                return Err(mlua::Error::runtime(format!(
                    "floor.paint: min ({x0}, {y0}) is not below max ({x1}, {y1})"
                )));
            }
            requests(lua).floor.push(FloorChange::Paint(FloorRect {
                name: "loop_functions".to_string(),
                min: [x0, y0],
                max: [x1, y1],
                grey,
            }));
            Ok(())
        })?,
    )?;
    floor.raw_set(
        "set_background",
        lua.create_function(|lua, grey: f64| {
            if !(0.0..=1.0).contains(&grey) {
                return Err(mlua::Error::runtime(format!(
                    "floor.set_background: grey {grey} is not in 0..1"
                )));
            }
            requests(lua).floor.push(FloorChange::Background(grey));
            Ok(())
        })?,
    )?;
    g.raw_set("floor", floor)?;
    let output = lua.create_table()?;
    output.raw_set(
        "row",
        lua.create_function(|lua, row: Table| {
            let mut values = BTreeMap::new();
            for pair in row.pairs::<Value, Value>() {
                let (k, v) = pair?;
                let Value::String(k) = k else {
                    return Err(mlua::Error::runtime(format!(
                        "output.row: a column's name must be a string, not a {}",
                        k.type_name()
                    )));
                };
                let name = k.to_str()?.to_string();
                let v = match v {
                    Value::Integer(i) => i as f64,
                    Value::Number(n) => n,
                    Value::Boolean(b) => f64::from(u8::from(b)),
                    other => {
                        return Err(mlua::Error::runtime(format!(
                            "output.row: column {name:?} is a {}, not a number",
                            other.type_name()
                        )));
                    }
                };
                values.insert(name.clone(), finite(v, &format!("output.row {name:?}"))?);
            }
            requests(lua).rows.extend(values);
            Ok(())
        })?,
    )?;
    output.raw_set(
        "metric",
        lua.create_function(|lua, (name, value): (String, f64)| {
            let value = finite(value, &format!("output.metric {name:?}"))?;
            requests(lua).metrics.insert(name, value);
            Ok(())
        })?,
    )?;
    g.raw_set("output", output)?;
    g.raw_set("loop", lua.create_table()?)?;
    Ok(())
}

/// Sets `loop` for the hook, calls it under a fresh budget and reads what it returned
/// (`is_experiment_finished`'s answer; false for the others).
fn run_hook(
    lua: &Lua,
    hook: &str,
    tick: u64,
    tick_rate: f64,
    arena: ([f64; 2], [f64; 2]),
    reads: &ReportNames,
    view: &View<'_>,
) -> mlua::Result<bool> {
    let g = lua.globals();
    let Value::Function(f) = g.get::<Value>(hook)? else {
        return Ok(false);
    };
    budget::reset(lua);
    lua_sandbox::set_tick(lua, tick);
    lua.set_app_data(Requests::default());
    lua.scope(|scope| {
        let lp: Table = g.get("loop")?;
        lp.raw_set("tick", tick)?;
        lp.raw_set("tick_rate", tick_rate)?;
        let a = lua.create_table()?;
        a.raw_set("min", lua.create_sequence_from(arena.0)?)?;
        a.raw_set("max", lua.create_sequence_from(arena.1)?)?;
        lp.raw_set("arena", a)?;
        let readings = scope.create_function(|lua, id: i64| {
            let frame = usize::try_from(id - 1)
                .ok()
                .and_then(|i| view.frames.get(i))
                .ok_or_else(|| no_robot(id, view.bodies.len()))?;
            lua.to_value(frame)
        })?;
        let robots = lua.create_table()?;
        let meta = lua.create_table()?;
        meta.raw_set(
            "__index",
            lua.load(
                r#"local readings = ...
                return function(t, k) if k == "readings" then return readings(t.id) end end"#,
            )
            .set_name("=loop functions readings")
            .call::<Function>(readings)?,
        )?;
        for (i, b) in view.bodies.iter().enumerate() {
            let r = lua.create_table()?;
            r.raw_set("id", b.id)?;
            r.raw_set("alive", b.is_alive())?;
            let pose = lua.create_table()?;
            pose.raw_set("x", b.pose.x)?;
            pose.raw_set("y", b.pose.y)?;
            // The dynamics2d motion keeps the engine's angle unwrapped; a script reads the
            // heading in [-pi, pi], as the kinematic motion keeps it.
            pose.raw_set("yaw", protocol::angle::wrap_yaw(b.pose.yaw))?;
            r.raw_set("pose", pose)?;
            let vars = lua.create_table()?;
            if let Some(rep) = view.reports.get(i) {
                for (k, name) in reads.iter() {
                    vars.raw_set(name, rep.values[k])?;
                }
            }
            r.raw_set("vars", vars)?;
            r.set_metatable(Some(meta.clone()))?;
            robots.raw_set(i + 1, r)?;
        }
        lp.raw_set("robots", robots.clone())?;
        let n = view.bodies.len();
        lp.raw_set(
            "robot",
            scope.create_function(move |_, id: i64| -> mlua::Result<Table> {
                robots
                    .raw_get::<Option<Table>>(id)?
                    .ok_or_else(|| no_robot(id, n))
            })?,
        )?;
        let out: Value = f.call(())?;
        if budget::exhausted(lua) {
            return Err(mlua::Error::runtime(format!(
                "{hook}: {}",
                budget::of(lua).message()
            )));
        }
        Ok(!matches!(out, Value::Nil | Value::Boolean(false)))
    })
}

fn no_robot(id: i64, n: usize) -> mlua::Error {
    mlua::Error::runtime(format!("robot {id} does not exist (robots 1..{n})"))
}

impl LoopFunctions for LuaLoop {
    fn init(&mut self, bodies: &[Body]) {
        let frames = vec![SensorFrame::EMPTY; bodies.len()];
        self.call(
            "init",
            0,
            View {
                bodies,
                reports: &self.vars.clone(),
                frames: &frames,
            },
        );
    }

    fn post_step(&mut self, t: &Tick<'_>) {
        self.tick = t.tick;
        self.vars.clear();
        self.vars.extend_from_slice(t.reports);
        let view = View {
            bodies: t.bodies,
            reports: t.reports,
            frames: t.frames,
        };
        self.call("post_step", t.tick, view);
        if self.lua.is_some() {
            let view = View {
                bodies: t.bodies,
                reports: t.reports,
                frames: t.frames,
            };
            self.finished = self.call("is_experiment_finished", t.tick, view) == Some(true);
        }
    }

    /// The controllers' last answers, then `destroy`.
    fn settle(&mut self, bodies: &[Body], reports: &[Report]) {
        self.vars.clear();
        self.vars.extend_from_slice(reports);
        let frames = vec![SensorFrame::EMPTY; bodies.len()];
        self.call(
            "destroy",
            self.tick,
            View {
                bodies,
                reports,
                frames: &frames,
            },
        );
    }

    /// The variables the script reads, as they were reported: the same run reports the same.
    fn digest_robot(&self, i: usize, out: &mut Vec<u8>) {
        if let Some(r) = self.vars.get(i) {
            for (k, _) in self.reads.iter() {
                out.extend_from_slice(&r.values[k].to_bits().to_le_bytes());
            }
        }
    }

    /// `is_experiment_finished`, or a fault.
    fn done(&self, _until: StopRule) -> bool {
        self.finished || self.output.fault.is_some()
    }

    fn columns(&self) -> &'static [&'static str] {
        &[]
    }

    fn row(&self, _bodies: &[Body]) -> Vec<f64> {
        Vec::new()
    }

    /// Hands the floor changes of the hooks so far to `arena`.
    fn repaint(&mut self, arena: &mut Arena) {
        for c in self.floor.drain(..) {
            match c {
                FloorChange::Paint(r) => arena.paint(r),
                FloorChange::Background(g) => arena.floor_background = g,
            }
        }
    }
}

impl LuaLoop {
    /// ARGoS's PreStep: before the tick's commands move anything.
    pub fn pre_step(
        &mut self,
        tick: u64,
        bodies: &[Body],
        reports: &[Report],
        frames: &[SensorFrame],
    ) {
        self.call(
            "pre_step",
            tick,
            View {
                bodies,
                reports,
                frames,
            },
        );
    }
}

#[cfg(test)]
mod tests {
    use protocol::Command;

    use super::*;
    use crate::World;

    /// A scenario of a few robots in the study's arena whose experiment is `script`.
    fn scenario(name: &str, script: &str, reads: &[&str]) -> Scenario {
        let path =
            std::env::temp_dir().join(format!("chainsim-loop-{name}-{}.lua", std::process::id()));
        std::fs::write(&path, script).unwrap();
        let mut s = Scenario::default_landmarks();
        s.robots.count = 4;
        s.experiment = crate::experiment::ExperimentKind::Lua;
        s.loop_functions = Some(LoopFunctionsSpec {
            script: path.display().to_string(),
            reads: reads.iter().map(|r| r.to_string()).collect(),
        });
        s.controller.report = s.report_names().unwrap();
        s
    }

    /// Runs `ticks` ticks with every robot driving forward and reporting `k * 10 + tick`
    /// in its first slot; returns the world and the last frames.
    fn run(s: &Scenario, ticks: u64) -> (World, Vec<SensorFrame>) {
        let mut world = World::new(s, 7).unwrap();
        let n = world.robot_count();
        let mut frames = vec![SensorFrame::EMPTY; n];
        let mut commands: Vec<Command> = (1..=n as u32).map(Command::idle).collect();
        for _ in 0..ticks {
            world.step(&commands, &mut frames).unwrap();
            if world.experiment().done(StopRule::Never) {
                break;
            }
            for (k, c) in commands.iter_mut().enumerate() {
                c.tick = world.tick();
                (c.wheels.left_cm_s, c.wheels.right_cm_s) = (5.0, 5.0);
                c.report.values[0] = (k * 10) as f64 + world.tick() as f64;
            }
        }
        (world, frames)
    }

    fn output(world: &World) -> &LoopOutput {
        world.experiment().lua().unwrap().output()
    }

    #[test]
    fn hooks_see_poses_and_variables_and_write_rows_and_metrics() {
        let s = scenario(
            "hooks",
            r#"
            local steps, pre = 0, 0
            function init() output.metric("robots", #loop.robots) end
            function pre_step() pre = pre + 1 end
            function post_step()
                steps = steps + 1
                local r = loop.robot(2)
                output.row{x = r.pose.x, seen = r.vars.seen, alive = r.alive}
            end
            function is_experiment_finished() return loop.tick >= 5 end
            function destroy() output.metric("steps", steps) output.metric("pre", pre) end
            "#,
            &["seen"],
        );
        let (mut world, _) = run(&s, 100);
        assert_eq!(world.tick(), 5, "is_experiment_finished ends the run");
        world
            .settle(&vec![Command::idle(0); world.robot_count()])
            .unwrap();
        let out = output(&world);
        assert_eq!(out.fault, None);
        assert_eq!(out.metrics["robots"], 4.0);
        assert_eq!((out.metrics["steps"], out.metrics["pre"]), (5.0, 5.0));
        assert_eq!(out.rows.len(), 5);
        assert_eq!(out.rows[4].tick, 5);
        assert_eq!(out.rows[4].values["x"], world.bodies()[1].pose.x);
        // Robot 2 (k = 1) reported 10 + 4 after tick 4, which post_step of tick 5 reads.
        assert_eq!(out.rows[4].values["seen"], 14.0);
        assert_eq!(out.rows[4].values["alive"], 1.0);
    }

    /// Under dynamics2d a body keeps the engine's unwrapped angle; the script still reads a
    /// heading in [-pi, pi].
    #[test]
    fn a_script_reads_the_heading_wrapped_under_dynamics2d() {
        let mut s = scenario(
            "yaw",
            r#"
            local widest = 0
            function post_step()
                for _, r in ipairs(loop.robots) do widest = math.max(widest, math.abs(r.pose.yaw)) end
            end
            function destroy() output.metric("widest", widest) end
            "#,
            &[],
        );
        s.motion = crate::sim::motion::MotionModel::Dynamics2d { iterations: 10 };
        let mut world = World::new(&s, 7).unwrap();
        let n = world.robot_count();
        let mut frames = vec![SensorFrame::EMPTY; n];
        let mut commands: Vec<Command> = (1..=n as u32).map(Command::idle).collect();
        let mut unwrapped = false;
        for _ in 0..60 {
            world.step(&commands, &mut frames).unwrap();
            unwrapped |= world
                .bodies()
                .iter()
                .any(|b| b.pose.yaw.abs() > std::f64::consts::PI);
            for c in commands.iter_mut() {
                c.tick = world.tick();
                (c.wheels.left_cm_s, c.wheels.right_cm_s) = (-10.0, 10.0);
            }
        }
        world.settle(&vec![Command::idle(0); n]).unwrap();
        assert!(unwrapped, "some robot turned past pi");
        let widest = output(&world).metrics["widest"];
        assert!(widest > 3.0 && widest <= std::f64::consts::PI, "{widest}");
    }

    #[test]
    fn the_floor_painted_is_what_the_ground_sensors_read_next() {
        let s = scenario(
            "floor",
            r#"
            function post_step()
                if loop.tick == 2 then floor.set_background(0.0) floor.paint(-100, -100, 100, 100, 0.25) end
                output.row{ground = loop.robots[1].readings.motor_ground.values[1]}
            end
            "#,
            &[],
        );
        let (world, frames) = run(&s, 4);
        let rows = &output(&world).rows;
        assert_ne!(
            rows[1].values["ground"], 0.25,
            "painted after tick 2's sensing"
        );
        assert_eq!(rows[2].values["ground"], 0.25);
        assert!(frames.iter().all(|f| f.motor_ground.values == [0.25; 4]));
        assert_eq!(world.arena().grey_at(0.0, 0.0), 0.25);
    }

    #[test]
    fn the_same_scenario_gives_the_same_output_and_digest() {
        let script = r#"
            local sum = 0
            function post_step()
                for _, r in ipairs(loop.robots) do sum = sum + r.pose.x * r.vars.v end
                output.row{sum = sum}
            end
            function destroy() output.metric("sum", sum) end
        "#;
        let a = run(&scenario("det-a", script, &["v"]), 30).0;
        let b = run(&scenario("det-b", script, &["v"]), 30).0;
        assert_eq!(output(&a), output(&b));
        assert_eq!(a.digest_hex(), b.digest_hex());
        // The variables read are in the digest.
        let c = run(&scenario("det-c", script, &[]), 30).0;
        assert_ne!(a.digest_hex(), c.digest_hex());
    }

    fn fault(name: &str, script: &str) -> (LoopFault, LoopOutput, u64) {
        let s = scenario(name, script, &[]);
        let (world, _) = run(&s, 50);
        let out = output(&world).clone();
        (out.fault.clone().expect("a fault"), out, world.tick())
    }

    #[test]
    fn an_error_names_the_script_line_and_tick_and_keeps_the_rows() {
        let (f, out, tick) = fault(
            "error",
            "function post_step()\n  output.row{t = loop.tick}\n  if loop.tick == 3 then error('boom') end\nend\n",
        );
        assert_eq!((f.tick, f.hook.as_str(), tick), (3, "post_step", 3));
        assert!(f.message.contains(".lua:3: boom"), "{}", f.message);
        assert_eq!(
            out.rows.len(),
            2,
            "the failing hook's row is dropped, the others kept"
        );
    }

    #[test]
    fn a_robot_that_does_not_exist_is_named() {
        let (f, _, _) = fault("robot", "function post_step()\n  loop.robot(9)\nend\n");
        assert!(
            f.message
                .contains(".lua:2: robot 9 does not exist (robots 1..4)"),
            "{}",
            f.message
        );
    }

    #[test]
    fn a_runaway_hook_stops_at_its_budget_even_under_pcall() {
        let (f, _, tick) = fault(
            "runaway",
            "function post_step()\n  while true do pcall(function() while true do end end) end\nend\n",
        );
        assert_eq!((f.tick, tick), (1, 1));
        assert!(
            f.message
                .contains("instruction budget exhausted (LOOP_INSTRUCTION_BUDGET = 50000000)"),
            "{}",
            f.message
        );
        assert!(f.message.contains(".lua:2:"), "{}", f.message);
    }

    #[test]
    fn a_script_that_does_not_load_fails_before_the_first_tick() {
        let (f, _, tick) = fault("syntax", "function post_step(\n");
        assert_eq!((f.tick, f.hook.as_str(), tick), (0, "load", 1));
        assert!(f.message.contains(".lua:"), "{}", f.message);
        let s = scenario("missing", "", &[]);
        let mut s2 = s.clone();
        s2.loop_functions.as_mut().unwrap().script = "/nonexistent/loop.lua".into();
        let (world, _) = run(&s2, 5);
        let f = output(&world).fault.clone().unwrap();
        assert!(
            f.message.starts_with("/nonexistent/loop.lua: cannot read"),
            "{}",
            f.message
        );
    }

    #[test]
    fn the_sandbox_has_no_files_wall_clock_or_unseeded_randomness() {
        let (f, _, _) = fault(
            "sandbox",
            "assert(io == nil and dofile == nil and loadfile == nil and require == nil)\n\
             assert(package == nil and os.getenv == nil and os.execute == nil)\n\
             assert(load(string.dump(function() end)) == nil)\n\
             function post_step() assert(os.clock() == loop.tick / loop.tick_rate) output.metric('x', 0/0) end\n",
        );
        assert!(f.message.contains("not a finite number"), "{}", f.message);
    }

    /// The draws of `math.random` in `init` (after `math.randomseed(x)` when `reseed`), in a
    /// run of `seed`.
    fn draws(seed: u64, reseed: Option<i64>) -> Vec<f64> {
        let prelude = reseed.map_or(String::new(), |x| format!("math.randomseed({x})"));
        let s = scenario(
            &format!("random-{seed}-{reseed:?}"),
            &format!(
                "function init() {prelude} for i = 1, 8 do output.metric('d' .. i, math.random(1, 1000000)) end end"
            ),
            &[],
        );
        let world = World::new(&s, seed).unwrap();
        let out = output(&world);
        assert_eq!(out.fault, None);
        out.metrics.values().copied().collect()
    }

    #[test]
    fn math_random_draws_from_the_run_seed_and_its_own_stream() {
        let a = draws(7, None);
        assert_eq!(a.len(), 8);
        assert_eq!(a, draws(7, None), "the same seed draws the same");
        assert_ne!(a, draws(8, None), "another seed draws otherwise");
        // A script that seeds itself still depends on the run's seed.
        assert_eq!(draws(7, Some(3)), draws(7, Some(3)));
        assert_ne!(draws(7, Some(3)), draws(8, Some(3)));
        // Not a controller's stream: robot 1's `math.random` of the same seed.
        let mut robot = lua_sandbox::MathRandom::new(7, (3 << 32) + 1);
        let first = (robot.unit() * 1_000_000.0) as i64 as f64 + 1.0;
        assert_ne!(a[0], first);
    }
}
