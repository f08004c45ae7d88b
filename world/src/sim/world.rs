//! The world: one tick from commands to sensor frames.

use protocol::{Command, Report, SensorFrame};

use crate::devices::Rig;
use crate::experiment::{Experiment, LoopFunctions, Tick};
use crate::sim::arena::Arena;
use crate::sim::body::{Body, FailureMode, Liveness, Pose};
use crate::sim::digest::Digest;
use crate::sim::motion::Mover;
use crate::sim::placement::{PlacementError, place};
use crate::sim::scenario::Scenario;

#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    #[error(transparent)]
    Placement(#[from] PlacementError),
    #[error("expected {expected} commands (one per robot), got {got}")]
    CommandCount { expected: usize, got: usize },
    #[error("expected {expected} frames (one per robot), got {got}")]
    FrameCount { expected: usize, got: usize },
    #[error("robot {0} does not exist")]
    NoSuchRobot(u32),
    #[error("{0}")]
    Threads(String),
    #[error(transparent)]
    FloorImage(#[from] crate::sim::floor::FloorImageError),
}

pub use protocol::CommandIssues;

/// The phases of a world's step, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    Commands,
    Motion,
    Sensing,
    Experiment,
    Digest,
}

/// Wall time spent in each phase of [`World::step_timed`], summed over the ticks timed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepTimes {
    /// Checking and applying the commands.
    pub commands: std::time::Duration,
    /// Motion and collisions.
    pub motion: std::time::Duration,
    /// Every device's sensing.
    pub sensing: std::time::Duration,
    /// The experiment's `post_step`.
    pub experiment: std::time::Duration,
    /// Folding the tick into the digest.
    pub digest: std::time::Duration,
}

/// What a step tells as each of its phases ends.
trait PhaseClock {
    fn lap(&mut self, phase: Phase);
}

/// No clock: a run's step.
impl PhaseClock for () {
    #[inline(always)]
    fn lap(&mut self, _: Phase) {}
}

/// The time since the last lap goes to the phase that ended.
impl PhaseClock for (std::time::Instant, &mut StepTimes) {
    fn lap(&mut self, phase: Phase) {
        let now = std::time::Instant::now();
        let spent = now - self.0;
        self.0 = now;
        let t = &mut *self.1;
        *match phase {
            Phase::Commands => &mut t.commands,
            Phase::Motion => &mut t.motion,
            Phase::Sensing => &mut t.sensing,
            Phase::Experiment => &mut t.experiment,
            Phase::Digest => &mut t.digest,
        } += spent;
    }
}

pub struct World {
    scenario: Scenario,
    arena: Arena,
    bodies: Vec<Body>,
    tick: u64,
    /// The devices the scenario declares, and the sensing pass over them.
    rig: Rig,
    mover: Mover,
    /// What the run studies: the world calls its hooks, as ARGoS's simulator calls the
    /// loop functions, and knows nothing of what it measures.
    experiment: Experiment,
    digest: Digest,
    /// What each robot last reported to the experiment (a failed robot's stays its last).
    reports: Vec<Report>,
    issues: CommandIssues,
}

impl World {
    /// Places `scenario.robots.count` robots from `seed` (SPEC section 1).
    /// A floor image not yet decoded is decoded here, once for the world's run.
    pub fn new(scenario: &Scenario, seed: u64) -> Result<World, WorldError> {
        let decoded;
        let scenario = if scenario.floor.image.is_some() && scenario.floor.decoded.is_none() {
            let mut s = scenario.clone();
            s.floor.decode_image()?;
            decoded = s;
            &decoded
        } else {
            scenario
        };
        let arena = Arena::new(scenario);
        let poses = place(scenario, &arena, seed)?;
        let mut world = Self::from_parts(scenario, arena, &poses, seed);
        world.seed_noise(seed);
        Ok(world)
    }

    /// Draws the devices' noise from `seed`'s streams (`crate::devices::noise`): what
    /// [`World::new`] does with the run's seed, and a hand-placed world needs for its noise to
    /// depend on a seed.
    pub fn seed_noise(&mut self, seed: u64) {
        self.rig
            .models_mut()
            .seed(crate::devices::noise::Streams::new(seed));
    }

    /// Robots at the given poses (ids 1..), for hand-placed cases such as ARGoS's golden
    /// readings. `extra` boxes join the scenario's. Its loop functions draw from seed 0.
    /// The poses are the bodies as the motion model has them: under dynamics2d, a yaw is the
    /// engine's angle (`GoldenCase::poses` makes them so), where [`World::new`]'s placement
    /// is turned into the engine's angle at the first step.
    pub fn with_poses(scenario: &Scenario, poses: &[Pose]) -> World {
        let mut world = Self::from_parts(scenario, Arena::new(scenario), poses, 0);
        world.mover.adopt(poses.len());
        world
    }

