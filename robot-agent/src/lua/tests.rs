//! Tests of the Lua engine against the scripts in `tests/data/lua/`.

use std::path::PathBuf;

use mlua::{Table, Value};
use protocol::devices::{distance_scanner, range_and_bearing};
use protocol::{Command, ScannerDrive, SensorFrame};

use super::*;
use crate::swarm::Swarm;

/// The swarms' watchdog deadline in these tests: no step here comes near it.
const DEADLINE: std::time::Duration = std::time::Duration::from_secs(60);

/// A stop that never comes, for [`check`].
static NEVER: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

fn script(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/data/lua")
        .join(name)
}

/// The devices of the study's arena, and what a script sees of them before the first tick.
/// Made once: building the scenario costs more than a script's step, and [`frame`] asks for
/// it for every sensor of every frame.
fn rig() -> Rig {
    static RIG: std::sync::OnceLock<Rig> = std::sync::OnceLock::new();
    *RIG.get_or_init(|| world::Scenario::default_landmarks().rig())
}

fn config(name: &str, robot: u32, seed: u64) -> LuaConfig {
    let mut cfg = LuaConfig::new(script(name), robot, seed);
    cfg.id_prefix = "rescuer".to_string();
    cfg.rig = rig();
    cfg.report = world::experiment::ExperimentKind::Chain.report_names();
    cfg
}

fn with_param(mut cfg: LuaConfig, key: &str, value: &str) -> LuaConfig {
    cfg.params.insert(key.to_string(), value.to_string());
    cfg
}

/// A frame with something in every field, varying with the tick.
fn frame(tick: u64, robot: u32) -> SensorFrame {
    let mut f = SensorFrame::EMPTY;
    f.tick = tick;
    f.robot_id = robot;
    for (i, p) in f.proximity.sensors.iter_mut().enumerate() {
        p.value = ((tick as f64 * 0.37 + i as f64 * 0.11).sin()).abs();
        p.angle = rig().proximity.get().expect("proximity").angles[i];
    }
    f.motor_ground.values = if tick.is_multiple_of(7) {
        [0.0; 4]
    } else {
        [1.0, 0.898, 1.0, 0.898]
    };
    f.distance_scanner.short_len = 2;
    f.distance_scanner.short[0] = distance_scanner::Ray {
        angle: -1.0,
        distance_cm: 12.5,
    };
    f.distance_scanner.short[1] = distance_scanner::Ray {
        angle: 2.0,
        distance_cm: -2.0,
    };
    f.distance_scanner.long_len = 1;
    f.distance_scanner.long[0] = distance_scanner::Ray {
        angle: 0.5,
        distance_cm: -1.0,
    };
    if !tick.is_multiple_of(3) {
        for k in 0..2u8 {
            let mut data = [0u8; 10];
            data[0] = 10 + k;
            data[9] = 200 + k;
            f.range_and_bearing.push(range_and_bearing::Message {
                range_cm: 40.0 + f64::from(k) + tick as f64,
                bearing: -0.25 * f64::from(k + 1),
                data,
                _reserved: [0; 6],
            });
        }
    }
    f
}

fn seen(c: &LuaController) -> Table {
    c.lua()
        .globals()
        .get("seen")
        .expect("the script keeps `seen`")
}

fn num(t: &Table, path: &[&str]) -> f64 {
    let mut t = t.clone();
    for k in &path[..path.len() - 1] {
        t = t.get(*k).unwrap();
    }
    t.get(path[path.len() - 1]).unwrap()
}

fn run(c: &mut LuaController, ticks: std::ops::RangeInclusive<u64>) -> Vec<Command> {
    ticks
        .map(|t| {
            let mut out = Command::idle(c.robot_id());
            c.step(&frame(t, c.robot_id()), &mut out).unwrap();
            out
        })
        .collect()
}

/// A device's table exists when the run declares the device, and only then, as in ARGoS.
#[test]
fn a_device_has_a_table_when_the_run_declares_it() {
    let controller = |rig: Rig| {
        let mut cfg = config("idle.lua", 1, 1);
        cfg.rig = rig;
        LuaController::new(&cfg).unwrap()
    };
    let robot = |c: &LuaController| -> Table { c.lua().globals().get("robot").unwrap() };
    let full = rig();
    let c = controller(full);
    let t = robot(&c);
    for names in protocol::devices::ALL_NAMES {
        let has = !matches!(t.get::<Value>(names.lua).unwrap(), Value::Nil);
        // Devices may share a table (the wheels and their encoders share `robot.wheels`);
        // `robot.leds` is every script's, declared or not (the study's scripts call it).
        let declared = full.declared().iter().any(|d| d.lua == names.lua) || names.lua == "leds";
        assert_eq!(has, declared, "robot.{}", names.lua);
    }
    assert!(
        full.declared().len() >= 5,
        "the study's arena declares its four and the wheels"
    );
    let mut fewer = full;
    fewer.proximity = Default::default();
    fewer.range_and_bearing = Default::default();
    let mut c = controller(fewer);
    let t = robot(&c);
    assert!(matches!(t.get::<Value>("proximity").unwrap(), Value::Nil));
    assert!(matches!(
        t.get::<Value>("range_and_bearing").unwrap(),
        Value::Nil
    ));
    assert!(matches!(
        t.get::<Value>("motor_ground").unwrap(),
        Value::Table(_)
    ));
    // Stepping writes only the declared devices' readings.
    let mut out = Command::idle(1);
    c.step(&frame(1, 1), &mut out).unwrap();
    assert!(matches!(
        robot(&c).get::<Value>("proximity").unwrap(),
        Value::Nil
    ));
}

