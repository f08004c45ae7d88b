//! ARGoS's colored-blob omnidirectional camera (`colored_blob_omnidirectional_camera`,
//! `rot_z_only`), as `CColoredBlobOmnidirectionalCameraRotZOnlySensor::Update` computes it:
//! the camera sits 0.2887 m above the robot's origin and sees, on the ground, the square of
//! half side `height * tan(aperture)` around it. Every lit LED of another robot (ARGoS's 12
//! ring LEDs and the beacon, placed as `CFootBotEntity` places them) and every lit light
//! entity of its LED medium inside that square, lower than twice the camera's height, that no
//! body hides from the camera is a blob: its colour, its horizontal distance (cm) and its
//! angle in the robot's frame. A body hides an LED as it hides a light from the light sensor
//! (dynamics2d's three-dimensional ray query, [`super::light`]), from the camera to the LED:
//! boxes, cylinders, the other robots, and the LED's own robot (which hides its far-side ring LEDs).
//! Those tests are skipped only where the exact test finds nothing ([`Culls`],
//! [`Model::hiders`], [`Model::owner_hides`], [`Ray::may_meet`]), so that the blobs are those
//! of testing every body against every LED, bit for bit (`uncull_blobs`, the tests' oracle).
//!
//! The blobs come in the order of ARGoS's LED grid (`CGrid::ForEntitiesInBoxRange`): the
//! grid's cells (one per metre of the arena along each axis, as `CLEDMedium` makes it, or its
//! `grid_size`) layer by layer, row by row, z then y then x, and inside a cell the entities in
//! the order ARGoS created them: the lights, then the robots in id order, each robot's LEDs 1
//! to 13. The camera visits only the cells that overlap the box from the floor to its own
//! height, so an LED in a layer of cells wholly above the camera is not seen: with one layer
//! (an arena 1 m high, the default grid) that prunes nothing.
//!
//! A disabled camera (as it starts) does not sense and keeps the blobs it saw last, as
//! ARGoS's does. Its table `[camera]` names its LED medium, its aperture (which a group of
//! robots may have of its own, as ARGoS's `<foot-bot omnidirectional_camera_aperture>`) and
//! the medium's grid, and holds ARGoS's `noise_std_dev` σ: each blob seen, its horizontal
//! vector p from the camera gets an offset of length |p| Normal(0, σ) in a direction
//! Uniform[0, 2π] before its distance and angle are taken (which blobs are seen, and their
//! order, do not change). A scenario without the table has no model and pays nothing; without
//! noise, nothing is drawn.

use serde::{Deserialize, Deserializer, Serialize};

use protocol::colour::Rgb;
use protocol::devices::camera::{Blob, Config, Reading, Setting};
use protocol::devices::leds::{LEDS, RING};

use super::light::Ray;
use super::noise::{self, Draws, Key, Purpose, Source};
use super::rig::{Near, NearBox, Nearby};
use super::{Compare, Device, GoldenPart, Problem, Reach, Solid, View};
use crate::sim::geometry::{CULL_MARGIN, Point, RobotShape};
use crate::sim::hearing::segment_point_distance;
use crate::sim::scenario::Scenario;

/// `[camera]`: the aperture (ARGoS's foot-bot attribute `omnidirectional_camera_aperture`),
/// the LED medium it looks into (its element's `medium`) and that medium's grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// Degrees, in (0, 90): 70 by default.
    #[serde(default = "default_aperture")]
    pub aperture_deg: f64,
    #[serde(default = "super::leds::default_medium")]
    pub medium: String,
    /// ARGoS's `noise_std_dev` σ, relative to a blob's distance; 0 (the default): no noise
    /// and no draw.
    #[serde(default, skip_serializing_if = "noise::is_zero")]
    pub noise_std_dev: f64,
    /// The medium's cells along x, y and z over the arena's box (`[arena]` bounds and `z`):
    /// ARGoS's `<led grid_size>`. Without it, one cell per metre of the arena along each axis
    /// (at least one), as ARGoS's default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grid_size: Option<[u32; 3]>,
}

fn default_aperture() -> f64 {
    70.0
}

impl Default for Spec {
    fn default() -> Self {
        Spec {
            aperture_deg: default_aperture(),
            medium: super::leds::default_medium(),
            noise_std_dev: 0.0,
            grid_size: None,
        }
    }
}

/// ARGoS's `<led grid_size="I,J,K">`: three whole numbers of cells, each at least 1; an error
/// says what else the text is.
pub fn parse_grid_size(text: &str) -> Result<[u32; 3], String> {
    text.split(',')
        .map(|w| w.trim().parse::<u32>().ok().filter(|&n| n >= 1))
        .collect::<Option<Vec<u32>>>()
        .and_then(|cells| cells.try_into().ok())
        .ok_or_else(|| format!("{text:?} is not three whole numbers of cells, each at least 1"))
}

/// `OMNIDIRECTIONAL_CAMERA_ELEVATION` (a `float` literal in ARGoS, written as ARGoS writes it
/// and rounded to `f32` as ARGoS's compiler rounds it).
#[allow(clippy::excessive_precision)]
pub const ELEVATION: f64 = 0.288699733f32 as f64;
/// `LED_RING_RADIUS`: `BODY_RADIUS + 0.005`, the radius a `float`.
pub const LED_RING_RADIUS: f64 = 0.085036758f32 as f64 + 0.005;
/// `LED_RING_ELEVATION`, `BEACON_ELEVATION`.
pub const LED_RING_ELEVATION: f64 = 0.085f32 as f64;
#[allow(clippy::excessive_precision)]
pub const BEACON_ELEVATION: f64 = 0.174249733f32 as f64;

/// Where LED `k` (from 0) sits in its robot's frame: the ring's first LED at half a slice
/// (15 degrees), one slice (30 degrees) apart counter-clockwise, as `AddLEDRing` places them;
/// the beacon on top of the centre.
pub fn led_offset(k: usize) -> [f64; 3] {
    if k >= RING {
        return [0.0, 0.0, BEACON_ELEVATION];
    }
    let slice = std::f64::consts::PI / 6.0;
    let a = protocol::angle::signed_normalize(
        slice * 0.5 + k as f64 * (2.0 * std::f64::consts::PI / RING as f64),
    );
    [
        LED_RING_RADIUS * a.cos(),
        LED_RING_RADIUS * a.sin(),
        LED_RING_ELEVATION,
    ]
}

/// A lit light entity of the camera's medium.
#[derive(Clone, Copy, Debug)]
struct Light {
    position: [f64; 3],
    colour: Rgb,
}

