//! Bad command-line input end to end, with the real binaries: every bad flag, fault spec,
//! output path or batch record ends the command with a clear error naming the flag, file or
//! field and the value, before any run starts, with no panic and nothing left behind. And the
//! launcher's death and stop signals: SIGTERM is exit status 143, and a SIGKILLed launcher
//! takes its world and agents with it.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use chainsim_tests::{bin, leftover_files, leftover_processes, run_id, text};
use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use serde_json::Value;

fn scratch(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("chainsim-{}", run_id(test)));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn output(binary: &str, args: &[&str]) -> Output {
    Command::new(bin(binary))
        .args(args)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .output()
        .expect("the binary runs")
}

/// Runs `binary args`, which must fail with status 2 and say every one of `words`; returns
/// what it printed.
fn refused(binary: &str, args: &[&str], words: &[&str]) -> String {
    let out = output(binary, args);
    let said = text(&out);
    assert_eq!(out.status.code(), Some(2), "{binary} {args:?}:\n{said}");
    assert!(
        !said.contains("panicked") && !said.contains("RUST_BACKTRACE"),
        "{binary} {args:?} panicked:\n{said}"
    );
    for w in words {
        assert!(
            said.contains(w),
            "{binary} {args:?} does not say {w:?}:\n{said}"
        );
    }
    said
}

/// Starts a world of run `run` by hand with `spec` on its stdin, which it must refuse with
/// status 2, saying every one of `words`.
fn world_refuses(run: &str, spec: &str, words: &[&str]) {
    let out = chainsim_tests::start_world(run, spec)
        .wait_with_output()
        .expect("the world runs");
    let said = text(&out);
    assert_eq!(out.status.code(), Some(2), "world given {spec}:\n{said}");
    assert!(
        !said.contains("panicked"),
        "world given {spec} panicked:\n{said}"
    );
    for w in words {
        assert!(
            said.contains(w),
            "world given {spec} does not say {w:?}:\n{said}"
        );
    }
}

