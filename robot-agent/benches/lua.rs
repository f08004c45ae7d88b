//! Cost of the Lua engine: one tick of 50 robots (readings written, `step` run, command read
//! back), one robot's snapshot and one restore, on a crowded frame (24 proximity readings, 12
//! + 12 scanner readings, 20 messages).
//!
//! The script is `tests/data/lua/bench_chain.lua` unless `LUA_BENCH_SCRIPT` names another
//! (with `LUA_BENCH_WORKDIR` for its `dofile`s), for instance the study's controller:
//!
//! `LUA_BENCH_SCRIPT=.../study/Scripts/ImprovedChainController.lua LUA_BENCH_WORKDIR=.../study
//! LUA_BENCH_PREFIX=rescuer cargo bench -p robot-agent --bench lua`

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use protocol::devices::{distance_scanner, range_and_bearing};
use protocol::{Command, SensorFrame};
use robot_agent::lua::{LuaConfig, LuaController};

const ROBOTS: u32 = 50;

fn config(robot: u32) -> LuaConfig {
    let script = std::env::var_os("LUA_BENCH_SCRIPT")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/data/lua/bench_chain.lua")
        });
    let mut cfg = LuaConfig::new(script, robot, 2);
    if let Some(w) = std::env::var_os("LUA_BENCH_WORKDIR") {
        cfg.work_dir = PathBuf::from(w);
    }
    cfg.id_prefix = std::env::var("LUA_BENCH_PREFIX").unwrap_or_else(|_| "fb".to_string());
    cfg.rig = world::Scenario::default_landmarks().rig();
    cfg
}

fn frame(tick: u64, robot: u32) -> SensorFrame {
    let mut f = SensorFrame::EMPTY;
    f.tick = tick;
    f.robot_id = robot;
    for (i, p) in f.proximity.sensors.iter_mut().enumerate() {
        p.angle = (7.5 + 15.0 * i as f64).to_radians();
        p.value = if i % 5 == 0 { 0.3 } else { 0.0 };
    }
    f.motor_ground.values = [1.0; 4];
    f.distance_scanner.short_len = 12;
    f.distance_scanner.long_len = 12;
    for i in 0..12 {
        let a = -3.0 + 0.5 * i as f64;
        f.distance_scanner.short[i] = distance_scanner::Ray {
            angle: a,
            distance_cm: if i % 3 == 0 { 15.0 } else { -2.0 },
        };
        f.distance_scanner.long[i] = distance_scanner::Ray {
            angle: a,
            distance_cm: 20.0 + 5.0 * i as f64,
        };
    }
    for k in 0..20u8 {
        let mut data = [0u8; 10];
        data[0] = k + 1;
        data[1] = if k % 4 == 0 { 2 } else { 7 };
        f.range_and_bearing.push(range_and_bearing::Message {
            range_cm: 30.0 + f64::from(k) * 5.0,
            bearing: f64::from(k) * 0.3 - 3.0,
            data,
            _reserved: [0; 6],
        });
    }
    f
}

fn lua(c: &mut Criterion) {
    let mut robots: Vec<LuaController> = (1..=ROBOTS)
        .map(|i| LuaController::new(&config(i)).expect("the bench script loads"))
        .collect();
    let frames: Vec<SensorFrame> = (1..=ROBOTS).map(|i| frame(1, i)).collect();
    let mut out = Command::idle(0);
    let mut tick = 0u64;
    c.bench_function("lua step, 50 robots", |b| {
        b.iter(|| {
            tick += 1;
            for (r, f) in robots.iter_mut().zip(&frames) {
                let mut f = *f;
                f.tick = tick;
                r.step(&f, &mut out).expect("the bench script steps");
            }
            black_box(&out);
        })
    });
    let one = &robots[0];
    c.bench_function("lua snapshot, 1 robot", |b| {
        b.iter(|| black_box(one.snapshot().unwrap()))
    });
    let snap = one.snapshot().unwrap();
    println!("snapshot: {} bytes", snap.len());
    let cfg = config(1);
    c.bench_function("lua restore, 1 robot", |b| {
        b.iter(|| black_box(LuaController::restore(&cfg, &snap).unwrap()))
    });
}

criterion_group!(benches, lua);
criterion_main!(benches);
