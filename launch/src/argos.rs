//! `launch import-argos` and `launch run --argos`: an ARGoS experiment file (`.argos`) as a
//! scenario (docs/argos.md).
//!
//! Read from the file: the arena's size and centre, its floor (painted by loop functions, or
//! an image, relative to the file's folder, decoded here), its entities in file order, each by
//! its element's function (`<box>` in both ARGoS 3's `<body>` syntax and its beta's attributes, `<foot-bot>` placed
//! by hand, `<light>`, `<distribute>` of foot-bots or boxes with ARGoS's uniform, gaussian, constant and
//! grid methods, `max_trials`, the id prefix and `base_num`), every `<lua_controller>` (its
//! devices and its `<params>`: `script`, relative to the file's folder, and the others as
//! `robot.params`), so that robots of different groups run different scripts,
//! `ticks_per_second`, `random_seed` and `length`, and the `<dynamics2d>` physics engine,
//! whose foot-bot motion the robots then move by (`motion.model = "dynamics2d"`, with its
//! `iterations`).
//!
//! The experiment is `--experiment`'s, else the chain study's for a file whose loop functions
//! are the study's (label `landmarks`), else none. C++ loop functions cannot run: a file that
//! names others is warned of. With the chain study, what its loop functions did (floor
//! colours, targets, nest) comes from a base scenario, the study's by default; otherwise the
//! file alone makes the arena, and the base scenario gives only what the file does not say
//! (robot bodies, sensor geometry). The devices are the ones the robots' Lua controllers
//! declare in their `<sensors>` and `<actuators>` (with the base scenario's tables), as an
//! ARGoS robot has only the devices its controller declares; the list of devices and their
//! ARGoS names are the devices' own (`world::devices::ARGOS`). Whatever the file holds that is
//! not read, element or attribute, is listed in a warning with its line and the reason;
//! nothing is dropped silently, and every refusal names the file, the line and the element.
//! The seed and length are not scenario keys: `launch run` takes them from the file unless
//! `--seed` and `--max-ticks` say otherwise, and the written file says them in its header
//! comment.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Args;
use protocol::colour::Rgb;
use robot_agent::lua::LuaError;
use roxmltree::{Document, Node, NodeId};
use world::Scenario;
use world::devices::{ARGOS, ArgosDevice, Specs};
use world::experiment::ExperimentKind;
use world::sim::limits::MAX_MOTION_ITERATIONS;
use world::sim::motion::MotionModel;
use world::sim::motion::dynamics2d::DEFAULT_ITERATIONS;
use world::sim::scenario::{BoxSpec, CylinderSpec, Draw, LightSpec, LuaSpec, RobotGroup};

/// The largest experiment file read; ARGoS files are a few kilobytes.
pub const MAX_ARGOS_FILE_BYTES: u64 = 4 << 20;
/// The deepest nesting of elements read; ARGoS files nest about 6 deep. Deeper ones are
/// refused before they are parsed: the reader walks the tree by recursion.
pub const MAX_ARGOS_DEPTH: usize = 64;
/// The most attributes one element may have; ARGoS's have a handful. More are refused before
/// the file is parsed: the XML parser's check for a repeated attribute takes time quadratic
/// in their number.
pub const MAX_ARGOS_ATTRIBUTES: usize = 256;

#[derive(Args, Debug)]
pub struct ImportArgs {
    /// The ARGoS experiment file.
    pub file: PathBuf,
    /// Where to write the scenario (TOML).
    #[arg(long)]
    pub out: PathBuf,
    /// The scenario that supplies what the file leaves to C++ loop functions (floor, targets,
    /// nest) or does not say (sensors, controller parameters). Default: the study's arena.
    #[arg(long)]
    pub base: Option<PathBuf>,
    /// The Lua script, when the file's `<params>` names none (the study loaded its script in
    /// ARGoS's Lua editor), or to replace the one it names. Relative to the current folder.
    #[arg(long)]
    pub script: Option<PathBuf>,
    /// The experiment, which ARGoS's C++ loop functions measured: `chain` (the study's, with
    /// the base scenario's floor, targets and nest) or `none`. Default: `chain` for the study's
    /// loop functions (label `landmarks`), else `none`.
    #[arg(long, value_parser = experiment_name)]
    pub experiment: Option<ExperimentKind>,
}

/// `--experiment NAME`: an experiment's scenario name.
pub fn experiment_name(text: &str) -> Result<ExperimentKind, String> {
    toml::Value::String(text.to_string())
        .try_into::<ExperimentKind>()
        .map_err(|_| format!("{text:?} is not an experiment (chain, none, lua)"))
}

/// The device of a controller's `<sensors>` (`sensor`) or `<actuators>` element `tag`.
fn device(tag: &str, sensor: bool) -> Option<&'static ArgosDevice> {
    ARGOS.iter().find(|d| {
        let name = if sensor {
            d.names.argos_sensor
        } else {
            d.names.argos_actuator
        };
        name == Some(tag)
    })
}

/// Why a top-level section is not read.
fn reason(tag: &str) -> &'static str {
    match tag {
        "media" => {
            "the world's range-and-bearing medium applies, and the LEDs and lights of the cameras' medium are the [leds] and [camera] tables (the camera's LED medium's grid_size is [camera] grid_size)"
        }
        "visualization" => "drawing only",
        _ => "not supported",
    }
}

/// What the import made, and what it could not carry.
#[derive(Debug)]
pub struct Import {
    pub scenario: Scenario,
    pub warnings: Vec<String>,
    pub random_seed: Option<u64>,
    /// `<experiment length>`, seconds; 0 means no limit.
    pub length_s: f64,
}

impl Import {
    /// `<experiment length>` in ticks, as ARGoS counts them (length times ticks per second,
    /// truncated); `None` for no limit.
    pub fn max_ticks(&self) -> Option<u64> {
        // ARGoS truncates: `static_cast<UInt32>(length * ticks_per_second)`.
        let ticks = (self.length_s * self.scenario.tick_rate).trunc();
        (ticks >= 1.0).then_some(ticks as u64)
    }
}

struct Reader<'a, 'input> {
    doc: &'a Document<'input>,
    origin: &'a str,
    consumed: HashSet<NodeId>,
    read: HashMap<NodeId, HashSet<String>>,
    warnings: Vec<String>,
}

impl<'a, 'input> Reader<'a, 'input> {
    fn line(&self, n: Node) -> u32 {
        self.doc.text_pos_at(n.range().start).row
    }

    fn place(&self, n: Node) -> String {
        format!(
            "{}:{}: <{}>",
            self.origin,
            self.line(n),
            n.tag_name().name()
        )
    }

    fn warn(&mut self, n: Node, what: impl std::fmt::Display) {
        self.warnings.push(format!("{} {what}", self.place(n)));
    }

    fn take(&mut self, n: Node) {
        self.consumed.insert(n.id());
    }

