//! Shapes and ray casts against boxes and robot bodies, with spatial indexes (a box index and
//! a robot grid) so that cost grows linearly with the number of robots. The lowest module of
//! the simulation: it imports nothing else of it.
//!
//! The queries reproduce what ARGoS's dynamics2d engine (Chipmunk 6.0) answers, because the
//! golden readings were produced by it:
//! - a ray reports the first surface it *enters*; a shape that contains the ray's start is not
//!   hit at all (Chipmunk's circle and polygon segment queries both behave this way);
//! - a hit counts only when it is strictly closer than the ray's end
//!   (`GetClosestEmbodiedEntityIntersectedByRay` starts from t = 1 and keeps `t < best`);
//! - a box or a robot blocks a ray at height z only when z is within its vertical extent,
//!   bounds included (the engine compares the hit point's z with the model's bounding box).
//!
//! Points, vectors and poses are nalgebra's (`Point2`, `Vector2`, `Isometry2`, a heading as
//! a `UnitComplex`), and boxes are parry2d's `Cuboid` at an `Isometry2`. The ray casts are a
//! thin layer of their own over those shapes, because ARGoS's answers depend on Chipmunk's
//! semantics and its exact arithmetic, which parry's `RayCast` does not share: parry reports
//! a ray starting inside a solid shape as a hit at 0, and its casts are other operations, so
//! their last bit need not match, and a last bit moves scanner readings and, through the
//! controller, the trajectory's digest. parry's queries serve where rounding cannot matter:
//! the boxes' bounding boxes for the index, and an oracle for the casts and the signed
//! distance in the tests below.

use nalgebra::{Isometry2, Point2, Translation2, UnitComplex, Vector2};
use parry2d_f64::bounding_volume::Aabb;
use parry2d_f64::shape::{Ball, Cuboid};

/// A position in the arena (m).
pub type Point = Point2<f64>;
/// A displacement or a direction (m, or unit length).
pub type Vector = Vector2<f64>;
/// A heading: the rotation from the world's +x axis.
pub type Heading = UnitComplex<f64>;

/// Culling keeps anything within this of a ray or segment (m): far above the rounding of
/// the casts, so that a candidate Chipmunk would graze is never culled, and far below any
/// robot's or box's size.
pub const CULL_MARGIN: f64 = 1e-7;

/// The heading of `yaw` radians, its cosine and sine from one `sin_cos`.
#[inline]
pub fn heading(yaw: f64) -> Heading {
    let (s, c) = yaw.sin_cos();
    UnitComplex::from_cos_sin_unchecked(c, s)
}

/// The unit vector a heading points along.
#[inline]
pub fn direction(h: &Heading) -> Vector {
    Vector::new(h.re, h.im)
}

/// Chipmunk 6.0.2's `circleSegmentQuery`, operation for operation: the fraction `t` of the
/// segment `a -> b` at which it enters the disc, if in `[0, 1]`. The smaller root is taken,
/// so a disc containing `a` is not hit; a segment starting on the circle and heading in is hit
/// at 0.
#[inline]
pub fn segment_disc(a: &Point, b: &Point, centre: &Point, r: f64) -> Option<f64> {
    let a = a - centre;
    let b = b - centre;
    let aa = a.dot(&a);
    let ab = a.dot(&b);
    let qa = aa - 2.0 * ab + b.dot(&b);
    let qb = -2.0 * aa + 2.0 * ab;
    let qc = aa - r * r;
    let det = qb * qb - 4.0 * qa * qc;
    if det >= 0.0 {
        let t = (-qb - det.sqrt()) / (2.0 * qa);
        if (0.0..=1.0).contains(&t) {
            return Some(t);
        }
    }
    None
}

/// Chipmunk 6.0.2's `cpBBIntersectsSegment`, the gate ARGoS's space puts before every
/// static shape's segment query: a separating-axis test with a *strict* inequality, so a
/// segment running exactly along the bounding box's edge is rejected. `bb` is (left, bottom,
/// right, top).
#[inline]
fn bb_intersects_segment(bb: &[f64; 4], a: &Point, b: &Point) -> bool {
    let seg = [a.x.min(b.x), a.y.min(b.y), a.x.max(b.x), a.y.max(b.y)];
    if !(bb[0] <= seg[2] && seg[0] <= bb[2] && bb[1] <= seg[3] && seg[1] <= bb[3]) {
        return false;
    }
    let axis = Vector::new(b.y - a.y, a.x - b.x);
    let offset = Vector::new(a.x + b.x - bb[2] - bb[0], a.y + b.y - bb[3] - bb[1]);
    let extents = [bb[2] - bb[0], bb[3] - bb[1]];
    let spread = (axis.x * extents[0]).abs() + (axis.y * extents[1]).abs();
    // Strict, and false for NaN, as in C.
    axis.dot(&offset).abs().partial_cmp(&spread) == Some(std::cmp::Ordering::Less)
}

/// A contact as Chipmunk's narrow phase makes one between a disc and another shape: where,
/// the unit normal from the disc towards the other shape, and the signed distance between
/// them (negative when they overlap, as whenever there is a contact).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Touching {
    pub point: Point,
    pub normal: Vector,
    pub dist: f64,
}

