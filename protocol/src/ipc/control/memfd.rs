//! The block's file: a sealed `memfd`, its `flock`, its mapping, and the link at the run's
//! path that names it (see the module's "Size" point).

use std::ffi::CString;
use std::fs::File;
use std::io;
use std::os::fd::{AsRawFd, FromRawFd};
use std::path::Path;

/// The seals every control block carries; an agent maps no block without the first two.
pub(super) const SEALS: libc::c_int = libc::F_SEAL_SHRINK | libc::F_SEAL_GROW | libc::F_SEAL_SEAL;

pub(super) fn lock(file: &File, how: libc::c_int) -> io::Result<()> {
    // SAFETY: flock on an fd we own.
    if unsafe { libc::flock(file.as_raw_fd(), how) } == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

pub(super) fn map(file: &File, len: usize) -> io::Result<*mut u8> {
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
pub(super) fn seals(file: &File) -> Option<libc::c_int> {
    // SAFETY: fcntl query on an fd we own.
    let s = unsafe { libc::fcntl(file.as_raw_fd(), libc::F_GET_SEALS) };
    (s >= 0).then_some(s)
}

/// A new anonymous, sealable memory file named `name` (shown in `/proc/*/fd` as
/// `/memfd:<name> (deleted)`).
pub(super) fn memfd(name: &str) -> io::Result<File> {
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

/// The memfd name a world gives the block published at `path`.
pub(super) fn memfd_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "chainsim.control".into())
}

/// The world's memfd behind the link at `path`, opened read-only, when `path` links to
/// `/proc/<pid>/fd/<fd>` and that fd is a memfd of this name; `None` for a dangling or
/// foreign link (a dead world's leftover, or a pid reused by another process). Never opens
/// anything but such a memfd.
pub(super) fn published_block(path: &Path) -> Option<File> {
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
