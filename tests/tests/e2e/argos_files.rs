//! ARGoS experiment files run as they are, end to end with real processes: `launch run
//! --argos FILE` from the file's folder, with no study arena underneath. The file is the
//! tests' own (`tests/data/argos/obstacles.argos`, in the shape of ARGoS's course files): a
//! 5 m x 5 m arena with walls and boxes, ten foot-bots distributed uniformly running one Lua
//! controller and two placed by hand running another, its `random_seed` and `length` taken
//! as ARGoS takes them. In process and with one agent process per robot it is the same run.
//! Other files of the folder each bring one feature: a floor image, robots of their own
//! ranges, movable bodies pushed under dynamics2d.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use chainsim_tests::{assert_clean, bin, digest, run_id, scratch_dir, text};
use serde_json::Value;

fn folder() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/argos")
}

/// `launch run --argos obstacles.argos` on `transport` from the file's folder, with `extra`
/// flags; its JSON result and what it printed.
fn run(transport: &str, id: &str, extra: &[&str]) -> (Value, String) {
    run_file("obstacles.argos", transport, id, extra)
}

/// `launch run --argos FILE` on `transport` from the file's folder, with `extra` flags.
fn run_file(file: &str, transport: &str, id: &str, extra: &[&str]) -> (Value, String) {
    let json = scratch_dir("argos-files").join(format!("{id}-{transport}.json"));
    let mut args: Vec<String> = [
        "run",
        "--argos",
        file,
        "--transport",
        transport,
        "--json",
        json.to_str().unwrap(),
    ]
    .map(String::from)
    .to_vec();
    if transport == "shm" {
        args.extend(["--run-id".into(), id.to_string(), "--quiet".into()]);
    }
    args.extend(extra.iter().map(|s| s.to_string()));
    let out = Command::new(bin("launch"))
        .args(&args)
        .current_dir(folder())
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .output()
        .expect("launch runs");
    assert!(
        out.status.success(),
        "launch {args:?} failed:\n{}",
        text(&out)
    );
    let r = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    (r, text(&out))
}

/// The file's own arena, robots, scripts, seed and length: the same digest in process and
/// with agent processes, and the file's length in ticks (12 s at 10 ticks per second).
#[test]
fn an_argos_file_runs_by_itself_in_both_transports() {
    let id = run_id("argosfile");
    let (inproc, said) = run("inproc", &id, &[]);
    let (shm, _) = run("shm", &id, &[]);
    assert_clean(&id);
    for r in [&inproc, &shm] {
        assert_eq!(
            (
                r["robots"].as_u64(),
                r["ticks"].as_u64(),
                r["seed"].as_u64()
            ),
            (Some(12), Some(120), Some(42)),
            "{r}"
        );
    }
    assert_eq!(digest(&inproc), digest(&shm));
    assert!(!said.contains("targets"), "no chain figures:\n{said}");
}

/// `--seed` and `--max-ticks` override the file's `random_seed` and `length`; another seed
/// places the robots elsewhere.
#[test]
fn flags_override_the_file_s_seed_and_length() {
    let id = run_id("argosflags");
    let (file, _) = run("inproc", &id, &["--max-ticks", "30"]);
    let (seeded, _) = run("inproc", &id, &["--max-ticks", "30", "--seed", "7"]);
    assert_eq!(
        (file["ticks"].as_u64(), file["seed"].as_u64()),
        (Some(30), Some(42))
    );
    assert_eq!(
        (seeded["ticks"].as_u64(), seeded["seed"].as_u64()),
        (Some(30), Some(7))
    );
    assert_ne!(digest(&file), digest(&seeded));
}

