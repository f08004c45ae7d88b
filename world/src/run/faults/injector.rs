//! The injector: a schedule turned into each tick's actions, over the live set the transport
//! reports.

use std::time::Duration;

use super::{FaultSchedule, Resume, chaos_victim};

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
