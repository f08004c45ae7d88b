//! The environment cargo gives a program it runs (`cargo run`, `cargo test`), and why a cargo
//! build started from such a program must not inherit it.
//!
//! cargo sets `CARGO_MANIFEST_DIR`, `CARGO_PKG_NAME` and their kin for the program it runs.
//! A cargo build started from that program would pass them on to its build scripts' view of
//! the environment: ring's build script watches `CARGO_MANIFEST_DIR`, so the inner build
//! recompiles ring and everything above it (rustls, Zenoh, the workspace), and the next outer
//! `cargo run` or `cargo test` recompiles them back. The user's own settings (`CARGO_HOME`,
//! `CARGO_TARGET_DIR`, `CARGO_PROFILE_*`, ...) stay.

use std::process::Command;

/// Whether cargo sets the variable for a program it runs.
pub fn set_for_the_program(key: &str) -> bool {
    matches!(
        key,
        "CARGO_MANIFEST_DIR"
            | "CARGO_MANIFEST_PATH"
            | "CARGO_MANIFEST_LINKS"
            | "CARGO_CRATE_NAME"
            | "CARGO_BIN_NAME"
            | "CARGO_PRIMARY_PACKAGE"
            | "CARGO_TARGET_TMPDIR"
            | "CARGO_RUSTC_CURRENT_DIR"
            | "OUT_DIR"
    ) || key.starts_with("CARGO_PKG_")
        || key.starts_with("CARGO_BIN_EXE_")
}

/// `cmd` (a cargo build) without the variables cargo set for this process.
pub fn without_program_env(cmd: &mut Command) -> &mut Command {
    for (key, _) in std::env::vars_os() {
        if key.to_str().is_some_and(set_for_the_program) {
            cmd.env_remove(key);
        }
    }
    cmd
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_user_s_settings_stay_and_cargo_s_own_go() {
        for key in [
            "CARGO_HOME",
            "CARGO_TARGET_DIR",
            "CARGO_PROFILE_RELEASE_LTO",
            "CARGO",
            "PATH",
        ] {
            assert!(!set_for_the_program(key), "{key}");
        }
        for key in [
            "CARGO_MANIFEST_DIR",
            "CARGO_PKG_NAME",
            "CARGO_PKG_VERSION_MAJOR",
            "CARGO_BIN_EXE_launch",
            "OUT_DIR",
        ] {
            assert!(set_for_the_program(key), "{key}");
        }
    }
}
