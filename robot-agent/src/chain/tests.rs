//! Step-level tests on synthetic sensor frames.

use std::collections::BTreeSet;

use proptest::prelude::*;
use protocol::devices::{distance_scanner, range_and_bearing};
use protocol::{Command, ControllerParams, ControllerVariant, SensorFrame, state_code};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;
use crate::CONTROLLER_STREAM_BASE;

const GREY: f64 = 0.898039275524663;
const OUT: [f64; 4] = [1.0; 4];
const NEST: [f64; 4] = [GREY; 4];
const SPOT: [f64; 4] = [0.0; 4];
const FRONT_IN_NEST: [f64; 4] = [GREY, GREY, 1.0, 1.0];
const BACK_IN_NEST: [f64; 4] = [1.0, 1.0, GREY, GREY];
const LEFT_IN_NEST: [f64; 4] = [1.0, GREY, GREY, 1.0];
const RIGHT_IN_NEST: [f64; 4] = [GREY, 1.0, 1.0, GREY];
const LEFT_IN_SPOT: [f64; 4] = [1.0, 0.0, 0.0, 1.0];
const RIGHT_IN_SPOT: [f64; 4] = [0.0, 1.0, 1.0, 0.0];
const FRONT_IN_SPOT: [f64; 4] = [0.0, 0.0, 1.0, 1.0];

/// The chain study's report slots, as a run hands them to its controllers.
fn chain_report() -> protocol::ReportNames {
    world::experiment::ExperimentKind::Chain.report_names()
}

fn message(state: u8, id: u8, chain: u8, range_cm: f64, flag: u8) -> range_and_bearing::Message {
    let mut data = [0; range_and_bearing::PAYLOAD_BYTES];
    data[..4].copy_from_slice(&[id, state, chain, flag]);
    range_and_bearing::Message {
        range_cm,
        bearing: 0.25,
        data,
        _reserved: [0; 6],
    }
}

fn end(id: u8, chain: u8, range_cm: f64) -> range_and_bearing::Message {
    message(state_code::CHAIN_END, id, chain, range_cm, 0)
}

fn member(id: u8, chain: u8, range_cm: f64, flag: u8) -> range_and_bearing::Message {
    message(state_code::CHAIN_MEMBER, id, chain, range_cm, flag)
}

fn frame(tick: u64, ground: [f64; 4], rab: &[range_and_bearing::Message]) -> SensorFrame {
    let mut f = SensorFrame::EMPTY;
    f.tick = tick;
    f.motor_ground.values = ground;
    for (i, p) in f.proximity.sensors.iter_mut().enumerate() {
        p.angle = (7.5 + 15.0 * i as f64).to_radians();
    }
    for &m in rab {
        f.range_and_bearing.push(m);
    }
    f
}

/// One controller and its command block, stepped through consecutive ticks.
struct Bot {
    c: ChainController,
    out: Command,
    tick: u64,
}

impl Bot {
    fn new(id: u32) -> Bot {
        Bot::with(id, &ControllerParams::default(), 42)
    }

    fn with(id: u32, params: &ControllerParams, seed: u64) -> Bot {
        Bot {
            c: ChainController::new(id, params, seed),
            out: Command::idle(id),
            tick: 0,
        }
    }

    /// Released from the first tick, so that wheels show the behaviour, not the deployment.
    fn released(id: u32, variant: ControllerVariant) -> Bot {
        let params = ControllerParams {
            deployment_delay: 0,
            variant,
            ..ControllerParams::default()
        };
        Bot::with(id, &params, 42)
    }

    fn step(&mut self, ground: [f64; 4], rab: &[range_and_bearing::Message]) -> Command {
        self.step_frame(frame(self.tick, ground, rab))
    }

    fn step_frame(&mut self, mut f: SensorFrame) -> Command {
        f.tick = self.tick;
        Controller::step_reporting(&mut self.c, &f, &chain_report(), &mut self.out).unwrap();
        self.tick += 1;
        self.out
    }

    fn state(&self) -> State {
        self.c.state()
    }

    /// Exit nest in the nest hearing a beacon: chain following.
    fn become_follower(&mut self) {
        self.step(NEST, &[end(90, 0, 100.0)]);
        assert_eq!(self.state(), State::ChainFollowing);
    }

    /// Following, out of the nest, hearing one beacon of chain `chain` beyond d_chain.
    fn become_chain_end(&mut self, chain: u8) {
        self.become_follower();
        self.step(OUT, &[end(91, chain, 140.0)]);
        assert_eq!(self.state(), State::ChainEnd);
    }
}

fn payload(id: u8, state: State, chain: u8, flag: u8) -> [u8; range_and_bearing::PAYLOAD_BYTES] {
    let mut m = [0; range_and_bearing::PAYLOAD_BYTES];
    m[..4].copy_from_slice(&[id, state.code(), chain, flag]);
    m
}

fn word_pos_after(draws: usize, id: u32, seed: u64) -> u128 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(CONTROLLER_STREAM_BASE + u64::from(id));
    for _ in 0..draws {
        let _: f64 = rng.random();
    }
    rng.get_word_pos()
}

