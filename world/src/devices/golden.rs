//! Each device's part of ARGoS's golden readings (`tests/data/argos-golden/*.json`): the keys
//! it reads in a case and in each robot's frame, and the comparison of a reading with
//! ARGoS's. The file's own structure (cases, robots, ticks) is `crate::sim::conformance`'s.

use serde::Deserializer;
use serde::de::DeserializeSeed;

use crate::sim::conformance::{CaseReport, Tolerances};

/// A device's part of a golden case or frame: the keys it reads (serde, so that a refusal
/// names the field), and what it must find.
pub trait GoldenPart: Default + Clone + std::fmt::Debug + PartialEq {
    /// The keys this part reads.
    const KEYS: &'static [&'static str];
    /// The sensors a frame part reports, in report order (`scanner_short`, `scanner_long`).
    const SENSORS: &'static [&'static str] = &[];
    /// The shipped golden files (`tests/data/argos-golden/`) that hold this device's cases.
    const FILES: &'static [&'static str] = &[];

    /// Reads the value of key `KEYS[k]`.
    fn read<'de, D: Deserializer<'de>>(&mut self, k: usize, d: D) -> Result<(), D::Error>;

    /// A key that must be there and was not read.
    fn missing(&self) -> Option<&'static str> {
        None
    }
}

/// No part: a device with nothing in a case or frame.
impl GoldenPart for () {
    const KEYS: &'static [&'static str] = &[];

    fn read<'de, D: Deserializer<'de>>(&mut self, _k: usize, _d: D) -> Result<(), D::Error> {
        Ok(())
    }
}

/// Reads one key's value into a part, through whatever deserializer the file is read with (so
/// that the path of an error is tracked into the part).
pub struct ReadSeed<'a, P> {
    pub part: &'a mut P,
    pub k: usize,
}

impl<'de, P: GoldenPart> DeserializeSeed<'de> for ReadSeed<'_, P> {
    type Value = ();

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        self.part.read(self.k, d)
    }
}

/// Generates, for a struct of every device's part, the reading of a key into the part that
/// has it, the check for missing keys and the list of keys.
macro_rules! golden_parts {
    ($parts:ident, $assoc:ident, $($(#[$m:meta])* $name:ident,)*) => {
        impl $parts {
            /// Reads `key`'s value into the part of the device that has the key; `false`
            /// (nothing read) when no device has it.
            pub fn read_key<'de, A: serde::de::MapAccess<'de>>(
                &mut self,
                key: &str,
                map: &mut A,
            ) -> Result<bool, A::Error> {
                $($(#[$m])* {
                    let keys = <<$name::Model as Device>::$assoc as GoldenPart>::KEYS;
                    if let Some(k) = keys.iter().position(|x| *x == key) {
                        map.next_value_seed(golden::ReadSeed { part: &mut self.$name, k })?;
                        return Ok(true);
                    }
                })*
                Ok(false)
            }

            /// A key some device must find and did not.
            pub fn missing(&self) -> Option<&'static str> {
                $($(#[$m])* if let Some(k) = GoldenPart::missing(&self.$name) {
                    return Some(k);
                })*
                None
            }

            /// Every device's keys, in list order.
            pub fn keys() -> Vec<&'static str> {
                let mut all = Vec::new();
                $($(#[$m])* all.extend_from_slice(
                    <<$name::Model as Device>::$assoc as GoldenPart>::KEYS,
                );)*
                all
            }
        }
    };
}
pub(crate) use golden_parts;

/// One robot's frame at one tick being compared: the report it goes into.
pub struct Compare<'a> {
    pub report: &'a mut CaseReport,
    pub tick: u64,
    pub robot: &'a str,
    pub tol: &'a Tolerances,
}

impl Compare<'_> {
    /// `n` more readings of `sensor` compared.
    pub fn count(&mut self, sensor: &str, n: usize) {
        self.report.stats(sensor).readings += n as u64;
    }

    /// Records the deviation of `have` from ARGoS's `want` for `sensor`'s `quantity`; the
    /// problem when it is beyond `limit` (NaN is beyond every limit).
    pub fn check(
        &mut self,
        sensor: &str,
        quantity: &str,
        want: f64,
        have: f64,
        limit: f64,
    ) -> Option<String> {
        let dev = (want - have).abs();
        self.report.worst(sensor, quantity, dev);
        (dev.is_nan() || dev > limit)
            .then(|| format!("{quantity}: ARGoS {want:.17}, ours {have:.17}"))
    }

    /// One reading (or the list, `index` `None`) outside tolerance.
    pub fn outside(&mut self, sensor: &str, index: Option<usize>, what: String) {
        let (tick, robot) = (self.tick, self.robot.to_string());
        self.report.outside(tick, &robot, sensor, index, what);
    }

    /// `problems` of reading `index`, if any.
    pub fn outside_if(&mut self, sensor: &str, index: Option<usize>, problems: Vec<String>) {
        if !problems.is_empty() {
            self.outside(sensor, index, problems.join("; "));
        }
    }

    /// Compares the lengths of ARGoS's list and ours (`what`: "sensors", "readings").
    pub fn lengths(&mut self, sensor: &str, want: usize, have: usize, what: &str) {
        self.count(sensor, want);
        if want != have {
            self.outside(
                sensor,
                None,
                format!("ARGoS lists {want} {what}, ours {have}"),
            );
        }
    }
}
