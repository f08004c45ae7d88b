//! What a batch will run, worked out and checked before anything runs: the sweep, the seeds,
//! the parameters that identify the batch in its folder, one resolved run spec per sweep
//! value, and the runs still to do.

use std::collections::HashSet;

use world::run::{RunSpec, TransportKind};

use super::store::{Params, RunKey};
use super::{BatchArgs, BoxError, MAX_RUNS};
use crate::scenario_flags::{Density, ScenarioArgs};

/// A parsed `--sweep`.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The key as a scenario path (`robots` becomes `robots.count`).
    pub key: String,
    pub values: Vec<(String, f64)>,
    pub scales_d_chain: bool,
}

const RAB_RANGE: &str = "rab.range";
const D_CHAIN: &str = "controller.d_chain";
const ROBOTS_COUNT: &str = "robots.count";

fn override_key(ov: &str) -> &str {
    ov.split_once('=').map_or(ov, |(k, _)| k).trim()
}

impl Sweep {
    pub fn parse(spec: &str, base: &ScenarioArgs) -> Result<Sweep, BoxError> {
        let Some((key, list)) = spec.split_once('=') else {
            return Err(format!(
                "--sweep {spec:?}: expected KEY=V1,V2,..., e.g. rab.range=0.8,1.0,1.5"
            )
            .into());
        };
        let key = match key.trim() {
            "robots" => ROBOTS_COUNT.to_string(),
            k => k.to_string(),
        };
        let mut values = Vec::new();
        let mut seen = HashSet::new();
        for raw in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let v: f64 = raw.parse().map_err(|_| {
                format!("--sweep {key}: value {raw:?} is not a number (a sweep must be numeric)")
            })?;
            if !v.is_finite() {
                return Err(format!("--sweep {key}: value {raw:?} is not finite").into());
            }
            if !seen.insert(v.to_bits()) {
                return Err(format!("--sweep {key}: value {raw} is given twice").into());
            }
            values.push((raw.to_string(), v));
        }
        if values.is_empty() {
            return Err(format!("--sweep {key}: no values").into());
        }
        let user_keys: Vec<&str> = base.overrides.iter().map(|o| override_key(o)).collect();
        if user_keys.contains(&key.as_str()) || (key == ROBOTS_COUNT && base.robots.is_some()) {
            return Err(
                format!("--sweep {key} conflicts with a --set/--robots of the same key").into(),
            );
        }
        if key == ROBOTS_COUNT {
            for (raw, v) in &values {
                if v.fract() != 0.0 || *v < 1.0 {
                    return Err(format!("--sweep robots: {raw} is not a robot count").into());
                }
            }
        }
        let scales_d_chain = key == RAB_RANGE && !user_keys.contains(&D_CHAIN);
        Ok(Sweep {
            key,
            values,
            scales_d_chain,
        })
    }

    /// The run's arguments at one value. `d_chain` keeps the base scenario's ratio to the
    /// range (130 cm / 150 cm in the study's arena): the controller needs d_chain < range,
    /// and the ratio is what the study tuned, so it is the natural thing to hold fixed.
    pub fn apply(
        &self,
        base: &ScenarioArgs,
        raw: &str,
        value: f64,
    ) -> Result<ScenarioArgs, BoxError> {
        let mut args = base.clone();
        if self.key == ROBOTS_COUNT {
            args.robots = Some(value as u32);
            return Ok(args);
        }
        args.overrides.push(format!("{}={raw}", self.key));
        if self.scales_d_chain {
            let s = base.scenario()?;
            let range = s
                .devices
                .range_and_bearing
                .as_ref()
                .ok_or("the scenario declares no [rab] table to sweep")?
                .range;
            let d_chain = s.controller.d_chain * value / range;
            args.overrides.push(format!("{D_CHAIN}={d_chain:?}"));
        }
        Ok(args)
    }
}

/// The seeds a command asks for, in order, for a batch of `values` sweep values (1 without a
/// sweep): at most [`MAX_RUNS`] runs in all.
pub fn seeds(args: &BatchArgs, values: usize) -> Result<Vec<u64>, BoxError> {
    let count = if args.seeds.is_empty() {
        args.runs
    } else {
        args.seeds.len() as u64
    };
    let total = count.saturating_mul(values as u64);
    if total > MAX_RUNS {
        let asked = if args.seeds.is_empty() {
            format!("--runs {}", args.runs)
        } else {
            format!("{} --seeds", args.seeds.len())
        };
        let swept = if values > 1 {
            format!(" times {values} sweep values: {total} runs,")
        } else {
            ":".to_string()
        };
        return Err(format!(
            "{asked}{swept} more than the {MAX_RUNS} runs (MAX_RUNS) one invocation may plan; \
             split the batch (a resume with more seeds adds to the folder)"
        )
        .into());
    }
    let seeds: Vec<u64> = if args.seeds.is_empty() {
        if args.runs == 0 {
            return Err("--runs must be at least 1".into());
        }
        (0..args.runs)
            .map(|i| args.seed.checked_add(i))
            .collect::<Option<_>>()
            .ok_or("--seed + --runs overflows a 64-bit seed")?
    } else {
        args.seeds.clone()
    };
    let mut seen = HashSet::new();
    for s in &seeds {
        if !seen.insert(*s) {
            return Err(format!("--seeds: seed {s} is given twice").into());
        }
    }
    Ok(seeds)
}

