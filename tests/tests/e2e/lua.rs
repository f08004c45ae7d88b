//! ARGoS Lua controllers end to end, with real processes: `launch run --lua` in process and
//! with one agent process per robot, the answers to broken scripts, faults, and
//! `launch run --argos`. The scripts are the tests' own (`tests/data/lua/`); the launcher
//! runs from that folder, as ARGoS runs from the experiment's, so `dofile` finds their
//! helpers. Each test uses its own run id and checks that nothing of its runs is left.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use chainsim_tests::{assert_clean, bin, digest, faults, run_id, scratch_dir, text};
use serde_json::Value;

pub(super) const ROBOTS: &str = "6";

/// wander.lua's robot 4 enters an endless loop at its step 10.
pub(super) const LOOP_AT_10: [&str; 6] = [
    "--set",
    "lua.params.fail=loop",
    "--set",
    "lua.params.victim=4",
    "--set",
    "lua.params.at=10",
];

pub(super) fn data(folder: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join(folder)
}

pub(super) fn launch(args: &[String]) -> Output {
    Command::new(bin("launch"))
        .args(args)
        .current_dir(data("lua"))
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .output()
        .expect("launch runs")
}

/// The arguments of a short run of `script` (in `tests/data/lua/`) on `transport`.
pub(super) fn args(
    transport: &str,
    run: &str,
    script: &str,
    ticks: u64,
    extra: &[&str],
) -> Vec<String> {
    let json = scratch_dir("lua").join(format!("{run}-{transport}.json"));
    let mut a: Vec<String> = [
        "run",
        "--lua",
        script,
        "--transport",
        transport,
        "--until",
        "never",
    ]
    .map(String::from)
    .to_vec();
    for (flag, default) in [("--seed", "3"), ("--robots", ROBOTS)] {
        if !extra.contains(&flag) {
            a.extend([flag.into(), default.into()]);
        }
    }
    a.extend(["--max-ticks".into(), ticks.to_string()]);
    a.extend(["--json".into(), json.display().to_string()]);
    if transport == "shm" {
        a.extend(["--run-id".into(), run.into(), "--quiet".into()]);
    }
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

/// One run that must succeed; its JSON result.
pub(super) fn run(transport: &str, run: &str, script: &str, ticks: u64, extra: &[&str]) -> Value {
    let a = args(transport, run, script, ticks, extra);
    let out = launch(&a);
    assert!(out.status.success(), "launch {a:?} failed:\n{}", text(&out));
    let json = a[a.iter().position(|x| x == "--json").unwrap() + 1].clone();
    serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap()
}

fn detail(r: &Value, robot: u64) -> String {
    r["faults"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["robot"] == robot)
        .and_then(|f| f["detail"].as_str())
        .unwrap_or_else(|| panic!("no fault detail for robot {robot}: {r}"))
        .to_string()
}

/// The script that touches the whole API runs the same in process (on worker threads) and
/// with one agent per robot, bit for bit; another seed is another run.
#[test]
fn in_process_and_distributed_digests_agree() {
    let id = run_id("luadigest");
    let shm = run("shm", &id, "wander.lua", 300, &[]);
    assert_clean(&id);
    let inproc = run("inproc", &id, "wander.lua", 300, &[]);
    assert_eq!(shm["ticks"], 300);
    assert_eq!(shm["failed_robots"], 0, "{shm}");
    assert_eq!(digest(&shm), digest(&inproc));
    let other = run("inproc", &id, "wander.lua", 300, &["--seed", "4"]);
    assert_ne!(digest(&other), digest(&inproc));
}

/// A script that does not parse is refused before anything starts, naming file and line.
#[test]
fn a_syntax_error_is_refused_before_the_run() {
    let id = run_id("luasyntax");
    let a = args("shm", &id, "syntax_error.lua", 50, &[]);
    let out = launch(&a);
    assert!(!out.status.success(), "accepted:\n{}", text(&out));
    let all = text(&out);
    assert!(all.contains("syntax_error.lua:5:"), "{all}");
    assert!(all.contains("does not load"), "{all}");
    assert_clean(&id);
}

/// A runtime error in `step` fails that robot at that tick, its traceback in the fault log,
/// and the run goes on: the same in both transports.
#[test]
fn a_runtime_error_fails_one_robot_with_its_traceback() {
    let id = run_id("luaerror");
    let fail = [
        "--set",
        "lua.params.fail=error",
        "--set",
        "lua.params.victim=2",
        "--set",
        "lua.params.at=20",
    ];
    let shm = run("shm", &id, "wander.lua", 60, &fail);
    assert_clean(&id);
    let inproc = run("inproc", &id, "wander.lua", 60, &fail);
    for r in [&shm, &inproc] {
        assert_eq!(faults(r), vec![(20, 2, "died".to_string())], "{r}");
        assert_eq!(r["ticks"], 60);
        let d = detail(r, 2);
        assert!(d.contains("tick 20"), "{d}");
        assert!(d.contains("wander.lua:20:"), "{d}");
        assert!(d.contains("stack traceback:"), "{d}");
        assert!(d.contains("in function 'step'"), "{d}");
    }
    assert_eq!(detail(&shm, 2), detail(&inproc, 2));
    assert_eq!(digest(&shm), digest(&inproc));
}

/// An endless loop is stopped by the instruction budget, in the agent as in process, and
/// named as such.
#[test]
fn an_endless_loop_is_stopped_and_named() {
    let id = run_id("lualoop");
    let shm = run("shm", &id, "wander.lua", 30, &LOOP_AT_10);
    assert_clean(&id);
    let inproc = run("inproc", &id, "wander.lua", 30, &LOOP_AT_10);
    for r in [&shm, &inproc] {
        assert_eq!(faults(r), vec![(10, 4, "died".to_string())], "{r}");
        let d = detail(r, 4);
        assert!(d.contains("LUA_INSTRUCTION_BUDGET"), "{d}");
        assert!(d.contains("tick 10"), "{d}");
    }
    assert_eq!(digest(&shm), digest(&inproc));
}

/// A killed Lua agent respawned from its snapshot continues exactly: the digest is the
/// fault-free run's, in both transports.
#[test]
fn a_respawned_lua_agent_continues_exactly() {
    let id = run_id("luarespawn");
    let free = run("inproc", &id, "wander.lua", 200, &[]);
    let kill = ["--kill", "3@80", "--kill", "5@81", "--respawn"];
    let shm = run("shm", &id, "wander.lua", 200, &kill);
    assert_clean(&id);
    let inproc = run("inproc", &id, "wander.lua", 200, &kill);
    for r in [&shm, &inproc] {
        assert_eq!(
            faults(r),
            vec![
                (80, 3, "respawned".to_string()),
                (81, 5, "respawned".to_string())
            ],
            "{r}"
        );
        assert_eq!(r["failed_robots"], 0);
        assert_eq!(digest(r), digest(&free));
    }
}

/// Kills, hangs and chaos strike Lua agents as any agent, with the same outcome in both
/// transports.
#[test]
fn kills_hangs_and_chaos_strike_lua_agents() {
    let id = run_id("luafaults");
    let faults_flags = [
        "--kill",
        "2@30",
        "--hang",
        "6@40:5",
        "--deadline",
        "0.5",
        "--chaos",
        "0.02",
    ];
    let shm = run("shm", &id, "wander.lua", 120, &faults_flags);
    assert_clean(&id);
    let inproc = run("inproc", &id, "wander.lua", 120, &faults_flags);
    assert_eq!(faults(&shm), faults(&inproc));
    let f = faults(&shm);
    assert!(f.contains(&(30, 2, "killed".to_string())), "{f:?}");
    assert!(f.contains(&(40, 6, "unresponsive".to_string())), "{f:?}");
    assert_eq!(digest(&shm), digest(&inproc));
}

/// `launch run --argos` reads the experiment file (arena, boxes, robots, and the script it
/// names, relative to its folder) and runs it with the study's loop-function parts.
#[test]
fn an_argos_experiment_file_runs() {
    let id = run_id("luaargos");
    let file = data("argos").join("study-arena.argos");
    let mut results = Vec::new();
    for transport in ["inproc", "shm"] {
        let json = scratch_dir("lua").join(format!("{id}-argos-{transport}.json"));
        let mut a: Vec<String> = [
            "run",
            "--argos",
            file.to_str().unwrap(),
            "--robots",
            "4",
            "--max-ticks",
            "80",
            "--until",
            "never",
            "--transport",
            transport,
            "--json",
            json.to_str().unwrap(),
        ]
        .map(String::from)
        .to_vec();
        if transport == "shm" {
            a.extend(["--run-id".into(), id.clone(), "--quiet".into()]);
        }
        let out = launch(&a);
        assert!(out.status.success(), "launch {a:?} failed:\n{}", text(&out));
        let r: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        assert_eq!(
            (r["robots"].as_u64(), r["ticks"].as_u64()),
            (Some(4), Some(80))
        );
        results.push(r);
    }
    assert_clean(&id);
    assert_eq!(digest(&results[0]), digest(&results[1]));
}

/// State a snapshot cannot hold fails the robot at its first snapshot, naming it, and a kill
/// scheduled for the dead robot strikes nobody: the same in both transports.
#[test]
fn state_a_snapshot_cannot_hold_is_named_at_the_first_snapshot() {
    let id = run_id("luasnap");
    let flags = [
        "--set",
        "lua.params.what=coroutine",
        "--set",
        "lua.params.victim=2",
        "--kill",
        "2@20",
        "--respawn",
        "--robots",
        "2",
    ];
    let shm = run("shm", &id, "unsupported.lua", 40, &flags);
    assert_clean(&id);
    let inproc = run("inproc", &id, "unsupported.lua", 40, &flags);
    for r in [&shm, &inproc] {
        assert_eq!(faults(r), vec![(1, 2, "died".to_string())], "{r}");
        let d = detail(r, 2);
        assert!(d.contains("jobs.worker holds a coroutine"), "{d}");
    }
    assert_eq!(digest(&shm), digest(&inproc));
}

/// wander.lua's robot 4 at its step 10 does `what` (`find`: a `string.find` that runs for
/// hours in C; `fill`: tables until the memory limit).
fn fail_at_10(what: &str) -> Vec<String> {
    [
        "--set".to_string(),
        format!("lua.params.fail={what}"),
        "--set".to_string(),
        "lua.params.victim=4".to_string(),
        "--set".to_string(),
        "lua.params.at=10".to_string(),
    ]
    .to_vec()
}

/// A call that never comes back to the instruction budget fails its robot as unresponsive at
/// its tick, in the agent (the world's deadline) and in process (the swarm's watchdog) alike,
/// with the same digest; the run goes on and leaves nothing behind.
#[test]
fn a_call_that_never_returns_fails_its_robot_in_both_transports() {
    let id = run_id("luastuck");
    let flags = [fail_at_10("find"), vec!["--deadline".into(), "1".into()]].concat();
    let flags: Vec<&str> = flags.iter().map(String::as_str).collect();
    let shm = run("shm", &id, "wander.lua", 30, &flags);
    assert_clean(&id);
    let inproc = run("inproc", &id, "wander.lua", 30, &flags);
    for r in [&shm, &inproc] {
        assert_eq!(faults(r), vec![(10, 4, "unresponsive".to_string())], "{r}");
        assert_eq!(r["ticks"], 30);
    }
    let d = detail(&inproc, 4);
    assert!(d.contains("did not return within the deadline"), "{d}");
    assert_eq!(digest(&shm), digest(&inproc));
}

/// A script that fills its memory fails as `died`, naming the limit, at the same tick in both
/// transports. Filling 64 MiB is quick on a quiet machine but can take seconds on a loaded
/// one, and a step past the deadline is `unresponsive` whatever it ends in: the deadline is
/// set far beyond any fill, so that the limit alone decides.
#[test]
fn a_full_memory_fails_alike_in_both_transports() {
    let id = run_id("luafill");
    let flags = [fail_at_10("fill"), vec!["--deadline".into(), "300".into()]].concat();
    let flags: Vec<&str> = flags.iter().map(String::as_str).collect();
    let shm = run("shm", &id, "wander.lua", 20, &flags);
    assert_clean(&id);
    let inproc = run("inproc", &id, "wander.lua", 20, &flags);
    for r in [&shm, &inproc] {
        assert_eq!(faults(r), vec![(10, 4, "died".to_string())], "{r}");
        let d = detail(r, 4);
        assert!(
            d.contains("LUA_MEMORY_LIMIT") && d.contains("tick 10"),
            "{d}"
        );
    }
    assert_eq!(digest(&shm), digest(&inproc));
}

/// SIGINT ends an in-process run whose controller is stuck in a call, at once: the result is
/// the last tick computed, marked interrupted, with status 130.
#[test]
fn a_signal_ends_an_in_process_run_stuck_in_a_call() {
    use std::io::BufRead;
    let id = run_id("luasigint");
    let flags = [fail_at_10("find"), vec!["--deadline".into(), "600".into()]].concat();
    let flags: Vec<&str> = flags.iter().map(String::as_str).collect();
    let a = args("inproc", &id, "wander.lua", 100, &flags);
    let mut child = Command::new(bin("launch"))
        .args(&a)
        .current_dir(data("lua"))
        .env("RUST_LOG", "warn,lua=debug")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("launch runs");
    let stderr = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut lines = stderr.lines();
    // The script logs just before it enters the call.
    let entered = lines
        .by_ref()
        .map_while(Result::ok)
        .any(|l| l.contains("enters string.find"));
    assert!(entered, "the script never reached its call");
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGINT,
    )
    .unwrap();
    let rest: Vec<String> = lines.map_while(Result::ok).collect();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{rest:?}");
    let json = &a[a.iter().position(|x| x == "--json").unwrap() + 1];
    let r: Value = serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap();
    assert_eq!(r["interrupted"], true);
    assert_eq!(r["ticks"], 10);
    assert!(faults(&r).is_empty(), "{r}");
}

