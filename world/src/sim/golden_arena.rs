//! Golden files of both layouts as cases ready to run. The study's four files
//! (`crate::sim::conformance`) share one arena; the others (`positioning.json`, `wheels.json`,
//! `light.json`, ...; `tests/data/argos-golden/README.md`, *The new files*) bring each case's
//! own arena, entities and controllers. A case of those becomes the scenario it describes: its
//! arena's bounds, its boxes and cylinders, its robots' devices as its controller declares them (with the
//! study's tables where a device needs a scenario's geometry), its tick rate, its floor (an
//! image, relative to the golden file's folder, or the white of ARGoS's default loop
//! functions), no experiment, and ARGoS's dynamics2d motion (`crate::sim::motion::dynamics2d`),
//! the engine the file says it was made with. (The study's four files keep the study's
//! scenario: their robots never drive.)
//!
//! What the world does not simulate refuses the case that needs it, with the reason, and the
//! file's other cases still run: an image that cannot be read, a movable body without a
//! positive mass, a sensor or attribute no device reads, a script action other than the wheels', the range and
//! bearing's, the scanner's drive, the LEDs' and the camera's. A case ARGoS itself stopped on
//! checks what the world does with it instead (`crate::sim::golden_stops`). Readings of tick 0
//! (inside ARGoS's `init()`) are not compared: the world senses from its first step on.

use std::collections::BTreeMap;
use std::sync::Arc;

use serde::Deserialize;
use serde::de::IgnoredAny;
use serde_json::Value;

use crate::devices::camera::parse_grid_size;
use crate::devices::distance_scanner::{GoldenSetup, ScannerMode};
use crate::devices::range_and_bearing::Write as RabWrite;
use crate::devices::wheels::Call as WheelsCall;
use crate::devices::{ARGOS, ArgosDevice, GoldenCases, Specs};
use crate::sim::conformance::{
    GoldenBox, GoldenCase, GoldenError, GoldenFile, GoldenRobot, GoldenTick, MAX_TICK, ObjectPose,
};
use crate::sim::floor::FloorImage;
use crate::sim::golden::{OwnArena, RawTick};
use crate::sim::golden_stops::{self, ArgosStop, Stop};
use crate::sim::motion::MotionModel;
use crate::sim::motion::dynamics2d::DEFAULT_ITERATIONS;
use crate::sim::noise_check::{Channel, NoiseCase};
use crate::sim::scenario::{CylinderSpec, Draw, LightSpec, RobotGroup, Scenario};
use protocol::colour::Rgb;
use protocol::devices::byte_of;
use protocol::devices::range_and_bearing::PAYLOAD_BYTES;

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
    /// For a case ARGoS itself stopped on: what it said, and what `case` checks of the world
    /// instead (its refusal, or the readings it must give).
    pub argos_stopped: Option<ArgosStop>,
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
                argos_stopped: None,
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
    let motion = motion(raw.physics_engine.as_deref());
    Ok(raw
        .cases
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let name = v
                .get("name")
                .and_then(Value::as_str)
                .map_or_else(|| format!("#{}", i + 1), str::to_string);
            let (case, argos_stopped) = match stop_of(v) {
                None => (runnable(v, file, study, None), None),
                Some(Err(why)) => (Err(format!("{file}: case `{name}`: {why}")), None),
                Some(Ok(stop)) => (runnable(v, file, study, Some(&stop)), Some(stop)),
            };
            let case = motion.clone().and_then(|m| {
                case.map(|mut r| {
                    r.base.motion = m;
                    r.case.motion = m;
                    r
                })
            });
            Entry {
                name,
                case,
                argos_stopped,
            }
        })
        .collect())
}