    fn attr(&mut self, n: Node<'a, 'input>, name: &str) -> Option<&'a str> {
        self.read
            .entry(n.id())
            .or_default()
            .insert(name.to_string());
        n.attribute(name)
    }

    fn error(&self, n: Node, attr: &str, problem: impl std::fmt::Display) -> String {
        format!("{} attribute `{attr}`: {problem}", self.place(n))
    }

    fn required(&mut self, n: Node<'a, 'input>, name: &str) -> Result<&'a str, String> {
        self.attr(n, name)
            .ok_or_else(|| self.error(n, name, "missing"))
    }

    fn number(&mut self, n: Node<'a, 'input>, name: &str, text: &str) -> Result<f64, String> {
        text.trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| self.error(n, name, format!("{text:?} is not a finite number")))
    }

    fn vector(&mut self, n: Node<'a, 'input>, name: &str, text: &str) -> Result<[f64; 3], String> {
        let parts: Vec<&str> = text.split(',').collect();
        if parts.len() != 3 {
            return Err(self.error(n, name, format!("{text:?} is not three numbers x,y,z")));
        }
        let mut v = [0.0; 3];
        for (slot, p) in v.iter_mut().zip(parts) {
            *slot = self.number(n, name, p)?;
        }
        Ok(v)
    }

    fn opt_vector(&mut self, n: Node<'a, 'input>, name: &str) -> Result<Option<[f64; 3]>, String> {
        match self.attr(n, name) {
            Some(t) => self.vector(n, name, t).map(Some),
            None => Ok(None),
        }
    }

    fn child(&mut self, n: Node<'a, 'input>, tag: &str) -> Option<Node<'a, 'input>> {
        let c = n
            .children()
            .find(|c| c.is_element() && c.tag_name().name() == tag)?;
        self.take(c);
        Some(c)
    }

    /// Marks `n`, everything under it and all their attributes read: an element whose
    /// warning already says why none of it is imported.
    fn read_all(&mut self, n: Node<'a, 'input>) {
        for d in n.descendants().filter(|d| d.is_element()) {
            self.take(d);
            for a in d.attributes() {
                self.attr(d, a.name());
            }
        }
    }

    /// The unread elements (topmost only) and the unread attributes of read ones.
    fn leftovers(&mut self, n: Node<'a, 'input>, top: bool) {
        if !n.is_element() {
            return;
        }
        if !self.consumed.contains(&n.id()) {
            let why = if top {
                reason(n.tag_name().name())
            } else {
                "not supported"
            };
            self.warn(n, format!("not imported: {why}"));
            return;
        }
        let read = self.read.get(&n.id()).cloned().unwrap_or_default();
        let unread: Vec<String> = n
            .attributes()
            .filter(|a| !read.contains(a.name()))
            .map(|a| format!("{}=\"{}\"", a.name(), a.value()))
            .collect();
        if !unread.is_empty() {
            self.warn(n, format!("attributes not imported: {}", unread.join(" ")));
        }
        let is_root = n.parent().is_some_and(|p| p.is_root());
        for c in n.children() {
            self.leftovers(c, is_root);
        }
    }
}

/// `<physics_engines>`: how the robots move. `<dynamics2d id iterations>` is ARGoS's
/// dynamics2d foot-bot, `iterations` engine steps per tick (ARGoS's 10 when absent); its other
/// attributes and children (`elevation`, `<friction>`, `<boundaries>`, ...) are named in the
/// warnings as not imported. A file without a `<dynamics2d>` engine (none, or only others)
/// moves its robots kinematically, with a warning saying so; of several `<dynamics2d>`
/// engines (ARGoS splits the arena between them) the first moves every robot, and a warning
/// names the others.
fn physics_engines<'a, 'input>(
    r: &mut Reader<'a, 'input>,
    root: Node<'a, 'input>,
) -> Result<MotionModel, String> {
    let Some(engines) = r.child(root, "physics_engines") else {
        r.warnings.push(format!(
            "{}: no <physics_engines>: the robots move kinematically (motion.model = \"kinematic\")",
            r.origin
        ));
        return Ok(MotionModel::Kinematic);
    };
    let mut model = None;
    for e in engines.children().filter(|c| c.is_element()) {
        let tag = e.tag_name().name();
        if tag != "dynamics2d" {
            r.read_all(e);
            r.warn(
                e,
                "not imported: only ARGoS's dynamics2d engine is modelled (motion.model = \"dynamics2d\")",
            );
            continue;
        }
        if model.is_some() {
            r.read_all(e);
            r.warn(
                e,
                "not imported: the first <dynamics2d> engine moves every robot (the arena is not split between engines)",
            );
            continue;
        }
        r.take(e);
        r.attr(e, "id");
        let iterations = match r.attr(e, "iterations") {
            None => DEFAULT_ITERATIONS,
            Some(t) => t
                .trim()
                .parse::<u32>()
                .ok()
                .filter(|n| (1..=MAX_MOTION_ITERATIONS).contains(n))
                .ok_or_else(|| {
                    r.error(
                        e,
                        "iterations",
                        format!(
                            "{t:?} is not a count of engine steps per tick from 1 to {MAX_MOTION_ITERATIONS}"
                        ),
                    )
                })?,
        };
        model = Some(MotionModel::Dynamics2d { iterations });
    }
    Ok(model.unwrap_or_else(|| {
        r.warnings.push(format!(
            "{}: no <dynamics2d> engine: the robots move kinematically (motion.model = \"kinematic\")",
            r.place(engines)
        ));
        MotionModel::Kinematic
    }))
}

/// A Lua controller declared in `<controllers>`: its id, `<params>` attributes, the
/// devices it declares and their noise attributes.
struct LuaController {
    id: String,
    params: BTreeMap<String, String>,
    devices: Vec<&'static ArgosDevice>,
    noise: Vec<NoiseAttribute>,
}

/// A noise attribute of a device's element (`noise_level="0.05"`), and where it was written.
struct NoiseAttribute {
    place: String,
    device: &'static ArgosDevice,
    name: &'static str,
    text: String,
}

fn controllers<'a, 'input>(
    r: &mut Reader<'a, 'input>,
    root: Node<'a, 'input>,
) -> Result<Vec<LuaController>, String> {
    let mut found = Vec::new();
    let Some(cs) = r.child(root, "controllers") else {
        return Ok(found);
    };
    for c in cs.children().filter(|c| c.is_element()) {
        let id = r.attr(c, "id").unwrap_or("").to_string();
        if c.tag_name().name() != "lua_controller" {
            // Left unconsumed: the leftovers list names it.
            continue;
        }
        r.take(c);
        let mut devices = Vec::new();
        let mut noise = Vec::new();
        for (section, sensor, kind) in [
            ("actuators", false, "actuator"),
            ("sensors", true, "sensor"),
        ] {
            let Some(s) = r.child(c, section) else {
                continue;
            };
            for d in s.children().filter(|d| d.is_element()) {
                let name = d.tag_name().name();
                if let Some(dev) = device(name, sensor) {
                    r.take(d);
                    for a in dev.ignored {
                        r.attr(d, a);
                    }
                    for a in dev.noise {
                        if let Some(text) = r.attr(d, a) {
                            noise.push(NoiseAttribute {
                                place: r.place(d),
                                device: dev,
                                name: a,
                                text: text.to_string(),
                            });
                        }
                    }
                    if let Some(why) = dev.refuses(r.attr(d, "implementation")) {
                        return Err(r.error(d, "implementation", why));
                    }
                    devices.push(dev);
                } else {
                    r.take(d);
                    for a in d.attributes() {
                        r.attr(d, a.name());
                    }
                    r.warn(
                        d,
                        format!(
                            "{kind} not simulated: the script's robot.{} will be absent",
                            name.trim_start_matches("footbot_")
                        ),
                    );
                }
            }
        }
        let mut params = BTreeMap::new();
        if let Some(p) = r.child(c, "params") {
            for a in p.attributes() {
                r.attr(p, a.name());
                params.insert(a.name().to_string(), a.value().to_string());
            }
        }
        found.push(LuaController {
            id,
            params,
            devices,
            noise,
        });
    }
    Ok(found)
}

/// A placed entity's `position` and `orientation`, and the node that holds them: ARGoS 3's
/// `<body>` child, or its beta's attributes of the entity's own element.
struct Placed<'a, 'input> {
    node: Node<'a, 'input>,
    position: Option<[f64; 3]>,
    orientation: Option<[f64; 3]>,
}

fn body<'a, 'input>(
    r: &mut Reader<'a, 'input>,
    e: Node<'a, 'input>,
) -> Result<Placed<'a, 'input>, String> {
    let node = r.child(e, "body").unwrap_or(e);
    let position = r.opt_vector(node, "position")?;
    let orientation = r.opt_vector(node, "orientation")?;
    Ok(Placed {
        node,
        position,
        orientation,
    })
}

