//! The range-and-bearing device, a medium: its table (`[rab]`), and each tick's two phases, as
//! ARGoS's RAB medium has them: every robot broadcasts (the message its previous step set),
//! then every robot hears. Line of sight is decided once per pair from the lower index, and
//! the messages are delivered in sender order. A message travels as far as its sender's range
//! and only between robots of one data size: the table's, or a group's own
//! (`[robots.groups.devices] rab = { range, data_size }`, ARGoS's `rab_range` and
//! `rab_data_size` per `<foot-bot>`).

mod bearing;

use serde::{Deserialize, Deserializer, Serialize};

use protocol::devices::range_and_bearing::{Config, Message, PAYLOAD_BYTES, Reading, Setting};

use self::bearing::{Quat, range_bearing, range_bearing_3d, yaw_quat};
use super::noise::{self, Key, Purpose, Source};
use super::{Compare, Device, GoldenPart, Near, Problem, Reach, Solid, View};
use crate::sim::arena::{Arena, robot_shape};
use crate::sim::body::Body;
use crate::sim::geometry::{BoxIndex, CULL_MARGIN, CylinderGeom, Point, RobotShape, Vector};
use crate::sim::hearing::{Emitter, Hearing, line_of_sight, segment_point_distance};
use crate::sim::scenario::Scenario;
use crate::sim::validate::{positive, sensor_height};

/// `[rab]`: the range (a message is received when the centres are strictly closer), the
/// emitters' height (a box that tall blocks), the bytes a message carries (`data_size`, 10 by
/// default, at most protocol's `PAYLOAD_BYTES`), and ARGoS's noise: each message is dropped with
/// probability `packet_drop_prob`, and the vector to a message's sender gets a spherical
/// offset of length Normal(0, `noise_std_dev`) metres, inclination Uniform[0, pi] and
/// azimuth Uniform[0, 2 pi). Both 0 (the default): no noise and no draw.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    pub range: f64,
    pub height: f64,
    #[serde(
        default = "default_data_size",
        skip_serializing_if = "is_default_data_size"
    )]
    pub data_size: usize,
    #[serde(default, skip_serializing_if = "noise::is_zero")]
    pub noise_std_dev: f64,
    #[serde(default, skip_serializing_if = "noise::is_zero")]
    pub packet_drop_prob: f64,
}

/// Why a data size of `bytes` is refused.
fn too_large(bytes: f64) -> String {
    format!(
        "{bytes} bytes: a message carries at most {PAYLOAD_BYTES} \
         (protocol::devices::range_and_bearing::PAYLOAD_BYTES)"
    )
}

/// ARGoS's foot-bot's `rab_data_size`.
fn default_data_size() -> usize {
    PAYLOAD_BYTES
}

fn is_default_data_size(n: &usize) -> bool {
    *n == PAYLOAD_BYTES
}

impl Spec {
    fn emitter(&self) -> Emitter {
        Emitter {
            range: self.range,
            data_size: self.data_size,
        }
    }
}

/// Hearing computed on demand from the bodies alone ([`Hearing`]), for a scenario that
/// declares the device: every robot's emitter, its group's where it has one of its own.
pub fn hearing(scenario: &Scenario, arena: &Arena) -> Option<Hearing> {
    let spec = scenario.devices.range_and_bearing.as_ref()?;
    let mut own: Vec<Emitter> = Vec::new();
    for (robots, specs) in scenario.own_specs(&scenario.devices) {
        let Some(mine) = &specs.range_and_bearing else {
            continue;
        };
        if own.is_empty() {
            own = vec![spec.emitter(); scenario.robots.count as usize];
        }
        for i in robots {
            if let Some(e) = own.get_mut(i) {
                *e = mine.emitter();
            }
        }
    }
    let range = own.iter().map(|e| e.range).fold(spec.range, f64::max);
    Some(
        Hearing::new(
            range,
            spec.height,
            robot_shape(scenario),
            // Complete within the range of any robot, which bounds every segment tested.
            arena.box_index(range + 1e-6),
        )
        .with_cylinders(arena.cylinders.clone())
        .with_emitters(own),
    )
}

