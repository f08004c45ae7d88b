//! `launch bench`: ticks per second and barrier waits of the same scenario four ways, for
//! several robot counts, in one invocation on one machine state: in process (the oracle),
//! distributed with the chain controller, distributed with a controller that does nothing
//! (the IPC floor: the lockstep's own cost plus the world's step), and null controllers with no
//! world at all (`world --bare`, the lockstep alone: the bound no simulation can beat there).
//! The ratio of the second and third is what the controllers cost beyond the floor; the
//! digests of the first three must agree.
//!
//! The barrier is the world's wait from the first frame published to the last command
//! received (`world::run::latency`); in process it is the time the controllers take, one
//! after the other, inside the exchange.
//!
//! The question is whether per-tick cost grows no faster than linearly from 50 to 200 robots,
//! on larger arenas as needed: weak scaling. So by default (`--density constant`) a count above
//! the scenario's own is run on the scenario scaled by `sqrt(N / count)`
//! ([`Scenario::scaled`]), which keeps the robots per square metre of floor, nest and
//! placement region; `--density study` keeps the scenario's arena for every count, crowding
//! 200 robots into the nest laid out for 50. Every configuration of one count runs the very
//! same resolved scenario: the in-process runner gets the value, the world server its TOML.

use std::error::Error;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;

use clap::Args;
use protocol::agent::{ControllerKind, Scheduling};
use serde::Serialize;
use world::Scenario;
use world::run::latency::{LatencySummary, Metric};
use world::run::result::RunResult;
use world::run::session::StopRule;
use world::run::{AgentKind, RunSpec, TransportKind};

use crate::runner::{self, Exec, Outcome};
use crate::scenario_flags::{Density, ScenarioArgs};

mod phases;
mod plot;

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// The scenario. `--robots N` measures N robots only; otherwise `--robot-counts`.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Robot counts to measure.
    #[arg(long, value_delimiter = ',', default_value = "10,50,100,200")]
    pub robot_counts: Vec<u32>,
    /// Ticks per measured run, 1 or more (the scenario's `--max-ticks` and `--until` are
    /// ignored).
    #[arg(long, default_value_t = 2000, value_parser = clap::value_parser!(u64).range(1..))]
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
    /// Also run the chain controller with one doorbell ring per tick, after the whole step, and
    /// agents in SCHED_OTHER, to show what doorbell groups and SCHED_BATCH buy.
    #[arg(long)]
    pub before: bool,
    /// Also write the figures as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Also write the markdown tables to this file.
    #[arg(long)]
    pub markdown: Option<PathBuf>,
    /// Also draw the cost per tick of every configuration against the robot count (SVG).
    #[arg(long)]
    pub svg: Option<PathBuf>,
    /// Instead of the four configurations: in process only, the chain controller at each
    /// count, each phase of a tick timed (controllers, commands, motion and collisions,
    /// sensing, experiment, digest), with CPU time and peak memory; `--svg` draws the cost
    /// per robot and tick of each phase against the count. Sensing and the controllers share
    /// `--world-threads`. `--repeat`, `--overhead` and `--before` do not apply.
    #[arg(long, conflicts_with_all = ["overhead", "before"])]
    pub phases: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
enum Config {
    InProcess,
    Distributed,
    IpcFloor,
    /// Null agents and no world (`world --bare`): the lockstep alone, what the transport and
    /// the operating system cost by themselves.
    Bare,
    /// The distributed chain run without latency measurement (`--overhead`).
    DistributedUnmeasured,
    /// The distributed chain run with the first design's wake-up (`--before`): one doorbell ring per
    /// tick after the world's whole step, agents in Linux's default scheduling class.
    DistributedBefore,
}

impl Config {
    fn name(self) -> &'static str {
        match self {
            Config::InProcess => "in-process",
            Config::Distributed => "distributed, chain controller",
            Config::IpcFloor => "distributed, null controller (IPC floor)",
            Config::Bare => "null controller, no world (lockstep alone)",
            Config::DistributedUnmeasured => "distributed, chain controller, latency off",
            Config::DistributedBefore => {
                "distributed, chain controller, one ring per tick, SCHED_OTHER (before)"
            }
        }
    }
}

