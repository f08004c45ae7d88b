//! The devices' world side: per device, its scenario table and checks, its model (sensing
//! from the world's ground truth, or applying a setting), its ARGoS import and its part of
//! ARGoS's golden readings. One module per device, in the list of
//! [`protocol::for_each_device`]; `docs/architecture.md` says what a device is made of.
//!
//! What lists devices here is generated from that list: the scenario's tables ([`Specs`]),
//! the models of one run ([`Models`], which the sensing pass [`Rig`] drives), the importer's
//! and the conformance check's device lists. Each device implements [`Device`]: static
//! dispatch only, and a device the scenario does not declare has no model at all.

pub mod golden;
pub mod noise;
mod rig;
#[cfg(test)]
mod tests;

use serde::Serialize;
use serde::de::DeserializeOwned;

use protocol::CommandIssues;
use protocol::devices::{Names, Rig as RobotRig, Setting as _};

pub use golden::{Compare, GoldenPart};
pub use rig::{Near, NearBox, Nearby, Rig, Scene, Solid, View};

use crate::sim::body::Body;
use crate::sim::geometry::{BoxIndex, CylinderGeom, Point, RobotShape};
use crate::sim::scenario::Scenario;

/// Why a scenario table is refused: the field (relative to the table, `offsets[2]`) and the
/// problem. The scenario names the table.
pub type Problem = (String, String);

/// How far from a robot's centre a device's model can be touched by other robots and by
/// boxes, metres: the sensing pass gathers each robot's neighbourhood once, as far as the
/// farthest declared device reaches.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reach {
    /// Other robots (their centres) within this distance.
    pub robots: f64,
    /// Boxes (their nearest point) within this distance.
    pub boxes: f64,
}

/// One device's world side. Every hook but the table's has a default that does nothing, so
/// that a device implements only what it does: a sensor senses, an actuator applies, a
/// medium senses in two phases (every robot broadcasts, then every robot hears).
pub trait Device: Sized + Send + Sync {
    /// The scenario's table of the device (serde, unknown keys refused).
    type Spec: Clone + PartialEq + std::fmt::Debug + Serialize + DeserializeOwned;
    /// The device's reading, setting and config: protocol's (`protocol::devices::NAME`).
    type Reading: protocol::devices::Reading;
    type Setting: protocol::devices::Setting;
    type Config: protocol::devices::Config;
    /// One sensing thread's working lists, kept between robots and ticks.
    type Scratch: Default + Send;
    /// Per robot, what a medium keeps between its two phases.
    type Slot: Default + Send + Sync;
    /// Its part of a golden case (the case's settings) and of each golden frame.
    type GoldenCase: GoldenPart;
    type GoldenFrame: GoldenPart;

    /// The table a device that no table declares has (every robot has it); `None` for a
    /// device that is absent unless its table is there.
    fn implied() -> Option<Self::Spec> {
        None
    }

    /// The table an ARGoS controller's element alone makes, for a device whose table says
    /// nothing an ARGoS file would not (`[positioning]`); `None` when the table needs what
    /// only a scenario says (where the sensors sit).
    fn argos_default() -> Option<Self::Spec> {
        None
    }

    /// What types cannot check in the table: ranges and relations, also to the rest of the
    /// scenario (a sensor must sit within the body). Fields relative to the table.
    fn check(spec: &Self::Spec, scenario: &Scenario) -> Result<(), Problem>;

    /// What a controller knows of the device before its first reading.
    fn config(spec: &Self::Spec, scenario: &Scenario) -> Self::Config;

    /// The device's model for a run of `scenario` with `robots` robots.
    fn new(spec: &Self::Spec, scenario: &Scenario, robots: usize) -> Self;

    /// A device with noise: its source, which the models seed with the run's streams and
    /// begin at every tick before [`Device::begin`] ([`noise::Source`]).
    fn noise(&mut self) -> Option<&mut noise::Source> {
        None
    }

    /// How far other robots and boxes can matter to the sensing.
    fn reach(&self) -> Reach {
        Reach::default()
    }

    /// Once per tick, before any robot is sensed, bodies as they are after this tick's
    /// motion.
    fn begin(&mut self, _tick: u64, _bodies: &[Body]) {}

