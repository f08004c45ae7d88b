//! ARGoS's noise statistics (`noise.json`) replayed. ARGoS and the world draw from different
//! generators, so a noisy reading cannot match ARGoS's; what can match is each number's
//! distribution over many ticks. A noise case is run twice: without its noise for one tick,
//! whose numbers must equal ARGoS's noise-free ones exactly, and with it over the case's
//! ticks, whose statistics per number (a channel: `proximity[3].value`) must agree with
//! ARGoS's within bounds derived from the sample sizes:
//!
//! * the count of draws (a message's numbers exist only when it arrived): equal when ARGoS's
//!   is every tick, else within 4 standard errors of a binomial proportion;
//! * the mean: within 4 standard errors of the difference of two means (sqrt(s1²/n1 +
//!   s2²/n2)), or equal (to the tolerance) when neither spreads;
//! * the population standard deviation: within a relative 5/sqrt(n) of ARGoS's (4 standard
//!   errors of a sample deviation for the model's distributions: uniform, normal, a clamped
//!   mixture, a two-valued one);
//! * the extremes: within ARGoS's range widened on each side by a fifth of it or 4 of ARGoS's
//!   standard deviations, whichever is more (a sample's extremes wander, and the range
//!   noise's are heavy-tailed);
//! * the draws at the extremes (clamping piles up there): when ARGoS has a pile-up (more than
//!   1% of the draws), ours within 4 binomial standard errors of it; otherwise ours is no
//!   pile-up either.
//!
//! A case whose noise keeps draws over ticks (the wheels' actuator: a bias drawn once per
//! robot, a factor drawn at each call and kept until the next) has numbers whose mean, spread
//! and extremes over a run are themselves draws made once: one run's cannot be compared with
//! another's by the spread over ticks. Such a case is run over [`PER_RUN_SEEDS`] seeds besides
//! its own, and per number each of ARGoS's statistics (mean, population std, min, max) must lie
//! within 4 standard deviations of the world's over those runs, around their mean: ARGoS's run
//! must be one of the world's. The count of draws is compared as above.
//!
//! A number ARGoS does not list, of a device it lists numbers of, never changed there: ours
//! must not change either, and equal the noise-free value.

use std::collections::BTreeMap;

use serde::Deserialize;
use serde::de::IgnoredAny;

use protocol::{Command, SensorFrame};

use crate::sim::conformance::{CaseReport, GoldenCase, GoldenFile, Tolerances};
use crate::sim::scenario::Scenario;
use crate::sim::world::World;

/// ARGoS's statistics of one number over a noise case's ticks.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Channel {
    /// The number in the same case run without the noise attributes, tick 1.
    pub noise_free: f64,
    pub n: u64,
    pub mean: f64,
    /// Population standard deviation.
    pub std: f64,
    pub min: f64,
    pub max: f64,
    pub n_at_min: u64,
    pub n_at_max: u64,
    #[serde(rename = "histogram")]
    _histogram: Option<IgnoredAny>,
}

/// A case's `noise`: its ticks, and per robot (declaration order) the channels ARGoS lists.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NoiseCase {
    pub last_tick: u64,
    pub robots: Vec<BTreeMap<String, Channel>>,
    /// The seed ARGoS ran with, which the world's noise streams take too.
    pub seed: u64,
}

/// The statistics of our draws of one channel, as ARGoS's generator summarised its own.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    pub n: u64,
    pub mean: f64,
    pub std: f64,
    pub min: f64,
    pub max: f64,
    pub n_at_min: u64,
    pub n_at_max: u64,
}

impl Summary {
    pub fn of(values: &[f64]) -> Summary {
        let n = values.len();
        if n == 0 {
            return Summary {
                n: 0,
                mean: 0.0,
                std: 0.0,
                min: 0.0,
                max: 0.0,
                n_at_min: 0,
                n_at_max: 0,
            };
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Summary {
            n: n as u64,
            mean,
            std: var.sqrt(),
            min,
            max,
            n_at_min: values.iter().filter(|v| **v == min).count() as u64,
            n_at_max: values.iter().filter(|v| **v == max).count() as u64,
        }
    }
}

/// One channel's comparison, as `launch conformance` prints it.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct NoiseLine {
    pub robot: String,
    pub channel: String,
    /// ARGoS's n, mean, std, min, max, then ours.
    pub argos: [f64; 5],
    pub ours: [f64; 5],
    /// The largest accepted difference of the means and of the deviations.
    pub mean_tol: f64,
    pub std_tol: f64,
    pub problems: Vec<String>,
}