/// Two discs' contact, `circle2circleQuery`: the point between the two surfaces, the normal
/// along the centres (+x when they coincide), `None` when they do not overlap.
pub fn disc_disc(p1: &Point, r1: f64, p2: &Point, r2: f64) -> Option<Touching> {
    let mindist = r1 + r2;
    let delta = p2 - p1;
    let distsq = delta.dot(&delta);
    if distsq >= mindist * mindist {
        return None;
    }
    let dist = distsq.sqrt();
    let over = if dist != 0.0 { dist } else { f64::INFINITY };
    Some(Touching {
        point: p1 + delta * (0.5 + (r1 - 0.5 * mindist) / over),
        normal: if dist != 0.0 {
            delta * (1.0 / dist)
        } else {
            Vector::new(1.0, 0.0)
        },
        dist: dist - mindist,
    })
}

/// A static cylinder standing on the floor: parry's `Ball` at its centre, its height, and the
/// bounding box dynamics2d's circle shape caches (`cpCircleShapeCacheData`), for the casts.
/// Its turn about z changes nothing: ARGoS's static body turns, the circle at its origin does
/// not move.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CylinderGeom {
    pub ball: Ball,
    pub centre: Point,
    pub height: f64,
    /// (left, bottom, right, top).
    bb: [f64; 4],
}

impl CylinderGeom {
    pub fn new(centre: Point, radius: f64, height: f64) -> CylinderGeom {
        let r = radius;
        CylinderGeom {
            ball: Ball::new(radius),
            centre,
            height,
            bb: [centre.x - r, centre.y - r, centre.x + r, centre.y + r],
        }
    }

    #[inline]
    pub fn radius(&self) -> f64 {
        self.ball.radius
    }

    /// Whether a ray at height `z` can be stopped by this cylinder (bounds included, as for
    /// a box).
    #[inline]
    pub fn blocks_at(&self, z: f64) -> bool {
        (0.0..=self.height).contains(&z)
    }

    /// Signed distance from `p` to the footprint: negative inside, the depth.
    #[inline]
    pub fn signed_distance(&self, p: &Point) -> f64 {
        (p.x - self.centre.x).hypot(p.y - self.centre.y) - self.radius()
    }

    /// The contact of a disc at `c` of radius `r` with the footprint, as Chipmunk makes it.
    pub fn disc_contact(&self, c: &Point, r: f64) -> Option<Touching> {
        disc_disc(c, r, &self.centre, self.radius())
    }

    /// Distance from `p` to the footprint (0 inside).
    #[inline]
    pub fn distance_to(&self, p: &Point) -> f64 {
        self.signed_distance(p).max(0.0)
    }

    /// Clearance between the disc of radius `r` at `p` and the footprint: negative when they
    /// overlap.
    #[inline]
    pub fn disc_clearance(&self, p: &Point, r: f64) -> f64 {
        self.signed_distance(p) - r
    }

    /// The fraction `t` of the segment `a -> b` at which it enters the cylinder, as ARGoS's
    /// dynamics2d answers it: the static shape tree's bounding-box gate, then Chipmunk's
    /// circle segment query ([`segment_disc`]). A cylinder containing `a` is never hit.
    #[inline]
    pub fn segment_entry(&self, a: &Point, b: &Point) -> Option<f64> {
        if !bb_intersects_segment(&self.bb, a, b) {
            return None;
        }
        segment_disc(a, b, &self.centre, self.radius())
    }

    /// Whether `p` lies strictly within the footprint: `cpCircleShapePointQuery`, which
    /// ARGoS's dynamics2d asks when a ray crosses a cylinder's top face.
    #[inline]
    pub fn contains_point(&self, p: &Point) -> bool {
        let d = self.centre - p;
        d.dot(&d) < self.radius() * self.radius()
    }

    /// Entry distance of a world ray along the unit direction `dir`, if in `[0, len)`.
    #[inline]
    pub fn ray_entry(&self, origin: &Point, dir: &Vector, len: f64) -> Option<f64> {
        let b = origin + dir * len;
        self.segment_entry(origin, &b)
            .map(|t| t * len)
            .filter(|&s| s < len)
    }
}

/// A static box: parry's cuboid at its pose, its height, and the polygon exactly as
/// dynamics2d hands it to Chipmunk, for the casts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxGeom {
    pub cuboid: Cuboid,
    pub pose: Isometry2<f64>,
    pub height: f64,
    /// Radius of the circle around the centre that holds the whole footprint.
    pub circumradius: f64,
    /// World vertices in Chipmunk's (clockwise) order, the edges' outward normals and plane
    /// offsets, and the bounding box (left, bottom, right, top).
    verts: [Point; 4],
    normals: [Vector; 4],
    offsets: [f64; 4],
    bb: [f64; 4],
}

impl BoxGeom {
    /// A box centred at `centre`, `half` its half extents along its own axes, turned by `yaw`
    /// radians.
    pub fn new(centre: Point, half: Vector, yaw: f64, height: f64) -> BoxGeom {
        let cuboid = Cuboid::new(half.abs());
        let half = cuboid.half_extents;
        // CDynamics2DBoxModel: a static body; the vertices rotated by cpvforangle(yaw) and
        // offset by the position in cpPolyShapeNew; setUpVerts computes the planes.
        let pose = Isometry2::from_parts(Translation2::from(centre.coords), heading(yaw));
        let verts = [
            Vector::new(-half.x, -half.y),
            Vector::new(-half.x, half.y),
            Vector::new(half.x, half.y),
            Vector::new(half.x, -half.y),
        ]
        .map(|l| pose * Point::from(l));
        let mut normals = [Vector::zeros(); 4];
        let mut offsets = [0.0; 4];
        for i in 0..4 {
            let e = verts[(i + 1) % 4] - verts[i];
            let p = Vector::new(-e.y, e.x);
            let k = 1.0 / p.dot(&p).sqrt();
            normals[i] = p * k;
            offsets[i] = normals[i].dot(&verts[i].coords);
        }
        let mut bb = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        for v in &verts {
            bb[0] = bb[0].min(v.x);
            bb[1] = bb[1].min(v.y);
            bb[2] = bb[2].max(v.x);
            bb[3] = bb[3].max(v.y);
        }
        BoxGeom {
            cuboid,
            pose,
            height,
            circumradius: half.x.hypot(half.y),
            verts,
            normals,
            offsets,
            bb,
        }
    }

