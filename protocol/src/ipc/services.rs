//! iceoryx2 service names and the per-run iceoryx2 configuration. Every name lives under
//! `chainsim/<run id>/`, and every file iceoryx2 creates for a run carries the run id in its
//! name (the configuration's global prefix), so two runs on one machine never see each other
//! and a finished run can be checked for leftovers by name.
//!
//! The names also let a run's start find what crashed runs left ([`clean_dead_runs`]): every
//! iceoryx2 file of run `r` starts with `cs_r.`, its control block is `chainsim_r.control`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Where iceoryx2 keeps its shared-memory segments and where the control block lives.
pub const SHM_DIR: &str = "/dev/shm";
/// iceoryx2's root folder (its default, which [`run_config`] keeps): services, node monitors
/// and node details live below it.
pub const ICEORYX2_ROOT: &str = "/tmp/iceoryx2";

/// Starts the name of every iceoryx2 file of a run, before the run id.
const FILE_HEAD: &str = "cs_";
/// Starts and ends the name of a run's control block, around the run id.
const CONTROL_HEAD: &str = "chainsim_";
const CONTROL_TAIL: &str = ".control";

/// A run id is embedded in service and file names: keep it to characters every backend
/// accepts. It never contains '.', which is what makes the file prefix `cs_<run>.` unambiguous
/// (run `a` cannot claim the files of run `a_b`).
pub fn validate_run_id(run: &str) -> Result<(), String> {
    if run.is_empty() || run.len() > 48 {
        return Err(format!("run id {run:?} must be 1 to 48 characters long"));
    }
    if !run
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(format!(
            "run id {run:?} may contain only ASCII letters, digits, '-' and '_'"
        ));
    }
    Ok(())
}

pub fn service_name(run: &str, leaf: &str) -> String {
    format!("chainsim/{run}/{leaf}")
}

/// World to robot `id`: its sensor frame, one per tick. One service per robot, because a
/// shared service would copy every frame into every agent's queue (50 x 50 per tick).
pub fn frames(run: &str, id: u32) -> String {
    service_name(run, &format!("frames/{id}"))
}

/// Robot `id` to world: its command, one per tick. One service per robot, so that the world
/// knows who sent a command even when the command itself names another robot.
pub fn commands(run: &str, id: u32) -> String {
    service_name(run, &format!("commands/{id}"))
}

/// The prefix of every file iceoryx2 creates for this run.
pub fn file_prefix(run: &str) -> String {
    format!("{FILE_HEAD}{run}.")
}

/// The run's control block (see [`crate::ipc::control`]): in `/dev/shm`, named with the run id.
pub fn control_path(run: &str) -> PathBuf {
    Path::new(SHM_DIR).join(format!("{CONTROL_HEAD}{run}{CONTROL_TAIL}"))
}

/// The run an iceoryx2 file belongs to, from its name (`cs_<run>.<anything>`); `None` for a
/// file of no chainsim run.
pub fn run_of_file(name: &str) -> Option<&str> {
    let (run, _) = name.strip_prefix(FILE_HEAD)?.split_once('.')?;
    validate_run_id(run).ok().map(|()| run)
}

/// The run a control block belongs to, from its name (`chainsim_<run>.control`).
pub fn run_of_control(name: &str) -> Option<&str> {
    let run = name
        .strip_prefix(CONTROL_HEAD)?
        .strip_suffix(CONTROL_TAIL)?;
    validate_run_id(run).ok().map(|()| run)
}

/// What one run has on this machine, as found by [`list_runs`].
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct RunFiles {
    /// Files iceoryx2 made for the run, in the shared-memory folder and below its root.
    pub iceoryx2: Vec<PathBuf>,
    /// The run's control block (a file, or a link that may dangle).
    pub control: Vec<PathBuf>,
}

impl RunFiles {
    pub fn all(&self) -> impl Iterator<Item = &PathBuf> {
        self.iceoryx2.iter().chain(&self.control)
    }
}

