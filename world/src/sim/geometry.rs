//! Ray casting and line of sight against boxes and robot bodies, with a spatial grid so that
//! cost grows linearly with the number of robots.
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
//! The casts are analytic and in f64. parry2d, the workspace's collision library, is f32
//! only (its `Real` is `f32`), which is about 5e-7 m of rounding at the arena's coordinates:
//! enough to move a proximity reading by 5e-5, fifty times the conformance tolerance. It is
//! kept as an independent oracle in the tests below.

pub type Vec2 = [f64; 2];

/// Culling keeps anything within this of a ray or segment (m): far above the rounding of
/// the casts, so that a candidate Chipmunk would graze is never culled, and far below any
/// robot's or box's size.
pub const CULL_MARGIN: f64 = 1e-7;

#[inline]
pub fn sub(a: Vec2, b: Vec2) -> Vec2 {
    [a[0] - b[0], a[1] - b[1]]
}

#[inline]
pub fn dot(a: Vec2, b: Vec2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// z component of the 3D cross product: positive when `b` is counter-clockwise of `a`.
#[inline]
pub fn cross(a: Vec2, b: Vec2) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// `v` rotated by the angle whose cosine and sine are `cs`.
#[inline]
pub fn rotate(v: Vec2, cs: Vec2) -> Vec2 {
    [cs[0] * v[0] - cs[1] * v[1], cs[1] * v[0] + cs[0] * v[1]]
}

/// Chipmunk 6.0.2's `circleSegmentQuery`, operation for operation: the fraction `t` of the
/// segment `a -> b` at which it enters the disc, if in `[0, 1]`. The smaller root is taken,
/// so a disc containing `a` is not hit; a segment starting on the circle and heading in is hit
/// at 0.
#[inline]
pub fn segment_disc(a: Vec2, b: Vec2, centre: Vec2, r: f64) -> Option<f64> {
    let a = sub(a, centre);
    let b = sub(b, centre);
    let aa = dot(a, a);
    let ab = dot(a, b);
    let qa = aa - 2.0 * ab + dot(b, b);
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

/// Distance along the unit direction `dir` from `origin` at which the ray enters the disc, if
/// that is in `[0, len)`: the geometric question, for callers that do not need Chipmunk's
/// exact rounding.
#[inline]
pub fn ray_disc(origin: Vec2, dir: Vec2, len: f64, centre: Vec2, r: f64) -> Option<f64> {
    let w = sub(centre, origin);
    let b = dot(w, dir);
    let c = dot(w, w) - r * r;
    if c < 0.0 || (b < 0.0 && c > 0.0) || b - r >= len {
        return None;
    }
    let disc = b * b - c;
    if disc < 0.0 {
        return None;
    }
    let s = b - disc.sqrt();
    (s >= 0.0 && s < len).then_some(s)
}

/// A static box prepared for ray queries: its own axes, half extents and height, and the
/// polygon exactly as dynamics2d hands it to Chipmunk.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxGeom {
    pub centre: Vec2,
    /// Unit vector of the box's local x axis; its local y axis is this turned by +90 degrees.
    pub axis: Vec2,
    pub half: Vec2,
    pub height: f64,
    /// Radius of the circle around `centre` that holds the whole footprint.
    pub circumradius: f64,
    /// World vertices in Chipmunk's (clockwise) order, the edges' outward normals and plane
    /// offsets, and the bounding box (left, bottom, right, top).
    verts: [Vec2; 4],
    normals: [Vec2; 4],
    offsets: [f64; 4],
    bb: [f64; 4],
}

impl BoxGeom {
    pub fn new(centre: Vec2, half: Vec2, yaw: f64, height: f64) -> BoxGeom {
        let (s, c) = yaw.sin_cos();
        let half = [half[0].abs(), half[1].abs()];
        // CDynamics2DBoxModel: a static body; the vertices rotated by cpvforangle(yaw) and
        // offset by the position in cpPolyShapeNew; setUpVerts computes the planes.
        let rot = [c, s];
        let local = [
            [-half[0], -half[1]],
            [-half[0], half[1]],
            [half[0], half[1]],
            [half[0], -half[1]],
        ];
        let mut verts = [[0.0; 2]; 4];
        for (v, l) in verts.iter_mut().zip(local) {
            let r = [l[0] * rot[0] - l[1] * rot[1], l[0] * rot[1] + l[1] * rot[0]];
            *v = [centre[0] + r[0], centre[1] + r[1]];
        }
        let mut normals = [[0.0; 2]; 4];
        let mut offsets = [0.0; 4];
        for i in 0..4 {
            let e = sub(verts[(i + 1) % 4], verts[i]);
            let p = [-e[1], e[0]];
            let k = 1.0 / dot(p, p).sqrt();
            normals[i] = [p[0] * k, p[1] * k];
            offsets[i] = dot(normals[i], verts[i]);
        }
        let mut bb = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        for v in &verts {
            bb[0] = bb[0].min(v[0]);
            bb[1] = bb[1].min(v[1]);
            bb[2] = bb[2].max(v[0]);
            bb[3] = bb[3].max(v[1]);
        }
        BoxGeom {
            centre,
            axis: [c, s],
            half,
            height,
            circumradius: half[0].hypot(half[1]),
            verts,
            normals,
            offsets,
            bb,
        }
    }

    /// A world vector in the box's frame.
    #[inline]
    pub fn to_local(&self, v: Vec2) -> Vec2 {
        [dot(v, self.axis), cross(self.axis, v)]
    }

    /// Whether a ray at height `z` can be stopped by this box.
    #[inline]
    pub fn blocks_at(&self, z: f64) -> bool {
        (0.0..=self.height).contains(&z)
    }

    /// Signed distance from `p` to the footprint: negative inside, the depth.
    pub fn signed_distance(&self, p: Vec2) -> f64 {
        let q = self.to_local(sub(p, self.centre));
        let qx = q[0].abs() - self.half[0];
        let qy = q[1].abs() - self.half[1];
        let outside = qx.max(0.0).hypot(qy.max(0.0));
        let inside = qx.max(qy).min(0.0);
        outside + inside
    }

    /// Distance from `p` to the footprint (0 inside).
    pub fn distance_to(&self, p: Vec2) -> f64 {
        self.signed_distance(p).max(0.0)
    }

    /// Clearance between the disc of radius `r` at `p` and the footprint: negative when they
    /// overlap. Far from the box it is only a lower bound (the distance to the circumcircle),
    /// which is all a test for overlap needs.
    #[inline]
    pub fn disc_clearance(&self, p: Vec2, r: f64) -> f64 {
        let far = (p[0] - self.centre[0]).hypot(p[1] - self.centre[1]) - self.circumradius - r;
        if far > 0.0 {
            return far;
        }
        self.signed_distance(p) - r
    }

    /// Half the footprint's extent along the unit direction `u`.
    #[inline]
    pub fn extent_along(&self, u: Vec2) -> f64 {
        self.half[0] * dot(u, self.axis).abs() + self.half[1] * cross(self.axis, u).abs()
    }

    /// The fraction `t` of the segment `a -> b` at which it enters the box, as ARGoS's
    /// dynamics2d answers it: the static shape tree first gates the shape by
    /// `cpBBIntersectsSegment` (a separating-axis test with a *strict* inequality, so a
    /// segment running exactly along the bounding box's edge is rejected), then Chipmunk
    /// 6.0.2's `cpPolyShapeSegmentQuery`: a face is crossed only from its outer side, within
    /// its extent (bounds included), and the last face found wins. A box containing `a` is
    /// never hit.
    #[inline]
    pub fn segment_entry(&self, a: Vec2, b: Vec2) -> Option<f64> {
        let bb = &self.bb;
        let seg = [
            a[0].min(b[0]),
            a[1].min(b[1]),
            a[0].max(b[0]),
            a[1].max(b[1]),
        ];
        if !(bb[0] <= seg[2] && seg[0] <= bb[2] && bb[1] <= seg[3] && seg[1] <= bb[3]) {
            return None;
        }
        let axis = [b[1] - a[1], a[0] - b[0]];
        let offset = [a[0] + b[0] - bb[2] - bb[0], a[1] + b[1] - bb[3] - bb[1]];
        let extents = [bb[2] - bb[0], bb[3] - bb[1]];
        let spread = (axis[0] * extents[0]).abs() + (axis[1] * extents[1]).abs();
        // Strict, and false for NaN, as in C.
        if dot(axis, offset).abs().partial_cmp(&spread) != Some(std::cmp::Ordering::Less) {
            return None;
        }
        let mut hit = None;
        for i in 0..4 {
            let n = self.normals[i];
            let an = dot(a, n);
            if self.offsets[i] > an {
                continue;
            }
            let bn = dot(b, n);
            let t = (self.offsets[i] - an) / (bn - an);
            // As in C, NaN passes this test (and then fails the extent test below).
            #[allow(clippy::manual_range_contains)]
            if t < 0.0 || 1.0 < t {
                continue;
            }
            let point = [a[0] * (1.0 - t) + b[0] * t, a[1] * (1.0 - t) + b[1] * t];
            let dt = -cross(n, point);
            let dt_min = -cross(n, self.verts[i]);
            let dt_max = -cross(n, self.verts[(i + 1) % 4]);
            if dt_min <= dt && dt <= dt_max {
                hit = Some(t);
            }
        }
        hit
    }

    /// Entry distance of a world ray along the unit direction `dir`, if in `[0, len)`.
    #[inline]
    pub fn ray_entry(&self, origin: Vec2, dir: Vec2, len: f64) -> Option<f64> {
        let b = [origin[0] + len * dir[0], origin[1] + len * dir[1]];
        self.segment_entry(origin, b)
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
    min: Vec2,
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
    pub fn new(geoms: Vec<BoxGeom>, min: Vec2, max: Vec2, reach: f64) -> BoxIndex {
        let reach = if reach.is_finite() {
            reach.max(0.0)
        } else {
            0.0
        };
        let w = (max[0] - min[0]).max(0.0);
        let h = (max[1] - min[1]).max(0.0);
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
                let lo = [min[0] + cx as f64 * cell, min[1] + cy as f64 * cell];
                let hi = [lo[0] + cell, lo[1] + cell];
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
    pub fn candidates(&self, p: Vec2) -> &[u32] {
        let fx = (p[0] - self.min[0]) / self.cell;
        let fy = (p[1] - self.min[1]) / self.cell;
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
fn entries_bound(geoms: &[BoxGeom], min: Vec2, size: Vec2, cell: f64, reach: f64) -> f64 {
    let n = [
        (size[0] / cell).ceil().max(1.0),
        (size[1] / cell).ceil().max(1.0),
    ];
    // Wider than `box_near_rect`'s own slack, so that the count never falls short.
    let grow = reach * (1.0 + 1e-9) + 1e-9;
    geoms
        .iter()
        .map(|g| {
            let ext = [g.extent_along([1.0, 0.0]), g.extent_along([0.0, 1.0])];
            (0..2)
                .map(|k| {
                    let lo = ((g.centre[k] - ext[k] - grow - min[k]) / cell).floor();
                    let hi = ((g.centre[k] + ext[k] + grow - min[k]) / cell).floor();
                    let span = hi.min(n[k] - 1.0) - lo.max(0.0) + 1.0;
                    if span.is_nan() { n[k] } else { span.max(0.0) }
                })
                .product::<f64>()
        })
        .sum()
}

/// Conservative: whether the box's footprint comes within `reach` of the rectangle.
fn box_near_rect(g: &BoxGeom, lo: Vec2, hi: Vec2, reach: f64) -> bool {
    let ex = g.extent_along([1.0, 0.0]);
    let ey = g.extent_along([0.0, 1.0]);
    let dx = (lo[0] - (g.centre[0] + ex))
        .max((g.centre[0] - ex) - hi[0])
        .max(0.0);
    let dy = (lo[1] - (g.centre[1] + ey))
        .max((g.centre[1] - ey) - hi[1])
        .max(0.0);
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

    /// Centre of the gripper disc of a robot at `centre` heading along the unit vector `cs`.
    #[inline]
    pub fn gripper_centre(&self, centre: Vec2, cs: Vec2) -> Vec2 {
        [
            centre[0] + self.radius * cs[0],
            centre[1] + self.radius * cs[1],
        ]
    }

    /// The fraction of the segment `a -> b` at which it enters the robot (body or gripper),
    /// if in `[0, 1]`.
    #[inline]
    pub fn segment_entry(&self, a: Vec2, b: Vec2, centre: Vec2, gripper: Vec2) -> Option<f64> {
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
        origin: Vec2,
        dir: Vec2,
        len: f64,
        centre: Vec2,
        gripper: Vec2,
    ) -> Option<f64> {
        let b = [origin[0] + len * dir[0], origin[1] + len * dir[1]];
        self.segment_entry(origin, b, centre, gripper)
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
    origin: Vec2,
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
    pub fn new(min: Vec2, max: Vec2, cell: f64) -> RobotGrid {
        let w = (max[0] - min[0]).max(0.0);
        let h = (max[1] - min[1]).max(0.0);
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

    fn coords(&self, p: Vec2) -> (usize, usize) {
        // `as` saturates (NaN becomes 0), and clamping keeps far-off points in edge cells,
        // which is still correct: clamping never moves two points further apart in cells.
        let ix =
            (((p[0] - self.origin[0]) / self.cell).floor() as i64).clamp(0, self.nx as i64 - 1);
        let iy =
            (((p[1] - self.origin[1]) / self.cell).floor() as i64).clamp(0, self.ny as i64 - 1);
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

    pub fn insert(&mut self, i: usize, p: Vec2) {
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
    pub fn relocate(&mut self, i: usize, p: Vec2) {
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
    pub fn for_each_within(&self, p: Vec2, radius: f64, mut visit: impl FnMut(usize)) {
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
    pub fn all_near(&self, p: Vec2, mut visit: impl FnMut(usize) -> bool) -> bool {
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

#[inline]
pub fn yaw_cs(yaw: f64) -> Vec2 {
    let (s, c) = yaw.sin_cos();
    [c, s]
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn disc_entry_and_start_inside() {
        let d = ray_disc([0.0, 0.0], [1.0, 0.0], 10.0, [5.0, 0.0], 1.0);
        assert_eq!(d, Some(4.0));
        // Starting inside: no hit, as in Chipmunk.
        assert_eq!(
            ray_disc([5.0, 0.0], [1.0, 0.0], 10.0, [5.0, 0.0], 1.0),
            None
        );
        // Behind, beyond, and exactly at the end: no hit.
        assert_eq!(
            ray_disc([0.0, 0.0], [-1.0, 0.0], 10.0, [5.0, 0.0], 1.0),
            None
        );
        assert_eq!(ray_disc([0.0, 0.0], [1.0, 0.0], 3.0, [5.0, 0.0], 1.0), None);
        assert_eq!(ray_disc([0.0, 0.0], [1.0, 0.0], 4.0, [5.0, 0.0], 1.0), None);
        // On the circle heading in: hit at 0; heading out: none.
        assert_eq!(
            ray_disc([4.0, 0.0], [1.0, 0.0], 1.0, [5.0, 0.0], 1.0),
            Some(0.0)
        );
        assert_eq!(
            ray_disc([4.0, 0.0], [-1.0, 0.0], 1.0, [5.0, 0.0], 1.0),
            None
        );
    }

    #[test]
    fn box_entry_faces_corners_and_inside() {
        let g = BoxGeom::new([0.0, 0.0], [1.0, 0.5], 0.0, 1.0);
        assert_eq!(g.ray_entry([-3.0, 0.0], [1.0, 0.0], 10.0), Some(2.0));
        assert_eq!(g.ray_entry([0.0, 2.0], [0.0, -1.0], 10.0), Some(1.5));
        assert_eq!(g.ray_entry([0.0, 0.0], [1.0, 0.0], 10.0), None);
        assert_eq!(g.ray_entry([-3.0, 0.6], [1.0, 0.0], 10.0), None);
        // A ray running exactly along an edge is rejected by the strict bounding-box test, as
        // ARGoS rejects fb1's long-range ray along the wall's end in golden `rab_pair_1.00`.
        assert_eq!(g.ray_entry([-3.0, 0.5], [1.0, 0.0], 10.0), None);
        // Crossing the face's end point obliquely is a hit (face bounds included).
        let s = g.ray_entry([-1.6, 1.3], [0.6, -0.8], 10.0).unwrap();
        assert!((s - 1.0).abs() < 1e-12);
        // Rotated by 90 degrees the long side is along y.
        let r = BoxGeom::new([0.0, 0.0], [1.0, 0.5], std::f64::consts::FRAC_PI_2, 1.0);
        let s = r.ray_entry([-3.0, 0.0], [1.0, 0.0], 10.0).unwrap();
        assert!((s - 2.5).abs() < 1e-12);
        assert!((r.distance_to([0.0, 3.0]) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn box_index_lists_are_complete() {
        let geoms = vec![
            BoxGeom::new([0.0, 0.0], [0.1, 0.1], 0.3, 1.0),
            BoxGeom::new([3.0, 3.0], [0.5, 0.1], 0.0, 1.0),
        ];
        let idx = BoxIndex::new(geoms, [-4.0, -4.0], [4.0, 4.0], 1.0);
        for &(x, y) in &[
            (0.0, 0.0),
            (1.05, 0.0),
            (2.5, 2.5),
            (-3.9, 3.9),
            (10.0, 0.0),
        ] {
            let c = idx.candidates([x, y]);
            for (b, g) in idx.geoms.iter().enumerate() {
                if g.distance_to([x, y]) <= 1.0 {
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
            .map(|i| BoxGeom::new([i as f64 * 0.1, 0.0], [1000.0, 1000.0], 0.0, 1.0))
            .collect();
        let idx = BoxIndex::new(geoms, [-1000.0, -1000.0], [1000.0, 1000.0], 10.0);
        assert!(idx.items.len() <= MAX_BOX_ENTRIES, "{}", idx.items.len());
        assert!(idx.nx * idx.ny <= MAX_BOX_CELLS);
        assert_eq!(idx.candidates([5.0, 5.0]).len(), 1024);
    }

    #[test]
    fn robot_grid_finds_every_neighbour() {
        let mut points = Vec::new();
        for i in 0..20 {
            for j in 0..15 {
                let x = -4.5 + i as f64 * 0.47 + (j as f64 * 0.13).sin() * 0.1;
                let y = -4.0 + j as f64 * 0.61;
                points.push([x, y]);
            }
        }
        let mut grid = RobotGrid::new([-4.0, -5.0], [4.0, 5.0], 1.2);
        grid.clear(points.len());
        for (i, &p) in points.iter().enumerate() {
            if i != 7 {
                grid.insert(i, p);
            }
        }
        // Moved across cells, and back.
        grid.relocate(11, [3.9, 4.9]);
        grid.relocate(11, points[11]);
        for (i, &p) in points.iter().enumerate() {
            let mut found = Vec::new();
            grid.for_each_within(p, 1.2, |j| found.push(j));
            for (j, q) in points.iter().enumerate() {
                let d = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
                if d < 1.2 && j != 7 {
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
            let g = RobotGrid::new([lo, lo], [hi, hi], 0.1);
            let (nx, ny) = g.shape();
            assert!(
                (nx * ny) as f64 <= MAX_GRID_CELLS,
                "{lo}..{hi}: {nx} x {ny} cells"
            );
            let mut g = g;
            g.clear(2);
            g.insert(0, [0.0, 0.0]);
            g.relocate(0, [hi, lo]);
            assert!(g.all_near([1.0, 1.0], |_| true));
        }
    }

    #[test]
    fn signed_distance_to_a_rotated_box() {
        let yaw = 60f64.to_radians();
        let g = BoxGeom::new([0.0, 3.0], [0.75, 0.75], yaw, 1.0);
        assert!((g.signed_distance([0.0, 3.0]) + 0.75).abs() < 1e-15);
        // Along the box's own x axis.
        let p = [yaw.cos() * 1.0, 3.0 + yaw.sin() * 1.0];
        assert!((g.signed_distance(p) - 0.25).abs() < 1e-12);
        // Beyond a corner.
        let corner = [0.75 + 0.3, 0.75 + 0.4];
        let p = [
            corner[0] * yaw.cos() - corner[1] * yaw.sin(),
            3.0 + corner[0] * yaw.sin() + corner[1] * yaw.cos(),
        ];
        assert!((g.signed_distance(p) - 0.5).abs() < 1e-12);
        assert_eq!(g.distance_to([0.1, 3.0]), 0.0);
    }

    proptest! {
        /// The analytic casts agree with parry2d's (f32) to its precision, for rays starting
        /// outside the shape, where both libraries answer the same question.
        #[test]
        fn casts_agree_with_parry(
            ox in -3.0f64..3.0, oy in -3.0f64..3.0, ang in 0.0f64..std::f64::consts::TAU,
            cx in -1.0f64..1.0, cy in -1.0f64..1.0, hx in 0.05f64..1.0, hy in 0.05f64..1.0,
            yaw in 0.0f64..std::f64::consts::TAU, r in 0.05f64..1.0,
        ) {
            use parry2d::math::{Isometry, Point, Vector};
            use parry2d::query::{Ray, RayCast};
            use parry2d::shape::{Ball, Cuboid};
            let dir = [ang.cos(), ang.sin()];
            let len = 5.0;
            let ray = Ray::new(Point::new(ox as f32, oy as f32), Vector::new(dir[0] as f32, dir[1] as f32));
            let g = BoxGeom::new([cx, cy], [hx, hy], yaw, 1.0);
            if g.distance_to([ox, oy]) > 1e-3 {
                let iso = Isometry::new(Vector::new(cx as f32, cy as f32), yaw as f32);
                let theirs = Cuboid::new(Vector::new(hx as f32, hy as f32)).cast_ray(&iso, &ray, len as f32, true);
                let ours = g.ray_entry([ox, oy], dir, len);
                match (ours, theirs) {
                    (Some(a), Some(b)) => prop_assert!((a - b as f64).abs() < 1e-4, "{a} vs {b}"),
                    (None, None) => {}
                    // Grazing a corner or the ray's end: the f32 answer may differ.
                    (a, b) => {
                        let s = a.unwrap_or_else(|| b.unwrap() as f64);
                        let p = [ox + s * dir[0], oy + s * dir[1]];
                        let q = g.to_local(sub(p, g.centre));
                        let corner = (q[0].abs() - hx).abs() < 1e-3 && (q[1].abs() - hy).abs() < 1e-3;
                        prop_assert!(corner || (s - len).abs() < 1e-3, "{a:?} vs {b:?}");
                    }
                }
            }
            let dc = ((ox - cx).powi(2) + (oy - cy).powi(2)).sqrt();
            if dc > r + 1e-3 {
                let iso = Isometry::translation(cx as f32, cy as f32);
                let theirs = Ball::new(r as f32).cast_ray(&iso, &ray, len as f32, true);
                let ours = ray_disc([ox, oy], dir, len, [cx, cy], r);
                match (ours, theirs) {
                    (Some(a), Some(b)) => prop_assert!((a - b as f64).abs() < 1e-4, "{a} vs {b}"),
                    (None, None) => {}
                    (a, b) => {
                        let s = a.unwrap_or_else(|| b.unwrap() as f64);
                        let p = [ox + s * dir[0], oy + s * dir[1]];
                        let w = sub([cx, cy], [ox, oy]);
                        let tangent = (cross(dir, w).abs() - r).abs() < 1e-3;
                        prop_assert!(tangent || (s - len).abs() < 1e-3, "{a:?} vs {b:?} at {p:?}");
                    }
                }
            }
        }
    }
}
