//! ARGoS's golden sensor readings (`argos-golden/*.json`): parsing, turning a case into a
//! scenario and poses, and comparing frames with what ARGoS read.
//!
//! Parsing is serde's, with unknown keys refused (a misspelt field silently skipped would
//! compare nothing) and every refusal naming the file, the case and the field
//! (`robots[1].x`, through `serde_path_to_error`). The file's structure (cases, robots, ticks)
//! is read here, a robot's frame and a tick of readings by the layout both kinds of golden
//! file share ([`crate::sim::golden`]); each device reads its own part of a case and of every
//! frame (`crate::devices::golden`), and compares its own readings.

use std::collections::BTreeMap;
use std::fmt;

use protocol::{Command, SensorFrame};
use serde::de::{self, Deserializer, IgnoredAny, MapAccess, Visitor};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::devices::{Compare, GoldenCases, GoldenFrames, Specs};
use crate::sim::body::Pose;
use crate::sim::geometry::Point;
pub use crate::sim::golden::GoldenFrame;
use crate::sim::golden::{Framed, RawTick, SharedArena, expected, unknown};
use crate::sim::motion::MotionModel;
use crate::sim::motion::dynamics2d::engine_angle;
use crate::sim::scenario::{BoxSpec, Scenario};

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

/// Reads `T` from `v`, naming the field of any error.
fn read<'v, T: Deserialize<'v>>(v: &'v Value) -> Fr<T> {
    serde_path_to_error::deserialize(v).map_err(|e| {
        let path = e.path().to_string();
        fe(
            if path == "." { String::new() } else { path },
            e.into_inner().to_string(),
        )
    })
}

/// A box listed in the arena file.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoldenBox {
    pub id: String,
    pub size: [f64; 3],
    pub position: [f64; 3],
    pub yaw_deg: f64,
    /// A movable box's mass (`movable="true"`), `None` for a static box.
    pub mass: Option<f64>,
}

/// A box a case adds (axis-aligned, on the floor).
#[derive(Clone, Debug, PartialEq)]
pub struct GoldenExtraBox {
    pub id: String,
    pub size: [f64; 3],
    pub centre: [f64; 2],
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawExtraBox {
    id: String,
    sx: f64,
    sy: f64,
    sz: f64,
    x: f64,
    y: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct GoldenRobot {
    /// As declared, e.g. `fb3`.
    pub id: String,
    /// The number in the id: what the case's controller broadcasts in RAB byte 1.
    pub number: u8,
    pub x: f64,
    pub y: f64,
    pub yaw_deg: f64,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRobot {
    id: String,
    x: f64,
    y: f64,
    yaw_deg: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct GoldenTick {
    pub tick: u64,
    /// By robot, in declaration order; `None` when the file has no entry for that robot.
    pub robots: Vec<Option<GoldenFrame>>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct GoldenCase {
    pub name: String,
    pub robots: Vec<GoldenRobot>,
    pub extra_boxes: Vec<GoldenExtraBox>,
    pub readings: Vec<GoldenTick>,
    /// Every device's part of the case (the scanner's drive).
    pub devices: GoldenCases,
    /// A noise case's statistics, compared instead of its readings.
    pub noise: Option<crate::sim::noise_check::NoiseCase>,
    /// How the case's robots move: the study's four files keep the study's kinematic model
    /// (their robots never drive), the others ARGoS's dynamics2d, which also makes their
    /// bodies (`poses`).
    pub motion: MotionModel,
    /// The boxes' and cylinders' poses ARGoS's loop functions logged after each tick
    /// (`entity_poses`): what robots pushed, compared as robot poses are.
    pub objects: Vec<ObjectPose>,
}

/// A box's or cylinder's pose after a tick, as ARGoS's loop functions log it.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectPose {
    pub tick: u64,
    pub id: String,
    pub x: f64,
    pub y: f64,
    /// The turn about z, rad (the orientation's z Euler angle).
    pub yaw: f64,
}

#[derive(Clone, Debug, PartialEq)]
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

/// A golden file's top level: what the generator wrote about ARGoS (read and not kept), the
/// arena's boxes, and the cases (each read on its own, so that an error names its case).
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
    ticks_per_second: Option<f64>,
    #[serde(rename = "threads")]
    _threads: Option<IgnoredAny>,
    #[serde(rename = "random_seed")]
    _random_seed: Option<IgnoredAny>,
    #[serde(rename = "loop_functions")]
    _loop_functions: Option<IgnoredAny>,
    #[serde(rename = "controller_sensors")]
    _controller_sensors: Option<IgnoredAny>,
    #[serde(rename = "controller_actuators")]
    _controller_actuators: Option<IgnoredAny>,
    #[serde(rename = "foot_bot")]
    _foot_bot: Option<IgnoredAny>,
    #[serde(rename = "units")]
    _units: Option<IgnoredAny>,
    #[serde(rename = "configuration")]
    _configuration: Option<IgnoredAny>,
    #[serde(rename = "description")]
    _description: Option<IgnoredAny>,
    #[serde(rename = "generated_utc")]
    _generated_utc: Option<IgnoredAny>,
    arena_boxes: Vec<GoldenBox>,
    cases: Vec<Value>,
}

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
        let raw: RawFile = read(&root).map_err(top_err)?;
        if let Some(t) = raw.ticks_per_second
            && !(t > 0.0 && t.is_finite())
        {
            return Err(top_err(fe("ticks_per_second", "must be positive")));
        }
        for (i, b) in raw.arena_boxes.iter().enumerate() {
            let path = format!("arena_boxes[{i}]");
            if b.size.iter().any(|s| *s < 0.0) {
                return Err(top_err(fe(
                    format!("{path}.size"),
                    "sizes must not be negative",
                )));
            }
            if b.position[2] != 0.0 {
                return Err(top_err(fe(
                    format!("{path}.position"),
                    "boxes must stand on the floor (z = 0): the world's boxes span [0, height]",
                )));
            }
        }
        let mut cases = Vec::new();
        for (i, v) in raw.cases.iter().enumerate() {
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
            ticks_per_second: raw.ticks_per_second,
            arena_boxes: raw.arena_boxes,
            cases,
        })
    }
}

