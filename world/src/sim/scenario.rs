//! The scenario file: everything about an experiment that is data, not code.
//!
//! A scenario is TOML (see `scenarios/landmarks.toml`, the study's arena, for every key with
//! its meaning). Loading is strict: unknown keys, wrong types and inconsistent values are
//! refused with an error naming the file, the field and the problem, because a silently
//! ignored typo would quietly change an experiment.

use std::collections::BTreeMap;
use std::fmt;
use std::io::Read;
use std::path::Path;
use std::sync::Arc;

use protocol::ControllerParams;
use protocol::agent::LuaEngine;
use protocol::colour::Rgb;
use serde::de::{DeserializeSeed, Deserializer, IntoDeserializer, MapAccess, Visitor};
use serde::ser::{SerializeMap, Serializer};
use serde::{Deserialize, Serialize};

use crate::devices::{Problem, Specs};

use crate::experiment::ExperimentKind;
use crate::experiment::lua::LoopFunctionsSpec;
use crate::sim::floor::{FloorImage, FloorImageError};
use crate::sim::geometry::{BoxGeom, CylinderGeom};
use crate::sim::limits::MAX_SCENARIO_BYTES;
use crate::sim::motion::MotionModel;

/// The study's arena, compiled in so that a run needs no file.
pub const DEFAULT_SCENARIO_TOML: &str = include_str!("../../../scenarios/landmarks.toml");
pub const DEFAULT_SCENARIO_NAME: &str = "scenarios/landmarks.toml (built in)";

/// A scenario as its file says it. The devices' tables (`[proximity]`, `[scanner]`,
/// `[ground]`, `[rab]`, ...) are the devices' own ([`Specs`], `crate::devices`): read and
/// written in the devices' list order, after `[robots]`, so that a file written back
/// ([`Scenario::to_toml_string`]) has the keys in the order of the files it was read from.
///
/// Read a scenario through serde's `Deserialize` trait (`<Scenario as Deserialize>`, or
/// `toml::from_str`): the inherent `Scenario::deserialize` that the derive makes reads the
/// scenario's own fields alone, and refuses any device's table.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    pub tick_rate: f64,
    /// What the run studies (`crate::experiment`): the chain-formation study unless the file
    /// says otherwise, and left out of the file then, so that the files written before the
    /// choice existed read and write back as they were.
    #[serde(default, skip_serializing_if = "ExperimentKind::is_default")]
    pub experiment: ExperimentKind,
    pub arena: ArenaSpec,
    pub floor: FloorSpec,
    /// The chain study's targets and nest; an experiment that reads neither (`none`) may go
    /// without them, and the file then leaves them out.
    #[serde(default)]
    pub targets: Vec<TargetSpec>,
    #[serde(default)]
    pub nest: NestSpec,
    pub robots: RobotSpec,
    /// How the wheels move the bodies (`[motion]`): kinematic unless the file says
    /// otherwise, and left out of the file then, so that the files written before the choice
    /// existed read and write back as they were.
    #[serde(default, skip_serializing_if = "MotionModel::is_default")]
    pub motion: MotionModel,
    /// The tables of the devices the scenario declares; a device whose table is absent is
    /// neither sensed nor applied.
    #[serde(skip)]
    pub devices: Specs,
    pub controller: ControllerParams,
    /// An ARGoS Lua controller to run instead of the built-in one; absent by default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lua: Option<LuaSpec>,
    /// The loop-functions script of `experiment = "lua"` (`[loop_functions]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loop_functions: Option<LoopFunctionsSpec>,
}

/// An ARGoS Lua controller script and what ARGoS gave it (`[lua]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LuaSpec {
    /// The script; a relative path is relative to the scenario file's folder.
    pub script: String,
    /// The folder `dofile` and `require` resolve relative paths against, ARGoS's working
    /// folder; relative to the scenario file's folder, which is the default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub work_dir: Option<String>,
    /// Robot i's `robot.id` is this prefix followed by i.
    pub id_prefix: String,
    /// `robot.params`: strings, numbers or booleans, which the script sees as strings (the
    /// attributes of ARGoS's `<params>`).
    #[serde(default)]
    pub params: BTreeMap<String, toml::Value>,
    /// The interpreter: Lua 5.3 (ARGoS's) unless the run asks for LuaJIT, which runs in
    /// agent processes only. Left out of the file when it is Lua 5.3, so that the scenarios,
    /// and the digests of the runs made before the choice existed, stay as they were.
    #[serde(default, skip_serializing_if = "is_lua53")]
    pub engine: LuaEngine,
}

fn is_lua53(engine: &LuaEngine) -> bool {
    *engine == LuaEngine::Lua53
}

impl LuaSpec {
    /// `params` as the script sees them: every value its text.
    pub fn param_strings(&self) -> BTreeMap<String, String> {
        self.params
            .iter()
            .map(|(k, v)| {
                let text = match v {
                    toml::Value::String(s) => s.clone(),
                    other => other.to_string(),
                };
                (k.clone(), text)
            })
            .collect()
    }

    /// Makes `script` and `work_dir` relative to `base` (the scenario file's folder) when they
    /// are relative, and sets `work_dir` to `base` when absent.
    pub fn resolve_paths(&mut self, base: &Path) {
        let join = |p: &str| {
            if Path::new(p).is_absolute() {
                p.to_string()
            } else {
                base.join(p).display().to_string()
            }
        };
        self.script = join(&self.script);
        self.work_dir = Some(match &self.work_dir {
            Some(w) => join(w),
            None => base.display().to_string(),
        });
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArenaSpec {
    pub min: [f64; 2],
    pub max: [f64; 2],
    #[serde(default)]
    pub boxes: Vec<BoxSpec>,
    /// The light entities (`[[arena.lights]]`), which the light sensor receives; left out of
    /// a file without any, so that the files written before lights existed write back as
    /// they were.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub lights: Vec<LightSpec>,
    /// Static cylinders (`[[arena.cylinders]]`); left out of a file without any, as lights
    /// are.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub cylinders: Vec<CylinderSpec>,
    /// The arena's box along z, metres (bottom, top), as ARGoS's `<arena size center>` has
    /// it: [0, 1] unless said (and then left out of the file). Only the LED medium's grid
    /// reads it (`[camera] grid_size`): the floor is at z = 0 whatever it says.
    #[serde(default = "default_z", skip_serializing_if = "is_default_z")]
    pub z: [f64; 2],
}

/// The arena's box along z that a file without one has: a metre from the floor up, as
/// ARGoS's files that centre a 1 m high arena half a metre up.
pub const DEFAULT_Z: [f64; 2] = [0.0, 1.0];

fn default_z() -> [f64; 2] {
    DEFAULT_Z
}

fn is_default_z(z: &[f64; 2]) -> bool {
    *z == DEFAULT_Z
}

/// A static cylinder standing on the floor, as ARGoS's `<cylinder>` has it: solid for robots
/// and for every ray below its top. What the file says (`[[arena.cylinders]]`), and the one
/// conversion to the shape the sensors, motion and the checks query
/// ([`CylinderSpec::geom`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderSpec {
    /// Unique among the cylinders, as ARGoS's entity ids are.
    pub id: String,
    pub centre: [f64; 2],
    pub radius: f64,
    pub height: f64,
    /// Pushed by robots under the `dynamics2d` model, as ARGoS's `movable="true"` cylinder
    /// is; left out of a file for a static cylinder.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub movable: bool,
    /// A movable cylinder's mass, kg (ARGoS's `mass`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
}

impl CylinderSpec {
    /// The mass the engine gives a movable cylinder: the file's, or ARGoS's default.
    pub fn mass(&self) -> f64 {
        self.mass.unwrap_or(DEFAULT_MASS)
    }

