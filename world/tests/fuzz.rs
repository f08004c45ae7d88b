//! Fuzz tests of what the world reads: scenario text, `--set` overrides, robot commands and
//! traces, with arbitrary bytes and values. None may panic, and each is measured by an
//! allocation meter: the memory a case may take follows from the limits in `world::sim::limits`,
//! never from a number in the input.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;

use proptest::prelude::*;
use protocol::devices::wheels::MAX_SPEED_CM_S as MAX_WHEEL_SPEED_CM_S;
use protocol::{Command, SNAPSHOT_BYTES, ScannerDrive, SensorFrame, SnapshotRef};
use world::run::trace::{FORMAT_VERSION, MAGIC, Trace, TraceReader};
use world::sim::limits::{MAX_ROBOTS, MAX_SCENARIO_BYTES};
use world::sim::scenario::{DEFAULT_SCENARIO_TOML, apply_override};
use world::{Scenario, World};

// ---------------------------------------------------------------------------------------------
// The meter: live and peak bytes allocated by the current thread (tests run on many threads).

struct Meter;

thread_local! {
    static LIVE: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
}

fn count(delta: isize) {
    let _ = LIVE.try_with(|live| {
        let now = live.get() + delta;
        live.set(now);
        let _ = PEAK.try_with(|peak| peak.set(peak.get().max(now)));
    });
}

// SAFETY: every call is passed on to the system allocator unchanged; the meter only counts.
unsafe impl GlobalAlloc for Meter {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            count(layout.size() as isize);
        }
        p
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            count(layout.size() as isize);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, layout: Layout) {
        unsafe { System.dealloc(p, layout) };
        count(-(layout.size() as isize));
    }
    unsafe fn realloc(&self, p: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let q = unsafe { System.realloc(p, layout, new_size) };
        if !q.is_null() {
            count(new_size as isize - layout.size() as isize);
        }
        q
    }
}

#[global_allocator]
static METER: Meter = Meter;

/// `f`'s result and the most memory it held at once on this thread, in bytes.
fn peak<R>(f: impl FnOnce() -> R) -> (R, usize) {
    let start = LIVE.with(Cell::get);
    PEAK.with(|p| p.set(start));
    let r = f();
    let top = PEAK.with(Cell::get);
    (r, (top - start).max(0) as usize)
}

const MIB: usize = 1 << 20;

/// What parsing and validating one scenario of at most `MAX_SCENARIO_BYTES` may take.
const PARSE_BUDGET: usize = 64 * MIB;

/// What building a world from a valid scenario and stepping it may take: a few kilobytes per
/// robot at most, boxes and cells capped by their limits.
const WORLD_BUDGET: usize = 256 * MIB;

// ---------------------------------------------------------------------------------------------
// Scenarios

/// A valid scenario gets a world, which must place its robots (or say why not) and step.
fn exercise(s: &Scenario) {
    assert!(s.robots.count >= 1 && s.robots.count <= MAX_ROBOTS);
    let Ok(mut world) = World::new(s, 1) else {
        return;
    };
    let n = world.robot_count();
    let mut frames = vec![SensorFrame::EMPTY; n];
    let mut commands: Vec<Command> = (1..=n as u32).map(Command::idle).collect();
    for _ in 0..3 {
        let t = world.tick();
        for c in &mut commands {
            c.tick = t;
            (c.wheels.left_cm_s, c.wheels.right_cm_s) = (10.0, 7.0);
        }
        world.step(&commands, &mut frames).unwrap();
    }
    for b in world.bodies() {
        assert!(b.pose.x.is_finite() && b.pose.y.is_finite() && b.pose.yaw.is_finite());
    }
}