/// The device a channel's path names (`rab` of `rab[1].range` and `rab#count`).
fn device_of(path: &str) -> &str {
    path.split(['[', '.', '#']).next().unwrap_or(path)
}

/// Why a number ARGoS reads has no counterpart in the world's reading, if it has none.
fn not_carried(path: &str) -> Option<&'static str> {
    path.ends_with(".vertical_bearing")
        .then_some("the messages here carry no vertical bearing (the world is flat)")
}

/// The runs over other seeds that give the world's distribution of a run's statistics, for a
/// case whose noise keeps draws over ticks.
pub const PER_RUN_SEEDS: u64 = 100;

/// A channel of a case whose noise keeps draws over ticks: ARGoS's statistics against ours
/// over the case's ticks (`ours`, the count) and over [`PER_RUN_SEEDS`] runs (`runs`, each
/// run's summary); the accepted differences of the mean and of the std, and the problems.
pub fn compare_per_run(
    want: &Channel,
    ours: &Summary,
    runs: &[Summary],
    ticks: u64,
    tol: f64,
) -> (f64, f64, Vec<String>) {
    // The count as for any channel (it has no part drawn once).
    let mut problems: Vec<String> = compare_count(want, ours.n, ticks).into_iter().collect();
    let mut accepted = [0.0; 4];
    let stats = [
        (
            "mean",
            want.mean,
            runs.iter().map(|r| r.mean).collect::<Vec<_>>(),
        ),
        ("std", want.std, runs.iter().map(|r| r.std).collect()),
        ("min", want.min, runs.iter().map(|r| r.min).collect()),
        ("max", want.max, runs.iter().map(|r| r.max).collect()),
    ];
    for (k, (name, argos, of_runs)) in stats.into_iter().enumerate() {
        let over = Summary::of(&of_runs);
        accepted[k] = 4.0 * over.std + tol * over.mean.abs().max(1.0);
        // NaN (a statistic of no draws) is outside.
        let off = (argos - over.mean).abs();
        if off > accepted[k] || off.is_nan() {
            problems.push(format!(
                "{name}: ARGoS {argos}, ours {} ± {} over {} runs (accepted difference {:.3e})",
                over.mean, over.std, over.n, accepted[k]
            ));
        }
    }
    (accepted[0], accepted[1], problems)
}

/// Whether two numbers agree to the tolerance, relative above 1.
fn near(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * a.abs().max(b.abs()).max(1.0)
}

/// 4 standard errors of a binomial count `k` of `n` (of two such counts' difference), and 1.
fn binomial(k: f64, n: f64) -> f64 {
    let p = (k / n).clamp(0.0, 1.0);
    4.0 * (2.0 * n * p * (1.0 - p)).sqrt() + 1.0
}

/// Our count of draws of a channel (`ours`) against ARGoS's, over `ticks` ticks.
fn compare_count(want: &Channel, ours: u64, ticks: u64) -> Option<String> {
    let (na, no) = (want.n as f64, ours as f64);
    if want.n == ticks || want.n == 0 {
        (ours != want.n).then(|| format!("n: ARGoS {}, ours {ours}", want.n))
    } else {
        ((na - no).abs() > binomial(na, ticks as f64)).then(|| {
            format!(
                "n: ARGoS {}, ours {ours} (a proportion of {ticks} ticks)",
                want.n
            )
        })
    }
}

