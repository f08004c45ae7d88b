//! Running an experiment: the lockstep loop ([`session`]) and the [`session::Transport`] it
//! drives, the fault schedule and its injector ([`faults`]), latency measurement
//! ([`latency`]), traces ([`trace`]) and the lockstep alone ([`bare`]).

pub mod bare;
pub mod faults;
pub mod latency;
pub mod session;
pub mod trace;
