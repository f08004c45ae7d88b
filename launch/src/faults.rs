//! Fault injection on the command line (`--kill`, `--hang`, `--resume`, `--chaos`,
//! `--kill-world`, `--respawn`, `--deadline`) and the in-process transport's side of it.
//!
//! The schedule's meaning is documented once, in [`world::faults`].

use std::sync::atomic::AtomicBool;
use std::time::Duration;

use clap::Args;
use protocol::{Command, ControllerParams, SensorFrame};
use world::faults::{FaultAction, FaultFlags, FaultInjector, FaultSchedule, FaultSpecs};
use world::session::{FaultRecord, LossCause, RobotLoss, Transport, TransportError};

use crate::inproc::InprocTransport;

/// Faults to inject into a run. Robot ids are 1..=N; ticks start at 1. The flags are the
/// world server's own ([`FaultFlags`]), plus the deadline.
#[derive(Args, Clone, Debug)]
pub struct FaultArgs {
    #[command(flatten)]
    pub flags: FaultFlags,
    /// Seconds the world waits for an agent's answer before it declares it unresponsive (more
    /// than 0, at most a day).
    #[arg(long, value_name = "SECS", default_value = "2",
          value_parser = protocol::args::positive_seconds)]
    pub deadline: Duration,
}

/// No fault, and the default deadline.
impl Default for FaultArgs {
    fn default() -> Self {
        FaultArgs {
            flags: FaultFlags::default(),
            deadline: world::faults::DEFAULT_DEADLINE,
        }
    }
}

impl FaultArgs {
    pub fn specs(&self) -> FaultSpecs {
        self.flags.specs(self.deadline)
    }

    /// The validated schedule for a run of `robots` robots.
    pub fn schedule(&self, robots: u32) -> Result<FaultSchedule, world::faults::FaultError> {
        FaultSchedule::parse(&self.specs(), robots)
    }

    /// The flags again, `--deadline` included, for the world server's command line.
    pub fn to_args(&self) -> Vec<String> {
        let mut out = self.flags.to_args();
        out.extend([
            "--deadline".to_string(),
            protocol::args::seconds_arg(self.deadline),
        ]);
        out
    }
}

/// The in-process transport with a fault schedule: what a distributed run with the same
/// schedule must equal.
///
/// - a kill fails the robot at its tick (cause `killed`); with `--respawn` the controller is
///   replaced by one restored from its own snapshot (the last committed tick's, as in a
///   distributed run) and the robot carries on;
/// - a hang fails the robot as unresponsive at its tick when its predicted outcome says so
///   ([`world::faults::Hang::fails`]), and changes nothing otherwise;
/// - `--kill-world` ends the run with an error at its tick.
pub struct FaultyInproc {
    inner: InprocTransport,
    injector: FaultInjector,
    params: ControllerParams,
    notes: Vec<FaultRecord>,
    world_killed: Option<u64>,
}

impl FaultyInproc {
    pub fn new(
        inner: InprocTransport,
        schedule: FaultSchedule,
        seed: u64,
        robots: u32,
        params: &ControllerParams,
    ) -> FaultyInproc {
        FaultyInproc {
            inner,
            injector: FaultInjector::new(schedule, seed, robots),
            params: *params,
            notes: Vec::new(),
            world_killed: None,
        }
    }
}

