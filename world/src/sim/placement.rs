//! Seeded initial placement (SPEC section 1).
//!
//! The study's placement (a scenario without `robots.groups`): robots are placed in id order, each by drawing a position uniformly in the placement
//! region and a heading uniformly in [0, 2 pi), drawn again while the footprint (body and
//! gripper nub, as in `motion`) would overlap a box, another robot or the floor's edge. The
//! same contact geometry as motion is used on purpose: a pose placement accepts is one that
//! motion accepts too, so the first tick never starts from an overlap.
//!
//! A scenario with `robots.groups` (an ARGoS file's `<distribute>`s and placed foot-bots)
//! places group after group, each robot drawn by the group's methods as ARGoS's
//! `CSpace::Distribute` draws it (uniform, gaussian, constant, grid; at most `max_trials`
//! retries), from the same stream: the same file and seed give the same placement in every
//! transport, not ARGoS's placement.
//!
//! The numbers come from ChaCha8 on its own stream, named below. ChaCha8 is a specified
//! algorithm whose output rand_chacha promises not to change, unlike `StdRng`; a separate
//! stream keeps placement from sharing numbers with any other consumer of the same seed.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::sim::arena::Arena;
use crate::sim::body::Pose;
use crate::sim::motion::Contact;
use crate::sim::scenario::{Draw, Scenario};

/// The ChaCha stream placement draws from: the bytes of "placemnt", far from any small
/// number another consumer might pick.
pub const PLACEMENT_STREAM: u64 = u64::from_le_bytes(*b"placemnt");

#[derive(Debug, thiserror::Error)]
pub enum PlacementError {
    #[error("cannot place robot {robot}: no free spot after {attempts} draws")]
    NoRoom { robot: u32, attempts: u32 },
    #[error(
        "cannot place robot {robot}: its {method} spot overlaps a box, another robot or the          floor's edge"
    )]
    Taken { robot: u32, method: &'static str },
}

pub fn place(scenario: &Scenario, arena: &Arena, seed: u64) -> Result<Vec<Pose>, PlacementError> {
    let spec = &scenario.robots;
    let contact = Contact::new(scenario, arena);
    let mut grid = contact.grid();
    let n = spec.count as usize;
    grid.clear(n);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(PLACEMENT_STREAM);
    let mut poses: Vec<Pose> = Vec::with_capacity(n);
    let mut prints = Vec::with_capacity(n);
    // Whether `pose` is free of the floor's edge, the boxes, the cylinders and the robots
    // placed so far.
    let mut accept = |pose: Pose, poses: &mut Vec<Pose>| {
        let f = contact.footprint(&pose);
        let free = contact.floor_clearance(&f) >= 0.0
            && contact.clear_of_obstacles(&f)
            && grid.all_near(&f.body, |j| contact.robot_clearance(&f, &prints[j]) >= 0.0);
        if free {
            grid.insert(poses.len(), &pose.centre());
            poses.push(pose);
            prints.push(f);
        }
        free
    };
    if !spec.groups.is_empty() {
        let mut id = 1;
        for g in &spec.groups {
            let mut position = Drawer::new(&g.position);
            let mut heading = Drawer::new(&g.orientation);
            for _ in 0..g.count {
                let mut placed = false;
                for trial in 0..=g.max_trials {
                    if trial > 0 && position.never_retries() {
                        return Err(PlacementError::Taken {
                            robot: id,
                            method: "grid",
                        });
                    }
                    // Draw order: the position's axes, then the heading's.
                    let [x, y] = position.draw2(&mut rng);
                    let yaw = protocol::angle::wrap_yaw(heading.draw1(&mut rng).to_radians());
                    if accept(Pose { x, y, yaw }, &mut poses) {
                        placed = true;
                        break;
                    }
                }
                if !placed {
                    return Err(match g.position {
                        Draw::Constant { .. } => PlacementError::Taken {
                            robot: id,
                            method: "constant",
                        },
                        _ => PlacementError::NoRoom {
                            robot: id,
                            attempts: g.max_trials + 1,
                        },
                    });
                }
                id += 1;
            }
        }
        return Ok(poses);
    }
    let [x0, y0] = spec.placement_min;
    let [x1, y1] = spec.placement_max;
    for id in 1..=spec.count {
        let mut placed = false;
        for _ in 0..spec.placement_attempts {
            // Draw order x, y, yaw: part of what a seed means, do not reorder.
            let x = x0 + rng.random::<f64>() * (x1 - x0);
            let y = y0 + rng.random::<f64>() * (y1 - y0);
            let yaw = std::f64::consts::TAU * rng.random::<f64>();
            if accept(Pose { x, y, yaw }, &mut poses) {
                placed = true;
                break;
            }
        }
        if !placed {
            return Err(PlacementError::NoRoom {
                robot: id,
                attempts: spec.placement_attempts,
            });
        }
    }
    Ok(poses)
}

