//! Cost of one tick of sensing (proximity, ground, scanner, RAB for every robot), and of one
//! whole `World::step`, for the study's 50 robots crowded in the nest (the densest moment of a
//! run, so the slowest) and for 500 robots on an arena ten times larger: ten copies of the
//! landmarks arena side by side, 50 robots in each nest. The budget is 150 us for 50 robots
//! and at most 12 times that for 500.
//!
//! The whole step is also timed with sensing shared by two threads, as the world server runs
//! it (its agents wait while it steps, so both cores are free).
//!
//! `cargo bench -p world --bench tick`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use protocol::{Command, SensorFrame};
use world::World;
use world::devices::Rig;
use world::sim::arena::Arena;
use world::sim::body::{Body, Liveness, Pose};
use world::sim::placement::place;
use world::sim::scenario::Scenario;

/// The study's scenario with the nest's robots, or `tiles` copies of it side by side
/// (5 columns of 8 m, then further rows of 10 m) with 50 robots in each copy's nest.
fn crowd(tiles: usize) -> (Scenario, Vec<Pose>) {
    let base = Scenario::default_landmarks();
    let arena = Arena::new(&base);
    let mut s = base.clone();
    s.arena.boxes.clear();
    s.floor.rects.clear();
    s.targets.clear();
    let mut poses = Vec::new();
    let cols = tiles.min(5);
    let rows = tiles.div_ceil(5);
    for t in 0..tiles {
        let dx = (t % 5) as f64 * 8.0;
        let dy = (t / 5) as f64 * 10.0;
        for b in &base.arena.boxes {
            let mut b = b.clone();
            b.name = format!("{} {t}", b.name);
            b.centre = [b.centre[0] + dx, b.centre[1] + dy];
            s.arena.boxes.push(b);
        }
        for r in &base.floor.rects {
            let mut r = r.clone();
            r.min = [r.min[0] + dx, r.min[1] + dy];
            r.max = [r.max[0] + dx, r.max[1] + dy];
            s.floor.rects.push(r);
        }
        for g in &base.targets {
            let mut g = g.clone();
            g.centre = [g.centre[0] + dx, g.centre[1] + dy];
            s.targets.push(g);
        }
        let placed = place(&base, &arena, 1 + t as u64).expect("the nest has room for 50");
        poses.extend(placed.into_iter().map(|p| Pose {
            x: p.x + dx,
            y: p.y + dy,
            yaw: p.yaw,
        }));
    }
    s.arena.min = base.arena.min;
    s.arena.max = [
        base.arena.min[0] + 8.0 * cols as f64,
        base.arena.min[1] + 10.0 * rows as f64,
    ];
    s.robots.count = poses.len() as u32;
    (s, poses)
}

fn bodies(poses: &[Pose]) -> Vec<Body> {
    poses
        .iter()
        .enumerate()
        .map(|(i, &pose)| Body {
            id: i as u32 + 1,
            pose,
            liveness: Liveness::Alive,
            failed_at: None,
        })
        .collect()
}

fn sensing(c: &mut Criterion) {
    for tiles in [1, 10] {
        let (s, poses) = crowd(tiles);
        let arena = Arena::new(&s);
        let bodies = bodies(&poses);
        let mut rig = Rig::new(&s, bodies.len());
        let mut issues = protocol::CommandIssues::default();
        for (i, b) in bodies.iter().enumerate() {
            let mut cmd = Command::idle(b.id);
            cmd.range_and_bearing.payload[0] = b.id as u8;
            rig.models_mut().apply(i, &cmd, &mut issues);
        }
        let mut frames = vec![SensorFrame::EMPTY; bodies.len()];
        let mut tick = 0;
        c.bench_function(&format!("sense {} robots", bodies.len()), |b| {
            b.iter(|| {
                tick += 1;
                rig.sense(tick, &arena, &bodies, &mut frames);
                black_box(&frames);
            })
        });
    }
}

fn world_step(c: &mut Criterion) {
    for (tiles, threads) in [(1, 1), (1, 2), (10, 1), (10, 2)] {
        let (s, poses) = crowd(tiles);
        let mut world = World::with_poses(&s, &poses);
        world.set_threads(threads).expect("sensing threads");
        let n = world.robot_count();
        let mut frames = vec![SensorFrame::EMPTY; n];
        let mut commands: Vec<Command> = (1..=n as u32).map(Command::idle).collect();
        let name = match threads {
            1 => format!("world step {n} robots"),
            t => format!("world step {n} robots, {t} sensing threads"),
        };
        c.bench_function(&name, |b| {
            b.iter(|| {
                let t = world.tick();
                for (k, cmd) in commands.iter_mut().enumerate() {
                    cmd.tick = t;
                    cmd.range_and_bearing.payload[0] = (k + 1) as u8;
                }
                world
                    .step(&commands, &mut frames)
                    .expect("one command per robot");
                black_box(&frames);
            })
        });
    }
}

criterion_group!(benches, sensing, world_step);
criterion_main!(benches);