/// A case as the file has it: the case's own fields, and every device's part.
struct RawCase {
    name: String,
    robots: Vec<RawRobot>,
    extra_boxes: Vec<RawExtraBox>,
    readings: Vec<RawTick<SharedArena>>,
    devices: GoldenCases,
}

const CASE_KEYS: &[&str] = &[
    "name",
    "description",
    "robots",
    "extra_boxes",
    "readings",
    "derived",
    "argos_stderr",
];

impl<'de> Deserialize<'de> for RawCase {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<RawCase, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawCase;

            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a case object")
            }

            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<RawCase, A::Error> {
                let (mut name, mut robots, mut extra_boxes, mut readings) =
                    (None, None, Vec::new(), None);
                let mut devices = GoldenCases::default();
                while let Some(key) = map.next_key::<String>()? {
                    match key.as_str() {
                        "name" => name = Some(map.next_value()?),
                        "robots" => robots = Some(map.next_value()?),
                        "extra_boxes" => extra_boxes = map.next_value()?,
                        "readings" => readings = Some(map.next_value()?),
                        "description" | "derived" | "argos_stderr" => {
                            map.next_value::<IgnoredAny>()?;
                        }
                        k if devices.read_key(k, &mut map)? => {}
                        k => return Err(unknown(k, expected(CASE_KEYS, GoldenCases::keys()))),
                    }
                }
                if let Some(k) = devices.missing() {
                    return Err(de::Error::missing_field(k));
                }
                Ok(RawCase {
                    name: name.ok_or_else(|| de::Error::missing_field("name"))?,
                    robots: robots.ok_or_else(|| de::Error::missing_field("robots"))?,
                    extra_boxes,
                    readings: readings.ok_or_else(|| de::Error::missing_field("readings"))?,
                    devices,
                })
            }
        }
        d.deserialize_map(V)
    }
}

