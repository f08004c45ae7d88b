//! How the wheels move the bodies, and the contact model.
//!
//! A scenario chooses the motion model (`[motion]`, [`MotionModel`]): the kinematic one, which
//! every built-in scenario uses, or ARGoS's dynamics2d foot-bot (`dynamics2d`), which the
//! ARGoS importer and the golden cases choose. Both move a robot along a path over the tick,
//! and the contact model below cuts that path short the same way for both.
//!
//! # Kinematics
//!
//! Wheel speeds arrive in cm/s; v = (l + r) / 2 and omega = (r - l) / wheel_base after
//! converting to m/s, held constant for one tick of dt = 1 / tick_rate. The pose is integrated
//! exactly along the arc this describes, not by Euler or midpoint steps: the chord has length
//! v dt sinc(omega dt / 2) and points along yaw + omega dt / 2. Exact integration makes the
//! result independent of how a tick is subdivided, so a move cut short at contact lies on
//! the same path as the move that was not; the sinc form stays accurate as omega goes to 0,
//! where the textbook v / omega form cancels catastrophically. Yaw is wrapped into [-pi, pi]
//! only when it leaves that interval, so a robot that does not turn keeps its yaw bits.
//!
//! # Dynamics2d
//!
//! ARGoS's engine drags the body after the wheels' velocity through force-limited joints,
//! in `iterations` steps per tick ([`dynamics2d`]): the body carries a velocity from tick to
//! tick, lags a change of command, and its path over a tick is the steps' straight pieces. The
//! mover runs the tick step by step for every body ([`contacts`]): a body that touches nothing
//! takes the closed form, one that touches something Chipmunk's solve of its contacts and
//! joints. The velocity goes into the digest; a kinematic run adds nothing to it. The yaw is
//! Chipmunk's angle: made from the placed yaw as ARGoS makes a body's, in (-pi, pi], when the
//! model first sees the body, and never wrapped after, so that the orientation the
//! positioning sensor reads turns past pi with the sign ARGoS's has.
//!
//! # Contact
//!
//! This is the kinematic model's. The reference ran a 2D rigid-body engine in which robots push each other a little; SPEC
//! section 2 accepts a kinematic model that stops a robot at contact, and this is one. A
//! robot's footprint is its body disc (radius R) plus the gripper nub (the disc of
//! `gripper_radius` at (R, 0) in the robot frame), since the nub is solid for rays and must
//! be solid for bodies too, or a nub could poke into a wall that the proximity sensors then
//! read from inside. Obstacles are the scenario's boxes and cylinders (their height does not
//! matter: every one stands on the floor, and dynamics2d's bodies collide in the plane), the
//! other solid bodies
//! (alive or failed inert; removed ones are gone), and the arena's rectangle, which keeps
//! every robot on the floor even in a scenario without perimeter walls.
//!
//! Robots move one at a time in id order, each against the others' already updated poses,
//! so no two moves can conflict and no global solver is needed. A robot first tries its full
//! path. If the end pose overlaps something, it moves the largest fraction of the path that is
//! free, found by a fixed number of bisection steps (so the result is a pure function of the
//! inputs, bit for bit), and then tries the rest of its rotation on the spot, again bisected:
//! a robot pressed against a wall can still turn away from it, which the controller relies
//! on to escape. There is no sliding: a robot that grazes a wall stops there until it turns.
//! Long moves are checked at sub-steps no longer than R / 2, so nothing can be jumped over.
//!
//! Every accepted pose is checked, never assumed, so bodies never interpenetrate. Poses
//! handed in by hand (`World::with_poses`) may already overlap something; such an overlap is
//! tolerated as long as a move does not deepen it, otherwise the robot could never move
//! again.
//!
//! Robot-robot checks go through a uniform grid of cells at least one footprint diameter
//! wide, so a check looks at the 3 x 3 cells around the robot and a tick costs time linear in
//! the number of robots.

pub mod contacts;
pub mod dynamics2d;

use crate::sim::arena::{Arena, Layout};
use crate::sim::body::{Body, Pose};
use crate::sim::geometry::{BoxGeom, BoxIndex, CylinderGeom, Point, RobotGrid, direction, heading};
use crate::sim::scenario::Scenario;
use dynamics2d::{Steps, Velocity};
use serde::{Deserialize, Serialize};

/// How the wheels move the bodies: a scenario's `[motion]` table. A file without one is
/// kinematic, as every scenario was before the choice existed, and a kinematic scenario
/// writes no table, so its text and digests stay as they were.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "model", try_from = "MotionTable")]
pub enum MotionModel {
    /// The wheels' speeds held for the tick, integrated exactly along the arc.
    #[default]
    #[serde(rename = "kinematic")]
    Kinematic,
    /// ARGoS's dynamics2d foot-bot ([`dynamics2d`]): `iterations` engine steps per tick, 10
    /// unless the table says (ARGoS's default when its `<dynamics2d>` says nothing).
    #[serde(rename = "dynamics2d")]
    Dynamics2d { iterations: u32 },
}

/// `[motion]` as a file writes it: the model's name and the keys any model may have, which
/// [`MotionModel`] takes only where they mean something.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MotionTable {
    model: ModelName,
    iterations: Option<u32>,
}

#[derive(Deserialize)]
#[serde(rename_all = "lowercase")]
enum ModelName {
    Kinematic,
    Dynamics2d,
}

impl TryFrom<MotionTable> for MotionModel {
    type Error = String;

    fn try_from(t: MotionTable) -> Result<MotionModel, String> {
        match (t.model, t.iterations) {
            (ModelName::Kinematic, Some(_)) => Err(
                "`iterations` is the dynamics2d model's: the kinematic model takes no engine steps"
                    .into(),
            ),
            (ModelName::Kinematic, None) => Ok(MotionModel::Kinematic),
            (ModelName::Dynamics2d, n) => Ok(MotionModel::Dynamics2d {
                iterations: n.unwrap_or(dynamics2d::DEFAULT_ITERATIONS),
            }),
        }
    }
}

impl MotionModel {
    pub fn is_default(&self) -> bool {
        *self == MotionModel::Kinematic
    }
}

/// Bisection steps when a move is cut short: 2^-32 of a sub-step of at most R / 2 leaves a
/// gap to the obstacle below 1e-11 m.
const BISECTION_STEPS: u32 = 32;

/// Upper bound on the sub-steps of one move, so an absurd scenario (huge speed, low tick
/// rate) costs bounded time per robot.
const MAX_SUBSTEPS: u32 = 4096;

