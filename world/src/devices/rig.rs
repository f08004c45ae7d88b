//! The sensing pass: every declared device's reading of every robot, computed from the world's
//! ground truth in one pass over the robots.
//!
//! Everything is reproduced from ARGoS's own sensor models, checked against its golden
//! readings by `launch conformance` (see `crate::sim::conformance`). One tick costs one pass
//! over the robots: each robot gathers the robots and boxes its devices can reach from a grid
//! once ([`Nearby`]), then every declared device's model reads that gather in list order, and
//! only then casts rays. A medium (range and bearing) senses in two phases: every robot's
//! sightings first, then every robot's messages. All buffers are kept between ticks, so the hot
//! path does not allocate.

use protocol::SensorFrame;

use super::{Models, Scratch, Slots, Specs};
use crate::sim::arena::{Arena, Layout, robot_shape};
use crate::sim::body::Body;
use crate::sim::geometry::{
    BoxIndex, CylinderGeom, Heading, Point, RobotGrid, RobotShape, Vector, heading,
};
use crate::sim::hearing::Hears;
use crate::sim::scenario::Scenario;

/// One robot as the devices see it this tick.
#[derive(Clone, Copy, Debug, Default)]
pub struct Solid {
    pub centre: Point,
    pub heading: Heading,
    pub gripper: Point,
    pub yaw: f64,
    pub alive: bool,
    /// Whether it blocks rays (alive or failed inert).
    pub solid: bool,
}

/// A robot near the one being sensed.
#[derive(Clone, Copy, Debug)]
pub struct Near {
    pub index: u32,
    /// `dist` in rings of [`Nearby::ring_width`], rounded down: the key `near` is ordered by.
    pub ring: u32,
    /// Centre relative to the sensing robot's centre, and its distance.
    pub rel: Vector,
    pub dist: f64,
}

/// A box (or a cylinder) near the one being sensed.
#[derive(Clone, Copy, Debug)]
pub struct NearBox {
    pub index: u32,
    pub dist: f64,
}

/// Distance rings a robot's gather radius is cut into (see [`ring_order`]).
pub(crate) const RINGS: usize = 64;

/// Orders `from` by ring into `to`, in one counting pass: every per-device loop then stops at
/// the first ring beyond its reach ([`Nearby::ring_limit`]). A comparison sort by exact
/// distance did the same and cost more (a sixth of all sensing among 200 robots). Each loop
/// still checks every candidate's exact distance, and no reading depends on the order in
/// which candidates come (each is a minimum or an "any"), so the readings are the same bit for
/// bit.
pub(crate) fn ring_order(from: &[Near], to: &mut Vec<Near>) {
    let mut start = [0u32; RINGS + 2];
    for n in from {
        start[n.ring as usize + 1] += 1;
    }
    for r in 1..start.len() {
        start[r] += start[r - 1];
    }
    to.clear();
    to.extend_from_slice(from);
    for n in from {
        let slot = &mut start[n.ring as usize];
        to[*slot as usize] = *n;
        *slot += 1;
    }
}

/// One robot's neighbourhood, gathered once per tick for every device: the robots within the
/// gather radius in ring order, and the boxes within the box reach.
#[derive(Default)]
pub struct Nearby {
    /// The gathered robots in the grid's order, then in ring order in `robots`.
    gathered: Vec<Near>,
    pub robots: Vec<Near>,
    pub boxes: Vec<NearBox>,
    /// The cylinders within the box reach, indices into [`Scene::cylinders`].
    pub cylinders: Vec<NearBox>,
    /// Width of one of the [`RINGS`] distance rings the gather radius is cut into.
    ring_width: f64,
}

impl Nearby {
    /// The gather radius: every other solid robot whose centre is nearer than it to the
    /// sensing robot's is in [`Nearby::robots`] (none when no device gathers).
    pub fn radius(&self) -> f64 {
        self.ring_width * RINGS as f64
    }

