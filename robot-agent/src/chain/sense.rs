//! Sense: one tick's raw readings turned into what the state machine reasons about (SPEC
//! section 4, "Sense"). Everything here is a pure function of the frame and the parameters.

use std::f64::consts::PI;
use std::ops::{Add, AddAssign};

use protocol::devices::{distance_scanner, motor_ground, proximity, range_and_bearing};
use protocol::{ControllerParams, state_code};

/// A plane vector in the robot frame (x forward, y to the left), the reference's `Vector2`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Vec2 {
    pub x: f64,
    pub y: f64,
}

impl Vec2 {
    pub const ZERO: Vec2 = Vec2 { x: 0.0, y: 0.0 };

    pub fn from_polar(length: f64, angle: f64) -> Vec2 {
        Vec2 {
            x: length * angle.cos(),
            y: length * angle.sin(),
        }
    }

    /// As [`Self::from_polar`], bit for bit, for angles that many robots share in a tick
    /// (scanner slots, proximity sensors): their cosine and sine come from [`cos_sin`].
    fn from_shared_polar(length: f64, angle: f64) -> Vec2 {
        let (cos, sin) = cos_sin(angle);
        Vec2 {
            x: length * cos,
            y: length * sin,
        }
    }

    /// The reference takes `atan2(0, 0) = 0` as the angle of a zero vector (SPEC: "the angle of a
    /// zero sum is 0"). A sum of zero-length vectors can come out as negative zeros, for which
    /// `atan2` gives ±pi, so any exactly zero vector is given angle 0 explicitly.
    pub fn angle(self) -> f64 {
        if self.x == 0.0 && self.y == 0.0 {
            0.0
        } else {
            self.y.atan2(self.x)
        }
    }

    /// Same direction, new length; a zero vector becomes `(length, 0)`, as in the reference.
    pub fn rescaled(self, length: f64) -> Vec2 {
        Vec2::from_polar(length, self.angle())
    }

    fn scaled(self, factor: f64) -> Vec2 {
        Vec2 {
            x: self.x * factor,
            y: self.y * factor,
        }
    }
}

/// Slots of the per-thread memo of [`cos_sin`]: a power of two, comfortably more than the
/// distinct angles of one tick (a few scanner slots and the proximity sensors).
const TRIG_MEMO_SLOTS: usize = 256;

/// `(angle.cos(), angle.sin())`, remembered per thread by the angle's bits. The readings'
/// angles are the robot-frame angles of the scanner's slots and of the proximity sensors,
/// the same for every robot in a tick: an in-process run steps every controller on one
/// thread, so each angle's trigonometry is computed once a tick instead of once per robot.
/// A remembered value is the one the same call computed, so nothing changes by a bit.
fn cos_sin(angle: f64) -> (f64, f64) {
    use std::cell::Cell;
    thread_local! {
        // Every slot starts as angle +0.0, whose cosine and sine are exactly 1 and 0.
        static MEMO: [Cell<(u64, f64, f64)>; TRIG_MEMO_SLOTS] =
            const { [const { Cell::new((0, 1.0, 0.0)) }; TRIG_MEMO_SLOTS] };
    }
    let key = angle.to_bits();
    // Fibonacci hashing: the top bits of the product spread nearby angles across slots.
    let slot = (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> (64 - TRIG_MEMO_SLOTS.trailing_zeros()))
        as usize;
    MEMO.with(|memo| {
        let (k, cos, sin) = memo[slot].get();
        if k == key {
            return (cos, sin);
        }
        let (cos, sin) = (angle.cos(), angle.sin());
        memo[slot].set((key, cos, sin));
        (cos, sin)
    })
}

impl Add for Vec2 {
    type Output = Vec2;
    fn add(self, other: Vec2) -> Vec2 {
        Vec2 {
            x: self.x + other.x,
            y: self.y + other.y,
        }
    }
}

impl AddAssign for Vec2 {
    fn add_assign(&mut self, other: Vec2) {
        *self = *self + other;
    }
}

/// Lower bound of the grey window that reads as nest floor (the nest is 229/255 = 0.898).
///
/// Not a [`ControllerParams`] field: it is how the reference recognised its one nest colour, a
/// classification constant rather than a tuning knob, and SPEC section 4 fixes it.
pub const NEST_GREY_MIN: f64 = 0.858;
/// Upper bound of the grey window, see [`NEST_GREY_MIN`].
pub const NEST_GREY_MAX: f64 = 0.958;