/// How far beyond a footprint's reach the box index lists every box: a move whose travel
/// bound stays within it looks only at its cell's boxes, a longer one at every box.
/// A robot at 100 cm/s (the wheels' limit) at 10 ticks per second travels 0.1 m and swings
/// its nub by less than 0.13 m.
const BOX_LOOKAHEAD: f64 = 0.25;

/// Where a robot's solid parts are: the body disc and the gripper nub.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Footprint {
    pub body: Point,
    pub nub: Point,
}

/// The contact geometry shared by motion and placement: robot shape, boxes and floor.
#[derive(Clone, Debug)]
pub(crate) struct Contact {
    pub radius: f64,
    pub gripper: f64,
    pub boxes: BoxIndex,
    /// The arena's cylinders, every one checked (they are few).
    pub cylinders: Vec<CylinderGeom>,
    pub min: Point,
    pub max: Point,
}

impl Contact {
    pub(crate) fn new(scenario: &Scenario, arena: &Arena) -> Contact {
        let robots = &scenario.robots;
        Contact::with_shape(robots.body_radius, robots.gripper_radius, arena)
    }

    fn with_shape(radius: f64, gripper: f64, arena: &Arena) -> Contact {
        Contact {
            radius,
            gripper,
            boxes: arena.box_index(radius + gripper + BOX_LOOKAHEAD),
            cylinders: arena.cylinders.clone(),
            min: arena.min.into(),
            max: arena.max.into(),
        }
    }

    /// Farthest a footprint reaches from the robot's centre.
    pub(crate) fn reach(&self) -> f64 {
        self.radius + self.gripper
    }

    pub(crate) fn footprint(&self, p: &Pose) -> Footprint {
        let body = p.centre();
        Footprint {
            body,
            nub: body + direction(&heading(p.yaw)) * self.radius,
        }
    }

    /// How far the footprint stays inside the floor rectangle (negative when it pokes out).
    pub(crate) fn floor_clearance(&self, f: &Footprint) -> f64 {
        let inside = |p: &Point, r: f64| {
            (p.x - r - self.min.x)
                .min(self.max.x - p.x - r)
                .min(p.y - r - self.min.y)
                .min(self.max.y - p.y - r)
        };
        inside(&f.body, self.radius).min(inside(&f.nub, self.gripper))
    }

    pub(crate) fn box_clearance(&self, f: &Footprint, k: usize) -> f64 {
        let b: &BoxGeom = &self.boxes.geoms[k];
        b.disc_clearance(&f.body, self.radius)
            .min(b.disc_clearance(&f.nub, self.gripper))
    }

    pub(crate) fn cylinder_clearance(&self, f: &Footprint, k: usize) -> f64 {
        let c = &self.cylinders[k];
        c.disc_clearance(&f.body, self.radius)
            .min(c.disc_clearance(&f.nub, self.gripper))
    }

    /// Whether the footprint is clear of every box and cylinder.
    pub(crate) fn clear_of_obstacles(&self, f: &Footprint) -> bool {
        (0..self.boxes.geoms.len()).all(|k| self.box_clearance(f, k) >= 0.0)
            && (0..self.cylinders.len()).all(|k| self.cylinder_clearance(f, k) >= 0.0)
    }

    /// Clearance between two robots' footprints.
    pub(crate) fn robot_clearance(&self, a: &Footprint, b: &Footprint) -> f64 {
        let d = |p: Point, q: Point| (p.x - q.x).hypot(p.y - q.y);
        let (r, g) = (self.radius, self.gripper);
        (d(a.body, b.body) - 2.0 * r)
            .min(d(a.body, b.nub) - r - g)
            .min(d(a.nub, b.body) - g - r)
            .min(d(a.nub, b.nub) - 2.0 * g)
    }

    /// A grid over the floor in which any two footprints that can touch lie in
    /// neighbouring cells.
    pub(crate) fn grid(&self) -> RobotGrid {
        RobotGrid::new(self.min, self.max, 2.0 * self.reach())
    }
}

/// The pose reached from `p` after `t` seconds at speed `v` (m/s) and turn rate `w` (rad/s),
/// integrated exactly along the arc.
pub fn arc(p: Pose, v: f64, w: f64, t: f64) -> Pose {
    let turn = w * t;
    let half = 0.5 * turn;
    let chord = v * t * sinc(half);
    let (s, c) = (p.yaw + half).sin_cos();
    Pose {
        x: p.x + chord * c,
        y: p.y + chord * s,
        yaw: p.yaw + turn,
    }
}

/// sin(x) / x, by its series near 0 where the quotient loses digits.
fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-4 {
        let x2 = x * x;
        1.0 - x2 / 6.0 + x2 * x2 / 120.0
    } else {
        x.sin() / x
    }
}

/// Slack added to a move's travel bound when picking the obstacles it could reach, far
/// above any rounding in the clearance arithmetic.
const CANDIDATE_SLACK: f64 = 1e-6;

/// Where a robot would go in a tick were nothing in its way, as a path from its start
/// (`at(0)`) to its end (`at(1)`): the kinematic arc of speed `v` (m/s) and turn rate `w`
/// (rad/s) for `dt` seconds.
struct Path {
    start: Pose,
    v: f64,
    w: f64,
    dt: f64,
}

impl Path {
    fn at(&self, s: f64) -> Pose {
        arc(self.start, self.v, self.w, self.dt * s)
    }

    /// How far the centre runs plus how far a point `radius` from it swings: no point of
    /// the footprint within `radius` of the centre moves further along the path.
    fn travel(&self, radius: f64) -> f64 {
        let Path { v, w, dt, .. } = *self;
        v.abs() * dt + radius * w.abs() * dt
    }

    /// The travel the contact checks are spaced by, for a footprint's `reach`, as it always
    /// was computed, which decides the sub-steps' count bit for bit.
    fn checked_travel(&self, reach: f64) -> f64 {
        let Path { v, w, dt, .. } = *self;
        v.abs() * dt + w.abs() * dt * reach
    }

    /// The yaw the path ends at, and whether it turns at all.
    fn end_yaw(&self) -> (f64, bool) {
        (self.start.yaw + self.w * self.dt, self.w != 0.0)
    }
}