/// Our statistics of one channel against ARGoS's, over `ticks` ticks.
pub fn compare(want: &Channel, ours: &Summary, ticks: u64, tol: f64) -> (f64, f64, Vec<String>) {
    let mut problems: Vec<String> = compare_count(want, ours.n, ticks).into_iter().collect();
    let (na, no) = (want.n as f64, ours.n as f64);
    if ours.n == 0 || want.n == 0 {
        return (0.0, 0.0, problems);
    }
    // A deviation within the tolerance is the rounding of summing equal numbers.
    let spread = want.std.max(ours.std) > tol * want.mean.abs().max(1.0);
    let mean_tol = if spread {
        4.0 * (want.std.powi(2) / na + ours.std.powi(2) / no).sqrt()
    } else {
        tol * want.mean.abs().max(1.0)
    };
    if (want.mean - ours.mean).abs() > mean_tol || ours.mean.is_nan() {
        problems.push(format!(
            "mean: ARGoS {}, ours {} (accepted difference {mean_tol:.3e})",
            want.mean, ours.mean
        ));
    }
    let std_tol = if spread {
        5.0 / na.sqrt() * want.std.max(ours.std)
    } else {
        0.0
    };
    if spread && ((want.std - ours.std).abs() > std_tol || ours.std.is_nan()) {
        problems.push(format!(
            "std: ARGoS {}, ours {} (accepted difference {std_tol:.3e})",
            want.std, ours.std
        ));
    }
    let widen = if spread {
        ((want.max - want.min) * 0.2).max(4.0 * want.std)
    } else {
        tol * want.min.abs().max(want.max.abs()).max(1.0)
    };
    if ours.min < want.min - widen || ours.max > want.max + widen {
        problems.push(format!(
            "range: ARGoS [{}, {}], ours [{}, {}]",
            want.min, want.max, ours.min, ours.max
        ));
    }
    if spread {
        for (end, a, o) in [
            ("min", want.n_at_min, ours.n_at_min),
            ("max", want.n_at_max, ours.n_at_max),
        ] {
            let (a, o) = (a as f64, o as f64);
            let pile = 0.01 * na;
            let bad = if a > pile {
                (a / na - o / no).abs() * na > binomial(a, na)
            } else {
                o > pile.max(1.0) + binomial(pile, na)
            };
            if bad {
                problems.push(format!(
                    "draws at the {end}: ARGoS {a} of {na}, ours {o} of {no}"
                ));
            }
        }
    }
    (mean_tol, std_tol, problems)
}

/// Every channel of each robot's frames over a run of `ticks` ticks of `case` in `scenario`
/// (noise drawn from `seed`'s streams): by robot, each channel's values in tick order.
fn run(
    file: &GoldenFile,
    case: &GoldenCase,
    scenario: &Scenario,
    seed: u64,
    ticks: u64,
) -> Result<Vec<BTreeMap<String, Vec<f64>>>, String> {
    let mut world = World::with_poses(scenario, &case.poses());
    world.seed_noise(seed);
    let n = world.robot_count();
    let mut frames = vec![SensorFrame::EMPTY; n];
    let mut commands: Vec<Command> = (1..=n as u32).map(Command::idle).collect();
    let mut channels = vec![BTreeMap::<String, Vec<f64>>::new(); n];
    while world.tick() < ticks {
        let producing = world.tick() + 1;
        for (k, cmd) in commands.iter_mut().enumerate() {
            cmd.tick = world.tick();
            case.command(k, producing, cmd);
            case.devices.scripted(case.robots[k].number, producing, cmd);
        }
        world.step(&commands, &mut frames).map_err(|e| {
            format!(
                "{}: case `{}`: the world refused tick {producing}: {e}",
                file.file, case.name
            )
        })?;
        for (k, frame) in frames.iter().enumerate() {
            scenario.devices.channels(frame, &mut |path, v| {
                channels[k].entry(path).or_default().push(v);
            });
        }
    }
    Ok(channels)
}

