//! What a run's Lua controller is given besides its readings and the controller parameters:
//! its script, the folder its relative paths resolve against, `robot.id`'s prefix,
//! `robot.params`, the tick rate its clock reads, and whether its state is captured for
//! restarts ([`LuaSettings`]).
//!
//! The world writes one record in the run's control block (`ipc::control`) and a Lua agent
//! reads it there when it joins, beside the controller parameters, so that an agent never
//! reads a scenario and its command line only says which run and robot it is. The record
//! holds paths and a list, so it has no fixed layout: it is the type's serde form in
//! postcard, and whoever reads it ([`LuaSettings::decode`]) holds it to the same bounds
//! ([`LuaSettings::check`]) as the world that wrote it. The in-process runner makes the
//! same record from the run's spec, and a host's bridge from the spec it received.
//!
//! Which Lua engine runs the script is not in it: that is which agent program the launcher
//! starts (`agent::LuaEngine::agent_program`).

use serde::{Deserialize, Serialize};

/// The longest path, id prefix, parameter name or parameter value, in bytes: Linux's
/// `PATH_MAX`.
pub const MAX_TEXT_BYTES: usize = 4096;
/// Most parameters (`robot.params`) a script may be given.
pub const MAX_PARAMS: usize = 1024;
/// Bytes a postcard length prefix of at most [`MAX_TEXT_BYTES`] (or [`MAX_PARAMS`]) takes.
const LEN_PREFIX_BYTES: usize = 2;
/// The longest encoded record: every text and every parameter at its bound. A reader refuses
/// a claimed length beyond it before it reads anything.
pub const MAX_ENCODED_BYTES: usize = 3 * (LEN_PREFIX_BYTES + MAX_TEXT_BYTES)
    + 1
    + LEN_PREFIX_BYTES
    + MAX_PARAMS * 2 * (LEN_PREFIX_BYTES + MAX_TEXT_BYTES)
    + size_of::<f64>()
    + 1;

/// A run's Lua controller settings, the same for every robot (the robot's number and the
/// run seed come with the controller parameters).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LuaSettings {
    /// The controller script.
    pub script: String,
    /// The folder `dofile` and `require` resolve relative paths against; `None`: the
    /// script's folder.
    pub work_dir: Option<String>,
    /// `robot.id` is this prefix followed by the robot's number.
    pub id_prefix: String,
    /// `robot.params`, every value its text, by name in ascending order (each name once).
    pub params: Vec<(String, String)>,
    /// Ticks per simulated second, for the script's `os.clock` and `os.time`.
    pub tick_rate: f64,
    /// Capture the script's state after every step, for a run that restarts agents (the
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

impl LuaSettings {
    /// Whether every field is within its bounds: each text at most [`MAX_TEXT_BYTES`] without
    /// NUL, the script, a working folder that is given and the id prefix not empty, at most
    /// [`MAX_PARAMS`] parameters with names not empty, ascending and each once, and a tick
    /// rate that is a positive number. The error names the field.
    pub fn check(&self) -> Result<(), String> {
        text("lua.script", &self.script, false)?;
        if let Some(dir) = &self.work_dir {
            text("lua.work_dir", dir, false)?;
        }
        text("lua.id_prefix", &self.id_prefix, false)?;
        if self.params.len() > MAX_PARAMS {
            return Err(format!(
                "lua.params: {} parameters, more than {MAX_PARAMS}",
                self.params.len()
            ));
        }
        for (i, (name, value)) in self.params.iter().enumerate() {
            text("a name of lua.params", name, false)?;
            text(&format!("lua.params.{name}"), value, true)?;
            if i > 0 && self.params[i - 1].0.as_str() >= name.as_str() {
                return Err(format!(
                    "lua.params: {name:?} follows {:?}: names must be ascending, each once",
                    self.params[i - 1].0
                ));
            }
        }
        if !(self.tick_rate.is_finite() && self.tick_rate > 0.0) {
            return Err(format!(
                "tick_rate {}: must be a positive number",
                self.tick_rate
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

    fn settings() -> LuaSettings {
        LuaSettings {
            script: "/scripts/controller.lua".into(),
            work_dir: Some("/scripts".into()),
            id_prefix: "fb".into(),
            params: vec![("gain".into(), "2".into()), ("mode".into(), "wide".into())],
            tick_rate: 10.0,
            snapshots: true,
        }
    }

    #[test]
    fn a_record_reads_back_as_written() {
        let s = settings();
        assert_eq!(LuaSettings::decode(&s.encode().unwrap()).unwrap(), s);
        let bare = LuaSettings {
            work_dir: None,
            params: Vec::new(),
            tick_rate: 0.1 + 0.2,
            snapshots: false,
            ..settings()
        };
        let back = LuaSettings::decode(&bare.encode().unwrap()).unwrap();
        assert_eq!(back.tick_rate.to_bits(), bare.tick_rate.to_bits());
        assert_eq!(back, bare);
    }

    #[test]
    fn the_longest_record_fits_the_bound() {
        let long = "x".repeat(MAX_TEXT_BYTES);
        let s = LuaSettings {
            script: long.clone(),
            work_dir: Some(long.clone()),
            id_prefix: long.clone(),
            params: (0..MAX_PARAMS)
                .map(|i| (format!("{i:0>4}{}", &long[4..]), long.clone()))
                .collect(),
            tick_rate: 10.0,
            snapshots: true,
        };
        let bytes = s.encode().unwrap();
        assert_eq!(bytes.len(), MAX_ENCODED_BYTES);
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
        let cases: [(Spoil, &str); 8] = [
            (|s| s.script.clear(), "lua.script is empty"),
            (
                |s| s.work_dir = Some(String::new()),
                "lua.work_dir is empty",
            ),
            (|s| s.id_prefix = "f\0b".into(), "lua.id_prefix holds a NUL"),
            (
                |s| s.script = "x".repeat(MAX_TEXT_BYTES + 1),
                "lua.script: 4097 bytes",
            ),
            (|s| s.params.reverse(), "must be ascending"),
            (
                |s| s.params = vec![("a".into(), "1".into()); 2],
                "must be ascending",
            ),
            (|s| s.tick_rate = f64::NAN, "positive number"),
            (
                |s| s.params = vec![(String::new(), "1".into())],
                "a name of lua.params is empty",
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
        let mut many = settings();
        many.params = (0..=MAX_PARAMS)
            .map(|i| (format!("p{i:05}"), String::new()))
            .collect();
        assert!(many.check().unwrap_err().contains("more than 1024"));
    }
}
