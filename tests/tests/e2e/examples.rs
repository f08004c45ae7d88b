//! The example experiments of `scenarios/examples/` (phototaxis, obstacle avoidance,
//! aggregation on a floor the loop functions paint), each an ARGoS file with a Lua controller
//! and a Lua loop-functions script: `launch run --argos FILE` in process and with one agent
//! process per robot is the same run, and gives the metrics and digest of its `expected.txt`.
//! A loop-functions script that fails stops the run with an error naming its file and line,
//! and the rows written before are kept.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use chainsim_tests::{assert_clean, bin, digest, run_id, scratch_dir, text};
use serde_json::Value;

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/examples")
}

/// `launch run --argos FILE` from `folder` on `transport`: its output and JSON result.
fn run(folder: &Path, file: &str, transport: &str, id: &str) -> (Output, Option<Value>) {
    let json = scratch_dir("examples").join(format!("{id}-{transport}.json"));
    let _ = std::fs::remove_file(&json);
    let mut args: Vec<String> = ["run", "--argos", file, "--transport", transport, "--json"]
        .map(String::from)
        .to_vec();
    args.push(json.display().to_string());
    if transport == "shm" {
        args.extend(["--run-id".into(), id.to_string(), "--quiet".into()]);
    }
    let out = Command::new(bin("launch"))
        .args(&args)
        .current_dir(folder)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .output()
        .expect("launch runs");
    let result = std::fs::read_to_string(&json)
        .ok()
        .map(|t| serde_json::from_str(&t).expect("the result is JSON"));
    (out, result)
}

/// `expected.txt`: `ticks N`, `digest HEX` and `metric NAME VALUE` lines.
struct Expected {
    ticks: u64,
    digest: String,
    metrics: BTreeMap<String, f64>,
}

fn expected(folder: &Path) -> Expected {
    let path = folder.join("expected.txt");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut e = Expected {
        ticks: 0,
        digest: String::new(),
        metrics: BTreeMap::new(),
    };
    for line in text
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
    {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words[..] {
            ["ticks", n] => e.ticks = n.parse().unwrap(),
            ["digest", d] => e.digest = d.to_string(),
            ["metric", name, v] => {
                e.metrics.insert(name.to_string(), v.parse().unwrap());
            }
            _ => panic!("{}: a line of no known kind: {line:?}", path.display()),
        }
    }
    e
}

fn metrics(r: &Value) -> BTreeMap<String, f64> {
    r["loop_functions"]["metrics"]
        .as_object()
        .expect("loop functions' metrics")
        .iter()
        .map(|(k, v)| (k.clone(), v.as_f64().unwrap()))
        .collect()
}

fn check_example(name: &str) {
    let folder = examples().join(name);
    let file = format!("{name}.argos");
    let id = run_id(&format!("ex{name}"));
    let (out_in, inproc) = run(&folder, &file, "inproc", &id);
    assert!(
        out_in.status.success(),
        "{name} in process:\n{}",
        text(&out_in)
    );
    let (out_shm, shm) = run(&folder, &file, "shm", &id);
    assert!(
        out_shm.status.success(),
        "{name} with agents:\n{}",
        text(&out_shm)
    );
    assert_clean(&id);
    let (inproc, shm) = (inproc.unwrap(), shm.unwrap());
    let e = expected(&folder);
    assert_eq!(
        digest(&inproc),
        digest(&shm),
        "{name}: the same run in both"
    );
    assert_eq!(metrics(&inproc), metrics(&shm), "{name}");
    assert_eq!(
        inproc["loop_functions"]["rows"], shm["loop_functions"]["rows"],
        "{name}"
    );
    assert_eq!(
        (inproc["ticks"].as_u64().unwrap(), digest(&inproc)),
        (e.ticks, e.digest.as_str()),
        "{name}: ticks and digest of expected.txt"
    );
    assert_eq!(
        metrics(&inproc),
        e.metrics,
        "{name}: metrics of expected.txt"
    );
}

#[test]
fn phototaxis_runs_as_expected_in_both_transports() {
    check_example("phototaxis");
}

#[test]
fn obstacle_avoidance_runs_as_expected_in_both_transports() {
    check_example("obstacle_avoidance");
}

#[test]
fn aggregation_on_a_painted_floor_runs_as_expected_in_both_transports() {
    check_example("aggregation");
}

/// The aggregation example with a loop-functions script that fails at tick 5: the run stops
/// there with an error naming the script and its line, and the JSON result holds the rows of
/// ticks 1 to 4.
#[test]
fn a_failing_loop_functions_script_is_named_and_the_rows_kept() {
    let dir = scratch_dir("examples").join("failing");
    std::fs::create_dir_all(&dir).unwrap();
    let src = examples().join("aggregation");
    for f in ["aggregation.argos", "aggregate.lua"] {
        std::fs::copy(src.join(f), dir.join(f)).unwrap();
    }
    std::fs::write(
        dir.join("loop.lua"),
        "function post_step()\n  output.row{t = loop.tick}\n  if loop.tick == 5 then\n    local r = loop.robot(99)\n  end\nend\n",
    )
    .unwrap();
    let (out, result) = run(&dir, "aggregation.argos", "inproc", &run_id("exfail"));
    let said = text(&out);
    assert!(!out.status.success(), "{said}");
    assert!(
        said.contains("loop.lua:4:") && said.contains("robot 99 does not exist"),
        "{said}"
    );
    let r = result.expect("the result is written");
    assert_eq!(r["ticks"].as_u64(), Some(5), "{r}");
    assert_eq!(r["loop_functions"]["rows"].as_array().unwrap().len(), 4);
    assert_eq!(r["loop_functions"]["fault"]["tick"].as_u64(), Some(5));
}
