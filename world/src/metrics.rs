//! The study's metrics (SPEC section 5), updated every tick.
//!
//! OWNER: world-sim helper.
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

use crate::arena::Arena;
use crate::body::Body;
use crate::motion::BoxShape;
use crate::scenario::Scenario;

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
}

/// Whether a reported state makes a robot a node of the chain graph.
pub fn is_chain_node(code: u8) -> bool {
    code == state_code::SPOT_REACHED || state_code::is_beacon(code)
}

/// Who can hear whom, as RAB decides it: range and line of sight at the emitters' height.
pub struct Hearing {
    range: f64,
    radius: f64,
    gripper: f64,
    /// Only the boxes that reach the emitters' height (bounds included, as ARGoS's engine
    /// compares it): lower ones let messages pass over them.
    boxes: Vec<BoxShape>,
}

impl Hearing {
    pub fn new(scenario: &Scenario, arena: &Arena) -> Hearing {
        let h = scenario.rab.height;
        Hearing {
            range: scenario.rab.range,
            radius: scenario.robots.body_radius,
            gripper: scenario.robots.gripper_radius,
            boxes: arena
                .obstacles
                .iter()
                .filter(|o| o.height >= h)
                .map(BoxShape::new)
                .collect(),
        }
    }

    /// Whether a message sent from body `from`'s emitter reaches point `to`, with bodies
    /// `a` and `b` (the two ends) not counted as occluders.
    fn clear(&self, bodies: &[Body], from: [f64; 2], to: [f64; 2], a: usize, b: usize) -> bool {
        let d = (to[0] - from[0]).hypot(to[1] - from[1]);
        // NaN (a body with a non-finite pose) hears nothing.
        if d.is_nan() || d >= self.range {
            return false;
        }
        if self.boxes.iter().any(|bx| bx.segment_hits(from, to)) {
            return false;
        }
        let (lo_x, hi_x) = (from[0].min(to[0]), from[0].max(to[0]));
        let (lo_y, hi_y) = (from[1].min(to[1]), from[1].max(to[1]));
        let reach = self.radius + 2.0 * self.gripper;
        !bodies.iter().enumerate().any(|(j, body)| {
            if j == a || j == b || !body.is_solid() {
                return false;
            }
            let p = body.pose;
            // Cheap rejection: the body is nowhere near the segment's bounding box.
            if p.x + reach < lo_x || p.x - reach > hi_x || p.y + reach < lo_y || p.y - reach > hi_y
            {
                return false;
            }
            let nub = [
                p.x + self.radius * p.yaw.cos(),
                p.y + self.radius * p.yaw.sin(),
            ];
            segment_point_distance(from, to, [p.x, p.y]) < self.radius
                || segment_point_distance(from, to, nub) < self.gripper
        })
    }

    /// Whether robots `a` and `b` (indices into `bodies`) hear each other.
    pub fn can_hear(&self, bodies: &[Body], a: usize, b: usize) -> bool {
        let (pa, pb) = (bodies[a].pose, bodies[b].pose);
        a != b && self.clear(bodies, [pa.x, pa.y], [pb.x, pb.y], a, b)
    }

    /// Whether robot `a` is within hearing distance of point `p`.
    pub fn reaches(&self, bodies: &[Body], a: usize, p: [f64; 2]) -> bool {
        let pa = bodies[a].pose;
        self.clear(bodies, [pa.x, pa.y], p, a, a)
    }
}

