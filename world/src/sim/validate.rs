//! Scenario checks that types cannot express.
//!
//! Serde already refuses unknown keys and wrong types; this refuses values that parse but
//! would make the simulation meaningless or panic later: non-finite numbers (TOML accepts
//! `nan` and `inf`), sizes that are not positive, regions that are empty or lie off the floor,
//! grey levels and probabilities outside [0, 1], sensor settings the wire frame cannot carry,
//! and more robots than the placement region can hold. Every count and extent that decides an
//! allocation is held to its limit in [`crate::sim::limits`] here, before anything is built from
//! the scenario. Checks run in file order and the
//! first failure is reported, with the field spelt as in the file (`arena.boxes[3].size`), so
//! that the message points at the line to fix. Every comparison is written so that NaN fails
//! it.

use crate::sim::geometry::{BoxGeom, Point};
use crate::sim::limits::{
    MAX_AGENT_ROBOTS, MAX_ARENA_COORDINATE_M, MAX_BOX_SIZE_M, MAX_BOXES, MAX_CYLINDERS,
    MAX_FLOOR_RECTS, MAX_LIGHTS, MAX_MOTION_ITERATIONS, MAX_PLACEMENT_ATTEMPTS, MAX_ROBOTS,
    MAX_TARGETS, MIN_WHEEL_BASE_M,
};
use crate::sim::motion::MotionModel;
use crate::sim::scenario::{BoxSpec, CylinderSpec, LightSpec, Scenario};
use protocol::devices::wheels::MAX_SPEED_CM_S as MAX_WHEEL_SPEED_CM_S;

type Problem = (String, String);

/// Random sequential placement cannot cover more than about 55 % of a plane with discs (the
/// jamming limit of random sequential adsorption is 0.547); a scenario asking for more is
/// refused here rather than after thousands of futile draws.
const PACKING_LIMIT: f64 = 0.55;

/// Samples per axis when estimating the placement region's box-free area: 128 x 128 points
/// resolve the area to well under 1 %, which is ample for a feasibility estimate.
const AREA_SAMPLES: usize = 128;

fn fail<T>(field: impl Into<String>, problem: impl Into<String>) -> Result<T, Problem> {
    Err((field.into(), problem.into()))
}

pub(crate) fn finite(field: &str, v: f64) -> Result<(), Problem> {
    if v.is_finite() {
        Ok(())
    } else {
        fail(field, format!("must be a finite number, got {v}"))
    }
}

pub(crate) fn finite2(field: &str, v: [f64; 2]) -> Result<(), Problem> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        fail(field, format!("must be finite numbers, got {v:?}"))
    }
}

pub(crate) fn positive(field: &str, v: f64) -> Result<(), Problem> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        fail(field, format!("must be a positive finite number, got {v}"))
    }
}

pub(crate) fn non_negative(field: &str, v: f64) -> Result<(), Problem> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        fail(field, format!("must be a finite number >= 0, got {v}"))
    }
}

fn unit_interval(field: &str, v: f64, what: &str) -> Result<(), Problem> {
    if (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        fail(field, format!("{what} must lie in [0, 1], got {v}"))
    }
}

/// An axis-aligned rectangle given as `min` and `max` corners.
#[derive(Clone, Copy)]
struct Rect {
    min: [f64; 2],
    max: [f64; 2],
}

impl Rect {
    fn contains(&self, p: [f64; 2]) -> bool {
        (0..2).all(|k| self.min[k] <= p[k] && p[k] <= self.max[k])
    }

    fn contains_rect(&self, r: &Rect) -> bool {
        self.contains(r.min) && self.contains(r.max)
    }

    fn area(&self) -> f64 {
        (self.max[0] - self.min[0]) * (self.max[1] - self.min[1])
    }
}

/// A region given by two corner fields (`min_field`, `max_field`): finite, non-empty.
fn rect(min_field: &str, max_field: &str, min: [f64; 2], max: [f64; 2]) -> Result<Rect, Problem> {
    finite2(min_field, min)?;
    finite2(max_field, max)?;
    for (k, axis) in ["x", "y"].iter().enumerate() {
        if min[k] >= max[k] {
            return fail(
                max_field,
                format!(
                    "must exceed {min_field} along {axis} ({} >= {}): the region would be empty",
                    min[k], max[k]
                ),
            );
        }
    }
    Ok(Rect { min, max })
}

/// Names whichever corner of `r` lies off the floor.
fn inside_arena(
    min_field: &str,
    max_field: &str,
    arena: &Rect,
    r: &Rect,
    what: &str,
) -> Result<(), Problem> {
    for (field, corner) in [(min_field, r.min), (max_field, r.max)] {
        if !arena.contains(corner) {
            return fail(
                field,
                format!(
                    "{what} corner {corner:?} lies outside the arena [{:?}, {:?}]",
                    arena.min, arena.max
                ),
            );
        }
    }
    Ok(())
}

/// A list of at most `max` entries; `limit` names the constant.
fn at_most(field: &str, len: usize, max: usize, what: &str, limit: &str) -> Result<(), Problem> {
    if len <= max {
        Ok(())
    } else {
        fail(
            field,
            format!("{len} {what} exceed the limit of {max} (world::sim::limits::{limit})"),
        )
    }
}

fn check_box(i: usize, b: &BoxSpec, arena: &Rect) -> Result<(), Problem> {
    let f = |key: &str| format!("arena.boxes[{i}].{key}");
    let name = &b.name;
    finite2(&f("centre"), b.centre)?;
    if !(b.size[0].is_finite() && b.size[1].is_finite() && b.size[0] > 0.0 && b.size[1] > 0.0) {
        return fail(
            f("size"),
            format!(
                "box `{name}`: both extents must be positive, got {:?}",
                b.size
            ),
        );
    }
    if b.size.iter().any(|&e| e > MAX_BOX_SIZE_M) {
        return fail(
            f("size"),
            format!(
                "box `{name}`: {:?} exceeds the limit of {MAX_BOX_SIZE_M} m per extent \
                 (world::sim::limits::MAX_BOX_SIZE_M)",
                b.size
            ),
        );
    }
    finite(&f("yaw_deg"), b.yaw_deg)?;
    positive(&f("height"), b.height).map_err(|(field, p)| (field, format!("box `{name}`: {p}")))?;
    // Perimeter walls are centred on the arena's edge and straddle it, so only the centre
    // must lie on the floor; a box wholly off the floor is almost surely a typo.
    if !arena.contains(b.centre) {
        return fail(
            f("centre"),
            format!(
                "box `{name}`: centre {:?} lies outside the arena [{:?}, {:?}]",
                b.centre, arena.min, arena.max
            ),
        );
    }
    Ok(())
}

/// A box's or cylinder's `movable` and `mass`: a mass is a movable body's, finite and
/// positive, and only the dynamics2d model pushes a body. The kinematic model is refused
/// rather than warned of: it stops a robot at contact, so a movable body would silently stand
/// still where the file asks for it to be pushed.
fn check_movable(
    at: &str,
    what: &str,
    name: &str,
    movable: bool,
    mass: Option<f64>,
    motion: &MotionModel,
) -> Result<(), Problem> {
    if let Some(m) = mass {
        if !movable {
            return fail(
                format!("{at}.mass"),
                format!("{what} `{name}`: a mass is a movable body's: set `movable = true`"),
            );
        }
        if !(m.is_finite() && m > 0.0) {
            return fail(
                format!("{at}.mass"),
                format!("{what} `{name}`: {m} kg must be a positive, finite mass"),
            );
        }
    }
    if movable && *motion == MotionModel::Kinematic {
        return fail(
            format!("{at}.movable"),
            format!(
                "{what} `{name}`: the kinematic model cannot push a body (it stops a robot at \
                 contact): set `[motion] model = \"dynamics2d\"`, or make the {what} static"
            ),
        );
    }
    Ok(())
}