    /// Robot `view.index`'s reading (and, for a medium, its first phase into `slot`).
    fn sense(
        &self,
        _view: &View<'_>,
        _scratch: &mut Self::Scratch,
        _slot: &mut Self::Slot,
        _reading: &mut Self::Reading,
    ) {
    }

    /// A medium's slot before a tick's sensing starts (every robot's, failed ones too).
    fn reset(&self, _slot: &mut Self::Slot) {}

    /// Whether the device is a medium: its readings need the second phase ([`Device::hand_over`]
    /// and [`Device::deliver`]), which a tick without one skips.
    const MEDIUM: bool = false;

    /// A medium's second phase, part one: once robot `r` is sensed, what it decided about
    /// the robots after it goes to theirs (`slots[k]` is robot `k`'s, `slot` picks this
    /// device's out of it).
    fn hand_over<T>(&self, _r: usize, _slots: &mut [T], _slot: impl Fn(&mut T) -> &mut Self::Slot) {
    }

    /// A medium's second phase, part two: robot `r`'s reading, once every robot before it
    /// has handed over.
    fn deliver(&self, _r: usize, _slot: &Self::Slot, _reading: &mut Self::Reading) {}

    /// Robot index `i`'s setting from its last command, checked
    /// ([`protocol::devices::Setting::checked`]); applies from the next tick on.
    fn apply(&mut self, _i: usize, _setting: &Self::Setting) {}

    /// Robot index `i` sent no command the world takes this tick (it failed, or the command
    /// answered another robot or tick): an actuator that must not go on does what it does
    /// then (the wheels stop).
    fn stop(&mut self, _i: usize) {}

    /// Robot index `i`'s part of the digest, after its pose and state.
    fn digest(&self, _i: usize, _out: &mut Vec<u8>) {}

    /// The wheel speeds (cm/s, left and right) motion moves the robots by, for the device
    /// that drives them.
    fn drive(&self) -> Option<&[(f64, f64)]> {
        None
    }

    /// Whether robots `a` and `b` (indices) heard each other in the last sensed tick, for a
    /// medium: `slot` picks this device's part of robot `k`'s slots.
    fn hears<T>(
        &self,
        _a: usize,
        _b: usize,
        _slots: &[T],
        _slot: impl Fn(&T) -> &Self::Slot,
    ) -> Option<bool> {
        None
    }

    /// Whether robot `a` reaches the point `p` over the medium (in range and in sight).
    fn reaches(
        &self,
        _a: usize,
        _p: &Point,
        _shape: &RobotShape,
        _solids: &[Solid],
        _boxes: &BoxIndex,
        _cylinders: &[CylinderGeom],
    ) -> Option<bool> {
        None
    }

