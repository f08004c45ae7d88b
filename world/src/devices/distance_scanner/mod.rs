//! The foot-bot's distance scanner: its table (`[scanner]`), its turret (the scenario's, and a
//! robot's own when its controller drives it), and its rays against robots and boxes.

mod turret;

use serde::{Deserialize, Deserializer, Serialize};

use protocol::devices::distance_scanner::{CAPACITY, Config, Ray, Reading, ScannerDrive, Setting};

use self::turret::{MAX_RAYS, Slot, Turret};
use super::{Compare, Device, GoldenPart, Problem, Reach, View};
use crate::sim::body::Body;
use crate::sim::geometry::{CULL_MARGIN, Point, RobotShape, Vector, direction, heading};
use crate::sim::scenario::Scenario;
use crate::sim::validate::{finite, non_negative, positive, sensor_height};

pub use turret::{SortedSlots, reading};

/// How a scenario file writes the turret's drive (`mode` with its `value`): the file's syntax
/// for a [`ScannerDrive`] ([`Spec::drive`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScannerMode {
    /// Rotating; `value` is the argument of ARGoS's `set_rpm`, so omega = value * pi / 30.
    Rpm,
    /// Rotating at `value` rad/s (the report's reading of `set_rpm(2 pi)`).
    RadPerS,
    /// Locked at `value` radians.
    Angle,
}

/// `[scanner]`: the turret's drive, the sensors' ranges and height, and the rays per sensor
/// per tick when turning.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    pub mode: ScannerMode,
    pub value: f64,
    pub short_range: f64,
    pub long_range: f64,
    pub long_min: f64,
    pub height: f64,
    pub readings_per_ray: u32,
}

impl Spec {
    /// The drive every robot's turret follows unless its controller drives it.
    pub fn drive(&self) -> ScannerDrive {
        match self.mode {
            ScannerMode::Rpm => ScannerDrive::rpm(self.value),
            ScannerMode::RadPerS => ScannerDrive::Turning(self.value),
            ScannerMode::Angle => ScannerDrive::Angle(self.value),
        }
    }

    /// Turret speed in rad/s (0 when locked).
    pub fn omega(&self) -> f64 {
        match self.drive() {
            ScannerDrive::Turning(w) => w,
            _ => 0.0,
        }
    }
}

/// Which side of a scanner line a candidate may lie on.
#[derive(Clone, Copy, Debug)]
struct LineCandidate {
    index: u32,
    forward: bool,
    backward: bool,
}

/// A robot near a scanner line: its body's and gripper's centres, copied once per line
/// rather than looked up once per ray, and the sides of the line it may lie on.
#[derive(Clone, Copy, Debug)]
struct RobotCandidate {
    centre: Point,
    gripper: Point,
    forward: bool,
    backward: bool,
}

/// One sensing thread's candidates of one line.
#[derive(Default)]
pub struct Scratch {
    robots: Vec<RobotCandidate>,
    boxes: Vec<LineCandidate>,
    /// Indices into the scene's cylinders.
    cylinders: Vec<LineCandidate>,
}

pub struct Model {
    shape: RobotShape,
    short_range: f64,
    long_range: f64,
    long_min: f64,
    height: f64,
    /// The scenario's turret, and per robot its own when its controller drives it.
    turret: Turret,
    own_turrets: Vec<Option<Turret>>,
    drives: Vec<ScannerDrive>,
}

impl Model {
    /// The scenario's turret.
    #[cfg(test)]
    pub(crate) fn turret(&self) -> &Turret {
        &self.turret
    }
}

impl Device for Model {
    type Spec = Spec;
    type Reading = Reading;
    type Setting = Setting;
    type Config = Config;
    type Scratch = Scratch;
    type Slot = ();
    type GoldenCase = GoldenCase;
    type GoldenFrame = Golden;

