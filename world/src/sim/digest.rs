//! The state digest: a hash folded tick by tick over every robot's exact pose bits and
//! controller-visible state, so that two runs can be compared bit for bit.

use crate::sim::body::{Body, Liveness};

pub struct Digest {
    hasher: blake3::Hasher,
    /// One tick's bytes, kept between ticks so that folding does not allocate.
    buf: Vec<u8>,
}

impl Default for Digest {
    fn default() -> Self {
        Self::new()
    }
}

impl Digest {
    pub fn new() -> Digest {
        Digest {
            hasher: blake3::Hasher::new(),
            buf: Vec::new(),
        }
    }

    /// Folds in one tick: the tick number, the robot count, then per robot (in id order) its
    /// id, the exact bits of x, y and yaw, its liveness, then what its motion model carries
    /// (`motion(i, out)`, [`crate::sim::motion::Mover::digest`]: dynamics2d's velocity, nothing
    /// for the kinematic model), then what the experiment adds
    /// (`experiment(i, out)`, [`crate::experiment::LoopFunctions::digest_robot`]), then what its
    /// devices add (`devices(i, out)`: the range-and-bearing message). Exact bits, not
    /// rounded values, because the point is to catch the first ulp of divergence between two
    /// runs, before it grows into a different experiment.
    pub fn fold_tick(
        &mut self,
        tick: u64,
        bodies: &[Body],
        motion: impl Fn(usize, &mut Vec<u8>),
        experiment: impl Fn(usize, &mut Vec<u8>),
        devices: impl Fn(usize, &mut Vec<u8>),
    ) {
        // One buffer per tick, hashed at once: the same bytes in the same order as one
        // update per field, without the hasher's per-call overhead.
        let buf = &mut self.buf;
        buf.clear();
        buf.extend_from_slice(&tick.to_le_bytes());
        buf.extend_from_slice(&(bodies.len() as u64).to_le_bytes());
        for (i, b) in bodies.iter().enumerate() {
            buf.extend_from_slice(&b.id.to_le_bytes());
            buf.extend_from_slice(&b.pose.x.to_le_bytes());
            buf.extend_from_slice(&b.pose.y.to_le_bytes());
            buf.extend_from_slice(&b.pose.yaw.to_le_bytes());
            let liveness: u8 = match b.liveness {
                Liveness::Alive => 0,
                Liveness::FailedInert => 1,
                Liveness::Removed => 2,
            };
            buf.push(liveness);
            motion(i, buf);
            experiment(i, buf);
            devices(i, buf);
        }
        self.hasher.update(buf);
    }

    /// Folds in what the world carries beside the robots after a tick (`write`: the movable
    /// boxes' and cylinders' state, [`crate::sim::motion::Mover::digest_movables`]), and
    /// nothing at all when it writes nothing, so a scenario without such state keeps its
    /// digest.
    pub fn fold_world(&mut self, write: impl Fn(&mut Vec<u8>)) {
        self.buf.clear();
        write(&mut self.buf);
        if !self.buf.is_empty() {
            self.hasher.update(&self.buf);
        }
    }

    /// The digest so far, as 64 hex digits.
    pub fn hex(&self) -> String {
        self.hasher.finalize().to_hex().to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::body::Pose;

    fn bodies() -> Vec<Body> {
        (1..=3)
            .map(|id| Body {
                id,
                pose: Pose {
                    x: id as f64 * 0.1,
                    y: -0.5,
                    yaw: 1.0,
                },
                liveness: Liveness::Alive,
                failed_at: None,
            })
            .collect()
    }

    /// A device that adds each robot's ten bytes, as the range-and-bearing message does.
    fn payloads(p: &[[u8; 10]]) -> impl Fn(usize, &mut Vec<u8>) + '_ {
        move |i, out| out.extend_from_slice(&p[i])
    }

    /// An experiment that adds a byte and a flag per robot.
    fn two_bytes<'a>(codes: &'a [u8], flags: &'a [bool]) -> impl Fn(usize, &mut Vec<u8>) + 'a {
        move |i, out| out.extend_from_slice(&[codes[i], u8::from(flags[i])])
    }

    /// The kinematic model's motion part: nothing.
    fn kinematic(_: usize, _: &mut Vec<u8>) {}

    fn digest(bodies: &[Body], codes: &[u8], flags: &[bool], p: &[[u8; 10]]) -> String {
        let mut d = Digest::new();
        d.fold_tick(1, bodies, kinematic, two_bytes(codes, flags), payloads(p));
        d.hex()
    }

