//! The devices' tests through the sensing pass: hand-computed cases for each sensor, then
//! ARGoS's golden readings, sensed directly through the rig (no motion), so they hold
//! whatever the motion model does.

use std::f64::consts::PI;

use protocol::devices::distance_scanner as scanner_device;
use protocol::{Command, CommandIssues, ScannerDrive, SensorFrame};

use super::Rig;
use super::distance_scanner::{self, ScannerMode};
use crate::sim::arena::Arena;
use crate::sim::body::{Body, Liveness, Pose};
use crate::sim::conformance::{CaseReport, Tolerances};
use crate::sim::geometry::{Point, direction, heading};
use crate::sim::golden_stops::Stop;
use crate::sim::scenario::{BoxSpec, Scenario};

/// The scenario's scanner table.
fn scanner(s: &mut Scenario) -> &mut distance_scanner::Spec {
    s.devices
        .distance_scanner
        .as_mut()
        .expect("the scenario has a scanner")
}

fn scenario(boxes: &[BoxSpec]) -> Scenario {
    let mut s = Scenario::default_landmarks();
    s.arena.boxes = boxes.to_vec();
    scanner(&mut s).mode = ScannerMode::Angle;
    scanner(&mut s).value = 0.0;
    s
}

fn wall(name: &str, centre: [f64; 2], size: [f64; 2], height: f64) -> BoxSpec {
    BoxSpec {
        name: name.into(),
        centre,
        size,
        yaw_deg: 0.0,
        height,
        movable: false,
        mass: None,
    }
}

fn body(id: u32, x: f64, y: f64, yaw_deg: f64) -> Body {
    Body {
        id,
        pose: Pose {
            x,
            y,
            yaw: yaw_deg.to_radians(),
        },
        liveness: Liveness::Alive,
        failed_at: None,
    }
}

/// Bodies numbered from 1 at (x, y, yaw in degrees).
fn numbered(placed: &[(f64, f64, f64)]) -> Vec<Body> {
    placed
        .iter()
        .enumerate()
        .map(|(k, &(x, y, yaw))| body(k as u32 + 1, x, y, yaw))
        .collect()
}

/// Robot `b`'s command: its id in RAB byte 1, its scanner driven by `drive`.
fn command(b: &Body, drive: ScannerDrive) -> Command {
    let mut c = Command::idle(b.id);
    c.range_and_bearing.payload[0] = b.id as u8;
    c.distance_scanner = scanner_device::Setting::new(drive);
    c
}

/// Every robot broadcasts its id; robot index `i`'s scanner is `drive`'s when given.
fn broadcast(rig: &mut Rig, bodies: &[Body], driven: Option<(usize, ScannerDrive)>) {
    let mut issues = CommandIssues::default();
    for (i, b) in bodies.iter().enumerate() {
        let drive = match driven {
            Some((k, d)) if k == i => d,
            _ => ScannerDrive::Scenario,
        };
        rig.models_mut().apply(i, &command(b, drive), &mut issues);
    }
    assert_eq!(issues, CommandIssues::default());
}

fn sense(s: &Scenario, bodies: &[Body], tick: u64) -> Vec<SensorFrame> {
    let arena = Arena::new(s);
    let mut rig = Rig::new(s, bodies.len());
    let mut frames = vec![SensorFrame::EMPTY; bodies.len()];
    broadcast(&mut rig, bodies, None);
    rig.sense(tick, &arena, bodies, &mut frames);
    frames
}

const R: f64 = 0.0850367546081543;

fn expected_proximity(d: f64) -> f64 {
    if d < 0.009889556 {
        1.0
    } else {
        (0.0100527 / (d + 0.000163144)).min(1.0)
    }
}

#[test]
fn proximity_facing_a_wall_follows_the_foot_bot_curve() {
    for gap in [0.005, 0.02, 0.05, 0.09] {
        let face = R + gap;
        let s = scenario(&[wall("w", [face + 0.5, 0.0], [1.0, 2.0], 1.0)]);
        let f = &sense(&s, &[body(1, 0.0, 0.0, 0.0)], 1)[0];
        for (k, deg) in [(0usize, 7.5f64), (1, 22.5), (2, 37.5), (3, 52.5)] {
            let a = deg.to_radians();
            // Along the ray from the body surface to the plane x = face.
            let d = (face - R * a.cos()) / a.cos();
            let want = if d < 0.10000000149011612 {
                expected_proximity(d)
            } else {
                0.0
            };
            let mirror = 23 - k;
            assert!(
                (f.proximity.sensors[k].value - want).abs() < 1e-12,
                "gap {gap} sensor {k}"
            );
            assert!((f.proximity.sensors[mirror].value - want).abs() < 1e-12);
            assert!((f.proximity.sensors[k].angle - a).abs() < 1e-15);
            assert!((f.proximity.sensors[mirror].angle + a).abs() < 1e-15);
        }
        for k in 6..18 {
            assert_eq!(
                f.proximity.sensors[k].value, 0.0,
                "sensor {k} looks away from the wall"
            );
        }
    }
}

#[test]
fn proximity_ignores_low_boxes_and_own_gripper_but_sees_others_gripper() {
    // A 5 cm box is below the 6 cm ring.
    let s = scenario(&[wall("low", [R + 0.02 + 0.5, 0.0], [1.0, 2.0], 0.05)]);
    let f = &sense(&s, &[body(1, 0.0, 0.0, 0.0)], 1)[0];
    assert!(f.proximity.sensors.iter().all(|p| p.value == 0.0));
    // fb2 faces fb1 (yaw 7.5): its sensor 12 (index 11, at 172.5 deg) looks straight at
    // fb1's gripper tip, 2 cm away (golden case prox_gripper_hit).
    let s = scenario(&[]);
    let x2 = 0.2000735092163086;
    let f = sense(&s, &[body(1, 0.0, 0.0, 0.0), body(2, x2, 0.0, 7.5)], 1);
    let d = (x2 - R) - (R + 0.009999999776482582);
    assert!((f[1].proximity.sensors[11].value - expected_proximity(d)).abs() < 1e-9);
    // fb1's own gripper never shows in its own readings.
    let alone = &sense(&s, &[body(1, 0.0, 0.0, 0.0)], 1)[0];
    assert!(alone.proximity.sensors.iter().all(|p| p.value == 0.0));
}

