//! `launch conformance` end to end: the devices' golden files pass at the default tolerances,
//! and malformed or impossible cases are refused with messages that say where.

use std::path::PathBuf;
use std::process::Output;

use chainsim_tests::bin;

fn golden(name: &str) -> PathBuf {
    let p = world::sim::conformance::shipped_dir().join(format!("{name}.json"));
    assert!(p.exists(), "golden file {} is missing", p.display());
    p
}

/// Every device's golden files, in the devices' list order.
fn device_files() -> Vec<PathBuf> {
    world::devices::GoldenFrames::files()
        .into_iter()
        .map(|f| golden(f.trim_end_matches(".json")))
        .collect()
}

fn conformance(args: &[&std::ffi::OsStr]) -> Output {
    std::process::Command::new(bin("launch"))
        .arg("conformance")
        .args(args)
        .output()
        .expect("launch runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A scratch file with `text`, unique to this test process.
fn scratch(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("chainsim-conformance-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write scratch file");
    p
}

fn last_line(s: &str) -> &str {
    s.lines().last().unwrap_or("")
}

#[test]
fn all_golden_files_pass_at_default_tolerances() {
    let files = device_files();
    let json = scratch("report.json", "");
    let mut args: Vec<&std::ffi::OsStr> = files.iter().map(|p| p.as_os_str()).collect();
    args.push("--json".as_ref());
    args.push(json.as_os_str());
    let out = conformance(&args);
    let text = stdout(&out);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        last_line(&text),
        "37 passed, 0 failed, 0 where ARGoS stops",
        "{text}"
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json written")).expect("json");
    assert_eq!(report["passed"], 37);
    assert_eq!(report["files"].as_array().map(Vec::len), Some(files.len()));
    let rab = files
        .iter()
        .position(|f| f.ends_with("rab.json"))
        .expect("rab's file");
    let rab_case = &report["files"][rab]["cases"][4];
    assert_eq!(rab_case["name"], "rab_line3_0.5");
    assert!(rab_case["sensors"]["rab"]["readings"].as_u64() > Some(0));
}

#[test]
fn a_tight_tolerance_fails_and_says_where() {
    // The scanner's distances deviate from ARGoS's by ~1e-13 cm: a zero tolerance must catch it.
    let f = golden("scanner");
    let out = conformance(&[f.as_os_str(), "--tol-distance".as_ref(), "0".as_ref()]);
    let text = stdout(&out);
    assert!(!out.status.success());
    assert!(text.contains("FAILED"), "{text}");
    assert!(text.contains("distance_cm: ARGoS"), "{text}");
    assert!(!last_line(&text).contains(" 0 failed"), "{text}");
}

#[test]
fn a_truncated_file_is_refused() {
    let text = std::fs::read_to_string(golden("rab")).expect("read");
    let cut = scratch("truncated.json", &text[..text.len() / 2]);
    let out = conformance(&[cut.as_os_str()]);
    let s = stdout(&out);
    assert!(!out.status.success());
    assert!(s.contains("truncated.json"), "{s}");
    assert!(s.contains("not valid JSON"), "{s}");
    assert_eq!(last_line(&s), "0 passed, 1 failed, 0 where ARGoS stops");
}

#[test]
fn a_wrong_field_type_names_file_case_and_field() {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(golden("ground")).expect("read"))
            .expect("json");
    v["cases"][1]["robots"][0]["x"] = serde_json::Value::String("far".into());
    let bad = scratch("wrong_type.json", &v.to_string());
    let out = conformance(&[bad.as_os_str()]);
    let s = stdout(&out);
    assert!(!out.status.success());
    assert!(s.contains("wrong_type.json"), "{s}");
    assert!(s.contains("case `ground_on_target_centre`"), "{s}");
    assert!(s.contains("field `robots[0].x`"), "{s}");
    assert!(
        s.contains("invalid type: string \"far\", expected f64"),
        "{s}"
    );
}

#[test]
fn overlapping_robots_are_refused_but_other_cases_still_run() {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(golden("rab")).expect("read")).expect("json");
    // rab_pair_1.00: put fb2 10 cm from fb1, well inside its body.
    assert_eq!(v["cases"][0]["name"], "rab_pair_1.00");
    v["cases"][0]["robots"][1]["x"] = serde_json::json!(-0.65);
    let bad = scratch("overlap.json", &v.to_string());
    let out = conformance(&[bad.as_os_str()]);
    let s = stdout(&out);
    assert!(!out.status.success());
    assert!(s.contains("case `rab_pair_1.00`"), "{s}");
    assert!(s.contains("robot `fb2` overlaps robot `fb1`"), "{s}");
    assert_eq!(
        last_line(&s),
        "9 passed, 1 failed, 0 where ARGoS stops",
        "{s}"
    );
}

