use std::path::{Path, PathBuf};

use super::*;

fn data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/data")
        .join(rel)
}

/// The doorway arena (6 m x 3 m) as the base: its floor and targets fit the small files.
fn import_text(text: &str, script: Option<&Path>) -> Result<Import, String> {
    let base = Scenario::load(&data("../../scenarios/doorway.toml"), &[]).unwrap();
    let options = ImportOptions {
        script,
        experiment: Some(ExperimentKind::Chain),
    };
    import(text, "test.argos", &data("argos"), &base, options)
}

/// A file read by itself, as `launch run --argos` reads one without `--experiment`.
fn import_alone(text: &str) -> Result<Import, String> {
    let base = Scenario::default_landmarks();
    import(
        text,
        "alone.argos",
        &data("argos"),
        &base,
        ImportOptions::default(),
    )
}

#[test]
fn the_study_arena_imports_to_the_study_scenario() {
    let file = data("argos/study-arena.argos");
    let text = std::fs::read_to_string(&file).unwrap();
    let origin = file.display().to_string();
    let base = Scenario::default_landmarks();
    let im = import(
        &text,
        &origin,
        &data("argos"),
        &base,
        ImportOptions::default(),
    )
    .unwrap();
    let s = &im.scenario;
    assert_eq!((s.arena.min, s.arena.max), (base.arena.min, base.arena.max));
    assert_eq!(s.arena.boxes.len(), base.arena.boxes.len());
    for (got, want) in s.arena.boxes.iter().zip(&base.arena.boxes) {
        assert_eq!(
            (got.centre, got.size, got.yaw_deg, got.height),
            (want.centre, want.size, want.yaw_deg, want.height),
            "{} against {}",
            got.name,
            want.name
        );
    }
    assert_eq!(s.arena.boxes[0].name, "north_edge");
    assert_eq!(s.robots, base.robots);
    assert_eq!(
        s.devices.range_and_bearing, base.devices.range_and_bearing,
        "the file's rab_range is the study's"
    );
    assert_eq!(s.tick_rate, base.tick_rate);
    assert_eq!(
        (&s.floor, &s.targets, &s.nest),
        (&base.floor, &base.targets, &base.nest)
    );
    assert_eq!(s.controller, base.controller);
    let lua = s.lua.as_ref().unwrap();
    assert_eq!(
        Path::new(&lua.script),
        std::path::absolute(data("argos/../lua/stops.lua")).unwrap()
    );
    assert_eq!(
        Path::new(lua.work_dir.as_deref().unwrap()),
        std::path::absolute(data("argos")).unwrap()
    );
    assert_eq!(lua.id_prefix, "bot");
    assert_eq!(lua.param_strings()["gain"], "2.5");
    assert_eq!((im.random_seed, im.length_s), (Some(7), 3000.0));
    let w = im.warnings.join("\n");
    assert_eq!(
        s.experiment,
        ExperimentKind::Chain,
        "the study's loop functions"
    );
    for expected in ["<media> not imported", "max_trials 10 not imported"] {
        assert!(w.contains(expected), "{expected} missing from:\n{w}");
    }
    assert_eq!(im.warnings.len(), 2, "{w}");
    // The study's arena as ARGoS ran it: its <dynamics2d> engine moves the robots.
    assert_eq!(s.motion, MotionModel::Dynamics2d { iterations: 10 });

    let rendered = render(&im, &origin, "the study");
    assert!(
        rendered.contains("--seed 7") && rendered.contains("--max-ticks 30000"),
        "{rendered}"
    );
    let back = Scenario::from_toml_str(&rendered, "rendered", &[]).unwrap();
    assert_eq!(&back, s);
    // What it names is a script the engine loads.
    let mut cfg = robot_agent::lua::LuaConfig::new(&lua.script, 1, 0);
    cfg.work_dir = PathBuf::from(lua.work_dir.clone().unwrap());
    cfg.rig = s.rig();
    let never = std::sync::atomic::AtomicBool::new(false);
    assert!(robot_agent::lua::check(&cfg, &never).is_ok());
}

const OLD_STYLE: &str = r#"<?xml version="1.0"?>
<argos-configuration>
  <framework><experiment ticks_per_second="5" /></framework>
  <controllers>
    <lua_controller id="c">
      <sensors>
        <footbot_light implementation="rot_z_only"/>
        <footbot_proximity implementation="default" noise_level="0.05"/>
      </sensors>
      <params alpha="1"/>
    </lua_controller>
    <footbot_diffusion_controller id="cpp"/>
  </controllers>
  <arena size="6,3,1">
    <box id="crate" position="1,0,0" orientation="30,0,0" size="0.5,0.5,0.5" movable="true"/>
    <box id="ramp" size="0.5,0.5,0.5"><body position="0,1,0.2" orientation="0,10,0"/></box>
    <cylinder id="pillar" radius="0.1" height="1"><body position="0,1,0" orientation="0,0,0"/></cylinder>
    <distribute>
      <position method="gaussian" mean="0,0,0" std_dev="1,1,0"/>
      <orientation method="constant" values="0,0,0"/>
      <entity quantity="12" max_trials="5">
        <foot-bot id="fb" controller="c"/>
      </entity>
    </distribute>
  </arena>
  <visualization/>
</argos-configuration>
"#;

