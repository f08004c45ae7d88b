//! ARGoS's dynamics2d foot-bot, as its engine moves one that touches nothing.
//!
//! In ARGoS (`dynamics2d_engine.cpp`, `dynamics2d_differentialsteering_control.cpp`,
//! `dynamics2d_footbot_model.cpp`, and the bundled Chipmunk's `cpSpaceStep`) the wheels do not
//! move the robot: once per tick they set the velocity of a kinematic control body, the body's
//! speed along its heading at the start of the tick and its turn rate, and two constraints
//! drag the robot's body after it, a pivot joint whose impulse is limited to 15 N times the
//! step and a gear joint limited to 150 N m times the step. A tick is `iterations` steps of
//! Chipmunk of tick / iterations each, and a step first moves every body by the velocity it
//! has, then solves the constraints for the next velocity. So a robot starting from rest
//! stands still for the first step, and a change of speed larger than the joint can give in
//! one step takes several: at 10 cm/s from rest the second step runs at 0.15 N s over the
//! robot's mass (0.0893 m/s) and the other eight at 0.1 m/s, 0.889 of the commanded distance.
//!
//! The robot is two bodies in ARGoS, the base (1.6 kg) and the gripper (a twentieth of it,
//! with the base's moment of inertia), pinned together by a pivot without a force limit and
//! a gear limited as the drive's is: the drive's impulse moves both, so the model here is one
//! body of their summed mass and moment. Chipmunk's solver iterates towards the velocity
//! the limited impulse allows (the accumulated impulse, clamped to its length, converges to
//! the clamped impulse that closes the gap, warm start or not); this computes that velocity
//! directly: the target when the gap needs no more than the limit, else the velocity moved
//! by the limit towards the target. The linear velocity keeps the direction the tick set it
//! in while the heading turns step by step, as ARGoS's does.
//!
//! The numbers are ARGoS's float literals widened to double, as ARGoS widens them.

use crate::sim::body::Pose;
use protocol::devices::positioning::Quaternion;

/// Steps per tick when the ARGoS file says nothing (`CPhysicsEngine`'s `iterations`).
pub const DEFAULT_ITERATIONS: u32 = 10;

/// The base body's mass, kg (`m_fMass(1.6f)`).
pub(crate) const BASE_MASS: f64 = 1.6f32 as f64;

/// The gripper body's mass (`m_fMass / 20.0`), which the base drags along.
pub(crate) const GRIPPER_MASS: f64 = BASE_MASS / 20.0;

/// The base and the gripper body.
const MASS: f64 = BASE_MASS + GRIPPER_MASS;

/// Each body's moment, `cpMomentForCircle(m_fMass, 0, 2 R)`: a disc of twice the foot-bot's
/// radius (`FOOTBOT_RADIUS`, 0.085036758f), of the base's mass, for the gripper too.
pub(crate) const BODY_MOMENT: f64 = {
    let diameter = 2.0 * (0.085036758f32 as f64);
    BASE_MASS * (0.5 * (diameter * diameter))
};

/// Both bodies' moment.
const MOMENT: f64 = 2.0 * BODY_MOMENT;

/// The pivot joint's force limit, N (`FOOTBOT_MAX_FORCE`).
pub(crate) const MAX_FORCE: f64 = 15.0;

/// The gear joint's torque limit, N m (`FOOTBOT_MAX_TORQUE`).
pub(crate) const MAX_TORQUE: f64 = 150.0;

/// The angle ARGoS's engine gives a body placed at `yaw`: `ToEulerAngles`' z angle of the
/// orientation `FromAngleAxis(yaw, Z)`, in (-pi, pi] (a robot placed at 270 degrees gets
/// -90, and one at 10 degrees an angle that may differ from 10 degrees in its last bit).
/// From there Chipmunk adds each step's turn and never wraps it, and every write-back is
/// `FromAngleAxis(angle, Z)`: so a body that turned past pi has an orientation of w < 0.
pub fn engine_angle(yaw: f64) -> f64 {
    Quaternion::about_z(yaw).euler_zyx()[0]
}

