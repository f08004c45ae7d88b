//! ARGoS's golden sensor readings (`argos-golden/*.json`): parsing, turning a case into a
//! scenario and poses, and comparing frames with what ARGoS read.
//!
//! Parsing walks the JSON by hand on top of serde_json's values so that every refusal names
//! the file, the case and the field (`robots[1].x`), which serde's derived errors cannot.
//! Unknown keys are refused as well: a misspelt field silently skipped would compare nothing.

use std::collections::BTreeMap;
use std::fmt;

use protocol::SensorFrame;
use protocol::devices::range_and_bearing;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::sim::body::Pose;
use crate::sim::geometry::Point;
use crate::sim::scenario::{BoxSpec, ScannerMode, Scenario};

/// The golden readings shipped with the checkout (`tests/data/argos-golden/`): ARGoS's own
/// figures, kept as test data so that the tests and `launch conformance` need nothing outside
/// the clone. A path in the source tree, so it serves a checkout, not an installed binary.
pub fn shipped_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/argos-golden")
}

/// Why a golden file was refused.
#[derive(Clone, Debug, PartialEq)]
pub struct GoldenError {
    pub file: String,
    /// The case's name, or its position when the name itself is unreadable.
    pub case: Option<String>,
    pub field: String,
    pub problem: String,
}

impl fmt::Display for GoldenError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(c) = &self.case {
            write!(f, ": case {c}")?;
        }
        if !self.field.is_empty() {
            write!(f, ": field `{}`", self.field)?;
        }
        write!(f, ": {}", self.problem)
    }
}

impl std::error::Error for GoldenError {}

/// A problem inside one JSON object: where, and what.
struct FieldError {
    field: String,
    problem: String,
}

type Fr<T> = Result<T, FieldError>;

fn fe(field: impl Into<String>, problem: impl Into<String>) -> FieldError {
    FieldError {
        field: field.into(),
        problem: problem.into(),
    }
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "a list",
        Value::Object(_) => "an object",
    }
}

fn obj<'v>(v: &'v Value, path: &str) -> Fr<&'v Map<String, Value>> {
    v.as_object()
        .ok_or_else(|| fe(path, format!("expected an object, found {}", kind(v))))
}

/// Refuses keys outside `allowed` and requires every key in `required`.
fn keys(m: &Map<String, Value>, path: &str, required: &[&str], optional: &[&str]) -> Fr<()> {
    for k in m.keys() {
        if !required.contains(&k.as_str()) && !optional.contains(&k.as_str()) {
            let mut all: Vec<&str> = required.iter().chain(optional).copied().collect();
            all.sort_unstable();
            return Err(fe(
                join(path, k),
                format!("unknown field; expected one of {}", all.join(", ")),
            ));
        }
    }
    for k in required {
        if !m.contains_key(*k) {
            return Err(fe(join(path, k), "missing"));
        }
    }
    Ok(())
}

fn get<'v>(m: &'v Map<String, Value>, path: &str, key: &str) -> Fr<&'v Value> {
    m.get(key).ok_or_else(|| fe(join(path, key), "missing"))
}

fn de<T: for<'de> Deserialize<'de>>(v: &Value, path: &str, what: &str) -> Fr<T> {
    T::deserialize(v).map_err(|e| {
        let msg = e.to_string();
        if msg.starts_with("invalid") {
            fe(path, format!("expected {what}, found {}", kind(v)))
        } else {
            fe(path, format!("expected {what}: {msg}"))
        }
    })
}

fn num(m: &Map<String, Value>, path: &str, key: &str) -> Fr<f64> {
    de::<f64>(get(m, path, key)?, &join(path, key), "a number")
}

fn text(m: &Map<String, Value>, path: &str, key: &str) -> Fr<String> {
    de::<String>(get(m, path, key)?, &join(path, key), "a string")
}

