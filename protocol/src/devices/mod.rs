//! The foot-bot's devices: its sensors and actuators, each a module of its own.
//!
//! As in ARGoS, a device is a sensor or an actuator (or both) with a control interface, a
//! simulator model and a Lua binding. Here that is one module in each crate that holds a part
//! of it: `protocol/src/devices/NAME.rs` (this crate: what a controller reads and sets, the
//! checks of a setting, the device's names), `world/src/devices/NAME.rs` (its scenario table,
//! model, ARGoS import and golden-case parser) and `robot-agent/src/devices/NAME.rs` (its Lua
//! table and Rust controller view). The one list of devices is [`for_each_device`]: the
//! sensor frame, the command, the devices a robot carries ([`Rig`]), the codecs, the Lua
//! dispatch, the importer's and the conformance check's device lists all come from it, so
//! that adding a device is its modules and one line there (`docs/architecture.md`).
//!
//! Every device module here provides, by convention checked through the traits below:
//! `Reading` (what the sensor delivers, `()` for an actuator alone), `Setting` (what the
//! actuator takes, `()` for a sensor alone), `Config` (what a controller knows of the device
//! before its first reading, `()` when nothing), and `NAMES`.

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;
use serde::Serialize;
use serde::de::DeserializeOwned;
use zerocopy::FromBytes;

use crate::CommandIssues;

/// A Lua number as ARGoS's C++ casts it to a byte on x86-64 (truncated to an integer, low
/// byte kept), for a message byte or an LED's colour: `set_data(2, 3.7)` sends 3.
pub fn byte_of(x: f64) -> u8 {
    x.trunc() as i64 as u8
}

/// Calls the macro `$then` with the list of devices, one entry per device, in the order in
/// which the scenario file lists their tables, the sensing pass calls their models and every
/// codec writes them. An entry may carry attributes (`#[cfg(...)]`), which the callback puts
/// on everything it generates for that device.
///
/// Every crate that holds a part of a device invokes this with a macro of its own, which
/// declares the device modules (`pub mod $name;`: the file is found beside the invoking file)
/// and generates what lists devices: struct fields, match arms, loops.
#[macro_export]
macro_rules! for_each_device {
    ($then:ident) => {
        $then! {
            proximity,
            distance_scanner,
            motor_ground,
            range_and_bearing,
            wheels,
            wheel_encoders,
            positioning,
            light,
            base_ground,
            leds,
            camera,
            generic_light,
            #[cfg(feature = "test-devices")]
            compass,
        }
    };
}

