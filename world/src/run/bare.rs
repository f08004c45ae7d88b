//! The lockstep alone (`world --bare`): frames go out and answers come back every tick, but
//! there is no world behind them. Nothing is sensed, nothing moves, the answers are dropped.
//!
//! Why: the IPC floor of `launch bench` (agents that do nothing) still has the whole world's
//! step on its critical path. With null agents and no world, what is left is what the
//! transport and the operating system cost by themselves: the rate no controller and no
//! simulation can beat on that machine with that many processes. It bounds every throughput
//! target from above.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use protocol::{Command, SensorFrame};

use crate::run::transport::{Transport, TransportError};

/// What a bare run did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BareRun {
    pub ticks: u64,
    pub wall_s: f64,
    /// Agents lost (dead or unresponsive) on the way; their robots get no more frames.
    pub lost: u32,
}

/// Exchanges `max_ticks` ticks of empty frames with `robots` agents (fewer if `stop` is set).
pub fn run(
    transport: &mut dyn Transport,
    robots: usize,
    max_ticks: u64,
    stop: &AtomicBool,
) -> Result<BareRun, TransportError> {
    let mut frames: Vec<SensorFrame> = (1..=robots as u32)
        .map(|robot_id| SensorFrame {
            robot_id,
            ..SensorFrame::EMPTY
        })
        .collect();
    let mut commands: Vec<Command> = (1..=robots as u32).map(Command::idle).collect();
    let mut live = vec![true; robots];
    let mut lost = 0;
    let started = Instant::now();
    let mut tick = 0;
    while tick < max_ticks && !stop.load(Ordering::Relaxed) {
        tick += 1;
        for f in &mut frames {
            f.tick = tick;
        }
        for loss in transport.exchange(tick, &frames, &live, &mut commands)? {
            if let Some(l) = live.get_mut((loss.robot as usize).wrapping_sub(1)) {
                lost += u32::from(std::mem::replace(l, false));
            }
        }
    }
    Ok(BareRun {
        ticks: tick,
        wall_s: started.elapsed().as_secs_f64(),
        lost,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::result::LossCause;
    use crate::run::transport::RobotLoss;

    /// Checks that every tick's frames are numbered and addressed, and drops robot 2 at tick 3.
    #[derive(Default)]
    struct Counting {
        exchanges: u64,
        frames_seen: u64,
    }

    impl Transport for Counting {
        fn name(&self) -> &'static str {
            "counting"
        }

        fn exchange(
            &mut self,
            tick: u64,
            frames: &[SensorFrame],
            live: &[bool],
            _commands: &mut [Command],
        ) -> Result<Vec<RobotLoss>, TransportError> {
            self.exchanges += 1;
            for (i, f) in frames.iter().enumerate() {
                assert_eq!((f.tick, f.robot_id), (tick, i as u32 + 1));
                self.frames_seen += u64::from(live[i]);
            }
            Ok(if tick == 3 {
                vec![RobotLoss {
                    robot: 2,
                    cause: LossCause::Died,
                    detection_ms: None,
                }]
            } else {
                Vec::new()
            })
        }
    }

    #[test]
    fn exchanges_every_tick_and_stops_sending_to_the_lost() {
        let mut t = Counting::default();
        let run = run(&mut t, 3, 5, &AtomicBool::new(false)).unwrap();
        assert_eq!((run.ticks, run.lost), (5, 1));
        assert_eq!(t.exchanges, 5);
        // Three robots for ticks 1-3, two for ticks 4 and 5.
        assert_eq!(t.frames_seen, 3 * 3 + 2 * 2);
    }

    #[test]
    fn a_stop_ends_it_before_the_first_tick() {
        let mut t = Counting::default();
        let run = run(&mut t, 3, 5, &AtomicBool::new(true)).unwrap();
        assert_eq!((run.ticks, t.exchanges), (0, 0));
    }
}