#[test]
fn scanner_reports_distances_too_close_and_nothing() {
    // Wall 5 cm in front; a box 8 cm to the left; nothing to the right or behind.
    let s = scenario(&[
        wall("front", [R + 0.05 + 0.05, 0.0], [0.1, 2.0], 1.0),
        wall("left", [0.0, R + 0.08 + 0.05], [0.1, 0.1], 1.0),
    ]);
    let f = &sense(&s, &[body(1, 0.0, 0.0, 0.0)], 1)[0];
    let short = f.distance_scanner.short();
    let long = f.distance_scanner.long();
    assert_eq!(short.len(), 2);
    assert_eq!(long.len(), 2);
    assert_eq!(short[0].angle, 0.0);
    assert!((short[0].distance_cm - 5.0).abs() < 1e-9);
    assert_eq!(short[1].angle, PI);
    assert_eq!(short[1].distance_cm, -2.0);
    // Sorted by angle: -pi/2 (right, nothing) then +pi/2 (left, 8 cm < 12 cm).
    assert_eq!(long[0].angle, -PI / 2.0);
    assert_eq!(long[0].distance_cm, -2.0);
    assert_eq!(long[1].angle, PI / 2.0);
    assert_eq!(long[1].distance_cm, -1.0);
}

#[test]
fn scanner_rotates_six_rays_per_tick() {
    let mut s = scenario(&[wall("front", [R + 0.1 + 0.05, 0.0], [0.1, 4.0], 1.0)]);
    scanner(&mut s).mode = ScannerMode::Rpm;
    scanner(&mut s).value = 2.0 * PI;
    let f = &sense(&s, &[body(1, 0.0, 0.0, 0.0)], 1)[0];
    let short = f.distance_scanner.short();
    assert_eq!(short.len(), 12);
    let step = 2.0 * PI * PI / 30.0 * 0.1 / 6.0;
    for k in 0..6 {
        let r = short[5 + k];
        assert!((r.angle - k as f64 * step).abs() < 1e-15);
        let want = (R + 0.1) / (k as f64 * step).cos() - R;
        assert!((r.distance_cm - want * 100.0).abs() < 1e-9);
    }
    assert!(short.windows(2).all(|w| w[0].angle < w[1].angle));
}

/// Robot 1 before a wall and robot 2 far from it, robot 1's scanner driven by `drive` from
/// tick 2 on, robot 2's following the scenario's turret; frames of ticks 1..=`ticks`.
fn driven(drive: Option<ScannerDrive>, ticks: u64) -> Vec<[SensorFrame; 2]> {
    let mut s = scenario(&[wall("front", [R + 0.1 + 0.05, 0.0], [0.1, 1.0], 1.0)]);
    scanner(&mut s).mode = ScannerMode::Rpm;
    scanner(&mut s).value = 2.0 * PI;
    let bodies = [body(1, 0.0, 0.0, 0.0), body(2, 0.0, 3.0, 0.0)];
    let arena = Arena::new(&s);
    let mut rig = Rig::new(&s, 2);
    broadcast(&mut rig, &bodies, None);
    let mut out = Vec::new();
    for tick in 1..=ticks {
        let mut frames = [SensorFrame::EMPTY; 2];
        rig.sense(tick, &arena, &bodies, &mut frames);
        out.push(frames);
        if let Some(d) = drive {
            broadcast(&mut rig, &bodies, Some((0, d)));
        }
    }
    out
}

fn scan(f: &SensorFrame) -> Vec<(u64, u64)> {
    f.distance_scanner
        .short()
        .iter()
        .chain(f.distance_scanner.long())
        .map(|r| (r.angle.to_bits(), r.distance_cm.to_bits()))
        .collect()
}

#[test]
fn a_robot_driving_its_scanner_as_the_scenario_does_reads_what_the_scenario_gives() {
    let own = driven(Some(ScannerDrive::rpm(2.0 * PI)), 40);
    let scenario = driven(None, 40);
    for (a, b) in own.iter().zip(&scenario) {
        assert_eq!(scan(&a[0]), scan(&b[0]));
        assert_eq!(a[0].distance_scanner.short().len(), 12);
    }
}

#[test]
fn a_robot_can_switch_its_own_scanner_off_lock_it_and_turn_it() {
    let off = driven(Some(ScannerDrive::Off), 5);
    assert_eq!(
        off[0][0].distance_scanner.short().len(),
        12,
        "tick 1 follows the scenario"
    );
    for t in &off[1..] {
        assert_eq!(
            (
                t[0].distance_scanner.short().len(),
                t[0].distance_scanner.long().len()
            ),
            (0, 0)
        );
        assert_eq!(
            t[1].distance_scanner.short().len(),
            12,
            "robot 2 keeps the scenario's"
        );
    }
    let locked = driven(Some(ScannerDrive::Angle(0.0)), 3);
    let short = locked[2][0].distance_scanner.short();
    assert_eq!(short.len(), 2);
    // Locked straight ahead: the wall 10 cm in front, as ARGoS's position control reads it.
    assert_eq!(short[0].angle, 0.0);
    assert!((short[0].distance_cm - 10.0).abs() < 1e-9, "{short:?}");
    // Turning at another speed: the fan spans that speed's step, from where it was.
    let fast = driven(Some(ScannerDrive::Turning(1.0)), 3);
    let s2 = fast[1][0].distance_scanner.short();
    let s3 = fast[2][0].distance_scanner.short();
    // Two fans of six rays, each ray 1 rad/s * 0.1 s / 6 from the previous one.
    let steps = |s: &[scanner_device::Ray]| {
        s.windows(2)
            .filter(|w| (w[1].angle - w[0].angle - 0.1 / 6.0).abs() < 1e-12)
            .count()
    };
    assert_eq!((s2.len(), steps(s2)), (12, 10), "{s2:?}");
    assert_eq!((s3.len(), steps(s3)), (12, 10), "{s3:?}");
}

#[test]
fn enabling_a_locked_scanner_after_turning_starts_the_next_fan_at_the_lock() {
    let s = scenario(&[]);
    let bodies = [body(1, 0.0, 0.0, 0.0)];
    let arena = Arena::new(&s);
    let mut rig = Rig::new(&s, 1);
    let mut frames = [SensorFrame::EMPTY; 1];
    broadcast(&mut rig, &bodies, Some((0, ScannerDrive::Angle(1.0))));
    rig.sense(1, &arena, &bodies, &mut frames);
    broadcast(&mut rig, &bodies, Some((0, ScannerDrive::Turning(3.0))));
    rig.sense(2, &arena, &bodies, &mut frames);
    let short = frames[0].distance_scanner.short();
    assert_eq!(short.len(), 12);
    // ARGoS's fan starts where the sensor last read: the locked angle.
    assert!(short.iter().any(|r| r.angle == 1.0), "{short:?}");
}

