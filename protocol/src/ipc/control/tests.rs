use super::bells::unpack;
use super::*;
use crate::lua::LuaProgram;
use crate::{SNAPSHOT_BYTES, SnapshotRef};
use proptest::prelude::*;
use std::sync::Arc;
use std::time::Duration;
use std::time::Instant;

fn path(name: &str) -> PathBuf {
    PathBuf::from(format!(
        "/dev/shm/chainsim_unit{}{}.control",
        name,
        std::process::id()
    ))
}

/// Opens the block at `p` the way a tamperer would: read-write, through the path.
fn raw(p: &Path) -> File {
    OpenOptions::new().read(true).write(true).open(p).unwrap()
}

#[test]
fn counter_packs_tick_expected_and_arrivals() {
    assert_eq!(unpack(pack(7, 50, 3)), (7, 50, 3));
    assert_eq!(unpack(pack(u64::MAX, 1, 0)).0, u32::MAX);
}

/// A world of this protocol version built with other devices (another [`crate::LAYOUT`]) is
/// refused by name, not read at the wrong offsets; the world reads an agent's layout from its
/// slot, to refuse an agent built so.
#[test]
fn a_world_of_another_layout_is_named() {
    let p = path("layout");
    let world = ControlBlock::create(&p, "layout", 2, 1, &ControllerParams::default()).unwrap();
    let agent = ControlBlock::open(&p).unwrap();
    assert_eq!(agent.incompatibility(), None);
    agent.request_join(0, PROTOCOL_VERSION, 7).unwrap();
    assert_eq!(world.agent_layout(0), crate::LAYOUT);
    let f = OpenOptions::new().write(true).open(&p).unwrap();
    f.write_all_at(
        &(crate::LAYOUT ^ 1).to_ne_bytes(),
        offset_of!(Header, layout) as u64,
    )
    .unwrap();
    let other = ControlBlock::open(&p).unwrap();
    assert!(!other.compatible());
    let why = other.incompatibility().unwrap();
    assert!(why.contains("other devices"), "{why}");
    drop(world);
}

