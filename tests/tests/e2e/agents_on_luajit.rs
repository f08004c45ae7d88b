//! Lua controllers on LuaJIT end to end: `--lua-engine luajit` with its own agent program,
//! `robot-agent-luajit`, which the test builds as `cargo run -p launch` builds it on first use.
//! The build is the longest wait of the end-to-end tests, so this module's name puts it first
//! in libtest's order (tests start in name order): the other test thread goes through the
//! other modules meanwhile. The runs use `lua`'s scripts and helpers.

use std::process::Output;

use chainsim_tests::{assert_clean, bin, cargo_build, digest, faults, run_id, scratch_dir, text};
use protocol::agent::LuaEngine;

use super::lua::{LOOP_AT_10, ROBOTS, args, launch, run};

/// `--lua-engine luajit` runs the script in LuaJIT agent processes (`robot-agent-luajit`,
/// built here as `cargo run -p launch` builds it on first use, with the tests' devices):
/// deterministic, run after run and through a respawn; an endless loop, which LuaJIT's
/// compiled code runs past any instruction count, is stopped by the deadline; in process the
/// engine is refused.
#[test]
fn luajit_agents_run_scripts_deterministically() {
    // The workspace's binaries first: their build is the one every other test waits for, and
    // once it is done cargo's lock on the target folder is this build's alone.
    bin("launch");
    // With the test device, as every binary the tests run: the frame's and the control
    // block's layout are the world's only when agent and world carry the same devices.
    let build = [
        LuaEngine::Luajit.cargo_build_args(),
        &["--features", "test-devices"],
    ]
    .concat();
    cargo_build(&build).unwrap_or_else(|e| panic!("building robot-agent-luajit failed:\n{e}"));
    let id = run_id("luajit");
    let jit = ["--lua-engine", "luajit"];
    let free = run("shm", &id, "wander.lua", 200, &jit);
    assert_eq!(free["failed_robots"], 0, "{free}");
    let again = run("shm", &id, "wander.lua", 200, &jit);
    assert_eq!(digest(&again), digest(&free));
    // This script's arithmetic is the same on both engines (it never depends on the order of
    // `pairs`, which differs), so LuaJIT's run is Lua 5.3's bit for bit.
    let lua53 = run("inproc", &id, "wander.lua", 200, &[]);
    assert_eq!(digest(&lua53), digest(&free));
    let kill = [&jit[..], &["--kill", "3@80", "--respawn"]].concat();
    let respawned = run("shm", &id, "wander.lua", 200, &kill);
    assert_eq!(faults(&respawned), vec![(80, 3, "respawned".to_string())]);
    assert_eq!(digest(&respawned), digest(&free));

    let looping = [&jit[..], &LOOP_AT_10, &["--deadline", "0.5"]].concat();
    let stopped = run("shm", &id, "wander.lua", 30, &looping);
    assert_eq!(faults(&stopped), vec![(10, 4, "unresponsive".to_string())]);
    assert_clean(&id);

    let syntax = launch(&args("shm", &id, "syntax_error.lua", 10, &jit));
    assert!(!syntax.status.success(), "accepted:\n{}", text(&syntax));
    let said = text(&syntax);
    assert!(
        said.contains("syntax_error.lua:5:") && said.contains("robot-agent-luajit"),
        "{said}"
    );
    assert_clean(&id);

    // In process, a run and a batch are refused, the batch before its folder is made.
    let refused_in_process = |out: &Output| {
        let said = text(out);
        assert!(
            !out.status.success() && said.contains("agent processes only"),
            "not refused as in-process LuaJIT:\n{said}"
        );
    };
    refused_in_process(&launch(&args("inproc", &id, "wander.lua", 10, &jit)));
    let folder = scratch_dir("lua").join(format!("{id}-luajit-batch"));
    let mut batch: Vec<String> = format!(
        "batch --lua wander.lua --lua-engine luajit --runs 2 --robots {ROBOTS} --max-ticks 10 --out"
    )
    .split(' ')
    .map(String::from)
    .collect();
    batch.push(folder.display().to_string());
    refused_in_process(&launch(&batch));
    assert!(!folder.exists(), "{} was made", folder.display());
}
