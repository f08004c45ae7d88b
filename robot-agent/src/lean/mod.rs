//! The lean chain controller: chains from the nest to the targets with as few beacons as the
//! arena needs, which repair themselves when a beacon dies.
//!
//! Same sensors and actuators as the study's controller ([`crate::chain`]), whose sense
//! and act helpers it shares (ground classes, obstacle and scanner terms, wheel law, edge
//! steering); it differs in what it decides. Its rules:
//!
//! - **Nest keeper.** A robot that comes out of the nest hearing no chain robot, and that has
//!   not heard of a keeper for `keeper_patience` ticks (the keeper itself, a chain robot
//!   connected to it, or a robot in the nest that counts hops to it), stops just beyond the
//!   opening and stays there as the root of every chain (hop 0). There is one keeper: a
//!   second one would root a network of its own that no rule links to the first. Robots
//!   still in the nest head for it, which is the way out, or, out of its earshot, for the
//!   robot in the nest that is fewest hops from it: robots in the nest count hops to the
//!   keeper among themselves. One robot ([`protocol::LeanParams::reserve_robot`]) waits
//!   inside the nest within earshot of the keeper. When, from that post, it has heard neither
//!   the keeper nor a chain robot connected to it for `keeper_patience` ticks, it goes out
//!   and is the keeper as soon as it is out.
//! - **Edges.** On the nest's edge an explorer steers out, and the reserve back in (towards
//!   the ground sensors that read the nest floor), around what the proximity sensors see.
//!   The world's robots do not slide along each other: one that pushed straight on into
//!   another in the opening would stay there for good, and block the opening's line of
//!   sight.
//! - **Joining.** An explorer joins the chain network only at its edge (it hears a chain
//!   robot connected to the keeper, and none within `d_chain`), never on the nest, and with
//!   a probability per tick that falls with the share of chain robots among the messages it
//!   hears: `join_probability * (1 - nodes / (messages + 1))`. Where chain robots are already
//!   dense, few join.
//! - **Hop counts and parents.** Every chain robot counts its links to the keeper as one
//!   more than the lowest count it hears, and names that neighbour as its parent. A part of a
//!   chain cut off from the keeper counts up until `lost_hop` and then broadcasts [`LOST`], so
//!   that no explorer extends it; as soon as a link to a connected robot exists again, the
//!   counts and parents heal by themselves.
//! - **Pruning.** A beacon that no chain robot names as its parent is a tail. A tail that
//!   leads to no target gathers a counter and leaves the chain once it passes `prune_ticks`;
//!   its parent may become a tail in turn, so a branch that found nothing withdraws beacon by
//!   beacon and its robots explore again. "Leads to a target" travels inward along parents: a
//!   target holder is needed, and so is every robot with a needed child.
//! - **Targets.** An explorer that stands on a target no other robot holds stops there. A
//!   target holder is a chain robot too: it counts hops and names a parent, so the chain that
//!   reaches it knows it is needed, and chains can go on beyond it. Until the keeper's chain
//!   reaches it, a holder is also the root of a chain of its own: explorers join at its edge
//!   as at the keeper's, its robots count links to the holder (the target hop), and its tips
//!   withdraw like tails. When the two chains meet, hop counts flow in from the keeper's side,
//!   the holder's parents point inward, and what does not lead to the holder withdraws.
//! - **Bridging.** An explorer that hears both the keeper's network and a target holder's own
//!   chain stops at once, wherever it is but next to a chain robot (within
//!   `bridge_clearance`): the two chains do not hear each other, and it links them. Random
//!   joining at the two chains' edges rarely meets in the middle of a gap; this closes it,
//!   and closes the gap a dead beacon leaves. Next to a chain robot it would add no link
//!   that robot lacks; there the two sides are mostly apart only while a passing robot cuts a
//!   link, which heals by itself, and a beacon stopped there would stand on the link for good,
//!   one more hop on every path through it.
//! - **Dispersal.** An explorer heads away from the robots it hears (each pushing the more the
//!   closer it is), so that explorers spread over the arena instead of following each other.
//! - **The memory bridge.** An explorer that heard one side of such a gap within
//!   `bridge_memory` ticks and now stands at the edge of the other joins there: the side it
//!   joins grows the way it came, towards the first, across gaps wider than two RAB ranges.
//! - **Kept tails.** A tail that once led to a target waits `kept_prune_ticks`, not
//!   `prune_ticks`: the inward side of a dead beacon's gap stays for a bridge to close.
//! - **Speed.** The controller drives at its own `wheel_speed` (30 cm/s by default, against
//!   the study's 10).