#[test]
fn explorer_may_stop_only_after_t_ns_ticks() {
    for t_ns in [100u32, 5] {
        let params = ControllerParams {
            p_chain_end: 1.0,
            t_ns,
            ..ControllerParams::default()
        };
        let mut bot = Bot::with(1, &params, 7);
        bot.step(OUT, &[]);
        assert_eq!(bot.state(), State::Explorer, "out of the nest at once");
        // Entered at tick 0, the explorer counts down t_ns + 1 ticks and tests at t_ns + 1.
        for tick in 1..=u64::from(t_ns) {
            bot.step(OUT, &[]);
            assert_eq!(bot.state(), State::Explorer, "t_ns {t_ns}, tick {tick}");
        }
        assert_eq!(
            bot.c.rng.get_word_pos(),
            0,
            "no draw before the countdown ends"
        );
        let cmd = bot.step(OUT, &[]);
        assert_eq!(bot.state(), State::ChainEnd);
        assert_eq!(cmd.report.values[0], f64::from(state_code::CHAIN_END));
        assert!(bot.c.in_chain());
        assert_eq!(cmd.report.values[1], 1.0);
        assert_eq!(
            bot.c.chain_id(),
            0,
            "a spontaneous chain end keeps chain id 0"
        );
    }
}

#[test]
fn explorer_stops_only_out_of_the_nest_but_draws_every_tick() {
    let params = ControllerParams {
        p_chain_end: 1.0,
        t_ns: 3,
        ..ControllerParams::default()
    };
    let mut bot = Bot::with(4, &params, 11);
    bot.step(OUT, &[]);
    for _ in 0..3 {
        bot.step(OUT, &[]);
    }
    // Countdown over; on the nest or a spot edge it draws but cannot stop.
    let edges = [BACK_IN_NEST, FRONT_IN_SPOT, LEFT_IN_NEST, FRONT_IN_NEST];
    for (k, ground) in edges.into_iter().enumerate() {
        bot.step(ground, &[]);
        assert_eq!(bot.state(), State::Explorer, "{ground:?}");
        assert_eq!(bot.c.rng.get_word_pos(), word_pos_after(k + 1, 4, 11));
    }
    bot.step(OUT, &[]);
    assert_eq!(bot.state(), State::ChainEnd);
}

#[test]
fn explorer_draws_exactly_one_number_per_stop_test() {
    let params = ControllerParams {
        p_chain_end: 0.0,
        t_ns: 10,
        ..ControllerParams::default()
    };
    let mut bot = Bot::with(9, &params, 5);
    for _ in 0..=10 {
        bot.step(OUT, &[]);
    }
    assert_eq!(bot.c.rng.get_word_pos(), 0);
    for k in 1..=50 {
        bot.step(OUT, &[]);
        assert_eq!(bot.c.rng.get_word_pos(), word_pos_after(k, 9, 5));
    }
    // Hearing a beacon ends exploring before the stop test: no draw.
    let before = bot.c.rng.get_word_pos();
    bot.step(OUT, &[end(3, 0, 60.0)]);
    assert_eq!(bot.state(), State::ChainFollowing);
    assert_eq!(bot.c.rng.get_word_pos(), before);
}

#[test]
fn explorer_stops_at_the_configured_rate() {
    let params = ControllerParams {
        t_ns: 0,
        ..ControllerParams::default()
    };
    // Ticks until the stop, over many robots: geometric with p = 0.05, mean 1/p = 20.
    let mut total = 0u64;
    let robots = 400;
    for id in 1..=robots {
        let mut bot = Bot::with(id, &params, 99);
        let mut ticks = 0;
        bot.step(OUT, &[]);
        while bot.state() == State::Explorer {
            bot.step(OUT, &[]);
            ticks += 1;
        }
        total += ticks;
    }
    let mean = total as f64 / f64::from(robots);
    assert!((17.0..23.5).contains(&mean), "mean ticks to stop {mean}");
}

#[test]
fn follower_hearing_one_beacon_beyond_d_chain_becomes_chain_end() {
    let mut bot = Bot::released(6, ControllerVariant::REFERENCE);
    bot.become_follower();
    bot.step(OUT, &[end(20, 3, 130.0)]);
    assert_eq!(
        bot.state(),
        State::ChainFollowing,
        "130 cm is not beyond d_chain"
    );
    bot.step(OUT, &[end(20, 3, 140.0), end(21, 3, 145.0)]);
    assert_eq!(bot.state(), State::ChainFollowing, "two beacons");
    bot.step(BACK_IN_NEST, &[end(20, 3, 140.0)]);
    assert_eq!(bot.state(), State::ChainFollowing, "not out of the nest");
    assert!(!bot.c.in_chain());

    let cmd = bot.step(OUT, &[end(20, 3, 140.0)]);
    assert_eq!(bot.state(), State::ChainEnd);
    assert_eq!(bot.c.chain_id(), 4);
    assert_eq!(cmd.report.values[1], 1.0);
    assert_eq!(cmd.report.values[0], f64::from(state_code::CHAIN_END));
    // Chain end comes after chain following in the order: it stops in the same tick.
    assert_eq!((cmd.wheels.left_cm_s, cmd.wheels.right_cm_s), (0.0, 0.0));
    assert_eq!(
        cmd.range_and_bearing.payload,
        payload(6, State::ChainEnd, 4, 0)
    );
}