pub struct Mover {
    wheel_base: f64,
    dt: f64,
    /// Dynamics2d's steps, `None` for the kinematic model.
    steps: Option<Steps>,
    /// Each body's velocity under dynamics2d (empty under the kinematic model): the state
    /// the model carries from tick to tick, beside the bodies' poses.
    velocities: Vec<Velocity>,
    radius: f64,
    gripper: f64,
    contact: Option<Contact>,
    /// What `contact` was compiled from, to notice a box added or moved between ticks.
    layout: Layout,
    grid: Option<RobotGrid>,
    /// Each body's footprint, and the pose it was computed from: a body that did not move
    /// since the last tick keeps its footprint, without a new sine and cosine.
    footprints: Vec<Footprint>,
    footprint_poses: Vec<Pose>,
    /// The obstacles one move keeps, reused from robot to robot.
    near_boxes: Vec<Kept>,
    near_cylinders: Vec<Kept>,
    near_robots: Vec<Kept>,
    /// Dynamics2d's contacts ([`contacts`]).
    solver: contacts::Solver,
    /// The movable boxes and cylinders under dynamics2d, in the arena's order (boxes, then
    /// cylinders), and which of the arena's boxes and cylinders they are.
    mobiles: Vec<contacts::Mobile>,
    movable_boxes: Vec<bool>,
    movable_cylinders: Vec<bool>,
}

impl Mover {
    pub fn new(scenario: &Scenario) -> Mover {
        let steps = match scenario.motion {
            MotionModel::Kinematic => None,
            MotionModel::Dynamics2d { iterations } => Some(Steps::new(iterations, scenario.dt())),
        };
        Mover {
            wheel_base: scenario.robots.wheel_base,
            dt: scenario.dt(),
            steps,
            velocities: Vec::new(),
            radius: scenario.robots.body_radius,
            gripper: scenario.robots.gripper_radius,
            contact: None,
            layout: Layout::default(),
            grid: None,
            footprints: Vec::new(),
            footprint_poses: Vec::new(),
            near_boxes: Vec::new(),
            near_cylinders: Vec::new(),
            near_robots: Vec::new(),
            solver: contacts::Solver::default(),
            mobiles: Vec::new(),
            movable_boxes: Vec::new(),
            movable_cylinders: Vec::new(),
        }
        .with_movables(scenario)
    }

    /// The scenario's movable boxes and cylinders as the engine makes them, at the file's
    /// poses, at rest. Only dynamics2d pushes them: validation refuses one under the
    /// kinematic model.
    fn with_movables(mut self, scenario: &Scenario) -> Mover {
        if self.steps.is_none() {
            return self;
        }
        let arena = &scenario.arena;
        for (k, b) in arena.boxes.iter().enumerate() {
            if b.movable {
                self.mobiles.push(contacts::Mobile::boxed(
                    k as u32,
                    b.centre.into(),
                    b.yaw(),
                    b.half_extents().into(),
                    b.height,
                    b.mass(),
                ));
            }
        }
        for (k, c) in arena.cylinders.iter().enumerate() {
            if c.movable {
                self.mobiles.push(contacts::Mobile::cylinder(
                    k as u32,
                    c.centre.into(),
                    0.0,
                    c.radius,
                    c.height,
                    c.mass(),
                ));
            }
        }
        self.movable_boxes = arena.boxes.iter().map(|b| b.movable).collect();
        self.movable_cylinders = arena.cylinders.iter().map(|c| c.movable).collect();
        self
    }

    /// Writes the movable bodies' poses into the arena, the one place every sensor and the
    /// next tick's contacts read a box's or cylinder's pose from (a moved box also moves the
    /// box indexes built from it, which notice the change). Nothing without movable bodies.
    pub fn place(&self, arena: &mut Arena) {
        for m in &self.mobiles {
            match (m.other, m.solid) {
                (contacts::Other::Box(k), _) => {
                    if let Some(b) = arena.boxes.get_mut(k as usize) {
                        b.centre = [m.centre.x, m.centre.y];
                        b.yaw_deg = m.angle.to_degrees();
                    }
                }
                (contacts::Other::Cylinder(k), contacts::Solid::Cylinder { radius, height }) => {
                    if let Some(c) = arena.cylinders.get_mut(k as usize) {
                        *c = CylinderGeom::new(m.centre, radius, height);
                    }
                }
                _ => {}
            }
        }
    }

    /// The movable bodies' engine state in the digest: every one's pose, velocity and
    /// friction impulses, nothing when there is none (so no other scenario's digest moves).
    pub fn digest_movables(&self, out: &mut Vec<u8>) {
        for m in &self.mobiles {
            m.bytes(out);
        }
    }

    /// Cylinder `k`'s angle in the engine: a movable one turns as it is pushed (which changes
    /// nothing a sensor sees), a static one keeps 0.
    pub fn cylinder_angle(&self, k: usize) -> f64 {
        self.mobiles
            .iter()
            .find(|m| m.other == contacts::Other::Cylinder(k as u32))
            .map_or(0.0, |m| m.angle)
    }

    /// The box geometry is compiled on first use, since the arena arrives with the first
    /// call, and again whenever a box was added or moved (`Arena::add_box` exists for fault
    /// scenarios): comparing a few numbers per box each tick is cheaper than trusting the
    /// caller.
    fn prepare(&mut self, arena: &Arena) {
        if self.contact.is_some() && self.layout.matches(arena) {
            return;
        }
        let bounds_changed = self
            .contact
            .as_ref()
            .is_none_or(|c| c.min != arena.min.into() || c.max != arena.max.into());
        let contact = Contact::with_shape(self.radius, self.gripper, arena);
        if bounds_changed || self.grid.is_none() {
            self.grid = Some(contact.grid());
        }
        self.contact = Some(contact);
        self.layout = Layout::of(arena);
    }

    /// Takes `n` bodies as the engine already made them (their poses handed in as they are,
    /// `World::with_poses`), at rest: under dynamics2d their yaws are taken for the engine's
    /// angles and not made again. Nothing under the kinematic model.
    pub fn adopt(&mut self, n: usize) {
        if self.steps.is_some() && self.velocities.len() < n {
            self.velocities.resize(n, Velocity::default());
        }
    }

    /// Robot index `i`'s motion state in the digest: its dynamics2d velocity's bits, nothing
    /// under the kinematic model (whose state is the pose alone).
    pub fn digest(&self, i: usize, out: &mut Vec<u8>) {
        if self.steps.is_some() {
            let v = self.velocities.get(i).copied().unwrap_or_default();
            out.extend_from_slice(&v.bytes());
            self.solver.digest(i, out);
        }
    }

    /// Robot index `i`'s velocity under dynamics2d (at rest before its first move), `None`
    /// under the kinematic model.
    pub fn velocity(&self, i: usize) -> Option<Velocity> {
        self.steps
            .map(|_| self.velocities.get(i).copied().unwrap_or_default())
    }

