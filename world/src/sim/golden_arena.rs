//! Golden files of both layouts as cases ready to run. The study's four files
//! (`crate::sim::conformance`) share one arena; the others (`positioning.json`, `wheels.json`,
//! `light.json`, ...; `tests/data/argos-golden/README.md`, *The new files*) bring each case's
//! own arena, entities and controllers. A case of those becomes the scenario it describes: its
//! arena's bounds, its boxes, its robots' devices as its controller declares them (with the
//! study's tables where a device needs a scenario's geometry), its tick rate, no floor
//! pattern and no experiment.
//!
//! What the world does not simulate refuses the case that needs it, with the reason, and the
//! file's other cases still run: cylinders, image floors, noise, movable boxes, a
//! sensor or attribute no device reads, a script action other than the wheels', the LEDs' and
//! the camera's, a case
//! ARGoS itself stopped. Readings of tick 0 (inside ARGoS's `init()`) are not compared: the world senses
//! from its first step on.

use std::collections::BTreeMap;

use serde::Deserialize;
use serde::de::IgnoredAny;
use serde_json::Value;

use crate::devices::{ARGOS, ArgosDevice, GoldenCases, Specs};
use crate::sim::conformance::{
    GoldenBox, GoldenCase, GoldenError, GoldenFile, GoldenRobot, GoldenTick, MAX_TICK,
};
use crate::sim::golden::{OwnArena, RawTick};
use crate::sim::scenario::{LightSpec, Scenario};
use protocol::colour::Rgb;

/// One case ready to run: the file as the case sees it (its boxes, its tick rate), the case,
/// and the scenario it runs in.
#[derive(Clone, Debug)]
pub struct Runnable {
    pub file: GoldenFile,
    pub case: GoldenCase,
    pub base: Scenario,
}

/// One case of a file: ready to run, or refused with the reason.
#[derive(Clone, Debug)]
pub struct Entry {
    pub name: String,
    pub case: Result<Runnable, String>,
}

/// Reads a golden file of either layout; `file` names it in messages, `study` is the scenario
/// the study's files run in and whose device tables the other files' controllers get.
pub fn read(text: &str, file: &str, study: &Scenario) -> Result<Vec<Entry>, GoldenError> {
    let top = |field: &str, problem: String| GoldenError {
        file: file.to_string(),
        case: None,
        field: field.to_string(),
        problem,
    };
    let root: Value =
        serde_json::from_str(text).map_err(|e| top("", format!("not valid JSON: {e}")))?;
    if root.get("arena_boxes").is_some() {
        let parsed = GoldenFile::parse(text, file)?;
        let shared = GoldenFile {
            cases: Vec::new(),
            ..parsed.clone()
        };
        return Ok(parsed
            .cases
            .into_iter()
            .map(|case| Entry {
                name: case.name.clone(),
                case: Ok(Runnable {
                    file: shared.clone(),
                    case,
                    base: study.clone(),
                }),
            })
            .collect());
    }
    let raw: RawFile = serde_path_to_error::deserialize(&root)
        .map_err(|e| top(&e.path().to_string(), e.into_inner().to_string()))?;
    Ok(raw
        .cases
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let name = v
                .get("name")
                .and_then(Value::as_str)
                .map_or_else(|| format!("#{}", i + 1), str::to_string);
            let case = runnable(v, file, study);
            Entry { name, case }
        })
        .collect())
}