/// `light.json`: every case passes (the foot-bot's light sensor and ARGoS's generic one read
/// what ARGoS's read, bit for bit, cylinders hiding lights and the generic ring hiding lights
/// behind its own body included); where ARGoS itself stops (an implementation of
/// `footbot_light` it does not have), the world refuses the file too, and the case is counted
/// apart, not failed.
#[test]
fn the_light_sensors_match_argos_and_the_world_refuses_what_argos_stops_on() {
    let f = golden("light");
    let out = conformance(&[f.as_os_str()]);
    let s = stdout(&out);
    assert!(out.status.success(), "{s}");
    assert_eq!(
        last_line(&s),
        "18 passed, 0 failed, 1 where ARGoS stops",
        "{s}"
    );
    assert!(
        s.contains("case light_footbot_default_implementation: ok, where ARGoS stops"),
        "{s}"
    );
    assert!(
        s.contains("ARGoS: ARGoS stopped with exit code 1 ([FATAL] Symbol \"footbot_light (default)\" not found)"),
        "{s}"
    );
    assert!(
        s.contains("the world refuses it too: ") && s.contains("no implementation \"default\""),
        "{s}"
    );
    for case in [
        "light_generic_sensor",
        "light_two_lights",
        "light_low_box",
        "light_occluded_by_robot",
        "light_occluded_by_tall_box",
        "light_occluded_by_cylinder",
    ] {
        assert!(s.contains(&format!("case {case}: ok")), "{case}: {s}");
    }
    assert!(
        s.contains("light           624 readings,   0 outside"),
        "{s}"
    );
}

/// `cylinders.json` and `boxes.json`: static cylinders and boxes of any height are seen by the
/// proximity sensors, the distance scanner and range and bearing as ARGoS sees them, and the
/// movable cylinders and box that robots push under dynamics2d reach ARGoS's poses tick by
/// tick (`entity_pose`), the robots theirs.
#[test]
fn cylinders_and_boxes_of_any_height_match_argos() {
    let f = golden("boxes");
    let out = conformance(&[f.as_os_str()]);
    let s = stdout(&out);
    assert!(out.status.success(), "{s}");
    assert_eq!(
        last_line(&s),
        "4 passed, 0 failed, 0 where ARGoS stops",
        "{s}"
    );
    let f = golden("cylinders");
    let out = conformance(&[f.as_os_str()]);
    let s = stdout(&out);
    assert!(out.status.success(), "{s}");
    assert_eq!(
        last_line(&s),
        "5 passed, 0 failed, 0 where ARGoS stops",
        "{s}"
    );
    for case in [
        "cyl_proximity",
        "cyl_scanner_locked",
        "cyl_scanner_rotating",
        "cyl_rab_occlusion",
        "cyl_movable_pushed",
    ] {
        assert!(s.contains(&format!("case {case}: ok")), "{case}: {s}");
    }
    // Four bodies' poses at 40 ticks, every one compared.
    assert!(
        s.contains("entity_pose     160 readings,   0 outside"),
        "{s}"
    );
}

