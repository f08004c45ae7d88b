//! The foot-bot's sensors, computed from the world's ground truth.
//!
//! Everything is reproduced from ARGoS's own sensor models, checked against its golden readings
//! by `launch conformance` (see `crate::sim::conformance`). One tick costs one pass over the robots: each robot
//! gathers the robots and boxes its sensors can reach from a grid, culls them per sensor by
//! distance and by the narrow fan its scanner rays sweep in a tick, and only then casts rays.
//! All buffers are kept between ticks, so the hot path does not allocate.

pub mod ground;
pub mod proximity;
pub mod rab;
pub mod scanner;

use protocol::devices::proximity as proximity_device;
use protocol::devices::{distance_scanner, range_and_bearing};
use protocol::{ScannerDrive, SensorFrame};

use crate::sim::arena::{Arena, Layout, robot_shape, sensing_reach};
use crate::sim::body::Body;
use crate::sim::geometry::{
    BoxIndex, CULL_MARGIN, Heading, Point, RobotGrid, RobotShape, Vector, direction, heading,
};
use crate::sim::hearing::{Hears, line_of_sight};
use crate::sim::scenario::Scenario;

use self::scanner::{MAX_RAYS, Turret};

/// One solid robot as the sensors see it this tick.
#[derive(Clone, Copy, Debug, Default)]
struct Solid {
    centre: Point,
    heading: Heading,
    gripper: Point,
    yaw: f64,
    /// Orientation quaternion, as ARGoS's RAB sensor uses it (live robots only).
    quat: rab::Quat,
    alive: bool,
    /// Whether it blocks rays (alive or failed inert).
    solid: bool,
}

/// A robot near the one being sensed.
#[derive(Clone, Copy, Debug)]
struct Near {
    index: u32,
    /// `dist` in rings of [`Optics::ring_width`], rounded down: the key `near` is ordered by.
    ring: u32,
    /// Centre relative to the sensing robot's centre, and its distance.
    rel: Vector,
    dist: f64,
}

/// Distance rings a robot's gather radius is cut into (see [`ring_order`]).
const RINGS: usize = 64;

/// Orders `from` by ring into `to`, in one counting pass: every per-sensor loop then stops at
/// the first ring beyond its reach ([`Optics::ring_limit`]). A comparison sort by exact
/// distance did the same and cost more (a sixth of all sensing among 200 robots). Each loop
/// still checks every candidate's exact distance, and no reading depends on the order in
/// which candidates come (each is a minimum or an "any"), so the readings are the same bit for
/// bit.
fn ring_order(from: &[Near], to: &mut Vec<Near>) {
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

/// A box near the one being sensed.
#[derive(Clone, Copy, Debug)]
struct NearBox {
    index: u32,
    dist: f64,
}

/// Which side of a scanner line a candidate may lie on.
#[derive(Clone, Copy, Debug)]
struct LineCandidate {
    index: u32,
    forward: bool,
    backward: bool,
}

/// What the sensors are, fixed for a run: read by every sensing thread at once.
struct Optics {
    shape: RobotShape,
    prox_dirs: [Vector; proximity_device::SENSORS],
    prox_angles: [f64; proximity_device::SENSORS],
    prox_count: usize,
    prox_range: f64,
    prox_height: f64,
    ground_offsets: [Vector; 4],
    short_range: f64,
    long_range: f64,
    long_min: f64,
    scan_height: f64,
    rab_range: f64,
    rab_height: f64,
    /// Radius around a robot within which other robots can matter to any of its sensors.
    gather: f64,
    /// Width of one of the [`RINGS`] distance rings the gather radius is cut into.
    ring_width: f64,
    /// Radius within which boxes can matter.
    box_reach: f64,
}

impl Optics {
    /// The last ring that can hold a robot closer than `dist`, with one ring of slack for
    /// rounding: the culling tests subtract where this adds.
    fn ring_limit(&self, dist: f64) -> u32 {
        ((dist / self.ring_width) as u32).saturating_add(1)
    }
}

/// One thread's working lists, kept between ticks so that the hot path does not allocate.
#[derive(Default)]
struct Scratch {
    /// The gathered robots in the grid's order, then in ring order in `near`.
    gathered: Vec<Near>,
    near: Vec<Near>,
    near_boxes: Vec<NearBox>,
    fwd: Vec<LineCandidate>,
    partners: Vec<u32>,
}

/// A robot heard over range and bearing: the sender's index and its centre relative to the
/// receiver's.
#[derive(Clone, Copy, Debug)]
struct Heard {
    from: u32,
    rel: Vector,
}

/// Below this many robots a tick is sensed on one thread: handing work to another thread
/// costs more than it saves.
const PARALLEL_MIN: usize = 16;

pub struct SensorRig {
    optics: Optics,
    /// The scenario's turret, and per robot its own when its controller drives it.
    turret: Turret,
    own_turrets: Vec<Option<Turret>>,
    drives: Vec<ScannerDrive>,
    grid: RobotGrid,
    grid_bounds: ([f64; 2], [f64; 2]),
    solids: Vec<Solid>,
    scratch: Scratch,
    /// Per robot, the higher-index robots it can message (line of sight decided from the lower
    /// index, as ARGoS's medium does), and the lower-index robots that can message it.
    heard_up: Vec<Vec<Heard>>,
    heard_down: Vec<Vec<Heard>>,
    /// The arena's boxes prepared for ray casts, and the boxes they were built from, so
    /// that a box added (or moved) between ticks is picked up.
    boxes: BoxIndex,
    boxes_from: Layout,
    /// Threads that share a tick's sensing; `None` senses on the caller's thread.
    pool: Option<rayon::ThreadPool>,
}

/// Everything one tick's sensing reads, shared by the threads that sense it.
struct Scene<'a> {
    optics: &'a Optics,
    turret: &'a Turret,
    own_turrets: &'a [Option<Turret>],
    grid: &'a RobotGrid,
    solids: &'a [Solid],
    boxes: &'a BoxIndex,
    arena: &'a Arena,
    /// Robots with a frame this tick: `min(bodies, frames)`.
    n: usize,
}