mod message;
mod snapshot;

#[cfg(test)]
mod tests;

use std::fmt;

use protocol::devices::{distance_scanner, motor_ground, range_and_bearing};
use protocol::{Command, ControllerParams, FORGOTTEN_TICKS, ScannerDrive, SensorFrame};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::api::{Controller, ControllerError, Setup, SnapshotError};
use crate::chain::{
    EdgeAction, Position, Vec2, classify_ground, edge_action, is_nest_grey, obstacle_term,
    scanner_repulsion, wheel_speeds,
};
use crate::chain_formation::ChainVariable;

pub use message::{Contact, Hearing, LOST, Message};
pub use snapshot::{LEAN_SNAPSHOT_FORMAT, LEAN_SNAPSHOT_LEN};

/// The reserve stops once it hears the keeper closer than this (cm), near enough to the
/// opening to take over quickly. With the keeper 0.9 m out
/// ([`KEEPER_STEP_OUT_TICKS`]) that post is at the opening's inner edge, where the reserve
/// can hide the opening's centre from the chains (docs/controllers.md, "Results").
pub const RESERVE_DISTANCE_CM: f64 = 100.0;

/// Ticks the keeper walks on after leaving the nest before it stops (0.9 m at 30 cm/s): out
/// of the way of the robots that follow it out, and well within earshot of the opening.
pub const KEEPER_STEP_OUT_TICKS: u32 = 30;

/// Where the nest floor is under the robot (robot frame): the sum of the directions of the
/// motor ground sensors that read it (front-left, back-left, back-right, front-right, the
/// order of [`SensorFrame::ground`]); `None` when none does. Unlike a turn relative to the
/// heading, it stays fixed on the floor while the robot turns, so a robot that steers by it
/// comes to face the nest instead of spinning.
fn towards_nest(ground: &[f64; motor_ground::SENSORS]) -> Option<Vec2> {
    use std::f64::consts::FRAC_PI_4;
    let directions = [FRAC_PI_4, 3.0 * FRAC_PI_4, -3.0 * FRAC_PI_4, -FRAC_PI_4];
    let sum = ground
        .iter()
        .zip(directions)
        .filter(|(v, _)| is_nest_grey(**v))
        .fold(Vec2::ZERO, |sum, (_, angle)| {
            sum + Vec2::from_polar(1.0, angle)
        });
    (sum != Vec2::ZERO).then_some(sum)
}

/// Away from what the proximity sensors see, with the obstacle term's magnitude; zero when
/// they see nothing. The obstacle term itself is a forward push then (the study's
/// behaviour), which would override a steer towards anything but straight ahead.
fn avoidance(frame: &SensorFrame, gain: f64) -> Vec2 {
    if frame.proximity.sensors.iter().any(|r| r.value > 0.0) {
        obstacle_term(&frame.proximity.sensors, gain)
    } else {
        Vec2::ZERO
    }
}

/// Part of the robot on a target spot, part off it.
fn on_spot_edge(position: Position) -> bool {
    matches!(
        position,
        Position::FrontInSpot | Position::BackInSpot | Position::LeftInSpot | Position::RightInSpot
    )
}

/// What a lean robot is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// In the nest: waiting for its release, then heading out.
    Nest,
    /// In the nest near the opening, ready to replace the keeper.
    Reserve,
    /// Out of the nest, walking, looking for targets and the edge of the chain network.
    Explorer,
    /// Stopped as a link of a chain.
    Beacon,
    /// Stopped at the nest opening as the root of every chain.
    Keeper,
    /// Stopped on a target.
    TargetHolder,
}

impl Role {
    /// The code stored in a snapshot.
    fn code(self) -> u8 {
        match self {
            Role::Nest => 0,
            Role::Reserve => 1,
            Role::Explorer => 2,
            Role::Beacon => 3,
            Role::Keeper => 4,
            Role::TargetHolder => 5,
        }
    }

    fn from_code(code: u8) -> Option<Role> {
        Some(match code {
            0 => Role::Nest,
            1 => Role::Reserve,
            2 => Role::Explorer,
            3 => Role::Beacon,
            4 => Role::Keeper,
            5 => Role::TargetHolder,
            _ => return None,
        })
    }