#[test]
fn ground_in_frames() {
    let s = Scenario::default_landmarks();
    let f = sense(
        &s,
        &[
            body(1, 0.0, 0.0, 0.0),
            body(2, 0.0, -3.0, 0.0),
            body(3, -3.5, -4.5, 10.0),
        ],
        1,
    );
    assert_eq!(f[0].motor_ground.values, [1.0; 4]);
    assert_eq!(f[1].motor_ground.values, [0.898039275524663; 4]);
    assert_eq!(f[2].motor_ground.values, [0.0; 4]);
}

#[test]
fn rab_range_occlusion_order_and_bearing() {
    let s = scenario(&[]);
    // In range (strictly), beyond, exactly at range.
    let f = sense(&s, &[body(1, 0.0, 0.0, 0.0), body(2, 1.49, 0.0, 90.0)], 2);
    assert_eq!(f[0].range_and_bearing.messages().len(), 1);
    assert!((f[0].range_and_bearing.messages()[0].range_cm - 149.0).abs() < 1e-9);
    assert_eq!(f[0].range_and_bearing.messages()[0].data[0], 2);
    assert_eq!(f[1].range_and_bearing.messages()[0].data[0], 1);
    // fb1 is behind-left of fb2 (heading +y): bearing +pi/2.
    assert!((f[1].range_and_bearing.messages()[0].bearing - PI / 2.0).abs() < 1e-12);
    assert!(f[0].range_and_bearing.messages()[0].bearing.abs() < 1e-15);
    let f = sense(&s, &[body(1, -0.75, 0.0, 0.0), body(2, 0.75, 0.0, 0.0)], 2);
    assert!(
        f[0].range_and_bearing.messages().is_empty()
            && f[1].range_and_bearing.messages().is_empty()
    );
    let f = sense(&s, &[body(1, 0.0, 0.0, 0.0), body(2, 1.51, 0.0, 0.0)], 2);
    assert!(f[0].range_and_bearing.messages().is_empty());
    // Bearing sign: a sender to the receiver's right is negative.
    let f = sense(&s, &[body(1, 0.0, 0.0, 90.0), body(2, 1.0, 0.0, 0.0)], 2);
    assert!((f[0].range_and_bearing.messages()[0].bearing + PI / 2.0).abs() < 1e-12);
    assert_eq!(f[1].range_and_bearing.messages()[0].bearing, PI);
    // A third robot in between occludes; the middle one hears both, in sender order.
    let line = [
        body(1, -0.5, 0.0, 0.0),
        body(2, 0.0, 0.0, 0.0),
        body(3, 0.5, 0.0, 0.0),
    ];
    let f = sense(&s, &line, 2);
    assert_eq!(
        f[0].range_and_bearing
            .messages()
            .iter()
            .map(|r| r.data[0])
            .collect::<Vec<_>>(),
        vec![2]
    );
    assert_eq!(
        f[1].range_and_bearing
            .messages()
            .iter()
            .map(|r| r.data[0])
            .collect::<Vec<_>>(),
        vec![1, 3]
    );
    assert_eq!(
        f[2].range_and_bearing
            .messages()
            .iter()
            .map(|r| r.data[0])
            .collect::<Vec<_>>(),
        vec![2]
    );
    // A tall box in between occludes; a low one does not.
    for (h, heard) in [(0.5, false), (0.05, true)] {
        let s = scenario(&[wall("b", [0.0, 0.0], [0.2, 0.2], h)]);
        let f = sense(&s, &[body(1, -0.6, 0.0, 0.0), body(2, 0.6, 0.0, 0.0)], 2);
        assert_eq!(
            !f[0].range_and_bearing.messages().is_empty(),
            heard,
            "box {h} m tall"
        );
        assert_eq!(!f[1].range_and_bearing.messages().is_empty(), heard);
    }
}

#[test]
fn failed_robots_block_but_stay_silent_and_removed_ones_vanish() {
    let s = scenario(&[]);
    let mut line = vec![
        body(1, -0.5, 0.0, 0.0),
        body(2, 0.0, 0.0, 0.0),
        body(3, 0.5, 0.0, 0.0),
    ];
    line[1].liveness = Liveness::FailedInert;
    let f = sense(&s, &line, 2);
    assert!(
        f[0].range_and_bearing.messages().is_empty(),
        "the inert body still occludes"
    );
    assert!(f[2].range_and_bearing.messages().is_empty());
    assert_eq!(f[1].tick, 0, "a failed robot gets no frame");
    line[1].liveness = Liveness::Removed;
    let f = sense(&s, &line, 2);
    assert_eq!(f[0].range_and_bearing.messages().len(), 1);
    assert_eq!(f[0].range_and_bearing.messages()[0].data[0], 3);
    // An inert body is still seen by the scanner.
    let mut pair = vec![body(1, 0.0, 0.0, 0.0), body(2, 0.3, 0.0, 0.0)];
    pair[1].liveness = Liveness::FailedInert;
    let f = sense(&s, &pair, 1);
    let want = (0.3 - 2.0 * R) * 100.0;
    assert!((f[0].distance_scanner.short()[0].distance_cm - want).abs() < 1e-9);
}

