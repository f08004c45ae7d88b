//! `launch import-argos`: an ARGoS experiment file (`.argos`) as a scenario.
//!
//! Read from the file: the arena's size and centre, its boxes (position, yaw, size; both
//! ARGoS 3's `<body>` child and the older `position`/`orientation` attributes), its lights, the foot-bots'
//! `<distribute>` (uniform position and heading, quantity, id prefix, base number, RAB range,
//! controller), `ticks_per_second`, `random_seed` and `length`, and the Lua controller's
//! `<params>` (`script`, relative to the file's folder, and the others as `robot.params`).
//!
//! What ARGoS's C++ loop functions did (floor colours, targets, nest, end condition), and
//! everything the file does not say (sensor geometry, controller parameters), comes from a base
//! scenario, the study's by default. The devices are the ones the robots' Lua controller
//! declares in its `<sensors>` and `<actuators>` (with the base scenario's tables), as an
//! ARGoS robot has only the devices its controller declares; the list of devices and their
//! ARGoS names are the devices' own (`world::devices::ARGOS`). Whatever the file holds that is
//! not read, element or attribute, is listed in a warning with its line and the reason;
//! nothing is dropped silently. The seed and length are not scenario keys (they are `launch
//! run` flags): the written file says them in its header comment.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Args;
use protocol::colour::Rgb;
use robot_agent::lua::LuaError;
use roxmltree::{Document, Node, NodeId};
use world::Scenario;
use world::devices::{ARGOS, ArgosDevice, Specs};
use world::sim::scenario::{BoxSpec, LightSpec, LuaSpec};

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
        "loop_functions" => {
            "loop functions are C++: floor colours, targets, nest and end condition come from the base scenario"
        }
        "physics_engines" => "the world's kinematic contact model replaces ARGoS's physics engines",
        "media" => "the world's range-and-bearing medium applies; LEDs are not seen by anyone",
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

/// The Lua controller declared in `<controllers>`: its id, `<params>` attributes and the
/// devices it declares.
struct LuaController {
    id: String,
    params: BTreeMap<String, String>,
    devices: Vec<&'static ArgosDevice>,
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
                    if let Some(why) = dev.refuses(r.attr(d, "implementation")) {
                        return Err(r.error(d, "implementation", why));
                    }
                    devices.push(dev);
                } else if !sensor && robot_agent::lua::LUA_ONLY_ACTUATORS.contains(&name) {
                    // Set by the script, seen by no one (no medium carries them here).
                    r.take(d);
                    r.attr(d, "implementation");
                    r.attr(d, "medium");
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
        });
    }
    Ok(found)
}

