//! The run's control block: the lockstep's wake-ups and the join handshake, in one small
//! `MAP_SHARED` file `/dev/shm/chainsim_<run>.control` that the world creates and every agent
//! maps.
//!
//! Why not iceoryx2 events: an iceoryx2 `notify()` costs one syscall per listener, so waking
//! 50 agents took about 0.6 ms and the lockstep topped out near 2,000 ticks/s on two cores
//! (see `docs/transport.md`). A futex word wakes every waiter with one `FUTEX_WAKE`, and a
//! shared arrival counter lets only the last agent wake the world: that doubled the rate in the
//! measurements. Frames and commands still travel over iceoryx2; only the wake-ups are here.
//!
//! The protocol, per tick `t` with `n` live robots:
//! 1. the world arms the counter ([`ControlBlock::arm`]: tick `t`, `n` expected, 0 arrived),
//!    publishes every live robot's frame, then rings the doorbell ([`ControlBlock::ring`]);
//! 2. an agent reads the doorbell value *before* it drains its subscriber, and sleeps on that
//!    value with a timeout ([`ControlBlock::wait_doorbell`]), so no ring is ever lost;
//! 3. an agent publishes its command first and only then counts itself in
//!    ([`ControlBlock::arrive`]), so a complete count means every command is there. The one
//!    that completes the count wakes the world; an arrival for a tick the world gave up on is
//!    not counted;
//! 4. the world trusts the per-robot `arrived` tick, not the count alone, so an agent that
//!    counted itself twice cannot end a tick early: the count only decides who wakes the world.
//!
//! Doorbell groups (protocol version 3): robots are grouped by id, `bell_group` to a group, and
//! each group has its own futex word ([`BELLS`] of them, group `k` on word `k % BELLS`), on
//! which its agents sleep for their frames. The world can then wake one group as soon as that
//! group's frames are out ([`ControlBlock::ring_robots`]), while it still senses the rest: the
//! agents of the first groups answer on the other core instead of that core idling through the
//! world's step. Separate words also keep each wake-up's walk of the kernel's waiter list to
//! the group itself, where one shared word made every ring walk all the agents.
//! [`ControlBlock::ring`] rings the main doorbell and every group.
//!
//! Every wait is a futex wait with a timeout; no process spins. The world holds an exclusive
//! `flock` on the file for its whole life, which gives agents a liveness check that works
//! whether or not the world is their parent, and even when it is a zombie.
//!
//! The first part of the header and of every slot is frozen across protocol versions, so that
//! an agent of another version can still read the world's version and be refused with a
//! message instead of misreading memory.

use std::cell::UnsafeCell;
use std::fs::{File, OpenOptions};
use std::io;
use std::os::fd::AsRawFd;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::time::Duration;

use crate::{ControllerParams, ControllerSnapshot, PROTOCOL_VERSION};

/// "CHSIMCB1": marks an initialised control block; written last by the world.
pub const MAGIC: u64 = 0x4348_5349_4d43_4231;
/// Room for a refusal's text.
pub const REASON_BYTES: usize = 112;
/// Robots per doorbell group unless the world says otherwise: small enough that the first
/// agents start early, large enough that ringing costs a handful of syscalls per tick.
pub const DEFAULT_BELL_GROUP: u32 = 4;
/// Group doorbells in the control block.
pub const BELLS: usize = 32;
/// The arrival counter holds the expected count in 16 bits.
pub const MAX_ROBOTS: u32 = u16::MAX as u32;

/// The run's phase, as agents see it.
pub mod phase {
    /// Agents may join; no frame yet.
    pub const JOINING: u32 = 1;
    pub const RUNNING: u32 = 2;
    /// The world finished the run: agents exit.
    pub const ENDED: u32 = 3;
    /// The world gave up (error, panic or signal): agents exit.
    pub const ABORTED: u32 = 4;
}

/// A join slot's state.
pub mod join {
    /// Free for an agent to claim.
    pub const EMPTY: u32 = 0;
    /// Claimed by an agent that waits for the world's answer.
    pub const REQUESTED: u32 = 1;
    pub const ACCEPTED: u32 = 2;
    /// The world refused the agent; the reason is in the slot.
    pub const REFUSED: u32 = 3;
}

#[repr(C, align(64))]
struct CacheLine<T>(T);