    /// Moves every live body by one tick of its wheel speeds (cm/s), in robot-id order.
    /// Non-finite wheel speeds count as 0 and a missing entry as stopped, since the world
    /// must never panic on what an agent sends.
    pub fn advance(&mut self, arena: &Arena, bodies: &mut [Body], wheels: &[(f64, f64)]) {
        if self.steps.is_some() {
            self.advance_dynamics2d(arena, bodies, wheels);
            return;
        }
        self.prepare(arena);
        let (Some(contact), Some(grid)) = (self.contact.as_ref(), self.grid.as_mut()) else {
            return;
        };
        grid.clear(bodies.len());
        self.footprints.truncate(bodies.len());
        self.footprint_poses.truncate(bodies.len());
        for (i, b) in bodies.iter().enumerate() {
            let bits = |p: &Pose| [p.x.to_bits(), p.y.to_bits(), p.yaw.to_bits()];
            match self.footprint_poses.get(i) {
                Some(p) if bits(p) == bits(&b.pose) => {}
                Some(_) => {
                    self.footprints[i] = contact.footprint(&b.pose);
                    self.footprint_poses[i] = b.pose;
                }
                None => {
                    self.footprints.push(contact.footprint(&b.pose));
                    self.footprint_poses.push(b.pose);
                }
            }
            if b.is_solid() {
                grid.insert(i, &b.pose.centre());
            }
        }
        for i in 0..bodies.len() {
            if !bodies[i].is_alive() {
                // A failed robot stops where it is.
                continue;
            }
            let (l, r) = wheels.get(i).copied().unwrap_or((0.0, 0.0));
            let finite = |x: f64| if x.is_finite() { x } else { 0.0 };
            let start = bodies[i].pose;
            if !(start.x.is_finite() && start.y.is_finite() && start.yaw.is_finite()) {
                continue;
            }
            let (l, r) = (finite(l) / 100.0, finite(r) / 100.0);
            if l == 0.0 && r == 0.0 {
                continue;
            }
            let v = 0.5 * (l + r);
            let w = (r - l) / self.wheel_base;
            let path = Path {
                start,
                v,
                w,
                dt: self.dt,
            };
            // No point of the footprint moves further than this during the move: the body
            // centre runs along its path, of length |v| dt on the arc, and the nub (at R from
            // the centre) also swings by at most R |omega| dt, in the path or in the turn on
            // the spot.
            let travel = path.travel(contact.radius);
            let mv = Move::new(
                contact,
                grid,
                bodies,
                &self.footprints,
                i,
                travel,
                (
                    &mut self.near_boxes,
                    &mut self.near_cylinders,
                    &mut self.near_robots,
                ),
            );
            let end = mv.resolve(&path);
            // The kinematic yaw stays in [-pi, pi].
            let end = Pose {
                yaw: protocol::angle::wrap_yaw(end.yaw),
                ..end
            };
            bodies[i].pose = end;
            self.footprints[i] = contact.footprint(&end);
            self.footprint_poses[i] = end;
            grid.relocate(i, &end.centre());
        }
    }
}

/// One robot's move against the world as it stands.
///
/// Clearance is 1-Lipschitz in the footprint's centres (a minimum of distances), so an
/// obstacle whose clearance at the start exceeds the move's travel bound cannot be reached
/// during the move. Only the others are kept and checked at every trial pose, which makes
/// the bisection cheap: a robot pressed against one wall tests that wall alone.
///
/// Each kept obstacle carries the lowest clearance it may be left at: 0 normally, or its
/// (negative) clearance at the start when a hand-placed pose already overlaps it, so that
/// such an overlap may persist or shrink but never deepen.
struct Move<'a> {
    contact: &'a Contact,
    footprints: &'a [Footprint],
    floor: Option<f64>,
    boxes: &'a [Kept],
    cylinders: &'a [Kept],
    robots: &'a [Kept],
}

/// An obstacle a move keeps (its index) and the lowest clearance it may be left at.
type Kept = (usize, f64);

impl<'a> Move<'a> {
    /// Robot `i`'s move from its footprint `footprints[i]`, keeping the obstacles it could
    /// reach in the buffers `near`.
    fn new(
        contact: &'a Contact,
        grid: &RobotGrid,
        bodies: &[Body],
        footprints: &'a [Footprint],
        i: usize,
        travel: f64,
        near: (&'a mut Vec<Kept>, &'a mut Vec<Kept>, &'a mut Vec<Kept>),
    ) -> Move<'a> {
        let bound = if travel.is_finite() { travel } else { f64::MAX } + CANDIDATE_SLACK;
        let f = footprints[i];
        let floor_cl = contact.floor_clearance(&f);
        let floor = (floor_cl <= bound).then_some(floor_cl.min(0.0));
        let (boxes, cylinders, robots) = near;
        boxes.clear();
        // The index lists every box within its reach of the cell; a longer move checks all.
        let candidates = if bound + contact.reach() <= contact.boxes.reach() {
            contact.boxes.candidates(&f.body)
        } else {
            contact.boxes.all()
        };
        for &k in candidates {
            let cl = contact.box_clearance(&f, k as usize);
            if cl <= bound {
                boxes.push((k as usize, cl.min(0.0)));
            }
        }
        cylinders.clear();
        if !contact.cylinders.is_empty() {
            for k in 0..contact.cylinders.len() {
                let cl = contact.cylinder_clearance(&f, k);
                if cl <= bound {
                    cylinders.push((k, cl.min(0.0)));
                }
            }
        }
        robots.clear();
        // Two footprints' clearance is at least their centres' distance less both reaches:
        // a robot further than this cannot be reached, whatever its clearance's rounding.
        let radius = bound + 2.0 * contact.reach();
        let far2 = radius * radius * (1.0 + 1e-9);
        grid.for_each_within(&f.body, radius, |j| {
            if j != i && bodies[j].is_solid() {
                let o = &footprints[j];
                let (dx, dy) = (o.body.x - f.body.x, o.body.y - f.body.y);
                if dx * dx + dy * dy > far2 {
                    return;
                }
                let cl = contact.robot_clearance(&f, o);
                if cl <= bound {
                    robots.push((j, cl.min(0.0)));
                }
            }
        });
        Move {
            contact,
            footprints,
            floor,
            boxes,
            cylinders,
            robots,
        }
    }

    fn unobstructed(&self) -> bool {
        self.floor.is_none()
            && self.boxes.is_empty()
            && self.cylinders.is_empty()
            && self.robots.is_empty()
    }

    fn free(&self, pose: &Pose) -> bool {
        let c = self.contact;
        let f = c.footprint(pose);
        self.floor
            .is_none_or(|lowest| c.floor_clearance(&f) >= lowest)
            && self
                .boxes
                .iter()
                .all(|&(k, lowest)| c.box_clearance(&f, k) >= lowest)
            && self
                .cylinders
                .iter()
                .all(|&(k, lowest)| c.cylinder_clearance(&f, k) >= lowest)
            && self
                .robots
                .iter()
                .all(|&(j, lowest)| c.robot_clearance(&f, &self.footprints[j]) >= lowest)
    }