    /// The keys of the device's table that a group of robots may set for its own robots
    /// (`[robots.groups.devices]`), as ARGoS gives each `<foot-bot>` its own attributes
    /// (`rab_range`, `omnidirectional_camera_aperture`): empty for a device whose table every
    /// robot shares.
    const OWN_KEYS: &'static [&'static str] = &[];

    /// Robot index `i`'s own table (the run's, with its group's [`Device::OWN_KEYS`]), after
    /// [`Device::new`] and before [`Device::reach`]: called only for the robots of groups that
    /// set some of them, so that a run whose robots share the table pays nothing.
    fn own(&mut self, _i: usize, _spec: &Self::Spec) {}

    /// Attributes of the device's element in an ARGoS controller's `<sensors>` or
    /// `<actuators>` that change nothing here (how ARGoS computes or draws a reading).
    const ARGOS_IGNORED: &'static [&'static str] = &["implementation", "show_rays", "medium"];

    /// Attributes of the device's element that set its noise, read by [`Device::import_noise`].
    const ARGOS_NOISE: &'static [&'static str] = &[];

    /// Where the noise attribute `name` (one of [`Device::ARGOS_NOISE`]) goes in the table:
    /// what [`Device::import_noise`] reads into and [`Device::noiseless`] clears.
    fn noise_key<'a>(_spec: &'a mut Self::Spec, _name: &str) -> Option<noise::Key<'a>> {
        None
    }

    /// The noise attribute `name` (one of [`Device::ARGOS_NOISE`]) of the element, as ARGoS
    /// writes it (`text`), into the table; an error says what is wrong with the value.
    fn import_noise(spec: &mut Self::Spec, name: &str, text: &str) -> Result<(), String> {
        Self::noise_key(spec, name).map_or(Ok(()), |k| k.import(text))
    }

    /// Whether the table's noise keeps draws over ticks (a draw made once per run, or at a call
    /// that holds for many ticks): a run's statistics over its ticks are then themselves draws
    /// (`crate::sim::noise_check`).
    fn noise_kept_over_ticks(_spec: &Self::Spec) -> bool {
        false
    }

    /// The table without its noise: what the noise-free run of a noise case senses with.
    fn noiseless(spec: &mut Self::Spec) {
        for name in Self::ARGOS_NOISE {
            if let Some(k) = Self::noise_key(spec, name) {
                k.clear();
            }
        }
    }

    /// The numbers of a reading, each named by its path in ARGoS's golden noise statistics
    /// (`proximity[3].value`, 1-based): what a noise case summarises over its ticks.
    fn channels(_reading: &Self::Reading, _out: &mut dyn FnMut(String, f64)) {}

    /// The values of the element's `implementation` ARGoS has, each reproduced here; empty
    /// when any is taken (ARGoS has one implementation of every foot-bot device, and a name
    /// it does not have stops it at start-up).
    const ARGOS_IMPLEMENTATIONS: &'static [&'static str] = &[];

    /// Whether the sensor reads the floor: ARGoS stops at start-up when one is declared in an
    /// arena without a `<floor>`, and so do the importers.
    const READS_FLOOR: bool = false;

    /// What the foot-bot entity of an ARGoS experiment file says about the device
    /// (`rab_range`, say): `attr(name)` reads one attribute (and marks it read).
    fn import_entity(
        _spec: &mut Self::Spec,
        _attr: &mut dyn FnMut(&str) -> Result<Option<f64>, String>,
    ) -> Result<(), String> {
        Ok(())
    }

    /// A golden case's settings of the device, applied to the scenario's table.
    fn golden_setup(_spec: &mut Self::Spec, _case: &Self::GoldenCase) {}

    /// What the golden cases' controller sets in the step that produces `tick`, on robot
    /// number `number` (its id's number, `fb3`: 3).
    fn golden_setting(_number: u8, _tick: u64) -> Self::Setting {
        <Self::Setting as protocol::devices::Setting>::IDLE
    }

    /// What a golden case's own script sets in the step that produces `tick` on robot
    /// `number`, when it sets something there: it replaces [`Device::golden_setting`].
    fn golden_scripted(_case: &Self::GoldenCase, _number: u8, _tick: u64) -> Option<Self::Setting> {
        None
    }

    /// Compares the reading with ARGoS's part of a golden frame.
    fn compare(
        _spec: &Self::Spec,
        _golden: &Self::GoldenFrame,
        _reading: &Self::Reading,
        _c: &mut Compare<'_>,
    ) {
    }
}

/// One device as the ARGoS importer sees it.
#[derive(Clone, Copy, Debug)]
pub struct ArgosDevice {
    pub names: Names,
    /// Element attributes that change nothing here.
    pub ignored: &'static [&'static str],
    /// The `implementation`s reproduced; empty for any.
    pub implementations: &'static [&'static str],
    /// Element attributes that set the device's noise.
    pub noise: &'static [&'static str],
    /// Whether the sensor reads the floor ([`Device::READS_FLOOR`]).
    pub reads_floor: bool,
}

impl ArgosDevice {
    /// Why the element's `implementation` cannot be imported, if it cannot.
    pub fn refuses(&self, implementation: Option<&str>) -> Option<String> {
        let wanted = self.implementations;
        let element = self.names.argos_sensor.or(self.names.argos_actuator)?;
        match implementation {
            _ if wanted.is_empty() => None,
            Some(i) if wanted.contains(&i) => None,
            Some(i) => Some(format!(
                "ARGoS has no implementation {i:?} of <{element}> (only {}): it stops at start-up",
                wanted.join(", "),
            )),
            None => Some(format!(
                "<{element}> needs an implementation ({})",
                wanted.join(", "),
            )),
        }
    }
}

