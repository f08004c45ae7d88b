//! Traces, snapshots and replays, end to end: a recorded run reads back with the run's own
//! poses, the snapshot is well-formed SVG with one shape per robot, the replay is one page
//! with the trace in it and nothing fetched from outside, and headless Chromium draws the
//! robots of a chosen tick where the trace says they are.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use chainsim_tests::{bin, scratch_dir};
use protocol::SensorFrame;
use robot_agent::ChainController;
use robot_agent::inproc::{InprocTransport, RustSwarm};
use world::run::Variant;
use world::run::faults::FaultSchedule;
use world::run::session::{Observer, SessionConfig, StopRule, Unobserved};
use world::run::trace::{self, Trace, TraceOptions};
use world::sim::body::Pose;
use world::{FailureMode, Liveness, Scenario, World};

/// A scratch folder per test, under the target directory, left behind for inspection.
fn scratch(test: &str) -> PathBuf {
    let dir = scratch_dir(test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `<target>` from `<target>/<profile>/deps/<this test>`.
fn target_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.ancestors().nth(3).unwrap().to_path_buf()
}

fn launch(args: &[&str]) -> Output {
    Command::new(bin("launch"))
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("launch runs")
}

fn launch_ok(args: &[&str]) -> String {
    let out = launch(args);
    assert!(
        out.status.success(),
        "launch {args:?} failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn scenario(robots: u32) -> Scenario {
    Scenario::load_or_default(None, &[format!("robots.count={robots}")]).unwrap()
}

/// Every tick's poses, as the run saw them.
#[derive(Default)]
struct Capture(Vec<(u64, Vec<Pose>, Vec<u8>)>);

impl Observer for Capture {
    fn on_tick(&mut self, world: &World, _frames: &[SensorFrame]) {
        self.0.push((
            world.tick(),
            world.bodies().iter().map(|b| b.pose).collect(),
            world
                .experiment()
                .chain()
                .expect("the chain study")
                .states()
                .to_vec(),
        ));
    }
}

fn run(
    s: &Scenario,
    seed: u64,
    ticks: u64,
    trace: Option<&TraceOptions>,
    observer: &mut dyn Observer,
) -> world::run::result::RunResult {
    let mut world = World::new(s, seed).unwrap();
    // The in-process runner, driven here so that the test can hold the world and its
    // observers.
    let stop = AtomicBool::new(false);
    let swarm = RustSwarm::<ChainController>::new(s.robots.count, &s.controller, seed).unwrap();
    let mut transport = InprocTransport::new(swarm, FaultSchedule::default(), seed, &stop);
    let config = SessionConfig {
        seed,
        max_ticks: ticks,
        stop: StopRule::Never,
        on_failure: FailureMode::Inert,
        variant: Variant::Reference,
    };
    trace::run_session(trace, &mut world, &mut transport, &config, observer, &stop).unwrap()
}

#[test]
fn a_trace_reads_back_with_the_runs_poses_and_leaves_the_digest_alone() {
    let dir = scratch("readback");
    let path = dir.join("run.trace");
    let s = scenario(12);
    let every = 7;
    let mut capture = Capture::default();
    let traced = run(
        &s,
        3,
        703,
        Some(&TraceOptions::new(&path, every)),
        &mut capture,
    );
    let plain = run(&s, 3, 703, None, &mut Unobserved);
    assert_eq!(traced.digest, plain.digest, "recording changed the run");

    let t = Trace::open_strict(&path).unwrap();
    assert_eq!(t.header.seed, 3);
    assert_eq!(t.header.robots, 12);
    assert_eq!(t.header.trace_every, every);
    assert_eq!(t.header.scenario().unwrap(), s);
    let end = t.end.as_ref().unwrap();
    assert_eq!(end.digest, traced.digest);
    assert_eq!(end.final_tick, 703);

    // Placement, every 7th tick, and the last one.
    let mut want: Vec<u64> = (0..=703).step_by(every as usize).collect();
    want.push(703);
    assert_eq!(t.frames.iter().map(|f| f.tick).collect::<Vec<_>>(), want);
    let placed = World::new(&s, 3).unwrap();
    let first: Vec<Pose> = t.frames[0].bodies().iter().map(|b| b.pose).collect();
    let placed: Vec<Pose> = placed.bodies().iter().map(|b| b.pose).collect();
    assert_eq!(first, placed);
    let mut moved = 0;
    for f in &t.frames[1..] {
        let (_, poses, states) = &capture.0[f.tick as usize - 1];
        let got: Vec<Pose> = f.bodies().iter().map(|b| b.pose).collect();
        // Bit for bit: the trace stores the f64s themselves.
        assert_eq!(&got, poses, "tick {}", f.tick);
        assert_eq!(&f.states(), states, "tick {}", f.tick);
        moved += got.iter().zip(&first).filter(|(a, b)| a != b).count();
    }
    assert!(
        moved > 0,
        "nobody moved in 700 ticks: the test proves little"
    );
}

/// A run long enough for robots to leave the nest, recorded through the command line.
fn recorded_run(dir: &Path, robots: u32, ticks: u64, every: u64) -> PathBuf {
    let path = dir.join("run.trace");
    launch_ok(&[
        "run",
        "--seed",
        "2",
        "--robots",
        &robots.to_string(),
        "--max-ticks",
        &ticks.to_string(),
        "--until",
        "never",
        "--trace",
        path.to_str().unwrap(),
        "--trace-every",
        &every.to_string(),
    ]);
    path
}

#[test]
fn snapshot_is_well_formed_svg_with_one_shape_per_robot() {
    let dir = scratch("snapshot");
    let trace = recorded_run(&dir, 10, 900, 4);
    let svg_path = dir.join("snap.svg");
    launch_ok(&[
        "snapshot",
        trace.to_str().unwrap(),
        "--tick",
        "600",
        "--out",
        svg_path.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&svg_path).unwrap();
    let doc = roxmltree::Document::parse(&text).expect("well-formed XML");
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    let robots = doc
        .descendants()
        .filter(|n| {
            n.tag_name().name() == "circle"
                && n.attribute("class")
                    .is_some_and(|c| c.split_whitespace().next() == Some("robot"))
        })
        .count();
    assert_eq!(robots, 10);
    assert!(
        text.contains("tick 600"),
        "the tick is written in the picture"
    );

    // A tick that was not recorded draws the last one before it, and says so.
    let out = launch(&[
        "snapshot",
        trace.to_str().unwrap(),
        "--tick",
        "601",
        "--out",
        svg_path.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("drawing tick 600"));
}

#[test]
fn replay_is_one_page_with_the_trace_and_no_external_url() {
    let dir = scratch("replay");
    let trace_path = recorded_run(&dir, 8, 600, 3);
    let html_path = dir.join("replay.html");
    launch_ok(&[
        "replay",
        trace_path.to_str().unwrap(),
        "--out",
        html_path.to_str().unwrap(),
    ]);
    let html = std::fs::read_to_string(&html_path).unwrap();
    assert!(!html.contains("http://") && !html.contains("https://"));
    for tag in ["<link", "<img", "<iframe", "src=", "@import", "url("] {
        assert!(
            !html.contains(tag),
            "the page may load nothing: found {tag}"
        );
    }
    let meta = meta_of(&html);
    let t = Trace::open_strict(&trace_path).unwrap();
    let ticks: Vec<u64> = t.frames.iter().map(|f| f.tick).collect();
    let shown: Vec<u64> = meta["ticks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(shown, ticks, "a short trace is embedded whole");
    assert_eq!(meta["robots"], 8);
    assert_eq!(meta["seed"], 2);
    use base64::Engine;
    let data = base64::engine::general_purpose::STANDARD
        .decode(block(&html, "chainsim-data").trim())
        .unwrap();
    let layout = &meta["layout"];
    assert_eq!(
        layout["poses_len"].as_u64().unwrap() as usize,
        ticks.len() * 8 * 3
    );
    assert_eq!(
        data.len() as u64,
        layout["status_offset"].as_u64().unwrap() + layout["status_len"].as_u64().unwrap()
    );
    // The poses are the trace's, as f32.
    let f = &t.frames[ticks.len() / 2];
    let at = (ticks.len() / 2 * 8 + 5) * 3 * 4;
    let x = f32::from_le_bytes(data[at..at + 4].try_into().unwrap());
    assert_eq!(x, f.robots[5].x as f32);

    // Thinning for long traces keeps the last frame.
    launch_ok(&[
        "replay",
        trace_path.to_str().unwrap(),
        "--out",
        html_path.to_str().unwrap(),
        "--max-frames",
        "20",
    ]);
    let meta = meta_of(&std::fs::read_to_string(&html_path).unwrap());
    let shown = meta["ticks"].as_array().unwrap();
    assert!(shown.len() <= 21, "{} frames", shown.len());
    assert_eq!(shown.last().unwrap().as_u64(), ticks.last().copied());
}

/// The text of the page's `<script id="...">` block.
fn block(html: &str, id: &str) -> String {
    let open = format!(r#"<script id="{id}""#);
    let at = html.find(&open).unwrap_or_else(|| panic!("no {id} block"));
    let start = at + html[at..].find('>').unwrap() + 1;
    let end = start + html[start..].find("</script>").unwrap();
    html[start..end].to_string()
}

fn meta_of(html: &str) -> serde_json::Value {
    serde_json::from_str(&block(html, "chainsim-meta")).unwrap()
}

#[test]
fn cut_and_foreign_traces_give_clear_errors() {
    let dir = scratch("damaged");
    let trace = recorded_run(&dir, 6, 1500, 1);
    let bytes = std::fs::read(&trace).unwrap();
    let cut = dir.join("cut.trace");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let strict = Trace::open_strict(&cut).unwrap_err().to_string();
    assert!(
        strict.contains("cut.trace") && strict.contains("truncated after tick"),
        "{strict}"
    );
    // The commands still show what a cut trace holds, with a warning.
    let out = launch(&[
        "snapshot",
        cut.to_str().unwrap(),
        "--out",
        dir.join("cut.svg").to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("warning") && err.contains("truncated"),
        "{err}"
    );

    let foreign = dir.join("foreign.trace");
    std::fs::write(&foreign, b"{\"not\": \"a trace\"}").unwrap();
    let out = launch(&[
        "replay",
        foreign.to_str().unwrap(),
        "--out",
        dir.join("x.html").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("foreign.trace") && err.contains("not a chainsim trace"),
        "{err}"
    );
    assert!(!dir.join("x.html").exists());
}

/// The trace file with its decompressed content passed through `edit`, then recompressed.
fn recompressed_with(bytes: &[u8], edit: impl FnOnce(&mut Vec<u8>)) -> Vec<u8> {
    use std::io::{Read, Write};
    let mut content = Vec::new();
    flate2::read::ZlibDecoder::new(&bytes[12..])
        .read_to_end(&mut content)
        .unwrap();
    edit(&mut content);
    let mut z = flate2::write::ZlibEncoder::new(bytes[..12].to_vec(), flate2::Compression::fast());
    z.write_all(&content).unwrap();
    z.finish().unwrap()
}

/// A trace altered and recompressed (so that zlib's own checks pass) is caught by its
/// content checksum: the commands show only the frames before the altered one, and say so;
/// an altered header is refused outright.
#[test]
fn altered_traces_fail_their_checksum() {
    let dir = scratch("altered");
    let trace = recorded_run(&dir, 6, 300, 1);
    let bytes = std::fs::read(&trace).unwrap();
    let whole = Trace::open_strict(&trace).unwrap();

    let altered = dir.join("altered.trace");
    std::fs::write(
        &altered,
        recompressed_with(&bytes, |c| {
            let at = c.len() * 3 / 5;
            c[at] ^= 0x04;
        }),
    )
    .unwrap();
    let strict = Trace::open_strict(&altered).unwrap_err().to_string();
    assert!(
        strict.contains("altered.trace") && strict.contains("content checksum mismatch"),
        "{strict}"
    );
    let shown = Trace::open(&altered).unwrap();
    assert!(!shown.frames.is_empty() && shown.frames.len() < whole.frames.len());
    assert_eq!(shown.frames[..], whole.frames[..shown.frames.len()]);
    for args in [
        vec!["snapshot", altered.to_str().unwrap(), "--out"],
        vec!["replay", altered.to_str().unwrap(), "--out"],
    ] {
        let out_file = dir.join(format!("altered.{}", args[0]));
        let mut args = args.clone();
        args.push(out_file.to_str().unwrap());
        let out = launch(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{args:?}: {err}");
        assert!(
            err.contains("warning")
                && err.contains("content checksum mismatch in the frame record"),
            "{err}"
        );
    }

    let header = dir.join("header.trace");
    std::fs::write(&header, recompressed_with(&bytes, |c| c[40] ^= 0x01)).unwrap();
    let svg = dir.join("header.svg");
    let out = launch(&[
        "snapshot",
        header.to_str().unwrap(),
        "--out",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("header.trace")
            && err.contains("content checksum mismatch in the header record"),
        "{err}"
    );
    assert!(!svg.exists());
}

// ---------------------------------------------------------------------------------------------
// The browser test

/// The JSON text of `<pre id="{id}">` in a dumped DOM.
fn dumped_json(dom: &str, id: &str) -> serde_json::Value {
    let marker = format!(r#"<pre id="{id}">"#);
    // The last one: the check script, dumped with the page, may name the marker too.
    let start = dom.rfind(&marker).unwrap_or_else(|| {
        panic!(
            "no {id} in the page:\n{}",
            &dom[dom.len().saturating_sub(3000)..]
        )
    }) + marker.len();
    let text = &dom[start..start + dom[start..].find("</pre>").unwrap()];
    let text = text
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&amp;", "&");
    serde_json::from_str(&text).unwrap()
}

/// The Chromium that `build.rs` found (`CHROMIUM`, or Debian's `/usr/bin/chromium`): without
/// one the browser test is compiled as ignored, with the reason, instead of passing unrun.
fn chromium() -> PathBuf {
    PathBuf::from(option_env!("CHAINSIM_CHROMIUM").unwrap_or("chromium"))
}

/// Runs headless Chromium on `page` with `extra` arguments; stdout, or a panic with stderr.
/// Output goes through files: a dumped DOM holds the whole trace, far more than a pipe
/// buffers, and a child blocked on a full pipe never exits.
fn headless(chromium: &Path, page: &Path, extra: &[String]) -> String {
    let base = page.with_extension("");
    let profile = base.with_extension("chromium-profile");
    let (out_path, err_path) = (base.with_extension("stdout"), base.with_extension("stderr"));
    let mut child = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
            "--virtual-time-budget=5000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(format!("file://{}", page.display()))
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out_path).unwrap())
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .expect("chromium starts");
    let deadline = Instant::now() + Duration::from_secs(120);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("chromium did not finish within 120 s");
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let _ = std::fs::remove_dir_all(&profile);
    assert!(
        status.success(),
        "chromium failed ({status}): {}",
        std::fs::read_to_string(&err_path).unwrap_or_default()
    );
    std::fs::read_to_string(&out_path).unwrap()
}

#[test]
#[cfg_attr(
    not(chromium),
    ignore = "needs headless Chromium: apt-get install chromium (or set CHROMIUM=PATH)"
)]
fn headless_chromium_draws_the_robots_of_the_chosen_tick() {
    let chromium = chromium();
    let dir = scratch("browser");
    let trace_path = recorded_run(&dir, 16, 1200, 2);
    let html_path = dir.join("replay.html");
    launch_ok(&[
        "replay",
        trace_path.to_str().unwrap(),
        "--out",
        html_path.to_str().unwrap(),
    ]);
    let t = Trace::open_strict(&trace_path).unwrap();
    let frame = t.frame_at(1000).unwrap();
    assert_eq!(frame.tick, 1000);
    let r = t.header.scenario().unwrap().robots.body_radius;
    let robots: Vec<serde_json::Value> = frame
        .robots
        .iter()
        .enumerate()
        .map(|(i, rb)| {
            serde_json::json!({
                "id": i + 1, "x": rb.x, "y": rb.y, "state": rb.state,
                "failed": rb.liveness == Liveness::FailedInert,
                "removed": rb.liveness == Liveness::Removed,
            })
        })
        .collect();
    // Where robots stood at placement and nobody stands now: nothing robot-coloured there.
    let stale: Vec<[f64; 2]> = t.frames[0]
        .robots
        .iter()
        .map(|p| [p.x, p.y])
        .filter(|p| {
            frame
                .robots
                .iter()
                .all(|q| (q.x - p[0]).hypot(q.y - p[1]) > 3.0 * r)
        })
        .collect();
    assert!(
        stale.len() >= 3 && robots.len() == 16,
        "the run is too short for the test to mean much"
    );
    let html = std::fs::read_to_string(&html_path).unwrap();
    let page_for = |name: &str, play: bool| {
        let expect = serde_json::json!({
            "tick": 1000, "robots": robots, "stale": stale, "play": play,
        });
        let injected = format!(
            "<script>window.chainsimExpect = {expect};</script>\n<script>{}</script>\n</body>",
            include_str!("../../browser/replay_check.js")
        );
        let page = dir.join(name);
        std::fs::write(&page, html.replacen("</body>", &injected, 1)).unwrap();
        page
    };

    let dom = headless(
        &chromium,
        &page_for("replay_check.html", true),
        &["--dump-dom".into()],
    );
    let verdict = dumped_json(&dom, "chainsim-result");
    assert_eq!(verdict["ok"], true, "{verdict:#}");
    assert_eq!(verdict["checked"], 16);
    let played = dumped_json(&dom, "chainsim-played");
    let reached = played["tick"].as_u64().unwrap();
    assert!(
        (1040..=1160).contains(&reached) && played["playing"] == true,
        "after a second of play at 10x from tick 1000: {played}"
    );
    let page = page_for("replay_shot.html", false);

    let artifacts = target_dir().join("test-artifacts");
    std::fs::create_dir_all(&artifacts).unwrap();
    let png = artifacts.join("replay.png");
    let _ = std::fs::remove_file(&png);
    headless(
        &chromium,
        &page,
        &[
            format!("--screenshot={}", png.display()),
            "--window-size=1280,1100".into(),
        ],
    );
    let size = std::fs::metadata(&png).map(|m| m.len()).unwrap_or(0);
    assert!(
        size > 10_000,
        "screenshot {} is {size} bytes",
        png.display()
    );
    eprintln!("screenshot: {}", png.display());
}