#[test]
fn an_old_style_file_imports_and_every_unread_part_is_named() {
    let im = import_text(OLD_STYLE, None).unwrap();
    let s = &im.scenario;
    assert_eq!((s.arena.min, s.arena.max), ([-3.0, -1.5], [3.0, 1.5]));
    assert_eq!(s.arena.boxes.len(), 2);
    let crate_box = &s.arena.boxes[0];
    assert_eq!(
        (crate_box.centre, crate_box.yaw_deg, crate_box.height),
        ([1.0, 0.0], 30.0, 0.5)
    );
    assert_eq!(s.robots.count, 12);
    assert_eq!(s.tick_rate, 5.0);
    // The placement was not the study's: the robots are a group drawn as the file says.
    assert_eq!(
        s.robots.groups[0].position,
        Draw::Gaussian {
            mean: [0.0, 0.0],
            std_dev: [1.0, 1.0]
        }
    );
    assert_eq!(
        s.robots.groups[0].orientation,
        Draw::Constant { values: 0.0 }
    );
    assert_eq!(
        (s.robots.groups[0].count, s.robots.groups[0].max_trials),
        (12, 5)
    );
    assert_eq!(s.lua, None, "no script named and no --script");
    assert!(
        s.devices.light.is_some(),
        "<footbot_light> declares [light]"
    );
    assert!(s.arena.lights.is_empty());
    assert_eq!(
        s.arena.cylinders,
        [world::sim::scenario::CylinderSpec {
            id: "pillar".into(),
            centre: [0.0, 1.0],
            radius: 0.1,
            height: 1.0,
            movable: false,
            mass: None,
        }]
    );
    let w = im.warnings.join("\n");
    assert!(!w.contains("<footbot_light>"), "{w}");
    assert!(!w.contains("<cylinder>"), "{w}");
    // The proximity sensors' noise is imported into their table.
    assert!(!w.contains("noise_level"), "{w}");
    assert_eq!(
        s.devices.proximity.as_ref().map(|p| p.noise_level),
        Some(0.05)
    );
    for expected in [
        "test.argos:12: <footbot_diffusion_controller> not imported",
        "test.argos:15: <box> movable=\"true\"",
        "test.argos:16: <body> orientation [0.0, 10.0, 0.0]",
        "test.argos:16: <body> position z = 0.2",
        "test.argos: the robots are placed as the file says",
        "names no script",
        "<visualization> not imported: drawing only",
        "test.argos: no <physics_engines>: the robots move kinematically",
    ] {
        assert!(w.contains(expected), "`{expected}` missing from:\n{w}");
    }
    assert_eq!(s.motion, MotionModel::Kinematic);

    let script = data("lua/stops.lua");
    let im = import_text(OLD_STYLE, Some(&script)).unwrap();
    let lua = im.scenario.lua.unwrap();
    assert_eq!(lua.id_prefix, "fb");
    assert_eq!(lua.param_strings()["alpha"], "1");
    assert!(lua.script.ends_with("stops.lua"));
}

#[test]
fn a_broken_file_is_refused_with_line_and_attribute() {
    let bad_size = OLD_STYLE.replace("size=\"6,3,1\"", "size=\"6,four,1\"");
    let e = import_text(&bad_size, None).unwrap_err();
    assert!(
        e.contains("test.argos:14: <arena> attribute `size`") && e.contains("\"four\""),
        "{e}"
    );
    let e = import_text(
        &OLD_STYLE.replace("quantity=\"12\"", "quantity=\"-1\""),
        None,
    )
    .unwrap_err();
    assert!(e.contains("<entity> attribute `quantity`"), "{e}");
    let e = import_text("<argos-configuration>", None).unwrap_err();
    assert!(e.contains("test.argos: not XML"), "{e}");
    let e = import_text("<scenario/>", None).unwrap_err();
    assert!(e.contains("not <argos-configuration>"), "{e}");
    let e = import_text(&OLD_STYLE.replace("ticks_per_second=\"5\"", ""), None).unwrap_err();
    assert!(e.contains("`ticks_per_second`: missing"), "{e}");
    // Robots that do not fit the arena make an invalid scenario, refused as such.
    let e = import_text(&OLD_STYLE.replace("size=\"6,3,1\"", "size=\"1,1,1\""), None).unwrap_err();
    assert!(e.contains("not valid"), "{e}");
}

/// Shapes the parser would choke on are refused before it runs: deep nesting (the reader
/// recurses) and many attributes on one element (the parser's repeat check is quadratic),
/// naming the line; what is in comments, CDATA or quoted values does not count.
#[test]
fn deep_nesting_and_crowded_elements_are_refused_before_parsing() {
    let deep = format!(
        "<argos-configuration>\n{}{}</argos-configuration>",
        "<a>".repeat(20_000),
        "</a>".repeat(20_000)
    );
    let e = import_text(&deep, None).unwrap_err();
    assert!(
        e.contains("test.argos:2: elements nested more than MAX_ARGOS_DEPTH"),
        "{e}"
    );
    let attrs: String = (0..200_000).map(|i| format!(" a{i}=\"\"")).collect();
    let crowded = format!("<argos-configuration>\n\n<x{attrs}/></argos-configuration>");
    let e = import_text(&crowded, None).unwrap_err();
    assert!(
        e.contains(
            "test.argos:3: an element with 200000 attributes, more than MAX_ARGOS_ATTRIBUTES"
        ),
        "{e}"
    );
    // Not elements: a comment, CDATA and a quoted value full of them, and self-closed tags.
    let hidden = format!(
        "<!-- {0} -->\n<![CDATA[{0}]]>",
        "<a b=\"1\" c=\"2\">".repeat(1000)
    );
    let padded = OLD_STYLE.replace(
        "<visualization/>",
        &format!(
            "<visualization note=\"{}\"/>{}",
            "&lt;a&gt;".repeat(100),
            "<v/>".repeat(1000)
        ),
    );
    assert!(check_shape(&hidden).is_ok());
    assert!(import_text(&padded, None).is_ok());
}

/// A negative length is not "no limit", and two boxes may not share an id.
#[test]
fn a_negative_length_and_a_repeated_box_id_are_refused() {
    let negative = OLD_STYLE.replace(
        "ticks_per_second=\"5\"",
        "ticks_per_second=\"5\" length=\"-5\"",
    );
    let e = import_text(&negative, None).unwrap_err();
    assert!(
        e.contains("test.argos:3: <experiment> attribute `length`: -5 s: must be 0"),
        "{e}"
    );
    let twice = OLD_STYLE.replace("id=\"ramp\"", "id=\"crate\"");
    let e = import_text(&twice, None).unwrap_err();
    assert!(
        e.contains(
            "test.argos:16: <box> attribute `id`: \"crate\" is also the id of the box at line 15"
        ),
        "{e}"
    );
}

