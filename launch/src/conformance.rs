//! `launch conformance`: replays ARGoS's golden sensor cases through the real world code
//! (`World::with_poses` and `World::step`, the path every run takes) and compares every
//! reading with what ARGoS read; a noise case (`noise.json`) by its statistics
//! (`world::sim::noise_check`), one line per number.
//!
//! A case is refused, not compared, when its file is malformed or its robots could not have
//! stood where it says (inside a box, or overlapping another robot): the message names the
//! file, the case and the field or robot. A case ARGoS itself stopped on is no failure of the
//! world's, and is counted apart once the world did what it must instead
//! (`world::sim::golden_stops`: refuse the case too, or read on). The last line is always
//! `N passed, M failed, K where ARGoS stops`, in cases; the exit code is non-zero when any case
//! failed or was refused.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;

use protocol::{Command, SensorFrame};
use serde::Serialize;
use world::sim::conformance::{
    CaseReport, GoldenCase, GoldenFile, StoppedReport, Tolerances, Verdict, sensors,
};
use world::sim::golden_arena::{self, Entry, Runnable};
use world::sim::golden_stops::Stop;
use world::{Scenario, World};

#[derive(clap::Args, Clone, Debug)]
pub struct ConformanceArgs {
    /// Golden files (`argos-golden/*.json`).
    #[arg(required = true, value_name = "FILE.json")]
    pub files: Vec<PathBuf>,
    /// Write the full comparison (every case, sensor and mismatch) here as JSON.
    #[arg(long, value_name = "OUT")]
    pub json: Option<PathBuf>,
    /// Largest accepted deviation of a proximity or ground value.
    #[arg(long, default_value_t = 1e-6)]
    pub tol_value: f64,
    /// Largest accepted deviation of a distance or range, in cm.
    #[arg(long, default_value_t = 1e-4)]
    pub tol_distance: f64,
    /// Largest accepted deviation of an angle, in rad.
    #[arg(long, default_value_t = 1e-6)]
    pub tol_angle: f64,
    /// Print every reading outside tolerance, not only the first few of each case.
    #[arg(long)]
    pub verbose: bool,
}

#[derive(Serialize)]
struct FileReport {
    file: String,
    /// Set when the file could not be read or parsed; then it has no cases.
    error: Option<String>,
    cases: Vec<CaseReport>,
}

#[derive(Serialize)]
struct Report {
    tolerances: Tolerances,
    files: Vec<FileReport>,
    passed: u64,
    failed: u64,
    /// Cases ARGoS itself stopped on, where the world did what it must instead.
    argos_stops: u64,
}

impl Report {
    fn count(&mut self, r: &CaseReport) {
        match r.verdict() {
            Verdict::Passed => self.passed += 1,
            Verdict::Failed => self.failed += 1,
            Verdict::ArgosStops => self.argos_stops += 1,
        }
    }

    fn summary(&self) -> String {
        format!(
            "{} passed, {} failed, {} where ARGoS stops",
            self.passed, self.failed, self.argos_stops
        )
    }
}

/// The summary line of a run that checked nothing.
const NOTHING: &str = "0 passed, 0 failed, 0 where ARGoS stops";

/// Mismatches printed per case unless `--verbose`.
const SHOWN: usize = 5;