    /// The largest fraction of the path `at` (from `at(0)`, which is free, to `at(1)`) that is
    /// free, checked at `substeps` points and then bisected.
    fn farthest(&self, at: impl Fn(f64) -> Pose, substeps: u32) -> (Pose, bool) {
        let n = substeps.max(1);
        let mut lo = 0.0;
        for k in 1..=n {
            let hi = k as f64 / n as f64;
            if self.free(&at(hi)) {
                lo = hi;
                continue;
            }
            // A robot pressed against something usually cannot move at all: the finest step
            // the bisection could take tells at once, and saves the other steps. (With a
            // free set that is an interval, as it is for convex obstacles over short moves,
            // the bisection would have ended at `lo` too.)
            let finest = lo + (hi - lo) * 0.5f64.powi(BISECTION_STEPS as i32);
            if !self.free(&at(finest)) {
                return (at(lo), false);
            }
            let mut lo = finest;
            let mut hi = hi;
            for _ in 1..BISECTION_STEPS {
                let mid = 0.5 * (lo + hi);
                if self.free(&at(mid)) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            return (at(lo), false);
        }
        (at(1.0), true)
    }

    /// Where the move ends: the path's end if it is free, else as far along it as is free,
    /// turned on the spot for the rest of its turn as far as that is free.
    fn resolve(&self, path: &Path) -> Pose {
        if self.unobstructed() {
            return path.at(1.0);
        }
        let c = self.contact;
        let reach = c.reach();
        let step = 0.5 * c.radius;
        let substeps = |travel: f64| -> u32 {
            let n = (travel / step).ceil();
            if n.is_finite() && n >= 1.0 {
                n.min(MAX_SUBSTEPS as f64) as u32
            } else {
                1
            }
        };
        let travel = path.checked_travel(reach);
        let (reached, complete) = self.farthest(|s| path.at(s), substeps(travel));
        let (target_yaw, turns) = path.end_yaw();
        if complete || !turns {
            return reached;
        }
        // Cut short: turn the rest of the way on the spot, as far as that is free.
        let from_yaw = reached.yaw;
        let turn = target_yaw - from_yaw;
        let (turned, _) = self.farthest(
            |s| Pose {
                x: reached.x,
                y: reached.y,
                yaw: if s == 1.0 {
                    target_yaw
                } else {
                    from_yaw + turn * s
                },
            },
            substeps(turn.abs() * reach),
        );
        turned
    }
}

/// The scenario's arena, for unit tests across the crate: the one place tests of motion,
/// placement, experiments and pictures build an arena.
#[cfg(test)]
pub(crate) fn test_arena(s: &Scenario) -> Arena {
    Arena::new(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::body::Liveness;
    use crate::sim::scenario::{BoxSpec, DEFAULT_SCENARIO_TOML};
    use proptest::prelude::*;

    fn scenario() -> Scenario {
        Scenario::from_toml_str(DEFAULT_SCENARIO_TOML, "test", &[]).unwrap()
    }

    fn box_spec(name: &str, centre: [f64; 2], size: [f64; 2], yaw_deg: f64) -> BoxSpec {
        BoxSpec {
            name: name.into(),
            centre,
            size,
            yaw_deg,
            height: 1.0,
            movable: false,
            mass: None,
        }
    }

    fn body(id: u32, x: f64, y: f64, yaw: f64) -> Body {
        Body {
            id,
            pose: Pose { x, y, yaw },
            liveness: Liveness::Alive,
            failed_at: None,
        }
    }

    fn run(
        mover: &mut Mover,
        arena: &Arena,
        bodies: &mut [Body],
        wheels: &[(f64, f64)],
        ticks: u32,
    ) {
        for _ in 0..ticks {
            mover.advance(arena, bodies, wheels);
        }
    }

    #[test]
    fn straight_ten_ticks_is_ten_cm() {
        let s = scenario();
        let arena = crate::sim::motion::test_arena(&s);
        for yaw in [0.0, 0.7, -2.5, std::f64::consts::PI] {
            let mut mover = Mover::new(&s);
            let mut bodies = [body(1, 0.0, 0.0, yaw)];
            run(&mut mover, &arena, &mut bodies, &[(10.0, 10.0)], 10);
            let p = bodies[0].pose;
            assert!((p.x.hypot(p.y) - 0.1).abs() < 1e-12, "{p:?}");
            assert!((p.x - 0.1 * yaw.cos()).abs() < 1e-12, "{p:?}");
            assert!((p.y - 0.1 * yaw.sin()).abs() < 1e-12, "{p:?}");
            assert_eq!(p.yaw, yaw, "a straight move keeps the yaw bits");
        }
    }

    #[test]
    fn opposite_wheels_turn_clockwise_on_the_spot() {
        let s = scenario();
        let arena = crate::sim::motion::test_arena(&s);
        let mut mover = Mover::new(&s);
        let mut bodies = [body(1, 0.3, 0.2, 0.5)];
        run(&mut mover, &arena, &mut bodies, &[(10.0, -10.0)], 10);
        let p = bodies[0].pose;
        assert_eq!(
            (p.x, p.y),
            (0.3, 0.2),
            "turning in place does not translate"
        );
        // omega = (r - l) / wheel_base = (-0.1 - 0.1) / 0.14 rad/s, for 1 s.
        let expected = 0.5 + (-0.2 / 0.14) * 1.0;
        assert!((p.yaw - expected).abs() < 1e-12, "{} vs {expected}", p.yaw);
    }

    #[test]
    fn arc_matches_the_closed_form() {
        let p = Pose {
            x: 0.1,
            y: -0.2,
            yaw: 0.3,
        };
        let (v, w, t) = (0.12, 0.9, 0.1);
        let q = arc(p, v, w, t);
        let ex = p.x + v / w * ((p.yaw + w * t).sin() - p.yaw.sin());
        let ey = p.y - v / w * ((p.yaw + w * t).cos() - p.yaw.cos());
        assert!(
            (q.x - ex).abs() < 1e-15 && (q.y - ey).abs() < 1e-15,
            "{q:?}"
        );
        // Ten small steps land where one big one does.
        let mut r = p;
        for _ in 0..10 {
            r = arc(r, v, w, t / 10.0);
        }
        assert!((r.x - q.x).abs() < 1e-15 && (r.y - q.y).abs() < 1e-15);
    }

    #[test]
    fn a_robot_driven_into_a_wall_stops_outside_it() {
        let s = scenario();
        let arena = crate::sim::motion::test_arena(&s);
        let mut mover = Mover::new(&s);
        // Facing the east perimeter wall (inner face x = 3.95) in the side corridor.
        let mut bodies = [body(1, 3.0, 0.0, 0.0)];
        run(&mut mover, &arena, &mut bodies, &[(10.0, 10.0)], 200);
        let p = bodies[0].pose;
        let front = p.x + s.robots.body_radius + s.robots.gripper_radius;
        assert!(front <= 3.95, "nub at {front}");
        assert!(front > 3.95 - 1e-9, "stopped short at {front}");
        assert_eq!(p.y, 0.0);
    }

    /// A static cylinder blocks as a box does, whatever its height: a robot driven at it
    /// stops with its nub on the cylinder's surface, and a robot beside its path passes.
    #[test]
    fn a_robot_driven_into_a_cylinder_stops_outside_it() {
        let mut s = scenario();
        s.arena.cylinders = vec![crate::sim::scenario::CylinderSpec {
            id: "post".into(),
            centre: [3.0, 0.0],
            radius: 0.1,
            height: 0.01,
            movable: false,
            mass: None,
        }];
        let arena = crate::sim::motion::test_arena(&s);
        let mut mover = Mover::new(&s);
        let mut bodies = [body(1, 2.5, 0.0, 0.0), body(2, 2.5, -0.5, 0.0)];
        run(
            &mut mover,
            &arena,
            &mut bodies,
            &[(10.0, 10.0), (10.0, 10.0)],
            100,
        );
        let p = bodies[0].pose;
        let front = p.x + s.robots.body_radius + s.robots.gripper_radius;
        assert!(front <= 2.9, "nub at {front}");
        assert!(front > 2.9 - 1e-9, "stopped short at {front}");
        assert_eq!(p.y, 0.0);
        assert!(
            (bodies[1].pose.x - 3.5).abs() < 1e-9,
            "{:?}",
            bodies[1].pose
        );
    }

    #[test]
    fn a_robot_against_a_wall_can_still_turn_away() {
        let s = scenario();
        let arena = crate::sim::motion::test_arena(&s);
        let mut mover = Mover::new(&s);
        let mut bodies = [body(1, 3.0, 0.0, 0.0)];
        run(&mut mover, &arena, &mut bodies, &[(10.0, 10.0)], 200);
        let before = bodies[0].pose;
        // Gentle arc to the left: the translation is blocked, the turn is not.
        run(&mut mover, &arena, &mut bodies, &[(9.0, 10.0)], 50);
        let after = bodies[0].pose;
        assert!(after.yaw > before.yaw + 0.1, "{before:?} -> {after:?}");
    }

    #[test]
    fn robots_stop_at_each_other_in_id_order() {
        let s = scenario();
        let arena = crate::sim::motion::test_arena(&s);
        let mut mover = Mover::new(&s);
        // Two robots facing each other, 0.3 m apart, both driving forwards.
        let mut bodies = [
            body(1, -0.15, 0.0, 0.0),
            body(2, 0.15, 0.0, std::f64::consts::PI),
        ];
        run(
            &mut mover,
            &arena,
            &mut bodies,
            &[(10.0, 10.0), (10.0, 10.0)],
            30,
        );
        let c = Contact::new(&s, &arena);
        let gap = c.robot_clearance(&c.footprint(&bodies[0].pose), &c.footprint(&bodies[1].pose));
        assert!((0.0..1e-9).contains(&gap), "gap {gap}");
    }

    #[test]
    fn failed_inert_bodies_block_and_removed_ones_do_not() {
        let s = scenario();
        let arena = crate::sim::motion::test_arena(&s);
        for (liveness, blocked) in [(Liveness::FailedInert, true), (Liveness::Removed, false)] {
            let mut mover = Mover::new(&s);
            let mut bodies = [body(1, 0.0, 0.0, 0.0), body(2, 0.3, 0.0, 0.0)];
            bodies[1].liveness = liveness;
            // Commands for a failed robot are ignored.
            run(
                &mut mover,
                &arena,
                &mut bodies,
                &[(10.0, 10.0), (10.0, 10.0)],
                30,
            );
            assert_eq!(bodies[1].pose.x, 0.3);
            assert_eq!(
                bodies[0].pose.x < 0.3 - 0.16,
                blocked,
                "{liveness:?}: {:?}",
                bodies[0]
            );
        }
    }

    #[test]
    fn a_box_added_mid_run_blocks() {
        let s = scenario();
        let mut arena = test_arena(&s);
        let mut mover = Mover::new(&s);
        let mut bodies = [body(1, 0.0, 0.0, 0.0)];
        mover.advance(&arena, &mut bodies, &[(10.0, 10.0)]);
        arena.boxes.push(BoxSpec {
            name: "dropped".into(),
            centre: [0.3, 0.0],
            size: [0.1, 0.6],
            yaw_deg: 0.0,
            height: 1.0,
            movable: false,
            mass: None,
        });
        run(&mut mover, &arena, &mut bodies, &[(10.0, 10.0)], 50);
        let front = bodies[0].pose.x + s.robots.body_radius + s.robots.gripper_radius;
        assert!(front <= 0.25 && front > 0.25 - 1e-9, "{front}");
        // Moved further away, same count: noticed too, the robot may follow.
        arena.boxes.last_mut().unwrap().centre = [0.5, 0.0];
        run(&mut mover, &arena, &mut bodies, &[(10.0, 10.0)], 50);
        let front = bodies[0].pose.x + s.robots.body_radius + s.robots.gripper_radius;
        assert!(front <= 0.45 && front > 0.45 - 1e-9, "{front}");
    }

    #[test]
    fn nothing_is_tunnelled_through() {
        // One tick per second at 100 cm/s: a 1 m move across the 0.1 m room wall, whose far
        // side is free, so only the sub-steps can notice the wall.
        let text = DEFAULT_SCENARIO_TOML.replacen("tick_rate = 10.0", "tick_rate = 1.0", 1);
        let s = Scenario::from_toml_str(&text, "test", &[]).unwrap();
        let arena = crate::sim::motion::test_arena(&s);
        let mut mover = Mover::new(&s);
        let mut bodies = [body(1, 1.375, 0.5, std::f64::consts::FRAC_PI_2)];
        mover.advance(&arena, &mut bodies, &[(100.0, 100.0)]);
        let p = bodies[0].pose;
        let limit = 0.95 - s.robots.body_radius - s.robots.gripper_radius;
        assert!(p.y <= limit && p.y > limit - 1e-9, "{p:?}");
    }

    #[test]
    fn overlapping_start_may_move_out_but_not_deeper() {
        let s = scenario();
        let arena = crate::sim::motion::test_arena(&s);
        let mut mover = Mover::new(&s);
        // The nub pokes 5 mm into the east perimeter wall (as in ARGoS's prox_wall_gap case).
        let x = 3.95 - s.robots.body_radius - s.robots.gripper_radius + 0.005;
        let mut bodies = [body(1, x, 0.0, 0.0)];
        mover.advance(&arena, &mut bodies, &[(10.0, 10.0)]);
        assert_eq!(bodies[0].pose.x, x, "not deeper");
        mover.advance(&arena, &mut bodies, &[(-10.0, -10.0)]);
        assert!(bodies[0].pose.x < x, "backing out is allowed");
    }

    fn dynamics(iterations: u32) -> Scenario {
        let mut s = scenario();
        s.motion = MotionModel::Dynamics2d { iterations };
        s
    }

    /// The dynamics2d model through the mover: ARGoS's 0.889 of the distance in the first
    /// tick from rest, the full distance after, and the velocity kept between ticks.
    #[test]
    fn dynamics2d_lags_the_first_tick_and_keeps_the_velocity() {
        let s = dynamics(10);
        let arena = test_arena(&s);
        let mut mover = Mover::new(&s);
        assert_eq!(mover.velocity(0), Some(Velocity::default()));
        let mut bodies = [body(1, 0.0, 0.0, 0.0)];
        mover.advance(&arena, &mut bodies, &[(10.0, 10.0)]);
        let x = bodies[0].pose.x;
        assert!((x - 0.008892857129552567).abs() < 1e-12, "{x}");
        let v = mover.velocity(0).unwrap();
        assert!(
            (v.x - 0.1).abs() < 1e-15 && v.y == 0.0 && v.w == 0.0,
            "{v:?}"
        );
        mover.advance(&arena, &mut bodies, &[(10.0, 10.0)]);
        assert!((bodies[0].pose.x - x - 0.01).abs() < 1e-12);
        // Stopped wheels: the body still coasts the first step of the tick.
        let before = bodies[0].pose.x;
        mover.advance(&arena, &mut bodies, &[(0.0, 0.0)]);
        let coast = bodies[0].pose.x - before;
        assert!(coast > 0.001 && coast < 0.0012, "{coast}");
        assert_eq!(mover.velocity(0), Some(Velocity::default()));
        // At rest with still wheels nothing moves, bit for bit.
        let still = bodies[0].pose;
        mover.advance(&arena, &mut bodies, &[(0.0, 0.0)]);
        assert_eq!(bodies[0].pose, still);
    }

    /// The kinematic model has no velocity and adds nothing to the digest; dynamics2d adds
    /// its velocity's bits.
    #[test]
    fn only_dynamics2d_adds_to_the_digest() {
        let arena = test_arena(&scenario());
        let mut kinematic = Mover::new(&scenario());
        let mut dynamic = Mover::new(&dynamics(10));
        let mut a = [body(1, 0.0, 0.0, 0.0)];
        let mut b = a;
        kinematic.advance(&arena, &mut a, &[(10.0, 5.0)]);
        dynamic.advance(&arena, &mut b, &[(10.0, 5.0)]);
        assert_eq!(kinematic.velocity(0), None);
        let (mut ka, mut da) = (Vec::new(), Vec::new());
        kinematic.digest(0, &mut ka);
        dynamic.digest(0, &mut da);
        assert!(ka.is_empty());
        assert_eq!(da, dynamic.velocity(0).unwrap().bytes());
        assert_ne!(a[0].pose, b[0].pose);
    }

    /// Dynamics2d's yaw is ARGoS's body angle: the placed yaw as the engine makes a body of it
    /// (270 degrees becomes -90), then turned on without wrapping.
    #[test]
    fn dynamics2d_keeps_the_engine_s_angle_unwrapped() {
        let s = dynamics(10);
        let arena = test_arena(&s);
        let mut mover = Mover::new(&s);
        let mut bodies = [body(1, 0.0, 0.0, 270f64.to_radians())];
        mover.advance(&arena, &mut bodies, &[(0.0, 0.0)]);
        assert!((bodies[0].pose.yaw + std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        // Spinning clockwise at 14.3 rad/s for 1 s goes far below -pi.
        run(&mut mover, &arena, &mut bodies, &[(100.0, -100.0)], 10);
        let yaw = bodies[0].pose.yaw;
        assert!(yaw < -10.0, "{yaw}");
        assert_eq!((bodies[0].pose.x, bodies[0].pose.y), (0.0, 0.0));
        // Bodies adopted as the engine made them keep the yaw they were handed.
        let mut adopted = Mover::new(&s);
        adopted.adopt(1);
        let mut bodies = [body(1, 0.0, 0.0, 270f64.to_radians())];
        adopted.advance(&arena, &mut bodies, &[(0.0, 0.0)]);
        assert_eq!(bodies[0].pose.yaw, 270f64.to_radians());
    }

    /// A dynamics2d robot driven into a wall stops as Chipmunk stops it ([`contacts`]): its
    /// body disc in the wall by less than a step's travel, the gripper's nub (a sensor shape)
    /// past the face, the velocity into the wall taken by the contact; backing off it leaves.
    #[test]
    fn dynamics2d_stops_at_a_wall_and_loses_its_speed() {
        let s = dynamics(10);
        let arena = test_arena(&s);
        let mut mover = Mover::new(&s);
        let mut bodies = [body(1, 3.0, 0.0, 0.0)];
        run(&mut mover, &arena, &mut bodies, &[(10.0, 10.0)], 200);
        let p = bodies[0].pose;
        let front = p.x + s.robots.body_radius;
        assert!(front > 3.95 && front < 3.95 + 0.001, "body at {front}");
        assert_eq!(p.y, 0.0);
        let v = mover.velocity(0).unwrap();
        assert!(v.x.abs() < 1e-12 && v.y == 0.0, "{v:?}");
        run(&mut mover, &arena, &mut bodies, &[(-10.0, -10.0)], 3);
        let back = p.x - bodies[0].pose.x;
        assert!(back > 0.015 && back < 0.03, "{back}");
    }

    /// Under dynamics2d at ARGoS's ten steps a tick, a robot at the wheels' limit moves a
    /// centimetre a step, and the nest's wall stops it: its body sinks in by less than a step.
    #[test]
    fn dynamics2d_at_full_speed_stops_at_a_wall() {
        let s = dynamics(10);
        let arena = test_arena(&s);
        let mut mover = Mover::new(&s);
        let mut bodies = [body(1, 1.375, 0.3, std::f64::consts::FRAC_PI_2)];
        run(&mut mover, &arena, &mut bodies, &[(100.0, 100.0)], 20);
        let p = bodies[0].pose;
        let front = p.y + s.robots.body_radius;
        assert!(front > 0.95 && front < 0.95 + 0.01, "{p:?}");
        assert!((p.x - 1.375).abs() < 1e-9, "{p:?}");
    }

    #[test]
    fn bad_wheel_input_does_not_panic() {
        let s = scenario();
        let arena = crate::sim::motion::test_arena(&s);
        let mut mover = Mover::new(&s);
        let mut bodies = [body(1, 0.0, 0.0, 0.0), body(2, 1.0, 0.0, 0.0)];
        mover.advance(&arena, &mut bodies, &[(f64::NAN, f64::INFINITY)]);
        assert_eq!(
            bodies[0].pose,
            Pose {
                x: 0.0,
                y: 0.0,
                yaw: 0.0
            }
        );
        assert_eq!(
            bodies[1].pose,
            Pose {
                x: 1.0,
                y: 0.0,
                yaw: 0.0
            }
        );
    }

    /// An independent overlap oracle: the distance from a disc centre to a box is computed
    /// from the box's corner polygon (edges as segments, inside by winding), not from the
    /// signed-distance formula the mover uses.
    fn disc_box_clearance(p: [f64; 2], r: f64, o: &BoxSpec) -> f64 {
        let (sn, cs) = o.yaw().sin_cos();
        let [hx, hy] = o.half_extents();
        let corners: Vec<[f64; 2]> = [[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]]
            .iter()
            .map(|[a, b]| [o.centre[0] + a * cs - b * sn, o.centre[1] + a * sn + b * cs])
            .collect();
        let mut dist = f64::INFINITY;
        let mut inside = true;
        for k in 0..4 {
            let a = corners[k];
            let b = corners[(k + 1) % 4];
            let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
            let (px, py) = (p[0] - a[0], p[1] - a[1]);
            // Counter-clockwise corners: inside means left of every edge.
            if ex * py - ey * px < 0.0 {
                inside = false;
            }
            let t = ((px * ex + py * ey) / (ex * ex + ey * ey)).clamp(0.0, 1.0);
            dist = dist.min((px - t * ex).hypot(py - t * ey));
        }
        if inside { -dist - r } else { dist - r }
    }

    fn oracle_clearance(s: &Scenario, arena: &Arena, bodies: &[Body]) -> f64 {
        let r = s.robots.body_radius;
        let g = s.robots.gripper_radius;
        let parts = |p: &Pose| {
            [
                ([p.x, p.y], r),
                ([p.x + r * p.yaw.cos(), p.y + r * p.yaw.sin()], g),
            ]
        };
        let mut worst = f64::INFINITY;
        for (i, a) in bodies.iter().enumerate() {
            for (pa, ra) in parts(&a.pose) {
                for o in &arena.boxes {
                    worst = worst.min(disc_box_clearance(pa, ra, o));
                }
                for b in &bodies[i + 1..] {
                    for (pb, rb) in parts(&b.pose) {
                        worst = worst.min((pa[0] - pb[0]).hypot(pa[1] - pb[1]) - ra - rb);
                    }
                }
            }
        }
        worst
    }

    /// The study's 50 robots, placed in the nest and driven by changing random wheel speeds
    /// for 3000 ticks: the grid must find every neighbour that matters in a real crowd.
    #[test]
    fn fifty_robots_in_the_nest_never_interpenetrate() {
        use rand::{RngExt, SeedableRng};
        let s = scenario();
        let arena = crate::sim::motion::test_arena(&s);
        let mut bodies: Vec<Body> = crate::sim::placement::place(&s, &arena, 11)
            .unwrap()
            .into_iter()
            .enumerate()
            .map(|(i, p)| body(i as u32 + 1, p.x, p.y, p.yaw))
            .collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut wheels = vec![(0.0, 0.0); bodies.len()];
        let mut mover = Mover::new(&s);
        let mut moved = 0.0;
        for tick in 0..3000 {
            if tick % 40 == 0 {
                for w in wheels.iter_mut() {
                    *w = (
                        rng.random::<f64>() * 40.0 - 15.0,
                        rng.random::<f64>() * 40.0 - 15.0,
                    );
                }
            }
            let before = bodies[0].pose;
            mover.advance(&arena, &mut bodies, &wheels);
            moved += (bodies[0].pose.x - before.x).hypot(bodies[0].pose.y - before.y);
            if tick % 10 == 0 {
                let worst = oracle_clearance(&s, &arena, &bodies);
                assert!(worst > -1e-9, "tick {tick}: interpenetration {worst}");
            }
        }
        assert!(moved > 1.0, "robot 1 hardly moved ({moved} m)");
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 12, .. ProptestConfig::default() })]

        /// Ten robots in a 1 m box with a rotated pillar, random wheels for thousands of
        /// ticks: no footprint ever enters a box or another footprint.
        #[test]
        fn bodies_never_interpenetrate(
            seed in any::<u64>(),
            commands in proptest::collection::vec(
                proptest::collection::vec((-20.0f64..20.0, -20.0f64..20.0), 10), 20),
        ) {
            let text = DEFAULT_SCENARIO_TOML;
            let s = Scenario::from_toml_str(text, "test", &[]).unwrap();
            let mut s = s;
            s.arena.min = [-0.6, -0.6];
            s.arena.max = [0.6, 0.6];
            s.arena.boxes = vec![
                box_spec("n", [0.0, 0.55], [1.2, 0.1], 0.0),
                box_spec("s", [0.0, -0.55], [1.2, 0.1], 0.0),
                box_spec("e", [0.55, 0.0], [0.1, 1.2], 0.0),
                box_spec("w", [-0.55, 0.0], [0.1, 1.2], 0.0),
                box_spec("pillar", [0.22, 0.25], [0.12, 0.15], 33.0),
            ];
            let arena = test_arena(&s);
            // Ten robots on a free lattice, headings from the seed.
            let mut bodies: Vec<Body> = (0..10)
                .map(|k| {
                    let (col, row) = ((k % 4) as f64, (k / 4) as f64);
                    let yaw = ((seed >> (k * 6)) % 64) as f64 * 0.1;
                    body(k as u32 + 1, -0.33 + 0.22 * col, -0.33 + 0.22 * row, yaw)
                })
                .collect();
            prop_assume!(oracle_clearance(&s, &arena, &bodies) > 0.0);
            let mut mover = Mover::new(&s);
            let c = Contact::new(&s, &arena);
            // Each command set holds for 150 ticks: 3000 ticks in all.
            for wheels in &commands {
                for _ in 0..150 {
                    mover.advance(&arena, &mut bodies, wheels);
                    let worst = oracle_clearance(&s, &arena, &bodies);
                    prop_assert!(worst > -1e-9, "interpenetration {worst}");
                    for b in &bodies {
                        prop_assert!(c.floor_clearance(&c.footprint(&b.pose)) >= 0.0);
                    }
                }
            }
        }
    }
}
