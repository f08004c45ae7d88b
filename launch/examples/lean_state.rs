//! Every lean controller's state at chosen ticks of an in-process run: role, position, hop
//! count, parent, target hop, whether it leads to a target, the state code it broadcasts and
//! its wheel speeds. A trace records what the world sees (poses, state codes, links); this
//! is what the controllers think, which is where the lean controller's defects were found
//! (docs/controllers.md, "What was wrong").
//!
//!     cargo run --release -p launch --example lean_state -- --seed 4 --robots 40 --ticks 3000,10000
//!
//! The run is the one `launch run --transport inproc --variant lean` makes with the same
//! seed, robots and `--set` overrides (the digest printed at the end is the same).

use std::io::{self, Write};
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;

use clap::Parser;
use protocol::{Command, SensorFrame};
use robot_agent::LeanController;
use robot_agent::inproc::{InprocTransport, RustSwarm};
use robot_agent::lean::Message;
use world::run::faults::FaultSchedule;
use world::run::transport::Transport;
use world::{Scenario, World};

#[derive(Parser)]
struct Args {
    /// Run seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Number of robots.
    #[arg(long, default_value_t = 40)]
    robots: u32,
    /// Ticks to print, comma separated; the run stops at the last.
    #[arg(long, value_delimiter = ',', required = true,
          value_parser = clap::value_parser!(u64).range(1..))]
    ticks: Vec<u64>,
    /// Scenario override, as `launch run --set` takes it (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
}

fn main() -> ExitCode {
    let args = Args::parse();
    let mut overrides = vec![
        "controller.variant.lean=true".to_string(),
        format!("robots.count={}", args.robots),
    ];
    overrides.extend(args.overrides.iter().cloned());
    let scenario = match Scenario::load_or_default(None, &overrides) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("lean_state: {e}");
            return ExitCode::FAILURE;
        }
    };
    let mut world = match World::new(&scenario, args.seed) {
        Ok(w) => w,
        Err(e) => {
            eprintln!("lean_state: {e}");
            return ExitCode::FAILURE;
        }
    };
    let n = world.robot_count();
    // The in-process oracle's own transport: the controllers step exactly as in
    // `launch run --transport inproc`.
    let swarm = match RustSwarm::<LeanController>::new(n as u32, &scenario.controller, args.seed) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("lean_state: {e}");
            return ExitCode::FAILURE;
        }
    };
    let never = AtomicBool::new(false);
    let mut transport = InprocTransport::new(swarm, FaultSchedule::default(), args.seed, &never);
    let live = vec![true; n];
    let mut commands: Vec<Command> = (1..=n as u32).map(Command::idle).collect();
    let mut frames = vec![SensorFrame::EMPTY; n];
    let last = args.ticks.iter().copied().max().unwrap_or(0);
    loop {
        if let Err(e) = world.step(&commands, &mut frames) {
            eprintln!("lean_state: {e}");
            return ExitCode::FAILURE;
        }
        let tick = world.tick();
        if args.ticks.contains(&tick) {
            match print_state(
                &mut io::stdout().lock(),
                &world,
                transport.swarm().controllers(),
            ) {
                Ok(()) => {}
                // The reader went away (`| head`): nothing more to say.
                Err(e) if e.kind() == io::ErrorKind::BrokenPipe => return ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("lean_state: writing the state: {e}");
                    return ExitCode::FAILURE;
                }
            }
        }
        if tick >= last {
            break;
        }
        match transport.exchange(tick, &frames, &live, &mut commands) {
            Ok(lost) if lost.is_empty() => {}
            Ok(lost) => {
                eprintln!("lean_state: robot {}'s controller failed", lost[0].robot);
                return ExitCode::FAILURE;
            }
            Err(e) => {
                eprintln!("lean_state: {e}");
                return ExitCode::FAILURE;
            }
        }
    }
    match writeln!(io::stdout(), "digest {}", world.digest_hex()) {
        Err(e) if e.kind() != io::ErrorKind::BrokenPipe => {
            eprintln!("lean_state: writing the digest: {e}");
            ExitCode::FAILURE
        }
        _ => ExitCode::SUCCESS,
    }
}

fn print_state(
    out: &mut impl Write,
    world: &World,
    controllers: &[LeanController],
) -> io::Result<()> {
    let none = world::experiment::chain::Metrics::default();
    let m = world.experiment().chain().map_or(&none, |c| c.metrics());
    let tick_or_none = |t: Option<u64>| t.map_or_else(|| "-".to_string(), |t| t.to_string());
    writeln!(
        out,
        "# tick {} completion {} connected completion {}",
        world.tick(),
        tick_or_none(m.completion_tick),
        tick_or_none(m.connected_completion_tick)
    )?;
    writeln!(
        out,
        "# robot role x y hop parent target_hop needed state left right"
    )?;
    for (c, body) in controllers.iter().zip(world.bodies()) {
        let sent = Message::decode(&c.message());
        let (left, right) = c.wheels();
        writeln!(
            out,
            "{} {:?} {:.3} {:.3} {} {} {} {} {} {:.2} {:.2}",
            c.robot_id(),
            c.role().to_string(),
            body.pose.x,
            body.pose.y,
            c.hop(),
            c.parent(),
            sent.target_hop,
            u8::from(c.needed()),
            sent.state,
            left,
            right
        )?;
    }
    Ok(())
}