/// Replays a noise case into `report`: the noise-free numbers exactly, the noisy ones by
/// their statistics ([`compare`]), one [`NoiseLine`] per channel ARGoS lists.
pub fn replay(
    file: &GoldenFile,
    case: &GoldenCase,
    noise: &NoiseCase,
    scenario: &Scenario,
    tol: &Tolerances,
    report: &mut CaseReport,
) {
    let mut exact = scenario.clone();
    exact.devices.noiseless();
    let free = match run(file, case, &exact, noise.seed, 1) {
        Ok(c) => c,
        Err(e) => {
            report.error = Some(e);
            return;
        }
    };
    let noisy = match run(file, case, scenario, noise.seed, noise.last_tick) {
        Ok(c) => c,
        Err(e) => {
            report.error = Some(e);
            return;
        }
    };
    let tol = tol.value;
    // For noise kept over ticks, every run's statistics, by robot and channel.
    let mut runs: Vec<BTreeMap<String, Vec<Summary>>> = vec![BTreeMap::new(); case.robots.len()];
    if scenario.devices.noise_kept_over_ticks() {
        for k in 1..=PER_RUN_SEEDS {
            let seed = noise.seed.wrapping_add(k);
            let channels = match run(file, case, scenario, seed, noise.last_tick) {
                Ok(c) => c,
                Err(e) => {
                    report.error = Some(e);
                    return;
                }
            };
            for (r, channels) in channels.into_iter().enumerate() {
                for (path, values) in channels {
                    runs[r].entry(path).or_default().push(Summary::of(&values));
                }
            }
        }
    }
    let devices: std::collections::BTreeSet<&str> = noise
        .robots
        .iter()
        .flat_map(|r| r.keys().map(|p| device_of(p)))
        .collect();
    for (k, robot) in case.robots.iter().enumerate() {
        let listed = noise.robots.get(k).cloned().unwrap_or_default();
        for (path, want) in &listed {
            let mut problems = Vec::new();
            match free[k].get(path).and_then(|v| v.first()) {
                Some(v) if near(want.noise_free, *v, tol) => {}
                Some(v) => {
                    problems.push(format!("noise-free: ARGoS {}, ours {v}", want.noise_free))
                }
                None => {
                    if let Some(why) = not_carried(path) {
                        report.skipped.push(format!("{} {path}: {why}", robot.id));
                        continue;
                    }
                    problems.push("noise-free: no such number in our reading".into());
                }
            }
            let values = noisy[k].get(path).map_or(&[][..], Vec::as_slice);
            let ours = Summary::of(values);
            let (mean_tol, std_tol, more) = match runs.get(k).and_then(|r| r.get(path)) {
                Some(of_runs) => compare_per_run(want, &ours, of_runs, noise.last_tick, tol),
                None => compare(want, &ours, noise.last_tick, tol),
            };
            problems.extend(more);
            report.noise.push(NoiseLine {
                robot: robot.id.clone(),
                channel: path.clone(),
                argos: [want.n as f64, want.mean, want.std, want.min, want.max],
                ours: [ours.n as f64, ours.mean, ours.std, ours.min, ours.max],
                mean_tol,
                std_tol,
                problems,
            });
        }
        // What ARGoS does not list of the devices it lists never changed there.
        for (path, values) in &noisy[k] {
            if listed.contains_key(path) || !devices.contains(device_of(path)) {
                continue;
            }
            let base = free[k].get(path).and_then(|v| v.first()).copied();
            let changed = values
                .iter()
                .any(|v| base.is_none_or(|b| !near(b, *v, tol)));
            if changed {
                let s = Summary::of(values);
                report.noise.push(NoiseLine {
                    robot: robot.id.clone(),
                    channel: path.clone(),
                    argos: [0.0; 5],
                    ours: [s.n as f64, s.mean, s.std, s.min, s.max],
                    mean_tol: 0.0,
                    std_tol: 0.0,
                    problems: vec![format!(
                        "ARGoS's never differs from the noise-free {base:?}; ours does"
                    )],
                });
            }
        }
    }
    let checked = report.noise.len() as u64;
    let bad: Vec<(String, String, String)> = report
        .noise
        .iter()
        .filter(|l| !l.problems.is_empty())
        .map(|l| (l.robot.clone(), l.channel.clone(), l.problems.join("; ")))
        .collect();
    let stats = report.stats("noise");
    stats.readings = checked;
    for (robot, channel, what) in bad {
        report.outside(
            noise.last_tick,
            &robot,
            "noise",
            None,
            format!("{channel}: {what}"),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn channel(n: u64, mean: f64, std: f64, min: f64, max: f64) -> Channel {
        Channel {
            noise_free: 0.0,
            n,
            mean,
            std,
            min,
            max,
            n_at_min: 1,
            n_at_max: 1,
            _histogram: None,
        }
    }

    /// `noise_wheels_actuator`: fb5 calls once and keeps one draw for 300 ticks, so its mean
    /// is one draw and its std 0; fb1 calls every step around a bias of its own.
    #[test]
    fn a_run_s_statistics_are_compared_with_the_world_s_runs() {
        let kept = |v: f64| Summary {
            n: 300,
            mean: v,
            std: 0.0,
            min: v,
            max: v,
            n_at_min: 300,
            n_at_max: 300,
        };
        // The world's runs of fb5: each one draw, about 10 +- 1.4.
        let runs: Vec<Summary> = (0..100)
            .map(|k| kept(10.0 + 1.4 * ((k % 7) as f64 - 3.0) / 2.0))
            .collect();
        let mut argos = channel(300, 8.41, 0.0, 8.41, 8.41);
        argos.n_at_min = 300;
        argos.n_at_max = 300;
        assert!(
            compare_per_run(&argos, &kept(9.5), &runs, 300, 1e-6)
                .2
                .is_empty()
        );
        // Far outside what the runs' means spread over: a model of another size.
        let far = channel(300, 30.0, 0.0, 30.0, 30.0);
        assert!(
            !compare_per_run(&far, &kept(9.5), &runs, 300, 1e-6)
                .2
                .is_empty()
        );
        // Runs that draw anew every tick spread where ARGoS's run does not.
        let spread: Vec<Summary> = runs
            .iter()
            .map(|r| Summary {
                std: 1.0 + 0.01 * r.mean,
                min: r.mean - 3.0,
                max: r.mean + 3.0,
                ..r.clone()
            })
            .collect();
        let problems = compare_per_run(&argos, &kept(9.5), &spread, 300, 1e-6).2;
        assert!(
            problems.iter().any(|p| p.starts_with("std:")),
            "{problems:?}"
        );
        // Fewer draws than ticks where ARGoS drew every tick.
        let mut fewer = kept(9.5);
        fewer.n = 290;
        assert!(
            !compare_per_run(&argos, &fewer, &runs, 300, 1e-6)
                .2
                .is_empty()
        );
    }

    #[test]
    fn a_summary_is_the_population_s() {
        let s = Summary::of(&[0.0, 0.0, 1.0, 3.0]);
        assert_eq!((s.n, s.mean, s.min, s.max), (4, 1.0, 0.0, 3.0));
        assert_eq!(s.std, 1.5f64.sqrt());
        assert_eq!((s.n_at_min, s.n_at_max), (2, 1));
    }

    #[test]
    fn statistics_agree_within_the_sample_s_bounds_and_not_beyond() {
        // Uniform[-0.05, 0.05] over 2000 draws: std 0.0289, a mean's SE 6.5e-4.
        let argos = channel(2000, 0.4787, 0.0287, 0.4272, 0.5271);
        let ours = |mean, std| Summary {
            n: 2000,
            mean,
            std,
            min: 0.4271,
            max: 0.5270,
            n_at_min: 1,
            n_at_max: 1,
        };
        assert!(
            compare(&argos, &ours(0.4781, 0.0290), 2000, 1e-6)
                .2
                .is_empty()
        );
        // 0.005 off is about 7 standard errors.
        assert!(
            !compare(&argos, &ours(0.4837, 0.0290), 2000, 1e-6)
                .2
                .is_empty()
        );
        // Twice the spread.
        assert!(
            !compare(&argos, &ours(0.4787, 0.0574), 2000, 1e-6)
                .2
                .is_empty()
        );
        // A pile-up ARGoS does not have.
        let mut piled = ours(0.4787, 0.0287);
        piled.n_at_max = 900;
        assert!(!compare(&argos, &piled, 2000, 1e-6).2.is_empty());
        // Fewer draws than ticks where ARGoS drew every tick.
        let mut fewer = ours(0.4787, 0.0287);
        fewer.n = 1990;
        assert!(!compare(&argos, &fewer, 2000, 1e-6).2.is_empty());
    }
}
