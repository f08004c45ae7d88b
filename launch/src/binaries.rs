//! Where the `world` and `robot-agent` binaries of a distributed run are.
//!
//! They live beside `launch` in one build folder. `cargo run -p launch` builds only the
//! launcher, so when cargo runs it, the launcher first builds the workspace's binaries with the
//! same profile and build folder: on a fresh clone the README's one command is enough, and after an edit the world and
//! the agents are never older than the launcher. A build that is up to date costs cargo's
//! no-op check, a fraction of a second. Started any other way (an installed binary, a test, a
//! script), the launcher only looks, and `CHAINSIM_BIN_DIR` may point elsewhere.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

pub struct Binaries {
    pub world: PathBuf,
    pub agent: PathBuf,
}

impl Binaries {
    pub fn locate() -> Result<Binaries, String> {
        let dir = match std::env::var_os("CHAINSIM_BIN_DIR") {
            Some(d) => PathBuf::from(d),
            None => {
                let exe = std::env::current_exe()
                    .map_err(|e| format!("cannot find launch's own path: {e}"))?;
                let dir = exe.parent().map(PathBuf::from).unwrap_or_default();
                if let Some(cargo) = cargo_running_launch() {
                    build_once(&cargo, &dir)?;
                }
                dir
            }
        };
        let find = |name: &str| {
            let p = dir.join(name);
            if p.is_file() {
                Ok(p)
            } else {
                Err(format!(
                    "{} not found: build every binary (cargo build --release --workspace --bins), \
                     run the launcher with `cargo run --release -p launch -- ...`, or set \
                     CHAINSIM_BIN_DIR",
                    p.display()
                ))
            }
        };
        Ok(Binaries {
            world: find("world")?,
            agent: find("robot-agent")?,
        })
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

/// Builds the workspace's binaries into `profile_dir` (`<target>/<profile>`), once per
/// process; cargo's own progress goes to stderr.
fn build_once(cargo: &Path, profile_dir: &Path) -> Result<(), String> {
    static BUILT: OnceLock<Result<(), String>> = OnceLock::new();
    BUILT
        .get_or_init(|| {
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
            cmd.args(["build", "--workspace", "--bins", "--quiet"])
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
            eprintln!("launch: building the world and robot-agent binaries ({profile})");
            let status = cmd
                .status()
                .map_err(|e| format!("cannot run {}: {e}", cargo.display()))?;
            if status.success() {
                Ok(())
            } else {
                Err(format!(
                    "building the world and robot-agent binaries failed ({status}); see cargo's \
                     messages above"
                ))
            }
        })
        .clone()
}