#[test]
fn crowd_matches_brute_force() {
    // Many robots: the grid, culling and index give what testing everything would.
    let s = Scenario::default_landmarks();
    let mut bodies = Vec::new();
    let mut k = 0;
    for i in 0..9 {
        for j in 0..6 {
            k += 1;
            let x = -1.8 + i as f64 * 0.43 + ((k * 7) % 5) as f64 * 0.01;
            let y = -4.7 + j as f64 * 0.6 + ((k * 3) % 7) as f64 * 0.01;
            bodies.push(body(k, x, y, (k * 37 % 360) as f64));
        }
    }
    let arena = Arena::new(&s);
    let mut rig = Rig::new(&s, bodies.len());
    broadcast(&mut rig, &bodies, None);
    let mut frames = vec![SensorFrame::EMPTY; bodies.len()];
    let shape = crate::sim::arena::robot_shape(&s);
    let index = arena.box_index(2.0);
    let hearing = super::range_and_bearing::hearing(&s, &arena).unwrap();
    let rab_range = s.devices.range_and_bearing.as_ref().unwrap().range;
    let short_range = s.devices.distance_scanner.as_ref().unwrap().short_range;
    for tick in [1, 2, 30, 31] {
        rig.sense(tick, &arena, &bodies, &mut frames);
        for (i, f) in frames.iter().enumerate() {
            let heard: Vec<u8> = f
                .range_and_bearing
                .messages()
                .iter()
                .map(|r| r.data[0])
                .collect();
            let mut want = Vec::new();
            for (j, o) in bodies.iter().enumerate() {
                let d = ((o.pose.x - bodies[i].pose.x).powi(2)
                    + (o.pose.y - bodies[i].pose.y).powi(2))
                .sqrt();
                if j != i
                    && d < rab_range
                    && crate::sim::hearing::Hears::hears(&hearing.view(&bodies), i, j)
                {
                    want.push(o.id as u8);
                }
            }
            assert_eq!(heard, want, "robot {}", i + 1);
            // Scanner short ray 0 against a brute-force cast.
            let turret = rig.models().distance_scanner.as_ref().unwrap().turret();
            let slots = turret.short.as_slice();
            let (pos, _) = slots
                .iter()
                .enumerate()
                .find(|(_, sl)| sl.source == 0)
                .expect("ray 0 is listed");
            let yaw = bodies[i].pose.yaw;
            let last = slots[pos].angle;
            let dir = direction(&heading(yaw + last));
            let origin = bodies[i].pose.centre() + dir * R;
            let mut best: Option<f64> = None;
            let mut consider = |d: Option<f64>| {
                if let Some(d) = d {
                    best = Some(best.map_or(d, |b: f64| b.min(d)));
                }
            };
            for (j, o) in bodies.iter().enumerate() {
                if j != i {
                    let oc = o.pose.centre();
                    let g = shape.gripper_centre(&oc, &heading(o.pose.yaw));
                    consider(shape.ray_entry(&origin, &dir, short_range, &oc, &g));
                }
            }
            for g in &index.geoms {
                consider(g.ray_entry(&origin, &dir, short_range));
            }
            let want = distance_scanner::reading(best, 0.0);
            assert!(
                (f.distance_scanner.short[pos].distance_cm - want).abs() < 1e-9,
                "robot {}",
                i + 1
            );
        }
    }
}

/// What [`replay_through_the_rig`] found.
struct Replayed {
    /// Cases in the files.
    cases: usize,
    /// The cases that failed, with their mismatches or the reason a case not in `refusable`
    /// was refused, or why a case ARGoS stopped on did not do what the world must.
    failures: Vec<String>,
    /// The refused cases.
    refused: Vec<String>,
    /// The cases ARGoS itself stopped on where the world did what it must: refuse the case
    /// too, or read on as its readings say.
    argos_stops: Vec<String>,
}

/// The golden `files` through the rig, each robot's settings those of the cases' controller.
fn replay_through_the_rig(files: &[&str], refusable: &[&str]) -> Replayed {
    replay_standing_cases(files, refusable, &[])
}

/// The same, leaving out the cases in `moving` (counted in `cases`), whose readings follow
/// bodies the motion model moves, which the rig alone does not: `launch conformance` replays
/// them through the world (the end-to-end conformance tests).
fn replay_standing_cases(files: &[&str], refusable: &[&str], moving: &[&str]) -> Replayed {
    let dir = crate::sim::conformance::shipped_dir();
    let tol = Tolerances::default();
    let base = Scenario::default_landmarks();
    let mut failures = Vec::new();
    let mut refused = Vec::new();
    let mut argos_stops = Vec::new();
    let mut cases = 0;
    for &name in files {
        let path = dir.join(name);
        let text = std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        let entries = crate::sim::golden_arena::read(&text, &path.display().to_string(), &base)
            .expect("parses");
        for entry in &entries {
            cases += 1;
            if moving.contains(&entry.name.as_str()) {
                continue;
            }
            let stop = entry.argos_stopped.as_ref().map(|s| s.then);
            let (file, case, base) = match (&entry.case, stop) {
                (Err(_), Some(Stop::Refuses)) => {
                    argos_stops.push(entry.name.clone());
                    continue;
                }
                (Ok(_), Some(Stop::Refuses)) => {
                    failures.push(format!(
                        "{}: ARGoS refused it at start-up, the world accepts it",
                        entry.name
                    ));
                    continue;
                }
                (Ok(r), _) => (&r.file, &r.case, &r.base),
                (Err(why), _) => {
                    if !refusable.contains(&entry.name.as_str()) {
                        failures.push(format!("{}: refused: {why}", entry.name));
                    }
                    refused.push(entry.name.clone());
                    continue;
                }
            };
            let s = case.scenario(file, base).expect("placeable");
            let arena = Arena::new(&s);
            let mut rig = Rig::new(&s, case.robots.len());
            let bodies: Vec<Body> = case
                .poses()
                .into_iter()
                .enumerate()
                .map(|(i, pose)| Body {
                    id: i as u32 + 1,
                    pose,
                    liveness: Liveness::Alive,
                    failed_at: None,
                })
                .collect();
            let mut frames = vec![SensorFrame::EMPTY; bodies.len()];
            let mut report = CaseReport::new(&case.name);
            let mut next = case.readings.iter().peekable();
            for tick in 1..=case.last_tick() {
                let mut issues = CommandIssues::default();
                for (k, b) in bodies.iter().enumerate() {
                    let mut cmd = Command::idle(b.id);
                    case.command(k, tick, &mut cmd);
                    case.devices.scripted(case.robots[k].number, tick, &mut cmd);
                    rig.models_mut().apply(k, &cmd, &mut issues);
                }
                rig.sense(tick, &arena, &bodies, &mut frames);
                if let Some(r) = next.next_if(|r| r.tick == tick) {
                    for (k, want) in r.robots.iter().enumerate() {
                        if let Some(want) = want {
                            report.compare(
                                tick,
                                &case.robots[k].id,
                                want,
                                &frames[k],
                                bodies[k].pose,
                                &s.devices,
                                &tol,
                            );
                        }
                    }
                }
            }
            if !report.passed() {
                failures.push(format!("{}: {:#?}", case.name, report.mismatches));
            } else if stop.is_some() {
                argos_stops.push(entry.name.clone());
            }
        }
    }
    Replayed {
        cases,
        failures,
        refused,
        argos_stops,
    }
}

/// ARGoS's golden cases of every device that has some (`GoldenPart::FILES`): every one
/// passes.
#[test]
fn golden_readings_through_the_rig() {
    let r = replay_through_the_rig(&super::GoldenFrames::files(), &[]);
    assert_eq!(r.cases, 37);
    assert!(r.failures.is_empty(), "{}", r.failures.join("\n"));
    assert!(r.refused.is_empty(), "{:?}", r.refused);
    assert!(r.argos_stops.is_empty(), "{:?}", r.argos_stops);
}

