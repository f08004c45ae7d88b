//! Running an experiment: its spec ([`RunSpec`]), which a launcher builds once and the world
//! server reads from its standard input, the lockstep loop ([`session`]) and the [`transport::Transport`] it
//! drives, what a run reports ([`result`]), the fault schedule and its injector ([`faults`]), latency measurement
//! ([`latency`]), traces ([`trace`]) and the lockstep alone ([`bare`]).

pub mod bare;
pub mod faults;
pub mod hosts;
pub mod latency;
pub mod result;
pub mod session;
pub mod spec;
pub mod trace;
pub mod transport;

pub use spec::{AgentKind, AgentSpec, Lockstep, MAX_SPEC_BYTES, RunSpec, SpecError, Variant};
pub use transport::TransportKind;