/// Written once by the world before it publishes [`MAGIC`]; read-only afterwards.
#[repr(C)]
struct Header {
    // Frozen across protocol versions.
    magic: AtomicU64,
    protocol_version: u32,
    robots: u32,
    slots_offset: u32,
    slot_size: u32,
    world_pid: u32,
    /// Protocol version 3: robots per doorbell group (see [`ControlBlock::ring_robots`]).
    bell_group: u32,
    run_id: [u8; 64],
    // Protocol version 2.
    run_seed: u64,
    params: ControllerParams,
}

#[repr(C)]
struct Block {
    header: Header,
    /// World to agents: bumped after every tick's frames, every join answer and the end.
    doorbell: CacheLine<AtomicU32>,
    phase: CacheLine<AtomicU32>,
    /// Tick (low 32 bits) | expected (16 bits) | arrivals (16 bits).
    collect: CacheLine<AtomicU64>,
    /// Agents to world: bumped by the last arrival of a tick and by every join request.
    world_bell: CacheLine<AtomicU32>,
    /// Protocol version 3: world to one doorbell group, bumped when its frames are out.
    bells: [CacheLine<AtomicU32>; BELLS],
}

/// One robot's slot. Each on its own cache lines, since its agent writes it every tick.
#[repr(C, align(64))]
struct Slot {
    // Frozen across protocol versions.
    join: AtomicU32,
    agent_protocol: AtomicU32,
    agent_pid: AtomicU32,
    _reserved: u32,
    /// Written by the world before it stores [`join::REFUSED`].
    reason: UnsafeCell<[u8; REASON_BYTES]>,
    // Protocol version 2.
    /// The tick of the last frame this robot's agent answered and counted itself in for.
    arrived: AtomicU64,
    /// For a restarted agent (issue 5): the tick and snapshot to resume from; tick 0 means
    /// "start fresh".
    resume_tick: AtomicU64,
    resume: UnsafeCell<ControllerSnapshot>,
}

const fn slots_offset() -> usize {
    std::mem::size_of::<Block>().next_multiple_of(64)
}

fn pack(tick: u64, expected: u32, arrivals: u32) -> u64 {
    ((tick & 0xffff_ffff) << 32) | ((expected as u64 & 0xffff) << 16) | (arrivals as u64 & 0xffff)
}

fn unpack(c: u64) -> (u32, u32, u32) {
    (
        (c >> 32) as u32,
        ((c >> 16) & 0xffff) as u32,
        (c & 0xffff) as u32,
    )
}

/// What a futex wait ended with. Callers re-check their condition after each of them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wake {
    /// Woken, or the word had already changed.
    Changed,
    TimedOut,
    Interrupted,
}

/// One `futex(2)` call on a word in shared memory (no `FUTEX_PRIVATE_FLAG`: other processes
/// wake it).
fn futex(word: &AtomicU32, op: i32, val: u32, timeout: Option<&libc::timespec>, bits: u32) -> i64 {
    // SAFETY: the word is a live AtomicU32 in a mapping that outlives the call; the kernel
    // only reads it and the timespec, which outlives the call too.
    unsafe {
        libc::syscall(
            libc::SYS_futex,
            word.as_ptr(),
            op,
            val,
            timeout.map_or(std::ptr::null(), |t| t as *const libc::timespec),
            std::ptr::null::<u32>(),
            bits,
        )
    }
}

fn wait_outcome(r: i64) -> Wake {
    if r == 0 {
        return Wake::Changed;
    }
    match io::Error::last_os_error().raw_os_error() {
        Some(libc::ETIMEDOUT) => Wake::TimedOut,
        Some(libc::EINTR) => Wake::Interrupted,
        _ => Wake::Changed,
    }
}

/// `FUTEX_WAIT`: sleeps while the word holds `seen`, for at most `timeout`. Returns at once
/// when the word no longer holds `seen`.
pub fn futex_wait(word: &AtomicU32, seen: u32, timeout: Duration) -> Wake {
    let ts = libc::timespec {
        tv_sec: timeout.as_secs() as libc::time_t,
        tv_nsec: timeout.subsec_nanos() as libc::c_long,
    };
    wait_outcome(futex(word, libc::FUTEX_WAIT, seen, Some(&ts), 0))
}

