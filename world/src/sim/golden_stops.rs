//! The golden cases where ARGoS itself stops (a non-zero `argos_exit_code`): not failures of
//! the world, but not cases without a check either. Each is checked against what the world
//! does with the same input instead (`docs/argos.md`, *Differences*):
//!
//! * ARGoS refused the file at start-up (it stopped before any controller's `init()`, so the
//!   case has no readings at all: no floor under ground sensors, an implementation ARGoS does
//!   not have): the world must refuse the case too, with its own reason ([`Stop::Refuses`]);
//! * ARGoS died in a step reading a floor image's pixel beyond the image ("Unable to access
//!   image pixel"): the world reads on, each ground sensor beyond the image reading the image's
//!   pixel nearest it, and the case's readings are those the world must give
//!   ([`Stop::ReadsOn`], [`beyond_image`]).
//!
//! Any other stop has no check and refuses its case with ARGoS's message.

use crate::devices::{GoldenFrames, Specs};
use crate::sim::conformance::{GoldenFrame, GoldenRobot, GoldenTick};
use crate::sim::floor::FloorImage;

/// What ARGoS said when it stopped, and what the world must do with the case instead.
#[derive(Clone, Debug, PartialEq)]
pub struct ArgosStop {
    /// ARGoS's exit code and its innermost message (the last line of its nested errors).
    pub message: String,
    pub then: Stop,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// ARGoS refused the file at start-up: the world refuses it too.
    Refuses,
    /// ARGoS died reading a ground pixel beyond its floor image: the world reads on.
    ReadsOn,
}

/// ARGoS's message for a stop: the exit code and the innermost of the nested errors it
/// printed (the first says only "Failed to initialize the space").
pub fn message(exit_code: i64, stderr: &str) -> String {
    let last = stderr.lines().rev().find(|l| !l.trim().is_empty());
    format!(
        "ARGoS stopped with exit code {exit_code} ({})",
        last.map_or("no message", str::trim)
    )
}

/// What a case ARGoS stopped on checks, from ARGoS's output: `before_init` when its
/// controllers' `init()` never ran (the case has no readings, not even tick 0's). `Err` with
/// the message for a stop the world has no check of.
pub fn classify(exit_code: i64, stderr: &str, before_init: bool) -> Result<ArgosStop, String> {
    let message = message(exit_code, stderr);
    let then = if before_init {
        Stop::Refuses
    } else if stderr.contains("Unable to access image pixel") {
        Stop::ReadsOn
    } else {
        return Err(format!(
            "{message}: no check of what the world does instead is known"
        ));
    };
    Ok(ArgosStop { message, then })
}

/// The readings a case whose ground sensors look beyond its floor image must give, at ticks
/// `1..=ticks`, its robots standing where they were placed: each sensor of the declared ground
/// devices reads the pixel nearest it (the point moved into the image, half a pixel inside its
/// edge), the motor ground sensors its grey level and the base ground sensors that
/// thresholded. `size` is the arena's (ARGoS stretches the image over it about the origin).
pub fn beyond_image(
    robots: &[GoldenRobot],
    specs: &Specs,
    image: &FloorImage,
    size: [f64; 2],
    ticks: u64,
) -> Vec<GoldenTick> {
    use crate::devices::{base_ground, motor_ground};
    let pixel = [
        size[0] / f64::from(image.width()),
        size[1] / f64::from(image.height()),
    ];
    let nearest = |r: &GoldenRobot, o: [f64; 2]| {
        let (sin, cos) = r.yaw_deg.to_radians().sin_cos();
        let p = [r.x + cos * o[0] - sin * o[1], r.y + sin * o[0] + cos * o[1]];
        let inside = |a: usize| {
            let half = size[a] * 0.5;
            p[a].clamp(-half + pixel[a] * 0.5, half - pixel[a] * 0.5)
        };
        image.reading(size, inside(0), inside(1))
    };
    let ring = |r: &GoldenRobot, offsets: &[[f64; 2]], grey: &dyn Fn(f64) -> f64| {
        offsets
            .iter()
            .map(|o| motor_ground::GoldenSensor {
                value: grey(nearest(r, *o)),
                offset: [o[0] * 100.0, o[1] * 100.0],
            })
            .collect::<Vec<_>>()
    };
    let frame = |r: &GoldenRobot| {
        let mut devices = GoldenFrames::default();
        if let Some(g) = &specs.motor_ground {
            devices.motor_ground.motor_ground = Some(ring(r, &g.offsets, &|v| v));
        }
        if specs.base_ground.is_some() {
            devices.base_ground.base_ground = Some(ring(
                r,
                &protocol::devices::base_ground::OFFSETS,
                &base_ground::black_or_white,
            ));
        }
        GoldenFrame {
            devices,
            ..GoldenFrame::default()
        }
    };
    (1..=ticks)
        .map(|tick| GoldenTick {
            tick,
            robots: robots.iter().map(|r| Some(frame(r))).collect(),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::base_ground;
    use crate::sim::scenario::Scenario;

    #[test]
    fn the_innermost_message_and_the_check_of_each_stop() {
        let stderr = "[FATAL] Failed to initialize the space.\n[FATAL] No floor entity has been added to the arena.";
        let s = classify(1, stderr, true).unwrap();
        assert_eq!(s.then, Stop::Refuses);
        assert_eq!(
            s.message,
            "ARGoS stopped with exit code 1 ([FATAL] No floor entity has been added to the arena.)"
        );
        let pixel = "[FATAL] Unable to access image pixel at (8,4). Image size (8,8)";
        assert_eq!(classify(1, pixel, false).unwrap().then, Stop::ReadsOn);
        let other = classify(1, "[FATAL] something else", false).unwrap_err();
        assert!(other.contains("something else"), "{other}");
    }

    fn golden_floor(name: &str) -> FloorImage {
        let p = crate::sim::conformance::shipped_dir()
            .join("generator/floors")
            .join(name);
        FloorImage::load(&p).expect("the golden floor")
    }

    /// `ground_pattern_at_plus_edge`: base sensor 1 at x = 2.0, the +x edge of a 4 m arena
    /// over an 8-pixel image: it reads the last column's pixel, where ARGoS stops.
    #[test]
    fn a_sensor_beyond_the_image_reads_the_pixel_nearest_it() {
        let image = golden_floor("pattern_8x8.png");
        let size = [4.0, 4.0];
        let robot = GoldenRobot {
            id: "fb1".into(),
            number: 1,
            x: 1.92,
            y: 0.25,
            yaw_deg: 0.0,
        };
        let mut specs = Scenario::default_landmarks().devices;
        specs.base_ground = Some(Default::default());
        let ticks = beyond_image(std::slice::from_ref(&robot), &specs, &image, size, 2);
        assert_eq!(ticks.len(), 2);
        let frame = ticks[1].robots[0].as_ref().unwrap();
        let base = frame.devices.base_ground.base_ground.as_ref().unwrap();
        assert_eq!(base.len(), 8);
        let edge = image.reading(size, 1.99, 0.25);
        assert_eq!(base[0].value, base_ground::black_or_white(edge));
        assert_eq!(base[0].offset, [8.0, 0.0]);
        let motor = frame.devices.motor_ground.motor_ground.as_ref().unwrap();
        assert_eq!(
            motor[0].value,
            image.reading(size, 1.92 + 0.063, 0.25 + 0.0116)
        );
        assert!(image.pixel(size, 2.0, 0.25).is_none(), "where ARGoS stops");
    }
}