fn boxes<'a, 'input>(
    r: &mut Reader<'a, 'input>,
    arena: Node<'a, 'input>,
) -> Result<Vec<BoxSpec>, String> {
    let mut out = Vec::new();
    let mut lines: HashMap<String, u32> = HashMap::new();
    for b in arena
        .children()
        .filter(|b| b.is_element() && b.tag_name().name() == "box")
    {
        r.take(b);
        let name = r.required(b, "id")?.to_string();
        if let Some(first) = lines.insert(name.clone(), r.line(b)) {
            return Err(r.error(
                b,
                "id",
                format!("{name:?} is also the id of the box at line {first} (ids are unique)"),
            ));
        }
        let size_text = r.required(b, "size")?;
        let size = r.vector(b, "size", size_text)?;
        if let Some(m) = r.attr(b, "movable")
            && m.trim() != "false"
        {
            r.warn(
                b,
                format!("movable=\"{m}\": imported as a static box (boxes do not move here)"),
            );
        }
        // ARGoS 3: <body position orientation/>; its beta: attributes of <box>.
        let (node, position, orientation) = match r.child(b, "body") {
            Some(body) => {
                let p = r.opt_vector(body, "position")?;
                let o = r.opt_vector(body, "orientation")?;
                (body, p, o)
            }
            None => {
                let p = r.opt_vector(b, "position")?;
                let o = r.opt_vector(b, "orientation")?;
                (b, p, o)
            }
        };
        let position = position.ok_or_else(|| r.error(node, "position", "missing"))?;
        let orientation = orientation.unwrap_or([0.0; 3]);
        if orientation[1] != 0.0 || orientation[2] != 0.0 {
            r.warn(node, format!("orientation {orientation:?}: only the rotation about z is imported (the box stands upright)"));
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
        out.push(BoxSpec {
            name,
            centre: [position[0], position[1]],
            size: [size[0], size[1]],
            yaw_deg: orientation[0],
            height: size[2],
        });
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

/// The robots of the first `<distribute>` of foot-bots.
struct Robots {
    count: u32,
    placement: Option<([f64; 2], [f64; 2])>,
    prefix: String,
    controller: Option<String>,
}

/// The first `<distribute>` of foot-bots; what the foot-bot entity says of the devices
/// (`rab_range`) goes into `devices`.
fn distribute<'a, 'input>(
    r: &mut Reader<'a, 'input>,
    arena: Node<'a, 'input>,
    devices: &mut Specs,
) -> Result<Option<Robots>, String> {
    let mut found: Option<Robots> = None;
    for d in arena
        .children()
        .filter(|d| d.is_element() && d.tag_name().name() == "distribute")
    {
        let Some(entity) = d
            .children()
            .find(|c| c.is_element() && c.tag_name().name() == "entity")
        else {
            continue;
        };
        let Some(bot) = entity
            .children()
            .find(|c| c.is_element() && c.tag_name().name() == "foot-bot")
        else {
            continue;
        };
        if found.is_some() {
            // Left unconsumed: named among the leftovers.
            continue;
        }
        r.take(d);
        r.take(entity);
        r.take(bot);
        let quantity = r.required(entity, "quantity")?;
        let count = quantity
            .trim()
            .parse::<u32>()
            .map_err(|_| r.error(entity, "quantity", format!("{quantity:?} is not a count")))?;
        if let Some(t) = r.attr(entity, "max_trials") {
            r.warn(entity, format!("max_trials=\"{t}\" not imported: the base scenario's robots.placement_attempts applies"));
        }
        let base = match r.attr(entity, "base_num") {
            Some(t) => r.number(entity, "base_num", t)?,
            None => 0.0,
        };
        if base != 1.0 {
            r.warn(entity, format!("base_num {base}: robots are numbered from 1 here, so robot.id ends in 1..{count}"));
        }
        let mut placement = None;
        if let Some(pos) = r.child(d, "position") {
            let method = r.required(pos, "method")?;
            if method == "uniform" {
                let min_text = r.required(pos, "min")?;
                let min = r.vector(pos, "min", min_text)?;
                let max_text = r.required(pos, "max")?;
                let max = r.vector(pos, "max", max_text)?;
                placement = Some(([min[0], min[1]], [max[0], max[1]]));
            } else {
                r.warn(pos, format!("method \"{method}\" is not supported (only uniform): the base scenario's placement region applies"));
            }
        }
        if let Some(o) = r.child(d, "orientation") {
            let method = r.required(o, "method")?;
            let (min, max) = (r.opt_vector(o, "min")?, r.opt_vector(o, "max")?);
            let uniform_turn = method == "uniform"
                && min == Some([0.0, 0.0, 0.0])
                && max.is_some_and(|m| m[0] == 360.0 && m[1] == 0.0 && m[2] == 0.0);
            if !uniform_turn {
                r.warn(
                    o,
                    "headings are drawn uniformly in [0, 360) degrees here, whatever the file asks",
                );
            }
        }
        let prefix = r.required(bot, "id")?.to_string();
        devices.import_entity(&mut |name| match r.attr(bot, name) {
            Some(t) => r.number(bot, name, t).map(Some),
            None => Ok(None),
        })?;
        let controller = match r.child(bot, "controller") {
            Some(c) => r.attr(c, "config").map(str::to_string),
            None => r.attr(bot, "controller").map(str::to_string),
        };
        found = Some(Robots {
            count,
            placement,
            prefix,
            controller,
        });
    }
    Ok(found)
}

/// Reads `text` (from `origin`, in `folder`) onto `base`. `script` replaces the script the
/// file names.
pub fn import(
    text: &str,
    origin: &str,
    folder: &Path,
    base: &Scenario,
    script: Option<&Path>,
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
    let mut s = base.clone();
    let stem = Path::new(origin)
        .file_stem()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "argos".to_string());
    s.name = format!("{stem} (imported from ARGoS)");

    let framework = r
        .child(root, "framework")
        .ok_or_else(|| format!("{origin}: no <framework>"))?;
    if let Some(sys) = r.child(framework, "system") {
        r.attr(sys, "threads");
    }
    let exp = r
        .child(framework, "experiment")
        .ok_or_else(|| format!("{origin}: no <framework><experiment>"))?;
    let tps = r.required(exp, "ticks_per_second")?;
    s.tick_rate = r.number(exp, "ticks_per_second", tps)?;
    let random_seed = match r.attr(exp, "random_seed") {
        Some(t) => Some(
            t.trim()
                .parse::<u64>()
                .map_err(|_| r.error(exp, "random_seed", format!("{t:?} is not a seed")))?,
        ),
        None => None,
    };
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

    let luas = controllers(&mut r, root)?;

    let arena = r
        .child(root, "arena")
        .ok_or_else(|| format!("{origin}: no <arena>"))?;
    let size_text = r.required(arena, "size")?;
    let size = r.vector(arena, "size", size_text)?;
    let centre = r.opt_vector(arena, "center")?.unwrap_or([0.0; 3]);
    s.arena.min = [centre[0] - size[0] / 2.0, centre[1] - size[1] / 2.0];
    s.arena.max = [centre[0] + size[0] / 2.0, centre[1] + size[1] / 2.0];
    if let Some(floor) = r.child(arena, "floor") {
        r.attr(floor, "id");
        r.attr(floor, "pixels_per_meter");
        match r.attr(floor, "source") {
            Some("loop_functions") => {}
            other => r.warn(
                floor,
                format!("source {other:?} not imported: the base scenario's floor applies"),
            ),
        }
    }
    s.arena.boxes = boxes(&mut r, arena)?;
    s.arena.lights = lights(&mut r, arena)?;
    let robots = distribute(&mut r, arena, &mut s.devices)?;
    match &robots {
        Some(b) => {
            s.robots.count = b.count;
            if let Some((min, max)) = b.placement {
                s.robots.placement_min = min;
                s.robots.placement_max = max;
            }
        }
        None => r.warnings.push(format!(
            "{origin}: no <distribute> of foot-bots: the base scenario's robots apply"
        )),
    }

    // The script: --script, or the <params script> of the robots' Lua controller.
    let lua = robots.as_ref().and_then(|b| {
        let c = match &b.controller {
            Some(id) => luas.iter().find(|c| &c.id == id),
            None => luas.first(),
        };
        c.map(|c| (b, c))
    });
    if let Some((_, c)) = lua {
        // An ARGoS robot has the devices its controller declares.
        let declared =
            |names: &protocol::devices::Names| c.devices.iter().any(|d| d.names == *names);
        s.devices.keep_declared(&declared);
        // A device whose element alone says all its table does (`positioning`).
        s.devices.declare_argos(&declared);
        for d in &c.devices {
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
    }
    if let Some(b) = &robots
        && lua.is_none()
    {
        r.warnings.push(format!(
            "{origin}: the foot-bots' controller {:?} is not a <lua_controller> of this file: the built-in controller runs",
            b.controller.as_deref().unwrap_or("")
        ));
    }
    let absolute = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    s.lua = match lua {
        Some((b, c)) => {
            let mut params = c.params.clone();
            let named = params.remove("script");
            let path = match (script, &named) {
                (Some(p), _) => Some(absolute(p)),
                (None, Some(n)) if !n.trim().is_empty() => Some(absolute(&folder.join(n))),
                _ => None,
            };
            match path {
                Some(path) => Some(LuaSpec {
                    script: path.display().to_string(),
                    work_dir: Some(absolute(folder).display().to_string()),
                    id_prefix: b.prefix.clone(),
                    params: params
                        .into_iter()
                        .map(|(k, v)| (k, toml::Value::String(v)))
                        .collect(),
                    engine: Default::default(),
                }),
                None => {
                    r.warnings.push(format!(
                        "{origin}: <lua_controller id=\"{}\"> names no script (ARGoS's Lua editor supplied it): give --script, or the built-in controller runs",
                        c.id
                    ));
                    None
                }
            }
        }
        None => None,
    };

    r.leftovers(root, false);
    // Check the result as a scenario file would be checked.
    let scenario = Scenario::from_toml_str(&s.to_toml_string(), origin, &[])
        .map_err(|e| format!("the imported scenario is not valid: {e}"))?;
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
    let mut h = format!(
        "# Imported by `launch import-argos` from {origin}, onto {base}.\n\
         # ARGoS's loop functions are C++: floor, targets and nest are the base scenario's.\n"
    );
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

/// Reads the experiment file at `path` onto `base`: what `launch run --argos` runs. The
/// script the file names is relative to the file's folder, as are its working folder;
/// `script` replaces it.
pub fn import_file(path: &Path, base: &Scenario, script: Option<&Path>) -> Result<Import, String> {
    let origin = path.display().to_string();
    let text = read_limited(path)?;
    import(&text, &origin, &folder_of(path), base, script)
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
    let import = import(
        &text,
        &origin,
        &folder_of(&args.file),
        &base,
        args.script.as_deref(),
    )?;
    for w in &import.warnings {
        eprintln!("launch: warning: {w}");
    }
    if let Some(lua) = &import.scenario.lua {
        let mut cfg = robot_agent::lua::LuaConfig::new(&lua.script, 1, 0);
        cfg.work_dir = PathBuf::from(lua.work_dir.clone().unwrap_or_default());
        cfg.id_prefix = lua.id_prefix.clone();
        cfg.params = lua.param_strings();
        cfg.tick_rate = import.scenario.tick_rate;
        cfg.rig = import.scenario.rig();
        static NO_STOP: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
        match robot_agent::lua::check(&cfg, &NO_STOP) {
            Ok(_) => {}
            // A script that cannot be read (missing, not a regular file, too long) or never
            // finishes loading makes no scenario worth writing.
            Err(e @ (LuaError::Script { .. } | LuaError::Stuck { .. })) => {
                return Err(format!("{origin}: {e}").into());
            }
            Err(e) => {
                eprintln!("launch: warning: the script does not load as robot 1's controller: {e}");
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