/// Warns of what a box or robot standing on the floor cannot have: a height above it, a
/// rotation about another axis than z.
fn upright(r: &mut Reader, node: Node, position: [f64; 3], orientation: [f64; 3]) {
    if orientation[1] != 0.0 || orientation[2] != 0.0 {
        r.warn(
            node,
            format!("orientation {orientation:?}: only the rotation about z is imported (the entity stands upright)"),
        );
    }
    if position[2] != 0.0 {
        r.warn(
            node,
            format!(
                "position z = {}: imported standing on the floor",
                position[2]
            ),
        );
    }
}

/// A `<box>`'s id and size, and its mass when it is movable and pushed ([`movable`]).
fn box_shape<'a, 'input>(
    r: &mut Reader<'a, 'input>,
    b: Node<'a, 'input>,
    pushes: bool,
) -> Result<(String, [f64; 3], Option<f64>), String> {
    let name = r.required(b, "id")?.to_string();
    let size_text = r.required(b, "size")?;
    let size = r.vector(b, "size", size_text)?;
    let mass = movable(r, b, "box", pushes)?;
    Ok((name, size, mass))
}

/// A `<box>`'s or `<cylinder>`'s `movable` and `mass`: the mass of a movable body (ARGoS's
/// default, [`world::sim::scenario::DEFAULT_MASS`], without one), `None` for a static one. Under
/// the kinematic model, which cannot push a body, a movable one is imported static with a
/// warning (`pushes` is false). ARGoS reads a static body's mass not at all.
fn movable<'a, 'input>(
    r: &mut Reader<'a, 'input>,
    n: Node<'a, 'input>,
    what: &str,
    pushes: bool,
) -> Result<Option<f64>, String> {
    let flag = match r.attr(n, "movable").map(str::trim) {
        None | Some("false") => false,
        Some("true") => true,
        Some(other) => {
            return Err(r.error(n, "movable", format!("{other:?} is neither true nor false")));
        }
    };
    let mass = r.attr(n, "mass");
    if !flag {
        return Ok(None);
    }
    let mass = match mass {
        None => world::sim::scenario::DEFAULT_MASS,
        Some(text) => {
            let m = r.number(n, "mass", text)?;
            if !(m.is_finite() && m > 0.0) {
                return Err(r.error(n, "mass", format!("{text:?} must be a positive mass (kg)")));
            }
            m
        }
    };
    if !pushes {
        r.warn(
            n,
            format!(
                "movable=\"true\": imported as a static {what} (the kinematic model cannot push \
                 it; a <dynamics2d> engine would)"
            ),
        );
        return Ok(None);
    }
    Ok(Some(mass))
}

/// What the arena's entities make: boxes, the robots' groups (with the controller each
/// names), boxes still to be drawn, the floor.
#[derive(Default)]
struct Entities<'a, 'input> {
    boxes: Vec<BoxSpec>,
    /// Box ids and the line that gave each: ids are unique.
    box_lines: HashMap<String, u32>,
    /// `<distribute>`s of boxes, drawn once the file is read.
    box_draws: Vec<BoxDraw>,
    cylinders: Vec<CylinderSpec>,
    /// Cylinder ids and the line that gave each: ids are unique.
    cylinder_lines: HashMap<String, u32>,
    robots: Vec<Robots<'a, 'input>>,
    floor: Option<Floor>,
    /// The file's motion pushes movable bodies (dynamics2d).
    pushes: bool,
}

/// A `<distribute>` of boxes: `count` boxes of `size`, named `prefix` and a number from
/// `first`, drawn by `position` and `heading`.
struct BoxDraw {
    prefix: String,
    /// A movable box's mass.
    mass: Option<f64>,
    first: u64,
    size: [f64; 3],
    count: u32,
    position: Draw<[f64; 2]>,
    heading: Draw<f64>,
}

/// What `<floor>` says.
enum Floor {
    /// Painted by C++ loop functions.
    LoopFunctions,
    /// `source="image"`: the `path` as written, and where it was written, for messages.
    Image { path: String, at: String },
}

/// One group of foot-bots: a `<distribute>`'s or a placed `<foot-bot>`.
struct Robots<'a, 'input> {
    group: RobotGroup,
    /// The `<foot-bot>` element, whose attributes (`rab_range`) are read once the devices are
    /// known.
    bot: Node<'a, 'input>,
    prefix: String,
    controller: Option<String>,
    /// Where the group was declared, for messages.
    place: String,
    /// The draws were ARGoS's uniform in a rectangle and a full turn: the study's placement.
    study_like: Option<([f64; 2], [f64; 2])>,
}

/// `<box>`: a static box on the floor.
fn box_entity<'a, 'input>(
    r: &mut Reader<'a, 'input>,
    b: Node<'a, 'input>,
    out: &mut Entities<'a, 'input>,
) -> Result<(), String> {
    let (name, size, mass) = box_shape(r, b, out.pushes)?;
    if let Some(first) = out.box_lines.insert(name.clone(), r.line(b)) {
        return Err(r.error(
            b,
            "id",
            format!("{name:?} is also the id of the box at line {first} (ids are unique)"),
        ));
    }
    let Placed {
        node,
        position,
        orientation,
    } = body(r, b)?;
    let position = position.ok_or_else(|| r.error(node, "position", "missing"))?;
    let orientation = orientation.unwrap_or([0.0; 3]);
    upright(r, node, position, orientation);
    out.boxes.push(BoxSpec {
        name,
        centre: [position[0], position[1]],
        size: [size[0], size[1]],
        yaw_deg: orientation[0],
        height: size[2],
        movable: mass.is_some(),
        mass,
    });
    Ok(())
}

/// `<cylinder id radius height movable mass>` with `<body position orientation>` (or the
/// beta's attributes): a cylinder standing on the floor, static, or movable with its mass
/// under dynamics2d ([`movable`]).
fn cylinder_entity<'a, 'input>(
    r: &mut Reader<'a, 'input>,
    c: Node<'a, 'input>,
    out: &mut Entities<'a, 'input>,
) -> Result<(), String> {
    let id = r.required(c, "id")?.to_string();
    if let Some(first) = out.cylinder_lines.get(&id) {
        return Err(r.error(
            c,
            "id",
            format!("{id:?} is also the id of the cylinder at line {first} (ids are unique)"),
        ));
    }
    out.cylinder_lines.insert(id.clone(), r.line(c));
    let positive = |r: &mut Reader<'a, 'input>, name: &str| -> Result<f64, String> {
        let text = r.required(c, name)?;
        let v = r.number(c, name, text)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(r.error(c, name, format!("{text:?} must be positive")))
        }
    };
    let radius = positive(r, "radius")?;
    let height = positive(r, "height")?;
    let mass = movable(r, c, "cylinder", out.pushes)?;
    let Placed {
        node,
        position,
        orientation,
    } = body(r, c)?;
    let position = position.ok_or_else(|| r.error(node, "position", "missing"))?;
    let orientation = orientation.unwrap_or([0.0; 3]);
    upright(r, node, position, orientation);
    out.cylinders.push(CylinderSpec {
        id,
        centre: [position[0], position[1]],
        radius,
        height,
        movable: mass.is_some(),
        mass,
    });
    Ok(())
}

/// `<floor>`: what ARGoS's loop functions paint, or an image (decoded once the file's folder
/// is known).
fn floor_entity<'a, 'input>(
    r: &mut Reader<'a, 'input>,
    f: Node<'a, 'input>,
    out: &mut Entities<'a, 'input>,
) -> Result<(), String> {
    r.attr(f, "id");
    match r.attr(f, "source") {
        Some("loop_functions") => {
            r.attr(f, "pixels_per_meter");
            out.floor = Some(Floor::LoopFunctions);
            Ok(())
        }
        Some("image") => {
            let path = r.required(f, "path")?;
            if path.trim().is_empty() {
                return Err(r.error(f, "path", "empty: name an image file"));
            }
            out.floor = Some(Floor::Image {
                path: path.to_string(),
                at: format!("{} attribute `path`", r.place(f)),
            });
            Ok(())
        }
        other => Err(r.error(
            f,
            "source",
            format!("{other:?} is not a floor source ARGoS knows (loop_functions, image)"),
        )),
    }
}

