//! The study's metrics, updated every tick.
//!
//! Two completion criteria are tracked side by side, because the study's report promises
//! more than its code checked:
//!
//! * completion (the reference's): every target has a robot centre on it. Any solid body
//!   counts, failed inert ones included: the reference only looked at positions, and a
//!   robot that fails on a target still sits on it. Removed bodies are gone and do not.
//! * connected completion (the report's words): one connected component of the can-hear
//!   graph of chain robots reaches from the nest opening to every target. Its nodes are the
//!   alive robots whose last reported state is spot reached, chain end, member or junction
//!   (codes 1 to 4): a failed robot relays nothing, so it cannot be part of a chain that
//!   works. Two nodes are linked when each hears the other as RAB defines hearing (centre
//!   distance below the range, and the segment between their emitters clear of boxes that
//!   reach the emitters' height and of every third solid robot's body and gripper nub). A component
//!   reaches the opening when one of its robots is within hearing distance of the opening's
//!   centre (same range and line-of-sight test, with the opening as the other end).
//!
//! The graph is only built when it can matter: unless every target has a node on it, no
//! component can reach them all, and that check is a few comparisons per robot. Before
//! completion that is nearly every tick.
//!
//! `robots_in_chain` counts every set in_chain flag, failed robots' included: the flag means
//! "joined the chain at some point", which a later failure does not undo.

use protocol::state_code;

use crate::sim::arena::Arena;
use crate::sim::body::Body;
use crate::sim::geometry::{Point, RobotGrid};
use crate::sim::hearing::Hears;
use crate::sim::scenario::Scenario;

#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Metrics {
    /// First tick at which any robot centre is on a target.
    pub first_target_tick: Option<u64>,
    /// First tick at which every target holds a robot centre (the reference's criterion).
    pub completion_tick: Option<u64>,
    /// First tick at which one connected component of the can-hear graph of chain robots
    /// reaches from the nest opening to every target.
    pub connected_completion_tick: Option<u64>,
    /// Robots with the in_chain flag set, now.
    pub robots_in_chain: u32,
    /// The same, frozen at the completion tick.
    pub robots_in_chain_at_completion: Option<u32>,
    /// Which targets hold a robot centre now.
    pub targets_occupied: Vec<bool>,
    /// Whether the connected-completion condition holds now.
    pub connected_now: bool,
    /// Connected completion was reached and no longer holds: the chain that joined the nest
    /// to every target has come apart (a robot failed, left, or an explorer blocks a link).
    pub chain_broken: bool,
    /// Ids of robots that set their in_chain flag and have since failed.
    pub failed_in_chain: Vec<u32>,
    /// Every time the connected-completion condition stopped holding after it was first
    /// reached, in order: how long the chain took to connect again is the repair time.
    pub outages: Vec<Outage>,
}

/// A stretch of ticks during which a chain that had connected the nest to every target was
/// not connected.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Outage {
    /// The first tick without the connection.
    pub lost_tick: u64,
    /// The first tick with it again; `None` while (or if, by the run's end) it is not.
    pub regained_tick: Option<u64>,
}

impl Outage {
    /// Ticks from losing the connection to regaining it.
    pub fn repair_ticks(&self) -> Option<u64> {
        self.regained_tick.map(|r| r - self.lost_tick)
    }
}

/// Whether a reported state makes a robot a node of the chain graph.
pub fn is_chain_node(code: u8) -> bool {
    code == state_code::SPOT_REACHED || state_code::is_beacon(code)
}

/// Indices of the bodies that are chain-graph nodes: alive, in a chain state.
fn chain_nodes(bodies: &[Body], states: &[u8]) -> Vec<usize> {
    bodies
        .iter()
        .enumerate()
        .filter(|(i, b)| b.is_alive() && states.get(*i).copied().is_some_and(is_chain_node))
        .map(|(i, _)| i)
        .collect()
}

