//! What a run's Lua controllers are given besides their readings and the controller
//! parameters ([`LuaSettings`]): each program's script, the folder its relative paths resolve
//! against, `robot.id`'s prefix and `robot.params` ([`LuaProgram`]), which program each robot
//! runs and the number its `robot.id` ends in ([`LuaRobots`]), the tick rate their clock
//! reads, and whether their state is captured for restarts.
//!
//! Robots of one run may run different programs (an ARGoS file's `<lua_controller>` groups),
//! so the record names each program once and gives the robots as runs of consecutive robots
//! on one program: the study's 50 robots on one script are one program and one run, and the
//! record grows with the number of groups, not of robots.
//!
//! The world writes one record in the run's control block (`ipc::control`) and a Lua agent
//! reads it there when it joins, beside the controller parameters, and picks its robot's
//! entry ([`LuaSettings::of`]), so that an agent never reads a scenario and its command line
//! only says which run and robot it is. The record holds paths and lists, so it has no fixed
//! layout: it is the type's serde form in postcard, and whoever reads it
//! ([`LuaSettings::decode`]) holds it to the same bounds ([`LuaSettings::check`]) as the
//! world that wrote it. The in-process runner makes the same record from the run's spec, and
//! a host's bridge from the spec it received.
//!
//! Which Lua engine runs the scripts is not in it: that is which agent program the launcher
//! starts (`agent::LuaEngine::agent_program`).

use serde::{Deserialize, Serialize};

use crate::ipc::MAX_ROBOTS;

/// The longest path, id prefix, parameter name or parameter value, in bytes: Linux's
/// `PATH_MAX`.
pub const MAX_TEXT_BYTES: usize = 4096;
/// Most parameters (`robot.params`) the programs of a run are given, all programs together.
pub const MAX_PARAMS: usize = 1024;
/// Most programs one run's robots run (an ARGoS file's `<lua_controller>`s).
pub const MAX_PROGRAMS: usize = 64;
/// Bytes a postcard length prefix of at most [`MAX_TEXT_BYTES`] (or [`MAX_PARAMS`]) takes.
const LEN_PREFIX_BYTES: usize = 2;
/// Bytes of a program with every text at its bound, its parameters apart.
const PROGRAM_BYTES: usize = 3 * (LEN_PREFIX_BYTES + MAX_TEXT_BYTES) + 1 + LEN_PREFIX_BYTES;
/// Bytes of a parameter at its bound, name and value.
const PARAM_BYTES: usize = 2 * (LEN_PREFIX_BYTES + MAX_TEXT_BYTES);
/// Bytes of a run of robots at its bounds: a count up to [`MAX_ROBOTS`] (3 varint bytes), a
/// program index below [`MAX_PROGRAMS`] (1) and any `u32` number (5).
const RUN_BYTES: usize = 3 + 1 + 5;
/// The longest encoded record: every program and parameter at its bound, and one run per
/// robot of the largest block. A reader refuses a claimed length beyond it before it reads
/// anything.
pub const MAX_ENCODED_BYTES: usize = 1
    + MAX_PROGRAMS * PROGRAM_BYTES
    + MAX_PARAMS * PARAM_BYTES
    + 3
    + MAX_ROBOTS as usize * RUN_BYTES
    + size_of::<f64>()
    + 1;

/// One Lua controller program: what robots that run it share.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LuaProgram {
    /// The controller script.
    pub script: String,
    /// The folder `dofile` and `require` resolve relative paths against; `None`: the
    /// script's folder.
    pub work_dir: Option<String>,
    /// `robot.id` is this prefix followed by the robot's number.
    pub id_prefix: String,
    /// `robot.params`, every value its text, by name in ascending order (each name once).
    pub params: Vec<(String, String)>,
}

/// `count` consecutive robots that run program `program`, their `robot.id` numbers counting
/// up from `first_number`. The runs of a record follow each other from robot 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct LuaRobots {
    pub count: u32,
    /// Index into [`LuaSettings::programs`].
    pub program: u32,
    pub first_number: u32,
}

