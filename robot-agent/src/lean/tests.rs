//! Step-level tests of the lean controller on synthetic sensor frames.

use proptest::prelude::*;
use protocol::devices::range_and_bearing;
use protocol::{Command, ControllerParams, ControllerVariant, SensorFrame, state_code};

use super::message::{KEEPER, NEEDED};
use super::*;

const GREY: f64 = 0.898039275524663;
const OUT: [f64; 4] = [1.0; 4];
const NEST: [f64; 4] = [GREY; 4];
const SPOT: [f64; 4] = [0.0; 4];
/// 'Left in nest': sensors 2 and 3 (the back) grey.
const BACK_EDGE: [f64; 4] = [1.0, GREY, GREY, 1.0];

/// The chain study's report slots, as a run hands them to its controllers.
fn chain_report() -> protocol::ReportNames {
    world::experiment::ExperimentKind::Chain.report_names()
}

fn params() -> ControllerParams {
    ControllerParams {
        variant: ControllerVariant::LEAN,
        ..ControllerParams::default()
    }
}

fn reading(m: Message, range_cm: f64, bearing: f64) -> range_and_bearing::Message {
    range_and_bearing::Message {
        range_cm,
        bearing,
        data: m.encode(),
        _reserved: [0; 6],
    }
}

fn node(id: u8, state: u8, hop: u8, flags: u8, parent: u8) -> Message {
    Message {
        id,
        state,
        hop,
        flags,
        parent,
        target_hop: LOST,
    }
}

fn keeper(id: u8) -> Message {
    node(id, state_code::CHAIN_MEMBER, 0, KEEPER, 0)
}

fn beacon(id: u8, hop: u8, parent: u8) -> Message {
    node(id, state_code::CHAIN_END, hop, 0, parent)
}