/// The motion model of the cases of a file made with `engine`: ARGoS's dynamics2d as its
/// `<dynamics2d>` element has it by default (the generator's template sets nothing), which
/// a file that names no engine was made with too; another engine refuses every case.
fn motion(engine: Option<&str>) -> Result<MotionModel, String> {
    match engine.map(|e| e.split_whitespace().next().unwrap_or("")) {
        None | Some("dynamics2d") => Ok(MotionModel::Dynamics2d {
            iterations: DEFAULT_ITERATIONS,
        }),
        Some(other) => Err(format!(
            "physics_engine {other:?} is not simulated (the world moves robots as dynamics2d does)"
        )),
    }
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
    /// The engine ARGoS moved the robots with (`"dynamics2d (id dyn2d)"`), which the
    /// cases' motion model follows.
    physics_engine: Option<String>,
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
    floor: Option<RawFloor>,
    boxes: Vec<RawBox>,
    cylinders: Vec<RawCylinder>,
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
    /// Every entity's pose per tick, from the loop functions: the boxes' and cylinders' are
    /// compared (what robots pushed); the robots' are their positioning readings' too.
    entity_poses: Option<Vec<RawEntityTick>>,
    noise: Option<RawNoise>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEntityTick {
    tick: u64,
    poses: BTreeMap<String, RawEntityPose>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEntityPose {
    position: [f64; 3],
    /// w, x, y, z.
    orientation: [f64; 4],
}

/// A noise case's statistics (`crate::sim::noise_check`).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawNoise {
    #[serde(rename = "model")]
    _model: Option<IgnoredAny>,
    ticks: [u64; 2],
    robots: BTreeMap<String, RawNoiseRobot>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawNoiseRobot {
    #[serde(rename = "noise_free_reading")]
    _noise_free_reading: Option<IgnoredAny>,
    channels: BTreeMap<String, Channel>,
}

/// `<floor>`: an image (`path` relative to the golden file's folder, `size_px` its size as
/// ARGoS read it) or the loop functions' colours.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFloor {
    source: String,
    path: Option<String>,
    size_px: Option<[u32; 2]>,
    #[serde(rename = "pixels_per_meter")]
    _pixels_per_meter: Option<IgnoredAny>,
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

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCylinder {
    id: String,
    radius: f64,
    height: f64,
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
    random_seed: Option<u64>,
    #[serde(rename = "threads")]
    _threads: Option<IgnoredAny>,
    /// Seconds; the ticks a case ARGoS stopped on would have run.
    length: Option<f64>,
}

/// A device's noise attribute in a controller: the device, the attribute, its text.
type NoiseAttribute = (&'static ArgosDevice, String, String);

/// The devices one controller declares, in its `<actuators>` then `<sensors>` order, and
/// their noise attributes; a refusal names the element or attribute no device reads.
fn declared(
    id: &str,
    c: &RawController,
) -> Result<(Vec<&'static ArgosDevice>, Vec<NoiseAttribute>), String> {
    let mut found = Vec::new();
    let mut noise = Vec::new();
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
            // In the order the device lists them (general before wheel-specific), whatever
            // the element's.
            for name in device.noise {
                if let Some(v) = e.get(*name) {
                    let text = v.as_str().map_or_else(|| v.to_string(), str::to_string);
                    noise.push((device, name.to_string(), text));
                }
            }
            if let Some(a) = e.keys().find(|a| {
                *a != "element"
                    && !device.ignored.contains(&a.as_str())
                    && !device.noise.contains(&a.as_str())
            }) {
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
    Ok((found, noise))
}

/// What a controller's plan (`[when, action, args...]`) sets, each from the first tick it
/// acts: `when` is `"init"` (acts from tick 1), a tick t (set in step t, acts from t + 1) or
/// `"every"` (init and every step: from tick 1).
#[derive(Default)]
struct Replayed {
    /// `wheels L R`: left, right, and whether it is called in every step.
    speeds: Vec<WheelsCall>,
    /// `rab_id I`, `rab I V`, `rab_all V1 .. V10`, `rab_clear`: what the message carries
    /// from which tick.
    rab: Vec<(u64, RabWrite)>,
    /// `scan_rpm V` or `scan_angle V` in `init`.
    scanner: Option<GoldenSetup>,
    /// `leds_all COLOUR` (no LED), `led I COLOUR` (LED I - 1); COLOUR a name or r g b.
    leds: Vec<(u64, Option<usize>, Rgb)>,
    /// `cam on|off`.
    camera: Vec<(u64, bool)>,
}

/// Reads a controller's plan. Replayed: `wheels L R`, `rab_id I`, `rab I V`, `rab_all`,
/// `rab_clear`, `leds_all`, `led`, `cam`, and in `init` `scan on`, `scan_rpm V`, `scan_angle
/// V`; any other action refuses the case.
fn plan(actions: &[Vec<Value>]) -> Result<Replayed, String> {
    let mut out = Replayed::default();
    for (i, a) in actions.iter().enumerate() {
        let action = a.get(1).and_then(Value::as_str).unwrap_or("");
        let init = a.first().and_then(Value::as_str) == Some("init");
        let from = match a.first() {
            Some(Value::String(w)) if w == "init" || w == "every" => 1,
            Some(w) => match w.as_u64() {
                Some(t) if t < MAX_TICK => t + 1,
                _ => return Err(format!("plan[{i}]: `{w}` is not init, every or a tick")),
            },
            None => return Err(format!("plan[{i}]: an empty action")),
        };
        let number = |k: usize| a.get(k).and_then(Value::as_f64);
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
                let (Some(left), Some(right), 4) = (number(2), number(3), a.len()) else {
                    return Err(format!("plan[{i}]: `wheels` takes two numbers"));
                };
                let every_step = a.first().and_then(Value::as_str) == Some("every");
                out.speeds.push(WheelsCall {
                    from,
                    left,
                    right,
                    every_step,
                });
            }
            "rab_id" | "rab" => {
                let index = number(2)
                    .filter(|b| (1.0..=PAYLOAD_BYTES as f64).contains(b) && b.fract() == 0.0)
                    .map(|b| b as usize - 1);
                let write = match (index, action, a.len()) {
                    (Some(k), "rab_id", 3) => RabWrite::Number(k),
                    (Some(k), "rab", 4) => match number(3).filter(|v| v.is_finite()) {
                        Some(v) => RabWrite::Byte(k, byte_of(v)),
                        None => return Err(format!("plan[{i}]: `rab` takes a finite value")),
                    },
                    _ => {
                        return Err(format!(
                            "plan[{i}]: `{action}` takes a byte from 1 to {PAYLOAD_BYTES}{}",
                            if action == "rab" { " and a value" } else { "" }
                        ));
                    }
                };
                out.rab.push((from, write));
            }
            "rab_all" => {
                let values: Option<Vec<u8>> = (2..a.len())
                    .map(|k| number(k).filter(|v| v.is_finite()).map(byte_of))
                    .collect();
                match values.map(<[u8; PAYLOAD_BYTES]>::try_from) {
                    Some(Ok(bytes)) => out.rab.push((from, RabWrite::All(bytes))),
                    _ => {
                        return Err(format!(
                            "plan[{i}]: `rab_all` takes {PAYLOAD_BYTES} finite values"
                        ));
                    }
                }
            }
            "rab_clear" if a.len() == 2 => {
                out.rab.push((from, RabWrite::All([0; PAYLOAD_BYTES])));
            }
            "scan" if init && a.get(2).and_then(Value::as_str) == Some("on") => {}
            "scan_rpm" | "scan_angle" if init => {
                let Some(value) = number(2) else {
                    return Err(format!("plan[{i}]: `{action}` takes a number"));
                };
                let mode = if action == "scan_rpm" {
                    ScannerMode::Rpm
                } else {
                    ScannerMode::Angle
                };
                out.scanner = Some(GoldenSetup { mode, value });
            }
            "leds_all" => out.leds.push((from, None, colour(&a[2..])?)),
            "led" => {
                let led = a
                    .get(2)
                    .and_then(Value::as_u64)
                    .filter(|k| (1..=13).contains(k));
                let Some(led) = led else {
                    return Err(format!("plan[{i}]: `led` takes an LED of 1 to 13"));
                };
                out.leds
                    .push((from, Some(led as usize - 1), colour(&a[3..])?));
            }
            "cam" => match a.get(2).and_then(Value::as_str) {
                Some("on") if a.len() == 3 => out.camera.push((from, true)),
                Some("off") if a.len() == 3 => out.camera.push((from, false)),
                _ => return Err(format!("plan[{i}]: `cam` takes on or off")),
            },
            _ => {
                return Err(format!(
                    "plan[{i}]: action `{action}` is not replayed (only `wheels`, `rab_id`, `rab`, `rab_all`, `rab_clear`, `leds_all`, `led`, `cam`, and `scan on`, `scan_rpm`, `scan_angle` in init)"
                ));
            }
        }
    }
    // In the order they act: a later call in the same step wins (the sort is stable).
    out.speeds.sort_by_key(|s| s.from);
    out.rab.sort_by_key(|s| s.0);
    out.leds.sort_by_key(|s| s.0);
    out.camera.sort_by_key(|s| s.0);
    Ok(out)
}

/// Robot `r`'s attributes as numbers, one by name, each name asked noted in `read`.
fn attributes<'a>(
    r: &'a RawRobot,
    read: &'a mut Vec<String>,
) -> impl FnMut(&str) -> Result<Option<f64>, String> + 'a {
    move |name| {
        read.push(name.to_string());
        match r.attributes.get(name) {
            None => Ok(None),
            Some(v) => attribute_number(v)
                .map(Some)
                .ok_or_else(|| format!("attribute `{name}` is not a number")),
        }
    }
}