/// A robot of a pair in sight: the other's index, its centre relative to this one's, and
/// whether each one's message reaches the other (both, unless their ranges differ).
#[derive(Clone, Copy, Debug)]
pub struct Heard {
    from: u32,
    /// This robot receives `from`'s message.
    hears: bool,
    /// `from` receives this robot's message.
    heard: bool,
    rel: Vector,
}

/// Per robot, the robots it exchanges messages with this tick: `up`, those after it that it
/// sees (decided by itself, the lower index, as ARGoS's medium does), and `down`, those
/// before it that see it.
#[derive(Default)]
pub struct Slot {
    up: Vec<Heard>,
    down: Vec<Heard>,
}

/// One sensing thread's list of a robot's possible partners: each one's index in the
/// high half and its place in the neighbourhood's list in the low half, so that sorting the
/// plain numbers puts them in index order.
#[derive(Default)]
pub struct Scratch {
    partners: Vec<u64>,
}

pub struct Model {
    shape: RobotShape,
    /// The farthest any robot's message travels: the table's range, or the largest of the
    /// robots' own.
    range: f64,
    /// The table's range and data size.
    table: Emitter,
    /// Per robot, its emitter where robots differ; `None` while every one is the table's.
    own: Option<Vec<Emitter>>,
    height: f64,
    /// Orientation quaternions, as ARGoS's RAB sensor uses them (live robots only).
    quats: Vec<Quat>,
    /// What each robot broadcasts (set by its previous controller step); failed robots
    /// send nothing.
    payloads: Vec<[u8; PAYLOAD_BYTES]>,
    noise_std_dev: f64,
    packet_drop_prob: f64,
    noise: Source,
}

impl Model {
    /// Whether any message draws noise.
    fn noisy(&self) -> bool {
        self.noise_std_dev > 0.0 || self.packet_drop_prob > 0.0
    }

    /// `CRangeAndBearingMediumSensor::Update` for one message with noise: `None` when it is
    /// dropped, else its range and bearing from the vector to the sender with the offset.
    fn noisy_message(&self, d: &mut noise::Draws, q: Quat, rel: &Vector) -> Option<(f64, f64)> {
        if self.packet_drop_prob > 0.0 && d.bernoulli(self.packet_drop_prob) {
            return None;
        }
        let mut v = [rel.x, rel.y, 0.0];
        if self.noise_std_dev > 0.0 {
            let length = d.normal(0.0, self.noise_std_dev);
            let inclination = d.uniform([0.0, std::f64::consts::PI]);
            let azimuth = d.uniform([0.0, std::f64::consts::TAU]);
            v[0] += length * inclination.sin() * azimuth.cos();
            v[1] += length * inclination.sin() * azimuth.sin();
            v[2] += length * inclination.cos();
        }
        Some(range_bearing_3d(q, v))
    }
}

impl Device for Model {
    type Spec = Spec;
    type Reading = Reading;
    type Setting = Setting;
    type Config = Config;
    type Scratch = Scratch;
    type Slot = Slot;
    type GoldenCase = Plan;
    type GoldenFrame = Golden;

    fn check(r: &Spec, s: &Scenario) -> Result<(), Problem> {
        positive("range", r.range)?;
        if r.data_size > PAYLOAD_BYTES {
            return Err(("data_size".into(), too_large(r.data_size as f64)));
        }
        noise::check_std_dev("noise_std_dev", r.noise_std_dev)?;
        noise::check_probability("packet_drop_prob", r.packet_drop_prob)?;
        if !(r.range * 100.0).is_finite() {
            return Err((
                "range".into(),
                format!("{} m is too large to express in cm", r.range),
            ));
        }
        sensor_height("height", r.height, s.robots.body_height)
    }

    fn config(r: &Spec, _s: &Scenario) -> Config {
        Config::new(r.data_size)
    }

