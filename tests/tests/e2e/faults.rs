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
    let (out, args, r) = run_output(transport, run, ticks, extra);
    assert!(
        out.status.success(),
        "launch {args:?} failed:\n{}",
        text(&out)
    );
    r
}

/// One run, successful or not: what launch printed, its arguments and the JSON result it
/// wrote.
fn run_output(
    transport: &str,
    run: &str,
    ticks: u64,
    extra: &[&str],
) -> (Output, Vec<String>, Value) {
    let json = scratch(&format!("{run}-{transport}"));
    let _ = std::fs::remove_file(&json);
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
    let r = match std::fs::read_to_string(&json) {
        Ok(t) => serde_json::from_str(&t).unwrap(),
        Err(e) => panic!("launch {args:?} wrote no result ({e}):\n{}", text(&out)),
    };
    (out, args, r)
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
    // At 1 % a tick, chaos kills all 12 robots of this seed before tick 1500: the run stops
    // at the last kill, with an error after its result.
    let ended = |transport| {
        let (out, args, r) = run_output(transport, &id, 1500, &schedule);
        assert_eq!(out.status.code(), Some(2), "{args:?}:\n{}", text(&out));
        assert!(
            text(&out).contains("every robot failed by tick"),
            "{}",
            text(&out)
        );
        assert_eq!(r["all_failed_tick"], r["ticks"], "{r}");
        r
    };
    let a = ended("shm");
    assert_clean(&id);
    let kills = faults(&a);
    assert!(kills.len() >= 10, "{} kills: {kills:?}", kills.len());
    assert!(kills.iter().all(|(_, _, k)| k == "killed"), "{kills:?}");
    assert_eq!(a["failed_robots"].as_u64().unwrap(), kills.len() as u64);
    let oracle = ended("inproc");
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

/// Every robot killed at tick 1: the run stops there with an error quoting the first failure,
/// after its result is shown and written, in both transports alike and whatever happens to
/// failed bodies. With `--respawn` the kills cost no robot and the run goes on to its end.
#[test]
fn a_run_with_every_robot_failed_stops_with_an_error_and_keeps_its_result() {
    let kills: Vec<String> = (1..=ROBOTS.parse::<u32>().unwrap())
        .flat_map(|r| ["--kill".to_string(), format!("{r}@1")])
        .collect();
    let kills: Vec<&str> = kills.iter().map(String::as_str).collect();
    for on_failure in ["inert", "remove"] {
        let mut extra = kills.clone();
        extra.extend(["--on-failure", on_failure]);
        let mut digests = Vec::new();
        for transport in ["inproc", "shm"] {
            let id = run_id("allfailed");
            let (out, args, r) = run_output(transport, &id, 5000, &extra);
            let said = text(&out);
            assert_eq!(out.status.code(), Some(2), "{args:?}:\n{said}");
            for w in [
                "every robot failed by tick 1 of 5000",
                "the first failure: robot 1 at tick 1 (killed)",
                "failed robots              12",
            ] {
                assert!(said.contains(w), "{args:?} does not say {w:?}:\n{said}");
            }
            assert_eq!(r["ticks"], 1, "{r}");
            assert_eq!(r["all_failed_tick"], 1, "{r}");
            assert_eq!(r["failed_robots"], 12, "{r}");
            assert_clean(&id);
            digests.push(digest(&r).to_string());
        }
        assert_eq!(digests[0], digests[1], "in process and over shm alike");
    }
    let mut extra = kills.clone();
    extra.push("--respawn");
    let id = run_id("allrespawned");
    let r = run("shm", &id, 300, &extra);
    assert_clean(&id);
    assert_eq!(
        (r["ticks"].as_u64(), r["failed_robots"].as_u64()),
        (Some(300), Some(0))
    );
    assert!(r.get("all_failed_tick").is_none(), "{r}");
}

/// A Lua script whose `step` fails for every robot: each robot fails at tick 1 with the
/// script's words (a run of one tick too: its controllers' only step counts), and a longer run
/// stops at tick 1 with an error that quotes them.
#[test]
fn a_script_that_fails_every_step_stops_the_run_at_tick_one() {
    let dir = scratch_dir("faults").join(run_id("luafail"));
    std::fs::create_dir_all(&dir).unwrap();
    let script = dir.join("fail.lua");
    std::fs::write(
        &script,
        "function init() end\nfunction step() error(\"no step for \" .. robot.id) end\n\
         function reset() end\nfunction destroy() end\n",
    )
    .unwrap();
    let script = script.display().to_string();
    for ticks in [1, 500] {
        for transport in ["inproc", "shm"] {
            let id = run_id("luafail");
            let (out, args, r) = run_output(transport, &id, ticks, &["--lua", &script]);
            let said = text(&out);
            assert_eq!(out.status.code(), Some(2), "{args:?}:\n{said}");
            assert!(
                said.contains("every robot failed by tick 1")
                    && said.contains("robot 1 at tick 1 (died)")
                    && said.contains("no step for"),
                "{args:?}:\n{said}"
            );
            assert_eq!(r["ticks"], 1, "{r}");
            let f = faults(&r);
            assert_eq!(f.len(), 12, "{r}");
            assert!(f.iter().all(|(t, _, k)| *t == 1 && k == "died"), "{f:?}");
            assert_clean(&id);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// What an agent program starts and leaves running (`sleep 1000 &` in a script) goes with
/// the agent's process group when the run ends.
#[test]
fn an_agent_program_leaves_no_child_behind() {
    let dir = scratch_dir("faults").join(run_id("children"));
    std::fs::create_dir_all(&dir).unwrap();
    let script = dir.join("agent.sh");
    // The sleeper names the run (the script's $2) so that the leftover check finds it.
    std::fs::write(
        &script,
        format!(
            "#!/bin/sh\nsh -c 'sleep 1000; :' sleeper \"$2\" &\nexec {} \"$@\"\n",
            bin("robot-agent").display()
        ),
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o755)).unwrap();
    let id = run_id("children");
    let r = run(
        "shm",
        &id,
        200,
        &[
            "--agent-bin",
            &script.display().to_string(),
            "--kill",
            "2@50",
        ],
    );
    assert_eq!(r["ticks"], 200);
    assert_eq!(faults(&r), vec![(50, 2, "killed".into())]);
    assert_clean(&id);
    let _ = std::fs::remove_dir_all(&dir);
}