/// `light.json`: every case matches ARGoS's readings, cylinders and ARGoS's generic light
/// sensor included; where ARGoS itself stopped (`implementation="default"` of
/// `footbot_light`, which it does not have), the world refuses the case too.
#[test]
fn light_golden_readings_through_the_rig() {
    let r = replay_through_the_rig(&["light.json"], &[]);
    assert_eq!(r.cases, 19);
    assert!(r.failures.is_empty(), "{}", r.failures.join("\n"));
    assert!(r.refused.is_empty(), "{:?}", r.refused);
    assert_eq!(r.argos_stops, ["light_footbot_default_implementation"]);
}

/// `cylinders.json` and `boxes.json`: static cylinders and boxes of any height, seen by the
/// proximity sensors, the distance scanner and range and bearing exactly as ARGoS sees them.
/// Nothing is refused; the case whose robots push movable bodies moves them, which the rig
/// alone does not (`launch conformance` replays it through the world).
#[test]
fn cylinder_and_box_golden_readings_through_the_rig() {
    const REFUSED: &[&str] = &[];
    let r = replay_standing_cases(
        &["cylinders.json", "boxes.json"],
        REFUSED,
        &["cyl_movable_pushed"],
    );
    assert_eq!(r.cases, 9);
    assert!(r.failures.is_empty(), "{}", r.failures.join("\n"));
    assert_eq!(r.refused, REFUSED);
}

/// `ground_image.json`: the motor and base ground sensors over floors from images read what
/// ARGoS's read, every case; where ARGoS itself stopped, the world does what it must instead:
/// a sensor on or beyond the image's +x / +y edge, or over a pixel beyond its low edges, reads
/// the image's pixel nearest it, and an arena without a floor is refused.
/// `ground_pattern_driving` moves its robots, which the rig alone does not (`launch
/// conformance` replays it through the world, where the first tick's motion differs from
/// ARGoS's: the end-to-end conformance tests).
#[test]
fn ground_image_golden_readings_through_the_rig() {
    let r = replay_through_the_rig(&["ground_image.json"], &[]);
    assert_eq!(r.cases, 17);
    let failures: Vec<&String> = r
        .failures
        .iter()
        .filter(|f| !f.starts_with("ground_pattern_driving: "))
        .collect();
    assert!(failures.is_empty(), "{failures:#?}");
    assert!(r.refused.is_empty(), "{:?}", r.refused);
    assert_eq!(
        r.argos_stops,
        [
            "ground_pattern_at_plus_edge",
            "ground_pattern_beyond_plus_edge",
            "ground_pattern_far_beyond_minus_edge",
            "ground_grey_palette_offcentre_beyond_image",
            "ground_no_floor",
        ]
    );
}

