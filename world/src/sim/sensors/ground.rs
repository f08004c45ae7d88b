//! The foot-bot's four motor ground sensors: the floor's grey level under fixed points of the
//! robot frame.

use crate::sim::arena::Arena;
use crate::sim::geometry::{Heading, Point, Vector};

/// Fills `out[k]` with the grey level under offset `k` of a robot at `centre` heading `h`.
#[inline]
pub fn sense(
    arena: &Arena,
    centre: &Point,
    h: &Heading,
    offsets: &[Vector; 4],
    out: &mut [f64; 4],
) {
    for (o, v) in offsets.iter().zip(out.iter_mut()) {
        let p = centre + h * o;
        *v = arena.grey_at(p.x, p.y);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::geometry::heading;
    use crate::sim::scenario::Scenario;

    const NEST: f64 = 0.898039275524663;

    fn read(x: f64, y: f64, yaw_deg: f64) -> [f64; 4] {
        let s = Scenario::default_landmarks();
        let a = Arena::new(&s);
        let mut out = [9.0; 4];
        sense(
            &a,
            &Point::new(x, y),
            &heading(yaw_deg.to_radians()),
            &s.ground.offsets.map(Vector::from),
            &mut out,
        );
        out
    }

    #[test]
    fn white_nest_and_target() {
        assert_eq!(read(0.0, 0.0, 0.0), [1.0; 4]);
        assert_eq!(read(0.0, -3.0, 37.0), [NEST; 4]);
        assert_eq!(read(-3.5, -4.5, 0.0), [0.0; 4]);
    }

    #[test]
    fn straddling_edges() {
        // On the nest's north edge facing +x: the left sensors (1, 2) are outside.
        assert_eq!(read(0.0, -1.0, 0.0), [1.0, 1.0, NEST, NEST]);
        // Facing +y: the front sensors (1, 4) are outside.
        assert_eq!(read(0.0, -1.0, 90.0), [1.0, NEST, NEST, 1.0]);
        // 0.25 m east of a target's centre facing +x: only the back sensors are on it.
        assert_eq!(read(1.25, 4.5, 0.0), [1.0, 0.0, 0.0, 1.0]);
    }
}