/// The robot's `robot.id` as ARGoS names it: the prefix and the number it ends in.
fn split_id(id: &str) -> (String, Option<u32>) {
    let digits = id.len() - id.trim_end_matches(|c: char| c.is_ascii_digit()).len();
    let (prefix, number) = id.split_at(id.len() - digits);
    match number.parse::<u32>() {
        Ok(n) if !prefix.is_empty() => (prefix.to_string(), Some(n)),
        _ => (id.to_string(), None),
    }
}

/// A `<foot-bot>`'s controller (`<controller config>`, or its beta's `controller`
/// attribute).
fn robot_body<'a, 'input>(r: &mut Reader<'a, 'input>, bot: Node<'a, 'input>) -> Option<String> {
    match r.child(bot, "controller") {
        Some(c) => r.attr(c, "config").map(str::to_string),
        None => r.attr(bot, "controller").map(str::to_string),
    }
}

/// What the foot-bots' attributes say of the declared devices (`rab_range`, `rab_data_size`,
/// `omnidirectional_camera_aperture`), once the controllers have declared them: the same for
/// every group, it is the tables' (as one robot's attributes always were); where groups differ,
/// each group's differences are its own (`RobotGroup::devices`), as each ARGoS foot-bot has
/// its own. An attribute that is not a number, or a value a device refuses, is an error naming
/// the element.
fn own_attributes<'a, 'input>(
    r: &mut Reader<'a, 'input>,
    devices: &mut Specs,
    robots: &mut [Robots<'a, 'input>],
) -> Result<(), String> {
    let mut mine = Vec::with_capacity(robots.len());
    for b in robots.iter() {
        let bot = b.bot;
        let mut specs = devices.clone();
        // An attribute that is no number is said by the reader, with its place; a value the
        // device refuses is said by the device, and given the element's place here.
        let mut problem = None;
        let read = specs.import_entity(&mut |name| {
            let Some(text) = r.attr(bot, name) else {
                return Ok(None);
            };
            match r.number(bot, name, text) {
                Ok(v) => Ok(Some(v)),
                Err(e) => {
                    problem = Some(e);
                    Err(String::new())
                }
            }
        });
        if let Err(e) = read {
            return Err(problem.unwrap_or_else(|| format!("{} {e}", r.place(bot))));
        }
        mine.push(specs);
    }
    let Some(first) = mine.first() else {
        return Ok(());
    };
    if mine.iter().all(|m| m == first) {
        *devices = first.clone();
        return Ok(());
    }
    for (b, specs) in robots.iter_mut().zip(&mine) {
        b.group.devices = devices
            .own_in(specs)
            .map_err(|e| format!("{}: {e}", r.place(b.bot)))?;
    }
    Ok(())
}

/// The `grid_size` of the LED medium `medium` (`<media><led id grid_size>`), which the
/// camera's blobs are ordered and bounded by: `None` for ARGoS's default grid.
fn led_grid<'a, 'input>(
    r: &mut Reader<'a, 'input>,
    root: Node<'a, 'input>,
    medium: &str,
) -> Result<Option<[u32; 3]>, String> {
    let led = root
        .children()
        .filter(|m| m.is_element() && m.tag_name().name() == "media")
        .flat_map(|m| m.children())
        .find(|l| {
            l.is_element() && l.tag_name().name() == "led" && l.attribute("id") == Some(medium)
        });
    let Some(led) = led else {
        return Ok(None);
    };
    let Some(text) = r.attr(led, "grid_size") else {
        return Ok(None);
    };
    world::devices::camera::parse_grid_size(text)
        .map(Some)
        .map_err(|e| r.error(led, "grid_size", e))
}

/// `<foot-bot>` placed by hand: a group of one at its `<body>`'s pose, refused by placement
/// if it overlaps something, as ARGoS refuses it.
fn foot_bot_entity<'a, 'input>(
    r: &mut Reader<'a, 'input>,
    bot: Node<'a, 'input>,
    out: &mut Entities<'a, 'input>,
) -> Result<(), String> {
    let id = r.required(bot, "id")?.to_string();
    let Placed {
        node,
        position,
        orientation,
    } = body(r, bot)?;
    let position = position.ok_or_else(|| r.error(node, "position", "missing"))?;
    let orientation = orientation.unwrap_or([0.0; 3]);
    upright(r, node, position, orientation);
    let controller = robot_body(r, bot);
    let (prefix, number) = split_id(&id);
    if number.is_none() {
        r.warn(
            bot,
            format!(
                "id {id:?} does not end in a number: robot.id is {id:?} and the robot's number here"
            ),
        );
    }
    out.robots.push(Robots {
        group: RobotGroup {
            count: 1,
            first_number: number.unwrap_or(0),
            position: Draw::Constant {
                values: [position[0], position[1]],
            },
            orientation: Draw::Constant {
                values: orientation[0],
            },
            max_trials: 0,
            lua: None,
            devices: Default::default(),
        },
        bot,
        prefix,
        controller,
        place: r.place(bot),
        study_like: None,
    });
    Ok(())
}

/// `<position>` or `<orientation>` of a `<distribute>`: ARGoS's method and its vectors, each
/// of three numbers, of which the first `axes` are kept.
fn draw<'a, 'input>(
    r: &mut Reader<'a, 'input>,
    n: Node<'a, 'input>,
) -> Result<Draw<[f64; 3]>, String> {
    let method = r.required(n, "method")?;
    let v = |r: &mut Reader<'a, 'input>, name: &str| -> Result<[f64; 3], String> {
        let t = r.required(n, name)?;
        r.vector(n, name, t)
    };
    Ok(match method {
        "uniform" => {
            let (min, max) = (v(r, "min")?, v(r, "max")?);
            if min.iter().zip(&max).any(|(lo, hi)| lo > hi) {
                return Err(r.error(
                    n,
                    "min",
                    format!("{min:?} is not at most max {max:?} on every axis"),
                ));
            }
            Draw::Uniform { min, max }
        }
        "gaussian" => Draw::Gaussian {
            mean: v(r, "mean")?,
            std_dev: v(r, "std_dev")?,
        },
        "constant" => Draw::Constant {
            values: v(r, "values")?,
        },
        "grid" => {
            let center = v(r, "center")?;
            let distances = v(r, "distances")?;
            let text = r.required(n, "layout")?;
            let parts: Vec<Option<u32>> = text.split(',').map(|p| p.trim().parse().ok()).collect();
            let layout = match parts[..] {
                [Some(a), Some(b), Some(c)] if a > 0 && b > 0 && c > 0 => [a, b, c],
                _ => {
                    return Err(r.error(
                        n,
                        "layout",
                        format!("{text:?} is not three counts of 1 or more"),
                    ));
                }
            };
            Draw::Grid {
                center,
                distances,
                layout,
            }
        }
        other => {
            return Err(r.error(
                n,
                "method",
                format!(
                    "{other:?} is not one of ARGoS's methods (uniform, gaussian, constant, grid)"
                ),
            ));
        }
    })
}

/// A draw with each of its vectors turned by `f` (cut to the axes kept).
fn axes<T>(d: &Draw<[f64; 3]>, f: impl Fn([f64; 3]) -> T) -> Draw<T> {
    match d {
        Draw::Uniform { min, max } => Draw::Uniform {
            min: f(*min),
            max: f(*max),
        },
        Draw::Gaussian { mean, std_dev } => Draw::Gaussian {
            mean: f(*mean),
            std_dev: f(*std_dev),
        },
        Draw::Constant { values } => Draw::Constant { values: f(*values) },
        Draw::Grid {
            center,
            distances,
            layout,
        } => Draw::Grid {
            center: f(*center),
            distances: f(*distances),
            layout: *layout,
        },
    }
}

