//! Contacts as ARGoS's dynamics2d resolves them, for the `dynamics2d` model.
//!
//! ARGoS's engine (`dynamics2d_engine.cpp` over the bundled Chipmunk 6's `cpSpaceStep`) runs
//! every step in one order: it moves every body by the velocity (and the bias velocity) it
//! has, finds the shapes that overlap, and then solves the contacts and the joints together,
//! `iterations` times over (ARGoS sets the space's iterations to its own steps per tick),
//! each contact and joint starting from the impulse it accumulated the step before. So a
//! robot driven into a wall overlaps it by what its last step carried it in, and stays there:
//! Chipmunk corrects an overlap only beyond its collision slop (0.1 m, which ARGoS keeps),
//! and the contact takes the velocity towards the wall. Along the wall the contact's
//! friction (the product of both shapes' `u`: 0.7 for the foot-bot's body, 0.1 for a static
//! box or cylinder) holds back at most `u` times the normal impulse, so a robot meeting a
//! wall at an angle slides along it.
//!
//! Here a robot that touches nothing in a step keeps the closed form of
//! [`super::dynamics2d`], bit for bit. A robot that touches something is solved as Chipmunk
//! solves it: its base body (1.6 kg), its gripper body (a twentieth of it, pinned to the base
//! by a pivot without a force limit and a gear limited to 150 N m) and the control body's
//! pivot (15 N) and gear (150 N m), with the contacts of its body disc (the gripper's disc is
//! a sensor shape in ARGoS, which collides with nothing). While it touches something it keeps
//! the gripper's velocity, the joints' and contacts' accumulated impulses and the bias
//! velocity from step to step and from tick to tick ([`Touch`]), and that state goes into the
//! digest; the step after its last contact it is one body again.
//!
//! A movable box or cylinder ([`Mobile`]) is a body of every step's solve, moved first with
//! the robots and held back by its two ground friction joints, which are solved after every
//! robot's joints (that order reproduces `cyl_movable_pushed` exactly). Its contacts are the
//! robots' that drive into it, with a friction of 0.7 times 0.7.
//!
//! The solver's order is the world's, by body index, where Chipmunk's is its spatial index's:
//! the contacts first, robot by robot in index order, each robot's against the boxes (by
//! index), the cylinders (by index), the arena's edges and then the robots of higher index;
//! then each touching robot's four joints in index order, as ARGoS adds them. A robot's
//! contact with a robot of lower index is listed with that robot. The order only matters
//! where one body has several contacts.
//!
//! Three things are the world's own. The arena's rectangle is a static wall on each side
//! (ARGoS has none: its robots may drive off the floor), so every robot stays on the floor.
//! A failed robot left inert is a static body. A contact that ends forgets its impulses at
//! once, where Chipmunk keeps them three steps in case the shapes touch again; and a contact
//! episode starts the joints' impulses from nothing, where Chipmunk's carry the last step's
//! drive, which is nothing for a robot that reached its speed before it touched.

use super::dynamics2d::{self, BASE_MASS, BODY_MOMENT, GRIPPER_MASS, MAX_FORCE, MAX_TORQUE};
use super::{Mover, Velocity};
use crate::sim::arena::Arena;
use crate::sim::body::{Body, Pose};
use crate::sim::geometry::{BoxGeom, Point, Touching, Vector, disc_disc};

/// Chipmunk's collision slop, m (`cpSpaceNew`'s `0.1f`): overlaps up to it are not pushed
/// apart.
const SLOP: f64 = 0.1f32 as f64;

/// Chipmunk's collision bias (`cpfpow(1.0f - 0.1f, 60.0f)`): the fraction of an overlap beyond
/// the slop left uncorrected after a second.
fn collision_bias() -> f64 {
    ((1.0f32 - 0.1f32) as f64).powf(60.0)
}

/// The foot-bot's body shape's friction (`m_ptBaseShape->u = 0.7`).
const ROBOT_FRICTION: f64 = 0.7;

/// A static box's or cylinder's friction (`ptShape->u = 0.1`), which the arena's edges share.
const STATIC_FRICTION: f64 = 0.1;

/// A movable box's or cylinder's friction (`ptShape->u = 0.7`, "lots contact friction to
/// help pushing").
const MOVABLE_FRICTION: f64 = 0.7;

/// The most the ground's pivot holds a movable body back with, N, and its gear, N m
/// (`dynamics2d_engine.cpp`'s `box_linear_friction` and the rest, 1.49 unless the file's
/// `<friction>` says, which the importer does not read).
const GROUND_FORCE: f64 = 1.49;
const GROUND_TORQUE: f64 = 1.49;

/// A movable box's or cylinder's shape in its own frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Solid {
    Box { half: Vector, height: f64 },
    Cylinder { radius: f64, height: f64 },
}

/// A movable box or cylinder in the engine (`CDynamics2DBoxModel`, `CDynamics2DCylinderModel`
/// with `movable="true"`): a body of the file's mass, held back by a pivot and a gear to the
/// ground body limited to [`GROUND_FORCE`] and [`GROUND_TORQUE`] (ARGoS's floor friction,
/// without a bias, so nothing pulls it back to where it was). Its centre and angle are the
/// engine's state, which [`crate::sim::motion::Mover::place`] writes into the arena after each
/// tick, where every sensor and the contacts of the next tick read them.
#[derive(Clone, Debug, PartialEq)]
pub struct Mobile {
    /// Which of the arena's boxes or cylinders it is.
    pub other: Other,
    pub solid: Solid,
    pub centre: Point,
    /// Chipmunk's angle, never wrapped.
    pub angle: f64,
    pub velocity: Velocity,
    /// The bias velocity, which the next step's move adds and then forgets.
    pub bias: Velocity,
    /// The ground pivot's and gear's accumulated impulses.
    pub friction: [f64; 3],
    m_inv: f64,
    i_inv: f64,
}

