//! Controller parameters: read from the scenario file by the world and handed to every agent
//! when it joins, so that agents never read files and can never disagree with the world.

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};
use zerocopy::{FromBytes, TryFromBytes};

/// Where the study's report and its reference code disagree (SPEC section 4), each difference
/// is one switch; `false` everywhere is the reference behaviour that produced the published
/// numbers.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, TryFromBytes)]
#[serde(deny_unknown_fields, default)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::ControllerVariant"))]
pub struct ControllerVariant {
    /// Steer on nest and spot edges, as the report describes, instead of skipping the tick.
    pub steer_on_edges: bool,
    /// Build short-range repulsion vectors from the short-range readings themselves, instead
    /// of the reference's long-range reading at the same list index.
    pub short_range_fixed: bool,
    /// Relay the spot flag only when it is really set (the reference tests the byte as a Lua
    /// truth value, and 0 is true in Lua).
    pub flag_relay_fixed: bool,
    /// Run the lean chain controller (robot-agent's `lean` module, tuned by
    /// [`LeanParams`]) instead of the study's; the three switches above do not apply to it.
    pub lean: bool,
}

impl ControllerVariant {
    pub const REFERENCE: ControllerVariant = ControllerVariant {
        steer_on_edges: false,
        short_range_fixed: false,
        flag_relay_fixed: false,
        lean: false,
    };
    /// The report's own wording, everywhere it differs from the reference code.
    pub const REPORT: ControllerVariant = ControllerVariant {
        steer_on_edges: true,
        short_range_fixed: true,
        flag_relay_fixed: true,
        lean: false,
    };
    /// The lean chain controller.
    pub const LEAN: ControllerVariant = ControllerVariant {
        lean: true,
        ..ControllerVariant::REFERENCE
    };
}

/// The highest hop count the lean controller's message can carry; one more means "cut off".
pub const LEAN_MAX_HOP: u8 = 254;

/// What a lean explorer's count of ticks since it heard a chain starts at, and stays at
/// (saturating): longer ago than any `bridge_memory`, which must stay below it.
pub const FORGOTTEN_TICKS: u16 = u16::MAX;

/// The lean chain controller's own parameters (`[controller.lean]`); it shares the wheel
/// law, the obstacle and scanner terms and `d_chain` with the study's controller, which
/// ignores these.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, FromBytes)]
#[serde(deny_unknown_fields, default)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::LeanParams"))]
pub struct LeanParams {
    /// The lean controller's nominal wheel speed, cm/s, in place of `wheel_speed` (the
    /// study's 10); 0 keeps `wheel_speed`.
    pub wheel_speed: f64,
    /// Per-tick probability that an explorer at the edge of the chain network joins it,
    /// before the crowding factor.
    pub join_probability: f64,
    /// Weight of the crowding factor: the join probability is multiplied by
    /// `1 - crowding * nodes / (messages + 1)`. 0 turns the rule off.
    pub crowding: f64,
    /// How much an explorer heads away from the robots it hears (dispersal), from 0 (straight
    /// on, as the study's explorers) to 1.
    pub outward_bias: f64,
    /// An explorer bridges (the `bridge` rule) only where no chain robot stands within this
    /// distance, cm; 0: wherever it is.
    pub bridge_clearance: f64,
    /// Robot i leaves the nest at step `release_interval * i`.
    pub release_interval: u32,
    /// Ticks an explorer walks after leaving the nest or a chain before it may join one.
    pub explore_ticks: u32,
    /// Ticks a chain tail that leads to no target waits before it leaves the chain.
    pub prune_ticks: u32,
    /// Hop count at which a beacon takes itself for cut off from the nest keeper (a cut-off
    /// part of a chain counts its hops up to here, then says so).
    pub lost_hop: u32,
    /// The robot that waits in the nest as the keeper's reserve (0: none).
    pub reserve_robot: u32,
    /// Ticks the reserve goes without hearing the keeper before it takes over.
    pub keeper_patience: u32,
    /// 1: robots in the nest head for the keeper, or for the robot in the nest fewest hops
    /// from it; 0: they walk as explorers do.
    pub nest_guidance: u32,
    /// 1: a beacon that is cut off from the keeper and withdrawable leaves at once instead of
    /// waiting `prune_ticks`; 0: it waits like any other tail.
    pub lost_leave: u32,
    /// 1: an explorer that hears both a chain robot connected to the keeper and one of a
    /// target holder's own chain joins at once, whatever its distance to them: it links the
    /// two. 0: it joins only by the edge rule.
    pub bridge: u32,
    /// Ticks a tip of a target holder's own chain (cut off from the keeper) waits before it
    /// leaves; `prune_ticks` governs every other tail.
    pub holder_prune_ticks: u32,
    /// Ticks a tail that once led to a target waits before it leaves: the inward side of a
    /// gap a dead beacon left, kept for a bridge to close it; `prune_ticks` governs every
    /// other tail.
    pub kept_prune_ticks: u32,
    /// Ticks an explorer remembers the side of a gap it came from: one that heard the
    /// keeper's network at most this long ago and now hears only a target holder's own chain
    /// (or the other way round) joins at that chain's edge, extending it towards the other
    /// side. 0 turns the rule off.
    pub bridge_memory: u32,
}