macro_rules! declare_devices {
    ($($(#[$m:meta])* $name:ident,)*) => {
        $($(#[$m])* pub mod $name;)*

        /// The devices a robot carries, in list order, and what a controller knows of each
        /// before its first reading: what the world hands every agent when it joins (in the
        /// run's control block) and every controller in process. A device the scenario does
        /// not declare is absent ([`Declared::get`] is `None`): it is neither sensed nor
        /// applied, and its Lua table does not exist.
        #[repr(C)]
        #[derive(Clone, Copy, Debug, Default, PartialEq, FromBytes)]
        #[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
        #[cfg_attr(feature = "ipc", type_name("chainsim::Rig"))]
        pub struct Rig {
            $($(#[$m])* pub $name: Declared<$name::Config>,)*
        }

        impl Rig {
            /// Every device declared, each with its config's default: for a check of a
            /// controller that cannot know the run's scenario.
            pub fn every_device() -> Rig {
                Rig {
                    $($(#[$m])* $name: Declared::new(Default::default()),)*
                }
            }

            /// The names of the devices the rig declares, in list order.
            pub fn declared(&self) -> Vec<&'static Names> {
                let mut all = Vec::new();
                $($(#[$m])* if self.$name.get().is_some() {
                    all.push(&$name::NAMES);
                })*
                all
            }
        }

        /// The scenario-file and Lua names of every device, in list order.
        pub const ALL_NAMES: &[Names] = &[$($(#[$m])* $name::NAMES,)*];
    };
}

crate::for_each_device!(declare_devices);

/// What a sensor delivers in one tick, as it lies in a [`crate::SensorFrame`]: fixed size, and
/// any bytes a valid value (it is read from shared memory another process writes).
pub trait Reading:
    Copy + Default + PartialEq + std::fmt::Debug + FromBytes + Serialize + DeserializeOwned
{
    /// Nothing sensed: a frame before the first tick, and a device the scenario does not
    /// declare.
    const EMPTY: Self;
}

/// What an actuator takes, as it lies in a [`crate::Command`]: fixed size, any bytes a valid
/// value (an agent writes it into shared memory, and the world trusts nothing of it).
pub trait Setting:
    Copy + Default + PartialEq + std::fmt::Debug + FromBytes + Serialize + DeserializeOwned
{
    /// What a robot asks before its first step.
    const IDLE: Self;

    /// The setting the world applies for this one, or `None` to keep the last one applied;
    /// every flaw is counted in `issues`. The one place that says what a valid setting is:
    /// the world applies through it, and the world server's log of bad commands asks it.
    fn checked(&self, issues: &mut CommandIssues) -> Option<Self>;
}

/// What a controller knows of a device before its first reading (where the sensors sit):
/// fixed size, any bytes a valid value.
pub trait Config: Copy + Default + PartialEq + std::fmt::Debug + FromBytes {}

impl Reading for () {
    const EMPTY: Self = ();
}

impl Setting for () {
    const IDLE: Self = ();

    fn checked(&self, _issues: &mut CommandIssues) -> Option<Self> {
        Some(())
    }
}

impl Config for () {}

/// A device's names in the files and scripts that name it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Names {
    /// The scenario table of the device (`[proximity]`): the one that declares it, or, for a
    /// device every robot has (the wheels), the one that holds its settings; `None` for a
    /// device without a table.
    pub scenario_key: Option<&'static str>,
    /// `robot.NAME` in a Lua controller.
    pub lua: &'static str,
    /// ARGoS's element in a controller's `<sensors>` and `<actuators>`, when it has one.
    pub argos_sensor: Option<&'static str>,
    pub argos_actuator: Option<&'static str>,
}

/// A device's [`Config`] as the rig holds it: whether the robot carries the device, and if
/// so what a controller knows of it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, FromBytes)]
pub struct Declared<C> {
    /// 0: absent; anything else: declared (any byte is a valid value).
    declared: u32,
    _reserved: u32,
    config: C,
}

// SAFETY: plain data (two integers and `C`), shareable whenever `C` is.
#[cfg(feature = "ipc")]
unsafe impl<C: ZeroCopySend> ZeroCopySend for Declared<C> {}

impl<C: Config> Declared<C> {
    /// A device the scenario declares, with what a controller knows of it.
    pub fn new(config: C) -> Declared<C> {
        Declared {
            declared: 1,
            _reserved: 0,
            config,
        }
    }

    /// `Some` when the robot carries the device.
    pub fn get(&self) -> Option<&C> {
        (self.declared != 0).then_some(&self.config)
    }
}

impl<C: Config> From<Option<C>> for Declared<C> {
    fn from(c: Option<C>) -> Self {
        c.map_or_else(Declared::default, Declared::new)
    }
}

/// A list of at most `N` items read into a fixed array: how a reading's lists travel. A list
/// longer than `N` is refused as it is read, before anything is stored beyond the array.
pub(crate) struct Bounded<T, const N: usize> {
    pub len: usize,
    pub items: [T; N],
}

impl<'de, T, const N: usize> serde::Deserialize<'de> for Bounded<T, N>
where
    T: serde::Deserialize<'de> + Copy + Default,
{
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Items<T, const N: usize>(std::marker::PhantomData<T>);
        impl<'de, T, const N: usize> serde::de::Visitor<'de> for Items<T, N>
        where
            T: serde::Deserialize<'de> + Copy + Default,
        {
            type Value = Bounded<T, N>;

            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(f, "a list of at most {N} entries")
            }

            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<Self::Value, A::Error> {
                let mut items = [T::default(); N];
                let mut len = 0;
                while let Some(x) = seq.next_element()? {
                    if len == N {
                        return Err(serde::de::Error::invalid_length(N + 1, &self));
                    }
                    items[len] = x;
                    len += 1;
                }
                Ok(Bounded { len, items })
            }
        }
        d.deserialize_seq(Items::<T, N>(std::marker::PhantomData))
    }
}
