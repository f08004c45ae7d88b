//! `--robots N` from the command line: a swarm too large for the scenario's arena is refused
//! with the flag that grows the arena, and with that flag it runs.
//!
//! Beside the launcher (not in `tests/`) so that `cargo test` builds the `launch` binary with
//! the rest of the workspace, before any test runs.

use std::process::Command;

fn launch(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_launch"))
        .args(args)
        .env("NO_COLOR", "1")
        .output()
        .expect("launch runs");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.success(), text)
}

#[test]
fn a_swarm_too_large_for_the_arena_names_the_flag_that_grows_it() {
    let (ok, text) = launch(&["run", "--transport", "inproc", "--robots", "500"]);
    assert!(!ok, "{text}");
    assert!(text.contains("robots.count"), "{text}");
    assert!(text.contains("`--density constant`"), "{text}");
}

#[test]
fn constant_density_runs_a_swarm_of_any_size() {
    let (ok, text) = launch(&[
        "run",
        "--transport",
        "inproc",
        "--robots",
        "500",
        "--density",
        "constant",
        "--max-ticks",
        "20",
    ]);
    assert!(ok, "{text}");
    assert!(text.contains("digest"), "{text}");
}
