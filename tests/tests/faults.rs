//! Fault injection end to end, with real processes: a world server and one agent
//! process per robot, faults sent as real signals. Each test uses its own run id and checks
//! at the end that no process and no shared-memory file of the run remain.
//!
//! The digests are compared with the in-process oracle given the same schedule: kills, chaos
//! and hangs whose outcome is clear (a hang well past or well short of the deadline) must give
//! the same digest in both transports.

use std::path::PathBuf;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use chainsim_tests::{assert_clean, bin, digest, faults, run_id, scratch_dir, text};
use serde_json::Value;

const ROBOTS: &str = "12";

fn scratch(name: &str) -> PathBuf {
    scratch_dir("faults").join(format!("{name}.json"))
}

fn launch(args: &[String]) -> Output {
    Command::new(bin("launch"))
        .args(args)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .output()
        .expect("launch runs")
}

/// One run; returns its JSON result. `transport` is `inproc` or `shm`.
fn run(transport: &str, run: &str, ticks: u64, extra: &[&str]) -> Value {
    let json = scratch(&format!("{run}-{transport}"));
    let mut args: Vec<String> = [
        "run",
        "--transport",
        transport,
        "--robots",
        ROBOTS,
        "--until",
        "never",
        "--seed",
        "4",
    ]
    .map(String::from)
    .to_vec();
    args.extend(["--max-ticks".into(), ticks.to_string()]);
    args.extend(["--json".into(), json.display().to_string()]);
    if transport == "shm" {
        args.extend(["--run-id".into(), run.into(), "--quiet".into()]);
    }
    args.extend(extra.iter().map(|s| s.to_string()));
    let out = launch(&args);
    assert!(
        out.status.success(),
        "launch {args:?} failed:\n{}",
        text(&out)
    );
    serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap()
}

#[test]
fn scheduled_kill_fails_the_robot_at_its_tick_reproducibly() {
    let id = run_id("kill");
    let schedule = ["--kill", "3@400", "--kill", "7@401"];
    let a = run("shm", &id, 1200, &schedule);
    assert_clean(&id);
    assert_eq!(
        faults(&a),
        vec![(400, 3, "killed".into()), (401, 7, "killed".into())]
    );
    assert_eq!(a["failed_robots"], 2);
    assert_eq!(a["ticks"], 1200);
    // Dead within one tick: the kill is seen well under a second.
    for f in a["faults"].as_array().unwrap() {
        let ms = f["detection_ms"].as_f64().expect("detection latency");
        assert!(ms < 1000.0, "detection took {ms} ms");
    }
    let id2 = run_id("kill");
    let b = run("shm", &id2, 1200, &schedule);
    assert_clean(&id2);
    assert_eq!(digest(&a), digest(&b), "same seed, same schedule");
    let oracle = run("inproc", &id, 1200, &schedule);
    assert_eq!(digest(&a), digest(&oracle), "shm equals in-process");
    assert_eq!(faults(&a), faults(&oracle));
    let free = run("inproc", &id, 1200, &[]);
    assert_ne!(digest(&a), digest(&free), "the kill changed the run");
}

#[test]
fn hang_past_the_deadline_makes_the_robot_unresponsive() {
    let id = run_id("hanglong");
    let schedule = ["--hang", "5@300", "--resume", "5@600", "--deadline", "0.5"];
    let a = run("shm", &id, 900, &schedule);
    assert_clean(&id);
    assert_eq!(faults(&a), vec![(300, 5, "unresponsive".into())]);
    let ms = a["faults"][0]["detection_ms"].as_f64().unwrap();
    assert!(
        (500.0..1500.0).contains(&ms),
        "declared after {ms} ms with a 0.5 s deadline"
    );
    let oracle = run("inproc", &id, 900, &schedule);
    assert_eq!(digest(&a), digest(&oracle));
}

