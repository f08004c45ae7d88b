//! `launch bench`: ticks per second and barrier waits of the same scenario three ways, for
//! several robot counts, in one invocation on one machine state: in process (the oracle),
//! distributed with the chain controller, and distributed with a controller that does nothing
//! (the IPC floor: the lockstep's own cost plus the world's step). The ratio of the last two is
//! what the controllers cost beyond the floor; the digests of the first two must agree.
//!
//! The barrier is the world's wait from the first frame published to the last command
//! received (issue 6, `world::latency`); in process it is the time the controllers take, one
//! after the other, inside the exchange.

use std::error::Error;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;

use clap::Args;
use serde::Serialize;
use world::World;
use world::latency::{LatencySummary, Metric, TimedTransport};
use world::session::{self, RunResult, Unobserved};

use super::{AgentController, ShmOptions, run_shm_measured};
use crate::cli::{ScenarioArgs, Until};
use crate::inproc::InprocTransport;

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// The scenario. `--robots N` measures N robots only; otherwise `--robot-counts`.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Robot counts to measure (the study's arena places 200 robots in its nest).
    #[arg(long, value_delimiter = ',', default_value = "10,50,100,200")]
    pub robot_counts: Vec<u32>,
    /// Ticks per measured run (the scenario's `--max-ticks` and `--until` are ignored).
    #[arg(long, default_value_t = 2000)]
    pub ticks: u64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Runs per configuration; the median run (by ticks/s) is reported.
    #[arg(long, default_value_t = 1)]
    pub repeat: usize,
    /// Also run the chain controller with latency measurement off, to show what measuring
    /// costs.
    #[arg(long)]
    pub overhead: bool,
    /// Also write the figures as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Also write the markdown tables to this file.
    #[arg(long)]
    pub markdown: Option<PathBuf>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
enum Config {
    InProcess,
    Distributed,
    IpcFloor,
    /// The distributed chain run without latency measurement (`--overhead`).
    DistributedUnmeasured,
}

impl Config {
    fn name(self) -> &'static str {
        match self {
            Config::InProcess => "in-process",
            Config::Distributed => "distributed, chain controller",
            Config::IpcFloor => "distributed, null controller (IPC floor)",
            Config::DistributedUnmeasured => "distributed, chain controller, latency off",
        }
    }
}

#[derive(Clone, Debug, Serialize)]
struct Cell {
    robots: u32,
    config: Config,
    name: &'static str,
    /// Of the median run.
    ticks_per_s: f64,
    us_per_tick: f64,
    runs: Vec<f64>,
    barrier_p50_us: Option<f64>,
    barrier_p99_us: Option<f64>,
    world_step_p50_us: Option<f64>,
    compute_p50_us: Option<f64>,
    digest: String,
}

#[derive(Clone, Debug, Serialize)]
struct Ratios {
    robots: u32,
    /// Ticks/s of the IPC floor over the distributed chain run (issue 6: at most 1.3).
    floor_over_full: f64,
    /// Ticks/s in process over the distributed chain run.
    inproc_over_full: f64,
    /// Ticks/s measured over unmeasured (`--overhead`): what latency measurement costs.
    measured_over_unmeasured: Option<f64>,
    digests_agree: bool,
}

#[derive(Clone, Debug, Serialize)]
struct Scaling {
    config: Config,
    from: u32,
    to: u32,
    /// Per-tick cost at `to` over the one at `from`.
    cost_ratio: f64,
    /// `to / from`: what linear growth would give.
    linear_ratio: f64,
}

#[derive(Serialize)]
struct Bench {
    ticks: u64,
    seed: u64,
    repeat: usize,
    cpus: usize,
    /// /proc/loadavg before and after: benchmarks on a loaded machine are noisy.
    load_before: String,
    load_after: String,
    command: String,
    cells: Vec<Cell>,
    ratios: Vec<Ratios>,
    scaling: Vec<Scaling>,
}

fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_default()
}

/// One in-process run, its exchanges timed from outside.
fn inproc_timed(
    args: &ScenarioArgs,
    seed: u64,
    stop: &AtomicBool,
) -> Result<(RunResult, LatencySummary), Box<dyn Error>> {
    let scenario = args.scenario()?;
    let mut world = World::new(&scenario, seed)?;
    let n = world.robot_count();
    let inner = InprocTransport::new(n as u32, &scenario.controller, seed);
    let mut transport = TimedTransport::new(inner, n);
    let config = args.session_config(seed);
    let result = session::run(
        &mut world,
        &mut transport,
        &config,
        args.variant.name(),
        &mut Unobserved,
        stop,
    )?;
    Ok((result, transport.recorder().summary()))
}