    fn from_parts(scenario: &Scenario, mut arena: Arena, poses: &[Pose], seed: u64) -> World {
        let n = poses.len();
        let bodies: Vec<Body> = poses
            .iter()
            .enumerate()
            .map(|(i, &pose)| Body {
                id: i as u32 + 1,
                pose,
                liveness: Liveness::Alive,
                failed_at: None,
            })
            .collect();
        let mut experiment = Experiment::new(scenario, n, seed);
        experiment.init(&bodies);
        experiment.repaint(&mut arena);
        World {
            scenario: scenario.clone(),
            rig: Rig::new(scenario, n),
            mover: Mover::new(scenario),
            experiment,
            digest: Digest::new(),
            arena,
            bodies,
            tick: 0,
            reports: vec![Report::NONE; n],
            issues: CommandIssues::default(),
        }
    }

    /// The most sensing threads a world takes. A tick's sensing is split among robots, so
    /// threads beyond the cores only wait; a bound keeps a typo (`100000`) from starting
    /// threads without end.
    pub const MAX_THREADS: usize = 64;

    /// Senses each tick on `threads` threads (see [`Rig::set_threads`]), 0 meaning one
    /// per CPU (at most [`World::MAX_THREADS`]): the run is the same bit for bit whatever the
    /// count, only faster where cores are free. More than [`World::MAX_THREADS`] is an error.
    pub fn set_threads(&mut self, threads: usize) -> Result<(), WorldError> {
        let threads = match threads {
            0 => std::thread::available_parallelism()
                .map_or(1, |n| n.get())
                .min(Self::MAX_THREADS),
            t if t > Self::MAX_THREADS => {
                return Err(WorldError::Threads(format!(
                    "{t} sensing threads: at most {} (World::MAX_THREADS)",
                    Self::MAX_THREADS
                )));
            }
            t => t,
        };
        self.rig.set_threads(threads).map_err(WorldError::Threads)
    }

    /// Threads a tick's sensing runs on.
    pub fn threads(&self) -> usize {
        self.rig.threads()
    }

    /// One tick, in ARGoS's order: apply the commands of the previous controller step (wheels
    /// and message), move, deliver messages, sense. `commands[i]` is robot `i + 1`'s answer to
    /// the frame of the current tick (all idle before the first step); `frames[i]` receives
    /// its frame for the new tick. Failed robots' commands are ignored.
    pub fn step(
        &mut self,
        commands: &[Command],
        frames: &mut [SensorFrame],
    ) -> Result<(), WorldError> {
        self.step_with(commands, frames, &mut |_| {})
    }

    /// As [`Self::step`], telling `ready` whenever a longer prefix of `frames` is final (see
    /// [`Rig::sense_with`]): the experiment's post-step and the digest come after the last frame,
    /// so a transport that sends frames from `ready` overlaps them with its robots' thinking.
    pub fn step_with(
        &mut self,
        commands: &[Command],
        frames: &mut [SensorFrame],
        ready: &mut dyn FnMut(&[SensorFrame]),
    ) -> Result<(), WorldError> {
        self.step_phases(commands, frames, ready, &mut ())
    }

    /// As [`Self::step`], adding each phase's wall time to `times`: where a tick goes, for
    /// `launch bench --phases`. The clock only watches; the tick is the one [`Self::step`]
    /// computes, bit for bit.
    pub fn step_timed(
        &mut self,
        commands: &[Command],
        frames: &mut [SensorFrame],
        times: &mut StepTimes,
    ) -> Result<(), WorldError> {
        let mut clock = (std::time::Instant::now(), times);
        self.step_phases(commands, frames, &mut |_| {}, &mut clock)
    }

