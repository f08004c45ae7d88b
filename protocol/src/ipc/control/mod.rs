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
//! Rigs: each robot's slot holds its own rig ([`crate::devices::Rig`]: its devices and what
//! its controller knows of each), written before the block is published; an agent hands its
//! controller its slot's rig in place of the parameters' run-wide one ([`ControlBlock::rig`]).
//!
//! Lua settings: a run with a Lua controller puts its [`LuaSettings`] record after the
//! snapshot areas, its length in the header, written before the block is sealed. An agent
//! reads it once, with `pread`, when it opens the block, and holds it to the record's bounds
//! (`LuaSettings::decode`), so that a Lua agent is given its script and parameters the way
//! every agent is given the controller parameters, never on its command line.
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

mod bells;
mod end;
mod futex;
pub mod join;
#[doc(hidden)]
pub mod layout;
mod memfd;
mod snapshot;

use std::fs::{File, OpenOptions};
use std::io;
use std::mem::{offset_of, size_of};
use std::os::fd::AsRawFd;
use std::os::unix::fs::{FileExt, MetadataExt};
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;

pub use bells::{Arrival, BELLS, DEFAULT_BELL_GROUP};
pub use end::{SECRET_BYTES, Said};
pub use futex::{Wake, futex_wait, futex_wake};
pub use snapshot::checksum;

use bells::pack;
use end::secret;
use layout::{
    Block, Frozen, Header, LUA_SETTINGS_BYTES, Slot, lua_settings_offset, read_params, read_u32,
    read_u64, slots_offset,
};
use memfd::{SEALS, lock, map, memfd, memfd_name, published_block, seals};

use crate::lua::{self, LuaSettings};
use crate::{ControllerParams, LAYOUT, PROTOCOL_VERSION};

/// "CHSIMCB1": marks an initialised control block; written last by the world.
pub const MAGIC: u64 = 0x4348_5349_4d43_4231;
/// Room for a refusal's text.
pub const REASON_BYTES: usize = 112;
pub use super::MAX_ROBOTS;
/// The largest slot an agent maps for a world of another protocol version (whose slots it
/// only uses through their frozen part): bounds the mapping a forged header can ask for.
pub const MAX_FOREIGN_SLOT_BYTES: u32 = 4096;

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

/// The header as this process knows it: the world's own values, or what an agent copied
/// (and validated) when it opened the block.
#[derive(Clone, Debug)]
struct Known {
    protocol_version: u32,
    /// The world's [`LAYOUT`].
    layout: u32,
    robots: u32,
    slots_offset: usize,
    slot_size: usize,
    bell_group: u32,
    world_pid: u32,
    run_id: String,
    run_seed: u64,
    params: ControllerParams,
    /// The run's Lua settings, checked (`None`: the run has no Lua controller).
    lua: Option<LuaSettings>,
    commitment: [u8; SECRET_BYTES],
    /// The layout is the one this build speaks, so whole slots and the whole block may be
    /// used; otherwise only their frozen parts.
    compatible: bool,
}

