//! The run's control block: the lockstep's wake-ups and the join handshake, in one small
//! shared memory block that the world creates and every agent maps, published at
//! `/dev/shm/chainsim_<run>.control`.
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
//! 3. an agent publishes its command first, then records the tick in its slot, and only then
//!    counts itself in ([`ControlBlock::arrive`]), so a complete count means every command and
//!    every slot is there (the converse does not hold: a slot may show the tick an instant
//!    before its agent is counted). The one that completes the count wakes the world; an
//!    arrival for a tick the world gave up on is not counted;
//! 4. the world trusts the per-robot `arrived` tick, not the count alone, so an agent that
//!    counted itself twice cannot end a tick early: the count only decides who wakes the world.
//!
//! Doorbell groups: robots are grouped by id, `bell_group` to a group, and each group has its
//! own futex word ([`BELLS`] of them, group `k` on word `k % BELLS`), on which its agents sleep
//! for their frames. The world can then wake one group as soon as that group's frames are out
//! ([`ControlBlock::ring_robots`]), while it still senses the rest: the agents of the first
//! groups answer on the other core instead of that core idling through the world's step.
//! Separate words also keep each wake-up's walk of the kernel's waiter list to the group
//! itself, where one shared word made every ring walk all the agents. [`ControlBlock::ring`]
//! rings the main doorbell and every group.
//!
//! Snapshots: after the slots, each robot has a snapshot area of two buffers of
//! [`SNAPSHOT_BYTES`], for even and odd ticks ([`ControlBlock::write_snapshot`]). An agent
//! writes its controller's snapshot after each step into the buffer of the tick, and its
//! command carries only a [`SnapshotRef`] (length and checksum), which is all the world keeps
//! of a committed tick. At a respawn at tick `T` the agent of `T` was killed before its frame
//! went out, so buffer `(T - 1) % 2` holds tick `T - 1`'s snapshot whole; the world checks it
//! against the committed checksum ([`ControlBlock::set_resume`]), and the new agent checks it
//! again when it copies it ([`ControlBlock::resume`]). The areas are mapped lazily: only the
//! pages controllers write take memory.
//!
//! Every wait is a futex wait with a timeout; no process spins. The world holds an exclusive
//! `flock` on the block for its whole life, which gives agents a liveness check that works
//! whether or not the world is their parent, and even when it is a zombie.
//!
//! # Trust
//!
//! Every agent can write anywhere in the block (it needs to write its slot and the counter,
//! and shared memory has no finer protection), and an agent may be anyone's program. So the
//! world treats the block as untrusted input, as it would a file:
//! - **Layout.** The world keeps its own copy of the robot count, the slots' offset and size
//!   and the mapped length, and never reads them back; an agent copies the header once, when
//!   it opens the block ([`ControlBlock::open`] reads it with `pread`, validates it, and maps
//!   only what the validated layout needs). Every index is bounded by the reader's own copy.
//! - **Size.** The block is a `memfd` sealed with `F_SEAL_SHRINK | F_SEAL_GROW | F_SEAL_SEAL`:
//!   its size is fixed for its life, so no process can truncate it under a mapping (which
//!   would kill every mapper with `SIGBUS` at its next access), and nobody can add a write
//!   seal that would keep new agents from mapping it. The path is a symlink to
//!   `/proc/<world pid>/fd/<fd>`, created (atomically) once the block is initialised, sealed and
//!   locked: opening the path opens the world's memfd (a `set_len` through it fails with
//!   `EPERM`), and replacing or removing the path touches no existing mapping. An agent maps
//!   only a sealed block. A dangling symlink is a dead world's leftover
//!   ([`ControlBlock::remove_stale`] removes it). The `flock` is taken on the memfd itself, so
//!   it holds across every open of the symlink.
//! - **Values.** Every word the world reads (join state, protocol, pid, arrived tick) is
//!   checked by the world server before use; the counter and the world bell only decide when
//!   the world looks, never what it concludes.
//! - **The end.** Phase `ENDED`/`ABORTED` makes agents exit, so a forged end would silence
//!   them while the world runs on. At creation the world draws a secret from the OS and puts
//!   its BLAKE3 hash in the header; an agent copies the hash when it opens the block. The world
//!   reveals the secret in the block right before it sets the phase, and an agent believes an
//!   end only when the revealed bytes hash to its own copy ([`ControlBlock::world_said`]).
//!
//! Limits of that design: an agent that opens the block after another process rewrote the
//! commitment in the header takes the forged one (the world never reads the header; only
//! agents that opened before the tampering are protected from a forged end); a process
//! writing garbage into a slot makes that slot's robot fail, it cannot be prevented; and a
//! process that keeps changing the world bell makes the world look at the slots more often
//! (busy, but still bounded by the deadline). An agent that does not take part in the run
//! cannot reach the block through the path unless it may read the world's `/proc/<pid>/fd`
//! (same user, or privileged).
//!
//! The first part of the header and of every slot is frozen across protocol versions, so that
//! an agent of another version can still read the world's version and be refused with a
//! message instead of misreading memory.

use std::cell::UnsafeCell;
use std::ffi::CString;
use std::fs::{File, OpenOptions};
use std::io::{self, Read};
use std::mem::{offset_of, size_of};
use std::os::fd::{AsRawFd, FromRawFd};
use std::os::unix::fs::{FileExt, MetadataExt};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::time::Duration;

use crate::{ControllerParams, ControllerVariant, PROTOCOL_VERSION, SNAPSHOT_BYTES, SnapshotRef};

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
/// The largest slot an agent maps for a world of another protocol version (whose slots it
/// only uses through their frozen part): bounds the mapping a forged header can ask for.
pub const MAX_FOREIGN_SLOT_BYTES: u32 = 4096;
/// Bytes of the world's end secret.
pub const SECRET_BYTES: usize = 32;
/// The seals every control block carries; an agent maps no block without the first two.
const SEALS: libc::c_int = libc::F_SEAL_SHRINK | libc::F_SEAL_GROW | libc::F_SEAL_SEAL;

/// The run's phase, as agents see it.
pub mod phase {
    /// Agents may join; no frame yet.
    pub const JOINING: u32 = 1;
    pub const RUNNING: u32 = 2;
    /// The world finished the run: agents exit (once the world's secret proves it).
    pub const ENDED: u32 = 3;
    /// The world gave up (error, panic or signal): agents exit (once proven, as for `ENDED`).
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

/// Written once by the world before it publishes [`MAGIC`]; read-only afterwards (agents copy
/// it once, at open; the world never reads it back).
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
    // Protocol version 4.
    /// BLAKE3 of the world's end secret (see [`ControlBlock::world_said`]).
    end_commitment: [u8; SECRET_BYTES],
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
    /// Protocol version 4: the world's end secret, zero until the world ends the run.
    end_secret: CacheLine<[AtomicU64; SECRET_BYTES / 8]>,
}