/// `FUTEX_WAKE` for up to `n` waiters of `word`.
pub fn futex_wake(word: &AtomicU32, n: i32) {
    futex(word, libc::FUTEX_WAKE, n as u32, None, 0);
}

/// How an agent's arrival was taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arrival {
    /// Counted; others are still missing.
    Counted,
    /// Counted as the last one: this agent woke the world.
    Last,
    /// The count was already complete (a double count somewhere): the world was woken anyway,
    /// so that it re-checks the slots.
    Surplus,
    /// The world no longer waits for this tick.
    Stale,
}

/// Why a control block could not be opened.
#[derive(Debug)]
pub enum OpenError {
    /// No file, or not initialised yet: the world is not (yet) serving this run.
    NotReady,
    Io(io::Error),
    /// A file that is not a control block, or a truncated one.
    Corrupt(String),
}

impl std::fmt::Display for OpenError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OpenError::NotReady => write!(f, "no world serves this run (yet)"),
            OpenError::Io(e) => write!(f, "{e}"),
            OpenError::Corrupt(s) => write!(f, "{s}"),
        }
    }
}

impl std::error::Error for OpenError {}

/// A mapped control block: the world's (which owns the file and removes it when dropped) or an
/// agent's.
pub struct ControlBlock {
    ptr: *mut u8,
    len: usize,
    file: File,
    path: PathBuf,
    owner: bool,
    robots: u32,
}

// SAFETY: every field another process may change is an atomic; the rest is written once
// before MAGIC is published. The mapping stays valid for the value's lifetime.
unsafe impl Send for ControlBlock {}
// SAFETY: as for Send: shared access goes through atomics or read-only fields, and the
// non-atomic slot fields are written under the join protocol's Release/Acquire ordering.
unsafe impl Sync for ControlBlock {}