    /// The cylinder ready for ray and contact queries.
    pub fn geom(&self) -> CylinderGeom {
        CylinderGeom::new(self.centre.into(), self.radius, self.height)
    }
}

/// A light entity as ARGoS's `<light>` has it: bodyless (nothing collides with it or is
/// hidden by it), seen by the light sensor at its position with its intensity.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightSpec {
    /// Unique among the lights: the light sensor adds the lights up in the order of their ids
    /// (ARGoS's map of entities per id), which decides a reading's last bits.
    pub id: String,
    /// The centre of the light, metres; z is its height above the floor.
    pub position: [f64; 3],
    /// What a camera would see; the light sensor ignores it (a black light shines).
    pub colour: Rgb,
    /// Scales the distance the light is received from (distance / intensity); 0 puts it out.
    pub intensity: f64,
    /// ARGoS's LED medium the light is added to (`medium="leds"`), kept for the way back to
    /// ARGoS; nothing here reads it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub medium: Option<String>,
}

/// A static box standing on the floor: what the file says (`[[arena.boxes]]`), and the one
/// conversion to the shape the sensors, motion and the checks query ([`BoxSpec::geom`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    pub name: String,
    pub centre: [f64; 2],
    /// Full extent along the box's own x and y axes.
    pub size: [f64; 2],
    #[serde(default)]
    pub yaw_deg: f64,
    pub height: f64,
    /// Pushed by robots under the `dynamics2d` model, as ARGoS's `movable="true"` box is
    /// (`[motion]`; [`crate::sim::motion::contacts`]); left out of a file for a static box.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub movable: bool,
    /// A movable box's mass, kg (ARGoS's `mass`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
}

/// ARGoS's mass of a movable box or cylinder without one (`CBoxEntity`'s and
/// `CCylinderEntity`'s `m_fMass`), kg.
pub const DEFAULT_MASS: f64 = 1.0;

impl BoxSpec {
    /// The mass the engine gives a movable box: the file's, or ARGoS's default.
    pub fn mass(&self) -> f64 {
        self.mass.unwrap_or(DEFAULT_MASS)
    }

    /// Half the extents along the box's own axes.
    pub fn half_extents(&self) -> [f64; 2] {
        [self.size[0] * 0.5, self.size[1] * 0.5]
    }

    /// The turn about z, radians counter-clockwise.
    pub fn yaw(&self) -> f64 {
        self.yaw_deg.to_radians()
    }