fn parse(text: &str, overrides: &[String]) {
    let (result, bytes) = peak(|| Scenario::from_toml_str(text, "fuzz.toml", overrides));
    assert!(bytes < PARSE_BUDGET, "parsing took {bytes} bytes");
    match result {
        Ok(s) => {
            let ((), bytes) = peak(|| exercise(&s));
            assert!(bytes < WORLD_BUDGET, "the world took {bytes} bytes");
        }
        Err(e) => {
            let shown = e.to_string();
            assert!(shown.starts_with("scenario fuzz.toml: "), "{shown}");
        }
    }
}

/// Every key of the default scenario that holds a value, spelt as an override.
fn leaf_keys() -> Vec<String> {
    fn walk(prefix: &str, t: &toml::Table, out: &mut Vec<String>) {
        for (k, v) in t {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            if let toml::Value::Table(inner) = v {
                walk(&key, inner, out);
            }
            out.push(key);
        }
    }
    let table: toml::Table = toml::from_str(DEFAULT_SCENARIO_TOML).unwrap();
    let mut out = Vec::new();
    walk("", &table, &mut out);
    out
}

fn special_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(f64::MAX),
        Just(f64::MIN),
        Just(f64::MIN_POSITIVE),
        Just(-0.0),
        Just(0.0),
        Just(1e300),
        Just(-1e300),
        -1e4..1e4f64,
        -10.0..10.0f64,
        any::<f64>(),
    ]
}

fn toml_float(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        format!("{x:?}")
    }
}

/// Override values of every TOML type, and some that are not TOML at all.
fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        special_f64().prop_map(toml_float),
        any::<i64>().prop_map(|i| i.to_string()),
        (0u64..20_000).prop_map(|i| i.to_string()),
        Just("4294967296".to_string()),
        any::<bool>().prop_map(|b| b.to_string()),
        "[a-z_ ]{0,12}".prop_map(|s| format!("\"{s}\"")),
        (special_f64(), special_f64()).prop_map(|(a, b)| format!(
            "[{}, {}]",
            toml_float(a),
            toml_float(b)
        )),
        Just("[]".to_string()),
        Just("{}".to_string()),
        Just("[[1.0, 2.0], [3.0]]".to_string()),
        "[ -~]{0,16}",
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn arbitrary_text_never_panics(text in "[ -~\n\t]{0,400}", bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
        parse(&text, &[]);
        parse(&String::from_utf8_lossy(&bytes), &[]);
    }

    /// The default scenario with a stretch of it replaced by random TOML-ish text.
    #[test]
    fn spliced_scenarios_never_panic(at in 0.0..1.0f64, len in 0usize..40, insert in "[ -~\n]{0,40}") {
        let text = DEFAULT_SCENARIO_TOML;
        let mut start = (at * text.len() as f64) as usize;
        while !text.is_char_boundary(start) {
            start -= 1;
        }
        let mut end = (start + len).min(text.len());
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        let spliced = format!("{}{insert}{}", &text[..start], &text[end..]);
        parse(&spliced, &[]);
    }

    /// `--set key=value` with any key of the scenario and any value: refused with the field
    /// named, or valid and then simulated.
    #[test]
    fn arbitrary_overrides_never_panic(keys in proptest::collection::vec(any::<prop::sample::Index>(), 1..3),
                                       values in proptest::collection::vec(value(), 3)) {
        let all = leaf_keys();
        let overrides: Vec<String> = keys
            .iter()
            .zip(&values)
            .map(|(k, v)| format!("{}={v}", k.get(&all)))
            .collect();
        parse(DEFAULT_SCENARIO_TOML, &overrides);
        // The override parser alone, with a key that may not exist.
        let mut table: toml::Table = toml::from_str(DEFAULT_SCENARIO_TOML).unwrap();
        let _ = apply_override(&mut table, &values[2]);
        let _ = apply_override(&mut table, &format!("{}.x={}", keys[0].get(&all), values[1]));
    }
}

