//! The in-process transport of `launch run --transport inproc` and `launch batch`: the chain
//! controller the scenario asks for ([`ChainFormation`]) for every robot, in this process, through the one in-process runner
//! ([`robot_agent::inproc::InprocTransport`], which any controller can use). It is the oracle
//! that a distributed run must equal bit for bit.

use protocol::{Command, ControllerParams, SensorFrame};
use robot_agent::ChainFormation;
use world::run::transport::{RobotLoss, Transport, TransportError};

type Inner = robot_agent::inproc::InprocTransport<ChainFormation>;

pub struct InprocTransport {
    inner: Inner,
}

impl InprocTransport {
    pub fn new(robots: u32, params: &ControllerParams, seed: u64) -> InprocTransport {
        InprocTransport {
            inner: Inner::new(robots, params, seed)
                .expect("the chain controller builds for any parameters"),
        }
    }

    /// What a respawned agent does: robot `id`'s controller is replaced by one restored from
    /// its snapshot of the last committed tick. (`params` are the transport's own, which it
    /// was built with.)
    pub fn respawn(&mut self, id: u32, _params: &ControllerParams) {
        self.inner
            .respawn(id)
            .expect("the chain controller restores from its own snapshot");
    }
}

impl Transport for InprocTransport {
    fn name(&self) -> &'static str {
        self.inner.name()
    }

    fn exchange(
        &mut self,
        tick: u64,
        frames: &[SensorFrame],
        live: &[bool],
        commands: &mut [Command],
    ) -> Result<Vec<RobotLoss>, TransportError> {
        self.inner.exchange(tick, frames, live, commands)
    }
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::AtomicBool;

    use protocol::{Command, SensorFrame};
    use robot_agent::ChainController;
    use robot_agent::Controller;
    use world::run::Variant;
    use world::run::session::{self, SessionConfig, StopRule, Unobserved};
    use world::run::transport::Transport;
    use world::{FailureMode, Scenario, World};

    use super::InprocTransport;

    fn scenario(robots: u32) -> Scenario {
        Scenario::load_or_default(None, &[format!("robots.count={robots}")]).unwrap()
    }

    fn run(robots: u32, seed: u64, ticks: u64) -> String {
        let s = scenario(robots);
        let mut world = World::new(&s, seed).unwrap();
        let mut t = InprocTransport::new(robots, &s.controller, seed);
        let cfg = SessionConfig {
            seed,
            max_ticks: ticks,
            stop: StopRule::Never,
            on_failure: FailureMode::Inert,
            variant: Variant::Reference,
        };
        let stop = AtomicBool::new(false);
        session::run(&mut world, &mut t, &cfg, &mut Unobserved, &stop)
            .unwrap()
            .digest
    }

    #[test]
    fn same_seed_same_digest_other_seed_other_digest() {
        let a = run(10, 7, 1500);
        assert_eq!(a, run(10, 7, 1500));
        assert_ne!(a, run(10, 8, 1500));
    }

    /// The generic runner with the chain controller is the chain controller stepped by hand,
    /// bit for bit, and a respawn in the middle changes nothing.
    #[test]
    fn the_runner_steps_as_the_controller_does() {
        let (robots, seed) = (10u32, 4u64);
        let s = scenario(robots);
        let mut world = World::new(&s, seed).unwrap();
        let mut by_hand: Vec<ChainController> = (1..=robots)
            .map(|id| ChainController::new(id, &s.controller, seed))
            .collect();
        let mut runner = InprocTransport::new(robots, &s.controller, seed);
        let mut commands: Vec<Command> = (1..=robots).map(Command::idle).collect();
        let mut theirs = commands.clone();
        let mut frames = vec![SensorFrame::EMPTY; robots as usize];
        let live = vec![true; robots as usize];
        for tick in 1..=300u64 {
            world.step(&commands, &mut frames).unwrap();
            if tick == 150 {
                runner.respawn(3, &s.controller);
            }
            for i in 0..robots as usize {
                Controller::step_reporting(
                    &mut by_hand[i],
                    &frames[i],
                    &s.controller.report,
                    &mut commands[i],
                )
                .unwrap();
            }
            runner
                .exchange(world.tick(), &frames, &live, &mut theirs)
                .unwrap();
            assert_eq!(commands, theirs, "tick {tick}");
        }
    }

    /// Controllers replaced mid-run by ones restored from their snapshots continue exactly:
    /// the digest equals the uninterrupted run's.
    #[test]
    fn snapshot_restore_mid_run_keeps_the_digest() {
        let (robots, seed, ticks, cut) = (10u32, 3u64, 1500u64, 700u64);
        let s = scenario(robots);
        let mut world = World::new(&s, seed).unwrap();
        let mut controllers: Vec<ChainController> = (1..=robots)
            .map(|id| ChainController::new(id, &s.controller, seed))
            .collect();
        let mut commands: Vec<Command> = (1..=robots).map(Command::idle).collect();
        let mut frames = vec![SensorFrame::EMPTY; robots as usize];
        while world.tick() < ticks {
            world.step(&commands, &mut frames).unwrap();
            if world.tick() == cut {
                controllers = controllers
                    .iter()
                    .zip(1..)
                    .map(|(c, id)| {
                        ChainController::restore(id, &s.controller, &c.snapshot()).unwrap()
                    })
                    .collect();
            }
            if world.tick() < ticks {
                for (i, c) in controllers.iter_mut().enumerate() {
                    Controller::step_reporting(
                        c,
                        &frames[i],
                        &s.controller.report,
                        &mut commands[i],
                    )
                    .unwrap();
                }
            }
        }
        assert_eq!(world.digest_hex(), run(robots, seed, ticks));
    }
}