fn check_cylinder(i: usize, c: &CylinderSpec, arena: &Rect) -> Result<(), Problem> {
    let f = |key: &str| format!("arena.cylinders[{i}].{key}");
    let id = &c.id;
    if id.is_empty() || id.chars().any(|c| c.is_whitespace() || c.is_control()) {
        return fail(
            f("id"),
            format!("{id:?} must be a non-empty word without spaces (an ARGoS entity id)"),
        );
    }
    let named = |(field, p): Problem| (field, format!("cylinder `{id}`: {p}"));
    finite2(&f("centre"), c.centre).map_err(named)?;
    positive(&f("radius"), c.radius).map_err(named)?;
    if c.radius > MAX_BOX_SIZE_M {
        return fail(
            f("radius"),
            format!(
                "cylinder `{id}`: {} m exceeds the limit of {MAX_BOX_SIZE_M} m \
                 (world::sim::limits::MAX_BOX_SIZE_M)",
                c.radius
            ),
        );
    }
    positive(&f("height"), c.height).map_err(named)?;
    // As for boxes: only the centre must lie on the floor.
    if !arena.contains(c.centre) {
        return fail(
            f("centre"),
            format!(
                "cylinder `{id}`: centre {:?} lies outside the arena [{:?}, {:?}]",
                c.centre, arena.min, arena.max
            ),
        );
    }
    Ok(())
}

/// `robots.groups`: their counts add up to `robots.count`, each draw's numbers are usable, a
/// grid has a point for every robot and lays them on the floor, and no robot is drawn more
/// often than the placement limit.
fn check_groups(s: &Scenario) -> Result<(), Problem> {
    let groups = &s.robots.groups;
    if groups.is_empty() {
        return Ok(());
    }
    let sum: u64 = groups.iter().map(|g| u64::from(g.count)).sum();
    if sum != u64::from(s.robots.count) {
        return fail(
            "robots.count",
            format!(
                "{} is not the sum of robots.groups' counts ({sum}): with groups, each group \
                 says how many robots it places",
                s.robots.count
            ),
        );
    }
    for (i, g) in groups.iter().enumerate() {
        let f = |key: &str| format!("robots.groups[{i}].{key}");
        if g.count == 0 {
            return fail(f("count"), "must be at least 1");
        }
        if g.max_trials >= MAX_PLACEMENT_ATTEMPTS {
            return fail(
                f("max_trials"),
                format!(
                    "{} retries exceed the limit of {MAX_PLACEMENT_ATTEMPTS} draws per robot \
                     (world::sim::limits::MAX_PLACEMENT_ATTEMPTS)",
                    g.max_trials
                ),
            );
        }
        check_draw(&f("position"), &g.position, |v| v.to_vec(), g.count, true)?;
        check_draw(
            &f("orientation"),
            &g.orientation,
            |v| vec![v],
            g.count,
            false,
        )?;
    }
    Ok(())
}

/// A light: a word for its id, a finite position over the floor (a light may hang outside
/// the walls, as ARGoS's may), an intensity that is a number and not negative (ARGoS skips a
/// light whose intensity is not above 0, so a NaN would put it out without a word).
fn check_light(i: usize, l: &LightSpec) -> Result<(), Problem> {
    let f = |key: &str| format!("arena.lights[{i}].{key}");
    let id = &l.id;
    if id.is_empty() || id.chars().any(|c| c.is_whitespace() || c.is_control()) {
        return fail(
            f("id"),
            format!("{id:?} must be a non-empty word without spaces (an ARGoS entity id)"),
        );
    }
    let named = |(field, p): Problem| (field, format!("light `{id}`: {p}"));
    for (axis, v) in ["x", "y", "z"].iter().zip(l.position) {
        finite(&f("position"), v).map_err(|(field, p)| named((field, format!("{axis}: {p}"))))?;
        if v.abs() > MAX_ARENA_COORDINATE_M {
            return fail(
                f("position"),
                format!(
                    "light `{id}`: {axis} = {v} lies more than {MAX_ARENA_COORDINATE_M} m from the origin \
                     (world::sim::limits::MAX_ARENA_COORDINATE_M)"
                ),
            );
        }
    }
    if l.position[2] < 0.0 {
        return fail(
            f("position"),
            format!("light `{id}`: z = {} lies below the floor", l.position[2]),
        );
    }
    non_negative(&f("intensity"), l.intensity).map_err(named)?;
    if l.medium.as_deref().is_some_and(|m| m.trim().is_empty()) {
        return fail(
            f("medium"),
            format!("light `{id}`: must name a medium (leave it out for none)"),
        );
    }
    Ok(())
}

/// One of a group's draws: finite numbers, a uniform's min at most its max, a gaussian's
/// deviation not negative, a grid with a point for each of the `count` robots (on the floor
/// when it is a position's, `planar`).
fn check_draw<T: Copy>(
    field: &str,
    draw: &crate::sim::scenario::Draw<T>,
    axes: impl Fn(T) -> Vec<f64>,
    count: u32,
    planar: bool,
) -> Result<(), Problem> {
    use crate::sim::scenario::Draw;
    let (a, b) = match draw {
        Draw::Uniform { min, max } => (axes(*min), axes(*max)),
        Draw::Gaussian { mean, std_dev } => (axes(*mean), axes(*std_dev)),
        Draw::Constant { values } => (axes(*values), Vec::new()),
        Draw::Grid {
            center, distances, ..
        } => (axes(*center), axes(*distances)),
    };
    if let Some(v) = a.iter().chain(&b).find(|v| !v.is_finite()) {
        return fail(field, format!("{v} is not a finite number"));
    }
    match draw {
        Draw::Uniform { .. } if a.iter().zip(&b).any(|(lo, hi)| lo > hi) => fail(
            field,
            format!("uniform: min {a:?} is not at most max {b:?}"),
        ),
        Draw::Gaussian { .. } if b.iter().any(|d| *d < 0.0) => fail(
            field,
            format!("gaussian: std_dev {b:?} must not be negative"),
        ),
        Draw::Grid { layout, .. } => {
            if layout.contains(&0) {
                return fail(
                    field,
                    format!("grid: layout {layout:?} must be 1 or more on every axis"),
                );
            }
            if planar && layout[2] != 1 {
                return fail(
                    field,
                    format!(
                        "grid: layout {layout:?} stacks robots along z: foot-bots stand on the \
                         floor, so its third value must be 1"
                    ),
                );
            }
            let points = layout.iter().map(|&l| u64::from(l)).product::<u64>();
            if points < u64::from(count) {
                return fail(
                    field,
                    format!("grid: layout {layout:?} has {points} points for {count} robots"),
                );
            }
            Ok(())
        }
        _ => Ok(()),
    }
}

/// `[lua]`: the script must be named; ids and parameter names must be usable as ARGoS uses
/// them (an entity id is a word, a parameter an XML attribute name).
fn check_lua(at: &str, lua: &crate::sim::scenario::LuaSpec) -> Result<(), Problem> {
    if lua.script.trim().is_empty() {
        return fail(format!("{at}.script"), "must name the controller script");
    }
    if lua.work_dir.as_deref().is_some_and(|w| w.trim().is_empty()) {
        return fail(
            format!("{at}.work_dir"),
            "must not be empty (leave it out for the scenario's folder)",
        );
    }
    if lua.id_prefix.is_empty()
        || lua
            .id_prefix
            .chars()
            .any(|c| c.is_whitespace() || c.is_control())
    {
        return fail(
            format!("{at}.id_prefix"),
            format!(
                "{:?} must be a non-empty word without spaces (robot.id is this prefix and the robot's number)",
                lua.id_prefix
            ),
        );
    }
    for (k, v) in &lua.params {
        let field = format!("{at}.params.{k}");
        if k.is_empty() || k.chars().any(|c| c.is_whitespace() || c.is_control()) {
            return fail(
                field,
                "a parameter name must be a non-empty word without spaces",
            );
        }
        if !matches!(
            v,
            toml::Value::String(_)
                | toml::Value::Integer(_)
                | toml::Value::Float(_)
                | toml::Value::Boolean(_)
        ) {
            return fail(
                field,
                format!(
                    "{v} must be a string, a number or a boolean: the script sees it as a string, as ARGoS gives <params> attributes"
                ),
            );
        }
    }
    Ok(())
}