/// `image_floor.argos`: a floor from an image (`black_edge.png`, relative to the file) under
/// three robots that drive east until their ground sensors see black. In process and with
/// agent processes it is the same run; and the floor is read: on a white floor (the file's
/// `<floor>` from loop functions, which no experiment paints) the robots drive on, and the run
/// is another. (A file whose robots have ground sensors and no `<floor>` is refused, as ARGoS
/// refuses it.)
#[test]
fn an_image_floor_stops_robots_on_black_in_both_transports() {
    let id = run_id("argosfloor");
    let (inproc, _) = run_file("image_floor.argos", "inproc", &id, &[]);
    let (shm, _) = run_file("image_floor.argos", "shm", &id, &[]);
    assert_clean(&id);
    for r in [&inproc, &shm] {
        assert_eq!(
            (r["robots"].as_u64(), r["ticks"].as_u64()),
            (Some(3), Some(200)),
            "{r}"
        );
    }
    assert_eq!(digest(&inproc), digest(&shm));
    let text = std::fs::read_to_string(folder().join("image_floor.argos")).unwrap();
    let white = text.replace(
        r#"<floor id="floor" source="image" path="black_edge.png"/>"#,
        r#"<floor id="floor" source="loop_functions" pixels_per_meter="10"/>"#,
    );
    assert_ne!(text, white);
    // Elsewhere, with the script's path made absolute.
    let script = folder().join("../lua/stop_on_black.lua");
    let white = white.replace("../lua/stop_on_black.lua", script.to_str().unwrap());
    let copy = scratch_dir("argos-files").join(format!("{id}-white.argos"));
    std::fs::write(&copy, white).unwrap();
    let (plain, _) = run_file(copy.to_str().unwrap(), "inproc", &format!("{id}w"), &[]);
    assert_ne!(digest(&inproc), digest(&plain));
}

/// `rab_ranges.argos`: groups of foot-bots whose messages travel 0.8 m and 2.5 m, and two
/// whose messages carry 4 bytes, steering by what they hear (`rab_ranges.lua`): in process
/// and with one agent process per robot (each handed its own rig) it is the same run, and the
/// ranges and sizes reach it: with every foot-bot of one range and data size it is another.
#[test]
fn foot_bots_of_their_own_ranges_run_alike_in_both_transports() {
    let id = run_id("argosranges");
    let (inproc, _) = run_file("rab_ranges.argos", "inproc", &id, &[]);
    let (shm, _) = run_file("rab_ranges.argos", "shm", &id, &[]);
    assert_clean(&id);
    for r in [&inproc, &shm] {
        assert_eq!(
            (r["robots"].as_u64(), r["ticks"].as_u64()),
            (Some(8), Some(300)),
            "{r}"
        );
    }
    assert_eq!(digest(&inproc), digest(&shm));
    let text = std::fs::read_to_string(folder().join("rab_ranges.argos")).unwrap();
    let alike = text
        .replace(r#"rab_range="0.8""#, r#"rab_range="1.5""#)
        .replace(r#"rab_range="2.5""#, r#"rab_range="1.5""#)
        .replace(r#" rab_data_size="4""#, "");
    assert_ne!(text, alike);
    let script = folder().join("../lua/rab_ranges.lua");
    let alike = alike.replace("../lua/rab_ranges.lua", script.to_str().unwrap());
    let copy = scratch_dir("argos-files").join(format!("{id}-alike.argos"));
    std::fs::write(&copy, alike).unwrap();
    let (plain, _) = run_file(copy.to_str().unwrap(), "inproc", &format!("{id}a"), &[]);
    assert_ne!(digest(&inproc), digest(&plain));
}

/// `pushed_cylinder.argos`: two foot-bots under dynamics2d push a movable cylinder and a
/// movable box east (`push.lua`, which slows while its front proximity sensors see the body
/// it pushes): in process and with agent processes it is the same run, and the bodies are
/// pushed: with both static the robots stop at them, and the run is another.
#[test]
fn robots_push_movable_bodies_alike_in_both_transports() {
    let id = run_id("argospush");
    let (inproc, said) = run_file("pushed_cylinder.argos", "inproc", &id, &[]);
    let (shm, _) = run_file("pushed_cylinder.argos", "shm", &id, &[]);
    assert_clean(&id);
    for r in [&inproc, &shm] {
        assert_eq!(
            (r["robots"].as_u64(), r["ticks"].as_u64()),
            (Some(2), Some(150)),
            "{r}"
        );
    }
    assert_eq!(digest(&inproc), digest(&shm));
    assert!(!said.contains("movable"), "imported movable:\n{said}");
    let text = std::fs::read_to_string(folder().join("pushed_cylinder.argos")).unwrap();
    let script = folder().join("../lua/push.lua");
    let fixed = text
        .replace(r#"movable="true""#, r#"movable="false""#)
        .replace("../lua/push.lua", script.to_str().unwrap());
    let copy = scratch_dir("argos-files").join(format!("{id}-static.argos"));
    std::fs::write(&copy, fixed).unwrap();
    let (still, _) = run_file(copy.to_str().unwrap(), "inproc", &format!("{id}s"), &[]);
    assert_ne!(digest(&inproc), digest(&still));
}