/// An arena whose area overflows (a 103 GB contact grid, uncapped): refused by validation, and cheap
/// even when handed to the world without it.
#[test]
fn a_huge_arena_is_refused_without_allocating() {
    let text = DEFAULT_SCENARIO_TOML.replacen(
        "min = [-4.0, -5.0]\nmax = [4.0, 5.0]",
        "min = [-1e300, -1e300]\nmax = [1e300, 1e300]",
        1,
    );
    let (result, bytes) = peak(|| Scenario::from_toml_str(&text, "huge.toml", &[]));
    let e = result.unwrap_err();
    assert_eq!(e.field, "arena.min", "{e}");
    assert!(bytes < 4 * MIB, "{bytes} bytes");

    let mut s = Scenario::default_landmarks();
    s.arena.min = [-1e300, -1e300];
    s.arena.max = [1e300, 1e300];
    s.robots.count = 3;
    let ((), bytes) = peak(|| {
        let poses =
            [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)].map(|(x, y)| world::Pose { x, y, yaw: 0.0 });
        let mut w = World::with_poses(&s, &poses);
        let mut frames = vec![SensorFrame::EMPTY; 3];
        let mut commands: Vec<Command> = (1..=3).map(Command::idle).collect();
        for c in &mut commands {
            (c.wheels.left_cm_s, c.wheels.right_cm_s) = (10.0, 10.0);
        }
        w.step(&commands, &mut frames).unwrap();
    });
    assert!(bytes < WORLD_BUDGET, "{bytes} bytes");
}

#[test]
fn dev_zero_is_read_no_further_than_the_limit() {
    let (result, bytes) = peak(|| Scenario::load(Path::new("/dev/zero"), &[]));
    let shown = result.unwrap_err().to_string();
    assert!(
        shown.contains("/dev/zero") && shown.contains(&MAX_SCENARIO_BYTES.to_string()),
        "{shown}"
    );
    assert!(bytes <= 4 * MAX_SCENARIO_BYTES, "{bytes} bytes");
}

// ---------------------------------------------------------------------------------------------
// Commands

#[derive(Clone, Debug)]
struct Cmd {
    tick_ok: bool,
    tick: u64,
    id_ok: bool,
    id: u32,
    left: f64,
    right: f64,
    report: [f64; protocol::REPORT_SLOTS],
    payload: [u8; 10],
    snapshot_len: u32,
    snapshot_format: u32,
    snapshot_fill: u8,
    scanner_drive: u8,
    scanner_value: f64,
}

fn cmd() -> impl Strategy<Value = Cmd> {
    (
        (
            prop::bool::weighted(0.8),
            any::<u64>(),
            prop::bool::weighted(0.8),
            any::<u32>(),
        ),
        (
            prop_oneof![special_f64(), -30.0..30.0f64],
            prop_oneof![special_f64(), -30.0..30.0f64],
        ),
        (
            prop::array::uniform4(prop_oneof![special_f64(), any::<f64>(), 0.0..8.0f64]),
            any::<[u8; 10]>(),
        ),
        (
            prop_oneof![
                Just(0u32),
                Just(128),
                Just(SNAPSHOT_BYTES as u32),
                Just(SNAPSHOT_BYTES as u32 + 1),
                any::<u32>()
            ],
            any::<u32>(),
            any::<u8>(),
        ),
        (
            prop_oneof![0..4u8, any::<u8>()],
            prop_oneof![special_f64(), -1e3..1e3f64],
        ),
    )
        .prop_map(
            |(
                (tick_ok, tick, id_ok, id),
                (left, right),
                (report, payload),
                (snapshot_len, snapshot_format, snapshot_fill),
                (scanner_drive, scanner_value),
            )| Cmd {
                tick_ok,
                tick,
                id_ok,
                id,
                left,
                right,
                report,
                payload,
                snapshot_len,
                snapshot_format,
                snapshot_fill,
                scanner_drive,
                scanner_value,
            },
        )
}