/// ARGoS's LED grid over the arena's box: `cells` along x, y and z (`grid_size`, or
/// `floor(size)` per axis), each `size / cells` metres.
#[derive(Clone, Copy, Debug)]
struct Grid {
    min: [f64; 3],
    inv: [f64; 3],
    cells: [i64; 3],
}

impl Grid {
    fn new(s: &Scenario, grid_size: Option<[u32; 3]>) -> Grid {
        let (min, max) = (s.arena.min, s.arena.max);
        let z = s.arena.z;
        let lo = [min[0], min[1], z[0]];
        let hi = [max[0], max[1], z[1]];
        let mut g = Grid {
            min: lo,
            inv: [0.0; 3],
            cells: [1; 3],
        };
        for a in 0..3 {
            let size = hi[a] - lo[a];
            let n = grid_size.map_or((size as u32).max(1), |c| c[a].max(1));
            g.cells[a] = i64::from(n);
            g.inv[a] = 1.0 / (size / f64::from(n));
        }
        g
    }

    /// A coordinate's cell along axis `a`, clamped to the grid: ARGoS's `floor`, which the
    /// truncation of a cast gives wherever it is not negative, and wherever it is the clamp
    /// gives 0 either way (so no call of `floor`).
    #[inline]
    fn at(&self, a: usize, v: f64) -> u32 {
        (((v - self.min[a]) * self.inv[a]) as i64).clamp(0, self.cells[a] - 1) as u32
    }

    /// The cell of a point as (layer, row, column).
    fn cell(&self, p: &[f64; 3]) -> (u32, u32, u32) {
        (self.at(2, p[2]), self.at(1, p[1]), self.at(0, p[0]))
    }
}

pub struct Model {
    /// Half the side of the square seen on the ground: the table's aperture's.
    half_range: f64,
    /// Per robot, its own half range where a group's aperture differs; `None` while every
    /// one is the table's.
    own: Option<Vec<f64>>,
    lights: Vec<Light>,
    shape: RobotShape,
    grid: Grid,
    /// The layers of cells the camera visits: those from the floor's to the camera's.
    layers: (u32, u32),
    offsets: [[f64; 3]; LEDS],
    /// Per LED, its layer of the grid when the camera visits it (its height is its offset's,
    /// exactly), `None` when it does not.
    led_layers: [Option<u32>; LEDS],
    /// Whether every LED the camera visits lies in one layer (all but a grid of its own in z).
    one_layer: bool,
    /// What the culls of [`Model::hidden`] and [`Model::hiders`] know of the robots' shape.
    culls: Culls,
    /// Per robot, whether its camera senses this tick.
    enabled: Vec<bool>,
    /// Whether any robot's LEDs are in the camera's medium.
    leds: bool,
    noise_std_dev: f64,
    noise: Source,
}

/// `p` (a blob's horizontal vector from the camera, m) with ARGoS's noise: plus a vector of
/// length |p| Normal(0, `std_dev`) at an angle Uniform[0, 2π].
fn noisy(p: [f64; 2], std_dev: f64, d: &mut Draws) -> [f64; 2] {
    let length = (p[0] * p[0] + p[1] * p[1]).sqrt() * d.normal(0.0, std_dev);
    let (sin, cos) = d.uniform([0.0, std::f64::consts::TAU]).sin_cos();
    [p[0] + cos * length, p[1] + sin * length]
}

/// A camera's working space for one tick: the blobs found so far in the order they were
/// found, their runs in ARGoS's grid, and the robots, boxes and cylinders that might hide the
/// LEDs of the robot being looked at.
#[derive(Default)]
pub struct Sight {
    blobs: Vec<Blob>,
    found: Vec<Found>,
    occluders: Vec<Near>,
    boxes: Vec<NearBox>,
    cylinders: Vec<NearBox>,
}

/// The bodies that may hide a point from a camera, beside the point's own robot: every one
/// near the camera for a light, those [`Model::hiders`] and [`Model::cover`] keep for the LEDs
/// of one robot.
struct Cover<'a> {
    robots: &'a [Near],
    boxes: &'a [NearBox],
    cylinders: &'a [NearBox],
}

/// A run of blobs found (`len` of them from `start` in [`Sight::blobs`]) that ARGoS's grid
/// lists one after the other: a light, or a robot's LEDs seen in one cell of the grid (in LED
/// order, which is the entities' order). `key` is the first one's place in the grid,
/// (layer, row, column, entity) packed by [`grid_key`]; no other entity's place falls
/// between those of a run's blobs (one robot's entities are consecutive, and a run's share
/// their cell), so the runs sorted by key give the blobs in the grid's order.
#[derive(Clone, Copy, Debug)]
pub struct Found {
    key: u128,
    start: u32,
    len: u32,
}

/// Half the side of the square a camera of `aperture_deg` sees on the ground.
fn half_range(aperture_deg: f64) -> f64 {
    let aperture = aperture_deg * (std::f64::consts::PI / 180.0);
    ELEVATION * aperture.tan()
}

/// What the culls of the LEDs' occlusion know of the robots' shape, computed once. Each lets
/// a body's exact test ([`Ray::robot_hides`]'s disc tests) be skipped only where that test
/// answers "not hidden", so that the blobs are those of testing every body, bit for bit. Each
/// bound keeps [`CULL_MARGIN`] in hand: far above the rounding of the exact tests' arithmetic
/// (a few units in the last place of lengths of a few metres), far below any body's size.
#[derive(Clone, Copy, Debug)]
struct Culls {
    /// Per LED, whether it is lower than the camera and higher than a robot's top by the
    /// margin (the beacon over a foot-bot's body): then no robot hides it. The ray descends
    /// from the camera to the LED, so all of it is higher than the top: where the segment
    /// enters a robot's disc it is above the side (no side hit), and it reaches the plane of
    /// the top beyond its end (a fraction above 1), so the top face is not hit either.
    above: [bool; LEDS],
    /// Per LED, whether it is a ring LED and the ring lies outside a robot's body disc by the
    /// margin: then its own body can hide it only from its far side ([`Model::owner_hides`]).
    outside: [bool; LEDS],
    /// The share of the horizontal way from the camera to a ring LED over which the ray is
    /// higher than a robot's top by the margin, `(ELEVATION - height - margin) / (ELEVATION -
    /// LED_RING_ELEVATION)`: a robot wholly within that share cannot hide the LED
    /// ([`Model::hiders`]).
    clear: f64,
    /// Per LED, where [`Culls::outside`] holds and the LED is lower than a robot's top, and
    /// the top lower than the camera, each by the margin: the share of the way from the camera
    /// to the LED at which the ray comes down to the top's height ([`Model::body_surely_hides`]).
    top_share: [Option<f64>; LEDS],
}

