//! The scenario file: everything about an experiment that is data, not code.
//!
//! A scenario is TOML (see `scenarios/landmarks.toml`, the study's arena, for every key with
//! its meaning). Loading is strict: unknown keys, wrong types and inconsistent values are
//! refused with an error naming the file, the field and the problem, because a silently
//! ignored typo would quietly change an experiment.

use std::fmt;
use std::path::Path;

use protocol::ControllerParams;
use serde::{Deserialize, Serialize};

/// The study's arena, compiled in so that a run needs no file.
pub const DEFAULT_SCENARIO_TOML: &str = include_str!("../../scenarios/landmarks.toml");
pub const DEFAULT_SCENARIO_NAME: &str = "scenarios/landmarks.toml (built in)";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    pub tick_rate: f64,
    pub arena: ArenaSpec,
    pub floor: FloorSpec,
    pub targets: Vec<TargetSpec>,
    pub nest: NestSpec,
    pub robots: RobotSpec,
    pub proximity: ProximitySpec,
    pub scanner: ScannerSpec,
    pub ground: GroundSpec,
    pub rab: RabSpec,
    pub controller: ControllerParams,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArenaSpec {
    pub min: [f64; 2],
    pub max: [f64; 2],
    #[serde(default)]
    pub boxes: Vec<BoxSpec>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    pub name: String,
    pub centre: [f64; 2],
    /// Full extent along the box's own x and y axes.
    pub size: [f64; 2],
    #[serde(default)]
    pub yaw_deg: f64,
    pub height: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FloorSpec {
    pub background: f64,
    #[serde(default)]
    pub rects: Vec<FloorRect>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FloorRect {
    pub name: String,
    pub min: [f64; 2],
    pub max: [f64; 2],
    pub grey: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    pub centre: [f64; 2],
    pub radius: f64,
    #[serde(default)]
    pub grey: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NestSpec {
    pub min: [f64; 2],
    pub max: [f64; 2],
    pub opening: [f64; 2],
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    pub count: u32,
    pub placement_min: [f64; 2],
    pub placement_max: [f64; 2],
    pub placement_attempts: u32,
    pub body_radius: f64,
    pub body_height: f64,
    pub wheel_base: f64,
    pub gripper_radius: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProximitySpec {
    pub count: u32,
    pub first_angle_deg: f64,
    pub spacing_deg: f64,
    pub range: f64,
    pub height: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScannerMode {
    /// Rotating; `value` is the argument of ARGoS's `set_rpm`, so omega = value * pi / 30.
    Rpm,
    /// Rotating at `value` rad/s (the report's reading of `set_rpm(2 pi)`).
    RadPerS,
    /// Locked at `value` radians.
    Angle,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScannerSpec {
    pub mode: ScannerMode,
    pub value: f64,
    pub short_range: f64,
    pub long_range: f64,
    pub long_min: f64,
    pub height: f64,
    pub readings_per_ray: u32,
}

impl ScannerSpec {
    /// Turret speed in rad/s (0 when locked).
    pub fn omega(&self) -> f64 {
        match self.mode {
            ScannerMode::Rpm => self.value * std::f64::consts::PI / 30.0,
            ScannerMode::RadPerS => self.value,
            ScannerMode::Angle => 0.0,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroundSpec {
    pub offsets: [[f64; 2]; 4],
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RabSpec {
    pub range: f64,
    pub height: f64,
}

/// Why a scenario was refused: which file, which field, what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    pub origin: String,
    pub field: String,
    pub problem: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.field.is_empty() {
            write!(f, "scenario {}: {}", self.origin, self.problem)
        } else {
            write!(
                f,
                "scenario {}: field `{}`: {}",
                self.origin, self.field, self.problem
            )
        }
    }
}

impl std::error::Error for ScenarioError {}

impl Scenario {
    /// The study's arena.
    pub fn default_landmarks() -> Scenario {
        Scenario::from_toml_str(DEFAULT_SCENARIO_TOML, DEFAULT_SCENARIO_NAME, &[])
            .expect("the built-in scenario is valid")
    }

    /// Reads and validates a scenario file, then applies `key=value` overrides.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Scenario, ScenarioError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            origin: origin.clone(),
            field: String::new(),
            problem: format!("cannot read the file: {e}"),
        })?;
        Scenario::from_toml_str(&text, &origin, overrides)
    }

    /// `path` or, when `None`, the built-in study arena; then the overrides.
    pub fn load_or_default(
        path: Option<&Path>,
        overrides: &[String],
    ) -> Result<Scenario, ScenarioError> {
        match path {
            Some(p) => Scenario::load(p, overrides),
            None => {
                Scenario::from_toml_str(DEFAULT_SCENARIO_TOML, DEFAULT_SCENARIO_NAME, overrides)
            }
        }
    }

    pub fn from_toml_str(
        text: &str,
        origin: &str,
        overrides: &[String],
    ) -> Result<Scenario, ScenarioError> {
        let err = |field: &str, problem: String| ScenarioError {
            origin: origin.to_string(),
            field: field.to_string(),
            problem,
        };
        // Parse the file as written first, so that its own mistakes are reported with its
        // own line numbers.
        let mut scenario: Scenario = toml::from_str(text)
            .map_err(|e| err("", e.to_string().trim_end().replace('\n', "\n    ")))?;
        if !overrides.is_empty() {
            let mut table: toml::Table =
                toml::from_str(text).map_err(|e| err("", e.to_string()))?;
            for ov in overrides {
                apply_override(&mut table, ov).map_err(|(field, problem)| err(&field, problem))?;
            }
            scenario = Scenario::deserialize(toml::Value::Table(table))
                .map_err(|e| err("", format!("after overrides {overrides:?}: {e}")))?;
        }
        scenario.controller.rab_range = scenario.rab.range * 100.0;
        scenario
            .validate()
            .map_err(|(field, problem)| err(&field, problem))?;
        Ok(scenario)
    }

    /// Checks what types cannot: signs, ranges and relations between fields.
    pub fn validate(&self) -> Result<(), (String, String)> {
        crate::validate::validate(self)
    }

    pub fn dt(&self) -> f64 {
        1.0 / self.tick_rate
    }

    /// The scenario as TOML, for reports and traces that must say what they ran.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }
}

/// Sets `a.b.c = value` in a TOML table. The value is parsed as TOML (so `1.2`, `true`,
/// `"rpm"` and `[1, 2]` work); a bare word that is not TOML is taken as a string. The key must
/// already exist, so a typo in an override is refused like a typo in the file.
pub fn apply_override(table: &mut toml::Table, spec: &str) -> Result<(), (String, String)> {
    let Some((key, raw)) = spec.split_once('=') else {
        return Err((
            spec.to_string(),
            "an override must look like key=value, for example rab.range=1.2".into(),
        ));
    };
    let key = key.trim();
    let raw = raw.trim();
    let value: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(raw.into())),
        Err(_) => toml::Value::String(raw.into()),
    };
    let parts: Vec<&str> = key.split('.').collect();
    let mut cur = table;
    for (i, part) in parts.iter().enumerate() {
        let last = i + 1 == parts.len();
        let Some(entry) = cur.get_mut(*part) else {
            return Err((key.to_string(), "no such key in the scenario".into()));
        };
        if last {
            // An integer given where the file has a float (robots.count=30 is fine, but
            // rab.range=2 must become 2.0).
            let value = match (&*entry, value) {
                (toml::Value::Float(_), toml::Value::Integer(n)) => toml::Value::Float(n as f64),
                (_, v) => v,
            };
            *entry = value;
            return Ok(());
        }
        match entry {
            toml::Value::Table(t) => cur = t,
            _ => {
                return Err((key.to_string(), format!("`{part}` is a value, not a table")));
            }
        }
    }
    Ok(())
}
