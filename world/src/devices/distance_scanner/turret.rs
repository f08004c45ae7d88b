//! The distance scanner's turret: its angle tick by tick, and the angle labels and list order
//! ARGoS gives its readings.
//!
//! Labels are computed with ARGoS's own sequence of additions and normalisations
//! (`CFootBotDistanceScannerRotZOnlySensor::UpdateRotating` and `UpdateNotRotating`), because
//! the lists are sorted by label and a label that lands on +pi instead of -pi moves a reading
//! from the end of the list to its start.

use std::f64::consts::PI;

use protocol::angle::{signed_normalize, unsigned_normalize};
use protocol::devices::distance_scanner::{self, ScannerDrive};

use super::Spec;
use crate::sim::geometry::{Heading, heading};

const HALF_PI: f64 = PI / 2.0;

/// Most rays per scanner sensor per tick: two sensors of each range share a list.
pub const MAX_RAYS: usize = distance_scanner::CAPACITY / 2;

/// Where a list entry's reading comes from: ray `k` of the list's first sensor (`k < n`) or of
/// its second (`n + k`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Slot {
    pub angle: f64,
    pub source: u8,
}

/// A list as ARGoS's `std::map<CRadians, Real>` builds it: kept sorted by angle, and an entry
/// with an angle already present replaces that entry's reading but keeps its key.
#[derive(Clone, Copy, Debug, Default)]
pub struct SortedSlots {
    pub slots: [Slot; distance_scanner::CAPACITY],
    pub len: usize,
}

impl SortedSlots {
    fn insert(&mut self, angle: f64, source: u8) {
        let mut pos = self.len;
        for (i, s) in self.slots[..self.len].iter_mut().enumerate() {
            if s.angle == angle {
                s.source = source;
                return;
            }
            if angle < s.angle {
                pos = i;
                break;
            }
        }
        if self.len == distance_scanner::CAPACITY {
            return;
        }
        self.slots.copy_within(pos..self.len, pos + 1);
        self.slots[pos] = Slot { angle, source };
        self.len += 1;
    }

    pub fn as_slice(&self) -> &[Slot] {
        &self.slots[..self.len]
    }
}

/// One turret's state and what it means for the current tick: the scenario's, which every
/// robot follows whose controller does not drive its scanner, or a robot's own.
#[derive(Clone, Debug)]
pub struct Turret {
    /// How the turret is driven, as ARGoS's entity keeps it: off, locked at an angle
    /// (unsigned-normalised), or turning at a speed; never `Scenario`.
    drive: ScannerDrive,
    /// Seconds per tick.
    dt: f64,
    /// Rays per sensor per tick when rotating (ARGoS: 6).
    per_tick: usize,
    /// The tick `last` and `rotation` describe; 0 before the first.
    tick: u64,
    /// The angle the sensor swept from, and the turret's angle now.
    last: f64,
    rotation: f64,
    /// For the current tick: ray 0 of the first short-range sensor points at `start` in the
    /// robot frame, and ray k + 1 is ray k turned by `span` (ARGoS builds the fan by repeated
    /// rotation, and so do we).
    pub start: f64,
    pub span: Heading,
    /// Rays per sensor this tick; 0 when the scanner is off.
    pub n: usize,
    /// The fan's centre relative to ray 0, and its half-width, for culling.
    pub half: Heading,
    pub half_width: f64,
    pub short: SortedSlots,
    pub long: SortedSlots,
}

impl Turret {
    /// The scenario's turret.
    pub fn new(spec: &Spec, dt: f64) -> Turret {
        let mut t = Turret {
            drive: ScannerDrive::Off,
            dt,
            per_tick: (spec.readings_per_ray as usize).clamp(1, MAX_RAYS),
            tick: 0,
            last: 0.0,
            rotation: 0.0,
            start: 0.0,
            span: Heading::identity(),
            n: 0,
            half: Heading::identity(),
            half_width: 0.0,
            short: SortedSlots::default(),
            long: SortedSlots::default(),
        };
        t.set_drive(spec.drive());
        t.rotation = t.locked_at();
        t
    }