    fn new(r: &Spec, s: &Scenario, robots: usize) -> Model {
        Model {
            shape: robot_shape(s),
            range: r.range,
            table: r.emitter(),
            own: None,
            height: r.height,
            quats: Vec::with_capacity(robots),
            payloads: vec![[0; PAYLOAD_BYTES]; robots],
            noise_std_dev: r.noise_std_dev,
            packet_drop_prob: r.packet_drop_prob,
            noise: Source::new(Purpose::RAB),
        }
    }

    fn noise(&mut self) -> Option<&mut Source> {
        Some(&mut self.noise)
    }

    /// A `<foot-bot>`'s own `rab_range` and `rab_data_size`.
    const OWN_KEYS: &'static [&'static str] = &["range", "data_size"];

    fn own(&mut self, i: usize, spec: &Spec) {
        let e = spec.emitter();
        if e == self.table && self.own.is_none() {
            return;
        }
        let table = self.table;
        let n = self.payloads.len();
        if let Some(slot) = self.own.get_or_insert_with(|| vec![table; n]).get_mut(i) {
            *slot = e;
        }
        self.range = self.range.max(e.range);
    }

    const ARGOS_NOISE: &'static [&'static str] = &["noise_std_dev", "packet_drop_prob"];

    fn noise_key<'a>(spec: &'a mut Spec, name: &str) -> Option<Key<'a>> {
        Some(if name == "noise_std_dev" {
            Key::StdDev(&mut spec.noise_std_dev)
        } else {
            Key::Probability(&mut spec.packet_drop_prob)
        })
    }

    fn channels(r: &Reading, out: &mut dyn FnMut(String, f64)) {
        let m = r.messages();
        out("rab#count".into(), m.len() as f64);
        for (k, m) in m.iter().enumerate() {
            out(format!("rab[{}].range", k + 1), m.range_cm);
            out(format!("rab[{}].horizontal_bearing", k + 1), m.bearing);
            for (b, byte) in m.data.iter().enumerate() {
                out(format!("rab[{}].data[{}]", k + 1, b + 1), f64::from(*byte));
            }
        }
    }

    fn reach(&self) -> Reach {
        Reach {
            robots: self.range + 2.0 * self.shape.extent(),
            boxes: self.range,
        }
    }

    fn begin(&mut self, _tick: u64, bodies: &[Body]) {
        self.quats.clear();
        self.quats.extend(bodies.iter().map(|b| {
            if b.is_alive() {
                yaw_quat(b.pose.yaw)
            } else {
                [1.0, 0.0, 0.0, 0.0]
            }
        }));
    }

    fn reset(&self, slot: &mut Slot) {
        slot.up.clear();
        slot.down.clear();
    }

    /// The live robots of higher index than this one that exchange a message with it (in
    /// either's range, of its data size) and are in sight, into `slot.up` in ascending index
    /// order, with which way each message goes. The messages themselves are delivered once
    /// every robot's list is known ([`Device::deliver`]).
    fn sense(&self, v: &View<'_>, s: &mut Scratch, slot: &mut Slot, out: &mut Reading) {
        out.clear();
        let i = v.index;
        s.partners.clear();
        for (m, nb) in v.near.robots.iter().enumerate() {
            let j = nb.index as usize;
            if j > i && j < v.scene.n && v.scene.solids[j].alive && nb.dist < self.range {
                if let Some(own) = &self.own
                    && own[i].exchange(&own[j], nb.dist) == (false, false)
                {
                    continue;
                }
                s.partners.push(u64::from(nb.index) << 32 | m as u64);
            }
        }
        if s.partners.is_empty() {
            return;
        }
        let near = &v.near.robots;
        s.partners.sort_unstable();
        for &p in &s.partners {
            let nb = near[(p & u64::from(u32::MAX)) as usize];
            if self.visible(v, nb) {
                let (heard, hears) = match &self.own {
                    Some(own) => own[i].exchange(&own[nb.index as usize], nb.dist),
                    None => (true, true),
                };
                slot.up.push(Heard {
                    from: nb.index,
                    hears,
                    heard,
                    rel: nb.rel,
                });
            }
        }
    }

    /// Robot `r`'s sighting of each robot after it, as that robot's sighting of `r`.
    const MEDIUM: bool = true;

    fn hand_over<T>(&self, r: usize, slots: &mut [T], slot: impl Fn(&mut T) -> &mut Slot) {
        let (head, tail) = slots.split_at_mut(r + 1);
        for h in &slot(&mut head[r]).up {
            if let Some(t) = tail.get_mut((h.from as usize).wrapping_sub(r + 1)) {
                slot(t).down.push(Heard {
                    from: r as u32,
                    hears: h.heard,
                    heard: h.hears,
                    rel: -h.rel,
                });
            }
        }
    }

    /// Robot `r`'s messages: from the robots before it that see it, then from those after it
    /// that it sees, both in ascending sender order.
    fn deliver(&self, r: usize, slot: &Slot, out: &mut Reading) {
        let q = self.quats[r];
        let mut draws = self
            .noisy()
            .then(|| self.noise.draws(r));
        for h in slot.down.iter().chain(&slot.up) {
            if !h.hears {
                continue;
            }
            let heard = match &mut draws {
                Some(d) => self.noisy_message(d, q, &h.rel),
                None => Some(range_bearing(q, &h.rel)),
            };
            let Some((range_cm, bearing)) = heard else {
                continue;
            };
            out.push(Message {
                range_cm,
                bearing,
                data: self
                    .payloads
                    .get(h.from as usize)
                    .copied()
                    .unwrap_or_default(),
                _reserved: [0; 6],
            });
        }
    }

    /// The message, of the robot's data size: the bytes beyond it are not sent.
    fn apply(&mut self, i: usize, setting: &Setting) {
        let size = match &self.own {
            Some(own) => own.get(i).map_or(0, |e| e.data_size),
            None => self.table.data_size,
        };
        if let Some(p) = self.payloads.get_mut(i) {
            *p = setting.payload;
            if let Some(beyond) = p.get_mut(size..) {
                beyond.fill(0);
            }
        }
    }

    /// The message, as the digest has always folded it (a missing one as zeros).
    fn digest(&self, i: usize, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.payloads.get(i).copied().unwrap_or([0; PAYLOAD_BYTES]));
    }

    fn hears<T>(
        &self,
        a: usize,
        b: usize,
        slots: &[T],
        slot: impl Fn(&T) -> &Slot,
    ) -> Option<bool> {
        let (lo, hi) = (a.min(b), a.max(b));
        Some(slots.get(lo).is_some_and(|s| {
            let up = &slot(s).up;
            up.binary_search_by_key(&(hi as u32), |h| h.from)
                .is_ok_and(|k| up[k].hears && up[k].heard)
        }))
    }

    fn reaches(
        &self,
        a: usize,
        p: &Point,
        shape: &RobotShape,
        solids: &[Solid],
        boxes: &BoxIndex,
        cylinders: &[CylinderGeom],
    ) -> Option<bool> {
        let Some(me) = solids.get(a) else {
            return Some(false);
        };
        let c = me.centre;
        let rel = p - c;
        let range = match &self.own {
            Some(own) => own.get(a).map_or(0.0, |e| e.range),
            None => self.table.range,
        };
        // NaN (a body with a non-finite pose) is never in range.
        if rel.dot(&rel).sqrt().partial_cmp(&range) != Some(std::cmp::Ordering::Less) {
            return Some(false);
        }
        let reach = shape.extent() + CULL_MARGIN;
        let near_boxes = boxes
            .candidates(&c)
            .iter()
            .map(|&k| &boxes.geoms[k as usize]);
        let robots = solids
            .iter()
            .enumerate()
            .filter(|&(k, s)| {
                k != a && s.solid && segment_point_distance(&c, p, &s.centre) <= reach
            })
            .map(|(_, s)| (s.centre, s.gripper));
        Some(line_of_sight(
            &c,
            p,
            None,
            shape,
            self.height,
            (near_boxes, cylinders),
            robots,
        ))
    }

    const ARGOS_IGNORED: &'static [&'static str] = &["implementation", "show_rays", "medium"];

    /// The foot-bot's `rab_range` and `rab_data_size` (a whole number of bytes).
    fn import_entity(
        spec: &mut Spec,
        attr: &mut dyn FnMut(&str) -> Result<Option<f64>, String>,
    ) -> Result<(), String> {
        if let Some(range) = attr("rab_range")? {
            spec.range = range;
        }
        if let Some(size) = attr("rab_data_size")? {
            if !(size >= 0.0 && size.fract() == 0.0) {
                return Err(format!(
                    "attribute `rab_data_size`: {size} is not a whole number of bytes"
                ));
            }
            if size > PAYLOAD_BYTES as f64 {
                return Err(format!("attribute `rab_data_size`: {}", too_large(size)));
            }
            spec.data_size = size as usize;
        }
        Ok(())
    }

    /// The golden cases' controller calls `set_data(1, N)` at its first step, N the robot's
    /// number, so its message carries N from tick 2 on.
    fn golden_setting(number: u8, tick: u64) -> Setting {
        let mut s = Setting::default();
        if tick >= 2 {
            s.payload[0] = number;
        }
        s
    }

    fn golden_scripted(plan: &Plan, number: u8, tick: u64) -> Option<Setting> {
        let writes = plan.by_robot.get(&number)?;
        let mut s = Setting::default();
        for (_, w) in writes.iter().take_while(|(from, _)| *from <= tick) {
            match *w {
                Write::Byte(i, v) => {
                    if let Some(b) = s.payload.get_mut(i) {
                        *b = v;
                    }
                }
                Write::Number(i) => {
                    if let Some(b) = s.payload.get_mut(i) {
                        *b = number;
                    }
                }
                Write::All(bytes) => s.payload = bytes,
            }
        }
        Some(s)
    }

    fn compare(_r: &Spec, g: &Golden, got: &Reading, c: &mut Compare<'_>) {
        let Some(want) = &g.rab else { return };
        let have = got.messages();
        c.count("rab", want.len());
        if got.overflow != 0 {
            c.outside(
                "rab",
                None,
                format!("{} messages overflowed the frame", got.overflow),
            );
        }
        if want.len() != have.len() {
            c.outside(
                "rab",
                None,
                format!(
                    "ARGoS received {} messages, ours {}",
                    want.len(),
                    have.len()
                ),
            );
        }
        for (k, (want, have)) in want.iter().zip(have).enumerate() {
            let tol = c.tol;
            let mut problems = Vec::new();
            if want.data != have.data {
                problems.push(format!("data: ARGoS {:?}, ours {:?}", want.data, have.data));
            }
            problems.extend(c.check(
                "rab",
                "range_cm",
                want.range,
                have.range_cm,
                tol.distance_cm,
            ));
            problems.extend(c.check(
                "rab",
                "bearing",
                want.horizontal_bearing,
                have.bearing,
                tol.angle,
            ));
            // The world models no elevation: every emitter is at the same height.
            problems.extend(c.check(
                "rab",
                "vertical_bearing",
                want.vertical_bearing,
                0.0,
                tol.angle,
            ));
            c.outside_if("rab", Some(k), problems);
        }
    }
}

