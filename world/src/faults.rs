//! Fault schedules: which agent is killed, hung or resumed at which tick, chaos kills, and the
//! world's own death.
//!
//! Pure data and pure functions, shared by every transport, so that the in-process oracle and
//! the distributed run inject exactly the same faults at exactly the same ticks.
//!
//! # Semantics (what both transports agree on)
//!
//! Tick `t`'s faults are injected after the frames of tick `t` are computed and before they are
//! exchanged ([`crate::session::Transport::before_exchange`]). Ticks start at 1.
//!
//! - **Kill** `ID@T`: the agent is killed (SIGKILL in a distributed run) at the start of tick
//!   `T`; the robot is failed at tick `T`, whatever the detection latency, so the digest is
//!   reproducible. With `--respawn` the robot does not fail: a new agent continues from the
//!   controller snapshot of tick `T - 1` and answers tick `T`'s frame, which is what the dead
//!   one would have done, so the digest is the fault-free one.
//! - **Chaos** `RATE`: at every tick, after the scheduled kills, with probability `RATE` one
//!   live robot is killed, chosen uniformly among the live ones. The draw is a pure function
//!   of (run seed, tick, live set), see [`chaos_victim`].
//! - **Hang** `ID@T` (SIGSTOP at the start of tick `T`). The lockstep world waits for the hung
//!   agent's answer to tick `T` for at most the deadline, so a hang is decided at tick `T`:
//!   - `ID@T:SECS` (resumed, SIGCONT, after `SECS` seconds of wall time): if `SECS` is shorter
//!     than the deadline the agent answers late and nothing changes; otherwise the robot fails
//!     as unresponsive at tick `T`.
//!   - `ID@T` with `--resume ID@R`: the world cannot reach tick `R > T` before the deadline has
//!     expired at tick `T`, so the robot fails as unresponsive at tick `T` (and SIGCONT is sent
//!     at tick `R`, to an agent whose robot is already failed). `R == T` resumes at once: no
//!     effect.
//!   - `ID@T` never resumed: unresponsive at tick `T`.
//!
//!   A hang's outcome thus depends on wall time only through `SECS` versus the deadline: a
//!   margin of a few tens of milliseconds either way makes it reproducible. The in-process
//!   transport applies the predicted outcome ([`Hang::fails`]).
//! - **Kill world** `T`: the world process is killed at the start of tick `T`; the run ends
//!   without a result.

use std::fmt;
use std::time::Duration;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// How long the world waits for an agent's answer before it declares it unresponsive.
pub const DEFAULT_DEADLINE: Duration = Duration::from_secs(2);

/// Key-derivation constant for the chaos generator: chaos never shares a stream with the
/// placement or with any controller.
const CHAOS_KEY: u64 = 0x6368_616f_735f_6b31; // "chaos_k1"

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FaultError {
    #[error("--{flag} {spec:?}: expected ID@TICK{extra}, e.g. `3@100`")]
    Malformed {
        flag: &'static str,
        spec: String,
        extra: &'static str,
    },
    #[error("--{flag} {spec:?}: {field} {problem}")]
    Field {
        flag: &'static str,
        spec: String,
        /// `ID`, `TICK` or `SECS`.
        field: &'static str,
        problem: String,
    },
    #[error("--{flag} {spec:?}: robot {robot} does not exist (robots are 1..={robots})")]
    NoSuchRobot {
        flag: &'static str,
        spec: String,
        robot: u32,
        robots: u32,
    },
    #[error("--{flag} {spec:?}: tick 0 never runs (the first exchanged tick is 1)")]
    TickZero { flag: &'static str, spec: String },
    #[error(
        "--resume {spec:?}: robot {robot} is not hung at tick {tick} (add --hang {robot}@TICK with TICK <= {tick})"
    )]
    ResumeWithoutHang { spec: String, robot: u32, tick: u64 },
    #[error(
        "--hang {spec:?}: robot {robot} is already hung since tick {since} and not resumed before"
    )]
    HangWhileHung {
        spec: String,
        robot: u32,
        since: u64,
    },
    #[error(
        "--hang {spec:?}: a hang with a duration needs no --resume, but --resume {robot}@{resume} follows it"
    )]
    DoubleResume {
        spec: String,
        robot: u32,
        resume: u64,
    },
    #[error(
        "--kill {spec:?}: robot {robot} is already killed at tick {first}; a second kill needs --respawn"
    )]
    KilledTwice {
        spec: String,
        robot: u32,
        first: u64,
    },
    #[error("--chaos {0}: the rate is a probability per tick, in [0, 1]")]
    ChaosRate(f64),
    #[error(
        "--deadline {}: must be more than 0 and at most {} seconds",
        .0.as_secs_f64(),
        protocol::args::MAX_SECONDS
    )]
    Deadline(Duration),
    #[error("--kill-world 0: tick 0 never runs (the first exchanged tick is 1)")]
    KillWorldTickZero,
}

/// When a hung agent is resumed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Resume {
    /// SIGCONT at the start of this tick (`--resume ID@TICK`).
    AtTick(u64),
    /// SIGCONT after this much wall time (`--hang ID@TICK:SECS`).
    After(Duration),
    /// Stopped until the run ends.
    Never,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hang {
    pub robot: u32,
    pub tick: u64,
    pub resume: Resume,
}

impl Hang {
    /// Whether the hang makes the robot unresponsive (at [`Hang::tick`]) under `deadline`.
    pub fn fails(&self, deadline: Duration) -> bool {
        match self.resume {
            Resume::AtTick(t) => t > self.tick,
            Resume::After(d) => d >= deadline,
            Resume::Never => true,
        }
    }
}

/// A scheduled kill: robot `robot`'s agent dies at the start of tick `tick`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Kill {
    pub tick: u64,
    pub robot: u32,
}

/// Every fault of a run, validated.
#[derive(Clone, Debug, PartialEq)]
pub struct FaultSchedule {
    /// Sorted by tick, then robot.
    pub kills: Vec<Kill>,
    /// Sorted by tick, then robot.
    pub hangs: Vec<Hang>,
    /// Probability per tick of one chaos kill; 0 for none.
    pub chaos: f64,
    pub kill_world: Option<u64>,
    /// Restart killed agents from their last committed snapshot.
    pub respawn: bool,
    /// How long the world waits for an answer before declaring an agent unresponsive.
    pub deadline: Duration,
}