fn list<'v>(m: &'v Map<String, Value>, path: &str, key: &str) -> Fr<&'v [Value]> {
    let v = get(m, path, key)?;
    v.as_array().map(Vec::as_slice).ok_or_else(|| {
        fe(
            join(path, key),
            format!("expected a list, found {}", kind(v)),
        )
    })
}

fn nums<const N: usize>(m: &Map<String, Value>, path: &str, key: &str) -> Fr<[f64; N]> {
    let p = join(path, key);
    let items = list(m, path, key)?;
    if items.len() != N {
        return Err(fe(
            p,
            format!("expected {N} numbers, found {}", items.len()),
        ));
    }
    let mut out = [0.0; N];
    for (i, v) in items.iter().enumerate() {
        out[i] = de::<f64>(v, &format!("{p}[{i}]"), "a number")?;
    }
    Ok(out)
}

/// A box listed in the arena file.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GoldenBox {
    pub id: String,
    pub size: [f64; 3],
    pub position: [f64; 3],
    pub yaw_deg: f64,
}

/// A box a case adds (axis-aligned, on the floor).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GoldenExtraBox {
    pub id: String,
    pub size: [f64; 3],
    pub centre: [f64; 2],
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GoldenRobot {
    /// As declared, e.g. `fb3`.
    pub id: String,
    /// The number in the id: what the case's controller broadcasts in RAB byte 1.
    pub number: u8,
    pub x: f64,
    pub y: f64,
    pub yaw_deg: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GoldenRab {
    pub data: [u8; range_and_bearing::PAYLOAD_BYTES],
    pub range: f64,
    pub horizontal_bearing: f64,
    pub vertical_bearing: f64,
}

/// What one robot read at one tick.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GoldenFrame {
    /// x, y (m), yaw (deg).
    pub pose: Option<[f64; 3]>,
    /// (value, angle).
    pub proximity: Vec<[f64; 2]>,
    /// (value, offset x cm, offset y cm).
    pub ground: Vec<[f64; 3]>,
    /// (angle, distance cm).
    pub scanner_short: Vec<[f64; 2]>,
    pub scanner_long: Vec<[f64; 2]>,
    pub rab: Vec<GoldenRab>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GoldenTick {
    pub tick: u64,
    /// By robot, in declaration order; `None` when the file has no entry for that robot.
    pub robots: Vec<Option<GoldenFrame>>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GoldenCase {
    pub name: String,
    pub scanner_mode: ScannerMode,
    pub scanner_value: f64,
    pub robots: Vec<GoldenRobot>,
    pub extra_boxes: Vec<GoldenExtraBox>,
    pub readings: Vec<GoldenTick>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GoldenFile {
    /// As given, for messages.
    pub file: String,
    pub ticks_per_second: Option<f64>,
    pub arena_boxes: Vec<GoldenBox>,
    pub cases: Vec<GoldenCase>,
}

/// Ticks beyond this are refused: a case is a handful of steps, and a typo such as 1e9 would
/// otherwise run for hours.
pub const MAX_TICK: u64 = 100_000;

const TOP_OPTIONAL: &[&str] = &[
    "argos_version",
    "argos_commit",
    "argos_commit_date",
    "argos_repo",
    "build",
    "physics_engine",
    "ticks_per_second",
    "threads",
    "random_seed",
    "loop_functions",
    "controller_sensors",
    "controller_actuators",
    "foot_bot",
    "units",
    "configuration",
    "description",
    "generated_utc",
];

impl GoldenFile {
    /// Parses a golden file's text; `file` names it in messages.
    pub fn parse(text: &str, file: &str) -> Result<GoldenFile, GoldenError> {
        let top_err = |e: FieldError| GoldenError {
            file: file.to_string(),
            case: None,
            field: e.field,
            problem: e.problem,
        };
        let root: Value = serde_json::from_str(text).map_err(|e| GoldenError {
            file: file.to_string(),
            case: None,
            field: String::new(),
            problem: format!("not valid JSON: {e}"),
        })?;
        let m = obj(&root, "").map_err(top_err)?;
        keys(m, "", &["arena_boxes", "cases"], TOP_OPTIONAL).map_err(top_err)?;
        let ticks_per_second = match m.get("ticks_per_second") {
            None => None,
            Some(v) => {
                let t = de::<f64>(v, "ticks_per_second", "a number").map_err(top_err)?;
                if !(t > 0.0 && t.is_finite()) {
                    return Err(top_err(fe("ticks_per_second", "must be positive")));
                }
                Some(t)
            }
        };
        let mut arena_boxes = Vec::new();
        for (i, v) in list(m, "", "arena_boxes")
            .map_err(top_err)?
            .iter()
            .enumerate()
        {
            arena_boxes.push(parse_arena_box(v, &format!("arena_boxes[{i}]")).map_err(top_err)?);
        }
        let mut cases = Vec::new();
        for (i, v) in list(m, "", "cases").map_err(top_err)?.iter().enumerate() {
            let label = v
                .get("name")
                .and_then(Value::as_str)
                .map(|n| format!("`{n}`"))
                .unwrap_or_else(|| format!("#{}", i + 1));
            let case = parse_case(v).map_err(|e| GoldenError {
                file: file.to_string(),
                case: Some(label.clone()),
                field: e.field,
                problem: e.problem,
            })?;
            cases.push(case);
        }
        Ok(GoldenFile {
            file: file.to_string(),
            ticks_per_second,
            arena_boxes,
            cases,
        })
    }
}

fn parse_arena_box(v: &Value, path: &str) -> Fr<GoldenBox> {
    let m = obj(v, path)?;
    keys(m, path, &["id", "size", "position", "yaw_deg"], &[])?;
    let b = GoldenBox {
        id: text(m, path, "id")?,
        size: nums::<3>(m, path, "size")?,
        position: nums::<3>(m, path, "position")?,
        yaw_deg: num(m, path, "yaw_deg")?,
    };
    if b.size.iter().any(|s| *s < 0.0) {
        return Err(fe(join(path, "size"), "sizes must not be negative"));
    }
    if b.position[2] != 0.0 {
        return Err(fe(
            join(path, "position"),
            "boxes must stand on the floor (z = 0): the world's boxes span [0, height]",
        ));
    }
    Ok(b)
}

fn parse_case(v: &Value) -> Fr<GoldenCase> {
    let m = obj(v, "")?;
    keys(
        m,
        "",
        &["name", "scanner", "robots", "readings"],
        &["description", "extra_boxes", "derived", "argos_stderr"],
    )?;
    let name = text(m, "", "name")?;
    let sv = get(m, "", "scanner")?;
    let sm = obj(sv, "scanner")?;
    keys(sm, "scanner", &["mode", "value"], &["call_in_init"])?;
    let mode_text = text(sm, "scanner", "mode")?;
    let scanner_mode = match mode_text.as_str() {
        "rpm" => ScannerMode::Rpm,
        "angle" => ScannerMode::Angle,
        other => {
            return Err(fe(
                "scanner.mode",
                format!("unknown mode `{other}`; expected `rpm` or `angle`"),
            ));
        }
    };
    let scanner_value = num(sm, "scanner", "value")?;

    let mut robots: Vec<GoldenRobot> = Vec::new();
    for (i, rv) in list(m, "", "robots")?.iter().enumerate() {
        let p = format!("robots[{i}]");
        let rm = obj(rv, &p)?;
        keys(rm, &p, &["id", "x", "y", "yaw_deg"], &[])?;
        let id = text(rm, &p, "id")?;
        let number = id
            .strip_prefix("fb")
            .and_then(|n| n.parse::<u8>().ok())
            .ok_or_else(|| {
                fe(
                    join(&p, "id"),
                    format!("`{id}` is not `fb` followed by a number from 0 to 255"),
                )
            })?;
        if robots.iter().any(|r| r.id == id) {
            return Err(fe(
                join(&p, "id"),
                format!("robot `{id}` is declared twice"),
            ));
        }
        robots.push(GoldenRobot {
            id,
            number,
            x: num(rm, &p, "x")?,
            y: num(rm, &p, "y")?,
            yaw_deg: num(rm, &p, "yaw_deg")?,
        });
    }
    if robots.is_empty() {
        return Err(fe("robots", "a case needs at least one robot"));
    }

    let mut extra_boxes = Vec::new();
    if m.contains_key("extra_boxes") {
        for (i, bv) in list(m, "", "extra_boxes")?.iter().enumerate() {
            let p = format!("extra_boxes[{i}]");
            let bm = obj(bv, &p)?;
            keys(bm, &p, &["id", "sx", "sy", "sz", "x", "y"], &[])?;
            let size = [num(bm, &p, "sx")?, num(bm, &p, "sy")?, num(bm, &p, "sz")?];
            if size.iter().any(|s| *s < 0.0) {
                return Err(fe(p, "sizes must not be negative"));
            }
            extra_boxes.push(GoldenExtraBox {
                id: text(bm, &p, "id")?,
                size,
                centre: [num(bm, &p, "x")?, num(bm, &p, "y")?],
            });
        }
    }

    let mut readings: Vec<GoldenTick> = Vec::new();
    for (i, tv) in list(m, "", "readings")?.iter().enumerate() {
        let p = format!("readings[{i}]");
        let tm = obj(tv, &p)?;
        keys(tm, &p, &["tick", "robots"], &[])?;
        let tp = join(&p, "tick");
        let tick = de::<u64>(get(tm, &p, "tick")?, &tp, "a whole number")?;
        if tick == 0 || tick > MAX_TICK {
            return Err(fe(tp, format!("must be between 1 and {MAX_TICK}")));
        }
        if readings.last().is_some_and(|r| r.tick >= tick) {
            return Err(fe(tp, "ticks must be listed in increasing order"));
        }
        let rp = join(&p, "robots");
        let rm = obj(get(tm, &p, "robots")?, &rp)?;
        let mut frames = vec![None; robots.len()];
        for (id, fv) in rm {
            let fp = join(&rp, id);
            let Some(k) = robots.iter().position(|r| &r.id == id) else {
                return Err(fe(fp, format!("robot `{id}` is not declared in `robots`")));
            };
            frames[k] = Some(parse_frame(fv, &fp, robots[k].number)?);
        }
        readings.push(GoldenTick {
            tick,
            robots: frames,
        });
    }
    Ok(GoldenCase {
        name,
        scanner_mode,
        scanner_value,
        robots,
        extra_boxes,
        readings,
    })
}

fn parse_frame(v: &Value, path: &str, number: u8) -> Fr<GoldenFrame> {
    let m = obj(v, path)?;
    keys(
        m,
        path,
        &[
            "proximity",
            "motor_ground",
            "scanner_short",
            "scanner_long",
            "rab",
        ],
        &["pose_echo", "base_ground", "numeric_id"],
    )?;
    let pose = match m.get("pose_echo") {
        None => None,
        Some(pv) => {
            let p = join(path, "pose_echo");
            let pm = obj(pv, &p)?;
            keys(pm, &p, &["x", "y", "yaw_deg"], &["z", "quat_wxyz"])?;
            Some([
                num(pm, &p, "x")?,
                num(pm, &p, "y")?,
                num(pm, &p, "yaw_deg")?,
            ])
        }
    };
    if let Some(idv) = m.get("numeric_id") {
        let p = join(path, "numeric_id");
        let id = de::<u64>(idv, &p, "a whole number")?;
        if id != number as u64 {
            return Err(fe(p, format!("is {id}, but the robot's id says {number}")));
        }
    }
    if let Some(bg) = m.get("base_ground").filter(|bg| !bg.is_array()) {
        return Err(fe(
            join(path, "base_ground"),
            format!("expected a list, found {}", kind(bg)),
        ));
    }
    let pairs = |key: &str, a: &str, b: &str| -> Fr<Vec<[f64; 2]>> {
        let mut out = Vec::new();
        for (i, ev) in list(m, path, key)?.iter().enumerate() {
            let p = format!("{}[{i}]", join(path, key));
            let em = obj(ev, &p)?;
            keys(em, &p, &[a, b], &[])?;
            out.push([num(em, &p, a)?, num(em, &p, b)?]);
        }
        Ok(out)
    };
    let proximity = pairs("proximity", "value", "angle")?;
    let scanner_short = pairs("scanner_short", "angle", "distance")?;
    let scanner_long = pairs("scanner_long", "angle", "distance")?;
    let mut ground = Vec::new();
    for (i, ev) in list(m, path, "motor_ground")?.iter().enumerate() {
        let p = format!("{}[{i}]", join(path, "motor_ground"));
        let em = obj(ev, &p)?;
        keys(em, &p, &["value", "offset"], &[])?;
        let o = nums::<2>(em, &p, "offset")?;
        ground.push([num(em, &p, "value")?, o[0], o[1]]);
    }
    let mut rab = Vec::new();
    for (i, ev) in list(m, path, "rab")?.iter().enumerate() {
        let p = format!("{}[{i}]", join(path, "rab"));
        let em = obj(ev, &p)?;
        keys(
            em,
            &p,
            &["data", "range", "horizontal_bearing"],
            &["vertical_bearing"],
        )?;
        let dp = join(&p, "data");
        let items = list(em, &p, "data")?;
        if items.len() != range_and_bearing::PAYLOAD_BYTES {
            return Err(fe(
                dp,
                format!(
                    "expected {} bytes, found {}",
                    range_and_bearing::PAYLOAD_BYTES,
                    items.len()
                ),
            ));
        }
        let mut data = [0u8; range_and_bearing::PAYLOAD_BYTES];
        for (k, bv) in items.iter().enumerate() {
            data[k] = de::<u8>(bv, &format!("{dp}[{k}]"), "a byte (0 to 255)")?;
        }
        rab.push(GoldenRab {
            data,
            range: num(em, &p, "range")?,
            horizontal_bearing: num(em, &p, "horizontal_bearing")?,
            vertical_bearing: if em.contains_key("vertical_bearing") {
                num(em, &p, "vertical_bearing")?
            } else {
                0.0
            },
        });
    }
    Ok(GoldenFrame {
        pose,
        proximity,
        ground,
        scanner_short,
        scanner_long,
        rab,
    })
}

impl GoldenCase {
    fn err(
        &self,
        file: &GoldenFile,
        field: impl Into<String>,
        problem: impl Into<String>,
    ) -> GoldenError {
        GoldenError {
            file: file.file.clone(),
            case: Some(format!("`{}`", self.name)),
            field: field.into(),
            problem: problem.into(),
        }
    }

    /// `base` with the file's boxes instead of its own, the case's extra boxes, scanner and
    /// tick rate. Refuses a robot overlapping a box or another robot, which ARGoS would have
    /// refused to place (grippers may overlap: one golden case has a gripper in a wall).
    pub fn scenario(&self, file: &GoldenFile, base: &Scenario) -> Result<Scenario, GoldenError> {
        let mut s = base.clone();
        s.arena.boxes = file
            .arena_boxes
            .iter()
            .map(|b| BoxSpec {
                name: b.id.clone(),
                centre: [b.position[0], b.position[1]],
                size: [b.size[0], b.size[1]],
                yaw_deg: b.yaw_deg,
                height: b.size[2],
            })
            .collect();
        s.arena
            .boxes
            .extend(self.extra_boxes.iter().map(|b| BoxSpec {
                name: b.id.clone(),
                centre: b.centre,
                size: [b.size[0], b.size[1]],
                yaw_deg: 0.0,
                height: b.size[2],
            }));
        if let Some(t) = file.ticks_per_second {
            s.tick_rate = t;
        }
        s.scanner.mode = self.scanner_mode;
        s.scanner.value = self.scanner_value;
        s.robots.count = self.robots.len() as u32;
        let r = s.robots.body_radius;
        for (i, a) in self.robots.iter().enumerate() {
            for b in &s.arena.boxes {
                if b.geom().distance_to(&Point::new(a.x, a.y)) < r {
                    return Err(self.err(
                        file,
                        format!("robots[{i}]"),
                        format!("robot `{}` overlaps box `{}`", a.id, b.name),
                    ));
                }
            }
            for b in &self.robots[..i] {
                let d = ((a.x - b.x).powi(2) + (a.y - b.y).powi(2)).sqrt();
                if d < 2.0 * r {
                    return Err(self.err(
                        file,
                        format!("robots[{i}]"),
                        format!(
                            "robot `{}` overlaps robot `{}` (centres {:.6} m apart, bodies need {:.6})",
                            a.id,
                            b.id,
                            d,
                            2.0 * r
                        ),
                    ));
                }
            }
        }
        Ok(s)
    }

    /// The robots' poses, in declaration order (world ids 1, 2, ...).
    pub fn poses(&self) -> Vec<Pose> {
        self.robots
            .iter()
            .map(|r| Pose {
                x: r.x,
                y: r.y,
                yaw: r.yaw_deg.to_radians(),
            })
            .collect()
    }

    /// What robot `k` broadcasts in the step that produces `tick`: its controller calls
    /// `set_data(1, N)` at its first step, so the message carries N from tick 2 on.
    pub fn payload(&self, k: usize, tick: u64) -> [u8; range_and_bearing::PAYLOAD_BYTES] {
        let mut p = [0; range_and_bearing::PAYLOAD_BYTES];
        if tick >= 2 {
            p[0] = self.robots.get(k).map_or(0, |r| r.number);
        }
        p
    }

    pub fn last_tick(&self) -> u64 {
        self.readings.last().map_or(0, |r| r.tick)
    }
}

/// How close is close enough.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Tolerances {
    /// Proximity and ground values.
    pub value: f64,
    /// Scanner distances, RAB ranges and pose positions, in cm.
    pub distance_cm: f64,
    /// Every angle, in rad.
    pub angle: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            value: 1e-6,
            distance_cm: 1e-4,
            angle: 1e-6,
        }
    }
}