    /// The last ring that can hold a robot closer than `dist`, with one ring of slack for
    /// rounding: the culling tests subtract where this adds.
    pub fn ring_limit(&self, dist: f64) -> u32 {
        ((dist / self.ring_width) as u32).saturating_add(1)
    }
}

/// One thread's working lists, kept between ticks so that the hot path does not allocate.
#[derive(Default)]
struct Work {
    near: Nearby,
    devices: Scratch,
}

thread_local! {
    /// A sensing thread's [`Work`], kept by the thread from tick to tick as the caller's own
    /// is kept in the rig: the hot path does not allocate on any thread.
    static POOL_WORK: std::cell::RefCell<Work> = std::cell::RefCell::default();
}

/// Everything one tick's sensing reads, shared by the threads that sense it.
pub struct Scene<'a> {
    pub shape: &'a RobotShape,
    pub solids: &'a [Solid],
    pub boxes: &'a BoxIndex,
    /// The arena's cylinders (`Arena::cylinders`).
    pub cylinders: &'a [CylinderGeom],
    pub arena: &'a Arena,
    /// The wheel speeds (cm/s, left and right) this tick's motion moved each robot by, by
    /// index: what the wheel encoders count.
    pub drive: &'a [(f64, f64)],
    /// Every robot's LEDs as its last command set them, by index: what the cameras see
    /// (empty when the scenario declares no LEDs).
    pub leds: &'a [protocol::devices::leds::Setting],
    /// Robots with a frame this tick: `min(bodies, frames)`.
    pub n: usize,
    grid: &'a RobotGrid,
    /// Radius around a robot within which other robots can matter to any declared device.
    gather: f64,
    ring_width: f64,
    /// Radius within which boxes can matter.
    box_reach: f64,
}

/// What one robot's device models see at one tick.
pub struct View<'a> {
    /// The robot's index (its id minus 1).
    pub index: usize,
    pub me: &'a Solid,
    pub near: &'a Nearby,
    pub scene: &'a Scene<'a>,
}

/// Below this many robots a tick is sensed on one thread: handing work to another thread
/// costs more than it saves.
const PARALLEL_MIN: usize = 16;

/// The sensing pass of a run, and its devices' models.
pub struct Rig {
    models: Models,
    shape: RobotShape,
    gather: f64,
    ring_width: f64,
    box_reach: f64,
    grid: RobotGrid,
    grid_bounds: ([f64; 2], [f64; 2]),
    solids: Vec<Solid>,
    work: Work,
    /// Per robot, what the media keep between their two phases.
    slots: Vec<Slots>,
    /// The arena's boxes prepared for ray casts, and the boxes they were built from, so that
    /// a box added (or moved) between ticks is picked up.
    boxes: BoxIndex,
    boxes_from: Layout,
    /// The arena's cylinders, as `Arena::cylinders` holds them.
    cylinders: Vec<CylinderGeom>,
    /// Threads that share a tick's sensing; `None` senses on the caller's thread.
    pool: Option<rayon::ThreadPool>,
}

impl Rig {
    /// The models of the devices `scenario` declares, for `robots` robots.
    pub fn new(scenario: &Scenario, robots: usize) -> Rig {
        Rig::with_devices(scenario, &scenario.devices, robots)
    }

    /// As [`Rig::new`], with these devices' tables instead of the scenario's own.
    pub fn with_devices(scenario: &Scenario, specs: &Specs, robots: usize) -> Rig {
        let models = Models::new(specs, scenario, robots);
        let reach = models.reach();
        // A robot's own neighbourhood is gathered only when some device looks at others.
        let gather = if reach.robots > 0.0 {
            reach.robots + 1e-9
        } else {
            0.0
        };
        let box_reach = if reach.boxes > 0.0 {
            reach.boxes + 1e-6
        } else {
            0.0
        };
        let (min, max) = (scenario.arena.min, scenario.arena.max);
        Rig {
            models,
            shape: robot_shape(scenario),
            gather,
            ring_width: gather / RINGS as f64,
            box_reach,
            grid: RobotGrid::new(min.into(), max.into(), grid_cell(gather, min, max)),
            grid_bounds: (min, max),
            solids: Vec::with_capacity(robots),
            work: Work::default(),
            slots: Vec::new(),
            boxes: BoxIndex::default(),
            boxes_from: Layout::default(),
            cylinders: Vec::new(),
            pool: None,
        }
    }