    /// The angle a locked turret stands at; 0 otherwise.
    fn locked_at(&self) -> f64 {
        match self.drive {
            ScannerDrive::Angle(a) => a,
            _ => 0.0,
        }
    }

    /// What ARGoS's actuator does to the entity in the act phase: sets the mode, and the
    /// angle when locked. A value that is not finite counts as 0.
    fn set_drive(&mut self, drive: ScannerDrive) {
        self.drive = match drive {
            ScannerDrive::Scenario | ScannerDrive::Off => ScannerDrive::Off,
            ScannerDrive::Angle(a) => {
                let a = unsigned_normalize(finite(a));
                self.rotation = a;
                ScannerDrive::Angle(a)
            }
            ScannerDrive::Turning(w) => ScannerDrive::Turning(finite(w)),
        };
    }

    /// Brings the scenario's turret to `tick` (1 = the first sensed tick) and prepares that
    /// tick's rays and labels. Ticks normally come one after the other; any other order is
    /// replayed from the start, so the result depends on the tick alone.
    pub fn set_tick(&mut self, tick: u64) {
        if tick == self.tick && tick != 0 {
            return;
        }
        if tick < self.tick {
            self.tick = 0;
            self.last = 0.0;
            self.rotation = self.locked_at();
        }
        while self.tick < tick {
            self.advance();
        }
        self.prepare();
    }

    /// A robot's own turret, one tick on: `drive` is what its controller's last step asked
    /// for, applied before the turret turns, as ARGoS acts before it updates the entity.
    pub fn next_tick(&mut self, drive: ScannerDrive) {
        self.set_drive(drive);
        self.advance();
        self.prepare();
    }

    fn advance(&mut self) {
        self.tick += 1;
        match self.drive {
            // ARGoS's sensor keeps the angle it last swept from while the scanner is off.
            ScannerDrive::Scenario | ScannerDrive::Off => {}
            ScannerDrive::Angle(_) => self.last = self.rotation,
            ScannerDrive::Turning(w) => {
                let step = finite(w * self.dt);
                self.last = self.rotation;
                self.rotation = unsigned_normalize(self.rotation + step);
            }
        }
    }

    fn prepare(&mut self) {
        self.short = SortedSlots::default();
        self.long = SortedSlots::default();
        match self.drive {
            ScannerDrive::Scenario | ScannerDrive::Off => {
                self.n = 0;
                return;
            }
            ScannerDrive::Angle(a) => {
                self.n = 1;
                self.start = a;
                self.span = Heading::identity();
                self.half = Heading::identity();
                self.half_width = 0.0;
                let a0 = signed_normalize(a);
                let a1 = signed_normalize(a0 + HALF_PI);
                let a2 = signed_normalize(a1 + HALF_PI);
                let a3 = signed_normalize(a2 + HALF_PI);
                self.short.insert(a0, 0);
                self.long.insert(a1, 0);
                self.short.insert(a2, 1);
                self.long.insert(a3, 1);
                return;
            }
            ScannerDrive::Turning(_) => {}
        }
        let n = self.per_tick;
        self.n = n;
        let last = self.last;
        let span = unsigned_normalize(self.rotation - last) / n as f64;
        self.start = last;
        self.span = heading(span);
        let half = (n - 1) as f64 * 0.5 * span;
        self.half = heading(half);
        self.half_width = half;
        let fan = |list: &mut SortedSlots, start: f64, base: usize| {
            let mut a = signed_normalize(start);
            list.insert(a, base as u8);
            for k in 1..n {
                a = signed_normalize(a + span);
                list.insert(a, (base + k) as u8);
            }
        };
        fan(&mut self.short, last, 0);
        fan(&mut self.short, last + PI, n);
        fan(&mut self.long, last + HALF_PI, 0);
        fan(&mut self.long, last + HALF_PI + PI, n);
    }
}