    #[inline]
    pub fn centre(&self) -> Point {
        Point::from(self.pose.translation.vector)
    }

    /// Unit vector of the box's local x axis; its local y axis is this turned by +90 degrees.
    #[inline]
    pub fn axis(&self) -> Vector {
        direction(&self.pose.rotation)
    }

    /// The footprint's bounding box, from parry.
    pub fn aabb(&self) -> Aabb {
        self.cuboid.aabb(&self.pose)
    }

    /// A world vector in the box's frame.
    #[inline]
    pub fn to_local(&self, v: &Vector) -> Vector {
        let axis = self.axis();
        Vector::new(v.dot(&axis), axis.perp(v))
    }

    /// Whether a ray at height `z` can be stopped by this box.
    #[inline]
    pub fn blocks_at(&self, z: f64) -> bool {
        (0.0..=self.height).contains(&z)
    }

    /// Signed distance from `p` to the footprint: negative inside, the depth. Written out
    /// rather than parry's projection, whose last bit differs: the contact model bisects on
    /// this value's sign.
    pub fn signed_distance(&self, p: &Point) -> f64 {
        let q = self.to_local(&(p - self.centre()));
        let half = self.cuboid.half_extents;
        let qx = q.x.abs() - half.x;
        let qy = q.y.abs() - half.y;
        let outside = qx.max(0.0).hypot(qy.max(0.0));
        let inside = qx.max(qy).min(0.0);
        outside + inside
    }

    /// Distance from `p` to the footprint (0 inside).
    pub fn distance_to(&self, p: &Point) -> f64 {
        self.signed_distance(p).max(0.0)
    }

    /// Clearance between the disc of radius `r` at `p` and the footprint: negative when they
    /// overlap. Far from the box it is only a lower bound (the distance to the circumcircle),
    /// which is all a test for overlap needs.
    #[inline]
    pub fn disc_clearance(&self, p: &Point, r: f64) -> f64 {
        let c = self.centre();
        let far = (p.x - c.x).hypot(p.y - c.y) - self.circumradius - r;
        if far > 0.0 {
            return far;
        }
        self.signed_distance(p) - r
    }

    /// The contact of a disc at `c` of radius `r` with the footprint, `circle2poly`: the
    /// edge the disc is least deep beyond decides, and past that edge's ends the nearer
    /// vertex is a disc of radius 0.
    pub fn disc_contact(&self, c: &Point, r: f64) -> Option<Touching> {
        let mut mini = 0;
        let mut min = self.normals[0].dot(&c.coords) - self.offsets[0] - r;
        for i in 0..4 {
            let dist = self.normals[i].dot(&c.coords) - self.offsets[i] - r;
            if dist > 0.0 {
                return None;
            } else if dist > min {
                min = dist;
                mini = i;
            }
        }
        let n = self.normals[mini];
        let (a, b) = (self.verts[mini], self.verts[(mini + 1) % 4]);
        let cross = |p: &Vector| n.x * p.y - n.y * p.x;
        let (dta, dtb, dt) = (cross(&a.coords), cross(&b.coords), cross(&c.coords));
        if dt < dtb {
            disc_disc(c, r, &b, 0.0)
        } else if dt < dta {
            Some(Touching {
                point: c - n * (r + min / 2.0),
                normal: -n,
                dist: min,
            })
        } else {
            disc_disc(c, r, &a, 0.0)
        }
    }

    /// Half the footprint's extent along the unit direction `u`.
    #[inline]
    pub fn extent_along(&self, u: &Vector) -> f64 {
        let (axis, half) = (self.axis(), self.cuboid.half_extents);
        half.x * u.dot(&axis).abs() + half.y * axis.perp(u).abs()
    }

    /// The fraction `t` of the segment `a -> b` at which it enters the box, as ARGoS's
    /// dynamics2d answers it: the static shape tree first gates the shape by
    /// `cpBBIntersectsSegment` (a separating-axis test with a *strict* inequality, so a
    /// segment running exactly along the bounding box's edge is rejected), then Chipmunk
    /// 6.0.2's `cpPolyShapeSegmentQuery`: a face is crossed only from its outer side, within
    /// its extent (bounds included), and the last face found wins. A box containing `a` is
    /// never hit.
    #[inline]
    pub fn segment_entry(&self, a: &Point, b: &Point) -> Option<f64> {
        if !bb_intersects_segment(&self.bb, a, b) {
            return None;
        }
        let mut hit = None;
        for i in 0..4 {
            let n = self.normals[i];
            let an = a.coords.dot(&n);
            if self.offsets[i] > an {
                continue;
            }
            let bn = b.coords.dot(&n);
            let t = (self.offsets[i] - an) / (bn - an);
            // As in C, NaN passes this test (and then fails the extent test below).
            #[allow(clippy::manual_range_contains)]
            if t < 0.0 || 1.0 < t {
                continue;
            }
            let point = a.coords * (1.0 - t) + b.coords * t;
            let dt = -n.perp(&point);
            let dt_min = -n.perp(&self.verts[i].coords);
            let dt_max = -n.perp(&self.verts[(i + 1) % 4].coords);
            if dt_min <= dt && dt <= dt_max {
                hit = Some(t);
            }
        }
        hit
    }

