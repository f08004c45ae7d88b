//! The variables a controller reports to the experiment: ARGoS's loop functions read them
//! from the controller (the study's C++ reads `robot.in_chain` from the Lua state); here they
//! travel in the command, a small fixed array of numbers whose slots the experiment names
//! when the run is set up ([`ReportNames`], handed to every controller with its parameters).
//!
//! Numbers, not codes: a Lua script's variables are Lua numbers, and every `f64` is a valid
//! value wherever the bytes come from. What a value means (a state code, a flag) is the
//! experiment's to decide, and so is what it makes of a value it does not expect.

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;
use zerocopy::FromBytes;

/// Slots of a report: as many variables as one experiment reads of each robot.
pub const REPORT_SLOTS: usize = 4;

/// The most bytes of one slot's name (UTF-8; a Lua identifier or a word of one).
pub const REPORT_NAME_BYTES: usize = 24;

/// One robot's reported variables after a controller step, slot `k` holding the variable
/// the experiment named `k` (0 when the controller has no such variable).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, FromBytes)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::Report"))]
pub struct Report {
    pub values: [f64; REPORT_SLOTS],
}

impl Report {
    pub const NONE: Report = Report {
        values: [0.0; REPORT_SLOTS],
    };

    /// Each named slot's value as `value(name)` answers (0 when it does not); slots without
    /// a name stay 0.
    pub fn answer(names: &ReportNames, mut value: impl FnMut(&str) -> Option<f64>) -> Report {
        let mut report = Report::NONE;
        for (k, name) in names.iter() {
            report.values[k] = value(name).unwrap_or(0.0);
        }
        report
    }
}

/// The names of a report's slots, as the experiment gave them: NUL-padded UTF-8, fixed size,
/// so that it travels in the controller parameters of the control block. Bytes that are not
/// a name (not UTF-8, nothing before the padding) name no slot.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, FromBytes)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::ReportNames"))]
pub struct ReportNames {
    names: [[u8; REPORT_NAME_BYTES]; REPORT_SLOTS],
}

impl Default for ReportNames {
    fn default() -> Self {
        ReportNames::NONE
    }
}

impl ReportNames {
    /// No slot named: an experiment that reads nothing of the controllers.
    pub const NONE: ReportNames = ReportNames {
        names: [[0; REPORT_NAME_BYTES]; REPORT_SLOTS],
    };

    /// `names` in slots 0, 1, ...: at most [`REPORT_SLOTS`] of them, each 1 to
    /// [`REPORT_NAME_BYTES`] bytes without NUL.
    pub fn new(names: &[&str]) -> Result<ReportNames, String> {
        if names.len() > REPORT_SLOTS {
            return Err(format!(
                "{} reported variables: at most {REPORT_SLOTS}",
                names.len()
            ));
        }
        let mut out = ReportNames::NONE;
        for (slot, name) in out.names.iter_mut().zip(names) {
            if name.is_empty() || name.len() > REPORT_NAME_BYTES || name.contains('\0') {
                return Err(format!(
                    "reported variable {name:?}: a name is 1 to {REPORT_NAME_BYTES} bytes without NUL"
                ));
            }
            slot[..name.len()].copy_from_slice(name.as_bytes());
        }
        Ok(out)
    }

    /// The named slots: (slot, name).
    pub fn iter(&self) -> impl Iterator<Item = (usize, &str)> {
        self.names.iter().enumerate().filter_map(|(k, bytes)| {
            let len = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
            match std::str::from_utf8(&bytes[..len]) {
                Ok(name) if !name.is_empty() => Some((k, name)),
                _ => None,
            }
        })
    }

    /// The slot named `name`.
    pub fn slot(&self, name: &str) -> Option<usize> {
        self.iter().find(|(_, n)| *n == name).map(|(k, _)| k)
    }
}

/// The experiment's names resolved once against one controller's variables, when the
/// controller is set up: slot `k` holds the controller's own key (`V`) for the variable named
/// `k`, so that filling a report after each step reads no name. The names it was resolved
/// from travel with it, so a runner that hands over other names is answered by name.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReportSlots<V> {
    names: ReportNames,
    variables: [Option<V>; REPORT_SLOTS],
}

impl<V: Copy> ReportSlots<V> {
    /// Each named slot's key as `variable(name)` gives it (`None`: the controller has no such
    /// variable, and the slot reads 0).
    pub fn resolve(names: &ReportNames, mut variable: impl FnMut(&str) -> Option<V>) -> Self {
        let mut variables = [None; REPORT_SLOTS];
        for (k, name) in names.iter() {
            variables[k] = variable(name);
        }
        ReportSlots {
            names: *names,
            variables,
        }
    }

    /// The names the slots were resolved from.
    pub fn names(&self) -> &ReportNames {
        &self.names
    }

    /// The report of `value` of each resolved slot's key, 0 in the others.
    pub fn answer(&self, mut value: impl FnMut(V) -> f64) -> Report {
        let mut report = Report::NONE;
        for (slot, variable) in report.values.iter_mut().zip(&self.variables) {
            if let Some(v) = *variable {
                *slot = value(v);
            }
        }
        report
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_answer_their_slots() {
        let names = ReportNames::new(&["state", "in_chain"]).unwrap();
        assert_eq!(
            names.iter().collect::<Vec<_>>(),
            vec![(0, "state"), (1, "in_chain")]
        );
        assert_eq!(names.slot("in_chain"), Some(1));
        assert_eq!(names.slot("x"), None);
        let r = Report::answer(&names, |n| (n == "in_chain").then_some(1.0));
        assert_eq!(r.values, [0.0, 1.0, 0.0, 0.0]);
        assert_eq!(ReportNames::default().iter().count(), 0);
    }

    #[test]
    fn resolved_slots_answer_as_the_names_do() {
        let names = ReportNames::new(&["state", "x", "in_chain"]).unwrap();
        let key = |n: &str| match n {
            "state" => Some(7u8),
            "in_chain" => Some(9u8),
            _ => None,
        };
        let slots = ReportSlots::resolve(&names, key);
        assert_eq!(slots.names(), &names);
        let by_key = slots.answer(f64::from);
        assert_eq!(by_key.values, [7.0, 0.0, 9.0, 0.0]);
        assert_eq!(by_key, Report::answer(&names, |n| key(n).map(f64::from)));
        assert_eq!(
            ReportSlots::resolve(&ReportNames::NONE, key).answer(f64::from),
            Report::NONE
        );
    }

    #[test]
    fn bad_names_are_refused_and_bad_bytes_name_nothing() {
        assert!(ReportNames::new(&["a", "b", "c", "d", "e"]).is_err());
        assert!(ReportNames::new(&[""]).is_err());
        assert!(ReportNames::new(&["a\0b"]).is_err());
        assert!(ReportNames::new(&[&"x".repeat(REPORT_NAME_BYTES + 1)]).is_err());
        assert!(ReportNames::new(&[&"x".repeat(REPORT_NAME_BYTES)]).is_ok());
        let mut names = ReportNames::new(&["state", "in_chain"]).unwrap();
        names.names[0][0] = 0xff;
        assert_eq!(names.iter().collect::<Vec<_>>(), vec![(1, "in_chain")]);
    }
}