impl Mobile {
    /// A box of `mass` kg: `cpMomentForPoly` over ARGoS's four vertices.
    pub fn boxed(
        k: u32,
        centre: Point,
        angle: f64,
        half: Vector,
        height: f64,
        mass: f64,
    ) -> Mobile {
        let verts = [
            Vector::new(-half.x, -half.y),
            Vector::new(-half.x, half.y),
            Vector::new(half.x, half.y),
            Vector::new(half.x, -half.y),
        ];
        let (mut sum1, mut sum2) = (0.0, 0.0);
        for i in 0..4 {
            let (v1, v2) = (verts[i], verts[(i + 1) % 4]);
            let a = cross(&v2, &v1);
            let b = v1.dot(&v1) + v1.dot(&v2) + v2.dot(&v2);
            sum1 += a * b;
            sum2 += a;
        }
        let moment = (mass * sum1) / (6.0 * sum2);
        Mobile::new(
            Other::Box(k),
            Solid::Box { half, height },
            centre,
            angle,
            mass,
            moment,
        )
    }

    /// A cylinder of `mass` kg: ARGoS asks `cpMomentForCircle` for a ring from 0 to the
    /// diameter (`fRadius + fRadius` where Chipmunk takes a radius), so the moment is twice a
    /// disc's.
    pub fn cylinder(
        k: u32,
        centre: Point,
        angle: f64,
        radius: f64,
        height: f64,
        mass: f64,
    ) -> Mobile {
        let outer = radius + radius;
        let moment = mass * (0.5 * (0.0 * 0.0 + outer * outer) + 0.0);
        Mobile::new(
            Other::Cylinder(k),
            Solid::Cylinder { radius, height },
            centre,
            angle,
            mass,
            moment,
        )
    }

    fn new(
        other: Other,
        solid: Solid,
        centre: Point,
        angle: f64,
        mass: f64,
        moment: f64,
    ) -> Mobile {
        Mobile {
            other,
            solid,
            centre,
            angle,
            velocity: Velocity::default(),
            bias: Velocity::default(),
            friction: [0.0; 3],
            m_inv: 1.0 / mass,
            i_inv: 1.0 / moment,
        }
    }

    /// The contact of a robot's body disc with it, as Chipmunk makes it.
    fn disc_contact(&self, c: &Point, r: f64) -> Option<Touching> {
        match self.solid {
            Solid::Box { half, height } => {
                BoxGeom::new(self.centre, half, self.angle, height).disc_contact(c, r)
            }
            Solid::Cylinder { radius, .. } => disc_disc(c, r, &self.centre, radius),
        }
    }

    /// The exact bits, as the digest folds them.
    pub fn bytes(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.centre.x.to_le_bytes());
        out.extend_from_slice(&self.centre.y.to_le_bytes());
        out.extend_from_slice(&self.angle.to_le_bytes());
        out.extend_from_slice(&self.velocity.bytes());
        out.extend_from_slice(&self.bias.bytes());
        for v in &self.friction {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
}

/// What a robot's body touches: a box or cylinder, static or movable, by its index in the
/// arena.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Other {
    Box(u32),
    Cylinder(u32),
    /// The arena's edges: 0 at min x, 1 at max x, 2 at min y, 3 at max y.
    Edge(u8),
    Robot(u32),
}

/// One contact's accumulated impulses (normal and tangent), kept for the next step's warm
/// start while the shapes keep touching.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cached {
    pub other: Other,
    pub jn: f64,
    pub jt: f64,
}

/// A robot's engine state while it touches something: what Chipmunk carries from step to
/// step beyond the base body's velocity.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Touch {
    /// The gripper body's velocity (the base's is the robot's [`Velocity`]).
    pub gripper: Velocity,
    /// The control pivot's and gear's accumulated impulses.
    pub drive: [f64; 3],
    /// The base-gripper pivot's and gear's.
    pub grip: [f64; 3],
    /// The base's bias velocity, which the next step's move adds and then forgets.
    pub bias: Velocity,
    /// The contacts with robots of higher index and with static shapes, in solver order.
    pub contacts: Vec<Cached>,
}

impl Touch {
    /// The exact bits, as the digest folds them.
    pub fn bytes(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.gripper.bytes());
        for v in self.drive.iter().chain(&self.grip) {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&self.bias.bytes());
        for c in &self.contacts {
            let (kind, k) = match c.other {
                Other::Box(k) => (0u8, k),
                Other::Cylinder(k) => (1, k),
                Other::Edge(k) => (2, u32::from(k)),
                Other::Robot(k) => (3, k),
            };
            out.push(kind);
            out.extend_from_slice(&k.to_le_bytes());
            out.extend_from_slice(&c.jn.to_le_bytes());
            out.extend_from_slice(&c.jt.to_le_bytes());
        }
    }
}

/// A body in one step's solve: velocity, bias velocity, inverse mass and moment, position.
#[derive(Clone, Copy, Debug, Default)]
struct Dyn {
    v: Vector,
    w: f64,
    vb: Vector,
    wb: f64,
    m_inv: f64,
    i_inv: f64,
    p: Point,
}

/// The static body every static shape belongs to.
const GROUND: usize = 0;

fn cross(a: &Vector, b: &Vector) -> f64 {
    a.x * b.y - a.y * b.x
}

fn perp(a: &Vector) -> Vector {
    Vector::new(-a.y, a.x)
}

