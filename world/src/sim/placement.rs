//! Seeded initial placement (SPEC section 1).
//!
//! Robots are placed in id order, each by drawing a position uniformly in the placement
//! region and a heading uniformly in [0, 2 pi), drawn again while the footprint (body and
//! gripper nub, as in `motion`) would overlap a box, another robot or the floor's edge. The
//! same contact geometry as motion is used on purpose: a pose placement accepts is one that
//! motion accepts too, so the first tick never starts from an overlap.
//!
//! The numbers come from ChaCha8 on its own stream, named below. ChaCha8 is a specified
//! algorithm whose output rand_chacha promises not to change, unlike `StdRng`; a separate
//! stream keeps placement from sharing numbers with any other consumer of the same seed.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::sim::arena::Arena;
use crate::sim::body::Pose;
use crate::sim::motion::Contact;
use crate::sim::scenario::Scenario;

/// The ChaCha stream placement draws from: the bytes of "placemnt", far from any small
/// number another consumer might pick.
pub const PLACEMENT_STREAM: u64 = u64::from_le_bytes(*b"placemnt");

#[derive(Debug, thiserror::Error)]
pub enum PlacementError {
    #[error("cannot place robot {robot}: no free spot after {attempts} draws")]
    NoRoom { robot: u32, attempts: u32 },
}

pub fn place(scenario: &Scenario, arena: &Arena, seed: u64) -> Result<Vec<Pose>, PlacementError> {
    let spec = &scenario.robots;
    let contact = Contact::new(scenario, arena);
    let mut grid = contact.grid();
    let n = spec.count as usize;
    grid.clear(n);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(PLACEMENT_STREAM);
    let [x0, y0] = spec.placement_min;
    let [x1, y1] = spec.placement_max;
    let mut poses: Vec<Pose> = Vec::with_capacity(n);
    let mut prints = Vec::with_capacity(n);
    for id in 1..=spec.count {
        let mut placed = None;
        for _ in 0..spec.placement_attempts {
            // Draw order x, y, yaw: part of what a seed means, do not reorder.
            let x = x0 + rng.random::<f64>() * (x1 - x0);
            let y = y0 + rng.random::<f64>() * (y1 - y0);
            let yaw = std::f64::consts::TAU * rng.random::<f64>();
            let pose = Pose { x, y, yaw };
            let f = contact.footprint(&pose);
            let free = contact.floor_clearance(&f) >= 0.0
                && (0..contact.boxes.geoms.len()).all(|k| contact.box_clearance(&f, k) >= 0.0)
                && grid.all_near(&f.body, |j| contact.robot_clearance(&f, &prints[j]) >= 0.0);
            if free {
                placed = Some((pose, f));
                break;
            }
        }
        let Some((pose, f)) = placed else {
            return Err(PlacementError::NoRoom {
                robot: id,
                attempts: spec.placement_attempts,
            });
        };
        grid.insert(poses.len(), &pose.centre());
        poses.push(pose);
        prints.push(f);
    }
    Ok(poses)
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

    #[test]
    fn no_room_names_the_robot() {
        let mut s = scenario();
        // Past validation on purpose: a 0.5 m square holds a handful of robots, not 40.
        s.robots.count = 40;
        s.robots.placement_min = [-0.25, -0.25];
        s.robots.placement_max = [0.25, 0.25];
        s.robots.placement_attempts = 50;
        let e = place(&s, &crate::sim::motion::test_arena(&s), 3).unwrap_err();
        let PlacementError::NoRoom { robot, attempts } = e;
        assert!(robot > 1 && robot <= 40, "robot {robot}");
        assert_eq!(attempts, 50);
        assert!(e.to_string().contains(&format!("robot {robot}")));
    }
}