/// Distance from `p` to the segment from `a` to `b`.
fn segment_point_distance(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
    let (px, py) = (p[0] - a[0], p[1] - a[1]);
    let len2 = ex * ex + ey * ey;
    let t = if len2 > 0.0 {
        ((px * ex + py * ey) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (px - t * ex).hypot(py - t * ey)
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
    let hearing = Hearing::new(scenario, arena);
    let nodes = chain_nodes(bodies, states);
    let mut links = Vec::new();
    for (k, &a) in nodes.iter().enumerate() {
        for &b in &nodes[k + 1..] {
            if hearing.can_hear(bodies, a, b) {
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
    scenario: Scenario,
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
            scenario: scenario.clone(),
        }
    }

    fn on_target(&self, t: usize, b: &Body) -> bool {
        let (c, r2) = self.targets[t];
        let (dx, dy) = (b.pose.x - c[0], b.pose.y - c[1]);
        dx * dx + dy * dy < r2
    }

    pub fn update(
        &mut self,
        tick: u64,
        arena: &Arena,
        bodies: &[Body],
        states: &[u8],
        in_chain: &[bool],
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
        m.robots_in_chain = in_chain.iter().take(bodies.len()).filter(|&&c| c).count() as u32;
        if all && m.completion_tick.is_none() {
            m.completion_tick = Some(tick);
            m.robots_in_chain_at_completion = Some(m.robots_in_chain);
        }
        m.failed_in_chain = bodies
            .iter()
            .zip(in_chain)
            .filter(|(b, c)| **c && !b.is_alive())
            .map(|(b, _)| b.id)
            .collect();

        let connected = self.connected(arena, bodies, states);
        let m = &mut self.metrics;
        m.connected_now = connected;
        if connected && m.connected_completion_tick.is_none() {
            m.connected_completion_tick = Some(tick);
        }
        m.chain_broken = m.connected_completion_tick.is_some() && !connected;
    }

    /// Whether one component of the chain graph hears the nest opening and holds a robot on
    /// every target.
    fn connected(&mut self, arena: &Arena, bodies: &[Body], states: &[u8]) -> bool {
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
        // Rebuilt rather than cached: boxes may be added mid-run, and this costs a sine and
        // cosine per box next to the hundreds of line-of-sight tests below.
        let hearing = Hearing::new(&self.scenario, arena);
        let mut parent: Vec<usize> = (0..nodes.len()).collect();
        for k in 0..nodes.len() {
            for l in k + 1..nodes.len() {
                if hearing.can_hear(bodies, nodes[k], nodes[l]) {
                    let (rk, rl) = (find(&mut parent, k), find(&mut parent, l));
                    if rk != rl {
                        parent[rk.max(rl)] = rk.min(rl);
                    }
                }
            }
        }
        let opening = self.opening;
        let mut tried = vec![false; nodes.len()];
        for (k, &node) in nodes.iter().enumerate() {
            let root = find(&mut parent, k);
            if tried[root] || !hearing.reaches(bodies, node, opening) {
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
    use crate::body::{Liveness, Pose};
    use crate::scenario::{BoxSpec, DEFAULT_SCENARIO_TOML};
    use protocol::state_code::*;

    fn scenario() -> Scenario {
        Scenario::from_toml_str(DEFAULT_SCENARIO_TOML, "test", &[]).unwrap()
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
        }];
        let arena = crate::motion::test_arena(&s);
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
        let arena = crate::motion::test_arena(&s);
        let mut m = MetricsTracker::new(&s);
        let mut b = bodies(&[[0.0, -3.0], [-3.5, -4.5 + 0.4999]]);
        let states = [EXPLORER, EXPLORER];
        m.update(1, &arena, &b, &states, &[true, false]);
        let got = m.metrics().clone();
        assert_eq!(got.first_target_tick, Some(1));
        assert_eq!(got.targets_occupied, vec![true, false, false, false, false]);
        assert_eq!(got.completion_tick, None);
        assert_eq!(got.robots_in_chain, 1);

        // The disc test is strict: exactly on the rim is off.
        b[1].pose.y = -4.0;
        m.update(2, &arena, &b, &states, &[true, false]);
        assert!(!m.metrics().targets_occupied[0]);
        assert_eq!(m.metrics().first_target_tick, Some(1));

        let centres: Vec<[f64; 2]> = s.targets.iter().map(|t| t.centre).collect();
        let mut b = bodies(&centres);
        // A failed inert robot still occupies its target; it does not count as alive.
        b[4].liveness = Liveness::FailedInert;
        let states = [SPOT_REACHED; 5];
        m.update(3, &arena, &b, &states, &[true, true, false, true, true]);
        assert_eq!(m.metrics().completion_tick, Some(3));
        assert_eq!(m.metrics().robots_in_chain_at_completion, Some(4));
        assert_eq!(m.metrics().failed_in_chain, vec![5]);
        m.update(4, &arena, &b, &states, &[true; 5]);
        assert_eq!(m.metrics().completion_tick, Some(3));
        assert_eq!(m.metrics().robots_in_chain, 5);
        assert_eq!(m.metrics().robots_in_chain_at_completion, Some(4));

        // Removed bodies are gone.
        b[4].liveness = Liveness::Removed;
        m.update(5, &arena, &b, &states, &[true; 5]);
        assert!(!m.metrics().targets_occupied[4]);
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
        m.update(1, &arena, &b, &states, &[false; 6]);
        assert_eq!(m.metrics().completion_tick, Some(1));
        assert_eq!(m.metrics().connected_completion_tick, Some(1));
        assert!(m.metrics().connected_now && !m.metrics().chain_broken);

        // A middle robot that is not a chain state breaks the line (explorers are no nodes).
        states[2] = EXPLORER;
        m.update(2, &arena, &b, &states, &[false; 6]);
        assert!(!m.metrics().connected_now && m.metrics().chain_broken);
        assert_eq!(m.metrics().connected_completion_tick, Some(1));

        // Back in the chain but failed: failed robots relay nothing.
        states[2] = CHAIN_MEMBER;
        b[2].liveness = Liveness::FailedInert;
        m.update(3, &arena, &b, &states, &[false; 6]);
        assert!(m.metrics().chain_broken);

        b[2].liveness = Liveness::Alive;
        m.update(4, &arena, &b, &states, &[false; 6]);
        assert!(m.metrics().connected_now && !m.metrics().chain_broken);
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
        m.update(1, &arena, &b, &states, &[false; 6]);
        assert_eq!(m.metrics().completion_tick, Some(1));
        assert_eq!(m.metrics().connected_completion_tick, None);
    }

    #[test]
    fn third_robots_and_tall_boxes_occlude_low_boxes_do_not() {
        let (s, mut arena) = line_scenario();
        let mut b = line();
        let hearing = Hearing::new(&s, &arena);
        assert!(hearing.can_hear(&b, 0, 1));
        assert!(hearing.can_hear(&b, 3, 4), "over the low box");
        // A third robot (an explorer, not even a chain node) between 1 and 2.
        b.push(bodies(&[[-1.875, 0.05]])[0]);
        assert!(!hearing.can_hear(&b, 0, 1));
        // Its gripper nub alone: body just clear of the segment, nub across it.
        let r = s.robots.body_radius;
        b[6].pose = Pose {
            x: -1.875,
            y: r + 0.005,
            yaw: -std::f64::consts::FRAC_PI_2,
        };
        assert!(!hearing.can_hear(&b, 0, 1), "the nub blocks");
        b[6].pose.yaw = std::f64::consts::FRAC_PI_2;
        assert!(hearing.can_hear(&b, 0, 1), "nub turned away");
        // A removed body does not occlude.
        b[6].pose = Pose {
            x: -1.875,
            y: 0.0,
            yaw: 0.0,
        };
        b[6].liveness = Liveness::Removed;
        assert!(hearing.can_hear(&b, 0, 1));
        // A box just below the emitters does not block; one exactly as tall does (ARGoS
        // includes the bounds), and so does a taller one.
        arena.obstacles[0].height = s.rab.height * (1.0 - 1e-12);
        assert!(Hearing::new(&s, &arena).can_hear(&b, 3, 4));
        arena.obstacles[0].height = s.rab.height;
        assert!(!Hearing::new(&s, &arena).can_hear(&b, 3, 4));
        arena.obstacles[0].height = 0.5;
        assert!(!Hearing::new(&s, &arena).can_hear(&b, 3, 4));
        // Five links along the line, minus the one the tall box now blocks; the removed
        // robot is no node.
        assert_eq!(
            chain_links(&s, &arena, &b, &[CHAIN_END; 7]),
            vec![(1, 2), (2, 3), (3, 4), (5, 6)]
        );
    }

    #[test]
    fn rotated_boxes_block_along_their_true_outline() {
        let s = scenario();
        let arena = crate::motion::test_arena(&s);
        let hearing = Hearing::new(&s, &arena);
        // Across the centre of "obstacle north" (1.5 x 1.5 at 60 deg): blocked.
        let b = bodies(&[[-0.7, 3.0], [0.7, 3.0]]);
        assert!(!hearing.can_hear(&b, 0, 1));
        // Its top corner, turned by 60 deg, is at (-0.27, 4.0245); an axis-aligned box would
        // end at y = 3.75.
        let b = bodies(&[[-0.6, 4.0], [0.6, 4.0]]);
        assert!(!hearing.can_hear(&b, 0, 1));
        let b = bodies(&[[-0.6, 4.05], [0.6, 4.05]]);
        assert!(hearing.can_hear(&b, 0, 1));
    }
}
