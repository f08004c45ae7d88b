//! `launch soak`: many chaos runs back to back, to show that faults never hang or crash the
//! world and never leak a process or a shared-memory file.
//!
//! Each run gets its own run id and seed. A run that has not ended after `--run-timeout` is
//! counted as a world hang (and stopped in order); a run that ends in an error is a crash;
//! after each run, any file in `/dev/shm` or `/tmp/iceoryx2`, or any process, that carries
//! the run id is a leak.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use clap::Args;
use protocol::ipc::services::{leftover_files, leftover_processes};
use serde::Serialize;
use world::run::faults::FaultSchedule;
use world::run::result::{LossCause, RunResult};
use world::run::{RunSpec, TransportKind};

use crate::faults::FaultArgs;
use crate::runner::{self, Exec};
use crate::scenario_flags::ScenarioArgs;

/// How long a hung world gets to stop in order before it is killed.
const KILL_AFTER: Duration = Duration::from_secs(10);

#[derive(Args, Debug)]
pub struct SoakArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Number of runs.
    #[arg(long, default_value_t = 20)]
    pub runs: u32,
    /// Seed of the first run; run i uses seed + i.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Seconds after which a run that has not ended counts as a world hang (more than 0, at
    /// most a day).
    #[arg(long, value_name = "SECS", default_value = "120",
          value_parser = protocol::args::positive_seconds)]
    pub run_timeout: Duration,
    /// Write the report as one JSON object.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// The faults of every run (`--chaos 0.005` when no fault is given).
    #[command(flatten)]
    pub faults: FaultArgs,
}

#[derive(Debug, Default, Serialize)]
pub struct SoakReport {
    pub runs: u32,
    pub ticks: u64,
    pub kills: u64,
    pub respawns: u64,
    pub unresponsive: u64,
    pub died: u64,
    /// Robots failed because their control-block slot held garbage.
    pub corrupt_slots: u64,
    pub world_hangs: u32,
    pub crashes: u32,
    /// Runs with --respawn compared with the fault-free in-process run, and how many differed.
    pub respawn_checked: u32,
    pub respawn_mismatches: u32,
    pub leaked_files: u32,
    pub leaked_processes: u32,
    pub wall_s: f64,
    /// One line per problem, naming the run.
    pub problems: Vec<String>,
}