/// Where the robot stands with respect to the nest and the target spots, from the four motor
/// ground sensors (1 front-left, 2 back-left, 3 back-right, 4 front-right).
///
/// The names are the reference's, and with the foot-bot's sensor layout they do not match the
/// robot's sides: the "front" pair (1, 2) is the robot's left side, "back" (3, 4) its right
/// side, "left" (2, 3) its back and "right" (1, 4) its front. The index sets are kept because
/// they are what produced the study's results (SPEC section 4, Sense 1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Position {
    OutOfNest,
    InNest,
    InSpot,
    /// Sensors 1 and 2 black, 3 and 4 white.
    FrontInSpot,
    /// Sensors 3 and 4 black, 1 and 2 white.
    BackInSpot,
    /// Sensors 2 and 3 black, 1 and 4 white.
    LeftInSpot,
    /// Sensors 1 and 4 black, 2 and 3 white.
    RightInSpot,
    /// Sensors 1 and 2 grey, 3 and 4 not grey.
    FrontInNest,
    /// Sensors 3 and 4 grey, 1 and 2 not grey.
    BackInNest,
    /// Sensors 2 and 3 grey, 1 and 4 not grey.
    LeftInNest,
    /// Sensors 1 and 4 grey, 2 and 3 not grey.
    RightInNest,
}

/// Whether a ground reading is the nest's grey (within the window of [`NEST_GREY_MIN`]).
pub fn is_nest_grey(reading: f64) -> bool {
    (NEST_GREY_MIN..=NEST_GREY_MAX).contains(&reading)
}

/// Classifies the ground readings, testing the classes in the reference's order. White and
/// black are exact comparisons (`== 1`, `== 0`), as in the reference: the floor is noise-free.
pub fn classify_ground(ground: &[f64; motor_ground::SENSORS]) -> Position {
    let [s1, s2, s3, s4] = *ground;
    let white = |v: f64| v == 1.0;
    let black = |v: f64| v == 0.0;
    let grey = is_nest_grey;

    if white(s1) && white(s2) && white(s3) && white(s4) {
        Position::OutOfNest
    } else if grey(s1) && grey(s2) && grey(s3) && grey(s4) {
        Position::InNest
    } else if black(s1) && black(s2) && black(s3) && black(s4) {
        Position::InSpot
    } else if black(s1) && black(s2) && white(s3) && white(s4) {
        Position::FrontInSpot
    } else if black(s3) && black(s4) && white(s1) && white(s2) {
        Position::BackInSpot
    } else if black(s2) && black(s3) && white(s1) && white(s4) {
        Position::LeftInSpot
    } else if black(s1) && black(s4) && white(s2) && white(s3) {
        Position::RightInSpot
    } else if grey(s1) && grey(s2) && !grey(s3) && !grey(s4) {
        Position::FrontInNest
    } else if grey(s3) && grey(s4) && !grey(s1) && !grey(s2) {
        Position::BackInNest
    } else if grey(s2) && grey(s3) && !grey(s1) && !grey(s4) {
        Position::LeftInNest
    } else if grey(s1) && grey(s4) && !grey(s2) && !grey(s3) {
        Position::RightInNest
    } else {
        Position::OutOfNest
    }
}

/// One neighbour as the controller remembers it from its message.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Heard {
    /// Sender id (message byte 0); -1 for "nobody".
    pub id: i32,
    pub chain_id: u8,
    pub range_cm: f64,
    pub bearing: f64,
    pub flag: u8,
}

impl Heard {
    /// The reference's "nobody": range one centimetre beyond the RAB range, so that a real
    /// message is always closer, and chain id 0, so that a robot that becomes a chain end or
    /// reaches a spot without hearing a beacon gets chain id 1.
    fn nobody(rab_range: f64) -> Heard {
        Heard {
            id: -1,
            chain_id: 0,
            range_cm: rab_range + 1.0,
            bearing: 0.0,
            flag: 0,
        }
    }

    fn from_message(m: &range_and_bearing::Message) -> Heard {
        Heard {
            id: i32::from(m.data[0]),
            chain_id: m.data[2],
            range_cm: m.range_cm,
            bearing: m.bearing,
            flag: m.data[3],
        }
    }
}