pub fn main(args: ConformanceArgs) -> ExitCode {
    let tol = Tolerances {
        value: args.tol_value,
        distance_cm: args.tol_distance,
        angle: args.tol_angle,
    };
    if ![tol.value, tol.distance_cm, tol.angle]
        .iter()
        .all(|t| t.is_finite() && *t >= 0.0)
    {
        eprintln!("launch conformance: tolerances must be finite and not negative");
        println!("{NOTHING}");
        return ExitCode::from(2);
    }
    if let Some(Err(e)) = args
        .json
        .as_deref()
        .map(|p| protocol::args::check_output_file("--json", p))
    {
        eprintln!("launch conformance: {e}");
        println!("{NOTHING}");
        return ExitCode::from(2);
    }
    let base = Scenario::default_landmarks();
    let mut report = Report {
        tolerances: tol,
        files: Vec::new(),
        passed: 0,
        failed: 0,
        argos_stops: 0,
    };
    for path in &args.files {
        let name = path.display().to_string();
        let parsed = std::fs::read_to_string(path)
            .map_err(|e| format!("{name}: cannot read the file: {e}"))
            .and_then(|text| golden_arena::read(&text, &name, &base).map_err(|e| e.to_string()));
        let entries = match parsed {
            Ok(f) => f,
            Err(e) => {
                println!("{e}");
                // A file that cannot be read counts as one failed case: nothing was checked.
                report.failed += 1;
                report.files.push(FileReport {
                    file: name,
                    error: Some(e),
                    cases: Vec::new(),
                });
                continue;
            }
        };
        println!("{name}: {} cases", entries.len());
        let mut cases = Vec::new();
        for entry in &entries {
            let r = check_entry(entry, &tol);
            print_case(&r, args.verbose);
            report.count(&r);
            cases.push(r);
        }
        report.files.push(FileReport {
            file: name,
            error: None,
            cases,
        });
    }
    let mut code = if report.failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    };
    if let Some(out) = &args.json {
        let written = serde_json::to_string_pretty(&report)
            .map_err(|e| e.to_string())
            .and_then(|text| std::fs::write(out, text + "\n").map_err(|e| e.to_string()));
        if let Err(e) = written {
            eprintln!("launch conformance: cannot write {}: {e}", out.display());
            code = ExitCode::from(2);
        }
    }
    println!("{}", report.summary());
    code
}

/// One case of a file, checked: compared with ARGoS's readings, or, where ARGoS itself
/// stopped, against what the world must do instead.
fn check_entry(entry: &Entry, tol: &Tolerances) -> CaseReport {
    let refused = |why: &str| {
        let mut r = CaseReport::new(&entry.name);
        r.error = Some(why.to_string());
        r
    };
    let Some(stop) = &entry.argos_stopped else {
        return match &entry.case {
            Ok(Runnable { file, case, base }) => run_case(file, case, base, tol),
            // A case that needs what the world does not simulate: nothing was checked.
            Err(why) => refused(why),
        };
    };
    let stopped = |world: String| StoppedReport {
        argos: stop.message.clone(),
        world,
    };
    match (stop.then, &entry.case) {
        (Stop::Refuses, Err(why)) => {
            let mut r = CaseReport::new(&entry.name);
            r.argos_stopped = Some(stopped(format!("refuses it too: {why}")));
            r
        }
        (Stop::Refuses, Ok(Runnable { file, case, base })) => match case.scenario(file, base) {
            Err(e) => {
                let mut r = CaseReport::new(&entry.name);
                r.argos_stopped = Some(stopped(format!("refuses it too: {e}")));
                r
            }
            Ok(_) => refused(&format!(
                "{}: case `{}`: {}, at start-up; the world accepts the case",
                file.file, entry.name, stop.message
            )),
        },
        (Stop::ReadsOn, Ok(Runnable { file, case, base })) => {
            let mut r = run_case(file, case, base, tol);
            r.argos_stopped = Some(stopped(
                "reads on: each ground sensor beyond the floor image reads the pixel nearest it"
                    .into(),
            ));
            r
        }
        (Stop::ReadsOn, Err(why)) => refused(why),
    }
}

