//! Think: the state machine of SPEC section 4, one behaviour per state.
//!
//! The reference tests the states one after another in a fixed order within a tick (chain
//! following, chain end, chain member, chain junction, exit nest, explorer), each test reading
//! the state as the earlier behaviours left it. A state entered during the tick therefore runs
//! its own behaviour in the same tick exactly when it comes later in that order. `think` keeps
//! that sequence of independent `if`s rather than a `match`, which would run one behaviour only.

use protocol::devices::range_and_bearing;
use rand::RngExt;

use super::sense::{Neighbourhood, Position, Vec2};
use super::{ChainController, State};

/// One tick's percepts and the two vectors the behaviours may change.
pub(super) struct Percept<'a> {
    pub tick: u64,
    pub position: Position,
    pub heard: Neighbourhood,
    pub messages: &'a [range_and_bearing::Message],
    /// Starts as `(1, 0)`, straight ahead with magnitude 1.
    pub desired: Vec2,
    /// The scanner repulsion; exit nest and chain following rescale it to magnitude 1.
    pub repulsion: Vec2,
}

impl ChainController {
    pub(super) fn think(&mut self, p: &mut Percept<'_>) {
        if self.state == State::ChainFollowing {
            self.chain_following(p);
        }
        if self.state == State::ChainEnd {
            self.stopped = true;
            self.chain_end(p);
        }
        if self.state == State::ChainMember {
            self.stopped = true;
            self.chain_member(p);
        }
        if self.state == State::ChainJunction {
            // Nothing else: a junction stands still and does not relay the spot flag.
            self.stopped = true;
        }
        if self.state == State::ExitNest {
            self.exit_nest(p);
        }
        if self.state == State::Explorer {
            self.explorer(p);
        }
    }

    /// Heads out of the nest, drawn by explorers and followers, until it hears the chain or is
    /// out.
    fn exit_nest(&mut self, p: &mut Percept<'_>) {
        p.repulsion = p.repulsion.rescaled(1.0);
        let heard = &p.heard;
        if heard.beacons > 0 {
            self.target_beacon = heard.closest_beacon.id;
            self.enter(State::ChainFollowing, p.tick);
        } else if heard.explorers > 0 {
            p.desired = Vec2::from_polar(1.0, heard.closest_explorer.bearing);
        } else if heard.followers > 0 {
            p.desired = Vec2::from_polar(1.0, heard.closest_follower.bearing);
        } else if p.position == Position::OutOfNest {
            self.no_stop_steps = i64::from(self.params.t_ns);
            self.enter(State::Explorer, p.tick);
        }
    }

    /// Walks straight (shaped by the repulsions) and, after `t_ns` ticks with no chain in
    /// sight, may start a chain.
    ///
    /// The countdown is the reference's: set to `t_ns` on leaving the nest, decremented while it
    /// is not negative, and the stop test runs once it is. Since the explorer runs in the tick
    /// it is entered, the first stop test is in its `t_ns + 2`-th tick counting that one (tick
    /// T + t_ns + 1 when entered at T). The random number is drawn before the position is
    /// tested, as the reference's `uniform() < p and position == OUT_OF_NEST` does, so a stop
    /// test on a nest edge still consumes one draw.
    fn explorer(&mut self, p: &mut Percept<'_>) {
        if p.heard.beacons > 0 {
            self.enter(State::ChainFollowing, p.tick);
            return;
        }
        if p.position == Position::InNest {
            self.enter(State::ExitNest, p.tick);
            return;
        }
        if self.no_stop_steps < 0 {
            let draw: f64 = self.rng.random();
            if draw < self.params.p_chain_end && p.position == Position::OutOfNest {
                // The chain id is left as it is (0 unless the robot was in a chain before).
                self.in_chain = true;
                self.enter(State::ChainEnd, p.tick);
            }
        } else {
            self.no_stop_steps -= 1;
        }
    }

    /// Random walk along the chain until it finds where to extend it.
    ///
    /// "Move on" is where the reference un-stops the robot (`isStopped = false` when at least
    /// one beacon is heard): it is what lets a chain end that resumed following move again, and
    /// it also lets a follower move before its deployment step. With no beacon the robot
    /// neither moves on nor stops; it keeps whatever `stopped` was.
    fn chain_following(&mut self, p: &mut Percept<'_>) {
        p.repulsion = p.repulsion.rescaled(1.0);
        let heard = &p.heard;
        if p.position == Position::InNest {
            self.enter(State::ExitNest, p.tick);
            return;
        }
        if p.position == Position::OutOfNest
            && heard.beacons == 1
            && heard.closest_beacon.range_cm > self.params.d_chain
        {
            self.chain_id = u16::from(heard.closest_beacon.chain_id) + 1;
            self.in_chain = true;
            self.enter(State::ChainEnd, p.tick);
            return;
        }
        if heard.beacons == 0 {
            // The counter starts at -1 and a finished half turn leaves it at 0, so this arms
            // only the first time: the reference's behaviour, kept.
            if self.half_turn < 0 {
                self.half_turn = self.half_turn_ticks();
            }
            return;
        }
        self.stopped = false;
        p.desired = Vec2::from_polar(1.0, 0.0);
    }

    /// Stands still at the end of a chain; leaves if another beacon is too close, becomes a
    /// member once someone attaches.
    fn chain_end(&mut self, p: &mut Percept<'_>) {
        if p.heard.closest_beacon.range_cm < self.params.reattach_distance {
            self.enter(State::ChainFollowing, p.tick);
        } else if p.heard.beacons > 1 {
            self.enter(State::ChainMember, p.tick);
        }
    }

    /// Stands still inside a chain and relays the spot flag from higher chain ids.
    ///
    /// The reference tests the flag byte as a Lua truth value, and every number (0 included) is
    /// true in Lua, so it sets its flag on hearing any beacon with a higher chain id. With
    /// `flag_relay_fixed` only a nonzero flag byte counts.
    fn chain_member(&mut self, p: &mut Percept<'_>) {
        let real_flag_only = self.params.variant.flag_relay_fixed;
        let relays = p.messages.iter().any(|m| {
            let [_, state, chain_id, flag, ..] = m.data;
            protocol::state_code::is_beacon(state)
                && (flag != 0 || !real_flag_only)
                && u16::from(chain_id) > self.chain_id
        });
        if relays {
            self.spot_flag = true;
        }
        if p.heard.beacons > 2 {
            self.enter(State::ChainJunction, p.tick);
        }
    }
}