/// What identifies the batch in its folder: a resume must ask for the same.
fn params(args: &BatchArgs, sweep: Option<&Sweep>) -> Result<Params, BoxError> {
    use protocol::agent::flag_value;
    let base = args.scenario.scenario()?;
    let digest = blake3::hash(base.to_toml_string().as_bytes())
        .to_hex()
        .to_string();
    Ok(Params {
        scenario_digest: digest,
        scenario_name: base.name.clone(),
        overrides: args.scenario.overrides.clone(),
        robots: args.scenario.robots,
        density: args
            .scenario
            .density
            .filter(|d| *d != Density::Study)
            .map(|d| d.name().to_string()),
        variant: args.scenario.variant.name().to_string(),
        max_ticks: args.scenario.max_ticks()?,
        until: flag_value(&args.scenario.until),
        on_failure: flag_value(&args.scenario.on_failure),
        transport: args.transport.name().to_string(),
        agent: args.agents.identity()?,
        sweep_key: sweep.map(|s| s.key.clone()),
        sweep_scales_d_chain: sweep.is_some_and(|s| s.scales_d_chain),
    })
}

/// One run to do.
pub struct Job {
    pub seed: u64,
    pub sweep_value: Option<f64>,
    /// `seed 3` or `rab.range=1.2 seed 3`, for progress lines.
    pub label: String,
    /// Index of the run's configuration in [`Plan::configs`].
    pub config: usize,
}

impl Job {
    /// The job's run: its configuration with its seed.
    pub fn spec(&self, plan: &Plan) -> RunSpec {
        RunSpec {
            seed: self.seed,
            ..plan.configs[self.config].spec.clone()
        }
    }
}

/// One configuration of the batch: a sweep value (none without a sweep) and its run spec.
pub struct Config {
    /// The value as given and as a number.
    pub sweep_value: Option<(String, f64)>,
    /// The run at this value; each job sets its own seed.
    pub spec: RunSpec,
}

/// Everything the command asks for, checked.
pub struct Plan {
    pub sweep: Option<Sweep>,
    pub seeds: Vec<u64>,
    pub params: Params,
    pub configs: Vec<Config>,
    pub transport: TransportKind,
}

impl Plan {
    /// Checks every flag and resolves every configuration's scenario, so that a bad value
    /// fails at once instead of after an hour of other runs.
    pub fn new(args: &BatchArgs) -> Result<Plan, BoxError> {
        let sweep = args
            .sweep
            .as_deref()
            .map(|s| Sweep::parse(s, &args.scenario))
            .transpose()?;
        let seeds = seeds(args, sweep.as_ref().map_or(1, |s| s.values.len()))?;
        protocol::args::check_output_dir("--out", &args.out)?;
        args.agents.check_transport(args.transport)?;
        let params = params(args, sweep.as_ref())?;
        let mut configs = Vec::new();
        let agents = |mut spec: RunSpec| {
            spec.agents.kind = args.agents.kind(spec.agents.kind);
            spec
        };
        match &sweep {
            None => configs.push(Config {
                sweep_value: None,
                spec: agents(args.scenario.spec(Some(0))?),
            }),
            Some(sw) => {
                for (raw, v) in &sw.values {
                    let spec = sw
                        .apply(&args.scenario, raw, *v)?
                        .spec(Some(0))
                        .map_err(|e| format!("--sweep {}={raw}: {e}", sw.key))?;
                    configs.push(Config {
                        sweep_value: Some((raw.clone(), *v)),
                        spec: agents(spec),
                    });
                }
            }
        }
        for c in &configs {
            crate::runner::check_transport(&c.spec, args.transport)?;
        }
        Ok(Plan {
            sweep,
            seeds,
            params,
            configs,
            transport: args.transport,
        })
    }

    /// The runs of the plan not in `done`, seed-major (every value of a seed before the next
    /// seed), and how many of the plan's runs `done` already holds.
    pub fn remaining(&self, done: &HashSet<RunKey>) -> (Vec<Job>, usize) {
        let mut jobs = Vec::new();
        let mut already = 0usize;
        for &seed in &self.seeds {
            for (config, c) in self.configs.iter().enumerate() {
                let value = c.sweep_value.as_ref().map(|(_, v)| *v);
                if done.contains(&RunKey::new(value, seed)) {
                    already += 1;
                    continue;
                }
                let label = match (&self.sweep, &c.sweep_value) {
                    (Some(sw), Some((raw, _))) => format!("{}={raw} seed {seed}", sw.key),
                    _ => format!("seed {seed}"),
                };
                jobs.push(Job {
                    seed,
                    sweep_value: value,
                    label,
                    config,
                });
            }
        }
        (jobs, already)
    }
}
