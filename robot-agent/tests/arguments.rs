//! The agent process refuses a run id that could name a file outside the run's own at once,
//! before it waits for any world.
//!
//! Beside the agent (not in `tests/`) so that `cargo test` builds the `robot-agent` binary with
//! the rest of the workspace, before any test runs.

use std::process::Command;

#[test]
fn a_run_id_with_a_path_is_refused_at_once() {
    let out = Command::new(env!("CARGO_BIN_EXE_robot-agent"))
        .args(["--run", "../x", "--robot", "1"])
        .env("NO_COLOR", "1")
        .output()
        .expect("robot-agent runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(err.contains("run id \"../x\" may contain only"), "{err}");
    // Not the answer of an agent that looked for the run's world and waited for it.
    assert!(!err.contains("no world serves"), "{err}");
}