    /// The devices' models.
    pub fn models(&self) -> &Models {
        &self.models
    }

    pub fn models_mut(&mut self) -> &mut Models {
        &mut self.models
    }

    /// Senses each tick on `threads` threads (1: on the caller's own). The readings are the
    /// same bit for bit whatever the count: every robot's frame is computed by one thread from
    /// the same inputs, and a medium's lists are assembled in sender order afterwards. Worth
    /// it where the world has a core to itself while it steps, as the world server does while
    /// its agents wait for their frames.
    pub fn set_threads(&mut self, threads: usize) -> Result<(), String> {
        self.pool = match threads {
            0 | 1 => None,
            t => Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(t)
                    .thread_name(|k| format!("sensing-{k}"))
                    .build()
                    .map_err(|e| format!("cannot start {t} sensing threads: {e}"))?,
            ),
        };
        Ok(())
    }

    /// Threads a tick's sensing runs on.
    pub fn threads(&self) -> usize {
        self.pool.as_ref().map_or(1, |p| p.current_num_threads())
    }

    /// Fills `frames[i]` with what robot `i + 1`'s devices sense at `tick`, bodies as they
    /// are after this tick's motion. Failed robots need no frame.
    pub fn sense(&mut self, tick: u64, arena: &Arena, bodies: &[Body], frames: &mut [SensorFrame]) {
        self.sense_with(tick, arena, bodies, frames, &mut |_| {});
    }

    /// As [`Self::sense`], telling `ready` each time a longer prefix of `frames` is final. On
    /// one thread robots are finished in id order, one call per robot, so a transport can
    /// send the first frames while the rest are sensed; on several, one call at the end.
    pub fn sense_with(
        &mut self,
        tick: u64,
        arena: &Arena,
        bodies: &[Body],
        frames: &mut [SensorFrame],
        ready: &mut dyn FnMut(&[SensorFrame]),
    ) {
        self.models.begin(tick, bodies);
        if self.gather > 0.0 {
            if (arena.min, arena.max) != self.grid_bounds {
                let cell = grid_cell(self.gather, arena.min, arena.max);
                self.grid = RobotGrid::new(arena.min.into(), arena.max.into(), cell);
                self.grid_bounds = (arena.min, arena.max);
            }
            self.grid.clear(bodies.len());
            for (i, b) in bodies.iter().enumerate() {
                if b.is_solid() {
                    self.grid.insert(i, &b.pose.centre());
                }
            }
        }
        self.solids.clear();
        let shape = &self.shape;
        self.solids.extend(bodies.iter().map(|b| {
            let centre = b.pose.centre();
            let heading = heading(b.pose.yaw);
            Solid {
                centre,
                heading,
                gripper: shape.gripper_centre(&centre, &heading),
                yaw: b.pose.yaw,
                alive: b.is_alive(),
                solid: b.is_solid(),
            }
        }));
        self.refresh_boxes(arena);
        let n = bodies.len().min(frames.len());
        for (i, frame) in frames.iter_mut().enumerate().take(n) {
            if bodies[i].is_alive() {
                frame.tick = tick;
                frame.robot_id = bodies[i].id;
            }
        }
        self.slots
            .resize_with(n.max(self.slots.len()), Slots::default);
        for slot in &mut self.slots {
            self.models.reset(slot);
        }
        let scene = Scene {
            shape: &self.shape,
            solids: &self.solids,
            boxes: &self.boxes,
            cylinders: &self.cylinders,
            arena,
            drive: self.models.drive(),
            leds: self.models.leds.as_ref().map_or(&[], |l| l.colours()),
            n,
            grid: &self.grid,
            gather: self.gather,
            ring_width: self.ring_width,
            box_reach: self.box_reach,
        };
        let models = &self.models;
        let slots = &mut self.slots[..n];
        let Some(pool) = self.pool.as_ref().filter(|_| n >= PARALLEL_MIN) else {
            // In id order: when robot `r` is sensed, every robot before it has handed over
            // what it decided about `r`, so `r`'s frame is final at once.
            for r in 0..n {
                scene.sense_one(r, models, &mut self.work, &mut slots[r], &mut frames[r]);
                models.hand_over(r, slots);
                if scene.solids[r].alive {
                    models.deliver(r, &slots[r], &mut frames[r]);
                }
                ready(&frames[..=r]);
            }
            return;
        };
        let frames = &mut frames[..n];
        pool.install(|| {
            use rayon::prelude::*;
            frames
                .par_iter_mut()
                .zip(slots.par_iter_mut())
                .enumerate()
                .for_each(|(i, (frame, slot))| {
                    POOL_WORK.with_borrow_mut(|work| scene.sense_one(i, models, work, slot, frame))
                });
        });
        if !models.has_medium() {
            ready(frames);
            return;
        }
        for r in 0..n {
            models.hand_over(r, slots);
        }
        let slots = &*slots;
        let solids = scene.solids;
        pool.install(|| {
            use rayon::prelude::*;
            frames.par_iter_mut().enumerate().for_each(|(r, f)| {
                if solids[r].alive {
                    models.deliver(r, &slots[r], f)
                }
            });
        });
        ready(frames);
    }

    fn refresh_boxes(&mut self, arena: &Arena) {
        if !self.boxes_from.matches(arena) {
            self.boxes = arena.box_index(self.box_reach);
            self.boxes_from = Layout::of(arena);
        }
        if self.cylinders != arena.cylinders {
            self.cylinders.clone_from(&arena.cylinders);
        }
    }
}

