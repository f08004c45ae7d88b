//! The receiver-frame geometry of a received message.
//!
//! ARGoS rotates the receiver-to-sender vector by the inverse of the receiver's orientation
//! quaternion and takes atan2 of the result. That product decides on which side of +-pi a
//! sender straight behind the receiver lands (through the signs of zero terms), so it is
//! reproduced operation for operation rather than replaced by a 2D rotation.

use crate::sim::geometry::Vector;

/// w, x, y, z.
pub type Quat = [f64; 4];

/// `CQuaternion::FromAngleAxis(yaw, Z)`, as dynamics2d sets every body's orientation after a
/// physics step. The zero x and y parts keep the sign of `sin(yaw / 2)`, as ARGoS's do.
#[inline]
pub fn yaw_quat(yaw: f64) -> Quat {
    let (s, c) = (yaw * 0.5).sin_cos();
    [c, 0.0 * s, 0.0 * s, 1.0 * s]
}

/// `CQuaternion::operator*=`.
#[inline]
fn mul(a: Quat, b: Quat) -> Quat {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// `CVector3::Rotate(q.Inverse())`.
#[inline]
fn rotate_by_inverse(v: [f64; 3], q: Quat) -> [f64; 3] {
    let inv = [q[0], -q[1], -q[2], -q[3]];
    let r = mul(mul(inv, [0.0, v[0], v[1], v[2]]), q);
    [r[1], r[2], r[3]]
}

/// Range (cm) and horizontal bearing (rad, in [-pi, pi]) of a sender seen from a receiver
/// with orientation `q`; `d` is sender minus receiver, both emitters at the same height.
#[inline]
pub fn range_bearing(q: Quat, d: &Vector) -> (f64, f64) {
    range_bearing_3d(q, [d.x, d.y, 0.0])
}

/// As [`range_bearing`], for a vector to the sender with a height of its own (the range
/// noise's offset has one).
#[inline]
pub fn range_bearing_3d(q: Quat, d: [f64; 3]) -> (f64, f64) {
    let v = rotate_by_inverse(d, q);
    let range = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() * 100.0;
    // SignedNormalize, as ARGoS does; atan2 is already within [-pi, pi], both ends included.
    let bearing = protocol::angle::signed_normalize(v[1].atan2(v[0]));
    (range, bearing)
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use super::*;

    #[test]
    fn bearings_match_golden_bits() {
        // rab_bearing: receiver heading 90 deg, sender 1 m to its east: to its right.
        let (r, b) = range_bearing(yaw_quat(90f64.to_radians()), &Vector::new(1.0, 0.0));
        assert_eq!(r, 100.0);
        assert_eq!(b, -1.5707963267948963);
        // rab_pair_1.00: receiver heading 90 deg, sender 1 m to its west: to its left.
        let (_, b) = range_bearing(yaw_quat(90f64.to_radians()), &Vector::new(-1.0, 0.0));
        assert_eq!(b, 1.5707963267948968);
        // Straight behind a receiver heading 0: +pi, not -pi.
        let (_, b) = range_bearing(yaw_quat(0.0), &Vector::new(-0.5, 0.0));
        assert_eq!(b, PI);
        let (r, b) = range_bearing(yaw_quat(0.0), &Vector::new(-0.3, -0.5));
        assert_eq!(r, 58.309518948453);
        assert_eq!(b, -2.1112158270654806);
    }

    #[test]
    fn bearing_sign_is_counter_clockwise() {
        let (_, left) = range_bearing(yaw_quat(0.0), &Vector::new(0.0, 1.0));
        let (_, right) = range_bearing(yaw_quat(0.0), &Vector::new(0.0, -1.0));
        assert!((left - PI / 2.0).abs() < 1e-15);
        assert!((right + PI / 2.0).abs() < 1e-15);
        let (_, ahead) = range_bearing(yaw_quat(1.0), &Vector::new(1f64.cos(), 1f64.sin()));
        assert!(ahead.abs() < 1e-15);
    }
}