impl Transport for FaultyInproc {
    fn name(&self) -> &'static str {
        self.inner.name()
    }

    fn before_exchange(&mut self, tick: u64) -> Vec<RobotLoss> {
        let mut losses = Vec::new();
        for action in self.injector.at_tick(tick) {
            match action {
                FaultAction::KillWorld => self.world_killed = Some(tick),
                FaultAction::Kill {
                    robot,
                    respawn: false,
                    ..
                } => losses.push(RobotLoss {
                    robot,
                    cause: LossCause::Killed,
                    detection_ms: None,
                }),
                FaultAction::Kill {
                    robot,
                    respawn: true,
                    ..
                } => {
                    self.inner.respawn(robot, &self.params);
                    self.notes.push(FaultRecord {
                        tick,
                        robot,
                        kind: LossCause::Respawned,
                        detection_ms: None,
                    });
                }
                FaultAction::Stop {
                    robot, fails: true, ..
                } => losses.push(RobotLoss {
                    robot,
                    cause: LossCause::Unresponsive,
                    detection_ms: None,
                }),
                FaultAction::Stop { fails: false, .. } | FaultAction::Continue { .. } => {}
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
        if let Some(t) = self.world_killed {
            return Err(TransportError::Failed(format!(
                "the world was killed at tick {t} (--kill-world)"
            )));
        }
        self.inner.exchange(tick, frames, live, commands)
    }

    fn fault_notes(&mut self) -> Vec<FaultRecord> {
        std::mem::take(&mut self.notes)
    }
}

/// One in-process run with a fault schedule (none is the plain oracle run).
pub fn run_inproc(
    args: &crate::cli::ScenarioArgs,
    seed: u64,
    faults: &FaultArgs,
    trace: Option<&world::trace::TraceOptions>,
    stop: &AtomicBool,
) -> Result<world::session::RunResult, Box<dyn std::error::Error>> {
    use world::session::Unobserved;

    let scenario = args.scenario()?;
    let mut world = args.world(&scenario, seed)?;
    let robots = world.robot_count() as u32;
    let schedule = faults.schedule(robots)?;
    let inner = InprocTransport::new(robots, &scenario.controller, seed);
    let mut transport = FaultyInproc::new(inner, schedule, seed, robots, &scenario.controller);
    let config = args.session_config(seed);
    Ok(world::trace::run_session(
        trace,
        &mut world,
        &mut transport,
        &config,
        args.variant.name(),
        &mut Unobserved,
        stop,
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn transport(args: FaultArgs, robots: u32) -> FaultyInproc {
        let params = ControllerParams::default();
        let schedule = args.schedule(robots).unwrap();
        FaultyInproc::new(
            InprocTransport::new(robots, &params, 5),
            schedule,
            5,
            robots,
            &params,
        )
    }

    fn args(flags: FaultFlags) -> FaultArgs {
        FaultArgs {
            flags,
            deadline: Duration::from_secs(2),
        }
    }

    #[test]
    fn kills_and_failing_hangs_are_losses_at_their_tick() {
        let mut t = transport(
            args(FaultFlags {
                kills: vec!["2@3".into()],
                hangs: vec!["4@3".into(), "5@6:0.1".into(), "6@6:2.5".into()],
                resumes: vec!["4@9".into()],
                ..FaultFlags::default()
            }),
            8,
        );
        let mut seen = Vec::new();
        for tick in 1..=10 {
            for l in t.before_exchange(tick) {
                seen.push((tick, l.robot, l.cause));
            }
        }
        assert_eq!(
            seen,
            vec![
                (3, 2, LossCause::Killed),
                (3, 4, LossCause::Unresponsive),
                (6, 6, LossCause::Unresponsive),
            ]
        );
        assert!(t.fault_notes().is_empty());
    }

    #[test]
    fn respawned_kills_are_notes_not_losses() {
        let mut t = transport(
            args(FaultFlags {
                kills: vec!["2@3".into(), "2@7".into()],
                respawn: true,
                ..FaultFlags::default()
            }),
            4,
        );
        for tick in 1..=10 {
            assert!(t.before_exchange(tick).is_empty());
        }
        let notes: Vec<_> = t
            .fault_notes()
            .iter()
            .map(|f| (f.tick, f.robot, f.kind))
            .collect();
        assert_eq!(
            notes,
            vec![(3, 2, LossCause::Respawned), (7, 2, LossCause::Respawned)]
        );
    }

    #[test]
    fn killing_the_world_fails_the_exchange() {
        let mut t = transport(
            args(FaultFlags {
                kill_world: Some(2),
                ..FaultFlags::default()
            }),
            2,
        );
        let frames = [SensorFrame::EMPTY; 2];
        let mut commands = [Command::idle(1), Command::idle(2)];
        assert!(t.before_exchange(1).is_empty());
        assert!(t.before_exchange(2).is_empty());
        let e = t
            .exchange(2, &frames, &[true, true], &mut commands)
            .unwrap_err();
        assert!(e.to_string().contains("killed at tick 2"), "{e}");
    }

    #[test]
    fn flags_round_trip() {
        let a = FaultArgs {
            flags: FaultFlags {
                kills: vec!["1@5".into()],
                hangs: vec!["2@6:0.3".into()],
                resumes: vec![],
                chaos: Some(0.01),
                kill_world: Some(9),
                respawn: true,
            },
            deadline: Duration::from_millis(500),
        };
        #[derive(clap::Parser)]
        struct P {
            #[command(flatten)]
            f: FaultArgs,
        }
        use clap::Parser;
        let back = P::try_parse_from(std::iter::once("p".to_string()).chain(a.to_args())).unwrap();
        assert_eq!(back.f.specs(), a.specs());
    }
}