/// The part of a slot that is frozen across protocol versions.
#[repr(C)]
struct Frozen {
    join: AtomicU32,
    agent_protocol: AtomicU32,
    agent_pid: AtomicU32,
    _reserved: u32,
    /// Written by the world before it stores [`join::REFUSED`].
    reason: UnsafeCell<[u8; REASON_BYTES]>,
}

/// One robot's slot. Each on its own cache lines, since its agent writes it every tick.
#[repr(C, align(64))]
struct Slot {
    frozen: Frozen,
    // Protocol version 2.
    /// The tick of the last frame this robot's agent answered and counted itself in for.
    arrived: AtomicU64,
    /// For a restarted agent: the tick and snapshot to resume from; tick 0 means "start
    /// fresh".
    resume_tick: AtomicU64,
    /// Protocol version 5: the snapshot of `resume_tick`, in buffer `resume_tick % 2` of the
    /// robot's snapshot area.
    resume: UnsafeCell<SnapshotRef>,
}

const fn slots_offset() -> usize {
    size_of::<Block>().next_multiple_of(64)
}

/// Bytes of one robot's snapshot area: two buffers of [`SNAPSHOT_BYTES`], one for even
/// ticks and one for odd ones, so that the snapshot of the last committed tick stays whole
/// while the agent writes the next one.
const SNAPSHOT_AREA: usize = 2 * SNAPSHOT_BYTES;

/// Where the snapshot areas start: after the slots, on a page of their own. Derived from the
/// robot count and this build's layout, never read from the block.
const fn snapshots_offset(robots: usize) -> usize {
    (slots_offset() + robots * size_of::<Slot>()).next_multiple_of(4096)
}

/// The first 8 bytes of the BLAKE3 hash of `bytes`: what a [`SnapshotRef`] carries, so that
/// snapshot bytes changed after their tick was committed are found before a restarted agent
/// takes them.
pub fn checksum(bytes: &[u8]) -> u64 {
    let hash = blake3::hash(bytes);
    u64::from_le_bytes(hash.as_bytes()[..8].try_into().expect("8 bytes"))
}

/// Where the fields live, for tests that write into a running block from outside.
#[doc(hidden)]
pub mod layout {
    use super::*;
    pub const HEADER_BYTES: usize = size_of::<Header>();
    pub const PHASE: usize = offset_of!(Block, phase);
    pub const SLOTS: usize = slots_offset();
    pub const SLOT_BYTES: usize = size_of::<Slot>();
    pub const SLOT_JOIN: usize = offset_of!(Slot, frozen) + offset_of!(Frozen, join);
    pub const SLOT_PROTOCOL: usize = offset_of!(Slot, frozen) + offset_of!(Frozen, agent_protocol);
    pub const SLOT_PID: usize = offset_of!(Slot, frozen) + offset_of!(Frozen, agent_pid);
    pub const SLOT_ARRIVED: usize = offset_of!(Slot, arrived);
    /// Where the slots of a block of `robots` robots end.
    pub const fn slots_end(robots: usize) -> usize {
        SLOTS + robots * SLOT_BYTES
    }
    /// Where robot index `index`'s snapshot area starts, in a block of `robots` robots.
    pub const fn snapshot_area(robots: usize, index: usize) -> usize {
        snapshots_offset(robots) + index * SNAPSHOT_AREA
    }
    /// The size of a block of `robots` robots, snapshot areas included.
    pub const fn len(robots: usize) -> usize {
        snapshot_area(robots, robots)
    }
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
    /// No file, a dead world's link, or not initialised yet: the world is not (yet) serving
    /// this run.
    NotReady,
    Io(io::Error),
    /// A file that is not a control block, a truncated or unsealed one, or one whose header
    /// is inconsistent.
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

/// What the phase word says, once an agent checked it against the world's commitment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Said {
    /// The run goes on (or has not started).
    Going,
    /// The world ended the run, and proved it.
    Ended,
    /// The world gave up, and proved it.
    Aborted,
    /// The phase says `phase`, an end, but the revealed secret does not match: some other
    /// process wrote it. Ignore it.
    Unproven(u32),
}

/// The header as this process knows it: the world's own values, or what an agent copied
/// (and validated) when it opened the block.
#[derive(Clone, Debug)]
struct Known {
    protocol_version: u32,
    robots: u32,
    slots_offset: usize,
    slot_size: usize,
    bell_group: u32,
    world_pid: u32,
    run_id: String,
    run_seed: u64,
    params: ControllerParams,
    commitment: [u8; SECRET_BYTES],
    /// The layout is the one this build speaks, so whole slots and the whole block may be
    /// used; otherwise only their frozen parts.
    compatible: bool,
}

/// What only the world has.
struct Owner {
    /// `/proc/<pid>/fd/<fd>`: what the path links to while the world publishes it.
    link: PathBuf,
    secret: [u8; SECRET_BYTES],
    /// Whether the path was put in place (only then is it the world's to remove).
    published: bool,
}

/// A mapped control block: the world's (which publishes it and removes its path when dropped)
/// or an agent's.
pub struct ControlBlock {
    ptr: *mut u8,
    /// The mapped length: the block's size for the world, what the validated layout needs for
    /// an agent. Never read from shared memory.
    len: usize,
    file: File,
    path: PathBuf,
    owner: Option<Owner>,
    known: Known,
}

// SAFETY: every field another process may change is an atomic or is only accessed with
// volatile copies of plain bytes; the layout this process relies on is its own copy. The
// mapping stays valid (and its size fixed, by the seals) for the value's lifetime.
unsafe impl Send for ControlBlock {}
// SAFETY: as for Send: shared access goes through atomics or volatile byte copies.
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

/// The seals on `file` (`None`: not a memfd, or sealing not allowed).
fn seals(file: &File) -> Option<libc::c_int> {
    // SAFETY: fcntl query on an fd we own.
    let s = unsafe { libc::fcntl(file.as_raw_fd(), libc::F_GET_SEALS) };
    (s >= 0).then_some(s)
}

/// A new anonymous, sealable memory file named `name` (shown in `/proc/*/fd` as
/// `/memfd:<name> (deleted)`).
fn memfd(name: &str) -> io::Result<File> {
    let name = CString::new(name).map_err(io::Error::other)?;
    // SAFETY: memfd_create with a valid C string; the fd is checked, then owned by the File.
    let fd =
        unsafe { libc::memfd_create(name.as_ptr(), libc::MFD_CLOEXEC | libc::MFD_ALLOW_SEALING) };
    if fd < 0 {
        return Err(io::Error::last_os_error());
    }
    // SAFETY: a fresh fd nobody else owns.
    Ok(unsafe { File::from_raw_fd(fd) })
}

/// OS randomness for the end secret (not simulation randomness: nothing depends on its value).
fn secret() -> io::Result<[u8; SECRET_BYTES]> {
    let mut s = [0u8; SECRET_BYTES];
    File::open("/dev/urandom")?.read_exact(&mut s)?;
    Ok(s)
}