pub fn validate(s: &Scenario) -> Result<(), Problem> {
    if s.name.trim().is_empty() {
        return fail(
            "name",
            "must not be empty: reports and traces say what they ran by it",
        );
    }
    positive("tick_rate", s.tick_rate)?;

    // Arena and boxes.
    let arena = rect("arena.min", "arena.max", s.arena.min, s.arena.max)?;
    for (field, corner) in [("arena.min", s.arena.min), ("arena.max", s.arena.max)] {
        if corner.iter().any(|c| c.abs() > MAX_ARENA_COORDINATE_M) {
            return fail(
                field,
                format!(
                    "{corner:?} lies more than {MAX_ARENA_COORDINATE_M} m from the origin \
                     (world::sim::limits::MAX_ARENA_COORDINATE_M)"
                ),
            );
        }
    }
    let [bottom, top] = s.arena.z;
    finite2("arena.z", s.arena.z)?;
    if bottom >= top || top.abs().max(bottom.abs()) > MAX_ARENA_COORDINATE_M {
        return fail(
            "arena.z",
            format!(
                "{:?}: the bottom must lie below the top, within {MAX_ARENA_COORDINATE_M} m of \
                 the floor (world::sim::limits::MAX_ARENA_COORDINATE_M)",
                s.arena.z
            ),
        );
    }
    at_most(
        "arena.boxes",
        s.arena.boxes.len(),
        MAX_BOXES,
        "boxes",
        "MAX_BOXES",
    )?;
    let mut names = std::collections::HashMap::new();
    for (i, b) in s.arena.boxes.iter().enumerate() {
        check_box(i, b, &arena)?;
        check_movable(
            &format!("arena.boxes[{i}]"),
            "box",
            &b.name,
            b.movable,
            b.mass,
            &s.motion,
        )?;
        if let Some(first) = names.insert(b.name.as_str(), i) {
            return fail(
                format!("arena.boxes[{i}].name"),
                format!(
                    "box `{}` is also arena.boxes[{first}]'s name: box names are unique (they \
                     name the box in every message)",
                    b.name
                ),
            );
        }
    }

    // Cylinders.
    at_most(
        "arena.cylinders",
        s.arena.cylinders.len(),
        MAX_CYLINDERS,
        "cylinders",
        "MAX_CYLINDERS",
    )?;
    let mut ids = std::collections::HashMap::new();
    for (i, c) in s.arena.cylinders.iter().enumerate() {
        check_cylinder(i, c, &arena)?;
        check_movable(
            &format!("arena.cylinders[{i}]"),
            "cylinder",
            &c.id,
            c.movable,
            c.mass,
            &s.motion,
        )?;
        if let Some(first) = ids.insert(c.id.as_str(), i) {
            return fail(
                format!("arena.cylinders[{i}].id"),
                format!(
                    "cylinder `{}` is also arena.cylinders[{first}]'s id: ids are unique (they \
                     name the cylinder in every message)",
                    c.id
                ),
            );
        }
    }

    // Lights.
    at_most(
        "arena.lights",
        s.arena.lights.len(),
        MAX_LIGHTS,
        "lights",
        "MAX_LIGHTS",
    )?;
    let mut ids = std::collections::HashMap::new();
    for (i, l) in s.arena.lights.iter().enumerate() {
        check_light(i, l)?;
        if let Some(first) = ids.insert(l.id.as_str(), i) {
            return fail(
                format!("arena.lights[{i}].id"),
                format!(
                    "light `{}` is also arena.lights[{first}]'s id: ids are unique (the light \
                     sensor adds lights up in the order of their ids)",
                    l.id
                ),
            );
        }
    }

    // Floor.
    unit_interval("floor.background", s.floor.background, "a grey level")?;
    at_most(
        "floor.rects",
        s.floor.rects.len(),
        MAX_FLOOR_RECTS,
        "painted rectangles",
        "MAX_FLOOR_RECTS",
    )?;
    for (i, r) in s.floor.rects.iter().enumerate() {
        let (lo, hi) = (
            format!("floor.rects[{i}].min"),
            format!("floor.rects[{i}].max"),
        );
        let fr = rect(&lo, &hi, r.min, r.max)?;
        inside_arena(&lo, &hi, &arena, &fr, "the painted rectangle's")?;
        unit_interval(&format!("floor.rects[{i}].grey"), r.grey, "a grey level")?;
    }
    if let Some(image) = &s.floor.image {
        if image.trim().is_empty() {
            return Err((
                "floor.image".into(),
                "an empty path: name an image file".into(),
            ));
        }
        if !s.floor.rects.is_empty() {
            return Err((
                "floor.rects".into(),
                "an image floor (`floor.image`) is the whole floor: painted rectangles would paint nothing"
                    .into(),
            ));
        }
    }

    // Robots first: targets are checked against the body radius.
    let rb = &s.robots;
    positive("robots.body_radius", rb.body_radius)?;
    positive("robots.body_height", rb.body_height)?;
    positive("robots.wheel_base", rb.wheel_base)?;
    if rb.wheel_base < MIN_WHEEL_BASE_M {
        return fail(
            "robots.wheel_base",
            format!(
                "{} m is below the smallest wheel base, {MIN_WHEEL_BASE_M} m",
                rb.wheel_base
            ),
        );
    }
    // Zero is allowed: a robot without a gripper nub.
    non_negative("robots.gripper_radius", rb.gripper_radius)?;
    if let MotionModel::Dynamics2d { iterations } = s.motion
        && !(1..=MAX_MOTION_ITERATIONS).contains(&iterations)
    {
        return fail(
            "motion.iterations",
            format!(
                "{iterations} engine steps per tick: must be 1 to {MAX_MOTION_ITERATIONS} \
                 (world::sim::limits::MAX_MOTION_ITERATIONS)"
            ),
        );
    }

    // Targets and nest: the chain study's, which another experiment may leave out.
    let chain = s.experiment == crate::experiment::ExperimentKind::Chain;
    if chain && s.targets.is_empty() {
        return fail(
            "targets",
            "at least one target is needed: completion means every target holds a robot",
        );
    }
    at_most(
        "targets",
        s.targets.len(),
        MAX_TARGETS,
        "targets",
        "MAX_TARGETS",
    )?;
    for (i, t) in s.targets.iter().enumerate() {
        let f = |key: &str| format!("targets[{i}].{key}");
        finite2(&f("centre"), t.centre)?;
        positive(&f("radius"), t.radius)?;
        unit_interval(&f("grey"), t.grey, "a grey level")?;
        let disc = Rect {
            min: [t.centre[0] - t.radius, t.centre[1] - t.radius],
            max: [t.centre[0] + t.radius, t.centre[1] + t.radius],
        };
        if !arena.contains_rect(&disc) {
            return fail(
                f("centre"),
                format!(
                    "the target disc (centre {:?}, radius {}) reaches outside the arena [{:?}, {:?}]",
                    t.centre, t.radius, arena.min, arena.max
                ),
            );
        }
        // The nearest point to the centre where a body clears a box lies body_radius minus
        // the signed distance away (boxes are convex); beyond the radius no robot centre can
        // ever be on the target, and the run could never complete.
        for b in &s.arena.boxes {
            let sd = b.geom().signed_distance(&t.centre.into());
            if rb.body_radius - sd >= t.radius {
                return fail(
                    f("centre"),
                    format!(
                        "the target at {:?} lies under box `{}`: no robot centre can reach it",
                        t.centre, b.name
                    ),
                );
            }
        }
        for c in &s.arena.cylinders {
            let sd = c.geom().signed_distance(&t.centre.into());
            if rb.body_radius - sd >= t.radius {
                return fail(
                    f("centre"),
                    format!(
                        "the target at {:?} lies under cylinder `{}`: no robot centre can reach it",
                        t.centre, c.id
                    ),
                );
            }
        }
    }

    // Nest.
    if chain || s.nest != crate::sim::scenario::NestSpec::default() {
        let nest = rect("nest.min", "nest.max", s.nest.min, s.nest.max)?;
        inside_arena("nest.min", "nest.max", &arena, &nest, "the nest's")?;
        finite2("nest.opening", s.nest.opening)?;
        if !arena.contains(s.nest.opening) {
            return fail(
                "nest.opening",
                format!("{:?} lies outside the arena", s.nest.opening),
            );
        }
    }

    // Robot count and placement.
    if rb.count == 0 {
        return fail("robots.count", "must be at least 1");
    }
    if rb.count > MAX_ROBOTS {
        return fail(
            "robots.count",
            format!(
                "{} exceeds the limit of {MAX_ROBOTS} robots a run in process holds \
                 (world::sim::limits::MAX_ROBOTS; with agent processes the limit is \
                 {MAX_AGENT_ROBOTS}, MAX_AGENT_ROBOTS)",
                rb.count
            ),
        );
    }
    if rb.placement_attempts == 0 {
        return fail(
            "robots.placement_attempts",
            "must be at least 1: every robot needs one draw",
        );
    }
    if rb.placement_attempts > MAX_PLACEMENT_ATTEMPTS {
        return fail(
            "robots.placement_attempts",
            format!(
                "{} exceeds the limit of {MAX_PLACEMENT_ATTEMPTS} draws per robot \
                 (world::sim::limits::MAX_PLACEMENT_ATTEMPTS)",
                rb.placement_attempts
            ),
        );
    }
    let (lo, hi) = ("robots.placement_min", "robots.placement_max");
    let region = rect(lo, hi, rb.placement_min, rb.placement_max)?;
    inside_arena(lo, hi, &arena, &region, "the placement region's")?;
    check_capacity(s, &region)?;
    check_groups(s)?;

    // The devices' tables, in list order, then each group's keys of its own over them.
    s.devices.check(s)?;
    for (_, k, own) in s.own_groups(&s.devices) {
        own.map_err(|(field, problem)| (format!("robots.groups[{k}].devices.{field}"), problem))?;
    }

    // Controller.
    let c = &s.controller;
    non_negative("controller.wheel_speed", c.wheel_speed)?;
    if c.wheel_speed > MAX_WHEEL_SPEED_CM_S {
        return fail(
            "controller.wheel_speed",
            format!(
                "{} cm/s exceeds the wheels' limit of {MAX_WHEEL_SPEED_CM_S} cm/s",
                c.wheel_speed
            ),
        );
    }
    unit_interval("controller.p_chain_end", c.p_chain_end, "a probability")?;
    positive("controller.d_chain", c.d_chain)?;
    // The study's controllers keep chain elements closer than they can hear each other.
    if let Some(rab) = &s.devices.range_and_bearing
        && c.d_chain >= rab.range * 100.0
    {
        return fail(
            "controller.d_chain",
            format!(
                "{} cm must be below the RAB range ({} cm)",
                c.d_chain,
                rab.range * 100.0
            ),
        );
    }
    non_negative("controller.reattach_distance", c.reattach_distance)?;
    finite("controller.turn_gain", c.turn_gain)?;
    positive("controller.wheel_base", c.wheel_base)?;
    non_negative("controller.scanner_min", c.scanner_min)?;
    finite("controller.scanner_max", c.scanner_max)?;
    if c.scanner_max <= c.scanner_min {
        return fail(
            "controller.scanner_max",
            format!(
                "{} must exceed controller.scanner_min ({}): the normalisation divides by their difference",
                c.scanner_max, c.scanner_min
            ),
        );
    }
    non_negative("controller.obstacle_gain", c.obstacle_gain)?;
    check_lean(&c.lean)?;
    if let Some(lua) = &s.lua {
        check_lua("lua", lua)?;
    }
    for (i, g) in s.robots.groups.iter().enumerate() {
        if let Some(lua) = &g.lua {
            let at = format!("robots.groups[{i}].lua");
            check_lua(&at, lua)?;
            let Some(run) = &s.lua else {
                return fail(
                    at,
                    "a group's Lua controller needs the scenario's [lua] table: the robots of \
                     a run run Lua scripts all, or the built-in controller all",
                );
            };
            if lua.engine != run.engine {
                return fail(
                    format!("{at}.engine"),
                    "every Lua controller of a run runs on the engine of [lua]",
                );
            }
        }
    }
    all_finite(s)
}