    fn check(sc: &Spec, s: &Scenario) -> Result<(), Problem> {
        finite("value", sc.value)?;
        if sc.mode != ScannerMode::Angle {
            let per_tick = sc.omega().abs() / s.tick_rate;
            if per_tick > std::f64::consts::TAU {
                return Err((
                    "value".into(),
                    format!(
                        "the turret would sweep {per_tick} rad per tick, more than a full turn"
                    ),
                ));
            }
        }
        positive("short_range", sc.short_range)?;
        positive("long_range", sc.long_range)?;
        non_negative("long_min", sc.long_min)?;
        if sc.long_min >= sc.long_range {
            return Err((
                "long_min".into(),
                format!(
                    "{} must be below scanner.long_range ({}): every hit would read -1",
                    sc.long_min, sc.long_range
                ),
            ));
        }
        sensor_height("height", sc.height, s.robots.body_height)?;
        let max_per_ray = MAX_RAYS as u32;
        if !(1..=max_per_ray).contains(&sc.readings_per_ray) {
            return Err((
                "readings_per_ray".into(),
                format!(
                    "must lie in 1..={max_per_ray}: a frame holds {CAPACITY} readings per range \
                     class, from 2 rays; got {}",
                    sc.readings_per_ray
                ),
            ));
        }
        Ok(())
    }

    fn config(_sc: &Spec, _s: &Scenario) -> Config {}

    fn new(sc: &Spec, s: &Scenario, _robots: usize) -> Model {
        Model {
            shape: crate::sim::arena::robot_shape(s),
            short_range: sc.short_range,
            long_range: sc.long_range,
            long_min: sc.long_min,
            height: sc.height,
            turret: Turret::new(sc, s.dt()),
            own_turrets: Vec::new(),
            drives: Vec::new(),
        }
    }

    fn reach(&self) -> Reach {
        let r = self.shape.radius;
        let longest = self.long_range.max(self.short_range);
        Reach {
            robots: r + longest + self.shape.extent(),
            boxes: r + longest,
        }
    }

    /// Brings every turret to `tick`. A robot whose controller starts driving its scanner
    /// takes the scenario's turret as it stood at the previous tick, so a drive equal to the
    /// scenario's changes nothing.
    fn begin(&mut self, tick: u64, bodies: &[Body]) {
        let robots = bodies.len();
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

    fn sense(&self, v: &View<'_>, s: &mut Scratch, _: &mut (), out: &mut Reading) {
        let own = self.own_turrets.get(v.index).and_then(Option::as_ref);
        let t = own.unwrap_or(&self.turret);
        let n = t.n;
        if n == 0 {
            out.short_len = 0;
            out.long_len = 0;
            return;
        }
        let c = &v.me.centre;
        let mut short = [0.0; 2 * MAX_RAYS];
        let mut long = [0.0; 2 * MAX_RAYS];
        // As CalculateRays*: ray 0 along the heading plus the turret angle, each next ray the
        // previous one turned by the span; the long-range sensors along the perpendicular.
        let mut dirs = [Vector::zeros(); MAX_RAYS];
        dirs[0] = direction(&heading(v.me.yaw + t.start));
        for k in 1..n {
            dirs[k] = t.span * dirs[k - 1];
        }
        let mid = t.half * dirs[0];
        let perp = |d: Vector| Vector::new(-d.y, d.x);
        let mut pdirs = [Vector::zeros(); MAX_RAYS];
        for (p, d) in pdirs.iter_mut().zip(&dirs[..n]) {
            *p = perp(*d);
        }
        let hw = t.half_width;
        let line = Line { v, c, half_width: hw };
        line.cast(s, mid, &dirs[..n], self, self.short_range, 0.0, &mut short);
        line.cast(s, perp(mid), &pdirs[..n], self, self.long_range, self.long_min, &mut long);
        let emit = |slots: &[Slot], values: &[f64], out: &mut [Ray]| {
            for (o, s) in out.iter_mut().zip(slots) {
                *o = Ray {
                    angle: s.angle,
                    distance_cm: values[s.source as usize],
                };
            }
        };
        let ss = t.short.as_slice();
        let ls = t.long.as_slice();
        emit(ss, &short, &mut out.short);
        emit(ls, &long, &mut out.long);
        out.short_len = ss.len() as u32;
        out.long_len = ls.len() as u32;
    }

    /// What robot index `i`'s controller asked of its scanner in its last step; applies from
    /// the next sensed tick on.
    fn apply(&mut self, i: usize, setting: &Setting) {
        let Some(drive) = setting.drive() else {
            return;
        };
        if self.drives.len() <= i {
            self.drives.resize(i + 1, ScannerDrive::Scenario);
        }
        self.drives[i] = drive;
    }

    /// `noise_range`: ARGoS parses it and never applies it
    /// (`footbot_distance_scanner_rotzonly_sensor.cpp`), so it changes nothing here either.
    const ARGOS_IGNORED: &'static [&'static str] =
        &["implementation", "show_rays", "medium", "noise_range"];