    /// The box ready for ray and contact queries.
    pub fn geom(&self) -> BoxGeom {
        BoxGeom::new(
            self.centre.into(),
            self.half_extents().into(),
            self.yaw(),
            self.height,
        )
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FloorSpec {
    pub background: f64,
    #[serde(default)]
    pub rects: Vec<FloorRect>,
    /// An image stretched over the arena as ARGoS stretches `<floor source="image">`
    /// (`crate::sim::floor`): the floor is then the image's grey levels, and `background` and
    /// `rects` paint nothing. Relative to the scenario file's folder; left out of a file
    /// without one, so that every other scenario reads and writes back as it was.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image: Option<String>,
    /// The image decoded, once per simulating process ([`FloorSpec::decode_image`]), shared by
    /// every clone of the scenario and every robot's sensors.
    #[serde(skip)]
    pub decoded: Option<Arc<FloorImage>>,
}

/// What the file says: the decoded image is what `image` names, not part of the scenario's
/// value (a scenario read back from its TOML is the same scenario before it is decoded).
impl PartialEq for FloorSpec {
    fn eq(&self, o: &FloorSpec) -> bool {
        self.background == o.background && self.rects == o.rects && self.image == o.image
    }
}

impl FloorSpec {
    /// Decodes `image` unless it already is (a scenario read from a file by
    /// [`Scenario::load`] is decoded there; one handed over as text, as to the world server,
    /// is decoded when its world is made).
    pub fn decode_image(&mut self) -> Result<(), FloorImageError> {
        if let (Some(path), None) = (&self.image, &self.decoded) {
            self.decoded = Some(Arc::new(FloorImage::load(Path::new(path))?));
        }
        Ok(())
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FloorRect {
    pub name: String,
    pub min: [f64; 2],
    pub max: [f64; 2],
    pub grey: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    pub centre: [f64; 2],
    pub radius: f64,
    #[serde(default)]
    pub grey: f64,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NestSpec {
    pub min: [f64; 2],
    pub max: [f64; 2],
    pub opening: [f64; 2],
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    pub count: u32,
    pub placement_min: [f64; 2],
    pub placement_max: [f64; 2],
    pub placement_attempts: u32,
    pub body_radius: f64,
    pub body_height: f64,
    pub wheel_base: f64,
    pub gripper_radius: f64,
    /// The robots as an ARGoS file places them, group after group in robot-id order (each
    /// `<distribute>` of foot-bots and each `<foot-bot>` placed by hand). Empty: the study's
    /// placement, `count` robots drawn uniformly in `placement_min`..`placement_max` with
    /// headings uniform in [0, 360) degrees, at most `placement_attempts` draws each. With
    /// groups, `count` is the sum of theirs and the placement keys bound no robot.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub groups: Vec<RobotGroup>,
}

/// Robots placed as one ARGoS `<distribute>` places them (a hand-placed `<foot-bot>` is a
/// group of one with constant draws): `count` robots, each drawn at a position and a heading,
/// drawn again while its footprint overlaps a box, another robot or the floor's edge, at most
/// `max_trials` times more (ARGoS gives up after `max_trials` retries, as placement does
/// here). The numbers come from the seeded placement stream (`crate::sim::placement`), not
/// ARGoS's generator: the same file and seed place the robots the same way in every
/// transport, not where ARGoS would.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotGroup {
    pub count: u32,
    /// The number the group's first robot's `robot.id` ends in (ARGoS's `base_num`, which
    /// names a `<distribute>`'s robots `base0`, `base1`, ...); the others count up from it.
    #[serde(default)]
    pub first_number: u32,
    /// Where each robot stands, metres.
    pub position: Draw<[f64; 2]>,
    /// Each robot's heading, degrees counter-clockwise from +x (the first of ARGoS's
    /// orientation angles, the turn about z).
    pub orientation: Draw<f64>,
    pub max_trials: u32,
    /// The group's Lua controller when it is not the scenario's `[lua]` (ARGoS's robots of
    /// one run may run different `<lua_controller>`s): its script, folder, parameters and the
    /// prefix of its robots' `robot.id`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lua: Option<LuaSpec>,
    /// What the group's robots' devices have of their own, as ARGoS's `<foot-bot>` attributes
    /// (`rab_range`, `rab_data_size`, `omnidirectional_camera_aperture`) give each robot its
    /// own: per device table, the keys that differ from the scenario's table (`rab = { range
    /// = 0.5, data_size = 4 }`, `camera = { aperture_deg = 80 }`). Only the keys a device lets
    /// robots have of their own are taken (`world::devices::Device::OWN_KEYS`).
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub devices: toml::Table,
}

/// How a group's positions or headings are drawn: ARGoS's distribution methods, as its
/// `<position>` and `<orientation>` elements name them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "snake_case", deny_unknown_fields)]
pub enum Draw<T> {
    /// Uniform in [min, max) per axis; an axis whose max is not above its min is max.
    Uniform { min: T, max: T },
    /// Normal per axis, of this mean and standard deviation.
    Gaussian { mean: T, std_dev: T },
    /// Always these values; a retry draws them again, so a hand-placed robot that overlaps
    /// something is refused.
    Constant { values: T },
    /// ARGoS's grid: `layout` points per axis (x first), `distances` apart, about `center`,
    /// filled x first, each robot the next point; a robot that overlaps is refused, as
    /// ARGoS's grid never retries.
    Grid {
        center: T,
        distances: T,
        layout: [u32; 3],
    },
}

/// Why a scenario was refused: which file, which field, what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    pub origin: String,
    pub field: String,
    pub problem: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.field.is_empty() {
            write!(f, "scenario {}: {}", self.origin, self.problem)
        } else {
            write!(
                f,
                "scenario {}: field `{}`: {}",
                self.origin, self.field, self.problem
            )
        }
    }
}

impl std::error::Error for ScenarioError {}

impl Scenario {
    /// The study's arena.
    pub fn default_landmarks() -> Scenario {
        Scenario::from_toml_str(DEFAULT_SCENARIO_TOML, DEFAULT_SCENARIO_NAME, &[])
            .expect("the built-in scenario is valid")
    }

    /// Reads and validates a scenario file (`-` is standard input), then applies `key=value`
    /// overrides.
    /// A `[lua]` script and working folder and a `[floor]` image given relative are taken
    /// relative to the file's folder (the current folder for standard input); the image is
    /// decoded here, and a file that is not one is refused naming both files.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Scenario, ScenarioError> {
        let (text, origin) = read_scenario_text(path)?;
        let mut s = Scenario::from_toml_str(&text, &origin, overrides)?;
        let base = match path.parent() {
            Some(p) if path != Path::new("-") && !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        if let Some(lua) = &mut s.lua {
            lua.resolve_paths(base);
        }
        if let Some(image) = &mut s.floor.image
            && Path::new(image.as_str()).is_relative()
        {
            *image = base.join(image.as_str()).display().to_string();
        }
        s.floor.decode_image().map_err(|e| ScenarioError {
            origin: origin.clone(),
            field: "floor.image".into(),
            problem: e.to_string(),
        })?;
        if let Some(lf) = &mut s.loop_functions
            && !Path::new(&lf.script).is_absolute()
        {
            lf.script = base.join(&lf.script).display().to_string();
        }
        Ok(s)
    }

    /// `path` or, when `None`, the built-in study arena; then the overrides.
    pub fn load_or_default(
        path: Option<&Path>,
        overrides: &[String],
    ) -> Result<Scenario, ScenarioError> {
        match path {
            Some(p) => Scenario::load(p, overrides),
            None => {
                Scenario::from_toml_str(DEFAULT_SCENARIO_TOML, DEFAULT_SCENARIO_NAME, overrides)
            }
        }
    }

    pub fn from_toml_str(
        text: &str,
        origin: &str,
        overrides: &[String],
    ) -> Result<Scenario, ScenarioError> {
        let err = |field: &str, problem: String| ScenarioError {
            origin: origin.to_string(),
            field: field.to_string(),
            problem,
        };
        if text.len() > MAX_SCENARIO_BYTES {
            return Err(err("", too_long()));
        }
        // Parse the file as written first, so that its own mistakes are reported with its
        // own line numbers.
        let mut scenario: Scenario = toml::from_str(text)
            .map_err(|e| err("", e.to_string().trim_end().replace('\n', "\n    ")))?;
        if !overrides.is_empty() {
            let mut table: toml::Table =
                toml::from_str(text).map_err(|e| err("", e.to_string()))?;
            for ov in overrides {
                apply_override(&mut table, ov).map_err(|(field, problem)| err(&field, problem))?;
            }
            scenario = <Scenario as Deserialize>::deserialize(toml::Value::Table(table))
                .map_err(|e| err("", format!("after overrides {overrides:?}: {e}")))?;
        }
        if let Some(rab) = &scenario.devices.range_and_bearing {
            scenario.controller.rab_range = rab.range * 100.0;
        }
        scenario.controller.rig = scenario.rig();
        scenario.controller.report = scenario
            .report_names()
            .map_err(|(field, problem)| err(&field, problem))?;
        scenario
            .validate()
            .map_err(|(field, problem)| err(&field, problem))?;
        Ok(scenario)
    }

    /// The variables its experiment reads of every controller: the experiment's own, or for
    /// loop functions in Lua the names `[loop_functions] reads` declares.
    pub fn report_names(&self) -> Result<protocol::ReportNames, (String, String)> {
        match (self.experiment, &self.loop_functions) {
            (ExperimentKind::Lua, Some(lf)) => lf
                .report_names()
                .map_err(|e| ("loop_functions.reads".to_string(), e)),
            (ExperimentKind::Lua, None) => Err((
                "loop_functions".to_string(),
                "experiment \"lua\" needs a [loop_functions] table naming its script".to_string(),
            )),
            (kind, _) => Ok(kind.report_names()),
        }
    }

    /// Checks what types cannot: signs, ranges and relations between fields.
    pub fn validate(&self) -> Result<(), (String, String)> {
        crate::sim::validate::validate(self)
    }

    pub fn dt(&self) -> f64 {
        1.0 / self.tick_rate
    }

    /// The scenario as TOML, for reports and traces that must say what they ran.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// The devices its robots carry, and what a controller knows of each: what every
    /// controller is handed with its parameters, unless its group's devices have keys of
    /// their own ([`Scenario::rig_of`]).
    pub fn rig(&self) -> protocol::devices::Rig {
        self.devices.rig(self)
    }

    /// Robot `robot`'s (1..=count) devices and what its controller knows of each: the
    /// scenario's rig, with what its group's devices have of their own.
    pub fn rig_of(&self, robot: u32) -> protocol::devices::Rig {
        let index = (robot as usize).wrapping_sub(1);
        self.own_specs(&self.devices)
            .into_iter()
            .find(|(robots, _)| robots.contains(&index))
            .map_or_else(|| self.rig(), |(_, specs)| specs.rig(self))
    }

    /// Every robot's rig, robot 1 first ([`Scenario::rig_of`]).
    pub fn rigs(&self) -> Vec<protocol::devices::Rig> {
        let mut all = vec![self.rig(); self.robots.count as usize];
        for (robots, specs) in self.own_specs(&self.devices) {
            let rig = specs.rig(self);
            for i in robots {
                if let Some(r) = all.get_mut(i) {
                    *r = rig;
                }
            }
        }
        all
    }

    /// The groups whose devices have keys of their own: each one's robots (by index) and
    /// their tables, `specs` with the group's keys over them. A group whose keys
    /// [`Specs::with_own`] refuses is left out (validation refuses the scenario first).
    pub fn own_specs(&self, specs: &Specs) -> Vec<(std::ops::Range<usize>, Specs)> {
        self.own_groups(specs)
            .filter_map(|(robots, _, own)| Some((robots, own.ok()?)))
            .collect()
    }

    /// Each group whose devices have keys of their own: its robots (by index), its place in
    /// `robots.groups`, and its tables or why they are refused.
    pub(crate) fn own_groups<'a>(
        &'a self,
        specs: &'a Specs,
    ) -> impl Iterator<Item = (std::ops::Range<usize>, usize, Result<Specs, Problem>)> + 'a {
        let mut first = 0usize;
        self.robots
            .groups
            .iter()
            .enumerate()
            .filter_map(move |(k, g)| {
                let robots = first..first + g.count as usize;
                first = robots.end;
                (!g.devices.is_empty()).then(|| (robots, k, specs.with_own(&g.devices, self)))
            })
    }