pub fn main(mut args: SoakArgs) -> Result<ExitCode, Box<dyn std::error::Error>> {
    let faults = &mut args.faults;
    if faults.chaos.is_none() && faults.kills.is_empty() && faults.hangs.is_empty() {
        faults.chaos = Some(0.005);
    }
    // Checked once here, so that a typo is not reported as N crashes.
    if let Some(p) = &args.json {
        protocol::args::check_output_file("--json", p)?;
    }
    if args.seed.checked_add(u64::from(args.runs)).is_none() {
        return Err(format!(
            "--seed {} with --runs {}: the seeds would pass {}",
            args.seed,
            args.runs,
            u64::MAX
        )
        .into());
    }
    let mut spec = args.scenario.spec(Some(args.seed))?;
    spec.faults = args.faults.schedule(spec.robots())?;
    spec.check()?;
    let stop = crate::signals::stop_on_signals();
    let started = Instant::now();
    let mut report = SoakReport::default();
    for i in 0..args.runs {
        if stop.load(Ordering::SeqCst) {
            break;
        }
        let run = format!("soak{}x{i}", std::process::id());
        let seed = args.seed + u64::from(i);
        let run_spec = RunSpec {
            seed,
            ..spec.clone()
        };
        let outcome = soak_one(&run_spec, &run, args.run_timeout, stop);
        report.runs += 1;
        match outcome {
            Ok((result, hung)) => {
                report.ticks += result.ticks;
                for f in &result.faults {
                    match f.kind {
                        LossCause::Killed => report.kills += 1,
                        LossCause::Respawned => {
                            report.kills += 1;
                            report.respawns += 1
                        }
                        LossCause::Unresponsive => report.unresponsive += 1,
                        LossCause::Died => report.died += 1,
                        LossCause::CorruptSlot => report.corrupt_slots += 1,
                        LossCause::HostLost => report.died += 1,
                    }
                }
                // With --respawn (and no hang), the processes died and the robots did not:
                // the digest must be the fault-free in-process run's.
                if args.faults.respawn && args.faults.hangs.is_empty() && !hung {
                    report.respawn_checked += 1;
                    let fault_free = RunSpec {
                        faults: FaultSchedule::default(),
                        ..run_spec
                    };
                    let free = runner::run(
                        &fault_free,
                        &Exec::quiet(TransportKind::Inproc),
                        &AtomicBool::new(false),
                    );
                    match free.map(|o| o.result) {
                        Ok(free) if free.digest == result.digest => {}
                        Ok(free) => {
                            report.respawn_mismatches += 1;
                            report.problems.push(format!(
                                "run {run} (seed {seed}): digest {} with respawn, {} fault-free",
                                result.digest, free.digest
                            ));
                        }
                        Err(e) => report.problems.push(format!("seed {seed} in-process: {e}")),
                    }
                }
                if hung {
                    report.world_hangs += 1;
                    report.problems.push(format!(
                        "run {run} (seed {seed}): not ended after {} s",
                        args.run_timeout.as_secs_f64()
                    ));
                }
            }
            Err(e) => {
                report.crashes += 1;
                report
                    .problems
                    .push(format!("run {run} (seed {seed}): {e}"));
            }
        }
        let files = leftover_files(&run);
        let procs = leftover_processes(&run);
        if !files.is_empty() || !procs.is_empty() {
            report.leaked_files += files.len() as u32;
            report.leaked_processes += procs.len() as u32;
            report.problems.push(format!(
                "run {run}: left {} files and {} processes: {:?} {:?}",
                files.len(),
                procs.len(),
                files,
                procs
            ));
        }
        eprintln!(
            "soak: run {}/{} seed {seed}: {} kills so far, {} hangs, {} crashes, {} leaks",
            i + 1,
            args.runs,
            report.kills,
            report.world_hangs,
            report.crashes,
            report.leaked_files + report.leaked_processes
        );
    }
    report.wall_s = started.elapsed().as_secs_f64();
    print(&report);
    if let Some(path) = &args.json {
        protocol::args::write_atomic(
            path,
            (serde_json::to_string_pretty(&report)? + "\n").as_bytes(),
        )?;
    }
    let clean = report.world_hangs == 0
        && report.crashes == 0
        && report.respawn_mismatches == 0
        && report.leaked_files == 0
        && report.leaked_processes == 0;
    Ok(if stop.load(Ordering::SeqCst) {
        crate::signals::interrupted_exit_code()
    } else if clean {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// One distributed run with a watchdog (`timeout`): returns the result and whether the
/// watchdog fired.
fn soak_one(
    spec: &RunSpec,
    run: &str,
    timeout: Duration,
    stop: &'static AtomicBool,
) -> Result<(RunResult, bool), Box<dyn std::error::Error>> {
    let run_stop = Arc::new(AtomicBool::new(false));
    let hung = Arc::new(AtomicBool::new(false));
    let done = Arc::new(AtomicBool::new(false));
    let watchdog = {
        let (run_stop, hung, done) = (run_stop.clone(), hung.clone(), done.clone());
        let run = run.to_string();
        std::thread::spawn(move || {
            let until = Instant::now() + timeout;
            while !done.load(Ordering::SeqCst) {
                if stop.load(Ordering::SeqCst) {
                    run_stop.store(true, Ordering::SeqCst);
                }
                if Instant::now() >= until && !hung.swap(true, Ordering::SeqCst) {
                    run_stop.store(true, Ordering::SeqCst);
                }
                // A world that does not even stop in order: kill it, so the soak goes on
                // (the launcher then cleans up as after any world death).
                if hung.load(Ordering::SeqCst) && Instant::now() >= until + KILL_AFTER {
                    kill_world_of(&run);
                }
                std::thread::sleep(Duration::from_millis(20));
            }
        })
    };
    let exec = Exec {
        run_id: Some(run.to_string()),
        ..Exec::quiet(TransportKind::Shm)
    };
    let result = runner::run(spec, &exec, &run_stop).map(|o| o.result);
    done.store(true, Ordering::SeqCst);
    let _ = watchdog.join();
    Ok((result?, hung.load(Ordering::SeqCst)))
}

fn print(r: &SoakReport) {
    println!(
        "soak: {} runs, {} ticks in {:.1} s",
        r.runs, r.ticks, r.wall_s
    );
    println!(
        "  kills                  {} ({} respawned)",
        r.kills, r.respawns
    );
    println!("  unresponsive / died    {} / {}", r.unresponsive, r.died);
    if r.corrupt_slots > 0 {
        println!("  corrupt slots          {}", r.corrupt_slots);
    }
    if r.respawn_checked > 0 {
        println!(
            "  respawn digests        {} of {} equal to the fault-free run",
            r.respawn_checked - r.respawn_mismatches,
            r.respawn_checked
        );
    }
    println!("  world hangs            {}", r.world_hangs);
    println!("  crashes                {}", r.crashes);
    println!(
        "  leaked files           {} (processes {})",
        r.leaked_files, r.leaked_processes
    );
    for p in &r.problems {
        println!("  problem: {p}");
    }
}

/// SIGKILLs the world server of run `run`.
fn kill_world_of(run: &str) {
    for p in leftover_processes(run) {
        let Some((pid, cmdline)) = p.split_once(": ") else {
            continue;
        };
        let exe = cmdline.split(' ').next().unwrap_or("");
        if (exe.ends_with("/world") || exe == "world")
            && let Ok(pid) = pid.parse::<i32>()
        {
            let _ = nix::sys::signal::kill(
                nix::unistd::Pid::from_raw(pid),
                nix::sys::signal::Signal::SIGKILL,
            );
        }
    }
}