#[test]
fn in_chain_is_never_cleared() {
    let mut bot = Bot::released(2, ControllerVariant::REFERENCE);
    bot.become_chain_end(0);
    bot.step(OUT, &[end(20, 0, 20.0)]);
    assert_eq!(bot.state(), State::ChainFollowing);
    let cmd = bot.step(NEST, &[]);
    assert_eq!(bot.state(), State::ExitNest);
    assert_eq!(cmd.report.values[1], 1.0);
}

#[test]
fn chain_end_with_two_beacons_becomes_member_in_the_same_tick() {
    let mut bot = Bot::released(5, ControllerVariant::REFERENCE);
    bot.become_chain_end(1); // chain id 2
    // Member runs later in the order: it relays the flag (chain 3 > 2) in this very tick.
    let cmd = bot.step(OUT, &[end(30, 1, 120.0), end(31, 3, 100.0)]);
    assert_eq!(bot.state(), State::ChainMember);
    assert!(bot.c.spot_flag());
    assert_eq!(
        cmd.range_and_bearing.payload,
        payload(5, State::ChainMember, 2, 1)
    );
    assert_eq!((cmd.wheels.left_cm_s, cmd.wheels.right_cm_s), (0.0, 0.0));
}

#[test]
fn chain_end_with_three_beacons_becomes_junction_in_the_same_tick() {
    let mut bot = Bot::released(5, ControllerVariant::REFERENCE);
    bot.become_chain_end(1);
    let three = [end(30, 1, 120.0), end(31, 1, 100.0), end(32, 0, 110.0)];
    let cmd = bot.step(OUT, &three);
    assert_eq!(bot.state(), State::ChainJunction);
    assert_eq!(cmd.report.values[0], f64::from(state_code::CHAIN_JUNCTION));
}

#[test]
fn member_with_three_beacons_becomes_junction() {
    let mut bot = Bot::released(5, ControllerVariant::REFERENCE);
    bot.become_chain_end(1);
    bot.step(OUT, &[end(30, 1, 120.0), end(31, 1, 100.0)]);
    assert_eq!(bot.state(), State::ChainMember);
    bot.step(OUT, &[end(30, 1, 120.0), end(31, 1, 100.0)]);
    assert_eq!(
        bot.state(),
        State::ChainMember,
        "two beacons keep it a member"
    );
    let three = [end(30, 1, 120.0), end(31, 1, 100.0), end(32, 0, 110.0)];
    bot.step(OUT, &three);
    assert_eq!(bot.state(), State::ChainJunction);
    bot.step(OUT, &[]);
    assert_eq!(bot.state(), State::ChainJunction, "a junction never leaves");
}

#[test]
fn chain_end_too_close_to_a_beacon_resumes_following_and_moves_next_tick() {
    let mut bot = Bot::released(3, ControllerVariant::REFERENCE);
    bot.become_chain_end(0);
    bot.step(OUT, &[end(40, 0, 30.0)]);
    assert_eq!(
        bot.state(),
        State::ChainEnd,
        "30 cm is not closer than 30 cm"
    );
    let cmd = bot.step(OUT, &[end(40, 0, 29.5), end(41, 0, 100.0)]);
    assert_eq!(
        bot.state(),
        State::ChainFollowing,
        "re-attach wins over member"
    );
    // Chain following comes earlier in the order: it does not run this tick, still stopped.
    assert_eq!((cmd.wheels.left_cm_s, cmd.wheels.right_cm_s), (0.0, 0.0));
    let cmd = bot.step(OUT, &[end(40, 0, 50.0)]);
    assert_eq!(bot.state(), State::ChainFollowing);
    assert_eq!((cmd.wheels.left_cm_s, cmd.wheels.right_cm_s), (10.0, 10.0));
}

/// A member with chain id 2 (from a beacon of chain 1), hearing nothing higher yet.
fn member_of_chain_2(variant: ControllerVariant) -> Bot {
    let mut bot = Bot::released(8, variant);
    bot.become_chain_end(1);
    bot.step(OUT, &[end(30, 1, 120.0), end(31, 2, 100.0)]);
    assert_eq!(bot.state(), State::ChainMember);
    assert!(!bot.c.spot_flag());
    bot
}

#[test]
fn reference_member_relays_from_any_higher_chain_id() {
    let mut bot = member_of_chain_2(ControllerVariant::REFERENCE);
    bot.step(OUT, &[member(30, 1, 120.0, 1), member(31, 2, 100.0, 1)]);
    assert!(!bot.c.spot_flag(), "lower and equal chain ids do not relay");
    let not_a_beacon = message(state_code::SPOT_REACHED, 33, 9, 60.0, 1);
    bot.step(OUT, &[member(30, 1, 120.0, 0), not_a_beacon]);
    assert!(!bot.c.spot_flag(), "only beacons relay");
    let cmd = bot.step(OUT, &[member(30, 1, 120.0, 0), member(32, 3, 90.0, 0)]);
    assert!(bot.c.spot_flag(), "flag byte 0 is true in Lua");
    assert_eq!(cmd.range_and_bearing.payload[3], 1);
    bot.step(OUT, &[member(30, 1, 120.0, 0), member(31, 2, 100.0, 0)]);
    assert!(bot.c.spot_flag(), "the flag is never cleared");
}