fn parse_case(v: &Value) -> Fr<GoldenCase> {
    let raw: RawCase = read(v)?;
    let mut robots: Vec<GoldenRobot> = Vec::new();
    for (i, r) in raw.robots.into_iter().enumerate() {
        let p = format!("robots[{i}]");
        let number =
            r.id.strip_prefix("fb")
                .and_then(|n| n.parse::<u8>().ok())
                .ok_or_else(|| {
                    fe(
                        format!("{p}.id"),
                        format!("`{}` is not `fb` followed by a number from 0 to 255", r.id),
                    )
                })?;
        if robots.iter().any(|o| o.id == r.id) {
            return Err(fe(
                format!("{p}.id"),
                format!("robot `{}` is declared twice", r.id),
            ));
        }
        robots.push(GoldenRobot {
            id: r.id,
            number,
            x: r.x,
            y: r.y,
            yaw_deg: r.yaw_deg,
        });
    }
    if robots.is_empty() {
        return Err(fe("robots", "a case needs at least one robot"));
    }
    let mut extra_boxes = Vec::new();
    for (i, b) in raw.extra_boxes.into_iter().enumerate() {
        let size = [b.sx, b.sy, b.sz];
        if size.iter().any(|s| *s < 0.0) {
            return Err(fe(
                format!("extra_boxes[{i}]"),
                "sizes must not be negative",
            ));
        }
        extra_boxes.push(GoldenExtraBox {
            id: b.id,
            size,
            centre: [b.x, b.y],
        });
    }
    let mut readings: Vec<GoldenTick> = Vec::new();
    for (i, t) in raw.readings.into_iter().enumerate() {
        let p = format!("readings[{i}]");
        let tp = format!("{p}.tick");
        if t.tick == 0 || t.tick > MAX_TICK {
            return Err(fe(tp, format!("must be between 1 and {MAX_TICK}")));
        }
        if readings.last().is_some_and(|r| r.tick >= t.tick) {
            return Err(fe(tp, "ticks must be listed in increasing order"));
        }
        let mut frames = vec![None; robots.len()];
        for (id, Framed(frame, _)) in t.robots {
            let fp = format!("{p}.robots.{id}");
            let Some(k) = robots.iter().position(|r| r.id == id) else {
                return Err(fe(fp, format!("robot `{id}` is not declared in `robots`")));
            };
            let number = robots[k].number;
            if let Some(n) = frame.numeric_id
                && n != u64::from(number)
            {
                return Err(fe(
                    format!("{fp}.numeric_id"),
                    format!("is {n}, but the robot's id says {number}"),
                ));
            }
            frames[k] = Some(frame);
        }
        readings.push(GoldenTick {
            tick: t.tick,
            robots: frames,
        });
    }
    Ok(GoldenCase {
        name: raw.name,
        robots,
        extra_boxes,
        readings,
        devices: raw.devices,
        noise: None,
        motion: MotionModel::Kinematic,
        objects: Vec::new(),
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

    /// `base` with the file's boxes instead of its own, the case's extra boxes, device
    /// settings and tick rate. Refuses a robot overlapping a box or another robot, which
    /// ARGoS would have refused to place (grippers may overlap: one golden case has a gripper
    /// in a wall).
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
                movable: b.mass.is_some(),
                mass: b.mass,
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
                movable: false,
                mass: None,
            }));
        if let Some(t) = file.ticks_per_second {
            s.tick_rate = t;
        }
        self.devices.setup(&mut s.devices);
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

    /// The robots' poses, in declaration order (world ids 1, 2, ...): their bodies as the
    /// case's motion makes them, which every reading from tick 1 on is of. Under dynamics2d
    /// the yaw is the engine's angle of the declared one
    /// ([`crate::sim::motion::dynamics2d::engine_angle`]: 270 degrees becomes -90).
    pub fn poses(&self) -> Vec<Pose> {
        let made = |yaw: f64| match self.motion {
            MotionModel::Kinematic => yaw,
            MotionModel::Dynamics2d { .. } => engine_angle(yaw),
        };
        self.robots
            .iter()
            .map(|r| Pose {
                x: r.x,
                y: r.y,
                yaw: made(r.yaw_deg.to_radians()),
            })
            .collect()
    }

    /// Robot `k`'s command in the step that produces `tick`: the settings of the case's
    /// controller (its wheels at 0; from its first step on, its number in RAB byte 1).
    pub fn command(&self, k: usize, tick: u64, cmd: &mut Command) {
        let number = self.robots.get(k).map_or(0, |r| r.number);
        GoldenCases::command(number, tick, cmd);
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

/// The sensors compared, in report order: every device's, the pose, then the poses of the
/// boxes and cylinders robots pushed.
pub fn sensors() -> Vec<&'static str> {
    let mut all = GoldenFrames::sensors();
    all.push("pose");
    all.push("entity_pose");
    all
}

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
    /// A noise case's comparison, channel by channel (`crate::sim::noise_check`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub noise: Vec<crate::sim::noise_check::NoiseLine>,
    /// A noise case's channels left out, and why.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub skipped: Vec<String>,
    /// For a case ARGoS itself stopped on, what ARGoS said and what the world did instead
    /// (`crate::sim::golden_stops`); the case then passes when the world did what it must.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub argos_stopped: Option<StoppedReport>,
}

