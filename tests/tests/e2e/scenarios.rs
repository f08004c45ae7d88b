//! The scenarios shipped in `scenarios/` are real arenas: each one runs to completion in
//! process and gives the same digest when every robot is its own agent process.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use chainsim_tests::{bin, leftover_files, leftover_processes, run_id, text};
use serde_json::Value;

fn shipped() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("scenarios/")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
}

fn run(scenario: &Path, transport: &str, run: &str) -> Value {
    let json = std::env::temp_dir().join(format!("{run}-{transport}.json"));
    let out = Command::new(bin("launch"))
        .args(["run", "--quiet", "--no-latency", "--seed", "1"])
        .args([
            "--max-ticks",
            "20000",
            "--transport",
            transport,
            "--run-id",
            run,
        ])
        .arg("--scenario")
        .arg(scenario)
        .arg("--json")
        .arg(&json)
        .stdin(Stdio::null())
        .output()
        .expect("launch runs");
    assert!(
        out.status.success(),
        "{}: {}",
        scenario.display(),
        text(&out)
    );
    let v = serde_json::from_str(&std::fs::read_to_string(&json).expect("result")).unwrap();
    let _ = std::fs::remove_file(&json);
    v
}

#[test]
fn every_shipped_scenario_loads() {
    let files = shipped();
    assert!(files.len() >= 2, "scenarios/ holds {files:?}");
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        world::Scenario::from_toml_str(&text, &f.display().to_string(), &[])
            .unwrap_or_else(|e| panic!("{e}"));
    }
}

/// The small second arena completes, and its distributed run is the in-process one.
#[test]
fn the_doorway_arena_completes_with_the_same_digest_in_both_transports() {
    let scenario = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/doorway.toml");
    let id = run_id("doorway");
    let inproc = run(&scenario, "inproc", &id);
    assert_eq!(inproc["completed"], true, "{inproc}");
    let shm = run(&scenario, "shm", &id);
    assert_eq!(shm["digest"], inproc["digest"]);
    assert_eq!(shm["ticks"], inproc["ticks"]);
    assert!(leftover_files(&id).is_empty(), "{:?}", leftover_files(&id));
    assert!(leftover_processes(&id).is_empty());
}

/// A scenario whose experiment is `none` runs to its tick limit in both transports, with
/// real agent processes in one, to the same digest, and its result shows no chain figure.
#[test]
fn the_experiment_none_runs_to_its_limit_with_the_same_digest_in_both_transports() {
    let id = run_id("none");
    let run = |transport: &str| {
        let json = std::env::temp_dir().join(format!("{id}-{transport}.json"));
        let out = Command::new(bin("launch"))
            .args(["run", "--no-latency", "--seed", "3", "--robots", "12"])
            .args(["--max-ticks", "400", "--set", "experiment=none"])
            .args(["--transport", transport, "--run-id", &id])
            .arg("--json")
            .arg(&json)
            .stdin(Stdio::null())
            .output()
            .expect("launch runs");
        assert!(out.status.success(), "{transport}: {}", text(&out));
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        let v: Value =
            serde_json::from_str(&std::fs::read_to_string(&json).expect("result")).unwrap();
        let _ = std::fs::remove_file(&json);
        (v, stdout)
    };
    let (inproc, shown) = run("inproc");
    assert_eq!(inproc["experiment"], "none", "{inproc}");
    assert_eq!(inproc["ticks"], 400, "{inproc}");
    assert_eq!(inproc["completed"], false);
    assert_eq!(inproc["completion_tick"], Value::Null);
    assert!(shown.contains("ran after 400 ticks ("), "{shown}");
    assert!(
        shown.contains("experiment                 none (no metric)"),
        "{shown}"
    );
    assert!(
        !shown.contains("completion") && !shown.contains("in chain"),
        "{shown}"
    );
    let (shm, _) = run("shm");
    assert_eq!(shm["experiment"], "none", "{shm}");
    assert_eq!(shm["ticks"], 400);
    assert_eq!(shm["digest"], inproc["digest"]);
    assert!(leftover_files(&id).is_empty(), "{:?}", leftover_files(&id));
    assert!(leftover_processes(&id).is_empty());
}

/// ARGoS's sensor noise on the built-in scenario's devices (proximity, ground, range and
/// bearing) and the wheels' actuator noise (its table made by `--set`): the noisy run is the
/// same in process and with an agent process per robot, as each robot's draws come from its
/// own seeded stream, and it is not the noise-free run.
#[test]
fn a_noisy_run_gives_the_same_digest_in_both_transports() {
    let id = run_id("noise");
    let run = |transport: &str, noisy: bool| {
        let json = std::env::temp_dir().join(format!("{id}-{transport}-{noisy}.json"));
        let mut c = Command::new(bin("launch"));
        c.args([
            "run",
            "--quiet",
            "--no-latency",
            "--seed",
            "5",
            "--robots",
            "6",
        ])
        .args(["--max-ticks", "300", "--until", "never"])
        .args(["--transport", transport, "--run-id", &id]);
        if noisy {
            for set in [
                "proximity.noise_level=0.05",
                "ground.noise_level=0.1",
                "rab.noise_std_dev=0.02",
                "rab.packet_drop_prob=0.2",
                "wheels.bias_stddev=[0.01,0.01]",
                "wheels.factor_stddev=[0.1,0.1]",
            ] {
                c.args(["--set", set]);
            }
        }
        let out = c
            .arg("--json")
            .arg(&json)
            .stdin(Stdio::null())
            .output()
            .expect("launch runs");
        assert!(out.status.success(), "{transport}: {}", text(&out));
        let v: Value =
            serde_json::from_str(&std::fs::read_to_string(&json).expect("result")).unwrap();
        let _ = std::fs::remove_file(&json);
        v
    };
    let inproc = run("inproc", true);
    let shm = run("shm", true);
    assert_eq!(shm["digest"], inproc["digest"], "agents vs in process");
    let quiet = run("inproc", false);
    assert_ne!(
        quiet["digest"], inproc["digest"],
        "the noise changed nothing"
    );
    assert!(leftover_files(&id).is_empty(), "{:?}", leftover_files(&id));
    assert!(leftover_processes(&id).is_empty());
}