/// The lean controller's `[controller.lean]`: probabilities and weights in [0, 1], switches 0
/// or 1, and a hop count that fits its one byte.
fn check_lean(l: &protocol::LeanParams) -> Result<(), Problem> {
    use protocol::FORGOTTEN_TICKS;
    let fastest = MAX_WHEEL_SPEED_CM_S;
    if !(0.0..=fastest).contains(&l.wheel_speed) {
        return fail(
            "controller.lean.wheel_speed",
            format!(
                "{} cm/s is not in 0..={fastest} (0 keeps controller.wheel_speed)",
                l.wheel_speed
            ),
        );
    }
    for (field, v, what) in [
        ("join_probability", l.join_probability, "a probability"),
        ("crowding", l.crowding, "a weight"),
        ("outward_bias", l.outward_bias, "a weight"),
    ] {
        unit_interval(&format!("controller.lean.{field}"), v, what)?;
    }
    if !(0.0..=10_000.0).contains(&l.bridge_clearance) {
        return fail(
            "controller.lean.bridge_clearance",
            format!("{} cm is not in 0..=10000", l.bridge_clearance),
        );
    }
    for (field, v) in [
        ("nest_guidance", l.nest_guidance),
        ("lost_leave", l.lost_leave),
        ("bridge", l.bridge),
    ] {
        if v > 1 {
            return fail(
                format!("controller.lean.{field}"),
                format!("{v} is neither 0 (off) nor 1 (on)"),
            );
        }
    }
    // Counted in a u16 of the snapshot, where u16::MAX means "never heard".
    let most = u32::from(FORGOTTEN_TICKS) - 1;
    if l.bridge_memory > most {
        return fail(
            "controller.lean.bridge_memory",
            format!(
                "{} ticks is more than {most}, what the controller's counter holds",
                l.bridge_memory
            ),
        );
    }
    let max_hop = u32::from(protocol::LEAN_MAX_HOP);
    if !(2..=max_hop).contains(&l.lost_hop) {
        return fail(
            "controller.lean.lost_hop",
            format!(
                "{} is not in 2..={max_hop}: a hop count travels as one byte",
                l.lost_hop
            ),
        );
    }
    Ok(())
}

/// The checks above name a specific problem for every number they look at; this catches a
/// NaN or infinity in any number they do not (and in any field added later), by walking the
/// scenario as TOML, whose paths are the file's.
fn all_finite(s: &Scenario) -> Result<(), Problem> {
    fn walk(path: &str, v: &toml::Value) -> Result<(), Problem> {
        match v {
            toml::Value::Float(x) => finite(path, *x),
            toml::Value::Array(items) => items
                .iter()
                .enumerate()
                .try_for_each(|(i, x)| walk(&format!("{path}[{i}]"), x)),
            toml::Value::Table(t) => t.iter().try_for_each(|(k, x)| {
                let key = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                walk(&key, x)
            }),
            _ => Ok(()),
        }
    }
    match toml::Value::try_from(s) {
        Ok(v) => walk("", &v),
        Err(e) => fail("", format!("cannot be written back as TOML: {e}")),
    }
}

/// Sensors are mounted on the body, below its top: rays must be able to hit other robots.
pub(crate) fn sensor_height(field: &str, h: f64, body_height: f64) -> Result<(), Problem> {
    positive(field, h)?;
    if h >= body_height {
        return fail(
            field,
            format!(
                "{h} m must be below robots.body_height ({body_height} m): robots must block the sensor's rays"
            ),
        );
    }
    Ok(())
}