fn run_one(
    config: Config,
    scenario: &ScenarioArgs,
    seed: u64,
    stop: &AtomicBool,
) -> Result<(RunResult, Option<LatencySummary>), Box<dyn Error>> {
    let shm = |controller, latency| ShmOptions {
        controller: Some(controller),
        latency,
        ..ShmOptions::default()
    };
    Ok(match config {
        Config::InProcess => {
            let (r, l) = inproc_timed(scenario, seed, stop)?;
            (r, Some(l))
        }
        Config::Distributed => {
            run_shm_measured(scenario, seed, &shm(AgentController::Chain, true), stop)?
        }
        Config::IpcFloor => {
            run_shm_measured(scenario, seed, &shm(AgentController::Null, true), stop)?
        }
        Config::DistributedUnmeasured => {
            run_shm_measured(scenario, seed, &shm(AgentController::Chain, false), stop)?
        }
    })
}

fn p(
    l: Option<&LatencySummary>,
    m: Metric,
    f: fn(&world::latency::Percentiles) -> f64,
) -> Option<f64> {
    l.and_then(|l| l.metric(m))
        .filter(|s| s.stats.count > 0)
        .map(|s| f(&s.stats))
}

pub fn main(args: BenchArgs) -> Result<ExitCode, Box<dyn Error>> {
    let counts = match args.scenario.robots {
        Some(n) => vec![n],
        None => args.robot_counts.clone(),
    };
    let mut configs = vec![Config::InProcess, Config::Distributed, Config::IpcFloor];
    if args.overhead {
        configs.push(Config::DistributedUnmeasured);
    }
    let stop = AtomicBool::new(false);
    let load_before = loadavg();
    let mut cells = Vec::new();
    for &robots in &counts {
        let mut scenario = args.scenario.clone();
        scenario.max_ticks = args.ticks;
        scenario.until = Until::Never;
        scenario.robots = Some(robots);
        for &config in &configs {
            let mut runs = Vec::new();
            for _ in 0..args.repeat.max(1) {
                let (r, l) = run_one(config, &scenario, args.seed, &stop)?;
                eprintln!(
                    "{robots} robots, {}: {:.0} ticks/s (load {})",
                    config.name(),
                    r.ticks_per_s,
                    loadavg()
                );
                runs.push((r, l));
            }
            runs.sort_by(|a, b| a.0.ticks_per_s.total_cmp(&b.0.ticks_per_s));
            let (r, l) = &runs[runs.len() / 2];
            let l = l.as_ref();
            cells.push(Cell {
                robots,
                config,
                name: config.name(),
                ticks_per_s: r.ticks_per_s,
                us_per_tick: 1e6 / r.ticks_per_s.max(1e-9),
                runs: runs.iter().map(|(r, _)| r.ticks_per_s).collect(),
                barrier_p50_us: p(l, Metric::Barrier, |s| s.p50_us),
                barrier_p99_us: p(l, Metric::Barrier, |s| s.p99_us),
                world_step_p50_us: p(l, Metric::WorldStep, |s| s.p50_us),
                compute_p50_us: p(l, Metric::Compute, |s| s.p50_us),
                digest: r.digest.clone(),
            });
        }
    }
    let cell = |n: u32, c: Config| cells.iter().find(|x| x.robots == n && x.config == c);
    let ratios: Vec<Ratios> = counts
        .iter()
        .filter_map(|&n| {
            let (i, d, f) = (
                cell(n, Config::InProcess)?,
                cell(n, Config::Distributed)?,
                cell(n, Config::IpcFloor)?,
            );
            Some(Ratios {
                robots: n,
                floor_over_full: f.ticks_per_s / d.ticks_per_s,
                inproc_over_full: i.ticks_per_s / d.ticks_per_s,
                measured_over_unmeasured: cell(n, Config::DistributedUnmeasured)
                    .map(|u| d.ticks_per_s / u.ticks_per_s),
                digests_agree: i.digest == d.digest,
            })
        })
        .collect();
    let mut scaling = Vec::new();
    if let (Some(&from), Some(&to)) = (
        counts.iter().find(|&&n| n == 50).or(counts.first()),
        counts.iter().max(),
    ) && to > from
    {
        for &config in &configs {
            if let (Some(a), Some(b)) = (cell(from, config), cell(to, config)) {
                scaling.push(Scaling {
                    config,
                    from,
                    to,
                    cost_ratio: b.us_per_tick / a.us_per_tick,
                    linear_ratio: to as f64 / from as f64,
                });
            }
        }
    }
    let bench = Bench {
        ticks: args.ticks,
        seed: args.seed,
        repeat: args.repeat.max(1),
        cpus: std::thread::available_parallelism().map_or(1, |n| n.get()),
        load_before,
        load_after: loadavg(),
        command: std::env::args().collect::<Vec<_>>().join(" "),
        cells,
        ratios,
        scaling,
    };
    let md = markdown(&bench);
    print!("{md}");
    if let Some(path) = &args.markdown {
        std::fs::write(path, &md)?;
    }
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&bench)? + "\n")?;
    }
    Ok(ExitCode::SUCCESS)
}

