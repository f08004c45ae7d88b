//! Latency measurement end to end, with real processes: measuring never changes the
//! run, the summary holds one sample per live agent per tick, and its files are written and
//! parse with every field.

use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

use chainsim_tests::{
    bin, leftover_files, leftover_processes, run_id, scratch_dir, spec, start_world, text,
};
use serde_json::Value;

fn scratch() -> PathBuf {
    scratch_dir("latency")
}

/// One `launch run` over shm; returns its output and result JSON.
fn run(run: &str, robots: u32, ticks: u64, extra: &[&str]) -> (Output, Value) {
    let json = scratch().join(format!("{run}.json"));
    let out = Command::new(bin("launch"))
        .args(["run", "--transport", "shm", "--until", "never", "--quiet"])
        .args(["--robots", &robots.to_string()])
        .args(["--max-ticks", &ticks.to_string()])
        .args(["--seed", "3", "--run-id", run])
        .arg("--json")
        .arg(&json)
        .args(extra)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert!(out.status.success(), "launch run failed:\n{}", text(&out));
    let v = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!(leftover_files(run).is_empty(), "{:?}", leftover_files(run));
    assert!(leftover_processes(run).is_empty());
    (out, v)
}

#[test]
fn measuring_does_not_change_the_digest_and_counts_one_sample_per_agent_per_tick() {
    let (robots, ticks) = (6u32, 800u64);
    let off = run_id("latencyoff");
    let on = run_id("latencyon");
    let out_dir = scratch().join(format!("{on}-files"));
    let _ = std::fs::remove_dir_all(&out_dir);
    let (plain_out, plain) = run(&off, robots, ticks, &["--no-latency"]);
    let (measured_out, measured) = run(
        &on,
        robots,
        ticks,
        &["--latency", "--latency-out", out_dir.to_str().unwrap()],
    );
    assert_eq!(plain["digest"], measured["digest"]);
    assert_eq!(plain["ticks"], measured["ticks"]);
    assert!(!text(&plain_out).contains("latency ("));
    let printed = text(&measured_out);
    assert!(
        printed.contains("barrier") && printed.contains("slowest agents"),
        "{printed}"
    );

    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("latency.json")).unwrap())
            .unwrap();
    // The session exchanges after every tick, the last included.
    let exchanges = ticks;
    assert_eq!(summary["ticks"], exchanges);
    assert_eq!(summary["samples"], exchanges * robots as u64);
    assert_eq!(summary["robots"], robots);
    for key in ["transport", "metrics", "agents", "slowest"] {
        assert!(summary.get(key).is_some(), "missing {key}");
    }
    for m in summary["metrics"].as_array().unwrap() {
        let name = m["metric"].as_str().unwrap();
        let expect = match name {
            "barrier" => exchanges,
            "world_step" => exchanges - 1,
            _ => exchanges * robots as u64,
        };
        assert_eq!(m["count"], expect, "{name}");
        for key in ["p50_us", "p90_us", "p99_us", "p999_us", "max_us", "cdf"] {
            assert!(m.get(key).is_some(), "{name} lacks {key}");
        }
        assert!(m["p50_us"].as_f64().unwrap() <= m["max_us"].as_f64().unwrap());
    }
    let agents = summary["agents"].as_array().unwrap();
    assert_eq!(agents.len(), robots as usize);
    for a in agents {
        assert_eq!(a["samples"], exchanges);
        for m in ["round_trip", "compute", "transport", "wake", "answer"] {
            assert_eq!(a[m]["count"], exchanges, "robot {} {m}", a["robot"]);
        }
    }
    let csv = std::fs::read_to_string(out_dir.join("latency.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 7 + robots as usize * 5);
    let svg = std::fs::read_to_string(out_dir.join("latency.svg")).unwrap();
    assert!(svg.starts_with("<svg"));
}

/// `launch bench` end to end at toy sizes: every configuration of every count is measured and
/// reported, the distributed runs agree with the in-process one, the lockstep alone simulates
/// nothing, and no run leaves a process or a file behind.
#[test]
fn bench_measures_every_configuration_side_by_side() {
    let json = scratch().join("bench.json");
    let svg = scratch().join("bench.svg");
    let _ = std::fs::remove_file(&svg);
    let child = Command::new(bin("launch"))
        .args(["bench", "--robot-counts", "3,6", "--ticks", "300", "--json"])
        .arg(&json)
        .arg("--svg")
        .arg(&svg)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The bench names its runs after its own pid (`r<pid>-...`).
    let runs = format!("r{}-", child.id());
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "launch bench failed:\n{}", text(&out));
    let printed = text(&out);
    assert!(
        printed.contains("lockstep alone / distributed"),
        "{printed}"
    );
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let cells = v["cells"].as_array().unwrap();
    let configs = ["in_process", "distributed", "ipc_floor", "bare"];
    assert_eq!(cells.len(), 2 * configs.len(), "{cells:?}");
    for robots in [3, 6] {
        for config in configs {
            let c = cells
                .iter()
                .find(|c| c["robots"] == robots && c["config"] == config)
                .unwrap_or_else(|| panic!("no {config} cell for {robots} robots"));
            assert!(c["ticks_per_s"].as_f64().unwrap() > 0.0, "{c}");
            // Nothing is simulated in the lockstep alone; everything else simulates the same.
            assert_eq!(c["digest"] == "", config == "bare", "{c}");
        }
        let r = v["ratios"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["robots"] == robots)
            .unwrap();
        assert_eq!(r["digests_agree"], true, "{r}");
        assert!(r["bare_over_full"].as_f64().unwrap() > 0.0, "{r}");
    }
    assert_eq!(v["scaling"].as_array().unwrap().len(), configs.len());
    let drawn = std::fs::read_to_string(&svg).unwrap();
    assert!(
        drawn.starts_with("<svg"),
        "{}",
        &drawn[..drawn.len().min(200)]
    );
    for name in ["in-process", "lockstep alone", "4,000 ticks/s"] {
        assert!(drawn.contains(name), "the plot lacks {name}");
    }
    assert!(
        leftover_files(&runs).is_empty(),
        "{:?}",
        leftover_files(&runs)
    );
    assert!(leftover_processes(&runs).is_empty());
}

/// A bare world runs no world, so it has nothing to inject faults into: refused, by name,
/// by the launcher and by a world handed such a spec.
#[test]
fn a_bare_world_refuses_faults() {
    let run = run_id("barefaults");
    let refused = Command::new(bin("launch"))
        .args(["spec", "--robots", "2", "--bare", "--kill", "1@5"])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert!(!refused.status.success());
    assert!(text(&refused).contains("--bare"), "{}", text(&refused));
    let mut spec: Value = serde_json::from_str(&spec(&["--robots", "2", "--bare"])).unwrap();
    spec["faults"]["kills"] = serde_json::json!([{"tick": 5, "robot": 1}]);
    let out = start_world(&run, &spec.to_string())
        .wait_with_output()
        .unwrap();
    assert!(!out.status.success());
    let printed = text(&out);
    assert!(
        printed.contains("--bare") && printed.contains("fault"),
        "{printed}"
    );
    assert!(
        leftover_files(&run).is_empty(),
        "{:?}",
        leftover_files(&run)
    );
}
