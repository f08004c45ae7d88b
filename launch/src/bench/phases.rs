//! `launch bench --phases`: the in-process run of the chain controller at each robot count,
//! with every phase of a tick timed (the controllers' steps, the commands, motion and
//! collisions, sensing, the experiment's observation, the digest), the CPU time the process
//! spent beside the wall time (the machine is shared: wall time alone says little), and the
//! peak resident memory of each count. The question is how a tick's cost per robot grows with
//! the swarm, and which phase it goes to.
//!
//! The loop is the lockstep's: each tick the world steps on the last commands and the
//! controllers answer its frames, on the world's thread count (`--world-threads`), which the
//! controllers share ([`RustSwarm::set_threads`]). The digest of a count is the one `launch
//! run --transport inproc` gives for the same scenario, seed and tick limit, on any thread
//! count.

use std::error::Error;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use plotters::prelude::*;
use protocol::{Command, SensorFrame};
use robot_agent::ChainFormation;
use robot_agent::inproc::{RustSwarm, Swarm};
use serde::Serialize;
use world::World;
use world::sim::StepTimes;

use super::plot::{self, Axes};
use super::{BenchArgs, Conditions, loadavg, write_outputs};
use crate::scenario_flags::Density;

/// One robot count's run.
#[derive(Clone, Debug, Default, Serialize)]
struct Row {
    robots: u32,
    /// The factor the scenario's plane was scaled by ([`world::Scenario::scaled`]).
    scale: f64,
    ticks: u64,
    threads: usize,
    /// Placing the robots and building the world and the controllers.
    setup_s: f64,
    /// The ticks alone.
    wall_s: f64,
    /// User and system time of the whole process over the ticks (every thread).
    cpu_s: f64,
    ticks_per_s: f64,
    /// Wall and CPU microseconds per robot and tick.
    us_per_robot_tick: f64,
    cpu_us_per_robot_tick: f64,
    /// The process's peak resident set over this count's run, in MiB (reset before it where
    /// Linux allows, `/proc/self/clear_refs`).
    peak_rss_mib: Option<f64>,
    /// Wall microseconds per robot and tick in each phase.
    phases: Phases,
    digest: String,
}

/// Wall microseconds per robot and tick of each phase.
#[derive(Clone, Copy, Debug, Default, Serialize)]
struct Phases {
    controllers: f64,
    commands: f64,
    motion: f64,
    sensing: f64,
    experiment: f64,
    digest: f64,
}

impl Phases {
    /// The phases in the table's and the plot's order, with their names.
    fn named(&self) -> [(&'static str, f64); 6] {
        [
            ("controllers", self.controllers),
            ("commands", self.commands),
            ("motion and collisions", self.motion),
            ("sensing", self.sensing),
            ("experiment", self.experiment),
            ("digest fold", self.digest),
        ]
    }
}

#[derive(Serialize)]
struct Table {
    ticks: u64,
    seed: u64,
    threads: usize,
    #[serde(flatten)]
    conditions: Conditions,
    rows: Vec<Row>,
}

/// User plus system time of this process so far.
fn cpu_time() -> Duration {
    use nix::sys::resource::{UsageWho, getrusage};
    getrusage(UsageWho::RUSAGE_SELF).map_or(Duration::ZERO, |u| {
        let t = |v: nix::sys::time::TimeVal| {
            Duration::new(v.tv_sec().max(0) as u64, (v.tv_usec().max(0) as u32) * 1000)
        };
        t(u.user_time()) + t(u.system_time())
    })
}

/// Resets the process's peak resident set to its current one (Linux 4.0 and later); false
/// where it cannot, and the peak then is the process's so far.
fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// The process's peak resident set (`VmHWM`), in MiB.
fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let kib: f64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    Some(kib / 1024.0)
}