    #[test]
    fn every_folded_field_changes_the_digest() {
        let b = bodies();
        let s = [0u8, 7, 7];
        let c = [false; 3];
        let p = [[0u8; 10]; 3];
        let base = digest(&b, &s, &c, &p);
        assert_eq!(base.len(), 64);
        assert_eq!(base, digest(&b, &s, &c, &p));

        let mut b2 = b.clone();
        b2[1].pose.x = f64::from_bits(b2[1].pose.x.to_bits() + 1);
        assert_ne!(base, digest(&b2, &s, &c, &p), "one ulp of x");
        let mut b2 = b.clone();
        b2[2].pose.yaw = -b2[2].pose.yaw;
        assert_ne!(base, digest(&b2, &s, &c, &p), "yaw");
        let mut b2 = b.clone();
        b2[0].liveness = Liveness::FailedInert;
        assert_ne!(base, digest(&b2, &s, &c, &p), "liveness");
        assert_ne!(base, digest(&b, &[0, 7, 5], &c, &p), "experiment byte");
        assert_ne!(
            base,
            digest(&b, &s, &[false, true, false], &p),
            "experiment flag"
        );
        let mut p2 = p;
        p2[2][9] = 1;
        assert_ne!(base, digest(&b, &s, &c, &p2), "payload");
        let mut d = Digest::new();
        let velocity = |i: usize, out: &mut Vec<u8>| out.push(i as u8);
        d.fold_tick(1, &b, velocity, two_bytes(&s, &c), payloads(&p));
        assert_ne!(base, d.hex(), "motion state");
    }

    /// A world without movable bodies writes nothing beside its robots, and the digest is the
    /// robots' alone, as it always was; a movable body's state changes it.
    #[test]
    fn nothing_beside_the_robots_leaves_the_digest_as_it_was() {
        let b = bodies();
        let (s, c, p) = ([0u8; 3], [false; 3], [[0u8; 10]; 3]);
        let mut robots = Digest::new();
        robots.fold_tick(1, &b, kinematic, two_bytes(&s, &c), payloads(&p));
        let mut world = Digest::new();
        world.fold_tick(1, &b, kinematic, two_bytes(&s, &c), payloads(&p));
        world.fold_world(|_| {});
        assert_eq!(robots.hex(), world.hex());
        world.fold_world(|out| out.extend_from_slice(&0.5f64.to_le_bytes()));
        assert_ne!(robots.hex(), world.hex());
    }

    #[test]
    fn ticks_are_folded_in_order() {
        let b = bodies();
        let (s, c, p) = ([0u8; 3], [false; 3], [[0u8; 10]; 3]);
        let mut a = Digest::new();
        a.fold_tick(1, &b, kinematic, two_bytes(&s, &c), payloads(&p));
        let after_one = a.hex();
        a.fold_tick(2, &b, kinematic, two_bytes(&s, &c), payloads(&p));
        assert_ne!(after_one, a.hex());
        let mut other = Digest::new();
        other.fold_tick(2, &b, kinematic, two_bytes(&s, &c), payloads(&p));
        other.fold_tick(1, &b, kinematic, two_bytes(&s, &c), payloads(&p));
        assert_ne!(a.hex(), other.hex());
    }

    /// The bytes of one tick with the experiment's and the devices' parts as given, under
    /// the kinematic model: the layout the results' digests were made with.
    #[test]
    fn the_bytes_are_the_recorded_layout() {
        let b = bodies();
        let mut d = Digest::new();
        d.fold_tick(
            5,
            &b,
            kinematic,
            two_bytes(&[2, 0, 7], &[true, false, false]),
            payloads(&[[9; 10]; 3]),
        );
        let mut want = Vec::new();
        want.extend_from_slice(&5u64.to_le_bytes());
        want.extend_from_slice(&3u64.to_le_bytes());
        for (i, body) in b.iter().enumerate() {
            want.extend_from_slice(&body.id.to_le_bytes());
            for v in [body.pose.x, body.pose.y, body.pose.yaw] {
                want.extend_from_slice(&v.to_le_bytes());
            }
            want.extend_from_slice(&[0, [2, 0, 7][i], u8::from(i == 0)]);
            want.extend_from_slice(&[9; 10]);
        }
        assert_eq!(d.hex(), blake3::hash(&want).to_hex().to_string());
    }
}