    /// Whether the robot stands as a node of the chain graph.
    pub fn is_chain_robot(self) -> bool {
        matches!(self, Role::Beacon | Role::Keeper | Role::TargetHolder)
    }

    /// The study's "robots in chain" flag: robots that stopped to serve as links. A target
    /// holder is not one, as in the study's controller.
    pub fn in_chain(self) -> bool {
        matches!(self, Role::Beacon | Role::Keeper)
    }
}

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Role::Nest => "nest",
            Role::Reserve => "reserve",
            Role::Explorer => "explorer",
            Role::Beacon => "beacon",
            Role::Keeper => "keeper",
            Role::TargetHolder => "target holder",
        })
    }
}

#[derive(Clone, Debug)]
pub struct LeanController {
    robot_id: u32,
    params: ControllerParams,
    rng: ChaCha8Rng,
    role: Role,
    /// Links to the keeper along the chain, [`LOST`] when cut off (chain robots); hops to the
    /// keeper through robots in the nest (in the nest); 0 otherwise.
    hop: u8,
    /// The neighbour the hop count goes through (0: none).
    parent: u8,
    /// Links to the nearest target holder through chain robots ([`LOST`]: none or not a
    /// chain robot).
    target_hop: u8,
    /// Whether this chain robot leads to a target.
    needed: bool,
    /// Whether this beacon has led to a target since it joined.
    was_needed: bool,
    /// Whether no chain robot names this one as its parent.
    tail: bool,
    /// Ticks an explorer still walks before it may join; ticks the keeper still walks out.
    explore_left: u32,
    /// Ticks a beacon has been a tail that leads to no target.
    prune_count: u32,
    /// In the nest: ticks since the robot last heard of the keeper (the keeper, a chain robot
    /// connected to it, or, but for the reserve, a robot in the nest counting hops to it);
    /// `u32::MAX` until it first has. The reserve's count starts only at its post.
    keeper_silence: u32,
    /// An explorer's ticks since it last heard a chain robot connected to the keeper, and a
    /// robot of a target holder's own chain (saturating; [`FORGOTTEN_TICKS`] at the start).
    since_keeper_net: u16,
    since_holder_chain: u16,
    /// Ticks since the start of the run; releases the robot.
    steps: u64,
    wheels: (f64, f64),
    message: [u8; range_and_bearing::PAYLOAD_BYTES],
}

/// The parameters with the lean controller's own wheel speed in `wheel_speed`, where the
/// shared wheel law reads it.
fn driving(params: &ControllerParams) -> ControllerParams {
    let mut p = *params;
    if p.lean.wheel_speed > 0.0 {
        p.wheel_speed = p.lean.wheel_speed;
    }
    p
}

impl LeanController {
    /// A controller for robot `robot_id` in a run seeded with `run_seed`; its random stream is
    /// the robot's own ([`Setup::rng`]).
    pub fn new(robot_id: u32, params: &ControllerParams, run_seed: u64) -> LeanController {
        let rng = Setup {
            robot: robot_id,
            params,
            run_seed,
            lua: None,
        }
        .rng();
        LeanController {
            robot_id,
            params: driving(params),
            rng,
            role: Role::Nest,
            hop: 0,
            parent: 0,
            target_hop: LOST,
            needed: false,
            was_needed: false,
            tail: false,
            explore_left: 0,
            prune_count: 0,
            keeper_silence: u32::MAX,
            since_keeper_net: FORGOTTEN_TICKS,
            since_holder_chain: FORGOTTEN_TICKS,
            steps: 0,
            wheels: (0.0, 0.0),
            message: [0; range_and_bearing::PAYLOAD_BYTES],
        }
    }

    /// Sense, think, act for one tick: reads `frame` and writes every field of `out` but the
    /// snapshot reference and the timing.
    pub fn step(&mut self, frame: &SensorFrame, out: &mut Command) {
        let position = classify_ground(&frame.motor_ground.values);
        let heard = Hearing::parse(
            frame.range_and_bearing.messages(),
            self.robot_id as u8,
            self.target_hop,
            self.params.rab_range,
        );
        let desired = self.think(frame, position, &heard);
        if self.role.is_chain_robot() {
            self.count_hops(frame, &heard);
        }
        self.wheels = match desired {
            Some(d) => wheel_speeds(d.angle(), &self.params),
            None => (0.0, 0.0),
        };
        self.message = self.outgoing().encode();
        self.steps = self.steps.saturating_add(1);
        self.write(frame.tick, out);
    }

