//! The test device `compass` (cargo feature `test-devices`, which the tests' build turns on
//! and nothing shipped does) end to end: a device is its modules and one line in the device
//! list, and works wherever the shipped devices do. A scenario declaring `[compass]` runs a
//! Lua controller (`tests/data/lua/compass.lua`) that turns each robot until its compass reads
//! a heading, then stands, and reports the reading in `robot.state`; the run is the same in
//! process, with one agent process per robot and across hosts, and its trace shows every robot
//! facing the heading with the reading it reported.

use std::process::{Command, Stdio};

use crate::serial;
use chainsim_tests::device_run::{DeviceRun, angle_off as off, lua_dir};
use chainsim_tests::hosts::{
    Reaper, free_port, hosts_file, keys, loopback_pair, result_with_bridges, start_bridge,
    world_keys,
};
use chainsim_tests::{assert_clean, bin, digest, run_id, scratch_dir};
use world::run::trace::{Trace, TraceFrame};

const ROBOTS: u32 = 10;
const TICKS: u64 = 200;
/// The heading `compass.lua` turns to (its default), rad.
const HEADING: f64 = 1.0;
/// How near the heading it stops.
const NEAR: f64 = 0.05;

/// The built-in scenario with `[compass]` declared and `compass.lua` for every robot, run in
/// `tests/data/lua/` (the folder the bridges allow for Lua), recorded every tick.
fn compass_run() -> DeviceRun {
    DeviceRun {
        folder: "devices",
        tables: "[compass]\n".into(),
        script: "compass.lua",
        seed: 5,
        ticks: TICKS,
        robots: vec!["--robots".into(), ROBOTS.to_string()],
        trace_every: 1,
    }
}

/// What `compass.lua` reports for a reading of heading `yaw`.
fn reported(yaw: f64) -> u8 {
    ((protocol::angle::signed_normalize(yaw) + std::f64::consts::PI) * 10.0).floor() as u8
}

/// Every robot started away from the heading (most of them far), turned, and stands facing
/// it at the end, reporting what its compass reads: a reading that were absent (0) or not the
/// heading would leave robots turning or facing elsewhere.
fn assert_steered(trace: &Trace) {
    let first: &TraceFrame = trace.frames.first().unwrap();
    let last: &TraceFrame = trace.frames.last().unwrap();
    assert_eq!(last.tick, TICKS);
    assert_eq!(last.robots.len(), ROBOTS as usize);
    let far = first
        .robots
        .iter()
        .filter(|r| off(r.yaw, HEADING).abs() > 0.5)
        .count();
    assert!(
        far >= ROBOTS as usize / 2,
        "only {far} robots start far from the heading: the test proves little"
    );
    for (i, (a, z)) in first.robots.iter().zip(&last.robots).enumerate() {
        assert!(
            off(z.yaw, HEADING).abs() < NEAR,
            "robot {i} faces {} at the end, not {HEADING} (it started at {})",
            z.yaw,
            a.yaw
        );
        assert_eq!((z.x, z.y), (a.x, a.y), "robot {i} turned on the spot");
        assert_eq!(z.state, reported(z.yaw), "robot {i}'s reported reading");
    }
}

/// In process and with one agent process per robot: the robots face the heading, the two
/// runs' digests are equal, and so are their traces, tick by tick.
#[test]
fn the_compass_steers_a_lua_controller_in_process_and_in_agent_processes() {
    let _serial = serial();
    compass_run().assert_same_in_agent_processes(&run_id("compassshm"), assert_steered);
}

/// Across hosts (two bridges on loopback, each with its agents): the in-process digest, so
/// the reading crossed the host wire bit for bit.
#[test]
fn the_compass_crosses_hosts() {
    let _serial = serial();
    let run = run_id("compasshost");
    let compass = compass_run();
    let (inproc, trace) = compass.recorded(&run, "inproc");
    assert_steered(&trace);
    let world = format!("127.0.0.1:{}", free_port());
    let hosts = loopback_pair();
    let file = hosts_file(&run, &world, &hosts);
    let keys = keys(&run, &file, "own");
    let lua_root = lua_dir().canonicalize().unwrap().display().to_string();
    let mut bridges = Reaper(
        hosts
            .iter()
            .map(|h| start_bridge(&[], h, &world, &keys, &["--lua-root", &lua_root]))
            .collect(),
    );
    let json = scratch_dir("devices").join(format!("{run}-hosts.json"));
    let out = Command::new(bin("launch"))
        .args(compass.flags(&run, &json))
        .arg("--hosts")
        .arg(&file)
        .args(world_keys(&keys))
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let result = result_with_bridges(&out, &json, bridges.0.drain(..).collect());
    assert_eq!(result["transport"], "hosts");
    assert_eq!(result["faults"], serde_json::json!([]), "{result}");
    assert_eq!(digest(&result), digest(&inproc), "hosts vs in process");
    assert_clean(&run);
}