fn opt(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{v:.0}"))
}

fn markdown(b: &Bench) -> String {
    let mut s = format!(
        "{} ticks per run, seed {}, median of {} run(s), {} CPUs, load {} (before) / {} (after)\n\n",
        b.ticks, b.seed, b.repeat, b.cpus, b.load_before, b.load_after
    );
    s += "| robots | configuration | ticks/s | us/tick | barrier p50 us | barrier p99 us | world step p50 us | compute p50 us |\n";
    s += "|---:|---|---:|---:|---:|---:|---:|---:|\n";
    for c in &b.cells {
        s += &format!(
            "| {} | {} | {:.0} | {:.0} | {} | {} | {} | {} |\n",
            c.robots,
            c.name,
            c.ticks_per_s,
            c.us_per_tick,
            opt(c.barrier_p50_us),
            opt(c.barrier_p99_us),
            opt(c.world_step_p50_us),
            c.compute_p50_us.map_or("-".into(), |v| format!("{v:.1}")),
        );
    }
    s += "\n| robots | IPC floor / distributed (ticks/s) | in-process / distributed | measured / unmeasured | digests agree |\n";
    s += "|---:|---:|---:|---:|---|\n";
    for r in &b.ratios {
        s += &format!(
            "| {} | {:.2}x | {:.2}x | {} | {} |\n",
            r.robots,
            r.floor_over_full,
            r.inproc_over_full,
            r.measured_over_unmeasured
                .map_or("-".into(), |v| format!("{v:.3}")),
            if r.digests_agree { "yes" } else { "NO" }
        );
    }
    if !b.scaling.is_empty() {
        s += "\n| configuration | per-tick cost growth | linear would be |\n|---|---:|---:|\n";
        for g in &b.scaling {
            s += &format!(
                "| {} | {:.2}x ({} -> {} robots) | {:.2}x |\n",
                g.config.name(),
                g.cost_ratio,
                g.from,
                g.to,
                g.linear_ratio
            );
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markdown_has_every_cell_and_ratio() {
        let cell = |robots, config: Config, tps: f64| Cell {
            robots,
            config,
            name: config.name(),
            ticks_per_s: tps,
            us_per_tick: 1e6 / tps,
            runs: vec![tps],
            barrier_p50_us: Some(100.0),
            barrier_p99_us: Some(300.0),
            world_step_p50_us: None,
            compute_p50_us: None,
            digest: "d".into(),
        };
        let b = Bench {
            ticks: 10,
            seed: 1,
            repeat: 1,
            cpus: 2,
            load_before: "1 1 1".into(),
            load_after: "1 1 1".into(),
            command: "launch bench".into(),
            cells: vec![
                cell(10, Config::InProcess, 9000.0),
                cell(10, Config::Distributed, 5000.0),
            ],
            ratios: vec![Ratios {
                robots: 10,
                floor_over_full: 1.1,
                inproc_over_full: 1.8,
                measured_over_unmeasured: None,
                digests_agree: true,
            }],
            scaling: vec![],
        };
        let md = markdown(&b);
        assert_eq!(md.matches("\n| 10 |").count(), 3, "{md}");
        assert!(md.contains("1.10x") && md.contains("| yes |"));
        serde_json::to_string(&b).unwrap();
    }
}