#[test]
fn fixed_member_relays_only_a_set_flag() {
    let variant = ControllerVariant {
        flag_relay_fixed: true,
        ..ControllerVariant::REFERENCE
    };
    let mut bot = member_of_chain_2(variant);
    bot.step(OUT, &[member(30, 1, 120.0, 0), member(32, 3, 90.0, 0)]);
    assert!(!bot.c.spot_flag());
    bot.step(OUT, &[member(30, 1, 120.0, 1), member(32, 2, 90.0, 1)]);
    assert!(!bot.c.spot_flag());
    bot.step(OUT, &[member(30, 1, 120.0, 0), member(32, 3, 90.0, 1)]);
    assert!(bot.c.spot_flag());
}

#[test]
fn junction_does_not_relay() {
    let mut bot = member_of_chain_2(ControllerVariant::REFERENCE);
    let three = [end(30, 1, 120.0), end(31, 2, 100.0), end(32, 0, 110.0)];
    bot.step(OUT, &three);
    assert_eq!(bot.state(), State::ChainJunction);
    assert!(!bot.c.spot_flag());
    bot.step(OUT, &[member(30, 1, 120.0, 1), member(32, 7, 90.0, 1)]);
    assert!(!bot.c.spot_flag());
}

#[test]
fn front_in_nest_skips_the_tick_and_arms_a_half_turn() {
    let mut bot = Bot::released(1, ControllerVariant::REFERENCE);
    let first = bot.step(OUT, &[]);
    assert_eq!(bot.state(), State::Explorer);
    assert_eq!(
        (first.wheels.left_cm_s, first.wheels.right_cm_s),
        (10.0, 10.0)
    );
    assert_eq!(
        first.range_and_bearing.payload,
        payload(1, State::Explorer, 0, 0)
    );
    assert_eq!(bot.c.steps(), 1);

    // Think still runs (the explorer hears a beacon and becomes a follower), but nothing is
    // acted: the old wheels and message persist and the step counter is frozen.
    let cmd = bot.step(FRONT_IN_NEST, &[end(50, 0, 80.0)]);
    assert_eq!(bot.state(), State::ChainFollowing);
    assert_eq!(cmd.report.values[0], f64::from(state_code::CHAIN_FOLLOWING));
    assert_eq!((cmd.wheels.left_cm_s, cmd.wheels.right_cm_s), (10.0, 10.0));
    assert_eq!(
        cmd.range_and_bearing.payload,
        first.range_and_bearing.payload
    );
    assert_eq!(bot.c.steps(), 1);
    assert_eq!(cmd.tick, 1);

    // The armed half turn runs on the next acted ticks, 20 of them, then the counter rests at 0.
    for k in 0..20 {
        let cmd = bot.step(OUT, &[end(50, 0, 80.0)]);
        assert_eq!(
            (cmd.wheels.left_cm_s, cmd.wheels.right_cm_s),
            (10.0, -10.0),
            "half-turn tick {k}"
        );
    }
    let cmd = bot.step(OUT, &[end(50, 0, 80.0)]);
    assert_eq!((cmd.wheels.left_cm_s, cmd.wheels.right_cm_s), (10.0, 10.0));
    assert_eq!(bot.c.half_turn, 0);
    assert_eq!(bot.c.steps(), 22);
}

#[test]
fn other_edges_skip_the_tick_without_a_half_turn() {
    for ground in [LEFT_IN_SPOT, RIGHT_IN_SPOT, LEFT_IN_NEST, RIGHT_IN_NEST] {
        let mut bot = Bot::released(1, ControllerVariant::REFERENCE);
        let first = bot.step(OUT, &[]);
        for _ in 0..3 {
            let cmd = bot.step(ground, &[]);
            assert_eq!(
                (cmd.wheels.left_cm_s, cmd.wheels.right_cm_s),
                (10.0, 10.0),
                "{ground:?}"
            );
            assert_eq!(
                cmd.range_and_bearing.payload,
                first.range_and_bearing.payload
            );
        }
        assert_eq!(bot.c.steps(), 1, "{ground:?}");
        assert_eq!(bot.c.half_turn, -1, "{ground:?}");
    }
}

#[test]
fn skipped_first_tick_keeps_the_idle_command() {
    let mut bot = Bot::new(1);
    let cmd = bot.step(FRONT_IN_NEST, &[]);
    assert_eq!((cmd.wheels.left_cm_s, cmd.wheels.right_cm_s), (0.0, 0.0));
    assert_eq!(
        cmd.range_and_bearing.payload,
        [0; range_and_bearing::PAYLOAD_BYTES]
    );
    assert_eq!(cmd.robot_id, 1);
}

#[test]
fn lost_follower_half_turns_the_first_time_only() {
    let mut bot = Bot::released(2, ControllerVariant::REFERENCE);
    bot.become_follower();
    bot.step(OUT, &[end(9, 0, 60.0)]);
    for _ in 0..20 {
        let cmd = bot.step(OUT, &[]);
        assert_eq!((cmd.wheels.left_cm_s, cmd.wheels.right_cm_s), (10.0, -10.0));
    }
    let cmd = bot.step(OUT, &[]);
    assert_eq!((cmd.wheels.left_cm_s, cmd.wheels.right_cm_s), (10.0, 10.0));
    // Found and lost again: the counter is 0, not -1, so it never re-arms.
    bot.step(OUT, &[end(9, 0, 60.0)]);
    let cmd = bot.step(OUT, &[]);
    assert_eq!((cmd.wheels.left_cm_s, cmd.wheels.right_cm_s), (10.0, 10.0));
    assert_eq!(bot.state(), State::ChainFollowing);
}