    /// Whether `p` lies in the footprint, bounds included: Chipmunk 6.0.2's
    /// `cpPolyShapePointQuery` (the bounding box, then every face's plane), which ARGoS's
    /// dynamics2d asks when a ray crosses a box's top face.
    #[inline]
    pub fn contains_point(&self, p: &Point) -> bool {
        let bb = &self.bb;
        if !(bb[0] <= p.x && bb[2] >= p.x && bb[1] <= p.y && bb[3] >= p.y) {
            return false;
        }
        // Outside when a face's distance is above 0; as in C, a NaN distance is not.
        (0..4).all(|i| {
            let d = self.normals[i].dot(&p.coords) - self.offsets[i];
            d.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
        })
    }

    /// Entry distance of a world ray along the unit direction `dir`, if in `[0, len)`.
    #[inline]
    pub fn ray_entry(&self, origin: &Point, dir: &Vector, len: f64) -> Option<f64> {
        let b = origin + dir * len;
        self.segment_entry(origin, &b)
            .map(|t| t * len)
            .filter(|&s| s < len)
    }
}

/// For each cell of a uniform grid over the arena, the boxes that come within `reach` of any
/// point of the cell: one lookup at a robot's centre yields every box its sensors can touch.
#[derive(Clone, Debug, Default)]
pub struct BoxIndex {
    pub geoms: Vec<BoxGeom>,
    reach: f64,
    min: Point,
    cell: f64,
    nx: usize,
    ny: usize,
    /// CSR layout: cell `c`'s boxes are `items[starts[c]..starts[c + 1]]`.
    starts: Vec<u32>,
    items: Vec<u32>,
    all: Vec<u32>,
}

/// Upper bound on grid cells, so that a huge arena cannot exhaust memory.
const MAX_BOX_CELLS: usize = 1 << 18;

/// Upper bound on the entries of all cells' lists (16 MiB of them), so that many large boxes
/// (or a long reach) cannot make every cell list every box: the cells grow instead.
const MAX_BOX_ENTRIES: usize = 1 << 22;

impl BoxIndex {
    pub fn new(geoms: Vec<BoxGeom>, min: Point, max: Point, reach: f64) -> BoxIndex {
        let reach = if reach.is_finite() {
            reach.max(0.0)
        } else {
            0.0
        };
        let w = (max.x - min.x).max(0.0);
        let h = (max.y - min.y).max(0.0);
        let mut cell = 0.5_f64;
        if !(w.is_finite() && h.is_finite()) {
            cell = f64::INFINITY;
        } else {
            while (w / cell).ceil() * (h / cell).ceil() > MAX_BOX_CELLS as f64
                || entries_bound(&geoms, min, [w, h], cell, reach) > MAX_BOX_ENTRIES as f64
            {
                cell *= 2.0;
            }
        }
        let (nx, ny) = if cell.is_finite() {
            (
                ((w / cell).ceil() as usize).max(1),
                ((h / cell).ceil() as usize).max(1),
            )
        } else {
            (1, 1)
        };
        let all: Vec<u32> = (0..geoms.len() as u32).collect();
        let mut starts = Vec::with_capacity(nx * ny + 1);
        let mut items = Vec::new();
        starts.push(0);
        for cy in 0..ny {
            for cx in 0..nx {
                let lo = Point::new(min.x + cx as f64 * cell, min.y + cy as f64 * cell);
                let hi = Point::new(lo.x + cell, lo.y + cell);
                for (b, g) in geoms.iter().enumerate() {
                    if !cell.is_finite() || box_near_rect(g, lo, hi, reach) {
                        items.push(b as u32);
                    }
                }
                starts.push(items.len() as u32);
            }
        }
        BoxIndex {
            geoms,
            reach,
            min,
            cell,
            nx,
            ny,
            starts,
            items,
            all,
        }
    }

    /// How far from a query point the returned candidates are guaranteed to be complete.
    pub fn reach(&self) -> f64 {
        self.reach
    }

    /// Every box, in index order.
    pub fn all(&self) -> &[u32] {
        &self.all
    }

    /// Every box within `reach` of `p` (and maybe a few more); all boxes when `p` is outside
    /// the grid, where the per-cell lists promise nothing.
    pub fn candidates(&self, p: &Point) -> &[u32] {
        let fx = (p.x - self.min.x) / self.cell;
        let fy = (p.y - self.min.y) / self.cell;
        if !(fx >= 0.0 && fy >= 0.0 && fx < self.nx as f64 && fy < self.ny as f64) {
            return &self.all;
        }
        let c = fy as usize * self.nx + fx as usize;
        &self.items[self.starts[c] as usize..self.starts[c + 1] as usize]
    }
}

/// At least how many cell entries a grid of `cell`-wide cells over `min + size` would hold:
/// each box counted in every cell its bounding box, grown by `reach`, overlaps. A box whose
/// bounds are not numbers counts in every cell.
fn entries_bound(geoms: &[BoxGeom], min: Point, size: [f64; 2], cell: f64, reach: f64) -> f64 {
    let n = [
        (size[0] / cell).ceil().max(1.0),
        (size[1] / cell).ceil().max(1.0),
    ];
    // Wider than `box_near_rect`'s own slack, so that the count never falls short.
    let grow = reach * (1.0 + 1e-9) + 1e-9;
    geoms
        .iter()
        .map(|g| {
            let bb = g.aabb();
            (0..2)
                .map(|k| {
                    let lo = ((bb.mins[k] - grow - min[k]) / cell).floor();
                    let hi = ((bb.maxs[k] + grow - min[k]) / cell).floor();
                    let span = hi.min(n[k] - 1.0) - lo.max(0.0) + 1.0;
                    if span.is_nan() { n[k] } else { span.max(0.0) }
                })
                .product::<f64>()
        })
        .sum()
}