impl Default for FaultSchedule {
    fn default() -> Self {
        FaultSchedule {
            kills: Vec::new(),
            hangs: Vec::new(),
            chaos: 0.0,
            kill_world: None,
            respawn: false,
            deadline: DEFAULT_DEADLINE,
        }
    }
}

/// The command-line form of a schedule, before validation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FaultSpecs {
    pub kills: Vec<String>,
    pub hangs: Vec<String>,
    pub resumes: Vec<String>,
    pub chaos: Option<f64>,
    pub kill_world: Option<u64>,
    pub respawn: bool,
    /// [`DEFAULT_DEADLINE`] when `None`.
    pub deadline: Option<Duration>,
}

fn parse_at<'a>(
    flag: &'static str,
    spec: &'a str,
    extra: &'static str,
) -> Result<(u32, u64, Option<&'a str>), FaultError> {
    let malformed = || FaultError::Malformed {
        flag,
        spec: spec.to_string(),
        extra,
    };
    let (id, rest) = spec.trim().split_once('@').ok_or_else(malformed)?;
    let (tick, tail) = match rest.split_once(':') {
        Some((t, d)) if !extra.is_empty() => (t, Some(d)),
        Some(_) => return Err(malformed()),
        None => (rest, None),
    };
    let field = |field: &'static str, problem: String| FaultError::Field {
        flag,
        spec: spec.to_string(),
        field,
        problem,
    };
    let robot: u32 = id.trim().parse().map_err(|_| {
        field(
            "ID",
            format!("{:?} is not a robot id (1 to {})", id.trim(), u32::MAX),
        )
    })?;
    let tick: u64 = tick.trim().parse().map_err(|_| {
        field(
            "TICK",
            format!("{:?} is not a tick (1 to {})", tick.trim(), u64::MAX),
        )
    })?;
    if tick == 0 {
        return Err(FaultError::TickZero {
            flag,
            spec: spec.to_string(),
        });
    }
    Ok((robot, tick, tail))
}

fn check_robot(flag: &'static str, spec: &str, robot: u32, robots: u32) -> Result<(), FaultError> {
    if robot == 0 || robot > robots {
        return Err(FaultError::NoSuchRobot {
            flag,
            spec: spec.to_string(),
            robot,
            robots,
        });
    }
    Ok(())
}

impl FaultSchedule {
    /// Parses and validates `specs` for a run of `robots` robots.
    pub fn parse(specs: &FaultSpecs, robots: u32) -> Result<FaultSchedule, FaultError> {
        let deadline = match specs.deadline {
            None => DEFAULT_DEADLINE,
            Some(d) if !d.is_zero() && d.as_secs_f64() <= protocol::args::MAX_SECONDS => d,
            Some(d) => return Err(FaultError::Deadline(d)),
        };
        let chaos = specs.chaos.unwrap_or(0.0);
        if !(0.0..=1.0).contains(&chaos) {
            return Err(FaultError::ChaosRate(chaos));
        }
        if specs.kill_world == Some(0) {
            return Err(FaultError::KillWorldTickZero);
        }

        let mut kills = Vec::new();
        for spec in &specs.kills {
            let (robot, tick, _) = parse_at("kill", spec, "")?;
            check_robot("kill", spec, robot, robots)?;
            kills.push((Kill { tick, robot }, spec));
        }
        kills.sort_by_key(|(k, _)| *k);
        if !specs.respawn {
            for (i, (k, spec)) in kills.iter().enumerate() {
                if let Some((first, _)) = kills[..i].iter().find(|(f, _)| f.robot == k.robot) {
                    return Err(FaultError::KilledTwice {
                        spec: spec.to_string(),
                        robot: k.robot,
                        first: first.tick,
                    });
                }
            }
        }

        let mut hangs: Vec<(Hang, &String)> = Vec::new();
        for spec in &specs.hangs {
            let (robot, tick, secs) = parse_at("hang", spec, "[:SECS]")?;
            check_robot("hang", spec, robot, robots)?;
            let resume = match secs {
                None => Resume::Never,
                Some(s) => Resume::After(protocol::args::seconds(s).map_err(|problem| {
                    FaultError::Field {
                        flag: "hang",
                        spec: spec.clone(),
                        field: "SECS",
                        problem,
                    }
                })?),
            };
            hangs.push((
                Hang {
                    robot,
                    tick,
                    resume,
                },
                spec,
            ));
        }
        hangs.sort_by_key(|(h, _)| (h.tick, h.robot));

        let mut resumes = Vec::new();
        for spec in &specs.resumes {
            let (robot, tick, _) = parse_at("resume", spec, "")?;
            check_robot("resume", spec, robot, robots)?;
            resumes.push((robot, tick, spec));
        }
        resumes.sort_by_key(|(r, t, _)| (*t, *r));
        // Each resume closes the latest hang of its robot at or before its tick.
        for (robot, tick, spec) in resumes {
            let open = hangs
                .iter_mut()
                .rev()
                .find(|(h, _)| h.robot == robot && h.tick <= tick);
            match open {
                Some((h, hspec)) => match h.resume {
                    Resume::Never => h.resume = Resume::AtTick(tick),
                    Resume::After(_) => {
                        return Err(FaultError::DoubleResume {
                            spec: hspec.to_string(),
                            robot,
                            resume: tick,
                        });
                    }
                    Resume::AtTick(_) => {
                        return Err(FaultError::ResumeWithoutHang {
                            spec: spec.clone(),
                            robot,
                            tick,
                        });
                    }
                },
                None => {
                    return Err(FaultError::ResumeWithoutHang {
                        spec: spec.clone(),
                        robot,
                        tick,
                    });
                }
            }
        }
        // A robot cannot be hung again before it is resumed.
        for (i, (h, spec)) in hangs.iter().enumerate() {
            for (prev, _) in &hangs[..i] {
                if prev.robot != h.robot {
                    continue;
                }
                let still_hung = match prev.resume {
                    Resume::AtTick(r) => r > h.tick,
                    // Resumed in wall time, within the tick when it is shorter than the
                    // deadline; otherwise the robot is failed and a second hang is moot.
                    Resume::After(_) => prev.tick == h.tick,
                    Resume::Never => true,
                };
                if still_hung {
                    return Err(FaultError::HangWhileHung {
                        spec: spec.to_string(),
                        robot: h.robot,
                        since: prev.tick,
                    });
                }
            }
        }

        Ok(FaultSchedule {
            kills: kills.into_iter().map(|(k, _)| k).collect(),
            hangs: hangs.into_iter().map(|(h, _)| h).collect(),
            chaos,
            kill_world: specs.kill_world,
            respawn: specs.respawn,
            deadline,
        })
    }

