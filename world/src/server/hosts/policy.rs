//! What a host agrees to run. A run's spec comes over the network from a world, and the
//! bridge starts processes from it on its own machine, as its own user: so the host, not the
//! spec, decides which programs, scripts and folders those may be. By default a bridge starts
//! only its own robot-agent programs (those beside its own binary) with their built-in
//! controllers; another agent program, a Lua script or a working folder must be allowed on
//! the bridge's command line. The spec is checked against that, and against bounds on what
//! it may ask for (sizes, counts, paths), before anything starts.

use std::path::{Path, PathBuf};

use crate::run::{AgentKind, RunSpec};

/// Most arguments a spec may give an agent program (`--agent-arg`), and the longest.
pub const MAX_AGENT_ARGS: usize = 256;
/// Longest agent argument, Lua parameter, id prefix or path, in bytes.
pub const MAX_ARG_BYTES: usize = 4096;
/// Most Lua parameters (`robot.params`) a spec may give.
pub const MAX_LUA_PARAMS: usize = 1024;
/// Agents a bridge starts at most, unless its command line allows more (`--max-agents`).
pub const DEFAULT_MAX_AGENTS: usize = 512;

/// A host's own rules for the runs its bridge serves (see the module documentation).
#[derive(Clone, Debug, Default)]
pub struct HostPolicy {
    /// The bridge's own agent programs (robot-agent and its LuaJIT build), always allowed.
    pub own_agents: Vec<PathBuf>,
    /// More agent programs a spec may name (`--allow-agent-bin`), canonical.
    pub agent_bins: Vec<PathBuf>,
    /// Folders a Lua script and its working folder may be in (`--lua-root`), canonical.
    pub lua_roots: Vec<PathBuf>,
    /// Agents this host starts at most.
    pub max_agents: usize,
}

/// `path` as the file system has it (symbolic links and `..` resolved), or why not.
fn canonical(what: &str, path: &Path) -> Result<PathBuf, String> {
    let bytes = path.as_os_str().len();
    if bytes > MAX_ARG_BYTES {
        return Err(format!(
            "{what}: a path of {bytes} bytes, more than {MAX_ARG_BYTES}"
        ));
    }
    if !path.is_absolute() {
        return Err(format!(
            "{what} {}: not an absolute path (a spec's paths are the world's, resolved)",
            path.display()
        ));
    }
    path.canonicalize()
        .map_err(|e| format!("{what} {}: {e} on this host", path.display()))
}

/// Refuses a text of the spec that is too long or holds a NUL (no program argument can).
fn bounded(what: &str, text: &str) -> Result<(), String> {
    if text.len() > MAX_ARG_BYTES {
        return Err(format!(
            "{what}: {} bytes, more than {MAX_ARG_BYTES}",
            text.len()
        ));
    }
    if text.contains('\0') {
        return Err(format!("{what} holds a NUL byte"));
    }
    Ok(())
}

impl HostPolicy {
    /// The policy of a bridge whose own agent programs are `own_agents`, allowing nothing
    /// more.
    pub fn own_only(own_agents: Vec<PathBuf>) -> HostPolicy {
        HostPolicy {
            own_agents: own_agents
                .iter()
                .filter_map(|p| p.canonicalize().ok())
                .collect(),
            agent_bins: Vec::new(),
            lua_roots: Vec::new(),
            max_agents: DEFAULT_MAX_AGENTS,
        }
    }

