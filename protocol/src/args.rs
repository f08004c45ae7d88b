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

/// Checks, before anything runs, that the file `path` given with `flag` can be written: it
/// is not a folder, its folder exists, and that folder takes new files (results are written
/// to a temporary file beside the target and renamed). Nothing is left behind.
pub fn check_output_file(flag: &str, path: &Path) -> Result<(), String> {
    if path.as_os_str().is_empty() {
        return Err(format!("{flag}: the path is empty"));
    }
    if path.is_dir() {
        return Err(format!(
            "{flag} {}: is a folder; give a file name",
            path.display()
        ));
    }
    let dir = folder_of(path);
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
    if path.exists() {
        // Opened for writing without truncation: the file stays as it is.
        OpenOptions::new()
            .write(true)
            .open(path)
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

/// `File::create` with the path in the error.
pub fn create_file(path: &Path) -> Result<File, String> {
    File::create(path).map_err(|e| format!("cannot create {}: {e}", path.display()))
}

/// Writes `bytes` to `path` through a temporary file beside it and a rename, so that a reader
/// never sees half a file; an error names the path.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), String> {
    use std::io::Write;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = folder_of(path).join(format!(".{name}.tmp"));
    let result = (|| {
        let mut f = create_file(&tmp)?;
        f.write_all(bytes)
            .and_then(|()| f.sync_all())
            .map_err(|e| format!("cannot write {}: {e}", tmp.display()))?;
        std::fs::rename(&tmp, path).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        // The rename itself lasts only once the folder is on disk too; at worst it is lost,
        // never half done, so a failure here is not worth failing the write.
        if let Ok(dir) = std::fs::File::open(folder_of(path)) {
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