impl Culls {
    fn new(shape: &RobotShape, offsets: &[[f64; 3]; LEDS]) -> Culls {
        let ring_outside = LED_RING_RADIUS - shape.radius >= CULL_MARGIN;
        let outside = std::array::from_fn(|k| k < RING && ring_outside);
        Culls {
            above: std::array::from_fn(|k| {
                offsets[k][2] < ELEVATION && offsets[k][2] > shape.height + CULL_MARGIN
            }),
            outside,
            clear: (ELEVATION - shape.height - CULL_MARGIN) / (ELEVATION - LED_RING_ELEVATION),
            top_share: std::array::from_fn(|k| {
                let h = offsets[k][2];
                (outside[k] && h + CULL_MARGIN < shape.height && shape.height + CULL_MARGIN < ELEVATION)
                    .then(|| (ELEVATION - shape.height) / (ELEVATION - h))
            }),
        }
    }
}

/// The fraction of a packed grid key ([`Found::key`]): (layer, row, column, entity), most
/// significant first, so that the keys sort as the tuples do.
fn grid_key(layer: u32, row: u32, col: u32, entity: u32) -> u128 {
    (u128::from(layer) << 96) | (u128::from(row) << 64) | (u128::from(col) << 32) | u128::from(entity)
}

impl Model {
    /// A blob for the point `p` if the camera at `cam` (yaw `yaw`, seeing `half` metres to
    /// either side) sees it; `None` when it is outside the square, too high, in a layer of the
    /// grid the camera does not visit (`visited` false), or hidden. `cover` holds every body
    /// but `owner` that can hide it (more are only slower); `owner` is the robot the LED
    /// belongs to and the LED's number (`None` for a light). With noise, its place is drawn
    /// from `draws`. Inlined into the LED loop, as [`Model::hidden`] into it: called once per
    /// LED, passing their arguments cost as much as the square test.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn see(
        &self,
        v: &View<'_>,
        cover: &Cover<'_>,
        owner: Option<(&Solid, usize)>,
        (cam, yaw, half): (&[f64; 3], f64, f64),
        (p, visited): ([f64; 3], bool),
        colour: Rgb,
        draws: &mut Option<Draws>,
    ) -> Option<Blob> {
        let rel = [p[0] - cam[0], p[1] - cam[1], p[2] - cam[2]];
        if !(rel[0].abs() < half && rel[1].abs() < half && rel[2] < cam[2] && visited) {
            return None;
        }
        let ray = Ray {
            start: *cam,
            end: p,
        };
        if self.hidden(v, cover, owner, &ray, &rel) {
            return None;
        }
        let dist = (rel[0] * rel[0] + rel[1] * rel[1]).sqrt();
        let (dist, xy) = match draws {
            Some(d) => {
                let xy = noisy([rel[0], rel[1]], self.noise_std_dev, d);
                ((xy[0] * xy[0] + xy[1] * xy[1]).sqrt(), xy)
            }
            None => (dist, [rel[0], rel[1]]),
        };
        Some(Blob {
            distance_cm: dist * 100.0,
            angle: protocol::angle::normalized_difference(xy[1].atan2(xy[0]), yaw),
            colour,
            _reserved: [0; 5],
        })
    }

    /// Whether a body hides the end of `ray` (`rel` its way from the camera): the LED's own
    /// robot (first: it hides most of the LEDs hidden, and needs no distance), or a box, a
    /// cylinder or a robot of `cover`. Only a body within the end's distance of the camera,
    /// and within its own extent of the ray's line, can meet the ray: the others are skipped
    /// before the exact test, and so is every robot for an LED [`Culls::above`] them.
    #[inline(always)]
    fn hidden(
        &self,
        v: &View<'_>,
        cover: &Cover<'_>,
        owner: Option<(&Solid, usize)>,
        ray: &Ray,
        rel: &[f64; 3],
    ) -> bool {
        let robots_may = owner.is_none_or(|(_, k)| !self.culls.above[k]);
        if robots_may
            && let Some((o, k)) = owner
            && o.solid
            && self.owner_hides(ray, o, k, rel)
        {
            return true;
        }
        if cover.boxes.is_empty() && cover.cylinders.is_empty() && (cover.robots.is_empty() || !robots_may) {
            return false;
        }
        let dist = (rel[0] * rel[0] + rel[1] * rel[1]).sqrt();
        let extent = self.shape.extent() + 1e-9;
        let geoms = &v.scene.boxes.geoms;
        cover
            .boxes
            .iter()
            .any(|b| b.dist <= dist && ray.box_hides(&geoms[b.index as usize]))
            || cover
                .cylinders
                .iter()
                .any(|b| ray.cylinder_hides(&v.scene.cylinders[b.index as usize]))
            || robots_may
                && cover.robots.iter().any(|n| {
                    if n.dist > dist + extent
                        || (rel[0] * n.rel.y - rel[1] * n.rel.x).abs() > extent * dist
                    {
                        return false;
                    }
                    let o = &v.scene.solids[n.index as usize];
                    o.solid && ray.robot_hides(&self.shape, o)
                })
    }

    /// Whether LED `k`'s own robot `o` hides it from the camera (`rel`: the LED from the
    /// camera), as [`Ray::robot_hides`] answers, each of its discs tested only where the
    /// segment may enter it. The segment's points are `p + s a`, s in [0, 1], `a = -rel` the
    /// way from the LED to the camera; from a disc's centre `c`, with `q = p - c`, they lie at
    /// squared distance `|q|² + 2 s q·a + s² |a|²`, at least `|q|²` when `q·a >= 0` (the
    /// camera on the LED's side of the disc). So a disc whose radius is below `|q|` by the
    /// margin is then not entered, and Chipmunk's segment query finds no entry: for the body
    /// `|q|` is the ring's radius ([`Culls::outside`]), for the gripper it is computed. The
    /// gripper is skipped too when the segment's line passes farther than its radius plus the
    /// margin from its centre, `cross(a, q)² > (r + margin)² |a|²`. A disc not entered does
    /// not hide (its side is not met, and its top face is tested only after an entry).
    fn owner_hides(&self, ray: &Ray, o: &Solid, k: usize, rel: &[f64; 3]) -> bool {
        let s = &self.shape;
        let p = &ray.end;
        let a = [-rel[0], -rel[1]];
        let q = [p[0] - o.centre.x, p[1] - o.centre.y];
        let body_clear = self.culls.outside[k] && q[0] * a[0] + q[1] * a[1] >= 0.0;
        if !body_clear
            && (self.body_surely_hides(ray, &o.centre, k)
                || ray.disc_hides(&o.centre, s.radius, s.height))
        {
            return true;
        }
        if s.gripper_radius <= 0.0 {
            return false;
        }
        let q = [p[0] - o.gripper.x, p[1] - o.gripper.y];
        let r = s.gripper_radius + CULL_MARGIN;
        let gripper_clear = (q[0] * a[0] + q[1] * a[1] >= 0.0 && q[0] * q[0] + q[1] * q[1] > r * r)
            || (a[0] * q[1] - a[1] * q[0]).powi(2) > r * r * (a[0] * a[0] + a[1] * a[1]);
        !gripper_clear && ray.disc_hides(&o.gripper, s.gripper_radius, s.height)
    }

    /// Whether the body disc centred at `c` surely hides its own ring LED `k`, the end of
    /// `ray`, on its far side (the LED's way to the camera heads towards `c`; false on the
    /// near side): true only where
    /// [`Ray::disc_hides`] answers true, false where it may not (the exact test then decides).
    /// Most far-side LEDs are hidden, and this proof costs no root and no division.
    ///
    /// Let the camera `C` lie outside the disc by more than the ring's radius again (so the
    /// LED, within the ring's radius of `c`, is much nearer to `c` than `C` is), and `Q` be the
    /// point of the segment at which the ray comes down to the top ([`Culls::top_share`]). If
    /// `Q` lies inside the disc by the margin, the segment enters the disc before it (at a
    /// fraction at least the margin over the length past 0, as `C` is outside), so Chipmunk's
    /// query finds the entry, and the ray there is at the side (hidden, the entry before the
    /// end) or above it, when the top face's point is `Q` itself, inside (hidden). If `Q` lies
    /// outside the disc by the margin and `c` projects beyond it, and the segment's line passes
    /// within the radius less the margin of `c`, the segment enters the disc after `Q`, where
    /// the ray is lower than the top by at least the margin's share of its descent: a side hit,
    /// before the end (the LED lies outside the disc and `c` projects between the ends). Each
    /// margin is [`CULL_MARGIN`], far above the rounding of either computation.
    #[inline]
    fn body_surely_hides(&self, ray: &Ray, c: &Point, k: usize) -> bool {
        let Some(share) = self.culls.top_share[k] else {
            return false;
        };
        let r = self.shape.radius;
        let w = [ray.start[0] - c.x, ray.start[1] - c.y];
        let far = r + 2.0 * LED_RING_RADIUS;
        if w[0] * w[0] + w[1] * w[1] <= far * far {
            return false;
        }
        let d = [ray.end[0] - ray.start[0], ray.end[1] - ray.start[1]];
        // The far side: from the LED, the way back to the camera heads towards `c`.
        if (ray.end[0] - c.x) * d[0] + (ray.end[1] - c.y) * d[1] <= 0.0 {
            return false;
        }
        let e = [w[0] + share * d[0], w[1] + share * d[1]];
        let e2 = e[0] * e[0] + e[1] * e[1];
        let (lo, hi) = (r - CULL_MARGIN, r + CULL_MARGIN);
        if e2 < lo * lo {
            return true;
        }
        let cross = d[0] * w[1] - d[1] * w[0];
        e2 > hi * hi
            && e[0] * d[0] + e[1] * d[1] < 0.0
            && cross * cross < lo * lo * (d[0] * d[0] + d[1] * d[1])
    }

    /// Whether any LED of robot `n` (the ring and the beacon lie within [`LED_RING_RADIUS`]
    /// of its centre) can fall inside the square of half side `half` the camera sees: the
    /// others are skipped whole.
    fn ring_may_show(&self, n: &Near, half: f64) -> bool {
        let reach = half + LED_RING_RADIUS + 1e-9;
        n.rel.x.abs() < reach && n.rel.y.abs() < reach
    }

    /// The robots of `near` but `target` that can hide an LED of robot `target`, into `into`
    /// (the target's own body is [`Model::owner_hides`]'s): those that [`Model::hidden`]'s
    /// cull keeps for some point within [`LED_RING_RADIUS`] of the target's centre, and that
    /// reach far enough towards it to meet the descending ray below their top.
    ///
    /// Such a robot is at most the LED's distance plus its extent from the camera, and within
    /// its extent of the camera-to-LED line; that line turns from the line to the centre by
    /// at most `asin(R / d)` (R the ring's radius, d the centre's distance), which moves a
    /// point at distance `r` by at most `r * asin(R / d)`, less than `r * tan(asin(R / d))`.
    ///
    /// And a robot's footprint lies within its extent `e` of its centre, so every point of it
    /// the ray passes over is at most `m.dist + e` from the camera; the ray to a ring LED at
    /// horizontal distance `dist >= d - R` is there at least `ELEVATION - (m.dist + e) / (d -
    /// R) * (ELEVATION - LED_RING_ELEVATION)` high (to the beacon, `d` away and higher, more),
    /// above the robot's top by the margin when `m.dist + e + margin < (d - R) * clear`
    /// ([`Culls::clear`]). Then where the segment enters either of its discs the ray is above
    /// the side, and it reaches the plane of the top farther than `m.dist + e` from the
    /// camera, outside both discs: neither test hides. All of `near` is kept when the camera
    /// is within two ring radii of the centre, where these bounds are loose. The scan stops at
    /// the first ring of `near` beyond the reach ([`Nearby::ring_limit`]).
    fn hiders<'a>(
        &self,
        nearby: &'a Nearby,
        target: &Near,
        into: &'a mut Vec<Near>,
    ) -> &'a [Near] {
        let (near, d, c) = (&nearby.robots, target.dist, target.rel);
        if d <= 2.0 * LED_RING_RADIUS {
            return near;
        }
        let extent = self.shape.extent() + 1e-9;
        let reach = d + LED_RING_RADIUS + extent + 1e-9;
        // asin(x) <= tan(asin(x)) = x / sqrt(1 - x²), here x < 1/2.
        let x = LED_RING_RADIUS / d;
        let width = (extent + reach * (x / (1.0 - x * x).sqrt())) * (1.0 + 1e-9) + 1e-9;
        let low = (d - LED_RING_RADIUS) * self.culls.clear - extent - CULL_MARGIN;
        into.clear();
        let limit = nearby.ring_limit(reach);
        into.extend(near.iter().take_while(|m| m.ring <= limit).filter(|m| {
            m.index != target.index
                && m.dist >= low
                && m.dist <= reach
                && (c.x * m.rel.y - c.y * m.rel.x).abs() <= width * d
        }));
        into
    }

    /// The boxes and cylinders near the camera `cam` that can hide an LED of robot `target`,
    /// into `boxes` and `cylinders`. The LEDs lie within [`LED_RING_RADIUS`] of its centre
    /// `c`, so every segment from the camera to one lies within that radius of the segment
    /// from the camera to `c` (their points at a share `s` of the way are `s` times the LED's
    /// offset apart). A footprint within `ρ` of its own centre (a box's circumradius, a
    /// cylinder's radius) farther than `ρ` plus the ring's radius plus [`CULL_MARGIN`] from that
    /// segment touches none of them: Chipmunk's query finds no entry, and the top face is
    /// tested only after one.
    fn cover<'a>(
        &self,
        v: &View<'_>,
        cam: &[f64; 3],
        target: &Point,
        (boxes, cylinders): (&'a mut Vec<NearBox>, &'a mut Vec<NearBox>),
    ) -> (&'a [NearBox], &'a [NearBox]) {
        let a = Point::new(cam[0], cam[1]);
        let apart = |c: &Point, rho: f64| {
            segment_point_distance(&a, target, c) > rho + LED_RING_RADIUS + CULL_MARGIN
        };
        let geoms = &v.scene.boxes.geoms;
        boxes.clear();
        boxes.extend(v.near.boxes.iter().filter(|b| {
            let g = &geoms[b.index as usize];
            !apart(&Point::from(g.pose.translation.vector), g.circumradius)
        }));
        cylinders.clear();
        cylinders.extend(v.near.cylinders.iter().filter(|b| {
            let g = &v.scene.cylinders[b.index as usize];
            !apart(&g.centre, g.radius())
        }));
        (boxes, cylinders)
    }

    /// The (row, column) of the grid's cell that holds every LED of a robot centred at `c`,
    /// if one does: the LEDs lie within [`LED_RING_RADIUS`] of it, and a coordinate's cell
    /// grows with it (a difference, a product by a positive number and a floor, each
    /// monotonic as rounded), so when both ends of that span along an axis share a cell,
    /// every LED's coordinate is in it.
    fn ring_cell(&self, c: &Point) -> Option<(u32, u32)> {
        let r = LED_RING_RADIUS + CULL_MARGIN;
        let row = self.grid.at(1, c.y - r);
        let col = self.grid.at(0, c.x - r);
        (row == self.grid.at(1, c.y + r) && col == self.grid.at(0, c.x + r)).then_some((row, col))
    }
}