/// What the world hands every agent of a run through the block: the run seed, the controller
/// parameters, each robot's own rig (robot 1 first; empty: every robot has `params.rig`) and
/// the Lua settings of a run with a Lua controller.
#[derive(Clone, Copy, Debug)]
pub struct Handover<'a> {
    pub run_seed: u64,
    pub params: &'a ControllerParams,
    pub rigs: &'a [crate::devices::Rig],
    pub lua: Option<&'a LuaSettings>,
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
        let handed = Handover {
            run_seed,
            params,
            rigs: &[],
            lua: None,
        };
        Self::create_grouped(path, run, robots, &handed, DEFAULT_BELL_GROUP)
    }

    /// As [`Self::create`], with all the world hands its agents ([`Handover`]: each robot's own
    /// rig, the run's Lua settings if it has a Lua controller), and `bell_group` robots per
    /// doorbell group (at least 1). Settings that [`LuaSettings::check`] refuses, and rigs
    /// that are not one per robot, are refused here, before anything is made.
    pub fn create_grouped(
        path: &Path,
        run: &str,
        robots: u32,
        handed: &Handover<'_>,
        bell_group: u32,
    ) -> io::Result<ControlBlock> {
        let Handover {
            run_seed,
            params,
            rigs,
            lua,
        } = *handed;
        if robots > MAX_ROBOTS {
            return Err(io::Error::other(format!(
                "{robots} robots: the control block holds at most {MAX_ROBOTS}"
            )));
        }
        if !rigs.is_empty() && rigs.len() != robots as usize {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("{} rigs for {robots} robots", rigs.len()),
            ));
        }
        let lua_bytes = match lua {
            Some(l) => l
                .check_robots(robots)
                .and_then(|()| l.encode())
                .map_err(|e| {
                    io::Error::new(
                        io::ErrorKind::InvalidInput,
                        format!("the run's Lua settings: {e}"),
                    )
                })?,
            None => Vec::new(),
        };
        Self::remove_stale(path)?;
        let len = layout::len(robots as usize);
        let secret = secret()?;
        let file = memfd(&memfd_name(path))?;
        file.set_len((len + lua_bytes.len()) as u64)?;
        file.write_all_at(&lua_bytes, lua_settings_offset(robots as usize) as u64)?;
        lock(&file, libc::LOCK_EX | libc::LOCK_NB)?;
        // Nothing fails between the mapping and the value that unmaps it when dropped.
        let ptr = map(&file, len)?;
        let commitment = *blake3::hash(&secret).as_bytes();
        let mut run_id = [0u8; 64];
        let id = run.as_bytes();
        run_id[..id.len().min(63)].copy_from_slice(&id[..id.len().min(63)]);
        let known = Known {
            protocol_version: PROTOCOL_VERSION,
            layout: LAYOUT,
            robots,
            slots_offset: slots_offset(),
            slot_size: size_of::<Slot>(),
            bell_group: bell_group.max(1),
            world_pid: std::process::id(),
            run_id: String::from_utf8_lossy(&run_id[..id.len().min(63)]).into_owned(),
            run_seed,
            params: *params,
            lua: lua.cloned(),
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
            h.layout = LAYOUT;
            h.robots = robots;
            h.slots_offset = cb.known.slots_offset as u32;
            h.slot_size = cb.known.slot_size as u32;
            h.world_pid = cb.known.world_pid;
            h.bell_group = cb.known.bell_group;
            h.run_id = run_id;
            h.run_seed = run_seed;
            h.params = *params;
            h.end_commitment = commitment;
            h.lua_settings_bytes = lua_bytes.len() as u32;
        }
        cb.block().phase.0.store(phase::JOINING, Ordering::Relaxed);
        cb.block().collect.0.store(pack(0, 0, 0), Ordering::Relaxed);
        for i in 0..robots as usize {
            if let Some(s) = cb.slot(i) {
                s.arrived.store(u64::MAX, Ordering::Relaxed);
                let rig = rigs.get(i).copied().unwrap_or(params.rig);
                // SAFETY: plain bytes in the fresh mapping, which nobody else can open yet.
                unsafe { std::ptr::write_volatile(s.rig.get(), rig) };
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
        // A world of an older version has no layout there: it is refused by its version.
        let layout = read_u32(&raw, offset_of!(Header, layout));
        let compatible = protocol_version == PROTOCOL_VERSION
            && layout == LAYOUT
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
        let mut known = Known {
            protocol_version,
            layout,
            robots,
            slots_offset: slots_off as usize,
            slot_size: slot_size as usize,
            bell_group: read_u32(&raw, offset_of!(Header, bell_group)).max(1),
            world_pid: read_u32(&raw, offset_of!(Header, world_pid)),
            run_id: String::from_utf8_lossy(&raw_id[..end]).into_owned(),
            run_seed: read_u64(&raw, offset_of!(Header, run_seed)),
            params,
            lua: None,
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
        if compatible {
            known.lua = read_lua_settings(&file, &raw, robots as usize, sealed_len)
                .map_err(|e| corrupt(format!("the run's Lua settings: {e}")))?;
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

    /// Why this build cannot use the block beyond its frozen parts (`None`: it can): another
    /// protocol version, or the same version built with other devices ([`LAYOUT`]).
    pub fn incompatibility(&self) -> Option<String> {
        let k = &self.known;
        if k.compatible {
            return None;
        }
        Some(if k.protocol_version != PROTOCOL_VERSION {
            format!(
                "the world speaks protocol version {}, this build {PROTOCOL_VERSION}",
                k.protocol_version
            )
        } else {
            format!(
                "the world and this build speak protocol version {PROTOCOL_VERSION} but were \
                 built with other devices (layout {:#010x}, this build {LAYOUT:#010x}): build \
                 them together, with one set of features (`cargo build --release --workspace \
                 --bins`)",
                k.layout
            )
        })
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

    /// Robot index `index`'s own rig, as the world wrote it in its slot (any bytes are a rig);
    /// `None` when the layout is not this build's.
    pub fn rig(&self, index: usize) -> Option<crate::devices::Rig> {
        let s = self.slot(index)?;
        // SAFETY: plain bytes, copied out; any bytes are a valid `Rig` (`FromBytes`).
        Some(unsafe { std::ptr::read_volatile(s.rig.get()) })
    }

    /// The run's Lua settings, as the world wrote them and this process checked them when it
    /// opened the block; `None` for a run without a Lua controller.
    pub fn lua_settings(&self) -> Option<&LuaSettings> {
        self.known.lua.as_ref()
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

    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// The Lua settings of a sealed block of `robots` robots and `len` bytes whose header is
/// `raw`: as many bytes as the header says (none: `None`), at most the longest record and
/// inside the file, read with `pread` and decoded as untrusted input, for no more robots than
/// the block's.
fn read_lua_settings(
    file: &File,
    raw: &[u8],
    robots: usize,
    len: u64,
) -> Result<Option<LuaSettings>, String> {
    let bytes = read_u32(raw, LUA_SETTINGS_BYTES) as usize;
    if bytes == 0 {
        return Ok(None);
    }
    if bytes > lua::MAX_ENCODED_BYTES {
        return Err(format!(
            "the header gives {bytes} bytes, more than the {} of the longest record",
            lua::MAX_ENCODED_BYTES
        ));
    }
    let at = lua_settings_offset(robots) as u64;
    if len < at + bytes as u64 {
        return Err(format!(
            "the header gives {bytes} bytes at {at}, past the block's end ({len} bytes)"
        ));
    }
    let mut record = vec![0u8; bytes];
    file.read_exact_at(&mut record, at)
        .map_err(|e| format!("cannot read them: {e}"))?;
    let settings = LuaSettings::decode(&record)?;
    settings.check_robots(robots as u32)?;
    Ok(Some(settings))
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
mod tests;
