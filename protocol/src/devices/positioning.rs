//! ARGoS's positioning sensor (`positioning`, `default` implementation): the robot's position
//! and orientation in the arena's frame, as ARGoS's embodied entity holds them. Its scenario
//! table is `[positioning]` (no keys), its Lua table `robot.positioning` with `position`
//! (`x`, `y`, `z`, metres) and `orientation` (`w`, `x`, `y`, `z`, with `toeulerangles()` and
//! `toangleaxis()`), its ARGoS XML sensor `<positioning implementation="default"/>`.

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};
use zerocopy::FromBytes;

use super::Names;

pub const NAMES: Names = Names {
    scenario_key: Some("positioning"),
    lua: "positioning",
    argos_sensor: Some("positioning"),
    argos_actuator: None,
};

/// A rotation as ARGoS's `CQuaternion` holds it (`w` first). Its conversions are ARGoS's own
/// (`core/utility/math/quaternion.h`), operation for operation, rather than a linear-algebra
/// crate's: the golden readings show which of the two signs of a rotation ARGoS gives and
/// the last bits of its angles, and a script's `toeulerangles()` must give the same.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, FromBytes, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::positioning::Quaternion"))]
pub struct Quaternion {
    pub w: f64,
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Quaternion {
    /// No rotation: what ARGoS's sensor holds before its first reading.
    pub const IDENTITY: Quaternion = Quaternion {
        w: 1.0,
        x: 0.0,
        y: 0.0,
        z: 0.0,
    };

    /// `FromAngleAxis(angle, Z)`: a rotation by `angle` (rad) about the vertical axis.
    pub fn about_z(angle: f64) -> Quaternion {
        Quaternion::from_angle_axis(angle, [0.0, 0.0, 1.0])
    }

    /// `FromAngleAxis(angle, axis)`, the axis taken as it is: one not of unit length gives a
    /// quaternion not of unit norm, as ARGoS's does (its positioning sensor's noise).
    pub fn from_angle_axis(angle: f64, axis: [f64; 3]) -> Quaternion {
        let (sin, cos) = (angle * 0.5).sin_cos();
        Quaternion {
            w: cos,
            x: axis[0] * sin,
            y: axis[1] * sin,
            z: axis[2] * sin,
        }
    }

    /// `ToEulerAngles`: the ZYX angles `[z, y, x]` (rad), gimbal lock included as ARGoS
    /// detects it (`|x z + w y| > 0.49999f`).
    pub fn euler_zyx(&self) -> [f64; 3] {
        let [w, x, y, z] = [self.w, self.x, self.y, self.z];
        let test = x * z + w * y;
        // The float literal 0.49999f as ARGoS's double build widens it.
        let lock = f64::from(0.49999f32);
        if test > lock || test < -lock {
            let half_pi = std::f64::consts::FRAC_PI_2;
            let yz = (2.0 * (x * y + w * z)).atan2(1.0 - 2.0 * (x * x + z * z));
            return [yz, if test > lock { half_pi } else { -half_pi }, 0.0];
        }
        let sq = [w * w, x * x, y * y, z * z];
        let ax = (2.0 * (w * x - y * z)).atan2(sq[0] - sq[1] - sq[2] + sq[3]);
        let ay = (2.0 * (x * z + w * y)).asin();
        let az = (2.0 * (w * z - x * y)).atan2(sq[0] + sq[1] - sq[2] - sq[3]);
        [az, ay, ax]
    }

    /// `CVector3::Rotate`: `v` turned by this rotation, `q (0, v) q⁻¹` with each product
    /// ARGoS's `operator*=`, so that a point of a robot lands where ARGoS puts it to the last
    /// bit (the generic light sensor's rays start there).
    pub fn rotate(&self, v: [f64; 3]) -> [f64; 3] {
        let point = Quaternion {
            w: 0.0,
            x: v[0],
            y: v[1],
            z: v[2],
        };
        let inverse = Quaternion {
            w: self.w,
            x: -self.x,
            y: -self.y,
            z: -self.z,
        };
        let r = self.times(&point).times(&inverse);
        [r.x, r.y, r.z]
    }

    /// `operator*=`: the product, term by term in ARGoS's order.
    fn times(&self, o: &Quaternion) -> Quaternion {
        let (a, b) = ([self.w, self.x, self.y, self.z], [o.w, o.x, o.y, o.z]);
        Quaternion {
            w: a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
            x: a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
            y: a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
            z: a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
        }
    }

    /// `ToAngleAxis`: the angle (rad, in [0, 2 pi]) and the unit axis; no rotation gives 0
    /// about +z, as ARGoS chose for robots' orientations.
    pub fn angle_axis(&self) -> (f64, [f64; 3]) {
        let sq = self.x * self.x + self.y * self.y + self.z * self.z;
        if sq > 0.0 {
            let inv = 1.0 / sq.sqrt();
            (
                2.0 * self.w.acos(),
                [self.x * inv, self.y * inv, self.z * inv],
            )
        } else {
            (0.0, [0.0, 0.0, 1.0])
        }
    }
}

/// Where the robot is: its origin (the centre of its base, on the floor, so `z` is 0) in
/// metres, and its orientation.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, FromBytes, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::positioning::Reading"))]
pub struct Reading {
    /// x, y, z, metres.
    pub position: [f64; 3],
    pub orientation: Quaternion,
}

impl Reading {
    /// The heading, rad counter-clockwise from the arena's x axis, in [-pi, pi]: what a
    /// controller of a robot on the floor wants of the orientation.
    pub fn yaw(&self) -> f64 {
        self.orientation.euler_zyx()[0]
    }
}

impl super::Reading for Reading {
    /// ARGoS's reading before its first update: the origin, no rotation.
    const EMPTY: Self = Reading {
        position: [0.0; 3],
        orientation: Quaternion::IDENTITY,
    };
}

pub type Setting = ();

pub type Config = ();

#[cfg(test)]
mod tests {
    use super::*;