    /// The step, telling `clock` as each phase ends (a no-op for `()`, which every run
    /// uses).
    fn step_phases(
        &mut self,
        commands: &[Command],
        frames: &mut [SensorFrame],
        ready: &mut dyn FnMut(&[SensorFrame]),
        clock: &mut impl PhaseClock,
    ) -> Result<(), WorldError> {
        let n = self.bodies.len();
        if commands.len() != n {
            return Err(WorldError::CommandCount {
                expected: n,
                got: commands.len(),
            });
        }
        if frames.len() != n {
            return Err(WorldError::FrameCount {
                expected: n,
                got: frames.len(),
            });
        }
        self.experiment
            .pre_step(self.tick + 1, &self.bodies, &self.reports, frames);
        self.experiment.repaint(&mut self.arena);
        for (i, cmd) in commands.iter().enumerate() {
            if !self.bodies[i].is_alive() {
                self.rig.models_mut().stop(i);
                continue;
            }
            self.apply_command(i, cmd);
        }
        clock.lap(Phase::Commands);
        self.tick += 1;
        self.mover
            .advance(&self.arena, &mut self.bodies, self.rig.models().drive());
        self.mover.place(&mut self.arena);
        clock.lap(Phase::Motion);
        self.rig
            .sense_with(self.tick, &self.arena, &self.bodies, frames, ready);
        clock.lap(Phase::Sensing);
        self.experiment.post_step(&Tick {
            tick: self.tick,
            bodies: &self.bodies,
            reports: &self.reports,
            hearing: &self.rig,
            frames,
        });
        self.experiment.repaint(&mut self.arena);
        clock.lap(Phase::Experiment);
        let models = self.rig.models();
        let experiment = &self.experiment;
        let mover = &self.mover;
        self.digest.fold_tick(
            self.tick,
            &self.bodies,
            |i, out| mover.digest(i, out),
            |i, out| experiment.digest_robot(i, out),
            |i, out| models.digest(i, out),
        );
        self.digest.fold_world(|out| mover.digest_movables(out));
        clock.lap(Phase::Digest);
        Ok(())
    }

    /// Takes in the controllers' answers to the current tick when no step follows (a run's
    /// last tick): what they report and their bad input count in the final figures, as
    /// ARGoS's loop functions see the controllers' last step. Nothing moves, and the digest,
    /// which folds each tick's poses with the answers that led to them, stays as it is.
    /// Failed robots' answers are ignored, as in a step.
    pub fn settle(&mut self, commands: &[Command]) -> Result<(), WorldError> {
        let n = self.bodies.len();
        if commands.len() != n {
            return Err(WorldError::CommandCount {
                expected: n,
                got: commands.len(),
            });
        }
        for (i, cmd) in commands.iter().enumerate() {
            if self.bodies[i].is_alive() {
                self.apply_command(i, cmd);
            }
        }
        self.experiment.settle(&self.bodies, &self.reports);
        Ok(())
    }

    /// Applies robot index `i`'s command through the protocol's checks of a command
    /// ([`Command::check_head`]) and of each declared device's setting
    /// ([`protocol::devices::Setting::checked`]), counting what they find.
    fn apply_command(&mut self, i: usize, cmd: &Command) {
        if !cmd.check_head(self.tick, i as u32 + 1, &mut self.issues) {
            self.rig.models_mut().stop(i);
            return;
        }
        self.reports[i] = cmd.report;
        self.rig.models_mut().apply(i, cmd, &mut self.issues);
    }

    /// Marks robot `id` failed from the current tick on: it stops, falls silent, and either
    /// stays as an obstacle or leaves the arena.
    pub fn fail(&mut self, id: u32, mode: FailureMode) -> Result<(), WorldError> {
        let tick = self.tick;
        let body = self
            .bodies
            .get_mut((id as usize).wrapping_sub(1))
            .ok_or(WorldError::NoSuchRobot(id))?;
        if body.is_alive() {
            body.liveness = match mode {
                FailureMode::Inert => Liveness::FailedInert,
                FailureMode::Remove => Liveness::Removed,
            };
            body.failed_at = Some(tick);
            self.rig.models_mut().stop(id as usize - 1);
        }
        Ok(())
    }

    pub fn tick(&self) -> u64 {
        self.tick
    }