    fn released(&self) -> bool {
        self.steps >= u64::from(self.params.lean.release_interval) * u64::from(self.robot_id)
    }

    /// The role's rules for this tick; the direction to drive in, or `None` to stand still.
    fn think(&mut self, frame: &SensorFrame, position: Position, heard: &Hearing) -> Option<Vec2> {
        let tick = frame.tick;
        match self.role {
            Role::Nest | Role::Reserve => self.in_nest(frame, position, heard),
            Role::Explorer => {
                if position == Position::InSpot && heard.target_holders == 0 {
                    self.enter(Role::TargetHolder, tick);
                    self.hop = LOST;
                    return None;
                }
                if position == Position::InNest {
                    self.enter(Role::Nest, tick);
                    self.explore_left = 0;
                    return self.in_nest(frame, position, heard);
                }
                if position == Position::OutOfNest && self.bridges(heard) {
                    self.join(tick);
                    return None;
                }
                let remembers = self.remembers_other_side(heard);
                self.remember(heard);
                if position == Position::OutOfNest && remembers {
                    self.join(tick);
                    return None;
                }
                if self.explore_left > 0 {
                    self.explore_left -= 1;
                } else if position == Position::OutOfNest && self.may_join(heard) {
                    self.join(tick);
                    return None;
                }
                let away = (heard.dispersal != Vec2::ZERO).then(|| heard.dispersal.angle());
                // An occupied target is no place to linger: its edges do not draw the robot in.
                let position = if heard.target_holders > 0 && on_spot_edge(position) {
                    Position::OutOfNest
                } else {
                    position
                };
                Some(self.walk(frame, position, away))
            }
            Role::Beacon => {
                // A cut-off beacon that leads to no target counts as a tail whatever names
                // it as parent: cut-off parts of a chain have no hop order, and their parents
                // may form a loop in which none is a tail.
                // In a holder's own chain, only its tips (no chain robot heard farther from
                // the holder) are tails.
                let lost = self.hop == LOST;
                let lost_tail = self.target_hop == LOST || !heard.farther_from_target;
                let withdrawable = !self.needed && if lost { lost_tail } else { self.tail };
                if withdrawable && lost && self.params.lean.lost_leave == 1 {
                    self.leave(tick);
                    return Some(self.walk(frame, position, None));
                }
                if withdrawable {
                    self.prune_count += 1;
                } else {
                    self.prune_count = 0;
                }
                let patience = if lost && self.target_hop != LOST {
                    self.params.lean.holder_prune_ticks
                } else if self.was_needed {
                    self.params.lean.kept_prune_ticks
                } else {
                    self.params.lean.prune_ticks
                };
                if self.prune_count > patience {
                    self.leave(tick);
                    return Some(self.walk(frame, position, None));
                }
                None
            }
            Role::Keeper if self.explore_left > 0 => {
                self.explore_left -= 1;
                Some(self.walk(frame, position, None))
            }
            Role::Keeper | Role::TargetHolder => None,
        }
    }

    /// The join rule: at the edge of the network connected to the keeper or of a target
    /// holder's own chain, off the nest, with
    /// a probability that falls with the share of chain robots among the messages heard. The
    /// number is drawn only when the robot is at the edge.
    fn may_join(&mut self, heard: &Hearing) -> bool {
        let anchored = heard.inward.is_some() || heard.min_target_hop != LOST;
        if !anchored || !self.at_edge(heard) {
            return false;
        }
        let lean = self.params.lean;
        let crowding = f64::from(heard.nodes) / f64::from(heard.messages + 1);
        let p = lean.join_probability * (1.0 - lean.crowding * crowding);
        self.rng.random::<f64>() < p
    }

    /// At the edge of the chains heard: some chain robot in earshot, none within `d_chain`.
    fn at_edge(&self, heard: &Hearing) -> bool {
        heard
            .closest_node
            .is_some_and(|c| c.range_cm > self.params.d_chain)
    }

