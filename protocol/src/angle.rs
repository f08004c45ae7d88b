//! Angle wrapping, for every crate: the world's sensors and motion, the controllers, the
//! launcher.
//!
//! Two wrappings exist on purpose, because results depend on their exact arithmetic:
//! [`signed_normalize`] and [`unsigned_normalize`] are ARGoS's `CRadians` normalisations,
//! reproduced operation for operation so that readings match ARGoS's bit for bit (a scanner
//! label that lands on +pi instead of -pi moves a reading from the end of its list to its
//! start); [`wrap_yaw`] is how motion keeps a body's yaw in [-pi, pi], whose bits every
//! digest hashes. For angles already in range all three are the identity; outside it they
//! may differ in the last bit, which is why neither replaces the other.

use std::f64::consts::PI;

pub const TWO_PI: f64 = 2.0 * PI;

/// `CRadians::SignedNormalize`: wrap into [-pi, pi], both ends kept as they are. A value that
/// is not finite is returned as it is.
#[inline]
pub fn signed_normalize(mut a: f64) -> f64 {
    if !a.is_finite() {
        return a;
    }
    if a.abs() > 64.0 * PI {
        a = a.rem_euclid(TWO_PI);
    }
    while a > PI {
        a -= TWO_PI;
    }
    while a < -PI {
        a += TWO_PI;
    }
    a
}

/// ARGoS's `NormalizedDifference(a, b)`: `a - b` wrapped into [-pi, pi) through `fmod`, so
/// that a direction straight behind is -pi (as ARGoS's camera reports it), not pi.
///
/// `fmod`'s remainder is exact, so where `x = a - b + pi` lies within two turns of zero it
/// is found without the call, bit for bit: `x` itself below one turn, `x - 2 pi` (exact, as
/// `x` is within a factor of two of `2 pi`) from one turn to two. Two angles in [-pi, pi],
/// as a blob's direction and a robot's yaw, always fall there.
#[inline]
pub fn normalized_difference(a: f64, b: f64) -> f64 {
    let x = a - b + PI;
    let mut r = if x.abs() < TWO_PI {
        x
    } else if (TWO_PI..2.0 * TWO_PI).contains(&x) {
        x - TWO_PI
    } else {
        x % TWO_PI
    };
    if r < 0.0 {
        r += TWO_PI;
    }
    r - PI
}

/// `CRadians::UnsignedNormalize`: wrap into [0, 2 pi]. A value that is not finite is
/// returned as it is.
#[inline]
pub fn unsigned_normalize(mut a: f64) -> f64 {
    if !a.is_finite() {
        return a;
    }
    if a.abs() > 64.0 * PI {
        a = a.rem_euclid(TWO_PI);
    }
    while a > TWO_PI {
        a -= TWO_PI;
    }
    while a < 0.0 {
        a += TWO_PI;
    }
    a
}

/// A body's yaw after a move, back in [-pi, pi]: unchanged when it is already there (a robot
/// that does not turn keeps its yaw bits), else by one Euclidean remainder.
#[inline]
pub fn wrap_yaw(a: f64) -> f64 {
    if (-PI..=PI).contains(&a) {
        a
    } else {
        (a + PI).rem_euclid(TWO_PI) - PI
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Straight behind is -pi, as ARGoS's camera reports a light behind it.
    #[test]
    fn the_normalized_difference_is_half_open() {
        assert_eq!(normalized_difference(PI, 0.0), -PI);
        assert_eq!(normalized_difference(0.5, 0.25), 0.25);
        assert!((normalized_difference(-3.0, 1.0) - (TWO_PI - 4.0)).abs() < 1e-12);
    }

    /// ARGoS's `fmod` form, operation for operation.
    fn normalized_difference_by_fmod(a: f64, b: f64) -> f64 {
        let mut r = (a - b + PI) % TWO_PI;
        if r < 0.0 {
            r += TWO_PI;
        }
        r - PI
    }

    proptest::proptest! {
        #[test]
        fn the_normalized_difference_is_fmod_s_bit_for_bit(
            a in -20.0f64..20.0,
            b in -20.0f64..20.0,
            edge in proptest::sample::select(vec![0.0, PI, -PI, TWO_PI, -TWO_PI, 3.0 * PI, -3.0 * PI]),
            nudge in -2i64..=2,
        ) {
            let near = f64::from_bits((edge + PI).to_bits().wrapping_add_signed(nudge)) - PI;
            for (a, b) in [(a, b), (near, 0.0), (a, a - near), (PI, -PI), (-PI, PI)] {
                let want = normalized_difference_by_fmod(a, b);
                let got = normalized_difference(a, b);
                proptest::prop_assert_eq!(got.to_bits(), want.to_bits(), "{} - {}", a, b);
            }
        }
    }

    #[test]
    fn a_difference_that_is_not_finite_stays_so() {
        assert!(normalized_difference(f64::NAN, 0.0).is_nan());
        assert!(normalized_difference(f64::INFINITY, 0.0).is_nan());
        assert_eq!(
            normalized_difference(1e300, 0.0).to_bits(),
            normalized_difference_by_fmod(1e300, 0.0).to_bits()
        );
    }

    #[test]
    fn in_range_angles_keep_their_bits() {
        for a in [0.0, -0.0, 1.0, -1.0, PI, -PI, 3.0, -3.0, f64::MIN_POSITIVE] {
            assert_eq!(signed_normalize(a).to_bits(), a.to_bits());
            assert_eq!(wrap_yaw(a).to_bits(), a.to_bits());
        }
        for a in [0.0, 1.0, PI, TWO_PI] {
            assert_eq!(unsigned_normalize(a).to_bits(), a.to_bits());
        }
    }

    #[test]
    fn out_of_range_angles_wrap() {
        for a in [
            PI + 0.1,
            -PI - 0.1,
            7.0,
            -7.0,
            100.0,
            -1000.5,
            1e6,
            3.0 * TWO_PI + 0.25,
        ] {
            let s = signed_normalize(a);
            let y = wrap_yaw(a);
            let u = unsigned_normalize(a);
            assert!((-PI..=PI).contains(&s), "{a} -> {s}");
            assert!((-PI..=PI).contains(&y), "{a} -> {y}");
            assert!((0.0..=TWO_PI).contains(&u), "{a} -> {u}");
            // The same angle, up to rounding.
            assert!((s - y).abs() < 1e-9, "{a}: {s} against {y}");
            let d = (u - s).rem_euclid(TWO_PI);
            assert!(d < 1e-9 || TWO_PI - d < 1e-9, "{a}: {u} against {s}");
        }
        // Both ends stay: ARGoS keeps -pi as -pi.
        assert_eq!(signed_normalize(-PI), -PI);
        assert!(signed_normalize(PI + 1e-12) < 0.0);
    }

    #[test]
    fn non_finite_angles_pass_through() {
        assert!(signed_normalize(f64::NAN).is_nan());
        assert!(unsigned_normalize(f64::NAN).is_nan());
        assert_eq!(signed_normalize(f64::INFINITY), f64::INFINITY);
        assert!(wrap_yaw(f64::NAN).is_nan());
    }
}