    fn golden_setup(sc: &mut Spec, case: &GoldenCase) {
        if let Some(g) = &case.scanner {
            sc.mode = g.mode;
            sc.value = g.value;
        }
    }

    fn compare(_sc: &Spec, g: &Golden, got: &Reading, c: &mut Compare<'_>) {
        for (sensor, want, have) in [
            ("scanner_short", &g.scanner_short, got.short()),
            ("scanner_long", &g.scanner_long, got.long()),
        ] {
            let Some(want) = want else { continue };
            c.lengths(sensor, want.len(), have.len(), "readings");
            for (k, (want, have)) in want.iter().zip(have).enumerate() {
                let tol = c.tol;
                let mut problems: Vec<String> = c
                    .check(sensor, "angle", want.angle, have.angle, tol.angle)
                    .into_iter()
                    .collect();
                let sentinel = |d: f64| d == -1.0 || d == -2.0;
                if sentinel(want.distance) || sentinel(have.distance_cm) {
                    if want.distance != have.distance_cm {
                        problems.push(format!(
                            "distance: ARGoS {}, ours {}",
                            want.distance, have.distance_cm
                        ));
                    }
                } else if let Some(p) = c.check(
                    sensor,
                    "distance_cm",
                    want.distance,
                    have.distance_cm,
                    tol.distance_cm,
                ) {
                    problems.push(p);
                }
                c.outside_if(sensor, Some(k), problems);
            }
        }
    }
}

/// One line of the scanner's rays: two opposite sensors that share it.
struct Line<'a, 'v> {
    v: &'a View<'v>,
    c: &'a Point,
    half_width: f64,
}

impl Line<'_, '_> {
    /// Casts the rays of the two opposite sensors that share a line: `dirs[k]` (readings
    /// `out[k]`) and `-dirs[k]` (readings `out[n + k]`). `mid` is the fan's central direction.
    #[allow(clippy::too_many_arguments)]
    fn cast(
        &self,
        s: &mut Scratch,
        mid: Vector,
        dirs: &[Vector],
        m: &Model,
        range: f64,
        min: f64,
        out: &mut [f64; 2 * MAX_RAYS],
    ) {
        let (v, c) = (self.v, self.c);
        let index = v.scene.boxes;
        let n = dirs.len();
        let r = m.shape.radius;
        let e = m.shape.extent();
        let reach = r + range;
        // A ray within `half_width` of `mid` strays at most reach * half_width from the line.
        let slack = reach * self.half_width.min(1.0) + CULL_MARGIN;
        s.robots.clear();
        s.boxes.clear();
        s.cylinders.clear();
        if (0.0..=m.shape.height).contains(&m.height) {
            let limit = v.near.ring_limit(reach + CULL_MARGIN + e);
            let solids = v.scene.solids;
            for nb in v.near.robots.iter().take_while(|nb| nb.ring <= limit) {
                let maybe =
                    (nb.dist - e < reach + CULL_MARGIN) & (mid.perp(&nb.rel).abs() <= e + slack);
                if !maybe {
                    continue;
                }
                let along = mid.dot(&nb.rel);
                let other = &solids[nb.index as usize];
                s.robots.push(RobotCandidate {
                    centre: other.centre,
                    gripper: other.gripper,
                    forward: along > -e - slack,
                    backward: along < e + slack,
                });
            }
        }
        let normal = Vector::new(-mid.y, mid.x);
        for nb in &v.near.boxes {
            let g = &index.geoms[nb.index as usize];
            if nb.dist >= reach + CULL_MARGIN || !g.blocks_at(m.height) {
                continue;
            }
            let rel = g.centre() - c;
            if normal.dot(&rel).abs() > g.extent_along(&normal) + slack {
                continue;
            }
            let along = mid.dot(&rel);
            let ext = g.extent_along(&mid);
            s.boxes.push(LineCandidate {
                index: nb.index,
                forward: along + ext > -slack,
                backward: along - ext < slack,
            });
        }
        for nc in &v.near.cylinders {
            let g = &v.scene.cylinders[nc.index as usize];
            if nc.dist >= reach + CULL_MARGIN || !g.blocks_at(m.height) {
                continue;
            }
            let rel = g.centre - c;
            let ext = g.radius();
            if normal.dot(&rel).abs() > ext + slack {
                continue;
            }
            let along = mid.dot(&rel);
            s.cylinders.push(LineCandidate {
                index: nc.index,
                forward: along + ext > -slack,
                backward: along - ext < slack,
            });
        }
        // A ray's reading is the nearest entry among its candidates, whatever their order.
        for (k, d) in dirs.iter().enumerate() {
            for (side, dir) in [(0, *d), (n, -d)] {
                let forward = side == 0;
                let a = c + dir * r;
                let b = c + dir * reach;
                let mut best = 1.0;
                let mut hit = false;
                for cand in &s.robots {
                    if (forward && !cand.forward) || (!forward && !cand.backward) {
                        continue;
                    }
                    let found = m.shape.segment_entry(&a, &b, &cand.centre, &cand.gripper);
                    if let Some(t) = found.filter(|&t| t < best) {
                        best = t;
                        hit = true;
                    }
                }
                for cand in &s.boxes {
                    if (forward && !cand.forward) || (!forward && !cand.backward) {
                        continue;
                    }
                    let found = index.geoms[cand.index as usize].segment_entry(&a, &b);
                    if let Some(t) = found.filter(|&t| t < best) {
                        best = t;
                        hit = true;
                    }
                }
                for cand in &s.cylinders {
                    if (forward && !cand.forward) || (!forward && !cand.backward) {
                        continue;
                    }
                    let found = v.scene.cylinders[cand.index as usize].segment_entry(&a, &b);
                    if let Some(t) = found.filter(|&t| t < best) {
                        best = t;
                        hit = true;
                    }
                }
                let len = (b - a).dot(&(b - a)).sqrt();
                out[side + k] = reading(hit.then_some(best * len), min);
            }
        }
    }
}