/// The velocity a body carries from step to step and from tick to tick: m/s in the world's
/// frame and rad/s counter-clockwise. A robot placed in the arena is at rest.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Velocity {
    pub x: f64,
    pub y: f64,
    pub w: f64,
}

impl Velocity {
    /// The exact bits, as the digest folds them.
    pub fn bytes(&self) -> [u8; 24] {
        let mut out = [0u8; 24];
        for (slot, v) in out.chunks_exact_mut(8).zip([self.x, self.y, self.w]) {
            slot.copy_from_slice(&v.to_le_bytes());
        }
        out
    }

    pub fn is_rest(&self) -> bool {
        self.x == 0.0 && self.y == 0.0 && self.w == 0.0
    }
}

/// The engine's steps: how many per tick and how long each is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Steps {
    count: u32,
    /// Seconds per step: the tick over the count, as ARGoS divides it.
    step: f64,
}

impl Steps {
    /// `iterations` steps in a tick of `dt` seconds (at least one step).
    pub fn new(iterations: u32, dt: f64) -> Steps {
        let count = iterations.max(1);
        Steps {
            count,
            step: dt / f64::from(count),
        }
    }

    pub fn count(&self) -> u32 {
        self.count
    }

    /// Seconds per step.
    pub fn step(&self) -> f64 {
        self.step
    }

    /// One tick from `start` at velocity `v`, the wheels at `left` and `right` m/s on a
    /// wheel base of `wheel_base` m: the pose after each step goes to `path` (which starts
    /// with `start`, so it holds `count() + 1` poses), and `v` becomes the velocity the tick
    /// ends with. Yaw is not wrapped here: the caller wraps the pose it keeps.
    pub fn tick(
        &self,
        start: Pose,
        v: &mut Velocity,
        (left, right): (f64, f64),
        wheel_base: f64,
        path: &mut Vec<Pose>,
    ) {
        let target = target(start.yaw, (left, right), wheel_base);
        let h = self.step;
        path.clear();
        path.push(start);
        let mut p = start;
        for _ in 0..self.count {
            // Chipmunk moves the bodies first, by the velocity the last step left.
            p.x += v.x * h;
            p.y += v.y * h;
            p.yaw += v.w * h;
            path.push(p);
            *v = solve(*v, &target, h);
        }
    }
}

/// The control body's velocity for a tick whose start finds the robot at `yaw`, its wheels
/// at `left` and `right` m/s: the speed along that heading and the turn rate. Both wheels
/// still: ARGoS zeroes the control body, which the joints then stop the robot at, as they
/// would follow any other target.
pub fn target(yaw: f64, (left, right): (f64, f64), wheel_base: f64) -> Velocity {
    if left == 0.0 && right == 0.0 {
        Velocity::default()
    } else {
        let speed = (right + left) * 0.5;
        let (s, c) = yaw.sin_cos();
        Velocity {
            x: speed * c,
            y: speed * s,
            w: (right - left) / wheel_base,
        }
    }
}