    /// This scenario's robots (their bodies, not their placement), device tables and
    /// controller parameters in an arena of its own: `min`..`max` without walls or boxes, a
    /// white floor, no targets, no nest, no experiment and no Lua script. What a file that
    /// brings its own arena (an ARGoS experiment, a golden case) starts from.
    pub fn own_arena(&self, name: &str, tick_rate: f64, min: [f64; 2], max: [f64; 2]) -> Scenario {
        let mut s = self.clone();
        s.name = name.to_string();
        s.experiment = ExperimentKind::None;
        s.controller.report = s.experiment.report_names();
        s.tick_rate = tick_rate;
        s.arena = ArenaSpec {
            min,
            max,
            boxes: Vec::new(),
            lights: Vec::new(),
            cylinders: Vec::new(),
            z: DEFAULT_Z,
        };
        s.floor = FloorSpec {
            background: 1.0,
            rects: Vec::new(),
            image: None,
            decoded: None,
        };
        s.targets.clear();
        s.nest = NestSpec::default();
        s.robots.placement_min = min;
        s.robots.placement_max = max;
        s.robots.groups.clear();
        s.lua = None;
        s.loop_functions = None;
        s
    }

    /// Robot `robot`'s Lua controller (its group's, else the scenario's `[lua]`) and the
    /// number its `robot.id` ends in; `None` when the robots run the built-in controller.
    pub fn lua_of(&self, robot: u32) -> Option<(&LuaSpec, u32)> {
        let mut first = 1;
        for g in &self.robots.groups {
            if robot < first + g.count {
                let lua = g.lua.as_ref().or(self.lua.as_ref())?;
                return Some((lua, g.first_number + (robot - first)));
            }
            first += g.count;
        }
        self.lua.as_ref().map(|l| (l, robot))
    }

    /// Every Lua controller the robots run, each once, with the first robot that runs it.
    pub fn lua_controllers(&self) -> Vec<(u32, &LuaSpec)> {
        let mut found: Vec<(u32, &LuaSpec)> = Vec::new();
        for robot in 1..=self.robots.count {
            if let Some((l, _)) = self.lua_of(robot)
                && !found.iter().any(|(_, f)| *f == l)
            {
                found.push((robot, l));
            }
        }
        found
    }