    /// Whether the schedule injects nothing.
    pub fn is_empty(&self) -> bool {
        self.kills.is_empty()
            && self.hangs.is_empty()
            && self.chaos == 0.0
            && self.kill_world.is_none()
    }
}

impl fmt::Display for FaultSchedule {
    /// The schedule in its command-line form, for logs and reports.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut parts = Vec::new();
        for k in &self.kills {
            parts.push(format!("--kill {}@{}", k.robot, k.tick));
        }
        for h in &self.hangs {
            match h.resume {
                Resume::After(d) => {
                    parts.push(format!("--hang {}@{}:{}", h.robot, h.tick, d.as_secs_f64()))
                }
                Resume::AtTick(r) => {
                    parts.push(format!("--hang {}@{}", h.robot, h.tick));
                    parts.push(format!("--resume {}@{}", h.robot, r));
                }
                Resume::Never => parts.push(format!("--hang {}@{}", h.robot, h.tick)),
            }
        }
        if self.chaos > 0.0 {
            parts.push(format!("--chaos {}", self.chaos));
        }
        if let Some(t) = self.kill_world {
            parts.push(format!("--kill-world {t}"));
        }
        if self.respawn {
            parts.push("--respawn".to_string());
        }
        parts.push(format!("--deadline {}", self.deadline.as_secs_f64()));
        f.write_str(&parts.join(" "))
    }
}

/// The chaos draw for `tick`: with probability `rate`, one robot of `live` (ids in ascending
/// order), chosen uniformly. A pure function of (seed, tick, live set, rate): the generator is
/// ChaCha8 keyed from the run seed, on the stream numbered `tick`, so no earlier draw matters.
pub fn chaos_victim(seed: u64, tick: u64, rate: f64, live: &[u32]) -> Option<u32> {
    if rate <= 0.0 || live.is_empty() {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ CHAOS_KEY);
    rng.set_stream(tick);
    // 53 random bits as a uniform value in [0, 1): explicit, so it never depends on how a
    // library version maps bits to floats.
    let u = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    if u >= rate {
        return None;
    }
    // Lemire's multiply-shift: uniform enough (bias below 2^-32 for any swarm size).
    let i = ((rng.next_u64() as u128 * live.len() as u128) >> 64) as usize;
    Some(live[i])
}

/// One thing to do at the start of a tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FaultAction {
    /// SIGKILL robot `robot`'s agent. `chaos` says it was drawn by `--chaos`. With `respawn`
    /// the robot does not fail: a new agent takes over from the last snapshot.
    Kill {
        robot: u32,
        chaos: bool,
        respawn: bool,
    },
    /// SIGSTOP the agent. `fails` is the predicted outcome under the deadline (see the module
    /// documentation); `resume_after` is set for a hang resumed in wall time.
    Stop {
        robot: u32,
        fails: bool,
        resume_after: Option<Duration>,
    },
    /// SIGCONT the agent (`--resume ID@TICK`).
    Continue { robot: u32 },
    /// Kill the world process.
    KillWorld,
}

/// Turns a schedule into the actions of each tick, tracking which robots are still live (the
/// chaos draw depends on it). Each transport owns one and tells it about every loss it
/// reports, so the live set is the world's.
#[derive(Clone, Debug)]
pub struct FaultInjector {
    schedule: FaultSchedule,
    seed: u64,
    live: Vec<bool>,
    next_kill: usize,
    next_hang: usize,
    last_tick: u64,
}

impl FaultInjector {
    pub fn new(schedule: FaultSchedule, seed: u64, robots: u32) -> FaultInjector {
        FaultInjector {
            schedule,
            seed,
            live: vec![true; robots as usize],
            next_kill: 0,
            next_hang: 0,
            last_tick: 0,
        }
    }

    pub fn schedule(&self) -> &FaultSchedule {
        &self.schedule
    }

    pub fn is_live(&self, robot: u32) -> bool {
        self.live
            .get((robot as usize).wrapping_sub(1))
            .copied()
            .unwrap_or(false)
    }

    /// Robots still live, in ascending id order.
    pub fn live_robots(&self) -> Vec<u32> {
        (1..=self.live.len() as u32)
            .filter(|&r| self.is_live(r))
            .collect()
    }

    /// A loss found by other means (a crash, an unresponsive agent): no more faults for it.
    pub fn note_lost(&mut self, robot: u32) {
        if let Some(l) = self.live.get_mut((robot as usize).wrapping_sub(1)) {
            *l = false;
        }
    }

    /// Whether tick `tick` may bring any action, without taking them: a transport sends no
    /// frame early at such a tick, so that a fault strikes before the tick's frames go out, as
    /// in process.
    pub fn may_act_at(&self, tick: u64) -> bool {
        let s = &self.schedule;
        s.kill_world == Some(tick)
            || s.kills[self.next_kill.min(s.kills.len())..]
                .iter()
                .take_while(|k| k.tick <= tick)
                .any(|k| k.tick == tick)
            || s.hangs[self.next_hang.min(s.hangs.len())..]
                .iter()
                .take_while(|h| h.tick <= tick)
                .any(|h| h.tick == tick)
            || s.hangs.iter().any(|h| h.resume == Resume::AtTick(tick))
            || (s.chaos > 0.0
                && chaos_victim(self.seed, tick, s.chaos, &self.live_robots()).is_some())
    }