#[derive(Clone, Debug, Serialize)]
struct Cell {
    robots: u32,
    /// The factor the scenario's plane was scaled by for this count ([`Scenario::scaled`]).
    scale: f64,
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
    scale: f64,
    /// Ticks/s of the IPC floor over the distributed chain run (the target: at most 1.3).
    floor_over_full: f64,
    /// Ticks/s in process over the distributed chain run.
    inproc_over_full: f64,
    /// Ticks/s of the lockstep alone over the distributed chain run: how much of the
    /// distributed tick is the world's and the controllers' work.
    bare_over_full: Option<f64>,
    /// Ticks/s measured over unmeasured (`--overhead`): what latency measurement costs.
    measured_over_unmeasured: Option<f64>,
    /// Ticks/s of the distributed chain run over one doorbell ring per tick
    /// (`--before`).
    after_over_before: Option<f64>,
    digests_agree: bool,
}

#[derive(Clone, Debug, Serialize)]
struct Scaling {
    config: Config,
    from: u32,
    to: u32,
    /// The arena scales of `from` and `to`.
    from_scale: f64,
    to_scale: f64,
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
    #[serde(flatten)]
    conditions: Conditions,
    cells: Vec<Cell>,
    ratios: Vec<Ratios>,
    scaling: Vec<Scaling>,
}

/// What a bench's figures are read against, in both benches' tables (`launch bench` and
/// `--phases`): the scenario's density, the machine and its load, and the command.
#[derive(Clone, Debug, PartialEq, Serialize)]
struct Conditions {
    density: Density,
    /// The scenario's own robot count, which `density: constant` scales from.
    reference_robots: u32,
    cpus: usize,
    /// /proc/loadavg before and after: benchmarks on a loaded machine are noisy.
    load_before: String,
    /// How the machine's idle CPUs wait, when Linux says (see [`CpuIdle`]).
    cpu_idle: Option<CpuIdle>,
    load_after: String,
    command: String,
}

impl Conditions {
    /// The conditions once the runs are done, `load_before` read before they started.
    fn after_runs(density: Density, reference_robots: u32, load_before: String) -> Conditions {
        Conditions {
            density,
            reference_robots,
            cpus: std::thread::available_parallelism().map_or(1, |n| n.get()),
            load_before,
            cpu_idle: CpuIdle::read(),
            load_after: loadavg(),
            command: std::env::args().collect::<Vec<_>>().join(" "),
        }
    }

    /// `{cpus} CPUs, load {before} (before) / {after} (after)`, as the tables' first line has
    /// it.
    fn machine(&self) -> String {
        format!(
            "{} CPUs, load {} (before) / {} (after)",
            self.cpus, self.load_before, self.load_after
        )
    }
}

