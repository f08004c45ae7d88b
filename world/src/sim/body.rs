//! Robot bodies: where each foot-bot is and whether it still takes part.

use crate::sim::geometry::{Point, heading};
use nalgebra::{Isometry2, Translation2};

/// A planar pose: centre in metres, yaw in radians counter-clockwise from +x.
///
/// This is the state a body carries from tick to tick, and the digest hashes its bits: the
/// yaw is kept as the angle motion integrated (wrapped only when it leaves [-pi, pi]), which
/// an `Isometry2` (a cosine and a sine) could not give back bit for bit. Every query works
/// on [`Pose::isometry`], or on the centre and the heading it is made of.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose {
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
}

impl Pose {
    #[inline]
    pub fn centre(&self) -> Point {
        Point::new(self.x, self.y)
    }

    /// The pose as nalgebra's rigid motion, its rotation from one `sin_cos` of the yaw.
    #[inline]
    pub fn isometry(&self) -> Isometry2<f64> {
        Isometry2::from_parts(Translation2::new(self.x, self.y), heading(self.yaw))
    }
}

/// What a failed robot's body becomes (`--on-failure`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum FailureMode {
    /// The body stays where it stopped: an inert obstacle that blocks rays and robots.
    #[default]
    Inert,
    /// The body leaves the arena.
    Remove,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Liveness {
    Alive,
    /// Stopped, silent, still solid.
    FailedInert,
    /// Stopped, silent, and no longer in the arena.
    Removed,
}

/// One foot-bot. Index `i` in the world's body list is robot id `i + 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Body {
    pub id: u32,
    pub pose: Pose,
    pub liveness: Liveness,
    /// Tick at which the robot failed, if it did.
    pub failed_at: Option<u64>,
}

impl Body {
    pub fn is_alive(&self) -> bool {
        self.liveness == Liveness::Alive
    }

    /// Whether the body blocks rays, messages and other bodies.
    pub fn is_solid(&self) -> bool {
        self.liveness != Liveness::Removed
    }
}