impl Device for Model {
    type Spec = Spec;
    type Reading = Reading;
    type Setting = Setting;
    type Config = Config;
    type Scratch = Sight;
    /// The blobs the camera saw last, which a disabled camera keeps.
    type Slot = Reading;
    type GoldenCase = Plan;
    type GoldenFrame = Golden;

    /// `show_rays` draws, `medium` is the table's; `implementation` is checked against
    /// [`Device::ARGOS_IMPLEMENTATIONS`].
    const ARGOS_IGNORED: &'static [&'static str] = &["implementation", "show_rays", "medium"];

    const ARGOS_IMPLEMENTATIONS: &'static [&'static str] = &["rot_z_only"];

    fn check(spec: &Spec, s: &Scenario) -> Result<(), Problem> {
        noise::check_std_dev("noise_std_dev", spec.noise_std_dev)?;
        if !(spec.aperture_deg > 0.0 && spec.aperture_deg < 90.0) {
            return Err((
                "aperture_deg".into(),
                format!("{} is not in (0, 90) degrees", spec.aperture_deg),
            ));
        }
        if let Some(g) = spec.grid_size
            && g.contains(&0)
        {
            return Err((
                "grid_size".into(),
                format!("{g:?}: the grid has at least one cell along each axis"),
            ));
        }
        let leds = s
            .devices
            .leds
            .as_ref()
            .is_some_and(|l| l.medium == spec.medium);
        let lights = s
            .arena
            .lights
            .iter()
            .any(|l| l.medium.as_deref() == Some(spec.medium.as_str()));
        if !leds && !lights {
            return Err((
                "medium".into(),
                format!(
                    "no LEDs ([leds] with medium = {:?}) and no light of [[arena.lights]] are in the LED medium {:?}: the camera would see nothing",
                    spec.medium, spec.medium
                ),
            ));
        }
        Ok(())
    }

    fn config(_: &Spec, _s: &Scenario) -> Config {}

    fn new(spec: &Spec, s: &Scenario, robots: usize) -> Model {
        let grid = Grid::new(s, spec.grid_size);
        let shape = crate::sim::arena::robot_shape(s);
        let offsets = std::array::from_fn(led_offset);
        // ARGoS's box from the floor to the camera: its centre half the camera's height up
        // and its half height the same, which halving and doubling keep exact, so from
        // exactly 0 to exactly the camera's height.
        let layers = (grid.at(2, 0.0), grid.at(2, ELEVATION));
        let led_layers: [Option<u32>; LEDS] = std::array::from_fn(|k| {
            let layer = grid.at(2, offsets[k][2]);
            (layers.0..=layers.1).contains(&layer).then_some(layer)
        });
        Model {
            half_range: half_range(spec.aperture_deg),
            own: None,
            lights: s
                .arena
                .lights
                .iter()
                .filter(|l| l.medium.as_deref() == Some(spec.medium.as_str()))
                .filter(|l| l.colour != Rgb::BLACK)
                .map(|l| Light {
                    position: l.position,
                    colour: l.colour,
                })
                .collect(),
            shape,
            grid,
            layers,
            offsets,
            led_layers,
            one_layer: led_layers.iter().flatten().all(|l| Some(l) == led_layers.iter().flatten().next()),
            culls: Culls::new(&shape, &offsets),
            enabled: vec![false; robots],
            leds: s
                .devices
                .leds
                .as_ref()
                .is_some_and(|l| l.medium == spec.medium),
            noise_std_dev: spec.noise_std_dev,
            noise: Source::new(Purpose::CAMERA),
        }
    }

    fn noise(&mut self) -> Option<&mut Source> {
        Some(&mut self.noise)
    }

    const ARGOS_NOISE: &'static [&'static str] = &["noise_std_dev"];

    fn noise_key<'a>(spec: &'a mut Spec, _name: &str) -> Option<Key<'a>> {
        Some(Key::StdDev(&mut spec.noise_std_dev))
    }

    fn channels(r: &Reading, out: &mut dyn FnMut(String, f64)) {
        for (k, b) in r.blobs().iter().enumerate() {
            out(format!("camera[{}].distance", k + 1), b.distance_cm);
            out(format!("camera[{}].angle", k + 1), b.angle);
        }
    }

    fn argos_default() -> Option<Spec> {
        Some(Spec::default())
    }

    /// A `<foot-bot>`'s own `omnidirectional_camera_aperture`.
    const OWN_KEYS: &'static [&'static str] = &["aperture_deg"];

    fn own(&mut self, i: usize, spec: &Spec) {
        let half = half_range(spec.aperture_deg);
        if half == self.half_range && self.own.is_none() {
            return;
        }
        let (table, n) = (self.half_range, self.enabled.len());
        if let Some(h) = self.own.get_or_insert_with(|| vec![table; n]).get_mut(i) {
            *h = half;
        }
    }

    /// An LED's owner is within the widest square's half diagonal and the ring's radius; a
    /// body (a robot or a box) that hides it lies between.
    fn reach(&self) -> Reach {
        let widest = self
            .own
            .iter()
            .flatten()
            .copied()
            .fold(self.half_range, f64::max);
        let r = widest * std::f64::consts::SQRT_2
            + LED_RING_RADIUS
            + self.shape.extent()
            + 1e-6;
        Reach {
            robots: r,
            boxes: r,
        }
    }

    fn import_entity(
        spec: &mut Spec,
        attr: &mut dyn FnMut(&str) -> Result<Option<f64>, String>,
    ) -> Result<(), String> {
        if let Some(a) = attr("omnidirectional_camera_aperture")? {
            spec.aperture_deg = a;
        }
        Ok(())
    }

    fn apply(&mut self, i: usize, s: &Setting) {
        if let Some(e) = self.enabled.get_mut(i) {
            *e = s.is_enabled();
        }
    }

    fn sense(&self, v: &View<'_>, sight: &mut Sight, last: &mut Reading, out: &mut Reading) {
        if !self.enabled.get(v.index).copied().unwrap_or(false) {
            copy(last, out);
            return;
        }
        let Sight {
            blobs,
            found,
            occluders,
            boxes,
            cylinders,
        } = sight;
        blobs.clear();
        found.clear();
        let c = v.me.centre;
        let cam = [c.x, c.y, ELEVATION];
        // The yaw as the embodied entity's orientation gives it back (`ToEulerAngles`).
        let yaw = super::positioning::orientation(v.me.yaw).euler_zyx()[0];
        let half = match &self.own {
            Some(own) => own.get(v.index).copied().unwrap_or(self.half_range),
            None => self.half_range,
        };
        let camera = (&cam, yaw, half);
        let mut draws = (self.noise_std_dev > 0.0).then(|| self.noise.draws(v.index));
        for (k, l) in self.lights.iter().enumerate() {
            let visited = (self.layers.0..=self.layers.1).contains(&self.grid.at(2, l.position[2]));
            let cover = Cover {
                robots: &v.near.robots,
                boxes: &v.near.boxes,
                cylinders: &v.near.cylinders,
            };
            if let Some(blob) = self.see(
                v,
                &cover,
                None,
                camera,
                (l.position, visited),
                l.colour,
                &mut draws,
            ) {
                let (layer, row, col) = self.grid.cell(&l.position);
                found.push(Found {
                    key: grid_key(layer, row, col, k as u32),
                    start: blobs.len() as u32,
                    len: 1,
                });
                blobs.push(blob);
            }
        }
        if self.leds {
            let leds = v.scene.leds;
            let first = self.lights.len() as u32;
            for n in &v.near.robots {
                let j = n.index as usize;
                let Some(set) = leds.get(j).filter(|s| s.lit()) else {
                    continue;
                };
                if !self.ring_may_show(n, half) {
                    continue;
                }
                let o = &v.scene.solids[j];
                let (near_boxes, near_cylinders) =
                    self.cover(v, &cam, &o.centre, (&mut *boxes, &mut *cylinders));
                let cover = Cover {
                    robots: self.hiders(v.near, n, occluders),
                    boxes: near_boxes,
                    cylinders: near_cylinders,
                };
                // The heading's cosine and sine are the yaw's `sin_cos`.
                let (sin, cos) = (o.heading.im, o.heading.re);
                // One run for the robot when its LEDs share a cell, else one per blob.
                let cell = self.ring_cell(&o.centre).filter(|_| self.one_layer);
                let start = blobs.len() as u32;
                let mut run: Option<u128> = None;
                for (k, (colour, off)) in set.colours.iter().zip(&self.offsets).enumerate() {
                    if *colour == Rgb::BLACK {
                        continue;
                    }
                    let p = [
                        o.centre.x + off[0] * cos - off[1] * sin,
                        o.centre.y + off[0] * sin + off[1] * cos,
                        off[2],
                    ];
                    let layer = self.led_layers[k];
                    let seen = (p, layer.is_some());
                    let Some(blob) = self.see(v, &cover, Some((o, k)), camera, seen, *colour, &mut draws)
                    else {
                        continue;
                    };
                    let entity = first + (j * LEDS + k) as u32;
                    let layer = layer.unwrap_or(0);
                    match cell {
                        Some((row, col)) => {
                            run.get_or_insert(grid_key(layer, row, col, entity));
                        }
                        None => found.push(Found {
                            key: grid_key(layer, self.grid.at(1, p[1]), self.grid.at(0, p[0]), entity),
                            start: blobs.len() as u32,
                            len: 1,
                        }),
                    }
                    blobs.push(blob);
                }
                if let Some(key) = run {
                    found.push(Found {
                        key,
                        start,
                        len: blobs.len() as u32 - start,
                    });
                }
            }
        }
        found.sort_unstable_by_key(|f| f.key);
        out.clear();
        for f in found.iter() {
            for b in &blobs[f.start as usize..(f.start + f.len) as usize] {
                out.push(*b);
            }
        }
        copy(out, last);
    }

    fn golden_scripted(plan: &Plan, number: u8, tick: u64) -> Option<Setting> {
        plan.enabled(number, tick).map(Setting::new)
    }

    fn compare(_: &Spec, g: &Golden, got: &Reading, c: &mut Compare<'_>) {
        let Some(want) = &g.camera else { return };
        c.lengths("camera", want.len(), got.blobs().len(), "blobs");
        for (k, (want, have)) in want.iter().zip(got.blobs()).enumerate() {
            let tol = c.tol;
            let mut problems: Vec<String> = [
                c.check(
                    "camera",
                    "distance",
                    want.distance,
                    have.distance_cm,
                    tol.distance_cm,
                ),
                c.check("camera", "angle", want.angle, have.angle, tol.angle),
            ]
            .into_iter()
            .flatten()
            .collect();
            let [r, gr, b] = want.color;
            if have.colour != Rgb(r, gr, b) {
                problems.push(format!(
                    "color: ARGoS {:?}, ours {:?}",
                    want.color, have.colour
                ));
            }
            c.outside_if("camera", Some(k), problems);
        }
    }
}