/// The top level of a file whose cases bring their own arena: what the generator wrote about
/// ARGoS (read and not kept), and the cases.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    #[serde(rename = "argos_version")]
    _argos_version: Option<IgnoredAny>,
    #[serde(rename = "argos_commit")]
    _argos_commit: Option<IgnoredAny>,
    #[serde(rename = "argos_commit_date")]
    _argos_commit_date: Option<IgnoredAny>,
    #[serde(rename = "argos_repo")]
    _argos_repo: Option<IgnoredAny>,
    #[serde(rename = "build")]
    _build: Option<IgnoredAny>,
    #[serde(rename = "physics_engine")]
    _physics_engine: Option<IgnoredAny>,
    #[serde(rename = "generator")]
    _generator: Option<IgnoredAny>,
    #[serde(rename = "configuration")]
    _configuration: Option<IgnoredAny>,
    #[serde(rename = "description")]
    _description: Option<IgnoredAny>,
    #[serde(rename = "units")]
    _units: Option<IgnoredAny>,
    cases: Vec<Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCase {
    name: String,
    #[serde(rename = "description")]
    _description: Option<IgnoredAny>,
    #[serde(rename = "checks")]
    _checks: Option<IgnoredAny>,
    arena: RawArena,
    floor: Option<IgnoredAny>,
    boxes: Vec<RawBox>,
    cylinders: Vec<IgnoredAny>,
    lights: Vec<RawLight>,
    robots: Vec<RawRobot>,
    controllers: BTreeMap<String, RawController>,
    /// ARGoS's media: the world's range-and-bearing medium is the device's own, and the LED
    /// medium is the cameras' (its grid as `CLEDMedium` makes it by default).
    media: Option<Vec<BTreeMap<String, Value>>>,
    framework: RawFramework,
    argos_exit_code: i64,
    argos_stderr: String,
    readings: Vec<RawTick<OwnArena>>,
    /// Other entities' poses per tick (pushed cylinders), which no device reads.
    #[serde(rename = "entity_poses")]
    _entity_poses: Option<IgnoredAny>,
    noise: Option<IgnoredAny>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawArena {
    size: [f64; 3],
    center: [f64; 3],
    /// How ARGoS indexes its entities (`positional_index`), which changes no reading here.
    #[serde(rename = "attributes")]
    _attributes: Option<IgnoredAny>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBox {
    id: String,
    size: [f64; 3],
    position: [f64; 3],
    orientation_deg: [f64; 3],
    movable: bool,
    mass: Option<f64>,
}

/// A light entity as the generator wrote it: ARGoS's colour name and its r, g, b.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLight {
    id: String,
    position: [f64; 3],
    color: String,
    color_rgb: [u8; 3],
    intensity: f64,
    medium: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRobot {
    id: String,
    position: [f64; 3],
    yaw_deg: f64,
    attributes: BTreeMap<String, Value>,
    controller: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawController {
    sensors: Vec<BTreeMap<String, Value>>,
    actuators: Vec<BTreeMap<String, Value>>,
    plan: Vec<Vec<Value>>,
    #[serde(rename = "dump")]
    _dump: Option<IgnoredAny>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFramework {
    ticks_per_second: f64,
    #[serde(rename = "random_seed")]
    _random_seed: Option<IgnoredAny>,
    #[serde(rename = "threads")]
    _threads: Option<IgnoredAny>,
    #[serde(rename = "length")]
    _length: Option<IgnoredAny>,
}

/// The devices one controller declares, in its `<actuators>` then `<sensors>` order; a
/// refusal names the element or attribute no device reads.
fn declared(id: &str, c: &RawController) -> Result<Vec<&'static ArgosDevice>, String> {
    let mut found = Vec::new();
    for (list, sensor) in [(&c.actuators, false), (&c.sensors, true)] {
        for e in list {
            let element = e.get("element").and_then(Value::as_str).unwrap_or("");
            let kind = if sensor { "sensor" } else { "actuator" };
            let device = ARGOS.iter().find(|d| {
                let name = if sensor {
                    d.names.argos_sensor
                } else {
                    d.names.argos_actuator
                };
                name == Some(element)
            });
            let Some(device) = device else {
                if !sensor {
                    // An actuator no device has changes no reading of these cases.
                    continue;
                }
                return Err(format!(
                    "controller `{id}`: {kind} <{element}> is not simulated"
                ));
            };
            if let Some(a) = e
                .keys()
                .find(|a| *a != "element" && !device.ignored.contains(&a.as_str()))
            {
                return Err(format!(
                    "controller `{id}`: attribute `{a}` of {kind} <{element}> is not simulated"
                ));
            }
            if let Some(why) = device.refuses(e.get("implementation").and_then(Value::as_str)) {
                return Err(format!("controller `{id}`: {why}"));
            }
            found.push(device);
        }
    }
    Ok(found)
}

/// What a controller's plan (`[when, action, args...]`) sets, each from the first tick it
/// acts: `when` is `"init"` (acts from tick 1), a tick t (set in step t, acts from t + 1) or
/// `"every"` (init and every step: from tick 1).
#[derive(Default)]
struct Plan {
    /// `wheels L R`: left, right.
    speeds: Vec<(u64, f64, f64)>,
    /// `leds_all COLOUR` (no LED), `led I COLOUR` (LED I - 1); COLOUR a name or r g b.
    leds: Vec<(u64, Option<usize>, Rgb)>,
    /// `cam on|off`.
    camera: Vec<(u64, bool)>,
}

/// Reads a controller's plan; an action other than the wheels', the LEDs' and the camera's
/// refuses the case.
fn plan(actions: &[Vec<Value>]) -> Result<Plan, String> {
    let mut p = Plan::default();
    for (i, a) in actions.iter().enumerate() {
        let action = a.get(1).and_then(Value::as_str).unwrap_or("");
        let from = match a.first() {
            Some(Value::String(w)) if w == "init" || w == "every" => 1,
            Some(w) => match w.as_u64() {
                Some(t) if t < MAX_TICK => t + 1,
                _ => return Err(format!("plan[{i}]: `{w}` is not init, every or a tick")),
            },
            None => return Err(format!("plan[{i}]: an empty action")),
        };
        let colour = |args: &[Value]| -> Result<Rgb, String> {
            let words: Vec<Value>;
            let args = match args {
                // `"R G B"`: dump.lua's three numbers in one word.
                [Value::String(s)] if s.split_whitespace().count() == 3 => {
                    words = s
                        .split_whitespace()
                        .map(|w| w.parse::<u64>().map_or(Value::Null, Value::from))
                        .collect();
                    &words[..]
                }
                other => other,
            };
            match args {
                [Value::String(name)] => Rgb::from_argos(name),
                [r, g, b] => {
                    let c = |v: &Value| v.as_u64().filter(|x| *x <= 255).map(|x| x as u8);
                    match (c(r), c(g), c(b)) {
                        (Some(r), Some(g), Some(b)) => Ok(Rgb(r, g, b)),
                        _ => Err("red, green and blue are numbers of 0 to 255".into()),
                    }
                }
                _ => Err("a colour is a name or red, green and blue".into()),
            }
            .map_err(|e| format!("plan[{i}]: `{action}`: {e}"))
        };
        match action {
            "wheels" => {
                let (Some(l), Some(r), 4) = (
                    a.get(2).and_then(Value::as_f64),
                    a.get(3).and_then(Value::as_f64),
                    a.len(),
                ) else {
                    return Err(format!("plan[{i}]: `wheels` takes two numbers"));
                };
                p.speeds.push((from, l, r));
            }
            "leds_all" => p.leds.push((from, None, colour(&a[2..])?)),
            "led" => {
                let led = a
                    .get(2)
                    .and_then(Value::as_u64)
                    .filter(|k| (1..=13).contains(k));
                let Some(led) = led else {
                    return Err(format!("plan[{i}]: `led` takes an LED of 1 to 13"));
                };
                p.leds
                    .push((from, Some(led as usize - 1), colour(&a[3..])?));
            }
            "cam" => match a.get(2).and_then(Value::as_str) {
                Some("on") if a.len() == 3 => p.camera.push((from, true)),
                Some("off") if a.len() == 3 => p.camera.push((from, false)),
                _ => return Err(format!("plan[{i}]: `cam` takes on or off")),
            },
            _ => {
                return Err(format!(
                    "plan[{i}]: action `{action}` is not replayed (only `wheels`, `leds_all`, `led` and `cam`)"
                ));
            }
        }
    }
    // In the order they act: a later call in the same step wins (the sort is stable).
    p.speeds.sort_by_key(|s| s.0);
    p.leds.sort_by_key(|s| s.0);
    p.camera.sort_by_key(|s| s.0);
    Ok(p)
}

/// A number as the generator wrote an XML attribute: a JSON number, or a string of one.
fn attribute_number(v: &Value) -> Option<f64> {
    v.as_f64()
        .or_else(|| v.as_str().and_then(|s| s.trim().parse().ok()))
}

fn runnable(v: &Value, file: &str, study: &Scenario) -> Result<Runnable, String> {
    let raw: RawCase = serde_path_to_error::deserialize(v).map_err(|e| {
        let path = e.path().to_string();
        format!("{file}: field `{path}`: {}", e.into_inner())
    })?;
    let at = |why: String| format!("{file}: case `{}`: {why}", raw.name);
    let refuse = |why: String| Err(at(why));
    if raw.argos_exit_code != 0 {
        let first = raw.argos_stderr.lines().find(|l| !l.trim().is_empty());
        return refuse(format!(
            "ARGoS stopped with exit code {} ({})",
            raw.argos_exit_code,
            first.unwrap_or("no message")
        ));
    }
    if raw.floor.is_some() {
        return refuse("a floor entity (image or loop functions) is not simulated".into());
    }
    if !raw.cylinders.is_empty() {
        return refuse(format!(
            "{} cylinder(s): cylinders are not simulated",
            raw.cylinders.len()
        ));
    }
    let mut lights = Vec::new();
    for l in &raw.lights {
        let colour = Rgb::from_argos(&l.color).map_err(|e| at(format!("light `{}`: {e}", l.id)))?;
        let [r, g, b] = l.color_rgb;
        if colour != Rgb(r, g, b) {
            return refuse(format!(
                "light `{}`: color {:?} is not color_rgb {:?}",
                l.id, l.color, l.color_rgb
            ));
        }
        lights.push(LightSpec {
            id: l.id.clone(),
            position: l.position,
            colour,
            intensity: l.intensity,
            medium: l.medium.clone(),
        });
    }
    for m in raw.media.iter().flatten() {
        if m.get("element").and_then(Value::as_str) == Some("led")
            && let Some(a) = m.keys().find(|k| *k != "element" && *k != "id")
        {
            return refuse(format!(
                "attribute `{a}` of the LED medium is not simulated (its grid has ARGoS's default cells)"
            ));
        }
    }
    if raw.noise.is_some() {
        return refuse("noise is not simulated".into());
    }
    let mut boxes = Vec::new();
    for b in &raw.boxes {
        if b.movable || b.mass.is_some() {
            return refuse(format!("box `{}`: movable boxes are not simulated", b.id));
        }
        if b.orientation_deg[1] != 0.0 || b.orientation_deg[2] != 0.0 || b.position[2] != 0.0 {
            return refuse(format!(
                "box `{}`: only boxes standing on the floor, turned about z, are simulated",
                b.id
            ));
        }
        if b.size.iter().any(|s| *s < 0.0) {
            return refuse(format!("box `{}`: sizes must not be negative", b.id));
        }
        boxes.push(GoldenBox {
            id: b.id.clone(),
            size: b.size,
            position: b.position,
            yaw_deg: b.orientation_deg[0],
        });
    }
    // Every robot's controller must declare the same devices: the world's robots share one
    // rig.
    let mut devices: Option<Vec<&'static ArgosDevice>> = None;
    for r in &raw.robots {
        let Some(c) = raw.controllers.get(&r.controller) else {
            return refuse(format!(
                "robot `{}`: controller `{}` is not in `controllers`",
                r.id, r.controller
            ));
        };
        let mine = declared(&r.controller, c).map_err(at)?;
        match &devices {
            Some(d) if d.iter().map(|x| x.names).ne(mine.iter().map(|x| x.names)) => {
                return refuse(
                    "the robots' controllers declare different devices: the world's robots share one rig"
                        .into(),
                );
            }
            Some(_) => {}
            None => devices = Some(mine),
        }
    }
    let rig: Vec<&'static ArgosDevice> = devices.unwrap_or_default();
    let is_declared = |n: &protocol::devices::Names| rig.iter().any(|d| d.names == *n);
    let mut specs: Specs = study.devices.clone();
    specs.keep_declared(&is_declared);
    specs.declare_argos(&is_declared);
    for d in &rig {
        if let Some(key) = d.names.scenario_key
            && !specs.declares(key)
        {
            return refuse(format!(
                "the controller declares <{}>, which needs a [{key}] table the study's scenario does not have",
                d.names
                    .argos_sensor
                    .or(d.names.argos_actuator)
                    .unwrap_or(key)
            ));
        }
    }
    // The robots' own attributes (`rab_range`), the same for every robot.
    if let Some(first) = raw.robots.first() {
        if raw.robots.iter().any(|r| r.attributes != first.attributes) {
            return refuse(
                "the robots' attributes differ: the world's robots share one rig".into(),
            );
        }
        let mut read = Vec::new();
        specs
            .import_entity(&mut |name| {
                read.push(name.to_string());
                match first.attributes.get(name) {
                    None => Ok(None),
                    Some(v) => attribute_number(v)
                        .map(Some)
                        .ok_or_else(|| format!("attribute `{name}` is not a number")),
                }
            })
            .map_err(at)?;
        if let Some(a) = first.attributes.keys().find(|a| !read.contains(a)) {
            return refuse(format!(
                "robot attribute `{a}` is not simulated by the declared devices"
            ));
        }
    }
    let mut robots = Vec::new();
    for r in &raw.robots {
        let number = r.id.strip_prefix("fb").and_then(|n| n.parse::<u8>().ok());
        let Some(number) = number else {
            return refuse(format!(
                "robot `{}`: the id is not `fb` followed by a number from 0 to 255",
                r.id
            ));
        };
        if r.position[2] != 0.0 {
            return refuse(format!(
                "robot `{}`: robots stand on the floor (z = 0)",
                r.id
            ));
        }
        if robots.iter().any(|o: &GoldenRobot| o.id == r.id) {
            return refuse(format!("robot `{}` is declared twice", r.id));
        }
        robots.push(GoldenRobot {
            id: r.id.clone(),
            number,
            x: r.position[0],
            y: r.position[1],
            yaw_deg: r.yaw_deg,
        });
    }
    if robots.is_empty() {
        return refuse("a case needs at least one robot".into());
    }
    let mut devices = GoldenCases::default();
    for (r, g) in raw.robots.iter().zip(&robots) {
        let c = &raw.controllers[&r.controller];
        let p = plan(&c.plan).map_err(|e| at(format!("controller `{}`: {e}", r.controller)))?;
        if !p.speeds.is_empty() {
            devices.wheels.by_robot.insert(g.number, p.speeds);
        }
        if !p.leds.is_empty() {
            devices.leds.by_robot.insert(g.number, p.leds);
        }
        if !p.camera.is_empty() {
            devices.camera.by_robot.insert(g.number, p.camera);
        }
    }
    let mut readings: Vec<GoldenTick> = Vec::new();
    for (i, t) in raw.readings.into_iter().enumerate() {
        // Inside `init()`: the world has no frame before its first step.
        if t.tick == 0 {
            continue;
        }
        if t.tick > MAX_TICK {
            return refuse(format!("readings[{i}].tick: must be at most {MAX_TICK}"));
        }
        if readings.last().is_some_and(|r| r.tick >= t.tick) {
            return refuse(format!(
                "readings[{i}].tick: ticks must be listed in increasing order"
            ));
        }
        let mut frames = vec![None; robots.len()];
        for (id, frame) in t.robots {
            let Some(k) = robots.iter().position(|r| r.id == id) else {
                return refuse(format!(
                    "readings[{i}].robots.{id}: robot `{id}` is not declared in `robots`"
                ));
            };
            frames[k] = Some(frame.0);
        }
        readings.push(GoldenTick {
            tick: t.tick,
            robots: frames,
        });
    }
    let tps = raw.framework.ticks_per_second;
    if !(tps > 0.0 && tps.is_finite()) {
        return refuse("framework.ticks_per_second must be positive".into());
    }
    let (size, centre) = (raw.arena.size, raw.arena.center);
    if !(size[0] > 0.0 && size[1] > 0.0) {
        return refuse("arena.size must be positive".into());
    }
    let mut base = study.own_arena(
        &raw.name,
        tps,
        [centre[0] - size[0] / 2.0, centre[1] - size[1] / 2.0],
        [centre[0] + size[0] / 2.0, centre[1] + size[1] / 2.0],
    );
    base.arena.lights = lights;
    base.devices = specs;
    Ok(Runnable {
        file: GoldenFile {
            file: file.to_string(),
            ticks_per_second: Some(tps),
            arena_boxes: boxes,
            cases: Vec::new(),
        },
        case: GoldenCase {
            name: raw.name,
            robots,
            extra_boxes: Vec::new(),
            readings,
            devices,
        },
        base,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped(name: &str) -> Vec<Entry> {
        let path = crate::sim::conformance::shipped_dir().join(name);
        let text = std::fs::read_to_string(&path).expect("shipped file");
        read(&text, name, &Scenario::default_landmarks()).expect("parses")
    }

    #[test]
    fn the_study_layout_runs_in_the_study_s_scenario() {
        let entries = shipped("ground.json");
        assert!(!entries.is_empty());
        for e in &entries {
            let r = e.case.as_ref().expect("runnable");
            assert_eq!(r.base, Scenario::default_landmarks());
            assert!(!r.file.arena_boxes.is_empty());
        }
    }

    #[test]
    fn a_case_runs_in_its_own_arena_with_its_controller_s_devices() {
        let entries = shipped("positioning.json");
        let r = entries[0].case.as_ref().expect("runnable");
        assert_eq!(r.base.arena.min, [-2.0, -2.0]);
        assert_eq!(r.base.arena.max, [2.0, 2.0]);
        assert!(r.base.devices.positioning.is_some());
        assert!(r.base.devices.proximity.is_none());
        assert!(r.base.devices.wheels.is_some());
        assert_eq!(r.case.robots.len(), 22);
        // Tick 0 (inside init()) is left out.
        assert_eq!(r.case.readings[0].tick, 1);
    }

    #[test]
    fn what_the_world_does_not_simulate_refuses_its_case_and_says_why() {
        let mut v: Value = serde_json::from_str(
            &std::fs::read_to_string(
                crate::sim::conformance::shipped_dir().join("positioning.json"),
            )
            .expect("read"),
        )
        .expect("json");
        v["cases"][0]["cylinders"] = serde_json::json!([{"id": "c"}]);
        v["cases"][1]["controllers"]["ctrl"]["sensors"][0]["pos_noise_range"] =
            serde_json::json!("-0.1:0.1");
        let entries = read(
            &v.to_string(),
            "edited.json",
            &Scenario::default_landmarks(),
        )
        .expect("the file parses");
        let why = |k: usize| entries[k].case.as_ref().err().cloned().unwrap_or_default();
        assert!(why(0).contains("cylinders are not simulated"), "{}", why(0));
        assert!(why(0).contains("case `positioning_yaws`"), "{}", why(0));
        assert!(
            why(1).contains("attribute `pos_noise_range` of sensor <positioning>"),
            "{}",
            why(1)
        );
    }

    #[test]
    fn a_malformed_case_is_refused_naming_the_field() {
        let mut v: Value = serde_json::from_str(
            &std::fs::read_to_string(
                crate::sim::conformance::shipped_dir().join("positioning.json"),
            )
            .expect("read"),
        )
        .expect("json");
        v["cases"][1]["robots"][0]["yaw_deg"] = serde_json::json!("north");
        let entries = read(
            &v.to_string(),
            "edited.json",
            &Scenario::default_landmarks(),
        )
        .expect("the file parses");
        let why = entries[1].case.as_ref().err().cloned().unwrap_or_default();
        assert!(why.contains("robots[0].yaw_deg"), "{why}");
        assert!(entries[0].case.is_ok());
    }
}