    /// A quarter turn takes x to y; half a turn about z, as ARGoS holds it (w 6.1e-17), takes
    /// x to -x with the rounding ARGoS's products leave.
    #[test]
    fn rotating_a_point_is_argos_s_product() {
        let q = Quaternion::about_z(std::f64::consts::FRAC_PI_2);
        let p = q.rotate([1.0, 0.0, 0.5]);
        assert!((p[0]).abs() < 1e-15 && (p[1] - 1.0).abs() < 1e-15, "{p:?}");
        assert_eq!(p[2], 0.5);
        let half = Quaternion::about_z(std::f64::consts::PI);
        let p = half.rotate([0.25, 0.0, 0.0]);
        assert_eq!(p[0], -0.25);
        assert!(p[1].abs() < 1e-16 && p[1] != 0.0, "{p:?}");
        assert_eq!(Quaternion::IDENTITY.rotate([1.0, 2.0, 3.0]), [1.0, 2.0, 3.0]);
    }

    /// ARGoS's readings of `positioning.json` (`positioning_yaws`, ticks 1 and 2).
    #[test]
    fn quaternions_and_euler_angles_are_argos_s() {
        let q = Quaternion::about_z(45f64.to_radians());
        assert_eq!([q.w, q.z], [0.9238795325112867, 0.3826834323650898]);
        assert_eq!(q.euler_zyx(), [0.7853981633974484, 0.0, 0.0]);
        let half = Quaternion::about_z(std::f64::consts::PI);
        assert_eq!([half.w, half.z], [6.123233995736766e-17, 1.0]);
        assert_eq!(half.euler_zyx()[0], std::f64::consts::PI);
        let back = Quaternion::about_z(-std::f64::consts::PI);
        assert_eq!(back.z, -1.0);
        assert_eq!(back.euler_zyx()[0], -std::f64::consts::PI);
    }

    #[test]
    fn angle_axis_of_no_rotation_is_about_z() {
        assert_eq!(Quaternion::IDENTITY.angle_axis(), (0.0, [0.0, 0.0, 1.0]));
        let (a, axis) = Quaternion::about_z(-1.0).angle_axis();
        assert!((a - 1.0).abs() < 1e-15, "{a}");
        assert_eq!(axis, [0.0, 0.0, -1.0]);
    }

    #[test]
    fn yaw_is_the_euler_z_angle() {
        let r = Reading {
            position: [1.0, 2.0, 0.0],
            orientation: Quaternion::about_z(-2.0),
        };
        assert!((r.yaw() + 2.0).abs() < 1e-15);
        assert_eq!(<Reading as crate::devices::Reading>::EMPTY.yaw(), 0.0);
    }
}
