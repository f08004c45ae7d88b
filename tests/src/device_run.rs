//! A device's end-to-end run: the built-in scenario with the device's tables, a Lua script of
//! `tests/data/lua/` steering every robot by the device, and `launch run` of it on a transport,
//! recorded in a trace. The tests of devices (`e2e/camera.rs`, `e2e/light.rs`,
//! `solo/devices.rs`) make their runs, and compare the transports, through this one fixture.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use serde_json::Value;
use world::run::trace::Trace;

use crate::{assert_clean, bin, digest, scratch_dir, text};

/// `tests/data/lua/`, where the device tests' scripts are and where their robots run (the
/// folder the bridges allow for Lua).
pub fn lua_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/lua")
}

/// `a - b` as an angle in [-pi, pi]: how far a robot's heading is from a direction.
pub fn angle_off(a: f64, b: f64) -> f64 {
    protocol::angle::signed_normalize(a - b)
}

/// One device test's runs, all made alike but for their run id and transport.
pub struct DeviceRun {
    /// The scratch folder of the runs' files ([`scratch_dir`]).
    pub folder: &'static str,
    /// What the built-in scenario gets after it: the device's tables and the arena's entities
    /// they sense.
    pub tables: String,
    /// The script of every robot, in [`lua_dir`].
    pub script: &'static str,
    pub seed: u64,
    pub ticks: u64,
    /// How many robots and where: `--robots N`, or `--set robots.count=N` beside a placement
    /// of their own (which `--robots` would scale).
    pub robots: Vec<String>,
    /// Every how many ticks the trace records.
    pub trace_every: u64,
}

impl DeviceRun {
    /// The scenario file of run `run`: the built-in scenario, the tables and the script.
    pub fn scenario(&self, run: &str) -> PathBuf {
        let dir = lua_dir().canonicalize().unwrap();
        let text = format!(
            "{}\n{}\n[lua]\nscript = \"{}\"\nwork_dir = \"{}\"\nid_prefix = \"fb\"\n",
            world::sim::scenario::DEFAULT_SCENARIO_TOML,
            self.tables,
            dir.join(self.script).display(),
            dir.display()
        );
        let path = scratch_dir(self.folder).join(format!("{run}.toml"));
        std::fs::write(&path, text).unwrap();
        path
    }

    /// `launch run` of run `run` (its scenario written first), its result written to `json`,
    /// on no transport yet: the caller adds `--transport` or `--hosts`.
    pub fn flags(&self, run: &str, json: &Path) -> Vec<String> {
        let mut f: Vec<String> = [
            "run",
            "--quiet",
            "--no-latency",
            "--until",
            "never",
            "--seed",
            &self.seed.to_string(),
            "--max-ticks",
            &self.ticks.to_string(),
            "--run-id",
            run,
        ]
        .map(String::from)
        .to_vec();
        f.extend(self.robots.iter().cloned());
        f.extend([
            "--scenario".into(),
            self.scenario(run).display().to_string(),
        ]);
        f.extend(["--json".into(), json.display().to_string()]);
        f
    }

    /// Run `run` on `transport`, recorded in a trace: its result and its trace.
    pub fn recorded(&self, run: &str, transport: &str) -> (Value, Trace) {
        let dir = scratch_dir(self.folder);
        let json = dir.join(format!("{run}-{transport}.json"));
        let trace = dir.join(format!("{run}-{transport}.trace"));
        let out = Command::new(bin("launch"))
            .args(self.flags(run, &json))
            .args(["--transport", transport, "--trace-every"])
            .arg(self.trace_every.to_string())
            .arg("--trace")
            .arg(&trace)
            .env("RUST_LOG", "warn")
            .stdin(Stdio::null())
            .output()
            .expect("launch runs");
        assert!(out.status.success(), "{transport}:\n{}", text(&out));
        let result = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        (result, Trace::open_strict(&trace).unwrap())
    }

    /// Run `run` in process, its trace checked by `check`, then with one agent process per
    /// robot: the two digests equal, no fault, the traces equal frame by frame, and nothing
    /// of the run left behind.
    pub fn assert_same_in_agent_processes(&self, run: &str, check: impl FnOnce(&Trace)) {
        let (inproc, inproc_trace) = self.recorded(run, "inproc");
        check(&inproc_trace);
        let (shm, shm_trace) = self.recorded(run, "shm");
        assert_eq!(digest(&shm), digest(&inproc), "agents vs in process");
        assert_eq!(shm["faults"], serde_json::json!([]), "{shm}");
        assert_eq!(shm_trace.frames, inproc_trace.frames);
        assert_clean(run);
    }
}