    /// The actions of tick `tick`, in this order: the world's kill, scheduled kills (by
    /// robot), the chaos kill, hangs (by robot), resumes. Ticks must be asked in increasing
    /// order (each at most once). Kills (without respawn) and failing hangs take the robot
    /// out of the live set at once; actions for robots no longer live are dropped, except
    /// resumes, so no stopped process is left behind.
    pub fn at_tick(&mut self, tick: u64) -> Vec<FaultAction> {
        debug_assert!(tick > self.last_tick, "ticks asked out of order");
        self.last_tick = tick;
        let mut actions = Vec::new();
        if self.schedule.kill_world == Some(tick) {
            actions.push(FaultAction::KillWorld);
        }
        let respawn = self.schedule.respawn;
        while let Some(k) = self.schedule.kills.get(self.next_kill).copied() {
            if k.tick > tick {
                break;
            }
            self.next_kill += 1;
            if k.tick == tick && self.is_live(k.robot) {
                actions.push(FaultAction::Kill {
                    robot: k.robot,
                    chaos: false,
                    respawn,
                });
                if !respawn {
                    self.note_lost(k.robot);
                }
            }
        }
        if self.schedule.chaos > 0.0 {
            let live = self.live_robots();
            if let Some(robot) = chaos_victim(self.seed, tick, self.schedule.chaos, &live) {
                actions.push(FaultAction::Kill {
                    robot,
                    chaos: true,
                    respawn,
                });
                if !respawn {
                    self.note_lost(robot);
                }
            }
        }
        let deadline = self.schedule.deadline;
        while let Some(h) = self.schedule.hangs.get(self.next_hang).copied() {
            if h.tick > tick {
                break;
            }
            self.next_hang += 1;
            if h.tick == tick && self.is_live(h.robot) {
                let fails = h.fails(deadline);
                actions.push(FaultAction::Stop {
                    robot: h.robot,
                    fails,
                    resume_after: match h.resume {
                        Resume::After(d) => Some(d),
                        _ => None,
                    },
                });
                if fails {
                    self.note_lost(h.robot);
                }
            }
        }
        for h in &self.schedule.hangs {
            if let Resume::AtTick(r) = h.resume
                && r == tick
            {
                actions.push(FaultAction::Continue { robot: h.robot });
            }
        }
        actions
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn specs() -> FaultSpecs {
        FaultSpecs::default()
    }

    fn parse(s: FaultSpecs) -> Result<FaultSchedule, FaultError> {
        FaultSchedule::parse(&s, 10)
    }

    #[test]
    fn parses_kills_hangs_and_resumes() {
        let s = parse(FaultSpecs {
            kills: vec!["3@200".into(), " 1@100 ".into()],
            hangs: vec!["4@50".into(), "5@60:0.25s".into(), "6@70:3".into()],
            resumes: vec!["4@80".into()],
            chaos: Some(0.01),
            kill_world: Some(900),
            respawn: false,
            deadline: Some(Duration::from_millis(500)),
        })
        .unwrap();
        assert_eq!(
            s.kills,
            vec![
                Kill {
                    tick: 100,
                    robot: 1
                },
                Kill {
                    tick: 200,
                    robot: 3
                }
            ]
        );
        assert_eq!(s.hangs[0].resume, Resume::AtTick(80));
        assert_eq!(s.hangs[1].resume, Resume::After(Duration::from_millis(250)));
        assert_eq!(s.deadline, Duration::from_millis(500));
        assert!(s.hangs[0].fails(s.deadline));
        assert!(!s.hangs[1].fails(s.deadline));
        assert!(s.hangs[2].fails(s.deadline));
        assert_eq!(s.kill_world, Some(900));
        assert_eq!(
            s.to_string(),
            "--kill 1@100 --kill 3@200 --hang 4@50 --resume 4@80 --hang 5@60:0.25 \
             --hang 6@70:3 --chaos 0.01 --kill-world 900 --deadline 0.5"
        );
    }

    #[test]
    fn default_deadline_is_two_seconds() {
        assert_eq!(parse(specs()).unwrap().deadline, Duration::from_secs(2));
        assert!(parse(specs()).unwrap().is_empty());
    }

    #[test]
    fn rejects_malformed_specs() {
        for bad in ["3", "3@5:1"] {
            let e = parse(FaultSpecs {
                kills: vec![bad.into()],
                ..specs()
            })
            .unwrap_err();
            assert!(
                matches!(e, FaultError::Malformed { flag: "kill", .. }),
                "{bad}: {e}"
            );
            assert!(e.to_string().contains("expected ID@TICK"), "{e}");
        }
        // Each field is named with the value it was given.
        for (bad, field) in [
            ("3@", "TICK"),
            ("@5", "ID"),
            ("x@5", "ID"),
            ("3@five", "TICK"),
            ("3@5@6", "TICK"),
            ("-1@5", "ID"),
            ("4294967296@5", "ID"),
            ("3@18446744073709551616", "TICK"),
        ] {
            let e = parse(FaultSpecs {
                kills: vec![bad.into()],
                ..specs()
            })
            .unwrap_err();
            assert!(
                matches!(e, FaultError::Field { flag: "kill", field: f, .. } if f == field),
                "{bad}: {e}"
            );
            assert!(
                e.to_string()
                    .starts_with(&format!("--kill {bad:?}: {field} ")),
                "{e}"
            );
        }
        for secs in ["soon", "1e300", "nan", "inf", "-1", "86401"] {
            let spec = format!("3@50:{secs}");
            let e = parse(FaultSpecs {
                hangs: vec![spec.clone()],
                ..specs()
            })
            .unwrap_err();
            assert!(
                matches!(
                    e,
                    FaultError::Field {
                        flag: "hang",
                        field: "SECS",
                        ..
                    }
                ),
                "{spec}: {e}"
            );
            let text = e.to_string();
            assert!(text.contains(&spec) && text.contains(secs), "{text}");
        }
    }

    #[test]
    fn rejects_out_of_range_robots_and_tick_zero() {
        for (flag, spec) in [("kill", "11@5"), ("kill", "0@5"), ("hang", "11@5")] {
            let mut s = specs();
            if flag == "kill" {
                s.kills.push(spec.into());
            } else {
                s.hangs.push(spec.into());
            }
            let e = parse(s).unwrap_err();
            assert!(
                matches!(e, FaultError::NoSuchRobot { robots: 10, .. }),
                "{e}"
            );
            assert!(e.to_string().contains("robots are 1..=10"), "{e}");
        }
        let e = parse(FaultSpecs {
            kills: vec!["3@0".into()],
            ..specs()
        })
        .unwrap_err();
        assert!(matches!(e, FaultError::TickZero { .. }), "{e}");
        let e = parse(FaultSpecs {
            kill_world: Some(0),
            ..specs()
        })
        .unwrap_err();
        assert_eq!(e, FaultError::KillWorldTickZero);
    }

    #[test]
    fn rejects_resume_without_hang() {
        for (hangs, resume) in [
            (vec![], "3@10"),
            (vec!["3@20".to_string()], "3@10"),
            (vec!["4@5".to_string()], "3@10"),
        ] {
            let e = parse(FaultSpecs {
                hangs,
                resumes: vec![resume.into()],
                ..specs()
            })
            .unwrap_err();
            assert!(
                matches!(
                    e,
                    FaultError::ResumeWithoutHang {
                        robot: 3,
                        tick: 10,
                        ..
                    }
                ),
                "{e}"
            );
        }
        // Two resumes of one hang.
        let e = parse(FaultSpecs {
            hangs: vec!["3@5".into()],
            resumes: vec!["3@10".into(), "3@12".into()],
            ..specs()
        })
        .unwrap_err();
        assert!(
            matches!(e, FaultError::ResumeWithoutHang { tick: 12, .. }),
            "{e}"
        );
        // A timed hang with a resume too.
        let e = parse(FaultSpecs {
            hangs: vec!["3@5:0.1".into()],
            resumes: vec!["3@10".into()],
            ..specs()
        })
        .unwrap_err();
        assert!(matches!(e, FaultError::DoubleResume { .. }), "{e}");
    }

    #[test]
    fn hang_again_only_after_resume() {
        let e = parse(FaultSpecs {
            hangs: vec!["3@5".into(), "3@9".into()],
            ..specs()
        })
        .unwrap_err();
        assert!(
            matches!(e, FaultError::HangWhileHung { since: 5, .. }),
            "{e}"
        );
        let ok = parse(FaultSpecs {
            hangs: vec!["3@5".into(), "3@9".into(), "3@7:0.1".into()],
            resumes: vec!["3@5".into()],
            ..specs()
        });
        assert!(ok.is_ok(), "{ok:?}");
    }

    #[test]
    fn second_kill_needs_respawn() {
        let two = vec!["3@5".to_string(), "3@9".to_string()];
        let e = parse(FaultSpecs {
            kills: two.clone(),
            ..specs()
        })
        .unwrap_err();
        assert!(matches!(e, FaultError::KilledTwice { first: 5, .. }), "{e}");
        assert!(
            parse(FaultSpecs {
                kills: two,
                respawn: true,
                ..specs()
            })
            .is_ok()
        );
    }

    #[test]
    fn rejects_bad_rates_and_deadlines() {
        for r in [-0.1, 1.5, f64::NAN] {
            assert!(matches!(
                parse(FaultSpecs {
                    chaos: Some(r),
                    ..specs()
                }),
                Err(FaultError::ChaosRate(_))
            ));
        }
        for d in [Duration::ZERO, Duration::from_secs(86_401), Duration::MAX] {
            assert!(matches!(
                parse(FaultSpecs {
                    deadline: Some(d),
                    ..specs()
                }),
                Err(FaultError::Deadline(_))
            ));
        }
    }

    #[test]
    fn chaos_is_a_pure_function_of_seed_tick_and_live_set() {
        let live: Vec<u32> = (1..=20).collect();
        let draws: Vec<_> = (1..2000).map(|t| chaos_victim(7, t, 0.01, &live)).collect();
        // Same inputs, any order of asking: the same victims.
        for t in (1..2000).rev() {
            assert_eq!(chaos_victim(7, t, 0.01, &live), draws[t as usize - 1]);
        }
        let kills = draws.iter().flatten().count();
        assert!(
            (5..=45).contains(&kills),
            "{kills} kills in 1999 ticks at 1%"
        );
        // Another seed draws differently.
        let other: Vec<_> = (1..2000).map(|t| chaos_victim(8, t, 0.01, &live)).collect();
        assert_ne!(draws, other);
        // Victims are live robots; rate 0 and 1 are exact.
        let some = [2u32, 9, 17];
        for t in 1..500 {
            assert!(chaos_victim(3, t, 1.0, &some).is_some_and(|v| some.contains(&v)));
            assert_eq!(chaos_victim(3, t, 0.0, &some), None);
            assert_eq!(chaos_victim(3, t, 1.0, &[]), None);
        }
    }

    #[test]
    fn chaos_victims_are_uniform() {
        let live: Vec<u32> = (1..=10).collect();
        let mut counts = [0u32; 10];
        for t in 1..=20_000 {
            counts[chaos_victim(11, t, 1.0, &live).unwrap() as usize - 1] += 1;
        }
        for c in counts {
            assert!((1700..2300).contains(&c), "{counts:?}");
        }
    }

    #[test]
    fn injector_kills_each_robot_once_and_tracks_the_live_set() {
        let schedule = parse(FaultSpecs {
            kills: vec!["2@3".into()],
            hangs: vec!["4@3".into(), "5@4:0.1".into()],
            resumes: vec!["4@6".into()],
            chaos: Some(0.2),
            kill_world: Some(50),
            ..specs()
        })
        .unwrap();
        let run = || {
            let mut inj = FaultInjector::new(schedule.clone(), 42, 10);
            let actions: Vec<_> = (1..=60).map(|t| (t, inj.at_tick(t))).collect();
            (actions, inj.live_robots())
        };
        let (actions, live) = run();
        assert_eq!(run(), (actions.clone(), live.clone()));
        let tick3 = &actions[2].1;
        assert_eq!(
            tick3[0],
            FaultAction::Kill {
                robot: 2,
                chaos: false,
                respawn: false
            }
        );
        assert!(tick3.contains(&FaultAction::Stop {
            robot: 4,
            fails: true,
            resume_after: None
        }));
        assert!(actions[5].1.contains(&FaultAction::Continue { robot: 4 }));
        assert_eq!(actions[49].1[0], FaultAction::KillWorld);
        let mut killed = Vec::new();
        for (_, a) in &actions {
            for a in a {
                if let FaultAction::Kill { robot, .. } = a {
                    assert!(!killed.contains(robot), "robot {robot} killed twice");
                    killed.push(*robot);
                }
            }
        }
        assert!(killed.len() >= 3, "{killed:?}");
        assert!(!live.contains(&2) && !live.contains(&4));
        for r in &killed {
            assert!(!live.contains(r));
        }
    }

    /// A transport sends frames early only at ticks `may_act_at` calls quiet: it must never
    /// call a tick quiet that brings an action, and it must call most ticks quiet.
    #[test]
    fn ticks_with_actions_are_never_called_quiet() {
        let schedule = parse(FaultSpecs {
            kills: vec!["2@3".into(), "7@9".into()],
            hangs: vec!["4@3".into(), "5@4:0.1".into()],
            resumes: vec!["4@6".into()],
            chaos: Some(0.05),
            kill_world: Some(50),
            ..specs()
        })
        .unwrap();
        let mut inj = FaultInjector::new(schedule, 42, 10);
        let mut quiet = 0;
        for t in 1..=60 {
            let may = inj.may_act_at(t);
            let acts = !inj.at_tick(t).is_empty();
            assert!(may || !acts, "tick {t} brings actions but was called quiet");
            quiet += usize::from(!may);
        }
        assert!(quiet > 40, "only {quiet} of 60 ticks quiet");
        let none = FaultInjector::new(parse(specs()).unwrap(), 1, 10);
        assert!((1..=100).all(|t| !none.may_act_at(t)));
    }

    #[test]
    fn with_respawn_kills_keep_robots_live() {
        let schedule = parse(FaultSpecs {
            kills: vec!["2@3".into(), "2@5".into()],
            chaos: Some(0.5),
            respawn: true,
            ..specs()
        })
        .unwrap();
        let mut inj = FaultInjector::new(schedule, 1, 4);
        let mut kills = 0;
        for t in 1..=100 {
            for a in inj.at_tick(t) {
                assert!(matches!(a, FaultAction::Kill { respawn: true, .. }));
                kills += 1;
            }
        }
        assert!(kills > 30);
        assert_eq!(inj.live_robots(), vec![1, 2, 3, 4]);
    }
}

#[cfg(feature = "server")]
pub use distributed::{FaultFlags, FaultyShm, RespawnRequest};

/// The distributed run's side: real signals to the agents' processes, sent by the world
/// server at the start of the scheduled tick (it knows every agent's pid from the join).
///
/// - A kill is SIGKILL, then a wait (bounded) until the process is gone or a zombie; the
///   robot fails at the scheduled tick whatever that wait measured, which is the detection
///   latency in the fault log.
/// - With `--respawn`, the world frees the robot's slot, stores the snapshot of the last
///   committed tick in it, asks the launcher for a new agent (a `respawn {..}` event line on
///   stdout), and waits for it to join before the tick's frames go out: the new agent
///   answers this tick's frame from the snapshot, so nothing of the robot is lost.
/// - A hang is SIGSTOP (and a wait until the process is stopped); the exchange's deadline
///   decides whether the robot fails. `ID@TICK:SECS` hangs are resumed by a timer thread,
///   `--resume` ones at their tick; every agent still stopped is resumed when the run ends,
///   so that it sees the end and exits.
/// - `--kill-world` is the world sending itself SIGKILL at the start of that tick.
#[cfg(feature = "server")]
mod distributed {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::thread::JoinHandle;
    use std::time::{Duration, Instant};