/// A run's Lua controller settings: its programs, which robot runs which, and what every
/// program shares (the robot's own number and the run seed come with the controller
/// parameters).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LuaSettings {
    /// Each program once.
    pub programs: Vec<LuaProgram>,
    /// The robots, from robot 1 on, as runs of one program.
    pub robots: Vec<LuaRobots>,
    /// Ticks per simulated second, for the scripts' `os.clock` and `os.time`.
    pub tick_rate: f64,
    /// Capture each script's state after every step, for a run that restarts agents (the
    /// world resumes a new agent from it); without it no snapshot is taken.
    pub snapshots: bool,
}

/// Refuses a text that is empty (when it must not be), too long or holds a NUL byte (no path
/// can, and ARGoS's XML attributes cannot).
fn text(what: &str, value: &str, may_be_empty: bool) -> Result<(), String> {
    if value.is_empty() && !may_be_empty {
        return Err(format!("{what} is empty"));
    }
    if value.len() > MAX_TEXT_BYTES {
        return Err(format!(
            "{what}: {} bytes, more than {MAX_TEXT_BYTES}",
            value.len()
        ));
    }
    if value.contains('\0') {
        return Err(format!("{what} holds a NUL byte"));
    }
    Ok(())
}

impl LuaProgram {
    /// Whether every field is within its bounds; `at` names the program in errors.
    fn check(&self, at: &str) -> Result<(), String> {
        text(&format!("{at}.script"), &self.script, false)?;
        if let Some(dir) = &self.work_dir {
            text(&format!("{at}.work_dir"), dir, false)?;
        }
        text(&format!("{at}.id_prefix"), &self.id_prefix, false)?;
        for (i, (name, value)) in self.params.iter().enumerate() {
            text(&format!("a name of {at}.params"), name, false)?;
            text(&format!("{at}.params.{name}"), value, true)?;
            if i > 0 && self.params[i - 1].0.as_str() >= name.as_str() {
                return Err(format!(
                    "{at}.params: {name:?} follows {:?}: names must be ascending, each once",
                    self.params[i - 1].0
                ));
            }
        }
        Ok(())
    }
}

impl LuaSettings {
    /// The settings of robots 1, 2, ... running `robots`' programs, each robot's with the
    /// number its `robot.id` ends in: equal programs are named once, and consecutive robots
    /// on one program with consecutive numbers make one run.
    pub fn of_robots(
        robots: impl IntoIterator<Item = (LuaProgram, u32)>,
        tick_rate: f64,
        snapshots: bool,
    ) -> LuaSettings {
        let mut s = LuaSettings {
            programs: Vec::new(),
            robots: Vec::new(),
            tick_rate,
            snapshots,
        };
        for (program, number) in robots {
            let index = match s.programs.iter().position(|p| *p == program) {
                Some(i) => i,
                None => {
                    s.programs.push(program);
                    s.programs.len() - 1
                }
            } as u32;
            match s.robots.last_mut() {
                Some(run)
                    if run.program == index
                        && run.first_number.checked_add(run.count) == Some(number) =>
                {
                    run.count += 1
                }
                _ => s.robots.push(LuaRobots {
                    count: 1,
                    program: index,
                    first_number: number,
                }),
            }
        }
        s
    }

    /// How many robots the runs give, from robot 1 on.
    pub fn robot_count(&self) -> u64 {
        self.robots.iter().map(|r| u64::from(r.count)).sum()
    }

    /// Robot `robot`'s program and the number its `robot.id` ends in; a robot the runs do not
    /// give is refused, naming the robots they do.
    pub fn of(&self, robot: u32) -> Result<(&LuaProgram, u32), String> {
        let mut first = 1u64;
        for run in &self.robots {
            let at = u64::from(robot);
            if at >= first && at < first + u64::from(run.count) {
                let program = self.programs.get(run.program as usize).ok_or_else(|| {
                    format!("the Lua settings give robot {robot} a program they do not hold")
                })?;
                return Ok((program, run.first_number + (robot - first as u32)));
            }
            first += u64::from(run.count);
        }
        Err(format!(
            "the run's Lua settings give no program to robot {robot} (they give robots 1 to {})",
            self.robot_count()
        ))
    }

