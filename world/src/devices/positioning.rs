//! ARGoS's positioning sensor: the robot's position and orientation, from the world's ground
//! truth, with ARGoS's noise when its table `[positioning]` sets a range
//! (`positioning_default_sensor.cpp`): the position gets three Uniform draws in
//! `pos_noise_range`; the orientation's angle (radians) one in `angle_noise_range` and its
//! axis three in `axis_noise_range`, and is rebuilt from them with the axis not normalised.

use serde::{Deserialize, Deserializer, Serialize};

use protocol::devices::positioning::{Config, Quaternion, Reading, Setting};

use super::noise::{self, Key, Purpose, Source};
use super::{Compare, Device, GoldenPart, Problem, View};
use crate::sim::motion::MotionModel;
use crate::sim::motion::dynamics2d::engine_angle;
use crate::sim::scenario::Scenario;

/// `[positioning]`: the noise alone, ARGoS's three ranges `[min, max]`; all `[0, 0]` (the
/// default): no noise and no draw.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// Metres, per axis.
    #[serde(default, skip_serializing_if = "noise::is_empty_range")]
    pub pos_noise_range: [f64; 2],
    /// Radians (ARGoS reads it so, although its help says degrees).
    #[serde(default, skip_serializing_if = "noise::is_empty_range")]
    pub angle_noise_range: [f64; 2],
    /// Per component of the rotation axis.
    #[serde(default, skip_serializing_if = "noise::is_empty_range")]
    pub axis_noise_range: [f64; 2],
}

impl Spec {
    /// Whether any range draws: ARGoS then perturbs the position and the orientation both.
    pub fn noisy(&self) -> bool {
        [
            self.pos_noise_range,
            self.angle_noise_range,
            self.axis_noise_range,
        ]
        .into_iter()
        .any(noise::spans)
    }
}

pub struct Model {
    spec: Spec,
    noisy: bool,
    noise: Source,
    /// Whether the bodies move by dynamics2d, whose yaw is the engine's own angle.
    engine_yaw: bool,
}

/// What the noisy sensor reads (`CPositioningDefaultSensor::Update`): the position plus a
/// draw per axis; the orientation through `ToAngleAxis`, a draw added to the angle and one to
/// each component of the axis, and `FromAngleAxis`.
fn perturbed(spec: &Spec, d: &mut noise::Draws, exact: &Reading) -> Reading {
    let mut position = exact.position;
    for p in &mut position {
        *p += d.uniform(spec.pos_noise_range);
    }
    let (mut angle, mut axis) = exact.orientation.angle_axis();
    angle += d.uniform(spec.angle_noise_range);
    for a in &mut axis {
        *a += d.uniform(spec.axis_noise_range);
    }
    Reading {
        position,
        orientation: Quaternion::from_angle_axis(angle, axis),
    }
}

/// The orientation ARGoS's dynamics2d engine gives a body of yaw `yaw` (rad): it keeps the
/// body's angle as `ToEulerAngles`' z angle of the orientation it was placed with
/// ([`engine_angle`]), and writes back `FromAngleAxis(angle, Z)` after every step
/// (`dynamics2d_single_body_object_model.cpp`). The round trip is why a robot placed at 270
/// degrees reads w > 0 (the angle became -90 degrees), and why a quaternion may differ from
/// the placed one in its last bit. Under the dynamics2d motion model the yaw already is the
/// engine's angle (`crate::sim::motion::dynamics2d`), turned on without wrapping, and the
/// reading is `FromAngleAxis(yaw, Z)` itself: past pi it has w < 0, as ARGoS's has.
pub fn orientation(yaw: f64) -> Quaternion {
    Quaternion::about_z(engine_angle(yaw))
}

impl Device for Model {
    type Spec = Spec;
    type Reading = Reading;
    type Setting = Setting;
    type Config = Config;
    type Scratch = ();
    type Slot = ();
    type GoldenCase = ();
    type GoldenFrame = Golden;

    fn check(spec: &Spec, _s: &Scenario) -> Result<(), Problem> {
        noise::check_range("pos_noise_range", spec.pos_noise_range)?;
        noise::check_range("angle_noise_range", spec.angle_noise_range)?;
        noise::check_range("axis_noise_range", spec.axis_noise_range)
    }

    fn config(_: &Spec, _s: &Scenario) -> Config {}

    fn new(spec: &Spec, s: &Scenario, _robots: usize) -> Model {
        Model {
            spec: spec.clone(),
            noisy: spec.noisy(),
            noise: Source::new(Purpose::POSITIONING),
            engine_yaw: matches!(s.motion, MotionModel::Dynamics2d { .. }),
        }
    }

    fn argos_default() -> Option<Spec> {
        Some(Spec::default())
    }

