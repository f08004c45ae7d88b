//! The distributed lockstep end to end, with real processes: a world server and one
//! robot-agent process per robot over iceoryx2. Each test uses its own run id and checks at
//! the end that no process and no shared-memory file of the run remain.
//!
//! The tests run one at a time, with no other test of the binary beside them ([`serial`]): each
//! already loads both cores with dozens of processes, and the point of the CPU-hog test is a
//! load we choose, not a neighbour's.

use std::path::PathBuf;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use crate::serial;
use chainsim_tests::{
    bin, leftover_files, leftover_processes, run_id, scratch_dir, spec, start_world, text,
};
use serde_json::Value;

fn scratch(name: &str) -> PathBuf {
    scratch_dir("distributed").join(format!("{name}.json"))
}

/// `launch run` arguments for one run; `run` is the run id for shm (and names the JSON).
fn run_args(transport: &str, run: &str, robots: u32, ticks: u64, seed: u64) -> Vec<String> {
    let mut args: Vec<String> = [
        "run",
        "--transport",
        transport,
        "--until",
        "never",
        "--quiet",
    ]
    .map(String::from)
    .to_vec();
    args.extend(["--robots".into(), robots.to_string()]);
    args.extend(["--max-ticks".into(), ticks.to_string()]);
    args.extend(["--seed".into(), seed.to_string()]);
    args.extend(["--run-id".into(), run.into()]);
    args.extend([
        "--json".into(),
        scratch(&format!("{run}-{transport}")).display().to_string(),
    ]);
    args
}

fn launch(args: &[String]) -> Command {
    let mut cmd = Command::new(bin("launch"));
    cmd.args(args).env("RUST_LOG", "warn").stdin(Stdio::null());
    cmd
}

fn result_of(args: &[String], out: &Output) -> Value {
    assert!(
        out.status.success(),
        "launch {args:?} failed:\n{}",
        text(out)
    );
    let json = args[args.iter().position(|a| a == "--json").unwrap() + 1].clone();
    serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap()
}

fn run(transport: &str, run: &str, robots: u32, ticks: u64, seed: u64, extra: &[&str]) -> Value {
    let mut args = run_args(transport, run, robots, ticks, seed);
    args.extend(extra.iter().map(|s| s.to_string()));
    let out = launch(&args).output().expect("launch runs");
    result_of(&args, &out)
}

fn digest(v: &Value) -> String {
    v["digest"].as_str().expect("a digest").to_string()
}

