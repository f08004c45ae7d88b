//! Fault schedules: which agent is killed, hung or resumed at which tick, chaos kills, and the
//! world's own death.
//!
//! Pure data and pure functions, shared by every transport, so that the in-process oracle and
//! the distributed run inject exactly the same faults at exactly the same ticks.
//!
//! # Semantics (what both transports agree on)
//!
//! Tick `t`'s faults are injected after the frames of tick `t` are computed and before they are
//! exchanged ([`crate::run::transport::Transport::before_exchange`]). Ticks start at 1.
//!
//! - **Kill** `ID@T`: the agent is killed (SIGKILL in a distributed run) at the start of tick
//!   `T`; the robot is failed at tick `T`, whatever the detection latency, so the digest is
//!   reproducible. With `--respawn` the robot does not fail: a new agent continues from the
//!   controller snapshot of tick `T - 1` and answers tick `T`'s frame, which is what the dead
//!   one would have done, so the digest is the fault-free one.
//! - **Chaos** `RATE`: at every tick, after the scheduled kills, with probability `RATE` one
//!   live robot is killed, chosen uniformly among the live ones. The draw is a pure function
//!   of (run seed, tick, live set), see [`chaos_victim`].
//! - **Hang** `ID@T` (SIGSTOP at the start of tick `T`). The lockstep world waits for the hung
//!   agent's answer to tick `T` for at most the deadline, so a hang is decided at tick `T`:
//!   - `ID@T:SECS` (resumed, SIGCONT, after `SECS` seconds of wall time): if `SECS` is shorter
//!     than the deadline the agent answers late and nothing changes; otherwise the robot fails
//!     as unresponsive at tick `T`.
//!   - `ID@T` with `--resume ID@R`: the world cannot reach tick `R > T` before the deadline has
//!     expired at tick `T`, so the robot fails as unresponsive at tick `T` (and SIGCONT is sent
//!     at tick `R`, to an agent whose robot is already failed). `R == T` resumes at once: no
//!     effect.
//!   - `ID@T` never resumed: unresponsive at tick `T`.
//!
//!   A hang's outcome thus depends on wall time only through `SECS` versus the deadline: a
//!   margin of a few tens of milliseconds either way makes it reproducible. The in-process
//!   transport applies the predicted outcome ([`Hang::fails`]).
//! - **Kill world** `T`: the world process is killed at the start of tick `T`; the run ends
//!   without a result.

mod chaos;
mod flags;
mod injector;
mod schedule;

use std::time::Duration;

pub use chaos::chaos_victim;
pub use flags::FaultSpecs;
pub use injector::{FaultAction, FaultInjector};
pub use schedule::{FaultSchedule, Hang, Kill, Resume};

/// How long the world waits for an agent's answer before it declares it unresponsive.
pub const DEFAULT_DEADLINE: Duration = Duration::from_secs(2);

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FaultError {
    #[error("--{flag} {spec:?}: expected ID@TICK{extra}, e.g. `3@100`")]
    Malformed {
        flag: &'static str,
        spec: String,
        extra: &'static str,
    },
    #[error("--{flag} {spec:?}: {field} {problem}")]
    Field {
        flag: &'static str,
        spec: String,
        /// `ID`, `TICK` or `SECS`.
        field: &'static str,
        problem: String,
    },
    #[error("--{flag} {spec:?}: robot {robot} does not exist (robots are 1..={robots})")]
    NoSuchRobot {
        flag: &'static str,
        spec: String,
        robot: u32,
        robots: u32,
    },
    #[error("--{flag} {spec:?}: tick 0 never runs (the first exchanged tick is 1)")]
    TickZero { flag: &'static str, spec: String },
    #[error(
        "--resume {spec:?}: robot {robot} is not hung at tick {tick} (add --hang {robot}@TICK with TICK <= {tick})"
    )]
    ResumeWithoutHang { spec: String, robot: u32, tick: u64 },
    #[error(
        "--hang {spec:?}: robot {robot} is already hung since tick {since} and not resumed before"
    )]
    HangWhileHung {
        spec: String,
        robot: u32,
        since: u64,
    },
    #[error(
        "--hang {spec:?}: a hang with a duration needs no --resume, but --resume {robot}@{resume} follows it"
    )]
    DoubleResume {
        spec: String,
        robot: u32,
        resume: u64,
    },
    #[error(
        "--kill {spec:?}: robot {robot} is already killed at tick {first}; a second kill needs --respawn"
    )]
    KilledTwice {
        spec: String,
        robot: u32,
        first: u64,
    },
    #[error("--chaos {0}: the rate is a probability per tick, in [0, 1]")]
    ChaosRate(f64),
    #[error(
        "--deadline {}: must be more than 0 and at most {} seconds",
        .0.as_secs_f64(),
        protocol::args::MAX_SECONDS
    )]
    Deadline(Duration),
    #[error("--kill-world 0: tick 0 never runs (the first exchanged tick is 1)")]
    KillWorldTickZero,
    #[error("the {list} of a fault schedule must be sorted by tick, then robot ({at} is not)")]
    Unsorted { list: &'static str, at: String },
}

#[cfg(test)]
mod tests;