/// `noise.json`: every noise case agrees with ARGoS's statistics (its noise-free numbers
/// exactly).
#[test]
fn noise_golden_statistics_through_the_world() {
    let dir = crate::sim::conformance::shipped_dir();
    let path = dir.join("noise.json");
    let text = std::fs::read_to_string(&path).expect("noise.json");
    // Named by its path: `noise_ground`'s floor image is found from the file's folder.
    let entries = crate::sim::golden_arena::read(
        &text,
        &path.display().to_string(),
        &Scenario::default_landmarks(),
    )
    .expect("parses");
    assert_eq!(entries.len(), 12);
    let mut refused = Vec::new();
    let mut failures = Vec::new();
    for e in &entries {
        let r = match &e.case {
            Ok(r) => r,
            Err(why) => {
                refused.push(format!("{}: {why}", e.name));
                continue;
            }
        };
        let noise = r.case.noise.as_ref().expect("a noise case");
        let s = r.case.scenario(&r.file, &r.base).expect("placeable");
        let mut report = CaseReport::new(&r.case.name);
        crate::sim::noise_check::replay(
            &r.file,
            &r.case,
            noise,
            &s,
            &Tolerances::default(),
            &mut report,
        );
        assert!(
            !report.noise.is_empty() || r.case.name == "noise_scanner",
            "{}",
            r.case.name
        );
        if !report.passed() {
            failures.push(format!(
                "{}: {:#?} {:?}",
                r.case.name, report.mismatches, report.error
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(refused.is_empty(), "{refused:#?}");
}

/// `camera.json`: every case matches ARGoS's blobs (colours, distances, angles and order)
/// but `cam_moving`, whose poses come from dynamics2d's motion (a robot covers 0.889 of its
/// speed in ARGoS's first tick, as in `wheels.json`), so that its blobs are seen from
/// elsewhere. A cylinder hides LEDs as boxes do (`cam_occlusion`), a robot's own aperture
/// widens its own square alone (`cam_aperture_80`), and a grid of four layers hides a light
/// in a layer above the camera's (`cam_lights_grid_z`).
#[test]
fn camera_golden_readings_through_the_rig() {
    let r = replay_through_the_rig(&["camera.json"], &[]);
    assert_eq!(r.cases, 13);
    assert_eq!(r.failures.len(), 1, "{}", r.failures.join("\n"));
    assert!(
        r.failures[0].starts_with("cam_moving: "),
        "{}",
        r.failures[0]
    );
    assert!(r.refused.is_empty(), "{:?}", r.refused);
}

/// `rab_timing.json`: every case matches ARGoS's messages but `rab_moving`, whose robots the
/// rig alone does not move: data set in `init()` heard at tick 1, a message as far as its
/// sender's own range (`rab_range_per_sender`), and robots of different data sizes deaf to
/// each other, the others' messages of their own size (`rab_data_size_mismatch`).
#[test]
fn rab_timing_golden_readings_through_the_rig() {
    let r = replay_through_the_rig(&["rab_timing.json"], &[]);
    assert_eq!(r.cases, 5);
    assert_eq!(r.failures.len(), 1, "{}", r.failures.join("\n"));
    assert!(
        r.failures[0].starts_with("rab_moving: "),
        "{}",
        r.failures[0]
    );
    assert!(r.refused.is_empty(), "{:?}", r.refused);
}

/// The speed of the sensing the camera adds: 50 robots in the study's nest with `[proximity]`,
/// `[light]` (two lights, in the LED medium), `[leds]` and `[camera]` (every camera enabled;
/// every robot lit red, then none), turning on the spot, in process. Prints ticks per second
/// of the world's step alone (no controller): `cargo test --release -p world --lib
/// camera_speed -- --ignored --nocapture`.
#[test]
#[ignore = "a measurement, not a check"]
fn camera_speed() {
    use crate::sim::scenario::LightSpec;
    use protocol::colour::Rgb;
    let mut s = Scenario::default_landmarks();
    s.devices.distance_scanner = None;
    s.devices.motor_ground = None;
    s.devices.range_and_bearing = None;
    s.devices.light = Some(Default::default());
    s.devices.leds = Some(Default::default());
    s.devices.camera = Some(Default::default());
    for (id, x) in [("lamp1", -1.0), ("lamp2", 1.0)] {
        s.arena.lights.push(LightSpec {
            id: id.into(),
            position: [x, -3.0, 0.4],
            colour: Rgb(255, 255, 0),
            intensity: 3.0,
            medium: Some("leds".into()),
        });
    }
    let beacon = {
        let mut l = protocol::devices::leds::Setting::all(Rgb::BLACK);
        l.colours[protocol::devices::leds::RING] = Rgb(255, 0, 0);
        l
    };
    let cases = [
        (
            "every LED lit",
            protocol::devices::leds::Setting::all(Rgb(255, 0, 0)),
        ),
        ("the beacon lit", beacon),
        (
            "LEDs off",
            protocol::devices::leds::Setting::all(Rgb::BLACK),
        ),
    ];
    for threads in [1, 2] {
        for (what, leds) in cases {
            let mut w = crate::sim::World::new(&s, 1).expect("placed");
            w.set_threads(threads).expect("threads");
            let n = w.bodies().len();
            assert_eq!(n, 50);
            let mut frames = vec![SensorFrame::default(); n];
            // 5,000 ticks; fewer for a run under a profiler or an instruction counter.
            let ticks = std::env::var("CAMERA_SPEED_TICKS")
                .ok()
                .and_then(|t| t.parse().ok())
                .unwrap_or(5000);
            let mut blobs = 0u64;
            let start = std::time::Instant::now();
            for t in 0..ticks {
                let commands: Vec<Command> = (0..n)
                    .map(|i| {
                        let mut c = Command::idle(i as u32 + 1);
                        c.tick = t;
                        c.wheels = protocol::devices::wheels::Setting::new(2.0, -2.0);
                        c.leds = leds;
                        c.camera = protocol::devices::camera::Setting::new(true);
                        c
                    })
                    .collect();
                w.step(&commands, &mut frames).expect("steps");
                blobs += frames.iter().map(|f| u64::from(f.camera.len)).sum::<u64>();
            }
            let secs = start.elapsed().as_secs_f64();
            println!(
                "50 robots, proximity + light + LEDs ({what}) + camera, {threads} sensing thread(s): {:.0} ticks/s ({:.1} blobs per robot and tick)",
                ticks as f64 / secs,
                blobs as f64 / (ticks as f64 * n as f64)
            );
        }
    }
}

/// `s` with its robots in groups of `counts`, each group's devices' own keys `devices[k]` (a
/// TOML table's text, `rab = { range = 0.5 }`), all placed at the origin (the tests hand the
/// rig its bodies).
fn grouped(mut s: Scenario, groups: &[(u32, &str)]) -> Scenario {
    use crate::sim::scenario::{Draw, RobotGroup};
    s.robots.groups = groups
        .iter()
        .map(|&(count, devices)| RobotGroup {
            count,
            first_number: 0,
            position: Draw::Constant { values: [0.0, 0.0] },
            orientation: Draw::Constant { values: 0.0 },
            max_trials: 0,
            lua: None,
            devices: toml::from_str(devices).expect("a TOML table"),
        })
        .collect();
    s.robots.count = groups.iter().map(|g| g.0).sum();
    s
}

/// The senders' numbers robot index `i` heard.
fn heard(f: &[SensorFrame], i: usize) -> Vec<u8> {
    f[i].range_and_bearing
        .messages()
        .iter()
        .map(|m| m.data[0])
        .collect()
}

/// `rab_range_per_sender`: a message travels as far as its sender's range, so of two robots
/// 1 m apart of ranges 0.5 and 3 m the first hears the second and not the reverse, and they
/// do not hear each other (the chain graph's relation) nor does the first reach it.
#[test]
fn a_message_travels_as_far_as_its_sender_s_range() {
    use crate::sim::hearing::Hears;
    let s = grouped(
        scenario(&[]),
        &[(1, "rab = { range = 0.5 }"), (1, "rab = { range = 3.0 }")],
    );
    s.validate().unwrap();
    let bodies = [body(1, -0.5, 0.0, 0.0), body(2, 0.5, 0.0, 0.0)];
    let arena = Arena::new(&s);
    let mut rig = Rig::new(&s, 2);
    let mut frames = vec![SensorFrame::EMPTY; 2];
    broadcast(&mut rig, &bodies, None);
    rig.sense(2, &arena, &bodies, &mut frames);
    assert_eq!(heard(&frames, 0), vec![2]);
    assert!(heard(&frames, 1).is_empty());
    assert_eq!(frames[0].range_and_bearing.messages()[0].range_cm, 100.0);
    assert!(!rig.hears(0, 1) && !rig.hears(1, 0));
    // Points between them: (0.1, 0) lies 0.6 m from the first, beyond its 0.5 m, (-0.1, 0)
    // 0.4 m; (-0.2, 0) lies 0.7 m from the second.
    let (near_second, near_first) = (Point::new(0.1, 0.0), Point::new(-0.2, 0.0));
    assert!(!rig.reaches(0, &near_second) && rig.reaches(0, &Point::new(-0.1, 0.0)));
    assert!(rig.reaches(1, &near_first));
    // The hearing computed from the bodies alone agrees.
    let hearing = super::range_and_bearing::hearing(&s, &arena).unwrap();
    let view = hearing.view(&bodies);
    assert!(!view.hears(0, 1));
    assert!(!view.reaches(0, &near_second) && view.reaches(0, &Point::new(-0.1, 0.0)));
    assert!(view.reaches(1, &near_first));
    // Both at 3 m: they hear each other, as robots of one range always did.
    let s = grouped(
        scenario(&[]),
        &[(1, "rab = { range = 3.0 }"), (1, "rab = { range = 3.0 }")],
    );
    let f = sense(&s, &bodies, 2);
    assert_eq!((heard(&f, 0), heard(&f, 1)), (vec![2], vec![1]));
}

/// `rab_data_size_mismatch`: robots of different data sizes do not hear each other at all,
/// and a message carries its sender's data size of bytes, the rest zero.
#[test]
fn robots_of_different_data_sizes_are_deaf_to_each_other() {
    use crate::sim::hearing::Hears;
    let s = grouped(
        scenario(&[]),
        &[
            (1, "rab = { data_size = 4 }"),
            (1, ""),
            (1, "rab = { data_size = 4 }"),
        ],
    );
    s.validate().unwrap();
    assert_eq!(
        s.rigs()
            .iter()
            .map(|r| r.range_and_bearing.get().map(|c| c.data_size()))
            .collect::<Vec<_>>(),
        vec![Some(4), Some(10), Some(4)]
    );
    let bodies = [
        body(1, -0.5, 0.0, 0.0),
        body(2, 0.0, 0.5, 0.0),
        body(3, 0.5, 0.0, 0.0),
    ];
    let arena = Arena::new(&s);
    let mut rig = Rig::new(&s, 3);
    let mut issues = CommandIssues::default();
    for (i, b) in bodies.iter().enumerate() {
        let mut c = Command::idle(b.id);
        c.range_and_bearing.payload = [b.id as u8; 10];
        rig.models_mut().apply(i, &c, &mut issues);
    }
    let mut frames = vec![SensorFrame::EMPTY; 3];
    rig.sense(2, &arena, &bodies, &mut frames);
    let data = |i: usize| {
        frames[i]
            .range_and_bearing
            .messages()
            .iter()
            .map(|m| m.data)
            .collect::<Vec<_>>()
    };
    assert_eq!(data(0), vec![[3, 3, 3, 3, 0, 0, 0, 0, 0, 0]]);
    assert_eq!(data(2), vec![[1, 1, 1, 1, 0, 0, 0, 0, 0, 0]]);
    assert!(data(1).is_empty());
    assert!(rig.hears(0, 2) && !rig.hears(0, 1) && !rig.hears(1, 2));
}

/// A group whose own keys say what the scenario's table says senses as robots without
/// groups do, bit for bit.
#[test]
fn own_keys_equal_to_the_table_change_nothing() {
    let bodies = [
        body(1, -0.5, 0.0, 0.0),
        body(2, 0.3, 0.2, 10.0),
        body(3, 0.5, -0.4, 200.0),
    ];
    let plain = scenario(&[]);
    let same = grouped(
        plain.clone(),
        &[(2, "rab = { range = 1.5, data_size = 10 }"), (1, "")],
    );
    assert_eq!(sense(&plain, &bodies, 2), sense(&same, &bodies, 2));
}

/// A camera of its own aperture sees its own, wider, square; the others see theirs
/// (`cam_aperture_80`: 80 degrees reach 1.637 m to either side, 70 degrees 0.793 m).
#[test]
fn a_camera_of_its_own_aperture_sees_its_own_square() {
    use protocol::colour::Rgb;
    use protocol::devices::{camera, leds};
    let mut s = scenario(&[]);
    s.devices.leds = Some(Default::default());
    s.devices.camera = Some(Default::default());
    let s = grouped(s, &[(1, "camera = { aperture_deg = 80.0 }"), (2, "")]);
    s.validate().unwrap();
    let bodies = [
        body(1, 0.0, 0.0, 0.0),
        body(2, 1.6, 0.0, 0.0),
        body(3, -1.0, 2.0, 0.0),
    ];
    let arena = Arena::new(&s);
    let mut rig = Rig::new(&s, 3);
    let mut issues = CommandIssues::default();
    for (i, b) in bodies.iter().enumerate() {
        let mut c = Command::idle(b.id);
        c.camera = camera::Setting::new(true);
        c.leds = leds::Setting::all(Rgb(0, 255, 255));
        rig.models_mut().apply(i, &c, &mut issues);
    }
    let mut frames = vec![SensorFrame::EMPTY; 3];
    rig.sense(1, &arena, &bodies, &mut frames);
    let beacons = |i: usize| {
        frames[i]
            .camera
            .blobs()
            .iter()
            .filter(|b| b.distance_cm > 100.0)
            .count()
    };
    // Robot 1 sees robot 2's LEDs 1.6 m away; robot 2, of the table's 70 degrees, not its.
    assert!(beacons(0) > 0);
    assert_eq!(frames[1].camera.blobs().len(), 0);
    assert_eq!(beacons(2), 0);
}

/// A scene for [`the_camera_s_culls_change_no_blob`]: the robots' shape, the robots (x, y,
/// yaw in degrees), each one's LEDs lit or not, boxes (x, y, half sizes, yaw, height), lights
/// (x, y, z) and a robot placed to graze the ray from robot 1's camera to an LED of robot 2:
/// (the LED, the share of the way, which side, how far off the body's edge, how far off its
/// top).
type CameraScene = (
    (f64, f64, bool),
    Vec<(f64, f64, f64)>,
    Vec<[bool; protocol::devices::leds::LEDS]>,
    Vec<(f64, f64, f64, f64, f64, f64)>,
    Vec<(f64, f64, f64)>,
    Option<(usize, f64, bool, f64, Option<f64>)>,
);

fn camera_scene() -> impl proptest::strategy::Strategy<Value = CameraScene> {
    use proptest::prelude::*;
    let off = prop_oneof![
        Just(0.0),
        Just(1e-12),
        Just(-1e-12),
        Just(1e-9),
        Just(-1e-9),
        Just(1e-6),
        Just(-1e-6),
        -0.02f64..0.02
    ];
    (
        (0.04f64..0.1, 0.05f64..0.3, any::<bool>()),
        prop::collection::vec((-0.7f64..0.7, -3.7f64..-2.3, 0.0f64..360.0), 3..8),
        prop::collection::vec(prop::array::uniform13(prop::bool::weighted(0.7)), 8),
        prop::collection::vec(
            (
                -0.9f64..0.9,
                -3.9f64..-2.1,
                0.01f64..0.2,
                0.01f64..0.2,
                0.0f64..90.0,
                0.02f64..0.4,
            ),
            0..3,
        ),
        prop::collection::vec((-1.5f64..1.5, -4.5f64..-1.5, 0.0f64..0.7), 0..3),
        prop::option::of((
            0usize..13,
            0.1f64..1.0,
            any::<bool>(),
            off.clone(),
            prop::option::of(off),
        )),
    )
}

proptest::proptest! {
    /// The camera's culls (its own robot apart, the robots the ray passes over, the beacon
    /// over every top, the line and reach of each ray, the runs of a cell) give the blobs the
    /// exact tests give with no cull at all, bit for bit, for robots of any shape, lit LEDs,
    /// low and tall boxes and lights anywhere, and a robot grazing a ray at its edge and its
    /// top.
    #[test]
    fn the_camera_s_culls_change_no_blob(scene in camera_scene()) {
        use protocol::colour::Rgb;
        use protocol::devices::{camera, leds};
        use crate::sim::scenario::LightSpec;
        let ((radius, height, gripper), mut placed, lit, boxes, lights, graze) = scene;
        let mut s = scenario(&[]);
        s.robots.body_radius = radius;
        s.robots.body_height = height;
        s.robots.gripper_radius = if gripper { 0.01 } else { 0.0 };
        s.devices.leds = Some(Default::default());
        s.devices.camera = Some(Default::default());
        for (k, &(x, y, hx, hy, yaw, h)) in boxes.iter().enumerate() {
            s.arena.boxes.push(BoxSpec {
                name: format!("b{k}"),
                centre: [x, y],
                size: [2.0 * hx, 2.0 * hy],
                yaw_deg: yaw,
                height: h, movable: false, mass: None,
            });
        }
        for (k, &(x, y, z)) in lights.iter().enumerate() {
            s.arena.lights.push(LightSpec {
                id: format!("l{k}"),
                position: [x, y, z],
                colour: Rgb(255, 255, 0),
                intensity: 1.0,
                medium: Some("leds".into()),
            });
        }
        if let Some((k, share, left, edge, top)) = graze {
            // Robot 3 beside the segment from robot 1's camera to robot 2's LED `k`, its edge
            // (body or gripper side) `edge` off the segment's line, and the robots' top
            // `top` off the ray's height at the far edge.
            let (c, t) = (placed[0], placed[1]);
            let (sin, cos) = t.2.to_radians().sin_cos();
            let o = super::camera::led_offset(k);
            let p = [t.0 + o[0] * cos - o[1] * sin, t.1 + o[0] * sin + o[1] * cos];
            let a = [p[0] - c.0, p[1] - c.1];
            let len = a[0].hypot(a[1]).max(1e-9);
            let normal = [-a[1] / len, a[0] / len];
            let side = if left { 1.0 } else { -1.0 };
            let reach = radius + edge;
            placed[2] = (
                c.0 + a[0] * share + normal[0] * side * reach,
                c.1 + a[1] * share + normal[1] * side * reach,
                placed[2].2,
            );
            if let Some(top) = top {
                let e = super::camera::ELEVATION;
                let far = share * len + radius;
                let z = e - far / len * (e - o[2]);
                s.robots.body_height = (z + top).max(0.01);
            }
        }
        let bodies = numbered(&placed);
        let n = bodies.len();
        let arena = Arena::new(&s);
        let mut rig = Rig::new(&s, n);
        let mut issues = CommandIssues::default();
        let mut settings = Vec::new();
        for (i, b) in bodies.iter().enumerate() {
            let mut c = Command::idle(b.id);
            c.camera = camera::Setting::new(true);
            let mut l = leds::Setting::all(Rgb::BLACK);
            for (k, on) in lit[i].iter().enumerate() {
                if *on {
                    l.colours[k] = Rgb(255, (k * 19) as u8, i as u8);
                }
            }
            c.leds = l;
            settings.push(l);
            rig.models_mut().apply(i, &c, &mut issues);
        }
        let mut frames = vec![SensorFrame::EMPTY; n];
        rig.sense(1, &arena, &bodies, &mut frames);
        let shape = crate::sim::arena::robot_shape(&s);
        let solids: Vec<super::Solid> = bodies
            .iter()
            .map(|b| {
                let centre = b.pose.centre();
                let h = heading(b.pose.yaw);
                super::Solid {
                    centre,
                    heading: h,
                    gripper: shape.gripper_centre(&centre, &h),
                    yaw: b.pose.yaw,
                    alive: true,
                    solid: true,
                }
            })
            .collect();
        let geoms = arena.box_index(1.0).geoms;
        let model = rig.models().camera.as_ref().expect("a camera");
        let bits = |b: &[protocol::devices::camera::Blob]| {
            b.iter()
                .map(|b| (b.distance_cm.to_bits(), b.angle.to_bits(), b.colour))
                .collect::<Vec<_>>()
        };
        for (i, frame) in frames.iter().enumerate() {
            let want = super::camera::uncull_blobs(model, i, &solids, &settings, &geoms);
            proptest::prop_assert_eq!(
                bits(frame.camera.blobs()),
                bits(&want),
                "robot {}",
                i + 1
            );
        }
    }
}

proptest::proptest! {
    /// The light sensor's readings do not depend on the other devices declared: with a camera
    /// beside it, the robots it tests for occlusion are the gathered ones within the reach of
    /// the ray below their top ([`super::light`]'s `robots_reach`); with the light alone
    /// (nothing gathers) it tests every robot. Bit for bit, for robots of any height, lights
    /// low and high, near and far, and robots packed around the rays.
    #[test]
    fn the_light_sensor_s_cull_changes_no_reading(
        (radius, height) in (0.04f64..0.1, 0.02f64..0.5),
        placed in proptest::collection::vec((-0.8f64..0.8, -3.8f64..-2.2, 0.0f64..360.0), 2..14),
        lights in proptest::collection::vec(
            (-2.0f64..2.0, -5.0f64..0.0, proptest::prop_oneof![0.0f64..0.6, 0.02f64..0.2]),
            1..3,
        ),
    ) {
        use crate::sim::scenario::LightSpec;
        let mut alone = scenario(&[]);
        alone.robots.body_radius = radius;
        alone.robots.body_height = height;
        alone.devices.distance_scanner = None;
        alone.devices.range_and_bearing = None;
        alone.devices.light = Some(Default::default());
        for (k, &(x, y, z)) in lights.iter().enumerate() {
            alone.arena.lights.push(LightSpec {
                id: format!("l{k}"),
                position: [x, y, z],
                colour: protocol::colour::Rgb(255, 255, 0),
                intensity: 1.0,
                medium: Some("leds".into()),
            });
        }
        let mut beside = alone.clone();
        beside.devices.leds = Some(Default::default());
        beside.devices.camera = Some(Default::default());
        let bodies = numbered(&placed);
        let n = bodies.len();
        let read = |s: &Scenario| {
            let arena = Arena::new(s);
            let mut rig = Rig::new(s, n);
            let mut frames = vec![SensorFrame::EMPTY; n];
            rig.sense(1, &arena, &bodies, &mut frames);
            frames
                .iter()
                .map(|f| f.light.sensors.map(|s| s.value.to_bits()))
                .collect::<Vec<_>>()
        };
        proptest::prop_assert_eq!(read(&beside), read(&alone));
    }
}