/// A golden case's `scanner`: the drive the case's controller set in its `init`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoldenDrive {
    pub mode: GoldenMode,
    pub value: f64,
    /// Whether the case's controller made the call in `init` (informative).
    #[serde(default)]
    pub call_in_init: Option<serde::de::IgnoredAny>,
}

/// The drives a golden case names: ARGoS's `set_rpm` or `set_angle`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GoldenMode {
    Rpm,
    Angle,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct GoldenCase {
    pub scanner: Option<GoldenSetup>,
}

/// The scenario's drive for a golden case.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoldenSetup {
    pub mode: ScannerMode,
    pub value: f64,
}

impl GoldenPart for GoldenCase {
    const KEYS: &'static [&'static str] = &["scanner"];

    fn read<'de, D: Deserializer<'de>>(&mut self, _k: usize, d: D) -> Result<(), D::Error> {
        let g = GoldenDrive::deserialize(d)?;
        self.scanner = Some(GoldenSetup {
            mode: match g.mode {
                GoldenMode::Rpm => ScannerMode::Rpm,
                GoldenMode::Angle => ScannerMode::Angle,
            },
            value: g.value,
        });
        Ok(())
    }

    fn missing(&self) -> Option<&'static str> {
        self.scanner.is_none().then_some("scanner")
    }
}

/// One reading as ARGoS gave it.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoldenRay {
    pub angle: f64,
    pub distance: f64,
}

/// A golden frame's `scanner_short` and `scanner_long` (the study's files), or its `scanner`
/// with both lists (the files whose cases bring their own arena).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Golden {
    pub scanner_short: Option<Vec<GoldenRay>>,
    pub scanner_long: Option<Vec<GoldenRay>>,
}

/// A frame's `scanner` as the files whose cases bring their own arena write it.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GoldenLists {
    short_range: Vec<GoldenRay>,
    long_range: Vec<GoldenRay>,
}

impl GoldenPart for Golden {
    const KEYS: &'static [&'static str] = &["scanner_short", "scanner_long", "scanner"];
    const SENSORS: &'static [&'static str] = &["scanner_short", "scanner_long"];
    const FILES: &'static [&'static str] = &["scanner.json"];

    fn read<'de, D: Deserializer<'de>>(&mut self, k: usize, d: D) -> Result<(), D::Error> {
        match k {
            0 => self.scanner_short = Some(Vec::deserialize(d)?),
            1 => self.scanner_long = Some(Vec::deserialize(d)?),
            _ => {
                let both = GoldenLists::deserialize(d)?;
                self.scanner_short = Some(both.short_range);
                self.scanner_long = Some(both.long_range);
            }
        }
        Ok(())
    }

    fn missing(&self) -> Option<&'static str> {
        if self.scanner_short.is_none() {
            Some("scanner_short")
        } else if self.scanner_long.is_none() {
            Some("scanner_long")
        } else {
            None
        }
    }
}
