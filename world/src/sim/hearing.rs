//! Who hears whom over range and bearing: the one line-of-sight test, as ARGoS's RAB medium
//! decides it, shared by the sensors (which decide every pair once per tick) and the
//! experiment, which reads the tick's relation (`crate::experiment::Tick::hearing`).
//!
//! A message travels as far as its sender's range, and only between robots whose messages
//! are of one data size (ARGoS's foot-bot attributes `rab_range` and `rab_data_size`, which
//! may differ from robot to robot): two robots hear each other when each one's message
//! reaches the other.
//!
//! ARGoS casts one ray per pair, from the robot of lower index to the other's emitter, and
//! ignores the sender's own body; the pair hears each other when the first thing the ray
//! enters is the receiver (body or gripper), or nothing at all. So a box or a third robot
//! blocks when the ray enters it strictly before the receiver, and a ray that never enters
//! the receiver (it starts inside it) is blocked by anything it enters.

use crate::sim::body::Body;
use crate::sim::geometry::{
    BoxGeom, BoxIndex, CULL_MARGIN, CylinderGeom, Point, RobotShape, heading,
};

/// Whether the segment `a -> b` at height `z` reaches its end unblocked: `target` is the
/// receiver's body centre and gripper centre (`None` when `b` is a point, which anything the
/// segment enters blocks). `statics` (the boxes and the cylinders) and `robots` (third
/// robots' centres and grippers) are the
/// candidates the caller could not rule out; any superset of those the segment enters gives
/// the same answer. Where the segment enters the receiver is computed only once something
/// else is entered: most pairs have nothing near their segment. Inlined, so that the
/// caller's culling of the candidates runs in the same loop as the casts.
#[inline]
pub fn line_of_sight<'b>(
    a: &Point,
    b: &Point,
    target: Option<(Point, Point)>,
    shape: &RobotShape,
    z: f64,
    statics: (
        impl IntoIterator<Item = &'b BoxGeom>,
        impl IntoIterator<Item = &'b CylinderGeom>,
    ),
    robots: impl IntoIterator<Item = (Point, Point)>,
) -> bool {
    let mut t_to: Option<Option<f64>> = None;
    let mut blocked_at = |t: f64| {
        let entry = *t_to.get_or_insert_with(|| {
            target.and_then(|(centre, gripper)| shape.segment_entry(a, b, &centre, &gripper))
        });
        !matches!(entry, Some(t_target) if t >= t_target)
    };
    let (boxes, cylinders) = statics;
    for g in boxes {
        if !g.blocks_at(z) {
            continue;
        }
        if let Some(t) = g.segment_entry(a, b)
            && blocked_at(t)
        {
            return false;
        }
    }
    for g in cylinders {
        if !g.blocks_at(z) {
            continue;
        }
        if let Some(t) = g.segment_entry(a, b)
            && blocked_at(t)
        {
            return false;
        }
    }
    if !(0.0..=shape.height).contains(&z) {
        return true;
    }
    for (centre, gripper) in robots {
        if let Some(t) = shape.segment_entry(a, b, &centre, &gripper)
            && blocked_at(t)
        {
            return false;
        }
    }
    true
}

/// A robot's emitter: how far its messages travel (metres, strictly closer) and how many
/// bytes they carry. Robots of different data sizes do not hear each other at all.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Emitter {
    pub range: f64,
    pub data_size: usize,
}

impl Emitter {
    /// Whether `self`'s message reaches `other` `dist` away, and `other`'s reaches `self`.
    pub fn exchange(&self, other: &Emitter, dist: f64) -> (bool, bool) {
        if self.data_size != other.data_size {
            return (false, false);
        }
        (dist < self.range, dist < other.range)
    }
}

/// The can-hear relation of one tick.
pub trait Hears {
    /// Whether robots `a` and `b` (indices) hear each other: both alive, centres closer than
    /// either's range, of one data size, and in sight.
    fn hears(&self, a: usize, b: usize) -> bool;

