//! Crashed runs leave nothing for good. A run whose launcher, world and agents are all
//! SIGKILLed at once has nobody left to clean, so its iceoryx2 files and control block stay;
//! the next run's start removes them (`protocol::ipc::services::clean_dead_runs`), and leaves every
//! live run alone. The test looks only at its own run ids: other dead runs on the machine may
//! be cleaned at the same time, which is the point.

use std::collections::BTreeSet;
use std::fs::File;
use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use chainsim_tests::{bin, leftover_files, leftover_processes, run_id, scratch_dir};
use nix::sys::signal::{Signal, kill, killpg};
use nix::unistd::Pid;
use protocol::ipc::control::ControlBlock;
use protocol::ipc::services::{control_path, file_prefix};
use serde_json::Value;

const ROBOTS: usize = 4;
/// How long a run may take to get going, to end or to disappear (a bound, not a timing).
const PATIENCE: Duration = Duration::from_secs(60);

/// The runs this test started: however it ends, every process of them is killed.
struct Runs(Vec<(String, Child)>);

impl Runs {
    /// Starts `launch run` for run `id` in its own process group; its output goes to the
    /// scratch folder.
    fn start(&mut self, id: &str, extra: &[&str]) -> PathBuf {
        let dir = scratch_dir("leftovers");
        let json = dir.join(format!("{id}.json"));
        let log = File::create(dir.join(format!("{id}.log"))).unwrap();
        let child = Command::new(bin("launch"))
            .args(["run", "--robots", &ROBOTS.to_string(), "--seed", "3"])
            .args(["--run-id", id, "--quiet", "--json"])
            .arg(&json)
            .args(extra)
            .env("RUST_LOG", "warn")
            .stdin(Stdio::null())
            .stdout(log.try_clone().unwrap())
            .stderr(log)
            .process_group(0)
            .spawn()
            .expect("launch starts");
        self.0.push((id.to_string(), child));
        json
    }

    fn child(&mut self, id: &str) -> &mut Child {
        &mut self.0.iter_mut().find(|(r, _)| r == id).unwrap().1
    }

    /// What run `id` wrote so far, for assertion messages.
    fn log(id: &str) -> String {
        std::fs::read_to_string(scratch_dir("leftovers").join(format!("{id}.log")))
            .unwrap_or_default()
    }
}

impl Drop for Runs {
    fn drop(&mut self) {
        for (id, child) in &mut self.0 {
            kill_groups(child, id, Signal::SIGKILL);
            let _ = child.wait();
        }
    }
}

/// The process ids of run `id`: its launcher, world and agents (the launcher's children, each
/// in a group of its own).
fn pids(id: &str) -> Vec<i32> {
    leftover_processes(id)
        .iter()
        .filter_map(|p| p.split(':').next()?.parse().ok())
        .collect()
}

/// Sends `sig` to the launcher's process group and to the group of every other process of the
/// run.
fn kill_groups(launcher: &Child, id: &str, sig: Signal) {
    let mut groups = vec![launcher.id() as i32];
    groups.extend(pids(id));
    for g in groups {
        let _ = killpg(Pid::from_raw(g), sig);
    }
}

/// Waits until every agent of run `id` has answered a tick: then every process of the run has
/// made its iceoryx2 node, ports and services.
fn wait_running(runs: &mut Runs, id: &str) {
    let until = Instant::now() + PATIENCE;
    loop {
        if chainsim_tests::is_running(id, ROBOTS) {
            return;
        }
        if let Ok(Some(status)) = runs.child(id).try_wait() {
            panic!(
                "run {id} ended ({status}) before it ran:\n{}",
                Runs::log(id)
            );
        }
        assert!(
            Instant::now() < until,
            "run {id} did not get going:\n{}",
            Runs::log(id)
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Waits until no process of run `id` is left (killed ones are reaped by init).
fn wait_gone(id: &str) {
    let until = Instant::now() + PATIENCE;
    while !leftover_processes(id).is_empty() {
        assert!(
            Instant::now() < until,
            "processes of run {id} stay: {:?}",
            leftover_processes(id)
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn files(id: &str) -> BTreeSet<PathBuf> {
    leftover_files(id).into_iter().collect()
}

fn result(json: &PathBuf) -> Value {
    serde_json::from_str(&std::fs::read_to_string(json).expect("the run's result")).unwrap()
}

#[test]
fn the_next_start_removes_what_a_killed_run_left_and_no_live_run_is_touched() {
    let mut runs = Runs(Vec::new());
    let (killed, live, next) = (run_id("killed"), run_id("live"), run_id("next"));

    // A live run first: its own start must not be what cleans the killed run.
    let live_json = runs.start(&live, &["--until", "never", "--max-ticks", "1000000000"]);
    wait_running(&mut runs, &live);

    // A run killed outright: launcher, world and agents stopped, then SIGKILLed, group by
    // group, so that none of them cleans up after the others.
    runs.start(&killed, &["--until", "never", "--max-ticks", "1000000000"]);
    wait_running(&mut runs, &killed);
    let launcher = runs.child(&killed);
    kill_groups(launcher, &killed, Signal::SIGSTOP);
    kill_groups(launcher, &killed, Signal::SIGKILL);
    let status = launcher.wait().unwrap();
    assert!(!status.success(), "the killed launcher reported success");
    wait_gone(&killed);
    let left = files(&killed);
    assert!(
        left.iter().any(|p| p
            .file_name()
            .and_then(|n| n.to_str())
            .is_some_and(|n| n.starts_with(&file_prefix(&killed)))),
        "a killed run leaves its iceoryx2 files, yet only these stayed: {left:?}"
    );
    let live_files = files(&live);
    assert!(!live_files.is_empty());

    // A third run, complete: its start removes the killed run's files, and only those.
    let next_json = runs.start(&next, &["--max-ticks", "300"]);
    let status = runs.child(&next).wait().unwrap();
    assert!(status.success(), "run {next} failed:\n{}", Runs::log(&next));
    assert_eq!(result(&next_json)["ticks"], 300);
    assert_eq!(
        files(&killed),
        BTreeSet::new(),
        "the killed run's files stay"
    );
    assert_eq!(files(&live), live_files, "the live run's files changed");
    // The launcher, the world and every agent.
    assert_eq!(
        leftover_processes(&live).len(),
        2 + ROBOTS,
        "the live run lost a process: {:?}",
        leftover_processes(&live)
    );

    // The live run still works: it advances, and stops in order with a whole result.
    let before = {
        let block = ControlBlock::open(&control_path(&live)).expect("the live run's block");
        let before = block.arrived(0);
        let until = Instant::now() + PATIENCE;
        while block.arrived(0) == before {
            assert!(Instant::now() < until, "the live run stopped ticking");
            std::thread::sleep(Duration::from_millis(20));
        }
        before
    };
    kill(
        Pid::from_raw(runs.child(&live).id() as i32),
        Signal::SIGTERM,
    )
    .unwrap();
    let status = runs.child(&live).wait().unwrap();
    assert_eq!(status.code(), Some(143), "{}", Runs::log(&live));
    let r = result(&live_json);
    assert_eq!(r["interrupted"], true, "{r}");
    assert_eq!(r["failed_robots"], 0, "{r}");
    assert!(r["ticks"].as_u64().unwrap() > before, "{r}");

    for id in [&killed, &live, &next] {
        wait_gone(id);
        assert_eq!(files(id), BTreeSet::new(), "run {id} left files");
    }
}