/// The robot grid's cell: the gather radius, or the whole floor when no device gathers.
fn grid_cell(gather: f64, min: [f64; 2], max: [f64; 2]) -> f64 {
    if gather > 0.0 {
        gather
    } else {
        (max[0] - min[0]).max(max[1] - min[1])
    }
}

impl Scene<'_> {
    /// Robot `i`'s readings of every declared device into `frame`: its neighbourhood
    /// gathered once, then each device's model in list order.
    fn sense_one(
        &self,
        i: usize,
        models: &Models,
        work: &mut Work,
        slot: &mut Slots,
        frame: &mut SensorFrame,
    ) {
        let me = &self.solids[i];
        if !me.alive {
            return;
        }
        let c = me.centre;
        let near = &mut work.near;
        near.ring_width = self.ring_width;
        near.gathered.clear();
        near.robots.clear();
        near.boxes.clear();
        if self.gather > 0.0 {
            let g2 = self.gather * self.gather;
            let solids = self.solids;
            let gathered = &mut near.gathered;
            let ring_width = self.ring_width;
            self.grid.for_each_within(&c, self.gather, |j| {
                if j != i && j < solids.len() {
                    let rel = solids[j].centre - c;
                    let d2 = rel.dot(&rel);
                    if d2 < g2 {
                        let dist = d2.sqrt();
                        gathered.push(Near {
                            index: j as u32,
                            ring: ((dist / ring_width) as u32).min(RINGS as u32),
                            rel,
                            dist,
                        });
                    }
                }
            });
            // Nearest rings first, so that every per-device loop stops at its reach instead
            // of culling the whole list.
            ring_order(&near.gathered, &mut near.robots);
        }
        if self.box_reach > 0.0 {
            for &b in self.boxes.candidates(&c) {
                let dist = self.boxes.geoms[b as usize].distance_to(&c);
                if dist < self.box_reach {
                    near.boxes.push(NearBox { index: b, dist });
                }
            }
        }
        near.cylinders.clear();
        if self.box_reach > 0.0 && !self.cylinders.is_empty() {
            for (k, g) in self.cylinders.iter().enumerate() {
                let dist = g.distance_to(&c);
                if dist < self.box_reach {
                    near.cylinders.push(NearBox {
                        index: k as u32,
                        dist,
                    });
                }
            }
        }
        let view = View {
            index: i,
            me,
            near,
            scene: self,
        };
        models.sense(&view, &mut work.devices, slot, frame);
    }
}