    /// Whether robot `a` is within hearing distance of the point `p`: in range, and the
    /// segment from its emitter to `p` clear of boxes reaching the emitters' height and of
    /// every other solid robot.
    fn reaches(&self, a: usize, p: &Point) -> bool;

    /// No two robots whose centres are this far apart or farther hear each other, so that a
    /// question over every pair need only ask the pairs a grid of this cell puts side by side.
    /// Infinite when nothing bounds it.
    fn range(&self) -> f64 {
        f64::INFINITY
    }
}

/// Hearing computed on demand from the bodies alone, for a question outside a tick (a
/// picture's links) and for tests: the same [`line_of_sight`], with every solid
/// robot near the segment as a candidate.
pub struct Hearing {
    /// The farthest any robot's message travels.
    range: f64,
    height: f64,
    shape: RobotShape,
    index: BoxIndex,
    cylinders: Vec<CylinderGeom>,
    /// Per robot (by index), its emitter, when robots differ; empty when every one's is
    /// `range` and one data size.
    own: Vec<Emitter>,
}

impl Hearing {
    /// Messages reach `range` (m) at emitters `height` (m) up; `index` must list every box
    /// within `range` of any point (`crate::devices::range_and_bearing::hearing` makes one).
    pub fn new(range: f64, height: f64, shape: RobotShape, index: BoxIndex) -> Hearing {
        Hearing {
            range,
            height,
            shape,
            index,
            cylinders: Vec::new(),
            own: Vec::new(),
        }
    }

    /// The same, with each robot's own emitter (by index; a robot beyond the list has none
    /// and hears no one): the range must be the farthest of theirs.
    pub fn with_emitters(mut self, own: Vec<Emitter>) -> Hearing {
        self.own = own;
        self
    }

    /// The same, with the arena's cylinders as obstacles too.
    pub fn with_cylinders(mut self, cylinders: Vec<CylinderGeom>) -> Hearing {
        self.cylinders = cylinders;
        self
    }

    /// The bodies as they stand, prepared for many questions: each robot's gripper centre is
    /// computed once instead of once per pair asked.
    pub fn view<'a>(&'a self, bodies: &'a [Body]) -> HearingView<'a> {
        let centres: Vec<Point> = bodies.iter().map(|b| b.pose.centre()).collect();
        let grippers = bodies
            .iter()
            .zip(&centres)
            .map(|(b, c)| self.shape.gripper_centre(c, &heading(b.pose.yaw)))
            .collect();
        HearingView {
            hearing: self,
            bodies,
            centres,
            grippers,
        }
    }
}

/// [`Hearing`] over one set of poses.
pub struct HearingView<'a> {
    hearing: &'a Hearing,
    bodies: &'a [Body],
    centres: Vec<Point>,
    grippers: Vec<Point>,
}

impl HearingView<'_> {
    /// Whether `b` is closer to `a` than `range` (NaN, a body with a non-finite pose, never
    /// is).
    fn within(a: &Point, b: &Point, range: f64) -> bool {
        let rel = b - a;
        rel.dot(&rel).sqrt() < range
    }

    /// How far robot `i`'s messages travel.
    fn range_of(&self, i: usize) -> f64 {
        let h = self.hearing;
        if h.own.is_empty() {
            h.range
        } else {
            h.own.get(i).map_or(0.0, |e| e.range)
        }
    }

    /// Whether robots `lo` and `hi` exchange messages both ways, sight apart.
    fn in_range(&self, lo: usize, hi: usize) -> bool {
        let (a, b) = (&self.centres[lo], &self.centres[hi]);
        let h = self.hearing;
        if h.own.is_empty() {
            return Self::within(a, b, h.range);
        }
        let (Some(x), Some(y)) = (h.own.get(lo), h.own.get(hi)) else {
            return false;
        };
        x.data_size == y.data_size && Self::within(a, b, x.range.min(y.range))
    }

    /// `a -> b` from robot `from`, `to` the receiving robot if any.
    fn clear(&self, from: usize, to: Option<usize>, b: &Point) -> bool {
        let h = self.hearing;
        let a = &self.centres[from];
        let reach = h.shape.extent() + CULL_MARGIN;
        let boxes = h
            .index
            .candidates(a)
            .iter()
            .map(|&k| &h.index.geoms[k as usize]);
        let robots = self
            .bodies
            .iter()
            .enumerate()
            .filter(|&(k, body)| {
                // A disc the segment enters is within its radius of the segment.
                k != from
                    && Some(k) != to
                    && body.is_solid()
                    && segment_point_distance(a, b, &self.centres[k]) <= reach
            })
            .map(|(k, _)| (self.centres[k], self.grippers[k]));
        let target = to.map(|t| (self.centres[t], self.grippers[t]));
        line_of_sight(
            a,
            b,
            target,
            &h.shape,
            h.height,
            (boxes, &h.cylinders),
            robots,
        )
    }
}

