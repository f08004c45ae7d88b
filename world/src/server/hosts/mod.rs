//! Robots on other hosts, still in lockstep.
//!
//! On each host one bridge process ([`bridge`]) starts that host's agents, which talk to it
//! over iceoryx2 exactly as they talk to a world server on one machine; the bridge exchanges
//! with the world over Zenoh ([`link`]): one frames message to the host and one commands
//! message back per tick ([`wire`]). On the world's side [`remote::HostsTransport`] is a
//! [`crate::run::transport::Transport`] like any other, so the digest of a run across hosts is
//! the in-process run's.
//!
//! Only the run's own world and bridges take part ([`link`]: mutual TLS with the
//! deployment's keys, each peer held to its own keys by Zenoh's access control), and a bridge
//! starts only what its host allows ([`policy`]).
//!
//! Why Zenoh and why this shape: one process per robot stops at one host's cores, and the
//! lockstep's cost over a network is one round trip per host per tick, not per robot.
//! iceoryx2's own Zenoh tunnel relays its publish-subscribe services one by one but not the
//! run's futex control block, so it would cost a message per robot and still leave the
//! doorbells local: batching per host keeps the agents' side exactly as it is.

pub mod bridge;
pub mod link;
pub mod network;
pub mod policy;
pub mod remote;
pub mod wire;

pub use bridge::{Bridge, BridgeEnd, BridgeOptions, Welcome};
pub use policy::HostPolicy;
pub use remote::HostsTransport;