    pub fn robot_count(&self) -> usize {
        self.bodies.len()
    }

    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }

    pub fn arena(&self) -> &Arena {
        &self.arena
    }

    /// Cylinder `k`'s angle as the motion model keeps it (0 for a static one).
    pub fn cylinder_angle(&self, k: usize) -> f64 {
        self.mover.cylinder_angle(k)
    }

    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// What each robot last reported, in the slots its experiment named.
    pub fn reports(&self) -> &[Report] {
        &self.reports
    }

    /// The run's experiment, and what it has measured so far.
    pub fn experiment(&self) -> &Experiment {
        &self.experiment
    }

    pub fn digest_hex(&self) -> String {
        self.digest.hex()
    }

    pub fn command_issues(&self) -> CommandIssues {
        self.issues
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Steps a crowded nest with commands that keep robots turning and bumping, and returns
    /// every frame of every tick as text (Debug of f64 tells -0.0 from 0.0) and the digest.
    fn run(threads: usize, ticks: u64) -> (Vec<String>, String) {
        let mut s = Scenario::default_landmarks();
        s.robots.count = 60;
        let mut world = World::new(&s, 7).unwrap();
        world.set_threads(threads).unwrap();
        assert_eq!(world.threads(), threads.max(1));
        let n = world.robot_count();
        let mut frames = vec![SensorFrame::EMPTY; n];
        let mut commands: Vec<Command> = (1..=n as u32).map(Command::idle).collect();
        let mut seen = Vec::new();
        for _ in 0..ticks {
            let t = world.tick();
            for (k, c) in commands.iter_mut().enumerate() {
                c.tick = t;
                let phase = ((t as usize + 3 * k) / 40) % 4;
                (c.wheels.left_cm_s, c.wheels.right_cm_s) =
                    [(10.0, 10.0), (8.0, 12.0), (10.0, -10.0), (12.0, 9.0)][phase];
                c.range_and_bearing.payload[0] = (k + 1) as u8;
                c.range_and_bearing.payload[1] = t as u8;
            }
            if t == ticks / 2 {
                world.fail(5, FailureMode::Inert).unwrap();
            }
            world.step(&commands, &mut frames).unwrap();
            seen.push(format!("{frames:?}"));
        }
        (seen, world.digest_hex())
    }

    /// Why the world's step grows faster than the robot count on arenas scaled to constant
    /// density: robots near the nest's walls have fewer neighbours, and a larger nest has
    /// fewer of them, so each robot has more neighbours to sense and to check lines of sight
    /// against. Prints neighbours per robot and the step's cost for still robots.
    /// `cargo test -p world --release --lib neighbourhoods -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn neighbourhoods_at_constant_density() {
        for (n, scale) in [(50u32, 1.0f64), (100, 2f64.sqrt()), (200, 2.0)] {
            let mut s = Scenario::default_landmarks().scaled(scale);
            s.robots.count = n;
            let mut world = World::new(&s, 1).unwrap();
            let mut frames = vec![SensorFrame::EMPTY; n as usize];
            let mut commands: Vec<Command> = (1..=n).map(Command::idle).collect();
            let mut step = |world: &mut World, frames: &mut [SensorFrame]| {
                let t = world.tick();
                commands.iter_mut().for_each(|c| c.tick = t);
                world.step(&commands, frames).unwrap();
            };
            step(&mut world, &mut frames);
            let ticks = 200;
            let started = std::time::Instant::now();
            for _ in 0..ticks {
                step(&mut world, &mut frames);
            }
            let us = started.elapsed().as_secs_f64() * 1e6 / ticks as f64;
            let within = |r: f64| {
                let b = world.bodies();
                let pairs = b
                    .iter()
                    .flat_map(|x| b.iter().map(move |y| (x, y)))
                    .filter(|(x, y)| {
                        let (dx, dy) = (x.pose.x - y.pose.x, x.pose.y - y.pose.y);
                        dx * dx + dy * dy < r * r
                    })
                    .count();
                (pairs - b.len()) as f64 / b.len() as f64
            };
            let heard = frames
                .iter()
                .map(|f| f.range_and_bearing.len as f64)
                .sum::<f64>()
                / n as f64;
            eprintln!(
                "{n} robots, arena x{scale:.3}: neighbours within 1.5 m {:.1}, within 2 m {:.1}, \
                 messages heard {heard:.1}; step {us:.0} us ({:.2} us per robot)",
                within(1.5),
                within(2.0),
                us / n as f64
            );
        }
    }

    #[test]
    fn a_timed_step_is_the_same_step() {
        let mut s = Scenario::default_landmarks();
        s.robots.count = 30;
        let (mut a, mut b) = (World::new(&s, 2).unwrap(), World::new(&s, 2).unwrap());
        let mut frames = [vec![SensorFrame::EMPTY; 30], vec![SensorFrame::EMPTY; 30]];
        let mut commands: Vec<Command> = (1..=30).map(Command::idle).collect();
        let mut times = StepTimes::default();
        for t in 0..50u64 {
            for (k, c) in commands.iter_mut().enumerate() {
                c.tick = t;
                (c.wheels.left_cm_s, c.wheels.right_cm_s) = (10.0, 5.0 + k as f64 % 7.0);
            }
            a.step(&commands, &mut frames[0]).unwrap();
            b.step_timed(&commands, &mut frames[1], &mut times).unwrap();
            assert_eq!(format!("{:?}", frames[0]), format!("{:?}", frames[1]));
        }
        assert_eq!(a.digest_hex(), b.digest_hex());
        assert!(times.sensing > std::time::Duration::ZERO);
    }

    #[test]
    fn sensing_threads_change_nothing() {
        let (one, d1) = run(1, 120);
        let (two, d2) = run(2, 120);
        let (three, d3) = run(3, 120);
        for (t, ((a, b), c)) in one.iter().zip(&two).zip(&three).enumerate() {
            assert!(a == b && a == c, "frames differ at tick {}", t + 1);
        }
        assert_eq!((&d1, &d1), (&d2, &d3));
    }
}