/// `to` becomes `from` (its blobs in use, not the whole array).
fn copy(from: &Reading, to: &mut Reading) {
    let n = from.blobs().len();
    to.len = from.len;
    to.overflow = from.overflow;
    to.blobs[..n].copy_from_slice(&from.blobs[..n]);
}

/// What a golden case's scripts do with the camera, robot by robot: (first tick it acts,
/// enabled), in the order they act; `enable()` in ARGoS's `init()` senses from tick 1, in
/// step t from tick t + 1.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Plan {
    pub by_robot: std::collections::BTreeMap<u8, Vec<(u64, bool)>>,
}

impl Plan {
    pub fn enabled(&self, number: u8, tick: u64) -> Option<bool> {
        let actions = self.by_robot.get(&number)?;
        Some(
            actions
                .iter()
                .rev()
                .find(|a| a.0 <= tick)
                .is_some_and(|a| a.1),
        )
    }
}

impl GoldenPart for Plan {
    const KEYS: &'static [&'static str] = &[];

    fn read<'de, D: Deserializer<'de>>(&mut self, _k: usize, _d: D) -> Result<(), D::Error> {
        Ok(())
    }
}

/// One blob of a golden frame, as ARGoS's Lua table held it.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoldenBlob {
    pub distance: f64,
    pub angle: f64,
    pub color: [u8; 3],
}