/// `<positioning>` declares the device with its table, which no base scenario needs to hold;
/// its noise goes into the table.
#[test]
fn a_positioning_sensor_imports_as_its_table() {
    let text = OLD_STYLE.replace(
        r#"<footbot_light implementation="rot_z_only"/>"#,
        r#"<positioning implementation="default" pos_noise_range="-0.01:0.01"/>"#,
    );
    let im = import_text(&text, None).unwrap();
    assert_eq!(
        im.scenario
            .devices
            .positioning
            .as_ref()
            .map(|p| p.pos_noise_range),
        Some([-0.01, 0.01])
    );
    let w = im.warnings.join("\n");
    assert!(!w.contains("pos_noise_range"), "{w}");
    assert!(!w.contains("<positioning> sensor not simulated"), "{w}");
    // Without the element, no table.
    let im = import_text(OLD_STYLE, None).unwrap();
    assert!(im.scenario.devices.positioning.is_none());
}

/// A noise value ARGoS would refuse is refused, naming the line, element and attribute.
#[test]
fn bad_noise_is_refused_naming_the_attribute() {
    for (attr, bad, why) in [
        ("noise_level", "-0.1", "0 or more"),
        ("noise_level", "nan", "not a finite number"),
    ] {
        let text = OLD_STYLE.replace(r#"noise_level="0.05""#, &format!(r#"{attr}="{bad}""#));
        let e = import_text(&text, None).unwrap_err();
        assert!(
            e.contains("test.argos:8: <footbot_proximity> attribute `noise_level`")
                && e.contains(why),
            "{e}"
        );
    }
    let text = OLD_STYLE.replace(
        r#"<footbot_light implementation="rot_z_only"/>"#,
        r#"<positioning implementation="default" pos_noise_range="0.02:-0.01"/>"#,
    );
    let e = import_text(&text, None).unwrap_err();
    assert!(
        e.contains("attribute `pos_noise_range`") && e.contains("above"),
        "{e}"
    );
}

/// A small file of its own arena: walls in both syntaxes, a distribute, hand-placed robots.
fn own() -> String {
    std::fs::read_to_string(data("argos/obstacles.argos")).unwrap()
}

/// A file without loop functions runs in its own arena: its bounds, its boxes only, a white
/// floor, no targets or nest, no experiment; its robots as groups with ARGoS's names, each
/// group its controller's script and parameters.
#[test]
fn a_file_alone_makes_its_own_arena() {
    let im = import_alone(&own()).unwrap();
    let s = &im.scenario;
    assert_eq!(s.experiment, ExperimentKind::None);
    assert_eq!((s.arena.min, s.arena.max), ([-2.5, -2.5], [2.5, 2.5]));
    let names: Vec<&str> = s.arena.boxes.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "wall_north",
            "wall_south",
            "wall_east",
            "wall_west",
            "block_a",
            "block_b"
        ]
    );
    assert_eq!(
        s.arena.boxes[2].centre,
        [2.45, 0.0],
        "the beta's attributes"
    );
    assert_eq!(s.arena.boxes[4].yaw_deg, 30.0);
    assert_eq!((s.floor.background, s.floor.rects.len()), (1.0, 0));
    assert!(s.targets.is_empty());
    assert_eq!(s.tick_rate, 10.0);
    assert_eq!((im.random_seed, im.max_ticks()), (Some(42), Some(120)));
    assert_eq!(s.robots.count, 12);
    let g = &s.robots.groups;
    assert_eq!(g.len(), 3);
    assert_eq!(
        (g[0].count, g[0].first_number, g[0].max_trials),
        (10, 0, 100)
    );
    assert_eq!(
        g[0].position,
        Draw::Uniform {
            min: [-2.2, -2.2],
            max: [2.2, 0.0]
        }
    );
    assert_eq!(
        g[0].orientation,
        Draw::Uniform {
            min: 0.0,
            max: 360.0
        }
    );
    assert_eq!(g[0].lua, None, "the scenario's [lua] is the first group's");
    let lua = s.lua.as_ref().unwrap();
    assert!(lua.script.ends_with("avoid.lua") && lua.id_prefix == "base");
    assert_eq!(lua.param_strings()["speed"], "8");
    assert_eq!(
        (
            g[1].position.clone(),
            g[1].orientation.clone(),
            g[1].first_number
        ),
        (
            Draw::Constant {
                values: [-1.5, 1.5]
            },
            Draw::Constant { values: 90.0 },
            0
        )
    );
    assert_eq!(g[2].position, Draw::Constant { values: [1.5, 1.8] });
    assert_eq!(g[2].first_number, 1);
    for k in [1, 2] {
        let l = g[k].lua.as_ref().expect("a second controller");
        assert!(l.script.ends_with("circle.lua") && l.id_prefix == "loop");
        assert_eq!(l.param_strings()["turn"], "3");
    }
    assert_eq!(s.lua_of(1).map(|(_, n)| n), Some(0), "base0");
    assert_eq!(
        s.lua_of(12).map(|(l, n)| (l.id_prefix.as_str(), n)),
        Some(("loop", 1))
    );
    // The devices the controllers declare, and no other.
    assert!(s.devices.proximity.is_some() && s.devices.wheels.is_some());
    assert!(s.devices.range_and_bearing.is_none() && s.devices.motor_ground.is_none());
    // The placement succeeds in the world.
    let world = world::World::new(s, 42).unwrap();
    assert_eq!(world.robot_count(), 12);
    let w = im.warnings.join("\n");
    assert!(!w.contains("loop functions"), "{w}");
    assert!(!w.contains("physics"), "{w}");
    assert_eq!(s.motion, MotionModel::Dynamics2d { iterations: 10 });
    let back = Scenario::from_toml_str(&render(&im, "alone.argos", "the study"), "r", &[]).unwrap();
    assert_eq!(&back, s);
}