/// The memfd name a world gives the block published at `path`.
fn memfd_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "chainsim.control".into())
}

/// The world's memfd behind the link at `path`, opened read-only, when `path` links to
/// `/proc/<pid>/fd/<fd>` and that fd is a memfd of this name; `None` for a dangling or
/// foreign link (a dead world's leftover, or a pid reused by another process). Never opens
/// anything but such a memfd.
fn published_block(path: &Path) -> Option<File> {
    let target = std::fs::read_link(path).ok()?;
    let t = target.to_str()?;
    let (pid, fd) = t.strip_prefix("/proc/")?.split_once("/fd/")?;
    if pid.is_empty()
        || fd.is_empty()
        || !pid.bytes().all(|b| b.is_ascii_digit())
        || !fd.bytes().all(|b| b.is_ascii_digit())
    {
        return None;
    }
    let what = std::fs::read_link(&target).ok()?;
    let expected = format!("/memfd:{}", memfd_name(path));
    if !what.to_str()?.starts_with(&expected) {
        return None;
    }
    File::open(&target).ok()
}

fn read_u32(raw: &[u8], at: usize) -> u32 {
    u32::from_ne_bytes(raw[at..at + 4].try_into().expect("4 bytes"))
}

fn read_u64(raw: &[u8], at: usize) -> u64 {
    u64::from_ne_bytes(raw[at..at + 8].try_into().expect("8 bytes"))
}

/// The controller parameters in a header's bytes, or which byte makes them invalid (a `bool`
/// must be 0 or 1).
fn read_params(raw: &[u8]) -> Result<ControllerParams, String> {
    let at = offset_of!(Header, params);
    let variant = at + offset_of!(ControllerParams, variant);
    let bools = [
        (
            "steer_on_edges",
            offset_of!(ControllerVariant, steer_on_edges),
        ),
        (
            "short_range_fixed",
            offset_of!(ControllerVariant, short_range_fixed),
        ),
        (
            "flag_relay_fixed",
            offset_of!(ControllerVariant, flag_relay_fixed),
        ),
        ("lean", offset_of!(ControllerVariant, lean)),
    ];
    for (name, off) in bools {
        let b = raw[variant + off];
        if b > 1 {
            return Err(format!("params.variant.{name} holds byte {b}, not a bool"));
        }
    }
    let bytes = &raw[at..at + size_of::<ControllerParams>()];
    // SAFETY: the slice is exactly one ControllerParams long; every field but the bools takes
    // any bit pattern (f64, u32), and the bools were checked above.
    Ok(unsafe { std::ptr::read_unaligned(bytes.as_ptr() as *const ControllerParams) })
}