    /// The same arena `factor` times larger in the plane, for throughput studies at constant
    /// density: with `factor = sqrt(n / count)`, `n` robots get the floor, nest and placement
    /// region per robot that `count` robots have here, so a bench of more robots measures
    /// more robots rather than a more crowded nest (whose sensing and messages grow with the
    /// square of the count).
    ///
    /// Every position and extent in the floor plane is multiplied by `factor` about the
    /// origin: the arena's corners, every box's centre and both of its extents, the painted
    /// rectangles, the targets' centres, the nest (corners and opening) and the placement
    /// region. This is a similarity, so every relation the file's geometry has survives it
    /// exactly: what lay inside a region still does, walls that met still meet (whether at
    /// centre lines or at faces), perimeter walls still straddle the edge, the nest opening
    /// widens with the nest, and the floor free of boxes grows by exactly `factor^2`.
    ///
    /// Wall thickness is scaled too (0.1 m becomes 0.2 m at `factor = 2`), deliberately:
    /// keeping it would need a rule for which extent of a box is its thickness (the study's
    /// obstacles are 1 m x 1.5 m boxes, not walls), would make free area grow by slightly more
    /// than `factor^2`, and would open gaps wherever a wall ends at another wall's face. A
    /// thicker wall costs the same to sense: rays and line of sight meet its surface, and the
    /// cost is per box, not per square metre of box.
    ///
    /// What belongs to the robot or to the experiment's rules is unchanged: robot dimensions
    /// and ground-sensor offsets, sensor and RAB ranges, box heights and yaws, target radii (a
    /// target is a spot a robot must reach, not a region that grows with the floor), grey
    /// levels, the tick rate, the robot count and the controller's parameters (d_chain too).
    /// The name says the factor unless it is 1, where the result equals `self`.
    ///
    /// Pure: nothing is validated here. For `factor >= 1` a valid scenario stays valid (every
    /// clearance only grows); for other factors, or to be sure, call [`Scenario::validate`].
    pub fn scaled(&self, factor: f64) -> Scenario {
        let p = |v: [f64; 2]| [v[0] * factor, v[1] * factor];
        let mut s = self.clone();
        if factor != 1.0 {
            let shown = format!("{factor:.3}");
            let shown = shown.trim_end_matches('0').trim_end_matches('.');
            s.name = format!("{}, scaled x{shown}", self.name);
        }
        s.arena.min = p(s.arena.min);
        s.arena.max = p(s.arena.max);
        for b in &mut s.arena.boxes {
            b.centre = p(b.centre);
            b.size = p(b.size);
        }
        for r in &mut s.floor.rects {
            r.min = p(r.min);
            r.max = p(r.max);
        }
        for t in &mut s.targets {
            t.centre = p(t.centre);
        }
        s.nest.min = p(s.nest.min);
        s.nest.max = p(s.nest.max);
        s.nest.opening = p(s.nest.opening);
        s.robots.placement_min = p(s.robots.placement_min);
        s.robots.placement_max = p(s.robots.placement_max);
        for g in &mut s.robots.groups {
            g.position = match &g.position {
                Draw::Uniform { min, max } => Draw::Uniform {
                    min: p(*min),
                    max: p(*max),
                },
                Draw::Gaussian { mean, std_dev } => Draw::Gaussian {
                    mean: p(*mean),
                    std_dev: p(*std_dev),
                },
                Draw::Constant { values } => Draw::Constant { values: p(*values) },
                Draw::Grid {
                    center,
                    distances,
                    layout,
                } => Draw::Grid {
                    center: p(*center),
                    distances: p(*distances),
                    layout: *layout,
                },
            };
        }
        s
    }
}

fn too_long() -> String {
    format!(
        "longer than the limit of {MAX_SCENARIO_BYTES} bytes for a scenario \
         (world::sim::limits::MAX_SCENARIO_BYTES)"
    )
}

/// The one reader of scenario text: a file, or standard input for `-`, read up to
/// [`MAX_SCENARIO_BYTES`] and no further, so that `/dev/zero` or an endless pipe is refused
/// instead of filling memory. Returns the text and what errors call its origin.
pub fn read_scenario_text(path: &Path) -> Result<(String, String), ScenarioError> {
    let stdin = path.as_os_str() == "-";
    let origin = if stdin {
        "standard input".to_string()
    } else {
        path.display().to_string()
    };
    let err = |problem: String| ScenarioError {
        origin: origin.clone(),
        field: String::new(),
        problem,
    };
    let limit = MAX_SCENARIO_BYTES as u64 + 1;
    let mut bytes = Vec::new();
    let read = if stdin {
        std::io::stdin().lock().take(limit).read_to_end(&mut bytes)
    } else {
        std::fs::File::open(path).and_then(|f| f.take(limit).read_to_end(&mut bytes))
    };
    read.map_err(|e| err(format!("cannot read the file: {e}")))?;
    if bytes.len() > MAX_SCENARIO_BYTES {
        return Err(err(too_long()));
    }
    let text = String::from_utf8(bytes).map_err(|e| {
        err(format!(
            "not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        ))
    })?;
    Ok((text, origin))
}

/// Sets `a.b.c = value` in a TOML table. The value is parsed as TOML (so `1.2`, `true`,
/// `"rpm"` and `[1, 2]` work); a bare word that is not TOML is taken as a string. The key must
/// already exist, so a typo in an override is refused like a typo in the file.
pub fn apply_override(table: &mut toml::Table, spec: &str) -> Result<(), (String, String)> {
    let Some((key, raw)) = spec.split_once('=') else {
        return Err((
            spec.to_string(),
            "an override must look like key=value, for example rab.range=1.2".into(),
        ));
    };
    let key = key.trim();
    let raw = raw.trim();
    let value: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(raw.into())),
        Err(_) => toml::Value::String(raw.into()),
    };
    let parts: Vec<&str> = key.split('.').collect();
    // `[motion]`, which a kinematic file leaves out: `motion.model=dynamics2d` makes it, and
    // `motion.model=kinematic` takes dynamics2d's `iterations` with the model it replaces.
    if parts.len() == 2 && parts[0] == "motion" {
        let motion = table
            .entry("motion")
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if let (toml::Value::Table(t), ["motion", "model"], toml::Value::String(name)) =
            (motion, parts.as_slice(), &value)
            && name == "kinematic"
        {
            t.remove("iterations");
        }
    }
    let mut cur = table;
    for (i, part) in parts.iter().enumerate() {
        let last = i + 1 == parts.len();
        // A device every robot has needs no table in the file (the wheels): a key of it makes
        // the table.
        if i == 0
            && !last
            && !cur.contains_key(*part)
            && crate::devices::Specs::implied().declares(part)
        {
            cur.insert(part.to_string(), toml::Value::Table(toml::Table::new()));
        }
        // A Lua script's parameters are its own: `lua.params.NAME` may add one.
        // ... and `lua.engine`, which a file leaves out when it is Lua 5.3, and `experiment`,
        // which it leaves out when it is the chain study, and a device's noise keys.
        // A device's noise keys, which a file leaves out when there is no noise.
        let noise = i == 1
            && crate::devices::ARGOS
                .iter()
                .any(|d| d.names.scenario_key == Some(parts[0]) && d.noise.contains(part));
        let optional = parts[..i] == ["lua", "params"]
            || parts == ["lua", "engine"]
            || parts == ["experiment"]
            || parts[..i] == ["motion"]
            || noise;
        if last && optional && !cur.contains_key(*part) {
            cur.insert(part.to_string(), value);
            return Ok(());
        }
        let Some(entry) = cur.get_mut(*part) else {
            return Err((key.to_string(), "no such key in the scenario".into()));
        };
        if last {
            // An integer given where the file has a float (robots.count=30 is fine, but
            // rab.range=2 must become 2.0).
            let value = match (&*entry, value) {
                (toml::Value::Float(_), toml::Value::Integer(n)) => toml::Value::Float(n as f64),
                (_, v) => v,
            };
            *entry = value;
            return Ok(());
        }
        match entry {
            toml::Value::Table(t) => cur = t,
            _ => {
                return Err((key.to_string(), format!("`{part}` is a value, not a table")));
            }
        }
    }
    Ok(())
}

