//! A controller of one's own, end to end: the random walk of `robot-agent/examples/` as every
//! robot's agent process (`launch run --agent-bin`), with kills and `--respawn`, equal to
//! itself, to its fault-free run and to the in-process runner with the same controller; and
//! an agent program that speaks another protocol version, refused.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::atomic::AtomicBool;

use chainsim_tests::{assert_clean, bin, digest, faults, run_id, scratch_dir, text};
use serde_json::Value;

/// The example itself, compiled into this test too, for the in-process comparison.
#[allow(dead_code)] // its `main`
#[path = "../../../robot-agent/examples/random_walk.rs"]
mod random_walk;

const ROBOTS: u32 = 12;
const TICKS: u64 = 400;
const SEED: u64 = 4;

/// The example's binary, built with the workspace's binaries and features
/// ([`chainsim_tests::example`]), so that nothing else is rebuilt for it.
fn example() -> PathBuf {
    chainsim_tests::example("random_walk")
}

fn launch(args: &[String]) -> Output {
    Command::new(bin("launch"))
        .args(args)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .output()
        .expect("launch runs")
}

/// `launch run` of the example for every robot, with `extra` flags; returns the JSON result.
fn run(id: &str, agent: &Path, extra: &[&str]) -> Value {
    let json = scratch_dir("controllers").join(format!("{id}.json"));
    let mut args: Vec<String> = ["run", "--until", "never", "--quiet", "--no-latency"]
        .map(String::from)
        .to_vec();
    args.extend(["--robots".into(), ROBOTS.to_string()]);
    args.extend(["--seed".into(), SEED.to_string()]);
    args.extend(["--max-ticks".into(), TICKS.to_string()]);
    args.extend(["--run-id".into(), id.into()]);
    args.extend(["--json".into(), json.display().to_string()]);
    args.extend(["--agent-bin".into(), agent.display().to_string()]);
    args.extend(extra.iter().map(|s| s.to_string()));
    let out = launch(&args);
    assert!(
        out.status.success(),
        "launch {args:?} failed:\n{}",
        text(&out)
    );
    serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap()
}

/// The same run in this process, through the library's in-process runner.
fn in_process() -> String {
    let scenario =
        world::Scenario::load_or_default(None, &[format!("robots.count={ROBOTS}")]).unwrap();
    let config = world::run::session::SessionConfig {
        seed: SEED,
        max_ticks: TICKS,
        stop: world::run::session::StopRule::Never,
        on_failure: world::FailureMode::Inert,
        variant: world::run::Variant::Reference,
    };
    let stop = AtomicBool::new(false);
    robot_agent::inproc::run::<random_walk::RandomWalk>(&scenario, &config, None, &stop)
        .unwrap()
        .digest
}

#[test]
fn a_user_controller_runs_as_every_agent_and_survives_kills_with_respawn() {
    let agent = example();
    // Robot 3 killed on two ticks in a row (its second agent dies too), robot 8 later, and a
    // kill at tick 1, before any snapshot.
    let schedule = [
        "--kill",
        "3@150",
        "--kill",
        "3@151",
        "--kill",
        "8@300",
        "--kill",
        "5@1",
        "--respawn",
    ];
    let first = run_id("walk");
    let a = run(&first, &agent, &schedule);
    assert_clean(&first);
    assert_eq!(a["ticks"], TICKS);
    assert_eq!(a["failed_robots"], 0, "every killed robot was respawned");
    assert_eq!(
        faults(&a),
        vec![
            (1, 5, "respawned".into()),
            (150, 3, "respawned".into()),
            (151, 3, "respawned".into()),
            (300, 8, "respawned".into()),
        ]
    );
    let second = run_id("walk");
    let b = run(&second, &agent, &schedule);
    assert_clean(&second);
    assert_eq!(digest(&a), digest(&b), "the same run twice");
    assert_eq!(faults(&a), faults(&b));

    // A respawned robot continues bit for bit: the run equals the fault-free one, and that
    // equals the same controller in process.
    let quiet = run_id("walk");
    let free = run(&quiet, &agent, &[]);
    assert_clean(&quiet);
    assert_eq!(digest(&a), digest(&free), "respawns change nothing");
    assert_eq!(digest(&free), in_process(), "distributed equals in process");
    // And it is not the study's controller, which would mean --agent-bin was ignored.
    let chain = run_id("walk");
    let study = run(&chain, &bin("robot-agent"), &[]);
    assert_clean(&chain);
    assert_ne!(digest(&free), digest(&study));
}

/// An agent program of another protocol version (here the example announcing version 99) is
/// refused by the world, which names the reason; the run fails and leaves nothing.
#[test]
fn an_agent_program_of_another_protocol_version_is_refused() {
    let dir = scratch_dir("controllers");
    let wrapper = dir.join("random_walk_v99.sh");
    std::fs::write(
        &wrapper,
        format!(
            "#!/bin/sh\nexec '{}' --protocol-version 99 \"$@\"\n",
            example().display()
        ),
    )
    .unwrap();
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&wrapper, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    let id = run_id("wrongversion");
    let args: Vec<String> = [
        "run",
        "--robots",
        "2",
        "--max-ticks",
        "50",
        "--quiet",
        "--run-id",
        &id,
        "--agent-bin",
        wrapper.to_str().unwrap(),
    ]
    .map(String::from)
    .to_vec();
    let out = launch(&args);
    assert!(
        !out.status.success(),
        "a refused agent program ran:\n{}",
        text(&out)
    );
    let said = text(&out);
    let reason = format!(
        "the agent speaks protocol version 99, this world speaks {}",
        protocol::PROTOCOL_VERSION
    );
    assert!(
        said.contains("random_walk 1: error: the world refused robot 1") && said.contains(&reason),
        "the agent should print the world's reason, said:\n{said}"
    );
    // The refused agent exits, which stops the run at once (no join timeout), with the
    // agent's last words: the world's reason.
    assert!(
        said.contains("robot 1's agent")
            && said.contains("exited before it joined the run (exit status: 2)")
            && said.contains("its last words: the world refused robot 1"),
        "the launcher should name the refused robot and why, said:\n{said}"
    );
    assert_clean(&id);
}

/// A path that is no program is refused before anything starts, naming the flag.
#[test]
fn an_agent_bin_that_is_not_a_program_is_refused_by_name() {
    let id = run_id("notaprogram");
    let readme = Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml");
    for bad in [readme.as_path(), Path::new("/nonexistent/agent")] {
        let args: Vec<String> = ["run", "--run-id", &id, "--agent-bin", bad.to_str().unwrap()]
            .map(String::from)
            .to_vec();
        let out = launch(&args);
        assert_eq!(out.status.code(), Some(2), "{}", text(&out));
        let said = String::from_utf8_lossy(&out.stderr);
        assert!(
            said.contains("--agent-bin") && said.contains(bad.to_str().unwrap()),
            "{said}"
        );
    }
    let out = launch(&[
        "run".into(),
        "--transport".into(),
        "inproc".into(),
        "--agent-bin".into(),
        example().display().to_string(),
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    assert!(text(&out).contains("--transport shm"), "{}", text(&out));
    assert_clean(&id);
}