    use nix::sys::signal::{Signal, kill};
    use nix::unistd::Pid;
    use protocol::{Command, SensorFrame, SnapshotRef};
    use serde::{Deserialize, Serialize};

    use super::{FaultAction, FaultInjector, FaultSchedule, FaultSpecs};
    use crate::server::ShmTransport;
    use crate::session::{FaultRecord, LossCause, RobotLoss, Transport, TransportError};

    /// How long a killed process may take to disappear before the world stops watching (it
    /// fails the robot at the scheduled tick either way).
    const KILL_WAIT: Duration = Duration::from_secs(1);
    /// How long a SIGSTOPped process may take to stop.
    const STOP_WAIT: Duration = Duration::from_millis(200);
    /// How long the world waits for a respawned agent to join.
    const RESPAWN_TIMEOUT: Duration = Duration::from_secs(10);

    /// The fault flags the world server takes (its `--deadline` is its own).
    #[derive(clap::Args, Clone, Debug, Default, PartialEq)]
    pub struct FaultFlags {
        /// SIGKILL robot ID's agent at the start of TICK; the robot fails at that tick
        /// (repeatable).
        #[arg(long = "kill", value_name = "ID@TICK")]
        pub kills: Vec<String>,
        /// SIGSTOP robot ID's agent at the start of TICK (repeatable). With `:SECS` it gets
        /// SIGCONT after SECS seconds of wall time: shorter than the deadline changes
        /// nothing, longer makes the robot fail as unresponsive at TICK.
        #[arg(long = "hang", value_name = "ID@TICK[:SECS]")]
        pub hangs: Vec<String>,
        /// SIGCONT a hung agent at the start of TICK (repeatable). The lockstep world cannot
        /// reach a later tick before the deadline expires, so a hang resumed at a later tick
        /// always fails the robot (as unresponsive, at the hang's tick).
        #[arg(long = "resume", value_name = "ID@TICK")]
        pub resumes: Vec<String>,
        /// Each tick, kill one random live agent with this probability (drawn from the run
        /// seed, reproducible).
        #[arg(long, value_name = "RATE")]
        pub chaos: Option<f64>,
        /// SIGKILL the world process at the start of TICK: the run ends without a result.
        #[arg(long, value_name = "TICK")]
        pub kill_world: Option<u64>,
        /// Start a new agent for every killed one, resuming from the controller snapshot of
        /// the last committed tick: the robot carries on as if nothing happened.
        #[arg(long)]
        pub respawn: bool,
    }