#[test]
fn robot_is_released_at_step_deployment_delay_times_id() {
    let mut bot = Bot::new(3);
    for tick in 0..150 {
        let cmd = bot.step(NEST, &[]);
        assert_eq!(
            (cmd.wheels.left_cm_s, cmd.wheels.right_cm_s),
            (0.0, 0.0),
            "tick {tick}"
        );
        assert_eq!(bot.state(), State::ExitNest);
        assert_eq!(
            cmd.range_and_bearing.payload,
            payload(3, State::ExitNest, 0, 0)
        );
    }
    let cmd = bot.step(NEST, &[]);
    assert_eq!((cmd.wheels.left_cm_s, cmd.wheels.right_cm_s), (10.0, 10.0));
}

#[test]
fn skipped_ticks_delay_the_release() {
    let mut bot = Bot::new(2);
    for tick in 0..110 {
        let ground = if tick < 100 && tick % 10 == 3 {
            RIGHT_IN_NEST
        } else {
            NEST
        };
        let cmd = bot.step(ground, &[]);
        assert_eq!(
            (cmd.wheels.left_cm_s, cmd.wheels.right_cm_s),
            (0.0, 0.0),
            "tick {tick}"
        );
    }
    assert_eq!(bot.c.steps(), 100);
    let cmd = bot.step(NEST, &[]);
    assert_eq!((cmd.wheels.left_cm_s, cmd.wheels.right_cm_s), (10.0, 10.0));
}

#[test]
fn in_spot_alone_becomes_spot_reached() {
    let mut bot = Bot::released(7, ControllerVariant::REFERENCE);
    bot.step(OUT, &[]);
    let cmd = bot.step(SPOT, &[end(12, 4, 100.0), end(13, 2, 60.0)]);
    assert_eq!(bot.state(), State::SpotReached);
    assert_eq!(bot.c.chain_id(), 3, "closest beacon's chain id + 1");
    assert_eq!(
        cmd.range_and_bearing.payload,
        payload(7, State::SpotReached, 3, 1)
    );
    assert_eq!((cmd.wheels.left_cm_s, cmd.wheels.right_cm_s), (0.0, 0.0));

    let mut other = Bot::released(8, ControllerVariant::REFERENCE);
    other.step(OUT, &[]);
    let already = message(state_code::SPOT_REACHED, 7, 3, 20.0, 1);
    other.step(SPOT, &[already]);
    assert_eq!(
        other.state(),
        State::Explorer,
        "someone is on the spot already"
    );

    let mut alone = Bot::released(9, ControllerVariant::REFERENCE);
    alone.step(OUT, &[]);
    alone.step(SPOT, &[]);
    assert_eq!(alone.c.chain_id(), 1, "no beacon: chain id 0 + 1");
}

#[test]
fn scanner_repulsion_steers_out_of_the_nest_and_in_exit_nest_only() {
    // A wall to the left on the long-range scanner: the repulsion points right.
    let mut f = frame(0, OUT, &[]);
    f.distance_scanner.long[0] = distance_scanner::Ray {
        angle: std::f64::consts::FRAC_PI_2,
        distance_cm: 30.0,
    };
    f.distance_scanner.long_len = 1;

    let mut explorer = Bot::released(1, ControllerVariant::REFERENCE);
    let cmd = explorer.step_frame(f);
    assert_eq!(explorer.state(), State::Explorer);
    assert!(
        cmd.wheels.left_cm_s > cmd.wheels.right_cm_s,
        "turns right, away from the wall"
    );

    // In the nest an exit-nest robot uses it too; a follower there becomes exit nest first.
    let mut in_nest = f;
    in_nest.motor_ground.values = NEST;
    let mut leaving = Bot::released(1, ControllerVariant::REFERENCE);
    let cmd = leaving.step_frame(in_nest);
    assert_eq!(leaving.state(), State::ExitNest);
    assert!(cmd.wheels.left_cm_s > cmd.wheels.right_cm_s);

    // A follower on a nest edge (neither out of nest nor exit nest) ignores it.
    let mut edge = f;
    edge.motor_ground.values = BACK_IN_NEST;
    edge.range_and_bearing.push(end(5, 0, 60.0));
    let mut follower = Bot::released(1, ControllerVariant::REFERENCE);
    follower.become_follower();
    let cmd = follower.step_frame(edge);
    assert_eq!(follower.state(), State::ChainFollowing);
    assert_eq!((cmd.wheels.left_cm_s, cmd.wheels.right_cm_s), (10.0, 10.0));
}

#[test]
fn exit_nest_follows_explorers_then_followers() {
    let explorer = range_and_bearing::Message {
        bearing: 0.5,
        ..message(state_code::EXPLORER, 20, 0, 80.0, 0)
    };
    let follower = range_and_bearing::Message {
        bearing: -0.5,
        ..message(state_code::CHAIN_FOLLOWING, 21, 0, 40.0, 0)
    };
    let mut a = Bot::released(1, ControllerVariant::REFERENCE);
    let to_explorer = a.step(NEST, &[follower, explorer]);
    assert!(
        to_explorer.wheels.right_cm_s > to_explorer.wheels.left_cm_s,
        "left, to the explorer"
    );
    let mut b = Bot::released(1, ControllerVariant::REFERENCE);
    let to_follower = b.step(NEST, &[follower]);
    assert!(
        to_follower.wheels.left_cm_s > to_follower.wheels.right_cm_s,
        "right, to the follower"
    );
    // Out of the nest but drawn by an explorer, it stays exit nest.
    let mut c = Bot::released(1, ControllerVariant::REFERENCE);
    c.step(OUT, &[explorer]);
    assert_eq!(c.state(), State::ExitNest);
}