/// The ground sensors sit where the scenario's `[ground]` puts them, and a script's
/// `robot.motor_ground[i].offset` says so from `init` on (it once held the foot-bot's
/// defaults whatever the scenario said).
#[test]
fn the_ground_offsets_a_script_sees_are_the_scenario_s() {
    let text = world::sim::scenario::DEFAULT_SCENARIO_TOML.replacen(
        "offsets = [[0.063, 0.0116], [-0.063, 0.0116], [-0.063, -0.0116]",
        "offsets = [[0.05, 0.02], [-0.063, 0.0116], [-0.04, -0.03]",
        1,
    );
    let moved = world::Scenario::from_toml_str(&text, "moved", &[]).unwrap();
    let mut cfg = config("api.lua", 3, 1);
    cfg.rig = moved.rig();
    let c = LuaController::new(&cfg).unwrap();
    let s = seen(&c);
    for (key, [x, y]) in [("offset1", [0.05, 0.02]), ("offset3", [-0.04, -0.03])] {
        let o: Table = s.get(key).unwrap();
        assert_eq!(
            (o.get::<f64>(1).unwrap(), o.get::<f64>(2).unwrap()),
            (x * 100.0, y * 100.0),
            "{key}"
        );
    }
}

#[test]
fn the_script_sees_argos_names_types_and_units() {
    let cfg = with_param(config("api.lua", 3, 1), "gain", "2.5");
    let mut c = LuaController::new(&cfg).unwrap();
    let s = seen(&c);
    assert_eq!(s.get::<String>("id").unwrap(), "rescuer3");
    assert_eq!(s.get::<String>("id_type").unwrap(), "string");
    assert_eq!(s.get::<String>("params_gain").unwrap(), "2.5");
    assert_eq!(
        s.get::<String>("params_script").unwrap(),
        cfg.script.display().to_string()
    );
    assert_eq!(num(&s, &["n_proximity"]), 24.0);
    assert_eq!(num(&s, &["n_ground"]), 4.0);
    let o1: Table = s.get("offset1").unwrap();
    assert_eq!(
        (o1.get::<f64>(1).unwrap(), o1.get::<f64>(2).unwrap()),
        (6.3, 1.16)
    );
    let o3: Table = s.get("offset3").unwrap();
    assert_eq!(
        (o3.get::<f64>(1).unwrap(), o3.get::<f64>(2).unwrap()),
        (-6.3, -1.16)
    );
    assert!((num(&s, &["prox1_angle"]) - 7.5f64.to_radians()).abs() < 1e-12);
    assert!((num(&s, &["prox24_angle"]) + 7.5f64.to_radians()).abs() < 1e-12);
    let act = c.actuators();
    assert_eq!(
        act.devices.range_and_bearing,
        [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
    );
    assert_eq!(act.devices.leds[0], Rgb(255, 0, 0));
    assert_eq!(act.devices.leds[1], Rgb(1, 2, 3));
    assert_eq!(act.devices.leds[12], Rgb(0, 0, 255));
    assert_eq!(
        act.devices.distance_scanner,
        ScannerSetting {
            drive: ScannerDrive::rpm(2.0 * std::f64::consts::PI),
            angle: 0.0,
        }
    );

    let f = frame(1, 3);
    let mut out = Command::idle(3);
    c.step(&f, &mut out).unwrap();
    // The scanner's drive travels in the command, for the world to apply from the next tick.
    assert_eq!(
        out.distance_scanner.drive(),
        Some(ScannerDrive::rpm(2.0 * std::f64::consts::PI))
    );
    let s = seen(&c);
    let prox: Table = s.get("prox").unwrap();
    assert_eq!(prox.raw_len(), 24);
    for i in 0..24 {
        let e: Table = prox.get(i + 1).unwrap();
        assert_eq!(e.get::<f64>(1).unwrap(), f.proximity.sensors[i].value);
        assert_eq!(e.get::<f64>(2).unwrap(), f.proximity.sensors[i].angle);
    }
    let ground: Vec<f64> = s
        .get::<Table>("ground")
        .unwrap()
        .sequence_values()
        .map(|v| v.unwrap())
        .collect();
    assert_eq!(ground, f.motor_ground.values.to_vec());
    let short: Table = s.get("short").unwrap();
    assert_eq!(short.raw_len(), 2);
    let s2: Table = short.get(2).unwrap();
    assert_eq!(
        (s2.get::<f64>(1).unwrap(), s2.get::<f64>(2).unwrap()),
        (2.0, -2.0)
    );
    let long: Table = s.get("long").unwrap();
    let l1: Table = long.get(1).unwrap();
    assert_eq!(
        (l1.get::<f64>(1).unwrap(), l1.get::<f64>(2).unwrap()),
        (0.5, -1.0)
    );
    let rab: Table = s.get("rab").unwrap();
    assert_eq!(rab.raw_len(), 2);
    let m2: Table = rab.get(2).unwrap();
    assert_eq!(m2.get::<f64>(1).unwrap(), 42.0);
    assert_eq!(m2.get::<f64>(2).unwrap(), -0.5);
    assert_eq!(m2.get::<f64>(3).unwrap(), 0.0);
    assert_eq!(m2.get::<f64>(4).unwrap(), 10.0);
    assert_eq!(m2.get::<f64>(5).unwrap(), 11.0);
    assert_eq!(m2.get::<f64>(6).unwrap(), 201.0);
    // Bytes are Lua floats, as ARGoS pushes them.
    assert_eq!(m2.get::<String>(7).unwrap(), "float");

    let r: Table = s.get("random").unwrap();
    let u0 = num(&r, &["u0"]);
    assert!((0.0..=1.0).contains(&u0));
    assert!((0.0..=5.0).contains(&num(&r, &["u1"])));
    assert!((-2.0..=-1.0).contains(&num(&r, &["u2"])));
    let i1 = num(&r, &["i1"]);
    assert!(i1.fract() == 0.0 && (0.0..=4.0).contains(&i1));
    assert!(matches!(r.get::<Value>("i1").unwrap(), Value::Number(_)));
    assert!((10.0..=12.0).contains(&num(&r, &["i2"])));
    assert!(matches!(r.get::<Value>("b0").unwrap(), Value::Boolean(_)));
    assert!(r.get::<bool>("b1").unwrap());
    assert!(!r.get::<bool>("bz").unwrap());
    assert!(num(&r, &["e"]) >= 0.0);
    assert!(matches!(r.get::<Value>("p").unwrap(), Value::Integer(p) if p >= 0));
    assert!((0.0..1.0).contains(&num(&r, &["m0"])));
    assert!(matches!(
        r.get::<Value>("m1").unwrap(),
        Value::Integer(1..=6)
    ));
    assert!(matches!(
        r.get::<Value>("m2").unwrap(),
        Value::Integer(-3..=3)
    ));

    let k: Table = s.get("compat").unwrap();
    assert_eq!(num(&k, &["pow"]), 1024.0);
    assert_eq!(num(&k, &["ldexp"]), 12.0);
    let frexp: Table = k.get("frexp").unwrap();
    assert_eq!(frexp.get::<f64>(1).unwrap(), 0.75);
    assert_eq!(frexp.get::<i64>(2).unwrap(), 6);
    assert_eq!(num(&k, &["cosh"]), 1.0);
    assert_eq!(num(&k, &["sinh"]), 0.0);
    assert_eq!(num(&k, &["tanh"]), 0.0);
    assert_eq!(num(&k, &["log10"]), 3.0);
    assert_eq!(num(&k, &["atan2"]), std::f64::consts::FRAC_PI_4);
    for (name, want) in [
        ("band", 0x0F),
        ("bor", 7),
        ("bxor", 2),
        ("bnot", 0xFFFF_FFFF),
        ("lshift", 0x8000_0000),
        ("rshift", 1),
        ("arshift", 0xF800_0000),
        ("lrotate", 3),
        ("extract", 0xF),
        ("replace", 0x500),
    ] {
        assert_eq!(k.get::<i64>(name).unwrap(), want, "bit32.{name}");
    }
    assert!(k.get::<bool>("btest").unwrap());
    assert_eq!(num(&k, &["clock"]), 0.1);
    assert_eq!(k.get::<i64>("time").unwrap(), 0);

    // set_data(1, 10 + 256) keeps the low byte; set_data(2, 77.9) truncates.
    assert_eq!(
        out.range_and_bearing.payload,
        [10, 77, 3, 4, 5, 6, 7, 8, 9, 10]
    );
    assert_eq!(
        (out.wheels.left_cm_s, out.wheels.right_cm_s),
        (f.proximity.sensors[0].value * 10.0, -3.5)
    );
    assert_eq!(
        (out.tick, out.robot_id, out.report.values),
        (1, 3, [7.0, 0.0, 0.0, 0.0])
    );

    // Tick 7 is on black: the script locks and disables the scanner, and joins the chain.
    let cmds = run(&mut c, 2..=7);
    assert_eq!(cmds[5].report.values[1], 1.0);
    assert_eq!(cmds[5].distance_scanner.drive(), Some(ScannerDrive::Off));
    assert_eq!(
        c.actuators().devices.distance_scanner,
        ScannerSetting {
            drive: ScannerDrive::Off,
            angle: std::f64::consts::FRAC_PI_2,
        }
    );
    // Tick 6 heard nothing: the message was cleared before byte 2 was set.
    assert_eq!(
        cmds[4].range_and_bearing.payload,
        [0, 77, 0, 0, 0, 0, 0, 0, 0, 0]
    );

    c.reset().unwrap();
    c.reset().unwrap();
    assert_eq!(seen(&c).get::<i64>("reset").unwrap(), 2);
    c.destroy().unwrap();
    assert!(seen(&c).get::<bool>("destroyed").unwrap());
}

#[test]
fn readings_tables_follow_argos() {
    let mut c = LuaController::new(&config("api.lua", 1, 1)).unwrap();
    run(&mut c, 1..=2);
    let robot: Table = c.lua().globals().get("robot").unwrap();
    let rab: Table = robot.get("range_and_bearing").unwrap();
    assert_eq!(rab.raw_len(), 2);
    // Tick 3 hears nothing: the old entries are gone, the functions stay.
    run(&mut c, 3..=3);
    assert_eq!(rab.raw_len(), 0);
    assert!(matches!(
        rab.get::<Value>("set_data").unwrap(),
        Value::Function(_)
    ));
    // Proximity entries are the same tables from tick to tick, scanner lists new ones.
    let prox: Table = robot.get("proximity").unwrap();
    let e1 = prox.get::<Table>(1).unwrap().to_pointer();
    let sr = robot
        .get::<Table>("distance_scanner")
        .unwrap()
        .get::<Table>("short_range")
        .unwrap()
        .to_pointer();
    run(&mut c, 4..=4);
    assert_eq!(prox.get::<Table>(1).unwrap().to_pointer(), e1);
    let sr2 = robot
        .get::<Table>("distance_scanner")
        .unwrap()
        .get::<Table>("short_range")
        .unwrap()
        .to_pointer();
    assert_ne!(sr, sr2);
}

#[test]
fn the_sandbox_keeps_out_files_processes_and_bytecode() {
    let c = LuaController::new(&config("sandbox.lua", 1, 1)).unwrap();
    let s = seen(&c);
    for key in [
        "io",
        "execute",
        "getenv",
        "debug_getinfo",
        "loadstring",
        "unpack",
        "binary_refused",
        "loadlib",
    ] {
        assert!(s.get::<bool>(key).unwrap(), "{key}");
    }
    assert_eq!(s.get::<String>("traceback").unwrap(), "string");
    assert!(s.get::<String>("binary_err").unwrap().contains("binary"));
    assert_eq!(s.get::<i64>("text").unwrap(), 2);
    assert_eq!(s.get::<String>("cpath").unwrap(), "");
    assert_eq!(s.get::<String>("version").unwrap(), "Lua 5.3");
    assert_eq!(s.get::<i64>("ipairs_meta").unwrap(), 1 + 2 + 3);
    let missing = s.get::<String>("missing_dofile").unwrap();
    assert!(
        missing.contains("cannot open no/such/file.lua"),
        "{missing}"
    );
}

#[test]
fn a_script_that_stops_stays_stopped_and_counts_in_the_chain() {
    let mut c = LuaController::new(&config("stops.lua", 1, 1)).unwrap();
    let mut f = SensorFrame::EMPTY;
    let mut wheels = Vec::new();
    for t in 1..=20u64 {
        f.tick = t;
        // An obstacle approaches, then moves away again at tick 15.
        f.proximity.sensors[0].value = if t < 15 { t as f64 / 20.0 } else { 0.0 };
        let mut out = Command::idle(1);
        c.step(&f, &mut out).unwrap();
        wheels.push((
            out.wheels.left_cm_s,
            out.wheels.right_cm_s,
            out.report.values[1],
        ));
    }
    assert!(wheels[..10].iter().all(|w| *w == (10.0, 10.0, 0.0)));
    assert!(wheels[10..].iter().all(|w| *w == (0.0, 0.0, 1.0)));
    assert_eq!(
        c.actuators().devices.distance_scanner,
        ScannerSetting {
            drive: ScannerDrive::Angle(0.0),
            angle: 0.0,
        }
    );
}

#[test]
fn same_seed_same_commands_other_seed_other_commands() {
    let a = run(
        &mut LuaController::new(&config("stateful.lua", 4, 9)).unwrap(),
        1..=200,
    );
    let b = run(
        &mut LuaController::new(&config("stateful.lua", 4, 9)).unwrap(),
        1..=200,
    );
    let other_seed = run(
        &mut LuaController::new(&config("stateful.lua", 4, 10)).unwrap(),
        1..=200,
    );
    let other_robot = run(
        &mut LuaController::new(&config("stateful.lua", 5, 9)).unwrap(),
        1..=200,
    );
    assert_eq!(a, b);
    assert_ne!(a, other_seed);
    assert_ne!(
        a.iter().map(|c| c.wheels.left_cm_s).collect::<Vec<_>>(),
        other_robot
            .iter()
            .map(|c| c.wheels.left_cm_s)
            .collect::<Vec<_>>()
    );
}

#[test]
fn a_restored_controller_continues_bit_for_bit() {
    let cfg = config("stateful.lua", 2, 77);
    let mut a = LuaController::new(&cfg).unwrap();
    run(&mut a, 1..=100);
    let snap = a.snapshot().unwrap();
    assert!(snap.len() <= LUA_SNAPSHOT_MAX_BYTES);
    let mut b = LuaController::restore(&cfg, &snap).unwrap();
    assert_eq!(b.tick(), 100);
    assert_eq!(b.actuators(), a.actuators());
    let rest_a = run(&mut a, 101..=300);
    let rest_b = run(&mut b, 101..=300);
    assert_eq!(rest_a, rest_b);
    // A snapshot of the restored one restores again, and the chain goes on.
    let mut c = LuaController::restore(&cfg, &b.snapshot().unwrap()).unwrap();
    assert_eq!(run(&mut a, 301..=350), run(&mut c, 301..=350));
    // State the test can see directly: the shared table, the cycle, the closure's local.
    let g = c.lua().globals();
    let states: Table = g.get("STATES").unwrap();
    let robot: Table = g.get("robot").unwrap();
    let state: Table = robot.get("state").unwrap();
    let is_a = state.to_pointer() == states.get::<Table>("A").unwrap().to_pointer();
    let is_b = state.to_pointer() == states.get::<Table>("B").unwrap().to_pointer();
    assert!(is_a || is_b);
    assert!(matches!(
        g.get::<Value>("counter").unwrap(),
        Value::Integer(350)
    ));
    assert_eq!(
        g.get::<mlua::LuaString>("bytes")
            .unwrap()
            .as_bytes()
            .to_vec(),
        b"a\0b\xff"
    );
}

#[test]
fn a_snapshot_for_another_robot_or_damaged_is_refused() {
    let cfg = config("stateful.lua", 2, 77);
    let mut a = LuaController::new(&cfg).unwrap();
    run(&mut a, 1..=10);
    let snap = a.snapshot().unwrap();
    let err = LuaController::restore(&config("stateful.lua", 3, 77), &snap).unwrap_err();
    assert!(
        err.to_string().contains("robot 2's, not robot 3's"),
        "{err}"
    );
    for cut in [0, 5, 40, snap.len() / 2, snap.len() - 1] {
        let err = LuaController::restore(&cfg, &snap[..cut]).unwrap_err();
        assert!(matches!(err, LuaError::Malformed(_)), "cut at {cut}: {err}");
    }
    let mut longer = snap.clone();
    longer.push(0);
    assert!(matches!(
        LuaController::restore(&cfg, &longer),
        Err(LuaError::Malformed(_))
    ));
    let mut flipped = snap.clone();
    let last = flipped.len() - 1;
    flipped[last] = 0x42;
    assert!(LuaController::restore(&cfg, &flipped).is_err());
    let huge = vec![0u8; LUA_SNAPSHOT_MAX_BYTES + 1];
    assert!(matches!(
        LuaController::restore(&cfg, &huge),
        Err(LuaError::SnapshotTooLarge { .. })
    ));
}

#[test]
fn a_syntax_error_names_file_and_line_before_the_run() {
    let cfg = config("syntax_error.lua", 1, 1);
    let err = check(&cfg, &NEVER).unwrap_err();
    let LuaError::Syntax { message } = &err else {
        panic!("{err}");
    };
    assert!(message.contains("syntax_error.lua:5:"), "{message}");
    let missing = check(&config("no_such_script.lua", 1, 1), &NEVER).unwrap_err();
    assert!(matches!(missing, LuaError::Script { .. }), "{missing}");
    assert!(
        missing.to_string().contains("no_such_script.lua"),
        "{missing}"
    );
    let no_step = check(&config("lib/vec.lua", 1, 1), &NEVER).unwrap_err();
    assert!(
        no_step.to_string().contains("defines no function `init`"),
        "{no_step}"
    );
    assert!(check(&config("api.lua", 1, 1), &NEVER).is_ok());
}

#[test]
fn a_runtime_error_carries_tick_and_traceback() {
    let mut c = LuaController::new(&config("runtime_error.lua", 6, 1)).unwrap();
    let mut out = Command::idle(6);
    c.step(&frame(1, 6), &mut out).unwrap();
    c.step(&frame(2, 6), &mut out).unwrap();
    let err = c.step(&frame(3, 6), &mut out).unwrap_err();
    let LuaError::Runtime {
        robot,
        phase,
        tick,
        message,
    } = &err
    else {
        panic!("{err}");
    };
    assert_eq!((*robot, *phase, *tick), (6, Phase::Step, 3));
    assert!(message.contains("runtime_error.lua:2:"), "{message}");
    assert!(message.contains("stack traceback"), "{message}");
    assert!(
        message.contains("in upvalue 'deeper'") || message.contains("deeper"),
        "{message}"
    );
    assert_eq!(out.tick, 2, "a failed step leaves the command alone");
}

#[test]
fn an_endless_loop_is_stopped_by_the_budget() {
    for how in ["plain", "pcall", "coroutine"] {
        let cfg = with_param(config("endless.lua", 1, 1), "how", how);
        let mut c = LuaController::new(&cfg).unwrap();
        let err = c.step(&frame(1, 1), &mut Command::idle(1)).unwrap_err();
        assert!(
            matches!(
                err,
                LuaError::Budget {
                    phase: Phase::Step,
                    tick: 1,
                    budget: LUA_INSTRUCTION_BUDGET,
                    ..
                }
            ),
            "{how}: {err}"
        );
        assert!(err.to_string().contains("LUA_INSTRUCTION_BUDGET"), "{err}");
    }
}

#[test]
fn a_script_that_fills_memory_is_stopped_at_the_limit() {
    let cfg = with_param(config("endless.lua", 2, 1), "how", "memory");
    let mut c = LuaController::new(&cfg).unwrap();
    let err = c.step(&frame(1, 2), &mut Command::idle(2)).unwrap_err();
    assert!(
        matches!(
            err,
            LuaError::Memory {
                robot: 2,
                phase: Phase::Step,
                tick: 1,
                limit: LUA_MEMORY_LIMIT
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("LUA_MEMORY_LIMIT"), "{err}");
}

#[test]
fn state_a_snapshot_cannot_hold_is_named() {
    let cases = [
        (
            "closure",
            "jobs.tick",
            "a function made after the script loaded",
        ),
        ("coroutine", "jobs.worker", "a coroutine"),
    ];
    for (what, path, kind) in cases {
        let cfg = with_param(config("unsupported.lua", 1, 1), "what", what);
        let mut c = LuaController::new(&cfg).unwrap();
        run(&mut c, 1..=1);
        let err = c.snapshot().unwrap_err();
        let LuaError::Unsnapshottable {
            path: p, what: w, ..
        } = &err
        else {
            panic!("{what}: {err}");
        };
        assert_eq!((p.as_str(), w.as_str()), (path, kind), "{err}");
    }
}

/// The swarm's commands are each robot's own controller's, stepped by hand, whatever the
/// number of worker threads; a respawn from the snapshot changes nothing.
#[test]
fn a_swarm_steps_as_its_robots_do_whatever_its_threads() {
    let (robots, seed) = (5u32, 8u64);
    let template = config("stateful.lua", 0, seed);
    let mut by_hand: Vec<LuaController> = (1..=robots)
        .map(|id| LuaController::new(&template.for_robot(id, seed)).unwrap())
        .collect();
    let mut swarms = [
        LuaSwarm::new(&template, robots, 1, true, DEADLINE),
        LuaSwarm::new(&template, robots, 3, true, DEADLINE),
    ];
    let live = vec![true; robots as usize];
    let mut want: Vec<Command> = (1..=robots).map(Command::idle).collect();
    let mut got = vec![want.clone(), want.clone()];
    for tick in 1..=40u64 {
        let frames: Vec<SensorFrame> = (1..=robots).map(|id| frame(tick, id)).collect();
        for (c, (f, out)) in by_hand.iter_mut().zip(frames.iter().zip(&mut want)) {
            c.step(f, out).unwrap();
        }
        for (s, out) in swarms.iter_mut().zip(&mut got) {
            if tick == 20 {
                s.respawn(2, &NEVER).unwrap();
            }
            assert!(
                s.step(tick, &frames, &live, out, &NEVER)
                    .unwrap()
                    .is_empty()
            );
            assert_eq!(*out, want, "tick {tick}");
        }
    }
}

/// A robot whose script fails is reported once, at its tick, with its error; the others go
/// on.
#[test]
fn a_swarm_reports_a_failed_robot_once() {
    let robots = 3u32;
    let mut swarm = LuaSwarm::new(
        &config("runtime_error.lua", 0, 1),
        robots,
        2,
        false,
        DEADLINE,
    );
    let mut commands: Vec<Command> = (1..=robots).map(Command::idle).collect();
    let mut live = vec![true; robots as usize];
    live[1] = false;
    let mut failed = Vec::new();
    for tick in 1..=5u64 {
        let frames: Vec<SensorFrame> = (1..=robots).map(|id| frame(tick, id)).collect();
        for (robot, e) in swarm
            .step(tick, &frames, &live, &mut commands, &NEVER)
            .unwrap()
        {
            assert!(e.to_string().contains("stack traceback"), "{e}");
            failed.push((tick, robot));
        }
    }
    assert_eq!(failed, vec![(3, 1), (3, 3)]);
}

#[test]
fn the_scanner_drive_follows_argos_actuator_call_by_call() {
    let mut c = LuaController::new(&config("scanner.lua", 1, 1)).unwrap();
    // ARGoS's actuator starts switched off.
    assert_eq!(
        c.actuators().devices.distance_scanner.drive,
        ScannerDrive::Off
    );
    let drives: Vec<_> = run(&mut c, 1..=7)
        .iter()
        .map(|c| c.distance_scanner.drive())
        .collect();
    assert_eq!(
        drives,
        [
            ScannerDrive::Angle(1.5),
            ScannerDrive::rpm(30.0),
            // `enable` locks the turret at the last angle set, as ARGoS's `Enable` does.
            ScannerDrive::Angle(1.5),
            ScannerDrive::Off,
            ScannerDrive::Angle(1.5),
            ScannerDrive::Turning(0.0),
            ScannerDrive::Turning(0.0),
        ]
        .map(Some)
    );
}

/// A folder of its own for one test, made afresh: `files` are (relative path, text).
fn folder(test: &str, files: &[(&str, &str)]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("chainsim-lua-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    for (name, text) in files {
        let p = dir.join(name);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, text).unwrap();
    }
    dir
}

/// The error a call into `c`'s state raises, as the script would see it through `pcall`.
fn lua_error_of(c: &LuaController, code: &str) -> String {
    let (ok, msg): (bool, Value) = c
        .lua()
        .load(format!("return pcall(function() {code} end)"))
        .eval()
        .unwrap();
    assert!(!ok, "{code} succeeded");
    msg.to_string().unwrap()
}

/// `dofile`, `loadfile` and `require` keep one rule: files inside the working folder or the
/// script's folder, regular files only, refused before a byte is read (a FIFO would block the
/// open, `/dev/zero` would never end), and at most LUA_SOURCE_MAX_BYTES.
#[test]
fn scripts_load_only_regular_files_inside_their_folders() {
    let dir = folder(
        "files",
        &[
            ("work/main.lua", "function init() end function step() end"),
            ("work/lib/ok.lua", "return 7"),
            ("work/ok.lua", "return 8"),
            ("outside.lua", "return 9"),
        ],
    );
    let work = dir.join("work");
    std::os::unix::fs::symlink(dir.join("outside.lua"), work.join("escape.lua")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", work.join("zero.lua")).unwrap();
    let fifo = std::ffi::CString::new(work.join("fifo.lua").display().to_string()).unwrap();
    // SAFETY: mkfifo with a valid C string.
    assert_eq!(unsafe { libc::mkfifo(fifo.as_ptr(), 0o600) }, 0);
    std::fs::write(
        work.join("big.lua"),
        vec![b' '; LUA_SOURCE_MAX_BYTES as usize + 1],
    )
    .unwrap();
    let c = LuaController::new(&LuaConfig::new(work.join("main.lua"), 1, 1)).unwrap();
    let g = |code: &str| -> i64 { c.lua().load(code).eval().unwrap() };
    assert_eq!(g("return dofile('lib/ok.lua')"), 7);
    assert_eq!(g("return loadfile('lib/ok.lua')()"), 7);
    assert_eq!(g("return require('ok')"), 8);
    assert_eq!(g("return require('lib.ok')"), 7);
    let outside = dir.join("outside.lua").display().to_string();
    for code in [
        format!("dofile('{outside}')"),
        "dofile('../outside.lua')".to_string(),
        "dofile('escape.lua')".to_string(),
        "require('escape')".to_string(),
        format!("assert(loadfile('{outside}'))"),
        "assert(loadfile('lib/../../outside.lua'))".to_string(),
    ] {
        let e = lua_error_of(&c, &code);
        assert!(e.contains("lies outside the working folder"), "{code}: {e}");
    }
    for (code, why) in [
        ("dofile('fifo.lua')", "not a regular file (a FIFO)"),
        ("dofile('zero.lua')", "lies outside"),
        ("dofile('/dev/zero')", "lies outside"),
        ("dofile('lib')", "not a regular file (a folder)"),
        ("dofile('big.lua')", "longer than LUA_SOURCE_MAX_BYTES"),
        ("require('fifo')", "not a regular file (a FIFO)"),
    ] {
        let e = lua_error_of(&c, code);
        assert!(e.contains(why), "{code}: {e}");
    }
    // The controller's own script is held to the same reading rules.
    for (script, why) in [
        (work.join("fifo.lua"), "not a regular file (a FIFO)"),
        (
            PathBuf::from("/dev/zero"),
            "not a regular file (a character device)",
        ),
        (work.join("big.lua"), "longer than LUA_SOURCE_MAX_BYTES"),
    ] {
        let e = LuaController::new(&LuaConfig::new(&script, 1, 1)).unwrap_err();
        assert!(e.to_string().contains(why), "{}: {e}", script.display());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A finalizer would run with hooks off, where no budget stops a loop (in a step, or as the
/// state closes): a metatable with `__gc` is refused, and one that gains it later finalizes
/// nothing, before a snapshot or after its restore.
#[test]
fn finalizers_are_refused_and_never_run() {
    let dir = folder(
        "gc",
        &[(
            "gc.lua",
            "local mt = {}\n\
             keep = setmetatable({}, mt)\n\
             mt.__gc = function() finalized = true end\n\
             function init() end\n\
             function step() end",
        )],
    );
    let cfg = LuaConfig::new(dir.join("gc.lua"), 1, 1);
    let c = LuaController::new(&cfg).unwrap();
    let e = lua_error_of(
        &c,
        "setmetatable({}, {__gc = function() while true do end end})",
    );
    assert!(e.contains("a metatable with __gc is refused"), "{e}");
    let collect = "keep = nil collectgarbage() collectgarbage() return finalized == nil";
    let restored = LuaController::restore(&cfg, &c.snapshot().unwrap()).unwrap();
    for state in [&c, &restored] {
        assert!(state.lua().load(collect).eval::<bool>().unwrap());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Out of memory, a step stops as at its budget: `pcall` cannot catch it (each retry would cost
/// a full collection), and the error is the memory limit's.
#[test]
fn a_full_memory_stops_the_step_through_pcall() {
    let dir = folder(
        "memory",
        &[(
            "fill.lua",
            "function init() end\n\
             function step()\n\
               local t = {}\n\
               for i = 1, 100 do\n\
                 pcall(function() while true do t[#t + 1] = string.rep('x', 1 << 16) .. #t end end)\n\
               end\n\
               robot.wheels.set_velocity(1, 1)\n\
             end",
        )],
    );
    let mut c = LuaController::new(&LuaConfig::new(dir.join("fill.lua"), 1, 1)).unwrap();
    let mut out = Command::idle(1);
    let e = c.step(&frame(1, 1), &mut out).unwrap_err();
    assert!(matches!(e, LuaError::Memory { tick: 1, .. }), "{e}");
    assert_eq!(out, Command::idle(1));
    let _ = std::fs::remove_dir_all(&dir);
}

/// What a script adds to the string metatable survives a snapshot; NaN in `robot.in_chain`
/// is reported as it is (the chain study does not count it in the chain).
#[test]
fn the_string_metatable_is_restored_and_nan_is_not_in_chain() {
    let dir = folder(
        "strings",
        &[(
            "strings.lua",
            "local function call(s, n) return #s * n end\n\
             function init() getmetatable('').__call = call end\n\
             function step() robot.in_chain = ('abc')(2) == 6 and 0/0 or 1 end",
        )],
    );
    // `init` sets the metatable's field, which reloading the script (as a restore does) does
    // not: only the snapshot brings it back.
    let mut cfg = LuaConfig::new(dir.join("strings.lua"), 1, 1);
    cfg.report = world::experiment::ExperimentKind::Chain.report_names();
    let mut c = LuaController::new(&cfg).unwrap();
    let mut out = Command::idle(1);
    c.step(&frame(1, 1), &mut out).unwrap();
    assert!(out.report.values[1].is_nan());
    let mut restored = LuaController::restore(&cfg, &c.snapshot().unwrap()).unwrap();
    restored.step(&frame(2, 1), &mut out).unwrap();
    assert!(out.report.values[1].is_nan());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A call stuck in C (a pathological `string.find`) fails its robot at its tick once the
/// deadline has passed; the robots after it on the same worker thread are stepped by a new
/// one, exactly as they would have been; a stop while a call is stuck ends the tick at once.
#[test]
fn the_watchdog_fails_a_stuck_call_and_the_others_go_on() {
    let robots = 4u32;
    let template = with_param(
        with_param(
            with_param(config("wander.lua", 0, 5), "fail", "find"),
            "victim",
            "2",
        ),
        "at",
        "3",
    );
    let short = std::time::Duration::from_secs(2);
    let mut swarm = LuaSwarm::new(&template, robots, 1, false, short);
    let mut by_hand: Vec<LuaController> = (1..=robots)
        .map(|id| LuaController::new(&template.for_robot(id, 5)).unwrap())
        .collect();
    let mut live = vec![true; robots as usize];
    let mut got: Vec<Command> = (1..=robots).map(Command::idle).collect();
    let mut want = got.clone();
    for tick in 1..=6u64 {
        let frames: Vec<SensorFrame> = (1..=robots).map(|id| frame(tick, id)).collect();
        let failed = swarm.step(tick, &frames, &live, &mut got, &NEVER).unwrap();
        if tick == 3 {
            assert_eq!(failed.len(), 1, "{failed:?}");
            assert_eq!(failed[0].0, 2);
            assert!(
                matches!(&failed[0].1, crate::swarm::Failure::Unanswered(w) if w.contains("did not return within the deadline"))
            );
            live[1] = false;
        } else {
            assert!(failed.is_empty(), "tick {tick}: {failed:?}");
        }
        for (i, c) in by_hand.iter_mut().enumerate() {
            if i != 1 {
                c.step(&frames[i], &mut want[i]).unwrap();
            }
        }
        for i in [0, 2, 3] {
            assert_eq!(got[i], want[i], "tick {tick}, robot {}", i + 1);
        }
    }
    let stop = std::sync::atomic::AtomicBool::new(true);
    let mut stuck = LuaSwarm::new(&template, robots, 2, false, DEADLINE);
    let frames: Vec<SensorFrame> = (1..=robots).map(|id| frame(1, id)).collect();
    let live = vec![true; robots as usize];
    for tick in 1..=2 {
        stuck.step(tick, &frames, &live, &mut got, &NEVER).unwrap();
    }
    let e = stuck.step(3, &frames, &live, &mut got, &stop).unwrap_err();
    assert!(matches!(e, crate::swarm::StepError::Interrupted), "{e}");
}

/// `robot.positioning` as ARGoS's wrapper makes it: the origin and no rotation until the first
/// reading, then new `position` and `orientation` tables every tick, the orientation with
/// `toeulerangles()` and `toangleaxis()`.
#[test]
fn positioning_has_argos_s_fields_and_methods() {
    use protocol::devices::positioning::{Quaternion, Reading};
    let mut cfg = config("idle.lua", 1, 1);
    cfg.rig.positioning = protocol::devices::Declared::new(());
    let mut c = LuaController::new(&cfg).unwrap();
    let eval = |c: &LuaController, code: &str| -> Vec<f64> {
        c.lua()
            .load(code)
            .eval::<mlua::Variadic<f64>>()
            .unwrap()
            .to_vec()
    };
    let p = "local p = robot.positioning ";
    assert_eq!(
        eval(
            &c,
            &format!(
                "{p} return p.position.x, p.position.y, p.position.z, p.orientation.w, p.orientation.z"
            )
        ),
        [0.0, 0.0, 0.0, 1.0, 0.0]
    );
    let old = c
        .lua()
        .load("return robot.positioning.position")
        .eval::<Table>()
        .unwrap();
    let mut f = frame(1, 1);
    f.positioning = Reading {
        position: [1.5, -0.25, 0.0],
        orientation: Quaternion::about_z(-2.0),
    };
    let mut out = Command::idle(1);
    c.step(&f, &mut out).unwrap();
    let q = f.positioning.orientation;
    assert_eq!(
        eval(
            &c,
            &format!(
                "{p} return p.position.x, p.position.y, p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z"
            )
        ),
        [1.5, -0.25, q.w, q.x, q.y, q.z]
    );
    // Last tick's table keeps last tick's numbers.
    assert_eq!(old.get::<f64>("x").unwrap(), 0.0);
    assert_eq!(
        eval(&c, "return robot.positioning.orientation:toeulerangles()"),
        q.euler_zyx()
    );
    let (angle, axis) = q.angle_axis();
    assert_eq!(
        eval(
            &c,
            "local a, v = robot.positioning.orientation:toangleaxis() return a, v.x, v.y, v.z"
        ),
        [angle, axis[0], axis[1], axis[2]]
    );
}

/// `robot.light` as ARGoS's wrapper makes it: 24 tables `{angle, value}` in sensor order,
/// the angles fixed at creation and the values 0 until the first reading; then each tick
/// writes the values in place (the same tables) and leaves the angles alone. Absent unless
/// the scenario declares the device.
#[test]
fn light_has_argos_s_table() {
    use protocol::devices::light::{Reading, angle};
    let c = LuaController::new(&config("idle.lua", 1, 1)).unwrap();
    assert!(
        c.lua()
            .load("return robot.light == nil")
            .eval::<bool>()
            .unwrap()
    );
    let mut cfg = config("idle.lua", 1, 1);
    cfg.rig.light = protocol::devices::Declared::new(());
    let mut c = LuaController::new(&cfg).unwrap();
    let eval = |c: &LuaController, code: &str| -> Vec<f64> {
        c.lua()
            .load(code)
            .eval::<mlua::Variadic<f64>>()
            .unwrap()
            .to_vec()
    };
    assert_eq!(eval(&c, "return #robot.light"), [24.0]);
    assert_eq!(
        eval(
            &c,
            "return robot.light[1].angle, robot.light[13].angle, robot.light[24].value"
        ),
        [angle(0), angle(12), 0.0]
    );
    let first = c
        .lua()
        .load("return robot.light[3]")
        .eval::<Table>()
        .unwrap();
    c.lua().load("robot.light[2].angle = 7").exec().unwrap();
    let mut f = frame(1, 1);
    f.light = Reading::dark();
    f.light.sensors[2].value = 0.75;
    f.light.sensors[1].value = 0.5;
    let mut out = Command::idle(1);
    c.step(&f, &mut out).unwrap();
    assert_eq!(first.get::<f64>("value").unwrap(), 0.75, "written in place");
    assert_eq!(
        eval(
            &c,
            "return robot.light[3].value, robot.light[2].value, robot.light[2].angle"
        ),
        [0.75, 0.5, 7.0]
    );
}

/// The wheel encoders' fields join `robot.wheels` beside `set_velocity`, as ARGoS's sensor
/// and actuator share the table: 0 and the axis length before the first tick, then each
/// tick's reading.
#[test]
fn wheel_encoders_join_the_wheels_table() {
    use protocol::devices::wheel_encoders::{Config, Reading};
    let mut cfg = config("idle.lua", 1, 1);
    cfg.rig.wheel_encoders = protocol::devices::Declared::new(Config {
        axis_length_cm: 14.0,
    });
    let mut c = LuaController::new(&cfg).unwrap();
    let eval = |c: &LuaController, code: &str| -> Vec<f64> {
        c.lua()
            .load(code)
            .eval::<mlua::Variadic<f64>>()
            .unwrap()
            .to_vec()
    };
    let fields = "local w = robot.wheels return w.distance_left, w.distance_right, w.velocity_left, w.velocity_right, w.axis_length";
    assert_eq!(eval(&c, fields), [0.0, 0.0, 0.0, 0.0, 14.0]);
    assert!(matches!(
        c.lua()
            .load("return robot.wheels.set_velocity")
            .eval::<Value>()
            .unwrap(),
        Value::Function(_)
    ));
    let mut f = frame(1, 1);
    f.wheel_encoders = Reading {
        distance_left_cm: 1.0,
        distance_right_cm: -0.5,
        velocity_left_cm_s: 10.0,
        velocity_right_cm_s: -5.0,
        axis_length_cm: 14.0,
    };
    let mut out = Command::idle(1);
    c.step(&f, &mut out).unwrap();
    assert_eq!(eval(&c, fields), [1.0, -0.5, 10.0, -5.0, 14.0]);
    // Without the sensor, the wheels' table has only the actuator's function.
    let c = LuaController::new(&config("idle.lua", 1, 1)).unwrap();
    assert!(matches!(
        c.lua()
            .load("return robot.wheels.velocity_left")
            .eval::<Value>()
            .unwrap(),
        Value::Nil
    ));
}

/// Frame 0, the world before its first step, is answered with what `init` set and without a
/// call of `step`, so that init's wheels move the robot in tick 1 and its message is heard at
/// tick 1, as in ARGoS; `step` first runs at tick 1, and what it sets goes out with tick 1's
/// command.
#[test]
fn frame_0_is_answered_with_what_init_set_and_step_starts_at_tick_1() {
    let dir = folder(
        "init-acts",
        &[(
            "main.lua",
            "steps = 0\n\
             function init() robot.wheels.set_velocity(3, 4) robot.range_and_bearing.set_data(1, 42) end\n\
             function step() steps = steps + 1 robot.wheels.set_velocity(5, 6) end",
        )],
    );
    let mut cfg = LuaConfig::new(dir.join("main.lua"), 1, 1);
    cfg.rig = rig();
    let mut c = LuaController::new(&cfg).unwrap();
    let mut out = Command::idle(1);
    c.first(&frame(0, 1), &mut out).unwrap();
    assert_eq!(
        (out.tick, out.wheels.left_cm_s, out.wheels.right_cm_s),
        (0, 3.0, 4.0)
    );
    assert_eq!(out.range_and_bearing.payload[0], 42);
    let steps = |c: &LuaController| -> i64 { c.lua().load("return steps").eval().unwrap() };
    assert_eq!(steps(&c), 0, "no step for frame 0");
    c.step(&frame(1, 1), &mut out).unwrap();
    assert_eq!(
        (out.tick, out.wheels.left_cm_s, out.wheels.right_cm_s),
        (1, 5.0, 6.0)
    );
    assert_eq!(out.range_and_bearing.payload[0], 42);
    assert_eq!(steps(&c), 1);
    let _ = std::fs::remove_dir_all(dir);
}