    impl FaultFlags {
        pub fn specs(&self, deadline: Duration) -> FaultSpecs {
            FaultSpecs {
                kills: self.kills.clone(),
                hangs: self.hangs.clone(),
                resumes: self.resumes.clone(),
                chaos: self.chaos,
                kill_world: self.kill_world,
                respawn: self.respawn,
                deadline: Some(deadline),
            }
        }

        /// The flags again, for handing them to another process.
        pub fn to_args(&self) -> Vec<String> {
            let mut out = Vec::new();
            for k in &self.kills {
                out.extend(["--kill".to_string(), k.clone()]);
            }
            for h in &self.hangs {
                out.extend(["--hang".to_string(), h.clone()]);
            }
            for r in &self.resumes {
                out.extend(["--resume".to_string(), r.clone()]);
            }
            if let Some(c) = self.chaos {
                out.extend(["--chaos".to_string(), c.to_string()]);
            }
            if let Some(t) = self.kill_world {
                out.extend(["--kill-world".to_string(), t.to_string()]);
            }
            if self.respawn {
                out.push("--respawn".to_string());
            }
            out
        }
    }

    /// The world's request to the launcher: start a new agent for `robot` (event `respawn`).
    #[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
    pub struct RespawnRequest {
        pub robot: u32,
        pub tick: u64,
    }

