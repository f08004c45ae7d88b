//! The light sensor (`[light]`, ARGoS's `footbot_light`) and a light entity end to end: a
//! Lua controller (`tests/data/lua/light.lua`) turns every robot on the spot towards a light
//! hung high over the nest, then stands. The run is the same in process and with one agent
//! process per robot, and its trace shows every robot facing the light.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use chainsim_tests::{assert_clean, bin, digest, run_id, scratch_dir, text};
use serde_json::Value;
use world::run::trace::Trace;

const ROBOTS: u32 = 10;
const TICKS: u64 = 300;
/// The light: over the middle of the nest, higher than any robot's neighbour can hide it
/// from (the ray from a robot's origin clears a robot 0.2 m away), bright enough to reach
/// the whole nest (distance over intensity below 2.5).
const LIGHT: [f64; 3] = [0.0, -3.0, 2.5];
const INTENSITY: f64 = 3.0;
/// How near the light's direction a robot ends: the script stops within 0.03 rad of the
/// direction the ring's readings point to, which is the light's to a few hundredths.
const NEAR: f64 = 0.1;

fn lua_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/lua")
}

/// The built-in scenario with `[light]`, one light, and `light.lua` for every robot.
fn light_scenario(run: &str) -> PathBuf {
    let dir = lua_dir().canonicalize().unwrap();
    let [x, y, z] = LIGHT;
    let text = format!(
        "{}\n[light]\n\n[[arena.lights]]\nid = \"lamp\"\nposition = [{x:?}, {y:?}, {z:?}]\n\
         colour = [255, 255, 0]\nintensity = {INTENSITY:?}\n\n\
         [lua]\nscript = \"{}\"\nwork_dir = \"{}\"\nid_prefix = \"fb\"\n",
        world::sim::scenario::DEFAULT_SCENARIO_TOML,
        dir.join("light.lua").display(),
        dir.display()
    );
    let path = scratch_dir("light").join(format!("{run}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// One run on `transport`, recorded in a trace of every tenth tick.
fn recorded(run: &str, transport: &str) -> (Value, Trace) {
    let dir = scratch_dir("light");
    let scenario = light_scenario(run);
    let json = dir.join(format!("{run}-{transport}.json"));
    let trace = dir.join(format!("{run}-{transport}.trace"));
    let out = Command::new(bin("launch"))
        .args([
            "run",
            "--quiet",
            "--no-latency",
            "--until",
            "never",
            "--seed",
            "3",
            "--robots",
            &ROBOTS.to_string(),
            "--max-ticks",
            &TICKS.to_string(),
            "--run-id",
            run,
            "--transport",
            transport,
            "--trace-every",
            "10",
        ])
        .arg("--scenario")
        .arg(&scenario)
        .arg("--json")
        .arg(&json)
        .arg("--trace")
        .arg(&trace)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .output()
        .expect("launch runs");
    assert!(out.status.success(), "{transport}:\n{}", text(&out));
    let result = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    (result, Trace::open_strict(&trace).unwrap())
}

/// `a - b` as an angle in [-pi, pi].
fn off(a: f64, b: f64) -> f64 {
    protocol::angle::signed_normalize(a - b)
}

/// Every robot started facing away from the light (most of them far), turned on the spot,
/// and stands facing it, its brightest sensor one of the two in front: a reading absent, or
/// at the wrong angles, or mirrored, would leave robots turning or facing elsewhere.
fn assert_facing_the_light(trace: &Trace) {
    let first = trace.frames.first().unwrap();
    let last = trace.frames.last().unwrap();
    assert_eq!(last.tick, TICKS);
    assert_eq!(last.robots.len(), ROBOTS as usize);
    let towards = |r: &world::run::trace::RobotRecord| (LIGHT[1] - r.y).atan2(LIGHT[0] - r.x);
    let far = first
        .robots
        .iter()
        .filter(|r| off(r.yaw, towards(r)).abs() > 0.5)
        .count();
    assert!(
        far >= ROBOTS as usize / 2,
        "only {far} robots start far from facing the light: the test proves little"
    );
    for (i, (a, z)) in first.robots.iter().zip(&last.robots).enumerate() {
        assert!(
            off(z.yaw, towards(z)).abs() < NEAR,
            "robot {i} faces {} at the end, the light lies at {} (it started at {})",
            z.yaw,
            towards(z),
            a.yaw
        );
        assert_eq!((z.x, z.y), (a.x, a.y), "robot {i} turned on the spot");
        assert!(
            z.state == 1 || z.state == 24,
            "robot {i}'s brightest sensor is {}, not one of the two in front",
            z.state
        );
    }
}

/// In process and with one agent process per robot: the robots face the light, and the two
/// runs' digests and traces are equal.
#[test]
fn a_lua_controller_turns_to_the_light_in_process_and_in_agent_processes() {
    let run = run_id("lightshm");
    let (inproc, inproc_trace) = recorded(&run, "inproc");
    assert_facing_the_light(&inproc_trace);
    let (shm, shm_trace) = recorded(&run, "shm");
    assert_eq!(digest(&shm), digest(&inproc), "agents vs in process");
    assert_eq!(shm["faults"], serde_json::json!([]), "{shm}");
    assert_eq!(shm_trace.frames, inproc_trace.frames);
    assert_clean(&run);
}