/// What a bench writes: its tables (`md`) to stdout and to `--markdown`, its figures to
/// `--json`, and its plot, which `svg` draws, to `--svg`; an error names the file.
fn write_outputs(
    args: &BenchArgs,
    md: &str,
    figures: &impl Serialize,
    svg: impl FnOnce(&Path) -> Result<(), Box<dyn Error>>,
) -> Result<(), Box<dyn Error>> {
    print!("{md}");
    if let Some(path) = &args.markdown {
        protocol::args::write_atomic(path, md.as_bytes())?;
    }
    if let Some(path) = &args.json {
        protocol::args::write_atomic(
            path,
            (serde_json::to_string_pretty(figures)? + "\n").as_bytes(),
        )?;
    }
    if let Some(path) = &args.svg {
        svg(path).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}

impl BenchArgs {
    /// The robot counts to measure (`--robots N` alone, else `--robot-counts`), the density
    /// the scenario grows by, and the scenario as given, its own robot count included: the
    /// reference for the density.
    fn counts(&self) -> Result<(Vec<u32>, Density, Scenario), Box<dyn Error>> {
        let counts = match self.scenario.robots {
            Some(n) => vec![n],
            None => self.robot_counts.clone(),
        };
        let density = self.scenario.density.unwrap_or(Density::Constant);
        let base = ScenarioArgs {
            robots: None,
            ..self.scenario.clone()
        }
        .scenario()?;
        Ok((counts, density, base))
    }
}

/// The machine's cpuidle driver and, for the guest `haltpoll` driver of virtual machines, how
/// long an idle virtual CPU polls before it halts. At 0 every idle CPU halts at once, and each
/// of the lockstep's wake-ups that finds one idle waits tens of microseconds for it: worth
/// 14-23 % of the distributed figures on the 2-core machine (docs/latency.md).
#[derive(Clone, Debug, PartialEq, Serialize)]
struct CpuIdle {
    driver: String,
    guest_halt_poll_ns: Option<u64>,
}

impl CpuIdle {
    fn read() -> Option<CpuIdle> {
        let driver = std::fs::read_to_string("/sys/devices/system/cpu/cpuidle/current_driver")
            .ok()?
            .trim()
            .to_string();
        let guest_halt_poll_ns =
            std::fs::read_to_string("/sys/module/haltpoll/parameters/guest_halt_poll_ns")
                .ok()
                .and_then(|v| v.trim().parse().ok());
        Some(CpuIdle {
            driver,
            guest_halt_poll_ns,
        })
    }

    fn describe(&self) -> String {
        match self.guest_halt_poll_ns {
            Some(0) => format!(
                "CPU idle: {}, guest halt polling off (an idle virtual CPU halts at once, and \
                 waking it costs tens of microseconds; docs/latency.md).\n\n",
                self.driver
            ),
            Some(ns) => format!(
                "CPU idle: {}, guest halt polling up to {ns} ns.\n\n",
                self.driver
            ),
            None => format!("CPU idle: {}.\n\n", self.driver),
        }
    }
}

fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_default()
}

/// The spec of one configuration's run of `scenario`; `args` give the tick limit, the
/// variant's name and when to stop.
fn spec_for(config: Config, args: &ScenarioArgs, scenario: &Scenario, seed: u64) -> RunSpec {
    let mut spec = args.spec_of(scenario.clone(), seed);
    spec.latency = config != Config::DistributedUnmeasured;
    let controller = match config {
        Config::IpcFloor | Config::Bare => ControllerKind::Null,
        _ => ControllerKind::Chain,
    };
    spec.agents.kind = AgentKind::Builtin(controller);
    spec.lockstep.bare = config == Config::Bare;
    if config == Config::DistributedBefore {
        spec.lockstep.bell_group = Some(scenario.robots.count.max(1));
        spec.agents.scheduling = Scheduling::Normal;
    }
    spec
}

/// One run of a configuration: in process (its exchanges timed from outside) or distributed.
fn run_one(
    config: Config,
    args: &ScenarioArgs,
    scenario: &Scenario,
    seed: u64,
    stop: &AtomicBool,
) -> Result<(RunResult, Option<LatencySummary>), Box<dyn Error>> {
    let exec = Exec::quiet(match config {
        Config::InProcess => TransportKind::Inproc,
        _ => TransportKind::Shm,
    });
    let Outcome { result, latency } =
        runner::run(&spec_for(config, args, scenario, seed), &exec, stop)?;
    Ok((result, latency))
}

fn p(
    l: Option<&LatencySummary>,
    m: Metric,
    f: fn(&world::run::latency::Percentiles) -> f64,
) -> Option<f64> {
    l.and_then(|l| l.metric(m))
        .filter(|s| s.stats.count > 0)
        .map(|s| f(&s.stats))
}

