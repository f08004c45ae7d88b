//! Finds headless Chromium for the replay's browser test: `CHROMIUM`, or Debian's
//! `/usr/bin/chromium`. Without one the test is compiled as ignored, with the reason, so that
//! `cargo test` shows it was not run instead of reporting a pass.

use std::path::Path;

fn main() {
    println!("cargo::rustc-check-cfg=cfg(chromium)");
    println!("cargo::rerun-if-env-changed=CHROMIUM");
    // Installing Chromium changes the folder, which makes cargo look again.
    println!("cargo::rerun-if-changed=/usr/bin");
    let found = std::env::var("CHROMIUM")
        .ok()
        .filter(|p| Path::new(p).is_file())
        .or_else(|| {
            ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
                .into_iter()
                .find(|p| Path::new(p).is_file())
                .map(String::from)
        });
    if let Some(path) = found {
        println!("cargo::rustc-cfg=chromium");
        println!("cargo::rustc-env=CHAINSIM_CHROMIUM={path}");
    }
}
