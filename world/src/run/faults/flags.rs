//! The command-line form of a schedule (`--kill ID@TICK`, `--hang ID@TICK[:SECS]`, `--resume`,
//! `--chaos`, `--kill-world`, `--respawn`, `--deadline`): parsed into a [`FaultSchedule`], and
//! written back for logs and reports.

use std::fmt;
use std::time::Duration;

use super::schedule::{check_deadline, check_robot, check_scalars};
use super::{DEFAULT_DEADLINE, FaultError, FaultSchedule, Hang, Kill, Resume};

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

pub(super) fn parse_at<'a>(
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
    if !protocol::is_step(tick) {
        return Err(FaultError::TickZero {
            flag,
            spec: spec.to_string(),
        });
    }
    Ok((robot, tick, tail))
}

impl FaultSchedule {
    /// Parses and validates `specs` for a run of `robots` robots. Errors name the flag and the
    /// value as given.
    pub fn parse(specs: &FaultSpecs, robots: u32) -> Result<FaultSchedule, FaultError> {
        let deadline = specs.deadline.unwrap_or(DEFAULT_DEADLINE);
        check_deadline(deadline)?;
        let chaos = specs.chaos.unwrap_or(0.0);
        check_scalars(chaos, specs.kill_world)?;

        let mut kills = Vec::new();
        for spec in &specs.kills {
            let (robot, tick, _) = parse_at("kill", spec, "")?;
            check_robot("kill", spec, robot, robots)?;
            kills.push(Kill { tick, robot });
        }
        kills.sort();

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

        let schedule = FaultSchedule {
            kills,
            hangs: hangs.into_iter().map(|(h, _)| h).collect(),
            chaos,
            kill_world: specs.kill_world,
            respawn: specs.respawn,
            deadline,
        };
        schedule.check(robots)?;
        Ok(schedule)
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