    /// The bridge rule: an explorer that hears the keeper's network and a target holder's own
    /// chain stands between two chains that do not hear each other (else the holder's would
    /// count hops to the keeper): stopping there links them, unless a chain robot stands
    /// within `bridge_clearance` (see the module's rules).
    fn bridges(&self, heard: &Hearing) -> bool {
        self.params.lean.bridge == 1
            && heard.inward.is_some()
            && heard.holder_chain.is_some()
            && heard
                .closest_node
                .is_some_and(|c| c.range_cm > self.params.lean.bridge_clearance)
    }

    /// The memory bridge: an explorer at the edge of one side of a gap (the keeper's network
    /// or a target holder's own chain, heard without the other) that heard the other side
    /// within `bridge_memory` ticks stands between them, on the way it came: joining here
    /// extends this side towards that one.
    fn remembers_other_side(&self, heard: &Hearing) -> bool {
        let memory = self.params.lean.bridge_memory;
        if memory == 0 {
            return false;
        }
        if !self.at_edge(heard) {
            return false;
        }
        // `since` counts the ticks before this one: heard `since + 1` ticks ago.
        let recent = |since: u16| u32::from(since) < memory;
        match (heard.inward.is_some(), heard.holder_chain.is_some()) {
            (true, false) => recent(self.since_holder_chain),
            (false, true) => recent(self.since_keeper_net),
            _ => false,
        }
    }

    fn remember(&mut self, heard: &Hearing) {
        let tick_on = |since: u16, now: bool| if now { 0 } else { since.saturating_add(1) };
        self.since_keeper_net = tick_on(self.since_keeper_net, heard.inward.is_some());
        self.since_holder_chain = tick_on(self.since_holder_chain, heard.holder_chain.is_some());
    }

    /// An explorer stops as a beacon; its hop count comes from this tick's messages.
    fn join(&mut self, tick: u64) {
        self.enter(Role::Beacon, tick);
        self.since_keeper_net = FORGOTTEN_TICKS;
        self.since_holder_chain = FORGOTTEN_TICKS;
        self.hop = LOST;
        self.prune_count = 0;
    }

    /// A beacon leaves the chain and explores again.
    fn leave(&mut self, tick: u64) {
        self.enter(Role::Explorer, tick);
        self.explore_left = self.params.lean.explore_ticks;
        self.prune_count = 0;
        self.hop = 0;
        self.parent = 0;
        self.target_hop = LOST;
        self.needed = false;
        self.was_needed = false;
        self.tail = false;
    }

