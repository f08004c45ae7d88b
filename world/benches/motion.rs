//! Cost of one tick of motion and of the metrics, for the study's 50 robots and for a
//! crowd, so that a regression in the contact model or the chain graph shows up as a number.
//!
//! `cargo bench -p world --bench motion`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use protocol::{SensorFrame, state_code};
use world::devices::Rig;
use world::experiment::chain::MetricsTracker;
use world::sim::arena::Arena;
use world::sim::body::{Body, Liveness};
use world::sim::motion::Mover;
use world::sim::placement::place;
use world::sim::scenario::Scenario;

fn bodies(s: &Scenario, arena: &Arena) -> Vec<Body> {
    place(s, arena, 1)
        .expect("the bench scenario has room")
        .into_iter()
        .enumerate()
        .map(|(i, pose)| Body {
            id: i as u32 + 1,
            pose,
            liveness: Liveness::Alive,
            failed_at: None,
        })
        .collect()
}

/// Wheel speeds that mix straight runs, arcs and turns on the spot, so that some robots
/// are always pressed against walls or each other (the expensive, bisected case).
fn wheels(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| match i % 4 {
            0 => (10.0, 10.0),
            1 => (8.0, 12.0),
            2 => (10.0, -10.0),
            _ => (12.0, 9.0),
        })
        .collect()
}

fn motion(c: &mut Criterion) {
    for count in [50u32, 200] {
        let mut s = Scenario::default_landmarks();
        s.robots.count = count;
        let arena = Arena::new(&s);
        let mut b = bodies(&s, &arena);
        let w = wheels(b.len());
        let mut mover = Mover::new(&s);
        // Let the crowd spread and jam first.
        for _ in 0..300 {
            mover.advance(&arena, &mut b, &w);
        }
        c.bench_function(&format!("motion/advance/{count}"), |bench| {
            bench.iter(|| mover.advance(black_box(&arena), black_box(&mut b), black_box(&w)))
        });
    }
}

fn metrics(c: &mut Criterion) {
    let s = Scenario::default_landmarks();
    let arena = Arena::new(&s);
    let mut b = bodies(&s, &arena);
    // Worst case: every robot a chain node and every target held, so the graph is built.
    for (t, body) in s.targets.iter().zip(b.iter_mut()) {
        body.pose.x = t.centre[0];
        body.pose.y = t.centre[1];
    }
    let states = vec![state_code::CHAIN_MEMBER; b.len()];
    let in_chain = vec![true; b.len()];
    let mut tracker = MetricsTracker::new(&s);
    // The tick's hearing, as the world hands it over: the sensors' own.
    let mut rig = Rig::new(&s, b.len());
    let mut frames = vec![SensorFrame::EMPTY; b.len()];
    rig.sense(1, &arena, &b, &mut frames);
    let mut tick = 0;
    c.bench_function("metrics/update/50 all chain", |bench| {
        bench.iter(|| {
            tick += 1;
            tracker.update(tick, black_box(&b), &states, &in_chain, &rig)
        })
    });
    let states = vec![state_code::EXPLORER; b.len()];
    c.bench_function("metrics/update/50 explorers", |bench| {
        bench.iter(|| {
            tick += 1;
            tracker.update(tick, black_box(&b), &states, &in_chain, &rig)
        })
    });
}

criterion_group!(benches, motion, metrics);
criterion_main!(benches);