impl SensorRig {
    pub fn new(scenario: &Scenario, robots: usize) -> SensorRig {
        let shape = robot_shape(scenario);
        let p = &scenario.proximity;
        let prox_count = (p.count as usize).min(proximity_device::SENSORS);
        let mut prox_dirs = [Vector::zeros(); proximity_device::SENSORS];
        let mut prox_angles = [0.0; proximity_device::SENSORS];
        for i in 0..prox_count {
            prox_angles[i] = proximity::sensor_angle(p.first_angle_deg, p.spacing_deg, i);
            prox_dirs[i] = direction(&heading(prox_angles[i]));
        }
        let s = &scenario.scanner;
        let e = shape.extent();
        let longest = s.long_range.max(s.short_range).max(p.range);
        let gather = (shape.radius + longest + e).max(scenario.rab.range + 2.0 * e) + 1e-9;
        let min = scenario.arena.min;
        let max = scenario.arena.max;
        SensorRig {
            optics: Optics {
                shape,
                prox_dirs,
                prox_angles,
                prox_count,
                prox_range: p.range,
                prox_height: p.height,
                ground_offsets: scenario.ground.offsets.map(Vector::from),
                short_range: s.short_range,
                long_range: s.long_range,
                long_min: s.long_min,
                scan_height: s.height,
                rab_range: scenario.rab.range,
                rab_height: scenario.rab.height,
                gather,
                ring_width: gather / RINGS as f64,
                box_reach: sensing_reach(scenario),
            },
            turret: Turret::new(s, scenario.dt()),
            own_turrets: Vec::new(),
            drives: Vec::new(),
            grid: RobotGrid::new(min.into(), max.into(), gather),
            grid_bounds: (min, max),
            solids: Vec::with_capacity(robots),
            scratch: Scratch::default(),
            heard_up: Vec::new(),
            heard_down: Vec::new(),
            boxes: BoxIndex::default(),
            boxes_from: Layout::default(),
            pool: None,
        }
    }

    /// Senses each tick on `threads` threads (1: on the caller's own). The readings are the
    /// same bit for bit whatever the count: every robot's frame is computed by one thread from
    /// the same inputs, and range-and-bearing lists are assembled in sender order afterwards.
    /// Worth it where the world has a core to itself while it steps, as the world server does
    /// while its agents wait for their frames.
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