/// Links of the chain graph, as pairs of robot ids (smaller first, in id order), for
/// pictures and reports.
pub fn chain_links(
    scenario: &Scenario,
    arena: &Arena,
    bodies: &[Body],
    states: &[u8],
) -> Vec<(u32, u32)> {
    // The chain graph's links are range-and-bearing links: none without the device.
    let Some(hearing) = crate::devices::range_and_bearing::hearing(scenario, arena) else {
        return Vec::new();
    };
    let view = hearing.view(bodies);
    let nodes = chain_nodes(bodies, states);
    let mut links = Vec::new();
    for (k, &a) in nodes.iter().enumerate() {
        for &b in &nodes[k + 1..] {
            if view.hears(a, b) {
                links.push((bodies[a].id, bodies[b].id));
            }
        }
    }
    links
}

fn find(parent: &mut [usize], mut x: usize) -> usize {
    while parent[x] != x {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    x
}

pub struct MetricsTracker {
    metrics: Metrics,
    /// Target centres and squared radii.
    targets: Vec<([f64; 2], f64)>,
    opening: [f64; 2],
}

impl MetricsTracker {
    pub fn new(scenario: &Scenario) -> MetricsTracker {
        MetricsTracker {
            metrics: Metrics {
                targets_occupied: vec![false; scenario.targets.len()],
                ..Metrics::default()
            },
            targets: scenario
                .targets
                .iter()
                .map(|t| (t.centre, t.radius * t.radius))
                .collect(),
            opening: scenario.nest.opening,
        }
    }

    fn on_target(&self, t: usize, b: &Body) -> bool {
        let (c, r2) = self.targets[t];
        let (dx, dy) = (b.pose.x - c[0], b.pose.y - c[1]);
        dx * dx + dy * dy < r2
    }

    /// Folds in one tick: `bodies` as they are after the tick's motion, and `hearing` the
    /// tick's can-hear relation over them (the sensors' own, [`Rig`]'s, in a run).
    ///
    /// [`Rig`]: crate::devices::Rig
    pub fn update(
        &mut self,
        tick: u64,
        bodies: &[Body],
        states: &[u8],
        in_chain: &[bool],
        hearing: &dyn Hears,
    ) {
        for t in 0..self.targets.len() {
            let occupied = bodies.iter().any(|b| b.is_solid() && self.on_target(t, b));
            self.metrics.targets_occupied[t] = occupied;
        }
        let m = &mut self.metrics;
        let any = m.targets_occupied.iter().any(|&o| o);
        let all = m.targets_occupied.iter().all(|&o| o);
        if any && m.first_target_tick.is_none() {
            m.first_target_tick = Some(tick);
        }
        self.count_chain(bodies, in_chain);
        let m = &mut self.metrics;
        if all && m.completion_tick.is_none() {
            m.completion_tick = Some(tick);
            m.robots_in_chain_at_completion = Some(m.robots_in_chain);
        }

        let connected = self.connected(bodies, states, hearing);
        let m = &mut self.metrics;
        if m.connected_completion_tick.is_some() && connected != m.connected_now {
            if connected {
                if let Some(open) = m.outages.last_mut() {
                    open.regained_tick = Some(tick);
                }
            } else {
                m.outages.push(Outage {
                    lost_tick: tick,
                    regained_tick: None,
                });
            }
        }
        m.connected_now = connected;
        if connected && m.connected_completion_tick.is_none() {
            m.connected_completion_tick = Some(tick);
        }
        m.chain_broken = m.connected_completion_tick.is_some() && !connected;
    }

    /// Counts the set chain flags, and the failed robots among them, from `in_chain` as it is
    /// now: every tick, and once more for the controllers' answers to a run's last tick.
    pub fn count_chain(&mut self, bodies: &[Body], in_chain: &[bool]) {
        let m = &mut self.metrics;
        m.robots_in_chain = in_chain.iter().take(bodies.len()).filter(|&&c| c).count() as u32;
        m.failed_in_chain = bodies
            .iter()
            .zip(in_chain)
            .filter(|(b, c)| **c && !b.is_alive())
            .map(|(b, _)| b.id)
            .collect();
    }

    /// Whether one component of the chain graph hears the nest opening and holds a robot on
    /// every target.
    fn connected(&self, bodies: &[Body], states: &[u8], view: &dyn Hears) -> bool {
        let nodes = chain_nodes(bodies, states);
        // Which nodes sit on each target; a target with none rules the tick out at once.
        let mut on: Vec<Vec<usize>> = Vec::with_capacity(self.targets.len());
        for t in 0..self.targets.len() {
            let here: Vec<usize> = (0..nodes.len())
                .filter(|&k| self.on_target(t, &bodies[nodes[k]]))
                .collect();
            if here.is_empty() {
                return false;
            }
            on.push(here);
        }
        let mut parent: Vec<usize> = (0..nodes.len()).collect();
        // A pair already joined gains nothing from its own link: skip the test. The
        // components are the same whichever order the links come in, so only the pairs
        // close enough to hear each other are asked, through a grid of the hearing range:
        // asking all pairs grows with the square of the chain's nodes, where the rest of a
        // tick grows with the swarm.
        let join = |parent: &mut Vec<usize>, k: usize, l: usize| {
            let (rk, rl) = (find(parent, k), find(parent, l));
            if rk != rl && view.hears(nodes[k], nodes[l]) {
                parent[rk.max(rl)] = rk.min(rl);
            }
        };
        let range = view.range();
        let centres: Vec<Point> = nodes.iter().map(|&i| bodies[i].pose.centre()).collect();
        let bound = |f: fn(f64, f64) -> f64, init: f64| {
            centres.iter().fold(Point::new(init, init), |b, c| {
                Point::new(f(b.x, c.x), f(b.y, c.y))
            })
        };
        let (min, max) = (
            bound(f64::min, f64::INFINITY),
            bound(f64::max, f64::NEG_INFINITY),
        );
        let finite = [range, min.x, min.y, max.x, max.y]
            .iter()
            .all(|v| v.is_finite());
        if finite && range > 0.0 {
            let mut grid = RobotGrid::new(min, max, range);
            grid.clear(nodes.len());
            for (k, c) in centres.iter().enumerate() {
                grid.insert(k, c);
            }
            for (k, c) in centres.iter().enumerate() {
                grid.for_each_within(c, range, |l| {
                    if l > k {
                        join(&mut parent, k, l);
                    }
                });
            }
        } else {
            for k in 0..nodes.len() {
                for l in k + 1..nodes.len() {
                    join(&mut parent, k, l);
                }
            }
        }
        let opening = Point::from(self.opening);
        let mut tried = vec![false; nodes.len()];
        for (k, &node) in nodes.iter().enumerate() {
            let root = find(&mut parent, k);
            if tried[root] || !view.reaches(node, &opening) {
                continue;
            }
            tried[root] = true;
            if on
                .iter()
                .all(|here| here.iter().any(|&h| find(&mut parent, h) == root))
            {
                return true;
            }
        }
        false
    }

    pub fn metrics(&self) -> &Metrics {
        &self.metrics
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::body::{Liveness, Pose};
    use crate::sim::hearing::Hearing;
    use crate::sim::scenario::{BoxSpec, DEFAULT_SCENARIO_TOML};
    use protocol::state_code::*;

    fn rab_hearing(s: &Scenario, arena: &Arena) -> Hearing {
        crate::devices::range_and_bearing::hearing(s, arena).expect("the scenario has RAB")
    }

    fn rab_height(s: &Scenario) -> f64 {
        s.devices.range_and_bearing.as_ref().expect("RAB").height
    }

    fn scenario() -> Scenario {
        Scenario::from_toml_str(DEFAULT_SCENARIO_TOML, "test", &[]).unwrap()
    }

    /// One tick's update, with hearing decided from the bodies alone.
    fn update(
        m: &mut MetricsTracker,
        tick: u64,
        (s, arena): (&Scenario, &Arena),
        b: &[Body],
        states: &[u8],
        in_chain: &[bool],
    ) {
        let hearing = rab_hearing(s, arena);
        m.update(tick, b, states, in_chain, &hearing.view(b));
    }

    fn bodies(points: &[[f64; 2]]) -> Vec<Body> {
        points
            .iter()
            .enumerate()
            .map(|(i, p)| Body {
                id: i as u32 + 1,
                pose: Pose {
                    x: p[0],
                    y: p[1],
                    yaw: 0.0,
                },
                liveness: Liveness::Alive,
                failed_at: None,
            })
            .collect()
    }

    /// A one-target arena: floor 8 x 4, nest opening at (-3, 0), target at (3, 0), and a
    /// low box (below the emitters) between robots 4 and 5 of `line` that must not block.
    fn line_scenario() -> (Scenario, Arena) {
        let mut s = scenario();
        s.targets.truncate(1);
        s.targets[0].centre = [3.0, 0.0];
        s.nest.opening = [-3.0, 0.0];
        s.arena.min = [-4.0, -2.0];
        s.arena.max = [4.0, 2.0];
        s.arena.boxes = vec![BoxSpec {
            name: "low".into(),
            centre: [1.875, 0.0],
            size: [0.2, 0.2],
            yaw_deg: 0.0,
            height: 0.05,
            movable: false,
            mass: None,
        }];
        let arena = crate::sim::motion::test_arena(&s);
        (s, arena)
    }

    /// Robots at x = -2.5, -1.25, 0, 1.25, 2.5 + 0.45: links of 1.25 m (heard) and an end
    /// robot 0.1 m inside the target.
    fn line() -> Vec<Body> {
        bodies(&[
            [-2.5, 0.0],
            [-1.25, 0.0],
            [0.0, 0.3],
            [1.25, 0.0],
            [2.5, 0.0],
            [2.95, 0.0],
        ])
    }

    #[test]
    fn completion_counts_positions_and_freezes_robots_in_chain() {
        let mut s = scenario();
        // A radius whose square is exact, so the rim can be hit exactly.
        s.targets[0].radius = 0.5;
        let arena = crate::sim::motion::test_arena(&s);
        let mut m = MetricsTracker::new(&s);
        let mut b = bodies(&[[0.0, -3.0], [-3.5, -4.5 + 0.4999]]);
        let states = [EXPLORER, EXPLORER];
        update(&mut m, 1, (&s, &arena), &b, &states, &[true, false]);
        let got = m.metrics().clone();
        assert_eq!(got.first_target_tick, Some(1));
        assert_eq!(got.targets_occupied, vec![true, false, false, false, false]);
        assert_eq!(got.completion_tick, None);
        assert_eq!(got.robots_in_chain, 1);

        // The disc test is strict: exactly on the rim is off.
        b[1].pose.y = -4.0;
        update(&mut m, 2, (&s, &arena), &b, &states, &[true, false]);
        assert!(!m.metrics().targets_occupied[0]);
        assert_eq!(m.metrics().first_target_tick, Some(1));

        let centres: Vec<[f64; 2]> = s.targets.iter().map(|t| t.centre).collect();
        let mut b = bodies(&centres);
        // A failed inert robot still occupies its target; it does not count as alive.
        b[4].liveness = Liveness::FailedInert;
        let states = [SPOT_REACHED; 5];
        update(
            &mut m,
            3,
            (&s, &arena),
            &b,
            &states,
            &[true, true, false, true, true],
        );
        assert_eq!(m.metrics().completion_tick, Some(3));
        assert_eq!(m.metrics().robots_in_chain_at_completion, Some(4));
        assert_eq!(m.metrics().failed_in_chain, vec![5]);
        update(&mut m, 4, (&s, &arena), &b, &states, &[true; 5]);
        assert_eq!(m.metrics().completion_tick, Some(3));
        assert_eq!(m.metrics().robots_in_chain, 5);
        assert_eq!(m.metrics().robots_in_chain_at_completion, Some(4));

        // Removed bodies are gone.
        b[4].liveness = Liveness::Removed;
        update(&mut m, 5, (&s, &arena), &b, &states, &[true; 5]);
        assert!(!m.metrics().targets_occupied[4]);
    }

    /// A view's relation without its range bound: `connected` then asks every pair.
    struct Unbounded<'a>(&'a dyn Hears);

    impl Hears for Unbounded<'_> {
        fn hears(&self, a: usize, b: usize) -> bool {
            self.0.hears(a, b)
        }
        fn reaches(&self, a: usize, p: &Point) -> bool {
            self.0.reaches(a, p)
        }
    }

    /// The grid of the hearing range asks every pair that can hear: lines of chain robots
    /// jittered, cut and crowded give the answer all pairs give, connected or not.
    #[test]
    fn the_range_grid_decides_as_all_pairs_do() {
        let (s, arena) = line_scenario();
        let m = MetricsTracker::new(&s);
        let hearing = rab_hearing(&s, &arena);
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut yes, mut no) = (0, 0);
        for _ in 0..300 {
            let mut pts: Vec<[f64; 2]> = Vec::new();
            for p in line().iter().map(|b| [b.pose.x, b.pose.y]) {
                if next() < 0.9 {
                    pts.push([p[0] + 0.5 * (next() - 0.5), p[1] + 0.5 * (next() - 0.5)]);
                }
            }
            for _ in 0..(next() * 12.0) as usize {
                pts.push([7.0 * (next() - 0.5), 3.0 * (next() - 0.5)]);
            }
            let b = bodies(&pts);
            let states: Vec<u8> = (0..b.len())
                .map(|_| if next() < 0.85 { CHAIN_MEMBER } else { 0 })
                .collect();
            let view = hearing.view(&b);
            let grid = m.connected(&b, &states, &view);
            assert_eq!(grid, m.connected(&b, &states, &Unbounded(&view)), "{pts:?}");
            if grid {
                yes += 1;
            } else {
                no += 1;
            }
        }
        assert!(yes > 20 && no > 20, "{yes} connected, {no} not");
    }

    #[test]
    fn a_connected_line_completes_and_breaks() {
        let (s, arena) = line_scenario();
        let mut m = MetricsTracker::new(&s);
        let mut b = line();
        let mut states = [
            CHAIN_END,
            CHAIN_MEMBER,
            CHAIN_MEMBER,
            CHAIN_MEMBER,
            CHAIN_MEMBER,
            SPOT_REACHED,
        ];
        update(&mut m, 1, (&s, &arena), &b, &states, &[false; 6]);
        assert_eq!(m.metrics().completion_tick, Some(1));
        assert_eq!(m.metrics().connected_completion_tick, Some(1));
        assert!(m.metrics().connected_now && !m.metrics().chain_broken);

        // A middle robot that is not a chain state breaks the line (explorers are no nodes).
        states[2] = EXPLORER;
        update(&mut m, 2, (&s, &arena), &b, &states, &[false; 6]);
        assert!(!m.metrics().connected_now && m.metrics().chain_broken);
        assert_eq!(m.metrics().connected_completion_tick, Some(1));

        // Back in the chain but failed: failed robots relay nothing.
        states[2] = CHAIN_MEMBER;
        b[2].liveness = Liveness::FailedInert;
        update(&mut m, 3, (&s, &arena), &b, &states, &[false; 6]);
        assert!(m.metrics().chain_broken);

        b[2].liveness = Liveness::Alive;
        update(&mut m, 4, (&s, &arena), &b, &states, &[false; 6]);
        assert!(m.metrics().connected_now && !m.metrics().chain_broken);
        // One outage, from the tick the line broke to the tick it held again.
        let first = Outage {
            lost_tick: 2,
            regained_tick: Some(4),
        };
        assert_eq!(m.metrics().outages, vec![first]);
        assert_eq!(first.repair_ticks(), Some(2));

        // A second break stays open until the line is whole again.
        b[3].liveness = Liveness::Removed;
        update(&mut m, 7, (&s, &arena), &b, &states, &[false; 6]);
        update(&mut m, 8, (&s, &arena), &b, &states, &[false; 6]);
        let open = Outage {
            lost_tick: 7,
            regained_tick: None,
        };
        assert_eq!(m.metrics().outages, vec![first, open]);
        assert_eq!(open.repair_ticks(), None);
    }

    #[test]
    fn no_outage_before_the_first_connection() {
        let (s, arena) = line_scenario();
        let mut m = MetricsTracker::new(&s);
        let b = line();
        let mut states = [
            CHAIN_END,
            CHAIN_MEMBER,
            EXPLORER,
            CHAIN_MEMBER,
            CHAIN_MEMBER,
            SPOT_REACHED,
        ];
        update(&mut m, 1, (&s, &arena), &b, &states, &[false; 6]);
        states[2] = CHAIN_MEMBER;
        update(&mut m, 2, (&s, &arena), &b, &states, &[false; 6]);
        update(&mut m, 3, (&s, &arena), &b, &states, &[false; 6]);
        assert_eq!(m.metrics().connected_completion_tick, Some(2));
        assert!(m.metrics().outages.is_empty());
    }

    #[test]
    fn connected_completion_needs_the_nest_opening() {
        let (s, arena) = line_scenario();
        let mut m = MetricsTracker::new(&s);
        let mut b = line();
        // The first robot 1.5 m from the opening: the range test is strict.
        b[0].pose.x = -1.5;
        let states = [
            CHAIN_END,
            CHAIN_MEMBER,
            CHAIN_MEMBER,
            CHAIN_MEMBER,
            CHAIN_MEMBER,
            SPOT_REACHED,
        ];
        update(&mut m, 1, (&s, &arena), &b, &states, &[false; 6]);
        assert_eq!(m.metrics().completion_tick, Some(1));
        assert_eq!(m.metrics().connected_completion_tick, None);
    }

    fn both(hearing: &Hearing, b: &[Body], i: usize, j: usize) -> bool {
        let view = hearing.view(b);
        assert_eq!(view.hears(i, j), view.hears(j, i), "robots {i} {j}");
        view.hears(i, j)
    }

    #[test]
    fn third_robots_and_tall_boxes_occlude_low_boxes_do_not() {
        let (s, mut arena) = line_scenario();
        let mut b = line();
        let hearing = rab_hearing(&s, &arena);
        assert!(both(&hearing, &b, 0, 1));
        assert!(both(&hearing, &b, 3, 4), "over the low box");
        // A third robot (an explorer, not even a chain node) between 1 and 2.
        b.push(bodies(&[[-1.875, 0.05]])[0]);
        assert!(!both(&hearing, &b, 0, 1));
        // Its gripper nub alone: body just clear of the segment, nub across it.
        let r = s.robots.body_radius;
        b[6].pose = Pose {
            x: -1.875,
            y: r + 0.005,
            yaw: -std::f64::consts::FRAC_PI_2,
        };
        assert!(!both(&hearing, &b, 0, 1), "the nub blocks");
        b[6].pose.yaw = std::f64::consts::FRAC_PI_2;
        assert!(both(&hearing, &b, 0, 1), "nub turned away");
        // A removed body does not occlude.
        b[6].pose = Pose {
            x: -1.875,
            y: 0.0,
            yaw: 0.0,
        };
        b[6].liveness = Liveness::Removed;
        assert!(both(&hearing, &b, 0, 1));
        // A box just below the emitters does not block; one exactly as tall does (ARGoS
        // includes the bounds), and so does a taller one.
        arena.boxes[0].height = rab_height(&s) * (1.0 - 1e-12);
        assert!(both(&rab_hearing(&s, &arena), &b, 3, 4));
        arena.boxes[0].height = rab_height(&s);
        assert!(!both(&rab_hearing(&s, &arena), &b, 3, 4));
        arena.boxes[0].height = 0.5;
        assert!(!both(&rab_hearing(&s, &arena), &b, 3, 4));
        // Five links along the line, minus the one the tall box now blocks; the removed
        // robot is no node.
        assert_eq!(
            chain_links(&s, &arena, &b, &[CHAIN_END; 7]),
            vec![(1, 2), (2, 3), (3, 4), (5, 6)]
        );
    }

    /// A link in the chain graph is exactly a pair that exchanges RAB messages: checked
    /// against the sensors for crowds scattered over the whole arena, some robots failed
    /// (they still occlude) and some removed.
    #[test]
    fn links_are_exactly_the_pairs_the_rab_sensor_connects() {
        use crate::devices::Rig;
        use crate::sim::hearing::Hears as _;
        use protocol::{Command, CommandIssues, SensorFrame};
        let mut s = scenario();
        s.robots.placement_min = s.arena.min;
        s.robots.placement_max = s.arena.max;
        s.robots.count = 120;
        let arena = crate::sim::motion::test_arena(&s);
        let hearing = rab_hearing(&s, &arena);
        let mut pairs = 0;
        for seed in 0..4 {
            let mut b: Vec<Body> = crate::sim::placement::place(&s, &arena, seed)
                .unwrap()
                .into_iter()
                .enumerate()
                .map(|(i, pose)| Body {
                    id: i as u32 + 1,
                    pose,
                    liveness: Liveness::Alive,
                    failed_at: None,
                })
                .collect();
            for k in (0..b.len()).step_by(9) {
                b[k].liveness = Liveness::FailedInert;
            }
            for k in (4..b.len()).step_by(13) {
                b[k].liveness = Liveness::Removed;
            }
            let mut frames = vec![SensorFrame::EMPTY; b.len()];
            let view = hearing.view(&b);
            let mut rig = Rig::new(&s, b.len());
            let mut issues = CommandIssues::default();
            for (i, body) in b.iter().enumerate() {
                let mut cmd = Command::idle(body.id);
                cmd.range_and_bearing.payload[0] = i as u8 + 1;
                rig.models_mut().apply(i, &cmd, &mut issues);
            }
            rig.sense(1, &arena, &b, &mut frames);
            for i in 0..b.len() {
                if !b[i].is_alive() {
                    continue;
                }
                let heard: Vec<usize> = frames[i]
                    .range_and_bearing
                    .messages()
                    .iter()
                    .map(|r| r.data[0] as usize - 1)
                    .collect();
                for (j, other) in b.iter().enumerate() {
                    if j == i || !other.is_alive() {
                        continue;
                    }
                    let graph = view.hears(i, j);
                    let rel = b[j].pose.centre() - b[i].pose.centre();
                    assert!(
                        !rig.hears(i, j) || rel.dot(&rel).sqrt() < rig.range(),
                        "robots {} and {} hear beyond the rig's range",
                        i + 1,
                        j + 1
                    );
                    assert_eq!(
                        graph,
                        rig.hears(i, j),
                        "the rig's own, robots {} {}",
                        i + 1,
                        j + 1
                    );
                    assert_eq!(
                        graph,
                        heard.contains(&j),
                        "seed {seed}: robots {} and {}",
                        i + 1,
                        j + 1
                    );
                    pairs += usize::from(graph);
                }
            }
        }
        assert!(
            pairs > 500,
            "only {pairs} hearing pairs: the check saw too little"
        );
    }

    #[test]
    fn rotated_boxes_block_along_their_true_outline() {
        let s = scenario();
        let arena = crate::sim::motion::test_arena(&s);
        let hearing = rab_hearing(&s, &arena);
        // Through "obstacle north" (1.5 x 1.5 at 60 deg), 0.22 m deep, from two robots
        // outside it: blocked. (A robot inside a box would not be: ARGoS's engine never hits
        // a shape that contains the ray's start.)
        let b = bodies(&[[-0.95, 3.5], [0.45, 3.9]]);
        assert!(!hearing.view(&b).hears(0, 1));
        assert!(!hearing.view(&b).hears(1, 0));
        // Its top corner, turned by 60 deg, is at (-0.27, 4.0245); an axis-aligned box would
        // end at y = 3.75.
        let b = bodies(&[[-0.6, 4.0], [0.6, 4.0]]);
        assert!(!hearing.view(&b).hears(0, 1));
        let b = bodies(&[[-0.6, 4.05], [0.6, 4.05]]);
        assert!(hearing.view(&b).hears(0, 1));
    }
}