impl LeanParams {
    /// The longest a tail waits under any of the three patiences: what a prune counter can
    /// reach.
    pub fn longest_patience(&self) -> u32 {
        self.prune_ticks
            .max(self.holder_prune_ticks)
            .max(self.kept_prune_ticks)
    }
}

impl Default for LeanParams {
    fn default() -> Self {
        LeanParams {
            wheel_speed: 30.0,
            join_probability: 0.02,
            crowding: 1.0,
            outward_bias: 1.0,
            bridge_clearance: 100.0,
            release_interval: 10,
            explore_ticks: 50,
            prune_ticks: 100,
            lost_hop: 40,
            reserve_robot: 2,
            keeper_patience: 50,
            nest_guidance: 1,
            lost_leave: 0,
            bridge: 1,
            holder_prune_ticks: 1000,
            kept_prune_ticks: 300,
            bridge_memory: 120,
        }
    }
}

/// The chain-formation controller's parameters (SPEC section 4). Distances in cm, as the
/// controller sees them.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, TryFromBytes)]
#[serde(deny_unknown_fields, default)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::ControllerParams"))]
pub struct ControllerParams {
    /// Nominal wheel speed, cm/s.
    pub wheel_speed: f64,
    /// Probability per tick that a free explorer becomes a chain end.
    pub p_chain_end: f64,
    /// Minimum distance between chain elements, cm.
    pub d_chain: f64,
    /// A chain end closer than this to another beacon resumes following, cm.
    pub reattach_distance: f64,
    /// Turning gain K of the wheel law.
    pub turn_gain: f64,
    /// Wheel base used by the wheel law, m.
    pub wheel_base: f64,
    /// Scanner normalisation range, cm.
    pub scanner_min: f64,
    pub scanner_max: f64,
    /// Proximity obstacle term magnitude.
    pub obstacle_gain: f64,
    /// Ticks an explorer walks before it may stop.
    pub t_ns: u32,
    /// Robot i is released at step `deployment_delay * i`.
    pub deployment_delay: u32,
    /// Length of the half turn, ticks.
    pub half_turn_ticks: u32,
    #[serde(skip)]
    pub _reserved: u32,
    /// The RAB range in cm; not set in the `[controller]` table but copied from `rab.range`,
    /// since "no beacon heard" reads as this range + 1.
    #[serde(skip)]
    pub rab_range: f64,
    /// The devices the robots carry and what a controller knows of each before its first
    /// reading; not set in the `[controller]` table but made from the scenario's devices'
    /// tables when the scenario is read, and handed to every controller with the rest.
    #[serde(skip)]
    pub rig: crate::devices::Rig,
    /// The names of the variables the run's experiment reads of every controller, slot by
    /// slot of the command's report; not set in the `[controller]` table but the
    /// experiment's, set when the scenario is read.
    #[serde(skip)]
    pub report: crate::ReportNames,
    pub lean: LeanParams,
    pub variant: ControllerVariant,
}

impl Default for ControllerParams {
    fn default() -> Self {
        ControllerParams {
            wheel_speed: 10.0,
            p_chain_end: 0.05,
            d_chain: 130.0,
            reattach_distance: 30.0,
            turn_gain: 20.0,
            wheel_base: 0.14,
            scanner_min: 4.0,
            scanner_max: 150.0,
            obstacle_gain: 2.0,
            t_ns: 100,
            deployment_delay: 50,
            half_turn_ticks: 20,
            _reserved: 0,
            rab_range: 150.0,
            rig: crate::devices::Rig::default(),
            report: crate::ReportNames::NONE,
            lean: LeanParams::default(),
            variant: ControllerVariant::REFERENCE,
        }
    }
}