impl Model {
    /// Line of sight from robot `v.index` to its neighbour `to` ([`line_of_sight`]), with the
    /// neighbours and boxes already gathered for it as candidates, culled to those near the
    /// segment.
    fn visible(&self, v: &View<'_>, to: Near) -> bool {
        let index = v.scene.boxes;
        let a = v.me.centre;
        let target = v.scene.solids[to.index as usize];
        let b = target.centre;
        let len = to.dist;
        let u = if len > 0.0 { to.rel / len } else { Vector::x() };
        let normal = Vector::new(-u.y, u.x);
        // Anything hit before the target is closer than its centre. Non-short-circuit `&`
        // keeps each test one predictable branch.
        let boxes = v.near.boxes.iter().filter_map(|nb| {
            let g = &index.geoms[nb.index as usize];
            let rel = g.centre() - a;
            let maybe = (nb.dist < len + CULL_MARGIN)
                & (normal.dot(&rel).abs() <= g.extent_along(&normal) + CULL_MARGIN);
            maybe.then_some(g)
        });
        let cylinders = v.near.cylinders.iter().filter_map(|nc| {
            let g = &v.scene.cylinders[nc.index as usize];
            let rel = g.centre - a;
            let maybe = (nc.dist < len + CULL_MARGIN)
                & (normal.dot(&rel).abs() <= g.radius() + CULL_MARGIN);
            maybe.then_some(g)
        });
        let e = self.shape.extent() + CULL_MARGIN;
        let limit = v.near.ring_limit(len + e);
        let solids = v.scene.solids;
        let robots = v
            .near
            .robots
            .iter()
            .take_while(move |nb| nb.ring <= limit)
            .filter_map(|nb| {
                let along = nb.rel.dot(&u);
                let maybe = (nb.dist - e < len)
                    & (along >= -e)
                    & (along <= len + e)
                    & (u.perp(&nb.rel).abs() <= e)
                    & (nb.index != to.index);
                let other = &solids[nb.index as usize];
                maybe.then_some((other.centre, other.gripper))
            });
        line_of_sight(
            &a,
            &b,
            Some((b, target.gripper)),
            &self.shape,
            self.height,
            (boxes, cylinders),
            robots,
        )
    }
}