/// Every run that has files in `shm` (flat, as iceoryx2 and the control block use it) or
/// below `iceoryx2_root`, by run id. Entries are never followed: a link counts as the link
/// itself, so a dangling one is found too. Folders that cannot be read count as empty.
pub fn list_runs(shm: &Path, iceoryx2_root: &Path) -> BTreeMap<String, RunFiles> {
    let mut runs: BTreeMap<String, RunFiles> = BTreeMap::new();
    for (path, _) in entries(shm) {
        let Some(name) = path.file_name().and_then(|s| s.to_str()) else {
            continue;
        };
        if let Some(run) = run_of_file(name) {
            runs.entry(run.to_string()).or_default().iceoryx2.push(path);
        } else if let Some(run) = run_of_control(name) {
            runs.entry(run.to_string()).or_default().control.push(path);
        }
    }
    let mut folders = vec![iceoryx2_root.to_path_buf()];
    while let Some(dir) = folders.pop() {
        for (path, is_dir) in entries(&dir) {
            if is_dir {
                folders.push(path);
            } else if let Some(run) = path
                .file_name()
                .and_then(|s| s.to_str())
                .and_then(run_of_file)
            {
                runs.entry(run.to_string()).or_default().iceoryx2.push(path);
            }
        }
    }
    runs
}

/// The entries of `dir` with whether each is a real folder (links are not followed).
fn entries(dir: &Path) -> Vec<(PathBuf, bool)> {
    let Ok(list) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    list.flatten()
        .map(|e| (e.path(), e.file_type().is_ok_and(|t| t.is_dir())))
        .collect()
}

#[cfg(feature = "ipc")]
pub use ipc::*;

#[cfg(feature = "ipc")]
mod ipc {
    use std::io;
    use std::path::{Path, PathBuf};
    use std::time::{Duration, SystemTime};

    use iceoryx2::node::{DeadNodeView, NodeCleanupFailure};
    use iceoryx2::prelude::*;

    use crate::ipc::control::ControlBlock;

    /// The iceoryx2 configuration of one run, built in code so that no process depends on a
    /// config file (and none warns about a missing one). Its prefix puts the run id into the
    /// name of every file in `/dev/shm` and `/tmp/iceoryx2`.
    pub fn run_config(run: &str) -> Result<Config, String> {
        super::validate_run_id(run)?;
        let mut cfg = Config::default();
        cfg.global.prefix = FileName::new(super::file_prefix(run).as_bytes())
            .map_err(|e| format!("run id {run:?} gives no valid file prefix: {e:?}"))?;
        Ok(cfg)
    }

    /// An agent's configuration: the run's, without the node-level scans for dead nodes. Fifty
    /// agents starting at once each scanned every node (quadratic), and a node still being
    /// created looked dead to them: iceoryx2 then fell back to its global configuration (wrong
    /// prefix, a warning per agent). The world cleans the run at its start and end, the
    /// launcher after the last process; opening a service still reclaims that service's dead
    /// ports, which a restarted agent needs.
    pub fn agent_config(run: &str) -> Result<Config, String> {
        let mut cfg = run_config(run)?;
        cfg.global.node.cleanup_dead_nodes_on_creation = false;
        cfg.global.node.cleanup_dead_nodes_on_destruction = false;
        Ok(cfg)
    }

    /// What [`clean_run`] found.
    #[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
    pub struct Cleanup {
        /// Nodes of the run whose process is gone; their resources were removed.
        pub dead_nodes: usize,
        /// Nodes of the run still alive.
        pub alive_nodes: usize,
    }

    /// The nodes of one run as iceoryx2 reports them: a node counts as alive unless iceoryx2
    /// itself calls it dead (one it cannot inspect, or in an undefined state, is left alone).
    struct Census {
        alive: usize,
        dead: Vec<DeadNodeView<ipc::Service>>,
    }

    fn census(run: &str, cfg: &Config) -> Result<Census, String> {
        let mut found = Census {
            alive: 0,
            dead: Vec::new(),
        };
        Node::<ipc::Service>::list(cfg, |state| {
            match state {
                NodeState::Dead(d) => found.dead.push(d),
                NodeState::Alive(_) | NodeState::Inaccessible(_) | NodeState::Undefined(_) => {
                    found.alive += 1
                }
            }
            CallbackProgression::Continue
        })
        .map_err(|e| format!("cannot list the nodes of run {run}: {e:?}"))?;
        Ok(found)
    }