/// The scenario's own tables, then the devices' in list order, then `[controller]` and
/// `[lua]`: the order of the files.
impl Serialize for Scenario {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(None)?;
        m.serialize_entry("name", &self.name)?;
        m.serialize_entry("tick_rate", &self.tick_rate)?;
        if !self.experiment.is_default() {
            m.serialize_entry("experiment", &self.experiment)?;
        }
        m.serialize_entry("arena", &self.arena)?;
        m.serialize_entry("floor", &self.floor)?;
        // An experiment without targets and nest writes neither (the chain study always
        // writes both, so that its files read back as they were).
        let chain = self.experiment == ExperimentKind::Chain;
        if chain || !self.targets.is_empty() {
            m.serialize_entry("targets", &self.targets)?;
        }
        if chain || self.nest != NestSpec::default() {
            m.serialize_entry("nest", &self.nest)?;
        }
        m.serialize_entry("robots", &self.robots)?;
        if !self.motion.is_default() {
            m.serialize_entry("motion", &self.motion)?;
        }
        self.devices.write_tables(&mut m)?;
        m.serialize_entry("controller", &self.controller)?;
        if let Some(lua) = &self.lua {
            m.serialize_entry("lua", lua)?;
        }
        if let Some(lf) = &self.loop_functions {
            m.serialize_entry("loop_functions", lf)?;
        }
        m.end()
    }
}

/// A device's table goes to the device ([`Specs::read_table`]), every other key to the
/// scenario's own fields, each read straight from the file's deserializer, so that every
/// error keeps the file's line (TOML's) and field.
impl<'de> Deserialize<'de> for Scenario {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Scenario, D::Error> {
        d.deserialize_map(ScenarioVisitor)
    }
}

struct ScenarioVisitor;

impl<'de> Visitor<'de> for ScenarioVisitor {
    type Value = Scenario;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a scenario table")
    }

    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Scenario, A::Error> {
        let mut devices = Specs::implied();
        let mut s = Scenario::deserialize(WithDevices {
            map,
            devices: &mut devices,
        })?;
        s.devices = devices;
        Ok(s)
    }
}

/// The file's table as the scenario's own fields see it: the devices' tables taken out as
/// they come.
struct WithDevices<'s, A> {
    map: A,
    devices: &'s mut Specs,
}

impl<'de, A: MapAccess<'de>> Deserializer<'de> for WithDevices<'_, A> {
    type Error = A::Error;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, A::Error> {
        visitor.visit_map(self)
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        option unit unit_struct newtype_struct seq tuple tuple_struct map struct enum
        identifier ignored_any
    }
}

impl<'de, A: MapAccess<'de>> MapAccess<'de> for WithDevices<'_, A> {
    type Error = A::Error;

    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, A::Error> {
        let mut own = Some(seed);
        loop {
            match self.map.next_key_seed(KeySeed { own: &mut own })? {
                None => return Ok(None),
                Some(Key::Own(v)) => return Ok(Some(v)),
                Some(Key::Device(key)) => {
                    self.devices.read_table(&key, &mut self.map)?;
                }
            }
        }
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, A::Error> {
        self.map.next_value_seed(seed)
    }
}

/// A key of the file's table: a device's table, or one of the scenario's own fields.
enum Key<V> {
    Own(V),
    Device(String),
}

/// Tells a device's key from the scenario's own, which go to `own` (the derived field
/// seed); a key that is neither is refused with every key the file may have.
struct KeySeed<'s, K> {
    own: &'s mut Option<K>,
}

impl<'de, K: DeserializeSeed<'de>> DeserializeSeed<'de> for KeySeed<'_, K> {
    type Value = Key<K::Value>;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        let key = String::deserialize(d)?;
        if !key.is_empty() && Specs::KEYS.contains(&key.as_str()) {
            return Ok(Key::Device(key));
        }
        if !own_keys().contains(&key.as_str()) {
            return Err(serde::de::Error::unknown_field(&key, all_keys()));
        }
        let own = self.own.take().expect("a key seed is asked once per key");
        own.deserialize(key.into_deserializer()).map(Key::Own)
    }
}

/// The scenario's own fields, as its derived deserializer names them.
fn own_keys() -> &'static [&'static str] {
    static KEYS: std::sync::LazyLock<&'static [&'static str]> = std::sync::LazyLock::new(|| {
        let mut probe = FieldsProbe(&[]);
        let _ = Scenario::deserialize(&mut probe);
        probe.0
    });
    *KEYS
}

/// The scenario's own fields and the devices' tables: every key a scenario file may have.
fn all_keys() -> &'static [&'static str] {
    static KEYS: std::sync::LazyLock<Vec<&'static str>> = std::sync::LazyLock::new(|| {
        let mut all = own_keys().to_vec();
        all.extend(Specs::KEYS.iter().filter(|k| !k.is_empty()));
        all
    });
    &KEYS
}

/// A deserializer that only learns the field names a struct's deserializer asks for.
struct FieldsProbe(&'static [&'static str]);

impl<'de> Deserializer<'de> for &mut FieldsProbe {
    type Error = serde::de::value::Error;

