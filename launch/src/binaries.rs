//! Where the `world` and `robot-agent` binaries of a distributed run are.
//!
//! They live beside `launch` in one build folder. `cargo run -p launch` builds only the
//! launcher, so when cargo runs it, the launcher first builds the workspace's binaries with the
//! same profile and build folder: on a fresh clone the README's one command is enough, and after an edit the world and
//! the agents are never older than the launcher. A build that is up to date costs cargo's
//! no-op check, a fraction of a second. Started any other way (an installed binary, a test, a
//! script), the launcher only looks, and `CHAINSIM_BIN_DIR` may point elsewhere. The LuaJIT
//! agent (`robot-agent-luajit`) is a build of robot-agent with other features, made the same
//! way when a run first asks for it.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use protocol::agent::LuaEngine;
use world::run::RunSpec;

pub struct Binaries {
    pub world: PathBuf,
    /// The agent program of the run's built-in controllers: `robot-agent`, or
    /// `robot-agent-luajit` for a Lua script on LuaJIT ([`Binaries::for_spec`]).
    pub agent: PathBuf,
    dir: PathBuf,
}

impl Binaries {
    pub fn locate() -> Result<Binaries, String> {
        let dir = match std::env::var_os("CHAINSIM_BIN_DIR") {
            Some(d) => PathBuf::from(d),
            None => {
                let dir = own_dir()?;
                if let Some(cargo) = cargo_running_launch() {
                    build_once(&cargo, &dir, Build::Workspace)?;
                }
                dir
            }
        };
        Ok(Binaries {
            world: find(&dir, "world", Build::Workspace)?,
            agent: find(&dir, "robot-agent", Build::Workspace)?,
            dir,
        })
    }

    /// These binaries with the agent program that `spec`'s Lua engine needs, built first
    /// when cargo runs the launcher (the LuaJIT agent is a build of its own, made on first
    /// use).
    pub fn for_spec(mut self, spec: &RunSpec) -> Result<Binaries, String> {
        let engine = spec.scenario.lua.as_ref().map(|l| l.engine);
        if engine != Some(LuaEngine::Luajit) {
            return Ok(self);
        }
        if std::env::var_os("CHAINSIM_BIN_DIR").is_none()
            && let Some(cargo) = cargo_running_launch()
        {
            build_once(&cargo, &self.dir, Build::LuajitAgent)?;
        }
        self.agent = find(
            &self.dir,
            LuaEngine::Luajit.agent_program(),
            Build::LuajitAgent,
        )?;
        Ok(self)
    }
}

impl Binaries {
    /// Every agent program of this build that exists (robot-agent, and its LuaJIT build once
    /// made): what a host bridge runs without being told to allow it.
    pub fn agent_programs(&self) -> Vec<PathBuf> {
        ["robot-agent", LuaEngine::Luajit.agent_program()]
            .iter()
            .map(|name| self.dir.join(name))
            .filter(|p| p.is_file())
            .collect()
    }
}

/// The folder of the running launcher.
fn own_dir() -> Result<PathBuf, String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot find launch's own path: {e}"))?;
    Ok(exe.parent().map(PathBuf::from).unwrap_or_default())
}

/// `dir/name`, or what to do to have it.
fn find(dir: &Path, name: &str, build: Build) -> Result<PathBuf, String> {
    let p = dir.join(name);
    if p.is_file() {
        return Ok(p);
    }
    Err(format!(
        "{} not found: build it ({}), run the launcher with `cargo run --release -p launch -- \
         ...`, or set CHAINSIM_BIN_DIR",
        p.display(),
        build.command()
    ))
}

/// What the launcher builds when cargo runs it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Build {
    /// Every binary of the workspace.
    Workspace,
    /// `robot-agent-luajit` ([`LuaEngine::cargo_build_args`]).
    LuajitAgent,
}

impl Build {
    fn args(self) -> &'static [&'static str] {
        match self {
            Build::Workspace => &["--workspace", "--bins"],
            Build::LuajitAgent => LuaEngine::Luajit.cargo_build_args(),
        }
    }

    /// The command a user types (release profile).
    fn command(self) -> String {
        format!("cargo build --release {}", self.args().join(" "))
    }

    fn what(self) -> &'static str {
        match self {
            Build::Workspace => "the world and robot-agent binaries",
            Build::LuajitAgent => "the LuaJIT agent (robot-agent-luajit)",
        }
    }
}

/// `CARGO`, when cargo runs this very package (`cargo run -p launch`). cargo replaces itself
/// with the program it runs, so the sign is the package name cargo sets for it: a test or
/// script run under cargo passes `CARGO` on to the launchers it starts too, but with its own
/// package's name.
fn cargo_running_launch() -> Option<PathBuf> {
    let cargo = PathBuf::from(std::env::var_os("CARGO")?);
    (std::env::var("CARGO_PKG_NAME").ok()? == env!("CARGO_PKG_NAME")).then_some(cargo)
}

/// Runs `build` into `profile_dir` (`<target>/<profile>`), once per process and kind;
/// cargo's own progress goes to stderr.
fn build_once(cargo: &Path, profile_dir: &Path, build: Build) -> Result<(), String> {
    static WORKSPACE: OnceLock<Result<(), String>> = OnceLock::new();
    static LUAJIT_AGENT: OnceLock<Result<(), String>> = OnceLock::new();
    let once = match build {
        Build::Workspace => &WORKSPACE,
        Build::LuajitAgent => &LUAJIT_AGENT,
    };
    once.get_or_init(|| {
        let (Some(target), Some(profile)) = (
            profile_dir.parent(),
            profile_dir.file_name().and_then(|p| p.to_str()),
        ) else {
            return Err(format!(
                "{} is not a cargo build folder (<target>/<profile>)",
                profile_dir.display()
            ));
        };
        let mut cmd = Command::new(cargo);
        protocol::cargo::without_program_env(&mut cmd);
        cmd.arg("build")
            .args(build.args())
            .arg("--quiet")
            .arg("--target-dir")
            .arg(target);
        match profile {
            "debug" => {}
            "release" => {
                cmd.arg("--release");
            }
            other => {
                cmd.args(["--profile", other]);
            }
        }
        if let Some(manifest) = std::env::var_os("CARGO_MANIFEST_PATH") {
            cmd.arg("--manifest-path").arg(manifest);
        }
        eprintln!("launch: building {} ({profile})", build.what());
        let status = cmd
            .status()
            .map_err(|e| format!("cannot run {}: {e}", cargo.display()))?;
        if status.success() {
            Ok(())
        } else {
            Err(format!(
                "building {} failed ({status}); see cargo's messages above",
                build.what()
            ))
        }
    })
    .clone()
}