/// The sensors compared, in report order.
pub const SENSORS: [&str; 6] = [
    "proximity",
    "ground",
    "scanner_short",
    "scanner_long",
    "rab",
    "pose",
];

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SensorStats {
    pub readings: u64,
    pub outside: u64,
    /// Largest deviation seen, per quantity (`value`, `angle`, `distance_cm`, ...).
    pub worst: BTreeMap<String, f64>,
}

/// One reading outside tolerance.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Mismatch {
    pub tick: u64,
    pub robot: String,
    pub sensor: String,
    /// Position in the list, when the sensor has one.
    pub index: Option<usize>,
    pub what: String,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct CaseReport {
    pub name: String,
    pub sensors: BTreeMap<String, SensorStats>,
    pub mismatches: Vec<Mismatch>,
    /// Set when the case could not be run at all.
    pub error: Option<String>,
}

impl CaseReport {
    pub fn new(name: &str) -> CaseReport {
        CaseReport {
            name: name.to_string(),
            sensors: SENSORS
                .iter()
                .map(|s| (s.to_string(), SensorStats::default()))
                .collect(),
            mismatches: Vec::new(),
            error: None,
        }
    }

    pub fn passed(&self) -> bool {
        self.error.is_none() && self.mismatches.is_empty()
    }

