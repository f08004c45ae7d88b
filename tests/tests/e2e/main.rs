//! The end-to-end tests that can run beside each other, one module per area, in one binary:
//! one link instead of one per area, and the test threads share out every area's tests, so a
//! test that waits (for a deadline, a hang, the LuaJIT agent's build) leaves its core to
//! another area's; `agents_on_luajit` comes first in libtest's name order for that. Each test
//! uses its own run ids, scratch files and ports, and checks only what its own runs left. The
//! tests that want the machine to themselves are in `tests/solo/`.

mod agents_on_luajit;
mod argos_files;
mod bad_input;
mod batch;
mod camera;
mod conformance;
mod controllers;
mod examples;
mod faults;
mod latency;
mod leftovers;
mod light;
mod lua;
mod scenarios;
mod trace;