/// The velocity after one step's constraints: the target when the joints' limits allow it,
/// else as far towards it as the limited impulses reach.
pub fn solve(v: Velocity, target: &Velocity, h: f64) -> Velocity {
    let (dx, dy) = (target.x - v.x, target.y - v.y);
    let (jx, jy) = (dx * MASS, dy * MASS);
    let limit = MAX_FORCE * h;
    let (x, y) = if jx * jx + jy * jy > limit * limit {
        // Chipmunk's `cpvclamp`: the impulse scaled to the limit's length.
        let scale = limit / jx.hypot(jy);
        (v.x + jx * scale / MASS, v.y + jy * scale / MASS)
    } else {
        (target.x, target.y)
    };
    let dw = target.w - v.w;
    let limit = MAX_TORQUE * h;
    let jw = dw * MOMENT;
    let w = if jw.abs() > limit {
        v.w + limit.copysign(jw) / MOMENT
    } else {
        target.w
    };
    Velocity { x, y, w }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ARGoS's foot-bot between its wheels (`FOOTBOT_INTERWHEEL_DISTANCE`, 0.14f).
    const AXIS: f64 = 0.14f32 as f64;

    fn ticks(steps: &Steps, start: Pose, v: &mut Velocity, wheels: &[(f64, f64)]) -> Vec<Pose> {
        let mut path = Vec::new();
        let mut p = start;
        let mut out = Vec::new();
        for &w in wheels {
            steps.tick(p, v, w, AXIS, &mut path);
            p = *path.last().unwrap();
            out.push(p);
        }
        out
    }

    /// `wheels.json`, `wheels_straight_init`: from rest at 10 cm/s ARGoS covers
    /// 0.008892857129552567 m in tick 1 and 0.010000000000000009 m in each tick after.
    #[test]
    fn from_rest_the_first_tick_covers_0_889_of_the_distance() {
        let steps = Steps::new(DEFAULT_ITERATIONS, 0.1);
        let mut v = Velocity::default();
        let mut path = Vec::new();
        steps.tick(Pose::default(), &mut v, (0.1, 0.1), AXIS, &mut path);
        assert_eq!(path.len(), 11);
        assert_eq!(
            path[1],
            Pose::default(),
            "the first step moves by the rest it had"
        );
        let second = path[2].x - path[1].x;
        assert!((second / 0.01 - 0.15 / MASS).abs() < 1e-15, "{second}");
        let first = path[10].x;
        assert!((first - 0.008892857129552567).abs() < 1e-15, "{first}");
        assert_eq!((path[10].y, path[10].yaw), (0.0, 0.0));
        assert_eq!(
            v,
            Velocity {
                x: 0.1,
                y: 0.0,
                w: 0.0
            }
        );
        let after = ticks(&steps, path[10], &mut v, &[(0.1, 0.1); 4]);
        for (k, p) in after.iter().enumerate() {
            let want = 0.008892857129552567 + 0.01 * (k + 1) as f64;
            assert!((p.x - want).abs() < 1e-15, "tick {}: {p:?}", k + 2);
        }
    }

    /// A smaller change of speed needs less than the joint's limit: it is reached in the
    /// first step, so the tick covers 0.9 of the distance.
    #[test]
    fn a_small_change_of_speed_is_reached_in_one_step() {
        let steps = Steps::new(DEFAULT_ITERATIONS, 0.1);
        let mut v = Velocity::default();
        let p = ticks(&steps, Pose::default(), &mut v, &[(0.05, 0.05)]);
        assert!((p[0].x - 0.9 * 0.005).abs() < 1e-16, "{:?}", p[0]);
    }

    /// `wheels_turning_spinning_reversing` at tick 1: the heading turns 0.9 of the tick's
    /// angle while the body moves along the heading it started the tick with, so a robot
    /// heading +x keeps its y exactly; the next tick moves along the turned heading.
    #[test]
    fn a_turn_moves_along_the_heading_the_tick_started_with() {
        let steps = Steps::new(DEFAULT_ITERATIONS, 0.1);
        let mut v = Velocity::default();
        let start = Pose {
            x: -1.2,
            y: 1.2,
            yaw: 0.0,
        };
        let p = ticks(&steps, start, &mut v, &[(0.1, 0.05)]);
        let w = (0.05 - 0.1) / AXIS;
        assert_eq!(p[0].y, 1.2, "y stays exactly");
        assert!((p[0].yaw - 0.9 * w * 0.1).abs() < 1e-15, "{:?}", p[0]);
        // 0.075 m/s needs 0.126 N s, within the pivot's 0.15: reached in one step.
        assert!((p[0].x - (-1.2 + 0.9 * 0.0075)).abs() < 1e-15, "{:?}", p[0]);
        let yaw = p[0].yaw;
        let q = ticks(&steps, p[0], &mut v, &[(0.1, 0.05)]);
        // The first step still runs along +x (the velocity the last tick left), the other
        // nine along the heading at the tick's start.
        let dy = q[0].y - p[0].y;
        assert!((dy - 9.0 * 0.00075 * yaw.sin()).abs() < 1e-15, "{dy}");
        assert!((q[0].yaw - (yaw + w * 0.1)).abs() < 1e-15, "{:?}", q[0]);
    }

    /// `wheels_schedule`, ticks 6 and 11: after (10, 10) the command (-10, 10) leaves the
    /// robot coasting 0.0011071 m on (a change of 0.1 m/s needs 0.168 N s, more than one
    /// step's 0.15) while it turns 0.9 of the new angle; stopping then turns it one step on.
    #[test]
    fn a_change_of_command_lags_by_what_the_joints_allow() {
        let steps = Steps::new(DEFAULT_ITERATIONS, 0.1);
        let mut v = Velocity::default();
        let mut plan = vec![(0.1, 0.1); 5];
        plan.extend([(-0.1, 0.1); 5]);
        plan.push((0.0, 0.0));
        let p = ticks(&steps, Pose::default(), &mut v, &plan);
        let coast = p[5].x - p[4].x;
        assert!((coast - (0.001 + (0.1 - 0.15 / MASS) * 0.01)).abs() < 1e-15);
        assert!((coast - 0.0011071).abs() < 1e-7, "{coast}");
        assert!((p[5].x - 0.05000000000000004).abs() < 1e-15, "{:?}", p[5]);
        let w = 0.2 / AXIS;
        assert!((p[5].yaw - 0.9 * w * 0.1).abs() < 1e-15, "{:?}", p[5]);
        assert!((p[5].yaw - 0.12857142802403898).abs() < 1e-15, "{:?}", p[5]);
        assert!((p[10].yaw - 0.714285711244661).abs() < 1e-14, "{:?}", p[10]);
        assert_eq!(p[10].x, p[9].x, "the stop is the turn's");
        assert!(v.is_rest(), "{v:?}");
    }

    /// A body at rest with both wheels still keeps its pose's bits.
    #[test]
    fn at_rest_with_still_wheels_nothing_moves() {
        let steps = Steps::new(3, 0.1);
        let start = Pose {
            x: 0.3,
            y: -0.7,
            yaw: 2.0,
        };
        let mut v = Velocity::default();
        let p = ticks(&steps, start, &mut v, &[(0.0, 0.0)]);
        assert_eq!(p[0], start);
        assert!(v.is_rest());
    }

    /// A spin reversed at the wheels' limit (from -100 to 100 cm/s per wheel) needs 1.32 N m s
    /// at the gear, within one step's 1.5: the turn rate follows in one step.
    #[test]
    fn the_gear_follows_any_spin_the_wheels_can_ask_in_one_step() {
        let steps = Steps::new(DEFAULT_ITERATIONS, 0.1);
        let w = 2.0 / AXIS;
        assert!(2.0 * w * MOMENT < MAX_TORQUE * 0.01);
        let mut v = Velocity {
            x: 0.0,
            y: 0.0,
            w: -w,
        };
        let mut path = Vec::new();
        steps.tick(Pose::default(), &mut v, (-1.0, 1.0), AXIS, &mut path);
        assert_eq!(v.w, w);
        // A smaller limit (more steps per tick) makes it take several.
        let fine = Steps::new(100, 0.1);
        let mut v = Velocity {
            x: 0.0,
            y: 0.0,
            w: -w,
        };
        fine.tick(Pose::default(), &mut v, (-1.0, 1.0), AXIS, &mut path);
        let first = (path[2].yaw - path[1].yaw) / 0.001;
        assert!(
            (first - (-w + MAX_TORQUE * 0.001 / MOMENT)).abs() < 1e-9,
            "{first}"
        );
        assert_eq!(v.w, w);
    }
}