/// One message as ARGoS's robot received it: its data of the sender's data size, zeros
/// beyond it here.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoldenMessage {
    #[serde(deserialize_with = "golden_data")]
    pub data: [u8; PAYLOAD_BYTES],
    pub range: f64,
    pub horizontal_bearing: f64,
    #[serde(default)]
    pub vertical_bearing: f64,
}

/// A message's bytes, at most [`PAYLOAD_BYTES`] of them, padded with zeros.
fn golden_data<'de, D: Deserializer<'de>>(d: D) -> Result<[u8; PAYLOAD_BYTES], D::Error> {
    let bytes = Vec::<u8>::deserialize(d)?;
    let mut data = [0; PAYLOAD_BYTES];
    match data.get_mut(..bytes.len()) {
        Some(head) => head.copy_from_slice(&bytes),
        None => {
            return Err(serde::de::Error::invalid_length(
                bytes.len(),
                &"a message of at most 10 bytes",
            ));
        }
    }
    Ok(data)
}

/// What a golden case's scripts send, robot by robot: each write to the message with the
/// first tick it is heard, in the order they act (a later write of the same step wins, as
/// ARGoS's actuator keeps the last). A robot in the plan without writes sends zeros.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Plan {
    pub by_robot: std::collections::BTreeMap<u8, Vec<(u64, Write)>>,
}

