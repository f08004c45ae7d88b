//! Every size limit on what the world reads: scenario files, the scenario's counts and extents,
//! and traces.
//!
//! Each of these numbers decides how much memory or time some input can make the simulator
//! spend, so each is checked (by scenario validation or the trace reader) before anything of
//! that size is allocated, and refused with an error naming the file, the field and the value.
//! The values are generous: the study's arena uses a small fraction of each, and `launch bench`
//! at constant density (the arena scaled by sqrt(N / 50)) stays far inside them up to thousands
//! of robots.

/// Largest scenario text accepted, in bytes (files, standard input, a trace's header): the
/// study's scenario is under 5 KiB.
pub const MAX_SCENARIO_BYTES: usize = 1 << 20;

/// Smallest wheel base (`robots.wheel_base`), in metres: the turn rate is the wheels'
/// difference over the base, so a base near zero would turn a robot by a non-finite angle in
/// one tick. The foot-bot's is 0.14 m.
pub const MIN_WHEEL_BASE_M: f64 = 1e-3;

/// Most dynamics2d engine steps per tick (`motion.iterations`): each robot's move keeps a
/// pose per step and a contact check walks them, so the count bounds a tick's work and
/// memory. ARGoS's default is 10.
pub const MAX_MOTION_ITERATIONS: u32 = 1000;

/// Most robots a scenario (`robots.count`) or a trace header may have, which is what the
/// in-process runner holds: there every robot costs only memory, about 10 KiB of peak resident
/// memory at constant density (docs/performance.md, 123 MiB at 10,000 robots, 1 GiB at
/// 100,000), so 200,000 robots stay near 2 GiB and a typo such as `--robots 4000000000` is
/// refused before it allocates. A distributed run holds fewer, [`MAX_AGENT_ROBOTS`].
pub const MAX_ROBOTS: u32 = 200_000;

/// Most robots of a run with one agent process per robot (`--transport shm`, `--hosts`): each
/// is a process, about ten open files in the world server and two iceoryx2 services
/// (docs/limits.md has what 1,000 agents on one host cost). Below
/// `protocol::ipc::control::MAX_ROBOTS`, the 65,535 robots a run's control block can hold.
pub const MAX_AGENT_ROBOTS: u32 = 10_000;

/// Every coordinate of `arena.min` and `arena.max` must lie within this many metres of the
/// origin, so an arena side is at most twice this. The study's arena is 10 m wide; `launch
/// bench` at constant density gives 10,000 robots an arena about 141 m wide.
pub const MAX_ARENA_COORDINATE_M: f64 = 1000.0;

/// Largest extent of a box (`arena.boxes[i].size`), in metres: a box may span the largest arena,
/// no more.
pub const MAX_BOX_SIZE_M: f64 = 2.0 * MAX_ARENA_COORDINATE_M;

/// Most boxes (`arena.boxes`): every ray and line of sight is tested against the boxes near
/// it, and scenario validation samples the placement region against every box.
pub const MAX_BOXES: usize = 1024;

/// Most cylinders (`arena.cylinders`): each robot's sensing and each move look at every
/// cylinder, and scenario validation samples the placement region against every one.
pub const MAX_CYLINDERS: usize = 1024;

/// Light entities: the light sensor looks at every one from every robot each tick.
pub const MAX_LIGHTS: usize = 256;

/// Most painted floor rectangles (`floor.rects`): every ground reading looks through them.
pub const MAX_FLOOR_RECTS: usize = 1024;

/// Most pixels of a floor image (`floor.image`), read from its header before any pixel is
/// decoded: the world keeps 4 bytes a pixel, so 256 MiB at most. A 10 m arena at ARGoS's
/// usual 100 pixels per metre has 1 million.
pub const MAX_FLOOR_IMAGE_PIXELS: u64 = 64 << 20;

/// Most targets (`targets`): every robot is checked against every target each tick.
pub const MAX_TARGETS: usize = 256;

/// Most draws per robot at placement (`robots.placement_attempts`; the study uses 1,000): the
/// time a scenario with too little room takes to be refused.
pub const MAX_PLACEMENT_ATTEMPTS: u32 = 100_000;

/// Largest header record of a trace (JSON, the scenario's TOML inside it).
pub const MAX_TRACE_HEADER_BYTES: u32 = 16 << 20;

/// Largest frame record of a trace: [`MAX_ROBOTS`] robots take 6.8 MB of it (34 bytes each),
/// the rest is room for chain links.
pub const MAX_TRACE_FRAME_BYTES: u32 = 256 << 20;

/// Most robot records, chain links and target flags, over all frames, that a whole trace read
/// into memory (`Trace::open`, what `launch snapshot` and `launch replay` use) may hold: about
/// 50 bytes each, so under a gigabyte. A 50-robot run of 40,000 ticks recorded every tick
/// holds 2 million; frames of tiny compressed size could otherwise claim memory without end.
pub const MAX_TRACE_ENTRIES: u64 = 1 << 24;

#[cfg(feature = "server")]
const _: () = assert!(MAX_AGENT_ROBOTS <= protocol::ipc::control::MAX_ROBOTS);
const _: () = assert!(MAX_AGENT_ROBOTS <= MAX_ROBOTS);