/// A golden frame's `camera`: the blobs as ARGoS listed them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Golden {
    pub camera: Option<Vec<GoldenBlob>>,
}

impl GoldenPart for Golden {
    const KEYS: &'static [&'static str] = &["camera"];
    const SENSORS: &'static [&'static str] = &["camera"];
    /// `camera.json` is not among the files whose every case must pass (`cam_moving`'s poses
    /// are dynamics2d's), so the tests replay it on its own.
    const FILES: &'static [&'static str] = &[];

    fn read<'de, D: Deserializer<'de>>(&mut self, _k: usize, d: D) -> Result<(), D::Error> {
        self.camera = Some(Vec::deserialize(d)?);
        Ok(())
    }
}

/// The blobs robot `i`'s camera sees with no cull at all: every light and every lit LED of
/// every other robot tested against every box and every robot's body and gripper with the
/// exact ray tests, sorted by their places in the grid. The oracle the culls are checked
/// against.
#[cfg(test)]
pub(super) fn uncull_blobs(
    m: &Model,
    i: usize,
    solids: &[Solid],
    leds: &[protocol::devices::leds::Setting],
    boxes: &[crate::sim::geometry::BoxGeom],
) -> Vec<Blob> {
    let me = &solids[i];
    let cam = [me.centre.x, me.centre.y, ELEVATION];
    let yaw = super::positioning::orientation(me.yaw).euler_zyx()[0];
    let half = m.own.as_ref().map_or(m.half_range, |own| own[i]);
    let shape = &m.shape;
    let mut found = Vec::new();
    let mut look = |p: [f64; 3], colour: Rgb, entity: u32| {
        let rel = [p[0] - cam[0], p[1] - cam[1], p[2] - cam[2]];
        let layer = m.grid.at(2, p[2]);
        if !(rel[0].abs() < half
            && rel[1].abs() < half
            && rel[2] < cam[2]
            && (m.layers.0..=m.layers.1).contains(&layer))
        {
            return;
        }
        let ray = Ray { start: cam, end: p };
        let hidden = boxes.iter().any(|g| ray.box_hides(g))
            || solids.iter().enumerate().any(|(j, o)| {
                j != i
                    && o.solid
                    && (ray.disc_hides(&o.centre, shape.radius, shape.height)
                        || (shape.gripper_radius > 0.0
                            && ray.disc_hides(&o.gripper, shape.gripper_radius, shape.height)))
            });
        if !hidden {
            let dist = (rel[0] * rel[0] + rel[1] * rel[1]).sqrt();
            let blob = Blob {
                distance_cm: dist * 100.0,
                angle: protocol::angle::normalized_difference(rel[1].atan2(rel[0]), yaw),
                colour,
                _reserved: [0; 5],
            };
            let (layer, row, col) = m.grid.cell(&p);
            found.push(((layer, row, col, entity), blob));
        }
    };
    for (k, l) in m.lights.iter().enumerate() {
        look(l.position, l.colour, k as u32);
    }
    for (j, o) in solids.iter().enumerate() {
        if j == i || !o.solid {
            continue;
        }
        let (sin, cos) = o.yaw.sin_cos();
        for (k, colour) in leds[j].colours.iter().enumerate() {
            if *colour == Rgb::BLACK {
                continue;
            }
            let off = led_offset(k);
            let p = [
                o.centre.x + off[0] * cos - off[1] * sin,
                o.centre.y + off[0] * sin + off[1] * cos,
                off[2],
            ];
            look(p, *colour, (m.lights.len() + j * LEDS + k) as u32);
        }
    }
    found.sort_by_key(|f| f.0);
    found.truncate(protocol::devices::camera::CAPACITY);
    found.into_iter().map(|f| f.1).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `footbot_entity.cpp`'s LEDs: LED 1 at 15 degrees, LED 7 opposite it, the beacon on top.
    #[test]
    fn the_leds_sit_where_argos_puts_them() {
        let one = led_offset(0);
        assert!((one[1].atan2(one[0]) - 15f64.to_radians()).abs() < 1e-12);
        let seven = led_offset(6);
        assert!((seven[1].atan2(seven[0]) - (-165f64).to_radians()).abs() < 1e-12);
        assert_eq!(led_offset(12), [0.0, 0.0, BEACON_ELEVATION]);
        assert!((one[0].hypot(one[1]) - 0.090036758).abs() < 1e-8);
    }

    /// `cam_range_edge`: 70 degrees give the half side 0.7931960334996687 m.
    #[test]
    fn the_range_on_the_ground_is_argos_s() {
        let a: f64 = 70.0 * (std::f64::consts::PI / 180.0);
        assert_eq!(ELEVATION * a.tan(), 0.7931960334996687);
    }

    /// `noise_camera`: the offset's length is the distance times Normal(0, σ), so the noisy
    /// distance spreads by about σ times it, and the angle by about σ.
    #[test]
    fn the_noise_moves_a_blob_by_a_share_of_its_distance() {
        let mut source = Source::new(Purpose::CAMERA);
        source.seed(noise::Streams::new(16071));
        let (mut dist, mut angle) = (Vec::new(), Vec::new());
        for tick in 1..=4000 {
            source.begin(tick);
            let p = noisy([0.5, 0.0], 0.05, &mut source.draws(0));
            dist.push(p[0].hypot(p[1]));
            angle.push(p[1].atan2(p[0]));
        }
        let sd = |v: &[f64]| {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            (m, (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt())
        };
        let (mean, spread) = sd(&dist);
        // ARGoS: camera[7] 0.5 m ahead, mean 50.01 cm, std 1.73 cm.
        assert!((mean - 0.5).abs() < 0.002, "{mean}");
        assert!((spread - 0.0173).abs() < 0.0015, "{spread}");
        let (mean, spread) = sd(&angle);
        assert!(mean.abs() < 0.003, "{mean}");
        assert!((spread - 0.0355).abs() < 0.003, "{spread}");
        assert_eq!(noisy([0.5, 0.0], 0.0, &mut source.draws(0)), [0.5, 0.0]);
    }

    /// The study's arena with LEDs and a camera of ARGoS's defaults.
    fn with_camera() -> Scenario {
        let mut s = Scenario::default_landmarks();
        s.devices.camera = Some(Spec::default());
        s.devices.leds = Some(Default::default());
        s
    }

    /// ARGoS's default grid over an arena 1 m high is one layer, which the camera visits
    /// whole; `grid_size="4,4,4"` makes four layers of 0.25 m, of which the camera, 0.289 m
    /// up, visits the two lowest (`cam_lights_grid_z`: a light at 0.55 m lies in the third).
    #[test]
    fn the_camera_visits_the_layers_from_the_floor_to_its_own() {
        let s = with_camera();
        let plain = Model::new(&Spec::default(), &s, 1);
        assert_eq!(plain.layers, (0, 0));
        assert_eq!(plain.grid.cell(&[0.4, 0.0, 0.55]).0, 0);
        let four = Spec {
            grid_size: Some([4, 4, 4]),
            ..Spec::default()
        };
        let fine = Model::new(&four, &s, 1);
        assert_eq!(fine.layers, (0, 1));
        assert_eq!(fine.grid.cell(&[0.4, 0.0, 0.45]).0, 1);
        assert_eq!(fine.grid.cell(&[0.4, 0.0, 0.55]).0, 2);
        assert_eq!(parse_grid_size(" 4, 4 ,4"), Ok([4, 4, 4]));
        for bad in ["4,4", "4,0,4", "4,4,4,4", "a,b,c", "4.5,4,4"] {
            assert!(parse_grid_size(bad).is_err(), "{bad}");
        }
    }

    /// A camera placed for [`a_body_surely_hides_only_what_the_exact_test_hides`]: LED `k`
    /// of a robot at the origin turned by `yaw`, and the camera placed so that either the
    /// point where its ray comes down to the top lies `off` outside the body's edge in the
    /// direction `at` (`by_top`), or the segment's line passes `off` outside the edge on the
    /// side `at` picks, the camera `len` from the LED.
    fn placed_camera(m: &Model, k: usize, yaw: f64, by_top: bool, at: f64, off: f64, len: f64) -> Ray {
        let (sin, cos) = yaw.sin_cos();
        let o = m.offsets[k];
        let led = [o[0] * cos - o[1] * sin, o[0] * sin + o[1] * cos, o[2]];
        let r = m.shape.radius + off;
        let cam = if by_top {
            let share = (ELEVATION - m.shape.height) / (ELEVATION - led[2]);
            let q = [r * at.cos(), r * at.sin()];
            [
                led[0] + (q[0] - led[0]) / (1.0 - share),
                led[1] + (q[1] - led[1]) / (1.0 - share),
            ]
        } else {
            // The line through the LED tangent to the circle of radius `r` about the origin.
            let l = led[0].hypot(led[1]);
            let side = if at.sin() >= 0.0 { 1.0 } else { -1.0 };
            let base = led[1].atan2(led[0]) + std::f64::consts::PI;
            let turn = side * (r / l).clamp(-1.0, 1.0).asin();
            let dir = [(base + turn).cos(), (base + turn).sin()];
            [led[0] + dir[0] * len, led[1] + dir[1] * len]
        };
        Ray {
            start: [cam[0], cam[1], ELEVATION],
            end: led,
        }
    }

    proptest::proptest! {
        /// The far side's proof of occlusion never claims an LED the exact test sees, for
        /// robots of any size and height, cameras anywhere, and cameras placed so that the
        /// ray's descent to the top, or its line, grazes the body's edge.
        #[test]
        fn a_body_surely_hides_only_what_the_exact_test_hides(
            radius in 0.04f64..0.1,
            height in 0.05f64..0.3,
            k in 0usize..RING,
            yaw in -3.2f64..3.2,
            place in 0u8..3,
            at in -3.2f64..3.2,
            off in proptest::prop_oneof![
                proptest::strategy::Just(0.0),
                proptest::strategy::Just(1e-9),
                proptest::strategy::Just(-1e-9),
                proptest::strategy::Just(1.5e-7),
                proptest::strategy::Just(-1.5e-7),
                -0.05f64..0.05
            ],
            len in 0.05f64..1.2,
            free in (-1.2f64..1.2, -1.2f64..1.2),
        ) {
            let mut m = Model::new(&Spec::default(), &with_camera(), 1);
            m.shape = RobotShape { radius, gripper_radius: 0.0, height };
            m.culls = Culls::new(&m.shape, &m.offsets);
            let ray = match place {
                0 => placed_camera(&m, k, yaw, true, at, off, len),
                1 => placed_camera(&m, k, yaw, false, at, off, len),
                _ => Ray {
                    start: [free.0, free.1, ELEVATION],
                    end: placed_camera(&m, k, yaw, true, at, off, len).end,
                },
            };
            let c = Point::origin();
            if m.body_surely_hides(&ray, &c, k) {
                proptest::prop_assert!(ray.disc_hides(&c, radius, height), "{:?}", (ray.start, ray.end));
            }
        }
    }

    /// In the bench's crowd the proof settles most far-side LEDs: a camera 0.3 m and 0.7 m
    /// from a foot-bot proves every LED it cannot see at all hidden, and the exact test agrees.
    #[test]
    fn the_far_side_of_a_foot_bot_is_proved_hidden() {
        let m = Model::new(&Spec::default(), &with_camera(), 1);
        let c = Point::origin();
        let mut proved = 0;
        for dist in [0.3, 0.7] {
            for k in 0..RING {
                let end = {
                    let o = m.offsets[k];
                    [o[0], o[1], o[2]]
                };
                let ray = Ray {
                    start: [dist, 0.0, ELEVATION],
                    end,
                };
                let exact = ray.disc_hides(&c, m.shape.radius, m.shape.height);
                if m.body_surely_hides(&ray, &c, k) {
                    assert!(exact, "{dist} m, LED {k}");
                    proved += 1;
                }
            }
        }
        assert!(proved >= 8, "{proved} of the far side's LEDs proved hidden");
    }

    #[test]
    fn a_disabled_camera_follows_its_last_switch() {
        let mut p = Plan::default();
        p.by_robot.insert(3, vec![(3, true), (6, false)]);
        assert_eq!(p.enabled(3, 2), Some(false));
        assert_eq!(p.enabled(3, 3), Some(true));
        assert_eq!(p.enabled(3, 6), Some(false));
        assert_eq!(p.enabled(1, 6), None);
    }
}