/// Conservative: whether the box's footprint comes within `reach` of the rectangle.
fn box_near_rect(g: &BoxGeom, lo: Point, hi: Point, reach: f64) -> bool {
    let bb = g.aabb();
    let dx = (lo.x - bb.maxs.x).max(bb.mins.x - hi.x).max(0.0);
    let dy = (lo.y - bb.maxs.y).max(bb.mins.y - hi.y).max(0.0);
    dx * dx + dy * dy <= reach * reach * (1.0 + 1e-12) + 1e-12
}

/// The foot-bot's solid outline: the body cylinder and the gripper disc in front of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotShape {
    pub radius: f64,
    pub gripper_radius: f64,
    pub height: f64,
}

impl RobotShape {
    /// Radius around the centre that holds the body and the gripper.
    pub fn extent(&self) -> f64 {
        self.radius + self.gripper_radius.max(0.0)
    }

    /// Centre of the gripper disc of a robot at `centre` heading along `h`.
    #[inline]
    pub fn gripper_centre(&self, centre: &Point, h: &Heading) -> Point {
        centre + direction(h) * self.radius
    }

    /// The fraction of the segment `a -> b` at which it enters the robot (body or gripper),
    /// if in `[0, 1]`.
    #[inline]
    pub fn segment_entry(
        &self,
        a: &Point,
        b: &Point,
        centre: &Point,
        gripper: &Point,
    ) -> Option<f64> {
        let body = segment_disc(a, b, centre, self.radius);
        let grip = if self.gripper_radius > 0.0 {
            segment_disc(a, b, gripper, self.gripper_radius)
        } else {
            None
        };
        match (body, grip) {
            (Some(x), Some(y)) => Some(x.min(y)),
            (x, y) => x.or(y),
        }
    }

    /// Entry distance of a ray along the unit direction `dir` into the robot, if in
    /// `[0, len)`.
    #[inline]
    pub fn ray_entry(
        &self,
        origin: &Point,
        dir: &Vector,
        len: f64,
        centre: &Point,
        gripper: &Point,
    ) -> Option<f64> {
        let b = origin + dir * len;
        self.segment_entry(origin, &b, centre, gripper)
            .map(|t| t * len)
            .filter(|&s| s < len)
    }
}

/// A uniform grid of robot indices, so that finding the robots near a point costs the same
/// whatever the swarm's size. Robots are filed one by one and may be moved to another cell
/// (motion moves them one at a time); each cell lists its robots in the order they were
/// filed, so a grid filed in index order visits a cell's robots in index order.
#[derive(Clone, Debug)]
pub struct RobotGrid {
    origin: Point,
    cell: f64,
    nx: usize,
    ny: usize,
    cells: Vec<Vec<u32>>,
    /// The cell each robot is filed in, or `usize::MAX` when it is not in the grid.
    slot: Vec<usize>,
    /// Cells that hold something, so that clearing costs only what was filed.
    used: Vec<usize>,
}

/// The grid never has more cells than this, whatever the arena's size.
const MAX_GRID_CELLS: f64 = 65536.0;

impl RobotGrid {
    /// A grid over `[min, max]` whose cells are at least `cell` wide (wider where the arena
    /// would need more than [`MAX_GRID_CELLS`]): every robot within `cell` of a point is in
    /// the 3 x 3 block of cells around it.
    pub fn new(min: Point, max: Point, cell: f64) -> RobotGrid {
        let w = (max.x - min.x).max(0.0);
        let h = (max.y - min.y).max(0.0);
        let mut cell = cell.max((w * h / MAX_GRID_CELLS).sqrt());
        if !(cell.is_finite() && cell > 0.0) {
            cell = 1.0;
        }
        if !(w.is_finite() && h.is_finite()) {
            cell = f64::INFINITY;
        }
        // `w * h` overflows to infinity for extents far beyond any valid arena (validation
        // refuses those, but hand-built scenarios skip it), and then the cell above says
        // nothing: the cap holds for the product of the cell counts, whatever the extents.
        while (w / cell).ceil() * (h / cell).ceil() > MAX_GRID_CELLS {
            cell *= 2.0;
        }
        let count =
            |extent: f64| ((extent / cell).ceil() as usize).clamp(1, MAX_GRID_CELLS as usize);
        let (nx, ny) = (count(w), count(h));
        RobotGrid {
            origin: min,
            cell,
            nx,
            ny,
            cells: vec![Vec::new(); nx * ny],
            slot: Vec::new(),
            used: Vec::new(),
        }
    }

    /// Cells the grid has, across and up.
    pub fn shape(&self) -> (usize, usize) {
        (self.nx, self.ny)
    }

    fn coords(&self, p: &Point) -> (usize, usize) {
        // `as` saturates (NaN becomes 0), and clamping keeps far-off points in edge cells,
        // which is still correct: clamping never moves two points further apart in cells.
        let ix = (((p.x - self.origin.x) / self.cell).floor() as i64).clamp(0, self.nx as i64 - 1);
        let iy = (((p.y - self.origin.y) / self.cell).floor() as i64).clamp(0, self.ny as i64 - 1);
        (ix as usize, iy as usize)
    }

    /// Empties the grid, for `robots` robots to be filed.
    pub fn clear(&mut self, robots: usize) {
        for &c in &self.used {
            self.cells[c].clear();
        }
        self.used.clear();
        self.slot.clear();
        self.slot.resize(robots, usize::MAX);
    }

