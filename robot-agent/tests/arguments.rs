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

/// `--lua-check` takes the run's Lua settings on its standard input, the record a run's
/// control block holds: programs that load pass, bytes that are no record are refused with
/// what is wrong before any script is looked for, and a program that does not load is
/// refused naming its robot, whichever robot runs it.
#[test]
fn the_lua_check_reads_its_settings_on_stdin() {
    use protocol::lua::{LuaProgram, LuaSettings};
    use std::io::Write;
    use std::process::Stdio;

    let dir = std::env::temp_dir().join(format!("chainsim-lua-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let script = dir.join("still.lua");
    std::fs::write(&script, "function init() end\nfunction step() end\n").unwrap();
    let check = |stdin: &[u8]| {
        let mut child = Command::new(env!("CARGO_BIN_EXE_robot-agent"))
            .args(["--run", "check", "--robot", "1", "--controller", "lua"])
            .arg("--lua-check")
            .env("NO_COLOR", "1")
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("robot-agent runs");
        child.stdin.take().unwrap().write_all(stdin).unwrap();
        let out = child.wait_with_output().unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let program = |script: &std::path::Path| LuaProgram {
        script: script.display().to_string(),
        work_dir: None,
        id_prefix: "fb".into(),
        params: vec![("gain".into(), "2".into())],
    };
    let robots = |second: &std::path::Path| {
        LuaSettings::of_robots(
            [
                (program(&script), 1),
                (program(&script), 2),
                (program(second), 3),
            ],
            10.0,
            false,
        )
    };
    let other = dir.join("other.lua");
    std::fs::write(&other, "function init() end\nfunction step() end\n").unwrap();
    let (code, err) = check(&robots(&other).encode().unwrap());
    assert_eq!(code, Some(0), "{err}");
    let (code, err) = check(b"--lua-script still.lua");
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--lua-check: the Lua settings on standard input"),
        "{err}"
    );
    // Every program is loaded, not only robot 1's.
    let missing = robots(&dir.join("missing.lua"));
    let (code, err) = check(&missing.encode().unwrap());
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("robot 3") && err.contains("missing.lua"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