    /// Fills `frames[i]` with what robot `i + 1` senses at `tick`, bodies as they are after
    /// this tick's motion. `payloads[i]` is what robot `i + 1` broadcasts (set by its previous
    /// controller step); failed robots send nothing and need no frame.
    pub fn sense(
        &mut self,
        tick: u64,
        arena: &Arena,
        bodies: &[Body],
        payloads: &[[u8; range_and_bearing::PAYLOAD_BYTES]],
        frames: &mut [SensorFrame],
    ) {
        self.sense_with(tick, arena, bodies, payloads, frames, &mut |_| {});
    }

    /// As [`Self::sense`], telling `ready` each time a longer prefix of `frames` is final. On
    /// one thread robots are finished in id order, one call per robot, so a transport can
    /// send the first frames while the rest are sensed; on several, one call at the end.
    pub fn sense_with(
        &mut self,
        tick: u64,
        arena: &Arena,
        bodies: &[Body],
        payloads: &[[u8; range_and_bearing::PAYLOAD_BYTES]],
        frames: &mut [SensorFrame],
        ready: &mut dyn FnMut(&[SensorFrame]),
    ) {
        self.turn_turrets(tick, bodies.len());
        if (arena.min, arena.max) != self.grid_bounds {
            self.grid = RobotGrid::new(arena.min.into(), arena.max.into(), self.optics.gather);
            self.grid_bounds = (arena.min, arena.max);
        }
        self.grid.clear(bodies.len());
        for (i, b) in bodies.iter().enumerate() {
            if b.is_solid() {
                self.grid.insert(i, &b.pose.centre());
            }
        }
        self.solids.clear();
        let shape = &self.optics.shape;
        self.solids.extend(bodies.iter().map(|b| {
            let centre = b.pose.centre();
            let heading = heading(b.pose.yaw);
            let alive = b.is_alive();
            Solid {
                centre,
                heading,
                gripper: shape.gripper_centre(&centre, &heading),
                yaw: b.pose.yaw,
                quat: if alive {
                    rab::yaw_quat(b.pose.yaw)
                } else {
                    [1.0, 0.0, 0.0, 0.0]
                },
                alive,
                solid: b.is_solid(),
            }
        }));
        self.refresh_boxes(arena);
        let n = bodies.len().min(frames.len());
        for (i, frame) in frames.iter_mut().enumerate().take(n) {
            if bodies[i].is_alive() {
                frame.tick = tick;
                frame.robot_id = bodies[i].id;
                frame.range_and_bearing.clear();
            }
        }
        for list in [&mut self.heard_up, &mut self.heard_down] {
            list.resize_with(n.max(list.len()), Vec::new);
            list.iter_mut().for_each(Vec::clear);
        }
        let scene = Scene {
            optics: &self.optics,
            turret: &self.turret,
            own_turrets: &self.own_turrets,
            grid: &self.grid,
            solids: &self.solids,
            boxes: &self.boxes,
            arena,
            n,
        };
        let solids = &self.solids;
        // Robot `r`'s messages: from the lower indices that see it, then from the higher ones
        // it sees, both in ascending sender order.
        let deliver = |r: usize, down: &[Heard], up: &[Heard], frame: &mut SensorFrame| {
            let q = solids[r].quat;
            for h in down.iter().chain(up) {
                let (range_cm, bearing) = rab::range_bearing(q, &h.rel);
                frame.range_and_bearing.push(range_and_bearing::Message {
                    range_cm,
                    bearing,
                    data: payloads.get(h.from as usize).copied().unwrap_or_default(),
                    _reserved: [0; 6],
                });
            }
        };
        let (up, down) = (&mut self.heard_up[..n], &mut self.heard_down[..n]);
        let Some(pool) = self.pool.as_ref().filter(|_| n >= PARALLEL_MIN) else {
            // In id order: when robot `r` is sensed, every lower robot has said whether it
            // sees `r`, so `r`'s frame is final at once.
            for r in 0..n {
                scene.sense_one(r, &mut self.scratch, &mut frames[r], &mut up[r]);
                hand_down(r, up, down);
                deliver(r, &down[r], &up[r], &mut frames[r]);
                ready(&frames[..=r]);
            }
            return;
        };
        let frames = &mut frames[..n];
        pool.install(|| {
            use rayon::prelude::*;
            frames
                .par_iter_mut()
                .zip(up.par_iter_mut())
                .enumerate()
                .for_each_init(Scratch::default, |scratch, (i, (frame, up))| {
                    scene.sense_one(i, scratch, frame, up)
                });
        });
        for r in 0..n {
            hand_down(r, up, down);
        }
        let (up, down) = (&*up, &*down);
        pool.install(|| {
            use rayon::prelude::*;
            frames
                .par_iter_mut()
                .enumerate()
                .for_each(|(r, f)| deliver(r, &down[r], &up[r], f));
        });
        ready(frames);
    }