impl ControlBlock {
    /// The world's side: creates the run's control block, replacing a stale one left by a
    /// crashed world of the same run id, and refusing when a live world already serves it.
    /// The path appears only once the block is initialised, sealed and locked.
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
        let len = layout::len(robots as usize);
        let secret = secret()?;
        let file = memfd(&memfd_name(path))?;
        file.set_len(len as u64)?;
        lock(&file, libc::LOCK_EX | libc::LOCK_NB)?;
        // Nothing fails between the mapping and the value that unmaps it when dropped.
        let ptr = map(&file, len)?;
        let commitment = *blake3::hash(&secret).as_bytes();
        let mut run_id = [0u8; 64];
        let id = run.as_bytes();
        run_id[..id.len().min(63)].copy_from_slice(&id[..id.len().min(63)]);
        let known = Known {
            protocol_version: PROTOCOL_VERSION,
            robots,
            slots_offset: slots_offset(),
            slot_size: size_of::<Slot>(),
            bell_group: bell_group.max(1),
            world_pid: std::process::id(),
            run_id: String::from_utf8_lossy(&run_id[..id.len().min(63)]).into_owned(),
            run_seed,
            params: *params,
            commitment,
            compatible: true,
        };
        let link = PathBuf::from(format!(
            "/proc/{}/fd/{}",
            std::process::id(),
            file.as_raw_fd()
        ));
        let cb = ControlBlock {
            ptr,
            len,
            file,
            path: path.to_path_buf(),
            owner: Some(Owner {
                link,
                secret,
                published: false,
            }),
            known,
        };
        // SAFETY: the mapping is fresh, zeroed by ftruncate, and nobody has opened it yet
        // (the path does not exist); the header is written before MAGIC is published.
        unsafe {
            let h = &mut (*cb.block_mut()).header;
            h.protocol_version = PROTOCOL_VERSION;
            h.robots = robots;
            h.slots_offset = cb.known.slots_offset as u32;
            h.slot_size = cb.known.slot_size as u32;
            h.world_pid = cb.known.world_pid;
            h.bell_group = cb.known.bell_group;
            h.run_id = run_id;
            h.run_seed = run_seed;
            h.params = *params;
            h.end_commitment = commitment;
        }
        cb.block().phase.0.store(phase::JOINING, Ordering::Relaxed);
        cb.block().collect.0.store(pack(0, 0, 0), Ordering::Relaxed);
        for i in 0..robots as usize {
            if let Some(s) = cb.slot(i) {
                s.arrived.store(u64::MAX, Ordering::Relaxed);
            }
        }
        // SAFETY: fcntl on the memfd we own.
        if unsafe { libc::fcntl(cb.file.as_raw_fd(), libc::F_ADD_SEALS, SEALS) } != 0 {
            return Err(io::Error::last_os_error());
        }
        cb.block().header.magic.store(MAGIC, Ordering::Release);
        cb.publish()
    }

    /// Puts the link in place, once the block is whole: creating a symlink is atomic, so no
    /// half-made block is ever visible at the path, and it fails rather than replace a link
    /// that another world of the same run id put there first.
    fn publish(mut self) -> io::Result<ControlBlock> {
        let owner = self.owner.as_mut().expect("the world publishes");
        if let Err(e) = std::os::unix::fs::symlink(&owner.link, &self.path) {
            return Err(if e.kind() == io::ErrorKind::AlreadyExists {
                io::Error::new(
                    io::ErrorKind::AddrInUse,
                    format!("another world published {} first", self.path.display()),
                )
            } else {
                e
            });
        }
        owner.published = true;
        Ok(self)
    }

    /// Removes the control block at `path` if no live world holds it (a crashed run's).
    /// Returns whether one was removed; errors when a live world holds it.
    ///
    /// A link whose target is gone, or is no longer this run's memfd (the world's pid now
    /// names another process), is a dead world's leftover. A regular file (what worlds of
    /// earlier versions made, or what someone put in the block's place) counts as held while
    /// someone holds its lock. Anything else (a directory, say) is left alone, with an error.
    pub fn remove_stale(path: &Path) -> io::Result<bool> {
        let meta = match std::fs::symlink_metadata(path) {
            Ok(m) => m,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(false),
            Err(e) => return Err(e),
        };
        let held = if meta.file_type().is_symlink() {
            published_block(path)
        } else if meta.file_type().is_file() {
            match File::open(path) {
                Ok(f) => Some(f),
                Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(false),
                Err(e) => return Err(e),
            }
        } else {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                format!(
                    "{} is neither a control block nor a link to one: not removed",
                    path.display()
                ),
            ));
        };
        if let Some(file) = held {
            match lock(&file, libc::LOCK_EX | libc::LOCK_NB) {
                Ok(()) => {}
                Err(e) if e.raw_os_error() == Some(libc::EWOULDBLOCK) => {
                    return Err(io::Error::new(
                        io::ErrorKind::AddrInUse,
                        format!("a live world already serves {}", path.display()),
                    ));
                }
                Err(e) => return Err(e),
            }
        }
        match std::fs::remove_file(path) {
            Ok(()) => Ok(true),
            Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(false),
            Err(e) => Err(e),
        }
    }

    /// An agent's side: maps the world's control block. The header is read once, validated
    /// and kept; only a block sealed against resizing is mapped, and only as far as its
    /// validated layout reaches. Only the frozen fields must agree with this build, so that a
    /// caller of another protocol version can still ask to join and be told why it is refused
    /// ([`Self::compatible`] says whether the rest may be used).
    pub fn open(path: &Path) -> Result<ControlBlock, OpenError> {
        let file = match OpenOptions::new().read(true).write(true).open(path) {
            Ok(f) => f,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Err(OpenError::NotReady),
            Err(e) => return Err(OpenError::Io(e)),
        };
        Self::from_file(file, path)
    }

    fn from_file(file: File, path: &Path) -> Result<ControlBlock, OpenError> {
        let corrupt = |what: String| OpenError::Corrupt(format!("{}: {what}", path.display()));
        let meta = file.metadata().map_err(OpenError::Io)?;
        if !meta.file_type().is_file() {
            return Err(corrupt("not a regular file".into()));
        }
        let len = meta.len();
        let mut raw = [0u8; size_of::<Header>()];
        let frozen = offset_of!(Header, run_seed);
        if len < frozen as u64 {
            return Err(corrupt(format!(
                "{len} bytes, too short for a control block"
            )));
        }
        let have = (len as usize).min(raw.len());
        file.read_exact_at(&mut raw[..have], 0)
            .map_err(OpenError::Io)?;
        let magic = read_u64(&raw, offset_of!(Header, magic));
        if magic != MAGIC {
            return Err(corrupt(format!(
                "not a chainsim control block (magic {magic:#018x})"
            )));
        }
        let protocol_version = read_u32(&raw, offset_of!(Header, protocol_version));
        let sealed = seals(&file).is_some_and(|s| {
            s & (libc::F_SEAL_SHRINK | libc::F_SEAL_GROW)
                == (libc::F_SEAL_SHRINK | libc::F_SEAL_GROW)
        });
        if !sealed {
            return Err(corrupt(format!(
                "not sealed against resizing, so it cannot be mapped safely (its world speaks \
                 protocol version {protocol_version}, this build {PROTOCOL_VERSION})"
            )));
        }
        let robots = read_u32(&raw, offset_of!(Header, robots));
        let slots_off = read_u32(&raw, offset_of!(Header, slots_offset));
        let slot_size = read_u32(&raw, offset_of!(Header, slot_size));
        if robots > MAX_ROBOTS {
            return Err(corrupt(format!(
                "header says {robots} robots, at most {MAX_ROBOTS} fit"
            )));
        }
        if !slots_off.is_multiple_of(64)
            || !slot_size.is_multiple_of(64)
            || (slot_size as usize) < size_of::<Frozen>()
        {
            return Err(corrupt(format!(
                "header gives slots at offset {slots_off}, {slot_size} bytes each: not \
                 cache-line aligned or too small"
            )));
        }
        let compatible = protocol_version == PROTOCOL_VERSION
            && slots_off as usize == slots_offset()
            && slot_size as usize == size_of::<Slot>();
        if !compatible && slot_size > MAX_FOREIGN_SLOT_BYTES {
            return Err(corrupt(format!(
                "header gives {slot_size}-byte slots, more than {MAX_FOREIGN_SLOT_BYTES}"
            )));
        }
        let need = if compatible {
            layout::len(robots as usize) as u64
        } else {
            slots_off as u64 + robots as u64 * slot_size as u64
        }
        .max(size_of::<Block>() as u64);
        if len < need {
            return Err(corrupt(format!(
                "truncated ({len} of {need} bytes for {robots} robots)"
            )));
        }
        let raw_id = &raw[offset_of!(Header, run_id)..offset_of!(Header, run_id) + 64];
        let end = raw_id.iter().position(|&b| b == 0).unwrap_or(raw_id.len());
        let (params, commitment) = if compatible {
            let params = read_params(&raw).map_err(corrupt)?;
            let at = offset_of!(Header, end_commitment);
            let mut c = [0u8; SECRET_BYTES];
            c.copy_from_slice(&raw[at..at + SECRET_BYTES]);
            (params, c)
        } else {
            (ControllerParams::default(), [0u8; SECRET_BYTES])
        };
        let known = Known {
            protocol_version,
            robots,
            slots_offset: slots_off as usize,
            slot_size: slot_size as usize,
            bell_group: read_u32(&raw, offset_of!(Header, bell_group)).max(1),
            world_pid: read_u32(&raw, offset_of!(Header, world_pid)),
            run_id: String::from_utf8_lossy(&raw_id[..end]).into_owned(),
            run_seed: read_u64(&raw, offset_of!(Header, run_seed)),
            params,
            commitment,
            compatible,
        };
        // The size read above came before the seals were checked, and whoever made the file
        // may have shrunk it in between; sealed now, it can shrink no more, so this size holds
        // for the mapping's life.
        let sealed_len = file.metadata().map_err(OpenError::Io)?.len();
        if sealed_len < need {
            return Err(corrupt(format!(
                "truncated ({sealed_len} of {need} bytes for {robots} robots)"
            )));
        }
        let len = need as usize;
        let ptr = map(&file, len).map_err(OpenError::Io)?;
        Ok(ControlBlock {
            ptr,
            len,
            file,
            path: path.to_path_buf(),
            owner: None,
            known,
        })
    }

    fn block(&self) -> &Block {
        // SAFETY: the mapping is at least a Block long (checked at open; the world's is).
        unsafe { &*(self.ptr as *const Block) }
    }

    fn block_mut(&self) -> *mut Block {
        self.ptr as *mut Block
    }

    /// The frozen part of robot index `index`'s slot. The index is the caller's (the world's
    /// own loop, an agent's validated robot id), bounded by this process's own robot count.
    fn frozen(&self, index: usize) -> &Frozen {
        assert!(
            index < self.known.robots as usize,
            "robot index {index} out of range"
        );
        let off = self.known.slots_offset + index * self.known.slot_size;
        debug_assert!(off + size_of::<Frozen>() <= self.len);
        // SAFETY: in bounds of the mapping by the layout validated at open (or made by the
        // world), 64-byte aligned; every field is an atomic or an UnsafeCell of bytes.
        unsafe { &*(self.ptr.add(off) as *const Frozen) }
    }

    /// Robot index `index`'s whole slot, when the layout is this build's.
    fn slot(&self, index: usize) -> Option<&Slot> {
        let frozen = self.frozen(index);
        // SAFETY: a compatible layout has whole slots of this build's size inside the mapping.
        self.known
            .compatible
            .then(|| unsafe { &*(frozen as *const Frozen as *const Slot) })
    }

    /// Whether this block's layout is the one this build speaks.
    pub fn compatible(&self) -> bool {
        self.known.compatible
    }

    pub fn world_protocol(&self) -> u32 {
        self.known.protocol_version
    }

    pub fn robots(&self) -> u32 {
        self.known.robots
    }

    pub fn world_pid(&self) -> u32 {
        self.known.world_pid
    }

    pub fn run_id(&self) -> String {
        self.known.run_id.clone()
    }

    pub fn run_seed(&self) -> u64 {
        self.known.run_seed
    }

    pub fn params(&self) -> ControllerParams {
        self.known.params
    }

    /// The phase word as it stands; agents go by [`Self::world_said`].
    pub fn phase(&self) -> u32 {
        self.block().phase.0.load(Ordering::Acquire)
    }

    /// World: sets the phase and rings, so that waiting agents see it at once. An end
    /// (`ENDED`, `ABORTED`) reveals the world's secret first, which is what makes agents
    /// believe it.
    pub fn set_phase(&self, p: u32) {
        if let (Some(owner), true) = (&self.owner, p == phase::ENDED || p == phase::ABORTED) {
            for (word, bytes) in self
                .block()
                .end_secret
                .0
                .iter()
                .zip(owner.secret.chunks_exact(8))
            {
                word.store(
                    u64::from_ne_bytes(bytes.try_into().expect("8 bytes")),
                    Ordering::Relaxed,
                );
            }
        }
        self.block().phase.0.store(p, Ordering::Release);
        self.ring();
    }

    /// Agent: what the phase says, trusting an end only when the revealed secret hashes to the
    /// commitment this agent copied at open.
    pub fn world_said(&self) -> Said {
        let p = self.phase();
        if p != phase::ENDED && p != phase::ABORTED {
            return Said::Going;
        }
        if !self.known.compatible {
            return Said::Unproven(p);
        }
        let mut revealed = [0u8; SECRET_BYTES];
        for (bytes, word) in revealed.chunks_exact_mut(8).zip(&self.block().end_secret.0) {
            bytes.copy_from_slice(&word.load(Ordering::Acquire).to_ne_bytes());
        }
        if blake3::hash(&revealed).as_bytes() != &self.known.commitment {
            return Said::Unproven(p);
        }
        if p == phase::ENDED {
            Said::Ended
        } else {
            Said::Aborted
        }
    }

    /// Agent: whether the world process still lives (it holds the block's lock until it
    /// exits; a zombie has already released it).
    pub fn world_alive(&self) -> bool {
        if self.owner.is_some() {
            // The world itself: a lock test on its own descriptor would convert its lock.
            return true;
        }
        match lock(&self.file, libc::LOCK_SH | libc::LOCK_NB) {
            Ok(()) => {
                let _ = lock(&self.file, libc::LOCK_UN);
                false
            }
            Err(_) => true,
        }
    }

    /// World: whether process `pid` (not the world itself) has this block open, which every
    /// agent of the run has from its join to its exit. Reads `/proc/<pid>/fd`, so it needs
    /// the same rights as `ls -l` there (the same user, or privileges).
    pub fn held_by(&self, pid: u32) -> bool {
        if pid == 0 || pid == std::process::id() {
            return false;
        }
        let Ok(me) = self.file.metadata() else {
            return false;
        };
        let Ok(fds) = std::fs::read_dir(format!("/proc/{pid}/fd")) else {
            return false;
        };
        fds.flatten().any(|fd| {
            std::fs::metadata(fd.path()).is_ok_and(|m| m.dev() == me.dev() && m.ino() == me.ino())
        })
    }

    /// World: whether the path still links to this block (someone may have replaced or
    /// removed it; the world's mapping does not care, but new agents cannot find the world).
    pub fn still_published(&self) -> bool {
        self.owner.as_ref().is_some_and(|o| {
            o.published && std::fs::read_link(&self.path).is_ok_and(|t| t == o.link)
        })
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
        let groups = (self.known.robots as usize)
            .div_ceil(self.bell_group() as usize)
            .clamp(1, BELLS);
        for bell in &self.block().bells[..groups] {
            bell.0.fetch_add(1, Ordering::Release);
            futex_wake(&bell.0, i32::MAX);
        }
    }

    /// Robots per doorbell group.
    pub fn bell_group(&self) -> u32 {
        self.known.bell_group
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

    /// World: read before checking the slots, then pass to [`Self::wait_world_bell`]. Any
    /// value will do: it only says when to look again.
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
    /// command. The slot shows the tick before the count does.
    pub fn arrive(&self, index: usize, tick: u64) -> Arrival {
        let Some(slot) = self.slot(index) else {
            return Arrival::Stale;
        };
        slot.arrived.store(tick, Ordering::Release);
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

    /// World: the tick robot index `index` last answered (`u64::MAX`: none yet). Written by
    /// agents: any value may be there, and the world checks it.
    pub fn arrived(&self, index: usize) -> u64 {
        self.slot(index)
            .map_or(u64::MAX, |s| s.arrived.load(Ordering::Acquire))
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
        let s = self.frozen(index);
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

    /// Robot index `index`'s join state (any value: agents write it).
    pub fn join_state(&self, index: usize) -> u32 {
        self.frozen(index).join.load(Ordering::Acquire)
    }

    /// The pid robot index `index`'s slot names (0: none yet). A claim, not a fact: the world
    /// checks it before it believes it.
    pub fn agent_pid(&self, index: usize) -> u32 {
        self.frozen(index).agent_pid.load(Ordering::Acquire)
    }

    /// World: the protocol version robot index `index`'s agent declared, once the slot is
    /// [`join::REQUESTED`] and its pid is set.
    pub fn agent_protocol(&self, index: usize) -> Option<u32> {
        let s = self.frozen(index);
        (s.join.load(Ordering::Acquire) == join::REQUESTED
            && s.agent_pid.load(Ordering::Acquire) != 0)
            .then(|| s.agent_protocol.load(Ordering::Relaxed))
    }

    /// World: accepts robot index `index`'s agent; the caller rings.
    pub fn accept(&self, index: usize) {
        self.frozen(index)
            .join
            .store(join::ACCEPTED, Ordering::Release);
    }

    /// World: refuses robot index `index`'s agent with `reason`; the caller rings.
    pub fn refuse(&self, index: usize, reason: &str) {
        let s = self.frozen(index);
        let mut buf = [0u8; REASON_BYTES];
        let n = reason.len().min(REASON_BYTES - 1);
        buf[..n].copy_from_slice(&reason.as_bytes()[..n]);
        // SAFETY: plain bytes in the mapping; a racing writer can garble them, never make
        // them invalid. The Release store below publishes them.
        unsafe { std::ptr::write_volatile(s.reason.get(), buf) };
        s.join.store(join::REFUSED, Ordering::Release);
    }

    /// Agent: the world's reason, once the slot is [`join::REFUSED`].
    pub fn refusal(&self, index: usize) -> String {
        let s = self.frozen(index);
        // SAFETY: plain bytes, copied out; read after an Acquire load saw REFUSED.
        let buf = unsafe { std::ptr::read_volatile(s.reason.get()) };
        let end = buf.iter().position(|&b| b == 0).unwrap_or(REASON_BYTES);
        String::from_utf8_lossy(&buf[..end]).into_owned()
    }

    /// Frees robot index `index`'s slot: an agent after reading its refusal, or the world for
    /// a dead agent whose robot may be restarted.
    pub fn release_slot(&self, index: usize) {
        let s = self.frozen(index);
        s.agent_pid.store(0, Ordering::Relaxed);
        s.join.store(join::EMPTY, Ordering::Release);
    }

    /// Robot index `index`'s snapshot buffer for tick `tick` (buffer `tick % 2`), as a raw
    /// pointer to [`SNAPSHOT_BYTES`] bytes, when the layout is this build's.
    fn snapshot_buffer(&self, index: usize, tick: u64) -> Option<*mut u8> {
        self.slot(index)?;
        let at = layout::snapshot_area(self.known.robots as usize, index)
            + (tick % 2) as usize * SNAPSHOT_BYTES;
        debug_assert!(at + SNAPSHOT_BYTES <= self.len);
        // SAFETY: a compatible block is mapped as far as `layout::len(robots)` (checked at
        // open; the world made it so), and the index is below the robot count (`slot`).
        Some(unsafe { self.ptr.add(at) })
    }

    /// Agent of robot index `index`: stores its controller's snapshot after the step of tick
    /// `tick` in the buffer of that tick, and returns the reference its command carries.
    /// Fails when the snapshot is longer than [`SNAPSHOT_BYTES`] or the layout is not this
    /// build's.
    pub fn write_snapshot(
        &self,
        index: usize,
        tick: u64,
        bytes: &[u8],
    ) -> Result<SnapshotRef, String> {
        if bytes.len() > SNAPSHOT_BYTES {
            return Err(format!(
                "a snapshot of {} bytes exceeds the limit of {SNAPSHOT_BYTES} \
                 (protocol::SNAPSHOT_BYTES)",
                bytes.len()
            ));
        }
        let buffer = self
            .snapshot_buffer(index, tick)
            .ok_or("the control block's layout is not this build's")?;
        // SAFETY: in bounds (see snapshot_buffer); plain bytes, any pattern valid. Other
        // processes can write the same bytes, which only ever changes what the checksum
        // finds at a restart.
        unsafe { std::ptr::copy_nonoverlapping(bytes.as_ptr(), buffer, bytes.len()) };
        Ok(SnapshotRef {
            len: bytes.len() as u32,
            _reserved: 0,
            checksum: checksum(bytes),
        })
    }

    /// A copy of the `len` bytes (at most [`SNAPSHOT_BYTES`]) of robot index `index`'s
    /// snapshot buffer of tick `tick`, checked against `snapshot`'s checksum.
    fn read_snapshot(
        &self,
        index: usize,
        tick: u64,
        snapshot: &SnapshotRef,
    ) -> Result<Vec<u8>, String> {
        if !snapshot.in_bounds() {
            return Err(format!(
                "its snapshot claims {} bytes, more than the limit of {SNAPSHOT_BYTES}",
                snapshot.len
            ));
        }
        let buffer = self
            .snapshot_buffer(index, tick)
            .ok_or("the control block's layout is not this build's")?;
        let mut bytes = vec![0u8; snapshot.len as usize];
        // SAFETY: in bounds (see snapshot_buffer, and the length was checked); plain bytes.
        unsafe { std::ptr::copy_nonoverlapping(buffer, bytes.as_mut_ptr(), bytes.len()) };
        let found = checksum(&bytes);
        if found != snapshot.checksum {
            return Err(format!(
                "its snapshot of tick {tick} changed after the tick was committed (checksum \
                 {found:#018x}, committed {:#018x})",
                snapshot.checksum
            ));
        }
        Ok(bytes)
    }

    /// World: what a restarted agent for robot index `index` resumes from (tick 0: start
    /// fresh); set it before accepting. The snapshot of `tick` is checked against its
    /// committed reference first: an error says why it cannot be resumed from.
    pub fn set_resume(
        &self,
        index: usize,
        tick: u64,
        snapshot: &SnapshotRef,
    ) -> Result<(), String> {
        let Some(s) = self.slot(index) else {
            return Err("the control block's layout is not this build's".into());
        };
        if tick != 0 {
            self.read_snapshot(index, tick, snapshot)?;
        }
        // SAFETY: plain data (every bit pattern is a reference), written by the world before
        // it accepts the agent, read by the agent after.
        unsafe { std::ptr::write_volatile(s.resume.get(), *snapshot) };
        s.resume_tick.store(tick, Ordering::Release);
        Ok(())
    }

    /// Agent: the tick to resume from and a copy of its snapshot, if the world gave one; an
    /// error when the slot's reference or the bytes do not check out.
    pub fn resume(&self, index: usize) -> Option<Result<(u64, Vec<u8>), String>> {
        let s = self.slot(index)?;
        let tick = s.resume_tick.load(Ordering::Acquire);
        if tick == 0 {
            return None;
        }
        // SAFETY: see set_resume; the copy is validated below and by whoever decodes it.
        let snapshot = unsafe { std::ptr::read_volatile(s.resume.get()) };
        Some(
            self.read_snapshot(index, tick, &snapshot)
                .map(|b| (tick, b)),
        )
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for ControlBlock {
    fn drop(&mut self) {
        if let Some(owner) = &self.owner
            && owner.published
        {
            if self.still_published() {
                let _ = std::fs::remove_file(&self.path);
            } else {
                // Replaced during the run: whatever took the name is not a live world's (a
                // live world's would be refused by remove_stale), and would be this run's
                // leftover.
                let _ = Self::remove_stale(&self.path);
            }
        }
        // SAFETY: unmapping our own mapping once; no reference into it outlives self.
        unsafe { libc::munmap(self.ptr as *mut libc::c_void, self.len) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::sync::Arc;
    use std::time::Instant;

    fn path(name: &str) -> PathBuf {
        PathBuf::from(format!(
            "/dev/shm/chainsim_unit{}{}.control",
            name,
            std::process::id()
        ))
    }

    /// Opens the block at `p` the way a tamperer would: read-write, through the path.
    fn raw(p: &Path) -> File {
        OpenOptions::new().read(true).write(true).open(p).unwrap()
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
        assert!(
            std::fs::symlink_metadata(&p)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        let err = ControlBlock::create(&p, "stale", 3, 9, &params)
            .err()
            .unwrap();
        assert_eq!(err.kind(), io::ErrorKind::AddrInUse);
        assert_eq!(
            ControlBlock::remove_stale(&p).unwrap_err().kind(),
            io::ErrorKind::AddrInUse
        );
        let agent = ControlBlock::open(&p).unwrap();
        assert!(agent.compatible());
        assert!(agent.world_alive());
        assert!(!world.held_by(std::process::id()), "never the world itself");
        assert_eq!(
            (agent.robots(), agent.run_seed(), agent.run_id()),
            (3, 9, "stale".into())
        );
        drop(world);
        assert!(!agent.world_alive());
        assert!(std::fs::symlink_metadata(&p).is_err(), "the link is gone");
    }

    /// What a dead world leaves is a dangling link, or a link to a pid that now names a
    /// process without the block: both are stale.
    #[test]
    fn dangling_and_foreign_links_are_stale() {
        let p = path("dangling");
        let _ = std::fs::remove_file(&p);
        std::os::unix::fs::symlink("/proc/999999999/fd/3", &p).unwrap();
        assert!(matches!(ControlBlock::open(&p), Err(OpenError::NotReady)));
        assert!(ControlBlock::remove_stale(&p).unwrap());
        assert!(std::fs::symlink_metadata(&p).is_err());
        // Our own stdin is no control block.
        std::os::unix::fs::symlink(format!("/proc/{}/fd/0", std::process::id()), &p).unwrap();
        assert!(ControlBlock::remove_stale(&p).unwrap());
        assert!(
            !ControlBlock::remove_stale(&p).unwrap(),
            "nothing left to remove"
        );
        let dir = path("dir");
        std::fs::create_dir_all(&dir).unwrap();
        assert!(ControlBlock::remove_stale(&dir).is_err());
        std::fs::remove_dir(&dir).unwrap();
    }

    /// Truncation through the path fails, replacing the path changes no mapping, and the world
    /// still removes what took its name.
    #[test]
    fn truncation_fails_and_replacement_touches_no_mapping() {
        let p = path("tamper");
        let world = ControlBlock::create(&p, "tamper", 2, 1, &Default::default()).unwrap();
        let agent = ControlBlock::open(&p).unwrap();
        let err = raw(&p).set_len(0).unwrap_err();
        assert_eq!(err.raw_os_error(), Some(libc::EPERM), "{err}");
        assert_eq!(
            raw(&p).set_len(1 << 20).unwrap_err().raw_os_error(),
            Some(libc::EPERM)
        );
        assert!(world.still_published());
        let tmp = p.with_extension("evil");
        std::fs::write(&tmp, [0xffu8; 64]).unwrap();
        std::fs::rename(&tmp, &p).unwrap();
        assert!(!world.still_published());
        // Both mappings work on.
        world.arm(1, 2);
        assert_eq!(agent.arrive(0, 1), Arrival::Counted);
        assert_eq!(world.arrived(0), 1);
        assert!(agent.world_alive());
        assert!(matches!(ControlBlock::open(&p), Err(OpenError::Corrupt(_))));
        drop(world);
        assert!(
            std::fs::symlink_metadata(&p).is_err(),
            "the replacement went too"
        );
        assert!(!agent.world_alive());
    }

    /// Only the world can end the run: a phase written by anyone else is not believed.
    #[test]
    fn only_the_world_can_end_the_run() {
        let p = path("end");
        let world = ControlBlock::create(&p, "end", 2, 1, &Default::default()).unwrap();
        let agent = ControlBlock::open(&p).unwrap();
        assert_eq!(agent.world_said(), Said::Going);
        for forged in [phase::ENDED, phase::ABORTED] {
            raw(&p)
                .write_all_at(&forged.to_ne_bytes(), layout::PHASE as u64)
                .unwrap();
            assert_eq!(agent.world_said(), Said::Unproven(forged));
        }
        // A forged secret is no better.
        let secret_at = offset_of!(Block, end_secret) as u64;
        raw(&p)
            .write_all_at(&[7u8; SECRET_BYTES], secret_at)
            .unwrap();
        assert_eq!(agent.world_said(), Said::Unproven(phase::ABORTED));
        world.set_phase(phase::RUNNING);
        assert_eq!(agent.world_said(), Said::Going);
        world.set_phase(phase::ENDED);
        assert_eq!(agent.world_said(), Said::Ended);
        world.set_phase(phase::ABORTED);
        assert_eq!(agent.world_said(), Said::Aborted);
    }

    #[test]
    fn only_a_process_holding_the_block_is_its_agent() {
        let p = path("held");
        let world = ControlBlock::create(&p, "held", 1, 1, &Default::default()).unwrap();
        let mut child = std::process::Command::new("sleep")
            .arg("5")
            .spawn()
            .unwrap();
        assert!(!world.held_by(child.id()), "a process without the block");
        assert!(!world.held_by(0));
        let _ = child.kill();
        let _ = child.wait();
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
    /// robot arrived, the last arrival wakes the world, and nobody spins. The world waits for
    /// the count, as the last arrival wakes it: a complete count implies every slot shows the
    /// tick (an agent records its slot before it counts itself in), never the other way round.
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
                        if cb.world_said() == Said::Ended {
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
                if world.count_complete(t) {
                    for i in 0..n {
                        assert_eq!(world.arrived(i), t, "robot {i} counted, slot not set");
                    }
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

    /// A snapshot written for one tick survives the next tick's (the other buffer), resumes
    /// exactly, and is refused once its bytes changed or its length is out of bounds.
    #[test]
    fn a_snapshot_resumes_only_as_committed() {
        let p = path("snapshots");
        let world = ControlBlock::create(&p, "snapshots", 2, 1, &Default::default()).unwrap();
        let agent = ControlBlock::open(&p).unwrap();
        let big = vec![0x5a; SNAPSHOT_BYTES];
        let r7 = agent.write_snapshot(1, 7, &big).unwrap();
        let r8 = agent.write_snapshot(1, 8, b"eight").unwrap();
        let e = agent
            .write_snapshot(1, 9, &vec![0; SNAPSHOT_BYTES + 1])
            .unwrap_err();
        assert!(e.contains("exceeds the limit of 65536"), "{e}");
        world.set_resume(1, 7, &r7).unwrap();
        assert_eq!(agent.resume(1), Some(Ok((7, big))));
        world.set_resume(1, 8, &r8).unwrap();
        assert_eq!(agent.resume(1), Some(Ok((8, b"eight".to_vec()))));
        // Tick 8 is in buffer 0; a byte changed after its commit is found by both sides.
        raw(&p)
            .write_all_at(b"E", layout::snapshot_area(2, 1) as u64)
            .unwrap();
        let e = world.set_resume(1, 8, &r8).unwrap_err();
        assert!(e.contains("changed after the tick was committed"), "{e}");
        assert!(matches!(agent.resume(1), Some(Err(_))));
        let too_long = SnapshotRef {
            len: u32::MAX,
            ..r8
        };
        let e = world.set_resume(1, 9, &too_long).unwrap_err();
        assert!(e.contains("more than the limit"), "{e}");
        world.set_resume(0, 0, &SnapshotRef::NONE).unwrap();
        assert_eq!(agent.resume(0), None);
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

    // ---- fuzzing: arbitrary bytes where a control block should be ------------------------

    /// A memfd holding `bytes`, sealed against resizing when `seal`, and a path to it.
    fn memfd_with(bytes: &[u8], seal: bool) -> (File, PathBuf) {
        memfd_sized(bytes, bytes.len(), seal)
    }

    /// As [`memfd_with`], zero-filled (or cut) to `len` bytes.
    fn memfd_sized(bytes: &[u8], len: usize, seal: bool) -> (File, PathBuf) {
        let f = memfd("chainsim_fuzz.control").unwrap();
        f.write_all_at(bytes, 0).unwrap();
        f.set_len(len as u64).unwrap();
        if seal {
            // SAFETY: fcntl on our own memfd.
            assert_eq!(
                unsafe { libc::fcntl(f.as_raw_fd(), libc::F_ADD_SEALS, SEALS) },
                0
            );
        }
        let p = PathBuf::from(format!("/proc/self/fd/{}", f.as_raw_fd()));
        (f, p)
    }

    /// Every read an agent or the world makes, on whatever `open` accepted.
    fn read_everything(cb: &ControlBlock) {
        let _ = (
            cb.run_id(),
            cb.run_seed(),
            cb.params(),
            cb.world_pid(),
            cb.compatible(),
        );
        let _ = (
            cb.world_said(),
            cb.doorbell(),
            cb.world_bell(),
            cb.count_complete(3),
        );
        let _ = cb.world_alive();
        for i in 0..(cb.robots() as usize).min(70) {
            let _ = (cb.join_state(i), cb.agent_pid(i), cb.agent_protocol(i));
            let _ = (cb.arrived(i), cb.resume(i), cb.refusal(i), cb.frame_bell(i));
            let _ = cb.write_snapshot(i, 3, &[7; 40]);
        }
    }

    /// Header fields: usually plausible, sometimes anything.
    fn field(plausible: u32) -> impl Strategy<Value = u32> {
        prop_oneof![6 => Just(plausible), 1 => 0u32..70, 1 => any::<u32>()]
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

        /// `open` on arbitrary bytes of arbitrary length, with a planted magic and fields
        /// that are often right: never a panic, never a mapping beyond what the bytes hold.
        #[test]
        fn open_survives_arbitrary_blocks(
            mut bytes in proptest::collection::vec(any::<u8>(), 0..layout::slots_end(6) + 200),
            // Often as long as a whole block with snapshot areas, which random bytes would
            // take long to fill.
            whole in prop_oneof![2 => Just(true), 1 => Just(false)],
            plant in prop_oneof![4 => Just(true), 1 => Just(false)],
            bools in any::<[bool; 4]>(),
            seal in prop_oneof![4 => Just(true), 1 => Just(false)],
            protocol in field(PROTOCOL_VERSION),
            robots in field(3),
            offset in field(slots_offset() as u32),
            size in field(size_of::<Slot>() as u32),
            bell_group in any::<u32>(),
        ) {
            if plant && bytes.len() >= offset_of!(Header, run_seed) {
                let mut put = |at: usize, v: &[u8]| {
                    if at + v.len() <= bytes.len() {
                        bytes[at..at + v.len()].copy_from_slice(v);
                    }
                };
                put(offset_of!(Header, magic), &MAGIC.to_ne_bytes());
                put(offset_of!(Header, protocol_version), &protocol.to_ne_bytes());
                put(offset_of!(Header, robots), &robots.to_ne_bytes());
                put(offset_of!(Header, slots_offset), &offset.to_ne_bytes());
                put(offset_of!(Header, slot_size), &size.to_ne_bytes());
                put(offset_of!(Header, bell_group), &bell_group.to_ne_bytes());
                let variant = offset_of!(Header, params) + offset_of!(ControllerParams, variant);
                put(variant, &bools.map(u8::from));
            }
            let len = if whole { bytes.len().max(layout::len(robots.min(6) as usize)) } else { bytes.len() };
            let (_f, p) = memfd_sized(&bytes, len, seal);
            match ControlBlock::open(&p) {
                Ok(cb) => {
                    prop_assert!(seal);
                    prop_assert!(cb.len <= len);
                    read_everything(&cb);
                }
                Err(OpenError::Corrupt(msg)) => prop_assert!(!msg.is_empty()),
                Err(e) => prop_assert!(false, "unexpected {e}"),
            }
        }

        /// The world's reads of slots an agent filled with arbitrary bytes (and of the rest
        /// of the block past the header): never a panic, and the layout stays the world's own.
        #[test]
        fn world_reads_survive_arbitrary_slots(
            garbage in proptest::collection::vec(any::<u8>(), layout::slots_end(3) - layout::HEADER_BYTES),
        ) {
            let p = path("fuzzworld");
            let world = ControlBlock::create(&p, "fuzzworld", 3, 1, &Default::default()).unwrap();
            raw(&p).write_all_at(&garbage, layout::HEADER_BYTES as u64).unwrap();
            read_everything(&world);
            prop_assert_eq!(world.robots(), 3);
            world.arm(2, 3);
            world.ring();
            world.ring_robots(0, 3);
            let _ = world.wait_world_bell(world.world_bell().wrapping_add(1), Duration::ZERO);
            world.set_phase(phase::ENDED);
            let agent = ControlBlock::open(&p).unwrap();
            prop_assert_eq!(agent.world_said(), Said::Ended);
        }
    }

    #[test]
    fn unsealed_and_short_files_are_refused_with_a_reason() {
        let mut bytes = vec![0u8; layout::len(2)];
        bytes[..8].copy_from_slice(&MAGIC.to_ne_bytes());
        let (_f, p) = memfd_with(&bytes, false);
        let Err(OpenError::Corrupt(msg)) = ControlBlock::open(&p) else {
            panic!("an unsealed block was mapped");
        };
        assert!(msg.contains("not sealed"), "{msg}");
        let (_f, p) = memfd_with(&bytes[..20], true);
        let Err(OpenError::Corrupt(msg)) = ControlBlock::open(&p) else {
            panic!("a short block was mapped");
        };
        assert!(msg.contains("too short"), "{msg}");
    }
}
