//! The run's control block under attack, with real processes: during a distributed run the
//! test writes into the block the way any agent (or anyone's program) could, and the world
//! must neither crash nor stop early. Random bytes at random offsets, a truncation and a
//! replacement through the path, and a forged end: every run exits 0 after its last tick,
//! robots whose slot was garbled are named `corrupt_slot` in the fault log (and no other),
//! a run that lost no robot gives the in-process digest, and nothing of the run is left.
//!
//! The runs go one at a time, with no other test of the binary beside them ([`serial`]): each
//! loads both cores, and a neighbour's load is not what these tests are about.

use std::collections::BTreeSet;
use std::fs::{File, OpenOptions};
use std::io::ErrorKind;
use std::os::unix::fs::FileExt;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::{OnceLock, mpsc};
use std::time::{Duration, Instant};

use crate::serial;
use chainsim_tests::{bin, leftover_files, leftover_processes, run_id, scratch_dir, text};
use nix::sys::signal::{Signal, killpg};
use nix::unistd::Pid;
use protocol::ipc::control::{layout, phase};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value;

const ROBOTS: usize = 6;
const SEED: &str = "2";
/// Long enough that a write made as the run starts lands well before its end (about a second
/// here), short enough for a dozen runs in well under a minute.
const TICKS: u64 = 3000;
/// How long a run may take, all told, before the test kills it and fails.
const RUN_LIMIT: Duration = Duration::from_secs(60);

fn scratch(name: &str) -> PathBuf {
    scratch_dir("tamper").join(format!("{name}.json"))
}

fn args(transport: &str, id: &str) -> Vec<String> {
    let mut a: Vec<String> = [
        "run",
        "--transport",
        transport,
        "--until",
        "never",
        "--seed",
        SEED,
        "--deadline",
        "1",
        "--quiet",
    ]
    .map(String::from)
    .to_vec();
    a.extend(["--robots".into(), ROBOTS.to_string()]);
    a.extend(["--max-ticks".into(), TICKS.to_string()]);
    a.extend([
        "--json".into(),
        scratch(&format!("{id}-{transport}")).display().to_string(),
    ]);
    if transport == "shm" {
        a.extend(["--run-id".into(), id.into()]);
    }
    a
}

fn launch(args: &[String]) -> Command {
    let mut cmd = Command::new(bin("launch"));
    cmd.args(args)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    cmd
}

/// The in-process digest of the same run, computed once.
fn oracle_digest() -> &'static str {
    static DIGEST: OnceLock<String> = OnceLock::new();
    DIGEST.get_or_init(|| {
        let a = args("inproc", &run_id("oracle"));
        let out = launch(&a).output().unwrap();
        let r = result(&a, &out);
        r["digest"].as_str().unwrap().to_string()
    })
}

fn result(args: &[String], out: &Output) -> Value {
    let log = text(out);
    assert_eq!(out.status.signal(), None, "launch died by a signal:\n{log}");
    assert!(!log.contains("killed by signal"), "{log}");
    assert!(out.status.success(), "launch {args:?} failed:\n{log}");
    let json = &args[args.iter().position(|a| a == "--json").unwrap() + 1];
    serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap()
}

/// Waits for `child` to exit, at most [`RUN_LIMIT`]; kills it and fails after that.
fn finish(child: Child) -> Output {
    let pid = child.id();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    match rx.recv_timeout(RUN_LIMIT) {
        Ok(out) => out.unwrap(),
        Err(_) => {
            let _ = Command::new("kill")
                .args(["-KILL", &pid.to_string()])
                .status();
            panic!("the run did not end within {RUN_LIMIT:?}");
        }
    }
}

