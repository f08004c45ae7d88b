//! `launch batch` and `launch report` end to end with the real binary: a small batch is
//! interrupted, damaged the way a crash damages it, resumed, and reported; the files must
//! agree with each other and hold every run exactly once.

use std::collections::{BTreeMap, BTreeSet};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use chainsim_tests::{bin, run_id};
use serde_json::Value;

const SEEDS: &str = "1,2,3,4";
const N_SEEDS: usize = 4;

fn out_dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("chainsim-{}", run_id(test)));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn batch_args(dir: &Path) -> Vec<String> {
    [
        "batch",
        "--seeds",
        SEEDS,
        "--jobs",
        "2",
        "--transport",
        "inproc",
        "--robots",
        "10",
        "--max-ticks",
        "2000",
        "--out",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([dir.display().to_string()])
    .collect()
}

fn launch(args: &[String]) -> Output {
    let out = Command::new(bin("launch"))
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("launch runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "launch panicked:\n{stderr}");
    out
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn jsonl(dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("runs.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).expect("each line of runs.jsonl is a JSON object"))
        .collect()
}

/// runs.csv as seed -> column -> cell (the batch writes no quoted fields).
fn csv(dir: &Path) -> (Vec<String>, Vec<BTreeMap<String, String>>) {
    let text = std::fs::read_to_string(dir.join("runs.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            assert_eq!(cells.len(), header.len(), "csv row {l:?}");
            header
                .iter()
                .cloned()
                .zip(cells.iter().map(|c| c.to_string()))
                .collect()
        })
        .collect();
    (header, rows)
}

fn seeds_of(rows: &[Value]) -> Vec<u64> {
    rows.iter().map(|r| r["seed"].as_u64().unwrap()).collect()
}

fn assert_no_duplicates(seeds: &[u64]) {
    let set: BTreeSet<_> = seeds.iter().collect();
    assert_eq!(set.len(), seeds.len(), "duplicate runs: {seeds:?}");
}

#[test]
fn a_batch_is_interrupted_resumed_and_reported() {
    let dir = out_dir("batch");
    let args = batch_args(&dir);

    // Interrupted after the first recorded run (the hidden flag acts as a first Ctrl-C):
    // the run in flight on the other job finishes and is recorded too, nothing else starts.
    let mut first = args.clone();
    first.extend(["--stop-after".into(), "1".into()]);
    let o = launch(&first);
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    let rows = jsonl(&dir);
    assert!(
        (1..N_SEEDS).contains(&rows.len()),
        "{} runs after an interrupt",
        rows.len()
    );
    assert_no_duplicates(&seeds_of(&rows));
    assert!(rows.iter().all(|r| r["interrupted"] == false));

    // A crash in the middle of an append leaves half a line; it must be tolerated, and the
    // run it held done again. The half line is a copy of a real record, so if it were counted
    // it would show up as a duplicate.
    let whole = std::fs::read_to_string(dir.join("runs.jsonl")).unwrap();
    let first_line = whole.lines().next().unwrap();
    let mut f = std::fs::OpenOptions::new()
        .append(true)
        .open(dir.join("runs.jsonl"))
        .unwrap();
    f.write_all(&first_line.as_bytes()[..first_line.len() / 2])
        .unwrap();
    drop(f);

    // Other parameters in the same folder are refused, naming what differs.
    let mut other = args.clone();
    let at = other.iter().position(|a| a == "--max-ticks").unwrap();
    other[at + 1] = "1500".into();
    let o = launch(&other);
    assert_ne!(o.status.code(), Some(0));
    let e = stderr(&o);
    assert!(
        e.contains("different parameters") && e.contains("max_ticks"),
        "{e}"
    );

    // The same command resumes and finishes.
    let o = launch(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("resuming"), "{}", stderr(&o));
    let rows = jsonl(&dir);
    let mut seeds = seeds_of(&rows);
    assert_no_duplicates(&seeds);
    seeds.sort();
    assert_eq!(seeds, [1, 2, 3, 4]);

    // Once more: nothing left to do, nothing added.
    let o = launch(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(jsonl(&dir).len(), N_SEEDS);

    // The CSV holds the same runs with the same figures.
    let (header, csv_rows) = csv(&dir);
    for col in [
        "seed",
        "completed",
        "completion_tick",
        "connected_completion_tick",
        "first_target_tick",
        "robots_in_chain",
        "failed_robots",
        "wall_s",
        "digest",
    ] {
        assert!(
            header.iter().any(|h| h == col),
            "no {col} column in {header:?}"
        );
    }
    assert_eq!(csv_rows.len(), N_SEEDS);
    let by_seed: BTreeMap<u64, &Value> = rows
        .iter()
        .map(|r| (r["seed"].as_u64().unwrap(), r))
        .collect();
    for c in &csv_rows {
        let j = by_seed[&c["seed"].parse::<u64>().unwrap()];
        assert_eq!(c["digest"], j["digest"].as_str().unwrap());
        assert_eq!(c["completed"], j["completed"].to_string());
        assert_eq!(c["robots_in_chain"], j["robots_in_chain"].to_string());
        let tick = |v: &Value| v.as_u64().map_or(String::new(), |t| t.to_string());
        assert_eq!(c["completion_tick"], tick(&j["completion_tick"]));
        assert_eq!(c["first_target_tick"], tick(&j["first_target_tick"]));
    }
    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("batch.json")).unwrap()).unwrap();
    assert_eq!(manifest["params"]["max_ticks"], 2000);
    assert_eq!(manifest["sessions"].as_array().unwrap().len(), 3);

    // The report counts every run, censored ones included, and draws every figure.
    let o = launch(&["report".into(), dir.display().to_string()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["rows"], N_SEEDS);
    assert_eq!(report["missing_runs"], 0);
    let completed = rows.iter().filter(|r| r["completed"] == true).count();
    for m in report["metrics"].as_array().unwrap() {
        assert_eq!(m["runs"], N_SEEDS, "{m}");
        let (obs, cens) = (
            m["observed"].as_u64().unwrap(),
            m["censored"].as_u64().unwrap(),
        );
        assert_eq!(obs + cens, N_SEEDS as u64, "{m}");
    }
    assert_eq!(report["metrics"][1]["observed"], completed);
    assert_eq!(report["correlation"]["pairs"], completed);
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(md.contains("## Compared with the study"), "{md}");
    assert!(
        md.contains(&format!(
            "| Completion time (ticks) | {N_SEEDS} | {completed} |"
        )),
        "{md}"
    );
    for plot in [
        "hist_robots_in_chain",
        "ecdf_robots_in_chain",
        "hist_completion_tick",
        "ecdf_completion_tick",
        "hist_connected_completion_tick",
        "ecdf_connected_completion_tick",
        "hist_first_target_tick",
        "ecdf_first_target_tick",
        "scatter_chain_vs_completion",
    ] {
        let p = dir.join("plots").join(format!("{plot}.svg"));
        let svg = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert!(
            svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
            "{plot}"
        );
        assert!(
            md.contains(&format!("plots/{plot}.svg")),
            "report.md links {plot}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_signal_stops_a_batch_without_recording_partial_runs() {
    let dir = out_dir("signal");
    let mut args = batch_args(&dir);
    let at = args.iter().position(|a| a == "--seeds").unwrap();
    args[at + 1] = "11,12,13,14,15,16".into();
    let at = args.iter().position(|a| a == "--jobs").unwrap();
    args[at + 1] = "1".into();
    let mut child = Command::new(bin("launch"))
        .args(&args)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(300);
    while std::fs::read_to_string(dir.join("runs.jsonl")).map_or(true, |s| s.lines().count() == 0) {
        assert!(Instant::now() < deadline, "no run recorded in 300 s");
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    // Two signals: stop launching, then abandon the run in flight.
    for _ in 0..2 {
        let _ = Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status();
        std::thread::sleep(Duration::from_millis(50));
    }
    let out = child.wait_with_output().unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(!e.contains("panicked"), "{e}");
    let rows = jsonl(&dir);
    assert_no_duplicates(&seeds_of(&rows));
    assert!(
        rows.iter().all(|r| r["interrupted"] == false),
        "a partial run was recorded"
    );
    if rows.len() < 6 {
        assert_eq!(out.status.code(), Some(130), "{e}");
    }
    // And it resumes to the full set.
    let o = launch(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let mut seeds = seeds_of(&jsonl(&dir));
    seeds.sort();
    assert_eq!(seeds, [11, 12, 13, 14, 15, 16]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_sweep_reports_each_value() {
    let dir = out_dir("sweep");
    let args: Vec<String> = [
        "batch",
        "--seeds",
        "1,2",
        "--jobs",
        "2",
        "--max-ticks",
        "1000",
        "--sweep",
        "robots=6,10",
        "--out",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([dir.display().to_string()])
    .collect();
    let o = launch(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let rows = jsonl(&dir);
    let keys: BTreeSet<(u64, u64)> = rows
        .iter()
        .map(|r| {
            (
                r["sweep_value"].as_f64().unwrap() as u64,
                r["seed"].as_u64().unwrap(),
            )
        })
        .collect();
    assert_eq!(keys, BTreeSet::from([(6, 1), (6, 2), (10, 1), (10, 2)]));
    assert!(
        rows.iter()
            .all(|r| r["robots"].as_u64() == r["sweep_value"].as_f64().map(|v| v as u64))
    );
    let o = launch(&["report".into(), dir.display().to_string()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(md.contains("## Sweep of `robots.count`"), "{md}");
    for plot in [
        "sweep_robots_in_chain",
        "sweep_completion_tick",
        "sweep_completion_fraction",
        "sweep_ecdf_completion_tick",
    ] {
        assert!(
            dir.join("plots").join(format!("{plot}.svg")).exists(),
            "{plot}"
        );
    }
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    let points = report["sweep"]["points"].as_array().unwrap();
    assert_eq!(points.len(), 2);
    assert!(points.iter().all(|p| p["runs"] == 2));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_folders_and_files_are_clear_errors() {
    let o = launch(&["report".into(), "/nonexistent/chainsim-batch".into()]);
    assert_ne!(o.status.code(), Some(0));
    assert!(
        stderr(&o).contains("no such batch folder"),
        "{}",
        stderr(&o)
    );

    // A damaged line that is not the last one is not a crash's leftover: refuse, naming it.
    let dir = out_dir("damaged");
    std::fs::create_dir_all(&dir).unwrap();
    let manifest = r#"{"format":1,"params":{"scenario_digest":"x","scenario_name":"landmarks","overrides":[],"robots":null,"variant":"reference","max_ticks":100,"until":"completion","on_failure":"inert","transport":"inproc","sweep_key":null,"sweep_scales_d_chain":false},"scenario_file":null,"seeds":[1,2],"sweep_values":[],"sessions":[]}"#;
    std::fs::write(dir.join("batch.json"), manifest).unwrap();
    let row = r#"{"sweep_value":null,"seed":1,"completed":false,"completion_tick":null,"connected_completion_tick":null,"first_target_tick":null,"robots_in_chain":0,"failed_robots":0,"ticks":100,"max_ticks":100,"robots":10,"wall_s":0.1,"digest":"d","transport":"inproc"}"#;
    std::fs::write(
        dir.join("runs.jsonl"),
        format!("{row}\n{{\"seed\": tru\n{row}\n"),
    )
    .unwrap();
    let o = launch(&["report".into(), dir.display().to_string()]);
    assert_ne!(o.status.code(), Some(0));
    assert!(stderr(&o).contains("runs.jsonl, line 2"), "{}", stderr(&o));

    // A folder that is not a batch (no manifest) is refused by batch, not overwritten.
    std::fs::remove_file(dir.join("batch.json")).unwrap();
    let o = launch(&batch_args(&dir));
    assert_ne!(o.status.code(), Some(0));
    assert!(stderr(&o).contains("no batch.json"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The in-process run is the oracle: a distributed batch of the same runs must record the
/// same digests, and `launch report --against` must say so.
#[test]
fn shm_and_inproc_batches_record_the_same_digests() {
    let inproc = out_dir("against-inproc");
    let shm = out_dir("against-shm");
    let args = |dir: &Path, transport: &str| -> Vec<String> {
        [
            "batch",
            "--seeds",
            "1,2",
            "--jobs",
            "2",
            "--robots",
            "10",
            "--max-ticks",
            "600",
            "--transport",
            transport,
            "--out",
        ]
        .iter()
        .map(|s| s.to_string())
        .chain([dir.display().to_string()])
        .collect()
    };
    let o = launch(&args(&inproc, "inproc"));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = launch(&args(&shm, "shm"));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(jsonl(&shm).iter().all(|r| r["transport"] == "shm"));
    let o = launch(&[
        "report".into(),
        shm.display().to_string(),
        "--against".into(),
        inproc.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(shm.join("report.json")).unwrap()).unwrap();
    let d = &report["digests"];
    assert_eq!(d["common_runs"], 2, "{d}");
    assert_eq!(d["equal"], 2, "{d}");
    assert!(d["parameter_differences"].is_null(), "{d}");
    let md = std::fs::read_to_string(shm.join("report.md")).unwrap();
    assert!(md.contains("identical bit for bit"), "{md}");

    // A folder of other runs is compared too, and the difference is stated, not hidden.
    let mut other = args(&out_dir("against-other"), "inproc");
    let at = other.iter().position(|a| a == "--max-ticks").unwrap();
    other[at + 1] = "300".into();
    let other_dir = PathBuf::from(other.last().unwrap());
    let o = launch(&other);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = launch(&[
        "report".into(),
        inproc.display().to_string(),
        "--against".into(),
        other_dir.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let md = std::fs::read_to_string(inproc.join("report.md")).unwrap();
    assert!(md.contains("differ in more than the transport"), "{md}");
    for d in [inproc, shm, other_dir] {
        let _ = std::fs::remove_dir_all(d);
    }
}