/// The can-hear relation of the last sensed tick: the pairs whose messages the medium
/// delivered, so that the metrics' chain graph never decides a line of sight again.
impl Hears for Rig {
    fn hears(&self, a: usize, b: usize) -> bool {
        self.models.hears(a, b, &self.slots)
    }

    fn reaches(&self, a: usize, p: &Point) -> bool {
        self.models.reaches(
            a,
            p,
            &self.shape,
            &self.solids,
            &self.boxes,
            &self.cylinders,
        )
    }

    /// A medium hears only robots it gathered, and the gather takes none as far as its radius.
    fn range(&self) -> f64 {
        self.gather
    }
}

#[cfg(test)]
pub(crate) fn with_view<R>(
    s: &Scenario,
    arena: &Arena,
    me: &Solid,
    near: &Nearby,
    f: impl FnOnce(&View<'_>) -> R,
) -> R {
    let shape = robot_shape(s);
    let boxes = BoxIndex::default();
    let grid = RobotGrid::new(arena.min.into(), arena.max.into(), 1.0);
    let scene = Scene {
        shape: &shape,
        solids: std::slice::from_ref(me),
        boxes: &boxes,
        cylinders: &arena.cylinders,
        arena,
        drive: &[],
        leds: &[],
        n: 1,
        grid: &grid,
        gather: 0.0,
        ring_width: 1.0,
        box_reach: 0.0,
    };
    f(&View {
        index: 0,
        me,
        near,
        scene: &scene,
    })
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    proptest! {
        /// The ring order keeps every robot, orders them by ring and, within a ring, as they
        /// were gathered; and every cut-off's prefix holds every robot that the loop's exact
        /// test keeps, so a culling loop over the prefix sees what one over the whole list
        /// would.
        #[test]
        fn every_cut_off_keeps_every_robot_in_reach(
            fractions in prop::collection::vec(0.0f64..1.0, 0..90),
            reach_fraction in 0.0f64..1.1,
        ) {
            let rig = Rig::new(&Scenario::default_landmarks(), 50);
            let e = rig.shape.extent();
            let near = Nearby { ring_width: rig.ring_width, ..Nearby::default() };
            let from: Vec<Near> = fractions
                .iter()
                .enumerate()
                .map(|(k, f)| {
                    let dist = f * rig.gather;
                    Near {
                        index: k as u32,
                        ring: ((dist / rig.ring_width) as u32).min(RINGS as u32),
                        rel: Vector::new(dist, 0.0),
                        dist,
                    }
                })
                .collect();
            let mut to = Vec::new();
            ring_order(&from, &mut to);
            prop_assert_eq!(to.len(), from.len());
            for w in to.windows(2) {
                prop_assert!(
                    w[0].ring < w[1].ring || (w[0].ring == w[1].ring && w[0].index < w[1].index)
                );
            }
            let reach = reach_fraction * rig.gather;
            let limit = near.ring_limit(reach + 1e-7 + e);
            let prefix = to.iter().take_while(|n| n.ring <= limit).count();
            let kept = to.iter().filter(|n| n.dist - e < reach + 1e-7).count();
            let kept_in_prefix = to[..prefix]
                .iter()
                .filter(|n| n.dist - e < reach + 1e-7)
                .count();
            prop_assert_eq!(kept_in_prefix, kept);
        }
    }
}