    /// Whether every field is within its bounds: one to [`MAX_PROGRAMS`] programs, each run
    /// by some robot, with each text at most [`MAX_TEXT_BYTES`] without NUL, the script, a
    /// working folder that is given and the id prefix not empty, at most [`MAX_PARAMS`]
    /// parameters in all with names not empty, ascending and each once; runs of at least one
    /// robot on a program of the record, at most [`MAX_ROBOTS`] robots in all, whose numbers
    /// stay within `u32`; and a tick rate that is a positive number. The error names the
    /// field.
    pub fn check(&self) -> Result<(), String> {
        if self.programs.is_empty() {
            return Err("lua.programs: none".into());
        }
        if self.programs.len() > MAX_PROGRAMS {
            return Err(format!(
                "lua.programs: {} programs, more than {MAX_PROGRAMS}",
                self.programs.len()
            ));
        }
        let params: usize = self.programs.iter().map(|p| p.params.len()).sum();
        if params > MAX_PARAMS {
            return Err(format!(
                "lua.programs: {params} parameters, more than {MAX_PARAMS}"
            ));
        }
        for (i, program) in self.programs.iter().enumerate() {
            program.check(&format!("lua.programs[{i}]"))?;
        }
        if self.robots.is_empty() {
            return Err("lua.robots: none".into());
        }
        if self.robots.len() > MAX_ROBOTS as usize {
            return Err(format!(
                "lua.robots: {} runs, more than the {MAX_ROBOTS} robots a run may have",
                self.robots.len()
            ));
        }
        let mut used = vec![false; self.programs.len()];
        for (i, run) in self.robots.iter().enumerate() {
            if run.count == 0 {
                return Err(format!("lua.robots[{i}]: no robot"));
            }
            let Some(u) = used.get_mut(run.program as usize) else {
                return Err(format!(
                    "lua.robots[{i}]: program {}, and there are {}",
                    run.program,
                    self.programs.len()
                ));
            };
            *u = true;
            if run.first_number.checked_add(run.count - 1).is_none() {
                return Err(format!(
                    "lua.robots[{i}]: numbers from {} for {} robots pass {}",
                    run.first_number,
                    run.count,
                    u32::MAX
                ));
            }
        }
        if self.robot_count() > u64::from(MAX_ROBOTS) {
            return Err(format!(
                "lua.robots: {} robots, more than {MAX_ROBOTS}",
                self.robot_count()
            ));
        }
        if let Some(unused) = used.iter().position(|u| !u) {
            return Err(format!("lua.programs[{unused}]: no robot runs it"));
        }
        if !(self.tick_rate.is_finite() && self.tick_rate > 0.0) {
            return Err(format!(
                "tick_rate {}: must be a positive number",
                self.tick_rate
            ));
        }
        Ok(())
    }

    /// Each program's first robot, in the programs' order: where a check loads each program
    /// once, as a robot that runs it.
    pub fn first_robots(&self) -> Vec<u32> {
        let mut firsts = vec![None; self.programs.len()];
        let mut robot = 1u32;
        for run in &self.robots {
            if let Some(f @ None) = firsts.get_mut(run.program as usize) {
                *f = Some(robot);
            }
            robot = robot.saturating_add(run.count);
        }
        firsts.into_iter().flatten().collect()
    }

    /// Whether the runs give no more robots than a run of `robots` has: a control block holds
    /// settings only for its own robots.
    pub fn check_robots(&self, robots: u32) -> Result<(), String> {
        if self.robot_count() > u64::from(robots) {
            return Err(format!(
                "lua.robots: {} robots, and the run has {robots}",
                self.robot_count()
            ));
        }
        Ok(())
    }

    /// The record's bytes, once [`Self::check`] passes.
    pub fn encode(&self) -> Result<Vec<u8>, String> {
        self.check()?;
        let bytes = postcard::to_allocvec(self).map_err(|e| format!("cannot encode: {e}"))?;
        debug_assert!(bytes.len() <= MAX_ENCODED_BYTES);
        Ok(bytes)
    }