/// One write of a script to its message.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Write {
    /// `set_data(I, V)`: byte I - 1 (0-based here).
    Byte(usize, u8),
    /// `set_data(I, N)` with N the robot's number (the generator's `rab_id I`).
    Number(usize),
    /// `set_data({...})` with every byte, or `clear_data()` (zeros).
    All([u8; PAYLOAD_BYTES]),
}

/// Read by the reader of files whose cases bring their controllers' plans
/// (`crate::sim::golden_arena`), from no key of a case.
impl GoldenPart for Plan {
    const KEYS: &'static [&'static str] = &[];

    fn read<'de, D: Deserializer<'de>>(&mut self, _k: usize, _d: D) -> Result<(), D::Error> {
        Ok(())
    }
}

/// A golden frame's `rab`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Golden {
    pub rab: Option<Vec<GoldenMessage>>,
}

impl GoldenPart for Golden {
    const KEYS: &'static [&'static str] = &["rab"];
    const SENSORS: &'static [&'static str] = &["rab"];
    const FILES: &'static [&'static str] = &["rab.json"];

    fn read<'de, D: Deserializer<'de>>(&mut self, _k: usize, d: D) -> Result<(), D::Error> {
        self.rab = Some(Vec::deserialize(d)?);
        Ok(())
    }

    fn missing(&self) -> Option<&'static str> {
        self.rab.is_none().then_some("rab")
    }
}
