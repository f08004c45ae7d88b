//! How a run's result is shown and stored.

use std::path::Path;

use world::experiment::ExperimentKind;
use world::run::result::{LossCause, RunResult};

fn tick_or_dash(t: Option<u64>) -> String {
    t.map_or_else(|| "-".to_string(), |t| t.to_string())
}

/// What controlled the robots, as the result's first line says it: the chain controller's
/// variant, or the Lua script (whose run the variant does not describe).
fn controller(r: &RunResult, lua: bool) -> String {
    if lua {
        "lua controller".to_string()
    } else {
        format!("{} variant", r.variant)
    }
}

/// The result as lines on stdout; `lua` when a Lua script controlled the robots. The chain
/// study's figures only when it was the run's experiment: another has none to show.
pub fn print(r: &RunResult, lua: bool) {
    let chain = r.experiment == ExperimentKind::Chain;
    let status = if !chain {
        "ran"
    } else if r.completed {
        "completed"
    } else {
        "not completed"
    };
    println!(
        "{status} after {} ticks ({} robots, seed {}, {} transport, {})",
        r.ticks,
        r.robots,
        r.seed,
        r.transport,
        controller(r, lua)
    );
    if chain {
        println!(
            "  completion tick            {}",
            tick_or_dash(r.completion_tick)
        );
        println!(
            "  connected completion tick  {}",
            tick_or_dash(r.connected_completion_tick)
        );
        println!(
            "  time to first target       {}",
            tick_or_dash(r.first_target_tick)
        );
        println!("  robots in chain            {}", r.robots_in_chain);
    } else if let Some(lf) = &r.loop_functions {
        println!(
            "  experiment                 {} ({} output rows)",
            r.experiment.name(),
            lf.rows.len()
        );
        for (name, value) in &lf.metrics {
            println!("  {name:<26} {value}");
        }
        if let Some(f) = &lf.fault {
            println!("  {f}: the run stopped there");
        }
    } else {
        println!(
            "  experiment                 {} (no metric)",
            r.experiment.name()
        );
    }
    println!("  failed robots              {}", r.failed_robots);
    if !r.failed_in_chain.is_empty() {
        println!(
            "  chain broken: failed robots in chain {:?}",
            r.failed_in_chain
        );
    }
    if r.interrupted {
        println!("  interrupted: figures are those of the last tick computed");
    }
    if let Some(t) = r.all_failed_tick {
        println!("  every robot failed by tick {t}: the run stopped there");
    }
    println!("  digest                     {}", r.digest);
    println!(
        "  wall time                  {:.3} s ({:.0} ticks/s)",
        r.wall_s, r.ticks_per_s
    );
    // The lines above say it all; the event is for logs that want it (RUST_LOG=launch=debug).
    tracing::debug!(
        completed = r.completed,
        ticks = r.ticks,
        robots_in_chain = r.robots_in_chain,
        digest = %r.digest,
        "run finished"
    );
}

/// The error of a run in which every robot failed, quoting the first failure (with what its
/// controller said, when it said something); `None` while any robot lives. Its figures are
/// still the run's: the error comes after they are shown and stored.
pub fn all_failed(r: &RunResult) -> Option<String> {
    let tick = r.all_failed_tick?;
    let first = r
        .faults
        .iter()
        .filter(|f| f.kind != LossCause::Respawned)
        .min_by_key(|f| (f.tick, f.robot));
    let first = match first {
        Some(f) => {
            let kind = serde_json::to_value(f.kind)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default();
            let said = f
                .detail
                .as_deref()
                .map(|d| format!(": {d}"))
                .unwrap_or_default();
            format!("robot {} at tick {} ({kind}){said}", f.robot, f.tick)
        }
        None => "none logged".to_string(),
    };
    Some(format!(
        "every robot failed by tick {tick} of {} (the run stopped there; its figures are above); \
         the first failure: {first}",
        r.max_ticks
    ))
}

/// The error of a run whose loop functions failed (their script, line and tick); its rows
/// and metrics so far are still the run's, shown and stored before the error.
pub fn loop_fault(r: &RunResult) -> Option<String> {
    let f = r.loop_functions.as_ref()?.fault.as_ref()?;
    Some(f.to_string())
}

/// Writes atomically (temporary file, then rename) so a reader never sees half a result; an
/// error names the path.
pub fn write_json(path: &Path, r: &RunResult) -> Result<(), String> {
    let text = serde_json::to_string_pretty(r)
        .map_err(|e| format!("cannot encode the result for {}: {e}", path.display()))?;
    protocol::args::write_atomic(path, (text + "\n").as_bytes())
}