impl Dyn {
    fn apply(&mut self, j: Vector, r: &Vector) {
        self.v += j * self.m_inv;
        self.w += self.i_inv * cross(r, &j);
    }

    fn apply_bias(&mut self, j: Vector, r: &Vector) {
        self.vb += j * self.m_inv;
        self.wb += self.i_inv * cross(r, &j);
    }

    fn k_scalar(&self, r: &Vector, n: &Vector) -> f64 {
        let rcn = cross(r, n);
        self.m_inv + self.i_inv * rcn * rcn
    }
}

fn pair(bodies: &mut [Dyn], a: usize, b: usize) -> (&mut Dyn, &mut Dyn) {
    assert_ne!(a, b);
    if a < b {
        let (lo, hi) = bodies.split_at_mut(b);
        (&mut lo[a], &mut hi[0])
    } else {
        let (lo, hi) = bodies.split_at_mut(a);
        (&mut hi[0], &mut lo[b])
    }
}

fn apply_impulses(bodies: &mut [Dyn], a: usize, b: usize, r1: &Vector, r2: &Vector, j: Vector) {
    let (a, b) = pair(bodies, a, b);
    a.apply(-j, r1);
    b.apply(j, r2);
}

fn relative_velocity(a: &Dyn, b: &Dyn, r1: &Vector, r2: &Vector) -> Vector {
    (b.v + perp(r2) * b.w) - (a.v + perp(r1) * a.w)
}

/// One contact in one step's solve (`cpContact` and its arbiter).
struct Arbiter {
    /// Robot index and what it touches, the key the impulses are kept under.
    robot: usize,
    other: Other,
    a: usize,
    b: usize,
    n: Vector,
    r1: Vector,
    r2: Vector,
    n_mass: f64,
    t_mass: f64,
    bias: f64,
    j_bias: f64,
    bounce: f64,
    jn: f64,
    jt: f64,
    u: f64,
    /// The shapes touched in the step before too: warm started from its impulses.
    persisting: bool,
}

/// A touching robot's two bodies and joints in one step's solve.
struct Island {
    robot: usize,
    base: usize,
    gripper: usize,
    target: Velocity,
    drive: [f64; 3],
    grip: [f64; 3],
}

/// A pivot joint's solve between `a` and `b` (anchors at both centres, no bias): the impulse
/// that closes their relative velocity, accumulated in `acc` within `max`.
fn pivot(
    bodies: &mut [Dyn],
    a: usize,
    b: Option<usize>,
    target: &Velocity,
    acc: &mut [f64; 3],
    max: f64,
) {
    let (va, ma) = (bodies[a].v, bodies[a].m_inv);
    let (vb, mb) = match b {
        Some(b) => (bodies[b].v, bodies[b].m_inv),
        None => (Vector::new(target.x, target.y), 0.0),
    };
    // k_tensor with r1 = r2 = 0: m_sum times the identity, inverted.
    let m_sum = ma + mb;
    let det_inv = 1.0 / (m_sum * m_sum);
    let k = m_sum * det_inv;
    let vr = vb - va;
    let j = Vector::new(-vr.x * k, -vr.y * k);
    let old = Vector::new(acc[0], acc[1]);
    let mut sum = old + j;
    let len2 = sum.dot(&sum);
    if len2 > max * max {
        sum *= max / len2.sqrt();
    }
    (acc[0], acc[1]) = (sum.x, sum.y);
    let j = sum - old;
    bodies[a].v -= j * ma;
    if let Some(b) = b {
        bodies[b].v += j * mb;
    }
}

/// A gear joint's solve (ratio 1, no bias), accumulated in `acc[2]` within `max`.
fn gear(
    bodies: &mut [Dyn],
    a: usize,
    b: Option<usize>,
    target: &Velocity,
    acc: &mut [f64; 3],
    max: f64,
) {
    let (wa, ia) = (bodies[a].w, bodies[a].i_inv);
    let (wb, ib) = match b {
        Some(b) => (bodies[b].w, bodies[b].i_inv),
        None => (target.w, 0.0),
    };
    let i_sum = 1.0 / (ia + ib);
    let wr = wb - wa;
    let j = (0.0 - wr) * i_sum;
    let old = acc[2];
    acc[2] = (old + j).clamp(-max, max);
    let j = acc[2] - old;
    bodies[a].w -= j * ia;
    if let Some(b) = b {
        bodies[b].w += j * ib;
    }
}

/// The reused buffers of the contact steps.
#[derive(Default)]
pub(crate) struct Solver {
    touches: Vec<Option<Touch>>,
    targets: Vec<Velocity>,
    active: Vec<bool>,
    touching: Vec<bool>,
    found: Vec<(usize, Other, Touching)>,
    near: Vec<usize>,
    /// A step's solve: its bodies, islands (one a touching robot), each robot's island, its
    /// contacts and the movable bodies' ground friction, kept so that a step allocates nothing.
    dyns: Vec<Dyn>,
    islands: Vec<Island>,
    slot: Vec<usize>,
    arbiters: Vec<Arbiter>,
    friction: Vec<[f64; 3]>,
}

impl Solver {
    /// Robot index `i`'s contact state in the digest: nothing while it touches nothing.
    pub(crate) fn digest(&self, i: usize, out: &mut Vec<u8>) {
        if let Some(Some(t)) = self.touches.get(i) {
            out.push(1);
            t.bytes(out);
        }
    }

    /// Robot index `i`'s contact state, `None` while it touches nothing.
    #[cfg(test)]
    pub(crate) fn touch(&self, i: usize) -> Option<&Touch> {
        self.touches.get(i).and_then(|t| t.as_ref())
    }
}