/// A group of entities to lay out: how many, and their position's and heading's draws.
pub type EntityDraws<'a> = (u32, &'a Draw<[f64; 2]>, &'a Draw<f64>);

/// Poses of `count` entities per group, each drawn once by its group's position and heading
/// draws from `seed`'s ChaCha8 stream `stream`, with no overlap check: what an ARGoS file's
/// `<distribute>` of boxes lays out before any robot is placed.
pub fn draw_poses(groups: &[EntityDraws], seed: u64, stream: u64) -> Vec<Pose> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    let mut poses = Vec::new();
    for &(count, position, heading) in groups {
        let mut position = Drawer::new(position);
        let mut heading = Drawer::new(heading);
        for _ in 0..count {
            let [x, y] = position.draw2(&mut rng);
            let yaw = protocol::angle::wrap_yaw(heading.draw1(&mut rng).to_radians());
            poses.push(Pose { x, y, yaw });
        }
    }
    poses
}

/// One group's [`Draw`] as ARGoS's generators draw it: per axis, x first; a grid remembers
/// how many points it has handed out.
struct Drawer<'a, T> {
    draw: &'a Draw<T>,
    next: u32,
}

impl<'a, T: Copy + Into<Axes>> Drawer<'a, T> {
    fn new(draw: &'a Draw<T>) -> Self {
        Drawer { draw, next: 0 }
    }

    fn never_retries(&self) -> bool {
        matches!(self.draw, Draw::Grid { .. })
    }

    /// The next value, axis by axis.
    fn draw(&mut self, rng: &mut ChaCha8Rng) -> Axes {
        let axes = |v: T| -> Axes { v.into() };
        match *self.draw {
            Draw::Uniform { min, max } => {
                let (lo, hi) = (axes(min), axes(max));
                lo.zip(hi, |lo, hi| {
                    if hi > lo {
                        lo + rng.random::<f64>() * (hi - lo)
                    } else {
                        hi
                    }
                })
            }
            Draw::Gaussian { mean, std_dev } => {
                let (m, s) = (axes(mean), axes(std_dev));
                m.zip(s, |m, s| {
                    // Validation keeps the deviation finite and not negative.
                    Normal::new(m, s).map_or(m, |n| n.sample(rng))
                })
            }
            Draw::Constant { values } => axes(values),
            Draw::Grid {
                center,
                distances,
                layout,
            } => {
                let k = self.next;
                self.next += 1;
                let [lx, ly, _] = layout.map(|l| l.max(1));
                let index = [k % lx, (k / lx) % ly];
                let (c, d) = (axes(center), axes(distances));
                let mut i = 0;
                c.zip(d, |c, d| {
                    let l = [lx, ly][i];
                    let at = c + (l - 1) as f64 * d * 0.5 - index[i] as f64 * d;
                    i += 1;
                    at
                })
            }
        }
    }

    fn draw2(&mut self, rng: &mut ChaCha8Rng) -> [f64; 2] {
        match self.draw(rng) {
            Axes::Two(v) => v,
            Axes::One(x) => [x, x],
        }
    }

    fn draw1(&mut self, rng: &mut ChaCha8Rng) -> f64 {
        match self.draw(rng) {
            Axes::One(x) => x,
            Axes::Two(v) => v[0],
        }
    }
}

/// A drawn value's axes: a heading's one, a position's two.
#[derive(Clone, Copy)]
enum Axes {
    One(f64),
    Two([f64; 2]),
}