#[test]
fn report_variant_steers_on_edges_instead_of_skipping() {
    let variant = ControllerVariant {
        steer_on_edges: true,
        ..ControllerVariant::REFERENCE
    };
    let params = ControllerParams::default();
    let turn_around = wheel_speeds(std::f64::consts::PI, &params);

    let mut bot = Bot::released(1, variant);
    bot.step(OUT, &[]);
    // Front on the nest floor: turn around; the tick is acted, the message is new.
    let cmd = bot.step(RIGHT_IN_NEST, &[end(50, 0, 80.0)]);
    assert_eq!(bot.state(), State::ChainFollowing);
    assert_eq!((cmd.wheels.left_cm_s, cmd.wheels.right_cm_s), turn_around);
    assert_eq!(
        cmd.range_and_bearing.payload,
        payload(1, State::ChainFollowing, 0, 0)
    );
    assert_eq!(bot.c.steps(), 2);
    // Left side on the nest floor: turn right; no half turn is armed.
    let cmd = bot.step(FRONT_IN_NEST, &[end(50, 0, 80.0)]);
    assert_eq!(
        (cmd.wheels.left_cm_s, cmd.wheels.right_cm_s),
        wheel_speeds(-std::f64::consts::FRAC_PI_2, &params)
    );
    assert_eq!(bot.c.half_turn, -1);
    // Back on the nest floor, front on the spot: straight on.
    for ground in [LEFT_IN_NEST, RIGHT_IN_SPOT] {
        let cmd = bot.step(ground, &[end(50, 0, 80.0)]);
        assert_eq!(
            (cmd.wheels.left_cm_s, cmd.wheels.right_cm_s),
            (10.0, 10.0),
            "{ground:?}"
        );
    }
    let cmd = bot.step(LEFT_IN_SPOT, &[end(50, 0, 80.0)]);
    assert_eq!((cmd.wheels.left_cm_s, cmd.wheels.right_cm_s), turn_around);
    assert_eq!(bot.c.steps(), 6);

    // A stopped robot stays stopped on an edge.
    let mut waiting = Bot::with(
        3,
        &ControllerParams {
            variant,
            ..ControllerParams::default()
        },
        1,
    );
    let cmd = waiting.step(RIGHT_IN_NEST, &[]);
    assert_eq!((cmd.wheels.left_cm_s, cmd.wheels.right_cm_s), (0.0, 0.0));
    assert_eq!(
        cmd.range_and_bearing.payload,
        payload(3, State::ExitNest, 0, 0)
    );
}

#[test]
fn report_variant_builds_short_range_vectors_from_short_readings() {
    // A short-range hit on the right; the long ray at the same index sees a wall on the left.
    let mut f = frame(0, OUT, &[]);
    f.distance_scanner.short[0] = distance_scanner::Ray {
        angle: -1.2,
        distance_cm: 8.0,
    };
    f.distance_scanner.long[0] = distance_scanner::Ray {
        angle: 1.2,
        distance_cm: -2.0,
    };
    f.distance_scanner.short_len = 1;
    f.distance_scanner.long_len = 1;

    let mut reference = Bot::released(1, ControllerVariant::REFERENCE);
    let cmd = reference.step_frame(f);
    assert!(
        cmd.wheels.left_cm_s > cmd.wheels.right_cm_s,
        "reference: away from the long ray, right"
    );

    let fixed = ControllerVariant {
        short_range_fixed: true,
        ..ControllerVariant::REFERENCE
    };
    let mut report = Bot::released(1, fixed);
    let cmd = report.step_frame(f);
    assert!(
        cmd.wheels.right_cm_s > cmd.wheels.left_cm_s,
        "fixed: away from the short hit, left"
    );
}

#[test]
fn report_variant_runs_the_whole_script() {
    let params = ControllerParams {
        variant: ControllerVariant::REPORT,
        deployment_delay: 1,
        t_ns: 5,
        p_chain_end: 0.3,
        ..ControllerParams::default()
    };
    let (reference, report) = (script(3, 400), script(3, 400));
    let a = run_script(
        &ControllerParams {
            variant: ControllerVariant::REFERENCE,
            ..params
        },
        &reference,
    );
    let b = run_script(&params, &report);
    assert_ne!(a, b, "the switches change what the robot does");
}

