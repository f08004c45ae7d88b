//! The foot-bot's 24 infrared proximity sensors.

/// Below this distance (m) from the body surface the foot-bot model saturates at 1.
pub const SATURATION_DISTANCE: f64 = 0.009889556;
/// Numerator of the foot-bot's reading curve (`CFootBotProximityDefaultSensor`).
pub const CURVE_GAIN: f64 = 0.0100527;
/// Offset of the curve's pole, so that the reading stays finite at contact.
pub const CURVE_OFFSET: f64 = 0.000163144;

/// The reading for a hit at `distance` metres from the ray's start (on the body surface), or
/// for no hit: not exp(-d) as ARGoS's generic proximity sensor, but the foot-bot's own curve.
#[inline]
pub fn reading(distance: Option<f64>) -> f64 {
    match distance {
        None => 0.0,
        Some(d) if d < SATURATION_DISTANCE => 1.0,
        Some(d) => (CURVE_GAIN / (d + CURVE_OFFSET)).clamp(0.0, 1.0),
    }
}

/// Sensor `i`'s angle in the robot frame, signed-normalised as ARGoS reports it.
pub fn sensor_angle(first_deg: f64, spacing_deg: f64, i: usize) -> f64 {
    protocol::angle::signed_normalize((first_deg + spacing_deg * i as f64).to_radians())
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use super::*;

    #[test]
    fn curve_saturates_and_decays() {
        assert_eq!(reading(None), 0.0);
        assert_eq!(reading(Some(0.0)), 1.0);
        assert_eq!(reading(Some(0.009889)), 1.0);
        // The curve is not continuous at saturation: just past it, it reads 0.99996.
        assert!((reading(Some(0.00989)) - 0.0100527 / (0.00989 + 0.000163144)).abs() < 1e-15);
        assert!(reading(Some(0.00989)) < 1.0);
        let d = 0.02;
        assert!((reading(Some(d)) - 0.0100527 / 0.020163144).abs() < 1e-15);
        assert!((reading(Some(0.1)) - 0.10035).abs() < 1e-4);
    }

    #[test]
    fn angles_match_argos_convention() {
        assert!((sensor_angle(7.5, 15.0, 0) - PI / 24.0).abs() < 1e-15);
        assert!((sensor_angle(7.5, 15.0, 11) - 3.010692959690218).abs() < 1e-15);
        assert!((sensor_angle(7.5, 15.0, 12) + 3.0106929596902186).abs() < 1e-15);
        assert!((sensor_angle(7.5, 15.0, 23) + PI / 24.0).abs() < 1e-15);
        assert_eq!(sensor_angle(0.0, 180.0, 1), PI);
    }
}