/// Waits (at most `bound`) until `done` holds; returns whether it did.
fn wait_for(bound: Duration, mut done: impl FnMut() -> bool) -> bool {
    let until = Instant::now() + bound;
    while !done() {
        if Instant::now() >= until {
            return false;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    true
}

fn assert_clean(run: &str) {
    wait_for(Duration::from_secs(10), || {
        leftover_processes(run).is_empty() && leftover_files(run).is_empty()
    });
    assert_eq!(
        leftover_processes(run),
        Vec::<String>::new(),
        "processes left"
    );
    assert_eq!(leftover_files(run), Vec::<PathBuf>::new(), "files left");
}

#[test]
fn every_seconds_flag_refuses_nan_infinity_huge_and_negative_values() {
    // `--flag=VALUE`, so that clap takes `-1` for a value rather than a flag.
    for value in ["nan", "inf", "1e300", "-1", "0"] {
        let quoted = format!("'{value}'");
        for (sub, flag) in [
            ("run", "--deadline"),
            ("soak", "--deadline"),
            ("soak", "--run-timeout"),
        ] {
            let arg = format!("{flag}={value}");
            refused("launch", &[sub, &arg], &[flag, &quoted]);
        }
        let arg = format!("--join-timeout={value}");
        refused("launch", &["run", &arg], &["--join-timeout", &quoted]);
        let arg = format!("--connect-timeout={value}");
        refused(
            "robot-agent",
            &["--run", "x", "--robot", "1", &arg],
            &["--connect-timeout", &quoted],
        );
    }
}

#[test]
fn fault_specs_name_the_field_and_start_nothing() {
    let run = run_id("faultspec");
    for (flag, spec, field) in [
        ("--hang", "3@50:1e300", "SECS"),
        ("--hang", "3@50:nan", "SECS"),
        ("--hang", "x@50", "ID"),
        ("--kill", "3@99999999999999999999", "TICK"),
        ("--resume", "3@soon", "TICK"),
    ] {
        refused(
            "launch",
            &["run", "--run-id", &run, "--quiet", flag, spec],
            &[flag, spec, field],
        );
    }
    // A spec with a bad schedule, handed to the world by hand, is refused by the same rules.
    world_refuses(
        &run,
        r#"{"faults": {"kills": [{"tick": 5, "robot": 51}]}}"#,
        &["faults", "--kill", "51@5", "robots are 1..=50"],
    );
    world_refuses(
        &run,
        r#"{"faults": {"deadline": {"secs": 0, "nanos": 0}}}"#,
        &["faults", "--deadline"],
    );
    world_refuses(
        &run,
        r#"{"lockstep": {"join_timeout": {"secs": 86401, "nanos": 0}}}"#,
        &["lockstep.join_timeout", "86401"],
    );
    assert_clean(&run);
}

#[test]
fn limits_on_runs_threads_and_ticks() {
    let dir = scratch("limits");
    let out = dir.join("batch");
    let out_s = out.display().to_string();
    refused(
        "launch",
        &["batch", "--runs", "18446744073709551615", "--out", &out_s],
        &["--runs 18446744073709551615", "100000"],
    );
    refused(
        "launch",
        &[
            "batch",
            "--runs",
            "60000",
            "--sweep",
            "robots=10,20",
            "--out",
            &out_s,
        ],
        &["120000 runs", "100000"],
    );
    refused(
        "launch",
        &["batch", "--jobs", "100000", "--out", &out_s],
        &["--jobs", "100000"],
    );
    assert!(!out.exists(), "a refused batch created its folder");
    for sub in ["run", "batch", "bench"] {
        let mut args = vec![sub, "--world-threads", "100000"];
        if sub == "batch" {
            args.extend(["--out", &out_s]);
        }
        refused("launch", &args, &["--world-threads", "100000", "64"]);
        let mut args = vec![sub, "--max-ticks", "0"];
        if sub == "batch" {
            args.extend(["--out", &out_s]);
        }
        refused("launch", &args, &["--max-ticks", "'0'"]);
    }
    refused("launch", &["bench", "--ticks", "0"], &["--ticks", "'0'"]);
    let run = run_id("limits");
    world_refuses(
        &run,
        r#"{"world_threads": 100000}"#,
        &["world_threads", "100000", "64"],
    );
    world_refuses(&run, r#"{"max_ticks": 0}"#, &["max_ticks", "got 0"]);
    world_refuses(&run, "", &["standard input", "empty"]);
    world_refuses(&run, r#"{"seed": 1, "sede": 2}"#, &["unknown field `sede`"]);
    assert_clean(&run);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn output_paths_are_checked_before_the_run_starts() {
    let run = run_id("outputs");
    let dir = scratch("outputs");
    let file = dir.join("a-file");
    std::fs::write(&file, "").unwrap();
    let d = dir.display().to_string();
    let missing = "/nonexistent/dir/x.json";
    let under_file = format!("{}/x.json", file.display());
    // A long run: the error must come before it, not after.
    let long = ["--run-id", run.as_str(), "--quiet", "--max-ticks", "60000"];
    for (flag, path, says) in [
        ("--json", missing, "does not exist"),
        ("--json", d.as_str(), "is a folder"),
        ("--json", under_file.as_str(), "is not a folder"),
        ("--trace", missing, "does not exist"),
        ("--latency-out", "/proc/x", "/proc"),
    ] {
        for transport in ["shm", "inproc"] {
            if flag == "--latency-out" && transport == "inproc" {
                continue;
            }
            let mut args = vec!["run", "--transport", transport, flag, path];
            args.extend(long);
            let said = refused("launch", &args, &[flag, path, says]);
            assert!(!said.contains("completed after"), "the run ran:\n{said}");
        }
    }
    for args in [
        vec!["soak", "--runs", "1", "--json", missing],
        vec!["bench", "--robots", "5", "--json", missing],
        vec!["bench", "--robots", "5", "--markdown", missing],
        vec!["bench", "--robots", "5", "--svg", missing],
        vec!["snapshot", "t.trace", "--out", missing],
        vec!["replay", "t.trace", "--out", missing],
    ] {
        refused("launch", &args, &[args[args.len() - 2], missing]);
    }
    refused(
        "launch",
        &["batch", "--runs", "1", "--out", &under_file],
        &["--out", &under_file, "is not a folder"],
    );
    world_refuses(
        &run,
        &format!(r#"{{"trace": {{"path": "{missing}"}}}}"#),
        &["--trace", missing, "does not exist"],
    );
    world_refuses(
        &run,
        &format!(r#"{{"trace": {{"path": "{d}"}}}}"#),
        &["--trace", &d, "is a folder"],
    );
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, vec![std::ffi::OsString::from("a-file")], "files left");
    assert_clean(&run);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `launch batch` of two short runs into `dir`: the folder the record tests damage.
fn small_batch_args(dir: &str) -> [&str; 11] {
    [
        "batch",
        "--seeds",
        "1,2",
        "--transport",
        "inproc",
        "--robots",
        "5",
        "--max-ticks",
        "200",
        "--out",
        dir,
    ]
}

/// A small real batch folder to damage.
fn small_batch(dir: &Path) {
    let out = output("launch", &small_batch_args(&dir.display().to_string()));
    assert!(out.status.success(), "{}", text(&out));
}

fn lines(dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("runs.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn write_lines(dir: &Path, rows: &[Value], tail: &str) {
    let mut text: String = rows.iter().map(|r| format!("{r}\n")).collect();
    text.push_str(tail);
    std::fs::write(dir.join("runs.jsonl"), text).unwrap();
}

#[test]
fn report_refuses_malformed_and_inconsistent_records() {
    let dir = scratch("records");
    small_batch(&dir);
    let good = lines(&dir);
    assert_eq!(good.len(), 2);
    let d = dir.display().to_string();
    let jsonl = dir.join("runs.jsonl").display().to_string();

    // A complete last line of the wrong types is not a cut-short one.
    let mut bad = good.clone();
    bad[1]["ticks"] = "many".into();
    write_lines(&dir, &bad, "");
    refused("launch", &["report", &d], &[&jsonl, "line 2", "`ticks`"]);

    // Completed, yet without a completion tick.
    let mut bad = good.clone();
    bad[0]["completed"] = true.into();
    bad[0]["completion_tick"] = Value::Null;
    write_lines(&dir, &bad, "");
    refused(
        "launch",
        &["report", &d],
        &[&jsonl, "line 1", "`completion_tick`", "`completed` is true"],
    );
    // The batch itself refuses to resume on it.
    refused(
        "launch",
        &small_batch_args(&d),
        &[&jsonl, "line 1", "`completion_tick`"],
    );

    // Only a last line without its newline is cut short: left out, with a note.
    let text = serde_json::to_string(&good[1]).unwrap();
    write_lines(&dir, &good[..1], &text[..text.len() / 2]);
    let out = output("launch", &["report", &d]);
    let said = chainsim_tests::text(&out);
    assert!(out.status.success(), "{said}");
    assert!(said.contains("line 2 is cut short"), "{said}");
    assert!(said.contains("report: 1 runs"), "{said}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A distributed `launch run` that lasts until it is stopped, returned once its lockstep is
/// under way (every one of its `robots` agents has answered a frame).
fn endless_run(run: &str, robots: u32, json: &Path) -> Child {
    let child = Command::new(bin("launch"))
        .args(["run", "--run-id", run, "--quiet", "--until", "never"])
        .args(["--robots", &robots.to_string(), "--max-ticks", "100000000"])
        .arg("--json")
        .arg(json)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("launch starts");
    assert!(
        wait_for(Duration::from_secs(120), || chainsim_tests::is_running(
            run,
            robots as usize
        )),
        "the run did not start: {:?}",
        leftover_processes(run)
    );
    child
}

#[test]
fn sigterm_stops_a_run_in_order_with_status_143() {
    let run = run_id("sigterm");
    let dir = scratch("sigterm");
    let json = dir.join("r.json");
    let child = endless_run(&run, 4, &json);
    kill(Pid::from_raw(child.id() as i32), Signal::SIGTERM).unwrap();
    let out = child.wait_with_output().unwrap();
    let said = text(&out);
    assert_eq!(out.status.code(), Some(143), "{said}");
    assert!(said.contains("interrupted"), "{said}");
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(r["interrupted"], true);
    assert_clean(&run);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_sigkilled_batch_launcher_takes_its_worlds_and_agents_with_it() {
    let dir = scratch("batchkill");
    let out = dir.join("batch");
    let mut child = Command::new(bin("launch"))
        .args(["batch", "--transport", "shm", "--runs", "2", "--jobs", "2"])
        .args([
            "--robots",
            "4",
            "--until",
            "never",
            "--max-ticks",
            "100000000",
        ])
        .arg("--out")
        .arg(&out)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("launch starts");
    // A batch's runs are named after the launcher's pid (`r<pid>-...`).
    let runs = format!("--run r{}-", child.id());
    assert!(
        wait_for(Duration::from_secs(120), || leftover_processes(&runs).len()
            >= 2 * 5),
        "the runs did not start: {:?}",
        leftover_processes(&runs)
    );
    child.kill().unwrap();
    child.wait().unwrap();
    wait_for(Duration::from_secs(30), || {
        leftover_processes(&runs).is_empty()
    });
    assert_eq!(
        leftover_processes(&runs),
        Vec::<String>::new(),
        "processes left"
    );
    let files = format!("r{}-", child.id());
    wait_for(Duration::from_secs(10), || {
        leftover_files(&files).is_empty()
    });
    assert_eq!(leftover_files(&files), Vec::<PathBuf>::new(), "files left");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs `binary args` and waits for it at most `bound` (a command that waits for a FIFO's
/// reader would otherwise hang the test): killed and failed after that.
fn bounded_output(binary: &str, args: &[&str], bound: Duration) -> Output {
    let child = Command::new(bin(binary))
        .args(args)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let pid = child.id();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    match rx.recv_timeout(bound) {
        Ok(out) => out.unwrap(),
        Err(_) => {
            let _ = kill(Pid::from_raw(pid as i32), Signal::SIGKILL);
            panic!("{binary} {args:?} did not end within {bound:?}");
        }
    }
}

/// An output that is no regular file (a device, a FIFO, a link to the launcher's standard
/// output) is refused before anything runs, stays what it was, and a FIFO never makes the
/// command wait for a reader.
#[test]
fn outputs_that_are_no_regular_file_are_refused_without_waiting() {
    let dir = scratch("devices");
    let fifo = dir.join("fifo");
    nix::unistd::mkfifo(&fifo, nix::sys::stat::Mode::S_IRWXU).unwrap();
    let to_stdout = dir.join("to-stdout");
    std::os::unix::fs::symlink("/proc/self/fd/1", &to_stdout).unwrap();
    let latency_dir = dir.join("latency");
    std::fs::create_dir(&latency_dir).unwrap();
    nix::unistd::mkfifo(
        &latency_dir.join("latency.json"),
        nix::sys::stat::Mode::S_IRWXU,
    )
    .unwrap();
    let (fifo_s, link_s) = (fifo.display().to_string(), to_stdout.display().to_string());
    let argos = dir.join("x.argos");
    std::fs::write(&argos, "<argos-configuration/>").unwrap();
    let argos = argos.display().to_string();
    for (path, says) in [
        ("/dev/null", "a character device"),
        ("/dev/full", "a character device"),
        (fifo_s.as_str(), "a FIFO"),
        (link_s.as_str(), "a link to /proc/self/fd/1"),
    ] {
        for args in [
            vec![
                "run",
                "--transport",
                "inproc",
                "--max-ticks",
                "60000",
                "--json",
                path,
            ],
            vec!["run", "--quiet", "--max-ticks", "60000", "--json", path],
            vec!["snapshot", "t.trace", "--out", path],
            vec!["replay", "t.trace", "--out", path],
            vec!["import-argos", &argos, "--out", path],
        ] {
            let out = bounded_output("launch", &args, Duration::from_secs(60));
            let said = text(&out);
            assert_eq!(out.status.code(), Some(2), "{args:?}:\n{said}");
            for w in ["--", path, says, "give a file name"] {
                assert!(said.contains(w), "{args:?} does not say {w:?}:\n{said}");
            }
            assert!(!said.contains("completed after"), "the run ran:\n{said}");
        }
    }
    let latency = latency_dir.display().to_string();
    let out = bounded_output(
        "launch",
        &["run", "--max-ticks", "60000", "--latency-out", &latency],
        Duration::from_secs(60),
    );
    let said = text(&out);
    assert_eq!(out.status.code(), Some(2), "{said}");
    assert!(
        said.contains("latency.json") && said.contains("a FIFO"),
        "{said}"
    );
    use std::os::unix::fs::FileTypeExt;
    assert!(fifo.metadata().unwrap().file_type().is_fifo());
    assert!(
        to_stdout
            .symlink_metadata()
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(
        Path::new("/dev/null")
            .metadata()
            .unwrap()
            .file_type()
            .is_char_device()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// An agent program that exits before it joins stops the run at once, with an error naming
/// the robot, the program, its exit status and what it printed last, instead of the world
/// waiting out its join timeout (here ten minutes, far past the bound of the wait).
#[test]
fn an_agent_that_exits_before_joining_stops_the_run_at_once() {
    let dir = scratch("early-exit");
    let script = dir.join("agent.sh");
    std::fs::write(
        &script,
        "#!/bin/sh\necho 'starting up' >&2\necho 'no config for robot' \"$4\" >&2\nexit 3\n",
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o755)).unwrap();
    let script = script.display().to_string();
    for (program, words) in [
        (
            "/bin/false",
            vec![
                "robot 1's agent",
                "false",
                "exited before it joined the run",
                "exit status: 1",
            ],
        ),
        (
            script.as_str(),
            vec![
                "robot 1's agent",
                "agent.sh",
                "exit status: 3",
                "no config for robot 1",
            ],
        ),
    ] {
        let run = run_id("earlyexit");
        let args = [
            "run",
            "--robots",
            "3",
            "--quiet",
            "--run-id",
            &run,
            "--join-timeout",
            "600",
            "--agent-bin",
            program,
        ];
        let out = bounded_output("launch", &args, Duration::from_secs(120));
        let said = text(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}:\n{said}");
        for w in words {
            assert!(said.contains(w), "{args:?} does not say {w:?}:\n{said}");
        }
        assert!(!said.contains("join timeout"), "{said}");
        assert_clean(&run);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The logs of the world and the agents, read through a pipe, are plain text: levels without
/// colour codes.
#[test]
fn logs_through_a_pipe_have_no_colour_codes() {
    let run = run_id("plainlogs");
    let out = bounded_output(
        "launch",
        &[
            "run",
            "--robots",
            "2",
            "--quiet",
            "--run-id",
            &run,
            "--max-ticks",
            "20",
            "--until",
            "never",
            "--misbehave",
            "1:nan-wheels",
        ],
        Duration::from_secs(120),
    );
    let said = text(&out);
    assert!(out.status.success(), "{said}");
    assert!(
        said.contains("WARN") && said.contains("impossible wheel speeds"),
        "{said}"
    );
    assert!(
        !said.contains('\u{1b}'),
        "colour codes in a piped log:\n{said:?}"
    );
    assert_clean(&run);
}
