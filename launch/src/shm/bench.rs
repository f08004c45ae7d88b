//! `launch bench`: ticks per second of the same scenario three ways, in one invocation on one
//! machine state: in process (the oracle), distributed with the chain controller, and
//! distributed with a controller that does nothing (the IPC floor: the lockstep's own cost
//! plus the world's step). The ratio of the last two is what the transport costs beyond its
//! floor; the digests of the first two must agree.

use std::error::Error;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;

use clap::Args;
use serde::Serialize;

use super::{AgentController, ShmOptions, run_shm_with};
use crate::cli::{ScenarioArgs, Until};

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// The scenario (its robot count via `--robots`, 50 in the study's arena).
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Ticks per measured run (the scenario's `--max-ticks` and `--until` are ignored).
    #[arg(long, default_value_t = 3000)]
    pub ticks: u64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Runs per configuration; the median is reported.
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,
    /// Also write the figures as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

#[derive(Serialize)]
struct Figure {
    name: &'static str,
    ticks_per_s: f64,
    runs: Vec<f64>,
    digest: String,
}

#[derive(Serialize)]
struct Bench {
    robots: u32,
    ticks: u64,
    seed: u64,
    cpus: usize,
    figures: Vec<Figure>,
    /// IPC floor over the full distributed run (issue 4: at most 1.5).
    floor_over_full: f64,
    digests_agree: bool,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

pub fn main(args: BenchArgs) -> Result<ExitCode, Box<dyn Error>> {
    let mut scenario = args.scenario.clone();
    scenario.max_ticks = args.ticks;
    scenario.until = Until::Never;
    let robots = scenario.scenario()?.robots.count;
    let stop = AtomicBool::new(false);
    let quiet = |controller| ShmOptions {
        controller: Some(controller),
        ..ShmOptions::default()
    };
    let configs: [(&'static str, Option<ShmOptions>); 3] = [
        ("in-process", None),
        (
            "distributed, chain controller",
            Some(quiet(AgentController::Chain)),
        ),
        (
            "distributed, null controller (IPC floor)",
            Some(quiet(AgentController::Null)),
        ),
    ];
    let mut figures = Vec::new();
    for (name, shm) in configs {
        let mut runs = Vec::new();
        let mut digest = String::new();
        for _ in 0..args.repeat.max(1) {
            let r = match &shm {
                None => crate::run::run_inproc(&scenario, args.seed, &stop)?,
                Some(o) => run_shm_with(&scenario, args.seed, o, &stop)?,
            };
            eprintln!("{name}: {:.0} ticks/s", r.ticks_per_s);
            runs.push(r.ticks_per_s);
            digest = r.digest;
        }
        figures.push(Figure {
            name,
            ticks_per_s: median(runs.clone()),
            runs,
            digest,
        });
    }
    let bench = Bench {
        robots,
        ticks: args.ticks,
        seed: args.seed,
        cpus: std::thread::available_parallelism().map_or(1, |n| n.get()),
        floor_over_full: figures[2].ticks_per_s / figures[1].ticks_per_s,
        digests_agree: figures[0].digest == figures[1].digest,
        figures,
    };
    print_table(&bench);
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&bench)? + "\n")?;
    }
    Ok(ExitCode::SUCCESS)
}

fn print_table(b: &Bench) {
    println!(
        "{} robots, {} ticks, seed {}, {} CPUs (median of each configuration's runs)\n",
        b.robots, b.ticks, b.seed, b.cpus
    );
    println!("| configuration | ticks/s | runs |");
    println!("|---|---:|---|");
    for f in &b.figures {
        let runs: Vec<String> = f.runs.iter().map(|r| format!("{r:.0}")).collect();
        println!(
            "| {} | {:.0} | {} |",
            f.name,
            f.ticks_per_s,
            runs.join(", ")
        );
    }
    println!(
        "\nIPC floor / full distributed run: {:.2}x (target: at most 1.5x)",
        b.floor_over_full
    );
    println!(
        "in-process and distributed digests {}",
        if b.digests_agree { "agree" } else { "DIFFER" }
    );
}
