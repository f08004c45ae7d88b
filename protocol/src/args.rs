//! Command-line values that every chainsim binary (the launcher, the world server and the
//! robot agent) reads the same way: seconds, and output paths checked before a run starts.
//!
//! A flag's value is checked when the flag is parsed, so that a typo ends the command at once
//! with the flag and the value named, instead of a panic (`Duration::from_secs_f64(NaN)`), a
//! wait without end (`1e300` seconds) or a result lost at the end of a long run (an output
//! folder that does not exist).

use std::fs::{File, OpenOptions};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The longest time any flag or fault spec may give, in seconds: one day. Longer than any
/// timeout, deadline or hang this project needs, and far inside what `Duration` holds.
pub const MAX_SECONDS: f64 = 86_400.0;

/// A number of seconds (`2`, `0.5`, `1.5s`) in `[0, MAX_SECONDS]`.
pub fn seconds(text: &str) -> Result<Duration, String> {
    let t = text.trim();
    let number = t.strip_suffix('s').unwrap_or(t).trim();
    let v: f64 = number
        .parse()
        .map_err(|_| format!("{text:?} is not a number of seconds"))?;
    if !v.is_finite() || v < 0.0 {
        return Err(format!(
            "{text:?}: seconds must be a finite number, 0 or more"
        ));
    }
    if v > MAX_SECONDS {
        return Err(format!(
            "{text:?} seconds is more than the limit of {MAX_SECONDS} s (one day)"
        ));
    }
    Duration::try_from_secs_f64(v.abs()).map_err(|e| format!("{text:?}: {e}"))
}

/// [`seconds`] for a timeout or deadline flag: more than 0, since a zero wait fails every
/// run at once. Meant as a clap `value_parser`.
pub fn positive_seconds(text: &str) -> Result<Duration, String> {
    let d = seconds(text)?;
    if d.is_zero() {
        return Err(format!("{text:?}: must be more than 0 seconds"));
    }
    Ok(d)
}