/// `<distribute>` of foot-bots or boxes: `quantity` entities drawn by its `<position>` and
/// `<orientation>`, at most `max_trials` retries each, named by the entity's id and
/// `base_num` as ARGoS names them (`base0`, `base1`, ...).
fn distribute_entity<'a, 'input>(
    r: &mut Reader<'a, 'input>,
    d: Node<'a, 'input>,
    out: &mut Entities<'a, 'input>,
) -> Result<(), String> {
    let pos = r
        .child(d, "position")
        .ok_or_else(|| format!("{}: no <position>", r.place(d)))?;
    let position = draw(r, pos)?;
    let o = r
        .child(d, "orientation")
        .ok_or_else(|| format!("{}: no <orientation>", r.place(d)))?;
    let orientation = draw(r, o)?;
    let entity = r
        .child(d, "entity")
        .ok_or_else(|| format!("{}: no <entity>", r.place(d)))?;
    let quantity = r.required(entity, "quantity")?;
    let count = quantity
        .trim()
        .parse::<u32>()
        .map_err(|_| r.error(entity, "quantity", format!("{quantity:?} is not a count")))?;
    let trials = r.required(entity, "max_trials")?;
    let max_trials = trials
        .trim()
        .parse::<u32>()
        .map_err(|_| r.error(entity, "max_trials", format!("{trials:?} is not a count")))?;
    let base = match r.attr(entity, "base_num") {
        Some(t) => t
            .trim()
            .parse::<u32>()
            .map_err(|_| r.error(entity, "base_num", format!("{t:?} is not a number")))?,
        None => 0,
    };
    let Some(e) = entity.children().find(|c| c.is_element()) else {
        return Err(format!("{}: no entity to distribute", r.place(entity)));
    };
    for (at, v) in [(pos, &position), (o, &orientation)] {
        if let Draw::Grid { layout, .. } = v
            && layout.iter().map(|&l| u64::from(l)).product::<u64>() < u64::from(count)
        {
            return Err(r.error(
                at,
                "layout",
                format!("{layout:?} has fewer points than the {count} entities to place"),
            ));
        }
    }
    let position2 = axes(&position, |v| [v[0], v[1]]);
    let heading = axes(&orientation, |v| v[0]);
    match e.tag_name().name() {
        "foot-bot" => {
            r.take(e);
            let prefix = r.required(e, "id")?.to_string();
            let controller = robot_body(r, e);
            let full_turn = heading
                == Draw::Uniform {
                    min: 0.0,
                    max: 360.0,
                };
            let study_like = match &position2 {
                Draw::Uniform { min, max } if full_turn && min[0] < max[0] && min[1] < max[1] => {
                    Some((*min, *max))
                }
                _ => None,
            };
            out.robots.push(Robots {
                group: RobotGroup {
                    count,
                    first_number: base,
                    position: position2,
                    orientation: heading,
                    max_trials,
                    lua: None,
                    devices: Default::default(),
                },
                bot: e,
                prefix,
                controller,
                place: r.place(d),
                study_like,
            });
        }
        "box" => {
            r.take(e);
            let (prefix, size, mass) = box_shape(r, e, out.pushes)?;
            for i in 0..count {
                let name = format!("{prefix}{}", u64::from(base) + u64::from(i));
                if let Some(first) = out.box_lines.insert(name.clone(), r.line(e)) {
                    return Err(r.error(
                        e,
                        "id",
                        format!(
                            "{name:?}, drawn here, is also the id of the box at line {first} (ids are unique)"
                        ),
                    ));
                }
            }
            out.box_draws.push(BoxDraw {
                prefix,
                mass,
                first: u64::from(base),
                size,
                count,
                position: position2,
                heading,
            });
        }
        // Left unconsumed: named among the leftovers.
        _ => {}
    }
    Ok(())
}

/// The arena's entities, in file order, each by its element's function; an element none
/// reads is left for the leftovers warning.
fn entities<'a, 'input>(
    r: &mut Reader<'a, 'input>,
    arena: Node<'a, 'input>,
    pushes: bool,
) -> Result<Entities<'a, 'input>, String> {
    let mut out = Entities {
        pushes,
        ..Entities::default()
    };
    for e in arena.children().filter(|e| e.is_element()) {
        match e.tag_name().name() {
            "box" => box_entity(r, e, &mut out)?,
            "cylinder" => cylinder_entity(r, e, &mut out)?,
            "floor" => floor_entity(r, e, &mut out)?,
            "foot-bot" => foot_bot_entity(r, e, &mut out)?,
            "distribute" => distribute_entity(r, e, &mut out)?,
            _ => continue,
        }
        r.take(e);
    }
    Ok(out)
}

/// The arena's `<light id position orientation color intensity medium>` entities. A light is
/// bodyless and shines alike in every direction, so its orientation changes nothing; ARGoS
/// requires the medium, and takes any intensity (one not above 0 is off), which here must be
/// a number and not negative.
fn lights<'a, 'input>(
    r: &mut Reader<'a, 'input>,
    arena: Node<'a, 'input>,
) -> Result<Vec<LightSpec>, String> {
    let mut out = Vec::new();
    let mut lines: HashMap<String, u32> = HashMap::new();
    for l in arena
        .children()
        .filter(|l| l.is_element() && l.tag_name().name() == "light")
    {
        r.take(l);
        let id = r.required(l, "id")?.to_string();
        if let Some(first) = lines.insert(id.clone(), r.line(l)) {
            return Err(r.error(
                l,
                "id",
                format!("{id:?} is also the id of the light at line {first} (ids are unique)"),
            ));
        }
        let position_text = r.required(l, "position")?;
        let position = r.vector(l, "position", position_text)?;
        if let Some(o) = r.opt_vector(l, "orientation")?
            && o != [0.0; 3]
        {
            r.warn(
                l,
                format!("orientation {o:?}: a light shines alike in every direction"),
            );
        }
        let colour_text = r.required(l, "color")?;
        let colour = Rgb::from_argos(colour_text.trim()).map_err(|e| r.error(l, "color", e))?;
        let intensity_text = r.required(l, "intensity")?;
        let intensity = r.number(l, "intensity", intensity_text)?;
        if intensity < 0.0 {
            return Err(r.error(
                l,
                "intensity",
                format!("{intensity} is negative (0 puts a light out)"),
            ));
        }
        if position[2] < 0.0 {
            return Err(r.error(
                l,
                "position",
                format!("z = {} lies below the floor", position[2]),
            ));
        }
        let medium = r.required(l, "medium")?.to_string();
        out.push(LightSpec {
            id,
            position,
            colour,
            intensity,
            medium: Some(medium),
        });
    }
    Ok(out)
}

/// The placement stream a `<distribute>` of boxes draws from when the file is read: the bytes
/// of "argosbox", apart from the robots' stream.
pub const BOX_STREAM: u64 = u64::from_le_bytes(*b"argosbox");

/// The ARGoS label of the study's loop functions: a file that names it runs the chain
/// experiment in the study's floor, targets and nest.
pub const STUDY_LOOP_FUNCTIONS: &str = "landmarks";

/// How a file is read: the script that replaces the controllers' (`--script`), and the
/// experiment (`--experiment`; by default the chain study for the study's loop functions,
/// else none).
#[derive(Clone, Copy, Debug, Default)]
pub struct ImportOptions<'p> {
    pub script: Option<&'p Path>,
    pub experiment: Option<ExperimentKind>,
}