/// One count's run: `ticks` ticks of the lockstep, each phase timed.
fn run_count(
    world_threads: usize,
    base: &world::Scenario,
    density: Density,
    robots: u32,
    ticks: u64,
    seed: u64,
) -> Result<Row, Box<dyn Error>> {
    let (scenario, scale) = density.grow(base, robots)?;
    let reset = reset_peak_rss();
    let started = Instant::now();
    let mut world = World::new(&scenario, seed)?;
    world.set_threads(world_threads)?;
    let threads = world.threads();
    let n = world.robot_count();
    let mut swarm = RustSwarm::<ChainFormation>::new(n as u32, &scenario.controller, seed)?;
    swarm.set_threads(threads)?;
    let mut frames = vec![SensorFrame::EMPTY; n];
    let mut commands: Vec<Command> = (1..=n as u32).map(Command::idle).collect();
    let live = vec![true; n];
    let stop = AtomicBool::new(false);
    let setup_s = started.elapsed().as_secs_f64();
    let mut times = StepTimes::default();
    let mut controllers = Duration::ZERO;
    let (cpu0, wall0) = (cpu_time(), Instant::now());
    for _ in 0..ticks {
        world.step_timed(&commands, &mut frames, &mut times)?;
        let t = Instant::now();
        let failed = swarm.step(world.tick(), &frames, &live, &mut commands, &stop)?;
        controllers += t.elapsed();
        if let Some((robot, why)) = failed.first() {
            return Err(format!("robot {robot}'s controller failed: {why}").into());
        }
    }
    let wall = wall0.elapsed().as_secs_f64();
    let cpu = (cpu_time() - cpu0).as_secs_f64();
    let per = |d: Duration| d.as_secs_f64() * 1e6 / (n as f64 * ticks as f64);
    Ok(Row {
        robots,
        scale,
        ticks,
        threads,
        setup_s,
        wall_s: wall,
        cpu_s: cpu,
        ticks_per_s: ticks as f64 / wall.max(1e-9),
        us_per_robot_tick: wall * 1e6 / (n as f64 * ticks as f64),
        cpu_us_per_robot_tick: cpu * 1e6 / (n as f64 * ticks as f64),
        peak_rss_mib: peak_rss_mib().filter(|_| reset),
        phases: Phases {
            controllers: per(controllers),
            commands: per(times.commands),
            motion: per(times.motion),
            sensing: per(times.sensing),
            experiment: per(times.experiment),
            digest: per(times.digest),
        },
        digest: world.digest_hex(),
    })
}

pub fn main(args: &BenchArgs) -> Result<(), Box<dyn Error>> {
    let (counts, density, base) = args.counts()?;
    if base.lua.is_some() {
        return Err("--phases times the chain controller: give no Lua script".into());
    }
    let load_before = loadavg();
    let mut rows = Vec::new();
    for &robots in &counts {
        let row = run_count(
            args.scenario.world_threads,
            &base,
            density,
            robots,
            args.ticks,
            args.seed,
        )?;
        eprintln!(
            "{robots} robots, arena x{:.3}, {} threads: {:.1} ticks/s, {:.2} us per robot-tick \
             ({:.2} us CPU), load {}",
            row.scale,
            row.threads,
            row.ticks_per_s,
            row.us_per_robot_tick,
            row.cpu_us_per_robot_tick,
            loadavg()
        );
        rows.push(row);
    }
    let table = Table {
        ticks: args.ticks,
        seed: args.seed,
        threads: rows.first().map_or(1, |r| r.threads),
        conditions: Conditions::after_runs(density, base.robots.count, load_before),
        rows,
    };
    write_outputs(args, &markdown(&table), &table, |path| {
        write_svg(&table, path)
    })
}

fn markdown(t: &Table) -> String {
    let c = &t.conditions;
    let mut s = format!(
        "In process, chain controller, {} ticks per count, seed {}, {} thread(s) for sensing and \
         controllers, {}, density {}\n\n",
        t.ticks,
        t.seed,
        t.threads,
        c.machine(),
        c.density.name()
    );
    if let Some(idle) = &c.cpu_idle {
        s += &idle.describe();
    }
    s += "| robots | arena scale | ticks/s | us/robot-tick (wall) | us/robot-tick (CPU) | peak RSS MiB | setup s |";
    let phases = Phases::default().named();
    for (name, _) in &phases {
        s += &format!(" {name} |");
    }
    s += " digest |\n|---:|---:|---:|---:|---:|---:|---:|";
    for _ in &phases {
        s += "---:|";
    }
    s += "---|\n";
    for r in &t.rows {
        s += &format!(
            "| {} | {:.3} | {:.1} | {:.2} | {:.2} | {} | {:.1} |",
            r.robots,
            r.scale,
            r.ticks_per_s,
            r.us_per_robot_tick,
            r.cpu_us_per_robot_tick,
            r.peak_rss_mib.map_or("-".into(), |m| format!("{m:.0}")),
            r.setup_s
        );
        for (_, us) in r.phases.named() {
            s += &format!(" {us:.3} |");
        }
        s += &format!(" {} |\n", &r.digest[..r.digest.len().min(12)]);
    }
    s += "\nThe phases are wall microseconds per robot and tick.\n";
    s
}