    /// What robot `i + 1`'s controller asked of its distance scanner in its last step;
    /// applies from the next sensed tick on.
    pub fn drive_scanner(&mut self, i: usize, drive: ScannerDrive) {
        if self.drives.len() <= i {
            self.drives.resize(i + 1, ScannerDrive::Scenario);
        }
        self.drives[i] = drive;
    }

    /// Brings every turret to `tick`. A robot whose controller starts driving its scanner
    /// takes the scenario's turret as it stood at the previous tick, so a drive equal to the
    /// scenario's changes nothing.
    fn turn_turrets(&mut self, tick: u64, robots: usize) {
        self.own_turrets
            .resize_with(robots.max(self.own_turrets.len()), || None);
        for (own, drive) in self.own_turrets.iter_mut().zip(&self.drives) {
            if *drive == ScannerDrive::Scenario {
                *own = None;
                continue;
            }
            let t = own.get_or_insert_with(|| {
                let mut t = self.turret.clone();
                t.set_tick(tick.saturating_sub(1));
                t
            });
            t.next_tick(*drive);
        }
        self.turret.set_tick(tick);
    }

    fn refresh_boxes(&mut self, arena: &Arena) {
        if !self.boxes_from.matches(arena) {
            self.boxes = arena.box_index(self.optics.box_reach);
            self.boxes_from = Layout::of(arena);
        }
    }
}

/// The can-hear relation of the last sensed tick: the pairs whose messages the sensors
/// delivered, so that the metrics' chain graph never decides a line of sight again.
impl Hears for SensorRig {
    fn hears(&self, a: usize, b: usize) -> bool {
        let (lo, hi) = (a.min(b), a.max(b));
        self.heard_up
            .get(lo)
            .is_some_and(|up| up.binary_search_by_key(&(hi as u32), |h| h.from).is_ok())
    }

    fn reaches(&self, a: usize, p: &Point) -> bool {
        let o = &self.optics;
        let Some(me) = self.solids.get(a) else {
            return false;
        };
        let c = me.centre;
        let rel = p - c;
        // NaN (a body with a non-finite pose) is never in range.
        if rel.dot(&rel).sqrt().partial_cmp(&o.rab_range) != Some(std::cmp::Ordering::Less) {
            return false;
        }
        let reach = o.shape.extent() + CULL_MARGIN;
        let boxes = self
            .boxes
            .candidates(&c)
            .iter()
            .map(|&k| &self.boxes.geoms[k as usize]);
        let robots = self
            .solids
            .iter()
            .enumerate()
            .filter(|&(k, s)| {
                k != a && s.solid && segment_point_distance(&c, p, &s.centre) <= reach
            })
            .map(|(_, s)| (s.centre, s.gripper));
        line_of_sight(&c, p, None, &o.shape, o.rab_height, boxes, robots)
    }
}