    /// How long [`clean_run`] waits for another process that is cleaning the same dead node
    /// (a run's start cleaning every dead run while this run's launcher cleans its own): when
    /// it returns, what it found dead is gone. Cleaning one node takes milliseconds.
    pub const CLEANUP_WAIT: Duration = Duration::from_secs(2);

    /// Removes a dead node's resources. With a `wait`, another process cleaning the same node
    /// is waited for; without, it is left to finish, and the answer is `Ok(false)`.
    fn remove_dead(
        run: &str,
        node: DeadNodeView<ipc::Service>,
        wait: Option<Duration>,
    ) -> Result<bool, String> {
        let done = match wait {
            Some(t) => node.blocking_remove_stale_resources(t),
            None => node.try_remove_stale_resources(),
        };
        match done {
            Ok(()) | Err(NodeCleanupFailure::ResourcesAlreadyCleanedUp) => Ok(true),
            Err(NodeCleanupFailure::AnotherInstanceIsCleaningUpTheNode) if wait.is_none() => {
                Ok(false)
            }
            Err(e) => Err(format!("cannot clean a dead node of run {run}: {e:?}")),
        }
    }

    /// Removes the run's global management segment, the one file iceoryx2 keeps after the
    /// last node of a domain is gone.
    fn remove_mgmt_segment(run: &str, cfg: &Config) -> Result<(), String> {
        // SAFETY: the caller found no node of this run's domain (its prefix) alive. The
        // segment only holds the counter that makes node ids unique together with the pid and
        // the creation time, so even a process creating a node of this run right now loses
        // nothing: the next node creates a fresh segment.
        unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(cfg) }
            .map(|_| ())
            .map_err(|e| format!("cannot remove the management segment of run {run}: {e:?}"))
    }

    /// Removes, through iceoryx2, every resource of run `run` that belongs to a dead process;
    /// when no node of the run is alive any more it also removes the run's global management
    /// segment. Never deletes folders by hand: other runs may live there.
    pub fn clean_run(run: &str) -> Result<Cleanup, String> {
        let cfg = run_config(run)?;
        let found = census(run, &cfg)?;
        let cleanup = Cleanup {
            dead_nodes: found.dead.len(),
            alive_nodes: found.alive,
        };
        for d in found.dead {
            remove_dead(run, d, Some(CLEANUP_WAIT))?;
        }
        if cleanup.alive_nodes == 0 {
            remove_mgmt_segment(run, &cfg)?;
        }
        Ok(cleanup)
    }

    /// How long a run with files but no node at all is left alone. A process creating a run's
    /// first node makes the management segment a moment before the node's monitor, and in
    /// between the run looks exactly like that; a crashed cleanup leaves the same picture for
    /// good. The moment is far below a millisecond; this is far above it.
    pub const NODELESS_GRACE: Duration = Duration::from_secs(60);

    /// What [`clean_dead_runs`] removed.
    #[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
    pub struct DeadRuns {
        /// Runs found dead that had files removed.
        pub runs: usize,
        /// Files removed (iceoryx2's and control blocks).
        pub files: usize,
    }

    /// Removes what crashed runs left on this machine (every chainsim run, whatever its id),
    /// so that runs killed outright (a killed process group: nobody left to clean) do not pile
    /// up files in `/dev/shm` and `/tmp/iceoryx2`. A run is touched only when it is dead:
    /// - iceoryx2 reports every one of its nodes dead (a live or uncertain node keeps the
    ///   whole run, control block included);
    /// - its control block is removed only through [`ControlBlock::remove_stale`], which
    ///   refuses while a live world holds it, and such a refusal keeps the whole run;
    /// - a run with no node at all (a world between its management segment and its first
    ///   node) is left alone while any of its files is younger than [`NODELESS_GRACE`].
    ///
    /// Never fails: what cannot be removed is logged and left for a later start. Cheap when
    /// nothing is left: two folder listings and one node listing per other live run.
    pub fn clean_dead_runs() -> DeadRuns {
        clean_dead_runs_among(|_| true)
    }

    /// [`clean_dead_runs`] for the runs whose id `among` accepts; a test cleans only its own.
    fn clean_dead_runs_among(among: impl Fn(&str) -> bool) -> DeadRuns {
        let mut done = DeadRuns::default();
        for (run, files) in
            super::list_runs(Path::new(super::SHM_DIR), Path::new(super::ICEORYX2_ROOT))
        {
            if !among(&run) {
                continue;
            }
            let removed = clean_if_dead(&run, &files);
            if removed > 0 {
                done.runs += 1;
                done.files += removed;
            }
        }
        if done.files > 0 {
            tracing::info!(
                runs = done.runs,
                files = done.files,
                "removed what crashed runs left"
            );
        }
        done
    }

    /// Cleans run `run` if it is dead (see [`clean_dead_runs`]); returns how many of `files`
    /// are gone afterwards.
    fn clean_if_dead(run: &str, files: &super::RunFiles) -> usize {
        let cfg = match run_config(run) {
            Ok(c) => c,
            Err(e) => {
                tracing::debug!(run, "leftovers: {e}");
                return 0;
            }
        };
        let found = match census(run, &cfg) {
            Ok(f) => f,
            Err(e) => {
                // Nothing is known about the run: it may well be alive.
                tracing::debug!(run, "leftovers left alone: {e}");
                return 0;
            }
        };
        if found.alive > 0 {
            return 0;
        }
        let mut stale_world = false;
        for block in &files.control {
            match ControlBlock::remove_stale(block) {
                Ok(removed) => stale_world |= removed,
                Err(e) if e.kind() == io::ErrorKind::NotFound => {}
                Err(e) => {
                    // A live world (or one this user may not touch): the run is not dead.
                    tracing::debug!(run, "leftovers left alone: {}: {e}", block.display());
                    return 0;
                }
            }
        }
        if found.dead.is_empty() && !stale_world && any_younger(&files.iceoryx2, NODELESS_GRACE) {
            return 0;
        }
        let gone = || {
            files
                .all()
                .filter(|p| p.symlink_metadata().is_err())
                .count()
        };
        let mut shared = false;
        for d in found.dead {
            match remove_dead(run, d, None) {
                Ok(by_us) => shared |= !by_us,
                Err(e) => tracing::warn!(run, "leftovers: {e}"),
            }
        }
        if shared {
            // Another process (a run starting at the same time) is cleaning this run: the rest
            // is its job, or the next start's.
            return gone();
        }
        // Again, now that the dead are gone: a process may have started a node of this run
        // id meanwhile, and then the run's segment is its.
        match census(run, &cfg) {
            Ok(now) if now.alive == 0 && now.dead.is_empty() => {
                if let Err(e) = remove_mgmt_segment(run, &cfg) {
                    tracing::warn!(run, "leftovers: {e}");
                }
            }
            // Still dead nodes (their failure is logged above) or a new live one.
            Ok(_) => return gone(),
            Err(e) => tracing::warn!(run, "leftovers: {e}"),
        }
        let left: Vec<&PathBuf> = files
            .all()
            .filter(|p| p.symlink_metadata().is_ok())
            .collect();
        if let Some(first) = left.first() {
            tracing::warn!(
                run,
                left = left.len(),
                first = %first.display(),
                "files of a dead run could not be removed"
            );
        }
        files.all().count() - left.len()
    }

    /// Whether any of `files` was modified less than `grace` ago (a file that vanished or
    /// whose time cannot be read counts as young: nothing is decided on it).
    fn any_younger(files: &[PathBuf], grace: Duration) -> bool {
        let now = SystemTime::now();
        files.iter().any(|p| {
            p.symlink_metadata()
                .and_then(|m| m.modified())
                .map_or(true, |t| {
                    now.duration_since(t).map_or(true, |age| age < grace)
                })
        })
    }

    /// Removes every file of run `run` by its name (`cs_<run>.` in the shared-memory folder
    /// and below iceoryx2's root, and the control block unless a live world holds it), without
    /// asking iceoryx2: the way out when iceoryx2's own cleanup fails or crashes on files an
    /// agent damaged (it trusts every byte of them). Only once no process has any of the
    /// files open or mapped ([`held_by_any_process`]), so a live run is never touched; then
    /// nobody can be using them. Returns how many files went.
    pub fn remove_run_files(run: &str) -> Result<usize, String> {
        super::validate_run_id(run)?;
        let runs = super::list_runs(Path::new(super::SHM_DIR), Path::new(super::ICEORYX2_ROOT));
        let Some(files) = runs.get(run) else {
            return Ok(0);
        };
        remove_files_of(run, files)
    }

    fn remove_files_of(run: &str, files: &super::RunFiles) -> Result<usize, String> {
        if let Some(pid) = held_by_any_process(&files.iceoryx2) {
            return Err(format!(
                "the files of run {run} are still in use (process {pid} holds one)"
            ));
        }
        let mut removed = 0;
        for block in &files.control {
            match ControlBlock::remove_stale(block) {
                Ok(true) => removed += 1,
                Ok(false) => {}
                Err(e) if e.kind() == io::ErrorKind::NotFound => {}
                Err(e) => {
                    return Err(format!(
                        "run {run} has a live world ({}: {e})",
                        block.display()
                    ));
                }
            }
        }
        for f in &files.iceoryx2 {
            match std::fs::remove_file(f) {
                Ok(()) => removed += 1,
                Err(e) if e.kind() == io::ErrorKind::NotFound => {}
                Err(e) => return Err(format!("cannot remove {}: {e}", f.display())),
            }
        }
        // The node folders iceoryx2 made below its root, once empty (another run's files
        // keep theirs).
        let nodes = Path::new(super::ICEORYX2_ROOT).join("nodes");
        for f in &files.iceoryx2 {
            if let Some(dir) = f.parent().filter(|d| d.parent() == Some(nodes.as_path())) {
                let _ = std::fs::remove_dir(dir);
            }
        }
        Ok(removed)
    }

    /// [`remove_run_files`] for every run whose files are all older than
    /// [`NODELESS_GRACE`] and that no process holds: what a crashed cleanup of dead runs leaves
    /// behind. Never fails; returns how many files went.
    pub fn remove_abandoned_runs() -> usize {
        let mut removed = 0;
        for (run, files) in
            super::list_runs(Path::new(super::SHM_DIR), Path::new(super::ICEORYX2_ROOT))
        {
            if any_younger(&files.iceoryx2, NODELESS_GRACE) {
                continue;
            }
            match remove_files_of(&run, &files) {
                Ok(n) => removed += n,
                Err(e) => tracing::debug!(run, "left alone: {e}"),
            }
        }
        removed
    }

    /// A process (other than none) that has one of `files` open or mapped, if any: the test
    /// of whether a run's files are in use that trusts nothing in them. Processes this user
    /// cannot look at are not seen, nor can they use this user's files.
    pub fn held_by_any_process(files: &[PathBuf]) -> Option<u32> {
        use std::collections::HashSet;
        use std::os::unix::ffi::OsStrExt;
        if files.is_empty() {
            return None;
        }
        let wanted: HashSet<&[u8]> = files.iter().map(|f| f.as_os_str().as_bytes()).collect();
        let procs = std::fs::read_dir("/proc").ok()?;
        for e in procs.flatten() {
            let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) else {
                continue;
            };
            let dir = e.path();
            if let Ok(fds) = std::fs::read_dir(dir.join("fd")) {
                for fd in fds.flatten() {
                    if let Ok(target) = std::fs::read_link(fd.path())
                        && wanted.contains(target.as_os_str().as_bytes())
                    {
                        return Some(pid);
                    }
                }
            }
            if let Ok(maps) = std::fs::read(dir.join("maps")) {
                // The path is the last field; a removed file's has " (deleted)" after it.
                for line in maps.split(|&b| b == b'\n') {
                    if let Some(at) = line.iter().position(|&b| b == b'/') {
                        let path = &line[at..];
                        let path = path.strip_suffix(b" (deleted)").unwrap_or(path);
                        if wanted.contains(path) {
                            return Some(pid);
                        }
                    }
                }
            }
        }
        None
    }

    #[cfg(test)]
    mod tests {
        use super::*;
        use crate::ControllerParams;

        fn run(name: &str) -> String {
            format!("unitleft{name}{}", std::process::id())
        }

        #[test]
        fn a_fresh_file_is_young_and_a_vanished_one_too() {
            let p = std::env::temp_dir().join(format!("chainsim-young-{}", std::process::id()));
            std::fs::write(&p, b"").unwrap();
            assert!(any_younger(std::slice::from_ref(&p), NODELESS_GRACE));
            assert!(!any_younger(std::slice::from_ref(&p), Duration::ZERO));
            std::fs::remove_file(&p).unwrap();
            assert!(any_younger(&[p], Duration::ZERO));
            assert!(!any_younger(&[], NODELESS_GRACE));
        }

        /// Only this test's own runs are cleaned: other tests of this binary have control
        /// blocks of their own at the same moment, with no node to protect them.
        #[test]
        fn only_dead_worlds_lose_their_control_block() {
            let params = ControllerParams::default();
            let (dead, live, noded) = (run("dead"), run("live"), run("noded"));
            std::fs::write(super::super::control_path(&dead), b"a crashed world's").unwrap();
            let world =
                ControlBlock::create(&super::super::control_path(&live), &live, 2, 1, &params)
                    .unwrap();
            // A run with a live node keeps even a block nobody holds.
            let node = NodeBuilder::new()
                .config(&run_config(&noded).unwrap())
                .signal_handling_mode(SignalHandlingMode::Disabled)
                .create::<ipc::Service>()
                .unwrap();
            std::fs::write(super::super::control_path(&noded), b"not yet").unwrap();

            let ours = [dead.clone(), live.clone(), noded.clone()];
            let done = clean_dead_runs_among(|r| ours.iter().any(|o| o == r));
            assert_eq!((done.runs, done.files), (1, 1), "{done:?}");
            assert!(super::super::leftover_files(&dead).is_empty());
            assert_eq!(
                super::super::leftover_files(&live),
                [super::super::control_path(&live)]
            );
            assert!(super::super::control_path(&noded).exists());

            drop(world);
            drop(node);
            std::fs::remove_file(super::super::control_path(&noded)).unwrap();
            clean_run(&noded).unwrap();
            assert!(super::super::leftover_files(&live).is_empty());
            assert!(super::super::leftover_files(&noded).is_empty());
        }
    }
}

