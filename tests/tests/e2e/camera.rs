//! The LEDs (`[leds]`) and the colored-blob omnidirectional camera (`[camera]`) end to end: a
//! Lua controller (`tests/data/lua/camera.lua`) lights robot fb1 red, and every other robot
//! turns on the spot towards the nearest red blob its camera sees, then stands. The run is
//! the same in process and with one agent process per robot, and its trace shows the robots
//! that see fb1 facing it.

use chainsim_tests::device_run::{DeviceRun, angle_off as off};
use chainsim_tests::run_id;
use world::run::trace::Trace;

const ROBOTS: u32 = 4;
const TICKS: u64 = 300;
/// How near fb1's centre a robot that sees it ends facing: the script stops within 0.03 rad
/// of its nearest red LED, which lies on fb1's ring, at most 0.09 m from its centre.
const NEAR: f64 = 0.25;

/// The built-in scenario with `[leds]` and `[camera]`, the robots placed in a square of
/// 0.8 m (so that most see each other), and `camera.lua` for every robot, recorded every
/// tenth tick.
fn camera_run() -> DeviceRun {
    DeviceRun {
        folder: "camera",
        tables: "[leds]\n\n[camera]\n".into(),
        script: "camera.lua",
        seed: 5,
        ticks: TICKS,
        robots: [
            "--set",
            &format!("robots.count={ROBOTS}"),
            "--set",
            "robots.placement_min=[-0.4, -3.4]",
            "--set",
            "robots.placement_max=[0.4, -2.6]",
        ]
        .map(String::from)
        .to_vec(),
        trace_every: 10,
    }
}

/// fb1 stands and sees nothing (its camera is off); every robot that sees blobs at the end
/// (its `state`) faces fb1, and some do, having started facing elsewhere: colours absent,
/// angles mirrored or blobs never seen would leave them turning or facing elsewhere.
fn assert_facing_fb1(trace: &Trace) {
    let first = trace.frames.first().unwrap();
    let last = trace.frames.last().unwrap();
    assert_eq!(last.tick, TICKS);
    assert_eq!(last.robots.len(), ROBOTS as usize);
    let fb1 = &last.robots[0];
    assert_eq!(fb1.state, 0, "fb1's camera is off");
    let towards = |r: &world::run::trace::RobotRecord| (fb1.y - r.y).atan2(fb1.x - r.x);
    let mut turned = 0;
    for (i, (a, z)) in first.robots.iter().zip(&last.robots).enumerate().skip(1) {
        assert_eq!((z.x, z.y), (a.x, a.y), "robot {i} turned on the spot");
        if z.state == 0 {
            continue;
        }
        assert!(
            off(z.yaw, towards(z)).abs() < NEAR,
            "robot {i} sees {} blobs and faces {}, fb1 lies at {}",
            z.state,
            z.yaw,
            towards(z)
        );
        if off(a.yaw, towards(a)).abs() > 0.5 {
            turned += 1;
        }
    }
    assert!(
        turned >= 1,
        "no robot turned towards fb1: the test proves little"
    );
}

/// In process and with one agent process per robot: the robots that see fb1 face it, and the
/// two runs' digests and traces are equal.
#[test]
fn robots_turn_to_a_red_robot_in_process_and_in_agent_processes() {
    camera_run().assert_same_in_agent_processes(&run_id("camshm"), assert_facing_fb1);
}
