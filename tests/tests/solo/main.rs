//! The end-to-end tests that want the machine to themselves: runs with many agent processes
//! (`distributed`), runs under attack (`tamper`), runs across simulated hosts (`hosts`) and
//! the test device in every transport (`devices`). Each of their runs loads both cores, and
//! some are about a load the test chooses, so every test here holds [`serial`] for its whole
//! length: one at a time, and in a binary of their own, so that no test of another binary runs
//! beside them either (cargo runs test binaries one after another).

mod devices;
mod distributed;
mod hosts;
mod tamper;

use std::sync::{Mutex, MutexGuard};

/// The one test of this binary that runs now; a test that failed while holding it leaves it
/// usable by the next.
pub fn serial() -> MutexGuard<'static, ()> {
    static SERIAL: Mutex<()> = Mutex::new(());
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}
