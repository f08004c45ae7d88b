//! The sensor frame: everything one robot senses in one tick.

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;

pub const PROXIMITY_SENSORS: usize = 24;
pub const GROUND_SENSORS: usize = 4;
/// Readings per range class (short or long) per tick: 2 rays x 6 sub-steps when rotating.
pub const SCANNER_CAPACITY: usize = 12;
/// Messages a frame can carry; more are counted in `rab_overflow` and dropped.
pub const RAB_CAPACITY: usize = 64;
pub const RAB_PAYLOAD_BYTES: usize = 10;

/// One infrared proximity reading, as ARGoS delivers it: value in [0, 1], angle in the robot
/// frame (rad, counter-clockwise, 0 = front).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::ProximityReading"))]
pub struct ProximityReading {
    pub value: f64,
    pub angle: f64,
}

/// One distance-scanner reading: distance in cm from the body surface, -1 (long range, too
/// close) or -2 (no hit); angle in the robot frame in [-pi, pi].
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::ScanReading"))]
pub struct ScanReading {
    pub angle: f64,
    pub distance_cm: f64,
}

/// One received range-and-bearing message.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::RabReading"))]
pub struct RabReading {
    /// Centre-to-centre distance in cm.
    pub range_cm: f64,
    /// Horizontal bearing of the sender in the receiver's frame, in [-pi, pi].
    pub bearing: f64,
    pub data: [u8; RAB_PAYLOAD_BYTES],
    pub _reserved: [u8; 6],
}

/// Timestamps (CLOCK_MONOTONIC, ns) that travel with a frame for latency measurement; they
/// never influence the simulation.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::FrameTiming"))]
pub struct FrameTiming {
    pub world_publish_ns: u64,
}

/// Everything robot `robot_id` senses at `tick`. Lists are fixed arrays with a length, so the
/// frame is one contiguous block in shared memory.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::SensorFrame"))]
pub struct SensorFrame {
    pub tick: u64,
    pub robot_id: u32,
    pub scanner_short_len: u32,
    pub scanner_long_len: u32,
    pub rab_len: u32,
    /// Messages that arrived but did not fit in `rab`.
    pub rab_overflow: u32,
    pub _reserved: u32,
    pub proximity: [ProximityReading; PROXIMITY_SENSORS],
    /// Motor ground sensors 1..4: front-left, back-left, back-right, front-right.
    pub ground: [f64; GROUND_SENSORS],
    /// Sorted by ascending angle, as ARGoS delivers them.
    pub scanner_short: [ScanReading; SCANNER_CAPACITY],
    pub scanner_long: [ScanReading; SCANNER_CAPACITY],
    /// In sender order (the world's robot order), as ARGoS delivers them.
    pub rab: [RabReading; RAB_CAPACITY],
    pub timing: FrameTiming,
}

impl SensorFrame {
    pub const EMPTY: SensorFrame = SensorFrame {
        tick: 0,
        robot_id: 0,
        scanner_short_len: 0,
        scanner_long_len: 0,
        rab_len: 0,
        rab_overflow: 0,
        _reserved: 0,
        proximity: [ProximityReading {
            value: 0.0,
            angle: 0.0,
        }; PROXIMITY_SENSORS],
        ground: [1.0; GROUND_SENSORS],
        scanner_short: [ScanReading {
            angle: 0.0,
            distance_cm: 0.0,
        }; SCANNER_CAPACITY],
        scanner_long: [ScanReading {
            angle: 0.0,
            distance_cm: 0.0,
        }; SCANNER_CAPACITY],
        rab: [RabReading {
            range_cm: 0.0,
            bearing: 0.0,
            data: [0; RAB_PAYLOAD_BYTES],
            _reserved: [0; 6],
        }; RAB_CAPACITY],
        timing: FrameTiming {
            world_publish_ns: 0,
        },
    };

    pub fn scanner_short(&self) -> &[ScanReading] {
        &self.scanner_short[..(self.scanner_short_len as usize).min(SCANNER_CAPACITY)]
    }

    pub fn scanner_long(&self) -> &[ScanReading] {
        &self.scanner_long[..(self.scanner_long_len as usize).min(SCANNER_CAPACITY)]
    }

    pub fn rab(&self) -> &[RabReading] {
        &self.rab[..(self.rab_len as usize).min(RAB_CAPACITY)]
    }

    /// Appends a message, or counts it as overflow when the frame is full.
    pub fn push_rab(&mut self, reading: RabReading) {
        let len = self.rab_len as usize;
        if len < RAB_CAPACITY {
            self.rab[len] = reading;
            self.rab_len += 1;
        } else {
            self.rab_overflow += 1;
        }
    }

    pub fn clear_rab(&mut self) {
        self.rab_len = 0;
        self.rab_overflow = 0;
    }
}

impl Default for SensorFrame {
    fn default() -> Self {
        Self::EMPTY
    }
}