pub fn main(args: BenchArgs) -> Result<ExitCode, Box<dyn Error>> {
    // Checked first: a bench takes minutes, and its figures must not be lost at the end.
    for (flag, path) in [
        ("--json", &args.json),
        ("--markdown", &args.markdown),
        ("--svg", &args.svg),
    ] {
        if let Some(p) = path {
            protocol::args::check_output_file(flag, p)?;
        }
    }
    if args.phases {
        phases::main(&args)?;
        return Ok(ExitCode::SUCCESS);
    }
    let (counts, density, base) = args.counts()?;
    let mut run_args = args.scenario.clone();
    run_args.max_ticks = Some(args.ticks);
    run_args.until = StopRule::Never;
    let mut configs = vec![
        Config::InProcess,
        Config::Distributed,
        Config::IpcFloor,
        Config::Bare,
    ];
    if args.overhead {
        configs.push(Config::DistributedUnmeasured);
    }
    if args.before {
        configs.push(Config::DistributedBefore);
    }
    let stop = AtomicBool::new(false);
    let load_before = loadavg();
    let mut cells = Vec::new();
    for &robots in &counts {
        let (scenario, scale) = density.grow(&base, robots)?;
        for &config in &configs {
            let mut runs = Vec::new();
            for _ in 0..args.repeat.max(1) {
                let (r, l) = run_one(config, &run_args, &scenario, args.seed, &stop)?;
                eprintln!(
                    "{robots} robots, arena x{scale:.3}, {}: {:.0} ticks/s (load {})",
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
                scale,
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
                scale: d.scale,
                floor_over_full: f.ticks_per_s / d.ticks_per_s,
                inproc_over_full: i.ticks_per_s / d.ticks_per_s,
                bare_over_full: cell(n, Config::Bare).map(|b| b.ticks_per_s / d.ticks_per_s),
                measured_over_unmeasured: cell(n, Config::DistributedUnmeasured)
                    .map(|u| d.ticks_per_s / u.ticks_per_s),
                after_over_before: cell(n, Config::DistributedBefore)
                    .map(|o| d.ticks_per_s / o.ticks_per_s),
                digests_agree: i.digest == d.digest
                    && cell(n, Config::DistributedBefore).is_none_or(|o| o.digest == d.digest),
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
                    from_scale: a.scale,
                    to_scale: b.scale,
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
        conditions: Conditions::after_runs(density, base.robots.count, load_before),
        cells,
        ratios,
        scaling,
    };
    write_outputs(&args, &markdown(&bench), &bench, |path| {
        plot::write_svg(&bench, path)
    })?;
    Ok(ExitCode::SUCCESS)
}

fn opt(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{v:.0}"))
}

fn markdown(b: &Bench) -> String {
    let c = &b.conditions;
    let mut s = format!(
        "{} ticks per run, seed {}, median of {} run(s), {}\n\n",
        b.ticks,
        b.seed,
        b.repeat,
        c.machine()
    );
    if let Some(idle) = &c.cpu_idle {
        s += &idle.describe();
    }
    s += &match c.density {
        Density::Constant => format!(
            "Density constant: above {r} robots the arena is scaled by sqrt(robots / {r}) \
             (the scale column), so every robot has the floor a robot of the {r}-robot \
             scenario has.\n\n",
            r = c.reference_robots
        ),
        Density::Study => format!(
            "Density study: the scenario's arena (laid out for {} robots) for every count.\n\n",
            c.reference_robots
        ),
    };
    s += "| robots | arena scale | configuration | ticks/s | us/tick | barrier p50 us | barrier p99 us | world step p50 us | compute p50 us |\n";
    s += "|---:|---:|---|---:|---:|---:|---:|---:|---:|\n";
    for c in &b.cells {
        s += &format!(
            "| {} | {:.3} | {} | {:.0} | {:.0} | {} | {} | {} | {} |\n",
            c.robots,
            c.scale,
            c.name,
            c.ticks_per_s,
            c.us_per_tick,
            opt(c.barrier_p50_us),
            opt(c.barrier_p99_us),
            opt(c.world_step_p50_us),
            c.compute_p50_us.map_or("-".into(), |v| format!("{v:.1}")),
        );
    }
    s += "\n| robots | arena scale | IPC floor / distributed (ticks/s) | in-process / distributed | lockstep alone / distributed | measured / unmeasured | after / before | digests agree |\n";
    s += "|---:|---:|---:|---:|---:|---:|---:|---|\n";
    for r in &b.ratios {
        s += &format!(
            "| {} | {:.3} | {:.2}x | {:.2}x | {} | {} | {} | {} |\n",
            r.robots,
            r.scale,
            r.floor_over_full,
            r.inproc_over_full,
            r.bare_over_full.map_or("-".into(), |v| format!("{v:.2}x")),
            r.measured_over_unmeasured
                .map_or("-".into(), |v| format!("{v:.3}")),
            r.after_over_before
                .map_or("-".into(), |v| format!("{v:.2}x")),
            if r.digests_agree { "yes" } else { "NO" }
        );
    }
    if !b.scaling.is_empty() {
        s += "\n| configuration | per-tick cost growth | linear would be |\n|---|---:|---:|\n";
        for g in &b.scaling {
            s += &format!(
                "| {} | {:.2}x ({} -> {} robots, arena x{:.3} -> x{:.3}) | {:.2}x |\n",
                g.config.name(),
                g.cost_ratio,
                g.from,
                g.to,
                g.from_scale,
                g.to_scale,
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
    fn markdown_has_every_cell_ratio_and_scale() {
        let cell = |robots, scale, config: Config, tps: f64| Cell {
            robots,
            scale,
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
        let ratios = |robots, scale| Ratios {
            robots,
            scale,
            floor_over_full: 1.1,
            inproc_over_full: 1.8,
            bare_over_full: Some(1.7),
            measured_over_unmeasured: None,
            after_over_before: None,
            digests_agree: true,
        };
        let b = Bench {
            ticks: 10,
            seed: 1,
            repeat: 1,
            conditions: Conditions {
                density: Density::Constant,
                reference_robots: 50,
                cpus: 2,
                load_before: "1 1 1".into(),
                cpu_idle: Some(CpuIdle {
                    driver: "haltpoll".into(),
                    guest_halt_poll_ns: Some(0),
                }),
                load_after: "1 1 1".into(),
                command: "launch bench".into(),
            },
            cells: vec![
                cell(50, 1.0, Config::InProcess, 9000.0),
                cell(50, 1.0, Config::Distributed, 5000.0),
                cell(200, 2.0, Config::InProcess, 2000.0),
                cell(200, 2.0, Config::Distributed, 1000.0),
            ],
            ratios: vec![ratios(50, 1.0), ratios(200, 2.0)],
            scaling: vec![Scaling {
                config: Config::InProcess,
                from: 50,
                to: 200,
                from_scale: 1.0,
                to_scale: 2.0,
                cost_ratio: 4.5,
                linear_ratio: 4.0,
            }],
        };
        let md = markdown(&b);
        assert!(md.contains("Density constant"), "{md}");
        assert!(
            md.contains("CPU idle: haltpoll, guest halt polling off"),
            "{md}"
        );
        assert!(md.contains("sqrt(robots / 50)"), "{md}");
        // Two cells and one ratio row per count, each with its arena scale.
        assert_eq!(md.matches("\n| 50 | 1.000 |").count(), 3, "{md}");
        assert_eq!(md.matches("\n| 200 | 2.000 |").count(), 3, "{md}");
        assert!(
            md.contains("| robots | arena scale | configuration |"),
            "{md}"
        );
        assert!(md.contains("1.10x") && md.contains("1.70x") && md.contains("| yes |"));
        assert!(
            md.contains("4.50x (50 -> 200 robots, arena x1.000 -> x2.000)"),
            "{md}"
        );
        let json: serde_json::Value = serde_json::to_value(&b).unwrap();
        assert_eq!(json["density"], "constant");
        assert_eq!(json["reference_robots"], 50);
        assert_eq!(json["cells"][2]["scale"], 2.0);
        assert_eq!(json["ratios"][1]["scale"], 2.0);

        let study = markdown(&Bench {
            conditions: Conditions {
                density: Density::Study,
                ..b.conditions.clone()
            },
            ..b
        });
        assert!(study.contains("Density study"), "{study}");
    }

    #[test]
    fn every_count_gets_a_valid_scenario() {
        let base = Scenario::default_landmarks();
        for density in [Density::Constant, Density::Study] {
            for n in [10, 50, 100, 200] {
                let (s, scale) = density.grow(&base, n).unwrap();
                let mut want = base.scaled(scale);
                want.robots.count = n;
                assert_eq!(s, want);
            }
        }
        // Study density refuses what only a larger arena holds; constant density takes it.
        let e = Density::Study.grow(&base, 800).unwrap_err();
        assert!(e.to_string().contains("robots.count"), "{e}");
        let (s, scale) = Density::Constant.grow(&base, 800).unwrap();
        assert_eq!((s.robots.count, scale), (800, 4.0));
    }
}