/// What one tick's RAB messages say about the neighbourhood (SPEC section 4, Sense 2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Neighbourhood {
    /// Messages from robots in chain end, member or junction state.
    pub beacons: u32,
    pub explorers: u32,
    pub followers: u32,
    pub spot_reached: u32,
    pub closest_beacon: Heard,
    pub closest_explorer: Heard,
    pub closest_follower: Heard,
}

impl Neighbourhood {
    /// Counts are per message, as the reference counted them. "Closest" is a strict `<` scan
    /// from the "nobody" range, so among equal ranges the first message wins.
    pub fn parse(messages: &[range_and_bearing::Message], rab_range: f64) -> Neighbourhood {
        let mut n = Neighbourhood {
            beacons: 0,
            explorers: 0,
            followers: 0,
            spot_reached: 0,
            closest_beacon: Heard::nobody(rab_range),
            closest_explorer: Heard::nobody(rab_range),
            closest_follower: Heard::nobody(rab_range),
        };
        for m in messages {
            let state = m.data[1];
            let closest = match state {
                state_code::EXPLORER => {
                    n.explorers += 1;
                    Some(&mut n.closest_explorer)
                }
                state_code::CHAIN_FOLLOWING => {
                    n.followers += 1;
                    Some(&mut n.closest_follower)
                }
                state_code::SPOT_REACHED => {
                    n.spot_reached += 1;
                    None
                }
                s if state_code::is_beacon(s) => {
                    n.beacons += 1;
                    Some(&mut n.closest_beacon)
                }
                _ => None,
            };
            if let Some(closest) = closest
                && m.range_cm < closest.range_cm
            {
                *closest = Heard::from_message(m);
            }
        }
        n
    }
}

/// The magnitude of one scanner vector: 1 at `scanner_min`, 0 at `scanner_max`, linear, and
/// unclamped (the reference feeds it the -1 and -2 codes too).
fn scanner_magnitude(distance_cm: f64, params: &ControllerParams) -> f64 {
    1.0 - (distance_cm - params.scanner_min) / (params.scanner_max - params.scanner_min)
}

/// The mean of the scanner's repulsion vectors (zero when there are none).
///
/// Every long-range reading with a positive distance adds a vector pointing away from it. Every
/// short-range reading with a positive distance adds one too, but in the reference (a bug) it is
/// built from the *long-range* reading at the same list index, whatever that reads, -1 and -2
/// included. With `short_range_fixed` the short reading's own distance and angle are used.
///
/// If the long list is shorter than the short one, the reference's `longRange[i]` is nil and
/// indexing it would raise a Lua error; such a short reading is skipped here (neither added nor
/// counted). The two lists always have the same length in ARGoS (each sub-step yields one short
/// and one long reading per ray pair), so this only matters for hand-made frames.
pub fn scanner_repulsion(
    short: &[distance_scanner::Ray],
    long: &[distance_scanner::Ray],
    params: &ControllerParams,
) -> Vec2 {
    let mut sum = Vec2::ZERO;
    let mut count = 0u32;
    let mut push = |reading: &distance_scanner::Ray| {
        sum += Vec2::from_shared_polar(
            scanner_magnitude(reading.distance_cm, params),
            reading.angle + PI,
        );
        count += 1;
    };
    for reading in long.iter().filter(|r| r.distance_cm > 0.0) {
        push(reading);
    }
    for (k, reading) in short.iter().enumerate() {
        if reading.distance_cm <= 0.0 {
            continue;
        }
        if params.variant.short_range_fixed {
            push(reading);
        } else if let Some(twin) = long.get(k) {
            push(twin);
        }
    }
    if count > 0 {
        // The reference scales by the reciprocal rather than dividing; kept for the last bit.
        sum.scaled(1.0 / f64::from(count))
    } else {
        Vec2::ZERO
    }
}