impl Mover {
    /// One tick of the dynamics2d model for every body, step by step as ARGoS's engine runs
    /// it: every body moves, then the contacts are found and solved.
    pub(super) fn advance_dynamics2d(
        &mut self,
        arena: &Arena,
        bodies: &mut [Body],
        wheels: &[(f64, f64)],
    ) {
        let Some(steps) = self.steps else { return };
        self.prepare(arena);
        let (Some(contact), Some(grid)) = (self.contact.as_ref(), self.grid.as_mut()) else {
            return;
        };
        if self.velocities.len() < bodies.len() {
            // Bodies the engine has not made yet: at rest, at the angle it makes a body with
            // (sensed as placed until then, as ARGoS's `init()` sees the file's pose).
            for b in &mut bodies[self.velocities.len()..] {
                b.pose.yaw = dynamics2d::engine_angle(b.pose.yaw);
            }
            self.velocities.resize(bodies.len(), Velocity::default());
        }
        let n = bodies.len();
        let s = &mut self.solver;
        s.touches.resize(n, None);
        s.targets.clear();
        s.active.clear();
        let finite = |x: f64| if x.is_finite() { x } else { 0.0 };
        let pose_ok = |p: &Pose| p.x.is_finite() && p.y.is_finite() && p.yaw.is_finite();
        for (i, b) in bodies.iter().enumerate() {
            let (l, r) = wheels.get(i).copied().unwrap_or((0.0, 0.0));
            // ARGoS's actuator: cm/s times 0.01.
            let (l, r) = (finite(l) * 0.01, finite(r) * 0.01);
            if !b.is_alive() || !pose_ok(&b.pose) {
                // A failed robot stops where it is.
                if !b.is_alive() {
                    self.velocities[i] = Velocity::default();
                }
                s.touches[i] = None;
                s.targets.push(Velocity::default());
                s.active.push(false);
                continue;
            }
            s.targets
                .push(dynamics2d::target(b.pose.yaw, (l, r), self.wheel_base));
            let moving = !(l == 0.0 && r == 0.0 && self.velocities[i].is_rest());
            s.active.push(moving || s.touches[i].is_some());
        }
        grid.clear(n);
        for (i, b) in bodies.iter().enumerate() {
            if b.is_solid() && pose_ok(&b.pose) {
                grid.insert(i, &b.pose.centre());
            }
        }
        let h = steps.step();
        let bias_coef = 1.0 - collision_bias().powf(h);
        let radius = contact.radius;
        for _ in 0..steps.count() {
            // Chipmunk moves the bodies first, by the velocity the last step left.
            for (i, b) in bodies.iter_mut().enumerate() {
                if !s.active[i] {
                    continue;
                }
                let v = self.velocities[i];
                let p = &mut b.pose;
                match s.touches[i].as_mut() {
                    None => {
                        p.x += v.x * h;
                        p.y += v.y * h;
                        p.yaw += v.w * h;
                    }
                    Some(t) => {
                        p.x += (v.x + t.bias.x) * h;
                        p.y += (v.y + t.bias.y) * h;
                        p.yaw += (v.w + t.bias.w) * h;
                        t.bias = Velocity::default();
                    }
                }
                grid.relocate(i, &p.centre());
            }
            for m in &mut self.mobiles {
                let (v, b) = (m.velocity, m.bias);
                m.centre.x += (v.x + b.x) * h;
                m.centre.y += (v.y + b.y) * h;
                m.angle += (v.w + b.w) * h;
                m.bias = Velocity::default();
            }
            // The narrow phase: every active robot's body disc against what it may touch.
            s.found.clear();
            s.touching.clear();
            s.touching.resize(n, false);
            for i in 0..n {
                if !s.active[i] {
                    continue;
                }
                let c = bodies[i].pose.centre();
                for &k in contact.boxes.candidates(&c) {
                    if self.movable_boxes.get(k as usize) == Some(&true) {
                        continue;
                    }
                    if let Some(t) = contact.boxes.geoms[k as usize].disc_contact(&c, radius) {
                        s.found.push((i, Other::Box(k), t));
                    }
                }
                for (k, cyl) in contact.cylinders.iter().enumerate() {
                    if self.movable_cylinders.get(k) == Some(&true) {
                        continue;
                    }
                    if let Some(t) = cyl.disc_contact(&c, radius) {
                        s.found.push((i, Other::Cylinder(k as u32), t));
                    }
                }
                for m in &self.mobiles {
                    if let Some(t) = m.disc_contact(&c, radius) {
                        s.found.push((i, m.other, t));
                    }
                }
                for (k, t) in edges(&contact.min, &contact.max, &c, radius) {
                    s.found.push((i, Other::Edge(k), t));
                }
                s.near.clear();
                grid.for_each_within(&c, 2.0 * radius, |j| s.near.push(j));
                s.near.sort_unstable();
                for &j in &s.near {
                    // A pair of active robots is listed once, with the lower index.
                    if j == i || !bodies[j].is_solid() || (s.active[j] && j < i) {
                        continue;
                    }
                    let q = bodies[j].pose;
                    if !pose_ok(&q) {
                        continue;
                    }
                    if let Some(t) = disc_disc(&c, radius, &q.centre(), radius) {
                        s.found.push((i, Other::Robot(j as u32), t));
                    }
                }
            }
            for &(i, other, _) in &s.found {
                s.touching[i] = true;
                if let Other::Robot(j) = other {
                    s.touching[j as usize] = bodies[j as usize].is_alive();
                }
            }
            // The robots that touch nothing: the closed form.
            for i in 0..n {
                if s.active[i] && !s.touching[i] {
                    let v = &mut self.velocities[i];
                    *v = dynamics2d::solve(*v, &s.targets[i], h);
                    s.touches[i] = None;
                }
            }
            if s.found.is_empty() && self.mobiles.is_empty() {
                continue;
            }
            // The touching robots: Chipmunk's solve. Body 0 is the ground.
            let mut dyns = std::mem::take(&mut s.dyns);
            dyns.clear();
            dyns.push(Dyn::default());
            let mut islands = std::mem::take(&mut s.islands);
            islands.clear();
            let mut slot = std::mem::take(&mut s.slot);
            slot.clear();
            slot.resize(n, usize::MAX);
            for i in 0..n {
                if !s.touching[i] {
                    continue;
                }
                // A robot at rest that another one pushes joins the step from now on.
                s.active[i] = true;
                let v = self.velocities[i];
                let t = s.touches[i].take().unwrap_or_else(|| Touch {
                    gripper: v,
                    ..Touch::default()
                });
                let p = bodies[i].pose.centre();
                let base = dyns.len();
                dyns.push(Dyn {
                    v: Vector::new(v.x, v.y),
                    w: v.w,
                    m_inv: 1.0 / BASE_MASS,
                    i_inv: 1.0 / BODY_MOMENT,
                    p,
                    ..Dyn::default()
                });
                dyns.push(Dyn {
                    v: Vector::new(t.gripper.x, t.gripper.y),
                    w: t.gripper.w,
                    m_inv: 1.0 / GRIPPER_MASS,
                    i_inv: 1.0 / BODY_MOMENT,
                    p,
                    ..Dyn::default()
                });
                slot[i] = islands.len();
                islands.push(Island {
                    robot: i,
                    base,
                    gripper: base + 1,
                    target: s.targets[i],
                    drive: t.drive,
                    grip: t.grip,
                });
                s.touches[i] = Some(Touch {
                    contacts: t.contacts,
                    ..Touch::default()
                });
            }
            let body_of = |j: usize| -> usize {
                if slot[j] == usize::MAX {
                    GROUND
                } else {
                    islands[slot[j]].base
                }
            };
            // The movable bodies after the robots, each one body.
            let first_mobile = dyns.len();
            for m in &self.mobiles {
                dyns.push(Dyn {
                    v: Vector::new(m.velocity.x, m.velocity.y),
                    w: m.velocity.w,
                    m_inv: m.m_inv,
                    i_inv: m.i_inv,
                    p: m.centre,
                    ..Dyn::default()
                });
            }
            let mobile_of = |other: Other| {
                self.mobiles
                    .iter()
                    .position(|m| m.other == other)
                    .map(|k| first_mobile + k)
            };
            let mut arbiters = std::mem::take(&mut s.arbiters);
            arbiters.clear();
            for &(i, other, t) in &s.found {
                let a = body_of(i);
                let mobile = mobile_of(other);
                let b = match (other, mobile) {
                    (Other::Robot(j), _) => body_of(j as usize),
                    (_, Some(m)) => m,
                    _ => GROUND,
                };
                let u = match (other, mobile) {
                    (Other::Robot(_), _) => ROBOT_FRICTION * ROBOT_FRICTION,
                    (_, Some(_)) => ROBOT_FRICTION * MOVABLE_FRICTION,
                    _ => ROBOT_FRICTION * STATIC_FRICTION,
                };
                let cached = s.touches[i]
                    .as_ref()
                    .and_then(|t| t.contacts.iter().find(|c| c.other == other).copied());
                // cpArbiterPreStep.
                let (da, db) = (dyns[a], dyns[b]);
                let r1 = t.point - da.p;
                let r2 = if b == GROUND {
                    Vector::zeros()
                } else {
                    t.point - db.p
                };
                let n = t.normal;
                let n_mass = 1.0 / (da.k_scalar(&r1, &n) + db.k_scalar(&r2, &n));
                let tn = perp(&n);
                let t_mass = 1.0 / (da.k_scalar(&r1, &tn) + db.k_scalar(&r2, &tn));
                let bias = -bias_coef * (t.dist + SLOP).min(0.0) / h;
                let bounce = relative_velocity(&da, &db, &r1, &r2).dot(&n) * 0.0;
                arbiters.push(Arbiter {
                    robot: i,
                    other,
                    a,
                    b,
                    n,
                    r1,
                    r2,
                    n_mass,
                    t_mass,
                    bias,
                    j_bias: 0.0,
                    bounce,
                    jn: cached.map_or(0.0, |c| c.jn),
                    jt: cached.map_or(0.0, |c| c.jt),
                    u,
                    persisting: cached.is_some(),
                });
            }
            // Warm start: the contacts' impulses, then the joints'.
            for arb in &arbiters {
                if arb.persisting {
                    let j = arb.n * arb.jn + perp(&arb.n) * arb.jt;
                    apply_impulses(&mut dyns, arb.a, arb.b, &arb.r1, &arb.r2, j);
                }
            }
            for isl in &islands {
                let j = Vector::new(isl.drive[0], isl.drive[1]);
                let base = &mut dyns[isl.base];
                base.v -= j * base.m_inv;
                base.w -= isl.drive[2] * base.i_inv;
                let j = Vector::new(isl.grip[0], isl.grip[1]);
                let (a, b) = pair(&mut dyns, isl.base, isl.gripper);
                a.v -= j * a.m_inv;
                b.v += j * b.m_inv;
                a.w -= isl.grip[2] * a.i_inv;
                b.w += isl.grip[2] * b.i_inv;
            }
            for (k, m) in self.mobiles.iter().enumerate() {
                let d = &mut dyns[first_mobile + k];
                d.v -= Vector::new(m.friction[0], m.friction[1]) * d.m_inv;
                d.w -= m.friction[2] * d.i_inv;
            }
            let mut friction = std::mem::take(&mut s.friction);
            friction.clear();
            friction.extend(self.mobiles.iter().map(|m| m.friction));
            let (ground_force, ground_torque) = (GROUND_FORCE * h, GROUND_TORQUE * h);
            let rest = Velocity::default();
            let (force, torque) = (MAX_FORCE * h, MAX_TORQUE * h);
            for _ in 0..steps.count() {
                for arb in &mut arbiters {
                    solve_contact(&mut dyns, arb);
                }
                for isl in &mut islands {
                    pivot(
                        &mut dyns,
                        isl.base,
                        None,
                        &isl.target,
                        &mut isl.drive,
                        force,
                    );
                    gear(
                        &mut dyns,
                        isl.base,
                        None,
                        &isl.target,
                        &mut isl.drive,
                        torque,
                    );
                    pivot(
                        &mut dyns,
                        isl.base,
                        Some(isl.gripper),
                        &isl.target,
                        &mut isl.grip,
                        f64::INFINITY,
                    );
                    gear(
                        &mut dyns,
                        isl.base,
                        Some(isl.gripper),
                        &isl.target,
                        &mut isl.grip,
                        torque,
                    );
                }
                for (k, acc) in friction.iter_mut().enumerate() {
                    let body = first_mobile + k;
                    pivot(&mut dyns, body, None, &rest, acc, ground_force);
                    gear(&mut dyns, body, None, &rest, acc, ground_torque);
                }
            }
            for ((m, d), acc) in self
                .mobiles
                .iter_mut()
                .zip(&dyns[first_mobile..])
                .zip(&friction)
            {
                m.velocity = Velocity {
                    x: d.v.x,
                    y: d.v.y,
                    w: d.w,
                };
                m.bias = Velocity {
                    x: d.vb.x,
                    y: d.vb.y,
                    w: d.wb,
                };
                m.friction = *acc;
            }
            for isl in &islands {
                let (b, g) = (dyns[isl.base], dyns[isl.gripper]);
                self.velocities[isl.robot] = Velocity {
                    x: b.v.x,
                    y: b.v.y,
                    w: b.w,
                };
                let t = s.touches[isl.robot].as_mut().expect("made above");
                t.gripper = Velocity {
                    x: g.v.x,
                    y: g.v.y,
                    w: g.w,
                };
                t.drive = isl.drive;
                t.grip = isl.grip;
                t.bias = Velocity {
                    x: b.vb.x,
                    y: b.vb.y,
                    w: b.wb,
                };
                t.contacts.clear();
            }
            for arb in &arbiters {
                if let Some(t) = s.touches[arb.robot].as_mut() {
                    t.contacts.push(Cached {
                        other: arb.other,
                        jn: arb.jn,
                        jt: arb.jt,
                    });
                }
            }
            (s.dyns, s.islands, s.slot, s.arbiters, s.friction) =
                (dyns, islands, slot, arbiters, friction);
        }
    }
}