fn explorer(id: u8) -> Message {
    Message {
        id,
        state: state_code::EXPLORER,
        hop: 0,
        flags: 0,
        parent: 0,
        target_hop: LOST,
    }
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

struct Bot {
    c: LeanController,
    out: Command,
    tick: u64,
}

impl Bot {
    fn with(id: u32, params: &ControllerParams) -> Bot {
        Bot {
            c: LeanController::new(id, params, 7),
            out: Command::idle(id),
            tick: 0,
        }
    }

    /// Released at once.
    fn released(id: u32) -> Bot {
        let mut p = params();
        p.lean.release_interval = 0;
        Bot::with(id, &p)
    }

    fn step(&mut self, ground: [f64; 4], rab: &[range_and_bearing::Message]) -> &Command {
        self.tick += 1;
        let f = frame(self.tick, ground, rab);
        Controller::step_reporting(&mut self.c, &f, &chain_report(), &mut self.out).unwrap();
        &self.out
    }

    fn sent(&self) -> Message {
        Message::decode(&self.out.range_and_bearing.payload)
    }
}

#[test]
fn waits_in_the_nest_until_its_release() {
    let mut p = params();
    p.lean.release_interval = 10;
    let mut b = Bot::with(3, &p);
    for _ in 0..30 {
        b.step(NEST, &[]);
        assert_eq!(b.c.wheels(), (0.0, 0.0));
    }
    b.step(NEST, &[]);
    assert_ne!(b.c.wheels(), (0.0, 0.0), "released at step 30");
    assert_eq!(b.c.role(), Role::Nest);
    assert_eq!(b.out.report.values[0], f64::from(state_code::EXIT_NEST));
}

#[test]
fn the_first_robot_out_becomes_the_keeper_and_steps_out_then_stops() {
    let mut b = Bot::released(5);
    b.step(NEST, &[]);
    b.step(OUT, &[]);
    assert_eq!(b.c.role(), Role::Keeper);
    assert!(b.c.in_chain());
    assert_eq!(b.sent().flags & KEEPER, KEEPER);
    assert_eq!(b.sent().hop, 0);
    // It walks on in the tick it came out and KEEPER_STEP_OUT_TICKS more.
    for _ in 0..=KEEPER_STEP_OUT_TICKS {
        assert_ne!(b.c.wheels(), (0.0, 0.0));
        b.step(OUT, &[]);
    }
    assert_eq!(b.c.wheels(), (0.0, 0.0));
    assert_eq!(b.c.role(), Role::Keeper);
}

#[test]
fn a_robot_that_hears_the_chain_leaves_the_nest_as_an_explorer() {
    let mut b = Bot::released(6);
    b.step(OUT, &[reading(keeper(1), 60.0, 0.0)]);
    assert_eq!(b.c.role(), Role::Explorer);
    assert!(!b.c.in_chain());
    assert_eq!(b.out.report.values[0], f64::from(state_code::EXPLORER));
}

#[test]
fn robots_in_the_nest_head_for_the_keeper_and_count_hops_to_it() {
    let mut b = Bot::released(6);
    b.step(NEST, &[reading(keeper(1), 100.0, 1.0)]);
    let (l, r) = b.c.wheels();
    assert!(r > l, "turns left, towards the keeper: {l} {r}");
    assert_eq!(b.sent().hop, 1);
    let guide = Message {
        hop: 1,
        ..node(9, state_code::EXIT_NEST, 1, 0, 0)
    };
    b.step(NEST, &[reading(guide, 100.0, -1.0)]);
    assert_eq!(b.sent().hop, 2);
    let (l, r) = b.c.wheels();
    assert!(l > r, "turns right, towards its guide: {l} {r}");
    b.step(NEST, &[]);
    assert_eq!(b.sent().hop, LOST);
}

/// An explorer that has walked out its countdown at the network's edge joins, counts one hop
/// more than the beacon it hears and names it as its parent.
#[test]
fn an_explorer_joins_only_at_the_edge_and_off_the_nest() {
    let mut p = params();
    p.lean.release_interval = 0;
    p.lean.explore_ticks = 0;
    p.lean.join_probability = 1.0;
    p.lean.crowding = 0.0;
    let edge = [reading(beacon(4, 3, 2), 140.0, 0.0)];

    let mut b = Bot::with(6, &p);
    b.step(OUT, &[reading(keeper(1), 60.0, 0.0)]);
    assert_eq!(b.c.role(), Role::Explorer);
    // Too close to a chain robot: no.
    b.step(OUT, &[reading(beacon(4, 3, 2), 120.0, 0.0)]);
    assert_eq!(b.c.role(), Role::Explorer);
    // No chain heard: no.
    b.step(OUT, &[reading(explorer(8), 50.0, 0.0)]);
    assert_eq!(b.c.role(), Role::Explorer);
    // Only a cut-off chain: no.
    b.step(OUT, &[reading(beacon(4, LOST, 0), 140.0, 0.0)]);
    assert_eq!(b.c.role(), Role::Explorer);
    // At the edge: yes.
    b.step(OUT, &edge);
    assert_eq!(b.c.role(), Role::Beacon);
    assert!(b.c.in_chain());
    assert_eq!((b.c.hop(), b.c.parent()), (4, 4));
    assert_eq!(b.out.report.values[1], 1.0);
    assert_eq!(b.out.report.values[0], f64::from(state_code::CHAIN_END));
    assert_eq!(b.c.wheels(), (0.0, 0.0));
}

#[test]
fn the_crowding_factor_lowers_the_join_probability() {
    // With crowding 1 and only chain robots heard, nodes / (messages + 1) = 2 / 3.
    let mut p = params();
    p.lean.release_interval = 0;
    p.lean.explore_ticks = 0;
    p.lean.join_probability = 1.0;
    let far = [
        reading(beacon(4, 3, 2), 140.0, 0.0),
        reading(beacon(5, 3, 2), 145.0, 1.0),
    ];
    let mut joined = 0;
    for id in 10..110u32 {
        let mut b = Bot::with(id, &p);
        b.step(OUT, &[reading(keeper(1), 60.0, 0.0)]);
        b.step(OUT, &far);
        joined += u32::from(b.c.role() == Role::Beacon);
    }
    assert!(
        (15..55).contains(&joined),
        "about a third of 100 join: {joined}"
    );
}

#[test]
fn an_explorer_on_a_free_target_holds_it_and_not_an_occupied_one() {
    let mut b = Bot::released(6);
    b.step(OUT, &[reading(keeper(1), 60.0, 0.0)]);
    let holder = node(9, state_code::SPOT_REACHED, 5, NEEDED, 3);
    b.step(SPOT, &[reading(holder, 40.0, 0.0)]);
    assert_eq!(b.c.role(), Role::Explorer);
    b.step(SPOT, &[reading(beacon(3, 4, 2), 100.0, 0.0)]);
    assert_eq!(b.c.role(), Role::TargetHolder);
    assert_eq!(b.out.report.values[0], f64::from(state_code::SPOT_REACHED));
    assert!(
        !b.c.in_chain(),
        "a holder is not counted in chain, as in the study"
    );
    assert!(b.c.needed());
    assert_eq!((b.c.hop(), b.c.parent()), (5, 3));
    assert_eq!(b.sent().flags & NEEDED, NEEDED);
    assert_eq!(b.sent().target_hop, 0);
}

fn beacon_bot(p: &ControllerParams) -> Bot {
    let mut p = *p;
    p.lean.release_interval = 0;
    p.lean.explore_ticks = 0;
    p.lean.join_probability = 1.0;
    p.lean.crowding = 0.0;
    let mut b = Bot::with(6, &p);
    b.step(OUT, &[reading(keeper(1), 60.0, 0.0)]);
    b.step(OUT, &[reading(beacon(4, 3, 2), 140.0, 0.0)]);
    assert_eq!(b.c.role(), Role::Beacon);
    b
}

#[test]
fn a_tail_that_leads_nowhere_leaves_after_prune_ticks() {
    let mut p = params();
    p.lean.prune_ticks = 20;
    let mut b = beacon_bot(&p);
    let parent = reading(beacon(4, 3, 2), 140.0, 0.0);
    for _ in 0..20 {
        b.step(OUT, &[parent]);
        assert_eq!(b.c.role(), Role::Beacon);
    }
    b.step(OUT, &[parent]);
    assert_eq!(b.c.role(), Role::Explorer);
    assert!(!b.c.in_chain());
    assert_eq!(b.out.report.values[1], 0.0);
}

#[test]
fn a_beacon_with_a_child_or_leading_to_a_target_stays() {
    let mut p = params();
    p.lean.prune_ticks = 5;
    let mut b = beacon_bot(&p);
    let parent = reading(beacon(4, 3, 2), 140.0, 0.0);
    let child = reading(beacon(12, 5, 6), 140.0, 3.0);
    for _ in 0..50 {
        b.step(OUT, &[parent, child]);
    }
    assert_eq!(b.c.role(), Role::Beacon);
    assert_eq!(
        b.out.report.values[0],
        f64::from(state_code::CHAIN_MEMBER),
        "not a tail"
    );
    let holder = reading(node(13, state_code::SPOT_REACHED, 5, NEEDED, 6), 90.0, 3.0);
    for _ in 0..50 {
        b.step(OUT, &[parent, holder]);
    }
    assert_eq!(b.c.role(), Role::Beacon);
    assert!(b.c.needed());
    assert_eq!(b.sent().flags & NEEDED, NEEDED, "relayed inward");
}

/// The inward side of a gap: a beacon that led to a target and no longer does (its child
/// died) waits `kept_prune_ticks`, for a bridge to close the gap, not `prune_ticks`.
#[test]
fn a_tail_that_once_led_to_a_target_waits_kept_prune_ticks() {
    let mut p = params();
    p.lean.prune_ticks = 5;
    p.lean.kept_prune_ticks = 40;
    let mut b = beacon_bot(&p);
    let parent = reading(beacon(4, 3, 2), 140.0, 0.0);
    let holder = reading(node(13, state_code::SPOT_REACHED, 5, NEEDED, 6), 90.0, 3.0);
    b.step(OUT, &[parent, holder]);
    assert!(b.c.needed());
    // One tick to learn it is no longer needed, then 40 of patience.
    for _ in 0..41 {
        b.step(OUT, &[parent]);
        assert_eq!(b.c.role(), Role::Beacon);
    }
    b.step(OUT, &[parent]);
    assert_eq!(b.c.role(), Role::Explorer);
    // Back as a beacon that never led anywhere, it waits prune_ticks again.
    let mut b = beacon_bot(&p);
    for _ in 0..5 {
        b.step(OUT, &[parent]);
    }
    b.step(OUT, &[parent]);
    assert_eq!(b.c.role(), Role::Explorer);
    // A snapshot keeps the difference.
    let mut b = beacon_bot(&p);
    b.step(OUT, &[parent, holder]);
    for _ in 0..20 {
        b.step(OUT, &[parent]);
    }
    let s = b.c.snapshot();
    let mut r = LeanController::restore(6, &b.c.params, &s).unwrap();
    assert_eq!(r.snapshot(), s);
    let mut out = Command::idle(6);
    for t in 0..20 {
        r.step(&frame(100 + t, OUT, &[parent]), &mut out);
        assert_eq!(r.role(), Role::Beacon);
    }
}

/// Cut off from the keeper, hop counts run up to `lost_hop` and then say LOST; heard again,
/// they heal at once.
#[test]
fn hop_counts_go_lost_when_cut_off_and_heal() {
    let mut p = params();
    p.lean.prune_ticks = 10_000;
    p.lean.lost_hop = 10;
    let mut b = beacon_bot(&p);
    let mut hop = 4u8;
    let mut counted = 0;
    while hop != LOST {
        // A neighbour cut off too, that counts from us as we count from it: a loop.
        let other = reading(beacon(8, hop, 6), 100.0, 0.0);
        b.step(OUT, &[other]);
        hop = b.c.hop();
        counted += 1;
        assert!(counted < 20, "never said LOST");
    }
    assert_eq!(b.c.parent(), 0);
    b.step(OUT, &[reading(beacon(4, 3, 2), 140.0, 0.0)]);
    assert_eq!((b.c.hop(), b.c.parent()), (4, 4));
}

#[test]
fn the_parent_is_kept_among_equal_counts() {
    let mut b = beacon_bot(&params());
    let a = reading(beacon(4, 3, 2), 140.0, 0.0);
    let c = reading(beacon(7, 3, 2), 100.0, 1.0);
    b.step(OUT, &[a, c]);
    assert_eq!(b.c.parent(), 4, "kept, though 7 is closer");
    b.step(OUT, &[c]);
    assert_eq!(b.c.parent(), 7);
    b.step(OUT, &[reading(beacon(9, 1, 2), 140.0, 0.0), c]);
    assert_eq!((b.c.parent(), b.c.hop()), (9, 2), "a lower count wins");
}

#[test]
fn the_reserve_waits_by_the_keeper_and_takes_over_when_it_falls_silent() {
    let mut p = params();
    p.lean.release_interval = 0;
    p.lean.reserve_robot = 2;
    p.lean.keeper_patience = 10;
    let mut b = Bot::with(2, &p);
    let k = reading(keeper(1), 80.0, 0.0);
    b.step(NEST, &[k]);
    assert_eq!(b.c.role(), Role::Reserve);
    assert_eq!(b.c.wheels(), (0.0, 0.0));
    // While patient it looks for the keeper inside the nest, and turns back at its edge.
    for _ in 0..5 {
        b.step(NEST, &[]);
        assert_eq!(b.c.role(), Role::Nest);
    }
    b.step(BACK_EDGE, &[]);
    let (l, r) = b.c.wheels();
    assert!(
        (l + r).abs() < 1e-9,
        "turns on the spot at the edge: {l} {r}"
    );
    for _ in 0..5 {
        b.step(NEST, &[]);
    }
    b.step(OUT, &[]);
    assert_eq!(
        b.c.role(),
        Role::Keeper,
        "after keeper_patience silent ticks it takes over"
    );
}

/// 'Front in nest': sensors 1 and 2 (the left side) grey.
const LEFT_EDGE: [f64; 4] = [GREY, GREY, 1.0, 1.0];

#[test]
fn a_reserve_heads_back_to_the_nest_floor_and_wholly_out_explores_until_it_is_back() {
    let mut p = params();
    p.lean.release_interval = 0;
    p.lean.reserve_robot = 2;
    p.lean.keeper_patience = 0;
    let mut b = Bot::with(2, &p);
    for _ in 0..50 {
        b.step(NEST, &[]);
    }
    let chain = [reading(beacon(4, 2, 1), 140.0, 0.0)];
    b.step(LEFT_EDGE, &chain);
    let (l, r) = b.c.wheels();
    assert!(r > l, "turns left, to the nest floor on its left: {l} {r}");
    assert_eq!(b.c.role(), Role::Nest);
    b.step(OUT, &chain);
    assert_eq!(
        b.c.role(),
        Role::Explorer,
        "wholly out, it cannot tell where the nest is"
    );
    b.step(NEST, &[]);
    assert_eq!(b.c.role(), Role::Nest);
    b.step(NEST, &[reading(keeper(1), 80.0, 0.0)]);
    assert_eq!(b.c.role(), Role::Reserve, "back at its post");
}

#[test]
fn a_robot_that_heard_of_the_keeper_lately_comes_out_as_an_explorer_not_a_second_keeper() {
    let mut p = params();
    p.lean.release_interval = 0;
    p.lean.keeper_patience = 10;
    let guide = node(9, state_code::EXIT_NEST, 3, 0, 0);
    // The role of a robot that hears a guide in the nest, then `silent` ticks of nothing,
    // then comes out: its silence is `silent + 1` in the tick it comes out.
    let out_after = |silent: usize| {
        let mut b = Bot::with(6, &p);
        b.step(NEST, &[reading(guide, 100.0, 0.0)]);
        for _ in 0..silent {
            b.step(NEST, &[]);
        }
        b.step(OUT, &[]);
        b.c.role()
    };
    assert_eq!(
        out_after(9),
        Role::Explorer,
        "it heard a robot counting hops to the keeper 10 ticks ago: the keeper is out there, unheard"
    );
    assert_eq!(
        out_after(10),
        Role::Keeper,
        "silent for longer than keeper_patience"
    );
}

#[test]
fn on_the_nest_edge_an_explorer_steers_out_around_what_blocks_it() {
    let mut b = Bot::released(6);
    b.step(OUT, &[reading(keeper(1), 60.0, 0.0)]);
    assert_eq!(b.c.role(), Role::Explorer);
    b.step(BACK_EDGE, &[]);
    assert_eq!(
        b.c.wheels().0,
        b.c.wheels().1,
        "nothing ahead: straight out"
    );
    // A robot just ahead and to the left (the first proximity sensors face 7.5 and 22.5
    // degrees): the explorer turns right instead of pushing into it.
    b.tick += 1;
    let mut f = frame(b.tick, BACK_EDGE, &[]);
    f.proximity.sensors[0].value = 0.9;
    f.proximity.sensors[1].value = 0.9;
    b.c.step(&f, &mut b.out);
    let (l, r) = b.c.wheels();
    assert!(l > r, "turns right: {l} {r}");
}

#[test]
fn messages_round_trip_and_the_rest_of_the_payload_is_zero() {
    let m = Message {
        id: 17,
        state: state_code::CHAIN_MEMBER,
        hop: 9,
        flags: NEEDED | KEEPER,
        parent: 4,
        target_hop: 3,
    };
    let b = m.encode();
    assert_eq!(b.len(), range_and_bearing::PAYLOAD_BYTES);
    assert_eq!(Message::decode(&b), m);
    assert!(b[6..].iter().all(|&x| x == 0));
}

#[test]
fn selected_by_the_variant_switch() {
    use crate::chain_formation::ChainVariant;
    use crate::{ChainFormation, Setup};
    let f = frame(1, NEST, &[]);
    let mut out = Command::idle(1);
    let lean_params = params();
    let setup = |params| Setup {
        robot: 1,
        params,
        run_seed: 3,
        lua: None,
    };
    let mut lean = <ChainFormation as Controller>::new(&setup(&lean_params)).unwrap();
    assert!(matches!(lean.controller, ChainVariant::Lean(_)));
    Controller::step(&mut lean, &f, &mut out).unwrap();
    let mut snapshot = Vec::new();
    Controller::snapshot(&lean, &mut snapshot).unwrap();
    assert_eq!(snapshot.len(), LEAN_SNAPSHOT_LEN);
    let study_params = ControllerParams::default();
    let study = <ChainFormation as Controller>::new(&setup(&study_params)).unwrap();
    assert!(matches!(study.controller, ChainVariant::Study(_)));
    // Neither restores from the other's snapshot.
    let e = <ChainFormation as Controller>::restore(&setup(&study_params), &snapshot).unwrap_err();
    assert!(e.to_string().contains("snapshot"), "{e}");
    let mut theirs = Vec::new();
    Controller::snapshot(&study, &mut theirs).unwrap();
    let e = LeanController::restore(1, &lean_params, &theirs).unwrap_err();
    assert!(matches!(e, SnapshotError::Format { .. }), "{e}");
}

/// A restored controller continues bit for bit: every later command is the same.
#[test]
fn snapshot_and_restore_continue_bit_for_bit() {
    let p = ControllerParams {
        lean: protocol::LeanParams {
            release_interval: 0,
            explore_ticks: 3,
            join_probability: 0.5,
            prune_ticks: 7,
            ..params().lean
        },
        ..params()
    };
    let script: Vec<SensorFrame> = (1..400u64)
        .map(|t| {
            let ground = match t % 50 {
                0..=4 => NEST,
                5..=44 => OUT,
                _ => SPOT,
            };
            let mut rab = vec![reading(keeper(1), 60.0 + (t % 7) as f64, 0.3)];
            if t % 3 == 0 {
                rab.push(reading(
                    beacon(4, (t % 5) as u8 + 1, 1),
                    135.0 + (t % 13) as f64,
                    -0.4,
                ));
            }
            if t % 11 == 0 {
                rab.push(reading(beacon(9, 3, 6), 120.0, 2.0));
            }
            frame(t, ground, &rab)
        })
        .collect();
    let mut a = LeanController::new(6, &p, 11);
    let mut out_a = Command::idle(6);
    for (k, f) in script.iter().enumerate() {
        a.step(f, &mut out_a);
        let mut b = LeanController::restore(6, &p, &a.snapshot()).expect("own snapshot");
        let mut out_b = Command::idle(6);
        let (mut a2, mut out_a2) = (a.clone(), out_a);
        for g in script.iter().skip(k + 1).take(20) {
            a2.step(g, &mut out_a2);
            b.step(g, &mut out_b);
            assert_eq!(
                out_a2.range_and_bearing.payload,
                out_b.range_and_bearing.payload
            );
            assert_eq!(
                (
                    out_a2.wheels.left_cm_s.to_bits(),
                    out_a2.wheels.right_cm_s.to_bits()
                ),
                (
                    out_b.wheels.left_cm_s.to_bits(),
                    out_b.wheels.right_cm_s.to_bits()
                )
            );
            assert_eq!(a2.snapshot(), b.snapshot());
        }
    }
}

#[test]
fn snapshots_of_others_are_refused_with_the_reason() {
    let mut b = Bot::released(6);
    b.step(NEST, &[]);
    let s = b.c.snapshot();
    let e = LeanController::restore(7, &params(), &s).unwrap_err();
    assert!(e.to_string().contains("written by robot 6"), "{e}");
    assert_eq!(
        LeanController::restore(6, &params(), &[]).unwrap_err(),
        SnapshotError::Empty
    );
    let e = LeanController::restore(6, &params(), &s[..100]).unwrap_err();
    assert!(e.to_string().contains("length 100"), "{e}");
    let mut bad = s;
    bad[8] = 99;
    let e = LeanController::restore(6, &params(), &bad).unwrap_err();
    assert!(e.to_string().contains("role code 99"), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Whatever bytes come back from shared memory: refused, or accepted as exactly those
    /// bytes, never a panic.
    #[test]
    fn arbitrary_snapshots_never_panic(bytes in proptest::collection::vec(any::<u8>(), LEAN_SNAPSHOT_LEN),
                                       honest in any::<bool>()) {
        let mut s: [u8; LEAN_SNAPSHOT_LEN] = bytes.try_into().unwrap();
        if honest {
            let own = LeanController::new(6, &params(), 1).snapshot();
            s[0..8].copy_from_slice(&own[0..8]);
            s[72..128].copy_from_slice(&own[72..128]);
        }
        if let Ok(c) = LeanController::restore(6, &params(), &s) {
            prop_assert_eq!(c.snapshot().to_vec(), s.to_vec());
        }
    }
}

fn holder_chain_beacon(id: u8, target_hop: u8) -> Message {
    Message {
        target_hop,
        ..beacon(id, LOST, 0)
    }
}

#[test]
fn an_explorer_between_the_keepers_chain_and_a_holders_links_them_at_once() {
    let mut p = params();
    p.lean.release_interval = 0;
    p.lean.join_probability = 0.0;
    let both = [
        reading(beacon(4, 3, 2), 110.0, 0.0),
        reading(holder_chain_beacon(5, 2), 120.0, 3.0),
    ];
    let mut b = Bot::with(6, &p);
    b.step(OUT, &[reading(keeper(1), 60.0, 0.0)]);
    assert_eq!(b.c.role(), Role::Explorer);
    // Either chain alone: the edge rule, which never joins at join probability 0.
    b.step(OUT, &both[..1]);
    b.step(OUT, &both[1..]);
    assert_eq!(b.c.role(), Role::Explorer);
    // Both: a beacon at once, though within d_chain of them and still in its explore ticks.
    b.step(OUT, &both);
    assert_eq!(b.c.role(), Role::Beacon);
    assert_eq!((b.c.hop(), b.c.parent()), (4, 4));
    assert_eq!(b.sent().target_hop, 3);

    p.lean.bridge = 0;
    let mut b = Bot::with(6, &p);
    b.step(OUT, &[reading(keeper(1), 60.0, 0.0)]);
    b.step(OUT, &both);
    assert_eq!(b.c.role(), Role::Explorer, "the rule switched off");
}

#[test]
fn an_explorer_next_to_a_chain_robot_does_not_bridge() {
    let mut p = params();
    p.lean.release_interval = 0;
    p.lean.join_probability = 0.0;
    p.lean.bridge_clearance = 100.0;
    let near = [
        reading(beacon(4, 3, 2), 60.0, 0.0),
        reading(holder_chain_beacon(5, 2), 120.0, 3.0),
    ];
    let mut b = Bot::with(6, &p);
    b.step(OUT, &[reading(keeper(1), 60.0, 0.0)]);
    b.step(OUT, &near);
    assert_eq!(
        b.c.role(),
        Role::Explorer,
        "a beacon 60 cm away, within bridge_clearance"
    );

    p.lean.bridge_clearance = 0.0;
    let mut b = Bot::with(6, &p);
    b.step(OUT, &[reading(keeper(1), 60.0, 0.0)]);
    b.step(OUT, &near);
    assert_eq!(b.c.role(), Role::Beacon, "clearance 0: wherever it is");
}

#[test]
fn a_tip_of_a_holders_own_chain_waits_holder_prune_ticks() {
    let mut p = params();
    p.lean.prune_ticks = 5;
    p.lean.holder_prune_ticks = 30;
    let mut b = beacon_bot(&p);
    let holder = reading(
        Message {
            target_hop: 0,
            ..node(9, state_code::SPOT_REACHED, LOST, 0, 0)
        },
        100.0,
        0.0,
    );
    for _ in 0..30 {
        b.step(OUT, &[holder]);
        assert_eq!(b.c.role(), Role::Beacon);
        assert_eq!((b.c.hop(), b.sent().target_hop), (LOST, 1));
    }
    b.step(OUT, &[holder]);
    assert_eq!(b.c.role(), Role::Explorer);
}

#[test]
fn an_explorer_that_heard_the_keepers_network_lately_extends_a_holders_chain_towards_it() {
    let mut p = params();
    p.lean.release_interval = 0;
    p.lean.join_probability = 0.0;
    p.lean.bridge_memory = 10;
    let keepers = [reading(beacon(4, 3, 2), 140.0, 0.0)];
    let holders = [reading(holder_chain_beacon(5, 2), 140.0, 3.0)];
    let walk_from_keepers = |p: &ControllerParams, silent: usize| {
        let mut b = Bot::with(6, p);
        b.step(OUT, &[reading(keeper(1), 60.0, 0.0)]);
        b.step(OUT, &keepers);
        for _ in 0..silent {
            b.step(OUT, &[]);
        }
        b.step(OUT, &holders);
        b
    };
    let b = walk_from_keepers(&p, 9);
    assert_eq!(
        b.c.role(),
        Role::Beacon,
        "heard the keeper's side 10 ticks ago"
    );
    assert_eq!(b.sent().target_hop, 3);
    let b = walk_from_keepers(&p, 10);
    assert_eq!(b.c.role(), Role::Explorer, "11 ticks ago: forgotten");
    // The other way round: from a holder's chain to the keeper's network's edge.
    let mut b = Bot::with(6, &p);
    b.step(OUT, &[reading(keeper(1), 60.0, 0.0)]);
    for _ in 0..60 {
        b.step(OUT, &[]);
    }
    b.step(OUT, &holders);
    b.step(OUT, &keepers);
    assert_eq!(b.c.role(), Role::Beacon);
    assert_eq!((b.c.hop(), b.c.parent()), (4, 4));
    // Not within d_chain of the chain it would extend, and never with the rule off.
    let mut b = Bot::with(6, &p);
    b.step(OUT, &[reading(keeper(1), 60.0, 0.0)]);
    b.step(OUT, &keepers);
    b.step(OUT, &[reading(holder_chain_beacon(5, 2), 100.0, 3.0)]);
    assert_eq!(b.c.role(), Role::Explorer, "100 cm from the holder's chain");
    p.lean.bridge_memory = 0;
    assert_eq!(walk_from_keepers(&p, 0).c.role(), Role::Explorer);
}
