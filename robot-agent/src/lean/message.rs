//! The lean controller's 10-byte range-and-bearing message, and what one tick's messages tell
//! a robot.
//!
//! Layout: `[id, state code, hop, flags, parent id, target hop, 0, 0, 0, 0]`. The state code is the
//! study's (`protocol::state_code`), so that the world's metrics, traces and pictures read a
//! lean robot as they read a study robot: chain robots (codes 1 to 4) are the nodes of the
//! chain graph. The hop count is the robot's distance in links from the nest keeper along the
//! chain ([`LOST`] when it is cut off from the keeper), and for a robot in the nest its
//! distance in hops to the keeper through other robots in the nest (0 while it has not
//! counted, [`LOST`] when it hears no way out); the parent is the neighbour it counts
//! its hops through, the one link of the chain towards the nest. The hop count is a finer
//! form of the three-colour pattern that tells outward from inward (its value modulo 3 is the
//! colour), and the parent id makes "inward" a single neighbour. The target hop is a chain
//! robot's distance in links to a target holder through robots that are cut off from the
//! keeper: a target holder is the root of a chain of its own until that chain meets the
//! keeper's.

use protocol::devices::range_and_bearing;
use protocol::{LEAN_MAX_HOP, state_code};

use crate::chain::Vec2;

/// The hop count of a chain robot that is cut off from the keeper.
pub const LOST: u8 = LEAN_MAX_HOP + 1;

/// Message flag: the sender leads to a target (it holds one, or a robot that names it as
/// its parent does).
pub const NEEDED: u8 = 1 << 0;
/// Message flag: the sender is the nest keeper.
pub const KEEPER: u8 = 1 << 1;
/// Every flag a message can carry.
pub const ALL_FLAGS: u8 = NEEDED | KEEPER;

/// One message as the lean controller reads it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Message {
    pub id: u8,
    pub state: u8,
    pub hop: u8,
    pub flags: u8,
    pub parent: u8,
    /// Links to the nearest target holder through chain robots cut off from the keeper
    /// ([`LOST`]: none).
    pub target_hop: u8,
}

impl Message {
    pub fn encode(&self) -> [u8; range_and_bearing::PAYLOAD_BYTES] {
        let mut b = [0; range_and_bearing::PAYLOAD_BYTES];
        b[..6].copy_from_slice(&[
            self.id,
            self.state,
            self.hop,
            self.flags,
            self.parent,
            self.target_hop,
        ]);
        b
    }

    pub fn decode(b: &[u8; range_and_bearing::PAYLOAD_BYTES]) -> Message {
        Message {
            id: b[0],
            state: b[1],
            hop: b[2],
            flags: b[3],
            parent: b[4],
            target_hop: b[5],
        }
    }

    /// A chain robot: beacon, keeper or target holder (the world's chain-graph nodes).
    pub fn is_node(&self) -> bool {
        self.state == state_code::SPOT_REACHED || state_code::is_beacon(self.state)
    }
}

/// A heard robot's message with its range (cm) and bearing (rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    pub message: Message,
    pub range_cm: f64,
    pub bearing: f64,
}

/// What one tick's messages say, for the robot `me`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Hearing {
    /// Every message heard.
    pub messages: u32,
    /// Messages from chain robots (beacons, keepers, target holders).
    pub nodes: u32,
    /// The closest chain robot, connected to the keeper or not.
    pub closest_node: Option<Contact>,
    /// The chain robot with the lowest hop count that is connected to the keeper (ties: the
    /// closest).
    pub inward: Option<Contact>,
    /// The closest chain robot of a target holder's own chain: cut off from the keeper, with
    /// a target hop (the holder itself included).
    pub holder_chain: Option<Contact>,
    /// The lowest count of hops to a target holder heard ([`LOST`]: none).
    pub min_target_hop: u8,
    /// Whether a chain robot farther from a target holder than `my_target_hop` is heard.
    pub farther_from_target: bool,
    /// Away from the robots heard, each pushing with `1 - range / RAB range`: where the swarm
    /// thins out (robot frame; zero when nobody is heard).
    pub dispersal: Vec2,
    /// The closest keeper.
    pub keeper: Option<Contact>,
    /// The closest explorer.
    pub explorer: Option<Contact>,
    /// The robot in the nest with the lowest count of hops to the keeper (ties: the closest).
    pub nest_guide: Option<Contact>,
    pub target_holders: u32,
    /// Chain robots that name `me` as their parent.
    pub children: u32,
    /// Whether one of them leads to a target.
    pub needed_child: bool,
}

fn closer(best: &mut Option<Contact>, c: Contact) {
    if best.is_none_or(|b| c.range_cm < b.range_cm) {
        *best = Some(c);
    }
}

impl Hearing {
    pub fn parse(
        readings: &[range_and_bearing::Message],
        me: u8,
        my_target_hop: u8,
        rab_range_cm: f64,
    ) -> Hearing {
        let mut h = Hearing {
            messages: readings.len() as u32,
            min_target_hop: LOST,
            ..Hearing::default()
        };
        for r in readings {
            let c = Contact {
                message: Message::decode(&r.data),
                range_cm: r.range_cm,
                bearing: r.bearing,
            };
            let push = (1.0 - r.range_cm / rab_range_cm).max(0.0);
            h.dispersal += Vec2::from_polar(push, r.bearing + std::f64::consts::PI);
            let m = c.message;
            if m.state == state_code::EXPLORER {
                closer(&mut h.explorer, c);
            }
            if m.state == state_code::EXIT_NEST
                && m.hop != LOST
                && m.hop != 0
                && h.nest_guide
                    .is_none_or(|b| (m.hop, c.range_cm) < (b.message.hop, b.range_cm))
            {
                h.nest_guide = Some(c);
            }
            if !m.is_node() {
                continue;
            }
            h.nodes += 1;
            closer(&mut h.closest_node, c);
            if m.flags & KEEPER != 0 {
                closer(&mut h.keeper, c);
            }
            if m.state == state_code::SPOT_REACHED {
                h.target_holders += 1;
            }
            if m.parent == me && m.id != me {
                h.children += 1;
                h.needed_child |= m.flags & NEEDED != 0;
            }
            if m.hop == LOST && m.target_hop != LOST {
                closer(&mut h.holder_chain, c);
            }
            h.min_target_hop = h.min_target_hop.min(m.target_hop);
            h.farther_from_target |= m.target_hop != LOST && m.target_hop > my_target_hop;
            if m.hop != LOST
                && h.inward
                    .is_none_or(|b| (m.hop, c.range_cm) < (b.message.hop, b.range_cm))
            {
                h.inward = Some(c);
            }
        }
        h
    }
}
