//! The sensor frame: everything one robot senses in one tick, one reading per device.

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};
use zerocopy::FromBytes;

use crate::devices;

/// Timestamps (CLOCK_MONOTONIC, ns) that travel with a frame for latency measurement; they
/// never influence the simulation.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, FromBytes, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("chainsim::FrameTiming"))]
pub struct FrameTiming {
    pub world_publish_ns: u64,
}

macro_rules! sensor_frame {
    ($($(#[$m:meta])* $name:ident,)*) => {
        /// Everything robot `robot_id` senses at `tick`: one reading per device, in the
        /// devices' list order ([`crate::for_each_device`]). Lists are fixed arrays with a
        /// length, so the frame is one contiguous block in shared memory. A device the
        /// scenario does not declare keeps its reading's `EMPTY`.
        ///
        /// Its serde form (the host wire's) is every device's reading's own, so that a device
        /// crosses hosts with no codec of its own.
        #[repr(C)]
        #[derive(Clone, Copy, Debug, PartialEq, FromBytes, Serialize, Deserialize)]
        #[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
        #[cfg_attr(feature = "ipc", type_name("chainsim::SensorFrame"))]
        pub struct SensorFrame {
            pub tick: u64,
            pub robot_id: u32,
            #[serde(skip)]
            pub _reserved: u32,
            $($(#[$m])* pub $name: devices::$name::Reading,)*
            pub timing: FrameTiming,
        }

        impl SensorFrame {
            pub const EMPTY: SensorFrame = SensorFrame {
                tick: 0,
                robot_id: 0,
                _reserved: 0,
                $($(#[$m])* $name: <devices::$name::Reading as devices::Reading>::EMPTY,)*
                timing: FrameTiming {
                    world_publish_ns: 0,
                },
            };
        }
    };
}

crate::for_each_device!(sensor_frame);

/// Frame 0 is the world as placed, before its first step: controllers answer it with what
/// their initialisation set (what an ARGoS script sets in `init`), which acts during tick 1.
/// Every later tick is a step. Runners, latency and fault schedules tell the two apart here.
pub const INIT_TICK: u64 = 0;

/// Whether the exchange of `tick` asks the controllers for a step (every tick but
/// [`INIT_TICK`]): what latency counts and what a controller's `step` answers.
pub const fn is_step(tick: u64) -> bool {
    tick != INIT_TICK
}

impl Default for SensorFrame {
    fn default() -> Self {
        Self::EMPTY
    }
}