/// `--argos FILE --lua SCRIPT` runs the script as the file's controller: its robots keep the
/// file's id prefix (`bot`), and the result names the Lua controller, not a variant. A script
/// that names a device instead of a file is refused by `import-argos`, which writes nothing.
#[test]
fn an_argos_file_with_another_script_keeps_its_robots_and_refuses_devices() {
    let file = data("argos").join("study-arena.argos");
    let mut a: Vec<String> = ["run", "--argos", file.to_str().unwrap()]
        .map(String::from)
        .to_vec();
    a.extend(
        "--lua prefix.lua --robots 4 --max-ticks 20 --until never --transport inproc"
            .split(' ')
            .map(String::from),
    );
    let out = launch(&a);
    assert!(out.status.success(), "{}", text(&out));
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(said.contains("inproc transport, lua controller)"), "{said}");
    assert!(said.contains("failed robots              0"), "{said}");

    let dir = scratch_dir("lua").join(run_id("luadevice"));
    std::fs::create_dir_all(&dir).unwrap();
    let device = dir.join("device.argos");
    let original = std::fs::read_to_string(&file).unwrap();
    std::fs::write(&device, original.replace("../lua/stops.lua", "/dev/zero")).unwrap();
    let scenario = dir.join("device.toml");
    let out = launch(
        &[
            "import-argos",
            device.to_str().unwrap(),
            "--out",
            scenario.to_str().unwrap(),
        ]
        .map(String::from),
    );
    assert!(!out.status.success(), "accepted:\n{}", text(&out));
    assert!(
        text(&out).contains("/dev/zero") && text(&out).contains("not a regular file"),
        "{}",
        text(&out)
    );
    assert!(!scenario.exists());
    let _ = std::fs::remove_dir_all(&dir);
}