/// A value that is not finite counts as 0 (the world has already refused such commands; a
/// scenario's is validated).
fn finite(v: f64) -> f64 {
    if v.is_finite() { v } else { 0.0 }
}

/// A scanner reading in cm from a hit distance in metres: -1 when the hit is not beyond
/// `min`, -2 when nothing was hit.
#[inline]
pub fn reading(hit: Option<f64>, min: f64) -> f64 {
    match hit {
        None => -2.0,
        Some(d) if d > min => d * 100.0,
        Some(_) => -1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::super::ScannerMode;
    use super::*;

    fn spec(mode: ScannerMode, value: f64) -> Spec {
        Spec {
            mode,
            value,
            short_range: 0.26,
            long_range: 1.42,
            long_min: 0.12,
            height: 0.1232,
            readings_per_ray: 6,
        }
    }

    fn angles(s: &SortedSlots) -> Vec<f64> {
        s.as_slice().iter().map(|s| s.angle).collect()
    }

    #[test]
    fn rotating_tick_one_starts_at_zero_and_wraps_at_pi() {
        let mut t = Turret::new(&spec(ScannerMode::Rpm, 2.0 * PI), 0.1);
        t.set_tick(1);
        let s = angles(&t.short);
        assert_eq!(s.len(), 12);
        assert_eq!(s[0], -3.1306264264774715);
        assert_eq!(s[5], 0.0);
        assert_eq!(s[6], 0.010966227112321508);
        assert_eq!(s[11], PI);
        // The +pi entry is sensor 2's first ray.
        assert_eq!(t.short.slots[11].source, 6);
        let l = angles(&t.long);
        assert_eq!(l[0], -HALF_PI);
        assert_eq!(l[11], 1.6256274623565037);
        t.set_tick(2);
        assert_eq!(angles(&t.short)[6], 0.06579736267392905);
        assert_eq!(angles(&t.short)[0], -3.075795290915864);
    }

    #[test]
    fn replaying_gives_the_same_tick() {
        let mut a = Turret::new(&spec(ScannerMode::Rpm, 2.0 * PI), 0.1);
        for t in 1..=200 {
            a.set_tick(t);
        }
        let mut b = Turret::new(&spec(ScannerMode::Rpm, 2.0 * PI), 0.1);
        b.set_tick(200);
        assert_eq!(angles(&a.short), angles(&b.short));
        assert_eq!(a.start, b.start);
        b.set_tick(3);
        a.set_tick(1);
        a.set_tick(2);
        a.set_tick(3);
        assert_eq!(angles(&a.long), angles(&b.long));
    }

    #[test]
    fn locked_labels() {
        let mut t = Turret::new(&spec(ScannerMode::Angle, 0.0), 0.1);
        t.set_tick(1);
        assert_eq!(angles(&t.short), vec![0.0, PI]);
        assert_eq!(angles(&t.long), vec![-HALF_PI, HALF_PI]);
        let mut t = Turret::new(&spec(ScannerMode::Angle, HALF_PI), 0.1);
        t.set_tick(1);
        assert_eq!(angles(&t.short), vec![-HALF_PI, HALF_PI]);
        // Sensor 1 (a + pi/2) lands on +pi; sensor 3 on 0.
        assert_eq!(angles(&t.long), vec![0.0, PI]);
        assert_eq!(t.long.slots[1].source, 0);
    }

    #[test]
    fn a_stopped_turret_collapses_equal_labels() {
        let mut t = Turret::new(&spec(ScannerMode::Rpm, 0.0), 0.1);
        t.set_tick(1);
        assert_eq!(t.short.len, 2);
        // The last ray inserted under a label is the one read.
        assert_eq!(t.short.slots[0].source, 5);
    }

    #[test]
    fn readings() {
        assert_eq!(reading(None, 0.12), -2.0);
        assert_eq!(reading(Some(0.05), 0.12), -1.0);
        assert_eq!(reading(Some(0.12), 0.12), -1.0);
        assert_eq!(reading(Some(0.5), 0.12), 50.0);
    }
}