#[test]
fn a_live_world_is_never_replaced_and_a_dead_one_is() {
    let p = path("stale");
    std::fs::write(&p, b"left by a crashed world").unwrap(); // nobody holds its lock
    let params = ControllerParams::default();
    let world = ControlBlock::create(&p, "stale", 3, 9, &params).unwrap();
    assert!(
        std::fs::symlink_metadata(&p)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    let err = ControlBlock::create(&p, "stale", 3, 9, &params)
        .err()
        .unwrap();
    assert_eq!(err.kind(), io::ErrorKind::AddrInUse);
    assert_eq!(
        ControlBlock::remove_stale(&p).unwrap_err().kind(),
        io::ErrorKind::AddrInUse
    );
    let agent = ControlBlock::open(&p).unwrap();
    assert!(agent.compatible());
    assert!(agent.world_alive());
    assert!(!world.held_by(std::process::id()), "never the world itself");
    assert_eq!(
        (agent.robots(), agent.run_seed(), agent.run_id()),
        (3, 9, "stale".into())
    );
    drop(world);
    assert!(!agent.world_alive());
    assert!(std::fs::symlink_metadata(&p).is_err(), "the link is gone");
}

/// What a dead world leaves is a dangling link, or a link to a pid that now names a
/// process without the block: both are stale.
#[test]
fn dangling_and_foreign_links_are_stale() {
    let p = path("dangling");
    let _ = std::fs::remove_file(&p);
    std::os::unix::fs::symlink("/proc/999999999/fd/3", &p).unwrap();
    assert!(matches!(ControlBlock::open(&p), Err(OpenError::NotReady)));
    assert!(ControlBlock::remove_stale(&p).unwrap());
    assert!(std::fs::symlink_metadata(&p).is_err());
    // Our own stdin is no control block.
    std::os::unix::fs::symlink(format!("/proc/{}/fd/0", std::process::id()), &p).unwrap();
    assert!(ControlBlock::remove_stale(&p).unwrap());
    assert!(
        !ControlBlock::remove_stale(&p).unwrap(),
        "nothing left to remove"
    );
    let dir = path("dir");
    std::fs::create_dir_all(&dir).unwrap();
    assert!(ControlBlock::remove_stale(&dir).is_err());
    std::fs::remove_dir(&dir).unwrap();
}

/// Truncation through the path fails, replacing the path changes no mapping, and the world
/// still removes what took its name.
#[test]
fn truncation_fails_and_replacement_touches_no_mapping() {
    let p = path("tamper");
    let world = ControlBlock::create(&p, "tamper", 2, 1, &Default::default()).unwrap();
    let agent = ControlBlock::open(&p).unwrap();
    let err = raw(&p).set_len(0).unwrap_err();
    assert_eq!(err.raw_os_error(), Some(libc::EPERM), "{err}");
    assert_eq!(
        raw(&p).set_len(1 << 20).unwrap_err().raw_os_error(),
        Some(libc::EPERM)
    );
    assert!(world.still_published());
    let tmp = p.with_extension("evil");
    std::fs::write(&tmp, [0xffu8; 64]).unwrap();
    std::fs::rename(&tmp, &p).unwrap();
    assert!(!world.still_published());
    // Both mappings work on.
    world.arm(1, 2);
    assert_eq!(agent.arrive(0, 1), Arrival::Counted);
    assert_eq!(world.arrived(0), 1);
    assert!(agent.world_alive());
    assert!(matches!(ControlBlock::open(&p), Err(OpenError::Corrupt(_))));
    drop(world);
    assert!(
        std::fs::symlink_metadata(&p).is_err(),
        "the replacement went too"
    );
    assert!(!agent.world_alive());
}

/// The run's Lua settings reach an agent as the world wrote them; settings out of bounds are
/// refused before any block is made, and a length or record someone else wrote is refused at
/// open with what is wrong.
#[test]
fn lua_settings_travel_in_the_block_and_are_checked_at_open() {
    let p = path("lua");
    let program = |script: &str| LuaProgram {
        script: script.into(),
        work_dir: None,
        id_prefix: "rescuer".into(),
        params: vec![("gain".into(), "2.5".into())],
    };
    let settings = LuaSettings::of_robots(
        [
            (program("/scripts/a.lua"), 1),
            (program("/scripts/b.lua"), 7),
        ],
        10.0,
        true,
    );
    let params = ControllerParams::default();
    let bad = LuaSettings {
        tick_rate: 0.0,
        ..settings.clone()
    };
    let handed = |lua| Handover {
        run_seed: 1,
        params: &params,
        rigs: &[],
        lua,
    };
    let err = ControlBlock::create_grouped(&p, "lua", 2, &handed(Some(&bad)), 1)
        .err()
        .unwrap();
    assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
    assert!(
        err.to_string().contains("Lua settings: tick_rate 0"),
        "{err}"
    );
    assert!(std::fs::symlink_metadata(&p).is_err(), "no block was made");
    let err = ControlBlock::create_grouped(&p, "lua", 1, &handed(Some(&settings)), 1)
        .err()
        .unwrap();
    assert!(
        err.to_string().contains("2 robots, and the run has 1"),
        "{err}"
    );

    let world = ControlBlock::create_grouped(&p, "lua", 2, &handed(Some(&settings)), 1).unwrap();
    assert_eq!(world.lua_settings(), Some(&settings));
    assert_eq!(
        ControlBlock::open(&p).unwrap().lua_settings(),
        Some(&settings)
    );
    let at = layout::lua_settings_offset(2) as u64;
    let count = offset_of!(Header, lua_settings_bytes) as u64;
    let written = settings.encode().unwrap();
    let refused = |want: &str| {
        let Err(OpenError::Corrupt(msg)) = ControlBlock::open(&p) else {
            panic!("opened with spoiled Lua settings ({want})");
        };
        assert!(
            msg.contains("the run's Lua settings") && msg.contains(want),
            "{msg}"
        );
    };
    raw(&p).write_all_at(&[0xff; 4], at).unwrap();
    refused("not a record");
    raw(&p).write_all_at(&written, at).unwrap();
    raw(&p)
        .write_all_at(&(written.len() as u32 + 1).to_ne_bytes(), count)
        .unwrap();
    refused("past the block's end");
    raw(&p)
        .write_all_at(&u32::MAX.to_ne_bytes(), count)
        .unwrap();
    refused("more than");
    raw(&p)
        .write_all_at(&(written.len() as u32).to_ne_bytes(), count)
        .unwrap();
    assert_eq!(
        ControlBlock::open(&p).unwrap().lua_settings(),
        Some(&settings)
    );
    // A run without a Lua controller has none.
    drop(world);
    let _world = ControlBlock::create(&p, "lua", 2, 1, &params).unwrap();
    assert_eq!(ControlBlock::open(&p).unwrap().lua_settings(), None);
}

/// Only the world can end the run: a phase written by anyone else is not believed.
#[test]
fn only_the_world_can_end_the_run() {
    let p = path("end");
    let world = ControlBlock::create(&p, "end", 2, 1, &Default::default()).unwrap();
    let agent = ControlBlock::open(&p).unwrap();
    assert_eq!(agent.world_said(), Said::Going);
    for forged in [phase::ENDED, phase::ABORTED] {
        raw(&p)
            .write_all_at(&forged.to_ne_bytes(), layout::PHASE as u64)
            .unwrap();
        assert_eq!(agent.world_said(), Said::Unproven(forged));
    }
    // A forged secret is no better.
    let secret_at = offset_of!(Block, end_secret) as u64;
    raw(&p)
        .write_all_at(&[7u8; SECRET_BYTES], secret_at)
        .unwrap();
    assert_eq!(agent.world_said(), Said::Unproven(phase::ABORTED));
    world.set_phase(phase::RUNNING);
    assert_eq!(agent.world_said(), Said::Going);
    world.set_phase(phase::ENDED);
    assert_eq!(agent.world_said(), Said::Ended);
    world.set_phase(phase::ABORTED);
    assert_eq!(agent.world_said(), Said::Aborted);
}

#[test]
fn only_a_process_holding_the_block_is_its_agent() {
    let p = path("held");
    let world = ControlBlock::create(&p, "held", 1, 1, &Default::default()).unwrap();
    let mut child = std::process::Command::new("sleep")
        .arg("5")
        .spawn()
        .unwrap();
    assert!(!world.held_by(child.id()), "a process without the block");
    assert!(!world.held_by(0));
    let _ = child.kill();
    let _ = child.wait();
}

#[test]
fn refusal_reaches_the_agent() {
    let p = path("refuse");
    let world = ControlBlock::create(&p, "refuse", 2, 1, &ControllerParams::default()).unwrap();
    let agent = ControlBlock::open(&p).unwrap();
    agent.request_join(1, 99, 1234).unwrap();
    assert_eq!(agent.request_join(1, 2, 555), Err(1234));
    assert_eq!(world.agent_protocol(1), Some(99));
    world.refuse(1, "protocol version 99, this world speaks 2");
    assert_eq!(agent.join_state(1), join::REFUSED);
    assert_eq!(agent.refusal(1), "protocol version 99, this world speaks 2");
    agent.release_slot(1);
    assert_eq!(world.join_state(1), join::EMPTY);
    drop(world);
    assert!(!p.exists());
}

/// A group's ring wakes that group's sleepers and no other group's; a ring of all wakes
/// everyone.
#[test]
fn doorbell_groups_wake_only_their_agents() {
    let p = path("groups");
    let world = ControlBlock::create_grouped(
        &p,
        "groups",
        8,
        &Handover {
            run_seed: 1,
            params: &Default::default(),
            rigs: &[],
            lua: None,
        },
        4,
    )
    .unwrap();
    assert_eq!(world.bell_group(), 4);
    let sleeper = |index: usize| {
        let cb = ControlBlock::open(&p).unwrap();
        let bell = cb.frame_bell(index);
        std::thread::spawn(move || {
            let started = Instant::now();
            let wake = cb.wait_frame_bell(index, bell, Duration::from_millis(1000));
            (wake, started.elapsed())
        })
    };
    // The sleepers read the doorbell before the ring and are asleep long before it.
    let (first, second) = (sleeper(1), sleeper(6));
    std::thread::sleep(Duration::from_millis(200));
    world.ring_robots(0, 4);
    let (wake, took) = first.join().unwrap();
    assert_eq!(wake, Wake::Changed);
    assert!(
        took < Duration::from_millis(900),
        "group 0 woke after {took:?}"
    );
    let (wake, _) = second.join().unwrap();
    assert_eq!(
        wake,
        Wake::TimedOut,
        "group 1 must sleep through group 0's ring"
    );

    let third = sleeper(6);
    std::thread::sleep(Duration::from_millis(200));
    world.ring();
    assert_eq!(third.join().unwrap().0, Wake::Changed);
    drop(world);
}

/// The barrier with fake agents on threads: every tick completes only once every live
/// robot arrived, the last arrival wakes the world, and nobody spins. The world waits for
/// the count, as the last arrival wakes it: a complete count implies every slot shows the
/// tick (an agent records its slot before it counts itself in), never the other way round.
#[test]
fn barrier_completes_every_tick_with_threads() {
    let p = path("barrier");
    let n = 8usize;
    let ticks = 2000u64;
    let world =
        Arc::new(ControlBlock::create(&p, "barrier", n as u32, 1, &Default::default()).unwrap());
    let agents: Vec<_> = (0..n)
        .map(|i| {
            let cb = ControlBlock::open(&p).unwrap();
            std::thread::spawn(move || {
                let mut last = 0u64;
                loop {
                    let bell = cb.doorbell();
                    if cb.world_said() == Said::Ended {
                        return last;
                    }
                    let (t, _, _) = unpack(cb.block().collect.0.load(Ordering::Acquire));
                    if t as u64 > last {
                        last = t as u64;
                        cb.arrive(i, last);
                        continue;
                    }
                    cb.wait_doorbell(bell, Duration::from_millis(100));
                }
            })
        })
        .collect();
    let started = Instant::now();
    for t in 1..=ticks {
        world.arm(t, n as u32);
        world.ring();
        loop {
            let bell = world.world_bell();
            if world.count_complete(t) {
                for i in 0..n {
                    assert_eq!(world.arrived(i), t, "robot {i} counted, slot not set");
                }
                break;
            }
            assert_ne!(
                world.wait_world_bell(bell, Duration::from_secs(5)),
                Wake::TimedOut,
                "tick {t} never completed"
            );
        }
    }
    world.set_phase(phase::ENDED);
    for a in agents {
        assert_eq!(a.join().unwrap(), ticks);
    }
    eprintln!(
        "{} ticks with {n} thread agents: {:.0} ticks/s",
        ticks,
        ticks as f64 / started.elapsed().as_secs_f64()
    );
}

/// A snapshot written for one tick survives the next tick's (the other buffer), resumes
/// exactly, and is refused once its bytes changed or its length is out of bounds.
#[test]
fn a_snapshot_resumes_only_as_committed() {
    let p = path("snapshots");
    let world = ControlBlock::create(&p, "snapshots", 2, 1, &Default::default()).unwrap();
    let agent = ControlBlock::open(&p).unwrap();
    let big = vec![0x5a; SNAPSHOT_BYTES];
    let r7 = agent.write_snapshot(1, 7, &big).unwrap();
    let r8 = agent.write_snapshot(1, 8, b"eight").unwrap();
    let e = agent
        .write_snapshot(1, 9, &vec![0; SNAPSHOT_BYTES + 1])
        .unwrap_err();
    assert!(e.contains("exceeds the limit of 65536"), "{e}");
    world.set_resume(1, 7, &r7).unwrap();
    assert_eq!(agent.resume(1), Some(Ok((7, big))));
    world.set_resume(1, 8, &r8).unwrap();
    assert_eq!(agent.resume(1), Some(Ok((8, b"eight".to_vec()))));
    // Tick 8 is in buffer 0; a byte changed after its commit is found by both sides.
    raw(&p)
        .write_all_at(b"E", layout::snapshot_area(2, 1) as u64)
        .unwrap();
    let e = world.set_resume(1, 8, &r8).unwrap_err();
    assert!(e.contains("changed after the tick was committed"), "{e}");
    assert!(matches!(agent.resume(1), Some(Err(_))));
    let too_long = SnapshotRef {
        len: u32::MAX,
        ..r8
    };
    let e = world.set_resume(1, 9, &too_long).unwrap_err();
    assert!(e.contains("more than the limit"), "{e}");
    world.set_resume(0, 0, &SnapshotRef::NONE).unwrap();
    assert_eq!(agent.resume(0), None);
}

#[test]
fn late_and_surplus_arrivals_are_not_counted() {
    let p = path("late");
    let world = ControlBlock::create(&p, "late", 2, 1, &Default::default()).unwrap();
    world.arm(5, 2);
    assert_eq!(world.arrive(0, 4), Arrival::Stale);
    assert_eq!(world.arrive(0, 5), Arrival::Counted);
    assert_eq!(world.arrive(0, 5), Arrival::Last); // a double count completes the count...
    assert!(world.count_complete(5));
    assert_ne!(world.arrived(1), 5); // ...but the slots show robot 2 is still missing
    assert_eq!(world.arrive(1, 5), Arrival::Surplus);
    assert_eq!(world.arrived(1), 5);
}

// ---- fuzzing: arbitrary bytes where a control block should be ------------------------

/// A memfd holding `bytes`, sealed against resizing when `seal`, and a path to it.
fn memfd_with(bytes: &[u8], seal: bool) -> (File, PathBuf) {
    memfd_sized(bytes, bytes.len(), seal)
}

/// As [`memfd_with`], zero-filled (or cut) to `len` bytes.
fn memfd_sized(bytes: &[u8], len: usize, seal: bool) -> (File, PathBuf) {
    let f = memfd("chainsim_fuzz.control").unwrap();
    f.write_all_at(bytes, 0).unwrap();
    f.set_len(len as u64).unwrap();
    if seal {
        // SAFETY: fcntl on our own memfd.
        assert_eq!(
            unsafe { libc::fcntl(f.as_raw_fd(), libc::F_ADD_SEALS, SEALS) },
            0
        );
    }
    let p = PathBuf::from(format!("/proc/self/fd/{}", f.as_raw_fd()));
    (f, p)
}

/// Every read an agent or the world makes, on whatever `open` accepted.
fn read_everything(cb: &ControlBlock) {
    let _ = (
        cb.run_id(),
        cb.run_seed(),
        cb.params(),
        cb.world_pid(),
        cb.compatible(),
    );
    let _ = (
        cb.world_said(),
        cb.doorbell(),
        cb.world_bell(),
        cb.count_complete(3),
    );
    let _ = cb.world_alive();
    for i in 0..(cb.robots() as usize).min(70) {
        let _ = (
            cb.join_state(i),
            cb.agent_pid(i),
            cb.agent_protocol(i),
            cb.agent_layout(i),
        );
        let _ = (cb.arrived(i), cb.resume(i), cb.refusal(i), cb.frame_bell(i));
        let _ = cb.write_snapshot(i, 3, &[7; 40]);
    }
}

/// Header fields: usually plausible, sometimes anything.
fn field(plausible: u32) -> impl Strategy<Value = u32> {
    prop_oneof![6 => Just(plausible), 1 => 0u32..70, 1 => any::<u32>()]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// `open` on arbitrary bytes of arbitrary length, with a planted magic and fields
    /// that are often right: never a panic, never a mapping beyond what the bytes hold.
    #[test]
    fn open_survives_arbitrary_blocks(
        mut bytes in proptest::collection::vec(any::<u8>(), 0..layout::slots_end(6) + 200),
        // Often as long as a whole block with snapshot areas, which random bytes would
        // take long to fill.
        whole in prop_oneof![2 => Just(true), 1 => Just(false)],
        plant in prop_oneof![4 => Just(true), 1 => Just(false)],
        bools in any::<[bool; 4]>(),
        seal in prop_oneof![4 => Just(true), 1 => Just(false)],
        protocol in field(PROTOCOL_VERSION),
        robots in field(3),
        offset in field(slots_offset() as u32),
        size in field(size_of::<Slot>() as u32),
        bell_group in any::<u32>(),
    ) {
        if plant && bytes.len() >= offset_of!(Header, run_seed) {
            let mut put = |at: usize, v: &[u8]| {
                if at + v.len() <= bytes.len() {
                    bytes[at..at + v.len()].copy_from_slice(v);
                }
            };
            put(offset_of!(Header, magic), &MAGIC.to_ne_bytes());
            put(offset_of!(Header, protocol_version), &protocol.to_ne_bytes());
            put(offset_of!(Header, robots), &robots.to_ne_bytes());
            put(offset_of!(Header, slots_offset), &offset.to_ne_bytes());
            put(offset_of!(Header, slot_size), &size.to_ne_bytes());
            put(offset_of!(Header, bell_group), &bell_group.to_ne_bytes());
            put(offset_of!(Header, layout), &crate::LAYOUT.to_ne_bytes());
            let variant = offset_of!(Header, params) + offset_of!(ControllerParams, variant);
            put(variant, &bools.map(u8::from));
        }
        let len = if whole { bytes.len().max(layout::len(robots.min(6) as usize)) } else { bytes.len() };
        let (_f, p) = memfd_sized(&bytes, len, seal);
        match ControlBlock::open(&p) {
            Ok(cb) => {
                prop_assert!(seal);
                prop_assert!(cb.len <= len);
                read_everything(&cb);
            }
            Err(OpenError::Corrupt(msg)) => prop_assert!(!msg.is_empty()),
            Err(e) => prop_assert!(false, "unexpected {e}"),
        }
    }

    /// The world's reads of slots an agent filled with arbitrary bytes (and of the rest
    /// of the block past the header): never a panic, and the layout stays the world's own.
    #[test]
    fn world_reads_survive_arbitrary_slots(
        garbage in proptest::collection::vec(any::<u8>(), layout::slots_end(3) - layout::HEADER_BYTES),
    ) {
        let p = path("fuzzworld");
        let world = ControlBlock::create(&p, "fuzzworld", 3, 1, &Default::default()).unwrap();
        raw(&p).write_all_at(&garbage, layout::HEADER_BYTES as u64).unwrap();
        read_everything(&world);
        prop_assert_eq!(world.robots(), 3);
        world.arm(2, 3);
        world.ring();
        world.ring_robots(0, 3);
        let _ = world.wait_world_bell(world.world_bell().wrapping_add(1), Duration::ZERO);
        world.set_phase(phase::ENDED);
        let agent = ControlBlock::open(&p).unwrap();
        prop_assert_eq!(agent.world_said(), Said::Ended);
    }
}

#[test]
fn unsealed_and_short_files_are_refused_with_a_reason() {
    let mut bytes = vec![0u8; layout::len(2)];
    bytes[..8].copy_from_slice(&MAGIC.to_ne_bytes());
    let (_f, p) = memfd_with(&bytes, false);
    let Err(OpenError::Corrupt(msg)) = ControlBlock::open(&p) else {
        panic!("an unsealed block was mapped");
    };
    assert!(msg.contains("not sealed"), "{msg}");
    let (_f, p) = memfd_with(&bytes[..20], true);
    let Err(OpenError::Corrupt(msg)) = ControlBlock::open(&p) else {
        panic!("a short block was mapped");
    };
    assert!(msg.contains("too short"), "{msg}");
}

/// Each robot's slot holds its own rig, which an agent reads back as the world wrote it; a
/// world that lists rigs lists one per robot, and one that lists none gives every robot the
/// parameters' rig.
#[test]
fn every_robot_is_handed_its_own_rig() {
    use crate::devices::{Declared, range_and_bearing};
    let p = path("rigs");
    let mut params = ControllerParams::default();
    params.rig.range_and_bearing = Declared::new(range_and_bearing::Config::default());
    let mut small = params.rig;
    small.range_and_bearing = Declared::new(range_and_bearing::Config::new(4));
    let rigs = [params.rig, small, params.rig];
    let handed = Handover {
        run_seed: 1,
        params: &params,
        rigs: &rigs,
        lua: None,
    };
    let err = ControlBlock::create_grouped(&p, "rigs", 2, &handed, 1)
        .err()
        .unwrap();
    assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
    assert!(err.to_string().contains("3 rigs for 2 robots"), "{err}");
    let world = ControlBlock::create_grouped(&p, "rigs", 3, &handed, 1).unwrap();
    let agent = ControlBlock::open(&p).unwrap();
    let size = |k: usize| {
        agent
            .rig(k)
            .and_then(|r| r.range_and_bearing.get().map(|c| c.data_size()))
    };
    assert_eq!((size(0), size(1), size(2)), (Some(10), Some(4), Some(10)));
    drop((agent, world));
    let _world = ControlBlock::create(&p, "rigs", 2, 1, &params).unwrap();
    let agent = ControlBlock::open(&p).unwrap();
    assert_eq!(agent.rig(1), Some(params.rig));
}