    fn noise(&mut self) -> Option<&mut Source> {
        Some(&mut self.noise)
    }

    const ARGOS_NOISE: &'static [&'static str] =
        &["pos_noise_range", "angle_noise_range", "axis_noise_range"];

    fn noise_key<'a>(spec: &'a mut Spec, name: &str) -> Option<Key<'a>> {
        Some(Key::Range(match name {
            "pos_noise_range" => &mut spec.pos_noise_range,
            "angle_noise_range" => &mut spec.angle_noise_range,
            _ => &mut spec.axis_noise_range,
        }))
    }

    fn channels(r: &Reading, out: &mut dyn FnMut(String, f64)) {
        for (k, p) in r.position.iter().enumerate() {
            out(format!("pose.position[{}]", k + 1), *p);
        }
        let q = &r.orientation;
        for (k, p) in [q.w, q.x, q.y, q.z].into_iter().enumerate() {
            out(format!("pose.orientation[{}]", k + 1), p);
        }
        for (k, p) in q.euler_zyx().into_iter().enumerate() {
            out(format!("pose.euler_zyx[{}]", k + 1), p);
        }
    }

    /// The body's origin on the floor (z = 0) and its orientation.
    fn sense(&self, v: &View<'_>, _: &mut (), _: &mut (), out: &mut Reading) {
        *out = Reading {
            position: [v.me.centre.x, v.me.centre.y, 0.0],
            orientation: if self.engine_yaw {
                Quaternion::about_z(v.me.yaw)
            } else {
                orientation(v.me.yaw)
            },
        };
        if self.noisy {
            let mut d = self.noise.draws(v.index);
            *out = perturbed(&self.spec, &mut d, out);
        }
    }

    fn compare(_: &Spec, g: &Golden, got: &Reading, c: &mut Compare<'_>) {
        let Some(want) = &g.pose else { return };
        c.count("positioning", 1);
        let (tol_cm, tol_angle) = (c.tol.distance_cm, c.tol.angle);
        let q = &got.orientation;
        let mut problems = Vec::new();
        for (axis, (w, h)) in ["x_cm", "y_cm", "z_cm"]
            .into_iter()
            .zip(want.position.iter().zip(&got.position))
        {
            problems.extend(c.check("positioning", axis, w * 100.0, h * 100.0, tol_cm));
        }
        for (part, (w, h)) in ["w", "x", "y", "z"]
            .into_iter()
            .zip(want.orientation.iter().zip([q.w, q.x, q.y, q.z]))
        {
            problems.extend(c.check("positioning", part, *w, h, tol_angle));
        }
        if let Some(euler) = &want.euler_zyx {
            for (name, (w, h)) in ["euler_z", "euler_y", "euler_x"]
                .into_iter()
                .zip(euler.iter().zip(q.euler_zyx()))
            {
                problems.extend(c.check("positioning", name, *w, h, tol_angle));
            }
        }
        c.outside_if("positioning", None, problems);
    }
}

/// ARGoS's reading in a golden frame (`pose`): what its Lua script read of
/// `robot.positioning`, and `orientation:toeulerangles()`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoldenPose {
    /// x, y, z, metres.
    pub position: [f64; 3],
    /// w, x, y, z.
    pub orientation: [f64; 4],
    /// z, y, x, rad.
    pub euler_zyx: Option<[f64; 3]>,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Golden {
    pub pose: Option<GoldenPose>,
}

impl GoldenPart for Golden {
    const KEYS: &'static [&'static str] = &["pose"];
    const SENSORS: &'static [&'static str] = &["positioning"];
    const FILES: &'static [&'static str] = &["positioning.json"];

    fn read<'de, D: Deserializer<'de>>(&mut self, _k: usize, d: D) -> Result<(), D::Error> {
        self.pose = Some(GoldenPose::deserialize(d)?);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `positioning_yaws`: from tick 1 on, the round trip through the body's angle.
    #[test]
    fn orientation_is_dynamics2d_s_round_trip() {
        // 270 degrees becomes -90: w > 0 (one bit below 1/sqrt(2)).
        let q = orientation(270f64.to_radians());
        let half = std::f64::consts::FRAC_1_SQRT_2;
        assert_eq!([q.w, q.z], [f64::from_bits(half.to_bits() - 1), -half]);
        // 10 degrees changes in the last bit of z.
        assert_eq!(orientation(10f64.to_radians()).z, 0.08715574274765815);
        assert_eq!(
            Quaternion::about_z(10f64.to_radians()).z,
            0.08715574274765817
        );
        // -180 keeps its sign, 180 its own.
        assert_eq!(orientation((-180f64).to_radians()).z, -1.0);
        assert_eq!(orientation(180f64.to_radians()).z, 1.0);
    }
}
