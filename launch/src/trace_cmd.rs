//! `launch run --trace`, `launch snapshot` and `launch replay`: recording a run and looking at
//! it afterwards, headless, as an SVG picture or a self-contained HTML player.
//!
//! The trace format and its recorder live in `world::run::trace`, so that the world server of a
//! distributed run records exactly what an in-process run does.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use base64::Engine;
use clap::Args;
use protocol::state_code;
use serde::Serialize;
use world::run::trace::{Trace, TraceFrame, TraceOptions};

type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

/// Recording flags of `launch run`.
#[derive(Args, Clone, Debug, Default)]
pub struct TraceArgs {
    /// Record the run into this trace file (for `launch snapshot` and `launch replay`).
    #[arg(long, value_name = "FILE")]
    pub trace: Option<PathBuf>,
    /// Record only every K-th tick (placement and the final tick are always recorded).
    #[arg(long, value_name = "K", default_value_t = 1, requires = "trace",
          value_parser = clap::value_parser!(u64).range(1..))]
    pub trace_every: u64,
}

impl TraceArgs {
    pub fn options(&self) -> Option<TraceOptions> {
        self.trace
            .as_ref()
            .map(|p| TraceOptions::new(p, self.trace_every))
    }
}

#[derive(Args, Debug)]
pub struct SnapshotArgs {
    /// A trace written by `launch run --trace`.
    pub file: PathBuf,
    /// Tick to draw: the frame recorded at it, or else the last one before it. Default: the
    /// last recorded tick.
    #[arg(long)]
    pub tick: Option<u64>,
    /// Where to write the SVG.
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
pub struct ReplayArgs {
    /// A trace written by `launch run --trace`.
    pub file: PathBuf,
    /// Where to write the HTML player.
    #[arg(long)]
    pub out: PathBuf,
    /// Keep every K-th recorded frame (default: as few as keep the file under
    /// --max-frames frames).
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u64).range(1..))]
    pub every: Option<u64>,
    /// Frames embedded at most when --every is not given: about 12 bytes per robot per frame
    /// before base64.
    #[arg(long, default_value_t = 3000)]
    pub max_frames: usize,
}

/// Reads a trace for display: a cut or damaged file still shows what it holds, with a
/// warning, since a run killed halfway is exactly the one someone wants to look at.
fn open(path: &Path) -> Result<Trace> {
    let trace = Trace::open(path)?;
    if let Some(d) = &trace.damage {
        if trace.frames.is_empty() {
            return Err(format!("{d}; no complete frame to show").into());
        }
        eprintln!(
            "launch: warning: {d}; showing the {} frames before it",
            trace.frames.len()
        );
    }
    if trace.frames.is_empty() {
        return Err(format!("trace {} holds no frame", path.display()).into());
    }
    Ok(trace)
}