/// `ground_image.json`: over floors from images (`generator/floors/`, found from the file's
/// folder) the motor and base ground sensors read what ARGoS's read; in the five cases ARGoS
/// itself stops on, the world does what docs/argos.md says instead, counted apart: a sensor
/// beyond the image reads the pixel nearest it, and an arena without a floor is refused. In
/// `ground_pattern_driving` the robots drive and spin under dynamics2d's motion (1.67 cm in
/// the first tick at 20 cm/s, as ARGoS's), and the readings follow the poses; the spinning
/// robot's orientation turns past pi with ARGoS's sign.
#[test]
fn the_ground_sensors_over_image_floors_match_argos() {
    let f = golden("ground_image");
    let out = conformance(&[f.as_os_str()]);
    let s = stdout(&out);
    assert!(out.status.success(), "{s}");
    assert_eq!(
        last_line(&s),
        "12 passed, 0 failed, 5 where ARGoS stops",
        "{s}"
    );
    for (case, argos, world) in [
        (
            "ground_pattern_at_plus_edge",
            "Unable to access image pixel at (8,4)",
            "the world reads on: each ground sensor beyond the floor image reads the pixel nearest it",
        ),
        (
            "ground_no_floor",
            "No floor entity has been added to the arena",
            "the world refuses it too: ",
        ),
    ] {
        assert!(
            s.contains(&format!("case {case}: ok, where ARGoS stops"))
                && s.contains(argos)
                && s.contains(world),
            "{case}: {s}"
        );
    }
    for case in [
        "ground_pattern_sensor_on_boundary",
        "ground_grey_palette_offcentre",
        "ground_checker_1bit",
        "ground_rgba",
        "ground_pattern_driving",
    ] {
        assert!(s.contains(&format!("case {case}: ok")), "{case}: {s}");
    }
}

/// `noise.json`: every noise case agrees with ARGoS's statistics (the noise-free numbers
/// exactly, the noisy ones within the sample's bounds), one line per number.
#[test]
fn the_noise_statistics_match_argos() {
    let f = golden("noise");
    let out = conformance(&[f.as_os_str()]);
    let s = stdout(&out);
    assert!(out.status.success(), "{s}");
    assert_eq!(
        last_line(&s),
        "12 passed, 0 failed, 0 where ARGoS stops",
        "{s}"
    );
    for line in [
        "noise fb1 proximity[1].value",
        "noise fb1 light[24].value",
        "noise fb3 rab[1].range",
        "noise fb2 rab#count",
        "noise fb3 pose.orientation[1]",
        "noise fb2 wheels.velocity_left",
        "noise fb1 base_ground[6].value",
        "noise fb5 wheels.velocity_right",
        "noise fb1 camera[8].angle",
    ] {
        assert!(
            s.lines()
                .any(|l| l.trim_start().starts_with(line) && l.ends_with(" ok")),
            "{line}: {s}"
        );
    }
    assert!(!s.contains("OUTSIDE"), "{s}");
}

/// `wheels.json`: the wheel encoders read exactly what ARGoS's read, every tick of every case
/// (each robot's plan of speeds replayed), and the poses are dynamics2d's (ten engine steps per
/// tick, the body dragged after the wheels by force-limited joints): a robot driving from
/// `init()` covers 0.889 cm in ARGoS's first tick and here. In `wheels_blocked_by_wall` the
/// contacts are Chipmunk's: fb1's body sinks 0.9 mm into the wall and stops, fb2 slides along
/// it at 0.44 cm per tick, as in ARGoS.
#[test]
fn the_wheel_encoders_and_the_poses_match_argos_even_at_a_wall() {
    let f = golden("wheels");
    let json = scratch("wheels.json", "");
    let out = conformance(&[f.as_os_str(), "--json".as_ref(), json.as_os_str()]);
    let text = stdout(&out);
    assert_eq!(
        last_line(&text),
        "4 passed, 0 failed, 0 where ARGoS stops",
        "{text}"
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json written")).expect("json");
    let cases = report["files"][0]["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), 4, "{text}");
    for c in cases {
        assert!(c["error"].is_null(), "{text}");
        let enc = &c["sensors"]["wheel_encoders"];
        assert!(enc["readings"].as_u64() > Some(9), "{text}");
        assert_eq!(enc["outside"], 0, "{text}");
        assert!(
            c["sensors"]["positioning"]["readings"].as_u64() > Some(9),
            "{text}"
        );
        assert_eq!(c["sensors"]["positioning"]["outside"], 0, "{text}");
    }
    assert_eq!(cases[3]["name"], "wheels_blocked_by_wall", "{text}");
}