/// Reads `text` (from `origin`, in `folder`). With the chain experiment, `base` supplies what
/// ARGoS's C++ loop functions did (floor, targets, nest) and the robots the file does not
/// describe; without it, the file alone makes the scenario, with `base`'s robot bodies,
/// device geometry and controller parameters.
pub fn import(
    text: &str,
    origin: &str,
    folder: &Path,
    base: &Scenario,
    options: ImportOptions,
) -> Result<Import, String> {
    check_shape(text).map_err(|e| format!("{origin}:{e}"))?;
    let doc = Document::parse(text).map_err(|e| format!("{origin}: not XML: {e}"))?;
    let root = doc.root_element();
    if root.tag_name().name() != "argos-configuration" {
        return Err(format!(
            "{origin}: the root element is <{}>, not <argos-configuration>",
            root.tag_name().name()
        ));
    }
    let mut r = Reader {
        doc: &doc,
        origin,
        consumed: HashSet::new(),
        read: HashMap::new(),
        warnings: Vec::new(),
    };
    r.take(root);
    let stem = Path::new(origin)
        .file_stem()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "argos".to_string());
    let name = format!("{stem} (imported from ARGoS)");

    let framework = r
        .child(root, "framework")
        .ok_or_else(|| format!("{origin}: no <framework>"))?;
    if let Some(sys) = r.child(framework, "system") {
        r.attr(sys, "threads");
        r.attr(sys, "method");
    }
    let exp = r
        .child(framework, "experiment")
        .ok_or_else(|| format!("{origin}: no <framework><experiment>"))?;
    let tps_text = r.required(exp, "ticks_per_second")?;
    let tick_rate = r.number(exp, "ticks_per_second", tps_text)?;
    let random_seed = match r.attr(exp, "random_seed") {
        Some(t) => Some(
            t.trim()
                .parse::<u64>()
                .map_err(|_| r.error(exp, "random_seed", format!("{t:?} is not a seed")))?,
        ),
        None => None,
    };
    // ARGoS seeds from the clock for 0 or none; a run here has no clock: its seed is --seed's.
    let random_seed = random_seed.filter(|&seed| seed != 0);
    let length_s = match r.attr(exp, "length") {
        Some(t) => r.number(exp, "length", t)?,
        None => 0.0,
    };
    if length_s < 0.0 {
        return Err(r.error(
            exp,
            "length",
            format!("{length_s} s: must be 0 (no limit) or more"),
        ));
    }

    // The experiment: --experiment, else the study's for its loop functions' label.
    // Loop functions in Lua: `<loop_functions label="lua" script="loop.lua" reads="a b"/>`.
    let mut experiment = options.experiment.unwrap_or(ExperimentKind::None);
    let mut loop_functions = None;
    if let Some(lf) = r.child(root, "loop_functions") {
        let label = r.attr(lf, "label").unwrap_or("").to_string();
        let library = r.attr(lf, "library").map(str::to_string);
        if options.experiment.is_none() && label == STUDY_LOOP_FUNCTIONS {
            experiment = ExperimentKind::Chain;
        }
        if let Some(script) = r.attr(lf, "script").map(str::to_string) {
            if script.trim().is_empty() {
                return Err(r.error(
                    lf,
                    "script",
                    "empty: it names the loop functions' Lua file".to_string(),
                ));
            }
            if options.experiment.is_none() {
                experiment = ExperimentKind::Lua;
            }
            let reads = r
                .attr(lf, "reads")
                .unwrap_or("")
                .split(|c: char| c == ',' || c.is_whitespace())
                .filter(|w| !w.is_empty())
                .map(str::to_string)
                .collect();
            loop_functions = Some(world::experiment::lua::LoopFunctionsSpec {
                script: std::path::absolute(folder.join(&script))
                    .unwrap_or_else(|_| folder.join(&script))
                    .display()
                    .to_string(),
                reads,
            });
        }
        let study = (label == STUDY_LOOP_FUNCTIONS && experiment == ExperimentKind::Chain)
            || (loop_functions.is_some() && experiment == ExperimentKind::Lua);
        if !study {
            let what = match &library {
                Some(l) => format!("C++ loop functions {label:?} from {l:?}"),
                None => format!("loop functions {label:?}"),
            };
            r.warn(
                lf,
                format!(
                    "{what} cannot run here: the experiment is `{}` (--experiment {} sets it)",
                    experiment.name(),
                    if experiment == ExperimentKind::None {
                        "chain"
                    } else {
                        "none"
                    }
                ),
            );
        }
        // What the loop functions are given is theirs; nothing else reads it.
        for a in lf.attributes() {
            r.attr(lf, a.name());
        }
        for c in lf.children().filter(|c| c.is_element()) {
            r.take(c);
            for a in c.attributes() {
                r.attr(c, a.name());
            }
        }
    }
    let chain = experiment == ExperimentKind::Chain;

    let luas = controllers(&mut r, root)?;
    let motion = physics_engines(&mut r, root)?;

    let arena = r
        .child(root, "arena")
        .ok_or_else(|| format!("{origin}: no <arena>"))?;
    let size_text = r.required(arena, "size")?;
    let size = r.vector(arena, "size", size_text)?;
    let centre = r.opt_vector(arena, "center")?.unwrap_or([0.0; 3]);
    for a in ["positional_index", "positional_grid_size"] {
        r.attr(arena, a);
    }
    let min = [centre[0] - size[0] / 2.0, centre[1] - size[1] / 2.0];
    let max = [centre[0] + size[0] / 2.0, centre[1] + size[1] / 2.0];
    // The arena's box along z, which only the LED medium's grid reads.
    let z = if size[2] > 0.0 {
        [centre[2] - size[2] / 2.0, centre[2] + size[2] / 2.0]
    } else {
        r.warn(
            arena,
            format!(
                "size {size_text:?} has no height: the arena's box along z is taken as {:?} m",
                world::sim::scenario::DEFAULT_Z
            ),
        );
        world::sim::scenario::DEFAULT_Z
    };
    // The chain study lays the file over the base scenario's floor, targets and nest; any
    // other experiment has the file's arena alone.
    let mut s = if chain {
        let mut s = base.clone();
        s.name = name;
        s.tick_rate = tick_rate;
        s.arena.min = min;
        s.arena.max = max;
        s
    } else {
        base.own_arena(&name, tick_rate, min, max)
    };
    s.arena.z = z;
    s.experiment = experiment;
    s.motion = motion;
    if experiment == ExperimentKind::Lua {
        s.loop_functions = loop_functions;
        s.controller.report = s.report_names().map_err(|(field, problem)| {
            format!("{origin}: <loop_functions>: {field}: {problem}")
        })?;
    }
    let mut found = entities(&mut r, arena, motion != MotionModel::Kinematic)?;
    s.arena.boxes = std::mem::take(&mut found.boxes);
    s.arena.cylinders = std::mem::take(&mut found.cylinders);
    s.arena.lights = lights(&mut r, arena)?;
    match (&found.floor, chain) {
        (Some(Floor::LoopFunctions), false) if experiment != ExperimentKind::Lua => r.warnings.push(format!(
            "{origin}: the floor is painted by the loop functions, which do not run: it is white"
        )),
        (None, true) => r.warnings.push(format!(
            "{origin}: no <floor>: the base scenario's floor applies (the chain study reads it)"
        )),
        _ => {}
    }
    if let Some(Floor::Image { path, at }) = &found.floor {
        let full = folder.join(path);
        let full = std::path::absolute(&full).unwrap_or(full);
        let image = world::sim::floor::FloorImage::load(&full).map_err(|e| format!("{at}: {e}"))?;
        // The image is the whole floor: what a base scenario painted is under it.
        s.floor.rects.clear();
        s.floor.image = Some(full.display().to_string());
        s.floor.decoded = Some(std::sync::Arc::new(image));
    }
    // Boxes of a <distribute>: drawn once, here, from the file's seed.
    if !found.box_draws.is_empty() {
        let seed = random_seed.unwrap_or(1);
        let draws: Vec<world::sim::placement::EntityDraws> = found
            .box_draws
            .iter()
            .map(|b| (b.count, &b.position, &b.heading))
            .collect();
        let poses = world::sim::placement::draw_poses(&draws, seed, BOX_STREAM);
        let mut k = 0;
        for b in &found.box_draws {
            for i in 0..b.count {
                let p = poses[k];
                k += 1;
                s.arena.boxes.push(BoxSpec {
                    name: format!("{}{}", b.prefix, b.first + u64::from(i)),
                    centre: [p.x, p.y],
                    size: [b.size[0], b.size[1]],
                    yaw_deg: p.yaw.to_degrees(),
                    height: b.size[2],
                    movable: b.mass.is_some(),
                    mass: b.mass,
                });
            }
        }
        r.warnings.push(format!(
            "{origin}: {k} distributed box(es) drawn once, when the file is read, from random_seed {seed} (the placement stream, not ARGoS's generator; boxes are not checked for overlaps)"
        ));
    }

    // The robots: groups, each with its controller's script.
    let mut robots = found.robots;
    if robots.is_empty() {
        if !chain {
            return Err(format!(
                "{origin}: <arena> places no foot-bot (no <distribute> of foot-bots, no <foot-bot>): nothing would run"
            ));
        }
        r.warnings.push(format!(
            "{origin}: no foot-bots: the base scenario's robots apply"
        ));
    }
    let controller_of = |b: &Robots| -> Option<&LuaController> {
        match &b.controller {
            Some(id) => luas.iter().find(|c| &c.id == id),
            None => luas.first(),
        }
    };
    for b in &robots {
        if controller_of(b).is_none() {
            r.warnings.push(format!(
                "{}: the foot-bots' controller {:?} is not a <lua_controller> of this file: the built-in controller runs",
                b.place,
                b.controller.as_deref().unwrap_or("")
            ));
        }
    }
    // An ARGoS robot has the devices its controller declares; the world's robots share one
    // rig, so robots of several controllers carry every one's devices.
    let used: Vec<&LuaController> = {
        let mut u: Vec<&LuaController> = Vec::new();
        for b in &robots {
            if let Some(c) = controller_of(b)
                && !u.iter().any(|x| x.id == c.id)
            {
                u.push(c);
            }
        }
        u
    };
    if !used.is_empty() {
        let declared = |names: &protocol::devices::Names| {
            used.iter()
                .any(|c| c.devices.iter().any(|d| d.names == *names))
        };
        s.devices.keep_declared(&declared);
        // A device whose element alone says all its table does (`positioning`).
        s.devices.declare_argos(&declared);
        // The devices' noise, as their elements set it (the world's robots share one rig, so
        // the last controller's setting of an attribute holds for all).
        for c in &used {
            for a in &c.noise {
                s.devices
                    .import_noise(&a.device.names, a.name, &a.text)
                    .map_err(|e| format!("{} attribute `{}`: {e}", a.place, a.name))?;
            }
        }
        let mut all: Vec<&'static ArgosDevice> = Vec::new();
        for c in &used {
            for d in &c.devices {
                if !all.iter().any(|x| x.names == d.names) {
                    all.push(d);
                }
            }
        }
        if found.floor.is_none()
            && let Some(d) = all.iter().find(|d| d.reads_floor)
        {
            return Err(format!(
                "{origin}: the arena has no <floor>, and <{}> reads the floor: ARGoS stops at start-up (\"No floor entity has been added to the arena\")",
                d.names.argos_sensor.unwrap_or(d.names.lua)
            ));
        }
        for d in &all {
            if let Some(key) = d.names.scenario_key
                && !s.devices.declares(key)
            {
                r.warnings.push(format!(
                    "{origin}: the controller declares {}, but the base scenario has no [{key}] table: not simulated (robot.{} is absent)",
                    d.names.argos_sensor.or(d.names.argos_actuator).unwrap_or(key),
                    d.names.lua
                ));
            }
        }
        for c in &used {
            if all
                .iter()
                .any(|d| !c.devices.iter().any(|x| x.names == d.names))
            {
                r.warnings.push(format!(
                    "{origin}: <lua_controller id=\"{}\"> declares fewer devices than the run's other controllers: its robots carry them all (the world's robots share one rig)",
                    c.id
                ));
            }
        }
    }
    own_attributes(&mut r, &mut s.devices, &mut robots)?;
    for b in robots.iter().filter(|b| !b.group.devices.is_empty()) {
        s.devices
            .with_own(&b.group.devices, &s)
            .map_err(|(field, problem)| format!("{}: {field}: {problem}", r.place(b.bot)))?;
    }
    if let Some(camera) = &mut s.devices.camera {
        camera.grid_size = led_grid(&mut r, root, &camera.medium)?;
    }
    let absolute = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let script_of = |r: &mut Reader, c: &LuaController, prefix: &str| -> Option<LuaSpec> {
        let mut params = c.params.clone();
        let named = params.remove("script");
        let path = match (options.script, &named) {
            (Some(p), _) => Some(absolute(p)),
            (None, Some(n)) if !n.trim().is_empty() => Some(absolute(&folder.join(n))),
            _ => None,
        };
        let Some(path) = path else {
            r.warnings.push(format!(
                "{origin}: <lua_controller id=\"{}\"> names no script (ARGoS's Lua editor supplied it): give --script, or the built-in controller runs",
                c.id
            ));
            return None;
        };
        Some(LuaSpec {
            script: path.display().to_string(),
            work_dir: Some(absolute(folder).display().to_string()),
            id_prefix: prefix.to_string(),
            params: params
                .into_iter()
                .map(|(k, v)| (k, toml::Value::String(v)))
                .collect(),
            engine: Default::default(),
        })
    };
    let mut specs: Vec<Option<LuaSpec>> = Vec::new();
    for b in &robots {
        let spec = controller_of(b).and_then(|c| script_of(&mut r, c, &b.prefix));
        specs.push(spec);
    }
    if specs.iter().any(Option::is_some) && specs.iter().any(Option::is_none) {
        return Err(format!(
            "{origin}: some foot-bots run a Lua script and others none: the robots of a run run Lua scripts all, or the built-in controller all"
        ));
    }
    s.lua = specs.first().cloned().flatten();
    // The study's placement: one group drawn uniformly in a rectangle with a full turn, in
    // the chain study's scenario (whose placement_attempts applies).
    let single_study = chain && robots.len() == 1 && robots[0].study_like.is_some();
    if single_study {
        let b = &robots[0];
        if let Some((lo, hi)) = b.study_like {
            s.robots.placement_min = lo;
            s.robots.placement_max = hi;
        }
        s.robots.count = b.group.count;
        s.robots.groups.clear();
        if b.group.first_number != 1 {
            r.warnings.push(format!(
                "{}: base_num {}: robots are numbered from 1 here, so robot.id ends in 1..{}",
                b.place, b.group.first_number, b.group.count
            ));
        }
        r.warnings.push(format!(
            "{}: max_trials {} not imported: the base scenario's robots.placement_attempts ({}) applies",
            b.place, b.group.max_trials, s.robots.placement_attempts
        ));
    } else if !robots.is_empty() {
        s.robots.groups = robots
            .iter()
            .zip(&specs)
            .map(|(b, spec)| RobotGroup {
                lua: spec.clone().filter(|l| Some(l) != s.lua.as_ref()),
                ..b.group.clone()
            })
            .collect();
        s.robots.count = robots.iter().map(|b| b.group.count).sum();
        if chain {
            r.warnings.push(format!(
                "{origin}: the robots are placed as the file says, not in the base scenario's placement region"
            ));
        }
    }

    r.leftovers(root, false);
    // Check the result as a scenario file would be checked.
    let mut scenario = Scenario::from_toml_str(&s.to_toml_string(), origin, &[])
        .map_err(|e| format!("the imported scenario is not valid: {e}"))?;
    // The text names the image; the image already decoded goes with it, not decoded twice.
    scenario.floor.decoded = s.floor.decoded.take();
    Ok(Import {
        scenario,
        warnings: r.warnings,
        random_seed,
        length_s,
    })
}