// ---- what a finished run must not leave ------------------------------------------------
// Shared by `launch soak` and the end-to-end tests, which both check every run they make.

/// Files in `/dev/shm` and `/tmp/iceoryx2` whose names contain `run`: a finished run must
/// leave none.
pub fn leftover_files(run: &str) -> Vec<PathBuf> {
    let mut found = Vec::new();
    for root in [SHM_DIR, ICEORYX2_ROOT] {
        collect_named(Path::new(root), run, &mut found);
    }
    found
}

fn collect_named(dir: &Path, run: &str, found: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.file_name()
            .and_then(|s| s.to_str())
            .is_some_and(|s| s.contains(run))
        {
            found.push(p.clone());
        }
        if p.is_dir() {
            collect_named(&p, run, found);
        }
    }
}

/// Processes whose command line mentions `run`: a finished run must leave none.
pub fn leftover_processes(run: &str) -> Vec<String> {
    let mut found = Vec::new();
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return found;
    };
    let me = std::process::id().to_string();
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(pid) = name
            .to_str()
            .filter(|s| s.chars().all(|c| c.is_ascii_digit()))
        else {
            continue;
        };
        if pid == me {
            continue;
        }
        if let Ok(cmdline) = std::fs::read(e.path().join("cmdline")) {
            let cmdline = String::from_utf8_lossy(&cmdline).replace('\0', " ");
            if cmdline.contains(run) {
                found.push(format!("{pid}: {cmdline}"));
            }
        }
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefixes_of_different_runs_never_contain_each_other() {
        assert!(!file_prefix("a_b").starts_with(&file_prefix("a")));
        assert!(validate_run_id("a.b").is_err());
    }

    #[test]
    fn file_names_give_back_their_run() {
        for run in ["a", "a_b", "t-7x0z", &"r".repeat(48)] {
            let file = format!("{}0354a2_1109.data", file_prefix(run));
            assert_eq!(run_of_file(&file), Some(run));
            let control = control_path(run);
            assert_eq!(control.parent(), Some(Path::new(SHM_DIR)));
            let name = control.file_name().unwrap().to_str().unwrap();
            assert_eq!(run_of_control(name), Some(run));
            assert_eq!(run_of_file(name), None);
            assert_eq!(run_of_control(&file), None);
        }
    }

    #[test]
    fn names_of_no_run_are_ignored() {
        for name in [
            "cs_",
            "cs_.x",
            "cs_run",
            "cs_r!n.data",
            "iox2_abc.data",
            "xcs_run.data",
            &format!("cs_{}.data", "r".repeat(49)),
        ] {
            assert_eq!(run_of_file(name), None, "{name}");
        }
        for name in [
            "chainsim_.control",
            "chainsim_run.control-new",
            "chainsim_run.controlx",
            "chainsim_a.b.control",
            "chainsim_run",
            "xchainsim_run.control",
        ] {
            assert_eq!(run_of_control(name), None, "{name}");
        }
    }

    /// A scratch folder of its own, removed on drop.
    struct Scratch(PathBuf);

    impl Scratch {
        fn new(name: &str) -> Scratch {
            let dir = std::env::temp_dir()
                .join(format!("chainsim-services-{name}-{}", std::process::id()));
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).unwrap();
            Scratch(dir)
        }

        fn file(&self, rel: &str) -> PathBuf {
            let p = self.0.join(rel);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(&p, b"").unwrap();
            p
        }
    }

    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    #[test]
    fn listing_groups_every_file_by_run() {
        let s = Scratch::new("listing");
        let shm = s.0.join("shm");
        let root = s.0.join("iceoryx2");
        let a_data = s.file("shm/cs_a.0354_11.data");
        let a_mgmt = s.file("shm/cs_a.9204_node.0_10_0.global_mgmt");
        let ab_data = s.file("shm/cs_a_b.0354_12.data");
        let a_service = s.file("iceoryx2/services/cs_a.e34f.service");
        let a_monitor = s.file("iceoryx2/nodes/cs_a.7922.node_monitor");
        let a_details = s.file("iceoryx2/nodes/7922/cs_a.node.details");
        let b_control = shm.join("chainsim_b.control");
        // A control block that is a link to a memfd of a world that is gone: found all the same.
        std::os::unix::fs::symlink("/proc/0/fd/3", &b_control).unwrap();
        let a_control = s.file("shm/chainsim_a.control");
        s.file("shm/iox2_other.data");
        s.file("shm/chainsim_a.control-new");
        s.file("iceoryx2/services/unrelated.service");
        // A control block's name below the iceoryx2 root is no control block.
        s.file("iceoryx2/chainsim_c.control");

        let mut runs = list_runs(&shm, &root);
        for files in runs.values_mut() {
            files.iceoryx2.sort();
        }
        let mut a_files = vec![a_data, a_mgmt, a_service, a_monitor, a_details];
        a_files.sort();
        assert_eq!(
            runs.keys().map(String::as_str).collect::<Vec<_>>(),
            ["a", "a_b", "b"]
        );
        assert_eq!(
            runs["a"],
            RunFiles {
                iceoryx2: a_files,
                control: vec![a_control],
            }
        );
        assert_eq!(
            runs["a_b"],
            RunFiles {
                iceoryx2: vec![ab_data],
                control: vec![],
            }
        );
        assert_eq!(
            runs["b"],
            RunFiles {
                iceoryx2: vec![],
                control: vec![b_control],
            }
        );
        assert_eq!(runs["a"].all().count(), 6);
    }

    #[test]
    fn missing_folders_list_nothing() {
        let s = Scratch::new("missing");
        assert!(list_runs(&s.0.join("no-shm"), &s.0.join("no-root")).is_empty());
    }

    #[cfg(feature = "ipc")]
    #[test]
    fn the_run_configuration_keeps_the_listed_root() {
        let cfg = run_config("a").unwrap();
        assert_eq!(
            cfg.global.root_path().to_string().trim_end_matches('/'),
            ICEORYX2_ROOT
        );
    }
}