impl Axes {
    /// Axis by axis, x first: the order every draw takes its numbers in.
    fn zip(self, other: Axes, mut f: impl FnMut(f64, f64) -> f64) -> Axes {
        match (self, other) {
            (Axes::Two(a), Axes::Two(b)) => {
                let x = f(a[0], b[0]);
                let y = f(a[1], b[1]);
                Axes::Two([x, y])
            }
            (Axes::One(a), Axes::One(b)) => Axes::One(f(a, b)),
            (Axes::Two(a), Axes::One(b)) => Axes::Two([f(a[0], b), f(a[1], b)]),
            (Axes::One(a), Axes::Two(b)) => Axes::One(f(a, b[0])),
        }
    }
}

impl From<f64> for Axes {
    fn from(v: f64) -> Axes {
        Axes::One(v)
    }
}

impl From<[f64; 2]> for Axes {
    fn from(v: [f64; 2]) -> Axes {
        Axes::Two(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::scenario::DEFAULT_SCENARIO_TOML;

    fn scenario() -> Scenario {
        Scenario::from_toml_str(DEFAULT_SCENARIO_TOML, "test", &[]).unwrap()
    }

    #[test]
    fn fifty_robots_in_the_nest_without_overlap() {
        let s = scenario();
        let arena = crate::sim::motion::test_arena(&s);
        let c = Contact::new(&s, &arena);
        for seed in 0..20 {
            let poses = place(&s, &arena, seed).unwrap();
            assert_eq!(poses.len(), 50);
            for (i, p) in poses.iter().enumerate() {
                assert!(
                    (-2.0..2.0).contains(&p.x) && (-5.0..-1.0).contains(&p.y),
                    "{p:?}"
                );
                assert!((0.0..std::f64::consts::TAU).contains(&p.yaw), "{p:?}");
                let f = c.footprint(p);
                assert!(c.floor_clearance(&f) >= 0.0);
                for k in 0..c.boxes.geoms.len() {
                    assert!(c.box_clearance(&f, k) >= 0.0, "robot {} in box {k}", i + 1);
                }
                for q in &poses[..i] {
                    assert!(c.robot_clearance(&f, &c.footprint(q)) >= 0.0);
                }
            }
        }
    }

    #[test]
    fn the_seed_decides_everything() {
        let s = scenario();
        let arena = crate::sim::motion::test_arena(&s);
        let a = place(&s, &arena, 7).unwrap();
        assert_eq!(a, place(&s, &arena, 7).unwrap());
        assert_ne!(a, place(&s, &arena, 8).unwrap());
    }

    /// Pins what seed 1 means, so that a change to the draw order, the stream or the
    /// generator (which would silently change every published run) fails here.
    #[test]
    fn seed_one_is_stable() {
        let s = scenario();
        let p = place(&s, &crate::sim::motion::test_arena(&s), 1).unwrap()[0];
        let bits = [p.x.to_bits(), p.y.to_bits(), p.yaw.to_bits()];
        assert_eq!(bits, PINNED_SEED_ONE, "{p:?}");
    }

    const PINNED_SEED_ONE: [u64; 3] = [
        4592795631235197216,
        13837823952428569756,
        4591014917807928738,
    ];

    /// A scenario of its own 5 m arena with `groups`.
    fn grouped(groups: Vec<crate::sim::scenario::RobotGroup>) -> Scenario {
        let mut s = scenario().own_arena("groups", 10.0, [-2.5, -2.5], [2.5, 2.5]);
        s.robots.count = groups.iter().map(|g| g.count).sum();
        s.robots.groups = groups;
        s.validate().unwrap();
        s
    }

    fn group(
        count: u32,
        position: Draw<[f64; 2]>,
        orientation: Draw<f64>,
    ) -> crate::sim::scenario::RobotGroup {
        crate::sim::scenario::RobotGroup {
            count,
            first_number: 0,
            position,
            orientation,
            max_trials: 100,
            lua: None,
            devices: Default::default(),
        }
    }

    fn place_in(s: &Scenario, seed: u64) -> Result<Vec<Pose>, PlacementError> {
        place(s, &Arena::new(s), seed)
    }

    /// Each of ARGoS's methods places its group where it says: uniform inside its box,
    /// constant at its point, a grid x first from its far corner, gaussian about its mean;
    /// headings in degrees.
    #[test]
    fn groups_are_placed_by_their_methods() {
        let s = grouped(vec![
            group(
                4,
                Draw::Uniform {
                    min: [-2.0, -2.0],
                    max: [-1.0, -1.0],
                },
                Draw::Uniform {
                    min: 0.0,
                    max: 90.0,
                },
            ),
            group(
                1,
                Draw::Constant { values: [1.0, 1.0] },
                Draw::Constant { values: 90.0 },
            ),
            group(
                4,
                Draw::Grid {
                    center: [1.0, -1.0],
                    distances: [0.5, 0.5],
                    layout: [2, 2, 1],
                },
                Draw::Constant { values: 180.0 },
            ),
            group(
                3,
                Draw::Gaussian {
                    mean: [-1.0, 1.5],
                    std_dev: [0.2, 0.0],
                },
                Draw::Gaussian {
                    mean: 0.0,
                    std_dev: 10.0,
                },
            ),
        ]);
        let p = place_in(&s, 4).unwrap();
        assert_eq!(p.len(), 12);
        for q in &p[..4] {
            assert!(
                (-2.0..-1.0).contains(&q.x) && (-2.0..-1.0).contains(&q.y),
                "{q:?}"
            );
            assert!(
                (0.0..=std::f64::consts::FRAC_PI_2).contains(&q.yaw),
                "{q:?}"
            );
        }
        assert_eq!((p[4].x, p[4].y, p[4].yaw), (1.0, 1.0, 90f64.to_radians()));
        let grid: Vec<(f64, f64)> = p[5..9].iter().map(|q| (q.x, q.y)).collect();
        assert_eq!(
            grid,
            [(1.25, -0.75), (0.75, -0.75), (1.25, -1.25), (0.75, -1.25)]
        );
        for q in &p[9..] {
            assert_eq!(q.y, 1.5, "a zero deviation keeps the mean");
            assert!((q.x + 1.0).abs() < 1.5, "{q:?}");
        }
        assert_eq!(p, place_in(&s, 4).unwrap(), "the seed decides");
        assert_ne!(p[..4], place_in(&s, 5).unwrap()[..4]);
    }

    /// A robot placed by hand on another, or a grid point taken, is refused naming the
    /// robot: ARGoS's constant draws the same point again and its grid never retries.
    #[test]
    fn a_taken_constant_or_grid_spot_is_refused() {
        let here = || Draw::Constant { values: [0.0, 0.0] };
        let s = grouped(vec![
            group(1, here(), Draw::Constant { values: 0.0 }),
            group(1, here(), Draw::Constant { values: 0.0 }),
        ]);
        let e = place_in(&s, 1).unwrap_err();
        assert!(
            matches!(
                e,
                PlacementError::Taken {
                    robot: 2,
                    method: "constant"
                }
            ),
            "{e}"
        );
        let s = grouped(vec![
            group(1, here(), Draw::Constant { values: 0.0 }),
            group(
                1,
                Draw::Grid {
                    center: [0.0, 0.0],
                    distances: [0.0, 0.0],
                    layout: [1, 1, 1],
                },
                Draw::Constant { values: 0.0 },
            ),
        ]);
        let e = place_in(&s, 1).unwrap_err();
        assert!(
            e.to_string().contains("robot 2") && e.to_string().contains("grid"),
            "{e}"
        );
    }

    #[test]
    fn no_room_names_the_robot() {
        let mut s = scenario();
        // Past validation on purpose: a 0.5 m square holds a handful of robots, not 40.
        s.robots.count = 40;
        s.robots.placement_min = [-0.25, -0.25];
        s.robots.placement_max = [0.25, 0.25];
        s.robots.placement_attempts = 50;
        let e = place(&s, &crate::sim::motion::test_arena(&s), 3).unwrap_err();
        let PlacementError::NoRoom { robot, attempts } = e else {
            panic!("{e}: not a lack of room");
        };
        assert!(robot > 1 && robot <= 40, "robot {robot}");
        assert_eq!(attempts, 50);
        assert!(e.to_string().contains(&format!("robot {robot}")));
    }
}