const ROBOTS: usize = 8;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Whatever agents send, the world steps, counts every refusal and repair exactly, and
    /// keeps every body finite and on the floor.
    #[test]
    fn arbitrary_commands_step_the_world(ticks in proptest::collection::vec(proptest::collection::vec(cmd(), ROBOTS), 1..8)) {
        let s = Scenario::load_or_default(None, &[format!("robots.count={ROBOTS}")]).unwrap();
        let mut world = World::new(&s, 3).unwrap();
        let mut frames = vec![SensorFrame::EMPTY; ROBOTS];
        let mut expected = world::sim::CommandIssues::default();
        for tick in &ticks {
            let now = world.tick();
            let commands: Vec<Command> = tick
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    let mut cmd = Command::idle(if c.id_ok { i as u32 + 1 } else { c.id });
                    cmd.tick = if c.tick_ok { now } else { c.tick };
                    (cmd.wheels.left_cm_s, cmd.wheels.right_cm_s) = (c.left, c.right);
                    cmd.report.values = c.report;
                    cmd.range_and_bearing.payload = c.payload;
                    cmd.snapshot = SnapshotRef {
                        len: c.snapshot_len,
                        _reserved: c.snapshot_format,
                        checksum: u64::from(c.snapshot_fill),
                    };
                    (cmd.distance_scanner.drive, cmd.distance_scanner.value) =
                        (c.scanner_drive, c.scanner_value);
                    cmd
                })
                .collect();
            for (i, c) in commands.iter().enumerate() {
                if c.snapshot.len as usize > SNAPSHOT_BYTES {
                    expected.malformed_snapshots += 1;
                }
                if c.robot_id != i as u32 + 1 {
                    expected.wrong_robot += 1;
                } else if c.tick != now {
                    expected.wrong_tick += 1;
                } else {
                    for v in [c.wheels.left_cm_s, c.wheels.right_cm_s] {
                        if !v.is_finite() {
                            expected.non_finite_wheels += 1;
                        } else if v.abs() > MAX_WHEEL_SPEED_CM_S {
                            expected.clamped_wheels += 1;
                        }
                    }
                    let d = &c.distance_scanner;
                    let value_used = matches!(d.drive, ScannerDrive::ANGLE | ScannerDrive::TURNING);
                    if d.drive > ScannerDrive::TURNING || (value_used && !d.value.is_finite()) {
                        expected.bad_scanner += 1;
                    }
                }
            }
            let (result, bytes) = peak(|| world.step(&commands, &mut frames));
            result.unwrap();
            prop_assert!(bytes < 16 * MIB, "a step took {} bytes", bytes);
            prop_assert_eq!(world.command_issues(), expected);
            let (lo, hi) = (s.arena.min, s.arena.max);
            for b in world.bodies() {
                prop_assert!(b.pose.yaw.is_finite());
                prop_assert!((lo[0]..=hi[0]).contains(&b.pose.x) && (lo[1]..=hi[1]).contains(&b.pose.y), "{:?}", b.pose);
            }
        }
        // Wrong counts are refused, not panicked on.
        prop_assert!(world.step(&[], &mut frames).is_err());
        let mut short = vec![SensorFrame::EMPTY; ROBOTS - 1];
        let idle: Vec<Command> = (1..=ROBOTS as u32).map(Command::idle).collect();
        prop_assert!(world.step(&idle, &mut short).is_err());
    }
}

// ---------------------------------------------------------------------------------------------
// Traces

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Bytes behind a valid prefix reach the decompressor and the record reader; a length
    /// field may claim up to the record limit, but only what arrives is allocated.
    #[test]
    fn arbitrary_trace_bytes_allocate_what_they_hold(body in proptest::collection::vec(any::<u8>(), 0..2048)) {
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        bytes.extend_from_slice(&[0, 0]);
        bytes.extend_from_slice(&body);
        let (_, used) = peak(|| TraceReader::new(&bytes[..], "fuzz.trace").map(Trace::read_all));
        prop_assert!(used < 2 * MIB, "{} bytes", used);
    }
}
