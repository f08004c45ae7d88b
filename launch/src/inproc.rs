//! The in-process transport: every controller runs in this process, called in robot-id order.
//! It is the oracle that a distributed run must equal bit for bit.

use protocol::{Command, ControllerParams, SensorFrame};
use robot_agent::Controller;
use world::run::session::{RobotLoss, Transport, TransportError};

pub struct InprocTransport {
    controllers: Vec<Controller>,
}

impl InprocTransport {
    pub fn new(robots: u32, params: &ControllerParams, seed: u64) -> InprocTransport {
        InprocTransport {
            controllers: (1..=robots)
                .map(|id| Controller::new(id, params, seed))
                .collect(),
        }
    }

    /// What a respawned agent does: robot `id`'s controller is replaced by one
    /// restored from its snapshot of the last committed tick.
    pub fn respawn(&mut self, id: u32, params: &ControllerParams) {
        let i = id as usize - 1;
        let snapshot = self.controllers[i].snapshot();
        self.controllers[i] = Controller::restore(id, params, &snapshot)
            .expect("a controller restores from its own snapshot");
    }
}

impl Transport for InprocTransport {
    fn name(&self) -> &'static str {
        "inproc"
    }

    fn exchange(
        &mut self,
        _tick: u64,
        frames: &[SensorFrame],
        live: &[bool],
        commands: &mut [Command],
    ) -> Result<Vec<RobotLoss>, TransportError> {
        for (i, controller) in self.controllers.iter_mut().enumerate() {
            if live[i] {
                // Nothing reads a command's snapshot in process: a respawn restores from
                // the controller's own (see `respawn`).
                controller.step_without_snapshot(&frames[i], &mut commands[i]);
            }
        }
        Ok(Vec::new())
    }
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::AtomicBool;

    use protocol::{Command, SensorFrame};
    use robot_agent::Controller;
    use world::run::Variant;
    use world::run::session::{self, SessionConfig, StopRule, Unobserved};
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

    /// A step without a snapshot writes the same command as a full step, bar the snapshot,
    /// and leaves the controller in the same state.
    #[test]
    fn a_step_without_snapshot_is_a_step_less_its_snapshot() {
        let (robots, seed) = (10u32, 4u64);
        let s = scenario(robots);
        let mut world = World::new(&s, seed).unwrap();
        let mut full: Vec<Controller> = (1..=robots)
            .map(|id| Controller::new(id, &s.controller, seed))
            .collect();
        let mut bare = full.clone();
        let mut commands: Vec<Command> = (1..=robots).map(Command::idle).collect();
        let mut frames = vec![SensorFrame::EMPTY; robots as usize];
        for _ in 0..300 {
            world.step(&commands, &mut frames).unwrap();
            for i in 0..robots as usize {
                let mut a = commands[i];
                let mut b = commands[i];
                full[i].step(&frames[i], &mut a);
                bare[i].step_without_snapshot(&frames[i], &mut b);
                assert_eq!(b.snapshot.len, 0);
                assert_eq!(a.snapshot, full[i].snapshot());
                assert_eq!(bare[i].snapshot(), full[i].snapshot());
                b.snapshot = a.snapshot;
                assert_eq!(a, b);
                commands[i] = a;
            }
        }
    }

    /// Controllers replaced mid-run by ones restored from their snapshots continue exactly:
    /// the digest equals the uninterrupted run's.
    #[test]
    fn snapshot_restore_mid_run_keeps_the_digest() {
        let (robots, seed, ticks, cut) = (10u32, 3u64, 1500u64, 700u64);
        let s = scenario(robots);
        let mut world = World::new(&s, seed).unwrap();
        let mut controllers: Vec<Controller> = (1..=robots)
            .map(|id| Controller::new(id, &s.controller, seed))
            .collect();
        let mut commands: Vec<Command> = (1..=robots).map(Command::idle).collect();
        let mut frames = vec![SensorFrame::EMPTY; robots as usize];
        while world.tick() < ticks {
            world.step(&commands, &mut frames).unwrap();
            if world.tick() == cut {
                controllers = controllers
                    .iter()
                    .zip(1..)
                    .map(|(c, id)| Controller::restore(id, &s.controller, &c.snapshot()).unwrap())
                    .collect();
            }
            if world.tick() < ticks {
                for (i, c) in controllers.iter_mut().enumerate() {
                    c.step(&frames[i], &mut commands[i]);
                }
            }
        }
        assert_eq!(world.digest_hex(), run(robots, seed, ticks));
    }
}