#[test]
fn hang_shorter_than_the_deadline_changes_nothing() {
    let id = run_id("hangshort");
    let a = run("shm", &id, 900, &["--hang", "5@300:0.2", "--deadline", "2"]);
    assert_clean(&id);
    assert_eq!(faults(&a), vec![]);
    assert_eq!(a["failed_robots"], 0);
    let free = run("inproc", &id, 900, &[]);
    assert_eq!(digest(&a), digest(&free));
    assert!(a["wall_s"].as_f64().unwrap() >= 0.2, "the hang did happen");
}

#[test]
fn chaos_kills_ten_agents_in_one_run() {
    let id = run_id("chaos");
    let schedule = ["--chaos", "0.01"];
    let a = run("shm", &id, 1500, &schedule);
    assert_clean(&id);
    let kills = faults(&a);
    assert!(kills.len() >= 10, "{} kills: {kills:?}", kills.len());
    assert!(kills.iter().all(|(_, _, k)| k == "killed"), "{kills:?}");
    assert_eq!(a["failed_robots"].as_u64().unwrap(), kills.len() as u64);
    let oracle = run("inproc", &id, 1500, &schedule);
    assert_eq!(
        faults(&a),
        faults(&oracle),
        "the same victims at the same ticks"
    );
    assert_eq!(digest(&a), digest(&oracle));
}

#[test]
fn respawn_after_several_kills_gives_the_fault_free_digest() {
    let id = run_id("respawn");
    let schedule = [
        "--kill",
        "2@150",
        "--kill",
        "9@300",
        "--kill",
        "2@450",
        "--chaos",
        "0.003",
        "--respawn",
    ];
    let a = run("shm", &id, 1200, &schedule);
    assert_clean(&id);
    let log = faults(&a);
    assert!(log.len() >= 3, "{log:?}");
    assert!(log.iter().all(|(_, _, k)| k == "respawned"), "{log:?}");
    assert_eq!(a["failed_robots"], 0);
    let free = run("inproc", &id, 1200, &[]);
    assert_eq!(
        digest(&a),
        digest(&free),
        "the processes died, the robots did not"
    );
}

#[test]
fn killing_the_world_ends_the_run_with_an_error_and_leaves_nothing() {
    let id = run_id("killworld");
    let args: Vec<String> = [
        "run",
        "--transport",
        "shm",
        "--robots",
        ROBOTS,
        "--until",
        "never",
        "--max-ticks",
        "5000",
        "--quiet",
        "--kill-world",
        "300",
        "--run-id",
        &id,
    ]
    .map(String::from)
    .to_vec();
    let started = Instant::now();
    let out = launch(&args);
    let took = started.elapsed();
    let log = text(&out);
    assert!(!out.status.success(), "{log}");
    assert!(log.contains("killed by signal 9"), "{log}");
    // Every agent left on its own within a second (the launcher kills stragglers and says so).
    assert!(!log.contains("agent still running"), "{log}");
    assert!(took < Duration::from_secs(30), "took {took:?}");
    assert_clean(&id);
}

#[test]
fn sigterm_to_the_launcher_stops_in_order_and_keeps_the_result() {
    let id = run_id("sigterm");
    let json = scratch(&format!("{id}-sigterm"));
    let child = Command::new(bin("launch"))
        .args([
            "run",
            "--transport",
            "shm",
            "--robots",
            ROBOTS,
            "--until",
            "never",
            "--max-ticks",
            "100000000",
            "--seed",
            "4",
            "--quiet",
            "--run-id",
            &id,
            "--json",
        ])
        .arg(&json)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Let the run get going (the control block appears once the world is up).
    let control = format!("/dev/shm/chainsim_{id}.control");
    let until = Instant::now() + Duration::from_secs(30);
    while !std::path::Path::new(&control).exists() && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(1500));
    let status = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    let log = text(&out);
    // 128 + SIGTERM, the shell's convention.
    assert_eq!(out.status.code(), Some(143), "{log}");
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(r["interrupted"], true);
    assert!(r["ticks"].as_u64().unwrap() > 0);
    assert_eq!(r["failed_robots"], 0);
    assert_clean(&id);
    // What was computed is the oracle's run up to that tick.
    let ticks = r["ticks"].as_u64().unwrap();
    let oracle = run("inproc", &id, ticks, &[]);
    assert_eq!(digest(&r), digest(&oracle));
}