    /// Waits until `pid` is gone or a zombie; returns how long that took.
    fn await_gone(pid: u32, sent: Instant) -> Option<Duration> {
        while sent.elapsed() < KILL_WAIT {
            match crate::server::procs::state(pid) {
                None | Some('Z') | Some('X') => return Some(sent.elapsed()),
                _ => std::thread::sleep(Duration::from_micros(200)),
            }
        }
        None
    }

    fn await_stopped(pid: u32) -> bool {
        let sent = Instant::now();
        while sent.elapsed() < STOP_WAIT {
            match crate::server::procs::state(pid) {
                Some('T') | Some('t') => return true,
                None | Some('Z') | Some('X') => return false,
                _ => std::thread::sleep(Duration::from_micros(200)),
            }
        }
        false
    }

    fn signal(pid: u32, sig: Signal) {
        if pid == 0 {
            return;
        }
        if let Err(e) = kill(Pid::from_raw(pid as i32), sig) {
            tracing::warn!(pid, "cannot send {sig}: {e}");
        }
    }

    /// The world server's transport with a fault schedule.
    pub struct FaultyShm {
        /// `None` only once finished. Dropped after our own Drop has resumed stopped agents.
        inner: Option<ShmTransport>,
        injector: FaultInjector,
        /// Per robot: the snapshot reference of its last committed command (the bytes stay
        /// in the robot's snapshot area until a respawn checks and hands them over).
        snapshots: Vec<SnapshotRef>,
        /// Per robot: its agent is SIGSTOPped and not resumed yet.
        stopped: Vec<bool>,
        timers: Vec<JoinHandle<()>>,
        cancel: Arc<AtomicBool>,
        notes: Vec<FaultRecord>,
        /// Whether a launcher reads our event lines (and so can respawn agents).
        events: bool,
        /// The last tick asked about early frames, and whether it may bring a fault.
        quiet_tick: Option<(u64, bool)>,
    }

    impl FaultyShm {
        pub fn new(
            inner: ShmTransport,
            schedule: FaultSchedule,
            seed: u64,
            events: bool,
        ) -> FaultyShm {
            let robots = inner.robot_count();
            if schedule.respawn && !events {
                tracing::warn!(
                    "--respawn needs a launcher to start new agents; without one a killed robot fails"
                );
            }
            FaultyShm {
                inner: Some(inner),
                injector: FaultInjector::new(schedule, seed, robots as u32),
                snapshots: vec![SnapshotRef::NONE; robots],
                stopped: vec![false; robots],
                timers: Vec::new(),
                cancel: Arc::new(AtomicBool::new(false)),
                notes: Vec::new(),
                events,
                quiet_tick: None,
            }
        }

        pub fn inner_mut(&mut self) -> &mut ShmTransport {
            self.inner
                .as_mut()
                .expect("the transport lives until finish")
        }

        /// Ends the run: resumes every stopped agent (so it sees the end), then lets the
        /// inner transport tell the agents and wait for them.
        pub fn finish(mut self) {
            self.release();
            if let Some(inner) = self.inner.take() {
                inner.finish();
            }
        }

        fn inner(&self) -> &ShmTransport {
            self.inner
                .as_ref()
                .expect("the transport lives until finish")
        }

        fn release(&mut self) {
            self.cancel.store(true, Ordering::SeqCst);
            for t in self.timers.drain(..) {
                let _ = t.join();
            }
            let Some(inner) = self.inner.as_ref() else {
                return;
            };
            for i in 0..self.stopped.len() {
                if std::mem::take(&mut self.stopped[i]) {
                    signal(inner.agent_pid(i), Signal::SIGCONT);
                }
            }
        }

        fn kill_agent(&mut self, robot: u32) -> Option<Duration> {
            let i = robot as usize - 1;
            let pid = self.inner().agent_pid(i);
            let sent = Instant::now();
            signal(pid, Signal::SIGKILL);
            self.stopped[i] = false;
            let took = await_gone(pid, sent);
            if took.is_none() {
                tracing::warn!(
                    robot,
                    pid,
                    "a killed agent is still there after {KILL_WAIT:?}"
                );
            }
            took
        }