/// Refuses a text nested deeper than [`MAX_ARGOS_DEPTH`] or with an element of more than
/// [`MAX_ARGOS_ATTRIBUTES`] attributes, as `LINE: problem`. The scan knows only as much XML as
/// it needs: comments, CDATA sections, processing instructions and declarations are skipped,
/// quoted values are not looked into, and an attribute is counted by its `=`. What it cannot
/// make sense of (an unterminated tag) it leaves to the parser, which reports it.
fn check_shape(text: &str) -> Result<(), String> {
    let b = text.as_bytes();
    let line = |at: usize| 1 + b[..at].iter().filter(|&&c| c == b'\n').count();
    let find = |from: usize, pat: &[u8]| -> Option<usize> {
        b.get(from..)?
            .windows(pat.len())
            .position(|w| w == pat)
            .map(|p| from + p)
    };
    // The end of the tag starting at `from` (its `>`, outside quotes), and its `=` count.
    let tag_end = |from: usize| -> Option<(usize, usize)> {
        let (mut quote, mut equals) = (None, 0);
        for (i, &c) in b.iter().enumerate().skip(from) {
            match (quote, c) {
                (Some(q), _) if c == q => quote = None,
                (Some(_), _) => {}
                (None, b'"' | b'\'') => quote = Some(c),
                (None, b'=') => equals += 1,
                (None, b'>') => return Some((i, equals)),
                _ => {}
            }
        }
        None
    };
    let mut depth = 0usize;
    let mut i = 0;
    while let Some(p) = b
        .get(i..)
        .and_then(|rest| rest.iter().position(|&c| c == b'<'))
    {
        let at = i + p;
        let rest = &b[at..];
        let skip_to = |pat: &[u8]| find(at, pat).map(|e| e + pat.len());
        let next = if rest.starts_with(b"<!--") {
            skip_to(b"-->")
        } else if rest.starts_with(b"<![CDATA[") {
            skip_to(b"]]>")
        } else if rest.starts_with(b"<?") {
            skip_to(b"?>")
        } else if rest.starts_with(b"<!") {
            tag_end(at).map(|(e, _)| e + 1)
        } else if rest.starts_with(b"</") {
            depth = depth.saturating_sub(1);
            tag_end(at).map(|(e, _)| e + 1)
        } else {
            tag_end(at).map(|(e, equals)| {
                if equals > MAX_ARGOS_ATTRIBUTES {
                    return Err(format!(
                        "{}: an element with {equals} attributes, more than MAX_ARGOS_ATTRIBUTES \
                         ({MAX_ARGOS_ATTRIBUTES})",
                        line(at)
                    ));
                }
                if b[e - 1] != b'/' {
                    depth += 1;
                    if depth > MAX_ARGOS_DEPTH {
                        return Err(format!(
                            "{}: elements nested more than MAX_ARGOS_DEPTH ({MAX_ARGOS_DEPTH}) deep",
                            line(at)
                        ));
                    }
                }
                Ok(e + 1)
            })
            .transpose()?
        };
        match next {
            Some(n) => i = n,
            None => break,
        }
    }
    Ok(())
}