    fn deserialize_any<V: Visitor<'de>>(self, _v: V) -> Result<V::Value, Self::Error> {
        Err(serde::de::Error::custom("field names only"))
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        _v: V,
    ) -> Result<V::Value, Self::Error> {
        self.0 = fields;
        Err(serde::de::Error::custom("field names only"))
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        option unit unit_struct newtype_struct seq tuple tuple_struct map enum
        identifier ignored_any
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::arena::Arena;

    /// A file without `experiment` is the chain study and writes back without the key; one
    /// that names another keeps it, and a name that is none is refused with the choices.
    #[test]
    fn the_experiment_is_the_chain_study_unless_named() {
        let s = Scenario::default_landmarks();
        assert_eq!(s.experiment, ExperimentKind::Chain);
        assert_eq!(s.controller.report, ExperimentKind::Chain.report_names());
        assert!(!s.to_toml_string().contains("experiment"));
        let none = Scenario::load_or_default(None, &["experiment=none".into()]).unwrap();
        assert_eq!(none.experiment, ExperimentKind::None);
        assert_eq!(none.controller.report.iter().count(), 0);
        let text = none.to_toml_string();
        assert!(text.contains("experiment = \"none\""), "{text}");
        let back = Scenario::from_toml_str(&text, "written", &[]).unwrap();
        assert_eq!(back, none);
        let e = Scenario::load_or_default(None, &["experiment=chains".into()]).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("chains") && msg.contains("`none`"), "{msg}");
    }

    /// A group's robots are numbered from its first number and run its script, or the
    /// scenario's; robots without groups are numbered by their id.
    #[test]
    fn a_robot_s_controller_is_its_group_s() {
        let lua = |script: &str, prefix: &str| LuaSpec {
            script: script.into(),
            work_dir: None,
            id_prefix: prefix.into(),
            params: Default::default(),
            engine: Default::default(),
        };
        let mut s = Scenario::default_landmarks();
        assert_eq!(s.lua_of(3), None);
        s.lua = Some(lua("a.lua", "fb"));
        assert_eq!(s.lua_of(3), Some((s.lua.as_ref().unwrap(), 3)));
        let group = |count, first_number, lua| RobotGroup {
            count,
            first_number,
            position: Draw::Constant { values: [0.0, 0.0] },
            orientation: Draw::Constant { values: 0.0 },
            max_trials: 0,
            lua,
            devices: Default::default(),
        };
        let b = lua("b.lua", "base");
        s.robots.groups = vec![group(2, 0, None), group(3, 10, Some(b.clone()))];
        s.robots.count = 5;
        let a = s.lua.clone().unwrap();
        assert_eq!(s.lua_of(1), Some((&a, 0)));
        assert_eq!(s.lua_of(2), Some((&a, 1)));
        assert_eq!(s.lua_of(3), Some((&b, 10)));
        assert_eq!(s.lua_of(5), Some((&b, 12)));
        assert_eq!(s.lua_controllers(), vec![(1, &a), (3, &b)]);
    }

    fn area(min: [f64; 2], max: [f64; 2]) -> f64 {
        (max[0] - min[0]) * (max[1] - min[1])
    }

    #[test]
    fn scaled_by_one_is_the_original() {
        let s = Scenario::default_landmarks();
        assert_eq!(s.scaled(1.0), s);
    }

    #[test]
    fn scaled_by_two_is_valid_and_places_200_robots() {
        let base = Scenario::default_landmarks();
        let mut s = base.scaled(2.0);
        s.robots.count = 200;
        s.validate().unwrap();
        assert_eq!(s.name, "landmarks, scaled x2");
        let poses = crate::sim::placement::place(&s, &Arena::new(&s), 1).unwrap();
        assert_eq!(poses.len(), 200);
        let (lo, hi) = (s.robots.placement_min, s.robots.placement_max);
        for q in &poses {
            assert!((lo[0]..=hi[0]).contains(&q.x) && (lo[1]..=hi[1]).contains(&q.y));
        }
        // Areas grow by factor^2; what belongs to the robot and the rules does not change.
        let f2 = 4.0;
        assert_eq!(
            area(s.arena.min, s.arena.max),
            f2 * area(base.arena.min, base.arena.max)
        );
        assert_eq!(
            area(s.nest.min, s.nest.max),
            f2 * area(base.nest.min, base.nest.max)
        );
        assert_eq!(
            area(s.robots.placement_min, s.robots.placement_max),
            f2 * area(base.robots.placement_min, base.robots.placement_max)
        );
        for (a, b) in s.arena.boxes.iter().zip(&base.arena.boxes) {
            assert_eq!(
                a.size[0] * a.size[1],
                f2 * b.size[0] * b.size[1],
                "{}",
                a.name
            );
            assert_eq!((a.yaw_deg, a.height), (b.yaw_deg, b.height));
        }
        for (a, b) in s.targets.iter().zip(&base.targets) {
            assert_eq!(a.centre, [2.0 * b.centre[0], 2.0 * b.centre[1]]);
            assert_eq!(a.radius, b.radius);
        }
        assert_eq!(s.nest.opening, [0.0, -2.0]);
        assert_eq!(
            (&s.robots.body_radius, &s.devices),
            (&base.robots.body_radius, &base.devices)
        );
        assert_eq!(
            (s.tick_rate, &s.controller),
            (base.tick_rate, &base.controller)
        );
    }

    /// `--scenario /dev/zero` once read until the kernel killed the process.
    #[test]
    fn an_endless_file_is_refused_at_the_size_limit() {
        let e = Scenario::load(Path::new("/dev/zero"), &[]).unwrap_err();
        let shown = e.to_string();
        assert!(
            shown.starts_with("scenario /dev/zero: ")
                && shown.contains(&format!("limit of {MAX_SCENARIO_BYTES} bytes")),
            "{shown}"
        );
    }

    #[test]
    fn oversized_or_binary_text_is_refused() {
        let long = format!(
            "{DEFAULT_SCENARIO_TOML}\n{}",
            "#".repeat(MAX_SCENARIO_BYTES)
        );
        let e = Scenario::from_toml_str(&long, "big.toml", &[]).unwrap_err();
        assert!(
            e.to_string().contains("big.toml") && e.to_string().contains("limit of"),
            "{e}"
        );
        let dir = std::env::temp_dir().join(format!("chainsim-scenario-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("binary.toml");
        std::fs::write(&path, b"name = \"\xff\"").unwrap();
        let e = Scenario::load(&path, &[]).unwrap_err().to_string();
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(
            e.contains("binary.toml") && e.contains("not UTF-8 text"),
            "{e}"
        );
        let e = Scenario::load(Path::new("/nonexistent/x.toml"), &[])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("/nonexistent/x.toml") && e.contains("cannot read"),
            "{e}"
        );
    }

    /// The world server gets the scenario as TOML: a scaled one must come back bit for bit,
    /// or the distributed and in-process digests of a bench could not agree.
    #[test]
    fn scaled_survives_toml() {
        let mut s = Scenario::default_landmarks().scaled((100.0f64 / 50.0).sqrt());
        s.robots.count = 100;
        let back = Scenario::from_toml_str(&s.to_toml_string(), "test", &[]).unwrap();
        assert_eq!(back, s);
    }

    const LUA: &str = r#"
[lua]
script = "Scripts/controller.lua"
id_prefix = "rescuer"
[lua.params]
gain = 2.5
label = "fast"
steps = 3
on = true
"#;

    #[test]
    fn a_lua_table_loads_with_paths_from_the_file_s_folder_and_params_as_text() {
        assert_eq!(Scenario::default_landmarks().lua, None);
        let dir =
            std::env::temp_dir().join(format!("chainsim-scenario-lua-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("lua.toml");
        std::fs::write(&path, format!("{DEFAULT_SCENARIO_TOML}{LUA}")).unwrap();
        let s = Scenario::load(&path, &["lua.params.extra=word".to_string()]);
        std::fs::remove_dir_all(&dir).unwrap();
        let s = s.unwrap();
        let lua = s.lua.as_ref().unwrap();
        assert_eq!(
            lua.script,
            dir.join("Scripts/controller.lua").display().to_string()
        );
        assert_eq!(
            lua.work_dir.as_deref(),
            Some(dir.display().to_string().as_str())
        );
        let p = lua.param_strings();
        assert_eq!(p["gain"], "2.5");
        assert_eq!(p["label"], "fast");
        assert_eq!(p["steps"], "3");
        assert_eq!(p["on"], "true");
        assert_eq!(p["extra"], "word");
        // The world server gets the scenario as TOML.
        let back = Scenario::from_toml_str(&s.to_toml_string(), "test", &[]).unwrap();
        assert_eq!(back, s);
    }

    /// `[floor] image`: relative to the file's folder, decoded on loading, written back as the
    /// path; a path that is no image is refused naming the field and the image.
    #[test]
    fn an_image_floor_loads_from_the_file_s_folder() {
        let dir =
            std::env::temp_dir().join(format!("chainsim-scenario-floor-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("floors")).unwrap();
        let golden = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../tests/data/argos-golden/generator/floors/pattern_8x8.png");
        std::fs::copy(&golden, dir.join("floors/p.png")).unwrap();
        let path = dir.join("floor.toml");
        let load = |image: &str, keep_rects: bool| {
            let text = DEFAULT_SCENARIO_TOML.replacen(
                "background = 1.0\n",
                &format!("background = 1.0\nimage = {image:?}\n"),
                1,
            );
            assert_ne!(text, DEFAULT_SCENARIO_TOML);
            std::fs::write(&path, text).unwrap();
            let clear = if keep_rects {
                vec![]
            } else {
                vec!["floor.rects=[]".to_string()]
            };
            Scenario::load(&path, &clear)
        };
        let s = load("floors/p.png", false);
        let bad = [
            load("floors/none.png", false),
            load("floors", false),
            load("floor.toml", false),
        ];
        let both = load("floors/p.png", true);
        std::fs::remove_dir_all(&dir).unwrap();
        let s = s.unwrap();
        assert_eq!(
            s.floor.image.as_deref(),
            Some(dir.join("floors/p.png").display().to_string().as_str())
        );
        let image = s.floor.decoded.as_ref().expect("decoded");
        assert_eq!((image.width(), image.height()), (8, 8));
        let back = Scenario::from_toml_str(&s.to_toml_string(), "test", &[]).unwrap();
        assert_eq!(back, s);
        assert!(back.floor.decoded.is_none());
        for (e, want) in bad
            .into_iter()
            .zip(["cannot be opened", "is a folder", "is not an image"])
        {
            let e = e.unwrap_err();
            assert_eq!(e.field, "floor.image");
            assert!(
                e.problem.contains(want) && e.problem.contains("floor image `"),
                "{e}"
            );
        }
        let e = both.unwrap_err();
        assert_eq!(e.field, "floor.rects", "{e}");
        // A scenario without an image writes no `image` key.
        assert!(
            !Scenario::default_landmarks()
                .to_toml_string()
                .contains("image")
        );
    }

    #[test]
    fn a_bad_lua_table_is_refused_naming_the_field() {
        let text = format!("{DEFAULT_SCENARIO_TOML}{LUA}");
        for (set, field) in [
            ("lua.script=\"\"", "lua.script"),
            ("lua.id_prefix=\"two words\"", "lua.id_prefix"),
            ("lua.work_dir=\"\"", "lua.work_dir"),
            ("lua.params.gain=[1, 2]", "lua.params.gain"),
        ] {
            let e = Scenario::from_toml_str(&text, "lua.toml", &[set.to_string()]).unwrap_err();
            assert_eq!(e.field, field, "{e}");
        }
        let typo = text.replace("[lua]\n", "[lua]\nscrpit = 1\n");
        let e = Scenario::from_toml_str(&typo, "lua.toml", &[]).unwrap_err();
        assert!(e.to_string().contains("scrpit"), "{e}");
        let no_prefix = text.replace("id_prefix = \"rescuer\"\n", "");
        let e = Scenario::from_toml_str(&no_prefix, "lua.toml", &[]).unwrap_err();
        assert!(e.to_string().contains("id_prefix"), "{e}");
    }

    /// `lua.engine` may be set though a file leaves it out (Lua 5.3), is written only when it
    /// is LuaJIT, and takes only the engines' names.
    #[test]
    fn the_lua_engine_is_set_by_override_and_written_only_when_not_lua53() {
        let text = format!("{DEFAULT_SCENARIO_TOML}{LUA}");
        let s = Scenario::from_toml_str(&text, "lua.toml", &[]).unwrap();
        assert_eq!(s.lua.as_ref().unwrap().engine, LuaEngine::Lua53);
        assert!(!s.to_toml_string().contains("engine"));
        let set = ["lua.engine=luajit".to_string()];
        let jit = Scenario::from_toml_str(&text, "lua.toml", &set).unwrap();
        assert_eq!(jit.lua.as_ref().unwrap().engine, LuaEngine::Luajit);
        let back = Scenario::from_toml_str(&jit.to_toml_string(), "test", &[]).unwrap();
        assert_eq!(back, jit);
        let bad = ["lua.engine=lua54".to_string()];
        let e = Scenario::from_toml_str(&text, "lua.toml", &bad).unwrap_err();
        assert!(e.to_string().contains("lua54"), "{e}");
        let none = Scenario::from_toml_str(DEFAULT_SCENARIO_TOML, "default", &set).unwrap_err();
        assert!(none.to_string().contains("lua.engine"), "{none}");
    }
}