/// Runs one case through the world and compares every listed tick.
fn run_case(file: &GoldenFile, case: &GoldenCase, base: &Scenario, tol: &Tolerances) -> CaseReport {
    let mut report = CaseReport::new(&case.name);
    let scenario = match case.scenario(file, base) {
        Ok(s) => s,
        Err(e) => {
            report.error = Some(e.to_string());
            return report;
        }
    };
    if let Some(noise) = &case.noise {
        // Noisy readings cannot match ARGoS's draws: their statistics are compared.
        world::sim::noise_check::replay(file, case, noise, &scenario, tol, &mut report);
        return report;
    }
    let mut world = World::with_poses(&scenario, &case.poses());
    let n = world.robot_count();
    let mut frames = vec![SensorFrame::EMPTY; n];
    let mut commands: Vec<Command> = (1..=n as u32).map(Command::idle).collect();
    let mut expected = case.readings.iter().peekable();
    while world.tick() < case.last_tick() {
        let producing = world.tick() + 1;
        for (k, cmd) in commands.iter_mut().enumerate() {
            // The case's controller (its wheels at 0, its number in RAB byte 1 from its first
            // step on, so the step that produces tick 2 carries it).
            cmd.tick = world.tick();
            case.command(k, producing, cmd);
            // What the case's own scripts set (its plan of wheel speeds), over that.
            case.devices.scripted(case.robots[k].number, producing, cmd);
        }
        if let Err(e) = world.step(&commands, &mut frames) {
            report.error = Some(format!(
                "{}: case `{}`: the world refused tick {producing}: {e}",
                file.file, case.name
            ));
            return report;
        }
        let tick = world.tick();
        if let Some(r) = expected.next_if(|r| r.tick == tick) {
            for (k, want) in r.robots.iter().enumerate() {
                let Some(want) = want else { continue };
                let pose = world.bodies()[k].pose;
                report.compare(
                    tick,
                    &case.robots[k].id,
                    want,
                    &frames[k],
                    pose,
                    &scenario.devices,
                    tol,
                );
            }
        }
        // The boxes and cylinders the robots pushed, where ARGoS logged them.
        for want in case.objects.iter().filter(|o| o.tick == tick) {
            let arena = world.arena();
            let boxes = scenario.arena.boxes.iter().map(|b| &b.name);
            if let Some(k) = boxes.clone().position(|id| *id == want.id) {
                let b = &arena.boxes[k];
                report.compare_object(want, b.centre[0], b.centre[1], b.yaw(), tol);
            } else if let Some(k) = scenario
                .arena
                .cylinders
                .iter()
                .position(|c| c.id == want.id)
            {
                let c = &arena.cylinders[k];
                // A cylinder's turn changes nothing it does: its angle is the engine's.
                let yaw = world.cylinder_angle(k);
                report.compare_object(want, c.centre.x, c.centre.y, yaw, tol);
            }
        }
    }
    report
}

fn print_case(r: &CaseReport, verbose: bool) {
    let verdict = match r.verdict() {
        Verdict::Passed => "ok",
        Verdict::Failed => "FAILED",
        Verdict::ArgosStops => "ok, where ARGoS stops",
    };
    println!("  case {}: {verdict}", r.name);
    if let Some(s) = &r.argos_stopped {
        println!("    ARGoS: {}", s.argos);
        println!("    the world {}", s.world);
    }
    if let Some(e) = &r.error {
        println!("    refused: {e}");
        return;
    }
    for sensor in sensors() {
        let Some(s) = r.sensors.get(sensor) else {
            continue;
        };
        if s.readings == 0 && s.outside == 0 {
            continue;
        }
        println!(
            "    {sensor:<14} {:>4} readings, {:>3} outside, worst {}",
            s.readings,
            s.outside,
            worst(&s.worst)
        );
    }
    for l in &r.noise {
        let verdict = if l.problems.is_empty() {
            "ok"
        } else {
            "OUTSIDE"
        };
        println!(
            "    noise {} {:<28} n {}/{} mean {:.6}/{:.6} (±{:.1e}) std {:.6}/{:.6} (±{:.1e}) range [{:.6}, {:.6}]/[{:.6}, {:.6}] {verdict}",
            l.robot,
            l.channel,
            l.argos[0],
            l.ours[0],
            l.argos[1],
            l.ours[1],
            l.mean_tol,
            l.argos[2],
            l.ours[2],
            l.std_tol,
            l.argos[3],
            l.argos[4],
            l.ours[3],
            l.ours[4],
        );
    }
    for why in &r.skipped {
        println!("    noise skipped: {why}");
    }
    let shown = if verbose { usize::MAX } else { SHOWN };
    for m in r.mismatches.iter().take(shown) {
        let at = m.index.map(|i| format!("[{i}]")).unwrap_or_default();
        println!(
            "    tick {} {} {}{at}: {}",
            m.tick, m.robot, m.sensor, m.what
        );
    }
    if r.mismatches.len() > shown {
        println!(
            "    ... {} more (--verbose or --json to see all)",
            r.mismatches.len() - shown
        );
    }
}

fn worst(w: &BTreeMap<String, f64>) -> String {
    if w.is_empty() {
        return "-".into();
    }
    w.iter()
        .map(|(q, v)| format!("{q} {v:.2e}"))
        .collect::<Vec<_>>()
        .join(", ")
}