/// The proximity obstacle term: the sum of every reading's `(value, angle + pi)`, rescaled to
/// `gain`. With nothing near, the sum is zero, its angle 0, and the term a forward push
/// `(gain, 0)`: the reference's behaviour, which the wheel law relies on to go straight.
///
/// Readings of zero (at a finite angle) are skipped: most ticks most sensors see nothing, and
/// their terms are signed zeros, which leave a sum that starts at +0 exactly as it was (`x + -0 == x`, and
/// `+0 + -0 == +0`), so skipping them saves two trigonometric calls each and changes no bit.
pub fn obstacle_term(proximity: &[proximity::Sensor], gain: f64) -> Vec2 {
    let sum = proximity
        .iter()
        .filter(|r| r.value != 0.0 || !r.angle.is_finite())
        .fold(Vec2::ZERO, |acc, r| {
            acc + Vec2::from_shared_polar(r.value, r.angle + PI)
        });
    sum.rescaled(gain)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GREY: f64 = 0.898039275524663;

    fn scan(angle: f64, distance_cm: f64) -> distance_scanner::Ray {
        distance_scanner::Ray { angle, distance_cm }
    }

    fn close(a: Vec2, b: Vec2) -> bool {
        (a.x - b.x).abs() < 1e-12 && (a.y - b.y).abs() < 1e-12
    }

    /// The memo answers with the bits of a fresh computation: for angles that share a slot
    /// and evict each other, for both zeros, and for values with no finite cosine.
    #[test]
    fn remembered_trigonometry_is_bit_identical() {
        let bits = |(c, s): (f64, f64)| (c.to_bits(), s.to_bits());
        let angles: Vec<f64> = (0..4 * TRIG_MEMO_SLOTS)
            .map(|k| k as f64 * 0.001 - 1.0)
            .chain([0.0, -0.0, PI, -PI, f64::NAN, f64::INFINITY, 1e300])
            .collect();
        for _ in 0..2 {
            for &a in &angles {
                assert_eq!(bits(cos_sin(a)), bits((a.cos(), a.sin())), "angle {a}");
                let v = Vec2::from_shared_polar(0.7, a);
                let w = Vec2::from_polar(0.7, a);
                assert_eq!(
                    (v.x.to_bits(), v.y.to_bits()),
                    (w.x.to_bits(), w.y.to_bits())
                );
            }
        }
    }

    #[test]
    fn ground_classes_follow_the_reference_index_sets_and_order() {
        use Position::*;
        let cases: [([f64; 4], Position); 14] = [
            ([1.0; 4], OutOfNest),
            ([GREY; 4], InNest),
            ([0.858, 0.958, GREY, GREY], InNest),
            ([0.0; 4], InSpot),
            ([0.0, 0.0, 1.0, 1.0], FrontInSpot),
            ([1.0, 1.0, 0.0, 0.0], BackInSpot),
            ([1.0, 0.0, 0.0, 1.0], LeftInSpot),
            ([0.0, 1.0, 1.0, 0.0], RightInSpot),
            ([GREY, GREY, 1.0, 1.0], FrontInNest),
            ([1.0, 1.0, GREY, GREY], BackInNest),
            ([1.0, GREY, GREY, 1.0], LeftInNest),
            ([GREY, 1.0, 1.0, GREY], RightInNest),
            // Spot classes need the other two exactly white; otherwise they fall through to
            // the nest classes.
            ([0.0, 0.0, GREY, GREY], BackInNest),
            ([0.999, 1.0, 1.0, 1.0], OutOfNest),
        ];
        for (ground, expected) in cases {
            assert_eq!(classify_ground(&ground), expected, "{ground:?}");
        }
        // 'Front in nest' only needs 3 and 4 not grey: black counts.
        assert_eq!(classify_ground(&[GREY, GREY, 0.0, 0.0]), FrontInNest);
    }

    fn message(
        state: u8,
        id: u8,
        chain: u8,
        range_cm: f64,
        bearing: f64,
    ) -> range_and_bearing::Message {
        let mut data = [0; range_and_bearing::PAYLOAD_BYTES];
        data[..4].copy_from_slice(&[id, state, chain, 0]);
        range_and_bearing::Message {
            range_cm,
            bearing,
            data,
            _reserved: [0; 6],
        }
    }

    #[test]
    fn neighbourhood_counts_by_state_and_keeps_the_closest() {
        let messages = [
            message(state_code::CHAIN_END, 4, 1, 90.0, 0.1),
            message(state_code::CHAIN_MEMBER, 5, 0, 40.0, 0.2),
            message(state_code::CHAIN_JUNCTION, 6, 2, 40.0, 0.3),
            message(state_code::EXPLORER, 7, 0, 70.0, 0.4),
            message(state_code::CHAIN_FOLLOWING, 8, 0, 20.0, 0.5),
            message(state_code::SPOT_REACHED, 9, 3, 10.0, 0.6),
            message(state_code::EXIT_NEST, 10, 0, 5.0, 0.7),
        ];
        let n = Neighbourhood::parse(&messages, 150.0);
        assert_eq!(
            (n.beacons, n.explorers, n.followers, n.spot_reached),
            (3, 1, 1, 1)
        );
        assert_eq!(n.closest_beacon.id, 5, "first of equal ranges wins");
        assert_eq!(n.closest_explorer.id, 7);
        assert_eq!(n.closest_follower.id, 8);

        let none = Neighbourhood::parse(&[], 150.0);
        assert_eq!(none.closest_beacon.range_cm, 151.0);
        assert_eq!(none.closest_beacon.chain_id, 0);
    }

    #[test]
    fn scanner_short_readings_borrow_the_long_reading_at_the_same_index() {
        let params = ControllerParams::default();
        let long = [scan(0.5, -2.0), scan(1.0, 76.0)];
        let short = [scan(-2.0, 10.0), scan(2.0, -2.0)];
        let got = scanner_repulsion(&short, &long, &params);
        // long[1] (positive) and, for short[0], long[0] with d = -2: magnitude 1 + 6/146.
        let expected = (Vec2::from_polar(1.0 - 72.0 / 146.0, 1.0 + PI)
            + Vec2::from_polar(1.0 + 6.0 / 146.0, 0.5 + PI))
        .scaled(0.5);
        assert!(close(got, expected), "{got:?} vs {expected:?}");

        let mut fixed = params;
        fixed.variant.short_range_fixed = true;
        let got = scanner_repulsion(&short, &long, &fixed);
        let expected = (Vec2::from_polar(1.0 - 72.0 / 146.0, 1.0 + PI)
            + Vec2::from_polar(1.0 - 6.0 / 146.0, -2.0 + PI))
        .scaled(0.5);
        assert!(close(got, expected), "{got:?} vs {expected:?}");
    }

    #[test]
    fn scanner_short_reading_without_a_long_twin_is_skipped() {
        let params = ControllerParams::default();
        let got = scanner_repulsion(&[scan(0.0, 10.0), scan(0.3, 12.0)], &[], &params);
        assert_eq!(got, Vec2::ZERO);
        let got = scanner_repulsion(
            &[scan(0.0, -2.0), scan(0.3, 12.0)],
            &[scan(1.0, 4.0)],
            &params,
        );
        // long[0] itself once; short[1] has no long[1].
        assert!(close(got, Vec2::from_polar(1.0, 1.0 + PI)));
    }

    #[test]
    fn obstacle_term_is_a_forward_push_when_nothing_is_near() {
        let mut ring = [proximity::Sensor::default(); 24];
        for (i, r) in ring.iter_mut().enumerate() {
            r.angle = (7.5 + 15.0 * i as f64).to_radians();
        }
        assert_eq!(obstacle_term(&ring, 2.0), Vec2 { x: 2.0, y: 0.0 });

        ring[0].value = 1.0; // 7.5 deg to the left of the front
        let term = obstacle_term(&ring, 2.0);
        assert!(close(term, Vec2::from_polar(2.0, 7.5f64.to_radians() + PI)));
    }

    #[test]
    fn skipping_zero_readings_changes_no_bit() {
        let naive = |ring: &[proximity::Sensor], gain: f64| {
            ring.iter()
                .fold(Vec2::ZERO, |acc, r| {
                    acc + Vec2::from_polar(r.value, r.angle + PI)
                })
                .rescaled(gain)
        };
        let values = [0.0, -0.0, 0.3, 1.0, 0.05, 0.9999, 1e-300];
        let mut ring = [proximity::Sensor::default(); 24];
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..2000 {
            for (i, r) in ring.iter_mut().enumerate() {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                r.angle = (7.5 + 15.0 * i as f64).to_radians();
                r.value = if state.is_multiple_of(3) {
                    values[(state >> 8) as usize % values.len()]
                } else {
                    0.0
                };
            }
            let (a, b) = (obstacle_term(&ring, 2.0), naive(&ring, 2.0));
            assert_eq!(
                (a.x.to_bits(), a.y.to_bits()),
                (b.x.to_bits(), b.y.to_bits()),
                "{ring:?}"
            );
        }
    }

    #[test]
    fn zero_vectors_have_angle_zero_even_with_negative_zeros() {
        assert_eq!(Vec2 { x: -0.0, y: -0.0 }.angle(), 0.0);
        assert_eq!(Vec2::ZERO.rescaled(1.0), Vec2 { x: 1.0, y: 0.0 });
    }
}
