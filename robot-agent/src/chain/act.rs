//! Act: the pieces of SPEC section 4 "Act" that are pure functions; the sequence itself is in
//! `ChainController::act`.

use std::f64::consts::{FRAC_PI_2, PI};

use protocol::ControllerParams;

use super::sense::Position;

/// The reference's wheel law: wheel speeds (left, right) in cm/s that head for angle `a`.
///
/// `a == 0` is an exact test, as in the reference: only a desired direction with no lateral
/// component at all drives perfectly straight. Behind the robot (|a| > pi/2) it turns on the
/// spot.
pub fn wheel_speeds(a: f64, params: &ControllerParams) -> (f64, f64) {
    let ws = params.wheel_speed;
    if a == 0.0 {
        return (ws, ws);
    }
    let forward = if a.abs() <= FRAC_PI_2 { a.cos() } else { 0.0 };
    let turn = params.turn_gain * a * params.wheel_base;
    (ws * forward - turn, ws * forward + turn)
}

/// What a tick does on a nest or spot edge (SPEC section 4, Act 1 and 2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EdgeAction {
    /// Not an edge the reference reacts to: act normally.
    None,
    /// The reference: skip the rest of the tick (no message, no wheel command, step counter
    /// frozen); on 'front in nest' the half-turn counter is armed first.
    Skip { arm_half_turn: bool },
    /// The report's intent (`steer_on_edges`): act normally, but head for this angle.
    Steer(f64),
}

/// The edge handling for `position`.
///
/// The reference reacts to 'front in nest', 'left/right in nest' and 'left/right in spot'. It
/// meant to steer there (its code sets a desired direction) but returns before acting, so the
/// robot repeats its last wheel command and message. With `steer_on_edges` these same five
/// positions steer instead, as the report and the code's comments intend: away from the nest
/// ("once the nest has been quitted, avoid going back to it") and into a spot ("turn to
/// completely enter it"). The reference's direction constants assumed that the names matched
/// the robot's sides, which they do not (see [`Position`]), so the variant steers by where the
/// named sensors really are:
/// - 'front in nest' (1, 2 grey: the left side) steers right, -pi/2;
/// - 'right in nest' (1, 4 grey: the front) turns around, pi;
/// - 'left in nest' (2, 3 grey: the back) goes straight, 0;
/// - 'left in spot' (2, 3 black: the back) turns around towards the spot, pi;
/// - 'right in spot' (1, 4 black: the front) goes straight into it, 0.
///
/// The variant does not arm the half turn on 'front in nest': the steering already turns the
/// robot away, and the report knows the half turn only as the reaction to losing the chain.
pub fn edge_action(position: Position, steer_on_edges: bool) -> EdgeAction {
    // Directions from the foot-bot ground-sensor layout of SPEC section 3: pair (1, 2) is at
    // +pi/2, pair (2, 3) at pi, pair (1, 4) at 0 in the robot frame.
    let steer = match position {
        Position::FrontInNest => -FRAC_PI_2,
        Position::RightInNest => PI,
        Position::LeftInNest => 0.0,
        Position::LeftInSpot => PI,
        Position::RightInSpot => 0.0,
        _ => return EdgeAction::None,
    };
    if steer_on_edges {
        EdgeAction::Steer(steer)
    } else {
        EdgeAction::Skip {
            arm_half_turn: position == Position::FrontInNest,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wheel_law_straight_small_angle_and_behind() {
        let p = ControllerParams::default();
        assert_eq!(wheel_speeds(0.0, &p), (10.0, 10.0));
        assert_eq!(wheel_speeds(-0.0, &p), (10.0, 10.0));

        let a = 0.1f64;
        let (l, r) = wheel_speeds(a, &p);
        assert_eq!(l, 10.0 * a.cos() - 20.0 * a * 0.14);
        assert_eq!(r, 10.0 * a.cos() + 20.0 * a * 0.14);
        assert!(l < r, "a positive angle turns left (counter-clockwise)");

        let (l, r) = wheel_speeds(2.0, &p);
        assert_eq!((l, r), (-20.0 * 2.0 * 0.14, 20.0 * 2.0 * 0.14));
        let (l, r) = wheel_speeds(-2.0, &p);
        assert_eq!((l, r), (20.0 * 2.0 * 0.14, -20.0 * 2.0 * 0.14));

        // pi/2 itself still has its (tiny) forward component: the test is |a| <= pi/2.
        let (l, r) = wheel_speeds(FRAC_PI_2, &p);
        assert!(l + r > 0.0 && (l + r - 2.0 * 10.0 * FRAC_PI_2.cos()).abs() < 1e-14);
    }

    #[test]
    fn wheel_law_uses_the_parameters() {
        let p = ControllerParams {
            wheel_speed: 5.0,
            turn_gain: 10.0,
            wheel_base: 0.2,
            ..ControllerParams::default()
        };
        assert_eq!(wheel_speeds(0.0, &p), (5.0, 5.0));
        let turn = 10.0 * 3.0 * 0.2;
        assert_eq!(wheel_speeds(3.0, &p), (-turn, turn));
    }

    #[test]
    fn edges_skip_in_the_reference_and_steer_in_the_variant() {
        use Position::*;
        assert_eq!(
            edge_action(FrontInNest, false),
            EdgeAction::Skip {
                arm_half_turn: true
            }
        );
        for p in [LeftInSpot, RightInSpot, LeftInNest, RightInNest] {
            assert_eq!(
                edge_action(p, false),
                EdgeAction::Skip {
                    arm_half_turn: false
                }
            );
        }
        for p in [
            OutOfNest,
            InNest,
            InSpot,
            FrontInSpot,
            BackInSpot,
            BackInNest,
        ] {
            assert_eq!(edge_action(p, false), EdgeAction::None);
            assert_eq!(edge_action(p, true), EdgeAction::None);
        }
        assert_eq!(
            edge_action(FrontInNest, true),
            EdgeAction::Steer(-FRAC_PI_2)
        );
        assert_eq!(edge_action(RightInNest, true), EdgeAction::Steer(PI));
        assert_eq!(edge_action(LeftInNest, true), EdgeAction::Steer(0.0));
        assert_eq!(edge_action(LeftInSpot, true), EdgeAction::Steer(PI));
        assert_eq!(edge_action(RightInSpot, true), EdgeAction::Steer(0.0));
    }
}
