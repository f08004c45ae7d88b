//! A run's faults as data: the kills, hangs and resumes by tick, the chaos rate, the world's
//! death and the deadline, and the rules every schedule obeys however it was written.

use std::time::Duration;

use serde::{Deserialize, Serialize};

use super::{DEFAULT_DEADLINE, FaultError};

/// When a hung agent is resumed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Resume {
    /// SIGCONT at the start of this tick (`--resume ID@TICK`).
    AtTick(u64),
    /// SIGCONT after this much wall time (`--hang ID@TICK:SECS`).
    After(Duration),
    /// Stopped until the run ends.
    Never,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Kill {
    pub tick: u64,
    pub robot: u32,
}

/// Every fault of a run, validated: by [`FaultSchedule::parse`] from the command line's form,
/// or by [`FaultSchedule::check`] when it comes as data (a run spec).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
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

pub(super) fn check_robot(
    flag: &'static str,
    spec: &str,
    robot: u32,
    robots: u32,
) -> Result<(), FaultError> {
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

pub(super) fn check_deadline(deadline: Duration) -> Result<(), FaultError> {
    if deadline.is_zero() || deadline.as_secs_f64() > protocol::args::MAX_SECONDS {
        return Err(FaultError::Deadline(deadline));
    }
    Ok(())
}

pub(super) fn check_scalars(chaos: f64, kill_world: Option<u64>) -> Result<(), FaultError> {
    if !(0.0..=1.0).contains(&chaos) {
        return Err(FaultError::ChaosRate(chaos));
    }
    if kill_world == Some(0) {
        return Err(FaultError::KillWorldTickZero);
    }
    Ok(())
}

impl FaultSchedule {
    /// Checks a schedule that comes as data (a run spec) for a run of `robots` robots by the
    /// rules [`FaultSchedule::parse`] applies to the command line: robots exist, ticks start
    /// at 1, lists are sorted, a robot is killed twice only with respawn and hung again only
    /// once resumed, rates and durations are in range. Errors show the offending entry in its
    /// command-line form.
    pub fn check(&self, robots: u32) -> Result<(), FaultError> {
        check_deadline(self.deadline)?;
        check_scalars(self.chaos, self.kill_world)?;
        for (i, k) in self.kills.iter().enumerate() {
            let spec = format!("{}@{}", k.robot, k.tick);
            check_robot("kill", &spec, k.robot, robots)?;
            if !protocol::is_step(k.tick) {
                return Err(FaultError::TickZero { flag: "kill", spec });
            }
            let earlier = &self.kills[..i];
            if earlier.last().is_some_and(|prev| prev > k) {
                return Err(FaultError::Unsorted {
                    list: "kills",
                    at: spec,
                });
            }
            if !self.respawn
                && let Some(first) = earlier.iter().find(|f| f.robot == k.robot)
            {
                return Err(FaultError::KilledTwice {
                    spec,
                    robot: k.robot,
                    first: first.tick,
                });
            }
        }
        for (i, h) in self.hangs.iter().enumerate() {
            let spec = format!("{}@{}", h.robot, h.tick);
            check_robot("hang", &spec, h.robot, robots)?;
            if !protocol::is_step(h.tick) {
                return Err(FaultError::TickZero { flag: "hang", spec });
            }
            match h.resume {
                Resume::AtTick(r) if r < h.tick => {
                    return Err(FaultError::ResumeWithoutHang {
                        spec: format!("{}@{r}", h.robot),
                        robot: h.robot,
                        tick: r,
                    });
                }
                Resume::After(d) if d.as_secs_f64() > protocol::args::MAX_SECONDS => {
                    return Err(FaultError::Field {
                        flag: "hang",
                        spec: format!("{spec}:{}", d.as_secs_f64()),
                        field: "SECS",
                        problem: format!(
                            "{} seconds is more than the limit of {} s (one day)",
                            d.as_secs_f64(),
                            protocol::args::MAX_SECONDS
                        ),
                    });
                }
                _ => {}
            }
            let earlier = &self.hangs[..i];
            if earlier
                .last()
                .is_some_and(|prev| (prev.tick, prev.robot) > (h.tick, h.robot))
            {
                return Err(FaultError::Unsorted {
                    list: "hangs",
                    at: spec,
                });
            }
            // A robot cannot be hung again before it is resumed.
            for prev in earlier.iter().filter(|p| p.robot == h.robot) {
                let still_hung = match prev.resume {
                    Resume::AtTick(r) => r > h.tick,
                    // Resumed in wall time, within the tick when it is shorter than the
                    // deadline; otherwise the robot is failed and a second hang is moot.
                    Resume::After(_) => prev.tick == h.tick,
                    Resume::Never => true,
                };
                if still_hung {
                    return Err(FaultError::HangWhileHung {
                        spec,
                        robot: h.robot,
                        since: prev.tick,
                    });
                }
            }
        }
        Ok(())
    }

    /// Whether the schedule injects nothing.
    pub fn is_empty(&self) -> bool {
        self.kills.is_empty()
            && self.hangs.is_empty()
            && self.chaos == 0.0
            && self.kill_world.is_none()
    }
}