/// `cpArbiterApplyImpulse` for one contact: the bias impulse against an overlap beyond the
/// slop, the normal impulse (never pulling), then the friction impulse within `u` times the
/// normal one.
fn solve_contact(dyns: &mut [Dyn], arb: &mut Arbiter) {
    let (a, b) = (dyns[arb.a], dyns[arb.b]);
    let (n, r1, r2) = (arb.n, arb.r1, arb.r2);
    let vb1 = a.vb + perp(&r1) * a.wb;
    let vb2 = b.vb + perp(&r2) * b.wb;
    let vbn = (vb2 - vb1).dot(&n);
    let jbn = (arb.bias - vbn) * arb.n_mass;
    let old = arb.j_bias;
    arb.j_bias = (old + jbn).max(0.0);
    let jbn = arb.j_bias - old;
    {
        let (da, db) = pair(dyns, arb.a, arb.b);
        da.apply_bias(-(n * jbn), &r1);
        db.apply_bias(n * jbn, &r2);
    }
    let (a, b) = (dyns[arb.a], dyns[arb.b]);
    let vr = relative_velocity(&a, &b, &r1, &r2);
    let vrn = vr.dot(&n);
    let jn = -(arb.bounce + vrn) * arb.n_mass;
    let old = arb.jn;
    arb.jn = (old + jn).max(0.0);
    let jn = arb.jn - old;
    let vrt = vr.dot(&perp(&n));
    let jt_max = arb.u * arb.jn;
    let jt = -vrt * arb.t_mass;
    let old = arb.jt;
    arb.jt = (old + jt).clamp(-jt_max, jt_max);
    let jt = arb.jt - old;
    apply_impulses(dyns, arb.a, arb.b, &r1, &r2, n * jn + perp(&n) * jt);
}