/// Distance from `p` to the segment from `a` to `b`.
fn segment_point_distance(a: &Point, b: &Point, p: &Point) -> f64 {
    let e = b - a;
    let q = p - a;
    let len2 = e.dot(&e);
    let t = if len2 > 0.0 {
        (q.dot(&e) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (q - e * t).norm()
}

/// Robot `r`'s sighting of each higher robot, as that robot's sighting of `r`.
fn hand_down(r: usize, up: &[Vec<Heard>], down: &mut [Vec<Heard>]) {
    for h in &up[r] {
        down[h.from as usize].push(Heard {
            from: r as u32,
            rel: -h.rel,
        });
    }
}

impl Scene<'_> {
    /// Robot `i`'s proximity, ground and scanner readings into `frame`, and into `up` the
    /// higher-index robots that can message it, by line of sight decided from `i`.
    fn sense_one(&self, i: usize, s: &mut Scratch, frame: &mut SensorFrame, up: &mut Vec<Heard>) {
        let me = self.solids[i];
        if !me.alive {
            return;
        }
        let o = self.optics;
        let c = me.centre;
        // Gather.
        s.gathered.clear();
        let g2 = o.gather * o.gather;
        let solids = self.solids;
        let gathered = &mut s.gathered;
        self.grid.for_each_within(&c, o.gather, |j| {
            if j != i && j < solids.len() {
                let rel = solids[j].centre - c;
                let d2 = rel.dot(&rel);
                if d2 < g2 {
                    let dist = d2.sqrt();
                    gathered.push(Near {
                        index: j as u32,
                        ring: ((dist / o.ring_width) as u32).min(RINGS as u32),
                        rel,
                        dist,
                    });
                }
            }
        });
        // Nearest rings first, so that every per-sensor loop below stops at its reach instead
        // of culling the whole list.
        ring_order(&s.gathered, &mut s.near);
        s.near_boxes.clear();
        for &b in self.boxes.candidates(&c) {
            let dist = self.boxes.geoms[b as usize].distance_to(&c);
            if dist < o.box_reach {
                s.near_boxes.push(NearBox { index: b, dist });
            }
        }

        self.proximity(s, &c, &me.heading, frame);
        ground::sense(
            self.arena,
            &c,
            &me.heading,
            &o.ground_offsets,
            &mut frame.motor_ground.values,
        );
        let turret = self.own_turrets.get(i).and_then(Option::as_ref);
        self.scanner(turret.unwrap_or(self.turret), s, &c, me.yaw, frame);
        self.rab(i, s, up);
    }

    fn proximity(&self, s: &Scratch, c: &Point, h: &Heading, frame: &mut SensorFrame) {
        let o = self.optics;
        let index = self.boxes;
        let r = o.shape.radius;
        let e = o.shape.extent();
        let reach = r + o.prox_range;
        let robots_block = o.prox_height <= o.shape.height;
        let mut any = false;
        if robots_block {
            any = s.near.iter().any(|n| n.dist - e < reach + CULL_MARGIN);
        }
        any = any
            || s.near_boxes.iter().any(|b| {
                b.dist < reach + CULL_MARGIN
                    && index.geoms[b.index as usize].blocks_at(o.prox_height)
            });
        for k in 0..proximity_device::SENSORS {
            frame.proximity.sensors[k] = proximity_device::Sensor {
                value: 0.0,
                angle: o.prox_angles[k],
            };
        }
        if !any {
            return;
        }
        let reach_end = r + o.prox_range;
        for k in 0..o.prox_count {
            let dir = h * o.prox_dirs[k];
            let a = c + dir * r;
            let b = c + dir * reach_end;
            let mut best = 1.0;
            let mut hit = false;
            if robots_block {
                let limit = o.ring_limit(reach + CULL_MARGIN + e);
                for n in s.near.iter().take_while(|n| n.ring <= limit) {
                    // Out of reach, behind the sensor, or off to the side of its ray.
                    let maybe = (n.dist - e < reach + CULL_MARGIN)
                        & (dir.dot(&n.rel) >= -e)
                        & (dir.perp(&n.rel).abs() <= e + CULL_MARGIN);
                    if !maybe {
                        continue;
                    }
                    let other = &self.solids[n.index as usize];
                    if let Some(t) = o
                        .shape
                        .segment_entry(&a, &b, &other.centre, &other.gripper)
                        .filter(|&t| t < best)
                    {
                        best = t;
                        hit = true;
                    }
                }
            }
            for nb in &s.near_boxes {
                let g = &index.geoms[nb.index as usize];
                if nb.dist >= reach + CULL_MARGIN || !g.blocks_at(o.prox_height) {
                    continue;
                }
                if let Some(t) = g.segment_entry(&a, &b).filter(|&t| t < best) {
                    best = t;
                    hit = true;
                }
            }
            let len = (b - a).dot(&(b - a)).sqrt();
            frame.proximity.sensors[k].value = proximity::reading(hit.then_some(best * len));
        }
    }

    fn scanner(&self, t: &Turret, s: &mut Scratch, c: &Point, yaw: f64, frame: &mut SensorFrame) {
        let o = self.optics;
        let n = t.n;
        if n == 0 {
            frame.distance_scanner.short_len = 0;
            frame.distance_scanner.long_len = 0;
            return;
        }
        let mut short = [0.0; 2 * MAX_RAYS];
        let mut long = [0.0; 2 * MAX_RAYS];
        // As CalculateRays*: ray 0 along the heading plus the turret angle, each next ray the
        // previous one turned by the span; the long-range sensors along the perpendicular.
        let mut dirs = [Vector::zeros(); MAX_RAYS];
        dirs[0] = direction(&heading(yaw + t.start));
        for k in 1..n {
            dirs[k] = t.span * dirs[k - 1];
        }
        let mid = t.half * dirs[0];
        let perp = |v: Vector| Vector::new(-v.y, v.x);
        let mut pdirs = [Vector::zeros(); MAX_RAYS];
        for (p, d) in pdirs.iter_mut().zip(&dirs[..n]) {
            *p = perp(*d);
        }
        let hw = t.half_width;
        self.scan_line(s, c, mid, hw, &dirs[..n], o.short_range, 0.0, &mut short);
        let (range, min) = (o.long_range, o.long_min);
        self.scan_line(s, c, perp(mid), hw, &pdirs[..n], range, min, &mut long);
        let emit = |slots: &[scanner::Slot], values: &[f64], out: &mut [distance_scanner::Ray]| {
            for (o, s) in out.iter_mut().zip(slots) {
                *o = distance_scanner::Ray {
                    angle: s.angle,
                    distance_cm: values[s.source as usize],
                };
            }
        };
        let ss = t.short.as_slice();
        let ls = t.long.as_slice();
        emit(ss, &short, &mut frame.distance_scanner.short);
        emit(ls, &long, &mut frame.distance_scanner.long);
        frame.distance_scanner.short_len = ss.len() as u32;
        frame.distance_scanner.long_len = ls.len() as u32;
    }

    /// Casts the rays of the two opposite sensors that share a line: `dirs[k]` (readings
    /// `out[k]`) and `-dirs[k]` (readings `out[n + k]`). `mid` is the fan's central direction.
    #[allow(clippy::too_many_arguments)]
    fn scan_line(
        &self,
        s: &mut Scratch,
        c: &Point,
        mid: Vector,
        half_width: f64,
        dirs: &[Vector],
        range: f64,
        min: f64,
        out: &mut [f64; 2 * MAX_RAYS],
    ) {
        let o = self.optics;
        let index = self.boxes;
        let n = dirs.len();
        let r = o.shape.radius;
        let e = o.shape.extent();
        let reach = r + range;
        // A ray within `half_width` of `mid` strays at most reach * half_width from the line.
        let slack = reach * half_width.min(1.0) + CULL_MARGIN;
        s.fwd.clear();
        if (0.0..=o.shape.height).contains(&o.scan_height) {
            let limit = o.ring_limit(reach + CULL_MARGIN + e);
            for nb in s.near.iter().take_while(|nb| nb.ring <= limit) {
                let maybe =
                    (nb.dist - e < reach + CULL_MARGIN) & (mid.perp(&nb.rel).abs() <= e + slack);
                if !maybe {
                    continue;
                }
                let along = mid.dot(&nb.rel);
                s.fwd.push(LineCandidate {
                    index: nb.index,
                    forward: along > -e - slack,
                    backward: along < e + slack,
                });
            }
        }
        let robots = s.fwd.len();
        let normal = Vector::new(-mid.y, mid.x);
        for nb in &s.near_boxes {
            let g = &index.geoms[nb.index as usize];
            if nb.dist >= reach + CULL_MARGIN || !g.blocks_at(o.scan_height) {
                continue;
            }
            let rel = g.centre() - c;
            if normal.dot(&rel).abs() > g.extent_along(&normal) + slack {
                continue;
            }
            let along = mid.dot(&rel);
            let ext = g.extent_along(&mid);
            s.fwd.push(LineCandidate {
                index: nb.index,
                forward: along + ext > -slack,
                backward: along - ext < slack,
            });
        }
        for (k, d) in dirs.iter().enumerate() {
            for (side, dir) in [(0, *d), (n, -d)] {
                let forward = side == 0;
                let a = c + dir * r;
                let b = c + dir * reach;
                let mut best = 1.0;
                let mut hit = false;
                for (m, cand) in s.fwd.iter().enumerate() {
                    if (forward && !cand.forward) || (!forward && !cand.backward) {
                        continue;
                    }
                    let found = if m < robots {
                        let other = &self.solids[cand.index as usize];
                        o.shape.segment_entry(&a, &b, &other.centre, &other.gripper)
                    } else {
                        index.geoms[cand.index as usize].segment_entry(&a, &b)
                    };
                    if let Some(t) = found.filter(|&t| t < best) {
                        best = t;
                        hit = true;
                    }
                }
                let len = (b - a).dot(&(b - a)).sqrt();
                out[side + k] = scanner::reading(hit.then_some(best * len), min);
            }
        }
    }

    /// The live robots of higher index than `i` in range and in sight, into `up` in ascending
    /// index order: the line of sight is decided once per pair from the lower index, as ARGoS's
    /// RAB medium does, and both sides then hear each other. The messages themselves are
    /// delivered once every robot's list is known (see [`SensorRig::sense`]).
    fn rab(&self, i: usize, s: &mut Scratch, up: &mut Vec<Heard>) {
        s.partners.clear();
        for (m, nb) in s.near.iter().enumerate() {
            let j = nb.index as usize;
            if j > i && j < self.n && self.solids[j].alive && nb.dist < self.optics.rab_range {
                s.partners.push(m as u32);
            }
        }
        if s.partners.is_empty() {
            return;
        }
        let near = &s.near;
        s.partners.sort_unstable_by_key(|&m| near[m as usize].index);
        for &m in &s.partners {
            let nb = s.near[m as usize];
            if self.visible(s, i, nb) {
                up.push(Heard {
                    from: nb.index,
                    rel: nb.rel,
                });
            }
        }
    }

    /// Line of sight from robot `i` to its neighbour `to` ([`line_of_sight`]), with the
    /// neighbours and boxes already gathered for `i` as candidates, culled to those near the
    /// segment.
    fn visible(&self, s: &Scratch, i: usize, to: Near) -> bool {
        let o = self.optics;
        let index = self.boxes;
        let a = self.solids[i].centre;
        let target = self.solids[to.index as usize];
        let b = target.centre;
        let len = to.dist;
        let u = if len > 0.0 { to.rel / len } else { Vector::x() };
        let normal = Vector::new(-u.y, u.x);
        // Anything hit before the target is closer than its centre. Non-short-circuit `&`
        // keeps each test one predictable branch.
        let boxes = s.near_boxes.iter().filter_map(|nb| {
            let g = &index.geoms[nb.index as usize];
            let rel = g.centre() - a;
            let maybe = (nb.dist < len + CULL_MARGIN)
                & (normal.dot(&rel).abs() <= g.extent_along(&normal) + CULL_MARGIN);
            maybe.then_some(g)
        });
        let e = o.shape.extent() + CULL_MARGIN;
        let limit = o.ring_limit(len + e);
        let robots = s
            .near
            .iter()
            .take_while(move |nb| nb.ring <= limit)
            .filter_map(|nb| {
                let along = nb.rel.dot(&u);
                let maybe = (nb.dist - e < len)
                    & (along >= -e)
                    & (along <= len + e)
                    & (u.perp(&nb.rel).abs() <= e)
                    & (nb.index != to.index);
                let other = &self.solids[nb.index as usize];
                maybe.then_some((other.centre, other.gripper))
            });
        line_of_sight(
            &a,
            &b,
            Some((b, target.gripper)),
            &o.shape,
            o.rab_height,
            boxes,
            robots,
        )
    }
}

#[cfg(test)]
mod tests;