/// Nothing of `id` may remain once the launcher returned (the grace absorbs a loaded host).
fn assert_clean(id: &str) {
    let until = Instant::now() + Duration::from_secs(3);
    while Instant::now() < until && !leftover_processes(id).is_empty() {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_eq!(
        leftover_processes(id),
        Vec::<String>::new(),
        "processes left"
    );
    assert_eq!(leftover_files(id), Vec::<PathBuf>::new(), "files left");
}

fn control_path(id: &str) -> PathBuf {
    protocol::ipc::services::control_path(id)
}

fn read_u32(block: &File, at: usize) -> u32 {
    let mut b = [0u8; 4];
    block.read_exact_at(&mut b, at as u64).unwrap();
    u32::from_ne_bytes(b)
}

fn read_u64(block: &File, at: usize) -> u64 {
    let mut b = [0u8; 8];
    block.read_exact_at(&mut b, at as u64).unwrap();
    u64::from_ne_bytes(b)
}

/// Every robot's last answered tick, as its slot says.
fn arrivals(block: &File) -> Vec<u64> {
    (0..ROBOTS)
        .map(|r| {
            read_u64(
                block,
                layout::SLOTS + r * layout::SLOT_BYTES + layout::SLOT_ARRIVED,
            )
        })
        .collect()
}

/// Waits until the world has run two more ticks since `seen`, so that it has looked at every
/// slot after the tampering: all robots but the two whose slots a write could reach must show
/// an answer at least two ticks newer.
fn await_two_ticks(block: &File, seen: &[u64], child: &mut Child) {
    let until = Instant::now() + RUN_LIMIT;
    loop {
        let moved = arrivals(block)
            .iter()
            .zip(seen)
            // u64::MAX is "no answer yet", tick -1 in effect: wrapping_add makes it 0.
            .filter(|&(&now, &then)| now != u64::MAX && now > then.wrapping_add(1))
            .count();
        if moved >= ROBOTS - 2 {
            return;
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!(
                "the run ended ({status}) before the world looked at the tampered block: {seen:?} then {:?}",
                arrivals(block)
            );
        }
        assert!(
            Instant::now() < until,
            "the run stopped ticking after the tampering"
        );
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// Opens the run's block through its path once every agent joined and the run is going,
/// polling (nothing announces it; the launcher is quiet). The file stays open, so the block
/// can still be read after the world is gone.
fn await_running(id: &str, child: &mut Child) -> File {
    let path = control_path(id);
    let until = Instant::now() + RUN_LIMIT;
    loop {
        if let Ok(f) = OpenOptions::new().read(true).write(true).open(&path)
            && f.metadata()
                .is_ok_and(|m| m.len() as usize >= layout::len(ROBOTS))
            && read_u32(&f, layout::PHASE) == phase::RUNNING
        {
            return f;
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!("the run ended ({status}) before it was seen running");
        }
        assert!(Instant::now() < until, "run {id} never started");
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// `(robot, kind)` of every fault.
fn faults(r: &Value) -> Vec<(usize, String)> {
    r["faults"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            (
                f["robot"].as_u64().unwrap() as usize,
                f["kind"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

fn slot_of(offset: usize) -> Option<usize> {
    offset
        .checked_sub(layout::SLOTS)
        .map(|o| o / layout::SLOT_BYTES)
        .filter(|&r| r < ROBOTS)
}

/// Runs one tampered run: `tamper` gets the open block once the run is going. Returns the
/// result and the launcher's log.
fn tampered(name: &str, tamper: impl FnOnce(&File, &Path)) -> (Value, String) {
    let id = run_id(name);
    let a = args("shm", &id);
    let mut child = launch(&a).spawn().unwrap();
    let block = await_running(&id, &mut child);
    tamper(&block, &control_path(&id));
    let seen = arrivals(&block);
    await_two_ticks(&block, &seen, &mut child);
    // Done while the world still ran: it holds the block's lock until it exits.
    assert!(
        matches!(
            block.try_lock_shared(),
            Err(std::fs::TryLockError::WouldBlock)
        ),
        "the world was gone before the tampering ended, so it tested nothing"
    );
    drop(block);
    let out = finish(child);
    let r = result(&a, &out);
    assert_eq!(r["ticks"], TICKS, "the world ran to its last tick");
    assert_clean(&id);
    (r, text(&out))
}

/// Random bytes at random offsets (seeded): anywhere in the block, and in the frozen head of
/// a random robot's slot (join state, protocol, pid), where every write must be caught.
#[test]
fn random_bytes_fail_only_the_robots_whose_slots_they_hit() {
    let _serial = serial();
    for case in 0..6u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(case);
        let mut bytes = [0u8; 16];
        rng.fill_bytes(&mut bytes);
        let offset = if case % 2 == 0 {
            rng.random_range(0..layout::len(ROBOTS) - bytes.len())
        } else {
            layout::SLOTS + rng.random_range(0..ROBOTS) * layout::SLOT_BYTES
        };
        // Robots whose join state or pid the write changed: no agent writes those during a
        // run, so the world must catch every one.
        let mut changed = BTreeSet::new();
        let (r, _log) = tampered("random", |block, _| {
            let mut before = vec![0u8; layout::len(ROBOTS)];
            block.read_exact_at(&mut before, 0).unwrap();
            block.write_all_at(&bytes, offset as u64).unwrap();
            for robot in 0..ROBOTS {
                let slot = layout::SLOTS + robot * layout::SLOT_BYTES;
                for field in [layout::SLOT_JOIN, layout::SLOT_PID] {
                    let at = slot + field;
                    let now = read_u32(block, at);
                    if now.to_ne_bytes() != before[at..at + 4] {
                        changed.insert(robot + 1);
                    }
                }
            }
        });
        let touched: BTreeSet<usize> = (offset..offset + bytes.len())
            .filter_map(slot_of)
            .map(|r| r + 1)
            .collect();
        let named: BTreeSet<usize> = faults(&r)
            .into_iter()
            .map(|(robot, kind)| {
                assert_eq!(kind, "corrupt_slot", "case {case}: robot {robot}");
                robot
            })
            .collect();
        assert!(
            changed.is_subset(&named) && named.is_subset(&touched),
            "case {case}: {} bytes at offset {offset}: changed {changed:?}, named {named:?}, \
             touched {touched:?}",
            bytes.len()
        );
        if case % 2 == 1 {
            assert!(!changed.is_empty(), "case {case} hit no checked field");
        }
        if named.is_empty() {
            assert_eq!(r["digest"], oracle_digest(), "case {case}: nobody lost");
        }
    }
}

/// A truncation through the path fails (the block is sealed), and the run goes on unchanged.
#[test]
fn truncation_through_the_path_fails_and_changes_nothing() {
    let _serial = serial();
    let (r, _) = tampered("truncate", |_, path| {
        let f = OpenOptions::new().write(true).open(path).unwrap();
        let err = f.set_len(0).unwrap_err();
        assert_eq!(err.kind(), ErrorKind::PermissionDenied, "{err}");
        let err = OpenOptions::new()
            .write(true)
            .truncate(true)
            .open(path)
            .unwrap_err();
        assert_eq!(err.kind(), ErrorKind::PermissionDenied, "{err}");
    });
    assert_eq!(faults(&r), vec![]);
    assert_eq!(r["digest"], oracle_digest());
}

/// A file renamed over the path touches no mapping: the run goes on, the world says what
/// happened, and removes the replacement with its own leftovers.
#[test]
fn replacing_the_path_changes_nothing_and_leaves_nothing() {
    let _serial = serial();
    let (r, log) = tampered("replace", |_, path| {
        let tmp = path.with_extension("evil");
        std::fs::write(&tmp, vec![0xa5u8; layout::len(ROBOTS)]).unwrap();
        std::fs::rename(&tmp, path).unwrap();
    });
    assert_eq!(faults(&r), vec![]);
    assert_eq!(r["digest"], oracle_digest());
    assert!(log.contains("path was replaced or removed"), "{log}");
}

/// A forged end (ENDED, then ABORTED) is not the world's: every agent ignores it and answers
/// on, and the run ends at its last tick as if nothing happened.
#[test]
fn a_forged_end_stops_no_agent() {
    let _serial = serial();
    for forged in [phase::ENDED, phase::ABORTED] {
        let (r, log) = tampered("forgedend", |block, _| {
            block
                .write_all_at(&forged.to_ne_bytes(), layout::PHASE as u64)
                .unwrap();
        });
        assert_eq!(faults(&r), vec![], "phase {forged}");
        assert_eq!(r["failed_robots"], 0);
        assert_eq!(r["digest"], oracle_digest(), "phase {forged}");
        assert!(log.contains("not with the world's secret"), "{log}");
    }
}

/// The run's iceoryx2 files, other than the control block: what an agent can write as well.
fn iceoryx2_files(id: &str, suffixes: &[&str]) -> Vec<PathBuf> {
    leftover_files(id)
        .into_iter()
        .filter(|p| {
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or_default();
            name.starts_with(&protocol::ipc::services::file_prefix(id))
                && suffixes.iter().any(|s| name.ends_with(s))
        })
        .collect()
}

/// Overwrites all of `file` but its first `keep` bytes with seeded random bytes.
fn garble(file: &Path, keep: u64, rng: &mut ChaCha8Rng) {
    let Ok(f) = OpenOptions::new().read(true).write(true).open(file) else {
        return; // gone meanwhile
    };
    let len = f.metadata().map(|m| m.len()).unwrap_or(0);
    if len <= keep {
        return;
    }
    let mut bytes = vec![0u8; (len - keep) as usize];
    rng.fill_bytes(&mut bytes);
    let _ = f.write_all_at(&bytes, keep);
}

/// Garbage in the run's own iceoryx2 files (`.dynamic`, `.connection`), as an agent could
/// write it. iceoryx2 trusts every byte of them, so the world may crash (docs/limits.md names
/// this); what must hold is the rest: the launcher neither crashes nor panics, it says what
/// happened and exits with an error or the result, nothing of the run is left, and the next
/// run on the machine is not hurt.
#[test]
fn garbage_in_iceoryx2_files_never_takes_the_launcher_down_nor_stays() {
    let _serial = serial();
    for (case, suffixes) in [
        &[".connection"][..],
        &[".dynamic"][..],
        &[".dynamic", ".connection", ".data"][..],
    ]
    .into_iter()
    .enumerate()
    {
        let mut rng = ChaCha8Rng::seed_from_u64(case as u64);
        let id = run_id("iox2garble");
        let a = args("shm", &id);
        let mut child = launch(&a).spawn().unwrap();
        drop(await_running(&id, &mut child));
        for f in iceoryx2_files(&id, suffixes) {
            garble(&f, 64, &mut rng);
        }
        let out = finish(child);
        let log = text(&out);
        assert_eq!(
            out.status.signal(),
            None,
            "case {case}: launch died by a signal:\n{log}"
        );
        assert!(!log.contains("launch: panicked"), "case {case}:\n{log}");
        if !out.status.success() {
            assert_eq!(out.status.code(), Some(2), "case {case}:\n{log}");
            assert!(log.contains("launch: error:"), "case {case}:\n{log}");
        }
        assert_clean(&id);
    }
    let after = run_id("iox2after");
    let a = args("shm", &after);
    let out = finish(launch(&a).spawn().unwrap());
    assert_eq!(result(&a, &out)["digest"], oracle_digest());
    assert_clean(&after);
}

/// A run with damaged iceoryx2 files killed outright (nobody cleans up) leaves them; iceoryx2
/// cannot clean them (it crashes or refuses), so the next world's start removes them by name
/// once they are old enough and no process holds them, and runs.
#[test]
fn damaged_leftovers_of_a_killed_run_are_removed_by_name() {
    let _serial = serial();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let id = run_id("iox2killed");
    let a = args("shm", &id);
    let mut cmd = launch(&a);
    std::os::unix::process::CommandExt::process_group(&mut cmd, 0);
    let mut child = cmd.spawn().unwrap();
    drop(await_running(&id, &mut child));
    // Every process of the run stopped, then killed: nobody is left to clean.
    let pids: Vec<i32> = leftover_processes(&id)
        .iter()
        .filter_map(|p| p.split(':').next()?.parse().ok())
        .chain([child.id() as i32])
        .collect();
    for sig in [Signal::SIGSTOP, Signal::SIGKILL] {
        for &p in &pids {
            let _ = killpg(Pid::from_raw(p), sig);
        }
    }
    let _ = child.wait();
    let until = Instant::now() + RUN_LIMIT;
    while !leftover_processes(&id).is_empty() {
        assert!(Instant::now() < until, "{:?}", leftover_processes(&id));
        std::thread::sleep(Duration::from_millis(20));
    }
    for f in iceoryx2_files(&id, &[".dynamic", ".connection"]) {
        garble(&f, 0, &mut rng);
    }
    // Older than the grace in which a starting world's files may look abandoned.
    let old = std::time::SystemTime::now() - protocol::ipc::services::NODELESS_GRACE * 2;
    let left = leftover_files(&id);
    assert!(!left.is_empty(), "the killed run left nothing to test");
    for f in &left {
        if let Ok(file) = File::options().write(true).open(f) {
            let _ = file.set_modified(old);
        }
    }
    let next = run_id("iox2next");
    let a = args("shm", &next);
    let out = finish(launch(&a).spawn().unwrap());
    assert_eq!(result(&a, &out)["digest"], oracle_digest());
    assert_clean(&next);
    let left: Vec<PathBuf> = leftover_files(&id)
        .into_iter()
        .filter(|p| !p.is_dir())
        .collect();
    assert_eq!(left, Vec::<PathBuf>::new(), "the damaged run's files stay");
}