/// A case ARGoS stopped on, as checked.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StoppedReport {
    pub argos: String,
    pub world: String,
}

/// How a case came out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    Passed,
    Failed,
    /// ARGoS itself stopped on the case, and the world did what it must instead.
    ArgosStops,
}

impl CaseReport {
    pub fn new(name: &str) -> CaseReport {
        CaseReport {
            name: name.to_string(),
            sensors: sensors()
                .iter()
                .map(|s| (s.to_string(), SensorStats::default()))
                .collect(),
            mismatches: Vec::new(),
            error: None,
            noise: Vec::new(),
            skipped: Vec::new(),
            argos_stopped: None,
        }
    }

    pub fn passed(&self) -> bool {
        self.error.is_none() && self.mismatches.is_empty()
    }

    pub fn verdict(&self) -> Verdict {
        match (self.passed(), &self.argos_stopped) {
            (false, _) => Verdict::Failed,
            (true, Some(_)) => Verdict::ArgosStops,
            (true, None) => Verdict::Passed,
        }
    }

    pub(crate) fn stats(&mut self, sensor: &str) -> &mut SensorStats {
        self.sensors.entry(sensor.to_string()).or_default()
    }

    pub(crate) fn worst(&mut self, sensor: &str, quantity: &str, dev: f64) {
        let w = self
            .stats(sensor)
            .worst
            .entry(quantity.to_string())
            .or_insert(0.0);
        if dev > *w || dev.is_nan() {
            *w = dev;
        }
    }

    pub(crate) fn outside(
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

    /// Compares robot `robot`'s frame (and pose) at `tick` with ARGoS's: every device the
    /// scenario declares (`devices`) compares its own reading.
    #[allow(clippy::too_many_arguments)]
    pub fn compare(
        &mut self,
        tick: u64,
        robot: &str,
        expected: &GoldenFrame,
        got: &SensorFrame,
        pose: Pose,
        devices: &Specs,
        tol: &Tolerances,
    ) {
        let mut c = Compare {
            report: self,
            tick,
            robot,
            tol,
        };
        expected.devices.compare(devices, got, &mut c);
        // Pose: the robot must not have moved.
        if let Some(p) = expected.pose {
            c.count("pose", 1);
            let signed = protocol::angle::signed_normalize;
            let problems = [
                c.check(
                    "pose",
                    "position_cm",
                    p[0] * 100.0,
                    pose.x * 100.0,
                    tol.distance_cm,
                ),
                c.check(
                    "pose",
                    "position_cm",
                    p[1] * 100.0,
                    pose.y * 100.0,
                    tol.distance_cm,
                ),
                c.check(
                    "pose",
                    "yaw",
                    signed(p[2].to_radians()),
                    signed(pose.yaw),
                    tol.angle,
                ),
            ];
            c.outside_if("pose", None, problems.into_iter().flatten().collect());
        }
    }

    /// Compares a box's or cylinder's pose (`entity_pose`) with the one ARGoS logged: its
    /// centre and turn, within the tolerances of a robot's pose.
    pub fn compare_object(
        &mut self,
        want: &ObjectPose,
        x: f64,
        y: f64,
        yaw: f64,
        tol: &Tolerances,
    ) {
        let mut c = Compare {
            report: self,
            tick: want.tick,
            robot: &want.id,
            tol,
        };
        let sensor = "entity_pose";
        c.count(sensor, 1);
        let signed = protocol::angle::signed_normalize;
        let problems = [
            c.check(
                sensor,
                "position_cm",
                want.x * 100.0,
                x * 100.0,
                tol.distance_cm,
            ),
            c.check(
                sensor,
                "position_cm",
                want.y * 100.0,
                y * 100.0,
                tol.distance_cm,
            ),
            c.check(sensor, "yaw", signed(want.yaw), signed(yaw), tol.angle),
        ];
        c.outside_if(sensor, None, problems.into_iter().flatten().collect());
    }
}