/// A pseudo-random but reproducible sensor history. It changes regime every 40 ticks (quiet
/// nest, open floor alone, floor among explorers and followers, along a chain, nest and spot
/// edges) so that a robot goes through most states: no beacon in the first quarter, so that it
/// explores first, and whole spots only in the last, since spot reached is for ever.
fn script(seed: u64, ticks: u64) -> Vec<SensorFrame> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let edges = [
        FRONT_IN_NEST,
        BACK_IN_NEST,
        LEFT_IN_NEST,
        RIGHT_IN_NEST,
        LEFT_IN_SPOT,
        RIGHT_IN_SPOT,
        FRONT_IN_SPOT,
        OUT,
    ];
    let walkers = [
        state_code::EXIT_NEST,
        state_code::EXPLORER,
        state_code::CHAIN_FOLLOWING,
    ];
    let anyone = [0u8, 1, 2, 2, 3, 3, 4, 5, 5, 7, 7];
    let mut regime = 0;
    (0..ticks)
        .map(|tick| {
            if tick % 40 == 0 {
                // No beacons in the first quarter, so that the robot explores first.
                let regimes = if tick * 4 < ticks { 3 } else { 5 };
                regime = rng.random_range(0..regimes);
            }
            let (ground, messages, states): ([f64; 4], u32, &[u8]) = match regime {
                0 => (NEST, 0, &[]),
                1 => (OUT, 0, &[]),
                2 => (OUT, rng.random_range(0..3), &walkers),
                3 => (OUT, rng.random_range(0..5), &anyone),
                _ => (
                    edges[rng.random_range(0..edges.len())],
                    rng.random_range(0..3),
                    &anyone,
                ),
            };
            let ground = if tick * 4 >= ticks * 3 && rng.random_range(0..10) == 0 {
                SPOT
            } else {
                ground
            };
            let mut f = frame(tick, ground, &[]);
            for _ in 0..messages {
                let mut m = message(
                    states[rng.random_range(0..states.len())],
                    rng.random_range(1..=50),
                    rng.random_range(0..6),
                    rng.random_range(5.0..150.0),
                    rng.random_range(0..2),
                );
                m.bearing = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
                f.range_and_bearing.push(m);
            }
            for p in f.proximity.sensors.iter_mut() {
                if rng.random_range(0..8) == 0 {
                    p.value = rng.random_range(0.0..1.0);
                }
            }
            let n = rng.random_range(0..=12);
            f.distance_scanner.short_len = n;
            f.distance_scanner.long_len = n;
            for k in 0..n as usize {
                let codes = [-2.0, -2.0, -1.0, rng.random_range(4.0..26.0)];
                f.distance_scanner.short[k] = distance_scanner::Ray {
                    angle: -3.0 + 0.5 * k as f64,
                    distance_cm: codes[rng.random_range(0..codes.len())],
                };
                let codes = [-2.0, -1.0, rng.random_range(12.0..142.0)];
                f.distance_scanner.long[k] = distance_scanner::Ray {
                    angle: -2.9 + 0.5 * k as f64,
                    distance_cm: codes[rng.random_range(0..codes.len())],
                };
            }
            f
        })
        .collect()
}

/// The commands of robot 4 through `frames`, each with the snapshot taken after its step.
fn run_script(
    params: &ControllerParams,
    frames: &[SensorFrame],
) -> Vec<(Command, [u8; SNAPSHOT_LEN])> {
    let mut c = ChainController::new(4, params, 2024);
    let mut out = Command::idle(4);
    frames
        .iter()
        .map(|f| {
            Controller::step_reporting(&mut c, f, &chain_report(), &mut out).unwrap();
            (out, c.snapshot())
        })
        .collect()
}

fn script_params() -> ControllerParams {
    ControllerParams {
        deployment_delay: 3,
        t_ns: 8,
        p_chain_end: 0.2,
        ..ControllerParams::default()
    }
}

fn same_bits(a: &Command, b: &Command) -> bool {
    a == b
        && a.wheels.left_cm_s.to_bits() == b.wheels.left_cm_s.to_bits()
        && a.wheels.right_cm_s.to_bits() == b.wheels.right_cm_s.to_bits()
}

#[test]
fn restored_controller_continues_with_bit_identical_commands() {
    let params = script_params();
    let frames = script(17, 800);
    let reference = run_script(&params, &frames);
    let visited: BTreeSet<u8> = reference
        .iter()
        .map(|(c, _)| c.report.values[0] as u8)
        .collect();
    assert_eq!(
        visited.len(),
        7,
        "the script should visit every state: {visited:?}"
    );

    for cut in [1usize, 137, 400, 799] {
        // Restore from the snapshot taken after tick cut - 1, as a runner would.
        let (mut out, snapshot) = reference[cut - 1];
        let mut c = ChainController::restore(4, &params, &snapshot).unwrap();
        for (t, f) in frames.iter().enumerate().skip(cut) {
            Controller::step_reporting(&mut c, f, &chain_report(), &mut out).unwrap();
            assert!(same_bits(&out, &reference[t].0), "cut {cut}, tick {t}");
        }
    }
}

#[test]
fn restore_into_a_fresh_command_block_gives_the_same_commands() {
    // A restarted agent's command block is idle, not the dead one's: skipped ticks must still
    // repeat the old wheels and message, which therefore live in the snapshot.
    let params = script_params();
    let frames = script(23, 300);
    let reference = run_script(&params, &frames);
    let cut = 150;
    let mut c = ChainController::restore(4, &params, &reference[cut - 1].1).unwrap();
    let mut out = Command::idle(4);
    for (t, f) in frames.iter().enumerate().skip(cut) {
        Controller::step_reporting(&mut c, f, &chain_report(), &mut out).unwrap();
        assert!(same_bits(&out, &reference[t].0), "tick {t}");
    }
}

