//! Support for the end-to-end tests: the project's real binaries, unique run ids, checks that
//! a run left nothing behind, the runs across hosts and the device tests' runs.

pub mod device_run;
pub mod hosts;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU32, Ordering};

/// The target directory and profile folder this test binary was built into
/// (`<target>/<profile>/deps/<test>`).
fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    exe.parent()
        .and_then(Path::parent)
        .expect("test executable lives in <target>/<profile>/deps")
        .to_path_buf()
}

/// Runs `cargo build ARGS` with this test binary's profile and target folder, so that what it
/// builds sits beside the binaries the tests use; the error is cargo's output.
pub fn cargo_build(args: &[&str]) -> Result<(), String> {
    let dir = profile_dir();
    let target = dir.parent().expect("target dir");
    let mut cmd = Command::new(env!("CARGO"));
    protocol::cargo::without_program_env(&mut cmd);
    // The LuaJIT agent's vendored LuaJIT is built by make, which runs one job unless told
    // (its build script passes no `-j`), on one core while the others wait for it. A
    // `MAKEFLAGS` of the caller's own is kept.
    if std::env::var_os("MAKEFLAGS").is_none() {
        let cores = std::thread::available_parallelism().map_or(1, usize::from);
        cmd.env("MAKEFLAGS", format!("-j{cores}"));
    }
    cmd.arg("build")
        .args(args)
        .arg("--target-dir")
        .arg(target)
        .current_dir(env!("CARGO_MANIFEST_DIR"));
    match dir.file_name().and_then(|s| s.to_str()) {
        Some("debug") | None => {}
        Some("release") => {
            cmd.arg("--release");
        }
        Some(other) => {
            cmd.args(["--profile", other]);
        }
    }
    let out = cmd.output().map_err(|e| format!("cannot run cargo: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(String::from_utf8_lossy(&out.stderr).into_owned())
    }
}

/// Path of one of the workspace's binaries (`launch`, `world`, `robot-agent`), built on first
/// use with the same profile and target directory as the tests, so that `cargo test` alone
/// is enough on a fresh checkout. The examples are built with them ([`example`]): one cargo
/// run, which holds the target directory's lock only while the tests wait for it anyway.
///
/// `--tests` is there for speed, not for the test binaries: with it cargo resolves features
/// with the dev-dependencies, as `cargo test` did, so the binaries reuse every library
/// `cargo test` already compiled. Without it a fresh checkout compiles the dependencies
/// (Zenoh among them) a second time, about six minutes on two cores.
pub fn bin(name: &str) -> PathBuf {
    static BUILT: OnceLock<Result<(), String>> = OnceLock::new();
    let dir = profile_dir();
    let built =
        BUILT.get_or_init(|| cargo_build(&["--bins", "--examples", "--tests", "--workspace"]));
    if let Err(e) = built {
        panic!("building the workspace binaries failed:\n{e}");
    }
    let path = dir.join(name);
    assert!(path.exists(), "binary {} was not built", path.display());
    path
}

/// Path of one of the workspace's examples (`random_walk`), built with the binaries ([`bin`]).
pub fn example(name: &str) -> PathBuf {
    let path = bin("launch")
        .parent()
        .expect("profile folder")
        .join("examples")
        .join(name);
    assert!(path.exists(), "example {} was not built", path.display());
    path
}

/// `<target>/test-scratch/<name>`, created if missing: where a test leaves its files for
/// inspection.
pub fn scratch_dir(name: &str) -> PathBuf {
    let dir = profile_dir()
        .parent()
        .expect("target dir")
        .join("test-scratch")
        .join(name);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

/// A process's stdout and stderr together, for assertion messages.
pub fn text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// A run id no other test (in this or another test process) uses.
pub fn run_id(test: &str) -> String {
    static NEXT: AtomicU32 = AtomicU32::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let short: String = test
        .chars()
        .filter(|c| c.is_ascii_alphanumeric())
        .take(12)
        .collect();
    // The closing "z" keeps run 1 from matching run 10 in the leftover checks.
    format!("t{}{}x{}z", short, std::process::id(), n)
}

/// Files in `/dev/shm` and `/tmp/iceoryx2` whose names contain `run`, and processes other
/// than this one whose command line mentions it: a finished run must leave none.
pub use protocol::ipc::services::{leftover_files, leftover_processes};

/// Whether run `run`'s lockstep is under way: its world holds a live control block in phase
/// RUNNING and every one of its `robots` agents has answered at least one frame. A test that
/// signals or tampers with a run waits for this, not for its processes to exist: before it, the
/// world may still be waiting for agents to join.
pub fn is_running(run: &str, robots: usize) -> bool {
    use protocol::ipc::control::{ControlBlock, phase};
    ControlBlock::open(&protocol::ipc::services::control_path(run)).is_ok_and(|block| {
        block.compatible()
            && block.world_alive()
            && block.phase() == phase::RUNNING
            && (0..robots).all(|i| block.arrived(i) != u64::MAX)
    })
}

/// The run spec `launch spec FLAGS` prints: what a world started by hand reads on its stdin.
pub fn spec(flags: &[&str]) -> String {
    let out = Command::new(bin("launch"))
        .arg("spec")
        .args(flags)
        .stdin(std::process::Stdio::null())
        .output()
        .expect("launch spec runs");
    assert!(
        out.status.success(),
        "launch spec {flags:?}:\n{}",
        text(&out)
    );
    String::from_utf8(out.stdout).expect("a spec is text")
}

/// Starts a world server by hand for run `run`, as `launch/scripts/run-50-agents.sh` does,
/// handing it `spec` on its stdin; its stdout and stderr are piped.
pub fn start_world(run: &str, spec: &str) -> std::process::Child {
    use std::io::Write;
    use std::process::Stdio;
    let mut world = Command::new(bin("world"))
        .args(["--run", run])
        .env("RUST_LOG", "warn")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the world starts");
    world
        .stdin
        .take()
        .expect("a piped stdin")
        .write_all(spec.as_bytes())
        .expect("the world reads its spec");
    world
}

/// Asserts that run `run` left no process and no shared-memory file. Agents leave within a
/// second of the world's end, so processes get a few seconds to go first.
pub fn assert_clean(run: &str) {
    let until = std::time::Instant::now() + std::time::Duration::from_secs(3);
    while std::time::Instant::now() < until && !leftover_processes(run).is_empty() {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    assert_eq!(
        leftover_processes(run),
        Vec::<String>::new(),
        "processes left"
    );
    assert_eq!(leftover_files(run), Vec::<PathBuf>::new(), "files left");
}

/// The digest of a run's JSON result.
pub fn digest(r: &serde_json::Value) -> &str {
    r["digest"].as_str().expect("a result has a digest")
}

/// `(tick, robot, kind)` of every fault in a run's JSON result.
pub fn faults(r: &serde_json::Value) -> Vec<(u64, u64, String)> {
    r["faults"]
        .as_array()
        .expect("a result has a fault list")
        .iter()
        .map(|f| {
            (
                f["tick"].as_u64().unwrap(),
                f["robot"].as_u64().unwrap(),
                f["kind"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}