    pub fn insert(&mut self, i: usize, p: &Point) {
        let (ix, iy) = self.coords(p);
        let c = iy * self.nx + ix;
        if self.cells[c].is_empty() {
            self.used.push(c);
        }
        self.cells[c].push(i as u32);
        if i >= self.slot.len() {
            self.slot.resize(i + 1, usize::MAX);
        }
        self.slot[i] = c;
    }

    /// Files robot `i` under its new position.
    pub fn relocate(&mut self, i: usize, p: &Point) {
        let (ix, iy) = self.coords(p);
        let c = iy * self.nx + ix;
        let old = self.slot.get(i).copied().unwrap_or(usize::MAX);
        if old == c {
            return;
        }
        if old != usize::MAX
            && let Some(k) = self.cells[old].iter().position(|&j| j as usize == i)
        {
            self.cells[old].swap_remove(k);
        }
        self.insert(i, p);
    }

    /// Calls `visit` with every robot filed in a cell that reaches within `radius` of `p`
    /// (and possibly a few further away), row by row.
    #[inline]
    pub fn for_each_within(&self, p: &Point, radius: f64, mut visit: impl FnMut(usize)) {
        let span = (radius / self.cell).ceil();
        let span = if span.is_finite() && span >= 1.0 {
            (span as usize).min(self.nx.max(self.ny))
        } else {
            1
        };
        let (ix, iy) = self.coords(p);
        for y in iy.saturating_sub(span)..=(iy + span).min(self.ny - 1) {
            for x in ix.saturating_sub(span)..=(ix + span).min(self.nx - 1) {
                for &j in &self.cells[y * self.nx + x] {
                    visit(j as usize);
                }
            }
        }
    }

