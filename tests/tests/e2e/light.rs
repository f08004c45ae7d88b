//! The light sensor (`[light]`, ARGoS's `footbot_light`) and a light entity end to end: a
//! Lua controller (`tests/data/lua/light.lua`) turns every robot on the spot towards a light
//! hung high over the nest, then stands. The run is the same in process and with one agent
//! process per robot, and its trace shows every robot facing the light.

use chainsim_tests::device_run::{DeviceRun, angle_off as off};
use chainsim_tests::run_id;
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

/// The built-in scenario with `[light]`, one light, and `light.lua` for every robot,
/// recorded every tenth tick.
fn light_run() -> DeviceRun {
    let [x, y, z] = LIGHT;
    DeviceRun {
        folder: "light",
        tables: format!(
            "[light]\n\n[[arena.lights]]\nid = \"lamp\"\nposition = [{x:?}, {y:?}, {z:?}]\n\
             colour = [255, 255, 0]\nintensity = {INTENSITY:?}\n"
        ),
        script: "light.lua",
        seed: 3,
        ticks: TICKS,
        robots: vec!["--robots".into(), ROBOTS.to_string()],
        trace_every: 10,
    }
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
    light_run().assert_same_in_agent_processes(&run_id("lightshm"), assert_facing_the_light);
}