macro_rules! world_devices {
    ($($(#[$m:meta])* $name:ident,)*) => {
        $($(#[$m])* pub mod $name;)*

        /// Every device's scenario table, in list order: `None` for a device the scenario does
        /// not declare (its table is absent), which is then neither sensed nor applied.
        #[derive(Clone, Debug, PartialEq)]
        pub struct Specs {
            $($(#[$m])* pub $name: Option<<$name::Model as Device>::Spec>,)*
        }

        impl Specs {
            /// No table read yet; the devices no table declares are there.
            pub fn implied() -> Specs {
                Specs {
                    $($(#[$m])* $name: <$name::Model as Device>::implied(),)*
                }
            }

            /// The scenario keys of the tables, in list order.
            pub const KEYS: &[&str] = &[
                $($(#[$m])* match protocol::devices::$name::NAMES.scenario_key {
                    Some(k) => k,
                    None => "",
                },)*
            ];

            /// Reads the table `key` from `map` when a device has that key; `false` (and
            /// nothing read) when none has. The table of a device every robot has replaces the
            /// one implied.
            pub(crate) fn read_table<'de, A: serde::de::MapAccess<'de>>(
                &mut self,
                key: &str,
                map: &mut A,
            ) -> Result<bool, A::Error> {
                $($(#[$m])* if protocol::devices::$name::NAMES.scenario_key == Some(key) {
                    if self.$name.is_some() && self.$name != <$name::Model as Device>::implied() {
                        return Err(serde::de::Error::duplicate_field(
                            protocol::devices::$name::NAMES.scenario_key.unwrap_or_default(),
                        ));
                    }
                    self.$name = Some(map.next_value()?);
                    return Ok(true);
                })*
                Ok(false)
            }

            /// Writes the declared devices' tables, in list order; the table of a device every
            /// robot has is left out while it is the one implied (the file reads back the same).
            pub(crate) fn write_tables<S: serde::ser::SerializeMap>(
                &self,
                map: &mut S,
            ) -> Result<(), S::Error> {
                $($(#[$m])* if let (Some(key), Some(spec)) =
                    (protocol::devices::$name::NAMES.scenario_key, &self.$name)
                    && <$name::Model as Device>::implied().as_ref() != Some(spec)
                {
                    map.serialize_entry(key, spec)?;
                })*
                Ok(())
            }

            /// The tables' checks, in list order; the field is spelt as in the file
            /// (`ground.offsets[2]`).
            pub fn check(&self, scenario: &Scenario) -> Result<(), Problem> {
                $($(#[$m])* if let Some(spec) = &self.$name {
                    <$name::Model as Device>::check(spec, scenario).map_err(|(field, problem)| {
                        match protocol::devices::$name::NAMES.scenario_key {
                            Some(key) if field.is_empty() => (key.to_string(), problem),
                            Some(key) => (format!("{key}.{field}"), problem),
                            None => (field, problem),
                        }
                    })?;
                })*
                Ok(())
            }

            /// The devices every robot carries, and what a controller knows of each.
            pub fn rig(&self, scenario: &Scenario) -> RobotRig {
                RobotRig {
                    $($(#[$m])* $name: self.$name.as_ref()
                        .map(|s| <$name::Model as Device>::config(s, scenario))
                        .into(),)*
                }
            }

            /// These tables with a group's own keys (`own`, the group's `devices`: a table per
            /// device, of its [`Device::OWN_KEYS`] alone) over them, each checked as the
            /// scenario's tables are; the field of a refusal is spelt from `own`
            /// (`rab.range`).
            pub fn with_own(&self, own: &toml::Table, scenario: &Scenario) -> Result<Specs, Problem> {
                if let Some(key) = own.keys().find(|k| !Specs::KEYS.contains(&k.as_str()) || k.is_empty()) {
                    return Err((
                        key.clone(),
                        format!("no device has the table [{key}]"),
                    ));
                }
                let mut out = self.clone();
                $($(#[$m])* if let Some(key) = protocol::devices::$name::NAMES.scenario_key
                    && let Some(value) = own.get(key)
                {
                    out.$name = Some(own_table::<$name::Model>(key, self.$name.as_ref(), value, scenario)?);
                })*
                Ok(out)
            }

            /// What the foot-bot entity of an ARGoS file says about the declared devices.
            pub fn import_entity(
                &mut self,
                attr: &mut dyn FnMut(&str) -> Result<Option<f64>, String>,
            ) -> Result<(), String> {
                $($(#[$m])* if let Some(spec) = &mut self.$name {
                    <$name::Model as Device>::import_entity(spec, attr)?;
                })*
                Ok(())
            }

            /// Where `robot` (these tables with what one robot has of its own, as
            /// [`Specs::import_entity`] makes them from its foot-bot's attributes) differs from
            /// these tables, as a group's keys of its own (`RobotGroup::devices`): empty when
            /// it does not.
            pub fn own_in(&self, robot: &Specs) -> Result<toml::Table, String> {
                let mut own = toml::Table::new();
                $($(#[$m])* if let (Some(key), Some(run), Some(mine)) =
                    (protocol::devices::$name::NAMES.scenario_key, &self.$name, &robot.$name)
                    && run != mine
                {
                    own.insert(key.to_string(), toml::Value::Table(
                        own_keys::<$name::Model>(key, run, mine)?,
                    ));
                })*
                Ok(own)
            }

            /// Declares, with the table its ARGoS element alone makes, each device `declared`
            /// says an ARGoS controller declares and that has such a table
            /// ([`Device::argos_default`]) but no table yet.
            pub fn declare_argos(&mut self, declared: &dyn Fn(&Names) -> bool) {
                $($(#[$m])* if self.$name.is_none() && declared(&protocol::devices::$name::NAMES) {
                    self.$name = <$name::Model as Device>::argos_default();
                })*
            }

            /// The noise attribute `name` of the ARGoS element of the device `names` names, as
            /// ARGoS writes it, into its table; nothing when the device has no table.
            pub fn import_noise(
                &mut self,
                names: &Names,
                name: &str,
                text: &str,
            ) -> Result<(), String> {
                $($(#[$m])* if protocol::devices::$name::NAMES == *names
                    && let Some(spec) = &mut self.$name
                {
                    return <$name::Model as Device>::import_noise(spec, name, text);
                })*
                Ok(())
            }

            /// Every declared device's numbers of a frame, named as ARGoS's golden noise
            /// statistics name them ([`Device::channels`]).
            pub fn channels(&self, frame: &protocol::SensorFrame, out: &mut dyn FnMut(String, f64)) {
                $($(#[$m])* if self.$name.is_some() {
                    <$name::Model as Device>::channels(&frame.$name, out);
                })*
            }

            /// Whether a declared device's noise keeps draws over ticks
            /// ([`Device::noise_kept_over_ticks`]).
            pub fn noise_kept_over_ticks(&self) -> bool {
                $($(#[$m])* if let Some(spec) = &self.$name
                    && <$name::Model as Device>::noise_kept_over_ticks(spec)
                {
                    return true;
                })*
                false
            }

            /// The tables without their noise.
            pub fn noiseless(&mut self) {
                $($(#[$m])* if let Some(spec) = &mut self.$name {
                    <$name::Model as Device>::noiseless(spec);
                })*
            }

            /// Whether the device of table `key` is declared.
            pub fn declares(&self, key: &str) -> bool {
                $($(#[$m])* if protocol::devices::$name::NAMES.scenario_key == Some(key) {
                    return self.$name.is_some();
                })*
                false
            }

            /// Keeps the devices whose ARGoS element (sensor or actuator) `declared` says an
            /// ARGoS controller declares, and those every robot has; drops the others, as
            /// an ARGoS robot has only the devices its controller declares.
            pub fn keep_declared(&mut self, declared: &dyn Fn(&Names) -> bool) {
                $($(#[$m])* {
                    let names = protocol::devices::$name::NAMES;
                    let implied = <$name::Model as Device>::implied().is_some();
                    if !implied && !declared(&names) {
                        self.$name = None;
                    }
                })*
            }
        }

        /// Every device as the ARGoS importer sees it, in list order.
        pub const ARGOS: &[ArgosDevice] = &[
            $($(#[$m])* ArgosDevice {
                names: protocol::devices::$name::NAMES,
                ignored: <$name::Model as Device>::ARGOS_IGNORED,
                implementations: <$name::Model as Device>::ARGOS_IMPLEMENTATIONS,
                noise: <$name::Model as Device>::ARGOS_NOISE,
                reads_floor: <$name::Model as Device>::READS_FLOOR,
            },)*
        ];

        /// The models of the devices a run's scenario declares, in list order.
        pub struct Models {
            $($(#[$m])* pub $name: Option<$name::Model>,)*
        }

        /// One sensing thread's working lists, per device.
        #[derive(Default)]
        pub struct Scratch {
            $($(#[$m])* $name: <$name::Model as Device>::Scratch,)*
        }

        /// One robot's slots, per device: what a medium keeps between its two phases.
        #[derive(Default)]
        pub struct Slots {
            $($(#[$m])* $name: <$name::Model as Device>::Slot,)*
        }

        impl Models {
            /// The models of `specs`' devices for `robots` robots, each robot of a group
            /// whose devices have keys of their own given its tables ([`Device::own`]).
            pub fn new(specs: &Specs, scenario: &Scenario, robots: usize) -> Models {
                let mut models = Models {
                    $($(#[$m])* $name: specs.$name.as_ref()
                        .map(|s| <$name::Model as Device>::new(s, scenario, robots)),)*
                };
                for (group, own) in scenario.own_specs(specs) {
                    for i in group.take_while(|&i| i < robots) {
                        models.own(i, &own);
                    }
                }
                models
            }

            /// The run's noise streams, to every declared device with noise.
            pub fn seed(&mut self, streams: noise::Streams) {
                $($(#[$m])* if let Some(n) = self.$name.as_mut().and_then(Device::noise) {
                    n.seed(streams);
                })*
            }

            /// Robot index `i`'s own tables (`specs`: the run's with its group's own keys),
            /// to every declared device that has keys of its own ([`Device::own`]).
            pub fn own(&mut self, i: usize, specs: &Specs) {
                $($(#[$m])* if let (Some(d), Some(s)) = (&mut self.$name, &specs.$name)
                    && !<$name::Model as Device>::OWN_KEYS.is_empty()
                {
                    d.own(i, s);
                })*
            }

            /// The farthest any declared device reaches.
            pub fn reach(&self) -> Reach {
                let mut r = Reach::default();
                $($(#[$m])* if let Some(d) = &self.$name {
                    let own = d.reach();
                    r.robots = r.robots.max(own.robots);
                    r.boxes = r.boxes.max(own.boxes);
                })*
                r
            }

            /// The tick about to be sensed, to every declared device and its noise.
            pub fn begin(&mut self, tick: u64, bodies: &[Body]) {
                $($(#[$m])* if let Some(d) = &mut self.$name {
                    if let Some(n) = d.noise() {
                        n.begin(tick);
                    }
                    d.begin(tick, bodies);
                })*
            }

            /// Every declared device's reading of robot `view.index`, in list order.
            pub fn sense(
                &self,
                view: &View<'_>,
                scratch: &mut Scratch,
                slots: &mut Slots,
                frame: &mut protocol::SensorFrame,
            ) {
                $($(#[$m])* if let Some(d) = &self.$name {
                    d.sense(view, &mut scratch.$name, &mut slots.$name, &mut frame.$name);
                })*
            }

            pub fn reset(&self, slots: &mut Slots) {
                $($(#[$m])* if let Some(d) = &self.$name {
                    d.reset(&mut slots.$name);
                })*
            }

            /// Whether a declared device is a medium ([`Device::MEDIUM`]).
            pub fn has_medium(&self) -> bool {
                let mut medium = false;
                $($(#[$m])* {
                    medium |= self.$name.is_some() && <$name::Model as Device>::MEDIUM;
                })*
                medium
            }

            pub fn hand_over(&self, r: usize, slots: &mut [Slots]) {
                $($(#[$m])* if let Some(d) = &self.$name {
                    d.hand_over(r, slots, |s: &mut Slots| &mut s.$name);
                })*
            }

            pub fn deliver(&self, r: usize, slots: &Slots, frame: &mut protocol::SensorFrame) {
                $($(#[$m])* if let Some(d) = &self.$name {
                    d.deliver(r, &slots.$name, &mut frame.$name);
                })*
            }

            /// Robot index `i`'s command, accepted by [`protocol::Command::check_head`]:
            /// every declared device's setting through its check, then applied.
            pub fn apply(&mut self, i: usize, cmd: &protocol::Command, issues: &mut CommandIssues) {
                $($(#[$m])* if let Some(d) = &mut self.$name {
                    if let Some(s) = cmd.$name.checked(issues) {
                        d.apply(i, &s);
                    }
                })*
            }

            pub fn stop(&mut self, i: usize) {
                $($(#[$m])* if let Some(d) = &mut self.$name {
                    d.stop(i);
                })*
            }

            pub fn digest(&self, i: usize, out: &mut Vec<u8>) {
                $($(#[$m])* if let Some(d) = &self.$name {
                    d.digest(i, out);
                })*
            }

            pub fn drive(&self) -> &[(f64, f64)] {
                $($(#[$m])* if let Some(s) = self.$name.as_ref().and_then(Device::drive) {
                    return s;
                })*
                &[]
            }

            pub fn hears(&self, a: usize, b: usize, slots: &[Slots]) -> bool {
                $($(#[$m])* if let Some(h) = self.$name.as_ref()
                    .and_then(|d| d.hears(a, b, slots, |s: &Slots| &s.$name))
                {
                    return h;
                })*
                false
            }

            pub fn reaches(
                &self,
                a: usize,
                p: &Point,
                shape: &RobotShape,
                solids: &[Solid],
                boxes: &BoxIndex,
                cylinders: &[CylinderGeom],
            ) -> bool {
                $($(#[$m])* if let Some(h) = self.$name.as_ref()
                    .and_then(|d| d.reaches(a, p, shape, solids, boxes, cylinders))
                {
                    return h;
                })*
                false
            }
        }

        /// Every device's part of one golden case and of its frames.
        #[derive(Clone, Debug, Default, PartialEq)]
        pub struct GoldenCases {
            $($(#[$m])* pub $name: <$name::Model as Device>::GoldenCase,)*
        }

        #[derive(Clone, Debug, Default, PartialEq)]
        pub struct GoldenFrames {
            $($(#[$m])* pub $name: <$name::Model as Device>::GoldenFrame,)*
        }

        golden::golden_parts!(GoldenCases, GoldenCase, $($(#[$m])* $name,)*);
        golden::golden_parts!(GoldenFrames, GoldenFrame, $($(#[$m])* $name,)*);

        impl GoldenCases {
            /// The settings of the golden cases' controller in the step that produces
            /// `tick`, on robot number `number`.
            pub fn command(number: u8, tick: u64, cmd: &mut protocol::Command) {
                $($(#[$m])* {
                    cmd.$name = <$name::Model as Device>::golden_setting(number, tick);
                })*
            }

            /// What the case's own scripts set in the step that produces `tick` on robot
            /// number `number`, over what [`GoldenCases::command`] set.
            pub fn scripted(&self, number: u8, tick: u64, cmd: &mut protocol::Command) {
                $($(#[$m])* if let Some(s) =
                    <$name::Model as Device>::golden_scripted(&self.$name, number, tick)
                {
                    cmd.$name = s;
                })*
            }

            /// The case's settings applied to the declared devices' tables.
            pub fn setup(&self, specs: &mut Specs) {
                $($(#[$m])* if let Some(spec) = &mut specs.$name {
                    <$name::Model as Device>::golden_setup(spec, &self.$name);
                })*
            }
        }

        impl GoldenFrames {
            /// Compares a frame with ARGoS's, device by device in list order; a device the
            /// scenario does not declare is not compared.
            pub fn compare(&self, specs: &Specs, frame: &protocol::SensorFrame, c: &mut Compare<'_>) {
                $($(#[$m])* if let Some(spec) = &specs.$name {
                    <$name::Model as Device>::compare(spec, &self.$name, &frame.$name, c);
                })*
            }

            /// The shipped golden files of every device that has some, in list order.
            pub fn files() -> Vec<&'static str> {
                let mut all = Vec::new();
                $($(#[$m])* all.extend_from_slice(
                    <<$name::Model as Device>::GoldenFrame as GoldenPart>::FILES,
                );)*
                all
            }

            /// The sensors the comparison reports, in report order.
            pub fn sensors() -> Vec<&'static str> {
                let mut all = Vec::new();
                $($(#[$m])* all.extend_from_slice(
                    <<$name::Model as Device>::GoldenFrame as GoldenPart>::SENSORS,
                );)*
                all
            }
        }
    };
}

protocol::for_each_device!(world_devices);

/// The keys of [`Device::OWN_KEYS`] in which device `D`'s table `robot` differs from `run`;
/// an error when another key differs, or one returns to the default a table leaves unsaid.
fn own_keys<D: Device>(key: &str, run: &D::Spec, robot: &D::Spec) -> Result<toml::Table, String> {
    let (run, robot) = (table_of(key, run)?, table_of(key, robot)?);
    let mut own = toml::Table::new();
    for (k, v) in &robot {
        if run.get(k) != Some(v) {
            if !D::OWN_KEYS.contains(&k.as_str()) {
                return Err(format!("[{key}] {k} cannot differ between robots"));
            }
            own.insert(k.clone(), v.clone());
        }
    }
    if let Some(k) = run.keys().find(|k| !robot.contains_key(*k)) {
        return Err(format!(
            "[{key}] {k}: these robots have its default, and the scenario's table another value"
        ));
    }
    Ok(own)
}

/// Device table `[key]`'s keys and values, as a file would say them.
fn table_of<S: Serialize>(key: &str, spec: &S) -> Result<toml::Table, String> {
    match toml::Value::try_from(spec) {
        Ok(toml::Value::Table(t)) => Ok(t),
        _ => Err(format!("[{key}] cannot be written as a table")),
    }
}

/// Device `D`'s table `run` with a group's own keys (`value`, the group's `devices.KEY`) over
/// it, checked; `key` is the table's name, which every refused field starts with.
fn own_table<D: Device>(
    key: &str,
    run: Option<&D::Spec>,
    value: &toml::Value,
    scenario: &Scenario,
) -> Result<D::Spec, Problem> {
    let Some(own) = value.as_table() else {
        return Err((
            key.to_string(),
            format!("must be a table of [{key}]'s keys that differ for these robots"),
        ));
    };
    let Some(run) = run else {
        return Err((
            key.to_string(),
            format!("the scenario has no [{key}] table: these robots have no such device"),
        ));
    };
    if let Some(k) = own.keys().find(|k| !D::OWN_KEYS.contains(&k.as_str())) {
        let why = if D::OWN_KEYS.is_empty() {
            format!("every robot has the same [{key}]: none of its keys differ between robots")
        } else {
            format!(
                "not a key robots may have of their own (those of [{key}] are {})",
                D::OWN_KEYS.join(", ")
            )
        };
        return Err((format!("{key}.{k}"), why));
    }
    let mut merged = table_of(key, run).map_err(|e| (key.to_string(), e))?;
    merged.extend(own.iter().map(|(k, v)| (k.clone(), v.clone())));
    let spec: D::Spec =
        serde_path_to_error::deserialize(toml::Value::Table(merged)).map_err(|e| {
            let path = e.path().to_string();
            let field = if path == "." || path.is_empty() {
                key.to_string()
            } else {
                format!("{key}.{path}")
            };
            (field, e.into_inner().message().to_string())
        })?;
    D::check(&spec, scenario).map_err(|(field, problem)| {
        let field = if field.is_empty() {
            key.to_string()
        } else {
            format!("{key}.{field}")
        };
        (field, problem)
    })?;
    Ok(spec)
}

impl Default for Specs {
    fn default() -> Self {
        Specs::implied()
    }
}