/// A disc's contacts with the arena's edges, each a static wall beyond the floor's side.
fn edges(min: &Point, max: &Point, c: &Point, r: f64) -> impl Iterator<Item = (u8, Touching)> {
    let sides = [
        (c.x - min.x, Vector::new(-1.0, 0.0)),
        (max.x - c.x, Vector::new(1.0, 0.0)),
        (c.y - min.y, Vector::new(0.0, -1.0)),
        (max.y - c.y, Vector::new(0.0, 1.0)),
    ];
    let c = *c;
    sides
        .into_iter()
        .enumerate()
        .filter_map(move |(k, (d, n))| {
            let dist = d - r;
            (dist < 0.0).then(|| {
                (
                    k as u8,
                    Touching {
                        point: c + n * (r + dist * 0.5),
                        normal: n,
                        dist,
                    },
                )
            })
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::body::Liveness;
    use crate::sim::motion::{MotionModel, test_arena};
    use crate::sim::scenario::{BoxSpec, DEFAULT_SCENARIO_TOML, Scenario};

    /// ARGoS's foot-bot radius (`FOOTBOT_RADIUS`) and wheel base.
    const R: f64 = 0.085036758f32 as f64;

    /// `wheels_blocked_by_wall`'s arena: a static wall 0.1 m thick whose -x face is at
    /// x = R + 0.01, far from the arena's edges.
    fn scenario() -> Scenario {
        let mut s = Scenario::from_toml_str(DEFAULT_SCENARIO_TOML, "test", &[]).unwrap();
        s.motion = MotionModel::Dynamics2d { iterations: 10 };
        s.robots.body_radius = R;
        s.robots.wheel_base = 0.14f32 as f64;
        s.arena.boxes = vec![BoxSpec {
            name: "wall".into(),
            centre: [0.1450367546081543, 0.0],
            size: [0.1, 2.0],
            yaw_deg: 0.0,
            height: 0.5,
            movable: false,
            mass: None,
        }];
        s
    }

    fn body(x: f64, y: f64, yaw_deg: f64) -> Body {
        Body {
            id: 1,
            pose: Pose {
                x,
                y,
                yaw: yaw_deg.to_radians(),
            },
            liveness: Liveness::Alive,
            failed_at: None,
        }
    }

    fn ticks(s: &Scenario, bodies: &mut [Body], n: usize) -> (Mover, Vec<Vec<Pose>>) {
        let arena = test_arena(s);
        let mut mover = Mover::new(s);
        let wheels = vec![(10.0, 10.0); bodies.len()];
        let mut out = Vec::new();
        for _ in 0..n {
            mover.advance(&arena, bodies, &wheels);
            out.push(bodies.iter().map(|b| b.pose).collect());
        }
        (mover, out)
    }

    /// fb1 of `wheels_blocked_by_wall`: straight at the wall, the step that first overlaps it
    /// carries the body 0.89 mm in, well within the slop, and there it stays, its velocity
    /// into the wall taken by the contact (ARGoS: 0.010892857129553714 from tick 2 on).
    #[test]
    fn a_robot_driven_into_a_wall_sinks_by_its_last_step_and_stops() {
        let s = scenario();
        let mut bodies = [body(0.0, 0.0, 0.0)];
        let (mover, poses) = ticks(&s, &mut bodies, 15);
        assert!((poses[0][0].x - 0.008892857129552588).abs() < 1e-15);
        for (k, p) in poses.iter().enumerate().skip(1) {
            let p = p[0];
            assert!(
                (p.x - 0.010892857129553714).abs() < 1e-12,
                "tick {}: {p:?}",
                k + 1
            );
            assert_eq!((p.y, p.yaw), (0.0, 0.0), "tick {}", k + 1);
        }
        let sink = bodies[0].pose.x + R - (0.1450367546081543 - 0.05);
        assert!(sink > 0.0 && sink < 0.001 && sink < SLOP, "{sink}");
        let v = mover.velocity(0).unwrap();
        assert!(v.x.abs() < 1e-12 && v.y == 0.0, "{v:?}");
        let t = mover.solver.touch(0).expect("touching the wall");
        assert_eq!(t.contacts.len(), 1);
        assert_eq!(t.contacts[0].other, Other::Box(0));
        // The pivot pushes with all it has, 15 N for a step, and the wall pushes back.
        assert!((t.drive[0] + MAX_FORCE * 0.01).abs() < 1e-12, "{t:?}");
        assert!((t.contacts[0].jn - MAX_FORCE * 0.01).abs() < 1e-9, "{t:?}");
    }

    /// fb2 of `wheels_blocked_by_wall`: at 30 degrees it slides along the wall, held at the
    /// x it reached, at ARGoS's 0.44 cm per tick (from -0.5909779 m at tick 2 to -0.5865841
    /// at tick 3).
    #[test]
    fn a_robot_meeting_a_wall_at_an_angle_slides_along_it() {
        let s = scenario();
        let mut bodies = [body(0.0, -0.6, 30.0)];
        let (_, poses) = ticks(&s, &mut bodies, 15);
        let x = poses[1][0].x;
        assert!((x - 0.010299516397774202).abs() < 1e-12, "{x}");
        assert!((poses[1][0].y - -0.590977923883078).abs() < 1e-12);
        assert!((poses[2][0].y - -0.5865841416657268).abs() < 1e-12);
        for k in 2..15 {
            let (p, q) = (poses[k - 1][0], poses[k][0]);
            assert_eq!(q.x, x, "tick {}", k + 1);
            let dy = q.y - p.y;
            assert!(
                (dy - 0.0043937822173512).abs() < 1e-9,
                "tick {}: {dy}",
                k + 1
            );
        }
    }

    /// A robot that touches nothing moves as the closed form moves it, bit for bit, and
    /// adds nothing but its velocity to the digest, next to a robot held at a wall.
    #[test]
    fn a_robot_touching_nothing_keeps_the_closed_form_bit_for_bit() {
        let s = scenario();
        let mut bodies = [body(0.0, 0.0, 0.0), body(-1.0, 1.0, 10.0)];
        let (mover, poses) = ticks(&s, &mut bodies, 15);
        let steps = dynamics2d::Steps::new(10, s.dt());
        let mut p = Pose {
            yaw: dynamics2d::engine_angle(10f64.to_radians()),
            ..body(-1.0, 1.0, 0.0).pose
        };
        let mut v = Velocity::default();
        let mut path = Vec::new();
        for tick in &poses {
            steps.tick(p, &mut v, (0.1, 0.1), s.robots.wheel_base, &mut path);
            p = *path.last().unwrap();
            assert_eq!(tick[1], p);
        }
        let mut out = Vec::new();
        mover.digest(1, &mut out);
        assert_eq!(out, v.bytes());
        let mut held = Vec::new();
        mover.digest(0, &mut held);
        assert!(
            held.len() > 24,
            "the touching robot's state is in its digest"
        );
    }

    /// Two robots driven head on meet, overlap by what their last steps carried them, and
    /// hold each other there.
    #[test]
    fn two_robots_head_on_hold_each_other() {
        let mut s = scenario();
        s.arena.boxes.clear();
        let mut bodies = [body(-0.2, 0.5, 0.0), body(0.2, 0.5, 180.0)];
        bodies[1].id = 2;
        let (mover, poses) = ticks(&s, &mut bodies, 30);
        let (a, b) = (poses[29][0], poses[29][1]);
        let gap = b.x - a.x - 2.0 * R;
        assert!(gap < 0.0 && gap > -0.003, "{gap}");
        assert_eq!(poses[28][0].x, a.x);
        for i in 0..2 {
            let v = mover.velocity(i).unwrap();
            assert!(v.x.abs() < 1e-9, "{v:?}");
        }
    }

    /// `cyl_movable_pushed`'s layout about the origin: a robot 11.5 cm behind a movable
    /// body's near side, driven at 10 cm/s into it for 40 ticks.
    fn pushed(body: BoxSpec, cylinder: Option<(f64, f64)>) -> (Vec<Pose>, Scenario) {
        let mut s = scenario();
        s.arena.boxes.clear();
        let centre = [0.3000367546081543, 0.0];
        match cylinder {
            Some((mass, dy)) => {
                s.arena.cylinders = vec![crate::sim::scenario::CylinderSpec {
                    id: "c".into(),
                    centre: [centre[0], dy],
                    radius: 0.1,
                    height: 0.2,
                    movable: true,
                    mass: Some(mass),
                }];
            }
            None => s.arena.boxes = vec![body],
        }
        let mut bodies = [body_at(0.0, 0.0)];
        let mut arena = test_arena(&s);
        let mut mover = Mover::new(&s);
        let mut out = Vec::new();
        for _ in 0..40 {
            mover.advance(&arena, &mut bodies, &[(10.0, 10.0)]);
            mover.place(&mut arena);
            let (x, y, yaw) = match arena.cylinders.first() {
                Some(c) => (c.centre.x, c.centre.y, mover.cylinder_angle(0)),
                None => {
                    let b = &arena.boxes[0];
                    (b.centre[0], b.centre[1], b.yaw())
                }
            };
            out.push(bodies[0].pose);
            out.push(Pose { x, y, yaw });
        }
        (out, s)
    }

    fn body_at(x: f64, y: f64) -> Body {
        body(x, y, 0.0)
    }

    fn movable_box(dy: f64) -> BoxSpec {
        BoxSpec {
            name: "b".into(),
            centre: [0.3000367546081543, dy],
            size: [0.2, 0.2],
            yaw_deg: 0.0,
            height: 0.2,
            movable: true,
            mass: Some(0.5),
        }
    }

    /// fb1 of `cyl_movable_pushed` (ARGoS's poses, shifted by its start at x = -3): the
    /// 0.1 kg cylinder takes the robot's speed the tick it is met, and the robot does not
    /// slow down at all.
    #[test]
    fn a_light_cylinder_pushed_moves_at_the_robots_speed() {
        let (p, _) = pushed(movable_box(0.0), Some((0.1, 0.0)));
        let (robot, cyl) = (p[78], p[79]);
        assert!(
            (robot.x - (3.0 - 2.601107142870467)).abs() < 1e-9,
            "{robot:?}"
        );
        assert!((cyl.x - (3.0 - 2.416963245391962)).abs() < 1e-7, "{cyl:?}");
        assert_eq!((cyl.y, cyl.yaw), (0.0, 0.0));
        // Untouched until tick 12, as in ARGoS.
        assert_eq!(p[21].x, 0.3000367546081543);
        assert!(p[23].x > p[21].x);
    }

    /// fb2: the 5 kg cylinder costs the robot a millimetre when it is met (ARGoS: 1.032 mm
    /// behind fb1 from tick 12 on), and then moves at the robot's speed: the 15 N pivot drags
    /// it against the ground's 1.49 N.
    #[test]
    fn a_heavy_cylinder_holds_the_robot_back_a_little() {
        let (light, _) = pushed(movable_box(0.0), Some((0.1, 0.0)));
        let (heavy, _) = pushed(movable_box(0.0), Some((5.0, 0.0)));
        let lag = light[78].x - heavy[78].x;
        assert!((lag - 0.0010320359242756).abs() < 1e-6, "{lag}");
        let dx = heavy[79].x - heavy[77].x;
        assert!((dx - 0.01).abs() < 1e-6, "{dx}");
    }

    /// fb3, and a box met 6 cm off its centre: the box slides ahead of the robot, and does not
    /// turn, since the ground's gear holds up to 1.49 N m, more than the robot's 15 N can put
    /// on it 0.1 m from its centre (ARGoS's offset cylinder keeps its angle below 1e-18).
    #[test]
    fn a_box_pushed_off_centre_slides_without_turning() {
        let (p, _) = pushed(movable_box(0.0), None);
        assert!(
            (p[79].x - (3.0 - 2.416963246124654)).abs() < 1e-7,
            "{:?}",
            p[79]
        );
        let (q, _) = pushed(movable_box(0.06), None);
        let b = q[79];
        assert!(b.x > 0.5, "{b:?}");
        assert!(b.yaw.abs() < 1e-12, "{b:?}");
        assert!((b.y - 0.06).abs() < 1e-3, "{b:?}");
    }
}