    /// In the nest: wait for the release, then head for the keeper (the way out), or, with no
    /// keeper heard, for an explorer (who went out); out of the nest, become the keeper if
    /// none has been heard of lately, else explore. The reserve stops near the keeper and
    /// turns back at the nest's edge until, from its post, the keeper's side has been silent
    /// for `keeper_patience` ticks.
    fn in_nest(
        &mut self,
        frame: &SensorFrame,
        position: Position,
        heard: &Hearing,
    ) -> Option<Vec2> {
        let tick = frame.tick;
        let lean = self.params.lean;
        let is_reserve = lean.reserve_robot == self.robot_id;
        self.hop = match (heard.keeper, heard.nest_guide) {
            (Some(_), _) => 1,
            (None, Some(g)) if g.message.hop < LOST - 1 => g.message.hop + 1,
            _ => LOST,
        };
        let hears_of_keeper =
            heard.keeper.is_some() || heard.inward.is_some() || (!is_reserve && self.hop != LOST);
        // The reserve's silence starts at its post and then runs on wherever it looks for
        // the keeper: a reserve still on its way to the post, deep in the nest, is out of
        // earshot of a keeper that is alive.
        let counting = !is_reserve || self.role == Role::Reserve || self.keeper_silence > 0;
        self.keeper_silence = match (hears_of_keeper, self.keeper_silence) {
            (true, _) => 0,
            (false, u32::MAX) => u32::MAX,
            (false, s) if counting => s.saturating_add(1).min(u32::MAX - 1),
            (false, s) => s,
        };
        let keeper_gone =
            self.keeper_silence == u32::MAX || self.keeper_silence > lean.keeper_patience;
        if !self.released() {
            return None;
        }
        let taking_over = is_reserve && self.keeper_silence != u32::MAX && keeper_gone;
        if position == Position::OutOfNest {
            // The reserve that takes over is the keeper as soon as it is out, wherever the
            // chains are: a reserve that walked on until it heard no chain robot would root
            // its chains far from the opening.
            if taking_over || (keeper_gone && heard.keeper.is_none() && heard.nodes == 0) {
                self.enter(Role::Keeper, tick);
                self.hop = 0;
                self.parent = 0;
                self.explore_left = KEEPER_STEP_OUT_TICKS;
                return Some(self.walk(frame, position, None));
            }
            if !is_reserve {
                self.enter(Role::Explorer, tick);
                self.explore_left = lean.explore_ticks;
                self.hop = 0;
                return Some(self.walk(frame, position, None));
            }
        }
        if is_reserve && !taking_over {
            if heard
                .keeper
                .is_some_and(|k| k.range_cm < RESERVE_DISTANCE_CM)
                && position == Position::InNest
            {
                self.enter(Role::Reserve, tick);
                return None;
            }
            if position != Position::InNest {
                // On the nest's edge: back inside, around whatever is in the way. Wholly out
                // (a sideways crossing passes all four ground sensors in one tick), it no
                // longer knows where the nest is: it explores until it is back in the nest.
                let Some(inward) = towards_nest(&frame.motor_ground.values) else {
                    self.enter(Role::Explorer, tick);
                    self.explore_left = lean.explore_ticks;
                    self.hop = 0;
                    return Some(self.walk(frame, position, None));
                };
                self.enter(Role::Nest, tick);
                return Some(inward + avoidance(frame, self.params.obstacle_gain));
            }
            self.enter(Role::Nest, tick);
        } else if self.role == Role::Reserve {
            self.enter(Role::Nest, tick);
        }
        if lean.nest_guidance == 0 {
            return Some(self.walk(frame, position, None));
        }
        let towards = heard
            .keeper
            .or(heard.nest_guide)
            .or(heard.explorer)
            .map(|c| c.bearing);
        let mut desired = Vec2::from_polar(1.0, towards.unwrap_or(0.0));
        desired += obstacle_term(&frame.proximity.sensors, self.params.obstacle_gain);
        desired += scanner_repulsion(
            frame.distance_scanner.short(),
            frame.distance_scanner.long(),
            &self.params,
        )
        .rescaled(1.0);
        Some(desired)
    }

    /// The explorer's walk: straight ahead, bent by the obstacle term and the scanner
    /// repulsion, and on the nest's and the targets' edges steered away from the nest and into
    /// the target, around what the proximity sensors see.
    fn walk(&self, frame: &SensorFrame, position: Position, outward: Option<f64>) -> Vec2 {
        if let EdgeAction::Steer(angle) = edge_action(position, true) {
            return Vec2::from_polar(1.0, angle) + avoidance(frame, self.params.obstacle_gain);
        }
        let bias = self.params.lean.outward_bias;
        let mut desired = match outward {
            Some(angle) if bias > 0.0 => {
                Vec2::from_polar(1.0 - bias, 0.0) + Vec2::from_polar(bias, angle)
            }
            _ => Vec2::from_polar(1.0, 0.0),
        };
        desired += obstacle_term(&frame.proximity.sensors, self.params.obstacle_gain);
        if position == Position::OutOfNest {
            desired += scanner_repulsion(
                frame.distance_scanner.short(),
                frame.distance_scanner.long(),
                &self.params,
            );
        }
        desired
    }

    /// A chain robot's hop count, parent, tail and needed flags from this tick's messages.
    /// The parent is kept while it is still among the lowest counts heard, so that equal
    /// neighbours do not take turns.
    fn count_hops(&mut self, frame: &SensorFrame, heard: &Hearing) {
        self.tail = heard.children == 0;
        self.needed = self.role == Role::TargetHolder || heard.needed_child;
        self.was_needed |= self.needed;
        let lost_hop = self.params.lean.lost_hop;
        self.target_hop = if self.role == Role::TargetHolder {
            0
        } else if u32::from(heard.min_target_hop) + 1 < lost_hop {
            heard.min_target_hop + 1
        } else {
            LOST
        };
        if self.role == Role::Keeper {
            self.hop = 0;
            self.parent = 0;
            return;
        }
        match heard.inward {
            Some(best) if u32::from(best.message.hop) + 1 < lost_hop => {
                self.hop = best.message.hop + 1;
                let parent_still_best = frame.range_and_bearing.messages().iter().any(|r| {
                    let m = Message::decode(&r.data);
                    m.id == self.parent && m.is_node() && m.hop == best.message.hop
                });
                if !parent_still_best {
                    self.parent = best.message.id;
                }
            }
            _ => {
                self.hop = LOST;
                self.parent = 0;
            }
        }
    }