/// One line of the plot: its label, its points (robots, microseconds) and its stroke width.
type Series = (String, Vec<(f64, f64)>, u32);

/// The cost per robot and tick against the swarm size, on log-log axes: the total, wall and
/// CPU, and each phase's wall share, so that a phase that grows faster than the swarm bends
/// upwards.
fn write_svg(t: &Table, path: &Path) -> Result<(), Box<dyn Error>> {
    if t.rows.is_empty() {
        return Err("no rows to plot".into());
    }
    let xs = t.rows.iter().map(|r| r.robots as f64);
    let (x_lo, x_hi) = xs.fold((f64::INFINITY, 0.0f64), |(a, b), x| (a.min(x), b.max(x)));
    let ys = t.rows.iter().flat_map(|r| {
        r.phases
            .named()
            .map(|(_, v)| v)
            .into_iter()
            .chain([r.us_per_robot_tick, r.cpu_us_per_robot_tick])
    });
    let (y_lo, y_hi) = ys
        .filter(|v| *v > 0.0)
        .fold((f64::INFINITY, 0.0f64), |(a, b), y| (a.min(y), b.max(y)));
    let (y_lo, y_hi) = if y_lo.is_finite() {
        (y_lo * 0.7, y_hi * 1.5)
    } else {
        (0.001, 10.0)
    };
    let mut series: Vec<Series> = vec![
        (
            "whole tick, wall".into(),
            t.rows
                .iter()
                .map(|r| (r.robots as f64, r.us_per_robot_tick))
                .collect(),
            3,
        ),
        (
            "whole tick, CPU (every thread)".into(),
            t.rows
                .iter()
                .map(|r| (r.robots as f64, r.cpu_us_per_robot_tick))
                .collect(),
            3,
        ),
    ];
    for k in 0..Phases::default().named().len() {
        series.push((
            Phases::default().named()[k].0.into(),
            t.rows
                .iter()
                .map(|r| (r.robots as f64, r.phases.named()[k].1))
                .filter(|p| p.1 > 0.0)
                .collect(),
            1,
        ));
    }
    let axes = Axes {
        caption: format!(
            "In process: cost per robot and tick against robots ({} CPUs, {} thread(s), {} ticks)",
            t.conditions.cpus, t.threads, t.ticks
        ),
        robots: (x_lo, x_hi),
        cost: (y_lo, y_hi),
        cost_desc: "microseconds per robot and tick (log scale)",
        cost_decimals: 3,
        labels: None,
        legend: SeriesLabelPosition::LowerRight,
    };
    plot::draw(path, axes, |chart, _| {
        for (i, (name, pts, width)) in series.into_iter().enumerate() {
            plot::line(chart, name, pts, Palette99::pick(i).to_rgba(), width + 1, 3)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two counts, timed: the digest is the same on one and two threads, every phase that
    /// does work is counted, and the table and the plot carry every row.
    #[test]
    fn a_small_table_is_the_same_run_on_any_thread_count() {
        let base = world::Scenario::default_landmarks();
        let mut rows = Vec::new();
        for threads in [1, 2] {
            let row = run_count(threads, &base, Density::Constant, 70, 30, 4).unwrap();
            assert_eq!(row.threads, threads);
            assert!(row.phases.sensing > 0.0 && row.phases.controllers > 0.0);
            rows.push(row);
        }
        assert_eq!(rows[0].digest, rows[1].digest);
        let t = Table {
            ticks: 30,
            seed: 4,
            threads: 1,
            conditions: Conditions {
                density: Density::Constant,
                reference_robots: 50,
                cpus: 2,
                load_before: "1 1 1".into(),
                cpu_idle: None,
                load_after: "1 1 1".into(),
                command: "launch bench --phases".into(),
            },
            rows,
        };
        let md = markdown(&t);
        assert_eq!(md.matches("\n| 70 | 1.183 |").count(), 2, "{md}");
        assert!(md.contains("| motion and collisions |"), "{md}");
        let dir = std::env::temp_dir().join(format!("phases-svg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let svg = dir.join("p.svg");
        write_svg(&t, &svg).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.contains("sensing") && text.contains("controllers"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