        /// Replaces robot `robot`'s dead agent: frees its slot with the last committed
        /// snapshot, asks the launcher for a new agent, and waits for it to join.
        fn respawn(&mut self, robot: u32, tick: u64) -> Result<u32, String> {
            let i = robot as usize - 1;
            // Tick 1 has no committed tick before it: the new agent starts fresh.
            let (from, snapshot) = if tick > 1 {
                (tick - 1, self.snapshots[i])
            } else {
                (0, SnapshotRef::NONE)
            };
            let control = self.inner().control();
            // Bytes that changed since their tick was committed are no state to restart from.
            let resumable = control.set_resume(i, from, &snapshot);
            control.release_slot(i);
            resumable.map_err(|e| format!("robot {robot} cannot be resumed: {e}"))?;
            if !self.events {
                return Err("no launcher to start a new agent".to_string());
            }
            crate::server::progress::emit("respawn", &RespawnRequest { robot, tick });
            let until = Instant::now() + RESPAWN_TIMEOUT;
            loop {
                let control = self.inner().control();
                let bell = control.world_bell();
                if let Some(version) = control.agent_protocol(i) {
                    let pid = control.agent_pid(i);
                    let claim = self.inner_mut().claim_respawned(i, version, pid);
                    let control = self.inner().control();
                    return match claim {
                        Ok(()) => {
                            control.accept(i);
                            control.ring();
                            Ok(pid)
                        }
                        Err(reason) => {
                            control.refuse(i, &reason);
                            control.ring();
                            Err(format!("the new agent (pid {pid}) was refused: {reason}"))
                        }
                    };
                }
                let now = Instant::now();
                if now >= until {
                    return Err(format!("no new agent joined within {RESPAWN_TIMEOUT:?}"));
                }
                control.wait_world_bell(bell, (until - now).min(Duration::from_millis(20)));
            }
        }
    }

    impl Drop for FaultyShm {
        fn drop(&mut self) {
            // An error or a panic: resume stopped agents before the inner transport tells
            // them the run is over.
            self.release();
        }
    }

    impl Transport for FaultyShm {
        fn name(&self) -> &'static str {
            self.inner().name()
        }

        fn early_frames(
            &mut self,
            tick: u64,
            ready: &[SensorFrame],
            live: &[bool],
        ) -> Result<(), TransportError> {
            let acts = match self.quiet_tick {
                Some((t, acts)) if t == tick => acts,
                _ => {
                    let acts = self.injector.may_act_at(tick);
                    self.quiet_tick = Some((tick, acts));
                    acts
                }
            };
            if acts {
                return Ok(());
            }
            self.inner_mut().early_frames(tick, ready, live)
        }

        fn before_exchange(&mut self, tick: u64) -> Vec<RobotLoss> {
            let mut losses = self.inner_mut().before_exchange(tick);
            for action in self.injector.at_tick(tick) {
                match action {
                    FaultAction::KillWorld => {
                        tracing::warn!(tick, "--kill-world: the world kills itself");
                        let _ = nix::sys::signal::raise(Signal::SIGKILL);
                    }
                    FaultAction::Kill {
                        robot,
                        chaos,
                        respawn,
                    } => {
                        let took = self.kill_agent(robot);
                        let detection_ms = took.map(|d| d.as_secs_f64() * 1e3);
                        tracing::info!(robot, tick, chaos, ?detection_ms, "killed an agent");
                        if respawn {
                            let started = Instant::now();
                            match self.respawn(robot, tick) {
                                Ok(pid) => {
                                    tracing::info!(
                                        robot,
                                        tick,
                                        pid,
                                        ms = started.elapsed().as_secs_f64() * 1e3,
                                        "a new agent took over"
                                    );
                                    self.notes.push(FaultRecord {
                                        tick,
                                        robot,
                                        kind: LossCause::Respawned,
                                        detection_ms,
                                    });
                                    continue;
                                }
                                Err(e) => {
                                    tracing::warn!(robot, tick, "respawn failed: {e}");
                                    self.injector.note_lost(robot);
                                }
                            }
                        }
                        losses.push(RobotLoss {
                            robot,
                            cause: LossCause::Killed,
                            detection_ms,
                        });
                    }
                    FaultAction::Stop {
                        robot,
                        resume_after,
                        ..
                    } => {
                        let i = robot as usize - 1;
                        let pid = self.inner().agent_pid(i);
                        signal(pid, Signal::SIGSTOP);
                        self.stopped[i] = true;
                        if !await_stopped(pid) {
                            tracing::warn!(
                                robot,
                                pid,
                                "a hung agent did not stop in {STOP_WAIT:?}"
                            );
                        }
                        tracing::info!(robot, tick, pid, ?resume_after, "hung an agent");
                        if let Some(after) = resume_after {
                            let cancel = self.cancel.clone();
                            self.timers.push(std::thread::spawn(move || {
                                let until = Instant::now() + after;
                                while Instant::now() < until && !cancel.load(Ordering::SeqCst) {
                                    std::thread::sleep(
                                        (until - Instant::now()).min(Duration::from_millis(5)),
                                    );
                                }
                                signal(pid, Signal::SIGCONT);
                            }));
                        }
                    }
                    FaultAction::Continue { robot } => {
                        let i = robot as usize - 1;
                        if std::mem::take(&mut self.stopped[i]) {
                            signal(self.inner().agent_pid(i), Signal::SIGCONT);
                            tracing::info!(robot, tick, "resumed an agent");
                        }
                    }
                }
            }
            losses
        }

        fn exchange(
            &mut self,
            tick: u64,
            frames: &[SensorFrame],
            live: &[bool],
            commands: &mut [Command],
        ) -> Result<Vec<RobotLoss>, TransportError> {
            let losses = self.inner_mut().exchange(tick, frames, live, commands)?;
            for l in &losses {
                self.injector.note_lost(l.robot);
            }
            for (i, c) in commands.iter().enumerate() {
                // A malformed snapshot (counted by the world) is no state to restart from.
                if live[i] && c.tick == tick && c.snapshot.in_bounds() {
                    self.snapshots[i] = c.snapshot;
                }
            }
            Ok(losses)
        }

        fn fault_notes(&mut self) -> Vec<FaultRecord> {
            let mut notes = self.inner_mut().fault_notes();
            notes.append(&mut self.notes);
            notes
        }
    }
}