    /// Whether this host runs `spec` for robots `robots`: `Ok`, or what the spec asks for that
    /// the host does not allow, with the flag that would allow it.
    pub fn admit(&self, spec: &RunSpec, robots: &[u32]) -> Result<(), String> {
        if robots.len() > self.max_agents {
            return Err(format!(
                "the run asks this host for {} agents, more than the {} it starts \
                 (launch host --max-agents N allows more)",
                robots.len(),
                self.max_agents
            ));
        }
        if let AgentKind::Program { path, args } = &spec.agents.kind {
            let real = canonical("the agent program", path)?;
            let allowed = self.own_agents.iter().chain(&self.agent_bins);
            if !allowed.into_iter().any(|a| *a == real) {
                return Err(format!(
                    "the run asks this host to start the agent program {}, which it does not \
                     allow (launch host --allow-agent-bin {} allows it)",
                    path.display(),
                    path.display()
                ));
            }
            if args.len() > MAX_AGENT_ARGS {
                return Err(format!(
                    "the run gives its agents {} arguments, more than {MAX_AGENT_ARGS}",
                    args.len()
                ));
            }
            for a in args {
                bounded("an agent argument", a)?;
            }
        }
        // Every script the robots run: an ARGoS file's groups may run different ones.
        for (_, lua) in spec.scenario.lua_controllers() {
            let script = canonical("the Lua script", Path::new(&lua.script))?;
            // A script's working folder defaults to its scenario's folder, which the world
            // resolved; without one, the script's own folder is where it reads.
            let work_dir = match &lua.work_dir {
                Some(d) => canonical("the Lua working folder", Path::new(d))?,
                None => script.parent().map(Path::to_path_buf).unwrap_or_default(),
            };
            for (what, path) in [("Lua script", &script), ("Lua working folder", &work_dir)] {
                if !self.lua_roots.iter().any(|root| path.starts_with(root)) {
                    return Err(format!(
                        "the run asks this host to run the {what} {}, which is in no folder it \
                         allows for Lua (launch host --lua-root DIR allows a folder and \
                         everything in it; allowed now: {})",
                        path.display(),
                        if self.lua_roots.is_empty() {
                            "none".to_string()
                        } else {
                            self.lua_roots
                                .iter()
                                .map(|r| r.display().to_string())
                                .collect::<Vec<_>>()
                                .join(", ")
                        }
                    ));
                }
            }
            if !script.is_file() {
                return Err(format!("the Lua script {}: not a file", script.display()));
            }
            bounded("the Lua id prefix", &lua.id_prefix)?;
            if lua.params.len() > MAX_LUA_PARAMS {
                return Err(format!(
                    "the run gives its Lua script {} parameters, more than {MAX_LUA_PARAMS}",
                    lua.params.len()
                ));
            }
            for (k, v) in lua.param_strings() {
                bounded("a Lua parameter's name", &k)?;
                bounded(&format!("Lua parameter {k}"), &v)?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::scenario::Scenario;

    fn folder(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("chainsim-policy-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(d.join("scripts")).unwrap();
        d.canonicalize().unwrap()
    }

    fn lua_spec(script: &Path, work_dir: Option<&Path>) -> RunSpec {
        let mut text = format!(
            "{}\n[lua]\nscript = {:?}\nid_prefix = \"fb\"\n",
            crate::sim::scenario::DEFAULT_SCENARIO_TOML,
            script.display().to_string()
        );
        if let Some(d) = work_dir {
            text += &format!("work_dir = {:?}\n", d.display().to_string());
        }
        let scenario = Scenario::from_toml_str(&text, "the test", &[]).unwrap();
        let mut spec = RunSpec::new(scenario, 1);
        spec.agents.kind = AgentKind::Builtin(protocol::agent::ControllerKind::Lua);
        spec
    }

    #[test]
    fn only_the_hosts_own_agents_run_unless_allowed() {
        let d = folder("bin");
        let own = d.join("robot-agent");
        let theirs = d.join("their-agent");
        std::fs::write(&own, "").unwrap();
        std::fs::write(&theirs, "").unwrap();
        let mut policy = HostPolicy::own_only(vec![own.clone()]);
        let robots = [1, 2];
        policy.admit(&RunSpec::default(), &robots).unwrap();
        let mut spec = RunSpec::default();
        spec.agents.kind = AgentKind::Program {
            path: own.clone(),
            args: vec!["--gain=2".into()],
        };
        policy.admit(&spec, &robots).unwrap();
        spec.agents.kind = AgentKind::Program {
            path: theirs.clone(),
            args: vec![],
        };
        let e = policy.admit(&spec, &robots).unwrap_err();
        assert!(
            e.contains("does not allow")
                && e.contains("--allow-agent-bin")
                && e.contains("their-agent"),
            "{e}"
        );
        // A path that leads to an allowed program through `..` is that program.
        policy.agent_bins.push(theirs.clone());
        spec.agents.kind = AgentKind::Program {
            path: d.join("scripts/../their-agent"),
            args: vec![],
        };
        policy.admit(&spec, &robots).unwrap();
        for (path, args, want) in [
            (PathBuf::from("their-agent"), vec![], "not an absolute path"),
            (d.join("missing"), vec![], "on this host"),
            (theirs.clone(), vec!["a\0b".to_string()], "NUL"),
            (
                theirs.clone(),
                vec!["x".repeat(MAX_ARG_BYTES + 1)],
                "more than",
            ),
            (
                theirs.clone(),
                vec![String::new(); MAX_AGENT_ARGS + 1],
                "arguments",
            ),
        ] {
            spec.agents.kind = AgentKind::Program { path, args };
            let e = policy.admit(&spec, &robots).unwrap_err();
            assert!(e.contains(want), "{want}: {e}");
        }
        policy.max_agents = 1;
        let e = policy.admit(&RunSpec::default(), &robots).unwrap_err();
        assert!(e.contains("--max-agents"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn lua_runs_only_inside_an_allowed_folder() {
        let d = folder("lua");
        let script = d.join("scripts/controller.lua");
        std::fs::write(&script, "function step() end").unwrap();
        let outside = std::env::temp_dir().canonicalize().unwrap();
        let mut policy = HostPolicy::own_only(vec![]);
        let e = policy
            .admit(&lua_spec(&script, Some(&d)), &[1])
            .unwrap_err();
        assert!(
            e.contains("--lua-root") && e.contains("allowed now: none"),
            "{e}"
        );
        policy.lua_roots.push(d.clone());
        policy.admit(&lua_spec(&script, Some(&d)), &[1]).unwrap();
        policy.admit(&lua_spec(&script, None), &[1]).unwrap();
        let e = policy
            .admit(&lua_spec(&script, Some(&outside)), &[1])
            .unwrap_err();
        assert!(
            e.contains("Lua working folder") && e.contains("no folder"),
            "{e}"
        );
        // A way out through a symbolic link is where the link leads.
        let link = d.join("scripts/out");
        std::os::unix::fs::symlink(&outside, &link).unwrap();
        let e = policy
            .admit(&lua_spec(&script, Some(&link)), &[1])
            .unwrap_err();
        assert!(e.contains("Lua working folder"), "{e}");
        let e = policy
            .admit(&lua_spec(&d.join("scripts/../../x.lua"), Some(&d)), &[1])
            .unwrap_err();
        assert!(e.contains("Lua script"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }
}