    /// Calls `visit` with every robot filed near `p` (within one cell), until it returns
    /// false; returns whether every call returned true.
    pub fn all_near(&self, p: &Point, mut visit: impl FnMut(usize) -> bool) -> bool {
        let (ix, iy) = self.coords(p);
        for y in iy.saturating_sub(1)..=(iy + 1).min(self.ny - 1) {
            for x in ix.saturating_sub(1)..=(ix + 1).min(self.nx - 1) {
                for &j in &self.cells[y * self.nx + x] {
                    if !visit(j as usize) {
                        return false;
                    }
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn p(x: f64, y: f64) -> Point {
        Point::new(x, y)
    }

    fn v(x: f64, y: f64) -> Vector {
        Vector::new(x, y)
    }

    /// Entry distance into a disc along a unit direction, if in `[0, len)`.
    fn disc(origin: Point, dir: Vector, len: f64, centre: Point, r: f64) -> Option<f64> {
        segment_disc(&origin, &(origin + dir * len), &centre, r)
            .map(|t| t * len)
            .filter(|&s| s < len)
    }

    /// A cylinder is Chipmunk's circle behind the static tree's bounding-box gate: entered from
    /// outside, never from inside; a segment tangent to it along its bounding box's edge is
    /// rejected by the gate (`cyl_rab_occlusion`'s tangent cylinder does not occlude), one
    /// tangent elsewhere is not.
    #[test]
    fn cylinder_entry_tangent_and_start_inside() {
        let c = CylinderGeom::new(p(1.0, 0.0), 0.5, 0.2);
        assert_eq!(c.ray_entry(&p(-1.0, 0.0), &v(1.0, 0.0), 10.0), Some(1.5));
        assert_eq!(c.ray_entry(&p(1.0, 0.0), &v(1.0, 0.0), 10.0), None);
        assert_eq!(c.ray_entry(&p(-1.0, 0.0), &v(-1.0, 0.0), 10.0), None);
        // Tangent along the top of the bounding box: the circle query alone would hit it.
        assert!(segment_disc(&p(-1.0, 0.5), &p(3.0, 0.5), &c.centre, 0.5).is_some());
        assert_eq!(c.segment_entry(&p(-1.0, 0.5), &p(3.0, 0.5)), None);
        assert!(c.blocks_at(0.0) && c.blocks_at(0.2) && !c.blocks_at(0.2000001));
        assert!(c.contains_point(&p(1.2, 0.2)));
        // The top face's test is strict.
        assert!(!c.contains_point(&p(1.5, 0.0)));
        assert_eq!(c.signed_distance(&p(1.0, 2.0)), 1.5);
        assert_eq!(c.distance_to(&p(1.0, 0.1)), 0.0);
        assert_eq!(c.disc_clearance(&p(1.0, 2.0), 0.5), 1.0);
    }

    proptest! {
        /// Away from tangents and the ray's end, the cylinder's entry is parry's `Ball` cast.
        #[test]
        fn cylinder_entry_is_parry_s_ball_cast(
            ox in -3.0f64..3.0, oy in -3.0f64..3.0, ang in -4.0f64..4.0,
            cx in -2.0f64..2.0, cy in -2.0f64..2.0, r in 0.05f64..1.0,
        ) {
            use parry2d_f64::query::{Ray, RayCast};
            let origin = p(ox, oy);
            let dir = direction(&heading(ang));
            let c = CylinderGeom::new(p(cx, cy), r, 1.0);
            prop_assume!(c.signed_distance(&origin) > 1e-6);
            let iso = Isometry2::translation(cx, cy);
            let theirs = c.ball.cast_ray(&iso, &Ray::new(origin, dir), 5.0, true);
            match (c.ray_entry(&origin, &dir, 5.0), theirs) {
                (Some(a), Some(b)) => prop_assert!((a - b).abs() < 1e-9, "{a} vs {b}"),
                (None, None) => {}
                (a, b) => {
                    let s = a.or(b).unwrap();
                    let tangent = (dir.perp(&(c.centre - origin)).abs() - r).abs() < 1e-6;
                    prop_assert!(tangent || (s - 5.0).abs() < 1e-6, "{a:?} vs {b:?}");
                }
            }
        }
    }

    #[test]
    fn disc_entry_and_start_inside() {
        assert_eq!(
            disc(p(0.0, 0.0), v(1.0, 0.0), 10.0, p(5.0, 0.0), 1.0),
            Some(4.0)
        );
        // Starting inside: no hit, as in Chipmunk.
        assert_eq!(disc(p(5.0, 0.0), v(1.0, 0.0), 10.0, p(5.0, 0.0), 1.0), None);
        // Behind, beyond, and exactly at the end: no hit.
        assert_eq!(
            disc(p(0.0, 0.0), v(-1.0, 0.0), 10.0, p(5.0, 0.0), 1.0),
            None
        );
        assert_eq!(disc(p(0.0, 0.0), v(1.0, 0.0), 3.0, p(5.0, 0.0), 1.0), None);
        assert_eq!(disc(p(0.0, 0.0), v(1.0, 0.0), 4.0, p(5.0, 0.0), 1.0), None);
        // On the circle heading in: hit at 0; heading out: none.
        assert_eq!(
            disc(p(4.0, 0.0), v(1.0, 0.0), 1.0, p(5.0, 0.0), 1.0),
            Some(0.0)
        );
        assert_eq!(disc(p(4.0, 0.0), v(-1.0, 0.0), 1.0, p(5.0, 0.0), 1.0), None);
    }

    #[test]
    fn box_entry_faces_corners_and_inside() {
        let g = BoxGeom::new(p(0.0, 0.0), v(1.0, 0.5), 0.0, 1.0);
        assert_eq!(g.ray_entry(&p(-3.0, 0.0), &v(1.0, 0.0), 10.0), Some(2.0));
        assert_eq!(g.ray_entry(&p(0.0, 2.0), &v(0.0, -1.0), 10.0), Some(1.5));
        assert_eq!(g.ray_entry(&p(0.0, 0.0), &v(1.0, 0.0), 10.0), None);
        assert_eq!(g.ray_entry(&p(-3.0, 0.6), &v(1.0, 0.0), 10.0), None);
        // A ray running exactly along an edge is rejected by the strict bounding-box test, as
        // ARGoS rejects fb1's long-range ray along the wall's end in golden `rab_pair_1.00`.
        assert_eq!(g.ray_entry(&p(-3.0, 0.5), &v(1.0, 0.0), 10.0), None);
        // Crossing the face's end point obliquely is a hit (face bounds included).
        let s = g.ray_entry(&p(-1.6, 1.3), &v(0.6, -0.8), 10.0).unwrap();
        assert!((s - 1.0).abs() < 1e-12);
        // Rotated by 90 degrees the long side is along y.
        let r = BoxGeom::new(p(0.0, 0.0), v(1.0, 0.5), std::f64::consts::FRAC_PI_2, 1.0);
        let s = r.ray_entry(&p(-3.0, 0.0), &v(1.0, 0.0), 10.0).unwrap();
        assert!((s - 2.5).abs() < 1e-12);
        assert!((r.distance_to(&p(0.0, 3.0)) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn box_index_lists_are_complete() {
        let geoms = vec![
            BoxGeom::new(p(0.0, 0.0), v(0.1, 0.1), 0.3, 1.0),
            BoxGeom::new(p(3.0, 3.0), v(0.5, 0.1), 0.0, 1.0),
        ];
        let idx = BoxIndex::new(geoms, p(-4.0, -4.0), p(4.0, 4.0), 1.0);
        for &(x, y) in &[
            (0.0, 0.0),
            (1.05, 0.0),
            (2.5, 2.5),
            (-3.9, 3.9),
            (10.0, 0.0),
        ] {
            let c = idx.candidates(&p(x, y));
            for (b, g) in idx.geoms.iter().enumerate() {
                if g.distance_to(&p(x, y)) <= 1.0 {
                    assert!(c.contains(&(b as u32)), "box {b} missing at ({x},{y})");
                }
            }
        }
    }

    /// A thousand boxes, each as big as the arena, would put every box in every one of 2^18
    /// cells (a gigabyte of lists): the cells grow instead, and the lists stay complete.
    #[test]
    fn box_index_entries_are_capped() {
        let geoms: Vec<BoxGeom> = (0..1024)
            .map(|i| BoxGeom::new(p(i as f64 * 0.1, 0.0), v(1000.0, 1000.0), 0.0, 1.0))
            .collect();
        let idx = BoxIndex::new(geoms, p(-1000.0, -1000.0), p(1000.0, 1000.0), 10.0);
        assert!(idx.items.len() <= MAX_BOX_ENTRIES, "{}", idx.items.len());
        assert!(idx.nx * idx.ny <= MAX_BOX_CELLS);
        assert_eq!(idx.candidates(&p(5.0, 5.0)).len(), 1024);
    }

    #[test]
    fn robot_grid_finds_every_neighbour() {
        let mut points = Vec::new();
        for i in 0..20 {
            for j in 0..15 {
                let x = -4.5 + i as f64 * 0.47 + (j as f64 * 0.13).sin() * 0.1;
                let y = -4.0 + j as f64 * 0.61;
                points.push(p(x, y));
            }
        }
        let mut grid = RobotGrid::new(p(-4.0, -5.0), p(4.0, 5.0), 1.2);
        grid.clear(points.len());
        for (i, q) in points.iter().enumerate() {
            if i != 7 {
                grid.insert(i, q);
            }
        }
        // Moved across cells, and back.
        grid.relocate(11, &p(3.9, 4.9));
        grid.relocate(11, &points[11]);
        for (i, q) in points.iter().enumerate() {
            let mut found = Vec::new();
            grid.for_each_within(q, 1.2, |j| found.push(j));
            for (j, o) in points.iter().enumerate() {
                if (o - q).norm() < 1.2 && j != 7 {
                    assert!(found.contains(&j), "{j} not found near {i}");
                }
            }
            assert!(!found.contains(&7));
            let mut sorted = found.clone();
            sorted.sort_unstable();
            sorted.dedup();
            assert_eq!(sorted.len(), found.len());
        }
    }

    /// An arena of +-1e300 m, whose area overflows to infinity, gets a small grid, not
    /// 65536 x 65536 cells (100 GB). Validation refuses such arenas; the grid caps itself
    /// anyway.
    #[test]
    fn a_huge_or_infinite_arena_gets_a_small_grid() {
        for (lo, hi) in [
            (-1e300, 1e300),
            (-1e150, 1e150),
            (-1e6, 1e6),
            (f64::MIN, f64::MAX),
            (0.0, f64::INFINITY),
            (f64::NAN, 1.0),
        ] {
            let g = RobotGrid::new(p(lo, lo), p(hi, hi), 0.1);
            let (nx, ny) = g.shape();
            assert!(
                (nx * ny) as f64 <= MAX_GRID_CELLS,
                "{lo}..{hi}: {nx} x {ny} cells"
            );
            let mut g = g;
            g.clear(2);
            g.insert(0, &p(0.0, 0.0));
            g.relocate(0, &p(hi, lo));
            assert!(g.all_near(&p(1.0, 1.0), |_| true));
        }
    }

    #[test]
    fn signed_distance_to_a_rotated_box() {
        let yaw = 60f64.to_radians();
        let g = BoxGeom::new(p(0.0, 3.0), v(0.75, 0.75), yaw, 1.0);
        assert!((g.signed_distance(&p(0.0, 3.0)) + 0.75).abs() < 1e-15);
        // Along the box's own x axis.
        let q = p(yaw.cos() * 1.0, 3.0 + yaw.sin() * 1.0);
        assert!((g.signed_distance(&q) - 0.25).abs() < 1e-12);
        // Beyond a corner.
        let q = p(0.0, 3.0) + heading(yaw) * v(0.75 + 0.3, 0.75 + 0.4);
        assert!((g.signed_distance(&q) - 0.5).abs() < 1e-12);
        assert_eq!(g.distance_to(&p(0.1, 3.0)), 0.0);
    }

    proptest! {
        /// The Chipmunk casts agree with parry's, for rays starting outside the shape, where
        /// both libraries answer the same question (parry hits a ray starting inside at 0,
        /// Chipmunk not at all); and the signed distance with parry's point projection.
        #[test]
        fn casts_agree_with_parry(
            ox in -3.0f64..3.0, oy in -3.0f64..3.0, ang in 0.0f64..std::f64::consts::TAU,
            cx in -1.0f64..1.0, cy in -1.0f64..1.0, hx in 0.05f64..1.0, hy in 0.05f64..1.0,
            yaw in 0.0f64..std::f64::consts::TAU, r in 0.05f64..1.0,
        ) {
            use parry2d_f64::query::{PointQuery, Ray, RayCast};
            use parry2d_f64::shape::Ball;
            let origin = p(ox, oy);
            let dir = direction(&heading(ang));
            let len = 5.0;
            let ray = Ray::new(origin, dir);
            let g = BoxGeom::new(p(cx, cy), v(hx, hy), yaw, 1.0);
            let projected = g.cuboid.distance_to_point(&g.pose, &origin, true);
            prop_assert!((g.distance_to(&origin) - projected).abs() < 1e-12);
            if g.distance_to(&origin) > 1e-6 {
                let theirs = g.cuboid.cast_ray(&g.pose, &ray, len, true);
                let ours = g.ray_entry(&origin, &dir, len);
                match (ours, theirs) {
                    (Some(a), Some(b)) => prop_assert!((a - b).abs() < 1e-9, "{a} vs {b}"),
                    (None, None) => {}
                    // Grazing a corner or the ray's end: the answers may differ.
                    (a, b) => {
                        let s = a.or(b).unwrap();
                        let q = g.to_local(&(origin + dir * s - g.centre()));
                        let corner = (q.x.abs() - hx).abs() < 1e-6 && (q.y.abs() - hy).abs() < 1e-6;
                        prop_assert!(corner || (s - len).abs() < 1e-6, "{a:?} vs {b:?}");
                    }
                }
            }
            let centre = p(cx, cy);
            if (origin - centre).norm() > r + 1e-6 {
                let iso = Isometry2::translation(cx, cy);
                let theirs = Ball::new(r).cast_ray(&iso, &ray, len, true);
                let ours = disc(origin, dir, len, centre, r);
                match (ours, theirs) {
                    (Some(a), Some(b)) => prop_assert!((a - b).abs() < 1e-9, "{a} vs {b}"),
                    (None, None) => {}
                    (a, b) => {
                        let s = a.or(b).unwrap();
                        let tangent = (dir.perp(&(centre - origin)).abs() - r).abs() < 1e-6;
                        prop_assert!(tangent || (s - len).abs() < 1e-6, "{a:?} vs {b:?}");
                    }
                }
            }
        }
    }
}