    fn outgoing(&self) -> Message {
        use protocol::state_code as code;
        let state = match self.role {
            Role::Nest | Role::Reserve => code::EXIT_NEST,
            Role::Explorer => code::EXPLORER,
            Role::Beacon if self.tail => code::CHAIN_END,
            Role::Beacon | Role::Keeper => code::CHAIN_MEMBER,
            Role::TargetHolder => code::SPOT_REACHED,
        };
        let chain = self.role.is_chain_robot();
        let counts = chain || matches!(self.role, Role::Nest | Role::Reserve);
        let mut flags = 0;
        if chain && self.needed {
            flags |= message::NEEDED;
        }
        if self.role == Role::Keeper {
            flags |= message::KEEPER;
        }
        Message {
            id: self.robot_id as u8,
            state,
            hop: if counts { self.hop } else { 0 },
            flags,
            parent: if chain { self.parent } else { 0 },
            target_hop: if chain { self.target_hop } else { LOST },
        }
    }

    fn write(&self, tick: u64, out: &mut Command) {
        out.tick = tick;
        out.robot_id = self.robot_id;
        out._reserved = 0;
        out.distance_scanner = distance_scanner::Setting::new(ScannerDrive::Scenario);
        out.wheels.left_cm_s = self.wheels.0;
        out.wheels.right_cm_s = self.wheels.1;
        out.range_and_bearing.payload = self.message;
    }

    fn enter(&mut self, to: Role, tick: u64) {
        if to != self.role {
            tracing::debug!(robot = self.robot_id, tick, from = %self.role, to = %to, "role change");
            self.role = to;
        }
    }

    /// The whole state, generator included ([`LEAN_SNAPSHOT_LEN`] bytes, layout in
    /// `snapshot.rs`).
    pub fn snapshot(&self) -> [u8; LEAN_SNAPSHOT_LEN] {
        snapshot::encode(self)
    }

    /// A controller that continues exactly where the one that wrote `snapshot` stopped.
    /// `variable` as the last step left it, for the experiment's report: `state` is the code
    /// its message carries.
    pub fn variable(&self, variable: ChainVariable) -> f64 {
        match variable {
            ChainVariable::State => f64::from(Message::decode(&self.message).state),
            ChainVariable::InChain => f64::from(u8::from(self.role.in_chain())),
        }
    }

    pub fn restore(
        robot_id: u32,
        params: &ControllerParams,
        snapshot: &[u8],
    ) -> Result<LeanController, SnapshotError> {
        snapshot::decode(robot_id, params, snapshot)
    }

    pub fn robot_id(&self) -> u32 {
        self.robot_id
    }

    pub fn role(&self) -> Role {
        self.role
    }

    pub fn hop(&self) -> u8 {
        self.hop
    }

    pub fn parent(&self) -> u8 {
        self.parent
    }

    pub fn needed(&self) -> bool {
        self.needed
    }

    pub fn in_chain(&self) -> bool {
        self.role.in_chain()
    }

    pub fn wheels(&self) -> (f64, f64) {
        self.wheels
    }

    pub fn message(&self) -> [u8; range_and_bearing::PAYLOAD_BYTES] {
        self.message
    }
}

impl Controller for LeanController {
    fn new(setup: &Setup<'_>) -> Result<Self, ControllerError> {
        Ok(LeanController::new(
            setup.robot,
            setup.params,
            setup.run_seed,
        ))
    }

    fn restore(setup: &Setup<'_>, snapshot: &[u8]) -> Result<Self, ControllerError> {
        Ok(LeanController::restore(
            setup.robot,
            setup.params,
            snapshot,
        )?)
    }

    fn step(&mut self, frame: &SensorFrame, out: &mut Command) -> Result<(), ControllerError> {
        LeanController::step(self, frame, out);
        Ok(())
    }

    fn snapshot(&self, out: &mut Vec<u8>) -> Result<(), ControllerError> {
        out.extend_from_slice(&LeanController::snapshot(self));
        Ok(())
    }

    fn report(&self, name: &str) -> Option<f64> {
        ChainVariable::named(name).map(|v| self.variable(v))
    }
}