/// `<physics_engines>`: `<dynamics2d iterations>` is the motion model and its steps per tick;
/// its other attributes and children, other engines and a second `<dynamics2d>` are named in
/// warnings; no `<dynamics2d>` at all leaves the kinematic motion, said in a warning; a count
/// of steps that is not one is refused naming the line and the attribute.
#[test]
fn the_dynamics2d_engine_imports_as_the_motion_model() {
    let engines = |inner: &str| own().replace(r#"<dynamics2d id="dyn2d"/>"#, inner);
    let im = import_alone(&engines(
        r#"<dynamics2d id="dyn2d" iterations="20" elevation="0.1"><friction box_linear_friction="2"/></dynamics2d>
    <pointmass3d id="pm"/>
    <dynamics2d id="second"/>"#,
    ))
    .unwrap();
    assert_eq!(
        im.scenario.motion,
        MotionModel::Dynamics2d { iterations: 20 }
    );
    let w = im.warnings.join("\n");
    for expected in [
        "<dynamics2d> attributes not imported: elevation=\"0.1\"",
        "<friction> not imported",
        "<pointmass3d> not imported: only ARGoS's dynamics2d engine is modelled",
        "<dynamics2d> not imported: the first <dynamics2d> engine moves every robot",
    ] {
        assert!(w.contains(expected), "`{expected}` missing from:\n{w}");
    }
    let im = import_alone(&engines(r#"<pointmass3d id="pm"/>"#)).unwrap();
    assert_eq!(im.scenario.motion, MotionModel::Kinematic);
    let w = im.warnings.join("\n");
    assert!(
        w.contains("<physics_engines>: no <dynamics2d> engine: the robots move kinematically"),
        "{w}"
    );
    for bad in ["0", "ten", "-3", "1001"] {
        let text = engines(&format!(r#"<dynamics2d id="dyn2d" iterations="{bad}"/>"#));
        let e = import_alone(&text).unwrap_err();
        assert!(
            e.contains("alone.argos:")
                && e.contains("<dynamics2d> attribute `iterations`")
                && e.contains(&format!("\"{bad}\" is not a count of engine steps")),
            "{bad}: {e}"
        );
    }
}

/// ARGoS's four methods of `<distribute>` for position and orientation, `base_num`, and
/// the vectors cut to the plane and the turn about z.
#[test]
fn every_distribute_method_imports() {
    let text = own()
        .replace(
            r#"<position method="uniform" min="-2.2,-2.2,0" max="2.2,0,0"/>"#,
            r#"<position method="grid" center="0,-1,0" distances="0.4,0.4,0" layout="5,2,1"/>"#,
        )
        .replace(
            r#"<orientation method="uniform" min="0,0,0" max="360,0,0"/>"#,
            r#"<orientation method="gaussian" mean="90,0,0" std_dev="10,0,0"/>"#,
        )
        .replace(
            r#"quantity="10" max_trials="100""#,
            r#"quantity="10" max_trials="3" base_num="5""#,
        );
    let s = import_alone(&text).unwrap().scenario;
    let g = &s.robots.groups[0];
    assert_eq!(
        g.position,
        Draw::Grid {
            center: [0.0, -1.0],
            distances: [0.4, 0.4],
            layout: [5, 2, 1]
        }
    );
    assert_eq!(
        g.orientation,
        Draw::Gaussian {
            mean: 90.0,
            std_dev: 10.0
        }
    );
    assert_eq!((g.first_number, g.max_trials), (5, 3));
    let text = own().replace(
        r#"<orientation method="uniform" min="0,0,0" max="360,0,0"/>"#,
        r#"<orientation method="constant" values="45,0,0"/>"#,
    );
    let s = import_alone(&text).unwrap().scenario;
    assert_eq!(
        s.robots.groups[0].orientation,
        Draw::Constant { values: 45.0 }
    );
}

/// A `<distribute>` of boxes lays them out when the file is read, from its seed, named as
/// ARGoS names them; the same file gives the same boxes.
#[test]
fn distributed_boxes_are_drawn_from_the_file_s_seed() {
    let text = own().replace(
        "    <distribute>",
        r#"    <distribute>
      <position method="uniform" min="-2,0.5,0" max="2,2,0"/>
      <orientation method="uniform" min="0,0,0" max="360,0,0"/>
      <entity quantity="3" max_trials="10">
        <box id="o" size="0.2,0.2,0.2" movable="false"/>
      </entity>
    </distribute>
    <distribute>"#,
    );
    let a = import_alone(&text).unwrap();
    let boxes = &a.scenario.arena.boxes;
    let names: Vec<&str> = boxes[6..].iter().map(|b| b.name.as_str()).collect();
    assert_eq!(names, ["o0", "o1", "o2"]);
    for b in &boxes[6..] {
        assert!((-2.0..2.0).contains(&b.centre[0]) && (0.5..2.0).contains(&b.centre[1]));
        assert_eq!((b.size, b.height), ([0.2, 0.2], 0.2));
    }
    let again = import_alone(&text).unwrap();
    assert_eq!(&again.scenario.arena.boxes, boxes);
    let other = import_alone(&text.replace("random_seed=\"42\"", "random_seed=\"43\"")).unwrap();
    assert_ne!(&other.scenario.arena.boxes[6..], &boxes[6..]);
    assert!(
        a.warnings
            .join("\n")
            .contains("drawn once, when the file is read")
    );
}

/// C++ loop functions cannot run: the file says which, and the experiment is
/// `--experiment`'s; the study's label gives the chain study with the base's floor.
#[test]
fn loop_functions_are_named_and_the_experiment_is_chosen() {
    let text = own().replace(
        "  <controllers>",
        "  <loop_functions library=\"build/libforaging\" label=\"foraging_loop_functions\"/>\n  <controllers>",
    );
    let im = import_alone(&text).unwrap();
    assert_eq!(im.scenario.experiment, ExperimentKind::None);
    let w = im.warnings.join("\n");
    assert!(
        w.contains("alone.argos:10: <loop_functions> C++ loop functions \"foraging_loop_functions\" from \"build/libforaging\" cannot run here: the experiment is `none`"),
        "{w}"
    );
    let study = text.replace("foraging_loop_functions", "landmarks");
    let base = Scenario::default_landmarks();
    let im = import(
        &study,
        "s.argos",
        &data("argos"),
        &base,
        ImportOptions::default(),
    );
    // The study's targets and nest lie outside this 5 m arena: the chain study does not fit.
    let e = im.unwrap_err();
    assert!(
        e.contains("not valid") && e.contains("outside the arena"),
        "{e}"
    );
    let options = ImportOptions {
        experiment: Some(ExperimentKind::None),
        ..Default::default()
    };
    let im = import(&study, "s.argos", &data("argos"), &base, options).unwrap();
    assert_eq!(im.scenario.experiment, ExperimentKind::None);
    assert!(im.warnings.join("\n").contains("cannot run here"));
}

/// Every refusal names the file, the line and the element.
#[test]
fn what_cannot_be_read_is_refused_with_line_and_element() {
    let cases = [
        (
            own().replace("<arena size=\"5, 5, 1\" center=\"0,0,0.5\">", "<arena size=\"5, 5, 1\" center=\"0,0,0.5\">\n    <floor id=\"f\" source=\"image\" path=\"floor.png\"/>"),
            "alone.argos:32: <floor> attribute `path`: floor image `",
        ),
        (
            own().replace(" max_trials=\"100\"", ""),
            "alone.argos:49: <entity> attribute `max_trials`: missing",
        ),
        (
            own().replace("method=\"uniform\" min=\"-2.2", "method=\"poisson\" min=\"-2.2"),
            "alone.argos:47: <position> attribute `method`: \"poisson\" is not one of ARGoS's methods",
        ),
        (
            own().replace("min=\"-2.2,-2.2,0\" max=\"2.2,0,0\"", "min=\"2.2,-2.2,0\" max=\"-2.2,0,0\""),
            "alone.argos:47: <position> attribute `min`",
        ),
        (
            own().replace(
                r#"<position method="uniform" min="-2.2,-2.2,0" max="2.2,0,0"/>"#,
                r#"<position method="grid" center="0,0,0" distances="0.4,0.4,0" layout="3,3,1"/>"#,
            ),
            "alone.argos:47: <position> attribute `layout`: [3, 3, 1] has fewer points than the 10",
        ),
        (
            own().replace(
                r#"<position method="uniform" min="-2.2,-2.2,0" max="2.2,0,0"/>"#,
                r#"<position method="grid" center="0,0,0" distances="0.4,0.4,0" layout="3,x,1"/>"#,
            ),
            "alone.argos:47: <position> attribute `layout`: \"3,x,1\" is not three counts",
        ),
        (
            own().replace("<body position=\"-1.5,1.5,0\" orientation=\"90,0,0\"/>", "<body orientation=\"90,0,0\"/>"),
            "alone.argos:56: <body> attribute `position`: missing",
        ),
        (
            own().replace("id=\"block_b\"", "id=\"block_a\""),
            "alone.argos:43: <box> attribute `id`: \"block_a\" is also the id of the box at line 40",
        ),
    ];
    for (text, expected) in cases {
        let e = import_alone(&text).unwrap_err();
        assert!(e.contains(expected), "`{expected}` not in: {e}");
    }
    // No foot-bot at all: nothing would run.
    let file = own();
    let lines: Vec<&str> = file.lines().collect();
    let start = lines
        .iter()
        .position(|l| l.contains("<distribute>"))
        .unwrap();
    let end = lines
        .iter()
        .position(|l| l.contains("controller=\"circle\"/>"))
        .unwrap();
    let none = [&lines[..start], &lines[end + 1..]].concat().join("\n");
    let e = import_alone(&none).unwrap_err();
    assert!(e.contains("places no foot-bot"), "{e}");
    // Two hand-placed robots on one spot: the placement refuses the second.
    let twice = own().replace("position=\"1.5,1.8,0\"", "position=\"-1.5,1.5,0\"");
    let s = import_alone(&twice).unwrap().scenario;
    let e = world::World::new(&s, 42)
        .err()
        .expect("refused")
        .to_string();
    assert!(e.contains("robot 12") && e.contains("constant"), "{e}");
}

/// `--experiment` takes only the experiments' names.
#[test]
fn the_experiment_flag_takes_names() {
    assert_eq!(experiment_name("chain"), Ok(ExperimentKind::Chain));
    assert_eq!(experiment_name("none"), Ok(ExperimentKind::None));
    assert!(
        experiment_name("landmarks")
            .unwrap_err()
            .contains("chain, none")
    );
}

/// A file with one light: `<light>`'s attributes as the light entity, beside the sensor.
fn with_light(light: &str) -> String {
    OLD_STYLE.replace(
        "    <distribute>",
        &format!("    {light}\n    <distribute>"),
    )
}

const LAMP: &str = r#"<light id="lamp" position="1,0,0.5" orientation="0,0,0" color="yellow" intensity="2" medium="leds"/>"#;

#[test]
fn a_light_imports_as_an_arena_entity() {
    let im = import_text(&with_light(LAMP), None).unwrap();
    let l = &im.scenario.arena.lights;
    assert_eq!(l.len(), 1);
    assert_eq!(l[0].id, "lamp");
    assert_eq!(l[0].position, [1.0, 0.0, 0.5]);
    assert_eq!(l[0].colour, protocol::colour::Rgb(255, 255, 0));
    assert_eq!(l[0].intensity, 2.0);
    assert_eq!(l[0].medium.as_deref(), Some("leds"));
    let w = im.warnings.join("\n");
    assert!(!w.contains("<light>"), "{w}");
    // Written and read back as a scenario file.
    let back = Scenario::from_toml_str(&im.scenario.to_toml_string(), "back", &[]).unwrap();
    assert_eq!(back.arena.lights, im.scenario.arena.lights);
    // A turned light shines alike: said, not refused.
    let turned = LAMP.replace(r#"orientation="0,0,0""#, r#"orientation="90,0,0""#);
    let w = import_text(&with_light(&turned), None)
        .unwrap()
        .warnings
        .join("\n");
    assert!(
        w.contains("test.argos:18: <light> orientation [90.0, 0.0, 0.0]"),
        "{w}"
    );
}

/// Bad lights and ARGoS's missing `footbot_light` implementation are refused, naming the
/// file, the line and the attribute.
#[test]
fn a_bad_light_or_implementation_is_refused_with_line_and_attribute() {
    for (from, to, want) in [
        (
            r#"intensity="2""#,
            r#"intensity="nan""#,
            "test.argos:18: <light> attribute `intensity`: \"nan\" is not a finite number",
        ),
        (
            r#"intensity="2""#,
            r#"intensity="-1""#,
            "test.argos:18: <light> attribute `intensity`: -1 is negative",
        ),
        (
            r#"color="yellow""#,
            r#"color="sunset""#,
            "test.argos:18: <light> attribute `color`: `sunset` is neither a colour name nor r,g,b,a",
        ),
        (
            r#"position="1,0,0.5""#,
            r#"position="1,0""#,
            "test.argos:18: <light> attribute `position`",
        ),
        (
            r#"position="1,0,0.5""#,
            r#"position="1,0,-0.5""#,
            "lies below the floor",
        ),
        (
            r#" medium="leds""#,
            "",
            "test.argos:18: <light> attribute `medium`: missing",
        ),
    ] {
        let e = import_text(&with_light(&LAMP.replace(from, to)), None).unwrap_err();
        assert!(e.contains(want), "`{want}` not in: {e}");
    }
    let twice = with_light(&format!("{LAMP}\n    {LAMP}"));
    let e = import_text(&twice, None).unwrap_err();
    assert!(
        e.contains(
            "test.argos:19: <light> attribute `id`: \"lamp\" is also the id of the light at line 18"
        ),
        "{e}"
    );
    let default = OLD_STYLE.replace(
        r#"<footbot_light implementation="rot_z_only"/>"#,
        r#"<footbot_light implementation="default"/>"#,
    );
    let e = import_text(&default, None).unwrap_err();
    assert!(
        e.contains("test.argos:7: <footbot_light> attribute `implementation`: ARGoS has no implementation \"default\" of <footbot_light> (only rot_z_only): it stops at start-up"),
        "{e}"
    );
}

/// The noise of the base ground sensors, the camera and the wheels' actuator goes into their
/// tables (the actuator's general attributes before its wheel-specific ones, whatever their
/// order in the element), and ARGoS's generic light sensor declares its own table.
#[test]
fn the_last_devices_noise_and_the_generic_light_sensor_import() {
    let text = OLD_STYLE
        .replace(
            r#"<footbot_light implementation="rot_z_only"/>"#,
            r#"<light implementation="default" noise_level="0.02"/>
        <footbot_base_ground implementation="rot_z_only" noise_level="0.05"/>
        <colored_blob_omnidirectional_camera implementation="rot_z_only" medium="leds" noise_std_dev="0.05"/>"#,
        )
        .replace(
            r#"<params alpha="1"/>"#,
            r#"<actuators>
        <leds implementation="default" medium="leds"/>
        <differential_steering implementation="default" factor_stddev_left="0.2" factor_stddev="0.1" bias_stddev="0.01"/>
      </actuators>
      <params alpha="1"/>"#,
        )
        .replace(
            r#"<arena size="6,3,1">"#,
            r#"<arena size="6,3,1">
    <floor id="floor" source="loop_functions" pixels_per_meter="50"/>"#,
        );
    let im = import_text(&text, None).unwrap();
    let d = &im.scenario.devices;
    let w = im.warnings.join("\n");
    for attr in [
        "noise_level",
        "noise_std_dev",
        "bias_stddev",
        "factor_stddev",
    ] {
        assert!(!w.contains(attr), "{attr}: {w}");
    }
    assert_eq!(d.base_ground.as_ref().map(|b| b.noise_level), Some(0.05));
    assert_eq!(d.camera.as_ref().map(|c| c.noise_std_dev), Some(0.05));
    assert!(d.light.is_none());
    assert_eq!(d.generic_light.as_ref().map(|l| l.noise_level), Some(0.02));
    let wheels = d.wheels.as_ref().unwrap();
    assert_eq!(wheels.bias_stddev, [0.01, 0.01]);
    assert_eq!(wheels.factor_stddev, [0.2, 0.1]);
    assert_eq!(wheels.factor_avg, [1.0, 1.0]);
    // Written and read back, the tables hold the same.
    let back = Scenario::from_toml_str(&im.scenario.to_toml_string(), "written", &[]).unwrap();
    assert_eq!(back.devices, im.scenario.devices);
}

/// ARGoS stops at start-up when a ground sensor has no floor to read: the import too.
#[test]
fn a_ground_sensor_without_a_floor_is_refused() {
    let text = OLD_STYLE.replace(
        r#"<footbot_light implementation="rot_z_only"/>"#,
        r#"<footbot_base_ground implementation="rot_z_only"/>"#,
    );
    let e = import_text(&text, None).unwrap_err();
    assert!(
        e.contains("the arena has no <floor>, and <footbot_base_ground> reads the floor"),
        "{e}"
    );
    let with_floor = text.replace(
        r#"<arena size="6,3,1">"#,
        r#"<arena size="6,3,1"><floor id="f" source="loop_functions" pixels_per_meter="50"/>"#,
    );
    assert!(import_text(&with_floor, None).is_ok());
}

const COLUMN: &str = r#"<cylinder id="column" radius="0.2" height="0.5" movable="false"><body position="2,0,0" orientation="45,0,0"/></cylinder>"#;

/// A `<cylinder>` in either syntax imports as an arena entity, written and read back as a
/// scenario file; a movable one is imported static with a warning.
#[test]
fn a_cylinder_imports_as_an_arena_entity() {
    let im = import_text(&with_light(COLUMN), None).unwrap();
    let want = world::sim::scenario::CylinderSpec {
        id: "column".into(),
        centre: [2.0, 0.0],
        radius: 0.2,
        height: 0.5,
        movable: false,
        mass: None,
    };
    let c = &im.scenario.arena.cylinders;
    assert_eq!(c.len(), 2, "the pillar and the column");
    assert_eq!(c[1], want);
    let w = im.warnings.join("\n");
    assert!(!w.contains("test.argos:18"), "{w}");
    let back = Scenario::from_toml_str(&im.scenario.to_toml_string(), "back", &[]).unwrap();
    assert_eq!(back.arena.cylinders, im.scenario.arena.cylinders);
    let beta = r#"<cylinder id="column" radius="0.2" height="0.5" position="2,0,0" orientation="45,0,0"/>"#;
    let im = import_text(&with_light(beta), None).unwrap();
    assert_eq!(im.scenario.arena.cylinders[1], want);
    let movable = COLUMN.replace(r#"movable="false""#, r#"movable="true" mass="2""#);
    let w = import_text(&with_light(&movable), None)
        .unwrap()
        .warnings
        .join("\n");
    assert!(
        w.contains("test.argos:18: <cylinder> movable=\"true\": imported as a static cylinder"),
        "{w}"
    );
}

/// Under a `<dynamics2d>` engine a movable box or cylinder is imported movable, with its mass
/// (ARGoS's 1 kg without one), and written and read back as a scenario file; a bad `movable`
/// or `mass` is refused with the line and attribute.
#[test]
fn a_movable_body_imports_movable_under_dynamics2d() {
    let cylinder = r#"<cylinder id="can" radius="0.1" height="0.2" movable="true" mass="0.1"><body position="1,1,0" orientation="0,0,0"/></cylinder>"#;
    let crate_box = r#"<box id="crate" size="0.2,0.2,0.2" movable="true"><body position="-1,1,0" orientation="0,0,0"/></box>"#;
    let with = |extra: &str| own().replace("  </arena>", &format!("    {extra}\n  </arena>"));
    let im = import_alone(&with(&format!("{cylinder}\n{crate_box}"))).unwrap();
    let s = &im.scenario;
    assert_eq!(s.motion, MotionModel::Dynamics2d { iterations: 10 });
    let can = s.arena.cylinders.iter().find(|c| c.id == "can").unwrap();
    assert!(can.movable);
    assert_eq!(can.mass, Some(0.1));
    let b = s.arena.boxes.iter().find(|b| b.name == "crate").unwrap();
    assert!(b.movable);
    assert_eq!(b.mass, Some(world::sim::scenario::DEFAULT_MASS));
    let w = im.warnings.join("\n");
    assert!(!w.contains("movable"), "{w}");
    let back = Scenario::from_toml_str(&s.to_toml_string(), "back", &[]).unwrap();
    assert_eq!(back.arena.cylinders, s.arena.cylinders);
    assert_eq!(back.arena.boxes, s.arena.boxes);
    for (from, to, want) in [
        (
            r#"mass="0.1""#,
            r#"mass="-1""#,
            "<cylinder> attribute `mass`: \"-1\" must be a positive mass",
        ),
        (
            r#"mass="0.1""#,
            r#"mass="nan""#,
            "<cylinder> attribute `mass`",
        ),
        (
            r#"movable="true""#,
            r#"movable="yes""#,
            "<cylinder> attribute `movable`: \"yes\" is neither",
        ),
    ] {
        let e = import_alone(&with(&cylinder.replace(from, to))).unwrap_err();
        assert!(e.contains(want), "`{want}` not in: {e}");
    }
}

/// Bad cylinders are refused, naming the file, the line and the attribute.
#[test]
fn a_bad_cylinder_is_refused_with_line_and_attribute() {
    for (from, to, want) in [
        (
            r#"radius="0.2""#,
            r#"radius="0""#,
            "test.argos:18: <cylinder> attribute `radius`: \"0\" must be positive",
        ),
        (
            r#"height="0.5""#,
            r#"height="nan""#,
            "test.argos:18: <cylinder> attribute `height`: \"nan\" is not a finite number",
        ),
        (
            r#" height="0.5""#,
            "",
            "test.argos:18: <cylinder> attribute `height`: missing",
        ),
        (
            r#"position="2,0,0""#,
            r#"position="2,0""#,
            "test.argos:18: <body> attribute `position`",
        ),
        (
            r#"id="column""#,
            r#"id="pillar""#,
            "test.argos:18: <cylinder> attribute `id`: \"pillar\" is also the id of the cylinder at line 17",
        ),
    ] {
        let e = import_text(&with_light(&COLUMN.replace(from, to)), None).unwrap_err();
        assert!(e.contains(want), "`{want}` not in: {e}");
    }
}

/// `<floor source="image">`: the image, relative to the file's folder, decoded and stretched
/// over the arena; a path that is no image file is refused naming the file, the line, the
/// attribute and the image.
#[test]
fn an_image_floor_is_read_relative_to_the_file() {
    let floor = |path: &str| {
        own().replace(
            "<arena size=\"5, 5, 1\" center=\"0,0,0.5\">",
            &format!(
                "<arena size=\"5, 5, 1\" center=\"0,0,0.5\">\n    <floor id=\"f\" source=\"image\" {path}/>"
            ),
        )
    };
    let im = import_alone(&floor("path=\"black_edge.png\"")).unwrap();
    let f = &im.scenario.floor;
    let image = f.decoded.as_ref().expect("decoded");
    assert_eq!((image.width(), image.height()), (8, 8));
    assert!(
        f.image.as_ref().unwrap().ends_with("black_edge.png"),
        "{f:?}"
    );
    assert!(Path::new(f.image.as_ref().unwrap()).is_absolute(), "{f:?}");
    assert!(
        !im.warnings.join("\n").contains("<floor>"),
        "{:?}",
        im.warnings
    );
    for (path, want) in [
        ("", "alone.argos:32: <floor> attribute `path`: missing"),
        (
            "path=\" \"",
            "alone.argos:32: <floor> attribute `path`: empty",
        ),
        ("path=\"no-such.png\"", "no-such.png`: cannot be opened"),
        ("path=\".\"", "is a folder, not an image file"),
        (
            "path=\"obstacles.argos\"",
            "obstacles.argos`: is not an image",
        ),
    ] {
        let e = import_alone(&floor(path)).unwrap_err();
        assert!(e.contains(want), "{path}: {e}");
        assert!(e.starts_with("alone.argos:32: <floor>"), "{path}: {e}");
    }
}

/// `<loop_functions script reads>` is loop functions in Lua: the experiment `lua`, the
/// script beside the file, the names it reads in the controllers' report slots; more names
/// than a report holds are refused.
#[test]
fn lua_loop_functions_import_with_their_script_and_reads() {
    let text = own().replace(
        "  <controllers>",
        "  <loop_functions label=\"lua\" script=\"loop.lua\" reads=\"on_spot, in_chain\"/>\n  <controllers>",
    );
    let im = import_alone(&text).unwrap();
    let s = &im.scenario;
    assert_eq!(s.experiment, ExperimentKind::Lua);
    let lf = s.loop_functions.as_ref().unwrap();
    assert_eq!(lf.reads, ["on_spot", "in_chain"]);
    assert!(Path::new(&lf.script).is_absolute() && lf.script.ends_with("argos/loop.lua"));
    let names: Vec<&str> = s.controller.report.iter().map(|(_, n)| n).collect();
    assert_eq!(names, ["on_spot", "in_chain"]);
    assert!(
        !im.warnings.join("\n").contains("cannot run here"),
        "{:?}",
        im.warnings
    );
    let e = import_alone(&text.replace("on_spot, in_chain", "a b c d e")).unwrap_err();
    assert!(
        e.contains("<loop_functions>") && e.contains("at most 4"),
        "{e}"
    );
}

fn ranges() -> String {
    std::fs::read_to_string(data("argos/rab_ranges.argos")).unwrap()
}

/// Foot-bots whose attributes differ: each group keeps what its robots' devices have of their
/// own (a range, a data size), each robot's rig says its own data size, and the scenario
/// writes back as it was read; foot-bots that all say the same make it the table's, as one
/// always did.
#[test]
fn foot_bots_of_different_attributes_keep_their_own() {
    let im = import_alone(&ranges()).unwrap();
    let s = &im.scenario;
    let own: Vec<String> = s
        .robots
        .groups
        .iter()
        .map(|g| g.devices.to_string().trim().replace('\n', "; "))
        .collect();
    assert_eq!(
        own,
        [
            "[rab]; range = 0.8",
            "[rab]; range = 2.5",
            "[rab]; data_size = 4",
            "[rab]; data_size = 4"
        ],
        "the table's range is the base's 1.5"
    );
    assert_eq!(s.devices.range_and_bearing.as_ref().unwrap().range, 1.5);
    let sizes: Vec<Option<usize>> = s
        .rigs()
        .iter()
        .map(|r| r.range_and_bearing.get().map(|c| c.data_size()))
        .collect();
    assert_eq!(sizes, [10, 10, 10, 10, 10, 10, 4, 4].map(Some));
    assert_eq!(s.rig_of(7), s.rigs()[6]);
    let w = im.warnings.join("\n");
    assert!(
        !w.contains("rab_range") && !w.contains("rab_data_size"),
        "{w}"
    );
    let back = Scenario::from_toml_str(&render(&im, "alone.argos", "the study"), "r", &[]).unwrap();
    assert_eq!(&back, s);
    world::World::new(s, 11).unwrap();

    let same = ranges()
        .replace(r#"rab_range="0.8""#, r#"rab_range="2""#)
        .replace(r#"rab_range="2.5""#, r#"rab_range="2""#)
        .replace(r#"rab_range="1.5" rab_data_size="4""#, r#"rab_range="2""#);
    let s = import_alone(&same).unwrap().scenario;
    assert!(s.robots.groups.iter().all(|g| g.devices.is_empty()));
    assert_eq!(s.devices.range_and_bearing.as_ref().unwrap().range, 2.0);
}

/// A foot-bot attribute a device refuses is an error naming the file, the line, the element
/// and the attribute.
#[test]
fn a_bad_foot_bot_attribute_is_refused_with_line_and_attribute() {
    for (from, to, want) in [
        (
            r#"rab_data_size="4""#,
            r#"rab_data_size="12""#,
            "alone.argos:43: <foot-bot> attribute `rab_data_size`: 12 bytes: a message carries at most 10",
        ),
        (
            r#"rab_data_size="4""#,
            r#"rab_data_size="2.5""#,
            "alone.argos:43: <foot-bot> attribute `rab_data_size`: 2.5 is not a whole number",
        ),
        (
            r#"rab_data_size="4""#,
            r#"rab_data_size="four""#,
            "alone.argos:43: <foot-bot> attribute `rab_data_size`: \"four\" is not a finite number",
        ),
        (
            r#"rab_range="1.5""#,
            r#"rab_range="0""#,
            "alone.argos:43: <foot-bot>: rab.range: must be a positive finite number, got 0",
        ),
    ] {
        let text = ranges().replacen(from, to, 1);
        let e = import_alone(&text).unwrap_err();
        assert!(e.contains(want), "{e}");
    }
}

/// The camera's LED medium's `grid_size` and the arena's height are the camera's grid; a
/// `grid_size` ARGoS could not parse is refused with the line.
#[test]
fn the_led_medium_s_grid_imports_with_the_arena_s_height() {
    let camera = with_light(LAMP)
        .replace(
            "<footbot_light implementation=\"rot_z_only\"/>",
            "<footbot_light implementation=\"rot_z_only\"/>\n        <colored_blob_omnidirectional_camera implementation=\"rot_z_only\" medium=\"leds\"/>",
        )
        .replace(
            "</argos-configuration>",
            "  <media><led id=\"leds\" grid_size=\"4,4,8\"/></media>\n</argos-configuration>",
        );
    let im = import_text(&camera, None).unwrap();
    let s = &im.scenario;
    assert_eq!(
        s.devices.camera.as_ref().unwrap().grid_size,
        Some([4, 4, 8])
    );
    // ARGoS's arena is centred on the origin unless it says otherwise.
    assert_eq!(s.arena.z, [-0.5, 0.5]);
    let tall = camera.replace(r#"size="6,3,1""#, r#"size="6,3,2" center="0,0,1""#);
    assert_ne!(tall, camera, "the file's arena");
    let s = import_text(&tall, None).unwrap().scenario;
    assert_eq!(s.arena.z, [0.0, 2.0]);
    let bad = camera.replace("4,4,8", "4,0,8");
    let e = import_text(&bad, None).unwrap_err();
    assert!(
        e.contains("<led> attribute `grid_size`: \"4,0,8\" is not three whole numbers"),
        "{e}"
    );
}