/// The folder a file path is written into (`.` for a bare file name).
fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Creates and removes a file in `dir`, so that a folder we may not write into is found out
/// before the run rather than after it.
fn probe_folder(flag: &str, shown: &Path, dir: &Path) -> Result<(), String> {
    let probe = dir.join(format!(".chainsim-write-check-{}", std::process::id()));
    match OpenOptions::new().write(true).create_new(true).open(&probe) {
        Ok(f) => {
            drop(f);
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(format!(
            "{flag} {}: cannot write into the folder {}: {e}",
            shown.display(),
            dir.display()
        )),
    }
}

/// What a file type is, in an error message.
fn kind_of(t: std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if t.is_dir() {
        "a folder"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_fifo() {
        "a FIFO (named pipe)"
    } else if t.is_socket() {
        "a socket"
    } else if t.is_symlink() {
        "a symbolic link"
    } else {
        "a regular file"
    }
}

/// The file an output path really names: `path` itself, or for a symbolic link the regular
/// file it leads to, which is written through (the link stays). Whatever is not a regular
/// file, or nothing yet, is refused: a folder, a device (`/dev/null`, `/dev/full`), a FIFO (a
/// write would wait for a reader forever), a socket, or a link to one of them or to nothing.
/// Results are written to a temporary file and renamed over the target, which would replace
/// any of these by a plain file; better to say so before the run.
///
/// The one rule for every output file of every command ([`check_output_file`] before a run,
/// [`write_atomic`] at its end).
pub fn output_target(flag: &str, path: &Path) -> Result<PathBuf, String> {
    let shown = || match flag {
        "" => path.display().to_string(),
        f => format!("{f} {}", path.display()),
    };
    if path.as_os_str().is_empty() {
        return Err(format!("{flag}: the path is empty"));
    }
    let meta = match path.symlink_metadata() {
        // Nothing there yet (or a folder in the path is no folder, which the caller names).
        Err(e)
            if matches!(
                e.kind(),
                std::io::ErrorKind::NotFound | std::io::ErrorKind::NotADirectory
            ) =>
        {
            return Ok(path.to_path_buf());
        }
        Err(e) => return Err(format!("{}: cannot look at it: {e}", shown())),
        Ok(m) => m,
    };
    let t = meta.file_type();
    if t.is_file() {
        return Ok(path.to_path_buf());
    }
    if !t.is_symlink() {
        return Err(format!(
            "{}: is {}, not a regular file; give a file name",
            shown(),
            kind_of(t)
        ));
    }
    let link = std::fs::read_link(path)
        .map(|l| l.display().to_string())
        .unwrap_or_default();
    let target = std::fs::canonicalize(path).map_err(|e| {
        format!(
            "{}: is a link to {link}, which leads to no file ({e}); give a file name",
            shown()
        )
    })?;
    match target.metadata() {
        Ok(m) if m.is_file() => Ok(target),
        Ok(m) => Err(format!(
            "{}: is a link to {}, which is {}, not a regular file; give a file name",
            shown(),
            target.display(),
            kind_of(m.file_type())
        )),
        Err(e) => Err(format!(
            "{}: is a link to {}: {e}",
            shown(),
            target.display()
        )),
    }
}

/// Opens `path` for writing without following a link there and without waiting for a
/// reader, creating or emptying it, and only if it then is a regular file.
fn open_regular(path: &Path, truncate: bool) -> std::io::Result<File> {
    use std::os::unix::fs::OpenOptionsExt;
    let f = OpenOptions::new()
        .write(true)
        .create(truncate)
        .truncate(truncate)
        .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK)
        .open(path)?;
    let t = f.metadata()?.file_type();
    if !t.is_file() {
        return Err(std::io::Error::other(format!(
            "is {}, not a regular file",
            kind_of(t)
        )));
    }
    Ok(f)
}

/// Checks, before anything runs, that the file `path` given with `flag` can be written: it
/// is a regular file or nothing yet ([`output_target`]: a link is followed to its file), its
/// folder exists, and that folder takes new files (results are written to a temporary file
/// beside the target and renamed). Never waits (a FIFO is refused before it is opened), and
/// nothing is left behind.
pub fn check_output_file(flag: &str, path: &Path) -> Result<(), String> {
    let target = output_target(flag, path)?;
    let dir = folder_of(&target);
    if !dir.is_dir() {
        let why = if dir.exists() {
            "is not a folder"
        } else {
            "does not exist"
        };
        return Err(format!(
            "{flag} {}: {} {why}",
            path.display(),
            dir.display()
        ));
    }
    if target.exists() {
        // Opened for writing without truncation: the file stays as it is.
        open_regular(&target, false)
            .map_err(|e| format!("{flag} {}: cannot write it: {e}", path.display()))?;
    }
    probe_folder(flag, path, &dir)
}

/// Checks, before anything runs, that the folder `dir` given with `flag` is one, or can be
/// created (its nearest existing ancestor is a folder that takes new entries), and takes new
/// files. Creates nothing that stays.
pub fn check_output_dir(flag: &str, dir: &Path) -> Result<(), String> {
    if dir.as_os_str().is_empty() {
        return Err(format!("{flag}: the path is empty"));
    }
    let mut existing = dir.to_path_buf();
    while !existing.exists() {
        existing = match existing.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
    }
    if !existing.is_dir() {
        return Err(format!(
            "{flag} {}: {} is not a folder",
            dir.display(),
            existing.display()
        ));
    }
    probe_folder(flag, dir, &existing)
}

/// Writes `bytes` to `path` through a temporary file beside its target and a rename, so that
/// a reader never sees half a file; the target is the one [`output_target`] names (a link is
/// written through, what is not a regular file refused). An error names the path.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), String> {
    use std::io::Write;
    let target = output_target("", path)?;
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let dir = folder_of(&target);
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = open_regular(&tmp, true)
            .map_err(|e| format!("cannot create {}: {e}", tmp.display()))?;
        f.write_all(bytes)
            .and_then(|()| f.sync_all())
            .map_err(|e| format!("cannot write {}: {e}", tmp.display()))?;
        std::fs::rename(&tmp, &target)
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        // The rename itself lasts only once the folder is on disk too; at worst it is lost,
        // never half done, so a failure here is not worth failing the write.
        if let Ok(dir) = std::fs::File::open(&dir) {
            let _ = dir.sync_all();
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seconds_are_finite_bounded_and_never_panic() {
        assert_eq!(seconds("2").unwrap(), Duration::from_secs(2));
        assert_eq!(seconds(" 0.5s ").unwrap(), Duration::from_millis(500));
        assert_eq!(seconds("0").unwrap(), Duration::ZERO);
        assert_eq!(seconds("-0").unwrap(), Duration::ZERO);
        assert_eq!(seconds("86400").unwrap(), Duration::from_secs(86_400));
        for bad in [
            "nan", "NaN", "inf", "-inf", "1e300", "-1", "86400.5", "", "x", "1.5ss",
        ] {
            let e = seconds(bad).unwrap_err();
            assert!(e.contains(&format!("{bad:?}")), "{bad}: {e}");
        }
        assert!(positive_seconds("0").unwrap_err().contains("more than 0"));
        assert_eq!(
            positive_seconds("0.25").unwrap(),
            Duration::from_millis(250)
        );
    }

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("chainsim-args-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn output_files_are_checked_and_nothing_is_left() {
        let d = scratch("file");
        check_output_file("--json", &d.join("x.json")).unwrap();
        std::fs::write(d.join("old.json"), "keep").unwrap();
        check_output_file("--json", &d.join("old.json")).unwrap();
        assert_eq!(std::fs::read_to_string(d.join("old.json")).unwrap(), "keep");
        let e = check_output_file("--json", &d.join("no/such/x.json")).unwrap_err();
        assert!(e.contains("--json") && e.contains("does not exist"), "{e}");
        let e = check_output_file("--json", &d).unwrap_err();
        assert!(e.contains("is a folder"), "{e}");
        let e = check_output_file("--json", &d.join("old.json/x.json")).unwrap_err();
        assert!(e.contains("is not a folder"), "{e}");
        let e = check_output_file("--latency-out", Path::new("/proc/x")).unwrap_err();
        assert!(e.contains("/proc"), "{e}");
        let left: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left, vec![std::ffi::OsString::from("old.json")]);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn output_folders_may_be_missing_but_must_be_creatable() {
        let d = scratch("dir");
        check_output_dir("--out", &d.join("a/b")).unwrap();
        assert!(!d.join("a").exists(), "nothing created");
        std::fs::write(d.join("f"), "").unwrap();
        let e = check_output_dir("--out", &d.join("f/b")).unwrap_err();
        assert!(e.contains("--out") && e.contains("is not a folder"), "{e}");
        let e = check_output_dir("--latency-out", Path::new("/proc/x")).unwrap_err();
        assert!(e.contains("--latency-out /proc/x"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }

    /// Devices, FIFOs, folders and links to them or to nothing are refused before and at the
    /// write, without waiting for a FIFO's reader; a link to a file is written through and
    /// stays a link.
    #[test]
    fn only_regular_files_are_written_and_links_are_written_through() {
        let d = scratch("targets");
        let fifo = d.join("fifo");
        let c = std::ffi::CString::new(fifo.as_os_str().as_encoded_bytes()).unwrap();
        // SAFETY: a valid C string; the result is checked.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let link = |name: &str, to: &Path| {
            let l = d.join(name);
            std::os::unix::fs::symlink(to, &l).unwrap();
            l
        };
        let to_null = link("to-null", Path::new("/dev/null"));
        let to_fifo = link("to-fifo", &fifo);
        let dangling = link("dangling", &d.join("nothing-here"));
        for (path, says) in [
            (Path::new("/dev/null"), "a character device"),
            (Path::new("/dev/full"), "a character device"),
            (fifo.as_path(), "a FIFO"),
            (d.as_path(), "a folder"),
            (to_null.as_path(), "which is a character device"),
            (to_fifo.as_path(), "which is a FIFO"),
            (dangling.as_path(), "leads to no file"),
        ] {
            let e = check_output_file("--json", path).unwrap_err();
            assert!(
                e.contains("--json") && e.contains(says),
                "{}: {e}",
                path.display()
            );
            let e = write_atomic(path, b"x").unwrap_err();
            assert!(e.contains(says), "{}: {e}", path.display());
        }
        assert!(!fifo.symlink_metadata().unwrap().file_type().is_symlink());
        assert!(to_null.symlink_metadata().unwrap().file_type().is_symlink());

        let file = d.join("real.json");
        std::fs::write(&file, "old").unwrap();
        let to_file = link("to-file", &file);
        check_output_file("--json", &to_file).unwrap();
        write_atomic(&to_file, b"new").unwrap();
        assert!(to_file.symlink_metadata().unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "new");
        let mut left: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        left.sort();
        assert_eq!(
            left,
            [
                "dangling",
                "fifo",
                "real.json",
                "to-fifo",
                "to-file",
                "to-null"
            ]
        );
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn atomic_writes_name_the_path() {
        let d = scratch("write");
        write_atomic(&d.join("r.json"), b"{}\n").unwrap();
        assert_eq!(std::fs::read(d.join("r.json")).unwrap(), b"{}\n");
        let e = write_atomic(&d.join("none/r.json"), b"").unwrap_err();
        assert!(e.contains("none"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