    fn stats(&mut self, sensor: &str) -> &mut SensorStats {
        self.sensors.entry(sensor.to_string()).or_default()
    }

    fn worst(&mut self, sensor: &str, quantity: &str, dev: f64) {
        let w = self
            .stats(sensor)
            .worst
            .entry(quantity.to_string())
            .or_insert(0.0);
        if dev > *w || dev.is_nan() {
            *w = dev;
        }
    }

    fn outside(
        &mut self,
        tick: u64,
        robot: &str,
        sensor: &str,
        index: Option<usize>,
        what: String,
    ) {
        self.stats(sensor).outside += 1;
        self.mismatches.push(Mismatch {
            tick,
            robot: robot.to_string(),
            sensor: sensor.to_string(),
            index,
            what,
        });
    }

    /// Compares robot `robot`'s frame (and pose) at `tick` with ARGoS's.
    #[allow(clippy::too_many_arguments)]
    pub fn compare(
        &mut self,
        tick: u64,
        robot: &str,
        expected: &GoldenFrame,
        got: &SensorFrame,
        pose: Pose,
        ground_offsets: &[[f64; 2]; 4],
        tol: &Tolerances,
    ) {
        let check = |report: &mut CaseReport,
                     sensor: &str,
                     quantity: &str,
                     want: f64,
                     have: f64,
                     limit: f64|
         -> Option<String> {
            let dev = (want - have).abs();
            report.worst(sensor, quantity, dev);
            // NaN is outside every tolerance.
            (dev.is_nan() || dev > limit)
                .then(|| format!("{quantity}: ARGoS {want:.17}, ours {have:.17}"))
        };
        // Proximity.
        self.stats("proximity").readings += expected.proximity.len() as u64;
        if expected.proximity.len() != got.proximity.sensors.len() {
            self.outside(
                tick,
                robot,
                "proximity",
                None,
                format!(
                    "ARGoS lists {} sensors, ours {}",
                    expected.proximity.len(),
                    got.proximity.sensors.len()
                ),
            );
        }
        for (k, (want, have)) in expected
            .proximity
            .iter()
            .zip(&got.proximity.sensors)
            .enumerate()
        {
            let problems: Vec<String> = [
                check(self, "proximity", "value", want[0], have.value, tol.value),
                check(self, "proximity", "angle", want[1], have.angle, tol.angle),
            ]
            .into_iter()
            .flatten()
            .collect();
            if !problems.is_empty() {
                self.outside(tick, robot, "proximity", Some(k), problems.join("; "));
            }
        }
        // Motor ground.
        self.stats("ground").readings += expected.ground.len() as u64;
        if expected.ground.len() != got.motor_ground.values.len() {
            self.outside(
                tick,
                robot,
                "ground",
                None,
                format!(
                    "ARGoS lists {} sensors, ours {}",
                    expected.ground.len(),
                    got.motor_ground.values.len()
                ),
            );
        }
        for (k, (want, have)) in expected
            .ground
            .iter()
            .zip(&got.motor_ground.values)
            .enumerate()
        {
            let mut problems: Vec<String> =
                check(self, "ground", "value", want[0], *have, tol.value)
                    .into_iter()
                    .collect();
            let o = ground_offsets[k];
            for (axis, (w, h)) in [(want[1], o[0] * 100.0), (want[2], o[1] * 100.0)]
                .into_iter()
                .enumerate()
            {
                if let Some(p) = check(self, "ground", "offset_cm", w, h, tol.distance_cm) {
                    problems.push(format!("{} {p}", ["x", "y"][axis]));
                }
            }
            if !problems.is_empty() {
                self.outside(tick, robot, "ground", Some(k), problems.join("; "));
            }
        }
        // Scanner.
        for (sensor, want_list, have_list) in [
            (
                "scanner_short",
                &expected.scanner_short,
                got.distance_scanner.short(),
            ),
            (
                "scanner_long",
                &expected.scanner_long,
                got.distance_scanner.long(),
            ),
        ] {
            self.stats(sensor).readings += want_list.len() as u64;
            if want_list.len() != have_list.len() {
                self.outside(
                    tick,
                    robot,
                    sensor,
                    None,
                    format!(
                        "ARGoS lists {} readings, ours {}",
                        want_list.len(),
                        have_list.len()
                    ),
                );
            }
            for (k, (want, have)) in want_list.iter().zip(have_list).enumerate() {
                let mut problems: Vec<String> =
                    check(self, sensor, "angle", want[0], have.angle, tol.angle)
                        .into_iter()
                        .collect();
                let sentinel = |d: f64| d == -1.0 || d == -2.0;
                if sentinel(want[1]) || sentinel(have.distance_cm) {
                    if want[1] != have.distance_cm {
                        problems.push(format!(
                            "distance: ARGoS {}, ours {}",
                            want[1], have.distance_cm
                        ));
                    }
                } else if let Some(p) = check(
                    self,
                    sensor,
                    "distance_cm",
                    want[1],
                    have.distance_cm,
                    tol.distance_cm,
                ) {
                    problems.push(p);
                }
                if !problems.is_empty() {
                    self.outside(tick, robot, sensor, Some(k), problems.join("; "));
                }
            }
        }
        // RAB.
        let have_rab = got.range_and_bearing.messages();
        self.stats("rab").readings += expected.rab.len() as u64;
        if got.range_and_bearing.overflow != 0 {
            self.outside(
                tick,
                robot,
                "rab",
                None,
                format!(
                    "{} messages overflowed the frame",
                    got.range_and_bearing.overflow
                ),
            );
        }
        if expected.rab.len() != have_rab.len() {
            self.outside(
                tick,
                robot,
                "rab",
                None,
                format!(
                    "ARGoS received {} messages, ours {}",
                    expected.rab.len(),
                    have_rab.len()
                ),
            );
        }
        for (k, (want, have)) in expected.rab.iter().zip(have_rab).enumerate() {
            let mut problems = Vec::new();
            if want.data != have.data {
                problems.push(format!("data: ARGoS {:?}, ours {:?}", want.data, have.data));
            }
            problems.extend(check(
                self,
                "rab",
                "range_cm",
                want.range,
                have.range_cm,
                tol.distance_cm,
            ));
            problems.extend(check(
                self,
                "rab",
                "bearing",
                want.horizontal_bearing,
                have.bearing,
                tol.angle,
            ));
            // The world models no elevation: every emitter is at the same height.
            problems.extend(check(
                self,
                "rab",
                "vertical_bearing",
                want.vertical_bearing,
                0.0,
                tol.angle,
            ));
            if !problems.is_empty() {
                self.outside(tick, robot, "rab", Some(k), problems.join("; "));
            }
        }
        // Pose: the robot must not have moved.
        if let Some(p) = expected.pose {
            self.stats("pose").readings += 1;
            let problems: Vec<String> = [
                check(
                    self,
                    "pose",
                    "position_cm",
                    p[0] * 100.0,
                    pose.x * 100.0,
                    tol.distance_cm,
                ),
                check(
                    self,
                    "pose",
                    "position_cm",
                    p[1] * 100.0,
                    pose.y * 100.0,
                    tol.distance_cm,
                ),
                check(
                    self,
                    "pose",
                    "yaw",
                    protocol::angle::signed_normalize(p[2].to_radians()),
                    protocol::angle::signed_normalize(pose.yaw),
                    tol.angle,
                ),
            ]
            .into_iter()
            .flatten()
            .collect();
            if !problems.is_empty() {
                self.outside(tick, robot, "pose", None, problems.join("; "));
            }
        }
    }
}
