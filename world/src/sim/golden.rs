//! The layout of ARGoS's golden files (`tests/data/argos-golden/`), the one home of what both
//! readers share: the study's files, whose cases share the landmarks arena
//! ([`crate::sim::conformance`]), and the files whose cases bring their own arena
//! ([`crate::sim::golden_arena`]). Here: what one robot read at one tick ([`GoldenFrame`]),
//! the one visitor that reads it in either layout ([`Framed`]), a tick of readings
//! ([`RawTick`]), and the refusal of a key nobody expects.
//!
//! Each device reads its own part of a frame (`crate::devices::golden`); a layout adds only
//! the frame's own keys ([`FrameLayout`]).
//!
//! One convention for what the files hold and nobody reads: unknown keys are refused
//! (`deny_unknown_fields`, or a visitor's refusal naming every key it expects), and a key that
//! nothing reads is declared as a field `_key` renamed to the key, of type `IgnoredAny`: read
//! past, never kept, so that no reader needs `allow(dead_code)`.

use std::collections::BTreeMap;
use std::fmt;
use std::marker::PhantomData;

use serde::Deserialize;
use serde::de::{self, Deserializer, IgnoredAny, MapAccess, Visitor};

use crate::devices::GoldenFrames;

/// What one robot read at one tick.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GoldenFrame {
    /// x, y (m), yaw (deg).
    pub pose: Option<[f64; 3]>,
    /// The robot's number as ARGoS's controller saw it, when the file says it.
    pub numeric_id: Option<u64>,
    /// Every device's part, as ARGoS read it.
    pub devices: GoldenFrames,
}

/// How a layout's frame differs from the other's: the keys it has besides the devices' parts,
/// and whether every device's part must be there.
pub trait FrameLayout {
    /// The frame's own keys, which [`Self::read_own`] reads.
    const OWN_KEYS: &'static [&'static str];
    /// Every device's part is in every frame (the study's files); otherwise only the parts of
    /// the devices the case's controller declares are.
    const EVERY_PART: bool;

    /// Reads the value of `key` into `frame` when it is one of [`Self::OWN_KEYS`]; `false`
    /// for any other key.
    fn read_own<'de, A: MapAccess<'de>>(
        key: &str,
        map: &mut A,
        frame: &mut GoldenFrame,
    ) -> Result<bool, A::Error>;
}

/// The study's files: a frame echoes the robot's pose (ARGoS's positioning sensor) and may
/// say its number, and holds ARGoS's base ground sensor, which the world does not simulate.
pub enum SharedArena {}

/// The echo of the pose a robot stood at (ARGoS's positioning sensor).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseEcho {
    x: f64,
    y: f64,
    yaw_deg: f64,
    #[serde(default, rename = "z")]
    _z: Option<IgnoredAny>,
    #[serde(default, rename = "quat_wxyz")]
    _quat_wxyz: Option<IgnoredAny>,
}

impl FrameLayout for SharedArena {
    const OWN_KEYS: &'static [&'static str] = &["pose_echo", "base_ground", "numeric_id"];
    const EVERY_PART: bool = true;

    fn read_own<'de, A: MapAccess<'de>>(
        key: &str,
        map: &mut A,
        frame: &mut GoldenFrame,
    ) -> Result<bool, A::Error> {
        match key {
            "pose_echo" => {
                let p: PoseEcho = map.next_value()?;
                frame.pose = Some([p.x, p.y, p.yaw_deg]);
            }
            "numeric_id" => frame.numeric_id = Some(map.next_value()?),
            "base_ground" => {
                map.next_value::<Vec<IgnoredAny>>()?;
            }
            _ => return Ok(false),
        }
        Ok(true)
    }
}

/// The files whose cases bring their own arena: a frame is its devices' parts alone (`pose`,
/// `wheels`, ...), those of the devices the controller declares.
pub enum OwnArena {}

impl FrameLayout for OwnArena {
    const OWN_KEYS: &'static [&'static str] = &[];
    const EVERY_PART: bool = false;

    fn read_own<'de, A: MapAccess<'de>>(
        _key: &str,
        _map: &mut A,
        _frame: &mut GoldenFrame,
    ) -> Result<bool, A::Error> {
        Ok(false)
    }
}

/// A robot's frame as layout `L` has it: `L`'s own keys, then every device's part.
pub struct Framed<L>(pub GoldenFrame, pub PhantomData<L>);

impl<'de, L: FrameLayout> Deserialize<'de> for Framed<L> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Framed<L>, D::Error> {
        struct V<L>(PhantomData<L>);
        impl<'de, L: FrameLayout> Visitor<'de> for V<L> {
            type Value = Framed<L>;

            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a robot's readings")
            }

            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Framed<L>, A::Error> {
                let mut frame = GoldenFrame::default();
                while let Some(key) = map.next_key::<String>()? {
                    if !L::read_own(&key, &mut map, &mut frame)?
                        && !frame.devices.read_key(&key, &mut map)?
                    {
                        return Err(unknown(&key, expected(L::OWN_KEYS, GoldenFrames::keys())));
                    }
                }
                if L::EVERY_PART
                    && let Some(k) = frame.devices.missing()
                {
                    return Err(de::Error::missing_field(k));
                }
                Ok(Framed(frame, PhantomData))
            }
        }
        d.deserialize_map(V(PhantomData))
    }
}

/// One tick of a case's readings: each robot's frame, by robot id.
#[derive(Deserialize)]
#[serde(deny_unknown_fields, bound(deserialize = ""))]
pub struct RawTick<L: FrameLayout> {
    pub tick: u64,
    pub robots: BTreeMap<String, Framed<L>>,
}

/// The keys an object may have: its own, then every device's, in alphabetical order.
pub fn expected(own: &[&'static str], devices: Vec<&'static str>) -> String {
    let mut all: Vec<&str> = own.iter().copied().chain(devices).collect();
    all.sort_unstable();
    all.join(", ")
}

/// The refusal of `key`, naming the keys `expected` lists.
pub fn unknown<E: de::Error>(key: &str, expected: String) -> E {
    E::custom(format!("unknown field `{key}`, expected one of {expected}"))
}