    /// The record in `bytes`, read as untrusted input: exactly one record, no byte left over,
    /// within every bound of [`Self::check`].
    pub fn decode(bytes: &[u8]) -> Result<LuaSettings, String> {
        if bytes.len() > MAX_ENCODED_BYTES {
            return Err(format!(
                "{} bytes, more than the {MAX_ENCODED_BYTES} of the longest record",
                bytes.len()
            ));
        }
        let (settings, rest) = postcard::take_from_bytes::<LuaSettings>(bytes)
            .map_err(|e| format!("not a record of Lua settings ({e})"))?;
        if !rest.is_empty() {
            return Err(format!(
                "{} bytes left over after the record of Lua settings",
                rest.len()
            ));
        }
        settings.check()?;
        Ok(settings)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn program(script: &str) -> LuaProgram {
        LuaProgram {
            script: script.into(),
            work_dir: Some("/scripts".into()),
            id_prefix: "fb".into(),
            params: vec![("gain".into(), "2".into()), ("mode".into(), "wide".into())],
        }
    }

    /// Robots 1-3 on one program numbered 0.., robots 4-5 on another numbered 10...
    fn settings() -> LuaSettings {
        LuaSettings {
            programs: vec![program("/scripts/a.lua"), program("/scripts/b.lua")],
            robots: vec![
                LuaRobots {
                    count: 3,
                    program: 0,
                    first_number: 0,
                },
                LuaRobots {
                    count: 2,
                    program: 1,
                    first_number: 10,
                },
            ],
            tick_rate: 10.0,
            snapshots: true,
        }
    }

    #[test]
    fn a_record_reads_back_as_written() {
        let s = settings();
        assert_eq!(LuaSettings::decode(&s.encode().unwrap()).unwrap(), s);
        let bare = LuaSettings {
            programs: vec![LuaProgram {
                work_dir: None,
                params: Vec::new(),
                ..program("/a.lua")
            }],
            robots: vec![LuaRobots {
                count: 50,
                program: 0,
                first_number: 1,
            }],
            tick_rate: 0.1 + 0.2,
            snapshots: false,
        };
        let back = LuaSettings::decode(&bare.encode().unwrap()).unwrap();
        assert_eq!(back.tick_rate.to_bits(), bare.tick_rate.to_bits());
        assert_eq!(back, bare);
    }

    /// Each robot finds its program and number; a robot past the runs is refused by number.
    #[test]
    fn a_robot_picks_its_own_entry() {
        let s = settings();
        let a = &s.programs[0];
        let b = &s.programs[1];
        assert_eq!(s.of(1).unwrap(), (a, 0));
        assert_eq!(s.of(3).unwrap(), (a, 2));
        assert_eq!(s.of(4).unwrap(), (b, 10));
        assert_eq!(s.of(5).unwrap(), (b, 11));
        for robot in [0, 6, u32::MAX] {
            let e = s.of(robot).unwrap_err();
            assert!(
                e.contains(&format!("no program to robot {robot}")) && e.contains("1 to 5"),
                "{e}"
            );
        }
    }

    /// The study's swarm is one program and one run, however many robots; groups make runs.
    #[test]
    fn robots_make_runs_and_programs_are_named_once() {
        let one = LuaSettings::of_robots((1..=50).map(|n| (program("/a.lua"), n)), 10.0, false);
        assert_eq!(one.programs.len(), 1);
        assert_eq!(
            one.robots,
            vec![LuaRobots {
                count: 50,
                program: 0,
                first_number: 1,
            }]
        );
        let robots = [("/a.lua", 0), ("/a.lua", 1), ("/b.lua", 10), ("/a.lua", 2)];
        let s = LuaSettings::of_robots(robots.iter().map(|&(p, n)| (program(p), n)), 10.0, false);
        assert_eq!(s.programs.len(), 2);
        assert_eq!(s.robots.len(), 3);
        for (robot, &(p, n)) in (1..).zip(&robots) {
            assert_eq!(s.of(robot).unwrap(), (&program(p), n));
        }
        s.check().unwrap();
        assert_eq!(s.first_robots(), vec![1, 3]);
    }

    #[test]
    fn the_longest_record_fits_the_bound() {
        let long = "x".repeat(MAX_TEXT_BYTES);
        let per_program = MAX_PARAMS / MAX_PROGRAMS;
        let s = LuaSettings {
            programs: (0..MAX_PROGRAMS)
                .map(|p| LuaProgram {
                    script: long.clone(),
                    work_dir: Some(long.clone()),
                    id_prefix: long.clone(),
                    params: (0..per_program)
                        .map(|i| (format!("{p:0>2}{i:0>4}{}", &long[6..]), long.clone()))
                        .collect(),
                })
                .collect(),
            robots: (0..MAX_ROBOTS)
                .map(|i| LuaRobots {
                    count: 1,
                    program: i % MAX_PROGRAMS as u32,
                    first_number: u32::MAX,
                })
                .collect(),
            tick_rate: 10.0,
            snapshots: true,
        };
        let bytes = s.encode().unwrap();
        assert!(bytes.len() <= MAX_ENCODED_BYTES);
        // Short of the bound by the varint bytes a small count takes less: 2 per run of one
        // robot, 1 per program's list of 16 parameters.
        assert_eq!(
            bytes.len() + MAX_ROBOTS as usize * 2 + MAX_PROGRAMS,
            MAX_ENCODED_BYTES
        );
        assert_eq!(LuaSettings::decode(&bytes).unwrap(), s);
    }

    #[test]
    fn bad_records_are_refused_naming_the_problem() {
        let bytes = settings().encode().unwrap();
        for (bytes, want) in [
            (bytes[..bytes.len() - 1].to_vec(), "not a record"),
            ([&bytes[..], &[0]].concat(), "left over"),
            (vec![0xff; 8], "not a record"),
            (vec![0; MAX_ENCODED_BYTES + 1], "more than"),
        ] {
            let e = LuaSettings::decode(&bytes).unwrap_err();
            assert!(e.contains(want), "{want}: {e}");
        }
        // How a case spoils good settings, and what the refusal says.
        type Spoil = fn(&mut LuaSettings);
        let cases: [(Spoil, &str); 17] = [
            (
                |s| s.programs[0].script.clear(),
                "lua.programs[0].script is empty",
            ),
            (
                |s| s.programs[1].work_dir = Some(String::new()),
                "lua.programs[1].work_dir is empty",
            ),
            (
                |s| s.programs[0].id_prefix = "f\0b".into(),
                "lua.programs[0].id_prefix holds a NUL",
            ),
            (
                |s| s.programs[0].script = "x".repeat(MAX_TEXT_BYTES + 1),
                "lua.programs[0].script: 4097 bytes",
            ),
            (|s| s.programs[0].params.reverse(), "must be ascending"),
            (
                |s| s.programs[1].params = vec![("a".into(), "1".into()); 2],
                "must be ascending",
            ),
            (|s| s.tick_rate = f64::NAN, "positive number"),
            (
                |s| s.programs[0].params = vec![(String::new(), "1".into())],
                "a name of lua.programs[0].params is empty",
            ),
            (|s| s.programs.clear(), "lua.programs: none"),
            (
                |s| s.programs = vec![program("/a.lua"); MAX_PROGRAMS + 1],
                "65 programs, more than 64",
            ),
            (|s| s.robots.clear(), "lua.robots: none"),
            (|s| s.robots[1].count = 0, "lua.robots[1]: no robot"),
            (
                |s| s.robots[1].program = 2,
                "lua.robots[1]: program 2, and there are 2",
            ),
            (
                |s| s.robots[1].program = 0,
                "lua.programs[1]: no robot runs it",
            ),
            (
                |s| s.robots[0].first_number = u32::MAX - 1,
                "pass 4294967295",
            ),
            (
                |s| s.robots[0].count = MAX_ROBOTS,
                "65537 robots, more than 65535",
            ),
            (
                |s| {
                    s.programs[0].params = (0..=MAX_PARAMS)
                        .map(|i| (format!("p{i:05}"), String::new()))
                        .collect()
                },
                "1027 parameters, more than 1024",
            ),
        ];
        for (spoil, want) in cases {
            let mut s = settings();
            spoil(&mut s);
            let e = s.encode().unwrap_err();
            assert!(e.contains(want), "{want}: {e}");
            // Written by someone who does not check: the reader refuses it as well.
            let e = LuaSettings::decode(&postcard::to_allocvec(&s).unwrap()).unwrap_err();
            assert!(e.contains(want), "{want}: {e}");
        }
    }
}