/// A number as the generator wrote an XML attribute: a JSON number, or a string of one.
fn attribute_number(v: &Value) -> Option<f64> {
    v.as_f64()
        .or_else(|| v.as_str().and_then(|s| s.trim().parse().ok()))
}

/// A case ARGoS stopped on (a non-zero exit code): what it checks, or why it has no check;
/// `None` for a case ARGoS ran.
fn stop_of(v: &Value) -> Option<Result<ArgosStop, String>> {
    let code = v.get("argos_exit_code").and_then(Value::as_i64)?;
    if code == 0 {
        return None;
    }
    let stderr = v.get("argos_stderr").and_then(Value::as_str).unwrap_or("");
    // The generator dumps tick 0 inside `init()`: no readings at all, no `init()`.
    let before_init = v
        .get("readings")
        .and_then(Value::as_array)
        .is_none_or(Vec::is_empty);
    Some(golden_stops::classify(code, stderr, before_init))
}

/// The case `v` as the world runs it; `stop` when ARGoS stopped on it (its exit code is then
/// not a refusal: the world's own checks refuse the case or not, and a case ARGoS died in
/// reading beyond its floor image gets the readings the world must give instead).
fn runnable(
    v: &Value,
    file: &str,
    study: &Scenario,
    stop: Option<&ArgosStop>,
) -> Result<Runnable, String> {
    // A noise case is compared by its statistics: its first ticks' readings, noisy and of
    // devices beyond those compared, are not read.
    let mut v = std::borrow::Cow::Borrowed(v);
    if v.get("noise").is_some()
        && let Some(r) = v.to_mut().get_mut("readings")
    {
        *r = Value::Array(Vec::new());
    }
    let raw: RawCase = serde_path_to_error::deserialize(&*v).map_err(|e| {
        let path = e.path().to_string();
        format!("{file}: field `{path}`: {}", e.into_inner())
    })?;
    let at = |why: String| format!("{file}: case `{}`: {why}", raw.name);
    let refuse = |why: String| Err(at(why));
    if raw.argos_exit_code != 0 && stop.is_none() {
        return refuse(golden_stops::message(
            raw.argos_exit_code,
            &raw.argos_stderr,
        ));
    }
    let mut floor_image = None;
    match &raw.floor {
        // ARGoS's default loop functions colour every point white: the scenario's own floor.
        Some(f) if f.source == "loop_functions" => {}
        Some(f) if f.source == "image" => {
            let Some(path) = &f.path else {
                return refuse("floor: source \"image\" without a path".into());
            };
            let dir = std::path::Path::new(file)
                .parent()
                .unwrap_or(std::path::Path::new(""));
            let path = dir.join(path);
            let image = FloorImage::load(&path).map_err(|e| at(e.to_string()))?;
            let got = [image.width(), image.height()];
            if f.size_px.is_some_and(|want| want != got) {
                return refuse(format!(
                    "floor: {} is {}x{} pixels, not the size_px {:?} ARGoS read",
                    path.display(),
                    got[0],
                    got[1],
                    f.size_px.unwrap_or_default()
                ));
            }
            floor_image = Some((path.display().to_string(), Arc::new(image)));
        }
        Some(f) => {
            return refuse(format!("floor: source {:?} is not simulated", f.source));
        }
        // Without ground sensors no reading depends on the floor; with them, the case is
        // refused below, as ARGoS stops.
        None => {}
    }
    let mut cylinders = Vec::new();
    for c in &raw.cylinders {
        if c.movable && !c.mass.is_some_and(|m| m > 0.0) {
            return refuse(format!(
                "cylinder `{}`: a movable cylinder needs a positive mass",
                c.id
            ));
        }
        if c.orientation_deg[1] != 0.0 || c.orientation_deg[2] != 0.0 || c.position[2] != 0.0 {
            return refuse(format!(
                "cylinder `{}`: only cylinders standing on the floor are simulated",
                c.id
            ));
        }
        if !(c.radius > 0.0 && c.height > 0.0) {
            return refuse(format!(
                "cylinder `{}`: radius and height must be positive",
                c.id
            ));
        }
        cylinders.push(CylinderSpec {
            id: c.id.clone(),
            centre: [c.position[0], c.position[1]],
            radius: c.radius,
            height: c.height,
            movable: c.movable,
            mass: c.mass.filter(|_| c.movable),
        });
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
    // The LED medium's grid, which orders the camera's blobs and bounds what it sees in z.
    let mut led_grid = None;
    for m in raw.media.iter().flatten() {
        if m.get("element").and_then(Value::as_str) != Some("led") {
            continue;
        }
        for (a, v) in m {
            match (a.as_str(), v.as_str()) {
                ("element" | "id", _) | ("index", Some("grid")) => {}
                ("grid_size", Some(text)) => {
                    led_grid = Some(parse_grid_size(text).map_err(|e| {
                        at(format!("attribute `grid_size` of the LED medium: {e}"))
                    })?);
                }
                _ => {
                    return refuse(format!(
                        "attribute `{a}` = {v} of the LED medium is not simulated"
                    ));
                }
            }
        }
    }
    let mut boxes = Vec::new();
    for b in &raw.boxes {
        if b.movable && !b.mass.is_some_and(|m| m > 0.0) {
            return refuse(format!(
                "box `{}`: a movable box needs a positive mass",
                b.id
            ));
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
            mass: b.mass.filter(|_| b.movable),
        });
    }
    // Every robot's controller must declare the same devices: the world's robots share one
    // rig.
    let mut devices: Option<Vec<&'static ArgosDevice>> = None;
    let mut noise_attributes: Option<Vec<NoiseAttribute>> = None;
    for r in &raw.robots {
        let Some(c) = raw.controllers.get(&r.controller) else {
            return refuse(format!(
                "robot `{}`: controller `{}` is not in `controllers`",
                r.id, r.controller
            ));
        };
        let (mine, noise) = declared(&r.controller, c).map_err(at)?;
        let same = |a: &NoiseAttribute, b: &NoiseAttribute| {
            a.0.names == b.0.names && a.1 == b.1 && a.2 == b.2
        };
        match &noise_attributes {
            Some(n) if n.len() != noise.len() || n.iter().zip(&noise).any(|(a, b)| !same(a, b)) => {
                return refuse(
                    "the robots' controllers set different noise: the world's robots share one rig"
                        .into(),
                );
            }
            Some(_) => {}
            None => noise_attributes = Some(noise),
        }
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
    if raw.floor.is_none()
        && let Some(d) = rig.iter().find(|d| d.reads_floor)
    {
        return refuse(format!(
            "the arena has no <floor>, and <{}> reads the floor (ARGoS stops too: \"No floor entity has been added to the arena\")",
            d.names.argos_sensor.unwrap_or(d.names.lua)
        ));
    }
    let is_declared = |n: &protocol::devices::Names| rig.iter().any(|d| d.names == *n);
    let mut specs: Specs = study.devices.clone();
    specs.keep_declared(&is_declared);
    specs.declare_argos(&is_declared);
    // ARGoS casts the proximity rays at 0.06f and the range-and-bearing line at 0.1f, widened
    // to double: these cases put boxes and cylinders of exactly those heights, and a hair
    // lower, in their way. The study's tables say 0.06 and 0.1, which no obstacle of the
    // study comes near (the scanner's table already holds its widened 0.123199866f).
    if let Some(p) = &mut specs.proximity {
        p.height = f64::from(0.06f32);
    }
    if let Some(r) = &mut specs.range_and_bearing {
        r.height = f64::from(0.1f32);
    }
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
    for (device, name, text) in noise_attributes.unwrap_or_default() {
        specs
            .import_noise(&device.names, &name, &text)
            .map_err(|e| at(format!("attribute `{name}`: {e}")))?;
    }
    if let (Some(grid), Some(camera)) = (led_grid, &mut specs.camera) {
        camera.grid_size = Some(grid);
    }
    // The robots' own attributes (`rab_range`): when every robot has the same, they are the
    // tables'; otherwise each robot's differences are its own (a group of one per robot).
    let mut own: Vec<toml::Table> = Vec::new();
    if let Some(first) = raw.robots.first() {
        let mut read = Vec::new();
        if raw.robots.iter().all(|r| r.attributes == first.attributes) {
            specs
                .import_entity(&mut attributes(first, &mut read))
                .map_err(at)?;
        } else {
            for r in &raw.robots {
                let mut mine = specs.clone();
                mine.import_entity(&mut attributes(r, &mut read))
                    .and_then(|()| specs.own_in(&mine))
                    .map(|o| own.push(o))
                    .map_err(|e| at(format!("robot `{}`: {e}", r.id)))?;
            }
        }
        for r in &raw.robots {
            if let Some(a) = r.attributes.keys().find(|a| !read.contains(a)) {
                return refuse(format!(
                    "robot `{}`: attribute `{a}` is not simulated by the declared devices",
                    r.id
                ));
            }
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
        let replayed =
            plan(&c.plan).map_err(|e| at(format!("controller `{}`: {e}", r.controller)))?;
        if !replayed.speeds.is_empty() {
            devices.wheels.by_robot.insert(g.number, replayed.speeds);
        }
        // Every robot of a case runs a plan: one without writes sends zeros.
        devices
            .range_and_bearing
            .by_robot
            .insert(g.number, replayed.rab);
        if !replayed.leds.is_empty() {
            devices.leds.by_robot.insert(g.number, replayed.leds);
        }
        if !replayed.camera.is_empty() {
            devices.camera.by_robot.insert(g.number, replayed.camera);
        }
        if let Some(drive) = replayed.scanner {
            if devices.distance_scanner.scanner.is_some_and(|d| d != drive) {
                return refuse(
                    "the robots' scanners are driven differently: the world's robots share one rig"
                        .into(),
                );
            }
            devices.distance_scanner.scanner = Some(drive);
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
    let noise = match &raw.noise {
        None => None,
        Some(n) => {
            let [first, last] = n.ticks;
            if first != 1 || !(1..=MAX_TICK).contains(&last) {
                return refuse(format!(
                    "noise.ticks: must be [1, N] with N at most {MAX_TICK}"
                ));
            }
            let mut by_robot = vec![BTreeMap::new(); robots.len()];
            for (id, r) in &n.robots {
                let Some(k) = robots.iter().position(|x| x.id == *id) else {
                    return refuse(format!(
                        "noise.robots.{id}: robot `{id}` is not declared in `robots`"
                    ));
                };
                by_robot[k] = r.channels.clone();
            }
            Some(NoiseCase {
                last_tick: last,
                robots: by_robot,
                seed: raw.framework.random_seed.unwrap_or(0),
            })
        }
    };
    let tps = raw.framework.ticks_per_second;
    if !(tps > 0.0 && tps.is_finite()) {
        return refuse("framework.ticks_per_second must be positive".into());
    }
    let (size, centre) = (raw.arena.size, raw.arena.center);
    if !(size[0] > 0.0 && size[1] > 0.0 && size[2] > 0.0) {
        return refuse("arena.size must be positive".into());
    }
    if stop.is_some_and(|s| s.then == Stop::ReadsOn) {
        let Some((_, image)) = &floor_image else {
            return refuse(
                "ARGoS stopped reading a floor pixel, but the case has no image floor".into(),
            );
        };
        if !devices.wheels.by_robot.is_empty() {
            return refuse(
                "ARGoS stopped reading a floor pixel, and the robots move: the pixels they read on are not known".into(),
            );
        }
        let ticks = raw
            .framework
            .length
            .map_or(1, |l| ((l * tps).trunc().max(1.0) as u64).min(MAX_TICK));
        readings = golden_stops::beyond_image(&robots, &specs, image, [size[0], size[1]], ticks);
    }
    let mut base = study.own_arena(
        &raw.name,
        tps,
        [centre[0] - size[0] / 2.0, centre[1] - size[1] / 2.0],
        [centre[0] + size[0] / 2.0, centre[1] + size[1] / 2.0],
    );
    base.arena.lights = lights;
    base.arena.cylinders = cylinders;
    base.arena.z = [centre[2] - size[2] / 2.0, centre[2] + size[2] / 2.0];
    if let Some((path, image)) = floor_image {
        base.floor.image = Some(path);
        base.floor.decoded = Some(image);
    }
    base.devices = specs;
    if !own.is_empty() {
        // A group of one per robot, at its pose (which the case places it at anyway).
        base.robots.groups = robots
            .iter()
            .zip(own)
            .map(|(r, devices)| RobotGroup {
                count: 1,
                first_number: u32::from(r.number),
                position: Draw::Constant { values: [r.x, r.y] },
                orientation: Draw::Constant { values: r.yaw_deg },
                max_trials: 0,
                lua: None,
                devices,
            })
            .collect();
        base.robots.count = robots.len() as u32;
        for (_, k, tables) in base.own_groups(&base.devices) {
            tables.map_err(|(field, problem)| {
                at(format!("robot `{}`: {field}: {problem}", robots[k].id))
            })?;
        }
    }
    // The boxes' and cylinders' logged poses; the robots' are their own readings' business.
    let objects = raw
        .entity_poses
        .iter()
        .flatten()
        .flat_map(|t| {
            t.poses
                .iter()
                .filter(|(id, _)| {
                    raw.boxes.iter().any(|b| &b.id == *id)
                        || raw.cylinders.iter().any(|c| &c.id == *id)
                })
                .map(|(id, p)| {
                    let [w, x, y, z] = p.orientation;
                    ObjectPose {
                        tick: t.tick,
                        id: id.clone(),
                        x: p.position[0],
                        y: p.position[1],
                        yaw: (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z)),
                    }
                })
        })
        .collect();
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
            noise,
            motion: MotionModel::Kinematic,
            objects,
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
        v["cases"][0]["cylinders"] = serde_json::json!([{
            "id": "c", "radius": 0.1, "height": 0.2, "position": [0, 0, 0],
            "orientation_deg": [0, 0, 0], "movable": true, "mass": 0.0
        }]);
        v["cases"][1]["controllers"]["ctrl"]["sensors"][0]["pos_filter"] =
            serde_json::json!("-0.1:0.1");
        let entries = read(
            &v.to_string(),
            "edited.json",
            &Scenario::default_landmarks(),
        )
        .expect("the file parses");
        let why = |k: usize| entries[k].case.as_ref().err().cloned().unwrap_or_default();
        assert!(
            why(0).contains("cylinder `c`: a movable cylinder needs a positive mass"),
            "{}",
            why(0)
        );
        assert!(why(0).contains("case `positioning_yaws`"), "{}", why(0));
        assert!(
            why(1).contains("attribute `pos_filter` of sensor <positioning>"),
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