/// Nothing of `run` may remain. Agents leave within a second of the world's end and the
/// launcher reaps them before it returns, so this holds at once; the grace only absorbs a
/// loaded machine.
fn assert_clean(run: &str) {
    let until = Instant::now() + Duration::from_secs(3);
    loop {
        let files = leftover_files(run);
        let procs = leftover_processes(run);
        if files.is_empty() && procs.is_empty() {
            return;
        }
        if Instant::now() >= until {
            panic!("run {run} left files {files:?} and processes {procs:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Kills its processes however the test ends.
struct Reaper(Vec<Child>);

impl Drop for Reaper {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

#[test]
fn fifty_agents_give_the_in_process_digest() {
    let _serial = serial();
    let id = run_id("fifty");
    let oracle = run("inproc", &id, 50, 3000, 11, &[]);
    let shm = run("shm", &id, 50, 3000, 11, &[]);
    assert_eq!(shm["transport"], "shm");
    assert_eq!(oracle["transport"], "inproc");
    assert_eq!(shm["ticks"], 3000);
    assert_eq!(shm["robots"], 50);
    assert_eq!(
        digest(&shm),
        digest(&oracle),
        "distributed and in-process runs differ"
    );
    assert_eq!(shm["robots_in_chain"], oracle["robots_in_chain"]);
    assert_clean(&id);
}

/// However the frames go out (one robot per doorbell group, groups that do not divide the
/// robots, one ring for all, agents in either scheduling class, sensing on two threads), the
/// run is the in-process one.
#[test]
fn doorbell_groups_and_scheduling_change_nothing() {
    let _serial = serial();
    let oracle_id = run_id("groupsoracle");
    let oracle = digest(&run("inproc", &oracle_id, 23, 600, 31, &[]));
    let cases: [&[&str]; 5] = [
        &["--bell-group", "1"],
        &["--bell-group", "7"],
        &["--bell-group", "23"],
        &["--agent-scheduling", "normal"],
        &["--world-threads", "2"],
    ];
    for extra in cases {
        let id = run_id("groups");
        let shm = run("shm", &id, 23, 600, 31, extra);
        assert_eq!(digest(&shm), oracle, "{extra:?} changed the run");
        assert_clean(&id);
    }
}

#[test]
fn two_concurrent_runs_give_their_solo_digests() {
    let _serial = serial();
    let (a, b) = (run_id("concurrentA"), run_id("concurrentB"));
    let solo_a = run("inproc", &a, 20, 1500, 21, &[]);
    let solo_b = run("inproc", &b, 20, 1500, 22, &[]);
    let args_a = run_args("shm", &a, 20, 1500, 21);
    let args_b = run_args("shm", &b, 20, 1500, 22);
    let child_a = launch(&args_a)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let child_b = launch(&args_b)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let out_a = child_a.wait_with_output().unwrap();
    let out_b = child_b.wait_with_output().unwrap();
    assert_eq!(digest(&result_of(&args_a, &out_a)), digest(&solo_a));
    assert_eq!(digest(&result_of(&args_b, &out_b)), digest(&solo_b));
    assert_clean(&a);
    assert_clean(&b);
}

#[test]
fn a_cpu_hog_changes_nothing() {
    let _serial = serial();
    let id = run_id("hog");
    let oracle = run("inproc", &id, 20, 1500, 31, &[]);
    let hogs = Reaper(
        (0..2)
            .map(|_| {
                Command::new("sh")
                    .args(["-c", "while :; do :; done"])
                    .spawn()
                    .expect("a CPU hog")
            })
            .collect(),
    );
    let loaded = run("shm", &id, 20, 1500, 31, &[]);
    drop(hogs);
    assert_eq!(digest(&loaded), digest(&oracle), "the load changed the run");
    assert_eq!(loaded["failed_robots"], 0);
    assert_clean(&id);
}

#[test]
fn bad_commands_are_counted_not_fatal() {
    let _serial = serial();
    let id = run_id("badcmds");
    let r = run(
        "shm",
        &id,
        6,
        300,
        41,
        &[
            "--misbehave",
            "2:wrong-tick",
            "--misbehave",
            "3:nan-wheels",
            "--misbehave",
            "4:wrong-robot",
            "--misbehave",
            "5:huge-wheels",
            "--misbehave",
            "6:bad-snapshot",
        ],
    );
    assert_eq!(r["ticks"], 300, "the run must go to its end");
    assert_eq!(
        r["failed_robots"], 0,
        "bad input is refused or repaired, not a failure"
    );
    let issues = &r["command_issues"];
    // One bad command per frame answered, each counted: frames 0 to 300 (frame 0's answer
    // acts in tick 1, and the last tick's answers count too).
    let answered = 301;
    assert_eq!(issues["wrong_tick"], answered, "{issues}");
    assert_eq!(issues["wrong_robot"], answered, "{issues}");
    assert_eq!(issues["non_finite_wheels"], 2 * answered, "{issues}");
    assert_eq!(issues["clamped_wheels"], 2 * answered, "{issues}");
    assert_eq!(issues["malformed_snapshots"], answered, "{issues}");
    assert_clean(&id);
}

/// Starts a world by hand, as `launch/scripts/run-50-agents.sh` does.
fn world(run: &str, robots: u32, join_timeout: &str) -> Child {
    let robots = robots.to_string();
    let spec = spec(&[
        "--robots",
        &robots,
        "--join-timeout",
        join_timeout,
        "--max-ticks",
        "100",
    ]);
    start_world(run, &spec)
}

fn agent(run: &str, robot: u32, extra: &[&str]) -> Command {
    let mut cmd = Command::new(bin("robot-agent"));
    cmd.args(["--run", run, "--robot", &robot.to_string()])
        .args(extra)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    cmd
}

#[test]
fn an_agent_of_another_protocol_version_is_refused() {
    let _serial = serial();
    let id = run_id("version");
    let w = world(&id, 2, "4");
    let refused = agent(&id, 1, &["--protocol-version", "99"])
        .output()
        .unwrap();
    assert_eq!(refused.status.code(), Some(2), "{}", text(&refused));
    let said = String::from_utf8_lossy(&refused.stderr);
    assert!(
        said.contains("the world refused robot 1")
            && said.contains(&format!(
                "protocol version 99, this world speaks {}",
                protocol::PROTOCOL_VERSION
            )),
        "the agent should print the world's reason, said: {said}"
    );
    // A wrong run id finds no world at all.
    let lost = agent(&format!("{id}wrong"), 1, &["--connect-timeout", "0.3"])
        .output()
        .unwrap();
    assert!(!lost.status.success());
    assert!(String::from_utf8_lossy(&lost.stderr).contains("no world serves run"));
    // Nobody else comes: the world gives up, naming both robots and the refusal.
    let out = w.wait_with_output().unwrap();
    assert!(!out.status.success());
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(said.contains("refused an agent"), "world said: {said}");
    assert!(
        said.contains(
            "2 of 2 robots have no agent: 1 (refused: the agent speaks protocol version 99"
        ) && said.contains(", 2"),
        "world said: {said}"
    );
    assert_clean(&id);
}

#[test]
fn agents_leave_when_the_world_dies_and_the_next_start_cleans_up() {
    let _serial = serial();
    let id = run_id("worlddies");
    let mut w = world(&id, 3, "30");
    // Robots 1 and 2 join; robot 3 never comes, so the world waits in its join phase.
    let mut agents = Reaper(vec![
        agent(&id, 1, &[]).spawn().unwrap(),
        agent(&id, 2, &[]).spawn().unwrap(),
    ]);
    std::thread::sleep(Duration::from_millis(1500));
    for a in &mut agents.0 {
        assert!(
            a.try_wait().unwrap().is_none(),
            "agents wait for the run to start"
        );
    }
    w.kill().unwrap();
    w.wait().unwrap();
    let killed = Instant::now();
    for a in &mut agents.0 {
        let status = loop {
            if let Some(s) = a.try_wait().unwrap() {
                break s;
            }
            assert!(
                killed.elapsed() < Duration::from_millis(1500),
                "an agent outlived its world by more than a second"
            );
            std::thread::sleep(Duration::from_millis(10));
        };
        assert_eq!(status.code(), Some(1));
    }
    // The crash left the world's files; a new world for the run id removes them first.
    assert!(!leftover_files(&id).is_empty());
    let again = world(&id, 1, "0.2").wait_with_output().unwrap();
    assert!(String::from_utf8_lossy(&again.stderr).contains("join timeout"));
    assert_clean(&id);
}
