//! Robot bodies: where each foot-bot is and whether it still takes part.

/// The foot-bot's wheels cannot go faster than this (cm/s); the reference controller never
/// asks for more than about 19.
pub const MAX_WHEEL_SPEED_CM_S: f64 = 100.0;

/// A planar pose: centre in metres, yaw in radians counter-clockwise from +x.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose {
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
}

/// What a failed robot's body becomes (`--on-failure`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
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