impl Hears for HearingView<'_> {
    fn range(&self) -> f64 {
        self.hearing.range
    }

    fn hears(&self, a: usize, b: usize) -> bool {
        let (lo, hi) = (a.min(b), a.max(b));
        if lo == hi || hi >= self.bodies.len() {
            return false;
        }
        if !(self.bodies[lo].is_alive() && self.bodies[hi].is_alive()) {
            return false;
        }
        let cb = &self.centres[hi];
        self.in_range(lo, hi) && self.clear(lo, Some(hi), cb)
    }

    fn reaches(&self, a: usize, p: &Point) -> bool {
        let Some(ca) = self.centres.get(a) else {
            return false;
        };
        Self::within(ca, p, self.range_of(a)) && self.clear(a, None, p)
    }
}

/// Distance from `p` to the segment from `a` to `b`.
pub(crate) fn segment_point_distance(a: &Point, b: &Point, p: &Point) -> f64 {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::body::{Liveness, Pose};
    use crate::sim::geometry::{Heading, Vector};

    fn body(i: u32, x: f64, y: f64) -> Body {
        Body {
            id: i,
            pose: Pose { x, y, yaw: 0.0 },
            liveness: Liveness::Alive,
            failed_at: None,
        }
    }

    #[test]
    fn third_robots_and_tall_boxes_block_low_boxes_do_not() {
        let shape = RobotShape {
            radius: 0.085,
            gripper_radius: 0.01,
            height: 0.147,
        };
        let bodies = [
            body(1, -0.5, 0.0),
            body(2, 0.0, 0.0),
            body(3, 0.5, 0.0),
            body(4, 0.0, 1.0),
        ];
        let c = |i: usize| bodies[i].pose.centre();
        let g = |i: usize| shape.gripper_centre(&c(i), &Heading::identity());
        let sight = |from: usize, to: usize, boxes: &[BoxGeom]| {
            let robots = (0..bodies.len())
                .filter(|&k| k != from && k != to)
                .map(|k| (c(k), g(k)));
            line_of_sight(
                &c(from),
                &c(to),
                Some((c(to), g(to))),
                &shape,
                0.1,
                (boxes, []),
                robots,
            )
        };
        assert!(!sight(0, 2, &[]));
        assert!(sight(0, 1, &[]));
        assert!(sight(0, 3, &[]));
        let tall = [BoxGeom::new(
            Point::new(-0.25, 0.5),
            Vector::new(0.05, 0.05),
            0.0,
            0.5,
        )];
        assert!(!sight(0, 3, &tall));
        let low = [BoxGeom::new(
            Point::new(-0.25, 0.5),
            Vector::new(0.05, 0.05),
            0.0,
            0.05,
        )];
        assert!(sight(0, 3, &low));
        // Starting inside the receiver: anything entered blocks, as in ARGoS.
        let inside = |boxes: &[BoxGeom]| {
            let a = Point::new(0.01, 0.0);
            line_of_sight(&a, &c(1), Some((c(1), g(1))), &shape, 0.1, (boxes, []), [])
        };
        assert!(inside(&[]));
        assert!(!inside(&[BoxGeom::new(
            Point::new(0.005, 0.0),
            Vector::new(0.001, 0.05),
            0.0,
            1.0
        )]));
    }
}