/// The scenario file's text: a header saying where it came from, then the scenario.
pub fn render(import: &Import, origin: &str, base: &str) -> String {
    let mut h = if import.scenario.experiment == ExperimentKind::Chain {
        format!(
            "# Imported by `launch import-argos` from {origin}, onto {base}.\n\
             # ARGoS's loop functions are C++: floor, targets and nest are the base scenario's.\n"
        )
    } else {
        format!(
            "# Imported by `launch import-argos` from {origin} (robot bodies and sensor geometry from {base}).\n"
        )
    };
    if let Some(seed) = import.random_seed {
        h.push_str(&format!(
            "# The file's random_seed was {seed}: `launch run --seed {seed}` (a different generator, so a different run).\n"
        ));
    }
    if import.length_s > 0.0 {
        let ticks = (import.length_s * import.scenario.tick_rate).round();
        h.push_str(&format!(
            "# The file's length was {} s: `launch run --max-ticks {ticks}`.\n",
            import.length_s
        ));
    } else {
        h.push_str("# The file's length was 0 (no limit).\n");
    }
    for w in &import.warnings {
        h.push_str(&format!("# warning: {}\n", w.replace('\n', " ")));
    }
    h.push('\n');
    h.push_str(&import.scenario.to_toml_string());
    h
}

/// Reads the experiment file at `path` with `base`: what `launch run --argos` runs. The
/// scripts the file names are relative to the file's folder, as is their working folder.
pub fn import_file(path: &Path, base: &Scenario, options: ImportOptions) -> Result<Import, String> {
    let origin = path.display().to_string();
    let text = read_limited(path)?;
    import(&text, &origin, &folder_of(path), base, options)
}

fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

pub fn main(args: ImportArgs) -> Result<ExitCode, Box<dyn std::error::Error>> {
    protocol::args::check_output_file("--out", &args.out)?;
    let origin = args.file.display().to_string();
    let text = read_limited(&args.file)?;
    let (base, base_name) = match &args.base {
        Some(p) => (Scenario::load(p, &[])?, p.display().to_string()),
        None => (
            Scenario::default_landmarks(),
            world::sim::scenario::DEFAULT_SCENARIO_NAME.to_string(),
        ),
    };
    let options = ImportOptions {
        script: args.script.as_deref(),
        experiment: args.experiment,
    };
    let import = import(&text, &origin, &folder_of(&args.file), &base, options)?;
    for w in &import.warnings {
        eprintln!("launch: warning: {w}");
    }
    for (robot, lua) in import.scenario.lua_controllers() {
        let mut cfg = robot_agent::lua::LuaConfig::new(&lua.script, robot, 0);
        cfg.work_dir = PathBuf::from(lua.work_dir.clone().unwrap_or_default());
        cfg.id_prefix = lua.id_prefix.clone();
        cfg.params = lua.param_strings();
        cfg.tick_rate = import.scenario.tick_rate;
        cfg.rig = import.scenario.rig_of(robot);
        static NO_STOP: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
        match robot_agent::lua::check(&cfg, &NO_STOP) {
            Ok(_) => {}
            // A script that cannot be read (missing, not a regular file, too long) or never
            // finishes loading makes no scenario worth writing.
            Err(e @ (LuaError::Script { .. } | LuaError::Stuck { .. })) => {
                return Err(format!("{origin}: {e}").into());
            }
            Err(e) => {
                eprintln!(
                    "launch: warning: the script does not load as robot {robot}'s controller: {e}"
                );
            }
        }
    }
    protocol::args::write_atomic(&args.out, render(&import, &origin, &base_name).as_bytes())?;
    let s = &import.scenario;
    eprintln!(
        "launch: wrote {}: {} boxes, {} robots, {}",
        args.out.display(),
        s.arena.boxes.len(),
        s.robots.count,
        match &s.lua {
            Some(l) => format!("Lua script {}", l.script),
            None => "the built-in controller".to_string(),
        }
    );
    Ok(ExitCode::SUCCESS)
}

fn read_limited(path: &Path) -> Result<String, String> {
    let bytes =
        robot_agent::lua::read_regular_file(path, MAX_ARGOS_FILE_BYTES, "MAX_ARGOS_FILE_BYTES")
            .map_err(|e| format!("{}: {e}", path.display()))?;
    String::from_utf8(bytes).map_err(|_| format!("{}: not UTF-8 text", path.display()))
}

#[cfg(test)]
mod tests;