#[test]
fn snapshot_round_trips_at_every_tick() {
    let params = script_params();
    let frames = script(5, 300);
    let mut c = ChainController::new(4, &params, 1);
    let mut out = Command::idle(4);
    for f in &frames {
        c.step(f, &mut out);
        assert_eq!(
            out.snapshot,
            protocol::SnapshotRef::NONE,
            "the runner's field"
        );
        let snapshot = c.snapshot();
        let restored = ChainController::restore(4, &params, &snapshot).unwrap();
        assert_eq!(restored.snapshot(), snapshot);
        assert_eq!(snapshot[128..], SNAPSHOT_FORMAT.to_le_bytes());
    }
}

/// The trait's snapshot is the inherent one, and restoring through the trait continues as
/// the inherent restore does.
#[test]
fn the_trait_snapshot_is_the_controllers_own() {
    let params = script_params();
    let frames = script(9, 200);
    let mut c = ChainController::new(4, &params, 2024);
    let mut out = Command::idle(4);
    let mut bytes = Vec::new();
    for f in &frames[..100] {
        Controller::step(&mut c, f, &mut out).unwrap();
    }
    Controller::snapshot(&c, &mut bytes).unwrap();
    assert_eq!(bytes[..], c.snapshot()[..]);
    let setup = Setup {
        robot: 4,
        params: &params,
        run_seed: 2024,
        lua: None,
    };
    let mut restored = <ChainController as Controller>::restore(&setup, &bytes).unwrap();
    let mut again = out;
    for f in &frames[100..] {
        c.step(f, &mut out);
        Controller::step(&mut restored, f, &mut again).unwrap();
        assert!(same_bits(&out, &again));
    }
    let e = <ChainController as Controller>::restore(&setup, &[])
        .err()
        .unwrap();
    assert!(e.to_string().contains("snapshot is empty"), "{e}");
}

#[test]
fn restore_refuses_malformed_snapshots() {
    let params = ControllerParams::default();
    let mut bot = Bot::released(6, ControllerVariant::REFERENCE);
    bot.become_chain_end(2);
    let good = bot.c.snapshot();
    assert!(ChainController::restore(6, &params, &good).is_ok());

    assert_eq!(
        ChainController::restore(6, &params, &[]).err(),
        Some(SnapshotError::Empty)
    );
    let mut foreign = good;
    foreign[128..].copy_from_slice(&9u32.to_le_bytes());
    assert_eq!(
        ChainController::restore(6, &params, &foreign).err(),
        Some(SnapshotError::Format {
            found: 9,
            expected: SNAPSHOT_FORMAT
        })
    );
    let malformed = |s: &[u8], id: u32| {
        matches!(
            ChainController::restore(id, &params, s),
            Err(SnapshotError::Malformed(_))
        )
    };
    assert!(malformed(&good, 7), "another robot's snapshot");
    assert!(malformed(&good[..SNAPSHOT_LEN - 1], 6));
    let mut long = good.to_vec();
    long.resize(10_000, 0);
    assert!(malformed(&long, 6));
    let corrupt = |at: usize, value: u8| {
        let mut s = good;
        s[at] = value;
        s
    };
    assert!(malformed(&corrupt(4, 6), 6), "attaching is never entered");
    assert!(malformed(&corrupt(4, 8), 6), "unknown state code");
    assert!(malformed(&corrupt(5, 0x08), 6), "unknown flag bit");
    assert!(malformed(&corrupt(9, 0x02), 6), "chain id above 256");
    assert!(
        malformed(&corrupt(12, 21), 6),
        "half turn beyond half_turn_ticks"
    );
    let mut nan_wheel = good;
    nan_wheel[40..48].copy_from_slice(&f64::NAN.to_le_bytes());
    assert!(malformed(&nan_wheel, 6), "wheel speed not finite");
    assert!(malformed(&corrupt(60, 1), 6), "message tail");
    assert!(malformed(&corrupt(104, 0), 6), "another stream");
    assert!(malformed(&corrupt(127, 1), 6), "word position beyond 2^68");
    assert!(malformed(&corrupt(7, 1), 6), "padding");
}

proptest! {
    #[test]
    fn restore_never_panics_on_random_bytes(
        bytes in prop::collection::vec(any::<u8>(), 0..400),
        format in prop_oneof![Just(Some(SNAPSHOT_FORMAT)), Just(None)],
        id in 0u32..64,
    ) {
        let mut snapshot = bytes;
        if let Some(f) = format {
            snapshot.resize(SNAPSHOT_LEN, 0);
            snapshot[128..].copy_from_slice(&f.to_le_bytes());
        }
        let _ = ChainController::restore(id, &ControllerParams::default(), &snapshot);
    }

    #[test]
    fn restore_never_panics_on_a_mutated_snapshot(
        at in 0usize..SNAPSHOT_LEN,
        value in any::<u8>(),
        ticks in 0usize..60,
    ) {
        let params = script_params();
        let commands = run_script(&params, &script(ticks as u64, ticks as u64 + 1));
        let mut snapshot = commands.last().unwrap().1;
        snapshot[at] = value;
        if let Ok(mut c) = ChainController::restore(4, &params, &snapshot) {
            // Whatever it accepted must run.
            let mut out = Command::idle(4);
            for f in script(99, 20) {
                c.step(&f, &mut out);
            }
        }
    }
}