/// Refuses more robots than random placement can plausibly fit, by area: the robots' discs
/// (body plus gripper nub) against the part of the placement region no box covers.
fn check_capacity(s: &Scenario, region: &Rect) -> Result<(), Problem> {
    let rb = &s.robots;
    let w = region.max[0] - region.min[0];
    let h = region.max[1] - region.min[1];
    let boxes: Vec<BoxGeom> = s.arena.boxes.iter().map(BoxSpec::geom).collect();
    let cylinders: Vec<_> = s.arena.cylinders.iter().map(CylinderSpec::geom).collect();
    let mut free = 0usize;
    for iy in 0..AREA_SAMPLES {
        let y = region.min[1] + (iy as f64 + 0.5) / AREA_SAMPLES as f64 * h;
        for ix in 0..AREA_SAMPLES {
            let x = region.min[0] + (ix as f64 + 0.5) / AREA_SAMPLES as f64 * w;
            let p = Point::new(x, y);
            if boxes.iter().all(|b| b.signed_distance(&p) > 0.0)
                && cylinders.iter().all(|c| c.signed_distance(&p) > 0.0)
            {
                free += 1;
            }
        }
    }
    let free_area = region.area() * free as f64 / (AREA_SAMPLES * AREA_SAMPLES) as f64;
    if free == 0 {
        return fail(
            "robots.placement_min",
            "the placement region lies entirely under boxes and cylinders",
        );
    }
    let r = rb.body_radius + rb.gripper_radius;
    let needed = rb.count as f64 * std::f64::consts::PI * r * r;
    if needed > PACKING_LIMIT * free_area {
        let fits = (PACKING_LIMIT * free_area / (std::f64::consts::PI * r * r)).floor();
        return fail(
            "robots.count",
            format!(
                "{} robots do not fit in the placement region: it has {free_area:.3} m^2 free of \
                 boxes, room for about {fits} robots of radius {r} m placed at random",
                rb.count
            ),
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::sim::scenario::{DEFAULT_SCENARIO_TOML, Scenario, ScenarioError};

    const ORIGIN: &str = "test.toml";

    /// The default scenario with `from` (which must occur exactly once) replaced by `to`.
    fn edited(from: &str, to: &str) -> String {
        assert_eq!(
            DEFAULT_SCENARIO_TOML.matches(from).count(),
            1,
            "`{from}` must occur once in the default scenario"
        );
        DEFAULT_SCENARIO_TOML.replacen(from, to, 1)
    }

    fn refused(text: &str) -> ScenarioError {
        match Scenario::from_toml_str(text, ORIGIN, &[]) {
            Ok(_) => panic!("the scenario was accepted"),
            Err(e) => e,
        }
    }

    /// Refused with this field, and the message names the file, the field and `problem`.
    fn check(from: &str, to: &str, field: &str, problem: &str) {
        let e = refused(&edited(from, to));
        assert_eq!(e.field, field, "wrong field in: {e}");
        let shown = e.to_string();
        assert!(shown.contains(ORIGIN), "no file in: {shown}");
        assert!(shown.contains(field), "no field in: {shown}");
        assert!(shown.contains(problem), "no `{problem}` in: {shown}");
    }

    #[test]
    fn default_scenario_is_valid() {
        Scenario::from_toml_str(DEFAULT_SCENARIO_TOML, ORIGIN, &[]).unwrap();
    }

    #[test]
    fn unknown_key() {
        let e = refused(&edited(
            "tick_rate = 10.0",
            "tick_rate = 10.0\ntick_rat = 3.0",
        ));
        let shown = e.to_string();
        assert!(shown.contains(ORIGIN), "{shown}");
        assert!(shown.contains("tick_rat"), "{shown}");
        assert!(shown.contains("unknown field"), "{shown}");
    }

    #[test]
    fn unknown_key_in_a_box() {
        let e = refused(&edited(
            "name = \"obstacle east\"",
            "name = \"obstacle east\"\ncolour = \"red\"",
        ));
        let shown = e.to_string();
        assert!(
            shown.contains("colour") && shown.contains("unknown field"),
            "{shown}"
        );
    }

    #[test]
    fn wrong_type() {
        let e = refused(&edited("tick_rate = 10.0", "tick_rate = \"ten\""));
        let shown = e.to_string();
        assert!(shown.contains(ORIGIN), "{shown}");
        assert!(shown.contains("tick_rate"), "{shown}");
        assert!(shown.contains("invalid type"), "{shown}");
    }

    /// `[motion]`: the model by name, dynamics2d's steps per tick at its default or as
    /// given; an unknown model, a key the model does not have and a count of steps out of
    /// range are refused naming the field.
    #[test]
    fn the_motion_model_is_read_and_checked() {
        use crate::sim::motion::MotionModel;
        let at = "gripper_radius = 0.009999999776482582\n";
        let with = |table: &str| edited(at, &format!("{at}\n[motion]\n{table}\n"));
        let read = |table: &str| Scenario::from_toml_str(&with(table), ORIGIN, &[]);
        assert_eq!(Scenario::default_landmarks().motion, MotionModel::Kinematic);
        assert_eq!(
            read("model = \"kinematic\"").unwrap().motion,
            MotionModel::Kinematic
        );
        let d = read("model = \"dynamics2d\"").unwrap();
        assert_eq!(d.motion, MotionModel::Dynamics2d { iterations: 10 });
        assert_eq!(
            read("model = \"dynamics2d\"\niterations = 3")
                .unwrap()
                .motion,
            MotionModel::Dynamics2d { iterations: 3 }
        );
        // Written back as read, and the kinematic model not at all.
        let back = Scenario::from_toml_str(&d.to_toml_string(), ORIGIN, &[]).unwrap();
        assert_eq!(back, d);
        assert!(
            !Scenario::default_landmarks()
                .to_toml_string()
                .contains("motion")
        );
        for (table, says) in [
            ("model = \"chipmunk\"", "unknown variant `chipmunk`"),
            ("iterations = 3", "missing field `model`"),
            (
                "model = \"kinematic\"\niterations = 3",
                "the kinematic model takes no engine steps",
            ),
            ("model = \"dynamics2d\"\nsteps = 3", "unknown field `steps`"),
            ("model = \"dynamics2d\"\niterations = -1", "iterations"),
        ] {
            let e = read(table).unwrap_err().to_string();
            assert!(e.contains(ORIGIN) && e.contains(says), "{table}: {e}");
        }
        for n in ["0", "1001"] {
            let e = read(&format!("model = \"dynamics2d\"\niterations = {n}")).unwrap_err();
            assert_eq!(e.field, "motion.iterations", "{e}");
            assert!(e.to_string().contains("must be 1 to 1000"), "{e}");
        }
        // `--set` makes the table a kinematic file leaves out.
        let set = |o: &[&str]| {
            let o: Vec<String> = o.iter().map(|s| s.to_string()).collect();
            Scenario::from_toml_str(DEFAULT_SCENARIO_TOML, ORIGIN, &o)
        };
        assert_eq!(
            set(&["motion.model=dynamics2d", "motion.iterations=4"])
                .unwrap()
                .motion,
            MotionModel::Dynamics2d { iterations: 4 }
        );
        let e = set(&["motion.iterations=4"]).unwrap_err().to_string();
        assert!(e.contains("missing field `model`"), "{e}");
        let back = Scenario::from_toml_str(
            &d.to_toml_string(),
            ORIGIN,
            &["motion.model=kinematic".into()],
        )
        .unwrap();
        assert_eq!(back.motion, MotionModel::Kinematic);
    }

    #[test]
    fn unknown_override_key() {
        let e = Scenario::from_toml_str(DEFAULT_SCENARIO_TOML, ORIGIN, &["rab.rang=1.2".into()])
            .unwrap_err();
        assert_eq!(e.field, "rab.rang");
    }

    /// A wheel base near zero (the fuzzer found a subnormal one) would make the turn rate,
    /// and so the pose, non-finite: refused with the field named.
    #[test]
    fn a_vanishing_wheel_base_is_refused() {
        for v in ["5.792902930341e-311", "1e-9"] {
            let e = Scenario::from_toml_str(
                DEFAULT_SCENARIO_TOML,
                ORIGIN,
                &[format!("robots.wheel_base={v}")],
            )
            .unwrap_err();
            assert_eq!(e.field, "robots.wheel_base", "{e}");
        }
    }

    #[test]
    fn override_is_validated_too() {
        let e = Scenario::from_toml_str(DEFAULT_SCENARIO_TOML, ORIGIN, &["rab.range=1.2".into()])
            .unwrap_err();
        assert_eq!(e.field, "controller.d_chain", "{e}");
    }

    #[test]
    fn tick_rate() {
        check(
            "tick_rate = 10.0",
            "tick_rate = 0.0",
            "tick_rate",
            "positive",
        );
        check(
            "tick_rate = 10.0",
            "tick_rate = -10.0",
            "tick_rate",
            "positive",
        );
        check(
            "tick_rate = 10.0",
            "tick_rate = nan",
            "tick_rate",
            "positive",
        );
        check(
            "tick_rate = 10.0",
            "tick_rate = inf",
            "tick_rate",
            "positive",
        );
    }

    #[test]
    fn empty_name() {
        check("name = \"landmarks\"", "name = \" \"", "name", "empty");
    }

    #[test]
    fn arena_min_not_below_max() {
        check(
            "max = [4.0, 5.0]",
            "max = [4.0, -5.0]",
            "arena.max",
            "along y",
        );
    }

    #[test]
    fn repeated_box_name() {
        check(
            "name = \"perimeter west\"",
            "name = \"perimeter north\"",
            "arena.boxes[3].name",
            "box `perimeter north` is also arena.boxes[0]'s name",
        );
    }

    #[test]
    fn negative_box_size() {
        // Box 3 is "perimeter west".
        check(
            "centre = [-4.0, 0.0]\nsize = [0.1, 10.0]",
            "centre = [-4.0, 0.0]\nsize = [-0.1, 10.0]",
            "arena.boxes[3].size",
            "perimeter west",
        );
    }

    #[test]
    fn zero_box_height() {
        check(
            "size = [1.0, 2.0]\nyaw_deg = 0.0\nheight = 1.0",
            "size = [1.0, 2.0]\nyaw_deg = 0.0\nheight = 0.0",
            "arena.boxes[15].height",
            "positive",
        );
    }

    #[test]
    fn box_outside_arena() {
        check(
            "centre = [3.5, 1.0]",
            "centre = [13.5, 1.0]",
            "arena.boxes[15].centre",
            "outside the arena",
        );
    }

    #[test]
    fn grey_out_of_range() {
        check(
            "background = 1.0",
            "background = 1.5",
            "floor.background",
            "[0, 1]",
        );
        check(
            "grey = 0.898039275524663",
            "grey = -0.1",
            "floor.rects[0].grey",
            "[0, 1]",
        );
        check(
            "centre = [1.0, 4.5]\nradius = 0.3\ngrey = 0.0",
            "centre = [1.0, 4.5]\nradius = 0.3\ngrey = 2.0",
            "targets[2].grey",
            "[0, 1]",
        );
    }

    #[test]
    fn target_outside_arena() {
        check(
            "centre = [1.0, 4.5]",
            "centre = [1.0, 5.5]",
            "targets[2].centre",
            "outside the arena",
        );
        // Inside the arena, but the disc pokes out of it.
        check(
            "centre = [1.0, 4.5]",
            "centre = [1.0, 4.9]",
            "targets[2].centre",
            "outside the arena",
        );
    }

    #[test]
    fn target_under_a_box() {
        check(
            "centre = [3.5, 3.0]",
            "centre = [0.0, 3.0]",
            "targets[3].centre",
            "obstacle north",
        );
    }

    #[test]
    fn zero_target_radius() {
        check(
            "centre = [3.0, -4.5]\nradius = 0.3",
            "centre = [3.0, -4.5]\nradius = 0.0",
            "targets[4].radius",
            "positive",
        );
    }

    #[test]
    fn no_targets() {
        let e = Scenario::from_toml_str(DEFAULT_SCENARIO_TOML, ORIGIN, &["targets=[]".into()])
            .unwrap_err();
        assert_eq!(e.field, "targets", "{e}");
        assert!(e.to_string().contains("at least one target"), "{e}");
    }

    #[test]
    fn floor_rect_outside_arena() {
        check(
            "min = [-2.0, -5.0]\nmax = [2.0, -1.0]\ngrey",
            "min = [-20.0, -5.0]\nmax = [2.0, -1.0]\ngrey",
            "floor.rects[0].min",
            "outside the arena",
        );
    }

    #[test]
    fn nest_outside_arena() {
        check(
            "min = [-2.0, -5.0]\nmax = [2.0, -1.0]\nopening",
            "min = [-2.0, -5.0]\nmax = [2.0, 11.0]\nopening",
            "nest.max",
            "outside the arena",
        );
        check(
            "opening = [0.0, -1.0]",
            "opening = [0.0, -11.0]",
            "nest.opening",
            "outside the arena",
        );
    }

    /// An experiment that reads neither may go without targets and nest, and writes them
    /// not; the chain study needs both.
    #[test]
    fn targets_and_nest_are_the_chain_study_s() {
        let s = Scenario::default_landmarks().own_arena("bare", 10.0, [-1.0, -1.0], [1.0, 1.0]);
        s.validate().unwrap();
        let text = s.to_toml_string();
        assert!(
            !text.contains("targets") && !text.contains("[nest]"),
            "{text}"
        );
        assert_eq!(Scenario::from_toml_str(&text, "bare", &[]).unwrap(), s);
        let e =
            Scenario::from_toml_str(&text, "bare", &["experiment=\"chain\"".into()]).unwrap_err();
        assert_eq!(e.field, "targets", "{e}");
    }

    /// Groups' counts must add up, their draws be usable, a group's script go with a run of
    /// Lua controllers.
    #[test]
    fn robot_groups_are_checked() {
        use crate::sim::scenario::{Draw, RobotGroup};
        let mut s = Scenario::default_landmarks().own_arena("g", 10.0, [-2.0, -2.0], [2.0, 2.0]);
        let g = RobotGroup {
            count: 3,
            first_number: 0,
            position: Draw::Uniform {
                min: [-1.0, -1.0],
                max: [1.0, 1.0],
            },
            orientation: Draw::Constant { values: 0.0 },
            max_trials: 10,
            lua: None,
            devices: Default::default(),
        };
        s.robots.groups = vec![g.clone()];
        s.robots.count = 3;
        s.validate().unwrap();
        let refused = |s: &Scenario| s.validate().unwrap_err();
        let mut t = s.clone();
        t.robots.count = 4;
        assert_eq!(refused(&t).0, "robots.count");
        let mut t = s.clone();
        t.robots.groups[0].position = Draw::Uniform {
            min: [1.0, -1.0],
            max: [0.0, 1.0],
        };
        assert!(
            refused(&t).1.contains("not at most max"),
            "{:?}",
            refused(&t)
        );
        let mut t = s.clone();
        t.robots.groups[0].orientation = Draw::Gaussian {
            mean: 0.0,
            std_dev: -1.0,
        };
        assert_eq!(refused(&t).0, "robots.groups[0].orientation");
        for (layout, words) in [
            ([1, 2, 1], "2 points for 3 robots"),
            ([3, 1, 2], "stacks robots along z"),
            ([3, 0, 1], "1 or more"),
        ] {
            let mut t = s.clone();
            t.robots.groups[0].position = Draw::Grid {
                center: [0.0, 0.0],
                distances: [0.5, 0.5],
                layout,
            };
            let (field, problem) = refused(&t);
            assert!(
                field == "robots.groups[0].position" && problem.contains(words),
                "{problem}"
            );
        }
        let mut t = s.clone();
        t.robots.groups[0].max_trials = crate::sim::limits::MAX_PLACEMENT_ATTEMPTS;
        assert_eq!(refused(&t).0, "robots.groups[0].max_trials");
        let mut t = s.clone();
        t.robots.groups[0].lua = Some(crate::sim::scenario::LuaSpec {
            script: "a.lua".into(),
            work_dir: None,
            id_prefix: "fb".into(),
            params: Default::default(),
            engine: Default::default(),
        });
        assert!(refused(&t).1.contains("[lua] table"), "{:?}", refused(&t));
        // Written and read back with its groups.
        let back = Scenario::from_toml_str(&s.to_toml_string(), "g", &[]).unwrap();
        assert_eq!(back, s);
    }

    /// A group's devices' own keys are refused, naming the field, when no device has the
    /// table, the scenario does not declare it, the key is not one robots may have of their
    /// own, or the device refuses the value; the accepted ones write back as they were read.
    #[test]
    fn a_group_s_own_device_keys_are_checked() {
        use crate::sim::scenario::{Draw, RobotGroup};
        let mut s = Scenario::default_landmarks().own_arena("g", 10.0, [-2.0, -2.0], [2.0, 2.0]);
        let group = |devices: &str| RobotGroup {
            count: 2,
            first_number: 0,
            position: Draw::Uniform {
                min: [-1.0, -1.0],
                max: [1.0, 1.0],
            },
            orientation: Draw::Constant { values: 0.0 },
            max_trials: 10,
            lua: None,
            devices: toml::from_str(devices).unwrap(),
        };
        s.robots.groups = vec![group(""), group("rab = { range = 0.5, data_size = 4 }")];
        s.robots.count = 4;
        s.validate().unwrap();
        let back = Scenario::from_toml_str(&s.to_toml_string(), "g", &[]).unwrap();
        assert_eq!(back, s);
        for (devices, field, words) in [
            (
                "nothing = { a = 1 }",
                "robots.groups[1].devices.nothing",
                "no device",
            ),
            (
                "camera = { aperture_deg = 80.0 }",
                "robots.groups[1].devices.camera",
                "no [camera] table",
            ),
            (
                "rab = { height = 0.2 }",
                "robots.groups[1].devices.rab.height",
                "not a key robots may have",
            ),
            (
                "proximity = { noise_level = 0.1 }",
                "robots.groups[1].devices.proximity.noise_level",
                "none of its keys differ",
            ),
            (
                "rab = { data_size = 11 }",
                "robots.groups[1].devices.rab.data_size",
                "at most 10",
            ),
            (
                "rab = { range = -1.0 }",
                "robots.groups[1].devices.rab.range",
                "positive",
            ),
            (
                "rab = { range = \"far\" }",
                "robots.groups[1].devices.rab.range",
                "invalid type",
            ),
            ("rab = 3", "robots.groups[1].devices.rab", "must be a table"),
        ] {
            let mut t = s.clone();
            t.robots.groups[1] = group(devices);
            let (f, problem) = t.validate().unwrap_err();
            assert_eq!(f, field, "{devices}: {problem}");
            assert!(problem.contains(words), "{devices}: {problem}");
        }
    }

    #[test]
    fn robot_count_zero() {
        check("count = 50", "count = 0", "robots.count", "at least 1");
    }

    #[test]
    fn too_many_robots() {
        check("count = 50", "count = 1000", "robots.count", "do not fit");
    }

    #[test]
    fn placement_region_outside_arena() {
        check(
            "placement_max = [2.0, -1.0]",
            "placement_max = [2.0, 6.0]",
            "robots.placement_max",
            "outside the arena",
        );
        check(
            "placement_max = [2.0, -1.0]",
            "placement_max = [-3.0, -1.0]",
            "robots.placement_max",
            "must exceed robots.placement_min along x",
        );
        check(
            "placement_min = [-2.0, -5.0]",
            "placement_min = [-2.0, -5.5]",
            "robots.placement_min",
            "outside the arena",
        );
    }

    #[test]
    fn negative_body_radius() {
        check(
            "body_radius = 0.0850367546081543",
            "body_radius = -0.085",
            "robots.body_radius",
            "positive",
        );
    }

    #[test]
    fn zero_placement_attempts() {
        check(
            "placement_attempts = 1000",
            "placement_attempts = 0",
            "robots.placement_attempts",
            "at least 1",
        );
    }

    #[test]
    fn proximity_count() {
        check("count = 24", "count = 8", "proximity.count", "24");
    }

    #[test]
    fn sensor_above_the_body() {
        check(
            "height = 0.06",
            "height = 0.5",
            "proximity.height",
            "body_height",
        );
    }

    #[test]
    fn readings_per_ray() {
        check(
            "readings_per_ray = 6",
            "readings_per_ray = 7",
            "scanner.readings_per_ray",
            "1..=6",
        );
        check(
            "readings_per_ray = 6",
            "readings_per_ray = 0",
            "scanner.readings_per_ray",
            "1..=6",
        );
    }

    #[test]
    fn scanner_long_min() {
        check(
            "long_min = 0.11999999731779099",
            "long_min = 2.0",
            "scanner.long_min",
            "long_range",
        );
    }

    #[test]
    fn ground_sensor_outside_body() {
        check(
            "offsets = [[0.063, 0.0116],",
            "offsets = [[0.63, 0.0116],",
            "ground.offsets[0]",
            "outside the body",
        );
    }

    #[test]
    fn probability_out_of_range() {
        check(
            "p_chain_end = 0.05",
            "p_chain_end = 1.05",
            "controller.p_chain_end",
            "[0, 1]",
        );
    }

    #[test]
    fn d_chain_not_below_rab_range() {
        check(
            "d_chain = 130.0",
            "d_chain = 150.0",
            "controller.d_chain",
            "below the RAB range",
        );
    }

    #[test]
    fn zero_rab_range() {
        check("range = 1.5", "range = 0.0", "rab.range", "positive");
    }

    #[test]
    fn scanner_normalisation_range() {
        check(
            "scanner_max = 150.0",
            "scanner_max = 4.0",
            "controller.scanner_max",
            "scanner_min",
        );
    }

    fn overridden(overrides: &[&str]) -> ScenarioError {
        let overrides: Vec<String> = overrides.iter().map(|o| o.to_string()).collect();
        Scenario::from_toml_str(DEFAULT_SCENARIO_TOML, ORIGIN, &overrides).unwrap_err()
    }

    /// Refused for `field`, naming the file, the field and every one of `words`.
    fn says(e: &ScenarioError, field: &str, words: &[&str]) {
        assert_eq!(e.field, field, "wrong field in: {e}");
        let shown = e.to_string();
        assert!(shown.contains(ORIGIN) && shown.contains(field), "{shown}");
        for w in words {
            assert!(shown.contains(w), "no `{w}` in: {shown}");
        }
    }

    /// An arena whose area overflows to infinity is refused by validation, before the
    /// contact grid could ask for 103 GB.
    #[test]
    fn arena_beyond_the_coordinate_limit() {
        let e = refused(&edited(
            "min = [-4.0, -5.0]\nmax = [4.0, 5.0]",
            "min = [-1e300, -1e300]\nmax = [1e300, 1e300]",
        ));
        says(
            &e,
            "arena.min",
            &["1e300", "1000 m", "MAX_ARENA_COORDINATE_M"],
        );
        let e = overridden(&["arena.max=[5.0, 1000.5]"]);
        says(&e, "arena.max", &["1000.5", "1000 m"]);
    }

    #[test]
    fn a_negative_bridge_clearance_is_refused_by_name() {
        let e = overridden(&["controller.lean.bridge_clearance=-5.0"]);
        says(&e, "controller.lean.bridge_clearance", &["-5", "0..=10000"]);
    }

    #[test]
    fn robot_count_over_the_limit() {
        let e = overridden(&["robots.count=200001"]);
        says(
            &e,
            "robots.count",
            &["200001", "limit of 200000", "in process", "MAX_ROBOTS"],
        );
        let e = overridden(&["robots.count=4000000000"]);
        says(&e, "robots.count", &["4000000000", "limit of 200000"]);
    }

    #[test]
    fn placement_attempts_over_the_limit() {
        let e = overridden(&["robots.placement_attempts=100001"]);
        says(
            &e,
            "robots.placement_attempts",
            &["100001", "limit of 100000"],
        );
    }

    /// The default scenario with these `[[arena.cylinders]]` entries.
    fn with_cylinders(entries: &[&str]) -> String {
        let mut text = DEFAULT_SCENARIO_TOML.to_string();
        for e in entries {
            text.push_str(&format!("\n[[arena.cylinders]]\n{e}\n"));
        }
        text
    }

    #[test]
    fn bad_cylinders_are_refused_by_name() {
        let ok = "id = \"c\"\ncentre = [0.0, 3.0]\nradius = 0.1\nheight = 0.5";
        let s = Scenario::from_toml_str(&with_cylinders(&[ok]), ORIGIN, &[]).unwrap();
        assert_eq!(s.arena.cylinders.len(), 1);
        for (from, to, field, words) in [
            (
                "radius = 0.1",
                "radius = 0.0",
                "arena.cylinders[0].radius",
                &["cylinder `c`", "positive"][..],
            ),
            (
                "radius = 0.1",
                "radius = nan",
                "arena.cylinders[0].radius",
                &["cylinder `c`"][..],
            ),
            (
                "height = 0.5",
                "height = -1.0",
                "arena.cylinders[0].height",
                &["positive"][..],
            ),
            (
                "centre = [0.0, 3.0]",
                "centre = [nan, 3.0]",
                "arena.cylinders[0].centre",
                &["finite"][..],
            ),
            (
                "centre = [0.0, 3.0]",
                "centre = [0.0, 30.0]",
                "arena.cylinders[0].centre",
                &["outside the arena"][..],
            ),
            (
                "id = \"c\"",
                "id = \"a c\"",
                "arena.cylinders[0].id",
                &["without spaces"][..],
            ),
            (
                "radius = 0.1",
                "radius = 1e9",
                "arena.cylinders[0].radius",
                &["MAX_BOX_SIZE_M"][..],
            ),
        ] {
            let e = refused(&with_cylinders(&[&ok.replace(from, to)]));
            says(&e, field, words);
        }
        let e = refused(&with_cylinders(&[ok, ok]));
        says(
            &e,
            "arena.cylinders[1].id",
            &["also arena.cylinders[0]'s id"],
        );
        let e = refused(&many(
            "arena.cylinders",
            ok,
            crate::sim::limits::MAX_CYLINDERS + 1,
        ));
        says(
            &e,
            "arena.cylinders",
            &["1025 cylinders", "limit of 1024", "MAX_CYLINDERS"],
        );
    }

    #[test]
    fn bad_movable_bodies_are_refused_by_key() {
        let cyl = "id = \"c\"\ncentre = [0.0, 3.0]\nradius = 0.1\nheight = 0.5\nmovable = true";
        let dynamics = "\n[motion]\nmodel = \"dynamics2d\"\n";
        let with = |entry: &str| format!("{}{dynamics}", with_cylinders(&[entry]));
        let ok = format!("{cyl}\nmass = 0.1");
        let s = Scenario::from_toml_str(&with(&ok), ORIGIN, &[]).unwrap();
        assert!(s.arena.cylinders[0].movable);
        assert_eq!(s.arena.cylinders[0].mass(), 0.1);
        for (mass, words) in [
            ("nan", &["cylinder `c`", "positive, finite mass"][..]),
            ("-1.0", &["positive"][..]),
            ("0.0", &["positive"][..]),
            ("inf", &["finite"][..]),
        ] {
            let e = refused(&with(&format!("{cyl}\nmass = {mass}")));
            says(&e, "arena.cylinders[0].mass", words);
        }
        let e = refused(&with(&ok.replace("movable = true", "movable = false")));
        says(&e, "arena.cylinders[0].mass", &["movable = true"]);
        let e = refused(&with_cylinders(&[&ok]));
        says(
            &e,
            "arena.cylinders[0].movable",
            &["kinematic model cannot push", "dynamics2d"],
        );
        let b = "name = \"b\"\ncentre = [0.0, 3.0]\nsize = [0.2, 0.2]\nheight = 0.2\nmovable = true\nmass = -2.0";
        let text = format!("{DEFAULT_SCENARIO_TOML}\n[[arena.boxes]]\n{b}\n{dynamics}");
        let last = format!(
            "arena.boxes[{}].mass",
            Scenario::default_landmarks().arena.boxes.len()
        );
        says(&refused(&text), &last, &["box `b`", "positive"]);
    }

    fn many(table: &str, entry: &str, n: usize) -> String {
        let mut text = DEFAULT_SCENARIO_TOML.to_string();
        for _ in 0..n {
            text.push_str(&format!("\n[[{table}]]\n{entry}\n"));
        }
        text
    }

    #[test]
    fn too_many_boxes_rects_or_targets() {
        let e = refused(&many(
            "arena.boxes",
            "name = \"b\"\ncentre = [0.0, 0.0]\nsize = [0.1, 0.1]\nheight = 0.5",
            crate::sim::limits::MAX_BOXES,
        ));
        says(
            &e,
            "arena.boxes",
            &["1041 boxes", "limit of 1024", "MAX_BOXES"],
        );
        let e = refused(&many(
            "floor.rects",
            "name = \"r\"\nmin = [0.0, 0.0]\nmax = [0.1, 0.1]\ngrey = 0.5",
            crate::sim::limits::MAX_FLOOR_RECTS,
        ));
        says(
            &e,
            "floor.rects",
            &["1025 painted rectangles", "limit of 1024"],
        );
        let e = refused(&many(
            "targets",
            "centre = [0.0, 3.0]\nradius = 0.3",
            crate::sim::limits::MAX_TARGETS,
        ));
        says(&e, "targets", &["261 targets", "limit of 256"]);
    }

    #[test]
    fn box_larger_than_the_largest_arena() {
        let e = overridden(&[
            "arena.boxes=[{name = \"slab\", centre = [0.0, 0.0], size = [1e9, 1.0], height = 1.0}]",
        ]);
        says(&e, "arena.boxes[0].size", &["slab", "1000000000", "2000 m"]);
    }

    #[test]
    fn huge_rab_range() {
        let e = overridden(&["rab.range=1e307"]);
        says(&e, "rab.range", &["too large"]);
    }

    /// Numbers the named checks do not look at are still held to be finite.
    #[test]
    fn non_finite_anywhere() {
        let mut s = Scenario::default_landmarks();
        s.devices.proximity.as_mut().unwrap().first_angle_deg = f64::NAN;
        let (field, problem) = super::all_finite(&s).unwrap_err();
        assert_eq!(field, "proximity.first_angle_deg");
        assert!(
            problem.contains("finite") && problem.contains("NaN"),
            "{problem}"
        );
        for (o, field) in [
            (
                "ground.offsets=[[0.06, 0.0116], [0.0116, 0.06], [-0.06, -0.0116], [0.0, nan]]",
                "ground.offsets[3]",
            ),
            (
                "arena.boxes=[{name = \"b\", centre = [0.0, 0.0], size = [1.0, 1.0], yaw_deg = inf, height = 1.0}]",
                "arena.boxes[0].yaw_deg",
            ),
            ("nest.opening=[-inf, 0.0]", "nest.opening"),
            ("proximity.spacing_deg=nan", "proximity.spacing_deg"),
        ] {
            let e = overridden(&[o]);
            says(&e, field, &["finite"]);
        }
    }

    #[test]
    fn wheel_speed_above_limit() {
        check(
            "wheel_speed = 10.0",
            "wheel_speed = 1000.0",
            "controller.wheel_speed",
            "limit",
        );
    }

    /// The default scenario with `[light]` and these `[[arena.lights]]` (TOML text).
    fn with_lights(lights: &str) -> String {
        format!("{DEFAULT_SCENARIO_TOML}\n[light]\n\n{lights}")
    }

    const LAMP: &str = "[[arena.lights]]\nid = \"lamp\"\nposition = [0.0, -3.0, 0.5]\n\
                        colour = [255, 255, 0]\nintensity = 1.0\n";

    #[test]
    fn a_light_loads_and_writes_back() {
        let s = Scenario::from_toml_str(&with_lights(LAMP), ORIGIN, &[]).unwrap();
        assert_eq!(s.arena.lights.len(), 1);
        assert!(s.devices.light.is_some());
        let back = Scenario::from_toml_str(&s.to_toml_string(), ORIGIN, &[]).unwrap();
        assert_eq!(back, s);
        // A scenario without lights writes none.
        let plain = Scenario::default_landmarks();
        assert!(!plain.to_toml_string().contains("lights"));
    }

    /// Each bad light is refused naming the file, the light's field and the light.
    #[test]
    fn bad_lights_are_refused_naming_the_field() {
        for (from, to, field, problem) in [
            (
                "intensity = 1.0",
                "intensity = nan",
                "arena.lights[0].intensity",
                "light `lamp`: must be a finite number >= 0, got NaN",
            ),
            (
                "intensity = 1.0",
                "intensity = -2.0",
                "arena.lights[0].intensity",
                "got -2",
            ),
            (
                "[0.0, -3.0, 0.5]",
                "[0.0, inf, 0.5]",
                "arena.lights[0].position",
                "light `lamp`: y: must be a finite number",
            ),
            (
                "[0.0, -3.0, 0.5]",
                "[0.0, -3.0, -0.5]",
                "arena.lights[0].position",
                "lies below the floor",
            ),
            (
                "id = \"lamp\"",
                "id = \"a lamp\"",
                "arena.lights[0].id",
                "without spaces",
            ),
        ] {
            let e = Scenario::from_toml_str(&with_lights(&LAMP.replace(from, to)), ORIGIN, &[])
                .unwrap_err();
            assert_eq!(e.field, field, "{e}");
            let shown = e.to_string();
            assert!(shown.contains(ORIGIN) && shown.contains(problem), "{shown}");
        }
        let e = Scenario::from_toml_str(&with_lights(&format!("{LAMP}\n{LAMP}")), ORIGIN, &[])
            .unwrap_err();
        assert_eq!(e.field, "arena.lights[1].id", "{e}");
        assert!(
            e.to_string().contains("is also arena.lights[0]'s id"),
            "{e}"
        );
        // A colour out of range or an unknown key: serde's error, with the line.
        let e = Scenario::from_toml_str(
            &with_lights(&LAMP.replace("255, 255, 0", "256, 0, 0")),
            ORIGIN,
            &[],
        )
        .unwrap_err();
        assert!(e.to_string().contains("line"), "{e}");
    }
}