fn lock(file: &File, how: libc::c_int) -> io::Result<()> {
    // SAFETY: flock on an fd we own.
    if unsafe { libc::flock(file.as_raw_fd(), how) } == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

fn map(file: &File, len: usize) -> io::Result<*mut u8> {
    // SAFETY: a fresh shared mapping of a file we hold open; checked for failure.
    let ptr = unsafe {
        libc::mmap(
            std::ptr::null_mut(),
            len,
            libc::PROT_READ | libc::PROT_WRITE,
            libc::MAP_SHARED,
            file.as_raw_fd(),
            0,
        )
    };
    if ptr == libc::MAP_FAILED {
        Err(io::Error::last_os_error())
    } else {
        Ok(ptr as *mut u8)
    }
}

impl ControlBlock {
    /// The world's side: creates the run's control block, replacing a stale one left by a
    /// crashed world of the same run id, and refusing when a live world already serves it.
    /// The file appears under its final name only once it is initialised and locked.
    pub fn create(
        path: &Path,
        run: &str,
        robots: u32,
        run_seed: u64,
        params: &ControllerParams,
    ) -> io::Result<ControlBlock> {
        Self::create_grouped(path, run, robots, run_seed, params, DEFAULT_BELL_GROUP)
    }

    /// As [`Self::create`], with `bell_group` robots per doorbell group (at least 1).
    pub fn create_grouped(
        path: &Path,
        run: &str,
        robots: u32,
        run_seed: u64,
        params: &ControllerParams,
        bell_group: u32,
    ) -> io::Result<ControlBlock> {
        if robots > MAX_ROBOTS {
            return Err(io::Error::other(format!(
                "{robots} robots: the control block holds at most {MAX_ROBOTS}"
            )));
        }
        Self::remove_stale(path)?;
        let len = slots_offset() + robots as usize * std::mem::size_of::<Slot>();
        let tmp = path.with_extension("control-new");
        let _ = std::fs::remove_file(&tmp);
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create_new(true)
            .mode(0o600)
            .open(&tmp)?;
        file.set_len(len as u64)?;
        lock(&file, libc::LOCK_EX | libc::LOCK_NB)?;
        let ptr = match map(&file, len) {
            Ok(p) => p,
            Err(e) => {
                let _ = std::fs::remove_file(&tmp);
                return Err(e);
            }
        };
        // Owner of the temporary name until the rename: an error on the way removes it.
        let mut cb = ControlBlock {
            ptr,
            len,
            file,
            path: tmp.clone(),
            owner: true,
            robots,
        };
        // SAFETY: the mapping is fresh, zeroed by ftruncate, and nobody else has it yet.
        unsafe {
            let h = &mut (*cb.block_mut()).header;
            h.protocol_version = PROTOCOL_VERSION;
            h.robots = robots;
            h.slots_offset = slots_offset() as u32;
            h.slot_size = std::mem::size_of::<Slot>() as u32;
            h.world_pid = std::process::id();
            h.bell_group = bell_group.max(1);
            let id = run.as_bytes();
            h.run_id[..id.len().min(63)].copy_from_slice(&id[..id.len().min(63)]);
            h.run_seed = run_seed;
            h.params = *params;
        }
        cb.block().phase.0.store(phase::JOINING, Ordering::Relaxed);
        cb.block().collect.0.store(pack(0, 0, 0), Ordering::Relaxed);
        for i in 0..robots as usize {
            cb.slot(i).arrived.store(u64::MAX, Ordering::Relaxed);
        }
        cb.block().header.magic.store(MAGIC, Ordering::Release);
        std::fs::rename(&tmp, path)?;
        cb.path = path.to_path_buf();
        Ok(cb)
    }

    /// Removes the control block at `path` if no live world holds it (a crashed run's).
    /// Returns whether one was removed; errors when a live world holds it.
    pub fn remove_stale(path: &Path) -> io::Result<bool> {
        let file = match OpenOptions::new().read(true).write(true).open(path) {
            Ok(f) => f,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(false),
            Err(e) => return Err(e),
        };
        match lock(&file, libc::LOCK_EX | libc::LOCK_NB) {
            Ok(()) => {
                std::fs::remove_file(path)?;
                Ok(true)
            }
            Err(e) if e.raw_os_error() == Some(libc::EWOULDBLOCK) => Err(io::Error::new(
                io::ErrorKind::AddrInUse,
                format!("a live world already serves {}", path.display()),
            )),
            Err(e) => Err(e),
        }
    }

    /// An agent's side: maps the world's control block. Only the frozen fields are checked
    /// here, so that a caller of another protocol version can still ask to join and be told
    /// why it is refused.
    pub fn open(path: &Path) -> Result<ControlBlock, OpenError> {
        let file = match OpenOptions::new().read(true).write(true).open(path) {
            Ok(f) => f,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Err(OpenError::NotReady),
            Err(e) => return Err(OpenError::Io(e)),
        };
        let len = file.metadata().map_err(OpenError::Io)?.len() as usize;
        let frozen = std::mem::offset_of!(Header, run_seed);
        if len < frozen {
            return Err(OpenError::Corrupt(format!(
                "{} is too short for a control block",
                path.display()
            )));
        }
        let ptr = map(&file, len).map_err(OpenError::Io)?;
        let mut cb = ControlBlock {
            ptr,
            len,
            file,
            path: path.to_path_buf(),
            owner: false,
            robots: 0,
        };
        // SAFETY: at least the frozen header is mapped; magic is atomic and the other frozen
        // fields are written before it is published.
        let h = unsafe { &(*(ptr as *const Block)).header };
        if h.magic.load(Ordering::Acquire) != MAGIC {
            return Err(OpenError::Corrupt(format!(
                "{} is not a chainsim control block",
                path.display()
            )));
        }
        let need = h.slots_offset as usize + h.robots as usize * h.slot_size as usize;
        if len < need || (h.slot_size as usize) < std::mem::offset_of!(Slot, arrived) {
            return Err(OpenError::Corrupt(format!(
                "{} is truncated ({len} of {need} bytes)",
                path.display()
            )));
        }
        cb.robots = h.robots;
        Ok(cb)
    }

    fn block(&self) -> &Block {
        // SAFETY: the mapping is at least a Block long whenever the versions agree; callers
        // of version-specific accessors are behind `compatible()` (agents check it at join).
        unsafe { &*(self.ptr as *const Block) }
    }

    fn block_mut(&self) -> *mut Block {
        self.ptr as *mut Block
    }

    fn header(&self) -> &Header {
        &self.block().header
    }

    fn slot(&self, index: usize) -> &Slot {
        assert!(
            index < self.robots as usize,
            "robot index {index} out of range"
        );
        let h = self.header();
        let off = h.slots_offset as usize + index * h.slot_size as usize;
        // SAFETY: bounds checked against the mapped length at open/create.
        unsafe { &*(self.ptr.add(off) as *const Slot) }
    }

    /// Whether this block's layout is the one this build speaks.
    pub fn compatible(&self) -> bool {
        self.world_protocol() == PROTOCOL_VERSION
            && self.header().slot_size as usize == std::mem::size_of::<Slot>()
            && self.len >= slots_offset() + self.robots as usize * std::mem::size_of::<Slot>()
    }

    pub fn world_protocol(&self) -> u32 {
        self.header().protocol_version
    }

    pub fn robots(&self) -> u32 {
        self.robots
    }

    pub fn world_pid(&self) -> u32 {
        self.header().world_pid
    }

    pub fn run_id(&self) -> String {
        let raw = &self.header().run_id;
        let end = raw.iter().position(|&b| b == 0).unwrap_or(raw.len());
        String::from_utf8_lossy(&raw[..end]).into_owned()
    }

    pub fn run_seed(&self) -> u64 {
        self.header().run_seed
    }

    pub fn params(&self) -> ControllerParams {
        self.header().params
    }

    pub fn phase(&self) -> u32 {
        self.block().phase.0.load(Ordering::Acquire)
    }

    /// World: sets the phase and rings, so that waiting agents see it at once.
    pub fn set_phase(&self, p: u32) {
        self.block().phase.0.store(p, Ordering::Release);
        self.ring();
    }

    /// Agent: whether the world process still lives (it holds the file's lock until it
    /// exits; a zombie has already released it).
    pub fn world_alive(&self) -> bool {
        match lock(&self.file, libc::LOCK_SH | libc::LOCK_NB) {
            Ok(()) => {
                let _ = lock(&self.file, libc::LOCK_UN);
                false
            }
            Err(_) => true,
        }
    }

    // ---- the lockstep -----------------------------------------------------------------

    /// World: opens tick `tick` for `expected` arrivals. Call before publishing its frames:
    /// an agent may find its frame before the doorbell rings.
    pub fn arm(&self, tick: u64, expected: u32) {
        self.block()
            .collect
            .0
            .store(pack(tick, expected, 0), Ordering::Release);
    }

    /// World: wakes every agent: those waiting for a join answer or a phase on the main
    /// doorbell, and every group's.
    pub fn ring(&self) {
        self.block().doorbell.0.fetch_add(1, Ordering::Release);
        futex_wake(&self.block().doorbell.0, i32::MAX);
        let groups = (self.robots as usize)
            .div_ceil(self.bell_group() as usize)
            .clamp(1, BELLS);
        for bell in &self.block().bells[..groups] {
            bell.0.fetch_add(1, Ordering::Release);
            futex_wake(&bell.0, i32::MAX);
        }
    }

    /// Robots per doorbell group.
    pub fn bell_group(&self) -> u32 {
        self.header().bell_group.max(1)
    }

    /// The group doorbell robot index `index` sleeps on for its frames.
    fn group_bell(&self, index: usize) -> &AtomicU32 {
        &self.block().bells[(index / self.bell_group() as usize) % BELLS].0
    }

    /// World: wakes the agents of robot indices `first..end` (and of any group sharing their
    /// doorbells, [`BELLS`] groups apart), one syscall per group.
    pub fn ring_robots(&self, first: usize, end: usize) {
        if first >= end {
            return;
        }
        let g = self.bell_group() as usize;
        let groups = (first / g)..=((end - 1) / g);
        for k in groups.take(BELLS) {
            let bell = &self.block().bells[k % BELLS].0;
            bell.fetch_add(1, Ordering::Release);
            futex_wake(bell, i32::MAX);
        }
    }

    /// Agent of robot index `index`: read before draining the frame subscriber, then pass to
    /// [`Self::wait_frame_bell`].
    pub fn frame_bell(&self, index: usize) -> u32 {
        self.group_bell(index).load(Ordering::Acquire)
    }

    /// Agent of robot index `index`: sleeps until its group is rung (or everyone is), or the
    /// timeout.
    pub fn wait_frame_bell(&self, index: usize, seen: u32, timeout: Duration) -> Wake {
        futex_wait(self.group_bell(index), seen, timeout)
    }

    /// Agent: read before draining the frame subscriber, then pass to [`Self::wait_doorbell`].
    pub fn doorbell(&self) -> u32 {
        self.block().doorbell.0.load(Ordering::Acquire)
    }

    pub fn wait_doorbell(&self, seen: u32, timeout: Duration) -> Wake {
        futex_wait(&self.block().doorbell.0, seen, timeout)
    }

    /// World: read before checking the slots, then pass to [`Self::wait_world_bell`].
    pub fn world_bell(&self) -> u32 {
        self.block().world_bell.0.load(Ordering::Acquire)
    }

    pub fn wait_world_bell(&self, seen: u32, timeout: Duration) -> Wake {
        futex_wait(&self.block().world_bell.0, seen, timeout)
    }

    fn wake_world(&self) {
        self.block().world_bell.0.fetch_add(1, Ordering::Release);
        futex_wake(&self.block().world_bell.0, 1);
    }

    /// Agent of robot index `index`: counts itself in for `tick`, after publishing its
    /// command.
    pub fn arrive(&self, index: usize, tick: u64) -> Arrival {
        self.slot(index).arrived.store(tick, Ordering::Release);
        let collect = &self.block().collect.0;
        let mut c = collect.load(Ordering::Acquire);
        loop {
            let (t, expected, arrivals) = unpack(c);
            if t != tick as u32 {
                return Arrival::Stale;
            }
            if arrivals >= expected {
                self.wake_world();
                return Arrival::Surplus;
            }
            match collect.compare_exchange_weak(c, c + 1, Ordering::AcqRel, Ordering::Acquire) {
                Ok(_) if arrivals + 1 == expected => {
                    self.wake_world();
                    return Arrival::Last;
                }
                Ok(_) => return Arrival::Counted,
                Err(now) => c = now,
            }
        }
    }

    /// World: the tick robot index `index` last answered (`u64::MAX`: none yet).
    pub fn arrived(&self, index: usize) -> u64 {
        self.slot(index).arrived.load(Ordering::Acquire)
    }

    /// World: whether the counter says tick `tick` is complete (a hint; the slots decide).
    pub fn count_complete(&self, tick: u64) -> bool {
        let (t, expected, arrivals) = unpack(self.block().collect.0.load(Ordering::Acquire));
        t == tick as u32 && arrivals >= expected
    }

    // ---- the join handshake -----------------------------------------------------------

    /// Agent: claims robot index `index`'s slot and asks the world to accept it. Fails with
    /// the holder's pid when another agent holds the slot.
    pub fn request_join(&self, index: usize, protocol: u32, pid: u32) -> Result<(), u32> {
        let s = self.slot(index);
        match s.join.compare_exchange(
            join::EMPTY,
            join::REQUESTED,
            Ordering::AcqRel,
            Ordering::Acquire,
        ) {
            Ok(_) => {
                s.agent_protocol.store(protocol, Ordering::Relaxed);
                s.agent_pid.store(pid, Ordering::Release);
                self.wake_world();
                Ok(())
            }
            Err(_) => Err(s.agent_pid.load(Ordering::Acquire)),
        }
    }

    pub fn join_state(&self, index: usize) -> u32 {
        self.slot(index).join.load(Ordering::Acquire)
    }

    /// The pid of the agent that claimed robot index `index`'s slot (0: none yet).
    pub fn agent_pid(&self, index: usize) -> u32 {
        self.slot(index).agent_pid.load(Ordering::Acquire)
    }

    /// World: the protocol version robot index `index`'s agent declared, once the slot is
    /// [`join::REQUESTED`] and its pid is set.
    pub fn agent_protocol(&self, index: usize) -> Option<u32> {
        let s = self.slot(index);
        (s.join.load(Ordering::Acquire) == join::REQUESTED
            && s.agent_pid.load(Ordering::Acquire) != 0)
            .then(|| s.agent_protocol.load(Ordering::Relaxed))
    }

    /// World: accepts robot index `index`'s agent; the caller rings.
    pub fn accept(&self, index: usize) {
        self.slot(index)
            .join
            .store(join::ACCEPTED, Ordering::Release);
    }

    /// World: refuses robot index `index`'s agent with `reason`; the caller rings.
    pub fn refuse(&self, index: usize, reason: &str) {
        let s = self.slot(index);
        let mut buf = [0u8; REASON_BYTES];
        let n = reason.len().min(REASON_BYTES - 1);
        buf[..n].copy_from_slice(&reason.as_bytes()[..n]);
        // SAFETY: only the world writes the reason, and only while the slot is REQUESTED,
        // when the agent does not read it; the Release store below publishes it.
        unsafe { std::ptr::write_volatile(s.reason.get(), buf) };
        s.join.store(join::REFUSED, Ordering::Release);
    }

    /// Agent: the world's reason, once the slot is [`join::REFUSED`].
    pub fn refusal(&self, index: usize) -> String {
        let s = self.slot(index);
        // SAFETY: read after an Acquire load saw REFUSED; the world no longer writes it.
        let buf = unsafe { std::ptr::read_volatile(s.reason.get()) };
        let end = buf.iter().position(|&b| b == 0).unwrap_or(REASON_BYTES);
        String::from_utf8_lossy(&buf[..end]).into_owned()
    }

    /// Frees robot index `index`'s slot: an agent after reading its refusal, or the world for
    /// a dead agent whose robot may be restarted.
    pub fn release_slot(&self, index: usize) {
        let s = self.slot(index);
        s.agent_pid.store(0, Ordering::Relaxed);
        s.join.store(join::EMPTY, Ordering::Release);
    }

    /// World: what a restarted agent for robot index `index` resumes from (issue 5); set it
    /// before accepting.
    pub fn set_resume(&self, index: usize, tick: u64, snapshot: &ControllerSnapshot) {
        let s = self.slot(index);
        // SAFETY: written by the world before it accepts the agent, read by the agent after.
        unsafe { std::ptr::write_volatile(s.resume.get(), *snapshot) };
        s.resume_tick.store(tick, Ordering::Release);
    }

    /// Agent: the tick and snapshot to resume from, if the world gave one.
    pub fn resume(&self, index: usize) -> Option<(u64, ControllerSnapshot)> {
        let s = self.slot(index);
        let tick = s.resume_tick.load(Ordering::Acquire);
        // SAFETY: see set_resume.
        (tick != 0).then(|| (tick, unsafe { std::ptr::read_volatile(s.resume.get()) }))
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for ControlBlock {
    fn drop(&mut self) {
        if self.owner {
            let _ = std::fs::remove_file(&self.path);
        }
        // SAFETY: unmapping our own mapping once; no reference into it outlives self.
        unsafe { libc::munmap(self.ptr as *mut libc::c_void, self.len) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;
    use std::time::Instant;

    fn path(name: &str) -> PathBuf {
        PathBuf::from(format!(
            "/dev/shm/chainsim_unit{}{}.control",
            name,
            std::process::id()
        ))
    }

    #[test]
    fn counter_packs_tick_expected_and_arrivals() {
        assert_eq!(unpack(pack(7, 50, 3)), (7, 50, 3));
        assert_eq!(unpack(pack(u64::MAX, 1, 0)).0, u32::MAX);
    }

    #[test]
    fn a_live_world_is_never_replaced_and_a_dead_one_is() {
        let p = path("stale");
        std::fs::write(&p, b"left by a crashed world").unwrap(); // nobody holds its lock
        let params = ControllerParams::default();
        let world = ControlBlock::create(&p, "stale", 3, 9, &params).unwrap();
        let err = ControlBlock::create(&p, "stale", 3, 9, &params)
            .err()
            .unwrap();
        assert_eq!(err.kind(), io::ErrorKind::AddrInUse);
        let agent = ControlBlock::open(&p).unwrap();
        assert!(agent.compatible());
        assert!(agent.world_alive());
        assert_eq!(
            (agent.robots(), agent.run_seed(), agent.run_id()),
            (3, 9, "stale".into())
        );
        drop(world);
        assert!(!agent.world_alive());
        assert!(!p.exists());
    }

    #[test]
    fn refusal_reaches_the_agent() {
        let p = path("refuse");
        let world = ControlBlock::create(&p, "refuse", 2, 1, &ControllerParams::default()).unwrap();
        let agent = ControlBlock::open(&p).unwrap();
        agent.request_join(1, 99, 1234).unwrap();
        assert_eq!(agent.request_join(1, 2, 555), Err(1234));
        assert_eq!(world.agent_protocol(1), Some(99));
        world.refuse(1, "protocol version 99, this world speaks 2");
        assert_eq!(agent.join_state(1), join::REFUSED);
        assert_eq!(agent.refusal(1), "protocol version 99, this world speaks 2");
        agent.release_slot(1);
        assert_eq!(world.join_state(1), join::EMPTY);
        drop(world);
        assert!(!p.exists());
    }

    /// A group's ring wakes that group's sleepers and no other group's; a ring of all wakes
    /// everyone.
    #[test]
    fn doorbell_groups_wake_only_their_agents() {
        let p = path("groups");
        let world =
            ControlBlock::create_grouped(&p, "groups", 8, 1, &Default::default(), 4).unwrap();
        assert_eq!(world.bell_group(), 4);
        let sleeper = |index: usize| {
            let cb = ControlBlock::open(&p).unwrap();
            let bell = cb.frame_bell(index);
            std::thread::spawn(move || {
                let started = Instant::now();
                let wake = cb.wait_frame_bell(index, bell, Duration::from_millis(1000));
                (wake, started.elapsed())
            })
        };
        // The sleepers read the doorbell before the ring and are asleep long before it.
        let (first, second) = (sleeper(1), sleeper(6));
        std::thread::sleep(Duration::from_millis(200));
        world.ring_robots(0, 4);
        let (wake, took) = first.join().unwrap();
        assert_eq!(wake, Wake::Changed);
        assert!(
            took < Duration::from_millis(900),
            "group 0 woke after {took:?}"
        );
        let (wake, _) = second.join().unwrap();
        assert_eq!(
            wake,
            Wake::TimedOut,
            "group 1 must sleep through group 0's ring"
        );

        let third = sleeper(6);
        std::thread::sleep(Duration::from_millis(200));
        world.ring();
        assert_eq!(third.join().unwrap().0, Wake::Changed);
        drop(world);
    }

    /// The barrier with fake agents on threads: every tick completes only once every live
    /// robot arrived, the last arrival wakes the world, and nobody spins.
    #[test]
    fn barrier_completes_every_tick_with_threads() {
        let p = path("barrier");
        let n = 8usize;
        let ticks = 2000u64;
        let world = Arc::new(
            ControlBlock::create(&p, "barrier", n as u32, 1, &Default::default()).unwrap(),
        );
        let agents: Vec<_> = (0..n)
            .map(|i| {
                let cb = ControlBlock::open(&p).unwrap();
                std::thread::spawn(move || {
                    let mut last = 0u64;
                    loop {
                        let bell = cb.doorbell();
                        if cb.phase() == phase::ENDED {
                            return last;
                        }
                        let (t, _, _) = unpack(cb.block().collect.0.load(Ordering::Acquire));
                        if t as u64 > last {
                            last = t as u64;
                            cb.arrive(i, last);
                            continue;
                        }
                        cb.wait_doorbell(bell, Duration::from_millis(100));
                    }
                })
            })
            .collect();
        let started = Instant::now();
        for t in 1..=ticks {
            world.arm(t, n as u32);
            world.ring();
            loop {
                let bell = world.world_bell();
                if (0..n).all(|i| world.arrived(i) == t) {
                    assert!(world.count_complete(t));
                    break;
                }
                assert_ne!(
                    world.wait_world_bell(bell, Duration::from_secs(5)),
                    Wake::TimedOut,
                    "tick {t} never completed"
                );
            }
        }
        world.set_phase(phase::ENDED);
        for a in agents {
            assert_eq!(a.join().unwrap(), ticks);
        }
        eprintln!(
            "{} ticks with {n} thread agents: {:.0} ticks/s",
            ticks,
            ticks as f64 / started.elapsed().as_secs_f64()
        );
    }

    #[test]
    fn late_and_surplus_arrivals_are_not_counted() {
        let p = path("late");
        let world = ControlBlock::create(&p, "late", 2, 1, &Default::default()).unwrap();
        world.arm(5, 2);
        assert_eq!(world.arrive(0, 4), Arrival::Stale);
        assert_eq!(world.arrive(0, 5), Arrival::Counted);
        assert_eq!(world.arrive(0, 5), Arrival::Last); // a double count completes the count...
        assert!(world.count_complete(5));
        assert_ne!(world.arrived(1), 5); // ...but the slots show robot 2 is still missing
        assert_eq!(world.arrive(1, 5), Arrival::Surplus);
        assert_eq!(world.arrived(1), 5);
    }
}