pub fn snapshot(args: SnapshotArgs) -> Result<ExitCode> {
    let trace = open(&args.file)?;
    let frame = match args.tick {
        None => trace.frames.last(),
        Some(t) => trace.frame_at(t),
    }
    .ok_or_else(|| {
        format!(
            "trace {} starts at tick {}, after the requested tick",
            args.file.display(),
            trace.frames[0].tick
        )
    })?;
    if let Some(t) = args.tick.filter(|&t| t != frame.tick) {
        eprintln!(
            "launch: tick {t} was not recorded (every {} ticks); drawing tick {}",
            trace.header.trace_every, frame.tick
        );
    }
    let svg = render_snapshot(&trace, frame)?;
    protocol::args::write_atomic(&args.out, svg.as_bytes())?;
    println!(
        "snapshot of tick {} written to {}",
        frame.tick,
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// The SVG of one frame, drawn by the same code as a live world's snapshot.
pub fn render_snapshot(trace: &Trace, frame: &TraceFrame) -> Result<String> {
    let scenario = trace.header.scenario()?;
    let arena = world::sim::arena::Arena::new(&scenario);
    Ok(world::experiment::chain::svg::render_parts(
        &scenario,
        &arena,
        &frame.bodies(),
        &frame.states(),
        &frame.in_chain(),
        frame.tick,
        &frame.metrics(),
    ))
}

pub fn replay(args: ReplayArgs) -> Result<ExitCode> {
    let trace = open(&args.file)?;
    let html = render_replay(&trace, args.every, args.max_frames)?;
    protocol::args::write_atomic(&args.out, html.as_bytes())?;
    println!(
        "replay of {} ({} bytes) written to {}",
        args.file.display(),
        html.len(),
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

const TEMPLATE: &str = include_str!("../assets/replay.html");

/// Colours as `world::experiment::chain::svg` draws them, so a snapshot and a replay of a run look alike.
const STATE_COLOURS: [(u8, &str); 8] = [
    (state_code::EXIT_NEST, "#a6cee3"),
    (state_code::SPOT_REACHED, "#e31a1c"),
    (state_code::CHAIN_END, "#ff7f00"),
    (state_code::CHAIN_MEMBER, "#33a02c"),
    (state_code::CHAIN_JUNCTION, "#6a3d9a"),
    (state_code::CHAIN_FOLLOWING, "#1f78b4"),
    (state_code::ATTACHING, "#b15928"),
    (state_code::EXPLORER, "#f0e442"),
];
const FAILED_COLOUR: &str = "#7f7f7f";

#[derive(Serialize)]
struct StateInfo {
    code: u8,
    name: &'static str,
    colour: &'static str,
}

#[derive(Serialize)]
struct Layout {
    poses_offset: usize,
    poses_len: usize,
    pairs_offset: usize,
    pairs_len: usize,
    status_offset: usize,
    status_len: usize,
}

/// What the player reads besides the binary block: small per-frame series and the arena.
#[derive(Serialize)]
struct Meta<'a> {
    format: u32,
    scenario: &'a world::Scenario,
    seed: u64,
    variant: &'a str,
    transport: &'a str,
    chainsim_version: &'a str,
    robots: u32,
    trace_every: u64,
    /// Recorded frames per shown frame.
    stride: u64,
    ticks: Vec<u64>,
    in_chain: Vec<u32>,
    targets_occupied: Vec<usize>,
    /// Per frame, bit k set when target k holds a robot.
    targets_occupied_sets: Vec<u64>,
    /// Frames share link sets: chains change far less often than frames.
    link_set_offsets: Vec<usize>,
    frame_link_set: Vec<usize>,
    first_target_tick: Option<u64>,
    completion_tick: Option<u64>,
    connected_completion_tick: Option<u64>,
    digest: Option<&'a str>,
    damage: Option<String>,
    states: Vec<StateInfo>,
    failed_colour: &'static str,
    layout: Layout,
}

/// The player: the template with the trace embedded (a JSON block and a base64 block of
/// f32 poses, u16 link pairs and one status byte per robot and frame).
pub fn render_replay(trace: &Trace, every: Option<u64>, max_frames: usize) -> Result<String> {
    let header = &trace.header;
    let scenario = header.scenario()?;
    let n = header.robots as usize;
    if n > u16::MAX as usize {
        return Err(format!("a replay holds at most {} robots", u16::MAX).into());
    }
    let stride =
        every.unwrap_or_else(|| trace.frames.len().div_ceil(max_frames.max(2) - 1).max(1) as u64);
    let mut shown: Vec<&TraceFrame> = trace.frames.iter().step_by(stride as usize).collect();
    let last = trace.frames.last().expect("open() refuses an empty trace");
    if shown.last().map(|f| f.tick) != Some(last.tick) {
        shown.push(last);
    }

    let mut poses: Vec<f32> = Vec::with_capacity(shown.len() * n * 3);
    let mut status: Vec<u8> = Vec::with_capacity(shown.len() * n);
    let mut pairs: Vec<u16> = Vec::new();
    let mut link_set_offsets = vec![0];
    let mut frame_link_set = Vec::with_capacity(shown.len());
    let mut previous_links: Option<&[(u32, u32)]> = None;
    for f in &shown {
        for r in &f.robots {
            poses.extend([r.x as f32, r.y as f32, r.yaw as f32]);
            let mut s = r.state.min(15);
            s |= (r.in_chain as u8) << 4;
            s |= match r.liveness {
                world::Liveness::Alive => 0,
                world::Liveness::FailedInert => 32,
                world::Liveness::Removed => 64,
            };
            status.push(s);
        }
        if previous_links != Some(&f.links[..]) {
            for &(a, b) in &f.links {
                if a == 0 || b == 0 || a as usize > n || b as usize > n {
                    return Err(
                        format!("trace frame {} links robot ids out of range", f.tick).into(),
                    );
                }
                pairs.extend([(a - 1) as u16, (b - 1) as u16]);
            }
            link_set_offsets.push(pairs.len() / 2);
            previous_links = Some(&f.links);
        }
        frame_link_set.push(link_set_offsets.len() - 2);
    }
    let mut data = Vec::with_capacity(poses.len() * 4 + pairs.len() * 2 + status.len());
    for p in &poses {
        data.extend_from_slice(&p.to_le_bytes());
    }
    let pairs_offset = data.len();
    for p in &pairs {
        data.extend_from_slice(&p.to_le_bytes());
    }
    let status_offset = data.len();
    data.extend_from_slice(&status);

    let meta = Meta {
        format: 1,
        scenario: &scenario,
        seed: header.seed,
        variant: &header.variant,
        transport: &header.transport,
        chainsim_version: &header.chainsim_version,
        robots: header.robots,
        trace_every: header.trace_every,
        stride,
        ticks: shown.iter().map(|f| f.tick).collect(),
        in_chain: shown.iter().map(|f| f.robots_in_chain).collect(),
        targets_occupied: shown.iter().map(|f| f.targets_occupied_count()).collect(),
        targets_occupied_sets: shown
            .iter()
            .map(|f| {
                f.targets_occupied
                    .iter()
                    .take(31)
                    .enumerate()
                    .fold(0, |m, (k, &o)| m | ((o as u64) << k))
            })
            .collect(),
        link_set_offsets,
        frame_link_set,
        first_target_tick: last.first_target_tick,
        completion_tick: last.completion_tick,
        connected_completion_tick: last.connected_completion_tick,
        digest: trace.end.as_ref().map(|e| e.digest.as_str()),
        damage: trace
            .damage
            .as_ref()
            .map(|d| format!("{d}: showing the {} frames before it", trace.frames.len())),
        states: STATE_COLOURS
            .iter()
            .map(|&(code, colour)| StateInfo {
                code,
                name: state_code::name(code),
                colour,
            })
            .collect(),
        failed_colour: FAILED_COLOUR,
        layout: Layout {
            poses_offset: 0,
            poses_len: poses.len(),
            pairs_offset,
            pairs_len: pairs.len(),
            status_offset,
            status_len: status.len(),
        },
    };
    // Inside <script>, "</" could close the element: JSON allows "<" written as \u003c.
    let json = serde_json::to_string(&meta)?.replace('<', "\\u003c");
    let data = base64::engine::general_purpose::STANDARD.encode(&data);
    let title = format!("{}, seed {}", scenario.name, header.seed)
        .replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;");
    splice(
        TEMPLATE,
        &[
            ("__TITLE__", &title),
            ("__META__", &json),
            ("__DATA__", &data),
        ],
    )
}

/// Replaces each placeholder, in order, once: inserted text is never searched again, so a
/// scenario name cannot inject a placeholder.
fn splice(template: &str, parts: &[(&str, &str)]) -> Result<String> {
    let mut out =
        String::with_capacity(template.len() + parts.iter().map(|p| p.1.len()).sum::<usize>());
    let mut rest = template;
    for (key, value) in parts {
        let at = rest
            .find(key)
            .ok_or_else(|| format!("replay template lacks {key}"))?;
        out.push_str(&rest[..at]);
        out.push_str(value);
        rest = &rest[at + key.len()..];
    }
    out.push_str(rest);
    Ok(out)
}

/// A reader (or a browser reloading the page) never sees half a file.
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn template_has_each_placeholder_once_in_order() {
        let mut at = 0;
        for key in ["__TITLE__", "__META__", "__DATA__"] {
            assert_eq!(TEMPLATE.matches(key).count(), 1, "{key}");
            let k = TEMPLATE.find(key).unwrap();
            assert!(k > at, "{key} out of order");
            at = k;
        }
        assert!(!TEMPLATE.contains("http://") && !TEMPLATE.contains("https://"));
    }

    #[test]
    fn splice_does_not_reinterpret_inserted_text() {
        let out = splice("a __X__ b __Y__ c", &[("__X__", "__Y__"), ("__Y__", "2")]).unwrap();
        assert_eq!(out, "a __Y__ b 2 c");
    }
}
